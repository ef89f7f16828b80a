/* tangents.c - MikkTSpace tangents of a triangle primitive (glTF TANGENT).
 *
 * Why: glTF names Mikkelsen's tangent space ("Simulation of Wrinkled
 * Surfaces Revisited", 2008, and the mikktspace.c reference behind
 * genTangSpaceDefault) as the frame normal maps are baked in; a primitive
 * whose UVs circlemap replaces needs its tangents recomputed with the same
 * rules, or the normal map is decoded in a frame it was not baked in. The
 * value of these tangents is agreement with the reference, so this file
 * follows the reference's documented rules, including its arbitrary ones,
 * and computes in float like it does (flags such as "is this UV area
 * zero" then fall the same way):
 *
 *  1. Weld: corners with equal position, normal and uv (float ==) are one
 *     vertex. The glTF vertex ids do not matter, only values.
 *  2. A triangle with two corners at the same position is degenerate: it
 *     takes no part, and each of its corners copies the tangent space of
 *     the first corner (in triangle order) of a good triangle at the same
 *     welded vertex; if there is none it keeps the default.
 *  3. Per good triangle (thesis eq. 18-19): os = dP/ds and ot = dP/dt from
 *     the UV derivatives, normalized and signed by the UV orientation
 *     (ORIENT when the UV area is > 0). A triangle whose UV area, |os| or
 *     |ot| is not above FLT_MIN is "group with any": it contributes nothing
 *     and adopts the orientation of the first fan that reaches it.
 *  4. Neighbours across edges of welded vertices, paired in order of
 *     (edge, triangle) with an opposite-direction partner still free, so a
 *     non-manifold edge pairs its first two compatible triangles.
 *  5. Groups: for every corner not yet in one, the fan of triangles around
 *     its welded vertex reached across neighbour edges through triangles of
 *     the same orientation (depth first, left edge then right, as the
 *     reference recurses: the order fixes which fan a group-with-any
 *     triangle joins). A vertex on a mirrored UV seam without a vertex
 *     split gets one group per side, hence two tangents.
 *  6. Per group, subgroups by the angular threshold (180 degrees: only an
 *     exactly opposite projected os or ot separates two triangles), and per
 *     subgroup the tangent: the normalized sum over its triangles of os
 *     projected onto the vertex normal's plane and normalized, weighted by
 *     the triangle's angle at the vertex (also measured in that plane).
 *  7. Corners no group reached keep (1, 0, 0), orientation false (w = -1).
 *
 * Two deliberate departures (the first counted in cm_tangent_stats'
 * n_repaired): a tangent the reference would leave as the zero vector
 * (every contribution parallel to the normal, or all angles zero) becomes
 * a unit vector
 * perpendicular to the normal, because glTF requires unit TANGENT xyz; and
 * groups of more than SUBGROUP_CAP triangles (a fan of thousands around one
 * vertex) skip the quadratic subgroup test and are one subgroup, which
 * differs from the reference only if two of their projected tangents are
 * exactly opposite. One reference quirk is not copied: its neighbour sort
 * leaves the last run of edges (those whose lower welded index, in its own
 * numbering, is the largest) unsorted, which can pair an edge there with a
 * later triangle or with none; this file pairs every edge in sorted order.
 * tests/cli/tangents_refpairs.py models the quirk: on the reference test's
 * meshes (about 110k corners, random non-manifold soups among them) it
 * changes 3 corners of one soup and nothing else.
 *
 * Cost: O(corners log corners) for the edge sort, O(corners) otherwise
 * (groups are fans, subgroup tests quadratic in a fan up to SUBGROUP_CAP);
 * about 200 bytes per triangle. Measured: a 1M-triangle sphere in 1.2 s,
 * 200 MB peak with its inputs (Release, one core).
 */
#include "tangents.h"
#include "circlemap_error.h"
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Groups larger than this are one subgroup (see above). */
#define SUBGROUP_CAP 2048

#define TRI_DEGEN 1u
#define TRI_ANY 2u    /* "group with any": no usable tangent of its own */
#define TRI_ORIENT 4u /* UV triangle counter-clockwise */

typedef struct { float x, y, z; } tv3;

