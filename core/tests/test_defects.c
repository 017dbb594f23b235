/*
 * Regression tests of the C-core defects of issue 11, one test per defect,
 * each named after it.  Every input here was accepted (and misbehaved)
 * before the fix.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "aiactl/aiactl.h"
#include "aiactl/aia_fixed.h"
#include "aia_test.h"

/* ---------------------------------------------------------------- helpers */

/* The pneumatic default plant, with both valves left closed by u = 0. */
static void pneu_default(aia_pneu *s, aia_pneu_params *p)
{
    AIA_CHECK_EQ_INT(aia_pneu_params_default(p), AIA_OK);
    AIA_CHECK_EQ_INT(aia_pneu_init(s, p), AIA_OK);
}

/* prm with one field changed is refused, naming `want` */
static void expect_bad(const aia_pneu_params *base, const char *field, double value, const char *want)
{
    aia_pneu_params q = *base;
    aia_pneu s;
    const char *bad = NULL, *name = NULL;
    int i;
    for (i = 0; i < AIA_PNEU_N_PARAMS; i++) {
        AIA_CHECK_EQ_INT(aia_pneu_param_name(i, &name), AIA_OK);
        if (strcmp(name, field) == 0) {
            (&q.p_supply)[i] = (aia_real)value;
        }
    }
    AIA_CHECK_EQ_INT(aia_pneu_params_check(&q, &bad), AIA_ERR_PNEU_PARAM);
    AIA_CHECK_MSG(bad != NULL && strcmp(bad, want) == 0, "%s = %g -> %s, want %s", field, value,
                  bad ? bad : "(null)", want);
    AIA_CHECK_EQ_INT(aia_pneu_init(&s, &q), AIA_ERR_PNEU_PARAM);
}

static int same_state(const aia_pneu *a, const aia_pneu *b)
{
    return aia_test_same_bits(a->x, b->x) && aia_test_same_bits(a->v, b->v) &&
           aia_test_same_bits(a->p2, b->p2) && aia_test_same_bits(a->tau, b->tau) &&
           aia_test_same_bits(a->time, b->time) && a->stuck == b->stuck &&
           a->open_in == b->open_in && a->open_out == b->open_out;
}

/* A first-order linear plant built by aia_lss_init. */
static void lss_first_order(aia_lss *l, int substeps)
{
    const aia_real a = (aia_real)0.99, b = (aia_real)0.01, c = 1;
    AIA_CHECK_EQ_INT(aia_lss_init(l, 1, &a, &b, &c, 0, NULL, substeps), AIA_OK);
}

/* ---------------------------------------------------- defect 1: no hangs */

/* dt >= ~1e14 s (double) or 65,536 s (float): `rem -= h` stopped making
 * progress and the call never returned.  Now dt is bounded by
 * AIA_PNEU_MAX_STEPS dt_int, refused with the plant unchanged. */
static void test_defect1_pneu_huge_dt_terminates(void)
{
    aia_pneu s, before;
    aia_pneu_params p;
    const aia_real huge[] = {(aia_real)65536.0, (aia_real)1e14, (aia_real)1e15, (aia_real)3e38};
    aia_real limit;
    size_t i;
    pneu_default(&s, &p);
    /* the largest aia_real dt <= AIA_PNEU_MAX_STEPS dt_int */
    limit = (aia_real)((double)AIA_PNEU_MAX_STEPS * (double)p.dt_int);
    if ((double)limit > (double)AIA_PNEU_MAX_STEPS * (double)p.dt_int) {
#if AIA_REAL_IS_FLOAT
        limit = nextafterf(limit, 0.0f);
#else
        limit = nextafter(limit, 0.0);
#endif
    }
    AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 50, (aia_real)0.05), AIA_OK);
    before = s;
    for (i = 0; i < sizeof huge / sizeof huge[0]; i++) {
        AIA_CHECK_EQ_INT(aia_pneu_check_dt(&s, huge[i]), AIA_ERR_PNEU_STEPS);
        AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 50, huge[i]), AIA_ERR_PNEU_STEPS);
        AIA_CHECK(same_state(&s, &before));
    }
    AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 50, (aia_real)INFINITY), AIA_ERR_DT);
    /* just above the documented limit: refused; at it: done (no leak, valves
     * closed, so 10^4 PWM periods of no work) */
    p.c_leak = 0;
    AIA_CHECK_EQ_INT(aia_pneu_init(&s, &p), AIA_OK);
    AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 0, limit * (aia_real)1.001), AIA_ERR_PNEU_STEPS);
    AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 0, limit), AIA_OK);
    AIA_CHECK(isfinite(s.x) && isfinite(s.p2));
}

