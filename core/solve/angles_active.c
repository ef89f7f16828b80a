/* angles_active.c - stage 1: the angle QP of paper section 2.3 (problem in
 * angles.h) by a primal-dual active-set method with all-at-once working-set
 * updates (Hintermueller, Ito, Kunisch, SIAM J. Optim. 13, 2002). The
 * default solver; angles.c falls back to its interior point when this one
 * gives up.
 *
 * The objective's Hessian 2W is diagonal, which is what makes this cheap.
 * A working set W of inequalities is held as equalities: fixed corners
 * (a_h = angle_margin), Delaunay rows (a_h + a_twin = pi - theta_margin)
 * and AT_MOST vertex rows (sum = target - theta_margin). With B the rows
 * of W plus the face and EQUAL vertex rows, r their right-hand sides,
 * D = diag(1/(2 w_h)) on the free corners and 0 on fixed ones, and
 * a~ = alpha on free, angle_margin on fixed corners, stationarity on the
 * free corners, 2 w_h (a_h - alpha_h) + (B'y)_h = 0, gives a = a~ - D B'y,
 * and B a = r gives
 *     (B D B') y = B a~ - r.
 * The face rows touch disjoint corner triples, so their block of B D B' is
 * diagonal (s_f = the sum of D over face f) and is eliminated exactly.
 * With R the other rows (vertex and Delaunay), the Schur complement is
 *     S = R P R',   P = blockdiag_f (D_f - d_f d_f' / s_f)   (3x3 per face),
 *     S y_R = g_R - R D Af' (g_f / s_f),   y_f = (g_f - (D R'y_R)_f) / s_f,
 * where g = B a~ - r. Rows couple iff they touch corners of a common face:
 * vertex rows give the 1-ring stencil of a cotan Laplacian (~7 nonzeros a
 * row); a Delaunay row touches the two faces of its edge. S is factored by
 * CHOLMOD (sparse.h), one numeric factorization per iteration.
 *
 * Multiplier signs (Lagrangian f + y'(B a - r) - z'(a - margin)): y of face
 * and EQUAL rows is free; AT_MOST and Delaunay rows need y >= 0; a fixed
 * corner needs its reduced gradient z_h = 2 w_h (margin - alpha_h) + (B'y)_h
 * >= 0. After each solve every violated inequality outside W enters and
 * every member of W with a multiplier of the wrong sign leaves, all at once.
 * When neither happens the KKT conditions hold up to rounding. W starts as
 * the inequalities that alpha itself violates. On intrinsic Delaunay
 * triangulations (the pipeline's default) that takes 3-6 iterations
 * (camelhead, its subdivisions to 1.45M faces). Convergence is not
 * guaranteed for this problem: the dual Hessian on the inequality
 * multipliers is not an M-matrix (HIK's condition), and on the raw
 * camelhead, whose strips of slivers put two soft angles of a face on two
 * Delaunay rows, ~50 constraints keep flipping with the weighted
 * objective. PDAS that converges has fewer infeasible pairs (violated
 * non-members, members with a wrong-sign multiplier) every iteration, so
 * 5 iterations without a new low, a repeated W, or the iteration cap hand
 * over to the interior point. (Tried and dropped: a projected-Newton line
 * search on the dual, which crawls there with steps of 2^-7, and
 * Judice-Pires/Murty single-pivot steps, still at 12 infeasible pairs
 * after 200 iterations.)
 *
 * Redundant rows: a row of W whose corners are all fixed or determined by
 * their faces (every other corner there fixed) is a zero row of S; it is
 * implied by the others (or contradicts them), so it is solved as an
 * identity row with multiplier 0 and the residual check below tells the
 * two cases apart. (With the default margins, angle = theta = 1e-3, a
 * corner fixed at the margin opposite a face with two fixed corners makes
 * exactly such an edge.) A dependency that is not structural shows as a
 * factorization that is not positive definite.
 *
 * Pattern: every vertex row (EQUAL and AT_MOST) is in S for good; an AT_MOST
 * row outside W is an identity row (1 on the diagonal, 0 elsewhere and in
 * the right-hand side), so it enters and leaves W by values alone. Delaunay
 * rows join S when their edge first enters W and then stay (identity rows
 * while outside W): a grow-only pattern, re-analysed (a new cm_sparse) only
 * when an edge outside it enters W; each analysis also takes in every edge
 * within 0.1 rad of its bound, which on camelhead costs 10% more factor
 * nonzeros and saves two of three analyses. Holding all ~3 nv interior
 * edges from the start would keep one analysis but make S four times
 * larger and its factor much denser, for the few percent of edges that
 * ever become active.
 *
 * Reuse: after a small change of W (at most LOWRANK_MAX_CHANGES members,
 * the pattern kept) S differs from the last factored S0 in a few rows:
 * S = S0 + E M E' with M of rank about 2 per change (a fixed corner
 * changes one face's 3 x 3 block, a Delaunay row toggles between an
 * identity row and its couplings). lowrank.h solves with S through S0's
 * factor by the Woodbury identity: one blocked solve for the r columns of
 * the change (r / 3 single solves, measured), then one solve per
 * right-hand side. A factorization costs about 12 single solves on 1.45M
 * faces (1.8 s against 0.15 s), so LOWRANK_MAX_RANK = 24 bounds the cost
 * below a factorization's. The change is always taken against S0, so it
 * accumulates over reused iterations until it outgrows the bounds; the
 * iteration is then solved by a new factorization. (Replaced 2026-12-15:
 * conjugate gradients preconditioned by S0's factor with a fixed budget
 * of 10 iterations, which on 1.45M faces failed at 5 changes and then paid
 * the 10 solves on top of the factorization.)
 *
 * Tolerances: an inequality outside W is violated when beyond its bound by
 * more than 1e-14 rad; a multiplier is of the wrong sign when below -1e-14
 * rad in the units of its corners (multiplier / (2w), with the largest
 * 1/(2w) among the corners it touches). Each solve is refined (up to 3
 * times with the same factor) until the equalities of W hold to 1e-14 rad;
 * above 1e-9 rad after that, W is inconsistent; an iteration solved by a
 * low-rank update that stays above 1e-14 rad is solved again after a
 * factorization. The residuals are reported as the interior point's (angles.c) and must meet
 * params->tolerance.
 * Giving up (CM_ERR_NOT_CONVERGED, rep->fallback says why): the iteration
 * cap min(50, max_iterations); oscillation or a working set seen before
 * (CM_ANGLE_FALLBACK_CYCLE); a factorization that is not positive definite
 * or an inconsistent W (dependent rows; infeasible data usually shows this
 * way); residuals above the tolerance.
 * Memory: O(nf) arrays allocated before the loop; inside it a pattern
 * change reallocates (the pattern arrays, S0's values and the cm_sparse)
 * and a reused iteration holds its low-rank update (n x r doubles, r <=
 * LOWRANK_MAX_RANK: 167 MB at 1.45M faces, below the factor it saves).
 * Progress and cancellation: besides the report at the top of each
 * iteration, one iteration reports (and can be canceled) after building a
 * new pattern, before and after each factorization or low-rank update and
 * before every solve: on 1.45M faces one iteration
 * takes seconds, and a job's time limit must stop it within about one
 * factorization (CHOLMOD itself cannot be interrupted; the first one also
 * does the symbolic analysis). The reports change nothing else, so the
 * result stays bit-reproducible; their fraction advances within an
 * iteration but stays below the next one's.
 */
