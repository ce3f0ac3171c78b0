/* Host unit tests. Usage: test_fw <path to wire_vectors_v1.json> [-v] */
#include <stdlib.h>
#include <string.h>

#include "tests.h"

json_doc_t V;

int hex_decode(const char *hex, uint8_t *out, size_t cap)
{
    size_t n = strlen(hex), i;

    if (n % 2u != 0 || n / 2u > cap) {
        return -1;
    }
    for (i = 0; i < n / 2u; i++) {
        unsigned v;
        if (sscanf(&hex[2u * i], "%2x", &v) != 1) {
            return -1;
        }
        out[i] = (uint8_t)v;
    }
    return (int)(n / 2u);
}

void hex_encode(const uint8_t *data, size_t len, char *out, size_t cap)
{
    size_t i;

    out[0] = '\0';
    for (i = 0; i < len && 2u * i + 2u < cap; i++) {
        snprintf(&out[2u * i], 3, "%02x", data[i]);
    }
}

vlp_status_t status_from_name(const char *name)
{
    if (name == NULL) return VLP_ERR_ARGUMENT;
    if (strcmp(name, "applied") == 0) return VLP_OK;
    if (strcmp(name, "bad_length") == 0) return VLP_ERR_BAD_LENGTH;
    if (strcmp(name, "unknown_modulation") == 0) return VLP_ERR_UNKNOWN_MODULATION;
    if (strcmp(name, "out_of_range") == 0) return VLP_ERR_OUT_OF_RANGE;
    return VLP_ERR_ARGUMENT;
}

uint8_t modulation_from_name(const char *name)
{
    if (name == NULL) return 0xFF;
    if (strcmp(name, "off") == 0) return VLP_MOD_OFF;
    if (strcmp(name, "pwm") == 0) return VLP_MOD_PWM;
    if (strcmp(name, "sin") == 0) return VLP_MOD_SIN;
    return 0xFF;
}

const json_node_t *vec_section(const char *name) { return json_get(&V, json_root(&V), name); }

const json_node_t *vec_list(const char *section, const char *which)
{
    return json_get(&V, vec_section(section), which);
}

int main(int argc, char **argv)
{
    size_t len = 0;
    char *text;
    int i;

    for (i = 2; i < argc; i++) {
        if (strcmp(argv[i], "-v") == 0) {
            H.verbose = true;
        }
    }
    if (argc < 2) {
        fprintf(stderr, "usage: %s wire_vectors_v1.json [-v]\n", argv[0]);
        return 2;
    }
    text = json_read_file(argv[1], &len);
    if (text == NULL) {
        fprintf(stderr, "cannot read %s\n", argv[1]);
        return 2;
    }
    if (!json_parse(&V, text, len)) {
        fprintf(stderr, "%s: JSON error at byte %zu: %s\n", argv[1], V.error_at, V.error);
        return 2;
    }
    test_protocol();
    test_signal();
    test_console();
    test_app();
    test_hostlib();
    json_free(&V);
    free(text);
    return harness_finish();
}
