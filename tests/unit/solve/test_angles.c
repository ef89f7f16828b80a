/* test_angles.c - stage 1, the angle QP (core/solve/angles.c).
 *
 * Small triangulations built here: a jittered planar grid made Delaunay by
 * edge flips (its own angles are feasible, hence optimal), the same grid
 * lifted onto a sphere (curved: the solver must move angles; checked
 * through the constraints, first-order optimality along the free
 * directions of the nullspace of A and random feasible competitors), the
 * unweighted objective, infeasible data (an ear with target pi,
 * Gauss-Bonnet, boundary bounds that are too tight together), cancellation
 * (also inside an iteration: test_cancel_inner) and bad options. Everything goes through the dispatcher (active set, the
 * interior point as fallback); compare_methods also forces each method and
 * requires the same solution from both (sphere, saddle, square).
 */
#include "angles.h"
#include "circlemap_error.h"
#include "tri.h"
#include "testlib.h"
#include <string.h>

static uint64_t rng_state = 88172645463325252ull;
static double urand(void) /* xorshift, uniform in [0,1) */
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) / 9007199254740992.0;
}

static double dist3(const double *p, int32_t a, int32_t b)
{
    double dx = p[3 * a] - p[3 * b], dy = p[3 * a + 1] - p[3 * b + 1], dz = p[3 * a + 2] - p[3 * b + 2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

static void set_lengths(cm_tri *t, const double *p)
{
    for (int32_t h = 0; h < 3 * t->nf; h++) t->len[h] = dist3(p, t->tri[h], t->tri[cm_next(h)]);
}

/* Jittered nx x ny grid in the plane z = 0, flipped to Delaunay. p gets
 * 3*nx*ny coordinates. */
static cm_tri *planar_delaunay(int nx, int ny, double jitter, double *p)
{
    int32_t nv = nx * ny, nf = 2 * (nx - 1) * (ny - 1);
    cm_tri *t = cm_tri_create(nv, nf, nv, nf);
    if (!t) return NULL;
    for (int j = 0; j < ny; j++)
        for (int i = 0; i < nx; i++) {
            int32_t v = j * nx + i;
            /* boundary vertices move along the boundary only (the domain
             * stays a rectangle), corners stay */
            int ex = i == 0 || i == nx - 1, ey = j == 0 || j == ny - 1;
            p[3 * v] = i + (ex ? 0.0 : jitter * (2 * urand() - 1));
            p[3 * v + 1] = j + (ey ? 0.0 : jitter * (2 * urand() - 1));
            p[3 * v + 2] = 0.0;
        }
    int32_t f = 0;
    for (int j = 0; j + 1 < ny; j++)
        for (int i = 0; i + 1 < nx; i++) {
            int32_t a = j * nx + i, b = a + 1, c = a + nx + 1, d = a + nx;
            int32_t *q = t->tri + 3 * f;
            q[0] = a; q[1] = b; q[2] = c;
            q[3] = a; q[4] = c; q[5] = d;
            f += 2;
        }
    cm_tri_build_twins(t, NULL);
    set_lengths(t, p);
    /* flip until locally Delaunay: (i,j,k),(j,i,l) -> (i,l,k),(l,j,k) */
    for (int changed = 1, pass = 0; changed && pass < 100; pass++) {
        changed = 0;
        for (int32_t h = 0; h < 3 * t->nf; h++) {
            int32_t g = t->twin[h];
            if (g < h) continue;
            if (cm_tri_corner_angle(t, h) + cm_tri_corner_angle(t, g) <= M_PI + 1e-12) continue;
            int32_t i = t->tri[h], jj = t->tri[cm_next(h)], k = t->tri[cm_prev(h)], l = t->tri[cm_prev(g)];
            int32_t *f1 = t->tri + 3 * (h / 3), *f2 = t->tri + 3 * (g / 3);
            f1[0] = i; f1[1] = l; f1[2] = k;
            f2[0] = l; f2[1] = jj; f2[2] = k;
            cm_tri_build_twins(t, NULL);
            set_lengths(t, p);
            changed = 1;
        }
    }
    return t;
}

/* Boundary flags and corner sums per vertex. */
static void vertex_info(const cm_tri *t, const double *ang, uint8_t *bd, double *sum)
{
    memset(bd, 0, (size_t)t->nv);
    for (int32_t v = 0; v < t->nv; v++) sum[v] = 0;
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        if (t->twin[h] < 0) bd[t->tri[h]] = bd[t->tri[cm_next(h)]] = 1;
        sum[t->tri[cm_prev(h)]] += ang[h];
    }
}

/* Natural boundary: interior EQUAL 2pi, boundary AT_MOST 2pi. */
static void natural_rows(const cm_tri *t, uint8_t *kind, double *target)
{
    uint8_t *bd = malloc((size_t)t->nv);
    double *sum = malloc((size_t)t->nv * sizeof *sum);
    double *zero = calloc(3 * (size_t)t->nf, sizeof *zero);
    vertex_info(t, zero, bd, sum);
    for (int32_t v = 0; v < t->nv; v++) {
        kind[v] = bd[v] ? CM_VROW_AT_MOST : CM_VROW_EQUAL;
        target[v] = 2 * M_PI;
    }
    free(bd);
    free(sum);
    free(zero);
}

/* All constraints of angles.h, to 1e-10 for the equalities and strictly
 * for the margins (up to 1e-12 of rounding). */
static void check_feasible(const cm_tri *t, const double *a, const double *theta, const uint8_t *kind,
                           const double *target, const cm_angle_report *rep)
{
    double *sum = calloc((size_t)t->nv, sizeof *sum);
    int *corners = calloc((size_t)t->nv, sizeof *corners);
    int bad_face = 0, bad_vertex = 0, bad_pos = 0, bad_del = 0, bad_theta = 0;
    for (int32_t f = 0; f < t->nf; f++)
        if (fabs(a[3 * f] + a[3 * f + 1] + a[3 * f + 2] - M_PI) > 1e-10) bad_face++;
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        sum[t->tri[cm_prev(h)]] += a[h];
        corners[t->tri[cm_prev(h)]]++;
        if (!(a[h] > 0) || a[h] < rep->angle_margin - 1e-12) bad_pos++;
        int32_t g = t->twin[h];
        double th = g < 0 ? M_PI - a[h] : M_PI - a[h] - a[g];
        if (fabs(th - theta[h]) > 1e-14) bad_theta++;
        if (g >= 0 && (!(a[h] + a[g] < M_PI) || th < rep->theta_margin - 1e-12)) bad_del++;
    }
    for (int32_t v = 0; v < t->nv; v++) {
        if (corners[v] == 0) continue;  /* unreferenced: no row */
        if (kind[v] == CM_VROW_EQUAL && fabs(sum[v] - target[v]) > 1e-10) bad_vertex++;
        if (kind[v] == CM_VROW_AT_MOST && sum[v] > target[v] - rep->theta_margin + 1e-10) bad_vertex++;
    }
    CHECK_EQ_INT(bad_face, 0);
    CHECK_EQ_INT(bad_vertex, 0);
    CHECK_EQ_INT(bad_pos, 0);
    CHECK_EQ_INT(bad_del, 0);
    CHECK_EQ_INT(bad_theta, 0);
    CHECK_LE(rep->primal_residual, 1e-12);
    CHECK_LE(rep->dual_residual, 1e-12);
    CHECK_LE(rep->gap, 1e-12);
    CHECK(rep->min_angle >= rep->angle_margin - 1e-12);
    CHECK(rep->theta_min >= rep->theta_margin - 1e-12);
    CHECK(rep->theta_max < M_PI);
    free(sum);
    free(corners);
}