static tv3 tv(float x, float y, float z) { tv3 r = {x, y, z}; return r; }
static tv3 tsub(tv3 a, tv3 b) { return tv(a.x - b.x, a.y - b.y, a.z - b.z); }
static tv3 tadd(tv3 a, tv3 b) { return tv(a.x + b.x, a.y + b.y, a.z + b.z); }
static tv3 tscale(float s, tv3 a) { return tv(s * a.x, s * a.y, s * a.z); }
static float tdot(tv3 a, tv3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static float tlen(tv3 a) { return sqrtf(tdot(a, a)); }
static int not_zero(float f) { return fabsf(f) > FLT_MIN; }
static int tnot_zero(tv3 a) { return not_zero(a.x) || not_zero(a.y) || not_zero(a.z); }
static int teq(tv3 a, tv3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

/* Normalize unless (nearly) zero, which is left as it is (as the
 * reference does), and unless the length under- or overflows float, where
 * the reference would produce Inf or NaN: left too, for the final check. */
static tv3 tsafe_norm(tv3 a)
{
    float l = tlen(a);
    return tnot_zero(a) && l > 0 && l <= FLT_MAX ? tscale(1.0f / l, a) : a;
}

/* a without its component along n (n is used as given: unit for glTF). */
static tv3 tproj(tv3 a, tv3 n) { return tsub(a, tscale(tdot(n, a), n)); }

/* The working state of one call. Triangles keep their input numbers: the
 * reference moves degenerate triangles to the back without reordering the
 * good ones, so "good triangle order" is ascending input order. */
typedef struct mk {
    const float *pos, *nrm, *uv;
    const uint32_t *idx;
    int32_t nv;
    int32_t nt;       /* triangles */
    int32_t *weld;    /* per vertex: lowest vertex with equal attributes */
    int32_t *wid;     /* per corner: welded vertex */
    uint8_t *flag;    /* per triangle */
    tv3 *os, *ot;     /* per triangle */
    int32_t *nb;      /* per corner: triangle across edge (c, c+1), -1 */
    int32_t *grp;     /* per corner: group, -1 */
    int32_t *g_rep;   /* per group: welded vertex */
    uint8_t *g_or;    /* per group: orientation */
    int32_t *g_start, *g_n; /* per group: its faces in g_faces */
    int32_t *g_faces;
    int32_t n_groups;
    tv3 *ct;          /* per corner: tangent */
    uint8_t *c_or, *c_set;
} mk;

static int32_t corner_vertex(const mk *m, int64_t c)
{
    return m->idx ? (int32_t)m->idx[c] : (int32_t)c;
}

static tv3 vpos(const mk *m, int32_t v) { const float *p = m->pos + 3 * (int64_t)v; return tv(p[0], p[1], p[2]); }
static tv3 vnrm(const mk *m, int32_t v) { const float *p = m->nrm + 3 * (int64_t)v; return tv(p[0], p[1], p[2]); }

/* ---- 1. welding ---------------------------------------------------------- */

static uint32_t key_bits(float f)
{
    uint32_t u;
    if (f == 0.0f) f = 0.0f; /* -0 == +0 for float ==, so one hash */
    memcpy(&u, &f, sizeof u);
    return u;
}

static uint64_t vertex_hash(const mk *m, int32_t v)
{
    const float *a[3] = {m->pos + 3 * (int64_t)v, m->nrm + 3 * (int64_t)v, m->uv + 2 * (int64_t)v};
    const int n[3] = {3, 3, 2};
    uint64_t h = 0x9e3779b97f4a7c15ull;
    for (int k = 0; k < 3; k++)
        for (int j = 0; j < n[k]; j++) {
            h ^= key_bits(a[k][j]);
            h *= 0xff51afd7ed558ccdull;
            h ^= h >> 32;
        }
    return h;
}

static int vertex_equal(const mk *m, int32_t a, int32_t b)
{
    const float *pa = m->pos + 3 * (int64_t)a, *pb = m->pos + 3 * (int64_t)b;
    const float *na = m->nrm + 3 * (int64_t)a, *nb = m->nrm + 3 * (int64_t)b;
    const float *ua = m->uv + 2 * (int64_t)a, *ub = m->uv + 2 * (int64_t)b;
    return pa[0] == pb[0] && pa[1] == pb[1] && pa[2] == pb[2] && na[0] == nb[0] &&
           na[1] == nb[1] && na[2] == nb[2] && ua[0] == ub[0] && ua[1] == ub[1];
}

/* weld[v] = the lowest vertex with v's attributes (open addressing). */
static cm_status weld_vertices(mk *m, cm_error *err)
{
    size_t cap = 16;
    while (cap < 2 * (size_t)m->nv) cap *= 2;
    int32_t *table = malloc(cap * sizeof *table);
    if (!table) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "tangents: no memory for the weld table (%zu slots)", cap);
    memset(table, 0xff, cap * sizeof *table);
    for (int32_t v = 0; v < m->nv; v++) {
        size_t s = (size_t)vertex_hash(m, v) & (cap - 1);
        for (;;) {
            if (table[s] < 0) { table[s] = v; m->weld[v] = v; break; }
            if (vertex_equal(m, table[s], v)) { m->weld[v] = table[s]; break; }
            s = (s + 1) & (cap - 1);
        }
    }
    free(table);
    return CM_OK;
}

/* ---- 3. per-triangle tangent directions ---------------------------------- */

static void init_triangle(mk *m, int32_t f)
{
    int32_t v1 = m->wid[3 * (int64_t)f], v2 = m->wid[3 * (int64_t)f + 1], v3 = m->wid[3 * (int64_t)f + 2];
    tv3 p1 = vpos(m, v1), p2 = vpos(m, v2), p3 = vpos(m, v3);
    const float *t1 = m->uv + 2 * (int64_t)v1, *t2 = m->uv + 2 * (int64_t)v2, *t3 = m->uv + 2 * (int64_t)v3;
    float t21x = t2[0] - t1[0], t21y = t2[1] - t1[1];
    float t31x = t3[0] - t1[0], t31y = t3[1] - t1[1];
    tv3 d1 = tsub(p2, p1), d2 = tsub(p3, p1);
    float area2 = t21x * t31y - t21y * t31x;
    tv3 os = tsub(tscale(t31y, d1), tscale(t21y, d2));
    tv3 ot = tadd(tscale(-t31x, d1), tscale(t21x, d2));
    uint8_t fl = TRI_ANY;
    if (area2 > 0) fl |= TRI_ORIENT;
    m->os[f] = tv(0, 0, 0);
    m->ot[f] = tv(0, 0, 0);
    if (not_zero(area2)) {
        float abs_area = fabsf(area2), len_os = tlen(os), len_ot = tlen(ot);
        float s = (fl & TRI_ORIENT) ? 1.0f : -1.0f;
        if (not_zero(len_os)) m->os[f] = tscale(s / len_os, os);
        if (not_zero(len_ot)) m->ot[f] = tscale(s / len_ot, ot);
        if (not_zero(len_os / abs_area) && not_zero(len_ot / abs_area)) fl &= (uint8_t)~TRI_ANY;
    }
    m->flag[f] = fl;
}

/* ---- 4. neighbours --------------------------------------------------------- */

typedef struct { int32_t lo, hi, f; } tedge;

static int edge_cmp(const void *pa, const void *pb)
{
    const tedge *a = pa, *b = pb;
    if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
    if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
    return (a->f > b->f) - (a->f < b->f);
}

/* Which edge of triangle f joins lo and hi: its number k (from corner k to
 * k+1) and its direction from *from to *to. */
static int edge_of(const mk *m, int32_t f, int32_t lo, int32_t hi, int32_t *from, int32_t *to)
{
    const int32_t *w = m->wid + 3 * (int64_t)f;
    int k;
    if (w[0] == lo || w[0] == hi) k = (w[1] == lo || w[1] == hi) ? 0 : 2;
    else k = 1;
    *from = w[k];
    *to = w[(k + 1) % 3];
    return k;
}

static cm_status build_neighbours(mk *m, cm_error *err)
{
    int64_t ne = 0;
    tedge *e = malloc(3 * (size_t)m->nt * sizeof *e + 1);
    if (!e) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "tangents: no memory for %d triangles' edges", (int)m->nt);
    for (int32_t f = 0; f < m->nt; f++) {
        if (m->flag[f] & TRI_DEGEN) continue;
        for (int k = 0; k < 3; k++) {
            int32_t a = m->wid[3 * (int64_t)f + k], b = m->wid[3 * (int64_t)f + (k + 1) % 3];
            e[ne].lo = a < b ? a : b;
            e[ne].hi = a < b ? b : a;
            e[ne].f = f;
            ne++;
        }
    }
    qsort(e, (size_t)ne, sizeof *e, edge_cmp);
    for (int64_t i = 0; i < ne; i++) {
        int32_t a0, a1, b0, b1, f = e[i].f;
        int ka = edge_of(m, f, e[i].lo, e[i].hi, &a0, &a1);
        if (m->nb[3 * (int64_t)f + ka] >= 0) continue;
        for (int64_t j = i + 1; j < ne && e[j].lo == e[i].lo && e[j].hi == e[i].hi; j++) {
            int32_t t = e[j].f;
            int kb = edge_of(m, t, e[j].lo, e[j].hi, &b0, &b1);
            if (a0 == b1 && a1 == b0 && m->nb[3 * (int64_t)t + kb] < 0) {
                m->nb[3 * (int64_t)f + ka] = t;
                m->nb[3 * (int64_t)t + kb] = f;
                break;
            }
        }
    }
    free(e);
    return CM_OK;
}

