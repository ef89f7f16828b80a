/* gltf_json.c - the "gltf" member of a scene atlas's statistics (gltf_json.h). */
#include "gltf_json.h"

json_t *cm_gltf_scene_to_json(const cm_gltf *doc, const cm_gltf_write_report *rep)
{
    static const cm_gltf_write_report none = {0};
    if (!rep) rep = &none;
    size_t n = 0;
    const cm_gltf_part *parts = cm_gltf_parts(doc, &n);
    int32_t untouched = 0, instanced = 0;
    cm_gltf_scene_counts(doc, &untouched, &instanced);
    json_t *arr = json_array();
    for (size_t i = 0; arr && i < n; i++) {
        json_t *p = json_pack("{s:i,s:i,s:i,s:i,s:i,s:i}", "mesh", parts[i].mesh, "primitive", parts[i].primitive,
                              "triangles", parts[i].triangles, "vertices", parts[i].vertices, "first_vertex",
                              parts[i].first_vertex, "first_triangle", parts[i].first_triangle);
        if (!p || json_array_append_new(arr, p)) {
            json_decref(arr);
            arr = NULL;
        }
    }
    if (!arr) return NULL;
    return json_pack("{s:o,s:i,s:i,s:i,s:i,s:I}", "primitives", arr, "untouched_primitives", untouched,
                     "instanced_meshes", instanced, "tangents_recomputed", rep->tangents_recomputed,
                     "tangents_kept", rep->tangents_kept, "tangent_vertices_inexact",
                     (json_int_t)rep->tangent_vertices_inexact);
}
