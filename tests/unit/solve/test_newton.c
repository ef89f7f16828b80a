/* test_newton.c - cm_newton_solve (core/solve/newton.c).
 *
 * The paper's identity (section 2.1): for a planar Delaunay triangulation
 * with theta read off its angles (Eq. 1), the minimizer of Eq. 8 is the
 * triangulation's own circumcircle pattern, so rho_t - rho_0 must equal
 * log R_t - log R_0 (R = circumradius). We build Delaunay triangulations
 * here by Lawson flips of a jittered grid, start from log R plus noise,
 * and compare. Then: near-cocircular quads (theta ~ 1e-5, where phase 1
 * matters; also run without phase 1 to show why), cancellation, the
 * iteration limit, and bad input. A 100 x 100 grid (29K interior edges)
 * runs the evaluations on two threads (test_two_threads).
 */
#include "newton.h"
#include "energy.h"
#include "circlemap_error.h"
#include "testlib.h"
#include <float.h>
#include <stdint.h>
#include <string.h>

static uint64_t rng_state = 0x2545f4914f6cdd1dull;
static double urand(void) /* uniform in [0, 1), splitmix64 */
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return (double)(z >> 11) * 0x1.0p-53;
}
static double urange(double a, double b) { return a + (b - a) * urand(); }

/* A planar triangulation with vertex positions. */
typedef struct {
    cm_tri *t;
    double *xy; /* 2 nv */
} planar;

static void planar_free(planar *p)
{
    cm_tri_free(p->t);
    free(p->xy);
    p->t = NULL;
    p->xy = NULL;
}

/* Angle at vertex tri[prev(h)], opposite halfedge h. */
static double corner(const planar *p, int32_t h)
{
    const int32_t *T = p->t->tri;
    int32_t a = T[h], b = T[cm_next(h)], c = T[cm_prev(h)];
    double ux = p->xy[2 * a] - p->xy[2 * c], uy = p->xy[2 * a + 1] - p->xy[2 * c + 1];
    double vx = p->xy[2 * b] - p->xy[2 * c], vy = p->xy[2 * b + 1] - p->xy[2 * c + 1];
    return atan2(fabs(ux * vy - uy * vx), ux * vx + uy * vy);
}

static double edge_len(const planar *p, int32_t a, int32_t b)
{
    return hypot(p->xy[2 * a] - p->xy[2 * b], p->xy[2 * a + 1] - p->xy[2 * b + 1]);
}

/* (n+1) x (n+1) grid on [0,1]^2, interior vertices jittered by jit * spacing
 * (boundary vertices slide along their side, corners stay), squares split
 * along the (0,0)-(1,1) diagonal, then Lawson flips until every interior
 * edge has alpha + alpha' <= pi. */
/* Flip the edge of halfedge h (twin g): faces (a, b, c) and (b, a, d)
 * become (a, d, c) and (d, b, c). Twins must be rebuilt after. */
static void flip_edge(planar *p, int32_t h, int32_t g)
{
    int32_t *T = p->t->tri, f1 = h / 3, f2 = g / 3;
    int32_t a = T[h], b = T[cm_next(h)], c = T[cm_prev(h)], d = T[cm_prev(g)];
    int32_t q1[3] = {a, d, c}, q2[3] = {d, b, c};
    memcpy(T + 3 * f1, q1, sizeof q1);
    memcpy(T + 3 * f2, q2, sizeof q2);
}

/* Twins and every halfedge's length from the positions; 0 on failure. */
static int finish_triangulation(planar *p, int32_t nf)
{
    cm_error err;
    if (cm_tri_build_twins(p->t, &err) != CM_OK) return 0;
    for (int32_t h = 0; h < 3 * nf; h++)
        p->t->len[h] = edge_len(p, p->t->tri[h], p->t->tri[cm_next(h)]);
    return 1;
}

/* Lawson flips in passes: every non-Delaunay edge whose two faces no flip
 * of this pass has touched, then the twins again. Much faster than one
 * flip per scan on large grids; the same triangulation for points in
 * general position, but other face numbers, so only the large test uses
 * it (the others keep their instances). */
static int flip_in_passes;

