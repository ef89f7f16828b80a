/* test_layout.c - stage 3 (core/solve/layout.c): laying out triangles from theta
 * and rho.
 *
 * The identity: for a planar Delaunay triangulation, theta read off its
 * angles and rho = log circumradius are an exact solution, so the layout
 * must give back the points up to a similarity. The ring disk checks that
 * round-off does not grow with the depth of the traversal; perturbing rho
 * checks that the residual measures something. */
#include "layout.h"
#include "newton.h"
#include "intrinsic.h"
#include "testlib.h"
#include <complex.h>
#include <stdint.h>
#include <string.h>

static uint64_t rng_state = 987654321;
static double rnd(void) /* deterministic, in [0,1) */
{
    rng_state = rng_state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

/* Planar triangulation of 2D points with lengths from distances; nv_extra
 * isolated vertices (in no face) are appended. */
static cm_tri *planar_tri(const double *p, int32_t nv, int32_t nv_extra, const int32_t *tris, int32_t nf)
{
    cm_tri *t = cm_tri_create(nv + nv_extra, nf, nv + nv_extra, nf);
    memcpy(t->tri, tris, 3 * (size_t)nf * sizeof *tris);
    cm_tri_build_twins(t, NULL);
    for (int32_t h = 0; h < 3 * nf; h++) {
        int32_t a = t->tri[h], b = t->tri[cm_next(h)];
        t->len[h] = hypot(p[2 * a] - p[2 * b], p[2 * a + 1] - p[2 * b + 1]);
    }
    return t;
}

static int32_t count_inverted(const double *p, const cm_tri *t)
{
    int32_t n = 0;
    for (int32_t f = 0; f < t->nf; f++) {
        const double *a = p + 2 * t->tri[3 * f], *b = p + 2 * t->tri[3 * f + 1],
                     *c = p + 2 * t->tri[3 * f + 2];
        if (!((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 0)) n++;
    }
    return n;
}

/* theta from the triangulation's own angles (pi - a - a' interior, pi - a
 * on the boundary) and rho = log of each face's circumradius l / (2 sin a). */
static void exact_theta_rho(const cm_tri *t, double *theta, double *rho, double *tmin, double *tmax)
{
    *tmin = INFINITY;
    *tmax = -INFINITY;
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        double a = cm_tri_corner_angle(t, h);
        theta[h] = M_PI - a - (t->twin[h] >= 0 ? cm_tri_corner_angle(t, t->twin[h]) : 0.0);
        if (theta[h] < *tmin) *tmin = theta[h];
        if (theta[h] > *tmax) *tmax = theta[h];
    }
    for (int32_t f = 0; f < t->nf; f++) {
        /* Use the corner nearest pi/2 for the best-conditioned sine. */
        int32_t best = 3 * f;
        double bd = INFINITY;
        for (int i = 0; i < 3; i++) {
            double a = cm_tri_corner_angle(t, 3 * f + i);
            if (fabs(a - M_PI_2) < bd) { bd = fabs(a - M_PI_2); best = 3 * f + i; }
        }
        rho[f] = log(t->len[best] / (2.0 * sin(cm_tri_corner_angle(t, best))));
    }
}

/* The data's own inconsistency: max over halfedges of the relative
 * difference between 2 exp(rho) sin(phi) (phi from Eq. 6 as the layout
 * computes it) and the true length. Round-off in theta and rho is
 * amplified where theta is small (nearly cocircular quads: d phi / d x is
 * up to 1/theta), so this, not the layout, sets the floor of the residual. */
double cm_edge_phi(double x, double theta);
static double data_error(const cm_tri *t, const double *theta, const double *rho)
{
    double e = 0;
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        int32_t g = t->twin[h];
        double phi = g >= 0 ? cm_edge_phi(rho[h / 3] - rho[g / 3], theta[h]) : M_PI - theta[h];
        double l = 2 * exp(rho[h / 3]) * sin(phi), d = fabs(l - t->len[h]) / t->len[h];
        if (d > e) e = d;
    }
    return e;
}

