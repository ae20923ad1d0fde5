"""The faster simulator (issue 14): same values, less work.

* the truth step's one-``expm1`` stage decays against ``expm1`` in 50-digit arithmetic
  (mpmath); the fast step against the plain one (an ``expm1`` per stage, every division kept);
* ``reciprocal`` equals ``1 / b`` bit for bit; no division by a parameter-only value is left;
* the C CSV writer against Python's ``%.9g`` over values of every magnitude, the rounding ties
  and the decade boundaries, and on a real record;
* the scenario runner's prepared inputs give the same record as a fresh ``run_c``.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
from pathlib import Path

import casadi as ca
import mpmath
import numpy as np
import pytest

from pamgen.codegen.cbuild import compile_c
from pamgen.model.param_io import load_params
from pamgen.model.parameters import flatten
from pamgen.model.truth.plant import build_truth_dp54_step, build_truth_rhs, equilibrium_state
from pamgen.model.truth.rewrite import reciprocal
from pamgen.model.truth.symbolic import DP54_FIXED_INPUTS, expm1_multiples
from pamgen.sim import build as sim_build
from pamgen.sim import harness, simulate
from pamgen.sim.build import BASE_FLAGS, V3_FLAG, sim_flags
from pamgen.sim.csv_text import format_rows, format_rows_python
from pamgen.sim.report import write_csv
from pamgen.sim.runs import ScenarioRunner
from pamgen.sim.scenario import load_scenario
from pamgen.sim.simulate import run_c
from tests.support.graph_checks import divisions_by_fixed

PARAMS_FILE = Path(__file__).resolve().parents[2] / "params" / "reference_rig.toml"
TAU = 3e-3
DBL_EPS = 2.0**-52


def test_expm1_multiples_within_4_ulp_of_expm1():
    rng = np.random.default_rng(3)
    wanted = [18, 27, 72, 80, 90]  # the Dormand-Prince stage fractions in 90ths
    worst = 0.0
    for y in -(10.0 ** rng.uniform(-14, 1, 400)) / 90.0:
        chain = expm1_multiples(math.expm1(y), wanted)
        for n in wanted:
            exact = float(mpmath.expm1(mpmath.mpf(y) * n))
            worst = max(worst, abs(chain[n] - exact) / abs(exact) / DBL_EPS)
    assert worst <= 4.0, worst


def test_expm1_multiples_builds_any_multiple():
    chain = expm1_multiples(math.expm1(-0.01), [3, 5, 7, 11, 13, 100])
    for n in (3, 5, 7, 11, 13, 100):
        assert chain[n] == pytest.approx(math.expm1(-0.01 * n), rel=1e-14)


def test_reciprocal_is_one_over_b_bit_for_bit():
    b = ca.SX.sym("b")
    f = ca.Function("r", [b], [reciprocal(b)])
    rng = np.random.default_rng(4)
    for v in np.concatenate([10.0 ** rng.uniform(-300, 300, 300), -rng.uniform(1e-3, 1e3, 50)]):
        assert float(f(v)) == 1.0 / v


def test_fast_step_equals_plain_step_to_rounding():
    rig = load_params(PARAMS_FILE)
    prm = np.array(flatten(rig))
    fast, plain = build_truth_dp54_step(), build_truth_dp54_step(False)
    assert divisions_by_fixed(plain, DP54_FIXED_INPUTS) > 20  # the check sees them
    assert divisions_by_fixed(fast, DP54_FIXED_INPUTS) == 0
    rhs = build_truth_rhs()
    rng = np.random.default_rng(12)
    for _ in range(200):
        x = equilibrium_state(rig, rng.uniform(0.03, 0.3))
        x[0] *= rng.uniform(0.5, 1.5)
        x[2] = rng.uniform(-0.5, 0.5)
        x[3] = rng.uniform(-6, 6)
        u, h, mass = rng.uniform(-8, 8), 10.0 ** rng.uniform(-7, -2.5), rng.uniform(60, 120)
        k1 = np.asarray(rhs(x, u, prm, mass, TAU), float).ravel()
        a = [np.asarray(o, float).ravel() for o in fast(prm, x, k1, u, mass, TAU, h)]
        b = [np.asarray(o, float).ravel() for o in plain(prm, x, k1, u, mass, TAU, h)]
        scale = np.array([1e5, 0.1, 0.1, 1.0])
        assert np.all(np.abs(a[0] - b[0]) <= 1e-14 * (np.abs(b[0]) + scale)), (a[0], b[0])
        np.testing.assert_allclose(a[1], b[1], rtol=1e-11, atol=1e-9)
        # the error estimates are differences of nearly equal stages: agree to their size
        np.testing.assert_allclose(a[2], b[2], rtol=1e-6, atol=1e-12 * np.abs(b[0]).max())


def _csv_cases(rng: np.random.Generator) -> np.ndarray:
    with np.errstate(over="ignore"):
        mags = np.sign(rng.uniform(-1, 1, 60_000)) * 10.0 ** rng.uniform(-330, 310, 60_000)
    decimals = rng.integers(1, 10**9, 20_000) * 10.0 ** rng.integers(-22, 22, 20_000)
    ties = (rng.integers(10**8, 10**9, 20_000) + 0.5) * 2.0 ** rng.integers(-40, 12, 20_000)
    p = 10.0 ** np.arange(-40, 40)
    bounds = np.concatenate(
        [p, np.nextafter(p, 0), np.nextafter(p, np.inf), 999999999.5 * p, 99999999.95 * p]
    )
    special = [0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, 2.2250738585072014e-308]
    special += [1.7976931348623157e308, 1e-5, 9.999999995e-5, 999999999.5, 123456789.5, 2.5]
    v = np.concatenate([mags, decimals, ties, bounds, special, rng.normal(0, 1e3, 20_000)])
    v = rng.permutation(v)
    return v[: v.size // 16 * 16].reshape(-1, 16)


def test_c_csv_writer_matches_python_percent_9g():
    data = _csv_cases(np.random.default_rng(21))
    assert format_rows(data) == format_rows_python(data)


def test_write_csv_of_a_run_is_python_formatting(tmp_path):
    res = ScenarioRunner(load_scenario("fig5")).run(True, seed=2)
    write_csv(res, tmp_path / "r.csv")
    head = (",".join(res.columns) + "\r\n").encode()
    assert (tmp_path / "r.csv").read_bytes() == head + format_rows_python(res.data)


def test_runner_prepared_inputs_give_the_fresh_record():
    sc = load_scenario("fig5")
    runner = ScenarioRunner(sc)
    for on, seed, noise in ((True, 0, True), (False, 3, True), (True, 4, False), (True, 0, True)):
        got = runner.run(on, seed, noise)
        sigma = sc.truth["pressure_noise_Pa"] if noise else 0.0
        truth = {**sc.truth, "seed": seed, "pressure_noise_Pa": sigma}
        want = run_c(dataclasses.replace(sc, truth=truth), control_on=on)
        np.testing.assert_array_equal(got.data, want.data)
        assert got.integrator == want.integrator


def test_cpu_level_build_gives_the_baseline_record_bit_for_bit(tmp_path, monkeypatch):
    if V3_FLAG not in sim_flags():
        pytest.skip("this CPU does not implement x86-64-v3")
    sc = load_scenario("fig5")
    si = simulate.sim_inputs(sc)
    sources = [*simulate.SOURCES, *sorted(si.generated.glob("*.c"))]
    include = [si.generated, simulate.SIM_SOURCE.parent]
    records = []
    for flags in (BASE_FLAGS, sim_flags()):
        lib = compile_c(sources, tmp_path / f"sim{len(flags)}.so", "double",
                        include=include, extra=flags)  # fmt: skip
        dll = ctypes.CDLL(str(lib))
        harness.bind(dll, "pam_sim_run", ())
        rec, _ = si.run(dll)
        assert rec.plant_status == 0 and len(rec.data) == sc.n_steps
        records.append(rec.data)
    np.testing.assert_array_equal(records[0], records[1])


def test_sim_flags_follow_the_cpu(tmp_path, monkeypatch):
    info = tmp_path / "cpuinfo"
    info.write_text(
        "processor\t: 0\nflags\t\t: fpu sse2 " + " ".join(sim_build.V3_CPU_FLAGS) + "\n"
    )
    assert sim_build.cpu_flags(info) == {"fpu", "sse2"} | sim_build.V3_CPU_FLAGS
    info.write_text("processor\t: 0\nflags\t\t: fpu sse2 avx avx2\n")
    assert not sim_build.V3_CPU_FLAGS <= sim_build.cpu_flags(info)
    assert sim_build.cpu_flags(tmp_path / "missing") == frozenset()
    sim_build.sim_flags.cache_clear()
    monkeypatch.setenv(sim_build.BASELINE_ENV, "1")
    assert sim_build.sim_flags() == sim_build.BASE_FLAGS
    sim_build.sim_flags.cache_clear()