static int flip_passes(planar *p, int32_t nf)
{
    cm_error err;
    uint8_t *touched = malloc((size_t)nf);
    if (!touched) return 0;
    for (int pass = 0; pass < 1000; pass++) {
        if (cm_tri_build_twins(p->t, &err) != CM_OK) { free(touched); return 0; }
        memset(touched, 0, (size_t)nf);
        int flipped = 0;
        for (int32_t h = 0; h < 3 * nf; h++) {
            int32_t g = p->t->twin[h];
            if (g < h || touched[h / 3] || touched[g / 3]) continue;
            if (corner(p, h) + corner(p, g) - M_PI <= 0) continue;
            flip_edge(p, h, g);
            touched[h / 3] = touched[g / 3] = 1;
            flipped++;
        }
        if (!flipped) break;
    }
    free(touched);
    return finish_triangulation(p, nf);
}

static int make_delaunay(planar *p, int n, double jit)
{
    cm_error err;
    int nv = (n + 1) * (n + 1), nf = 2 * n * n;
    p->t = cm_tri_create(nv, nf, nv, nf);
    p->xy = malloc(2 * (size_t)nv * sizeof *p->xy);
    if (!p->t || !p->xy) return 0;
    double hs = 1.0 / n;
    for (int j = 0; j <= n; j++)
        for (int i = 0; i <= n; i++) {
            double x = i * hs, y = j * hs;
            int bx = i == 0 || i == n, by = j == 0 || j == n;
            if (!bx) x += jit * hs * urange(-1, 1);
            if (!by) y += jit * hs * urange(-1, 1);
            p->xy[2 * (j * (n + 1) + i)] = x;
            p->xy[2 * (j * (n + 1) + i) + 1] = y;
        }
    int32_t *T = p->t->tri;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1, f = 2 * (j * n + i);
            int32_t q[6] = {a, b, d, a, d, c};
            memcpy(T + 3 * f, q, sizeof q);
        }
    if (flip_in_passes) return flip_passes(p, nf);
    for (int flips = 0; flips < 100 * nf; flips++) {
        if (cm_tri_build_twins(p->t, &err) != CM_OK) return 0;
        int32_t hbad = -1;
        double worst = 0;
        for (int32_t h = 0; h < 3 * nf; h++) {
            int32_t g = p->t->twin[h];
            if (g < h) continue;
            double excess = corner(p, h) + corner(p, g) - M_PI;
            if (excess > worst) { worst = excess; hbad = h; }
        }
        if (hbad < 0) break;
        flip_edge(p, hbad, p->t->twin[hbad]);
    }
    return finish_triangulation(p, nf);
}

/* theta of Eq. 1 per halfedge; returns the smallest interior theta. */
static double delaunay_theta(const planar *p, double *theta)
{
    double tmin = INFINITY;
    for (int32_t h = 0; h < 3 * p->t->nf; h++) {
        int32_t g = p->t->twin[h];
        theta[h] = g < 0 ? M_PI - corner(p, h) : M_PI - corner(p, h) - corner(p, g);
        if (g >= 0) tmin = fmin(tmin, theta[h]);
    }
    return tmin;
}

static double log_circumradius(const planar *p, int32_t f)
{
    /* R = a / (2 sin alpha) with a the side opposite the corner alpha */
    int32_t h = 3 * f;
    double a = edge_len(p, p->t->tri[h], p->t->tri[h + 1]);
    return log(a / (2.0 * sin(corner(p, h))));
}

typedef struct { int calls, cancel_at; double last; int monotone; } prog_state;
static int prog_fn(void *user, cm_stage stage, double fraction)
{
    prog_state *s = user;
    if (stage != CM_STAGE_ENERGY || fraction < 0 || fraction > 1 || fraction < s->last)
        s->monotone = 0;
    s->calls++;
    s->last = fraction;
    return s->cancel_at > 0 && s->calls >= s->cancel_at;
}

/* Solve from log R + noise and compare with the exact pattern. Returns
 * the status. */
