/* gltf_json.h - the "gltf" member of a scene atlas's statistics document:
 * the primitives read, those left untouched, the meshes mapped once for
 * several instances and what the write did to tangents. Shared by the CLI
 * (--stats) and the daemon (stats.json and the status document). */
#ifndef CM_GLTF_JSON_H
#define CM_GLTF_JSON_H
#include <jansson.h>
#include "circlemap_gltf.h"

/* A new JSON object {"primitives": [{"mesh", "primitive", "triangles",
 * "vertices", "first_vertex", "first_triangle"}...], "untouched_primitives",
 * "instanced_meshes", "tangents_recomputed", "tangents_kept",
 * "tangent_vertices_inexact"} (caller owns the reference); rep is the write's
 * report (NULL: the tangent counts are 0). NULL on allocation failure. */
json_t *cm_gltf_scene_to_json(const cm_gltf *doc, const cm_gltf_write_report *rep);
#endif
