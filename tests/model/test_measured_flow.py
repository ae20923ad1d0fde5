"""The valve's flow at the measured pressure, computed once per sample for the governor and the law.

The printed kernels take it as an input (``valve_flow``); the reference kernels compute each
their own.  The law's own flow is its flow at the pressure it uses, so the two must agree bit for
bit exactly where the law accepts the reading, and the shared value must be ignored elsewhere.
"""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.core.resources import reference_params_file
from pamgen.model import signals as sg
from pamgen.model.parameters import runtime_fields
from pamgen.model.valve_flow import FLOW_SHAPE_TOL
from pamgen.sim.rig.effects import validate_effects
from pamgen.sim.rig.params import build_rig, read_rig_file
from pamgen.sim.rig.physics import RigPhysics
from pamgen.verify.golden import Oracle
from pamgen.verify.governor_sil import governor_inputs
from pamgen.verify.kernels import update_inputs
from tests.support.sil_support import reference_params

N = 600


@pytest.fixture(scope="module")
def oracle() -> Oracle:
    return Oracle(reference_params())


def _rows(fn, *cols):
    out = fn.map(cols[-1].shape[1])(*cols)
    return [np.asarray(x) for x in (out if isinstance(out, tuple) else (out,))]


def test_the_flow_is_the_independent_plants_valve_at_its_limits_at_the_corrected_reading(oracle):
    """Against the independent plant's valve (pamgen.sim.rig, Saint-Venant written from the
    paper) at the voltage limits, at the reading minus the sensor's offset clamped into
    [p0, ps]; a non-finite reading counts as pressure_max (within the fit's bound)."""
    k, prm = oracle.rc.kernels, oracle.params
    truth = {"spool_tau_s": 0.003, "encoder_resolution_m": 1e-6}
    rig = read_rig_file(reference_params_file())
    plant = RigPhysics(build_rig(rig, truth, validate_effects({})))
    g, v, c = prm.gas, prm.valve, prm.controller
    off = 2.5e3  # a sensor offset: the flow is at the corrected reading
    p_vec = np.array(oracle.prm, float)
    names = [f.c_name for f in runtime_fields()]
    p_vec[names.index("sensors_pressure_offset_Pa")] = off
    rng = np.random.default_rng(31)
    readings = np.concatenate([rng.uniform(0.5e5, 9.5e5, 60), [np.nan, np.inf, -np.inf]])
    got = np.asarray(
        k.valve_flow.map(readings.size)(
            p_vec, oracle.gains, np.vstack([np.full(readings.size, 0.1), readings])
        )
    ).T
    p_c = np.where(np.isfinite(readings), readings - off, c.pressure_max_Pa)
    p_c = np.clip(p_c, g.ambient_pressure_Pa, g.supply_pressure_Pa)
    fill = np.array([plant.valve_flow(x, v.voltage_max_V) for x in p_c])
    vent = np.array([plant.valve_flow(x, v.voltage_min_V) for x in p_c])
    assert np.all(got[:, 0] >= 0.0) and np.all(got[:, 1] <= 0.0)
    tol = 2 * FLOW_SHAPE_TOL * np.array([fill.max(), -vent.min()])
    assert np.all(np.abs(got - np.column_stack([fill, vent])) <= tol + 1e-15)


def test_the_printed_update_equals_the_reference_update_bit_for_bit(oracle):
    """On seeded points of the operating envelope (a tenth with the reading off its prediction:
    bridged, so the law uses its own flow at the prediction), with the reading outside the
    operating range too."""
    k, p, g = oracle.rc.kernels, oracle.prm, oracle.gains
    rng = np.random.default_rng(2026)
    st, y, r = update_inputs(oracle.params, g, rng, N, outside=0.1)
    y[::7, 1] = rng.uniform(0.2e5, 12e5, y[::7].shape[0])  # readings anywhere
    y[3::29, 1] = rng.choice([np.nan, np.inf, -np.inf], y[3::29].shape[0])  # non-finite
    st[5::31, sg.index(sg.STATE, "rho_dis_N")] = np.nan  # lost states: re-initialised
    n = st.shape[0]
    P, G = np.tile(p, (n, 1)).T, np.tile(g, (n, 1)).T
    flow = _rows(k.valve_flow, P, G, y.T)[0]
    plain = _rows(k.update, P, G, st.T, y.T, r.T)
    n_tr = len(k.update_trace)
    printed = _rows(k.update_traced, P, G, st.T, y.T, r.T, flow)[n_tr:]
    for a, b in zip(plain, printed, strict=True):
        np.testing.assert_array_equal(a, b)
    # the shared value is read exactly where the reading is accepted (neither P_IMPLAUSIBLE
    # nor P_FAULT): a wrong one changes the law's state there and nowhere else
    wrong = _rows(k.update_traced, P, G, st.T, y.T, r.T, flow * 1.01)[n_tr:]
    status = plain[3].ravel().astype(int)
    rejected = (status & (sg.status_bit("P_IMPLAUSIBLE") | sg.status_bit("P_FAULT"))) != 0
    changed = np.any(wrong[1] != plain[1], axis=0)
    assert 0.05 * n < rejected.sum() < 0.9 * n  # both classes drawn
    np.testing.assert_array_equal(changed, ~rejected)


def test_the_printed_governor_equals_the_reference_governor_bit_for_bit(oracle):
    """On the governor SIL's points of every class (non-finite readings among them)."""
    gk, k, p, g = oracle.rc.governor, oracle.rc.kernels, oracle.prm, oracle.gains
    rng = np.random.default_rng(77)
    gov, meas, ref = governor_inputs(oracle, rng, N)
    n = gov.shape[0]
    P, G = np.tile(p, (n, 1)).T, np.tile(g, (n, 1)).T
    flow = _rows(k.valve_flow, P, G, meas.T)[0]
    plain = _rows(gk.step, P, G, gov.T, meas.T, ref.T)
    printed = _rows(gk.step_with_flow, P, G, gov.T, meas.T, ref.T, flow)
    assert not np.all(np.isfinite(meas[:, 1]))  # a non-finite reading among them
    for a, b in zip(plain, printed, strict=True):
        np.testing.assert_array_equal(a, b)
