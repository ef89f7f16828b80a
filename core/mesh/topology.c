/* topology.c - half-edge connectivity of the input mesh and the checks that
 * it is a triangulated topological disk (paper section 2: circle patterns
 * are computed for "a triangle mesh with the topology of a disk"; section
 * 2.3's boundary conditions assume one boundary loop).
 *
 * Halfedge h = 3f+i runs from tri[h] to tri[cm_next(h)] (tri.h). Twins are
 * found by sorting: halfedges are bucketed by their smaller endpoint
 * (counting sort, O(n)) and each bucket is sorted by the larger endpoint
 * (insertion sort for the usual handful, qsort for high-valence vertices),
 * O(n log n) in the worst case and close to O(n) on real meshes.
 *
 * Checks, in this order, each refusing with the count of offending
 * elements and the first one (lowest face / vertex index):
 *   1. degenerate faces (a repeated vertex, or zero area)
 *   2. non-manifold edges (more than two faces on an edge)
 *   3. inconsistent orientation (two faces traverse an edge the same way)
 *   4. non-manifold vertices (the faces at a vertex form several fans)
 * and with require_disk, over the referenced vertices only:
 *   5. one connected component, 6. a boundary, 7. one boundary loop,
 *   8. Euler characteristic V - E + F = 1 (genus 0).
 * Unreferenced vertices are counted and otherwise ignored.
 */
#include "topology.h"
#include "mesh.h"
#include "tri.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void cm_topology_free(cm_topology *t)
{
    if (!t) return;
    free(t->twin);
    free(t->is_boundary);
    free(t->face_count);
    free(t->boundary_loop);
    free(t->boundary_he);
    free(t);
}

/* ---- 1. degenerate faces ------------------------------------------------- */

/* A face is degenerate when two of its corners are the same vertex or when
 * area <= 1e-14 * (longest edge)^2, i.e. its height over the longest edge
 * is below 2e-14 of that edge: its smallest angle is then below ~4e-14 rad,
 * which double-precision angles (and the QP's positivity constraints)
 * cannot represent meaningfully. The edge vectors are scaled by their
 * largest component first so the test neither overflows nor underflows. */
#define CM_DEGENERATE_AREA_TOL 1e-14

static int face_degenerate(const double *pos, const int32_t *t, double *ratio)
{
    *ratio = 0;
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return 1;
    const double *a = pos + 3 * (size_t)t[0], *b = pos + 3 * (size_t)t[1], *c = pos + 3 * (size_t)t[2];
    double u[3], v[3], w[3], s = 0;
    for (int k = 0; k < 3; k++) {
        u[k] = b[k] - a[k];
        v[k] = c[k] - a[k];
        w[k] = c[k] - b[k];
        s = fmax(s, fmax(fabs(u[k]), fmax(fabs(v[k]), fabs(w[k]))));
    }
    if (!(s > 0) || !isfinite(s)) return 2;
    for (int k = 0; k < 3; k++) { u[k] /= s; v[k] /= s; w[k] /= s; }
    double cx = u[1] * v[2] - u[2] * v[1];
    double cy = u[2] * v[0] - u[0] * v[2];
    double cz = u[0] * v[1] - u[1] * v[0];
    double area = 0.5 * sqrt(cx * cx + cy * cy + cz * cz);
    double l2 = fmax(u[0] * u[0] + u[1] * u[1] + u[2] * u[2],
                     fmax(v[0] * v[0] + v[1] * v[1] + v[2] * v[2], w[0] * w[0] + w[1] * w[1] + w[2] * w[2]));
    *ratio = area / l2;
    return area <= CM_DEGENERATE_AREA_TOL * l2 ? 2 : 0;
}

