/* Codec tests: every case of the vectors file, then boundaries and a
 * model of the check order over every first byte and length. */
#include <stdlib.h>
#include <string.h>

#include "tests.h"

static int64_t member_int(const json_node_t *obj, const char *key, int64_t dflt)
{
    int64_t v;
    return json_get_int(&V, obj, key, &v) ? v : dflt;
}

static const char *field_key_for(vlp_field_t f) { return vlp_field_name(f); }

static void test_error_codes_match_the_file(void)
{
    const json_node_t *errors = vec_section("errors");
    int64_t v;

    EXPECT(errors != NULL, "no \"errors\" object");
    EXPECT(json_get_int(&V, errors, "bad_length", &v) && v == VLP_ERR_BAD_LENGTH, "bad_length code");
    EXPECT(json_get_int(&V, errors, "unknown_modulation", &v) && v == VLP_ERR_UNKNOWN_MODULATION,
           "unknown_modulation code");
    EXPECT(json_get_int(&V, errors, "out_of_range", &v) && v == VLP_ERR_OUT_OF_RANGE, "out_of_range code");
    EXPECT(json_get_str(&V, json_root(&V), "check_order") != NULL, "no check_order");
    EXPECT(member_int(vec_section("downlink_light_config"), "fport", -1) == VLP_FPORT_LIGHT, "fport 10");
    EXPECT(member_int(vec_section("uplink_config_report"), "fport", -1) == VLP_FPORT_REPORT, "fport 2");
    EXPECT(member_int(vec_section("uplink_alive"), "fport", -1) == VLP_FPORT_ALIVE, "fport 1");
}

/* Parses from a heap copy of exactly len bytes so ASan catches any read
 * past the end (the thesis's parser read without bounds). */
static vlp_status_t parse_exact(const uint8_t *bytes, size_t len, vlp_light_t *out, vlp_field_t *field)
{
    uint8_t *copy;
    vlp_status_t st;

    if (len > 64u) {
        return VLP_ERR_ARGUMENT; /* a broken hex string in the vectors */
    }
    copy = malloc(len ? len : 1u);
    memcpy(copy, bytes, len);
    st = vlp_light_parse(len ? copy : NULL, len, out, field);
    free(copy);
    return st;
}

static void downlink_valid_cases(void)
{
    const json_node_t *c;
    int n = 0;

    for (c = json_child(&V, vec_list("downlink_light_config", "valid")); c; c = json_next(&V, c), n++) {
        const char *name = json_get_str(&V, c, "name");
        const char *hex = json_get_str(&V, c, "hex");
        const json_node_t *value = json_get(&V, c, "value");
        uint8_t bytes[32], built[32];
        int len = hex_decode(hex, bytes, sizeof(bytes));
        vlp_light_t l = {0xEE, 0xEE, 0xEEEE, 0xEEEEEEEE};
        vlp_field_t field = VLP_FIELD_LENGTH;
        size_t blen = 0;
        uint8_t mod = modulation_from_name(json_get_str(&V, value, "modulation"));
        vlp_status_t st;

        case_begin("downlink valid: %s", name);
        EXPECT(len >= 0, "bad hex");
        st = parse_exact(bytes, (size_t)len, &l, &field);
        EXPECT(st == VLP_OK, "status %s", vlp_status_name(st));
        EXPECT(field == VLP_FIELD_NONE, "field %s", vlp_field_name(field));
        EXPECT(l.modulation == mod, "modulation %u", l.modulation);
        if (mod == VLP_MOD_PWM) {
            EXPECT(l.frequency_hz == member_int(value, "frequency_hz", -1), "frequency %u", l.frequency_hz);
            EXPECT(l.level_pct == member_int(value, "duty_cycle_pct", -1), "duty %u", l.level_pct);
            EXPECT(l.phase_deg == 0, "phase %u", l.phase_deg);
        } else if (mod == VLP_MOD_SIN) {
            EXPECT(l.frequency_hz == member_int(value, "frequency_hz", -1), "frequency %u", l.frequency_hz);
            EXPECT(l.level_pct == member_int(value, "amplitude_pct", -1), "amplitude %u", l.level_pct);
            EXPECT(l.phase_deg == member_int(value, "phase_deg", -1), "phase %u", l.phase_deg);
        } else {
            EXPECT(l.frequency_hz == 0 && l.level_pct == 0 && l.phase_deg == 0, "off has no parameters");
        }
        /* And back: the builder makes the same bytes. */
        EXPECT(vlp_light_build(&l, built, sizeof(built), &blen) == VLP_OK, "build");
        EXPECT(blen == (size_t)len && memcmp(built, bytes, blen) == 0, "rebuilt bytes differ");
        case_end();
    }
    case_begin("downlink valid cases present");
    EXPECT(n >= 10, "only %d valid downlink vectors", n);
    case_end();
}

