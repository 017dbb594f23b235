/*
 * Private: THE controller sample (aiactl/aia_controller.h, steps 1-9), as a
 * statement fragment included by every code path that steps a controller:
 *   - aia_ctrl_step()      (aia_controller.c): fields of an aia_ctrl;
 *   - aia_sim_run()        (aia_sim.c): the state held in local variables;
 *   - the batch kernel     (aia_sim.c): one lane of a structure-of-arrays
 *                          block, inside a loop over lanes that GCC
 *                          vectorises.
 * Being one text, the arithmetic cannot drift between the paths: every run
 * of a batch equals aia_sim_run() which equals aia_ctrl_step() + the plant,
 * bit for bit.  There is no include guard on purpose.
 *
 * The fragment has no loops, calls or stores other than to its locals and
 * the AIA_B_ST fields, and its conditions only choose between values already
 * computed (if (c) x = v; or ?:), so the vectoriser can if-convert all of it
 * into selects, while a scalar build keeps predictable branches (no select
 * latency on the loop-carried chains of the closed loop).  Blocks of work are wrapped in AIA_B_GATE(feature, cond):
 *   - scalar paths define it as (cond): a predictable branch skips work the
 *     configuration does not use (the skipped work is an exact no-op, e.g.
 *     infinite limits, see the header);
 *   - the kernel defines it as a compile-time constant of the kernel variant:
 *     1 if some lane of the block may need the feature (every lane then
 *     computes it and the lane's own cond selects the result), 0 if no lane
 *     does (then cond is false for every lane and the work is skipped).
 * The selects inside a gated block repeat cond, so both readings give the
 * same values.
 *
 * The includer includes aia_internal.h (AIA_KF_*, aia_cosh_inline) and defines:
 *   AIA_B_CF(f)        configuration field f (aia_ctrl_config names)
 *   AIA_B_ST(f)        state field f, an lvalue (aia_ctrl names)
 *   AIA_B_R, AIA_B_Y   this sample's r and y
 *   AIA_B_FIRST        nonzero if no finite sample since init/reset
 *   AIA_B_LIVE         nonzero if the controller is stepped at all (a kernel
 *                      lane whose run has stopped is frozen: nothing changes)
 *   AIA_B_SQRT_EMAX    sqrt(e_max) (AIA_CLIP_SQRT_EMAX)
 *   AIA_B_FINITE(x)    nonzero if x is finite (isfinite(x) or x - x == 0)
 *   AIA_B_COSH(x)      aia_cosh_scalar (scalar paths) or aia_cosh_inline (kernel):
 *                      the same values, see aia_cosh_impl.h
 * and may define (the kernel does, from values computed once per run with
 * the same expressions) the configuration-derived AIA_B_ELIM, AIA_B_DZ,
 * AIA_B_TT and AIA_B_DU below.
 *   AIA_B_GATE(f, c)   see above; f is one of AIA_KF_*
 *   AIA_B_FLAGS_T      unsigned integer type of the flag word
 *   AIA_B_BOOL         integer type of the conditions (int; the kernel uses an
 *                      integer as wide as aia_real, so one vector holds a lane each)
 *   AIA_B_AND, AIA_B_OR  and / or of two conditions without side effects:
 *                      && and || in the scalar paths (short-circuit: less work),
 *                      & and | in the kernel (no branch to if-convert)
 *   AIA_B_COMMIT(c)    scalar: if (c) / kernel: if (1) (stores then select)
 *   AIA_B_SET(f, v)    store v into state field f on commit
 *   AIA_B_COUNT(ok, fault)  statements counting a finite / faulty sample
 *   AIA_B_UOUT         lvalue receiving the output of the sample
 *   AIA_B_FAULT        lvalue receiving 1 on a fault, else 0
 * and may use the locals it declares (b_*) after the fragment only through
 * AIA_B_UOUT / AIA_B_FAULT.
 */

/* configuration-derived values (the defaults compute them per sample) */
#ifndef AIA_B_ELIM /* the clipping limit of ebar */
#define AIA_B_ELIM                                                                       \
    ((AIA_B_CF(clip_rule) == AIA_CLIP_SQRT_EMAX) ? (AIA_B_SQRT_EMAX) : AIA_B_CF(e_max))