static cm_status check_degenerate(const cm_mesh *m, cm_error *err)
{
    int64_t bad = 0, first = -1;
    int kind = 0;
    double ratio = 0;
    for (int32_t f = 0; f < m->nf; f++) {
        double r;
        int k = face_degenerate(m->pos, m->tri + 3 * (size_t)f, &r);
        if (k && bad++ == 0) { first = f; kind = k; ratio = r; }
    }
    if (!bad) return CM_OK;
    const int32_t *t = m->tri + 3 * first;
    if (kind == 1)
        return cm_fail(err, CM_ERR_DEGENERATE_FACE, 0, first,
                       "%lld degenerate face%s; first: face %lld has a repeated vertex (vertices %d, %d, %d)",
                       (long long)bad, bad == 1 ? "" : "s", (long long)first, t[0], t[1], t[2]);
    return cm_fail(err, CM_ERR_DEGENERATE_FACE, 0, first,
                   "%lld degenerate face%s; first: face %lld (vertices %d, %d, %d) has zero area "
                   "(area / longest edge^2 = %.3g <= %g)",
                   (long long)bad, bad == 1 ? "" : "s", (long long)first, t[0], t[1], t[2], ratio,
                   CM_DEGENERATE_AREA_TOL);
}

/* ---- 2./3. halfedge matching ------------------------------------------- */

typedef struct { int32_t hi, h; } he_entry;

static int he_entry_cmp(const void *pa, const void *pb)
{
    const he_entry *a = pa, *b = pb;
    if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
    return (a->h > b->h) - (a->h < b->h);
}

static void sort_bucket(he_entry *e, int32_t n)
{
    if (n > 16) { qsort(e, (size_t)n, sizeof *e, he_entry_cmp); return; }
    for (int32_t i = 1; i < n; i++) {
        he_entry x = e[i];
        int32_t j = i - 1;
        while (j >= 0 && he_entry_cmp(&e[j], &x) > 0) { e[j + 1] = e[j]; j--; }
        e[j + 1] = x;
    }
}

/* Append up to 4 face numbers of a run of halfedges to a message. */
static void list_faces(char *s, size_t cap, const he_entry *run, int32_t n)
{
    size_t used = 0;
    for (int32_t i = 0; i < n && i < 4 && used < cap; i++)
        used += (size_t)snprintf(s + used, cap - used, "%s%d", i ? ", " : "", run[i].h / 3);
    if (n > 4 && used < cap) snprintf(s + used, cap - used, ", ...");
}

/* Fill t->twin; count edges; refuse non-manifold edges, then orientation. */
static cm_status match_halfedges(const cm_mesh *m, cm_topology *t, cm_error *err)
{
    int32_t nv = m->nv, nh = 3 * m->nf;
    int32_t *start = calloc((size_t)nv + 1, sizeof *start);
    he_entry *e = malloc((size_t)nh * sizeof *e);
    if (!start || !e) {
        free(start);
        free(e);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory matching %d halfedges", nh);
    }
    for (int32_t h = 0; h < nh; h++) {
        int32_t a = m->tri[h], b = m->tri[cm_next(h)];
        start[(a < b ? a : b) + 1]++;
    }
    for (int32_t v = 0; v < nv; v++) start[v + 1] += start[v];
    /* Fill in halfedge order, so each bucket starts sorted by h. */
    for (int32_t h = 0; h < nh; h++) {
        int32_t a = m->tri[h], b = m->tri[cm_next(h)];
        int32_t lo = a < b ? a : b;
        he_entry x = {a < b ? b : a, h};
        e[start[lo]++] = x;
    }
    for (int32_t v = nv; v > 0; v--) start[v] = start[v - 1];
    start[0] = 0;

    int64_t nm = 0, orient = 0, edges = 0;
    int32_t nm_first = -1, nm_lo = 0, nm_hi = 0, nm_n = 0, nm_at = 0;
    int32_t or_first = -1, or_h2 = -1;
    for (int32_t v = 0; v < nv; v++) {
        int32_t b0 = start[v], b1 = start[v + 1];
        sort_bucket(e + b0, b1 - b0);
        for (int32_t i = b0; i < b1;) {
            int32_t j = i + 1;
            while (j < b1 && e[j].hi == e[i].hi) j++;
            int32_t n = j - i, h0 = e[i].h; /* h0: lowest halfedge of the run */
            edges++;
            if (n == 1) {
                t->twin[h0] = -1;
            } else if (n == 2) {
                int32_t h1 = e[i + 1].h;
                if (m->tri[h0] == m->tri[h1]) {
                    if (orient++ == 0 || h0 < or_first) { or_first = h0; or_h2 = h1; }
                }
                t->twin[h0] = h1;
                t->twin[h1] = h0;
            } else {
                if (nm++ == 0 || h0 < nm_first) {
                    nm_first = h0; nm_lo = v; nm_hi = e[i].hi; nm_n = n; nm_at = i;
                }
                for (int32_t k = i; k < j; k++) t->twin[e[k].h] = -1;
            }
            i = j;
        }
    }
    cm_status st = CM_OK;
    if (nm) {
        char faces[96];
        list_faces(faces, sizeof faces, e + nm_at, nm_n);
        st = cm_fail(err, CM_ERR_NONMANIFOLD_EDGE, 0, nm_first / 3,
                     "%lld non-manifold edge%s; first: edge (%d, %d) is shared by %d faces (faces %s)",
                     (long long)nm, nm == 1 ? "" : "s", nm_lo, nm_hi, nm_n, faces);
    } else if (orient) {
        st = cm_fail(err, CM_ERR_ORIENTATION, 0, or_h2 / 3,
                     "%lld edge%s used twice in the same direction (inconsistent orientation); "
                     "first: edge (%d, %d) runs %d->%d in both face %d and face %d (one of them is flipped)",
                     (long long)orient, orient == 1 ? "" : "s",
                     m->tri[or_first] < m->tri[cm_next(or_first)] ? m->tri[or_first] : m->tri[cm_next(or_first)],
                     m->tri[or_first] < m->tri[cm_next(or_first)] ? m->tri[cm_next(or_first)] : m->tri[or_first],
                     m->tri[or_first], m->tri[cm_next(or_first)], or_first / 3, or_h2 / 3);
    }
    t->n_edges = (int32_t)edges;
    free(start);
    free(e);
    return st;
}

