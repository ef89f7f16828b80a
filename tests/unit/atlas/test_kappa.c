/* test_kappa.c - tests of core/atlas/kappa.c: the projection of boundary
 * curvatures onto the embedding condition (every run >= -pi, total 2 pi)
 * against feasible inputs (unchanged bit for bit), a hand case with a known
 * answer, random infeasible inputs (feasible to 1e-12, the variational
 * inequality of a projection checked against many feasible points, and a
 * slow reference solver, Hildreth's dual coordinate ascent over every run,
 * on small n), and a spiral strip whose natural map overlaps itself: its
 * projected kappa re-solved with the curvature boundary must have no
 * overlapping pair and no flipped face (exact count, overlap.h). */
#include "kappa.h"
#include "overlap.h"
#include "circlemap_error.h"
#include "testlib.h"
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static uint64_t rng_state = 0x2545f4914f6cdd1dull;
static double rng_unit(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 0x2545f4914f6cdd1dull) >> 11) * 0x1p-53;
}

/* Smallest proper-run sum by brute force (independent of the O(n) scan). */
static double brute_min_run(const double *k, int n)
{
    double best = INFINITY;
    for (int a = 0; a < n; a++) {
        double s = 0;
        for (int len = 1; len < n; len++) {
            s += k[(a + len - 1) % n];
            if (s < best) best = s;
        }
    }
    return best;
}

static double sum_of(const double *k, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) s += k[i];
    return s;
}

/* Hildreth's method: cyclic exact maximisation of the dual over every run
 * constraint and the total; converges to the projection. Small n only. */
static void hildreth(const double *k0, int n, double *x, int sweeps)
{
    int nr = n * (n - 1);
    double *lam = calloc((size_t)nr, sizeof *lam);
    memcpy(x, k0, (size_t)n * sizeof *x);
    for (int it = 0; it < sweeps; it++) {
        double d = (2 * M_PI - sum_of(x, n)) / n;
        for (int i = 0; i < n; i++) x[i] += d;
        int r = 0;
        for (int a = 0; a < n; a++)
            for (int len = 1; len < n; len++, r++) {
                double s = 0;
                for (int t = 0; t < len; t++) s += x[(a + t) % n];
                double nl = lam[r] + (-M_PI - s) / len;
                if (nl < 0) nl = 0;
                double dl = nl - lam[r];
                if (dl != 0)
                    for (int t = 0; t < len; t++) x[(a + t) % n] += dl;
                lam[r] = nl;
            }
    }
    double d = (2 * M_PI - sum_of(x, n)) / n;
    for (int i = 0; i < n; i++) x[i] += d;
    free(lam);
}

static double dist2(const double *a, const double *b, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) s += (a[i] - b[i]) * (a[i] - b[i]);
    return s;
}

static void test_hand_case(void)
{
    /* 12 vertices, run [2, 6) at -pi/2 each (sum -2 pi), the others pi/2.
     * KKT: kappa = kappa0 + c + lambda [2, 6); the run tight (-pi) and the
     * total 2 pi give c = -pi/8, lambda = 3 pi/8: -pi/4 on the run, 3 pi/8
     * elsewhere. */
    double k0[12], k[12];
    for (int i = 0; i < 12; i++) k0[i] = (i >= 2 && i < 6) ? -M_PI / 2 : M_PI / 2;
    cm_kappa_report rep;
    cm_error err;
    CHECK_EQ_INT(cm_kappa_project(k0, 12, k, &rep, &err), CM_OK);
    for (int i = 0; i < 12; i++) CHECK_NEAR(k[i], (i >= 2 && i < 6) ? -M_PI / 4 : 3 * M_PI / 8, 1e-14);
    CHECK_NEAR(rep.violation_before, M_PI, 1e-14);
    CHECK_LE(rep.violation_after, 1e-13);
    CHECK_EQ_INT(rep.changed, 1);
    CHECK_EQ_INT(rep.active, 1);
    CHECK_NEAR(rep.distance, sqrt(4 * pow(M_PI / 4, 2) + 8 * pow(M_PI / 8, 2)), 1e-13);
    /* the same run wrapping around the end of the loop */
    double w0[12], w[12];
    for (int i = 0; i < 12; i++) w0[i] = k0[(i + 5) % 12];
    CHECK_EQ_INT(cm_kappa_project(w0, 12, w, &rep, &err), CM_OK);
    for (int i = 0; i < 12; i++) CHECK_NEAR(w[i], k[(i + 5) % 12], 1e-14);
}

