/* repair.c - local repair of input faces that flip in the solved UVs.
 *
 * The layout (paper section 2.5) is flip-free on the intrinsic Delaunay
 * triangulation, but the input's own faces are drawn between the same
 * vertices along different edges, so a few of them can come out with
 * negative (or tiny) UV area. This file moves a few vertices near each such
 * face until every input face is positively oriented, and nothing else.
 *
 * A face is "bad" when its signed UV area is <= tau P, P its UV perimeter and
 * tau = 2 CM_ROUNDING_FACTOR eps M (M the largest |UV coordinate|): twice
 * the bound below which distortion.c calls a face collapsed (its area within
 * the rounding error of its coordinates), so a repaired face is neither
 * flipped nor collapsed there. (Until 2026-12-14 tau was 1e-12 of the mean
 * area; in a crowded but correctly oriented region every face was "bad", no
 * region solve could make them all good, and a flipped face among them
 * stayed: spot-ballcut's disk map kept 2.)
 *
 * Method, for each bad face in index order:
 *  1. Region: the face's non-fixed vertices, closed under "a bad face
 *     touching the region adds its non-fixed vertices", then grown by k rings
 *     of non-fixed vertices (k = 0, 1, ..., 8), closing again after each ring.
 *  2. Solve a Tutte embedding for the region's vertices with all other
 *     vertices fixed: each free vertex is the weighted mean of its
 *     neighbours with Floater's mean-value weights
 *     w_ij = (tan(a/2) + tan(b/2)) / |p_i - p_j| computed from the 3D
 *     triangles (a, b the 3D angles at i beside edge ij). The weights are
 *     positive, so the solution is an embedding when the fixed ring is
 *     convex (Tutte/Floater), and mean-value coordinates reproduce linear
 *     functions, so a planar one-ring's similarity image is kept exactly;
 *     a conformal map is locally a similarity, so among positive weights
 *     these add the least angle distortion to the repaired patch. Cotangent weights would reproduce it too but
 *     can be negative, which loses the embedding guarantee. Solved by
 *     Gauss-Seidel from the current UVs (the rows are diagonally dominant
 *     with a Dirichlet ring, so it converges), to a largest update of
 *     1e-13 of the region's UV extent, or at most 20000 sweeps. A free
 *     boundary vertex (natural boundary) has neighbours on one side only, so
 *     it is instead placed at the area-weighted mean of its faces'
 *     similarity predictions (where each face's 3D shape puts it, given the
 *     face's other two UVs).
 *  3. Accept only if every face touching the region is not bad, every
 *     free interior vertex has UV angle sum 2 pi (winding number one), and
 *     no interior vertex next to the region wraps its one-ring more often
 *     than before (positive faces can still overlap); else restore the UVs
 *     and retry with k + 1.
 * Fallback: move single vertices into the kernel of their one-ring (the
 * intersection of the half-planes that make each incident face positive:
 * convex, found by clipping a box, and the centroid taken). A kernel move
 * makes all of that vertex's faces good and touches no other face, so the
 * number of bad faces never grows.
 * When fixed == NULL (natural boundary), boundary vertices stay fixed at
 * first and are freed only for what is left: the order is Tutte with the
 * boundary fixed, Tutte with it free, kernel fixed, kernel free.
 * Faces whose three vertices are fixed cannot be repaired and stay bad.
 * No random numbers; every loop runs in index order: deterministic.
 * Cost: O(nf) when nothing is bad; otherwise O(nf) for the adjacency plus
 * the region solves (1.4M faces with 23 folds: 0.16 s). The region solves
 * share one budget of Gauss-Seidel work, WORK_BASE + WORK_PER_FACE * nf
 * row entries (2e8 + 200 nf: measured 0.34 s for the whole repair of
 * alligator's disk map, 1712 flipped faces, which used it all up; about
 * 0.3 s more per million faces): a map with thousands of bad faces (a region
 * crowded below round-off, where no tolerance is reachable) ran for 8
 * minutes before, at up to 9 solves of 20000 sweeps per bad face. When the budget is spent the remaining faces
 * go to the kernel sweeps (at most KERNEL_SWEEPS passes of O(nf + moves))
 * and the report says so (budget_exhausted). cm_repair_params.work_budget
 * replaces the default budget (tests use a small one). The progress
 * callback, when given, is asked between faces, every TICK_WORK row entries
 * inside a region solve (one solve can take the whole budget: ~0.5 s) and
 * every KERNEL_TICK kernel moves, and can cancel; a region solve stopped
 * that way is undone. The reports depend on work counts only, never on
 * time, so the result does not depend on them.
 * On CM_ERR_NOMEM the UVs hold the moves accepted so far, each of which left
 * every face it touched good: never worse than the input.
 */
