/* test_distortion.c - tests of core/disk/distortion.c: QC of known maps,
 * flipped/collapsed counts, area-weighted statistics, boundary
 * self-intersections against a brute-force count. */
#include "distortion.h"
#include "circlemap_error.h"
#include "testlib.h"
#include <math.h>
#include <stdint.h>
#include <string.h>

/* An n x n grid of vertices in a tilted plane in 3D, right triangles.
 * plane2d (optional) gets the in-plane coordinates. */
static void make_grid(int n, double **pos, double **plane2d, int32_t **tri, int32_t *nv, int32_t *nf)
{
    *nv = n * n;
    *nf = 2 * (n - 1) * (n - 1);
    *pos = malloc(3 * sizeof(double) * (size_t)*nv);
    *plane2d = malloc(2 * sizeof(double) * (size_t)*nv);
    *tri = malloc(3 * sizeof(int32_t) * (size_t)*nf);
    /* Orthonormal in-plane axes of a tilted plane. */
    double ax[3] = {0.6, 0.8, 0.0};
    double ay[3] = {-0.8 * 0.5, 0.6 * 0.5, sqrt(0.75)};
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            int v = j * n + i;
            double x = 0.1 * i, y = 0.1 * j;
            (*plane2d)[2 * v] = x;
            (*plane2d)[2 * v + 1] = y;
            for (int k = 0; k < 3; k++) (*pos)[3 * v + k] = 3.0 + x * ax[k] + y * ay[k];
        }
    int f = 0;
    for (int j = 0; j + 1 < n; j++)
        for (int i = 0; i + 1 < n; i++) {
            int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
            (*tri)[3 * f] = a; (*tri)[3 * f + 1] = b; (*tri)[3 * f + 2] = d; f++;
            (*tri)[3 * f] = a; (*tri)[3 * f + 1] = d; (*tri)[3 * f + 2] = c; f++;
        }
}

static void test_similarity(void)
{
    double *pos, *p2;
    int32_t *tri, nv, nf;
    make_grid(8, &pos, &p2, &tri, &nv, &nf);
    double *uv = malloc(2 * sizeof(double) * (size_t)nv), *qc = malloc(sizeof(double) * (size_t)nf);
    double c = cos(0.7) * 2.5, s = sin(0.7) * 2.5;
    for (int v = 0; v < nv; v++) {
        uv[2 * v] = c * p2[2 * v] - s * p2[2 * v + 1] + 10;
        uv[2 * v + 1] = s * p2[2 * v] + c * p2[2 * v + 1] - 4;
    }
    cm_stats st;
    memset(&st, 0, sizeof st);
    cm_error err;
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, nf, uv, qc, &st, &err), CM_OK);
    double worst = 0;
    for (int f = 0; f < nf; f++) worst = fmax(worst, fabs(qc[f] - 1));
    CHECK_LE(worst, 1e-12);
    CHECK_NEAR(st.qc_mean, 1, 1e-12);
    CHECK_NEAR(st.qc_max, 1, 1e-12);
    CHECK_NEAR(st.qc_p50, 1, 1e-12);
    CHECK_NEAR(st.qc_p99, 1, 1e-12);
    CHECK_LE(st.area_log_mean, 1e-12);
    CHECK_NEAR(st.area_ratio_min, 1, 1e-12);
    CHECK_NEAR(st.area_ratio_max, 1, 1e-12);
    CHECK_EQ_INT(st.flipped_faces, 0);
    CHECK_EQ_INT(st.collapsed_faces, 0);
    CHECK_NEAR(st.min_uv_angle, M_PI / 4, 1e-12); /* right isosceles triangles */

    /* Mirror image: every face flips. */
    for (int v = 0; v < nv; v++) uv[2 * v] = -uv[2 * v];
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, nf, uv, qc, &st, &err), CM_OK);
    CHECK_EQ_INT(st.flipped_faces, nf);
    CHECK(isinf(qc[0]) && qc[0] > 0);
    CHECK(isinf(st.qc_mean));
    free(pos); free(p2); free(tri); free(uv); free(qc);
}

