/* test_obj.c - tests of core/io/obj.c (OBJ reader) and core/io/obj_write.c
 * (OBJ writer): every statement and face form, relative indices, line
 * endings, fan triangulation, welding, every error with its line/index, a
 * write -> read round trip that keeps positions bit-exactly, and the
 * shared mesh set's counts against its MANIFEST.md. */
#include "testlib.h"
#include "circlemap.h"
#include "mesh.h"
#include "result.h"
#include "circlemap_error.h"
#include <dirent.h>
#include <stdint.h>
#include <string.h>

/* Read text through an exactly-sized heap copy (no NUL after it), so that
 * AddressSanitizer catches any read past len. */
static cm_status rd(const char *text, int weld, cm_mesh **m, cm_error *e)
{
    size_t n = strlen(text);
    char *copy = malloc(n ? n : 1);
    memcpy(copy, text, n);
    cm_obj_options o = {weld};
    cm_status s = cm_obj_read(copy, n, &o, m, e);
    free(copy);
    return s;
}

static int same_bits(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

static void test_basic(void)
{
    cm_mesh *m = NULL;
    cm_error e;
    cm_status s = rd("# a triangle\nv 0 0 0\nv 1.5 -2 3e2\nv 0.25 1 -0.0\nf 1 2 3\n", 0, &m, &e);
    CHECK_EQ_INT(s, CM_OK);
    if (s) return;
    CHECK_EQ_INT(cm_mesh_vertex_count(m), 3);
    CHECK_EQ_INT(cm_mesh_triangle_count(m), 1);
    const double *p = cm_mesh_positions(m);
    CHECK(p[3] == 1.5 && p[4] == -2 && p[5] == 300 && p[6] == 0.25 && p[7] == 1);
    CHECK(same_bits(p[8], -0.0));
    const int32_t *t = cm_mesh_triangles(m);
    CHECK(t[0] == 0 && t[1] == 1 && t[2] == 2);
    CHECK_EQ_INT(m->tri_line[0], 5);
    CHECK(m->tri_vn == NULL);
    CHECK(m->weld_rep == NULL);
    CHECK_EQ_INT(m->input_faces, 1);
    CHECK_EQ_INT(m->polygons_triangulated, 0);
    CHECK_EQ_INT(e.status, CM_OK);
    cm_mesh_free(m);
}

static void test_corner_forms(void)
{
    const char *text =
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1 0\nvt 0.5\n"
        "vn 0 0 1\nvn 0 0 -1\n"
        "f 1/1 2/2 3/3\n"          /* v/vt */
        "f 1//1 3//2 4//1\n"       /* v//vn */
        "f 1/1/2 2/2/1 4/4/2\n"    /* v/vt/vn */
        "f 2 3/3 4//1\n";          /* mixed */
    cm_mesh *m = NULL;
    cm_error e;
    cm_status s = rd(text, 0, &m, &e);
    CHECK_EQ_INT(s, CM_OK);
    if (s) { fprintf(stderr, "%s\n", e.message); return; }
    CHECK_EQ_INT(m->nf, 4);
    CHECK_EQ_INT(m->nvn, 2);
    CHECK(m->normals && m->normals[2] == 1 && m->normals[5] == -1);
    CHECK(m->tri_vn != NULL);
    if (m->tri_vn) {
        int32_t want[12] = {-1, -1, -1, 0, 1, 0, 1, 0, 1, -1, -1, 0};
        for (int c = 0; c < 12; c++) CHECK_EQ_INT(m->tri_vn[c], want[c]);
    }
    int32_t wt[12] = {0, 1, 2, 0, 2, 3, 0, 1, 3, 1, 2, 3};
    for (int c = 0; c < 12; c++) CHECK_EQ_INT(m->tri[c], wt[c]);
    for (int f = 0; f < 4; f++) CHECK_EQ_INT(m->tri_line[f], 11 + f);
    cm_mesh_free(m);
}

static void test_negative_indices(void)
{
    /* -1 is the last vertex defined before the face. */
    const char *text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 1 1 0\nf -3 -1 -2\n"
                       "vn 0 0 1\nvt 0 0\nf -4/-1/-1 -3/-1/-1 -1/-1/-1\n";
    cm_mesh *m = NULL;
    cm_error e;
    cm_status s = rd(text, 0, &m, &e);
    CHECK_EQ_INT(s, CM_OK);
    if (s) { fprintf(stderr, "%s\n", e.message); return; }
    CHECK_EQ_INT(m->nf, 3);
    int32_t wt[9] = {0, 1, 2, 1, 3, 2, 0, 1, 3};
    for (int c = 0; c < 9; c++) CHECK_EQ_INT(m->tri[c], wt[c]);
    CHECK(m->tri_vn && m->tri_vn[0] == -1 && m->tri_vn[6] == 0 && m->tri_vn[8] == 0);
    cm_mesh_free(m);
}

static void test_whitespace_and_ignored(void)
{
    /* CRLF, tabs, blank lines, trailing comments, w coordinate, vertex
     * colours, ignored and unknown statements, a UTF-8 BOM, no final newline. */
    const char *text =
        "\xEF\xBB\xBF# header\r\n"
        "mtllib foo.mtl\r\n"
        "o thing\r\n"
        "g group one\r\n"
        "\r\n"
        "   \t \r\n"
        "v\t0 0 0 1.0\r\n"
        "v 1 0 0 # trailing comment\r\n"
        "  v   1 1 0   0.5 0.5 0.5\r\n"
        "v 0 1 0\r\n"
        "s off\r\n"
        "usemtl red\r\n"
        "l 1 2\r\n"
        "p 3\r\n"
        "vp 0.5 0.5\r\n"
        "curv2 whatever 1 2\r\n"
        "f 1 2 3\r\n"
        "f\t1\t3\t4";
    cm_mesh *m = NULL;
    cm_error e;
    cm_status s = rd(text, 0, &m, &e);
    CHECK_EQ_INT(s, CM_OK);
    if (s) { fprintf(stderr, "%s\n", e.message); return; }
    CHECK_EQ_INT(m->nv, 4);
    CHECK_EQ_INT(m->nf, 2);
    CHECK(m->pos[6] == 1 && m->pos[7] == 1 && m->pos[8] == 0);
    CHECK_EQ_INT(m->tri_line[0], 17);
    CHECK_EQ_INT(m->tri_line[1], 18);
    CHECK(m->tri[3] == 0 && m->tri[4] == 2 && m->tri[5] == 3);
    cm_mesh_free(m);
}

static void test_polygons(void)
{
    const char *text = "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nv 3 3 0\n"
                       "f 1 2 3 4\n"     /* quad -> 2 */
                       "f 1 2 3 4 5\n"   /* pentagon -> 3 */
                       "f 3 6 4\n";      /* triangle */
    cm_mesh *m = NULL;
    cm_error e;
    cm_status s = rd(text, 0, &m, &e);
    CHECK_EQ_INT(s, CM_OK);
    if (s) return;
    CHECK_EQ_INT(m->nf, 6);
    CHECK_EQ_INT(m->input_faces, 3);
    CHECK_EQ_INT(m->polygons_triangulated, 2);
    int32_t wt[18] = {0, 1, 2, 0, 2, 3, 0, 1, 2, 0, 2, 3, 0, 3, 4, 2, 5, 3};
    for (int c = 0; c < 18; c++) CHECK_EQ_INT(m->tri[c], wt[c]);
    int32_t wl[6] = {7, 7, 8, 8, 8, 9};
    for (int f = 0; f < 6; f++) CHECK_EQ_INT(m->tri_line[f], wl[f]);
    cm_mesh_free(m);
}

static void test_weld(void)
{
    /* Vertex 3 equals vertex 0 (with -0.0), vertex 4 equals vertex 1. */
    const char *text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv -0.0 0 -0\nv 1.0 0e5 0\nv 1 1 0\n"
                       "f 1 2 3\nf 5 6 4\n";
    cm_mesh *m = NULL;
    cm_error e;
    cm_status s = rd(text, 1, &m, &e);
    CHECK_EQ_INT(s, CM_OK);
    if (s) return;
    CHECK_EQ_INT(m->nv, 6);
    CHECK_EQ_INT(m->welded_vertices, 2);
    CHECK(m->weld_rep != NULL);
    if (m->weld_rep) {
        int32_t want[6] = {0, 1, 2, 0, 1, 5};
        for (int v = 0; v < 6; v++) CHECK_EQ_INT(m->weld_rep[v], want[v]);
    }
    CHECK(m->tri[3] == 1 && m->tri[4] == 5 && m->tri[5] == 0);
    cm_mesh_free(m);

    s = rd(text, 0, &m, &e);
    CHECK_EQ_INT(s, CM_OK);
    if (s) return;
    CHECK_EQ_INT(m->welded_vertices, 0);
    CHECK(m->weld_rep == NULL);
    CHECK(m->tri[3] == 4 && m->tri[4] == 5 && m->tri[5] == 3);
    cm_mesh_free(m);

    /* Many duplicates: a strip whose every vertex appears twice. */
    char *big = malloc(1 << 20);
    size_t n = 0;
    for (int i = 0; i < 2000; i++) n += (size_t)sprintf(big + n, "v %d %d 0\nv %d %d 0\n", i, i % 2, i, i % 2);
    for (int i = 0; i + 2 < 2000; i++) n += (size_t)sprintf(big + n, "f %d %d %d\n", 2 * i + 1, 2 * i + 4, 2 * i + 5);
    cm_obj_options o = {1};
    s = cm_obj_read(big, n, &o, &m, &e);
    CHECK_EQ_INT(s, CM_OK);
    if (!s) {
        CHECK_EQ_INT(m->welded_vertices, 2000);
        int ok = 1;
        for (int v = 0; v < 4000; v++) ok &= m->weld_rep[v] == (v & ~1);
        for (int c = 0; c < 3 * m->nf; c++) ok &= (m->tri[c] % 2) == 0;
        CHECK(ok);
        cm_mesh_free(m);
    }
    free(big);
}

/* An error case: status, line, and a substring of the message. */
static void expect_error(const char *text, cm_status want, int64_t line, const char *needle)
{
    cm_mesh *m = (cm_mesh *)&m; /* must be overwritten with NULL */
    cm_error e;
    cm_status s = rd(text, 0, &m, &e);
    CHECK_EQ_INT(s, want);
    CHECK_EQ_INT(e.status, want);
    CHECK(m == NULL);
    CHECK_EQ_INT(e.line, line);
    if (needle && !strstr(e.message, needle)) {
        cm_test_failures++;
        fprintf(stderr, "message '%s' lacks '%s'\n", e.message, needle);
    }
    cm_test_checks++;
    if (s == CM_OK) cm_mesh_free(m);
}

static void test_errors(void)
{
    const char *tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    char buf[256];
    /* malformed numbers */
    snprintf(buf, sizeof buf, "%sv 1 2 x\nf 1 2 3\n", tri);
    expect_error(buf, CM_ERR_PARSE, 4, "'x'");
    expect_error("v 1 2 3\nv 1.0.0 2 3\n", CM_ERR_PARSE, 2, "'1.0.0'");
    expect_error("v 1e 2 3\n", CM_ERR_PARSE, 1, "line 1");
    expect_error("v 0x10 2 3\n", CM_ERR_PARSE, 1, "'0x10'");
    expect_error("v . 2 3\n", CM_ERR_PARSE, 1, "'.'");
    expect_error("v - 2 3\n", CM_ERR_PARSE, 1, "malformed number");
    expect_error("v 1 2\nf 1 1 1\n", CM_ERR_PARSE, 1, "3 coordinates");
    expect_error("v 1 2 3 4 5 6 7 8\n", CM_ERR_PARSE, 1, "more than 7");
    expect_error("v 0 0 0\nvn 1 0\n", CM_ERR_PARSE, 2, "normal");
    expect_error("v 0 0 0\nvt\n", CM_ERR_PARSE, 2, "texture");
    expect_error("v 0 0 0\nvt 1 zz\n", CM_ERR_PARSE, 2, "'zz'");
    /* faces */
    snprintf(buf, sizeof buf, "%s\nf 1 2\n", tri);
    expect_error(buf, CM_ERR_PARSE, 5, "2 corners");
    snprintf(buf, sizeof buf, "%sf 1 2 0\n", tri);
    expect_error(buf, CM_ERR_PARSE, 4, "index 0");
    snprintf(buf, sizeof buf, "%sf 1 2 3/0\n", tri);
    expect_error(buf, CM_ERR_PARSE, 4, "index 0");
    snprintf(buf, sizeof buf, "%sf 1 2 3/1/2/4\n", tri);
    expect_error(buf, CM_ERR_PARSE, 4, "'3/1/2/4'");
    snprintf(buf, sizeof buf, "%sf 1 2 3/\n", tri);
    expect_error(buf, CM_ERR_PARSE, 4, "malformed face corner");
    snprintf(buf, sizeof buf, "%sf 1 2 /3\n", tri);
    expect_error(buf, CM_ERR_PARSE, 4, "malformed face corner");
    snprintf(buf, sizeof buf, "%sf 1 2 3a\n", tri);
    expect_error(buf, CM_ERR_PARSE, 4, "'3a'");
    /* index ranges */
    snprintf(buf, sizeof buf, "%sf 1 2 9\n", tri);
    expect_error(buf, CM_ERR_INDEX_RANGE, 4, "vertex index 9");
    snprintf(buf, sizeof buf, "%sf 1 2 -4\n", tri);
    expect_error(buf, CM_ERR_INDEX_RANGE, 4, "-4");
    snprintf(buf, sizeof buf, "%svn 0 0 1\nf 1//1 2//2 3//1\n", tri);
    expect_error(buf, CM_ERR_INDEX_RANGE, 5, "normal index 2");
    snprintf(buf, sizeof buf, "%svt 0 0\nf 1/1 2/3 3/1\n", tri);
    expect_error(buf, CM_ERR_INDEX_RANGE, 5, "texture coordinate index 3");
    snprintf(buf, sizeof buf, "%sf 1 2 99999999999999999999\n", tri);
    expect_error(buf, CM_ERR_INDEX_RANGE, 4, "out of range");
    /* a relative index counts only what came before */
    expect_error("v 0 0 0\nv 1 0 0\nf 1 2 -3\nv 0 1 0\n", CM_ERR_INDEX_RANGE, 3, "-3");
    /* non-finite coordinates: index is the 0-based vertex */
    cm_mesh *m = NULL;
    cm_error e;
    snprintf(buf, sizeof buf, "%sv 1 nan 0\nf 1 2 3\n", tri);
    CHECK_EQ_INT(rd(buf, 0, &m, &e), CM_ERR_NONFINITE);
    CHECK_EQ_INT(e.index, 3);
    CHECK_EQ_INT(e.line, 4);
    CHECK(strstr(e.message, "vertex 3") != NULL);
    expect_error("v 0 0 0\nv 0 1e999 0\n", CM_ERR_NONFINITE, 2, "vertex 1");
    expect_error("v 0 0 0\nv -INF 1 0\n", CM_ERR_NONFINITE, 2, "vertex 1");
    expect_error("v 0 0 0\nvn nan 1 0\n", CM_ERR_NONFINITE, 2, "normal 0");
    /* empty */
    expect_error("", CM_ERR_EMPTY, 0, "no vertices");
    expect_error("# nothing\n\n", CM_ERR_EMPTY, 0, "no vertices");
    expect_error("f 1 2 3\n", CM_ERR_EMPTY, 0, "no vertices");
    expect_error(tri, CM_ERR_EMPTY, 0, "no faces");
    /* binary junk is a clean parse error, not a crash */
    expect_error("v \x01\x02\xff 0 0\n", CM_ERR_PARSE, 1, "malformed number");
    /* NULL arguments */
    CHECK_EQ_INT(cm_obj_read(NULL, 5, NULL, &m, &e), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(cm_obj_read("v", 1, NULL, NULL, NULL), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(cm_obj_read_file("/nonexistent/dir/x.obj", NULL, &m, &e), CM_ERR_IO);
    CHECK(m == NULL);
    CHECK(strstr(e.message, "/nonexistent/dir/x.obj") != NULL);
}

/* Numbers parse exactly like strtod (correct rounding), fast path or not. */
static void test_number_precision(void)
{
    static const char *lits[] = {
        "0.1", "1e-5", "-2.5E+3", "+3", ".5", "5.", "0.000123", "1234567890123456789",
        "12345678901234567890123", "9007199254740993", "1e22", "1e23", "4.9406564584124654e-324",
        "2.2250738585072014e-308", "1.7976931348623157e308", "0.30000000000000004",
        "2.9100505202847186e-019", "100000000000000000000000000000000000000001e-40", "-0", "0e99999",
        "1e-99999"};
    size_t nl = sizeof lits / sizeof lits[0];
    char *text = malloc(1 << 20);
    size_t n = 0;
    uint64_t x = 88172645463325252ull;
    int count = 0;
    for (size_t i = 0; i < nl; i++, count++) n += (size_t)sprintf(text + n, "v %s 0 0\n", lits[i]);
    for (int i = 0; i < 3000; i++, count++) {
        /* random bit patterns (finite), printed three ways */
        x ^= x << 13; x ^= x >> 7; x ^= x << 17;
        double d;
        uint64_t bits = x & ~(UINT64_C(0x7ff) << 52);
        bits |= (uint64_t)(1023 - 30 + (int)(x % 60)) << 52; /* exponents near 1 */
        memcpy(&d, &bits, sizeof d);
        const char *fmt = i % 3 == 0 ? "v %.17g 0 0\n" : i % 3 == 1 ? "v %.9g 0 0\n" : "v %.6f 0 0\n";
        n += (size_t)sprintf(text + n, fmt, d);
    }
    n += (size_t)sprintf(text + n, "f 1 2 3\n");
    cm_mesh *m = NULL;
    cm_error e;
    cm_status s = cm_obj_read(text, n, NULL, &m, &e);
    CHECK_EQ_INT(s, CM_OK);
    if (!s) {
        /* Compare against strtod of the same text. */
        const char *p = text;
        int bad = 0;
        for (int v = 0; v < count; v++) {
            char *end;
            double want = strtod(p + 2, &end);
            if (!same_bits(want, m->pos[3 * v])) {
                if (bad++ < 5) fprintf(stderr, "vertex %d: '%.*s' read %.17g want %.17g\n", v,
                                      (int)(end - p - 2), p + 2, m->pos[3 * v], want);
            }
            p = strchr(p, '\n') + 1;
        }
        CHECK_EQ_INT(bad, 0);
        cm_mesh_free(m);
    }
    free(text);
}

/* cm_obj_write of a hand-made result, read back. The mesh is a quad split
 * into two triangles with normals; the result adds one split vertex on
 * edge (0, 2) and a third triangle. */
static void test_round_trip(void)
{
    const char *text = "v 0.1 0.2 0.30000000000000004\nv 1e-300 -7.123456789012345 3\n"
                       "v 2.5 3.5 -1\nv 1 4 1e10\n"
                       "vn 0 0 1\nvn 0 1 0\nvn 1 0 0\n"
                       "f 1//1 2//2 3//3\nf 1//3 3//2 4//1\n";
    cm_mesh *m = NULL;
    cm_error e;
    CHECK_EQ_INT(rd(text, 0, &m, &e), CM_OK);
    if (!m) return;
    cm_result r;
    memset(&r, 0, sizeof r);
    r.nv = 5;
    r.nf = 3;
    r.uv = malloc(10 * sizeof *r.uv);
    for (int i = 0; i < 10; i++) r.uv[i] = 1.0 / (i + 3) - 0.2;
    int32_t tri[9] = {0, 1, 2, 0, 4, 3, 4, 2, 3}; /* face 1 split at vertex 4 on edge (0,2) */
    int32_t src[3] = {0, 1, 1};
    int32_t parents[2] = {0, 2};
    r.tri = malloc(sizeof tri);
    memcpy(r.tri, tri, sizeof tri);
    r.tri_src = malloc(sizeof src);
    memcpy(r.tri_src, src, sizeof src);
    r.split_parents = malloc(sizeof parents);
    memcpy(r.split_parents, parents, sizeof parents);

    char *out = NULL, *out2 = NULL;
    size_t len = 0, len2 = 0;
    CHECK_EQ_INT(cm_obj_write(m, &r, &out, &len, &e), CM_OK);
    CHECK_EQ_INT(cm_obj_write(m, &r, &out2, &len2, &e), CM_OK);
    if (out && out2) {
        CHECK(len == strlen(out));
        CHECK(len == len2 && memcmp(out, out2, len) == 0); /* deterministic */
        CHECK(strncmp(out, "# circlemap " CM_VERSION "\n", strlen("# circlemap " CM_VERSION "\n")) == 0);
        char want[128];
        snprintf(want, sizeof want, "\nvt %.17g %.17g\n", r.uv[0], r.uv[1]);
        CHECK(strstr(out, want) != NULL);
        /* corners: vertex 4 (split, parent 0) takes corner 0's normal (3 -> "3") */
        CHECK(strstr(out, "\nf 1/1/1 2/2/2 3/3/3\n") != NULL);
        CHECK(strstr(out, "\nf 1/1/3 5/5/3 4/4/1\n") != NULL);
        CHECK(strstr(out, "\nf 5/5/3 3/3/2 4/4/1\n") != NULL);
        cm_mesh *b = NULL;
        CHECK_EQ_INT(rd(out, 0, &b, &e), CM_OK);
        if (b) {
            CHECK_EQ_INT(b->nv, 5);
            CHECK_EQ_INT(b->nf, 3);
            CHECK_EQ_INT(b->nvn, 3);
            int ok = 1;
            for (int i = 0; i < 12; i++) ok &= same_bits(b->pos[i], m->pos[i]);
            CHECK(ok);
            for (int k = 0; k < 3; k++) CHECK(same_bits(b->pos[12 + k], 0.5 * (m->pos[k] + m->pos[6 + k])));
            for (int c = 0; c < 9; c++) CHECK_EQ_INT(b->tri[c], tri[c]);
            for (int i = 0; i < 9; i++) CHECK(same_bits(b->normals[i], m->normals[i]));
            cm_mesh_free(b);
        }
    }
    free(out);
    free(out2);

    /* Without normals: faces are a/a. */
    cm_mesh *plain = NULL;
    CHECK_EQ_INT(rd("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 1 3 4\n", 0, &plain, &e), CM_OK);
    if (plain) {
        CHECK_EQ_INT(cm_obj_write(plain, &r, &out, &len, &e), CM_OK);
        if (out) {
            CHECK(strstr(out, "\nf 1/1 5/5 4/4\n") != NULL);
            CHECK(strstr(out, "vn") == NULL);
            free(out);
        }
        /* A result that does not belong to the mesh is refused. */
        r.tri[4] = 7;
        CHECK_EQ_INT(cm_obj_write(plain, &r, &out, &len, &e), CM_ERR_INTERNAL);
        CHECK(out == NULL);
        cm_mesh_free(plain);
    }
    free(r.uv);
    free(r.tri);
    free(r.tri_src);
    free(r.split_parents);
    cm_mesh_free(m);
}

/* A generated grid OBJ, big enough to show the parser's speed. */
static void test_large(void)
{
    const int W = 400, H = 400;
    size_t cap = (size_t)(W + 1) * (H + 1) * 40 + (size_t)W * H * 40;
    char *text = malloc(cap);
    size_t n = 0;
    for (int j = 0; j <= H; j++)
        for (int i = 0; i <= W; i++) n += (size_t)sprintf(text + n, "v %.9g %.9g %.9g\n", i * 0.01, j * 0.01, 0.001 * ((i * j) % 7));
    for (int j = 0; j < H; j++)
        for (int i = 0; i < W; i++) {
            int a = j * (W + 1) + i + 1;
            n += (size_t)sprintf(text + n, "f %d %d %d %d\n", a, a + 1, a + W + 2, a + W + 1);
        }
    cm_mesh *m = NULL;
    cm_error e;
    cm_obj_options o = {1};
    double t0 = cm_now();
    cm_status s = cm_obj_read(text, n, &o, &m, &e);
    double t1 = cm_now();
    CHECK_EQ_INT(s, CM_OK);
    if (!s) {
        CHECK_EQ_INT(m->nv, (W + 1) * (H + 1));
        CHECK_EQ_INT(m->nf, 2 * W * H);
        CHECK_EQ_INT(m->polygons_triangulated, W * H);
        CHECK_EQ_INT(m->welded_vertices, 0);
        printf("large: %.1f MB, %d triangles read (weld on) in %.3f s\n", n / 1e6, m->nf, t1 - t0);
        cm_mesh_free(m);
    }
    free(text);
}

/* Every .obj of the shared set parses; counts match MANIFEST.md. */
static void test_shared(void)
{
    const char *dir = cm_test_shared_meshes();
    if (!dir) return;
    char path[1024];
    snprintf(path, sizeof path, "%s/MANIFEST.md", dir);
    char *man = cm_test_read_file(path, NULL);
    CHECK(man != NULL);
    int checked = 0, named = 0;
    for (char *line = man; man && line && *line;) {
        char *nl = strchr(line, '\n');
        if (nl) *nl = 0;
        /* | file | source | licence | V | F | tri | ... */
        char *col[16] = {0};
        int nc = 0;
        if (line[0] == '|') {
            for (char *p = line; *p && nc < 16; p++)
                if (*p == '|') { *p = 0; col[nc++] = p + 1; }
        }
        if (nc >= 7 && strstr(col[0], ".obj")) {
            char name[256];
            sscanf(col[0], " %255s", name);
            long V = atol(col[3]), F = atol(col[4]), quads = 0;
            char *q = strstr(col[5], "4-gon:");
            if (q) quads = atol(q + 6);
            snprintf(path, sizeof path, "%s/%s", dir, name);
            cm_mesh *m = NULL;
            cm_error e;
            cm_status s = cm_obj_read_file(path, NULL, &m, &e);
            CHECK_EQ_INT(s, CM_OK);
            if (s) fprintf(stderr, "%s: %s\n", name, e.message);
            if (m) {
                CHECK_EQ_INT(m->nv, V);
                CHECK_EQ_INT(m->input_faces, F);
                CHECK_EQ_INT(m->nf, F + quads);
                CHECK_EQ_INT(m->polygons_triangulated, quads);
                if (!strcmp(name, "camelhead.obj")) { CHECK_EQ_INT(m->nf, 22704); named++; }
                if (!strcmp(name, "halftunnel.obj")) { CHECK_EQ_INT(m->nf, 1568); CHECK_EQ_INT(m->input_faces, 784); named++; }
                if (!strcmp(name, "horse_quad.obj")) { CHECK_EQ_INT(m->nf, 4796); CHECK_EQ_INT(m->polygons_triangulated, 2398); named++; }
                if (!strcmp(name, "spot.obj")) CHECK(m->tri_vn == NULL); /* v/vt only */
                checked++;
                cm_mesh_free(m);
            }
        }
        line = nl ? nl + 1 : NULL;
    }
    free(man);
    CHECK(checked >= 15);
    CHECK_EQ_INT(named, 3);

    /* And every *.obj in the directory reads, with and without welding. */
    DIR *d = opendir(dir);
    CHECK(d != NULL);
    int files = 0;
    for (struct dirent *de; d && (de = readdir(d));) {
        size_t l = strlen(de->d_name);
        if (l < 4 || strcmp(de->d_name + l - 4, ".obj")) continue;
        snprintf(path, sizeof path, "%s/%s", dir, de->d_name);
        for (int weld = 0; weld < 2; weld++) {
            cm_obj_options o = {weld};
            cm_mesh *m = NULL;
            cm_error e;
            cm_status s = cm_obj_read_file(path, &o, &m, &e);
            CHECK_EQ_INT(s, CM_OK);
            if (s) fprintf(stderr, "%s: %s\n", de->d_name, e.message);
            if (weld && m && !strcmp(de->d_name, "beetle-alt.obj")) CHECK_EQ_INT(m->welded_vertices, 2);
            cm_mesh_free(m);
        }
        files++;
    }
    if (d) closedir(d);
    CHECK(files >= 15);
    printf("shared: %d manifest OBJ files checked, %d OBJ files read\n", checked, files);
}

int main(void)
{
    test_basic();
    test_corner_forms();
    test_negative_indices();
    test_whitespace_and_ignored();
    test_polygons();
    test_weld();
    test_errors();
    test_number_precision();
    test_round_trip();
    test_large();
    test_shared();
    int rc = cm_test_finish("obj");
    if (rc == 0 && !cm_test_shared_meshes()) {
        printf("shared meshes absent: their checks skipped\n");
        return CM_TEST_SKIP;
    }
    return rc;
}
