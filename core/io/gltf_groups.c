/* gltf_groups.c - which atlas square each triangle of a glTF scene goes to
 * (--group mesh|material in the CLI, "gltf": {"group": ...} in a job's
 * spec). The reader lays the scene's triangle primitives one after the
 * other in one cm_mesh (cm_gltf_parts says where each starts); grouping
 * gives every triangle of a part the id of its glTF mesh or material. */
#include <stdlib.h>

#include "circlemap_gltf.h"
#include "circlemap_error.h"

cm_status cm_gltf_face_groups(const cm_gltf *doc, const cm_mesh *mesh, cm_gltf_grouping grouping,
                              int32_t **out, cm_error *err)
{
    *out = NULL;
    if (!doc || grouping == CM_GLTF_GROUP_SCENE) return CM_OK;
    size_t np = 0;
    const cm_gltf_part *parts = cm_gltf_parts(doc, &np);
    const size_t nf = cm_mesh_triangle_count(mesh);
    int32_t *group = malloc((nf + 1) * sizeof *group);
    int *keys = malloc((np + 1) * sizeof *keys); /* keys[id]: the mesh or material of group id */
    if (!group || !keys) {
        free(group);
        free(keys);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory grouping %zu triangles", nf);
    }
    size_t covered = 0;
    int32_t nkeys = 0;
    for (size_t i = 0; i < np; i++) {
        const int key = grouping == CM_GLTF_GROUP_MESH ? parts[i].mesh : parts[i].material;
        int32_t id = 0;
        while (id < nkeys && keys[id] != key) id++;
        if (id == nkeys) keys[nkeys++] = key;
        const int64_t first = parts[i].first_triangle, count = parts[i].triangles;
        if (first < 0 || count < 0 || (size_t)(first + count) > nf) {
            free(group);
            free(keys);
            return cm_fail(err, CM_ERR_INTERNAL, 0, (int64_t)i,
                           "glTF part %zu (mesh %d primitive %d) has triangles %lld..%lld of %zu", i,
                           parts[i].mesh, parts[i].primitive, (long long)first, (long long)(first + count), nf);
        }
        for (int64_t f = 0; f < count; f++) group[first + f] = id;
        covered += (size_t)count;
    }
    free(keys);
    if (covered != nf) {
        free(group);
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "the glTF parts cover %zu of the mesh's %zu triangles",
                       covered, nf);
    }
    *out = group;
    return CM_OK;
}
