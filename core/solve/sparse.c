/* sparse.c - the only file that includes cholmod.h.
 *
 * Wraps one cholmod_common, one matrix with a fixed pattern, its factor and
 * the dense workspaces of cholmod_solve2, so that the iteration loops of
 * stage 1 (interior point, C*C' + beta*I) and stage 2 (Newton, symmetric
 * Hessian) allocate nothing: the pattern is analysed once, later calls only
 * refresh values and refactor. Ordering: AMD (see cm_sparse_create);
 * always supernodal LL'.
 */
#include "sparse.h"
#include "circlemap_error.h"
#include <cholmod.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

struct cm_sparse {
    cm_sparse_kind kind;
    cholmod_common common;
    int started;
    cholmod_sparse *A;      /* the matrix (symmetric upper) or C (AAT) */
    cholmod_factor *L;      /* NULL until the first factorization */
    cholmod_dense *b, *x;   /* right-hand side and solution, factor dimension */
    cholmod_dense *Y, *E;   /* solve2 workspaces, allocated by CHOLMOD once */
    int32_t dim;            /* factor dimension */
    int factored;           /* L holds a successful numeric factorization */
};

cm_status cm_sparse_create(cm_sparse_kind kind, int32_t n_rows, int32_t n_cols,
                           const int32_t *colptr, const int32_t *rowidx,
                           cm_sparse **out, cm_error *err)
{
    *out = NULL;
    if (n_rows < 0 || n_cols < 0 || (kind == CM_SPARSE_SYMMETRIC_UPPER && n_rows != n_cols))
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "sparse: bad dimensions %d x %d",
                       (int)n_rows, (int)n_cols);
    cm_sparse *s = calloc(1, sizeof *s);
    if (!s) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (sparse solver)");
    s->kind = kind;
    cholmod_start(&s->common);
    s->started = 1;
    s->common.print = 0;          /* errors are reported through cm_error */
    s->common.error_handler = NULL;
    /* Always LL' (supernodal): a simplicial LDL' would factor an indefinite
     * matrix without complaint, and Newton must know when that happens. */
    s->common.supernodal = CHOLMOD_SUPERNODAL;
    /* AMD only. CHOLMOD's default also tries METIS when AMD's factor looks
     * expensive (flops / nnz(L) >= 500): on 1.45M faces METIS cut the
     * flops 3x but each analysis took 8-11 s against AMD's 1-1.7 s, and
     * with ~12 factorizations in the pipeline the METIS trials made the
     * whole run 78 s instead of 56 s (measured). */
    s->common.nmethods = 1;
    s->common.method[0].ordering = CHOLMOD_AMD;
    size_t nnz = (size_t)colptr[n_cols];
    s->A = cholmod_allocate_sparse((size_t)n_rows, (size_t)n_cols, nnz, 1, 1,
                                   kind == CM_SPARSE_SYMMETRIC_UPPER ? 1 : 0,
                                   CHOLMOD_REAL, &s->common);
    s->dim = kind == CM_SPARSE_SYMMETRIC_UPPER ? n_cols : n_rows;
    if (!s->A) goto nomem;
    memcpy(s->A->p, colptr, ((size_t)n_cols + 1) * sizeof(int32_t));
    memcpy(s->A->i, rowidx, nnz * sizeof(int32_t));
    memset(s->A->x, 0, nnz * sizeof(double));
    s->b = cholmod_zeros((size_t)s->dim, 1, CHOLMOD_REAL, &s->common);
    if (!s->b) goto nomem;
    *out = s;
    return CM_OK;
nomem:
    cm_sparse_free(s);
    return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (sparse matrix with %zu nonzeros)", nnz);
}

void cm_sparse_free(cm_sparse *s)
{
    if (!s) return;
    if (s->started) {
        cholmod_free_sparse(&s->A, &s->common);
        cholmod_free_factor(&s->L, &s->common);
        cholmod_free_dense(&s->b, &s->common);
        cholmod_free_dense(&s->x, &s->common);
        cholmod_free_dense(&s->Y, &s->common);
        cholmod_free_dense(&s->E, &s->common);
        cholmod_finish(&s->common);
    }
    free(s);
}

double *cm_sparse_values(cm_sparse *s) { return (double *)s->A->x; }

cm_status cm_sparse_analyze(cm_sparse *s, cm_error *err)
{
    if (s->L) return CM_OK;
    s->L = cholmod_analyze(s->A, &s->common);
    if (!s->L)
        return cm_fail(err, s->common.status == CHOLMOD_OUT_OF_MEMORY ? CM_ERR_NOMEM : CM_ERR_INTERNAL,
                       0, -1, "sparse: symbolic analysis failed (CHOLMOD status %d)",
                       s->common.status);
    return CM_OK;
}

int cm_sparse_same_pattern(const cm_sparse *s, int32_t n, const int32_t *colptr, const int32_t *rowidx)
{
    if (s->kind != CM_SPARSE_SYMMETRIC_UPPER || (int32_t)s->A->ncol != n || (int32_t)s->A->nrow != n) return 0;
    const int32_t *p = s->A->p, *i = s->A->i;
    return memcmp(p, colptr, ((size_t)n + 1) * sizeof *p) == 0 &&
           memcmp(i, rowidx, (size_t)colptr[n] * sizeof *i) == 0;
}

