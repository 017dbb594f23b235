/*
 * Minimal Cortex-M3/M4 start-up for the aiactl test firmware (QEMU mps2-an385
 * / mps2-an386, or any Cortex-M with the memory map of embedded/startup/mps2.ld):
 * vector table, copy of .data, zeroing of .bss, FPU enable on an M4F, main(),
 * then fw_exit(main's return value) through semihosting.  Every exception
 * that has no handler of its own ends in fw_fault(), which reports it.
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
    .long MemManage_Handler
    .long BusFault_Handler
    .long UsageFault_Handler
    .long 0, 0, 0, 0
    .long SVC_Handler
    .long DebugMon_Handler
    .long 0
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
#if defined(__ARM_FP)
    /* CPACR: full access to CP10 and CP11 (the FPU) */
    ldr r0, =0xE000ED88
    ldr r1, [r0]
    orr r1, r1, #(0xF << 20)
    str r1, [r0]
    dsb
    isb
#endif
    ldr r0, =_sidata
    ldr r1, =_sdata
    ldr r2, =_edata
1:  cmp r1, r2
    ittt lo
    ldrlo r3, [r0], #4
    strlo r3, [r1], #4
    blo 1b
    ldr r1, =_sbss
    ldr r2, =_ebss
    movs r3, #0
2:  cmp r1, r2
    itt lo
    strlo r3, [r1], #4
    blo 2b
    bl main
    bl fw_exit
3:  b 3b
    .size Reset_Handler, . - Reset_Handler

#include "fw_services.inc"

    weak_handler NMI_Handler
    weak_handler HardFault_Handler
    weak_handler MemManage_Handler
    weak_handler BusFault_Handler
    weak_handler UsageFault_Handler
    weak_handler SVC_Handler
    weak_handler DebugMon_Handler
    weak_handler PendSV_Handler
    weak_handler SysTick_Handler
