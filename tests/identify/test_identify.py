"""Identification (issue 5): recovery of the true rig from the shipped synthetic data, the
identified controller against the true rig, the CLI, the reidentify pipeline and bad data.

Stated recovery tolerances (the measured errors are far smaller, see docs/identification.md):
A(z) and V(z) within 0.1 % and 0.5 % over the operating range, valve area gain 0.5 %, shifted
zero and dead-zone half-width 2 mV, f_c 0.5 N, f_v 2 N s/m.
"""

from __future__ import annotations

import contextlib
import importlib.util
import shutil
import warnings
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from numpy.polynomial import polynomial as npoly

from pamgen.core.files import write_atomic
from pamgen.identify import IdentificationError, IdentificationWarning, identify_dir
from pamgen.identify.area import identify_area, read_area
from pamgen.identify.fit import require_shape
from pamgen.identify.friction import identify_friction, read_friction
from pamgen.identify.io import read_csv
from pamgen.identify.valve import flow_model, identify_valve
from pamgen.identify.volume import identify_volume
from pamgen.model.param_io import load_params
from tests.support.cli_support import run_pamgen
from tests.support.sil_support import PARAMS_FILE, ROOT

#: one worker for the identification of the example data (identified(), shared with
#: tests/sim/test_figures.py)
pytestmark = pytest.mark.xdist_group("identification")

DATA = ROOT / "data" / "example_rig"
TOL = {
    "A": 1e-3,
    "V": 5e-3,
    "area_gain_m2_per_V": 5e-3,
    "zero_shift_V": 2e-3,
    "deadzone_halfwidth_V": 2e-3,
    "coulomb_friction_N": 0.5,
    "viscous_friction_Ns_per_m": 2.0,
}
Z_RANGE = (0.02, 0.305)


@cache
def base():
    return load_params(PARAMS_FILE)


@cache
def truth():
    return load_params(DATA / "true_params.toml")


@cache
def identified():
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)  # the shipped data are clean
        return identify_dir(DATA, base())


def _poly_err(c, c_true):
    z = np.linspace(*Z_RANGE, 401)
    return float(np.max(np.abs(npoly.polyval(z, c) / npoly.polyval(z, c_true) - 1)))


def errors(p, t):
    return {
        "A": _poly_err(p.muscle.area_coeffs, t.muscle.area_coeffs),
        "V": _poly_err(p.muscle.volume_coeffs, t.muscle.volume_coeffs),
        "area_gain_m2_per_V": abs(p.valve.area_gain_m2_per_V / t.valve.area_gain_m2_per_V - 1),
        "zero_shift_V": abs(p.valve.zero_shift_V - t.valve.zero_shift_V),
        "deadzone_halfwidth_V": abs(p.valve.deadzone_halfwidth_V - t.valve.deadzone_halfwidth_V),
        "coulomb_friction_N": abs(p.load.coulomb_friction_N - t.load.coulomb_friction_N),
        "viscous_friction_Ns_per_m": abs(
            p.load.viscous_friction_Ns_per_m - t.load.viscous_friction_Ns_per_m
        ),
    }


def test_recovers_true_parameters():
    err = errors(identified().params, truth())
    for key, tol in TOL.items():
        assert err[key] <= tol, f"{key}: error {err[key]:.3g} > {tol:g}"
    # the true rig really differs from the base: every base value is outside the tolerance
    base_err = errors(base(), truth())
    assert all(base_err[k] > TOL[k] for k in TOL), base_err


def test_non_identified_values_carried_from_base():
    p, b = identified().params, base()
    assert p.controller == b.controller and p.gas == b.gas
    assert p.load.mass_kg == b.load.mass_kg
    assert p.valve.safe_voltage_V == p.valve.zero_shift_V  # base had it at its zero
    assert identified().area.n_below_p0 == 0
    assert identified().area.loads_kg == (30.0, 45.0, 60.0, 75.0, 90.0, 105.0, 120.0)


