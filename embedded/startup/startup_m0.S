/*
 * Minimal Cortex-M0 (ARMv6-M, Thumb-1 only) start-up for the aiactl firmware
 * on QEMU microbit (nRF51822) or any M0 with the memory map of
 * embedded/startup/microbit.ld: vector table, copy of .data, zeroing of .bss,
 * main(), then fw_exit(main's return value) through semihosting.  Every
 * exception without a handler of its own ends in fw_fault().  The same
 * services as startup_cm.S (fw_semihost, fw_calib_100).
 */
    .syntax unified
    .thumb

    .section .isr_vector, "a", %progbits
    .align 2
    .globl __isr_vector
__isr_vector:
    .long _estack
    .long Reset_Handler
    .long NMI_Handler
    .long HardFault_Handler
    .long 0, 0, 0, 0, 0, 0, 0
    .long SVC_Handler
    .long 0, 0
    .long PendSV_Handler
    .long SysTick_Handler
    .rept 32
    .long Default_Handler
    .endr

    .text
    .align 2
    .thumb_func
    .globl Reset_Handler
    .type Reset_Handler, %function
Reset_Handler:
    ldr r0, =_sidata
    ldr r1, =_sdata
    ldr r2, =_edata
1:  cmp r1, r2
    bhs 2f
    ldr r3, [r0]
    str r3, [r1]
    adds r0, r0, #4
    adds r1, r1, #4
    b 1b
2:  ldr r1, =_sbss
    ldr r2, =_ebss
    movs r3, #0
3:  cmp r1, r2
    bhs 4f
    str r3, [r1]
    adds r1, r1, #4
    b 3b
4:  bl main
    bl fw_exit
5:  b 5b
    .size Reset_Handler, . - Reset_Handler

#include "fw_services.inc"

    weak_handler NMI_Handler
    weak_handler HardFault_Handler
    weak_handler SVC_Handler
    weak_handler PendSV_Handler
    weak_handler SysTick_Handler
