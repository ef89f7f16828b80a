/* circlemap_gltf.h - glTF 2.0 in and out: the C API over the one C++ file
 * (core/io/gltf.cc) that uses tinygltf. Public: the CLI and the daemon use it.
 *
 *   cm_gltf_read(buf, len, opts, &doc, &mesh, &err)  parse .glb/.gltf from memory,
 *        pick one triangle primitive, return it as a cm_mesh in world space;
 *        free with cm_gltf_free and cm_mesh_free
 *   cm_gltf_write(doc, mesh, result, binary, &buf, &len, &err)  the input
 *        document with TEXCOORD_0 added to the chosen primitive; free(buf)
 *   cm_gltf_write_ex(doc, mesh, result, &wopts, &buf, &len, &bin, &bin_len, &err)
 *        the same, optionally with the buffer returned apart (a .gltf with a
 *        .bin beside it) and image URIs re-based; free(buf), free(bin)
 *   cm_gltf_write_atlas(doc, mesh, atlas, &wopts, &buf, &len, &bin, &bin_len,
 *        &origin, &count, &err)  the document with a multi-chart atlas
 *        (circlemap_atlas.h): the chosen primitive split along the seams;
 *        free(buf), free(bin), free(origin)
 *
 * The cm_mesh's vertex i is element i of the primitive's POSITION accessor
 * (so corner and centre indices in a spec refer to it); its triangles come
 * from the indices (or the implicit order) for modes TRIANGLES, TRIANGLE_STRIP
 * and TRIANGLE_FAN. Positions are transformed to world space by the global
 * transform of the first node (scene order, depth first) that instances the
 * mesh, because a non-uniform scale changes angles (a mesh instanced by
 * several nodes is read through the first; a skinned node's transform is
 * ignored, as the glTF spec says). Vertices with bitwise-equal LOCAL
 * positions (-0 = +0) are welded unless keep_seams is set (glTF splits
 * vertices along normal and UV seams): mesh->weld_rep[v] is the lowest such
 * index and the triangles use it; nv stays the POSITION count.
 * Strip triangles with a repeated index (strip restarts) are dropped;
 * mesh->input_faces counts the primitive's triangles before that.
 *
 * Files are never read: buffers must be base64 data: URIs, the GLB BIN
 * chunk, or bytes the caller supplies for an external URI through
 * cm_gltf_options.resolve (the caller decides where they come from: the
 * CLI reads files beside the input, the daemon multipart parts). Images
 * are not decoded; their URIs (data: or external, never opened) and
 * bufferViews are written back unchanged, except that a GLB output moves
 * data: PNG/JPEG images into its BIN chunk and cm_gltf_write_ex can
 * prefix relative image URIs.
 */
#ifndef CM_GLTF_H
#define CM_GLTF_H
#include "circlemap.h"
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct cm_gltf cm_gltf; /* opaque parsed document */

/* One primitive read into the cm_mesh: its vertices are the mesh's
 * first_vertex .. first_vertex + vertices - 1 (its POSITION elements in
 * order), its triangles first_triangle .. first_triangle + triangles - 1.
 * With all_primitives the parts follow mesh and primitive order, each in
 * the world space of its mesh's first instancing node (a mesh instanced by
 * several nodes is read, and mapped, once: its instances share the UVs),
 * welded within the part only (so no chart crosses two primitives).
 * Primitives that are not triangles, and triangle primitives without
 * triangles, are not parts and are written back untouched. */
typedef struct cm_gltf_part {
    int mesh, primitive;
    int material;                       /* the primitive's material, -1 for none */
    int32_t first_vertex, vertices;
    int32_t first_triangle, triangles;
} cm_gltf_part;

