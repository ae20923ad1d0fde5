"""Re-identification pipeline (``pamgen reidentify DATA``): data to verified C in one command.

Stages, each timed:

1. **identify** the data directory (:func:`pamgen.identify.identify_dir`), write the parameter
   file and the fit report;
2. **held-out validation** (:mod:`pamgen.identify.holdout`): the fits predict data they
   were not fitted to (ramps at unseen loads, valve runs at unseen voltages, friction at each
   load alone); beyond the stated bounds the pipeline fails;
3. **generate** the C controller from it (:func:`pamgen.codegen.generate.generate`);
4. **SIL**: compile the generated C (double) and compare its kernels with the Python reference
   controller of the same parameters on seeded random points (relative 1e-12, as
   ``tests/verify/test_sil_kernels.py``);
5. **fig5** (a regression check, not a validation: the robust loop absorbs parameter error):
   closed loop of the paper's Fig. 5 move, the generated controller against the *true*
   rig: ``DATA/true_params.toml`` when the data are synthetic, else the identified model itself
   (then the check only shows the controller works on its own model).  Bounds: dynamic error
   <= 1 mm, static <= 10 um, no fault.  The old controller (``--base``) runs the same loop for
   comparison;
6. **margins**: the loop analysis of ``pamgen analyze`` on the identified rig
   (:mod:`pamgen.sim.analysis.report`): the margins per operating point into ``analysis/``, and
   a warning in the summary and on stderr when the worst case breaks the stated bounds
   (:data:`pamgen.model.loop_bounds.BOUNDS`: gain margin 6 dB, phase margin 30 deg, a stable
   closed loop).  The generate stage then made the C with the bounds only warned about, and a
   further stage runs ``pamgen tune``'s choice on the identified file
   (:mod:`pamgen.identify.tune_offer`): the warning names the command and the margins it
   reaches;
7. **summary**: old vs new parameters and gains, errors against the true rig when known, the
   closed-loop metrics, the margins, the stage timings.

Everything is written into a staging directory; only when every stage passed it replaces
``--out`` (default ``out/reidentify/<data dir name>``) as a whole.  On any failure nothing
is overwritten and the exit code is 1 (2 for unusable data or parameter files).

Layout: the SIL and fig5 checks are in :mod:`pamgen.identify.reidentify_checks`, the two-file
scenario in :mod:`pamgen.identify.reidentify_scenario`, the summary text in
:mod:`pamgen.identify.summary`; this module runs the pipeline and re-exports the checks and
the scenario.
"""

from __future__ import annotations

import sys
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pamgen.codegen.outdir import (
    OutputError,
    check_replaceable,
    discard_staging,
    os_error,
    publish,
    staging_dir,
    user_paths,
    write_manifest,
)
from pamgen.core.background import Background, Worker
from pamgen.core.progress import StepFn, noop
from pamgen.core.resources import logical_name, reference_params_file
from pamgen.identify.io import IdentificationError
from pamgen.identify.reidentify_checks import (
    FIG5_BOUNDS,
    SIL_POINTS,
    SIL_REL,
    ReidentifyError,
    _build_sil,
    fig5_check,
    sil_check,
)
from pamgen.identify.reidentify_scenario import TwoRigScenario, two_rig_scenario
from pamgen.identify.reidentify_worker import (
    _WORKER_STATE,
    _margins_task,
    _plant_task,
    _plot_task,
    _prepare_worker,
    _report_task,
)
from pamgen.identify.simulated_data import read_true_effects
from pamgen.model.loop_bounds import BOUNDS
from pamgen.model.param_errors import Violation
from pamgen.model.param_io import ParameterError, load_params
from pamgen.model.parameters import RigParams

__all__ = [
    "DEFAULT_BASE",
    "FIG5_BOUNDS",
    "SIL_POINTS",
    "SIL_REL",
    "ReidentifyError",
    "ReidentifyResult",
    "TwoRigScenario",
    "fig5_check",
    "reidentify",
    "sil_check",
    "two_rig_scenario",
]

