"""Simulation: the closed loop of Fig. 3 assembled from the model, scenario files, RK4/CVODES
integration, metrics, figures and the scenario report."""

from . import design  # noqa: E402,F401  (registers the design format with scenario.parse)
