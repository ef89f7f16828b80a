/* test_lowrank.c - tests of core/solve/lowrank.c: after a change of a few rows of
 * a factored sparse SPD matrix (a 5-point Laplacian plus a shift on a
 * 30 x 30 grid), solves through the old factor agree with a factorization
 * of the new matrix to 1e-12 relative: a symmetric change of one 2 x 2
 * block (rank 2), a row turned into an identity row and back (the angle
 * QP's Delaunay rows), an indefinite change; no change gives rank 0 and the
 * old solve; too many rows or too high a rank is refused (NULL, CM_OK); a
 * change that makes the matrix singular is refused by its small pivot. */
#include "lowrank.h"
#include "sparse.h"
#include "testlib.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define G 30
#define N (G * G)

typedef struct mat {
    int32_t colptr[N + 1];
    int32_t rowidx[3 * N];
    double val[3 * N];
} mat;

/* Upper triangle of the grid Laplacian + 0.1 I, by columns: the column's
 * lower-numbered neighbours (left, below), then the diagonal. */
static void laplacian(mat *a)
{
    int32_t nz = 0;
    for (int32_t j = 0; j < N; j++) {
        a->colptr[j] = nz;
        int32_t x = j % G, y = j / G;
        if (y > 0) { a->rowidx[nz] = j - G; a->val[nz++] = -1.0; }
        if (x > 0) { a->rowidx[nz] = j - 1; a->val[nz++] = -1.0; }
        a->rowidx[nz] = j;
        a->val[nz++] = 4.1;
    }
    a->colptr[N] = nz;
}

static int32_t find(const mat *a, int32_t i, int32_t j) /* entry (i, j), i <= j */
{
    for (int32_t p = a->colptr[j]; p < a->colptr[j + 1]; p++)
        if (a->rowidx[p] == i) return p;
    return -1;
}

/* max |x_lowrank - x_direct| / max |x_direct| for b = (1, 2, ..., N) mod 7 */
static double compare(cm_sparse *old, const mat *a, const mat *a0, int32_t *rank, int expect_object)
{
    cm_error err;
    cm_lowrank *w = NULL;
    CHECK_EQ_INT(cm_lowrank_create(old, N, a->colptr, a->rowidx, a0->val, a->val, 400, 24, &w, rank, &err), CM_OK);
    CHECK(expect_object ? w != NULL : w == NULL);
    if (!w) return INFINITY;
    double b[N], x[N], y[N];
    for (int32_t i = 0; i < N; i++) b[i] = (double)(i % 7) - 3.0;
    CHECK_EQ_INT(cm_lowrank_solve(w, b, x, &err), CM_OK);
    cm_sparse *fresh = NULL;
    CHECK_EQ_INT(cm_sparse_create(CM_SPARSE_SYMMETRIC_UPPER, N, N, a->colptr, a->rowidx, &fresh, &err), CM_OK);
    memcpy(cm_sparse_values(fresh), a->val, (size_t)a->colptr[N] * sizeof(double));
    CHECK_EQ_INT(cm_sparse_factor(fresh, 0.0, &err), CM_OK);
    CHECK_EQ_INT(cm_sparse_solve(fresh, b, y, &err), CM_OK);
    double e = 0, m = 0;
    for (int32_t i = 0; i < N; i++) {
        e = fmax(e, fabs(x[i] - y[i]));
        m = fmax(m, fabs(y[i]));
    }
    /* x aliasing b works too */
    double xb[N];
    memcpy(xb, b, sizeof xb);
    CHECK_EQ_INT(cm_lowrank_solve(w, xb, xb, &err), CM_OK);
    CHECK(memcmp(xb, x, sizeof x) == 0);
    cm_sparse_free(fresh);
    cm_lowrank_free(w);
    return e / m;
}

int main(void)
{
    static mat a0, a;
    laplacian(&a0);
    cm_error err;
    cm_sparse *old = NULL;
    CHECK_EQ_INT(cm_sparse_create(CM_SPARSE_SYMMETRIC_UPPER, N, N, a0.colptr, a0.rowidx, &old, &err), CM_OK);
    memcpy(cm_sparse_values(old), a0.val, (size_t)a0.colptr[N] * sizeof(double));
    CHECK_EQ_INT(cm_sparse_factor(old, 0.0, &err), CM_OK);
    int32_t rank = -1;

    /* no change: rank 0, the old solve */
    a = a0;
    double e = compare(old, &a, &a0, &rank, 1);
    CHECK_EQ_INT(rank, 0);
    CHECK_LE(e, 1e-14);

    /* a 2 x 2 block of rows 40, 41 changed (a face block of the QP) */
    a = a0;
    a.val[find(&a, 40, 40)] += 0.7;
    a.val[find(&a, 41, 41)] += 0.3;
    a.val[find(&a, 40, 41)] -= 0.2;
    e = compare(old, &a, &a0, &rank, 1);
    printf("lowrank: 2x2 block, rank %d, relative error %.3g\n", (int)rank, e);
    CHECK_EQ_INT(rank, 2);
    CHECK_LE(e, 1e-12);

    /* row 300 made an identity row (its couplings 0, diagonal 1), as a
     * Delaunay row leaving the working set, plus an indefinite but
     * SPD-keeping change elsewhere; then back to a0 except the latter */
    a = a0;
    for (int32_t p = a.colptr[300]; p < a.colptr[301]; p++) a.val[p] = a.rowidx[p] == 300 ? 1.0 : 0.0;
    a.val[find(&a, 300, 301)] = 0.0;
    a.val[find(&a, 300, 330)] = 0.0;
    a.val[find(&a, 700, 700)] += 2.0;
    a.val[find(&a, 699, 700)] += 0.5;
    a.val[find(&a, 699, 699)] -= 0.05;
    e = compare(old, &a, &a0, &rank, 1);
    printf("lowrank: identity row and an indefinite change, rank %d, relative error %.3g\n", (int)rank, e);
    CHECK(rank >= 3 && rank <= 6);
    CHECK_LE(e, 1e-12);

    /* too many rows: every diagonal shifted */
    a = a0;
    for (int32_t j = 0; j < N; j++) a.val[find(&a, j, j)] += 1e-3;
    compare(old, &a, &a0, &rank, 0);

    /* too high a rank within the row bound: 30 separate diagonal changes */
    a = a0;
    for (int32_t k = 0; k < 30; k++) a.val[find(&a, 17 * k, 17 * k)] += 1.0;
    compare(old, &a, &a0, &rank, 0);
    CHECK_EQ_INT(rank, 30);

    /* singular: row and column 450 zeroed (diagonal 0) */
    a = a0;
    for (int32_t p = a.colptr[450]; p < a.colptr[451]; p++) a.val[p] = 0.0;
    a.val[find(&a, 450, 451)] = 0.0;
    a.val[find(&a, 450, 480)] = 0.0;
    cm_lowrank *w = NULL;
    CHECK_EQ_INT(cm_lowrank_create(old, N, a.colptr, a.rowidx, a0.val, a.val, 400, 24, &w, &rank, &err), CM_OK);
    CHECK(w == NULL);
    cm_lowrank_free(w);
    cm_sparse_free(old);
    return cm_test_finish("lowrank");
}
