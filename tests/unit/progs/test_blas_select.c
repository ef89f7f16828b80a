/* test_blas_select.c - tests of progs/blas_select.c's OpenMP handling: the
 * program's GOMP_parallel is the one the global scope (and so CHOLMOD's
 * reference) resolves to; before cm_openmp_serialize it hands a region to
 * libgomp (a team of the size libgomp forms, body once per member); after
 * it, the body runs once on the calling thread as thread 0 of 1; and a
 * CHOLMOD factorization large enough to open regions (supernodes above
 * 1024 entries) still solves a 120 x 120 grid Laplacian to 1e-12. */
#include "blas_select.h"
#include "sparse.h"
#include "testlib.h"
#include <dlfcn.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

typedef struct region {
    atomic_int calls;
    atomic_int bad;   /* bodies that saw a team size other than expected */
    int expect;       /* expected team size, 0: whatever libgomp says */
} region;

static int (*num_threads)(void);
static int (*thread_num)(void);

static void body(void *arg)
{
    region *r = arg;
    atomic_fetch_add(&r->calls, 1);
    int n = num_threads(), t = thread_num();
    if ((r->expect && n != r->expect) || t < 0 || t >= n) atomic_fetch_add(&r->bad, 1);
}

#define G 120
#define N (G * G)

/* Upper triangle of the 5-point grid Laplacian + 0.01 I by columns. */
static void grid(int32_t *colptr, int32_t *rowidx, double *val)
{
    int32_t nz = 0;
    for (int32_t j = 0; j < N; j++) {
        colptr[j] = nz;
        if (j / G > 0) { rowidx[nz] = j - G; val[nz++] = -1.0; }
        if (j % G > 0) { rowidx[nz] = j - 1; val[nz++] = -1.0; }
        rowidx[nz] = j;
        val[nz++] = 4.01;
    }
    colptr[N] = nz;
}

int main(void)
{
    unsetenv("CM_BLAS_KEEP");
    unsetenv("OMP_NUM_THREADS");
    unsetenv("OMP_THREAD_LIMIT");
    unsetenv("OMP_MAX_ACTIVE_LEVELS");
    /* libgomp is loaded with CHOLMOD */
    num_threads = (int (*)(void))dlsym(RTLD_DEFAULT, "omp_get_num_threads");
    thread_num = (int (*)(void))dlsym(RTLD_DEFAULT, "omp_get_thread_num");
    CHECK(num_threads && thread_num); /* libgomp's, loaded with CHOLMOD */
    if (!num_threads || !thread_num) return cm_test_finish("blas_select");
    void *bound = dlsym(RTLD_DEFAULT, "GOMP_parallel");
    CHECK(bound == (void *)GOMP_parallel); /* what CHOLMOD's reference binds to */

    region before = {0, 0, 0};
    GOMP_parallel(body, &before, 2, 0);
    CHECK(atomic_load(&before.calls) >= 1); /* libgomp ran it */
    CHECK_EQ_INT(atomic_load(&before.bad), 0);

    cm_openmp_serialize();
    region after = {0, 0, 1};
    GOMP_parallel(body, &after, 4, 0);
    CHECK_EQ_INT(atomic_load(&after.calls), 1); /* one body, thread 0 of 1 */
    CHECK_EQ_INT(atomic_load(&after.bad), 0);

    static int32_t colptr[N + 1], rowidx[3 * N];
    static double val[3 * N], b[N], x[N], r[N];
    grid(colptr, rowidx, val);
    cm_sparse *sp = NULL;
    cm_error err;
    CHECK_EQ_INT(cm_sparse_create(CM_SPARSE_SYMMETRIC_UPPER, N, N, colptr, rowidx, &sp, &err), CM_OK);
    if (sp) {
        memcpy(cm_sparse_values(sp), val, (size_t)colptr[N] * sizeof *val);
        for (int32_t i = 0; i < N; i++) b[i] = sin(0.37 * i) + 0.5;
        cm_status st = cm_sparse_factor(sp, 0.0, &err);
        if (st == CM_OK) st = cm_sparse_solve(sp, b, x, &err);
        CHECK_EQ_INT(st, CM_OK);
        cm_sparse_multiply(sp, x, r);
        double worst = 0, bm = 0;
        for (int32_t i = 0; i < N; i++) {
            worst = fmax(worst, fabs(r[i] - b[i]));
            bm = fmax(bm, fabs(b[i]));
        }
        CHECK_LE(worst, 1e-12 * bm);
        CHECK_LE(1024.0, cm_sparse_factor_nnz(sp)); /* supernodes large enough to open regions */
    }
    cm_sparse_free(sp);
    return cm_test_finish("blas_select");
}