DEFAULT_BASE = reference_params_file()
#: the ``generator`` of the result directory's MANIFEST.json (what may be replaced)
GENERATOR = "pamgen reidentify"


#: progress steps of :func:`reidentify` (one per timed stage)
REIDENTIFY_STEPS = 9


@dataclass(frozen=True)
class ReidentifyResult:
    """Outcome of a successful :func:`reidentify`.

    Attributes
    ----------
    summary : str
        The printed summary (also ``summary.md``).
    params, base : RigParams
        Identified and base parameters.
    fig5 : dict
        ``{"new": metrics, "old": metrics}`` of the closed-loop check.
    sil : dict of str to float
        Largest error/tolerance per kernel comparison.
    stages : list of (str, float)
        Wall time of each stage, s.
    out_dir : Path
        Where the results are.
    holdout : list of HoldoutResult
        The held-out predictions.
    margins : dict
        The loop analysis (margins.json content).
    tune_offer : dict or None
        When the margins break a bound: what ``pamgen tune`` reaches
        (:func:`pamgen.identify.tune_offer.tune_offer`); else None.
    """

    summary: str
    params: RigParams
    base: RigParams
    fig5: dict[str, dict[str, float]]
    sil: dict[str, float]
    stages: list[tuple[str, float]]
    out_dir: Path
    holdout: list[Any] = field(default_factory=list)
    margins: dict[str, Any] = field(default_factory=dict)
    tune_offer: dict[str, Any] | None = None


class _Timer:
    """Wall time of each stage, in order."""

    def __init__(self, step: StepFn = noop) -> None:
        self.stages: list[tuple[str, float]] = []
        self.step = step

    def run(self, name: str, fn: Callable[[], Any]) -> Any:
        self.step(name)
        t0 = time.perf_counter()
        try:
            return fn()
        except Exception as exc:
            if isinstance(
                exc, ReidentifyError | ParameterError | IdentificationError | OutputError
            ):
                raise
            raise ReidentifyError(f"stage '{name}' failed: {type(exc).__name__}: {exc}") from exc
        finally:
            self.stages.append((name, time.perf_counter() - t0))


def _true_effects(data: Path) -> Any:
    """The effects a synthetic dataset was made with (``true_effects.toml``), or None."""
    f = data / "true_effects.toml"
    if not f.is_file():
        return None

    return read_true_effects(f)


