/* gltf.h - glTF 2.0 in and out (internal to the project, C API over the
 * one C++ file gltf.cc that uses tinygltf).
 *
 *   cm_gltf_read(buf, len, opts, &doc, &mesh, &err)  parse .glb/.gltf from memory,
 *        pick one triangle primitive, return it as a cm_mesh in world space;
 *        free with cm_gltf_free and cm_mesh_free
 *   cm_gltf_write(doc, mesh, result, binary, &buf, &len, &err)  the input
 *        document with TEXCOORD_0 added to the chosen primitive; free(buf)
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
 * Files are never read: buffers must be base64 data: URIs or the GLB BIN
 * chunk. Images are not decoded; their URIs (data: or external, never
 * opened) and bufferViews are written back unchanged, except that a GLB
 * output moves data: PNG/JPEG images into its BIN chunk.
 */
#ifndef CM_GLTF_H
#define CM_GLTF_H
#include "circlemap.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct cm_gltf cm_gltf; /* opaque parsed document */

typedef struct cm_gltf_options {
    int keep_seams;       /* 0: weld equal positions (default); nonzero: keep apart */
    int has_primitive;    /* 0: the only triangle primitive (error listing them if several) */
    int mesh_index;       /* with has_primitive: glTF mesh index */
    int primitive_index;  /* with has_primitive: primitive index within that mesh */
} cm_gltf_options;

/* Errors: CM_ERR_PARSE (malformed JSON/GLB, with a message from the parser;
 * a reference that is not an index of the array it points into, or a
 * count, offset, length or enum that is not a non-negative integer fitting
 * its field, with the JSON path: "meshes[0].primitives[0].indices:
 * 1099511627776 is not an index (0..1 of accessors)"),
 * CM_ERR_UNSUPPORTED (a required extension that cannot be read, e.g.
 * KHR_draco_mesh_compression or EXT_meshopt_compression, named in the
 * message; external or non-data: URIs), CM_ERR_BAD_OPTION (several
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

/* Whether the input was GLB. */
int cm_gltf_is_binary(const cm_gltf *doc);

void cm_gltf_free(cm_gltf *doc); /* accepts NULL */

#ifdef __cplusplus
}
#endif
#endif