static cm_status solve_identity(const char *name, int n, double jit, double noise,
                                double merge_theta, double rho_tol, cm_newton_report *rep)
{
    planar p = {0, 0};
    CHECK(make_delaunay(&p, n, jit));
    if (!p.t) { planar_free(&p); return CM_ERR_NOMEM; }
    int32_t nf = p.t->nf;
    double *theta = malloc(3 * (size_t)nf * sizeof *theta);
    double *rho = malloc((size_t)nf * sizeof *rho), *lr = malloc((size_t)nf * sizeof *lr);
    double *g = malloc((size_t)nf * sizeof *g);
    cm_status s = CM_ERR_NOMEM;
    if (!theta || !rho || !lr || !g) goto done;
    double tmin = delaunay_theta(&p, theta);
    for (int32_t f = 0; f < nf; f++) {
        lr[f] = log_circumradius(&p, f);
        rho[f] = lr[f] + noise * urange(-1, 1);
    }
    double rho0_start = rho[0];
    cm_newton_params par = {0, 0, merge_theta, 0, NULL, NULL};
    prog_state ps = {0, 0, 0, 1};
    cm_progress prog = {prog_fn, &ps};
    cm_error err;
    cm_error_clear(&err);
    double t0 = cm_now();
    s = cm_newton_solve(p.t, theta, rho, &par, &prog, rep, &err);
    double secs = cm_now() - t0;
    double worst = 0;
    for (int32_t f = 0; f < nf; f++)
        worst = fmax(worst, fabs((rho[f] - rho[0]) - (lr[f] - lr[0])));
    printf("%s: %d faces, min theta %.3g, status %s, phase1 %d iterations (%lld merged faces), "
           "phase2 %d iterations, max|grad| %.3g, floor %.3g, max rho error %.3g, %.3f s%s%s\n",
           name, (int)nf, tmin, cm_status_name(s), rep->phase1_iterations,
           (long long)rep->merged_faces, rep->iterations, rep->gradient_norm, rep->floor, worst,
           secs, s ? ": " : "", s ? err.message : "");
    if (s == CM_OK) {
        CHECK_NEAR(rho[0], rho0_start, 0.0); /* the fixed variable */
        CHECK_LE(worst, rho_tol);
        CHECK_LE(rep->gradient_norm, fmax(1e-10, rep->floor));
        /* independent check of the gradient with energy.c, all but face 0 */
        cm_energy_gradient(p.t, theta, rho, g);
        double gm = 0;
        for (int32_t f = 1; f < nf; f++) gm = fmax(gm, fabs(g[f]));
        CHECK_NEAR(gm, rep->gradient_norm, 1e-12);
        /* face 0's derivative is the data's angle-sum defect, ~0 here */
        CHECK_LE(fabs(g[0]), 1e-9);
        double S = cm_energy_value(p.t, theta, rho);
        CHECK_NEAR(rep->energy, S, 1e-12 * (1.0 + fabs(S)));
        CHECK(ps.calls >= rep->iterations + rep->phase1_iterations);
        CHECK(ps.monotone);
    }
done:
    free(theta); free(rho); free(lr); free(g);
    planar_free(&p);
    return s;
}

static void test_identity(void)
{
    cm_newton_report rep;
    /* Jittered grids have some near-cocircular quads (theta ~ 1e-3): the
     * default (mixed phase) and the optional phase 1 must both get there. */
    CHECK_EQ_INT(solve_identity("delaunay 12x12 jitter 0.3, phase 1", 12, 0.3, 0.3, 5e-2, 1e-9, &rep),
                 CM_OK);
    CHECK(rep.iterations > 0);
    CHECK_EQ_INT(solve_identity("delaunay 12x12 jitter 0.3", 12, 0.3, 0.3, 0, 1e-9, &rep), CM_OK);
    CHECK_EQ_INT(rep.phase1_iterations, 0);
    CHECK_EQ_INT(rep.merged_faces, 0);
    CHECK_EQ_INT(solve_identity("delaunay 30x30 jitter 0.4", 30, 0.4, 0.3, 0, 1e-9, &rep), CM_OK);
    /* from the exact answer: nothing to do, and no phase 1 either (merging
     * would only move away from it) */
    CHECK_EQ_INT(solve_identity("delaunay 30x30 jitter 0.4, exact start", 30, 0.4, 0.0, 0, 1e-9, &rep),
                 CM_OK);
    CHECK_EQ_INT(rep.iterations, 0);
    CHECK_EQ_INT(rep.phase1_iterations, 0);
    CHECK_EQ_INT(rep.merged_faces, 0);
}

