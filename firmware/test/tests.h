#ifndef TESTS_H
#define TESTS_H

#include <stddef.h>
#include <stdint.h>

#include "harness.h"
#include "json_min.h"
#include "vlp_protocol.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* The vectors document, loaded once by test_main from the path given. */
extern json_doc_t V;

/* Lowercase hex to bytes; returns the byte count or -1. */
int hex_decode(const char *hex, uint8_t *out, size_t cap);
void hex_encode(const uint8_t *data, size_t len, char *out, size_t cap);

vlp_status_t status_from_name(const char *name);
uint8_t modulation_from_name(const char *name);

/* The section (e.g. "downlink_light_config") and its "valid"/"invalid" arrays. */
const json_node_t *vec_section(const char *name);
const json_node_t *vec_list(const char *section, const char *which);

void test_protocol(void);
void test_signal(void);
void test_console(void);
void test_app(void);
void test_hostlib(void);

#endif