/* ---- 5. groups: vertex fans of one orientation ----------------------------- */

/* Grow group g from triangle t (the reference's recursive assignment, with
 * an explicit stack in the same order: the triangle itself, then all that
 * its left edge reaches, then its right edge). */
static void grow_group(mk *m, int32_t g, int32_t first, int32_t *stack)
{
    int64_t top = 0;
    stack[top++] = first;
    while (top > 0) {
        int32_t t = stack[--top];
        const int32_t *w = m->wid + 3 * (int64_t)t;
        int32_t *as = m->grp + 3 * (int64_t)t;
        int i = w[0] == m->g_rep[g] ? 0 : w[1] == m->g_rep[g] ? 1 : w[2] == m->g_rep[g] ? 2 : -1;
        if (i < 0 || as[i] >= 0) continue; /* not at this vertex, or already grouped */
        if ((m->flag[t] & TRI_ANY) && as[0] < 0 && as[1] < 0 && as[2] < 0)
            m->flag[t] = (uint8_t)((m->flag[t] & ~TRI_ORIENT) | (m->g_or[g] ? TRI_ORIENT : 0));
        if (((m->flag[t] & TRI_ORIENT) != 0) != (m->g_or[g] != 0)) continue;
        m->g_faces[m->g_start[g] + m->g_n[g]++] = t;
        as[i] = g;
        int32_t left = m->nb[3 * (int64_t)t + i], right = m->nb[3 * (int64_t)t + (i + 2) % 3];
        if (right >= 0) stack[top++] = right;
        if (left >= 0) stack[top++] = left;
    }
}

