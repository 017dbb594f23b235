/*
 * ipa_app.c - the IPA position loop, PSoC style: a 100 Hz timer interrupt
 * reads the encoder, converts counts to mm (0.01 mm per count), steps the
 * controller and writes the two valve duties (inlet for u > 0, exhaust for
 * u < 0, |u| clipped to 100 %).  The hardware is behind hal.h.
 *
 * The controller's parameters come from aiactl_params.h, written by
 *   aiactl export --config ipa_controller.toml --out aiactl_params.h --fixed
 * Build with AIA_USE_FLOAT=1 (float controller, soft float on a Cortex-M3),
 * or with IPA_FIXED=1 for the integer-only controller of aia_fixed.h.
 */
#include <stdint.h>

#include "hal.h"
#include "aiactl/aia_controller.h"
#if defined(IPA_FIXED) && IPA_FIXED
#include "aiactl/aia_fixed.h"
#endif
#include "aiactl_params.h"

#ifndef IPA_REF_MM
#define IPA_REF_MM 20.0 /* position set-point, mm */
#endif

/* Samples whose input was rejected by the controller (non-finite). */
volatile uint32_t ipa_faults;

#if defined(IPA_FIXED) && IPA_FIXED

static aia_fx_ctrl ctl;
#define IPA_Q032_PER_COUNT 42949673 /* 0.01 mm in Q0.32 */
/* Set-point, Q16.16 mm; a real application changes it from its command interface. */
volatile aia_q16 ipa_setpoint_q16 = AIA_Q16(IPA_REF_MM);

static uint16_t duty_of_q16(aia_q16 mag) /* |u| in Q16.16 percent -> 0.01 % */
{
    if (mag >= AIA_Q16(100.0)) {
        return (uint16_t)HAL_DUTY_FULL;
    }
    return (uint16_t)(((uint32_t)mag * 100u + 32768u) >> 16);
}

static void ipa_control_isr(void)
{
    int32_t counts = encoder_read_counts();
    aia_q16 y = (aia_q16)(((int64_t)counts * IPA_Q032_PER_COUNT + 32768) >> 16);
    aia_q16 u;
    aia_fx_step(&ctl, ipa_setpoint_q16, y, &u);
    if (u > 0) {
        valve_write_duty(duty_of_q16(u), 0);
    } else if (u < 0) {
        valve_write_duty(0, duty_of_q16(u == AIA_Q16_MIN ? AIA_Q16_MAX : -u));
    } else {
        valve_write_duty(0, 0);
    }
}

static aia_status ipa_controller_init(void)
{
    return aia_params_fx_init(&ctl);
}

#else

static aia_ctrl ctl;
/* Set-point, mm; a real application changes it from its command interface. */
volatile aia_real ipa_setpoint_mm = (aia_real)IPA_REF_MM;

static uint16_t duty_of(aia_real mag) /* |u| in percent -> 0.01 % */
{
    if (!(mag < (aia_real)100)) {
        return (uint16_t)HAL_DUTY_FULL;
    }
    return (uint16_t)(mag * (aia_real)100 + (aia_real)0.5);
}

static void ipa_control_isr(void)
{
    int32_t counts = encoder_read_counts();
    aia_real y = (aia_real)counts * (aia_real)0.01;
    aia_real u = 0;
    if (aia_ctrl_step(&ctl, ipa_setpoint_mm, y, &u) != AIA_OK) {
        ipa_faults++; /* u is the held (or safe) output */
    }
    if (u > 0) {
        valve_write_duty(duty_of(u), 0);
    } else if (u < 0) {
        valve_write_duty(0, duty_of(-u));
    } else {
        valve_write_duty(0, 0);
    }
}

static aia_status ipa_controller_init(void)
{
    return aia_params_init(&ctl);
}

#endif

int main(void)
{
    valve_write_duty(0, 0);
    if (ipa_controller_init() != AIA_OK) {
        for (;;) {
            hal_idle(); /* bad parameters: valves stay closed */
        }
    }
    timer_start(AIA_PARAMS_RATE_HZ, ipa_control_isr);
    for (;;) {
        hal_idle();
    }
}
