/* cut_graph.c - cutting a surface of any genus and any number of holes into
 * one topological disk along a short cut graph placed where seams cost least.
 *
 * Tree-cotree (Eppstein 2003), with the weights of Erickson and Whittlesey's
 * greedy system of loops (2005): edges weigh their 3D length times the mean
 * visibility cost of their ends. T is a shortest-path tree from one root
 * (closed surface) or a shortest-path forest grown from every boundary
 * vertex at once, so that the boundary loops act as one root that is cut
 * already. Every other interior edge (u, v) closes a loop or a
 * boundary-to-boundary path of length d(u) + w(u, v) + d(v); C is a
 * maximum spanning tree of the dual graph under that length (boundary
 * edges have no dual edge), so that the edges left over, which span the
 * (relative) first homology, are the shortest such basis (the greedy picks
 * a minimum basis of a matroid). Counting on the surface with its boundary
 * vertices contracted to one vertex gives E - (V - Vb) - (F - 1) - Eb =
 * 1 - chi = 2g + b - 1 leftovers (2g when closed): 2g open handles and
 * b - 1 join boundary loops not yet joined, told apart by a union-find of
 * the loops their two tree paths end on. The cut is the union of their
 * tree paths and of the tree paths from the terminals, pruned of dangling
 * branches (a vertex of cut degree 1 that is neither a terminal nor on the
 * boundary): on a closed surface that removes the shared stem of two loops
 * down to the root. With boundary, a hole-joining path is then already the
 * shortest path between the two loops that crosses their Voronoi border
 * once, so no separate shortening pass is made.
 *
 * Applying the cut duplicates each vertex once per wedge: the corners at a
 * vertex are joined across every uncut interior edge by a union-find whose
 * root is its lowest corner, which numbers the copies deterministically.
 * The cut mesh is then checked like an input (manifold, one component) and
 * must have one boundary loop and Euler characteristic 1.
 *
 * Costs: O(n log n) time (the edge sort, Dijkstra's heap, the cotree's
 * sort) and O(n) workspace; 100K faces take about 0.05 s.
 */
#include "cut_graph.h"
#include "circlemap_error.h"
#include "tri.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void cm_cut_result_free(cm_cut_result *r)
{
    if (!r) return;
    free(r->vert_src);
    free(r->tri);
    free(r->cut_edges);
    free(r);
}

/* ---- union-find ---------------------------------------------------------- */

static int32_t uf_find(int32_t *p, int32_t x)
{
    while (p[x] != x) {
        p[x] = p[p[x]];
        x = p[x];
    }
    return x;
}

/* The larger root goes under the smaller, so that a class's root is its
 * lowest member (used to number vertex copies). Returns 1 if a and b were
 * in different classes. */
static int uf_union(int32_t *p, int32_t a, int32_t b)
{
    a = uf_find(p, a);
    b = uf_find(p, b);
    if (a == b) return 0;
    if (a < b) p[b] = a;
    else p[a] = b;
    return 1;
}

static void uf_init(int32_t *p, int32_t n)
{
    for (int32_t i = 0; i < n; i++) p[i] = i;
}

/* ---- connectivity -------------------------------------------------------- */

/* Halfedge h = 3f + i runs from tri[h] to tri[cm_next(h)]. Edges are
 * numbered by (smaller endpoint, larger endpoint). */
typedef struct conn {
    int32_t nv, nf, nh, ne;
    const int32_t *tri;
    int32_t *twin;    /* nh: opposite halfedge, -1 on the boundary */
    int32_t *he_edge; /* nh: edge of each halfedge */
    int32_t *edge_he; /* ne: lowest halfedge of each edge */
    int32_t *vstart;  /* nv + 1: the edges at v are vedge[vstart[v] .. vstart[v + 1]) */
    int32_t *vedge;   /* 2 * ne */
} conn;

static void conn_free(conn *c)
{
    free(c->twin);
    free(c->he_edge);
    free(c->edge_he);
    free(c->vstart);
    free(c->vedge);
    memset(c, 0, sizeof *c);
}

