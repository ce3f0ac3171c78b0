#include "vlp_protocol.h"

/* Big-endian helpers; callers have already checked the length. */
static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(((unsigned)p[0] << 8) | p[1]); }

static uint32_t get_u32(const uint8_t *p)
{
    return ((uint32_t)p[0] << 24) | ((uint32_t)p[1] << 16) | ((uint32_t)p[2] << 8) | (uint32_t)p[3];
}

static void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v >> 8);
    p[1] = (uint8_t)v;
}

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24);
    p[1] = (uint8_t)(v >> 16);
    p[2] = (uint8_t)(v >> 8);
    p[3] = (uint8_t)v;
}

static vlp_status_t fail(vlp_field_t *field, vlp_field_t which, vlp_status_t status)
{
    if (field != NULL) {
        *field = which;
    }
    return status;
}

static size_t light_len(uint8_t modulation)
{
    switch (modulation) {
    case VLP_MOD_OFF: return VLP_LIGHT_OFF_LEN;
    case VLP_MOD_PWM: return VLP_LIGHT_PWM_LEN;
    case VLP_MOD_SIN: return VLP_LIGHT_SIN_LEN;
    default: return 0;
    }
}

vlp_status_t vlp_light_check(const vlp_light_t *light, vlp_field_t *field)
{
    if (light == NULL) {
        return fail(field, VLP_FIELD_NONE, VLP_ERR_ARGUMENT);
    }
    switch (light->modulation) {
    case VLP_MOD_OFF:
        break;
    case VLP_MOD_PWM:
        if (light->frequency_hz < VLP_PWM_FREQ_MIN_HZ || light->frequency_hz > VLP_PWM_FREQ_MAX_HZ) {
            return fail(field, VLP_FIELD_FREQUENCY, VLP_ERR_OUT_OF_RANGE);
        }
        if (light->level_pct > VLP_LEVEL_MAX_PCT) {
            return fail(field, VLP_FIELD_DUTY, VLP_ERR_OUT_OF_RANGE);
        }
        break;
    case VLP_MOD_SIN:
        if (light->frequency_hz < VLP_SIN_FREQ_MIN_HZ || light->frequency_hz > VLP_SIN_FREQ_MAX_HZ) {
            return fail(field, VLP_FIELD_FREQUENCY, VLP_ERR_OUT_OF_RANGE);
        }
        if (light->level_pct > VLP_LEVEL_MAX_PCT) {
            return fail(field, VLP_FIELD_AMPLITUDE, VLP_ERR_OUT_OF_RANGE);
        }
        if (light->phase_deg > VLP_PHASE_MAX_DEG) {
            return fail(field, VLP_FIELD_PHASE, VLP_ERR_OUT_OF_RANGE);
        }
        break;
    default:
        return fail(field, VLP_FIELD_MODULATION, VLP_ERR_UNKNOWN_MODULATION);
    }
    return fail(field, VLP_FIELD_NONE, VLP_OK);
}

vlp_status_t vlp_light_parse(const uint8_t *buf, size_t len, vlp_light_t *out, vlp_field_t *field)
{
    vlp_light_t light = {0};
    size_t want;
    vlp_status_t st;

    if (out == NULL || (buf == NULL && len != 0)) {
        return fail(field, VLP_FIELD_NONE, VLP_ERR_ARGUMENT);
    }
    /* Order of the vectors file: empty, modulation byte, exact length, fields. */
    if (len == 0) {
        return fail(field, VLP_FIELD_LENGTH, VLP_ERR_BAD_LENGTH);
    }
    want = light_len(buf[0]);
    if (want == 0) {
        return fail(field, VLP_FIELD_MODULATION, VLP_ERR_UNKNOWN_MODULATION);
    }
    if (len != want) {
        return fail(field, VLP_FIELD_LENGTH, VLP_ERR_BAD_LENGTH);
    }
    light.modulation = buf[0];
    if (light.modulation != VLP_MOD_OFF) {
        light.frequency_hz = get_u32(&buf[1]);
        light.level_pct = buf[5];
    }
    if (light.modulation == VLP_MOD_SIN) {
        light.phase_deg = get_u16(&buf[6]);
    }
    /* Fields sit in byte order, and vlp_light_check tests them in that order. */
    st = vlp_light_check(&light, field);
    if (st == VLP_OK) {
        *out = light;
    }
    return st;
}