cm_status cm_sparse_factor(cm_sparse *s, double beta, cm_error *err)
{
    cm_status st = cm_sparse_analyze(s, err);
    if (st != CM_OK) return st;
    double b[2] = {beta, 0.0};
    s->factored = 0;
    int ok = cholmod_factorize_p(s->A, b, NULL, 0, s->L, &s->common);
    if (s->common.status == CHOLMOD_NOT_POSDEF)
        return cm_fail(err, CM_ERR_NOT_CONVERGED, 0, (int64_t)s->L->minor,
                       "sparse: matrix not positive definite at column %lld",
                       (long long)s->L->minor);
    if (!ok || s->common.status < 0)
        return cm_fail(err, s->common.status == CHOLMOD_OUT_OF_MEMORY ? CM_ERR_NOMEM : CM_ERR_INTERNAL,
                       0, -1, "sparse: factorization failed (CHOLMOD status %d)", s->common.status);
    s->factored = 1;
    return CM_OK;
}

int cm_sparse_has_factor(const cm_sparse *s) { return s->factored; }

void cm_sparse_multiply(const cm_sparse *s, const double *x, double *y)
{
    const int32_t *p = s->A->p, *i = s->A->i;
    const double *v = s->A->x;
    int32_t n = (int32_t)s->A->ncol;
    for (int32_t r = 0; r < n; r++) y[r] = 0.0;
    for (int32_t c = 0; c < n; c++) {
        double xc = x[c], acc = 0.0;
        for (int32_t k = p[c]; k < p[c + 1]; k++) {
            int32_t r = i[k];
            acc += v[k] * x[r];
            if (r != c) y[r] += v[k] * xc; /* the mirrored lower entry */
        }
        y[c] += acc;
    }
}

cm_status cm_sparse_solve(cm_sparse *s, const double *b, double *x, cm_error *err)
{
    if (!s->factored) return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "sparse: solve before factor");
    memcpy(s->b->x, b, (size_t)s->dim * sizeof(double));
    if (!cholmod_solve2(CHOLMOD_A, s->L, s->b, NULL, &s->x, NULL, &s->Y, &s->E, &s->common))
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "sparse: solve failed (CHOLMOD status %d)",
                       s->common.status);
    memcpy(x, s->x->x, (size_t)s->dim * sizeof(double));
    return CM_OK;
}

cm_status cm_sparse_solve_many(cm_sparse *s, int32_t ncols, const double *B, double *X, cm_error *err)
{
    if (!s->factored) return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "sparse: solve before factor");
    if (ncols <= 0) return CM_OK;
    cholmod_dense b;   /* a view of the caller's B, which CHOLMOD only reads */
    memset(&b, 0, sizeof b);
    b.nrow = (size_t)s->dim;
    b.ncol = (size_t)ncols;
    b.nzmax = b.nrow * b.ncol;
    b.d = b.nrow;
    b.x = (void *)B;
    b.xtype = CHOLMOD_REAL;
    b.dtype = CHOLMOD_DOUBLE;
    cholmod_dense *x = cholmod_solve(CHOLMOD_A, s->L, &b, &s->common);
    if (!x)
        return cm_fail(err, s->common.status == CHOLMOD_OUT_OF_MEMORY ? CM_ERR_NOMEM : CM_ERR_INTERNAL, 0, -1,
                       "sparse: solve of %d columns failed (CHOLMOD status %d)", (int)ncols, s->common.status);
    for (int32_t c = 0; c < ncols; c++)
        memcpy(X + (size_t)c * s->dim, (double *)x->x + (size_t)c * x->d, (size_t)s->dim * sizeof(double));
    cholmod_free_dense(&x, &s->common);
    return CM_OK;
}

cm_status cm_sparse_solve_refined(cm_sparse *s, const double *b, double *x, double rtol,
                                  int max_refinements, double *res, int *ok, cm_error *err)
{
    return cm_sparse_solve_refined_report(s, b, x, rtol, max_refinements, res, ok, NULL, NULL, err);
}

cm_status cm_sparse_solve_refined_report(cm_sparse *s, const double *b, double *x, double rtol,
                                         int max_refinements, double *res, int *ok,
                                         double *residual, int *refinements, cm_error *err)
{
    int32_t n = s->dim;
    double bm = 0;
    *ok = 0;
    for (int32_t v = 0; v < n; v++) bm = fmax(bm, fabs(b[v]));
    cm_status st = cm_sparse_solve(s, b, x, err);
    for (int k = 0; st == CM_OK; k++) {
        cm_sparse_multiply(s, x, res);
        double rm = 0;
        for (int32_t v = 0; v < n; v++) {
            res[v] = b[v] - res[v];
            rm = fmax(rm, fabs(res[v]));
        }
        if (residual) *residual = bm > 0 ? rm / bm : rm;
        if (refinements) *refinements = k;
        if (rm <= rtol * bm) { *ok = 1; break; }
        if (k == max_refinements) break;
        if ((st = cm_sparse_solve(s, res, res, err)) != CM_OK) break;
        for (int32_t v = 0; v < n; v++) x[v] += res[v];
    }
    return st;
}

double cm_sparse_factor_nnz(const cm_sparse *s)
{
    if (!s->L) return 0.0;
    return s->common.lnz;
}