static int32_t edge_a(const conn *c, int32_t e) { return c->tri[c->edge_he[e]]; }
static int32_t edge_b(const conn *c, int32_t e) { return c->tri[cm_next(c->edge_he[e])]; }
static int32_t edge_other(const conn *c, int32_t e, int32_t v)
{
    int32_t a = edge_a(c, e);
    return a == v ? edge_b(c, e) : a;
}

typedef struct { int32_t hi, h; } he_key;

static int he_key_cmp(const void *pa, const void *pb)
{
    const he_key *a = pa, *b = pb;
    if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
    return (a->h > b->h) - (a->h < b->h);
}

static void sort_bucket(he_key *k, int32_t n)
{
    if (n > 16) {
        qsort(k, (size_t)n, sizeof *k, he_key_cmp);
        return;
    }
    for (int32_t i = 1; i < n; i++) {
        he_key x = k[i];
        int32_t j = i - 1;
        while (j >= 0 && he_key_cmp(&k[j], &x) > 0) {
            k[j + 1] = k[j];
            j--;
        }
        k[j + 1] = x;
    }
}

/* Match halfedges into edges (bucketed by smaller endpoint, each bucket
 * sorted by the larger) and build the vertex-edge lists. Refuses a repeated
 * vertex in a face, an edge of more than two faces, and two faces that run
 * an edge the same way; the index is the face of the lowest such run (for
 * orientation the later face of the pair, the one that looks flipped). */
static cm_status conn_build(const int32_t *tri, int32_t nv, int32_t nf, conn *c, cm_error *err)
{
    memset(c, 0, sizeof *c);
    c->nv = nv;
    c->nf = nf;
    c->nh = 3 * nf;
    c->tri = tri;
    int32_t nh = c->nh;
    for (int32_t f = 0; f < nf; f++) {
        const int32_t *t = tri + 3 * (size_t)f;
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
            return cm_fail(err, CM_ERR_DEGENERATE_FACE, 0, f,
                           "face %d repeats a vertex (vertices %d, %d, %d)", f, t[0], t[1], t[2]);
    }
    int32_t *start = calloc((size_t)nv + 1, sizeof *start);
    he_key *key = malloc((size_t)nh * sizeof *key);
    c->twin = malloc((size_t)nh * sizeof *c->twin);
    c->he_edge = malloc((size_t)nh * sizeof *c->he_edge);
    c->edge_he = malloc((size_t)nh * sizeof *c->edge_he);
    c->vstart = calloc((size_t)nv + 1, sizeof *c->vstart);
    if (!start || !key || !c->twin || !c->he_edge || !c->edge_he || !c->vstart) {
        free(start);
        free(key);
        conn_free(c);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory matching %d halfedges", nh);
    }
    for (int32_t h = 0; h < nh; h++) {
        int32_t a = tri[h], b = tri[cm_next(h)];
        start[(a < b ? a : b) + 1]++;
    }
    for (int32_t v = 0; v < nv; v++) start[v + 1] += start[v];
    for (int32_t h = 0; h < nh; h++) {
        int32_t a = tri[h], b = tri[cm_next(h)];
        he_key x = {a < b ? b : a, h};
        key[start[a < b ? a : b]++] = x;
    }
    for (int32_t v = nv; v > 0; v--) start[v] = start[v - 1];
    start[0] = 0;

    int64_t n_nm = 0, n_or = 0;
    int32_t nm_h = -1, nm_lo = 0, nm_hi = 0, nm_n = 0, or_h0 = -1, or_h1 = -1;
    int32_t ne = 0;
    for (int32_t v = 0; v < nv; v++) {
        int32_t b0 = start[v], b1 = start[v + 1];
        sort_bucket(key + b0, b1 - b0);
        for (int32_t i = b0; i < b1;) {
            int32_t j = i + 1;
            while (j < b1 && key[j].hi == key[i].hi) j++;
            int32_t n = j - i, h0 = key[i].h;
            for (int32_t k = i; k < j; k++) {
                c->he_edge[key[k].h] = ne;
                c->twin[key[k].h] = -1;
            }
            c->edge_he[ne++] = h0;
            if (n == 2) {
                int32_t h1 = key[i + 1].h;
                c->twin[h0] = h1;
                c->twin[h1] = h0;
                if (tri[h0] == tri[h1] && (n_or++ == 0 || h0 < or_h0)) {
                    or_h0 = h0;
                    or_h1 = h1;
                }
            } else if (n > 2 && (n_nm++ == 0 || h0 < nm_h)) {
                nm_h = h0;
                nm_lo = v;
                nm_hi = key[i].hi;
                nm_n = n;
            }
            i = j;
        }
    }
    free(start);
    free(key);
    c->ne = ne;
    if (n_nm) {
        conn_free(c);
        return cm_fail(err, CM_ERR_NONMANIFOLD_EDGE, 0, nm_h / 3,
                       "%lld non-manifold edge%s; first: edge (%d, %d) is shared by %d faces, "
                       "the first of them face %d",
                       (long long)n_nm, n_nm == 1 ? "" : "s", nm_lo, nm_hi, nm_n, nm_h / 3);
    }
    if (n_or) {
        conn_free(c);
        return cm_fail(err, CM_ERR_ORIENTATION, 0, or_h1 / 3,
                       "%lld edge%s used twice in the same direction (inconsistent orientation); "
                       "first: %d->%d in face %d and face %d (one of them is flipped)",
                       (long long)n_or, n_or == 1 ? "" : "s", tri[or_h0], tri[cm_next(or_h0)],
                       or_h0 / 3, or_h1 / 3);
    }
    c->vedge = malloc((size_t)(2 * (size_t)ne + 1) * sizeof *c->vedge);
    int32_t *cursor = malloc(((size_t)nv + 1) * sizeof *cursor);
    if (!c->vedge || !cursor) {
        free(cursor);
        conn_free(c);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory listing the edges at %d vertices", nv);
    }
    for (int32_t e = 0; e < ne; e++) {
        c->vstart[edge_a(c, e) + 1]++;
        c->vstart[edge_b(c, e) + 1]++;
    }
    for (int32_t v = 0; v < nv; v++) c->vstart[v + 1] += c->vstart[v];
    memcpy(cursor, c->vstart, ((size_t)nv + 1) * sizeof *cursor);
    for (int32_t e = 0; e < ne; e++) {
        c->vedge[cursor[edge_a(c, e)]++] = e;
        c->vedge[cursor[edge_b(c, e)]++] = e;
    }
    free(cursor);
    return CM_OK;
}

