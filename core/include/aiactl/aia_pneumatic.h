/**
 * @file aia_pneumatic.h
 * @brief Physics-based model of the intelligent pneumatic actuator (IPA):
 *        a double-acting cylinder whose rod-side chamber 1 is held at supply
 *        pressure and whose cap-side chamber 2 is charged and exhausted by two
 *        PWM-driven on/off valves.
 *
 * Full equations, units, default values and their sources: docs/pneumatic-model.md.
 *
 * ## Summary
 * - Position x in [0, stroke] (m; the output is in mm), x = 0 fully retracted.
 *   Chamber 2 is the cap side (full bore A_p), chamber 1 the rod side
 *   (annulus A_p - A_r).  A higher chamber-2 pressure pushes the rod out
 *   (x grows); a positive command opens the inlet, so it raises the position.
 * - m a = P2 A_p - P1 (A_p - A_r) - P_atm A_r - f_load - k_load x - F_friction,
 *   with Karnopp stick/slip friction (static, Coulomb, Stribeck, viscous) and
 *   inelastic end stops.
 * - Load step: from the instant the plant's clock (the state field time)
 *   reaches t_step on, the external force is f_load + f_step (f_step = 0: no
 *   step).  The step is an event of the integrator like a valve edge: the RK4
 *   step is cut exactly at t_step and the stick/slip state is re-evaluated
 *   there (a stuck piston breaks away at once if the new force exceeds
 *   f_static).  With f_step == 0 nothing is cut: the trajectory is the one
 *   of a plant without the fields, bit for bit.
 * - dP2/dt = n_poly / V2 (R T_s mdot_net - P2 A_p v), V2 = v_dead2 + A_p x.
 * - Valve and leak mass flows by ISO 6358 (sonic conductance C, critical
 *   ratio b) with a linear laminar region for Pd/Pu > r_lam; flow reverses
 *   if the pressures do.
 * - Command u in [-100, 100] % (clipped): u > 0 opens the inlet (supply ->
 *   chamber 2) for u % of each PWM period, u < 0 the exhaust (chamber 2 ->
 *   atmosphere) for |u| %.  Valves switch t_open / t_close after their command
 *   edges; a command pulse shorter than the delay is swallowed (dead zone near
 *   0 %, full opening near 100 %).
 * - PWM: a free-running carrier of period t_pwm with phase 0 at reset.  The
 *   duty of a period is latched at the period's start from the command held at
 *   that instant (the command passed to the aia_pneu_advance() call whose
 *   interval [t, t + dt) contains the start).  With dt == t_pwm every new
 *   command therefore starts a new PWM period at the control instant.
 * - Fixed-step RK4 with step dt_int (rk_tol == 0), cut at every
 *   valve/PWM edge and at the load step so events are honoured exactly;
 *   aia_pneu_advance() advances exactly dt.
 * - Integration by error (rk_tol > 0; the default, 1e-6, since 2026-12-24):
 *   an embedded Dormand-Prince 5(4) pair,
 *   the step chosen so that the local error estimate stays below rk_tol
 *   (relative to stroke, p_supply and stroke / t_pwm), between dt_int / 64 and
 *   the next event; the stick/slip transitions, the end stops and the
 *   break-away of a stuck piston are located to within dt_int (a trial step
 *   that crosses one is retried shorter).  A stuck piston integrates P2 alone
 *   and a stuck piston with both valves closed and no leak costs nothing.
 *   docs/pneumatic-model.md states its accuracy against a fine fixed step.
 *
 * ## Limits (the promises of the numerics)
 * - aia_pneu_params_check() accepts only parameters inside sane physical
 *   ranges (pressures <= 1e8 Pa, ...: docs/pneumatic-model.md) whose stiffness
 *   keeps RK4 at dt_int well inside its stability region: each of
 *   (c_viscous / mass) dt_int, sqrt((k_load + k_air) / mass) dt_int and the
 *   pressure-flow rate (n R T / v_dead2) (max(k_in, k_out) + k_leak) (1 + S) dt_int must be
 *   <= AIA_PNEU_RK4_LIMIT (1.0; RK4 is stable to 2.78 on the negative real axis
 *   and 2.83 on the imaginary axis), with k_air = n_poly p_max A_p^2 / v_dead2
 *   the stiffest air spring (p_max the largest of the supply, chamber-1,
 *   initial and force-balance pressures, the force balance taken both before
 *   and after the load step) and S the steepest slope of the ISO 6358 flow
 *   function.
 * - One aia_pneu_advance() takes at most AIA_PNEU_MAX_STEPS RK4 steps of
 *   dt_int: dt > AIA_PNEU_MAX_STEPS dt_int is refused (AIA_ERR_PNEU_STEPS).
 *   Every loop of the integrator is bounded by a count derived from that, so a
 *   call always returns.
 * - If the state ever became non-finite, aia_pneu_advance() returns
 *   AIA_ERR_PNEU_DIVERGED and leaves the plant as it was before the call.
 *
 * All functions are reentrant; the caller owns every struct; no heap.
 */
