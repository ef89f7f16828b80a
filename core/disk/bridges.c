/* bridges.c - finding and splitting the edges that straight boundary sides
 * make degenerate (see bridges.h for why they are degenerate).
 *
 * Finding: walk the single boundary loop of the faces left (the disk map
 * removes one vertex's faces first, paper 2.3.1), keep prefix sums along it
 * of the free vertices and of the prescribed turnings kappa, and test each
 * interior edge with both endpoints on the loop in O(1): each of the two
 * boundary paths between its endpoints must have a free vertex or a total
 * turning above the slack strictly inside. O(nf) in all.
 *
 * Splitting: cm_intrinsic_split_edge rewrites the two faces of the edge in
 * place and appends two, so a later edge held by one of those faces moves;
 * its halfedge is found again among the four faces (O(1) per edge moved,
 * O(n^2) index checks for n splits, which are few).
 */
#include "bridges.h"
#include "angles.h"
#include "circlemap_error.h"
#include "intrinsic.h"
#include <stdlib.h>
#include <string.h>

/* Sum of P over loop positions strictly between i and j going forward
 * (i != j), from the prefix array P[0..n]. */
static double between(const double *P, int32_t i, int32_t j, int32_t n)
{
    if (i < j) return P[j] - P[i + 1];
    return (P[n] - P[i + 1]) + P[j];
}

cm_status cm_bridges_find(const int32_t *tri, const int32_t *twin, int32_t nf, int32_t nv,
                          const uint8_t *vrow_kind, const double *vrow_target,
                          int32_t removed, double slack,
                          int32_t **out, int32_t *n_out, cm_error *err)
{
    *out = NULL;
    *n_out = 0;
    cm_status st = CM_OK;
    uint8_t *alive = malloc((size_t)nf + 1);
    int32_t *faces = calloc((size_t)nv + 1, sizeof *faces); /* faces left per vertex */
    int32_t *pos = malloc(((size_t)nv + 1) * sizeof *pos);  /* position on the loop, -1 */
    int32_t *loop = malloc(((size_t)nv + 1) * sizeof *loop);
    double *F = malloc(((size_t)nv + 2) * sizeof *F);      /* prefix count of free vertices */
    double *K = malloc(((size_t)nv + 2) * sizeof *K);      /* prefix sum of kappa */
    int32_t *list = NULL;
    if (!alive || !faces || !pos || !loop || !F || !K) goto nomem;
    for (int32_t f = 0; f < nf; f++) {
        const int32_t *t = tri + 3 * (size_t)f;
        alive[f] = t[0] != removed && t[1] != removed && t[2] != removed;
        if (alive[f])
            for (int i = 0; i < 3; i++) faces[t[i]]++;
    }
#define IS_BDY(h) (twin[h] < 0 || !alive[twin[h] / 3])
    int32_t h0 = -1, nb = 0;
    for (int32_t h = 0; h < 3 * nf; h++)
        if (alive[h / 3] && IS_BDY(h)) { if (h0 < 0) h0 = h; nb++; }
    if (h0 < 0) goto done; /* nothing left, or closed: nothing to split */
    for (int32_t v = 0; v < nv; v++) pos[v] = -1;
    int32_t n = 0;
    for (int32_t h = h0;;) {
        int32_t v = tri[h];
        if (n >= nb || pos[v] >= 0) {
            st = cm_fail(err, CM_ERR_INTERNAL, 0, v,
                         "bridges: boundary vertex %d is visited twice (not a single loop)", (int)v);
            goto done;
        }
        pos[v] = n;
        loop[n++] = v;
        /* next boundary halfedge: rotate around the head of h */
        int32_t g = cm_next(h), steps = 0;
        while (!IS_BDY(g)) {
            g = cm_next(twin[g]);
            if (++steps > 3 * nf) {
                st = cm_fail(err, CM_ERR_INTERNAL, 0, tri[g], "bridges: no boundary edge leaves vertex %d",
                             (int)tri[g]);
                goto done;
            }
        }
        h = g;
        if (h == h0) break;
    }
    if (n != nb) {
        st = cm_fail(err, CM_ERR_INTERNAL, 0, -1, "bridges: %d boundary edges but a loop of %d",
                     (int)nb, (int)n);
        goto done;
    }
    F[0] = K[0] = 0;
    for (int32_t i = 0; i < n; i++) {
        int32_t v = loop[i];
        int is_free = vrow_kind[v] == CM_VROW_AT_MOST;
        F[i + 1] = F[i] + is_free;
        K[i + 1] = K[i] + (is_free || vrow_kind[v] != CM_VROW_EQUAL ? 0 : M_PI - vrow_target[v]);
    }
    int32_t count = 0, cap = 0;
    for (int32_t h = 0; h < 3 * nf; h++) {
        if (!alive[h / 3] || IS_BDY(h) || twin[h] < h) continue;
        int32_t g = twin[h], a = tri[h], b = tri[cm_next(h)];
        int split = 0;
        if (pos[a] >= 0 && pos[b] >= 0) {
            int32_t i = pos[a], j = pos[b];
            for (int side = 0; side < 2 && !split; side++) {
                int32_t x = side ? j : i, y = side ? i : j;
                if (between(F, x, y, n) < 0.5 && between(K, x, y, n) <= slack) split = 1;
            }
        }
        /* both opposite corners forced: ears with prescribed angles */
        int32_t d = tri[cm_prev(h)], e = tri[cm_prev(g)];
        if (!split && faces[d] == 1 && faces[e] == 1 && vrow_kind[d] == CM_VROW_EQUAL &&
            vrow_kind[e] == CM_VROW_EQUAL && vrow_target[d] + vrow_target[e] >= M_PI - slack)
            split = 1;
        if (!split) continue;
        if (count == cap) {
            int32_t nc = cap ? 2 * cap : 16;
            int32_t *l = realloc(list, (size_t)nc * sizeof *l);
            if (!l) goto nomem;
            list = l;
            cap = nc;
        }
        list[count++] = h;
    }
#undef IS_BDY
    *out = list;
    *n_out = count;
    list = NULL;
    goto done;
nomem:
    st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory finding bridges (%d vertices)", (int)nv);
done:
    free(alive); free(faces); free(pos); free(loop); free(F); free(K); free(list);
    return st;
}

