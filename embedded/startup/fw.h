/*
 * fw.h - the little runtime of the aiactl test firmware: semihosting output
 * and exit code (QEMU -semihosting-config enable=on), SysTick as an
 * instruction counter under QEMU -icount, and a fault report.
 */
#ifndef AIACTL_FW_H
#define AIACTL_FW_H

#include <stdint.h>

/** Raw semihosting call (startup_cm.S). */
int fw_semihost(int op, void *arg);

/** Write a NUL-terminated string to the host's console. */
void fw_puts(const char *s);
/** Decimal, signed decimal and 8-digit hexadecimal numbers. */
void fw_put_u32(uint32_t v);
void fw_put_i32(int32_t v);
void fw_put_hex32(uint32_t v);
/** The bits of a float as 0x%08x (the host decodes them exactly). */
void fw_put_f32bits(float f);

/** End the program with an exit status (semihosting SYS_EXIT_EXTENDED). */
void fw_exit(int status);

/** 100 NOPs and BX LR (startup_cm.S): a call is 102 instructions with its BL. */
void fw_calib_100(void);

/** Called by unhandled exceptions with the exception number; exits with 99. */
void fw_fault(uint32_t ipsr);

/* SysTick registers */
#define FW_SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define FW_SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define FW_SYST_CVR (*(volatile uint32_t *)0xE000E018u)

#endif /* AIACTL_FW_H */
