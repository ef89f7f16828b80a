/* test_bridges.c - bridges on straight sides (core/disk/bridges.c and their
 * handling in boundary.c / pipeline.c).
 *
 * The mesh: a bumpy 7 x 4 grid strip with a pocket hung below one bottom
 * edge (a, b): boundary a -> s1 -> s2 -> b, faces (a, s1, s2) and
 * (a, s2, b), so that a-b and a-s2 become interior edges between boundary
 * vertices (bridges; s1 is an ear), and an ear e above one top edge. On a
 * straight side each of these regions would have its whole outline on one
 * line. Checked: cm_bridges_find finds exactly those edges (and not when a
 * corner is in the pocket), cm_bridges_split keeps the halfedge structure
 * consistent, and disk, rectangle (given and automatic corners) and
 * natural maps succeed with the split edges in the output: a conforming
 * mesh (each edge in at most two faces, the boundary loop unchanged), no
 * flipped or collapsed face, the boundary on the circle or on straight
 * sides with right corners (1e-9), split vertices at 3D midpoints, the same
 * bytes twice, and a glTF round trip with the extra vertices and faces. A
 * user polygon that leaves the ear on a side is still refused, naming it.
 * With the ear raised to 28 degrees (test_ear_cut), cm_ears_cut (ears.h)
 * takes it out of the solver: the surgery keeps the halfedges consistent,
 * and the disk and rectangle maps pass the same checks with one ear cut.
 */
#include "angles.h"
#include "bridges.h"
#include "ears.h"
#include "circlemap.h"
#include "circlemap_gltf.h"
#include "testlib.h"
#include "tri.h"
#include <stdint.h>
#include <string.h>

enum { NX = 7, NY = 4 };

typedef struct strip {
    double pos[3 * 64];
    int32_t tri[3 * 128];
    int32_t nv, nf;
    int32_t a, b, s1, s2, t4, t5, e; /* the pocket's and the top ear's vertices */
    int32_t corners[4];
} strip;

static int32_t add_v(strip *s, double x, double y)
{
    double *p = s->pos + 3 * s->nv;
    p[0] = x;
    p[1] = y;
    p[2] = 0.15 * sin(1.3 * x) * cos(0.9 * y); /* not planar: the map is not the identity */
    return s->nv++;
}

static void add_f(strip *s, int32_t u, int32_t v, int32_t w)
{
    s->tri[3 * s->nf] = u;
    s->tri[3 * s->nf + 1] = v;
    s->tri[3 * s->nf + 2] = w;
    s->nf++;
}

/* ear_height: how far the top ear e stands above its edge (0.4: a
 * 106-degree ear; 2.0: a 28-degree one, which ears.h cuts off). */
static void make_strip(strip *s, double ear_height)
{
    memset(s, 0, sizeof *s);
    for (int j = 0; j < NY; j++)
        for (int i = 0; i < NX; i++) add_v(s, i, j);
    for (int j = 0; j + 1 < NY; j++)
        for (int i = 0; i + 1 < NX; i++) {
            int32_t A = j * NX + i, B = A + 1, C = A + NX + 1, D = A + NX;
            if ((i + j) % 2 == 0) { add_f(s, A, B, C); add_f(s, A, C, D); }
            else { add_f(s, A, B, D); add_f(s, B, C, D); }
        }
    s->a = 2;
    s->b = 3;
    s->s1 = add_v(s, 2.33, -0.35);
    s->s2 = add_v(s, 2.67, -0.35);
    add_f(s, s->a, s->s1, s->s2);
    add_f(s, s->a, s->s2, s->b);
    s->t4 = (NY - 1) * NX + 4;
    s->t5 = s->t4 + 1;
    s->e = add_v(s, 4.5, NY - 1 + ear_height);
    add_f(s, s->t5, s->e, s->t4);
    s->corners[0] = 0;
    s->corners[1] = NX - 1;
    s->corners[2] = NY * NX - 1;
    s->corners[3] = (NY - 1) * NX;
}

static int same_edge(int32_t u, int32_t v, int32_t x, int32_t y)
{
    return (u == x && v == y) || (u == y && v == x);
}

