/**
 * @file aia_link.h
 * @brief The aiactl wire protocol between a host and a controller target
 *        (processor-in-the-loop on QEMU, a board over a serial port):
 *        message layout, CRC-16, COBS framing.  Portable C99, no heap, no
 *        globals; the target's runtime (embedded/link/) and the host
 *        (aiactl.link, through the same functions) share this code.
 *
 * ## A frame on the wire
 *   COBS(payload) 0x00
 * COBS (consistent overhead byte stuffing) removes every 0x00 from the
 * payload, so 0x00 only ever ends a frame: a receiver that starts in the
 * middle of a frame, or meets a corrupted one, is back in step at the next
 * 0x00.  The payload (little-endian):
 *   byte 0      version (AIA_LINK_VERSION)
 *   byte 1      type (aia_link_type)
 *   byte 2      code (per type: a status, an error, the value format)
 *   bytes 3-6   seq, uint32: the sample number
 *   4 n bytes   n int32 values, n fixed by the type (AIA_LINK_NVALUES)
 *   2 bytes     CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection,
 *               no final xor; "123456789" -> 0x29B1) of the bytes before it.
 * A frame of another length than its type's, another version, an unknown
 * type or a bad CRC is refused (AIA_LINK_E_*).
 *
 * ## Messages (values v[0..n-1]; "real" = the value format of HELLO's code:
 *    AIA_LINK_FMT_Q16 Q16.16, AIA_LINK_FMT_F32 the bits of an IEEE float)
 *  host -> target
 *   RESET   (0x01, n 1): v0 = u_initial (real): initialise the controller,
 *           start from u_initial (bumpless, as aiactl.simulate); answered by HELLO.
 *   SAMPLE  (0x02, n 2): seq = k (0, 1, 2 ... after a RESET), v0 = r_k, v1 = y_k
 *           (real): one control step; answered by OUTPUT with the same seq.
 *   STOP    (0x03, n 0): safe stop (valves closed); answered by STOPPED.
 *   DRIVE   (0x04, n 1): seq = k, v0 = u_k (real): open loop (recording): the
 *           valves driven by u_k, no controller; answered by OUTPUT, whose code
 *           is AIA_LINK_CODE_ENCODER when v3 is the position the target's own
 *           encoder reads (Q16.16 mm, whatever the value format), else 0 (no
 *           encoder: the host's plant model gives the position).
 *  target -> host
 *   HELLO   (0x81, n 6): code = value format, v0 = status of the controller's
 *           initialisation (aia_status), v1 = dt in us, v2 = the target
 *           (AIA_LINK_TARGET_*), v3 = kp, v4 = ki (real), v5 = timer ticks of a
 *           call of exactly 102 instructions (calibrates v5 of OUTPUT; 0: none).
 *   OUTPUT  (0x82, n 6): seq = k, v0 = u_k (real), v1 = valve duties (inlet
 *           << 16 | exhaust, each 0..10000 = 0.01 %), v2 = the controller's flags
 *           (AIA_FLAG_*), v3 = kp, v4 = ki after the step (real), v5 = timer
 *           ticks of the step (SysTick: instructions x ticks per instruction
 *           under QEMU -icount, CPU cycles on a board).
 *   ERROR   (0x83, n 2): code = aia_link_error, v0 = the last sample stepped
 *           (-1: none), v1 = detail (the seq received, the status of a decode).
 *           The target has closed the valves and waits for a RESET.
 *   STOPPED (0x84, n 2): valves closed; v0 = the deepest stack use seen
 *           (bytes, painted stack), v1 = the most ticks of one step.
 *
 * ## Rules of the target
 * SAMPLE k must follow k - 1 (the first after RESET is 0): a repeated sample
 * (k - 1 again) is AIA_LINK_ERR_REPEATED, a gap AIA_LINK_ERR_LOST; a bad frame
 * AIA_LINK_ERR_FRAME; no SAMPLE within the watchdog time while running,
 * AIA_LINK_ERR_TIMEOUT.  Each error closes the valves (safe state) and is
 * reported once; the target then ignores everything but RESET and STOP.
 *
 * ## Size
 * A payload is 9 + 4 n bytes: SAMPLE 17 bytes, 19 on the wire; OUTPUT 33,
 * 35 on the wire.  At 10 bits per byte (8N1) a 1 kHz loop needs 190,000
 * baud towards the target and 350,000 baud back: 38 % of a 921,600 baud
 * line in the busier direction.
 */