/* The data's closure defect: max over interior vertices of
 * |sum of phi - 2 pi| (the layout closes up around a vertex only as well
 * as this). */
static double closure_defect(const cm_tri *t, const double *theta, const double *rho)
{
    double *sum = calloc((size_t)t->nv, sizeof *sum);
    uint8_t *bd = calloc((size_t)t->nv, 1);
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        int32_t g = t->twin[h];
        double phi = g >= 0 ? cm_edge_phi(rho[h / 3] - rho[g / 3], theta[h]) : M_PI - theta[h];
        sum[t->tri[cm_prev(h)]] += phi;
        if (g < 0) bd[t->tri[h]] = bd[t->tri[cm_next(h)]] = 1;
    }
    double e = 0;
    for (int32_t v = 0; v < t->nv; v++)
        if (!bd[v] && fabs(sum[v] - 2 * M_PI) > e) e = fabs(sum[v] - 2 * M_PI);
    free(sum);
    free(bd);
    return e;
}

/* Max distance between w and the least-squares similarity image of z
 * (w ~ alpha z + beta, complex), over the diameter of z. */
static double similarity_error(const double *z2, const double *w2, int32_t n)
{
    double complex zm = 0, wm = 0;
    for (int32_t i = 0; i < n; i++) {
        zm += z2[2 * i] + I * z2[2 * i + 1];
        wm += w2[2 * i] + I * w2[2 * i + 1];
    }
    zm /= n;
    wm /= n;
    double complex num = 0;
    double den = 0;
    for (int32_t i = 0; i < n; i++) {
        double complex z = z2[2 * i] + I * z2[2 * i + 1] - zm, w = w2[2 * i] + I * w2[2 * i + 1] - wm;
        num += w * conj(z);
        den += creal(z * conj(z));
    }
    double complex alpha = num / den;
    double err = 0, diam = 0;
    for (int32_t i = 0; i < n; i++) {
        double complex z = z2[2 * i] + I * z2[2 * i + 1] - zm, w = w2[2 * i] + I * w2[2 * i + 1] - wm;
        double e = cabs(alpha * z - w), r = cabs(z);
        if (e > err) err = e;
        if (2 * r > diam) diam = 2 * r;
    }
    return err / diam;
}

/* A jittered skewed grid, randomly triangulated, flipped to Delaunay. */
static cm_tri *grid_delaunay(int nx, int ny, int32_t extra, double **pts)
{
    int32_t nv = (nx + 1) * (ny + 1), nf = 2 * nx * ny;
    double *p = malloc(2 * (size_t)nv * sizeof *p);
    int32_t *tris = malloc(3 * (size_t)nf * sizeof *tris);
    for (int j = 0; j <= ny; j++)
        for (int i = 0; i <= nx; i++) {
            int v = j * (nx + 1) + i;
            p[2 * v] = i + 0.6 * j + 0.2 * (rnd() - 0.5);
            p[2 * v + 1] = 0.5 * j + 0.2 * (rnd() - 0.5);
        }
    int32_t f = 0;
    for (int j = 0; j < ny; j++)
        for (int i = 0; i < nx; i++, f += 2) {
            int32_t a = j * (nx + 1) + i, b = a + 1, c = a + nx + 2, d = a + nx + 1;
            int32_t t1[6] = {a, b, c, a, c, d}, t2[6] = {a, b, d, b, c, d};
            memcpy(tris + 3 * f, rnd() < 0.5 ? t1 : t2, sizeof t1);
        }
    cm_tri *t = planar_tri(p, nv, extra, tris, nf);
    free(tris);
    CHECK_EQ_INT(count_inverted(p, t), 0);
    cm_intrinsic_report rep;
    CHECK_EQ_INT(cm_intrinsic_delaunay(t, NULL, NULL, &rep, NULL), CM_OK);
    CHECK(rep.flips > 0);
    CHECK_EQ_INT(rep.nondelaunay_after, 0);
    CHECK_EQ_INT(count_inverted(p, t), 0);
    *pts = p;
    return t;
}