#ifndef AIACTL_AIA_PNEUMATIC_H
#define AIACTL_AIA_PNEUMATIC_H

#include "aia_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Specific gas constant of dry air, J/(kg K). */
#define AIA_PNEU_R_AIR 287.05
/** ISO 8778 reference (ANR) temperature of ISO 6358 sonic conductance, K. */
#define AIA_PNEU_T_REF 293.15
/** ISO 8778 reference (ANR) air density of ISO 6358 sonic conductance, kg/m^3. */
#define AIA_PNEU_RHO_REF 1.185

/**
 * The fields of aia_pneu_params, in struct order: the one list of them
 * (X-macro).  X(name, default, lo, hi): an aia_real in SI units (Pa absolute,
 * m, kg, s, N), its default (the "default" preset, docs/pneumatic-model.md)
 * and the sane physical range [lo, hi] every value must lie in, followed by
 * D("unit; meaning"), its documentation, the one copy of it.  The struct,
 * the defaults, the ranges of aia_pneu_params_check(), aia_pneu_param_name(),
 * aia_pneu_param_doc() and AIA_PNEU_N_PARAMS are generated from it; the Python
 * binding (aiactl.pneumatic_params, its FIELD_DOCS and the docstring of
 * PneumaticParams) reads them through those functions.  AIA_PNEU_PARAMS_FIELDS(X)
 * is the same list with D expanding to nothing.
 */
