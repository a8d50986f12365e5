/* A small recursive-descent JSON reader. Depth is limited so that hostile input cannot overflow the stack. */
#include "json.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_DEPTH 64

typedef struct {
    const char *p, *end;
    char *err;
    size_t errlen;
} Parser;

static int fail(Parser *ps, const char *what) {
    if (ps->err && ps->errlen && ps->err[0] == '\0')
        snprintf(ps->err, ps->errlen, "%s", what);
    return -1;
}

static void skip_space(Parser *ps) {
    while (ps->p < ps->end && (*ps->p == ' ' || *ps->p == '\t' || *ps->p == '\n' || *ps->p == '\r')) ps->p++;
}

static int literal(Parser *ps, const char *word) {
    size_t n = strlen(word);
    if ((size_t)(ps->end - ps->p) < n || memcmp(ps->p, word, n) != 0) return fail(ps, "invalid literal");
    ps->p += n;
    return 0;
}

static void put_utf8(char *out, size_t *n, unsigned long cp) {
    if (cp < 0x80) out[(*n)++] = (char)cp;
    else if (cp < 0x800) { out[(*n)++] = (char)(0xC0 | (cp >> 6)); out[(*n)++] = (char)(0x80 | (cp & 0x3F)); }
    else if (cp < 0x10000) {
        out[(*n)++] = (char)(0xE0 | (cp >> 12)); out[(*n)++] = (char)(0x80 | ((cp >> 6) & 0x3F));
        out[(*n)++] = (char)(0x80 | (cp & 0x3F));
    } else {
        out[(*n)++] = (char)(0xF0 | (cp >> 18)); out[(*n)++] = (char)(0x80 | ((cp >> 12) & 0x3F));
        out[(*n)++] = (char)(0x80 | ((cp >> 6) & 0x3F)); out[(*n)++] = (char)(0x80 | (cp & 0x3F));
    }
}

static int hex4(Parser *ps, unsigned long *cp) {
    *cp = 0;
    for (int i = 0; i < 4; i++, ps->p++) {
        if (ps->p >= ps->end) return fail(ps, "truncated \\u escape");
        char c = *ps->p;
        int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
        if (d < 0) return fail(ps, "bad \\u escape");
        *cp = *cp * 16 + (unsigned long)d;
    }
    return 0;
}

static int parse_string(Parser *ps, char **out) {
    ps->p++; /* opening quote */
    /* Decoded text is never longer than the source. */
    const char *start = ps->p;
    while (ps->p < ps->end && *ps->p != '"') ps->p += (*ps->p == '\\') ? 2 : 1;
    if (ps->p >= ps->end) return fail(ps, "unterminated string");
    size_t cap = (size_t)(ps->p - start) + 1, n = 0;
    char *s = malloc(cap + 4);
    if (!s) return fail(ps, "out of memory");
    ps->p = start;
    while (*ps->p != '"') {
        char c = *ps->p++;
        if ((unsigned char)c < 0x20) { free(s); return fail(ps, "control character in string"); }
        if (c != '\\') { s[n++] = c; continue; }
        char e = *ps->p++;
        unsigned long cp;
        switch (e) {
        case '"': s[n++] = '"'; break;
        case '\\': s[n++] = '\\'; break;
        case '/': s[n++] = '/'; break;
        case 'b': s[n++] = '\b'; break;
        case 'f': s[n++] = '\f'; break;
        case 'n': s[n++] = '\n'; break;
        case 'r': s[n++] = '\r'; break;
        case 't': s[n++] = '\t'; break;
        case 'u':
            if (hex4(ps, &cp)) { free(s); return -1; }
            if (cp >= 0xD800 && cp < 0xDC00 && ps->end - ps->p >= 6 && ps->p[0] == '\\' && ps->p[1] == 'u') {
                unsigned long lo;
                ps->p += 2;
                if (hex4(ps, &lo)) { free(s); return -1; }
                cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
            }
            put_utf8(s, &n, cp);
            break;
        default: free(s); return fail(ps, "bad escape in string");
        }
    }
    ps->p++; /* closing quote */
    s[n] = '\0';
    *out = s;
    return 0;
}