static double objective(int n, const double *a, const double *alpha, int unweighted)
{
    double f = 0;
    for (int h = 0; h < n; h++) {
        double w = unweighted ? 1.0 : 1.0 / (fmax(alpha[h], 1e-6) * fmax(alpha[h], 1e-6));
        f += w * (a[h] - alpha[h]) * (a[h] - alpha[h]);
    }
    return f;
}

/* Progress fractions must not go back, also across the fallback. */
typedef struct progress_log { int calls, backwards; double last; } progress_log;

static int log_progress(void *user, cm_stage stage, double fraction)
{
    progress_log *l = user;
    CHECK_EQ_INT(stage, CM_STAGE_ANGLES);
    if (fraction < l->last) l->backwards++;
    l->last = fraction;
    l->calls++;
    return 0;
}

static void test_planar(void)
{
    double p[3 * 100];
    cm_tri *t = planar_delaunay(10, 10, 0.3, p);
    CHECK(t != NULL);
    int32_t nh = 3 * t->nf;
    double *alpha = malloc(nh * sizeof *alpha), *ah = malloc(nh * sizeof *ah), *th = malloc(nh * sizeof *th);
    uint8_t kind[100];
    double target[100], sum[100];
    uint8_t bd[100];
    cm_tri_corner_angles(t, alpha);
    /* precondition: the input is Delaunay and keeps the default margins
     * (1e-3 rad) with room to spare, so it is feasible and optimal */
    double worst = M_PI;
    for (int32_t h = 0; h < nh; h++) {
        int32_t g = t->twin[h];
        if (g >= 0) worst = fmin(worst, M_PI - alpha[h] - alpha[g]);
        worst = fmin(worst, alpha[h]);
    }
    CHECK(worst > 2e-3);

    natural_rows(t, kind, target);
    cm_angle_report rep;
    cm_error err;
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, NULL, NULL, ah, th, &rep, &err), CM_OK);
    double dmax = 0;
    for (int32_t h = 0; h < nh; h++) dmax = fmax(dmax, fabs(ah[h] - alpha[h]));
    CHECK_LE(dmax, 1e-10);
    check_feasible(t, ah, th, kind, target, &rep);
    CHECK_EQ_INT(rep.active_positivity + rep.active_delaunay + rep.active_boundary, 0);
    printf("planar natural: %d iterations, |alpha_hat - alpha| %.2e, primal %.1e dual %.1e gap %.1e "
           "(smallest angle or theta of the input %.3g)\n",
           rep.iterations, dmax, rep.primal_residual, rep.dual_residual, rep.gap, worst);

    /* boundary rows EQUAL to their own sums: all rows EQUAL (rank deficient) */
    vertex_info(t, alpha, bd, sum);
    for (int32_t v = 0; v < t->nv; v++) {
        kind[v] = CM_VROW_EQUAL;
        target[v] = bd[v] ? sum[v] : 2 * M_PI;
    }
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, NULL, NULL, ah, th, &rep, &err), CM_OK);
    dmax = 0;
    for (int32_t h = 0; h < nh; h++) dmax = fmax(dmax, fabs(ah[h] - alpha[h]));
    CHECK_LE(dmax, 1e-10);
    check_feasible(t, ah, th, kind, target, &rep);
    printf("planar all EQUAL: %d iterations, |alpha_hat - alpha| %.2e\n", rep.iterations, dmax);

    /* an interior vertex without a row (NONE) changes nothing here */
    kind[44] = CM_VROW_NONE;
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, NULL, NULL, ah, th, &rep, &err), CM_OK);
    dmax = 0;
    for (int32_t h = 0; h < nh; h++) dmax = fmax(dmax, fabs(ah[h] - alpha[h]));
    CHECK_LE(dmax, 1e-10);
    kind[44] = CM_VROW_EQUAL;

    /* Gauss-Bonnet broken by 0.01 rad at one boundary vertex */
    target[0] += 0.01;
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, NULL, NULL, ah, th, &rep, &err), CM_ERR_INFEASIBLE);
    CHECK(strstr(err.message, "Gauss-Bonnet") != NULL);
    printf("  expected error: %s\n", err.message);
    target[0] -= 0.01;

    /* boundary bounds too tight together (each one alone is fine): the sum
     * of boundary corners is forced to (nb - 2) pi by Gauss-Bonnet */
    for (int32_t v = 0; v < t->nv; v++)
        if (bd[v]) { kind[v] = CM_VROW_AT_MOST; target[v] = sum[v] - 0.05; }
    progress_log plog = {0, 0, 0.0};
    cm_progress prog = {log_progress, &plog};
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, NULL, &prog, ah, th, &rep, &err), CM_ERR_INFEASIBLE);
    CHECK(strstr(err.message, "infeasible") != NULL);
    CHECK(plog.calls > rep.active_set_iterations);
    CHECK_EQ_INT(plog.backwards, 0);
    /* the active set cannot meet these rows: it gives up, the interior point reports */
    CHECK_EQ_INT(rep.method, CM_ANGLE_METHOD_INTERIOR_POINT);
    CHECK(rep.fallback != CM_ANGLE_FALLBACK_NONE);
    printf("  expected error (%d active-set iterations, fallback reason %d, then %d interior-point "
           "iterations): %s\n", rep.active_set_iterations, rep.fallback, rep.iterations, err.message);

    free(alpha); free(ah); free(th);
    cm_tri_free(t);
}

