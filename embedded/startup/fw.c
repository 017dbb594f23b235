/* The little runtime of the aiactl test firmware (see fw.h). */
#include <string.h>

#include "fw.h"

#define SYS_WRITE0 0x04
#define SYS_EXIT_EXTENDED 0x20
#define ADP_STOPPED_APPLICATION_EXIT 0x20026

void fw_puts(const char *s)
{
    fw_semihost(SYS_WRITE0, (void *)s);
}

void fw_put_u32(uint32_t v)
{
    char buf[11];
    int i = 10;
    buf[i] = '\0';
    do {
        buf[--i] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0 && i > 0);
    fw_puts(&buf[i]);
}

void fw_put_i32(int32_t v)
{
    if (v < 0) {
        fw_puts("-");
        fw_put_u32((uint32_t)0 - (uint32_t)v);
    } else {
        fw_put_u32((uint32_t)v);
    }
}

void fw_put_hex32(uint32_t v)
{
    static const char digits[] = "0123456789abcdef";
    char buf[11];
    int i;
    buf[0] = '0';
    buf[1] = 'x';
    for (i = 0; i < 8; i++) {
        buf[2 + i] = digits[(v >> (28 - 4 * i)) & 0xFu];
    }
    buf[10] = '\0';
    fw_puts(buf);
}

void fw_put_f32bits(float f)
{
    uint32_t b;
    memcpy(&b, &f, sizeof b);
    fw_put_hex32(b);
}

void fw_exit(int status)
{
    uint32_t block[2];
    block[0] = ADP_STOPPED_APPLICATION_EXIT;
    block[1] = (uint32_t)status;
    fw_semihost(SYS_EXIT_EXTENDED, block);
    for (;;) {
    }
}

void fw_fault(uint32_t ipsr)
{
    fw_puts("FAULT exception ");
    fw_put_u32(ipsr & 0x1FFu);
    fw_puts("\n");
    fw_exit(99);
}