/* Concentric rings: ring k (radius k) has 6k points, rotated and jittered
 * in angle; strips between rings are triangulated by merging the points by
 * angle, then flipped to Delaunay. */
static cm_tri *ring_disk(int K, double **pts)
{
    int32_t nv = 1 + 3 * K * (K + 1), nf = 6 * K * K;
    double *p = malloc(2 * (size_t)nv * sizeof *p);
    double *ang = malloc((size_t)nv * sizeof *ang);
    int32_t *tris = malloc(3 * (size_t)nf * sizeof *tris);
    p[0] = p[1] = 0;
    ang[0] = 0;
    for (int k = 1; k <= K; k++) {
        int32_t first = 1 + 3 * k * (k - 1);
        double off = 0.37 * k;
        for (int i = 0; i < 6 * k; i++) {
            double a = off + 2 * M_PI * (i + 0.2 * (rnd() - 0.5)) / (6 * k);
            double r = k + 0.25 * (rnd() - 0.5);
            ang[first + i] = a;
            p[2 * (first + i)] = r * cos(a);
            p[2 * (first + i) + 1] = r * sin(a);
        }
    }
    int32_t f = 0;
    for (int i = 0; i < 6; i++, f++) {
        tris[3 * f] = 0;
        tris[3 * f + 1] = 1 + i;
        tris[3 * f + 2] = 1 + (i + 1) % 6;
    }
    for (int k = 2; k <= K; k++) {
        int32_t in0 = 1 + 3 * (k - 1) * (k - 2), nin = 6 * (k - 1);
        int32_t out0 = 1 + 3 * k * (k - 1), nout = 6 * k;
        /* Unwrapped angles: index n means index 0 one turn later. Start the
         * outer ring at its first point past the inner ring's point 0. */
        double a0 = ang[in0];
        int32_t js = 0;
        double best = INFINITY;
        for (int32_t j = 0; j < nout; j++) {
            double d = fmod(ang[out0 + j] - a0 + 8 * M_PI, 2 * M_PI);
            if (d < best) { best = d; js = j; }
        }
#define IN_ANG(i) (a0 + fmod(ang[in0 + (i) % nin] - a0 + 8 * M_PI, 2 * M_PI) + ((i) >= nin ? 2 * M_PI : 0))
#define OUT_ANG(j) (a0 + fmod(ang[out0 + (js + (j)) % nout] - a0 + 8 * M_PI, 2 * M_PI) + ((j) >= nout ? 2 * M_PI : 0))
        int32_t i = 0, j = 0;
        while (i < nin || j < nout) {
            int32_t vi = in0 + i % nin, vj = out0 + (js + j) % nout;
            if (i < nin && (j == nout || IN_ANG(i + 1) < OUT_ANG(j + 1))) {
                tris[3 * f] = vi; tris[3 * f + 1] = vj; tris[3 * f + 2] = in0 + (i + 1) % nin;
                i++;
            } else {
                tris[3 * f] = vi; tris[3 * f + 1] = vj; tris[3 * f + 2] = out0 + (js + j + 1) % nout;
                j++;
            }
            f++;
        }
#undef IN_ANG
#undef OUT_ANG
    }
    CHECK_EQ_INT(f, nf);
    cm_tri *t = planar_tri(p, nv, 0, tris, nf);
    free(tris);
    free(ang);
    CHECK_EQ_INT(count_inverted(p, t), 0);
    cm_intrinsic_report rep;
    CHECK_EQ_INT(cm_intrinsic_delaunay(t, NULL, NULL, &rep, NULL), CM_OK);
    CHECK_EQ_INT(rep.nondelaunay_after, 0);
    CHECK_EQ_INT(count_inverted(p, t), 0);
    *pts = p;
    return t;
}

