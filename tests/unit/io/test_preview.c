/* test_preview.c - tests of core/io/preview.c: the SVG of a hand-made result
 * is well-formed XML, has one polygon per face (small meshes), the legend
 * and the caption, is deterministic, and stays compact for big meshes. */
#include "result.h"
#include "mesh.h"
#include "testlib.h"
#include <math.h>
#include <stdint.h>
#include <string.h>

/* An n x n grid result (uv = grid, one face flipped by moving a vertex),
 * QC values spread over [1, 3] plus one +inf; boundary loop set. */
static cm_result *make_result(int n)
{
    cm_result *r = calloc(1, sizeof *r);
    r->nv = n * n;
    r->nf = 2 * (n - 1) * (n - 1);
    r->uv = malloc(2 * sizeof(double) * (size_t)r->nv);
    r->tri = malloc(3 * sizeof(int32_t) * (size_t)r->nf);
    r->face_qc = malloc(sizeof(double) * (size_t)r->nf);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            r->uv[2 * (j * n + i)] = 0.37 * i + 0.01 * sin(j);
            r->uv[2 * (j * n + i) + 1] = 0.21 * j;
        }
    int f = 0;
    for (int j = 0; j + 1 < n; j++)
        for (int i = 0; i + 1 < n; i++) {
            int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
            r->tri[3 * f] = a; r->tri[3 * f + 1] = b; r->tri[3 * f + 2] = d; f++;
            r->tri[3 * f] = a; r->tri[3 * f + 1] = d; r->tri[3 * f + 2] = c; f++;
        }
    for (int k = 0; k < r->nf; k++) r->face_qc[k] = 1 + 2.0 * k / r->nf;
    r->face_qc[r->nf / 2] = INFINITY;
    r->n_boundary = 4 * (n - 1);
    r->boundary_loop = malloc(sizeof(int32_t) * (size_t)r->n_boundary);
    int k = 0;
    for (int i = 0; i < n - 1; i++) r->boundary_loop[k++] = i;
    for (int j = 0; j < n - 1; j++) r->boundary_loop[k++] = j * n + n - 1;
    for (int i = n - 1; i > 0; i--) r->boundary_loop[k++] = (n - 1) * n + i;
    for (int j = n - 1; j > 0; j--) r->boundary_loop[k++] = j * n;
    r->stats.qc_mean = 1.0234;
    r->stats.qc_p99 = 1.5;
    r->stats.qc_max = 2.75;
    r->stats.flipped_faces = 1;
    return r;
}

static void free_result(cm_result *r)
{
    free(r->uv); free(r->tri); free(r->face_qc); free(r->boundary_loop); free(r);
}

static size_t count(const char *hay, const char *needle)
{
    size_t n = 0, l = strlen(needle);
    for (const char *p = strstr(hay, needle); p; p = strstr(p + l, needle)) n++;
    return n;
}

/* Minimal well-formedness check: the prolog, then tags that nest, with
 * quoted attributes, no stray '<' or '&' in text. Returns 1 if OK. */
static int well_formed(const char *s, size_t len)
{
    char stack[64][32];
    int depth = 0, roots = 0;
    size_t i = 0;
    if (strncmp(s, "<?xml", 5) == 0) {
        const char *e = strstr(s, "?>");
        if (!e) return 0;
        i = (size_t)(e - s) + 2;
    }
    while (i < len) {
        if (s[i] == '&') return 0;
        if (s[i] != '<') { i++; continue; }
        int closing = s[i + 1] == '/';
        size_t j = i + 1 + (size_t)closing, k = 0;
        char name[32];
        while (j < len && s[j] != ' ' && s[j] != '>' && s[j] != '/' && s[j] != '\n' && k < 31) name[k++] = s[j++];
        name[k] = 0;
        if (k == 0) return 0;
        int inq = 0;
        while (j < len && (inq || s[j] != '>')) {
            if (s[j] == '"') inq = !inq;
            else if (inq && (s[j] == '<' || s[j] == '&')) return 0;
            j++;
        }
        if (j >= len) return 0;
        int selfclose = s[j - 1] == '/';
        if (closing) {
            if (depth == 0 || strcmp(stack[depth - 1], name) != 0) return 0;
            depth--;
        } else if (!selfclose) {
            if (depth == 0) roots++;
            if (depth == 64) return 0;
            strcpy(stack[depth++], name);
        } else if (depth == 0) {
            return 0;
        }
        i = j + 1;
    }
    return depth == 0 && roots == 1;
}

