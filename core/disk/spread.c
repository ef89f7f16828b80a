/* spread.c - the last resort for crowded prescribed-boundary maps (spread.h). */
#include "spread.h"
#include "distortion.h"
#include "circlemap_error.h"
#include "harmonic.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Cotangents below this count as this in the positive weights: 0.01 is an
 * angle of 89.4 degrees, so acute corners keep their cotan weight and only
 * the obtuse ones (the non-Delaunay edges) change. */
#define POSITIVE_COT_FLOOR 0.01

static const double LAMBDAS[] = {1e-3, 1e-2, 0.03, 0.1, 0.3, 1.0};
#define N_LAMBDAS (sizeof LAMBDAS / sizeof LAMBDAS[0])

/* The interior's weights, in this order: cotan, floored cotan, and floored
 * with the edges from each pocket vertex (find_pockets) to the boundary
 * scaled by POCKET_SCALES[w - FIRST_POCKET]. */
static const double POCKET_SCALES[] = {0.1, 1e-2, 1e-3, 1e-4};
#define FIRST_POCKET 2

/* The second pass of cm_spread_boundary runs when the first one's best map
 * has a face with QC above this (stretched 1000:1; unusable as texture
 * coordinates) or none is valid. Measured (QC mean / max of the first
 * pass): alligator's disk 10.6 / 79 and a 60 x 3 strip's 13.4 / 24 stay,
 * a planar comb's rectangle (9 fingers x 14) 144 / 3716 goes on to
 * 30.6 / 323. */
#define ESCALATE_QC_MAX 1e3
#define N_WEIGHTS (FIRST_POCKET + sizeof POCKET_SCALES / sizeof POCKET_SCALES[0])

/* The sides of the loop: side s runs from loop position start[s] (a
 * corner) over len[s] edges to the next corner (the whole loop when there
 * is one corner). Returns the number of sides. */
static int32_t find_sides(const int32_t *loop, int32_t n, const uint8_t *corner, int32_t *start,
                          int32_t *len)
{
    int32_t ns = 0;
    for (int32_t k = 0; k < n; k++)
        if (corner[loop[k]]) start[ns++] = k;
    for (int32_t s = 0; s < ns; s++) {
        int32_t m = (start[(s + 1) % ns] - start[s] + n) % n;
        len[s] = m == 0 ? n : m;
    }
    return ns;
}

/* Whether the cyclic side ranges a0 .. b0 and a1 .. b1 (stepping up
 * modulo ns) have a side in common. */
static int sides_meet(int32_t a0, int32_t b0, int32_t a1, int32_t b1, int32_t ns)
{
    for (int32_t s = a0;; s = (s + 1) % ns) {
        for (int32_t t = a1;; t = (t + 1) % ns) {
            if (s == t) return 1;
            if (t == b1) break;
        }
        if (s == b0) return 0;
    }
}

/* pocket[v] = 1 for each free vertex whose boundary neighbours on some
 * side are not contiguous along it: its star spans a pocket of the
 * boundary lying wholly on that side (the rungs of a finger whose both
 * walls are on one straight side, or on one arc of the circle). A
 * harmonic fill lifts such vertices off the side only by a factor that
 * shrinks geometrically along the pocket (about 1/24 per cell of a
 * one-cell-wide finger with uniform weights), below rounding for long
 * ones; weakening their pull towards the boundary lets them follow their
 * free neighbours instead. Sides as in find_sides; a single side (the
 * disk's one corner) counts cyclically. Returns the number of pockets, -1
 * out of memory. */