def reidentify(
    data_dir: str | Path,
    out_dir: str | Path | None = None,
    base_path: str | Path = DEFAULT_BASE,
    step: StepFn = noop,
) -> ReidentifyResult:
    """Run identify -> generate -> SIL -> fig5 -> summary; replace ``out_dir`` on success.

    Parameters
    ----------
    data_dir : str or Path
        Measurement files (``docs/identification.md``); a ``true_params.toml`` there is the
        true rig of synthetic data.
    out_dir : str or Path, optional
        Result directory (default ``out/reidentify/<data dir name>``): ``params.toml``,
        ``generated/``, ``report/``, ``fig5.png``, ``summary.md``.
    base_path : str or Path
        The base (old) parameter file.
    step : callable, optional
        Progress callback, called :data:`REIDENTIFY_STEPS` times.

    Returns
    -------
    ReidentifyResult
        Summary, parameters, closed-loop metrics, SIL errors, stage timings.

    Raises
    ------
    IdentificationError, ParameterError
        Unusable data or base file.
    OutputError
        An ``out_dir`` holding files reidentify did not write (refused before the work), or an
        operating-system error writing it.
    ReidentifyError
        A failed stage; ``out_dir`` is left as it was.
    """
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.identify.summary import reidentify_summary

    # deferred: importing it at the top would load SciPy, CasADi with this module
    from pamgen.identify.tune_offer import offer_lines, tune_offer

    # deferred: importing it at the top would load SciPy, CasADi with this module
    from pamgen.identify.write import identify_to_file

    data, base_path = Path(data_dir), Path(base_path)
    out = Path(out_dir) if out_dir is not None else Path("out") / "reidentify" / data.resolve().name
    out = out.resolve()
    check_replaceable(out, (GENERATOR,), "pamgen reidentify")  # fail before the work
    stage = staging_dir(out, GENERATOR)
    timer = _Timer(step)
    # the figures and the loop analysis need only the identification: a worker forked at the
    # start of the identify stage imports Matplotlib and the analysis on the other core while
    # this process identifies, draws the muscle's and the load's fits while the valve is
    # fitted, then the rest of the report (and forks the margins off) while this process
    # validates, generates and simulates, and fig5.png last; forked after the
    # identification's own imports (SciPy's optimize: 0.6 s), which both need
    box: dict[str, Any] = {}
    params = stage / "params.toml"

    def identify_stage() -> Any:
        import pamgen.identify.pipeline  # noqa: F401

        w = box["worker"] = Worker(_prepare_worker)
        return identify_to_file(
            data, params, base_path, on_plant_fits=lambda f: w.submit(_plant_task, f, stage)
        )

    try:
        ident = timer.run("identify", identify_stage)
        w: Worker = box["worker"]
        w.submit(_report_task, ident, stage)
        held = timer.run("held-out validation", lambda: _holdout(ident))
        gen = stage / "generated"
        # named as they will be once published, not by the staging directory's name
        final = logical_name(out / "params.toml")
        timer.run("generate", lambda: _generate(params, gen, final))
        sil_box: dict[str, Any] = {}
        thread = threading.Thread(target=_build_sil, args=(gen, sil_box))
        thread.start()  # the compiler runs while the closed loop is built and simulated
        truth_path = data / "true_params.toml"
        truth = truth_path if truth_path.is_file() else None
        effects = _true_effects(data) if truth is not None else None
        fig5 = timer.run(
            "fig5 (C loop, new and old)",
            lambda: fig5_check(truth or params, params, gen, base_path, effects),
        )
        w.submit(
            _plot_task,
            fig5["new_result"],
            stage / "fig5.png",
            "fig5 against the true rig, identified controller",
            ident.params.gas.ambient_pressure_Pa,
        )

        def sil_stage() -> dict[str, float]:
            thread.join()
            if "error" in sil_box:
                raise sil_box["error"]
            return sil_check(sil_box["cc"], ident.params)

        sil = timer.run("SIL (compile overlapped with fig5)", sil_stage)

        def report_wait() -> None:
            w.result()  # the figures of the plant fits, then the rest of the report
            w.result()

        timer.run(_bg_name("identification report", w, "identify"), report_wait)
        timer.run(_bg_name("plots", w, "fig5"), w.result)
        w.submit(_margins_task)
        margins = timer.run(_bg_name("margins (loop analysis)", w, "identify"), w.result)
        box.pop("worker").close()
        # what pamgen tune would reach, named in the summary when a bound breaks (a stage
        # either way: the progress bar counts its declared steps)
        broken = bool(margins["bounds_broken"])
        offer = timer.run(
            "tune (a bound is broken)" if broken else "tune (not needed: the bounds hold)",
            lambda: tune_offer(params, gen) if broken else None,
        )
        text = reidentify_summary(
            data,
            out,
            load_params(truth) if truth is not None else None,
            ident.base,
            ident.params,
            fig5,
            sil,
            SIL_POINTS,
            timer.stages,
            FIG5_BOUNDS,
            held,
            ident.effect_values(),
            ident.findings,
        )
        text += _margins_section(margins, offer, str(out / "params.toml"))
        try:
            (stage / "summary.md").write_text(text)
        except OSError as exc:
            raise os_error(out, exc, "write the summary") from exc
        write_manifest(stage, GENERATOR)
        publish(stage, out, (GENERATOR,), "pamgen reidentify")
    except (IdentificationError, ParameterError, OutputError, ReidentifyError, OSError) as exc:
        # the work happens in a staging directory beside OUT: name the user's paths
        new = _in_user_paths(exc, stage, out)
        if new is None:
            raise
        raise new from exc
    finally:
        if "worker" in box:  # a failed stage: stop the worker (and its children) first
            box["worker"].cancel()
        _WORKER_STATE.clear()
        discard_staging(stage)
    if margins["bounds_broken"]:
        print(
            "warning: the identified rig's loop margins break the bounds: "
            + "; ".join(margins["bounds_broken"])
            + f" (see {out / 'summary.md'}); "
            + " ".join(offer_lines(offer or {}, str(out / "params.toml"))),
            file=sys.stderr,
        )
    return ReidentifyResult(
        text,
        ident.params,
        ident.base,
        {k: fig5[k] for k in ("new", "old")},
        sil,
        timer.stages,
        out,
        held,
        margins,
        offer,
    )


