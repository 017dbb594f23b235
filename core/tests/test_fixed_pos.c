/*
 * The positioning features of the fixed-point controller (aia_fixed.h; steps
 * 1b, 2b and 5b of aia_controller.h): hand-checked samples of each feature,
 * the validation and the conversion, "off" is the old law bit for bit, and
 * fixed against floating point in a closed loop with the physics plant
 * (aia_pneumatic.h).  The closed loop on the paper's linear plant is in
 * test_fixed.c (cases pos_*).
 *
 * Lines starting with "FXPOS " are machine-readable figures of the physics
 * closed loop (docs/embedded.md).
 */
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "aia_test.h"
#include "aiactl/aia_fixed.h"
#include "aiactl/aia_pneumatic.h"

static double q16d(aia_q16 x) { return (double)x / 65536.0; }

/* ---------------------------------------- features off = the old law */

/* FNV-1a 64 over the bytes of v, least significant first (the same on any host) */
static uint64_t fnv_add(uint64_t h, uint64_t v, int nbytes)
{
    int i;
    for (i = 0; i < nbytes; i++) {
        h ^= (v >> (8 * i)) & 0xFFu;
        h *= 0x100000001B3ull;
    }
    return h;
}

/* xorshift64*: reproducible inputs */
static uint64_t xs_next(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 0x2545F4914F6CDD1Dull;
}

/* Digest of the state and the output of every step of `n` samples of a
 * pseudo-random input: r in steps of up to +-20 held 50 samples, e of any
 * magnitude from 2^-16 to 2^5 (exactly 0 one time in 16). */
static uint64_t fx_run_digest(const aia_fx_config *f, int n)
{
    aia_fx_ctrl c;
    uint64_t h = 0xCBF29CE484222325ull, s = 0x9E3779B97F4A7C15ull;
    aia_q16 r = 0, u;
    int k;
    if (aia_fx_init(&c, f) != AIA_OK) {
        return 0;
    }
    for (k = 0; k < n; k++) {
        const uint64_t a = xs_next(&s);
        const unsigned m = (unsigned)(a & 31u) % 22u; /* |e| < 2^m LSB */
        aia_q16 e = (aia_q16)((a >> 32) & ((1u << m) - 1u)) - (m ? (aia_q16)1 << (m - 1u) : 0);
        if (((a >> 8) & 15u) == 0) {
            e = 0;
        }
        if (k % 50 == 0) {
            r = (aia_q16)((int64_t)((xs_next(&s) >> 40) % 2621441u) - 1310720);
        }
        aia_fx_step(&c, r, r - e, &u);
        h = fnv_add(h, (uint32_t)u, 4);
        h = fnv_add(h, (uint64_t)c.kp, 8);
        h = fnv_add(h, (uint64_t)c.ki, 8);
        h = fnv_add(h, (uint64_t)c.integ, 8);
        h = fnv_add(h, (uint64_t)c.eta, 8);
        h = fnv_add(h, (uint32_t)c.e, 4);
        h = fnv_add(h, (uint32_t)c.p_term, 4);
        h = fnv_add(h, (uint32_t)c.i_term, 4);
        h = fnv_add(h, (uint32_t)c.u_unsat, 4);
        h = fnv_add(h, (uint32_t)c.u, 4);
        h = fnv_add(h, c.flags, 4);
    }
    return h;
}

/* configuration i of the old-law cases (0 .. N_OLD_LAW - 1), features off */
#define N_OLD_LAW 9
static void old_law_config(int i, aia_fx_config *f)
{
    aia_fx_config_default(f);
    f->dt = AIA_UQ32(0.01);
    f->kp = AIA_Q32(27.0);
    f->ki = AIA_Q32(3.5);
    if (i == 1 || i == 2 || (i >= 5 && i < 8)) {
        f->u_min = AIA_Q16(-100.0);
        f->u_max = AIA_Q16(100.0);
        f->antiwindup = i == 2 ? AIA_AW_NONE : AIA_AW_CONDITIONAL;
    }
    if (i == 3 || i == 4) {
        f->adapt = AIA_ADAPT_FIXED;
        f->reading = i == 3 ? AIA_READING_BRANCH : AIA_READING_SIGNAL;
        f->eta = i == 3 ? AIA_Q32(0.01) : AIA_Q32(0.05);
        f->kp_min = AIA_Q32(0.0);
        f->kp_max = AIA_Q32(60.0);
        f->ki_max = AIA_Q32(10.0);
    }
    if (i == 4) {
        f->leakage = AIA_Q16(0.2);
        f->adapt_deadzone = AIA_Q16(0.5);
    }
    if (i >= 5 && i < 8) {
        f->adapt = AIA_ADAPT_NONLINEAR;
        f->reading = i == 7 ? AIA_READING_SIGNAL : AIA_READING_BRANCH;
        f->k_n = AIA_Q16(0.05);
        f->e_max = AIA_Q16(i == 6 ? 4.0 : 5.0);
        f->clip_rule = i == 6 ? AIA_CLIP_SQRT_EMAX : AIA_CLIP_EMAX;
        f->kp_max = AIA_Q32(200.0);
        f->ki_max = AIA_Q32(20.0);
        f->leakage = i == 7 ? AIA_Q16(0.05) : 0;
    }
    if (i == 8) {
        f->kp = AIA_Q32(20000.0); /* K_p e saturates Q16.16 */
    }
}