#include "angles.h"
#include "circlemap_error.h"
#include "lowrank.h"
#include "sparse.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX_ITERATIONS 50
#define WEIGHT_ALPHA_FLOOR 1e-6  /* w = 1/max(alpha, this)^2, as angles.c */
#define VIOLATION_TOL 1e-14      /* radians */
#define MULTIPLIER_TOL 1e-14     /* radians: multiplier / (2w) */
#define REFINE_TOL 1e-14         /* radians, equalities of W */
#define INCONSISTENT_TOL 1e-9    /* radians, equalities of W after refinement */
#define MAX_REFINE 3
#define ACTIVE_TOL 1e-8          /* radians, for the active counts (as angles.c) */
#define EXPECTED_ITERATIONS 6.0  /* for the progress fraction only */
#define PATTERN_SLACK 0.1        /* radians: edges this close to their bound join S's pattern */
#define STALL_ITERATIONS 5       /* without a new least infeasible count: oscillation */
#define LOWRANK_MAX_CHANGES 12   /* working-set changes for which a low-rank update is tried */
#define LOWRANK_MAX_ROWS 160     /* rows of S a low-rank change may touch: Jacobi on the dense
                                    m x m M costs ~6 m^3 per sweep (measured m = 2-3 per change,
                                    6-48 on the shared meshes and camelhead x64) */
#define LOWRANK_MAX_RANK 24      /* its rank: r blocked solves of n doubles each */

typedef struct as {
    const cm_tri *t;
    const double *alpha;
    double am, dmax;         /* angle margin, pi - theta margin */
    const double *amh;       /* per-corner margins or NULL (AM) */
    int32_t nf, nh, ne;      /* faces, corners, interior edges */
    int32_t nvr, npe, n;     /* vertex rows, Delaunay rows in S, n = nvr + npe */
    double *w, *dd;          /* nh: weight, 1/(2w) */
    int32_t *hrow;           /* nh: vertex row of corner h, or -1 */
    int32_t *hedge;          /* nh: interior edge of halfedge h, or -1 */
    int32_t *edge_h;         /* ne: its smaller halfedge */
    uint8_t *row_at_most;    /* nvr */
    double *row_rhs;         /* nvr: target, or target - theta margin */
    double *row_scale;       /* nvr: largest 1/(2w) among the row's corners */
    int32_t *erow;           /* ne: row of edge e in S, or -1 */
    int32_t *pat_edge;       /* ne (npe used): edge of Delaunay row nvr + k */
    uint8_t *fixed, *ract, *eact;  /* working set: nh, nvr, ne */
    uint8_t *redundant;      /* n: row of W solved as an identity row */
    int32_t *colptr, *rowidx, *diag;   /* S's upper triangle (CSC), diagonal positions */
    int32_t *fslot_ptr, *fslot;        /* per face: value positions of its entries */
    cm_sparse *sp;
    double *a, *y, *dy, *yf, *dyf, *bty, *dbty;  /* iterate, multipliers, B'y */
    double *rhs, *grow, *gface, *sf, *rsum;
    uint64_t hash, *hist;    /* working-set hash, one per iteration */
    double *val0;            /* S's values at its last factorization (S0) */
    cm_lowrank *lr;          /* this iteration solves through S0's factor, or NULL */
    const cm_progress *progress; /* may be NULL */
    int it;                  /* current iteration, for the reports */
    double frac;             /* fraction of the last report */
} as;

static void *xalloc(size_t count, size_t size) { return malloc((count ? count : 1) * size); }

/* A report inside iteration q->it (see the header): the fraction moves a
 * step `sub` of the way into the iteration (0 <= sub < 1, never back), so
 * that it stays below the next iteration's report. CM_ERR_CANCELED when
 * the caller asks to stop. */
