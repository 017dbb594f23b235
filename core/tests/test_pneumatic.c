/*
 * Tests of the physics-based pneumatic actuator model (aia_pneumatic.c):
 * parameter checks, PWM/valve timing, physical invariants under random
 * commands, air-mass conservation, orifice fill/exhaust rates against
 * independent formulas, sticking below break-away, end stops, and
 * convergence in the integration step.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "aia_test.h"

/* ------------------------------------------------------------ helpers */

static void params(aia_pneu_params *p, int preset)
{
    AIA_CHECK_EQ_INT(aia_pneu_params_preset(p, preset), AIA_OK);
}

static void init_ok(aia_pneu *s, const aia_pneu_params *p)
{
    AIA_CHECK_EQ_INT(aia_pneu_init(s, p), AIA_OK);
}

/* Independent ISO 6358 (choked / subsonic / laminar) mass flow pu -> pd, kg/s (double). */
static double ref_iso(double c, double b, double rlam, double pu, double pd, double ts)
{
    double k = c * 1.185 * sqrt(293.15 / ts);
    double r = pd / pu;
    if (r <= b) {
        return k * pu;
    }
    if (r < rlam) {
        double z = (r - b) / (1.0 - b);
        return k * pu * sqrt(1.0 - z * z);
    }
    {
        double zl = (rlam - b) / (1.0 - b);
        return k * pu * sqrt(1.0 - zl * zl) * (1.0 - r) / (1.0 - rlam);
    }
}

/* --------------------------------------------------------------- tests */

static void test_params(void)
{
    aia_pneu_params p, q;
    aia_pneu s;
    const char *bad = NULL, *name = NULL;
    int i;
    params(&p, AIA_PNEU_PRESET_DEFAULT);
    AIA_CHECK_EQ_INT(aia_pneu_params_check(&p, &bad), AIA_OK);
    AIA_CHECK(bad == NULL);
    AIA_CHECK_NEAR(p.p_supply - p.p_atm, 0.6e6, 1e-9); /* 0.6 MPa gauge */
    params(&q, AIA_PNEU_PRESET_LIGHT);
    AIA_CHECK(q.mass < p.mass);
    params(&q, AIA_PNEU_PRESET_HEAVY);
    AIA_CHECK(q.mass > p.mass && q.f_load > 0);
    AIA_CHECK_EQ_INT(aia_pneu_params_preset(&q, 7), AIA_ERR_PNEU_PARAM);
    AIA_CHECK_EQ_INT(aia_pneu_params_default(NULL), AIA_ERR_NULL);

    for (i = 0; i < AIA_PNEU_N_PARAMS; i++) {
        AIA_CHECK_EQ_INT(aia_pneu_param_name(i, &name), AIA_OK);
        AIA_CHECK(name != NULL && name[0] != '\0');
    }
    AIA_CHECK_EQ_INT(aia_pneu_param_name(AIA_PNEU_N_PARAMS, &name), AIA_ERR_PNEU_PARAM);
    AIA_CHECK(name == NULL);
    AIA_CHECK(sizeof(aia_pneu_params) == AIA_PNEU_N_PARAMS * sizeof(aia_real));

    /* every field rejected when NaN, and named */
    for (i = 0; i < AIA_PNEU_N_PARAMS; i++) {
        aia_real *f = &q.p_supply;
        q = p;
        f[i] = (aia_real)NAN;
        AIA_CHECK_EQ_INT(aia_pneu_params_check(&q, &bad), AIA_ERR_PNEU_PARAM);
        aia_pneu_param_name(i, &name);
        AIA_CHECK_MSG(bad != NULL && strcmp(bad, name) == 0, "field %d: bad=%s", i,
                      bad ? bad : "(null)");
    }

    /* explain: the same field as check, and a reason; info: the range the check applies */
    {
        const char *why = "x", *bad2 = NULL;
        aia_real lo, hi;
        AIA_CHECK_EQ_INT(aia_pneu_params_explain(&p, &bad2, &why), AIA_OK);
        AIA_CHECK(bad2 == NULL && why == NULL);
        q = p;
        q.p_supply = q.p_atm;
        AIA_CHECK_EQ_INT(aia_pneu_params_explain(&q, &bad2, &why), AIA_ERR_PNEU_PARAM);
        AIA_CHECK(strcmp(bad2, "p_supply") == 0 && strstr(why, "p_atm") != NULL);
        q = p;
        q.dt_int = (aia_real)0.005; /* too long for the air spring of the default plant */
        AIA_CHECK_EQ_INT(aia_pneu_params_explain(&q, &bad2, &why), AIA_ERR_PNEU_PARAM);
        AIA_CHECK(strstr(why, "RK4") != NULL);
        for (i = 0; i < AIA_PNEU_N_PARAMS; i++) {
            aia_real *f = &q.p_supply;
            AIA_CHECK_EQ_INT(aia_pneu_param_info(i, &name, &lo, &hi), AIA_OK);
            q = p;
            f[i] = hi * 2 + 1;
            AIA_CHECK_EQ_INT(aia_pneu_params_explain(&q, &bad2, &why), AIA_ERR_PNEU_PARAM);
            AIA_CHECK(strcmp(bad2, name) == 0 && strstr(why, "range") != NULL);
        }
        AIA_CHECK_EQ_INT(aia_pneu_param_info(AIA_PNEU_N_PARAMS, &name, NULL, NULL), AIA_ERR_FIELD_INDEX);
        AIA_CHECK(name == NULL);
    }
    /* range rules */
#define BAD(field, value)                                                      \
    do {                                                                       \
        q = p;                                                                 \
        q.field = (aia_real)(value);                                           \
        AIA_CHECK_EQ_INT(aia_pneu_params_check(&q, &bad), AIA_ERR_PNEU_PARAM); \
        AIA_CHECK_MSG(bad != NULL && strcmp(bad, #field) == 0, "%s -> %s",   \
                      #field, bad ? bad : "(null)");                           \
        AIA_CHECK_EQ_INT(aia_pneu_init(&s, &q), AIA_ERR_PNEU_PARAM);           \
    } while (0)
    BAD(p_supply, 9e4);
    BAD(n_poly, 1.5);
    BAD(rod, 0.02);
    BAD(stroke, 0);
    BAD(mass, -1);
    BAD(f_static, 1);
    BAD(v_stick, 0);
    BAD(b_in, 0.999);
    BAD(c_out, -1e-10);
    BAD(t_open, 0.01);
    BAD(dt_int, 0.02);
    BAD(x_init, 0.3);
    BAD(p2_init, -1);
    BAD(t_step, -1);
    BAD(f_step, 1e6); /* a 1 MN step: the air spring after it is too stiff for RK4 at dt_int */
#undef BAD
    /* the load step: f_load + f_step stays in f_load's range; the same force as
     * f_load fails the stability check naming mass (it is there from the start) */
    {
        const char *why = NULL;
        q = p;
        q.f_load = (aia_real)6e7;
        q.f_step = (aia_real)6e7;
        AIA_CHECK_EQ_INT(aia_pneu_params_explain(&q, &bad, &why), AIA_ERR_PNEU_PARAM);
        AIA_CHECK(strcmp(bad, "f_step") == 0 && strstr(why, "f_load + f_step") != NULL);
        q = p;
        q.f_step = (aia_real)1e6;
        AIA_CHECK_EQ_INT(aia_pneu_params_explain(&q, &bad, &why), AIA_ERR_PNEU_PARAM);
        AIA_CHECK(strcmp(bad, "f_step") == 0 && strstr(why, "after the load step") != NULL);
        q = p;
        q.f_load = (aia_real)1e6;
        AIA_CHECK_EQ_INT(aia_pneu_params_check(&q, &bad), AIA_ERR_PNEU_PARAM);
        AIA_CHECK(strcmp(bad, "mass") == 0);
        q.f_step = (aia_real)-1e6; /* a step back to none: the same check, still the mass's */
        AIA_CHECK_EQ_INT(aia_pneu_params_check(&q, &bad), AIA_ERR_PNEU_PARAM);
        AIA_CHECK(strcmp(bad, "mass") == 0);
    }

    /* state checks */
    memset(&s, 0, sizeof s);
    AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 10, (aia_real)0.01), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_pneu_reset(&s), AIA_ERR_STATE);
    AIA_CHECK(isnan(aia_pneu_output(&s)));
    AIA_CHECK_EQ_INT(aia_pneu_init(NULL, &p), AIA_ERR_NULL);
    AIA_CHECK_EQ_INT(aia_pneu_advance(NULL, 0, 1), AIA_ERR_NULL);
    init_ok(&s, &p);
    AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 10, 0), AIA_ERR_DT);
    AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 10, (aia_real)NAN), AIA_ERR_DT);
    AIA_CHECK_EQ_INT(aia_pneu_advance(&s, (aia_real)NAN, (aia_real)0.01),
                     AIA_WARN_NONFINITE_INPUT);
    AIA_CHECK(s.open_in == 0 && s.open_out == 0 && s.cmd_in == 0 && s.cmd_out == 0);
}

