/* test_cut_graph.c - tests of core/atlas/cut_graph.c: meshes of known
 * topology generated here (torus grids, a genus-3 slab, an annulus, a
 * plate with 3 holes, a cylinder, a subdivided octahedron with terminals,
 * a plain disk) are cut, and the result is checked by an independent
 * edge count: one component, one boundary loop, Euler characteristic 1,
 * every face kept with its corners mapping back to the input's, one copy
 * of each vertex per wedge, generators = 2g and holes joined = b - 1, the
 * cut length within geometric bounds (meridian plus equator of the torus,
 * the gap between the loops of an annulus, ...). Plus refusals with their
 * index, determinism, a 100K-face timing (printed, not asserted) and, with
 * CM_SHARED_MESHES, 3holes.obj and halftunnel.obj. */
#include "testlib.h"
#include "circlemap.h"
#include "mesh.h"
#include "cut_graph.h"
#include <stdint.h>
#include <string.h>
#include <time.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- a growing mesh -------------------------------------------------------- */

typedef struct tmesh {
    int32_t nv, nf, capv, capf;
    double *pos;
    int32_t *tri;
} tmesh;

static int32_t add_v(tmesh *m, double x, double y, double z)
{
    if (m->nv == m->capv) {
        m->capv = m->capv ? 2 * m->capv : 64;
        m->pos = realloc(m->pos, 3 * (size_t)m->capv * sizeof *m->pos);
    }
    m->pos[3 * m->nv] = x;
    m->pos[3 * m->nv + 1] = y;
    m->pos[3 * m->nv + 2] = z;
    return m->nv++;
}

static void add_t(tmesh *m, int32_t a, int32_t b, int32_t c)
{
    if (m->nf == m->capf) {
        m->capf = m->capf ? 2 * m->capf : 64;
        m->tri = realloc(m->tri, 3 * (size_t)m->capf * sizeof *m->tri);
    }
    m->tri[3 * m->nf] = a;
    m->tri[3 * m->nf + 1] = b;
    m->tri[3 * m->nf + 2] = c;
    m->nf++;
}

/* Two triangles, turned so that their normal agrees with n. */
static void add_quad(tmesh *m, int32_t a, int32_t b, int32_t c, int32_t d, double nx, double ny, double nz)
{
    const double *pa = m->pos + 3 * a, *pb = m->pos + 3 * b, *pc = m->pos + 3 * c;
    double u[3], v[3];
    for (int k = 0; k < 3; k++) {
        u[k] = pb[k] - pa[k];
        v[k] = pc[k] - pa[k];
    }
    double cx = u[1] * v[2] - u[2] * v[1], cy = u[2] * v[0] - u[0] * v[2], cz = u[0] * v[1] - u[1] * v[0];
    if (cx * nx + cy * ny + cz * nz < 0) {
        int32_t t = b;
        b = d;
        d = t;
    }
    add_t(m, a, b, c);
    add_t(m, a, c, d);
}

static void tmesh_free(tmesh *m)
{
    free(m->pos);
    free(m->tri);
    memset(m, 0, sizeof *m);
}

/* Torus: nu around the axis (radius R), nw around the tube (radius r);
 * vertex 0 is on the outer equator. skip[] (may be NULL) drops faces. */
static tmesh torus(int nu, int nw, double R, double r, const int32_t *skip, int nskip)
{
    tmesh m = {0};
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < nw; j++) {
            double u = 2 * M_PI * i / nu, w = 2 * M_PI * j / nw;
            add_v(&m, (R + r * cos(w)) * cos(u), (R + r * cos(w)) * sin(u), r * sin(w));
        }
    int32_t f = 0;
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < nw; j++) {
            int32_t a = i * nw + j, b = ((i + 1) % nu) * nw + j;
            int32_t c = ((i + 1) % nu) * nw + (j + 1) % nw, d = i * nw + (j + 1) % nw;
            int drop0 = 0, drop1 = 0;
            for (int k = 0; k < nskip; k++) {
                drop0 |= skip[k] == f;
                drop1 |= skip[k] == f + 1;
            }
            if (!drop0) add_t(&m, a, b, c);
            if (!drop1) add_t(&m, a, c, d);
            f += 2;
        }
    return m;
}

