/*
 * libFuzzer target: the controller.  A configuration (any field may be
 * NaN, +-Inf, huge or a denormal) and a stream of (r, y) samples; every step
 * is checked against the promises of aia_controller.h:
 *  - init accepts exactly what aia_ctrl_config_validate() accepts and leaves
 *    the struct untouched when it refuses;
 *  - a step returns AIA_OK or AIA_WARN_NONFINITE_INPUT, the warning for every
 *    non-finite r or y (and for an internal overflow);
 *  - a fault changes no state but flags and n_faults, and outputs u_{k-1}
 *    (AIA_FAULT_HOLD) or u_safe (AIA_FAULT_SAFE);
 *  - after a finite step the output and every state the next step reads are
 *    finite; the output obeys u_min <= u <= u_max (when the last output did),
 *    the slew limit, the gain bounds and the integral bound.
 */
#include "fuzz_common.h"

#if AIA_REAL_IS_FLOAT
#define REAL_MIN_NORMAL FLT_MIN
#define AIA_FABS_(x) fabsf(x)
#else
#define REAL_MIN_NORMAL DBL_MIN
#define AIA_FABS_(x) fabs(x)
#endif

static int same_state(const aia_ctrl *a, const aia_ctrl *b)
{
    return fz_same(a->kp, b->kp) && fz_same(a->ki, b->ki) && fz_same(a->kd, b->kd) &&
           fz_same(a->integ, b->integ) && fz_same(a->deriv, b->deriv) && fz_same(a->e, b->e) &&
           fz_same(a->p_term, b->p_term) && fz_same(a->i_term, b->i_term) &&
           fz_same(a->d_term, b->d_term) && fz_same(a->u_unsat, b->u_unsat) &&
           fz_same(a->u, b->u) && fz_same(a->eta, b->eta) && fz_same(a->prev_y, b->prev_y) &&
           fz_same(a->prev_e, b->prev_e) && a->n_steps == b->n_steps;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_in in = {data, size};
    aia_ctrl_config cfg;
    aia_ctrl c, pattern, before;
    aia_status st;
    long k, n_ok = 0, n_fault = 0;

    fz_ctrl_config(&in, &cfg);
    memset(&c, 0xA5, sizeof c);
    pattern = c;
    st = aia_ctrl_init(&c, &cfg);
    FZ_PROMISE(st == aia_ctrl_config_validate(&cfg));
    if (st != AIA_OK) {
        FZ_PROMISE(st < 0);
        FZ_PROMISE(memcmp(&c, &pattern, sizeof c) == 0);
        return 0;
    }
    for (k = 0; k < 512 && in.n > 0; k++) {
        const unsigned sel = fz_u8(&in);
        aia_real r = (sel & 1u) ? fz_wild(&in) : (aia_real)fz_moderate(&in);
        aia_real y = (sel & 2u) ? fz_wild(&in) : (aia_real)fz_moderate(&in);
        aia_real u = (aia_real)12345;
        const int inok = isfinite(r) && isfinite(y);
        if (sel & 4u) {
            y = r - y * (aia_real)1e-3; /* small errors: the adaptation and the dead-zone */
        }
        before = c;
        st = aia_ctrl_step(&c, r, y, &u);
        FZ_PROMISE(st == AIA_OK || st == AIA_WARN_NONFINITE_INPUT);
        if (!(isfinite(r) && isfinite(y))) {
            FZ_PROMISE(st == AIA_WARN_NONFINITE_INPUT);
        }
        (void)inok;
        if (st == AIA_WARN_NONFINITE_INPUT) {
            n_fault++;
            FZ_PROMISE(c.flags & AIA_FLAG_FAULT);
            FZ_PROMISE(c.n_faults == before.n_faults + 1);
            FZ_PROMISE(same_state(&c, &before));
            FZ_PROMISE(fz_same(u, cfg.fault_policy == AIA_FAULT_SAFE ? cfg.u_safe : before.u));
            continue;
        }
        n_ok++;
        FZ_PROMISE(!(c.flags & AIA_FLAG_FAULT));
        FZ_PROMISE(c.n_steps == before.n_steps + 1 && c.n_faults == before.n_faults);
        FZ_PROMISE(fz_same(u, c.u));
        FZ_PROMISE(isfinite(u) && isfinite(c.u_unsat) && isfinite(c.integ) && isfinite(c.kp) &&
                   isfinite(c.ki) && isfinite(c.kd) && isfinite(c.deriv) && isfinite(c.prev_y) &&
                   isfinite(c.prev_e) && isfinite(c.e));
        if (cfg.slew_rate < INFINITY) {
            const aia_real du = cfg.slew_rate * cfg.dt;
            FZ_PROMISE(u >= before.u - du && u <= before.u + du);
        }
        if (before.u >= cfg.u_min && before.u <= cfg.u_max) {
            FZ_PROMISE(u >= cfg.u_min && u <= cfg.u_max);
        } else if (cfg.slew_rate == INFINITY) {
            FZ_PROMISE(u >= cfg.u_min && u <= cfg.u_max);
        }
        if (cfg.adapt != AIA_ADAPT_NONE) {
            FZ_PROMISE(c.kp >= cfg.kp_min && c.kp <= cfg.kp_max);
            FZ_PROMISE(c.ki >= cfg.ki_min && c.ki <= cfg.ki_max);
            if (cfg.deriv != AIA_DERIV_NONE) {
                FZ_PROMISE(c.kd >= cfg.kd_min && c.kd <= cfg.kd_max);
            }
        } else {
            FZ_PROMISE(fz_same(c.kp, before.kp) && fz_same(c.ki, before.ki));
        }
        if (cfg.i_term_max < INFINITY && cfg.antiwindup != AIA_AW_BACKCALC && before.ki != 0 &&
            !(c.flags & AIA_FLAG_INT_HELD) &&
            fabs((double)(cfg.i_term_max / AIA_FABS_(before.ki))) >= (double)REAL_MIN_NORMAL) {
            /* |K_i I| <= i_term_max up to the rounding of I = i_term_max / |K_i| (a normal
             * number: a denormal bound has too few digits) */
            FZ_PROMISE(fabs((double)c.i_term) <= (double)cfg.i_term_max * (1.0 + 1e-5));
        }
    }
    FZ_PROMISE((long)c.n_steps == n_ok && (long)c.n_faults == n_fault);
    FZ_PROMISE(aia_ctrl_reset(&c) == AIA_OK);
    FZ_PROMISE(c.n_steps == 0 && fz_same(c.kp, cfg.kp) && fz_same(c.u, cfg.u_initial));
    return 0;
}
