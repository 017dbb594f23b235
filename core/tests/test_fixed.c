/*
 * Fixed-point controller (aia_fixed.h): primitives, cosh error bound,
 * configuration conversion, and its deviation from the floating-point
 * controller on the paper's closed loop (IPA plant, 100 Hz, 10 mm step).
 *
 * Lines starting with "FXCL " (closed loop) and "FXCOSH " (cosh error) are
 * machine-readable figures, collected by embedded/tools/emb.py for
 * docs/embedded.md.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "aia_test.h"
#include "aiactl/aia_fixed.h"
#include "../../examples/firmware/ipa_plant.h"

static double q16d(aia_q16 x) { return (double)x / 65536.0; }
static double q32d(aia_q32 x) { return (double)x / 4294967296.0; }

static void test_conversions(void)
{
    AIA_CHECK_EQ_INT(aia_fx_from_real((aia_real)1.0), 65536);
    AIA_CHECK_EQ_INT(aia_fx_from_real((aia_real)-1.5), -98304);
    AIA_CHECK_EQ_INT(aia_fx_from_real((aia_real)0.01), 655);           /* 655.36 */
    AIA_CHECK_EQ_INT(aia_fx_from_real((aia_real)(1.0 / 131072.0)), 1); /* half LSB: away from 0 */
    AIA_CHECK_EQ_INT(aia_fx_from_real((aia_real)(-1.0 / 131072.0)), -1);
    AIA_CHECK_EQ_INT(aia_fx_from_real((aia_real)1e6), AIA_Q16_MAX);
    AIA_CHECK_EQ_INT(aia_fx_from_real((aia_real)-1e6), AIA_Q16_MIN);
    AIA_CHECK_EQ_INT(aia_fx_from_real((aia_real)INFINITY), AIA_Q16_MAX);
    AIA_CHECK_EQ_INT(aia_fx_from_real((aia_real)-INFINITY), AIA_Q16_MIN);
    AIA_CHECK_EQ_INT(aia_fx_from_real((aia_real)NAN), 0);
    AIA_CHECK(aia_fx_q32_from_real((aia_real)INFINITY) == AIA_Q32_MAX);
    AIA_CHECK(aia_fx_q32_from_real((aia_real)-INFINITY) == AIA_Q32_MIN);
    AIA_CHECK(aia_fx_q32_from_real((aia_real)27.0) == (aia_q32)27 << 32);
    AIA_CHECK_NEAR(aia_fx_to_real(AIA_Q16(-12.25)), -12.25, 0);
    AIA_CHECK_NEAR(aia_fx_q32_to_real(AIA_Q32(3.5)), 3.5, 0);
    AIA_CHECK(AIA_UQ32(0.01) == 42949673u);
    AIA_CHECK(AIA_Q16(27.0) == 27 * 65536);
    AIA_CHECK(AIA_Q16(-0.5) == -32768);
}

static void test_sqrt(void)
{
    double worst = 0;
    aia_q16 x;
    AIA_CHECK_EQ_INT(aia_fx_sqrt(AIA_Q16(4.0)), AIA_Q16(2.0));
    AIA_CHECK_EQ_INT(aia_fx_sqrt(AIA_Q16(10.0)), 207243); /* floor(sqrt(10) 2^16) */
    AIA_CHECK_EQ_INT(aia_fx_sqrt(0), 0);
    AIA_CHECK_EQ_INT(aia_fx_sqrt(-5), 0);
    AIA_CHECK_EQ_INT(aia_fx_sqrt(AIA_Q16_MAX), 11863283);
    for (x = 1; x < 2000000000; x += 999983) {
        double ref = sqrt(q16d(x)) * 65536.0;
        double d = ref - (double)aia_fx_sqrt(x);
        AIA_CHECK(d >= 0 && d < 1.0);
        worst = d > worst ? d : worst;
    }
    AIA_CHECK(worst < 1.0);
}

