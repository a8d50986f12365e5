/*
 * softrast: a small software rasterizer that speaks the glconform adapter protocol, version 4.
 *
 *   softrast [--no-serve] --describe   print what it is (JSON)
 *   softrast < request > image         render one scene; the image is raw RGBA8 with a GLCR header
 *   softrast --serve                   one request after another in, one length-prefixed image per request out
 *
 * A request is a binary request (a one-line JSON header naming where each vertex array lies in the binary
 * payload that follows it: docs/adapter-protocol.md section 2.1) or, as in versions 1 and 2, a scene's JSON with its
 * vertex arrays inline (so `softrast < scene.json` works on glconform's scene files). In serve mode a request with
 * a shared_memory field (version 4, section 3.1) has its payload in the shared memory glconform passed down
 * (GLCONFORM_SHARED_MEMORY_FD), and softrast draws the image straight into that memory.
 *
 * It makes the choices small rasterizers commonly make, not the ones GL's rules require:
 *   - vertices are snapped to 1/16 pixel (round to nearest), then
 *   - lines: Bresenham between the pixels containing the endpoints, both endpoints drawn;
 *   - triangles: float edge functions at pixel centres, a pixel is inside when all three are >= 0, so a centre
 *     exactly on an edge shared by two triangles is drawn by both;
 *   - colours interpolate linearly in window space (no perspective correction); flat shading uses the last vertex;
 *   - no clipping: a primitive with a vertex at w <= 0 or more than 2^20 pixels away is dropped;
 *     no depth test, no lighting, no wide lines.
 */
#define _POSIX_C_SOURCE 200809L /* mmap, fstat: version 4's shared memory */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>

#include "json.h"

#define SNAP 16.0          /* 4 subpixel bits */
#define MAX_SIZE 8192
#define GUARD 1048576.0    /* |window coordinate| beyond which a vertex's primitives are dropped */
#define MAX_PAYLOAD 2147483648.0 /* bytes of binary payload accepted in one request */

typedef struct { double m[4][4]; } Mat4;
typedef struct { double x, y; int ok; double c[4]; } Vertex; /* window coordinates, colour */

typedef struct {
    int width, height, flat, additive;
    uint8_t *pixels; /* RGBA8, row 0 = bottom row */
} Target;

/* The binary payload of a version-3 request (size 0 for a JSON-only request). */
typedef struct { const uint8_t *data; size_t size; } Payload;

/* Version 4: the shared memory glconform gives a server (fd -1: none), mapped at the size its last request
 * announced. */
typedef struct { int fd; uint8_t *map; size_t size; } Shared;

static char error[512];

static int bad(const char *field, const char *expected) {
    snprintf(error, sizeof error, "scene field %s: expected %s", field, expected);
    return -1;
}

static const char *DESCRIBE =
    "{\"protocol\": 4, \"name\": \"softrast\", \"vendor\": \"glconform examples\","
    " \"renderer\": \"softrast (C; Bresenham lines, inclusive float edge functions)\", \"version\": \"1.2\","
    " \"subpixel_bits\": 4, \"alpha_bits\": 8,"
    " \"features\": [\"lines\", \"line_loops\", \"triangles\", \"flat_shading\", \"additive_blend\"],"
    " \"serve\": %s, \"shared_memory\": %s}\n";

/* ------------------------------------------------------------------------------------------------ scene reading */

static int get_number(const JsonValue *v, double *out) {
    if (!v || v->type != JSON_NUMBER) return -1;
    *out = v->number;
    return 0;
}

/* A vector of 2 to n numbers, padded from pad[] (GL's (x, y) -> (x, y, 0, 1)). */
static int get_vector(const JsonValue *v, double *out, size_t n, const double *pad) {
    if (!v || v->type != JSON_ARRAY || v->count < 2 || v->count > n) return -1;
    for (size_t i = 0; i < n; i++) {
        if (i < v->count) { if (get_number(&v->items[i], &out[i])) return -1; }
        else out[i] = pad[i];
    }
    return 0;
}

static int get_matrix(const JsonValue *scene, const char *key, Mat4 *out) {
    const JsonValue *v = json_get(scene, key);
    static const double none[4] = {0, 0, 0, 0};
    memset(out, 0, sizeof *out);
    if (!v || v->type == JSON_NULL) { for (int i = 0; i < 4; i++) out->m[i][i] = 1; return 0; }
    if (v->type != JSON_ARRAY || v->count != 4) return bad(key, "4 rows of 4 numbers");
    for (int r = 0; r < 4; r++)
        if (v->items[r].type != JSON_ARRAY || v->items[r].count != 4 || get_vector(&v->items[r], out->m[r], 4, none))
            return bad(key, "4 rows of 4 numbers");
    return 0;
}

