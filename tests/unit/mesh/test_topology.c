/* test_topology.c - tests of core/mesh/topology.c (half-edges, manifold,
 * orientation and disk checks) and core/mesh/mesh.c (cm_mesh_create and its
 * checks): small hand-built cases for every refusal with its index, and
 * the shared mesh set classified as MANIFEST.md says. */
#include "testlib.h"
#include "circlemap.h"
#include "mesh.h"
#include "topology.h"
#include "tri.h"
#include "circlemap_error.h"
#include <string.h>

static cm_mesh *mk(const double *pos, size_t nv, const int32_t *tri, size_t nf)
{
    cm_mesh *m = NULL;
    cm_error e;
    cm_status s = cm_mesh_create(pos, nv, tri, nf, &m, &e);
    if (s) fprintf(stderr, "cm_mesh_create: %s\n", e.message);
    CHECK_EQ_INT(s, CM_OK);
    return m;
}

/* Build the topology and check the status, err->index (unless want_index
 * is -2) and a substring of the message. Returns the topology on success. */
static cm_topology *expect(const cm_mesh *m, int require_disk, cm_status want, int64_t want_index,
                           const char *needle)
{
    cm_topology *t = (cm_topology *)&t;
    cm_error e;
    cm_status s = cm_topology_build(m, require_disk, &t, &e);
    CHECK_EQ_INT(s, want);
    CHECK_EQ_INT(e.status, want);
    if (want != CM_OK) CHECK(t == NULL);
    if (want_index != -2) CHECK_EQ_INT(e.index, want_index);
    if (needle) {
        cm_test_checks++;
        if (!strstr(e.message, needle)) {
            cm_test_failures++;
            fprintf(stderr, "message '%s' lacks '%s'\n", e.message, needle);
        }
    }
    return s == CM_OK ? t : NULL;
}

/* The stored loop follows boundary halfedges with the interior on the left. */
static void check_loop(const cm_mesh *m, const cm_topology *t)
{
    int ok = t->n_boundary > 0;
    for (int32_t i = 0; i < t->n_boundary; i++) {
        int32_t h = t->boundary_he[i];
        ok &= t->twin[h] == -1;
        ok &= m->tri[h] == t->boundary_loop[i];
        ok &= m->tri[cm_next(h)] == t->boundary_loop[(i + 1) % t->n_boundary];
        ok &= t->is_boundary[t->boundary_loop[i]] == 1;
    }
    int32_t nb = 0;
    for (int32_t v = 0; v < m->nv; v++) nb += t->is_boundary[v];
    if (t->loops == 1) ok &= nb == t->n_boundary; /* else only the first loop is stored */
    CHECK(ok);
}

static void test_disk(void)
{
    double pos[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 5, 5, 5};
    int32_t tri[6] = {0, 1, 2, 0, 2, 3};
    cm_mesh *m = mk(pos, 5, tri, 2); /* vertex 4 is unreferenced */
    if (!m) return;
    cm_topology *t = expect(m, 1, CM_OK, -1, NULL);
    if (t) {
        CHECK_EQ_INT(t->n_boundary, 4);
        CHECK_EQ_INT(t->n_edges, 5);
        CHECK_EQ_INT(t->euler, 1);
        CHECK_EQ_INT(t->components, 1);
        CHECK_EQ_INT(t->loops, 1);
        CHECK_EQ_INT(t->unreferenced, 1);
        CHECK(t->face_count[0] == 2 && t->face_count[1] == 1 && t->face_count[2] == 2 &&
              t->face_count[3] == 1 && t->face_count[4] == 0);
        CHECK(t->is_boundary[4] == 0);
        /* Counter-clockwise square: the loop visits 0,1,2,3 in that cyclic order. */
        int32_t s = 0;
        while (s < 4 && t->boundary_loop[s] != 0) s++;
        for (int i = 0; i < 4; i++) CHECK_EQ_INT(t->boundary_loop[(s + i) % 4], i);
        /* the diagonal is the only interior edge */
        CHECK(t->twin[2] == 3 && t->twin[3] == 2);
        check_loop(m, t);
        cm_topology_free(t);
    }
    cm_mesh_free(m);
}

