/* test_pipeline.c - cm_parameterize end to end on meshes made here:
 * the identity on planar Delaunay triangulations (natural boundary and
 * prescribed curvature equal to the mesh's own turning), the disk (boundary
 * on the unit circle, centre at 0), the rectangle and a polygon (sides
 * straight, corner angles as asked), bad boundary options, cancellation and
 * determinism. Tolerances are those of the issue: 1e-9 of the diameter. */
#include "circlemap.h"
#include "intrinsic.h"
#include "testlib.h"
#include "tri.h"
#include <complex.h>
#include <stdint.h>
#include <string.h>

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static double rnd(void) /* uniform in [0,1), deterministic */
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) / 9007199254740992.0;
}

/* A planar Delaunay triangulation of a jittered n x n grid: triangulate
 * the grid, then make it Delaunay with the library's own edge flips (in
 * the plane, intrinsic flips are ordinary flips). */
static cm_mesh *planar_delaunay(int n, double jitter)
{
    int32_t nv = n * n, nf = 2 * (n - 1) * (n - 1);
    double *pos = malloc(3 * (size_t)nv * sizeof *pos);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            double *p = pos + 3 * (j * n + i);
            p[0] = i + jitter * (rnd() - 0.5);
            p[1] = j + jitter * (rnd() - 0.5);
            p[2] = 0;
        }
    cm_tri *t = cm_tri_create(nv, nf, nv, nf);
    int32_t f = 0;
    for (int j = 0; j + 1 < n; j++)
        for (int i = 0; i + 1 < n; i++) {
            int32_t a = j * n + i, b = a + 1, c = a + n + 1, d = a + n;
            int32_t *q = t->tri + 3 * f;
            q[0] = a; q[1] = b; q[2] = c; q[3] = a; q[4] = c; q[5] = d;
            f += 2;
        }
    cm_tri_build_twins(t, NULL);
    for (int32_t h = 0; h < 3 * nf; h++) {
        const double *p = pos + 3 * t->tri[h], *q = pos + 3 * t->tri[cm_next(h)];
        t->len[h] = hypot(p[0] - q[0], p[1] - q[1]);
    }
    cm_intrinsic_report rep;
    cm_intrinsic_delaunay(t, NULL, NULL, &rep, NULL);
    cm_mesh *m = NULL;
    cm_error err;
    cm_status s = cm_mesh_create(pos, (size_t)nv, t->tri, (size_t)t->nf, &m, &err);
    CHECK_EQ_INT(s, CM_OK);
    cm_tri_free(t);
    free(pos);
    return m;
}

/* A curved patch: a spherical cap of angular radius 1 rad, polar grid. */
static cm_mesh *spherical_cap(int rings, int sectors)
{
    int32_t nv = 1 + rings * sectors, nf = sectors * (2 * rings - 1);
    double *pos = malloc(3 * (size_t)nv * sizeof *pos);
    int32_t *tri = malloc(3 * (size_t)nf * sizeof *tri);
    pos[0] = 0; pos[1] = 0; pos[2] = 1;
    for (int r = 1; r <= rings; r++)
        for (int s = 0; s < sectors; s++) {
            double th = 1.0 * r / rings, ph = 2 * M_PI * (s + 0.5 * (r % 2)) / sectors;
            double *p = pos + 3 * (1 + (r - 1) * sectors + s);
            p[0] = sin(th) * cos(ph); p[1] = sin(th) * sin(ph); p[2] = cos(th);
        }
    int32_t f = 0;
    for (int s = 0; s < sectors; s++) {
        tri[3 * f] = 0; tri[3 * f + 1] = 1 + s; tri[3 * f + 2] = 1 + (s + 1) % sectors; f++;
    }
    for (int r = 1; r < rings; r++)
        for (int s = 0; s < sectors; s++) {
            int32_t a = 1 + (r - 1) * sectors + s, b = 1 + (r - 1) * sectors + (s + 1) % sectors;
            int32_t c = 1 + r * sectors + s, d = 1 + r * sectors + (s + 1) % sectors;
            if (r % 2) { /* outer ring is shifted by half a sector forwards */
                tri[3 * f] = a; tri[3 * f + 1] = c; tri[3 * f + 2] = d; f++;
                tri[3 * f] = a; tri[3 * f + 1] = d; tri[3 * f + 2] = b; f++;
            } else {
                tri[3 * f] = a; tri[3 * f + 1] = c; tri[3 * f + 2] = b; f++;
                tri[3 * f] = b; tri[3 * f + 1] = c; tri[3 * f + 2] = d; f++;
            }
        }
    cm_mesh *m = NULL;
    cm_error err;
    cm_status s = cm_mesh_create(pos, (size_t)nv, tri, (size_t)f, &m, &err);
    if (s != CM_OK) fprintf(stderr, "cap: %s\n", err.message);
    CHECK_EQ_INT(s, CM_OK);
    free(pos);
    free(tri);
    return m;
}