#include "repair.h"
#include "progress.h"
#include "circlemap_error.h"
#include "distortion.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX_RINGS 8
#define MAX_REGION 200000      /* vertices; larger regions are not attempted */
#define GS_TOL 1e-13           /* relative to the region's UV extent */
#define GS_MAX_SWEEPS 20000
#define KERNEL_SWEEPS 50
#define WORK_BASE 2e8          /* Gauss-Seidel row entries, whatever the size */
#define WORK_PER_FACE 200.0    /* ... plus this many per face */
#define TICK_WORK 1e7          /* row entries between progress reports in a
                                  region solve (~0.02 s) */
#define KERNEL_TICK 16384      /* kernel moves between progress reports */

typedef struct ctx {
    const double *pos3;
    const int32_t *tri;
    int32_t nv, nf;
    const uint8_t *user_fixed;
    int free_boundary;       /* second pass with fixed == NULL */
    double *uv;
    double tau;              /* area per unit perimeter: bad when area <= tau * perimeter */
    int32_t *vf_off, *vf;    /* vertex -> incident faces (CSR) */
    uint8_t *boundary;       /* nv: vertex on the mesh boundary */
    uint8_t *moved;          /* nv */
    int32_t *mark;           /* nv: stamp = in the current region (or moving),
                                -stamp = recorded as its ring */
    int32_t stamp;
    int32_t *S;              /* region vertices */
    int32_t nS, maxS;        /* size, capacity (min(nv, MAX_REGION)) */
    double *saved;           /* 2 * maxS */
    int32_t *row_off, *col;  /* rows of the region's system */
    double *wt, *wf;         /* entry weights; similarity rows: face weights */
    uint8_t *simrow;         /* maxS: row i is a similarity row (boundary vertex) */
    size_t cap_rows;
    int32_t *ring;           /* interior vertices next to the region */
    int32_t *ring_wind;      /* their winding numbers before a move */
    size_t nring, cap_ring;
    cm_repair_report *rep;
    double work_left;        /* Gauss-Seidel row entries still allowed */
    double tick_work;        /* row entries since the last report in a solve */
    double frac;             /* progress fraction of the current face */
    int canceled;            /* the callback asked to stop inside a solve */
    const cm_progress *progress;
} ctx;

static double area(const ctx *c, int32_t f)
{
    const int32_t *t = c->tri + 3 * (size_t)f;
    return cm_uv_signed_area(c->uv, t[0], t[1], t[2]);
}

static int bad(const ctx *c, int32_t f) /* NaN is bad */
{
    return cm_uv_face_bad(c->uv, c->tri + 3 * (size_t)f, c->tau);
}

static int is_fixed(const ctx *c, int32_t v)
{
    if (c->user_fixed) return c->user_fixed[v] != 0;
    return !c->free_boundary && c->boundary[v];
}

/* The corner of face f at vertex v: (v, a, b) counter-clockwise. */
static void corner(const ctx *c, int32_t f, int32_t v, int32_t *a, int32_t *b)
{
    const int32_t *t = c->tri + 3 * (size_t)f;
    int i = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
    *a = t[(i + 1) % 3];
    *b = t[(i + 2) % 3];
}

/* Sum of the signed UV angles at v over its faces. For an interior vertex
 * it is 2 pi times the winding number of its link polygon around it,
 * whatever the faces' orientations (no angle is exactly +-pi in practice). */
static double angle_sum(const ctx *c, int32_t v)
{
    double sum = 0;
    const double *o = c->uv + 2 * (size_t)v;
    for (int32_t k = c->vf_off[v]; k < c->vf_off[v + 1]; k++) {
        int32_t a, b;
        corner(c, c->vf[k], v, &a, &b);
        const double *x = c->uv + 2 * (size_t)a, *y = c->uv + 2 * (size_t)b;
        double ax = x[0] - o[0], ay = x[1] - o[1], bx = y[0] - o[0], by = y[1] - o[1];
        sum += atan2(ax * by - ay * bx, ax * bx + ay * by);
    }
    return sum;
}

static int32_t winding(const ctx *c, int32_t v)
{
    double w = angle_sum(c, v) / (2 * M_PI);
    return isfinite(w) ? (int32_t)lround(w) : INT32_MIN;
}

/* All of v's faces good, and v's UV one-ring a single sheet: winding one
 * for an interior vertex, a wedge below 2 pi for a boundary vertex. */
static int vertex_ok(const ctx *c, int32_t v)
{
    for (int32_t k = c->vf_off[v]; k < c->vf_off[v + 1]; k++)
        if (bad(c, c->vf[k])) return 0;
    double sum = angle_sum(c, v);
    if (c->boundary[v]) return sum < 2 * M_PI;
    return fabs(sum - 2 * M_PI) < M_PI;
}

/* The interior vertices that share a face with the moving set but do not
 * move themselves (in_set(v) tells the moving ones) see their one-rings
 * change too: record their winding numbers so that a move can be refused
 * if it wraps one of them twice (all faces positive yet overlapping). */