/* The digests of fx_run_digest(old_law_config(i), 4000), recorded with the
 * aia_fixed.c of main at 8835742 (before the positioning features existed),
 * in the double and the float build (equal: the step is integer-only). */
static const uint64_t old_law_digest[N_OLD_LAW] = {
    0xF3FFF70FA4D98FC3ull, 0x796232348C35C88Eull, 0x6B2B124091531CC7ull,
    0x9F33133677BE6004ull, 0x7DFB8460681987E6ull, 0xEFEBF935C0DF8E6Cull,
    0x0C434641640BAB3Full, 0x281708FC2A5595AAull, 0x49ED7A92AD6B23C2ull,
};

static void test_off_is_old_law(void)
{
    aia_fx_config f, g;
    aia_fx_ctrl a, b;
    aia_q16 ua, ub;
    uint64_t s = 12345;
    int i, k, same = 1;
    unsigned int any_flags = 0;
    aia_q16 r_last = 0;
    for (i = 0; i < N_OLD_LAW; i++) {
        old_law_config(i, &f);
        AIA_CHECK(f.r_rate == 0 && f.band == 0 && f.band_exit == 0 && f.u_dz == 0);
        AIA_CHECK_MSG(fx_run_digest(&f, 4000) == old_law_digest[i], "old-law case %d changed", i);
    }
    /* a rate limit that never binds (1e7 units per sample) leaves the old state
     * and outputs bit for bit (memcmp of every field before r_f) */
    for (i = 0; i < N_OLD_LAW; i++) {
        old_law_config(i, &f);
        g = f;
        g.r_rate = AIA_Q32(1e9);
        g.band_exit = AIA_Q16(3.0); /* without band: no effect */
        AIA_CHECK_EQ_INT(aia_fx_init(&a, &f), AIA_OK);
        AIA_CHECK_EQ_INT(aia_fx_init(&b, &g), AIA_OK);
        for (k = 0; k < 2000; k++) {
            const aia_q16 r = (aia_q16)(xs_next(&s) >> 44) - (1 << 19);
            const aia_q16 y = (aia_q16)(xs_next(&s) >> 44) - (1 << 19);
            r_last = r;
            aia_fx_step(&a, r, y, &ua);
            aia_fx_step(&b, r, y, &ub);
            any_flags |= a.flags;
            same &= ua == ub && memcmp((const char *)&a + offsetof(aia_fx_ctrl, kp),
                                       (const char *)&b + offsetof(aia_fx_ctrl, kp),
                                       offsetof(aia_fx_ctrl, r_f) - offsetof(aia_fx_ctrl, kp)) == 0;
        }
        AIA_CHECK_MSG(same, "case %d: a non-binding rate limit changed the state", i);
        AIA_CHECK(b.r_f == (aia_q32)r_last * 65536 && !b.in_band); /* r' = r */
    }
    AIA_CHECK(any_flags & AIA_FLAG_SAT_HIGH);
}

/* ------------------------------------------------------- hand samples */

/* PI kp, ki with everything off, dt = 2^-6 s (exact in Q0.32: the integrals below are exact) */
static void fx_hand(aia_fx_config *f, double kp, double ki)
{
    aia_fx_config_default(f);
    f->dt = 1u << 26;
    f->kp = AIA_Q32(kp);
    f->ki = AIA_Q32(ki);
}

static aia_q16 step(aia_fx_ctrl *c, double r, double y)
{
    aia_q16 u = 0;
    AIA_CHECK_EQ_INT(aia_fx_step(c, AIA_Q16(r), AIA_Q16(y), &u), AIA_OK);
    return u;
}

static void test_rate_limit_hand(void)
{
    aia_fx_config f;
    aia_fx_ctrl c;
    aia_q32 dr;
    int k;
    /* dt = 0.01 s (42949673 / 2^32), r_rate 50 /s: the step is
     * round(50 * 2^32 * 42949673 / 2^32) = 2147483650 (0.500000000466) per sample */
    fx_hand(&f, 1.0, 0.0);
    f.dt = AIA_UQ32(0.01);
    f.r_rate = AIA_Q32(50.0);
    dr = 2147483650;
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    /* r'_{-1} = y_0 = 0: r' = dr, 2 dr, 3 dr, then r = 2 exactly */
    AIA_CHECK_EQ_INT(step(&c, 2.0, 0.0), AIA_Q16(0.5)); /* e = round(dr / 2^16) = 0.5 */
    AIA_CHECK(c.r_f == dr && c.e == AIA_Q16(0.5));
    AIA_CHECK_EQ_INT(step(&c, 2.0, 0.25), AIA_Q16(0.75));
    AIA_CHECK(c.r_f == 2 * dr);
    AIA_CHECK_EQ_INT(step(&c, 2.0, 0.5), AIA_Q16(1.0));
    AIA_CHECK(c.r_f == 3 * dr);
    AIA_CHECK_EQ_INT(step(&c, 2.0, 0.5), AIA_Q16(1.5)); /* 4 dr > 2: r' = r */
    AIA_CHECK(c.r_f == AIA_Q32(2.0));
    AIA_CHECK_EQ_INT(step(&c, 2.0, 0.5), AIA_Q16(1.5));
    AIA_CHECK(c.flags == 0);
    /* downwards from y_0 = 1: r' = 1 - dr = 2147483646 / 2^32, rounded to 32768 LSB */
    AIA_CHECK_EQ_INT(aia_fx_reset(&c), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, -1.0, 1.0), AIA_Q16(-0.5));
    AIA_CHECK(c.r_f == AIA_Q32(1.0) - dr);
    /* a new reference ramps from r'_{k-1}, not from y */
    AIA_CHECK_EQ_INT(step(&c, 5.0, 3.0), AIA_Q16(-2.0)); /* r' = 1 - dr + dr = 1 */
    AIA_CHECK(c.r_f == AIA_Q32(1.0));
    /* less than one Q16.16 LSB per sample still ramps: 0.001 /s at 100 Hz = 0.655 LSB */
    fx_hand(&f, 1.0, 0.0);
    f.dt = AIA_UQ32(0.01);
    f.r_rate = AIA_Q32(0.001);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    for (k = 0; k < 100; k++) {
        step(&c, 1.0, 0.0);
    }
    dr = (aia_q32)((AIA_Q32(0.001) * (int64_t)AIA_UQ32(0.01) + ((int64_t)1 << 31)) >> 32);
    AIA_CHECK(dr == 42950); /* 1e-5 * 2^32 = 42949.7 */
    AIA_CHECK(c.r_f == 100 * dr);
    AIA_CHECK_EQ_INT(c.e, 66); /* round(4295000 / 65536) = round(65.54) */
}

