/* test_spread.c - tests of core/disk/spread.c, the crowding fallback: a disk map
 * and a square map with a crowded stretch of boundary (a quarter of the
 * circle, half a side, squeezed into 1e-17 of their length with the faces
 * behind them: the shape of a conformal map crowded below double precision)
 * come back valid, with the boundary on the same circle or the same sides
 * in the same cyclic order, the held vertices bit for bit, deterministically;
 * a rectangle thinner than rounding is redrawn from the turning angles and
 * the sides' 3D lengths (and is not rescued without them); a valid map
 * stays valid; a loop without a held vertex is refused. */
#include "spread.h"
#include "distortion.h"
#include "testlib.h"
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct mesh {
    int32_t nv, nf, nloop;
    double *pos, *uv;
    int32_t *tri, *loop;
} mesh;

static void free_mesh(mesh *m)
{
    free(m->pos);
    free(m->uv);
    free(m->tri);
    free(m->loop);
}

static int64_t bad_faces(const mesh *m, const double *uv)
{
    return cm_uv_count_bad(uv, m->tri, m->nf);
}

/* The unit disk in `rings` rings of `sectors` vertices each (ring k at
 * radius k / rings) around a centre vertex 0; the boundary loop is the outer
 * ring, counter-clockwise. */
static mesh polar_disk(int rings, int sectors)
{
    mesh m;
    m.nv = 1 + rings * sectors;
    m.nf = sectors * (2 * rings - 1);
    m.nloop = sectors;
    m.pos = calloc(3 * (size_t)m.nv, sizeof(double));
    m.uv = calloc(2 * (size_t)m.nv, sizeof(double));
    m.tri = malloc(3 * sizeof(int32_t) * (size_t)m.nf);
    m.loop = malloc(sizeof(int32_t) * (size_t)sectors);
    for (int k = 1; k <= rings; k++)
        for (int s = 0; s < sectors; s++) {
            int32_t v = 1 + (k - 1) * sectors + s;
            double r = (double)k / rings, a = 2 * M_PI * s / sectors;
            m.pos[3 * v] = r * cos(a);
            m.pos[3 * v + 1] = r * sin(a);
        }
    int32_t f = 0;
    for (int s = 0; s < sectors; s++) {
        int32_t t[3] = {0, 1 + s, 1 + (s + 1) % sectors};
        memcpy(m.tri + 3 * f++, t, sizeof t);
    }
    for (int k = 1; k < rings; k++)
        for (int s = 0; s < sectors; s++) {
            int32_t a = 1 + (k - 1) * sectors + s, b = 1 + (k - 1) * sectors + (s + 1) % sectors;
            int32_t c = b + sectors, d = a + sectors;
            int32_t t[6] = {a, d, c, a, c, b};
            memcpy(m.tri + 3 * f, t, sizeof t);
            f += 2;
        }
    for (int s = 0; s < sectors; s++) m.loop[s] = 1 + (rings - 1) * sectors + s;
    return m;
}

/* A monotone map of [0, L] onto itself that squeezes [0, L/4] into
 * [0, 1e-17 L]: the crowding of a conformal map, in one coordinate. */
static double squeeze(double x, double L)
{
    double q = L / 4, tiny = 1e-17 * L;
    return x <= q ? x * (tiny / q) : tiny + (x - q) * ((L - tiny) / (L - q));
}