/* The closed surface of a W x H slab of unit cells (thickness 1) with the
 * cells where hole[] is nonzero left out: genus = number of holes when
 * they touch neither each other nor the border. open_cell >= 0 leaves that
 * cell's top out (one boundary loop). Lattice points in no face remain as
 * unreferenced vertices. */
static tmesh slab(int W, int H, const uint8_t *hole, int open_cell)
{
    tmesh m = {0};
    for (int i = 0; i <= W; i++)
        for (int j = 0; j <= H; j++)
            for (int k = 0; k < 2; k++) add_v(&m, i, j, k);
#define LV(i, j, k) ((((i) * (H + 1)) + (j)) * 2 + (k))
#define IN(i, j) ((i) >= 0 && (i) < W && (j) >= 0 && (j) < H && !hole[(i) * H + (j)])
    for (int i = 0; i < W; i++)
        for (int j = 0; j < H; j++) {
            if (!IN(i, j)) continue;
            if (i * H + j != open_cell)
                add_quad(&m, LV(i, j, 1), LV(i + 1, j, 1), LV(i + 1, j + 1, 1), LV(i, j + 1, 1), 0, 0, 1);
            add_quad(&m, LV(i, j, 0), LV(i + 1, j, 0), LV(i + 1, j + 1, 0), LV(i, j + 1, 0), 0, 0, -1);
            if (!IN(i - 1, j)) add_quad(&m, LV(i, j, 0), LV(i, j + 1, 0), LV(i, j + 1, 1), LV(i, j, 1), -1, 0, 0);
            if (!IN(i + 1, j))
                add_quad(&m, LV(i + 1, j, 0), LV(i + 1, j + 1, 0), LV(i + 1, j + 1, 1), LV(i + 1, j, 1), 1, 0, 0);
            if (!IN(i, j - 1)) add_quad(&m, LV(i, j, 0), LV(i + 1, j, 0), LV(i + 1, j, 1), LV(i, j, 1), 0, -1, 0);
            if (!IN(i, j + 1))
                add_quad(&m, LV(i, j + 1, 0), LV(i + 1, j + 1, 0), LV(i + 1, j + 1, 1), LV(i, j + 1, 1), 0, 1, 0);
        }
#undef LV
#undef IN
    return m;
}

/* A W x H plate of cells of size 1/s in the plane z = 0 (normal +z), the
 * cells where hole[] (per unit cell, may be NULL) is nonzero left out. */
static tmesh plate(int W, int H, int s, const uint8_t *hole)
{
    tmesh m = {0};
    int nx = W * s + 1, ny = H * s + 1;
    for (int i = 0; i < nx; i++)
        for (int j = 0; j < ny; j++) add_v(&m, (double)i / s, (double)j / s, 0);
    for (int i = 0; i + 1 < nx; i++)
        for (int j = 0; j + 1 < ny; j++) {
            if (hole && hole[(i / s) * H + j / s]) continue;
            add_quad(&m, i * ny + j, (i + 1) * ny + j, (i + 1) * ny + j + 1, i * ny + j + 1, 0, 0, 1);
        }
    return m;
}

/* Polar grid (annulus r0..r1) or, with closed_tube, a cylinder of radius
 * r0 and height r1 - r0: nt around, nr across. */
static tmesh ring(int nt, int nr, double r0, double r1, int tube)
{
    tmesh m = {0};
    for (int i = 0; i <= nr; i++)
        for (int j = 0; j < nt; j++) {
            double t = 2 * M_PI * j / nt, s = r0 + (r1 - r0) * i / nr;
            if (tube) add_v(&m, r0 * cos(t), r0 * sin(t), s - r0);
            else add_v(&m, s * cos(t), s * sin(t), 0);
        }
    for (int i = 0; i < nr; i++)
        for (int j = 0; j < nt; j++) {
            int32_t a = i * nt + j, b = i * nt + (j + 1) % nt, c = (i + 1) * nt + (j + 1) % nt, d = (i + 1) * nt + j;
            add_t(&m, a, b, c);
            add_t(&m, a, c, d);
        }
    return m;
}

/* Octahedron, each face split into n^2 triangles, projected to the unit
 * sphere, outward. ax[k] (k = 0, 1, 2) receives the vertex at +e_k. */
