/* test_gltf_shared.c - core/io/gltf.cc on the shared glTF files (MANIFEST.md):
 * counts, welding, transforms, the negative Draco case, and that writing
 * UVs back and reading the output again gives the same mesh (GLB, .gltf
 * with data: URIs, and .gltf with its buffer apart read back through a
 * resolver). Skips (77) when the shared mesh directory is absent. */
#include "testlib.h"
#include "circlemap_gltf.h"
#include "mesh.h"
#include "result.h"
#include <stdint.h>
#include <string.h>
#include <time.h>

static const char *dir;

/* Read dir/name; returns the status, fills *doc and *mesh (NULL on failure). */
static cm_status load(const char *name, const cm_gltf_options *opts, cm_gltf **doc, cm_mesh **mesh,
                      cm_error *err)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    size_t len = 0;
    char *buf = cm_test_read_file(path, &len);
    if (!buf) {
        fprintf(stderr, "cannot read %s\n", path);
        cm_test_failures++;
        *doc = NULL;
        *mesh = NULL;
        return CM_ERR_IO;
    }
    cm_status st = cm_gltf_read(buf, len, opts, doc, mesh, err);
    free(buf);
    return st;
}

/* Number of distinct vertices referenced by the triangles. */
static int64_t referenced(const cm_mesh *m)
{
    char *used = calloc((size_t)m->nv, 1);
    int64_t n = 0;
    for (int64_t i = 0; i < 3 * (int64_t)m->nf; i++)
        if (!used[m->tri[i]]) { used[m->tri[i]] = 1; n++; }
    free(used);
    return n;
}

/* A result with uv = (x, y) of the world position, to write back. */
static cm_result *fake_result(const cm_mesh *m)
{
    cm_result *r = calloc(1, sizeof *r);
    r->nv = m->nv;
    r->nf = m->nf;
    r->uv = malloc(2 * (size_t)m->nv * sizeof(double));
    r->tri = malloc(3 * (size_t)m->nf * sizeof(int32_t));
    for (int32_t v = 0; v < m->nv; v++) {
        int32_t s = m->weld_rep ? m->weld_rep[v] : v;
        r->uv[2 * v] = m->pos[3 * s];
        r->uv[2 * v + 1] = m->pos[3 * s + 1];
    }
    memcpy(r->tri, m->tri, 3 * (size_t)m->nf * sizeof(int32_t));
    return r;
}

static void free_result(cm_result *r)
{
    if (!r) return;
    free(r->uv);
    free(r->tri);
    free(r);
}

/* The one external buffer, "out.bin" (user: the bytes and their length). */
typedef struct bin_file {
    const uint8_t *p;
    size_t n;
    int calls;
} bin_file;

static int resolve_bin(void *user, const char *uri, const void **data, size_t *len, char *why, size_t why_len)
{
    bin_file *b = user;
    b->calls++;
    if (strcmp(uri, "out.bin") != 0) {
        snprintf(why, why_len, "only out.bin exists");
        return 1;
    }
    *data = b->p;
    *len = b->n;
    return 0;
}

/* Write back as .gltf (0), GLB (1) and .gltf with the buffer in "out.bin"
 * (2), and check the re-read mesh is the same. */