static void build_groups(mk *m, int32_t *stack)
{
    int32_t used = 0;
    for (int32_t f = 0; f < m->nt; f++) {
        if (m->flag[f] & (TRI_DEGEN | TRI_ANY)) continue;
        for (int i = 0; i < 3; i++) {
            if (m->grp[3 * (int64_t)f + i] >= 0) continue;
            int32_t g = m->n_groups++;
            m->g_rep[g] = m->wid[3 * (int64_t)f + i];
            m->g_or[g] = (m->flag[f] & TRI_ORIENT) ? 1 : 0;
            m->g_start[g] = used;
            m->g_n[g] = 0;
            grow_group(m, g, f, stack);
            used += m->g_n[g];
        }
    }
}

/* ---- 6. tangent spaces ----------------------------------------------------- */

static int i32_cmp(const void *pa, const void *pb)
{
    int32_t a = *(const int32_t *)pa, b = *(const int32_t *)pb;
    return (a > b) - (a < b);
}

/* The tangent of welded vertex rep over triangles mem[0..n). */
static tv3 eval_tangent(const mk *m, const int32_t *mem, int32_t n, int32_t rep)
{
    tv3 sum = tv(0, 0, 0);
    tv3 nr = vnrm(m, rep);
    for (int32_t k = 0; k < n; k++) {
        int32_t t = mem[k];
        if (m->flag[t] & TRI_ANY) continue;
        const int32_t *w = m->wid + 3 * (int64_t)t;
        int i = w[0] == rep ? 0 : w[1] == rep ? 1 : w[2] == rep ? 2 : -1;
        if (i < 0) continue;
        tv3 p0 = vpos(m, w[(i + 2) % 3]), p1 = vpos(m, w[i]), p2 = vpos(m, w[(i + 1) % 3]);
        tv3 os = tsafe_norm(tproj(m->os[t], nr));
        tv3 e1 = tsafe_norm(tproj(tsub(p0, p1), nr));
        tv3 e2 = tsafe_norm(tproj(tsub(p2, p1), nr));
        float c = tdot(e1, e2);
        c = c > 1.0f ? 1.0f : c < -1.0f ? -1.0f : c;
        sum = tadd(sum, tscale(acosf(c), os));
    }
    return tsafe_norm(sum);
}

typedef struct {
    int32_t *buf;       /* member lists of the unique subgroups, back to back */
    int64_t len, cap;
    int32_t *start, *n; /* per unique subgroup */
    tv3 *tan;
    int32_t count, count_cap;
} subgroups;

static int sub_reserve(subgroups *s, int64_t more)
{
    if (s->len + more > s->cap) {
        int64_t cap = s->cap ? s->cap : 1024;
        while (cap < s->len + more) cap *= 2;
        int32_t *b = realloc(s->buf, (size_t)cap * sizeof *b);
        if (!b) return 0;
        s->buf = b;
        s->cap = cap;
    }
    if (s->count == s->count_cap) {
        int32_t cap = s->count_cap ? 2 * s->count_cap : 64;
        int32_t *st = realloc(s->start, (size_t)cap * sizeof *st);
        if (st) s->start = st;
        int32_t *nn = realloc(s->n, (size_t)cap * sizeof *nn);
        if (nn) s->n = nn;
        tv3 *tt = realloc(s->tan, (size_t)cap * sizeof *tt);
        if (tt) s->tan = tt;
        if (!st || !nn || !tt) return 0;
        s->count_cap = cap;
    }
    return 1;
}