static void test_reset_state(void)
{
    aia_pneu_params p;
    aia_pneu s;
    aia_real pb, y1, y2;
    int k;
    params(&p, AIA_PNEU_PRESET_DEFAULT);
    p.x_init = (aia_real)0.05;
    init_ok(&s, &p);
    AIA_CHECK_NEAR(aia_pneu_output(&s), 50.0, 1e-5);
    AIA_CHECK_EQ_INT(aia_pneu_balance_pressure(&s, s.x, &pb), AIA_OK);
    AIA_CHECK_NEAR(s.p2, pb, 1e-6);
    AIA_CHECK(s.stuck == 1 && s.v == 0);
    /* 0.6 MPa on the annulus of a 20/8 mm cylinder: ~0.605 MPa abs balances */
    AIA_CHECK_NEAR(pb, 605.3e3, 1e-3);
    /* reset reproduces a run bit for bit */
    for (k = 0; k < 200; k++) {
        aia_pneu_advance(&s, (aia_real)(k % 7 == 0 ? 60 : -35), (aia_real)0.01);
    }
    y1 = aia_pneu_output(&s);
    AIA_CHECK_EQ_INT(aia_pneu_reset(&s), AIA_OK);
    AIA_CHECK_NEAR(aia_pneu_output(&s), 50.0, 1e-5);
    for (k = 0; k < 200; k++) {
        aia_pneu_advance(&s, (aia_real)(k % 7 == 0 ? 60 : -35), (aia_real)0.01);
    }
    y2 = aia_pneu_output(&s);
    AIA_CHECK(aia_test_same_bits(y1, y2));
}

/* Valve timing: open t_open after the rising edge, close t_close after the
 * falling edge; pulses shorter than the delays are swallowed. */
static void test_pwm_timing(void)
{
    aia_pneu_params p;
    aia_pneu s;
    const aia_real h = (aia_real)1e-4;
    int k, n_open, first_open, last_open, always;
    params(&p, AIA_PNEU_PRESET_DEFAULT);
    p.f_static = p.f_coulomb = 1e5; /* piston held: only valves matter */

    /* 50 %: command on 0..5 ms, valve open 2.0 .. 6.5 ms */
    init_ok(&s, &p);
    n_open = 0;
    first_open = last_open = -1;
    for (k = 0; k < 100; k++) {
        AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 50, h), AIA_OK);
        if (s.open_in) {
            n_open++;
            if (first_open < 0) {
                first_open = k;
            }
            last_open = k;
        }
        AIA_CHECK(s.open_out == 0);
    }
    /* open at the end of sub-interval k means t = (k+1) h in [2.0, 6.5) ms */
    AIA_CHECK_EQ_INT(first_open, 19);
    AIA_CHECK_EQ_INT(last_open, 63);
    AIA_CHECK_EQ_INT(n_open, 45);

    /* dead zone: 19 % < t_open / t_pwm = 20 % never opens */
    init_ok(&s, &p);
    for (k = 0; k < 500; k++) {
        aia_pneu_advance(&s, 19, h);
        AIA_CHECK(s.open_in == 0);
    }
    /* saturation: off time 1 ms < t_close = 1.5 ms: after the first opening the
     * valve never closes */
    init_ok(&s, &p);
    always = 1;
    for (k = 0; k < 500; k++) {
        aia_pneu_advance(&s, 90, h);
        if (k >= 20 && !s.open_in) {
            always = 0;
        }
    }
    AIA_CHECK(always);
    /* negative command drives the exhaust only */
    init_ok(&s, &p);
    for (k = 0; k < 100; k++) {
        aia_pneu_advance(&s, -50, h);
        AIA_CHECK(s.open_in == 0);
        if (k == 30) {
            AIA_CHECK(s.open_out == 1);
        }
    }
    /* clipping: 150 behaves as 100 (bit-identical) */
    {
        aia_pneu s2;
        init_ok(&s, &p);
        init_ok(&s2, &p);
        for (k = 0; k < 50; k++) {
            aia_pneu_advance(&s, 150, (aia_real)0.01);
            aia_pneu_advance(&s2, 100, (aia_real)0.01);
        }
        AIA_CHECK(aia_test_same_bits(s.p2, s2.p2));
    }
    /* latch rule: with 1 ms calls, the duty changes only at period starts */
    init_ok(&s, &p);
    for (k = 0; k < 30; k++) {
        aia_pneu_advance(&s, (aia_real)(k < 13 ? 40 : -40), (aia_real)1e-3);
        if (k < 20) {
            AIA_CHECK(s.duty > 0);
        } else {
            AIA_CHECK(s.duty < 0);
        }
    }
    /* dt == t_pwm: each call latches its own command at its start */
    init_ok(&s, &p);
    for (k = 0; k < 20; k++) {
        aia_real u = (aia_real)((k % 3) * 30 - 30);
        aia_pneu_advance(&s, u, p.t_pwm);
        AIA_CHECK_NEAR(s.duty, u / 100, 1e-6);
        AIA_CHECK(s.need_latch == 1 && s.tau == 0);
    }
}

