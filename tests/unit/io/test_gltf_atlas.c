/* test_gltf_atlas.c - cm_gltf_write_atlas (core/io/gltf.cc): multi-chart
 * atlases written into the input glTF document.
 *
 * The inputs are built here: a closed cube of 24 glTF vertices (4 per face,
 * welded to 8 for the map) with every kind of attribute a primitive carries
 * (NORMAL and TANGENT interleaved, COLOR_0 and WEIGHTS_0 as normalized
 * bytes, TEXCOORD_0 as normalized shorts, JOINTS_0 bytes, a custom _ID of
 * 2-byte elements), a morph target whose POSITION is a sparse accessor
 * without a bufferView, a textured material shared with a POINTS
 * primitive, and two nodes instancing the mesh; the same cube with one face
 * wound the other way (its triangles re-oriented by the atlas), read with
 * keep_seams (six separate quads); and a tube given as a triangle strip with
 * a restart and a duplicated seam column (welded). Each atlas comes from
 * cm_atlas_build with default options; the output is taken apart with the
 * reader below (jansson and base64, not tinygltf) and every corner is
 * checked against the input: its attributes are the input vertex's, its
 * TEXCOORD_0 the atlas UV of that corner, every UV triangle is
 * counter-clockwise, and there is one vertex per distinct (glTF vertex, UV
 * vertex) pair, numbered by first use. Refusals: a one-chart atlas, another
 * mesh's atlas (other counts, and equal counts with other corners). */
#include "testlib.h"
#include "circlemap_atlas.h"
#include "circlemap_gltf.h"
#include "mesh.h"
#include <jansson.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* ---- building documents ------------------------------------------------- */

typedef struct blob {
    uint8_t *b;
    size_t n, cap;
} blob;