static cm_status make_tspaces(mk *m, float thres_cos, cm_error *err)
{
    int32_t max_n = 0;
    for (int32_t g = 0; g < m->n_groups; g++) if (m->g_n[g] > max_n) max_n = m->g_n[g];
    int32_t *mem = malloc(((size_t)max_n + 1) * sizeof *mem);
    tv3 *pos_s = malloc(((size_t)max_n + 1) * sizeof *pos_s);
    tv3 *pos_t = malloc(((size_t)max_n + 1) * sizeof *pos_t);
    subgroups s;
    memset(&s, 0, sizeof s);
    cm_status st = CM_OK;
    if (!mem || !pos_s || !pos_t) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "tangents: no memory for a group of %d triangles", (int)max_n);
        goto done;
    }
    for (int32_t g = 0; g < m->n_groups; g++) {
        const int32_t *F = m->g_faces + m->g_start[g];
        int32_t k = m->g_n[g], rep = m->g_rep[g];
        tv3 nr = vnrm(m, rep);
        int whole = k > SUBGROUP_CAP;
        s.len = 0;
        s.count = 0;
        /* every corner of the group is at rep, so one projection per face */
        for (int32_t j = 0; j < k && !whole; j++) {
            pos_s[j] = tsafe_norm(tproj(m->os[F[j]], nr));
            pos_t[j] = tsafe_norm(tproj(m->ot[F[j]], nr));
        }
        for (int32_t j = 0; j < k; j++) {
            int32_t f = F[j], nm = 0;
            if (whole) {
                memcpy(mem, F, (size_t)k * sizeof *mem);
                nm = k;
            } else {
                for (int32_t l = 0; l < k; l++) {
                    int any = ((m->flag[f] | m->flag[F[l]]) & TRI_ANY) != 0;
                    if (any || l == j ||
                        (tdot(pos_s[j], pos_s[l]) > thres_cos && tdot(pos_t[j], pos_t[l]) > thres_cos))
                        mem[nm++] = F[l];
                }
            }
            if (nm > 1) qsort(mem, (size_t)nm, sizeof *mem, i32_cmp);
            int32_t u = 0;
            while (u < s.count && !(s.n[u] == nm && memcmp(s.buf + s.start[u], mem, (size_t)nm * sizeof *mem) == 0))
                u++;
            if (u == s.count) {
                if (!sub_reserve(&s, nm)) {
                    st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "tangents: no memory for the subgroups of a group of %d triangles", (int)k);
                    goto done;
                }
                memcpy(s.buf + s.len, mem, (size_t)nm * sizeof *mem);
                s.start[u] = (int32_t)s.len;
                s.n[u] = nm;
                s.tan[u] = eval_tangent(m, mem, nm, rep);
                s.len += nm;
                s.count++;
            }
            const int32_t *as = m->grp + 3 * (int64_t)f;
            int i = as[0] == g ? 0 : as[1] == g ? 1 : 2;
            int64_t c = 3 * (int64_t)f + i;
            m->ct[c] = s.tan[u];
            m->c_or[c] = m->g_or[g];
            m->c_set[c] = 1;
        }
    }
done:
    free(mem);
    free(pos_s);
    free(pos_t);
    free(s.buf);
    free(s.start);
    free(s.n);
    free(s.tan);
    return st;
}

/* ---- 2./7. degenerate triangles ------------------------------------------- */

/* Each corner of a degenerate triangle copies the first good corner at its
 * welded vertex (first_good is indexed by vertex, -1 if none). */
static void degenerate_corners(mk *m, int64_t *first_good)
{
    for (int32_t f = 0; f < m->nt; f++) {
        if (m->flag[f] & TRI_DEGEN) continue;
        for (int i = 0; i < 3; i++) {
            int32_t w = m->wid[3 * (int64_t)f + i];
            if (first_good[w] < 0) first_good[w] = 3 * (int64_t)f + i;
        }
    }
    for (int32_t f = 0; f < m->nt; f++) {
        if (!(m->flag[f] & TRI_DEGEN)) continue;
        for (int i = 0; i < 3; i++) {
            int64_t c = 3 * (int64_t)f + i, src = first_good[m->wid[c]];
            if (src < 0) continue;
            m->ct[c] = m->ct[src];
            m->c_or[c] = m->c_or[src];
            m->c_set[c] = m->c_set[src];
        }
    }
}

/* A unit vector perpendicular to n (any, but a fixed rule: the axis least
 * along n, projected); (1, 0, 0) when n is zero. */