/* The four-corner cycle through interior edge h: +d at the corners of i
 * and -d at those of j in one face, the reverse in the other; A d = 0. */
static void edge_cycle(const cm_tri *t, int32_t h, int32_t c[4], double sgn[4])
{
    int32_t g = t->twin[h];
    c[0] = cm_next(h); sgn[0] = 1;
    c[1] = cm_prev(h); sgn[1] = -1;
    c[2] = cm_next(g); sgn[2] = 1;
    c[3] = cm_prev(g); sgn[3] = -1;
}

/* Whether every inequality touched by the cycle of h is inactive by > tol. */
static int cycle_free(const cm_tri *t, const double *a, double am, double tm, int32_t h, double tol)
{
    int32_t c[4];
    double sg[4];
    edge_cycle(t, h, c, sg);
    for (int k = 0; k < 4; k++) {
        if (a[c[k]] - am <= tol) return 0;
        int32_t g = t->twin[c[k]];
        if (g >= 0 && M_PI - tm - a[c[k]] - a[g] <= tol) return 0;
    }
    return 1;
}

static int feasible_point(const cm_tri *t, const double *a, const uint8_t *kind, const double *target,
                          double am, double tm)
{
    int ok = 1;
    double *sum = calloc((size_t)t->nv, sizeof *sum);
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        sum[t->tri[cm_prev(h)]] += a[h];
        if (a[h] < am - 1e-12) ok = 0;
        if (t->twin[h] >= 0 && a[h] + a[t->twin[h]] > M_PI - tm + 1e-12) ok = 0;
    }
    for (int32_t v = 0; v < t->nv; v++)
        if (kind[v] == CM_VROW_AT_MOST && sum[v] > target[v] - tm + 1e-12) ok = 0;
    free(sum);
    return ok;
}

/* The same QP by the active set alone and by the interior point alone:
 * both must succeed with max |a_active - a_ipm| <= 1e-9 rad and objectives
 * equal to 1e-10 relative; the dispatcher must pick the active set. */
