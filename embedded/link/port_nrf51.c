/* pil_port.h on QEMU microbit (nRF51822, Cortex-M0): the UART at 0x40002000
 * (QEMU's first serial port); the valves are two words the debugger can read. */
#include "pil_port.h"

#define UART_BASE 0x40002000u
#define UART_REG(off) (*(volatile uint32_t *)(UART_BASE + (off)))
#define TASKS_STARTRX UART_REG(0x000)
#define TASKS_STARTTX UART_REG(0x008)
#define EVENTS_RXDRDY UART_REG(0x108)
#define EVENTS_TXDRDY UART_REG(0x11C)
#define UART_ENABLE UART_REG(0x500)
#define UART_RXD UART_REG(0x518)
#define UART_TXD UART_REG(0x51C)
#define UART_BAUDRATE UART_REG(0x524)
#define UART_INTENSET UART_REG(0x304)
#define NVIC_ISER0 (*(volatile uint32_t *)0xE000E100u)
#define NVIC_ICPR0 (*(volatile uint32_t *)0xE000E280u)
#define UART_IRQ 2u /* nRF51: UART0 is IRQ 2 */

volatile uint16_t port_valve_inlet, port_valve_exhaust;
static int tx_started;

void port_init(void)
{
    UART_BAUDRATE = 0x0EBED000u; /* 921,600 baud (nominal; QEMU does not pace the line) */
    __asm__ volatile("cpsid i" ::: "memory");
    UART_ENABLE = 4u;
    UART_INTENSET = 1u << 2; /* RXDRDY wakes the core (PRIMASK: no handler runs) */
    NVIC_ISER0 = 1u << UART_IRQ;
    TASKS_STARTRX = 1u;
    TASKS_STARTTX = 1u;
    tx_started = 0;
    port_valves(0, 0);
}

int port_getc(void)
{
    if (EVENTS_RXDRDY == 0) {
        return -1;
    }
    EVENTS_RXDRDY = 0;
    return (int)(UART_RXD & 0xFFu);
}

void port_wait(void)
{
    NVIC_ICPR0 = 1u << UART_IRQ;
    if (EVENTS_RXDRDY == 0) {
        __asm__ volatile("wfi" ::: "memory");
    }
}

void port_putc(uint8_t c)
{
    if (tx_started) {
        while (EVENTS_TXDRDY == 0) {
        }
    }
    EVENTS_TXDRDY = 0;
    UART_TXD = c;
    tx_started = 1;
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
