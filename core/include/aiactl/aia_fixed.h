/**
 * @file aia_fixed.h
 * @brief Fixed-point (integer only) PI, AIA PI and nonlinear AIA PI for
 *        microcontrollers without an FPU (Cortex-M0/M3, PSoC 5LP).
 *
 * aia_fx_step() uses only integer arithmetic: no float, no libm, no libgcc
 * soft-float routine, no division.  It follows the discretisation of
 * aia_controller.h (steps 1b, 2, 2b, 4, 5, 5b, 6-8) for the subset below.  The results are not
 * bit-identical to the floating-point controller; the deviation is measured
 * in core/tests/test_fixed.c and docs/embedded.md.
 *
 * ## Supported subset
 *  - structure PI only (no derivative term);
 *  - adaptation NONE (PI), FIXED (AIA PI, constant eta) and NONLINEAR
 *    (eta = cosh(k_n ebar)), both readings (signal, branch), both clip rules;
 *  - output limits with anti-windup NONE or CONDITIONAL;
 *  - gain bounds (projection), sigma-leakage, adaptation dead-zone;
 *  - the positioning features (steps 1b, 2b, 5b of aia_controller.h, in the
 *    same order and with the same rules): reference rate limit r_rate, error
 *    dead-band band / band_exit with integrator hold and hysteresis (flag
 *    AIA_FLAG_BAND), valve dead-zone compensation u_dz.
 * Not supported (aia_fx_config_from_real() refuses them): PID, back-calculation
 * anti-windup, slew limit, integral limit, the positioning features, dt >= 1 s.  There is no non-finite
 * input in integers, so the fault policy does not apply.
 *
 * ## Number formats
 *  - ::aia_q16, Q16.16 in int32_t (value = raw / 2^16, range
 *    [-32768, 32768 - 2^-16], resolution 2^-16 = 1.53e-5): r, y, e, u, the
 *    output limits, the P and I terms, k_n, e_max, leakage, dead-zone.
 *    With the IPA (mm, valve %) this is 15 um resolution over +-32 m.
 *  - ::aia_q32, Q32.32 in int64_t (value = raw / 2^32, range +-2^31,
 *    resolution 2.3e-10): the integral state I, the gains K_p and K_i and
 *    their bounds, eta.  Slow adaptation (dK per sample ~ 1e-7) is not lost.
 *  - dt: Q0.32 in uint32_t (value = raw / 2^32, 0 < dt < 1 s; 0.01 s is
 *    stored with a relative error of 2e-8).
 *  - Positioning features: band, band_exit (error units) and u_dz (output
 *    units) in Q16.16; r_rate in Q32.32 units/s, and the rate-limited
 *    reference r' in Q32.32 too (aia_fx_ctrl::r_f), so a ramp of less than
 *    one Q16.16 LSB per sample still advances exactly: r' moves by
 *    round(r_rate dt) (Q32.32) per sample, and the error is
 *    e = round(r' to Q16.16) - y.  Zero is "off" for all four (also r_rate,
 *    unlike the floating-point INFINITY): a configuration initialised before
 *    these fields existed, with the new fields zero, is the old controller.
 *
 * ## Arithmetic
 * Products are formed exactly in 64 bits (Q16.16 x Q16.16) or in 96 bits
 * split into two 32x32->64 multiplications (Q32.32 x Q16.16, Q32.32 x Q0.32),
 * then rounded to nearest (ties towards +infinity) and saturated to the
 * destination format.  Sums saturate.  Any saturation of a signal or a gain
 * sets ::AIA_FX_FLAG_SATURATED in the step's flags, so a wrong scaling is
 * visible.  Gains enter the products rounded to Q16.16.  The right shift of
 * negative integers must be arithmetic (GCC, Clang, IAR, Keil: yes; checked at
 * compile time).
 *
 * ## cosh
 * aia_fx_cosh(): x = n ln2 + r with 0 <= r < ln2, e^r and e^-r by their
 * degree-9 Taylor polynomials in Q2.30 (truncation < 1.1e-8 relative), then
 * shifted by n; the result saturates at the Q16.16 maximum for
 * |x| >= ln(2^16) = 11.09.  Error bound against cosh() of the same input:
 * |aia_fx_cosh(x) - cosh(x)| <= 1 LSB (2^-16) + 3e-8 cosh(x); the measured
 * maximum is in test_fixed.c.
 */
#ifndef AIACTL_AIA_FIXED_H
#define AIACTL_AIA_FIXED_H

#include <stdint.h>

#include "aia_types.h"
#include "aia_controller.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Q16.16 fixed-point number in an int32_t. */
typedef int32_t aia_q16;
/** Q32.32 fixed-point number in an int64_t. */
typedef int64_t aia_q32;

#define AIA_Q16_ONE ((aia_q16)65536)
#define AIA_Q16_MAX ((aia_q16)INT32_MAX)
#define AIA_Q16_MIN ((aia_q16)INT32_MIN)
#define AIA_Q32_MAX ((aia_q32)INT64_MAX)
#define AIA_Q32_MIN ((aia_q32)INT64_MIN)

