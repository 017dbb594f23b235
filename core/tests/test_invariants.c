/*
 * Invariants of aia_ctrl_step under random inputs and random configurations
 * (thousands of seeds, every safeguard switched on at random):
 *  - the output stays within [u_min, u_max] when limits are set;
 *  - the slew limit is never exceeded between finite samples;
 *  - adaptive gains stay within their bounds;
 *  - every state field stays finite, whatever the input (NaN, +-Inf, huge);
 *  - a non-finite input returns AIA_WARN_NONFINITE_INPUT, outputs the last
 *    output (HOLD) or u_safe (SAFE), and the next finite sample continues
 *    exactly as in a twin controller that never saw the bad sample.
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "aia_test.h"

#define N_SEEDS 4000
#define N_STEPS 400

static aia_ctrl_config random_config(aia_rng *g)
{
    aia_ctrl_config c;
    for (;;) {
        aia_ctrl_config_default(&c);
        c.dt = (aia_real)(aia_rng_unif(g) < 0.5 ? 0.001 : aia_rng_range(g, 1e-4, 0.1));
        c.kp = (aia_real)aia_rng_range(g, -0.5, 5);
        c.ki = (aia_real)aia_rng_range(g, 0, 20);
        c.kd = (aia_real)aia_rng_range(g, 0, 0.5);
        c.deriv = aia_rng_int(g, 3);
        switch (aia_rng_int(g, 3)) {
        case 1: c.d_filter_tau = (aia_real)aia_rng_range(g, 0, 0.05); break;
        case 2: c.d_filter_n = (aia_real)aia_rng_range(g, 2, 20); break;
        default: break;
        }
        c.adapt = aia_rng_int(g, 3);
        c.reading = aia_rng_int(g, 2);
        c.eta = (aia_real)aia_rng_range(g, 0, 10);
        c.k_n = (aia_real)aia_rng_range(g, -2, 3);
        c.e_max = (aia_real)aia_rng_range(g, 0.05, 5);
        c.clip_rule = aia_rng_int(g, 2);
        if (aia_rng_unif(g) < 0.6) {
            c.u_min = (aia_real)aia_rng_range(g, -10, 0);
            c.u_max = (aia_real)aia_rng_range(g, 0.1, 10);
        } else if (aia_rng_unif(g) < 0.3) {
            c.u_min = (aia_real)aia_rng_range(g, -10, 0); /* one-sided */
        }
        c.antiwindup = aia_rng_int(g, 3);
        c.aw_tt = (aia_real)(aia_rng_unif(g) < 0.5 ? 0 : aia_rng_range(g, 0, 0.1));
        if (aia_rng_unif(g) < 0.5) {
            c.slew_rate = (aia_real)aia_rng_range(g, 1, 1000);
        }
        if (aia_rng_unif(g) < 0.5) {
            c.i_term_max = (aia_real)aia_rng_range(g, 0.1, 10);
        }
        if (aia_rng_unif(g) < 0.5) {
            c.kp_min = c.kp - (aia_real)aia_rng_range(g, 0, 2);
            c.kp_max = c.kp + (aia_real)aia_rng_range(g, 0, 2);
            c.ki_min = c.ki - (aia_real)aia_rng_range(g, 0, 5);
            c.ki_max = c.ki + (aia_real)aia_rng_range(g, 0, 5);
            c.kd_min = c.kd - (aia_real)aia_rng_range(g, 0, 0.2);
            c.kd_max = c.kd + (aia_real)aia_rng_range(g, 0, 0.2);
        }
        if (aia_rng_unif(g) < 0.5) {
            c.leakage = (aia_real)aia_rng_range(g, 0, 5);
        }
        if (aia_rng_unif(g) < 0.5) {
            c.adapt_deadzone = (aia_real)aia_rng_range(g, 0, 0.5);
        }
        c.fault_policy = aia_rng_int(g, 2);
        {
            /* u_safe and u_initial inside the limits (u_initial outside them
             * would legitimately give outputs outside while the slew limit
             * walks the output in) */
            double lo = isfinite(c.u_min) ? (double)c.u_min : -10.0;
            double hi = isfinite(c.u_max) ? (double)c.u_max : 10.0;
            c.u_safe = (aia_real)aia_rng_range(g, lo, hi);
            c.u_initial = (aia_rng_unif(g) < 0.5) ? 0 : (aia_real)aia_rng_range(g, lo, hi);
            if (c.u_initial < c.u_min || c.u_initial > c.u_max) {
                c.u_initial = c.u_safe;
            }
        }
        if (aia_ctrl_config_validate(&c) == AIA_OK) {
            return c;
        }
    }
}