static void put_u8(blob *x, unsigned v)
{
    if (x->n == x->cap) {
        x->cap = x->cap ? 2 * x->cap : 1024;
        x->b = realloc(x->b, x->cap);
    }
    x->b[x->n++] = (uint8_t)v;
}
static void put_u16(blob *x, unsigned v) { put_u8(x, v & 0xff); put_u8(x, v >> 8); }
static void put_u32(blob *x, uint32_t v) { put_u16(x, v & 0xffff); put_u16(x, v >> 16); }
static void put_f32(blob *x, float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    put_u32(x, u);
}
/* Pads to 4 and returns the offset where the next view starts. */
static size_t align4(blob *x)
{
    while (x->n % 4) put_u8(x, 0);
    return x->n;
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

/* {asset, BODY, buffers:[x as a data: URI]} with ' for " in BODY. */
static char *make_doc(const char *body, const blob *x)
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

/* One input attribute: its raw stored values (integers as integers),
 * nc per vertex, and how the output must store it. */
#define MAXV 32
typedef struct attr_in {
    const char *name;      /* as in the input primitive */
    int nc, ctype, normalized;
    double v[MAXV * 4];
} attr_in;

/* An input document and what the test knows about it. */
typedef struct input {
    const char *name;
    char *json;
    int nv;                /* glTF vertices of the primitive */
    int nf;                /* cm_mesh triangles */
    int32_t orig[3 * 64];  /* per cm_mesh corner: the glTF vertex (unwelded) */
    attr_in attrs[12];
    int nattrs;
    attr_in morph[4];      /* target 0 */
    int nmorph;
    int has_material;
} input;

static attr_in *add_attr(input *in, const char *name, int nc, int ctype, int normalized)
{
    attr_in *a = &in->attrs[in->nattrs++];
    memset(a, 0, sizeof *a);
    a->name = name;
    a->nc = nc;
    a->ctype = ctype;
    a->normalized = normalized;
    return a;
}

/* The cube [0,1]^3: face f = 2*axis + (sign < 0), its 4 corners
 * counter-clockwise seen from outside, triangles (0,1,2), (0,2,3) of each
 * face; flip_face >= 0 winds that face's two triangles the other way. */
static void build_cube(input *in, int flip_face)
{
    memset(in, 0, sizeof *in);
    in->name = flip_face >= 0 ? "cube, one face flipped" : "cube";
    in->nv = 24;
    in->nf = 12;
    in->has_material = 1;
    attr_in *pos = add_attr(in, "POSITION", 3, 5126, 0);
    attr_in *nrm = add_attr(in, "NORMAL", 3, 5126, 0);
    attr_in *tan = add_attr(in, "TANGENT", 4, 5126, 0);
    attr_in *col = add_attr(in, "COLOR_0", 4, 5121, 1);
    attr_in *tc = add_attr(in, "TEXCOORD_0", 2, 5123, 1);
    attr_in *jo = add_attr(in, "JOINTS_0", 4, 5121, 0);
    attr_in *we = add_attr(in, "WEIGHTS_0", 4, 5121, 1);
    attr_in *id = add_attr(in, "_ID", 1, 5123, 0);
    for (int f = 0; f < 6; f++) {
        int axis = f / 2;
        double s = f % 2 ? -1.0 : 1.0;
        double n[3] = {0, 0, 0}, u[3] = {0, 0, 0}, w[3] = {0, 0, 0}, c[3] = {0.5, 0.5, 0.5};
        n[axis] = s;
        c[axis] += 0.5 * s;
        /* u x w = n: for s < 0 swap the in-plane axes */
        u[(axis + (s > 0 ? 1 : 2)) % 3] = 1;
        w[(axis + (s > 0 ? 2 : 1)) % 3] = 1;
        static const double cu[4] = {-0.5, 0.5, 0.5, -0.5}, cw[4] = {-0.5, -0.5, 0.5, 0.5};
        for (int k = 0; k < 4; k++) {
            int i = 4 * f + k;
            for (int d = 0; d < 3; d++) {
                pos->v[3 * i + d] = c[d] + cu[k] * u[d] + cw[k] * w[d];
                nrm->v[3 * i + d] = n[d];
                tan->v[4 * i + d] = u[d];
            }
            tan->v[4 * i + 3] = 1;
            double cv[4] = {40.0 * f + k, 10.0 * k, 200, 255};
            memcpy(col->v + 4 * i, cv, sizeof cv);
            tc->v[2 * i] = 1000.0 * f + 100.0 * k;
            tc->v[2 * i + 1] = 65535.0 - 7.0 * i;
            double jv[4] = {1 + f, 1 + (f + 1) % 6, 0, 0}, wv[4] = {250 - 10.0 * k, 5 + 10.0 * k, 0, 0};
            memcpy(jo->v + 4 * i, jv, sizeof jv);
            memcpy(we->v + 4 * i, wv, sizeof wv);
            id->v[i] = 3.0 * i + 1;
        }
        int t0[3] = {4 * f, 4 * f + 1, 4 * f + 2}, t1[3] = {4 * f, 4 * f + 2, 4 * f + 3};
        if (f == flip_face) {
            t0[1] = 4 * f + 2; t0[2] = 4 * f + 1;
            t1[1] = 4 * f + 3; t1[2] = 4 * f + 2;
        }
        memcpy(in->orig + 6 * f, t0, sizeof t0);
        memcpy(in->orig + 6 * f + 3, t1, sizeof t1);
    }
    /* morph target: sparse POSITION (3 of 24 vertices moved), dense NORMAL */
    in->nmorph = 2;
    attr_in *mp = &in->morph[0], *mn = &in->morph[1];
    memset(mp, 0, sizeof *mp);
    memset(mn, 0, sizeof *mn);
    *mp = (attr_in){.name = "POSITION", .nc = 3, .ctype = 5126};
    *mn = (attr_in){.name = "NORMAL", .nc = 3, .ctype = 5126};
    static const int moved[3] = {1, 7, 20};
    for (int k = 0; k < 3; k++)
        for (int d = 0; d < 3; d++) mp->v[3 * moved[k] + d] = (float)(0.125 * (k + 1) * (d + 1));
    for (int i = 0; i < 24; i++) {
        mn->v[3 * i] = (float)(0.01 * i);
        mn->v[3 * i + 2] = (float)(-0.01 * i);
    }

    blob x = {0};
    size_t off[12];
    off[0] = align4(&x);
    for (int c = 0; c < 36; c++) put_u16(&x, (unsigned)in->orig[c]);
    off[1] = align4(&x);
    for (int i = 0; i < 72; i++) put_f32(&x, (float)pos->v[i]);
    off[2] = align4(&x); /* NORMAL + TANGENT interleaved, stride 28 */
    for (int i = 0; i < 24; i++) {
        for (int d = 0; d < 3; d++) put_f32(&x, (float)nrm->v[3 * i + d]);
        for (int d = 0; d < 4; d++) put_f32(&x, (float)tan->v[4 * i + d]);
    }
    off[3] = align4(&x);
    for (int i = 0; i < 96; i++) put_u8(&x, (unsigned)col->v[i]);
    off[4] = align4(&x);
    for (int i = 0; i < 48; i++) put_u16(&x, (unsigned)tc->v[i]);
    off[5] = align4(&x);
    for (int i = 0; i < 96; i++) put_u8(&x, (unsigned)jo->v[i]);
    off[6] = align4(&x);
    for (int i = 0; i < 96; i++) put_u8(&x, (unsigned)we->v[i]);
    off[7] = align4(&x); /* _ID: 2-byte elements, byteStride 4 */
    for (int i = 0; i < 24; i++) { put_u16(&x, (unsigned)id->v[i]); put_u16(&x, 0xbeef); }
    off[8] = align4(&x);
    for (int k = 0; k < 3; k++) put_u8(&x, (unsigned)moved[k]);
    off[9] = align4(&x);
    for (int k = 0; k < 3; k++)
        for (int d = 0; d < 3; d++) put_f32(&x, (float)mp->v[3 * moved[k] + d]);
    off[10] = align4(&x);
    for (int i = 0; i < 72; i++) put_f32(&x, (float)mn->v[i]);
    off[11] = align4(&x);
    char body[4096];
    snprintf(body, sizeof body,
             "'scene':0,'scenes':[{'nodes':[0,1,2]}],'nodes':[{'mesh':0,'skin':0},{'mesh':0,'skin':0},"
             "{'children':[3,4,5,6,7,8]},{},{},{},{},{},{'translation':[3,0,0]}],"
             "'skins':[{'joints':[2,3,4,5,6,7,8]}],"
             "'meshes':[{'primitives':[{'attributes':{'POSITION':1,'NORMAL':2,'TANGENT':3,'COLOR_0':4,"
             "'TEXCOORD_0':5,'JOINTS_0':6,'WEIGHTS_0':7,'_ID':8},'indices':0,'material':0,"
             "'targets':[{'POSITION':9,'NORMAL':10}]},"
             "{'attributes':{'POSITION':1,'TEXCOORD_0':5},'mode':0,'material':0,'targets':[{'POSITION':9}]}],"
             "'weights':[0.5]}],"
             "'materials':[{'pbrMetallicRoughness':{'baseColorTexture':{'index':0}}}],"
             "'textures':[{'source':0}],'images':[{'uri':'data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNkYPhfDwAChwGA60e6kgAAAABJRU5ErkJggg=='}],"
             "'bufferViews':[{'buffer':0,'byteOffset':%zu,'byteLength':72},"
             "{'buffer':0,'byteOffset':%zu,'byteLength':288},"
             "{'buffer':0,'byteOffset':%zu,'byteLength':672,'byteStride':28},"
             "{'buffer':0,'byteOffset':%zu,'byteLength':96},{'buffer':0,'byteOffset':%zu,'byteLength':96},"
             "{'buffer':0,'byteOffset':%zu,'byteLength':96},{'buffer':0,'byteOffset':%zu,'byteLength':96},"
             "{'buffer':0,'byteOffset':%zu,'byteLength':96,'byteStride':4},"
             "{'buffer':0,'byteOffset':%zu,'byteLength':3},{'buffer':0,'byteOffset':%zu,'byteLength':36},"
             "{'buffer':0,'byteOffset':%zu,'byteLength':288}],"
             "'accessors':[{'bufferView':0,'componentType':5123,'count':36,'type':'SCALAR'},"
             "{'bufferView':1,'componentType':5126,'count':24,'type':'VEC3','min':[0,0,0],'max':[1,1,1]},"
             "{'bufferView':2,'componentType':5126,'count':24,'type':'VEC3'},"
             "{'bufferView':2,'byteOffset':12,'componentType':5126,'count':24,'type':'VEC4'},"
             "{'bufferView':3,'componentType':5121,'normalized':true,'count':24,'type':'VEC4'},"
             "{'bufferView':4,'componentType':5123,'normalized':true,'count':24,'type':'VEC2'},"
             "{'bufferView':5,'componentType':5121,'count':24,'type':'VEC4'},"
             "{'bufferView':6,'componentType':5121,'normalized':true,'count':24,'type':'VEC4'},"
             "{'bufferView':7,'componentType':5123,'count':24,'type':'SCALAR'},"
             "{'componentType':5126,'count':24,'type':'VEC3','min':[0,0,0],'max':[0.375,0.75,1.125],"
             "'sparse':{'count':3,'indices':{'bufferView':8,'componentType':5121},'values':{'bufferView':9}}},"
             "{'bufferView':10,'componentType':5126,'count':24,'type':'VEC3'}]",
             off[0], off[1], off[2], off[3], off[4], off[5], off[6], off[7], off[8], off[9], off[10]);
    in->json = make_doc(body, &x);
    free(x.b);
}

/* A tube of 6 columns around the z axis as a TRIANGLE_STRIP of 14 vertices
 * (2c bottom, 2c+1 top of column c; column 6 repeats column 0's positions
 * with u = 1, the UV seam that welding closes), split into two strips
 * joined by repeated indices: 0..7, 7, 6, 6..13. */
static void build_tube(input *in)
{
    memset(in, 0, sizeof *in);
    in->name = "tube strip";
    in->nv = 14;
    attr_in *pos = add_attr(in, "POSITION", 3, 5126, 0);
    attr_in *nrm = add_attr(in, "NORMAL", 3, 5126, 0);
    attr_in *tc = add_attr(in, "TEXCOORD_0", 2, 5126, 0);
    for (int i = 0; i < 14; i++) {
        int col = i / 2, top = i % 2;
        double a = 2.0 * M_PI * (col % 6) / 6.0;
        float cx = (float)cos(a), sy = (float)sin(a);
        pos->v[3 * i] = cx;
        pos->v[3 * i + 1] = sy;
        pos->v[3 * i + 2] = top;
        nrm->v[3 * i] = cx;
        nrm->v[3 * i + 1] = sy;
        tc->v[2 * i] = (float)(col / 6.0);
        tc->v[2 * i + 1] = top;
    }
    static const unsigned list[18] = {0, 1, 2, 3, 4, 5, 6, 7, 7, 6, 6, 7, 8, 9, 10, 11, 12, 13};
    /* the strip rule of glTF 2.0 (3.7.2.1), restarts dropped */
    for (int i = 0; i + 2 < 18; i++) {
        unsigned a = list[i], b = list[i + 1], c = list[i + 2];
        if (a == b || b == c || a == c) continue;
        int32_t *t = in->orig + 3 * in->nf++;
        t[0] = (int32_t)a;
        t[1] = (int32_t)(i % 2 ? c : b);
        t[2] = (int32_t)(i % 2 ? b : c);
    }
    blob x = {0};
    for (int i = 0; i < 18; i++) put_u8(&x, list[i]);
    size_t o1 = align4(&x);
    for (int i = 0; i < 42; i++) put_f32(&x, (float)pos->v[i]);
    size_t o2 = align4(&x);
    for (int i = 0; i < 42; i++) put_f32(&x, (float)nrm->v[i]);
    size_t o3 = align4(&x);
    for (int i = 0; i < 28; i++) put_f32(&x, (float)tc->v[i]);
    double lo[3], hi[3]; /* exact bounds, as glTF wants them */
    for (int d = 0; d < 3; d++) {
        lo[d] = hi[d] = pos->v[d];
        for (int i = 1; i < 14; i++) {
            lo[d] = fmin(lo[d], pos->v[3 * i + d]);
            hi[d] = fmax(hi[d], pos->v[3 * i + d]);
        }
    }
    char body[2048];
    snprintf(body, sizeof body,
             "'meshes':[{'primitives':[{'attributes':{'POSITION':1,'NORMAL':2,'TEXCOORD_0':3},'indices':0,"
             "'mode':5}]}],'nodes':[{'mesh':0}],"
             "'bufferViews':[{'buffer':0,'byteLength':18},{'buffer':0,'byteOffset':%zu,'byteLength':168},"
             "{'buffer':0,'byteOffset':%zu,'byteLength':168},{'buffer':0,'byteOffset':%zu,'byteLength':112}],"
             "'accessors':[{'bufferView':0,'componentType':5121,'count':18,'type':'SCALAR'},"
             "{'bufferView':1,'componentType':5126,'count':14,'type':'VEC3','min':[%.9g,%.9g,%.9g],"
             "'max':[%.9g,%.9g,%.9g]},{'bufferView':2,'componentType':5126,'count':14,'type':'VEC3'},"
             "{'bufferView':3,'componentType':5126,'count':14,'type':'VEC2'}]", o1, o2, o3, lo[0], lo[1], lo[2],
             hi[0], hi[1], hi[2]);
    in->json = make_doc(body, &x);
    free(x.b);
}

/* ---- reading the output (independent of tinygltf) ----------------------- */

typedef struct out_doc {
    json_t *root;
    uint8_t *buf;  /* buffer 0 */
    size_t len;
} out_doc;

static int parse_out(const char *p, size_t n, int binary, const uint8_t *ext, size_t ext_len, out_doc *o)
{
    memset(o, 0, sizeof *o);
    json_error_t je;
    if (binary) {
        uint32_t total, jlen, blen;
        if (n < 28 || memcmp(p, "glTF", 4)) return 0;
        memcpy(&total, p + 8, 4);
        memcpy(&jlen, p + 12, 4);
        if (total != n || memcmp(p + 16, "JSON", 4) || jlen % 4 || 20 + (size_t)jlen + 8 > n) return 0;
        memcpy(&blen, p + 20 + jlen, 4);
        if (memcmp(p + 24 + jlen, "BIN\0", 4) || 28 + (size_t)jlen + blen > n) return 0;
        o->root = json_loadb(p + 20, jlen, 0, &je);
        o->buf = malloc(blen ? blen : 1);
        memcpy(o->buf, p + 28 + jlen, blen);
        o->len = blen;
    } else {
        o->root = json_loadb(p, n, 0, &je);
        const char *uri = json_string_value(json_object_get(json_array_get(json_object_get(o->root, "buffers"), 0),
                                                            "uri"));
        if (ext) {
            o->buf = malloc(ext_len ? ext_len : 1);
            memcpy(o->buf, ext, ext_len);
            o->len = ext_len;
        } else if (uri && strchr(uri, ',')) {
            o->buf = unbase64(strchr(uri, ',') + 1, &o->len);
        }
    }
    return o->root && o->buf && json_array_size(json_object_get(o->root, "buffers")) == 1;
}

static void free_out(out_doc *o)
{
    json_decref(o->root);
    free(o->buf);
}

static json_t *at(json_t *j, const char *key, int i)
{
    return json_array_get(json_object_get(j, key), (size_t)i);
}
static long long num(json_t *j, const char *key)
{
    return json_integer_value(json_object_get(j, key));
}

/* An output accessor, plain (no sparse), its raw values as doubles. */
typedef struct acc {
    int count, nc, ctype, normalized, has_bounds;
    double *v;
    double min[4], max[4];
} acc;

static int read_acc(out_doc *o, int ai, acc *a, int vertex_data)
{
    memset(a, 0, sizeof *a);
    json_t *j = at(o->root, "accessors", ai);
    if (!j || json_object_get(j, "sparse") || !json_object_get(j, "bufferView")) return 0;
    const char *type = json_string_value(json_object_get(j, "type"));
    if (!type) return 0;
    a->nc = !strcmp(type, "SCALAR") ? 1 : type[3] - '0';
    a->ctype = (int)num(j, "componentType");
    a->count = (int)num(j, "count");
    a->normalized = json_is_true(json_object_get(j, "normalized"));
    json_t *v = at(o->root, "bufferViews", (int)num(j, "bufferView"));
    size_t cs = a->ctype == 5126 || a->ctype == 5125 ? 4 : a->ctype == 5123 || a->ctype == 5122 ? 2 : 1;
    size_t elem = cs * (size_t)a->nc, stride = json_object_get(v, "byteStride") ? (size_t)num(v, "byteStride") : elem;
    size_t off = (size_t)num(v, "byteOffset") + (size_t)num(j, "byteOffset");
    if (num(v, "buffer") != 0 || a->count < 1 || a->nc < 1 || a->nc > 4 || stride < elem ||
        off + stride * (size_t)(a->count - 1) + elem > o->len ||
        off + stride * (size_t)(a->count - 1) + elem > (size_t)num(v, "byteOffset") + (size_t)num(v, "byteLength"))
        return 0;
    a->v = malloc(sizeof(double) * (size_t)(a->count * a->nc));
    for (int i = 0; i < a->count; i++)
        for (int c = 0; c < a->nc; c++) {
            const uint8_t *q = o->buf + off + stride * (size_t)i + cs * (size_t)c;
            uint32_t u = 0;
            memcpy(&u, q, cs); /* little-endian host */
            float f;
            memcpy(&f, &u, 4);
            a->v[i * a->nc + c] = a->ctype == 5126 ? (double)f
                                : a->ctype == 5120 ? (double)(int8_t)u
                                : a->ctype == 5122 ? (double)(int16_t)u : (double)u;
        }
    json_t *mn = json_object_get(j, "min"), *mx = json_object_get(j, "max");
    if (mn && mx && json_array_size(mn) == (size_t)a->nc && json_array_size(mx) == (size_t)a->nc) {
        a->has_bounds = 1;
        for (int c = 0; c < a->nc; c++) {
            a->min[c] = json_number_value(json_array_get(mn, (size_t)c));
            a->max[c] = json_number_value(json_array_get(mx, (size_t)c));
        }
    }
    /* every vertex attribute element at a multiple of 4 bytes */
    if (vertex_data) CHECK(stride % 4 == 0 && off % 4 == 0);
    return 1;
}

/* min/max present and exactly the values' bounds. */
static int bounds_exact(const acc *a)
{
    if (!a->has_bounds) return 0;
    for (int c = 0; c < a->nc; c++) {
        double lo = a->v[c], hi = a->v[c];
        for (int i = 1; i < a->count; i++) {
            lo = fmin(lo, a->v[i * a->nc + c]);
            hi = fmax(hi, a->v[i * a->nc + c]);
        }
        if (lo != a->min[c] || hi != a->max[c]) return 0;
    }
    return 1;
}

/* ---- the checks --------------------------------------------------------- */

/* Distinct (glTF vertex, UV vertex) pairs over the corners. */
static int distinct_pairs(const input *in, const int32_t *corner_uv)
{
    int n = 0;
    for (int c = 0; c < 3 * in->nf; c++) {
        int seen = 0;
        for (int d = 0; d < c && !seen; d++)
            seen = in->orig[d] == in->orig[c] && corner_uv[d] == corner_uv[c];
        n += !seen;
    }
    return n;
}

/* Checks the output of input `in` written with atlas a. */
static void check_output(const input *in, const cm_atlas *a, const char *out, size_t len, int binary,
                         const uint8_t *ext, size_t ext_len, const int32_t *origin, size_t nout)
{
    out_doc o;
    CHECK(parse_out(out, len, binary, ext, ext_len, &o));
    if (!o.root) { free_out(&o); return; }
    const double *auv = cm_atlas_uv(a);
    const int32_t *cuv = cm_atlas_corner_uv(a);
    const uint8_t *rev = cm_atlas_face_reversed(a);
    const int want = distinct_pairs(in, cuv);
    CHECK_EQ_INT(nout, want);
    json_t *prim = at(at(o.root, "meshes", 0), "primitives", 0), *attrs = json_object_get(prim, "attributes");
    CHECK(!json_object_get(prim, "mode") || num(prim, "mode") == 4);

    /* indices: uint16, one per cm_mesh corner, new vertices numbered by first use */
    acc ix;
    CHECK(read_acc(&o, (int)num(prim, "indices"), &ix, 0));
    CHECK_EQ_INT(ix.ctype, 5123);
    CHECK_EQ_INT(ix.count, 3 * in->nf);
    if (ix.count != 3 * in->nf) { free(ix.v); free_out(&o); return; }
    int next = 0, order_ok = 1;
    for (int c = 0; c < ix.count; c++) {
        if ((int)ix.v[c] == next) next++;
        else if ((int)ix.v[c] > next) order_ok = 0;
    }
    CHECK(order_ok);
    CHECK_EQ_INT(next, want);

    /* per written corner k of triangle t: the input corner it copies */
    int src[3 * 64];
    for (int t = 0; t < in->nf; t++)
        for (int k = 0; k < 3; k++) src[3 * t + k] = 3 * t + (rev && rev[t] && k ? 3 - k : k);

    /* TEXCOORD_0: the atlas UV of each corner, as float */
    acc uv;
    CHECK(read_acc(&o, (int)json_integer_value(json_object_get(attrs, "TEXCOORD_0")), &uv, 1));
    CHECK(uv.ctype == 5126 && uv.nc == 2 && uv.count == want && !uv.normalized);
    int uv_ok = uv.count == want, origin_ok = 1, ccw = 0;
    for (int c = 0; c < ix.count && uv_ok; c++) {
        int w = (int)ix.v[c], u = cuv[src[c]];
        uv_ok = uv.v[2 * w] == (float)auv[2 * u] && uv.v[2 * w + 1] == (float)auv[2 * u + 1];
        if (origin) origin_ok &= origin[w] == in->orig[src[c]];
    }
    CHECK(uv_ok);
    CHECK(origin_ok);
    for (int t = 0; t < in->nf && uv_ok; t++) {
        const double *p = uv.v + 2 * (int)ix.v[3 * t], *q = uv.v + 2 * (int)ix.v[3 * t + 1],
                     *r = uv.v + 2 * (int)ix.v[3 * t + 2];
        ccw += (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]) > 0;
    }
    CHECK_EQ_INT(ccw, in->nf);

    /* every input attribute (the old TEXCOORD_0 now TEXCOORD_1), then the
     * morph target's, at every corner equal to the input vertex's */
    for (int pass = 0; pass < 2; pass++) {
        const attr_in *list = pass ? in->morph : in->attrs;
        int n = pass ? in->nmorph : in->nattrs;
        json_t *map = pass ? at(prim, "targets", 0) : attrs;
        for (int i = 0; i < n; i++) {
            const attr_in *ai = &list[i];
            const char *name = !strcmp(ai->name, "TEXCOORD_0") ? "TEXCOORD_1" : ai->name;
            acc x;
            json_t *ref = json_object_get(map, name);
            CHECK(ref != NULL);
            if (!ref || !read_acc(&o, (int)json_integer_value(ref), &x, 1)) {
                fprintf(stderr, "%s: %s%s missing or unreadable\n", in->name, pass ? "target " : "", name);
                CHECK(0);
                continue;
            }
            CHECK(x.count == want && x.nc == ai->nc && x.ctype == ai->ctype && x.normalized == ai->normalized);
            int same = x.count == want && x.nc == ai->nc;
            for (int c = 0; c < ix.count && same; c++) {
                int w = (int)ix.v[c], g = in->orig[src[c]];
                for (int d = 0; d < ai->nc; d++) same &= x.v[w * x.nc + d] == ai->v[g * ai->nc + d];
            }
            if (!same) fprintf(stderr, "%s: %s%s differs from the input\n", in->name, pass ? "target " : "", name);
            CHECK(same);
            CHECK(bounds_exact(&x));
            free(x.v);
        }
    }
    /* no attribute other than the input's and the new TEXCOORD_0 */
    CHECK_EQ_INT(json_object_size(attrs), in->nattrs + 1);
    /* the material read set 0: the primitive's copy now reads set 1 */
    if (in->has_material) {
        json_t *p1 = at(at(o.root, "meshes", 0), "primitives", 1);
        CHECK_EQ_INT(num(prim, "material"), 1);
        CHECK_EQ_INT(num(p1, "material"), 0);
        json_t *m1 = at(o.root, "materials", 1);
        CHECK_EQ_INT(num(json_object_get(json_object_get(m1, "pbrMetallicRoughness"), "baseColorTexture"),
                         "texCoord"), 1);
        /* the POINTS primitive keeps its input accessor and mode */
        CHECK_EQ_INT(num(json_object_get(p1, "attributes"), "POSITION"), 1);
        CHECK_EQ_INT(num(p1, "mode"), 0);
        CHECK_EQ_INT(num(at(o.root, "nodes", 1), "mesh"), 0);
        CHECK_EQ_INT(json_array_size(json_object_get(at(o.root, "meshes", 0), "weights")), 1);
    }
    free(uv.v);
    free(ix.v);
    free_out(&o);
}