/* Join the corners at each vertex across every interior edge that is not
 * cut (cut may be NULL): the classes are the wedges. */
static void corner_wedges(const conn *c, const uint8_t *cut, int32_t *uf)
{
    uf_init(uf, c->nh);
    for (int32_t e = 0; e < c->ne; e++) {
        int32_t h = c->edge_he[e], t = c->twin[h];
        if (t < 0 || (cut && cut[e])) continue;
        uf_union(uf, h, cm_next(t));
        uf_union(uf, cm_next(h), t);
    }
}

/* ---- global shape: fans, components, boundary loops, Euler ---------------- */

typedef struct shape {
    int32_t referenced, components, loops, euler;
    int32_t *loop_of; /* nv: boundary loop through each vertex, -1 off the boundary */
} shape;

/* Refuses a vertex with several fans of faces (CM_ERR_NONMANIFOLD_VERTEX)
 * and several components (CM_ERR_COMPONENTS); fills sh otherwise. The
 * caller frees sh->loop_of, also on failure. */
static cm_status shape_build(const conn *c, shape *sh, cm_error *err)
{
    memset(sh, 0, sizeof *sh);
    int32_t nv = c->nv, nh = c->nh;
    int32_t *uf = malloc((size_t)nh * sizeof *uf);
    int32_t *fans = calloc((size_t)nv, sizeof *fans);
    sh->loop_of = malloc((size_t)nv * sizeof *sh->loop_of);
    if (!uf || !fans || !sh->loop_of) {
        free(uf);
        free(fans);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory checking %d faces", c->nf);
    }
    cm_status st = CM_OK;
    corner_wedges(c, NULL, uf);
    for (int32_t h = 0; h < nh; h++)
        if (uf_find(uf, h) == h) fans[c->tri[h]]++;
    int64_t bad = 0;
    int32_t first = -1;
    for (int32_t v = 0; v < nv; v++) {
        sh->referenced += fans[v] > 0;
        if (fans[v] > 1 && bad++ == 0) first = v;
    }
    if (bad) {
        st = cm_fail(err, CM_ERR_NONMANIFOLD_VERTEX, 0, first,
                     "%lld non-manifold vert%s; first: vertex %d has %d separate fans of faces",
                     (long long)bad, bad == 1 ? "ex" : "ices", first, fans[first]);
        goto done;
    }

    /* Components of faces across interior edges (uf reused, nf <= nh). */
    uf_init(uf, c->nf);
    for (int32_t h = 0; h < nh; h++)
        if (c->twin[h] > h) uf_union(uf, h / 3, c->twin[h] / 3);
    int32_t other = -1;
    for (int32_t f = 0; f < c->nf; f++)
        if (uf_find(uf, f) == f && sh->components++ == 1) other = f;
    if (sh->components > 1) {
        st = cm_fail(err, CM_ERR_COMPONENTS, 0, other,
                     "%d connected components; face %d is not connected to face 0", sh->components, other);
        goto done;
    }

    /* With one fan per vertex, each boundary vertex starts exactly one
     * boundary halfedge, so the boundary halfedges form disjoint cycles. */
    int32_t *bout = fans; /* reused: outgoing boundary halfedge per vertex */
    for (int32_t v = 0; v < nv; v++) {
        bout[v] = -1;
        sh->loop_of[v] = -1;
    }
    for (int32_t h = 0; h < nh; h++)
        if (c->twin[h] < 0) bout[c->tri[h]] = h;
    for (int32_t h = 0; h < nh; h++) {
        if (c->twin[h] >= 0 || sh->loop_of[c->tri[h]] >= 0) continue;
        int32_t x = h, steps = 0;
        do {
            sh->loop_of[c->tri[x]] = sh->loops;
            x = bout[c->tri[cm_next(x)]];
        } while (x != h && x >= 0 && ++steps <= nh);
        if (x != h) {
            st = cm_fail(err, CM_ERR_INTERNAL, 0, h / 3,
                         "the boundary through face %d does not close into a loop", h / 3);
            goto done;
        }
        sh->loops++;
    }
    sh->euler = sh->referenced - c->ne + c->nf;
done:
    free(uf);
    free(fans);
    return st;
}

