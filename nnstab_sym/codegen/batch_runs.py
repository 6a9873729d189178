"""The batched kernels as a study runs them and as one run is replayed: the paper's base (:mod:`.batched`) or a
tracking design's own kernel (:mod:`.batched_design`), picked by the design."""

from __future__ import annotations

from ..errors import UsageError
from ..simulation.integrate import Trajectory
from . import batched, batched_design
from .batched import NATIVE_OPT


class Runner:
    """The C runner of :mod:`nnstab_sym.simulation.study`: picklable (a Dask worker rebuilds/loads the
    library on first use), called as runner(law, X0, P, dt, n_logs, log_every, eps) -> metrics; a tracking
    design is passed as ``scenario=`` and runs through its own kernel (:mod:`.batched_design`)."""

    def __init__(self, opt: str = NATIVE_OPT):
        self.opt = opt

    def __call__(self, law, X0, P, dt, n_logs, log_every, eps, scenario=None):
        if scenario is not None:
            batched_design.check(scenario)
            if dt != scenario.dt or log_every != scenario.log_every:
                raise UsageError("the design kernel runs at the scenario's dt and log_every")
            return batched_design.simulate_many(scenario, X0, P, n_logs, lib=batched_design.library(scenario, self.opt))
        if law not in batched.LAWS:
            raise UsageError(f"the batched kernel has no law '{law}'")
        return batched.simulate_many(law, X0, P, dt, n_logs, log_every, eps, lib=batched.library(law, self.opt))


def runner(opt: str = NATIVE_OPT) -> Runner:
    """The batched C runner of a study, its library built with the compiler options `opt`."""
    return Runner(opt)


def trajectory(sc, mode: str) -> Trajectory:
    """One run of a design through its batched kernel, logged as :func:`nnstab_sym.simulation.integrate.simulate`
    logs it (`nnstab simulate --backend batch`): a tracking design through :func:`.batched_design.trajectory`, the
    paper's base through :func:`.batched.trajectory`.

    Parameters
    ----------
    sc : Design
        The design.
    mode : str
        The controller (one of the design's ``controllers``).

    Returns
    -------
    Trajectory
        The logged run.
    """
    if sc.law == "tracking":
        return batched_design.trajectory(sc, mode)
    return batched.trajectory(sc, mode)