/* uv = A * (in-plane coordinates) for a shear and a stretch. */
static void test_linear_maps(void)
{
    double *pos, *p2;
    int32_t *tri, nv, nf;
    make_grid(6, &pos, &p2, &tri, &nv, &nf);
    double *uv = malloc(2 * sizeof(double) * (size_t)nv), *qc = malloc(sizeof(double) * (size_t)nf);
    const double shears[3] = {0.5, 1.0, 3.0};
    for (int k = 0; k < 3; k++) {
        double sh = shears[k];
        for (int v = 0; v < nv; v++) {
            uv[2 * v] = p2[2 * v] + sh * p2[2 * v + 1];
            uv[2 * v + 1] = p2[2 * v + 1];
        }
        cm_stats st;
        CHECK_EQ_INT(cm_distortion_compute(pos, tri, nf, uv, qc, &st, NULL), CM_OK);
        /* Singular values of [[1, s], [0, 1]]: their ratio is
         * ((s + sqrt(s^2 + 4)) / 2)^2. */
        double r = 0.5 * (sh + sqrt(sh * sh + 4));
        double expect = r * r;
        for (int f = 0; f < nf; f++) CHECK_NEAR(qc[f], expect, 1e-12 * expect);
        CHECK_NEAR(st.qc_mean, expect, 1e-12 * expect);
        CHECK_LE(st.area_log_mean, 1e-12); /* det = 1 */
    }
    /* Anisotropic stretch (3u, 0.5v): QC 6, area ratio uniform. */
    for (int v = 0; v < nv; v++) { uv[2 * v] = 3 * p2[2 * v]; uv[2 * v + 1] = 0.5 * p2[2 * v + 1]; }
    cm_stats st;
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, nf, uv, qc, &st, NULL), CM_OK);
    CHECK_NEAR(st.qc_max, 6, 1e-12);
    CHECK_NEAR(st.qc_p50, 6, 1e-12);

    /* One interior vertex pushed across its neighbour: its faces on that
     * side flip; count them independently. */
    for (int v = 0; v < nv; v++) { uv[2 * v] = p2[2 * v]; uv[2 * v + 1] = p2[2 * v + 1]; }
    int pv = 2 * 6 + 2;
    uv[2 * pv] += 0.15; /* past the vertex at +0.1 */
    int expect_flips = 0;
    for (int f = 0; f < nf; f++) expect_flips += cm_uv_signed_area(uv, tri[3 * f], tri[3 * f + 1], tri[3 * f + 2]) <= 0;
    CHECK(expect_flips >= 1);
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, nf, uv, qc, &st, NULL), CM_OK);
    CHECK_EQ_INT(st.flipped_faces, expect_flips);
    int inf_count = 0;
    for (int f = 0; f < nf; f++) inf_count += isinf(qc[f]) != 0;
    CHECK_EQ_INT(inf_count, expect_flips);
    CHECK(st.min_uv_angle == 0);
    CHECK(isfinite(st.qc_mean) && st.qc_mean > 1);
    free(pos); free(p2); free(tri); free(uv); free(qc);
}

