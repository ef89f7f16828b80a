/* test_gltf.c - core/io/gltf.cc on small glTF documents built here: the three
 * triangle modes, index types, sparse and quantized positions, node
 * transforms, welding, every refusal (compressed extensions, external URIs,
 * overruns, bad indices, references that are not indices of their array,
 * several primitives, garbage), and writing UVs back:
 * the output is taken apart with an independent reader (jansson + base64
 * here) to check TEXCOORD_0, the moved old set, materials, nodes, extras,
 * images and the ear-split rewrite. */
#include "testlib.h"
#include "circlemap_gltf.h"
#include "mesh.h"
#include "result.h"
#include <dirent.h>
#include <jansson.h>
#include <stdint.h>
#include <string.h>

/* ---- building documents ------------------------------------------------- */

typedef struct blob {
    uint8_t b[4096];
    size_t n;
} blob;

static void put_u8(blob *x, unsigned v) { x->b[x->n++] = (uint8_t)v; }
static void put_u16(blob *x, unsigned v) { put_u8(x, v & 0xff); put_u8(x, v >> 8); }
static void put_u32(blob *x, uint32_t v) { put_u16(x, v & 0xffff); put_u16(x, v >> 16); }
static void put_f32(blob *x, float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    put_u32(x, u);
}
static void pad4(blob *x) { while (x->n % 4) put_u8(x, 0); }

static const float square[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
static void put_square(blob *x)
{
    for (int v = 0; v < 4; v++)
        for (int c = 0; c < 3; c++) put_f32(x, square[v][c]);
}

static const char b64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

static char *base64(const uint8_t *p, size_t n)
{
    char *s = malloc(4 * (n / 3 + 1) + 1), *o = s;
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = (uint32_t)p[i] << 16 | (i + 1 < n ? (uint32_t)p[i + 1] << 8 : 0) | (i + 2 < n ? p[i + 2] : 0);
        *o++ = b64[v >> 18 & 63];
        *o++ = b64[v >> 12 & 63];
        *o++ = i + 1 < n ? b64[v >> 6 & 63] : '=';
        *o++ = i + 2 < n ? b64[v & 63] : '=';
    }
    *o = 0;
    return s;
}

static uint8_t *unbase64(const char *s, size_t *n)
{
    size_t len = strlen(s);
    uint8_t *out = malloc(len / 4 * 3 + 3);
    uint32_t acc = 0;
    int bits = 0;
    *n = 0;
    for (size_t i = 0; i < len && s[i] != '='; i++) {
        const char *q = strchr(b64, s[i]);
        if (!q || !*q) continue;
        acc = acc << 6 | (uint32_t)(q - b64);
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            out[(*n)++] = (uint8_t)(acc >> bits);
        }
    }
    return out;
}

/* A .gltf text: body (with ' for ") inside {asset, BODY, buffers:[x]}. */
static char *doc(const char *body, const blob *x)
{
    char *enc = base64(x->b, x->n);
    size_t cap = strlen(body) + strlen(enc) + 256;
    char *s = malloc(cap);
    snprintf(s, cap, "{'asset':{'version':'2.0'},%s,'buffers':[{'byteLength':%zu,"
             "'uri':'data:application/octet-stream;base64,%s'}]}", body, x->n, enc);
    for (char *c = s; *c; c++)
        if (*c == '\'') *c = '"';
    free(enc);
    return s;
}

/* Same with a single quote translation but no buffer (for refusals). */
static char *text(const char *body)
{
    char *s = strdup(body);
    for (char *c = s; *c; c++)
        if (*c == '\'') *c = '"';
    return s;
}

static cm_status rd(const char *s, const cm_gltf_options *o, cm_gltf **d, cm_mesh **m, cm_error *e)
{
    return cm_gltf_read(s, strlen(s), o, d, m, e);
}

/* Read and expect status st; frees everything. */
static void expect(const char *s, const cm_gltf_options *o, cm_status st, const char *needle)
{
    cm_gltf *d = (cm_gltf *)1;
    cm_mesh *m = (cm_mesh *)1;
    cm_error e;
    cm_status got = rd(s, o, &d, &m, &e);
    CHECK_EQ_INT(got, st);
    if (st != CM_OK) CHECK(d == NULL && m == NULL);
    CHECK_EQ_INT(e.status, got);
    if (getenv("CM_TEST_VERBOSE")) printf("  %s: %s\n", cm_status_name(got), e.message);
    if (needle && !strstr(e.message, needle)) {
        fprintf(stderr, "message \"%s\" lacks \"%s\"\n", e.message, needle);
        CHECK(0);
    }
    cm_gltf_free(d == (cm_gltf *)1 ? NULL : d);
    cm_mesh_free(m == (cm_mesh *)1 ? NULL : m);
}

static int tri_is(const cm_mesh *m, int f, int a, int b, int c)
{
    return m->tri[3 * f] == a && m->tri[3 * f + 1] == b && m->tri[3 * f + 2] == c;
}

/* ---- reading ------------------------------------------------------------ */

/* bufferView 0: indices (ushort), bufferView 1: positions; one square. */
static const char *square_body =
    "'scene':0,'scenes':[{'nodes':[0]}],'nodes':[{'mesh':0}],"
    "'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
    "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48}],"
    "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
    "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3','min':[0,0,0],'max':[1,1,0]}]";

static void square_blob(blob *x)
{
    x->n = 0;
    unsigned idx[6] = {0, 1, 2, 0, 2, 3};
    for (int i = 0; i < 6; i++) put_u16(x, idx[i]);
    put_square(x);
}

static void test_square(void)
{
    blob x;
    square_blob(&x);
    char *s = doc(square_body, &x);
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_EQ_INT(m->nv, 4);
        CHECK_EQ_INT(m->nf, 2);
        CHECK(tri_is(m, 0, 0, 1, 2) && tri_is(m, 1, 0, 2, 3));
        CHECK_EQ_INT(m->input_faces, 2);
        CHECK_EQ_INT(m->welded_vertices, 0);
        CHECK(m->weld_rep != NULL && m->weld_rep[3] == 3);
        CHECK(m->tri_line == NULL && m->normals == NULL);
        CHECK_NEAR(m->pos[3 * 2 + 0], 1.0, 0.0);
        CHECK_NEAR(m->pos[3 * 2 + 1], 1.0, 0.0);
        CHECK_EQ_INT(cm_gltf_is_binary(d), 0);
        CHECK_EQ_INT(cm_mesh_vertex_count(m), 4);
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);
}

static void test_strip_fan(void)
{
    /* Strip with a restart: indices 0 1 2 2 3 4 give (0,1,2), two
     * degenerate triangles (dropped), and i = 3 (odd): (2, 4, 3). */
    blob x = {{0}, 0};
    unsigned idx[6] = {0, 1, 2, 2, 3, 4};
    for (int i = 0; i < 6; i++) put_u8(&x, idx[i]);
    pad4(&x);
    for (int v = 0; v < 5; v++) { put_f32(&x, (float)v); put_f32(&x, (float)(v % 2)); put_f32(&x, 0); }
    char *s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0,'mode':5}]}],"
                  "'bufferViews':[{'buffer':0,'byteLength':6},{'buffer':0,'byteOffset':8,'byteLength':60}],"
                  "'accessors':[{'bufferView':0,'componentType':5121,'count':6,'type':'SCALAR'},"
                  "{'bufferView':1,'componentType':5126,'count':5,'type':'VEC3'}]", &x);
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_EQ_INT(m->nf, 2);
        CHECK_EQ_INT(m->input_faces, 4);
        CHECK(tri_is(m, 0, 0, 1, 2));
        CHECK(tri_is(m, 1, 2, 4, 3));
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);

    /* Strip without indices: (0,1,2), (1,3,2). */
    x.n = 0;
    put_square(&x);
    s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':0},'mode':5}]}],"
            "'bufferViews':[{'buffer':0,'byteLength':48}],"
            "'accessors':[{'bufferView':0,'componentType':5126,'count':4,'type':'VEC3'}]", &x);
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_EQ_INT(m->nf, 2);
        CHECK(tri_is(m, 0, 0, 1, 2) && tri_is(m, 1, 1, 3, 2));
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);

    /* Fan without indices over 5 vertices: (0,1,2), (0,2,3), (0,3,4). */
    x.n = 0;
    for (int v = 0; v < 5; v++) { put_f32(&x, (float)v); put_f32(&x, (float)(v * v)); put_f32(&x, 0); }
    s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':0},'mode':6}]}],"
            "'bufferViews':[{'buffer':0,'byteLength':60}],"
            "'accessors':[{'bufferView':0,'componentType':5126,'count':5,'type':'VEC3'}]", &x);
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_EQ_INT(m->nf, 3);
        CHECK(tri_is(m, 0, 0, 1, 2) && tri_is(m, 1, 0, 2, 3) && tri_is(m, 2, 0, 3, 4));
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);

    /* TRIANGLES without indices, 7 vertices: 2 triangles, 1 left over. */
    x.n = 0;
    for (int v = 0; v < 7; v++) { put_f32(&x, (float)v); put_f32(&x, (float)(v % 3)); put_f32(&x, 1); }
    s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':0}}]}],"
            "'bufferViews':[{'buffer':0,'byteLength':84}],"
            "'accessors':[{'bufferView':0,'componentType':5126,'count':7,'type':'VEC3'}]", &x);
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_EQ_INT(m->nv, 7);
        CHECK_EQ_INT(m->nf, 2);
        CHECK(tri_is(m, 1, 3, 4, 5));
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);
}

