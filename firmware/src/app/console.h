/*
 * Bench command line (USART2): pwm <Hz> <duty%>, sin <Hz> <amp%> <phase deg>,
 * off, status, help. Lines are parsed into the same vlp_light_t as a
 * downlink and pass the same vlp_light_check(), so the bench and the radio
 * accept exactly the same lights.
 */
#ifndef CONSOLE_H
#define CONSOLE_H

#include <stdbool.h>
#include <stddef.h>

#include "vlp_protocol.h"

#define CONSOLE_LINE_MAX 64u

typedef enum {
    CONSOLE_CMD_LIGHT = 0, /* pwm, sin, off: `light` holds the request */
    CONSOLE_CMD_STATUS,
    CONSOLE_CMD_HELP
} console_kind_t;

typedef enum {
    CONSOLE_OK = 0,
    CONSOLE_EMPTY,       /* blank line: nothing to do */
    CONSOLE_ERR_UNKNOWN, /* unknown command word */
    CONSOLE_ERR_ARGS,    /* wrong number of arguments (the console's bad_length) */
    CONSOLE_ERR_NUMBER,  /* an argument is not a plain decimal number */
    CONSOLE_ERR_RANGE,   /* rejected by vlp_light_check; `field` says which */
    CONSOLE_ERR_TOO_LONG /* line longer than CONSOLE_LINE_MAX */
} console_status_t;

typedef struct {
    console_kind_t kind;
    vlp_light_t light;
    vlp_field_t field; /* first failing field for CONSOLE_ERR_RANGE / _NUMBER */
} console_cmd_t;

/* Parses one line (without its end-of-line); `line` need not be terminated. */
console_status_t console_parse(const char *line, size_t len, console_cmd_t *out);
const char *console_status_text(console_status_t status);

/* Line assembly from single received bytes (CR, LF or CRLF ends a line;
 * backspace and DEL erase). */
typedef struct {
    char buf[CONSOLE_LINE_MAX];
    size_t len;
    bool overflow;
    bool last_cr;
} console_line_t;

typedef enum {
    CONSOLE_LINE_PENDING = 0,
    CONSOLE_LINE_READY,   /* *line, *len hold the complete line */
    CONSOLE_LINE_OVERFLOW /* the line was too long and has been discarded */
} console_line_status_t;

void console_line_init(console_line_t *cl);
console_line_status_t console_line_feed(console_line_t *cl, char c, const char **line, size_t *len);

#endif
