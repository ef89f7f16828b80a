/* gltf.cc - glTF 2.0 in and out: the project's only C++ file (tinygltf).
 *
 * Reading turns one triangle primitive of a .glb/.gltf held in memory into a
 * cm_mesh in world space (the paper's input, section 2: a triangle mesh with
 * the topology of a disk; whether it is one is decided later by topology.c).
 * Writing gives back the same document with the computed UVs added as
 * TEXCOORD_0 of that primitive; for a multi-chart atlas (circlemap_atlas.h)
 * the primitive's vertices are first split along the seams, one per
 * (glTF vertex, UV vertex) pair, every attribute and morph target copied
 * (write_atlas_impl). The C API is in circlemap_gltf.h.
 *
 * Trust: tinygltf parses the JSON and decodes data: URIs, but it checks
 * almost nothing about the references between objects. So everything this
 * file reads out of the Model (mesh, accessor, view and buffer indices,
 * offsets, strides, counts, sparse indices, node children) is checked here
 * before use, in 64-bit arithmetic with overflow checks. A few things
 * tinygltf itself would do unsafely are checked before it runs (the
 * "prescan" on the raw JSON): every index, count and offset field (it casts
 * them to int, so 2^40 would read as 0), nesting depth (its Value conversion recurses),
 * image bufferViews (it takes &data[byteOffset] without a bound), required
 * extensions and buffer URIs.
 *
 * Files: glTF URIs can never make this code read a file. Buffers are
 * base64 data: URIs, the GLB BIN chunk, or bytes the caller's resolver
 * (cm_gltf_options.resolve) supplies for a relative URI; without a resolver,
 * and always for a URI with a scheme, an absolute path or a '..' leaving
 * the document's folder, an external buffer is refused (CM_ERR_UNSUPPORTED
 * naming it) before tinygltf sees it. tinygltf is built with TINYGLTF_NO_FS
 * and given file callbacks whose only "files" are the resolved buffers.
 * Image URIs are never dereferenced either (TINYGLTF_NO_EXTERNAL_IMAGE):
 * images are not decoded; an image loader callback keeps each image's
 * original URI (data: or external) so that writing puts it back verbatim.
 *
 * Writing copies the Model, appends the new data to buffer 0 (4-byte
 * aligned views), and lets tinygltf serialize it; then it repairs what
 * tinygltf 2.7.0 gets wrong (objects with only defaults come out as null),
 * fills in POSITION min/max when the input lacked them (required), merges
 * all buffers into the BIN chunk for GLB (or into the one external buffer
 * of cm_gltf_write_ex's buffer_uri), and checks the 4 GiB GLB limit.
 * Every output is valid input again (the fuzz harness checks that), and the
 * outputs of the shared sample files pass the Khronos glTF validator with no
 * errors and load in three.js.
 *
 * No exception crosses the C boundary: every extern "C" function catches
 * std::bad_alloc (CM_ERR_NOMEM) and everything else (CM_ERR_INTERNAL).
 */
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_NO_FS
/* tinygltf 2.7.0 still compiles its (never called here) file writers with
 * TINYGLTF_NO_FS and forgets to include <fstream> for them. */
#include <fstream>
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <sstream>
#include <string>
#include <map>
#include <unordered_map>
#include <vector>

extern "C" {
#include "circlemap_gltf.h"
#include "circlemap_atlas.h"
#include "circlemap_error.h"
#include "mesh.h"
#include "result.h"
#include "tangents.h"
}

namespace {

/* JSON nesting deeper than this is refused: tinygltf converts extras and
 * extensions recursively, so unbounded depth would overflow the stack. Real
 * glTF needs about 8 levels. */
const int kMaxJsonDepth = 128;
/* An accessor without a bufferView is all zeros (plus its sparse values);
 * nothing in the input bounds its count, so it is capped to keep a tiny
 * document from asking for gigabytes. Such accessors are meant for morph
 * targets; a mesh of more than 2^20 all-zero vertices is refused. */
const uint64_t kMaxZeroAccessor = 1u << 20;

}  // namespace

namespace {

/* External buffers the caller supplied (cm_gltf_options.resolve), handed to
 * tinygltf through its file callbacks: name as tinygltf asks for it ->
 * the caller's bytes (valid during cm_gltf_read). */
struct External {
    std::map<std::string, std::pair<const unsigned char *, size_t>> files;
};

}  // namespace

struct cm_gltf {
    tinygltf::Model model;
    bool binary = false;
    int mesh_index = -1, prim_index = -1;
    int32_t nv = 0, nf = 0;
    /* 3*nf: each corner's vertex as the primitive gives it, before welding.
     * The writer needs it to map result triangles back onto glTF vertices
     * (a welded index would lose the seams' normals and UVs). */
    std::vector<int32_t> orig_tri;
    std::vector<int32_t> rep; /* nv weld representatives, or empty */
    /* The primitives read: one, or with cm_gltf_options.all_primitives every
     * triangle primitive (mesh_index, prim_index are then -1 when there are
     * several). orig_tri holds each part's corners in its own numbering. */
    std::vector<cm_gltf_part> parts;
    int32_t untouched_primitives = 0, instanced_meshes = 0;
};

namespace {

/* ---- small helpers ------------------------------------------------------ */

bool add_u64(uint64_t a, uint64_t b, uint64_t *out) { return !__builtin_add_overflow(a, b, out); }
bool mul_u64(uint64_t a, uint64_t b, uint64_t *out) { return !__builtin_mul_overflow(a, b, out); }

int component_size(int ct)
{
    switch (ct) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0; /* INT and DOUBLE are not valid glTF 2.0 accessors */
    }
}

int type_components(int type)
{
    switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    default: return 0; /* matrices have column padding and are never vertex data */
    }
}

/* Little-endian loads, independent of the host's byte order and alignment. */
uint32_t load_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
uint16_t load_u16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }

void store_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}
void store_f32(uint8_t *p, float f)
{
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    store_u32(p, bits);
}

/* One component as a double. Normalized integers follow the glTF spec's
 * decoding (signed: max(c / (2^(b-1) - 1), -1); unsigned: c / (2^b - 1)),
 * which is also how KHR_mesh_quantization positions are meant. */
double component_value(const uint8_t *p, int ct, bool normalized)
{
    switch (ct) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
        double c = (double)(int8_t)p[0];
        return normalized ? std::max(c / 127.0, -1.0) : c;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return normalized ? p[0] / 255.0 : (double)p[0];
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
        double c = (double)(int16_t)load_u16(p);
        return normalized ? std::max(c / 32767.0, -1.0) : c;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        return normalized ? load_u16(p) / 65535.0 : (double)load_u16(p);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
        return normalized ? load_u32(p) / 4294967295.0 : (double)load_u32(p);
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        uint32_t bits = load_u32(p);
        float f;
        std::memcpy(&f, &bits, 4);
        return (double)f;
    }
    default: return 0.0;
    }
}

uint32_t index_value(const uint8_t *p, int ct)
{
    switch (ct) {
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return p[0];
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return load_u16(p);
    default: return load_u32(p);
    }
}

bool is_index_type(int ct)
{
    return ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE || ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ||
           ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
}

const char *mode_name(int mode)
{
    static const char *names[] = {"POINTS", "LINES", "LINE_LOOP", "LINE_STRIP",
                                  "TRIANGLES", "TRIANGLE_STRIP", "TRIANGLE_FAN"};
    return mode >= 0 && mode <= 6 ? names[mode] : "unknown";
}

bool is_triangle_mode(int mode) { return mode >= 4 && mode <= 6; }

/* ---- the prescan: checks on the raw JSON before tinygltf runs ----------- */

using nlohmann::json;

/* Deepest nesting of [ and { outside strings; stops counting past limit. */
int json_depth(const char *s, size_t n, int limit)
{
    int depth = 0, worst = 0;
    bool in_string = false;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (in_string) {
            if (c == '\\') i++;
            else if (c == '"') in_string = false;
        } else if (c == '"') {
            in_string = true;
        } else if (c == '[' || c == '{') {
            if (++depth > worst && (worst = depth) > limit) return worst;
        } else if (c == ']' || c == '}') {
            depth--;
        }
    }
    return worst;
}

bool json_uint(const json &o, const char *key, uint64_t *out, bool required)
{
    auto it = o.find(key);
    if (it == o.end()) { *out = 0; return !required; }
    if (!it->is_number_unsigned()) return false;
    *out = it->get<uint64_t>();
    return true;
}

/* Extensions this reader can ignore when required: they change shading,
 * textures or lights, never the positions or the triangles. */
bool extension_is_harmless(const std::string &name)
{
    static const char *ok[] = {"KHR_mesh_quantization", "KHR_texture_transform", "KHR_texture_basisu",
                               "EXT_texture_webp", "EXT_texture_avif", "KHR_lights_punctual",
                               "KHR_xmp_json_ld"};
    for (const char *e : ok)
        if (name == e) return true;
    return name.rfind("KHR_materials_", 0) == 0;
}

/* ---- references: every index, count and offset of the JSON -------------- */

/* tinygltf 2.7.0 reads index-valued fields into an int by a plain cast of
 * the int64 (2^40 becomes 0, 2^32 + 1 becomes 1), and silently drops an
 * optional one that is negative, fractional or not a number (so a primitive
 * loses its indices). Nothing later could tell, so the raw JSON is checked
 * first: every reference a glTF 2.0 reader may follow must be a
 * non-negative integer below the size of the array it points into, and
 * every count, offset, length and enum a non-negative integer that fits the
 * field tinygltf stores it in. Failures are CM_ERR_PARSE with the JSON path
 * ("meshes[0].primitives[0].indices: 1099511627776 is not an index ..."):
 * the document is malformed, whatever its data. Extensions and extras are
 * not walked, except the texture references inside material extensions
 * (KHR_materials_*), which the writer edits, and texture extensions'
 * source images. */
class RefCheck {
public:
    RefCheck(const json &doc, cm_error *err) : doc_(doc), err_(err) {}

    cm_status run()
    {
        static const char *arrays[] = {"accessors", "animations", "buffers", "bufferViews", "cameras",
                                       "images", "materials", "meshes", "nodes", "samplers", "scenes",
                                       "skins", "textures"};
        for (const char *a : arrays) {
            auto it = doc_.find(a);
            if (it == doc_.end()) continue;
            if (!it->is_array()) return fail("%s: %s is not an array", a, shown(*it).c_str());
            for (size_t i = 0; i < it->size(); i++)
                if (!(*it)[i].is_object())
                    return fail("%s[%zu]: %s is not an object", a, i, shown((*it)[i]).c_str());
        }
        cm_status st;
        if ((st = index(doc_, "scene", "", "scenes"))) return st;
        for (size_t i = 0; i < size("scenes"); i++) {
            std::string at = item("scenes", i);
            if ((st = index_list(elem("scenes", i), "nodes", at, "nodes"))) return st;
        }
        for (size_t i = 0; i < size("nodes"); i++) {
            const json &n = elem("nodes", i);
            std::string at = item("nodes", i);
            if ((st = index(n, "camera", at, "cameras")) || (st = index_list(n, "children", at, "nodes")) ||
                (st = index(n, "skin", at, "skins")) || (st = index(n, "mesh", at, "meshes")))
                return st;
        }
        for (size_t i = 0; i < size("meshes"); i++)
            if ((st = mesh(elem("meshes", i), item("meshes", i)))) return st;
        for (size_t i = 0; i < size("accessors"); i++)
            if ((st = accessor(elem("accessors", i), item("accessors", i)))) return st;
        for (size_t i = 0; i < size("bufferViews"); i++) {
            const json &v = elem("bufferViews", i);
            std::string at = item("bufferViews", i);
            if ((st = index(v, "buffer", at, "buffers")) || (st = number(v, "byteOffset", at, SIZE_MAX)) ||
                (st = number(v, "byteLength", at, SIZE_MAX)) || (st = number(v, "byteStride", at, SIZE_MAX)) ||
                (st = number(v, "target", at, INT32_MAX)))
                return st;
        }
        for (size_t i = 0; i < size("buffers"); i++)
            if ((st = number(elem("buffers", i), "byteLength", item("buffers", i), SIZE_MAX))) return st;
        for (size_t i = 0; i < size("images"); i++)
            if ((st = index(elem("images", i), "bufferView", item("images", i), "bufferViews"))) return st;
        for (size_t i = 0; i < size("textures"); i++) {
            const json &t = elem("textures", i);
            std::string at = item("textures", i);
            if ((st = index(t, "sampler", at, "samplers")) || (st = index(t, "source", at, "images"))) return st;
            /* KHR_texture_basisu, EXT_texture_webp, ...: {"source": image} */
            auto ex = t.find("extensions");
            if (ex != t.end() && ex->is_object())
                for (auto e = ex->begin(); e != ex->end(); ++e)
                    if (e->is_object() && (st = index(*e, "source", at + ".extensions." + e.key(), "images")))
                        return st;
        }
        for (size_t i = 0; i < size("materials"); i++)
            if ((st = material(elem("materials", i), item("materials", i)))) return st;
        for (size_t i = 0; i < size("skins"); i++) {
            const json &k = elem("skins", i);
            std::string at = item("skins", i);
            if ((st = index(k, "inverseBindMatrices", at, "accessors")) || (st = index(k, "skeleton", at, "nodes")) ||
                (st = index_list(k, "joints", at, "nodes")))
                return st;
        }
        for (size_t i = 0; i < size("animations"); i++)
            if ((st = animation(elem("animations", i), item("animations", i)))) return st;
        return CM_OK;
    }

private:
    const json &doc_;
    cm_error *err_;

    cm_status fail(const char *fmt, ...) __attribute__((format(printf, 2, 3)))
    {
        char msg[512];
        va_list ap;
        va_start(ap, fmt);
        std::vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
        return cm_fail(err_, CM_ERR_PARSE, 0, -1, "glTF JSON: %s", msg);
    }

    /* A value as it reads in the JSON, shortened for a message. */
    static std::string shown(const json &v)
    {
        std::string s = v.is_structured() ? (v.is_array() ? "an array" : "an object") : v.dump();
        return s.size() > 60 ? s.substr(0, 57) + "..." : s;
    }
    static std::string item(const std::string &array, size_t i) { return array + "[" + std::to_string(i) + "]"; }

    /* Number of elements of a top-level array (0 if absent; run() has
     * checked that it is an array of objects). */
    size_t size(const char *array) const
    {
        auto it = doc_.find(array);
        return it == doc_.end() ? 0 : it->size();
    }
    const json &elem(const char *array, size_t i) const { return doc_[array][i]; }

    static bool as_uint(const json &v, uint64_t *out)
    {
        if (v.is_number_unsigned()) { *out = v.get<uint64_t>(); return true; }
        if (v.is_number_integer() && v.get<int64_t>() >= 0) { *out = (uint64_t)v.get<int64_t>(); return true; }
        return false;
    }
    static std::string join(const std::string &at, const char *key)
    {
        return at.empty() ? std::string(key) : at + "." + key;
    }