static void test_uint_indices_and_stride(void)
{
    /* uint32 indices, positions interleaved with a 4-byte pad (stride 16). */
    blob x = {{0}, 0};
    unsigned idx[6] = {0, 1, 2, 0, 2, 3};
    for (int i = 0; i < 6; i++) put_u32(&x, idx[i]);
    for (int v = 0; v < 4; v++) {
        for (int c = 0; c < 3; c++) put_f32(&x, square[v][c] * 2);
        put_f32(&x, -99);
    }
    char *s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
                  "'bufferViews':[{'buffer':0,'byteLength':24},"
                  "{'buffer':0,'byteOffset':24,'byteLength':64,'byteStride':16}],"
                  "'accessors':[{'bufferView':0,'componentType':5125,'count':6,'type':'SCALAR'},"
                  "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3'}]", &x);
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_EQ_INT(m->nf, 2);
        CHECK_NEAR(m->pos[3 * 3 + 1], 2.0, 0.0);
        CHECK_NEAR(m->pos[3 * 3 + 0], 0.0, 0.0);
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);

    /* A stride smaller than the element. */
    s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
            "'bufferViews':[{'buffer':0,'byteLength':24},"
            "{'buffer':0,'byteOffset':24,'byteLength':64,'byteStride':8}],"
            "'accessors':[{'bufferView':0,'componentType':5125,'count':6,'type':'SCALAR'},"
            "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3'}]", &x);
    expect(s, NULL, CM_ERR_PARSE, "byteStride 8");
    free(s);
}

static void test_sparse(void)
{
    /* Square plus sparse: vertex 2 becomes (2, 2, 5). */
    blob x;
    square_blob(&x);
    size_t sparse_at = x.n;
    put_u16(&x, 2);
    pad4(&x);
    put_f32(&x, 2); put_f32(&x, 2); put_f32(&x, 5);
    char body[2048];
    snprintf(body, sizeof body,
             "'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
             "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48},"
             "{'buffer':0,'byteOffset':%zu,'byteLength':2},{'buffer':0,'byteOffset':%zu,'byteLength':12}],"
             "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
             "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3','sparse':{'count':1,"
             "'indices':{'bufferView':2,'componentType':5123},'values':{'bufferView':3}}}]",
             sparse_at, sparse_at + 4);
    char *s = doc(body, &x);
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_NEAR(m->pos[6], 2.0, 0.0);
        CHECK_NEAR(m->pos[7], 2.0, 0.0);
        CHECK_NEAR(m->pos[8], 5.0, 0.0);
        CHECK_NEAR(m->pos[3], 1.0, 0.0);
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);

    /* Sparse index 9 >= count 4. */
    x.b[sparse_at] = 9;
    s = doc(body, &x);
    expect(s, NULL, CM_ERR_INDEX_RANGE, "sparse index 9");
    free(s);

    /* Sparse values past their view: count 2 with a 12-byte view. */
    x.b[sparse_at] = 1;
    char body2[2048];
    snprintf(body2, sizeof body2, "%s", body);
    char *c = strstr(body2, "'count':1,");
    c[8] = '2';
    s = doc(body2, &x);
    expect(s, NULL, CM_ERR_INDEX_RANGE, "sparse");
    free(s);
}

static void test_quantized(void)
{
    /* ushort normalized positions (KHR_mesh_quantization). */
    blob x = {{0}, 0};
    unsigned idx[6] = {0, 1, 2, 0, 2, 3};
    for (int i = 0; i < 6; i++) put_u16(&x, idx[i]);
    for (int v = 0; v < 4; v++) {
        for (int c = 0; c < 3; c++) put_u16(&x, square[v][c] ? 65535u : (c == 2 ? 32768u : 0u));
        put_u16(&x, 0); /* pad each element to 8 bytes */
    }
    char *s = doc("'extensionsUsed':['KHR_mesh_quantization'],'extensionsRequired':['KHR_mesh_quantization'],"
                  "'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
                  "'bufferViews':[{'buffer':0,'byteLength':12},"
                  "{'buffer':0,'byteOffset':12,'byteLength':32,'byteStride':8}],"
                  "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
                  "{'bufferView':1,'componentType':5123,'normalized':true,'count':4,'type':'VEC3'}]", &x);
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_NEAR(m->pos[3 * 2 + 0], 1.0, 0.0);
        CHECK_NEAR(m->pos[3 * 2 + 1], 1.0, 0.0);
        CHECK_NEAR(m->pos[3 * 2 + 2], 32768.0 / 65535.0, 1e-15);
        CHECK_NEAR(m->pos[3 * 3 + 0], 0.0, 0.0);
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);

    /* signed byte normalized: -128 and -127 both decode to -1, 127 to 1;
     * not normalized: the integer itself. */
    for (int norm = 0; norm <= 1; norm++) {
        x.n = 0;
        int8_t vals[3][3] = {{-128, 0, 0}, {127, 0, 0}, {0, 127, -127}};
        for (int v = 0; v < 3; v++) {
            for (int c = 0; c < 3; c++) put_u8(&x, (uint8_t)vals[v][c]);
            put_u8(&x, 0);
        }
        s = doc(norm ? "'meshes':[{'primitives':[{'attributes':{'POSITION':0}}]}],"
                       "'bufferViews':[{'buffer':0,'byteLength':12,'byteStride':4}],"
                       "'accessors':[{'bufferView':0,'componentType':5120,'normalized':true,'count':3,'type':'VEC3'}]"
                     : "'meshes':[{'primitives':[{'attributes':{'POSITION':0}}]}],"
                       "'bufferViews':[{'buffer':0,'byteLength':12,'byteStride':4}],"
                       "'accessors':[{'bufferView':0,'componentType':5120,'count':3,'type':'VEC3'}]", &x);
        CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
        if (m) {
            CHECK_NEAR(m->pos[0], norm ? -1.0 : -128.0, 0.0);
            CHECK_NEAR(m->pos[3], norm ? 1.0 : 127.0, 0.0);
            CHECK_NEAR(m->pos[8], norm ? -1.0 : -127.0, 0.0);
        }
        cm_gltf_free(d);
        cm_mesh_free(m);
        free(s);
    }
}

static void test_transforms(void)
{
    blob x;
    square_blob(&x);
    const char *rest = "'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
                       "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48}],"
                       "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
                       "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3'}]";
    char body[4096];
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;

    /* Non-uniform scale then translation: (x, y) -> (10 + 2x, 3y). */
    snprintf(body, sizeof body, "'scene':0,'scenes':[{'nodes':[0]}],"
             "'nodes':[{'mesh':0,'scale':[2,3,1],'translation':[10,0,0]}],%s", rest);
    char *s = doc(body, &x);
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_NEAR(m->pos[0], 10.0, 0.0);
        CHECK_NEAR(m->pos[3 * 2 + 0], 12.0, 0.0);
        CHECK_NEAR(m->pos[3 * 2 + 1], 3.0, 0.0);
        CHECK_NEAR(m->pos[3 * 3 + 1], 3.0, 0.0);
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);

    /* Parent translation (0, 0, 5) > child rotation of 90 degrees about z
     * > grandchild with a matrix scaling x by 4; the mesh is on the
     * grandchild. (1,0,0) -> (4,0,0) -> (0,4,0) -> (0,4,5). Scene 1 is the
     * default; scene 0 instances the mesh without transforms (not used). */
    snprintf(body, sizeof body, "'scene':1,'scenes':[{'nodes':[3]},{'nodes':[0]}],"
             "'nodes':[{'children':[1],'translation':[0,0,5]},"
             "{'children':[2],'rotation':[0,0,0.70710678118654752,0.70710678118654752]},"
             "{'mesh':0,'matrix':[4,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]},{'mesh':0}],%s", rest);
    s = doc(body, &x);
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_NEAR(m->pos[3 * 1 + 0], 0.0, 1e-12);
        CHECK_NEAR(m->pos[3 * 1 + 1], 4.0, 1e-12);
        CHECK_NEAR(m->pos[3 * 1 + 2], 5.0, 1e-12);
        CHECK_NEAR(m->pos[3 * 3 + 0], -1.0, 1e-12); /* (0,1,0) -> (-1,0,0) */
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);

    /* No scene: root nodes in order; node 1 (a child of 0) comes after 0's
     * subtree. A cycle elsewhere (2 <-> 3) must not hang. */
    snprintf(body, sizeof body, "'nodes':[{'children':[1],'translation':[7,0,0]},{'mesh':0},"
             "{'children':[3]},{'children':[2]}],%s", rest);
    s = doc(body, &x);
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) CHECK_NEAR(m->pos[0], 7.0, 0.0);
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);

    /* A child index out of range, a matrix of the wrong size. */
    snprintf(body, sizeof body, "'scenes':[{'nodes':[0]}],'nodes':[{'children':[5]},{'mesh':0}],%s", rest);
    s = doc(body, &x);
    expect(s, NULL, CM_ERR_PARSE, "nodes[0].children[0]: 5 is not an index (0..1 of nodes)");
    free(s);
    snprintf(body, sizeof body, "'scenes':[{'nodes':[0]}],'nodes':[{'mesh':0,'matrix':[1,0,0]}],%s", rest);
    s = doc(body, &x);
    expect(s, NULL, CM_ERR_PARSE, "matrix has 3 numbers");
    free(s);
    /* Overflow to infinity through a huge scale. */
    snprintf(body, sizeof body, "'scenes':[{'nodes':[0]}],'nodes':[{'mesh':0,'scale':[1e308,1e308,1]}],%s", rest);
    s = doc(body, &x);
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK); /* 1e308 * 1 is finite */
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);
    snprintf(body, sizeof body, "'scenes':[{'nodes':[0]}],'nodes':[{'scale':[1e308,1,1],'children':[1]},"
             "{'mesh':0,'scale':[10,1,1]}],%s", rest);
    s = doc(body, &x);
    expect(s, NULL, CM_ERR_NONFINITE, "not finite");
    free(s);
}