/* ---- 4. non-manifold vertices -------------------------------------------- */

/* Count the fans of faces around each vertex by walking the outgoing
 * halfedges: from h (leaving v) the next one clockwise is twin(prev(h)),
 * counter-clockwise next(twin(h)); a walk stops at the boundary or when it
 * comes back to where it began. Each halfedge is visited once. */
static cm_status check_vertex_fans(const cm_mesh *m, cm_topology *t, cm_error *err)
{
    int32_t nh = 3 * m->nf;
    uint8_t *seen = calloc((size_t)nh, 1);
    int32_t *fans = calloc((size_t)m->nv, sizeof *fans);
    if (!seen || !fans) {
        free(seen);
        free(fans);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory checking vertices");
    }
    for (int32_t h = 0; h < nh; h++) {
        if (seen[h]) continue;
        fans[m->tri[h]]++;
        seen[h] = 1;
        int32_t g = h;
        for (;;) { /* clockwise */
            int32_t tw = t->twin[cm_prev(g)];
            if (tw < 0 || tw == h) break;
            g = tw;
            seen[g] = 1;
        }
        g = h;
        for (;;) { /* counter-clockwise */
            int32_t tw = t->twin[g];
            if (tw < 0) break;
            g = cm_next(tw);
            if (g == h || seen[g]) break;
            seen[g] = 1;
        }
    }
    int64_t bad = 0, first = -1;
    for (int32_t v = 0; v < m->nv; v++)
        if (fans[v] > 1 && bad++ == 0) first = v;
    cm_status st = CM_OK;
    if (bad)
        st = cm_fail(err, CM_ERR_NONMANIFOLD_VERTEX, 0, first,
                     "%lld non-manifold %s; first: vertex %lld has %d separate fans of faces "
                     "(%d faces in total), e.g. two cones touching at a point",
                     (long long)bad, bad == 1 ? "vertex" : "vertices", (long long)first, fans[first],
                     t->face_count[first]);
    free(seen);
    free(fans);
    return st;
}

/* ---- 5. components ------------------------------------------------------- */

static int32_t uf_find(int32_t *parent, int32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]]; /* path halving */
        x = parent[x];
    }
    return x;
}