/* A grid jittered by 1e-5 of its spacing: every square is nearly
 * cocircular, so its diagonal gets theta ~ 1e-5. */
static void test_tiny_theta(void)
{
    cm_newton_report r1, r0;
    CHECK_EQ_INT(solve_identity("near-cocircular, phase 1", 16, 1e-5, 0.3, 5e-2, 1e-8, &r1), CM_OK);
    CHECK(r1.phase1_iterations > 0);
    CHECK(r1.merged_faces > 0);
    CHECK(r1.iterations < 40);
    /* the default, the mixed phase: no merging, and about as fast (plain
     * Newton alone took > 200 iterations here). Not "at least as fast" to
     * the iteration: the last step depends on the BLAS kernel's rounding
     * (measured 5 against phase 1's 2 + 2 on an AMD EPYC with AVX-512,
     * where the earlier machines had it no slower), so one more is allowed. */
    CHECK_EQ_INT(solve_identity("near-cocircular, mixed", 16, 1e-5, 0.3, 0, 1e-8, &r0), CM_OK);
    CHECK_EQ_INT(r0.phase1_iterations, 0);
    CHECK_EQ_INT(r0.merged_faces, 0);
    CHECK(r0.iterations <= r1.iterations + r1.phase1_iterations + 1);
}

/* Degenerate sizes: one triangle (nothing to solve) and a nearly
 * cocircular quad of two triangles, whose phase 1 merges everything into
 * the fixed variable (an empty system). */
static void test_small(void)
{
    cm_error err;
    cm_newton_report rep;
    double xy[8] = {0, 0, 1, 0, 0, 1, 1, 1 - 1e-6}; /* theta(diagonal) ~ 1e-6 */
    planar p = {cm_tri_create(4, 2, 4, 2), xy};
    CHECK(p.t != NULL);
    if (!p.t) return;
    int32_t q[6] = {0, 1, 3, 0, 3, 2};
    memcpy(p.t->tri, q, sizeof q);
    CHECK_EQ_INT(cm_tri_build_twins(p.t, &err), CM_OK);
    double theta[6], rho[2], lr[2];
    double tmin = delaunay_theta(&p, theta);
    CHECK(tmin > 0 && tmin < 1e-5);
    for (int f = 0; f < 2; f++) { lr[f] = log_circumradius(&p, f); rho[f] = lr[f] + 0.2 * (f + 1); }
    cm_newton_params merge = {0, 0, 5e-2, 0, NULL, NULL};
    CHECK_EQ_INT(cm_newton_solve(p.t, theta, rho, &merge, NULL, &rep, &err), CM_OK);
    CHECK_EQ_INT(rep.merged_faces, 2);
    CHECK_EQ_INT(rep.phase1_iterations, 0);
    CHECK_NEAR(rho[1] - rho[0], lr[1] - lr[0], 1e-9);
    printf("cocircular quad: theta %.3g, phase2 %d iterations, max|grad| %.3g (floor %.3g)\n",
           tmin, rep.iterations, rep.gradient_norm, rep.floor);
    cm_tri_free(p.t);

    cm_tri *t = cm_tri_create(3, 1, 3, 1);
    CHECK(t != NULL);
    if (!t) return;
    int32_t q1[3] = {0, 1, 2};
    memcpy(t->tri, q1, sizeof q1);
    CHECK_EQ_INT(cm_tri_build_twins(t, &err), CM_OK);
    /* boundary thetas pi - alpha for corners of 90, 60 and 30 degrees */
    double th1[3] = {M_PI / 2, 2 * M_PI / 3, 5 * M_PI / 6}, r1[1] = {0.25};
    CHECK_EQ_INT(cm_newton_solve(t, th1, r1, NULL, NULL, &rep, &err), CM_OK);
    CHECK_EQ_INT(rep.iterations, 0);
    CHECK_NEAR(r1[0], 0.25, 0.0);
    cm_tri_free(t);
}