static void compare_methods(const char *name, const cm_tri *t, const double *alpha, const uint8_t *kind,
                            const double *target, const cm_angle_params *base)
{
    int32_t nh = 3 * t->nf;
    double *a1 = malloc(nh * sizeof *a1), *a2 = malloc(nh * sizeof *a2), *a0 = malloc(nh * sizeof *a0);
    double *th = malloc(nh * sizeof *th);
    cm_angle_params prm = base ? *base : (cm_angle_params){0};
    cm_angle_report r1, r2, r0;
    cm_error err;
    prm.force_method = CM_ANGLE_FORCE_ACTIVE_SET;
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, &prm, NULL, a1, th, &r1, &err), CM_OK);
    CHECK_EQ_INT(r1.method, CM_ANGLE_METHOD_ACTIVE_SET);
    check_feasible(t, a1, th, kind, target, &r1);
    /* the interior point to 1e-13 (its default 1e-12 can leave 1e-9 rad) */
    prm.force_method = CM_ANGLE_FORCE_INTERIOR_POINT;
    prm.tolerance = 1e-13;
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, &prm, NULL, a2, th, &r2, &err), CM_OK);
    prm.tolerance = base ? base->tolerance : 0;
    CHECK_EQ_INT(r2.method, CM_ANGLE_METHOD_INTERIOR_POINT);
    CHECK_EQ_INT(r2.active_set_iterations, 0);
    prm.force_method = CM_ANGLE_AUTO;
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, &prm, NULL, a0, th, &r0, &err), CM_OK);
    CHECK_EQ_INT(r0.method, CM_ANGLE_METHOD_ACTIVE_SET);
    CHECK_EQ_INT(r0.fallback, CM_ANGLE_FALLBACK_NONE);
    /* each iteration is one factorization or a low-rank update of an old one */
    CHECK_EQ_INT(r0.factorizations + r0.reused_factorizations, r0.active_set_iterations);
    double dmax = 0;
    for (int32_t h = 0; h < nh; h++) dmax = fmax(dmax, fabs(a1[h] - a2[h]));
    CHECK_LE(dmax, 1e-9);
    /* relative 1e-10; a tiny objective (the square's, 6e-7) to 1e-13 absolute, the
     * interior point's own accuracy there (its gap measure is in rad^2). The
     * active set's is never higher. */
    CHECK_NEAR(r1.objective, r2.objective, r2.objective >= 1e-3 ? 1e-10 * r2.objective : 1e-13);
    CHECK_LE(r1.objective, r2.objective * (1 + 1e-13) + 1e-16);
    CHECK_EQ_INT(r1.active_delaunay, r2.active_delaunay);
    CHECK_EQ_INT(r1.active_positivity, r2.active_positivity);
    CHECK_EQ_INT(r1.active_boundary, r2.active_boundary);
    for (int32_t h = 0; h < nh; h++) dmax = fmax(dmax, fabs(a0[h] - a1[h]));
    CHECK_LE(dmax, 1e-9);
    printf("  %s: active set %d iterations (%d factorizations, %d by low-rank update, %d analyses), interior point %d; "
           "max |a_as - a_ipm| %.2e, objectives %.15g vs %.15g\n", name, r1.iterations, r1.factorizations,
           r1.reused_factorizations, r1.analyses, r2.iterations, dmax, r1.objective, r2.objective);
    free(a1); free(a2); free(a0); free(th);
}