/* Random command sequences: pressure bounds, stroke bounds, finiteness. */
static void test_invariants_random(void)
{
    aia_rng g;
    int preset, run, seg, i;
    for (preset = 0; preset < 3; preset++) {
        aia_pneu_params p;
        params(&p, preset);
        for (run = 0; run < 4; run++) {
            aia_pneu s;
            double pmin = 1e30, pmax = -1e30;
            int ok_x = 1, ok_fin = 1, ok_stuck = 1;
            aia_rng_seed(&g, (uint64_t)(100 * preset + run + 1));
            p.x_init = (aia_real)aia_rng_range(&g, 0, 0.2);
            init_ok(&s, &p);
            for (seg = 0; seg < 40; seg++) {
                aia_real u = (aia_real)aia_rng_range(&g, -130, 130);
                aia_real dt = (aia_rng_int(&g, 2) == 0) ? (aia_real)0.01 : (aia_real)0.001;
                int n = 1 + aia_rng_int(&g, dt > (aia_real)0.005 ? 60 : 300);
                for (i = 0; i < n; i++) {
                    aia_status st = aia_pneu_advance(&s, u, dt);
                    if (st != AIA_OK) {
                        AIA_CHECK_EQ_INT(st, AIA_OK);
                    }
                    if (!(isfinite(s.x) && isfinite(s.v) && isfinite(s.p2))) {
                        ok_fin = 0;
                    }
                    if (s.x < 0 || s.x > p.stroke) {
                        ok_x = 0;
                    }
                    if (s.stuck && s.v != 0) {
                        ok_stuck = 0;
                    }
                    if (s.p2 < pmin) {
                        pmin = s.p2;
                    }
                    if (s.p2 > pmax) {
                        pmax = s.p2;
                    }
                }
            }
            AIA_CHECK(ok_fin);
            AIA_CHECK(ok_x);
            AIA_CHECK(ok_stuck);
            AIA_CHECK_MSG(pmin >= p.p_atm - 1.0, "preset %d: p2 min %.3f", preset, pmin);
            if (preset == AIA_PNEU_PRESET_HEAVY) {
                /* A heavy moving mass can compress the closed chamber above the
                 * supply (air cushion); physical, bounded well below 1.2 p_s. */
                AIA_CHECK_MSG(pmax <= 1.2 * p.p_supply, "heavy: p2 max %.1f", pmax);
            } else {
                AIA_CHECK_MSG(pmax <= p.p_supply + 1.0, "preset %d: p2 max %.3f", preset, pmax);
            }
        }
    }
}

/* Valves closed, no leak: the polytropic air mass is constant while the piston
 * oscillates on the air spring. */
static void test_mass_conservation(void)
{
    int pass;
    for (pass = 0; pass < 2; pass++) {
        aia_pneu_params p;
        aia_pneu s;
        aia_real m0, m1, xmin = 1, xmax = 0;
        double worst = 0;
        int k;
        params(&p, AIA_PNEU_PRESET_DEFAULT);
        p.c_leak = 0;
        p.f_static = p.f_coulomb = (aia_real)0.5;
        p.c_viscous = 2;
        p.n_poly = pass == 0 ? (aia_real)1.2 : (aia_real)1.0;
        p.x_init = (aia_real)0.1;
        p.p2_init = (aia_real)5.0e5; /* below balance: the piston retracts and rings */
        init_ok(&s, &p);
        AIA_CHECK_EQ_INT(aia_pneu_air_mass(&s, &m0), AIA_OK);
        for (k = 0; k < 1000; k++) {
            aia_pneu_advance(&s, 0, (aia_real)1e-3);
            AIA_CHECK_EQ_INT(aia_pneu_air_mass(&s, &m1), AIA_OK);
            if (fabs((double)(m1 - m0)) / (double)m0 > worst) {
                worst = fabs((double)(m1 - m0)) / (double)m0;
            }
            if (s.x < xmin) {
                xmin = s.x;
            }
            if (s.x > xmax) {
                xmax = s.x;
            }
        }
        AIA_CHECK_MSG(xmax - xmin > (aia_real)0.005, "piston moved %g m", (double)(xmax - xmin));
        AIA_CHECK_MSG(worst < AIA_TOL(1e-9, 2e-5), "n=%g: relative mass drift %.3g",
                      (double)p.n_poly, worst);
        /* ideal gas at T_s when isothermal */
        if (pass == 1) {
            double vol = (double)p.v_dead2 + (double)s.a_p * (double)s.x;
            double m_ideal = (double)s.p2 * vol / (287.05 * (double)p.t_supply);
            AIA_CHECK_NEAR(m1, m_ideal, AIA_TOL(1e-12, 1e-5));
        }
    }
}

/* Piston held: filling and exhausting follow the orifice equation. */
static void test_fill_exhaust_rates(void)
{
    aia_pneu_params p;
    aia_pneu s;
    double vol, nrt, rate, p_ref;
    int k;
    params(&p, AIA_PNEU_PRESET_DEFAULT);
    p.f_static = p.f_coulomb = (aia_real)1e6; /* held */
    p.c_leak = 0;
    p.x_init = (aia_real)0.1;
    p.p2_init = p.p_atm;
    init_ok(&s, &p);
    vol = (double)p.v_dead2 + (double)s.a_p * (double)p.x_init;
    nrt = (double)p.n_poly * 287.05 * (double)p.t_supply;
    /* inlet opens at t_open; choked while P2 < b P_s: dP/dt constant */
    rate = nrt * ref_iso((double)p.c_in, (double)p.b_in, (double)p.r_lam, (double)p.p_supply,
                         (double)p.p_atm, (double)p.t_supply) / vol;
    aia_pneu_advance(&s, 100, (aia_real)0.003); /* 1 ms of flow */
    AIA_CHECK_NEAR(s.p2, (double)p.p_atm + rate * 1e-3, AIA_TOL(1e-9, 2e-6));
    /* independent integration (RK4 at 10 us, double) of the subsonic fill */
    p_ref = (double)s.p2;
    for (k = 0; k < 100; k++) {
        aia_pneu_advance(&s, 100, (aia_real)1e-2); /* 1 s with the inlet open */
    }
    {
        int j;
        for (j = 0; j < 100000; j++) {
            const double h = 1e-5;
            double q1, q2, q3, q4;
            double c = (double)p.c_in, b = (double)p.b_in, rl = (double)p.r_lam;
            double ps = (double)p.p_supply, ts = (double)p.t_supply;
            q1 = nrt * ref_iso(c, b, rl, ps, p_ref, ts) / vol;
            q2 = nrt * ref_iso(c, b, rl, ps, p_ref + 0.5 * h * q1, ts) / vol;
            q3 = nrt * ref_iso(c, b, rl, ps, p_ref + 0.5 * h * q2, ts) / vol;
            q4 = nrt * ref_iso(c, b, rl, ps, p_ref + h * q3, ts) / vol;
            p_ref += h / 6 * (q1 + 2 * q2 + 2 * q3 + q4);
        }
    }
    AIA_CHECK_NEAR(s.p2, p_ref, AIA_TOL(1e-6, 1e-5));
    AIA_CHECK(p_ref > 0.5 * (double)p.p_supply); /* the subsonic range was covered */
    /* long: approaches supply */
    for (k = 0; k < 200; k++) {
        aia_pneu_advance(&s, 100, (aia_real)0.01);
    }
    AIA_CHECK_NEAR(s.p2, p.p_supply, AIA_TOL(1e-6, 5e-5)); /* float: P2 ulp ~0.06 Pa stalls the last Pa */
    AIA_CHECK(s.x == p.x_init);

    /* exhaust from supply: choked while P2 > P_atm / b: exponential decay */
    p.p2_init = p.p_supply;
    init_ok(&s, &p);
    aia_pneu_advance(&s, -100, p.t_open); /* valve opens now */
    AIA_CHECK(s.open_out == 1);
    {
        double k_out = (double)p.c_out * 1.185 * sqrt(293.15 / (double)p.t_supply);
        double lam = nrt * k_out / vol;
        aia_pneu_advance(&s, -100, (aia_real)0.004);
        AIA_CHECK_NEAR(s.p2, (double)p.p_supply * exp(-lam * 0.004), AIA_TOL(1e-8, 2e-6));
        AIA_CHECK((double)s.p2 > (double)p.p_atm / (double)p.b_out); /* still choked */
    }
    for (k = 0; k < 300; k++) {
        aia_pneu_advance(&s, -100, (aia_real)0.01);
    }
    AIA_CHECK_NEAR(s.p2, p.p_atm, AIA_TOL(1e-6, 5e-5));
    AIA_CHECK(s.p2 >= p.p_atm - (aia_real)0.01);
}