static void test_weld(void)
{
    /* 6 vertices: 4 = 1 (bitwise), 5 = 0 up to the sign of zero. */
    blob x = {{0}, 0};
    unsigned idx[6] = {0, 1, 2, 5, 2, 3};
    for (int i = 0; i < 6; i++) put_u16(&x, idx[i]);
    put_square(&x);
    put_f32(&x, 1); put_f32(&x, 0); put_f32(&x, 0);
    put_f32(&x, -0.0f); put_f32(&x, 0); put_f32(&x, -0.0f);
    char *s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
                  "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':72}],"
                  "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
                  "{'bufferView':1,'componentType':5126,'count':6,'type':'VEC3'}]", &x);
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_EQ_INT(m->nv, 6);
        CHECK_EQ_INT(m->welded_vertices, 2);
        CHECK_EQ_INT(m->weld_rep[4], 1);
        CHECK_EQ_INT(m->weld_rep[5], 0);
        CHECK(tri_is(m, 1, 0, 2, 3));
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    cm_gltf_options keep = {.keep_seams = 1};
    CHECK_EQ_INT(rd(s, &keep, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_EQ_INT(m->welded_vertices, 0);
        CHECK(m->weld_rep == NULL);
        CHECK(tri_is(m, 1, 5, 2, 3));
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);
}

static void test_refusals(void)
{
    blob x;
    square_blob(&x);
    char body[4096];
    char *s;

    /* Compressed geometry and unknown required extensions; harmless ones pass. */
    const char *exts[] = {"KHR_draco_mesh_compression", "EXT_meshopt_compression", "EXT_made_up"};
    for (int i = 0; i < 3; i++) {
        snprintf(body, sizeof body, "'extensionsUsed':['%s'],'extensionsRequired':['%s'],%s", exts[i], exts[i],
                 square_body);
        s = doc(body, &x);
        char needle[128];
        snprintf(needle, sizeof needle, "required extension %s cannot be read", exts[i]);
        expect(s, NULL, CM_ERR_UNSUPPORTED, needle);
        free(s);
    }
    snprintf(body, sizeof body, "'extensionsUsed':['KHR_materials_unlit','KHR_texture_transform'],"
             "'extensionsRequired':['KHR_materials_unlit','KHR_texture_transform'],%s", square_body);
    s = doc(body, &x);
    expect(s, NULL, CM_OK, NULL);
    free(s);

    /* External buffer URIs are never opened. */
    const char *uris[] = {"square.bin", "/etc/passwd", "file:///etc/hostname", "http://example.com/x.bin"};
    for (int i = 0; i < 4; i++) {
        snprintf(body, sizeof body, "{'asset':{'version':'2.0'},%s,'buffers':[{'byteLength':60,'uri':'%s'}]}",
                 square_body, uris[i]);
        s = text(body);
        expect(s, NULL, CM_ERR_UNSUPPORTED, uris[i]);
        free(s);
    }
    /* A data: URI that is not base64. */
    snprintf(body, sizeof body, "{'asset':{'version':'2.0'},%s,'buffers':[{'byteLength':3,'uri':'data:,abc'}]}",
             square_body);
    s = text(body);
    expect(s, NULL, CM_ERR_UNSUPPORTED, "not base64");
    free(s);

    /* An accessor overrunning its view, a view overrunning its buffer,
     * an offset near 2^64. */
    const char *over[] = {
        "'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
        "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48}],"
        "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
        "{'bufferView':1,'componentType':5126,'count':5,'type':'VEC3'}]",
        "'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
        "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':60}],"
        "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
        "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3'}]",
        "'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
        "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48}],"
        "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
        "{'bufferView':1,'byteOffset':18446744073709551612,'componentType':5126,'count':4,'type':'VEC3'}]",
        "'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
        "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48}],"
        "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
        "{'bufferView':7,'componentType':5126,'count':4,'type':'VEC3'}]",
        "'meshes':[{'primitives':[{'attributes':{'POSITION':3},'indices':0}]}],"
        "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48}],"
        "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
        "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3'}]",
    };
    /* (the last two are references past their array: malformed JSON,
     * refused before any data is looked at) */
    const char *needles[] = {"overrun bufferView 1", "outside buffer 0", "overrun",
                             "accessors[1].bufferView: 7 is not an index (0..1 of bufferViews)",
                             "meshes[0].primitives[0].attributes.POSITION: 3 is not an index (0..1 of accessors)"};
    for (int i = 0; i < 5; i++) {
        s = doc(over[i], &x);
        expect(s, NULL, i < 3 ? CM_ERR_INDEX_RANGE : CM_ERR_PARSE, needles[i]);
        free(s);
    }

    /* An index out of range: index 7 at position 4 of the list. */
    blob y;
    square_blob(&y);
    y.b[2 * 4] = 7;
    s = doc(square_body, &y);
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_ERR_INDEX_RANGE);
    CHECK_EQ_INT(e.index, 4);
    CHECK(strstr(e.message, "index 7 at position 4") != NULL);
    free(s);

    /* A non-finite position. */
    square_blob(&y);
    uint32_t nan = 0x7fc00000u;
    memcpy(y.b + 12 + 12 * 2 + 4, &nan, 4);
    s = doc(square_body, &y);
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_ERR_NONFINITE);
    CHECK_EQ_INT(e.index, 2);
    free(s);

    /* Garbage, truncated GLB, syntax error with its line, deep nesting,
     * empty input, no triangles, a wrong GLB version. */
    const char garbage[] = "\x01\x02\xff\xfe garbage \x00 bytes";
    CHECK_EQ_INT(cm_gltf_read(garbage, sizeof garbage, NULL, &d, &m, &e), CM_ERR_PARSE);
    CHECK_EQ_INT(cm_gltf_read("glTF\x02\x00\x00\x00", 8, NULL, &d, &m, &e), CM_ERR_PARSE);
    const char glb1[20] = "glTF\x01\x00\x00\x00\x14\x00\x00\x00\x00\x00\x00\x00JSON";
    CHECK_EQ_INT(cm_gltf_read(glb1, 20, NULL, &d, &m, &e), CM_ERR_UNSUPPORTED);
    s = text("{'asset':{'version':'2.0'},\n'meshes':[\n{'primitives': oops}]}");
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_ERR_PARSE);
    CHECK_EQ_INT(e.line, 3);
    free(s);
    char *deep = malloc(20001);
    for (int i = 0; i < 10000; i++) { deep[i] = '['; deep[10000 + i] = ']'; }
    deep[20000] = 0;
    {
        size_t n = strlen(deep) + 64;
        char *t = malloc(n);
        snprintf(t, n, "{\"asset\":{\"version\":\"2.0\",\"extras\":%s}}", deep);
        CHECK_EQ_INT(rd(t, NULL, &d, &m, &e), CM_ERR_PARSE);
        CHECK(strstr(e.message, "nested deeper") != NULL);
        free(t);
    }
    free(deep);
    CHECK_EQ_INT(cm_gltf_read("", 0, NULL, &d, &m, &e), CM_ERR_EMPTY);
    s = text("{'asset':{'version':'2.0'}}");
    expect(s, NULL, CM_ERR_EMPTY, "no triangle primitive");
    free(s);
    s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0,'mode':1}]}],"
            "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48}],"
            "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
            "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3'}]", &x);
    expect(s, NULL, CM_ERR_EMPTY, NULL);
    cm_gltf_options pick = {.has_primitive = 1};
    expect(s, &pick, CM_ERR_BAD_OPTION, "mode 1 (LINES)");
    free(s);
    /* A strip of 2 vertices has no triangle. */
    s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':0},'mode':5}]}],"
            "'bufferViews':[{'buffer':0,'byteLength':24}],"
            "'accessors':[{'bufferView':0,'componentType':5126,'count':2,'type':'VEC3'}]", &x);
    expect(s, NULL, CM_ERR_EMPTY, "no triangles");
    free(s);
    /* An image whose bufferView lies outside its buffer (tinygltf itself
     * would index past the buffer). */
    s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
            "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48},"
            "{'buffer':0,'byteOffset':50,'byteLength':20}],"
            "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
            "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3'}],"
            "'images':[{'bufferView':2,'mimeType':'image/png'}]", &x);
    expect(s, NULL, CM_ERR_INDEX_RANGE, "image 0");
    free(s);
}

static void test_two_primitives(void)
{
    blob x;
    square_blob(&x);
    char *s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0},"
                  "{'attributes':{'POSITION':1},'mode':4}]},"
                  "{'primitives':[{'attributes':{'POSITION':1},'mode':0}]}],"
                  "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48}],"
                  "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
                  "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3'}]", &x);
    expect(s, NULL, CM_ERR_BAD_OPTION, "mesh 0 primitive 0 (2 triangles), mesh 0 primitive 1 (1 triangles)");
    cm_gltf_options pick = {.has_primitive = 1, .primitive_index = 1};
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(s, &pick, &d, &m, &e), CM_OK);
    if (m) {
        CHECK_EQ_INT(m->nf, 1);
        CHECK(tri_is(m, 0, 0, 1, 2));
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    pick.primitive_index = 2;
    expect(s, &pick, CM_ERR_BAD_OPTION, "no primitive 2");
    pick.mesh_index = 3;
    expect(s, &pick, CM_ERR_BAD_OPTION, "mesh 3 does not exist");
    pick.mesh_index = 1;
    pick.primitive_index = 0;
    expect(s, &pick, CM_ERR_BAD_OPTION, "POINTS");
    free(s);
}

/* ---- references: index fields of the JSON ------------------------------- */