static tmesh sphere(int n, int32_t ax[3])
{
    tmesh m = {0};
    int side = 2 * n + 1;
    int32_t *id = malloc((size_t)side * side * side * sizeof *id);
    for (int i = 0; i < side * side * side; i++) id[i] = -1;
    for (int sx = -1; sx <= 1; sx += 2)
        for (int sy = -1; sy <= 1; sy += 2)
            for (int sz = -1; sz <= 1; sz += 2) {
                int A[3] = {sx, 0, 0}, B[3] = {0, sy, 0}, C[3] = {0, 0, sz};
                if (sx * sy * sz < 0) {
                    int t[3];
                    memcpy(t, A, sizeof t);
                    memcpy(A, B, sizeof t);
                    memcpy(B, t, sizeof t);
                }
                int32_t *g = malloc((size_t)(n + 1) * (n + 1) * sizeof *g);
                for (int a = 0; a <= n; a++)
                    for (int b = 0; a + b <= n; b++) {
                        int c = n - a - b, X[3];
                        for (int k = 0; k < 3; k++) X[k] = a * A[k] + b * B[k] + c * C[k];
                        int key = ((X[0] + n) * side + X[1] + n) * side + X[2] + n;
                        if (id[key] < 0) {
                            double l = sqrt((double)X[0] * X[0] + (double)X[1] * X[1] + (double)X[2] * X[2]);
                            id[key] = add_v(&m, X[0] / l, X[1] / l, X[2] / l);
                            for (int k = 0; k < 3; k++)
                                if (X[k] == n) ax[k] = id[key];
                        }
                        g[a * (n + 1) + b] = id[key];
                    }
#define P(a, b) g[(a) * (n + 1) + (b)]
                for (int a = 0; a < n; a++)
                    for (int b = 0; a + b < n; b++) {
                        add_t(&m, P(a, b), P(a + 1, b), P(a, b + 1));
                        if (a + b + 1 < n) add_t(&m, P(a + 1, b), P(a + 1, b + 1), P(a, b + 1));
                    }
#undef P
                free(g);
            }
    free(id);
    return m;
}

/* ---- an independent topology count --------------------------------------- */

typedef struct { int32_t lo, hi, n; } tedge;

static int tedge_cmp(const void *pa, const void *pb)
{
    const tedge *a = pa, *b = pb;
    if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
    return (a->hi > b->hi) - (a->hi < b->hi);
}

static int32_t find(int32_t *p, int32_t x)
{
    while (p[x] != x) x = p[x] = p[p[x]];
    return x;
}

typedef struct topo {
    int32_t v, e, f, chi, loops, components;
    int ok;              /* every edge in <= 2 faces, every boundary vertex on 2 boundary edges */
    uint8_t *boundary;   /* nv */
    tedge *edges;        /* e, with face counts */
} topo;

static topo count_topology(int32_t nv, const int32_t *tri, int32_t nf)
{
    topo t = {0};
    t.ok = 1;
    t.f = nf;
    tedge *all = malloc(3 * (size_t)nf * sizeof *all);
    for (int32_t h = 0; h < 3 * nf; h++) {
        int32_t a = tri[h], b = tri[h % 3 == 2 ? h - 2 : h + 1];
        all[h].lo = a < b ? a : b;
        all[h].hi = a < b ? b : a;
        all[h].n = 1;
    }
    qsort(all, 3 * (size_t)nf, sizeof *all, tedge_cmp);
    int32_t ne = 0;
    for (int32_t i = 0; i < 3 * nf; i++) {
        if (ne && all[ne - 1].lo == all[i].lo && all[ne - 1].hi == all[i].hi) all[ne - 1].n++;
        else all[ne++] = all[i];
    }
    t.e = ne;
    t.edges = all;
    uint8_t *used = calloc((size_t)nv, 1);
    int32_t *bdeg = calloc((size_t)nv, sizeof *bdeg);
    int32_t *p = malloc((size_t)nv * sizeof *p), *q = malloc((size_t)nv * sizeof *q);
    t.boundary = calloc((size_t)nv, 1);
    for (int32_t i = 0; i < nv; i++) p[i] = q[i] = i;
    for (int32_t h = 0; h < 3 * nf; h++) used[tri[h]] = 1;
    for (int32_t i = 0; i < ne; i++) {
        if (all[i].n > 2) t.ok = 0;
        p[find(p, all[i].lo)] = find(p, all[i].hi);
        if (all[i].n == 1) {
            bdeg[all[i].lo]++;
            bdeg[all[i].hi]++;
            t.boundary[all[i].lo] = t.boundary[all[i].hi] = 1;
            q[find(q, all[i].lo)] = find(q, all[i].hi);
        }
    }
    for (int32_t v = 0; v < nv; v++) {
        t.v += used[v];
        if (used[v] && find(p, v) == v) t.components++;
        if (bdeg[v] && find(q, v) == v) t.loops++;
        if (bdeg[v] && bdeg[v] != 2) t.ok = 0;
    }
    t.chi = t.v - t.e + t.f;
    free(used);
    free(bdeg);
    free(p);
    free(q);
    return t;
}

