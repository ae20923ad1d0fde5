"""Exact ZOH discretisation of the observer and the discrete velocity estimator.

Evidence used: ``scipy.linalg.expm`` of the continuous observer matrix (written numerically from
eq. 31 here), ``scipy.signal.cont2discrete`` and the augmented-matrix exponential for the input
matrix, ``exp(O Ts)`` for the discrete eigenvalues, Ackermann's formula for the estimator gain and
simulations of polynomial tracking errors through the controller kernel.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.signal import cont2discrete

from pamgen.model import signals as sg
from pamgen.model.parameters import RigParams

# --------------------------------------------------------------------------- observer (eq. 31)


def continuous_observer(params: RigParams, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """F = A11 - H A21 and the input matrix [G_u, E_zdot] of eq. (31), from the physics."""
    m, fv = params.load.mass_kg, params.load.viscous_friction_Ns_per_m
    Kp = params.controller.force_loop_gain_per_s
    A11 = np.array([[0.0, 0.0], [Kp, -Kp]])
    A21 = np.array([[0.0, 0.0], [0.0, 1.0 / m]])
    A22 = np.array([[0.0, 1.0], [0.0, -fv / m]])
    B1 = np.array([0.0, Kp])
    Hm = np.array([[0.0, H[0]], [0.0, H[1]]])
    F = A11 - Hm @ A21
    E = F @ Hm - Hm @ A22  # A12 = 0, B2 = 0
    assert np.all(E[:, 0] == 0.0)  # the z column vanishes: only zdot drives the observer
    return F, np.column_stack([B1, E[:, 1]])


def rel_err(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Column-wise relative error |a - b| / max|b| of two matrices."""
    return np.abs(a - b).max(axis=0) / np.abs(b).max(axis=0)


def check_observer_discretisation(
    params: RigParams, g: dict[str, np.ndarray], tol: float = 1e-12
) -> None:
    Ts = params.controller.sample_period_s
    Op = np.array(params.controller.observer_poles_per_s)
    F, G = continuous_observer(params, g["H"])
    phi, gamma = g["obs_phi"], g["obs_gamma"]
    # transition matrix
    phi_ref = sla.expm(F * Ts)
    assert np.abs(phi - phi_ref).max() <= tol * np.abs(phi_ref).max()
    # input matrix, two independent references
    Ad, Bd, *_ = cont2discrete((F, G, np.eye(2), np.zeros((2, 2))), Ts, method="zoh")
    aug = np.zeros((4, 4))
    aug[:2, :2], aug[:2, 2:] = F * Ts, G * Ts
    gamma_aug = sla.expm(aug)[:2, 2:]
    assert np.all(rel_err(gamma, gamma_aug) <= tol), rel_err(gamma, gamma_aug)
    assert np.all(rel_err(gamma, Bd) <= 10 * tol), rel_err(gamma, Bd)
    np.testing.assert_allclose(Ad, phi_ref, rtol=0, atol=1e-13)
    # discrete eigenvalues exp(O Ts): compare characteristic polynomials (repeated poles!)
    want = np.poly(np.exp(Op * Ts))
    got = np.array([1.0, -np.trace(phi), np.linalg.det(phi)])
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)


def test_observer_discretisation_random_sets(all_param_sets, gains_of):
    for params in all_param_sets:
        check_observer_discretisation(params, gains_of(params))


@pytest.mark.parametrize(
    ("Op", "Ts"),
    [
        ((-80.0, -100.0), 1e-3),
        ((-100.0, -100.0), 1e-3),  # repeated: the sinhc series branch at x = 0
        ((-100.0, -100.0 * (1 + 1e-12)), 1e-3),  # nearly repeated, far inside the series branch
        ((-100.0, -100.0 * (1 + 1e-6)), 1e-3),  # x = 5e-8
        ((-300.0, -300.2), 1e-3),  # x = 1e-4: at the series threshold
        ((-300.0, -300.2002), 1e-3),  # just above it (sinh/x branch)
        ((-100.0, -140.0), 1e-4),  # tiny O Ts: expm1 avoids cancellation
        ((-400.0, -700.0), 2e-3),  # large O Ts
        ((-30.0, -3000.0), 5e-4),  # widely separated
    ],
)
def test_observer_discretisation_edge_cases(ref_params, gains_of, Op, Ts):
    params = ref_params.replace(controller__observer_poles_per_s=Op, controller__sample_period_s=Ts)
    check_observer_discretisation(params, gains_of(params))