def test_valve_fit_uses_the_model_of_valve_flow():
    import casadi as ca

    from pamgen.model.symbols import numeric_view
    from pamgen.model.valve_flow import valve_mass_flow

    t = truth()
    p = np.array([1.1e5, 3e5, 7.9e5, 2e5])
    u = np.array([1.0, -2.0, 0.3, 0.6])
    got = np.asarray(
        flow_model(t.gas, 4)(
            p[None],
            u[None],
            t.valve.area_gain_m2_per_V,
            t.valve.zero_shift_V,
            t.valve.deadzone_halfwidth_V,
        )
    )
    prm = numeric_view(t)
    want = [float(ca.evalf(valve_mass_flow(a, b, prm))) for a, b in zip(p, u, strict=True)]
    np.testing.assert_allclose(got.ravel(), want, rtol=1e-14)


def test_reidentify_end_to_end(tmp_path, capsys):
    """identify -> generate -> SIL -> fig5 against the TRUE rig, results replace --out."""
    from pamgen.identify.reidentify import FIG5_BOUNDS, reidentify

    out = _previous_result(tmp_path / "result")  # an earlier run's result: replaced
    res = reidentify(DATA, out)
    new = res.fig5["new"]
    assert new["max_dynamic_error_m"] <= 1e-3 and new["static_error_m"] <= 10e-6
    assert new["fault_steps"] == 0
    assert FIG5_BOUNDS == {"max_dynamic_error_m": 1e-3, "static_error_m": 10e-6}
    assert max(res.sil.values()) <= 1.0 and len(res.sil) >= 8
    names = {p.name for p in out.iterdir()}
    assert {"params.toml", "generated", "report", "summary.md", "fig5.png"} <= names
    assert "previous result" not in (out / "summary.md").read_text()  # replaced as a whole
    import json

    listed = json.loads((out / "MANIFEST.json").read_text())["files"]
    on_disk = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert set(listed) == on_disk - {"MANIFEST.json"}
    assert load_params(out / "params.toml") == res.params == identified().params
    assert (out / "generated" / "pam_controller.c").is_file()
    text = (out / "summary.md").read_text()
    for part in (
        "## Parameters",
        "## Gains",
        "## fig5",
        "## Stage wall times",
        "valve.zero_shift_V",
        "old controller",
        "## Loop margins (pamgen analyze)",
        "worst phase_margin_deg",
    ):
        assert part in text
    assert res.margins is not None and (out / "analysis" / "margins.json").is_file()
    # the margins warning: in the summary and on stderr exactly when a bound is broken
    broken = res.margins["bounds_broken"]
    assert ("**Warning:**" in text) == bool(broken)
    assert ("loop margins break the bounds" in capsys.readouterr().err) == bool(broken)
    assert [s for s, _ in res.stages][:3] == ["identify", "held-out validation", "generate"]
    assert "## Held-out validation" in text and "a regression check, not a validation" in text
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left
    # the files name the published paths, never the staging directory
    for f in out.rglob("*"):
        if f.is_file() and f.suffix in (".json", ".toml", ".md", ".c", ".h", ".txt", ".mk"):
            assert ".new-" not in f.read_text(), f
    from pamgen.core.resources import logical_name
    from pamgen.verify.staleness import params_for, read_generated

    named = json.loads((out / "generated" / "MANIFEST.json").read_text())["params_file"]
    assert named in ("params.toml", logical_name(out / "params.toml"))
    # pamgen verify on the output finds its parameter file without --params, from anywhere

    with contextlib.chdir(tmp_path.parent):
        assert params_for(read_generated(out / "generated"), None) == (out / "params.toml")


def _previous_result(out: Path) -> Path:
    """A directory as an earlier ``make reidentify`` left it (files listed in its manifest)."""
    import hashlib
    import json

    out.mkdir()
    (out / "summary.md").write_text("previous result")
    digest = hashlib.sha256(b"previous result").hexdigest()
    man = {"generator": "pamgen reidentify", "files": {"summary.md": digest}}
    (out / "MANIFEST.json").write_text(json.dumps(man))
    return out