    /* o[key], when present, is an index of the top-level `target` array. */
    cm_status index_value(const json &v, const std::string &where, const char *target, size_t n)
    {
        uint64_t u;
        if (as_uint(v, &u) && u < n && u <= (uint64_t)INT32_MAX) return CM_OK;
        if (n == 0)
            return fail("%.200s: %s is not an index (the document has no %s)", where.c_str(), shown(v).c_str(),
                        target);
        return fail("%.200s: %s is not an index (0..%zu of %s)", where.c_str(), shown(v).c_str(), n - 1, target);
    }
    cm_status index(const json &o, const char *key, const std::string &at, const char *target)
    {
        auto it = o.find(key);
        return it == o.end() ? CM_OK : index_value(*it, join(at, key), target, size(target));
    }
    cm_status index_list(const json &o, const char *key, const std::string &at, const char *target)
    {
        auto it = o.find(key);
        if (it == o.end()) return CM_OK;
        const std::string where = join(at, key);
        if (!it->is_array()) return fail("%.200s: %s is not an array", where.c_str(), shown(*it).c_str());
        for (size_t i = 0; i < it->size(); i++) {
            cm_status st = index_value((*it)[i], where + "[" + std::to_string(i) + "]", target, size(target));
            if (st) return st;
        }
        return CM_OK;
    }
    /* An object of name -> accessor (attributes, morph targets). */
    cm_status index_map(const json &o, const std::string &where, const char *target)
    {
        if (!o.is_object()) return fail("%.200s: %s is not an object", where.c_str(), shown(o).c_str());
        for (auto it = o.begin(); it != o.end(); ++it) {
            cm_status st = index_value(*it, where + "." + it.key(), target, size(target));
            if (st) return st;
        }
        return CM_OK;
    }
    /* o[key], when present, is an integer in [0, max]. */
    cm_status number(const json &o, const char *key, const std::string &at, uint64_t max)
    {
        auto it = o.find(key);
        uint64_t u;
        if (it == o.end() || (as_uint(*it, &u) && u <= max)) return CM_OK;
        return fail("%.200s: %s is not a non-negative integer (up to %llu)", join(at, key).c_str(),
                    shown(*it).c_str(), (unsigned long long)max);
    }
    /* o[key], when present, is an object (then checked by the caller). */
    const json *object(const json &o, const char *key, const std::string &at, cm_status *st)
    {
        auto it = o.find(key);
        if (it == o.end()) return nullptr;
        if (!it->is_object()) {
            *st = fail("%.200s: %s is not an object", join(at, key).c_str(), shown(*it).c_str());
            return nullptr;
        }
        return &*it;
    }

    cm_status mesh(const json &me, const std::string &at)
    {
        /* glTF 2.0 requires primitives with at least one item; tinygltf
         * reads a mesh without them but writes "primitives": {}, which no
         * reader takes back (found by fuzz_gltf) */
        auto ps = me.find("primitives");
        const std::string where = at + ".primitives";
        if (ps == me.end()) return fail("%.200s: missing (a mesh needs at least one primitive)", where.c_str());
        if (!ps->is_array()) return fail("%.200s: %s is not an array", where.c_str(), shown(*ps).c_str());
        if (ps->empty()) return fail("%.200s: empty (a mesh needs at least one primitive)", where.c_str());
        for (size_t j = 0; j < ps->size(); j++) {
            const json &p = (*ps)[j];
            const std::string pat = where + "[" + std::to_string(j) + "]";
            if (!p.is_object()) return fail("%.200s: %s is not an object", pat.c_str(), shown(p).c_str());
            cm_status st;
            if ((st = index(p, "indices", pat, "accessors")) || (st = index(p, "material", pat, "materials")) ||
                (st = number(p, "mode", pat, INT32_MAX)))
                return st;
            auto a = p.find("attributes");
            if (a != p.end() && (st = index_map(*a, pat + ".attributes", "accessors"))) return st;
            auto t = p.find("targets");
            if (t == p.end()) continue;
            if (!t->is_array()) return fail("%.200s.targets: %s is not an array", pat.c_str(), shown(*t).c_str());
            for (size_t k = 0; k < t->size(); k++)
                if ((st = index_map((*t)[k], pat + ".targets[" + std::to_string(k) + "]", "accessors"))) return st;
        }
        return CM_OK;
    }

    cm_status accessor(const json &a, const std::string &at)
    {
        cm_status st = CM_OK;
        if ((st = index(a, "bufferView", at, "bufferViews")) || (st = number(a, "byteOffset", at, SIZE_MAX)) ||
            (st = number(a, "componentType", at, INT32_MAX)) || (st = number(a, "count", at, SIZE_MAX)))
            return st;
        /* tinygltf keeps the sparse fields in ints */
        const json *sp = object(a, "sparse", at, &st);
        if (!sp) return st;
        const std::string sat = at + ".sparse";
        if ((st = number(*sp, "count", sat, INT32_MAX))) return st;
        for (const char *part : {"indices", "values"}) {
            const json *o = object(*sp, part, sat, &st);
            if (!o) {
                if (st) return st;
                continue;
            }
            const std::string pat = sat + "." + part;
            if ((st = index(*o, "bufferView", pat, "bufferViews")) || (st = number(*o, "byteOffset", pat, INT32_MAX)) ||
                (st = number(*o, "componentType", pat, INT32_MAX)))
                return st;
        }
        return CM_OK;
    }

    cm_status texture_info(const json &o, const char *key, const std::string &at)
    {
        cm_status st = CM_OK;
        const json *t = object(o, key, at, &st);
        if (!t) return st;
        const std::string tat = join(at, key);
        if ((st = index(*t, "index", tat, "textures")) || (st = number(*t, "texCoord", tat, INT32_MAX))) return st;
        return CM_OK;
    }

    cm_status material(const json &m, const std::string &at)
    {
        cm_status st = CM_OK;
        const json *pbr = object(m, "pbrMetallicRoughness", at, &st);
        if (st) return st;
        if (pbr && ((st = texture_info(*pbr, "baseColorTexture", at + ".pbrMetallicRoughness")) ||
                    (st = texture_info(*pbr, "metallicRoughnessTexture", at + ".pbrMetallicRoughness"))))
            return st;
        for (const char *k : {"normalTexture", "occlusionTexture", "emissiveTexture"})
            if ((st = texture_info(m, k, at))) return st;
        /* KHR_materials_*: "...Texture" textureInfo objects one level down,
         * the ones the writer remaps to a moved TEXCOORD set */
        auto ex = m.find("extensions");
        if (ex == m.end() || !ex->is_object()) return CM_OK;
        for (auto e = ex->begin(); e != ex->end(); ++e) {
            if (!e->is_object()) continue;
            const std::string eat = at + ".extensions." + e.key();
            for (auto f = e->begin(); f != e->end(); ++f) {
                const std::string &k = f.key();
                if (k.size() >= 7 && k.compare(k.size() - 7, 7, "Texture") == 0 && f->is_object() &&
                    (st = texture_info(*e, k.c_str(), eat)))
                    return st;
            }
        }
        return CM_OK;
    }

    cm_status animation(const json &an, const std::string &at)
    {
        size_t nsamplers = 0;
        auto ss = an.find("samplers");
        if (ss != an.end()) {
            if (!ss->is_array()) return fail("%.200s.samplers: %s is not an array", at.c_str(), shown(*ss).c_str());
            nsamplers = ss->size();
            for (size_t j = 0; j < nsamplers; j++) {
                const json &s = (*ss)[j];
                const std::string sat = at + ".samplers[" + std::to_string(j) + "]";
                if (!s.is_object()) return fail("%.200s: %s is not an object", sat.c_str(), shown(s).c_str());
                cm_status st;
                if ((st = index(s, "input", sat, "accessors")) || (st = index(s, "output", sat, "accessors"))) return st;
            }
        }
        auto cs = an.find("channels");
        if (cs == an.end()) return CM_OK;
        if (!cs->is_array()) return fail("%.200s.channels: %s is not an array", at.c_str(), shown(*cs).c_str());
        for (size_t j = 0; j < cs->size(); j++) {
            const json &c = (*cs)[j];
            const std::string cat = at + ".channels[" + std::to_string(j) + "]";
            if (!c.is_object()) return fail("%.200s: %s is not an object", cat.c_str(), shown(c).c_str());
            auto sm = c.find("sampler");
            cm_status st;
            if (sm != c.end() && (st = index_value(*sm, cat + ".sampler", (at + ".samplers").c_str(), nsamplers)))
                return st;
            const json *t = object(c, "target", cat, &st);
            if (st) return st;
            if (t && (st = index(*t, "node", cat + ".target", "nodes"))) return st;
        }
        return CM_OK;
    }
};

/* ---- buffer URIs -------------------------------------------------------- */

/* Whether a URI reference starts with a scheme ("http:", "file:", "C:"):
 * RFC 3986 4.2, a ':' before any '/', '?' or '#' (a relative path cannot
 * have one in its first segment). */
bool uri_has_scheme(const std::string &uri)
{
    size_t k = uri.find_first_of(":/?#");
    return k != std::string::npos && uri[k] == ':';
}

int hex_digit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* Buffer `i`'s external uri as the relative path handed to the resolver:
 * percent-decoded (RFC 3986 2.1; '+' is not a space in a URI), refused
 * (CM_ERR_UNSUPPORTED naming it) when it has a scheme, is absolute, holds a
 * NUL or climbs above the document's folder with ".." segments, which are
 * judged after decoding so that "%2e%2e/" is one too. Dot segments are not
 * removed: the resolver gets the path as written. */
cm_status relative_buffer_path(const std::string &uri, size_t i, std::string *out, cm_error *err)
{
    if (uri_has_scheme(uri))
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)i,
                       "buffer %zu: '%.200s' has a URI scheme (%.*s:); only data: URIs and paths relative to the "
                       "document are read", i, uri.c_str(), (int)std::min<size_t>(uri.find(':'), 20), uri.c_str());
    std::string d;
    for (size_t k = 0; k < uri.size(); k++) {
        if (uri[k] != '%') { d.push_back(uri[k]); continue; }
        const int hi = k + 2 < uri.size() ? hex_digit(uri[k + 1]) : -1;
        const int lo = hi >= 0 ? hex_digit(uri[k + 2]) : -1;
        if (lo < 0)
            return cm_fail(err, CM_ERR_PARSE, 0, (int64_t)i,
                           "buffer %zu: '%.200s' is not a valid URI (a '%%' not followed by two hex digits)", i,
                           uri.c_str());
        d.push_back((char)(hi * 16 + lo));
        k += 2;
    }
    if (d.find('\0') != std::string::npos)
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)i, "buffer %zu: '%.200s' decodes to a name with a NUL",
                       i, uri.c_str());
    if (!d.empty() && d[0] == '/')
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)i,
                       "buffer %zu: '%.200s' is an absolute path; only paths relative to the document are read", i,
                       uri.c_str());
    long depth = 0;
    for (size_t at = 0; at <= d.size();) {
        size_t slash = d.find('/', at);
        if (slash == std::string::npos) slash = d.size();
        const std::string seg = d.substr(at, slash - at);
        if (seg == "..") {
            if (--depth < 0)
                return cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)i,
                               "buffer %zu: '%.200s' leaves the document's folder ('..'); only paths inside it are "
                               "read", i, uri.c_str());
        } else if (!seg.empty() && seg != ".") {
            depth++;
        }
        at = slash + 1;
    }
    *out = d;
    return CM_OK;
}

/* Every buffer's uri: data: URIs must be base64 (tinygltf decodes them);
 * any other one goes through opts->resolve (or is refused without one),
 * and its bytes are stored in *ext for tinygltf's file callbacks under the
 * name tinygltf will ask for (its own decoding, dlib::urldecode, which
 * differs from RFC 3986 in reading '+' as a space). *buffer_len gets each
 * buffer's byteLength (0 if absent). */
cm_status scan_buffers(const json &doc, bool binary, const cm_gltf_options *opts, External *ext,
                       std::vector<uint64_t> *buffer_len, cm_error *err)
{
    auto bufs = doc.find("buffers");
    if (bufs == doc.end()) return CM_OK;
    for (size_t i = 0; i < bufs->size(); i++) {
        const json &b = (*bufs)[i]; /* an object (RefCheck) */
        uint64_t bl = 0;
        json_uint(b, "byteLength", &bl, true);
        buffer_len->push_back(bl);
        auto u = b.find("uri");
        if (u == b.end() || !u->is_string()) {
            if (!binary) return cm_fail(err, CM_ERR_PARSE, 0, (int64_t)i, "buffer %zu has no uri in a .gltf", i);
            continue;
        }
        const std::string uri = u->get<std::string>();
        if (uri.rfind("data:", 0) == 0) {
            if (!tinygltf::IsDataURI(uri))
                return cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)i,
                               "buffer %zu: data: URI '%.40s...' is not base64 of a supported type", i, uri.c_str());
            continue;
        }
        if (!opts || !opts->resolve)
            return cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)i,
                           "buffer %zu refers to the external file '%.200s': only data: URIs "
                           "and the GLB BIN chunk are read (embed the buffer or send a .glb)",
                           i, uri.c_str());
        std::string path;
        cm_status st = relative_buffer_path(uri, i, &path, err);
        if (st) return st;
        const void *data = nullptr;
        size_t len = 0;
        char why[256] = "";
        if (opts->resolve(opts->resolve_user, path.c_str(), &data, &len, why, sizeof why) != 0 || (!data && len)) {
            why[sizeof why - 1] = 0;
            return cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)i, "buffer %zu: '%.200s' cannot be read: %s", i,
                           uri.c_str(), why[0] ? why : "it was not supplied");
        }
        if ((uint64_t)len != bl)
            return cm_fail(err, CM_ERR_PARSE, 0, (int64_t)i,
                           "buffer %zu: '%.200s' has %zu bytes, but its byteLength is %llu", i, uri.c_str(), len,
                           (unsigned long long)bl);
        const std::string key = tinygltf::dlib::urldecode(uri);
        auto ins = ext->files.emplace(key, std::make_pair(static_cast<const unsigned char *>(data), len));
        if (!ins.second && (ins.first->second.first != data || ins.first->second.second != len))
            return cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)i,
                           "buffer %zu: '%.200s' and another buffer's uri name different files that tinygltf "
                           "cannot tell apart ('+' and '%%20')", i, uri.c_str());
    }
    return CM_OK;
}

/* The checks tinygltf would not make safely, and the original image URIs
 * (tinygltf does not keep data: image URIs, it decodes them). */