/* An integer-valued number in [lo, hi]. */
static int get_integer(const JsonValue *v, double lo, double hi, double *out) {
    return get_number(v, out) || *out != floor(*out) || *out < lo || *out > hi ? -1 : 0;
}

/* IEEE 754 binary64, little-endian, whatever this machine's byte order. */
static double f64le(const uint8_t *p) {
    uint64_t u = 0;
    for (int i = 7; i >= 0; i--) u = u << 8 | p[i];
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}

/* A version-3 array descriptor {"offset": B, "type": "float64", "components": C} for count vertices: on success
 * *out is the attribute's first byte in the payload. Each problem names its field. */
static int get_binary(const JsonValue *desc, const char *name, size_t index, size_t count, size_t components,
                      const Payload *payload, const uint8_t **out) {
    char field[96], expected[160];
    double offset, c;
    snprintf(field, sizeof field, "draws[%zu].%s", index, name);
    if (desc->type != JSON_OBJECT) return bad(field, "a list of vectors or an array descriptor");
    snprintf(field, sizeof field, "draws[%zu].%s.type", index, name);
    const JsonValue *type = json_get(desc, "type");
    if (!type || type->type != JSON_STRING || strcmp(type->string, "float64") != 0) return bad(field, "\"float64\"");
    snprintf(field, sizeof field, "draws[%zu].%s.components", index, name);
    snprintf(expected, sizeof expected, "%zu", components);
    if (get_number(json_get(desc, "components"), &c) || c != (double)components) return bad(field, expected);
    snprintf(field, sizeof field, "draws[%zu].%s.offset", index, name);
    if (get_integer(json_get(desc, "offset"), 0, MAX_PAYLOAD, &offset) || fmod(offset, 8) != 0)
        return bad(field, "a byte offset, a multiple of 8");
    size_t bytes = count * components * 8;
    if ((size_t)offset > payload->size || bytes > payload->size - (size_t)offset) {
        snprintf(expected, sizeof expected, "%zu vertices x %zu float64 from byte %.0f within the payload's %zu "
                 "bytes", count, components, offset, payload->size);
        return bad(field, expected);
    }
    *out = payload->data + (size_t)offset;
    return 0;
}

/* components numbers of vertex i from a binary attribute, padded from pad[] to 4; all must be finite. */
static int binary_vector(const uint8_t *at, size_t i, size_t components, double *out, const double *pad) {
    for (size_t k = 0; k < 4; k++) {
        out[k] = k < components ? f64le(at + 8 * (i * components + k)) : pad[k];
        if (!isfinite(out[k])) return -1;
    }
    return 0;
}

static void transform(const Mat4 *a, const double v[4], double out[4]) {
    for (int r = 0; r < 4; r++)
        out[r] = a->m[r][0] * v[0] + a->m[r][1] * v[1] + a->m[r][2] * v[2] + a->m[r][3] * v[3];
}

static double snap(double v) { return floor(v * SNAP + 0.5) / SNAP; }

/* ------------------------------------------------------------------------------------------------ fragments */

static void plot(Target *t, int x, int y, const double c[4]) {
    if (x < 0 || y < 0 || x >= t->width || y >= t->height) return;
    uint8_t *p = t->pixels + 4 * ((size_t)y * t->width + x);
    for (int i = 0; i < 4; i++) {
        double v = c[i] < 0 ? 0 : c[i] > 1 ? 1 : c[i];
        int q = (int)(v * 255.0 + 0.5);
        p[i] = (uint8_t)(t->additive ? (p[i] + q > 255 ? 255 : p[i] + q) : q);
    }
}

