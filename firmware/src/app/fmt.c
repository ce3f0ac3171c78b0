#include "fmt.h"

void fmt_init(fmt_t *f, char *buf, size_t cap)
{
    f->buf = buf;
    f->cap = cap;
    fmt_reset(f);
}

void fmt_reset(fmt_t *f)
{
    f->len = 0;
    f->truncated = false;
    if (f->cap != 0) {
        f->buf[0] = '\0';
    }
}

void fmt_char(fmt_t *f, char c)
{
    /* Keep one byte for the terminator. */
    if (f->len + 1u >= f->cap) {
        f->truncated = true;
        return;
    }
    f->buf[f->len++] = c;
    f->buf[f->len] = '\0';
}

void fmt_str(fmt_t *f, const char *s)
{
    while (s != NULL && *s != '\0') {
        fmt_char(f, *s++);
    }
}

static void fmt_u64(fmt_t *f, uint64_t v, unsigned min_digits)
{
    char tmp[20];
    unsigned n = 0;

    do {
        tmp[n++] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v != 0 && n < sizeof(tmp));
    while (n < min_digits && n < sizeof(tmp)) {
        tmp[n++] = '0';
    }
    while (n > 0) {
        fmt_char(f, tmp[--n]);
    }
}

void fmt_u32(fmt_t *f, uint32_t v) { fmt_u64(f, v, 1); }

void fmt_i32(fmt_t *f, int32_t v)
{
    if (v < 0) {
        fmt_char(f, '-');
        fmt_u64(f, (uint64_t)(-(int64_t)v), 1);
    } else {
        fmt_u64(f, (uint64_t)v, 1);
    }
}

void fmt_fixed(fmt_t *f, int64_t v, unsigned decimals)
{
    uint64_t mag, scale = 1;
    unsigned i;

    for (i = 0; i < decimals; i++) {
        scale *= 10u;
    }
    if (v < 0) {
        fmt_char(f, '-');
        mag = (uint64_t)(-(v + 1)) + 1u; /* no overflow at INT64_MIN */
    } else {
        mag = (uint64_t)v;
    }
    fmt_u64(f, mag / scale, 1);
    if (decimals != 0) {
        fmt_char(f, '.');
        fmt_u64(f, mag % scale, decimals);
    }
}

void fmt_hex(fmt_t *f, const uint8_t *data, size_t len)
{
    static const char digits[] = "0123456789abcdef";
    size_t i;

    for (i = 0; i < len; i++) {
        fmt_char(f, digits[data[i] >> 4]);
        fmt_char(f, digits[data[i] & 0x0Fu]);
    }
}