static void test_disk(void)
{
    mesh m = polar_disk(12, 48);
    for (int32_t v = 0; v < m.nv; v++) {
        double x = m.pos[3 * v], y = m.pos[3 * v + 1], r = hypot(x, y);
        double a = atan2(y, x);
        if (a < 0) a += 2 * M_PI;
        a = squeeze(a, 2 * M_PI);
        m.uv[2 * v] = r * cos(a);
        m.uv[2 * v + 1] = r * sin(a);
    }
    int64_t before = bad_faces(&m, m.uv);
    printf("spread disk: %lld of %d faces bad before\n", (long long)before, (int)m.nf);
    CHECK(before > 0);
    uint8_t *corner = calloc((size_t)m.nv, 1);
    int32_t held = m.loop[m.nloop / 2];   /* at angle pi */
    corner[held] = 1;
    double held_uv[2] = {m.uv[2 * held], m.uv[2 * held + 1]};
    double *uv2 = malloc(2 * sizeof(double) * (size_t)m.nv);
    memcpy(uv2, m.uv, 2 * sizeof(double) * (size_t)m.nv);
    cm_spread_report rep;
    cm_error err;
    cm_status s = cm_spread_boundary(m.pos, m.nv, m.tri, m.nf, m.loop, m.nloop, corner, NULL, 1, 0, 0, m.uv,
                                     &rep, &err);
    CHECK_EQ_INT(s, CM_OK);
    printf("spread disk: lambda %g, %s weights, %d tries, bad %lld -> %lld\n", rep.lambda,
           rep.positive_weights ? "positive" : "cotan", rep.tries, (long long)rep.bad_before,
           (long long)rep.bad_after);
    CHECK(rep.lambda > 0);
    CHECK_EQ_INT(rep.bad_before, before);
    CHECK_EQ_INT(rep.bad_after, 0);
    CHECK_EQ_INT(bad_faces(&m, m.uv), 0);
    CHECK(m.uv[2 * held] == held_uv[0] && m.uv[2 * held + 1] == held_uv[1]);
    /* on the circle, in the same cyclic order (angles increase once round) */
    double e = 0, turn = 0;
    for (int32_t k = 0; k < m.nloop; k++) {
        const double *p = m.uv + 2 * m.loop[k], *q = m.uv + 2 * m.loop[(k + 1) % m.nloop];
        e = fmax(e, fabs(hypot(p[0], p[1]) - 1));
        double d = atan2(q[1], q[0]) - atan2(p[1], p[0]);
        if (d < 0) d += 2 * M_PI;
        CHECK(d > 0 && d < M_PI);
        turn += d;
    }
    CHECK_LE(e, 1e-12);
    CHECK_LE(fabs(turn - 2 * M_PI), 1e-9);
    /* deterministic */
    cm_spread_report rep2;
    s = cm_spread_boundary(m.pos, m.nv, m.tri, m.nf, m.loop, m.nloop, corner, NULL, 1, 0, 0, uv2, &rep2, &err);
    CHECK_EQ_INT(s, CM_OK);
    CHECK(memcmp(uv2, m.uv, 2 * sizeof(double) * (size_t)m.nv) == 0);
    free(uv2);
    free(corner);
    free_mesh(&m);
}

/* The square [0, n-1]^2 as an n x n grid, counter-clockwise loop from the
 * corner (0, 0). */
static mesh square(int n)
{
    mesh m;
    m.nv = n * n;
    m.nf = 2 * (n - 1) * (n - 1);
    m.nloop = 4 * (n - 1);
    m.pos = calloc(3 * (size_t)m.nv, sizeof(double));
    m.uv = calloc(2 * (size_t)m.nv, sizeof(double));
    m.tri = malloc(3 * sizeof(int32_t) * (size_t)m.nf);
    m.loop = malloc(sizeof(int32_t) * (size_t)m.nloop);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            m.pos[3 * (j * n + i)] = i;
            m.pos[3 * (j * n + i) + 1] = j;
        }
    int32_t f = 0;
    for (int j = 0; j + 1 < n; j++)
        for (int i = 0; i + 1 < n; i++) {
            int32_t a = j * n + i, b = a + 1, c = a + n + 1, d = a + n;
            int32_t t[6] = {a, b, c, a, c, d};
            memcpy(m.tri + 3 * f, t, sizeof t);
            f += 2;
        }
    int32_t k = 0;
    for (int i = 0; i < n - 1; i++) m.loop[k++] = i;                       /* bottom */
    for (int j = 0; j < n - 1; j++) m.loop[k++] = j * n + n - 1;           /* right */
    for (int i = n - 1; i > 0; i--) m.loop[k++] = (n - 1) * n + i;         /* top */
    for (int j = n - 1; j > 0; j--) m.loop[k++] = j * n;                   /* left */
    return m;
}

