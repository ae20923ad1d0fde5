"""The experiment file: defaults derived from the parameter file, every rule by its key, and the
derived model quantities against independent computations (scipy, a simulated filter)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pamgen.model import experiments as ex
from pamgen.model.experiment_file import (
    KEYS,
    ExperimentFileError,
    keys_markdown,
    load_schedule,
    schedule_from_dict,
)
from pamgen.model.experiment_program import build_program
from pamgen.model.experiment_rules import SAMPLE_RECORD_BYTES
from pamgen.model.param_io import load_params
from pamgen.model.symbols import numeric_view
from pamgen.model.valve_flow import valve_mass_flow
from tests.support.sil_support import ROOT

REF = ROOT / "params" / "reference_rig.toml"


@pytest.fixture(scope="module")
def params():
    return load_params(REF)


def problems(data, params) -> dict[str, str]:
    with pytest.raises(ExperimentFileError) as exc:
        schedule_from_dict(data, params, "x.toml")
    out: dict[str, str] = {}
    for v in exc.value.violations:
        out[v.key] = f"{out[v.key]}; {v.rule}" if v.key in out else v.rule
    assert str(exc.value).startswith("invalid experiment file x.toml")
    return out


def test_defaults_follow_the_parameter_file(params):
    s = load_schedule(None, params)
    v = params.valve
    edge = v.zero_shift_V + v.deadzone_halfwidth_V
    assert s["valve"]["fill_voltages_V"][:5] == pytest.approx(
        [edge + d for d in (0.3, 0.5, 0.8, 1.5, 3.0)]
    )
    assert s["valve"]["fill_voltages_V"][-1] == v.voltage_max_V
    assert s["valve"]["vent_voltages_V"][0] == pytest.approx(
        v.zero_shift_V - v.deadzone_halfwidth_V - 0.3
    )
    assert s["valve"]["inside_voltages_V"] == [v.zero_shift_V]
    m = params.load.mass_kg
    assert s["area"]["loads_kg"] == pytest.approx(list(np.linspace(m / 3, 4 * m / 3, 7)))
    assert s["friction"]["loads_kg"] == pytest.approx([2 * m / 3, 4 * m / 3])
    # another rig: its zero, half-width and mass move the defaults with them
    other = params.replace(
        valve__zero_shift_V=0.3, valve__deadzone_halfwidth_V=0.5, load__mass_kg=60.0
    )
    s2 = load_schedule(None, other)
    assert s2["valve"]["fill_voltages_V"][0] == pytest.approx(0.3 + 0.5 + 0.3)
    assert s2["area"]["loads_kg"][0] == pytest.approx(20.0)
    assert s2.digest() != s.digest()


def test_friction_top_is_where_the_heaviest_load_is_still_held(params):
    s = load_schedule(None, params)
    m = max(s["friction"]["loads_kg"])
    c = params.controller
    limit = params.gas.ambient_pressure_Pa + 0.75 * (
        c.pressure_max_Pa - params.gas.ambient_pressure_Pa
    )
    z = s["friction"]["z_high_m"]
    # p0 + m g / A(z), computed here from the polynomial, not from the model's function
    area = np.polynomial.polynomial.polyval(z, params.muscle.area_coeffs)
    hold = params.gas.ambient_pressure_Pa + m * params.load.gravity_m_per_s2 / area
    assert hold <= limit * (1 + 1e-9)
    area_up = np.polynomial.polynomial.polyval(z + 0.001, params.muscle.area_coeffs)
    assert params.gas.ambient_pressure_Pa + m * 9.81 / area_up > limit


def test_every_explicit_value_wins_and_the_rest_stays_derived(params):
    s = schedule_from_dict({"area": {"loads_kg": [40, 80, 120]}}, params, "f.toml")
    assert s["area"]["loads_kg"] == [40.0, 80.0, 120.0]
    assert s.explicit == {"area.loads_kg"}
    assert "loads_kg = [40.0, 80.0, 120.0]\n" in s.to_toml()
    assert "opening_V = 0.1  # derived" in s.to_toml()


@pytest.mark.parametrize(
    ("data", "key", "words"),
    [
        ({"area": {"loads": [1]}}, "area.loads", "unknown key (did you mean 'loads_kg'?)"),
        ({"valv": {}}, "[valv]", "unknown table (did you mean [valve]?)"),
        ({"area": {"loads_kg": [30, "x", 90]}}, "area.loads_kg[1]", "must be a finite number"),
        ({"area": {"loads_kg": 90}}, "area.loads_kg", "non-empty array"),
        ({"area": {"opening_V": -0.1}}, "area.opening_V", "must be > 0"),
        ({"valve": {"enabled": 1}}, "valve.enabled", "must be a bool"),
        ({"volume": {"fills_per_position": 1.5}}, "volume.fills_per_position", "integer"),
        ({"valve": {"fill_voltages_V": [0.05, 1.0]}}, "valve.fill_voltages_V[0]", "above"),
        ({"valve": {"vent_voltages_V": [-1.0, 0.5]}}, "valve.vent_voltages_V[1]", "below"),
        ({"valve": {"inside_voltages_V": [0.9]}}, "valve.inside_voltages_V[0]", "dead zone"),
        ({"valve": {"fill_voltages_V": [1.0, 1.0]}}, "valve.fill_voltages_V", "repeat"),
        ({"valve": {"fill_voltages_V": [1.0]}}, "valve.fill_voltages_V", "at least 2"),
        ({"volume": {"voltage_V": 2.5}}, "volume.voltage_V", "one of valve.fill_voltages_V"),
        ({"valve": {"enabled": False}}, "volume.enabled", "needs the valve experiment"),
        ({"volume": {"positions_m": [0.1, 0.2]}}, "volume.positions_m", "8 points at 4"),
        ({"volume": {"positions_m": [0.1, 0.15, 0.2, 0.25]}}, "volume.positions_m", "cover"),
        ({"area": {"loads_kg": [30, 40]}}, "area.loads_kg", "3 distinct loads"),
        ({"area": {"z_top_m": 0.2}}, "area.z_top_m", "above z_max"),
        ({"area": {"log_rate_Hz": 300}}, "area.log_rate_Hz", "must divide the loop rate"),
        ({"volume": {"log_rate_Hz": 1000}}, "volume.log_rate_Hz", "more than the 11520 B/s"),
        ({"friction": {"z_high_m": 0.4}}, "friction.z_high_m", "operating range"),
        (
            {"friction": {"loads_kg": [200.0], "z_high_m": 0.28}},
            "friction.z_high_m",
            "controller.pressure_max_Pa",
        ),
        (
            {"friction": {"speeds_m_per_s": [2.0], "accel_m_per_s2": 30.0, "jerk_m_per_s3": 900.0}},
            "friction.speeds_m_per_s",
            "envelope",
        ),
        (
            {"valve": {"fill_openings_V": [0.3], "fill_voltages_V": [1.0, 2.0]}},
            "valve.fill_openings_V",
            "not both",
        ),
    ],
)
def test_each_rule_names_its_key(params, data, key, words):
    found = problems(data, params)
    assert key in found, found
    assert words in found[key] or words in key, found[key]


def test_every_problem_is_reported_at_once(params):
    found = problems(
        {"area": {"opening_V": 0.0, "loads_kg": [-1, 50]}, "friction": {"accel_m_per_s2": "fast"}},
        params,
    )
    assert {"area.opening_V", "area.loads_kg[0]", "friction.accel_m_per_s2"} <= set(found)


def test_bad_files_are_named(tmp_path, params):
    bad = tmp_path / "bad.toml"
    bad.write_text("[area\nloads_kg = 1", encoding="utf-8")
    with pytest.raises(ExperimentFileError, match="is not TOML"):
        load_schedule(bad, params)
    with pytest.raises(ExperimentFileError, match="cannot be read"):
        load_schedule(tmp_path / "missing.toml", params)


def test_link_rule_is_the_record_size_times_the_rate(params):
    # 115200 baud, 8N1: 11520 B/s; 720 Hz of 16-byte records fit, 1000 Hz do not
    assert SAMPLE_RECORD_BYTES == 16
    ok = schedule_from_dict(
        {"log": {"link_baud": 230400}, "volume": {"log_rate_Hz": 1000}}, params, "f"
    )
    assert ok["volume"]["log_rate_Hz"] == 1000


def test_fill_time_matches_an_ode_solver(params):
    """The closed-form quadrature against scipy integrating dp/dt = R T / V phi(p, U)."""
    view = numeric_view(params)
    g = params.gas
    u, vol = 1.22, 10e-3

    def rhs(_t, y):
        return [g.R_J_per_kgK * g.T_K / vol * float(valve_mass_flow(y[0], u, view))]

    target = 2.5e5
    ev = lambda _t, y: y[0] - target  # noqa: E731
    ev.terminal = True
    sol = solve_ivp(rhs, (0, 100), [g.ambient_pressure_Pa], events=ev, rtol=1e-10, atol=1e-6)
    t_ode = float(sol.t_events[0][0])
    assert ex.fill_time(params, u, vol, g.ambient_pressure_Pa, target) == pytest.approx(
        t_ode, rel=1e-4
    )
    assert math.isinf(ex.fill_time(params, params.valve.zero_shift_V, vol, 1.1e5, 2e5))


def test_rate_noise_matches_the_filter_on_white_noise(params):
    """The variance formula against the sequencer's filter run on seeded white noise."""
    w, ts, sigma = 20.0, params.controller.sample_period_s, params.sensors.pressure_noise_Pa
    rng = np.random.default_rng(3)
    x1, x2, out = 0.0, 0.0, []
    for e in rng.normal(0.0, sigma, 400_000):
        x2 += ts * (w * w * (e - x1) - 2.0 * w * x2)  # as pam_exp_filter (semi-implicit)
        x1 += ts * x2
        out.append(x2)
    measured = float(np.std(out[20_000:]))
    assert measured == pytest.approx(ex.rate_noise(params, w), rel=0.03)