/* base with the first occurrence of `from` replaced by `to` (malloc'd). */
static char *subst(const char *base, const char *from, const char *to)
{
    const char *at = strstr(base, from);
    if (!at) {
        fprintf(stderr, "subst: '%s' is not in the body\n", from);
        CHECK(0);
        return strdup(base);
    }
    size_t n = strlen(base) - strlen(from) + strlen(to) + 1;
    char *s = malloc(n);
    snprintf(s, n, "%.*s%s%s", (int)(at - base), base, to, at + strlen(from));
    return s;
}

/* Every index-valued field is checked on the JSON before tinygltf reads
 * it (tinygltf 2.7.0 keeps them in an int: 2^40 became 0 and 2^32 + 1
 * became 1, and a negative or fractional optional index was dropped), and
 * every count, offset and length must be a non-negative integer that fits.
 * Each case here was read (as a wrong mesh or with a reference ignored)
 * before the check; now each is CM_ERR_PARSE naming the JSON path. */
static void test_reference_checks(void)
{
    blob x;
    square_blob(&x);
    /* POSITION made sparse (one value replaced by itself): for the sparse cases. */
#define SPARSE(count, ibv, ioff, vbv, voff) "'max':[1,1,0],'sparse':{'count':" count ",'indices':{'bufferView':" \
    ibv ",'byteOffset':" ioff ",'componentType':5123},'values':{'bufferView':" vbv ",'byteOffset':" voff "}}"
    static const struct {
        const char *from, *to, *needle;
    } cases[] = {
        /* the cases: wrapping indices and an ignored node.mesh */
        {"'indices':0", "'indices':1099511627776", "meshes[0].primitives[0].indices: 1099511627776 is not an index"},
        {"'POSITION':1", "'POSITION':4294967297",
         "meshes[0].primitives[0].attributes.POSITION: 4294967297 is not an index"},
        {"{'bufferView':1,", "{'bufferView':4294967297,", "accessors[1].bufferView: 4294967297 is not an index"},
        {"'max':[1,1,0]", SPARSE("1099511627776", "0", "0", "1", "0"),
         "accessors[1].sparse.count: 1099511627776 is not a non-negative integer"},
        {"'nodes':[{'mesh':0}]", "'nodes':[{'mesh':0},{'mesh':5}]", "nodes[1].mesh: 5 is not an index"},
        {"'nodes':[{'mesh':0}]", "'nodes':[{'mesh':4294967296}]", "nodes[0].mesh: 4294967296"},
        /* more wraps to a valid index */
        {"{'buffer':0,'byteOffset':12", "{'buffer':4294967296,'byteOffset':12", "bufferViews[1].buffer: 4294967296"},
        {"'max':[1,1,0]", SPARSE("1", "4294967296", "0", "1", "0"),
         "accessors[1].sparse.indices.bufferView: 4294967296"},
        {"'max':[1,1,0]", SPARSE("1", "0", "0", "4294967297", "0"),
         "accessors[1].sparse.values.bufferView: 4294967297"},
        {"'max':[1,1,0]", SPARSE("1", "0", "0", "1", "4294967296"),
         "accessors[1].sparse.values.byteOffset: 4294967296"},
        {"'scene':0", "'scene':4294967296", "scene: 4294967296 is not an index"},
        {"'scenes':[{'nodes':[0]}]", "'scenes':[{'nodes':[4294967296]}]", "scenes[0].nodes[0]: 4294967296"},
        {"'nodes':[{'mesh':0}]", "'nodes':[{'mesh':0,'children':[4294967296]}]", "nodes[0].children[0]: 4294967296"},
        {"'indices':0", "'indices':0,'mode':4294967300", "meshes[0].primitives[0].mode: 4294967300"},
        {"'componentType':5123,'count':6", "'componentType':4294972419,'count':6",
         "accessors[0].componentType: 4294972419"},
        /* negative and non-integer indices (tinygltf dropped them: the
         * square was read without its indices, as one triangle) */
        {"'indices':0", "'indices':-1", "meshes[0].primitives[0].indices: -1 is not an index"},
        {"'indices':0", "'indices':0.5", "meshes[0].primitives[0].indices: 0.5 is not an index"},
        {"'indices':0", "'indices':'0'", "meshes[0].primitives[0].indices: \"0\" is not an index"},
        /* in int range but past the array */
        {"'indices':0", "'indices':0,'material':0", "meshes[0].primitives[0].material: 0 is not an index"},
        {"'nodes':[{'mesh':0}]", "'nodes':[{'mesh':0,'skin':2}]", "nodes[0].skin: 2"},
        /* a mesh without primitives (glTF 2.0: required, at least one):
         * tinygltf read it and wrote "primitives": {} back (fuzz_gltf) */
        {"'indices':0}]}]", "'indices':0}]},{'name':'empty'}]", "meshes[1].primitives: missing"},
        {"'indices':0}]}]", "'indices':0}]},{'primitives':[]}]", "meshes[1].primitives: empty"},
        {"'nodes':[{'mesh':0}]", "'nodes':[{'mesh':0,'camera':1}],'cameras':[{'type':'perspective',"
         "'perspective':{'yfov':1,'znear':0.1}}]", "nodes[0].camera: 1 is not an index"},
        {"'indices':0", "'indices':0,'targets':[{'POSITION':9}]", "meshes[0].primitives[0].targets[0].POSITION: 9"},
        {"'scene':0", "'scene':0,'textures':[{'source':0}]", "textures[0].source: 0 is not an index"},
        {"'scene':0", "'scene':0,'materials':[{'pbrMetallicRoughness':{'baseColorTexture':{'index':4294967296}}}]",
         "materials[0].pbrMetallicRoughness.baseColorTexture.index: 4294967296"},
        {"'scene':0", "'scene':0,'materials':[{'normalTexture':{'index':0,'texCoord':-1}}],'textures':[{}]",
         "materials[0].normalTexture.texCoord: -1 is not a non-negative integer"},
        {"'scene':0", "'scene':0,'skins':[{'joints':[0,4294967296]}]", "skins[0].joints[1]: 4294967296"},
        {"'scene':0", "'scene':0,'animations':[{'channels':[{'sampler':1,'target':{'node':0,'path':'scale'}}],"
         "'samplers':[{'input':0,'output':1}]}]", "animations[0].channels[0].sampler: 1 is not an index"},
        /* counts, offsets and lengths */
        {"'componentType':5126,'count':4", "'componentType':5126,'count':4.5", "accessors[1].count: 4.5"},
        {"{'bufferView':1,", "{'bufferView':1,'byteOffset':-4,", "accessors[1].byteOffset: -4"},
        {"'byteLength':12}", "'byteLength':1e1}", "bufferViews[0].byteLength: 10.0"},
        {"'meshes':[{", "'meshes':[5,{", "meshes[0]: 5 is not an object"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *body = subst(square_body, cases[i].from, cases[i].to);
        char *s = doc(body, &x);
        expect(s, NULL, CM_ERR_PARSE, cases[i].needle);
        free(s);
        free(body);
    }
    /* The square itself and its sparse form read. */
    char *s = doc(square_body, &x);
    expect(s, NULL, CM_OK, NULL);
    free(s);
    char *sp = subst(square_body, "'max':[1,1,0]", SPARSE("1", "0", "0", "1", "0"));
    s = doc(sp, &x);
    expect(s, NULL, CM_OK, NULL);
    free(s);
    free(sp);
#undef SPARSE
}
/* ---- writing: an independent reader of the output ----------------------- */

typedef struct out_doc {
    json_t *root;
    uint8_t *buf[8];
    size_t len[8];
    int nbuf;
} out_doc;

static int parse_out(const char *p, size_t n, int binary, out_doc *o)
{
    memset(o, 0, sizeof *o);
    json_error_t je;
    const uint8_t *bin = NULL;
    size_t binlen = 0;
    if (binary) {
        uint32_t total, jlen;
        if (n < 20 || memcmp(p, "glTF", 4)) return 0;
        memcpy(&total, p + 8, 4);
        memcpy(&jlen, p + 12, 4);
        if (total != n || memcmp(p + 16, "JSON", 4) || jlen % 4) return 0;
        o->root = json_loadb(p + 20, jlen, 0, &je);
        if (20 + jlen + 8 <= n && !memcmp(p + 20 + jlen + 4, "BIN\0", 4)) {
            uint32_t bl;
            memcpy(&bl, p + 20 + jlen, 4);
            bin = (const uint8_t *)p + 28 + jlen;
            binlen = bl;
        }
    } else {
        o->root = json_loadb(p, n, 0, &je);
    }
    if (!o->root) return 0;
    json_t *bufs = json_object_get(o->root, "buffers");
    for (size_t i = 0; i < json_array_size(bufs) && i < 8; i++) {
        const char *uri = json_string_value(json_object_get(json_array_get(bufs, i), "uri"));
        if (uri) {
            const char *c = strchr(uri, ',');
            o->buf[i] = unbase64(c ? c + 1 : "", &o->len[i]);
        } else if (i == 0 && bin) {
            o->buf[i] = malloc(binlen);
            memcpy(o->buf[i], bin, binlen);
            o->len[i] = binlen;
        }
        o->nbuf++;
    }
    return 1;
}

static void free_out(out_doc *o)
{
    json_decref(o->root);
    for (int i = 0; i < 8; i++) free(o->buf[i]);
}

static json_t *path(json_t *j, const char *a, int i)
{
    return json_array_get(json_object_get(j, a), (size_t)i);
}

/* Float or uint32 components of accessor ai, into vals (at most cap). */
static int accessor_values(out_doc *o, int ai, double *vals, int cap, int *count, int *ncomp)
{
    json_t *a = path(o->root, "accessors", ai);
    if (!a || json_object_get(a, "sparse")) return 0;
    const char *type = json_string_value(json_object_get(a, "type"));
    int nc = !strcmp(type, "SCALAR") ? 1 : type[3] - '0';
    int ct = (int)json_integer_value(json_object_get(a, "componentType"));
    int n = (int)json_integer_value(json_object_get(a, "count"));
    json_t *v = path(o->root, "bufferViews", (int)json_integer_value(json_object_get(a, "bufferView")));
    int b = (int)json_integer_value(json_object_get(v, "buffer"));
    size_t off = (size_t)json_integer_value(json_object_get(v, "byteOffset")) +
                 (size_t)json_integer_value(json_object_get(a, "byteOffset"));
    size_t cs = ct == 5126 || ct == 5125 ? 4 : ct == 5123 ? 2 : 1;
    size_t stride = json_object_get(v, "byteStride") ? (size_t)json_integer_value(json_object_get(v, "byteStride"))
                                                     : cs * (size_t)nc;
    if (b >= o->nbuf || n * nc > cap || off + stride * (size_t)(n - 1) + cs * (size_t)nc > o->len[b]) return 0;
    for (int i = 0; i < n; i++)
        for (int c = 0; c < nc; c++) {
            const uint8_t *q = o->buf[b] + off + stride * (size_t)i + cs * (size_t)c;
            uint32_t u = 0;
            memcpy(&u, q, cs);
            float f;
            memcpy(&f, &u, 4);
            vals[i * nc + c] = ct == 5126 ? f : (double)u;
        }
    *count = n;
    *ncomp = nc;
    return 1;
}

static int attr(out_doc *o, const char *name)
{
    json_t *p = path(path(o->root, "meshes", 0), "primitives", 0);
    json_t *a = json_object_get(json_object_get(p, "attributes"), name);
    return a ? (int)json_integer_value(a) : -1;
}

/* Square with NORMAL, TEXCOORD_0, a textured material shared by a second
 * primitive, node TRS and extras, and a data: image. */
static char *textured_doc(void)
{
    blob x;
    square_blob(&x);
    for (int v = 0; v < 4; v++) { put_f32(&x, 0); put_f32(&x, 0); put_f32(&x, 1); }      /* normals at 60 */
    for (int v = 0; v < 4; v++) { put_f32(&x, 0.25f * (float)v); put_f32(&x, 0.5f); } /* old uv at 108 */
    return doc("'scene':0,'scenes':[{'nodes':[0]}],"
               "'nodes':[{'mesh':0,'translation':[1,2,3],'scale':[2,2,2],'extras':{'keep':42},'name':'sq'}],"
               "'meshes':[{'primitives':[{'attributes':{'POSITION':1,'NORMAL':2,'TEXCOORD_0':3},'indices':0,"
               "'material':0},{'attributes':{'POSITION':1,'TEXCOORD_0':3},'mode':0,'material':0}]}],"
               "'materials':[{'pbrMetallicRoughness':{'baseColorTexture':{'index':0}},"
               "'emissiveTexture':{'index':0,'texCoord':0,'extensions':{'KHR_texture_transform':{'texCoord':0}}}}],"
               "'extensionsUsed':['KHR_texture_transform'],"
               "'textures':[{'source':0}],"
               "'images':[{'uri':'data:image/png;base64,iVBORw0KGgoAAAANSUhEUg=='}],"
               "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48},"
               "{'buffer':0,'byteOffset':60,'byteLength':48},{'buffer':0,'byteOffset':108,'byteLength':32}],"
               "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
               "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3','min':[0,0,0],'max':[1,1,0]},"
               "{'bufferView':2,'componentType':5126,'count':4,'type':'VEC3'},"
               "{'bufferView':3,'componentType':5126,'count':4,'type':'VEC2'}]", &x);
}

static void make_result(cm_result *r, const cm_mesh *m, int extra)
{
    memset(r, 0, sizeof *r);
    r->nv = m->nv + extra;
    r->nf = m->nf + extra;
    r->uv = malloc(2 * sizeof(double) * (size_t)r->nv);
    r->tri = malloc(3 * sizeof(int32_t) * (size_t)r->nf);
    r->tri_src = malloc(sizeof(int32_t) * (size_t)r->nf);
    for (int v = 0; v < r->nv; v++) { r->uv[2 * v] = 0.1 * v; r->uv[2 * v + 1] = 1.0 - 0.05 * v; }
    memcpy(r->tri, m->tri, 3 * sizeof(int32_t) * (size_t)m->nf);
    for (int t = 0; t < r->nf; t++) r->tri_src[t] = t < m->nf ? t : 0;
}

static void free_result(cm_result *r)
{
    free(r->uv);
    free(r->tri);
    free(r->tri_src);
}

static void test_write(void)
{
    char *s = textured_doc();
    cm_gltf_options pick = {.has_primitive = 1};
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(s, &pick, &d, &m, &e), CM_OK);
    if (!m) { fprintf(stderr, "%s\n", e.message); free(s); return; }
    cm_result r;
    make_result(&r, m, 0);
    for (int binary = 0; binary <= 1; binary++) {
        char *out;
        size_t len;
        CHECK_EQ_INT(cm_gltf_write(d, m, &r, binary, &out, &len, &e), CM_OK);
        out_doc o;
        CHECK(parse_out(out, len, binary, &o));
        double v[64];
        int n = 0, nc = 0;
        /* new TEXCOORD_0: our UVs, as float */
        int tc = attr(&o, "TEXCOORD_0");
        CHECK(tc >= 4);
        CHECK(accessor_values(&o, tc, v, 64, &n, &nc));
        CHECK_EQ_INT(n, 4);
        CHECK_EQ_INT(nc, 2);
        for (int i = 0; i < 4 && n == 4; i++) {
            CHECK_NEAR(v[2 * i], (float)(0.1 * i), 0.0);
            CHECK_NEAR(v[2 * i + 1], (float)(1.0 - 0.05 * i), 0.0);
        }
        json_t *acc = path(o.root, "accessors", tc);
        CHECK_NEAR(json_number_value(path(acc, "max", 0)), (float)0.3, 0.0);
        /* old set moved to TEXCOORD_1 with its values; NORMAL untouched */
        CHECK_EQ_INT(attr(&o, "TEXCOORD_1"), 3);
        CHECK(accessor_values(&o, 3, v, 64, &n, &nc) && n == 4 && v[2] == 0.25 && v[3] == 0.5);
        CHECK_EQ_INT(attr(&o, "NORMAL"), 2);
        CHECK(accessor_values(&o, 2, v, 64, &n, &nc) && v[11] == 1.0);
        CHECK_EQ_INT(attr(&o, "POSITION"), 1);
        /* the chosen primitive got a copy of the shared material reading set 1 */
        json_t *p0 = path(path(o.root, "meshes", 0), "primitives", 0);
        json_t *p1 = path(path(o.root, "meshes", 0), "primitives", 1);
        CHECK_EQ_INT(json_integer_value(json_object_get(p0, "material")), 1);
        CHECK_EQ_INT(json_integer_value(json_object_get(p1, "material")), 0);
        json_t *m1 = path(o.root, "materials", 1), *m0 = path(o.root, "materials", 0);
        CHECK_EQ_INT(json_integer_value(json_object_get(
                         json_object_get(json_object_get(m1, "pbrMetallicRoughness"), "baseColorTexture"), "texCoord")), 1);
        CHECK_EQ_INT(json_integer_value(json_object_get(json_object_get(
                         json_object_get(json_object_get(m1, "emissiveTexture"), "extensions"),
                         "KHR_texture_transform"), "texCoord")), 1);
        CHECK(json_object_get(json_object_get(json_object_get(m0, "pbrMetallicRoughness"), "baseColorTexture"),
                              "texCoord") == NULL);
        /* the second primitive keeps its TEXCOORD_0 */
        CHECK_EQ_INT(json_integer_value(json_object_get(json_object_get(p1, "attributes"), "TEXCOORD_0")), 3);
        /* node TRS, name and extras */
        json_t *node = path(o.root, "nodes", 0);
        CHECK_NEAR(json_number_value(path(node, "translation", 2)), 3.0, 0.0);
        CHECK_NEAR(json_number_value(path(node, "scale", 0)), 2.0, 0.0);
        CHECK_EQ_INT(json_integer_value(json_object_get(json_object_get(node, "extras"), "keep")), 42);
        CHECK(!strcmp(json_string_value(json_object_get(node, "name")), "sq"));
        /* the image: verbatim data: URI in .gltf, a bufferView in GLB */
        json_t *img = path(o.root, "images", 0);
        if (binary) {
            CHECK(json_object_get(img, "uri") == NULL);
            CHECK(!strcmp(json_string_value(json_object_get(img, "mimeType")), "image/png"));
            json_t *iv = path(o.root, "bufferViews", (int)json_integer_value(json_object_get(img, "bufferView")));
            CHECK_EQ_INT(json_integer_value(json_object_get(iv, "byteLength")), 16);
            size_t off = (size_t)json_integer_value(json_object_get(iv, "byteOffset"));
            CHECK(o.buf[0] && off + 4 <= o.len[0] && !memcmp(o.buf[0] + off + 1, "PNG", 3));
        } else {
            CHECK(!strcmp(json_string_value(json_object_get(img, "uri")),
                          "data:image/png;base64,iVBORw0KGgoAAAANSUhEUg=="));
        }
        free_out(&o);
        /* read back with the reader: same world positions */
        cm_gltf *d2;
        cm_mesh *m2;
        CHECK_EQ_INT(cm_gltf_read(out, len, &pick, &d2, &m2, &e), CM_OK);
        if (m2) {
            CHECK_EQ_INT(cm_gltf_is_binary(d2), binary);
            CHECK_EQ_INT(m2->nv, 4);
            int same = 1;
            for (int i = 0; i < 12; i++) same &= m2->pos[i] == m->pos[i];
            CHECK(same);
            CHECK_NEAR(m2->pos[3 * 2], 3.0, 0.0); /* 1 + 2 * 1 */
        }
        cm_gltf_free(d2);
        cm_mesh_free(m2);
        free(out);
    }
    /* Bad arguments. */
    char *out = (char *)1;
    size_t len = 1;
    r.uv[3] = 0.0 / 0.0;
    CHECK_EQ_INT(cm_gltf_write(d, m, &r, 1, &out, &len, &e), CM_ERR_NONFINITE);
    CHECK(out == NULL && len == 0);
    r.uv[3] = 0;
    r.nv = 2;
    CHECK_EQ_INT(cm_gltf_write(d, m, &r, 1, &out, &len, &e), CM_ERR_BAD_OPTION);
    free_result(&r);
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);
}

