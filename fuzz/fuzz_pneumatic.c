/*
 * libFuzzer target: the pneumatic plant.  A preset with some fields
 * replaced (scaled over 2^+-16 or set to NaN, +-Inf, huge, tiny, denormal
 * values; the load step f_step / t_step, 0 in every preset, often set to a
 * moderate force inside the run; the integration by error, rk_tol, often
 * set over 1e-12 .. 1e-2), then a stream of (u, dt) calls.  Promises
 * checked:
 *  - aia_pneu_init accepts exactly what aia_pneu_params_check accepts, which
 *    names a field on refusal;
 *  - aia_pneu_check_dt refuses exactly a non-finite or non-positive dt
 *    (AIA_ERR_DT) and dt > AIA_PNEU_MAX_STEPS dt_int (AIA_ERR_PNEU_STEPS),
 *    and aia_pneu_advance then returns that status with the state unchanged;
 *  - on an accepted plant and dt every advance returns (the bounded loops:
 *    the internal bounds are never reached) with AIA_OK, or
 *    AIA_WARN_NONFINITE_INPUT exactly for a non-finite u; never
 *    AIA_ERR_PNEU_DIVERGED (the parameter check keeps RK4 stable), and the
 *    state stays finite with 0 <= x <= stroke;
 *  - aia_pneu_advance_lanes gives each plant the state and status
 *    aia_pneu_advance gives it alone (the plant beside one with the other
 *    integrator, rk_tol 0 or 1e-6);
 *  - in closed loop (one input of four), every run of an aia_sim_batch of
 *    NB_RUNS pneumatic runs (the pneumatic lanes of the batch kernel: both
 *    integrators, PI gains, references, sensor noise and the positioning
 *    figures varied per run) is what aia_sim_run gives it alone: status,
 *    summary and final plant state, bit for bit.
 * The work of one input is bounded (about 500 RK4 steps) so that the
 * fuzzer stays fast; calls that would take more are only checked by
 * aia_pneu_check_dt.
 */
#include "fuzz_common.h"

#define WORK_BUDGET 500.0
#if AIA_REAL_IS_FLOAT
#define FZ_EPS FLT_EPSILON
#else
#define FZ_EPS DBL_EPSILON
#endif

#define NB_RUNS 5
#define NB_STEPS 32

static int same_summary(const aia_summary *a, const aia_summary *b)
{
    const aia_real *x = &a->iae, *y = &b->iae;
    int i;
    for (i = 0; i < 13; i++) { /* iae .. final_kd */
        if (!fz_same(x[i], y[i])) {
            return 0;
        }
    }
    return a->n_faults == b->n_faults && a->diverged_at == b->diverged_at && fz_same(a->hunt_pp, b->hunt_pp) &&
           fz_same(a->hunt_mean_abs_e, b->hunt_mean_abs_e) && fz_same(a->max_kp, b->max_kp) &&
           a->n_reversals == b->n_reversals && fz_same(a->overshoot_abs, b->overshoot_abs) &&
           fz_same(a->overshoot_excess, b->overshoot_excess) && fz_same(a->settling_time_w, b->settling_time_w) &&
           fz_same(a->t_arrive, b->t_arrive) && fz_same(a->load_err, b->load_err) &&
           fz_same(a->load_recovery, b->load_recovery) && a->n_valve_reversals == b->n_valve_reversals &&
           a->n_stop == b->n_stop;
}

