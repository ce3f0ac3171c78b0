/* Tiny text builder for trace and console lines: caller-owned buffer, no
 * printf (newlib's pulls in kilobytes and a heap), always NUL-terminated,
 * silently truncating (flagged) when the buffer is full. */
#ifndef FMT_H
#define FMT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct {
    char *buf;
    size_t cap;
    size_t len;
    bool truncated;
} fmt_t;

void fmt_init(fmt_t *f, char *buf, size_t cap);
void fmt_reset(fmt_t *f);
void fmt_char(fmt_t *f, char c);
void fmt_str(fmt_t *f, const char *s);
void fmt_u32(fmt_t *f, uint32_t v);
void fmt_i32(fmt_t *f, int32_t v);
/* v / 10^decimals with exactly `decimals` digits after the point (signed). */
void fmt_fixed(fmt_t *f, int64_t v, unsigned decimals);
void fmt_hex(fmt_t *f, const uint8_t *data, size_t len);

#endif
