/*
 * pam_rig.c: independent truth plant (see pam_rig.h; specification: sim/rig/physics.py).
 */
#include "pam_rig.h"

#include <math.h>
#include <stddef.h>

#define PAM_RIG_COUNT_FIELD(name) +1
#define PAM_RIG_NAME_FIELD(name) #name ","

int pam_rig_n_params(void) { return 0 PAM_RIG_FIELDS(PAM_RIG_COUNT_FIELD); }

int pam_rig_sizeof(void) { return (int)sizeof(pam_rig_t); }

const char *pam_rig_field_names(void) { return PAM_RIG_FIELDS(PAM_RIG_NAME_FIELD); }

/* the struct holds doubles only: Python passes a flat array */
typedef char pam_rig_layout_check[(sizeof(pam_rig_params_t) ==
                                   (size_t)(0 PAM_RIG_FIELDS(PAM_RIG_COUNT_FIELD)) * sizeof(double))
                                      ? 1 : -1];

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* sqrt(r^(2/eta) - r^((eta+1)/eta)) with one log and one exp */
static double sv_inner(const pam_rig_t *rig, double ratio)
{
    const double q = exp(log(ratio) * rig->inv_eta);
    const double inner = q * q - ratio * q;
    return sqrt(inner > 0.0 ? inner : 0.0);
}

static double flow_shape_raw(const pam_rig_t *rig, double ratio)
{
    const pam_rig_params_t *p = &rig->p;
    double x;
    if (ratio >= 1.0) {
        return 0.0;
    }
    if (p->flow_model == 0.0) {
        return ratio <= rig->bstar ? rig->shape_star : sv_inner(rig, ratio);
    }
    if (ratio <= p->iso_b) {
        return 1.0;
    }
    x = (ratio - p->iso_b) / (1.0 - p->iso_b);
    return sqrt(1.0 - x * x);
}

double pam_rig_flow_shape(const pam_rig_t *rig, double ratio)
{
    if (ratio >= 1.0) {
        return 0.0;
    }
    if (ratio > rig->p.r_lam) {
        return rig->lam_slope * (1.0 - ratio);
    }
    return flow_shape_raw(rig, ratio);
}

void pam_rig_prepare(const pam_rig_params_t *prm, pam_rig_t *rig)
{
    const double eta = prm->eta;
    const double k = 2.0 * eta / (prm->R * (eta - 1.0));
    const double s = prm->atol_scale;
    rig->p = *prm;
    rig->inv_eta = 1.0 / eta;
    rig->bstar = pow(2.0 / (eta + 1.0), eta / (eta - 1.0));
    if (prm->flow_model == 0.0) {
        rig->k_supply = sqrt(k / prm->T_s);
        rig->k_muscle = sqrt(k / prm->T);
    } else {
        const double per_area = prm->iso_C / prm->valve_c * prm->rho0;
        rig->k_supply = per_area * sqrt(prm->T0 / prm->T_s);
        rig->k_muscle = per_area * sqrt(prm->T0 / prm->T);
    }
    rig->shape_star = sv_inner(rig, rig->bstar);
    rig->shape_lam = flow_shape_raw(rig, prm->r_lam);
    rig->lam_slope = rig->shape_lam / (1.0 - prm->r_lam);
    rig->wn2 = prm->spool_wn * prm->spool_wn;
    rig->two_zeta_wn = 2.0 * prm->spool_zeta * prm->spool_wn;
    rig->inv_tau = 1.0 / prm->spool_tau;
    rig->inv_delta = 1.0 / prm->hys_delta;
    rig->inv_sens_tau = prm->sens_tau > 0.0 ? 1.0 / prm->sens_tau : 0.0;
    rig->RT = prm->R * prm->T;
    rig->atol[0] = 1e-4 * s;  /* p, Pa */
    rig->atol[1] = 1e-11 * s; /* z, m */
    rig->atol[2] = 1e-9 * s;  /* zdot, m/s */
    rig->atol[3] = 1e-8 * s;  /* spool, V */
    rig->atol[4] = 1e-5 * s;  /* spool rate, V/s */
    rig->atol[5] = 1e-9 * s;  /* hysteresis, 1 */
    rig->atol[6] = 1e-4 * s;  /* sensor pressure, Pa */
}