static tv3 perpendicular(tv3 n)
{
    float ax = fabsf(n.x), ay = fabsf(n.y), az = fabsf(n.z);
    tv3 a = ax <= ay && ax <= az ? tv(1, 0, 0) : ay <= az ? tv(0, 1, 0) : tv(0, 0, 1);
    float l2 = tdot(n, n);
    if (!(l2 > FLT_MIN)) return tv(1, 0, 0);
    tv3 p = tsub(a, tscale(tdot(a, n) / l2, n));
    return tscale(1.0f / tlen(p), p);
}

/* ---- entry points ----------------------------------------------------------- */

static cm_status check_input(const float *pos, const float *nrm, const float *uv, int32_t n_vertices,
                             const uint32_t *indices, int64_t n_indices, cm_error *err)
{
    if (n_vertices < 0 || n_indices < 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "tangents: negative count (%d vertices, %lld indices)",
                       (int)n_vertices, (long long)n_indices);
    if (n_indices % 3 != 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, n_indices,
                       "tangents: %lld indices is not a whole number of triangles", (long long)n_indices);
    if (n_indices > INT32_MAX - 2)
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "tangents: %lld corners (at most %d)",
                       (long long)n_indices, INT32_MAX - 2);
    if (n_vertices > 0 && (!pos || !nrm || !uv))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "tangents: %s is NULL with %d vertices",
                       !pos ? "positions" : !nrm ? "normals" : "texture coordinates", (int)n_vertices);
    if (!indices && n_indices > n_vertices)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, n_vertices,
                       "tangents: %lld corners without indices but only %d vertices",
                       (long long)n_indices, (int)n_vertices);
    if (indices)
        for (int64_t c = 0; c < n_indices; c++)
            if (indices[c] >= (uint32_t)n_vertices)
                return cm_fail(err, CM_ERR_INDEX_RANGE, 0, c,
                               "tangents: index %lld (triangle %lld) is %lu, but there are %d vertices",
                               (long long)c, (long long)(c / 3), (unsigned long)indices[c], (int)n_vertices);
    for (int32_t v = 0; v < n_vertices; v++) {
        const float *p = pos + 3 * (int64_t)v, *n = nrm + 3 * (int64_t)v, *t = uv + 2 * (int64_t)v;
        const char *what = !(isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2])) ? "position"
                         : !(isfinite(n[0]) && isfinite(n[1]) && isfinite(n[2])) ? "normal"
                         : !(isfinite(t[0]) && isfinite(t[1])) ? "texture coordinate" : NULL;
        if (what)
            return cm_fail(err, CM_ERR_NONFINITE, 0, v, "tangents: vertex %d has a non-finite %s", (int)v, what);
    }
    return CM_OK;
}

static void mk_free(mk *m)
{
    free(m->weld); free(m->wid); free(m->flag); free(m->os); free(m->ot); free(m->nb);
    free(m->grp); free(m->g_rep); free(m->g_or); free(m->g_start); free(m->g_n);
    free(m->g_faces); free(m->ct); free(m->c_or); free(m->c_set);
}

/* Split count: vertices whose corners' tangents are not all bitwise equal
 * to their first corner's (first: per vertex, seen: nv bytes, zeroed). */
static void count_splits(const mk *m, const float *ctan, int64_t nc, cm_tangent_stats *stats,
                         int64_t *first, uint8_t *seen)
{
    for (int32_t v = 0; v < m->nv; v++) first[v] = -1;
    int32_t split = 0, first_split = -1;
    for (int64_t c = 0; c < nc; c++) {
        int32_t v = corner_vertex(m, c);
        if (first[v] < 0) { first[v] = c; continue; }
        if (!seen[v] && memcmp(ctan + 4 * first[v], ctan + 4 * c, 4 * sizeof(float)) != 0) {
            seen[v] = 1;
            split++;
            if (first_split < 0 || v < first_split) first_split = v;
        }
    }
    stats->n_split_vertices = split;
    stats->first_split_vertex = first_split;
}