/**
 * Constant-expression conversions for static initialisers (round half away
 * from zero).  The argument must be inside the format's range: |x| < 32768
 * for AIA_Q16, |x| < 2^31 for AIA_Q32, 0 <= x < 1 for AIA_UQ32.
 */
#define AIA_Q16(x) ((aia_q16)((x) * 65536.0 + ((x) >= 0 ? 0.5 : -0.5)))
#define AIA_Q32(x) ((aia_q32)((x) * 4294967296.0 + ((x) >= 0 ? 0.5 : -0.5)))
#define AIA_UQ32(x) ((uint32_t)((x) * 4294967296.0 + 0.5))

/** Flag of aia_fx_ctrl::flags (fixed-point only): a value was saturated to its format's range. */
#define AIA_FX_FLAG_SATURATED 0x8000u

/**
 * Fixed-point controller configuration.  Fill it with aia_fx_config_default()
 * (a PI, kp = 1, everything off) or aia_fx_config_from_real(), or with a
 * static initialiser using AIA_Q16() etc.  "No limit" is the format's extreme.
 */
typedef struct {
    uint32_t dt;             /**< sample period, Q0.32 s, > 0 (dt < 1 s) */
    aia_q32 kp;              /**< initial K_p, Q32.32 */
    aia_q32 ki;              /**< initial K_i, Q32.32 (1/s) */
    int adapt;               /**< aia_adapt_mode: NONE, FIXED or NONLINEAR */
    int reading;             /**< aia_reading */
    aia_q32 eta;             /**< fixed adaptation gain, Q32.32, >= 0 */
    aia_q16 k_n;             /**< rate of eta(e), Q16.16 */
    aia_q16 e_max;           /**< range of eta(e), Q16.16, > 0 */
    int clip_rule;           /**< aia_clip_rule */
    aia_q16 u_min, u_max;    /**< output limits, Q16.16 (AIA_Q16_MIN/MAX = none) */
    int antiwindup;          /**< AIA_AW_NONE or AIA_AW_CONDITIONAL */
    aia_q32 kp_min, kp_max;  /**< projection bounds of K_p (AIA_Q32_MIN/MAX = none) */
    aia_q32 ki_min, ki_max;  /**< projection bounds of K_i */
    aia_q16 leakage;         /**< sigma-leakage, Q16.16 1/s, >= 0 */
    aia_q16 adapt_deadzone;  /**< no gradient step while |e| <= this, Q16.16, >= 0 */
    aia_q16 u_initial;       /**< output before the first sample, Q16.16 */
    /* positioning features (aia_controller.h steps 1b, 2b, 5b), 0 = off */
    aia_q32 r_rate;          /**< reference rate limit, Q32.32 units/s, >= 0 (0 = none) */
    aia_q16 band;            /**< error dead-band: hold once |e| <= band, Q16.16, >= 0 (0 = none) */
    aia_q16 band_exit;       /**< leave the hold once |e| > max(band, band_exit), Q16.16, >= 0 */
    aia_q16 u_dz;            /**< valve dead-zone compensation u += sign(u) u_dz, Q16.16, >= 0 (0 = none) */
    /* whole-stroke features (aia_controller.h steps 1a, 2c, 6b) */
    aia_q16 r_min, r_max;    /**< usable stroke: r clipped to [r_min, r_max], Q16.16 (r_min = r_max, e.g. both 0: none) */
    aia_q16 cap_zone;        /**< braking zone next to r_min / r_max, Q16.16, >= 0 (0 = none) */
    aia_q16 cap_u;           /**< |command| towards the near end inside cap_zone, Q16.16, >= 0 */
    uint32_t band_retry_n;   /**< leave the hold after more than this many samples with |e| > band (0 = never) */
    aia_q16 cap_band;        /**< in cap_zone, short of a target towards the near end by <= cap_band: held, Q16.16 (0 = none) */
    /* gains scheduled on the position (aia_controller.h step 5a) */
    aia_q16 u_ff;            /**< Coulomb feed-forward u += sign(e) u_ff outside the band, Q16.16, >= 0 (0 = none) */
    aia_q32 kp_slope;        /**< K_p factor 1 + kp_slope (clip(y, r_min, r_max) - r_min): (kp_far - 1) / (r_max - r_min), Q32.32 per output unit (0 = none; needs r_min < r_max, r_max - r_min < 32768) */
} aia_fx_config;