static int32_t find_pockets(const int32_t *tri, int32_t nf, int32_t nv, const int32_t *loop, int32_t n,
                            const int32_t *start, const int32_t *len, int32_t ns, uint8_t *pocket)
{
    int32_t *at = malloc(((size_t)nv + 1) * sizeof *at), *cnt = calloc((size_t)nv + 2, sizeof *cnt);
    int32_t *nb = NULL, *side = malloc(((size_t)n + 1) * sizeof *side), *run_a = NULL, *run_b = NULL;
    int32_t npocket = -1;
    if (!at || !cnt || !side) goto out;
    for (int32_t v = 0; v < nv; v++) at[v] = -1;
    for (int32_t k = 0; k < n; k++) at[loop[k]] = k;
    for (int32_t s = 0; s < ns; s++)
        for (int32_t j = 0; j < len[s]; j++) side[(start[s] + j) % n] = s;   /* the side it starts */
    /* the boundary neighbours of each free vertex as loop positions, CSR
     * (repeats included: an edge comes from both its faces) */
    for (int32_t f = 0; f < nf; f++)
        for (int c = 0; c < 3; c++) {
            int32_t a = tri[3 * (size_t)f + c], b = tri[3 * (size_t)f + (c + 1) % 3];
            if ((at[a] < 0) != (at[b] < 0)) cnt[(at[a] < 0 ? a : b) + 2]++;
        }
    for (int32_t v = 0; v < nv; v++) cnt[v + 2] += cnt[v + 1];
    int32_t maxdeg = 1;
    for (int32_t v = 0; v < nv; v++)
        if (cnt[v + 2] - cnt[v + 1] > maxdeg) maxdeg = cnt[v + 2] - cnt[v + 1];
    nb = malloc(((size_t)cnt[nv + 1] + 1) * sizeof *nb);
    run_a = malloc((size_t)maxdeg * sizeof *run_a);
    run_b = malloc((size_t)maxdeg * sizeof *run_b);
    if (!nb || !run_a || !run_b) goto out;
    for (int32_t f = 0; f < nf; f++)
        for (int c = 0; c < 3; c++) {
            int32_t a = tri[3 * (size_t)f + c], b = tri[3 * (size_t)f + (c + 1) % 3];
            if ((at[a] < 0) != (at[b] < 0)) nb[cnt[(at[a] < 0 ? a : b) + 1]++] = at[a] < 0 ? at[b] : at[a];
        }
    npocket = 0;
    for (int32_t v = 0; v < nv; v++) {
        int32_t lo = cnt[v], hi = cnt[v + 1], m = lo;
        pocket[v] = 0;
        if (at[v] >= 0 || hi - lo < 2) continue;
        for (int32_t p = lo + 1; p < hi; p++) {   /* insertion sort (a few entries) */
            int32_t o = nb[p], q = p;
            while (q > lo && nb[q - 1] > o) { nb[q] = nb[q - 1]; q--; }
            nb[q] = o;
        }
        for (int32_t p = lo; p < hi; p++)
            if (p == lo || nb[p] != nb[m - 1]) nb[m++] = nb[p];   /* distinct, in [lo, m) */
        /* the runs of consecutive positions (cyclically; all of them:
         * one run), each with its first and last side (a position is on
         * the side it starts and the side it ends, which differ at a
         * corner); two runs with a side in common leave a pocket of that
         * side between them */
        int32_t nrun = 0, d = m - lo;
        if (d == n) continue;
        for (int32_t p = 0; p < d; p++) {
            int32_t o = nb[lo + p], prev = nb[lo + (p + d - 1) % d];
            if ((prev + 1) % n == o) continue;   /* not a run's start */
            int32_t e = p;   /* the run's last index */
            while ((nb[lo + (e + 1) % d]) == (nb[lo + e % d] + 1) % n) e++;
            run_a[nrun] = side[(o - 1 + n) % n];
            run_b[nrun++] = side[nb[lo + e % d]];
        }
        for (int32_t i = 0; i < nrun && !pocket[v]; i++)
            for (int32_t j = i + 1; j < nrun && !pocket[v]; j++)
                pocket[v] = sides_meet(run_a[i], run_b[i], run_a[j], run_b[j], ns);
        npocket += pocket[v];
    }
out:
    free(at);
    free(cnt);
    free(nb);
    free(side);
    free(run_a);
    free(run_b);
    return npocket;
}