/* ---- shortest-path tree ----------------------------------------------------- */

typedef struct { double d; int32_t v; } heap_item;

static int heap_less(heap_item a, heap_item b) { return a.d < b.d || (a.d == b.d && a.v < b.v); }

static void heap_push(heap_item *hp, int32_t *n, heap_item x)
{
    int32_t i = (*n)++;
    while (i > 0 && heap_less(x, hp[(i - 1) / 2])) {
        hp[i] = hp[(i - 1) / 2];
        i = (i - 1) / 2;
    }
    hp[i] = x;
}

static heap_item heap_pop(heap_item *hp, int32_t *n)
{
    heap_item top = hp[0], x = hp[--*n];
    int32_t i = 0;
    for (;;) {
        int32_t k = 2 * i + 1;
        if (k >= *n) break;
        if (k + 1 < *n && heap_less(hp[k + 1], hp[k])) k++;
        if (!heap_less(hp[k], x)) break;
        hp[i] = hp[k];
        i = k;
    }
    if (*n > 0) hp[i] = x;
    return top;
}

/* Dijkstra from all sources at once: dist, the tree edge to the parent
 * (-1 at a source and at vertices in no face) and the source each vertex
 * hangs from. Every vertex is pushed once per strict improvement, i.e. at
 * most once per source plus once per directed edge. */
