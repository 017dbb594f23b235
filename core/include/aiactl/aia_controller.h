/**
 * @file aia_controller.h
 * @brief PI, PID, adaptive-interaction (AIA) PI/PID and nonlinear AIA PI/PID.
 *
 * One configuration struct and one state struct cover every controller of
 * aiactl; the structure (PI or PID) and the adaptation (none, fixed eta,
 * nonlinear eta(e)) are two fields.  The caller owns both structs; nothing is
 * allocated, there are no globals and every function is reentrant.
 *
 * Units: the controller is unit-agnostic.  With the paper's plant, r and y are
 * in mm, u in valve-command units, dt in s, kp in units/mm, ki in units/(mm s),
 * kd in units s/mm, eta in 1/(mm^2 s) (y_p = e reading).
 *
 * ## Discretisation (identical in every aiactl code path)
 * Sample k, inputs r_k and y_k, period dt.  Gains K_k are those left by step k-1.
 *  1. If r_k or y_k is not finite: set AIA_FLAG_FAULT, output u_{k-1} (policy
 *     AIA_FAULT_HOLD) or u_safe (AIA_FAULT_SAFE), change no other state,
 *     return AIA_WARN_NONFINITE_INPUT.
 *  1a. Usable stroke (r_min, r_max): r_k = clip(r_k, r_min, r_max); a target
 *     outside the usable stroke becomes its nearest end (off: infinite bounds).
 *  1b. Reference rate limit (r_rate finite): r'_k = clip(r_k, r'_{k-1} - r_rate dt,
 *     r'_{k-1} + r_rate dt), with r'_{-1} = y_0 (the first measurement); every
 *     later step uses r'_k in place of r_k.  Off: r'_k = r_k.
 *  2. e_k = r'_k - y_k.
 *  2b. Error dead-band (band > 0): the hold is entered when |e_k| <= band and
 *     r'_k = r_k (the rate-limited reference has arrived), and left when
 *     |e_k| > max(band, band_exit) (hysteresis).  While held (flag
 *     AIA_FLAG_BAND): no integration (I_k = I_{k-1}), no proportional action
 *     (K_p e_k is taken as 0), no dead-zone compensation and no gradient step
 *     (step 8, g = 0): the output is K_i I + K_d d, the integral (holding)
 *     command plus the damping of the derivative.
 *  2b'. Near the ends (cap_band > 0 and cap_zone > 0): while y_k is inside
 *     the braking zone of step 6b and the target lies towards that end, an
 *     error of up to cap_band towards it also enters and keeps the hold (and
 *     the retry of 2c does not act on it): a piston stopped short of a target
 *     next to a cap is not restarted towards the cap, where a restart from
 *     rest is a stick-slip jump.
 *  2c. Hold retry (band_retry > 0): while held, the time with |e_k| > band
 *     accumulates (h_k = h_{k-1} + dt, else h_k = 0); once h_k > band_retry
 *     the hold is left at this sample (a load step or a drift that stays
 *     inside band_exit is corrected).
 *  3. Derivative signal d_k (PID only).  Raw rate: on measurement
 *     v_k = -(y_k - y_{k-1})/dt, on error v_k = (e_k - e_{k-1})/dt; v_0 = 0 on
 *     the first sample after init/reset (no kick).  Filter (tau > 0, backward
 *     Euler): d_k = (tau d_{k-1} + dt v_k)/(tau + dt); tau = 0 gives d_k = v_k.
 *  4. Integral, rectangle rule including the current sample:
 *     I_k = I_{k-1} + dt e_k.  If i_term_max is finite, I_k is clipped so that
 *     |K_i I_k| <= i_term_max.
 *  5. u_unsat = K_p e_k + K_i I_k + K_d d_k.
 *  5a. Gains scheduled on the position (kp_far != 1 or kd_far != 1): with
 *     s_k = (y_k - r_min)/(r_max - r_min) clipped to [0, 1], the proportional
 *     term of step 5 is (K_p e_k)(1 + (kp_far - 1) s_k) and the derivative
 *     term (K_d d_k)(1 + (kd_far - 1) s_k); the branch reading of step 8 and
 *     the anti-windup of step 7 see these scheduled terms.
 *  5b. Dead-zone compensation (u_dz > 0, not while held): u_unsat +=
 *     sign(u_unsat) u_dz (0 stays 0), so any non-zero command opens a valve
 *     whose dead zone is u_dz wide.  The conditional anti-windup of step 7
 *     recomputes u_unsat with the same rule.
 *  5c. Coulomb feed-forward (u_ff > 0, not while held), after 5b: u_unsat +=
 *     sign(e_k) u_ff (e_k = 0 adds nothing); step 7 recomputes it the same way.
 *  5d. Landing law (land_zone > 0): u_unsat is replaced by the command below
 *     (the other steps still run; step 7's conditional integration does not
 *     act).  T = r_k after step 1a (not rate-limited), e_t = T - y_k, v the
 *     speed estimate v_k = (land_tau_v v_{k-1} + (y_k - y_{k-1}))/(land_tau_v + dt)
 *     (v_0 = 0), phase p_k = p_{k-1} + 1 modulo P = max(1, round(land_pwm/dt))
 *     (p_0 = 0), bx = max(band, band_exit), tau(y, +) = land_tau_pos +
 *     land_taux_pos (y - r_min) (likewise -), full(+) = u_max, full(-) = u_min.
 *     On the first sample or a change of T: side = +1 if y_k > T else -1,
 *     mode START, first = 1.  Then, in this order, u = 0 unless set:
 *     - HOLD: t += dt; if |e_t| > bx: START, dist = (t > land_wait).
 *     - START: aim = T; db = land_back (first), 0 (dist) or land_retry; if db > 0
 *       and (|e_t| < db or (y_k - T) side < 0): b = clip(T + side db,
 *       r_min + land_stay, r_max - land_stay); aim = b if |b - T| >= 2 land_stay,
 *       else if |e_t| < land_stay: no move (HOLD, t = 0, dist = 0).  first = 0;
 *       otherwise MOVE.
 *     - MOVE: e = aim - y_k, s = +1 if e > 0 else -1, w = s v, o = max(w, 0)
 *       tau(y_k, s).  Aim at a back-off point: if s e <= o then WAIT (t = 0), else
 *       u = full(s).  Aim at T: |e| > land_zone: u = full(s); else u = s u_s
 *       (u_s = land_u_pos or land_u_neg) and, if p_k = 0 and q = |e| - o <=
 *       c u_s (c = land_pulse_pos or land_pulse_neg): u = s max(q, 0)/c, CUT.
 *     - CUT: if p_k = 0: SETTLE (t = 0), else u = u_{k-1} (the pulse's period).
 *     - SETTLE, WAIT: if |v| < land_still: t += dt, and once t > land_wait
 *       SETTLE becomes HOLD (t = 0, dist = 0) and WAIT becomes MOVE to aim = T
 *       (t = 0); else t = 0.
 *     The state (aia_land_state) is committed with the sample.
 *  6. Output limits then slew limit: u_k = clip(u_unsat, u_min, u_max), then
 *     clip(u_k, u_{k-1} - slew_rate dt, u_{k-1} + slew_rate dt).
 *  6b. Braking near the ends (cap_zone > 0), part of the limits of step 6:
 *     if y_k < r_min + cap_zone the lower limit is max(u_min, -cap_u), if
 *     y_k > r_max - cap_zone the upper limit is min(u_max, cap_u) (a positive
 *     command extends, i.e. increases y); the anti-windup of step 7 treats
 *     them as output limits.
 *  7. Anti-windup (only acts when 6 changed the output):
 *     - AIA_AW_CONDITIONAL: if the output is limited and K_i e_k pushes further
 *       into the limit, the integration of step 4 is undone (I_k = I_{k-1}),
 *       u_unsat recomputed and step 6 repeated.
 *     - AIA_AW_BACKCALC: I_k += dt (u_k - u_unsat) / (K_i T_t), with T_t =
 *       aw_tt (aw_tt = 0 means T_t = dt, i.e. one-step tracking) and K_i the
 *       gain of this sample (K_{i,k}).  u_k is not recomputed (the correction
 *       acts on the next sample); step 8 sees the corrected I_k.  Skipped when
 *       K_i = 0.
 *  8. Adaptation (adapt != AIA_ADAPT_NONE), which sets the gains of step k+1:
 *     eta_k = eta (fixed) or cosh(k_n * ebar_k) (nonlinear), ebar_k = e_k
 *     clipped to +-e_max (AIA_CLIP_EMAX), or the paper's literal rule
 *     ebar_k = sign(e_k) sqrt(e_max) for |e_k| > e_max (AIA_CLIP_SQRT_EMAX).
 *     Branch signals (reading AIA_READING_SIGNAL / AIA_READING_BRANCH):
 *       y_p = e_k        or K_p e_k,
 *       y_i = I_k        or K_i I_k,
 *       y_d = d_k        or K_d d_k   (PID only).
 *     g = 0 if |e_k| <= adapt_deadzone (flag AIA_FLAG_DEADZONE) else eta_k e_k.
 *     K_{k+1} = K_k + dt (g y - leakage (K_k - K_0)), then projected onto
 *     [K_min, K_max].  An update that is not finite is rejected (gain kept,
 *     AIA_FLAG_GAIN_OVERFLOW).  With e = r - y and eta > 0 this descends e^2
 *     (the paper's Eq. 13 drops this sign; Eq. 19 is what is implemented).
 *  9. Store u_k, y_k, e_k, d_k for the next sample.  A sample whose u_unsat is not
 *     finite (an overflow of K_p e, K_i I_k or the derivative) is a fault as in step 1,
 *     the state kept; with the landing law on, so is one whose PI/PID part or
 *     landing state is not finite, although the landing law replaced u_unsat.
 *
 * With every safeguard off (aia_ctrl_config_default()) steps 1a, 1b, 2b, 2c, 4, 5a, 5b, 5c, 5d, 6, 6b and 7 are
 * exact no-ops, so the paper's idealised loop is reproduced bit for bit.
 */