/* Reads `in`, builds its atlas (multi-chart expected), writes it as .gltf,
 * GLB and .gltf with an external buffer, and checks each. */
static void run_case(input *in, int keep_seams, int expect_welded)
{
    cm_gltf_options ro = {.keep_seams = keep_seams};
    cm_gltf *d = NULL;
    cm_mesh *m = NULL;
    cm_error e;
    CHECK_EQ_INT(cm_gltf_read(in->json, strlen(in->json), &ro, &d, &m, &e), CM_OK);
    if (!m) { fprintf(stderr, "%s: %s\n", in->name, e.message); return; }
    CHECK_EQ_INT(m->nf, in->nf);
    CHECK_EQ_INT(m->welded_vertices, expect_welded);
    cm_atlas_options ao;
    memset(&ao, 0, sizeof ao);
    cm_atlas *a = NULL;
    CHECK_EQ_INT(cm_atlas_build(m, &ao, &a, &e), CM_OK);
    if (!a) { fprintf(stderr, "%s: %s\n", in->name, e.message); cm_gltf_free(d); cm_mesh_free(m); return; }
    const cm_atlas_stats *st = cm_atlas_statistics(a);
    CHECK(cm_atlas_single(a) == NULL);
    printf("%s: %d charts, %lld UV vertices, %d re-oriented faces, %d distinct (vertex, uv) pairs\n", in->name,
           st->charts, (long long)st->uv_vertices, st->faces_reversed, distinct_pairs(in, cm_atlas_corner_uv(a)));

    char *first = NULL;
    size_t first_len = 0;
    for (int mode = 0; mode < 3; mode++) {
        cm_gltf_write_options wo = {.binary = mode == 1, .buffer_uri = mode == 2 ? "atlas%20out.bin" : NULL};
        char *out = NULL;
        size_t len = 0, nout = 0;
        uint8_t *bin = NULL;
        size_t bin_len = 0;
        int32_t *origin = NULL;
        CHECK_EQ_INT(cm_gltf_write_atlas(d, m, a, &wo, &out, &len, &bin, &bin_len, &origin, &nout, &e), CM_OK);
        if (!out) { fprintf(stderr, "%s: %s\n", in->name, e.message); continue; }
        CHECK((mode == 2) == (bin != NULL));
        /* CM_TEST_DUMP=DIR: keep the inputs and outputs (e.g. for the Khronos
         * validator, tests/clients/validate_gltf.mjs) */
        if (getenv("CM_TEST_DUMP") && mode < 2) {
            char path[512];
            for (int which = 0; which < 2; which++) {
                snprintf(path, sizeof path, "%s/%s%s%s.%s", getenv("CM_TEST_DUMP"), in->name,
                         keep_seams ? " keep" : "", which ? "" : " in", which && mode ? "glb" : "gltf");
                FILE *f = fopen(path, "wb");
                if (!f) continue;
                if (which) fwrite(out, 1, len, f);
                else fputs(in->json, f);
                fclose(f);
            }
        }
        check_output(in, a, out, len, mode == 1, bin, bin_len, origin, nout);
        if (mode == 0) {
            first = out;
            first_len = len;
            /* readable again, unwelded: one glTF vertex per written vertex */
            cm_gltf_options keep = {.keep_seams = 1};
            cm_gltf *d2 = NULL;
            cm_mesh *m2 = NULL;
            CHECK_EQ_INT(cm_gltf_read(out, len, &keep, &d2, &m2, &e), CM_OK);
            if (m2) {
                CHECK_EQ_INT(m2->nv, (long long)nout);
                CHECK_EQ_INT(m2->nf, in->nf);
            }
            cm_gltf_free(d2);
            cm_mesh_free(m2);
        } else {
            free(out);
        }
        free(bin);
        free(origin);
    }
    /* the same input gives the same bytes, also without the optional outputs */
    char *again = NULL;
    size_t again_len = 0;
    CHECK_EQ_INT(cm_gltf_write_atlas(d, m, a, NULL, &again, &again_len, NULL, NULL, NULL, NULL, &e), CM_OK);
    CHECK(again && first && again_len == first_len && !memcmp(again, first, first_len));
    free(again);
    free(first);
    cm_atlas_free(a);
    cm_gltf_free(d);
    cm_mesh_free(m);
}

