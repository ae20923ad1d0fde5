"""Closed-loop scenario files (``scenarios/*.toml``): the move, the truth rig and its imperfections.

The *truth* is the rig of the scenario's parameter file, simulated by the model-consistent
truth plant or by the independent plant (:mod:`pamgen.sim.scenario_truth`).  The *controller* is
generated from the same file with the model-mismatch factors of ``[controller_mismatch]``
applied (e.g. mass +5 %), so a mismatch scenario tests robustness against a wrongly identified
model.
"""

from __future__ import annotations

import functools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pamgen.core.resources import scenario_dir
from pamgen.model.param_io import ParameterError, Violation, load_params, read_limited
from pamgen.model.parameters import RigParams
from pamgen.sim.scenario_truth import checked, validate_truth

_SCHEMA: dict[str, dict[str, tuple[type, str]]] = {
    "scenario": {
        "name": (str, ""),
        "description": (str, ""),
        "params": (str, "path"),
        "duration_s": (float, ">0"),
        "runs": (list, "on/off"),
        "outside_envelope": (bool, "flag"),
    },
    "move": {
        "z0_m": (float, ""),
        "z1_m": (float, ""),
        "t_start_s": (float, ">=0"),
        "v_max_m_per_s": (float, ">0"),
        "a_max_m_per_s2": (float, ">0"),
        "j_max_m_per_s3": (float, ">0"),
        "retarget": (list, "retarget"),
    },
    "controller_mismatch": {
        "mass": (float, ">0"),
        "area": (float, ">0"),
        "coulomb": (float, ">=0"),
        "viscous": (float, ">=0"),
        "deadzone": (float, ">=0"),
    },
}


@functools.lru_cache(maxsize=8)
def _load_params_cached(path: Path, _mtime_ns: int, _size: int) -> RigParams:
    return load_params(path)  # RigParams is frozen: one instance may be shared


class ScenarioError(ValueError):
    """An unusable scenario file; ``violations`` names every offending key."""

    def __init__(self, source: str, violations: list[Violation]) -> None:
        self.violations = violations
        lines = "\n".join(f"  - {v}" for v in violations)
        super().__init__(f"invalid scenario {source}:\n{lines}")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name, description : str
        Identification.
    params_path : Path
        Parameter file of the (true) rig.
    duration_s : float
        Simulated time, s.
    runs : tuple of str
        ``"on"`` (full controller) and/or ``"off"`` (outer loop off, static compensation only).
    move : dict
        ``z0_m, z1_m, t_start_s, v_max_m_per_s, a_max_m_per_s2, j_max_m_per_s3`` and
        ``retarget``: ``(time_s, target_m)`` pairs (empty by default); at each time the
        reference is re-planned from its current state to the new target.
    truth : dict
        ``model`` (``"consistent"`` or ``"independent"``), imperfections ``spool_tau_s,
        encoder_resolution_m, pressure_noise_Pa, seed``, optionally ``mass_step_time_s,
        mass_step_kg`` (else ``None``), the consistent truth's integration ``integrator``
        (``"dp54"``: adaptive Dormand-Prince 5(4) with tolerance ``rtol``, the default;
        ``"rk4"``: ``substeps`` fixed RK4 steps per sample), and ``effects``: the independent
        plant's effect tables with defaults filled in (``None`` for the consistent truth);
        see :mod:`pamgen.sim.scenario_truth`.
    mismatch : dict
        Factors applied to the controller's model: ``mass, area, coulomb, viscous, deadzone``.
    outside_envelope : bool
        The move may lie outside the rig's envelope (``pamgen simulate`` warns instead of
        refusing it): set by the failing-plant files of ``pamgen robustness``.
    """

    name: str
    description: str
    params_path: Path
    duration_s: float
    runs: tuple[str, ...]
    move: dict[str, Any]
    truth: dict[str, Any]
    mismatch: dict[str, float]
    outside_envelope: bool = False

    def truth_params(self) -> RigParams:
        """Parameters of the simulated rig (read and validated once per file version)."""
        st = self.params_path.stat()
        return _load_params_cached(self.params_path, st.st_mtime_ns, st.st_size)

    def controller_params(self) -> RigParams:
        """The controller's (possibly wrong) model of the rig."""
        # deferred: importing it at the top would load CasADi with this module
        from pamgen.model.truth.plant import scaled_params

        m = self.mismatch
        return scaled_params(
            self.truth_params(),
            mass=m["mass"],
            area=m["area"],
            coulomb=m["coulomb"],
            viscous=m["viscous"],
            deadzone=m["deadzone"],
        )

    @property
    def n_steps(self) -> int:
        """Number of control samples."""
        ts = self.truth_params().controller.sample_period_s
        return int(round(self.duration_s / ts))