static int faces_at(const strip *s, int32_t v)
{
    int n = 0;
    for (int32_t c = 0; c < 3 * s->nf; c++) n += s->tri[c] == v;
    return n;
}

static int adjacent(const strip *s, int32_t u, int32_t v)
{
    for (int32_t f = 0; f < s->nf; f++) {
        const int32_t *t = s->tri + 3 * f;
        if ((t[0] == u || t[1] == u || t[2] == u) && (t[0] == v || t[1] == v || t[2] == v)) return 1;
    }
    return 0;
}

/* Halfedge twins of a triangle list by brute force (small meshes). */
static void twins(const int32_t *tri, int32_t nf, int32_t *twin)
{
    for (int32_t h = 0; h < 3 * nf; h++) {
        twin[h] = -1;
        int32_t u = tri[h], v = tri[cm_next(h)];
        for (int32_t g = 0; g < 3 * nf; g++)
            if (tri[g] == v && tri[cm_next(g)] == u) twin[h] = g;
    }
}

/* Rows of a rectangle with the strip's grid corners (or s1 as a corner
 * instead of corner 0 when s1_corner), or natural rows. */
static void rows(const strip *s, int kind, uint8_t *vk, double *vt)
{
    int32_t tw[3 * 128];
    twins(s->tri, s->nf, tw);
    uint8_t bd[64] = {0};
    for (int32_t h = 0; h < 3 * s->nf; h++)
        if (tw[h] < 0) bd[s->tri[h]] = 1;
    for (int32_t v = 0; v < s->nv; v++) {
        vk[v] = CM_VROW_EQUAL;
        vt[v] = 2 * M_PI;
        if (!bd[v]) continue;
        if (kind == 2) { vk[v] = CM_VROW_AT_MOST; continue; }
        vt[v] = M_PI;
    }
    for (int j = 0; j < 4; j++) vt[s->corners[j]] = M_PI / 2;
    if (kind == 1) { vt[s->corners[0]] = M_PI; vt[s->s1] = M_PI / 2; }
}

/* The strip as a solver triangulation (twins tw, 3D lengths) with room for
 * n edge splits. NULL on failure. */
static cm_tri *strip_tri(const strip *s, const int32_t *tw, int32_t n)
{
    cm_tri *t = cm_tri_create(s->nv, s->nf, s->nv + n, s->nf + 2 * n);
    if (!t) return NULL;
    memcpy(t->tri, s->tri, 3 * sizeof(int32_t) * (size_t)s->nf);
    memcpy(t->twin, tw, 3 * sizeof(int32_t) * (size_t)s->nf);
    for (int32_t h = 0; h < 3 * s->nf; h++)
        t->len[h] = cm_dist3(s->pos + 3 * t->tri[h], s->pos + 3 * t->tri[cm_next(h)]);
    return t;
}