static void test_cube(void)
{
    input in;
    build_cube(&in, -1);
    run_case(&in, 0, 16);
    free(in.json);
}

/* Face 2's triangles wound against the other ten: the atlas re-orients
 * them (fewer), the writer lists them 0, 2, 1. */
static void test_flipped_face(void)
{
    input in;
    build_cube(&in, 2);
    cm_gltf *d = NULL;
    cm_mesh *m = NULL;
    cm_error e;
    cm_atlas *a = NULL;
    cm_atlas_options ao;
    memset(&ao, 0, sizeof ao);
    CHECK_EQ_INT(cm_gltf_read(in.json, strlen(in.json), NULL, &d, &m, &e), CM_OK);
    if (m) CHECK_EQ_INT(cm_atlas_build(m, &ao, &a, &e), CM_OK);
    if (a) {
        const uint8_t *rev = cm_atlas_face_reversed(a);
        int n = 0;
        for (int t = 0; t < 12; t++) n += rev[t] != 0;
        CHECK_EQ_INT(n, 2);
        CHECK(rev[4] && rev[5]);
    }
    cm_atlas_free(a);
    cm_gltf_free(d);
    cm_mesh_free(m);
    run_case(&in, 0, 16);
    free(in.json);
}

/* keep_seams: six separate quads, each its own chart. */
static void test_keep_seams(void)
{
    input in;
    build_cube(&in, -1);
    run_case(&in, 1, 0);
    free(in.json);
}