cm_status prescan(const char *text, size_t n, bool binary, const cm_gltf_options *opts, External *ext,
                  std::vector<std::string> *image_uris, cm_error *err)
{
    if (json_depth(text, n, kMaxJsonDepth) > kMaxJsonDepth)
        return cm_fail(err, CM_ERR_PARSE, 0, -1, "glTF JSON is nested deeper than %d levels",
                       kMaxJsonDepth);
    json doc;
    try {
        doc = json::parse(text, text + n);
    } catch (const json::parse_error &e) {
        /* e.byte is 1-based; count lines up to it for err->line. */
        int64_t line = 1;
        size_t upto = std::min(n, (size_t)(e.byte ? e.byte - 1 : 0));
        for (size_t i = 0; i < upto; i++)
            if (text[i] == '\n') line++;
        return cm_fail(err, CM_ERR_PARSE, line, -1, "glTF JSON: %s", e.what());
    }
    if (!doc.is_object()) return cm_fail(err, CM_ERR_PARSE, 1, -1, "glTF JSON: the root is not an object");
    cm_status st = RefCheck(doc, err).run();
    if (st) return st;

    auto req = doc.find("extensionsRequired");
    if (req != doc.end() && req->is_array()) {
        for (const json &e : *req) {
            if (!e.is_string()) continue;
            std::string name = e.get<std::string>();
            if (!extension_is_harmless(name))
                return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "required extension %s cannot be read (%s)",
                               name.c_str(),
                               name.find("draco") != std::string::npos || name.find("meshopt") != std::string::npos
                                   ? "compressed geometry is not decoded; export without compression"
                                   : "unknown to this reader");
        }
    }

    std::vector<uint64_t> buffer_len;
    st = scan_buffers(doc, binary, opts, ext, &buffer_len, err);
    if (st) return st;

    std::vector<json> views;
    auto bv = doc.find("bufferViews");
    if (bv != doc.end() && bv->is_array()) views.assign(bv->begin(), bv->end());

    auto imgs = doc.find("images");
    if (imgs != doc.end() && imgs->is_array()) {
        size_t i = 0;
        for (const json &im : *imgs) {
            std::string uri;
            if (im.is_object()) {
                auto u = im.find("uri");
                if (u != im.end() && u->is_string()) uri = u->get<std::string>();
                auto v = im.find("bufferView");
                if (v != im.end()) {
                    /* tinygltf hands &buffer.data[view.byteOffset] to the image
                     * loader with no bound check: check the view here. */
                    uint64_t vi, b, off, len;
                    if (!v->is_number_unsigned() || (vi = v->get<uint64_t>()) >= views.size())
                        return cm_fail(err, CM_ERR_INDEX_RANGE, 0, (int64_t)i,
                                       "image %zu: bufferView is not an index of the %zu bufferViews",
                                       i, views.size());
                    const json &view = views[vi];
                    if (!view.is_object() || !json_uint(view, "buffer", &b, true) ||
                        !json_uint(view, "byteOffset", &off, false) || !json_uint(view, "byteLength", &len, true))
                        return cm_fail(err, CM_ERR_PARSE, 0, (int64_t)vi,
                                       "bufferView %llu (image %zu): buffer, byteOffset or byteLength "
                                       "is missing or not a non-negative integer",
                                       (unsigned long long)vi, i);
                    uint64_t end;
                    if (b >= buffer_len.size() || !add_u64(off, len, &end) || end > buffer_len[b])
                        return cm_fail(err, CM_ERR_INDEX_RANGE, 0, (int64_t)vi,
                                       "bufferView %llu (image %zu): bytes [%llu, %llu) of buffer %llu are "
                                       "outside it", (unsigned long long)vi, i, (unsigned long long)off,
                                       (unsigned long long)(off + len), (unsigned long long)b);
                }
            }
            image_uris->push_back(uri);
            i++;
        }
    }
    return CM_OK;
}

/* tinygltf file callbacks: no file is ever opened. The only "files" are
 * the external buffers the caller supplied (user: an External, or NULL). */
bool fs_exists(const std::string &path, void *user)
{
    return user && static_cast<const External *>(user)->files.count(path) > 0;
}
std::string fs_expand(const std::string &p, void *) { return p; }
bool fs_read(std::vector<unsigned char> *out, std::string *e, const std::string &path, void *user)
{
    if (user) {
        const auto &files = static_cast<const External *>(user)->files;
        auto it = files.find(path);
        if (it != files.end()) {
            out->assign(it->second.first, it->second.first + it->second.second);
            return true;
        }
    }
    if (e) *e = "file access is disabled (" + path + ")";
    return false;
}
bool fs_write(std::string *e, const std::string &, const std::vector<unsigned char> &, void *)
{
    if (e) *e = "file access is disabled";
    return false;
}

/* Image "loader": keeps the image as it is. A data: image gets its original
 * URI back (tinygltf decoded it and forgot it) so that writing reproduces
 * it; bufferView images keep their view; external URIs are already kept. */
bool keep_image(tinygltf::Image *image, const int idx, std::string *, std::string *, int, int,
                const unsigned char *bytes, int size, void *user)
{
    const auto *uris = static_cast<const std::vector<std::string> *>(user);
    if (image->bufferView < 0 && idx >= 0 && (size_t)idx < uris->size()) {
        image->uri = (*uris)[(size_t)idx];
        /* The encoded bytes (PNG, JPEG, ...) of a data: image, so that a GLB
         * output can move them into its BIN chunk. */
        if (bytes && size > 0) image->image.assign(bytes, bytes + size);
    }
    image->as_is = true;
    return true;
}

/* ---- checked accessor reading ------------------------------------------- */

/* An accessor's elements, tightly packed, sparse values applied. */
struct Packed {
    std::vector<uint8_t> bytes;
    size_t count = 0, elem = 0;
    int ctype = 0, ncomp = 0;
    bool normalized = false;
};

/* The bytes of bufferView `vi`, checked against its buffer. */
cm_status view_span(const tinygltf::Model &m, int vi, int acc, const char *what, const uint8_t **data,
                    uint64_t *len, uint64_t *stride, cm_error *err)
{
    if (vi < 0 || (size_t)vi >= m.bufferViews.size())
        return cm_fail(err, CM_ERR_INDEX_RANGE, 0, acc,
                       "accessor %d (%s) refers to bufferView %d; the document has %zu", acc, what, vi,
                       m.bufferViews.size());
    const tinygltf::BufferView &v = m.bufferViews[(size_t)vi];
    if (v.buffer < 0 || (size_t)v.buffer >= m.buffers.size())
        return cm_fail(err, CM_ERR_INDEX_RANGE, 0, vi, "bufferView %d refers to buffer %d; the document has %zu",
                       vi, v.buffer, m.buffers.size());
    const std::vector<unsigned char> &d = m.buffers[(size_t)v.buffer].data;
    uint64_t end;
    if (!add_u64(v.byteOffset, v.byteLength, &end) || end > d.size())
        return cm_fail(err, CM_ERR_INDEX_RANGE, 0, vi,
                       "bufferView %d: bytes [%zu, %s%llu) are outside buffer %d of %zu bytes", vi,
                       v.byteOffset, end < v.byteOffset ? "2^64 + " : "", (unsigned long long)end, v.buffer,
                       d.size());
    *data = d.data() + v.byteOffset;
    *len = v.byteLength;
    *stride = v.byteStride;
    return CM_OK;
}

/* Read accessor `ai` into *out, checking every reference and offset. `what`
 * names it in messages ("POSITION", "indices", ...). */
cm_status read_packed(const tinygltf::Model &m, int ai, const char *what, Packed *out, cm_error *err)
{
    if (ai < 0 || (size_t)ai >= m.accessors.size())
        return cm_fail(err, CM_ERR_INDEX_RANGE, 0, ai, "%s refers to accessor %d; the document has %zu", what,
                       ai, m.accessors.size());
    const tinygltf::Accessor &a = m.accessors[(size_t)ai];
    int cs = component_size(a.componentType), nc = type_components(a.type);
    if (!cs)
        return cm_fail(err, CM_ERR_PARSE, 0, ai, "accessor %d (%s) has componentType %d, not one of glTF's",
                       ai, what, a.componentType);
    if (!nc)
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, ai, "accessor %d (%s) is a matrix, not vertex data", ai, what);
    const uint64_t elem = (uint64_t)cs * (uint64_t)nc, count = a.count;
    if (count > (uint64_t)INT32_MAX)
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, ai, "accessor %d (%s) has %llu elements (limit %d)", ai,
                       what, (unsigned long long)count, INT32_MAX);
    if (a.bufferView < -1 || (a.bufferView == -1 && count > kMaxZeroAccessor)) {
        if (a.bufferView < -1)
            return cm_fail(err, CM_ERR_INDEX_RANGE, 0, ai, "accessor %d (%s) refers to bufferView %d", ai, what,
                           a.bufferView);
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, ai,
                       "accessor %d (%s) has no bufferView and %llu elements (limit %llu for all-zero data)",
                       ai, what, (unsigned long long)count, (unsigned long long)kMaxZeroAccessor);
    }

    const uint8_t *src = nullptr;
    uint64_t stride = elem;
    if (a.bufferView >= 0) {
        uint64_t vlen, vstride;
        cm_status st = view_span(m, a.bufferView, ai, what, &src, &vlen, &vstride, err);
        if (st) return st;
        if (vstride) {
            if (vstride < elem)
                return cm_fail(err, CM_ERR_PARSE, 0, ai,
                               "accessor %d (%s): bufferView %d has byteStride %llu, less than the element "
                               "size %llu", ai, what, a.bufferView, (unsigned long long)vstride,
                               (unsigned long long)elem);
            stride = vstride;
        }
        /* byteOffset + stride*(count-1) + elem <= view length */
        uint64_t span = 0, end;
        if (count > 0 && (!mul_u64(stride, count - 1, &span) || !add_u64(span, elem, &span)))
            span = UINT64_MAX;
        if (!add_u64(a.byteOffset, span, &end) || end > vlen)
            return cm_fail(err, CM_ERR_INDEX_RANGE, 0, ai,
                           "accessor %d (%s): %llu elements of %llu bytes with stride %llu from offset %zu "
                           "overrun bufferView %d of %llu bytes", ai, what, (unsigned long long)count,
                           (unsigned long long)elem, (unsigned long long)stride, a.byteOffset, a.bufferView,
                           (unsigned long long)vlen);
        src += a.byteOffset;
    }

    out->count = (size_t)count;
    out->elem = (size_t)elem;
    out->ctype = a.componentType;
    out->ncomp = nc;
    out->normalized = a.normalized;
    out->bytes.assign((size_t)(count * elem), 0);
    if (src) {
        if (stride == elem) {
            if (count) std::memcpy(out->bytes.data(), src, (size_t)(count * elem));
        } else {
            for (uint64_t i = 0; i < count; i++)
                std::memcpy(out->bytes.data() + i * elem, src + i * stride, (size_t)elem);
        }
    }

    if (a.sparse.isSparse) {
        const int sc = a.sparse.count;
        if (sc < 0 || (uint64_t)sc > count)
            return cm_fail(err, CM_ERR_INDEX_RANGE, 0, ai,
                           "accessor %d (%s): sparse count %d is not in [0, count %llu]", ai, what, sc,
                           (unsigned long long)count);
        const int ict = a.sparse.indices.componentType;
        if (!is_index_type(ict))
            return cm_fail(err, CM_ERR_PARSE, 0, ai,
                           "accessor %d (%s): sparse indices have componentType %d (need 5121, 5123 or 5125)",
                           ai, what, ict);
        if (a.sparse.indices.byteOffset < 0 || a.sparse.values.byteOffset < 0)
            return cm_fail(err, CM_ERR_INDEX_RANGE, 0, ai, "accessor %d (%s): negative sparse byteOffset", ai,
                           what);
        const uint8_t *idata, *vdata;
        uint64_t ilen, vlen, unused, iend, vend;
        cm_status st = view_span(m, a.sparse.indices.bufferView, ai, "sparse indices", &idata, &ilen, &unused, err);
        if (st) return st;
        st = view_span(m, a.sparse.values.bufferView, ai, "sparse values", &vdata, &vlen, &unused, err);
        if (st) return st;
        const uint64_t isz = (uint64_t)component_size(ict);
        /* Both are tightly packed (sparse views have no stride). With
         * sc <= count <= INT32_MAX these products cannot overflow. */
        iend = (uint64_t)a.sparse.indices.byteOffset + isz * (uint64_t)sc;
        vend = (uint64_t)a.sparse.values.byteOffset + elem * (uint64_t)sc;
        if (iend > ilen || vend > vlen)
            return cm_fail(err, CM_ERR_INDEX_RANGE, 0, ai,
                           "accessor %d (%s): %d sparse %s overrun bufferView %d", ai, what, sc,
                           iend > ilen ? "indices" : "values",
                           iend > ilen ? a.sparse.indices.bufferView : a.sparse.values.bufferView);
        idata += a.sparse.indices.byteOffset;
        vdata += a.sparse.values.byteOffset;
        for (int k = 0; k < sc; k++) {
            uint32_t target = index_value(idata + (uint64_t)k * isz, ict);
            if (target >= count)
                return cm_fail(err, CM_ERR_INDEX_RANGE, 0, k,
                               "accessor %d (%s): sparse index %u (entry %d) is not below count %llu", ai, what,
                               target, k, (unsigned long long)count);
            std::memcpy(out->bytes.data() + (uint64_t)target * elem, vdata + (uint64_t)k * elem, (size_t)elem);
        }
    }
    return CM_OK;
}

/* Positions (or displacements) as doubles, 3 per element. */
cm_status read_vec3(const tinygltf::Model &m, int ai, const char *what, std::vector<double> *out, cm_error *err)
{
    Packed p;
    cm_status st = read_packed(m, ai, what, &p, err);
    if (st) return st;
    if (p.ncomp != 3)
        return cm_fail(err, CM_ERR_PARSE, 0, ai, "accessor %d (%s) has %d components, not VEC3", ai, what,
                       p.ncomp);
    if (p.ctype == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, ai,
                       "accessor %d (%s) has componentType UNSIGNED_INT; positions are float, or byte/short "
                       "with KHR_mesh_quantization", ai, what);
    const size_t cs = (size_t)component_size(p.ctype);
    out->resize(3 * p.count);
    for (size_t i = 0; i < 3 * p.count; i++)
        (*out)[i] = component_value(p.bytes.data() + i * cs, p.ctype, p.normalized);
    return CM_OK;
}

/* ---- primitive selection ------------------------------------------------ */

/* Elements of the primitive's index list (indices, else POSITION count);
 * 0 if the accessor reference is bad (reading it reports that later). */
uint64_t primitive_elements(const tinygltf::Model &m, const tinygltf::Primitive &p)
{
    int ai = p.indices;
    if (ai < 0) {
        auto it = p.attributes.find("POSITION");
        ai = it == p.attributes.end() ? -1 : it->second;
    }
    return ai >= 0 && (size_t)ai < m.accessors.size() ? m.accessors[(size_t)ai].count : 0;
}

uint64_t triangles_of(int mode, uint64_t n)
{
    if (mode == TINYGLTF_MODE_TRIANGLES) return n / 3;
    return n >= 3 ? n - 2 : 0;
}