static void test_find_and_split(void)
{
    strip s;
    make_strip(&s, 0.4);
    int32_t tw[3 * 128];
    twins(s.tri, s.nf, tw);
    uint8_t vk[64];
    double vt[64];
    int32_t *out = NULL, n = -1;

    /* rectangle with the grid corners: a-b, a-s2 and the ear chord t4-t5 */
    rows(&s, 0, vk, vt);
    CHECK_EQ_INT(cm_bridges_find(s.tri, tw, s.nf, s.nv, vk, vt, -1, 2e-3, &out, &n, NULL), CM_OK);
    CHECK_EQ_INT(n, 3);
    int found_ab = 0, found_as2 = 0, found_t = 0;
    for (int32_t k = 0; k < n; k++) {
        int32_t h = out[k], u = s.tri[h], v = s.tri[cm_next(h)];
        CHECK(tw[h] > h); /* the smaller halfedge of the edge */
        if (k) CHECK(out[k] > out[k - 1]);
        found_ab += same_edge(u, v, s.a, s.b);
        found_as2 += same_edge(u, v, s.a, s.s2);
        found_t += same_edge(u, v, s.t4, s.t5);
    }
    CHECK(found_ab == 1 && found_as2 == 1 && found_t == 1);

    /* the same cut as a split triangulation */
    cm_tri *t = strip_tri(&s, tw, n);
    CHECK(t != NULL);
    if (t) {
        int32_t src[128 + 6];
        for (int32_t f = 0; f < s.nf; f++) src[f] = 1000 + f;
        int32_t he[3];
        memcpy(he, out, sizeof he);
        CHECK_EQ_INT(cm_bridges_split(t, he, n, src, NULL), CM_OK);
        CHECK_EQ_INT(t->nv, s.nv + 3);
        CHECK_EQ_INT(t->nf, s.nf + 6);
        int consistent = 1;
        for (int32_t h = 0; h < 3 * t->nf; h++) {
            int32_t g = t->twin[h];
            if (g >= 0 && (t->twin[g] != h || t->tri[g] != t->tri[cm_next(h)] ||
                           fabs(t->len[g] - t->len[h]) > 1e-14))
                consistent = 0;
        }
        CHECK(consistent);
        for (int32_t f = 0; f < t->nf; f++) CHECK(src[f] >= 1000 && src[f] < 1000 + s.nf);
        /* split k is between the endpoints of out[k], at its middle: the
         * new edges to the endpoints are half the old length */
        for (int32_t k = 0; k < n; k++) {
            int32_t v = s.nv + k, pa = t->split_a[v], pb = t->split_b[v];
            CHECK(same_edge(pa, pb, s.tri[out[k]], s.tri[cm_next(out[k])]));
            double full = cm_dist3(s.pos + 3 * pa, s.pos + 3 * pb);
            for (int32_t h = 0; h < 3 * t->nf; h++)
                if (t->tri[h] == v && (t->tri[cm_next(h)] == pa || t->tri[cm_next(h)] == pb))
                    CHECK_NEAR(t->len[h], 0.5 * full, 1e-14);
        }
        /* with the bridges split, nothing is left to split */
        uint8_t vk2[80];
        double vt2[80];
        memcpy(vk2, vk, (size_t)s.nv);
        memcpy(vt2, vt, (size_t)s.nv * sizeof *vt2);
        for (int32_t v = s.nv; v < t->nv; v++) { vk2[v] = CM_VROW_EQUAL; vt2[v] = 2 * M_PI; }
        int32_t *o2 = NULL, n2 = -1;
        CHECK_EQ_INT(cm_bridges_find(t->tri, t->twin, t->nf, t->nv, vk2, vt2, -1, 2e-3, &o2, &n2, NULL), CM_OK);
        CHECK_EQ_INT(n2, 0);
        free(o2);
    }
    cm_tri_free(t);
    free(out);

    /* a corner on s1 makes the pocket a proper polygon: only t4-t5 left */
    rows(&s, 1, vk, vt);
    CHECK_EQ_INT(cm_bridges_find(s.tri, tw, s.nf, s.nv, vk, vt, -1, 2e-3, &out, &n, NULL), CM_OK);
    CHECK_EQ_INT(n, 1);
    if (n == 1) CHECK(same_edge(s.tri[out[0]], s.tri[cm_next(out[0])], s.t4, s.t5));
    free(out);

    /* natural: every boundary vertex is free */
    rows(&s, 2, vk, vt);
    CHECK_EQ_INT(cm_bridges_find(s.tri, tw, s.nf, s.nv, vk, vt, -1, 2e-3, &out, &n, NULL), CM_OK);
    CHECK_EQ_INT(n, 0);
    free(out);

    /* a square of two triangles, four corners: the diagonal needs theta 0 */
    int32_t sq[6] = {0, 1, 2, 0, 2, 3}, stw[6];
    twins(sq, 2, stw);
    uint8_t sk[4] = {CM_VROW_EQUAL, CM_VROW_EQUAL, CM_VROW_EQUAL, CM_VROW_EQUAL};
    double st[4] = {M_PI / 2, M_PI / 2, M_PI / 2, M_PI / 2};
    CHECK_EQ_INT(cm_bridges_find(sq, stw, 2, 4, sk, st, -1, 2e-3, &out, &n, NULL), CM_OK);
    CHECK_EQ_INT(n, 1);
    if (n == 1) CHECK(same_edge(sq[out[0]], sq[cm_next(out[0])], 0, 2));
    free(out);
    /* ... but not with a free corner */
    sk[1] = CM_VROW_AT_MOST;
    st[1] = 2 * M_PI;
    CHECK_EQ_INT(cm_bridges_find(sq, stw, 2, 4, sk, st, -1, 2e-3, &out, &n, NULL), CM_OK);
    CHECK_EQ_INT(n, 0);
    free(out);
}