#ifndef AIACTL_AIA_CONTROLLER_H
#define AIACTL_AIA_CONTROLLER_H

#include "aia_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Derivative mode: AIA_DERIV_NONE is a PI controller, the others a PID. */
typedef enum {
    AIA_DERIV_NONE = 0,        /**< PI: no derivative term */
    AIA_DERIV_MEASUREMENT = 1, /**< PID, derivative of -y (no derivative kick) */
    AIA_DERIV_ERROR = 2        /**< PID, derivative of e */
} aia_deriv_mode;

/** Adaptation of the gains. */
typedef enum {
    AIA_ADAPT_NONE = 0,      /**< fixed gains (PI / PID) */
    AIA_ADAPT_FIXED = 1,     /**< AIA with constant eta */
    AIA_ADAPT_NONLINEAR = 2  /**< AIA with eta(e) = cosh(k_n ebar) */
} aia_adapt_mode;

/** Which signals multiply e in the AIA laws dK/dt = eta e y. */
typedef enum {
    AIA_READING_SIGNAL = 0, /**< signals entering the gains: y_p = e, y_i = int e, y_d = d */
    AIA_READING_BRANCH = 1  /**< paper's text, branch outputs: y_p = Kp e, y_i = Ki int e, y_d = Kd d */
} aia_reading;