cm_status choose_primitive(const tinygltf::Model &m, const cm_gltf_options *opts, int *mesh, int *prim,
                           cm_error *err)
{
    if (opts && opts->has_primitive) {
        int mi = opts->mesh_index, pi = opts->primitive_index;
        if (mi < 0 || (size_t)mi >= m.meshes.size())
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, mi, "mesh %d does not exist (the document has %zu meshes)",
                           mi, m.meshes.size());
        const tinygltf::Mesh &me = m.meshes[(size_t)mi];
        if (pi < 0 || (size_t)pi >= me.primitives.size())
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, pi, "mesh %d has no primitive %d (it has %zu)", mi, pi,
                           me.primitives.size());
        int mode = me.primitives[(size_t)pi].mode;
        if (!is_triangle_mode(mode))
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, pi,
                           "mesh %d primitive %d has mode %d (%s), not triangles", mi, pi, mode, mode_name(mode));
        *mesh = mi;
        *prim = pi;
        return CM_OK;
    }
    std::string list;
    int found = 0, listed = 0;
    for (size_t mi = 0; mi < m.meshes.size(); mi++) {
        for (size_t pi = 0; pi < m.meshes[mi].primitives.size(); pi++) {
            const tinygltf::Primitive &p = m.meshes[mi].primitives[pi];
            if (!is_triangle_mode(p.mode)) continue;
            if (found++ == 0) { *mesh = (int)mi; *prim = (int)pi; }
            if (list.size() < 400) {
                char item[96];
                std::snprintf(item, sizeof item, "%smesh %zu primitive %zu (%llu triangles)", list.empty() ? "" : ", ",
                              mi, pi, (unsigned long long)triangles_of(p.mode, primitive_elements(m, p)));
                list += item;
                listed++;
            }
        }
    }
    if (found == 0)
        return cm_fail(err, CM_ERR_EMPTY, 0, -1,
                       "no triangle primitive (mode 4, 5 or 6) in the document's %zu meshes", m.meshes.size());
    if (found > 1)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "%d triangle primitives; choose one (mesh and primitive index): %s%s", found, list.c_str(),
                       listed < found ? ", ..." : "");
    return CM_OK;
}

/* ---- node transforms ---------------------------------------------------- */

/* 4x4 column-major, as glTF stores matrices: m[col*4 + row]. */
struct Mat4 {
    double m[16];
};

Mat4 identity()
{
    Mat4 r{};
    r.m[0] = r.m[5] = r.m[10] = r.m[15] = 1.0;
    return r;
}

Mat4 mul(const Mat4 &a, const Mat4 &b)
{
    Mat4 r{};
    for (int c = 0; c < 4; c++)
        for (int rr = 0; rr < 4; rr++) {
            double s = 0;
            for (int k = 0; k < 4; k++) s += a.m[k * 4 + rr] * b.m[c * 4 + k];
            r.m[c * 4 + rr] = s;
        }
    return r;
}

/* The node's local matrix: its matrix, or T * R * S. The rotation
 * quaternion is normalized (the spec requires unit length; exporters
 * sometimes write 1e-7 off). */
cm_status node_local(const tinygltf::Node &n, int ni, Mat4 *out, cm_error *err)
{
    auto bad_size = [&](const char *what, size_t got, size_t want) {
        return cm_fail(err, CM_ERR_PARSE, 0, ni, "node %d: %s has %zu numbers, not %zu", ni, what, got, want);
    };
    Mat4 r = identity();
    if (!n.matrix.empty()) {
        if (n.matrix.size() != 16) return bad_size("matrix", n.matrix.size(), 16);
        for (int i = 0; i < 16; i++) r.m[i] = n.matrix[(size_t)i];
    } else {
        double t[3] = {0, 0, 0}, q[4] = {0, 0, 0, 1}, s[3] = {1, 1, 1};
        if (!n.translation.empty()) {
            if (n.translation.size() != 3) return bad_size("translation", n.translation.size(), 3);
            for (int i = 0; i < 3; i++) t[i] = n.translation[(size_t)i];
        }
        if (!n.rotation.empty()) {
            if (n.rotation.size() != 4) return bad_size("rotation", n.rotation.size(), 4);
            for (int i = 0; i < 4; i++) q[i] = n.rotation[(size_t)i];
        }
        if (!n.scale.empty()) {
            if (n.scale.size() != 3) return bad_size("scale", n.scale.size(), 3);
            for (int i = 0; i < 3; i++) s[i] = n.scale[(size_t)i];
        }
        double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (!(len > 0) || !std::isfinite(len))
            return cm_fail(err, len > 0 ? CM_ERR_NONFINITE : CM_ERR_PARSE, 0, ni,
                           "node %d: rotation (%g, %g, %g, %g) is not a unit quaternion", ni, q[0], q[1], q[2], q[3]);
        double x = q[0] / len, y = q[1] / len, z = q[2] / len, w = q[3] / len;
        double R[9] = {1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w),   /* column 0 */
                       2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w),   /* column 1 */
                       2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)};  /* column 2 */
        for (int c = 0; c < 3; c++)
            for (int rr = 0; rr < 3; rr++) r.m[c * 4 + rr] = R[c * 3 + rr] * s[c];
        for (int rr = 0; rr < 3; rr++) r.m[12 + rr] = t[rr];
    }
    for (int i = 0; i < 16; i++)
        if (!std::isfinite(r.m[i]))
            return cm_fail(err, CM_ERR_NONFINITE, 0, ni, "node %d has a non-finite transform", ni);
    *out = r;
    return CM_OK;
}

/* Depth-first from `roots` (in order) for the first node whose mesh is
 * `mesh`, recording each visited node's parent. Each node is entered at
 * most once, so a (malformed) cycle cannot loop; an explicit stack keeps
 * deep chains off the C stack. */
cm_status find_instance(const tinygltf::Model &m, const std::vector<int> &roots, int mesh,
                        std::vector<char> *seen, std::vector<int> *parent, int *found, cm_error *err)
{
    std::vector<std::pair<int, int>> stack; /* (node, parent) */
    for (size_t i = roots.size(); i-- > 0;) stack.push_back({roots[i], -1});
    while (!stack.empty()) {
        const int ni = stack.back().first, par = stack.back().second;
        stack.pop_back();
        if (ni < 0 || (size_t)ni >= m.nodes.size())
            return cm_fail(err, CM_ERR_INDEX_RANGE, 0, ni, "node reference %d (from %s %d): the document has %zu nodes",
                           ni, par < 0 ? "scene, node" : "node", par, m.nodes.size());
        if ((*seen)[(size_t)ni]) continue;
        (*seen)[(size_t)ni] = 1;
        (*parent)[(size_t)ni] = par;
        const tinygltf::Node &n = m.nodes[(size_t)ni];
        if (n.mesh == mesh) {
            *found = ni;
            return CM_OK;
        }
        for (size_t c = n.children.size(); c-- > 0;) stack.push_back({n.children[c], ni});
    }
    return CM_OK;
}

/* World transform of the mesh: the first node instancing it in the default
 * scene (else scene 0), else among all root nodes; identity if no node
 * does. A mesh instanced by several nodes is read through the first one:
 * the spec (one mesh in, one UV set out) cannot pick an instance yet, and
 * the UVs of a similarity-transformed instance are the same anyway. A
 * skinned node's own transform is ignored, as the glTF spec says: the
 * bind-pose positions are the mesh's local positions. Only the transforms
 * on the path to that node are evaluated (and checked). */
cm_status mesh_world(const tinygltf::Model &m, int mesh, Mat4 *world, int *node, cm_error *err)
{
    *world = identity();
    *node = -1;
    std::vector<char> seen(m.nodes.size(), 0);
    std::vector<int> parent(m.nodes.size(), -1);
    cm_status st = CM_OK;
    int scene = m.defaultScene >= 0 && (size_t)m.defaultScene < m.scenes.size() ? m.defaultScene
                                                                                 : (m.scenes.empty() ? -1 : 0);
    if (scene >= 0) st = find_instance(m, m.scenes[(size_t)scene].nodes, mesh, &seen, &parent, node, err);
    if (!st && *node < 0) {
        std::vector<char> is_child(m.nodes.size(), 0);
        for (const tinygltf::Node &n : m.nodes)
            for (int c : n.children)
                if (c >= 0 && (size_t)c < m.nodes.size()) is_child[(size_t)c] = 1;
        std::vector<int> roots;
        for (size_t i = 0; i < m.nodes.size(); i++)
            if (!is_child[i]) roots.push_back((int)i);
        st = find_instance(m, roots, mesh, &seen, &parent, node, err);
    }
    if (st || *node < 0) return st;
    if (m.nodes[(size_t)*node].skin >= 0) return CM_OK;
    std::vector<int> chain; /* node, its parent, ..., the root */
    for (int ni = *node; ni >= 0; ni = parent[(size_t)ni]) chain.push_back(ni);
    for (size_t i = chain.size(); i-- > 0;) {
        Mat4 local = identity(); /* node_local fills it; initialized for the compiler */
        st = node_local(m.nodes[(size_t)chain[i]], chain[i], &local, err);
        if (st) return st;
        *world = mul(*world, local);
    }
    return CM_OK;
}

/* ---- welding ------------------------------------------------------------ */

struct Key {
    uint64_t b[3];
    bool operator==(const Key &o) const { return b[0] == o.b[0] && b[1] == o.b[1] && b[2] == o.b[2]; }
};
struct KeyHash {
    size_t operator()(const Key &k) const
    {
        uint64_t h = 1469598103934665603ull;
        for (uint64_t v : k.b) { h ^= v; h *= 1099511628211ull; h ^= h >> 29; }
        return (size_t)h;
    }
};

uint64_t bits_of(double d)
{
    if (d == 0.0) d = 0.0; /* -0.0 and 0.0 are the same position */
    uint64_t u;
    std::memcpy(&u, &d, 8);
    return u;
}

/* rep[v] = the lowest index with bitwise the same local position. */
int64_t weld(const std::vector<double> &local, std::vector<int32_t> *rep)
{
    size_t nv = local.size() / 3;
    rep->resize(nv);
    std::unordered_map<Key, int32_t, KeyHash> first;
    first.reserve(nv);
    int64_t welded = 0;
    for (size_t v = 0; v < nv; v++) {
        Key k{{bits_of(local[3 * v]), bits_of(local[3 * v + 1]), bits_of(local[3 * v + 2])}};
        auto ins = first.emplace(k, (int32_t)v);
        (*rep)[v] = ins.first->second;
        if (!ins.second) welded++;
    }
    return welded;
}

/* ---- reading ------------------------------------------------------------ */

cm_status load_model(const uint8_t *bytes, size_t len, const cm_gltf_options *opts, cm_gltf *doc, cm_error *err)
{
    if (len > UINT32_MAX)
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "glTF input of %zu bytes: the limit is 4 GiB", len);
    const bool glb = len >= 4 && std::memcmp(bytes, "glTF", 4) == 0;
    const char *json_text = reinterpret_cast<const char *>(bytes);
    size_t json_len = len;
    if (glb) {
        if (len < 20)
            return cm_fail(err, CM_ERR_PARSE, 0, -1, "GLB of %zu bytes is shorter than its 20-byte header", len);
        uint32_t version = load_u32(bytes + 4), total = load_u32(bytes + 8), clen = load_u32(bytes + 12),
                 ctype = load_u32(bytes + 16);
        if (version != 2)
            return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "GLB version %u (only 2 is read)", version);
        if (total > len || ctype != 0x4E4F534Au || (uint64_t)clen + 20 > total)
            return cm_fail(err, CM_ERR_PARSE, 0, -1,
                           "GLB header: length %u, JSON chunk of %u bytes (type 0x%08x) in %zu bytes of input",
                           total, clen, ctype, len);
        json_text += 20;
        json_len = clen;
    }
    std::vector<std::string> image_uris;
    External ext;
    cm_status st = prescan(json_text, json_len, glb, opts, &ext, &image_uris, err);
    if (st) return st;

    tinygltf::TinyGLTF loader;
    tinygltf::FsCallbacks fs = {&fs_exists, &fs_expand, &fs_read, &fs_write, &ext};
    loader.SetFsCallbacks(fs);
    loader.SetImageLoader(&keep_image, &image_uris);
    std::string terr, twarn;
    bool ok = glb ? loader.LoadBinaryFromMemory(&doc->model, &terr, &twarn, bytes, (unsigned int)len, "")
                  : loader.LoadASCIIFromString(&doc->model, &terr, &twarn, json_text, (unsigned int)json_len, "");
    if (!ok) {
        while (!terr.empty() && (terr.back() == '\n' || terr.back() == ' ')) terr.pop_back();
        for (char &c : terr)
            if (c == '\n') c = ';';
        return cm_fail(err, CM_ERR_PARSE, 0, -1, "glTF: %s", terr.empty() ? "tinygltf failed" : terr.c_str());
    }
    doc->binary = glb;
    return CM_OK;
}

/* The primitive's corners (glTF vertex indices), 3 per triangle. */
cm_status primitive_triangles(const tinygltf::Model &m, const tinygltf::Primitive &p, uint64_t nv,
                              std::vector<int32_t> *tri, int64_t *input_faces, cm_error *err)
{
    std::vector<uint32_t> list;
    if (p.indices >= 0) {
        Packed ix;
        cm_status st = read_packed(m, p.indices, "indices", &ix, err);
        if (st) return st;
        if (ix.ncomp != 1 || !is_index_type(ix.ctype))
            return cm_fail(err, CM_ERR_PARSE, 0, p.indices,
                           "indices accessor %d is not SCALAR unsigned byte/short/int (componentType %d)", p.indices,
                           ix.ctype);
        list.resize(ix.count);
        for (size_t i = 0; i < ix.count; i++) {
            list[i] = index_value(ix.bytes.data() + i * ix.elem, ix.ctype);
            if (list[i] >= nv)
                return cm_fail(err, CM_ERR_INDEX_RANGE, 0, (int64_t)i,
                               "index %u at position %zu of the index list (accessor %d) is not below the %llu "
                               "vertices", list[i], i, p.indices, (unsigned long long)nv);
        }
    } else {
        list.resize((size_t)nv);
        for (size_t i = 0; i < list.size(); i++) list[i] = (uint32_t)i;
    }
    const size_t n = list.size();
    const uint64_t ntri = triangles_of(p.mode, n);
    if (ntri > (uint64_t)(INT32_MAX / 3))
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "%llu triangles (limit %d)", (unsigned long long)ntri,
                       INT32_MAX / 3);
    *input_faces = (int64_t)ntri;
    tri->clear();
    tri->reserve((size_t)ntri * 3);
    auto put = [&](uint32_t a, uint32_t b, uint32_t c) {
        tri->push_back((int32_t)a); tri->push_back((int32_t)b); tri->push_back((int32_t)c);
    };
    if (p.mode == TINYGLTF_MODE_TRIANGLES) {
        /* A count that is not a multiple of 3 is invalid glTF; the 1 or 2
         * leftover indices are ignored, as renderers do. */
        for (size_t t = 0; t + 2 < n; t += 3) put(list[t], list[t + 1], list[t + 2]);
    } else if (p.mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        /* glTF: triangle i is (i, i+1, i+2) for even i, (i, i+2, i+1) for odd
         * i, so that all keep the first one's winding. Triangles with a
         * repeated index are dropped silently: repeating an index is the
         * standard way to restart a strip, not a defect of the surface. */
        for (size_t i = 0; i + 2 < n; i++) {
            uint32_t a = list[i], b = list[i + 1], c = list[i + 2];
            if (a == b || b == c || a == c) continue;
            if (i % 2 == 0) put(a, b, c);
            else put(a, c, b);
        }
    } else {
        for (size_t i = 1; i + 1 < n; i++) put(list[0], list[i], list[i + 1]);
    }
    return CM_OK;
}