/* The output triangles are a conforming disk with the input's boundary. */
static void check_conforming(const cm_result *r)
{
    size_t nv = cm_result_vertex_count(r), nf = cm_result_triangle_count(r), nb = 0;
    const int32_t *tri = cm_result_triangles(r);
    const int32_t *loop = cm_result_boundary_loop(r, &nb);
    int32_t *tw = malloc(3 * nf * sizeof *tw);
    if (!tw) { CHECK(0); return; }
    int dup = 0;
    for (size_t h = 0; h < 3 * nf; h++) {
        tw[h] = -1;
        int32_t u = tri[h], v = tri[cm_next((int32_t)h)];
        for (size_t g = 0; g < 3 * nf; g++) {
            if (g != h && tri[g] == u && tri[cm_next((int32_t)g)] == v) dup++;
            if (tri[g] == v && tri[cm_next((int32_t)g)] == u) tw[h] = (int32_t)g;
        }
    }
    CHECK_EQ_INT(dup, 0); /* each directed edge once: manifold, oriented */
    size_t nbh = 0;
    int on_loop = 1;
    for (size_t h = 0; h < 3 * nf; h++) {
        if (tw[h] >= 0) continue;
        nbh++;
        int32_t u = tri[h], v = tri[cm_next((int32_t)h)];
        int ok = 0;
        for (size_t i = 0; i < nb; i++)
            if (loop[i] == u && loop[(i + 1) % nb] == v) ok = 1;
        on_loop &= ok; /* no T-junction: every boundary halfedge is on the loop */
    }
    CHECK_EQ_INT(nbh, nb);
    CHECK(on_loop);
    int in_loop = 0;
    for (size_t i = 0; i < nb; i++) in_loop += (size_t)loop[i] >= nv - (size_t)cm_result_stats(r)->edges_split;
    CHECK_EQ_INT(in_loop, 0); /* split vertices are interior */
    free(tw);
}

static double uv_area(const double *uv, const int32_t *t)
{
    const double *a = uv + 2 * t[0], *b = uv + 2 * t[1], *c = uv + 2 * t[2];
    return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
}

/* Boundary vertices between consecutive corners on one line, corners at
 * right angles; tolerances relative to the layout's diameter. */
static void check_rectangle(const cm_result *r, const int64_t corner[4])
{
    const double *uv = cm_result_uv(r);
    size_t nb = 0;
    const int32_t *loop = cm_result_boundary_loop(r, &nb);
    int ci[4], nc = 0;
    for (size_t i = 0; i < nb; i++)
        for (int j = 0; j < 4; j++)
            if (loop[i] == corner[j] && nc < 4) ci[nc++] = (int)i;
    CHECK_EQ_INT(nc, 4);
    if (nc != 4) return;
    double diam = 0;
    for (size_t i = 0; i < nb; i++)
        for (size_t k = 0; k < nb; k++)
            diam = fmax(diam, hypot(uv[2 * loop[i]] - uv[2 * loop[k]], uv[2 * loop[i] + 1] - uv[2 * loop[k] + 1]));
    double off = 0, cosmax = 0;
    for (int j = 0; j < 4; j++) {
        const double *p = uv + 2 * loop[ci[j]], *q = uv + 2 * loop[ci[(j + 1) % 4]];
        const double *o = uv + 2 * loop[ci[(j + 2) % 4]];
        double dx = q[0] - p[0], dy = q[1] - p[1], L = hypot(dx, dy);
        for (size_t i = (size_t)ci[j]; i != (size_t)ci[(j + 1) % 4]; i = (i + 1) % nb) {
            const double *x = uv + 2 * loop[i];
            off = fmax(off, fabs(dx * (x[1] - p[1]) - dy * (x[0] - p[0])) / L);
        }
        double ex = o[0] - q[0], ey = o[1] - q[1];
        cosmax = fmax(cosmax, fabs(dx * ex + dy * ey) / (L * hypot(ex, ey)));
    }
    CHECK_LE(off, 1e-9 * diam);
    CHECK_LE(cosmax, 1e-9);
}

