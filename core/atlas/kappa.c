/* kappa.c - boundary curvatures that make a disk map an embedding: the
 * natural map's kappa projected onto the paper's condition (every run of
 * consecutive boundary vertices turns by >= -pi, the total is 2 pi), and
 * the curvature-boundary re-solve.
 *
 * Why a projection: the natural boundary is the least distorting one, so
 * the fix should move its turning angles as little as possible; the
 * feasible set is a polyhedron, the nearest point is a QP with identity
 * Hessian. Why Goldfarb-Idnani's dual method: it starts from the
 * unconstrained optimum (the natural kappa shifted to sum 2 pi) and adds
 * only the violated runs, of which a chart has few (the inner side of a
 * spiral), so the active set stays small; every step keeps the dual
 * feasible and the active runs tight, and it handles a new constraint that
 * is linearly dependent on the active ones (the union of two adjacent
 * active runs is such a run) by dropping one, which a plain Lawson-Hanson
 * step on the singular Gram matrix would not. The O(n^2) runs are never
 * listed: the most violated one is the minimum of S_j - S_i (or of the
 * wrapping 2 pi - (S_j - S_i)) over prefix sums, one O(n) scan.
 */
#include "kappa.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A run: start, len consecutive entries (cyclic), 1 <= len <= n - 1; the
 * total's row is len = n. */
typedef struct run { int32_t start, len; } run;

/* Scan for the smallest proper-run sum of x (prefix sums; see kappa.h). */
static double min_run_scan(const double *x, int32_t n, run *arg, double *total)
{
    double S = 0, T;
    /* pass 1: total */
    for (int32_t i = 0; i < n; i++) S += x[i];
    T = S;
    *total = T;
    if (n < 2) { if (arg) { arg->start = 0; arg->len = 0; } return INFINITY; }
    /* max_all / min_all: over S_0..S_{j-1}; max_1 / min_1: over S_1..S_{j-1}
     * (for j = n, where i = 0 would give the whole loop or the empty run). */
    double best = INFINITY;
    run br = {0, 1};
    double Sj = 0;
    double max_all = 0, min_all = 0, max_1 = -INFINITY, min_1 = INFINITY;
    int32_t imax_all = 0, imin_all = 0, imax_1 = -1, imin_1 = -1;
    for (int32_t j = 1; j <= n; j++) {
        double Sprev = Sj;
        Sj = Sprev + x[j - 1];
        if (j - 1 >= 1) {
            if (Sprev > max_1) { max_1 = Sprev; imax_1 = j - 1; }
            if (Sprev < min_1) { min_1 = Sprev; imin_1 = j - 1; }
        }
        double mx = j < n ? max_all : max_1, mn = j < n ? min_all : min_1;
        int32_t imx = j < n ? imax_all : imax_1, imn = j < n ? imin_all : imin_1;
        if (imx >= 0) {
            double v = Sj - mx; /* run [imx, j) */
            if (v < best) { best = v; br.start = imx; br.len = j - imx; }
        }
        if (imn >= 0) {
            double v = T - (Sj - mn); /* run [j, n) + [0, imn) */
            if (v < best) { best = v; br.start = j % n; br.len = n - (j - imn); }
        }
        if (Sj > max_all) { max_all = Sj; imax_all = j; }
        if (Sj < min_all) { min_all = Sj; imin_all = j; }
    }
    if (arg) *arg = br;
    return best;
}

/* cm_kappa_violation against runs >= run_min instead of -pi. */
static double violation_at(const double *kappa, int32_t n, double run_min, double *min_run)
{
    if (!kappa || n < 1) return NAN;
    for (int32_t i = 0; i < n; i++)
        if (!isfinite(kappa[i])) return NAN;
    double T;
    double m = min_run_scan(kappa, n, NULL, &T);
    if (min_run) *min_run = m;
    double v = fabs(T - 2 * M_PI);
    if (run_min - m > v) v = run_min - m;
    return v;
}

double cm_kappa_violation(const double *kappa, int32_t n, double *min_run)
{
    return violation_at(kappa, n, -M_PI, min_run);
}