/* The local positions (x, y, z triples) through the world matrix into out
 * (as many doubles); the first vertex whose result is not finite, or -1. */
int64_t to_world(const std::vector<double> &local, const Mat4 &world, double *out)
{
    const double *M = world.m;
    for (size_t v = 0; v < local.size() / 3; v++) {
        const double x = local[3 * v], y = local[3 * v + 1], z = local[3 * v + 2];
        for (int r = 0; r < 3; r++) {
            const double w = M[r] * x + M[4 + r] * y + M[8 + r] * z + M[12 + r];
            if (!std::isfinite(w)) return (int64_t)v;
            out[3 * v + (size_t)r] = w;
        }
    }
    return -1;
}

struct MeshFree { void operator()(cm_mesh *x) const { cm_mesh_free(x); } };

/* Meshes referenced by two or more nodes, and non-triangle primitives. */
void scene_counts(const tinygltf::Model &m, cm_gltf *doc)
{
    std::vector<int> uses(m.meshes.size(), 0);
    for (const tinygltf::Node &n : m.nodes)
        if (n.mesh >= 0 && (size_t)n.mesh < m.meshes.size()) uses[(size_t)n.mesh]++;
    doc->instanced_meshes = 0;
    for (int u : uses) doc->instanced_meshes += u >= 2;
    doc->untouched_primitives = 0;
    for (const tinygltf::Mesh &me : m.meshes)
        for (const tinygltf::Primitive &p : me.primitives) doc->untouched_primitives += !is_triangle_mode(p.mode);
}

/* Every triangle primitive of every mesh as one cm_mesh: the parts follow
 * mesh and primitive order, each with its own vertices (welded within the
 * part only, so no chart crosses from one primitive to another) in the world
 * space of its mesh's first instance. A triangle primitive without
 * triangles is left as it is (counted as untouched). */
cm_status read_scene(std::unique_ptr<cm_gltf> &doc, const cm_gltf_options *opts, cm_gltf **out_doc,
                     cm_mesh **out_mesh, cm_error *err)
{
    const tinygltf::Model &m = doc->model;
    const bool do_weld = !(opts && opts->keep_seams);
    std::vector<double> pos;
    std::vector<int32_t> tri, weld_rep;
    int64_t input_faces = 0, welded = 0;
    for (size_t mi = 0; mi < m.meshes.size(); mi++) {
        Mat4 world = identity();
        bool have_world = false;
        for (size_t pi = 0; pi < m.meshes[mi].primitives.size(); pi++) {
            const tinygltf::Primitive &p = m.meshes[mi].primitives[pi];
            if (!is_triangle_mode(p.mode)) continue;
            auto pos_it = p.attributes.find("POSITION");
            if (pos_it == p.attributes.end())
                return cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)pi,
                               "mesh %zu primitive %zu has no POSITION attribute", mi, pi);
            std::vector<double> local;
            cm_status st = read_vec3(m, pos_it->second, "POSITION", &local, err);
            if (st) return st;
            const size_t nv = local.size() / 3;
            for (size_t v = 0; v < nv; v++)
                if (!std::isfinite(local[3 * v]) || !std::isfinite(local[3 * v + 1]) ||
                    !std::isfinite(local[3 * v + 2]))
                    return cm_fail(err, CM_ERR_NONFINITE, 0, (int64_t)v,
                                   "mesh %zu primitive %zu: vertex %zu has a non-finite position", mi, pi, v);
            std::vector<int32_t> local_tri;
            int64_t faces = 0;
            st = primitive_triangles(m, p, nv, &local_tri, &faces, err);
            if (st) return st;
            const size_t nf = local_tri.size() / 3;
            if (nv == 0 || nf == 0) { doc->untouched_primitives++; continue; }
            if (pos.size() / 3 + nv > (size_t)INT32_MAX || tri.size() / 3 + nf > (size_t)INT32_MAX)
                return cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)pi,
                               "mesh %zu primitive %zu: the scene exceeds 2^31 vertices or triangles", mi, pi);
            if (!have_world) {
                int node;
                st = mesh_world(m, (int)mi, &world, &node, err);
                if (st) return st;
                have_world = true;
            }
            cm_gltf_part part;
            part.mesh = (int)mi;
            part.primitive = (int)pi;
            part.material = p.material;
            part.first_vertex = (int32_t)(pos.size() / 3);
            part.vertices = (int32_t)nv;
            part.first_triangle = (int32_t)(tri.size() / 3);
            part.triangles = (int32_t)nf;
            const size_t at = pos.size();
            pos.resize(at + 3 * nv);
            const int64_t bad = to_world(local, world, pos.data() + at);
            if (bad >= 0)
                return cm_fail(err, CM_ERR_NONFINITE, 0, bad,
                               "mesh %zu primitive %zu: vertex %lld is not finite after its node's transform", mi,
                               pi, (long long)bad);
            std::vector<int32_t> rep;
            if (do_weld) welded += weld(local, &rep);
            for (size_t v = 0; v < nv; v++)
                weld_rep.push_back(part.first_vertex + (do_weld ? rep[v] : (int32_t)v));
            for (size_t i = 0; i < 3 * nf; i++) {
                doc->orig_tri.push_back(local_tri[i]);
                tri.push_back(part.first_vertex + (do_weld ? rep[(size_t)local_tri[i]] : local_tri[i]));
            }
            input_faces += faces;
            doc->parts.push_back(part);
        }
    }
    if (doc->parts.empty())
        return cm_fail(err, CM_ERR_EMPTY, 0, -1, "no triangle primitive with triangles in the document's %zu meshes",
                       m.meshes.size());
    std::unique_ptr<cm_mesh, MeshFree> mesh(cm_mesh_alloc());
    if (!mesh) throw std::bad_alloc();
    const size_t nv = pos.size() / 3, nf = tri.size() / 3;
    mesh->nv = (int32_t)nv;
    mesh->nf = (int32_t)nf;
    mesh->input_faces = input_faces;
    mesh->pos = static_cast<double *>(std::malloc(3 * nv * sizeof(double)));
    mesh->tri = static_cast<int32_t *>(std::malloc(3 * nf * sizeof(int32_t)));
    if (!mesh->pos || !mesh->tri) throw std::bad_alloc();
    std::memcpy(mesh->pos, pos.data(), 3 * nv * sizeof(double));
    std::memcpy(mesh->tri, tri.data(), 3 * nf * sizeof(int32_t));
    if (do_weld) {
        mesh->welded_vertices = welded;
        mesh->weld_rep = static_cast<int32_t *>(std::malloc(nv * sizeof(int32_t)));
        if (!mesh->weld_rep) throw std::bad_alloc();
        std::memcpy(mesh->weld_rep, weld_rep.data(), nv * sizeof(int32_t));
    }
    doc->mesh_index = doc->parts.size() == 1 ? doc->parts[0].mesh : -1;
    doc->prim_index = doc->parts.size() == 1 ? doc->parts[0].primitive : -1;
    doc->nv = (int32_t)nv;
    doc->nf = (int32_t)nf;
    *out_doc = doc.release();
    *out_mesh = mesh.release();
    return CM_OK;
}

cm_status read_impl(const void *buf, size_t len, const cm_gltf_options *opts, cm_gltf **out_doc,
                    cm_mesh **out_mesh, cm_error *err)
{
    if (!buf && len) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_gltf_read: buf is NULL");
    if (len == 0) return cm_fail(err, CM_ERR_EMPTY, 0, -1, "glTF input is empty");

    std::unique_ptr<cm_gltf> doc(new cm_gltf());
    cm_status st = load_model(static_cast<const uint8_t *>(buf), len, opts, doc.get(), err);
    if (st) return st;
    const tinygltf::Model &m = doc->model;
    scene_counts(m, doc.get());

    if (opts && opts->all_primitives && !opts->has_primitive) {
        int triangle_prims = 0;
        for (const tinygltf::Mesh &me : m.meshes)
            for (const tinygltf::Primitive &p : me.primitives) triangle_prims += is_triangle_mode(p.mode);
        /* One triangle primitive reads as it always did (same bytes out). */
        if (triangle_prims > 1) return read_scene(doc, opts, out_doc, out_mesh, err);
    }

    int mi = -1, pi = -1;
    st = choose_primitive(m, opts, &mi, &pi, err);
    if (st) return st;
    const tinygltf::Primitive &p = m.meshes[(size_t)mi].primitives[(size_t)pi];
    auto pos_it = p.attributes.find("POSITION");
    if (pos_it == p.attributes.end())
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, pi, "mesh %d primitive %d has no POSITION attribute", mi, pi);

    std::vector<double> local;
    st = read_vec3(m, pos_it->second, "POSITION", &local, err);
    if (st) return st;
    const size_t nv = local.size() / 3;
    if (nv == 0) return cm_fail(err, CM_ERR_EMPTY, 0, -1, "mesh %d primitive %d has no vertices", mi, pi);
    for (size_t v = 0; v < nv; v++)
        if (!std::isfinite(local[3 * v]) || !std::isfinite(local[3 * v + 1]) || !std::isfinite(local[3 * v + 2]))
            return cm_fail(err, CM_ERR_NONFINITE, 0, (int64_t)v, "vertex %zu has a non-finite position (%g, %g, %g)",
                           v, local[3 * v], local[3 * v + 1], local[3 * v + 2]);

    int64_t input_faces = 0;
    st = primitive_triangles(m, p, nv, &doc->orig_tri, &input_faces, err);
    if (st) return st;
    const size_t nf = doc->orig_tri.size() / 3;
    if (nf == 0)
        return cm_fail(err, CM_ERR_EMPTY, 0, -1, "mesh %d primitive %d (%s) has no triangles", mi, pi,
                       mode_name(p.mode));

    Mat4 world;
    int node;
    st = mesh_world(m, mi, &world, &node, err);
    if (st) return st;

    std::unique_ptr<cm_mesh, MeshFree> mesh(cm_mesh_alloc());
    if (!mesh) throw std::bad_alloc();
    mesh->nv = (int32_t)nv;
    mesh->nf = (int32_t)nf;
    mesh->input_faces = input_faces;
    mesh->pos = static_cast<double *>(std::malloc(3 * nv * sizeof(double)));
    mesh->tri = static_cast<int32_t *>(std::malloc(3 * nf * sizeof(int32_t)));
    if (!mesh->pos || !mesh->tri) throw std::bad_alloc();
    const int64_t bad = to_world(local, world, mesh->pos);
    if (bad >= 0)
        return cm_fail(err, CM_ERR_NONFINITE, 0, bad, "vertex %lld is not finite after node %d's transform",
                       (long long)bad, node);
    const bool do_weld = !(opts && opts->keep_seams);
    if (do_weld) {
        mesh->welded_vertices = weld(local, &doc->rep);
        mesh->weld_rep = static_cast<int32_t *>(std::malloc(nv * sizeof(int32_t)));
        if (!mesh->weld_rep) throw std::bad_alloc();
        std::memcpy(mesh->weld_rep, doc->rep.data(), nv * sizeof(int32_t));
    }
    for (size_t i = 0; i < 3 * nf; i++)
        mesh->tri[i] = do_weld ? doc->rep[(size_t)doc->orig_tri[i]] : doc->orig_tri[i];

    doc->mesh_index = mi;
    doc->prim_index = pi;
    doc->nv = (int32_t)nv;
    doc->nf = (int32_t)nf;
    cm_gltf_part part;
    part.mesh = mi;
    part.primitive = pi;
    part.material = p.material;
    part.first_vertex = 0;
    part.vertices = (int32_t)nv;
    part.first_triangle = 0;
    part.triangles = (int32_t)nf;
    doc->parts.push_back(part);
    *out_doc = doc.release();
    *out_mesh = mesh.release();
    return CM_OK;
}

/* ---- writing ------------------------------------------------------------ */

/* Appends views and accessors to a model, data going to buffer 0. */
struct Appender {
    tinygltf::Model &m;

    int view(const std::vector<uint8_t> &bytes, int target)
    {
        if (m.buffers.empty()) m.buffers.emplace_back();
        std::vector<unsigned char> &d = m.buffers[0].data;
        while (d.size() % 4) d.push_back(0); /* accessors need 4-byte alignment */
        tinygltf::BufferView v;
        v.buffer = 0;
        v.byteOffset = d.size();
        v.byteLength = bytes.size();
        v.target = target;
        d.insert(d.end(), bytes.begin(), bytes.end());
        m.bufferViews.push_back(v);
        return (int)m.bufferViews.size() - 1;
    }

    /* A float accessor of n elements of nc components (with min/max). */
    int floats(const std::vector<float> &vals, int nc, int type)
    {
        const size_t n = vals.size() / (size_t)nc;
        std::vector<uint8_t> bytes(vals.size() * 4);
        for (size_t i = 0; i < vals.size(); i++) store_f32(bytes.data() + 4 * i, vals[i]);
        tinygltf::Accessor a;
        a.bufferView = view(bytes, TINYGLTF_TARGET_ARRAY_BUFFER);
        a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
        a.type = type;
        a.count = n;
        a.minValues.assign((size_t)nc, 0.0);
        a.maxValues.assign((size_t)nc, 0.0);
        for (size_t i = 0; i < n; i++)
            for (int c = 0; c < nc; c++) {
                double x = vals[i * (size_t)nc + (size_t)c];
                if (i == 0 || x < a.minValues[(size_t)c]) a.minValues[(size_t)c] = x;
                if (i == 0 || x > a.maxValues[(size_t)c]) a.maxValues[(size_t)c] = x;
            }
        m.accessors.push_back(a);
        return (int)m.accessors.size() - 1;
    }

    /* Raw elements with the layout of accessor `like` (min/max kept: the
     * appended elements are copies of existing ones). Vertex attribute
     * elements must start at multiples of 4 bytes (glTF 2.0 3.6.2.4), so
     * one of 2, 3 or 6 bytes (u16 SCALAR, u8 VEC3, ...) gets a padded
     * byteStride. */
    int raw(const Packed &p, const tinygltf::Accessor &like)
    {
        tinygltf::Accessor a;
        if (p.elem % 4) {
            const size_t stride = (p.elem + 3) / 4 * 4;
            std::vector<uint8_t> padded(p.count * stride, 0);
            for (size_t i = 0; i < p.count; i++)
                std::memcpy(padded.data() + i * stride, p.bytes.data() + i * p.elem, p.elem);
            a.bufferView = view(padded, TINYGLTF_TARGET_ARRAY_BUFFER);
            m.bufferViews[(size_t)a.bufferView].byteStride = stride;
        } else {
            a.bufferView = view(p.bytes, TINYGLTF_TARGET_ARRAY_BUFFER);
        }
        a.componentType = p.ctype;
        a.type = like.type;
        a.normalized = p.normalized;
        a.count = p.count;
        a.minValues = like.minValues;
        a.maxValues = like.maxValues;
        a.name = like.name;
        m.accessors.push_back(a);
        return (int)m.accessors.size() - 1;
    }
};

/* Point texture references that used TEXCOORD_0 at TEXCOORD_n instead,
 * so the textures keep sampling the coordinates they were made for: the
 * core textureInfos, KHR_texture_transform's texCoord override, and the
 * "...Texture" objects inside material extensions (KHR_materials_*). */
