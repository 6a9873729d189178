"""Code generation: C for the closed-loop step, the embeddable controller and the kinematic laws
from the same lowered CasADi functions; building, and the benchmark (``nnstab bench``).
C that is filled in (the wrapper, the demo, the build files, the bench harness) lives in
``templates/`` beside this code."""
