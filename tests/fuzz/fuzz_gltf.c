/* fuzz_gltf.c - libFuzzer harness for core/io/gltf.cc (cm_gltf_read, also of
 * whole scenes, and cm_gltf_write). Any input must give a status, never a
 * crash, hang or leak; a scene read's parts must tile its mesh. When a mesh is read, it is written back (GLB and .gltf, once with an
 * ear split of its first triangle) with fake UVs, and each output must read
 * again with the expected counts: the writer's output is always valid input.
 * External buffers: the resolver hands out the input itself for every URI
 * (so a document can name itself as its .bin), and each write is also made
 * as a .gltf with its buffer apart (cm_gltf_write_ex, buffer_uri and an
 * image prefix), read back through a resolver that returns that buffer.
 * Seeds: tests/fuzz/corpus/gltf/. */
#include "circlemap_gltf.h"
#include "mesh.h"
#include "result.h"
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static void check(int ok)
{
    if (!ok) __builtin_trap();
}

typedef struct bytes {
    const void *p;
    size_t n;
} bytes;

/* Every URI resolves to the same bytes (user: a bytes). */
static int resolve_any(void *user, const char *uri, const void **data, size_t *len, char *why, size_t why_len)
{
    const bytes *b = user;
    check(uri != NULL && why != NULL && why_len > 0);
    *data = b->p;
    *len = b->n;
    return 0;
}