static cm_status inner_tick(as *q, double sub, const char *where, cm_error *err)
{
    double f = fmin(0.99, (q->it + sub) / EXPECTED_ITERATIONS);
    if (f > q->frac) q->frac = f;
    if (!cm_progress_tick(q->progress, CM_STAGE_ANGLES, q->frac)) return CM_OK;
    return cm_fail(err, CM_ERR_CANCELED, 0, -1, "canceled in the angle QP at iteration %d (%s)", q->it, where);
}

static void as_free(as *q)
{
    cm_lowrank_free(q->lr);
    cm_sparse_free(q->sp);
    void *p[] = {q->w, q->dd, q->hrow, q->hedge, q->edge_h, q->row_at_most, q->row_rhs, q->row_scale,
                 q->erow, q->pat_edge, q->fixed, q->ract, q->eact, q->redundant, q->colptr, q->rowidx,
                 q->diag, q->fslot_ptr, q->fslot, q->a, q->y, q->dy, q->yf, q->dyf, q->bty, q->dbty,
                 q->rhs, q->grow, q->gface, q->sf, q->rsum, q->hist, q->val0};
    for (size_t i = 0; i < sizeof p / sizeof p[0]; i++) free(p[i]);
}

/* Working-set hash: the sum of a mixed key per member (order-free, so it
 * updates in O(1) per change). A collision can only cause a needless
 * fallback. */
static uint64_t member_key(uint64_t kind, uint64_t index)
{
    uint64_t x = (kind << 40) ^ index ^ 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
}

static int row_active(const as *q, int32_t r)
{
    return r < q->nvr ? q->ract[r] : q->eact[q->pat_edge[r - q->nvr]];
}

/* The rows of S touching face f's corners, as (row, corner 0..2) pairs in
 * a fixed order (vertex rows, then Delaunay rows); at most 6, all distinct
 * (the three corners sit at distinct vertices and face distinct edges). */
static int face_incidences(const as *q, int32_t f, int32_t row[6], int32_t cor[6])
{
    int k = 0;
    for (int i = 0; i < 3; i++) {
        int32_t r = q->hrow[3 * f + i];
        if (r >= 0) { row[k] = r; cor[k++] = i; }
    }
    for (int i = 0; i < 3; i++) {
        int32_t e = q->hedge[3 * f + i];
        if (e >= 0 && q->erow[e] >= 0) { row[k] = q->erow[e]; cor[k++] = i; }
    }
    return k;
}

static int cmp_int32(const void *a, const void *b)
{
    int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return (x > y) - (x < y);
}

/* Insertion sort for the usual short columns, qsort for high-valence ones. */
static void sort_ints(int32_t *v, int32_t n)
{
    if (n > 32) {
        qsort(v, (size_t)n, sizeof *v, cmp_int32);
        return;
    }
    for (int32_t i = 1; i < n; i++) {
        int32_t x = v[i], j = i;
        for (; j > 0 && v[j - 1] > x; j--) v[j] = v[j - 1];
        v[j] = x;
    }
}

/* S's pattern for the current rows (all vertex rows, the npe Delaunay rows)
 * and a fresh cm_sparse for it. Columns hold rows <= column; every row has
 * its diagonal (it touches at least one corner). */
static cm_status build_pattern(as *q, cm_error *err)
{
    int32_t n = q->nvr + q->npe, row[6], cor[6];
    q->n = n;
    size_t nslot = 0;
    for (int32_t f = 0; f < q->nf; f++) {
        int k = face_incidences(q, f, row, cor);
        q->fslot_ptr[f] = (int32_t)nslot;
        nslot += (size_t)(k * (k + 1) / 2);
    }
    q->fslot_ptr[q->nf] = (int32_t)nslot;
    int32_t *fill = calloc((size_t)n + 1, sizeof *fill);
    int32_t *ri = xalloc(nslot, sizeof *ri);
    int32_t *fs = realloc(q->fslot, (nslot ? nslot : 1) * sizeof *fs);
    if (fs) q->fslot = fs;
    if (!fill || !ri || !fs) {
        free(fill);
        free(ri);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (angle QP pattern, %zu entries)", nslot);
    }
    /* entries with duplicates, bucketed by column */
    int32_t *cp = q->colptr;
    memset(cp, 0, ((size_t)n + 1) * sizeof *cp);
    for (int32_t f = 0; f < q->nf; f++) {
        int k = face_incidences(q, f, row, cor);
        for (int a = 0; a < k; a++)
            for (int b = a; b < k; b++) cp[(row[a] > row[b] ? row[a] : row[b]) + 1]++;
    }
    for (int32_t c = 0; c < n; c++) cp[c + 1] += cp[c];
    memcpy(fill, cp, (size_t)n * sizeof *fill);
    for (int32_t f = 0; f < q->nf; f++) {
        int k = face_incidences(q, f, row, cor);
        for (int a = 0; a < k; a++)
            for (int b = a; b < k; b++) {
                int32_t lo = row[a] < row[b] ? row[a] : row[b], hi = row[a] < row[b] ? row[b] : row[a];
                ri[fill[hi]++] = lo;
            }
    }
    /* sort and merge each column in place */
    int32_t nz = 0;
    for (int32_t c = 0; c < n; c++) {
        int32_t b = cp[c], e = cp[c + 1];
        sort_ints(ri + b, e - b);
        cp[c] = nz;
        for (int32_t p = b; p < e; p++)
            if (nz == cp[c] || ri[nz - 1] != ri[p]) ri[nz++] = ri[p];
        q->diag[c] = nz - 1;    /* the largest row of column c is c */
    }
    cp[n] = nz;
    /* each face's value positions, in face_incidences' pair order */
    for (int32_t f = 0; f < q->nf; f++) {
        int k = face_incidences(q, f, row, cor);
        int32_t s = q->fslot_ptr[f];
        for (int a = 0; a < k; a++)
            for (int b = a; b < k; b++) {
                int32_t lo = row[a] < row[b] ? row[a] : row[b], hi = row[a] < row[b] ? row[b] : row[a];
                int32_t l = cp[hi], u = cp[hi + 1] - 1;
                while (l < u) {
                    int32_t m = (l + u) / 2;
                    if (ri[m] < lo) l = m + 1; else u = m;
                }
                q->fslot[s++] = l;
            }
    }
    free(fill);
    free(q->rowidx);
    q->rowidx = ri;
    double *v0 = realloc(q->val0, ((size_t)nz + 1) * sizeof *v0);
    if (!v0) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (angle QP pattern, %d entries)", (int)nz);
    q->val0 = v0;
    cm_sparse_free(q->sp);
    q->sp = NULL;
    return cm_sparse_create(CM_SPARSE_SYMMETRIC_UPPER, n, n, cp, ri, &q->sp, err);
}