/* Ear split on a square whose vertex 4 duplicates vertex 2 (a seam with
 * another normal): the output must keep the seam, append the midpoint to
 * every attribute and rewrite the indices. */
static void test_write_split(void)
{
    blob x = {{0}, 0};
    unsigned idx[6] = {0, 1, 2, 0, 4, 3};
    for (int i = 0; i < 6; i++) put_u16(&x, idx[i]);
    put_square(&x);
    put_f32(&x, 1); put_f32(&x, 1); put_f32(&x, 0);                     /* vertex 4 = vertex 2 */
    for (int v = 0; v < 5; v++) { put_f32(&x, (float)v); put_f32(&x, 0); put_f32(&x, 1); } /* "normals" */
    char *s = doc("'meshes':[{'primitives':[{'attributes':{'POSITION':1,'NORMAL':2},'indices':0}]}],"
                  "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':60},"
                  "{'buffer':0,'byteOffset':72,'byteLength':60}],"
                  "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
                  "{'bufferView':1,'componentType':5126,'count':5,'type':'VEC3'},"
                  "{'bufferView':2,'componentType':5126,'count':5,'type':'VEC3'}]", &x);
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (!m) { free(s); return; }
    CHECK(tri_is(m, 1, 0, 2, 3)); /* welded */
    /* Split edge (2, 3) of triangle 1 at its midpoint 5 = (0.5, 1, 0):
     * triangle 1 becomes (0, 2, 5), the new one (0, 5, 3). */
    cm_result r;
    make_result(&r, m, 1);
    int32_t parents[2] = {2, 3};
    r.split_parents = parents;
    r.tri[3] = 0; r.tri[4] = 2; r.tri[5] = 5;
    r.tri[6] = 0; r.tri[7] = 5; r.tri[8] = 3;
    r.tri_src[2] = 1;
    for (int binary = 0; binary <= 1; binary++) {
        char *out;
        size_t len;
        CHECK_EQ_INT(cm_gltf_write(d, m, &r, binary, &out, &len, &e), CM_OK);
        out_doc o;
        CHECK(parse_out(out, len, binary, &o));
        double v[64];
        int n = 0, nc = 0;
        CHECK(accessor_values(&o, attr(&o, "POSITION"), v, 64, &n, &nc));
        CHECK_EQ_INT(n, 6);
        CHECK(v[15] == 0.5 && v[16] == 1.0 && v[17] == 0.0);
        CHECK(v[12] == 1.0 && v[13] == 1.0); /* vertex 4 kept */
        CHECK(accessor_values(&o, attr(&o, "NORMAL"), v, 64, &n, &nc));
        CHECK_EQ_INT(n, 6);
        CHECK_NEAR(v[15], 4.0, 0.0); /* copy of the glTF vertex at parent 2's corner of triangle 1: 4 */
        CHECK(accessor_values(&o, attr(&o, "TEXCOORD_0"), v, 64, &n, &nc));
        CHECK_EQ_INT(n, 6);
        CHECK_NEAR(v[10], (float)0.5, 0.0);
        CHECK_NEAR(v[8], (float)0.2, 0.0); /* welded vertex 4 takes vertex 2's uv */
        json_t *p = path(path(o.root, "meshes", 0), "primitives", 0);
        int ia = (int)json_integer_value(json_object_get(p, "indices"));
        CHECK(accessor_values(&o, ia, v, 64, &n, &nc));
        CHECK_EQ_INT(n, 9);
        CHECK_EQ_INT(json_integer_value(json_object_get(path(o.root, "accessors", ia), "componentType")), 5125);
        int expect_idx[9] = {0, 1, 2, 0, 4, 5, 0, 5, 3};
        int same = n == 9;
        for (int i = 0; i < 9 && same; i++) same = (int)v[i] == expect_idx[i];
        CHECK(same);
        free_out(&o);
        cm_gltf *d2;
        cm_mesh *m2;
        CHECK_EQ_INT(cm_gltf_read(out, len, NULL, &d2, &m2, &e), CM_OK);
        if (m2) {
            CHECK_EQ_INT(m2->nv, 6);
            CHECK_EQ_INT(m2->nf, 3);
        }
        cm_gltf_free(d2);
        cm_mesh_free(m2);
        free(out);
    }
    free_result(&r);
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);
}