static void test_identity(void)
{
    double *p;
    cm_tri *t = grid_delaunay(24, 30, 1, &p);
    int32_t nv = t->nv - 1, iso = t->nv - 1;
    double *theta = malloc(3 * (size_t)t->nf * sizeof *theta), *rho = malloc((size_t)t->nf * sizeof *rho);
    double tmin, tmax;
    exact_theta_rho(t, theta, rho, &tmin, &tmax);
    CHECK(tmin > 0 && tmax < M_PI);
    double *uv = malloc(2 * (size_t)t->nv * sizeof *uv), *uv2 = malloc(2 * (size_t)t->nv * sizeof *uv2);
    for (int32_t i = 0; i < 2 * t->nv; i++) uv[i] = uv2[i] = -7.5;
    double res = -1;
    cm_error err;
    CHECK_EQ_INT(cm_layout(t, theta, rho, uv, &res, &err), CM_OK);
    CHECK(res >= 0);
    CHECK_LE(res, 1e-12);
    double e = similarity_error(p, uv, nv);
    CHECK_LE(e, 1e-12);
    /* The isolated vertex is untouched. */
    CHECK_NEAR(uv[2 * iso], -7.5, 0);
    CHECK_NEAR(uv[2 * iso + 1], -7.5, 0);
    /* Scale is the input's: the lengths are the true ones. */
    for (int32_t h = 0; h < 3 * t->nf; h += 97) {
        int32_t a = t->tri[h], b = t->tri[cm_next(h)];
        CHECK_NEAR(hypot(uv[2 * a] - uv[2 * b], uv[2 * a + 1] - uv[2 * b + 1]), t->len[h], 1e-12 * t->len[h]);
    }
    /* Deterministic. */
    double res2;
    CHECK_EQ_INT(cm_layout(t, theta, rho, uv2, &res2, &err), CM_OK);
    CHECK(memcmp(uv, uv2, 2 * (size_t)t->nv * sizeof *uv) == 0);
    CHECK(res == res2);
    printf("identity: %d faces, theta in [%.3f, %.3f], residual %.2e (data %.2e), shape error %.2e\n",
           (int)t->nf, tmin, tmax, res, data_error(t, theta, rho), e);

    /* Perturbing rho: one face by 1e-3 or all faces by ~1e-6 makes the
     * faces' edge lengths disagree, and the residual sees it. */
    double *rho2 = malloc((size_t)t->nf * sizeof *rho2);
    memcpy(rho2, rho, (size_t)t->nf * sizeof *rho);
    rho2[t->nf / 2] += 1e-3;
    CHECK_EQ_INT(cm_layout(t, theta, rho2, uv2, &res2, &err), CM_OK);
    CHECK(res2 > 1e-4);
    printf("rho + 1e-3 on one face: residual %.2e\n", res2);
    for (int32_t f = 0; f < t->nf; f++) rho2[f] = rho[f] + 1e-6 * (rnd() - 0.5);
    CHECK_EQ_INT(cm_layout(t, theta, rho2, uv2, &res2, &err), CM_OK);
    CHECK(res2 > 1e-8 && res2 < 1e-1);
    printf("rho + 1e-6 noise: residual %.2e\n", res2);
    /* A uniform shift of rho is a pure scaling: still exact. */
    for (int32_t f = 0; f < t->nf; f++) rho2[f] = rho[f] + 0.7;
    CHECK_EQ_INT(cm_layout(t, theta, rho2, uv2, &res2, &err), CM_OK);
    CHECK_LE(res2, 1e-12);
    CHECK_LE(similarity_error(p, uv2, nv), 1e-12);

    /* Non-finite input is an internal error naming the face. */
    memcpy(rho2, rho, (size_t)t->nf * sizeof *rho);
    rho2[5] = NAN;
    CHECK_EQ_INT(cm_layout(t, theta, rho2, uv2, &res2, &err), CM_ERR_INTERNAL);
    CHECK_EQ_INT(err.index, 5);
    rho2[5] = INFINITY;
    CHECK_EQ_INT(cm_layout(t, theta, rho2, uv2, &res2, &err), CM_ERR_INTERNAL);
    free(rho2);
    free(theta);
    free(rho);
    free(uv);
    free(uv2);
    free(p);
    cm_tri_free(t);
}

/* A hexagonal-lattice disk: ring k of the lattice has 6k points at hex
 * distance k from the centre; jittered by 0.05 so the angles are generic
 * but theta stays near pi/3 (well conditioned data). */
