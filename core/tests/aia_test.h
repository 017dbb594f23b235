/*
 * aia_test.h - a tiny assertion helper for the aiactl C tests (no framework).
 *
 * Each test file is one executable: call the AIA_CHECK* macros anywhere, run
 * groups with AIA_RUN(fn), and end main() with `return AIA_TEST_END();`, which
 * prints a summary and returns non-zero if any check failed (ctest then fails).
 * A failing check prints file:line and the values, and the test goes on.
 *
 * Tolerances per precision: AIA_TOL(double_tol, float_tol) picks one by
 * AIA_REAL_IS_FLOAT.  xorshift64* gives reproducible random numbers.
 */
#ifndef AIACTL_AIA_TEST_H
#define AIACTL_AIA_TEST_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "aiactl/aiactl.h"

static long aia_test_checks = 0;
static long aia_test_failures = 0;
static const char *aia_test_group = "";

#define AIA_TOL(dbl, flt) (AIA_REAL_IS_FLOAT ? (double)(flt) : (double)(dbl))

static inline int aia_test_report(int ok, const char *file, int line, const char *what)
{
    aia_test_checks++;
    if (!ok) {
        aia_test_failures++;
        if (aia_test_failures <= 50) {
            fprintf(stderr, "%s:%d: [%s] FAILED: %s\n", file, line, aia_test_group, what);
        }
    }
    return ok;
}

/** Boolean check. */
#define AIA_CHECK(cond) aia_test_report((cond) ? 1 : 0, __FILE__, __LINE__, #cond)