/* v[k] over each side's edges scaled to sum 1 (equal shares if all 0). */
static void normalize_sides(double *v, int32_t n, const int32_t *start, const int32_t *len, int32_t ns)
{
    for (int32_t s = 0; s < ns; s++) {
        double sum = 0.0;
        for (int32_t j = 0; j < len[s]; j++) sum += v[(start[s] + j) % n];
        for (int32_t j = 0; j < len[s]; j++)
            v[(start[s] + j) % n] = sum > 0 ? v[(start[s] + j) % n] / sum : 1.0 / len[s];
    }
}

/* The conformal map's parameter along each side, as steps: step[k] from
 * loop[k] to loop[k + 1], angles on the disk, lengths along the segment
 * between the corners otherwise; negative steps (rounding, a fold of the
 * boundary) count as 0. orient: +1 counter-clockwise loop, -1 clockwise. */
static void side_steps(const double *uv, const int32_t *loop, int32_t n, const int32_t *start,
                       const int32_t *len, int32_t ns, int disk, double cx, double cy, int orient,
                       double *step)
{
    for (int32_t k = 0; k < n && disk; k++) {
        const double *p = uv + 2 * (size_t)loop[k], *q = uv + 2 * (size_t)loop[(k + 1) % n];
        double d = orient * (atan2(q[1] - cy, q[0] - cx) - atan2(p[1] - cy, p[0] - cx));
        d = fmod(d + 4.0 * M_PI, 2.0 * M_PI);   /* in [0, 2 pi) */
        /* a rounding step backwards wraps to just below 2 pi: it is 0 */
        step[k] = d > 2.0 * M_PI - 1e-6 ? 0.0 : d;
    }
    for (int32_t s = 0; s < ns && !disk; s++) {
        int32_t a = start[s], m = len[s];
        const double *A = uv + 2 * (size_t)loop[a], *B = uv + 2 * (size_t)loop[(a + m) % n];
        double ex = B[0] - A[0], ey = B[1] - A[1], ll = ex * ex + ey * ey, prev = 0.0;
        for (int32_t j = 1; j <= m; j++) {
            const double *p = uv + 2 * (size_t)loop[(a + j) % n];
            double t = j == m ? 1.0 : (ll > 0 ? ((p[0] - A[0]) * ex + (p[1] - A[1]) * ey) / ll : 0.0);
            step[(a + j - 1) % n] = fmax(0.0, t - prev);
            prev = fmax(prev, t);
        }
    }
    normalize_sides(step, n, start, len, ns);
}

/* arc[k]: the 3D length of boundary edge k as a share of its side's, the
 * arc-length parameter the spread mixes in. */
static void side_arcs(const double *pos3, const int32_t *loop, int32_t n, const int32_t *start,
                      const int32_t *len, int32_t ns, double *arc)
{
    for (int32_t k = 0; k < n; k++) {
        const double *p = pos3 + 3 * (size_t)loop[k], *q = pos3 + 3 * (size_t)loop[(k + 1) % n];
        arc[k] = sqrt((q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) + (q[2] - p[2]) * (q[2] - p[2]));
    }
    normalize_sides(arc, n, start, len, ns);
}

/* Boundary positions for lambda: the corners stay, every other vertex moves
 * along its side to the mixed parameter. */