/** Error clipping rule of the nonlinear gain (Eq. 20). */
typedef enum {
    AIA_CLIP_EMAX = 0,      /**< ebar = sign(e) e_max outside the range (continuous) */
    AIA_CLIP_SQRT_EMAX = 1  /**< the paper as printed: ebar = sign(e) sqrt(e_max) (jumps at e_max) */
} aia_clip_rule;

/** Anti-windup scheme used when output limits or the slew limit act. */
typedef enum {
    AIA_AW_NONE = 0,        /**< plain clipping of the output, integral keeps running */
    AIA_AW_CONDITIONAL = 1, /**< conditional integration (clamping) */
    AIA_AW_BACKCALC = 2     /**< back-calculation with tracking time constant aw_tt */
} aia_antiwindup;

/** What a step outputs on a non-finite r or y. */
typedef enum {
    AIA_FAULT_HOLD = 0, /**< hold the last output */
    AIA_FAULT_SAFE = 1  /**< output u_safe */
} aia_fault_policy;

/**
 * The fields of aia_ctrl_config, in struct order: the one list of them
 * (X-macro).  The struct below, aia_ctrl_config_default(), the field table of
 * aia_ctrl_config_field() (which the Python binding reads) and
 * AIA_CTRL_N_FIELDS are generated from it.  Each entry is
 *   R(name, default) D("doc")             an aia_real field, or
 *   E(name, enum type, default) D("doc")  an int field holding a value of that enum;
 * D("doc") is the field's documentation, its one copy: aia_ctrl_config_field_doc()
 * returns it, and the Python docstrings (help(PI)), the API reference and the field
 * table of docs/core.md are generated from it.  AIA_CTRL_CONFIG_FIELDS(R, E) is the
 * same list with D expanding to nothing.
 * Adding a field: one entry here (docs/contributing.md walks through it).
 * Infinite limits mean "off"; zero leakage / dead-zone mean "off".
 */
