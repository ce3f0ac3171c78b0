#include "json_min.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    json_doc_t *doc;
    const char *s;
    size_t len;
    size_t pos;
    int depth;
} parser_t;

#define MAX_DEPTH 64

static bool err(parser_t *p, const char *msg)
{
    if (p->doc->error == NULL) {
        p->doc->error = msg;
        p->doc->error_at = p->pos;
    }
    return false;
}

static void skip_ws(parser_t *p)
{
    while (p->pos < p->len) {
        char c = p->s[p->pos];
        if (c != ' ' && c != '\t' && c != '\n' && c != '\r') {
            break;
        }
        p->pos++;
    }
}

static int new_node(parser_t *p, json_type_t type)
{
    json_doc_t *d = p->doc;

    if (d->count == d->cap) {
        size_t cap = d->cap ? d->cap * 2u : 256u;
        json_node_t *n = realloc(d->nodes, cap * sizeof(*n));
        if (n == NULL) {
            return -1;
        }
        d->nodes = n;
        d->cap = cap;
    }
    memset(&d->nodes[d->count], 0, sizeof(json_node_t));
    d->nodes[d->count].type = type;
    d->nodes[d->count].first = -1;
    d->nodes[d->count].next = -1;
    return (int)d->count++;
}

/* Strings go to an arena sized up front (unescaped text is never longer
 * than the input), so pointers into it stay valid. */
static char *arena_put(parser_t *p, size_t n)
{
    json_doc_t *d = p->doc;
    char *at;

    if (d->str_used + n > d->str_cap) {
        return NULL;
    }
    at = &d->strings[d->str_used];
    d->str_used += n;
    return at;
}