static void test_cosh(void)
{
    /* |fx - cosh| <= 1 LSB + 3e-8 cosh over the whole unsaturated range */
    double max_lsb = 0, max_rel = 0, max_rel1 = 0;
    aia_q16 x;
    for (x = -726817; x <= 726817; x += 7) {
        double ref = cosh(q16d(x));
        double got = q16d(aia_fx_cosh(x));
        double err = fabs(got - ref);
        double lsb = err * 65536.0;
        double rel = err / ref;
        if (lsb > max_lsb) {
            max_lsb = lsb;
        }
        if (rel > max_rel) {
            max_rel = rel;
        }
        if ((x >= AIA_Q16_ONE || x <= -AIA_Q16_ONE) && rel > max_rel1) {
            max_rel1 = rel; /* where the output rounding no longer dominates */
        }
        if (!(err <= 1.0 / 65536.0 + 3e-8 * ref)) {
            AIA_CHECK_MSG(0, "cosh(%.9g): fixed %.12g, libm %.12g", q16d(x), got, ref);
            break;
        }
    }
    AIA_CHECK_EQ_INT(aia_fx_cosh(0), AIA_Q16_ONE);
    AIA_CHECK_EQ_INT(aia_fx_cosh(726818), AIA_Q16_MAX);
    AIA_CHECK_EQ_INT(aia_fx_cosh(-726818), AIA_Q16_MAX);
    AIA_CHECK_EQ_INT(aia_fx_cosh(AIA_Q16_MIN), AIA_Q16_MAX);
    AIA_CHECK(aia_fx_cosh(726817) < AIA_Q16_MAX && aia_fx_cosh(726817) > 2147400000);
    /* symmetric */
    for (x = 1; x < 726817; x += 4099) {
        AIA_CHECK_EQ_INT(aia_fx_cosh(x), aia_fx_cosh(-x));
    }
    /* eta(e) with both clip rules */
    AIA_CHECK_EQ_INT(aia_fx_nonlinear_eta(AIA_Q16(20.0), AIA_Q16(0.05), AIA_Q16(10.0), AIA_CLIP_EMAX),
                     aia_fx_cosh(AIA_Q16(0.05) * 10)); /* k_n ebar, exact here */
    AIA_CHECK_EQ_INT(aia_fx_nonlinear_eta(AIA_Q16(-20.0), AIA_Q16(0.5), AIA_Q16(4.0), AIA_CLIP_SQRT_EMAX),
                     aia_fx_cosh(AIA_Q16(1.0)));
    printf("FXCOSH max_err_lsb=%.4f max_rel_err=%.3e max_rel_err_abs_x_ge_1=%.3e\n", max_lsb,
           max_rel, max_rel1);
}

static void real_default(aia_ctrl_config *c)
{
    aia_ctrl_config_default(c);
    c->dt = (aia_real)0.01;
    c->kp = 27;
    c->ki = (aia_real)3.5;
}

/* real_default with a fixed eta, read from `reading` */
static void real_fixed(aia_ctrl_config *c, int reading, aia_real eta)
{
    real_default(c);
    c->adapt = AIA_ADAPT_FIXED;
    c->reading = reading;
    c->eta = eta;
}

/* real_default with the nonlinear gain, branch reading */
static void real_nonlinear(aia_ctrl_config *c, aia_real k_n, aia_real e_max)
{
    real_default(c);
    c->adapt = AIA_ADAPT_NONLINEAR;
    c->reading = AIA_READING_BRANCH;
    c->k_n = k_n;
    c->e_max = e_max;
}

