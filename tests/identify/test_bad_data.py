"""Issue 27's identification inputs, each drawn over its class: a named error or warning, never a
traceback, never a silently wrong value.

The classes: rows of empty cells, interleaved runs, set-point voltages in mV, times in ms,
files beyond the size limit, heavy pressure noise, runs of a heavier rig in ``friction.csv``,
data logged far faster than the example.  Most are copies of ``data/example_rig`` with the
defect; the noisy and the fast datasets are simulated on the independent plant (small, cached).
"""

from __future__ import annotations

import dataclasses
import shutil
import time
import tomllib
import warnings
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from numpy.polynomial import polynomial as npoly

from pamgen.core.resources import example_data_dir, reference_params_file
from pamgen.identify import IdentificationError, identify_dir
from pamgen.identify import io as io_mod
from pamgen.identify.adequacy import residual_size, size_floor
from pamgen.identify.area import read_area
from pamgen.identify.dataset_cache import cached_dataset
from pamgen.identify.friction import identify_friction, read_friction
from pamgen.identify.io import MAX_DATA_BYTES, read_csv, sample_period, write_csv
from pamgen.identify.simulated_data import (
    MOTION,
    Imperfections,
    Sizes,
    area_rows,
    friction_rows,
    truth_vector,
    valve_rows,
    write_dataset,
)
from pamgen.identify.valve import identify_valve
from pamgen.model.param_io import load_params

DATA = example_data_dir()
TRUTH = DATA / "true_params.toml"
TIMED = ("area.csv", "valve.csv", "friction.csv")


@cache
def base():
    return load_params(reference_params_file())