/* The sine-law start (start_angles): given the planar triangulation's own
 * angles, which satisfy the sine conditions, the weighted least-squares
 * fit of rho is the exact pattern whatever rho held (only rho[0] is kept),
 * so the solve converges at once; the fit's factor is reused by the first
 * iteration (factorizations <= iterations, at most one). */
static void test_sine_start(void)
{
    planar p = {0, 0};
    CHECK(make_delaunay(&p, 12, 0.3));
    if (!p.t) { planar_free(&p); return; }
    int32_t nf = p.t->nf;
    double *theta = malloc(3 * (size_t)nf * sizeof *theta), *ang = malloc(3 * (size_t)nf * sizeof *ang);
    double *rho = malloc((size_t)nf * sizeof *rho), *lr = malloc((size_t)nf * sizeof *lr);
    if (!theta || !ang || !rho || !lr) goto done;
    delaunay_theta(&p, theta);
    for (int32_t h = 0; h < 3 * nf; h++) ang[h] = corner(&p, h);
    for (int32_t f = 0; f < nf; f++) {
        lr[f] = log_circumradius(&p, f);
        rho[f] = lr[f] + 0.5 * urange(-1, 1); /* far off: the fit ignores it */
    }
    double rho0 = rho[0];
    cm_newton_params par = {0, 0, 0, 0, ang, NULL};
    cm_newton_report rep;
    cm_error err;
    CHECK_EQ_INT(cm_newton_solve(p.t, theta, rho, &par, NULL, &rep, &err), CM_OK);
    double worst = 0;
    for (int32_t f = 0; f < nf; f++) worst = fmax(worst, fabs((rho[f] - rho[0]) - (lr[f] - lr[0])));
    CHECK_NEAR(rho[0], rho0, 0.0);
    CHECK_LE(worst, 1e-10);
    CHECK_LE(rep.iterations, 1);
    CHECK(rep.factorizations >= 1 && rep.factorizations <= 1 + rep.iterations);
    CHECK_LE(rep.factorizations, 1);
    printf("sine start: %d faces from rho off by 0.5: %d iterations, %d factorizations, max rho error %.2e\n",
           (int)nf, rep.iterations, rep.factorizations, worst);
done:
    free(theta); free(ang); free(rho); free(lr);
    planar_free(&p);
}

/* cm_newton_prepare (the Hessian's analysis done ahead, in the pipeline on
 * another thread): a solve given it returns the same bits as one without,
 * and a prepared matrix of another triangulation is not used (the solve
 * analyses its own; bits again the same). Both paths free what they are
 * given (the sanitizer build checks for leaks). */
static void test_prepared(void)
{
    planar p = {0, 0}, other = {0, 0};
    CHECK(make_delaunay(&p, 10, 0.3) && make_delaunay(&other, 7, 0.3));
    if (!p.t || !other.t) { planar_free(&p); planar_free(&other); return; }
    int32_t nf = p.t->nf;
    double *theta = malloc(3 * (size_t)nf * sizeof *theta);
    double *r0 = malloc((size_t)nf * sizeof *r0), *r1 = malloc((size_t)nf * sizeof *r1),
           *r2 = malloc((size_t)nf * sizeof *r2);
    if (theta && r0 && r1 && r2) {
        delaunay_theta(&p, theta);
        for (int32_t f = 0; f < nf; f++) r0[f] = r1[f] = r2[f] = log_circumradius(&p, f) + 0.3 * urange(-1, 1);
        cm_error err;
        cm_newton_report rep;
        CHECK_EQ_INT(cm_newton_solve(p.t, theta, r0, NULL, NULL, &rep, &err), CM_OK);
        cm_newton_params par;
        memset(&par, 0, sizeof par);
        CHECK_EQ_INT(cm_newton_prepare(p.t, &par.prepared, &err), CM_OK);
        CHECK(par.prepared != NULL);
        CHECK_EQ_INT(cm_newton_solve(p.t, theta, r1, &par, NULL, &rep, &err), CM_OK);
        CHECK(memcmp(r0, r1, (size_t)nf * sizeof *r0) == 0);
        CHECK_EQ_INT(cm_newton_prepare(other.t, &par.prepared, &err), CM_OK); /* wrong pattern */
        CHECK_EQ_INT(cm_newton_solve(p.t, theta, r2, &par, NULL, &rep, &err), CM_OK);
        CHECK(memcmp(r0, r2, (size_t)nf * sizeof *r0) == 0);
    }
    free(theta); free(r0); free(r1); free(r2);
    planar_free(&p);
    planar_free(&other);
}