/* Supplies the bytes of an external buffer: one whose uri is not a data:
 * URI (a .gltf exported "separate", with a .bin beside it; or a GLB
 * buffer other than the BIN chunk). Called once per such buffer, in buffer
 * order, during cm_gltf_read.
 *   user     cm_gltf_options.resolve_user, as given
 *   uri      the buffer's uri, percent-decoded (RFC 3986: "%20" is a space,
 *            '+' stays '+'), NUL-terminated. The reader has already refused
 *            (CM_ERR_UNSUPPORTED naming the URI, without calling this) a uri
 *            with a scheme ("file:", "http:", ...), an absolute path ('/'
 *            first, also "%2F..."), a NUL, or ".." segments that climb above
 *            the document's folder ("../x.bin", "a/../../x.bin"). What is
 *            passed is a relative path as written ("mesh.bin",
 *            "sub/mesh.bin", "./mesh.bin": dot segments are not removed),
 *            to look up relative to the document's location.
 *   data, len  OUT on success: the buffer's bytes; len must equal the
 *            buffer's byteLength (else CM_ERR_PARSE). The library copies
 *            them and never writes or frees them: they must stay valid
 *            until cm_gltf_read returns, and the caller frees them after.
 *   why, why_len  optional: on failure the resolver may write a
 *            NUL-terminated reason (at most why_len bytes, why_len >= 1),
 *            which ends the error message.
 * Returns 0 when supplied, nonzero when not: cm_gltf_read then fails with
 * CM_ERR_UNSUPPORTED, err->index the buffer, and the message
 * "buffer I: 'URI' cannot be read: WHY" (WHY "it was not supplied" when
 * the resolver left it empty). */
typedef int (*cm_gltf_resolve_fn)(void *user, const char *uri, const void **data, size_t *len, char *why,
                                  size_t why_len);

typedef struct cm_gltf_options {
    int keep_seams;       /* 0: weld equal positions (default); nonzero: keep apart */
    int all_primitives;   /* nonzero, without has_primitive: every triangle primitive of every
                             mesh in one cm_mesh (see cm_gltf_parts), for one atlas of the
                             whole document; a document with one triangle primitive reads as
                             without it */
    int has_primitive;    /* 0: the only triangle primitive (error listing them if several) */
    int mesh_index;       /* with has_primitive: glTF mesh index */
    int primitive_index;  /* with has_primitive: primitive index within that mesh */
    cm_gltf_resolve_fn resolve; /* NULL (default): every external buffer is refused
                                   (CM_ERR_UNSUPPORTED naming its URI); no file is
                                   ever opened by the library either way */
    void *resolve_user;   /* passed to resolve, never dereferenced by the library */
} cm_gltf_options;

/* Errors: CM_ERR_PARSE (malformed JSON/GLB, with a message from the parser;
 * a reference that is not an index of the array it points into, or a
 * count, offset, length or enum that is not a non-negative integer fitting
 * its field, with the JSON path: "meshes[0].primitives[0].indices:
 * 1099511627776 is not an index (0..1 of accessors)"; an external buffer
 * whose supplied length is not its byteLength, or whose URI has a '%' not
 * followed by two hex digits),
 * CM_ERR_UNSUPPORTED (a required extension that cannot be read, e.g.
 * KHR_draco_mesh_compression or EXT_meshopt_compression, named in the
 * message; an external buffer URI without a resolver, with a scheme, an
 * absolute path or a ".." leaving the document's folder, or that the
 * resolver did not supply; each names the URI), CM_ERR_BAD_OPTION (several
 * triangle primitives and none chosen: the message lists them as
 * "mesh M primitive P (N triangles)"; a chosen primitive that does not
 * exist or is not triangles), CM_ERR_INDEX_RANGE (an accessor, view or
 * index out of its buffer; every offset, stride and count is checked in
 * 64-bit arithmetic before use), CM_ERR_EMPTY. */
cm_status cm_gltf_read(const void *buf, size_t len, const cm_gltf_options *opts,
                       cm_gltf **doc, cm_mesh **mesh, cm_error *err);

/* The document with TEXCOORD_0 (float VEC2, v flipped as glTF wants: the
 * stored t = 1 - v is NOT applied; UVs are written as computed, normalized
 * into [0,1] if the result was) on the chosen primitive; everything else
 * kept: nodes and transforms, materials, other attributes, extras,
 * extensions (tinygltf 2.7.0 drops unknown top-level properties and
 * accessor extensions). An existing TEXCOORD_0 is replaced and the old one
 * moved to the next free TEXCOORD_n; the primitive's material (a copy of it
 * when other primitives share it) is remapped to read set n wherever it read
 * set 0, so the textures keep their coordinates. A welded duplicate gets its
 * representative's UV. If the result has extra vertices (edge splits), every
 * attribute of the primitive and of its morph targets is rewritten with the
 * new vertices appended (POSITION: the midpoint of the split edge, others:
 * the first parent's value) and the indices become uint32 TRIANGLES that
 * keep the glTF vertices (seams) of the input. A KHR_draco_mesh_compression
 * extension on the primitive is removed (its compressed copy lacks the UVs).
 * Errors: CM_ERR_BAD_OPTION (mesh or result not from this document),
 * CM_ERR_NONFINITE (a UV), CM_ERR_UNSUPPORTED (GLB over 4 GiB).
 * binary: 1 GLB, 0 .gltf JSON with data: URI buffers.
 * *buf is malloc'd (and NUL-terminated, not counted in *len); caller frees it. */