static void test_square(void)
{
    int n = 17;
    double L = n - 1;
    mesh m = square(n);
    /* the bottom half of the square squeezed towards x = 0 near the bottom
     * side: its first quarter collapses (and the faces above it) */
    for (int32_t v = 0; v < m.nv; v++) {
        double x = m.pos[3 * v], y = m.pos[3 * v + 1];
        double w = y <= L / 2 ? 1 - 2 * y / L : 0;   /* 1 at the bottom, 0 from the middle up */
        m.uv[2 * v] = w * squeeze(x, L) + (1 - w) * x;
        m.uv[2 * v + 1] = y;
    }
    int64_t before = bad_faces(&m, m.uv);
    printf("spread square: %lld of %d faces bad before\n", (long long)before, (int)m.nf);
    CHECK(before > 0);
    uint8_t *corner = calloc((size_t)m.nv, 1);
    int32_t corners[4] = {0, n - 1, n * n - 1, (n - 1) * n};
    double cuv[8];
    for (int c = 0; c < 4; c++) {
        corner[corners[c]] = 1;
        cuv[2 * c] = m.uv[2 * corners[c]];
        cuv[2 * c + 1] = m.uv[2 * corners[c] + 1];
    }
    cm_spread_report rep;
    cm_error err;
    cm_status s = cm_spread_boundary(m.pos, m.nv, m.tri, m.nf, m.loop, m.nloop, corner, NULL, 0, 0, 0, m.uv,
                                     &rep, &err);
    CHECK_EQ_INT(s, CM_OK);
    printf("spread square: lambda %g, %s weights, bad %lld -> %lld, %d pocket vertices\n", rep.lambda,
           rep.positive_weights ? "positive" : "cotan", (long long)rep.bad_before, (long long)rep.bad_after,
           (int)rep.pocket_vertices);
    CHECK(rep.lambda > 0);
    /* a grid has no pocket: every interior vertex's boundary neighbours are
     * contiguous along the loop (also at the corners, across the loop's
     * start), so no vertex's pull towards the boundary is weakened */
    CHECK_EQ_INT(rep.pocket_vertices, 0);
    CHECK(rep.boundary_weight == 1.0);
    CHECK_EQ_INT(bad_faces(&m, m.uv), 0);
    for (int c = 0; c < 4; c++)
        CHECK(m.uv[2 * corners[c]] == cuv[2 * c] && m.uv[2 * corners[c] + 1] == cuv[2 * c + 1]);
    /* every boundary vertex on its side, strictly ordered along it */
    for (int32_t k = 0; k < m.nloop; k++) {
        int side = k / (n - 1), j = k % (n - 1);
        const double *p = m.uv + 2 * m.loop[k];
        double along = side == 0 ? p[0] : side == 1 ? p[1] : side == 2 ? L - p[0] : L - p[1];
        double off = side == 0 ? p[1] : side == 1 ? p[0] - L : side == 2 ? p[1] - L : p[0];
        CHECK_LE(fabs(off), 1e-12);
        if (j > 0) {
            const double *q = m.uv + 2 * m.loop[k - 1];
            double prev = side == 0 ? q[0] : side == 1 ? q[1] : side == 2 ? L - q[0] : L - q[1];
            CHECK(along > prev);
        }
    }
    free(corner);
    free_mesh(&m);
}

/* A square whose map is a rectangle thinner than rounding (every face
 * collapsed, the corners themselves crowded): kept corners cannot help, the
 * redrawn polygon (turning 90 degrees at each corner, sides by their 3D
 * lengths) gives the square back: QC 1, the first corner held. Without the
 * turning angles the corners stay and nothing valid is found. */