def _check(sec: str, key: str, raw: Any, kind: type, rule: str, errs: list[Violation]) -> Any:
    name = f"{sec}.{key}"
    if rule == "retarget" or rule == "on/off":
        raw = checked(name, raw, kind, "", errs)
        if raw is None:
            return None
        if rule == "retarget":
            return _check_retarget(name, raw, errs)
        if not raw or any(r not in ("on", "off") for r in raw):
            errs.append(Violation(name, 'must be a non-empty list of "on" and/or "off"'))
        return raw
    return checked(name, raw, kind, rule, errs)


#: most re-targets a scenario may list (the C harness keeps them in a fixed array)
MAX_RETARGET = 8


def _check_retarget(name: str, raw: list[Any], errs: list[Violation]) -> list[tuple[float, float]]:
    """``[[t_s, z_m], ...]``: finite pairs, times strictly increasing, at most MAX_RETARGET."""
    out: list[tuple[float, float]] = []
    for i, item in enumerate(raw):
        ok = (
            isinstance(item, list)
            and len(item) == 2
            and all(
                isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
                for x in item
            )
        )
        if not ok:
            errs.append(Violation(f"{name}[{i}]", "must be a pair [time_s, target_m] of numbers"))
            return []
        out.append((float(item[0]), float(item[1])))
    if len(out) > MAX_RETARGET:
        errs.append(Violation(name, f"at most {MAX_RETARGET} re-targets"))
    if any(b[0] <= a[0] for a, b in zip(out, out[1:], strict=False)):
        errs.append(Violation(name, "times must be strictly increasing"))
    return out


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario by name (``fig5`` -> ``scenarios/fig5.toml``) or path.

    Parameters
    ----------
    name_or_path : str or Path
        Scenario name or file.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        For a missing file, bad TOML, missing/unknown keys or broken rules.
    """
    path = Path(name_or_path)
    if not path.suffix:
        path = scenario_dir() / f"{path}.toml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in scenario_dir().glob("*.toml")))
        raise ScenarioError(str(path), [Violation("<file>", f"no such scenario (known: {known})")])
    try:  # the parameter file's limits: regular file, 1 MiB, UTF-8, nesting
        raw = read_limited(path)
        text = raw.decode("utf-8")
        data = tomllib.loads(text)
    except ParameterError as exc:
        raise ScenarioError(str(path), exc.violations) from exc
    except UnicodeDecodeError as exc:
        rule = f"is not UTF-8 text (byte {exc.start}), so not TOML"
        raise ScenarioError(str(path), [Violation("<file>", rule)]) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), [Violation("<file>", f"not valid TOML: {exc}")]) from exc
    except (ValueError, RecursionError, MemoryError) as exc:
        why = str(exc).split(";")[0] or type(exc).__name__
        raise ScenarioError(str(path), [Violation("<file>", f"not usable TOML: {why}")]) from exc
    errs: list[Violation] = []
    vals: dict[str, dict[str, Any]] = {}
    for sec in data:
        if sec not in _SCHEMA and sec != "truth":
            errs.append(Violation(sec, "unknown section"))
    truth = validate_truth(data.get("truth"), errs)
    for sec, keys in _SCHEMA.items():
        raw = data.get(sec, {} if sec == "controller_mismatch" else None)
        if not isinstance(raw, dict):
            errs.append(Violation(sec, "missing section"))
            continue
        vals[sec] = {}
        for key in raw:
            if key not in keys:
                errs.append(Violation(f"{sec}.{key}", "unknown key"))
        for key, (kind, rule) in keys.items():
            if key not in raw:
                if rule == "retarget":
                    vals[sec][key] = []
                    continue
                if rule == "flag":
                    vals[sec][key] = False
                    continue
                if rule == "opt" or sec == "controller_mismatch":
                    vals[sec][key] = 1.0 if sec == "controller_mismatch" else None
                    continue
                errs.append(Violation(f"{sec}.{key}", "missing key"))
                continue
            vals[sec][key] = _check(sec, key, raw[key], kind, rule, errs)
    if not errs:
        rt = vals["move"]["retarget"]
        if rt and rt[0][0] < vals["move"]["t_start_s"]:
            errs.append(Violation("move.retarget", "times must be >= move.t_start_s"))
        params_path = (path.parent / vals["scenario"]["params"]).resolve()
        if not params_path.is_file():
            errs.append(Violation("scenario.params", f"no such parameter file {params_path}"))
    if errs:
        raise ScenarioError(str(path), errs)
    sc = vals["scenario"]
    return Scenario(
        sc["name"],
        sc["description"],
        params_path,
        sc["duration_s"],
        tuple(sc["runs"]),
        vals["move"],
        truth,
        vals["controller_mismatch"],
        bool(sc["outside_envelope"]),
    )