/* Overlap length of two runs on Z_n. */
static double overlap(run a, run b, int32_t n)
{
    if (a.len >= n) return b.len;
    if (b.len >= n) return a.len;
    int64_t s1 = a.start, e1 = (int64_t)a.start + a.len, ov = 0;
    for (int t = -1; t <= 1; t++) {
        int64_t s2 = (int64_t)b.start + (int64_t)t * n, e2 = s2 + b.len;
        int64_t lo = s1 > s2 ? s1 : s2, hi = e1 < e2 ? e1 : e2;
        if (hi > lo) ov += hi - lo;
    }
    return (double)ov;
}

static double run_sum(const double *x, int32_t n, run r)
{
    double s = 0;
    for (int32_t k = 0; k < r.len; k++) {
        int32_t i = r.start + k;
        if (i >= n) i -= n;
        s += x[i];
    }
    return s;
}

/* y += sum_q c[q] * indicator(act[q]) via a difference array d[n + 1]. */
static void add_runs(double *y, int32_t n, const run *act, const double *c, int32_t m, double *d)
{
    memset(d, 0, ((size_t)n + 1) * sizeof *d);
    for (int32_t q = 0; q < m; q++) {
        run r = act[q];
        if (r.len >= n) { d[0] += c[q]; d[n] -= c[q]; continue; }
        int32_t e = r.start + r.len;
        if (e <= n) { d[r.start] += c[q]; d[e] -= c[q]; }
        else { d[r.start] += c[q]; d[n] -= c[q]; d[0] += c[q]; d[e - n] -= c[q]; }
    }
    double acc = 0;
    for (int32_t i = 0; i < n; i++) { acc += d[i]; y[i] += acc; }
}

/* Solve G x = rhs with G the Gram matrix of act[0..m-1] (dense Cholesky,
 * L in Lw[m*m]). Returns 0 when G is numerically singular. */
static int gram_solve(const run *act, int32_t m, int32_t n, double *Lw, const double *rhs, double *x)
{
    for (int32_t i = 0; i < m; i++)
        for (int32_t j = 0; j <= i; j++) {
            double s = overlap(act[i], act[j], n);
            for (int32_t k = 0; k < j; k++) s -= Lw[i * m + k] * Lw[j * m + k];
            if (i == j) {
                if (!(s > 1e-9 * overlap(act[i], act[i], n))) return 0;
                Lw[i * m + i] = sqrt(s);
            } else {
                Lw[i * m + j] = s / Lw[j * m + j];
            }
        }
    for (int32_t i = 0; i < m; i++) {
        double s = rhs[i];
        for (int32_t k = 0; k < i; k++) s -= Lw[i * m + k] * x[k];
        x[i] = s / Lw[i * m + i];
    }
    for (int32_t i = m - 1; i >= 0; i--) {
        double s = x[i];
        for (int32_t k = i + 1; k < m; k++) s -= Lw[k * m + i] * x[k];
        x[i] = s / Lw[i * m + i];
    }
    return 1;
}

static double bound_of(run r, int32_t n, double run_min) { return r.len >= n ? 2 * M_PI : run_min; }

cm_status cm_kappa_project(const double *kappa0, int32_t n, double *kappa,
                           cm_kappa_report *rep, cm_error *err)
{
    return cm_kappa_project_min(kappa0, n, -M_PI, kappa, rep, err);
}