static void topo_free(topo *t)
{
    free(t->boundary);
    free(t->edges);
}

static int32_t edge_faces(const topo *t, int32_t a, int32_t b)
{
    tedge k = {a < b ? a : b, a < b ? b : a, 0};
    tedge *e = bsearch(&k, t->edges, (size_t)t->e, sizeof k, tedge_cmp);
    return e ? e->n : 0;
}

/* ---- checking one cut ------------------------------------------------------ */

/* Cut m; check the result against the input's own count; return it (or
 * NULL when the cut failed, which is then a test failure). */
static cm_cut_result *cut_and_check(const char *name, const tmesh *m, const double *cost, const int32_t *terms,
                                    int32_t nterms)
{
    cm_cut_result *r = NULL;
    cm_error e;
    cm_status s = cm_cut_to_disk(m->pos, m->nv, m->tri, m->nf, cost, terms, nterms, &r, &e);
    if (s) fprintf(stderr, "%s: %s\n", name, e.message);
    CHECK_EQ_INT(s, CM_OK);
    if (s) return NULL;
    topo in = count_topology(m->nv, m->tri, m->nf);
    int32_t g2 = 2 - in.loops - in.chi;
    CHECK_EQ_INT(r->generators, g2);
    CHECK_EQ_INT(r->holes_joined, in.loops > 0 ? in.loops - 1 : 0);

    /* The disk, counted independently. */
    CHECK_EQ_INT(r->nf, m->nf);
    topo outt = count_topology(r->nv, r->tri, r->nf);
    CHECK(outt.ok);
    CHECK_EQ_INT(outt.loops, 1);
    CHECK_EQ_INT(outt.chi, 1);
    CHECK_EQ_INT(outt.components, 1);
    CHECK_EQ_INT(outt.v, r->nv); /* every new vertex is used */

    /* Corners map back; one copy per wedge: an input vertex of cut degree d
     * has d copies inside, d + 1 on the boundary, 1 off the cut. */
    int bad_corner = 0, bad_copies = 0, bad_edge = 0;
    for (int32_t h = 0; h < 3 * m->nf; h++) {
        int32_t v = r->tri[h];
        if (v < 0 || v >= r->nv || r->vert_src[v] != m->tri[h]) bad_corner++;
    }
    int32_t *deg = calloc((size_t)m->nv, sizeof *deg), *copies = calloc((size_t)m->nv, sizeof *copies);
    double len = 0;
    for (int32_t i = 0; i < r->n_cut_edges; i++) {
        int32_t a = r->cut_edges[2 * i], b = r->cut_edges[2 * i + 1];
        if (!(a < b) || edge_faces(&in, a, b) != 2) bad_edge++;
        deg[a]++;
        deg[b]++;
        double dx = m->pos[3 * a] - m->pos[3 * b], dy = m->pos[3 * a + 1] - m->pos[3 * b + 1];
        double dz = m->pos[3 * a + 2] - m->pos[3 * b + 2];
        len += sqrt(dx * dx + dy * dy + dz * dz);
    }
    for (int32_t v = 0; v < r->nv; v++) copies[r->vert_src[v]]++;
    uint8_t *used = calloc((size_t)m->nv, 1);
    for (int32_t h = 0; h < 3 * m->nf; h++) used[m->tri[h]] = 1;
    for (int32_t v = 0; v < m->nv; v++) {
        int32_t want = !used[v] ? 0 : deg[v] == 0 ? 1 : deg[v] + in.boundary[v];
        if (copies[v] != want) bad_copies++;
    }
    CHECK_EQ_INT(bad_corner, 0);
    CHECK_EQ_INT(bad_copies, 0);
    CHECK_EQ_INT(bad_edge, 0);
    CHECK_NEAR(len, r->cut_length, 1e-9 * (1 + len));
    /* Every terminal is on the cut or on the boundary. */
    for (int32_t i = 0; i < nterms; i++) CHECK(deg[terms[i]] > 0 || in.boundary[terms[i]]);
    printf("%s: %d faces, genus %d, %d loops -> %d cut edges, length %.6g, %d generators, %d joined\n",
           name, m->nf, g2 / 2, in.loops, r->n_cut_edges, r->cut_length, r->generators, r->holes_joined);
    free(deg);
    free(copies);
    free(used);
    topo_free(&in);
    topo_free(&outt);
    return r;
}

