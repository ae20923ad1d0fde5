/*
 * pam_rig.h: independent truth plant of the pneumatic-muscle rig (hand-written C99).
 *
 * The same physics as sim/rig/physics.py (its specification; docs/simulation.md): polytropic
 * pressure dynamics, Saint-Venant or ISO 6358 valve flow with dead zone, leakage and spool
 * dynamics, Newton's law with A(z) shape error, Dahl hysteresis and tanh or Stribeck friction,
 * a lagged pressure sensor.  Integrated per control sample by an embedded Dormand-Prince
 * 5(4) pair with error control; every sample boundary is hit exactly (the command changes
 * there).  No heap, no static mutable data: every state is the caller's.  Double precision
 * only (a simulation of the rig, not target code).  SI units.
 */
#ifndef PAM_RIG_H
#define PAM_RIG_H

/** Number of plant states: p [Pa], z [m], zdot [m/s], spool [V], spool rate [V/s], hysteresis
 * state [1], lagged sensor pressure [Pa]. */
#define PAM_RIG_NX 7

/* parameter fields in the order of pamgen.sim.rig.params.FIELDS (one X-macro list: struct + names) */
#define PAM_RIG_FIELDS(X) \
    X(R) X(T) X(T_s) X(chi) X(eta) X(p0) X(ps) \
    X(b0) X(b1) X(b2) X(b3) X(c0) X(c1) X(c2) X(c3) X(c4) X(c5) \
    X(shape_amp) X(shape_k) X(shape_z0) X(shape_phase) \
    X(mass) X(g) X(fc) X(fv) X(eps) X(friction_model) X(fs) X(vs) \
    X(valve_c) X(u_min) X(u_max) X(u_zero) X(u_half) \
    X(flow_model) X(iso_C) X(iso_b) X(rho0) X(T0) X(leak_area) X(r_lam) \
    X(spool_model) X(spool_tau) X(spool_wn) X(spool_zeta) \
    X(hys_alpha) X(hys_delta) X(sens_tau) X(sens_offset) \
    X(enc_res) X(enc_floor) X(delay) X(mass_step_t) X(mass_after) \
    X(z_lo) X(z_hi) X(rtol) X(atol_scale) X(z_stop)

#define PAM_RIG_DECLARE_FIELD(name) double name;
/** Parameters (SI; units in pamgen.sim.rig.params.FIELDS): a struct of doubles only. */
typedef struct {
    PAM_RIG_FIELDS(PAM_RIG_DECLARE_FIELD)
} pam_rig_params_t;
#undef PAM_RIG_DECLARE_FIELD

/** Parameters plus the constants derived from them once (pam_rig_prepare). */
typedef struct {
    pam_rig_params_t p;
    double inv_eta;      /**< 1/eta [1] */
    double bstar;        /**< Saint-Venant critical ratio (2/(eta+1))^(eta/(eta-1)) [1] */
    double k_supply;     /**< flow per area and upstream pressure, supply upstream [s/m] */
    double k_muscle;     /**< the same with the muscle (ambient) temperature upstream [s/m] */
    double shape_star;   /**< Saint-Venant flow shape at b* [1] */
    double shape_lam;    /**< flow shape at r_lam [1] */
    double lam_slope;    /**< shape_lam / (1 - r_lam) [1] */
    double wn2;          /**< spool_wn^2 [1/s^2] */
    double two_zeta_wn;  /**< 2 zeta wn [1/s] */
    double inv_tau;      /**< 1/spool_tau [1/s] */
    double inv_delta;    /**< 1/hys_delta [1/m] */
    double inv_sens_tau; /**< 1/sens_tau, 0 when the lag is off [1/s] */
    double RT;           /**< R T [J/kg] */
    double atol[PAM_RIG_NX]; /**< absolute tolerances of the states */
} pam_rig_t;