#define AIA_CTRL_CONFIG_FIELDS_DOC(R, E, D) \
    R(dt, 0.001) \
        D("Sample period, s; finite, > 0.") \
    R(kp, 27) \
        D("Proportional gain, command units per error unit (the initial value K_p0 for adaptive controllers; the paper's PI: 27).") \
    R(ki, 3.5) \
        D("Integral gain, command units per error unit per second (the initial value K_i0 for adaptive controllers; the paper's PI: 3.5).") \
    R(kd, 0) \
        D("Derivative gain, command units per error unit times seconds (the initial value K_d0 for adaptive controllers); used by the PID structure only.") \
    E(deriv, aia_deriv_mode, AIA_DERIV_NONE) \
        D("Derivative of the measurement (``'measurement'``: -dy/dt, no kick on reference steps) or of the error (``'error'``); ``'none'`` (AIA_DERIV_NONE) is the PI.") \
    R(d_filter_tau, 0) \
        D("Time constant of the first-order derivative filter, s, >= 0 (0 = none).") \
    R(d_filter_n, 0) \
        D("Alternative filter setting N > 0: tau = kd / (kp N) at init (0 = unused; not with ``d_filter_tau``).") \
    E(adapt, aia_adapt_mode, AIA_ADAPT_NONE) \
        D("Adaptation of the gains: ``'none'`` (PI / PID), ``'fixed'`` (AIA, constant eta) or ``'nonlinear'`` (eta(e) = cosh(k_n ebar)).") \
    E(reading, aia_reading, AIA_READING_SIGNAL) \
        D("The signals y_p, y_i of the laws dK/dt = eta e y (Eq. 19): ``'branch'`` (the paper's text: y_p = Kp e, y_i = Ki int e) or ``'signal'`` (the adaptive-interaction framework: y_p = e, y_i = int e).") \
    R(eta, 0) \
        D("Adaptation gain eta >= 0 (fixed-eta AIA), per (error unit)^2 per second with ``reading='branch'``.") \
    R(k_n, 0) \
        D("Rate of variation of eta(e) = cosh(k_n ebar), per error unit; finite.") \
    R(e_max, 1) \
        D("Range of variation of eta(e): ebar is e clipped at +-e_max, error units (> 0).") \
    E(clip_rule, aia_clip_rule, AIA_CLIP_EMAX) \
        D("``'emax'`` (ebar = e clipped at +-e_max: continuous) or ``'sqrt_emax'`` (the paper as printed: sign(e) sqrt(e_max) outside the range, which makes eta jump at e_max).") \
    /* safeguards, all off by default */ \
    R(u_min, -INFINITY) \
        D("Lower output limit, command units; ``-inf`` = none.") \
    R(u_max, INFINITY) \
        D("Upper output limit, command units; ``inf`` = none.") \
    E(antiwindup, aia_antiwindup, AIA_AW_CONDITIONAL) \
        D("What the integrator does while the output is limited: ``'none'``, ``'conditional'`` (integration held while saturated and the error drives further into the limit) or ``'backcalc'`` (back-calculation with ``aw_tt``).") \
    R(aw_tt, 0) \
        D("Back-calculation tracking time constant, s, >= 0 (0 = one control step).") \
    R(slew_rate, INFINITY) \
        D("Maximum ``|du/dt|``, command units per second, > 0; ``inf`` = none.") \
    R(i_term_max, INFINITY) \
        D("Bound on ``|Ki * integral|``, command units, > 0; ``inf`` = none.") \
    R(kp_min, -INFINITY) \
        D("Lower bound of the adapted Kp (projection); ``-inf`` = none.") \
    R(kp_max, INFINITY) \
        D("Upper bound of the adapted Kp (projection); ``inf`` = none.") \
    R(ki_min, -INFINITY) \
        D("Lower bound of the adapted Ki; ``-inf`` = none.") \
    R(ki_max, INFINITY) \
        D("Upper bound of the adapted Ki; ``inf`` = none.") \
    R(kd_min, -INFINITY) \
        D("Lower bound of the adapted Kd; ``-inf`` = none.") \
    R(kd_max, INFINITY) \
        D("Upper bound of the adapted Kd; ``inf`` = none.") \
    R(leakage, 0) \
        D("Sigma-leakage lambda, 1/s, >= 0: dK/dt -= lambda (K - K0) pulls each gain back towards its initial value (0 = off).") \
    R(adapt_deadzone, 0) \
        D("No adaptation while ``|e|`` <= this, error units, >= 0 (0 = off).") \
    E(fault_policy, aia_fault_policy, AIA_FAULT_HOLD) \
        D("On a non-finite r or y: ``'hold'`` the last output, or output ``u_safe`` (``'safe'``).  The state is never updated with a non-finite value.") \
    R(u_safe, 0) \
        D("Output on a fault with ``fault_policy = 'safe'``, command units; must lie within [u_min, u_max].") \
    R(u_initial, 0) \
        D("Output assumed before the first sample (for the slew limit and ``'hold'``), command units; finite.") \
    /* positioning features (steps 1b, 2b, 5b), all off by default */ \
    R(r_rate, INFINITY) \
        D("Reference rate limit, output units (mm) per second, > 0; ``inf`` = none.") \
    R(band, 0) \
        D("Error dead-band: once ``|e|`` <= band (and the rate-limited reference has arrived) the integral, the proportional action, the dead-zone compensation and the adaptation are held, output units, >= 0; 0 = none.") \
    R(band_exit, 0) \
        D("The hold ends when ``|e|`` > max(band, band_exit) (hysteresis), output units, >= 0; 0 = band.") \
    R(u_dz, 0) \
        D("Valve dead-zone compensation: sign(u) * u_dz is added to a non-zero command outside the band, command units, >= 0; 0 = none.") \
    /* whole-stroke features (steps 1a, 2b', 2c, 6b), all off by default */ \
    R(r_min, -INFINITY) \
        D("Usable stroke, low end: the reference is clipped to >= r_min, output units (mm); ``-inf`` = none; r_min < r_max.") \
    R(r_max, INFINITY) \
        D("Usable stroke, high end: the reference is clipped to <= r_max, output units (mm); ``inf`` = none.") \
    R(cap_zone, 0) \
        D("Braking zone: while the measurement is within cap_zone of r_min (r_max), the command towards that end is limited to cap_u, output units (mm), >= 0; 0 = none.") \
    R(cap_u, 0) \
        D("Largest ``|command|`` towards the near end of the stroke inside cap_zone, command units, >= 0.") \
    R(band_retry, 0) \
        D("Hold retry: the hold of the dead-band is left once ``|e|`` > band has lasted longer than this, s, >= 0 (a load step inside band_exit is corrected); 0 = never.") \
    R(cap_band, 0) \
        D("Inside cap_zone, a piston short of a target towards the near end by at most cap_band is held and not retried (no restart towards the cap), output units (mm), >= 0; 0 = none.") \
    /* gains scheduled on the position (step 5a), off by default */ \
    R(kp_far, 1) \
        D("Position-scheduled proportional gain: K_p is multiplied by 1 + (kp_far - 1) s, s = (y - r_min) / (r_max - r_min) clipped to [0, 1], so by 1 at r_min and by kp_far at r_max (the chamber-2 air spring softens towards r_max), > 0 and finite; 1 = none; needs a finite r_min and r_max when not 1.") \
    R(kd_far, 1) \
        D("Position-scheduled derivative gain: K_d is multiplied by 1 + (kd_far - 1) s (s as for kp_far), > 0 and finite; 1 = none; needs a finite r_min and r_max when not 1.") \
    R(u_ff, 0) \
        D("Coulomb (break-away) feed-forward: sign(e) * u_ff is added to the command outside the band, so the piston is pushed towards the target until it crosses it, command units, >= 0; 0 = none.") \
    /* the landing (step 5d), off by default; the other land_* defaults are the default plant's calibration (mm, s, %) */ \
    R(land_zone, 0) \
        D("Landing law (step 5d): the command is the full one towards the target outside land_zone of it, a steady slide inside, and a cut at a PWM period start where the predicted stop reaches the target; it replaces the output of steps 2-5c; output units (mm), >= 0; 0 = off; needs finite r_min, r_max, u_min and u_max.") \
    R(land_u_pos, 70) \
        D("Landing: the command of the slide towards larger y inside land_zone (above the stick-slip range of the valves), command units, > 0.") \
    R(land_u_neg, 62) \
        D("Landing: the magnitude of the command of the slide towards smaller y, command units, > 0.") \
    R(land_tau_pos, 0.00758) \
        D("Landing: the predicted overrun after a cut is v (land_tau_pos + land_taux_pos (y - r_min)) for a motion towards larger y at speed v, s, >= 0 and finite.") \
    R(land_tau_neg, 0.00549) \
        D("Landing: as land_tau_pos, towards smaller y, s, >= 0 and finite.") \
    R(land_taux_pos, 7.15e-5) \
        D("Landing: the change of the overrun time along the stroke, towards larger y, s per output unit, finite.") \
    R(land_taux_neg, 1.15e-4) \
        D("Landing: as land_taux_pos, towards smaller y, s per output unit, finite.") \
    R(land_pulse_pos, 0.0062) \
        D("Landing: the travel per command unit of the last, partial pulse, towards larger y, output units per command unit, > 0 and finite.") \
    R(land_pulse_neg, 0.0095) \
        D("Landing: as land_pulse_pos, towards smaller y, output units per command unit, > 0 and finite.") \
    R(land_pwm, 0.01) \
        D("Landing: the PWM period of the valves, s, > 0 and finite: a cut is decided at the samples whose phase (committed samples since init, modulo round(land_pwm / dt)) is 0, the carrier's period starts.") \
    R(land_tau_v, 0.004) \
        D("Landing: time constant of the speed estimate (backward-Euler filter of the measurement's differences), s, >= 0 and finite.") \
    R(land_back, 0) \
        D("Landing: the first approach to a new target from closer than land_back (or from its far side) first backs off to land_back from it, on the side the step comes from, so the slide starts at speed; output units, >= 0 and finite; 0 = none.") \
    R(land_retry, 0) \
        D("Landing: the back-off of a new approach after a landing outside the hold (``|e|`` > max(band, band_exit)), output units, >= 0 and finite; 0 = a direct approach.") \
    R(land_stay, 0) \
        D("Landing: a back-off point stays land_stay inside [r_min, r_max] and is used only if at least 2 land_stay from the target; without one an error below land_stay is held; output units, >= 0 and finite.") \
    R(land_still, 3) \
        D("Landing: the speed below which the piston counts as at rest, output units per second, > 0 and finite.") \
    R(land_wait, 0.05) \
        D("Landing: the time at rest that ends a landing or a back-off, s, >= 0 and finite; a hold that lasted longer when it is left is a disturbance (a direct approach).")