/* Largest distance between uv and the best similarity image of the input
 * positions (least squares over complex a, b: uv ~ a z + b), relative to
 * the input's diameter. */
static double similarity_error(const cm_mesh *m, const cm_result *r)
{
    size_t nv = cm_mesh_vertex_count(m);
    const double *p = cm_mesh_positions(m), *uv = cm_result_uv(r);
    double complex zm = 0, wm = 0;
    for (size_t v = 0; v < nv; v++) { zm += p[3 * v] + I * p[3 * v + 1]; wm += uv[2 * v] + I * uv[2 * v + 1]; }
    zm /= (double)nv; wm /= (double)nv;
    double complex num = 0;
    double den = 0, diam = 0;
    for (size_t v = 0; v < nv; v++) {
        double complex z = p[3 * v] + I * p[3 * v + 1] - zm, w = uv[2 * v] + I * uv[2 * v + 1] - wm;
        num += conj(z) * w;
        den += creal(conj(z) * z);
        diam = fmax(diam, 2 * cabs(z));
    }
    double complex a = num / den;
    double e = 0;
    for (size_t v = 0; v < nv; v++) {
        double complex z = p[3 * v] + I * p[3 * v + 1] - zm, w = uv[2 * v] + I * uv[2 * v + 1] - wm;
        e = fmax(e, cabs(a * z - w));
    }
    return e / diam;
}

static void check_converged(const cm_stats *st)
{
    CHECK_LE(st->qp_primal_residual, 1e-9);
    CHECK_LE(st->newton_gradient_norm, fmax(1e-10, st->newton_floor));
    CHECK_LE(st->layout_residual, 1e-9);
    CHECK_EQ_INT(st->flipped_faces, 0);
    CHECK_EQ_INT(st->collapsed_faces, 0);
    CHECK(st->theta_min > 0 && st->theta_max < M_PI);
}

static void test_identity(void)
{
    for (int mode = 0; mode < 2; mode++) {
        cm_mesh *m = planar_delaunay(12, 0.6);
        cm_options o;
        memset(&o, 0, sizeof o);
        o.triangulation = mode ? CM_TRIANGULATION_INPUT : CM_TRIANGULATION_INTRINSIC_DELAUNAY;
        cm_result *r = NULL;
        cm_error err;
        cm_status s = cm_parameterize(m, &o, &r, &err);
        if (s != CM_OK) fprintf(stderr, "identity: %s\n", err.message);
        CHECK_EQ_INT(s, CM_OK);
        if (r) {
            double e = similarity_error(m, r);
            printf("identity natural (%s): similarity error %.3g, QP %d it, Newton %d it, QC max %.3g\n",
                   mode ? "input" : "intrinsic", e, cm_result_stats(r)->qp_iterations,
                   cm_result_stats(r)->newton_iterations, cm_result_stats(r)->qc_max);
            CHECK_LE(e, 1e-9);
            CHECK_LE(cm_result_stats(r)->qc_max, 1 + 1e-7);
            check_converged(cm_result_stats(r));
        }
        cm_result_free(r);

        /* prescribed curvature: kappa = pi - (angle sum) at each boundary vertex */
        size_t nv = cm_mesh_vertex_count(m), nf = cm_mesh_triangle_count(m);
        const double *p = cm_mesh_positions(m);
        const int32_t *t = cm_mesh_triangles(m);
        double *sum = calloc(nv, sizeof *sum);
        int *bdy = calloc(nv, sizeof *bdy);
        for (size_t f = 0; f < nf; f++)
            for (int i = 0; i < 3; i++) {
                const double *a = p + 3 * t[3 * f + i], *b = p + 3 * t[3 * f + (i + 1) % 3],
                             *c = p + 3 * t[3 * f + (i + 2) % 3];
                sum[t[3 * f + i]] += fabs(carg(((c[0] - a[0]) + I * (c[1] - a[1])) /
                                               ((b[0] - a[0]) + I * (b[1] - a[1]))));
            }
        int n = 12;
        cm_corner *cs = calloc(nv, sizeof *cs);
        size_t nc = 0;
        for (size_t v = 0; v < nv; v++) {
            int i = (int)(v % n), j = (int)(v / n);
            bdy[v] = (i == 0 || j == 0 || i == n - 1 || j == n - 1);
            if (bdy[v]) { cs[nc].vertex.index = (int64_t)v; cs[nc].value = M_PI - sum[v]; nc++; }
        }
        o.boundary = CM_BOUNDARY_CURVATURE;
        o.corners = cs;
        o.corner_count = nc;
        s = cm_parameterize(m, &o, &r, &err);
        if (s != CM_OK) fprintf(stderr, "identity curvature: %s\n", err.message);
        CHECK_EQ_INT(s, CM_OK);
        if (r) {
            double e = similarity_error(m, r);
            printf("identity curvature (%s): similarity error %.3g\n", mode ? "input" : "intrinsic", e);
            CHECK_LE(e, 1e-9);
            check_converged(cm_result_stats(r));
        }
        cm_result_free(r);
        free(cs); free(sum); free(bdy);
        cm_mesh_free(m);
    }
}