/** Fixed-point controller state (caller-owned; initialise with aia_fx_init()). */
typedef struct {
    aia_fx_config cfg;  /**< validated copy of the configuration */
    aia_q32 kp, ki;     /**< current gains (used by the next step), Q32.32 */
    aia_q32 integ;      /**< integral state I, Q32.32 */
    aia_q32 eta;        /**< eta used by the last step, Q32.32 (0 without adaptation) */
    aia_q16 e;          /**< error of the last step */
    aia_q16 p_term;     /**< K_p e of the last step */
    aia_q16 i_term;     /**< K_i I of the last step */
    aia_q16 u_unsat;    /**< output before limits of the last step */
    aia_q16 u;          /**< output of the last step */
    aia_q16 clip_lim;   /**< ebar outside +-e_max: e_max or sqrt(e_max) */
    unsigned int flags; /**< AIA_FLAG_* and AIA_FX_FLAG_SATURATED of the last step */
    unsigned long n_steps; /**< samples since init/reset */
    int initialised;    /**< magic set by aia_fx_init() */
    aia_q32 r_f;        /**< rate-limited reference r' of the last step, Q32.32 (r_rate) */
    int in_band;        /**< 1 while the error dead-band holds the controller (band) */
    uint32_t hold_n;    /**< samples held with |e| > band (band_retry_n) */
} aia_fx_ctrl;

/** A PI with kp = 1, ki = 0, dt = 0.001 s and everything off. */
aia_status aia_fx_config_default(aia_fx_config *cfg);

/** Check a fixed-point configuration; the status names the rule (aia_status_message). */
aia_status aia_fx_config_validate(const aia_fx_config *cfg);

/**
 * aia_fx_config_validate() that also names the field: on error *bad_field
 * (if not NULL) is the name of the first offending field of aia_fx_config
 * (for a rule between fields, the one it is stated for: u_max for
 * u_min < u_max, ...); NULL on success.
 */
aia_status aia_fx_config_check(const aia_fx_config *cfg, const char **bad_field);

/**
 * Convert a floating-point configuration (validated first) into the fixed
 * formats.  Refuses what the fixed controller does not implement: a PID
 * (AIA_ERR_STRUCTURE), back-calculation (AIA_ERR_ANTIWINDUP), and any other
 * field it does not implement set to a value other than its default
 * (AIA_ERR_FIXED_UNSUPPORTED: today slew_rate, i_term_max;
 * aia_fx_config_from_real_check() names the field); dt >= 1 s
 * (AIA_ERR_DT), a gain outside +-2^31 (AIA_ERR_GAIN), k_n, e_max, leakage or
 * the dead-zone outside the Q16.16 range (their own codes), a positioning
 * field fixed point cannot hold (AIA_ERR_POSITIONING: band, band_exit or u_dz
 * beyond the Q16.16 range, a finite r_rate beyond 2^31 or whose step
 * r_rate dt rounds to 0, a band or u_dz > 0 that rounds to 0).  Output limits
 * beyond the Q16.16 range mean "no limit".  Uses aia_real arithmetic (soft
 * float on an FPU-less target): call it once at start-up, or generate the
 * initialiser on the host (`aiactl export --fixed`).
 */
aia_status aia_fx_config_from_real(aia_fx_config *fx, const aia_ctrl_config *cfg);

/**
 * aia_fx_config_from_real() that also names the field: on error *bad_field
 * (if not NULL) is the field of cfg the status is about (a rule of
 * aia_ctrl_config_check(), a feature the fixed controller refuses, or a
 * positioning field it cannot hold), or NULL for another value outside the
 * fixed-point ranges; NULL on success.
 */
aia_status aia_fx_config_from_real_check(aia_fx_config *fx, const aia_ctrl_config *cfg,
                                         const char **bad_field);

/** Validate cfg, copy it into c and reset c.  On error c is untouched. */
aia_status aia_fx_init(aia_fx_ctrl *c, const aia_fx_config *cfg);

/** Gains back to their initial values, integral and history cleared. */
aia_status aia_fx_reset(aia_fx_ctrl *c);

/** One sample: r, y (Q16.16) -> *u (Q16.16).  AIA_OK, or an error for NULL / not initialised. */
aia_status aia_fx_step(aia_fx_ctrl *c, aia_q16 r, aia_q16 y, aia_q16 *u);

/** cosh of a Q16.16 number, Q16.16 result (saturates at AIA_Q16_MAX). */
aia_q16 aia_fx_cosh(aia_q16 x);

/** eta(e) = cosh(k_n ebar) of the fixed-point controller (Q16.16 in and out). */
aia_q16 aia_fx_nonlinear_eta(aia_q16 e, aia_q16 k_n, aia_q16 e_max, int clip_rule);

/** Square root of a non-negative Q16.16 number (rounded down); 0 for x <= 0. */
aia_q16 aia_fx_sqrt(aia_q16 x);

/** aia_real -> Q16.16, round to nearest, saturating; NaN gives 0. */
aia_q16 aia_fx_from_real(aia_real x);

/** Q16.16 -> aia_real (exact in double, rounded in float). */
aia_real aia_fx_to_real(aia_q16 x);

/** aia_real -> Q32.32, round to nearest, saturating; NaN gives 0. */
aia_q32 aia_fx_q32_from_real(aia_real x);

/** Q32.32 -> aia_real. */
aia_real aia_fx_q32_to_real(aia_q32 x);

#ifdef __cplusplus
}
#endif

#endif /* AIACTL_AIA_FIXED_H */
