/* test_intrinsic.c - stage 0 (core/mesh/intrinsic.c): Lawson flips to the
 * intrinsic Delaunay triangulation and intrinsic edge splits.
 *
 * Planar meshes check the flipped lengths against the true distances
 * (a flat convex domain: every intrinsic edge is a straight segment);
 * curved meshes check that the metric is kept (vertex angle sums, area);
 * small hand-made triangulations check the refusals (multi-edge, loop,
 * keep_two). */
#include "intrinsic.h"
#include "testlib.h"
#include <stdint.h>
#include <string.h>

/* ---- helpers ------------------------------------------------------------ */

static uint64_t rng_state = 12345;
static double rnd(void) /* deterministic, in [0,1) */
{
    rng_state = rng_state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

static double dist3(const double *p, int32_t a, int32_t b)
{
    double dx = p[3 * a] - p[3 * b], dy = p[3 * a + 1] - p[3 * b + 1], dz = p[3 * a + 2] - p[3 * b + 2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

/* Triangulation of positions (3 per vertex) with lengths from 3D distances. */
static cm_tri *tri_from_positions(const double *pos, int32_t nv, const int32_t *tris, int32_t nf)
{
    cm_tri *t = cm_tri_create(nv, nf, nv, nf);
    if (!t) return NULL;
    memcpy(t->tri, tris, 3 * (size_t)nf * sizeof *tris);
    if (cm_tri_build_twins(t, NULL) != CM_OK) { cm_tri_free(t); return NULL; }
    for (int32_t h = 0; h < 3 * nf; h++) t->len[h] = dist3(pos, t->tri[h], t->tri[cm_next(h)]);
    return t;
}

/* A skewed, jittered (nx+1) x (ny+1) grid in the plane z = 0 (cells are
 * parallelograms, so one diagonal of each is the non-Delaunay one) with
 * diagonals chosen by mode: 0 random, 1 always the bad one. Jitter up to
 * 0.2 keeps every triangle positively oriented (the thinnest, with the
 * bad diagonal, has height 0.3). */
static void skew_grid(int nx, int ny, double jitter, int mode, double **pos_out, int32_t **tri_out,
                      int32_t *nv, int32_t *nf)
{
    *nv = (nx + 1) * (ny + 1);
    *nf = 2 * nx * ny;
    double *pos = malloc(3 * (size_t)*nv * sizeof *pos);
    int32_t *tri = malloc(3 * (size_t)*nf * sizeof *tri);
    for (int j = 0; j <= ny; j++)
        for (int i = 0; i <= nx; i++) {
            int v = j * (nx + 1) + i;
            pos[3 * v] = i + 0.6 * j + jitter * (rnd() - 0.5);
            pos[3 * v + 1] = 0.5 * j + jitter * (rnd() - 0.5);
            pos[3 * v + 2] = 0;
        }
    int32_t f = 0;
    for (int j = 0; j < ny; j++)
        for (int i = 0; i < nx; i++) {
            int32_t a = j * (nx + 1) + i, b = a + 1, c = a + nx + 2, d = a + nx + 1;
            /* Diagonal a-c is the long (non-Delaunay) one of the cell a,b,c,d. */
            int bad = mode == 1 ? 1 : rnd() < 0.5;
            if (bad) {
                int32_t t0[6] = {a, b, c, a, c, d};
                memcpy(tri + 3 * f, t0, sizeof t0);
            } else {
                int32_t t0[6] = {a, b, d, b, c, d};
                memcpy(tri + 3 * f, t0, sizeof t0);
            }
            f += 2;
        }
    *pos_out = pos;
    *tri_out = tri;
}

static int cmp_i64(const void *x, const void *y)
{
    int64_t a = *(const int64_t *)x, b = *(const int64_t *)y;
    return (a > b) - (a < b);
}

/* Twins consistent, lengths equal on twins, positive and satisfying the
 * strict triangle inequality, no loop and no multi-edge. */
static int tri_consistent(const cm_tri *t)
{
    int ok = 1;
    int32_t nh = 3 * t->nf;
    for (int32_t h = 0; h < nh; h++) {
        int32_t g = t->twin[h];
        if (t->tri[h] == t->tri[cm_next(h)]) ok = 0;
        if (t->tri[h] < 0 || t->tri[h] >= t->nv) ok = 0;
        if (!(t->len[h] > 0)) ok = 0;
        double a = t->len[h], b = t->len[cm_next(h)], c = t->len[cm_prev(h)];
        if (!(a < b + c)) ok = 0;
        if (g >= 0) {
            if (g >= nh || t->twin[g] != h) ok = 0;
            else if (t->tri[g] != t->tri[cm_next(h)] || t->tri[cm_next(g)] != t->tri[h]) ok = 0;
            else if (t->len[g] != t->len[h]) ok = 0;
        }
    }
    /* Multi-edges: sort the undirected edges (one per twin pair). */
    int64_t *key = malloc((nh > 0 ? (size_t)nh : 1) * sizeof *key);
    int32_t ne = 0;
    for (int32_t h = 0; h < nh; h++) {
        int32_t g = t->twin[h];
        if (g >= 0 && g < h) continue;
        int64_t a = t->tri[h], b = t->tri[cm_next(h)];
        key[ne++] = a < b ? a * t->nv + b : b * t->nv + a;
    }
    qsort(key, (size_t)ne, sizeof *key, cmp_i64);
    for (int32_t i = 1; i < ne; i++)
        if (key[i] == key[i - 1]) ok = 0;
    free(key);
    return ok;
}

/* Faces not positively oriented in the plane z = 0. */
static int32_t count_inverted(const double *pos, const cm_tri *t)
{
    int32_t n = 0;
    for (int32_t f = 0; f < t->nf; f++) {
        const double *a = pos + 3 * t->tri[3 * f], *b = pos + 3 * t->tri[3 * f + 1],
                     *c = pos + 3 * t->tri[3 * f + 2];
        double cr = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if (!(cr > 0)) n++;
    }
    return n;
}

/* Sum of corner angles at each vertex. */
static double *angle_sums(const cm_tri *t)
{
    double *s = calloc((size_t)t->nv, sizeof *s);
    for (int32_t h = 0; h < 3 * t->nf; h++) s[t->tri[cm_prev(h)]] += cm_tri_corner_angle(t, h);
    return s;
}

/* Area by Kahan's stable Heron formula. */
static double tri_area(const cm_tri *t)
{
    double A = 0;
    for (int32_t f = 0; f < t->nf; f++) {
        double x = t->len[3 * f], y = t->len[3 * f + 1], z = t->len[3 * f + 2], w;
        if (x < y) { w = x; x = y; y = w; }
        if (y < z) { w = y; y = z; z = w; }
        if (x < y) { w = x; x = y; y = w; }
        A += 0.25 * sqrt((x + (y + z)) * (z - (x - y)) * (z + (x - y)) * (x + (y - z)));
    }
    return A;
}

static int progress_calls;
static double progress_last;
static int progress_bad;
static int progress_cancel;
static int on_progress(void *user, cm_stage s, double frac)
{
    (void)user;
    progress_calls++;
    progress_last = frac;
    if (s != CM_STAGE_INTRINSIC || !(frac >= 0 && frac <= 1)) progress_bad++;
    return progress_cancel;
}

/* ---- tests -------------------------------------------------------------- */

/* Planar grid: Delaunay afterwards, lengths are true distances, the faces
 * are positively oriented in the plane (an embedded triangulation). */
static void test_planar_grid(void)
{
    double *pos; int32_t *tris, nv, nf;
    skew_grid(30, 25, 0.2, 0, &pos, &tris, &nv, &nf);
    cm_tri *t = tri_from_positions(pos, nv, tris, nf);
    CHECK(t != NULL);
    CHECK_EQ_INT(count_inverted(pos, t), 0);
    int64_t before = cm_intrinsic_count_nondelaunay(t, 1e-12);
    CHECK(before > 100);
    cm_intrinsic_report rep;
    cm_error err;
    CHECK_EQ_INT(cm_intrinsic_delaunay(t, NULL, NULL, &rep, &err), CM_OK);
    CHECK_EQ_INT(rep.nondelaunay_before, before);
    CHECK(rep.flips >= before);
    CHECK_EQ_INT(rep.nondelaunay_after, 0);
    CHECK_EQ_INT(rep.skipped, 0);
    CHECK_EQ_INT(cm_intrinsic_count_nondelaunay(t, 1e-12), 0);
    CHECK(tri_consistent(t));
    CHECK_EQ_INT(t->nf, nf);
    double worst = 0;
    for (int32_t h = 0; h < 3 * nf; h++) {
        double d = dist3(pos, t->tri[h], t->tri[cm_next(h)]);
        double e = fabs(t->len[h] - d) / d;
        if (e > worst) worst = e;
    }
    CHECK_LE(worst, 1e-12);
    CHECK_EQ_INT(count_inverted(pos, t), 0);
    printf("planar grid: %d faces, %lld non-Delaunay, %lld flips, max rel length error %.2e\n",
           (int)nf, (long long)before, (long long)rep.flips, worst);
    cm_tri_free(t);
    free(pos);
    free(tris);
}

/* A fan of a convex polygon from one vertex: many cascading flips. */
static void test_fan(void)
{
    const int n = 60;
    double *pos = malloc(3 * (size_t)n * sizeof *pos);
    int32_t *tris = malloc(3 * (size_t)(n - 2) * sizeof *tris);
    for (int i = 0; i < n; i++) {
        double a = 2 * M_PI * (i + 0.3 * rnd()) / n;
        pos[3 * i] = 3.0 * cos(a);
        pos[3 * i + 1] = sin(a);
        pos[3 * i + 2] = 0;
    }
    for (int i = 0; i < n - 2; i++) { tris[3 * i] = 0; tris[3 * i + 1] = i + 1; tris[3 * i + 2] = i + 2; }
    cm_tri *t = tri_from_positions(pos, n, tris, n - 2);
    cm_intrinsic_report rep;
    CHECK_EQ_INT(cm_intrinsic_delaunay(t, NULL, NULL, &rep, NULL), CM_OK);
    CHECK(rep.flips > 0);
    CHECK_EQ_INT(rep.nondelaunay_after, 0);
    CHECK_EQ_INT(cm_intrinsic_count_nondelaunay(t, 1e-12), 0);
    CHECK(tri_consistent(t));
    double worst = 0;
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        double d = dist3(pos, t->tri[h], t->tri[cm_next(h)]);
        if (fabs(t->len[h] - d) / d > worst) worst = fabs(t->len[h] - d) / d;
    }
    CHECK_LE(worst, 1e-12);
    printf("fan: %d faces, %lld flips, max rel length error %.2e\n", n - 2, (long long)rep.flips, worst);
    cm_tri_free(t);
    free(pos);
    free(tris);
}

/* The skewed grid wrapped onto a sphere patch: curved, so flips change the
 * surface's edges but not its metric. */
static cm_tri *sphere_patch(int nx, int ny, int mode, double **pos_out)
{
    double *pos; int32_t *tris, nv, nf;
    skew_grid(nx, ny, 0.2, mode, &pos, &tris, &nv, &nf);
    for (int32_t v = 0; v < nv; v++) {
        double u = 0.08 * pos[3 * v] - 0.8, w = 0.08 * pos[3 * v + 1] - 0.5;
        pos[3 * v] = cos(w) * cos(u);
        pos[3 * v + 1] = cos(w) * sin(u);
        pos[3 * v + 2] = sin(w);
    }
    cm_tri *t = tri_from_positions(pos, nv, tris, nf);
    free(tris);
    if (pos_out) *pos_out = pos; else free(pos);
    return t;
}

static void test_curved(void)
{
    cm_tri *t = sphere_patch(24, 20, 0, NULL);
    double *s0 = angle_sums(t), A0 = tri_area(t);
    int64_t before = cm_intrinsic_count_nondelaunay(t, 1e-12);
    CHECK(before > 50);
    cm_intrinsic_report rep;
    CHECK_EQ_INT(cm_intrinsic_delaunay(t, NULL, NULL, &rep, NULL), CM_OK);
    CHECK(rep.flips > 0);
    CHECK_EQ_INT(rep.nondelaunay_after, cm_intrinsic_count_nondelaunay(t, 1e-12));
    CHECK(rep.nondelaunay_after <= rep.skipped);
    CHECK_EQ_INT(rep.nondelaunay_after, 0);
    CHECK(tri_consistent(t));
    double *s1 = angle_sums(t), worst = 0;
    for (int32_t v = 0; v < t->nv; v++)
        if (fabs(s1[v] - s0[v]) > worst) worst = fabs(s1[v] - s0[v]);
    CHECK_LE(worst, 1e-12);
    CHECK_NEAR(tri_area(t), A0, 1e-12 * A0);
    printf("sphere patch: %d faces, %lld non-Delaunay, %lld flips, angle sum drift %.2e, "
           "area drift %.2e\n", (int)t->nf, (long long)before, (long long)rep.flips, worst,
           fabs(tri_area(t) - A0) / A0);
    free(s0);
    free(s1);
    cm_tri_free(t);
}

/* Lengths of a symmetric table, per halfedge. */
static void set_lengths(cm_tri *t, const double L[][8])
{
    for (int32_t h = 0; h < 3 * t->nf; h++) t->len[h] = L[t->tri[h]][t->tri[cm_next(h)]];
}

/* A cone vertex P of degree 3 inside the triangle ABC, with PC long enough
 * that its opposite angles sum to more than pi; flipping PC would create a
 * second edge A-B. Refused; nothing changes. */
static void test_refuse_multi_edge(void)
{
    enum { A, B, C, P };
    int32_t tris[] = {A, B, P, B, C, P, C, A, P};
    cm_tri *t = cm_tri_create(4, 3, 4, 3);
    memcpy(t->tri, tris, sizeof tris);
    CHECK_EQ_INT(cm_tri_build_twins(t, NULL), CM_OK);
    double L[8][8] = {{0}};
    L[A][B] = L[B][A] = 1; L[B][C] = L[C][B] = 1; L[C][A] = L[A][C] = 1;
    L[P][A] = L[A][P] = 1; L[P][B] = L[B][P] = 1; L[P][C] = L[C][P] = 1.9;
    set_lengths(t, L);
    int32_t tri0[9];
    memcpy(tri0, t->tri, sizeof tri0);
    cm_intrinsic_report rep;
    CHECK_EQ_INT(cm_intrinsic_delaunay(t, NULL, NULL, &rep, NULL), CM_OK);
    CHECK_EQ_INT(rep.nondelaunay_before, 1);
    CHECK_EQ_INT(rep.flips, 0);
    CHECK_EQ_INT(rep.skipped, 1);
    CHECK_EQ_INT(rep.nondelaunay_after, 1);
    CHECK(memcmp(tri0, t->tri, sizeof tri0) == 0);
    CHECK(tri_consistent(t));
    cm_tri_free(t);
}

/* Two faces (a,b,c) and (b,a,c) on both sides of a long edge a-b: flipping
 * it would make the loop c-c. The two copies of edge c-a enclose a bigon
 * filled by a vertex e; the two copies of b-c are boundary. Twins are set
 * by hand because the vertex pairs are not unique. */
static void test_refuse_loop(void)
{
    enum { a, b, c, e };
    int32_t tris[] = {a, b, c, b, a, c, a, c, e, c, a, e};
    int32_t twin[] = {3, -1, 6, 0, 9, -1, 2, 11, 10, 4, 8, 7};
    cm_tri *t = cm_tri_create(4, 4, 4, 4);
    memcpy(t->tri, tris, sizeof tris);
    memcpy(t->twin, twin, sizeof twin);
    double L[8][8] = {{0}};
    L[a][b] = L[b][a] = 1.9; L[b][c] = L[c][b] = 1; L[c][a] = L[a][c] = 1;
    L[c][e] = L[e][c] = 0.6; L[e][a] = L[a][e] = 0.6;
    set_lengths(t, L);
    double *s0 = angle_sums(t);
    cm_intrinsic_report rep;
    CHECK_EQ_INT(cm_intrinsic_delaunay(t, NULL, NULL, &rep, NULL), CM_OK);
    CHECK_EQ_INT(rep.nondelaunay_before, 1);
    CHECK_EQ_INT(rep.flips, 0);
    CHECK_EQ_INT(rep.skipped, 1);
    CHECK_EQ_INT(rep.nondelaunay_after, 1);
    CHECK(memcmp(tris, t->tri, sizeof tris) == 0);
    CHECK(memcmp(twin, t->twin, sizeof twin) == 0);
    int loops = 0;
    for (int h = 0; h < 12; h++) loops += t->tri[h] == t->tri[cm_next(h)];
    CHECK_EQ_INT(loops, 0);
    double *s1 = angle_sums(t);
    for (int v = 0; v < 4; v++) CHECK_NEAR(s1[v], s0[v], 1e-15);
    free(s0);
    free(s1);
    cm_tri_free(t);
}

/* A long rhombus of two triangles: its diagonal v-y is non-Delaunay, and
 * flipping it would leave v (and y) with one triangle. */
static void test_keep_two(void)
{
    enum { v, x, y, z };
    double pos[] = {0, 2, 0, -1, 0, 0, 0, -2, 0, 1, 0, 0};
    int32_t tris[] = {v, x, y, v, y, z};
    /* run 0: no protection; 1: protect v; 2: protect y (the two endpoints,
     * each seen from one side of the edge); 3: protect x, not an endpoint. */
    for (int run = 0; run < 4; run++) {
        cm_tri *t = tri_from_positions(pos, 4, tris, 2);
        uint8_t keep[4] = {0, 0, 0, 0};
        if (run == 1) keep[v] = 1;
        if (run == 2) keep[y] = 1;
        if (run == 3) keep[x] = 1;
        int refuse = run == 1 || run == 2;
        cm_intrinsic_report rep;
        CHECK_EQ_INT(cm_intrinsic_delaunay(t, run ? keep : NULL, NULL, &rep, NULL), CM_OK);
        CHECK_EQ_INT(rep.nondelaunay_before, 1);
        CHECK_EQ_INT(rep.flips, (refuse ? 0 : 1));
        CHECK_EQ_INT(rep.skipped, (refuse ? 1 : 0));
        CHECK_EQ_INT(rep.nondelaunay_after, (refuse ? 1 : 0));
        CHECK(tri_consistent(t));
        int corners_v = 0, corners_y = 0;
        for (int h = 0; h < 6; h++) {
            corners_v += t->tri[h] == v;
            corners_y += t->tri[h] == y;
        }
        CHECK_EQ_INT(corners_v, (refuse ? 2 : 1));
        CHECK_EQ_INT(corners_y, (refuse ? 2 : 1));
        if (!refuse) {
            /* The new diagonal x-z has length 2. */
            for (int h = 0; h < 6; h++)
                if (t->twin[h] >= 0) CHECK_NEAR(t->len[h], 2.0, 1e-15);
        }
        cm_tri_free(t);
    }
}

/* keep_two on every boundary vertex of a grid whose diagonals are all the
 * bad ones: the two acute corners' flips are refused while the rest of the
 * grid flips (this runs the re-sweep after refusals); no protected vertex
 * is left with one triangle, and the lengths stay exact. */
static void test_keep_two_grid(void)
{
    double *pos; int32_t *tris, nv, nf;
    skew_grid(12, 10, 0.2, 1, &pos, &tris, &nv, &nf);
    cm_tri *t = tri_from_positions(pos, nv, tris, nf);
    uint8_t *keep = calloc((size_t)nv, 1);
    int32_t *c0 = calloc((size_t)nv, sizeof *c0), *c1 = calloc((size_t)nv, sizeof *c1);
    for (int32_t h = 0; h < 3 * nf; h++) {
        if (t->twin[h] < 0) keep[t->tri[h]] = keep[t->tri[cm_next(h)]] = 1;
        c0[t->tri[h]]++;
    }
    cm_intrinsic_report rep;
    CHECK_EQ_INT(cm_intrinsic_delaunay(t, keep, NULL, &rep, NULL), CM_OK);
    CHECK(rep.flips > 100);
    CHECK(rep.skipped >= 2);
    CHECK(rep.nondelaunay_after >= 2);
    CHECK(rep.nondelaunay_after <= rep.skipped);
    CHECK_EQ_INT(rep.nondelaunay_after, cm_intrinsic_count_nondelaunay(t, 1e-12));
    CHECK(tri_consistent(t));
    for (int32_t h = 0; h < 3 * nf; h++) c1[t->tri[h]]++;
    int32_t ears = 0;
    for (int32_t v = 0; v < nv; v++) ears += keep[v] && c0[v] >= 2 && c1[v] < 2;
    CHECK_EQ_INT(ears, 0);
    double worst = 0;
    for (int32_t h = 0; h < 3 * nf; h++) {
        double d = dist3(pos, t->tri[h], t->tri[cm_next(h)]);
        if (fabs(t->len[h] - d) / d > worst) worst = fabs(t->len[h] - d) / d;
    }
    CHECK_LE(worst, 1e-12);
    CHECK_EQ_INT(count_inverted(pos, t), 0);
    printf("keep_two grid: %lld flips, %lld skipped, %lld left non-Delaunay\n",
           (long long)rep.flips, (long long)rep.skipped, (long long)rep.nondelaunay_after);
    free(keep);
    free(c0);
    free(c1);
    free(pos);
    free(tris);
    cm_tri_free(t);
}

/* Progress ticks and cancellation: a grid with > 100k bad diagonals. */
static void test_progress_cancel(void)
{
    double *pos; int32_t *tris, nv, nf;
    skew_grid(330, 330, 0.0, 1, &pos, &tris, &nv, &nf);
    cm_progress pr = {on_progress, NULL};
    for (int cancel = 0; cancel < 2; cancel++) {
        cm_tri *t = tri_from_positions(pos, nv, tris, nf);
        progress_calls = 0;
        progress_bad = 0;
        progress_cancel = cancel;
        cm_intrinsic_report rep;
        cm_error err;
        cm_status st = cm_intrinsic_delaunay(t, NULL, &pr, &rep, &err);
        CHECK_EQ_INT(progress_bad, 0);
        if (cancel) {
            CHECK_EQ_INT(st, CM_ERR_CANCELED);
            CHECK_EQ_INT(err.status, CM_ERR_CANCELED);
            CHECK_EQ_INT(progress_calls, 1);
            CHECK(rep.flips >= 100000 && rep.flips < 330 * 330);
            CHECK(tri_consistent(t)); /* stopped between flips: still valid */
        } else {
            CHECK_EQ_INT(st, CM_OK);
            CHECK_EQ_INT(rep.flips, 330 * 330);
            CHECK_EQ_INT(rep.nondelaunay_after, 0);
            CHECK(progress_calls >= 2);
            CHECK_NEAR(progress_last, 1.0, 0);
        }
        cm_tri_free(t);
    }
    free(pos);
    free(tris);
}

/* Splits on the planar grid: new lengths are the distances to the point
 * at fraction s; on the sphere: area and angle sums kept, the new vertex
 * has 2 pi (interior) or pi (boundary). */
static void test_split(void)
{
    for (int curved = 0; curved < 2; curved++) {
        double *pos;
        int32_t nv, nf;
        cm_tri *t;
        if (curved) {
            t = sphere_patch(10, 8, 0, &pos);
        } else {
            int32_t *tris;
            skew_grid(10, 8, 0.2, 0, &pos, &tris, &nv, &nf);
            t = tri_from_positions(pos, nv, tris, nf);
            free(tris);
        }
        CHECK_EQ_INT(cm_intrinsic_delaunay(t, NULL, NULL, NULL, NULL), CM_OK);
        nv = t->nv;
        nf = t->nf;
        double A0 = tri_area(t), *s0 = angle_sums(t);
        /* Grow past the initial capacity with many splits: alternate an
         * interior and a boundary halfedge. */
        int nsplit = 0, nbd = 0;
        double worst_len = 0;
        for (int k = 0; k < 60; k++) {
            int want_bd = k % 2;
            int32_t h = (int32_t)(rnd() * 3 * t->nf);
            while ((t->twin[h] < 0) != want_bd) h = (h + 1) % (3 * t->nf);
            double s = 0.1 + 0.8 * rnd();
            int32_t a = t->tri[h], b = t->tri[cm_next(h)];
            int32_t nf_before = t->nf, v;
            cm_error err;
            CHECK_EQ_INT(cm_intrinsic_split_edge(t, h, s, &v, &err), CM_OK);
            CHECK_EQ_INT(v, nv + nsplit);
            CHECK_EQ_INT(t->nf, nf_before + (want_bd ? 1 : 2));
            CHECK_EQ_INT(t->split_a[v], a);
            CHECK_EQ_INT(t->split_b[v], b);
            CHECK_NEAR(t->split_t[v], s, 0);
            nsplit++;
            nbd += want_bd;
            if (!curved && a < nv && b < nv) {
                /* Planar: every edge at v has the length to p = a + s (b - a). */
                double p[3];
                for (int i = 0; i < 3; i++) p[i] = pos[3 * a + i] + s * (pos[3 * b + i] - pos[3 * a + i]);
                for (int32_t g = 0; g < 3 * t->nf; g++) {
                    int32_t o = -1;
                    if (t->tri[g] == v) o = t->tri[cm_next(g)];
                    if (o < 0 || o >= nv) continue;
                    double dx = p[0] - pos[3 * o], dy = p[1] - pos[3 * o + 1], dz = p[2] - pos[3 * o + 2];
                    double d = sqrt(dx * dx + dy * dy + dz * dz);
                    if (fabs(t->len[g] - d) / d > worst_len) worst_len = fabs(t->len[g] - d) / d;
                }
            }
        }
        CHECK(t->cap_f > nf);
        CHECK(tri_consistent(t));
        CHECK_NEAR(tri_area(t), A0, 1e-12 * A0);
        double *s1 = angle_sums(t), worst_old = 0, worst_new = 0;
        for (int32_t u = 0; u < nv; u++)
            if (fabs(s1[u] - s0[u]) > worst_old) worst_old = fabs(s1[u] - s0[u]);
        /* A new vertex is on the boundary iff it has a boundary halfedge out of it. */
        for (int32_t u = nv; u < t->nv; u++) {
            int bd = 0;
            for (int32_t g = 0; g < 3 * t->nf; g++)
                if (t->twin[g] < 0 && (t->tri[g] == u || t->tri[cm_next(g)] == u)) bd = 1;
            double want = bd ? M_PI : 2 * M_PI;
            if (fabs(s1[u] - want) > worst_new) worst_new = fabs(s1[u] - want);
        }
        CHECK_LE(worst_old, 1e-12);
        CHECK_LE(worst_new, 1e-12);
        if (!curved) CHECK_LE(worst_len, 1e-12);
        CHECK_EQ_INT(t->nv, nv + nsplit);
        CHECK_EQ_INT(t->nf, nf + 2 * nsplit - nbd);
        printf("split (%s): %d splits, angle sum error: old vertices %.2e, new %.2e; area %.2e",
               curved ? "sphere" : "plane", nsplit, worst_old, worst_new, fabs(tri_area(t) - A0) / A0);
        if (!curved) printf("; new lengths vs distances %.2e", worst_len);
        printf("\n");
        /* Bad arguments fail without changing anything. */
        int32_t v = 7;
        cm_error err;
        CHECK_EQ_INT(cm_intrinsic_split_edge(t, 3 * t->nf, 0.5, &v, &err), CM_ERR_INTERNAL);
        CHECK_EQ_INT(v, -1);
        CHECK_EQ_INT(cm_intrinsic_split_edge(t, 0, 1.0, &v, &err), CM_ERR_INTERNAL);
        CHECK_EQ_INT(cm_intrinsic_split_edge(t, 0, NAN, &v, &err), CM_ERR_INTERNAL);
        CHECK_EQ_INT(t->nv, nv + nsplit);
        /* The split triangulation flips on to Delaunay and stays valid. */
        CHECK_EQ_INT(cm_intrinsic_delaunay(t, NULL, NULL, NULL, NULL), CM_OK);
        CHECK(tri_consistent(t));
        CHECK_NEAR(tri_area(t), A0, 1e-12 * A0);
        free(s0);
        free(s1);
        free(pos);
        cm_tri_free(t);
    }
}

int main(void)
{
    test_planar_grid();
    test_fan();
    test_curved();
    test_refuse_multi_edge();
    test_refuse_loop();
    test_keep_two();
    test_keep_two_grid();
    test_progress_cancel();
    test_split();
    return cm_test_finish("intrinsic");
}