static cm_status shortest_tree(const conn *c, const double *w, const int32_t *src, int32_t nsrc,
                               double *dist, int32_t *parent, int32_t *root, cm_error *err)
{
    int32_t nv = c->nv, n = 0;
    heap_item *hp = malloc(((size_t)nv + 2 * (size_t)c->ne + 1) * sizeof *hp);
    uint8_t *done = calloc((size_t)nv, 1);
    if (!hp || !done) {
        free(hp);
        free(done);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for the shortest-path tree of %d vertices", nv);
    }
    for (int32_t v = 0; v < nv; v++) {
        dist[v] = INFINITY;
        parent[v] = -1;
        root[v] = -1;
    }
    for (int32_t i = 0; i < nsrc; i++) {
        dist[src[i]] = 0;
        root[src[i]] = src[i];
        heap_push(hp, &n, (heap_item){0, src[i]});
    }
    while (n > 0) {
        heap_item it = heap_pop(hp, &n);
        int32_t v = it.v;
        if (done[v]) continue;
        done[v] = 1;
        for (int32_t k = c->vstart[v]; k < c->vstart[v + 1]; k++) {
            int32_t e = c->vedge[k], u = edge_other(c, e, v);
            double d = it.d + w[e];
            if (d < dist[u]) {
                dist[u] = d;
                parent[u] = e;
                root[u] = root[v];
                heap_push(hp, &n, (heap_item){d, u});
            }
        }
    }
    free(hp);
    free(done);
    return CM_OK;
}

/* ---- the cut ---------------------------------------------------------------- */

typedef struct { double key; int32_t e; } dual_item;

/* Heaviest first; ties by edge number so that the order is total. */
static int dual_item_cmp(const void *pa, const void *pb)
{
    const dual_item *a = pa, *b = pb;
    if (a->key != b->key) return a->key > b->key ? -1 : 1;
    return (a->e > b->e) - (a->e < b->e);
}

/* Cut the tree path from v towards its root, stopping at the first edge
 * cut already: everything above it was cut by the walk that cut it. */
static void cut_to_root(const conn *c, const int32_t *parent, uint8_t *cut, int32_t v)
{
    while (parent[v] >= 0 && !cut[parent[v]]) {
        int32_t e = parent[v];
        cut[e] = 1;
        v = edge_other(c, e, v);
    }
}

/* The leftover edges of tree-cotree, in the order Kruskal meets them;
 * returns their count or -1 on allocation failure. */
static int32_t leftover_edges(const conn *c, const double *w, const double *dist, const int32_t *parent,
                              int32_t *left)
{
    uint8_t *in_tree = calloc((size_t)c->ne, 1);
    dual_item *it = malloc(((size_t)c->ne + 1) * sizeof *it);
    int32_t *uf = malloc((size_t)c->nf * sizeof *uf);
    if (!in_tree || !it || !uf) {
        free(in_tree);
        free(it);
        free(uf);
        return -1;
    }
    for (int32_t v = 0; v < c->nv; v++)
        if (parent[v] >= 0) in_tree[parent[v]] = 1;
    int32_t n = 0, nl = 0;
    for (int32_t e = 0; e < c->ne; e++) {
        if (in_tree[e] || c->twin[c->edge_he[e]] < 0) continue;
        it[n].key = dist[edge_a(c, e)] + w[e] + dist[edge_b(c, e)];
        it[n++].e = e;
    }
    qsort(it, (size_t)n, sizeof *it, dual_item_cmp);
    uf_init(uf, c->nf);
    for (int32_t i = 0; i < n; i++) {
        int32_t h = c->edge_he[it[i].e];
        if (!uf_union(uf, h / 3, c->twin[h] / 3)) left[nl++] = it[i].e;
    }
    free(in_tree);
    free(it);
    free(uf);
    return nl;
}

/* Remove dangling branches: a cut vertex of cut degree 1 that is neither a
 * terminal nor on the boundary loses its edge, repeatedly. */
