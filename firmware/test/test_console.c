/* Console parser: the same lights and the same rejections as the downlink. */
#include <stdio.h>
#include <string.h>

#include "console.h"
#include "tests.h"

static console_status_t parse(const char *line, console_cmd_t *cmd)
{
    memset(cmd, 0, sizeof(*cmd));
    return console_parse(line, strlen(line), cmd);
}

/* The console line a bench user would type for a downlink payload. */
static void line_for(const uint8_t *b, size_t len, char *out, size_t cap)
{
    uint32_t f = len >= 5 ? ((uint32_t)b[1] << 24) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 8) | b[4] : 0;

    if (b[0] == 0) {
        snprintf(out, cap, "off");
    } else if (b[0] == 1) {
        snprintf(out, cap, "pwm %u %u", f, b[5]);
    } else {
        snprintf(out, cap, "sin %u %u %u", f, b[5], (unsigned)((b[6] << 8) | b[7]));
    }
}

static void console_accepts_every_valid_vector(void)
{
    const json_node_t *c;

    for (c = json_child(&V, vec_list("downlink_light_config", "valid")); c; c = json_next(&V, c)) {
        uint8_t b[16];
        int len = hex_decode(json_get_str(&V, c, "hex"), b, sizeof(b));
        char line[80];
        console_cmd_t cmd;
        vlp_light_t want;
        console_status_t st;

        case_begin("console valid: %s", json_get_str(&V, c, "name"));
        EXPECT(vlp_light_parse(b, (size_t)len, &want, NULL) == VLP_OK, "vector parse");
        line_for(b, (size_t)len, line, sizeof(line));
        st = parse(line, &cmd);
        EXPECT(st == CONSOLE_OK, "'%s': %s", line, console_status_text(st));
        EXPECT(cmd.kind == CONSOLE_CMD_LIGHT && memcmp(&cmd.light, &want, sizeof(want)) == 0, "'%s' light differs",
               line);
        case_end();
    }
}

/* Invalid vectors that carry a complete value (out_of_range) fail the same
 * way, on the same field, when typed. */
static void console_rejects_every_out_of_range_vector(void)
{
    const json_node_t *c;

    for (c = json_child(&V, vec_list("downlink_light_config", "invalid")); c; c = json_next(&V, c)) {
        uint8_t b[16];
        int len = hex_decode(json_get_str(&V, c, "hex"), b, sizeof(b));
        const char *err = json_get_str(&V, c, "error");
        const char *field = json_get_str(&V, c, "field");
        char line[80];
        console_cmd_t cmd;
        console_status_t st;

        if (err == NULL || strcmp(err, "out_of_range") != 0) {
            continue;
        }
        case_begin("console invalid: %s", json_get_str(&V, c, "name"));
        line_for(b, (size_t)len, line, sizeof(line));
        st = parse(line, &cmd);
        EXPECT(st == CONSOLE_ERR_RANGE, "'%s': %s", line, console_status_text(st));
        EXPECT(field && strcmp(vlp_field_name(cmd.field), field) == 0, "'%s': field %s, want %s", line,
               vlp_field_name(cmd.field), field ? field : "?");
        case_end();
    }
}