def test_repeated_observer_poles_are_a_jordan_block(ref_params, gains_of):
    """O1 == O2: Phi is exp of a non-diagonalisable F; Phi - e^{O Ts} I is nilpotent, not 0."""
    params = ref_params.replace(controller__observer_poles_per_s=(-120.0, -120.0))
    g = gains_of(params)
    Ts = params.controller.sample_period_s
    N = g["obs_phi"] - np.exp(-120.0 * Ts) * np.eye(2)
    assert np.abs(N).max() > 1e-3
    assert np.abs(N @ N).max() < 1e-14


def test_observer_discrete_step_matches_continuous_simulation(ref_params, gains_of):
    """With u and zdot held over the sample, rho[k+1] = Phi rho[k] + Gamma [u, zdot] is exact."""
    from scipy.integrate import solve_ivp

    g = gains_of(ref_params)
    Ts = ref_params.controller.sample_period_s
    F, G = continuous_observer(ref_params, g["H"])
    rho = np.array([12.0, -340.0])
    w = np.array([150.0, 0.04])
    sol = solve_ivp(lambda t, r: F @ r + G @ w, (0.0, Ts), rho, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(g["obs_phi"] @ rho + g["obs_gamma"] @ w, sol.y[:, -1], rtol=1e-10)


# --------------------------------------------------------------------------- velocity estimator


def triple_integrator(Ts: float) -> np.ndarray:
    """exp([[0,1,0],[0,0,1],[0,0,0]] Ts), computed with scipy."""
    return sla.expm(np.diag([1.0, 1.0], 1) * Ts)


def test_velocity_estimator_characteristic_polynomial(all_param_sets, gains_of):
    """(I - L c) Phi has the triple eigenvalue exp(lambda Ts) (checked by coefficients)."""
    for params in all_param_sets:
        Ts = params.controller.sample_period_s
        lam = params.controller.velocity_observer_pole_per_s
        L = gains_of(params)["vel_gain"].reshape(3, 1)
        c = np.array([[1.0, 0.0, 0.0]])
        M = (np.eye(3) - L @ c) @ triple_integrator(Ts)
        # similarity with D = diag(1, Ts, Ts^2) makes all entries O(1); the char. poly is invariant
        D = np.diag([1.0, Ts, Ts * Ts])
        Ms = np.linalg.solve(D, M @ D)
        t1, t2 = np.trace(Ms), np.trace(Ms @ Ms)
        got = np.array([1.0, -t1, 0.5 * (t1 * t1 - t2), -np.linalg.det(Ms)])
        zeta = np.exp(lam * Ts)
        want = np.array([1.0, -3 * zeta, 3 * zeta**2, -(zeta**3)])
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)


def test_velocity_estimator_gain_matches_ackermann(all_param_sets, gains_of):
    """Ackermann for the current-form observer: Phi - L (c Phi), L = alpha(Phi) Ob^-1 e3."""
    for params in all_param_sets:
        Ts = params.controller.sample_period_s
        zeta = np.exp(params.controller.velocity_observer_pole_per_s * Ts)
        Phi = triple_integrator(Ts)
        c = np.array([[1.0, 0.0, 0.0]])
        Ob = np.vstack([c @ Phi, c @ Phi @ Phi, c @ Phi @ Phi @ Phi])
        X = Phi - zeta * np.eye(3)
        L = X @ X @ X @ np.linalg.solve(Ob, np.array([0.0, 0.0, 1.0]))
        np.testing.assert_allclose(gains_of(params)["vel_gain"], L, rtol=1e-9)


