/* A small JSON reader for the test suite (RFC 8259 subset: everything the
 * vectors file can contain; numbers kept as int64 when integral). It exists
 * so the C tests read configs/wire_vectors_v1.json itself at run time. */
#ifndef JSON_MIN_H
#define JSON_MIN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef enum { JSON_NULL, JSON_BOOL, JSON_NUMBER, JSON_STRING, JSON_ARRAY, JSON_OBJECT } json_type_t;

typedef struct {
    json_type_t type;
    const char *key;    /* member name inside an object, else NULL */
    const char *str;    /* unescaped, NUL-terminated (strings) */
    size_t str_len;
    int64_t integer;    /* numbers */
    double number;
    bool is_integer;
    bool boolean;
    int first;          /* first child index or -1 */
    int next;           /* next sibling index or -1 */
    int count;          /* children */
} json_node_t;

typedef struct {
    json_node_t *nodes;
    size_t count, cap;
    char *strings; /* arena for unescaped strings */
    size_t str_used, str_cap;
    const char *error;
    size_t error_at;
} json_doc_t;

/* Parses text into doc (allocates; json_free releases). Root is nodes[0]. */
bool json_parse(json_doc_t *doc, const char *text, size_t len);
void json_free(json_doc_t *doc);

const json_node_t *json_root(const json_doc_t *doc);
const json_node_t *json_get(const json_doc_t *doc, const json_node_t *obj, const char *key);
const json_node_t *json_child(const json_doc_t *doc, const json_node_t *n);   /* first child */
const json_node_t *json_next(const json_doc_t *doc, const json_node_t *n);    /* next sibling */
/* Convenience: string member or NULL; integer member into *out. */
const char *json_get_str(const json_doc_t *doc, const json_node_t *obj, const char *key);
bool json_get_int(const json_doc_t *doc, const json_node_t *obj, const char *key, int64_t *out);

/* Reads a whole file (malloc'd, NUL-terminated); NULL on error. */
char *json_read_file(const char *path, size_t *len);

#endif