static int parse_number(Parser *ps, double *out) {
    const char *q = ps->p;
    if (q < ps->end && *q == '-') q++;
    if (q >= ps->end || *q < '0' || *q > '9') return fail(ps, "invalid number");
    while (q < ps->end && ((*q >= '0' && *q <= '9') || *q == '.' || *q == 'e' || *q == 'E' || *q == '+' || *q == '-')) q++;
    char buf[64];
    size_t n = (size_t)(q - ps->p);
    if (n >= sizeof buf) return fail(ps, "number too long");
    memcpy(buf, ps->p, n);
    buf[n] = '\0';
    char *stop;
    *out = strtod(buf, &stop);
    if (*stop != '\0') return fail(ps, "invalid number");
    ps->p = q;
    return 0;
}

static int parse_value(Parser *ps, JsonValue *v, int depth);

static int grow(JsonValue *v, size_t *cap, int with_keys) {
    if (v->count < *cap) return 0;
    size_t ncap = *cap ? *cap * 2 : 4;
    JsonValue *items = realloc(v->items, ncap * sizeof *items);
    if (!items) return -1;
    v->items = items;
    if (with_keys) {
        char **keys = realloc(v->keys, ncap * sizeof *keys);
        if (!keys) return -1;
        v->keys = keys;
    }
    *cap = ncap;
    return 0;
}

static int parse_container(Parser *ps, JsonValue *v, int depth, int object) {
    char close = object ? '}' : ']';
    size_t cap = 0;
    v->type = object ? JSON_OBJECT : JSON_ARRAY;
    ps->p++;
    skip_space(ps);
    if (ps->p < ps->end && *ps->p == close) { ps->p++; return 0; }
    for (;;) {
        if (grow(v, &cap, object)) return fail(ps, "out of memory");
        JsonValue *item = &v->items[v->count];
        memset(item, 0, sizeof *item);
        if (object) {
            skip_space(ps);
            if (ps->p >= ps->end || *ps->p != '"') return fail(ps, "expected a string key");
            if (parse_string(ps, &v->keys[v->count])) return -1;
            skip_space(ps);
            if (ps->p >= ps->end || *ps->p != ':') { free(v->keys[v->count]); return fail(ps, "expected ':'"); }
            ps->p++;
        }
        v->count++;
        if (parse_value(ps, item, depth + 1)) return -1;
        skip_space(ps);
        if (ps->p < ps->end && *ps->p == ',') { ps->p++; continue; }
        if (ps->p < ps->end && *ps->p == close) { ps->p++; return 0; }
        return fail(ps, object ? "expected ',' or '}'" : "expected ',' or ']'");
    }
}

static int parse_value(Parser *ps, JsonValue *v, int depth) {
    if (depth > MAX_DEPTH) return fail(ps, "nested too deeply");
    skip_space(ps);
    if (ps->p >= ps->end) return fail(ps, "unexpected end of input");
    switch (*ps->p) {
    case 'n': v->type = JSON_NULL; return literal(ps, "null");
    case 't': v->type = JSON_TRUE; return literal(ps, "true");
    case 'f': v->type = JSON_FALSE; return literal(ps, "false");
    case '"': v->type = JSON_STRING; return parse_string(ps, &v->string);
    case '[': return parse_container(ps, v, depth, 0);
    case '{': return parse_container(ps, v, depth, 1);
    default: v->type = JSON_NUMBER; return parse_number(ps, &v->number);
    }
}

int json_parse(const char *text, size_t len, JsonValue *out, char *err, size_t errlen) {
    Parser ps = {text, text + len, err, errlen};
    if (err && errlen) err[0] = '\0';
    memset(out, 0, sizeof *out);
    if (parse_value(&ps, out, 0) == 0) {
        skip_space(&ps);
        if (ps.p == ps.end) return 0;
        fail(&ps, "trailing characters after the JSON value");
    }
    if (err && errlen) {
        size_t used = strlen(err);
        snprintf(err + used, errlen - used, " at byte %ld", (long)(ps.p - text));
    }
    json_free(out);
    return -1;
}

void json_free(JsonValue *v) {
    for (size_t i = 0; i < v->count; i++) {
        json_free(&v->items[i]);
        if (v->keys) free(v->keys[i]);
    }
    free(v->items);
    free(v->keys);
    free(v->string);
    memset(v, 0, sizeof *v);
}

const JsonValue *json_get(const JsonValue *object, const char *key) {
    if (!object || object->type != JSON_OBJECT) return NULL;
    for (size_t i = 0; i < object->count; i++)
        if (strcmp(object->keys[i], key) == 0) return &object->items[i];
    return NULL;
}
