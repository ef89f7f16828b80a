/* test_harmonic.c - tests of core/disk/harmonic.c: the cotan-harmonic interior
 * reproduces an affine map of a planar mesh (linear functions are discrete
 * harmonic for the cotan Laplacian, also with the negative weights of a
 * jittered, non-Delaunay grid); positions that would fold are not used;
 * positions that repair a fold are; a degenerate 3D face, vertices in no
 * face and a mesh without free vertices leave the UVs alone; create/apply
 * reused for a second boundary; floored cotangents leave no negative
 * weight and embed a grid with its boundary on a circle. */
#include "harmonic.h"
#include "testlib.h"
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct grid {
    int32_t nv, nf;
    double *pos, *uv;
    int32_t *tri;
    uint8_t *fixed;
} grid;

/* n x n planar grid, interior vertices jittered by up to 0.45 of the
 * spacing (deterministic), diagonals alternating: many obtuse triangles and
 * non-Delaunay edges. */
static grid make_grid(int n)
{
    grid g;
    g.nv = n * n;
    g.nf = 2 * (n - 1) * (n - 1);
    g.pos = calloc(3 * (size_t)g.nv, sizeof(double));
    g.uv = calloc(2 * (size_t)g.nv, sizeof(double));
    g.tri = malloc(3 * sizeof(int32_t) * (size_t)g.nf);
    g.fixed = calloc((size_t)g.nv, 1);
    uint32_t seed = 12345;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            int32_t v = j * n + i;
            double jx = 0, jy = 0;
            int boundary = i == 0 || j == 0 || i == n - 1 || j == n - 1;
            if (!boundary) {
                seed = seed * 1664525u + 1013904223u;
                jx = 0.9 * ((seed >> 8) / 16777216.0 - 0.5);
                seed = seed * 1664525u + 1013904223u;
                jy = 0.9 * ((seed >> 8) / 16777216.0 - 0.5);
            }
            g.pos[3 * v] = i + jx;
            g.pos[3 * v + 1] = j + jy;
            g.fixed[v] = (uint8_t)boundary;
        }
    int32_t f = 0;
    for (int j = 0; j + 1 < n; j++)
        for (int i = 0; i + 1 < n; i++) {
            int32_t a = j * n + i, b = a + 1, c = a + n + 1, d = a + n;
            if ((i + j) % 2) {
                int32_t t[6] = {a, b, c, a, c, d};
                memcpy(g.tri + 3 * f, t, sizeof t);
            } else {
                int32_t t[6] = {a, b, d, b, c, d};
                memcpy(g.tri + 3 * f, t, sizeof t);
            }
            f += 2;
        }
    return g;
}

static void free_grid(grid *g)
{
    free(g->pos);
    free(g->uv);
    free(g->tri);
    free(g->fixed);
}

static void affine(const double *p, double *u)
{
    u[0] = 0.7 * p[0] - 0.4 * p[1] + 3.0;
    u[1] = 0.2 * p[0] + 1.3 * p[1] - 1.0;
}