static void test_disk(void)
{
    cm_mesh *m = spherical_cap(14, 48);
    cm_options o;
    memset(&o, 0, sizeof o);
    o.boundary = CM_BOUNDARY_DISK;
    o.has_center = 1;
    o.center.index = 0;
    cm_result *r = NULL;
    cm_error err;
    cm_status s = cm_parameterize(m, &o, &r, &err);
    if (s != CM_OK) fprintf(stderr, "disk: %s\n", err.message);
    CHECK_EQ_INT(s, CM_OK);
    if (!r) { cm_mesh_free(m); return; }
    const double *uv = cm_result_uv(r);
    double e = 0;
    int32_t first_ring = 1 + 13 * 48;
    for (int32_t v = first_ring; v < first_ring + 48; v++) e = fmax(e, fabs(hypot(uv[2 * v], uv[2 * v + 1]) - 1));
    printf("disk: max | |uv| - 1 | on the boundary %.3g, centre at (%.3g, %.3g), QC mean %.4f\n", e,
           uv[0], uv[1], cm_result_stats(r)->qc_mean);
    CHECK_LE(e, 1e-9);
    CHECK_LE(hypot(uv[0], uv[1]), 1e-9);
    check_converged(cm_result_stats(r));
    /* a rotationally symmetric cap maps to nearly a conformal disk */
    CHECK_LE(cm_result_stats(r)->qc_mean, 1.05);
    cm_result_free(r);
    cm_mesh_free(m);
}

static void check_same_bytes(const cm_mesh *m, const cm_result *r1, const cm_result *r2);

/* A mesh of the given arrays, which must be valid. */
static cm_mesh *mesh_of(const double *pos, int32_t nv, const int32_t *tri, int32_t nf)
{
    cm_mesh *m = NULL;
    cm_error err;
    CHECK_EQ_INT(cm_mesh_create(pos, (size_t)nv, tri, (size_t)nf, &m, &err), CM_OK);
    return m;
}

/* The mesh of a (w+1) x (h+1) vertex grid with positions pos (row by row),
 * each square cut along its diagonal (i, j)-(i+1, j+1). */
static cm_mesh *grid_mesh(int w, int h, const double *pos)
{
    int32_t nv = (w + 1) * (h + 1), nf = 2 * w * h;
    int32_t *tri = malloc(3 * (size_t)nf * sizeof *tri);
    int32_t f = 0;
    for (int j = 0; j < h; j++)
        for (int i = 0; i < w; i++) {
            int32_t a = j * (w + 1) + i, b = a + 1, c = a + w + 2, d = a + w + 1;
            int32_t q[6] = {a, b, c, a, c, d};
            memcpy(tri + 3 * f, q, sizeof q);
            f += 2;
        }
    cm_mesh *m = mesh_of(pos, nv, tri, nf);
    free(tri);
    return m;
}

/* A planar strip of w x h unit squares. */
static cm_mesh *strip(int w, int h)
{
    double *pos = calloc(3 * (size_t)(w + 1) * (size_t)(h + 1), sizeof *pos);
    for (int j = 0; j <= h; j++)
        for (int i = 0; i <= w; i++) {
            pos[3 * (j * (w + 1) + i)] = i;
            pos[3 * (j * (w + 1) + i) + 1] = j;
        }
    cm_mesh *m = grid_mesh(w, h, pos);
    free(pos);
    return m;
}

/* A 60 x 3 strip's conformal disk map shrinks its ends like exp(-pi 10)
 * per ten squares, far below double precision at the tips: by default the
 * crowding fallback (spread.h) returns a valid disk map, boundary on the
 * unit circle, no face flipped or collapsed, the same bytes twice; with
 * crowding refuse the map is refused as folded; an unknown value is a bad
 * option. */
