"""Fuzzing the identification's readers and fits: any file is read or refused by name.

Seeded (``derandomize``) and bounded.  Arbitrary bytes through :func:`pamgen.identify.io.read_csv`;
mutations of the example's files (cells replaced by hostile values, rows dropped, duplicated or
shuffled, columns renamed, scaled, the header garbled) through each experiment's reader and
fit.  The only exception allowed is an :class:`IdentificationError` naming the file; every
value a fit returns is finite.
"""

from __future__ import annotations

import math
import warnings
from functools import cache
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pamgen.core.resources import example_data_dir, reference_params_file
from pamgen.identify.friction import identify_friction, read_friction
from pamgen.identify.io import IdentificationError, read_csv
from pamgen.identify.valve import identify_valve
from pamgen.identify.volume import identify_volume
from pamgen.model.param_io import load_params

FUZZ = settings(
    max_examples=80,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.function_scoped_fixture,
    ],
)
DATA = example_data_dir()
ATOMS = [
    "",
    " ",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "-1e-400",
    "0",
    "-0",
    "abc",
    "0x10",
    "1,2",
    '"1"',
    "1e",
    "١",
    "\t",
    "NaN",
    "null",
    "9" * 400,
]


@cache
def _lines(name: str, n: int) -> list[str]:
    """The comments and header, then the first ``n`` data rows of an example file."""
    lines = (DATA / name).read_text(encoding="utf-8").splitlines()
    head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    return lines[: head + 1 + n]


@cache
def _gas():
    return load_params(reference_params_file()).gas


def _check(exc: IdentificationError, f: Path) -> None:
    assert exc.source == str(f) and exc.problem


@FUZZ
@given(
    st.binary(max_size=2000),
    st.lists(st.sampled_from(["run", "t_s", "z_m", "p_Pa", "x"]), min_size=1, max_size=4),
)
def test_any_bytes(tmp_path_factory, raw, cols):
    f = tmp_path_factory.mktemp("fuzz") / "any.csv"
    f.write_bytes(raw)
    try:
        tab = read_csv(f, cols, 1)
    except IdentificationError as exc:
        _check(exc, f)
        return
    assert all(np.all(np.isfinite(tab[c])) for c in set(cols))


MUTATION = st.lists(
    st.tuples(
        st.sampled_from(["cell", "drop", "dup", "swap", "header", "scale"]),
        st.integers(0, 10**6),
        st.integers(0, 10**6),
        st.sampled_from(ATOMS),
    ),
    min_size=1,
    max_size=6,
)


def _mutate(lines: list[str], muts: list) -> list[str]:
    out = list(lines)
    head = next(i for i, ln in enumerate(out) if not ln.startswith("#"))
    for kind, a, b, atom in muts:
        n = len(out) - head - 1
        if n <= 0:
            break
        i = head + 1 + a % n
        cells = out[i].split(",")
        if kind == "cell":
            cells[b % len(cells)] = atom
            out[i] = ",".join(cells)
        elif kind == "drop":
            del out[i]
        elif kind == "dup":
            out.insert(i, out[i])
        elif kind == "swap":
            j = head + 1 + b % n
            out[i], out[j] = out[j], out[i]
        elif kind == "header":
            h = out[head].split(",")
            h[b % len(h)] = atom or "x"
            out[head] = ",".join(h)
        elif kind == "scale":
            k = b % len(cells)
            try:
                cells[k] = repr(float(cells[k]) * 10.0 ** (a % 9 - 4))
            except ValueError:
                pass
            out[i] = ",".join(cells)
    return out


@FUZZ
@given(MUTATION)
def test_mutated_volume_file(tmp_path_factory, muts):
    f = tmp_path_factory.mktemp("fuzz") / "volume.csv"
    f.write_text("\n".join(_mutate(_lines("volume.csv", 40), muts)) + "\n", encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            fit = identify_volume(f, (0.02, 0.305))
        except IdentificationError as exc:
            _check(exc, f)
            return
    assert all(math.isfinite(c) for c in fit.coeffs)


@settings(FUZZ, max_examples=12)
@given(MUTATION)
def test_mutated_valve_file(tmp_path_factory, muts):
    """Three filling and three emptying runs of the example's valve experiment, mutated."""
    lines = _lines("valve.csv", 30000)
    head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    keep = {"2", "4", "6", "9", "11", "13"}
    rows = [ln for ln in lines[head + 1 :] if ln.split(",", 1)[0] in keep]
    f = tmp_path_factory.mktemp("fuzz") / "valve.csv"
    f.write_text("\n".join(_mutate(lines[: head + 1] + rows, muts)) + "\n", encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            fit = identify_valve(f, _gas())
        except IdentificationError as exc:
            _check(exc, f)
            return
    assert all(
        math.isfinite(x)
        for x in (fit.area_gain_m2_per_V, fit.zero_shift_V, fit.deadzone_halfwidth_V)
    )


@settings(FUZZ, max_examples=20)
@given(MUTATION)
def test_mutated_friction_file(tmp_path_factory, muts):
    """Four runs of the example's friction moves (both directions, two speeds), mutated."""
    lines = _lines("friction.csv", 20000)
    head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    rows = [ln for ln in lines[head + 1 :] if ln.split(",", 1)[0] in {"1", "2", "3", "4"}]
    f = tmp_path_factory.mktemp("fuzz") / "friction.csv"
    f.write_text("\n".join(_mutate(lines[: head + 1] + rows, muts)) + "\n", encoding="utf-8")
    t = load_params(DATA / "true_params.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            fit = identify_friction(
                read_friction(f), t.muscle.area_coeffs, t.gas, t.load, (10.0, 30.0)
            )
        except IdentificationError as exc:
            _check(exc, f)
            return
    assert math.isfinite(fit.coulomb_N) and math.isfinite(fit.viscous_Ns_per_m)