#ifndef AIACTL_AIA_LINK_H
#define AIACTL_AIA_LINK_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define AIA_LINK_VERSION 1u
/** Most int32 values of a message. */
#define AIA_LINK_MAX_VALUES 6
/** Largest payload: version, type, code, seq, values, CRC. */
#define AIA_LINK_MAX_PAYLOAD (7 + 4 * AIA_LINK_MAX_VALUES + 2)
/** Largest frame on the wire: COBS adds 1 byte per 254, plus the 0x00. */
#define AIA_LINK_MAX_FRAME (AIA_LINK_MAX_PAYLOAD + 2)

/** Message types. */
typedef enum {
    AIA_LINK_RESET = 0x01,
    AIA_LINK_SAMPLE = 0x02,
    AIA_LINK_STOP = 0x03,
    AIA_LINK_DRIVE = 0x04,
    AIA_LINK_HELLO = 0x81,
    AIA_LINK_OUTPUT = 0x82,
    AIA_LINK_ERROR = 0x83,
    AIA_LINK_STOPPED = 0x84
} aia_link_type;

/** Value formats (HELLO's code). */
#define AIA_LINK_FMT_Q16 0u
#define AIA_LINK_FMT_F32 1u

/** OUTPUT's code for DRIVE: v3 is the target's encoder position (Q16.16 mm). */
#define AIA_LINK_CODE_ENCODER 1u

/** Targets (HELLO's v2). */
#define AIA_LINK_TARGET_BOARD 0
#define AIA_LINK_TARGET_M3 3
#define AIA_LINK_TARGET_M4F 4
#define AIA_LINK_TARGET_M0 10

/** Errors the target reports (ERROR's code). */
typedef enum {
    AIA_LINK_ERR_FRAME = 1,    /**< a frame was refused (v1 = the aia_link_status) */
    AIA_LINK_ERR_LOST = 2,     /**< a sample number was skipped (v1 = the one received) */
    AIA_LINK_ERR_REPEATED = 3, /**< a sample came again (v1 = the one received) */
    AIA_LINK_ERR_TIMEOUT = 4,  /**< no sample within the watchdog time */
    AIA_LINK_ERR_STATE = 5,    /**< SAMPLE or DRIVE without a successful RESET */
    AIA_LINK_ERR_MESSAGE = 6   /**< a message the target does not take (v1 = its type) */
} aia_link_error;

/** Results of the codec functions (negative: the frame is refused). */
typedef enum {
    AIA_LINK_OK = 0,
    AIA_LINK_MORE = 1,          /**< aia_link_feed: no complete frame yet */
    AIA_LINK_E_COBS = -1,       /**< not a valid COBS encoding */
    AIA_LINK_E_LENGTH = -2,     /**< wrong length for the type, or too long */
    AIA_LINK_E_CRC = -3,        /**< CRC mismatch */
    AIA_LINK_E_VERSION = -4,    /**< another protocol version */
    AIA_LINK_E_TYPE = -5,       /**< unknown message type */
    AIA_LINK_E_ARG = -6         /**< NULL pointer, buffer too small, bad message */
} aia_link_status;

/** One message. */
typedef struct {
    uint8_t type;                       /**< aia_link_type */
    uint8_t code;                       /**< per type (see above) */
    uint32_t seq;                       /**< sample number */
    int32_t v[AIA_LINK_MAX_VALUES];     /**< values, AIA_LINK_NVALUES(type) of them */
} aia_link_msg;

/** Receiver state: bytes of the frame under way (caller-owned, zero it or aia_link_rx_init). */
typedef struct {
    uint8_t buf[AIA_LINK_MAX_FRAME];
    size_t len;
    int overflow;  /**< the frame under way is too long: dropped at its 0x00 */
} aia_link_rx;

/** Number of values of a message type, -1 for an unknown type. */
int aia_link_nvalues(int type);

/** CRC-16/CCITT-FALSE of n bytes. */
uint16_t aia_link_crc16(const uint8_t *p, size_t n);

/**
 * Encode m into out (cap bytes, AIA_LINK_MAX_FRAME is enough): COBS payload
 * and the closing 0x00.  Returns the number of bytes, 0 on a bad argument.
 */
size_t aia_link_encode(const aia_link_msg *m, uint8_t *out, size_t cap);

/** Decode one frame (its bytes without the closing 0x00) into *m. */
aia_link_status aia_link_decode(const uint8_t *frame, size_t n, aia_link_msg *m);

/** Empty the receiver. */
void aia_link_rx_init(aia_link_rx *rx);

/**
 * Feed one received byte.  AIA_LINK_MORE while a frame is under way;
 * at a 0x00: AIA_LINK_OK with *m the message, or the reason the frame is
 * refused (an empty frame, two 0x00 in a row, is AIA_LINK_MORE).
 */
aia_link_status aia_link_feed(aia_link_rx *rx, uint8_t byte, aia_link_msg *m);

#ifdef __cplusplus
}
#endif

#endif /* AIACTL_AIA_LINK_H */
