/* mesh.c - the input mesh: creation from caller arrays, freeing, accessors.
 *
 * A cm_mesh is the triangle soup the pipeline starts from (paper section 2:
 * "a triangle mesh with the topology of a disk"); whether it really is a
 * disk is decided later by topology.c. Here we only make sure that what we
 * keep is well-formed data: every index names an existing vertex and every
 * coordinate is finite, so later stages may index and compute without
 * checking again. The OBJ reader (obj.c) fills the struct itself and makes
 * the same checks while it parses, with line numbers.
 */
#include "mesh.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

cm_mesh *cm_mesh_alloc(void)
{
    return calloc(1, sizeof(cm_mesh));
}

void cm_mesh_free(cm_mesh *m)
{
    if (!m) return;
    free(m->pos);
    free(m->tri);
    free(m->tri_line);
    free(m->normals);
    free(m->tri_vn);
    free(m->weld_rep);
    free(m);
}

/* Copies positions and triangles after checking them. On failure *out is
 * NULL, nothing is allocated and err names the first offending vertex or
 * triangle and how many there are. */
cm_status cm_mesh_create(const double *positions, size_t nv,
                         const int32_t *triangles, size_t nf,
                         cm_mesh **out, cm_error *err)
{
    cm_error_clear(err);
    if (!out) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_mesh_create: out is NULL");
    *out = NULL;
    if (nv == 0) return cm_fail(err, CM_ERR_EMPTY, 0, -1, "mesh has no vertices");
    if (nf == 0) return cm_fail(err, CM_ERR_EMPTY, 0, -1, "mesh has no triangles");
    if (!positions || !triangles)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_mesh_create: %s is NULL",
                       positions ? "triangles" : "positions");
    /* Halfedges are numbered 3f+i in int32 everywhere downstream. */
    if (nv > INT32_MAX || nf > INT32_MAX / 3)
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1,
                       "mesh too large: %zu vertices, %zu triangles (limits %d and %d)",
                       nv, nf, INT32_MAX, INT32_MAX / 3);

    size_t bad = 0, first = 0;
    for (size_t v = 0; v < nv; v++) {
        const double *p = positions + 3 * v;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2])) {
            if (bad++ == 0) first = v;
        }
    }
    if (bad) {
        const double *p = positions + 3 * first;
        return cm_fail(err, CM_ERR_NONFINITE, 0, (int64_t)first,
                       "%zu vertices with a non-finite coordinate; first: vertex %zu = (%g, %g, %g)",
                       bad, first, p[0], p[1], p[2]);
    }

    size_t first_corner = 0;
    for (size_t f = 0; f < nf; f++) {
        int is_bad = 0;
        for (int i = 0; i < 3; i++) {
            int32_t v = triangles[3 * f + (size_t)i];
            if (v < 0 || (size_t)v >= nv) {
                if (!is_bad && bad == 0) first_corner = 3 * f + (size_t)i;
                is_bad = 1;
            }
        }
        if (is_bad && bad++ == 0) first = f;
    }
    if (bad)
        return cm_fail(err, CM_ERR_INDEX_RANGE, 0, (int64_t)first,
                       "%zu triangles with a vertex index out of range [0, %zu); first: "
                       "triangle %zu has vertex index %d (corner %zu)",
                       bad, nv, first, (int)triangles[first_corner], first_corner % 3);

    cm_mesh *m = cm_mesh_alloc();
    if (!m) goto nomem;
    m->nv = (int32_t)nv;
    m->nf = (int32_t)nf;
    m->input_faces = (int64_t)nf;
    m->pos = malloc(3 * nv * sizeof *m->pos);
    m->tri = malloc(3 * nf * sizeof *m->tri);
    if (!m->pos || !m->tri) goto nomem;
    memcpy(m->pos, positions, 3 * nv * sizeof *m->pos);
    memcpy(m->tri, triangles, 3 * nf * sizeof *m->tri);
    *out = m;
    return CM_OK;
nomem:
    cm_mesh_free(m);
    return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory copying a mesh of %zu vertices, %zu triangles",
                   nv, nf);
}

size_t cm_mesh_vertex_count(const cm_mesh *m) { return m ? (size_t)m->nv : 0; }
size_t cm_mesh_triangle_count(const cm_mesh *m) { return m ? (size_t)m->nf : 0; }
const double *cm_mesh_positions(const cm_mesh *m) { return m ? m->pos : NULL; }
const int32_t *cm_mesh_triangles(const cm_mesh *m) { return m ? m->tri : NULL; }