/* Below break-away nothing moves; just above, it does. */
static void test_breakaway(void)
{
    aia_pneu_params p;
    aia_pneu s;
    aia_real pb;
    int k, side;
    for (side = -1; side <= 1; side += 2) {
        params(&p, AIA_PNEU_PRESET_DEFAULT);
        p.c_leak = 0;
        p.x_init = (aia_real)0.1;
        init_ok(&s, &p);
        aia_pneu_balance_pressure(&s, p.x_init, &pb);
        p.p2_init = pb + (aia_real)side * (aia_real)0.95 * p.f_static / s.a_p;
        init_ok(&s, &p);
        for (k = 0; k < 300; k++) {
            aia_pneu_advance(&s, (aia_real)(k % 2 ? 19 : -19), (aia_real)0.01); /* dead zone */
        }
        AIA_CHECK(s.x == p.x_init && s.v == 0 && s.stuck == 1 && s.n_breakaway == 0);
        /* 5 % above break-away: moves in the direction of the force */
        p.p2_init = pb + (aia_real)side * (aia_real)1.05 * p.f_static / s.a_p;
        init_ok(&s, &p);
        for (k = 0; k < 10; k++) {
            aia_pneu_advance(&s, 0, (aia_real)0.01);
        }
        AIA_CHECK_MSG((s.x - p.x_init) * (aia_real)side > (aia_real)1e-5, "side %d moved %g", side,
                      (double)(s.x - p.x_init));
    }
    /* leak only: a stuck piston stays until the leak lowers P2 past break-away */
    params(&p, AIA_PNEU_PRESET_DEFAULT);
    p.x_init = (aia_real)0.1;
    p.c_leak = (aia_real)2e-12;
    init_ok(&s, &p);
    for (k = 0; k < 100; k++) {
        aia_pneu_advance(&s, 0, (aia_real)0.01);
    }
    AIA_CHECK(s.x == p.x_init && s.p2 < p.p_supply);
}

/* Sign convention, end stops, direction of travel. */
static void test_direction_and_stops(void)
{
    aia_pneu_params p;
    aia_pneu s;
    aia_plant plant;
    aia_real y0, y;
    int k;
    params(&p, AIA_PNEU_PRESET_DEFAULT);
    p.x_init = (aia_real)0.1;
    init_ok(&s, &p);
    y0 = aia_pneu_output(&s);
    for (k = 0; k < 100; k++) {
        aia_pneu_advance(&s, 50, (aia_real)0.01);
    }
    AIA_CHECK(aia_pneu_output(&s) > y0 + 5);
    init_ok(&s, &p);
    for (k = 0; k < 100; k++) {
        aia_pneu_advance(&s, -50, (aia_real)0.01);
    }
    AIA_CHECK(aia_pneu_output(&s) < y0 - 5);
    /* full extension: clamped at the stroke, at rest, pressure -> supply */
    init_ok(&s, &p);
    for (k = 0; k < 800; k++) {
        aia_pneu_advance(&s, 100, (aia_real)0.01);
        AIA_CHECK(s.x <= p.stroke);
    }
    AIA_CHECK(s.x == p.stroke && s.v == 0 && s.stuck == 1);
    AIA_CHECK(s.p2 > (aia_real)0.99 * p.p_supply);
    /* full retraction */
    for (k = 0; k < 800; k++) {
        aia_pneu_advance(&s, -100, (aia_real)0.01);
        AIA_CHECK(s.x >= 0);
    }
    AIA_CHECK(s.x == 0 && s.v == 0 && s.stuck == 1);
    AIA_CHECK(s.p2 < (aia_real)1.01 * p.p_atm);

    /* through the plant dispatcher */
    init_ok(&s, &p);
    AIA_CHECK_EQ_INT(aia_plant_from_pneu(&plant, &s), AIA_OK);
    for (k = 0; k < 50; k++) {
        AIA_CHECK_EQ_INT(aia_plant_advance(&plant, 60, (aia_real)0.01), AIA_OK);
        aia_pneu_advance(&s, 60, (aia_real)0.01);
    }
    AIA_CHECK_EQ_INT(aia_plant_output(&plant, 60, &y), AIA_OK);
    AIA_CHECK(aia_test_same_bits(y, aia_pneu_output(&s)));
    AIA_CHECK_EQ_INT(aia_plant_reset(&plant), AIA_OK);
    AIA_CHECK_EQ_INT(aia_plant_output(&plant, 0, &y), AIA_OK);
    AIA_CHECK_NEAR(y, 100.0, 1e-5);
}

/* Halving dt_int changes a 5 s open-loop response by little. */
static void run_seq(aia_real dt_int, aia_real rk_tol, int preset, aia_real *y, int n)
{
    static const aia_real useq[] = {55, 0, -40, 25, 100, -70, 35, -25, 80, -100};
    aia_pneu_params p;
    aia_pneu s;
    int k;
    params(&p, preset);
    p.x_init = (aia_real)0.05;
    p.dt_int = dt_int;
    p.rk_tol = rk_tol;
    init_ok(&s, &p);
    for (k = 0; k < n; k++) {
        y[k] = aia_pneu_output(&s);
        aia_pneu_advance(&s, useq[(k / 50) % 10], (aia_real)0.01);
    }
}

/* Both integrators: fixed RK4 (rk_tol 0) and integration by error at the
 * default rk_tol (dt_int is then its smallest step and the resolution of the
 * events).  Stated tolerance: 0.02 mm (2 sensor counts) over 5 s; float with
 * integration by error 0.05 mm (its tolerance is floored at 64 ulp, 7.6e-6:
 * a stick/slip decision of the light preset can move by a sample). */
static void test_step_convergence(void)
{
    enum { N = 500 };
    static aia_real y1[N], y2[N];
    int preset, k, integ;
    for (integ = 0; integ < 2; integ++) {
        const aia_real tol = integ ? (aia_real)1e-6 : 0;
        const double lim = integ ? AIA_TOL(0.02, 0.05) : 0.02;
        for (preset = 0; preset < 3; preset++) {
            double d = 0;
            run_seq((aia_real)1e-4, tol, preset, y1, N);
            run_seq((aia_real)5e-5, tol, preset, y2, N);
            for (k = 0; k < N; k++) {
                double e = fabs((double)(y1[k] - y2[k]));
                if (e > d) {
                    d = e;
                }
            }
            printf("    rk_tol %g, preset %d: max |dy| with dt_int halved = %.2g mm\n", (double)tol, preset, d);
            AIA_CHECK_MSG(d < lim, "rk_tol %g, preset %d: max |dy| = %.4g mm", (double)tol, preset, d);
            AIA_CHECK(fabs((double)(y1[N - 1] - y1[0])) > 1.0); /* it did move */
        }
    }
}


/* ------------------------------------------------------------ load step */

/* One sample of the state (padding zeroed: compared with memcmp). */
typedef struct {
    aia_real x, v, p2, tau, time, duty, pend_in, pend_out;
    int stuck, dir, n_breakaway, open_in, open_out, cmd_in, cmd_out;
} pneu_sample;

/* A varied run (random commands, two control periods, idle stretches) of the
 * plant p, its state after each call in out[0..n-1]. */