static void test_strip(void)
{
    input in;
    build_tube(&in);
    CHECK_EQ_INT(in.nf, 12);
    run_case(&in, 0, 2);
    free(in.json);
}

/* ---- refusals ----------------------------------------------------------- */

static cm_atlas *atlas_of(const input *in, cm_gltf **d, cm_mesh **m)
{
    cm_error e;
    cm_atlas *a = NULL;
    cm_atlas_options ao;
    memset(&ao, 0, sizeof ao);
    *d = NULL;
    *m = NULL;
    CHECK_EQ_INT(cm_gltf_read(in->json, strlen(in->json), NULL, d, m, &e), CM_OK);
    if (*m) CHECK_EQ_INT(cm_atlas_build(*m, &ao, &a, &e), CM_OK);
    return a;
}

static void expect_refusal(const cm_gltf *d, const cm_mesh *m, const cm_atlas *a, cm_status want, const char *needle)
{
    char *out = (char *)1;
    size_t len = 7, nout = 7;
    int32_t *origin = (int32_t *)1;
    uint8_t *bin = (uint8_t *)1;
    size_t bin_len = 7;
    cm_error e;
    CHECK_EQ_INT(cm_gltf_write_atlas(d, m, a, NULL, &out, &len, &bin, &bin_len, &origin, &nout, &e), want);
    CHECK(out == NULL && len == 0 && origin == NULL && nout == 0 && bin == NULL && bin_len == 0);
    CHECK_EQ_INT(e.status, want);
    if (needle && !strstr(e.message, needle)) {
        fprintf(stderr, "message \"%s\" lacks \"%s\"\n", e.message, needle);
        CHECK(0);
    }
}

