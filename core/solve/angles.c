/* angles.c - stage 1: the angle QP of paper section 2.3 (the objective Q and
 * the positivity, local Delaunay, triangle sum, vertex sum and boundary
 * constraints listed there): the entry point cm_angles_solve, the checks
 * both solvers share, and the primal-dual interior-point method, which is
 * the fallback of the active-set method of angles_active.c (the default:
 * about 5-10x fewer and ~nf/nv times smaller factorizations) and can be
 * forced with cm_angle_params.force_method.
 *
 * Variables x = (a_h for the 3nf corners, t_k one slack per AT_MOST row).
 *   minimize   sum_h w_h (a_h - alpha_h)^2
 *   subject to A x = b       face rows (sum = pi), EQUAL vertex rows
 *                            (sum = target) and AT_MOST vertex rows
 *                            (sum + t_k = target - theta_margin)
 *              G x <= g      a_h >= angle_margin, t_k >= 0 and, on each
 *                            interior edge, a_h + a_twin <= pi - theta_margin
 * Mehrotra's predictor-corrector on the KKT conditions
 *   P x + q + A'y + G'z = 0,  A x = b,  G x + s = g,  s o z = mu e,  s, z > 0.
 * Every row of G touches one "block" of variables only: the two corners
 * facing an interior edge, one boundary corner, or one slack. So
 * M = P + G' diag(z/s) G is block diagonal with 2x2 and 1x1 blocks, and after
 * eliminating s, z and x the Newton step needs (A M^-1 A') dy = r. With
 * M^-1 = Q Q' per block (Q = L^-T for the block Cholesky M = L L', upper
 * triangular) that matrix is C C' for C = A Q, whose pattern never changes:
 * column h of a pair is A[:,h] scaled, column twin(h) mixes A[:,h] and
 * A[:,twin]. One CHOLMOD factorization of C C' + beta I (sparse.h, analysed
 * once) per iteration serves both the predictor and the corrector solve.
 *
 * Defaults and tolerances (all stated once here):
 * - angle_margin 1e-3 rad and theta_margin 1e-3 rad (0.057 degrees): far
 *   below anything visible in a map, but they keep every corner and every
 *   theta a thousand times above rounding, so that stage 2 (whose Hessian
 *   and layout degrade like 1/sin theta) and stage 3 see no degenerate
 *   kites. Boundary theta = pi - a_h is then >= 2*angle_margin for free.
 * - weights w_h = 1/max(alpha_h, 1e-6)^2 (angle-based flattening: relative
 *   rather than absolute deviations, so small angles stay proportionally
 *   close and faces do not collapse); params->unweighted gives w_h = 1,
 *   the paper's plain sum of squares.
 * - stopping (tolerance tol, default 1e-12), all three measures reported:
 *   primal: max(|A x - b|, |G x + s - g|) <= tol, radians, absolute;
 *   dual: max_j |(P x + q + A'y + G'z)_j| / max(2 w_j, T_j) <= tol, where
 *   T_j is the sum of the magnitudes of that row's terms: in radians (the
 *   angle change that would restore stationarity) while the terms are
 *   small, relative once they exceed 2 w_j, which is the rounding floor of
 *   the residual (a slack uses the largest 2w of its vertex's corners);
 *   gap: max_i s_i z_i d_i <= tol, in rad^2, with d_i = 1/(2w) of the
 *   constraint's corner(s). The maximum rather than the mean s'z/m: one
 *   off-centre constraint 1e-3 from its bound would otherwise leave its
 *   corner 1e-8 rad off the optimum at "convergence".
 * - start: x = alpha; s = max(g - G x, 1 rad) (an alpha violating or
 *   touching a bound starts with G x + s != g rather than with a tiny s
 *   that blocks every step); scaled s_i z_i = 1 rad^2 for all i.
 * - step: fraction to the boundary max(0.99, 1 - gap), at most 1 - 1e-6,
 *   of the largest step, so that the final iterations take full steps.
 * - regularization beta = 1e-13 * (largest diagonal entry of C C' coming
 *   from corner columns; slack columns are left out because an inactive
 *   slack's column grows without bound, which would make beta useless),
 *   followed by up to 3 steps of iterative refinement until A dx = -r_p
 *   holds to 0.1 * max(tol, 0.01 * |r_p|).
 * - active: a corner within 1e-8 rad of angle_margin, a theta within 1e-8
 *   rad of theta_margin, a slack below 1e-8 rad.
 * Near the solution z/s reaches 1e20 for active constraints; two details
 * keep the last iterations accurate: an r_g below 1e-14 is treated as 0 in
 * the Newton step (it is rounding), and the multipliers of strongly
 * active constraints take their step from the dual equations (see
 * dz_from_dual).
 * Infeasibility: rows impossible on their own are refused before iterating
 * (a vertex with k corners and an EQUAL target outside
 * (k*margin, k*(pi - 2*margin)), an AT_MOST bound below k*margin); when
 * every row is EQUAL the sum of the vertex targets must equal nf*pi
 * (Gauss-Bonnet) and the last EQUAL vertex row is dropped, being dependent;
 * otherwise a primal residual above 1e-6 rad that has not halved in 15
 * iterations means infeasible (the multipliers then grow without bound).
 * Reaching max_iterations otherwise is CM_ERR_NOT_CONVERGED.
 * Cost: O(nf) per iteration besides CHOLMOD; nothing is allocated inside
 * the loop (sparse.c keeps CHOLMOD's solve workspaces).
 * Progress and cancellation: besides the report at the top of each
 * iteration, one iteration reports (and can be canceled) before and after
 * each factorization and before every solve (predictor, corrector and
 * their refinements): on 1.45M faces one iteration takes seconds, and a
 * job's time limit must stop it within about one factorization (CHOLMOD
 * itself cannot be interrupted). The reports change nothing else; their
 * fraction advances within an iteration but stays below the next one's.
 */
#include "angles.h"
#include "circlemap_error.h"
#include "sparse.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_THETA_MARGIN 1e-3
#define DEFAULT_MAX_ITERATIONS 200
#define DEFAULT_TOLERANCE 1e-12
#define WEIGHT_ALPHA_FLOOR 1e-6   /* w = 1/max(alpha, this)^2 */
#define ACTIVE_TOL 1e-8           /* radians, for the active counts */
#define STEP_FRACTION 0.99        /* least fraction to the boundary */
#define REG_REL 1e-13             /* beta relative to the corner diagonal */
#define INFEASIBLE_RESIDUAL 1e-6  /* radians: a stalled primal residual above
                                     this is reported as infeasible */
