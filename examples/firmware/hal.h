/*
 * hal.h - the hardware behind the IPA control loop: three small functions
 * (and an idle hook).  hal_qemu.c implements them with a simulated plant for
 * QEMU; hal_psoc5lp.c is the PSoC Creator version (QuadDec + two PWMs +
 * SysTick).
 */
#ifndef IPA_HAL_H
#define IPA_HAL_H

#include <stdint.h>

/** Full-scale valve duty: duties are in units of 0.01 % (0..10000). */
#define HAL_DUTY_FULL 10000u

/** Position encoder count (signed, 0.01 mm per count, 0 at the home position). */
int32_t encoder_read_counts(void);

/** Valve PWM duties in 0.01 %: inlet (extends the piston) and exhaust (retracts it). */
void valve_write_duty(uint16_t inlet, uint16_t exhaust);

/** Start a periodic interrupt at rate_hz (SysTick) that calls isr. */
void timer_start(uint32_t rate_hz, void (*isr)(void));

/** Wait for the next interrupt (WFI).  The QEMU stub ends the run here. */
void hal_idle(void);

#endif /* IPA_HAL_H */
