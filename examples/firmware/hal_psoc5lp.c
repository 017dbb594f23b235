/*
 * hal_psoc5lp.c - hal.h for a PSoC 5LP (CY8C58LP) project in PSoC Creator.
 * Not built by the aiactl tests (it needs the PSoC Creator generated API);
 * see docs/embedded.md, "Putting the controller into a PSoC Creator project".
 *
 * TopDesign components assumed (rename to match yours):
 *   QuadDec_Pos   Quadrature Decoder, 32-bit counter, 4x resolution, the
 *                 encoder on A/B (0.01 mm per count after the 4x decoding)
 *   PWM_Inlet     PWM, 16-bit, period 9999 (compare = duty in 0.01 %)
 *   PWM_Exhaust   PWM, 16-bit, period 9999
 */
#include <project.h>

#include "hal.h"

int32_t encoder_read_counts(void)
{
    return QuadDec_Pos_GetCounter();
}

void valve_write_duty(uint16_t inlet, uint16_t exhaust)
{
    /* never open both valves */
    if (inlet > 0u) {
        exhaust = 0u;
    }
    PWM_Inlet_WriteCompare(inlet > HAL_DUTY_FULL ? HAL_DUTY_FULL : inlet);
    PWM_Exhaust_WriteCompare(exhaust > HAL_DUTY_FULL ? HAL_DUTY_FULL : exhaust);
}

static void (*volatile tick_isr)(void);

static CY_ISR(systick_isr)
{
    tick_isr();
}

void timer_start(uint32_t rate_hz, void (*isr)(void))
{
    QuadDec_Pos_Start();
    PWM_Inlet_Start();
    PWM_Exhaust_Start();
    tick_isr = isr;
    CyIntSetSysVector(CY_INT_SYSTICK_IRQN, systick_isr);
    SysTick_Config(BCLK__BUS_CLK__HZ / rate_hz);
    CyGlobalIntEnable;
}

void hal_idle(void)
{
    __WFI();
}