static void test_sphere(int unweighted)
{
    double p[3 * 144];
    cm_tri *t = planar_delaunay(12, 12, 0.3, p);
    /* lift onto a sphere of radius 9 around the grid's centre: curvature
     * makes interior sums < 2 pi, so the solution must differ from alpha */
    for (int32_t v = 0; v < t->nv; v++) {
        double x = p[3 * v] - 5.5, y = p[3 * v + 1] - 5.5, R = 9.0;
        p[3 * v] = x; p[3 * v + 1] = y; p[3 * v + 2] = sqrt(R * R - x * x - y * y);
    }
    set_lengths(t, p);
    int32_t nh = 3 * t->nf;
    double *alpha = malloc(nh * sizeof *alpha), *ah = malloc(nh * sizeof *ah), *th = malloc(nh * sizeof *th);
    double *grad = malloc(nh * sizeof *grad), *cand = malloc(nh * sizeof *cand);
    uint8_t kind[144];
    double target[144];
    cm_tri_corner_angles(t, alpha);
    natural_rows(t, kind, target);
    cm_angle_params prm = {0};
    prm.unweighted = unweighted;
    cm_angle_report rep;
    cm_error err;
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, &prm, NULL, ah, th, &rep, &err), CM_OK);
    check_feasible(t, ah, th, kind, target, &rep);
    double dmax = 0;
    for (int32_t h = 0; h < nh; h++) dmax = fmax(dmax, fabs(ah[h] - alpha[h]));
    CHECK(dmax > 1e-4); /* the sphere is not flat: angles had to move */
    CHECK_LE(rep.iterations, 40);
    CHECK_NEAR(rep.objective, objective(nh, ah, alpha, unweighted), 1e-9 * fmax(1, rep.objective));
    printf("sphere %s: %d iterations, objective %.6g, max change %.3g rad, primal %.1e dual %.1e gap %.1e, "
           "active pos/del/bd %lld/%lld/%lld, theta [%.4g, %.4g]\n",
           unweighted ? "unweighted" : "weighted", rep.iterations, rep.objective, dmax, rep.primal_residual,
           rep.dual_residual, rep.gap, (long long)rep.active_positivity, (long long)rep.active_delaunay,
           (long long)rep.active_boundary, rep.theta_min, rep.theta_max);

    /* First-order optimality: along every edge cycle whose constraints are
     * all inactive, the objective gradient must be orthogonal to it. */
    for (int32_t h = 0; h < nh; h++) {
        double w = unweighted ? 1.0 : 1.0 / (alpha[h] * alpha[h]);
        grad[h] = 2 * w * (ah[h] - alpha[h]);
    }
    int nfree = 0, bad = 0;
    double worst = 0;
    for (int32_t h = 0; h < nh; h++) {
        if (t->twin[h] < h || !cycle_free(t, ah, rep.angle_margin, rep.theta_margin, h, 1e-6)) continue;
        int32_t c[4];
        double sg[4], gd = 0, gs = 0;
        edge_cycle(t, h, c, sg);
        for (int k = 0; k < 4; k++) { gd += sg[k] * grad[c[k]]; gs = fmax(gs, fabs(grad[c[k]])); }
        nfree++;
        double rel = fabs(gd) / fmax(gs, 1e-3);
        worst = fmax(worst, rel);
        if (rel > 1e-7) bad++;
    }
    CHECK(nfree > 50);
    CHECK_EQ_INT(bad, 0);
    printf("  stationarity along %d free edge cycles: worst relative |g.d| %.2e\n", nfree, worst);

    /* Random feasible competitors: the optimum plus random combinations of
     * the free edge cycles (halved until feasible) never have a lower
     * objective; nor does a small step either way along any other cycle
     * when that step is feasible (the sign conditions on the multipliers
     * of active constraints). */
    double fopt = objective(nh, ah, alpha, unweighted);
    int tried = 0, lower = 0;
    for (int trial = 0; trial < 20; trial++) {
        double scale = 0.02;
        for (int shrink = 0; shrink < 30; shrink++, scale *= 0.5) {
            memcpy(cand, ah, nh * sizeof *cand);
            uint64_t saved = rng_state;
            for (int32_t h = 0; h < nh; h++) {
                if (t->twin[h] < h || !cycle_free(t, ah, rep.angle_margin, rep.theta_margin, h, 1e-6))
                    continue;
                int32_t c[4];
                double sg[4], d = scale * (2 * urand() - 1);
                edge_cycle(t, h, c, sg);
                for (int k = 0; k < 4; k++) cand[c[k]] += sg[k] * d;
            }
            if (feasible_point(t, cand, kind, target, rep.angle_margin, rep.theta_margin)) break;
            if (shrink < 29) rng_state = saved;
        }
        if (!feasible_point(t, cand, kind, target, rep.angle_margin, rep.theta_margin)) continue;
        tried++;
        if (objective(nh, cand, alpha, unweighted) < fopt - 1e-12 * fmax(1, fopt)) lower++;
    }
    CHECK(tried >= 10);
    CHECK_EQ_INT(lower, 0);
    int one_sided = 0, lower1 = 0;
    for (int32_t h = 0; h < nh; h++) {
        if (t->twin[h] < h || cycle_free(t, ah, rep.angle_margin, rep.theta_margin, h, 1e-6)) continue;
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            int32_t c[4];
            double sg[4];
            memcpy(cand, ah, nh * sizeof *cand);
            edge_cycle(t, h, c, sg);
            for (int k = 0; k < 4; k++) cand[c[k]] += sg[k] * sgn * 1e-5;
            if (!feasible_point(t, cand, kind, target, rep.angle_margin, rep.theta_margin)) continue;
            one_sided++;
            if (objective(nh, cand, alpha, unweighted) < fopt - 1e-12 * fmax(1, fopt)) lower1++;
        }
    }
    CHECK(one_sided > 0);
    CHECK_EQ_INT(lower1, 0);
    printf("  %d random feasible competitors and %d one-sided steps at active constraints, %d lower\n",
           tried, one_sided, lower + lower1);
    compare_methods(unweighted ? "sphere unweighted" : "sphere weighted", t, alpha, kind, target, &prm);

    free(alpha); free(ah); free(th); free(grad); free(cand);
    cm_tri_free(t);
}

typedef struct cancel_state { int calls, at; } cancel_state;

static int cancel_at(void *user, cm_stage stage, double fraction)
{
    cancel_state *c = user;
    CHECK_EQ_INT(stage, CM_STAGE_ANGLES);
    CHECK(fraction >= 0 && fraction < 1);
    return ++c->calls >= c->at;
}