static void test_band_hand(void)
{
    aia_fx_config f;
    aia_fx_ctrl c;
    /* kp 2, ki 1, band 0.125, band_exit 0.3125; r = 0, y = -e */
    fx_hand(&f, 2.0, 1.0);
    f.band = AIA_Q16(0.125);
    f.band_exit = AIA_Q16(0.3125);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 0, -1.0), AIA_Q16(2.015625)); /* 2 e + I, I = 1/64 */
    AIA_CHECK(!(c.flags & AIA_FLAG_BAND) && !c.in_band);
    AIA_CHECK_EQ_INT(step(&c, 0, -0.0625), AIA_Q16(0.015625)); /* enter: K_i I only, I held */
    AIA_CHECK(c.flags == AIA_FLAG_BAND && c.in_band && c.p_term == 0 && c.integ == AIA_Q32(1.0 / 64));
    AIA_CHECK_EQ_INT(step(&c, 0, -0.25), AIA_Q16(0.015625)); /* 0.25 <= 0.3125: held */
    AIA_CHECK(c.in_band);
    AIA_CHECK_EQ_INT(step(&c, 0, 0.3125), AIA_Q16(0.015625)); /* |e| = band_exit: still held */
    AIA_CHECK(c.in_band);
    AIA_CHECK_EQ_INT(step(&c, 0, -0.375), AIA_Q16(0.75 + 1.375 / 64)); /* released */
    AIA_CHECK(!c.in_band && c.flags == 0);
    AIA_CHECK_EQ_INT(step(&c, 0, -0.25), AIA_Q16(0.5 + 1.625 / 64)); /* 0.25 > band: not entered */
    AIA_CHECK(!c.in_band);
    AIA_CHECK_EQ_INT(step(&c, 0, -0.125), AIA_Q16(1.625 / 64)); /* |e| = band: entered */
    AIA_CHECK(c.in_band);
    /* band_exit < band: the exit threshold is band (no negative hysteresis) */
    f.band_exit = AIA_Q16(0.0625);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    step(&c, 0, -0.125);
    AIA_CHECK(c.in_band);
    step(&c, 0, 0.125);
    AIA_CHECK(c.in_band);
    step(&c, 0, 0.125 + 1.0 / 65536);
    AIA_CHECK(!c.in_band);

    /* the hold waits for the rate-limited reference to arrive */
    fx_hand(&f, 1.0, 0.0);
    f.r_rate = AIA_Q32(64.0); /* 1 per sample */
    f.band = AIA_Q16(10.0);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 3.0, 0.0), AIA_Q16(1.0));
    AIA_CHECK(!c.in_band);
    AIA_CHECK_EQ_INT(step(&c, 3.0, 0.0), AIA_Q16(2.0));
    AIA_CHECK(!c.in_band);
    AIA_CHECK_EQ_INT(step(&c, 3.0, 0.0), 0); /* r' = r, |e| = 3 <= 10: held, K_i = 0 */
    AIA_CHECK(c.in_band && c.flags == AIA_FLAG_BAND);

    /* no gradient step in the band (the dead-zone flag is still reported); outside, the gains move */
    fx_hand(&f, 2.0, 1.0);
    f.adapt = AIA_ADAPT_FIXED;
    f.eta = AIA_Q32(1.0);
    f.adapt_deadzone = AIA_Q16(0.1);
    f.band = AIA_Q16(0.125);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    step(&c, 0, -1.0);
    AIA_CHECK(c.kp > AIA_Q32(2.0) && c.ki > AIA_Q32(1.0));
    {
        const aia_q32 kp = c.kp, ki = c.ki;
        step(&c, 0, -0.11);
        AIA_CHECK(c.flags == AIA_FLAG_BAND && c.kp == kp && c.ki == ki);
        step(&c, 0, -0.0625);
        AIA_CHECK(c.flags == (AIA_FLAG_BAND | AIA_FLAG_DEADZONE) && c.kp == kp && c.ki == ki);
    }
    /* leakage still acts in the band (as in floating point: only g is 0) */
    f.leakage = AIA_Q16(1.0);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    step(&c, 0, -1.0);
    {
        const aia_q32 kp = c.kp;
        step(&c, 0, -0.0625);
        AIA_CHECK(c.in_band && c.kp < kp && c.kp > AIA_Q32(2.0));
    }
}