static void test_tetrahedron(void)
{
    double pos[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    int32_t tri[12] = {0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2};
    cm_mesh *m = mk(pos, 4, tri, 4);
    if (!m) return;
    expect(m, 1, CM_ERR_CLOSED, -1, "closed");
    cm_topology *t = expect(m, 0, CM_OK, -1, NULL);
    if (t) {
        CHECK_EQ_INT(t->loops, 0);
        CHECK_EQ_INT(t->n_boundary, 0);
        CHECK_EQ_INT(t->euler, 2);
        CHECK_EQ_INT(t->n_edges, 6);
        for (int h = 0; h < 12; h++) CHECK(t->twin[h] >= 0 && t->twin[t->twin[h]] == h);
        cm_topology_free(t);
    }
    cm_mesh_free(m);
}

static void test_components(void)
{
    double pos[18] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 0, 0, 6, 0, 0, 5, 1, 0};
    int32_t tri[6] = {0, 1, 2, 3, 4, 5};
    cm_mesh *m = mk(pos, 6, tri, 2);
    if (!m) return;
    expect(m, 1, CM_ERR_COMPONENTS, 3, "2 components");
    cm_topology *t = expect(m, 0, CM_OK, -1, NULL);
    if (t) {
        CHECK_EQ_INT(t->components, 2);
        CHECK_EQ_INT(t->loops, 2);
        cm_topology_free(t);
    }
    cm_mesh_free(m);
}

/* Square annulus: outer corners 0..3 (radius 2), inner 4..7 (radius 1). */
static void test_annulus(void)
{
    double pos[24];
    for (int i = 0; i < 4; i++) {
        double c = i == 0 ? 1 : i == 2 ? -1 : 0, s = i == 1 ? 1 : i == 3 ? -1 : 0;
        pos[3 * i] = 2 * c, pos[3 * i + 1] = 2 * s, pos[3 * i + 2] = 0;
        pos[3 * (i + 4)] = c, pos[3 * (i + 4) + 1] = s, pos[3 * (i + 4) + 2] = 0;
    }
    int32_t tri[24];
    for (int i = 0; i < 4; i++) {
        int j = (i + 1) % 4;
        int32_t a[6] = {i, j, 4 + j, i, 4 + j, 4 + i};
        memcpy(tri + 6 * i, a, sizeof a);
    }
    cm_mesh *m = mk(pos, 8, tri, 8);
    if (!m) return;
    /* The first loop found is the outer one (halfedge 0 is 0->1), so the
     * second loop starts on the inner square. */
    cm_error e;
    cm_topology *t = NULL;
    CHECK_EQ_INT(cm_topology_build(m, 1, &t, &e), CM_ERR_BOUNDARY_LOOPS);
    CHECK(e.index >= 4 && e.index < 8);
    CHECK(strstr(e.message, "2 boundary loops") != NULL);
    t = expect(m, 0, CM_OK, -1, NULL);
    if (t) {
        CHECK_EQ_INT(t->loops, 2);
        CHECK_EQ_INT(t->euler, 0);
        CHECK_EQ_INT(t->n_boundary, 4);
        for (int i = 0; i < 4; i++) CHECK(t->boundary_loop[i] < 4);
        check_loop(m, t);
        cm_topology_free(t);
    }
    cm_mesh_free(m);
}

/* A torus (n x k grid on R=3, r=1) with one triangle removed: one
 * boundary loop, Euler characteristic -1, genus 1. Also an open cylinder
 * (two loops). */