#endif
#ifndef AIA_B_DZ /* |e| <= AIA_B_DZ is "(dead-zone > 0) and |e| <= dead-zone" (|e| >= 0) */
#define AIA_B_DZ ((AIA_B_CF(adapt_deadzone) > 0) ? AIA_B_CF(adapt_deadzone) : -INFINITY)
#endif
#ifndef AIA_B_TT /* back-calculation tracking time constant */
#define AIA_B_TT (AIA_B_CF(aw_tt) > 0 ? AIA_B_CF(aw_tt) : AIA_B_CF(dt))
#endif
#ifndef AIA_B_DU /* largest change of the output in one sample */
#define AIA_B_DU (AIA_B_CF(slew_rate) * AIA_B_CF(dt))
#endif

{
    const aia_real b_dt = AIA_B_CF(dt);
    aia_real b_r = (AIA_B_R);
    const aia_real b_y = (AIA_B_Y);
    /* u_{k-1}, I_{k-1} and the gains K_k left by the last sample */
    const aia_real b_uo = AIA_B_ST(u);
    const aia_real b_io = AIA_B_ST(integ);
    const aia_real b_kp = AIA_B_ST(kp);
    const aia_real b_ki = AIA_B_ST(ki);
    const aia_real b_kd = AIA_B_ST(kd);
    const AIA_B_BOOL b_pid = AIA_B_CF(deriv) != AIA_DERIV_NONE;
    const AIA_B_BOOL b_adapt = AIA_B_CF(adapt) != AIA_ADAPT_NONE;
    /* step 4 bounds |K_i I| only with a finite bound and K_i != 0 */
    const AIA_B_BOOL b_ilim = AIA_B_AND(AIA_B_CF(i_term_max) < INFINITY, b_ki != 0);
    /* positioning features (1b, 2b, 5b); the batch kernel never meets them */
    const AIA_B_BOOL b_rlim = AIA_B_CF(r_rate) < INFINITY;
    const AIA_B_BOOL b_bon = AIA_B_CF(band) > 0;
    const AIA_B_BOOL b_dzon = AIA_B_CF(u_dz) > 0;
    AIA_B_BOOL b_inb = 0;
    aia_real b_rf, b_ht = 0;
    aia_real b_e, b_d, b_in, b_p, b_it, b_dterm, b_uu, b_u, b_eta, b_ilm, b_gd;
    aia_real b_kpn, b_kin, b_kdn;
    AIA_B_FLAGS_T b_fl = 0;
    AIA_B_BOOL b_inok, b_ok, b_commit, b_lon;
    aia_land_state b_land;

    /* 1a. usable stroke: the reference clipped to [r_min, r_max]; a non-finite r
     * is left as it is (NaN or +-Inf: the fault of step 1 sees it, which comes
     * first; an infinite target is not a drive to the end of the stroke) */
    if (AIA_B_GATE(AIA_KF_POS, AIA_B_AND(AIA_B_OR(AIA_B_CF(r_min) > -INFINITY, AIA_B_CF(r_max) < INFINITY),
                                         AIA_B_FINITE(b_r)))) {
        if (b_r < AIA_B_CF(r_min)) {
            b_r = AIA_B_CF(r_min);
        } else if (b_r > AIA_B_CF(r_max)) {
            b_r = AIA_B_CF(r_max);
        }
    }
    b_rf = b_r;

    /* 1b. reference rate limit around r'_{k-1} (y_0 on the first sample) */
    if (AIA_B_GATE(AIA_KF_POS, b_rlim)) {
        const aia_real ro = AIA_B_FIRST ? b_y : AIA_B_ST(r_f);
        const aia_real dr = AIA_B_CF(r_rate) * b_dt;
        aia_real rf = b_r;
        if (rf > ro + dr) {
            rf = ro + dr;
        } else if (rf < ro - dr) {
            rf = ro - dr;
        }
        if (b_rlim) {
            b_rf = rf;
        }
    }

    /* 2. error */
    b_e = b_rf - b_y;

    /* 2b. error dead-band with hysteresis: enter at |e| <= band once r' = r,
     * leave at |e| > max(band, band_exit) */
    if (AIA_B_GATE(AIA_KF_POS, b_bon)) {
        const aia_real ae = AIA_FABS(b_e);
        const aia_real bx = AIA_B_CF(band_exit) > AIA_B_CF(band) ? AIA_B_CF(band_exit) : AIA_B_CF(band);
        AIA_B_BOOL near = 0; /* 2b'. short of a target next to a cap by <= cap_band, in its zone */
        AIA_B_BOOL stay, enter;
        if (AIA_B_GATE(AIA_KF_POS, AIA_B_AND(AIA_B_CF(cap_band) > 0, AIA_B_CF(cap_zone) > 0))) {
            const aia_real cz = AIA_B_CF(cap_zone), cb = AIA_B_CF(cap_band);
            const AIA_B_BOOL lo = b_y < AIA_B_CF(r_min) + cz, hi = b_y > AIA_B_CF(r_max) - cz;
            const aia_real etw = lo ? -b_e : b_e; /* > 0: the target lies towards the near end */
            if (AIA_B_AND(AIA_B_AND(cb > 0, cz > 0), AIA_B_AND(AIA_B_OR(lo, hi), AIA_B_AND(etw > 0, etw <= cb)))) {
                near = 1;
            }
        }
        stay = AIA_B_AND(AIA_B_ST(in_band) != 0, AIA_B_OR(ae <= bx, near));
        enter = AIA_B_AND(AIA_B_OR(ae <= AIA_B_CF(band), near), b_rf == b_r);
        /* 2c. hold retry: held with |e| > band for longer than band_retry (not in 2b') */
        if (AIA_B_GATE(AIA_KF_POS, AIA_B_CF(band_retry) > 0)) {
            const aia_real ht = AIA_B_AND(AIA_B_AND(stay, ae > AIA_B_CF(band)), !near) ? AIA_B_ST(hold_t) + b_dt
                                                                                   : (aia_real)0;
            if (AIA_B_CF(band_retry) > 0) {
                b_ht = ht;
                if (ht > AIA_B_CF(band_retry)) {
                    stay = 0;
                    b_ht = 0;
                }
            }
        }
        if (AIA_B_AND(b_bon, AIA_B_OR(stay, enter))) {
            b_inb = 1;
            b_fl |= AIA_FLAG_BAND;
        }
    }

    /* 3. derivative (PID): raw rate, v_0 = 0, backward-Euler filter */
    b_d = 0;
    if (AIA_B_GATE(AIA_KF_PID, b_pid)) {
        const aia_real tau = AIA_B_ST(tau);
        aia_real num = -(b_y - AIA_B_ST(prev_y)), v, df;
        if (AIA_B_CF(deriv) == AIA_DERIV_ERROR) {
            num = b_e - AIA_B_ST(prev_e);
        }
        v = num / b_dt;
        if (AIA_B_FIRST) {
            v = 0;
        }
        df = v;
        if (AIA_B_GATE(AIA_KF_PID, tau > 0)) {
            const aia_real f = (tau * AIA_B_ST(deriv) + b_dt * v) / (tau + b_dt);
            if (tau > 0) {
                df = f;
            }
        }
        if (b_pid) {
            b_d = df;
        }
    }

    /* 4. integral, rectangle rule, optional bound |K_i I_k| <= i_term_max */
    b_in = b_io + b_dt * b_e;
    if (AIA_B_GATE(AIA_KF_POS, b_inb)) {
        if (b_inb) {
            b_in = b_io; /* held in the band */
        }
    }
    b_ilm = 0;
    if (AIA_B_GATE(AIA_KF_ILIM, b_ilim)) {
        const aia_real aki = AIA_FABS(b_ki);
        b_ilm = AIA_B_CF(i_term_max) / (b_ilim ? aki : (aia_real)1);
        if (AIA_B_AND(b_ilim, b_in > b_ilm)) {
            b_in = b_ilm;
            b_fl |= AIA_FLAG_INT_LIMIT;
        } else if (AIA_B_AND(b_ilim, b_in < -b_ilm)) {
            b_in = -b_ilm;
            b_fl |= AIA_FLAG_INT_LIMIT;
        }
    }

    /* 5. unsaturated output (no proportional action in the band) */
    b_p = b_kp * b_e;
    if (AIA_B_GATE(AIA_KF_POS, b_inb)) {
        if (b_inb) {
            b_p = 0;
        }
    }
    /* 5a. gains scheduled on the position: factors 1 + (k_far - 1) s, s = (y - r_min)/(r_max - r_min) in [0, 1] */
    b_gd = 1;
    if (AIA_B_GATE(AIA_KF_POS, AIA_B_OR(AIA_B_CF(kp_far) != 1, AIA_B_CF(kd_far) != 1))) {
        const aia_real span = AIA_B_CF(r_max) - AIA_B_CF(r_min);
        aia_real sp = (b_y - AIA_B_CF(r_min)) / span;
        if (sp > 1) {
            sp = 1;
        } else if (!(sp > 0)) {
            sp = 0;
        }
        if (AIA_B_CF(kp_far) != 1) {
            b_p = b_p * (1 + (AIA_B_CF(kp_far) - 1) * sp);
        }
        if (AIA_B_CF(kd_far) != 1) {
            b_gd = 1 + (AIA_B_CF(kd_far) - 1) * sp;
        }
    }
    b_it = b_ki * b_in;
    b_uu = b_p + b_it;
    b_dterm = 0;
    if (AIA_B_GATE(AIA_KF_PID, b_pid)) {
        const aia_real dt_ = b_kd * b_d * b_gd;
        if (b_pid) {
            b_dterm = dt_;
            b_uu = b_uu + dt_;
        }
    }
    /* 5b. dead-zone compensation: sign(u) u_dz added outside the band; 5c. sign(e) u_ff */
#define AIA_B_DZ_COMP(v)                                                                 \
    do {                                                                                 \
        if (AIA_B_GATE(AIA_KF_POS, b_dzon)) {                                            \
            const aia_real dz_ = AIA_B_CF(u_dz);                                         \
            const aia_real off_ = (v) > 0 ? dz_ : ((v) < 0 ? -dz_ : (aia_real)0);         \
            if (AIA_B_AND(b_dzon, !b_inb)) {                                             \
                (v) = (v) + off_;                                                        \
            }                                                                            \
        }                                                                                \
        if (AIA_B_GATE(AIA_KF_POS, AIA_B_CF(u_ff) > 0)) {                              \
            const aia_real ff_ = AIA_B_CF(u_ff);                                         \
            const aia_real fo_ = b_e > 0 ? ff_ : (b_e < 0 ? -ff_ : (aia_real)0);          \
            if (AIA_B_AND(ff_ > 0, !b_inb)) {                                            \
                (v) = (v) + fo_;                                                         \
            }                                                                            \
        }                                                                                \
    } while (0)
    AIA_B_DZ_COMP(b_uu);
    /* an overflow of u_unsat is a fault (state kept); the PI/PID part must be finite
     * even where the landing law replaces it: its terms (I_k, the error, the
     * derivative) are state (found by fuzz_controller) */
    b_ok = AIA_B_FINITE(b_uu);
    /* 5d. the landing law: it replaces u_unsat (the state machine of the header) */
    b_lon = AIA_B_CF(land_zone) > 0;
    b_land = AIA_B_ST(land);
    if (AIA_B_GATE(AIA_KF_POS, b_lon)) {
        const aia_real tg = b_r, et = tg - b_y;
        const aia_real aet = AIA_FABS(et);
        const aia_real bx = AIA_B_CF(band_exit) > AIA_B_CF(band) ? AIA_B_CF(band_exit) : AIA_B_CF(band);
        const aia_real stay = AIA_B_CF(land_stay);
        const long per_ = (long)(AIA_B_CF(land_pwm) / b_dt + (aia_real)0.5);
        const long per = per_ > 1 ? per_ : 1;
        aia_real lu = 0;
        AIA_B_BOOL at;
        if (AIA_B_FIRST) {
            b_land.v = 0;
            b_land.phase = 0;
        } else {
            const aia_real tv = AIA_B_CF(land_tau_v);
            b_land.v = (tv * b_land.v + (b_y - AIA_B_ST(prev_y))) / (tv + b_dt);
            b_land.phase = b_land.phase + 1 >= per ? 0 : b_land.phase + 1;
        }
        if (AIA_B_OR(AIA_B_FIRST, tg != b_land.tgt)) {
            b_land.tgt = tg;
            b_land.side = b_y > tg ? (aia_real)1 : (aia_real)-1;
            b_land.mode = AIA_LAND_START;
            b_land.first = 1;
            if (AIA_B_FIRST) {
                b_land.dist = 0;
                b_land.t = 0;
            }
        }
        at = b_land.phase == 0;
        if (b_land.mode == AIA_LAND_HOLD) {
            b_land.t = b_land.t + b_dt;
            if (aet > bx) {
                b_land.mode = AIA_LAND_START;
                b_land.dist = b_land.t > AIA_B_CF(land_wait);
            }
        }
        if (b_land.mode == AIA_LAND_START) {
            const aia_real db = b_land.first ? AIA_B_CF(land_back) : (b_land.dist ? (aia_real)0 : AIA_B_CF(land_retry));
            AIA_B_BOOL go = 1;
            b_land.aim = tg;
            if (AIA_B_AND(db > 0, AIA_B_OR(aet < db, (b_y - tg) * b_land.side < 0))) {
                aia_real bk = tg + b_land.side * db;
                const aia_real lo = AIA_B_CF(r_min) + stay, hi = AIA_B_CF(r_max) - stay;
                bk = bk < lo ? lo : bk;
                bk = bk > hi ? hi : bk;
                if (AIA_FABS(bk - tg) >= 2 * stay) {
                    b_land.aim = bk;
                } else if (aet < stay) {
                    go = 0;
                }
            }
            b_land.first = 0;
            if (go) {
                b_land.mode = AIA_LAND_MOVE;
            } else {
                b_land.mode = AIA_LAND_HOLD;
                b_land.t = 0;
                b_land.dist = 0;
            }
        }
        if (b_land.mode == AIA_LAND_MOVE) {
            const aia_real e = b_land.aim - b_y;
            const AIA_B_BOOL up = e > 0;
            const aia_real sg = up ? (aia_real)1 : (aia_real)-1;
            const aia_real w = sg * b_land.v;
            const aia_real tau = up ? AIA_B_CF(land_tau_pos) + AIA_B_CF(land_taux_pos) * (b_y - AIA_B_CF(r_min))
                                    : AIA_B_CF(land_tau_neg) + AIA_B_CF(land_taux_neg) * (b_y - AIA_B_CF(r_min));
            const aia_real o = (w > 0 ? w : (aia_real)0) * tau;
            const aia_real full = up ? AIA_B_CF(u_max) : AIA_B_CF(u_min);
            if (b_land.aim != tg) {
                if (sg * e <= o) {
                    b_land.mode = AIA_LAND_WAIT;
                    b_land.t = 0;
                } else {
                    lu = full;
                }
            } else if (AIA_FABS(e) > AIA_B_CF(land_zone)) {
                lu = full;
            } else {
                const aia_real us = up ? AIA_B_CF(land_u_pos) : AIA_B_CF(land_u_neg);
                lu = sg * us;
                if (at) {
                    const aia_real q = AIA_FABS(e) - o;
                    const aia_real c = up ? AIA_B_CF(land_pulse_pos) : AIA_B_CF(land_pulse_neg);
                    if (q <= c * us) {
                        lu = sg * (q > 0 ? q / c : (aia_real)0);
                        b_land.mode = AIA_LAND_CUT;
                    }
                }
            }
        } else if (b_land.mode == AIA_LAND_CUT) {
            if (at) {
                b_land.mode = AIA_LAND_SETTLE;
                b_land.t = 0;
            } else {
                lu = b_uo;
            }
        } else if (AIA_B_OR(b_land.mode == AIA_LAND_SETTLE, b_land.mode == AIA_LAND_WAIT)) {
            if (AIA_FABS(b_land.v) < AIA_B_CF(land_still)) {
                b_land.t = b_land.t + b_dt;
                if (b_land.t > AIA_B_CF(land_wait)) {
                    if (b_land.mode == AIA_LAND_SETTLE) {
                        b_land.mode = AIA_LAND_HOLD;
                        b_land.dist = 0;
                    } else {
                        b_land.mode = AIA_LAND_MOVE;
                        b_land.aim = tg;
                    }
                    b_land.t = 0;
                }
            } else {
                b_land.t = 0;
            }
        }
        if (b_lon) {
            b_uu = lu;
            /* and so must the landing law's command and its own state */
            b_ok = AIA_B_AND(AIA_B_AND(b_ok, AIA_B_FINITE(lu)),
                             AIA_B_AND(AIA_B_AND(AIA_B_FINITE(b_land.v), AIA_B_FINITE(b_land.aim)),
                                       AIA_B_AND(AIA_B_FINITE(b_land.t), AIA_B_FINITE(b_land.tgt))));
        }
    }

    /* 6. output limits, then slew limit around u_{k-1} (an exact no-op with
     * infinite limits and slew rate) */
    b_u = b_uu;
    if (AIA_B_GATE(AIA_KF_LIMITS, AIA_B_OR(AIA_B_OR(AIA_B_OR(AIA_B_CF(u_min) > -INFINITY,
                                                            AIA_B_CF(u_max) < INFINITY),
                                                    AIA_B_CF(slew_rate) < INFINITY),
                                           AIA_B_CF(cap_zone) > 0))) {
        aia_real umin = AIA_B_CF(u_min), umax = AIA_B_CF(u_max);
        const aia_real du = AIA_B_DU;
        const aia_real sup = b_uo + du, sdn = b_uo - du;
        const AIA_B_BOOL aw = AIA_B_CF(antiwindup);
        AIA_B_BOOL changed, cond;
        /* 6b. braking near the ends of the usable stroke */
        if (AIA_B_GATE(AIA_KF_POS, AIA_B_CF(cap_zone) > 0)) {
            const aia_real cz = AIA_B_CF(cap_zone), cu = AIA_B_CF(cap_u);
            if (AIA_B_AND(AIA_B_AND(cz > 0, b_y < AIA_B_CF(r_min) + cz), AIA_B_AND(umin < -cu, -cu <= umax))) {
                umin = -cu;
            }
            if (AIA_B_AND(AIA_B_AND(cz > 0, b_y > AIA_B_CF(r_max) - cz), AIA_B_AND(umax > cu, cu >= umin))) {
                umax = cu;
            }
        }
        /* with infinite limits and slew rate every comparison is false */
#define AIA_B_LIMIT_OUTPUT(v, fl)                                                        \
    do {                                                                                 \
        if ((v) > umax) {                                                                \
            (v) = umax;                                                                  \
            (fl) |= AIA_FLAG_SAT_HIGH;                                                   \
        } else if ((v) < umin) {                                                         \
            (v) = umin;                                                                  \
            (fl) |= AIA_FLAG_SAT_LOW;                                                    \
        }                                                                                \
        if ((v) > sup) {                                                                 \
            (v) = sup;                                                                   \
            (fl) |= AIA_FLAG_SLEW;                                                       \
        } else if ((v) < sdn) {                                                          \
            (v) = sdn;                                                                   \
            (fl) |= AIA_FLAG_SLEW;                                                       \
        }                                                                                \
    } while (0)
        AIA_B_LIMIT_OUTPUT(b_u, b_fl);

        /* 7. anti-windup, only when step 6 changed the output */
        changed = b_u != b_uu;
        cond = AIA_B_AND(AIA_B_AND(AIA_B_AND(changed, aw == AIA_AW_CONDITIONAL), !b_lon),
                         (b_uu - b_u) * (b_ki * b_e) > 0);
        if (AIA_B_GATE(AIA_KF_LIMITS, cond)) {
            /* conditional integration: undo step 4's integration, redo 5-6 */
            AIA_B_FLAGS_T fl2 = (b_fl & ~(AIA_B_FLAGS_T)(AIA_FLAG_INT_LIMIT | AIA_FLAG_SAT_HIGH |
                                                         AIA_FLAG_SAT_LOW | AIA_FLAG_SLEW)) |
                                AIA_FLAG_INT_HELD;
            aia_real in2 = b_io, it2, uu2, u2;
            if (AIA_B_GATE(AIA_KF_ILIM, b_ilim)) {
                if (AIA_B_AND(b_ilim, in2 > b_ilm)) {
                    in2 = b_ilm;
                    fl2 |= AIA_FLAG_INT_LIMIT;
                } else if (AIA_B_AND(b_ilim, in2 < -b_ilm)) {
                    in2 = -b_ilm;
                    fl2 |= AIA_FLAG_INT_LIMIT;
                }
            }
            it2 = b_ki * in2;
            uu2 = b_p + it2;
            if (AIA_B_GATE(AIA_KF_PID, b_pid)) {
                const aia_real s_ = uu2 + b_dterm;
                if (b_pid) {
                    uu2 = s_;
                }
            }
            AIA_B_DZ_COMP(uu2);
            u2 = uu2;
            AIA_B_LIMIT_OUTPUT(u2, fl2);
            if (cond) {
                /* K_i I_{k-1} can overflow where K_i I_k did not */
                b_ok = AIA_B_AND(b_ok, AIA_B_FINITE(uu2));
                b_in = in2;
                b_it = it2;
                b_uu = uu2;
                b_u = u2;
                b_fl = fl2;
            }
        }
#undef AIA_B_LIMIT_OUTPUT
#undef AIA_B_DZ_COMP
        cond = AIA_B_AND(AIA_B_AND(changed, aw == AIA_AW_BACKCALC), b_ki != 0);
        if (AIA_B_GATE(AIA_KF_BACKCALC, cond)) {
            /* back-calculation with this sample's K_i; u_k is not recomputed,
             * step 8 sees the corrected I_k */
            const aia_real tt = AIA_B_TT;
            const aia_real den = b_ki * tt;
            const aia_real corr = b_in + b_dt * (b_u - b_uu) / (cond ? den : (aia_real)1);
            if (AIA_B_AND(cond, AIA_B_FINITE(corr))) {
                b_in = corr;
            }
        }
    }

    /* 8. adaptation: the gains of the next sample */
    b_eta = 0;
    b_kpn = b_kp;
    b_kin = b_ki;
    b_kdn = b_kd;
    if (AIA_B_GATE(AIA_KF_ADAPT, b_adapt)) {
        const AIA_B_BOOL branch = AIA_B_CF(reading) == AIA_READING_BRANCH;
        const AIA_B_BOOL nl = AIA_B_CF(adapt) == AIA_ADAPT_NONLINEAR;
        const aia_real ae = AIA_FABS(b_e);
        const aia_real leak = AIA_B_CF(leakage);
        aia_real eta = AIA_B_CF(eta), g, yp, yi, kn;
        AIA_B_FLAGS_T fla = 0;
        if (AIA_B_GATE(AIA_KF_NL, nl)) {
            /* eta(e) = cosh(k_n ebar), ebar = e clipped (Eq. 20) */
            const aia_real emax = AIA_B_CF(e_max);
            const aia_real lim = AIA_B_ELIM;
            aia_real eb = b_e, etan;
            if (ae > emax) {
                eb = b_e > 0 ? lim : -lim;
            }
            etan = AIA_B_COSH(AIA_B_CF(k_n) * eb);
            if (nl) {
                eta = etan;
                if (ae > emax) {
                    fla |= AIA_FLAG_ETA_CLIPPED;
                }
            }
        }
        g = eta * b_e;
        if (ae <= AIA_B_DZ) {
            g = 0;
            fla |= AIA_FLAG_DEADZONE;
        }
        if (AIA_B_GATE(AIA_KF_POS, b_inb)) {
            if (b_inb) {
                g = 0; /* no gradient step in the error dead-band */
            }
        }
        yp = branch ? b_p : b_e;
        yi = branch ? b_ki * b_in : b_in; /* == K_i I_k unless back-calculation corrected I_k */
        /* K_{k+1} = K_k + dt (g y - leakage (K_k - K_0)); a non-finite update
         * is rejected; projection onto [K_min, K_max] */
#define AIA_B_ADAPT_GAIN(k, k0, gy, kmin, kmax, out, fl)                                 \
    do {                                                                                 \
        kn = (k) + b_dt * (gy);                                                          \
        if (AIA_B_GATE(AIA_KF_LEAK, leak > 0)) {                                         \
            const aia_real kl = (k) + b_dt * ((gy) - leak * ((k) - (k0)));               \
            if (leak > 0) {                                                              \
                kn = kl;                                                                 \
            }                                                                            \
        }                                                                                \
        if (!AIA_B_FINITE(kn)) {                                                         \
            kn = (k);                                                                    \
            (fl) |= AIA_FLAG_GAIN_OVERFLOW;                                              \
        }                                                                                \
        if (kn > (kmax)) {                                                               \
            kn = (kmax);                                                                 \
            (fl) |= AIA_FLAG_GAIN_BOUND;                                                 \
        } else if (kn < (kmin)) {                                                        \
            kn = (kmin);                                                                 \
            (fl) |= AIA_FLAG_GAIN_BOUND;                                                 \
        }                                                                                \
        (out) = kn;                                                                      \
    } while (0)
        if (AIA_B_GATE(AIA_KF_PID, b_pid)) {
            const aia_real yd = branch ? b_dterm : b_d;
            AIA_B_FLAGS_T fld = 0;
            aia_real kd2;
            AIA_B_ADAPT_GAIN(b_kd, AIA_B_CF(kd), g * yd, AIA_B_CF(kd_min), AIA_B_CF(kd_max), kd2, fld);
            if (b_pid) {
                b_kdn = kd2;
                fla |= fld;
            }
        }
        AIA_B_ADAPT_GAIN(b_kp, AIA_B_CF(kp), g * yp, AIA_B_CF(kp_min), AIA_B_CF(kp_max), b_kpn, fla);
        AIA_B_ADAPT_GAIN(b_ki, AIA_B_CF(ki), g * yi, AIA_B_CF(ki_min), AIA_B_CF(ki_max), b_kin, fla);
#undef AIA_B_ADAPT_GAIN
        if (!b_adapt) {
            b_kpn = b_kp;
            b_kin = b_ki;
            b_kdn = b_kd;
            eta = 0;
            fla = 0;
        }
        b_eta = eta;
        b_fl |= fla;
    }

    /* 1., 9. commit, or fault (output held / u_safe, state kept) */
    /* 1. finite inputs */
    b_inok = AIA_B_AND(AIA_B_FINITE(b_r), AIA_B_FINITE(b_y));
    b_commit = AIA_B_AND(AIA_B_AND(AIA_B_LIVE, b_inok), b_ok);
    AIA_B_COMMIT(b_commit) {
        AIA_B_SET(integ, b_in);
        AIA_B_SET(deriv, b_d);
        AIA_B_SET(e, b_e);
        AIA_B_SET(p_term, b_p);
        AIA_B_SET(i_term, b_it);
        AIA_B_SET(d_term, b_dterm);
        AIA_B_SET(u_unsat, b_uu);
        AIA_B_SET(u, b_u);
        AIA_B_SET(eta, b_eta);
        AIA_B_SET(prev_y, b_y);
        AIA_B_SET(prev_e, b_e);
        if (AIA_B_GATE(AIA_KF_POS, AIA_B_OR(b_rlim, b_bon))) {
            AIA_B_SET(r_f, b_rf);
            AIA_B_SET(in_band, b_inb);
            AIA_B_SET(hold_t, b_ht);
        }
        if (AIA_B_GATE(AIA_KF_POS, b_lon)) {
            AIA_B_SET(land, b_land);
        }
        if (AIA_B_GATE(AIA_KF_ADAPT, b_adapt)) { /* the gains change only if adaptive */
            AIA_B_SET(kp, b_kpn);
            AIA_B_SET(ki, b_kin);
            AIA_B_SET(kd, b_kdn);
        }
    }
    {
        const AIA_B_BOOL b_live = (AIA_B_LIVE) != 0;
        const AIA_B_BOOL b_fault = AIA_B_AND(b_live, !b_commit);
        AIA_B_ST(flags) =
            b_commit ? b_fl
                     : (b_live ? (b_inok ? (AIA_B_FLAGS_T)(AIA_FLAG_FAULT | AIA_FLAG_GAIN_OVERFLOW)
                                         : (AIA_B_FLAGS_T)AIA_FLAG_FAULT)
                               : AIA_B_ST(flags));
        AIA_B_COUNT(b_commit, b_fault);
        AIA_B_UOUT = b_commit ? b_u
                              : ((AIA_B_CF(fault_policy) == AIA_FAULT_SAFE) ? AIA_B_CF(u_safe) : b_uo);
        AIA_B_FAULT = b_fault;
    }
}