static void test_feasible_unchanged(void)
{
    int feasible = 0;
    for (int trial = 0; trial < 300; trial++) {
        int n = 3 + (int)(rng_unit() * 60);
        double k0[64], k[64];
        for (int i = 0; i < n; i++) k0[i] = 2 * M_PI / n + (rng_unit() - 0.5) * (trial % 3 == 0 ? 4.0 : 1.0);
        double d = (2 * M_PI - sum_of(k0, n)) / n;
        for (int i = 0; i < n; i++) k0[i] += d;
        if (brute_min_run(k0, n) < -M_PI) continue;
        feasible++;
        cm_kappa_report rep;
        CHECK_EQ_INT(cm_kappa_project(k0, n, k, &rep, NULL), CM_OK);
        CHECK(memcmp(k, k0, (size_t)n * sizeof *k) == 0);
        CHECK_EQ_INT(rep.changed, 0);
        CHECK_EQ_INT(rep.iterations, 0);
        CHECK_NEAR(rep.min_run_before, brute_min_run(k0, n), 1e-12);
    }
    CHECK(feasible > 100);
}

/* Infeasible random inputs: the result is feasible, and it is the
 * projection: (k0 - k) . (y - k) <= 0 for every feasible y (checked on
 * random feasible y: near-uniform points, and feasible results of other
 * projections), and on small n it matches Hildreth's reference. */
static void test_random_infeasible(void)
{
    int tested = 0, compared = 0, max_active = 0;
    for (int trial = 0; trial < 400; trial++) {
        int n = trial < 200 ? 3 + trial % 6 : 3 + (int)(rng_unit() * 200);
        double *k0 = malloc((size_t)n * sizeof *k0), *k = malloc((size_t)n * sizeof *k),
               *y = malloc((size_t)n * sizeof *y), *ref = malloc((size_t)n * sizeof *ref);
        double amp = 1 + 3 * rng_unit();
        for (int i = 0; i < n; i++) k0[i] = (rng_unit() - 0.5) * amp + (trial % 2 ? 0.0 : 2 * M_PI / n);
        /* some inputs with a slow drift: long runs of the same sign (spiral-like) */
        if (trial % 5 == 0)
            for (int i = 0; i < n; i++) k0[i] += 2.5 * sin(2 * M_PI * i / n) * 6.0 / n;
        if (trial % 3 == 0) { /* not summing to 2 pi */
            k0[0] += 1.0;
        }
        if (brute_min_run(k0, n) >= -M_PI && fabs(sum_of(k0, n) - 2 * M_PI) < 1e-12) goto next;
        tested++;
        cm_kappa_report rep;
        cm_error err;
        cm_status st = cm_kappa_project(k0, n, k, &rep, &err);
        CHECK_EQ_INT(st, CM_OK);
        if (st != CM_OK) { fprintf(stderr, "n %d: %s\n", n, err.message); goto next; }
        if (rep.active > max_active) max_active = rep.active;
        double scale = 1;
        for (int i = 0; i < n; i++) scale = fmax(scale, fabs(k0[i]));
        CHECK(brute_min_run(k, n) >= -M_PI - 1e-12 * scale);
        CHECK_NEAR(sum_of(k, n), 2 * M_PI, 1e-12 * scale);
        CHECK_LE(rep.violation_after, 1e-12 * scale);
        CHECK_NEAR(rep.distance, sqrt(dist2(k, k0, n)), 1e-12);
        CHECK_EQ_INT(rep.changed, 1);
        double worst = -INFINITY;
        for (int s = 0; s < 40; s++) {
            for (int i = 0; i < n; i++) y[i] = 2 * M_PI / n + (rng_unit() - 0.5) * 2 * M_PI / n;
            double d = (2 * M_PI - sum_of(y, n)) / n;
            for (int i = 0; i < n; i++) y[i] += d;
            /* half of the time pull y toward k: the inequality is tested near k */
            if (s % 2) {
                double t = rng_unit() * 1e-3;
                for (int i = 0; i < n; i++) y[i] = k[i] + t * (y[i] - k[i]);
            }
            if (brute_min_run(y, n) < -M_PI) continue;
            double ip = 0, ny = 0;
            for (int i = 0; i < n; i++) { ip += (k0[i] - k[i]) * (y[i] - k[i]); ny += (y[i] - k[i]) * (y[i] - k[i]); }
            double rel = ip / (sqrt(ny) + 1e-300);
            if (rel > worst) worst = rel;
        }
        CHECK_LE(worst, 1e-9 * scale);
        if (n <= 8) {
            hildreth(k0, n, ref, 4000);
            compared++;
            double md = 0;
            for (int i = 0; i < n; i++) md = fmax(md, fabs(ref[i] - k[i]));
            CHECK_LE(md, 1e-9);
            /* no better feasible point: the reference is nearly feasible; ours may not be farther */
            CHECK_LE(dist2(k, k0, n), dist2(ref, k0, n) * (1 + 1e-12) + 1e-12);
        }
    next:
        free(k0); free(k); free(y); free(ref);
    }
    CHECK(tested > 200);
    CHECK(compared > 100);
    printf("random infeasible: %d projected, %d against Hildreth, up to %d active runs\n", tested, compared, max_active);
}