cm_status cm_kappa_project_min(const double *kappa0, int32_t n, double run_min, double *kappa,
                               cm_kappa_report *rep, cm_error *err)
{
    cm_kappa_report r0;
    memset(&r0, 0, sizeof r0);
    if (rep) *rep = r0;
    if (!kappa0 || !kappa || n < 1)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "kappa projection: %s",
                       n < 1 ? "needs at least one boundary vertex" : "NULL array");
    double scale = 1;
    for (int32_t i = 0; i < n; i++) {
        if (!isfinite(kappa0[i]))
            return cm_fail(err, CM_ERR_NONFINITE, 0, i, "kappa projection: entry %d is not finite", (int)i);
        if (fabs(kappa0[i]) > scale) scale = fabs(kappa0[i]);
    }
    double tol = CM_KAPPA_TOL * scale;
    r0.violation_before = violation_at(kappa0, n, run_min, &r0.min_run_before);
    if (r0.violation_before <= tol) {
        if (kappa != kappa0) memcpy(kappa, kappa0, (size_t)n * sizeof *kappa);
        r0.violation_after = r0.violation_before;
        r0.min_run_after = r0.min_run_before;
        if (rep) *rep = r0;
        return CM_OK;
    }
    r0.changed = 1;
    cm_status st = CM_OK;
    int32_t cap = 64, m = 1;
    run *act = malloc((size_t)cap * sizeof *act);
    double *u = malloc((size_t)cap * sizeof *u), *v = malloc((size_t)cap * sizeof *v);
    double *rr = malloc((size_t)cap * sizeof *rr), *L = malloc((size_t)cap * cap * sizeof *L);
    double *k = malloc((size_t)n * sizeof *k), *z = malloc((size_t)n * sizeof *z);
    double *d = malloc(((size_t)n + 1) * sizeof *d);
    if (!act || !u || !v || !rr || !L || !k || !z || !d) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
        goto done;
    }
    /* Start: the projection onto the total alone. */
    double s0 = 0;
    for (int32_t i = 0; i < n; i++) s0 += kappa0[i];
    act[0].start = 0; act[0].len = n;
    u[0] = (2 * M_PI - s0) / n;
    for (int32_t i = 0; i < n; i++) k[i] = kappa0[i] + u[0];
    int32_t steps = 0, limit = 20 * n + 100;
    for (;;) {
        double T;
        run p;
        double mr = min_run_scan(k, n, &p, &T);
        if (!(run_min - mr > 0.1 * tol)) break;
        int known = 0;
        for (int32_t q = 1; q < m; q++)
            if (act[q].start == p.start && act[q].len == p.len) known = 1;
        if (known) break; /* rounding: the tight run reads as violated */
        double up = 0;
        for (;;) {
            if (++steps > limit) {
                st = cm_fail(err, CM_ERR_NOT_CONVERGED, 0, -1,
                             "kappa projection: %d steps without reaching feasibility (%d boundary vertices, %d active runs)",
                             (int)limit, (int)n, (int)(m - 1));
                goto done;
            }
            for (int32_t q = 0; q < m; q++) v[q] = overlap(act[q], p, n);
            if (!gram_solve(act, m, n, L, v, rr)) {
                st = cm_fail(err, CM_ERR_INTERNAL, 0, -1, "kappa projection: active runs became dependent (%d active)", (int)(m - 1));
                goto done;
            }
            /* z = a_p - N r: the part of the new normal the active rows do not fix */
            for (int32_t i = 0; i < n; i++) z[i] = 0;
            {
                run one = p;
                double c1 = 1;
                add_runs(z, n, &one, &c1, 1, d);
                for (int32_t q = 0; q < m; q++) v[q] = -rr[q];
                add_runs(z, n, act, v, m, d);
            }
            double zz = run_sum(z, n, p);
            double slack = run_sum(k, n, p) - run_min; /* < 0: violated */
            double t2 = zz > 1e-9 * p.len ? -slack / zz : INFINITY;
            double t1 = INFINITY;
            int32_t jq = -1;
            for (int32_t q = 1; q < m; q++)
                if (rr[q] > 1e-12) {
                    double t = fmax(0.0, u[q]) / rr[q];
                    if (t < t1) { t1 = t; jq = q; }
                }
            if (t2 == INFINITY && t1 == INFINITY) {
                st = cm_fail(err, CM_ERR_INTERNAL, 0, -1, "kappa projection: no step (the run set cannot be infeasible)");
                goto done;
            }
            double t = t2 <= t1 ? t2 : t1;
            if (t2 != INFINITY)
                for (int32_t i = 0; i < n; i++) k[i] += t * z[i];
            for (int32_t q = 0; q < m; q++) u[q] -= t * rr[q];
            up += t;
            if (t2 <= t1) {
                if (m == cap) {
                    int32_t nc = 2 * cap;
                    run *na = realloc(act, (size_t)nc * sizeof *na);
                    if (na) act = na;
                    double *nu = realloc(u, (size_t)nc * sizeof *nu);
                    if (nu) u = nu;
                    double *nv = realloc(v, (size_t)nc * sizeof *nv);
                    if (nv) v = nv;
                    double *nr = realloc(rr, (size_t)nc * sizeof *nr);
                    if (nr) rr = nr;
                    double *nl = realloc(L, (size_t)nc * nc * sizeof *nl);
                    if (nl) L = nl;
                    if (!na || !nu || !nv || !nr || !nl) { st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory"); goto done; }
                    cap = nc;
                }
                act[m] = p;
                u[m] = up;
                m++;
                /* Recompute the point from the active set so that rounding does
                 * not accumulate over the steps: k = k0 + N u, N^T k = b. */
                for (int32_t q = 0; q < m; q++) v[q] = bound_of(act[q], n, run_min) - run_sum(kappa0, n, act[q]);
                if (!gram_solve(act, m, n, L, v, rr)) {
                    st = cm_fail(err, CM_ERR_INTERNAL, 0, -1, "kappa projection: active runs became dependent (%d active)", (int)(m - 1));
                    goto done;
                }
                memcpy(u, rr, (size_t)m * sizeof *u);
                memcpy(k, kappa0, (size_t)n * sizeof *k);
                add_runs(k, n, act, u, m, d);
                break;
            }
            /* partial step: the run jq's multiplier reached 0, it leaves */
            memmove(act + jq, act + jq + 1, (size_t)(m - jq - 1) * sizeof *act);
            memmove(u + jq, u + jq + 1, (size_t)(m - jq - 1) * sizeof *u);
            m--;
        }
    }
    memcpy(kappa, k, (size_t)n * sizeof *kappa);
    r0.iterations = steps;
    r0.active = m - 1;
    r0.violation_after = violation_at(kappa, n, run_min, &r0.min_run_after);
    {
        double s = 0;
        for (int32_t i = 0; i < n; i++) s += (kappa[i] - kappa0[i]) * (kappa[i] - kappa0[i]);
        r0.distance = sqrt(s);
    }
    if (!(r0.violation_after <= tol))
        st = cm_fail(err, CM_ERR_NOT_CONVERGED, 0, -1,
                     "kappa projection: violation %.3g left after %d steps (tolerance %.3g)",
                     r0.violation_after, (int)steps, tol);
done:
    free(act); free(u); free(v); free(rr); free(L); free(k); free(z); free(d);
    if (rep) *rep = r0;
    return st;
}