static void downlink_invalid_cases(void)
{
    const json_node_t *c;
    int n = 0;

    for (c = json_child(&V, vec_list("downlink_light_config", "invalid")); c; c = json_next(&V, c), n++) {
        const char *name = json_get_str(&V, c, "name");
        uint8_t bytes[32];
        int len = hex_decode(json_get_str(&V, c, "hex"), bytes, sizeof(bytes));
        vlp_status_t want = status_from_name(json_get_str(&V, c, "error"));
        const char *want_field = json_get_str(&V, c, "field");
        const vlp_light_t before = {VLP_MOD_SIN, 75, 0, 100};
        vlp_light_t l = before;
        vlp_field_t field = VLP_FIELD_NONE;
        vlp_status_t st;

        case_begin("downlink invalid: %s", name);
        EXPECT(len >= 0, "bad hex");
        st = parse_exact(bytes, (size_t)len, &l, &field);
        EXPECT(st == want, "status %s, want %s", vlp_status_name(st), vlp_status_name(want));
        EXPECT(want_field != NULL && strcmp(field_key_for(field), want_field) == 0, "field %s, want %s",
               vlp_field_name(field), want_field ? want_field : "?");
        EXPECT(memcmp(&l, &before, sizeof(l)) == 0, "output changed on error");
        case_end();
    }
    case_begin("downlink invalid cases present");
    EXPECT(n >= 20, "only %d invalid downlink vectors", n);
    case_end();
}

static void report_cases(void)
{
    const json_node_t *c;

    for (c = json_child(&V, vec_list("uplink_config_report", "valid")); c; c = json_next(&V, c)) {
        const json_node_t *value = json_get(&V, c, "value");
        uint8_t bytes[32], built[32];
        int len = hex_decode(json_get_str(&V, c, "hex"), bytes, sizeof(bytes));
        vlp_report_t r = {0}, p = {0};
        size_t blen = 0;
        vlp_status_t st;

        case_begin("report valid: %s", json_get_str(&V, c, "name"));
        r.result = (uint8_t)status_from_name(json_get_str(&V, value, "result"));
        r.modulation = modulation_from_name(json_get_str(&V, value, "modulation"));
        r.achieved_mhz = (uint32_t)member_int(value, "achieved_frequency_mhz", -1);
        r.level_pct = (uint8_t)member_int(value, "duty_or_amplitude_pct", -1);
        r.phase_deg = (uint16_t)member_int(value, "phase_deg", -1);
        st = vlp_report_build(&r, built, sizeof(built), &blen);
        EXPECT(st == VLP_OK, "build status %s", vlp_status_name(st));
        EXPECT(blen == (size_t)len && memcmp(built, bytes, blen) == 0, "built bytes differ");
        st = vlp_report_parse(bytes, (size_t)len, &p, NULL);
        EXPECT(st == VLP_OK, "parse status %s", vlp_status_name(st));
        EXPECT(p.result == r.result && p.modulation == r.modulation && p.achieved_mhz == r.achieved_mhz &&
                   p.level_pct == r.level_pct && p.phase_deg == r.phase_deg,
               "parsed value differs");
        case_end();
    }
    for (c = json_child(&V, vec_list("uplink_config_report", "invalid")); c; c = json_next(&V, c)) {
        uint8_t bytes[32];
        int len = hex_decode(json_get_str(&V, c, "hex"), bytes, sizeof(bytes));
        vlp_status_t want = status_from_name(json_get_str(&V, c, "error"));
        const char *want_field = json_get_str(&V, c, "field");
        vlp_report_t r = {9, 9, 9, 9, 9};
        vlp_field_t field = VLP_FIELD_NONE;
        vlp_status_t st;
        uint8_t *copy;

        case_begin("report invalid: %s", json_get_str(&V, c, "name"));
        EXPECT(len >= 0, "bad hex");
        len = len < 0 ? 0 : len;
        copy = malloc(len > 0 ? (size_t)len : 1u);
        memcpy(copy, bytes, (size_t)len);
        st = vlp_report_parse(len ? copy : NULL, (size_t)len, &r, &field);
        free(copy);
        EXPECT(st == want, "status %s, want %s", vlp_status_name(st), vlp_status_name(want));
        EXPECT(want_field && strcmp(vlp_field_name(field), want_field) == 0, "field %s, want %s",
               vlp_field_name(field), want_field ? want_field : "?");
        EXPECT(r.result == 9 && r.achieved_mhz == 9, "output changed on error");
        /* The builder refuses the same values (when there is a value to build). */
        if (len == (int)VLP_REPORT_LEN) {
            vlp_report_t b = {bytes[0], bytes[1], bytes[6], (uint16_t)((bytes[7] << 8) | bytes[8]), 0};
            uint8_t out[16];
            size_t olen;
            EXPECT(vlp_report_build(&b, out, sizeof(out), &olen) == want, "builder accepted invalid report");
        }
        case_end();
    }
}

