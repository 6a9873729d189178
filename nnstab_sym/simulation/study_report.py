"""The output set of a study (`nnstab study`): the run's table, report and figures composed after the compute
(:mod:`.study` runs and tabulates, :mod:`.study_figures` draws; this module puts them together)."""

from __future__ import annotations

from . import study_figures
from .study import StudyResult, _scenario_toml, csv_text, report_md, worst_runs


def files(r: StudyResult, out_name: str = "<out>") -> dict[str, str | bytes]:
    """The output set of a study in memory: report.md, results.csv, figures, worst/run-<i>.toml.

    Parameters
    ----------
    r : StudyResult
        A study's runs (:func:`nnstab_sym.simulation.study.run`).
    out_name : str
        The output folder as the report names it (in the replay commands).

    Returns
    -------
    dict
        File name -> text or PNG bytes.
    """
    out: dict[str, str | bytes] = {"results.csv": csv_text(r)}
    figs = study_figures.render(r)
    out |= figs
    for i in worst_runs(r):
        out[f"worst/run-{i}.toml"] = _scenario_toml(r, i)
    out["report.md"] = report_md(r, sorted(figs), out_name)
    return out
