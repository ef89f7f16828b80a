/* lowrank.c - solves after a small change of a factored matrix (lowrank.h). */
#include "lowrank.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define EIG_DROP 1e-13      /* eigenvalues of M below this times the largest are zero */
#define PIVOT_TOL 1e-12     /* C's LU: smallest pivot against its largest entry */
#define JACOBI_SWEEPS 60
#define BLOCK_COLUMNS 8     /* columns per blocked solve: bounds the n x 8 temporaries */

struct cm_lowrank {
    cm_sparse *s;
    int32_t n, m, r;
    int32_t *rows;      /* m: the touched rows R, increasing */
    double *V;          /* m x r (column a at V + a * m): kept eigenvectors */
    double *Z;          /* n x r, column-major: S0^-1 U */
    double *LU;         /* r x r row-major, LU of C with row pivots piv */
    int32_t *piv;
    double *t;          /* r scratch */
};

void cm_lowrank_free(cm_lowrank *w)
{
    if (!w) return;
    free(w->rows);
    free(w->V);
    free(w->Z);
    free(w->LU);
    free(w->piv);
    free(w->t);
    free(w);
}

/* Eigen-decomposition of the symmetric m x m A (row-major, destroyed: its
 * diagonal ends as the eigenvalues) by cyclic Jacobi rotations; Q (m x m,
 * row-major) receives the eigenvectors as columns. Quadratic convergence:
 * a few sweeps for the m of a few hundred it is used with. */
static void jacobi(double *A, double *Q, int32_t m)
{
    for (int32_t i = 0; i < m; i++)
        for (int32_t j = 0; j < m; j++) Q[(size_t)i * m + j] = i == j;
    for (int sweep = 0; sweep < JACOBI_SWEEPS; sweep++) {
        double off = 0.0, all = 0.0;
        for (int32_t i = 0; i < m; i++)
            for (int32_t j = 0; j < m; j++) {
                double a = A[(size_t)i * m + j];
                all += a * a;
                if (i != j) off += a * a;
            }
        if (off <= 1e-32 * all || off == 0.0) return;
        for (int32_t p = 0; p < m; p++)
            for (int32_t q = p + 1; q < m; q++) {
                double apq = A[(size_t)p * m + q];
                if (apq == 0.0) continue;
                double app = A[(size_t)p * m + p], aqq = A[(size_t)q * m + q];
                double tau = (aqq - app) / (2.0 * apq);
                double t = (tau >= 0 ? 1.0 : -1.0) / (fabs(tau) + sqrt(1.0 + tau * tau));
                double c = 1.0 / sqrt(1.0 + t * t), s = t * c;
                for (int32_t k = 0; k < m; k++) {   /* A <- J' A J */
                    double akp = A[(size_t)k * m + p], akq = A[(size_t)k * m + q];
                    A[(size_t)k * m + p] = c * akp - s * akq;
                    A[(size_t)k * m + q] = s * akp + c * akq;
                }
                for (int32_t k = 0; k < m; k++) {
                    double apk = A[(size_t)p * m + k], aqk = A[(size_t)q * m + k];
                    A[(size_t)p * m + k] = c * apk - s * aqk;
                    A[(size_t)q * m + k] = s * apk + c * aqk;
                }
                for (int32_t k = 0; k < m; k++) {
                    double qkp = Q[(size_t)k * m + p], qkq = Q[(size_t)k * m + q];
                    Q[(size_t)k * m + p] = c * qkp - s * qkq;
                    Q[(size_t)k * m + q] = s * qkp + c * qkq;
                }
            }
    }
}

/* LU with partial pivoting of the r x r row-major A in place; 0 when a
 * pivot is below PIVOT_TOL times the largest entry. */