static cm_status prune(const conn *c, uint8_t *cut, const uint8_t *keep, cm_error *err)
{
    int32_t nv = c->nv, n = 0;
    int32_t *deg = calloc((size_t)nv, sizeof *deg);
    int32_t *stack = malloc(((size_t)nv + 1) * sizeof *stack);
    if (!deg || !stack) {
        free(deg);
        free(stack);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory pruning the cut");
    }
    for (int32_t e = 0; e < c->ne; e++)
        if (cut[e]) {
            deg[edge_a(c, e)]++;
            deg[edge_b(c, e)]++;
        }
    /* A vertex reaches degree 1 at most once, so the stack holds <= nv. */
    for (int32_t v = 0; v < nv; v++)
        if (deg[v] == 1 && !keep[v]) stack[n++] = v;
    while (n > 0) {
        int32_t v = stack[--n];
        for (int32_t k = c->vstart[v]; k < c->vstart[v + 1]; k++) {
            int32_t e = c->vedge[k];
            if (!cut[e]) continue;
            int32_t u = edge_other(c, e, v);
            cut[e] = 0;
            deg[v] = 0;
            if (--deg[u] == 1 && !keep[u]) stack[n++] = u;
            break;
        }
    }
    free(deg);
    free(stack);
    return CM_OK;
}

/* Duplicate the vertices along the cut once per wedge, fill r->nv,
 * r->vert_src and r->tri. */
static cm_status apply_cut(const conn *c, const uint8_t *cut, cm_cut_result *r, cm_error *err)
{
    int32_t nv = c->nv, nh = c->nh;
    int32_t *uf = malloc((size_t)nh * sizeof *uf);
    int32_t *wid = malloc((size_t)nh * sizeof *wid);
    int32_t *base = calloc((size_t)nv + 1, sizeof *base);
    r->tri = malloc((size_t)nh * sizeof *r->tri);
    cm_status st = CM_OK;
    if (!uf || !wid || !base || !r->tri) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory cutting %d faces", c->nf);
        goto done;
    }
    corner_wedges(c, cut, uf);
    /* Roots are lowest corners: meeting them in corner order numbers the
     * copies of each vertex by their lowest corner. */
    for (int32_t h = 0; h < nh; h++)
        if (uf_find(uf, h) == h) wid[h] = base[c->tri[h] + 1]++;
    for (int32_t v = 0; v < nv; v++) base[v + 1] += base[v];
    r->nv = base[nv];
    r->vert_src = malloc(((size_t)r->nv + 1) * sizeof *r->vert_src);
    if (!r->vert_src) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for %d cut vertices", r->nv);
        goto done;
    }
    for (int32_t v = 0; v < nv; v++)
        for (int32_t k = base[v]; k < base[v + 1]; k++) r->vert_src[k] = v;
    for (int32_t h = 0; h < nh; h++) r->tri[h] = base[c->tri[h]] + wid[uf_find(uf, h)];
done:
    free(uf);
    free(wid);
    free(base);
    return st;
}

/* The cut mesh must be one disk; anything else is a bug of this file. */
static cm_status check_disk(const cm_cut_result *r, int32_t genus, int32_t loops, cm_error *err)
{
    conn c;
    shape sh = {0};
    cm_error sub;
    cm_status st = conn_build(r->tri, r->nv, r->nf, &c, &sub);
    if (st == CM_ERR_NOMEM) return cm_fail(err, st, 0, -1, "%s", sub.message);
    if (st == CM_OK) {
        st = shape_build(&c, &sh, &sub);
        free(sh.loop_of);
        conn_free(&c);
        if (st == CM_ERR_NOMEM) return cm_fail(err, st, 0, -1, "%s", sub.message);
    }
    if (st != CM_OK)
        return cm_fail(err, CM_ERR_INTERNAL, 0, sub.index,
                       "cutting a genus-%d surface with %d boundary loops along %d edges gave an "
                       "invalid mesh: %s", genus, loops, r->n_cut_edges, sub.message);
    if (sh.loops != 1 || sh.euler != 1)
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1,
                       "cutting a genus-%d surface with %d boundary loops along %d edges gave %d "
                       "boundary loops and Euler characteristic %d, not a disk (1 and 1)",
                       genus, loops, r->n_cut_edges, sh.loops, sh.euler);
    return CM_OK;
}

/* ---- entry point ------------------------------------------------------------ */

