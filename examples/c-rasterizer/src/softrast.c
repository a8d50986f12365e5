/*
 * softrast: a small software rasterizer that speaks the glconform adapter protocol, version 1.
 *
 *   softrast [--no-serve] --describe   print what it is (JSON)
 *   softrast < scene.json > image      render one scene; the image is raw RGBA8 with a GLCR header
 *   softrast --serve                   one scene JSON per line in, one length-prefixed image per scene out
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
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "json.h"

#define SNAP 16.0          /* 4 subpixel bits */
#define MAX_SIZE 8192
#define GUARD 1048576.0    /* |window coordinate| beyond which a vertex's primitives are dropped */

typedef struct { double m[4][4]; } Mat4;
typedef struct { double x, y; int ok; double c[4]; } Vertex; /* window coordinates, colour */

typedef struct {
    int width, height, flat, additive;
    uint8_t *pixels; /* RGBA8, row 0 = bottom row */
} Target;

static char error[512];

static int bad(const char *field, const char *expected) {
    snprintf(error, sizeof error, "scene field %s: expected %s", field, expected);
    return -1;
}

static const char *DESCRIBE =
    "{\"protocol\": 1, \"name\": \"softrast\", \"vendor\": \"glconform examples\","
    " \"renderer\": \"softrast (C; Bresenham lines, inclusive float edge functions)\", \"version\": \"1.0\","
    " \"subpixel_bits\": 4, \"features\": [\"lines\", \"triangles\", \"flat_shading\", \"additive_blend\"],"
    " \"serve\": %s}\n";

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

static int draw_call(Target *t, const JsonValue *draw, const Mat4 *mvp, size_t index) {
    char field[64];
    const JsonValue *mode = json_get(draw, "mode"), *pos = json_get(draw, "positions"), *col = json_get(draw, "colors");
    snprintf(field, sizeof field, "draws[%zu].mode", index);
    if (!mode || mode->type != JSON_STRING) return bad(field, "a draw mode string");
    snprintf(field, sizeof field, "draws[%zu].positions", index);
    if (!pos || pos->type != JSON_ARRAY || pos->count == 0) return bad(field, "a list of positions");
    if (col && col->type != JSON_NULL && (col->type != JSON_ARRAY || col->count != pos->count)) {
        snprintf(field, sizeof field, "draws[%zu].colors", index);
        return bad(field, "null or one RGBA colour per vertex");
    }
    size_t n = pos->count;
    Vertex *v = calloc(n, sizeof *v);
    if (!v) { snprintf(error, sizeof error, "out of memory"); return -1; }
    static const double pad_pos[4] = {0, 0, 0, 1}, pad_col[4] = {1, 1, 1, 1};
    for (size_t i = 0; i < n; i++) {
        double p[4], clip[4];
        if (get_vector(&pos->items[i], p, 4, pad_pos)) {
            snprintf(field, sizeof field, "draws[%zu].positions[%zu]", index, i);
            free(v);
            return bad(field, "2 to 4 numbers");
        }
        if (col && col->type == JSON_ARRAY) {
            if (get_vector(&col->items[i], v[i].c, 4, pad_col) || col->items[i].count < 3) {
                snprintf(field, sizeof field, "draws[%zu].colors[%zu]", index, i);
                free(v);
                return bad(field, "3 or 4 numbers");
            }
        } else {
            memcpy(v[i].c, pad_col, sizeof v[i].c);
        }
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

/* Render one scene; on success the caller owns t->pixels. */
static int render(const char *text, size_t len, Target *t) {
    JsonValue scene;
    char jerr[256];
    memset(t, 0, sizeof *t);
    if (json_parse(text, len, &scene, jerr, sizeof jerr)) {
        snprintf(error, sizeof error, "scene is not valid JSON: %s", jerr);
        return -1;
    }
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
    t->pixels = malloc((size_t)t->width * t->height * 4);
    if (!t->pixels) { snprintf(error, sizeof error, "out of memory"); goto done; }
    t->additive = 0;
    for (size_t i = 0; i < (size_t)t->width * t->height; i++) plot(t, (int)(i % t->width), (int)(i / t->width), clear);
    t->additive = blend && blend->type == JSON_STRING && strcmp(blend->string, "additive") == 0;
    for (size_t i = 0; i < draws->count; i++)
        if (draw_call(t, &draws->items[i], &mvp, i)) goto done;
    rc = 0;
done:
    if (rc) { free(t->pixels); t->pixels = NULL; }
    json_free(&scene);
    return rc;
}

/* ------------------------------------------------------------------------------------------------ protocol */

static void put_u32(uint8_t *out, uint32_t v) {
    for (int i = 0; i < 4; i++) out[i] = (uint8_t)(v >> (8 * i));
}

static int write_image(const Target *t, int with_length) {
    uint8_t head[16 + 8];
    size_t body = (size_t)t->width * t->height * 4, n = 0;
    if (with_length) {
        uint64_t len = 16 + body;
        for (int i = 0; i < 8; i++) head[n++] = (uint8_t)(len >> (8 * i));
    }
    memcpy(head + n, "GLCR", 4);
    put_u32(head + n + 4, 1);
    put_u32(head + n + 8, (uint32_t)t->width);
    put_u32(head + n + 12, (uint32_t)t->height);
    n += 16;
    if (fwrite(head, 1, n, stdout) != n || fwrite(t->pixels, 1, body, stdout) != body) return -1;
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

static int serve(void) {
    char *line = NULL;
    size_t cap = 0;
    for (;;) {
        size_t len = 0;
        int c;
        /* Read one request line of any length. */
        while ((c = getchar()) != EOF && c != '\n') {
            if (len + 1 >= cap) {
                char *bigger = realloc(line, cap = cap ? cap * 2 : 1 << 16);
                if (!bigger) { fprintf(stderr, "softrast: out of memory\n"); free(line); return 1; }
                line = bigger;
            }
            line[len++] = (char)c;
        }
        if (c == EOF && len == 0) break;
        Target t;
        int failed = render(line ? line : "", len, &t) ? write_error(error) : write_image(&t, 1);
        free(t.pixels);
        if (failed) { fprintf(stderr, "softrast: cannot write the reply\n"); free(line); return 1; }
        if (c == EOF) break;
    }
    free(line);
    return 0;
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
    if (describe) { printf(DESCRIBE, no_serve ? "false" : "true"); return 0; }
    if (serve_mode) return serve();
    size_t len;
    char *text = read_all(stdin, &len);
    if (!text) { fprintf(stderr, "softrast: out of memory\n"); return 1; }
    Target t;
    if (render(text, len, &t)) { fprintf(stderr, "softrast: %s\n", error); free(text); return 1; }
    int rc = write_image(&t, 0) ? 1 : 0;
    if (rc) fprintf(stderr, "softrast: cannot write the image\n");
    free(t.pixels);
    free(text);
    return rc;
}