void remap_value_texcoords(tinygltf::Value &v, int n);

void remap_texture_transform(tinygltf::ExtensionMap &ext, int n)
{
    auto it = ext.find("KHR_texture_transform");
    if (it == ext.end() || !it->second.IsObject()) return;
    auto &o = it->second.Get<tinygltf::Value::Object>();
    auto tc = o.find("texCoord");
    if (tc != o.end() && tc->second.IsInt() && tc->second.Get<int>() == 0) tc->second = tinygltf::Value(n);
}

void remap_info(int &texcoord, tinygltf::ExtensionMap &ext, int n)
{
    if (texcoord == 0) texcoord = n;
    remap_texture_transform(ext, n);
}

void remap_value_texcoords(tinygltf::Value &v, int n)
{
    if (!v.IsObject()) return;
    for (auto &kv : v.Get<tinygltf::Value::Object>()) {
        tinygltf::Value &child = kv.second;
        if (!child.IsObject()) continue;
        const std::string &key = kv.first;
        if (key.size() >= 7 && key.compare(key.size() - 7, 7, "Texture") == 0 && child.Has("index")) {
            auto &o = child.Get<tinygltf::Value::Object>();
            auto tc = o.find("texCoord");
            if (tc == o.end() || (tc->second.IsInt() && tc->second.Get<int>() == 0)) o["texCoord"] = tinygltf::Value(n);
            auto ex = o.find("extensions");
            if (ex != o.end() && ex->second.IsObject()) {
                auto &eo = ex->second.Get<tinygltf::Value::Object>();
                auto tt = eo.find("KHR_texture_transform");
                if (tt != eo.end() && tt->second.IsObject()) {
                    auto &to = tt->second.Get<tinygltf::Value::Object>();
                    auto t2 = to.find("texCoord");
                    if (t2 != to.end() && t2->second.IsInt() && t2->second.Get<int>() == 0)
                        t2->second = tinygltf::Value(n);
                }
            }
        } else {
            remap_value_texcoords(child, n);
        }
    }
}

void remap_material(tinygltf::Material &mat, int n)
{
    remap_info(mat.pbrMetallicRoughness.baseColorTexture.texCoord, mat.pbrMetallicRoughness.baseColorTexture.extensions, n);
    remap_info(mat.pbrMetallicRoughness.metallicRoughnessTexture.texCoord,
               mat.pbrMetallicRoughness.metallicRoughnessTexture.extensions, n);
    remap_info(mat.normalTexture.texCoord, mat.normalTexture.extensions, n);
    remap_info(mat.occlusionTexture.texCoord, mat.occlusionTexture.extensions, n);
    remap_info(mat.emissiveTexture.texCoord, mat.emissiveTexture.extensions, n);
    for (auto &kv : mat.extensions) remap_value_texcoords(kv.second, n);
}

/* The glTF vertex behind output vertex v of output triangle t: its corner
 * in the source triangle (whose welded index matches), else v itself. */
int32_t original_vertex(const cm_gltf *doc, const cm_result *r, int32_t t, int32_t v)
{
    int32_t s = r->tri_src ? r->tri_src[t] : t;
    if (s < 0 || s >= doc->nf) return v;
    for (int k = 0; k < 3; k++) {
        int32_t o = doc->orig_tri[3 * (size_t)s + (size_t)k];
        int32_t w = doc->rep.empty() ? o : doc->rep[(size_t)o];
        if (w == v) return o;
    }
    return v;
}

/* tinygltf 2.7.0 serializes an object with no members as null (a scene
 * without nodes, a material or sampler with only defaults, a primitive with
 * empty attributes), which neither it nor other readers accept. glTF never
 * allows null, so every null outside extras becomes {}. For GLB the JSON
 * chunk is rebuilt around the unchanged BIN chunk. */
void nulls_to_objects(json &j, int depth)
{
    if (depth > kMaxJsonDepth) return;
    if (j.is_array()) {
        for (json &e : j) {
            if (e.is_null()) e = json::object();
            else nulls_to_objects(e, depth + 1);
        }
    } else if (j.is_object()) {
        for (auto it = j.begin(); it != j.end(); ++it) {
            if (it.key() == "extras") continue;
            if (it->is_null()) *it = json::object();
            else nulls_to_objects(*it, depth + 1);
        }
    }
}

/* ext_uri: buffer 0 was written with a placeholder and is external: its
 * uri becomes ext_uri and its byteLength ext_len. */
cm_status repair_output(std::string *s, bool binary, const char *ext_uri, size_t ext_len, cm_error *err)
{
    size_t json_at = 0, json_len = s->size();
    if (binary) {
        const uint8_t *b = reinterpret_cast<const uint8_t *>(s->data());
        if (s->size() < 20 || (json_len = load_u32(b + 12)) > s->size() - 20)
            return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "tinygltf wrote a malformed GLB");
        json_at = 20;
    }
    json j = json::parse(s->begin() + (std::ptrdiff_t)json_at, s->begin() + (std::ptrdiff_t)(json_at + json_len));
    nulls_to_objects(j, 0);
    if (ext_uri) {
        json &b0 = j["buffers"][0];
        b0["uri"] = ext_uri;
        b0["byteLength"] = ext_len;
    }
    if (!binary) {
        *s = j.dump(2);
        s->push_back('\n');
        return CM_OK;
    }
    std::string text = j.dump();
    while (text.size() % 4) text.push_back(' '); /* the JSON chunk is space-padded */
    const std::string bin = s->substr(20 + json_len);
    if (20 + (uint64_t)text.size() + bin.size() > UINT32_MAX)
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "GLB output of %zu bytes exceeds the 4 GiB format",
                       20 + text.size() + bin.size());
    std::string out(20, '\0');
    uint8_t *h = reinterpret_cast<uint8_t *>(&out[0]);
    std::memcpy(h, "glTF", 4);
    store_u32(h + 4, 2);
    store_u32(h + 8, (uint32_t)(20 + text.size() + bin.size()));
    store_u32(h + 12, (uint32_t)text.size());
    store_u32(h + 16, 0x4E4F534Au);
    out += text;
    out += bin;
    *s = std::move(out);
    return CM_OK;
}

/* Per-component bounds of packed elements as glTF's accessor min/max want
 * them: the stored values (normalization not applied; floats exactly as
 * stored, which a double holds). */
void packed_bounds(const Packed &pk, std::vector<double> *mn, std::vector<double> *mx)
{
    const size_t cs = (size_t)component_size(pk.ctype), nc = (size_t)pk.ncomp;
    mn->assign(nc, 0.0);
    mx->assign(nc, 0.0);
    for (size_t i = 0; i < pk.count; i++)
        for (size_t c = 0; c < nc; c++) {
            double x = component_value(pk.bytes.data() + (nc * i + c) * cs, pk.ctype, false);
            if (i == 0 || x < (*mn)[c]) (*mn)[c] = x;
            if (i == 0 || x > (*mx)[c]) (*mx)[c] = x;
        }
}

/* What both writers do once the chosen primitive's geometry is final: POSITION
 * bounds when missing, the old TEXCOORD_0 moved up and the material remapped,
 * the new TEXCOORD_0 (uv: 2 floats per vertex of the primitive), Draco
 * dropped, image URIs, buffers merged, serialized and repaired. m is the
 * caller's copy of doc->model. */
/* Remapped copies of materials: (material, texcoord set moved to) -> the copy. */
typedef std::map<std::pair<int, int>, int> MaterialCopies;

/* The set a material's normal map samples: its texCoord, or the override
 * of its KHR_texture_transform; -1 without a normal map. */
int normal_map_set(const tinygltf::Material &mat)
{
    if (mat.normalTexture.index < 0) return -1;
    auto it = mat.normalTexture.extensions.find("KHR_texture_transform");
    if (it != mat.normalTexture.extensions.end() && it->second.IsObject() && it->second.Has("texCoord") &&
        it->second.Get("texCoord").IsInt())
        return it->second.Get("texCoord").Get<int>();
    return mat.normalTexture.texCoord;
}

/* A primitive's TANGENT recomputed by MikkTSpace (tangents.h) from its
 * POSITION, NORMAL and the new UVs, when its normal map samples the set the
 * UVs were written to: the old tangents were made for the old coordinates.
 * A normal map that keeps its set (the default moves it with the old
 * TEXCOORD_0), no normal map, or no NORMAL (tangents need one): kept. Morph
 * targets' TANGENT displacements belong to the old frame and are dropped
 * with it. */
cm_status refresh_tangents(tinygltf::Model &m, tinygltf::Primitive &p, int written, const std::vector<float> &uv,
                           Appender &app, cm_gltf_write_report *rep, cm_error *err)
{
    auto ta = p.attributes.find("TANGENT");
    if (ta == p.attributes.end()) return CM_OK;
    const bool stale = p.material >= 0 && (size_t)p.material < m.materials.size() &&
                       normal_map_set(m.materials[(size_t)p.material]) == written;
    auto na = p.attributes.find("NORMAL");
    if (!stale || na == p.attributes.end()) {
        rep->tangents_kept++;
        return CM_OK;
    }
    std::vector<double> pos, nrm;
    cm_status st = read_vec3(m, p.attributes["POSITION"], "POSITION", &pos, err);
    if (!st) st = read_vec3(m, na->second, "NORMAL", &nrm, err);
    if (st) return st;
    const size_t nv = pos.size() / 3;
    if (nrm.size() != pos.size() || uv.size() != 2 * nv)
        return cm_fail(err, CM_ERR_PARSE, 0, na->second, "NORMAL has %zu elements, POSITION %zu", nrm.size() / 3, nv);
    std::vector<int32_t> tri;
    int64_t faces = 0;
    st = primitive_triangles(m, p, nv, &tri, &faces, err);
    if (st) return st;
    std::vector<float> fp(pos.begin(), pos.end()), fn(nrm.begin(), nrm.end()), tan(4 * nv);
    std::vector<uint32_t> idx(tri.begin(), tri.end());
    cm_tangent_stats ts;
    st = cm_tangents_mikktspace(fp.data(), fn.data(), uv.data(), (int32_t)nv, idx.data(), (int64_t)idx.size(),
                                CM_TANGENT_SIGN_GLTF, tan.data(), &ts, err);
    if (st) return st;
    ta->second = app.floats(tan, 4, TINYGLTF_TYPE_VEC4);
    for (auto &t : p.targets) t.erase("TANGENT");
    rep->tangents_recomputed++;
    rep->tangent_vertices_inexact += ts.n_split_vertices;
    return CM_OK;
}

/* The new UVs as TEXCOORD_0 of mesh mi's primitive pi, the old set moved
 * up and its material remapped (a copy when other primitives share it: one
 * copy per material and set, which all primitives of a scene that move the
 * same set share); or, texcoord > 0, as TEXCOORD_<texcoord>, replacing
 * that set or appending it, the other sets and the material untouched.
 * POSITION bounds filled in, Draco dropped. */
cm_status set_primitive_uv(tinygltf::Model &m, int mi, int pi, const std::vector<float> &uv, int texcoord,
                           Appender &app, MaterialCopies *copies, cm_gltf_write_report *rep, cm_error *err)
{
    cm_status st = CM_OK;
    tinygltf::Primitive &p = m.meshes[(size_t)mi].primitives[(size_t)pi];

    /* POSITION must have min/max (glTF 2.0 3.7.2.1); fill them in when the
     * input left them out. */
    {
        const int pa = p.attributes["POSITION"];
        tinygltf::Accessor &a = m.accessors[(size_t)pa];
        if (a.minValues.size() != 3 || a.maxValues.size() != 3) {
            Packed pk;
            st = read_packed(m, pa, "POSITION", &pk, err);
            if (st) return st;
            packed_bounds(pk, &a.minValues, &a.maxValues);
        }
    }

    if (texcoord > 0) {
        /* glTF numbers the sets from 0 without gaps (3.7.2.1): set N may
         * replace one that exists or follow the last. A morph target's
         * displacement of the replaced set no longer applies. */
        int sets = 0;
        while (p.attributes.count("TEXCOORD_" + std::to_string(sets))) sets++;
        if (texcoord > sets)
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, pi,
                           "texcoord %d: mesh %d primitive %d has %d TEXCOORD set%s, so TEXCOORD_%d would leave a "
                           "gap (glTF numbers the sets from 0 without gaps; at most %d here)", texcoord, mi, pi,
                           sets, sets == 1 ? "" : "s", texcoord, sets);
        const std::string name = "TEXCOORD_" + std::to_string(texcoord);
        for (auto &t : p.targets) t.erase(name);
        p.attributes[name] = app.floats(uv, 2, TINYGLTF_TYPE_VEC2);
    } else {
    /* An old TEXCOORD_0 moves to the first free TEXCOORD_n (n >= 1, so the
     * sets stay numbered without gaps), and the primitive's material is
     * remapped to read set n where it read set 0 -- on a copy of the
     * material when other primitives share it, which keep theirs. */
    auto tc0 = p.attributes.find("TEXCOORD_0");
    if (tc0 != p.attributes.end()) {
        int n = 1;
        while (p.attributes.count("TEXCOORD_" + std::to_string(n))) n++;
        const std::string moved = "TEXCOORD_" + std::to_string(n);
        p.attributes[moved] = tc0->second;
        p.attributes.erase("TEXCOORD_0");
        for (auto &t : p.targets) {
            auto it = t.find("TEXCOORD_0");
            if (it != t.end()) { t[moved] = it->second; t.erase("TEXCOORD_0"); }
        }
        if (p.material >= 0 && (size_t)p.material < m.materials.size()) {
            auto done = copies->find({p.material, n});
            if (done != copies->end()) {
                p.material = done->second;
            } else {
                bool shared = false;
                for (size_t mj = 0; mj < m.meshes.size() && !shared; mj++)
                    for (size_t pj = 0; pj < m.meshes[mj].primitives.size(); pj++)
                        if (m.meshes[mj].primitives[pj].material == p.material &&
                            !((int)mj == mi && (int)pj == pi)) { shared = true; break; }
                const int from = p.material;
                if (shared) {
                    m.materials.push_back(m.materials[(size_t)p.material]);
                    p.material = (int)m.materials.size() - 1;
                }
                remap_material(m.materials[(size_t)p.material], n);
                (*copies)[{from, n}] = p.material;
            }
        }
    }

    p.attributes["TEXCOORD_0"] = app.floats(uv, 2, TINYGLTF_TYPE_VEC2);
    }
    st = refresh_tangents(m, p, texcoord > 0 ? texcoord : 0, uv, app, rep, err);
    if (st) return st;

    /* A Draco-capable loader would decode the compressed copy, which has no
     * TEXCOORD_0: drop the extension from this primitive (its uncompressed
     * attributes are complete) and from extensionsUsed if nothing else
     * still uses it. */
    if (p.extensions.erase("KHR_draco_mesh_compression")) {
        bool used = false;
        for (const auto &me : m.meshes)
            for (const auto &pr : me.primitives)
                if (pr.extensions.count("KHR_draco_mesh_compression")) used = true;
        if (!used)
            m.extensionsUsed.erase(std::remove(m.extensionsUsed.begin(), m.extensionsUsed.end(),
                                               std::string("KHR_draco_mesh_compression")),
                                   m.extensionsUsed.end());
    }
    return st;
}