#define AIA_PNEU_PARAMS_FIELDS_DOC(X, D) \
    /* air supply and surroundings */ \
    X(p_supply, 701325.0, 1.0, 1e8) \
        D("Pa abs; supply pressure at the inlet valve (0.6 MPa gauge = 701325 Pa abs)") \
    X(p_chamber1, 701325.0, 1.0, 1e8) \
        D("Pa abs; constant chamber-1 (rod side) pressure") \
    X(p_atm, 101325.0, 1.0, 1e8) \
        D("Pa abs; atmospheric pressure (exhaust and leak sink)") \
    X(t_supply, 293.15, 1.0, 1e4) \
        D("K; supply and chamber air temperature") \
    X(n_poly, 1.2, 1.0, 1.4) \
        D("-; polytropic exponent of chamber 2, 1 (isothermal) .. 1.4 (adiabatic)") \
    /* cylinder and load */ \
    X(bore, 0.020, 1e-4, 10.0) \
        D("m; piston diameter") \
    X(rod, 0.008, 0.0, 10.0) \
        D("m; rod diameter (the rod is in chamber 1), 0 <= rod < bore") \
    X(stroke, 0.200, 1e-6, 100.0) \
        D("m; stroke, the piston stays in [0, stroke]") \
    X(v_dead2, 2.0e-6, 1e-12, 1e3) \
        D("m^3; chamber-2 dead volume at x = 0") \
    X(mass, 0.5, 1e-6, 1e6) \
        D("kg; moving mass (piston, rod, load)") \
    X(f_load, 0.0, -1e8, 1e8) \
        D("N; constant external force opposing extension") \
    X(k_load, 0.0, 0.0, 1e12) \
        D("N/m; stiffness of an elastic load (force k_load*x opposing extension)") \
    X(f_step, 0.0, -1e8, 1e8) \
        D("N; load step: extra force opposing extension added to f_load from t_step on (0 = none)") \
    X(t_step, 0.0, 0.0, 1e9) \
        D("s; time of the load step, from the start of the run (0 = from the start)") \
    /* friction (Karnopp with Stribeck curve) */ \
    X(f_static, 8.0, 0.0, 1e8) \
        D("N; break-away (static) friction, >= f_coulomb") \
    X(f_coulomb, 5.0, 0.0, 1e8) \
        D("N; Coulomb friction") \
    X(c_viscous, 15.0, 0.0, 1e9) \
        D("N s/m; viscous friction coefficient") \
    X(v_stribeck, 0.01, 1e-9, 1e3) \
        D("m/s; Stribeck velocity") \
    X(v_stick, 5.0e-4, 1e-12, 1e3) \
        D("m/s; Karnopp stick band half-width") \
    /* valves (ISO 6358) */ \
    X(c_in, 3.0e-10, 0.0, 1e-3) \
        D("m^3/(s Pa); ISO 6358 sonic conductance of the inlet valve") \
    X(b_in, 0.4, 0.0, 1.0) \
        D("-; ISO 6358 critical pressure ratio of the inlet valve") \
    X(c_out, 3.0e-10, 0.0, 1e-3) \
        D("m^3/(s Pa); ISO 6358 sonic conductance of the exhaust valve") \
    X(b_out, 0.4, 0.0, 1.0) \
        D("-; ISO 6358 critical pressure ratio of the exhaust valve (also the leak's)") \
    X(c_leak, 2.0e-13, 0.0, 1e-3) \
        D("m^3/(s Pa); leak conductance chamber 2 -> atmosphere") \
    X(r_lam, 0.995, 0.0, 1.0) \
        D("-; pressure ratio above which the valve flow is laminar (linear)") \
    /* PWM and valve timing */ \
    X(t_pwm, 0.010, 1e-9, 1e3) \
        D("s; PWM period") \
    X(t_open, 0.0020, 0.0, 1e3) \
        D("s; valve opening delay after the command's rising edge") \
    X(t_close, 0.0015, 0.0, 1e3) \
        D("s; valve closing delay after the command's falling edge") \
    /* numerics and initial state */ \
    X(dt_int, 1.0e-4, 1e-9, 1e3) \
        D("s; RK4 step (rk_tol = 0); with rk_tol > 0 the smallest step and the events' resolution") \
    X(x_init, 0.0, 0.0, 100.0) \
        D("m; initial position in [0, stroke]") \
    X(p2_init, 0.0, 0.0, 1e8) \
        D("Pa abs; initial chamber-2 pressure, 0 = force balance at x_init") \
    X(rk_tol, 1e-6, 0.0, 1e-2) \
        D("-; integration by error: 0 = fixed-step RK4 at dt_int, > 0 (default 1e-6) = Dormand-Prince 5(4) with this local error tolerance per step (relative to stroke, p_supply and stroke / t_pwm)")

/** The fields without their docs: X(name, default, lo, hi). */
#define AIA_PNEU_PARAMS_FIELDS(X) AIA_PNEU_PARAMS_FIELDS_DOC(X, AIA_PNEU_NO_DOC)
/** @cond */
#define AIA_PNEU_NO_DOC(doc)
/** @endcond */

/** @cond */
#define AIA_PNEU_DECL(name, dflt, lo, hi) aia_real name;
#define AIA_PNEU_COUNT(name, dflt, lo, hi) +1
/** @endcond */

/** Parameters of the pneumatic plant (fields: AIA_PNEU_PARAMS_FIELDS above). */
typedef struct {
    AIA_PNEU_PARAMS_FIELDS(AIA_PNEU_DECL)
} aia_pneu_params;

/** Number of fields of aia_pneu_params (all aia_real; an enum: the cffi binding reads it). */
enum { AIA_PNEU_N_PARAMS = 0 AIA_PNEU_PARAMS_FIELDS(AIA_PNEU_COUNT) };

/** Most RK4 steps of dt_int in one aia_pneu_advance() call (an enum: the cffi binding reads it). */
enum { AIA_PNEU_MAX_STEPS = 1000000 };
/** Largest |lambda| dt_int aia_pneu_params_check() accepts for each stiffness estimate. */
#define AIA_PNEU_RK4_LIMIT 1.0