vlp_status_t vlp_light_build(const vlp_light_t *light, uint8_t *buf, size_t cap, size_t *out_len)
{
    vlp_status_t st;
    size_t want;

    if (buf == NULL || out_len == NULL) {
        return VLP_ERR_ARGUMENT;
    }
    st = vlp_light_check(light, NULL);
    if (st != VLP_OK) {
        return st;
    }
    want = light_len(light->modulation);
    if (cap < want) {
        return VLP_ERR_ARGUMENT;
    }
    buf[0] = light->modulation;
    if (light->modulation != VLP_MOD_OFF) {
        put_u32(&buf[1], light->frequency_hz);
        buf[5] = light->level_pct;
    }
    if (light->modulation == VLP_MOD_SIN) {
        put_u16(&buf[6], light->phase_deg);
    }
    *out_len = want;
    return VLP_OK;
}

vlp_status_t vlp_report_check(const vlp_report_t *r, vlp_field_t *field)
{
    if (r == NULL) {
        return fail(field, VLP_FIELD_NONE, VLP_ERR_ARGUMENT);
    }
    if (r->result > VLP_ERR_OUT_OF_RANGE) {
        return fail(field, VLP_FIELD_RESULT, VLP_ERR_OUT_OF_RANGE);
    }
    if (r->modulation > VLP_MOD_SIN) {
        return fail(field, VLP_FIELD_MODULATION, VLP_ERR_UNKNOWN_MODULATION);
    }
    if (r->level_pct > VLP_LEVEL_MAX_PCT) {
        return fail(field, VLP_FIELD_LEVEL, VLP_ERR_OUT_OF_RANGE);
    }
    if (r->phase_deg > VLP_PHASE_MAX_DEG) {
        return fail(field, VLP_FIELD_PHASE, VLP_ERR_OUT_OF_RANGE);
    }
    return fail(field, VLP_FIELD_NONE, VLP_OK);
}

vlp_status_t vlp_report_parse(const uint8_t *buf, size_t len, vlp_report_t *out, vlp_field_t *field)
{
    vlp_report_t r;
    vlp_status_t st;

    if (out == NULL || (buf == NULL && len != 0)) {
        return fail(field, VLP_FIELD_NONE, VLP_ERR_ARGUMENT);
    }
    if (len != VLP_REPORT_LEN) {
        return fail(field, VLP_FIELD_LENGTH, VLP_ERR_BAD_LENGTH);
    }
    r.result = buf[0];
    r.modulation = buf[1];
    r.achieved_mhz = get_u32(&buf[2]);
    r.level_pct = buf[6];
    r.phase_deg = get_u16(&buf[7]);
    st = vlp_report_check(&r, field);
    if (st == VLP_OK) {
        *out = r;
    }
    return st;
}

vlp_status_t vlp_report_build(const vlp_report_t *r, uint8_t *buf, size_t cap, size_t *out_len)
{
    vlp_status_t st;

    if (buf == NULL || out_len == NULL) {
        return VLP_ERR_ARGUMENT;
    }
    st = vlp_report_check(r, NULL);
    if (st != VLP_OK) {
        return st;
    }
    if (cap < VLP_REPORT_LEN) {
        return VLP_ERR_ARGUMENT;
    }
    buf[0] = r->result;
    buf[1] = r->modulation;
    put_u32(&buf[2], r->achieved_mhz);
    buf[6] = r->level_pct;
    put_u16(&buf[7], r->phase_deg);
    *out_len = VLP_REPORT_LEN;
    return VLP_OK;
}