/* The document's images, buffers and bytes: prefixes on relative image
 * URIs, data: images into a GLB's BIN chunk, buffers merged, serialized. */
cm_status serialize(tinygltf::Model &m, const cm_gltf_write_options *wo, char **buf, size_t *len, uint8_t **bin,
                    size_t *bin_len, cm_error *err)
{
    const int binary = wo && wo->binary;
    const char *ext_uri = !binary && wo && wo->buffer_uri ? wo->buffer_uri : nullptr;
    const char *image_prefix = wo && wo->image_uri_prefix && wo->image_uri_prefix[0] ? wo->image_uri_prefix : nullptr;
    Appender app{m};
    cm_status st = CM_OK;

    /* Relative image URIs get the caller's prefix (an output in another
     * folder than the input), so that the textures still resolve; data:
     * URIs, URIs with a scheme and absolute paths are kept. */
    if (image_prefix)
        for (tinygltf::Image &im : m.images)
            if (!im.uri.empty() && im.uri.rfind("data:", 0) != 0 && !uri_has_scheme(im.uri) && im.uri[0] != '/')
                im.uri = image_prefix + im.uri;

    /* GLB: data: images (from a .gltf input) move into the BIN chunk, where
     * the spec wants them (the validator warns about data: URIs in GLB).
     * Only PNG and JPEG, the core glTF image types, are moved. */
    if (binary) {
        for (tinygltf::Image &im : m.images) {
            if (im.image.empty() || im.uri.rfind("data:", 0) != 0) continue;
            const size_t semi = im.uri.find(';');
            const std::string mime = semi == std::string::npos ? "" : im.uri.substr(5, semi - 5);
            if (mime != "image/png" && mime != "image/jpeg") continue;
            im.bufferView = app.view(im.image, 0);
            im.mimeType = mime;
            im.uri.clear();
        }
    }

    /* A buffer of 0 bytes is invalid glTF (byteLength >= 1) and tinygltf
     * cannot read its own empty data: URI back: give it 4 zero bytes (no
     * view can refer into an empty buffer, so nothing changes meaning). */
    for (tinygltf::Buffer &b : m.buffers)
        if (b.data.empty()) b.data.assign(4, 0);

    /* GLB: all buffers are merged into buffer 0, the BIN chunk (a GLB holds
     * one; other buffers would have to stay data: URIs, which the spec
     * discourages); likewise into the one external file of buffer_uri.
     * Views are re-pointed. Skipped when EXT_meshopt_compression
     * names buffers inside view extensions, which this code does not edit. */
    bool meshopt = false;
    for (const tinygltf::BufferView &v : m.bufferViews) meshopt |= v.extensions.count("EXT_meshopt_compression") > 0;
    if ((binary || ext_uri) && m.buffers.size() > 1 && !meshopt) {
        std::vector<size_t> base(m.buffers.size(), 0);
        std::vector<unsigned char> &d0 = m.buffers[0].data;
        for (size_t i = 1; i < m.buffers.size(); i++) {
            while (d0.size() % 4) d0.push_back(0);
            base[i] = d0.size();
            d0.insert(d0.end(), m.buffers[i].data.begin(), m.buffers[i].data.end());
        }
        for (tinygltf::BufferView &v : m.bufferViews)
            if (v.buffer >= 1 && (size_t)v.buffer < m.buffers.size()) {
                v.byteOffset += base[(size_t)v.buffer];
                v.buffer = 0;
            }
        m.buffers.resize(1);
    }

    /* GLB: buffer 0 is the BIN chunk (tinygltf writes it there when it has
     * no uri); other buffers and all buffers of .gltf become data: URIs. */
    if (binary && !m.buffers.empty()) m.buffers[0].uri.clear();
    /* External: buffer 0's bytes leave the model before serializing (a
     * 4-byte placeholder is written as its data: URI, then replaced by
     * ext_uri in repair_output) instead of being base64-encoded. */
    std::vector<unsigned char> ext_bytes;
    if (ext_uri) {
        ext_bytes.swap(m.buffers[0].data);
        m.buffers[0].data.assign(4, 0);
        m.buffers[0].uri.clear();
    }
    if (binary && !m.buffers.empty() && m.buffers[0].data.size() > (size_t)UINT32_MAX - (64u << 20))
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "GLB output: buffer 0 of %zu bytes exceeds the 4 GiB format",
                       m.buffers[0].data.size());

    tinygltf::TinyGLTF writer;
    tinygltf::FsCallbacks fs = {&fs_exists, &fs_expand, &fs_read, &fs_write, nullptr};
    writer.SetFsCallbacks(fs);
    std::ostringstream os;
    if (!writer.WriteGltfSceneToStream(&m, os, !binary, binary != 0) || !os)
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "tinygltf could not serialize the document");
    std::string s = os.str();
    st = repair_output(&s, binary != 0, ext_uri, ext_bytes.size(), err);
    if (st) return st;
    if (ext_uri) {
        uint8_t *b = static_cast<uint8_t *>(std::malloc(ext_bytes.size() ? ext_bytes.size() : 1));
        if (!b) throw std::bad_alloc();
        if (!ext_bytes.empty()) std::memcpy(b, ext_bytes.data(), ext_bytes.size());
        *bin = b;
        *bin_len = ext_bytes.size();
    }
    char *out = static_cast<char *>(std::malloc(s.size() + 1));
    if (!out) throw std::bad_alloc();
    std::memcpy(out, s.data(), s.size());
    out[s.size()] = 0;
    *buf = out;
    *len = s.size();
    return CM_OK;
}

/* One primitive's UVs (the document's chosen one), then the bytes. */
cm_status finish_write(const cm_gltf *doc, tinygltf::Model &m, const std::vector<float> &uv,
                       const cm_gltf_write_options *wo, char **buf, size_t *len, uint8_t **bin, size_t *bin_len,
                       cm_error *err)
{
    Appender app{m};
    MaterialCopies copies;
    cm_gltf_write_report rep = {};
    cm_status st = set_primitive_uv(m, doc->mesh_index, doc->prim_index, uv, wo ? wo->texcoord : 0, app, &copies,
                                    &rep, err);
    if (st) return st;
    if (wo && wo->report) *wo->report = rep;
    return serialize(m, wo, buf, len, bin, bin_len, err);
}

cm_status write_impl(const cm_gltf *doc, const cm_mesh *mesh, const cm_result *res, const cm_gltf_write_options *wo,
                     char **buf, size_t *len, uint8_t **bin, size_t *bin_len, cm_error *err)
{
    if (!doc || !mesh || !res || !buf || !len)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_gltf_write: a NULL argument");
    if (doc->parts.size() > 1)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "cm_gltf_write: the document was read as a scene of %zu primitives; write its atlas with "
                       "cm_gltf_write_atlas", doc->parts.size());

    if (mesh->nv != doc->nv || mesh->nf != doc->nf)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "cm_gltf_write: the mesh (%d vertices, %d triangles) is not the one read from this document "
                       "(%d, %d)", (int)mesh->nv, (int)mesh->nf, (int)doc->nv, (int)doc->nf);
    const int32_t nv = doc->nv, extra = res->nv - nv;
    /* Extra vertices come from edge splits (cm_result_split_parents): each
     * adds one vertex and one or two triangles; a result with extra
     * vertices and no extra triangles (or the reverse) is not one of ours. */
    if (extra < 0 || res->nf - doc->nf < extra || res->nf - doc->nf > 2 * extra || !res->uv || !res->tri ||
        (extra > 0 && !res->split_parents))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "cm_gltf_write: result of %d vertices, %d triangles does not extend the mesh's %d, %d",
                       (int)res->nv, (int)res->nf, (int)nv, (int)doc->nf);
    for (int32_t v = 0; v < res->nv; v++)
        if (!std::isfinite(res->uv[2 * v]) || !std::isfinite(res->uv[2 * v + 1]))
            return cm_fail(err, CM_ERR_NONFINITE, 0, v, "uv of vertex %d is not finite", (int)v);

    tinygltf::Model m = doc->model;
    Appender app{m};
    cm_status st = CM_OK;
    tinygltf::Primitive &p = m.meshes[(size_t)doc->mesh_index].primitives[(size_t)doc->prim_index];

    /* Edge splits (bridges on straight sides: disk, rectangle, polygon):
     * every attribute gets the new vertices appended and the indices are
     * rewritten. */
    if (extra > 0) {
        std::vector<int32_t> origin((size_t)extra, -1); /* glTF vertex each new one copies */
        std::vector<uint8_t> ibytes(4 * 3 * (size_t)res->nf);
        for (int32_t t = 0; t < res->nf; t++)
            for (int k = 0; k < 3; k++) {
                int32_t v = res->tri[3 * (size_t)t + (size_t)k];
                if (v < 0 || v >= res->nv)
                    return cm_fail(err, CM_ERR_INTERNAL, 0, t, "result triangle %d has vertex %d", (int)t, (int)v);
                uint32_t o = (uint32_t)(v < nv ? original_vertex(doc, res, t, v) : v);
                store_u32(ibytes.data() + 4 * (3 * (size_t)t + (size_t)k), o);
            }
        for (int32_t k = 0; k < extra; k++) {
            int32_t a = res->split_parents[2 * k], b = res->split_parents[2 * k + 1];
            if (a < 0 || a >= nv || b < 0 || b >= nv)
                return cm_fail(err, CM_ERR_INTERNAL, 0, k, "split vertex %d has parents %d, %d", (int)k, (int)a, (int)b);
            origin[(size_t)k] = a;
            for (int32_t t = 0; t < res->nf && origin[(size_t)k] == a; t++)
                for (int c = 0; c < 3; c++)
                    if (res->tri[3 * (size_t)t + (size_t)c] == nv + k) {
                        origin[(size_t)k] = original_vertex(doc, res, t, a);
                        break;
                    }
        }
        /* Extend one attribute map (the primitive's or a morph target's).
         * POSITION: float midpoints of the parents' local positions (or
         * displacements, which interpolate linearly too); others: a copy
         * of the first parent's element. */
        auto extend = [&](std::map<std::string, int> &attrs, const char *where) -> cm_status {
            for (auto &kv : attrs) {
                std::string what = std::string(where) + kv.first;
                if (kv.first == "POSITION") {
                    std::vector<double> pos;
                    cm_status st = read_vec3(m, kv.second, what.c_str(), &pos, err);
                    if (st) return st;
                    if (pos.size() != 3 * (size_t)nv)
                        return cm_fail(err, CM_ERR_PARSE, 0, kv.second, "%s has %zu elements, POSITION %d",
                                       what.c_str(), pos.size() / 3, (int)nv);
                    std::vector<float> f(3 * (size_t)res->nv);
                    for (size_t i = 0; i < pos.size(); i++) f[i] = (float)pos[i];
                    for (int32_t k = 0; k < extra; k++) {
                        size_t a = (size_t)res->split_parents[2 * k], b = (size_t)res->split_parents[2 * k + 1];
                        for (int c = 0; c < 3; c++)
                            f[3 * (size_t)(nv + k) + (size_t)c] = (float)(0.5 * (pos[3 * a + (size_t)c] + pos[3 * b + (size_t)c]));
                    }
                    kv.second = app.floats(f, 3, TINYGLTF_TYPE_VEC3);
                } else {
                    Packed pk;
                    cm_status st = read_packed(m, kv.second, what.c_str(), &pk, err);
                    if (st) return st;
                    if (pk.count != (size_t)nv)
                        return cm_fail(err, CM_ERR_PARSE, 0, kv.second, "%s has %zu elements, POSITION %d",
                                       what.c_str(), pk.count, (int)nv);
                    pk.bytes.resize((size_t)res->nv * pk.elem);
                    for (int32_t k = 0; k < extra; k++)
                        std::memcpy(pk.bytes.data() + (size_t)(nv + k) * pk.elem,
                                    pk.bytes.data() + (size_t)origin[(size_t)k] * pk.elem, pk.elem);
                    pk.count = (size_t)res->nv;
                    const tinygltf::Accessor like = m.accessors[(size_t)kv.second];
                    kv.second = app.raw(pk, like);
                }
            }
            return CM_OK;
        };
        st = extend(p.attributes, "");
        if (st) return st;
        for (size_t t = 0; t < p.targets.size(); t++) {
            std::string where = "morph target " + std::to_string(t) + " ";
            st = extend(p.targets[t], where.c_str());
            if (st) return st;
        }
        tinygltf::Accessor ia;
        ia.bufferView = app.view(ibytes, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
        ia.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
        ia.type = TINYGLTF_TYPE_SCALAR;
        ia.count = 3 * (size_t)res->nf;
        m.accessors.push_back(ia);
        p.indices = (int)m.accessors.size() - 1;
        p.mode = TINYGLTF_MODE_TRIANGLES;
    }

    /* UVs, one per glTF vertex: a welded duplicate takes its
     * representative's (the result is the same, this only makes sure). */
    const int32_t nout = extra > 0 ? res->nv : nv;
    std::vector<float> uv(2 * (size_t)nout);
    for (int32_t v = 0; v < nout; v++) {
        int32_t s = v < nv && !doc->rep.empty() ? doc->rep[(size_t)v] : v;
        uv[2 * (size_t)v] = (float)res->uv[2 * (size_t)s];
        uv[2 * (size_t)v + 1] = (float)res->uv[2 * (size_t)s + 1];
    }
    return finish_write(doc, m, uv, wo, buf, len, bin, bin_len, err);
}

/* ---- writing an atlas: the primitive split along its seams ------------- */

/* One primitive of an atlas: its vertices split where the atlas gives a
 * glTF vertex two UV vertices ((glTF vertex, UV vertex) pairs by first use
 * in the written corner order: 0, 2, 1 for a re-oriented triangle), every
 * attribute and morph target gathered for them, new indices, the UVs.
 * origin gets each new vertex's vertex in the cm_mesh's numbering. */