/* A triangle soup with chosen 3D areas and QCs; faces in shuffled order. */
static void test_percentiles(void)
{
    enum { N = 5 };
    const double A[N] = {0.025, 0.45, 0.005, 0.22, 0.3};   /* sums to 1 */
    const double Q[N] = {3.0, 1.0, 5.0, 2.0, 1.5};
    double pos[9 * N], uv[6 * N], qc[N];
    int32_t tri[3 * N];
    for (int f = 0; f < N; f++) {
        double L = sqrt(2 * A[f]); /* right triangle with legs L: area A */
        double p[3][3] = {{0, 0, f}, {L, 0, f}, {0, L, f}};
        memcpy(pos + 9 * f, p, sizeof p);
        double u[3][2] = {{0, 0}, {Q[f] * L, 0}, {0, L}}; /* stretch by Q in u */
        memcpy(uv + 6 * f, u, sizeof u);
        for (int i = 0; i < 3; i++) tri[3 * f + i] = 3 * f + i;
    }
    cm_stats st;
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, N, uv, qc, &st, NULL), CM_OK);
    for (int f = 0; f < N; f++) CHECK_NEAR(qc[f], Q[f], 1e-12);
    /* Sorted: QC 1 (.45), 1.5 (.30), 2 (.22), 3 (.025), 5 (.005);
     * cumulative .45, .75, .97, .995, 1. */
    CHECK_NEAR(st.qc_p50, 1.5, 1e-12);
    CHECK_NEAR(st.qc_p95, 2.0, 1e-12);
    CHECK_NEAR(st.qc_p99, 3.0, 1e-12);
    CHECK_NEAR(st.qc_max, 5.0, 1e-12);
    double mean = 0, uvsum = 0;
    for (int f = 0; f < N; f++) { mean += A[f] * Q[f]; uvsum += A[f] * Q[f]; }
    CHECK_NEAR(st.qc_mean, mean, 1e-12);
    /* r_f = (Q A / sum Q A) / (A / 1) = Q / sum(Q A). */
    double lm = 0;
    for (int f = 0; f < N; f++) lm += A[f] * fabs(log(Q[f] / uvsum));
    CHECK_NEAR(st.area_log_mean, lm, 1e-12);
    CHECK_NEAR(st.area_ratio_min, 1.0 / uvsum, 1e-12);
    CHECK_NEAR(st.area_ratio_max, 5.0 / uvsum, 1e-12);
    CHECK_EQ_INT(st.flipped_faces, 0);
    /* Smallest UV angle: the QC-5 face (0,0), (5L,0), (0,L) at (5L, 0). */
    CHECK_NEAR(st.min_uv_angle, atan(0.2), 1e-14);

    /* Collapse the QC-5 face to a sliver of positive area 1e-17 of the
     * mean: counted as collapsed (not flipped), excluded from the stats. */
    double *u = uv + 6 * 2;
    u[2] = 1; u[3] = 0; u[4] = 0.5; u[5] = 1e-18;
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, N, uv, qc, &st, NULL), CM_OK);
    CHECK_EQ_INT(st.collapsed_faces, 1);
    CHECK_EQ_INT(st.flipped_faces, 0);
    CHECK(isinf(qc[2]));
    CHECK_NEAR(st.qc_max, 3.0, 1e-12);
    CHECK(st.min_uv_angle > 0 && st.min_uv_angle < 1e-17);
    CHECK_EQ_INT(st.tiny_faces, 0);

    /* The same face shrunk by 1e-10 towards the origin, well shaped:
     * area 1e-20 of the others but far above the rounding error of its
     * coordinates (8 eps M P ~ 1e-24 here): valid and tiny, with its own
     * QC (a similarity of the original triangle: QC 5). The sliver's
     * orientation reversed within the rounding error stays collapsed, not
     * flipped. */
    u[0] = 0; u[1] = 0; u[2] = 5e-10; u[3] = 0; u[4] = 0; u[5] = 1e-10;
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, N, uv, qc, &st, NULL), CM_OK);
    CHECK_EQ_INT(st.collapsed_faces, 0);
    CHECK_EQ_INT(st.flipped_faces, 0);
    CHECK_EQ_INT(st.tiny_faces, 1);
    CHECK_NEAR(qc[2], 5.0, 1e-6);
    CHECK_EQ_INT(st.float32_invalid_faces, 0); /* near 0, floats resolve it */
    /* the same tiny face at (1, 0): still valid in double, but rounded to
     * float its corners coincide (float32_invalid_faces, glTF output) */
    u[0] = 1; u[2] = 1 + 5e-10; u[4] = 1;
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, N, uv, qc, &st, NULL), CM_OK);
    CHECK_EQ_INT(st.collapsed_faces, 0);
    CHECK_EQ_INT(st.tiny_faces, 1);
    CHECK_EQ_INT(st.float32_invalid_faces, 1);
    u[0] = 0; u[1] = 0; u[2] = 1; u[3] = 0; u[4] = 0.5; u[5] = -1e-18;
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, N, uv, qc, &st, NULL), CM_OK);
    CHECK_EQ_INT(st.collapsed_faces, 1);
    CHECK_EQ_INT(st.flipped_faces, 0);
    CHECK(st.min_uv_angle == 0);
    u[5] = -1e-3; /* resolved: flipped */
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, N, uv, qc, &st, NULL), CM_OK);
    CHECK_EQ_INT(st.collapsed_faces, 0);
    CHECK_EQ_INT(st.flipped_faces, 1);

    /* A zero-area 3D face is refused and named. */
    pos[9 * 3 + 3] = 0; /* face 3: p1 onto p0 */
    cm_error err;
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, N, uv, qc, &st, &err), CM_ERR_DEGENERATE_FACE);
    CHECK_EQ_INT(err.index, 3);
}