static void test_small(void)
{
    cm_result *r = make_result(5); /* 32 faces */
    cm_mesh *m = calloc(1, sizeof *m);
    char *buf = NULL, *buf2 = NULL;
    size_t len = 0, len2 = 0;
    cm_error err;
    CHECK_EQ_INT(cm_svg_write(m, r, &buf, &len, &err), CM_OK);
    CHECK(buf != NULL);
    if (!buf) { free(m); free_result(r); return; }
    CHECK_EQ_INT(strlen(buf), len);
    CHECK(strncmp(buf, "<?xml", 5) == 0 || strncmp(buf, "<svg", 4) == 0);
    CHECK(strstr(buf, "<svg") != NULL);
    CHECK(well_formed(buf, len));
    CHECK_EQ_INT(count(buf, "<polygon"), r->nf);
    /* Legend: the colour bar's tick labels and title, the flipped swatch. */
    CHECK(strstr(buf, ">1.0<") && strstr(buf, ">1.1<") && strstr(buf, ">1.25<") &&
          strstr(buf, ">1.5<") && strstr(buf, ">2+<"));
    CHECK(strstr(buf, ">QC<") != NULL);
    CHECK(strstr(buf, ">flipped<") != NULL);
    /* Caption with the stats. */
    CHECK(strstr(buf, "faces 32") != NULL);
    CHECK(strstr(buf, "QC mean 1.0234") != NULL);
    CHECK(strstr(buf, "p99 1.5000") != NULL);
    CHECK(strstr(buf, "max 2.7500") != NULL);
    CHECK(strstr(buf, "flipped 1") != NULL);
    /* The infinite-QC face is black, the QC = 1 face is the cool end. */
    CHECK_EQ_INT(count(buf, "fill=\"#000000\"/>"), 1 + 1); /* that face + legend swatch */
    CHECK(strstr(buf, "fill=\"#3b4cc0\"") != NULL);
    /* y up: vertex 0 (v = 0) is drawn below vertex n (v = 0.21), i.e. with
     * a larger SVG y. The first polygon is face 0 = (0, 1, 6). */
    const char *p = strstr(buf, "<polygon points=\"");
    long long x0 = 0, y0 = 0, x1 = 0, y1 = 0, x2 = 0, y2 = 0;
    CHECK(p && sscanf(p, "<polygon points=\"%lld,%lld %lld,%lld %lld,%lld", &x0, &y0, &x1, &y1, &x2, &y2) == 6);
    CHECK(y2 < y0);
    CHECK(x1 > x0);
    /* Deterministic bytes. */
    CHECK_EQ_INT(cm_svg_write(m, r, &buf2, &len2, NULL), CM_OK);
    CHECK(len2 == len && buf2 && memcmp(buf, buf2, len) == 0);
    free(buf);
    free(buf2);

    /* Errors leave *buf NULL. */
    buf = (char *)1;
    CHECK_EQ_INT(cm_svg_write(m, NULL, &buf, &len, &err), CM_ERR_INTERNAL);
    CHECK(buf == NULL);
    r->nf = 0;
    CHECK_EQ_INT(cm_svg_write(m, r, &buf, &len, &err), CM_ERR_EMPTY);
    CHECK(buf == NULL);
    free(m);
    r->nf = 32;
    free_result(r);
}

static void test_big(void)
{
    cm_result *r = make_result(160); /* 50562 faces: fill only */
    char *buf = NULL;
    size_t len = 0;
    CHECK_EQ_INT(cm_svg_write(NULL, r, &buf, &len, NULL), CM_OK);
    if (!buf) { free_result(r); return; }
    CHECK(well_formed(buf, len));
    CHECK_EQ_INT(count(buf, "<polygon"), 0);
    size_t paths = count(buf, "<path");
    CHECK(paths >= 10 && paths <= 64 + 1 + 1); /* colour buckets + black + outline */
    /* One subpath per face ("z" closes each), none dropped at this size. */
    size_t subpaths = 0;
    for (const char *p = strstr(buf, "<path fill=\"#"); p; p = strstr(p + 1, "<path fill=\"#")) {
        const char *d = strstr(p, " d=\"");
        CHECK(d != NULL);
        if (!d) break;
        for (d += 4; *d && *d != '"'; d++) subpaths += *d == 'z';
    }
    CHECK_EQ_INT(subpaths, r->nf);
    CHECK(strstr(buf, "<path fill=\"#000000\"") != NULL); /* the flipped face */
    printf("big SVG: %d faces, %zu bytes (%.1f per face), %zu paths\n", (int)r->nf, len,
           (double)len / r->nf, paths);
    CHECK_LE((double)len / r->nf, 30);
    free(buf);
    free_result(r);
}

int main(void)
{
    test_small();
    test_big();
    return cm_test_finish("preview");
}