#define START_SLACK 1.0           /* radians: least s of the start point */
#define START_MU 1.0              /* rad^2: scaled s_i z_i of the start point */
#define RG_FLOOR 1e-14            /* radians: smaller r_g is rounding, see
                                     newton_step */
#define STALL_ITERATIONS 15       /* without halving the primal residual */
#define EXPECTED_ITERATIONS 30.0  /* for the progress fraction only */

/* Inequality i: i < nh is a_h >= am (h = i); nh <= i < nh + ne is the
 * Delaunay row of interior edge e = i - nh; the rest are slacks t_k >= 0.
 * Variable j: j < nh is the corner a_j, nh + k the slack t_k. */
typedef struct qp {
    const cm_tri *t;
    const double *alpha;
    double am, tm;          /* margins */
    const double *amh;      /* per-corner angle margins or NULL (AM) */
    int32_t nf, nh, ne, nk, n, m, nr;
    double *w;              /* nh: objective weights */
    int32_t *edge_h;        /* ne: smaller halfedge of each interior edge */
    int32_t *hrow;          /* nh: vertex row of corner h, or -1 */
    int32_t *slack_row;     /* nk */
    double *slack_scale;    /* nk: largest 1/(2w) among the row's corners */
    int32_t *row_vertex;    /* nr - nf: the vertex of each vertex row */
    double *b;              /* nr */
    int32_t *colptr, *rowidx;   /* C's pattern (n columns) */
    uint8_t *tag;           /* per nonzero: 1 from the partner column,
                               2 from the own column, 3 both */
    cm_sparse *sp;
    double *x, *y, *s, *z;          /* iterate */
    double *dx, *dy, *ds, *dz;      /* step */
    double *dsdz;                   /* m: affine ds o dz for the corrector */
    double *rd, *rp;                /* n, nr: dual and primal residuals */
    double *u, *tmp;                /* n */
    double *r, *res, *corr;         /* nr */
    double *qd, *qo;                /* n, nh: the block factors Q */
    const cm_progress *progress;    /* may be NULL */
    int it;                         /* current iteration, for the reports */
    double frac;                    /* fraction of the last report */
} qp;

static void qp_free(qp *q)
{
    cm_sparse_free(q->sp);
    void *p[] = {q->w, q->edge_h, q->hrow, q->slack_row, q->slack_scale, q->row_vertex,
                 q->b, q->colptr, q->rowidx, q->tag, q->x, q->y, q->s, q->z, q->dx,
                 q->dy, q->ds, q->dz, q->dsdz, q->rd, q->rp, q->u, q->tmp, q->r,
                 q->res, q->corr, q->qd, q->qo};
    for (size_t i = 0; i < sizeof p / sizeof p[0]; i++) free(p[i]);
}

static void *xalloc(size_t count, size_t size) { return malloc((count ? count : 1) * size); }

/* A report inside iteration q->it (see the header): the fraction moves a
 * step `sub` of the way into the iteration (0 <= sub < 1, never back), so
 * that it stays below the next iteration's report. CM_ERR_CANCELED when
 * the caller asks to stop. */
static cm_status inner_tick(qp *q, double sub, const char *where, cm_error *err)
{
    double f = fmin(0.99, (q->it + sub) / EXPECTED_ITERATIONS);
    if (f > q->frac) q->frac = f;
    if (!cm_progress_tick(q->progress, CM_STAGE_ANGLES, q->frac)) return CM_OK;
    return cm_fail(err, CM_ERR_CANCELED, 0, -1, "canceled in the angle QP at iteration %d (%s)", q->it, where);
}

/* Scale d_i of inequality i (see the stopping rule above). */
static double ineq_scale(const qp *q, int32_t i)
{
    if (i < q->nh) return 0.5 / q->w[i];
    if (i < q->nh + q->ne) {
        int32_t h = q->edge_h[i - q->nh], g = q->t->twin[h];
        return 0.5 / fmin(q->w[h], q->w[g]);
    }
    return q->slack_scale[i - q->nh - q->ne];
}

/* The positivity bound of corner h. */
#define AM(q, h) ((q)->amh ? (q)->amh[h] : (q)->am)

/* r_g of inequality i: G x + s - g. */
static double ineq_resid(const qp *q, int32_t i)
{
    const double *x = q->x;
    if (i < q->nh) return -x[i] + q->s[i] + AM(q, i);
    if (i < q->nh + q->ne) {
        int32_t h = q->edge_h[i - q->nh];
        return x[h] + x[q->t->twin[h]] + q->s[i] - (M_PI - q->tm);
    }
    return -x[q->nh + (i - q->nh - q->ne)] + q->s[i];
}

cm_status cm_angles_check_rows(const cm_tri *t, const uint8_t *kind, const double *target,
                               double am, double tm, int32_t *drop_out, cm_error *err)
{
    int32_t nv = t->nv, nh = 3 * t->nf;
    int32_t *k = calloc(nv ? (size_t)nv : 1, sizeof *k);
    cm_status st = CM_OK;
    *drop_out = -1;
    if (!k) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (angle QP rows)");
    for (int32_t h = 0; h < nh; h++) k[t->tri[cm_prev(h)]]++;

    int any_at_most = 0, all_equal = 1;
    int32_t last_equal = -1;
    double target_sum = 0.0;
    for (int32_t v = 0; v < nv; v++) {
        if (kind[v] > CM_VROW_AT_MOST) {
            st = cm_fail(err, CM_ERR_INTERNAL, 0, v, "angle QP: vertex %d has row kind %d", (int)v, (int)kind[v]);
            goto done;
        }
        if (k[v] == 0) continue;    /* no corners: no row (unreferenced vertex) */
        if (kind[v] != CM_VROW_NONE && !isfinite(target[v])) {
            st = cm_fail(err, CM_ERR_NONFINITE, 0, v, "angle QP: vertex %d has a non-finite angle sum target", (int)v);
            goto done;
        }
        double lo = k[v] * am, hi = k[v] * (M_PI - 2.0 * am);
        if (kind[v] == CM_VROW_EQUAL) {
            if (target[v] <= lo || target[v] >= hi) {
                st = cm_fail(err, CM_ERR_INFEASIBLE, 0, v,
                             "infeasible angle sum at vertex %d: target %.9g rad is outside (%.9g, %.9g), "
                             "what its %d corners can reach with angle margin %g",
                             (int)v, target[v], lo, hi, (int)k[v], am);
                goto done;
            }
            last_equal = v;
            target_sum += target[v];
        } else if (kind[v] == CM_VROW_AT_MOST) {
            any_at_most = 1;
            if (target[v] - tm <= lo) {
                st = cm_fail(err, CM_ERR_INFEASIBLE, 0, v,
                             "infeasible angle sum at vertex %d: bound %.9g rad minus theta margin %g is "
                             "not above %.9g, the least its %d corners can reach",
                             (int)v, target[v], tm, lo, (int)k[v]);
                goto done;
            }
        } else {
            all_equal = 0;
        }
    }
    if (!any_at_most && all_equal) {
        /* Sum of face rows = sum of vertex rows (every corner is in one face
         * and at one vertex): the system has rank nr - 1, so its data must
         * agree (discrete Gauss-Bonnet) and one row goes. */
        double face_sum = t->nf * M_PI;
        if (fabs(target_sum - face_sum) > 1e-9 * fmax(1.0, (double)t->nf)) {
            st = cm_fail(err, CM_ERR_INFEASIBLE, 0, -1,
                         "infeasible angle sums: the vertex targets add up to %.12g rad but the %d faces "
                         "to %.12g rad (Gauss-Bonnet)", target_sum, (int)t->nf, face_sum);
            goto done;
        }
        *drop_out = last_equal;
    }
done:
    free(k);
    return st;
}