cm_status cm_gltf_write(const cm_gltf *doc, const cm_mesh *mesh, const cm_result *result,
                        int binary, char **buf, size_t *len, cm_error *err);

/* What a write did to tangents (cm_gltf_write_options.report). */
typedef struct cm_gltf_write_report {
    int32_t tangents_recomputed;      /* primitives whose TANGENT was recomputed by MikkTSpace
                                         from POSITION, NORMAL and the new UVs: their normal
                                         map samples the set the UVs were written to */
    int32_t tangents_kept;            /* primitives whose TANGENT was kept: their normal map
                                         samples another set (by default it moves with the old
                                         TEXCOORD_0), they have none, or no NORMAL */
    int64_t tangent_vertices_inexact; /* vertices whose corners would want different
                                         tangents (a mirrored UV seam inside one vertex): the
                                         first corner's is written */
} cm_gltf_write_report;

/* How cm_gltf_write_ex writes; all-zero is cm_gltf_write(..., binary 0, ...):
 * .gltf JSON with every buffer a base64 data: URI and image URIs as read. */
typedef struct cm_gltf_write_options {
    int binary;                   /* 0: .gltf JSON; nonzero: GLB (buffer 0 is the BIN chunk) */
    const char *buffer_uri;       /* .gltf only (ignored for GLB). NULL: buffers embedded as
                                     data: URIs. Otherwise all buffers are merged into buffer 0,
                                     whose uri is this string, written verbatim (the caller
                                     percent-encodes it, e.g. "my%20mesh.bin"; not empty), and
                                     whose bytes come back in *bin instead of in the JSON. (With
                                     EXT_meshopt_compression views, which name buffers, they are
                                     not merged: only buffer 0 goes to *bin, the others stay
                                     data: URIs.) */
    const char *image_uri_prefix; /* NULL or "": image URIs kept as read. Otherwise prepended to
                                     every relative image URI (not data:, no scheme, not starting
                                     with '/'), verbatim (percent-encoded by the caller, ending in
                                     '/'), so that an output written in another folder still
                                     refers to the input's textures: e.g. "../in/" for an input in
                                     in/ and an output in out/. Images are never read. */
    int texcoord;                 /* 0: the new UVs become TEXCOORD_0, an old TEXCOORD_0 moves to
                                     the first free set and the material is remapped to it (see
                                     cm_gltf_write); N > 0: they become TEXCOORD_N (replacing that
                                     set, or appended after the last: N at most the number of sets,
                                     else CM_ERR_BAD_OPTION naming the primitive), every other set
                                     and the material kept (a lightmap set) */
    cm_gltf_write_report *report; /* OUT, may be NULL: what happened to tangents */
} cm_gltf_write_options;

/* cm_gltf_write with options (opts NULL: all zero). *buf / *len as for
 * cm_gltf_write. bin, bin_len: OUT, needed when opts->buffer_uri is set
 * for a .gltf (else CM_ERR_BAD_OPTION): *bin is buffer 0's bytes, malloc'd,
 * *bin_len of them (the byteLength written for it); the caller writes them
 * where buffer_uri points and frees *bin. Without buffer_uri (or for GLB)
 * *bin is NULL and *bin_len 0, and bin, bin_len may be NULL. On failure
 * every output is NULL / 0. Errors as cm_gltf_write. */
cm_status cm_gltf_write_ex(const cm_gltf *doc, const cm_mesh *mesh, const cm_result *result,
                           const cm_gltf_write_options *opts, char **buf, size_t *len, uint8_t **bin,
                           size_t *bin_len, cm_error *err);

typedef struct cm_atlas cm_atlas; /* circlemap_atlas.h */