static void test_affine(void)
{
    grid g = make_grid(14);
    /* boundary on the affine image, interior at the plain positions
     * (a different, also flip-free map) */
    for (int32_t v = 0; v < g.nv; v++) {
        if (g.fixed[v]) affine(g.pos + 3 * v, g.uv + 2 * v);
        else { g.uv[2 * v] = g.pos[3 * v]; g.uv[2 * v + 1] = g.pos[3 * v + 1]; }
    }
    cm_harmonic_report rep;
    cm_error err;
    memset(&err, 0, sizeof err);
    CHECK_EQ_INT(cm_harmonic_interior(g.pos, g.nv, g.tri, g.nf, g.fixed, g.uv, &rep, &err), CM_OK);
    CHECK_EQ_INT(rep.used, 1);
    CHECK_EQ_INT(rep.interior_vertices, 12 * 12);
    CHECK(rep.negative_weights > 0);   /* the jitter made non-Delaunay edges */
    CHECK_LE(rep.residual, 1e-12);
    CHECK_EQ_INT(rep.bad_after, 0);
    double worst = 0;
    for (int32_t v = 0; v < g.nv; v++) {
        double u[2];
        affine(g.pos + 3 * v, u);
        worst = fmax(worst, hypot(g.uv[2 * v] - u[0], g.uv[2 * v + 1] - u[1]));
    }
    CHECK_LE(worst, 1e-11);

    /* the same factor for a second boundary (a rotation by 90 degrees) */
    cm_harmonic *h = NULL;
    CHECK_EQ_INT(cm_harmonic_create(g.pos, g.nv, g.tri, g.nf, g.fixed, &h, &err), CM_OK);
    CHECK(h != NULL);
    for (int32_t v = 0; v < g.nv; v++) {
        g.uv[2 * v] = g.fixed[v] ? -g.pos[3 * v + 1] : 0.5;
        g.uv[2 * v + 1] = g.fixed[v] ? g.pos[3 * v] : 0.5;
    }
    if (h) {
        CHECK_EQ_INT(cm_harmonic_apply(h, g.tri, g.nf, g.uv, &rep, &err), CM_OK);
        CHECK_EQ_INT(rep.used, 1);
        CHECK(rep.bad_before > 0);   /* every interior vertex at one point */
        worst = 0;
        for (int32_t v = 0; v < g.nv; v++)
            worst = fmax(worst, hypot(g.uv[2 * v] + g.pos[3 * v + 1], g.uv[2 * v + 1] - g.pos[3 * v]));
        CHECK_LE(worst, 1e-11);
    }
    cm_harmonic_free(h);
    free_grid(&g);
}

/* Floored cotangents (cm_harmonic_create_floored): no negative weight is
 * left, and with the boundary on a circle (convex) the map of the jittered,
 * non-Delaunay grid is an embedding: every face positively oriented. The
 * plain weights are negative there (test_affine). */
static void test_floored(void)
{
    grid g = make_grid(14);
    double c = 6.5;   /* the grid's centre */
    for (int32_t v = 0; v < g.nv; v++) {
        double x = g.pos[3 * v] - c, y = g.pos[3 * v + 1] - c, a = atan2(y, x);
        g.uv[2 * v] = g.fixed[v] ? cos(a) : 0.0;
        g.uv[2 * v + 1] = g.fixed[v] ? sin(a) : 0.0;
    }
    cm_harmonic *h = NULL;
    cm_error err;
    memset(&err, 0, sizeof err);
    CHECK_EQ_INT(cm_harmonic_create_floored(g.pos, g.nv, g.tri, g.nf, g.fixed, 0.01, NULL, &h, &err), CM_OK);
    cm_harmonic_report rep;
    if (h) {
        CHECK_EQ_INT(cm_harmonic_apply(h, g.tri, g.nf, g.uv, &rep, &err), CM_OK);
        CHECK_EQ_INT(rep.negative_weights, 0);
        CHECK_EQ_INT(rep.used, 1);
        CHECK_EQ_INT(rep.bad_after, 0);
        CHECK_LE(rep.residual, 1e-12);
        int64_t negative = 0;
        for (int32_t f = 0; f < g.nf; f++) {
            const double *p = g.uv + 2 * g.tri[3 * f], *q = g.uv + 2 * g.tri[3 * f + 1],
                         *r = g.uv + 2 * g.tri[3 * f + 2];
            negative += (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]) <= 0;
        }
        CHECK_EQ_INT(negative, 0);
    }
    cm_harmonic_free(h);
    free_grid(&g);
}

/* A square fan in 3D (spokes of weight 1) with a non-convex UV boundary:
 * the harmonic centre, the corners' average, lies behind the reflex corner
 * B and flips its faces (A, B, c), (B, C, c); the given centre is in the
 * kernel. */
static const double FAN_POS[] = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0, 0, 0, 0};
static const int32_t FAN_TRI[] = {0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4};
static const uint8_t FAN_FIXED[] = {1, 1, 1, 1, 0};