static int ring_collect(ctx *c, const int32_t *set, int32_t n, int32_t self_stamp)
{
    c->nring = 0;
    for (int32_t i = 0; i < n; i++) {
        int32_t v = set[i];
        for (int32_t k = c->vf_off[v]; k < c->vf_off[v + 1]; k++)
            for (int j = 0; j < 3; j++) {
                int32_t w = c->tri[3 * (size_t)c->vf[k] + j];
                if (c->boundary[w] || c->mark[w] == self_stamp || c->mark[w] == -self_stamp) continue;
                if (w == v) continue;
                if (c->nring == c->cap_ring) {
                    size_t cap = c->cap_ring ? 2 * c->cap_ring : 256;
                    int32_t *r = realloc(c->ring, cap * sizeof *r);
                    if (!r) return 0;
                    c->ring = r;
                    int32_t *rw = realloc(c->ring_wind, cap * sizeof *rw);
                    if (!rw) return 0;
                    c->ring_wind = rw;
                    c->cap_ring = cap;
                }
                c->mark[w] = -self_stamp;
                c->ring[c->nring] = w;
                c->ring_wind[c->nring++] = winding(c, w);
            }
    }
    return 1;
}

/* Each recorded vertex still winds once, or as often as before the move. */
static int ring_ok(const ctx *c)
{
    for (size_t i = 0; i < c->nring; i++) {
        int32_t w = winding(c, c->ring[i]);
        if (w != 1 && w != c->ring_wind[i]) return 0;
    }
    return 1;
}

/* ---- adjacency ------------------------------------------------------------ */

static int cmp_i32(const void *pa, const void *pb)
{
    int32_t a = *(const int32_t *)pa, b = *(const int32_t *)pb;
    return (a > b) - (a < b);
}

/* Insertion sort for the typical vertex degree, qsort beyond. */
static void sort_i32(int32_t *a, int32_t n)
{
    if (n > 16) { qsort(a, (size_t)n, sizeof *a, cmp_i32); return; }
    for (int32_t i = 1; i < n; i++) {
        int32_t x = a[i], j = i;
        while (j > 0 && a[j - 1] > x) { a[j] = a[j - 1]; j--; }
        a[j] = x;
    }
}

/* Vertex-face lists and boundary flags: v is interior iff the multiset of
 * its faces' "next" vertices equals that of their "previous" vertices
 * (every edge at v has a face on both sides). */
static cm_status build_adjacency(ctx *c)
{
    c->vf_off = calloc((size_t)c->nv + 1, sizeof *c->vf_off);
    c->vf = malloc(3 * (size_t)c->nf * sizeof *c->vf);
    c->boundary = calloc((size_t)c->nv, 1);
    if (!c->vf_off || !c->vf || !c->boundary) return CM_ERR_NOMEM;
    for (size_t h = 0; h < 3 * (size_t)c->nf; h++) c->vf_off[c->tri[h] + 1]++;
    int32_t maxdeg = 0;
    for (int32_t v = 0; v < c->nv; v++) {
        if (c->vf_off[v + 1] > maxdeg) maxdeg = c->vf_off[v + 1];
        c->vf_off[v + 1] += c->vf_off[v];
    }
    int32_t *fill = malloc(((size_t)c->nv + 1) * sizeof *fill);
    int32_t *na = malloc(((size_t)maxdeg + 1) * sizeof *na);
    int32_t *nb = malloc(((size_t)maxdeg + 1) * sizeof *nb);
    if (!fill || !na || !nb) { free(fill); free(na); free(nb); return CM_ERR_NOMEM; }
    memcpy(fill, c->vf_off, ((size_t)c->nv + 1) * sizeof *fill);
    for (int32_t f = 0; f < c->nf; f++)
        for (int i = 0; i < 3; i++) c->vf[fill[c->tri[3 * (size_t)f + i]]++] = f;
    for (int32_t v = 0; v < c->nv; v++) {
        int32_t n = 0;
        for (int32_t k = c->vf_off[v]; k < c->vf_off[v + 1]; k++, n++) corner(c, c->vf[k], v, &na[n], &nb[n]);
        sort_i32(na, n);
        sort_i32(nb, n);
        c->boundary[v] = n > 0 && memcmp(na, nb, (size_t)n * sizeof *na) != 0;
    }
    free(fill); free(na); free(nb);
    return CM_OK;
}

/* ---- regions --------------------------------------------------------------- */

static int add_vertex(ctx *c, int32_t v)
{
    if (is_fixed(c, v) || c->mark[v] == c->stamp) return 1;
    if (c->nS >= c->maxS) return 0;
    c->mark[v] = c->stamp;
    c->S[c->nS++] = v;
    return 1;
}