static void test_crowded_strip(void)
{
    cm_mesh *m = strip(60, 3);
    cm_options o;
    memset(&o, 0, sizeof o);
    o.boundary = CM_BOUNDARY_DISK;
    cm_result *r = NULL, *r2 = NULL;
    cm_error err;
    cm_status s = cm_parameterize(m, &o, &r, &err);
    if (s != CM_OK) fprintf(stderr, "crowded strip: %s\n", err.message);
    CHECK_EQ_INT(s, CM_OK);
    if (r) {
        const cm_stats *st = cm_result_stats(r);
        printf("crowded strip disk: spread lambda %g (%s weights, boundary weight %g) replaced %lld bad "
               "faces: QC mean %.4f max %.4g, flipped %lld, collapsed %lld\n", st->spread_lambda,
               st->spread_positive_weights ? "positive" : "cotan", st->spread_boundary_weight,
               (long long)st->spread_bad_before,
               st->qc_mean, st->qc_max, (long long)st->flipped_faces, (long long)st->collapsed_faces);
        CHECK(st->spread_lambda > 0);
        CHECK(st->spread_bad_before > 0);
        CHECK_EQ_INT(st->flipped_faces, 0);
        CHECK_EQ_INT(st->collapsed_faces, 0);
        CHECK_EQ_INT(st->boundary_self_intersections, 0);
        size_t nb = 0;
        const int32_t *loop = cm_result_boundary_loop(r, &nb);
        const double *uv = cm_result_uv(r);
        double e = 0;
        for (size_t i = 0; i < nb; i++) e = fmax(e, fabs(hypot(uv[2 * loop[i]], uv[2 * loop[i] + 1]) - 1));
        CHECK(nb == 2 * (60 + 3));
        CHECK_LE(e, 1e-9);
        s = cm_parameterize(m, &o, &r2, &err);
        CHECK_EQ_INT(s, CM_OK);
        if (r2) check_same_bytes(m, r, r2);
    }
    cm_result_free(r);
    cm_result_free(r2);
    r = NULL;
    o.crowding = CM_CROWDING_REFUSE;
    s = cm_parameterize(m, &o, &r, &err);
    CHECK_EQ_INT(s, CM_ERR_FOLDED);
    CHECK(r == NULL);
    o.crowding = (cm_crowding)7;
    s = cm_parameterize(m, &o, &r, &err);
    CHECK_EQ_INT(s, CM_ERR_BAD_OPTION);
    CHECK(strstr(err.message, "crowding") != NULL);
    cm_mesh_free(m);
}

/* A planar comb: a base of (2 fingers - 1) x base unit squares with
 * `fingers` fingers one square wide and `len` long on every other column,
 * each square cut along a diagonal. Every vertex of a finger is on the
 * boundary, so the pipeline splits its rungs and diagonals (bridges). */
static cm_mesh *comb(int fingers, int len, int base)
{
    int w = 2 * fingers - 1, h = base + len;
    double *pos = calloc(3 * (size_t)(w + 1) * (size_t)(h + 1), sizeof *pos);
    int32_t *id = malloc((size_t)(w + 1) * (size_t)(h + 1) * sizeof *id);
    int32_t *tri = malloc(6 * (size_t)w * (size_t)h * sizeof *tri);
    int32_t nv = 0, nf = 0;
    for (int k = 0; k < (w + 1) * (h + 1); k++) id[k] = -1;
    for (int j = 0; j < h; j++)
        for (int i = 0; i < w; i++) {
            if (j >= base && i % 2) continue;   /* a gap between fingers */
            int32_t q[4], c[4][2] = {{i, j}, {i + 1, j}, {i + 1, j + 1}, {i, j + 1}};
            for (int k = 0; k < 4; k++) {
                int32_t *v = &id[c[k][1] * (w + 1) + c[k][0]];
                if (*v < 0) {
                    pos[3 * nv] = c[k][0];
                    pos[3 * nv + 1] = c[k][1];
                    *v = nv++;
                }
                q[k] = *v;
            }
            int32_t t[6] = {q[0], q[1], q[2], q[0], q[2], q[3]};
            memcpy(tri + 3 * nf, t, sizeof t);
            nf += 2;
        }
    cm_mesh *m = mesh_of(pos, nv, tri, nf);
    free(pos);
    free(id);
    free(tri);
    return m;
}

static void check_polygon(const cm_mesh *m, const cm_result *r, const int32_t *corner, const double *turn_deg, int nc);