/* t_pwm >= 1e30 and dt_int = 1e-300 were accepted, then hung; they are
 * outside the documented ranges now. */
static void test_defect1_pneu_huge_t_pwm_tiny_dt_int_refused(void)
{
    aia_pneu_params p;
    AIA_CHECK_EQ_INT(aia_pneu_params_default(&p), AIA_OK);
    expect_bad(&p, "t_pwm", 1e30, "t_pwm");
    expect_bad(&p, "dt_int", 1e-300, "dt_int");
    expect_bad(&p, "dt_int", 1e-10, "dt_int");
}

/* A long call with the PWM active and many valve events: every pass and
 * every RK4 step stays within the internal bounds (AIA_OK, finite state). */
static void test_defect1_pneu_long_call_within_bounds(void)
{
    aia_pneu s;
    aia_pneu_params p;
    const aia_real u[] = {37, -63, 100, -100, 1, (aia_real)19.99};
    size_t i;
    pneu_default(&s, &p);
    for (i = 0; i < sizeof u / sizeof u[0]; i++) {
        /* 2 s = 20,000 RK4 steps and 200 PWM periods */
        AIA_CHECK_EQ_INT(aia_pneu_advance(&s, u[i], (aia_real)2.0), AIA_OK);
        AIA_CHECK(isfinite(s.x) && isfinite(s.v) && isfinite(s.p2));
        AIA_CHECK(s.x >= 0 && s.x <= p.stroke);
    }
}

/* fuzz_pneumatic (10^7 campaign, 9.8 M executions): an accepted plant whose
 * chamber 1 is at 128 times the supply throws the piston from x = 199 mm into
 * the end stop at about 100 m/s; the compression term n A v / V of dP2/dt
 * (beyond what the parameter check bounds) made RK4 at dt_int diverge
 * (AIA_ERR_PNEU_DIVERGED).  Such steps are split now (split_count). */
static void test_defect7_pneu_slam_into_end_stop(void)
{
    aia_pneu s;
    aia_pneu_params p;
    int k;
    AIA_CHECK_EQ_INT(aia_pneu_params_default(&p), AIA_OK);
    p.p_chamber1 = p.p_supply * 128;
    p.v_dead2 = p.v_dead2 / 4;
    p.c_viscous = p.c_viscous / 65536;
    p.x_init = (aia_real)0.19901657104492188;
    AIA_CHECK_EQ_INT(aia_pneu_params_check(&p, NULL), AIA_OK);
    AIA_CHECK_EQ_INT(aia_pneu_init(&s, &p), AIA_OK);
    for (k = 0; k < 50; k++) {
        AIA_CHECK_EQ_INT(aia_pneu_advance(&s, -97, (aia_real)0.01), AIA_OK);
        AIA_CHECK(isfinite(s.x) && isfinite(s.v) && isfinite(s.p2));
        AIA_CHECK(s.x >= 0 && s.x <= p.stroke && s.p2 > 0);
    }
}

/* substeps had no upper bound (10^7 sub-steps a sample: > 30 s a call). */
static void test_defect1_lss_substeps_bounded(void)
{
    aia_lss l;
    const aia_real a = (aia_real)0.5, b = 1, c = 1;
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 1, &a, &b, &c, 0, NULL, AIA_MAX_SUBSTEPS), AIA_OK);
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 1, &a, &b, &c, 0, NULL, AIA_MAX_SUBSTEPS + 1), AIA_ERR_SUBSTEPS);
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 1, &a, &b, &c, 0, NULL, 2147483647), AIA_ERR_SUBSTEPS);
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 1, &a, &b, &c, 0, NULL, 0), AIA_ERR_SUBSTEPS);
}

/* ------------------------------------------- defect 2: no silent NaN */

/* Parameters that passed the check and made RK4 blow up (x = p2 = NaN with
 * AIA_OK) are refused, naming the field. */