/* The halfedge a -> b among faces fs[0..nfs-1] of t, or -1. */
static int32_t find_in_faces(const cm_tri *t, const int32_t *fs, int nfs, int32_t a, int32_t b)
{
    for (int k = 0; k < nfs; k++) {
        if (fs[k] < 0) continue;
        for (int i = 0; i < 3; i++) {
            int32_t h = 3 * fs[k] + i;
            if (t->tri[h] == a && t->tri[cm_next(h)] == b) return h;
        }
    }
    return -1;
}

cm_status cm_bridges_split(cm_tri *t, int32_t *he, int32_t n, int32_t *src, cm_error *err)
{
    if (n <= 0) return CM_OK;
    int32_t *ea = malloc((size_t)n * sizeof *ea), *eb = malloc((size_t)n * sizeof *eb);
    if (!ea || !eb) {
        free(ea); free(eb);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory splitting %d edges", (int)n);
    }
    for (int32_t k = 0; k < n; k++) {
        ea[k] = t->tri[he[k]];
        eb[k] = t->tri[cm_next(he[k])];
    }
    cm_status st = CM_OK;
    for (int32_t k = 0; k < n && st == CM_OK; k++) {
        int32_t h = he[k], g = t->twin[h];
        int32_t fs[4] = {h / 3, g >= 0 ? g / 3 : -1, t->nf, g >= 0 ? t->nf + 1 : -1};
        int32_t v;
        if ((st = cm_intrinsic_split_edge(t, h, 0.5, &v, err)) != CM_OK) break;
        if (src) {
            src[fs[2]] = src[fs[0]];
            if (fs[3] >= 0) src[fs[3]] = src[fs[1]];
        }
        for (int32_t j = k + 1; j < n; j++) {
            int32_t f = he[j] / 3;
            if (f != fs[0] && f != fs[1]) continue;
            he[j] = find_in_faces(t, fs, 4, ea[j], eb[j]);
            if (he[j] < 0)
                st = cm_fail(err, CM_ERR_INTERNAL, 0, ea[j], "edge (%d, %d) lost by a split",
                             (int)ea[j], (int)eb[j]);
        }
    }
    free(ea);
    free(eb);
    return st;
}
