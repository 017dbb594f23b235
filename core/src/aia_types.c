/* Status messages and build information. */
#include "aiactl/aia_types.h"

#define AIA_STR_(x) #x
#define AIA_STR(x) AIA_STR_(x)

const char *aia_status_message(aia_status status)
{
    switch (status) {
    case AIA_OK: return "ok";
    case AIA_WARN_NONFINITE_INPUT: return "non-finite r or y: output held (or u_safe), state untouched";
    case AIA_WARN_DIVERGED: return "simulation stopped: the output diverged (non-finite or |r - y| > diverge_limit)";
    case AIA_ERR_NULL: return "a required pointer is NULL";
    case AIA_ERR_DT: return "dt must be finite and > 0 (fixed point: 2^-32 s <= dt < 1 s)";
    case AIA_ERR_GAIN: return "kp, ki and kd must be finite";
    case AIA_ERR_STRUCTURE: return "deriv must be AIA_DERIV_NONE, AIA_DERIV_MEASUREMENT or AIA_DERIV_ERROR";
    case AIA_ERR_FILTER: return "d_filter_tau and d_filter_n must be finite and >= 0, not both > 0; d_filter_n needs kp != 0";
    case AIA_ERR_ADAPT: return "adapt must be NONE, FIXED or NONLINEAR and reading SIGNAL or BRANCH";
    case AIA_ERR_ETA: return "eta must be finite and >= 0";
    case AIA_ERR_NONLINEAR: return "k_n must be finite, e_max finite and > 0, clip_rule EMAX or SQRT_EMAX";
    case AIA_ERR_OUTPUT_LIMITS: return "output limits need u_min < u_max (use -inf/+inf for no limit), not NaN";
    case AIA_ERR_ANTIWINDUP: return "antiwindup must be NONE, CONDITIONAL or BACKCALC and aw_tt finite and >= 0";
    case AIA_ERR_SLEW: return "slew_rate must be > 0 (+inf for no limit)";
    case AIA_ERR_INTEGRAL_LIMIT: return "i_term_max must be > 0 (+inf for no limit)";
    case AIA_ERR_GAIN_BOUNDS: return "gain bounds need kp_min <= kp <= kp_max (and the same for ki and kd), not NaN";
    case AIA_ERR_LEAKAGE: return "leakage must be finite and >= 0";
    case AIA_ERR_DEADZONE: return "adapt_deadzone must be finite and >= 0";
    case AIA_ERR_FAULT_POLICY: return "fault_policy must be HOLD or SAFE, u_safe and u_initial finite";
    case AIA_ERR_PLANT_ORDER: return "plant order must be between 1 and AIA_MAX_ORDER";
    case AIA_ERR_PLANT_VALUE: return "plant matrices and initial state must be finite";
    case AIA_ERR_PLANT_KIND: return "unknown plant kind";
    case AIA_ERR_SUBSTEPS: return "plant substeps must be between 1 and AIA_MAX_SUBSTEPS (10000)";
    case AIA_ERR_SIM_OPTIONS: return "bad simulation options: need n_steps >= 1, y_quantum >= 0, noise_std >= 0, 0 <= delay_samples <= AIA_MAX_DELAY, diverge_limit > 0, settle_band > 0";
    case AIA_ERR_DT_MISMATCH: return "the controller's dt differs from the simulation dt";
    case AIA_ERR_PNEU_PARAM: return "a pneumatic plant parameter is out of range, or makes the RK4 step dt_int too long for the plant's stiffness (see aia_pneumatic.h)";
    case AIA_ERR_STATE: return "the object was not initialised (or its structure was changed after initialisation)";
    case AIA_ERR_PNEU_STEPS: return "dt is too long for the pneumatic plant: one advance may take at most AIA_PNEU_MAX_STEPS (1000000) RK4 steps of dt_int";
    case AIA_ERR_PNEU_DIVERGED: return "the pneumatic plant's state became non-finite (integrator unstable for these parameters); the plant was left as before the call";
    case AIA_ERR_POSITIONING: return "r_rate must be > 0 (infinity = off); band, band_exit and u_dz finite and >= 0";
    case AIA_ERR_FIELD_INDEX: return "field index out of range (0 .. number of fields - 1)";
    case AIA_ERR_PLANT_DELAY: return "bad transport delay of a linear plant: need d >= 0 whole samples, a ring buffer of at least d + 1 entries, 0 <= m < substeps sub-steps, and both split vectors or neither";
    case AIA_ERR_FIXED_UNSUPPORTED: return "the fixed-point controller does not implement this field: it must be at its default";
    }
    return "unknown status code";
}

const char *aia_version(void)
{
    return AIA_STR(AIA_VERSION_MAJOR) "." AIA_STR(AIA_VERSION_MINOR) "." AIA_STR(AIA_VERSION_PATCH);
}

int aia_real_size(void)
{
    return (int)sizeof(aia_real);
}

#if AIA_REAL_IS_FLOAT
#define AIA_REAL_NAME "float"
#else
#define AIA_REAL_NAME "double"
#endif
#if defined(__clang__)
#define AIA_COMPILER "clang " __clang_version__
#elif defined(__GNUC__)
#define AIA_COMPILER "gcc " __VERSION__
#else
#define AIA_COMPILER "unknown compiler"
#endif

const char *aia_build_info(void)
{
    return "aiactl " AIA_STR(AIA_VERSION_MAJOR) "." AIA_STR(AIA_VERSION_MINOR) "." AIA_STR(AIA_VERSION_PATCH)
           ", aia_real = " AIA_REAL_NAME ", " AIA_COMPILER;
}