def test_reidentify_failure_overwrites_nothing(tmp_path, monkeypatch):
    from pamgen.identify import reidentify as ri

    out = _previous_result(tmp_path / "result")

    from pamgen.codegen import generate as gen_mod

    real_generate = gen_mod.generate

    def generate_then_fail(*a, **k):  # the parameters, report and C are staged, then a failure
        real_generate(*a, **k)
        raise ri.ReidentifyError("generate failed: injected")

    monkeypatch.setattr(gen_mod, "generate", generate_then_fail)
    assert run_pamgen("reidentify", DATA, "--out", out).returncode == 1
    assert sorted(p.name for p in out.iterdir()) == ["MANIFEST.json", "summary.md"]
    assert (out / "summary.md").read_text() == "previous result"
    assert not [p for p in tmp_path.iterdir() if p.name != "result"]
    import multiprocessing

    assert not multiprocessing.active_children()  # the worker and its child were stopped


def test_reidentify_refuses_an_out_with_foreign_files(tmp_path):
    out = _previous_result(tmp_path / "result")
    (out / "my-notes.txt").write_text("mine")
    res = run_pamgen("reidentify", DATA, "--out", out)
    assert res.returncode == 2
    err = res.stderr
    assert "my-notes.txt" in err and "refusing" in err
    assert (out / "my-notes.txt").read_text() == "mine"
    assert not [p for p in tmp_path.iterdir() if p.name != "result"]


def test_sil_check_detects_wrong_parameters():
    from pamgen.identify.reidentify import ReidentifyError, sil_check
    from tests.support.sil_support import c_controller

    cc = c_controller("double")  # generated from the reference rig
    assert max(sil_check(cc, base(), n=200).values()) <= 1.0
    with pytest.raises(ReidentifyError, match="SIL"):
        sil_check(cc, identified().params, n=200)