/** The pneumatic plant: parameters, derived constants and state (read-only for users). */
typedef struct {
    aia_pneu_params p;
    /* derived constants (set by aia_pneu_init) */
    aia_real a_p;        /**< piston area, m^2 */
    aia_real f_bias;     /**< p_chamber1 A_ann + p_atm A_rod + f_load, N (before the load step) */
    aia_real f_bias_step; /**< f_bias + f_step: the same after the load step, N */
    aia_real k_in, k_out, k_leak; /**< C rho_ref sqrt(T_ref / T_s), kg/(s Pa) */
    aia_real inv_1mb_in, inv_1mb_out;    /**< 1 / (1 - b) */
    aia_real lam_in, lam_out;            /**< laminar slope sqrt(1-z_lam^2)/(1-r_lam) */
    aia_real inv_p_supply;               /**< 1 / p_supply */
    aia_real nrt;        /**< n_poly R T_s, J/kg */
    aia_real n_ap;       /**< n_poly a_p, m^2 */
    aia_real inv_mass;   /**< 1 / mass */
    aia_real inv_vs2;    /**< 1 / v_stribeck^2 */
    aia_real tol_t;      /**< time tolerance of event handling, s */
    aia_real inv_ex, inv_ev, inv_ep; /**< integration by error: 1 / the error scales of x, v and P2 */
    /* state */
    aia_real x;          /**< piston position, m */
    aia_real v;          /**< piston velocity, m/s */
    aia_real p2;         /**< chamber-2 pressure, Pa abs */
    aia_real tau;        /**< time since the start of the current PWM period, s */
    aia_real duty;       /**< latched duty of the current period, -1..1 */
    aia_real pend_in, pend_out; /**< time left until the valve follows its command, s */
    aia_real time;       /**< simulated time since reset, s */
    aia_real f_bias_now; /**< the force f_bias in effect: f_bias, f_bias + f_step once the load step happened, N */
    aia_real h_next;     /**< integration by error (rk_tol > 0): the next trial step, s (dt_int at reset) */
    int stuck;           /**< 1: piston stuck (friction) or held at an end stop; v == 0 */
    int dir;             /**< sliding direction of the friction, +1 or -1 */
    int need_latch;      /**< 1: a PWM period starts now; the next advance latches its command */
    int cmd_in, cmd_out; /**< commanded valve states (1 = open) */
    int open_in, open_out; /**< physical valve states (1 = open) */
    int n_breakaway;     /**< number of stuck -> sliding transitions since reset */
    int load_pending;    /**< 1: f_step != 0 and the load step (at time t_step) has not happened yet */
    unsigned int magic;  /**< set by aia_pneu_init */
} aia_pneu;

/** Defaults (docs/pneumatic-model.md): Ø20/Ø8 mm x 200 mm cylinder, 0.6 MPa gauge. */
aia_status aia_pneu_params_default(aia_pneu_params *prm);

/** Presets: 0 = default, 1 = light (no payload), 2 = heavy (payload and load force). */
typedef enum {
    AIA_PNEU_PRESET_DEFAULT = 0,
    AIA_PNEU_PRESET_LIGHT = 1,
    AIA_PNEU_PRESET_HEAVY = 2
} aia_pneu_preset;
aia_status aia_pneu_params_preset(aia_pneu_params *prm, int preset);

/**
 * Check parameters: finite, inside the sane range of each field, the
 * relations between fields, and the RK4 stability of dt_int (see Limits
 * above).  Returns AIA_OK or AIA_ERR_PNEU_PARAM; on error *bad_field (if not
 * NULL) names the first offending field (for a stability limit the field
 * whose term dominates: mass, k_load, c_viscous, c_in, c_out or c_leak; f_step
 * when only the force after the load step breaks it).  f_load + f_step must
 * lie in f_load's range (the rule names f_step).
 */
aia_status aia_pneu_params_check(const aia_pneu_params *prm, const char **bad_field);

/** Name of field i (0 .. AIA_PNEU_N_PARAMS-1) in struct order; *name = NULL if out of range. */
aia_status aia_pneu_param_name(int i, const char **name);

/**
 * Field i of aia_pneu_params (struct order): *name, the accepted range
 * [*lo, *hi] of aia_pneu_params_check() (any output may be NULL).  Out of
 * range: AIA_ERR_FIELD_INDEX, *name = NULL.
 */