/* S's values for the working set, and s_f; flags the redundant rows.
 * Returns the first face whose corners are all fixed (s_f = 0: its row
 * cannot be met), else -1. */
static int32_t assemble(as *q)
{
    double *val = cm_sparse_values(q->sp);
    memset(val, 0, (size_t)q->colptr[q->n] * sizeof *val);
    int32_t row[6], cor[6];
    int act[6];
    for (int32_t f = 0; f < q->nf; f++) {
        double D[3], P[3][3];
        for (int i = 0; i < 3; i++) D[i] = q->fixed[3 * f + i] ? 0.0 : q->dd[3 * f + i];
        double s = D[0] + D[1] + D[2];
        if (!(s > 0)) return f;
        q->sf[f] = s;
        for (int i = 0; i < 3; i++) {
            /* diagonal D_i (s - D_i) / s, written without the cancellation,
             * so that it is exactly 0 when corner i is fixed or alone free */
            P[i][i] = D[i] * (D[(i + 1) % 3] + D[(i + 2) % 3]) / s;
            for (int j = i + 1; j < 3; j++) P[i][j] = P[j][i] = -D[i] * D[j] / s;
        }
        int k = face_incidences(q, f, row, cor);
        for (int a = 0; a < k; a++) act[a] = row_active(q, row[a]);
        int32_t p = q->fslot_ptr[f];
        for (int a = 0; a < k; a++)
            for (int b = a; b < k; b++, p++)
                if (act[a] && act[b]) val[q->fslot[p]] += P[cor[a]][cor[b]];
    }
    /* A row of W with a zero diagonal is a zero row (P is positive
     * semidefinite, so its off-diagonal entries vanish too). */
    for (int32_t r = 0; r < q->n; r++) {
        int act_r = row_active(q, r);
        q->redundant[r] = act_r && val[q->diag[r]] == 0.0;
        if (!act_r || q->redundant[r]) val[q->diag[r]] = 1.0;
    }
    return -1;
}

/* The equalities of W at x: gface[f] = sum - pi, grow[r] = sum - rhs for
 * rows in W (0 for the others). Returns the largest magnitude. */
static double eq_residual(as *q, const double *x)
{
    const int32_t *twin = q->t->twin;
    double worst = 0.0;
    for (int32_t r = 0; r < q->nvr; r++) q->grow[r] = q->ract[r] ? -q->row_rhs[r] : 0.0;
    for (int32_t h = 0; h < q->nh; h++) {
        int32_t r = q->hrow[h];
        if (r >= 0 && q->ract[r]) q->grow[r] += x[h];
    }
    for (int32_t k = 0; k < q->npe; k++) {
        int32_t e = q->pat_edge[k], h = q->edge_h[e];
        q->grow[q->nvr + k] = q->eact[e] ? x[h] + x[twin[h]] - q->dmax : 0.0;
    }
    for (int32_t r = 0; r < q->n; r++) worst = fmax(worst, fabs(q->grow[r]));
    for (int32_t f = 0; f < q->nf; f++) {
        q->gface[f] = (x[3 * f] + x[3 * f + 1]) + x[3 * f + 2] - M_PI;
        worst = fmax(worst, fabs(q->gface[f]));
    }
    return worst;
}

/* Solve (B D B') [ysol_R; ysol_f] = [grow; gface] through S (factored) and
 * give bt = B' ysol per corner. Rows outside W and redundant rows get 0. */
static cm_status solve(as *q, double *ysol, double *yfs, double *bt, cm_error *err)
{
    double *rhs = q->rhs;
    for (int32_t r = 0; r < q->n; r++) rhs[r] = q->grow[r];
    for (int32_t h = 0; h < q->nh; h++) {
        if (q->fixed[h]) continue;
        double c = q->dd[h] * q->gface[h / 3] / q->sf[h / 3];
        int32_t r = q->hrow[h], e = q->hedge[h];
        if (r >= 0 && q->ract[r]) rhs[r] -= c;
        if (e >= 0 && q->eact[e]) rhs[q->erow[e]] -= c;
    }
    for (int32_t r = 0; r < q->n; r++)
        if (q->redundant[r]) rhs[r] = 0.0;
    if (q->n > 0) {
        cm_status st;
        if ((st = inner_tick(q, q->lr ? 0.2 : 0.8, "solve", err)) != CM_OK) return st;
        st = q->lr ? cm_lowrank_solve(q->lr, rhs, ysol, err) : cm_sparse_solve(q->sp, rhs, ysol, err);
        if (st != CM_OK) return st;
    }
    for (int32_t f = 0; f < q->nf; f++) {
        double acc = 0.0;
        for (int32_t h = 3 * f; h < 3 * f + 3; h++) {
            int32_t r = q->hrow[h], e = q->hedge[h];
            double th = 0.0;
            if (r >= 0 && q->ract[r]) th += ysol[r];
            if (e >= 0 && q->eact[e]) th += ysol[q->erow[e]];
            bt[h] = th;
            if (!q->fixed[h]) acc += q->dd[h] * th;
        }
        double yff = (q->gface[f] - acc) / q->sf[f];
        yfs[f] = yff;
        for (int32_t h = 3 * f; h < 3 * f + 3; h++) bt[h] += yff;
    }
    return CM_OK;
}