static void write_back(const cm_gltf *doc, const cm_mesh *m, const cm_gltf_options *opts, int split)
{
    cm_result r;
    memset(&r, 0, sizeof r);
    r.nv = m->nv + split;
    r.nf = m->nf + split;
    r.uv = malloc(2 * sizeof(double) * (size_t)r.nv);
    r.tri = malloc(3 * sizeof(int32_t) * (size_t)r.nf);
    r.tri_src = malloc(sizeof(int32_t) * (size_t)r.nf);
    int32_t parents[2];
    check(r.uv && r.tri && r.tri_src);
    for (int32_t v = 0; v < m->nv; v++) {
        /* world x, y squashed into a finite range (positions are finite) */
        r.uv[2 * v] = m->pos[3 * v] * 1e-300;
        r.uv[2 * v + 1] = (double)v;
    }
    memcpy(r.tri, m->tri, 3 * sizeof(int32_t) * (size_t)m->nf);
    for (int32_t t = 0; t < r.nf; t++) r.tri_src[t] = t < m->nf ? t : 0;
    if (split) {
        int32_t a = m->tri[0], b = m->tri[1], c = m->tri[2], k = m->nv;
        parents[0] = a;
        parents[1] = b;
        r.split_parents = parents;
        r.uv[2 * k] = 0;
        r.uv[2 * k + 1] = 0;
        r.tri[0] = a; r.tri[1] = k; r.tri[2] = c;
        r.tri[3 * m->nf] = k; r.tri[3 * m->nf + 1] = b; r.tri[3 * m->nf + 2] = c;
    }
    for (int binary = 0; binary <= 1; binary++) {
        char *out = NULL;
        size_t len = 0;
        cm_error err;
        cm_status st = cm_gltf_write(doc, m, &r, binary, &out, &len, &err);
        /* Writing a document that was read can only fail for lack of memory
         * or a document that tinygltf reads but cannot reproduce. */
        if (st != CM_OK) {
            check(out == NULL);
            continue;
        }
        cm_gltf *d2 = NULL;
        cm_mesh *m2 = NULL;
        cm_gltf_options o2 = *opts;
        o2.keep_seams = 1;
        st = cm_gltf_read(out, len, &o2, &d2, &m2, &err);
        check(st == CM_OK);
        check(m2->nv == r.nv && m2->nf == r.nf);
        check(cm_gltf_is_binary(d2) == binary);
        cm_gltf_free(d2);
        cm_mesh_free(m2);
        free(out);
    }
    /* .gltf with the buffer apart: the JSON names "b%20c.bin", the bytes come
     * back in bin and are what the re-read's resolver supplies. */
    cm_gltf_write_options wo = {.buffer_uri = "b%20c.bin", .image_uri_prefix = "../p/"};
    char *out = NULL;
    size_t len = 0;
    uint8_t *bin = NULL;
    size_t bin_len = 0;
    cm_error err;
    if (cm_gltf_write_ex(doc, m, &r, &wo, &out, &len, &bin, &bin_len, &err) == CM_OK) {
        check(out != NULL && bin != NULL);
        bytes b = {bin, bin_len};
        cm_gltf_options o2 = *opts;
        o2.keep_seams = 1;
        o2.resolve = resolve_any;
        o2.resolve_user = &b;
        cm_gltf *d2 = NULL;
        cm_mesh *m2 = NULL;
        check(cm_gltf_read(out, len, &o2, &d2, &m2, &err) == CM_OK);
        check(m2->nv == r.nv && m2->nf == r.nf && !cm_gltf_is_binary(d2));
        cm_gltf_free(d2);
        cm_mesh_free(m2);
    } else {
        check(out == NULL && bin == NULL);
    }
    free(out);
    free(bin);
    free(r.uv);
    free(r.tri);
    free(r.tri_src);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    cm_gltf_options opts;
    memset(&opts, 0, sizeof opts);
    bytes self = {data, size};
    opts.resolve = resolve_any;
    opts.resolve_user = &self;
    cm_gltf *doc = NULL;
    cm_mesh *m = NULL;
    cm_error err;
    cm_status st = cm_gltf_read(data, size, &opts, &doc, &m, &err);
    if (st == CM_ERR_BAD_OPTION) {
        /* several triangle primitives: take the first */
        opts.has_primitive = 1;
        st = cm_gltf_read(data, size, &opts, &doc, &m, &err);
    }
    check((st == CM_OK) == (doc != NULL && m != NULL));
    check(err.status == st);
    if (st == CM_OK) {
        check(m->nv > 0 && m->nf > 0);
        for (int64_t i = 0; i < 3 * (int64_t)m->nf; i++) check(m->tri[i] >= 0 && m->tri[i] < m->nv);
        /* Writing costs a copy of the model: only for modest documents. */
        if (size < 65536) {
            write_back(doc, m, &opts, 0);
            write_back(doc, m, &opts, 1);
        }
    }
    cm_gltf_free(doc);
    cm_mesh_free(m);

    /* The whole scene: the parts tile the mesh's vertices and triangles in
     * order, and every triangle stays inside its part. */
    cm_gltf_options all;
    memset(&all, 0, sizeof all);
    all.all_primitives = 1;
    all.resolve = resolve_any;
    all.resolve_user = &self;
    doc = NULL;
    m = NULL;
    st = cm_gltf_read(data, size, &all, &doc, &m, &err);
    check((st == CM_OK) == (doc != NULL && m != NULL));
    if (st == CM_OK) {
        size_t np = 0;
        const cm_gltf_part *parts = cm_gltf_parts(doc, &np);
        check(np >= 1 && parts != NULL);
        int32_t v0 = 0, f0 = 0;
        for (size_t i = 0; i < np; i++) {
            check(parts[i].first_vertex == v0 && parts[i].first_triangle == f0);
            check(parts[i].vertices > 0 && parts[i].triangles > 0);
            for (int64_t c = 3 * (int64_t)f0; c < 3 * (int64_t)(f0 + parts[i].triangles); c++)
                check(m->tri[c] >= v0 && m->tri[c] < v0 + parts[i].vertices);
            v0 += parts[i].vertices;
            f0 += parts[i].triangles;
        }
        check(v0 == m->nv && f0 == m->nf);
    }
    cm_gltf_free(doc);
    cm_mesh_free(m);
    return 0;
}