static void test_torus_and_cylinder(void)
{
    enum { N = 8, K = 6 };
    double pos[3 * N * K];
    int32_t tri[6 * N * K];
    for (int i = 0; i < N; i++)
        for (int j = 0; j < K; j++) {
            double u = 2 * M_PI * i / N, v = 2 * M_PI * j / K;
            double *p = pos + 3 * (i * K + j);
            p[0] = (3 + cos(v)) * cos(u), p[1] = (3 + cos(v)) * sin(u), p[2] = sin(v);
        }
    int nf = 0;
    for (int i = 0; i < N; i++)
        for (int j = 0; j < K; j++) {
            int a = i * K + j, b = ((i + 1) % N) * K + j, c = ((i + 1) % N) * K + (j + 1) % K,
                d = i * K + (j + 1) % K;
            int32_t q[6] = {a, b, c, a, c, d};
            memcpy(tri + 3 * nf, q, sizeof q);
            nf += 2;
        }
    cm_mesh *closed = mk(pos, N * K, tri, (size_t)nf);
    if (closed) {
        expect(closed, 1, CM_ERR_CLOSED, -1, "genus 1");
        cm_mesh_free(closed);
    }
    cm_mesh *holed = mk(pos, N * K, tri + 3, (size_t)nf - 1);
    if (holed) {
        expect(holed, 1, CM_ERR_NOT_DISK, -1, "genus 1");
        cm_topology *t = expect(holed, 0, CM_OK, -1, NULL);
        if (t) {
            CHECK_EQ_INT(t->euler, -1);
            CHECK_EQ_INT(t->loops, 1);
            CHECK_EQ_INT(t->n_boundary, 3);
            check_loop(holed, t);
            cm_topology_free(t);
        }
        cm_mesh_free(holed);
    }
    /* Cylinder: drop the faces of the last ring in j (j = K-1). */
    int32_t cyl[6 * N * K];
    int nc = 0;
    for (int f = 0; f < nf; f++) {
        int j = (f / 2) % K;
        if (j == K - 1) continue;
        memcpy(cyl + 3 * nc, tri + 3 * f, 3 * sizeof *tri);
        nc++;
    }
    cm_mesh *c = mk(pos, N * K, cyl, (size_t)nc);
    if (c) {
        expect(c, 1, CM_ERR_BOUNDARY_LOOPS, -2, "2 boundary loops");
        cm_mesh_free(c);
    }
}

static void test_nonmanifold_edge(void)
{
    /* Edge (0,1) has three faces (fins in three directions). */
    double pos[15] = {0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1};
    int32_t tri[9] = {0, 1, 2, 1, 0, 3, 0, 1, 4};
    cm_mesh *m = mk(pos, 5, tri, 3);
    if (!m) return;
    expect(m, 0, CM_ERR_NONMANIFOLD_EDGE, 0, "1 non-manifold edge; first: edge (0, 1) is shared by 3 faces (faces 0, 1, 2)");
    cm_mesh_free(m);
}

static void test_orientation(void)
{
    /* A fan of four triangles around the centre 4; face 3 is flipped. */
    double pos[15] = {0, 0, 0, 2, 0, 0, 2, 2, 0, 0, 2, 0, 1, 1, 0};
    int32_t tri[12] = {0, 1, 4, 1, 2, 4, 2, 3, 4, 0, 3, 4};
    cm_mesh *m = mk(pos, 5, tri, 4);
    if (!m) return;
    expect(m, 0, CM_ERR_ORIENTATION, 3, "2 edges used twice in the same direction");
    cm_mesh_free(m);
    tri[9] = 3, tri[10] = 0; /* fix it: 3 0 4 */
    m = mk(pos, 5, tri, 4);
    if (!m) return;
    cm_topology *t = expect(m, 1, CM_OK, -1, NULL);
    if (t) {
        CHECK_EQ_INT(t->n_boundary, 4);
        CHECK(t->is_boundary[4] == 0);
        check_loop(m, t);
        cm_topology_free(t);
    }
    cm_mesh_free(m);
}