static void test_refusals(void)
{
    input cube, flipped, tube;
    build_cube(&cube, -1);
    build_cube(&flipped, 2);
    build_tube(&tube);
    cm_gltf *dc, *df, *dt;
    cm_mesh *mc, *mf, *mt;
    cm_atlas *ac = atlas_of(&cube, &dc, &mc), *af = atlas_of(&flipped, &df, &mf), *at_ = atlas_of(&tube, &dt, &mt);
    if (ac && af && at_) {
        /* another mesh's atlas: other counts */
        expect_refusal(dc, mc, at_, CM_ERR_BAD_OPTION, "is not this mesh's");
        /* same counts (24 vertices, 12 triangles), other corners */
        expect_refusal(dc, mc, af, CM_ERR_BAD_OPTION, "the atlas is not this mesh's");
        /* a mesh that is not the document's */
        expect_refusal(dc, mt, ac, CM_ERR_BAD_OPTION, "not the one read from this document");
        expect_refusal(NULL, mc, ac, CM_ERR_BAD_OPTION, "NULL");
        expect_refusal(dc, mc, NULL, CM_ERR_BAD_OPTION, "NULL");
        /* buffer_uri without bin */
        cm_gltf_write_options wo = {.buffer_uri = "x.bin"};
        char *out = (char *)1;
        size_t len = 1;
        cm_error e;
        CHECK_EQ_INT(cm_gltf_write_atlas(dc, mc, ac, &wo, &out, &len, NULL, NULL, NULL, NULL, &e),
                     CM_ERR_BAD_OPTION);
        CHECK(out == NULL && len == 0);
    }
    cm_atlas_free(ac);
    cm_atlas_free(af);
    cm_atlas_free(at_);
    cm_gltf_free(dc);
    cm_gltf_free(df);
    cm_gltf_free(dt);
    cm_mesh_free(mc);
    cm_mesh_free(mf);
    cm_mesh_free(mt);
    free(cube.json);
    free(flipped.json);
    free(tube.json);

    /* a flat square is a disk: its atlas is the one-chart result, which
     * goes to cm_gltf_write_ex */
    blob x = {0};
    static const unsigned idx[6] = {0, 1, 2, 0, 2, 3};
    static const float sq[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    for (int i = 0; i < 6; i++) put_u16(&x, idx[i]);
    align4(&x);
    for (int v = 0; v < 4; v++)
        for (int c = 0; c < 3; c++) put_f32(&x, sq[v][c]);
    char *s = make_doc("'meshes':[{'primitives':[{'attributes':{'POSITION':1},'indices':0}]}],"
                       "'bufferViews':[{'buffer':0,'byteLength':12},{'buffer':0,'byteOffset':12,'byteLength':48}],"
                       "'accessors':[{'bufferView':0,'componentType':5123,'count':6,'type':'SCALAR'},"
                       "{'bufferView':1,'componentType':5126,'count':4,'type':'VEC3','min':[0,0,0],'max':[1,1,0]}]",
                       &x);
    free(x.b);
    input sqin = {.json = s};
    cm_gltf *d;
    cm_mesh *m;
    cm_atlas *a = atlas_of(&sqin, &d, &m);
    if (a) {
        CHECK(cm_atlas_single(a) != NULL);
        expect_refusal(d, m, a, CM_ERR_BAD_OPTION, "cm_atlas_single");
    }
    cm_atlas_free(a);
    cm_gltf_free(d);
    cm_mesh_free(m);
    free(s);
}

int main(void)
{
    test_cube();
    test_flipped_face();
    test_keep_seams();
    test_strip();
    test_refusals();
    return cm_test_finish("test_gltf_atlas");
}