/** Check with a printf-style message on failure. */
#define AIA_CHECK_MSG(cond, ...)                                                 \
    do {                                                                         \
        if (!aia_test_report((cond) ? 1 : 0, __FILE__, __LINE__, #cond) &&       \
            aia_test_failures <= 50) {                                           \
            fprintf(stderr, "    ");                                             \
            fprintf(stderr, __VA_ARGS__);                                        \
            fprintf(stderr, "\n");                                               \
        }                                                                        \
    } while (0)

/** Two integers (status codes, counts) equal. */
#define AIA_CHECK_EQ_INT(a, b)                                                   \
    do {                                                                         \
        long aia_a_ = (long)(a), aia_b_ = (long)(b);                             \
        AIA_CHECK_MSG(aia_a_ == aia_b_, "%s = %ld, %s = %ld", #a, aia_a_, #b,   \
                      aia_b_);                                                   \
    } while (0)

/** |a - b| <= tol * max(1, |b|): relative for large values, absolute near 0. */
static inline int aia_test_near(double a, double b, double tol)
{
    double scale = fabs(b) > 1.0 ? fabs(b) : 1.0;
    if (a == b) {
        return 1; /* also equal infinities */
    }
    return fabs(a - b) <= tol * scale;
}

#define AIA_CHECK_NEAR(a, b, tol)                                                \
    do {                                                                         \
        double aia_a_ = (double)(a), aia_b_ = (double)(b), aia_t_ = (tol);       \
        AIA_CHECK_MSG(aia_test_near(aia_a_, aia_b_, aia_t_),                     \
                      "%s = %.17g, expected %s = %.17g (tol %.3g, diff %.3g)",  \
                      #a, aia_a_, #b, aia_b_, aia_t_, aia_a_ - aia_b_);          \
    } while (0)

/** Bitwise equality of two aia_real values (NaN == same NaN). */
static inline int aia_test_same_bits(aia_real a, aia_real b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

#define AIA_RUN(fn)                                                              \
    do {                                                                         \
        long aia_f0_ = aia_test_failures;                                        \
        aia_test_group = #fn;                                                    \
        fn();                                                                    \
        printf("%-44s %s\n", #fn, aia_test_failures == aia_f0_ ? "ok" : "FAILED"); \
    } while (0)

/* aia_ctrl_config_default() with kp = 1, ki = 0: the unit-gain PI the hand-computed
 * tests are written against (the default itself is the paper's PI, kp = 27, ki = 3.5). */
static inline aia_status aia_test_unit_pi(aia_ctrl_config *cfg)
{
    aia_status st = aia_ctrl_config_default(cfg);
    if (st == AIA_OK) {
        cfg->kp = 1;
        cfg->ki = 0;
    }
    return st;
}

static inline int aia_test_end(void)
{
    printf("%ld checks, %ld failures (aia_real = %s)\n", aia_test_checks,
           aia_test_failures, AIA_REAL_IS_FLOAT ? "float" : "double");
    return aia_test_failures == 0 ? 0 : 1;
}
#define AIA_TEST_END() aia_test_end()

/* ------------------------------------------------ configuration fields */

/** A field of aia_ctrl_config, from AIA_CTRL_CONFIG_FIELDS: the tests that
 *  cover every field (one added later included) walk these. */
typedef struct {
    const char *name;
    size_t offset;
    int is_enum;    /* an int holding an enum value, else an aia_real */
    double dflt;    /* its default */
} aia_test_field;

/** Field i of aia_ctrl_config, 0 <= i < AIA_CTRL_N_FIELDS. */
static inline const aia_test_field *aia_test_field_at(int i)
{
#define AIA_TF_R(name, d) {#name, offsetof(aia_ctrl_config, name), 0, (double)(d)},
#define AIA_TF_E(name, type, d) {#name, offsetof(aia_ctrl_config, name), 1, (double)(d)},
    static const aia_test_field t[AIA_CTRL_N_FIELDS] = {
        AIA_CTRL_CONFIG_FIELDS(AIA_TF_R, AIA_TF_E)};
#undef AIA_TF_R
#undef AIA_TF_E
    return &t[i];
}

/**
 * Set field f of cfg to its k-th alternative (k = 0, 1, ...), a value other
 * than the one cfg holds: for an enum the values 0..3; for a real v, v/2,
 * 2v, -v (v finite, not 0), 0.05, 0.5, 2, -0.5 (v = 0), 2, 20, 200, 0.5
 * (v = +inf), their negatives (v = -inf).  0 if there is no k-th one (cfg
 * unchanged); the caller checks that the result is a valid configuration.
 */
static inline int aia_test_field_alt(aia_ctrl_config *cfg, const aia_test_field *f, int k)
{
    static const double zero[] = {0.05, 0.5, 2, -0.5}, inf[] = {2, 20, 200, 0.5};
    char *p = (char *)cfg + f->offset;
    if (f->is_enum) {
        int v, cur;
        memcpy(&cur, p, sizeof cur);
        v = k < cur ? k : k + 1;
        if (k < 0 || v > 3) {
            return 0;
        }
        memcpy(p, &v, sizeof v);
    } else {
        aia_real v, cur;
        memcpy(&cur, p, sizeof cur);
        if (k < 0 || k >= (cur == 0 || isinf(cur) ? 4 : 3)) {
            return 0;
        }
        if (cur == 0) {
            v = (aia_real)zero[k];
        } else if (isinf(cur)) {
            v = (aia_real)(cur > 0 ? inf[k] : -inf[k]);
        } else {
            v = k == 0 ? cur / 2 : (k == 1 ? cur * 2 : -cur);
        }
        memcpy(p, &v, sizeof v);
    }
    return 1;
}

/* ---------------------------------------------------------------- random */

/** xorshift64* (Vigna 2016); the state must not be 0. */
typedef struct {
    uint64_t s;
} aia_rng;

static inline void aia_rng_seed(aia_rng *g, uint64_t seed)
{
    g->s = seed * 0x9E3779B97F4A7C15ull + 0x2545F4914F6CDD1Dull;
    if (g->s == 0) {
        g->s = 1;
    }
}

static inline uint64_t aia_rng_next(aia_rng *g)
{
    g->s ^= g->s >> 12;
    g->s ^= g->s << 25;
    g->s ^= g->s >> 27;
    return g->s * 0x2545F4914F6CDD1Dull;
}

/** Uniform in [0, 1). */
static inline double aia_rng_unif(aia_rng *g)
{
    return (double)(aia_rng_next(g) >> 11) * (1.0 / 9007199254740992.0);
}

/** Uniform in [lo, hi). */
static inline double aia_rng_range(aia_rng *g, double lo, double hi)
{
    return lo + (hi - lo) * aia_rng_unif(g);
}

/** Integer in [0, n). */
static inline int aia_rng_int(aia_rng *g, int n)
{
    return (int)(aia_rng_next(g) % (uint64_t)n);
}

#endif /* AIACTL_AIA_TEST_H */