/* Objects with only default members (a scene without nodes, a default
 * material and sampler, a primitive with empty attributes) must come out as
 * {} (tinygltf alone writes null) and the output must read again. */
static void test_write_empty_objects(void)
{
    blob x;
    square_blob(&x);
    char *s = doc("'scene':0,'scenes':[{}],'nodes':[{},{'mesh':0}],'samplers':[{}],'materials':[{}],"
                  "'textures':[{'sampler':0}],"
                  "'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0,'material':0},"
                  "{'attributes':{},'mode':0}]}],"
                  "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48}],"
                  "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
                  "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3'}]", &x);
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (!m) { fprintf(stderr, "%s\n", e.message); free(s); return; }
    cm_result r;
    make_result(&r, m, 0);
    for (int binary = 0; binary <= 1; binary++) {
        char *out;
        size_t len;
        CHECK_EQ_INT(cm_gltf_write(d, m, &r, binary, &out, &len, &e), CM_OK);
        out_doc o;
        CHECK(parse_out(out, len, binary, &o));
        CHECK(json_is_object(path(o.root, "scenes", 0)));
        CHECK(json_is_object(path(o.root, "materials", 0)));
        CHECK(json_is_object(path(o.root, "samplers", 0)));
        CHECK(json_is_object(path(o.root, "nodes", 0)));
        CHECK(json_is_object(json_object_get(path(path(o.root, "meshes", 0), "primitives", 1), "attributes")));
        free_out(&o);
        cm_gltf *d2;
        cm_mesh *m2;
        CHECK_EQ_INT(cm_gltf_read(out, len, NULL, &d2, &m2, &e), CM_OK);
        cm_gltf_free(d2);
        cm_mesh_free(m2);
        free(out);
    }
    free_result(&r);
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);
}

/* Two buffers (indices, positions): a GLB output merges them into the BIN
 * chunk and re-points the views; a .gltf output keeps two data: URIs. */
static void test_write_two_buffers(void)
{
    blob ix = {{0}, 0}, px = {{0}, 0};
    unsigned idx[6] = {0, 1, 2, 0, 2, 3};
    for (int i = 0; i < 6; i++) put_u16(&ix, idx[i]);
    put_u16(&ix, 0);
    put_square(&px);
    char *e0 = base64(ix.b, ix.n), *e1 = base64(px.b, px.n);
    char body[4096];
    snprintf(body, sizeof body, "{'asset':{'version':'2.0'},"
             "'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
             "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':1,'byteOffset':12,'byteLength':36}],"
             "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
             "{'bufferView':1,'componentType':5126,'count':3,'type':'VEC3'}],"
             "'buffers':[{'byteLength':14,'uri':'data:application/octet-stream;base64,%s'},"
             "{'byteLength':48,'uri':'data:application/gltf-buffer;base64,%s'}]}", e0, e1);
    free(e0);
    free(e1);
    char *s = text(body);
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    /* 6 indices over 3 vertices (positions 1..3 of the square): index 3 is
     * out of range, so use the fan of the first three only. */
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_ERR_INDEX_RANGE);
    char *q = strstr(s, "\"count\":6");
    q[8] = '3';
    CHECK_EQ_INT(rd(s, NULL, &d, &m, &e), CM_OK);
    if (!m) { fprintf(stderr, "%s\n", e.message); free(s); return; }
    CHECK_NEAR(m->pos[0], 1.0, 0.0); /* vertex 0 is the square's vertex 1 */
    CHECK_NEAR(m->pos[7], 1.0, 0.0);
    cm_result r;
    make_result(&r, m, 0);
    for (int binary = 0; binary <= 1; binary++) {
        char *out;
        size_t len;
        CHECK_EQ_INT(cm_gltf_write(d, m, &r, binary, &out, &len, &e), CM_OK);
        out_doc o;
        CHECK(parse_out(out, len, binary, &o));
        CHECK_EQ_INT(json_array_size(json_object_get(o.root, "buffers")), binary ? 1 : 2);
        double v[64];
        int n = 0, nc = 0;
        CHECK(accessor_values(&o, 1, v, 64, &n, &nc) && n == 3 && v[0] == 1.0 && v[7] == 1.0 && v[6] == 0.0);
        /* the input had no POSITION min/max; the output must (spec) */
        json_t *pa = path(o.root, "accessors", 1);
        CHECK_NEAR(json_number_value(path(pa, "min", 0)), 0.0, 0.0);
        CHECK_NEAR(json_number_value(path(pa, "max", 1)), 1.0, 0.0);
        CHECK_EQ_INT(json_array_size(json_object_get(pa, "max")), 3);
        free_out(&o);
        cm_gltf *d2;
        cm_mesh *m2;
        CHECK_EQ_INT(cm_gltf_read(out, len, NULL, &d2, &m2, &e), CM_OK);
        if (m2) {
            int same = m2->nv == 3;
            for (int i = 0; same && i < 9; i++) same = m2->pos[i] == m->pos[i];
            CHECK(same);
        }
        cm_gltf_free(d2);
        cm_mesh_free(m2);
        free(out);
    }
    free_result(&r);
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);
}