/* Add the non-fixed vertices of every bad face touching S[from..]. */
static int close_region(ctx *c, int32_t from)
{
    for (int32_t i = from; i < c->nS; i++) {
        int32_t v = c->S[i];
        for (int32_t k = c->vf_off[v]; k < c->vf_off[v + 1]; k++) {
            int32_t f = c->vf[k];
            if (!bad(c, f)) continue;
            for (int j = 0; j < 3; j++)
                if (!add_vertex(c, c->tri[3 * (size_t)f + j])) return 0;
        }
    }
    return 1;
}

/* Region of seed face f grown by k rings. Returns 0 when it exceeds
 * MAX_REGION. */
static int build_region(ctx *c, int32_t f, int k)
{
    c->stamp++;
    c->nS = 0;
    for (int j = 0; j < 3; j++) add_vertex(c, c->tri[3 * (size_t)f + j]);
    if (!close_region(c, 0)) return 0;
    int32_t lo = 0;
    for (int ring = 1; ring <= k; ring++) {
        int32_t hi = c->nS;
        for (int32_t i = lo; i < hi; i++) {
            int32_t v = c->S[i];
            for (int32_t q = c->vf_off[v]; q < c->vf_off[v + 1]; q++)
                for (int j = 0; j < 3; j++)
                    if (!add_vertex(c, c->tri[3 * (size_t)c->vf[q] + j])) return 0;
        }
        if (!close_region(c, hi)) return 0;
        lo = hi;
    }
    return 1;
}

/* Mean-value weight contribution of face (v, a, b) to the edges va and vb:
 * tan(theta/2) / length, theta the 3D angle at v. tan(theta/2) =
 * |e1 x e2| / (|e1||e2| + e1.e2), which stays accurate for small angles. */
static void mv_weights(const ctx *c, int32_t v, int32_t a, int32_t b, double *wa, double *wb)
{
    const double *p = c->pos3 + 3 * (size_t)v, *pa = c->pos3 + 3 * (size_t)a, *pb = c->pos3 + 3 * (size_t)b;
    double e1[3] = {pa[0] - p[0], pa[1] - p[1], pa[2] - p[2]};
    double e2[3] = {pb[0] - p[0], pb[1] - p[1], pb[2] - p[2]};
    double l1 = sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
    double l2 = sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
    double cx = e1[1] * e2[2] - e1[2] * e2[1], cy = e1[2] * e2[0] - e1[0] * e2[2], cz = e1[0] * e2[1] - e1[1] * e2[0];
    double t = sqrt(cx * cx + cy * cy + cz * cz) / (l1 * l2 + e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]);
    *wa = t / l1;
    *wb = t / l2;
    /* Degenerate 3D triangles (refused by topology, but be safe): fall
     * back to a uniform weight rather than propagate inf/NaN. */
    if (!(*wa > 0) || !isfinite(*wa)) *wa = 1;
    if (!(*wb > 0) || !isfinite(*wb)) *wb = 1;
}

/* The similarity prediction of boundary vertex v from face (v, a, b): the
 * position that makes the UV triangle similar to the 3D one given the UVs
 * of a and b, v = a + z (b - a) with the complex ratio
 * z = (p_v - p_a) / (p_b - p_a) in the face's plane (Im z > 0: counter-
 * clockwise). Weighted by the face's 3D area. */