/* The rows: faces first, then the vertex rows in vertex order, without the
 * dependent row drop (from cm_angles_check_rows). */
static cm_status build_rows(qp *q, const uint8_t *kind, const double *target, int32_t drop, cm_error *err)
{
    const cm_tri *t = q->t;
    int32_t nv = t->nv;
    int32_t *k = calloc(nv ? (size_t)nv : 1, sizeof *k);
    int32_t *vrow = xalloc((size_t)nv, sizeof *vrow);
    cm_status st = CM_OK;
    if (!k || !vrow) { st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (angle QP rows)"); goto done; }
    for (int32_t h = 0; h < q->nh; h++) k[t->tri[cm_prev(h)]]++;

    int32_t nvr = 0;
    q->nk = 0;
    for (int32_t v = 0; v < nv; v++) {
        if (k[v] == 0 || kind[v] == CM_VROW_NONE || v == drop) { vrow[v] = -1; continue; }
        vrow[v] = q->nf + nvr++;
        if (kind[v] == CM_VROW_AT_MOST) q->nk++;
    }
    q->nr = q->nf + nvr;
    q->b = xalloc((size_t)q->nr, sizeof *q->b);
    q->row_vertex = xalloc((size_t)nvr, sizeof *q->row_vertex);
    q->slack_row = xalloc((size_t)q->nk, sizeof *q->slack_row);
    q->slack_scale = xalloc((size_t)q->nk, sizeof *q->slack_scale);
    q->hrow = xalloc((size_t)q->nh, sizeof *q->hrow);
    if (!q->b || !q->row_vertex || !q->slack_row || !q->slack_scale || !q->hrow) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (angle QP rows)");
        goto done;
    }
    for (int32_t f = 0; f < q->nf; f++) q->b[f] = M_PI;
    int32_t kk = 0;
    for (int32_t v = 0; v < nv; v++) {
        int32_t r = vrow[v];
        if (r < 0) continue;
        q->row_vertex[r - q->nf] = v;
        if (kind[v] == CM_VROW_EQUAL) {
            q->b[r] = target[v];
        } else {
            q->b[r] = target[v] - q->tm;
            q->slack_row[kk] = r;
            q->slack_scale[kk] = 0.0;
            k[v] = kk++;    /* k[] is now reused: slack index of v */
        }
    }
    for (int32_t h = 0; h < q->nh; h++) {
        int32_t v = t->tri[cm_prev(h)];
        q->hrow[h] = vrow[v];
        if (vrow[v] >= 0 && kind[v] == CM_VROW_AT_MOST) {
            double d = 0.5 / q->w[h];
            if (d > q->slack_scale[k[v]]) q->slack_scale[k[v]] = d;
        }
    }
done:
    free(k);
    free(vrow);
    return st;
}

/* C's pattern: column h holds the rows of A[:,h] (face, vertex); the second
 * column of a pair also those of its partner; a slack column its row. */
static cm_status build_pattern(qp *q, cm_error *err)
{
    const int32_t *twin = q->t->twin;
    size_t cap = 4 * (size_t)q->nh + (size_t)q->nk;
    q->colptr = xalloc((size_t)q->n + 1, sizeof *q->colptr);
    q->rowidx = xalloc(cap, sizeof *q->rowidx);
    q->tag = xalloc(cap, sizeof *q->tag);
    if (!q->colptr || !q->rowidx || !q->tag)
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (angle QP pattern)");
    int32_t nz = 0;
    for (int32_t j = 0; j < q->nh; j++) {
        q->colptr[j] = nz;
        int32_t ent[4], tg[4], ne = 0;
        ent[ne] = j / 3; tg[ne++] = 2;
        if (q->hrow[j] >= 0) { ent[ne] = q->hrow[j]; tg[ne++] = 2; }
        int32_t p = twin[j];
        if (p >= 0 && p < j) {
            ent[ne] = p / 3; tg[ne++] = 1;
            if (q->hrow[p] >= 0) { ent[ne] = q->hrow[p]; tg[ne++] = 1; }
        }
        /* sort (at most 4 entries) and merge equal rows */
        for (int32_t a = 1; a < ne; a++)
            for (int32_t c = a; c > 0 && ent[c - 1] > ent[c]; c--) {
                int32_t e0 = ent[c], t0 = tg[c];
                ent[c] = ent[c - 1]; tg[c] = tg[c - 1];
                ent[c - 1] = e0; tg[c - 1] = t0;
            }
        for (int32_t a = 0; a < ne; a++) {
            if (nz > q->colptr[j] && q->rowidx[nz - 1] == ent[a]) {
                q->tag[nz - 1] = (uint8_t)(q->tag[nz - 1] | tg[a]);
                continue;
            }
            q->rowidx[nz] = ent[a];
            q->tag[nz++] = (uint8_t)tg[a];
        }
    }
    for (int32_t k = 0; k < q->nk; k++) {
        q->colptr[q->nh + k] = nz;
        q->rowidx[nz] = q->slack_row[k];
        q->tag[nz++] = 2;
    }
    q->colptr[q->n] = nz;
    return cm_sparse_create(CM_SPARSE_AAT, q->nr, q->n, q->colptr, q->rowidx, &q->sp, err);
}