static cm_tri *hex_disk(int K, double **pts)
{
    int W = 2 * K + 1;
    int32_t *id = malloc((size_t)W * W * sizeof *id);
    int32_t nv = 0;
    double *p = malloc(2 * (size_t)W * W * sizeof *p);
    for (int r = -K; r <= K; r++)
        for (int q = -K; q <= K; q++) {
            id[(r + K) * W + q + K] = -1;
            if ((abs(q) + abs(r) + abs(q + r)) / 2 > K) continue;
            p[2 * nv] = q + 0.5 * r + 0.05 * (rnd() - 0.5);
            p[2 * nv + 1] = 0.5 * sqrt(3.0) * r + 0.05 * (rnd() - 0.5);
            id[(r + K) * W + q + K] = nv++;
        }
    int32_t *tris = malloc(6 * (size_t)W * W * sizeof *tris), nf = 0;
#define ID(q, r) ((q) < -K || (q) > K || (r) < -K || (r) > K ? -1 : id[((r) + K) * W + (q) + K])
    for (int r = -K; r <= K; r++)
        for (int q = -K; q <= K; q++) {
            int32_t a = ID(q, r), b = ID(q + 1, r), c = ID(q, r + 1), d = ID(q + 1, r + 1);
            if (a >= 0 && b >= 0 && c >= 0) { tris[3 * nf] = a; tris[3 * nf + 1] = b; tris[3 * nf + 2] = c; nf++; }
            if (b >= 0 && d >= 0 && c >= 0) { tris[3 * nf] = b; tris[3 * nf + 1] = d; tris[3 * nf + 2] = c; nf++; }
        }
#undef ID
    CHECK_EQ_INT(nv, 1 + 3 * K * (K + 1));
    CHECK_EQ_INT(nf, 6 * K * K);
    cm_tri *t = planar_tri(p, nv, 0, tris, nf);
    free(tris);
    free(id);
    CHECK_EQ_INT(count_inverted(p, t), 0);
    CHECK_EQ_INT(cm_intrinsic_count_nondelaunay(t, 1e-12), 0);
    *pts = p;
    return t;
}

/* Layout of a disk of K rings around a central face: the error must not
 * grow ring by ring. Reports the residual, the shape error (distance to
 * the best similarity image of the true points, over the diameter) and the
 * data's own closure defect. */
static void ring_case(const char *name, cm_tri *t, double *p, double max_res, double max_shape)
{
    double *theta = malloc(3 * (size_t)t->nf * sizeof *theta), *rho = malloc((size_t)t->nf * sizeof *rho);
    double tmin, tmax;
    exact_theta_rho(t, theta, rho, &tmin, &tmax);
    CHECK(tmin > 0 && tmax < M_PI);
    double *uv = malloc(2 * (size_t)t->nv * sizeof *uv), res;
    CHECK_EQ_INT(cm_layout(t, theta, rho, uv, &res, NULL), CM_OK);
    double e = similarity_error(p, uv, t->nv);
    CHECK_LE(res, max_res);
    CHECK_LE(e, max_shape);
    printf("%s: %d faces, theta in [%.2g, %.3f], residual %.2e, shape error %.2e of the diameter, "
           "data: length error %.2e, closure defect %.2e\n", name, (int)t->nf, tmin, tmax, res, e,
           data_error(t, theta, rho), closure_defect(t, theta, rho));
    free(theta);
    free(rho);
    free(uv);
}

static void test_rings(void)
{
    /* Concentric circles, 30 rings: random points, so a few quads are
     * nearly cocircular (theta ~ 1e-3), which amplifies the round-off of
     * theta and rho themselves to ~1e-13 in phi: the residual reflects
     * that, the positions stay at 1e-14 of the diameter. */
    double *p;
    cm_tri *t = ring_disk(30, &p);
    ring_case("circle rings (30)", t, p, 1e-12, 1e-13);
    free(p);
    cm_tri_free(t);
    /* Hexagonal lattice rings, well-conditioned: the layout's own error.
     * Positions of magnitude K carry ulp(K) each, placed along BFS paths of
     * ~2K faces, so the absolute error is a random walk ~ sqrt(2K) ulp(K)
     * ~ K^1.5 eps (measured 2.7e-14 at 14 rings, 8.8e-14 at 30): no
     * exponential growth. */
    t = hex_disk(14, &p);
    ring_case("hex rings (14)", t, p, 1e-13, 1e-14);
    free(p);
    cm_tri_free(t);
    t = hex_disk(30, &p);
    ring_case("hex rings (30)", t, p, 2e-13, 1e-14);
    free(p);
    cm_tri_free(t);
}