/* ---- cases ------------------------------------------------------------------ */

static double polygon(int n, double radius) { return n * 2 * radius * sin(M_PI / n); }

static void test_torus(void)
{
    int nu = 48, nw = 16;
    double R = 2, r = 0.5;
    tmesh m = torus(nu, nw, R, r, NULL, 0);
    cm_cut_result *c = cut_and_check("torus", &m, NULL, NULL, 0);
    if (c) {
        /* A system of loops through vertex 0 (outer equator): one meridian
         * plus the outer equator is one, and the greedy one is shortest.
         * Any loop around the axis stays at distance >= R - r from it. */
        CHECK_LE(c->cut_length, polygon(nw, r) + polygon(nu, R + r) + 1e-9);
        CHECK_LE(2 * M_PI * (R - r) * cos(M_PI / nu), c->cut_length);
        CHECK_EQ_INT(c->generators, 2);
    }
    cm_cut_result_free(c);

    /* A terminal: the cut reaches it. */
    int32_t t = 20 * nw + 8;
    c = cut_and_check("torus+terminal", &m, NULL, &t, 1);
    cm_cut_result_free(c);

    /* Two holes: one handle, one join. */
    int32_t skip[2] = {2 * (5 * nw + 3), 2 * (30 * nw + 11)};
    tmesh h = torus(nu, nw, R, r, skip, 2);
    c = cut_and_check("torus-2-holes", &h, NULL, NULL, 0);
    if (c) {
        CHECK_EQ_INT(c->generators, 2);
        CHECK_EQ_INT(c->holes_joined, 1);
    }
    cm_cut_result_free(c);
    tmesh_free(&h);
    tmesh_free(&m);
}

static void test_genus3(void)
{
    enum { W = 7, H = 3 };
    uint8_t hole[W * H] = {0};
    hole[1 * H + 1] = hole[3 * H + 1] = hole[5 * H + 1] = 1;
    tmesh m = slab(W, H, hole, -1);
    cm_cut_result *a = cut_and_check("genus3", &m, NULL, NULL, 0);
    cm_cut_result *b = cut_and_check("genus3 again", &m, NULL, NULL, 0);
    if (a && b) {
        CHECK_EQ_INT(a->generators, 6);
        CHECK_EQ_INT(a->holes_joined, 0);
        /* Deterministic, bit for bit. */
        CHECK_EQ_INT(a->nv, b->nv);
        CHECK_EQ_INT(a->n_cut_edges, b->n_cut_edges);
        CHECK(a->nv == b->nv && !memcmp(a->vert_src, b->vert_src, (size_t)a->nv * sizeof *a->vert_src));
        CHECK(!memcmp(a->tri, b->tri, 3 * (size_t)a->nf * sizeof *a->tri));
        CHECK(a->n_cut_edges == b->n_cut_edges &&
              !memcmp(a->cut_edges, b->cut_edges, 2 * (size_t)a->n_cut_edges * sizeof *a->cut_edges));
        CHECK(a->cut_length == b->cut_length);
        /* The cut is rooted at vertex 0, the corner (0,0,0). Through it runs
         * a system of grid loops per hole k (cell x in [1+2k, 2+2k], y in
         * [1, 2]): around the hole on the bottom (2 (2+2k) + 4) and up
         * through it, back over the top and down the outer wall
         * (2 (2+2k) + 2); 66 in all, and the greedy system is shortest. */
        CHECK_LE(a->cut_length, 66 + 1e-9);
    }
    cm_cut_result_free(a);
    cm_cut_result_free(b);

    /* Zero costs everywhere: every weight ties, the cut is still a disk. */
    double *zero = calloc((size_t)m.nv, sizeof *zero);
    a = cut_and_check("genus3 zero cost", &m, zero, NULL, 0);
    cm_cut_result_free(a);
    free(zero);

    /* The same with one top cell open: genus 3 and one loop; then with two
     * terminals, one on the boundary (vertex (1,0,1)) and one inside
     * (vertex (6,2,0)). */
    tmesh o = slab(W, H, hole, 0);
    a = cut_and_check("genus3-open", &o, NULL, NULL, 0);
    if (a) {
        CHECK_EQ_INT(a->generators, 6);
        CHECK_EQ_INT(a->holes_joined, 0);
    }
    cm_cut_result_free(a);
    int32_t terms[2] = {(1 * (H + 1) + 0) * 2 + 1, (6 * (H + 1) + 2) * 2 + 0};
    a = cut_and_check("genus3-open+terminals", &o, NULL, terms, 2);
    cm_cut_result_free(a);
    tmesh_free(&o);
    tmesh_free(&m);
}