/* Weights, interior edges, vertex rows and the arrays of the loop. */
static cm_status setup(as *q, const uint8_t *kind, const double *target, int32_t drop,
                       const cm_angle_params *p, cm_error *err)
{
    const cm_tri *t = q->t;
    int32_t nv = t->nv, nh = q->nh;
    size_t snh = (size_t)nh, snf = (size_t)q->nf;
    q->w = xalloc(snh, sizeof *q->w);
    q->dd = xalloc(snh, sizeof *q->dd);
    q->hrow = xalloc(snh, sizeof *q->hrow);
    q->hedge = xalloc(snh, sizeof *q->hedge);
    q->edge_h = xalloc(snh / 2 + 1, sizeof *q->edge_h);
    int32_t *vrow = xalloc((size_t)nv, sizeof *vrow), *cnt = calloc(nv ? (size_t)nv : 1, sizeof *cnt);
    if (!q->w || !q->dd || !q->hrow || !q->hedge || !q->edge_h || !vrow || !cnt) goto nomem;
    for (int32_t h = 0; h < nh; h++) {
        double al = fmax(q->alpha[h], WEIGHT_ALPHA_FLOOR);
        q->w[h] = p->unweighted ? 1.0 : 1.0 / (al * al);
        q->dd[h] = 0.5 / q->w[h];
        int32_t g = t->twin[h];
        q->hedge[h] = -1;
        if (g > h) q->edge_h[q->ne++] = h;
        cnt[t->tri[cm_prev(h)]]++;
    }
    for (int32_t e = 0; e < q->ne; e++) {
        q->hedge[q->edge_h[e]] = e;
        q->hedge[t->twin[q->edge_h[e]]] = e;
    }
    for (int32_t v = 0; v < nv; v++)
        vrow[v] = (cnt[v] == 0 || kind[v] == CM_VROW_NONE || v == drop) ? -1 : q->nvr++;
    size_t nvr = (size_t)q->nvr, ne = (size_t)q->ne, cap = nvr + ne;
    q->row_at_most = xalloc(nvr, 1);
    q->row_rhs = xalloc(nvr, sizeof *q->row_rhs);
    q->row_scale = calloc(nvr ? nvr : 1, sizeof *q->row_scale);
    q->erow = xalloc(ne, sizeof *q->erow);
    q->pat_edge = xalloc(ne, sizeof *q->pat_edge);
    q->fixed = calloc(snh ? snh : 1, 1);
    q->ract = xalloc(nvr, 1);
    q->eact = calloc(ne ? ne : 1, 1);
    q->colptr = xalloc(cap + 1, sizeof *q->colptr);
    q->diag = xalloc(cap, sizeof *q->diag);
    q->fslot_ptr = xalloc(snf + 1, sizeof *q->fslot_ptr);
    q->a = xalloc(snh, sizeof *q->a);
    q->bty = xalloc(snh, sizeof *q->bty);
    q->dbty = xalloc(snh, sizeof *q->dbty);
    q->y = calloc(cap ? cap : 1, sizeof *q->y);
    q->dy = xalloc(cap, sizeof *q->dy);
    q->rhs = xalloc(cap, sizeof *q->rhs);
    q->grow = xalloc(cap, sizeof *q->grow);
    q->yf = xalloc(snf, sizeof *q->yf);
    q->dyf = xalloc(snf, sizeof *q->dyf);
    q->gface = xalloc(snf, sizeof *q->gface);
    q->sf = xalloc(snf, sizeof *q->sf);
    q->rsum = xalloc(nvr, sizeof *q->rsum);
    q->redundant = calloc(cap ? cap : 1, 1);
    q->hist = xalloc(MAX_ITERATIONS + 1, sizeof *q->hist);
    if (!q->row_at_most || !q->row_rhs || !q->row_scale || !q->erow || !q->pat_edge || !q->fixed ||
        !q->ract || !q->eact || !q->colptr || !q->diag || !q->fslot_ptr || !q->a || !q->bty ||
        !q->dbty || !q->y || !q->dy || !q->rhs || !q->grow || !q->yf || !q->dyf || !q->gface ||
        !q->sf || !q->rsum || !q->redundant || !q->hist)
        goto nomem;
    for (int32_t v = 0; v < nv; v++) {
        int32_t r = vrow[v];
        if (r < 0) continue;
        q->row_at_most[r] = kind[v] == CM_VROW_AT_MOST;
        q->row_rhs[r] = q->row_at_most[r] ? target[v] - p->theta_margin : target[v];
        q->ract[r] = !q->row_at_most[r];   /* EQUAL rows are always in W */
    }
    for (int32_t h = 0; h < nh; h++) {
        int32_t r = vrow[t->tri[cm_prev(h)]];
        q->hrow[h] = r;
        if (r >= 0) q->row_scale[r] = fmax(q->row_scale[r], q->dd[h]);
    }
    for (int32_t e = 0; e < q->ne; e++) q->erow[e] = -1;
    free(vrow);
    free(cnt);
    return CM_OK;
nomem:
    free(vrow);
    free(cnt);
    return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (angle QP active set, %d faces)", (int)q->nf);
}