/* ---- boundary self-intersections ---------------------------------------- */

static int orient_d(const double *a, const double *b, const double *c)
{
    double d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    return (d > 0) - (d < 0);
}

/* O(n^2) reference with plain double predicates (the test polygons keep
 * clear of near-degenerate configurations, except the exact ones below). */
static int64_t brute(const double *uv, const int32_t *loop, int32_t n)
{
    int64_t count = 0;
    for (int32_t i = 0; i < n; i++)
        for (int32_t j = i + 2; j < n; j++) {
            if (i == 0 && j == n - 1) continue;
            const double *p1 = uv + 2 * loop[i], *p2 = uv + 2 * loop[(i + 1) % n];
            const double *q1 = uv + 2 * loop[j], *q2 = uv + 2 * loop[(j + 1) % n];
            int o1 = orient_d(p1, p2, q1), o2 = orient_d(p1, p2, q2);
            int o3 = orient_d(q1, q2, p1), o4 = orient_d(q1, q2, p2);
            int hit;
            if (o1 == 0 && o2 == 0) {
                hit = 1;
                for (int k = 0; k < 2; k++)
                    if (fmax(p1[k], p2[k]) < fmin(q1[k], q2[k]) || fmax(q1[k], q2[k]) < fmin(p1[k], p2[k])) hit = 0;
            } else {
                hit = o1 * o2 <= 0 && o3 * o4 <= 0;
            }
            count += hit;
        }
    return count;
}