/* out = C in (in: n, out: nr) and out = C' in (in: nr, out: n). */
static void c_mul(const qp *q, const double *cv, const double *in, double *out)
{
    memset(out, 0, (size_t)q->nr * sizeof *out);
    for (int32_t j = 0; j < q->n; j++) {
        double v = in[j];
        for (int32_t p = q->colptr[j]; p < q->colptr[j + 1]; p++) out[q->rowidx[p]] += cv[p] * v;
    }
}

static void ct_mul(const qp *q, const double *cv, const double *in, double *out)
{
    for (int32_t j = 0; j < q->n; j++) {
        double acc = 0.0;
        for (int32_t p = q->colptr[j]; p < q->colptr[j + 1]; p++) acc += cv[p] * in[q->rowidx[p]];
        out[j] = acc;
    }
}

/* Start: x = alpha (the objective's minimizer), slacks t = the row's own
 * deficit; s = max(g - G x, START_SLACK), so that an alpha violating or
 * touching a bound starts with r_g != 0 instead of a tiny s that would
 * block every step; z centred, s_i z_i = mu0. */
static void start_point(qp *q)
{
    double *x = q->x;
    for (int32_t h = 0; h < q->nh; h++) x[h] = q->alpha[h];
    for (int32_t r = 0; r < q->nr; r++) q->r[r] = q->b[r];
    for (int32_t h = 0; h < q->nh; h++)
        if (q->hrow[h] >= 0) q->r[q->hrow[h]] -= x[h];
    for (int32_t k = 0; k < q->nk; k++) x[q->nh + k] = fmax(q->r[q->slack_row[k]], START_SLACK);
    memset(q->y, 0, (size_t)q->nr * sizeof *q->y);
    /* with s = 0, ineq_resid is G x - g */
    for (int32_t i = 0; i < q->m; i++) q->s[i] = 0.0;
    for (int32_t i = 0; i < q->m; i++) q->s[i] = fmax(-ineq_resid(q, i), START_SLACK);
    /* mu0 = START_MU rad^2 in the scaled units of the stopping rule, i.e.
     * times the harmonic mean of 2w, so that weighted and unweighted
     * objectives start equally centred. */
    double dsum = 0.0;
    for (int32_t h = 0; h < q->nh; h++) dsum += 0.5 / q->w[h];
    double mu0 = START_MU * (double)q->nh / dsum;
    for (int32_t i = 0; i < q->m; i++) q->z[i] = mu0 / q->s[i];
}

typedef struct measures {
    double pres, dres, gap, obj, mu;
    int32_t worst_row;
} measures;

/* Residuals r_d, r_p into q->rd, q->rp and the scaled measures. */
static void residuals(qp *q, measures *ms)
{
    const int32_t *twin = q->t->twin;
    const double *x = q->x, *y = q->y, *z = q->z;
    double obj = 0.0;
    double *mag = q->tmp;   /* sum of |terms| of each dual row */
    for (int32_t h = 0; h < q->nh; h++) {
        double d = x[h] - q->alpha[h];
        obj += q->w[h] * d * d;
        double v = 2.0 * q->w[h] * d - z[h] + y[h / 3];
        double m = fabs(2.0 * q->w[h] * d) + fabs(z[h]) + fabs(y[h / 3]);
        if (q->hrow[h] >= 0) { v += y[q->hrow[h]]; m += fabs(y[q->hrow[h]]); }
        q->rd[h] = v;
        mag[h] = m;
    }
    for (int32_t e = 0; e < q->ne; e++) {
        int32_t h = q->edge_h[e];
        q->rd[h] += z[q->nh + e];
        q->rd[twin[h]] += z[q->nh + e];
        mag[h] += fabs(z[q->nh + e]);
        mag[twin[h]] += fabs(z[q->nh + e]);
    }
    for (int32_t k = 0; k < q->nk; k++) {
        q->rd[q->nh + k] = y[q->slack_row[k]] - z[q->nh + q->ne + k];
        mag[q->nh + k] = fabs(y[q->slack_row[k]]) + fabs(z[q->nh + q->ne + k]);
    }

    for (int32_t r = 0; r < q->nr; r++) q->rp[r] = -q->b[r];
    for (int32_t h = 0; h < q->nh; h++) {
        q->rp[h / 3] += x[h];
        if (q->hrow[h] >= 0) q->rp[q->hrow[h]] += x[h];
    }
    for (int32_t k = 0; k < q->nk; k++) q->rp[q->slack_row[k]] += x[q->nh + k];

    double pres = 0.0, dres = 0.0, gap = 0.0, sz = 0.0;
    int32_t worst = -1;
    for (int32_t r = 0; r < q->nr; r++)
        if (fabs(q->rp[r]) > pres) { pres = fabs(q->rp[r]); worst = r; }
    for (int32_t i = 0; i < q->m; i++) {
        double g = fabs(ineq_resid(q, i));
        if (g > pres) pres = g;
        double p = q->s[i] * z[i];
        sz += p;
        gap = fmax(gap, p * ineq_scale(q, i));
    }
    /* dual: radians (|r_d| / 2w), or relative to the terms of the row when
     * they exceed 2w, which is the rounding floor of r_d */
    for (int32_t h = 0; h < q->nh; h++) dres = fmax(dres, fabs(q->rd[h]) / fmax(2.0 * q->w[h], mag[h]));
    for (int32_t k = 0; k < q->nk; k++)
        dres = fmax(dres, fabs(q->rd[q->nh + k]) / fmax(1.0 / q->slack_scale[k], mag[q->nh + k]));
    ms->pres = pres;
    ms->dres = dres;
    ms->gap = gap;
    ms->mu = sz / q->m;
    ms->obj = obj;
    ms->worst_row = worst;
}

/* The block factors Q (M^-1 = Q Q') and the values of C = A Q; returns the
 * regularization beta. */
