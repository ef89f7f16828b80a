/* lowrank.h - solves with a factored sparse matrix after a small change of
 * its values (internal).
 *
 * The angle QP's active set changes a few constraints per late iteration;
 * its matrix S then differs from the last factored one, S0, in the entries
 * of a few rows R only: S = S0 + E M E' with E the columns of the identity
 * at R and M = (S - S0)[R, R] (dense, symmetric, possibly indefinite). With
 * M = V diag(lambda) V' (Jacobi, eigenvalues below 1e-13 of the largest
 * dropped: the differences are exact zeros outside the change, so the
 * numerical rank is the change's), U = E V and Z = S0^-1 U (one blocked
 * solve for all r columns), the Sherman-Morrison-Woodbury identity gives
 *   S^-1 b = x - Z C^-1 (U' x),  x = S0^-1 b,  C = diag(1 / lambda) + U' Z,
 * one solve with the old factor plus O(n r) per right-hand side. A
 * factorization of S would cost about 12 single solves on 1.45M faces
 * (measured: 1.8 s against 0.15 s) and a blocked solve about a third of a
 * single one per column, so a change of rank r costs about r / 3 + 1
 * single solves instead of 12 (see angles_active.c for where it is used). */
#ifndef CM_LOWRANK_H
#define CM_LOWRANK_H
#include "circlemap.h"
#include "sparse.h"

typedef struct cm_lowrank cm_lowrank; /* opaque */

/* For s (factored, its factor being of the values values0) and the new
 * values (same pattern: n, colptr, rowidx of the upper triangle): *out for
 * cm_lowrank_solve, or *out = NULL (CM_OK) when the change touches more
 * than max_rows rows, has rank above max_rank or makes C singular to
 * working precision (then factor S instead). *rank: the rank found (0: no
 * change). Errors: out of memory, a failed solve. Free with
 * cm_lowrank_free. */
cm_status cm_lowrank_create(cm_sparse *s, int32_t n, const int32_t *colptr, const int32_t *rowidx,
                            const double *values0, const double *values, int32_t max_rows,
                            int32_t max_rank, cm_lowrank **out, int32_t *rank, cm_error *err);

/* x = S^-1 b for the new values (x may alias b). */
cm_status cm_lowrank_solve(cm_lowrank *w, const double *b, double *x, cm_error *err);

void cm_lowrank_free(cm_lowrank *w); /* accepts NULL */
#endif