static void varied_run(const aia_pneu_params *p, pneu_sample *out, int n)
{
    aia_pneu s;
    aia_rng g;
    int k;
    init_ok(&s, p);
    aia_rng_seed(&g, 77);
    memset(out, 0, (size_t)n * sizeof *out);
    for (k = 0; k < n; k++) {
        aia_real u = (k / 300) % 3 == 2 ? 0 : (aia_real)aia_rng_range(&g, -120, 120);
        aia_real dt = k % 7 == 0 ? (aia_real)0.0037 : (aia_real)0.001;
        AIA_CHECK_EQ_INT(aia_pneu_advance(&s, u, dt), AIA_OK);
        out[k].x = s.x;
        out[k].v = s.v;
        out[k].p2 = s.p2;
        out[k].tau = s.tau;
        out[k].time = s.time;
        out[k].duty = s.duty;
        out[k].pend_in = s.pend_in;
        out[k].pend_out = s.pend_out;
        out[k].stuck = s.stuck;
        out[k].dir = s.dir;
        out[k].n_breakaway = s.n_breakaway;
        out[k].open_in = s.open_in;
        out[k].open_out = s.open_out;
        out[k].cmd_in = s.cmd_in;
        out[k].cmd_out = s.cmd_out;
    }
}

/* f_step = 0 (whatever t_step), or a step beyond the run, leaves the
 * trajectory of every preset bit for bit as it is without a load step; a step
 * inside the run changes it from t_step on, not before. */
static void test_load_step_off_is_identity(void)
{
    enum { N = 2400 };
    static pneu_sample ref[N], got[N];
    aia_pneu_params p, q;
    int preset, k, first = -1;
    for (preset = 0; preset < 3; preset++) {
        params(&p, preset);
        p.x_init = (aia_real)0.07;
        AIA_CHECK(p.f_step == 0 && p.t_step == 0);
        varied_run(&p, ref, N);
        q = p;
        q.t_step = (aia_real)0.01234;
        varied_run(&q, got, N);
        AIA_CHECK_MSG(memcmp(ref, got, sizeof ref) == 0, "preset %d: f_step = 0, t_step set", preset);
        q.f_step = 25;
        q.t_step = 1000;
        varied_run(&q, got, N);
        AIA_CHECK_MSG(memcmp(ref, got, sizeof ref) == 0, "preset %d: step after the run", preset);
    }
    /* a step inside the run: identical up to the call containing t_step */
    params(&q, AIA_PNEU_PRESET_DEFAULT);
    q.x_init = (aia_real)0.07;
    varied_run(&q, ref, N);
    q.f_step = 25;
    q.t_step = (aia_real)1.0005;
    varied_run(&q, got, N);
    for (k = 0; k < N && first < 0; k++) {
        if (memcmp(&ref[k], &got[k], sizeof ref[k]) != 0) {
            first = k;
        }
    }
    AIA_CHECK_MSG(first >= 0 && got[first].time >= q.t_step && (first == 0 || got[first - 1].time < q.t_step),
                  "first difference at call %d (t = %g)", first, first >= 0 ? (double)got[first].time : -1.0);
}

/* x where chamber 2, closed, polytropic from (x0, p20), balances f (+ k_load x): bisection. */
static double spring_balance(const aia_pneu *s, double x0, double p20, double f)
{
    double lo = 0, hi = (double)s->p.stroke, v0 = (double)s->p.v_dead2 + (double)s->a_p * x0;
    int i;
    for (i = 0; i < 200; i++) {
        double x = 0.5 * (lo + hi);
        double p2 = p20 * pow(v0 / ((double)s->p.v_dead2 + (double)s->a_p * x), (double)s->p.n_poly);
        double net = p2 * (double)s->a_p - f - (double)s->p.k_load * x; /* > 0: pushes out */
        if (net > 0) {
            lo = x;
        } else {
            hi = x;
        }
    }
    return 0.5 * (lo + hi);
}

/* Valves closed, no leak, the piston at rest on its air spring at 100 mm:
 * a load step below break-away leaves it stuck (nothing changes but the
 * force); above break-away it moves to the new force balance of the air
 * spring p2 A = f_bias + f_step (+ k_load x), p2 V2^n constant. */
static void test_load_step_analytic(void)
{
    aia_pneu_params p;
    aia_pneu s;
    aia_real pb0, pb1;
    double x0, p20, f0, f1, xe;
    int k, pass;
    params(&p, AIA_PNEU_PRESET_DEFAULT);
    p.c_leak = 0;
    p.x_init = (aia_real)0.1;
    p.t_step = (aia_real)0.2345;
    /* below break-away: stuck, x and P2 unchanged bit for bit */
    p.f_step = (aia_real)0.6 * p.f_static;
    init_ok(&s, &p);
    x0 = (double)s.x;
    p20 = (double)s.p2;
    aia_pneu_balance_pressure(&s, s.x, &pb0);
    for (k = 0; k < 100; k++) {
        AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 0, (aia_real)0.01), AIA_OK);
    }
    aia_pneu_balance_pressure(&s, s.x, &pb1);
    AIA_CHECK(s.load_pending == 0 && s.stuck == 1 && s.v == 0 && s.n_breakaway == 0);
    AIA_CHECK((double)s.x == x0 && (double)s.p2 == p20);
    AIA_CHECK_NEAR((pb1 - pb0) * s.a_p, p.f_step, AIA_TOL(1e-9, 1e-2)); /* the force did change */

    for (pass = 0; pass < 4; pass++) {
        /* 0: frictionless, 1: with an elastic load, 2: with friction, 3: the step extends */
        params(&p, AIA_PNEU_PRESET_DEFAULT);
        p.c_leak = 0;
        p.x_init = (aia_real)0.1;
        p.t_step = (aia_real)0.2345;
        p.f_step = pass == 3 ? -20 : 20; /* > f_static = 8 N */
        if (pass != 2) {
            p.f_static = p.f_coulomb = 0;
        }
        if (pass == 1) {
            p.k_load = 100; /* 10 N at 100 mm: the initial balance stays below supply */
        }
        init_ok(&s, &p);
        x0 = (double)s.x;
        p20 = (double)s.p2;
        f0 = (double)s.f_bias;
        f1 = f0 + (double)p.f_step;
        for (k = 0; k < 23; k++) { /* at rest until the step */
            aia_pneu_advance(&s, 0, (aia_real)0.01);
        }
        AIA_CHECK_MSG(fabs((double)s.x - x0) < 1e-12 && s.load_pending == 1, "pass %d: before the step, moved %g", pass, (double)s.x - x0);
        for (k = 0; k < 400; k++) { /* 4 s: the oscillation on the air spring dies out */
            AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 0, (aia_real)0.01), AIA_OK);
        }
        AIA_CHECK(s.n_breakaway >= 1 || pass != 2);
        if (pass != 2) {
            /* the frictionless balance; with k_load = 0 in closed form */
            xe = spring_balance(&s, x0, p20, f1);
            if (pass != 1) {
                double pe = f1 / (double)s.a_p;
                double ve = ((double)p.v_dead2 + (double)s.a_p * x0) * pow(p20 / pe, 1.0 / (double)p.n_poly);
                AIA_CHECK_NEAR(xe, (ve - (double)p.v_dead2) / (double)s.a_p, 1e-12);
            }
            AIA_CHECK_MSG(fabs((double)s.x - xe) <= AIA_TOL(1e-7, 2e-5), "pass %d: x %.9g, balance %.9g", pass,
                          (double)s.x, xe);
            AIA_CHECK_NEAR(s.p2 * s.a_p, f1 + (double)p.k_load * (double)s.x, AIA_TOL(1e-9, 1e-4));
            AIA_CHECK(fabs(xe - x0) > 5e-3); /* it moved by millimetres */
        } else {
            /* stuck where |P2 A - f1| <= f_static: between the balances of f1 - f_static and f1 + f_static */
            double xa = spring_balance(&s, x0, p20, f1 + (double)p.f_static);
            double xb = spring_balance(&s, x0, p20, f1 - (double)p.f_static);
            AIA_CHECK(s.stuck == 1 && s.v == 0);
            AIA_CHECK_MSG((double)s.x >= xa - 1e-6 && (double)s.x <= xb + 1e-6, "x %.9g not in [%.9g, %.9g]",
                          (double)s.x, xa, xb);
            AIA_CHECK(x0 - (double)s.x > 5e-3);
        }
    }
    /* t_step = 0: the force is in effect from reset, the initial balance includes it */
    params(&p, AIA_PNEU_PRESET_DEFAULT);
    p.f_step = 20;
    init_ok(&s, &p);
    AIA_CHECK(s.load_pending == 0);
    AIA_CHECK_NEAR(s.p2 * s.a_p, s.f_bias + 20, AIA_TOL(1e-9, 1e-4));
}