static double assemble(qp *q)
{
    const int32_t *twin = q->t->twin;
    const double *s = q->s, *z = q->z;
    for (int32_t h = 0; h < q->nh; h++)
        if (twin[h] < 0) q->qd[h] = 1.0 / sqrt(2.0 * q->w[h] + z[h] / s[h]);
    for (int32_t e = 0; e < q->ne; e++) {
        int32_t h = q->edge_h[e], g = twin[h], i = q->nh + e;
        double a = 2.0 * q->w[h] + z[h] / s[h], c = 2.0 * q->w[g] + z[g] / s[g];
        double we = z[i] / s[i];
        /* M = [a+we, we; we, c+we] = L L'; det without cancellation */
        double m11 = a + we, det = a * c + we * (a + c);
        double l11 = sqrt(m11), l21 = we / l11, l22 = sqrt(det / m11);
        q->qd[h] = 1.0 / l11;
        q->qo[g] = -l21 / (l11 * l22);
        q->qd[g] = 1.0 / l22;
    }
    for (int32_t k = 0; k < q->nk; k++) {
        int32_t i = q->nh + q->ne + k;
        q->qd[q->nh + k] = sqrt(s[i] / z[i]);
    }
    double *cv = cm_sparse_values(q->sp);
    memset(q->res, 0, (size_t)q->nr * sizeof *q->res);
    for (int32_t j = 0; j < q->n; j++) {
        for (int32_t p = q->colptr[j]; p < q->colptr[j + 1]; p++) {
            double v = 0.0;
            if (q->tag[p] & 2) v += q->qd[j];
            if (q->tag[p] & 1) v += q->qo[j];
            cv[p] = v;
            if (j < q->nh) q->res[q->rowidx[p]] += v * v;
        }
    }
    double dmax = 0.0;
    for (int32_t r = 0; r < q->nr; r++) dmax = fmax(dmax, q->res[r]);
    return REG_REL * dmax;
}

/* Near the solution an active constraint has z/s ~ 1e20, and newton_step's
 * dz = (-r_c - z ds)/s multiplies the rounding of ds by it: the dual residual
 * then stalls near 1e-11 and later steps go astray. So for every
 * constraint whose z/s exceeds the objective's curvature 2w, dz is taken
 * from the dual equations instead (P dx + A'dy + G'dz = -r_d for the
 * block's variables), which hold in exact arithmetic either way but are
 * well conditioned there. A block has as many dual equations as
 * variables, so at most that many multipliers are recomputed (a pair
 * cannot have all three active: a_h = a_g = margin would contradict
 * a_h + a_g = pi - theta_margin). */
static void dz_from_dual(qp *q)
{
    const int32_t *twin = q->t->twin;
    const double *s = q->s, *z = q->z, *dx = q->dx, *dy = q->dy, *rd = q->rd;
    double *dz = q->dz;
    for (int32_t h = 0; h < q->nh; h++) {
        if (twin[h] >= 0) continue;
        if (z[h] / s[h] > 2.0 * q->w[h]) {
            double aty = dy[h / 3] + (q->hrow[h] >= 0 ? dy[q->hrow[h]] : 0.0);
            dz[h] = 2.0 * q->w[h] * dx[h] + aty + rd[h];
        }
    }
    for (int32_t e = 0; e < q->ne; e++) {
        int32_t h = q->edge_h[e], g = twin[h], i = q->nh + e;
        int bh = z[h] / s[h] > 2.0 * q->w[h], bg = z[g] / s[g] > 2.0 * q->w[g];
        int be = z[i] / s[i] > 2.0 * fmax(q->w[h], q->w[g]);
        if (bh && bg && be) {   /* keep the two largest */
            double wh = z[h] / s[h], wg = z[g] / s[g], we = z[i] / s[i];
            if (we <= wh && we <= wg) be = 0; else if (wh <= wg) bh = 0; else bg = 0;
        }
        /* eq_h: 2w_h dx_h + (A'dy)_h - dz_h + dz_e = -rd_h, same for g */
        double ah = dy[h / 3] + (q->hrow[h] >= 0 ? dy[q->hrow[h]] : 0.0);
        double ag = dy[g / 3] + (q->hrow[g] >= 0 ? dy[q->hrow[g]] : 0.0);
        double eh = 2.0 * q->w[h] * dx[h] + ah + rd[h];   /* = dz_h - dz_e */
        double eg = 2.0 * q->w[g] * dx[g] + ag + rd[g];   /* = dz_g - dz_e */
        if (be) {
            /* from the equation whose own bound is inactive (or the less active) */
            if (!bh && (bg || z[h] / s[h] <= z[g] / s[g])) dz[i] = dz[h] - eh;
            else dz[i] = dz[g] - eg;
        }
        if (bh) dz[h] = eh + dz[i];
        if (bg) dz[g] = eg + dz[i];
    }
    for (int32_t k = 0; k < q->nk; k++) {
        int32_t i = q->nh + q->ne + k;
        /* slack: dy_row - dz_t = -rd_t; its curvature scale is 1/slack_scale */
        if (z[i] / s[i] * q->slack_scale[k] > 1.0) dz[i] = dy[q->slack_row[k]] + rd[q->nh + k];
    }
}

/* One Newton solve with the current factorization. corrector = 0: the
 * affine (predictor) step, r_c = s o z; else r_c = s o z + dsdz - sigma_mu. */