static void alive_cases(void)
{
    const json_node_t *c;

    for (c = json_child(&V, vec_list("uplink_alive", "valid")); c; c = json_next(&V, c)) {
        const json_node_t *value = json_get(&V, c, "value");
        uint8_t bytes[32], built[32];
        int len = hex_decode(json_get_str(&V, c, "hex"), bytes, sizeof(bytes));
        vlp_alive_t a = {0}, p = {0};
        size_t blen = 0;

        case_begin("alive valid: %s", json_get_str(&V, c, "name"));
        a.battery_mv = (uint16_t)member_int(value, "battery_mv", -1);
        a.temperature_cc = (int16_t)member_int(value, "temperature_cc", -1);
        a.modulation = modulation_from_name(json_get_str(&V, value, "modulation"));
        a.uptime_s = (uint32_t)member_int(value, "uptime_s", -1);
        EXPECT(vlp_alive_build(&a, built, sizeof(built), &blen) == VLP_OK, "build");
        EXPECT(blen == (size_t)len && memcmp(built, bytes, blen) == 0, "built bytes differ");
        EXPECT(vlp_alive_parse(bytes, (size_t)len, &p, NULL) == VLP_OK, "parse");
        EXPECT(p.battery_mv == a.battery_mv && p.temperature_cc == a.temperature_cc &&
                   p.modulation == a.modulation && p.uptime_s == a.uptime_s,
               "parsed value differs (temperature %d)", p.temperature_cc);
        case_end();
    }
    for (c = json_child(&V, vec_list("uplink_alive", "invalid")); c; c = json_next(&V, c)) {
        uint8_t bytes[32];
        int len = hex_decode(json_get_str(&V, c, "hex"), bytes, sizeof(bytes));
        vlp_status_t want = status_from_name(json_get_str(&V, c, "error"));
        const char *want_field = json_get_str(&V, c, "field");
        vlp_alive_t a = {7, 7, 7, 7};
        vlp_field_t field = VLP_FIELD_NONE;
        vlp_status_t st;

        case_begin("alive invalid: %s", json_get_str(&V, c, "name"));
        st = vlp_alive_parse(bytes, (size_t)len, &a, &field);
        EXPECT(st == want, "status %s, want %s", vlp_status_name(st), vlp_status_name(want));
        EXPECT(want_field && strcmp(vlp_field_name(field), want_field) == 0, "field %s", vlp_field_name(field));
        EXPECT(a.battery_mv == 7 && a.uptime_s == 7, "output changed on error");
        case_end();
    }
}

/* The check order written out independently of the codec: empty, then the
 * modulation byte, then the exact length, then fields in byte order. */
static vlp_status_t model(const uint8_t *b, size_t len, vlp_field_t *field)
{
    static const size_t want[3] = {1, 6, 8};
    uint32_t f;

    *field = VLP_FIELD_LENGTH;
    if (len == 0) return VLP_ERR_BAD_LENGTH;
    *field = VLP_FIELD_MODULATION;
    if (b[0] > 2) return VLP_ERR_UNKNOWN_MODULATION;
    *field = VLP_FIELD_LENGTH;
    if (len != want[b[0]]) return VLP_ERR_BAD_LENGTH;
    *field = VLP_FIELD_NONE;
    if (b[0] == 0) return VLP_OK;
    f = ((uint32_t)b[1] << 24) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 8) | b[4];
    *field = VLP_FIELD_FREQUENCY;
    if (f < 1 || f > (b[0] == 1 ? 100000u : 10000u)) return VLP_ERR_OUT_OF_RANGE;
    *field = b[0] == 1 ? VLP_FIELD_DUTY : VLP_FIELD_AMPLITUDE;
    if (b[5] > 100) return VLP_ERR_OUT_OF_RANGE;
    *field = VLP_FIELD_PHASE;
    if (b[0] == 2 && ((b[6] << 8) | b[7]) > 359) return VLP_ERR_OUT_OF_RANGE;
    *field = VLP_FIELD_NONE;
    return VLP_OK;
}

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24);
    p[1] = (uint8_t)(v >> 16);
    p[2] = (uint8_t)(v >> 8);
    p[3] = (uint8_t)v;
}