cm_status cm_kappa_of_map(const double *uv, int32_t nv, const int32_t *tri, int32_t nf,
                          const int32_t *loop, int32_t n, double *kappa, cm_error *err)
{
    if (!uv || !tri || !loop || !kappa || n < 1 || nv < 1 || nf < 1)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "kappa of map: NULL array or empty input");
    int32_t *pos = malloc((size_t)nv * sizeof *pos);
    if (!pos) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    for (int32_t v = 0; v < nv; v++) pos[v] = -1;
    cm_status st = CM_OK;
    for (int32_t i = 0; i < n; i++) {
        int32_t v = loop[i];
        if (v < 0 || v >= nv) { st = cm_fail(err, CM_ERR_INDEX_RANGE, 0, i, "kappa of map: loop entry %d is vertex %d, outside 0..%d", (int)i, (int)v, (int)nv - 1); goto done; }
        if (pos[v] >= 0) { st = cm_fail(err, CM_ERR_BAD_OPTION, 0, i, "kappa of map: vertex %d appears twice in the loop (entries %d and %d)", (int)v, (int)pos[v], (int)i); goto done; }
        if (!isfinite(uv[2 * (size_t)v]) || !isfinite(uv[2 * (size_t)v + 1])) { st = cm_fail(err, CM_ERR_NONFINITE, 0, v, "kappa of map: UV of vertex %d is not finite", (int)v); goto done; }
        pos[v] = i;
        kappa[i] = M_PI;
    }
    for (int32_t f = 0; f < nf; f++) {
        const int32_t *t = tri + 3 * (size_t)f;
        for (int c = 0; c < 3; c++)
            if (t[c] < 0 || t[c] >= nv) { st = cm_fail(err, CM_ERR_INDEX_RANGE, 0, f, "kappa of map: face %d refers to vertex %d, outside 0..%d", (int)f, (int)t[c], (int)nv - 1); goto done; }
        for (int c = 0; c < 3; c++) {
            int32_t a = t[c];
            if (pos[a] < 0) continue;
            const double *A = uv + 2 * (size_t)a, *B = uv + 2 * (size_t)t[(c + 1) % 3], *C = uv + 2 * (size_t)t[(c + 2) % 3];
            if (!isfinite(B[0]) || !isfinite(B[1]) || !isfinite(C[0]) || !isfinite(C[1])) { st = cm_fail(err, CM_ERR_NONFINITE, 0, f, "kappa of map: face %d has a non-finite UV", (int)f); goto done; }
            double ux = B[0] - A[0], uy = B[1] - A[1], wx = C[0] - A[0], wy = C[1] - A[1];
            kappa[pos[a]] -= atan2(ux * wy - uy * wx, ux * wx + uy * wy);
        }
    }
