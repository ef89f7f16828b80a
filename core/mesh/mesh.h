/* mesh.h - the cm_mesh struct (internal): positions and triangles as read,
 * plus what the OBJ writer needs to pass through (normals) and what the
 * statistics report (counts). Immutable after creation. */
#ifndef CM_MESH_H
#define CM_MESH_H
#include "circlemap.h"

struct cm_mesh {
    int32_t nv;              /* vertices (all of the file's v lines) */
    double *pos;             /* 3*nv, owned */
    int32_t nf;              /* triangles after fan triangulation */
    int32_t *tri;            /* 3*nf, 0-based, owned; refer to canonical vertices
                                (after welding, a welded vertex's index is replaced
                                by its representative's) */
    int32_t *tri_line;       /* nf source line of each triangle (OBJ), or NULL */
    int32_t nvn;             /* normals */
    double *normals;         /* 3*nvn, owned, or NULL */
    int32_t *tri_vn;         /* 3*nf normal index per corner (-1 none), or NULL */
    int64_t input_faces;     /* faces in the file */
    int64_t polygons_triangulated;
    int64_t welded_vertices; /* vertices whose index was replaced */
    int32_t *weld_rep;       /* nv representative per vertex, or NULL (no welding) */
};

/* Allocate an empty mesh (all zero). NULL on allocation failure. */
cm_mesh *cm_mesh_alloc(void);
#endif