static void test_annulus_cylinder(void)
{
    /* The two circles are 1 apart and the radial grid lines are straight. */
    tmesh a = ring(40, 6, 1, 2, 0);
    cm_cut_result *c = cut_and_check("annulus", &a, NULL, NULL, 0);
    if (c) {
        CHECK_EQ_INT(c->holes_joined, 1);
        CHECK_EQ_INT(c->generators, 0);
        CHECK_NEAR(c->cut_length, 1, 1e-9);
    }
    cm_cut_result_free(c);
    tmesh_free(&a);

    tmesh y = ring(32, 12, 1, 4, 1); /* radius 1, height 3 */
    c = cut_and_check("cylinder", &y, NULL, NULL, 0);
    if (c) {
        CHECK_EQ_INT(c->holes_joined, 1);
        CHECK_NEAR(c->cut_length, 3, 1e-9);
    }
    cm_cut_result_free(c);

    /* Visibility cost: a cheap column (j = 5) takes the seam. */
    double *cost = malloc((size_t)y.nv * sizeof *cost);
    for (int32_t v = 0; v < y.nv; v++) cost[v] = v % 32 == 5 ? 0.1 : 1;
    c = cut_and_check("cylinder+cost", &y, cost, NULL, 0);
    if (c) {
        int off = 0;
        for (int32_t i = 0; i < 2 * c->n_cut_edges; i++) off += c->cut_edges[i] % 32 != 5;
        CHECK_EQ_INT(off, 0);
        CHECK_NEAR(c->cut_length, 3, 1e-9);
    }
    cm_cut_result_free(c);
    free(cost);
    tmesh_free(&y);
}

static void test_plates(void)
{
    /* 12 x 4 plate with three 2x2 holes, each 1 from its neighbours and
     * from the border: three joins of length 1 exist (and are the cheapest
     * basis); any cut spends >= 1/2 inside each loop's 1/2-neighbourhood. */
    enum { W = 12, H = 4 };
    uint8_t hole[W * H] = {0};
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < 2; i++)
            for (int j = 1; j < 3; j++) hole[(2 + 3 * k + i) * H + j] = 1;
    tmesh p = plate(W, H, 3, hole);
    cm_cut_result *c = cut_and_check("plate-3-holes", &p, NULL, NULL, 0);
    if (c) {
        CHECK_EQ_INT(c->holes_joined, 3);
        CHECK_LE(c->cut_length, 3 + 1e-9);
        CHECK_LE(2.0, c->cut_length);
    }
    cm_cut_result_free(c);
    tmesh_free(&p);

    /* A disk without terminals comes back as it is. */
    tmesh d = plate(4, 4, 4, NULL);
    c = cut_and_check("disk", &d, NULL, NULL, 0);
    if (c) {
        CHECK_EQ_INT(c->nv, d.nv);
        CHECK_EQ_INT(c->n_cut_edges, 0);
        CHECK(c->cut_length == 0);
        int same = 1;
        for (int32_t v = 0; v < c->nv; v++) same &= c->vert_src[v] == v;
        CHECK(same);
        CHECK(!memcmp(c->tri, d.tri, 3 * (size_t)d.nf * sizeof *d.tri));
    }
    cm_cut_result_free(c);

    /* An interior terminal at the centre: a slit of length 2 to the border. */
    int32_t t = 8 * 17 + 8;
    CHECK_NEAR(d.pos[3 * t], 2, 0);
    CHECK_NEAR(d.pos[3 * t + 1], 2, 0);
    c = cut_and_check("disk+terminal", &d, NULL, &t, 1);
    if (c) CHECK_NEAR(c->cut_length, 2, 1e-9);
    cm_cut_result_free(c);
    tmesh_free(&d);
}

