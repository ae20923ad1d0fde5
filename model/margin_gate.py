"""The margin gate of ``pamgen generate``: the linearised loop's margins against the bounds.

:func:`loop_verdict` linearises the loop of a parameter set at every operating point of the
analysis grid (:func:`pamgen.model.loop_margins.analyze_params`: the generated controller's
graphs, the truth plant with the 3 ms spool lag, the zero-order hold, one sample of computation
delay) and states which bounds (:data:`pamgen.model.loop_bounds.BOUNDS`: gain margin >= 6 dB,
phase margin >= 30 deg, a stable closed loop at every point) the worst case breaks.  NumPy
and SciPy only: python-control is not needed.

:func:`check_margins` turns a broken bound into a :class:`MarginError` (a
:class:`~pamgen.model.param_errors.ParameterError`: exit code 2, naming the pole keys and each
broken bound with where it breaks) or, with ``policy="warn"``, a :class:`MarginWarning`.

The verdict is a pure function of the parameter set, the model's sources and the library
versions; it is kept in the on-disk cache under a key of all three
(:func:`pamgen.model.derivation_cache.cached`), so a second ``generate`` of the same file does
not linearise again.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

from pamgen.model.derivation_cache import cached, model_sources
from pamgen.model.loop_bounds import BOUNDS, point_margins, within_bounds, worst_case
from pamgen.model.loop_types import LoopSettings
from pamgen.model.param_errors import ParameterError, ParameterWarning, Violation
from pamgen.model.param_write import dump_params
from pamgen.model.parameters import RigParams

if TYPE_CHECKING:  # the analysis (SciPy) is imported only where a verdict is computed
    from pamgen.model.loop_margins import OperatingResult

#: what a broken bound does: ``error`` raises :class:`MarginError`, ``warn`` warns
Policy = Literal["error", "warn"]
#: the keys a broken margin names: the design's poles, what ``pamgen tune`` chooses
POLE_KEYS = (
    "controller.tracking_poles_per_s",
    "controller.observer_poles_per_s",
    "controller.velocity_observer_pole_per_s",
)
#: sub-directory of the cache directory the verdicts are kept in
CACHE_SUB = "margins"


class MarginError(ParameterError):
    """A design whose linearised loop breaks the stated margin bounds."""


class MarginWarning(ParameterWarning):
    """A design that breaks the margin bounds, generated anyway (``--warn-margins``)."""


@dataclass(frozen=True)
class LoopVerdict:
    """The worst case of the margins over the analysed points and the bounds it breaks.

    Attributes
    ----------
    worst : dict
        :func:`pamgen.model.loop_bounds.worst_case` of the analysed points.
    broken : list of str
        :func:`pamgen.model.loop_bounds.within_bounds` (empty: every bound holds).
    analysed, skipped : int
        Operating points analysed, and skipped (outside the envelope or the linear region).
    """

    worst: dict[str, Any]
    broken: list[str]
    analysed: int
    skipped: int

    @property
    def holds(self) -> bool:
        """Every bound holds."""
        return not self.broken

    def summary(self) -> str:
        """One line: the worst phase and gain margins and where the loop was analysed."""
        pm, gm = self.worst.get("phase_margin_deg"), self.worst.get("gain_margin_dB")
        parts = [
            f"phase margin {pm['value']:.1f} deg" if pm else "no phase margin",
            f"gain margin {gm['value']:.1f} dB" if gm else "no gain margin",
        ]
        return (
            ", ".join(parts)
            + f" (worst of {self.analysed} operating points; bounds >= "
            + f"{BOUNDS['phase_margin_deg']:g} deg, >= {BOUNDS['gain_margin_dB']:g} dB)"
        )


def verdict_of(results: list[OperatingResult]) -> dict[str, Any]:
    """The verdict of analysed operating points (:func:`loop_verdict`'s, as a plain dict).

    Points outside the envelope or the linear region are left out; a point whose margins could
    not be computed breaks the bounds (they are not verified there); no analysable point at all
    breaks them too.
    """
    pts = [point_margins(r) for r in results if r.margins is not None or r.failed]
    worst = worst_case(pts)
    broken = within_bounds(worst)
    analysed = sum(r.margins is not None for r in results)
    if not analysed:
        reasons = sorted({r.skipped for r in results if r.skipped})
        broken = ["the loop could not be linearised at any operating point: " + "; ".join(reasons)]
    return {
        "worst": worst,
        "broken": broken,
        "analysed": analysed,
        "skipped": len(results) - analysed,
    }


def _verdict(params: RigParams, settings: LoopSettings) -> dict[str, Any]:
    # here, not at the top: the analysis imports SciPy (0.3-0.5 s), which a cached verdict
    # (every generate of an unchanged file) does not need
    from pamgen.model.loop_margins import analyze_params

    return verdict_of(analyze_params(params, settings))


def loop_verdict(params: RigParams, settings: LoopSettings | None = None) -> LoopVerdict:
    """The margins of ``params``' loop over the analysis grid, against :data:`BOUNDS`.

    Parameters
    ----------
    params : RigParams
        A validated parameter set.
    settings : LoopSettings, optional
        Spool lag, computation delay, plant substeps (default: those of ``pamgen analyze``).

    Returns
    -------
    LoopVerdict
        The worst case and the broken bounds.
    """
    settings = settings or LoopSettings()
    salt = (dump_params(params) + repr(settings) + repr(sorted(BOUNDS.items()))).encode()
    data = cached(
        "margin-verdict",
        model_sources(),
        lambda: _verdict(params, settings),
        ("casadi", "numpy", "scipy"),
        lambda d: json.dumps(d).encode(),
        lambda b: json.loads(b.decode()),
        salt=salt,
        sub=CACHE_SUB,
    )
    return LoopVerdict(data["worst"], list(data["broken"]), data["analysed"], data["skipped"])


def margin_violations(verdict: LoopVerdict, source: str) -> list[Violation]:
    """The broken bounds as violations of the pole keys, with what to do about them."""
    keys = ", ".join(POLE_KEYS)
    advice = (
        f"`pamgen tune {source} --out TUNED.toml` chooses poles that meet them "
        "(docs/analysis.md); `pamgen generate --warn-margins` generates anyway"
    )
    return [
        Violation(keys, f"the linearised loop breaks a margin bound: {b}; {advice}")
        for b in verdict.broken
    ]


def check_margins(
    params: RigParams,
    source: str,
    policy: Policy = "error",
    settings: LoopSettings | None = None,
) -> LoopVerdict:
    """The margin gate: raise (or warn) when the loop of ``params`` breaks a bound.

    Parameters
    ----------
    params : RigParams
        A validated parameter set.
    source : str
        The parameter file's name, for the message.
    policy : {"error", "warn"}
        ``error``: raise :class:`MarginError`; ``warn``: issue a :class:`MarginWarning` per
        broken bound and return.
    settings : LoopSettings, optional
        As :func:`loop_verdict`.

    Returns
    -------
    LoopVerdict
        The verdict (every bound holds unless ``policy`` is ``warn``).

    Raises
    ------
    MarginError
        A bound is broken and ``policy`` is ``error``.
    """
    if policy not in ("error", "warn"):
        raise ValueError(f"policy must be 'error' or 'warn', got {policy!r}")
    verdict = loop_verdict(params, settings)
    if verdict.holds:
        return verdict
    violations = margin_violations(verdict, source)
    if policy == "error":
        raise MarginError(source, violations)
    for v in violations:
        warnings.warn(f"{source}: {v}", MarginWarning, stacklevel=2)
    return verdict