static void place_boundary(const double *uv0, const int32_t *loop, int32_t n, const int32_t *start,
                           const int32_t *len, int32_t ns, int disk, double cx, double cy, int orient,
                           const double *step, const double *arc, double lambda, double *uv)
{
    for (int32_t s = 0; s < ns; s++) {
        int32_t a = start[s], m = len[s];
        const double *A = uv0 + 2 * (size_t)loop[a], *B = uv0 + 2 * (size_t)loop[(a + m) % n];
        double r = hypot(A[0] - cx, A[1] - cy), phi0 = atan2(A[1] - cy, A[0] - cx);
        /* the side's extent in its parameter: the whole circle for one
         * corner, the arc to the next corner otherwise */
        double span = 2.0 * M_PI;
        if (disk && m < n) span = fmod(orient * (atan2(B[1] - cy, B[0] - cx) - phi0) + 4.0 * M_PI, 2.0 * M_PI);
        double t = 0.0;
        for (int32_t j = 1; j < m; j++) {
            t += (1.0 - lambda) * step[(a + j - 1) % n] + lambda * arc[(a + j - 1) % n];
            double *p = uv + 2 * (size_t)loop[(a + j) % n];
            if (disk) {
                double phi = phi0 + orient * span * t;
                p[0] = cx + r * cos(phi);
                p[1] = cy + r * sin(phi);
            } else {
                p[0] = A[0] + t * (B[0] - A[0]);
                p[1] = A[1] + t * (B[1] - A[1]);
            }
        }
    }
}

/* The polygon redrawn with each side's length close to its 3D length: with
 * the directions fixed by the turning angles (phi_{s+1} = phi_s + orient
 * kappa at the corner between), the lengths L minimize
 * sum_s ((L_s - A_s) / A_s)^2 subject to closure, sum_s L_s u_s = 0:
 * L = A - D U' (U D U')^-1 U A with D = diag(A_s^2), a 2 x 2 solve. The
 * first corner stays, the first side keeps its direction, the perimeter
 * keeps the given polygon's. Writes the corners into uvc (a copy of uv);
 * returns 0 (uvc untouched) when a side would shrink below a tenth of its
 * share or the directions are degenerate. */
static int redraw_corners(const double *pos3, const double *uv, const int32_t *loop, int32_t n,
                          const int32_t *start, const int32_t *len, int32_t ns, const double *turning,
                          int orient, double *uvc)
{
    if (ns < 3) return 0;
    double *A = malloc((size_t)ns * sizeof *A), *ux = malloc((size_t)ns * sizeof *ux);
    double *uy = malloc((size_t)ns * sizeof *uy);
    int ok = A && ux && uy;
    double perim = 0.0, m11 = 0, m12 = 0, m22 = 0, r1 = 0, r2 = 0;
    for (int32_t s = 0; s < ns && ok; s++) {
        A[s] = 0.0;
        for (int32_t j = 0; j < len[s]; j++) {
            const double *p = pos3 + 3 * (size_t)loop[(start[s] + j) % n];
            const double *q = pos3 + 3 * (size_t)loop[(start[s] + j + 1) % n];
            A[s] += sqrt((q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) + (q[2] - p[2]) * (q[2] - p[2]));
        }
        const double *a = uv + 2 * (size_t)loop[start[s]], *b = uv + 2 * (size_t)loop[(start[s] + len[s]) % n];
        perim += hypot(b[0] - a[0], b[1] - a[1]);
        double phi;
        if (s == 0) phi = atan2(b[1] - a[1], b[0] - a[0]);
        else phi = atan2(uy[s - 1], ux[s - 1]) + orient * turning[loop[start[s]]];
        ux[s] = cos(phi);
        uy[s] = sin(phi);
        double d = A[s] * A[s];
        m11 += d * ux[s] * ux[s];
        m12 += d * ux[s] * uy[s];
        m22 += d * uy[s] * uy[s];
        r1 += A[s] * ux[s];
        r2 += A[s] * uy[s];
        ok = A[s] > 0;
    }
    double det = m11 * m22 - m12 * m12;
    ok = ok && det > 1e-12 * (m11 + m22) * (m11 + m22) && perim > 0;
    if (ok) {
        double mu1 = -(m22 * r1 - m12 * r2) / det, mu2 = -(m11 * r2 - m12 * r1) / det, sumL = 0.0;
        for (int32_t s = 0; s < ns && ok; s++) {
            double L = A[s] + A[s] * A[s] * (mu1 * ux[s] + mu2 * uy[s]);
            ok = L > 0.1 * A[s];
            A[s] = L;   /* A now holds the lengths L */
            sumL += L;
        }
        if (ok) {
            double c = perim / sumL, x = uv[2 * (size_t)loop[start[0]]], y = uv[2 * (size_t)loop[start[0]] + 1];
            for (int32_t s = 1; s < ns; s++) {
                x += c * A[s - 1] * ux[s - 1];
                y += c * A[s - 1] * uy[s - 1];
                uvc[2 * (size_t)loop[start[s]]] = x;
                uvc[2 * (size_t)loop[start[s]] + 1] = y;
            }
        }
    }
    free(A);
    free(ux);
    free(uy);
    return ok;
}