/* Combs onto a rectangle with automatic corners: fingers whose both walls
 * lie on one side are crowded below rounding by the conformal map and by
 * the plain harmonic fills of the crowding fallback (their chain of split
 * vertices decays towards the side geometrically, spread.c); the weakened
 * pull of those pocket vertices towards the boundary gives a valid map:
 * zero flipped and collapsed faces, straight sides and right corners to
 * 1e-9, the same bytes twice; the disk succeeds too. */
static void test_crowded_comb(void)
{
    const int shapes[2][3] = {{9, 14, 2}, {3, 30, 2}};
    for (int c = 0; c < 2; c++) {
        cm_mesh *m = comb(shapes[c][0], shapes[c][1], shapes[c][2]);
        for (int disk = 0; disk < 2; disk++) {
            cm_options o;
            memset(&o, 0, sizeof o);
            o.boundary = disk ? CM_BOUNDARY_DISK : CM_BOUNDARY_RECTANGLE;
            cm_result *r = NULL, *r2 = NULL;
            cm_error err;
            cm_status s = cm_parameterize(m, &o, &r, &err);
            if (s != CM_OK) fprintf(stderr, "comb %d x %d %s: %s\n", shapes[c][0], shapes[c][1],
                                    disk ? "disk" : "rectangle", err.message);
            CHECK_EQ_INT(s, CM_OK);
            if (!r) continue;
            const cm_stats *st = cm_result_stats(r);
            printf("comb %d x %d %s: spread lambda %g, %s weights, boundary weight %g; QC mean %.4f "
                   "max %.4g, flipped %lld, collapsed %lld\n", shapes[c][0], shapes[c][1],
                   disk ? "disk" : "rectangle", st->spread_lambda,
                   st->spread_positive_weights ? "positive" : "cotan", st->spread_boundary_weight,
                   st->qc_mean, st->qc_max, (long long)st->flipped_faces, (long long)st->collapsed_faces);
            CHECK(st->spread_lambda > 0);
            CHECK_EQ_INT(st->flipped_faces, 0);
            CHECK_EQ_INT(st->collapsed_faces, 0);
            CHECK_EQ_INT(st->boundary_self_intersections, 0);
            if (!disk) {
                CHECK(st->spread_boundary_weight < 1);   /* the pocket weights were needed */
                int32_t corners[4];
                double turns[4] = {90, 90, 90, 90};
                for (int j = 0; j < 4; j++) corners[j] = (int32_t)st->corner_vertices[j];
                check_polygon(m, r, corners, turns, 4);
            }
            s = cm_parameterize(m, &o, &r2, &err);
            CHECK_EQ_INT(s, CM_OK);
            if (r2) check_same_bytes(m, r, r2);
            cm_result_free(r);
            cm_result_free(r2);
        }
        cm_mesh_free(m);
    }
}

/* The boundary loop of an output, in order (from the result's view of the
 * input: boundary edges of the triangles). */
static int32_t *boundary_loop(const cm_mesh *m, int32_t *n_out)
{
    size_t nv = cm_mesh_vertex_count(m), nf = cm_mesh_triangle_count(m);
    const int32_t *t = cm_mesh_triangles(m);
    int32_t *next = malloc(nv * sizeof *next);
    for (size_t v = 0; v < nv; v++) next[v] = -1;
    /* a directed edge a->b is on the boundary if b->a is in no face */
    for (size_t f = 0; f < nf; f++)
        for (int i = 0; i < 3; i++) {
            int32_t a = t[3 * f + i], b = t[3 * f + (i + 1) % 3];
            int found = 0;
            for (size_t g = 0; g < nf && !found; g++)
                for (int k = 0; k < 3; k++)
                    if (t[3 * g + k] == b && t[3 * g + (k + 1) % 3] == a) found = 1;
            if (!found) next[a] = b;
        }
    int32_t start = -1;
    for (size_t v = 0; v < nv && start < 0; v++) if (next[v] >= 0) start = (int32_t)v;
    int32_t *loop = malloc(nv * sizeof *loop), n = 0;
    for (int32_t v = start; n == 0 || v != start; v = next[v]) loop[n++] = v;
    free(next);
    *n_out = n;
    return loop;
}

/* Sides between consecutive corners straight and interior corner angles
 * equal to 180 - turning, both to 1e-9 (relative to the diameter for sides). */
