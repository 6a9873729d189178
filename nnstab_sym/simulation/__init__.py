"""Simulation: the closed loop of Fig. 3 assembled from the model, the Design and its file format, RK4/CVODES
integration, metrics, figures and the design report."""