static void uf_union(int32_t *parent, int32_t a, int32_t b)
{
    a = uf_find(parent, a);
    b = uf_find(parent, b);
    if (a == b) return;
    /* Keep the lower index as root: deterministic and names each component
     * by its lowest vertex. */
    if (a < b) parent[b] = a;
    else parent[a] = b;
}

/* Count components over referenced vertices; with require_disk, refuse more
 * than one, listing up to 5 sizes (in faces) and the first vertex of the
 * second component. */
static cm_status count_components(const cm_mesh *m, cm_topology *t, int require_disk, cm_error *err)
{
    int32_t nv = m->nv;
    int32_t *parent = malloc((size_t)nv * sizeof *parent);
    if (!parent) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory counting components");
    for (int32_t v = 0; v < nv; v++) parent[v] = v;
    for (int32_t f = 0; f < m->nf; f++) {
        const int32_t *tr = m->tri + 3 * (size_t)f;
        uf_union(parent, tr[0], tr[1]);
        uf_union(parent, tr[1], tr[2]);
    }
    int32_t comps = 0, second = -1;
    for (int32_t v = 0; v < nv; v++) {
        if (t->face_count[v] == 0 || uf_find(parent, v) != v) continue;
        if (++comps == 2) second = v;
    }
    t->components = comps;
    cm_status st = CM_OK;
    if (require_disk && comps > 1) {
        /* Sizes in faces of the first few components (by lowest vertex). */
        int32_t *size = calloc((size_t)nv, sizeof *size);
        char sizes[128] = "";
        if (size) {
            for (int32_t f = 0; f < m->nf; f++) size[uf_find(parent, m->tri[3 * (size_t)f])]++;
            size_t used = 0;
            int listed = 0;
            for (int32_t v = 0; v < nv && used < sizeof sizes; v++) {
                if (size[v] == 0) continue;
                if (listed == 5) { snprintf(sizes + used, sizeof sizes - used, ", ..."); break; }
                used += (size_t)snprintf(sizes + used, sizeof sizes - used, "%s%d", listed ? ", " : "", size[v]);
                listed++;
            }
            free(size);
        }
        st = cm_fail(err, CM_ERR_COMPONENTS, 0, second,
                     "%d components (faces per component: %s); a disk has one. "
                     "The second component starts at vertex %d",
                     comps, sizes, second);
    }
    free(parent);
    return st;
}

/* ---- 6.-8. boundary loops and Euler characteristic ---------------------- */

/* Walk the boundary loops. Each boundary vertex (one fan, checked) has
 * exactly one outgoing boundary halfedge, so out_he[v] names the next step.
 * Loops are found in order of their lowest boundary halfedge; the first one
 * is stored in t->boundary_loop (the only one for a disk). */
static cm_status walk_boundary(const cm_mesh *m, cm_topology *t, int32_t *second_loop_vertex,
                               int32_t *second_loop_size, cm_error *err)
{
    int32_t nh = 3 * m->nf, nb = 0;
    for (int32_t h = 0; h < nh; h++) if (t->twin[h] < 0) nb++;
    *second_loop_vertex = -1;
    *second_loop_size = 0;
    t->loops = 0;
    t->n_boundary = 0;
    if (nb == 0) return CM_OK;
    int32_t *out_he = malloc((size_t)m->nv * sizeof *out_he);
    uint8_t *done = calloc((size_t)nh, 1);
    int32_t *loop = malloc((size_t)nb * sizeof *loop), *lhe = malloc((size_t)nb * sizeof *lhe);
    if (!out_he || !done || !loop || !lhe) {
        free(out_he); free(done); free(loop); free(lhe);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory walking the boundary");
    }
    for (int32_t v = 0; v < m->nv; v++) out_he[v] = -1;
    for (int32_t h = 0; h < nh; h++) {
        if (t->twin[h] >= 0) continue;
        out_he[m->tri[h]] = h;
        t->is_boundary[m->tri[h]] = 1;
        t->is_boundary[m->tri[cm_next(h)]] = 1;
    }
    int32_t first_len = 0;
    for (int32_t h = 0; h < nh; h++) {
        if (t->twin[h] >= 0 || done[h]) continue;
        int32_t len = 0;
        for (int32_t g = h; g >= 0 && !done[g]; g = out_he[m->tri[cm_next(g)]]) {
            done[g] = 1;
            if (t->loops == 0) { loop[len] = m->tri[g]; lhe[len] = g; }
            len++;
        }
        t->loops++;
        if (t->loops == 1) first_len = len;
        if (t->loops == 2) { *second_loop_vertex = m->tri[h]; *second_loop_size = len; }
    }
    t->n_boundary = first_len;
    t->boundary_loop = loop;
    t->boundary_he = lhe;
    free(out_he);
    free(done);
    return CM_OK;
}