def run_estimator_kernel(params: RigParams, err, n: int, zdot_d: float = 0.0):
    """Feed z = z_d + e(t) through the controller kernel; return times, e'(t) estimates."""
    from pamgen.model.reference import ReferenceController

    rc = ReferenceController(params)
    Ts = params.controller.sample_period_s
    z_d0 = 0.15
    st = None
    out = []
    p_pred = sg.index(sg.STATE, "p_pred_Pa")
    for k in range(n):
        t = k * Ts
        zd = z_d0 + zdot_d * t
        ref = np.array([zd, zdot_d, 0.0, 0.0])
        # the pressure reading is the controller's own prediction: the pressure channel sees
        # the model's pressure exactly (no residual), the position channel the error e(t)
        meas = np.array([zd + err(t), 4.0e5 if st is None else st[p_pred]])
        if st is None:  # the estimate starts at the first sample, at the reference's rates
            st = rc.init_state(meas, ref, braked=True)
        r = rc.step(st, meas, ref)
        assert r.status & (sg.FAULT_MASK | sg.SUPERVISION_MASK) == 0
        st = r.state
        out.append((t, r.diagnostic("vel_est_m_per_s") - zdot_d, st[3], st[4]))
    return np.array(out)


def test_velocity_estimator_tracks_quadratic_error_exactly(ref_params):
    """The triple-integrator model holds any quadratic error: zero steady-state estimation error."""
    a, b, cc = 2.0e-3, -4.0e-3, 6.0e-3
    h = run_estimator_kernel(ref_params, lambda t: a + b * t + cc * t * t, 400)
    t = h[-50:, 0]
    np.testing.assert_allclose(h[-50:, 1], b + 2 * cc * t, rtol=0, atol=1e-10)
    np.testing.assert_allclose(h[-50:, 3], 2 * cc, rtol=0, atol=1e-7)


def test_velocity_estimator_ramp_rate_zero_steady_state_error(ref_params):
    """A ramp error (and a moving reference) gives the exact rate after the transient."""
    h = run_estimator_kernel(ref_params, lambda t: 1.0e-3 + 5.0e-3 * t, 300, zdot_d=-0.1)
    np.testing.assert_allclose(h[-50:, 1], 5.0e-3, rtol=0, atol=1e-11)


def test_velocity_estimator_cubic_error_has_the_predicted_constant_bias(ref_params, gains_of):
    """e''' != 0 is outside the model: the estimate settles to the bias (I-M)^-1 (I-Lc) w."""
    j = 0.3  # m/s^3
    Ts = ref_params.controller.sample_period_s
    h = run_estimator_kernel(ref_params, lambda t: j * t**3 / 6, 400)
    t = h[-1, 0]
    L = gains_of(ref_params)["vel_gain"].reshape(3, 1)
    c = np.array([[1.0, 0.0, 0.0]])
    IL = np.eye(3) - L @ c
    M = IL @ triple_integrator(Ts)
    w = j * np.array([Ts**3 / 6, Ts**2 / 2, Ts])
    bias = np.linalg.solve(np.eye(3) - M, IL @ w)  # true minus estimated state
    assert abs((j * t * t / 2 - h[-1, 1]) - bias[1]) < 1e-10
    # and the bias is small: the rate error is 8.7 um/s for 0.3 m/s^3 (reference rig)
    assert abs(bias[1]) < 1e-4


def test_prediction_error_bound_is_the_l1_norm_of_the_innovation_response(all_param_sets, gains_of):
    """vel_pred_err = 2 j_max ||h||_1, h the innovation's response to one unit of unmodelled
    jerk, simulated here from the recursion (not the closed form (Ts / (1 - zeta))^3); h is
    non-negative, so no jerk history within j_max makes the prediction miss by more."""
    c = np.array([[1.0, 0.0, 0.0]])
    for params in all_param_sets:
        Ts = params.controller.sample_period_s
        g = gains_of(params)
        L = g["vel_gain"].reshape(3, 1)
        Phi = triple_integrator(Ts)
        G = np.array([[Ts**3 / 6], [Ts**2 / 2], [Ts]])
        A, B = (np.eye(3) - L @ c) @ Phi, (np.eye(3) - L @ c) @ G
        x = B.copy()  # the estimate's error after the impulse's own sample
        h = [(c @ G).item()]
        for _ in range(int(60.0 / (abs(params.controller.velocity_observer_pole_per_s) * Ts))):
            h.append((c @ Phi @ x).item())
            x = A @ x
        h = np.array(h)
        assert h.min() >= -1e-12 * h.max()
        j_max = g["plaus"][2]
        np.testing.assert_allclose(g["vel_pred_err"][0], 2.0 * j_max * h.sum(), rtol=1e-9)
