"""Hostile parameter files: a named catalogue and a hypothesis strategy, shared by the tests.

Everything here depends only on the standard library (hypothesis only inside
:func:`hostile_files`), so that ``tools/hostile_report.py`` can run the same catalogue against
an older pamgen (the "before" column of the adversarial table) as well as the current one.

A case is a function ``make(dir) -> path`` that writes one file (or a FIFO, a directory, ...)
into ``dir`` and returns what to pass as ``--params``.  The catalogue has

* the file-level attacks (non-regular files, size, encoding, nesting, huge integers);
* the cases of issue 13 (values that used to crash, hang or be silently wrong);
* a sweep of every real field through extreme values (subnormal, tiny, huge, zero, NaN, inf,
  wrong types);
* edge files *inside* the documented ranges, which must give a usable result.
"""

from __future__ import annotations

import copy
import json
import math
import os
import random
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
#: the file every case mutates; PAMGEN_HOSTILE_BASE names another (an older pamgen's own
#: reference file, whose schema that version reads: tools/hostile_report.py "before" figures)
REFERENCE = Path(os.environ.get("PAMGEN_HOSTILE_BASE", REPO / "params" / "reference_rig.toml"))


# ------------------------------------------------------------------------ tiny TOML writer
def toml_value(v: Any) -> str:
    """One TOML value (floats round-trip; nan/inf as TOML writes them)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def toml_dumps(data: dict[str, Any]) -> str:
    """Top-level scalars first, then one ``[table]`` per dict."""
    lines = [f"{k} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for sec, body in data.items():
        if isinstance(body, dict):
            lines += ["", f"[{sec}]", *(f"{k} = {toml_value(v)}" for k, v in body.items())]
    return "\n".join(lines) + "\n"


def reference_data() -> dict[str, Any]:
    """The parsed reference rig."""
    return tomllib.loads(REFERENCE.read_text(encoding="utf-8"))


def real_fields() -> list[tuple[str, str, int | None]]:
    """(section, key, index) of every real scalar of the reference file (arrays element-wise)."""
    out: list[tuple[str, str, int | None]] = []
    for sec, body in reference_data().items():
        for key, val in body.items():
            if isinstance(val, list):
                out += [(sec, key, i) for i in range(len(val))]
            elif isinstance(val, float):
                out.append((sec, key, None))
    return out


def field_name(sec: str, key: str, idx: int | None) -> str:
    """``section.key`` or ``section.key[i]``."""
    return f"{sec}.{key}" if idx is None else f"{sec}.{key}[{idx}]"


def set_field(data: dict[str, Any], sec: str, key: str, idx: int | None, value: Any) -> None:
    """Set one (possibly array-element) value of a parsed file in place."""
    if idx is None:
        data[sec][key] = value
    else:
        data[sec][key][idx] = value


# ------------------------------------------------------------------------------ the cases
Make = Callable[[Path], Path]


@dataclass(frozen=True)
class HostileCase:
    """One hostile input: its id, the group it belongs to and how it is written."""

    id: str
    group: str
    make: Make


def _text(name: str, text: str | bytes) -> Make:
    def make(d: Path) -> Path:
        f = d / name
        if isinstance(text, bytes):
            f.write_bytes(text)
        else:
            f.write_text(text, encoding="utf-8")
        return f

    return make


def _mutated(mutate: Callable[[dict[str, Any]], None]) -> Make:
    def make(d: Path) -> Path:
        data = copy.deepcopy(reference_data())
        mutate(data)
        f = d / "rig.toml"
        f.write_text(toml_dumps(data), encoding="utf-8")
        return f

    return make


def _replace(old: str, new: str) -> Make:
    """The reference text with one textual replacement (for values no writer produces)."""

    def make(d: Path) -> Path:
        text = REFERENCE.read_text(encoding="utf-8")
        if old not in text:
            raise ValueError(f"{old!r} not in the reference file")
        f = d / "rig.toml"
        f.write_text(text.replace(old, new, 1), encoding="utf-8")
        return f

    return make


def _fifo(d: Path) -> Path:
    f = d / "fifo.toml"
    os.mkfifo(f)
    return f


def _directory(d: Path) -> Path:
    f = d / "dir.toml"
    f.mkdir()
    return f


def _setv(dotted_values: dict[tuple[str, str, int | None], Any]) -> Make:
    def mutate(data: dict[str, Any]) -> None:
        for (sec, key, idx), v in dotted_values.items():
            set_field(data, sec, key, idx, v)

    return _mutated(mutate)


def file_cases() -> list[HostileCase]:
    """Attacks on the file itself: kind, size, encoding, syntax, nesting, huge integers."""
    ref = REFERENCE.read_text(encoding="utf-8")
    g = "file"
    return [
        HostileCase("fifo", g, _fifo),
        HostileCase("dev-zero", g, lambda d: Path("/dev/zero")),
        HostileCase("dev-null", g, lambda d: Path("/dev/null")),
        HostileCase("directory", g, _directory),
        HostileCase("missing", g, lambda d: d / "no-such-file.toml"),
        HostileCase("huge-comment-file", g, _text("big.toml", ref + "#" * (4 << 20) + "\n")),
        HostileCase("binary-garbage", g, _text("bin.toml", bytes(range(256)) * 16)),
        HostileCase("nul-bytes", g, _text("nul.toml", ref.encode() + b"\0\0\0")),
        HostileCase("not-utf8", g, _text("latin1.toml", "# Grad \xb0C\n".encode("latin-1"))),
        HostileCase("utf8-bom", g, _text("bom.toml", "\ufeff" + ref)),
        HostileCase("empty", g, _text("empty.toml", "")),
        HostileCase("truncated", g, _text("half.toml", ref[: len(ref) // 2])),
        HostileCase("deep-arrays", g, _text("deep.toml", "a = " + "[" * 5000 + "]" * 5000)),
        HostileCase(
            "deep-inline-tables", g, _text("deept.toml", "a = " + "{b = " * 3000 + "1" + "}" * 3000)
        ),
        HostileCase("deep-but-unclosed", g, _text("deepu.toml", "a = " + "[" * 100000)),
        HostileCase("int-5001-digits", g, _replace("mass_kg = 90.0", "mass_kg = " + "9" * 5001)),
        HostileCase("int-4000-digits", g, _replace("mass_kg = 90.0", "mass_kg = " + "9" * 4000)),
        HostileCase(
            "int-400-digits-integer-key",
            g,
            _replace("flow_law = 0 ", "flow_law = " + "9" * 400 + " "),
        ),
        HostileCase(
            "int-2e63-integer-key", g, _replace("flow_law = 0 ", "flow_law = " + str(2**63) + " ")
        ),
        HostileCase("float-overflow-literal", g, _replace("mass_kg = 90.0", "mass_kg = 1e400")),
        HostileCase(
            "long-string-value", g, _replace("mass_kg = 90.0", 'mass_kg = "' + "x" * 100000 + '"')
        ),
        HostileCase("duplicate-key", g, _text("dup.toml", ref + "\n[gas]\nT_K = 300.0\n")),
        HostileCase("array-of-tables", g, _text("aot.toml", ref.replace("[load]", "[[load]]", 1))),
        HostileCase("crlf", g, _text("crlf.toml", ref.replace("\n", "\r\n"))),
        HostileCase("date-value", g, _replace("mass_kg = 90.0", "mass_kg = 1979-05-27")),
    ]


def issue_cases() -> list[HostileCase]:
    """The parameter-file findings of issue 13 (crashes, hangs, silently wrong results)."""
    g = "issue"
    vol = [1e308, 1e308, 1e308, 1e308]
    return [
        HostileCase("area-c5-5e-324", g, _setv({("muscle", "area_coeffs", 5): 5e-324})),
        HostileCase(
            "volume-all-1e308", g, _mutated(lambda d: d["muscle"].update(volume_coeffs=vol))
        ),
        HostileCase("mass-5e-324", g, _setv({("load", "mass_kg", None): 5e-324})),
        HostileCase(
            "observer-pole-2e6",
            g,
            _mutated(lambda d: d["controller"].update(observer_poles_per_s=[-2e6, -100.0])),
        ),
        HostileCase(
            "sample-period-1e-300", g, _setv({("controller", "sample_period_s", None): 1e-300})
        ),
        HostileCase("coulomb-1e300", g, _setv({("load", "coulomb_friction_N", None): 1e300})),
        HostileCase("kp-tiny", g, _setv({("controller", "force_loop_gain_per_s", None): 1e-300})),
        HostileCase("zero-shift-1e-300", g, _setv({("valve", "zero_shift_V", None): 1e-300})),
        HostileCase("deadzone-1e-300", g, _setv({("valve", "deadzone_halfwidth_V", None): 1e-300})),
        HostileCase("z-min-1e-300", g, _setv({("controller", "z_min_m", None): 1e-300})),
        HostileCase("area-c3-1e-300", g, _setv({("muscle", "area_coeffs", 3): 1e-300})),
        HostileCase(
            "viscous-1e-300", g, _setv({("load", "viscous_friction_Ns_per_m", None): 1e-300})
        ),
        HostileCase("safe-voltage-1e-40", g, _mutated(_safe_tiny)),
    ]


def _safe_tiny(d: dict[str, Any]) -> None:
    d["valve"]["zero_shift_V"] = 0.0
    d["valve"]["safe_voltage_V"] = 1e-40


#: values every real field is swept through
SWEEP_VALUES: tuple[tuple[str, Any], ...] = (
    ("subnormal-double", 5e-324),
    ("tiny", 1e-300),
    ("subnormal-float", 1e-40),
    ("huge", 1e300),
    ("max-double", 1.7976931348623157e308),
    ("neg-huge", -1e300),
    ("zero", 0.0),
    ("nan", math.nan),
    ("inf", math.inf),
)


def sweep_cases(values: tuple[tuple[str, Any], ...] = SWEEP_VALUES) -> list[HostileCase]:
    """Every real field (array elements included) set to each extreme value, one at a time."""
    out = []
    for sec, key, idx in real_fields():
        for label, v in values:
            cid = f"{field_name(sec, key, idx)}={label}"
            out.append(HostileCase(cid, "sweep", _setv({(sec, key, idx): v})))
    return out


def type_cases() -> list[HostileCase]:
    """Wrong TOML types in every section (a string, a boolean, a table, a nested array)."""
    out = []
    for sec, key, idx in real_fields():
        if idx not in (None, 0):
            continue
        for label, v in (
            ("string", "1.0"),
            ("bool", True),
            ("table", {"v": 1.0}),
            ("nested", [[1.0]]),
        ):
            target = (sec, key, None) if label == "table" or idx is None else (sec, key, idx)
            out.append(HostileCase(f"{field_name(*target)}={label}", "types", _setv({target: v})))
    return out


#: documented plausible ranges that edge files probe from the inside (value, tolerance)
EDGES: tuple[tuple[tuple[str, str, int | None], float], ...] = (
    (("load", "mass_kg", None), 0.01),
    (("load", "coulomb_friction_N", None), 0.0),
    (("load", "viscous_friction_Ns_per_m", None), 0.0),
    (("load", "viscous_friction_Ns_per_m", None), 1.0e5),
    (("load", "friction_tanh_velocity_m_per_s", None), 1.0e-6),
    (("load", "friction_tanh_velocity_m_per_s", None), 0.1),
    (("valve", "area_gain_m2_per_V", None), 1.0e-9),
    (("valve", "area_gain_m2_per_V", None), 1.0e-4),
    (("valve", "blend_width_V", None), 1.0e-4),
    (("valve", "spool_time_constant_s", None), 0.0),
    (("valve", "spool_time_constant_s", None), 0.1),
    (("controller", "sample_period_s", None), 1.0e-5),
    (("controller", "force_loop_gain_per_s", None), 1.0),
    (("controller", "force_loop_gain_per_s", None), 999.0),
    (("controller", "friction_comp_velocity_m_per_s", None), 1.0e-6),
    (("controller", "friction_comp_velocity_m_per_s", None), 1.0),
    (("controller", "velocity_observer_pole_per_s", None), -0.01),
    (("controller", "velocity_observer_pole_per_s", None), -1.0e4),
    (("controller", "pressure_valid_max_Pa", None), 1.0e7),
    (("gas", "supply_pressure_Pa", None), 2.0e6),
)


#: a 1/1000 scale of the reference rig (muscle volume and area, load, friction and valve):
#: the same pressures, speeds and rates, with values at the small ends of their ranges
MICRO_RIG: dict[tuple[str, str, int | None], float] = {
    ("load", "mass_kg", None): 0.09,
    ("load", "coulomb_friction_N", None): 0.01,
    ("load", "viscous_friction_Ns_per_m", None): 0.03,
    ("valve", "area_gain_m2_per_V", None): 4.5e-9,
}
#: edge values that only a rig of the matching size can use (the feasibility rules): on
#: MICRO_RIG
MICRO_EDGES = {(("load", "mass_kg", None), 0.01), (("valve", "area_gain_m2_per_V", None), 1.0e-9)}
#: the companions of an edge value that makes the reference infeasible otherwise: a viscous
#: friction of 1e5 N s/m on a rig whose valve is slower than the load falls (and so slower
#: than any return, and too slow to fight pressure noise: a quiet sensor)
COMPANIONS: dict[
    tuple[tuple[str, str, int | None], float], dict[tuple[str, str, int | None], Any]
] = {
    (("load", "viscous_friction_Ns_per_m", None), 1.0e5): {
        ("valve", "area_gain_m2_per_V", None): 1.0e-9,
        ("controller", "range_return_speed_m_per_s", None): 0.0,
        ("sensors", "pressure_noise_Pa", None): 0.0,
    },
}


def _micro(d: dict[str, Any]) -> None:
    for (sec, key, idx), v in MICRO_RIG.items():
        set_field(d, sec, key, idx, v)
    for key in ("area_coeffs", "volume_coeffs"):
        d["muscle"][key] = [c * 1.0e-3 for c in d["muscle"][key]]


def _edge(f: tuple[str, str, int | None], v: float) -> Make:
    def mutate(d: dict[str, Any]) -> None:
        if (f, v) in MICRO_EDGES:
            _micro(d)
        for (sec, key, idx), w in COMPANIONS.get((f, v), {}).items():
            set_field(d, sec, key, idx, w)
        set_field(d, *f, v)

    return _mutated(mutate)


def edge_cases() -> list[HostileCase]:
    """Files with one value at the edge of its documented range (usable: exit 0).

    The rest of the file is the reference rig, or a rig the value fits (:data:`MICRO_RIG`,
    :data:`COMPANIONS`): the feasibility rules refuse a 10 g load on the reference's muscle.
    """
    return [HostileCase(f"{field_name(*f)}=edge:{v:g}", "edges", _edge(f, v)) for f, v in EDGES] + [
        HostileCase(
            "poles-extreme-ok",
            "edges",
            _mutated(
                lambda d: d["controller"].update(
                    tracking_poles_per_s=[-0.01, -0.01, -0.01], observer_poles_per_s=[-0.02, -0.02]
                )
            ),
        ),
        HostileCase(
            "poles-fast-ok",
            "edges",
            _mutated(
                lambda d: (
                    d["controller"].update(
                        sample_period_s=1.0e-5,
                        force_loop_gain_per_s=1.0e4,
                        tracking_poles_per_s=[-1.0e4, -1.0e4, -1.0e4],
                        observer_poles_per_s=[-1.0e6, -1.0e6],
                        velocity_observer_pole_per_s=-1.0e6,
                    )
                    or d["sensors"].update(pressure_noise_Pa=10.0)
                )  # a 1e4/s loop: a quiet sensor
            ),
        ),
    ]


def all_cases() -> list[HostileCase]:
    """The whole catalogue."""
    return file_cases() + issue_cases() + sweep_cases() + type_cases() + edge_cases()


# --------------------------------------------------------------- random hostile files
#: a value alphabet mixing plausible and hostile numbers, and wrong types
_ATOMS: tuple[Any, ...] = (
    0.0,
    -0.0,
    5e-324,
    1e-300,
    1e-40,
    1e-20,
    1e-6,
    1.0,
    1e6,
    1e20,
    1e38,
    3.5e38,
    1e300,
    1.7976931348623157e308,
    math.nan,
    math.inf,
    -math.inf,
    10**30,
    "1.0",
    True,
    [1.0],
    {"x": 1.0},
)


def mutate_randomly(data: dict[str, Any], rng: random.Random, n: int) -> None:
    """Apply ``n`` random mutations: scaled or hostile values, deletions, unknown keys."""
    fields = real_fields()
    for _ in range(n):
        sec, key, idx = rng.choice(fields)
        what = rng.random()
        if what < 0.45:  # a plausible-looking change: scale by 10^k, maybe flip the sign
            try:
                old = data[sec][key] if idx is None else data[sec][key][idx]
                v = float(old) * 10.0 ** rng.randint(-12, 12) * rng.choice((1, 1, 1, -1))
            except (TypeError, ValueError, KeyError, IndexError, OverflowError):
                continue
            _safe_set(data, sec, key, idx, v)
        elif what < 0.85:
            _safe_set(data, sec, key, idx, copy.deepcopy(rng.choice(_ATOMS)))
        elif what < 0.92:
            if isinstance(data.get(sec), dict):
                data[sec].pop(key, None)
        elif what < 0.96:
            if isinstance(data.get(sec), dict):
                data[sec][key + "_typo"] = 1.0
        else:
            data[rng.choice(list(data))] = rng.choice((1.0, "x", [1, 2]))


def _safe_set(data: dict[str, Any], sec: str, key: str, idx: int | None, v: Any) -> None:
    body = data.get(sec)
    if not isinstance(body, dict) or key not in body:
        return
    if idx is None or not isinstance(body[key], list) or idx >= len(body[key]):
        body[key] = v
    else:
        body[key][idx] = v


def random_file_text(seed: int, n_mutations: int) -> str:
    """TOML text of the reference rig after ``n_mutations`` seeded random mutations."""
    rng = random.Random(seed)
    data = copy.deepcopy(reference_data())
    mutate_randomly(data, rng, n_mutations)
    return toml_dumps(data)


def hostile_files() -> Any:
    """Hypothesis strategy of hostile files: ``(name, bytes)``.

    Mixes the reference rig with random mutations (from :func:`mutate_randomly`), values drawn
    inside the documented ranges of several fields at once, truncations and byte flips of the
    reference text, and deep nesting.
    """
    from hypothesis import strategies as st

    ref = REFERENCE.read_bytes()
    mutated = st.builds(
        lambda seed, n: ("mutated", random_file_text(seed, n).encode()),
        st.integers(0, 2**32 - 1),
        st.integers(1, 6),
    )
    truncated = st.integers(0, len(ref)).map(lambda k: ("truncated", ref[:k]))
    flipped = st.tuples(st.integers(0, len(ref) - 1), st.integers(0, 255)).map(
        lambda t: ("flipped", ref[: t[0]] + bytes([t[1]]) + ref[t[0] + 1 :])
    )
    nested = st.integers(1, 3000).map(lambda k: ("nested", b"a = " + b"[" * k + b"]" * k))
    return st.one_of(mutated, mutated, mutated, in_range_files(), truncated, flipped, nested)


#: the documented ranges (log-uniform draws) of the fields :func:`in_range_files` varies
IN_RANGE: dict[tuple[str, str], tuple[float, float]] = {
    ("load", "mass_kg"): (0.01, 1.0e4),
    ("load", "coulomb_friction_N"): (1e-3, 1.0e5),
    ("load", "viscous_friction_Ns_per_m"): (1e-3, 1.0e5),
    ("load", "friction_tanh_velocity_m_per_s"): (1e-6, 0.1),
    ("valve", "area_gain_m2_per_V"): (1e-9, 1e-4),
    ("valve", "blend_width_V"): (1e-4, 0.1),
    ("valve", "spool_time_constant_s"): (1e-4, 0.1),
    ("controller", "sample_period_s"): (1e-5, 0.1),
    ("controller", "force_loop_gain_per_s"): (1.0, 1.0e4),
    ("controller", "friction_comp_velocity_m_per_s"): (1e-6, 1.0),
}


def in_range_files() -> Any:
    """Hypothesis strategy: the reference with several fields drawn log-uniformly in range."""
    from hypothesis import strategies as st

    def build(draws: dict[tuple[str, str], float], poles: list[float]) -> tuple[str, bytes]:
        data = copy.deepcopy(reference_data())
        for (sec, key), v in draws.items():
            data[sec][key] = v
        c = data["controller"]
        c["tracking_poles_per_s"] = [-x for x in poles[:3]]
        c["observer_poles_per_s"] = [-x for x in poles[3:5]]
        c["velocity_observer_pole_per_s"] = -poles[5]
        return ("in-range", toml_dumps(data).encode())

    def log_uniform(lo: float, hi: float) -> Any:
        return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0**e)

    fields = st.fixed_dictionaries({}, optional={k: log_uniform(*b) for k, b in IN_RANGE.items()})
    poles = st.lists(log_uniform(0.01, 1.0e4), min_size=6, max_size=6)
    return st.builds(build, fields, poles)


def iter_cases(group: str | None = None) -> Iterator[HostileCase]:
    """The catalogue, optionally one group."""
    for c in all_cases():
        if group is None or c.group == group:
            yield c