static void roundtrip(const char *name, const cm_gltf *doc, const cm_mesh *m)
{
    cm_result *r = fake_result(m);
    for (int form = 0; form <= 2; form++) {
        const int binary = form == 1;
        char *out = NULL;
        size_t len = 0;
        uint8_t *bin = NULL;
        size_t bin_len = 0;
        cm_error err;
        cm_gltf_write_options wo = {.binary = binary, .buffer_uri = form == 2 ? "out.bin" : NULL};
        cm_status st = cm_gltf_write_ex(doc, m, r, &wo, &out, &len, &bin, &bin_len, &err);
        CHECK_EQ_INT(st, CM_OK);
        if (st) { fprintf(stderr, "%s: write: %s\n", name, err.message); continue; }
        CHECK((form == 2) == (bin != NULL));
        bin_file bf = {bin, bin_len, 0};
        cm_gltf_options ro = {.resolve = resolve_bin, .resolve_user = &bf};
        cm_gltf *d2 = NULL;
        cm_mesh *m2 = NULL;
        st = cm_gltf_read(out, len, &ro, &d2, &m2, &err);
        CHECK_EQ_INT(bf.calls, form == 2 ? 1 : 0);
        CHECK_EQ_INT(st, CM_OK);
        if (st == CM_OK) {
            CHECK_EQ_INT(cm_gltf_is_binary(d2), binary);
            CHECK_EQ_INT(m2->nv, m->nv);
            CHECK_EQ_INT(m2->nf, m->nf);
            int same = m2->nv == m->nv && m2->nf == m->nf;
            for (int64_t i = 0; same && i < 3 * (int64_t)m->nv; i++) same = m2->pos[i] == m->pos[i];
            for (int64_t i = 0; same && i < 3 * (int64_t)m->nf; i++) same = m2->tri[i] == m->tri[i];
            CHECK(same);
        } else {
            fprintf(stderr, "%s: re-read: %s\n", name, err.message);
        }
        cm_gltf_free(d2);
        cm_mesh_free(m2);
        free(out);
        free(bin);
    }
    free_result(r);
}

