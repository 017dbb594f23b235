/*
 * pil_port.h - what the link runtime (pil_main.c) needs of a part: a UART
 * and the valves.  port_cmsdk.c (QEMU mps2-an385/an386: CMSDK APB UART0) and
 * port_nrf51.c (QEMU microbit: nRF51 UART) implement it; a board implements
 * it on its own UART (a USB CDC port, 921,600 baud) and PWMs.
 */
#ifndef AIACTL_PIL_PORT_H
#define AIACTL_PIL_PORT_H

#include <stdint.h>

/** Set up the UART (and the valves' outputs, closed). */
void port_init(void);
/** One received byte, or -1 if none is waiting (never blocks). */
int port_getc(void);
/**
 * Sleep (WFI) until a byte may have arrived.  Interrupts stay masked
 * (PRIMASK, set by port_init): the UART's receive interrupt only wakes the
 * core, no handler runs.  (Spinning on the UART's status register instead
 * would starve QEMU's I/O thread: about 10 ms per sample.)
 */
void port_wait(void);
/** Send one byte (waits while the transmitter is full). */
void port_putc(uint8_t c);
/** Valve duties in 0.01 % (0..10000): inlet (extends), exhaust (retracts). */
void port_valves(uint16_t inlet, uint16_t exhaust);
/**
 * The position the part's own encoder reads, in mm as Q16.16 (recording a rig:
 * DRIVE).  Returns 1 with *pos_q16 set, or 0 if the part has no encoder (the
 * QEMU ports: the host's plant model gives the position).
 */
int port_encoder(int32_t *pos_q16);

#endif /* AIACTL_PIL_PORT_H */