static cm_status check_input(const double *pos, int32_t nv, const int32_t *tri, int32_t nf,
                             const double *cost, const int32_t *terms, int32_t nterms, cm_error *err)
{
    if (nv <= 0 || nf <= 0 || !pos || !tri)
        return cm_fail(err, CM_ERR_EMPTY, 0, -1, "nothing to cut: %d vertices, %d faces", nv, nf);
    if (nf > INT32_MAX / 3)
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "%d faces: more than %d are not supported",
                       nf, INT32_MAX / 3);
    if (nterms < 0 || (nterms > 0 && !terms))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "terminals: %d given%s", nterms,
                       nterms > 0 ? " but the list is NULL" : "");
    for (int64_t h = 0; h < 3 * (int64_t)nf; h++)
        if (tri[h] < 0 || tri[h] >= nv)
            return cm_fail(err, CM_ERR_INDEX_RANGE, 0, h / 3,
                           "face %lld refers to vertex %d; there are %d vertices", (long long)(h / 3),
                           tri[h], nv);
    for (int32_t v = 0; v < nv; v++) {
        const double *p = pos + 3 * (size_t)v;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2]))
            return cm_fail(err, CM_ERR_NONFINITE, 0, v, "vertex %d has a non-finite coordinate", v);
        if (cost && !(cost[v] >= 0 && isfinite(cost[v])))
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, v,
                           "vertex_cost[%d] is %g: costs must be finite and >= 0", v, cost[v]);
    }
    for (int32_t i = 0; i < nterms; i++)
        if (terms[i] < 0 || terms[i] >= nv)
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, i, "terminal %d is vertex %d; there are %d vertices",
                           i, terms[i], nv);
    return CM_OK;
}