static void test_config(void)
{
    aia_ctrl_config c;
    aia_fx_config f;
    real_default(&c);
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_OK);
    AIA_CHECK(f.kp == (aia_q32)27 << 32);
    AIA_CHECK(f.u_min == AIA_Q16_MIN && f.u_max == AIA_Q16_MAX);
    AIA_CHECK(f.kp_min == AIA_Q32_MIN && f.ki_max == AIA_Q32_MAX);
    AIA_CHECK(f.dt == AIA_UQ32(0.01) || f.dt == AIA_UQ32(0.01) - 1u || f.dt == AIA_UQ32(0.01) + 1u);
    c.deriv = AIA_DERIV_MEASUREMENT;
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_ERR_STRUCTURE);
    real_default(&c);
    c.antiwindup = AIA_AW_BACKCALC;
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_ERR_ANTIWINDUP);
    real_default(&c);
    c.slew_rate = 100;
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_ERR_FIXED_UNSUPPORTED);
    {
        const char *bad = "";
        AIA_CHECK_EQ_INT(aia_fx_config_from_real_check(&f, &c, &bad), AIA_ERR_FIXED_UNSUPPORTED);
        AIA_CHECK(bad != NULL && strcmp(bad, "slew_rate") == 0);
        c.slew_rate = 0; /* the floating-point rule first, named by its field */
        AIA_CHECK_EQ_INT(aia_fx_config_from_real_check(&f, &c, &bad), AIA_ERR_SLEW);
        AIA_CHECK(bad != NULL && strcmp(bad, "slew_rate") == 0);
        real_default(&c);
        AIA_CHECK_EQ_INT(aia_fx_config_from_real_check(&f, &c, &bad), AIA_OK);
        AIA_CHECK(bad == NULL);
        AIA_CHECK_EQ_INT(aia_fx_config_from_real_check(&f, &c, NULL), AIA_OK);
    }
    real_default(&c);
    c.i_term_max = 100;
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_ERR_FIXED_UNSUPPORTED);
    real_default(&c);
    c.dt = 1;
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_ERR_DT);
    real_default(&c);
    c.kp = (aia_real)3e9;
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_ERR_GAIN);
    real_default(&c);
    c.e_max = (aia_real)1e-6; /* below one LSB */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_ERR_NONLINEAR);
    real_default(&c);
    c.eta = -1; /* rejected by the float validation first */
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &c), AIA_ERR_ETA);
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(NULL, &c), AIA_ERR_NULL);

    aia_fx_config_default(&f);
    AIA_CHECK_EQ_INT(aia_fx_config_validate(&f), AIA_OK);
    f.dt = 0;
    AIA_CHECK_EQ_INT(aia_fx_config_validate(&f), AIA_ERR_DT);
    aia_fx_config_default(&f);
    f.antiwindup = AIA_AW_BACKCALC;
    AIA_CHECK_EQ_INT(aia_fx_config_validate(&f), AIA_ERR_ANTIWINDUP);
    aia_fx_config_default(&f);
    f.u_min = f.u_max;
    AIA_CHECK_EQ_INT(aia_fx_config_validate(&f), AIA_ERR_OUTPUT_LIMITS);
    aia_fx_config_default(&f);
    f.kp_max = 0;
    AIA_CHECK_EQ_INT(aia_fx_config_validate(&f), AIA_ERR_GAIN_BOUNDS);
}

/* the default fixed-point configuration, dt = 0.01 s, gains kp and ki */
static void fx_pi(aia_fx_config *f, aia_q32 kp, aia_q32 ki)
{
    aia_fx_config_default(f);
    f->dt = AIA_UQ32(0.01);
    f->kp = kp;
    f->ki = ki;
}