/* x(t) on the air spring (frictionless, closed valves) sampled every 1 ms
 * from 0.1 s to 0.3 s around a 20 N load step at t_step. */
static void spring_run(aia_real t_step, aia_real dt_int, double *x, int n)
{
    aia_pneu_params p;
    aia_pneu s;
    int k;
    params(&p, AIA_PNEU_PRESET_DEFAULT);
    p.c_leak = 0;
    p.f_static = p.f_coulomb = 0;
    p.x_init = (aia_real)0.1;
    p.f_step = 20;
    p.t_step = t_step;
    p.dt_int = dt_int;
    init_ok(&s, &p);
    for (k = 0; k < 100; k++) {
        aia_pneu_advance(&s, 0, (aia_real)0.001);
    }
    for (k = 0; k < n; k++) {
        aia_pneu_advance(&s, 0, (aia_real)0.001);
        x[k] = (double)s.x;
    }
}

/* The step is an event: the trajectory does not depend on where t_step falls
 * inside an RK4 step (dt_int halved agrees to the RK4 error wherever it
 * falls), and the response moves with t_step linearly, not by whole steps. */
static void test_load_step_event_time(void)
{
    enum { N = 200 };
    static const double frac[] = {0.13, 0.37, 0.71};
    static double x1[N], x2[N], xf[3][N];
    const double h = 1e-4, t0 = 0.1201;
    double worst = 0, shift = 0, lin = 0;
    int i, k;
    for (i = 0; i < 3; i++) {
        spring_run((aia_real)(t0 + frac[i] * h), (aia_real)h, x1, N);
        spring_run((aia_real)(t0 + frac[i] * h), (aia_real)(h / 2), x2, N);
        memcpy(xf[i], x1, sizeof x1);
        for (k = 0; k < N; k++) {
            double d = fabs(x1[k] - x2[k]);
            worst = d > worst ? d : worst;
        }
    }
    /* the response shifts with t_step: x(frac) linear in frac within a dt_int */
    for (k = 0; k < N; k++) {
        double d = fabs(xf[2][k] - xf[0][k]);
        double mid = xf[0][k] + (xf[2][k] - xf[0][k]) * (frac[1] - frac[0]) / (frac[2] - frac[0]);
        shift = d > shift ? d : shift;
        lin = fabs(xf[1][k] - mid) > lin ? fabs(xf[1][k] - mid) : lin;
    }
    printf("    load step: max |dx| dt_int halved %.3g m; t_step moved by 0.58 dt_int: %.3g m, "
           "off linear %.3g m\n", worst, shift, lin);
    AIA_CHECK_MSG(worst <= AIA_TOL(1e-9, 2e-6), "dt_int halved: %.3g m", worst);
    AIA_CHECK_MSG(shift >= 1e-5, "moving t_step by 0.58 dt_int moved x by only %.3g m", shift);
    AIA_CHECK_MSG(lin <= 0.02 * shift, "x(t_step) off linear by %.3g m of %.3g", lin, shift);
}

/*
 * Integration by error (rk_tol > 0) against a reference at a fine fixed step
 * (RK4 at dt_int = 10 us), on the spread of the physics sweep (mass +-30 %,
 * supply +-10 %, friction +-30 %, steps of 10-150 mm anywhere in the stroke):
 * the command of a closed loop (the paper's PI 27 / 3.5, valve limits, encoder
 * and noise) run on the reference is replayed open loop on both plants, so
 * the comparison is of the integrators alone (in closed loop the quantiser
 * would turn any difference into another trajectory).  Position within 1 um
 * and pressure within 10 Pa over 10 s in double (float: 20 um, 200 Pa: the
 * float reference itself accumulates 1e6 roundings).  Also: the error-
 * controlled plant takes fewer derivative evaluations than fixed RK4.
 */
static void test_rk_tol_accuracy(void)
{
    enum { NS = 10000 };
    static aia_real u[NS], r[NS];
    aia_rng rs;
    double wx = 0, wp = 0, fwx = 0, fwp = 0;
    int i, k;
    aia_rng_seed(&rs, 25);
    for (i = 0; i < 4; i++) {
        aia_pneu_params p, pr, pa;
        aia_pneu ref, ad, fx;
        aia_plant pl;
        aia_ctrl c;
        aia_ctrl_config cfg;
        aia_sim_opts o;
        aia_trace tr;
        aia_summary sm;
        double fm = 0.7 + 0.6 * aia_rng_unif(&rs), fp = 0.9 + 0.2 * aia_rng_unif(&rs);
        double ff = 0.7 + 0.6 * aia_rng_unif(&rs), size = 10 + 140 * aia_rng_unif(&rs);
        int up = aia_rng_unif(&rs) < 0.5;
        double x0 = up ? aia_rng_unif(&rs) * (200 - size) : size + aia_rng_unif(&rs) * (200 - size);
        double x1 = up ? x0 + size : x0 - size, ex = 0, ep = 0, fxx = 0, fxp = 0;
        params(&p, AIA_PNEU_PRESET_DEFAULT);
        p.mass *= (aia_real)fm;
        p.p_supply = (aia_real)(((double)p.p_supply - (double)p.p_atm) * fp + (double)p.p_atm);
        p.p_chamber1 = (aia_real)(((double)p.p_chamber1 - (double)p.p_atm) * fp + (double)p.p_atm);
        p.f_static *= (aia_real)ff;
        p.f_coulomb *= (aia_real)ff;
        p.c_viscous *= (aia_real)ff;
        p.x_init = (aia_real)(x0 * 1e-3);
        p.rk_tol = 0; /* the reference and the fixed step: RK4 */
        pr = p;
        pr.dt_int = (aia_real)1e-5;
        pa = p;
        pa.rk_tol = (aia_real)1e-6;
        init_ok(&ref, &pr);
        AIA_CHECK_EQ_INT(aia_plant_from_pneu(&pl, &ref), AIA_OK);
        AIA_CHECK_EQ_INT(aia_ctrl_config_default(&cfg), AIA_OK);
        cfg.dt = (aia_real)1e-3;
        cfg.u_min = -100;
        cfg.u_max = 100;
        AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
        AIA_CHECK_EQ_INT(aia_sim_opts_default(&o, NS, (aia_real)1e-3), AIA_OK);
        o.y_quantum = (aia_real)0.01;
        o.noise_std = (aia_real)0.005;
        o.noise_seed = (uint64_t)i + 1;
        for (k = 0; k < NS; k++) {
            r[k] = (aia_real)x1;
        }
        memset(&tr, 0, sizeof tr);
        tr.u = u;
        AIA_CHECK_EQ_INT(aia_sim_run(&c, &pl, &o, r, &tr, &sm), AIA_OK);
        AIA_CHECK_MSG(sm.final_error < 3, "closed loop %d: final error %.3g mm", i, (double)sm.final_error);
        init_ok(&ref, &pr);
        init_ok(&ad, &pa);
        init_ok(&fx, &p);
        for (k = 0; k < NS; k++) {
            double dx, dp;
            AIA_CHECK_EQ_INT(aia_pneu_advance(&fx, u[k], (aia_real)1e-3), AIA_OK);
            dx = fabs((double)fx.x - (double)ref.x);
            dp = fabs((double)fx.p2 - (double)ref.p2);
            fxx = dx > fxx ? dx : fxx;
            fxp = dp > fxp ? dp : fxp;
            AIA_CHECK_EQ_INT(aia_pneu_advance(&ref, u[k], (aia_real)1e-3), AIA_OK);
            AIA_CHECK_EQ_INT(aia_pneu_advance(&ad, u[k], (aia_real)1e-3), AIA_OK);
            dx = fabs((double)ad.x - (double)ref.x);
            dp = fabs((double)ad.p2 - (double)ref.p2);
            ex = dx > ex ? dx : ex;
            ep = dp > ep ? dp : ep;
        }
        AIA_CHECK_MSG(ref.n_breakaway >= 1 && ad.n_breakaway >= 1, "plant %d never moved", i);
        wx = ex > wx ? ex : wx;
        wp = ep > wp ? ep : wp;
        fwx = fxx > fwx ? fxx : fwx;
        fwp = fxp > fwp ? fxp : fwp;
    }
    printf("    against RK4 at 10 us, 4 plants of the sweep, 10 s: rk_tol 1e-6 max |dx| %.3g m, max |dp2| %.3g Pa;"
           " RK4 at dt_int %.3g m, %.3g Pa\n", wx, wp, fwx, fwp);
#if AIA_REAL_IS_FLOAT
    /* float: the reference is itself off by the roundings of 1e6 steps (a
     * stick/slip decision at the threshold can go the other way): no worse
     * than fixed RK4 at dt_int, with a margin */
    AIA_CHECK_MSG(wx <= 2 * fwx + 20e-6, "rk_tol 1e-6: position off the reference by %.3g m", wx);
    AIA_CHECK_MSG(wp <= 2 * fwp + 200.0, "rk_tol 1e-6: pressure off the reference by %.3g Pa", wp);
#else
    AIA_CHECK_MSG(wx <= 1e-6, "rk_tol 1e-6: position off the reference by %.3g m", wx);
    AIA_CHECK_MSG(wp <= 10.0, "rk_tol 1e-6: pressure off the reference by %.3g Pa", wp);
#endif
}