static void test_fold_not_used(void)
{
    double uv[] = {0, 0, 2, 1.2, 4, 0, 2, 3, 2, 2}, uv0[10];
    memcpy(uv0, uv, sizeof uv);
    cm_harmonic_report rep;
    cm_error err;
    memset(&err, 0, sizeof err);
    CHECK_EQ_INT(cm_harmonic_interior(FAN_POS, 5, FAN_TRI, 4, FAN_FIXED, uv, &rep, &err), CM_OK);
    CHECK_EQ_INT(rep.used, 0);
    CHECK_EQ_INT(rep.bad_before, 0);
    CHECK_EQ_INT(rep.bad_after, 2);   /* both faces at B */
    CHECK(memcmp(uv, uv0, sizeof uv) == 0);
}

static void test_fold_repaired(void)
{
    /* convex boundary, centre given outside: the harmonic centre (2, 2) */
    double uv[] = {0, 0, 4, 0, 4, 4, 0, 4, 10, 10};
    cm_harmonic_report rep;
    cm_error err;
    memset(&err, 0, sizeof err);
    CHECK_EQ_INT(cm_harmonic_interior(FAN_POS, 5, FAN_TRI, 4, FAN_FIXED, uv, &rep, &err), CM_OK);
    CHECK_EQ_INT(rep.used, 1);
    CHECK(rep.bad_before >= 1);
    CHECK_EQ_INT(rep.bad_after, 0);
    CHECK_NEAR(uv[8], 2.0, 1e-14);
    CHECK_NEAR(uv[9], 2.0, 1e-14);
}

static void test_left_alone(void)
{
    cm_harmonic_report rep;
    cm_error err;
    memset(&err, 0, sizeof err);
    /* a degenerate 3D face: the centre on the edge between corners 0, 1 */
    double pos[15];
    memcpy(pos, FAN_POS, sizeof pos);
    pos[12] = 0; pos[13] = -1;
    double uv[] = {0, 0, 4, 0, 4, 4, 0, 4, 1, 1}, uv0[10];
    memcpy(uv0, uv, sizeof uv);
    CHECK_EQ_INT(cm_harmonic_interior(pos, 5, FAN_TRI, 4, FAN_FIXED, uv, &rep, &err), CM_OK);
    CHECK_EQ_INT(rep.used, 0);
    CHECK_EQ_INT(rep.bad_after, -1);
    CHECK(memcmp(uv, uv0, sizeof uv) == 0);
    /* every vertex fixed: nothing to solve */
    const uint8_t all[5] = {1, 1, 1, 1, 1};
    CHECK_EQ_INT(cm_harmonic_interior(FAN_POS, 5, FAN_TRI, 4, all, uv, &rep, &err), CM_OK);
    CHECK_EQ_INT(rep.used, 0);
    CHECK_EQ_INT(rep.interior_vertices, 0);
    CHECK(memcmp(uv, uv0, sizeof uv) == 0);
    /* a sixth vertex in no face keeps its UV, even a NaN */
    double pos6[18], uv6[12];
    memcpy(pos6, FAN_POS, sizeof FAN_POS);
    pos6[15] = pos6[16] = pos6[17] = 7;
    memcpy(uv6, uv0, sizeof uv0);
    uv6[10] = NAN;
    uv6[11] = 5;
    const uint8_t fixed6[6] = {1, 1, 1, 1, 0, 0};
    CHECK_EQ_INT(cm_harmonic_interior(pos6, 6, FAN_TRI, 4, fixed6, uv6, &rep, &err), CM_OK);
    CHECK_EQ_INT(rep.used, 1);
    CHECK_EQ_INT(rep.interior_vertices, 1);
    CHECK(isnan(uv6[10]));
    CHECK(uv6[11] == 5);
    CHECK_NEAR(uv6[8], 2.0, 1e-14);
}

int main(void)
{
    test_affine();
    test_floored();
    test_fold_not_used();
    test_fold_repaired();
    test_left_alone();
    return cm_test_finish("harmonic");
}