/* the whole-stroke features in fixed point, by hand and from a real configuration */
static void test_stroke_hand(void)
{
    aia_fx_config f;
    aia_fx_ctrl c;
    aia_ctrl_config cfg;
    const char *bad = NULL;
    int k;
    /* usable stroke [2, 198], kp 1 */
    fx_hand(&f, 1.0, 0.0);
    f.r_min = AIA_Q16(2.0);
    f.r_max = AIA_Q16(198.0);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 0, 10), AIA_Q16(-8.0));
    AIA_CHECK_EQ_INT(step(&c, 250, 190), AIA_Q16(8.0));
    AIA_CHECK_EQ_INT(step(&c, 100, 90), AIA_Q16(10.0));
    f.r_min = f.r_max = 0; /* as a zero initialiser leaves them: off */
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 250, 190), AIA_Q16(60.0));
    f.r_min = AIA_Q16(2.0);
    f.r_max = AIA_Q16(198.0);
    /* braking: zone 5, |u| towards the near end <= 30, limits +-100, kp 10 */
    f.kp = AIA_Q32(10.0);
    f.u_min = AIA_Q16(-100.0);
    f.u_max = AIA_Q16(100.0);
    f.cap_zone = AIA_Q16(5.0);
    f.cap_u = AIA_Q16(30.0);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 2, 20), AIA_Q16(-100.0));
    AIA_CHECK_EQ_INT(step(&c, 2, 6), AIA_Q16(-30.0));
    AIA_CHECK(c.flags & AIA_FLAG_SAT_LOW);
    AIA_CHECK_EQ_INT(step(&c, 20, 6), AIA_Q16(100.0));
    AIA_CHECK_EQ_INT(step(&c, 198, 195), AIA_Q16(30.0));
    AIA_CHECK_EQ_INT(step(&c, 150, 195), AIA_Q16(-100.0));
    /* hold retry after 2 samples with |e| > band (the third leaves) */
    fx_hand(&f, 2.0, 0.0);
    f.band = AIA_Q16(0.5);
    f.band_exit = AIA_Q16(10.0);
    f.band_retry_n = 2;
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK(step(&c, 0, 0) == 0 && c.in_band);
    for (k = 1; k <= 2; k++) {
        AIA_CHECK(step(&c, 0, 3) == 0 && c.in_band && c.hold_n == (uint32_t)k);
    }
    AIA_CHECK_EQ_INT(step(&c, 0, 3), AIA_Q16(-6.0));
    AIA_CHECK(!c.in_band && c.hold_n == 0);
    AIA_CHECK(step(&c, 0, 0.25) == 0 && c.in_band);
    /* near a cap: short of 197 by 1.25 inside the 5 mm zone before 198 is held, no retry */
    fx_hand(&f, 10.0, 0.0);
    f.r_min = AIA_Q16(2.0);
    f.r_max = AIA_Q16(198.0);
    f.cap_zone = AIA_Q16(5.0);
    f.cap_u = AIA_Q16(100.0);
    f.band = AIA_Q16(0.25);
    f.cap_band = AIA_Q16(1.5);
    f.band_retry_n = 2;
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 197, 150), AIA_Q16(470.0));
    for (k = 0; k < 5; k++) {
        AIA_CHECK(step(&c, 197, 195.75) == 0 && c.in_band && c.hold_n == 0);
    }
    AIA_CHECK_EQ_INT(step(&c, 197, 197.5), AIA_Q16(-5.0));
    AIA_CHECK(!c.in_band);
    AIA_CHECK_EQ_INT(step(&c, 197, 195), AIA_Q16(20.0));
    AIA_CHECK(step(&c, 4, 5.5) == 0 && c.in_band);
    /* from a real configuration: the same fields; band_retry 0.25 s at dt 0.1 s is 2 samples */
    aia_ctrl_config_default(&cfg);
    cfg.dt = (aia_real)0.1;
    cfg.r_min = 2;
    cfg.r_max = 198;
    cfg.cap_zone = 5;
    cfg.cap_u = 30;
    cfg.band = (aia_real)0.5;
    cfg.band_retry = (aia_real)0.25;
    cfg.cap_band = (aia_real)1.5;
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &cfg), AIA_OK);
    AIA_CHECK(f.cap_band == AIA_Q16(1.5));
    AIA_CHECK(f.r_min == AIA_Q16(2.0) && f.r_max == AIA_Q16(198.0) && f.cap_zone == AIA_Q16(5.0) &&
              f.cap_u == AIA_Q16(30.0) && f.band_retry_n == 2);
    aia_ctrl_config_default(&cfg);
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &cfg), AIA_OK);
    AIA_CHECK(f.r_min == AIA_Q16_MIN && f.r_max == AIA_Q16_MAX && f.cap_zone == 0 && f.band_retry_n == 0);
    /* refusals name the field */
    cfg.r_max = 40000;
    AIA_CHECK_EQ_INT(aia_fx_config_from_real_check(&f, &cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "r_max") == 0);
    aia_ctrl_config_default(&cfg);
    cfg.band_retry = (aia_real)0.0005; /* below one sample of 1 ms */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real_check(&f, &cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "band_retry") == 0);
    /* validation */
    fx_hand(&f, 1.0, 0.0);
    f.r_min = AIA_Q16(5.0);
    f.r_max = AIA_Q16(4.0);
    AIA_CHECK_EQ_INT(aia_fx_config_check(&f, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "r_max") == 0);
}