def test_cli_writes_params_and_report(tmp_path):
    import os
    import stat

    out, rep = tmp_path / "p" / "rig.toml", tmp_path / "report"
    old = os.umask(0o022)
    try:
        res = run_pamgen("identify", DATA, "--out", out, "--report", rep, "--base", PARAMS_FILE)
    finally:
        os.umask(old)
    assert res.returncode == 0, res.stderr
    assert stat.S_IMODE(out.stat().st_mode) == 0o644  # the umask's mode, not mkstemp's 0600
    assert load_params(out) == identified().params
    assert "Identified by `pamgen identify`" in out.read_text()
    from PIL import Image

    for png in ("area.png", "volume.png", "valve.png", "friction.png"):
        assert (rep / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert Image.open(rep / png).info["dpi"][0] >= 149.5, png  # 150 dpi
    import json

    r = json.loads((rep / "report.json").read_text())
    assert set(r["fits"]) == {"area", "volume", "valve", "friction"}
    assert all(f["r2"] > 0.999 for f in r["fits"].values())
    assert "R^2" in (rep / "report.md").read_text()
    assert "valve.zero_shift_V" in res.stdout


def test_cli_failure_leaves_existing_file(tmp_path):
    data = tmp_path / "data"
    shutil.copytree(DATA, data)
    (data / "volume.csv").write_text("z_m,V_m3\n0.1,0.002\n")
    out = tmp_path / "rig.toml"
    out.write_text("previous\n")
    res = run_pamgen("identify", data, "--out", out)
    assert res.returncode == 2
    err = res.stderr
    assert "volume.csv" in err and "too few points" in err
    assert out.read_text() == "previous\n"
    assert {p.name for p in tmp_path.iterdir()} == {"data", "rig.toml"}  # no temp file left


# --------------------------------------------------------------------------- bad data
def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_missing_experiment_file(tmp_path):
    shutil.copy(DATA / "volume.csv", tmp_path)
    with pytest.raises(IdentificationError, match="missing experiment file.*area.csv"):
        identify_dir(tmp_path, base())


def test_misnamed_column_names_file_and_hint(tmp_path):
    f = _write(tmp_path / "area.csv", "run,t_s,z_m,p_bar,load_kg\n1,0,0.1,2.0,90\n")
    with pytest.raises(IdentificationError) as exc:
        read_area(f)
    msg = str(exc.value)
    assert str(f) in msg and "missing column 'p_Pa'" in msg and "p_bar" in msg


def test_missing_column(tmp_path):
    f = _write(tmp_path / "volume.csv", "z_m\n0.1\n")
    with pytest.raises(IdentificationError, match=r"volume.csv: missing column 'V_m3'"):
        identify_volume(f, Z_RANGE)


def test_not_a_number_names_line(tmp_path):
    f = _write(tmp_path / "v.csv", "# comment\nz_m,V_m3\n0.1,0.002\n0.2,abc\n")
    with pytest.raises(IdentificationError, match=r"v.csv: line 4, column 'V_m3': 'abc'"):
        read_csv(f, ("z_m", "V_m3"), 1)


def test_ragged_row_names_line(tmp_path):
    f = _write(tmp_path / "v.csv", "z_m,V_m3\n0.1,0.002\n0.2\n")
    with pytest.raises(IdentificationError, match="line 3 has 1 fields, the header 2"):
        read_csv(f, ("z_m", "V_m3"), 1)


def _volume_text(z, v):
    return "z_m,V_m3\n" + "".join(f"{a:.6f},{b:.9e}\n" for a, b in zip(z, v, strict=True))


def test_nan_rows_dropped_with_warning(tmp_path):
    z = np.linspace(0, 0.34, 20)
    text = _volume_text(z, npoly.polyval(z, truth().muscle.volume_coeffs))
    lines = text.splitlines()
    lines[3] = f"{z[2]:.6f},nan"
    lines[7] = f"{z[6]:.6f},"
    f = _write(tmp_path / "volume.csv", "\n".join(lines) + "\n")
    with pytest.warns(IdentificationWarning, match=r"volume.csv: 2 row\(s\) with a missing"):
        fit = identify_volume(f, Z_RANGE)
    assert fit.stats.n == 18


def test_too_few_points(tmp_path):
    z = np.linspace(0, 0.34, 5)
    f = _write(tmp_path / "volume.csv", _volume_text(z, 1e-3 + 1e-3 * z))
    with pytest.raises(IdentificationError, match="volume.csv: too few points: 5"):
        identify_volume(f, Z_RANGE)


def test_fit_not_monotone(tmp_path):
    z = np.linspace(0, 0.34, 20)
    f = _write(tmp_path / "volume.csv", _volume_text(z, 3e-3 - 2e-3 * z))
    with pytest.raises(IdentificationError, match="V\\(z\\) does not increase monotonically"):
        identify_volume(f, Z_RANGE)


def test_fit_not_positive():
    with pytest.raises(IdentificationError, match="area.csv: the fitted A\\(z\\) is not positive"):
        require_shape("area.csv", "A(z)", (1e-3, -1e-2), *Z_RANGE, positive=True, slope=-1)


def test_poor_position_coverage(tmp_path):
    z = np.linspace(0, 0.15, 20)
    f = _write(tmp_path / "volume.csv", _volume_text(z, 1e-3 + 5e-3 * z))
    with pytest.raises(IdentificationError, match="would be extrapolated"):
        identify_volume(f, Z_RANGE)


def test_pressure_not_in_pascal(tmp_path):
    f = _write(
        tmp_path / "area.csv",
        "run,t_s,z_m,p_Pa,load_kg\n"
        + "".join(f"1,{k * 0.01:.2f},0.1,3.5,90\n" for k in range(100)),
    )
    with pytest.raises(IdentificationError, match="absolute, in Pa"):
        read_area(f)


@cache
def _area_lines():
    return (DATA / "area.csv").read_text().splitlines()


def _area_subset(tmp_path, keep, edit=None):
    lines = _area_lines()
    head = [ln for ln in lines if ln.startswith("#") or ln.startswith("run")]
    body = [ln for ln in lines if ln[:1].isdigit()]
    rows = [ln for ln in body if keep(ln.split(","))]
    if edit:
        rows = edit(rows)
    return _write(tmp_path / "area.csv", "\n".join(head + rows) + "\n")


def test_too_little_load_coverage(tmp_path):
    f = _area_subset(tmp_path, lambda c: float(c[4]) == 90.0)
    with pytest.raises(IdentificationError, match="area.csv: too little load coverage: loads 90"):
        identify_area(read_area(f), base().gas, base().load, (14.0, 45.0), Z_RANGE)


def test_rows_below_ambient_excluded_and_counted(tmp_path):
    def edit(rows):
        out = []
        for ln in rows:
            c = ln.split(",")
            if c[0] == "3" and 5.0 <= float(c[1]) < 5.1:  # 10 samples mid-run
                c[3] = "100000.0"
            out.append(",".join(c))
        return out

    f = _area_subset(tmp_path, lambda c: True, edit)
    with pytest.warns(IdentificationWarning, match=r"area.csv: 10 sample\(s\) with p <= p0"):
        fit = identify_area(read_area(f), base().gas, base().load, (14.0, 45.0), Z_RANGE)
    assert fit.n_below_p0 == 10


def test_valve_needs_two_voltages_each_way(tmp_path):
    lines = (DATA / "valve.csv").read_text().splitlines()
    keep = [
        ln
        for ln in lines
        if not ln[:1].isdigit() or float(ln.split(",")[2]) in (5.0, -5.0, -2.0, 0.3)
    ]
    f = _write(tmp_path / "valve.csv", "\n".join(keep) + "\n")
    with pytest.raises(
        IdentificationError, match="valve.csv: too few set-point voltages with filling"
    ):
        identify_valve(f, base().gas)


def test_friction_one_direction_keeps_base(tmp_path):
    lines = (DATA / "friction.csv").read_text().splitlines()
    keep = [ln for ln in lines if not ln[:1].isdigit() or int(ln.split(",")[0]) % 2 == 1]
    f = _write(tmp_path / "friction.csv", "\n".join(keep) + "\n")
    with pytest.warns(IdentificationWarning, match="one direction only"):
        fit = identify_friction(
            read_friction(f), truth().muscle.area_coeffs, base().gas, base().load, (10.0, 30.0)
        )
    assert fit.identified == () and (fit.coulomb_N, fit.viscous_Ns_per_m) == (10.0, 30.0)


def test_friction_one_speed_keeps_base_viscous(tmp_path):
    lines = (DATA / "friction.csv").read_text().splitlines()
    keep = [ln for ln in lines if not ln[:1].isdigit() or int(ln.split(",")[0]) in (5, 6)]
    f = _write(tmp_path / "friction.csv", "\n".join(keep) + "\n")
    with pytest.warns(IdentificationWarning, match="one speed per direction"):
        fit = identify_friction(
            read_friction(f), truth().muscle.area_coeffs, base().gas, base().load, (10.0, 30.0)
        )
    assert fit.identified == ("coulomb",) and fit.viscous_Ns_per_m == 30.0
    # f_c absorbs the viscous term at that speed (0.1 m/s): 14 + (45 - 30) * 0.1
    assert fit.coulomb_N == pytest.approx(14.0 + 1.5, abs=0.5)


def _generator():
    spec = importlib.util.spec_from_file_location(
        "make_example_data", ROOT / "tools" / "make_example_data.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_example_data_reproducible(tmp_path):
    """The fast experiments of the generator reproduce the shipped files byte for byte."""
    gen = _generator()
    t = gen.true_params()  # the physics of the shipped true rig (its controller part follows
    assert (t.gas, t.muscle, t.valve, t.load) == (
        truth().gas,
        truth().muscle,
        truth().valve,
        truth().load,
    )  # the reference rig's)
    gen.write_volume(tmp_path, truth(), 20260501)
    gen.write_valve(tmp_path, truth(), 20260501)
    for name in ("volume.csv", "valve.csv"):
        assert (tmp_path / name).read_bytes() == (DATA / name).read_bytes(), name


def test_atomic_write_failure_keeps_file(tmp_path, monkeypatch):
    import os

    out = tmp_path / "rig.toml"
    out.write_text("previous\n")

    def fail(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_atomic(out, "new\n")
    assert out.read_text() == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["rig.toml"]


def test_energy_balance_warning(tmp_path):
    from pamgen.identify.pipeline import _work_balance

    p = truth().replace(muscle__volume_coeffs=(1.5e-3, 5.0e-3, 0.0, 0.0))  # dV/dz < A at z_min
    files = {"area": tmp_path / "area.csv", "volume": tmp_path / "volume.csv"}
    with pytest.warns(IdentificationWarning, match=r"area.csv and .*volume.csv: dV/dz = 0\.7"):
        _work_balance(files, p)


# ------------------------------------------------- pressures that cannot be right (issue 13)
def _area_with_pressure(tmp_path, f):
    def edit(rows):
        out = []
        for ln in rows:
            c = ln.split(",")
            c[3] = f"{f(float(c[3])):.1f}"
            out.append(",".join(c))
        return out

    return _area_subset(tmp_path, lambda c: True, edit)


def _fit_area(path):
    return identify_area(read_area(path), base().gas, base().load, (14.0, 45.0), Z_RANGE)


def test_clean_data_show_no_pressure_offset():
    fit = _fit_area(DATA / "area.csv")
    assert fit.offset_Pa is not None
    assert abs(fit.offset_Pa) < 100.0  # the synthetic sensor has none (200 Pa noise)
    assert fit.offset_se_Pa < 50.0


def test_relative_pressure_is_an_error(tmp_path):
    p0 = base().gas.ambient_pressure_Pa
    f = _area_with_pressure(tmp_path, lambda p: p - p0)
    with pytest.raises(IdentificationError, match=r"area.csv: pressures look relative \(gauge\)"):
        _fit_area(f)


@pytest.mark.parametrize("offset", [20e3, -8e3])
def test_pressure_offset_beyond_the_bound_is_refused(tmp_path, offset):
    f = _area_with_pressure(tmp_path, lambda p: p + offset)
    with pytest.raises(IdentificationError, match="pressure-sensor offset") as exc:
        _fit_area(f)
    reported = float(str(exc.value).split("reads ")[1].split(" ")[0]) * 1e3
    assert reported == pytest.approx(offset, abs=0.05 * abs(offset))
    assert "beyond the 5 kPa" in str(exc.value)


def test_small_pressure_offset_is_estimated_and_warned(tmp_path):
    f = _area_with_pressure(tmp_path, lambda p: p + 2.0e3)
    with pytest.warns(IdentificationWarning, match="pressure-sensor offset"):
        fit = _fit_area(f)
    assert fit.offset_Pa == pytest.approx(2.0e3, abs=100.0)


def test_single_nan_cell_drops_the_row_with_a_warning(tmp_path):
    """The docs promise: rows with a missing/NaN cell are dropped with a warning."""

    def edit(rows):
        c = rows[5000].split(",")
        c[3] = "nan"
        rows[5000] = ",".join(c)
        c = rows[12000].split(",")
        c[2] = ""
        rows[12000] = ",".join(c)
        return rows

    f = _area_subset(tmp_path, lambda c: True, edit)
    with pytest.warns(IdentificationWarning) as rec:
        fit = _fit_area(f)
    texts = [str(w.message) for w in rec]
    assert any("2 row(s) with a missing, NaN or infinite value dropped" in t for t in texts), texts
    assert any("split into 2 pieces" in t for t in texts), texts
    clean = _fit_area(DATA / "area.csv")
    z = np.linspace(*Z_RANGE, 50)
    rel = np.abs(npoly.polyval(z, fit.coeffs) / npoly.polyval(z, clean.coeffs) - 1.0)
    assert rel.max() < 1e-3  # two dropped samples (and 4 x 0.3 s of cut edges) change ~nothing


@pytest.mark.parametrize(
    "target",
    ["/proc/pamgen-x/rig.toml", "/sys/pamgen-x/rig.toml", "DIR"],
    ids=["proc", "sys", "dir"],
)
def test_cli_os_error_is_exit_2(tmp_path, capsys, monkeypatch, target):
    import pamgen.identify as mi
    from pamgen.cli.main import main

    monkeypatch.setattr(mi, "identify_dir", lambda d, b, *a: identified())
    out = tmp_path if target == "DIR" else Path(target)  # a directory as --out
    code = main(["identify", str(DATA), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: --out ") and "Traceback" not in err, err