/* ---- external buffers (cm_gltf_options.resolve) and cm_gltf_write_ex --- */

typedef struct ext_file {
    const char *name; /* as the resolver must be asked for it (decoded) */
    const uint8_t *data;
    size_t len;
} ext_file;

typedef struct ext_ctx {
    const ext_file *files;
    int n;
    int calls;
    char last[256]; /* the last uri asked for */
    const char *why; /* written on a miss when not NULL */
} ext_ctx;

static int resolve_test(void *user, const char *uri, const void **data, size_t *len, char *why, size_t why_len)
{
    ext_ctx *c = user;
    c->calls++;
    snprintf(c->last, sizeof c->last, "%s", uri);
    for (int i = 0; i < c->n; i++)
        if (!strcmp(c->files[i].name, uri)) {
            *data = c->files[i].data;
            *len = c->files[i].len;
            return 0;
        }
    if (c->why) snprintf(why, why_len, "%s", c->why);
    return 1;
}

/* The square with its one buffer at `uri` (not embedded). */
static char *square_at(const char *uri)
{
    char body[4096];
    snprintf(body, sizeof body, "{'asset':{'version':'2.0'},%s,'buffers':[{'byteLength':60,'uri':'%s'}]}",
             square_body, uri);
    return text(body);
}

static void test_external_buffers(void)
{
    blob x;
    square_blob(&x);
    ext_file files[] = {{"my mesh.bin", x.b, x.n}, {"a+b.bin", x.b, x.n}, {"./sub/../sq.bin", x.b, x.n},
                        {"short.bin", x.b, 59}};
    ext_ctx c = {files, 4, 0, "", NULL};
    cm_gltf_options o = {.resolve = resolve_test, .resolve_user = &c};
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;

    /* Percent-decoded before the resolver sees it; '+' stays '+'; dot
     * segments inside the folder are passed as written. */
    const char *ok[] = {"my%20mesh.bin", "a+b.bin", "./sub/../sq.bin"};
    const char *asked[] = {"my mesh.bin", "a+b.bin", "./sub/../sq.bin"};
    for (int i = 0; i < 3; i++) {
        char *s = square_at(ok[i]);
        c.calls = 0;
        CHECK_EQ_INT(rd(s, &o, &d, &m, &e), CM_OK);
        CHECK_EQ_INT(c.calls, 1);
        CHECK(!strcmp(c.last, asked[i]));
        if (m) {
            CHECK_EQ_INT(m->nv, 4);
            CHECK(tri_is(m, 1, 0, 2, 3));
            CHECK_NEAR(m->pos[3 * 2 + 1], 1.0, 0.0);
        }
        cm_gltf_free(d);
        cm_mesh_free(m);
        free(s);
    }

    /* A miss: UNSUPPORTED naming the URI, with the resolver's reason or
     * "it was not supplied"; a wrong length: PARSE. */
    char *s = square_at("gone.bin");
    c.why = "no part named gone.bin";
    CHECK_EQ_INT(rd(s, &o, &d, &m, &e), CM_ERR_UNSUPPORTED);
    CHECK_EQ_INT(e.index, 0);
    CHECK(strstr(e.message, "buffer 0: 'gone.bin' cannot be read: no part named gone.bin") != NULL);
    c.why = NULL;
    expect(s, &o, CM_ERR_UNSUPPORTED, "buffer 0: 'gone.bin' cannot be read: it was not supplied");
    free(s);
    s = square_at("short.bin");
    expect(s, &o, CM_ERR_PARSE, "'short.bin' has 59 bytes, but its byteLength is 60");
    free(s);
    /* Without a resolver nothing changes: refused, naming the URI. */
    s = square_at("my%20mesh.bin");
    expect(s, NULL, CM_ERR_UNSUPPORTED, "external file 'my%20mesh.bin'");
    free(s);

    /* Refused before the resolver is asked. */
    static const struct {
        const char *uri, *needle;
        cm_status st;
    } refused[] = {
        {"/etc/passwd", "'/etc/passwd' is an absolute path", CM_ERR_UNSUPPORTED},
        {"%2Fetc/passwd", "'%2Fetc/passwd' is an absolute path", CM_ERR_UNSUPPORTED},
        {"//host/x.bin", "'//host/x.bin' is an absolute path", CM_ERR_UNSUPPORTED},
        {"file:///etc/hostname", "'file:///etc/hostname' has a URI scheme (file:)", CM_ERR_UNSUPPORTED},
        {"http://example.com/x.bin", "has a URI scheme (http:)", CM_ERR_UNSUPPORTED},
        {"C:/x.bin", "has a URI scheme (C:)", CM_ERR_UNSUPPORTED},
        {"../x.bin", "'../x.bin' leaves the document's folder", CM_ERR_UNSUPPORTED},
        {"a/../../x.bin", "'a/../../x.bin' leaves the document's folder", CM_ERR_UNSUPPORTED},
        {"%2e%2e/x.bin", "'%2e%2e/x.bin' leaves the document's folder", CM_ERR_UNSUPPORTED},
        {"a/..%2F..%2Fx.bin", "leaves the document's folder", CM_ERR_UNSUPPORTED},
        {"a%00b.bin", "decodes to a name with a NUL", CM_ERR_UNSUPPORTED},
        {"a%zz.bin", "'a%zz.bin' is not a valid URI", CM_ERR_PARSE},
        {"a%4", "'a%4' is not a valid URI", CM_ERR_PARSE},
    };
    for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++) {
        s = square_at(refused[i].uri);
        c.calls = 0;
        expect(s, &o, refused[i].st, refused[i].needle);
        CHECK_EQ_INT(c.calls, 0);
        free(s);
    }

    /* Two external buffers (indices, positions) and a data: one unused. */
    blob ix = {{0}, 0}, px = {{0}, 0};
    unsigned idx[6] = {0, 1, 2, 0, 2, 3};
    for (int i = 0; i < 6; i++) put_u16(&ix, idx[i]);
    put_square(&px);
    ext_file two[] = {{"i.bin", ix.b, ix.n}, {"p.bin", px.b, px.n}};
    ext_ctx c2 = {two, 2, 0, "", NULL};
    cm_gltf_options o2 = {.resolve = resolve_test, .resolve_user = &c2};
    s = text("{'asset':{'version':'2.0'},"
             "'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
             "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':2,'byteLength':48}],"
             "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
             "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3'}],"
             "'buffers':[{'byteLength':12,'uri':'i.bin'},{'byteLength':3,'uri':'data:application/octet-stream;base64,AAAA'},"
             "{'byteLength':48,'uri':'p.bin'}]}");
    CHECK_EQ_INT(rd(s, &o2, &d, &m, &e), CM_OK);
    CHECK_EQ_INT(c2.calls, 2);
    if (m) {
        CHECK(m->nv == 4 && m->nf == 2 && tri_is(m, 1, 0, 2, 3));
        CHECK_NEAR(m->pos[3 * 1 + 0], 1.0, 0.0);
    }
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);
}

/* Any URI: the one file of the ext_ctx (as fuzz_gltf.c's resolver does). */
static int resolve_self(void *user, const char *uri, const void **data, size_t *len, char *why, size_t why_len)
{
    ext_ctx *c = user;
    (void)why;
    (void)why_len;
    c->calls++;
    snprintf(c->last, sizeof c->last, "%s", uri);
    *data = c->files[0].data;
    *len = c->files[0].len;
    return 0;
}

/* Values of accessor ai of a .gltf written with an external buffer. */
static int external_values(const char *json_text, size_t n, const uint8_t *bin, size_t bin_len, int ai,
                           double *vals, int cap, int *count, int *ncomp)
{
    out_doc o;
    if (!parse_out(json_text, n, 0, &o)) return 0;
    free(o.buf[0]);
    o.buf[0] = malloc(bin_len);
    memcpy(o.buf[0], bin, bin_len);
    o.len[0] = bin_len;
    int ok = accessor_values(&o, ai, vals, cap, count, ncomp);
    free_out(&o);
    return ok;
}