static void test_deadzone_comp_hand(void)
{
    aia_fx_config f;
    aia_fx_ctrl c;
    fx_hand(&f, 1.0, 0.0);
    f.u_dz = AIA_Q16(2.0);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 0.5, 0), AIA_Q16(2.5));
    AIA_CHECK_EQ_INT(step(&c, -0.5, 0), AIA_Q16(-2.5));
    AIA_CHECK_EQ_INT(step(&c, 0, 0), 0); /* 0 stays 0 */
    AIA_CHECK_EQ_INT(step(&c, 1.0 / 65536.0, 0), AIA_Q16(2.0) + 1); /* 1 LSB opens the valve */
    /* the offset goes the way of the command, not of e: kp 1, ki 64 */
    fx_hand(&f, 1.0, 64.0);
    f.u_dz = AIA_Q16(2.0);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 1.0, 0), AIA_Q16(4.0));     /* 1 + 1 + 2 */
    AIA_CHECK_EQ_INT(step(&c, -0.5, 0), 0);               /* -0.5 + 0.5 = 0 */
    AIA_CHECK_EQ_INT(step(&c, -0.75, 0), AIA_Q16(-3.0));  /* -0.75 - 0.25 - 2 */
    AIA_CHECK_EQ_INT(step(&c, 0.5, 0), AIA_Q16(2.75));    /* 0.5 + 0.25 + 2 */
    AIA_CHECK_EQ_INT(step(&c, 0.25, 0), AIA_Q16(2.75));   /* 0.25 + 0.5 + 2 */
    AIA_CHECK_EQ_INT(step(&c, -1.25, 0), AIA_Q16(-4.0));  /* -1.25 - 0.75 - 2 */
    AIA_CHECK_EQ_INT(step(&c, 0.25, 0), AIA_Q16(-2.25));  /* e > 0, command < 0: 0.25 - 0.5 - 2 */
    /* outputs limits after the offset; conditional anti-windup recomputes with it */
    fx_hand(&f, 1.0, 0.0);
    f.u_dz = AIA_Q16(2.0);
    f.u_max = AIA_Q16(2.25);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 0.5, 0), AIA_Q16(2.25));
    AIA_CHECK(c.u_unsat == AIA_Q16(2.5) && c.flags == AIA_FLAG_SAT_HIGH);
    fx_hand(&f, 1.0, 4.0);
    f.u_dz = AIA_Q16(2.0);
    f.u_max = AIA_Q16(3.0);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 1.0, 0), AIA_Q16(3.0)); /* 1 + 4/64 + 2 > 3: I undone, 1 + 0 + 2 */
    AIA_CHECK(c.integ == 0 && c.u_unsat == AIA_Q16(3.0) && c.flags == AIA_FLAG_INT_HELD);
    /* no offset in the band */
    fx_hand(&f, 1.0, 0.0);
    f.u_dz = AIA_Q16(2.0);
    f.band = AIA_Q16(0.125);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 0.0625, 0), 0);
    AIA_CHECK(c.flags == AIA_FLAG_BAND);
    AIA_CHECK_EQ_INT(step(&c, 0.25, 0), AIA_Q16(2.25));
    /* the offset saturates the format: flagged, never wraps */
    fx_hand(&f, 1.0, 0.0);
    f.u_dz = AIA_Q16(1000.0);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 16000.0, -16000.0), AIA_Q16_MAX);
    AIA_CHECK(c.flags == AIA_FX_FLAG_SATURATED);
    AIA_CHECK_EQ_INT(step(&c, -16000.0, 16000.0), AIA_Q16_MIN);
    AIA_CHECK(c.flags == AIA_FX_FLAG_SATURATED);
}

