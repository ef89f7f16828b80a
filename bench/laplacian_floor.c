/* laplacian_floor.c - how far the one-chart pipeline is from the floor any
 * conformal flattening of this kind pays: one sparse Cholesky
 * factorization of the mesh's cotan Laplacian (BFF factors the interior
 * Laplacian once and then solves; so do LSCM-like methods).
 *
 *   laplacian_floor [--runs N] MESH.obj ...
 *
 * For each mesh, N times alternately (default 3): the floor - the cotan
 * Laplacian of the interior vertices (boundary vertices fixed; one vertex
 * of a closed mesh) built, analysed (AMD) and factored by CHOLMOD, the
 * library's cm_harmonic_create - and cm_parameterize with the natural
 * boundary (the mesh must be a disk), both in this process on the mesh read
 * once. Prints the medians, the ratio pipeline / floor, and the stage times
 * of the last pipeline run so that a reader sees which stage dominates.
 * Not a test: it asserts nothing. Exit 1 when a mesh cannot be read or
 * mapped, 2 on a usage error.
 */
#include "circlemap.h"
#include "harmonic.h"
#include "blas_select.h"
#include "runtime_env.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

typedef struct edge { int32_t a, b; } edge;

static int cmp_edge(const void *x, const void *y)
{
    const edge *p = x, *q = y;
    if (p->a != q->a) return p->a < q->a ? -1 : 1;
    return (p->b > q->b) - (p->b < q->b);
}

/* fixed[v] = 1 on every vertex of an edge used by one face (the boundary);
 * a closed mesh gets vertex tri[0] fixed. malloc'd; NULL on no memory. */
static uint8_t *boundary_fixed(const int32_t *tri, int32_t nf, int32_t nv)
{
    edge *e = malloc((size_t)3 * (size_t)nf * sizeof *e);
    uint8_t *fixed = calloc((size_t)nv, 1);
    if (!e || !fixed) {
        free(e);
        free(fixed);
        return NULL;
    }
    for (int32_t f = 0; f < nf; f++)
        for (int i = 0; i < 3; i++) {
            int32_t a = tri[3 * f + i], b = tri[3 * f + (i + 1) % 3];
            e[3 * f + i] = a < b ? (edge){a, b} : (edge){b, a};
        }
    size_t ne = (size_t)3 * (size_t)nf, any = 0;
    qsort(e, ne, sizeof *e, cmp_edge);
    for (size_t i = 0; i < ne;) {
        size_t j = i + 1;
        while (j < ne && e[j].a == e[i].a && e[j].b == e[i].b) j++;
        if (j - i == 1) {
            fixed[e[i].a] = fixed[e[i].b] = 1;
            any = 1;
        }
        i = j;
    }
    if (!any && nf > 0) fixed[tri[0]] = 1;
    free(e);
    return fixed;
}

int main(int argc, char **argv)
{
    cm_runtime_reexec(argv); /* the CLI's environment: see progs/runtime_env.h */
    cm_openmp_serialize();
    int runs = 3, first = 1, failed = 0;
    if (argc > 2 && !strcmp(argv[1], "--runs")) {
        runs = atoi(argv[2]);
        first = 3;
    }
    if (runs < 1 || runs > 99 || first >= argc) {
        fprintf(stderr, "usage: laplacian_floor [--runs N] MESH.obj ...\n");
        return 2;
    }
    printf("| mesh | faces | Laplacian factorization s | pipeline s | pipeline / floor | largest stage |\n"
           "|---|---:|---:|---:|---:|---|\n");
    for (int a = first; a < argc; a++) {
        cm_mesh *m = NULL;
        cm_error err;
        if (cm_obj_read_file(argv[a], NULL, &m, &err) != CM_OK) {
            fprintf(stderr, "laplacian_floor: %s: %s\n", argv[a], err.message);
            failed = 1;
            continue;
        }
        const int32_t nv = (int32_t)cm_mesh_vertex_count(m), nf = (int32_t)cm_mesh_triangle_count(m);
        const int32_t *tri = cm_mesh_triangles(m);
        uint8_t *fixed = boundary_fixed(tri, nf, nv);
        double *t_floor = malloc((size_t)runs * sizeof *t_floor), *t_pipe = malloc((size_t)runs * sizeof *t_pipe);
        double stage[CM_STAGE_COUNT] = {0};
        int ok = fixed && t_floor && t_pipe;
        for (int r = 0; ok && r < runs; r++) {
            cm_harmonic *h = NULL;
            double t0 = now();
            ok = cm_harmonic_create(cm_mesh_positions(m), nv, tri, nf, fixed, &h, &err) == CM_OK;
            t_floor[r] = now() - t0;
            cm_harmonic_free(h);
            cm_options o;
            memset(&o, 0, sizeof o);
            cm_result *res = NULL;
            t0 = now();
            if (ok && cm_parameterize(m, &o, &res, &err) != CM_OK) ok = 0;
            t_pipe[r] = now() - t0;
            if (ok)
                for (int s = 0; s < CM_STAGE_COUNT; s++) stage[s] = cm_result_stats(res)->time_stage[s];
            cm_result_free(res);
        }
        if (!ok) {
            fprintf(stderr, "laplacian_floor: %s: %s\n", argv[a], fixed ? err.message : "out of memory");
            failed = 1;
        } else {
            int big = 0;
            for (int s = 1; s < CM_STAGE_COUNT; s++)
                if (stage[s] > stage[big]) big = s;
            double fl = median(t_floor, runs), pp = median(t_pipe, runs);
            const char *name = strrchr(argv[a], '/');
            printf("| %s | %d | %.3f | %.3f | %.1f | %s %.3f s |\n", name ? name + 1 : argv[a], nf, fl, pp,
                   pp / fl, cm_stage_name((cm_stage)big), stage[big]);
            fflush(stdout);
        }
        free(fixed);
        free(t_floor);
        free(t_pipe);
        cm_mesh_free(m);
    }
    return failed;
}
