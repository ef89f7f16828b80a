/* test_atlas.c - cm_atlas_build (core/atlas/atlas.c) on meshes made here:
 * a disk whose natural map meets the bounds (one chart, the pipeline's own
 * result), a sphere (closed genus 0: halved), a torus (cut graph), two
 * disjoint disks, a bowtie (non-manifold vertex), a strip with a reversed
 * face, a duplicated face and a face with a repeated index. Every atlas
 * must have every face in a chart (or counted as left out), UVs in [0,1]^2,
 * no flipped face and no overlapping pair (checked here by brute force with
 * the exact cm_uv_triangles_overlap, apart from the atlas's own count),
 * every chart within the bounds, and the same OBJ bytes twice. */
#include "testlib.h"
#include "circlemap.h"
#include "circlemap_atlas.h"
#include "overlap.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct tmesh {
    int nv, nf;
    double *pos;
    int32_t *tri;
} tmesh;

static void tm_free(tmesh *m) { free(m->pos); free(m->tri); }

/* Torus grid: nu x nw quads, two triangles each, outward normals. */
static tmesh torus(int nu, int nw, double R, double r)
{
    tmesh m = {nu * nw, 2 * nu * nw, malloc(sizeof(double) * 3 * nu * nw), malloc(sizeof(int32_t) * 6 * nu * nw)};
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < nw; j++) {
            double u = 2 * M_PI * i / nu, w = 2 * M_PI * j / nw;
            double *p = m.pos + 3 * (i * nw + j);
            p[0] = (R + r * cos(w)) * cos(u);
            p[1] = (R + r * cos(w)) * sin(u);
            p[2] = r * sin(w);
        }
    int k = 0;
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < nw; j++) {
            int a = i * nw + j, b = ((i + 1) % nu) * nw + j, c = ((i + 1) % nu) * nw + (j + 1) % nw,
                d = i * nw + (j + 1) % nw;
            int32_t t[6] = {a, b, c, a, c, d};
            memcpy(m.tri + 6 * k++, t, sizeof t);
        }
    return m;
}

/* Unit sphere: an octahedron with each face subdivided n x n, projected. */
static tmesh sphere(int n)
{
    static const double ax[6][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
    static const int face[8][3] = {{0, 1, 2}, {1, 3, 2}, {3, 4, 2}, {4, 0, 2}, {1, 0, 5}, {3, 1, 5}, {4, 3, 5}, {0, 4, 5}};
    int per = (n + 1) * (n + 2) / 2;
    tmesh m = {0, 0, malloc(sizeof(double) * 3 * 8 * per), malloc(sizeof(int32_t) * 3 * 8 * n * n)};
    /* vertices per face, then welded by position */
    int32_t *id = malloc(sizeof(int32_t) * 8 * per);
    for (int f = 0; f < 8; f++) {
        int idx = 0;
        for (int i = 0; i <= n; i++)
            for (int j = 0; j <= n - i; j++) {
                double p[3];
                for (int c = 0; c < 3; c++)
                    p[c] = (ax[face[f][0]][c] * (n - i - j) + ax[face[f][1]][c] * i + ax[face[f][2]][c] * j) / n;
                double l = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
                for (int c = 0; c < 3; c++) p[c] /= l;
                int found = -1;
                for (int v = 0; v < m.nv && found < 0; v++)
                    if (fabs(m.pos[3 * v] - p[0]) + fabs(m.pos[3 * v + 1] - p[1]) + fabs(m.pos[3 * v + 2] - p[2]) < 1e-12)
                        found = v;
                if (found < 0) {
                    memcpy(m.pos + 3 * m.nv, p, sizeof p);
                    found = m.nv++;
                }
                id[f * per + idx++] = found;
            }
        /* index of (i, j) in the face's list */
#define AT(i, j) id[f * per + ((i) * (n + 1) - (i) * ((i) - 1) / 2 + (j))]
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n - i; j++) {
                int32_t t1[3] = {AT(i, j), AT(i + 1, j), AT(i, j + 1)};
                memcpy(m.tri + 3 * m.nf++, t1, sizeof t1);
                if (j < n - i - 1) {
                    int32_t t2[3] = {AT(i + 1, j), AT(i + 1, j + 1), AT(i, j + 1)};
                    memcpy(m.tri + 3 * m.nf++, t2, sizeof t2);
                }
            }
#undef AT
    }
    free(id);
    return m;
}

