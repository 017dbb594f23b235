/* The aiactl wire protocol: CRC-16, COBS framing, message layout (aia_link.h). */
#include <string.h>

#include "aiactl/aia_link.h"

int aia_link_nvalues(int type)
{
    switch (type) {
    case AIA_LINK_RESET: return 1;
    case AIA_LINK_SAMPLE: return 2;
    case AIA_LINK_STOP: return 0;
    case AIA_LINK_DRIVE: return 1;
    case AIA_LINK_HELLO: return 6;
    case AIA_LINK_OUTPUT: return 6;
    case AIA_LINK_ERROR: return 2;
    case AIA_LINK_STOPPED: return 2;
    default: return -1;
    }
}

uint16_t aia_link_crc16(const uint8_t *p, size_t n)
{
    unsigned int crc = 0xFFFFu;
    size_t i;
    int b;
    if (p == NULL) {
        return (uint16_t)crc;
    }
    for (i = 0; i < n; i++) {
        crc ^= (unsigned int)p[i] << 8;
        for (b = 0; b < 8; b++) {
            crc = (crc & 0x8000u) ? ((crc << 1) ^ 0x1021u) : (crc << 1);
            crc &= 0xFFFFu;
        }
    }
    return (uint16_t)crc;
}

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

size_t aia_link_encode(const aia_link_msg *m, uint8_t *out, size_t cap)
{
    uint8_t pay[AIA_LINK_MAX_PAYLOAD];
    size_t n, i, code_at = 0, o = 1;
    int nv, j;
    uint16_t crc;
    if (m == NULL || out == NULL) {
        return 0;
    }
    nv = aia_link_nvalues(m->type);
    if (nv < 0 || nv > AIA_LINK_MAX_VALUES) {
        return 0;
    }
    pay[0] = (uint8_t)AIA_LINK_VERSION;
    pay[1] = m->type;
    pay[2] = m->code;
    put32(&pay[3], m->seq);
    for (j = 0; j < nv; j++) {
        put32(&pay[7 + 4 * j], (uint32_t)m->v[j]);
    }
    n = 7 + 4 * (size_t)nv;
    crc = aia_link_crc16(pay, n);
    pay[n++] = (uint8_t)crc;
    pay[n++] = (uint8_t)(crc >> 8);
    if (cap < n + 2) {
        return 0;
    }
    /* COBS: each block is a code byte (distance to the next 0x00, at most
     * 0xFF) and the non-zero bytes before it; payloads here are < 254 bytes */
    for (i = 0; i < n; i++) {
        if (pay[i] == 0) {
            out[code_at] = (uint8_t)(o - code_at);
            code_at = o++;
        } else {
            out[o++] = pay[i];
        }
    }
    out[code_at] = (uint8_t)(o - code_at);
    out[o++] = 0;
    return o;
}

aia_link_status aia_link_decode(const uint8_t *frame, size_t n, aia_link_msg *m)
{
    uint8_t pay[AIA_LINK_MAX_PAYLOAD];
    size_t i = 0, k = 0;
    int nv, j;
    uint16_t crc;
    if (frame == NULL || m == NULL) {
        return AIA_LINK_E_ARG;
    }
    while (i < n) {
        const size_t code = frame[i++];
        size_t c;
        if (code == 0 || i + code - 1 > n) {
            return AIA_LINK_E_COBS;
        }
        for (c = 1; c < code; c++) {
            if (frame[i] == 0) {
                return AIA_LINK_E_COBS;
            }
            if (k >= sizeof pay) {
                return AIA_LINK_E_LENGTH;
            }
            pay[k++] = frame[i++];
        }
        if (code < 0xFF && i < n) {
            if (k >= sizeof pay) {
                return AIA_LINK_E_LENGTH;
            }
            pay[k++] = 0;
        }
    }
    if (k < 9) {
        return AIA_LINK_E_LENGTH;
    }
    crc = (uint16_t)(pay[k - 2] | (pay[k - 1] << 8));
    if (aia_link_crc16(pay, k - 2) != crc) {
        return AIA_LINK_E_CRC;
    }
    if (pay[0] != AIA_LINK_VERSION) {
        return AIA_LINK_E_VERSION;
    }
    nv = aia_link_nvalues(pay[1]);
    if (nv < 0) {
        return AIA_LINK_E_TYPE;
    }
    if (k != 9 + 4 * (size_t)nv) {
        return AIA_LINK_E_LENGTH;
    }
    memset(m, 0, sizeof *m);
    m->type = pay[1];
    m->code = pay[2];
    m->seq = get32(&pay[3]);
    for (j = 0; j < nv; j++) {
        m->v[j] = (int32_t)get32(&pay[7 + 4 * j]);
    }
    return AIA_LINK_OK;
}

void aia_link_rx_init(aia_link_rx *rx)
{
    if (rx != NULL) {
        rx->len = 0;
        rx->overflow = 0;
    }
}

aia_link_status aia_link_feed(aia_link_rx *rx, uint8_t byte, aia_link_msg *m)
{
    aia_link_status st;
    if (rx == NULL || m == NULL) {
        return AIA_LINK_E_ARG;
    }
    if (byte != 0) {
        if (rx->len < sizeof rx->buf) {
            rx->buf[rx->len++] = byte;
        } else {
            rx->overflow = 1;
        }
        return AIA_LINK_MORE;
    }
    if (rx->overflow) {
        st = AIA_LINK_E_LENGTH;
    } else if (rx->len == 0) {
        st = AIA_LINK_MORE;
    } else {
        st = aia_link_decode(rx->buf, rx->len, m);
    }
    rx->len = 0;
    rx->overflow = 0;
    return st;
}