static void test_nonmanifold_vertex(void)
{
    /* Bow-tie: two triangles sharing only vertex 0 (two boundary fans). */
    double pos[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0};
    int32_t tri[6] = {0, 1, 2, 0, 3, 4};
    cm_mesh *m = mk(pos, 5, tri, 2);
    if (m) {
        expect(m, 0, CM_ERR_NONMANIFOLD_VERTEX, 0, "vertex 0 has 2 separate fans");
        cm_mesh_free(m);
    }
    /* Two closed cones (tetrahedra) touching at vertex 3. */
    double p2[21] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 2, 1, 0, 2, 0, 1, 2};
    int32_t t2[24] = {0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2, /* second: 3,4,5,6 */
                      3, 5, 4, 3, 4, 6, 4, 5, 6, 3, 6, 5};
    m = mk(p2, 7, t2, 8);
    if (m) {
        expect(m, 1, CM_ERR_NONMANIFOLD_VERTEX, 3, "1 non-manifold vertex");
        cm_mesh_free(m);
    }
}

static void test_degenerate(void)
{
    double pos[12] = {0, 0, 0, 1, 0, 0, 0.5, 1e-10, 0, 2, 0, 0};
    int32_t ok_tri[3] = {0, 1, 2};  /* thin (area/L^2 = 5e-11) but fine */
    cm_mesh *m = mk(pos, 4, ok_tri, 1);
    if (m) {
        cm_topology *t = expect(m, 1, CM_OK, -1, NULL);
        if (t) { CHECK_EQ_INT(t->unreferenced, 1); cm_topology_free(t); }
        cm_mesh_free(m);
    }
    pos[7] = 1e-15; /* area / L^2 = 5e-16 <= 1e-14 */
    m = mk(pos, 4, ok_tri, 1);
    if (m) {
        expect(m, 0, CM_ERR_DEGENERATE_FACE, 0, "zero area");
        cm_mesh_free(m);
    }
    pos[7] = 1;
    int32_t two[6] = {0, 1, 2, 0, 1, 3}; /* face 1 is collinear */
    m = mk(pos, 4, two, 2);
    if (m) {
        expect(m, 0, CM_ERR_DEGENERATE_FACE, 1, "face 1");
        cm_mesh_free(m);
    }
    int32_t rep[6] = {0, 1, 2, 2, 1, 2}; /* face 1 repeats vertex 2 */
    m = mk(pos, 4, rep, 2);
    if (m) {
        expect(m, 0, CM_ERR_DEGENERATE_FACE, 1, "repeated vertex");
        cm_mesh_free(m);
    }
    /* Scale invariance: a tiny and a huge copy of a good triangle pass. */
    double tiny[9] = {0, 0, 0, 1e-150, 0, 0, 0, 1e-150, 0}, huge[9] = {0, 0, 0, 1e300, 0, 0, 0, 1e300, 0};
    m = mk(tiny, 3, ok_tri, 1);
    if (m) { cm_topology_free(expect(m, 1, CM_OK, -1, NULL)); cm_mesh_free(m); }
    m = mk(huge, 3, ok_tri, 1);
    if (m) { cm_topology_free(expect(m, 1, CM_OK, -1, NULL)); cm_mesh_free(m); }
}