/* ---- entry point ---------------------------------------------------------- */

cm_status cm_topology_build(const cm_mesh *m, int require_disk,
                            cm_topology **out, cm_error *err)
{
    cm_error_clear(err);
    if (!out) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_topology_build: out is NULL");
    *out = NULL;
    if (!m) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_topology_build: mesh is NULL");
    if (m->nv <= 0 || m->nf <= 0)
        return cm_fail(err, CM_ERR_EMPTY, 0, -1, "mesh has %d vertices and %d triangles", m->nv, m->nf);
    /* cm_mesh_create and the OBJ reader check indices; this guards meshes
     * built by other internal code. */
    for (int64_t c = 0; c < 3 * (int64_t)m->nf; c++)
        if (m->tri[c] < 0 || m->tri[c] >= m->nv)
            return cm_fail(err, CM_ERR_INDEX_RANGE, 0, c / 3, "face %lld has vertex index %d out of range [0, %d)",
                           (long long)(c / 3), m->tri[c], m->nv);

    cm_status st = check_degenerate(m, err);
    if (st) return st;

    cm_topology *t = calloc(1, sizeof *t);
    if (!t) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    t->nv = m->nv;
    t->nf = m->nf;
    t->twin = malloc(3 * (size_t)m->nf * sizeof *t->twin);
    t->is_boundary = calloc((size_t)m->nv, 1);
    t->face_count = calloc((size_t)m->nv, sizeof *t->face_count);
    if (!t->twin || !t->is_boundary || !t->face_count) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for topology of %d faces", m->nf);
        goto fail;
    }
    for (int64_t c = 0; c < 3 * (int64_t)m->nf; c++) t->face_count[m->tri[c]]++;
    int32_t referenced = 0;
    for (int32_t v = 0; v < m->nv; v++) referenced += t->face_count[v] > 0;
    t->unreferenced = m->nv - referenced;

    if ((st = match_halfedges(m, t, err))) goto fail;
    if ((st = check_vertex_fans(m, t, err))) goto fail;
    t->euler = referenced - t->n_edges + m->nf;
    if ((st = count_components(m, t, require_disk, err))) goto fail;
    int32_t second_v, second_n;
    if ((st = walk_boundary(m, t, &second_v, &second_n, err))) goto fail;

    if (require_disk) {
        /* For one closed orientable component chi = 2 - 2g; with b boundary
         * loops chi = 2 - 2g - b. */
        if (t->loops == 0) {
            st = cm_fail(err, CM_ERR_CLOSED, 0, -1,
                         "the surface is closed (no boundary edge; Euler characteristic %d, genus %d): "
                         "a disk needs one boundary loop; cut it open first",
                         t->euler, (2 - t->euler) / 2);
            goto fail;
        }
        if (t->loops > 1) {
            st = cm_fail(err, CM_ERR_BOUNDARY_LOOPS, 0, second_v,
                         "%d boundary loops (a disk has one); the first has %d vertices, the second "
                         "starts at vertex %d (%d vertices)",
                         t->loops, t->n_boundary, second_v, second_n);
            goto fail;
        }
        if (t->euler != 1) {
            st = cm_fail(err, CM_ERR_NOT_DISK, 0, -1,
                         "one boundary loop but Euler characteristic %d (V %d - E %d + F %d), genus %d: "
                         "not a disk",
                         t->euler, referenced, t->n_edges, m->nf, (1 - t->euler) / 2);
            goto fail;
        }
    }
    *out = t;
    return CM_OK;
fail:
    cm_topology_free(t);
    return st;
}