static aia_real random_input(aia_rng *g, aia_real level, int huge, int *bad)
{
    double p = aia_rng_unif(g);
    *bad = 0;
    if (p < 0.02) {
        *bad = 1;
        return (aia_real)NAN;
    }
    if (p < 0.03) {
        *bad = 1;
        return (aia_real)INFINITY;
    }
    if (p < 0.04) {
        *bad = 1;
        return (aia_real)-INFINITY;
    }
    if (huge && p < 0.045) {
        /* huge but finite (odd seeds): exercises the overflow guards */
        return (aia_real)(aia_rng_unif(g) < 0.5 ? 1e30 : -1e30);
    }
    return level + (aia_real)aia_rng_range(g, -2, 2);
}

static int state_finite(const aia_ctrl *c)
{
    return isfinite(c->kp) && isfinite(c->ki) && isfinite(c->kd) && isfinite(c->integ) &&
           isfinite(c->deriv) && isfinite(c->tau) && isfinite(c->e) && isfinite(c->p_term) &&
           isfinite(c->i_term) && isfinite(c->d_term) && isfinite(c->u_unsat) &&
           isfinite(c->u) && isfinite(c->eta) && isfinite(c->prev_y) && isfinite(c->prev_e);
}

static void dump_state(const aia_ctrl *c)
{
    fprintf(stderr,
            "    kp %g ki %g kd %g integ %g deriv %g tau %g e %g p %g i %g d %g u_unsat %g u %g "
            "eta %g prev_y %g prev_e %g flags 0x%x\n",
            (double)c->kp, (double)c->ki, (double)c->kd, (double)c->integ, (double)c->deriv,
            (double)c->tau, (double)c->e, (double)c->p_term, (double)c->i_term,
            (double)c->d_term, (double)c->u_unsat, (double)c->u, (double)c->eta,
            (double)c->prev_y, (double)c->prev_e, c->flags);
}

/* memcmp of two controllers, ignoring the per-step bookkeeping (flags, counters) */
static int same_state(const aia_ctrl *a, const aia_ctrl *b)
{
    aia_ctrl x, y;
    memcpy(&x, a, sizeof x);
    memcpy(&y, b, sizeof y);
    x.flags = y.flags = 0;
    x.n_faults = y.n_faults = 0;
    return memcmp(&x, &y, sizeof x) == 0;
}

