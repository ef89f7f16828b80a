/* test_sparse.c - the CHOLMOD wrapper: symmetric and C*C' + beta*I solves
 * against residuals computed here. */
#include "sparse.h"
#include "testlib.h"

static void test_symmetric(void)
{
    /* tridiagonal (-1, 2.5, -1), n = 50, upper triangle by columns */
    enum { N = 50 };
    int32_t colptr[N + 1], rowidx[2 * N];
    int32_t k = 0;
    for (int32_t j = 0; j < N; j++) {
        colptr[j] = k;
        if (j > 0) rowidx[k++] = j - 1;
        rowidx[k++] = j;
    }
    colptr[N] = k;
    cm_sparse *s = NULL;
    cm_error err;
    CHECK_EQ_INT(cm_sparse_create(CM_SPARSE_SYMMETRIC_UPPER, N, N, colptr, rowidx, &s, &err), CM_OK);
    for (int round = 0; round < 2; round++) {
        double diag = 2.5 + round;
        double *v = cm_sparse_values(s);
        for (int32_t j = 0, p = 0; j < N; j++) {
            if (j > 0) v[p++] = -1.0;
            v[p++] = diag;
        }
        CHECK_EQ_INT(cm_sparse_factor(s, 0.0, &err), CM_OK);
        double b[N], x[N];
        for (int i = 0; i < N; i++) b[i] = sin(0.3 * i) + 1.0;
        CHECK_EQ_INT(cm_sparse_solve(s, b, x, &err), CM_OK);
        double res = 0;
        for (int i = 0; i < N; i++) {
            double ax = diag * x[i] - (i > 0 ? x[i - 1] : 0) - (i + 1 < N ? x[i + 1] : 0);
            res = fmax(res, fabs(ax - b[i]));
        }
        CHECK_LE(res, 1e-12);
        /* the product with both triangles of the stored upper one */
        double y[N];
        cm_sparse_multiply(s, x, y);
        double pr = 0;
        for (int i = 0; i < N; i++) pr = fmax(pr, fabs(y[i] - b[i]));
        CHECK_LE(pr, 1e-12);
    }
    /* a stale factor (of diagonal 3.5) for new values (diagonal 3.3):
     * refinement converges (contraction |0.2| / (3.5 - 2) per step), one
     * solve alone does not reach 1e-10; a failed factorization leaves no
     * factor to solve with */
    {
        double *v = cm_sparse_values(s);
        for (int32_t j = 0, p = 0; j < N; j++) {
            if (j > 0) v[p++] = -1.0;
            v[p++] = 3.3;
        }
        double b[N], x[N], res[N], y[N];
        for (int i = 0; i < N; i++) b[i] = cos(0.7 * i);
        int ok = -1;
        CHECK_EQ_INT(cm_sparse_solve_refined(s, b, x, 1e-10, 0, res, &ok, &err), CM_OK);
        CHECK_EQ_INT(ok, 0);
        CHECK_EQ_INT(cm_sparse_solve_refined(s, b, x, 1e-10, 30, res, &ok, &err), CM_OK);
        CHECK_EQ_INT(ok, 1);
        cm_sparse_multiply(s, x, y);
        double r = 0;
        for (int i = 0; i < N; i++) r = fmax(r, fabs(y[i] - b[i]));
        CHECK_LE(r, 1e-10);
        CHECK_EQ_INT(cm_sparse_has_factor(s), 1);
    }
    /* not positive definite: diagonal 0.5 */
    double *v = cm_sparse_values(s);
    for (int32_t j = 0, p = 0; j < N; j++) {
        if (j > 0) v[p++] = -1.0;
        v[p++] = 0.5;
    }
    CHECK_EQ_INT(cm_sparse_factor(s, 0.0, &err), CM_ERR_NOT_CONVERGED);
    CHECK_EQ_INT(cm_sparse_has_factor(s), 0);
    double b0[N], x0[N];
    for (int i = 0; i < N; i++) b0[i] = 1.0;
    CHECK_EQ_INT(cm_sparse_solve(s, b0, x0, &err), CM_ERR_INTERNAL);
    cm_sparse_free(s);
}

static void test_aat(void)
{
    /* C is 3 x 5 with a fixed pattern; solve (C C' + beta I) y = b. */
    int32_t colptr[6] = {0, 2, 3, 5, 6, 8};
    int32_t rowidx[8] = {0, 1, 2, 0, 2, 1, 0, 2};
    double cv[8] = {1.0, 2.0, -1.0, 0.5, 3.0, 1.5, -2.0, 0.25};
    cm_sparse *s = NULL;
    cm_error err;
    CHECK_EQ_INT(cm_sparse_create(CM_SPARSE_AAT, 3, 5, colptr, rowidx, &s, &err), CM_OK);
    for (int i = 0; i < 8; i++) cm_sparse_values(s)[i] = cv[i];
    double beta = 0.1;
    CHECK_EQ_INT(cm_sparse_factor(s, beta, &err), CM_OK);
    double b[3] = {1, 2, 3}, y[3];
    CHECK_EQ_INT(cm_sparse_solve(s, b, y, &err), CM_OK);
    /* residual: C (C' y) + beta y - b */
    double cty[5] = {0};
    for (int j = 0; j < 5; j++)
        for (int p = colptr[j]; p < colptr[j + 1]; p++) cty[j] += cv[p] * y[rowidx[p]];
    double r[3] = {beta * y[0] - b[0], beta * y[1] - b[1], beta * y[2] - b[2]};
    for (int j = 0; j < 5; j++)
        for (int p = colptr[j]; p < colptr[j + 1]; p++) r[rowidx[p]] += cv[p] * cty[j];
    for (int i = 0; i < 3; i++) CHECK_LE(fabs(r[i]), 1e-12);
    CHECK(cm_sparse_factor_nnz(s) >= 3);
    cm_sparse_free(s);
}

int main(void)
{
    test_symmetric();
    test_aat();
    return cm_test_finish("sparse");
}