static void test_write_external(void)
{
    char *s = textured_doc();
    /* relative, percent-encoded, data:, scheme and absolute image URIs */
    char *from = text("'images':[{'uri':'data:image/png;base64,iVBORw0KGgoAAAANSUhEUg=='}]");
    char *to = text("'images':[{'uri':'data:image/png;base64,iVBORw0KGgoAAAANSUhEUg=='},{'uri':'tex/a%20b.png'},"
                    "{'uri':'http://example.com/c.png'},{'uri':'/abs/d.png'},{'uri':'./e.jpg'}]");
    char *t = subst(s, from, to);
    free(s);
    free(from);
    free(to);
    cm_gltf *d;
    cm_mesh *m;
    cm_error e;
    CHECK_EQ_INT(rd(t, NULL, &d, &m, &e), CM_OK);
    free(t);
    if (!m) { fprintf(stderr, "%s\n", e.message); return; }
    cm_result r;
    make_result(&r, m, 0);

    /* The embedded form, to compare with. */
    char *emb = NULL;
    size_t emb_len = 0;
    CHECK_EQ_INT(cm_gltf_write(d, m, &r, 0, &emb, &emb_len, &e), CM_OK);
    out_doc oe;
    CHECK(parse_out(emb, emb_len, 0, &oe));
    const int uv_acc = attr(&oe, "TEXCOORD_0");
    double ve[64], vx[64];
    int ne = 0, nx = 0, nc = 0;
    CHECK(accessor_values(&oe, uv_acc, ve, 64, &ne, &nc) && ne == 4 && nc == 2);

    cm_gltf_write_options wo = {.buffer_uri = "out%20file.bin", .image_uri_prefix = "../in%20dir/"};
    char *js = NULL;
    size_t js_len = 0;
    uint8_t *bin = NULL;
    size_t bin_len = 0;
    CHECK_EQ_INT(cm_gltf_write_ex(d, m, &r, &wo, &js, &js_len, &bin, &bin_len, &e), CM_OK);
    CHECK(js && bin && bin_len >= 60);
    json_error_t je;
    json_t *root = js ? json_loadb(js, js_len, 0, &je) : NULL;
    CHECK(root != NULL);
    json_t *bufs = json_object_get(root, "buffers");
    CHECK_EQ_INT(json_array_size(bufs), 1);
    CHECK(!strcmp(json_string_value(json_object_get(json_array_get(bufs, 0), "uri")), "out%20file.bin"));
    CHECK_EQ_INT(json_integer_value(json_object_get(json_array_get(bufs, 0), "byteLength")), (long long)bin_len);
    CHECK(js && !strstr(js, "application/octet-stream"));
    /* image URIs: the relative ones prefixed, the others as they were */
    const char *want[] = {"data:image/png;base64,iVBORw0KGgoAAAANSUhEUg==", "../in%20dir/tex/a%20b.png",
                          "http://example.com/c.png", "/abs/d.png", "../in%20dir/./e.jpg"};
    json_t *imgs = json_object_get(root, "images");
    CHECK_EQ_INT(json_array_size(imgs), 5);
    for (int i = 0; i < 5 && i < (int)json_array_size(imgs); i++) {
        const char *u = json_string_value(json_object_get(json_array_get(imgs, i), "uri"));
        if (!u || strcmp(u, want[i])) {
            fprintf(stderr, "image %d: uri '%s', expected '%s'\n", i, u ? u : "(none)", want[i]);
            CHECK(0);
        }
    }
    json_decref(root);
    /* The same UVs through the external buffer, and it reads again with a
     * resolver handing back *bin under the decoded name. */
    CHECK(js && external_values(js, js_len, bin, bin_len, uv_acc, vx, 64, &nx, &nc) && nx == 4);
    for (int i = 0; i < 8 && nx == 4; i++) CHECK_NEAR(vx[i], ve[i], 0.0);
    ext_file f[] = {{"out file.bin", bin, bin_len}};
    ext_ctx c = {f, 1, 0, "", NULL};
    cm_gltf_options ro = {.resolve = resolve_test, .resolve_user = &c};
    cm_gltf *d2;
    cm_mesh *m2;
    CHECK_EQ_INT(js ? cm_gltf_read(js, js_len, &ro, &d2, &m2, &e) : CM_ERR_INTERNAL, CM_OK);
    if (m2) {
        int same = m2->nv == m->nv && m2->nf == m->nf;
        for (int i = 0; same && i < 3 * m->nv; i++) same = m2->pos[i] == m->pos[i];
        CHECK(same);
    }
    cm_gltf_free(d2);
    cm_mesh_free(m2);
    free(js);
    free(bin);

    /* GLB ignores buffer_uri (bin stays NULL) but takes the image prefix. */
    wo.binary = 1;
    bin = (uint8_t *)1;
    bin_len = 7;
    CHECK_EQ_INT(cm_gltf_write_ex(d, m, &r, &wo, &js, &js_len, &bin, &bin_len, &e), CM_OK);
    CHECK(bin == NULL && bin_len == 0);
    out_doc og;
    CHECK(parse_out(js, js_len, 1, &og));
    CHECK(!strcmp(json_string_value(json_object_get(path(og.root, "images", 1), "uri")), "../in%20dir/tex/a%20b.png"));
    free_out(&og);
    free(js);

    /* buffer_uri without somewhere to put the bytes: BAD_OPTION, nothing out. */
    wo.binary = 0;
    js = (char *)1;
    CHECK_EQ_INT(cm_gltf_write_ex(d, m, &r, &wo, &js, &js_len, NULL, NULL, &e), CM_ERR_BAD_OPTION);
    CHECK(js == NULL && js_len == 0);
    /* NULL options: cm_gltf_write(binary 0)'s bytes. */
    CHECK_EQ_INT(cm_gltf_write_ex(d, m, &r, NULL, &js, &js_len, NULL, NULL, &e), CM_OK);
    CHECK(js && js_len == emb_len && !memcmp(js, emb, emb_len));
    free(js);

    free_out(&oe);
    free(emb);
    free_result(&r);
    cm_gltf_free(d);
    cm_mesh_free(m);
}

/* ---- the fuzz seeds ----------------------------------------------------- */

/* tests/fuzz/corpus/gltf replayed as fuzz_gltf.c does: each file reads or
 * fails with a status and a message (with a resolver that hands out the
 * file itself for any external URI); one that reads is written back (GLB
 * and .gltf) and reads again with the same counts. The ref_* seeds are the
 * reference cases of test_reference_checks and must be CM_ERR_PARSE naming
 * the field; external_self.gltf names itself as its buffer and must read;
 * the other external_* seeds are refused URIs (UNSUPPORTED). Skipped (with
 * a line saying so) without CM_SOURCE_DIR. */
static void test_corpus(void)
{
    const char *src = getenv("CM_SOURCE_DIR");
    if (!src) {
        printf("test_corpus: CM_SOURCE_DIR not set: the seed corpus was not replayed\n");
        return;
    }
    char dir[1024], file[2048];
    snprintf(dir, sizeof dir, "%s/tests/fuzz/corpus/gltf", src);
    DIR *dd = opendir(dir);
    CHECK(dd != NULL);
    int files = 0, refs = 0, read_ok = 0;
    for (struct dirent *de; dd && (de = readdir(dd));) {
        if (de->d_name[0] == '.') continue;
        snprintf(file, sizeof file, "%s/%s", dir, de->d_name);
        size_t len = 0;
        char *text = cm_test_read_file(file, &len);
        CHECK(text != NULL);
        if (!text) continue;
        char *buf = malloc(len ? len : 1); /* exactly sized: ASan sees overreads */
        memcpy(buf, text, len);
        free(text);
        files++;
        ext_file self[] = {{NULL, (const uint8_t *)buf, len}};
        ext_ctx sc = {self, 1, 0, "", NULL};
        cm_gltf_options o = {.resolve = resolve_self, .resolve_user = &sc};
        cm_gltf *d = NULL;
        cm_mesh *m = NULL;
        cm_error e;
        cm_status st = cm_gltf_read(buf, len, &o, &d, &m, &e);
        if (st == CM_ERR_BAD_OPTION) {
            o.has_primitive = 1;
            st = cm_gltf_read(buf, len, &o, &d, &m, &e);
        }
        CHECK_EQ_INT(e.status, st);
        if (!strcmp(de->d_name, "external_self.gltf")) {
            CHECK_EQ_INT(st, CM_OK);
            CHECK(sc.calls == 1 && !strcmp(sc.last, "self file.bin"));
            CHECK(m && m->nv == 3 && m->nf == 1);
        } else if (!strncmp(de->d_name, "external_", 9)) {
            CHECK_EQ_INT(st, CM_ERR_UNSUPPORTED);
            CHECK_EQ_INT(sc.calls, 0);
        }
        if (!strncmp(de->d_name, "ref_", 4)) {
            refs++;
            CHECK_EQ_INT(st, CM_ERR_PARSE);
            CHECK(strstr(e.message, "glTF JSON: ") != NULL && strstr(e.message, " is not ") != NULL);
        }
        if (st != CM_OK) {
            CHECK(d == NULL && m == NULL && e.message[0] != 0);
            CHECK(st != CM_ERR_INTERNAL && st != CM_ERR_NOMEM);
        } else {
            read_ok++;
            cm_result r;
            make_result(&r, m, 0);
            for (int binary = 0; binary <= 1; binary++) {
                char *out = NULL;
                size_t olen = 0;
                CHECK_EQ_INT(cm_gltf_write(d, m, &r, binary, &out, &olen, &e), CM_OK);
                cm_gltf *d2 = NULL;
                cm_mesh *m2 = NULL;
                cm_gltf_options o2 = o;
                o2.keep_seams = 1;
                CHECK_EQ_INT(out ? cm_gltf_read(out, olen, &o2, &d2, &m2, &e) : CM_ERR_INTERNAL, CM_OK);
                CHECK(m2 && m2->nv == m->nv && m2->nf == m->nf);
                cm_gltf_free(d2);
                cm_mesh_free(m2);
                free(out);
            }
            free_result(&r);
        }
        if (getenv("CM_TEST_VERBOSE")) printf("  %-28s %s %s\n", de->d_name, cm_status_name(st), st ? e.message : "");
        cm_gltf_free(d);
        cm_mesh_free(m);
        free(buf);
    }
    if (dd) closedir(dd);
    CHECK(files >= 16 && refs >= 7 && read_ok >= 11);
    printf("test_corpus: %d seeds, %d read and written back, %d ref_* refused\n", files, read_ok, refs);
}

int main(void)
{
    test_square();
    test_strip_fan();
    test_uint_indices_and_stride();
    test_sparse();
    test_quantized();
    test_transforms();
    test_weld();
    test_refusals();
    test_two_primitives();
    test_reference_checks();
    test_write();
    test_write_split();
    test_write_empty_objects();
    test_write_two_buffers();
    test_external_buffers();
    test_write_external();
    test_corpus();
    return cm_test_finish("test_gltf");
}