/* Options for boundary kind on the strip, with its four corners (each
 * with value) in c when corners != 0. */
static cm_options strip_options(const strip *s, cm_boundary_kind kind, int corners, double value,
                                cm_corner c[4])
{
    cm_options o;
    memset(&o, 0, sizeof o);
    o.boundary = kind;
    if (corners) {
        memset(c, 0, 4 * sizeof *c);
        for (int j = 0; j < 4; j++) { c[j].vertex.index = s->corners[j]; c[j].value = value; }
        o.corners = c;
        o.corner_count = 4;
    }
    return o;
}

static void check_map(const strip *s, cm_boundary_kind kind, int given_corners, int64_t expect_splits,
                      int64_t expect_cuts)
{
    cm_mesh *m = NULL;
    cm_error err;
    CHECK_EQ_INT(cm_mesh_create(s->pos, (size_t)s->nv, s->tri, (size_t)s->nf, &m, &err), CM_OK);
    if (!m) return;
    cm_corner c[4];
    cm_options o = strip_options(s, kind, given_corners, 0.0, c);
    char *bytes[2] = {NULL, NULL};
    size_t len[2] = {0, 0};
    for (int run = 0; run < 2; run++) {
        cm_result *r = NULL;
        cm_status st = cm_parameterize(m, &o, &r, &err);
        CHECK_EQ_INT(st, CM_OK);
        if (st != CM_OK) { fprintf(stderr, "%s: %s\n", cm_boundary_name(kind), err.message); break; }
        const cm_stats *S = cm_result_stats(r);
        if (run == 0) {
            printf("strip %-9s%s ears_cut %lld edges_split %lld (ears %lld) solver splits %lld | QC mean %.4f max %.4g | "
                   "flips %lld collapsed %lld | minangle %.3g deg | layout %.1e\n",
                   cm_boundary_name(kind), given_corners ? " (given corners)" : "", (long long)S->ears_cut,
                   (long long)S->edges_split,
                   (long long)S->ears_split, (long long)S->intrinsic_splits, S->qc_mean, S->qc_max,
                   (long long)S->flipped_faces, (long long)S->collapsed_faces, S->min_uv_angle * 180 / M_PI,
                   S->layout_residual);
            if (expect_splits == -2) {
                /* disk: a-b and every ear's opposite edge, but for ears next
                 * to the removed vertex (free to turn) */
                expect_splits = 1;
                for (int32_t v = 0; v < s->nv; v++)
                    expect_splits += faces_at(s, v) == 1 && !adjacent(s, v, (int32_t)S->disk_removed_vertex);
            }
            if (expect_splits >= 0) CHECK_EQ_INT(S->edges_split, expect_splits);
            CHECK_EQ_INT(S->ears_cut, expect_cuts);
            CHECK_EQ_INT(cm_result_vertex_count(r), (size_t)s->nv + (size_t)S->edges_split);
            CHECK_EQ_INT(cm_result_triangle_count(r), (size_t)s->nf + 2 * (size_t)S->edges_split);
            CHECK_EQ_INT(S->flipped_faces, 0);
            CHECK_EQ_INT(S->collapsed_faces, 0);
            CHECK(S->theta_min > 0 && S->theta_max < M_PI);
            CHECK_LE(S->qp_primal_residual, 1e-9);
            CHECK_LE(S->layout_residual, 1e-9);
            check_conforming(r);
            const double *uv = cm_result_uv(r);
            const int32_t *tri = cm_result_triangles(r);
            double amin = INFINITY;
            for (size_t f = 0; f < cm_result_triangle_count(r); f++) amin = fmin(amin, uv_area(uv, tri + 3 * f));
            CHECK(amin > 0);
            /* every split edge is a-b or the edge opposite an ear */
            const int32_t *par = cm_result_split_parents(r);
            for (int64_t k = 0; k < S->edges_split; k++) {
                int ok = same_edge(par[2 * k], par[2 * k + 1], s->a, s->b);
                for (int32_t f = 0; f < s->nf && !ok; f++)
                    for (int i = 0; i < 3; i++) {
                        int32_t v = s->tri[3 * f + i];
                        if (faces_at(s, v) == 1 &&
                            same_edge(par[2 * k], par[2 * k + 1], s->tri[3 * f + (i + 1) % 3], s->tri[3 * f + (i + 2) % 3]))
                            ok = 1;
                    }
                CHECK(ok);
            }
            if (kind == CM_BOUNDARY_DISK) {
                size_t nb = 0;
                const int32_t *loop = cm_result_boundary_loop(r, &nb);
                double e = 0;
                for (size_t i = 0; i < nb; i++) e = fmax(e, fabs(hypot(uv[2 * loop[i]], uv[2 * loop[i] + 1]) - 1));
                CHECK_LE(e, 1e-9);
            }
            if (kind == CM_BOUNDARY_RECTANGLE) check_rectangle(r, S->corner_vertices);
        }
        CHECK_EQ_INT(cm_obj_write(m, r, &bytes[run], &len[run], &err), CM_OK);
        if (run == 0 && bytes[0] && S->edges_split > 0) {
            /* the first split vertex's v line is the midpoint of its parents */
            const int32_t *par = cm_result_split_parents(r);
            const char *p = bytes[0];
            for (int32_t i = 0; i <= s->nv && p; i++) p = strstr(p + 1, "\nv ");
            double x, y, z;
            CHECK(p && sscanf(p, "\nv %lf %lf %lf", &x, &y, &z) == 3);
            if (p) {
                const double *pa = s->pos + 3 * par[0], *pb = s->pos + 3 * par[1];
                CHECK_NEAR(x, 0.5 * (pa[0] + pb[0]), 1e-15);
                CHECK_NEAR(y, 0.5 * (pa[1] + pb[1]), 1e-15);
                CHECK_NEAR(z, 0.5 * (pa[2] + pb[2]), 1e-15);
            }
        }
        cm_result_free(r);
    }
    if (bytes[0] && bytes[1]) CHECK(len[0] == len[1] && memcmp(bytes[0], bytes[1], len[0]) == 0);
    free(bytes[0]);
    free(bytes[1]);
    cm_mesh_free(m);
}