static int hexval(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

static bool parse_string(parser_t *p, const char **out, size_t *out_len)
{
    size_t start, n = 0;
    char *dst;

    if (p->pos >= p->len || p->s[p->pos] != '"') {
        return err(p, "expected string");
    }
    p->pos++;
    start = p->pos;
    dst = arena_put(p, 0);
    if (dst == NULL) {
        return err(p, "arena");
    }
    while (p->pos < p->len && p->s[p->pos] != '"') {
        unsigned char c = (unsigned char)p->s[p->pos++];
        if (c < 0x20) {
            return err(p, "control character in string");
        }
        if (c == '\\') {
            char e;
            if (p->pos >= p->len) {
                return err(p, "truncated escape");
            }
            e = p->s[p->pos++];
            switch (e) {
            case '"': dst[n++] = '"'; break;
            case '\\': dst[n++] = '\\'; break;
            case '/': dst[n++] = '/'; break;
            case 'b': dst[n++] = '\b'; break;
            case 'f': dst[n++] = '\f'; break;
            case 'n': dst[n++] = '\n'; break;
            case 'r': dst[n++] = '\r'; break;
            case 't': dst[n++] = '\t'; break;
            case 'u': {
                unsigned cp = 0;
                int i;
                if (p->pos + 4 > p->len) {
                    return err(p, "truncated \\u");
                }
                for (i = 0; i < 4; i++) {
                    int h = hexval(p->s[p->pos++]);
                    if (h < 0) {
                        return err(p, "bad \\u");
                    }
                    cp = cp * 16u + (unsigned)h;
                }
                /* Surrogates are not needed by the vectors; encode the BMP only. */
                if (cp < 0x80) {
                    dst[n++] = (char)cp;
                } else if (cp < 0x800) {
                    dst[n++] = (char)(0xC0 | (cp >> 6));
                    dst[n++] = (char)(0x80 | (cp & 0x3F));
                } else {
                    dst[n++] = (char)(0xE0 | (cp >> 12));
                    dst[n++] = (char)(0x80 | ((cp >> 6) & 0x3F));
                    dst[n++] = (char)(0x80 | (cp & 0x3F));
                }
                break;
            }
            default: return err(p, "bad escape");
            }
        } else {
            dst[n++] = (char)c;
        }
    }
    (void)start;
    if (p->pos >= p->len) {
        return err(p, "unterminated string");
    }
    p->pos++;
    dst[n++] = '\0';
    p->doc->str_used += n;
    *out = dst;
    *out_len = n - 1;
    return true;
}

static bool parse_value(parser_t *p, int *out);

static bool parse_container(parser_t *p, int idx, bool object)
{
    char close = object ? '}' : ']';
    int last = -1;

    p->pos++;
    skip_ws(p);
    if (p->pos < p->len && p->s[p->pos] == close) {
        p->pos++;
        return true;
    }
    for (;;) {
        const char *key = NULL;
        size_t key_len = 0;
        int child;

        skip_ws(p);
        if (object) {
            if (!parse_string(p, &key, &key_len)) {
                return false;
            }
            skip_ws(p);
            if (p->pos >= p->len || p->s[p->pos] != ':') {
                return err(p, "expected ':'");
            }
            p->pos++;
        }
        if (!parse_value(p, &child)) {
            return false;
        }
        p->doc->nodes[child].key = key;
        if (last < 0) {
            p->doc->nodes[idx].first = child;
        } else {
            p->doc->nodes[last].next = child;
        }
        last = child;
        p->doc->nodes[idx].count++;
        skip_ws(p);
        if (p->pos < p->len && p->s[p->pos] == ',') {
            p->pos++;
            continue;
        }
        if (p->pos < p->len && p->s[p->pos] == close) {
            p->pos++;
            return true;
        }
        return err(p, object ? "expected ',' or '}'" : "expected ',' or ']'");
    }
}

static bool literal(parser_t *p, const char *word)
{
    size_t n = strlen(word);

    if (p->len - p->pos < n || memcmp(&p->s[p->pos], word, n) != 0) {
        return err(p, "bad literal");
    }
    p->pos += n;
    return true;
}

static bool parse_number(parser_t *p, int idx)
{
    size_t start = p->pos;
    bool integral = true;
    char buf[64];
    json_node_t *n;

    if (p->pos < p->len && p->s[p->pos] == '-') {
        p->pos++;
    }
    if (p->pos >= p->len || p->s[p->pos] < '0' || p->s[p->pos] > '9') {
        return err(p, "bad number");
    }
    while (p->pos < p->len) {
        char c = p->s[p->pos];
        if (c >= '0' && c <= '9') {
            p->pos++;
        } else if (c == '.' || c == 'e' || c == 'E' || c == '+' || c == '-') {
            integral = false;
            p->pos++;
        } else {
            break;
        }
    }
    if (p->pos - start >= sizeof(buf)) {
        return err(p, "number too long");
    }
    memcpy(buf, &p->s[start], p->pos - start);
    buf[p->pos - start] = '\0';
    n = &p->doc->nodes[idx];
    n->number = strtod(buf, NULL);
    n->is_integer = integral;
    if (integral) {
        n->integer = strtoll(buf, NULL, 10);
    }
    return true;
}

static bool parse_value(parser_t *p, int *out)
{
    int idx;
    char c;

    skip_ws(p);
    if (p->pos >= p->len) {
        return err(p, "unexpected end");
    }
    if (++p->depth > MAX_DEPTH) {
        return err(p, "too deep");
    }
    c = p->s[p->pos];
    switch (c) {
    case '{': idx = new_node(p, JSON_OBJECT); break;
    case '[': idx = new_node(p, JSON_ARRAY); break;
    case '"': idx = new_node(p, JSON_STRING); break;
    case 't':
    case 'f': idx = new_node(p, JSON_BOOL); break;
    case 'n': idx = new_node(p, JSON_NULL); break;
    default: idx = new_node(p, JSON_NUMBER); break;
    }
    if (idx < 0) {
        return err(p, "out of memory");
    }
    *out = idx;
    switch (c) {
    case '{':
    case '[':
        if (!parse_container(p, idx, c == '{')) {
            return false;
        }
        break;
    case '"': {
        const char *s;
        size_t n;
        if (!parse_string(p, &s, &n)) {
            return false;
        }
        p->doc->nodes[idx].str = s;
        p->doc->nodes[idx].str_len = n;
        break;
    }
    case 't': p->doc->nodes[idx].boolean = true; if (!literal(p, "true")) return false; break;
    case 'f': if (!literal(p, "false")) return false; break;
    case 'n': if (!literal(p, "null")) return false; break;
    default:
        if (!parse_number(p, idx)) {
            return false;
        }
    }
    p->depth--;
    return true;
}

bool json_parse(json_doc_t *doc, const char *text, size_t len)
{
    parser_t p = {doc, text, len, 0, 0};
    int root;

    memset(doc, 0, sizeof(*doc));
    doc->str_cap = len + 1u;
    doc->strings = malloc(doc->str_cap);
    if (doc->strings == NULL) {
        return err(&p, "out of memory");
    }
    if (!parse_value(&p, &root)) {
        return false;
    }
    skip_ws(&p);
    if (p.pos != len) {
        return err(&p, "trailing characters");
    }
    return true;
}

void json_free(json_doc_t *doc)
{
    free(doc->nodes);
    free(doc->strings);
    memset(doc, 0, sizeof(*doc));
}

const json_node_t *json_root(const json_doc_t *doc) { return doc->count ? &doc->nodes[0] : NULL; }

const json_node_t *json_child(const json_doc_t *doc, const json_node_t *n)
{
    return (n == NULL || n->first < 0) ? NULL : &doc->nodes[n->first];
}

const json_node_t *json_next(const json_doc_t *doc, const json_node_t *n)
{
    return (n == NULL || n->next < 0) ? NULL : &doc->nodes[n->next];
}

const json_node_t *json_get(const json_doc_t *doc, const json_node_t *obj, const char *key)
{
    const json_node_t *c;

    if (obj == NULL || obj->type != JSON_OBJECT) {
        return NULL;
    }
    for (c = json_child(doc, obj); c != NULL; c = json_next(doc, c)) {
        if (c->key != NULL && strcmp(c->key, key) == 0) {
            return c;
        }
    }
    return NULL;
}

const char *json_get_str(const json_doc_t *doc, const json_node_t *obj, const char *key)
{
    const json_node_t *n = json_get(doc, obj, key);
    return (n != NULL && n->type == JSON_STRING) ? n->str : NULL;
}

bool json_get_int(const json_doc_t *doc, const json_node_t *obj, const char *key, int64_t *out)
{
    const json_node_t *n = json_get(doc, obj, key);

    if (n == NULL || n->type != JSON_NUMBER || !n->is_integer) {
        return false;
    }
    *out = n->integer;
    return true;
}

char *json_read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    char *buf = NULL;
    long size;

    if (f == NULL) {
        return NULL;
    }
    if (fseek(f, 0, SEEK_END) == 0 && (size = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0) {
        buf = malloc((size_t)size + 1u);
        if (buf != NULL && fread(buf, 1, (size_t)size, f) == (size_t)size) {
            buf[size] = '\0';
            *len = (size_t)size;
        } else {
            free(buf);
            buf = NULL;
        }
    }
    fclose(f);
    return buf;
}