def _in_user_paths(exc: BaseException, stage: Path, out: Path) -> BaseException | None:
    """The same error with the staging directory's paths replaced by ``out``'s (None: unchanged).

    An :class:`OSError` becomes an :class:`OutputError` naming ``out``.
    """

    def fix(text: str) -> str:
        return user_paths(text, stage, out)

    new: BaseException
    if isinstance(exc, IdentificationError):
        new = IdentificationError(fix(exc.source), fix(exc.problem))
    elif isinstance(exc, ParameterError):
        new = ParameterError(
            fix(exc.source), [Violation(v.key, fix(v.rule)) for v in exc.violations]
        )
    elif isinstance(exc, OutputError | ReidentifyError):
        new = type(exc)(fix(str(exc)))
    elif isinstance(exc, OSError):
        new = OutputError(fix(str(os_error(out, exc, "write the results"))))
    else:
        return None
    return None if str(new) == str(exc) and type(new) is type(exc) else new


def _holdout(ident: Any) -> list[Any]:
    """Run the held-out predictions; raise :class:`ReidentifyError` beyond their bounds."""
    # deferred: importing it at the top would load SciPy, CasADi with this module
    from pamgen.identify.holdout import holdout

    res = holdout(ident)
    bad = [r for r in res if not r.ok]
    if bad:
        raise ReidentifyError(
            "held-out validation failed (the identified model does not predict data it was not "
            "fitted to): " + "; ".join(f"{r.name} ({r.held_out}): {r.detail}" for r in bad)
        )
    return res


def _bg_name(name: str, bg: Background | Worker, since: str) -> str:
    """A stage's name in the timings: a forked one's time is the wait for it."""
    return f"{name} (in parallel since {since}; wait)" if bg.forked else name


def _margins_section(
    margins: dict[str, Any], offer: dict[str, Any] | None = None, params_name: str = "params.toml"
) -> str:
    """The summary's section on the loop margins (and, when a bound breaks, tune's offer)."""
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.sim.analysis.report import summary_lines

    lines = ["", "## Loop margins (pamgen analyze)", ""]
    lines += ["```", *summary_lines(margins), "```", ""]
    if margins["bounds_broken"]:
        lines.append(
            "**Warning:** the worst case breaks the bounds (gain margin >= "
            f"{BOUNDS['gain_margin_dB']:g} dB, phase margin >= {BOUNDS['phase_margin_deg']:g} deg, "
            "a stable closed loop): " + "; ".join(margins["bounds_broken"]) + ". "
            "Details: analysis/margins.json, docs/analysis.md.  The generated C was made with "
            "the bounds only warned about (`pamgen generate` refuses this file without "
            "--warn-margins)."
        )
        if offer is not None:
            # deferred: importing it at the top would load SciPy, CasADi with this module
            from pamgen.identify.tune_offer import offer_lines as offer_text

            lines += ["", *offer_text(offer, params_name)]
    else:
        lines.append("The margins hold the bounds at every analysed operating point.")
    return "\n".join(lines) + "\n"


def _generate(params: Path, gen: Path, params_name: str) -> None:
    """The generate stage, with the margin bounds warned about, the warning not repeated.

    A rig that breaks a bound is generated; the margins stage reports it, and what
    ``pamgen tune`` reaches.
    """
    # deferred: importing them at the top would load CasADi, Jinja2 with this module
    from pamgen.codegen.generate import generate
    from pamgen.model.margin_gate import MarginWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MarginWarning)
        generate(params, gen, params_name=params_name, margins="warn")