static int lu_factor(double *A, int32_t *piv, int32_t r)
{
    double big = 0.0;
    for (int32_t i = 0; i < r * r; i++) big = fmax(big, fabs(A[i]));
    if (!(big > 0)) return 0;
    for (int32_t k = 0; k < r; k++) {
        int32_t p = k;
        for (int32_t i = k + 1; i < r; i++)
            if (fabs(A[(size_t)i * r + k]) > fabs(A[(size_t)p * r + k])) p = i;
        if (!(fabs(A[(size_t)p * r + k]) > PIVOT_TOL * big)) return 0;
        piv[k] = p;
        if (p != k)
            for (int32_t j = 0; j < r; j++) {
                double tmp = A[(size_t)k * r + j];
                A[(size_t)k * r + j] = A[(size_t)p * r + j];
                A[(size_t)p * r + j] = tmp;
            }
        for (int32_t i = k + 1; i < r; i++) {
            double l = A[(size_t)i * r + k] /= A[(size_t)k * r + k];
            for (int32_t j = k + 1; j < r; j++) A[(size_t)i * r + j] -= l * A[(size_t)k * r + j];
        }
    }
    return 1;
}

static void lu_solve(const double *LU, const int32_t *piv, int32_t r, double *x)
{
    for (int32_t k = 0; k < r; k++) {
        double tmp = x[k];
        x[k] = x[piv[k]];
        x[piv[k]] = tmp;
    }
    for (int32_t i = 0; i < r; i++)
        for (int32_t j = 0; j < i; j++) x[i] -= LU[(size_t)i * r + j] * x[j];
    for (int32_t i = r - 1; i >= 0; i--) {
        for (int32_t j = i + 1; j < r; j++) x[i] -= LU[(size_t)i * r + j] * x[j];
        x[i] /= LU[(size_t)i * r + i];
    }
}