cm_status cm_tangents_mikktspace_corners(const float *pos, const float *nrm,
                                         const float *uv, int32_t n_vertices,
                                         const uint32_t *indices, int64_t n_indices,
                                         cm_tangent_sign sign,
                                         float *corner_tangents,
                                         cm_tangent_stats *stats, cm_error *err)
{
    cm_tangent_stats local;
    if (!stats) stats = &local;
    memset(stats, 0, sizeof *stats);
    stats->first_split_vertex = -1;
    cm_status st = check_input(pos, nrm, uv, n_vertices, indices, n_indices, err);
    if (st != CM_OK) return st;
    if (n_indices > 0 && !corner_tangents)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "tangents: corner_tangents is NULL");
    mk m;
    memset(&m, 0, sizeof m);
    m.pos = pos; m.nrm = nrm; m.uv = uv; m.idx = indices; m.nv = n_vertices;
    m.nt = (int32_t)(n_indices / 3);
    stats->n_triangles = m.nt;
    if (m.nt == 0) return CM_OK;
    size_t nc = 3 * (size_t)m.nt, nt = (size_t)m.nt;
    m.weld = malloc(((size_t)n_vertices + 1) * sizeof *m.weld);
    m.wid = malloc(nc * sizeof *m.wid);
    m.flag = calloc(nt, 1);
    m.os = malloc(nt * sizeof *m.os);
    m.ot = malloc(nt * sizeof *m.ot);
    m.nb = malloc(nc * sizeof *m.nb);
    m.grp = malloc(nc * sizeof *m.grp);
    m.g_rep = malloc(nc * sizeof *m.g_rep);
    m.g_or = malloc(nc);
    m.g_start = malloc(nc * sizeof *m.g_start);
    m.g_n = malloc(nc * sizeof *m.g_n);
    m.g_faces = malloc(nc * sizeof *m.g_faces);
    m.ct = malloc(nc * sizeof *m.ct);
    m.c_or = calloc(nc, 1);
    m.c_set = calloc(nc, 1);
    int32_t *stack = malloc((2 * nc + 4) * sizeof *stack);
    int64_t *first = malloc(((size_t)n_vertices + 1) * sizeof *first);
    uint8_t *seen = calloc((size_t)n_vertices + 1, 1);
    if (!seen || !m.weld || !m.wid || !m.flag || !m.os || !m.ot || !m.nb || !m.grp || !m.g_rep || !m.g_or ||
        !m.g_start || !m.g_n || !m.g_faces || !m.ct || !m.c_or || !m.c_set || !stack || !first) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "tangents: no memory for %d triangles", (int)m.nt);
        goto done;
    }
    st = weld_vertices(&m, err);
    if (st != CM_OK) goto done;
    for (size_t c = 0; c < nc; c++) {
        m.wid[c] = m.weld[corner_vertex(&m, (int64_t)c)];
        m.nb[c] = -1;
        m.grp[c] = -1;
        m.ct[c] = tv(1, 0, 0);
    }
    for (int32_t f = 0; f < m.nt; f++) {
        tv3 p0 = vpos(&m, m.wid[3 * (int64_t)f]), p1 = vpos(&m, m.wid[3 * (int64_t)f + 1]);
        tv3 p2 = vpos(&m, m.wid[3 * (int64_t)f + 2]);
        if (teq(p0, p1) || teq(p0, p2) || teq(p1, p2)) {
            m.flag[f] = TRI_DEGEN;
            stats->n_degenerate++;
        } else {
            init_triangle(&m, f);
        }
    }
    st = build_neighbours(&m, err);
    if (st != CM_OK) goto done;
    build_groups(&m, stack);
    stats->n_groups = m.n_groups;
    /* genTangSpaceDefault's threshold, cos(180 degrees) in float: -1 */
    st = make_tspaces(&m, -1.0f, err);
    if (st != CM_OK) goto done;
    for (int32_t v = 0; v < n_vertices; v++) first[v] = -1;
    degenerate_corners(&m, first);
    for (size_t c = 0; c < nc; c++) {
        tv3 t = m.ct[c];
        int orient = m.c_or[c];
        float l2 = tdot(t, t);
        if (!m.c_set[c]) {
            stats->n_default++;
        } else if (!(l2 > 0.25f && l2 < 4.0f)) { /* zero, or not finite */
            t = perpendicular(vnrm(&m, m.wid[c]));
            stats->n_repaired++;
        }
        float w = orient ? 1.0f : -1.0f;
        if (sign == CM_TANGENT_SIGN_GLTF) w = -w;
        corner_tangents[4 * c] = t.x;
        corner_tangents[4 * c + 1] = t.y;
        corner_tangents[4 * c + 2] = t.z;
        corner_tangents[4 * c + 3] = w;
    }
    count_splits(&m, corner_tangents, (int64_t)nc, stats, first, seen);
done:
    free(seen);
    free(stack);
    free(first);
    mk_free(&m);
    return st;
}