/* The positivity bound of corner h. */
#define AM(q, h) ((q)->amh ? (q)->amh[h] : (q)->am)

/* Edge e enters S's pattern (takes effect at the next build_pattern). */
static void pattern_add(as *q, int32_t e)
{
    q->erow[e] = q->nvr + q->npe;
    q->pat_edge[q->npe++] = e;
}

/* One solve for the working set: a, y, yf, bty; refined until the
 * equalities of W hold to REFINE_TOL. Returns their final residual. */
static cm_status solve_working_set(as *q, double *eq_res, cm_error *err)
{
    for (int32_t h = 0; h < q->nh; h++) q->a[h] = q->fixed[h] ? AM(q, h) : q->alpha[h];
    eq_residual(q, q->a);
    cm_status st = solve(q, q->y, q->yf, q->bty, err);
    if (st != CM_OK) return st;
    for (int32_t h = 0; h < q->nh; h++)
        if (!q->fixed[h]) q->a[h] -= q->dd[h] * q->bty[h];
    double res = eq_residual(q, q->a);
    for (int pass = 0; pass < MAX_REFINE && res > REFINE_TOL; pass++) {
        if ((st = solve(q, q->dy, q->dyf, q->dbty, err)) != CM_OK) return st;
        for (int32_t r = 0; r < q->n; r++) q->y[r] += q->dy[r];
        for (int32_t f = 0; f < q->nf; f++) q->yf[f] += q->dyf[f];
        for (int32_t h = 0; h < q->nh; h++) {
            q->bty[h] += q->dbty[h];
            if (!q->fixed[h]) q->a[h] -= q->dd[h] * q->dbty[h];
        }
        res = eq_residual(q, q->a);
    }
    *eq_res = res;
    return CM_OK;
}

/* Membership changes keep the hash current. */
static void set_member(as *q, uint8_t *flag, uint8_t in, uint64_t kind, uint64_t index)
{
    if (*flag == in) return;
    *flag = in;
    if (in) q->hash += member_key(kind, index);
    else q->hash -= member_key(kind, index);
}

/* W0: the inequalities alpha itself violates. */
static void initial_working_set(as *q)
{
    const int32_t *twin = q->t->twin;
    for (int32_t h = 0; h < q->nh; h++) q->a[h] = q->alpha[h];
    for (int32_t r = 0; r < q->nvr; r++) q->rsum[r] = 0.0;
    for (int32_t h = 0; h < q->nh; h++) {
        if (q->hrow[h] >= 0) q->rsum[q->hrow[h]] += q->alpha[h];
        if (q->alpha[h] < AM(q, h) - VIOLATION_TOL) set_member(q, &q->fixed[h], 1, 0, (uint64_t)h);
    }
    for (int32_t r = 0; r < q->nvr; r++)
        if (q->row_at_most[r] && q->rsum[r] > q->row_rhs[r] + VIOLATION_TOL)
            set_member(q, &q->ract[r], 1, 1, (uint64_t)r);
    for (int32_t e = 0; e < q->ne; e++) {
        int32_t h = q->edge_h[e];
        double s = q->alpha[h] + q->alpha[twin[h]];
        if (s > q->dmax + VIOLATION_TOL) {
            set_member(q, &q->eact[e], 1, 2, (uint64_t)e);
            pattern_add(q, e);
        } else if (s > q->dmax - PATTERN_SLACK) {
            pattern_add(q, e);
        }
    }
}

/* Whether inequality (kind, i) belongs in W given the iterate: a member
 * stays while its multiplier has the right sign, a non-member enters when
 * violated. kind 0: positivity of corner i, 1: AT_MOST vertex row i (rsum
 * current), 2: Delaunay row of edge i. */
static uint8_t wanted(const as *q, int kind, int32_t i)
{
    if (kind == 0) {
        if (q->fixed[i]) return (2.0 * q->w[i] * (AM(q, i) - q->alpha[i]) + q->bty[i]) * q->dd[i] >= -MULTIPLIER_TOL;
        return q->a[i] < AM(q, i) - VIOLATION_TOL;
    }
    if (kind == 1) {
        if (q->ract[i]) return q->y[i] * q->row_scale[i] >= -MULTIPLIER_TOL;
        return q->rsum[i] > q->row_rhs[i] + VIOLATION_TOL;
    }
    int32_t h = q->edge_h[i], g = q->t->twin[h];
    if (q->eact[i]) return q->y[q->erow[i]] * fmax(q->dd[h], q->dd[g]) >= -MULTIPLIER_TOL;
    return q->a[h] + q->a[g] > q->dmax + VIOLATION_TOL;
}

static uint8_t *member_flag(as *q, int kind, int32_t i)
{
    return kind == 0 ? &q->fixed[i] : kind == 1 ? &q->ract[i] : &q->eact[i];
}

/* The number of infeasible pairs of the iterate: members of W with a
 * multiplier of the wrong sign, violated non-members. */
static int64_t infeasible_pairs(as *q)
{
    int64_t count = 0;
    int32_t len[3] = {q->nh, q->nvr, q->ne};
    for (int32_t r = 0; r < q->nvr; r++) q->rsum[r] = 0.0;
    for (int32_t h = 0; h < q->nh; h++)
        if (q->hrow[h] >= 0) q->rsum[q->hrow[h]] += q->a[h];
    for (int kind = 0; kind < 3; kind++)
        for (int32_t i = 0; i < len[kind]; i++) {
            if (kind == 1 && !q->row_at_most[i]) continue;
            count += wanted(q, kind, i) != *member_flag(q, kind, i);
        }
    return count;
}

