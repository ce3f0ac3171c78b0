/*
 * VLP wire protocol v1 codec (docs/wire-protocol.md).
 *
 * Pure functions over caller-owned buffers: no globals, no allocation, no
 * vendor header. Every length and range is checked before a byte is read,
 * in the order of configs/wire_vectors_v1.json ("check_order"), and an output
 * structure is written only when the whole input is valid, so a caller that
 * passes its current light keeps it on error.
 */
#ifndef VLP_PROTOCOL_H
#define VLP_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#define VLP_FPORT_ALIVE 1u
#define VLP_FPORT_REPORT 2u
#define VLP_FPORT_LIGHT 10u

#define VLP_LIGHT_OFF_LEN 1u
#define VLP_LIGHT_PWM_LEN 6u
#define VLP_LIGHT_SIN_LEN 8u
#define VLP_LIGHT_MAX_LEN VLP_LIGHT_SIN_LEN
#define VLP_REPORT_LEN 9u
#define VLP_ALIVE_LEN 9u

#define VLP_PWM_FREQ_MIN_HZ 1u
#define VLP_PWM_FREQ_MAX_HZ 100000u
#define VLP_SIN_FREQ_MIN_HZ 1u
#define VLP_SIN_FREQ_MAX_HZ 10000u
#define VLP_LEVEL_MAX_PCT 100u
#define VLP_PHASE_MAX_DEG 359u

/* Values 1..3 are the wire result codes of the fPort 2 report. */
typedef enum {
    VLP_OK = 0,
    VLP_ERR_BAD_LENGTH = 1,
    VLP_ERR_UNKNOWN_MODULATION = 2,
    VLP_ERR_OUT_OF_RANGE = 3,
    VLP_ERR_ARGUMENT = 4 /* NULL pointer or output buffer too small: a caller bug, never on the wire */
} vlp_status_t;

typedef enum {
    VLP_MOD_OFF = 0,
    VLP_MOD_PWM = 1,
    VLP_MOD_SIN = 2
} vlp_modulation_t;

/* The first field that failed, named as in the vectors file. */
typedef enum {
    VLP_FIELD_NONE = 0,
    VLP_FIELD_LENGTH,
    VLP_FIELD_MODULATION,
    VLP_FIELD_FREQUENCY,  /* "frequency_hz" */
    VLP_FIELD_DUTY,       /* "duty_cycle_pct" */
    VLP_FIELD_AMPLITUDE,  /* "amplitude_pct" */
    VLP_FIELD_PHASE,      /* "phase_deg" */
    VLP_FIELD_RESULT,     /* "result" (report) */
    VLP_FIELD_LEVEL,      /* "duty_or_amplitude_pct" (report) */
    VLP_FIELD_BATTERY,    /* alive fields: any value is valid, named for completeness */
    VLP_FIELD_TEMPERATURE,
    VLP_FIELD_UPTIME,
    VLP_FIELD_ACHIEVED
} vlp_field_t;

/* Downlink fPort 10. level_pct is the duty cycle (PWM) or amplitude (sine);
 * phase_deg is 0 unless sine. */
typedef struct {
    uint8_t modulation;
    uint8_t level_pct;
    uint16_t phase_deg;
    uint32_t frequency_hz;
} vlp_light_t;

/* Uplink fPort 2. */
typedef struct {
    uint8_t result; /* 0 applied, else vlp_status_t 1..3 */
    uint8_t modulation;
    uint8_t level_pct;
    uint16_t phase_deg;
    uint32_t achieved_mhz;
} vlp_report_t;

/* Uplink fPort 1. */
typedef struct {
    uint16_t battery_mv;
    int16_t temperature_cc; /* 0.01 degC */
    uint8_t modulation;
    uint32_t uptime_s;
} vlp_alive_t;

/* Range check shared by the downlink parser, the builder and the console.
 * field (may be NULL) receives the first failing field. */
vlp_status_t vlp_light_check(const vlp_light_t *light, vlp_field_t *field);
vlp_status_t vlp_light_parse(const uint8_t *buf, size_t len, vlp_light_t *out, vlp_field_t *field);
vlp_status_t vlp_light_build(const vlp_light_t *light, uint8_t *buf, size_t cap, size_t *out_len);

vlp_status_t vlp_report_check(const vlp_report_t *report, vlp_field_t *field);
vlp_status_t vlp_report_parse(const uint8_t *buf, size_t len, vlp_report_t *out, vlp_field_t *field);
vlp_status_t vlp_report_build(const vlp_report_t *report, uint8_t *buf, size_t cap, size_t *out_len);

vlp_status_t vlp_alive_check(const vlp_alive_t *alive, vlp_field_t *field);
vlp_status_t vlp_alive_parse(const uint8_t *buf, size_t len, vlp_alive_t *out, vlp_field_t *field);
vlp_status_t vlp_alive_build(const vlp_alive_t *alive, uint8_t *buf, size_t cap, size_t *out_len);

/* Names as used in the vectors file ("bad_length", "frequency_hz", "sin"). */
const char *vlp_status_name(vlp_status_t status);
const char *vlp_field_name(vlp_field_t field);
const char *vlp_modulation_name(uint8_t modulation);

#endif