/* Bresenham (all octants) from the pixel holding a to the pixel holding b, both drawn. */
static void draw_line(Target *t, const Vertex *a, const Vertex *b) {
    if (!a->ok || !b->ok) return;
    int x0 = (int)floor(a->x), y0 = (int)floor(a->y), x1 = (int)floor(b->x), y1 = (int)floor(b->y);
    int dx = abs(x1 - x0), sx = x0 < x1 ? 1 : -1;
    int dy = -abs(y1 - y0), sy = y0 < y1 ? 1 : -1;
    int err = dx + dy, steps = dx > -dy ? dx : -dy;
    for (int i = 0;; i++) {
        double c[4], s = steps ? (double)i / steps : 0.0;
        for (int k = 0; k < 4; k++) c[k] = t->flat ? b->c[k] : a->c[k] + s * (b->c[k] - a->c[k]);
        plot(t, x0, y0, c);
        if (x0 == x1 && y0 == y1) break;
        int e2 = 2 * err;
        if (e2 >= dy) { err += dy; x0 += sx; }
        if (e2 <= dx) { err += dx; y0 += sy; }
    }
}

static double edge(const Vertex *a, const Vertex *b, double px, double py) {
    return (b->x - a->x) * (py - a->y) - (b->y - a->y) * (px - a->x);
}

/* Point sampling at pixel centres with an inclusive test on every edge (no tie rule). */
static void draw_triangle(Target *t, const Vertex *v0, const Vertex *v1, const Vertex *v2) {
    if (!v0->ok || !v1->ok || !v2->ok) return;
    double area = edge(v0, v1, v2->x, v2->y);
    if (area == 0) return;
    double sign = area < 0 ? -1.0 : 1.0;
    int x_lo = (int)floor(fmin(v0->x, fmin(v1->x, v2->x))), x_hi = (int)ceil(fmax(v0->x, fmax(v1->x, v2->x)));
    int y_lo = (int)floor(fmin(v0->y, fmin(v1->y, v2->y))), y_hi = (int)ceil(fmax(v0->y, fmax(v1->y, v2->y)));
    if (x_lo < 0) x_lo = 0;
    if (y_lo < 0) y_lo = 0;
    if (x_hi > t->width - 1) x_hi = t->width - 1;
    if (y_hi > t->height - 1) y_hi = t->height - 1;
    for (int y = y_lo; y <= y_hi; y++) {
        for (int x = x_lo; x <= x_hi; x++) {
            double px = x + 0.5, py = y + 0.5;
            double w0 = sign * edge(v1, v2, px, py), w1 = sign * edge(v2, v0, px, py), w2 = sign * edge(v0, v1, px, py);
            if (w0 < 0 || w1 < 0 || w2 < 0) continue;
            double c[4], total = sign * area;
            for (int k = 0; k < 4; k++)
                c[k] = t->flat ? v2->c[k] : (w0 * v0->c[k] + w1 * v1->c[k] + w2 * v2->c[k]) / total;
            plot(t, x, y, c);
        }
    }
}

/* The vertex count of a draw: its "count" (version 3), else the length of its inline positions list. */
static int vertex_count(const JsonValue *draw, const JsonValue *pos, size_t index, size_t *n) {
    char field[64];
    double count;
    if (pos && pos->type == JSON_ARRAY) {
        *n = pos->count;
        snprintf(field, sizeof field, "draws[%zu].positions", index);
        return *n ? 0 : bad(field, "a list of positions");
    }
    snprintf(field, sizeof field, "draws[%zu].count", index);
    if (get_integer(json_get(draw, "count"), 1, MAX_PAYLOAD / 32, &count)) return bad(field, "a vertex count, 1 or more");
    *n = (size_t)count;
    return 0;
}