/* gains scheduled on the position (kp_slope) and the Coulomb feed-forward (u_ff), by hand */
static void test_schedule_ff_hand(void)
{
    aia_fx_config f;
    aia_fx_ctrl c;
    aia_ctrl_config rc;
    const char *bad = NULL;
    /* kp 2 on [0, 64], factor 1 + (y - 0) / 32: 1 at 0, 2 at 32, 3 at 64 and beyond */
    fx_hand(&f, 2.0, 0.0);
    f.r_min = 0;
    f.r_max = AIA_Q16(64.0);
    f.kp_slope = AIA_Q32(1.0 / 32.0);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 1.0, 0.0), AIA_Q16(2.0));
    AIA_CHECK_EQ_INT(step(&c, 33.0, 32.0), AIA_Q16(4.0));
    AIA_CHECK_EQ_INT(step(&c, 64.0, 63.5), AIA_Q16(2.984375)); /* 2 * 0.5 * (1 + 63.5/32) */
    AIA_CHECK_EQ_INT(step(&c, 64.0, 80.0), AIA_Q16(-96.0));    /* clipped at r_max: 2 * -16 * 3 */
    AIA_CHECK_EQ_INT(step(&c, 1.0, -8.0), AIA_Q16(18.0));      /* below r_min: factor 1 */
    /* u_ff: sign(e) u_ff after the dead-zone compensation, not in the band */
    fx_hand(&f, 1.0, 64.0);
    f.u_dz = AIA_Q16(2.0);
    f.u_ff = AIA_Q16(8.0);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 1.0, 0), AIA_Q16(12.0));    /* 1 + 1 + 2 + 8 */
    AIA_CHECK_EQ_INT(step(&c, -0.5, 0), AIA_Q16(-8.0));   /* -0.5 + 0.5 = 0: no u_dz; e < 0: -8 */
    AIA_CHECK_EQ_INT(step(&c, 0, 0), AIA_Q16(2.5));       /* e = 0: I term 0.5 + u_dz 2, no u_ff */
    fx_hand(&f, 1.0, 0.0);
    f.u_ff = AIA_Q16(8.0);
    f.band = AIA_Q16(0.125);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(step(&c, 0.0625, 0), 0);             /* held: nothing added */
    AIA_CHECK_EQ_INT(step(&c, -0.25, 0), AIA_Q16(-8.25));
    /* validation and the conversion from the real configuration */
    fx_hand(&f, 1.0, 0.0);
    f.kp_slope = AIA_Q32(0.5); /* r_min = r_max: no stroke to schedule on */
    AIA_CHECK_EQ_INT(aia_fx_config_validate(&f), AIA_ERR_POSITIONING);
    fx_hand(&f, 1.0, 0.0);
    f.u_ff = -1;
    AIA_CHECK_EQ_INT(aia_fx_config_validate(&f), AIA_ERR_POSITIONING);
    aia_test_unit_pi(&rc);
    rc.r_min = 2;
    rc.r_max = 198;
    rc.kp_far = 3;
    rc.u_ff = (aia_real)12.5;
    AIA_CHECK_EQ_INT(aia_fx_config_from_real_check(&f, &rc, &bad), AIA_OK);
    /* the slope (kp_far - 1) / (r_max - r_min) in aia_real, then rounded (float: within a few LSB) */
    AIA_CHECK(f.u_ff == AIA_Q16(12.5) && f.kp_slope - AIA_Q32(2.0 / 196.0) <= (sizeof(aia_real) == 4 ? 16 : 0) &&
              AIA_Q32(2.0 / 196.0) - f.kp_slope <= (sizeof(aia_real) == 4 ? 16 : 0));
    rc.kp_far = 1;
    rc.u_ff = 0;
    AIA_CHECK_EQ_INT(aia_fx_config_from_real_check(&f, &rc, &bad), AIA_OK);
    AIA_CHECK(f.kp_slope == 0 && f.u_ff == 0);
    rc.kd_far = 2; /* no derivative in fixed point */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real_check(&f, &rc, &bad), AIA_ERR_FIXED_UNSUPPORTED);
    AIA_CHECK(bad != NULL && strcmp(bad, "kd_far") == 0);
}

/* ------------------------------------------- validation and conversion */