/* Flip a pair, keeping the hash and S's pattern current. */
static void flip(as *q, int kind, int32_t i, int *grow_pattern)
{
    uint8_t *f = member_flag(q, kind, i);
    set_member(q, f, (uint8_t)!*f, (uint64_t)kind, (uint64_t)i);
    if (kind == 2 && *f && q->erow[i] < 0) { pattern_add(q, i); *grow_pattern = 1; }
}

/* The block update of W (every infeasible pair flips, all at once: the
 * primal-dual active-set step). Returns the number of flips. */
static int64_t block_update(as *q, int *grow_pattern)
{
    const int32_t *twin = q->t->twin;
    int64_t changes = 0;
    int32_t len[3] = {q->nh, q->nvr, q->ne};
    /* decide from the iterate first, then flip: wanted() reads W */
    for (int kind = 0; kind < 3; kind++)
        for (int32_t i = 0; i < len[kind]; i++) {
            if (kind == 1 && !q->row_at_most[i]) continue;
            uint8_t *f = member_flag(q, kind, i);
            if (wanted(q, kind, i) != *f) *f |= 2;   /* marked */
        }
    for (int kind = 0; kind < 3; kind++)
        for (int32_t i = 0; i < len[kind]; i++) {
            uint8_t *f = member_flag(q, kind, i);
            if (!(*f & 2)) continue;
            *f &= 1;
            flip(q, kind, i, grow_pattern);
            changes++;
        }
    /* a new analysis anyway: take in the edges close to their bound too */
    if (*grow_pattern)
        for (int32_t e = 0; e < q->ne; e++) {
            int32_t h = q->edge_h[e];
            if (q->erow[e] < 0 && q->a[h] + q->a[twin[h]] > q->dmax - PATTERN_SLACK) pattern_add(q, e);
        }
    return changes;
}

/* Residuals in the interior point's units (angles.c), objective, outputs
 * and the active counts. */
static void finish(as *q, double *alpha_hat, double *theta, cm_angle_report *rep)
{
    const int32_t *twin = q->t->twin;
    const double *a = q->a;
    double pres = eq_residual(q, a), dres = 0.0, gap = 0.0, obj = 0.0;
    double amin = INFINITY, tmin = INFINITY, tmax = -INFINITY;
    int64_t apos = 0, adel = 0, abd = 0;
    for (int32_t r = 0; r < q->nvr; r++) q->rsum[r] = 0.0;
    for (int32_t h = 0; h < q->nh; h++) {
        int32_t r = q->hrow[h], e = q->hedge[h], g = twin[h];
        if (r >= 0) q->rsum[r] += a[h];
        double d = a[h] - q->alpha[h];
        obj += q->w[h] * d * d;
        pres = fmax(pres, AM(q, h) - a[h]);
        /* stationarity with the sign-constrained multipliers clamped */
        double yv = 0.0, ye = 0.0, z = 0.0, yfh = q->yf[h / 3];
        if (r >= 0 && q->ract[r]) yv = q->row_at_most[r] ? fmax(0.0, q->y[r]) : q->y[r];
        if (e >= 0 && q->eact[e]) ye = fmax(0.0, q->y[q->erow[e]]);
        if (q->fixed[h]) z = fmax(0.0, 2.0 * q->w[h] * d + yfh + yv + ye);
        double rd = 2.0 * q->w[h] * d + yfh + yv + ye - z;
        double mag = fabs(2.0 * q->w[h] * d) + fabs(yfh) + fabs(yv) + fabs(ye) + z;
        dres = fmax(dres, fabs(rd) / fmax(2.0 * q->w[h], mag));
        gap = fmax(gap, z * fabs(a[h] - AM(q, h)) * q->dd[h]);
        alpha_hat[h] = a[h];
        amin = fmin(amin, a[h]);
        if (a[h] - AM(q, h) <= ACTIVE_TOL) apos++;
        theta[h] = g < 0 ? M_PI - a[h] : M_PI - a[h] - a[g];
        tmin = fmin(tmin, theta[h]);
        tmax = fmax(tmax, theta[h]);
        if (g > h) {
            double s = a[h] + a[g] - q->dmax;
            pres = fmax(pres, s);
            if (-s <= ACTIVE_TOL) adel++;
            if (q->eact[e]) gap = fmax(gap, fmax(0.0, q->y[q->erow[e]]) * fabs(s) * fmax(q->dd[h], q->dd[g]));
        }
    }
    for (int32_t r = 0; r < q->nvr; r++) {
        if (!q->row_at_most[r]) continue;
        double s = q->rsum[r] - q->row_rhs[r];
        pres = fmax(pres, s);
        if (-s <= ACTIVE_TOL) abd++;
        if (q->ract[r]) gap = fmax(gap, fmax(0.0, q->y[r]) * fabs(s) * q->row_scale[r]);
    }
    rep->primal_residual = pres;
    rep->dual_residual = dres;
    rep->gap = gap;
    rep->objective = obj;
    rep->min_angle = amin;
    rep->theta_min = tmin;
    rep->theta_max = tmax;
    rep->active_positivity = apos;
    rep->active_delaunay = adel;
    rep->active_boundary = abd;
}

static cm_status give_up(cm_angle_report *rep, int reason, cm_error *err, const char *what, int it)
{
    rep->fallback = reason;
    return cm_fail(err, CM_ERR_NOT_CONVERGED, 0, -1, "angle QP active set: %s (after %d iterations)", what, it);
}