static void test_errors(void)
{
    /* two triangles (a square): vertices 1 and 3 are ears (one corner);
     * vertex 4 has no corners, so its row is ignored */
    cm_tri *t = cm_tri_create(5, 2, 5, 2);
    int32_t tri[6] = {0, 1, 2, 0, 2, 3};
    memcpy(t->tri, tri, sizeof tri);
    cm_tri_build_twins(t, NULL);
    double p[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 5, 5, 5};
    set_lengths(t, p);
    double alpha[6], ah[6], th[6];
    cm_tri_corner_angles(t, alpha);
    uint8_t kind[5] = {CM_VROW_AT_MOST, CM_VROW_EQUAL, CM_VROW_AT_MOST, CM_VROW_AT_MOST, CM_VROW_EQUAL};
    double target[5] = {2 * M_PI, M_PI, 2 * M_PI, 2 * M_PI, 2 * M_PI};
    cm_angle_report rep;
    cm_error err;
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, NULL, NULL, ah, th, &rep, &err), CM_ERR_INFEASIBLE);
    CHECK_EQ_INT(err.index, 1);
    CHECK(strstr(err.message, "vertex 1") != NULL);
    printf("ear: %s\n", err.message);

    /* the square with natural boundary solves (a right angle per ear) */
    kind[1] = CM_VROW_AT_MOST;
    target[1] = 2 * M_PI;
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, NULL, NULL, ah, th, &rep, &err), CM_OK);
    check_feasible(t, ah, th, kind, target, &rep);
    /* the diagonal is cocircular (theta = 0): pushed to the theta margin */
    CHECK_EQ_INT(rep.active_delaunay, 1);
    CHECK_NEAR(rep.theta_min, rep.theta_margin, 1e-8);

    /* cancellation on the third progress call */
    double p2[3 * 64];
    cm_tri *g = planar_delaunay(8, 8, 0.3, p2);
    for (int32_t v = 0; v < g->nv; v++) p2[3 * v + 2] = 0.05 * (p2[3 * v] - 3.5) * (p2[3 * v + 1] - 3.5);
    set_lengths(g, p2);
    double *ga = malloc(3 * g->nf * sizeof *ga), *gh = malloc(3 * g->nf * sizeof *gh);
    double *gt = malloc(3 * g->nf * sizeof *gt);
    uint8_t gk[64];
    double gtar[64];
    cm_tri_corner_angles(g, ga);
    natural_rows(g, gk, gtar);
    /* a saddle: runs to completion; the active set needs > 1 iteration */
    CHECK_EQ_INT(cm_angles_solve(g, ga, gk, gtar, NULL, NULL, gh, gt, &rep, &err), CM_OK);
    check_feasible(g, gh, gt, gk, gtar, &rep);
    CHECK_EQ_INT(rep.method, CM_ANGLE_METHOD_ACTIVE_SET);
    CHECK(rep.iterations >= 2);
    int as_iterations = rep.iterations;
    printf("saddle: %d iterations, objective %.4g, active pos/del/bd %lld/%lld/%lld\n", rep.iterations,
           rep.objective, (long long)rep.active_positivity, (long long)rep.active_delaunay,
           (long long)rep.active_boundary);
    compare_methods("saddle", g, ga, gk, gtar, NULL);
    compare_methods("square", t, alpha, kind, target, NULL);

    /* one triangle without vertex rows: S is empty (no rows at all), the
     * face row alone; a corner below the margin is lifted to it */
    {
        cm_tri *one = cm_tri_create(3, 1, 3, 1);
        int32_t tri1[3] = {0, 1, 2};
        memcpy(one->tri, tri1, sizeof tri1);
        cm_tri_build_twins(one, NULL);
        double a1[3] = {M_PI - 0.0015, 0.001, 0.0005}, h1[3], t1[3];
        uint8_t k1[3] = {CM_VROW_NONE, CM_VROW_NONE, CM_VROW_NONE};
        double g1[3] = {0, 0, 0};
        CHECK_EQ_INT(cm_angles_solve(one, a1, k1, g1, NULL, NULL, h1, t1, &rep, &err), CM_OK);
        CHECK_EQ_INT(rep.method, CM_ANGLE_METHOD_ACTIVE_SET);
        CHECK_NEAR(h1[2], rep.angle_margin, 1e-15);
        CHECK_NEAR(h1[0] + h1[1] + h1[2], M_PI, 1e-15);
        CHECK(h1[1] >= rep.angle_margin - 1e-15);
        /* weighted: the deficit goes mostly to the large angle */
        CHECK(M_PI - 0.0015 - h1[0] > 10 * fabs(h1[1] - 0.001));
        printf("one triangle: %d iterations, angles %.6g %.6g %.6g\n", rep.iterations, h1[0], h1[1], h1[2]);
        cm_tri_free(one);
    }

    /* cancellation on the last progress call of the active set, and on the
     * third of the interior point */
    cancel_state cs = {0, as_iterations};
    cm_progress prog = {cancel_at, &cs};
    CHECK_EQ_INT(cm_angles_solve(g, ga, gk, gtar, NULL, &prog, gh, gt, &rep, &err), CM_ERR_CANCELED);
    CHECK_EQ_INT(cs.calls, as_iterations);
    cm_angle_params prm = {0};
    prm.force_method = CM_ANGLE_FORCE_INTERIOR_POINT;
    cs.calls = 0;
    cs.at = 3;
    CHECK_EQ_INT(cm_angles_solve(g, ga, gk, gtar, &prm, &prog, gh, gt, &rep, &err), CM_ERR_CANCELED);
    CHECK_EQ_INT(cs.calls, 3);
    prm.force_method = 0;

    /* hitting max_iterations before the tolerance: the active set stops at
     * the cap and falls back to the interior point, which has the same cap */
    prm.max_iterations = as_iterations - 1;
    CHECK_EQ_INT(cm_angles_solve(g, ga, gk, gtar, &prm, NULL, gh, gt, &rep, &err), CM_ERR_NOT_CONVERGED);
    CHECK_EQ_INT(rep.method, CM_ANGLE_METHOD_INTERIOR_POINT);
    CHECK_EQ_INT(rep.fallback, CM_ANGLE_FALLBACK_ITERATIONS);
    CHECK_EQ_INT(rep.active_set_iterations, as_iterations - 1);
    printf("  expected error: %s\n", err.message);
    prm.force_method = CM_ANGLE_FORCE_ACTIVE_SET;
    CHECK_EQ_INT(cm_angles_solve(g, ga, gk, gtar, &prm, NULL, gh, gt, &rep, &err), CM_ERR_NOT_CONVERGED);
    CHECK_EQ_INT(rep.method, CM_ANGLE_METHOD_ACTIVE_SET);
    CHECK_EQ_INT(rep.fallback, CM_ANGLE_FALLBACK_ITERATIONS);
    printf("  expected error: %s\n", err.message);
    /* with its own count the active set converges */
    prm.max_iterations = as_iterations;
    CHECK_EQ_INT(cm_angles_solve(g, ga, gk, gtar, &prm, NULL, gh, gt, &rep, &err), CM_OK);
    prm.force_method = 3;
    CHECK_EQ_INT(cm_angles_solve(g, ga, gk, gtar, &prm, NULL, gh, gt, &rep, &err), CM_ERR_BAD_OPTION);
    prm.force_method = 0;

    /* bad options */
    prm.max_iterations = 0;
    prm.angle_margin = -1;
    CHECK_EQ_INT(cm_angles_solve(g, ga, gk, gtar, &prm, NULL, gh, gt, &rep, &err), CM_ERR_BAD_OPTION);
    prm.angle_margin = 0;
    prm.tolerance = -1e-3;
    CHECK_EQ_INT(cm_angles_solve(g, ga, gk, gtar, &prm, NULL, gh, gt, &rep, &err), CM_ERR_BAD_OPTION);
    /* an EQUAL vertex row that no margin-respecting corners can meet */
    prm.tolerance = 0;
    gk[9] = CM_VROW_EQUAL;
    gtar[9] = 0.5e-3;
    CHECK_EQ_INT(cm_angles_solve(g, ga, gk, gtar, &prm, NULL, gh, gt, &rep, &err), CM_ERR_INFEASIBLE);
    CHECK_EQ_INT(err.index, 9);

    free(ga); free(gh); free(gt);
    cm_tri_free(g);
    cm_tri_free(t);
}

