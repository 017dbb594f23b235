/*
 * libFuzzer target: the fixed-point conversions and controller.
 *  - aia_fx_from_real / aia_fx_q32_from_real give exactly the saturated,
 *    half-away-from-zero rounding of x 2^16 / x 2^32 (computed here
 *    independently), 0 for NaN, and never convert out of range (UBSan:
 *    float-cast-overflow);
 *  - aia_fx_config_from_real refuses what it cannot represent (dt must round
 *    to 1 .. 2^32 - 1 LSB: defect 5) and else gives a configuration that
 *    aia_fx_init accepts, dt and the gains within half an LSB;
 *  - every aia_fx_step returns AIA_OK with the output inside [u_min, u_max];
 *  - the positioning features (r_rate, band, band_exit, u_dz, decoded from
 *    the input one byte in two): converted within half an LSB or refused with
 *    AIA_ERR_POSITIONING; the rate-limited reference r' stays between r and
 *    its previous value (y_0 on the first sample) and moves by at most the
 *    converted r_rate dt; the band flag only with band > 0, and never entered
 *    while r' != r.
 */
#include "fuzz_common.h"

#include "aiactl/aia_fixed.h"

/* round half away from zero of v (exact: |v| < 2^52 or an integer already) */
static double round_away(double v)
{
    double a = fabs(v), f;
    if (!(a < 4503599627370496.0)) {
        return v;
    }
    f = floor(a);
    f = (a - f >= 0.5) ? f + 1 : f;
    return v < 0 ? -f : f;
}