/** The fields without their docs: R(name, default), E(name, enum type, default). */
#define AIA_CTRL_CONFIG_FIELDS(R, E) AIA_CTRL_CONFIG_FIELDS_DOC(R, E, AIA_CTRL_NO_DOC)
/** @cond */
#define AIA_CTRL_NO_DOC(doc)
/** @endcond */

/** @cond */
#define AIA_CTRL_DECL_R(name, dflt) aia_real name;
#define AIA_CTRL_DECL_E(name, type, dflt) int name;
#define AIA_CTRL_COUNT_R(name, dflt) +1
#define AIA_CTRL_COUNT_E(name, type, dflt) +1
/** @endcond */

/**
 * Controller configuration (fields: AIA_CTRL_CONFIG_FIELDS above).  Fill it
 * with aia_ctrl_config_default() (the paper's PI with every safeguard off) or
 * aia_ctrl_config_preset(), then set the fields you need.
 */
typedef struct {
    AIA_CTRL_CONFIG_FIELDS(AIA_CTRL_DECL_R, AIA_CTRL_DECL_E)
} aia_ctrl_config;

/** Number of fields of aia_ctrl_config (an enum: the cffi binding reads it). */
enum { AIA_CTRL_N_FIELDS = 0 AIA_CTRL_CONFIG_FIELDS(AIA_CTRL_COUNT_R, AIA_CTRL_COUNT_E) };