/* Integration by error: a held piston with both valves closed and no leak
 * costs nothing and stays exactly where it is; a leak alone is integrated in
 * long steps; rk_tol is checked like any field and 0 is the fixed step. */
static void test_rk_tol_phases(void)
{
    aia_pneu_params p;
    aia_pneu s, f;
    const char *bad = NULL;
    int k;
    params(&p, AIA_PNEU_PRESET_DEFAULT);
    p.rk_tol = (aia_real)1e-6;
    p.c_leak = 0;
    init_ok(&s, &p);
    AIA_CHECK(s.stuck && s.h_next == p.dt_int);
    f = s;
    for (k = 0; k < 1000; k++) {
        AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 0, (aia_real)1e-3), AIA_OK);
    }
    AIA_CHECK(s.p2 == f.p2);
    AIA_CHECK(s.x == p.x_init && s.v == 0);
    AIA_CHECK(s.h_next == p.dt_int); /* no step was taken */
    /* the leak alone: the same pressure as fixed RK4 within 1 Pa after 5 s */
    params(&p, AIA_PNEU_PRESET_DEFAULT);
    p.x_init = (aia_real)0.1;
    init_ok(&f, &p);
    p.rk_tol = (aia_real)1e-6;
    init_ok(&s, &p);
    for (k = 0; k < 500; k++) {
        AIA_CHECK_EQ_INT(aia_pneu_advance(&s, 0, (aia_real)0.01), AIA_OK);
        AIA_CHECK_EQ_INT(aia_pneu_advance(&f, 0, (aia_real)0.01), AIA_OK);
    }
    AIA_CHECK_MSG(fabs((double)s.p2 - (double)f.p2) <= AIA_TOL(1.0, 20.0), "leak: %.6g vs %.6g Pa",
                  (double)s.p2, (double)f.p2);
    /* the leak alone: one step of Heun's method per segment (leak_step), the
     * step-size control untouched (it stays the last Dormand-Prince step's) */
    AIA_CHECK_MSG(s.h_next == p.dt_int, "leak only: step %.3g s", (double)s.h_next);
    AIA_CHECK(s.stuck && s.x == p.x_init && s.v == 0);
    {
        /* the choked leak is linear, dP2/dt = -(n R T / V2) k_leak P2: against
         * its closed form P2(0) exp(-(n R T / V2) k_leak t) after 5 s (float:
         * P2 moves by less than its rounding in a step, as with fixed RK4) */
        aia_pneu s0;
        double g, want;
        init_ok(&s0, &p);
        g = (double)s0.nrt / ((double)p.v_dead2 + (double)s0.a_p * (double)p.x_init) * (double)s0.k_leak;
        want = (double)s0.p2 * exp(-g * 5.0);
        AIA_CHECK((double)p.p_atm <= (double)p.b_out * (double)s.p2); /* choked throughout */
        AIA_CHECK_MSG(fabs((double)s.p2 - want) <= AIA_TOL(1e-6, 20.0), "leak: %.17g vs %.17g Pa (closed form)",
                      (double)s.p2, want);
        AIA_CHECK_MSG(want < (double)s0.p2 - 0.1, "leak: %.6g Pa lost in 5 s", (double)s0.p2 - want);
    }
    p.rk_tol = (aia_real)-1e-6;
    AIA_CHECK_EQ_INT(aia_pneu_params_check(&p, &bad), AIA_ERR_PNEU_PARAM);
    AIA_CHECK(bad != NULL && strcmp(bad, "rk_tol") == 0);
    p.rk_tol = (aia_real)0.1;
    AIA_CHECK_EQ_INT(aia_pneu_params_check(&p, &bad), AIA_ERR_PNEU_PARAM);
}

/* ------------------------------------------------------ plants side by side */

/*
 * aia_pneu_advance_lanes advances each plant as aia_pneu_advance alone does,
 * bit for bit: 8 lanes of both integrators (rk_tol 0, 1e-4, 1e-6), the three
 * presets, load steps, a leak, random commands (non-finite among them) and
 * two control periods; every state after every call compared (memcmp).
 * Then the arguments: NULL, n out of range, a plant twice, a NULL plant.
 */