cm_status write_part_atlas(const cm_gltf *doc, const cm_gltf_part &part, const double *auv,
                           const int32_t *corner_uv, const uint8_t *reversed, int texcoord, tinygltf::Model &m,
                           Appender &app, MaterialCopies *copies, cm_gltf_write_report *rep,
                           std::vector<int32_t> *origin, cm_error *err)
{
    static const int order[2][3] = {{0, 1, 2}, {0, 2, 1}};
    const int32_t nv = part.vertices, nf = part.triangles;
    std::unordered_map<uint64_t, int32_t> slot;
    slot.reserve(3 * (size_t)nf);
    std::vector<int32_t> local;     /* per new vertex: its glTF vertex */
    std::vector<int32_t> uv_of;     /* per new vertex: its UV vertex */
    std::vector<uint32_t> corners(3 * (size_t)nf); /* per written corner: its new vertex */
    for (int32_t t = 0; t < nf; t++) {
        const int32_t T = part.first_triangle + t;
        const int *o = order[reversed && reversed[T] ? 1 : 0];
        for (int k = 0; k < 3; k++) {
            const size_t c = 3 * (size_t)T + (size_t)o[k];
            const int32_t g = doc->orig_tri[c], u = corner_uv[c];
            const uint64_t key = (uint64_t)(uint32_t)g << 32 | (uint32_t)u;
            auto ins = slot.emplace(key, (int32_t)local.size());
            if (ins.second) {
                local.push_back(g);
                origin->push_back(part.first_vertex + g);
                uv_of.push_back(u);
            }
            corners[3 * (size_t)t + (size_t)k] = (uint32_t)ins.first->second;
        }
    }
    const size_t nout = local.size();
    tinygltf::Primitive &p = m.meshes[(size_t)part.mesh].primitives[(size_t)part.primitive];

    /* Each accessor the primitive or its targets use is gathered once (an
     * accessor shared by two attributes stays shared). */
    std::map<int, int> gathered;
    auto gather = [&](std::map<std::string, int> &attrs, const std::string &where) -> cm_status {
        for (auto &kv : attrs) {
            auto done = gathered.find(kv.second);
            if (done != gathered.end()) {
                kv.second = done->second;
                continue;
            }
            const std::string what = where + kv.first;
            Packed src;
            cm_status st = read_packed(m, kv.second, what.c_str(), &src, err);
            if (st) return st;
            if (src.count != (size_t)nv)
                return cm_fail(err, CM_ERR_PARSE, 0, kv.second, "%s (accessor %d) has %zu elements, POSITION %d",
                               what.c_str(), kv.second, src.count, (int)nv);
            Packed out;
            out.count = nout;
            out.elem = src.elem;
            out.ctype = src.ctype;
            out.ncomp = src.ncomp;
            out.normalized = src.normalized;
            out.bytes.resize(nout * src.elem);
            for (size_t i = 0; i < nout; i++)
                std::memcpy(out.bytes.data() + i * src.elem, src.bytes.data() + (size_t)local[i] * src.elem,
                            src.elem);
            const tinygltf::Accessor like = m.accessors[(size_t)kv.second];
            const int na = app.raw(out, like);
            /* The bounds of the vertices kept (an unreferenced vertex is
             * dropped, so the input's may no longer be exact); POSITION's,
             * also a morph target's, are required. */
            packed_bounds(out, &m.accessors[(size_t)na].minValues, &m.accessors[(size_t)na].maxValues);
            gathered[kv.second] = na;
            kv.second = na;
        }
        return CM_OK;
    };
    cm_status st = gather(p.attributes, "");
    if (st) return st;
    for (size_t t = 0; t < p.targets.size(); t++) {
        st = gather(p.targets[t], "morph target " + std::to_string(t) + " ");
        if (st) return st;
    }

    /* Indices: uint16 while the largest index stays below 65535 (glTF
     * reserves the type's maximum for primitive restart). */
    const bool wide = nout > 65535;
    const size_t isz = wide ? 4 : 2;
    std::vector<uint8_t> ibytes(isz * corners.size());
    for (size_t c = 0; c < corners.size(); c++) {
        if (wide) store_u32(ibytes.data() + 4 * c, corners[c]);
        else {
            ibytes[2 * c] = (uint8_t)corners[c];
            ibytes[2 * c + 1] = (uint8_t)(corners[c] >> 8);
        }
    }
    tinygltf::Accessor ia;
    ia.bufferView = app.view(ibytes, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    ia.componentType = wide ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
    ia.type = TINYGLTF_TYPE_SCALAR;
    ia.count = corners.size();
    m.accessors.push_back(ia);
    p.indices = (int)m.accessors.size() - 1;
    p.mode = TINYGLTF_MODE_TRIANGLES;

    std::vector<float> uv(2 * nout);
    for (size_t i = 0; i < nout; i++) {
        uv[2 * i] = (float)auv[2 * (size_t)uv_of[i]];
        uv[2 * i + 1] = (float)auv[2 * (size_t)uv_of[i] + 1];
    }
    return set_primitive_uv(m, part.mesh, part.primitive, uv, texcoord, app, copies, rep, err);
}

/* A multi-chart atlas gives a vertex one UV per chart side, which one glTF
 * vertex cannot hold: every (glTF vertex, UV vertex) pair the corners use
 * becomes a vertex of its own, numbered by first use as the triangles are
 * written. The glTF vertex is the corner's unwelded index (doc->orig_tri),
 * so vertices the input kept apart (normal or UV seams, welded for the
 * map) stay apart even where the atlas has one UV vertex. Every attribute
 * of the primitive and of its morph targets is gathered onto the new
 * vertices as stored (any component type, normalized or not, sparse
 * values applied) and written as a plain accessor with exact min/max. */
cm_status write_atlas_impl(const cm_gltf *doc, const cm_mesh *mesh, const cm_atlas *atlas,
                           const cm_gltf_write_options *wo, char **buf, size_t *len, uint8_t **bin,
                           size_t *bin_len, std::vector<int32_t> *origin, cm_error *err)
{
    if (!doc || !mesh || !atlas || !buf || !len)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_gltf_write_atlas: a NULL argument");
    if (mesh->nv != doc->nv || mesh->nf != doc->nf || !mesh->tri)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "cm_gltf_write_atlas: the mesh (%d vertices, %d triangles) is not the one read from this "
                       "document (%d, %d)", (int)mesh->nv, (int)mesh->nf, (int)doc->nv, (int)doc->nf);
    if (cm_atlas_single(atlas))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "cm_gltf_write_atlas: the atlas is the mesh's one-chart map (cm_atlas_single); write that "
                       "result with cm_gltf_write_ex");
    const cm_atlas_stats *as = cm_atlas_statistics(atlas);
    const int32_t nv = doc->nv, nf = doc->nf;
    if (as->vertices != nv || as->triangles != nf)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "cm_gltf_write_atlas: the atlas (of %lld vertices, %lld triangles) is not this mesh's (%d, %d)",
                       (long long)as->vertices, (long long)as->triangles, (int)nv, (int)nf);
    const size_t nuv = cm_atlas_uv_count(atlas);
    const double *auv = cm_atlas_uv(atlas);
    const int32_t *uv_vertex = cm_atlas_uv_vertex(atlas), *corner_uv = cm_atlas_corner_uv(atlas);
    const uint8_t *reversed = cm_atlas_face_reversed(atlas); /* NULL: none */
    if (nuv == 0 || nuv > (size_t)INT32_MAX || !auv || !uv_vertex || !corner_uv)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_gltf_write_atlas: the atlas has no UV vertices (%zu)", nuv);
    for (size_t u = 0; u < nuv; u++) {
        if (uv_vertex[u] < 0 || uv_vertex[u] >= nv)
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, (int64_t)u,
                           "cm_gltf_write_atlas: UV vertex %zu belongs to vertex %d, not one of the mesh's %d", u,
                           (int)uv_vertex[u], (int)nv);
        if (!std::isfinite(auv[2 * u]) || !std::isfinite(auv[2 * u + 1]))
            return cm_fail(err, CM_ERR_NONFINITE, 0, (int64_t)u, "uv of UV vertex %zu is not finite", u);
    }
    /* Equal counts can still be another mesh's atlas: each corner's UV
     * vertex must belong to the vertex the mesh has there. */
    for (int32_t t = 0; t < nf; t++)
        for (int k = 0; k < 3; k++) {
            const size_t c = 3 * (size_t)t + (size_t)k;
            const int32_t u = corner_uv[c];
            if (u < 0 || (size_t)u >= nuv)
                return cm_fail(err, CM_ERR_BAD_OPTION, 0, t,
                               "cm_gltf_write_atlas: corner %d of triangle %d has UV vertex %d, not one of the "
                               "atlas's %zu", k, (int)t, (int)u, nuv);
            if (uv_vertex[u] != mesh->tri[c])
                return cm_fail(err, CM_ERR_BAD_OPTION, 0, t,
                               "cm_gltf_write_atlas: corner %d of triangle %d has UV vertex %d of vertex %d, but the "
                               "mesh's corner is vertex %d: the atlas is not this mesh's", k, (int)t, (int)u,
                               (int)uv_vertex[u], (int)mesh->tri[c]);
        }

    tinygltf::Model m = doc->model;
    Appender app{m};
    MaterialCopies copies;
    cm_gltf_write_report rep = {};
    origin->clear();
    for (const cm_gltf_part &part : doc->parts) {
        cm_status st = write_part_atlas(doc, part, auv, corner_uv, reversed, wo ? wo->texcoord : 0, m, app, &copies,
                                        &rep, origin, err);
        if (st) return st;
    }
    if (wo && wo->report) *wo->report = rep;
    return serialize(m, wo, buf, len, bin, bin_len, err);
}

}  // namespace

extern "C" {

cm_status cm_gltf_read(const void *buf, size_t len, const cm_gltf_options *opts, cm_gltf **doc, cm_mesh **mesh,
                       cm_error *err)
{
    cm_error_clear(err);
    if (!doc || !mesh) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_gltf_read: doc or mesh is NULL");
    *doc = nullptr;
    *mesh = nullptr;
    try {
        return read_impl(buf, len, opts, doc, mesh, err);
    } catch (const std::bad_alloc &) {
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory reading glTF (%zu bytes)", len);
    } catch (const std::exception &e) {
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "glTF reader: unexpected exception: %s", e.what());
    } catch (...) {
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "glTF reader: unexpected exception");
    }
}

cm_status cm_gltf_write_ex(const cm_gltf *doc, const cm_mesh *mesh, const cm_result *result,
                           const cm_gltf_write_options *opts, char **buf, size_t *len, uint8_t **bin,
                           size_t *bin_len, cm_error *err)
{
    cm_error_clear(err);
    if (buf) *buf = nullptr;
    if (len) *len = 0;
    if (bin) *bin = nullptr;
    if (bin_len) *bin_len = 0;
    if (opts && !opts->binary && opts->buffer_uri && (!bin || !bin_len || !opts->buffer_uri[0]))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "cm_gltf_write_ex: buffer_uri needs bin and bin_len, and must not be empty");
    uint8_t *b = nullptr;
    size_t bl = 0;
    cm_status st;
    try {
        st = write_impl(doc, mesh, result, opts, buf, len, &b, &bl, err);
    } catch (const std::bad_alloc &) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory writing glTF");
    } catch (const std::exception &e) {
        st = cm_fail(err, CM_ERR_INTERNAL, 0, -1, "glTF writer: unexpected exception: %s", e.what());
    } catch (...) {
        st = cm_fail(err, CM_ERR_INTERNAL, 0, -1, "glTF writer: unexpected exception");
    }
    if (st != CM_OK) {
        std::free(b);
        if (buf && *buf) { std::free(*buf); *buf = nullptr; }
        if (len) *len = 0;
        return st;
    }
    if (bin) *bin = b;
    else std::free(b);
    if (bin_len) *bin_len = bl;
    return CM_OK;
}

cm_status cm_gltf_write(const cm_gltf *doc, const cm_mesh *mesh, const cm_result *result, int binary, char **buf,
                        size_t *len, cm_error *err)
{
    cm_gltf_write_options o = {};
    o.binary = binary;
    return cm_gltf_write_ex(doc, mesh, result, &o, buf, len, nullptr, nullptr, err);
}

cm_status cm_gltf_write_atlas(const cm_gltf *doc, const cm_mesh *mesh, const cm_atlas *atlas,
                              const cm_gltf_write_options *opts, char **buf, size_t *len, uint8_t **bin,
                              size_t *bin_len, int32_t **vertex_origin, size_t *vertex_count, cm_error *err)
{
    cm_error_clear(err);
    if (buf) *buf = nullptr;
    if (len) *len = 0;
    if (bin) *bin = nullptr;
    if (bin_len) *bin_len = 0;
    if (vertex_origin) *vertex_origin = nullptr;
    if (vertex_count) *vertex_count = 0;
    if (opts && !opts->binary && opts->buffer_uri && (!bin || !bin_len || !opts->buffer_uri[0]))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "cm_gltf_write_atlas: buffer_uri needs bin and bin_len, and must not be empty");
    uint8_t *b = nullptr;
    size_t bl = 0;
    int32_t *vo = nullptr;
    size_t vn = 0;
    cm_status st;
    try {
        std::vector<int32_t> origin;
        st = write_atlas_impl(doc, mesh, atlas, opts, buf, len, &b, &bl, &origin, err);
        if (st == CM_OK && vertex_origin) {
            vo = static_cast<int32_t *>(std::malloc(origin.size() * sizeof(int32_t)));
            if (!vo) throw std::bad_alloc();
            std::memcpy(vo, origin.data(), origin.size() * sizeof(int32_t));
        }
        vn = origin.size();
    } catch (const std::bad_alloc &) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory writing the atlas glTF");
    } catch (const std::exception &e) {
        st = cm_fail(err, CM_ERR_INTERNAL, 0, -1, "glTF atlas writer: unexpected exception: %s", e.what());
    } catch (...) {
        st = cm_fail(err, CM_ERR_INTERNAL, 0, -1, "glTF atlas writer: unexpected exception");
    }
    if (st != CM_OK) {
        std::free(b);
        std::free(vo);
        if (buf && *buf) { std::free(*buf); *buf = nullptr; }
        if (len) *len = 0;
        return st;
    }
    if (bin) *bin = b;
    else std::free(b);
    if (bin_len) *bin_len = bl;
    if (vertex_origin) *vertex_origin = vo;
    if (vertex_count) *vertex_count = vn;
    return CM_OK;
}

int cm_gltf_is_binary(const cm_gltf *doc) { return doc && doc->binary ? 1 : 0; }

cm_status cm_gltf_check_texcoord(const cm_gltf *doc, int texcoord, cm_error *err)
{
    cm_error_clear(err);
    if (!doc) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_gltf_check_texcoord: doc is NULL");
    if (texcoord < 0) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "texcoord %d is negative", texcoord);
    for (const cm_gltf_part &part : doc->parts) {
        const tinygltf::Primitive &p = doc->model.meshes[(size_t)part.mesh].primitives[(size_t)part.primitive];
        int sets = 0;
        while (p.attributes.count("TEXCOORD_" + std::to_string(sets))) sets++;
        if (texcoord > sets)
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, part.primitive,
                           "texcoord %d: mesh %d primitive %d has %d TEXCOORD set%s, so TEXCOORD_%d would leave a "
                           "gap (glTF numbers the sets from 0 without gaps; at most %d here)", texcoord, part.mesh,
                           part.primitive, sets, sets == 1 ? "" : "s", texcoord, sets);
    }
    return CM_OK;
}

const cm_gltf_part *cm_gltf_parts(const cm_gltf *doc, size_t *n)
{
    if (n) *n = doc ? doc->parts.size() : 0;
    return doc && !doc->parts.empty() ? doc->parts.data() : nullptr;
}

void cm_gltf_scene_counts(const cm_gltf *doc, int32_t *untouched_primitives, int32_t *instanced_meshes)
{
    if (untouched_primitives) *untouched_primitives = doc ? doc->untouched_primitives : 0;
    if (instanced_meshes) *instanced_meshes = doc ? doc->instanced_meshes : 0;
}

void cm_gltf_free(cm_gltf *doc) { delete doc; }

}  // extern "C"