static void test_mesh_create(void)
{
    double pos[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
    int32_t tri[6] = {0, 1, 2, 1, 3, 5};
    cm_mesh *m = (cm_mesh *)&m;
    cm_error e;
    CHECK_EQ_INT(cm_mesh_create(pos, 4, tri, 2, &m, &e), CM_ERR_INDEX_RANGE);
    CHECK(m == NULL);
    CHECK_EQ_INT(e.index, 1);
    CHECK(strstr(e.message, "triangle 1 has vertex index 5") != NULL);
    tri[5] = -1;
    CHECK_EQ_INT(cm_mesh_create(pos, 4, tri, 2, &m, &e), CM_ERR_INDEX_RANGE);
    CHECK(strstr(e.message, "vertex index -1") != NULL);
    tri[5] = 2;
    pos[7] = NAN;
    CHECK_EQ_INT(cm_mesh_create(pos, 4, tri, 2, &m, &e), CM_ERR_NONFINITE);
    CHECK_EQ_INT(e.index, 2);
    CHECK(strstr(e.message, "vertex 2") != NULL);
    pos[7] = 1;
    CHECK_EQ_INT(cm_mesh_create(pos, 0, tri, 2, &m, &e), CM_ERR_EMPTY);
    CHECK_EQ_INT(cm_mesh_create(pos, 4, tri, 0, &m, &e), CM_ERR_EMPTY);
    CHECK_EQ_INT(cm_mesh_create(NULL, 4, tri, 2, &m, &e), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(cm_mesh_create(pos, 4, tri, 2, &m, &e), CM_OK);
    if (m) {
        /* copied, not retained */
        pos[0] = 42;
        tri[0] = 3;
        CHECK(cm_mesh_positions(m)[0] == 0);
        CHECK(cm_mesh_triangles(m)[0] == 0);
        CHECK_EQ_INT(cm_mesh_vertex_count(m), 4);
        CHECK_EQ_INT(cm_mesh_triangle_count(m), 2);
        CHECK(m->tri_line == NULL && m->tri_vn == NULL && m->weld_rep == NULL);
        CHECK_EQ_INT(m->input_faces, 2);
        cm_mesh_free(m);
    }
    cm_mesh_free(NULL);
    cm_topology_free(NULL);
    cm_topology *t = NULL;
    CHECK_EQ_INT(cm_topology_build(NULL, 1, &t, &e), CM_ERR_BAD_OPTION);
}

/* A big grid disk: correctness at scale, and the time it takes. */
static void test_large_grid(void)
{
    const int W = 700, H = 500;
    size_t nv = (size_t)(W + 1) * (H + 1), nf = 2 * (size_t)W * H;
    double *pos = malloc(3 * nv * sizeof *pos);
    int32_t *tri = malloc(3 * nf * sizeof *tri);
    for (int j = 0; j <= H; j++)
        for (int i = 0; i <= W; i++) {
            double *p = pos + 3 * ((size_t)j * (W + 1) + (size_t)i);
            p[0] = i, p[1] = j, p[2] = 0.1 * sin(i * 0.1) * cos(j * 0.1);
        }
    size_t f = 0;
    for (int j = 0; j < H; j++)
        for (int i = 0; i < W; i++) {
            int32_t a = j * (W + 1) + i, b = a + 1, c = a + W + 2, d = a + W + 1;
            int32_t q[6] = {a, b, c, a, c, d};
            memcpy(tri + 3 * f, q, sizeof q);
            f += 2;
        }
    cm_mesh *m = mk(pos, nv, tri, nf);
    free(pos);
    free(tri);
    if (!m) return;
    double t0 = cm_now();
    cm_topology *t = expect(m, 1, CM_OK, -1, NULL);
    double t1 = cm_now();
    if (t) {
        CHECK_EQ_INT(t->n_boundary, 2 * (W + H));
        CHECK_EQ_INT(t->euler, 1);
        CHECK_EQ_INT(t->n_edges, (int64_t)nv + (int64_t)nf - 1);
        check_loop(m, t);
        printf("large grid: %zu faces, topology in %.3f s\n", nf, t1 - t0);
        cm_topology_free(t);
    }
    cm_mesh_free(m);
}

static cm_topology *load(const char *dir, const char *name, int require_disk, cm_status want, cm_mesh **mo)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    cm_mesh *m = NULL;
    cm_error e;
    cm_status s = cm_obj_read_file(path, NULL, &m, &e);
    CHECK_EQ_INT(s, CM_OK);
    if (s) { fprintf(stderr, "%s: %s\n", name, e.message); return NULL; }
    cm_topology *t = NULL;
    s = cm_topology_build(m, require_disk, &t, &e);
    if (s != want) fprintf(stderr, "%s: got %s (%s), want %s\n", name, cm_status_name(s), e.message, cm_status_name(want));
    CHECK_EQ_INT(s, want);
    if (mo) *mo = m;
    else cm_mesh_free(m);
    return t;
}

static void test_shared(void)
{
    const char *dir = cm_test_shared_meshes();
    if (!dir) return;
    /* Every OBJ that MANIFEST.md classes as a disk passes require_disk. */
    char path[1024];
    snprintf(path, sizeof path, "%s/MANIFEST.md", dir);
    char *man = cm_test_read_file(path, NULL);
    CHECK(man != NULL);
    int disks = 0;
    for (char *line = man; man && line && *line;) {
        char *nl = strchr(line, '\n');
        if (nl) *nl = 0;
        char name[256];
        if (line[0] == '|' && strstr(line, "| **disk** |") && sscanf(line, "| %255s", name) == 1 &&
            strstr(name, ".obj")) {
            cm_mesh *m = NULL;
            cm_topology *t = load(dir, name, 1, CM_OK, &m);
            if (t) {
                CHECK_EQ_INT(t->loops, 1);
                CHECK_EQ_INT(t->euler, 1);
                check_loop(m, t);
                disks++;
            }
            cm_topology_free(t);
            cm_mesh_free(m);
        }
        line = nl ? nl + 1 : NULL;
    }
    free(man);
    CHECK(disks >= 8);
    printf("shared: %d disk OBJ meshes pass require_disk\n", disks);

    cm_topology_free(load(dir, "3holes.obj", 1, CM_ERR_CLOSED, NULL));
    cm_topology_free(load(dir, "beetle-alt.obj", 1, CM_ERR_BOUNDARY_LOOPS, NULL));
    cm_topology_free(load(dir, "halftunnel.obj", 1, CM_ERR_BOUNDARY_LOOPS, NULL));
    cm_topology_free(load(dir, "stanford-bunny.obj", 1, CM_ERR_BOUNDARY_LOOPS, NULL));
    cm_topology_free(load(dir, "cow-nonmanifold.obj", 1, CM_ERR_NONMANIFOLD_VERTEX, NULL));
    cm_topology_free(load(dir, "cow-nonmanifold.obj", 0, CM_ERR_NONMANIFOLD_VERTEX, NULL));
    cm_topology_free(load(dir, "spot.obj", 1, CM_ERR_CLOSED, NULL));
    cm_topology_free(load(dir, "bunny-lowres.obj", 1, CM_ERR_CLOSED, NULL));
    cm_topology_free(load(dir, "horse_quad.obj", 1, CM_ERR_CLOSED, NULL));

    /* Counts from MANIFEST.md, with only the local checks. */
    struct { const char *name; int loops, unref, genus_closed; } cases[] = {
        {"beetle-alt.obj", 11, 0, -1}, {"halftunnel.obj", 3, 0, -1}, {"stanford-bunny.obj", 5, 1113, -1},
        {"3holes.obj", 0, 0, 3}, {"spot.obj", 0, 0, 0}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        cm_topology *t = load(dir, cases[i].name, 0, CM_OK, NULL);
        if (!t) continue;
        CHECK_EQ_INT(t->loops, cases[i].loops);
        CHECK_EQ_INT(t->unreferenced, cases[i].unref);
        CHECK_EQ_INT(t->components, 1);
        if (cases[i].genus_closed >= 0) CHECK_EQ_INT(t->euler, 2 - 2 * cases[i].genus_closed);
        cm_topology_free(t);
    }
    struct { const char *name; int nb; } bnd[] = {{"camelhead.obj", 56}, {"bunny-bottomcut.obj", 186}, {"grid.obj", 32}};
    for (size_t i = 0; i < 3; i++) {
        cm_topology *t = load(dir, bnd[i].name, 1, CM_OK, NULL);
        if (t) CHECK_EQ_INT(t->n_boundary, bnd[i].nb);
        cm_topology_free(t);
    }
}

int main(void)
{
    test_mesh_create();
    test_disk();
    test_tetrahedron();
    test_components();
    test_annulus();
    test_torus_and_cylinder();
    test_nonmanifold_edge();
    test_orientation();
    test_nonmanifold_vertex();
    test_degenerate();
    test_large_grid();
    test_shared();
    int rc = cm_test_finish("topology");
    if (rc == 0 && !cm_test_shared_meshes()) {
        printf("shared meshes absent: their checks skipped\n");
        return CM_TEST_SKIP;
    }
    return rc;
}
