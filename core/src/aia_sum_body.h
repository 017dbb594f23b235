/*
 * Private: the per-sample update of the summary figures (aiactl/aia_sim.h,
 * step 5), a statement fragment shared by aia_sim_run() and the batch
 * kernel, like aia_ctrl_body.h (no include guard).  It only assigns the
 * accumulators through AIA_S(f) under conditions, so the kernel, which maps
 * them to lane-local variables, gets selects.
 *
 * The includer defines:
 *   AIA_S(f)       accumulator lvalue: iae ise itae itse pabs psq (last |e| and
 *                  e^2) os (max deviation) t10 t90 (rise levels crossed, NaN
 *                  until then) py (last y) maxu; wmax wmin wsae (max e, min e,
 *                  sum |e| over the hunting window; -inf, +inf, 0 at first)
 *                  pdu (sign of the last non-zero u step, 0 at first) mkp mki
 *                  mkd (max |gain|)
 *   AIA_S_LIVE     nonzero if this sample counts (a stopped kernel lane: 0)
 *   AIA_S_T        (aia_real)k * dt for sample k
 *   AIA_S_DT       dt
 *   AIA_S_RK, AIA_S_YK, AIA_S_UK  r_k, y_k (true output), u_k
 *   AIA_S_UP       u_{k-1} (the held input; the controller's u before the run)
 *   AIA_S_KR       (aia_real)k
 *   AIA_S_KP, AIA_S_KI, AIA_S_KD  the gains after the step
 *   AIA_S_SAT      nonzero if the step's flags have SAT_HIGH or SAT_LOW
 *   AIA_S_C(f)     run constants (aia_run_consts): band, and srf s10 s90, the
 *                  final value and the 10 % / 90 % levels multiplied by sgn,
 *                  w0 (aia_real)win_start
 *   AIA_S_HDT      (aia_real)0.5 * dt
 *   AIA_S_OUT()    statement: sample k is outside the settling band
 *   AIA_S_NSAT()   statement: one more saturated sample
 *   AIA_S_NREV()   statement: one more command reversal
 *   AIA_S_HUNT     nonzero (a compile-time constant) if the hunting figures,
 *                  reversals and max gains are accumulated
 *   AIA_S_RISE(b)  statement: first crossing of the 10 % (b = 1) or 90 %
 *                  (b = 2) level; the time is AIA_RISE_TIME(...) with the
 *                  previous AIA_S(py), computed there (scalar) or in a scalar
 *                  fix-up after the lane loop (kernel; a division per
 *                  sample is not worth it for two events per run)
 */
/*
 * With sgn = +-1 exactly, sgn (y - v) == sgn y - sgn v (negation is exact and
 * rounding to nearest is symmetric), and a - b >= 0 exactly when a >= b (no
 * flush to zero), so the tests below are those of aia_sim.h with the sgn
 * products taken once per run: dev = sgn (y - r_final), |dev| > band is
 * y - r_final > band or r_final - y > band, and sgn (y - lvl) >= 0 is
 * sgn y >= sgn lvl.  |x| is fabs(x): -0 and +0 give the same sums and
 * comparisons, and the sign of a NaN is canonicalised at the end.
 */
{
    const aia_real s_y = (AIA_S_YK);
    const aia_real s_u = (AIA_S_UK);
    const aia_real s_t = (AIA_S_T);
    const aia_real s_dt = (AIA_S_DT);
    const aia_real s_e = (AIA_S_RK) - s_y;
    const aia_real s_ae = AIA_FABS(s_e);
    const aia_real s_sy = AIA_S_C(sgn) * s_y;
    const aia_real s_dev = s_sy - AIA_S_C(srf);
    const aia_real s_adev = AIA_FABS(s_dev);
    const aia_real s_au = AIA_FABS(s_u);
    const aia_real s_du = s_u - (AIA_S_UP);
    const aia_real s_akp = AIA_FABS(AIA_S_KP);
    const aia_real s_aki = AIA_FABS(AIA_S_KI);
    const aia_real s_akd = AIA_FABS(AIA_S_KD);
    const aia_real s_pdu = AIA_S(pdu);
    const aia_real s_tp = s_t - s_dt;
    const aia_real s_hdt = (AIA_S_HDT);
    const aia_real s_iae = AIA_S(iae) + s_hdt * (AIA_S(pabs) + s_ae);
    const aia_real s_ise = AIA_S(ise) + s_hdt * (AIA_S(psq) + s_e * s_e);
    const aia_real s_itae = AIA_S(itae) + s_hdt * (s_tp * AIA_S(pabs) + s_t * s_ae);
    const aia_real s_itse =
        AIA_S(itse) + s_hdt * (s_tp * AIA_S(psq) + s_t * s_e * s_e);
    if (AIA_S_LIVE) {
        /* trapezoidal rule: from the second sample on (t > 0 is k > 0, dt > 0) */
        if (s_t > 0) {
            AIA_S(iae) = s_iae;
            AIA_S(ise) = s_ise;
            AIA_S(itae) = s_itae;
            AIA_S(itse) = s_itse;
        }
        AIA_S(pabs) = s_ae;
        AIA_S(psq) = s_e * s_e;
        if (s_dev > AIA_S(os)) {
            AIA_S(os) = s_dev;
        }
        if (s_adev > AIA_S_C(band)) {
            AIA_S_OUT();
        }
        if ((AIA_S(t10) != AIA_S(t10)) & (s_sy >= AIA_S_C(s10))) {
            AIA_S_RISE(1);
        }
        if ((AIA_S(t90) != AIA_S(t90)) & (s_sy >= AIA_S_C(s90))) {
            AIA_S_RISE(2);
        }
        AIA_S(py) = s_y;
        if (s_au > AIA_S(maxu)) {
            AIA_S(maxu) = s_au;
        }
        if (AIA_S_SAT) {
            AIA_S_NSAT();
        }
    }
    if (AIA_S_HUNT && AIA_S_LIVE) {
        /* hunting window: k >= win_start (both sides exact integers in aia_real) */
        if ((AIA_S_KR >= AIA_S_C(w0)) & (s_e > AIA_S(wmax))) {
            AIA_S(wmax) = s_e;
        }
        if ((AIA_S_KR >= AIA_S_C(w0)) & (s_e < AIA_S(wmin))) {
            AIA_S(wmin) = s_e;
        }
        if (AIA_S_KR >= AIA_S_C(w0)) {
            AIA_S(wsae) = AIA_S(wsae) + s_ae;
        }
        /* a reversal: a non-zero u step against the last non-zero one */
        if (((s_du > 0) & (s_pdu < 0)) | ((s_du < 0) & (s_pdu > 0))) {
            AIA_S_NREV();
        }
        if (s_du > 0) {
            AIA_S(pdu) = (aia_real)1;
        }
        if (s_du < 0) {
            AIA_S(pdu) = (aia_real)-1;
        }
        if (s_akp > AIA_S(mkp)) {
            AIA_S(mkp) = s_akp;
        }
        if (s_aki > AIA_S(mki)) {
            AIA_S(mki) = s_aki;
        }
        if (s_akd > AIA_S(mkd)) {
            AIA_S(mkd) = s_akd;
        }
    }
}