static void test_random_invariants(void)
{
    const double eps = AIA_REAL_IS_FLOAT ? FLT_EPSILON : DBL_EPSILON;
    long seed, n_fault_samples = 0, n_ok = 0, n_overflow = 0, n_sat = 0, n_slew = 0;
    long n_bound = 0, n_twin_fail = 0;
    for (seed = 1; seed <= N_SEEDS; seed++) {
        aia_rng g;
        aia_ctrl_config cfg;
        aia_ctrl c, twin;
        aia_real level = 0;
        int k, first_fail = 1;
        aia_rng_seed(&g, (uint64_t)seed);
        cfg = random_config(&g);
        AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
        AIA_CHECK_EQ_INT(aia_ctrl_init(&twin, &cfg), AIA_OK);
        for (k = 0; k < N_STEPS; k++) {
            int bad_r, bad_y;
            aia_real r, y, u = 0, ut = 0, u_prev = c.u;
            aia_status st, stt;
            if (aia_rng_unif(&g) < 0.02) {
                level = (aia_real)aia_rng_range(&g, -5, 5);
            }
            r = random_input(&g, level, (int)(seed % 2), &bad_r);
            y = random_input(&g, level, (int)(seed % 2), &bad_y);
            st = aia_ctrl_step(&c, r, y, &u);
            if (bad_r || bad_y) {
                n_fault_samples++;
                AIA_CHECK_EQ_INT(st, AIA_WARN_NONFINITE_INPUT);
                AIA_CHECK(c.flags == AIA_FLAG_FAULT);
                AIA_CHECK(u == (cfg.fault_policy == AIA_FAULT_SAFE ? cfg.u_safe : u_prev));
                AIA_CHECK(c.u == u_prev);
            } else {
                stt = aia_ctrl_step(&twin, r, y, &ut);
                AIA_CHECK(st == stt);
                AIA_CHECK(st == AIA_OK || st == AIA_WARN_NONFINITE_INPUT);
                if (st == AIA_OK) {
                    n_ok++;
                } else {
                    n_overflow++; /* internal overflow: handled like a fault */
                    AIA_CHECK(c.flags == (AIA_FLAG_FAULT | AIA_FLAG_GAIN_OVERFLOW));
                    AIA_CHECK(u == (cfg.fault_policy == AIA_FAULT_SAFE ? cfg.u_safe : u_prev));
                    AIA_CHECK(c.u == u_prev);
                }
                if (!aia_test_same_bits(u, ut) || !same_state(&c, &twin)) {
                    n_twin_fail++;
                    if (first_fail) {
                        AIA_CHECK_MSG(0, "seed %ld step %d: twin differs", seed, k);
                        first_fail = 0;
                    }
                }
                /* slew limit relative to the last finite output (a fault
                 * output, u_safe, is exempt by design) */
                if (cfg.slew_rate < INFINITY && st == AIA_OK) {
                    double du = (double)cfg.slew_rate * (double)cfg.dt;
                    double tol = du * 4 * eps + 4 * eps * fabs((double)u_prev);
                    AIA_CHECK_MSG(fabs((double)u - (double)u_prev) <= du + tol,
                                  "seed %ld step %d: |du| = %g > %g", seed, k,
                                  fabs((double)u - (double)u_prev), du);
                    if (c.flags & AIA_FLAG_SLEW) n_slew++;
                }
            }
            AIA_CHECK_MSG(u >= cfg.u_min && u <= cfg.u_max, "seed %ld step %d: u = %g", seed, k,
                          (double)u);
            if (c.flags & (AIA_FLAG_SAT_HIGH | AIA_FLAG_SAT_LOW)) n_sat++;
            if (c.flags & AIA_FLAG_GAIN_BOUND) n_bound++;
            AIA_CHECK(c.kp >= cfg.kp_min && c.kp <= cfg.kp_max);
            AIA_CHECK(c.ki >= cfg.ki_min && c.ki <= cfg.ki_max);
            if (cfg.deriv != AIA_DERIV_NONE) {
                AIA_CHECK(c.kd >= cfg.kd_min && c.kd <= cfg.kd_max);
            } else {
                AIA_CHECK(c.kd == 0);
            }
            if (cfg.i_term_max < INFINITY && st == AIA_OK &&
                !(c.flags & AIA_FLAG_FAULT)) {
                /* the term used for u (before any back-calculation correction) */
                AIA_CHECK(fabs((double)c.i_term) <= (double)cfg.i_term_max * (1 + 4 * eps));
            }
            if (!state_finite(&c)) {
                AIA_CHECK_MSG(0, "seed %ld step %d: non-finite state", seed, k);
                dump_state(&c);
                break;
            }
        }
    }
    printf("    %d seeds x %d steps: %ld ok, %ld faults, %ld internal overflows, "
           "%ld saturated, %ld slewed, %ld gain projections, %ld twin mismatches\n",
           N_SEEDS, N_STEPS, n_ok, n_fault_samples, n_overflow, n_sat, n_slew, n_bound,
           n_twin_fail);
    /* the random runs must actually exercise the safeguards */
    AIA_CHECK(n_fault_samples > 1000 && n_sat > 1000 && n_slew > 1000 && n_bound > 1000);
}

int main(void)
{
    AIA_RUN(test_random_invariants);
    return AIA_TEST_END();
}