static void check_bad(const aia_fx_config *f, const char *field)
{
    const char *bad = "unset";
    AIA_CHECK_EQ_INT(aia_fx_config_check(f, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK_MSG(bad != NULL && strcmp(bad, field) == 0, "bad field %s, expected %s", bad ? bad : "NULL", field);
    AIA_CHECK_EQ_INT(aia_fx_config_validate(f), AIA_ERR_POSITIONING);
}

static void test_validation(void)
{
    aia_fx_config f;
    aia_fx_ctrl c;
    const char *bad = "unset";
    aia_fx_config_default(&f);
    AIA_CHECK(f.r_rate == 0 && f.band == 0 && f.band_exit == 0 && f.u_dz == 0);
    AIA_CHECK_EQ_INT(aia_fx_config_check(&f, &bad), AIA_OK);
    AIA_CHECK(bad == NULL);
    f.dt = AIA_UQ32(0.01);
    f.r_rate = -1;
    check_bad(&f, "r_rate");
    f.r_rate = 1; /* 2^-32 /s: r_rate dt rounds to 0, r' would never move */
    check_bad(&f, "r_rate");
    f.r_rate = 101; /* 1.01 LSB per sample: accepted */
    AIA_CHECK_EQ_INT(aia_fx_config_validate(&f), AIA_OK);
    f.r_rate = 0;
    f.band = -1;
    check_bad(&f, "band");
    f.band = 0;
    f.band_exit = -1;
    check_bad(&f, "band_exit");
    f.band_exit = 0;
    f.u_dz = AIA_Q16_MIN;
    check_bad(&f, "u_dz");
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_ERR_POSITIONING);
    /* the other rules name their fields too */
    aia_fx_config_default(&f);
    f.u_min = f.u_max;
    AIA_CHECK_EQ_INT(aia_fx_config_check(&f, &bad), AIA_ERR_OUTPUT_LIMITS);
    AIA_CHECK(bad != NULL && strcmp(bad, "u_max") == 0);
    aia_fx_config_default(&f);
    f.kp_max = 0;
    AIA_CHECK_EQ_INT(aia_fx_config_check(&f, &bad), AIA_ERR_GAIN_BOUNDS);
    AIA_CHECK(bad != NULL && strcmp(bad, "kp_max") == 0);
    aia_fx_config_default(&f);
    f.reading = 7;
    AIA_CHECK_EQ_INT(aia_fx_config_check(&f, &bad), AIA_ERR_ADAPT);
    AIA_CHECK(bad != NULL && strcmp(bad, "reading") == 0);
    AIA_CHECK_EQ_INT(aia_fx_config_check(NULL, &bad), AIA_ERR_NULL);
    AIA_CHECK(bad == NULL);
}

/* the recommended positioning settings (docs/real-actuator.md) in a PI at 1 ms: features
 * 1 band/band_exit, 2 u_dz, 4 r_rate */
static void pos_pi(aia_ctrl_config *c, int features)
{
    aia_ctrl_config_default(c);
    c->dt = (aia_real)0.001;
    c->kp = (aia_real)135.5;
    c->ki = (aia_real)11.25;
    c->u_min = -100;
    c->u_max = 100;
    if (features & 1) {
        c->band = (aia_real)0.354;
        c->band_exit = (aia_real)6.5;
    }
    if (features & 2) {
        c->u_dz = (aia_real)2.1;
    }
    if (features & 4) {
        c->r_rate = (aia_real)112.0;
    }
}

static void test_from_real(void)
{
    aia_ctrl_config c;
    aia_fx_config f;
    const struct {
        aia_real *field;
        aia_real value;
        aia_status status;
        const char *name; /* the field aia_fx_config_from_real_check names */
    } bad[] = {
        {&c.r_rate, (aia_real)3e9, AIA_ERR_POSITIONING, "r_rate"},   /* beyond Q32.32 */
        {&c.r_rate, (aia_real)1e-12, AIA_ERR_POSITIONING, "r_rate"}, /* rounds to 0 in Q32.32 */
        {&c.r_rate, (aia_real)1e-7, AIA_ERR_POSITIONING, "r_rate"},  /* 429 LSB /s: r_rate dt (1 ms) rounds to 0 */
        {&c.band, (aia_real)1e5, AIA_ERR_POSITIONING, "band"},       /* beyond Q16.16 */
        {&c.band, (aia_real)1e-7, AIA_ERR_POSITIONING, "band"},      /* on, but 0 in Q16.16 */
        {&c.u_dz, (aia_real)1e-7, AIA_ERR_POSITIONING, "u_dz"},
        {&c.u_dz, (aia_real)4e4, AIA_ERR_POSITIONING, "u_dz"},
        {&c.band_exit, (aia_real)4e4, AIA_ERR_POSITIONING, "band_exit"},
        {&c.band_exit, (aia_real)-1, AIA_ERR_POSITIONING, "band_exit"}, /* the floating-point validation first */
        {&c.kd, (aia_real)1, AIA_OK, NULL},                          /* kd of a PI is ignored */
        {&c.slew_rate, (aia_real)100, AIA_ERR_FIXED_UNSUPPORTED, "slew_rate"},
        {&c.i_term_max, (aia_real)100, AIA_ERR_FIXED_UNSUPPORTED, "i_term_max"},
    };
    int i;
    pos_pi(&c, 7);
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_OK);
    AIA_CHECK(f.r_rate == AIA_Q32(112.0));
    AIA_CHECK_EQ_INT(f.band, aia_fx_from_real((aia_real)0.354));
    AIA_CHECK_EQ_INT(f.band, 23200); /* 0.354 * 2^16 = 23199.7 */
    AIA_CHECK_EQ_INT(f.band_exit, AIA_Q16(6.5));
    AIA_CHECK_EQ_INT(f.u_dz, 137626); /* 2.1 * 2^16 = 137625.6 */
    c.r_rate = INFINITY; /* off: 0 in fixed point */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_OK);
    AIA_CHECK(f.r_rate == 0);
    c.deriv = AIA_DERIV_MEASUREMENT; /* a PID: the fixed controller is PI only */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_ERR_STRUCTURE);
    /* what fixed point cannot hold is refused, naming the positioning features;
     * what it does not implement is still refused */
    for (i = 0; i < (int)(sizeof bad / sizeof bad[0]); i++) {
        pos_pi(&c, 7);
        *bad[i].field = bad[i].value;
        const char *name = "unset";
        AIA_CHECK_MSG(aia_fx_config_from_real(&f, &c) == bad[i].status, "case %d", i);
        AIA_CHECK_MSG(aia_fx_config_from_real_check(&f, &c, &name) == bad[i].status, "case %d", i);
        AIA_CHECK_MSG(bad[i].name == NULL ? name == NULL : (name != NULL && strcmp(name, bad[i].name) == 0),
                      "case %d: named %s", i, name ? name : "NULL");
    }
    pos_pi(&c, 7);
    c.band_exit = (aia_real)1e-7; /* below band: max(band, band_exit) = band either way */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_OK);
}

/* --------------------------------------------- physics plant closed loop */

/* One closed loop on the default physics plant (1 ms control, 0.01 mm encoder,
 * from rest at 50 mm, step to 100 mm, 4 s): the floating-point controller and
 * the fixed-point one converted from it, each on its own plant. */
typedef struct {
    double max_dy;     /* max |y_fx - y_real| over the run, mm */
    double max_dy_1s;  /* the same over the first second (the approach) */
    double max_du;     /* max |u_fx - u_real| until the encoders first read different counts */
    long n_count_diff; /* samples where they read different counts (u then differs by ~K_p 0.01) */
    double y_end[2];   /* final position: real, fixed */
    int band_end[2];   /* held by the band at the end: real, fixed */
    long band_steps[2]; /* samples in the band */
    long band_diff;    /* samples where the two disagree on the band */
} pneu_cmp;

static double quantise(double y, double q)
{
    double v = y / q, t = (double)(long)v;
    if (fabs(v - t) >= 0.5) {
        t += v > 0 ? 1 : -1;
    }
    return t * q;
}

