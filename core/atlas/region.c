/* region.c - regions: parts of the input mesh as standalone meshes that
 * remember their input vertices and faces (see region.h), their topology,
 * and the halving that the chart loop uses when a part is not yet a chart.
 *
 * The halving works on the dual graph (faces joined across their interior
 * edges, weighted by the distance of the centroids): two far-apart faces A
 * and B are found by a double sweep (the farthest face from face 0, then
 * the farthest from that), then every face gets d_A - d_B, and the faces
 * below the area-weighted median of it form one half. A level set of
 * d_A - d_B runs across the region's longest extent, about where its
 * "waist" is, and the median makes the halves equal in area, so that a
 * chart splits in O(log) halvings. The cut follows mesh edges.
 */
#include "region.h"
#include "circlemap_error.h"
#include "half_edges.h"
#include "tri.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

void cm_region_free(cm_region *r)
{
    if (!r) return;
    free(r->pos);
    free(r->tri);
    free(r->vsrc);
    free(r->fsrc);
    free(r);
}

cm_region *cm_region_create(int32_t nv, int32_t nf)
{
    cm_region *r = calloc(1, sizeof *r);
    if (!r) return NULL;
    r->nv = nv;
    r->nf = nf;
    r->pos = malloc(((size_t)nv * 3 + 1) * sizeof *r->pos);
    r->tri = malloc(((size_t)nf * 3 + 1) * sizeof *r->tri);
    r->vsrc = malloc(((size_t)nv + 1) * sizeof *r->vsrc);
    r->fsrc = malloc(((size_t)nf + 1) * sizeof *r->fsrc);
    if (!r->pos || !r->tri || !r->vsrc || !r->fsrc) {
        cm_region_free(r);
        return NULL;
    }
    return r;
}

/* Regions from pieces built over (pos, tri): vertex k of a piece is pos's
 * vertex piece.vert[k], whose input vertex is vmap[it] (NULL: itself);
 * face k is tri's face piece.face[k], input face fmap[it] (NULL: itself). */
static cm_status regions_from_pieces(const cm_pieces *P, const double *pos,
                                     const int32_t *vmap, const int32_t *fmap,
                                     int32_t piece, int32_t splits,
                                     cm_region **regs, cm_error *err)
{
    for (int32_t i = 0; i < P->count; i++) {
        const cm_piece *p = &P->piece[i];
        cm_region *r = cm_region_create(p->nv, p->nf);
        if (!r) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
        for (int32_t v = 0; v < p->nv; v++) {
            int32_t s = p->vert[v];
            memcpy(r->pos + 3 * (size_t)v, pos + 3 * (size_t)s, 3 * sizeof *pos);
            r->vsrc[v] = vmap ? vmap[s] : s;
        }
        memcpy(r->tri, p->tri, 3 * (size_t)p->nf * sizeof *r->tri);
        for (int32_t f = 0; f < p->nf; f++) r->fsrc[f] = fmap ? fmap[p->face[f]] : p->face[f];
        r->piece = piece < 0 ? i : piece;
        r->splits = splits;
        regs[i] = r;
    }
    return CM_OK;
}

cm_status cm_regions_from_mesh(const double *pos, int32_t nv, const int32_t *tri, int32_t nf,
                               cm_region ***out, int32_t *n_out, cm_pieces **pieces_out,
                               cm_error *err)
{
    *out = NULL;
    *n_out = 0;
    *pieces_out = NULL;
    cm_pieces *P = NULL;
    cm_status s = cm_pieces_build(pos, nv, tri, nf, &P, err);
    if (s != CM_OK) return s;
    cm_region **regs = calloc((size_t)P->count + 1, sizeof *regs);
    if (!regs) {
        cm_pieces_free(P);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    }
    s = regions_from_pieces(P, pos, NULL, NULL, -1, 0, regs, err);
    if (s != CM_OK) {
        for (int32_t i = 0; i < P->count; i++) cm_region_free(regs[i]);
        free(regs);
        cm_pieces_free(P);
        return s;
    }
    *out = regs;
    *n_out = P->count;
    *pieces_out = P;
    return CM_OK;
}

