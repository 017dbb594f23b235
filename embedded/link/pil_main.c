/*
 * pil_main.c - the link runtime: the exported controller (aiactl_params.h)
 * stepped sample by sample by the host over the wire protocol of
 * aiactl/aia_link.h.  The same firmware serves processor-in-the-loop on QEMU
 * (aiactl pil), a board on a serial port (aiactl hil) and recording
 * (aiactl record, DRIVE messages).  No heap; all state is static here.
 *
 * Build: PIL_FIXED=1 for the fixed-point controller (aia_fixed.h, values in
 * Q16.16 on the wire), else the float controller (AIA_USE_FLOAT=1, values as
 * float bits).  PIL_TARGET is the AIA_LINK_TARGET_* reported in HELLO.
 * PIL_WATCHDOG_WRAPS: SysTick wraps (2^24 ticks each) without a SAMPLE that
 * close the valves while running (0: none; under QEMU -icount the timer runs
 * on instructions, not the host's clock, so the PIL build leaves it off and
 * the host's timeout guards the loop).
 */
#include <stdint.h>
#include <string.h>

#include "aiactl/aia_controller.h"
#include "aiactl/aia_link.h"
#if defined(PIL_FIXED) && PIL_FIXED
#include "aiactl/aia_fixed.h"
#endif
#include "aiactl_params.h"
#include "fw.h"
#include "pil_port.h"

#ifndef PIL_TARGET
#define PIL_TARGET AIA_LINK_TARGET_BOARD
#endif
#ifndef PIL_WATCHDOG_WRAPS
#define PIL_WATCHDOG_WRAPS 0
#endif
#define PIL_PAINT 0xA5A5A5A5u

extern uint32_t _ebss, _estack;

enum { ST_IDLE, ST_RUN, ST_SAFE };

static aia_link_rx rx;
static int state = ST_IDLE;
static uint32_t next_seq;
static int32_t last_done = -1;
static uint32_t max_ticks;

#if defined(PIL_FIXED) && PIL_FIXED
static aia_fx_ctrl ctl;
#define PIL_FMT AIA_LINK_FMT_Q16
static int32_t gain_out(aia_q32 g) /* Q32.32 -> Q16.16, rounded to nearest */
{
    return (int32_t)((g + 32768) >> 16);
}
#else
static aia_ctrl ctl;
#define PIL_FMT AIA_LINK_FMT_F32
static int32_t f_out(float f)
{
    int32_t b;
    memcpy(&b, &f, sizeof b);
    return b;
}
static float f_in(int32_t b)
{
    float f;
    memcpy(&f, &b, sizeof f);
    return f;
}
#endif

/* Paint the free stack below the current frame (0xA5 words) for the high-water mark. */
static void paint_stack(void)
{
    volatile uint32_t here = 0;
    uint32_t *p = &_ebss;
    uint32_t *stop = (uint32_t *)((uintptr_t)&here - 64u);
    while (p < stop) {
        *p++ = PIL_PAINT;
    }
}

static uint32_t stack_used(void)
{
    const uint32_t *p = &_ebss;
    while (p < &_estack && *p == PIL_PAINT) {
        p++;
    }
    return (uint32_t)((uintptr_t)&_estack - (uintptr_t)p);
}

static void send(uint8_t type, uint8_t code, uint32_t seq, const int32_t *v, int n)
{
    aia_link_msg m;
    uint8_t buf[AIA_LINK_MAX_FRAME];
    size_t len, i;
    int j;
    m.type = type;
    m.code = code;
    m.seq = seq;
    for (j = 0; j < AIA_LINK_MAX_VALUES; j++) {
        m.v[j] = j < n ? v[j] : 0;
    }
    len = aia_link_encode(&m, buf, sizeof buf);
    for (i = 0; i < len; i++) {
        port_putc(buf[i]);
    }
}

static void go_safe(int err, int32_t detail)
{
    int32_t v[2];
    port_valves(0, 0);
    if (state == ST_SAFE) {
        return; /* reported once */
    }
    state = ST_SAFE;
    v[0] = last_done;
    v[1] = detail;
    send(AIA_LINK_ERROR, (uint8_t)err, next_seq, v, 2);
}

static uint32_t ticks_now(void)
{
    return FW_SYST_CVR; /* counts down */
}

static uint32_t ticks_between(uint32_t t0, uint32_t t1)
{
    return (t0 - t1) & 0x00FFFFFFu;
}

#if !(defined(PIL_FIXED) && PIL_FIXED)
/* |u| in percent -> duty 0..10000 (0.01 %); the sign picks the valve */
static void valves_of_real(aia_real u, uint16_t *in, uint16_t *ex)
{
    aia_real mag = u < 0 ? -u : u;
    uint16_t d = !(mag < (aia_real)100) ? (uint16_t)10000u : (uint16_t)(mag * (aia_real)100 + (aia_real)0.5);
    *in = u > 0 ? d : 0;
    *ex = u < 0 ? d : 0;
}
#else
static void valves_of_q16(aia_q16 u, uint16_t *in, uint16_t *ex)
{
    aia_q16 mag = u < 0 ? (u == AIA_Q16_MIN ? AIA_Q16_MAX : -u) : u;
    uint16_t d = mag >= AIA_Q16(100.0) ? (uint16_t)10000u : (uint16_t)(((uint32_t)mag * 100u + 32768u) >> 16);
    *in = u > 0 ? d : 0;
    *ex = u < 0 ? d : 0;
}
#endif