/* Window coordinates and colours of a draw's vertices, from inline JSON lists or the binary payload. */
static int read_vertices(Target *t, const JsonValue *draw, const Mat4 *mvp, size_t index, const Payload *payload,
                         Vertex **vertices, size_t *count) {
    char field[64];
    const JsonValue *pos = json_get(draw, "positions"), *col = json_get(draw, "colors"), *nor = json_get(draw, "normals");
    const uint8_t *pos_bin = NULL, *col_bin = NULL, *nor_bin = NULL;
    size_t n;
    if (vertex_count(draw, pos, index, &n)) return -1;
    snprintf(field, sizeof field, "draws[%zu].positions", index);
    if (!pos || (pos->type != JSON_ARRAY && get_binary(pos, "positions", index, n, 4, payload, &pos_bin))) {
        return pos ? -1 : bad(field, "a list of positions or an array descriptor");
    }
    if (col && col->type != JSON_NULL && col->type != JSON_ARRAY && get_binary(col, "colors", index, n, 4, payload, &col_bin))
        return -1;
    if (col && col->type == JSON_ARRAY && col->count != n) {
        snprintf(field, sizeof field, "draws[%zu].colors", index);
        return bad(field, "null or one RGBA colour per vertex");
    }
    /* Normals are not used (no lighting), but a descriptor that points outside the payload is still an error. */
    if (nor && nor->type == JSON_OBJECT && get_binary(nor, "normals", index, n, 3, payload, &nor_bin)) return -1;
    Vertex *v = calloc(n, sizeof *v);
    if (!v) { snprintf(error, sizeof error, "out of memory"); return -1; }
    static const double pad_pos[4] = {0, 0, 0, 1}, pad_col[4] = {1, 1, 1, 1};
    for (size_t i = 0; i < n; i++) {
        double p[4], clip[4];
        if (pos_bin ? binary_vector(pos_bin, i, 4, p, pad_pos) : get_vector(&pos->items[i], p, 4, pad_pos)) {
            snprintf(field, sizeof field, "draws[%zu].positions[%zu]", index, i);
            free(v);
            return bad(field, pos_bin ? "finite numbers" : "2 to 4 numbers");
        }
        if (col_bin ? binary_vector(col_bin, i, 4, v[i].c, pad_col)
                    : col && col->type == JSON_ARRAY
                      && (get_vector(&col->items[i], v[i].c, 4, pad_col) || col->items[i].count < 3)) {
            snprintf(field, sizeof field, "draws[%zu].colors[%zu]", index, i);
            free(v);
            return bad(field, col_bin ? "finite numbers" : "3 or 4 numbers");
        }
        if (!col_bin && !(col && col->type == JSON_ARRAY)) memcpy(v[i].c, pad_col, sizeof v[i].c);
        transform(mvp, p, clip);
        v[i].ok = clip[3] > 0;
        if (v[i].ok) {
            /* Viewport transform (the viewport is the whole framebuffer), then snapping to the subpixel grid. */
            v[i].x = snap((clip[0] / clip[3] + 1.0) * 0.5 * t->width);
            v[i].y = snap((clip[1] / clip[3] + 1.0) * 0.5 * t->height);
            /* Without clipping, far-away vertices would overflow int pixel coordinates: drop their primitives. */
            v[i].ok = fabs(v[i].x) < GUARD && fabs(v[i].y) < GUARD;
        }
    }
    *vertices = v;
    *count = n;
    return 0;
}

static int draw_call(Target *t, const JsonValue *draw, const Mat4 *mvp, size_t index, const Payload *payload) {
    char field[64];
    const JsonValue *mode = json_get(draw, "mode");
    snprintf(field, sizeof field, "draws[%zu].mode", index);
    if (!mode || mode->type != JSON_STRING) return bad(field, "a draw mode string");
    Vertex *v;
    size_t n;
    if (read_vertices(t, draw, mvp, index, payload, &v, &n)) return -1;
    const char *m = mode->string;
    if (strcmp(m, "lines") == 0) {
        for (size_t i = 0; i + 1 < n; i += 2) draw_line(t, &v[i], &v[i + 1]);
    } else if (strcmp(m, "line_strip") == 0 || strcmp(m, "line_loop") == 0) {
        for (size_t i = 0; i + 1 < n; i++) draw_line(t, &v[i], &v[i + 1]);
        if (strcmp(m, "line_loop") == 0 && n > 2) draw_line(t, &v[n - 1], &v[0]);
    } else if (strcmp(m, "triangles") == 0) {
        for (size_t i = 0; i + 2 < n; i += 3) draw_triangle(t, &v[i], &v[i + 1], &v[i + 2]);
    } else if (strcmp(m, "triangle_strip") == 0) {
        for (size_t i = 0; i + 2 < n; i++)
            if (i % 2 == 0) draw_triangle(t, &v[i], &v[i + 1], &v[i + 2]);
            else draw_triangle(t, &v[i + 1], &v[i], &v[i + 2]);
    } else if (strcmp(m, "triangle_fan") == 0) {
        for (size_t i = 1; i + 1 < n; i++) draw_triangle(t, &v[0], &v[i], &v[i + 1]);
    } else {
        free(v);
        snprintf(field, sizeof field, "draws[%zu].mode", index);
        return bad(field, "lines, line_strip, line_loop, triangles, triangle_strip or triangle_fan");
    }
    free(v);
    return 0;
}

/* Render one parsed scene (header), its vertex arrays inline or in the payload, into `into` (width x height x 4
 * bytes) or, for NULL, into pixels of its own that on success the caller owns (t->pixels). */