static cm_status newton_step(qp *q, int corrector, double sigma_mu, double tol, cm_error *err)
{
    const int32_t *twin = q->t->twin;
    const double *s = q->s, *z = q->z;
    const double *cv = cm_sparse_values(q->sp);
    double *u = q->u;
    cm_status st;
    for (int32_t j = 0; j < q->n; j++) u[j] = -q->rd[j];
    /* rhs of the reduced system: -r_d + G' S^-1 (r_c - Z r_g), with r_g
     * below RG_FLOOR taken as 0: it is rounding then, and near the solution
     * Z S^-1 reaches 1e20 and would blow it up into the step. */
    for (int32_t i = 0; i < q->m; i++) {
        double rc = s[i] * z[i] + (corrector ? q->dsdz[i] - sigma_mu : 0.0);
        double rg = ineq_resid(q, i);
        if (fabs(rg) < RG_FLOOR) rg = 0.0;
        double rho = (rc - z[i] * rg) / s[i];
        if (i < q->nh) {
            u[i] -= rho;
        } else if (i < q->nh + q->ne) {
            int32_t h = q->edge_h[i - q->nh];
            u[h] += rho;
            u[twin[h]] += rho;
        } else {
            u[q->nh + (i - q->nh - q->ne)] -= rho;
        }
    }
    /* u = Q' u */
    for (int32_t h = 0; h < q->nh; h++) {
        int32_t g = twin[h];
        if (g < 0) {
            u[h] *= q->qd[h];
        } else if (h < g) {
            double uh = u[h], ug = u[g];
            u[h] = q->qd[h] * uh;
            u[g] = q->qo[g] * uh + q->qd[g] * ug;
        }
    }
    for (int32_t k = 0; k < q->nk; k++) u[q->nh + k] *= q->qd[q->nh + k];
    /* (C C') dy = C u + r_p, refined against the unregularized C C' */
    c_mul(q, cv, u, q->r);
    double pnorm = 0.0;
    for (int32_t r = 0; r < q->nr; r++) {
        q->r[r] += q->rp[r];
        pnorm = fmax(pnorm, fabs(q->rp[r]));
    }
    if ((st = inner_tick(q, corrector ? 0.8 : 0.6, "solve", err)) != CM_OK) return st;
    if ((st = cm_sparse_solve(q->sp, q->r, q->dy, err)) != CM_OK) return st;
    double want = 0.1 * fmax(tol, 0.01 * pnorm);
    for (int pass = 0;; pass++) {
        ct_mul(q, cv, q->dy, q->tmp);
        c_mul(q, cv, q->tmp, q->res);
        double e = 0.0;
        for (int32_t r = 0; r < q->nr; r++) {
            q->res[r] = q->r[r] - q->res[r];
            e = fmax(e, fabs(q->res[r]));
        }
        if (e <= want || pass == 3) break;
        if ((st = inner_tick(q, corrector ? 0.8 : 0.6, "refinement", err)) != CM_OK) return st;
        if ((st = cm_sparse_solve(q->sp, q->res, q->corr, err)) != CM_OK) return st;
        for (int32_t r = 0; r < q->nr; r++) q->dy[r] += q->corr[r];
    }
    /* dx = Q (u - C' dy); q->tmp holds C' dy for the final dy */
    double *dx = q->dx;
    for (int32_t j = 0; j < q->n; j++) u[j] -= q->tmp[j];
    for (int32_t h = 0; h < q->nh; h++) {
        int32_t g = twin[h];
        if (g < 0) {
            dx[h] = q->qd[h] * u[h];
        } else if (h < g) {
            dx[h] = q->qd[h] * u[h] + q->qo[g] * u[g];
            dx[g] = q->qd[g] * u[g];
        }
    }
    for (int32_t k = 0; k < q->nk; k++) dx[q->nh + k] = q->qd[q->nh + k] * u[q->nh + k];
    /* ds = -r_g - G dx (same r_g as above), dz = S^-1 (-r_c - Z ds) */
    for (int32_t i = 0; i < q->m; i++) {
        double gdx;
        if (i < q->nh) {
            gdx = -dx[i];
        } else if (i < q->nh + q->ne) {
            int32_t h = q->edge_h[i - q->nh];
            gdx = dx[h] + dx[twin[h]];
        } else {
            gdx = -dx[q->nh + (i - q->nh - q->ne)];
        }
        double rc = s[i] * z[i] + (corrector ? q->dsdz[i] - sigma_mu : 0.0);
        double rg = ineq_resid(q, i);
        if (fabs(rg) < RG_FLOOR) rg = 0.0;
        q->ds[i] = -rg - gdx;
        q->dz[i] = (-rc - z[i] * q->ds[i]) / s[i];
    }
    dz_from_dual(q);
    return CM_OK;
}

/* Largest step keeping s and z nonnegative (capped at 1e30): not capped at
 * 1, so that 0.99 of it can still be a full step near the solution. */
static double max_step(const qp *q)
{
    double a = 1e30;
    for (int32_t i = 0; i < q->m; i++) {
        if (q->ds[i] < 0 && -q->s[i] / q->ds[i] < a) a = -q->s[i] / q->ds[i];
        if (q->dz[i] < 0 && -q->z[i] / q->dz[i] < a) a = -q->z[i] / q->dz[i];
    }
    return a;
}

static cm_status alloc_iterates(qp *q, cm_error *err)
{
    size_t n = (size_t)q->n, m = (size_t)q->m, nr = (size_t)q->nr;
    q->x = xalloc(n, sizeof(double)); q->dx = xalloc(n, sizeof(double));
    q->rd = xalloc(n, sizeof(double)); q->u = xalloc(n, sizeof(double));
    q->tmp = xalloc(n, sizeof(double)); q->qd = xalloc(n, sizeof(double));
    q->qo = xalloc((size_t)q->nh, sizeof(double));
    q->s = xalloc(m, sizeof(double)); q->z = xalloc(m, sizeof(double));
    q->ds = xalloc(m, sizeof(double)); q->dz = xalloc(m, sizeof(double));
    q->dsdz = xalloc(m, sizeof(double));
    q->y = xalloc(nr, sizeof(double)); q->dy = xalloc(nr, sizeof(double));
    q->rp = xalloc(nr, sizeof(double)); q->r = xalloc(nr, sizeof(double));
    q->res = xalloc(nr, sizeof(double)); q->corr = xalloc(nr, sizeof(double));
    if (!q->x || !q->dx || !q->rd || !q->u || !q->tmp || !q->qd || !q->qo || !q->s || !q->z ||
        !q->ds || !q->dz || !q->dsdz || !q->y || !q->dy || !q->rp || !q->r || !q->res || !q->corr)
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (angle QP, %d variables)", (int)q->n);
    return CM_OK;
}

/* A row index as a user-facing location. */
static void describe_row(const qp *q, int32_t r, const char **what, int32_t *index)
{
    if (r < 0) { *what = "row"; *index = -1; }
    else if (r < q->nf) { *what = "face"; *index = r; }
    else { *what = "vertex"; *index = q->row_vertex[r - q->nf]; }
}