static void check_polygon(const cm_mesh *m, const cm_result *r, const int32_t *corner, const double *turn_deg, int nc)
{
    int32_t n;
    int32_t *loop = boundary_loop(m, &n);
    const double *uv = cm_result_uv(r);
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (int32_t i = 0; i < n; i++)
        for (int k = 0; k < 2; k++) { lo[k] = fmin(lo[k], uv[2 * loop[i] + k]); hi[k] = fmax(hi[k], uv[2 * loop[i] + k]); }
    double diam = hypot(hi[0] - lo[0], hi[1] - lo[1]);
    int32_t *pos = malloc(nc * sizeof *pos);
    for (int c = 0; c < nc; c++)
        for (int32_t i = 0; i < n; i++) if (loop[i] == corner[c]) pos[c] = i;
    double side_err = 0, angle_err = 0;
    for (int c = 0; c < nc; c++) {
        int32_t a = loop[pos[c]], b = loop[pos[(c + 1) % nc]];
        double complex pa = uv[2 * a] + I * uv[2 * a + 1], pb = uv[2 * b] + I * uv[2 * b + 1];
        double complex d = (pb - pa) / cabs(pb - pa);
        for (int32_t i = pos[c]; i != pos[(c + 1) % nc]; i = (i + 1) % n) {
            double complex q = uv[2 * loop[i]] + I * uv[2 * loop[i] + 1];
            side_err = fmax(side_err, fabs(cimag((q - pa) / d)) / diam);
        }
        /* turning at corner c: angle from incoming side direction to outgoing */
        int32_t pc = loop[pos[(c + nc - 1) % nc]];
        double complex pp = uv[2 * pc] + I * uv[2 * pc + 1];
        double turn = carg(d / ((pa - pp) / cabs(pa - pp)));
        angle_err = fmax(angle_err, fabs(turn * 180 / M_PI - turn_deg[c]));
    }
    printf("polygon with %d corners: side error %.3g (of diameter), corner angle error %.3g deg\n", nc, side_err, angle_err);
    CHECK_LE(side_err, 1e-9);
    CHECK_LE(angle_err, 1e-9 * 180 / M_PI);
    free(pos);
    free(loop);
}

static void test_rectangle_and_polygon(void)
{
    cm_mesh *m = spherical_cap(10, 40);
    cm_options o;
    memset(&o, 0, sizeof o);
    o.boundary = CM_BOUNDARY_RECTANGLE;
    cm_result *r = NULL;
    cm_error err;
    cm_status s = cm_parameterize(m, &o, &r, &err);
    if (s != CM_OK) fprintf(stderr, "rectangle: %s\n", err.message);
    CHECK_EQ_INT(s, CM_OK);
    if (r) {
        const cm_stats *st = cm_result_stats(r);
        int32_t corners[4];
        double turns[4] = {90, 90, 90, 90};
        for (int j = 0; j < 4; j++) { corners[j] = (int32_t)st->corner_vertices[j]; CHECK(corners[j] >= 0); }
        check_polygon(m, r, corners, turns, 4);
        check_converged(st);
    }
    cm_result_free(r);

    /* an L-shaped hexagon: five convex corners and one reflex, in loop order */
    int32_t n;
    int32_t *loop = boundary_loop(m, &n);
    int32_t corners[6];
    double turns[6] = {90, 90, 90, 90, -90, 90};
    cm_corner cs[6];
    memset(cs, 0, sizeof cs);
    int at[6] = {0, 8, 16, 24, 28, 32};
    for (int j = 0; j < 6; j++) {
        corners[j] = loop[at[j] * n / 40];
        cs[j].vertex.index = corners[j];
        cs[j].value = turns[j];
    }
    o.boundary = CM_BOUNDARY_POLYGON;
    o.corners = cs;
    o.corner_count = 6;
    s = cm_parameterize(m, &o, &r, &err);
    if (s != CM_OK) fprintf(stderr, "polygon: %s\n", err.message);
    CHECK_EQ_INT(s, CM_OK);
    if (r) { check_polygon(m, r, corners, turns, 6); check_converged(cm_result_stats(r)); }
    cm_result_free(r);

    /* turning angles that do not sum to 360: the error states the sum */
    cs[5].value = 80;
    s = cm_parameterize(m, &o, &r, &err);
    CHECK_EQ_INT(s, CM_ERR_BAD_OPTION);
    CHECK(r == NULL);
    CHECK(strstr(err.message, "350") != NULL);
    /* a corner that is not on the boundary */
    cs[5].value = 90;
    cs[5].vertex.index = 0;
    s = cm_parameterize(m, &o, &r, &err);
    CHECK_EQ_INT(s, CM_ERR_BAD_OPTION);
    CHECK(strstr(err.message, "not on the boundary") != NULL);
    /* out of range */
    cs[5].vertex.index = 1000000;
    s = cm_parameterize(m, &o, &r, &err);
    CHECK_EQ_INT(s, CM_ERR_BAD_OPTION);
    CHECK(strstr(err.message, "1000000") != NULL);
    free(loop);
    cm_mesh_free(m);
}