cm_status cm_cut_to_disk(const double *pos, int32_t nv, const int32_t *tri, int32_t nf,
                         const double *vertex_cost, const int32_t *terminals, int32_t n_terminals,
                         cm_cut_result **out, cm_error *err)
{
    if (!out) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_cut_to_disk: out is NULL");
    *out = NULL;
    cm_status st = check_input(pos, nv, tri, nf, vertex_cost, terminals, n_terminals, err);
    if (st) return st;

    conn c;
    shape sh = {0};
    cm_cut_result *r = NULL;
    double *w = NULL, *dist = NULL;
    int32_t *parent = NULL, *root = NULL, *src = NULL, *left = NULL, *terms = NULL;
    uint8_t *cut = NULL, *keep = NULL;
    st = conn_build(tri, nv, nf, &c, err);
    if (st) return st;
    st = shape_build(&c, &sh, err);
    if (st) goto done;

    int32_t chi = sh.euler, b = sh.loops, twice_g = 2 - b - chi;
    if (twice_g < 0 || twice_g % 2) {
        st = cm_fail(err, CM_ERR_INTERNAL, 0, -1,
                     "Euler characteristic %d with %d boundary loops is impossible for an oriented surface",
                     chi, b);
        goto done;
    }
    int32_t genus = twice_g / 2;

    r = calloc(1, sizeof *r);
    cut = calloc((size_t)c.ne + 1, 1);
    keep = calloc((size_t)nv, 1);
    w = malloc(((size_t)c.ne + 1) * sizeof *w);
    dist = malloc((size_t)nv * sizeof *dist);
    parent = malloc((size_t)nv * sizeof *parent);
    root = malloc((size_t)nv * sizeof *root);
    src = malloc((size_t)nv * sizeof *src);
    left = malloc(((size_t)c.ne + 1) * sizeof *left);
    terms = malloc(((size_t)n_terminals + 1) * sizeof *terms);
    if (!r || !cut || !keep || !w || !dist || !parent || !root || !src || !left || !terms) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory cutting %d faces", nf);
        goto done;
    }
    r->nf = nf;

    /* keep[]: what pruning must not eat into, 1 on the boundary, 2 at a
     * terminal (which also deduplicates them; the first in the caller's
     * order roots a closed surface). */
    int32_t nterm = 0;
    for (int32_t v = 0; v < nv; v++) keep[v] = sh.loop_of[v] >= 0;
    for (int32_t i = 0; i < n_terminals; i++) {
        int32_t t = terminals[i];
        if (c.vstart[t] == c.vstart[t + 1]) {
            st = cm_fail(err, CM_ERR_BAD_OPTION, 0, i, "terminal %d is vertex %d, which is in no face", i, t);
            goto done;
        }
        if (keep[t] == 2) continue;
        keep[t] = 2;
        terms[nterm++] = t;
    }
    if (b == 0 && genus == 0 && nterm < 2) {
        st = cm_fail(err, CM_ERR_CLOSED, 0, -1,
                     "closed genus-0 surface with %d terminal%s: a sphere is cut to a disk only through "
                     "at least 2 terminals (cone points)", nterm, nterm == 1 ? "" : "s");
        goto done;
    }

    int32_t nl = 0;
    if (!(b == 1 && genus == 0 && nterm == 0)) {
        for (int32_t e = 0; e < c.ne; e++) {
            int32_t a = edge_a(&c, e), bb = edge_b(&c, e);
            double ca = vertex_cost ? vertex_cost[a] : 1, cb = vertex_cost ? vertex_cost[bb] : 1;
            w[e] = cm_dist3(pos + 3 * (size_t)a, pos + 3 * (size_t)bb) * 0.5 * (ca + cb);
        }
        int32_t nsrc = 0;
        if (b > 0) {
            for (int32_t v = 0; v < nv; v++)
                if (sh.loop_of[v] >= 0) src[nsrc++] = v;
        } else if (nterm > 0) {
            src[nsrc++] = terms[0];
        } else {
            int32_t best = -1;
            for (int32_t v = 0; v < nv; v++)
                if (c.vstart[v] < c.vstart[v + 1] &&
                    (best < 0 || (vertex_cost && vertex_cost[v] < vertex_cost[best])))
                    best = v;
            src[nsrc++] = best;
        }
        st = shortest_tree(&c, w, src, nsrc, dist, parent, root, err);
        if (st) goto done;
        for (int32_t i = 0; i < nterm; i++) cut_to_root(&c, parent, cut, terms[i]);
        nl = leftover_edges(&c, w, dist, parent, left);
        if (nl < 0) {
            st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for the dual spanning tree of %d faces", nf);
            goto done;
        }
        int32_t want = twice_g + (b > 0 ? b - 1 : 0);
        if (nl != want) {
            st = cm_fail(err, CM_ERR_INTERNAL, 0, -1,
                         "tree-cotree left %d edges; genus %d with %d boundary loops needs %d",
                         nl, genus, b, want);
            goto done;
        }
        /* A leftover path joins two loops not yet joined or opens a handle.
         * src[] is free again: it becomes the union-find of the loops. */
        uf_init(src, b);
        for (int32_t i = 0; i < nl; i++) {
            int32_t e = left[i], u = edge_a(&c, e), v = edge_b(&c, e);
            cut[e] = 1;
            cut_to_root(&c, parent, cut, u);
            cut_to_root(&c, parent, cut, v);
            if (b > 0 && uf_union(src, sh.loop_of[root[u]], sh.loop_of[root[v]])) r->holes_joined++;
            else r->generators++;
        }
        st = prune(&c, cut, keep, err);
        if (st) goto done;
    }

    for (int32_t e = 0; e < c.ne; e++) r->n_cut_edges += cut[e];
    r->cut_edges = malloc((2 * (size_t)r->n_cut_edges + 1) * sizeof *r->cut_edges);
    if (!r->cut_edges) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory listing %d cut edges", r->n_cut_edges);
        goto done;
    }
    for (int32_t e = 0, k = 0; e < c.ne; e++) {
        if (!cut[e]) continue;
        int32_t a = edge_a(&c, e), bb = edge_b(&c, e);
        r->cut_edges[k++] = a < bb ? a : bb;
        r->cut_edges[k++] = a < bb ? bb : a;
        r->cut_length += cm_dist3(pos + 3 * (size_t)a, pos + 3 * (size_t)bb);
    }
    st = apply_cut(&c, cut, r, err);
    if (st) goto done;
    st = check_disk(r, genus, b, err);
done:
    conn_free(&c);
    free(sh.loop_of);
    free(w);
    free(dist);
    free(parent);
    free(root);
    free(src);
    free(left);
    free(terms);
    free(cut);
    free(keep);
    if (st) cm_cut_result_free(r);
    else *out = r;
    return st;
}