static void test_sphere(void)
{
    int32_t ax[3] = {-1, -1, -1};
    tmesh s = sphere(12, ax);
    CHECK(ax[0] >= 0 && ax[1] >= 0 && ax[2] >= 0);
    cm_cut_result *c = cut_and_check("sphere+3 terminals", &s, NULL, ax, 3);
    if (c) {
        CHECK_EQ_INT(c->generators, 0);
        CHECK_EQ_INT(c->holes_joined, 0);
        /* A tree whose leaves are terminals. */
        int32_t *deg = calloc((size_t)s.nv, sizeof *deg), nodes = 0, bad_leaf = 0;
        for (int32_t i = 0; i < 2 * c->n_cut_edges; i++) deg[c->cut_edges[i]]++;
        for (int32_t v = 0; v < s.nv; v++) {
            nodes += deg[v] > 0;
            if (deg[v] == 1 && v != ax[0] && v != ax[1] && v != ax[2]) bad_leaf++;
        }
        CHECK_EQ_INT(c->n_cut_edges, nodes - 1);
        CHECK_EQ_INT(bad_leaf, 0);
        /* The octahedron's edges from +x to +y and +z are polygons inscribed
         * in quarter great circles. */
        CHECK_LE(c->cut_length, M_PI + 1e-9);
        CHECK_LE(M_PI / 2 * 0.99, c->cut_length);
        free(deg);
    }
    cm_cut_result_free(c);

    /* A sphere needs two terminals. */
    cm_error e;
    int32_t twice[2] = {ax[1], ax[1]};
    c = (cm_cut_result *)&c;
    CHECK_EQ_INT(cm_cut_to_disk(s.pos, s.nv, s.tri, s.nf, NULL, NULL, 0, &c, &e), CM_ERR_CLOSED);
    CHECK(c == NULL);
    CHECK_EQ_INT(cm_cut_to_disk(s.pos, s.nv, s.tri, s.nf, NULL, twice, 2, &c, &e), CM_ERR_CLOSED);
    CHECK(strstr(e.message, "1 terminal") != NULL);
    tmesh_free(&s);
}

static void expect_fail(const char *name, const tmesh *m, const double *cost, const int32_t *terms, int32_t nt,
                        cm_status want, int64_t want_index)
{
    cm_cut_result *r = (cm_cut_result *)&r;
    cm_error e;
    cm_status s = cm_cut_to_disk(m->pos, m->nv, m->tri, m->nf, cost, terms, nt, &r, &e);
    CHECK_EQ_INT(s, want);
    CHECK_EQ_INT(e.status, want);
    CHECK_EQ_INT(e.index, want_index);
    CHECK(r == NULL);
    printf("%s: %s\n", name, e.message);
}