/** Presets of aia_ctrl_config_preset(): the defaults of each controller type of aiactl. */
typedef enum {
    AIA_CTRL_PRESET_PI = 0,           /**< aia_ctrl_config_default(): PI, kp = 27, ki = 3.5 */
    AIA_CTRL_PRESET_PID = 1,          /**< + derivative on the measurement (kd = 0 until set) */
    AIA_CTRL_PRESET_AIA = 2,          /**< PI + fixed-eta AIA, eta = 0.01, branch reading */
    AIA_CTRL_PRESET_NONLINEAR_AIA = 3 /**< PI + nonlinear AIA, k_n = 0.02, e_max = 50, branch reading */
} aia_ctrl_preset;

/**
 * Controller state.  The caller owns it (static, stack or inside another
 * struct); initialise it with aia_ctrl_init().  Fields are readable at any
 * time (they are the read-out of the internal signals); change them only
 * through the functions below.
 */
/** Modes of the landing law (aia_land_state.mode, step 5d). */
typedef enum {
    AIA_LAND_START = 0,  /**< plan an approach (the first sample, a new target, a hold left) */
    AIA_LAND_MOVE = 1,   /**< moving to the aim: full command, or the slide inside land_zone */
    AIA_LAND_CUT = 2,    /**< the last pulse is out (latched for this PWM period) */
    AIA_LAND_SETTLE = 3, /**< valves closed, waiting for rest */
    AIA_LAND_HOLD = 4,   /**< landed: valves closed until |e| > max(band, band_exit) */
    AIA_LAND_WAIT = 5    /**< at a back-off point, waiting for rest */
} aia_land_mode;