/* mass flow into the muscle through area [m^2] from a reservoir at p_res [Pa] */
static double port_flow(const pam_rig_t *rig, double area, double p_res, int res_is_supply,
                        double p)
{
    if (area <= 0.0) {
        return 0.0;
    }
    if (p_res >= p) {
        const double k = res_is_supply ? rig->k_supply : rig->k_muscle;
        return area * p_res * k * pam_rig_flow_shape(rig, p / p_res);
    }
    return -area * p * rig->k_muscle * pam_rig_flow_shape(rig, p_res / p);
}

double pam_rig_valve_flow(const pam_rig_t *rig, double p, double spool)
{
    const pam_rig_params_t *q = &rig->p;
    const double du = clamp(spool, q->u_min, q->u_max) - q->u_zero;
    const double ue = (du - q->u_half > 0.0 ? du - q->u_half : 0.0) +
                      (du + q->u_half < 0.0 ? du + q->u_half : 0.0);
    const double a_sup = q->valve_c * (ue > 0.0 ? ue : 0.0) + q->leak_area;
    const double a_exh = q->valve_c * (ue < 0.0 ? -ue : 0.0) + q->leak_area;
    return port_flow(rig, a_sup, q->ps, 1, p) + port_flow(rig, a_exh, q->p0, 0, p);
}

double pam_rig_area(const pam_rig_t *rig, double z)
{
    const pam_rig_params_t *q = &rig->p;
    const double poly = q->c0 + z * (q->c1 + z * (q->c2 + z * (q->c3 + z * (q->c4 + z * q->c5))));
    if (q->shape_amp == 0.0) {
        return poly;
    }
    return poly * (1.0 + q->shape_amp * sin(q->shape_k * (z - q->shape_z0) + q->shape_phase));
}

double pam_rig_friction(const pam_rig_t *rig, double zdot)
{
    const pam_rig_params_t *q = &rig->p;
    double level = q->fc;
    if (q->friction_model != 0.0) {
        const double v = zdot / q->vs;
        level = q->fc + (q->fs - q->fc) * exp(-(v * v));
    }
    return level * tanh(zdot / q->eps) + q->fv * zdot;
}

void pam_rig_rhs(const pam_rig_t *rig, const double x[PAM_RIG_NX], double u_cmd, double mass,
                 double dx[PAM_RIG_NX])
{
    pam_rig_rhs_braked(rig, x, u_cmd, mass, 0, dx);
}

void pam_rig_rhs_braked(const pam_rig_t *rig, const double x[PAM_RIG_NX], double u_cmd,
                        double mass, int braked, double dx[PAM_RIG_NX])
{
    const pam_rig_params_t *q = &rig->p;
    const double p = x[0], z = x[1], zd = x[2], xs = x[3], vs = x[4], h = x[5], pm = x[6];
    const double u = clamp(u_cmd, q->u_min, q->u_max);
    const double vol = q->b0 + z * (q->b1 + z * (q->b2 + z * q->b3));
    const double dvol = q->b1 + z * (2.0 * q->b2 + z * 3.0 * q->b3);
    const double fm = (p - q->p0) * pam_rig_area(rig, z);
    const double force = fm - q->hys_alpha * (fm > 0.0 ? fm : 0.0) * h;
    if (q->spool_model == 0.0) {
        dx[3] = (u - xs) * rig->inv_tau;
        dx[4] = 0.0;
    } else {
        dx[3] = vs;
        dx[4] = q->spool_wn * (q->spool_wn * (u - xs) - 2.0 * q->spool_zeta * vs);
    }
    dx[0] = q->chi / vol * (rig->RT * pam_rig_valve_flow(rig, p, xs) - p * dvol * zd);
    dx[1] = zd;
    dx[2] = (force - pam_rig_friction(rig, zd)) / mass - q->g;
    dx[5] = q->hys_alpha > 0.0 ? (zd - fabs(zd) * h) * rig->inv_delta : 0.0;
    dx[6] = (p - pm) * rig->inv_sens_tau;
    if (braked || (z <= q->z_stop && zd <= 0.0 && dx[2] <= 0.0)) {
        dx[1] = 0.0; /* held by the brake, or resting on the end stop */
        dx[2] = 0.0;
    }
}

