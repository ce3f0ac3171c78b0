/*
 * libvlpfw: the node firmware's app logic on the host port, for the virtual
 * testbed (Python ctypes) and other host tools. Each vlp_host_node_t is an
 * independent simulated node (own board, link and app state). All functions
 * return negative numbers for caller errors (VLP_HOST_E*), never abort.
 * See firmware/README.md, "Host library".
 */
#ifndef VLP_HOST_H
#define VLP_HOST_H

#include <stddef.h>
#include <stdint.h>

#if defined(__GNUC__)
#define VLP_HOST_API __attribute__((visibility("default")))
#else
#define VLP_HOST_API
#endif

#define VLP_HOST_ABI_VERSION 1u

#define VLP_HOST_EARG (-1)    /* NULL pointer or bad argument */
#define VLP_HOST_ESPACE (-2)  /* output buffer too small */
#define VLP_HOST_ENOREPORT (-3) /* the node did not send a report (link refused it) */

typedef struct vlp_host_node vlp_host_node_t;

/* What the simulated hardware does now. Fixed layout (ctypes mirrors it). */
typedef struct {
    uint32_t struct_size;    /* sizeof(vlp_host_signal_t), for ABI checks */
    uint8_t modulation;      /* 0 off, 1 PWM, 2 sine */
    uint8_t mux;             /* PA9: 0 PWM path, 1 DAC path */
    uint8_t level_pct;       /* requested duty (PWM) or amplitude (sine) */
    uint8_t pb12_hiz;        /* 1 while PB12 is high impedance */
    uint16_t phase_deg;      /* requested phase (sine) */
    uint16_t psc;            /* TIM21 (PWM) or TIM6 (sine) prescaler */
    uint16_t arr;            /* TIM21 or TIM6 auto-reload */
    uint16_t ccr;            /* TIM21 CCR2 (PWM) */
    uint16_t table_len;      /* DMA table length N (sine) */
    uint16_t table_cycles;   /* sine periods in the table (sine) */
    uint32_t frequency_hz;   /* requested */
    uint32_t achieved_mhz;   /* from the register values at 32 MHz, as reported on fPort 2 */
    uint32_t duty_permyriad; /* CCR2 / (ARR+1) in 0.01 % (PWM) */
    uint32_t sample_rate_hz; /* DAC updates per second (sine) */
    uint32_t clock_hz;       /* timer clock */
} vlp_host_signal_t;

VLP_HOST_API uint32_t vlp_host_abi_version(void);
VLP_HOST_API uint32_t vlp_host_signal_size(void);

/* alive_period_s: 0 disables alive uplinks. joined: start joined (1) or not. */
VLP_HOST_API vlp_host_node_t *vlp_host_node_new(uint32_t alive_period_s, int joined);
VLP_HOST_API void vlp_host_node_free(vlp_host_node_t *node);

/* Feeds one downlink. For fPort 10 the node answers with an fPort 2 report,
 * copied to report[0..*report_len); the return value is its result byte
 * (0 applied, 1 bad length, 2 unknown modulation, 3 out of range). Other
 * ports are ignored by the node: returns 0 with *report_len = 0. */
VLP_HOST_API int vlp_host_downlink(vlp_host_node_t *node, uint8_t fport, const uint8_t *data, size_t len,
                                   uint8_t *report, size_t report_cap, size_t *report_len);

/* Runs one console line (as typed on USART2, without end-of-line); returns
 * the console status (0 ok, see console.h). The output is in the trace. */
VLP_HOST_API int vlp_host_console(vlp_host_node_t *node, const char *line, size_t len);

VLP_HOST_API int vlp_host_signal(const vlp_host_node_t *node, vlp_host_signal_t *out);

/* Copies the DAC table (sine only); returns the number of samples copied,
 * 0 when the DAC is stopped, or VLP_HOST_ESPACE. */
VLP_HOST_API int vlp_host_dac_table(const vlp_host_node_t *node, uint16_t *out, size_t cap);

/* Advances simulated time by ms (in steps of at most 1 s, running the main
 * loop each step: alive uplinks fall due). Returns 0. */
VLP_HOST_API int vlp_host_advance(vlp_host_node_t *node, uint32_t ms);

VLP_HOST_API int vlp_host_set_joined(vlp_host_node_t *node, int joined);
VLP_HOST_API int vlp_host_set_sensors(vlp_host_node_t *node, uint16_t vdda_mv, int16_t temp_cc);

/* Pops the oldest uplink the node sent (fPort 1 alive, fPort 2 reports that
 * vlp_host_downlink did not already take). Returns 1 and fills the outputs,
 * 0 when none is queued. */
VLP_HOST_API int vlp_host_pop_uplink(vlp_host_node_t *node, uint8_t *fport, uint8_t *buf, size_t cap,
                                     size_t *len);

/* Moves the trace (USART2 output) into buf, NUL-terminated; returns the
 * number of characters, at most cap-1; call again until it returns 0. */
VLP_HOST_API int vlp_host_read_trace(vlp_host_node_t *node, char *buf, size_t cap);

/* Uptime in ms of the simulated node. */
VLP_HOST_API uint64_t vlp_host_uptime_ms(const vlp_host_node_t *node);

#endif