static void test_defect2_pneu_unstable_params_rejected(void)
{
    aia_pneu_params p;
    aia_pneu_params_default(&p);
    expect_bad(&p, "c_viscous", 20000, "c_viscous"); /* (c/m) dt_int = 4 */
    expect_bad(&p, "mass", 1e-6, "mass");            /* the air spring: w dt_int = 29 */
    expect_bad(&p, "p2_init", 1e300, "p2_init");     /* outside [0, 1e8] Pa */
    expect_bad(&p, "k_load", 1e30, "k_load");        /* outside [0, 1e12] N/m */
    expect_bad(&p, "k_load", 1e9, "k_load");         /* in range, w dt_int = 4.5 */
    expect_bad(&p, "c_in", 1e-6, "c_in");            /* pressure mode: 1e3 x the default valve */
    expect_bad(&p, "c_leak", 1e-6, "c_leak");
    expect_bad(&p, "v_dead2", 1e-12, "mass");        /* a stiff air spring at x = 0 */
    expect_bad(&p, "bore", 1e-300, "bore");
    expect_bad(&p, "f_load", 1e30, "f_load");
    /* the defaults, the presets and a stiff but resolved setting still pass */
    AIA_CHECK_EQ_INT(aia_pneu_params_check(&p, NULL), AIA_OK);
    AIA_CHECK_EQ_INT(aia_pneu_params_preset(&p, AIA_PNEU_PRESET_LIGHT), AIA_OK);
    AIA_CHECK_EQ_INT(aia_pneu_params_check(&p, NULL), AIA_OK);
    AIA_CHECK_EQ_INT(aia_pneu_params_preset(&p, AIA_PNEU_PRESET_HEAVY), AIA_OK);
    AIA_CHECK_EQ_INT(aia_pneu_params_check(&p, NULL), AIA_OK);
    p.c_viscous = 2000; /* (c/m) dt_int = 0.1 */
    AIA_CHECK_EQ_INT(aia_pneu_params_check(&p, NULL), AIA_OK);
}

/* A state that becomes non-finite is an error, never AIA_OK with NaN; the
 * plant is left as before the call. */
static void test_defect2_pneu_nonfinite_state_is_an_error(void)
{
    aia_pneu s, before;
    aia_pneu_params p;
    aia_plant pl;
    pneu_default(&s, &p);
    s.p2 = (aia_real)1e30; /* written past the check: the integrator overflows */
    s.stuck = 0;
    before = s;
    AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 50, (aia_real)0.01), AIA_ERR_PNEU_DIVERGED);
    AIA_CHECK(same_state(&s, &before));
    s.p2 = (aia_real)NAN;
    AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 0, (aia_real)0.01), AIA_ERR_PNEU_DIVERGED);
    /* through the plant: the simulator reports the plant error, not a divergence of the controller */
    AIA_CHECK_EQ_INT(aia_plant_from_pneu(&pl, &s), AIA_OK);
    AIA_CHECK_EQ_INT(aia_plant_advance(&pl, 0, (aia_real)0.01), AIA_ERR_PNEU_DIVERGED);
}

/* ------------------------------------ defect 5: fixed-point dt below 1 s */

/* dt just below 1 s rounded to 2^32 and was converted to uint32_t (UB). */
static void test_defect5_fx_dt_below_one_second(void)
{
    aia_ctrl_config c;
    aia_fx_config fx;
    AIA_CHECK_EQ_INT(aia_ctrl_config_default(&c), AIA_OK);
    c.dt = (aia_real)(1.0 - 1e-10);
#if !AIA_REAL_IS_FLOAT
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&fx, &c), AIA_ERR_DT);
    c.dt = (aia_real)(4294967295.5 / 4294967296.0); /* rounds (half away) to 2^32 */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&fx, &c), AIA_ERR_DT);
    c.dt = (aia_real)(4294967295.0 / 4294967296.0); /* the largest UQ0.32 value */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&fx, &c), AIA_OK);
    AIA_CHECK(fx.dt == 4294967295u);
#else
    /* in float 1 - 1e-10 is 1: refused as before; the float below 1 fits */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&fx, &c), AIA_ERR_DT);
    c.dt = 1.0f - 5.9604645e-8f; /* 1 - 2^-24 */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&fx, &c), AIA_OK);
    AIA_CHECK(fx.dt == 4294967040u);
#endif
    c.dt = (aia_real)ldexp(1.0, -33); /* 0.5 LSB: rounds to 1 */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&fx, &c), AIA_OK);
    AIA_CHECK(fx.dt == 1u);
    c.dt = (aia_real)ldexp(1.0, -34); /* rounds to 0 */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&fx, &c), AIA_ERR_DT);
    /* the saturating conversions at their edges */
    AIA_CHECK(aia_fx_from_real((aia_real)32767.99999) == AIA_Q16_MAX);
    AIA_CHECK(aia_fx_from_real((aia_real)-32768.0) == AIA_Q16_MIN);
    AIA_CHECK(aia_fx_from_real((aia_real)1e30) == AIA_Q16_MAX);
    AIA_CHECK(aia_fx_q32_from_real((aia_real)2147483648.0) == AIA_Q32_MAX);
    AIA_CHECK(aia_fx_q32_from_real((aia_real)-1e30) == AIA_Q32_MIN);
    AIA_CHECK(aia_fx_q32_from_real((aia_real)NAN) == 0);
}