/* A sharp ear (28 degrees) on the top side: cm_ears_cut replaces its two
 * half faces (after the split of its edge t4-t5 at m) by one face
 * (t5, m, t4)-like with the edge t4-t5 on the boundary, keeping the
 * halfedges consistent; the disk and rectangle maps then put e on its side
 * (the full checks of check_map, with one ear cut), the natural map cuts
 * nothing. */
static void test_ear_cut(void)
{
    strip s;
    make_strip(&s, 2.0);
    int32_t tw[3 * 128];
    twins(s.tri, s.nf, tw);
    uint8_t vk[80];
    double vt[80];
    rows(&s, 0, vk, vt);
    int32_t *out = NULL, n = -1;
    CHECK_EQ_INT(cm_bridges_find(s.tri, tw, s.nf, s.nv, vk, vt, -1, 2e-3, &out, &n, NULL), CM_OK);
    cm_tri *t = n == 3 ? strip_tri(&s, tw, n) : NULL;
    CHECK(t != NULL);
    if (t) {
        CHECK_EQ_INT(cm_bridges_split(t, out, n, NULL, NULL), CM_OK);
        for (int32_t v = s.nv; v < t->nv; v++) { vk[v] = CM_VROW_EQUAL; vt[v] = 2 * M_PI; }
        int32_t nf0 = t->nf, m = -1;
        for (int32_t v = s.nv; v < t->nv; v++)
            if (same_edge(t->split_a[v], t->split_b[v], s.t4, s.t5)) m = v;
        CHECK(m >= 0);
        cm_ear_cut *cuts = NULL;
        int32_t nc = -1;
        CHECK_EQ_INT(cm_ears_cut(t, vk, vt, CM_EAR_CUT_ANGLE, &cuts, &nc, NULL), CM_OK);
        CHECK_EQ_INT(nc, 1);
        if (nc == 1) {
            CHECK_EQ_INT(cuts[0].v, s.e);
            CHECK_EQ_INT(cuts[0].x, m);
            CHECK(same_edge(cuts[0].a, cuts[0].b, s.t4, s.t5));
        }
        CHECK_EQ_INT(t->nf, nf0 - 1);
        int consistent = 1, at_e = 0, boundary_ab = 0;
        for (int32_t h = 0; h < 3 * t->nf; h++) {
            int32_t g = t->twin[h];
            if (g >= 0 && (t->twin[g] != h || t->tri[g] != t->tri[cm_next(h)] || fabs(t->len[g] - t->len[h]) > 1e-14))
                consistent = 0;
            at_e += t->tri[h] == s.e;
            if (g < 0 && same_edge(t->tri[h], t->tri[cm_next(h)], s.t4, s.t5)) {
                boundary_ab++;
                /* the new side has the 60-degree angle at m */
                double la = t->len[cm_next(h)], lb = t->len[cm_prev(h)];
                CHECK_NEAR(t->len[h], sqrt(la * la + lb * lb - la * lb), 1e-14);
            }
        }
        CHECK(consistent);
        CHECK_EQ_INT(at_e, 0);
        CHECK_EQ_INT(boundary_ab, 1);
        free(cuts);
    }
    cm_tri_free(t);
    free(out);
    check_map(&s, CM_BOUNDARY_NATURAL, 0, 0, 0);
    check_map(&s, CM_BOUNDARY_DISK, 0, -2, 1);
    check_map(&s, CM_BOUNDARY_RECTANGLE, 1, 3, 1);
}