/** State of the landing law (step 5d); all zero after init/reset. */
typedef struct {
    aia_real v;    /**< speed estimate, output units per second */
    aia_real aim;  /**< where the current move goes (the target, or a back-off point) */
    aia_real tgt;  /**< target of the last sample (a change starts a new approach) */
    aia_real t;    /**< time at rest / held, s */
    aia_real side; /**< +1 if the step came from above the target, -1 from below */
    long phase;    /**< PWM phase of the last sample, samples since a period start */
    int mode;      /**< aia_land_mode */
    int first;     /**< 1: the next approach is the first to this target */
    int dist;      /**< 1: the hold that was left had lasted longer than land_wait */
} aia_land_state;

typedef struct {
    aia_ctrl_config cfg;  /**< validated copy of the configuration */
    aia_real kp, ki, kd;  /**< current gains (used by the next step) */
    aia_real integ;       /**< integral state I = sum of e dt */
    aia_real deriv;       /**< filtered derivative signal d of the last step */
    aia_real tau;         /**< derivative filter time constant in use, s */
    aia_real e;           /**< error of the last step */
    aia_real p_term;      /**< K_p e of the last step */
    aia_real i_term;      /**< K_i I of the last step */
    aia_real d_term;      /**< K_d d of the last step */
    aia_real u_unsat;     /**< output before limits of the last step */
    aia_real u;           /**< output of the last finite step (u_initial before the first); a fault leaves it */
    aia_real eta;         /**< adaptation gain used by the last step (0 if no adaptation) */
    aia_real prev_y;      /**< y of the last finite sample */
    aia_real prev_e;      /**< e of the last finite sample */
    unsigned int flags;   /**< AIA_FLAG_* of the last step */
    unsigned long n_steps;  /**< finite samples processed since init/reset */
    unsigned long n_faults; /**< non-finite samples since init/reset */
    int initialised;      /**< magic set by aia_ctrl_init() */
    aia_real r_f;         /**< rate-limited reference of the last step (r_rate) */
    int in_band;          /**< 1 while the error dead-band holds the controller (band) */
    aia_real hold_t;      /**< time held with |e| > band, s (band_retry) */
    aia_land_state land;  /**< the landing law (land_zone) */
} aia_ctrl;