/* Two results of the same run write the same OBJ bytes. */
static void check_same_bytes(const cm_mesh *m, const cm_result *r1, const cm_result *r2)
{
    cm_error err;
    char *b1 = NULL, *b2 = NULL;
    size_t l1 = 0, l2 = 0;
    CHECK_EQ_INT(cm_obj_write(m, r1, &b1, &l1, &err), CM_OK);
    CHECK_EQ_INT(cm_obj_write(m, r2, &b2, &l2, &err), CM_OK);
    CHECK(b1 && b2 && l1 == l2 && memcmp(b1, b2, l1) == 0);
    free(b1);
    free(b2);
}

static int cancel_at_angles(void *user, cm_stage stage, double fraction)
{
    (void)fraction;
    int *calls = user;
    (*calls)++;
    return stage == CM_STAGE_ENERGY;
}

static void test_cancel_and_determinism(void)
{
    cm_mesh *m = spherical_cap(8, 30);
    cm_options o;
    memset(&o, 0, sizeof o);
    int calls = 0;
    o.progress = cancel_at_angles;
    o.progress_user = &calls;
    cm_result *r = NULL;
    cm_error err;
    CHECK_EQ_INT(cm_parameterize(m, &o, &r, &err), CM_ERR_CANCELED);
    CHECK(r == NULL);
    CHECK(calls > 1);
    o.progress = NULL;
    cm_result *r1 = NULL, *r2 = NULL;
    CHECK_EQ_INT(cm_parameterize(m, &o, &r1, &err), CM_OK);
    CHECK_EQ_INT(cm_parameterize(m, &o, &r2, &err), CM_OK);
    if (r1 && r2) {
        check_same_bytes(m, r1, r2);
    }
    cm_result_free(r1);
    cm_result_free(r2);
    cm_mesh_free(m);
}

static int cancel_in_angles(void *user, cm_stage stage, double fraction)
{
    (void)fraction;
    (void)user;
    return stage == CM_STAGE_ANGLES;
}

/* Above 50K faces Newton's Hessian is analysed on a second thread while the
 * angle QP runs (pipeline.c, cm_newton_prepare): the map converges, has no
 * flipped face, is the same bytes twice, and a run cancelled during the QP
 * (the thread still working) returns cleanly. */
static void test_large_threaded(void)
{
    cm_mesh *m = spherical_cap(100, 260);
    CHECK(cm_mesh_triangle_count(m) >= 50000);
    cm_options o;
    memset(&o, 0, sizeof o);
    cm_error err;
    cm_result *r1 = NULL, *r2 = NULL, *rc = NULL;
    CHECK_EQ_INT(cm_parameterize(m, &o, &r1, &err), CM_OK);
    CHECK_EQ_INT(cm_parameterize(m, &o, &r2, &err), CM_OK);
    if (r1 && r2) {
        const cm_stats *st = cm_result_stats(r1);
        printf("threaded: %zu faces, Newton %d it, %d factorizations, QC mean %.4f, flips %lld\n",
               cm_mesh_triangle_count(m), st->newton_iterations, st->newton_factorizations, st->qc_mean,
               (long long)st->flipped_faces);
        check_converged(st);
        CHECK_EQ_INT(st->flipped_faces, 0);
        check_same_bytes(m, r1, r2);
    }
    o.progress = cancel_in_angles;
    CHECK_EQ_INT(cm_parameterize(m, &o, &rc, &err), CM_ERR_CANCELED);
    CHECK(rc == NULL);
    cm_result_free(r1);
    cm_result_free(r2);
    cm_mesh_free(m);
}

/* A jittered grid lifted onto a bump, triangulated as it comes (not
 * Delaunay): natural boundary takes the harmonic interior by default and
 * is more conformal on these faces than the circle pattern's vertices; a
 * rectangle takes by default whichever of the two is no worse in QC mean,
 * p99 and max (the same bytes as that one asked for), and asked for
 * harmonic keeps its boundary vertices' UVs bit for bit. */