static void test_console_syntax(void)
{
    console_cmd_t cmd;

    EXPECT(parse("", &cmd) == CONSOLE_EMPTY, "empty");
    EXPECT(parse("   \t ", &cmd) == CONSOLE_EMPTY, "blank");
    EXPECT(parse("status", &cmd) == CONSOLE_OK && cmd.kind == CONSOLE_CMD_STATUS, "status");
    EXPECT(parse("help", &cmd) == CONSOLE_OK && cmd.kind == CONSOLE_CMD_HELP, "help");
    EXPECT(parse("  PWM\t500   50 ", &cmd) == CONSOLE_OK && cmd.light.modulation == VLP_MOD_PWM &&
               cmd.light.frequency_hz == 500 && cmd.light.level_pct == 50,
           "case and blanks");
    EXPECT(parse("sine 1000 100 0", &cmd) == CONSOLE_OK && cmd.light.modulation == VLP_MOD_SIN, "sine alias");
    EXPECT(parse("OFF", &cmd) == CONSOLE_OK && cmd.light.modulation == VLP_MOD_OFF, "off");
    EXPECT(parse("blink 3", &cmd) == CONSOLE_ERR_UNKNOWN, "unknown");
    EXPECT(parse("pwmx 1 2", &cmd) == CONSOLE_ERR_UNKNOWN, "prefix is not a command");
    EXPECT(parse("pw 1 2", &cmd) == CONSOLE_ERR_UNKNOWN, "truncated word");
    EXPECT(parse("pwm 100", &cmd) == CONSOLE_ERR_ARGS, "pwm one argument");
    EXPECT(parse("pwm 100 50 7", &cmd) == CONSOLE_ERR_ARGS, "pwm three arguments");
    EXPECT(parse("sin 100 50", &cmd) == CONSOLE_ERR_ARGS, "sin two arguments (the thesis's fall-through)");
    EXPECT(parse("sin 1 2 3 4 5 6 7", &cmd) == CONSOLE_ERR_ARGS, "many arguments");
    EXPECT(parse("off now", &cmd) == CONSOLE_ERR_ARGS, "off with argument");
    EXPECT(parse("status 1", &cmd) == CONSOLE_ERR_ARGS, "status with argument");
    EXPECT(parse("pwm abc 50", &cmd) == CONSOLE_ERR_NUMBER && cmd.field == VLP_FIELD_FREQUENCY, "letters");
    EXPECT(parse("pwm 100 -5", &cmd) == CONSOLE_ERR_NUMBER && cmd.field == VLP_FIELD_DUTY, "negative");
    EXPECT(parse("pwm 1e3 5", &cmd) == CONSOLE_ERR_NUMBER, "exponent");
    EXPECT(parse("sin 100 50 9.5", &cmd) == CONSOLE_ERR_NUMBER && cmd.field == VLP_FIELD_PHASE, "fraction");
    EXPECT(parse("pwm 0 50", &cmd) == CONSOLE_ERR_RANGE && cmd.field == VLP_FIELD_FREQUENCY, "0 Hz");
    EXPECT(parse("pwm 99999999999999999999999 50", &cmd) == CONSOLE_ERR_RANGE && cmd.field == VLP_FIELD_FREQUENCY,
           "huge frequency saturates, not wraps");
    EXPECT(parse("pwm 4294967396 50", &cmd) == CONSOLE_ERR_RANGE, "2^32 + 100 does not wrap to 100");
    EXPECT(parse("pwm 100 356", &cmd) == CONSOLE_ERR_RANGE && cmd.field == VLP_FIELD_DUTY, "duty 356 != 100");
    EXPECT(parse("sin 100 50 65896", &cmd) == CONSOLE_ERR_RANGE && cmd.field == VLP_FIELD_PHASE,
           "phase 65896 does not wrap to 360-");
    EXPECT(parse("sin 100 101 400", &cmd) == CONSOLE_ERR_RANGE && cmd.field == VLP_FIELD_AMPLITUDE,
           "first failing field in order");
    EXPECT(parse("sin 10001 50 0", &cmd) == CONSOLE_ERR_RANGE && cmd.field == VLP_FIELD_FREQUENCY, "sine 10001");
    EXPECT(parse("pwm 10001 50", &cmd) == CONSOLE_OK, "pwm 10001 is fine");
    {
        char longline[CONSOLE_LINE_MAX + 10];
        memset(longline, ' ', sizeof(longline));
        longline[sizeof(longline) - 1] = '\0';
        EXPECT(parse(longline, &cmd) == CONSOLE_ERR_TOO_LONG, "too long");
    }
    EXPECT(console_parse(NULL, 0, &cmd) == CONSOLE_EMPTY, "NULL empty line");
    EXPECT(console_parse("off", 3, NULL) == CONSOLE_ERR_ARGS, "NULL output");
    /* Not NUL-terminated: only len bytes are looked at. */
    EXPECT(console_parse("off garbage", 3, &cmd) == CONSOLE_OK && cmd.light.modulation == VLP_MOD_OFF, "len bound");
}

static console_line_status_t feed(console_line_t *cl, const char *s, const char **line, size_t *len)
{
    console_line_status_t st = CONSOLE_LINE_PENDING;

    while (*s != '\0') {
        console_line_status_t r = console_line_feed(cl, *s++, line, len);
        if (r != CONSOLE_LINE_PENDING) {
            st = r;
        }
    }
    return st;
}

static void test_console_line_editor(void)
{
    console_line_t cl;
    const char *line = NULL;
    size_t len = 0;
    char big[CONSOLE_LINE_MAX + 20];

    console_line_init(&cl);
    EXPECT(feed(&cl, "status", &line, &len) == CONSOLE_LINE_PENDING, "no EOL yet");
    EXPECT(feed(&cl, "\r", &line, &len) == CONSOLE_LINE_READY && len == 6 && memcmp(line, "status", 6) == 0, "CR");
    EXPECT(feed(&cl, "\n", &line, &len) == CONSOLE_LINE_PENDING, "LF of CRLF is swallowed");
    EXPECT(feed(&cl, "off\n", &line, &len) == CONSOLE_LINE_READY && len == 3, "LF");
    EXPECT(feed(&cl, "\n", &line, &len) == CONSOLE_LINE_READY && len == 0, "second LF is an empty line");
    EXPECT(feed(&cl, "pwx\bm 1 2\x7f" "3\r", &line, &len) == CONSOLE_LINE_READY && len == 7 &&
               memcmp(line, "pwm 1 3", 7) == 0,
           "backspace and DEL");
    EXPECT(feed(&cl, "\b\b\b\r", &line, &len) == CONSOLE_LINE_READY && len == 0, "backspace on empty");
    memset(big, 'x', sizeof(big) - 1);
    big[sizeof(big) - 1] = '\0';
    EXPECT(feed(&cl, big, &line, &len) == CONSOLE_LINE_PENDING, "overflow pending");
    EXPECT(feed(&cl, "\r", &line, &len) == CONSOLE_LINE_OVERFLOW, "overflow reported at EOL");
    EXPECT(feed(&cl, "off\r", &line, &len) == CONSOLE_LINE_READY && len == 3, "recovers after overflow");
}

void test_console(void)
{
    console_accepts_every_valid_vector();
    console_rejects_every_out_of_range_vector();
    RUN(test_console_syntax);
    RUN(test_console_line_editor);
}