/* Counts the reports; cancels at call `at` (0: never) and counts any call
 * after that, which must not come. Fractions in [0, 1), never back. */
typedef struct tick_log { int calls, at, after_cancel, backwards; double last; } tick_log;

static int tick_count(void *user, cm_stage stage, double fraction)
{
    tick_log *l = user;
    CHECK_EQ_INT(stage, CM_STAGE_ANGLES);
    CHECK(fraction >= 0 && fraction < 1);
    if (l->at > 0 && l->calls >= l->at) { l->after_cancel++; return 1; }
    if (fraction < l->last) l->backwards++;
    l->last = fraction;
    return ++l->calls == l->at;
}

/* One method (force = CM_ANGLE_FORCE_*) on t: a run with a counting
 * callback gives the same bytes as one without (the reports change
 * nothing) and at least `per_iteration` reports per iteration plus two per
 * factorization; then a cancel at every report k = 1, 1 + stride, ..., n
 * (and the last, n) returns CM_ERR_CANCELED with exactly k calls (none after the request),
 * and a cancel at the 3rd report stops inside the first iteration. */
static void cancel_every_tick(const char *name, const cm_tri *t, const double *alpha, const uint8_t *kind,
                              const double *target, int force, int per_iteration, int stride)
{
    int32_t nh = 3 * t->nf;
    double *a0 = malloc(nh * sizeof *a0), *a1 = malloc(nh * sizeof *a1), *th = malloc(nh * sizeof *th);
    cm_angle_params prm = {0};
    prm.force_method = force;
    cm_angle_report r0, r1;
    cm_error err;
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, &prm, NULL, a0, th, &r0, &err), CM_OK);
    check_feasible(t, a0, th, kind, target, &r0);
    tick_log log = {0, 0, 0, 0, 0.0};
    cm_progress prog = {tick_count, &log};
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, &prm, &prog, a1, th, &r1, &err), CM_OK);
    CHECK(memcmp(a0, a1, nh * sizeof *a0) == 0);
    CHECK_EQ_INT(r1.iterations, r0.iterations);
    CHECK_EQ_INT(r1.factorizations, r0.factorizations);
    CHECK_EQ_INT(r1.reused_factorizations, r0.reused_factorizations);
    CHECK_EQ_INT(log.backwards, 0);
    int n = log.calls;
    CHECK(r0.iterations >= 2);
    CHECK(n >= per_iteration * r0.iterations + 2 * r0.factorizations);
    if (force == CM_ANGLE_FORCE_ACTIVE_SET) CHECK(r0.reused_factorizations >= 1); /* the low-rank update's reports too */
    printf("%s (%d faces): %d iterations, %d factorizations, %d by low-rank update, %d progress reports "
           "(%.1f per iteration)\n", name, (int)t->nf, r0.iterations, r0.factorizations,
           r0.reused_factorizations, n, (double)n / r0.iterations);

    int runs = 0, wrong_status = 0, wrong_count = 0, late = 0;
    for (int k = 1; k <= n; k = (k < n && k + stride > n) ? n : k + stride) { /* 1, 1 + stride, ..., n */
        tick_log c = {0, k, 0, 0, 0.0};
        cm_progress pc = {tick_count, &c};
        cm_status st = cm_angles_solve(t, alpha, kind, target, &prm, &pc, a1, th, &r1, &err);
        runs++;
        wrong_status += st != CM_ERR_CANCELED;
        wrong_count += c.calls != k;
        late += c.after_cancel;
        if (st != CM_ERR_CANCELED || c.calls != k || c.after_cancel)
            fprintf(stderr, "  %s: cancel at report %d: status %d, %d calls, %d after the cancel\n", name, k,
                    (int)st, c.calls, c.after_cancel);
    }
    CHECK_EQ_INT(wrong_status, 0);
    CHECK_EQ_INT(wrong_count, 0);
    CHECK_EQ_INT(late, 0);

    /* the 3rd report lies inside the first iteration (the 1st is its top) */
    tick_log c3 = {0, 3, 0, 0, 0.0};
    cm_progress p3 = {tick_count, &c3};
    CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, &prm, &p3, a1, th, &r1, &err), CM_ERR_CANCELED);
    CHECK_EQ_INT(c3.calls, 3);
    CHECK_EQ_INT(c3.after_cancel, 0);
    CHECK_EQ_INT(force == CM_ANGLE_FORCE_ACTIVE_SET ? r1.active_set_iterations : r1.iterations, 0);
    CHECK(strstr(err.message, "canceled") != NULL);
    printf("  %d cancel points tried, each stopped at once; at the 3rd: %s\n", runs, err.message);
    free(a0); free(a1); free(th);
}