static void sim_coeffs(const ctx *c, int32_t v, int32_t a, int32_t b, double *zr, double *zi, double *w)
{
    const double *p = c->pos3 + 3 * (size_t)v, *pa = c->pos3 + 3 * (size_t)a, *pb = c->pos3 + 3 * (size_t)b;
    double e[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
    double d[3] = {p[0] - pa[0], p[1] - pa[1], p[2] - pa[2]};
    double ee = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
    double cx = e[1] * d[2] - e[2] * d[1], cy = e[2] * d[0] - e[0] * d[2], cz = e[0] * d[1] - e[1] * d[0];
    double cr = sqrt(cx * cx + cy * cy + cz * cz);
    *zr = (e[0] * d[0] + e[1] * d[1] + e[2] * d[2]) / ee;
    *zi = cr / ee;
    *w = 0.5 * cr;
    if (!isfinite(*zr) || !isfinite(*zi) || !(*w > 0) || !isfinite(*w)) { *zr = 0.5; *zi = 0.5; *w = 1; }
}

/* Rows of the region. An interior vertex gets the mean-value (Tutte) row.
 * A free boundary vertex (natural boundary, second pass) has neighbours on
 * one side only, so a convex combination would pull it inside and flatten
 * ears; it gets the area-weighted mean of its faces' similarity
 * predictions instead, the free-boundary analogue of "keep each triangle's
 * shape" (an ear is restored exactly). */
static cm_status build_rows(ctx *c)
{
    size_t need = 0;
    for (int32_t i = 0; i < c->nS; i++) {
        int32_t v = c->S[i];
        need += 2 * (size_t)(c->vf_off[v + 1] - c->vf_off[v]);
    }
    if (need > c->cap_rows) {
        size_t cap = need * 2;
        int32_t *col = realloc(c->col, cap * sizeof *col);
        if (!col) return CM_ERR_NOMEM;
        c->col = col;
        double *wt = realloc(c->wt, cap * sizeof *wt);
        if (!wt) return CM_ERR_NOMEM;
        c->wt = wt;
        double *wf = realloc(c->wf, cap * sizeof *wf);
        if (!wf) return CM_ERR_NOMEM;
        c->wf = wf;
        c->cap_rows = cap;
    }
    size_t e = 0;
    for (int32_t i = 0; i < c->nS; i++) {
        int32_t v = c->S[i];
        c->row_off[i] = (int32_t)e;
        c->simrow[i] = c->boundary[v];
        for (int32_t k = c->vf_off[v]; k < c->vf_off[v + 1]; k++) {
            int32_t a, b;
            double wa, wb, wface = 0;
            corner(c, c->vf[k], v, &a, &b);
            if (c->simrow[i]) sim_coeffs(c, v, a, b, &wa, &wb, &wface);
            else mv_weights(c, v, a, b, &wa, &wb);
            c->col[e] = a; c->wt[e] = wa; c->wf[e++] = wface;
            c->col[e] = b; c->wt[e] = wb; c->wf[e++] = wface;
        }
    }
    c->row_off[c->nS] = (int32_t)e;
    return CM_OK;
}

/* Gauss-Seidel on the region's system. Returns the final largest update
 * relative to the UV extent of the region and its ring. */
static double gauss_seidel(ctx *c, int *sweeps)
{
    double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
    for (int32_t e = 0; e < c->row_off[c->nS]; e++) {
        const double *p = c->uv + 2 * (size_t)c->col[e];
        xmin = fmin(xmin, p[0]); xmax = fmax(xmax, p[0]);
        ymin = fmin(ymin, p[1]); ymax = fmax(ymax, p[1]);
    }
    double scale = fmax(xmax - xmin, ymax - ymin);
    if (!(scale > 0) || !isfinite(scale)) scale = 1;
    double delta = INFINITY;
    int it;
    double entries = (double)c->row_off[c->nS] + c->nS;
    int max_sweeps = GS_MAX_SWEEPS;
    if (entries * max_sweeps > c->work_left) max_sweeps = (int)(c->work_left / entries);
    for (it = 0; it < max_sweeps && !(delta <= GS_TOL); it++) {
        delta = 0;
        for (int32_t i = 0; i < c->nS; i++) {
            double sx = 0, sy = 0, sw = 0;
            if (c->simrow[i]) {
                for (int32_t e = c->row_off[i]; e < c->row_off[i + 1]; e += 2) {
                    const double *pa = c->uv + 2 * (size_t)c->col[e], *pb = c->uv + 2 * (size_t)c->col[e + 1];
                    double dx = pb[0] - pa[0], dy = pb[1] - pa[1], zr = c->wt[e], zi = c->wt[e + 1];
                    sx += c->wf[e] * (pa[0] + zr * dx - zi * dy);
                    sy += c->wf[e] * (pa[1] + zr * dy + zi * dx);
                    sw += c->wf[e];
                }
            } else {
                for (int32_t e = c->row_off[i]; e < c->row_off[i + 1]; e++) {
                    const double *p = c->uv + 2 * (size_t)c->col[e];
                    sx += c->wt[e] * p[0];
                    sy += c->wt[e] * p[1];
                    sw += c->wt[e];
                }
            }
            double *u = c->uv + 2 * (size_t)c->S[i];
            double nx = sx / sw, ny = sy / sw;
            double d = fmax(fabs(nx - u[0]), fabs(ny - u[1])) / scale;
            if (d > delta || d != d) delta = d;
            u[0] = nx;
            u[1] = ny;
        }
        if (delta != delta || delta > 1e6) { it++; break; } /* diverging: give up, validation rejects */
        c->tick_work += entries;
        if (c->tick_work >= TICK_WORK) {
            c->tick_work = 0;
            if (cm_progress_tick(c->progress, CM_STAGE_REPAIR, c->frac)) { c->canceled = 1; it++; break; }
        }
    }
    c->work_left -= entries * it;
    if (!c->canceled && max_sweeps < GS_MAX_SWEEPS && !(delta <= GS_TOL)) c->rep->budget_exhausted = 1;
    *sweeps = it;
    return delta;
}

static void save_region(ctx *c)
{
    for (int32_t i = 0; i < c->nS; i++) {
        c->saved[2 * (size_t)i] = c->uv[2 * (size_t)c->S[i]];
        c->saved[2 * (size_t)i + 1] = c->uv[2 * (size_t)c->S[i] + 1];
    }
}

static void restore_region(ctx *c)
{
    for (int32_t i = 0; i < c->nS; i++) {
        c->uv[2 * (size_t)c->S[i]] = c->saved[2 * (size_t)i];
        c->uv[2 * (size_t)c->S[i] + 1] = c->saved[2 * (size_t)i + 1];
    }
}

/* Try to repair the bad face f with growing regions. */
static cm_status repair_face_tutte(ctx *c, int32_t f)
{
    int32_t prev = -1;
    for (int k = 0; k <= MAX_RINGS; k++) {
        if (c->rep->budget_exhausted) return CM_OK;
        if (!build_region(c, f, k) || c->nS == 0 || c->nS == prev) return CM_OK;
        prev = c->nS;
        cm_status s = build_rows(c);
        if (s != CM_OK) return s;
        if (!ring_collect(c, c->S, c->nS, c->stamp)) return CM_ERR_NOMEM;
        save_region(c);
        int sweeps;
        double res = gauss_seidel(c, &sweeps);
        c->rep->rounds++;
        c->rep->solver_sweeps += sweeps;
        if (c->canceled) {
            restore_region(c);
            return CM_ERR_CANCELED;
        }
        int ok = 1;
        for (int32_t i = 0; i < c->nS && ok; i++) ok = vertex_ok(c, c->S[i]);
        if (ok) ok = ring_ok(c);
        if (ok) {
            for (int32_t i = 0; i < c->nS; i++) {
                int32_t v = c->S[i];
                if (c->uv[2 * (size_t)v] != c->saved[2 * (size_t)i] ||
                    c->uv[2 * (size_t)v + 1] != c->saved[2 * (size_t)i + 1]) c->moved[v] = 1;
            }
            if (res > c->rep->solver_residual) c->rep->solver_residual = res;
            if (k > c->rep->max_rings) c->rep->max_rings = k;
            return CM_OK;
        }
        restore_region(c);
    }
    return CM_OK;
}

/* ---- kernel fallback ------------------------------------------------------- */

/* Clip the convex polygon P (n vertices, capacity >= n + 1) by
 * cross(b - a, x - a) >= m. Returns the new vertex count. */
static int clip(double *P, int n, double *tmp, const double *a, const double *b, double m)
{
    int k = 0;
    double dx = b[0] - a[0], dy = b[1] - a[1];
    for (int i = 0; i < n; i++) {
        const double *p = P + 2 * i, *q = P + 2 * ((i + 1) % n);
        double fp = dx * (p[1] - a[1]) - dy * (p[0] - a[0]) - m;
        double fq = dx * (q[1] - a[1]) - dy * (q[0] - a[0]) - m;
        if (fp >= 0) { tmp[2 * k] = p[0]; tmp[2 * k + 1] = p[1]; k++; }
        if ((fp >= 0) != (fq >= 0)) {
            double t = fp / (fp - fq);
            tmp[2 * k] = p[0] + t * (q[0] - p[0]);
            tmp[2 * k + 1] = p[1] + t * (q[1] - p[1]);
            k++;
        }
    }
    memcpy(P, tmp, 2 * (size_t)k * sizeof *P);
    return k;
}

/* Move v to the centroid of its one-ring kernel, keeping the move only if
 * all its faces end up good. Returns 1 when moved, 0 when not, -1 on
 * allocation failure. */
static int kernel_move(ctx *c, int32_t v)
{
    int32_t deg = c->vf_off[v + 1] - c->vf_off[v];
    if (deg == 0) return 0;
    double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
    for (int32_t k = c->vf_off[v]; k < c->vf_off[v + 1]; k++) {
        int32_t a, b;
        corner(c, c->vf[k], v, &a, &b);
        const double *pa = c->uv + 2 * (size_t)a, *pb = c->uv + 2 * (size_t)b;
        xmin = fmin(xmin, fmin(pa[0], pb[0])); xmax = fmax(xmax, fmax(pa[0], pb[0]));
        ymin = fmin(ymin, fmin(pa[1], pb[1])); ymax = fmax(ymax, fmax(pa[1], pb[1]));
    }
    double d = fmax(xmax - xmin, ymax - ymin);
    if (!(d > 0) || !isfinite(d)) return 0;
    size_t cap = 2 * ((size_t)deg + 8);
    double *P = malloc(cap * sizeof *P), *tmp = malloc(cap * sizeof *tmp);
    if (!P || !tmp) { free(P); free(tmp); return -1; }
    /* A box around the ring bounds the kernel of boundary vertices. */
    double box[8] = {xmin - d, ymin - d, xmax + d, ymin - d, xmax + d, ymax + d, xmin - d, ymax + d};
    memcpy(P, box, sizeof box);
    int n = 4;
    for (int32_t k = c->vf_off[v]; k < c->vf_off[v + 1] && n >= 3; k++) {
        int32_t a, b;
        corner(c, c->vf[k], v, &a, &b);
        /* area(x, a, b) = cross(b - a, x - a) / 2 > tau * perimeter, with a
         * margin of 2: for x in the box the perimeter is below |ab| + 9 d. */
        const double *pa = c->uv + 2 * (size_t)a, *pb = c->uv + 2 * (size_t)b;
        n = clip(P, n, tmp, pa, pb, 4 * c->tau * (hypot(pb[0] - pa[0], pb[1] - pa[1]) + 9 * d));
    }
    int moved = 0;
    if (n >= 3) {
        double A = 0, cx = 0, cy = 0;
        for (int i = 0; i < n; i++) {
            const double *p = P + 2 * i, *q = P + 2 * ((i + 1) % n);
            double w = (p[0] - P[0]) * (q[1] - P[1]) - (q[0] - P[0]) * (p[1] - P[1]);
            A += w;
            cx += w * (P[0] + p[0] + q[0]);
            cy += w * (P[1] + p[1] + q[1]);
        }
        c->stamp++;
        c->mark[v] = c->stamp;
        if (!ring_collect(c, &v, 1, c->stamp)) { free(P); free(tmp); return -1; }
        if (A > 0) {
            double *u = c->uv + 2 * (size_t)v;
            double ox = u[0], oy = u[1];
            u[0] = cx / (3 * A);
            u[1] = cy / (3 * A);
            if (vertex_ok(c, v) && ring_ok(c)) {
                moved = 1;
                c->moved[v] = 1;
                c->rep->kernel_moves++;
            } else {
                u[0] = ox;
                u[1] = oy;
            }
        }
    }
    free(P);
    free(tmp);
    return moved;
}

/* Sweeps of kernel moves over the non-fixed vertices of bad faces; when a
 * sweep moves nothing, one sweep over their neighbours too (moving a
 * neighbour into its own kernel can open up the kernel of a fold vertex). */
static cm_status kernel_sweeps(ctx *c, int pass, int passes)
{
    int32_t *cand = NULL;
    size_t ncand = 0, cap = 0;
    int widen = 0;
    cm_status st = CM_OK;
    for (int sweep = 0; sweep < KERNEL_SWEEPS; sweep++) {
        double frac = 0.5 + 0.5 * (pass + (double)sweep / KERNEL_SWEEPS) / passes;
        if (cm_progress_tick(c->progress, CM_STAGE_REPAIR, frac)) {
            st = CM_ERR_CANCELED;
            goto out;
        }
        ncand = 0;
        c->stamp++;
        for (int32_t f = 0; f < c->nf; f++) {
            if (!bad(c, f)) continue;
            for (int j = 0; j < 3; j++) {
                int32_t v = c->tri[3 * (size_t)f + j];
                int32_t lo = widen ? c->vf_off[v] : 0, hi = widen ? c->vf_off[v + 1] : 1;
                for (int32_t q = lo; q < hi; q++)
                    for (int i = 0; i < (widen ? 3 : 1); i++) {
                        int32_t w = widen ? c->tri[3 * (size_t)c->vf[q] + i] : v;
                        if (is_fixed(c, w) || c->mark[w] == c->stamp) continue;
                        c->mark[w] = c->stamp;
                        if (ncand == cap) {
                            size_t nc = cap ? 2 * cap : 64;
                            int32_t *t = realloc(cand, nc * sizeof *t);
                            if (!t) { st = CM_ERR_NOMEM; goto out; }
                            cand = t;
                            cap = nc;
                        }
                        cand[ncand++] = w;
                    }
            }
        }
        if (ncand == 0) break;
        qsort(cand, ncand, sizeof *cand, cmp_i32);
        c->rep->rounds++;
        int any = 0;
        for (size_t i = 0; i < ncand; i++) {
            if (i > 0 && i % KERNEL_TICK == 0 && cm_progress_tick(c->progress, CM_STAGE_REPAIR, frac)) {
                st = CM_ERR_CANCELED;
                goto out;
            }
            int r = kernel_move(c, cand[i]);
            if (r < 0) { st = CM_ERR_NOMEM; goto out; }
            any |= r;
        }
        if (!any) {
            if (widen) break;
            widen = 1;
        } else {
            widen = 0;
        }
    }
out:
    free(cand);
    return st;
}

/* ---- driver ---------------------------------------------------------------- */

static int64_t count_flipped(const ctx *c)
{
    int64_t n = 0;
    for (int32_t f = 0; f < c->nf; f++) n += !(area(c, f) > 0);
    return n;
}

cm_status cm_repair_flips(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                          const uint8_t *fixed, double *uv,
                          cm_repair_report *rep, cm_error *err)
{
    return cm_repair_flips_params(pos3, nv, tri, nf, fixed, uv, NULL, NULL, rep, err);
}

cm_status cm_repair_flips_progress(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                                   const uint8_t *fixed, double *uv, const cm_progress *progress,
                                   cm_repair_report *rep, cm_error *err)
{
    return cm_repair_flips_params(pos3, nv, tri, nf, fixed, uv, NULL, progress, rep, err);
}

cm_status cm_repair_flips_params(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                                 const uint8_t *fixed, double *uv, const cm_repair_params *params,
                                 const cm_progress *progress, cm_repair_report *rep, cm_error *err)
{
    cm_repair_report local;
    if (!rep) rep = &local;
    memset(rep, 0, sizeof *rep);
    double budget = params ? params->work_budget : 0;
    if (!(budget >= 0) || !isfinite(budget))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_repair_flips: work budget %g must be >= 0 (0: default)",
                       budget);
    if (!pos3 || !tri || !uv)
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "cm_repair_flips: NULL argument");
    if (nv <= 0 || nf <= 0)
        return cm_fail(err, CM_ERR_EMPTY, 0, -1, "cm_repair_flips: %d vertices, %d faces", (int)nv, (int)nf);
    for (size_t h = 0; h < 3 * (size_t)nf; h++)
        if (tri[h] < 0 || tri[h] >= nv)
            return cm_fail(err, CM_ERR_INDEX_RANGE, 0, (int64_t)(h / 3),
                           "face %lld refers to vertex %d of %d", (long long)(h / 3), (int)tri[h], (int)nv);

    ctx c;
    memset(&c, 0, sizeof c);
    c.pos3 = pos3; c.tri = tri; c.nv = nv; c.nf = nf; c.user_fixed = fixed; c.uv = uv; c.rep = rep;
    c.progress = progress;
    if (budget == 0) budget = WORK_BASE + WORK_PER_FACE * nf;
    c.work_left = budget;
    rep->work_budget = budget;
    c.tau = cm_uv_bad_tau(uv, tri, nf);   /* distortion.h */
    rep->flipped_before = count_flipped(&c);
    int64_t nbad = 0;
    for (int32_t f = 0; f < nf; f++) nbad += bad(&c, f);
    if (nbad == 0) { rep->flipped_after = rep->flipped_before; return CM_OK; }

    cm_status st = build_adjacency(&c);
    c.moved = calloc((size_t)nv, 1);
    c.mark = calloc((size_t)nv, sizeof *c.mark);
    c.maxS = nv < MAX_REGION ? nv : MAX_REGION;
    c.S = malloc((size_t)c.maxS * sizeof *c.S);
    c.saved = malloc(2 * (size_t)c.maxS * sizeof *c.saved);
    c.row_off = malloc(((size_t)c.maxS + 1) * sizeof *c.row_off);
    c.simrow = malloc((size_t)c.maxS);
    if (st == CM_OK && (!c.moved || !c.mark || !c.S || !c.saved || !c.row_off || !c.simrow)) st = CM_ERR_NOMEM;

    /* Tutte regions first (smooth, least distortion), with the boundary
     * fixed and then, for a natural boundary, free; kernel moves only for
     * what is left, in the same order. */
    int passes = fixed ? 1 : 2;
    int canceled = 0;
    for (int pass = 0; pass < passes && st == CM_OK && !canceled; pass++) {
        c.free_boundary = pass == 1;
        for (int32_t f = 0; f < nf && st == CM_OK && !canceled; f++) {
            if (!bad(&c, f)) continue;
            c.frac = 0.5 * (pass + (double)f / nf) / passes;
            st = repair_face_tutte(&c, f);   /* CM_ERR_CANCELED from inside a solve */
            if (st == CM_OK) canceled = cm_progress_tick(progress, CM_STAGE_REPAIR, c.frac);
        }
    }
    if (canceled) st = CM_ERR_CANCELED;
    for (int pass = 0; pass < passes && st == CM_OK; pass++) {
        c.free_boundary = pass == 1;
        st = kernel_sweeps(&c, pass, passes);
    }

    if (st == CM_OK) {
        rep->flipped_after = count_flipped(&c);
        for (int32_t f = 0; f < nf; f++) {
            if (area(&c, f) > 0) continue;
            const int32_t *t = tri + 3 * (size_t)f;
            rep->unrepairable_faces += is_fixed(&c, t[0]) && is_fixed(&c, t[1]) && is_fixed(&c, t[2]);
        }
        for (int32_t v = 0; v < nv; v++) rep->moved_vertices += c.moved[v];
    }
    free(c.vf_off); free(c.vf); free(c.boundary); free(c.moved); free(c.mark);
    free(c.S); free(c.saved); free(c.row_off); free(c.simrow); free(c.col); free(c.wt); free(c.wf);
    free(c.ring); free(c.ring_wind);
    rep->work = budget - c.work_left;
    if (st == CM_ERR_CANCELED) return cm_fail(err, st, 0, -1, "canceled during repair");
    if (st != CM_OK)
        return cm_fail(err, st, 0, -1, "out of memory repairing %lld bad faces", (long long)nbad);
    return CM_OK;
}