cm_status cm_tangents_mikktspace(const float *pos, const float *nrm, const float *uv,
                                 int32_t n_vertices, const uint32_t *indices,
                                 int64_t n_indices, cm_tangent_sign sign,
                                 float *tangent_out, cm_tangent_stats *stats,
                                 cm_error *err)
{
    cm_status st = check_input(pos, nrm, uv, n_vertices, indices, n_indices, err);
    if (st != CM_OK) return st;
    if (n_vertices > 0 && !tangent_out)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "tangents: tangent_out is NULL");
    float *ct = malloc(4 * (size_t)n_indices * sizeof *ct + sizeof *ct);
    if (!ct) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "tangents: no memory for %lld corners", (long long)n_indices);
    st = cm_tangents_mikktspace_corners(pos, nrm, uv, n_vertices, indices, n_indices, sign, ct, stats, err);
    if (st == CM_OK) {
        for (int32_t v = 0; v < n_vertices; v++) {
            float *o = tangent_out + 4 * (int64_t)v;
            o[0] = 1.0f; o[1] = 0.0f; o[2] = 0.0f; o[3] = 1.0f;
        }
        /* backwards, so that each vertex ends with its first corner's */
        for (int64_t c = n_indices - 1; c >= 0; c--) {
            int64_t v = indices ? (int64_t)indices[c] : c;
            memcpy(tangent_out + 4 * v, ct + 4 * c, 4 * sizeof *ct);
        }
    }
    free(ct);
    return st;
}

cm_status cm_tangents_split(const float *pos, const float *nrm, const float *uv,
                            int32_t n_vertices, const uint32_t *indices,
                            int64_t n_indices, cm_tangent_sign sign,
                            int32_t **vertex_source, float **tangents_out,
                            uint32_t *indices_out, int32_t *n_out,
                            cm_tangent_stats *stats, cm_error *err)
{
    cm_tangent_stats local;
    if (!stats) stats = &local;
    if (vertex_source) *vertex_source = NULL;
    if (tangents_out) *tangents_out = NULL;
    if (n_out) *n_out = 0;
    if (!vertex_source || !tangents_out || !n_out || (n_indices > 0 && !indices_out))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "tangents: NULL output of cm_tangents_split");
    cm_status st = check_input(pos, nrm, uv, n_vertices, indices, n_indices, err);
    if (st != CM_OK) return st;
    float *ct = malloc(4 * (size_t)n_indices * sizeof *ct + sizeof *ct);
    if (!ct) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "tangents: no memory for %lld corners", (long long)n_indices);
    st = cm_tangents_mikktspace_corners(pos, nrm, uv, n_vertices, indices, n_indices, sign, ct, stats, err);
    if (st != CM_OK) { free(ct); return st; }
    int32_t *src = NULL, *next = NULL;
    float *tan = NULL;
    int64_t n = n_vertices;
    /* at most one output vertex per corner beyond the inputs */
    int64_t max_out = (int64_t)n_vertices + n_indices;
    if (max_out > INT32_MAX) max_out = INT32_MAX;
    src = malloc((size_t)max_out * sizeof *src + sizeof *src);
    next = malloc((size_t)max_out * sizeof *next + sizeof *next);
    tan = malloc(4 * (size_t)max_out * sizeof *tan + sizeof *tan);
    if (!src || !next || !tan) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "tangents: no memory to split %d vertices", (int)n_vertices);
        goto fail;
    }
    for (int32_t v = 0; v < n_vertices; v++) {
        src[v] = v;
        next[v] = -1;
        float *o = tan + 4 * (int64_t)v;
        o[0] = 1.0f; o[1] = 0.0f; o[2] = 0.0f; o[3] = 1.0f;
    }
    {
        uint8_t *used = calloc((size_t)n_vertices + 1, 1);
        if (!used) {
            st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "tangents: no memory to split %d vertices", (int)n_vertices);
            goto fail;
        }
        for (int64_t c = 0; c < n_indices; c++) {
            int32_t v = indices ? (int32_t)indices[c] : (int32_t)c;
            const float *t = ct + 4 * c;
            if (!used[v]) {
                used[v] = 1;
                memcpy(tan + 4 * (int64_t)v, t, 4 * sizeof *t);
                indices_out[c] = (uint32_t)v;
                continue;
            }
            /* v's copies form a list v -> next[v] -> ...; find one with t */
            int32_t k = v, last = v;
            while (k >= 0 && memcmp(tan + 4 * (int64_t)k, t, 4 * sizeof *t) != 0) { last = k; k = next[k]; }
            if (k < 0) {
                if (n >= INT32_MAX) {
                    free(used);
                    st = cm_fail(err, CM_ERR_UNSUPPORTED, 0, c, "tangents: splitting passes %d vertices", INT32_MAX);
                    goto fail;
                }
                k = (int32_t)n++;
                src[k] = v;
                next[k] = -1;
                next[last] = k;
                memcpy(tan + 4 * (int64_t)k, t, 4 * sizeof *t);
            }
            indices_out[c] = (uint32_t)k;
        }
        free(used);
    }
    free(next);
    free(ct);
    *vertex_source = src;
    *tangents_out = tan;
    *n_out = (int32_t)n;
    return CM_OK;
fail:
    free(src);
    free(next);
    free(tan);
    free(ct);
    return st;
}