static void finish(const qp *q, double *alpha_hat, double *theta, cm_angle_report *rep)
{
    const int32_t *twin = q->t->twin;
    double amin = INFINITY, tmin = INFINITY, tmax = -INFINITY;
    int64_t apos = 0, adel = 0, abd = 0;
    for (int32_t h = 0; h < q->nh; h++) {
        alpha_hat[h] = q->x[h];
        amin = fmin(amin, q->x[h]);
        if (q->x[h] - AM(q, h) <= ACTIVE_TOL) apos++;
    }
    for (int32_t h = 0; h < q->nh; h++) {
        int32_t g = twin[h];
        theta[h] = g < 0 ? M_PI - q->x[h] : M_PI - q->x[h] - q->x[g];
        tmin = fmin(tmin, theta[h]);
        tmax = fmax(tmax, theta[h]);
        if (g > h && theta[h] - q->tm <= ACTIVE_TOL) adel++;
    }
    for (int32_t k = 0; k < q->nk; k++)
        if (q->x[q->nh + k] <= ACTIVE_TOL) abd++;
    rep->min_angle = amin;
    rep->theta_min = tmin;
    rep->theta_max = tmax;
    rep->active_positivity = apos;
    rep->active_delaunay = adel;
    rep->active_boundary = abd;
}

/* The interior-point method on validated input with resolved parameters;
 * drop is the dependent row from cm_angles_check_rows. Fills rep's
 * interior-point fields (the caller has cleared it). */