aia_status aia_pneu_param_info(int i, const char **name, aia_real *lo, aia_real *hi);

/** The documentation of field i (its D("unit; meaning") in AIA_PNEU_PARAMS_FIELDS_DOC): *doc, or NULL
 *  and AIA_ERR_FIELD_INDEX for i out of range; AIA_ERR_NULL if doc is NULL. */
aia_status aia_pneu_param_doc(int i, const char **doc);

/**
 * aia_pneu_params_check() that also says why: on error *bad_field names the
 * field and *reason (if not NULL) states the rule it breaks ("must exceed
 * p_atm", "outside its accepted range", ...); both NULL on success.
 */
aia_status aia_pneu_params_explain(const aia_pneu_params *prm, const char **bad_field, const char **reason);

/** Check prm, derive the constants and reset the state (at rest at x_init). */
aia_status aia_pneu_init(aia_pneu *s, const aia_pneu_params *prm);
/** Back to the initial state: x_init, v = 0, p2_init, stuck, valves closed, PWM phase 0. */
aia_status aia_pneu_reset(aia_pneu *s);
/** AIA_OK if s was set up by aia_pneu_init(); AIA_ERR_NULL or AIA_ERR_STATE otherwise. */
aia_status aia_pneu_check(const aia_pneu *s);
/**
 * AIA_OK if aia_pneu_advance(s, u, dt) accepts dt: aia_pneu_check(s), then
 * dt finite and > 0 (AIA_ERR_DT) and dt <= AIA_PNEU_MAX_STEPS dt_int
 * (AIA_ERR_PNEU_STEPS).
 */
aia_status aia_pneu_check_dt(const aia_pneu *s, aia_real dt);
/** Piston position in mm at the current instant (NaN if s is NULL or not initialised). */
aia_real aia_pneu_output(const aia_pneu *s);
/**
 * Advance exactly dt seconds with the command u (percent duty, clipped to
 * [-100, 100]) held.  A non-finite u closes both valves for this interval and
 * returns AIA_WARN_NONFINITE_INPUT; dt must pass aia_pneu_check_dt().  Errors
 * leave the plant unchanged; AIA_ERR_PNEU_DIVERGED if the state would have
 * become non-finite.
 */
aia_status aia_pneu_advance(aia_pneu *s, aia_real u, aia_real dt);

/** Most plants one aia_pneu_advance_lanes() call advances side by side (an enum: the cffi binding reads it). */
enum { AIA_PNEU_LANES = 8 };
/**
 * Advance the n distinct plants s[0..n-1] side by side (1 <= n <=
 * AIA_PNEU_LANES): plant i by dt[i] with the command u[i], its status in
 * st[i].  Each plant ends in the state, and st[i] is the status,
 * aia_pneu_advance(s[i], u[i], dt[i]) gives, bit for bit; the plants that
 * integrate by error (rk_tol > 0) have the Dormand-Prince stages of their
 * trial steps computed together, their chains of dependent operations
 * interleaved (docs/performance.md).  Returns AIA_ERR_NULL (s, u, dt or st
 * NULL) or AIA_ERR_SIM_OPTIONS (n out of range, a plant twice) with nothing
 * changed, else AIA_OK (a NULL or invalid plant: its st[i]).
 */
aia_status aia_pneu_advance_lanes(aia_pneu *const *s, const aia_real *u, const aia_real *dt, int n,
                                  aia_status *st);

/** Chamber-2 pressure balancing the forces in effect now (f_bias_now) at position x, no friction, Pa abs. */
aia_status aia_pneu_balance_pressure(const aia_pneu *s, aia_real x, aia_real *p2);
/**
 * Air in chamber 2 as the polytropic invariant m = rho_s (P2 / p_supply)^(1/n) V2,
 * rho_s = p_supply / (R T_s), kg: constant while both valves are closed and
 * there is no leak (exact ideal-gas mass at T_s when n_poly = 1).
 */
aia_status aia_pneu_air_mass(const aia_pneu *s, aia_real *m);
/** Net mass flow into chamber 2 for the current valve states and pressure, kg/s. */
aia_status aia_pneu_mass_flow(const aia_pneu *s, aia_real *mdot);

#ifdef __cplusplus
}
#endif

#endif /* AIACTL_AIA_PNEUMATIC_H */