static void test_boundary(void)
{
    /* Figure eight: one crossing. */
    double eight[8] = {0, 0, 1, 1, 1, 0, 0, 1};
    int32_t loop4[4] = {0, 1, 2, 3};
    CHECK_EQ_INT(cm_boundary_self_intersections(eight, loop4, 4), 1);
    /* The same four points as a square: none. */
    int32_t sq[4] = {0, 2, 1, 3};
    CHECK_EQ_INT(cm_boundary_self_intersections(eight, sq, 4), 0);
    /* T-junction: vertex (1, 0) touches the non-adjacent first side. */
    double tj[8] = {0, 0, 2, 0, 2, 2, 1, 0};
    CHECK_EQ_INT(cm_boundary_self_intersections(tj, loop4, 4), 1);

    /* Convex polygon with many vertices: none, also through the grid. */
    enum { NC = 20000 };
    double *c = malloc(2 * sizeof(double) * NC);
    int32_t *loop = malloc(sizeof(int32_t) * NC);
    for (int i = 0; i < NC; i++) {
        double t = 2 * M_PI * i / NC;
        c[2 * i] = 3 * cos(t);
        c[2 * i + 1] = sin(t);
        loop[i] = NC - 1 - i; /* any orientation, indices permuted */
    }
    double t0 = cm_now();
    CHECK_EQ_INT(cm_boundary_self_intersections(c, loop, NC), 0);
    double dt = cm_now() - t0;
    printf("boundary self-intersections, convex %d-gon: %.4f s\n", NC, dt);
    CHECK_LE(dt, 2.0);

    /* Spiral: three turns outward, then a long chord back to the start
     * crossing the arms; compared with the brute force. */
    enum { NS = 600 };
    for (int i = 0; i < NS; i++) {
        double t = (double)i / (NS - 1);
        double ang = 2 * M_PI * 3.3 * t, r = 1 + 3 * t;
        c[2 * i] = r * cos(ang);
        c[2 * i + 1] = r * sin(ang);
        loop[i] = i;
    }
    int64_t sp = cm_boundary_self_intersections(c, loop, NS);
    CHECK_EQ_INT(sp, brute(c, loop, NS));
    CHECK(sp >= 2);

    /* A star polygon with random radii and a few long spikes (exercising
     * the long-segment list); brute-force reference. */
    uint64_t s = 12345;
    enum { NR = 3000 };
    for (int i = 0; i < NR; i++) {
        s = s * 6364136223846793005ULL + 1442695040888963407ULL;
        double u = (double)(s >> 11) / 9007199254740992.0;
        double ang = 2 * M_PI * (i + 0.9 * u) / NR;
        double r = (i % 97 == 0) ? 10 : 1 + 0.5 * u;
        if (i % 211 == 5) ang += 0.3; /* out-of-order vertices: crossings */
        c[2 * i] = r * cos(ang);
        c[2 * i + 1] = r * sin(ang);
        loop[i] = i;
    }
    int64_t rs = cm_boundary_self_intersections(c, loop, NR);
    CHECK_EQ_INT(rs, brute(c, loop, NR));
    CHECK(rs > 0);
    printf("spiral crossings %lld, star crossings %lld\n", (long long)sp, (long long)rs);

    /* Exactly collinear overlapping non-adjacent sides (a doubled-back
     * path) and coincident vertices are caught by the exact predicate. */
    double zz[12] = {0, 0, 3, 0, 3, 1, 2, 1, 2, 0, 1, -1};
    int32_t l6[6] = {0, 1, 2, 3, 4, 5};
    CHECK_EQ_INT(cm_boundary_self_intersections(zz, l6, 6), brute(zz, l6, 6));
    CHECK(cm_boundary_self_intersections(zz, l6, 6) >= 1);
    /* Near-degenerate, where plain double predicates fail: side 0 runs from
     * the origin to D = (2^31, 2^31 - 2); vertex B = (2^30 + 1, 2^30) is
     * off its line by det(D, B) = 2 exactly, but D.y * B.x = 2^61 - 2 rounds
     * to 2^61, so a naive determinant says "on the line" (touching). */
    double T30 = 1073741824.0, T31 = 2 * T30, T32 = 2 * T31;
    double nd[8] = {0, 0, T31, T31 - 2, T31, T32, T30 + 1, T30};
    CHECK_EQ_INT(cm_boundary_self_intersections(nd, loop4, 4), 0);
    /* B moved exactly onto side 0 (D / 2): now it touches. */
    nd[6] = T30;
    nd[7] = T30 - 1;
    CHECK_EQ_INT(cm_boundary_self_intersections(nd, loop4, 4), 1);
    free(c);
    free(loop);
}

/* Speed at the size of the largest shared meshes (1.4M faces). */
static void test_speed(void)
{
    double *pos, *p2;
    int32_t *tri, nv, nf;
    make_grid(838, &pos, &p2, &tri, &nv, &nf); /* 1.4M faces */
    double *uv = malloc(2 * sizeof(double) * (size_t)nv), *qc = malloc(sizeof(double) * (size_t)nf);
    for (int v = 0; v < nv; v++) {
        uv[2 * v] = p2[2 * v] + 0.01 * sin(7 * p2[2 * v + 1]);
        uv[2 * v + 1] = p2[2 * v + 1] + 0.01 * cos(5 * p2[2 * v]);
    }
    cm_stats st;
    double t0 = cm_now();
    CHECK_EQ_INT(cm_distortion_compute(pos, tri, nf, uv, qc, &st, NULL), CM_OK);
    double dt = cm_now() - t0;
    printf("distortion of %d faces: %.3f s (qc mean %.6f p99 %.6f max %.6f)\n", (int)nf, dt,
           st.qc_mean, st.qc_p99, st.qc_max);
    CHECK(st.qc_p50 <= st.qc_p95 && st.qc_p95 <= st.qc_p99 && st.qc_p99 <= st.qc_max);
    CHECK(st.qc_mean >= 1 && st.qc_mean <= st.qc_max);
    /* The budget is 0.5 s in a release build (measured ~0.2 s); sanitizer
     * and valgrind runs are far slower, so only an O(n^2) accident fails. */
    CHECK_LE(dt, 60.0);
    free(pos); free(p2); free(tri); free(uv); free(qc);
}

int main(void)
{
    test_similarity();
    test_linear_maps();
    test_percentiles();
    test_boundary();
    test_speed();
    return cm_test_finish("distortion");
}