vlp_status_t vlp_alive_check(const vlp_alive_t *a, vlp_field_t *field)
{
    if (a == NULL) {
        return fail(field, VLP_FIELD_NONE, VLP_ERR_ARGUMENT);
    }
    if (a->modulation > VLP_MOD_SIN) {
        return fail(field, VLP_FIELD_MODULATION, VLP_ERR_UNKNOWN_MODULATION);
    }
    return fail(field, VLP_FIELD_NONE, VLP_OK);
}

vlp_status_t vlp_alive_parse(const uint8_t *buf, size_t len, vlp_alive_t *out, vlp_field_t *field)
{
    vlp_alive_t a;
    vlp_status_t st;

    if (out == NULL || (buf == NULL && len != 0)) {
        return fail(field, VLP_FIELD_NONE, VLP_ERR_ARGUMENT);
    }
    if (len != VLP_ALIVE_LEN) {
        return fail(field, VLP_FIELD_LENGTH, VLP_ERR_BAD_LENGTH);
    }
    a.battery_mv = get_u16(&buf[0]);
    /* Two's complement by arithmetic, not by an implementation-defined cast. */
    {
        uint16_t raw = get_u16(&buf[2]);
        a.temperature_cc = (int16_t)(raw < 0x8000u ? (int32_t)raw : (int32_t)raw - 0x10000);
    }
    a.modulation = buf[4];
    a.uptime_s = get_u32(&buf[5]);
    st = vlp_alive_check(&a, field);
    if (st == VLP_OK) {
        *out = a;
    }
    return st;
}

vlp_status_t vlp_alive_build(const vlp_alive_t *a, uint8_t *buf, size_t cap, size_t *out_len)
{
    vlp_status_t st;

    if (buf == NULL || out_len == NULL) {
        return VLP_ERR_ARGUMENT;
    }
    st = vlp_alive_check(a, NULL);
    if (st != VLP_OK) {
        return st;
    }
    if (cap < VLP_ALIVE_LEN) {
        return VLP_ERR_ARGUMENT;
    }
    put_u16(&buf[0], a->battery_mv);
    put_u16(&buf[2], (uint16_t)((int32_t)a->temperature_cc & 0xFFFF));
    buf[4] = a->modulation;
    put_u32(&buf[5], a->uptime_s);
    *out_len = VLP_ALIVE_LEN;
    return VLP_OK;
}

const char *vlp_status_name(vlp_status_t status)
{
    switch (status) {
    case VLP_OK: return "applied";
    case VLP_ERR_BAD_LENGTH: return "bad_length";
    case VLP_ERR_UNKNOWN_MODULATION: return "unknown_modulation";
    case VLP_ERR_OUT_OF_RANGE: return "out_of_range";
    case VLP_ERR_ARGUMENT: return "argument";
    }
    return "?";
}

const char *vlp_field_name(vlp_field_t field)
{
    switch (field) {
    case VLP_FIELD_NONE: return "";
    case VLP_FIELD_LENGTH: return "length";
    case VLP_FIELD_MODULATION: return "modulation";
    case VLP_FIELD_FREQUENCY: return "frequency_hz";
    case VLP_FIELD_DUTY: return "duty_cycle_pct";
    case VLP_FIELD_AMPLITUDE: return "amplitude_pct";
    case VLP_FIELD_PHASE: return "phase_deg";
    case VLP_FIELD_RESULT: return "result";
    case VLP_FIELD_LEVEL: return "duty_or_amplitude_pct";
    case VLP_FIELD_BATTERY: return "battery_mv";
    case VLP_FIELD_TEMPERATURE: return "temperature_cc";
    case VLP_FIELD_UPTIME: return "uptime_s";
    case VLP_FIELD_ACHIEVED: return "achieved_frequency_mhz";
    }
    return "?";
}

const char *vlp_modulation_name(uint8_t modulation)
{
    switch (modulation) {
    case VLP_MOD_OFF: return "off";
    case VLP_MOD_PWM: return "pwm";
    case VLP_MOD_SIN: return "sin";
    default: return "?";
    }
}