/* ---- glTF round trip ---------------------------------------------------- */

static void b64(const unsigned char *in, size_t n, char *out)
{
    static const char *tab = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    size_t o = 0;
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = (uint32_t)in[i] << 16;
        if (i + 1 < n) v |= (uint32_t)in[i + 1] << 8;
        if (i + 2 < n) v |= in[i + 2];
        out[o++] = tab[(v >> 18) & 63];
        out[o++] = tab[(v >> 12) & 63];
        out[o++] = i + 1 < n ? tab[(v >> 6) & 63] : '=';
        out[o++] = i + 2 < n ? tab[v & 63] : '=';
    }
    out[o] = 0;
}

/* The strip as a .gltf with a data: URI buffer, mapped to a rectangle with
 * the grid corners: the written document has the extra vertices in every
 * attribute and the extra triangles in its indices, and reads back as a
 * valid disk of that size. */
static void test_gltf_round_trip(const strip *s)
{
    size_t pb = 12 * (size_t)s->nv, ib = 12 * (size_t)s->nf;
    unsigned char *bin = malloc(pb + ib);
    char *uri = malloc(4 * ((pb + ib + 2) / 3) + 1), *doc = malloc(4 * (pb + ib) + 2048);
    if (!bin || !uri || !doc) { free(bin); free(uri); free(doc); CHECK(0); return; }
    float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
    for (int32_t v = 0; v < s->nv; v++)
        for (int k = 0; k < 3; k++) {
            float x = (float)s->pos[3 * v + k];
            memcpy(bin + 12 * (size_t)v + 4 * (size_t)k, &x, 4);
            lo[k] = fminf(lo[k], x);
            hi[k] = fmaxf(hi[k], x);
        }
    for (int32_t i = 0; i < 3 * s->nf; i++) {
        uint32_t x = (uint32_t)s->tri[i];
        memcpy(bin + pb + 4 * (size_t)i, &x, 4);
    }
    b64(bin, pb + ib, uri);
    int n = sprintf(doc,
        "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1}]}],"
        "\"buffers\":[{\"byteLength\":%zu,\"uri\":\"data:application/octet-stream;base64,%s\"}],"
        "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":%zu},"
        "{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%zu}],"
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":%d,\"type\":\"VEC3\","
        "\"min\":[%.9g,%.9g,%.9g],\"max\":[%.9g,%.9g,%.9g]},"
        "{\"bufferView\":1,\"componentType\":5125,\"count\":%d,\"type\":\"SCALAR\"}]}",
        pb + ib, uri, pb, pb, ib, (int)s->nv, lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], 3 * (int)s->nf);
    cm_gltf *d = NULL;
    cm_mesh *m = NULL;
    cm_error err;
    cm_status st = cm_gltf_read(doc, (size_t)n, NULL, &d, &m, &err);
    CHECK_EQ_INT(st, CM_OK);
    if (st != CM_OK) fprintf(stderr, "gltf read: %s\n", err.message);
    cm_result *r = NULL;
    if (m) {
        cm_corner c[4];
        cm_options o = strip_options(s, CM_BOUNDARY_RECTANGLE, 1, 0.0, c);
        CHECK_EQ_INT(cm_parameterize(m, &o, &r, &err), CM_OK);
    }
    if (r) {
        int64_t ns = cm_result_stats(r)->edges_split;
        CHECK_EQ_INT(ns, 3);
        for (int binary = 0; binary <= 1; binary++) {
            char *out = NULL;
            size_t len = 0;
            st = cm_gltf_write(d, m, r, binary, &out, &len, &err);
            CHECK_EQ_INT(st, CM_OK);
            if (st != CM_OK) { fprintf(stderr, "gltf write: %s\n", err.message); continue; }
            cm_gltf *d2 = NULL;
            cm_mesh *m2 = NULL;
            CHECK_EQ_INT(cm_gltf_read(out, len, NULL, &d2, &m2, &err), CM_OK);
            if (m2) {
                CHECK_EQ_INT(cm_mesh_vertex_count(m2), (size_t)s->nv + (size_t)ns);
                CHECK_EQ_INT(cm_mesh_triangle_count(m2), (size_t)s->nf + 2 * (size_t)ns);
                /* conforming: it is a valid disk again, and maps */
                cm_result *r2 = NULL;
                CHECK_EQ_INT(cm_parameterize(m2, NULL, &r2, &err), CM_OK);
                cm_result_free(r2);
                const double *p2 = cm_mesh_positions(m2);
                const int32_t *par = cm_result_split_parents(r);
                for (int64_t k = 0; k < ns; k++)
                    for (int c = 0; c < 3; c++)
                        CHECK_NEAR(p2[3 * (s->nv + k) + c],
                                   (float)(0.5 * ((double)(float)s->pos[3 * par[2 * k] + c] +
                                                  (double)(float)s->pos[3 * par[2 * k + 1] + c])), 0.0);
            }
            cm_gltf_free(d2);
            cm_mesh_free(m2);
            free(out);
        }
    }
    cm_result_free(r);
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(bin);
    free(uri);
    free(doc);
}

