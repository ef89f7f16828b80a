/* tangents.h - MikkTSpace tangents of a triangle primitive, for glTF's
 * TANGENT attribute (internal to the core; the glTF writer calls it).
 *
 * glTF 2.0 says that when a primitive has no TANGENT, clients SHOULD compute
 * MikkTSpace tangents from its positions, normals and texture coordinates,
 * and normal maps are baked against that tangent frame. circlemap writes new
 * UVs, so a primitive whose TANGENT came from the old UVs must get tangents
 * recomputed from the new ones, the way every baker and engine does it: this
 * is Mikkelsen's algorithm ("Simulation of Wrinkled Surfaces Revisited",
 * 2008) with the reference implementation's rules (mikktspace.c,
 * genTangSpaceDefault: angular threshold 180 degrees), written here from its
 * description. tangents.c's header paragraph lists the rules.
 *
 * Entry points (arrays are the caller's; nothing is kept):
 *   cm_tangents_mikktspace_corners(...)  one tangent per corner (exact)
 *   cm_tangents_mikktspace(...)          one per vertex, and how many
 *                                        vertices that is not exact for
 *   cm_tangents_split(...)               duplicate those vertices so that
 *                                        per-vertex tangents are exact
 *
 * Inputs shared by the three (a glTF primitive, mode TRIANGLES):
 *   pos  3 floats per vertex, nrm 3 per vertex (unit, as glTF requires; used
 *        as given, like the reference), uv 2 per vertex (TEXCOORD_n as
 *        stored), n_vertices of each.
 *   indices  n_indices entries (3 per triangle), each < n_vertices; NULL for
 *        a non-indexed primitive: corner c is vertex c (n_indices <=
 *        n_vertices).
 *   sign  how w is expressed, see cm_tangent_sign.
 * Corners are welded as the reference welds them (equal position, normal
 * and uv, compared as floats), so two vertices with identical attributes
 * act as one, and results do not depend on how the primitive was indexed.
 *
 * Errors: CM_ERR_BAD_OPTION (negative counts, n_indices not a multiple of 3,
 * NULL arrays, more corners than vertices without indices), CM_ERR_INDEX_RANGE
 * (err->index = the first offending position in indices), CM_ERR_NONFINITE
 * (err->index = the first vertex with a NaN or infinite position, normal or
 * uv), CM_ERR_UNSUPPORTED (n_indices > 2^31 - 3), CM_ERR_NOMEM. Outputs are
 * left unspecified on failure. Zero triangles is not an error.
 */
#ifndef CM_TANGENTS_H
#define CM_TANGENTS_H
#include "circlemap.h"
#include <stdint.h>

typedef enum cm_tangent_sign {
    /* w exactly as the reference computes it from uv as given: +1 where the
     * UV triangle is counter-clockwise (bitangent = w cross(n, t) points
     * along +v), -1 where it is mirrored. */
    CM_TANGENT_SIGN_MIKK = 0,
    /* uv are glTF TEXCOORD_n (origin at the image's top left, v down):
     * w is the reference's negated, the sign glTF's TANGENT wants so that
     * w cross(n, t) points up the image, the normal map's +Y (what
     * glTF-Transform stores from the same reference). xyz are unchanged:
     * flipping v flips every triangle's orientation and nothing else. */
    CM_TANGENT_SIGN_GLTF = 1
} cm_tangent_sign;

typedef struct cm_tangent_stats {
    int64_t n_triangles;      /* n_indices / 3 */
    int64_t n_degenerate;     /* triangles with two corners at one position (the
                                 reference's rule): their corners copy the tangent
                                 of the same welded vertex in a good triangle */
    int64_t n_default;        /* corners no tangent space reached (all their
                                 triangles degenerate or of zero UV area):
                                 (1, 0, 0) with the reference's w = -1 (MIKK) */
    int64_t n_repaired;       /* corners where the reference's tangent is the zero
                                 vector (every contributing projected tangent
                                 parallel to the normal, or zero angles), or
                                 Inf/NaN (coordinates whose squares under- or
                                 overflow float): replaced by a unit vector
                                 perpendicular to the normal so that TANGENT
                                 stays finite and unit length */
    int64_t n_groups;         /* tangent spaces computed (vertex fans of one
                                 orientation) */
    int32_t n_split_vertices; /* vertices whose corners got different tangents
                                 (cm_tangents_mikktspace, cm_tangents_split) */
    int32_t first_split_vertex; /* lowest such vertex, -1 if none */
} cm_tangent_stats;

/* One tangent per corner: corner_tangents[4*c .. 4*c+3] = xyz (unit) and w
 * (+1 or -1) of corner c (c < n_indices). This is the reference's output.
 * stats may be NULL (n_split_vertices is counted here too). */
cm_status cm_tangents_mikktspace_corners(const float *pos, const float *nrm,
                                         const float *uv, int32_t n_vertices,
                                         const uint32_t *indices, int64_t n_indices,
                                         cm_tangent_sign sign,
                                         float *corner_tangents,
                                         cm_tangent_stats *stats, cm_error *err);

/* One tangent per vertex: tangent_out[4*v .. 4*v+3] (n_vertices of them,
 * caller-allocated). A vertex takes the tangent of its first corner (lowest
 * position in indices); stats->n_split_vertices says for how many vertices
 * another corner got a different one (0: the result is exactly the
 * reference's; otherwise call cm_tangents_split, or accept the difference).
 * A vertex no triangle uses gets (1, 0, 0, 1). stats may be NULL. */
cm_status cm_tangents_mikktspace(const float *pos, const float *nrm, const float *uv,
                                 int32_t n_vertices, const uint32_t *indices,
                                 int64_t n_indices, cm_tangent_sign sign,
                                 float *tangent_out, cm_tangent_stats *stats,
                                 cm_error *err);

/* Exact per-vertex tangents by splitting: vertices whose corners got
 * different tangents are duplicated, once per extra distinct tangent.
 * On success:
 *   *vertex_source  malloc'd, *n_out entries: the input vertex each output
 *                   vertex copies (the first n_vertices are 0 .. n_vertices-1,
 *                   the duplicates follow); the caller copies every other
 *                   attribute from it and frees the array
 *   *tangents_out   malloc'd, 4 * *n_out floats; the caller frees it
 *   indices_out     caller-allocated, n_indices entries: indices into the
 *                   output vertices (for NULL indices: the primitive gains
 *                   an index buffer; indices_out[c] = c unless c was split)
 *   *n_out          n_vertices + the duplicates (at least one per split
 *                   vertex)
 * On failure the three pointers are NULL and *n_out is 0. Fails with
 * CM_ERR_UNSUPPORTED when the output would pass 2^31 - 1 vertices. */
cm_status cm_tangents_split(const float *pos, const float *nrm, const float *uv,
                            int32_t n_vertices, const uint32_t *indices,
                            int64_t n_indices, cm_tangent_sign sign,
                            int32_t **vertex_source, float **tangents_out,
                            uint32_t *indices_out, int32_t *n_out,
                            cm_tangent_stats *stats, cm_error *err);
#endif