/* A flat n x n grid in the plane z = z0, shifted by x0. */
static void grid_into(tmesh *m, int n, double x0, double z0)
{
    int v0 = m->nv;
    for (int i = 0; i <= n; i++)
        for (int j = 0; j <= n; j++) {
            double *p = m->pos + 3 * m->nv++;
            p[0] = x0 + (double)i / n;
            p[1] = (double)j / n;
            p[2] = z0 + 0.05 * sin(3.0 * i / n) * cos(2.0 * j / n);
        }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            int a = v0 + i * (n + 1) + j, b = a + (n + 1), c = b + 1, d = a + 1;
            int32_t t[6] = {a, b, c, a, c, d};
            memcpy(m->tri + 3 * m->nf, t, sizeof t);
            m->nf += 2;
        }
}

static tmesh grids(int count, int n)
{
    int nv = count * (n + 1) * (n + 1), nf = count * 2 * n * n;
    tmesh m = {0, 0, malloc(sizeof(double) * 3 * (nv + 8)), malloc(sizeof(int32_t) * 3 * (nf + 8))};
    for (int k = 0; k < count; k++) grid_into(&m, n, 1.5 * k, 0);
    return m;
}

/* Every check that any atlas must pass; returns the atlas (caller frees). */
static cm_atlas *check_atlas(const char *name, const tmesh *t, int expect_single, int min_charts)
{
    cm_mesh *mesh = NULL;
    cm_error err;
    CHECK(cm_mesh_create(t->pos, (size_t)t->nv, t->tri, (size_t)t->nf, &mesh, &err) == CM_OK);
    if (!mesh) return NULL;
    cm_atlas_options o;
    memset(&o, 0, sizeof o);
    cm_atlas *a = NULL;
    cm_status s = cm_atlas_build(mesh, &o, &a, &err);
    if (s != CM_OK) fprintf(stderr, "%s: %s: %s\n", name, cm_status_name(s), err.message);
    CHECK(s == CM_OK);
    if (!a) { cm_mesh_free(mesh); return NULL; }
    const cm_atlas_stats *st = cm_atlas_statistics(a);
    printf("%s: %d faces, %d pieces, %d charts, QC mean %.4f p99 %.4f, area p1 %.3f, seam %.3f, "
           "flips %lld, overlaps %lld, packing %.3f\n", name, t->nf, st->pieces, st->charts, st->qc_mean,
           st->qc_p99, st->area_p1, st->seam_ratio, (long long)st->flipped_faces,
           (long long)st->overlapping_pairs, st->pack_efficiency);
    CHECK_EQ_INT(st->single, expect_single);
    CHECK(st->charts >= min_charts);
    if (expect_single) {
        CHECK(cm_atlas_single(a) != NULL);
        cm_mesh_free(mesh);
        return a;
    }
    CHECK_EQ_INT(st->flipped_faces, 0);
    CHECK_EQ_INT(st->overlapping_pairs, 0);
    CHECK_LE(st->qc_mean, 1.05);
    CHECK_LE(st->qc_p99, 1.3);
    CHECK(st->area_p1 >= -2);
    size_t nc = 0;
    const cm_chart_info *ci = cm_atlas_charts(a, &nc);
    CHECK_EQ_INT(nc, st->charts);
    int64_t faces = 0;
    for (size_t i = 0; i < nc; i++) {
        faces += ci[i].faces;
        if (ci[i].faces > 1) {
            CHECK_LE(ci[i].qc_mean, 1.05);
            CHECK_LE(ci[i].qc_p99, 1.3);
            CHECK(ci[i].area_p1 >= -2);
        }
    }
    CHECK_EQ_INT(faces + st->repeated_index_faces, t->nf);
    /* UVs inside the square; corners valid and on their own vertex */
    size_t nuv = cm_atlas_uv_count(a);
    const double *uv = cm_atlas_uv(a);
    const int32_t *uvv = cm_atlas_uv_vertex(a), *cu = cm_atlas_corner_uv(a);
    const uint8_t *rev = cm_atlas_face_reversed(a);
    const int32_t *fc = cm_atlas_face_chart(a);
    for (size_t i = 0; i < 2 * nuv; i++) CHECK(uv[i] >= 0 && uv[i] <= 1);
    for (int f = 0; f < t->nf; f++)
        for (int k = 0; k < 3; k++) {
            int32_t c = cu[3 * f + k];
            CHECK(c >= 0 && (size_t)c < nuv);
            if (c >= 0 && (size_t)c < nuv) CHECK_EQ_INT(uvv[c], cm_mesh_triangles(mesh)[3 * f + k]);
        }
    /* an independent brute-force overlap check with the exact predicate */
    int64_t pairs = 0, flips = 0;
    for (int f = 0; f < t->nf; f++) {
        if (fc[f] < 0) continue;
        int32_t p[3] = {cu[3 * f], cu[3 * f + (rev[f] ? 2 : 1)], cu[3 * f + (rev[f] ? 1 : 2)]};
        if (cm_orient2d(uv + 2 * p[0], uv + 2 * p[1], uv + 2 * p[2]) <= 0) flips++;
        for (int g = f + 1; g < t->nf && t->nf <= 4000; g++) {
            if (fc[g] < 0) continue;
            int32_t q[3] = {cu[3 * g], cu[3 * g + (rev[g] ? 2 : 1)], cu[3 * g + (rev[g] ? 1 : 2)]};
            if (cm_uv_triangles_overlap(uv + 2 * p[0], uv + 2 * p[1], uv + 2 * p[2],
                                        uv + 2 * q[0], uv + 2 * q[1], uv + 2 * q[2])) pairs++;
        }
    }
    CHECK_EQ_INT(flips, 0);
    CHECK_EQ_INT(pairs, 0);
    /* determinism: the same bytes twice */
    char *b1 = NULL, *b2 = NULL;
    size_t l1 = 0, l2 = 0;
    cm_atlas *again = NULL;
    CHECK(cm_atlas_obj_write(mesh, a, &b1, &l1, &err) == CM_OK);
    CHECK(cm_atlas_build(mesh, &o, &again, &err) == CM_OK);
    if (again) CHECK(cm_atlas_obj_write(mesh, again, &b2, &l2, &err) == CM_OK);
    CHECK(b1 && b2 && l1 == l2 && memcmp(b1, b2, l1) == 0);
    free(b1);
    free(b2);
    cm_atlas_free(again);
    cm_mesh_free(mesh);
    return a;
}