/** Integrator memory carried from sample to sample. */
typedef struct {
    double h;        /**< step-size proposal [s] */
    double err_old;  /**< error norm of the last accepted step (PI controller) */
    long n_steps;    /**< accepted steps */
    long n_reject;   /**< rejected steps */
    long n_rhs;      /**< right-hand-side evaluations */
} pam_rig_integ_t;

/** pam_rig_advance results */
#define PAM_RIG_OK 0
#define PAM_RIG_OUT_OF_DOMAIN 1 /**< z left [z_lo, z_hi], p <= 0 or a non-finite state */
#define PAM_RIG_STEP_UNDERFLOW 2 /**< the step size fell below 1e-12 of the sample */

int pam_rig_n_params(void);
/** sizeof(pam_rig_t), bytes (for callers that allocate it as a byte buffer). */
int pam_rig_sizeof(void);
/** Comma-separated field names, in struct order (checked by pamgen.sim.rig.cplant). */
const char *pam_rig_field_names(void);

/** Copy the parameters and derive the constants. */
void pam_rig_prepare(const pam_rig_params_t *prm, pam_rig_t *rig);
/** Normalised orifice flow f(r), r = downstream/upstream pressure (laminar above r_lam). */
double pam_rig_flow_shape(const pam_rig_t *rig, double ratio);
/** Net mass flow into the muscle at pressure p [Pa] and spool position spool [V], kg/s. */
double pam_rig_valve_flow(const pam_rig_t *rig, double p, double spool);
/** Virtual piston area with the shape error, m^2. */
double pam_rig_area(const pam_rig_t *rig, double z);
/** Friction force opposing the motion, N. */
double pam_rig_friction(const pam_rig_t *rig, double zdot);
/** dx/dt for the held command u_cmd [V] and moving mass [kg]; dx must not alias x.  The
 * trolley rests on the lower end stop z_stop while nothing lifts it (z <= z_stop, zdot <= 0 and
 * the free acceleration <= 0: z and zdot do not change). */
void pam_rig_rhs(const pam_rig_t *rig, const double x[PAM_RIG_NX], double u_cmd, double mass,
                 double dx[PAM_RIG_NX]);
/** pam_rig_rhs with a holding brake: braked != 0 holds the trolley where it is (it takes any
 * force), z and zdot do not change. */
void pam_rig_rhs_braked(const pam_rig_t *rig, const double x[PAM_RIG_NX], double u_cmd,
                        double mass, int braked, double dx[PAM_RIG_NX]);
/** The constraints on a state: on the end stop z >= z_stop (an impact on it is inelastic:
 * zdot >= 0 there); braked: zdot = 0 (an ideal brake stops the trolley at once). */
void pam_rig_project(const pam_rig_t *rig, int braked, double x[PAM_RIG_NX]);
/** Initialise the integrator memory (first step proposal h0 [s]). */
void pam_rig_integ_init(double h0, pam_rig_integ_t *it);
/** Integrate x over dt [s] with u_cmd and mass held; returns PAM_RIG_OK or an error code. */
int pam_rig_advance(const pam_rig_t *rig, double x[PAM_RIG_NX], double u_cmd, double mass,
                    double dt, pam_rig_integ_t *it);
/** pam_rig_advance with the brake held engaged (braked != 0) or released over the interval;
 * the constraints (pam_rig_project) hold at its start and after every accepted step. */
int pam_rig_advance_braked(const pam_rig_t *rig, double x[PAM_RIG_NX], double u_cmd,
                           double mass, int braked, double dt, pam_rig_integ_t *it);
/** Encoder position [m] and pressure reading [Pa] (offset and the caller's noise added). */
void pam_rig_measure(const pam_rig_t *rig, const double x[PAM_RIG_NX], double noise_Pa,
                     double *z_meas_m, double *p_meas_Pa);
/** Rest state at z0 [m] for mass [kg]: (p - p0) A(z0) = m g, limited to the supply. */
void pam_rig_rest_state(const pam_rig_t *rig, double z0_m, double mass_kg, double x[PAM_RIG_NX]);

#endif /* PAM_RIG_H */