done:
    free(pos);
    return st;
}

cm_status cm_kappa_resolve(const cm_mesh *mesh, const cm_options *base, const int32_t *loop,
                           const double *kappa, int32_t n, int allow_splits,
                           cm_result **out, cm_error *err)
{
    if (out) *out = NULL;
    if (!mesh || !loop || !kappa || !out || n < 1)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "kappa re-solve: NULL argument or empty loop");
    cm_corner *c = calloc((size_t)n, sizeof *c);
    if (!c) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    for (int32_t i = 0; i < n; i++) {
        c[i].vertex.by_point = 0;
        c[i].vertex.index = loop[i];
        c[i].value = kappa[i];
    }
    cm_options o;
    if (base) o = *base;
    else memset(&o, 0, sizeof o);
    o.boundary = CM_BOUNDARY_CURVATURE;
    o.corners = c;
    o.corner_count = (size_t)n;
    cm_result *r = NULL;
    cm_status st = cm_parameterize(mesh, &o, &r, err);
    free(c);
    if (st != CM_OK) return st;
    const cm_stats *s = cm_result_stats(r);
    if (!allow_splits && s->edges_split > 0) {
        int64_t ns = s->edges_split;
        cm_result_free(r);
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1,
                       "kappa re-solve: the curvature boundary split %lld edge(s) that cut off a straight "
                       "run, so the map has %zu + %lld vertices instead of the input's %zu; refused "
                       "(allow_splits 0)", (long long)ns, cm_mesh_vertex_count(mesh), (long long)ns,
                       cm_mesh_vertex_count(mesh));
    }
    *out = r;
    return CM_OK;
}

cm_status cm_kappa_embed(const cm_mesh *mesh, const cm_options *base, const cm_result *natural,
                         cm_result **out, cm_kappa_report *rep, cm_error *err)
{
    if (out) *out = NULL;
    if (rep) memset(rep, 0, sizeof *rep);
    if (!mesh || !natural || !out)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "kappa embed: NULL argument");
    size_t nv = cm_result_vertex_count(natural), nf = cm_result_triangle_count(natural), nb = 0;
    if (nv != cm_mesh_vertex_count(mesh))
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1,
                       "kappa embed: the natural map has %zu vertices, the mesh %zu (edge splits): "
                       "its boundary does not name the mesh's vertices", nv, cm_mesh_vertex_count(mesh));
    const int32_t *loop = cm_result_boundary_loop(natural, &nb);
    if (!loop || nb < 1 || nv > INT32_MAX || nf > INT32_MAX)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "kappa embed: the natural map has no boundary loop");
    double *k0 = malloc(nb * sizeof *k0), *k = malloc(nb * sizeof *k);
    cm_status st = CM_OK;
    if (!k0 || !k) { st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory"); goto done; }
    if ((st = cm_kappa_of_map(cm_result_uv(natural), (int32_t)nv, cm_result_triangles(natural), (int32_t)nf,
                              loop, (int32_t)nb, k0, err)) != CM_OK) goto done;
    cm_kappa_report r;
    if ((st = cm_kappa_project_min(k0, (int32_t)nb, -M_PI + CM_KAPPA_CLEARANCE, k, &r, err)) != CM_OK) goto done;
    if (rep) *rep = r;
    if (r.changed) st = cm_kappa_resolve(mesh, base, loop, k, (int32_t)nb, 0, out, err);
done:
    free(k0);
    free(k);
    return st;
}