def _identify(d: Path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ident = identify_dir(d, base())
    return ident, [str(w.message) for w in caught]


@cache
def clean():
    return _identify(DATA)


def _rows(path: Path) -> tuple[list[str], list[str]]:
    """(comment and header lines, data lines) of a measurement file."""
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    return lines[: head + 1], lines[head + 1 :]


def _copy(tmp: Path) -> Path:
    out = tmp / "data"
    shutil.copytree(DATA, out)
    return out


def _same_params(a, b) -> None:
    assert a.params == b.params


# ---------------------------------------------------------------------- empty and interleaved
@pytest.mark.parametrize("name", TIMED)
def test_rows_of_empty_cells_anywhere_are_dropped_with_a_warning(tmp_path, name):
    """The table (every column, every line kept) is the clean file's: so is what is fitted."""
    rng = np.random.default_rng(len(name))
    head, rows = _rows(DATA / name)
    width = rows[0].count(",")
    kinds = ["," * width, " ," * width + " ", ",".join(["nan"] * (width + 1))]
    at = {2, *rng.choice(len(rows), 5, replace=False).tolist()}  # one among the first rows
    for k in sorted(at, reverse=True):
        rows.insert(k, kinds[int(rng.integers(len(kinds)))] + "\n")
    f = tmp_path / name
    f.write_text("".join(head + rows), encoding="utf-8")
    cols = ("run", "t_s", "p_Pa")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tab = read_csv(f, cols, 10)
    ref = read_csv(DATA / name, cols, 10)
    for c in cols:
        np.testing.assert_array_equal(tab[c], ref[c])
    assert tab.n_dropped == len(at) and not tab.fragments
    text = f"{len(at)} row(s)"
    assert any(str(w.message).startswith(str(f)) and text in str(w.message) for w in caught)
    assert sample_period(tab) == sample_period(ref)


def _interleave(rows: list[str], rng: np.random.Generator) -> list[str]:
    """The rows of every run in their order, the runs shuffled into each other."""
    by_run: dict[str, list[str]] = {}
    for r in rows:
        by_run.setdefault(r.split(",", 1)[0], []).append(r)
    queues = [q for q in by_run.values() if q]
    out = []
    while queues:
        q = queues[int(rng.integers(len(queues)))]
        out.append(q.pop(0))
        queues = [x for x in queues if x]
    return out


@pytest.mark.parametrize("seed", range(3))
def test_sample_period_of_interleaved_runs(seed, tmp_path):
    """Each run's period from its own rows, whatever the interleaving (was: the first rows')."""
    rng = np.random.default_rng(seed)
    dts = rng.uniform(1e-3, 2e-2, 5)
    rows = [
        f"{r + 1},{k * dts[r]:.9f},0.1,200000,50\n"
        for r in range(5)
        for k in range(int(rng.integers(30, 90)))
    ]
    f = tmp_path / "area.csv"
    f.write_text(",".join(MOTION) + "\n" + "".join(_interleave(rows, rng)), encoding="utf-8")
    tab = read_csv(f, MOTION, 10)
    assert sample_period(tab) == pytest.approx(float(np.median(dts)), rel=1e-6)


def test_interleaved_runs_identify_as_the_file_in_order(tmp_path):
    """Interleaved runs, and a row of empty cells among the first rows: the same rig."""
    rng = np.random.default_rng(2)
    d = _copy(tmp_path)
    for name in TIMED:
        head, rows = _rows(d / name)
        mixed = _interleave(rows, rng)
        mixed.insert(1, "," * rows[0].count(",") + "\n")
        (d / name).write_text("".join(head + mixed), encoding="utf-8")
    ident, _ = _identify(d)
    np.testing.assert_allclose(
        ident.params.muscle.area_coeffs, clean()[0].params.muscle.area_coeffs, rtol=1e-9
    )
    assert ident.params.load.coulomb_friction_N == pytest.approx(
        clean()[0].params.load.coulomb_friction_N, rel=1e-9
    )


# ---------------------------------------------------------------------------------- units
def _scaled(src: Path, dst: Path, col: str, factor: float) -> Path:
    head, rows = _rows(src)
    j = head[-1].strip().split(",").index(col)
    out = []
    for r in rows:
        cells = r.rstrip("\n").split(",")
        cells[j] = repr(float(cells[j]) * factor)
        out.append(",".join(cells) + "\n")
    dst.write_text("".join(head + out), encoding="utf-8")
    return dst


@pytest.mark.parametrize("factor", [1000.0, 1.0e6])
def test_valve_voltage_in_millivolt_is_a_named_error(tmp_path, factor):
    f = _scaled(DATA / "valve.csv", tmp_path / "valve.csv", "U_V", factor)
    with pytest.raises(IdentificationError) as ei:
        identify_valve(f, base().gas)
    msg = str(ei.value)
    assert msg.startswith(str(f)) and "'U_V'" in msg and "mV" in msg


@pytest.mark.parametrize("name", TIMED)
@pytest.mark.parametrize("factor", [1000.0, 60.0])
def test_time_in_ms_is_a_named_error(tmp_path, name, factor):
    """t_s in ms (or minutes counted as s... any factor that leaves too few samples a window)."""
    f = _scaled(DATA / name, tmp_path / name, "t_s", factor)
    readers = {"area.csv": read_area, "friction.csv": read_friction}
    with pytest.raises(IdentificationError) as ei:
        if name == "valve.csv":
            identify_valve(f, base().gas)
        else:
            readers[name](f)
    msg = str(ei.value)
    assert msg.startswith(str(f)) and "column 't_s'" in msg and "seconds" in msg


# ---------------------------------------------------------------------------------- size
@pytest.mark.parametrize("name", ["area.csv", "volume.csv", "valve.csv", "friction.csv"])
def test_a_file_beyond_the_limit_is_refused_unread_within_a_second(tmp_path, name):
    rng = np.random.default_rng(len(name))
    f = tmp_path / name
    shutil.copy(DATA / name, f)
    size = int(MAX_DATA_BYTES + rng.integers(1, 16 << 30))
    with f.open("r+b") as fh:
        fh.truncate(size)  # sparse: reading it would take minutes and 16 GiB
    t0 = time.perf_counter()
    with pytest.raises(IdentificationError) as ei:
        read_csv(f, ("z_m",), 1)
    assert time.perf_counter() - t0 < 1.0
    assert str(ei.value).startswith(str(f)) and f"{size} bytes" in str(ei.value)


def test_the_limit_is_exact(tmp_path, monkeypatch):
    """A file of exactly the limit is read, one byte more is refused (limit lowered to 64 KiB)."""
    monkeypatch.setattr(io_mod, "MAX_DATA_BYTES", 1 << 16)
    f = tmp_path / "volume.csv"
    text = (DATA / "volume.csv").read_text()
    f.write_text(text + "#" * ((1 << 16) - len(text.encode()) - 1) + "\n")
    assert f.stat().st_size == 1 << 16
    assert len(read_csv(f, ("z_m", "V_m3"), 1)) > 0
    with f.open("a") as fh:
        fh.write("#")
    with pytest.raises(IdentificationError, match="65537 bytes, larger than the 65536 bytes"):
        read_csv(f, ("z_m", "V_m3"), 1)


# ---------------------------------------------------------------------- another rig's runs
def _friction_with_heavier_runs(tmp: Path, extra_kg: float, runs: list[int]) -> Path:
    t = tomllib.loads(TRUTH.read_text())
    area = t["muscle"]["area_coeffs"]
    head, rows = _rows(DATA / "friction.csv")
    last = max(int(r.split(",", 1)[0]) for r in rows)
    extra = []
    for r in rows:
        c = r.rstrip("\n").split(",")
        if int(c[0]) in runs:
            dp = extra_kg * 9.81 / npoly.polyval(float(c[2]), area)
            extra.append(f"{int(c[0]) + last},{c[1]},{c[2]},{float(c[3]) + dp:.1f},{c[4]}\n")
    f = tmp / "friction.csv"
    f.write_text("".join(head + rows + extra), encoding="utf-8")
    return f


def _friction(f: Path):
    t = load_params(TRUTH)
    return identify_friction(read_friction(f), t.muscle.area_coeffs, t.gas, t.load, (10.0, 30.0))


@pytest.mark.parametrize("seed", range(4))
def test_runs_of_a_heavier_rig_are_named_not_blamed_on_friction(tmp_path, seed):
    rng = np.random.default_rng(seed)
    extra = float(rng.uniform(5.0, 60.0))
    runs = sorted(rng.choice(np.arange(1, 9), int(rng.integers(2, 9)), replace=False).tolist())
    f = _friction_with_heavier_runs(tmp_path, extra, runs)
    with pytest.raises(IdentificationError) as ei:
        _friction(f)
    msg = str(ei.value)
    assert msg.startswith(str(f)) and "do not share one force balance" in msg
    assert "negative" not in msg
    assert (
        f"({extra:.2g}" in msg
        or f"{extra:.3g} kg" in msg
        or abs(float(msg.split(" N (")[1].split(" kg")[0]) - extra) < 0.1 * extra + 1.0
    )


def test_runs_of_the_same_rig_added_twice_are_accepted(tmp_path):
    f = _friction_with_heavier_runs(tmp_path, 0.2, list(range(1, 9)))  # 0.2 kg: within 2 %
    fit = _friction(f)
    assert abs(fit.coulomb_N - 14.0) < 0.5


# --------------------------------------------------------------------- simulated datasets
def _cached(name: str, write) -> Path:
    return cached_dataset("test_bad_data", name, write, TRUTH)


SMALL = Sizes(
    loads_kg=(30.0, 75.0, 120.0),
    ramp_rate_Hz=50.0,
    valve_rate_Hz=50.0,
    friction_loads_kg=(90.0,),
    friction_speeds_m_per_s=(0.05, 0.1),
)


def _noisy(out: Path) -> None:
    # no friction moves: the supervised controller stops them on a 20 kPa noisy sensor
    noisy = dataclasses.replace(SMALL, friction_loads_kg=())
    write_dataset(out, TRUTH, reference_params_file(), Imperfections(pressure_noise_Pa=2e4), noisy)


def test_heavy_pressure_noise_is_warned_by_value_and_file():
    d = _cached("noise20k", _noisy)
    ident, notes = _identify(d)
    failed = {f.name for f in ident.failed_findings()}
    assert "area.precision.A" in failed
    area = [n for n in notes if "[area.precision.A]" in n]
    assert area and area[0].startswith(str(d / "area.csv")) and "Pa of pressure noise" in area[0]


def test_friction_moves_the_controller_stops_are_refused_not_logged():
    """20 kPa of noise on the pressure the controller reads: its supervision stops the move."""
    imp = Imperfections(pressure_noise_Pa=2e4)
    one = dataclasses.replace(SMALL, friction_speeds_m_per_s=(0.05,))
    with pytest.raises(RuntimeError, match="stopped on a sensor fault"):
        friction_rows(truth_vector(TRUTH, imp), TRUTH, reference_params_file(), one, 1, 2e4)


def test_the_bundled_datasets_meet_every_precision_aim():
    ident, _ = clean()
    prec = [f for f in ident.findings if ".precision." in f.name]
    assert len(prec) >= 8 and all(f.ok for f in prec), [f.message for f in prec if not f.ok]
    imp, _ = _identify(example_data_dir("imperfect_rig"))
    assert all(f.ok for f in imp.findings), [f.message for f in imp.findings if not f.ok]


def _fast(out: Path) -> None:
    """SMALL's experiments logged 10 times faster (500 Hz), times to the microsecond."""
    imp = Imperfections()
    sizes = Sizes(
        loads_kg=SMALL.loads_kg, ramp_rate_Hz=500.0, valve_rate_Hz=500.0, friction_loads_kg=()
    )
    rig = truth_vector(TRUTH, imp)
    out.mkdir(parents=True)
    fmt = ("%d", "%.6f", "%.6f", "%.1f", "%.1f")
    write_csv(out / "area.csv", MOTION, area_rows(rig, imp, sizes, 7), ["area"], fmt)
    cols = ("run", "t_s", "U_V", "p_Pa", "V_vessel_m3")
    fmt_v = ("%d", "%.6f", "%.3f", "%.1f", "%.6g")
    write_csv(out / "valve.csv", cols, valve_rows(rig, imp, sizes, 8), ["valve"], fmt_v)
    shutil.copy(DATA / "volume.csv", out / "volume.csv")
    shutil.copy(TRUTH, out / "true_params.toml")


def test_fast_sampled_data_raise_no_false_alarm():
    """At 10x the example's ramp rate and 2.5x its valve rate: every check passes, aims met."""
    d = _cached("fast10x", _fast)
    ident, notes = _identify(d)
    assert not ident.failed_findings(), [f.message for f in ident.failed_findings()]
    assert all("no friction.csv" in n for n in notes), notes  # the only warning
    t = load_params(TRUTH)
    assert abs(ident.params.valve.zero_shift_V - t.valve.zero_shift_V) < 5e-3
    z = np.linspace(0.02, 0.305, 101)
    a = npoly.polyval(z, ident.params.muscle.area_coeffs) / npoly.polyval(z, t.muscle.area_coeffs)
    assert np.max(np.abs(a - 1.0)) < 5e-3


@pytest.mark.parametrize("seed", range(3))
def test_size_check_floor_scales_out_the_rate(seed):
    """The same model error at any rate: a floor below the structure threshold, never a misfit."""
    rng = np.random.default_rng(seed)
    held = rng.uniform(300.0, 1200.0, 5000)
    model_error = 5e-4 * held * rng.standard_normal(5000)  # 0.05 % of the force held
    for rate_factor in (1.0, 10.0, 100.0):
        noise = 0.3 / np.sqrt(rate_factor)  # the smoothed noise falls with the rate
        f = residual_size(
            "area.size", float(np.sqrt(np.mean(model_error**2))), noise, "", size_floor(3e-3, held)
        )
        assert f.ok, (rate_factor, f.message)
    big = 2e-2 * held  # a 2 % misfit fails at any rate
    f = residual_size(
        "area.size", float(np.sqrt(np.mean(big**2))), 0.03, "", size_floor(3e-3, held)
    )
    assert not f.ok