static void pneu_run(const aia_ctrl_config *rc, pneu_cmp *out)
{
    aia_pneu_params prm;
    aia_pneu pr, pf;
    aia_ctrl cr;
    aia_fx_config fc;
    aia_fx_ctrl cf;
    const double ref = 100.0, dt = 0.001, q = 0.01;
    int k;
    memset(out, 0, sizeof *out);
    aia_pneu_params_default(&prm);
    prm.x_init = (aia_real)0.05;
    AIA_CHECK_EQ_INT(aia_pneu_init(&pr, &prm), AIA_OK);
    AIA_CHECK_EQ_INT(aia_pneu_init(&pf, &prm), AIA_OK);
    AIA_CHECK_EQ_INT(aia_ctrl_init(&cr, rc), AIA_OK);
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&fc, rc), AIA_OK);
    AIA_CHECK_EQ_INT(aia_fx_init(&cf, &fc), AIA_OK);
    for (k = 0; k < 4000; k++) {
        const double yr = aia_pneu_output(&pr), yf = aia_pneu_output(&pf);
        aia_real ur;
        aia_q16 uq;
        double dy = fabs(yf - yr);
        aia_ctrl_step(&cr, (aia_real)ref, (aia_real)quantise(yr, q), &ur);
        aia_fx_step(&cf, aia_fx_from_real((aia_real)ref), aia_fx_from_real((aia_real)quantise(yf, q)), &uq);
        out->max_dy = dy > out->max_dy ? dy : out->max_dy;
        if (k < 1000 && dy > out->max_dy_1s) {
            out->max_dy_1s = dy;
        }
        if (quantise(yr, q) != quantise(yf, q)) {
            out->n_count_diff++;
        } else if (out->n_count_diff == 0) {
            const double du = fabs(q16d(uq) - (double)ur);
            out->max_du = du > out->max_du ? du : out->max_du;
        }
        out->band_steps[0] += (cr.flags & AIA_FLAG_BAND) != 0;
        out->band_steps[1] += (cf.flags & AIA_FLAG_BAND) != 0;
        out->band_diff += ((cr.flags ^ cf.flags) & AIA_FLAG_BAND) != 0;
        AIA_CHECK_EQ_INT(aia_pneu_advance(&pr, ur, (aia_real)dt), AIA_OK);
        AIA_CHECK_EQ_INT(aia_pneu_advance(&pf, aia_fx_to_real(uq), (aia_real)dt), AIA_OK);
    }
    out->y_end[0] = aia_pneu_output(&pr);
    out->y_end[1] = aia_pneu_output(&pf);
    out->band_end[0] = cr.in_band;
    out->band_end[1] = cf.in_band;
}

static void test_physics_closed_loop(void)
{
    static const char *names[] = {"none", "band", "u_dz", "band_u_dz", "r_rate", "band_r_rate",
                                  "u_dz_r_rate", "all"};
    aia_ctrl_config c;
    pneu_cmp m;
    int feat;
    for (feat = 0; feat < 8; feat++) {
        pos_pi(&c, feat);
        pneu_run(&c, &m);
        printf("FXPOS %s max_dy=%.4g max_dy_1s=%.4g max_du=%.4g n_count_diff=%ld y_end_real=%.4f y_end_fx=%.4f "
               "band_end_real=%d band_end_fx=%d band_steps_real=%ld band_steps_fx=%ld band_diff=%ld\n",
               names[feat], m.max_dy, m.max_dy_1s, m.max_du, m.n_count_diff, m.y_end[0], m.y_end[1], m.band_end[0],
               m.band_end[1], m.band_steps[0], m.band_steps[1], m.band_diff);
        /* the stated bound, while both loops have read the same counts: y rounded to
         * Q16.16 (half an LSB, 2^-17) gives K_p 2^-17 through P and at most K_i t 2^-17
         * through I (t <= 4 s), the other roundings a few LSB (2^-14);
         * the approach (first second) follows the floating-point loop within 1e-4 mm */
        AIA_CHECK_MSG(m.max_du <= (c.kp + 4 * c.ki) / 131072.0 + 1.0 / 16384.0, "%s: max |du| %.3g",
                      names[feat], m.max_du);
        AIA_CHECK_MSG(m.max_dy_1s <= 1e-4, "%s: approach differs by %.3g mm", names[feat], m.max_dy_1s);
        if (feat & 1) {
            /* the band holds both loops on the same samples: they stay together */
            AIA_CHECK_MSG(m.max_dy <= 1e-4 && m.band_diff == 0 && m.band_end[0] && m.band_end[1] &&
                          fabs(m.y_end[1] - m.y_end[0]) <= 1e-4, "%s: held loops differ", names[feat]);
            AIA_CHECK(m.band_steps[1] > 3000);
        } else {
            /* without the band both limit-cycle on stick-slip: a count of difference can
             * shift a slip, but not by more than one jump (< 1 mm here) */
            AIA_CHECK_MSG(m.max_dy < 1.0 && m.band_steps[1] == 0, "%s: %.3g mm apart", names[feat], m.max_dy);
        }
    }
}

int main(void)
{
    AIA_RUN(test_off_is_old_law);
    AIA_RUN(test_rate_limit_hand);
    AIA_RUN(test_band_hand);
    AIA_RUN(test_deadzone_comp_hand);
    AIA_RUN(test_stroke_hand);
    AIA_RUN(test_schedule_ff_hand);
    AIA_RUN(test_validation);
    AIA_RUN(test_from_real);
    AIA_RUN(test_physics_closed_loop);
    return AIA_TEST_END();
}