cm_status cm_region_subsets(const cm_region *r, const uint8_t *side,
                            cm_region ***out, int32_t *n_out, cm_error *err)
{
    *out = NULL;
    *n_out = 0;
    int32_t *sub = malloc(((size_t)r->nf * 3 + 1) * sizeof *sub);
    int32_t *fmap = malloc(((size_t)r->nf + 1) * sizeof *fmap);
    cm_region **regs = NULL;
    int32_t n = 0;
    cm_status s = CM_OK;
    if (!sub || !fmap) { s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory"); goto done; }
    for (int which = 0; which < 2; which++) {
        int32_t m = 0;
        for (int32_t f = 0; f < r->nf; f++) {
            if (side[f] != which) continue;
            memcpy(sub + 3 * (size_t)m, r->tri + 3 * (size_t)f, 3 * sizeof *sub);
            fmap[m++] = r->fsrc[f];
        }
        if (m == 0) continue;
        cm_pieces *P = NULL;
        s = cm_pieces_build(r->pos, r->nv, sub, m, &P, err);
        if (s != CM_OK) goto done;
        cm_region **grown = realloc(regs, ((size_t)n + (size_t)P->count + 1) * sizeof *regs);
        if (!grown) {
            cm_pieces_free(P);
            s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
            goto done;
        }
        regs = grown;
        memset(regs + n, 0, ((size_t)P->count + 1) * sizeof *regs);
        s = regions_from_pieces(P, r->pos, r->vsrc, fmap, r->piece, r->splits + 1, regs + n, err);
        for (int32_t i = 0; i < P->count; i++)
            if (regs[n + i]) regs[n + i]->strict = r->strict;
        n += P->count;
        cm_pieces_free(P);
        if (s != CM_OK) goto done;
    }
done:
    free(sub);
    free(fmap);
    if (s != CM_OK) {
        for (int32_t i = 0; regs && i < n; i++) cm_region_free(regs[i]);
        free(regs);
        return s;
    }
    *out = regs;
    *n_out = n;
    return CM_OK;
}

/* ---- topology ------------------------------------------------------------ */

/* twin[h] of every half-edge of r (-1 on the boundary); the number of
 * undirected edges, -1 on allocation failure. */
static int64_t build_twins(const cm_region *r, int32_t *twin)
{
    return cm_half_edge_twins(r->tri, r->nf, r->nv, twin);
}

void cm_region_topology(const cm_region *r, int32_t *loops, int32_t *euler)
{
    *loops = -1;
    *euler = 0;
    size_t nh = 3 * (size_t)r->nf;
    int32_t *twin = malloc((nh + 1) * sizeof *twin);
    int32_t *out_he = malloc(((size_t)r->nv + 1) * sizeof *out_he);
    uint8_t *used = calloc((size_t)r->nv + 1, 1);
    if (!twin || !out_he || !used) goto done;
    int64_t edges = build_twins(r, twin);
    if (edges < 0) goto done;
    int32_t referenced = 0;
    for (int32_t v = 0; v < r->nv; v++) out_he[v] = -1;
    for (size_t h = 0; h < nh; h++) {
        if (!used[r->tri[h]]) { used[r->tri[h]] = 1; referenced++; }
        if (twin[h] < 0) out_he[r->tri[h]] = (int32_t)h;
    }
    *euler = (int32_t)(referenced - edges + r->nf);
    /* Boundary loops: follow boundary half-edges head to tail. */
    memset(used, 0, (size_t)r->nv);
    int32_t count = 0;
    for (size_t h = 0; h < nh; h++) {
        if (twin[h] >= 0 || used[r->tri[h]]) continue;
        count++;
        int32_t v = r->tri[h];
        while (!used[v] && out_he[v] >= 0) {
            used[v] = 1;
            int32_t g = out_he[v];
            v = r->tri[g % 3 == 2 ? g - 2 : g + 1];
        }
    }
    *loops = count;
done:
    free(twin);
    free(out_he);
    free(used);
}

double cm_region_area(const cm_region *r)
{
    double total = 0;
    for (int32_t f = 0; f < r->nf; f++)
        total += cm_triangle_area3(r->pos + 3 * (size_t)r->tri[3 * f], r->pos + 3 * (size_t)r->tri[3 * f + 1],
                                   r->pos + 3 * (size_t)r->tri[3 * f + 2]);
    return total;
}

/* ---- halving ------------------------------------------------------------- */

/* A binary min-heap of (distance, face) for Dijkstra; lazy deletion. */
typedef struct heap_item { double d; int32_t f; } heap_item;
typedef struct heap { heap_item *a; size_t n, cap; } heap;

static int heap_push(heap *h, double d, int32_t f)
{
    if (h->n == h->cap) {
        size_t cap = h->cap ? 2 * h->cap : 1024;
        heap_item *a = realloc(h->a, cap * sizeof *a);
        if (!a) return -1;
        h->a = a;
        h->cap = cap;
    }
    size_t i = h->n++;
    while (i > 0) {
        size_t p = (i - 1) / 2;
        if (h->a[p].d < d || (h->a[p].d == d && h->a[p].f <= f)) break;
        h->a[i] = h->a[p];
        i = p;
    }
    h->a[i].d = d;
    h->a[i].f = f;
    return 0;
}

static heap_item heap_pop(heap *h)
{
    heap_item top = h->a[0], last = h->a[--h->n];
    size_t i = 0;
    for (;;) {
        size_t c = 2 * i + 1;
        if (c >= h->n) break;
        if (c + 1 < h->n && (h->a[c + 1].d < h->a[c].d ||
                             (h->a[c + 1].d == h->a[c].d && h->a[c + 1].f < h->a[c].f))) c++;
        if (last.d < h->a[c].d || (last.d == h->a[c].d && last.f <= h->a[c].f)) break;
        h->a[i] = h->a[c];
        i = c;
    }
    h->a[i] = last;
    return top;
}

/* Dijkstra over the dual graph from face src; dist[] gets the distances
 * (INFINITY where unreachable). Returns the farthest reached face, -1 on
 * allocation failure. */
static int32_t dual_dijkstra(const cm_region *r, const int32_t *twin, const double *centroid,
                             int32_t src, double *dist)
{
    heap h = {0};
    for (int32_t f = 0; f < r->nf; f++) dist[f] = INFINITY;
    dist[src] = 0;
    if (heap_push(&h, 0, src)) return -1;
    int32_t far = src;
    while (h.n) {
        heap_item it = heap_pop(&h);
        if (it.d > dist[it.f]) continue;
        if (it.d > dist[far] || (it.d == dist[far] && it.f < far)) far = it.f;
        for (int i = 0; i < 3; i++) {
            int32_t t = twin[3 * it.f + i];
            if (t < 0) continue;
            int32_t g = t / 3;
            const double *a = centroid + 3 * (size_t)it.f, *b = centroid + 3 * (size_t)g;
            double d = it.d + sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                                   (a[2] - b[2]) * (a[2] - b[2]));
            if (d < dist[g]) {
                dist[g] = d;
                if (heap_push(&h, d, g)) { free(h.a); return -1; }
            }
        }
    }
    free(h.a);
    return far;
}