int main(void)
{
    /* a gently curved disk: its own map meets the bounds, one chart */
    tmesh g = grids(1, 12);
    cm_atlas_free(check_atlas("disk", &g, 1, 1));
    tm_free(&g);

    /* two disjoint disks: two pieces, two charts */
    tmesh g2 = grids(2, 8);
    cm_atlas *a = check_atlas("two disks", &g2, 0, 2);
    if (a) CHECK_EQ_INT(cm_atlas_statistics(a)->pieces, 2);
    cm_atlas_free(a);

    /* a bowtie: the second grid moved so that its corner (0, 0) lies on
     * the first grid's corner (8, 8), and the two vertices merged; each
     * grid is then one disk chart */
    tmesh bt = g2;
    int corner = 8 * 9 + 8; /* (i=8, j=8) of the first grid */
    int other = 81;          /* (0, 0) of the second grid */
    double shift[3] = {bt.pos[3 * corner] - bt.pos[3 * other], bt.pos[3 * corner + 1] - bt.pos[3 * other + 1],
                       bt.pos[3 * corner + 2] - bt.pos[3 * other + 2]};
    for (int v = 81; v < bt.nv; v++)
        for (int c = 0; c < 3; c++) bt.pos[3 * v + c] += shift[c];
    for (int k = 0; k < 3 * bt.nf; k++)
        if (bt.tri[k] == other) bt.tri[k] = corner;
    a = check_atlas("bowtie", &bt, 0, 2);
    /* two pieces; each may be halved again for packing (pack_split.h) */
    if (a) CHECK(cm_atlas_statistics(a)->charts >= 2 && cm_atlas_statistics(a)->pieces == 2);
    if (a) {
        CHECK_EQ_INT(cm_atlas_statistics(a)->nonmanifold_vertices, 1);
        CHECK_EQ_INT(cm_atlas_statistics(a)->unreferenced_vertices, 1);
    }
    cm_atlas_free(a);

    /* one face reversed, one duplicated, one with a repeated index */
    tmesh w = grids(1, 6);
    int32_t x = w.tri[3 * 5 + 1];
    w.tri[3 * 5 + 1] = w.tri[3 * 5 + 2];
    w.tri[3 * 5 + 2] = x;
    memcpy(w.tri + 3 * w.nf, w.tri + 3 * 10, 3 * sizeof *w.tri);
    w.nf++;
    int32_t rep[3] = {w.tri[0], w.tri[0], w.tri[1]};
    memcpy(w.tri + 3 * w.nf, rep, sizeof rep);
    w.nf++;
    a = check_atlas("repairs", &w, 0, 2);
    if (a) {
        const cm_atlas_stats *st = cm_atlas_statistics(a);
        CHECK_EQ_INT(st->faces_reversed, 1);
        CHECK_EQ_INT(st->duplicate_faces, 1);
        CHECK_EQ_INT(st->repeated_index_faces, 1);
    }
    cm_atlas_free(a);
    tm_free(&w);
    tm_free(&g2);

    /* a sphere: closed genus 0, no cut graph opens it: halved */
    tmesh sp = sphere(10);
    a = check_atlas("sphere", &sp, 0, 2);
    if (a) CHECK(cm_atlas_statistics(a)->splits >= 1);
    cm_atlas_free(a);
    tm_free(&sp);

    /* a torus: genus 1 */
    tmesh to = torus(40, 16, 1.0, 0.35);
    a = check_atlas("torus", &to, 0, 1);
    cm_atlas_free(a);
    tm_free(&to);

    /* a prescribed boundary on a mesh that is not one disk: a clear refusal */
    tmesh t2 = grids(2, 4);
    cm_mesh *mesh = NULL;
    cm_error err;
    CHECK(cm_mesh_create(t2.pos, (size_t)t2.nv, t2.tri, (size_t)t2.nf, &mesh, &err) == CM_OK);
    cm_atlas_options o;
    memset(&o, 0, sizeof o);
    o.map.boundary = CM_BOUNDARY_DISK;
    a = NULL;
    CHECK(cm_atlas_build(mesh, &o, &a, &err) == CM_ERR_BAD_OPTION);
    CHECK(a == NULL);
    CHECK(strstr(err.message, "disk") != NULL);
    o.map.boundary = CM_BOUNDARY_NATURAL;
    o.charts = CM_CHARTS_SINGLE;
    CHECK(cm_atlas_build(mesh, &o, &a, &err) == CM_ERR_COMPONENTS);
    cm_mesh_free(mesh);
    tm_free(&t2);
    return cm_test_finish("atlas");
}