static void test_errors(void)
{
    double k[3] = {1, NAN, 1}, o[3];
    cm_error err;
    CHECK_EQ_INT(cm_kappa_project(k, 3, o, NULL, &err), CM_ERR_NONFINITE);
    CHECK_EQ_INT(err.index, 1);
    CHECK_EQ_INT(cm_kappa_project(k, 0, o, NULL, &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(cm_kappa_project(NULL, 3, o, NULL, &err), CM_ERR_BAD_OPTION);
    double one = 0.5, out1;
    CHECK_EQ_INT(cm_kappa_project(&one, 1, &out1, NULL, &err), CM_OK);
    CHECK_NEAR(out1, 2 * M_PI, 1e-15);
}

/* A strip rho in [1, 2], phi in [0, turns 2 pi] in the plane z = 0 (its
 * turns lie on top of each other: an immersed, not embedded, flat disk).
 * Its natural map is the strip itself up to similarity, so it overlaps. */
static cm_mesh *spiral(int nphi, int nrho, double turns)
{
    int nv = (nphi + 1) * (nrho + 1), nf = 2 * nphi * nrho;
    double *pos = malloc(3 * (size_t)nv * sizeof *pos);
    int32_t *tri = malloc(3 * (size_t)nf * sizeof *tri);
    for (int i = 0; i <= nphi; i++)
        for (int j = 0; j <= nrho; j++) {
            double phi = turns * 2 * M_PI * i / nphi, rho = 1 + (double)j / nrho;
            double *p = pos + 3 * (size_t)(i * (nrho + 1) + j);
            p[0] = rho * cos(phi); p[1] = rho * sin(phi); p[2] = 0;
        }
    int f = 0;
    for (int i = 0; i < nphi; i++)
        for (int j = 0; j < nrho; j++) {
            int32_t a = i * (nrho + 1) + j, b = a + 1, c = a + nrho + 1, d = c + 1;
            /* counterclockwise seen from +z: phi then rho turns clockwise */
            int32_t t1[3] = {a, d, c}, t2[3] = {a, b, d};
            memcpy(tri + 3 * f++, t1, sizeof t1);
            memcpy(tri + 3 * f++, t2, sizeof t2);
        }
    cm_mesh *m = NULL;
    cm_error err;
    if (cm_mesh_create(pos, (size_t)nv, tri, (size_t)nf, &m, &err) != CM_OK)
        fprintf(stderr, "spiral: %s\n", err.message);
    free(pos);
    free(tri);
    return m;
}

static void count_overlaps(const cm_result *r, cm_overlap_report *rep)
{
    cm_error err;
    memset(rep, 0, sizeof *rep);
    cm_status st = cm_uv_overlap_count(cm_result_uv(r), (int32_t)cm_result_vertex_count(r), cm_result_triangles(r),
                                       (int32_t)cm_result_triangle_count(r), NULL, rep, &err);
    CHECK_EQ_INT(st, CM_OK);
}

static void test_spiral(void)
{
    cm_mesh *m = spiral(120, 3, 1.5);
    CHECK(m != NULL);
    if (!m) return;
    cm_result *nat = NULL;
    cm_error err;
    cm_options o;
    memset(&o, 0, sizeof o);
    cm_status st = cm_parameterize(m, &o, &nat, &err);
    CHECK_EQ_INT(st, CM_OK);
    if (st != CM_OK) { fprintf(stderr, "natural: %s\n", err.message); cm_mesh_free(m); return; }
    cm_overlap_report ov;
    count_overlaps(nat, &ov);
    CHECK(ov.overlapping_pairs > 0);
    CHECK_EQ_INT(ov.flipped, 0);
    const cm_stats *sn = cm_result_stats(nat);
    printf("spiral natural: %lld overlapping pairs, %lld flipped, QC mean %.6g p99 %.6g max %.6g\n",
           (long long)ov.overlapping_pairs, (long long)ov.flipped, sn->qc_mean, sn->qc_p99, sn->qc_max);
    /* kappa of the natural map: sum 2 pi; the inner side turns by about -3 pi */
    size_t nb = 0;
    const int32_t *loop = cm_result_boundary_loop(nat, &nb);
    double *k0 = malloc(nb * sizeof *k0);
    CHECK_EQ_INT(cm_kappa_of_map(cm_result_uv(nat), (int32_t)cm_result_vertex_count(nat), cm_result_triangles(nat),
                                 (int32_t)cm_result_triangle_count(nat), loop, (int32_t)nb, k0, &err), CM_OK);
    CHECK_NEAR(sum_of(k0, (int)nb), 2 * M_PI, 1e-9);
    double mr;
    cm_kappa_violation(k0, (int32_t)nb, &mr);
    CHECK(mr < -2.5 * M_PI);
    free(k0);

    cm_result *fix = NULL;
    cm_kappa_report kr;
    st = cm_kappa_embed(m, NULL, nat, &fix, &kr, &err);
    CHECK_EQ_INT(st, CM_OK);
    if (st != CM_OK) fprintf(stderr, "embed: %s (%s)\n", err.message, cm_status_name(st));
    printf("spiral kappa: min run %.6g -> %.6g, violation %.3g -> %.3g, %d steps, %d active, distance %.6g\n",
           kr.min_run_before, kr.min_run_after, kr.violation_before, kr.violation_after, (int)kr.iterations,
           (int)kr.active, kr.distance);
    CHECK_EQ_INT(kr.changed, 1);
    CHECK_LE(kr.violation_after, 1e-11);
    if (fix) {
        count_overlaps(fix, &ov);
        CHECK_EQ_INT(ov.overlapping_pairs, 0);
        CHECK_EQ_INT(ov.flipped, 0);
        CHECK_EQ_INT(ov.degenerate, 0);
        const cm_stats *sf = cm_result_stats(fix);
        CHECK_EQ_INT(sf->edges_split, 0);
        CHECK_EQ_INT((long long)cm_result_vertex_count(fix), (long long)cm_mesh_vertex_count(m));
        printf("spiral re-solved: %lld overlapping pairs, %lld flipped, QC mean %.6g p99 %.6g max %.6g\n",
               (long long)ov.overlapping_pairs, (long long)ov.flipped, sf->qc_mean, sf->qc_p99, sf->qc_max);
    }
    /* an embedded map is left alone */
    if (fix) {
        cm_result *again = NULL;
        CHECK_EQ_INT(cm_kappa_embed(m, NULL, fix, &again, &kr, &err), CM_OK);
        CHECK(again == NULL);
        CHECK_EQ_INT(kr.changed, 0);
        cm_result_free(again);
    }
    cm_result_free(fix);
    cm_result_free(nat);
    cm_mesh_free(m);
}

int main(void)
{
    test_hand_case();
    test_feasible_unchanged();
    test_random_infeasible();
    test_errors();
    test_spiral();
    return cm_test_finish("kappa");
}