/* The document with a multi-chart atlas of the mesh (cm_atlas_build on the
 * mesh cm_gltf_read returned with doc) as TEXCOORD_0 of the chosen
 * primitive. A seam vertex needs one UV per chart side, so the primitive's
 * vertices are split: one vertex per distinct (glTF vertex, atlas UV
 * vertex) pair that a corner uses, where the glTF vertex is the corner's
 * POSITION element as the primitive indexes it (before welding: vertices
 * the input kept apart, e.g. along normal seams, stay apart), numbered in
 * order of first use as the triangles are written (cm_mesh triangle order,
 * corners 0, 1, 2, or 0, 2, 1 for a triangle cm_atlas_face_reversed marks,
 * so that every UV triangle is counter-clockwise). Vertices no triangle
 * uses are dropped. Every attribute of the primitive and of each morph
 * target (POSITION, NORMAL, TANGENT, COLOR_n, JOINTS_n, WEIGHTS_n,
 * TEXCOORD_n, custom _NAME) is copied to the new vertices with its
 * component type, type and normalized flag (sparse accessors applied,
 * written plain, with exact min/max); the indices become TRIANGLES
 * (a strip or fan is unrolled, its dropped degenerate triangles stay
 * dropped), uint16 below 65535 vertices, else uint32. TEXCOORD_0 is the
 * atlas's UV (float VEC2, as computed, in [0,1]^2) and an existing set moves
 * up with the material remapped, exactly as cm_gltf_write does; other
 * primitives, meshes and every other object are kept as cm_gltf_write keeps
 * them (the primitive's old accessors stay in the document if another
 * primitive uses them, and unreferenced otherwise).
 *   opts, buf, len, bin, bin_len  as cm_gltf_write_ex
 *   vertex_origin, vertex_count  OUT, optional (NULL: not returned): for
 *        each vertex of the written primitive, the glTF vertex (POSITION
 *        element of the input primitive) it copies; malloc'd, the caller
 *        frees it; NULL / 0 on failure
 * Errors: CM_ERR_BAD_OPTION (a NULL argument; mesh not from this document;
 * an atlas that is not this mesh's: counts differ, or a corner's UV vertex
 * belongs to another vertex; a one-chart atlas, cm_atlas_single(atlas) !=
 * NULL, whose result goes to cm_gltf_write_ex; buffer_uri without bin),
 * CM_ERR_NONFINITE (an atlas UV), CM_ERR_PARSE (an attribute whose count is
 * not POSITION's), CM_ERR_NOMEM, and the others of cm_gltf_write. */
cm_status cm_gltf_write_atlas(const cm_gltf *doc, const cm_mesh *mesh, const cm_atlas *atlas,
                              const cm_gltf_write_options *opts, char **buf, size_t *len, uint8_t **bin,
                              size_t *bin_len, int32_t **vertex_origin, size_t *vertex_count, cm_error *err);

/* Whether the input was GLB. */
int cm_gltf_is_binary(const cm_gltf *doc);

void cm_gltf_free(cm_gltf *doc); /* accepts NULL */

/* Whether cm_gltf_write_options.texcoord can be written on every primitive
 * read: CM_OK, or CM_ERR_BAD_OPTION naming the first primitive that has
 * fewer sets than texcoord (its TEXCOORD_<texcoord> would leave a gap). */
cm_status cm_gltf_check_texcoord(const cm_gltf *doc, int texcoord, cm_error *err);
/* The primitives read (one unless all_primitives found several); the
 * array belongs to doc. NULL and *n 0 for a NULL doc. */
const cm_gltf_part *cm_gltf_parts(const cm_gltf *doc, size_t *n);
/* Primitives that are not triangles or have none (written back untouched),
 * and meshes referenced by two or more nodes (mapped once). */
void cm_gltf_scene_counts(const cm_gltf *doc, int32_t *untouched_primitives, int32_t *instanced_meshes);

/* How a scene's primitives share atlas squares: all in one (the default),
 * one square per glTF mesh, or one per material (primitives without a
 * material share one). */
typedef enum cm_gltf_grouping {
    CM_GLTF_GROUP_SCENE = 0,
    CM_GLTF_GROUP_MESH = 1,
    CM_GLTF_GROUP_MATERIAL = 2
} cm_gltf_grouping;

/* The atlas group of every triangle of mesh (read from doc), for
 * cm_atlas_options.face_group: dense ids 0, 1, ... in the order the parts
 * first use a mesh or material. *out is malloc'd (the caller frees it) and
 * has cm_mesh_triangle_count(mesh) entries; NULL for CM_GLTF_GROUP_SCENE
 * (one group needs no array) or a NULL doc. CM_ERR_NOMEM, or
 * CM_ERR_INTERNAL when the parts do not cover the mesh's triangles. */
cm_status cm_gltf_face_groups(const cm_gltf *doc, const cm_mesh *mesh, cm_gltf_grouping grouping,
                              int32_t **out, cm_error *err);
#ifdef __cplusplus
}
#endif
#endif