static void test_redrawn_corners(void)
{
    int n = 9;
    mesh m = square(n);
    for (int32_t v = 0; v < m.nv; v++) {
        m.uv[2 * v] = 1e-17 * m.pos[3 * v];
        m.uv[2 * v + 1] = m.pos[3 * v + 1];
    }
    uint8_t *corner = calloc((size_t)m.nv, 1);
    double *turning = calloc((size_t)m.nv, sizeof(double));
    int32_t corners[4] = {0, n - 1, n * n - 1, (n - 1) * n};
    for (int c = 0; c < 4; c++) {
        corner[corners[c]] = 1;
        turning[corners[c]] = M_PI / 2;
    }
    double *kept = malloc(2 * sizeof(double) * (size_t)m.nv);
    memcpy(kept, m.uv, 2 * sizeof(double) * (size_t)m.nv);
    cm_spread_report rep;
    cm_error err;
    CHECK_EQ_INT(cm_spread_boundary(m.pos, m.nv, m.tri, m.nf, m.loop, m.nloop, corner, NULL, 0, 0, 0, kept,
                                    &rep, &err), CM_OK);
    CHECK(rep.lambda == 0);   /* nothing valid with the corners where they are */
    CHECK(rep.bad_after > 0);
    CHECK_EQ_INT(cm_spread_boundary(m.pos, m.nv, m.tri, m.nf, m.loop, m.nloop, corner, turning, 0, 0, 0, m.uv,
                                    &rep, &err), CM_OK);
    printf("spread redrawn: lambda %g, corners redrawn %d, bad %lld -> %lld\n", rep.lambda, rep.corners_redrawn,
           (long long)rep.bad_before, (long long)rep.bad_after);
    CHECK(rep.lambda > 0);
    CHECK_EQ_INT(rep.corners_redrawn, 1);
    CHECK_EQ_INT(rep.bad_before, m.nf);
    CHECK_EQ_INT(bad_faces(&m, m.uv), 0);
    CHECK(m.uv[0] == 0.0 && m.uv[1] == 0.0);
    /* the square again, up to the scale (perimeter kept: 2 (n - 1) (1 + 1e-17)) */
    double scale = m.uv[2 * corners[2] + 1] / (n - 1), e = 0;
    for (int32_t v = 0; v < m.nv; v++)
        e = fmax(e, hypot(m.uv[2 * v] - scale * m.pos[3 * v], m.uv[2 * v + 1] - scale * m.pos[3 * v + 1]));
    CHECK_LE(fabs(scale - 0.5), 1e-12);
    CHECK_LE(e, 1e-12);
    free(kept);
    free(turning);
    free(corner);
    free_mesh(&m);
}

/* A valid map stays valid: on the polar disk the identity's boundary is
 * uniform in angle and in arc length alike, so every try reproduces the
 * identity (the cotan Laplacian is exact on linear functions) to rounding. */
static void test_valid_kept(void)
{
    mesh m = polar_disk(6, 24);
    for (int32_t v = 0; v < m.nv; v++) {
        m.uv[2 * v] = m.pos[3 * v];
        m.uv[2 * v + 1] = m.pos[3 * v + 1];
    }
    uint8_t *corner = calloc((size_t)m.nv, 1);
    corner[m.loop[0]] = 1;
    cm_spread_report rep;
    cm_error err;
    cm_status s = cm_spread_boundary(m.pos, m.nv, m.tri, m.nf, m.loop, m.nloop, corner, NULL, 1, 0, 0, m.uv,
                                     &rep, &err);
    CHECK_EQ_INT(s, CM_OK);
    CHECK_EQ_INT(rep.bad_before, 0);
    CHECK(rep.lambda > 0);
    CHECK_EQ_INT(bad_faces(&m, m.uv), 0);
    double e = 0;
    for (int32_t v = 0; v < m.nv; v++)
        e = fmax(e, hypot(m.uv[2 * v] - m.pos[3 * v], m.uv[2 * v + 1] - m.pos[3 * v + 1]));
    printf("spread valid: lambda %g, largest move %.3g\n", rep.lambda, e);
    CHECK_LE(e, 1e-12);   /* uniform by arc length is the identity's own boundary */
    free(corner);
    free_mesh(&m);
}

static void test_no_corner(void)
{
    mesh m = polar_disk(3, 8);
    uint8_t *corner = calloc((size_t)m.nv, 1);
    cm_spread_report rep;
    cm_error err;
    cm_status s = cm_spread_boundary(m.pos, m.nv, m.tri, m.nf, m.loop, m.nloop, corner, NULL, 1, 0, 0, m.uv,
                                     &rep, &err);
    CHECK_EQ_INT(s, CM_ERR_INTERNAL);
    CHECK(strstr(err.message, "corner") != NULL);
    free(corner);
    free_mesh(&m);
}

int main(void)
{
    test_disk();
    test_square();
    test_redrawn_corners();
    test_valid_kept();
    test_no_corner();
    return cm_test_finish("spread");
}