static int same_state(const aia_pneu *a, const aia_pneu *b)
{
    return fz_same(a->x, b->x) && fz_same(a->v, b->v) && fz_same(a->p2, b->p2) &&
           fz_same(a->tau, b->tau) && fz_same(a->time, b->time) && fz_same(a->duty, b->duty) &&
           fz_same(a->pend_in, b->pend_in) && fz_same(a->pend_out, b->pend_out) &&
           a->stuck == b->stuck && a->dir == b->dir && a->need_latch == b->need_latch &&
           a->cmd_in == b->cmd_in && a->cmd_out == b->cmd_out && a->open_in == b->open_in &&
           a->open_out == b->open_out && a->n_breakaway == b->n_breakaway &&
           fz_same(a->f_bias_now, b->f_bias_now) && a->load_pending == b->load_pending &&
           fz_same(a->h_next, b->h_next);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_in in = {data, size};
    aia_pneu_params p, p3;
    aia_pneu s, before, s2, s3, s4, *lp[2];
    aia_real lu[2], ld[2];
    aia_status ls[2];
    aia_real *f = &p.p_supply;
    const char *bad = NULL;
    aia_status st, pre;
    double work = 0;
    int i, n_over, k;

    st = aia_pneu_params_preset(&p, fz_int(&in, 0, 3));
    if (st != AIA_OK) {
        FZ_PROMISE(st == AIA_ERR_PNEU_PARAM);
        return 0;
    }
    n_over = fz_int(&in, 0, 6);
    for (i = 0; i < n_over; i++) {
        const int field = fz_int(&in, 0, AIA_PNEU_N_PARAMS - 1);
        const unsigned how = fz_u8(&in);
        if (how < 160) {
            f[field] = (aia_real)ldexp((double)f[field], (int)(how % 33u) - 16);
        } else if (how < 200) {
            f[field] = (aia_real)((double)f[field] * (1.0 + fz_moderate(&in) / 16.0));
        } else {
            f[field] = fz_wild(&in);
        }
    }
    if (n_over & 1) {
        /* a load step: a moderate force (either sign) at a moderate time, or wild */
        const unsigned how = fz_u8(&in);
        p.f_step = (how & 1u) ? fz_wild(&in) : (aia_real)(fz_moderate(&in) * 4.0);
        p.t_step = (how & 2u) ? fz_wild(&in) : (aia_real)fabs(fz_moderate(&in) / 64.0);
    }
    if (n_over >= 4) {
        /* integration by error: a tolerance over 1e-12 .. 1e-2, or wild */
        const unsigned how = fz_u8(&in);
        p.rk_tol = how < 224 ? (aia_real)ldexp(1e-2, -(int)(how % 34u)) : fz_wild(&in);
    } else if (n_over & 2) {
        p.rk_tol = 0; /* the fixed step (the default integrates by error) */
    }
    st = aia_pneu_params_check(&p, &bad);
    FZ_PROMISE(aia_pneu_init(&s, &p) == st);
    if (st != AIA_OK) {
        const char *name = NULL;
        int known = 0;
        FZ_PROMISE(st == AIA_ERR_PNEU_PARAM && bad != NULL);
        for (i = 0; i < AIA_PNEU_N_PARAMS; i++) {
            aia_pneu_param_name(i, &name);
            known |= strcmp(name, bad) == 0;
        }
        FZ_PROMISE(known);
        return 0;
    }
    /* side by side: s2 follows s through aia_pneu_advance_lanes, beside s3,
     * the same plant with the other integrator (s4: s3 alone) */
    s2 = s;
    p3 = p;
    p3.rk_tol = p.rk_tol > 0 ? 0 : (aia_real)1e-6;
    if (aia_pneu_init(&s3, &p3) != AIA_OK) {
        s3 = s;
    }
    s4 = s3;
    FZ_PROMISE(bad == NULL);
    for (k = 0; k < 16 && in.n > 0; k++) {
        const unsigned sel = fz_u8(&in);
        aia_real u = (sel & 1u) ? fz_wild(&in) : (aia_real)fz_int(&in, -130, 130);
        aia_real dt;
        double cost;
        switch ((sel >> 1) & 7u) {
        case 0: dt = p.t_pwm; break;
        case 1: dt = p.t_pwm * (aia_real)fz_int(&in, 1, 8); break;
        case 2: dt = p.dt_int * (aia_real)fz_int(&in, 1, 300); break;
        case 3: dt = p.t_pwm * (aia_real)(fz_moderate(&in) / 4.0); break;
        case 4: dt = fz_wild(&in); break;
        case 5: dt = (aia_real)((double)AIA_PNEU_MAX_STEPS * (double)p.dt_int *
                                (1.0 + (double)fz_int(&in, -3, 3) * 1e-7)); break;
        default: dt = (aia_real)(fz_moderate(&in) * 1e-3); break;
        }
        pre = aia_pneu_check_dt(&s, dt);
        if (!(isfinite(dt) && dt > 0)) {
            FZ_PROMISE(pre == AIA_ERR_DT);
        } else if (!((double)dt <= (double)AIA_PNEU_MAX_STEPS * (double)p.dt_int)) {
            FZ_PROMISE(pre == AIA_ERR_PNEU_STEPS);
        } else {
            FZ_PROMISE(pre == AIA_OK);
        }
        before = s;
        if (pre != AIA_OK) {
            FZ_PROMISE(aia_pneu_advance(&s, u, dt) == pre);
            FZ_PROMISE(same_state(&s, &before));
            lp[0] = &s2;
            FZ_PROMISE(aia_pneu_advance_lanes(lp, &u, &dt, 1, ls) == AIA_OK && ls[0] == pre);
            FZ_PROMISE(same_state(&s2, &s));
            continue;
        }
        /* RK4 steps, and event passes (periods) of this call */
        cost = (double)dt / (double)p.dt_int + 4.0 * (double)dt / (double)p.t_pwm;
        if (work + cost > WORK_BUDGET) {
            continue;
        }
        work += cost;
        st = aia_pneu_advance(&s, u, dt);
        FZ_PROMISE(st == (isfinite(u) ? AIA_OK : AIA_WARN_NONFINITE_INPUT));
        lp[0] = &s2;
        lp[1] = &s3;
        lu[0] = u;
        lu[1] = -u;
        ld[0] = ld[1] = dt;
        FZ_PROMISE(aia_pneu_advance_lanes(lp, lu, ld, 2, ls) == AIA_OK);
        FZ_PROMISE(ls[0] == st && same_state(&s2, &s));
        FZ_PROMISE(ls[1] == aia_pneu_advance(&s4, -u, dt) && same_state(&s3, &s4));
        FZ_PROMISE(isfinite(s.x) && isfinite(s.v) && isfinite(s.p2));
        FZ_PROMISE(s.x >= 0 && s.x <= p.stroke);
        FZ_PROMISE(fz_same(s.time, before.time + dt));
        FZ_PROMISE(fz_same(aia_pneu_output(&s), s.x * (aia_real)1000.0));
        /* the load step happened when the clock passed t_step (up to the event
         * tolerance and the rounding of the clock), never with f_step = 0 */
        if (p.f_step == 0) {
            FZ_PROMISE(!s.load_pending && fz_same(s.f_bias_now, s.f_bias));
        } else {
            const double slack = 4.0 * (double)s.tol_t +
                                 2048.0 * FZ_EPS * (fabs((double)p.t_step) + fabs((double)s.time));
            FZ_PROMISE(s.load_pending ? (double)p.t_step > (double)s.time - slack
                                      : (double)p.t_step <= (double)s.time + slack);
            FZ_PROMISE(fz_same(s.f_bias_now, s.load_pending ? s.f_bias : s.f_bias_step));
        }
    }
    FZ_PROMISE(aia_pneu_reset(&s) == AIA_OK);
    FZ_PROMISE(fz_same(s.x, p.x_init) && s.time == 0);

    /* closed loop: a batch of NB_RUNS runs of this plant (odd runs with the
     * other integrator) equals each run alone; the work bounded as above */
    if (in.n > 0 && (fz_u8(&in) & 3u) == 3u) {
        aia_ctrl cb[NB_RUNS], c1;
        aia_plant pb[NB_RUNS], p1;
        aia_pneu q[NB_RUNS];
        aia_sim_opts ob[NB_RUNS];
        aia_summary sb[NB_RUNS], s1;
        aia_status sr[NB_RUNS], want = AIA_OK;
        static aia_real rr[NB_RUNS][NB_STEPS];
        const int pick = fz_int(&in, 0, 3);
        const aia_real dt = pick == 0 ? p.t_pwm : (pick == 1 ? p.t_pwm * (aia_real)0.1
                                                             : (aia_real)(1e-3 * (double)fz_int(&in, 1, 8)));
        const double cost = NB_STEPS * ((double)dt / (double)p.dt_int + 4.0 * (double)dt / (double)p.t_pwm);
        if (!(cost <= 4.0 * WORK_BUDGET) || aia_pneu_check_dt(&s, dt) != AIA_OK) {
            return 0;
        }
        for (i = 0; i < NB_RUNS; i++) {
            aia_ctrl_config cfg;
            const aia_real target = (aia_real)((double)fz_int(&in, 0, 255) / 255.0 * 1000.0 * (double)p.stroke);
            if (aia_pneu_init(&q[i], (i & 1) ? &p3 : &p) != AIA_OK) {
                q[i] = s; /* the other integrator refused this plant */
            }
            FZ_PROMISE(aia_plant_from_pneu(&pb[i], &q[i]) == AIA_OK);
            aia_ctrl_config_default(&cfg);
            cfg.dt = dt;
            cfg.kp = (aia_real)fz_int(&in, 1, 64);
            cfg.ki = (aia_real)(0.25 * fz_int(&in, 0, 32));
            cfg.u_min = -100;
            cfg.u_max = 100;
            if (aia_ctrl_init(&cb[i], &cfg) != AIA_OK) {
                return 0; /* a control period the controller refuses */
            }
            aia_sim_opts_default(&ob[i], NB_STEPS, dt);
            ob[i].noise_std = (aia_real)(0.001 * fz_int(&in, 0, 10));
            ob[i].noise_seed = (uint64_t)i + 1;
            ob[i].y_quantum = (i & 2) ? (aia_real)0.01 : 0;
            ob[i].y_initial = aia_pneu_output(&q[i]);
            ob[i].hunt = i & 1;
            ob[i].pos = i < 3;
            for (k = 0; k < NB_STEPS; k++) {
                rr[i][k] = target;
            }
        }
        for (i = 0; i < NB_RUNS; i++) {
            FZ_PROMISE(aia_plant_from_pneu(&p1, &q[i]) == AIA_OK);
            c1 = cb[i];
            sr[i] = aia_sim_run(&c1, &p1, &ob[i], rr[i], NULL, &s1);
            FZ_PROMISE(sr[i] == AIA_OK || sr[i] == AIA_WARN_DIVERGED);
            if (want == AIA_OK && sr[i] < 0) {
                want = sr[i];
            }
            q[i] = p1.m.pneu; /* the state at the end, and its summary in sb's place */
            memcpy(&sb[i], &s1, sizeof s1);
        }
        {
            aia_summary sm[NB_RUNS];
            FZ_PROMISE(aia_sim_batch(NB_RUNS, cb, pb, ob, 1, &rr[0][0], NB_STEPS, NULL, sm) == want);
            for (i = 0; i < NB_RUNS; i++) {
                FZ_PROMISE(same_summary(&sm[i], &sb[i]));
                FZ_PROMISE(same_state(&pb[i].m.pneu, &q[i]));
            }
        }
    }
    return 0;
}