typedef struct keyed { double key; double w; int32_t f; } keyed;

static int keyed_cmp(const void *a, const void *b)
{
    const keyed *x = a, *y = b;
    if (x->key != y->key) return x->key < y->key ? -1 : 1;
    return x->f < y->f ? -1 : x->f > y->f;
}

cm_status cm_region_bisect(const cm_region *r, uint8_t *side, cm_error *err)
{
    if (r->nf < 2) return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "cannot halve a region of %d face(s)", r->nf);
    size_t nf = (size_t)r->nf;
    int32_t *twin = malloc((3 * nf + 1) * sizeof *twin);
    double *centroid = malloc((3 * nf + 1) * sizeof *centroid);
    double *da = malloc((nf + 1) * sizeof *da), *db = malloc((nf + 1) * sizeof *db);
    keyed *k = malloc((nf + 1) * sizeof *k);
    cm_status s = CM_OK;
    if (!twin || !centroid || !da || !db || !k || build_twins(r, twin) < 0) {
        s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
        goto done;
    }
    for (size_t f = 0; f < nf; f++)
        for (int j = 0; j < 3; j++)
            centroid[3 * f + j] = (r->pos[3 * (size_t)r->tri[3 * f] + j] + r->pos[3 * (size_t)r->tri[3 * f + 1] + j] +
                                   r->pos[3 * (size_t)r->tri[3 * f + 2] + j]) / 3;
    int32_t a = dual_dijkstra(r, twin, centroid, 0, da);
    int32_t b = a >= 0 ? dual_dijkstra(r, twin, centroid, a, da) : -1;
    if (a < 0 || b < 0 || dual_dijkstra(r, twin, centroid, b, db) < 0) {
        s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
        goto done;
    }
    double total = 0;
    for (size_t f = 0; f < nf; f++) {
        /* Faces the sweep did not reach (a region is edge-connected, so
         * none, but be safe) go with A's side. */
        double ka = isfinite(da[f]) ? da[f] : 0, kb = isfinite(db[f]) ? db[f] : 0;
        k[f].key = ka - kb;
        k[f].w = cm_triangle_area3(r->pos + 3 * (size_t)r->tri[3 * f], r->pos + 3 * (size_t)r->tri[3 * f + 1],
                                   r->pos + 3 * (size_t)r->tri[3 * f + 2]) + 1e-300;
        k[f].f = (int32_t)f;
        total += k[f].w;
    }
    qsort(k, nf, sizeof *k, keyed_cmp);
    /* The first faces in key order up to half the area: side 0 (A's end,
     * where d_A - d_B is most negative); at least one face on each side. */
    double acc = 0;
    size_t cut = 0;
    while (cut < nf - 1 && acc + k[cut].w <= 0.5 * total) acc += k[cut++].w;
    if (cut == 0) cut = 1;
    for (size_t i = 0; i < nf; i++) side[k[i].f] = i < cut ? 0 : 1;
    /* Smooth the cut: a face with two or three neighbours on the other
     * side is a tooth (a boundary vertex with one face, an ear, once cut),
     * which the natural map must crowd; give it to the other side. A few
     * passes, and never empty a side. */
    for (int pass = 0; pass < 4; pass++) {
        size_t moved = 0, count[2] = {0, 0};
        for (size_t f = 0; f < nf; f++) count[side[f]]++;
        for (size_t f = 0; f < nf; f++) {
            int other = 0;
            for (int i = 0; i < 3; i++) {
                int32_t t = twin[3 * f + i];
                if (t >= 0 && side[t / 3] != side[f]) other++;
            }
            if (other >= 2 && count[side[f]] > 1) {
                count[side[f]]--;
                side[f] ^= 1;
                count[side[f]]++;
                moved++;
            }
        }
        if (!moved) break;
    }
done:
    free(twin);
    free(centroid);
    free(da);
    free(db);
    free(k);
    return s;
}
