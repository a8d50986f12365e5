/* A small JSON reader: enough for glconform scenes (RFC 8259 values, UTF-8 text). */
#ifndef SOFTRAST_JSON_H
#define SOFTRAST_JSON_H

#include <stddef.h>

typedef enum { JSON_NULL, JSON_FALSE, JSON_TRUE, JSON_NUMBER, JSON_STRING, JSON_ARRAY, JSON_OBJECT } JsonType;

typedef struct JsonValue {
    JsonType type;
    double number;            /* JSON_NUMBER */
    char *string;             /* JSON_STRING: decoded, NUL-terminated */
    size_t count;             /* JSON_ARRAY, JSON_OBJECT: number of items */
    struct JsonValue *items;  /* JSON_ARRAY items; JSON_OBJECT values */
    char **keys;              /* JSON_OBJECT keys, parallel to items */
} JsonValue;

/* Parse text[0..len). Returns 0 and fills *out, or -1 with a message in err. Free with json_free. */
int json_parse(const char *text, size_t len, JsonValue *out, char *err, size_t errlen);
void json_free(JsonValue *value);

/* The member of an object with this key, or NULL (also when value is not an object). */
const JsonValue *json_get(const JsonValue *object, const char *key);

#endif