int main(void)
{
    dir = cm_test_shared_meshes();
    if (!dir) return CM_TEST_SKIP;
    cm_error err;
    cm_gltf *doc;
    cm_mesh *m;

    /* Asset-generator squares: strip, fan, uint32-indexed triangles. */
    const char *squares[] = {"Mesh_PrimitiveMode_04-embedded.gltf", "Mesh_PrimitiveMode_05-embedded.gltf",
                             "Mesh_PrimitiveMode_13-embedded.gltf"};
    for (int i = 0; i < 3; i++) {
        cm_status st = load(squares[i], NULL, &doc, &m, &err);
        CHECK_EQ_INT(st, CM_OK);
        if (st) { fprintf(stderr, "%s: %s\n", squares[i], err.message); continue; }
        CHECK_EQ_INT(m->nv, 4);
        CHECK_EQ_INT(m->nf, 2);
        CHECK_EQ_INT(referenced(m), 4);
        CHECK_EQ_INT(m->welded_vertices, 0);
        roundtrip(squares[i], doc, m);
        cm_gltf_free(doc);
        cm_mesh_free(m);
    }

    /* Sparse: 14 vertices, 12 triangles, two rows of 7 at y = 0 and 1;
     * the sparse values move top-row vertices 8, 10 and 12 to y = 2, 3, 4. */
    {
        cm_status st = load("SimpleSparseAccessor.gltf", NULL, &doc, &m, &err);
        CHECK_EQ_INT(st, CM_OK);
        if (st == CM_OK) {
            CHECK_EQ_INT(m->nv, 14);
            CHECK_EQ_INT(m->nf, 12);
            int displaced = 0;
            for (int v = 0; v < m->nv; v++)
                if (m->pos[3 * v + 1] > 1.5) displaced++;
            CHECK_EQ_INT(displaced, 3);
            CHECK_NEAR(m->pos[3 * 8 + 1], 2.0, 1e-6);
            CHECK_NEAR(m->pos[3 * 10 + 1], 3.0, 1e-6);
            CHECK_NEAR(m->pos[3 * 12 + 1], 4.0, 1e-6);
            CHECK_NEAR(m->pos[3 * 9 + 1], 1.0, 1e-6);
            roundtrip("SimpleSparseAccessor", doc, m);
            cm_gltf_free(doc);
            cm_mesh_free(m);
        } else {
            fprintf(stderr, "SimpleSparseAccessor: %s\n", err.message);
        }
    }

    /* BoxTextured: 24 vertices (split per face), 12 triangles; welded the
     * triangles use 8 corners (a closed cube). The GLB's root node has a
     * matrix that swaps y and z: world z = -local y. */
    const char *boxes[] = {"BoxTextured.glb", "BoxTextured-embedded.gltf"};
    for (int i = 0; i < 2; i++) {
        cm_status st = load(boxes[i], NULL, &doc, &m, &err);
        CHECK_EQ_INT(st, CM_OK);
        if (st) { fprintf(stderr, "%s: %s\n", boxes[i], err.message); continue; }
        CHECK_EQ_INT(m->nv, 24);
        CHECK_EQ_INT(m->nf, 12);
        CHECK_EQ_INT(referenced(m), 8);
        CHECK_EQ_INT(m->welded_vertices, 16);
        CHECK_EQ_INT(cm_gltf_is_binary(doc), i == 0);
        roundtrip(boxes[i], doc, m);
        cm_gltf_free(doc);
        cm_mesh_free(m);
        cm_gltf_options keep = {0};
        keep.keep_seams = 1;
        st = load(boxes[i], &keep, &doc, &m, &err);
        CHECK_EQ_INT(st, CM_OK);
        if (st == CM_OK) {
            CHECK_EQ_INT(referenced(m), 24);
            CHECK(m->weld_rep == NULL);
        }
        cm_gltf_free(doc);
        cm_mesh_free(m);
    }

    /* Draco required: refused by name, although its .bin is absent. */
    {
        cm_status st = load("Box-Draco.gltf", NULL, &doc, &m, &err);
        CHECK_EQ_INT(st, CM_ERR_UNSUPPORTED);
        CHECK(strstr(err.message, "KHR_draco_mesh_compression") != NULL);
        CHECK(doc == NULL && m == NULL);
    }

    /* One mesh instanced by two nodes: read through the first (no
     * translation), 3 vertices of the triangle at the origin. */
    {
        cm_status st = load("SimpleMeshes.gltf", NULL, &doc, &m, &err);
        CHECK_EQ_INT(st, CM_OK);
        if (st == CM_OK) {
            CHECK_EQ_INT(m->nv, 3);
            CHECK_EQ_INT(m->nf, 1);
            double minx = 1e9;
            for (int v = 0; v < m->nv; v++) minx = m->pos[3 * v] < minx ? m->pos[3 * v] : minx;
            CHECK_NEAR(minx, 0.0, 0.0);
            roundtrip("SimpleMeshes", doc, m);
        }
        cm_gltf_free(doc);
        cm_mesh_free(m);
    }

    /* Morph targets are ignored for reading (base shape); a UV-seam sphere. */
    {
        cm_status st = load("AnimatedMorphSphere-embedded.gltf", NULL, &doc, &m, &err);
        CHECK_EQ_INT(st, CM_OK);
        if (st == CM_OK) {
            CHECK_EQ_INT(m->nv, 1876);
            CHECK_EQ_INT(m->nf, 960);
            CHECK(m->welded_vertices > 0);
            roundtrip("AnimatedMorphSphere", doc, m);
        } else {
            fprintf(stderr, "AnimatedMorphSphere: %s\n", err.message);
        }
        cm_gltf_free(doc);
        cm_mesh_free(m);
    }

    /* A GLB from a third-party exporter (assimp). */
    {
        double t0 = (double)clock() / CLOCKS_PER_SEC;
        cm_status st = load("camelhead-assimp.glb", NULL, &doc, &m, &err);
        double t1 = (double)clock() / CLOCKS_PER_SEC;
        CHECK_EQ_INT(st, CM_OK);
        if (st == CM_OK) {
            CHECK_EQ_INT(m->nv, 11381);
            CHECK_EQ_INT(m->nf, 22704);
            CHECK_EQ_INT(referenced(m), 11381);
            printf("camelhead-assimp.glb read in %.3f s cpu\n", t1 - t0);
            roundtrip("camelhead", doc, m);
        } else {
            fprintf(stderr, "camelhead: %s\n", err.message);
        }
        cm_gltf_free(doc);
        cm_mesh_free(m);
    }
    return cm_test_finish("test_gltf_shared");
}