static void test_step_basics(void)
{
    aia_fx_config f;
    aia_fx_ctrl c;
    aia_q16 u;
    fx_pi(&f, AIA_Q32(2.0), AIA_Q32(1.0));
    AIA_CHECK_EQ_INT(aia_fx_step(&c, 0, 0, &u), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
    AIA_CHECK_EQ_INT(aia_fx_step(&c, AIA_Q16_ONE, 0, &u), AIA_OK);
    AIA_CHECK(fabs(q16d(u) - 2.01) <= 1.0 / 65536.0); /* 2 e + 1 (dt e) */
    AIA_CHECK_EQ_INT(aia_fx_step(NULL, 0, 0, &u), AIA_ERR_NULL);
    AIA_CHECK_EQ_INT(aia_fx_step(&c, 0, 0, NULL), AIA_ERR_NULL);

    /* saturation of e and of the output is flagged, never wraps */
    AIA_CHECK_EQ_INT(aia_fx_step(&c, AIA_Q16_MAX, AIA_Q16_MIN, &u), AIA_OK);
    AIA_CHECK(c.flags & AIA_FX_FLAG_SATURATED);
    AIA_CHECK(u == AIA_Q16_MAX);

    /* conditional anti-windup holds the integral at the limit */
    fx_pi(&f, AIA_Q32(1.0), AIA_Q32(10.0));
    f.u_max = AIA_Q16(1.0);
    aia_fx_init(&c, &f);
    aia_fx_step(&c, AIA_Q16(5.0), 0, &u);
    AIA_CHECK(u == AIA_Q16(1.0));
    AIA_CHECK(c.flags & AIA_FLAG_SAT_HIGH);
    AIA_CHECK(c.flags & AIA_FLAG_INT_HELD);
    AIA_CHECK(c.integ == 0);
    f.antiwindup = AIA_AW_NONE;
    aia_fx_init(&c, &f);
    aia_fx_step(&c, AIA_Q16(5.0), 0, &u);
    AIA_CHECK(!(c.flags & AIA_FLAG_INT_HELD));
    AIA_CHECK(fabs(q32d(c.integ) - 0.05) < 1e-9);

    /* adaptation: gain bound, dead-zone, eta clip flags */
    fx_pi(&f, AIA_Q32(27.0), AIA_Q32(3.5));
    f.adapt = AIA_ADAPT_NONLINEAR;
    f.reading = AIA_READING_BRANCH;
    f.k_n = AIA_Q16(0.05);
    f.e_max = AIA_Q16(5.0);
    f.kp_max = AIA_Q32(30.0);
    f.adapt_deadzone = AIA_Q16(0.5);
    aia_fx_init(&c, &f);
    aia_fx_step(&c, AIA_Q16(10.0), 0, &u);
    AIA_CHECK(c.flags & AIA_FLAG_ETA_CLIPPED);
    AIA_CHECK(c.flags & AIA_FLAG_GAIN_BOUND);
    AIA_CHECK(c.kp == AIA_Q32(30.0));
    aia_fx_step(&c, AIA_Q16(10.0), AIA_Q16(9.75), &u);
    AIA_CHECK(c.flags & AIA_FLAG_DEADZONE);
    AIA_CHECK(c.kp == AIA_Q32(30.0));
    AIA_CHECK_EQ_INT(aia_fx_reset(&c), AIA_OK);
    AIA_CHECK(c.kp == AIA_Q32(27.0) && c.integ == 0);
}

/* One step of the adaptive laws against the floating-point controller. */
static void test_one_step_vs_real(void)
{
    aia_ctrl_config rc;
    aia_ctrl rctl;
    aia_fx_config f;
    aia_fx_ctrl c;
    aia_real ur;
    aia_q16 u;
    int reading, k;
    for (reading = 0; reading < 2; reading++) {
        real_fixed(&rc, reading, (aia_real)0.01);
        rc.leakage = (aia_real)0.2;
        AIA_CHECK_EQ_INT(aia_ctrl_init(&rctl, &rc), AIA_OK);
        AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, &rc), AIA_OK);
        AIA_CHECK_EQ_INT(aia_fx_init(&c, &f), AIA_OK);
        for (k = 0; k < 50; k++) {
            double y = 3.0 * sin(0.1 * k);
            aia_ctrl_step(&rctl, (aia_real)2.0, (aia_real)y, &ur);
            aia_fx_step(&c, AIA_Q16(2.0), aia_fx_from_real((aia_real)y), &u);
        }
        AIA_CHECK_NEAR(q16d(u), ur, AIA_TOL(2e-4, 2e-4));
        AIA_CHECK_NEAR(q32d(c.kp), rctl.kp, AIA_TOL(1e-6, 1e-5));
        AIA_CHECK_NEAR(q32d(c.ki), rctl.ki, AIA_TOL(1e-6, 1e-5));
    }
}

/* ------------------------------------------------- paper's closed loop */

typedef struct {
    double overshoot, itae, final_err, max_du, max_dkp;
} cl_result;