/** Fill cfg with the defaults of AIA_CTRL_CONFIG_FIELDS: the paper's PI (kp = 27, ki = 3.5,
 *  dt = 0.001) with every safeguard off. */
aia_status aia_ctrl_config_default(aia_ctrl_config *cfg);

/** Fill cfg with the defaults of one controller type (aia_ctrl_preset); AIA_ERR_ADAPT for an unknown preset. */
aia_status aia_ctrl_config_preset(aia_ctrl_config *cfg, int preset);

/** Check a configuration without touching any state; the status names the rule (aia_status_message). */
aia_status aia_ctrl_config_validate(const aia_ctrl_config *cfg);

/**
 * aia_ctrl_config_validate() that also names the field: on error *bad_field
 * (if not NULL) is the name of the first offending field (for a rule between
 * fields, the one the rule is stated for: u_max for u_min < u_max, kp_min or
 * kp_max for the bounds of kp, ...); NULL on success.
 */
aia_status aia_ctrl_config_check(const aia_ctrl_config *cfg, const char **bad_field);

/** aia_ctrl_config_check() that also states the rule: *reason (if not NULL), e.g. "must be > 0
 *  (+inf for no limit)", read after the field name; NULL on success. */
aia_status aia_ctrl_config_explain(const aia_ctrl_config *cfg, const char **bad_field, const char **reason);

/**
 * Field i (0 .. AIA_CTRL_N_FIELDS-1, struct order) of aia_ctrl_config, for
 * bindings: *name its name, *enum_type the name of its enum type (an int
 * field) or NULL (an aia_real field).  AIA_ERR_NULL, or (i out of
 * range: AIA_ERR_FIELD_INDEX, outputs set to NULL).
 */
aia_status aia_ctrl_config_field(int i, const char **name, const char **enum_type);

/** The documentation of field i (its D("...") in AIA_CTRL_CONFIG_FIELDS_DOC): *doc, or NULL and
 *  AIA_ERR_FIELD_INDEX for i out of range; AIA_ERR_NULL if doc is NULL. */
aia_status aia_ctrl_config_field_doc(int i, const char **doc);

/** Validate cfg, copy it into c and reset c.  On error c is left untouched. */
aia_status aia_ctrl_init(aia_ctrl *c, const aia_ctrl_config *cfg);

/** Reset gains to their initial values and clear the integral, derivative and history. */
aia_status aia_ctrl_reset(aia_ctrl *c);

/**
 * One sample: reference r, measurement y -> control output *u (see the
 * discretisation in the file comment).  Returns AIA_OK, or
 * AIA_WARN_NONFINITE_INPUT (output held/safe, state untouched), or an error
 * if a pointer is NULL or c is not initialised.
 */
aia_status aia_ctrl_step(aia_ctrl *c, aia_real r, aia_real y, aia_real *u);

/** Set the current gains (bumpless: the integral term K_i I is preserved when ki changes). */
aia_status aia_ctrl_set_gains(aia_ctrl *c, aia_real kp, aia_real ki, aia_real kd);

/** Set the integral state so that the integral term equals i_term (for bumpless starts). */
aia_status aia_ctrl_set_integral_term(aia_ctrl *c, aia_real i_term);

/** Set the output assumed to precede the next sample (used by slew limit and HOLD). */
aia_status aia_ctrl_set_last_output(aia_ctrl *c, aia_real u);

/** eta(e) of the nonlinear gain for a given error (pure function, for plots and tests). */
aia_real aia_nonlinear_eta(aia_real e, aia_real k_n, aia_real e_max, int clip_rule);

/** cosh used by the controller: exp(+-r) from even/odd Estrin polynomials, no division, within 2 ulp of libm
 *  (the batch kernel evaluates the same formula without branches; same values). */
aia_real aia_cosh(aia_real x);

#ifdef __cplusplus
}
#endif

#endif /* AIACTL_AIA_CONTROLLER_H */