int main(void)
{
    test_find_and_split();
    strip s;
    make_strip(&s, 0.4);
    check_map(&s, CM_BOUNDARY_NATURAL, 0, 0, 0);
    check_map(&s, CM_BOUNDARY_DISK, 0, -2, 0);
    check_map(&s, CM_BOUNDARY_RECTANGLE, 1, 3, 0);
    check_map(&s, CM_BOUNDARY_RECTANGLE, 0, -1, 0);
    test_ear_cut();
    test_gltf_round_trip(&s);

    /* A user polygon with the ear s1 on a side: refused, naming it. */
    cm_mesh *m = NULL;
    cm_error err;
    CHECK_EQ_INT(cm_mesh_create(s.pos, (size_t)s.nv, s.tri, (size_t)s.nf, &m, &err), CM_OK);
    if (m) {
        cm_corner c[4];
        cm_options o = strip_options(&s, CM_BOUNDARY_POLYGON, 1, 90.0, c);
        cm_result *r = NULL;
        CHECK_EQ_INT(cm_parameterize(m, &o, &r, &err), CM_ERR_INFEASIBLE);
        CHECK(err.index == s.s1 || err.index == s.e);
        CHECK(strstr(err.message, "ear") != NULL);
        cm_result_free(r);
    }
    cm_mesh_free(m);
    return cm_test_finish("bridges");
}