static void test_refusals(void)
{
    tmesh m = {0};
    for (int i = 0; i < 8; i++) add_v(&m, i % 3, i / 3, i * 0.1);
    add_t(&m, 5, 6, 7);
    add_t(&m, 0, 1, 2);
    add_t(&m, 1, 0, 3);
    add_t(&m, 0, 1, 4);
    expect_fail("non-manifold edge", &m, NULL, NULL, 0, CM_ERR_NONMANIFOLD_EDGE, 1);
    m.nf = 0;
    add_t(&m, 0, 1, 2);
    add_t(&m, 0, 1, 3);
    expect_fail("orientation", &m, NULL, NULL, 0, CM_ERR_ORIENTATION, 1);
    m.nf = 0;
    add_t(&m, 0, 1, 2);
    add_t(&m, 0, 3, 4);
    expect_fail("bow tie", &m, NULL, NULL, 0, CM_ERR_NONMANIFOLD_VERTEX, 0);
    m.nf = 0;
    add_t(&m, 0, 1, 2);
    add_t(&m, 3, 4, 5);
    expect_fail("two components", &m, NULL, NULL, 0, CM_ERR_COMPONENTS, 1);
    m.nf = 0;
    add_t(&m, 0, 1, 2);
    add_t(&m, 2, 1, 1);
    expect_fail("repeated vertex", &m, NULL, NULL, 0, CM_ERR_DEGENERATE_FACE, 1);
    m.nf = 0;
    add_t(&m, 0, 1, 2);
    add_t(&m, 2, 1, 8);
    expect_fail("index range", &m, NULL, NULL, 0, CM_ERR_INDEX_RANGE, 1);
    tmesh_free(&m);

    /* One flipped face in a grid is named. */
    tmesh p = plate(4, 4, 2, NULL);
    int32_t f = 13, t = p.tri[3 * f];
    p.tri[3 * f] = p.tri[3 * f + 1];
    p.tri[3 * f + 1] = t;
    expect_fail("flipped face", &p, NULL, NULL, 0, CM_ERR_ORIENTATION, f);
    p.tri[3 * f + 1] = p.tri[3 * f];
    p.tri[3 * f] = t;

    double *cost = malloc((size_t)p.nv * sizeof *cost);
    for (int32_t v = 0; v < p.nv; v++) cost[v] = 1;
    cost[7] = -1;
    expect_fail("negative cost", &p, cost, NULL, 0, CM_ERR_BAD_OPTION, 7);
    cost[7] = NAN;
    expect_fail("NaN cost", &p, cost, NULL, 0, CM_ERR_BAD_OPTION, 7);
    free(cost);
    int32_t terms[2] = {3, p.nv};
    expect_fail("terminal out of range", &p, NULL, terms, 2, CM_ERR_BAD_OPTION, 1);
    add_v(&p, 9, 9, 9);
    terms[1] = p.nv - 1;
    expect_fail("terminal in no face", &p, NULL, terms, 2, CM_ERR_BAD_OPTION, 1);
    p.pos[3] = INFINITY;
    expect_fail("infinite coordinate", &p, NULL, NULL, 0, CM_ERR_NONFINITE, 1);
    tmesh_free(&p);
}

static void test_large(void)
{
    tmesh m = torus(250, 200, 3, 1, NULL, 0); /* 100,000 faces */
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    cm_cut_result *r = NULL;
    cm_error e;
    cm_status s = cm_cut_to_disk(m.pos, m.nv, m.tri, m.nf, NULL, NULL, 0, &r, &e);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    CHECK_EQ_INT(s, CM_OK);
    if (r) CHECK_EQ_INT(r->generators, 2);
    printf("large torus: %d faces cut in %.3f s\n", m.nf,
           (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec));
    cm_cut_result_free(r);
    cm_cut_result *full = cut_and_check("large torus (checked)", &m, NULL, NULL, 0);
    cm_cut_result_free(full);
    tmesh_free(&m);
}

static void test_shared(void)
{
    const char *dir = cm_test_shared_meshes();
    if (!dir) {
        printf("CM_SHARED_MESHES not set: 3holes.obj and halftunnel.obj skipped\n");
        return;
    }
    const char *names[2] = {"3holes.obj", "halftunnel.obj"};
    int want_g[2] = {3, 0}, want_b[2] = {0, 3};
    for (int i = 0; i < 2; i++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        cm_mesh *mesh = NULL;
        cm_error e;
        cm_status s = cm_obj_read_file(path, NULL, &mesh, &e);
        CHECK_EQ_INT(s, CM_OK);
        if (s) {
            fprintf(stderr, "%s: %s\n", path, e.message);
            continue;
        }
        tmesh m = {mesh->nv, mesh->nf, 0, 0, mesh->pos, mesh->tri};
        topo t = count_topology(m.nv, m.tri, m.nf);
        CHECK_EQ_INT(t.loops, want_b[i]);
        CHECK_EQ_INT(2 - t.loops - t.chi, 2 * want_g[i]);
        topo_free(&t);
        cm_cut_result *r = cut_and_check(names[i], &m, NULL, NULL, 0);
        cm_cut_result_free(r);
        cm_mesh_free(mesh);
    }
}

int main(void)
{
    test_torus();
    test_genus3();
    test_annulus_cylinder();
    test_plates();
    test_sphere();
    test_refusals();
    test_large();
    test_shared();
    return cm_test_finish("cut_graph");
}