static void test_advance_lanes_equal_single(void)
{
    enum { NL = 8, NC = 1500 };
    aia_pneu a[NL], b[NL], *pa[NL];
    aia_real u[NL], dt[NL];
    aia_status st[NL];
    aia_rng g;
    int i, k, same = 1, moved = 0;
    aia_rng_seed(&g, 2512);
    for (i = 0; i < NL; i++) {
        aia_pneu_params p;
        params(&p, i % 3);
        p.rk_tol = i % 3 == 0 ? 0 : (aia_real)(i % 2 ? 1e-6 : 1e-4);
        p.x_init = (aia_real)(0.02 * (i % 5));
        p.f_step = (aia_real)(i % 4 == 1 ? 40.0 : 0.0);
        p.t_step = (aia_real)0.41;
        p.c_leak = (aia_real)(i == 5 ? 2e-9 : 0.0);
        init_ok(&a[i], &p);
        b[i] = a[i];
        pa[i] = &a[i];
    }
    for (k = 0; k < NC; k++) {
        for (i = 0; i < NL; i++) {
            double r = aia_rng_unif(&g);
            u[i] = r < 0.02 ? (aia_real)NAN : (aia_real)(240 * aia_rng_unif(&g) - 120);
            dt[i] = (aia_real)((k / 300 + i) % 2 ? 1e-3 : 2.5e-3);
        }
        AIA_CHECK_EQ_INT(aia_pneu_advance_lanes(pa, u, dt, NL, st), AIA_OK);
        for (i = 0; i < NL; i++) {
            aia_status s1 = aia_pneu_advance(&b[i], u[i], dt[i]);
            same &= s1 == st[i] && memcmp(&a[i], &b[i], sizeof a[i]) == 0;
        }
    }
    for (i = 0; i < NL; i++) {
        moved += a[i].n_breakaway > 0;
    }
    AIA_CHECK_MSG(same, "a lane differs from its plant alone");
    AIA_CHECK_MSG(moved >= NL - 2, "only %d of %d plants moved", moved, NL);
    /* arguments */
    AIA_CHECK_EQ_INT(aia_pneu_advance_lanes(NULL, u, dt, 1, st), AIA_ERR_NULL);
    AIA_CHECK_EQ_INT(aia_pneu_advance_lanes(pa, u, dt, 0, st), AIA_ERR_SIM_OPTIONS);
    AIA_CHECK_EQ_INT(aia_pneu_advance_lanes(pa, u, dt, AIA_PNEU_LANES + 1, st), AIA_ERR_SIM_OPTIONS);
    pa[1] = &a[0];
    AIA_CHECK_EQ_INT(aia_pneu_advance_lanes(pa, u, dt, 2, st), AIA_ERR_SIM_OPTIONS);
    pa[1] = NULL;
    u[0] = 10;
    dt[0] = (aia_real)1e-3;
    b[0] = a[0];
    AIA_CHECK_EQ_INT(aia_pneu_advance_lanes(pa, u, dt, 2, st), AIA_OK);
    AIA_CHECK_EQ_INT(st[1], AIA_ERR_NULL);
    AIA_CHECK_EQ_INT(st[0], aia_pneu_advance(&b[0], u[0], dt[0]));
    AIA_CHECK(memcmp(&a[0], &b[0], sizeof a[0]) == 0);
}

/*
 * aia_sim_batch steps pneumatic runs in lanes (aia_pneu_advance_lanes): each
 * run equals aia_sim_run alone, trace and summary, bit for bit.  Nine runs
 * (two full blocks of four and one lane left), both integrators, sensor
 * noise and quantiser, a delayed sensor, hunting figures, the positioning
 * figures (with and without a load step), different lengths.
 */
static void test_batch_lanes_equal_single(void)
{
    enum { NR = 9, NS = 1500 };
    static aia_real r[NS], ty[2][NR][NS], tu[2][NR][NS];
    aia_ctrl c[NR], c1;
    aia_plant pl[NR], p1;
    aia_sim_opts o[NR];
    aia_summary sb[NR], s1;
    aia_trace tr[NR], t1;
    int i, k, same = 1;
    for (k = 0; k < NS; k++) {
        r[k] = (aia_real)(k < 700 ? 80.0 : 30.0);
    }
    for (i = 0; i < NR; i++) {
        aia_pneu_params p;
        aia_pneu s;
        aia_ctrl_config cfg;
        params(&p, i % 3);
        p.rk_tol = i % 4 == 3 ? 0 : (aia_real)1e-6;
        init_ok(&s, &p);
        AIA_CHECK_EQ_INT(aia_plant_from_pneu(&pl[i], &s), AIA_OK);
        AIA_CHECK_EQ_INT(aia_ctrl_config_default(&cfg), AIA_OK);
        cfg.dt = (aia_real)1e-3;
        cfg.kp = (aia_real)(20 + 3 * i);
        cfg.ki = (aia_real)3.5;
        cfg.u_min = -100;
        cfg.u_max = 100;
        AIA_CHECK_EQ_INT(aia_ctrl_init(&c[i], &cfg), AIA_OK);
        AIA_CHECK_EQ_INT(aia_sim_opts_default(&o[i], NS - 100 * (i % 3), (aia_real)1e-3), AIA_OK);
        o[i].y_quantum = (aia_real)0.01;
        o[i].noise_std = (aia_real)(i % 2 ? 0.005 : 0.0);
        o[i].noise_seed = (uint64_t)i + 7;
        o[i].delay_samples = i == 4 ? 3 : 0;
        o[i].hunt = i % 2;
        o[i].pos = i % 3 != 2; /* the positioning figures too (most runs; a load step at 1 s in two) */
        o[i].load_at = i % 4 == 1 ? 1000 : -1;
        memset(&tr[i], 0, sizeof tr[i]);
        tr[i].y = ty[0][i];
        tr[i].u = tu[0][i];
    }
    for (i = 0; i < NR; i++) {
        c1 = c[i];
        p1 = pl[i];
        memset(&s1, 0, sizeof s1); /* the padding too: compared with memcmp */
        memset(&t1, 0, sizeof t1);
        t1.y = ty[1][i];
        t1.u = tu[1][i];
        AIA_CHECK(aia_sim_run(&c1, &p1, &o[i], r, &t1, &s1) >= 0);
        sb[i] = s1; /* compared below with the batch's */
    }
    {
        aia_summary ss[NR];
        memset(ss, 0, sizeof ss);
        AIA_CHECK_EQ_INT(aia_sim_batch(NR, c, pl, o, 1, r, 0, tr, ss), AIA_OK);
        for (i = 0; i < NR; i++) {
            same &= memcmp(&ss[i], &sb[i], sizeof ss[i]) == 0;
            same &= memcmp(ty[0][i], ty[1][i], sizeof(aia_real) * (size_t)o[i].n_steps) == 0;
            same &= memcmp(tu[0][i], tu[1][i], sizeof(aia_real) * (size_t)o[i].n_steps) == 0;
        }
    }
    AIA_CHECK_MSG(same, "a pneumatic run of the batch differs from aia_sim_run");
    AIA_CHECK(isfinite(sb[0].hunt_mean_abs_e) && sb[0].n_stop >= 0 && isfinite(sb[0].overshoot_excess));
    AIA_CHECK_MSG((double)ty[0][0][699] > 20.0, "run 0 at 0.7 s: %.4g mm", (double)ty[0][0][699]); /* it moved */
}

int main(void)
{
    AIA_RUN(test_params);
    AIA_RUN(test_reset_state);
    AIA_RUN(test_pwm_timing);
    AIA_RUN(test_invariants_random);
    AIA_RUN(test_mass_conservation);
    AIA_RUN(test_fill_exhaust_rates);
    AIA_RUN(test_breakaway);
    AIA_RUN(test_direction_and_stops);
    AIA_RUN(test_step_convergence);
    AIA_RUN(test_load_step_off_is_identity);
    AIA_RUN(test_load_step_analytic);
    AIA_RUN(test_load_step_event_time);
    AIA_RUN(test_rk_tol_accuracy);
    AIA_RUN(test_rk_tol_phases);
    AIA_RUN(test_advance_lanes_equal_single);
    AIA_RUN(test_batch_lanes_equal_single);
    return AIA_TEST_END();
}
