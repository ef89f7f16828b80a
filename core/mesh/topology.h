/* topology.h - half-edge connectivity of an input mesh and the checks that
 * make it a valid disk (internal). Refusals name the count and the first
 * offending index: non-manifold edges or vertices, inconsistent orientation,
 * several components, several boundary loops, closed surfaces, genus > 0,
 * zero-area faces, non-finite coordinates, empty input. */
#ifndef CM_TOPOLOGY_H
#define CM_TOPOLOGY_H
#include "circlemap.h"

typedef struct cm_topology {
    int32_t nv, nf;
    int32_t *twin;            /* 3*nf; halfedge h = 3f+i from tri[h] to tri[next(h)]; -1 boundary */
    uint8_t *is_boundary;     /* nv */
    int32_t *face_count;      /* nv: triangles at each vertex (0 = unreferenced) */
    int32_t n_boundary;       /* vertices on the (single) boundary loop */
    int32_t *boundary_loop;   /* n_boundary vertices in the order of their boundary
                                 halfedges (interior on the left) */
    int32_t *boundary_he;     /* n_boundary: boundary halfedge from loop[i] to loop[i+1] */
    int32_t unreferenced;     /* vertices in no triangle */
    int32_t n_edges;
    int32_t euler;            /* V - E + F over referenced vertices */
    int32_t components, loops;
} cm_topology;

/* Build and validate. With require_disk, anything but one component with
 * one boundary loop and Euler characteristic 1 is refused; without, only
 * the local checks (manifold, orientation, degenerate faces) are made.
 * Caller frees *out with cm_topology_free. */
cm_status cm_topology_build(const cm_mesh *m, int require_disk,
                            cm_topology **out, cm_error *err);
void cm_topology_free(cm_topology *t); /* accepts NULL */
#endif