static int64_t ref_convert(aia_real x, double scale, double hi_excl, int64_t lo, int64_t hi)
{
    double v;
    if (x != x) {
        return 0;
    }
    v = round_away((double)x * scale); /* x * 2^k is exact in double */
    if (v >= hi_excl) {
        return hi;
    }
    if (v <= (double)lo) {
        return lo;
    }
    return (int64_t)v;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_in in = {data, size};
    aia_ctrl_config cfg;
    aia_fx_config fx;
    aia_fx_ctrl c;
    aia_status st;
    int i;

    for (i = 0; i < 8; i++) {
        const aia_real x = fz_wild(&in);
        FZ_PROMISE(aia_fx_from_real(x) == (aia_q16)ref_convert(x, 65536.0, 2147483648.0, INT32_MIN, INT32_MAX));
        FZ_PROMISE(aia_fx_q32_from_real(x) ==
                   ref_convert(x, 4294967296.0, 9223372036854775808.0, INT64_MIN, INT64_MAX));
    }

    fz_ctrl_config(&in, &cfg);
    if (fz_u8(&in) & 1u) {
        /* dt close to 1 s and to the smallest step */
        cfg.dt = (aia_real)(1.0 - ldexp((double)fz_int(&in, 0, 64), -fz_int(&in, 20, 40)));
        if (fz_u8(&in) & 1u) cfg.dt = (aia_real)ldexp(1.0 + fz_moderate(&in) / 64.0, -fz_int(&in, 30, 36));
    }
    {
        /* the positioning features, each moderate, wild or off */
        const unsigned pos = fz_u8(&in);
        if (pos & 1u) cfg.r_rate = fz_real(&in);
        if (pos & 2u) cfg.band = fz_real(&in);
        if (pos & 4u) cfg.band_exit = fz_real(&in);
        if (pos & 8u) cfg.u_dz = fz_real(&in);
        if (pos & 16u) { /* mostly valid */
            cfg.r_rate = cfg.r_rate <= 0 ? -cfg.r_rate : cfg.r_rate;
            cfg.band = cfg.band < 0 ? -cfg.band : cfg.band;
            cfg.band_exit = cfg.band_exit < 0 ? -cfg.band_exit : cfg.band_exit;
            cfg.u_dz = cfg.u_dz < 0 ? -cfg.u_dz : cfg.u_dz;
        }
    }
    cfg.deriv = AIA_DERIV_NONE;
    if (cfg.antiwindup == AIA_AW_BACKCALC) cfg.antiwindup = AIA_AW_CONDITIONAL;
    cfg.slew_rate = INFINITY;
    cfg.i_term_max = INFINITY;
    st = aia_fx_config_from_real(&fx, &cfg);
    if (st != AIA_OK) {
        FZ_PROMISE(st < 0);
        return 0;
    }
    FZ_PROMISE(aia_ctrl_config_validate(&cfg) == AIA_OK);
    FZ_PROMISE(fx.dt >= 1u);
    FZ_PROMISE(fabs((double)fx.dt - (double)cfg.dt * 4294967296.0) <= 0.5);
    if (fabs((double)cfg.kp) < 1048576.0 && fabs((double)cfg.ki) < 1048576.0) { /* exact in double */
        FZ_PROMISE(fabs((double)fx.kp - (double)cfg.kp * 4294967296.0) <= 0.5);
        FZ_PROMISE(fabs((double)fx.ki - (double)cfg.ki * 4294967296.0) <= 0.5);
    }
    if (cfg.r_rate < INFINITY) {
        FZ_PROMISE(fx.r_rate > 0 && fabs((double)fx.r_rate - (double)cfg.r_rate * 4294967296.0) <= 0.5);
    } else {
        FZ_PROMISE(fx.r_rate == 0);
    }
    FZ_PROMISE(fabs((double)fx.band - (double)cfg.band * 65536.0) <= 0.5 && (fx.band > 0) == (cfg.band > 0));
    FZ_PROMISE(fabs((double)fx.band_exit - (double)cfg.band_exit * 65536.0) <= 0.5);
    FZ_PROMISE(fabs((double)fx.u_dz - (double)cfg.u_dz * 65536.0) <= 0.5 && (fx.u_dz > 0) == (cfg.u_dz > 0));
    FZ_PROMISE(aia_fx_init(&c, &fx) == AIA_OK);
    for (i = 0; i < 256 && in.n > 0; i++) {
        const aia_q16 r = (aia_q16)(int32_t)fz_bytes(&in, 4);
        const aia_q16 y = (fz_u8(&in) & 1u) ? (aia_q16)(int32_t)fz_bytes(&in, 4)
                                             : (aia_q16)(int32_t)(uint32_t)((int64_t)r - (int16_t)fz_bytes(&in, 2));
        /* r' follows r clipped to the usable stroke [r_min, r_max] (step 1a; r_min = r_max: none) */
        const aia_q16 rc = fx.r_min == fx.r_max ? r : (r < fx.r_min ? fx.r_min : (r > fx.r_max ? fx.r_max : r));
        const aia_q32 ro = c.n_steps == 0 ? (aia_q32)y * 65536 : c.r_f, rq = (aia_q32)rc * 65536;
        const int was_in = c.in_band;
        aia_q16 u = 0;
        FZ_PROMISE(aia_fx_step(&c, r, y, &u) == AIA_OK);
        FZ_PROMISE(was_in || !c.in_band || c.r_f == rq); /* entered only once r' = r */
        FZ_PROMISE(u >= fx.u_min && u <= fx.u_max);
        if (fx.r_rate > 0) {
            const aia_q32 lo = ro < rq ? ro : rq, hi = ro < rq ? rq : ro;
            const aia_q32 d = c.r_f > ro ? c.r_f - ro : ro - c.r_f;
            FZ_PROMISE(c.r_f >= lo && c.r_f <= hi);
            FZ_PROMISE((uint64_t)d <= (uint64_t)fx.r_rate); /* r_rate dt <= r_rate (dt < 1 s) */
        } else {
            FZ_PROMISE(c.r_f == rq);
        }
        FZ_PROMISE(fx.band > 0 || !(c.flags & AIA_FLAG_BAND));
        FZ_PROMISE((c.flags & AIA_FLAG_BAND) ? c.in_band && c.p_term == 0 : !c.in_band);
        FZ_PROMISE(c.kp >= fx.kp_min && c.kp <= fx.kp_max && c.ki >= fx.ki_min && c.ki <= fx.ki_max);
    }
    return 0;
}