static void cl_run(const aia_ctrl_config *rc, double ref, int n, cl_result *out_r,
                   cl_result *out_f)
{
    double xr[IPA_PLANT_N] = {0}, xf[IPA_PLANT_N] = {0};
    double ymax_r = 0, ymax_f = 0, itae_r = 0, itae_f = 0, yr = 0, yf = 0;
    double max_du = 0, max_dkp = 0;
    aia_ctrl rctl;
    aia_fx_config f;
    aia_fx_ctrl fctl;
    int k, i, j;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&rctl, rc), AIA_OK);
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&f, rc), AIA_OK);
    AIA_CHECK_EQ_INT(aia_fx_init(&fctl, &f), AIA_OK);
    for (k = 0; k < n; k++) {
        double t = k * IPA_PLANT_DT, ur, uf, nx[IPA_PLANT_N];
        aia_real u_real;
        aia_q16 u_q;
        yr = 0;
        yf = 0;
        for (i = 0; i < IPA_PLANT_N; i++) {
            yr += ipa_plant_c[i] * xr[i];
            yf += ipa_plant_c[i] * xf[i];
        }
        aia_ctrl_step(&rctl, (aia_real)ref, (aia_real)yr, &u_real);
        aia_fx_step(&fctl, aia_fx_from_real((aia_real)ref), aia_fx_from_real((aia_real)yf), &u_q);
        ur = (double)u_real;
        uf = q16d(u_q);
        if (fabs(uf - ur) > max_du) {
            max_du = fabs(uf - ur);
        }
        if (fabs(q32d(fctl.kp) - (double)rctl.kp) > max_dkp) {
            max_dkp = fabs(q32d(fctl.kp) - (double)rctl.kp);
        }
        ymax_r = yr > ymax_r ? yr : ymax_r;
        ymax_f = yf > ymax_f ? yf : ymax_f;
        itae_r += t * fabs(ref - yr) * IPA_PLANT_DT;
        itae_f += t * fabs(ref - yf) * IPA_PLANT_DT;
        for (i = 0; i < IPA_PLANT_N; i++) {
            nx[i] = ipa_plant_bd[i] * ur;
            for (j = 0; j < IPA_PLANT_N; j++) {
                nx[i] += ipa_plant_ad[i][j] * xr[j];
            }
        }
        memcpy(xr, nx, sizeof nx);
        for (i = 0; i < IPA_PLANT_N; i++) {
            nx[i] = ipa_plant_bd[i] * uf;
            for (j = 0; j < IPA_PLANT_N; j++) {
                nx[i] += ipa_plant_ad[i][j] * xf[j];
            }
        }
        memcpy(xf, nx, sizeof nx);
    }
    out_r->overshoot = 100.0 * (ymax_r - ref) / ref;
    out_f->overshoot = 100.0 * (ymax_f - ref) / ref;
    out_r->itae = itae_r;
    out_f->itae = itae_f;
    out_r->final_err = ref - yr;
    out_f->final_err = ref - yf;
    out_r->max_du = out_f->max_du = max_du;
    out_r->max_dkp = out_f->max_dkp = max_dkp;
}

static void cl_case(const char *name, const aia_ctrl_config *rc)
{
    cl_result r, f;
    cl_run(rc, 10.0, 1001, &r, &f);
    printf("FXCL %s overshoot_ref=%.6f overshoot_fx=%.6f itae_ref=%.6f itae_fx=%.6f "
           "final_err_ref=%.3e final_err_fx=%.3e max_du=%.3e max_dkp=%.3e\n",
           name, r.overshoot, f.overshoot, r.itae, f.itae, r.final_err, f.final_err,
           f.max_du, f.max_dkp);
    /* the fixed-point loop is the same loop: overshoot within 0.01 percentage
     * point, ITAE within 0.1 %, final error within 1e-3 mm */
    AIA_CHECK_MSG(fabs(f.overshoot - r.overshoot) < 0.01, "%s: overshoot %.6f vs %.6f", name,
                  f.overshoot, r.overshoot);
    AIA_CHECK_MSG(fabs(f.itae - r.itae) < 1e-3 * r.itae, "%s: ITAE %.6f vs %.6f", name, f.itae,
                  r.itae);
    AIA_CHECK_MSG(fabs(f.final_err - r.final_err) < 1e-3, "%s: final error", name);
}

/* output limits, gain bounds (kp_max, ki_max = 10) and every positioning feature */
static void all_positioning(aia_ctrl_config *c, aia_real kp_max)
{
    c->u_min = -100;
    c->u_max = 100;
    c->kp_max = kp_max;
    c->ki_max = 10;
    c->r_rate = 20;
    c->band = (aia_real)0.055;
    c->band_exit = (aia_real)0.155;
    c->u_dz = 2;
}

