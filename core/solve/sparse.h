/* sparse.h - the project's only door to CHOLMOD (internal).
 *
 * Two uses: (1) a symmetric positive definite matrix given by its upper
 * triangle in compressed-column form with a fixed pattern (Newton's
 * Hessian); (2) C*C' + beta*I for a rectangular C with a fixed pattern (the
 * interior-point Schur complement). In both, the pattern is analysed once
 * (AMD ordering, supernodal symbolic factorization) and every later
 * factorization only refreshes the values. One cm_sparse per thread.
 */
#ifndef CM_SPARSE_H
#define CM_SPARSE_H
#include <stddef.h>
#include <stdint.h>
#include "circlemap.h"

typedef struct cm_sparse cm_sparse; /* opaque */

/* Compressed-column pattern of an n_rows x n_cols matrix: colptr[n_cols+1],
 * rowidx[nnz], row indices sorted within each column. For the symmetric
 * kind only the upper triangle (row <= col) is stored. The arrays are
 * copied. */
typedef enum cm_sparse_kind { CM_SPARSE_SYMMETRIC_UPPER, CM_SPARSE_AAT } cm_sparse_kind;

cm_status cm_sparse_create(cm_sparse_kind kind, int32_t n_rows, int32_t n_cols,
                           const int32_t *colptr, const int32_t *rowidx,
                           cm_sparse **out, cm_error *err);
void cm_sparse_free(cm_sparse *s); /* accepts NULL */

/* Pointer to the nnz values, in the pattern's order; write them before
 * cm_sparse_factor. Owned by s. */
double *cm_sparse_values(cm_sparse *s);

/* The symbolic analysis alone (cm_sparse_factor does it on its first call
 * otherwise): AMD ordering and the supernodal structure. */
cm_status cm_sparse_analyze(cm_sparse *s, cm_error *err);

/* 1 if s is of the symmetric kind with exactly this n x n pattern. */
int cm_sparse_same_pattern(const cm_sparse *s, int32_t n, const int32_t *colptr, const int32_t *rowidx);

/* Numeric factorization of the matrix (symmetric kind) or of C*C' + beta*I
 * (AAT kind; beta ignored for symmetric, pass 0). The first call also does
 * the symbolic analysis. Returns CM_ERR_NOT_CONVERGED (with the column in
 * err->index) if the matrix is not positive definite. */
cm_status cm_sparse_factor(cm_sparse *s, double beta, cm_error *err);

/* Solve (factored matrix) x = b; b and x have the factor's dimension
 * (n_cols for symmetric, n_rows for AAT); x may alias b. */
cm_status cm_sparse_solve(cm_sparse *s, const double *b, double *x, cm_error *err);

/* The same for ncols right-hand sides at once, column-major (column c at
 * B + c * dim): one pass over the factor for all of them, several times
 * cheaper per column than single solves on large factors. X may alias B.
 * Allocates CHOLMOD's result for the duration of the call. */
cm_status cm_sparse_solve_many(cm_sparse *s, int32_t ncols, const double *B, double *X, cm_error *err);

/* 1 if the last cm_sparse_factor succeeded (a solve may use its factor
 * after the values changed: a stale factor, e.g. as a preconditioner). */
int cm_sparse_has_factor(const cm_sparse *s);

/* y = A x for the symmetric kind with the current values (both triangles
 * of the stored upper one); x and y have n_cols entries, must not alias. */
void cm_sparse_multiply(const cm_sparse *s, const double *x, double *y);

/* x = A^-1 b from the last factor, which may be of other values than the
 * current ones (stale): solve, then up to max_refinements steps of
 * iterative refinement x += L^-1 (b - A x) with the current values, until
 * max |b - A x| <= rtol max |b|. *ok = 1 if that was reached (else x is
 * the last iterate, to be discarded). res: scratch of n_cols doubles; b,
 * x, res must not alias. Symmetric kind only. */
cm_status cm_sparse_solve_refined(cm_sparse *s, const double *b, double *x, double rtol,
                                  int max_refinements, double *res, int *ok, cm_error *err);

/* The same, also giving the last max |b - A x| / max |b| (the absolute
 * residual when b = 0) and the refinement steps taken; either may be NULL. */
cm_status cm_sparse_solve_refined_report(cm_sparse *s, const double *b, double *x, double rtol,
                                         int max_refinements, double *res, int *ok,
                                         double *residual, int *refinements, cm_error *err);

/* Nonzeros in the factor L (after the first factorization), for reports. */
double cm_sparse_factor_nnz(const cm_sparse *s);
#endif