static void test_cancel_and_limits(void)
{
    planar p = {0, 0};
    CHECK(make_delaunay(&p, 8, 0.3));
    if (!p.t) { planar_free(&p); return; }
    int32_t nf = p.t->nf;
    double *theta = malloc(3 * (size_t)nf * sizeof *theta);
    double *rho = malloc((size_t)nf * sizeof *rho), *keep = malloc((size_t)nf * sizeof *keep);
    if (!theta || !rho || !keep) goto done;
    delaunay_theta(&p, theta);
    for (int32_t f = 0; f < nf; f++) keep[f] = rho[f] = log_circumradius(&p, f) + 0.3 * urange(-1, 1);
    cm_newton_report rep;
    cm_error err;

    /* cancellation on the second report: CANCELED, rho untouched */
    prog_state ps = {0, 2, 0, 1};
    cm_progress prog = {prog_fn, &ps};
    cm_status s = cm_newton_solve(p.t, theta, rho, NULL, &prog, &rep, &err);
    CHECK_EQ_INT(s, CM_ERR_CANCELED);
    CHECK_EQ_INT(err.status, CM_ERR_CANCELED);
    CHECK_EQ_INT(ps.calls, 2);
    CHECK(memcmp(rho, keep, (size_t)nf * sizeof *rho) == 0);

    /* one iteration is not enough from a 0.3 perturbation */
    cm_newton_params one = {1, 0, 0, 0, NULL, NULL};
    s = cm_newton_solve(p.t, theta, rho, &one, NULL, &rep, &err);
    CHECK_EQ_INT(s, CM_ERR_NOT_CONVERGED);
    CHECK(rep.gradient_norm > 1e-10);
    CHECK_EQ_INT(rep.iterations, 1);

    /* bad options and bad theta are refused, naming the first halfedge */
    cm_newton_params bad = {-1, 0, 0, 0, NULL, NULL};
    CHECK_EQ_INT(cm_newton_solve(p.t, theta, rho, &bad, NULL, &rep, &err), CM_ERR_BAD_OPTION);
    double save = theta[7];
    theta[7] = 0.0;
    CHECK_EQ_INT(cm_newton_solve(p.t, theta, rho, NULL, NULL, &rep, &err), CM_ERR_INTERNAL);
    CHECK_EQ_INT(err.index, 7);
    theta[7] = save;

    /* no report, no progress, no err: still works */
    memcpy(rho, keep, (size_t)nf * sizeof *rho);
    CHECK_EQ_INT(cm_newton_solve(p.t, theta, rho, NULL, NULL, NULL, NULL), CM_OK);
done:
    free(theta); free(rho); free(keep);
    planar_free(&p);
}

/* Above newton.c's PARALLEL_EDGES (16384 interior edges): the energy,
 * gradient and mixed evaluations run in two halves on two threads; the
 * identity, the final gradient against energy.c's serial one and the
 * energy against cm_energy_value are checked inside solve_identity. */
static void test_two_threads(void)
{
    cm_newton_report rep;
    flip_in_passes = 1;
    CHECK_EQ_INT(solve_identity("delaunay 100x100 jitter 0.4, two-thread evaluations", 100, 0.4, 0.3, 0,
                                1e-9, &rep), CM_OK);
    CHECK(rep.iterations > 0);
    flip_in_passes = 0;
}

int main(void)
{
    test_identity();
    test_tiny_theta();
    test_small();
    test_sine_start();
    test_prepared();
    test_cancel_and_limits();
    test_two_threads(); /* last: the others keep their random instances */
    return cm_test_finish("test_newton");
}
