"""The tasks of ``pamgen reidentify``'s worker process (:class:`pamgen.core.background.Worker`).

The worker is forked at the start of the identify stage: it imports Matplotlib and the loop
analysis while the parent identifies (:func:`_prepare_worker`), draws the area, volume and
friction figures while the valve is fitted (:func:`_plant_task`), then the rest of the
identification report while a child of its own runs the loop analysis (:func:`_report_task`),
fig5.png (:func:`_plot_task`) and last the margins' plots (:func:`_margins_task`). Without a
fork (``PAMGEN_NO_BACKGROUND=1``, one core) the same functions run in the parent, in turn.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

from pamgen.codegen.outdir import os_error
from pamgen.core.background import Background, stop_with_worker
from pamgen.core.figure_io import bare_figure
from pamgen.model.parameters import RigParams
from pamgen.sim.report import plot_tracking

#: the worker's state: the margins child and the figures drawn so far (in the worker
#: process; in this one when nothing is forked)
_WORKER_STATE: dict[str, Any] = {}


def _prepare_worker() -> None:
    """The worker's imports (Matplotlib, the report, the analysis) and a first drawn text.

    Runs in the forked worker while the caller identifies; the first text drawn loads the
    font and the first PNG written loads the encoder, once for the worker and its child.
    """
    # deferred: importing it at the top would load Matplotlib with this module
    import matplotlib

    matplotlib.use("Agg")
    import pamgen.identify.report  # noqa: F401 - the identification's classes
    import pamgen.sim.analysis.report  # noqa: F401 - the margins stage's
    import pamgen.sim.plots  # noqa: F401

    fig = bare_figure(1.0, 1.0, left=0.3, right=0.1, top=0.1, bottom=0.3)
    fig.subplots().set_xlabel("z [m]")
    fig.savefig(io.BytesIO(), format="png", dpi=10)


def _plant_task(fits: Any, stage: Path) -> None:
    """The worker's first task, while the caller fits the valve: area, volume, friction PNGs."""
    # deferred: importing it at the top would load SciPy, CasADi with this module
    from pamgen.identify.report import plot_plant_fits

    out = stage / "report"
    try:
        _WORKER_STATE["drawn"] = plot_plant_fits(fits, out)
    except OSError as exc:
        raise os_error(out, exc, "write the report") from exc


def _report_task(ident: Any, stage: Path) -> None:
    """Fork the loop analysis off, then draw the rest of the identification report."""
    params = ident.params
    bg = Background(lambda: _margins_analysis(params, stage / "analysis"))
    _WORKER_STATE["margins"] = stop_with_worker(bg)
    _report(ident, stage / "report", _WORKER_STATE.pop("drawn", None))


def _plot_task(result: Any, path: Path, title: str, p0_Pa: float) -> None:
    """fig5.png of the new controller's closed loop."""
    try:
        plot_tracking(result, path, title, p0_Pa)
    except OSError as exc:
        raise os_error(path.parent, exc, f"write {path.name}") from exc


def _margins_task() -> dict[str, Any]:
    """The worker's last task: the analysis child's result, then its plots.

    The Bode plot (the costliest) is drawn by a second child beside the other two: nothing
    else is left to run by then, so both cores draw.
    """
    report, results, out = _WORKER_STATE.pop("margins").result()
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.sim.analysis.report import PLOT_NAMES

    title = "identified rig"
    bode = stop_with_worker(Background(lambda: _plots(results, out, title, PLOT_NAMES[:1])))
    _plots(results, out, title, PLOT_NAMES[1:])
    bode.result()
    return report


def _plots(results: Any, out: Path, title: str, names: Any) -> None:
    """The margins' plots; an operating-system error (a full disk) names ``out``."""
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.sim.analysis.report import plot_all

    try:
        plot_all(results, out, title, names)
    except OSError as exc:
        raise os_error(out, exc, "write the loop analysis' plots") from exc


def _report(ident: Any, out: Path, drawn: Any = None) -> None:
    """The identification report (``pamgen identify --report``) into ``out``."""
    # deferred: importing it at the top would load SciPy, CasADi with this module
    from pamgen.identify.report import write_report

    try:
        write_report(ident, out, drawn)
    except OSError as exc:
        raise os_error(out, exc, "write the report") from exc


def _margins_analysis(params: RigParams, out: Path) -> tuple[dict[str, Any], Any, Path]:
    """The loop analysis of the identified rig: margins.json into ``out``; and what to plot."""
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.sim.analysis.report import analysis_report

    report, results = analysis_report(params, "params.toml (identified)")
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "margins.json").write_text(json.dumps(report, indent=2) + "\n")
    except OSError as exc:
        raise os_error(out, exc, "write margins.json") from exc
    return report, results, out