/* Cancellation inside an iteration: on large meshes one iteration of
 * either method takes seconds (a factorization and several solves), so both
 * also report around each factorization and before each solve (the active
 * set also before a low-rank update). The reports are structural (the same
 * count per step whatever the size), so a small mesh shows them: a 24 x 24
 * grid on a sphere (1058 faces) where the active set solves its second
 * iteration by a low-rank update and the interior point takes ~10
 * iterations. */
static void test_cancel_inner(void)
{
    enum { N = 24 };
    static double p[3 * N * N];
    cm_tri *t = planar_delaunay(N, N, 0.3, p);
    for (int32_t v = 0; v < t->nv; v++) {
        double x = p[3 * v] - 0.5 * (N - 1), y = p[3 * v + 1] - 0.5 * (N - 1), R = 30.0;
        p[3 * v] = x; p[3 * v + 1] = y; p[3 * v + 2] = sqrt(R * R - x * x - y * y);
    }
    set_lengths(t, p);
    int32_t nh = 3 * t->nf;
    double *alpha = malloc(nh * sizeof *alpha);
    uint8_t *kind = malloc((size_t)t->nv);
    double *target = malloc((size_t)t->nv * sizeof *target);
    cm_tri_corner_angles(t, alpha);
    natural_rows(t, kind, target);
    /* active set: the top, a solve, and two per factorization */
    cancel_every_tick("active set", t, alpha, kind, target, CM_ANGLE_FORCE_ACTIVE_SET, 2, 1);
    /* interior point: the top, the predictor and corrector solves, two per
     * factorization; every 3rd report tried */
    cancel_every_tick("interior point", t, alpha, kind, target, CM_ANGLE_FORCE_INTERIOR_POINT, 3, 3);
    free(alpha); free(kind); free(target);
    cm_tri_free(t);
}

int main(void)
{
    test_planar();
    test_sphere(0);
    test_sphere(1);
    test_errors();
    test_cancel_inner();
    return cm_test_finish("angles");
}