/* The least-squares layout (layout_lsq.c): exact data come back as they
 * are; inconsistent data (rho with noise, as Newton's round-off leaves it,
 * only larger) are fitted with a smaller residual than the traversal's,
 * and cm_layout_run uses the fit only above CM_LAYOUT_LSQ_THRESHOLD. */
static void test_least_squares(void)
{
    double *p;
    cm_tri *t = ring_disk(30, &p);
    int32_t nf = t->nf, nv = t->nv;
    double *theta = malloc(3 * (size_t)nf * sizeof *theta), *rho = malloc((size_t)nf * sizeof *rho);
    double *rho2 = malloc((size_t)nf * sizeof *rho2);
    double *uv = malloc(2 * (size_t)nv * sizeof *uv), *uv2 = malloc(2 * (size_t)nv * sizeof *uv2);
    double tmin, tmax;
    exact_theta_rho(t, theta, rho, &tmin, &tmax);
    cm_error err;
    cm_layout_report rep;

    /* exact data: traversal kept (below the threshold), no fit */
    CHECK_EQ_INT(cm_layout_run(t, theta, rho, NULL, uv, &rep, &err), CM_OK);
    CHECK_EQ_INT(rep.least_squares, 0);
    CHECK_LE(rep.residual, CM_LAYOUT_LSQ_THRESHOLD);
    /* the fit itself on exact data changes nothing beyond round-off */
    memcpy(uv2, uv, 2 * (size_t)nv * sizeof *uv);
    double *phi = malloc(3 * (size_t)nf * sizeof *phi), *len = malloc(3 * (size_t)nf * sizeof *len);
    for (int32_t h = 0; h < 3 * nf; h++) {
        int32_t g = t->twin[h];
        phi[h] = g >= 0 ? cm_edge_phi(rho[h / 3] - rho[g / 3], theta[h]) : M_PI - theta[h];
        len[h] = 2 * exp(rho[h / 3]) * sin(phi[h]);
    }
    /* Tolerance 1e-10 of the diameter (~60): the data are exact only to
     * ~1e-13 (closure defect of this disk, whose smallest theta is ~1e-4),
     * and the fit, pinned at two vertices, amplifies that ~100-fold (measured
     * 6e-12 of the diameter); the traversal reaches 1e-13 here. */
    CHECK_EQ_INT(cm_layout_least_squares(t, phi, len, NULL, NULL, NULL, uv2, NULL, NULL, &err), CM_OK);
    CHECK_LE(similarity_error(p, uv2, nv), 1e-10);
    double moved = 0;
    for (int32_t i = 0; i < 2 * nv; i++) moved = fmax(moved, fabs(uv2[i] - uv[i]));
    CHECK_LE(moved, 1e-10 * 60);

    /* noisy rho: relative length noise ~1e-7, the traversal accumulates it */
    for (int32_t f = 0; f < nf; f++) rho2[f] = rho[f] + 2e-7 * (rnd() - 0.5);
    double trav;
    CHECK_EQ_INT(cm_layout(t, theta, rho2, uv, &trav, &err), CM_OK);
    CHECK_EQ_INT(cm_layout_run(t, theta, rho2, NULL, uv2, &rep, &err), CM_OK);
    CHECK(rep.traversal_residual == trav);
    CHECK_EQ_INT(rep.least_squares, 1);
    CHECK(rep.residual < 0.5 * trav);
    CHECK_EQ_INT(count_inverted(uv2, t), 0);
    /* the fit stays close to the traversal (it only spreads the mismatch) */
    CHECK_LE(similarity_error(uv, uv2, nv), 10 * trav);
    CHECK_EQ_INT(rep.fit_reused_hessian, 0);

    /* With Newton's final Hessian (keep_hessian, started from the noisy
     * rho) the rotation step reuses its factor; the fit is as good. The
     * Hessian is that of the converged rho, the layout's data the noisy
     * rho2: the weights differ by ~1e-7, which the fit does not notice. */
    cm_newton_params np = {0, 0, 0, 1, NULL, NULL};
    cm_newton_report nrep;
    double *rho3 = malloc((size_t)nf * sizeof *rho3), *uv3 = malloc(2 * (size_t)nv * sizeof *uv3);
    memcpy(rho3, rho2, (size_t)nf * sizeof *rho3);
    CHECK_EQ_INT(cm_newton_solve(t, theta, rho3, &np, NULL, &nrep, &err), CM_OK);
    CHECK(nrep.hessian != NULL);
    CHECK(nrep.factorizations >= 1 && nrep.factorizations <= nrep.iterations);
    cm_layout_report rep3;
    CHECK_EQ_INT(cm_layout_run(t, theta, rho2, &nrep.hessian, uv3, &rep3, &err), CM_OK);
    CHECK(nrep.hessian == NULL); /* taken over and freed */
    CHECK_EQ_INT(rep3.least_squares, 1);
    CHECK_EQ_INT(rep3.fit_reused_hessian, 1);
    CHECK_EQ_INT(rep3.fit_rigid_faces, 0); /* traversal 3.6e-3: not tried */
    CHECK(rep3.residual < 0.5 * trav);
    CHECK_LE(rep3.residual, 2.0 * rep.residual);
    CHECK_EQ_INT(count_inverted(uv3, t), 0);
    CHECK_LE(similarity_error(uv2, uv3, nv), 10 * trav);
    printf("least squares: %d faces, exact data moved %.2e; rho noise 2e-7: traversal %.2e -> fit %.2e, "
           "with Newton's factor %.2e (%d factorizations, %d iterations)\n",
           (int)nf, moved, trav, rep.residual, rep3.residual, nrep.factorizations, nrep.iterations);

    /* Noise small enough for the traversal to land between 1e-9 and 5e-8
     * (Newton's round-off on real meshes): the rigid faces with fitted
     * translations are enough, no vertex fit. */
    double trav4 = 0;
    for (int attempt = 0; attempt < 8 && !(trav4 > 1e-9 && trav4 < 5e-8); attempt++) {
        double amp = 2e-12 * pow(4.0, attempt);
        for (int32_t f = 0; f < nf; f++) rho3[f] = rho[f] + amp * (rnd() - 0.5);
        CHECK_EQ_INT(cm_layout(t, theta, rho3, uv, &trav4, &err), CM_OK);
    }
    CHECK(trav4 > 1e-9 && trav4 < 5e-8);
    memcpy(rho2, rho3, (size_t)nf * sizeof *rho2);
    CHECK_EQ_INT(cm_newton_solve(t, theta, rho3, &np, NULL, &nrep, &err), CM_OK);
    CHECK(nrep.hessian != NULL);
    CHECK_EQ_INT(cm_layout_run(t, theta, rho2, &nrep.hessian, uv3, &rep3, &err), CM_OK);
    CHECK_EQ_INT(rep3.least_squares, 1);
    CHECK_EQ_INT(rep3.fit_rigid_faces, 1);
    CHECK_LE(rep3.residual, 5e-10);
    CHECK(rep3.residual < 0.5 * trav4);
    CHECK_EQ_INT(count_inverted(uv3, t), 0);
    printf("rigid faces: traversal %.2e -> face translations %.2e\n", trav4, rep3.residual);
    free(rho3); free(uv3);
    free(phi); free(len); free(theta); free(rho); free(rho2); free(uv); free(uv2); free(p);
    cm_tri_free(t);
}

int main(void)
{
    test_identity();
    test_rings();
    test_least_squares(); /* last: it draws from rnd() */
    return cm_test_finish("layout");
}
