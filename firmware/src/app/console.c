#include "console.h"

#define MAX_TOKENS 5u

typedef struct {
    const char *p;
    size_t n;
} token_t;

static bool is_space(char c) { return c == ' ' || c == '\t'; }

static char lower(char c) { return (c >= 'A' && c <= 'Z') ? (char)(c - 'A' + 'a') : c; }

static bool token_is(const token_t *t, const char *word)
{
    size_t i;

    for (i = 0; i < t->n; i++) {
        if (word[i] == '\0' || lower(t->p[i]) != word[i]) {
            return false;
        }
    }
    return word[i] == '\0';
}

/* Plain decimal; values past `max` saturate to max + 1 so that the shared
 * range check, not the console, rejects them (same answer, same field). */
static bool token_number(const token_t *t, uint32_t max, uint32_t *out)
{
    uint64_t v = 0;
    size_t i;

    if (t->n == 0) {
        return false;
    }
    for (i = 0; i < t->n; i++) {
        char c = t->p[i];

        if (c < '0' || c > '9') {
            return false;
        }
        if (v <= max) {
            v = v * 10u + (uint64_t)(c - '0');
        }
    }
    *out = v > max ? max + 1u : (uint32_t)v;
    return true;
}

static size_t tokenize(const char *line, size_t len, token_t *tok, size_t max)
{
    size_t i = 0, n = 0;

    while (i < len) {
        size_t start;

        while (i < len && is_space(line[i])) {
            i++;
        }
        if (i == len) {
            break;
        }
        start = i;
        while (i < len && !is_space(line[i])) {
            i++;
        }
        if (n < max) {
            tok[n].p = &line[start];
            tok[n].n = i - start;
        }
        n++; /* counts past `max` so that extra arguments are still seen */
    }
    return n;
}

static console_status_t number_arg(const token_t *t, uint32_t max, vlp_field_t field, uint32_t *out,
                                   console_cmd_t *cmd)
{
    if (!token_number(t, max, out)) {
        cmd->field = field;
        return CONSOLE_ERR_NUMBER;
    }
    return CONSOLE_OK;
}

console_status_t console_parse(const char *line, size_t len, console_cmd_t *out)
{
    token_t tok[MAX_TOKENS];
    size_t n;
    console_cmd_t cmd = {CONSOLE_CMD_LIGHT, {0}, VLP_FIELD_NONE};
    uint32_t freq = 0, level = 0, phase = 0;
    console_status_t st;

    if (out == NULL || (line == NULL && len != 0)) {
        return CONSOLE_ERR_ARGS;
    }
    if (len > CONSOLE_LINE_MAX) {
        return CONSOLE_ERR_TOO_LONG;
    }
    n = tokenize(line, len, tok, MAX_TOKENS);
    if (n == 0) {
        return CONSOLE_EMPTY;
    }
    if (token_is(&tok[0], "pwm")) {
        if (n != 3) {
            return CONSOLE_ERR_ARGS;
        }
        cmd.light.modulation = VLP_MOD_PWM;
        if ((st = number_arg(&tok[1], UINT32_MAX - 1u, VLP_FIELD_FREQUENCY, &freq, &cmd)) != CONSOLE_OK ||
            (st = number_arg(&tok[2], 255u, VLP_FIELD_DUTY, &level, &cmd)) != CONSOLE_OK) {
            *out = cmd;
            return st;
        }
    } else if (token_is(&tok[0], "sin") || token_is(&tok[0], "sine")) {
        if (n != 4) {
            return CONSOLE_ERR_ARGS;
        }
        cmd.light.modulation = VLP_MOD_SIN;
        if ((st = number_arg(&tok[1], UINT32_MAX - 1u, VLP_FIELD_FREQUENCY, &freq, &cmd)) != CONSOLE_OK ||
            (st = number_arg(&tok[2], 255u, VLP_FIELD_AMPLITUDE, &level, &cmd)) != CONSOLE_OK ||
            (st = number_arg(&tok[3], 65535u, VLP_FIELD_PHASE, &phase, &cmd)) != CONSOLE_OK) {
            *out = cmd;
            return st;
        }
    } else if (token_is(&tok[0], "off")) {
        if (n != 1) {
            return CONSOLE_ERR_ARGS;
        }
        cmd.light.modulation = VLP_MOD_OFF;
    } else if (token_is(&tok[0], "status")) {
        if (n != 1) {
            return CONSOLE_ERR_ARGS;
        }
        cmd.kind = CONSOLE_CMD_STATUS;
        *out = cmd;
        return CONSOLE_OK;
    } else if (token_is(&tok[0], "help") || token_is(&tok[0], "?")) {
        cmd.kind = CONSOLE_CMD_HELP;
        *out = cmd;
        return CONSOLE_OK;
    } else {
        return CONSOLE_ERR_UNKNOWN;
    }
    /* Saturated values above are still out of range for these narrower fields. */
    cmd.light.frequency_hz = freq;
    cmd.light.level_pct = (uint8_t)(level > 255u ? 255u : level);
    cmd.light.phase_deg = (uint16_t)(phase > 65535u ? 65535u : phase);
    if (vlp_light_check(&cmd.light, &cmd.field) != VLP_OK) {
        *out = cmd;
        return CONSOLE_ERR_RANGE;
    }
    *out = cmd;
    return CONSOLE_OK;
}

const char *console_status_text(console_status_t status)
{
    switch (status) {
    case CONSOLE_OK: return "ok";
    case CONSOLE_EMPTY: return "empty line";
    case CONSOLE_ERR_UNKNOWN: return "unknown command (try: help)";
    case CONSOLE_ERR_ARGS: return "wrong number of arguments";
    case CONSOLE_ERR_NUMBER: return "not a decimal number";
    case CONSOLE_ERR_RANGE: return "out of range";
    case CONSOLE_ERR_TOO_LONG: return "line too long";
    }
    return "?";
}

void console_line_init(console_line_t *cl)
{
    cl->len = 0;
    cl->overflow = false;
    cl->last_cr = false;
}

console_line_status_t console_line_feed(console_line_t *cl, char c, const char **line, size_t *len)
{
    bool after_cr = cl->last_cr;

    cl->last_cr = (c == '\r');
    if (c == '\r' || c == '\n') {
        bool overflow = cl->overflow;

        if (c == '\n' && after_cr) {
            return CONSOLE_LINE_PENDING; /* the LF of a CRLF */
        }
        *line = cl->buf;
        *len = cl->len;
        cl->len = 0;
        cl->overflow = false;
        return overflow ? CONSOLE_LINE_OVERFLOW : CONSOLE_LINE_READY;
    }
    if (c == '\b' || c == 0x7F) {
        if (cl->len > 0 && !cl->overflow) {
            cl->len--;
        }
        return CONSOLE_LINE_PENDING;
    }
    if (cl->len == sizeof(cl->buf)) {
        cl->overflow = true; /* swallow the rest of the line, then report it */
        return CONSOLE_LINE_PENDING;
    }
    cl->buf[cl->len++] = c;
    return CONSOLE_LINE_PENDING;
}