/* ---------------------------------- defect 6: linear plant struct trusted */

/* A linear plant struct not built by aia_lss_init, with n = 1000, was read
 * past its arrays by aia_sim_run, aia_plant_output and aia_plant_advance. */
static void test_defect6_lss_struct_not_built_by_init(void)
{
    aia_plant p, good;
    aia_lss l;
    aia_ctrl c;
    aia_ctrl_config cfg;
    aia_sim_opts o;
    aia_real r[4] = {1, 1, 1, 1}, y = 0;
    aia_summary sum;
    aia_pneu pn;
    memset(&p, 0, sizeof p);
    p.kind = AIA_PLANT_LSS;
    p.m.lss.n = 1000;
    p.m.lss.substeps = 1;
    AIA_CHECK_EQ_INT(aia_ctrl_config_default(&cfg), AIA_OK);
    cfg.dt = (aia_real)0.01;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK_EQ_INT(aia_sim_opts_default(&o, 4, (aia_real)0.01), AIA_OK);
    AIA_CHECK_EQ_INT(aia_plant_output(&p, 0, &y), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_plant_advance(&p, 0, (aia_real)0.01), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_plant_reset(&p), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_plant_check(&p, (aia_real)0.01), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_plant_from_lss(&good, &p.m.lss), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, &sum), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_sim_batch(1, &c, &p, &o, 0, r, 0, NULL, NULL), AIA_ERR_STATE);
    /* built by aia_lss_init, then its structure changed: order and substeps */
    lss_first_order(&l, 1);
    AIA_CHECK_EQ_INT(aia_plant_from_lss(&good, &l), AIA_OK);
    p = good;
    p.m.lss.n = 1000;
    AIA_CHECK_EQ_INT(aia_plant_output(&p, 0, &y), AIA_ERR_PLANT_ORDER);
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, &sum), AIA_ERR_PLANT_ORDER);
    p.m.lss.n = -1;
    AIA_CHECK_EQ_INT(aia_plant_advance(&p, 0, (aia_real)0.01), AIA_ERR_PLANT_ORDER);
    p = good;
    p.m.lss.substeps = 2000000000;
    AIA_CHECK_EQ_INT(aia_plant_advance(&p, 0, (aia_real)0.01), AIA_ERR_SUBSTEPS);
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, &sum), AIA_ERR_SUBSTEPS);
    /* a pneumatic member not set up by aia_pneu_init */
    memset(&pn, 0, sizeof pn);
    AIA_CHECK_EQ_INT(aia_plant_from_pneu(&p, &pn), AIA_ERR_STATE);
    memset(&p, 0, sizeof p);
    p.kind = AIA_PLANT_PNEUMATIC;
    AIA_CHECK_EQ_INT(aia_plant_output(&p, 0, &y), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, &sum), AIA_ERR_STATE);
    p.kind = 7;
    AIA_CHECK_EQ_INT(aia_plant_check(&p, (aia_real)0.01), AIA_ERR_PLANT_KIND);
    /* the valid plant still runs, and a pneumatic plant refuses a dt too long for it */
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &good, &o, r, NULL, &sum), AIA_OK);
    {
        aia_pneu_params pp;
        aia_pneu_params_default(&pp);
        AIA_CHECK_EQ_INT(aia_pneu_init(&pn, &pp), AIA_OK);
        AIA_CHECK_EQ_INT(aia_plant_from_pneu(&p, &pn), AIA_OK);
        AIA_CHECK_EQ_INT(aia_sim_opts_default(&o, 4, (aia_real)1e15), AIA_OK);
        cfg.dt = (aia_real)1e15;
        AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
        AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, &sum), AIA_ERR_PNEU_STEPS);
    }
}

int main(void)
{
    AIA_RUN(test_defect1_pneu_huge_dt_terminates);
    AIA_RUN(test_defect1_pneu_huge_t_pwm_tiny_dt_int_refused);
    AIA_RUN(test_defect1_pneu_long_call_within_bounds);
    AIA_RUN(test_defect1_lss_substeps_bounded);
    AIA_RUN(test_defect2_pneu_unstable_params_rejected);
    AIA_RUN(test_defect2_pneu_nonfinite_state_is_an_error);
    AIA_RUN(test_defect5_fx_dt_below_one_second);
    AIA_RUN(test_defect6_lss_struct_not_built_by_init);
    AIA_RUN(test_defect7_pneu_slam_into_end_stop);
    return AIA_TEST_END();
}
