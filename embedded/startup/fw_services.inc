/*
 * fw_services.inc - included by startup_cm.S and startup_m0.S: the default exception
 * handler (reports the exception through fw_fault), the weak_handler macro, and the
 * services of fw.h written in assembly (fw_semihost, fw_calib_100).  Thumb-1 only, so
 * the same code serves ARMv6-M and ARMv7-M.
 */
    .thumb_func
    .weak Default_Handler
    .type Default_Handler, %function
Default_Handler:
    mrs r0, ipsr
    bl fw_fault
9:  b 9b
    .size Default_Handler, . - Default_Handler

    .macro weak_handler name
    .weak \name
    .thumb_set \name, Default_Handler
    .endm

/* int fw_semihost(int op, void *arg): ARM semihosting call (op in r0, arg in r1) */
    .thumb_func
    .globl fw_semihost
    .type fw_semihost, %function
fw_semihost:
    bkpt 0xAB
    bx lr
    .size fw_semihost, . - fw_semihost

/* void fw_calib_100(void): exactly 100 NOPs and the return, 101 instructions
 * (102 with the caller's BL): the benchmark measures it to check the
 * instruction counting of QEMU -icount. */
    .section .text.fw_calib_100, "ax", %progbits
    .align 2
    .thumb_func
    .globl fw_calib_100
    .type fw_calib_100, %function
fw_calib_100:
    .rept 100
    nop
    .endr
    bx lr
    .size fw_calib_100, . - fw_calib_100