static int render(const JsonValue *scene_value, const Payload *payload, uint8_t *into, Target *t) {
    const JsonValue scene = *scene_value;
    memset(t, 0, sizeof *t);
    int rc = -1;
    double w, h, clear[4];
    static const double pad_col[4] = {0, 0, 0, 1};
    Mat4 proj, mv, mvp;
    const JsonValue *draws = json_get(&scene, "draws"), *clear_v = json_get(&scene, "clear_color");
    const JsonValue *shade = json_get(&scene, "shade_model"), *blend = json_get(&scene, "blend");
    if (scene.type != JSON_OBJECT) { bad("(top level)", "an object"); goto done; }
    if (get_number(json_get(&scene, "width"), &w) || w != floor(w) || w < 1 || w > MAX_SIZE) { bad("width", "an integer 1 to 8192"); goto done; }
    if (get_number(json_get(&scene, "height"), &h) || h != floor(h) || h < 1 || h > MAX_SIZE) { bad("height", "an integer 1 to 8192"); goto done; }
    if (!draws || draws->type != JSON_ARRAY) { bad("draws", "a list of draw calls"); goto done; }
    if (clear_v && get_vector(clear_v, clear, 4, pad_col)) { bad("clear_color", "3 or 4 numbers"); goto done; }
    if (!clear_v) memcpy(clear, pad_col, sizeof clear);
    if (get_matrix(&scene, "projection", &proj) || get_matrix(&scene, "modelview", &mv)) goto done;
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 4; c++)
            mvp.m[r][c] = proj.m[r][0] * mv.m[0][c] + proj.m[r][1] * mv.m[1][c] + proj.m[r][2] * mv.m[2][c] + proj.m[r][3] * mv.m[3][c];
    t->width = (int)w;
    t->height = (int)h;
    t->flat = shade && shade->type == JSON_STRING && strcmp(shade->string, "flat") == 0;
    t->additive = blend && blend->type == JSON_STRING && strcmp(blend->string, "additive") == 0;
    t->pixels = into ? into : malloc((size_t)t->width * t->height * 4);
    if (!t->pixels) { snprintf(error, sizeof error, "out of memory"); goto done; }
    t->additive = 0;
    for (size_t i = 0; i < (size_t)t->width * t->height; i++) plot(t, (int)(i % t->width), (int)(i / t->width), clear);
    t->additive = blend && blend->type == JSON_STRING && strcmp(blend->string, "additive") == 0;
    for (size_t i = 0; i < draws->count; i++)
        if (draw_call(t, &draws->items[i], &mvp, i, payload)) goto done;
    rc = 0;
done:
    if (rc && !into) free(t->pixels);
    if (rc) t->pixels = NULL;
    return rc;
}

static int parse(const char *text, size_t len, JsonValue *scene) {
    char jerr[256];
    if (json_parse(text, len, scene, jerr, sizeof jerr) == 0) return 0;
    snprintf(error, sizeof error, "scene is not valid JSON: %s", jerr);
    return -1;
}

/* The header's payload_bytes (version 3), or 0 when it has none (a JSON-only request). */
static int payload_size(const JsonValue *scene, size_t *size) {
    const JsonValue *v = json_get(scene, "payload_bytes");
    double bytes = 0;
    if (v && get_integer(v, 0, MAX_PAYLOAD, &bytes)) return bad("payload_bytes", "an integer 0 to 2147483648");
    *size = (size_t)bytes;
    return 0;
}

/* ------------------------------------------------------------------------------------------------ protocol */

static void put_u32(uint8_t *out, uint32_t v) {
    for (int i = 0; i < 4; i++) out[i] = (uint8_t)(v >> (8 * i));
}

/* The image as GLCR (its header, then the pixels), or, with shared, as GLCS: the header alone, the pixels being in
 * the shared memory already (version 4). */
static int write_image(const Target *t, int with_length, int shared) {
    uint8_t head[16 + 8];
    size_t body = shared ? 0 : (size_t)t->width * t->height * 4, n = 0;
    if (with_length) {
        uint64_t len = 16 + body;
        for (int i = 0; i < 8; i++) head[n++] = (uint8_t)(len >> (8 * i));
    }
    memcpy(head + n, shared ? "GLCS" : "GLCR", 4);
    put_u32(head + n + 4, 1);
    put_u32(head + n + 8, (uint32_t)t->width);
    put_u32(head + n + 12, (uint32_t)t->height);
    n += 16;
    if (fwrite(head, 1, n, stdout) != n || (body && fwrite(t->pixels, 1, body, stdout) != body)) return -1;
    return fflush(stdout);
}

