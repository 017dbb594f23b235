/* pil_port.h on QEMU mps2-an385 / mps2-an386: CMSDK APB UART0 (QEMU's first
 * serial port) at 0x40004000; the valves are two words the debugger can read. */
#include "pil_port.h"

#define UART0_DATA (*(volatile uint32_t *)0x40004000u)
#define UART0_STATE (*(volatile uint32_t *)0x40004004u)
#define UART0_CTRL (*(volatile uint32_t *)0x40004008u)
#define UART0_INT (*(volatile uint32_t *)0x4000400Cu) /* INTSTATUS, write 1 to clear */
#define UART0_BAUDDIV (*(volatile uint32_t *)0x40004010u)
#define NVIC_ISER0 (*(volatile uint32_t *)0xE000E100u)
#define NVIC_ICPR0 (*(volatile uint32_t *)0xE000E280u)
#define UART0_RX_IRQ 0u /* mps2-an385/an386: UART0 RX is IRQ 0, TX IRQ 1 */
#define STATE_TX_FULL 1u
#define STATE_RX_FULL 2u

volatile uint16_t port_valve_inlet, port_valve_exhaust;

void port_init(void)
{
    UART0_BAUDDIV = 27u; /* 25 MHz / 921,600 baud (QEMU does not pace the line) */
    __asm__ volatile("cpsid i" ::: "memory");
    UART0_CTRL = 3u | 8u; /* TX and RX enabled, RX interrupt (it only wakes the core: PRIMASK) */
    NVIC_ISER0 = 1u << UART0_RX_IRQ;
    port_valves(0, 0);
}

int port_getc(void)
{
    if ((UART0_STATE & STATE_RX_FULL) == 0) {
        return -1;
    }
    return (int)(UART0_DATA & 0xFFu);
}

void port_wait(void)
{
    UART0_INT = 2u; /* RX interrupt cleared */
    NVIC_ICPR0 = 1u << UART0_RX_IRQ;
    if ((UART0_STATE & STATE_RX_FULL) == 0) {
        __asm__ volatile("wfi" ::: "memory");
    }
}

void port_putc(uint8_t c)
{
    while (UART0_STATE & STATE_TX_FULL) {
    }
    UART0_DATA = c;
}

void port_valves(uint16_t inlet, uint16_t exhaust)
{
    port_valve_inlet = inlet;
    port_valve_exhaust = exhaust;
}

int port_encoder(int32_t *pos_q16)
{
    (void)pos_q16;
    return 0; /* no encoder: the host's plant model gives the position */
}