cm_status cm_lowrank_create(cm_sparse *s, int32_t n, const int32_t *colptr, const int32_t *rowidx,
                            const double *values0, const double *values, int32_t max_rows,
                            int32_t max_rank, cm_lowrank **out, int32_t *rank, cm_error *err)
{
    *out = NULL;
    *rank = 0;
    cm_status st = CM_OK;
    int32_t *slot = malloc(((size_t)n + 1) * sizeof *slot);   /* row -> position in R, or -1 */
    double *M = NULL, *Q = NULL, *U = NULL, *lam = NULL;
    cm_lowrank *w = calloc(1, sizeof *w);
    if (!slot || !w) goto nomem;
    w->s = s;
    w->n = n;
    for (int32_t i = 0; i < n; i++) slot[i] = -1;
    int32_t m = 0;
    for (int32_t j = 0; j < n; j++)
        for (int32_t p = colptr[j]; p < colptr[j + 1]; p++)
            if (values[p] != values0[p]) {
                if (slot[j] < 0) slot[j] = m++;
                if (slot[rowidx[p]] < 0) slot[rowidx[p]] = m++;
            }
    if (m > max_rows) goto done;   /* refused: *out stays NULL */
    w->m = m;
    w->rows = malloc(((size_t)m + 1) * sizeof *w->rows);
    M = calloc((size_t)m * m + 1, sizeof *M);
    Q = malloc(((size_t)m * m + 1) * sizeof *Q);
    if (!w->rows || !M || !Q) goto nomem;
    /* R in increasing row order (the positions were given in discovery order) */
    for (int32_t i = 0, k = 0; i < n; i++)
        if (slot[i] >= 0) { w->rows[k] = i; slot[i] = k++; }
    for (int32_t j = 0; j < n; j++)
        for (int32_t p = colptr[j]; p < colptr[j + 1]; p++) {
            double d = values[p] - values0[p];
            if (d == 0.0) continue;
            int32_t a = slot[rowidx[p]], b = slot[j];
            M[(size_t)a * m + b] += d;
            if (a != b) M[(size_t)b * m + a] += d;
        }
    jacobi(M, Q, m);
    double lmax = 0.0;
    for (int32_t k = 0; k < m; k++) lmax = fmax(lmax, fabs(M[(size_t)k * m + k]));
    int32_t r = 0;
    for (int32_t k = 0; k < m; k++) r += fabs(M[(size_t)k * m + k]) > EIG_DROP * lmax;
    *rank = r;
    if (r > max_rank) goto done;
    w->r = r;
    w->V = malloc(((size_t)m * r + 1) * sizeof *w->V);
    w->Z = malloc(((size_t)n * r + 1) * sizeof *w->Z);
    w->LU = malloc(((size_t)r * r + 1) * sizeof *w->LU);
    w->piv = malloc(((size_t)r + 1) * sizeof *w->piv);
    w->t = malloc(((size_t)r + 1) * sizeof *w->t);
    lam = malloc(((size_t)r + 1) * sizeof *lam);
    U = calloc((size_t)n * BLOCK_COLUMNS + 1, sizeof *U);
    if (!w->V || !w->Z || !w->LU || !w->piv || !w->t || !lam || !U) goto nomem;
    for (int32_t k = 0, a = 0; k < m; k++) {
        double l = M[(size_t)k * m + k];
        if (!(fabs(l) > EIG_DROP * lmax)) continue;
        lam[a] = l;
        for (int32_t i = 0; i < m; i++) w->V[(size_t)a * m + i] = Q[(size_t)i * m + k];
        a++;
    }
    /* Z = S0^-1 U, U = E V, in blocks */
    for (int32_t a0 = 0; a0 < r; a0 += BLOCK_COLUMNS) {
        int32_t nc = r - a0 < BLOCK_COLUMNS ? r - a0 : BLOCK_COLUMNS;
        for (int32_t c = 0; c < nc; c++)
            for (int32_t k = 0; k < m; k++) U[(size_t)c * n + w->rows[k]] = w->V[(size_t)(a0 + c) * m + k];
        if ((st = cm_sparse_solve_many(s, nc, U, w->Z + (size_t)a0 * n, err)) != CM_OK) goto done;
        for (int32_t c = 0; c < nc; c++)
            for (int32_t k = 0; k < m; k++) U[(size_t)c * n + w->rows[k]] = 0.0;
    }
    /* C = diag(1 / lambda) + V' Z[R, :] */
    for (int32_t a = 0; a < r; a++)
        for (int32_t b = 0; b < r; b++) {
            double acc = a == b ? 1.0 / lam[a] : 0.0;
            for (int32_t k = 0; k < m; k++) acc += w->V[(size_t)a * m + k] * w->Z[(size_t)b * n + w->rows[k]];
            w->LU[(size_t)a * r + b] = acc;
        }
    if (r > 0 && !lu_factor(w->LU, w->piv, r)) goto done;   /* C singular: refused */
    *out = w;
    w = NULL;
    goto done;
nomem:
    st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (low-rank update on %d rows)", (int)n);
done:
    cm_lowrank_free(w);
    free(slot);
    free(M);
    free(Q);
    free(U);
    free(lam);
    return st;
}

cm_status cm_lowrank_solve(cm_lowrank *w, const double *b, double *x, cm_error *err)
{
    cm_status st = cm_sparse_solve(w->s, b, x, err);
    if (st != CM_OK || w->r == 0) return st;
    int32_t n = w->n, m = w->m, r = w->r;
    for (int32_t a = 0; a < r; a++) {
        double acc = 0.0;
        for (int32_t k = 0; k < m; k++) acc += w->V[(size_t)a * m + k] * x[w->rows[k]];
        w->t[a] = acc;
    }
    lu_solve(w->LU, w->piv, r, w->t);
    for (int32_t a = 0; a < r; a++) {
        const double *z = w->Z + (size_t)a * n;
        double ya = w->t[a];
        for (int32_t i = 0; i < n; i++) x[i] -= z[i] * ya;
    }
    return CM_OK;
}