cm_status cm_spread_boundary(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                             const int32_t *loop, int32_t nloop, const uint8_t *corner,
                             const double *turning, int disk, double cx, double cy, double *uv,
                             cm_spread_report *rep, cm_error *err)
{
    memset(rep, 0, sizeof *rep);
    rep->bad_before = rep->bad_after = -1;
    int32_t ncorner = 0;
    for (int32_t k = 0; k < nloop; k++) ncorner += corner[loop[k]] != 0;
    if (nloop < 3 || ncorner == 0)
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "spread: a loop of %d vertices with %d corners",
                       (int)nloop, (int)ncorner);
    cm_status st = CM_OK;
    cm_harmonic *hc[N_WEIGHTS] = {NULL};   /* by N_WEIGHTS' order */
    uint8_t *fixed = calloc((size_t)nv + 1, 1);
    double *step = malloc((size_t)nloop * sizeof *step), *arc = malloc((size_t)nloop * sizeof *arc);
    double *uvt = malloc(2 * (size_t)nv * sizeof *uvt), *best = malloc(2 * (size_t)nv * sizeof *best);
    double *uvc = malloc(2 * (size_t)nv * sizeof *uvc);
    double *qc = malloc(((size_t)nf + 1) * sizeof *qc), *scale = malloc(((size_t)nv + 1) * sizeof *scale);
    uint8_t *pocket = malloc((size_t)nv + 1);
    int32_t *start = malloc((size_t)nloop * sizeof *start), *len = malloc((size_t)nloop * sizeof *len);
    double best_mean = INFINITY;
    if (!fixed || !step || !arc || !uvt || !best || !qc || !start || !len || !uvc || !scale || !pocket) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (boundary spread, %d vertices)", (int)nv);
        goto out;
    }
    for (int32_t k = 0; k < nloop; k++) fixed[loop[k]] = 1;
    /* The loop has the interior on its left, so it runs counter-clockwise
     * where the faces are positively oriented (the loop's own signed area
     * can have either sign when the crowded map folds its boundary,
     * measured on a 60 x 3 strip's disk). */
    int orient = cm_uv_orientation(uv, tri, nf);
    rep->bad_before = cm_uv_count_bad(uv, tri, nf);
    int32_t ns = find_sides(loop, nloop, corner, start, len);
    side_steps(uv, loop, nloop, start, len, ns, disk, cx, cy, orient, step);
    side_arcs(pos3, loop, nloop, start, len, ns, arc);
    int32_t npocket = find_pockets(tri, nf, nv, loop, nloop, start, len, ns, pocket);
    if (npocket < 0) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (boundary spread, %d vertices)", (int)nv);
        goto out;
    }
    rep->pocket_vertices = npocket;
    int nweights = npocket > 0 ? (int)N_WEIGHTS : FIRST_POCKET;
    /* every rung is tried: a small lambda keeps the conformal proportions of
     * the boundary but stretches the crowded arcs' neighbourhoods
     * anisotropically (measured, QC mean: bunny-bottomcut's disk 483 at
     * 1e-3), so the valid try with the least QC mean is kept */
    /* polygons: also with the corners redrawn (the conformal map's
     * corners can be crowded themselves, leaving whole sides below
     * rounding whatever their vertices do) */
    memcpy(uvc, uv, 2 * (size_t)nv * sizeof *uvc);
    int shapes = !disk && turning && redraw_corners(pos3, uv, loop, nloop, start, len, ns, turning, orient, uvc) ? 2 : 1;
    /* two passes: the first stops at the first valid weights of each try
     * (cotan, then positive, then the pocket scales); only if that leaves
     * no valid map or its best still has a face stretched beyond
     * ESCALATE_QC_MAX does the second try every weight at every lambda (the
     * pocket scales are a trade-off whose best value varies from mesh to
     * mesh, and each is a factorization and two solves per try: alligator
     * x16's disk, 96K faces, 0.77 s of fallback in the first pass, 1.87 s
     * with every weight) */
    uint8_t tried[2][N_LAMBDAS][N_WEIGHTS];
    memset(tried, 0, sizeof tried);
    double best_max = INFINITY;
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 1 && best_max <= ESCALATE_QC_MAX) break;
        for (int shape = 0; shape < shapes; shape++)
        for (size_t li = 0; li < N_LAMBDAS; li++) {
            const double *base = shape ? uvc : uv;
            for (int w = 0; w < nweights; w++) {
                if (tried[shape][li][w]) continue;   /* in the first pass */
                tried[shape][li][w] = 1;
                if (!hc[w]) {
                    for (int32_t v = 0; v < nv && w >= FIRST_POCKET; v++)
                        scale[v] = pocket[v] ? POCKET_SCALES[w - FIRST_POCKET] : 1.0;
                    st = cm_harmonic_create_floored(pos3, nv, tri, nf, fixed, w ? POSITIVE_COT_FLOOR : -INFINITY,
                                                    w >= FIRST_POCKET ? scale : NULL, &hc[w], err);
                    if (st != CM_OK) goto out;
                }
                memcpy(uvt, base, 2 * (size_t)nv * sizeof *uvt);
                place_boundary(base, loop, nloop, start, len, ns, disk, cx, cy, orient, step, arc, LAMBDAS[li], uvt);
                cm_harmonic_report hr;
                if ((st = cm_harmonic_apply(hc[w], tri, nf, uvt, &hr, err)) != CM_OK) goto out;
                rep->tries++;
                if (hr.bad_after >= 0 && (rep->bad_after < 0 || hr.bad_after < rep->bad_after))
                    rep->bad_after = hr.bad_after;
                if (!hr.used || hr.bad_after != 0) continue;
                cm_stats ds;
                memset(&ds, 0, sizeof ds);
                if ((st = cm_distortion_compute(pos3, tri, nf, uvt, qc, &ds, err)) != CM_OK) goto out;
                if (ds.qc_mean < best_mean) {
                    best_mean = ds.qc_mean;
                    best_max = ds.qc_max;
                    memcpy(best, uvt, 2 * (size_t)nv * sizeof *best);
                    rep->lambda = LAMBDAS[li];
                    rep->positive_weights = w > 0;
                    rep->boundary_weight = w >= FIRST_POCKET ? POCKET_SCALES[w - FIRST_POCKET] : 1.0;
                    rep->corners_redrawn = shape;
                }
                if (pass == 0) break;   /* valid weights: the next ones only in the second pass */
            }
        }
    }
    if (rep->lambda > 0) {
        memcpy(uv, best, 2 * (size_t)nv * sizeof *uv);
        rep->bad_after = 0;
    }
out:
    for (size_t w = 0; w < N_WEIGHTS; w++) cm_harmonic_free(hc[w]);
    free(scale);
    free(pocket);
    free(fixed);
    free(step);
    free(arc);
    free(uvt);
    free(best);
    free(uvc);
    free(qc);
    free(start);
    free(len);
    return st;
}