static int write_error(const char *message) {
    size_t len = strlen(message);
    uint8_t head[12];
    uint64_t total = 4 + len;
    for (int i = 0; i < 8; i++) head[i] = (uint8_t)(total >> (8 * i));
    memcpy(head + 8, "GLCE", 4);
    if (fwrite(head, 1, 12, stdout) != 12 || fwrite(message, 1, len, stdout) != len) return -1;
    return fflush(stdout);
}

static char *read_all(FILE *f, size_t *len) {
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        n += fread(buf + n, 1, cap - n, f);
        if (n < cap) break;
        char *bigger = realloc(buf, cap *= 2);
        if (!bigger) { free(buf); buf = NULL; }
        else buf = bigger;
    }
    *len = n;
    return buf;
}

/* A version-4 request's shared_memory field {"bytes": S, "image_offset": P}: the memory is mapped at S bytes (again
 * where S changed), the payload is its first payload_bytes bytes and the image goes at byte P. Each problem names
 * its field. A width or height render() refuses leaves *image NULL, for render() to name. */
static int shared_place(const JsonValue *scene, Shared *shm, size_t payload_bytes, Payload *payload,
                        uint8_t **image) {
    const JsonValue *field = json_get(scene, "shared_memory");
    double size, offset, w, h;
    char expected[200];
    struct stat st;
    *image = NULL;
    if (shm->fd < 0) {
        snprintf(error, sizeof error, "scene field shared_memory: this server was given no shared memory "
                 "(GLCONFORM_SHARED_MEMORY_FD is not set)");
        return -1;
    }
    if (field->type != JSON_OBJECT) return bad("shared_memory", "an object {\"bytes\": S, \"image_offset\": P}");
    if (fstat(shm->fd, &st) != 0) {
        snprintf(error, sizeof error, "shared memory (descriptor %d): %s", shm->fd, strerror(errno));
        return -1;
    }
    snprintf(expected, sizeof expected, "an integer 1 to the shared memory's %lld bytes", (long long)st.st_size);
    if (get_integer(json_get(field, "bytes"), 1, (double)st.st_size, &size) || size < (double)payload_bytes)
        return bad("shared_memory.bytes", expected);
    if (get_integer(json_get(scene, "width"), 1, MAX_SIZE, &w) ||
            get_integer(json_get(scene, "height"), 1, MAX_SIZE, &h))
        return 0;
    if (get_integer(json_get(field, "image_offset"), (double)payload_bytes, size, &offset) || fmod(offset, 8) != 0
            || offset + w * h * 4 > size) {
        snprintf(expected, sizeof expected, "a multiple of 8 from the payload's end (byte %zu) with the %.0fx%.0f "
                 "image's %.0f bytes within the %.0f bytes", payload_bytes, w, h, w * h * 4, size);
        return bad("shared_memory.image_offset", expected);
    }
    if (shm->map && shm->size != (size_t)size) {
        munmap(shm->map, shm->size);
        shm->map = NULL;
    }
    if (!shm->map) {
        void *map = mmap(NULL, (size_t)size, PROT_READ | PROT_WRITE, MAP_SHARED, shm->fd, 0);
        if (map == MAP_FAILED) {
            snprintf(error, sizeof error, "scene field shared_memory.bytes: cannot map %.0f bytes: %s", size,
                     strerror(errno));
            return -1;
        }
        shm->map = map;
        shm->size = (size_t)size;
    }
    payload->data = shm->map;
    payload->size = payload_bytes;
    *image = shm->map + (size_t)offset;
    return 0;
}

/* The descriptor of the shared memory glconform passed down (version 4), -1 for none. */
static int shared_fd(void) {
    const char *text = getenv("GLCONFORM_SHARED_MEMORY_FD");
    char *end;
    long fd = text ? strtol(text, &end, 10) : -1;
    return text && *text && !*end && fd >= 0 && fd < 1 << 30 ? (int)fd : -1;
}

/* Serve mode: each request is a header line, then payload_bytes bytes of payload (none for a JSON-only request,
 * none on stdin for one whose payload is in the shared memory). A bad request gets an error reply; a payload cut
 * short by the end of input gets one too, and ends the server. */
