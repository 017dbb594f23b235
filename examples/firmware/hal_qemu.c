/*
 * hal_qemu.c - hal.h for QEMU (mps2-an385, Cortex-M3): SysTick at the
 * requested rate on the 25 MHz processor clock, and a stub plant in place of
 * the cylinder: the paper's IPA model (Eq. 1) discretised at 0.01 s
 * (ipa_plant.h, zero-order hold), driven by the valve command
 * (inlet - exhaust duty, in %) and read through a 0.01 mm encoder.
 *
 * Each SysTick: the application's ISR runs (it reads the encoder and writes
 * the duties), then the plant advances one period with the duties held.
 * After IPA_SIM_SECONDS the run ends in hal_idle(): it prints the final
 * position and the overshoot, and exits (semihosting) with 0 if the position
 * is within IPA_BAND_MM of IPA_REF_MM, else 1.  Lines:
 *   T <tick> y_um=<position um> inlet=<duty> exhaust=<duty>     (every 0.5 s)
 *   IPA_END ticks=<n> final_um=<um> max_um=<um> ref_um=<um> final=<float bits> ok=<0|1>
 */
#include <stdint.h>

#include "hal.h"
#include "fw.h"
#include "ipa_plant.h"

#ifndef IPA_REF_MM
#define IPA_REF_MM 20.0
#endif
#ifndef IPA_SIM_SECONDS
#define IPA_SIM_SECONDS 8
#endif
#ifndef IPA_BAND_MM
#define IPA_BAND_MM 0.2
#endif
#ifndef HAL_CPU_HZ
#define HAL_CPU_HZ 25000000u /* mps2-an385; the microbit (nRF51, Cortex-M0) runs at 16 MHz */
#endif

static double plant_x[IPA_PLANT_N];
static double valve_cmd;          /* inlet - exhaust, % (the plant's command units) */
static uint16_t duty_in, duty_ex;
static void (*tick_isr)(void);
static volatile uint32_t ticks, ticks_end;
static volatile int run_done;
static double y_max;

static double plant_y(void)
{
    double y = ipa_plant_d * valve_cmd;
    int i;
    for (i = 0; i < IPA_PLANT_N; i++) {
        y += ipa_plant_c[i] * plant_x[i];
    }
    return y;
}

static void plant_advance(void)
{
    double nx[IPA_PLANT_N];
    int i, j;
    for (i = 0; i < IPA_PLANT_N; i++) {
        nx[i] = ipa_plant_bd[i] * valve_cmd;
        for (j = 0; j < IPA_PLANT_N; j++) {
            nx[i] += ipa_plant_ad[i][j] * plant_x[j];
        }
    }
    for (i = 0; i < IPA_PLANT_N; i++) {
        plant_x[i] = nx[i];
    }
}

static int32_t to_um(double mm)
{
    double v = mm * 1000.0;
    return (int32_t)(v >= 0 ? v + 0.5 : v - 0.5);
}

int32_t encoder_read_counts(void)
{
    double c = plant_y() / 0.01;
    return (int32_t)(c >= 0 ? c + 0.5 : c - 0.5);
}

void valve_write_duty(uint16_t inlet, uint16_t exhaust)
{
    duty_in = inlet > HAL_DUTY_FULL ? (uint16_t)HAL_DUTY_FULL : inlet;
    duty_ex = exhaust > HAL_DUTY_FULL ? (uint16_t)HAL_DUTY_FULL : exhaust;
    valve_cmd = ((double)duty_in - (double)duty_ex) * 0.01;
}

void timer_start(uint32_t rate_hz, void (*isr)(void))
{
    tick_isr = isr;
    ticks_end = (uint32_t)IPA_SIM_SECONDS * rate_hz;
    FW_SYST_CSR = 0;
    FW_SYST_RVR = HAL_CPU_HZ / rate_hz - 1u;
    FW_SYST_CVR = 0;
    FW_SYST_CSR = 7u; /* enable, interrupt, processor clock */
}

void SysTick_Handler(void)
{
    double y;
    if (run_done) {
        return;
    }
    tick_isr();
    plant_advance();
    ticks++;
    y = plant_y();
    y_max = y > y_max ? y : y_max;
    if (ticks % 50u == 0u) {
        fw_puts("T ");
        fw_put_u32(ticks);
        fw_puts(" y_um=");
        fw_put_i32(to_um(y));
        fw_puts(" inlet=");
        fw_put_u32(duty_in);
        fw_puts(" exhaust=");
        fw_put_u32(duty_ex);
        fw_puts("\n");
    }
    if (ticks >= ticks_end) {
        run_done = 1;
        FW_SYST_CSR = 0;
    }
}

void hal_idle(void)
{
    if (run_done) {
        double y = plant_y();
        double err = y - IPA_REF_MM;
        int ok = err < IPA_BAND_MM && err > -IPA_BAND_MM;
        fw_puts("IPA_END ticks=");
        fw_put_u32(ticks);
        fw_puts(" final_um=");
        fw_put_i32(to_um(y));
        fw_puts(" max_um=");
        fw_put_i32(to_um(y_max));
        fw_puts(" ref_um=");
        fw_put_i32(to_um(IPA_REF_MM));
        fw_puts(" final=");
        fw_put_f32bits((float)y);
        fw_puts(ok ? " ok=1\n" : " ok=0\n");
        fw_exit(ok ? 0 : 1);
    }
    __asm__ volatile("wfi");
}