static void test_closed_loop(void)
{
    aia_ctrl_config c;
    real_default(&c);
    cl_case("pi", &c);

    real_fixed(&c, AIA_READING_BRANCH, (aia_real)0.01);
    cl_case("aia_branch", &c);

    real_fixed(&c, AIA_READING_SIGNAL, (aia_real)0.05);
    cl_case("aia_signal", &c);

    real_nonlinear(&c, (aia_real)0.05, 10);
    cl_case("nlaia_emax", &c);

    real_nonlinear(&c, (aia_real)0.05, 4);
    c.clip_rule = AIA_CLIP_SQRT_EMAX;
    cl_case("nlaia_sqrt_emax", &c);

    real_nonlinear(&c, (aia_real)0.05, 10);
    c.u_min = -100;
    c.u_max = 100;
    c.kp_max = 150;
    c.ki_max = 10;
    c.leakage = (aia_real)0.05;
    cl_case("nlaia_limited", &c);

    /* the positioning features (thresholds off the grid of the error's values
     * where a decision could flip on the last bit; see docs/embedded.md) */
    real_default(&c);
    c.band = (aia_real)0.055;
    c.band_exit = (aia_real)0.155;
    cl_case("pos_band", &c);

    real_default(&c);
    c.u_min = -100;
    c.u_max = 100;
    c.u_dz = 5;
    cl_case("pos_u_dz", &c);

    real_default(&c);
    c.r_rate = 20;
    cl_case("pos_r_rate", &c);

    real_fixed(&c, AIA_READING_BRANCH, (aia_real)0.01);
    all_positioning(&c, 60);
    cl_case("pos_all_aia", &c);

    real_nonlinear(&c, (aia_real)0.05, 10);
    all_positioning(&c, 150);
    cl_case("pos_all_nlaia", &c);
}

/* 1 for the fields a fixed-point PI accepts at any value without using them
 * (the derivative fields: a PI ignores them as in floating point; aw_tt:
 * back-calculation only; the fault policy: an integer input is never
 * non-finite) */
static int fx_field_unused(const char *name)
{
    static const char *const unused[] = {"kd", "d_filter_tau", "d_filter_n", "kd_min", "kd_max",
                                         "aw_tt", "fault_policy", "u_safe"};
    size_t i;
    /* the landing law's parameters: inert without land_zone, which fixed point refuses */
    if (strncmp(name, "land_", 5) == 0 && strcmp(name, "land_zone") != 0) {
        return 1;
    }
    for (i = 0; i < sizeof unused / sizeof unused[0]; i++) {
        if (strcmp(name, unused[i]) == 0) {
            return 1;
        }
    }
    return 0;
}

/* Every field of aia_ctrl_config (AIA_CTRL_CONFIG_FIELDS, a field added
 * later included) set to another valid value on a PI the fixed controller
 * takes: aia_fx_config_from_real_check() either converts it, and then the
 * fixed configuration changes unless the field is of no use to a fixed PI,
 * or refuses it and names exactly that field.  A field the fixed controller
 * silently ignores cannot pass. */
static void test_every_field(void)
{
    aia_ctrl_config base, c;
    aia_fx_config fb, f;
    int i, k, n_refused = 0;
    real_default(&base);
    base.u_min = -50;
    base.u_max = 50;
    AIA_CHECK_EQ_INT(aia_fx_config_from_real(&fb, &base), AIA_OK);
    for (i = 0; i < AIA_CTRL_N_FIELDS; i++) {
        const char *name = aia_test_field_at(i)->name;
        for (k = 0, c = base; aia_test_field_alt(&c, aia_test_field_at(i), k); k++, c = base) {
            const char *bad = "";
            aia_status st;
            if (aia_ctrl_config_validate(&c) != AIA_OK) {
                continue;
            }
            memset(&f, 0, sizeof f);
            st = aia_fx_config_from_real_check(&f, &c, &bad);
            if (st == AIA_OK) {
                AIA_CHECK_MSG((memcmp(&f, &fb, sizeof f) != 0) != fx_field_unused(name),
                              "%s (alternative %d) accepted, fixed configuration %s", name, k,
                              fx_field_unused(name) ? "changed" : "unchanged");
            } else {
                n_refused++;
                AIA_CHECK_MSG(bad != NULL && strcmp(bad, name) == 0,
                              "%s (alternative %d): status %d names %s", name, k, (int)st,
                              bad != NULL ? bad : "nothing");
            }
        }
    }
    AIA_CHECK(n_refused > 0);
}

int main(void)
{
    AIA_RUN(test_conversions);
    AIA_RUN(test_sqrt);
    AIA_RUN(test_cosh);
    AIA_RUN(test_config);
    AIA_RUN(test_every_field);
    AIA_RUN(test_step_basics);
    AIA_RUN(test_one_step_vs_real);
    AIA_RUN(test_closed_loop);
    return AIA_TEST_END();
}