static int serve(void) {
    char *line = NULL;
    size_t cap = 0;
    Shared shm = {shared_fd(), NULL, 0};
    for (;;) {
        size_t len = 0, size = 0;
        int c;
        /* Read one header line of any length. */
        while ((c = getchar()) != EOF && c != '\n') {
            if (len + 1 >= cap) {
                char *bigger = realloc(line, cap = cap ? cap * 2 : 1 << 16);
                if (!bigger) { fprintf(stderr, "softrast: out of memory\n"); free(line); return 1; }
                line = bigger;
            }
            line[len++] = (char)c;
        }
        if (c == EOF && len == 0) break;
        JsonValue scene;
        uint8_t *data = NULL, *image = NULL;
        Target t = {0};
        int failed = parse(line ? line : "", len, &scene), lost = 0;
        if (!failed) {
            /* Without a valid size the next request's start is unknown: reply, then stop serving. */
            lost = failed = payload_size(&scene, &size);
            Payload payload = {NULL, size};
            if (!failed && json_get(&scene, "shared_memory")) {
                failed = shared_place(&scene, &shm, size, &payload, &image);  /* stdin holds no payload */
            } else {
                if (!failed && size && !(data = malloc(size)))
                    lost = failed = bad("payload_bytes", "a payload that fits in memory");
                size_t got = failed || !size ? 0 : fread(data, 1, size, stdin);
                if (!failed && got < size) {
                    snprintf(error, sizeof error, "scene field payload_bytes: %zu announced, the input ended "
                             "after %zu", size, got);
                    lost = failed = -1;
                }
                payload.data = data;
            }
            if (!failed) failed = render(&scene, &payload, image, &t);
            json_free(&scene);
        }
        failed = failed ? write_error(error) : write_image(&t, 1, image != NULL);
        if (!image) free(t.pixels);
        free(data);
        if (failed) { fprintf(stderr, "softrast: cannot write the reply\n"); free(line); return 1; }
        if (lost) { fprintf(stderr, "softrast: %s; stopping\n", error); free(line); return 1; }
        if (c == EOF) break;
    }
    free(line);
    return 0;
}

/* One scene on stdin: a version-3 request (the header line says payload_bytes; the rest of the input is exactly
 * the payload) or a JSON scene, on one line or many. */
static int render_input(const char *text, size_t len, Target *t) {
    const char *newline = memchr(text, '\n', len);
    JsonValue scene;
    size_t size = 0;
    if (newline && parse(text, (size_t)(newline - text), &scene) == 0) {
        if (json_get(&scene, "payload_bytes")) {
            size_t rest = len - (size_t)(newline + 1 - text);
            int rc = payload_size(&scene, &size);
            if (rc == 0 && rest != size) {
                snprintf(error, sizeof error, "scene field payload_bytes: %zu announced, %zu bytes follow the "
                         "header line", size, rest);
                rc = -1;
            }
            if (rc == 0) {
                Payload payload = {(const uint8_t *)newline + 1, size};
                rc = render(&scene, &payload, NULL, t);
            }
            json_free(&scene);
            return rc;
        }
        json_free(&scene);
    }
    if (parse(text, len, &scene)) return -1;
    Payload none = {NULL, 0};
    int rc = render(&scene, &none, NULL, t);
    json_free(&scene);
    return rc;
}

int main(int argc, char **argv) {
    int describe = 0, serve_mode = 0, no_serve = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--describe") == 0) describe = 1;
        else if (strcmp(argv[i], "--serve") == 0) serve_mode = 1;
        else if (strcmp(argv[i], "--no-serve") == 0) no_serve = 1;
        else {
            fprintf(stderr, "usage: softrast [--no-serve] [--describe | --serve] < scene.json > image\n"
                            "softrast: unknown argument %s\n", argv[i]);
            return 2;
        }
    }
    if (describe) { printf(DESCRIBE, no_serve ? "false" : "true", no_serve ? "false" : "true"); return 0; }
    if (serve_mode) return serve();
    size_t len;
    char *text = read_all(stdin, &len);
    if (!text) { fprintf(stderr, "softrast: out of memory\n"); return 1; }
    Target t;
    if (render_input(text, len, &t)) { fprintf(stderr, "softrast: %s\n", error); free(text); return 1; }
    int rc = write_image(&t, 0, 0) ? 1 : 0;
    if (rc) fprintf(stderr, "softrast: cannot write the image\n");
    free(t.pixels);
    free(text);
    return rc;
}