cm_status cm_angles_active_set(const cm_tri *t, const double *alpha,
                               const uint8_t *vrow_kind, const double *vrow_target, int32_t drop,
                               const cm_angle_params *p, const cm_progress *progress,
                               double *alpha_hat, double *theta,
                               cm_angle_report *rep, cm_error *err)
{
    as q;
    memset(&q, 0, sizeof q);
    q.t = t;
    q.alpha = alpha;
    q.am = p->angle_margin;
    q.amh = p->corner_margin;
    q.dmax = M_PI - p->theta_margin;
    q.nf = t->nf;
    q.nh = 3 * t->nf;
    q.progress = progress;
    int cap = p->max_iterations < MAX_ITERATIONS ? p->max_iterations : MAX_ITERATIONS;
    int it = 0, grow_pattern = 1;
    int64_t changes = 0, least_infeasible = INT64_MAX;
    int stall = 0;
    cm_status st = setup(&q, vrow_kind, vrow_target, drop, p, err);
    if (st != CM_OK) goto out;
    initial_working_set(&q);
    q.hist[0] = q.hash;
    for (;;) {
        if (it >= cap) {
            st = give_up(rep, CM_ANGLE_FALLBACK_ITERATIONS, err, "iteration cap reached", it);
            goto out;
        }
        q.it = it;
        q.frac = fmin(0.99, it / EXPECTED_ITERATIONS);
        if (cm_progress_tick(progress, CM_STAGE_ANGLES, q.frac)) {
            st = cm_fail(err, CM_ERR_CANCELED, 0, -1, "canceled in the angle QP at iteration %d", it);
            goto out;
        }
        /* a small change of W with the pattern kept: solve through the old
         * factor by a low-rank update before paying for a new one */
        int reuse = !grow_pattern && it > 0 && q.n > 0 && cm_sparse_has_factor(q.sp) &&
                    changes <= LOWRANK_MAX_CHANGES;
        if (grow_pattern) {
            if ((st = build_pattern(&q, err)) != CM_OK) goto out;
            rep->analyses++;
            grow_pattern = 0;
            if ((st = inner_tick(&q, 0.1, "pattern", err)) != CM_OK) goto out;
        }
        if (assemble(&q) >= 0) {
            st = give_up(rep, CM_ANGLE_FALLBACK_SINGULAR, err, "a face with every corner fixed", it);
            goto out;
        }
        double eq_res = INFINITY;
        if (reuse) {
            int32_t rank = 0;
            if ((st = inner_tick(&q, 0.1, "before a low-rank update", err)) != CM_OK) goto out;
            st = cm_lowrank_create(q.sp, q.n, q.colptr, q.rowidx, q.val0, cm_sparse_values(q.sp),
                                   LOWRANK_MAX_ROWS, LOWRANK_MAX_RANK, &q.lr, &rank, err);
            if (st != CM_OK) goto out;
            if (q.lr) {
                if ((st = solve_working_set(&q, &eq_res, err)) != CM_OK) goto out;
                if (eq_res > REFINE_TOL) eq_res = INFINITY;   /* not accurate enough: factor */
                else rep->reused_factorizations++;
                cm_lowrank_free(q.lr);
                q.lr = NULL;
            }
        }
        if (eq_res == INFINITY) {
            if (q.n > 0) {
                if ((st = inner_tick(&q, 0.4, "before a factorization", err)) != CM_OK) goto out;
                rep->factorizations++;
                st = cm_sparse_factor(q.sp, 0.0, err);
                if (st == CM_ERR_NOT_CONVERGED) {
                    st = give_up(rep, CM_ANGLE_FALLBACK_SINGULAR, err, "dependent working rows", it);
                    goto out;
                }
                if (st != CM_OK) goto out;
                memcpy(q.val0, cm_sparse_values(q.sp), (size_t)q.colptr[q.n] * sizeof *q.val0);
                rep->factor_nnz = cm_sparse_factor_nnz(q.sp);
                if ((st = inner_tick(&q, 0.7, "after a factorization", err)) != CM_OK) goto out;
            }
            if ((st = solve_working_set(&q, &eq_res, err)) != CM_OK) goto out;
        }
        it++;
        rep->active_set_iterations = it;
        if (eq_res > INCONSISTENT_TOL) {
            st = give_up(rep, CM_ANGLE_FALLBACK_SINGULAR, err, "inconsistent working rows", it);
            goto out;
        }
        int64_t infeasible = infeasible_pairs(&q);
        if (infeasible == 0) break;
        /* PDAS that converges has fewer infeasible pairs from one iteration
         * to the next; a count that stops falling is the oscillation of the
         * header, caught long before the cap */
        if (infeasible < least_infeasible) { least_infeasible = infeasible; stall = 0; }
        else if (++stall >= STALL_ITERATIONS) {
            st = give_up(rep, CM_ANGLE_FALLBACK_CYCLE, err, "the working set oscillates", it);
            goto out;
        }
        changes = block_update(&q, &grow_pattern);
        for (int k = 0; k < it; k++)
            if (q.hist[k] == q.hash) {
                st = give_up(rep, CM_ANGLE_FALLBACK_CYCLE, err, "the working set cycles", it);
                goto out;
            }
        q.hist[it] = q.hash;
    }
    finish(&q, alpha_hat, theta, rep);
    if (!(rep->primal_residual <= p->tolerance && rep->dual_residual <= p->tolerance &&
          rep->gap <= p->tolerance)) {
        st = cm_fail(err, CM_ERR_NOT_CONVERGED, 0, -1,
                     "angle QP active set: residuals primal %.3g rad, dual %.3g, gap %.3g above %g "
                     "(after %d iterations)", rep->primal_residual, rep->dual_residual, rep->gap,
                     p->tolerance, it);
        rep->fallback = CM_ANGLE_FALLBACK_ACCURACY;
    }
out:
    rep->iterations = it;
    as_free(&q);
    return st;
}
