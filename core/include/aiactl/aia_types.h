/**
 * @file aia_types.h
 * @brief Scalar type, status codes and flags shared by every part of aiactl.
 *
 * Define AIA_USE_FLOAT (to 1) before including any aiactl header, or pass
 * -DAIA_USE_FLOAT=1 when compiling, to make ::aia_real a float.  The default
 * is double.  The CMake option AIACTL_USE_FLOAT does this for you and makes the
 * definition PUBLIC so users of the library see the same type.
 */
#ifndef AIACTL_AIA_TYPES_H
#define AIACTL_AIA_TYPES_H

#ifdef __cplusplus
extern "C" {
#endif

#if defined(AIA_USE_FLOAT) && (AIA_USE_FLOAT + 0)
/** Real scalar type of the library: float (AIA_USE_FLOAT=1). */
typedef float aia_real;
#define AIA_REAL_IS_FLOAT 1
#else
/** Real scalar type of the library: double (the default). */
typedef double aia_real;
#define AIA_REAL_IS_FLOAT 0
#endif

/** Library version, also reported by aia_version(). */
#define AIA_VERSION_MAJOR 0
#define AIA_VERSION_MINOR 1
#define AIA_VERSION_PATCH 0

/**
 * Status returned by every aiactl function.
 *
 * AIA_OK is 0.  Positive values are warnings about one sample (the call did
 * its work and the state is valid); negative values are errors (the call did
 * nothing, or refused a configuration).  aia_status_message() names the field
 * or the condition for each value.
 */
typedef enum {
    AIA_OK = 0,
    /* warnings: the call completed, state is valid */
    AIA_WARN_NONFINITE_INPUT = 1,  /**< r or y was NaN/Inf: output held, state untouched */
    AIA_WARN_DIVERGED = 2,         /**< simulation stopped: |y| exceeded the divergence limit */

    /* errors: nothing was changed */
    AIA_ERR_NULL = -1,             /**< a required pointer was NULL */
    AIA_ERR_DT = -2,               /**< dt must be finite and > 0 */
    AIA_ERR_GAIN = -3,             /**< kp, ki, kd must be finite */
    AIA_ERR_STRUCTURE = -4,        /**< unknown derivative mode */
    AIA_ERR_FILTER = -5,           /**< d_filter_tau must be >= 0, d_filter_n >= 0, not both > 0 */
    AIA_ERR_ADAPT = -6,            /**< unknown adaptation mode or y_p/y_i reading */
    AIA_ERR_ETA = -7,              /**< eta must be finite and >= 0 */
    AIA_ERR_NONLINEAR = -8,        /**< k_n must be finite, e_max finite and > 0, clip rule known */
    AIA_ERR_OUTPUT_LIMITS = -9,    /**< need u_min < u_max (infinite means no limit), not NaN */
    AIA_ERR_ANTIWINDUP = -10,      /**< unknown anti-windup mode, or aw_tt < 0 */
    AIA_ERR_SLEW = -11,            /**< slew_rate must be > 0 (infinity = off) */
    AIA_ERR_INTEGRAL_LIMIT = -12,  /**< i_term_max must be > 0 (infinity = off) */
    AIA_ERR_GAIN_BOUNDS = -13,     /**< need k*_min <= initial gain <= k*_max for each gain */
    AIA_ERR_LEAKAGE = -14,         /**< leakage must be finite and >= 0 */
    AIA_ERR_DEADZONE = -15,        /**< adapt_deadzone must be finite and >= 0 */
    AIA_ERR_FAULT_POLICY = -16,    /**< unknown fault policy or non-finite u_safe */
    AIA_ERR_PLANT_ORDER = -17,     /**< plant order must be 1..AIA_MAX_ORDER */
    AIA_ERR_PLANT_VALUE = -18,     /**< plant matrices and state must be finite */
    AIA_ERR_PLANT_KIND = -19,      /**< unknown plant kind */
    AIA_ERR_SUBSTEPS = -20,        /**< substeps must be 1..AIA_MAX_SUBSTEPS */
    AIA_ERR_SIM_OPTIONS = -21,     /**< bad simulation options (n_steps, sensor, limits) */
    AIA_ERR_DT_MISMATCH = -22,     /**< controller dt differs from the simulation dt */
    AIA_ERR_PNEU_PARAM = -23,      /**< a pneumatic plant parameter is out of range */
    AIA_ERR_STATE = -24,           /**< the object was not initialised */
    AIA_ERR_PNEU_STEPS = -25,      /**< dt needs more than AIA_PNEU_MAX_STEPS RK4 steps of dt_int */
    AIA_ERR_PNEU_DIVERGED = -26,   /**< the pneumatic state became non-finite: plant left as before the call */
    AIA_ERR_POSITIONING = -27,     /**< r_rate must be > 0; band, band_exit, u_dz finite and >= 0 */
    AIA_ERR_FIELD_INDEX = -28,     /**< a field index (aia_ctrl_config_field, aia_pneu_param_name) out of range */
    AIA_ERR_FIXED_UNSUPPORTED = -29, /**< a field the fixed-point controller does not implement is set (aia_fx_config_from_real_check names it) */
    AIA_ERR_PLANT_DELAY = -30      /**< transport delay: need d >= 0, a buffer of d + 1 entries, 0 <= m < substeps, both split vectors or none */
} aia_status;

/** Flags recorded by a controller step (bitwise OR in aia_ctrl::flags). */
typedef enum {
    AIA_FLAG_SAT_HIGH = 0x0001,      /**< output clipped at u_max */
    AIA_FLAG_SAT_LOW = 0x0002,       /**< output clipped at u_min */
    AIA_FLAG_SLEW = 0x0004,          /**< output changed by the slew limit */
    AIA_FLAG_INT_HELD = 0x0008,      /**< integration skipped (conditional anti-windup) */
    AIA_FLAG_INT_LIMIT = 0x0010,     /**< integral term clipped at +-i_term_max */
    AIA_FLAG_GAIN_BOUND = 0x0020,    /**< an adaptive gain was projected onto its bounds */
    AIA_FLAG_DEADZONE = 0x0040,      /**< |e| inside the adaptation dead-zone: no gradient step */
    AIA_FLAG_FAULT = 0x0080,         /**< non-finite r or y (or internal overflow): output held or u_safe */
    AIA_FLAG_GAIN_OVERFLOW = 0x0100, /**< a gain update or the output was non-finite and was rejected */
    AIA_FLAG_ETA_CLIPPED = 0x0200,   /**< |e| > e_max in the nonlinear gain */
    AIA_FLAG_BAND = 0x0400           /**< inside the error dead-band: integral, P action and adaptation held */
} aia_flag;

/** Human-readable text for a status code (never NULL). */
const char *aia_status_message(aia_status status);

/** "major.minor.patch" of the library. */
const char *aia_version(void);

/** One line describing the build: version, aia_real, compiler. */
const char *aia_build_info(void);

/** sizeof(aia_real): 4 for the float build, 8 for the double build. */
int aia_real_size(void);

#ifdef __cplusplus
}
#endif

#endif /* AIACTL_AIA_TYPES_H */
