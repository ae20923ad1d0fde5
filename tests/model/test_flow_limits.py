"""The valve's flow limits of the lean law: the fitted Saint-Venant flow function."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from pamgen.core.resources import reference_params_file
from pamgen.model import valve_flow as vf
from pamgen.model.param_io import load_params
from pamgen.model.symbols import numeric_view, with_constants
from pamgen.sim.rig.effects import validate_effects
from pamgen.sim.rig.params import build_rig, read_rig_file
from pamgen.sim.rig.physics import RigPhysics


@pytest.mark.parametrize("eta", [1.4, 1.3, 1.667, 1.1])
def test_fitted_shape_is_within_its_bound_of_the_exact_flow_function(eta):
    """Over ratios in [0, 1] (denser than the fit's own check near r = 1) the fit stays within
    FLOW_SHAPE_TOL of psi(r)/psi* from eq. (5) with its choked branch."""
    fit = vf.flow_shape_fit(eta)
    assert fit.max_error <= vf.FLOW_SHAPE_TOL
    r = np.concatenate([np.linspace(0.0, 1.0, 50_001), 1.0 - np.logspace(-12, -1, 2000)])
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [vf.fitted_shape(x, fit)])
    got = np.asarray(f(r[None, :]), float).ravel()
    b = vf.critical_pressure_ratio(eta)
    psi = np.array([float(vf.saint_venant_psi(ca.DM(v), eta, 287.0, 300.0)) for v in r[::50]])
    psi_star = float(vf.choked_psi(eta, 287.0, 300.0))
    np.testing.assert_allclose(got[::50], psi / psi_star, rtol=0, atol=vf.FLOW_SHAPE_TOL)
    assert np.all(np.abs(got[r <= b] - 1.0) <= vf.FLOW_SHAPE_TOL)
    assert got[-2001] == 0.0 or abs(got[r == 1.0][0]) <= vf.FLOW_SHAPE_TOL


def test_flow_limits_are_the_independent_plants_valve_flow_at_the_voltage_limits():
    """The limits the controller uses at pressures from ambient to supply agree with the
    independent plant's valve at its voltage limits within the bound (of the choked flow)."""
    params = load_params(reference_params_file())
    prm = with_constants(numeric_view(params), params)
    truth = {"spool_tau_s": 0.003, "encoder_resolution_m": 1e-6}
    plant = RigPhysics(
        build_rig(read_rig_file(reference_params_file()), truth, validate_effects({}))
    )
    g, v = params.gas, params.valve
    p_all = np.linspace(g.ambient_pressure_Pa, g.supply_pressure_Pa, 401)
    lim = [vf.valve_flow_limits(ca.DM(p), prm, g.heat_capacity_ratio) for p in p_all]
    fill = np.array([plant.valve_flow(p, v.voltage_max_V) for p in p_all])
    vent = np.array([plant.valve_flow(p, v.voltage_min_V) for p in p_all])
    scale_in, scale_out = fill.max(), -vent.min()
    for (a, b), f_in, f_out in zip(lim, fill, vent, strict=True):
        assert abs(float(a) - f_in) <= 2 * vf.FLOW_SHAPE_TOL * scale_in + 1e-15
        assert abs(float(b) - f_out) <= 2 * vf.FLOW_SHAPE_TOL * scale_out + 1e-15


def test_no_fit_within_an_impossible_bound(monkeypatch):
    """Generation stops when no polynomial meets the bound (it is checked, not assumed)."""
    monkeypatch.setattr(vf, "FLOW_SHAPE_TOL", 1e-18)
    vf.flow_shape_fit.cache_clear()
    with pytest.raises(ValueError, match="no polynomial"):
        vf.flow_shape_fit(1.4)
    vf.flow_shape_fit.cache_clear()