static cm_status angles_solve_ipm(const cm_tri *t, const double *alpha,
                                  const uint8_t *vrow_kind, const double *vrow_target, int32_t drop,
                                  const cm_angle_params *pp, const cm_progress *progress,
                                  double *alpha_hat, double *theta,
                                  cm_angle_report *rep, cm_error *err)
{
    const cm_angle_params p = *pp;
    qp q;
    memset(&q, 0, sizeof q);
    q.t = t;
    q.alpha = alpha;
    q.am = p.angle_margin;
    q.amh = p.corner_margin;
    q.tm = p.theta_margin;
    q.nf = t->nf;
    q.nh = 3 * t->nf;
    q.progress = progress;
    cm_status st = CM_OK;
    measures ms;
    memset(&ms, 0, sizeof ms);
    int it = 0;

    /* weights and the interior edges (input validated by check_input) */
    q.w = xalloc((size_t)q.nh, sizeof *q.w);
    q.edge_h = xalloc((size_t)q.nh / 2 + 1, sizeof *q.edge_h);
    if (!q.w || !q.edge_h) { st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (angle QP)"); goto out; }
    for (int32_t h = 0; h < q.nh; h++) {
        double a = fmax(alpha[h], WEIGHT_ALPHA_FLOOR);
        q.w[h] = p.unweighted ? 1.0 : 1.0 / (a * a);
        if (t->twin[h] > h) q.edge_h[q.ne++] = h;
    }
    if ((st = build_rows(&q, vrow_kind, vrow_target, drop, err)) != CM_OK) goto out;
    q.n = q.nh + q.nk;
    q.m = q.nh + q.ne + q.nk;
    if ((st = alloc_iterates(&q, err)) != CM_OK) goto out;
    if ((st = build_pattern(&q, err)) != CM_OK) goto out;

    start_point(&q);
    double best_pres = INFINITY;
    int stall = 0;
    for (;; it++) {
        residuals(&q, &ms);
        if (!isfinite(ms.pres) || !isfinite(ms.dres) || !isfinite(ms.gap)) {
            st = cm_fail(err, CM_ERR_NOT_CONVERGED, 0, -1,
                         "angle QP: non-finite iterate at iteration %d", it);
            goto out;
        }
        if (ms.pres <= p.tolerance && ms.dres <= p.tolerance && ms.gap <= p.tolerance) break;
        /* Stall: the primal residual has not halved in STALL_ITERATIONS;
         * above INFEASIBLE_RESIDUAL that is an infeasible problem. */
        if (ms.pres < 0.5 * best_pres) { best_pres = ms.pres; stall = 0; }
        else stall++;
        int stalled = stall >= STALL_ITERATIONS && ms.pres > INFEASIBLE_RESIDUAL;
        if (it >= p.max_iterations || stalled) {
            const char *what; int32_t idx;
            describe_row(&q, ms.worst_row, &what, &idx);
            if (stalled)
                st = cm_fail(err, CM_ERR_INFEASIBLE, 0, idx,
                             "infeasible angle constraints: the primal residual stalls at %.3g rad after "
                             "%d iterations (largest at %s %d)", ms.pres, it, what, (int)idx);
            else
                st = cm_fail(err, CM_ERR_NOT_CONVERGED, 0, -1,
                             "angle QP did not converge in %d iterations: primal %.3g rad, dual %.3g rad, "
                             "gap %.3g rad^2 (tolerance %g)", it, ms.pres, ms.dres, ms.gap, p.tolerance);
            goto out;
        }
        q.it = it;
        q.frac = fmin(0.99, it / EXPECTED_ITERATIONS);
        if (cm_progress_tick(progress, CM_STAGE_ANGLES, q.frac)) {
            st = cm_fail(err, CM_ERR_CANCELED, 0, -1, "canceled in the angle QP at iteration %d", it);
            goto out;
        }
        double beta = assemble(&q);
        for (int tries = 0;; tries++) {
            if ((st = inner_tick(&q, 0.2, "before a factorization", err)) != CM_OK) goto out;
            rep->factorizations++;
            st = cm_sparse_factor(q.sp, beta, err);
            if (st != CM_ERR_NOT_CONVERGED || tries == 3) break;
            beta *= 1e3;    /* numerically singular: regularize harder */
        }
        if (st != CM_OK) goto out;
        if ((st = inner_tick(&q, 0.5, "after a factorization", err)) != CM_OK) goto out;
        /* predictor */
        if ((st = newton_step(&q, 0, 0.0, p.tolerance, err)) != CM_OK) goto out;
        double aa = fmin(1.0, max_step(&q)), mua = 0.0;
        for (int32_t i = 0; i < q.m; i++) {
            mua += (q.s[i] + aa * q.ds[i]) * (q.z[i] + aa * q.dz[i]);
            q.dsdz[i] = q.ds[i] * q.dz[i];
        }
        mua /= q.m;
        double sigma = pow(fmin(1.0, mua / ms.mu), 3);
        /* corrector */
        if ((st = newton_step(&q, 1, sigma * ms.mu, p.tolerance, err)) != CM_OK) goto out;
        /* fraction to the boundary 0.99, tending to 1 with the gap so that
         * the last iterations converge superlinearly instead of by 100x */
        double tau = fmin(1.0 - 1e-6, fmax(STEP_FRACTION, 1.0 - ms.gap));
        double a = fmin(1.0, tau * max_step(&q));
        for (int32_t j = 0; j < q.n; j++) q.x[j] += a * q.dx[j];
        for (int32_t r = 0; r < q.nr; r++) q.y[r] += a * q.dy[r];
        for (int32_t i = 0; i < q.m; i++) {
            q.s[i] += a * q.ds[i];
            q.z[i] += a * q.dz[i];
        }
    }
    rep->iterations = it;
    rep->primal_residual = ms.pres;
    rep->dual_residual = ms.dres;
    rep->gap = ms.gap;
    rep->objective = ms.obj;
    finish(&q, alpha_hat, theta, rep);
out:
    if (q.sp && cm_sparse_factor_nnz(q.sp) > 0) {
        rep->analyses++;
        rep->factor_nnz = cm_sparse_factor_nnz(q.sp);
    }
    if (st != CM_OK && it > 0) {
        rep->iterations = it;
        rep->primal_residual = ms.pres;
        rep->dual_residual = ms.dres;
        rep->gap = ms.gap;
        rep->objective = ms.obj;
    }
    qp_free(&q);
    return st;
}

/* Target angles in [0, pi] and twin[] an involution between distinct faces. */
static cm_status check_input(const cm_tri *t, const double *alpha, cm_error *err)
{
    int32_t nh = 3 * t->nf;
    for (int32_t h = 0; h < nh; h++) {
        if (!isfinite(alpha[h]) || alpha[h] < 0 || alpha[h] > M_PI)
            return cm_fail(err, isfinite(alpha[h]) ? CM_ERR_INTERNAL : CM_ERR_NONFINITE, 0, h / 3,
                           "angle QP: corner %d of face %d has target angle %g, outside [0, pi]",
                           (int)(h % 3), (int)(h / 3), alpha[h]);
        int32_t g = t->twin[h];
        if (g >= nh || g == h || (g >= 0 && (t->twin[g] != h || g / 3 == h / 3)))
            return cm_fail(err, CM_ERR_INTERNAL, 0, h, "angle QP: bad twin %d of halfedge %d", (int)g, (int)h);
    }
    return CM_OK;
}

/* Progress of the fallback, mapped after what the active set reported so
 * that the fraction never goes back. */
typedef struct progress_tail { const cm_progress *inner; double base; } progress_tail;

static int tail_tick(void *user, cm_stage stage, double fraction)
{
    const progress_tail *pt = user;
    return cm_progress_tick(pt->inner, stage, pt->base + (1.0 - pt->base) * fraction);
}

static int note_tick(void *user, cm_stage stage, double fraction)
{
    progress_tail *pt = user;
    pt->base = fraction;
    return cm_progress_tick(pt->inner, stage, fraction);
}

/* The dispatcher: defaults, checks shared by both methods, the active set,
 * and the interior point when the active set gives up (cycling, its
 * iteration cap, dependent working rows or residuals above tolerance).
 * Infeasible data usually shows in the active set as one of those; the
 * interior point then reports it (see the infeasibility rules above). */
cm_status cm_angles_solve(const cm_tri *t, const double *alpha,
                          const uint8_t *vrow_kind, const double *vrow_target,
                          const cm_angle_params *params, const cm_progress *progress,
                          double *alpha_hat, double *theta,
                          cm_angle_report *rep, cm_error *err)
{
    cm_angle_params p = params ? *params : (cm_angle_params){0};
    cm_angle_report rdummy;
    if (!rep) rep = &rdummy;
    memset(rep, 0, sizeof *rep);
    cm_error_clear(err);
    if (p.angle_margin == 0) p.angle_margin = CM_DEFAULT_ANGLE_MARGIN;
    if (p.theta_margin == 0) p.theta_margin = DEFAULT_THETA_MARGIN;
    if (p.max_iterations == 0) p.max_iterations = DEFAULT_MAX_ITERATIONS;
    if (p.tolerance == 0) p.tolerance = DEFAULT_TOLERANCE;
    if (!(p.angle_margin > 0 && p.angle_margin < M_PI / 6))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "angle_margin %g must be in (0, pi/6)", p.angle_margin);
    if (!(p.theta_margin > 0 && p.theta_margin < M_PI / 2))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "theta_margin %g must be in (0, pi/2)", p.theta_margin);
    if (!(p.tolerance > 0 && p.tolerance < 1e-2) || p.max_iterations < 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "angle QP: bad tolerance %g or max_iterations %d",
                       p.tolerance, p.max_iterations);
    if (p.force_method < CM_ANGLE_AUTO || p.force_method > CM_ANGLE_FORCE_INTERIOR_POINT)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "angle QP: unknown force_method %d", p.force_method);
    rep->angle_margin = p.angle_margin;
    rep->theta_margin = p.theta_margin;
    if (t->nf <= 0) return cm_fail(err, CM_ERR_EMPTY, 0, -1, "angle QP: no faces");
    cm_status st = check_input(t, alpha, err);
    if (st != CM_OK) return st;
    int32_t drop = -1;
    st = cm_angles_check_rows(t, vrow_kind, vrow_target, p.angle_margin, p.theta_margin, &drop, err);
    if (st != CM_OK) return st;

    progress_tail pt = {progress, 0.0};
    cm_progress noted = {note_tick, &pt}, tail = {tail_tick, &pt};
    if (p.force_method != CM_ANGLE_FORCE_INTERIOR_POINT) {
        rep->method = CM_ANGLE_METHOD_ACTIVE_SET;
        st = cm_angles_active_set(t, alpha, vrow_kind, vrow_target, drop, &p, &noted, alpha_hat, theta,
                                  rep, err);
        if (st != CM_ERR_NOT_CONVERGED || p.force_method == CM_ANGLE_FORCE_ACTIVE_SET) return st;
    }
    /* the interior point from scratch; the active set's counters stay */
    cm_angle_report as = *rep;
    memset(rep, 0, sizeof *rep);
    rep->angle_margin = p.angle_margin;
    rep->theta_margin = p.theta_margin;
    rep->method = CM_ANGLE_METHOD_INTERIOR_POINT;
    rep->active_set_iterations = as.active_set_iterations;
    rep->factorizations = as.factorizations;
    rep->reused_factorizations = as.reused_factorizations;
    rep->analyses = as.analyses;
    rep->fallback = as.fallback;
    cm_error_clear(err);
    return angles_solve_ipm(t, alpha, vrow_kind, vrow_target, drop, &p, &tail, alpha_hat, theta, rep, err);
}