static void test_interior(void)
{
    int n = 16;
    int32_t nv = n * n;
    double *pos = malloc(3 * (size_t)nv * sizeof *pos);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            double *p = pos + 3 * (j * n + i);
            int edge = i == 0 || j == 0 || i == n - 1 || j == n - 1;
            p[0] = i + (edge ? 0 : 0.7 * (rnd() - 0.5));
            p[1] = j + (edge ? 0 : 0.7 * (rnd() - 0.5));
            double x = p[0] / (n - 1) - 0.5, y = p[1] / (n - 1) - 0.5;
            p[2] = 6.0 * exp(-12.0 * (x * x + y * y));
        }
    cm_mesh *m = grid_mesh(n - 1, n - 1, pos);
    free(pos);
    if (!m) return;
    cm_error err;
    cm_options o;
    memset(&o, 0, sizeof o);
    cm_result *ra = NULL, *rc = NULL;
    CHECK_EQ_INT(cm_parameterize(m, &o, &ra, &err), CM_OK);
    o.interior = CM_INTERIOR_CIRCLE;
    CHECK_EQ_INT(cm_parameterize(m, &o, &rc, &err), CM_OK);
    if (ra && rc) {
        const cm_stats *a = cm_result_stats(ra), *c = cm_result_stats(rc);
        printf("interior natural: harmonic QC mean %.5f p99 %.4f, circle %.5f / %.4f, %lld negative weights\n",
               a->qc_mean, a->qc_p99, c->qc_mean, c->qc_p99, (long long)a->interior_negative_weights);
        CHECK_EQ_INT(a->interior_harmonic, 1);
        CHECK_EQ_INT(a->interior_harmonic_bad, 0);
        CHECK(a->interior_negative_weights > 0);
        CHECK_LE(a->interior_residual, 1e-12);
        CHECK_EQ_INT(c->interior_harmonic, 0);
        CHECK_EQ_INT(c->interior_harmonic_bad, -1);
        CHECK(a->qc_mean < c->qc_mean);
        CHECK_EQ_INT(a->flipped_faces, 0);
    }
    cm_result_free(ra);
    cm_result_free(rc);
    ra = rc = NULL;
    cm_result *rauto = NULL;
    o.boundary = CM_BOUNDARY_RECTANGLE;
    o.interior = CM_INTERIOR_AUTO;
    CHECK_EQ_INT(cm_parameterize(m, &o, &rauto, &err), CM_OK);
    o.interior = CM_INTERIOR_CIRCLE;
    CHECK_EQ_INT(cm_parameterize(m, &o, &rc, &err), CM_OK);
    o.interior = CM_INTERIOR_HARMONIC;
    CHECK_EQ_INT(cm_parameterize(m, &o, &ra, &err), CM_OK);
    if (ra && rc && rauto) {
        const cm_stats *h = cm_result_stats(ra), *c = cm_result_stats(rc), *a = cm_result_stats(rauto);
        int better = h->qc_mean <= c->qc_mean && h->qc_p99 <= c->qc_p99 && h->qc_max <= c->qc_max;
        printf("interior rectangle: harmonic %.5f / %.4f / %.4g, circle %.5f / %.4f / %.4g: auto takes %s\n",
               h->qc_mean, h->qc_p99, h->qc_max, c->qc_mean, c->qc_p99, c->qc_max,
               a->interior_harmonic ? "harmonic" : "circle");
        CHECK_EQ_INT(a->interior_harmonic, better);
        const cm_result *chosen = better ? ra : rc;
        CHECK(memcmp(cm_result_uv(rauto), cm_result_uv(chosen),
                     2 * cm_result_vertex_count(chosen) * sizeof(double)) == 0);
        CHECK_EQ_INT(h->interior_harmonic, 1);
        size_t nb = 0;
        const int32_t *loop = cm_result_boundary_loop(ra, &nb);
        const double *ua = cm_result_uv(ra), *uc = cm_result_uv(rc);
        int same = nb > 0;
        for (size_t i = 0; i < nb; i++)
            same &= ua[2 * loop[i]] == uc[2 * loop[i]] && ua[2 * loop[i] + 1] == uc[2 * loop[i] + 1];
        CHECK(same);
    }
    cm_result_free(ra);
    cm_result_free(rc);
    cm_result_free(rauto);
    o.interior = (cm_interior)7;
    CHECK_EQ_INT(cm_parameterize(m, &o, &ra, &err), CM_ERR_BAD_OPTION);
    cm_mesh_free(m);
}

int main(void)
{
    test_identity();
    test_interior();
    test_disk();
    test_rectangle_and_polygon();
    test_crowded_strip();
    test_crowded_comb();
    test_large_threaded();
    test_cancel_and_determinism();
    return cm_test_finish("pipeline");
}