static void on_reset(const aia_link_msg *m)
{
    int32_t v[6];
    aia_status st;
#if defined(PIL_FIXED) && PIL_FIXED
    st = aia_params_fx_init(&ctl);
    if (st == AIA_OK && m->v[0] != 0) {
        st = AIA_ERR_STATE; /* the fixed-point controller has no bumpless start */
    }
    v[3] = gain_out(ctl.kp);
    v[4] = gain_out(ctl.ki);
#else
    st = aia_params_init(&ctl);
    if (st == AIA_OK && m->v[0] != 0) {
        st = aia_ctrl_set_integral_term(&ctl, f_in(m->v[0]));
        if (st == AIA_OK) {
            st = aia_ctrl_set_last_output(&ctl, f_in(m->v[0]));
        }
    }
    v[3] = f_out(ctl.kp);
    v[4] = f_out(ctl.ki);
#endif
    {
        uint32_t t0 = ticks_now();
        fw_calib_100();
        v[5] = (int32_t)ticks_between(t0, ticks_now());
    }
    port_valves(0, 0);
    v[0] = st;
    v[1] = (int32_t)((double)AIA_PARAMS_DT * 1e6 + 0.5);
    v[2] = PIL_TARGET;
    next_seq = 0;
    last_done = -1;
    max_ticks = 0;
    state = st == AIA_OK ? ST_RUN : ST_IDLE;
    send(AIA_LINK_HELLO, PIL_FMT, 0, v, 6);
}

static void on_sample(const aia_link_msg *m)
{
    int32_t v[6];
    uint16_t in, ex;
    uint32_t t0, t1;
    uint8_t code = 0;
    if (state != ST_RUN) {
        if (state != ST_SAFE) {
            go_safe(AIA_LINK_ERR_STATE, (int32_t)m->seq);
        }
        return;
    }
    if (m->seq != next_seq) {
        go_safe(m->seq + 1u == next_seq ? AIA_LINK_ERR_REPEATED : AIA_LINK_ERR_LOST, (int32_t)m->seq);
        return;
    }
    if (m->type == AIA_LINK_DRIVE) {
        int32_t pos = 0;
        t0 = t1 = 0;
#if defined(PIL_FIXED) && PIL_FIXED
        valves_of_q16(m->v[0], &in, &ex);
#else
        valves_of_real(f_in(m->v[0]), &in, &ex);
#endif
        code = (uint8_t)(port_encoder(&pos) ? AIA_LINK_CODE_ENCODER : 0u);
        v[0] = m->v[0];
        v[2] = 0;
        v[3] = pos; /* the encoder's position, Q16.16 mm (code AIA_LINK_CODE_ENCODER) */
        v[4] = 0;
    } else {
#if defined(PIL_FIXED) && PIL_FIXED
        aia_q16 u;
        t0 = ticks_now();
        (void)aia_fx_step(&ctl, m->v[0], m->v[1], &u);
        t1 = ticks_now();
        valves_of_q16(u, &in, &ex);
        v[0] = u;
        v[2] = (int32_t)ctl.flags;
        v[3] = gain_out(ctl.kp);
        v[4] = gain_out(ctl.ki);
#else
        aia_real u = 0;
        t0 = ticks_now();
        (void)aia_ctrl_step(&ctl, f_in(m->v[0]), f_in(m->v[1]), &u);
        t1 = ticks_now();
        valves_of_real(u, &in, &ex);
        v[0] = f_out(u);
        v[2] = (int32_t)ctl.flags;
        v[3] = f_out(ctl.kp);
        v[4] = f_out(ctl.ki);
#endif
    }
    port_valves(in, ex);
    v[1] = (int32_t)(((uint32_t)in << 16) | ex);
    v[5] = (int32_t)ticks_between(t0, t1);
    if ((uint32_t)v[5] > max_ticks) {
        max_ticks = (uint32_t)v[5];
    }
    last_done = (int32_t)m->seq;
    next_seq = m->seq + 1u;
    send(AIA_LINK_OUTPUT, code, m->seq, v, 6);
}

int main(void)
{
    aia_link_msg m;
#if PIL_WATCHDOG_WRAPS > 0
    uint32_t wraps = 0;
#endif
    paint_stack();
    port_init();
    FW_SYST_RVR = 0x00FFFFFFu;
    FW_SYST_CVR = 0;
    FW_SYST_CSR = 5u; /* processor clock, no interrupt */
    aia_link_rx_init(&rx);
    for (;;) {
        aia_link_status st;
        int c = port_getc();
        if (c < 0) {
#if PIL_WATCHDOG_WRAPS > 0
            if (state == ST_RUN && (FW_SYST_CSR & 0x10000u) != 0 && ++wraps >= (uint32_t)PIL_WATCHDOG_WRAPS) {
                go_safe(AIA_LINK_ERR_TIMEOUT, (int32_t)next_seq);
            }
#else
            port_wait();
#endif
            continue;
        }
        st = aia_link_feed(&rx, (uint8_t)c, &m);
        if (st == AIA_LINK_MORE) {
            continue;
        }
#if PIL_WATCHDOG_WRAPS > 0
        wraps = 0;
#endif
        if (st != AIA_LINK_OK) {
            go_safe(AIA_LINK_ERR_FRAME, st);
            continue;
        }
        switch (m.type) {
        case AIA_LINK_RESET:
            on_reset(&m);
            break;
        case AIA_LINK_SAMPLE:
        case AIA_LINK_DRIVE:
            on_sample(&m);
            break;
        case AIA_LINK_STOP: {
            int32_t v[2];
            port_valves(0, 0);
            state = ST_IDLE;
            v[0] = (int32_t)stack_used();
            v[1] = (int32_t)max_ticks;
            send(AIA_LINK_STOPPED, 0, next_seq, v, 2);
            break;
        }
        default:
            go_safe(AIA_LINK_ERR_MESSAGE, m.type);
            break;
        }
    }
}
