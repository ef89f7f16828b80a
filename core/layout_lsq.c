/* layout_lsq.c - stage 3, second half: a global least-squares layout, used
 * when the traversal of layout.c does not reproduce every edge length to
 * CM_LAYOUT_LSQ_THRESHOLD (1e-9 relative).
 *
 * Why it is needed: the traversal places each vertex once, from the first
 * face that reaches it. Newton stops at a gradient of ~1e-11 .. 5e-10 (its
 * round-off floor), so the corner angles around a vertex sum to 2 pi only
 * to that accuracy, and the mismatch accumulates along the traversal tree:
 * on curved meshes of 20k-1M faces the edges that close a cycle of the
 * tree were measured 1e-8 .. 4e-8 off. The local data are consistent to
 * the floor; only the accumulation is wrong. A least-squares fit spreads it.
 *
 * The fit: every face f has a target triangle, its own edge vectors e_h
 * (lengths 2 r_f sin phi_h, angles phi_h of Eq. 6, up to a rotation), and
 * the planar positions u (complex) minimize
 *     E(u) = sum_f min_{z_f} sum_{h in f} | u_head(h) - u_tail(h) - z_f e_h |^2,
 * i.e. each output triangle as similar as possible to its target, with a
 * free rotation and scale z_f per face. Eliminating z_f gives per face the
 * Hermitian 3x3 form M_f = D'D - conj(q) q' / s with D the face's
 * edge-vertex incidence, q = D' conj(e), s = sum |e_h|^2; in real
 * coordinates (x_v, y_v) each vertex pair gets the block [[A, -B], [B, A]]
 * with A + iB = M_f. E is zero exactly at a consistent layout, so exact
 * data come back unchanged. Its null space (translation, and rotation and
 * scale of a consistent layout) is removed by pinning two vertices at their
 * traversal positions: the first vertex of face 0 and the vertex farthest
 * from it. The sum of the blocks is a symmetric positive definite matrix
 * of size 2 (nv - 2) on the vertex adjacency pattern: one CHOLMOD
 * analysis, factorization and solve (sparse.h).
 */
#include "layout.h"
#include "error.h"
#include "sparse.h"
#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Sorted, duplicate-free neighbour lists (plus the vertex itself) of every
 * vertex in a face: adj[adjptr[v] .. adjptr[v+1]). */
static cm_status vertex_adjacency(const cm_tri *t, int32_t **adjptr_out, int32_t **adj_out,
                                  cm_error *err)
{
    int32_t nv = t->nv, nf = t->nf;
    int32_t *ptr = calloc((size_t)nv + 1, sizeof *ptr);
    int32_t *adj = malloc((9 * (size_t)nf + 1) * sizeof *adj);
    if (!ptr || !adj) {
        free(ptr);
        free(adj);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (least-squares layout adjacency)");
    }
    /* every face vertex lists the face's 3 vertices (itself included) */
    for (int32_t h = 0; h < 3 * nf; h++) ptr[t->tri[h] + 1] += 3;
    for (int32_t v = 0; v < nv; v++) ptr[v + 1] += ptr[v];
    int32_t *fill = malloc(((size_t)nv + 1) * sizeof *fill);
    if (!fill) {
        free(ptr);
        free(adj);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (least-squares layout adjacency)");
    }
    memcpy(fill, ptr, (size_t)nv * sizeof *fill);
    for (int32_t f = 0; f < nf; f++)
        for (int i = 0; i < 3; i++) {
            int32_t v = t->tri[3 * f + i];
            for (int j = 0; j < 3; j++) adj[fill[v]++] = t->tri[3 * f + j];
        }
    /* sort (insertion sort: lists are short) and deduplicate in place */
    int32_t out = 0;
    for (int32_t v = 0; v < nv; v++) {
        int32_t b = ptr[v], e = ptr[v + 1], start = out;
        for (int32_t i = b + 1; i < e; i++) {
            int32_t x = adj[i], j = i - 1;
            while (j >= b && adj[j] > x) { adj[j + 1] = adj[j]; j--; }
            adj[j + 1] = x;
        }
        for (int32_t i = b; i < e; i++)
            if (out == start || adj[out - 1] != adj[i]) adj[out++] = adj[i];
        ptr[v] = start;
    }
    ptr[nv] = out;
    free(fill);
    *adjptr_out = ptr;
    *adj_out = adj;
    return CM_OK;
}

