"""benchmarks.reference_rig_figures against an independent hand calculation.

Each figure the command takes from the model's functions is computed again here from the
parameter file's numbers alone: Saint-Venant's flow written out (eq. 5 with the choked
branch, by powers, not the model's root form), the hold pressure and the held range by
``scipy.optimize.brentq`` on the force balance (p - p0) A(z) = m g, A(z) by numpy's
polynomial.  The reference rig and seeded variants of it (other loads, supply pressures,
valve gains) are checked, so that a figure that ignored the file would fail.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest
from scipy.optimize import brentq

from benchmarks import reference_rig_figures as rrf
from pamgen.model.parameters import RigParams

REL = 1e-9


def _area(params: RigParams, z: float) -> float:
    return float(np.polynomial.polynomial.polyval(z, params.muscle.area_coeffs))


def _volume(params: RigParams, z: float) -> float:
    return float(np.polynomial.polynomial.polyval(z, params.muscle.volume_coeffs))


def _saint_venant(p_up: float, p_down: float, area: float, params: RigParams, T: float) -> float:
    """Eq. (5): a p_up psi(p_down/p_up), choked below b* = (2/(eta+1))^(eta/(eta-1))."""
    eta, R = params.gas.heat_capacity_ratio, params.gas.R_J_per_kgK
    b = (2.0 / (eta + 1.0)) ** (eta / (eta - 1.0))
    r = min(max(p_down / p_up, b), 1.0)
    psi = math.sqrt(2.0 * eta / (R * T * (eta - 1.0)) * (r ** (2 / eta) - r ** ((eta + 1) / eta)))
    return area * p_up * psi


def _inflow(params: RigParams, p: float) -> float:
    v, g = params.valve, params.gas
    ue = v.voltage_max_V - v.zero_shift_V - v.deadzone_halfwidth_V
    return _saint_venant(g.supply_pressure_Pa, p, v.area_gain_m2_per_V * ue, params, g.supply_T_K)


def _exhaust(params: RigParams, p: float) -> float:
    v, g = params.valve, params.gas
    ue = v.zero_shift_V - v.deadzone_halfwidth_V - v.voltage_min_V
    return _saint_venant(p, g.ambient_pressure_Pa, v.area_gain_m2_per_V * ue, params, g.T_K)


def _hold_gauge(params: RigParams, z: float, m: float) -> float:
    """The gauge pressure that balances m g at z: brentq on the force balance."""
    w, a = m * params.load.gravity_m_per_s2, _area(params, z)
    return brentq(lambda dp: dp * a - w, 0.0, 1.0e8, xtol=1e-9, rtol=1e-14)


def _area_root(params: RigParams) -> float:
    """The z beyond z_min where A(z) = 0 (brentq)."""
    return brentq(lambda z: _area(params, z), params.controller.z_min_m, 1.0, xtol=1e-15)


def _held_up_to(params: RigParams, p_abs: float) -> float:
    """Highest z where (p - p0) A(z) = m g: brentq between z_min and the root of A."""
    dp = p_abs - params.gas.ambient_pressure_Pa
    w = params.load.mass_kg * params.load.gravity_m_per_s2
    z_lo, z_hi = params.controller.z_min_m, _area_root(params)
    return brentq(lambda z: dp * _area(params, z) - w, z_lo, z_hi, xtol=1e-15)


def _mass_limit(params: RigParams) -> float:
    """The mass pressure_max holds at z_max: brentq on the force balance over m."""
    dp = params.controller.pressure_max_Pa - params.gas.ambient_pressure_Pa
    a, g = _area(params, params.controller.z_max_m), params.load.gravity_m_per_s2
    return brentq(lambda m: dp * a - m * g, 0.0, 1e4, xtol=1e-12)


def _variants(ref: RigParams) -> list[RigParams]:
    rng = np.random.default_rng(20240611)
    out = [ref]
    for _ in range(2):
        ps = ref.gas.supply_pressure_Pa + rng.uniform(-0.5e5, 0.5e5)
        out.append(
            ref.replace(
                load__mass_kg=float(rng.uniform(60.0, 95.0)),
                gas__supply_pressure_Pa=ps,
                controller__pressure_max_Pa=ps - 1.0e4,
                valve__area_gain_m2_per_V=float(rng.uniform(3.0e-6, 6.0e-6)),
            )
        )
    return out


@pytest.fixture(scope="module")
def cases(ref_params: RigParams) -> list[tuple[RigParams, dict]]:
    return [(p, rrf.figures(p)) for p in _variants(ref_params)]


def test_supply_and_pressure_limit_figures(cases):
    for params, f in cases:
        g, c, ld = params.gas, params.controller, params.load
        p0, ps, pmax = g.ambient_pressure_Pa, g.supply_pressure_Pa, c.pressure_max_Pa
        hold = _hold_gauge(params, rrf.FIG5_START_M, ld.mass_kg)
        assert f["hold_gauge_Pa_at_fig5_start"] == pytest.approx(hold, rel=REL)
        assert f["inflow_at_hold_fig5_start_kg_per_s"] == pytest.approx(
            _inflow(params, p0 + hold), rel=REL
        )
        assert f["inflow_at_pressure_max_kg_per_s"] == pytest.approx(_inflow(params, pmax), rel=REL)
        assert f["inflow_choked_kg_per_s"] == pytest.approx(_inflow(params, p0), rel=REL)
        assert f["pressure_ratio_at_hold_fig5_start"] == pytest.approx((p0 + hold) / ps, rel=REL)
        assert f["pressure_ratio_at_pressure_max"] == pytest.approx(pmax / ps, rel=REL)
        assert f["mass_limit_at_z_max_kg"] == pytest.approx(_mass_limit(params), rel=REL)
        held = _held_up_to(params, pmax)
        assert f["held_up_to_at_pressure_max_m"] == pytest.approx(held, rel=REL)
        assert f["tracking_margin_m"] == pytest.approx(held - c.z_max_m, abs=1e-12)
        reserve = pmax - p0 - hold
        assert f["pressure_reserve_at_fig5_start_Pa"] == pytest.approx(reserve, rel=REL)
        force = reserve * _area(params, rrf.FIG5_START_M)
        assert f["force_reserve_at_fig5_start_N"] == pytest.approx(force, rel=REL)
        share = force / (ld.mass_kg * ld.gravity_m_per_s2)
        assert f["force_reserve_share_of_weight"] == pytest.approx(share, rel=REL)
        assert f["held_up_to_at_datasheet_max_m"] == pytest.approx(
            _held_up_to(params, p0 + rrf.DATASHEET_MAX_GAUGE_PA), rel=REL
        )
        light = _hold_gauge(params, c.z_min_m, min(rrf.LOADS_KG))
        assert f["hold_gauge_Pa_light_load_at_z_min"] == pytest.approx(light, rel=REL)
        assert f["exhaust_at_hold_light_load_z_min_kg_per_s"] == pytest.approx(
            _exhaust(params, p0 + light), rel=REL
        )


def test_profile_capacity_and_air(cases):
    for params, f in cases:
        g = params.gas
        p0, rt = g.ambient_pressure_Pa, g.R_J_per_kgK * g.T_K
        for row in f["profile"].values():
            z = row["z_m"]
            assert row["area_m2"] == pytest.approx(_area(params, z), rel=REL)
            assert row["volume_m3"] == pytest.approx(_volume(params, z), rel=REL)
            h = 1e-6
            slope = (_area(params, z + h) - _area(params, z - h)) / (2 * h)
            assert row["area_slope_m"] == pytest.approx(slope, rel=1e-7)
            assert row["pull_at_6bar_N"] == pytest.approx(6e5 * _area(params, z), rel=REL)
            for m in rrf.LOADS_KG:
                got = row["hold_gauge_Pa"][f"{m:g}kg"]
                assert got == pytest.approx(_hold_gauge(params, z, m), rel=REL)
        end = _hold_gauge(params, rrf.FIG5_END_M, params.load.mass_kg)
        gauges = {k: 1e5 * float(k.replace("_", ".")) for k in f["capacity"] if k != "fig5_end"}
        gauges["fig5_end"] = end
        assert len(f["capacity"]) == len(rrf.CAPACITY_GAUGES_PA) + 1
        for name, row in f["capacity"].items():
            p = p0 + gauges[name]
            assert row["gauge_Pa"] == pytest.approx(gauges[name], rel=REL, abs=1e-9)
            assert row["inflow_kg_per_s"] == pytest.approx(_inflow(params, p), rel=REL)
            assert row["exhaust_kg_per_s"] == pytest.approx(_exhaust(params, p), rel=REL, abs=0)
        top = (p0 + _hold_gauge(params, rrf.FIG5_START_M, params.load.mass_kg)) * _volume(
            params, rrf.FIG5_START_M
        )
        bottom = (p0 + end) * _volume(params, rrf.FIG5_END_M)
        assert f["air"]["fig5_start_kg"] == pytest.approx(top / rt, rel=REL)
        assert f["air"]["fig5_end_kg"] == pytest.approx(bottom / rt, rel=REL)
        assert f["air"]["difference_kg"] == pytest.approx((top - bottom) / rt, rel=REL)
        assert f["area_root_m"] == pytest.approx(_area_root(params), rel=REL)


def test_valve_figures(cases):
    for params, f in cases:
        g, v, vf = params.gas, params.valve, f["valve"]
        p0, ps = g.ambient_pressure_Pa, g.supply_pressure_Pa
        eta = g.heat_capacity_ratio
        b = (2.0 / (eta + 1.0)) ** (eta / (eta - 1.0))
        e_in = v.voltage_max_V - v.zero_shift_V - v.deadzone_halfwidth_V
        e_out = v.zero_shift_V - v.deadzone_halfwidth_V - v.voltage_min_V
        assert vf["effective_voltage_in_V"] == pytest.approx(e_in, rel=REL)
        assert vf["effective_voltage_out_V"] == pytest.approx(e_out, rel=REL)
        a_in = v.area_gain_m2_per_V * e_in
        assert vf["opening_in_m2"] == pytest.approx(a_in, rel=REL)
        assert vf["orifice_diameter_in_m"] ** 2 * math.pi / 4 == pytest.approx(a_in, rel=REL)
        assert vf["critical_pressure_ratio"] == pytest.approx(b, rel=REL)
        psi = _saint_venant(1.0, b, 1.0, params, g.T_K)
        assert vf["choked_psi_s_per_m"] == pytest.approx(psi, rel=REL)
        assert vf["exhaust_choked_above_Pa"] == pytest.approx(p0 / b, rel=REL)
        assert vf["inflow_choked_below_Pa"] == pytest.approx(b * ps, rel=REL)
        assert vf["inflow_choked_per_volt_kg_per_s_per_V"] == pytest.approx(
            _inflow(params, p0) / e_in, rel=REL
        )
        nominal = _saint_venant(p0 + 6e5, p0 + 5e5, a_in, params, g.supply_T_K)
        assert vf["nominal_flow_kg_per_s"] == pytest.approx(nominal, rel=REL)
        litres = nominal / (101325.0 / (g.R_J_per_kgK * 273.15)) * 6e4
        assert vf["nominal_flow_normal_l_per_min"] == pytest.approx(litres, rel=REL)
        # the controller's inverse has no table (its divisors are the capacity rows' flows)
        assert "table" not in f


def test_the_command_writes_the_json(tmp_path, monkeypatch, capsys):
    out = tmp_path / "figures.json"
    monkeypatch.setattr(sys, "argv", ["reference_rig_figures", "--json", str(out)])
    rrf.main()
    data = json.loads(out.read_text())
    assert data["params"] == "reference_rig.toml"
    assert "inflow_at_pressure_max_kg_per_s" in data
    assert "| full inflow at pressure_max |" in capsys.readouterr().out


def test_holdable_top_stops_at_the_root_of_the_area():
    """Searched past A's root (where p0 + m g / A(z) turns below p0), it is not fooled."""
    from pamgen.core.resources import reference_params_file
    from pamgen.model.experiments import holdable_top
    from pamgen.model.param_io import load_params

    params = load_params(reference_params_file())
    pmax = params.controller.pressure_max_Pa
    for z_hi in (0.35, _area_root(params) + 0.05, 0.6):
        got = holdable_top(params, params.load.mass_kg, pmax, params.controller.z_min_m, z_hi)
        assert got == pytest.approx(_held_up_to(params, pmax), abs=1e-9)