void pam_rig_project(const pam_rig_t *rig, int braked, double x[PAM_RIG_NX])
{
    if (x[1] < rig->p.z_stop) {
        x[1] = rig->p.z_stop;
        x[2] = x[2] > 0.0 ? x[2] : 0.0;
    }
    if (braked) {
        x[2] = 0.0;
    }
}

void pam_rig_integ_init(double h0, pam_rig_integ_t *it)
{
    it->h = h0;
    it->err_old = 1e-4;
    it->n_steps = 0;
    it->n_reject = 0;
    it->n_rhs = 0;
}

static int in_domain(const pam_rig_t *rig, const double x[PAM_RIG_NX])
{
    int i;
    for (i = 0; i < PAM_RIG_NX; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return x[0] > 0.0 && x[1] >= rig->p.z_lo && x[1] <= rig->p.z_hi;
}

/* Dormand-Prince 5(4) (Hairer, Norsett, Wanner: Solving ODEs I, table 5.2), FSAL */
static const double A21 = 1.0 / 5.0;
static const double A31 = 3.0 / 40.0, A32 = 9.0 / 40.0;
static const double A41 = 44.0 / 45.0, A42 = -56.0 / 15.0, A43 = 32.0 / 9.0;
static const double A51 = 19372.0 / 6561.0, A52 = -25360.0 / 2187.0, A53 = 64448.0 / 6561.0,
                    A54 = -212.0 / 729.0;
static const double A61 = 9017.0 / 3168.0, A62 = -355.0 / 33.0, A63 = 46732.0 / 5247.0,
                    A64 = 49.0 / 176.0, A65 = -5103.0 / 18656.0;
static const double B1 = 35.0 / 384.0, B3 = 500.0 / 1113.0, B4 = 125.0 / 192.0,
                    B5 = -2187.0 / 6784.0, B6 = 11.0 / 84.0;
static const double E1 = 71.0 / 57600.0, E3 = -71.0 / 16695.0, E4 = 71.0 / 1920.0,
                    E5 = -17253.0 / 339200.0, E6 = 22.0 / 525.0, E7 = -1.0 / 40.0;

int pam_rig_advance(const pam_rig_t *rig, double x[PAM_RIG_NX], double u_cmd, double mass,
                    double dt, pam_rig_integ_t *it)
{
    return pam_rig_advance_braked(rig, x, u_cmd, mass, 0, dt, it);
}

int pam_rig_advance_braked(const pam_rig_t *rig, double x[PAM_RIG_NX], double u_cmd,
                           double mass, int braked, double dt, pam_rig_integ_t *it)
{
    double k1[PAM_RIG_NX], k2[PAM_RIG_NX], k3[PAM_RIG_NX], k4[PAM_RIG_NX], k5[PAM_RIG_NX],
        k6[PAM_RIG_NX], k7[PAM_RIG_NX], y[PAM_RIG_NX], y5[PAM_RIG_NX];
    const double rtol = rig->p.rtol;
    double t = 0.0;
    double h = it->h > dt ? dt : it->h;
    int i, last;
    pam_rig_project(rig, braked, x);
    pam_rig_rhs_braked(rig, x, u_cmd, mass, braked, k1);
    ++it->n_rhs;
    while (t < dt) {
        double err = 0.0, fac;
        last = (t + h >= dt * (1.0 - 1e-12)) || (t + 1.01 * h >= dt);
        const double hh = last ? dt - t : h;
        for (i = 0; i < PAM_RIG_NX; ++i) y[i] = x[i] + hh * A21 * k1[i];
        pam_rig_rhs_braked(rig, y, u_cmd, mass, braked, k2);
        for (i = 0; i < PAM_RIG_NX; ++i) y[i] = x[i] + hh * (A31 * k1[i] + A32 * k2[i]);
        pam_rig_rhs_braked(rig, y, u_cmd, mass, braked, k3);
        for (i = 0; i < PAM_RIG_NX; ++i) y[i] = x[i] + hh * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        pam_rig_rhs_braked(rig, y, u_cmd, mass, braked, k4);
        for (i = 0; i < PAM_RIG_NX; ++i)
            y[i] = x[i] + hh * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        pam_rig_rhs_braked(rig, y, u_cmd, mass, braked, k5);
        for (i = 0; i < PAM_RIG_NX; ++i)
            y[i] = x[i] + hh * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        pam_rig_rhs_braked(rig, y, u_cmd, mass, braked, k6);
        for (i = 0; i < PAM_RIG_NX; ++i)
            y5[i] = x[i] + hh * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]);
        pam_rig_rhs_braked(rig, y5, u_cmd, mass, braked, k7);
        it->n_rhs += 6;
        for (i = 0; i < PAM_RIG_NX; ++i) {
            const double e = hh * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] +
                                   E6 * k6[i] + E7 * k7[i]);
            const double ax = fabs(x[i]), ay = fabs(y5[i]);
            const double sc = rig->atol[i] + rtol * (ax > ay ? ax : ay);
            err += (e / sc) * (e / sc);
        }
        err = sqrt(err / (double)PAM_RIG_NX);
        if (!isfinite(err)) {
            err = 1e10;
        }
        if (err <= 1.0) {
            /* accepted: PI step-size control (Hairer's beta = 0.04) */
            const double e = err > 1e-10 ? err : 1e-10;
            fac = 0.9 * pow(e, -0.17) * pow(it->err_old, 0.04);
            fac = clamp(fac, 0.2, 5.0);
            it->err_old = e;
            t = last ? dt : t + hh;
            for (i = 0; i < PAM_RIG_NX; ++i) {
                x[i] = y5[i];
                k1[i] = k7[i];
            }
            if (x[1] < rig->p.z_stop) { /* the impact on the end stop: a new start */
                pam_rig_project(rig, braked, x);
                pam_rig_rhs_braked(rig, x, u_cmd, mass, braked, k1);
                ++it->n_rhs;
            }
            ++it->n_steps;
            if (!in_domain(rig, x)) {
                return PAM_RIG_OUT_OF_DOMAIN;
            }
            if (!last || hh >= h) {
                h = hh * fac; /* a step shortened to land on the boundary keeps the proposal */
            }
        } else {
            fac = clamp(0.9 * pow(err, -0.2), 0.1, 0.9);
            h = hh * fac;
            ++it->n_reject;
            if (h < 1e-12 * dt) {
                return PAM_RIG_STEP_UNDERFLOW;
            }
        }
    }
    it->h = h;
    return PAM_RIG_OK;
}

void pam_rig_measure(const pam_rig_t *rig, const double x[PAM_RIG_NX], double noise_Pa,
                     double *z_meas_m, double *p_meas_Pa)
{
    const pam_rig_params_t *q = &rig->p;
    const double z = x[1] / q->enc_res;
    *z_meas_m = q->enc_res * (q->enc_floor != 0.0 ? floor(z) : floor(z + 0.5));
    *p_meas_Pa = (q->sens_tau > 0.0 ? x[6] : x[0]) + q->sens_offset + noise_Pa;
}

void pam_rig_rest_state(const pam_rig_t *rig, double z0_m, double mass_kg, double x[PAM_RIG_NX])
{
    const pam_rig_params_t *q = &rig->p;
    const double a = pam_rig_area(rig, z0_m);
    double p = q->ps;
    if (a > 0.0) {
        p = q->p0 + mass_kg * q->g / a;
        p = p < q->ps ? p : q->ps;
    }
    x[0] = p;
    x[1] = z0_m;
    x[2] = 0.0;
    x[3] = q->u_zero;
    x[4] = 0.0;
    x[5] = 0.0;
    x[6] = p;
}