/* Index of row r in the sorted rows of column c, or -1. */
static int64_t find_entry(const int32_t *colptr, const int32_t *rowidx, int32_t c, int32_t r)
{
    int32_t lo = colptr[c], hi = colptr[c + 1] - 1;
    while (lo <= hi) {
        int32_t mid = lo + (hi - lo) / 2;
        if (rowidx[mid] == r) return mid;
        if (rowidx[mid] < r) lo = mid + 1;
        else hi = mid - 1;
    }
    return -1;
}

cm_status cm_layout_least_squares(const cm_tri *t, const double *phi, const double *len,
                                  double *uv, cm_error *err)
{
    int32_t nv = t->nv, nf = t->nf;
    if (nf == 0) return CM_OK;
    cm_status st = CM_OK;
    int32_t *adjptr = NULL, *adj = NULL, *idx = NULL, *colptr = NULL, *rowidx = NULL;
    double *rhs = NULL, *sol = NULL;
    cm_sparse *sp = NULL;
    if ((st = vertex_adjacency(t, &adjptr, &adj, err)) != CM_OK) return st;

    /* pins: the first vertex of face 0 and the vertex farthest from it */
    int32_t p0 = t->tri[0], p1 = -1;
    double far = -1;
    for (int32_t v = 0; v < nv; v++) {
        if (adjptr[v + 1] == adjptr[v] || v == p0) continue;
        double d = hypot(uv[2 * v] - uv[2 * p0], uv[2 * v + 1] - uv[2 * p0 + 1]);
        if (d > far) { far = d; p1 = v; }
    }
    if (p1 < 0) goto done; /* a single vertex in faces: nothing to fit */

    idx = malloc((size_t)nv * sizeof *idx);
    if (!idx) goto nomem;
    int32_t n = 0;
    for (int32_t v = 0; v < nv; v++)
        idx[v] = (adjptr[v + 1] > adjptr[v] && v != p0 && v != p1) ? n++ : -1;
    if (n == 0) goto done;

    /* upper-triangle pattern: column 2j (x_j) holds rows 2i, 2i+1 of every
     * free neighbour i < j and 2j; column 2j+1 also 2j+1 */
    int32_t N = 2 * n;
    colptr = malloc(((size_t)N + 1) * sizeof *colptr);
    if (!colptr) goto nomem;
    colptr[0] = 0;
    for (int32_t v = 0; v < nv; v++) {
        int32_t j = idx[v];
        if (j < 0) continue;
        int32_t lower = 0;
        for (int32_t k = adjptr[v]; k < adjptr[v + 1]; k++)
            if (idx[adj[k]] >= 0 && idx[adj[k]] < j) lower++;
        colptr[2 * j + 1] = 2 * lower + 1;
        colptr[2 * j + 2] = 2 * lower + 2;
    }
    for (int32_t c = 0; c < N; c++) colptr[c + 1] += colptr[c];
    rowidx = malloc(((size_t)colptr[N] + 1) * sizeof *rowidx);
    if (!rowidx) goto nomem;
    for (int32_t v = 0; v < nv; v++) {
        int32_t j = idx[v];
        if (j < 0) continue;
        /* adjacency is sorted by vertex, not by free index: collect, sort */
        int32_t c0 = colptr[2 * j], c1 = colptr[2 * j + 1], m = 0;
        for (int32_t k = adjptr[v]; k < adjptr[v + 1]; k++) {
            int32_t i = idx[adj[k]];
            if (i >= 0 && i < j) rowidx[c0 + m++] = i;
        }
        for (int32_t a = 1; a < m; a++) {
            int32_t x = rowidx[c0 + a], b = a - 1;
            while (b >= 0 && rowidx[c0 + b] > x) { rowidx[c0 + b + 1] = rowidx[c0 + b]; b--; }
            rowidx[c0 + b + 1] = x;
        }
        for (int32_t a = m - 1; a >= 0; a--) {
            int32_t i = rowidx[c0 + a];
            rowidx[c0 + 2 * a] = 2 * i;
            rowidx[c0 + 2 * a + 1] = 2 * i + 1;
            rowidx[c1 + 2 * a] = 2 * i;
            rowidx[c1 + 2 * a + 1] = 2 * i + 1;
        }
        rowidx[c0 + 2 * m] = 2 * j;
        rowidx[c1 + 2 * m] = 2 * j;
        rowidx[c1 + 2 * m + 1] = 2 * j + 1;
    }
    if ((st = cm_sparse_create(CM_SPARSE_SYMMETRIC_UPPER, N, N, colptr, rowidx, &sp, err)) != CM_OK)
        goto done;
    double *val = cm_sparse_values(sp);
    memset(val, 0, (size_t)colptr[N] * sizeof *val);
    rhs = calloc((size_t)N, sizeof *rhs);
    sol = malloc((size_t)N * sizeof *sol);
    if (!rhs || !sol) goto nomem;

    for (int32_t f = 0; f < nf; f++) {
        const int32_t *v = t->tri + 3 * f;
        const double *ph = phi + 3 * f, *ln = len + 3 * f;
        /* target: v0 at 0, v1 at len[h0], v2 at len[h2] e^{i phi[h1]} (the
         * angle at v0 is opposite h1 = v1 -> v2) */
        double complex P[3] = {0.0, ln[0], ln[2] * cexp(I * ph[1])};
        double complex e[3] = {P[1] - P[0], P[2] - P[1], P[0] - P[2]};
        double s = 0;
        for (int h = 0; h < 3; h++) s += creal(e[h] * conj(e[h]));
        /* q_v = sum_h D_hv conj(e_h): halfedge h runs v_h -> v_{h+1} */
        double complex q[3];
        for (int a = 0; a < 3; a++) q[a] = conj(e[(a + 2) % 3]) - conj(e[a]);
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) {
                double complex m = (a == b ? 2.0 : -1.0) - conj(q[a]) * q[b] / s;
                double A = creal(m), B = cimag(m);
                int32_t ia = idx[v[a]], ib = idx[v[b]];
                if (ia < 0) continue; /* pinned rows are not unknowns */
                if (ib < 0) {
                    /* known u_b moves to the right-hand side: rhs -= K_ab u_b */
                    double xb = uv[2 * v[b]], yb = uv[2 * v[b] + 1];
                    rhs[2 * ia] -= A * xb - B * yb;
                    rhs[2 * ia + 1] -= B * xb + A * yb;
                    continue;
                }
                if (ia > ib) continue; /* upper triangle: (row block a) <= (column block b) */
                /* block rows (2ia, 2ia+1) x columns (2ib, 2ib+1): [[A, -B], [B, A]] */
                int64_t k;
                if ((k = find_entry(colptr, rowidx, 2 * ib, 2 * ia)) >= 0) val[k] += A;
                if (ia != ib && (k = find_entry(colptr, rowidx, 2 * ib, 2 * ia + 1)) >= 0) val[k] += B;
                if ((k = find_entry(colptr, rowidx, 2 * ib + 1, 2 * ia)) >= 0) val[k] += -B;
                if ((k = find_entry(colptr, rowidx, 2 * ib + 1, 2 * ia + 1)) >= 0) val[k] += A;
            }
        }
    }
    if ((st = cm_sparse_factor(sp, 0.0, err)) != CM_OK) goto done;
    if ((st = cm_sparse_solve(sp, rhs, sol, err)) != CM_OK) goto done;
    for (int32_t v = 0; v < nv; v++) {
        int32_t j = idx[v];
        if (j < 0) continue;
        if (!isfinite(sol[2 * j]) || !isfinite(sol[2 * j + 1])) {
            st = cm_fail(err, CM_ERR_INTERNAL, 0, v, "least-squares layout: vertex %d not finite", (int)v);
            goto done;
        }
    }
    for (int32_t v = 0; v < nv; v++) {
        int32_t j = idx[v];
        if (j < 0) continue;
        uv[2 * v] = sol[2 * j];
        uv[2 * v + 1] = sol[2 * j + 1];
    }
    goto done;
nomem:
    st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (least-squares layout, %d vertices)", (int)nv);
done:
    cm_sparse_free(sp);
    free(adjptr); free(adj); free(idx); free(colptr); free(rowidx); free(rhs); free(sol);
    return st;
}