def test_program_runs_the_experiments_in_their_order(params):
    s = load_schedule(None, params)
    prog = build_program(s, params)
    order = [st.experiment for st in prog if st.op != "end"]
    firsts = [order.index(e) for e in ("valve", "volume", "area", "friction")]
    assert firsts == sorted(firsts)
    # each experiment is contiguous: the order is the stated one, never interleaved
    assert [e for i, e in enumerate(order) if i == 0 or order[i - 1] != e] == [
        "valve",
        "volume",
        "area",
        "friction",
    ]
    runs = {
        e: [st.run for st in prog if st.experiment == e and st.run]
        for e in ("valve", "volume", "area", "friction")
    }
    assert runs["valve"] == list(range(1, 14))
    assert runs["area"] == list(range(1, 15))
    assert len(runs["volume"]) == 12 and len(runs["friction"]) == 16
    asks = [st.ask for st in prog if st.op == "operator"]
    assert asks[:2] == ["connect_vessel", "connect_muscle"]
    assert asks.count("clamp") == 6 and asks.count("set_load") == 9
    assert prog[-1].op == "end"


def test_disabled_experiments_leave_the_program(params):
    s = schedule_from_dict({"friction": {"enabled": False}, "volume": {"enabled": False}}, params)
    prog = build_program(s, params)
    assert {st.experiment for st in prog if st.op != "end"} == {"valve", "area"}


def test_every_key_is_documented():
    for k in KEYS:
        assert k.doc and k.derived, k.name
        assert k.unit or k.rule in ("bool",), k.name
    assert keys_markdown() in (ROOT / "docs" / "experiments.md").read_text(encoding="utf-8")