static void test_every_first_byte_and_length_follows_the_check_order(void)
{
    unsigned first, len, fill;

    for (first = 0; first < 256; first++) {
        for (len = 0; len <= 12; len++) {
            for (fill = 0; fill < 3; fill++) {
                uint8_t b[12];
                vlp_light_t l;
                vlp_field_t got_field = VLP_FIELD_NONE, want_field;
                vlp_status_t got, want;

                memset(b, fill == 0 ? 0x00 : fill == 1 ? 0x01 : 0xFF, sizeof(b));
                b[0] = (uint8_t)first;
                want = model(b, len, &want_field);
                got = parse_exact(b, len, &l, &got_field);
                EXPECT(got == want && got_field == want_field, "first %u len %u fill %u: %s/%s, want %s/%s", first,
                       len, fill, vlp_status_name(got), vlp_field_name(got_field), vlp_status_name(want),
                       vlp_field_name(want_field));
            }
        }
    }
}

static void test_field_boundaries(void)
{
    static const uint32_t freqs[] = {0, 1, 2, 9999, 10000, 10001, 99999, 100000, 100001, 0x7FFFFFFFu, 0xFFFFFFFFu};
    static const unsigned levels[] = {0, 1, 99, 100, 101, 200, 255};
    static const unsigned phases[] = {0, 1, 180, 358, 359, 360, 361, 0x8000, 0xFFFF};
    size_t i, j, k;

    for (i = 0; i < sizeof(freqs) / sizeof(freqs[0]); i++) {
        for (j = 0; j < sizeof(levels) / sizeof(levels[0]); j++) {
            uint8_t b[8] = {1};
            vlp_light_t l;
            vlp_field_t gf, wf;
            vlp_status_t got, want;

            put32(&b[1], freqs[i]);
            b[5] = (uint8_t)levels[j];
            want = model(b, 6, &wf);
            got = parse_exact(b, 6, &l, &gf);
            EXPECT(got == want && gf == wf, "pwm %u Hz %u %%", freqs[i], levels[j]);
            for (k = 0; k < sizeof(phases) / sizeof(phases[0]); k++) {
                b[0] = 2;
                b[6] = (uint8_t)(phases[k] >> 8);
                b[7] = (uint8_t)phases[k];
                want = model(b, 8, &wf);
                got = parse_exact(b, 8, &l, &gf);
                EXPECT(got == want && gf == wf, "sin %u Hz %u %% %u deg", freqs[i], levels[j], phases[k]);
                if (got == VLP_OK) {
                    EXPECT(l.frequency_hz == freqs[i] && l.level_pct == levels[j] && l.phase_deg == phases[k],
                           "values");
                }
            }
        }
    }
}

static void test_builders_check_buffers_and_values(void)
{
    uint8_t buf[16];
    size_t len = 99;
    vlp_light_t bad = {VLP_MOD_SIN, 50, 360, 100};
    vlp_light_t pwm = {VLP_MOD_PWM, 50, 0, 100};
    vlp_report_t r = {0, 1, 50, 0, 100000};
    vlp_alive_t a = {3300, -1, 3, 1};

    EXPECT(vlp_light_build(&bad, buf, sizeof(buf), &len) == VLP_ERR_OUT_OF_RANGE && len == 99, "sin phase 360");
    EXPECT(vlp_light_build(&pwm, buf, 5, &len) == VLP_ERR_ARGUMENT, "5-byte buffer for 6 bytes");
    EXPECT(vlp_light_build(&pwm, NULL, 16, &len) == VLP_ERR_ARGUMENT, "NULL buffer");
    EXPECT(vlp_light_build(NULL, buf, 16, &len) == VLP_ERR_ARGUMENT, "NULL light");
    EXPECT(vlp_report_build(&r, buf, 8, &len) == VLP_ERR_ARGUMENT, "8-byte buffer for report");
    EXPECT(vlp_alive_build(&a, buf, sizeof(buf), &len) == VLP_ERR_UNKNOWN_MODULATION, "alive modulation 3");
    EXPECT(vlp_light_parse(NULL, 3, &pwm, NULL) == VLP_ERR_ARGUMENT, "NULL data with length");
    EXPECT(vlp_light_parse(buf, 1, NULL, NULL) == VLP_ERR_ARGUMENT, "NULL output");
    EXPECT(vlp_light_parse(NULL, 0, &pwm, NULL) == VLP_ERR_BAD_LENGTH, "empty with NULL data");
    a.modulation = 1;
    a.temperature_cc = -1;
    EXPECT(vlp_alive_build(&a, buf, sizeof(buf), &len) == VLP_OK && buf[2] == 0xFF && buf[3] == 0xFF,
           "-1 as ffff");
}

void test_protocol(void)
{
    RUN(test_error_codes_match_the_file);
    downlink_valid_cases();
    downlink_invalid_cases();
    report_cases();
    alive_cases();
    RUN(test_every_first_byte_and_length_follows_the_check_order);
    RUN(test_field_boundaries);
    RUN(test_builders_check_buffers_and_values);
}
