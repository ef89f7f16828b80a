/* boundary.h - boundary conditions (internal): the options' corners, centre
 * and kind resolved against the mesh into per-vertex rows of the angle QP
 * (paper section 2.3: natural, prescribed curvature; 2.3.1: the disk), the
 * choice of automatic rectangle corners, and the handling of ears.
 *
 * An ear is a boundary vertex with a single triangle. On a straight side
 * (curvature 0) its one angle would have to be pi. More generally an
 * interior edge between two boundary vertices (a bridge, bridges.h) that cuts
 * off a straight run of the boundary makes that region degenerate; the edge
 * opposite an ear is the shortest such bridge. So:
 *  - disk, rectangle (automatic or given corners): every such bridge is
 *    split at its midpoint, in the solver triangulation and in the output
 *    mesh (its two faces become four, conforming); automatic rectangle
 *    corners prefer ears, which then need no split;
 *  - polygon and curvature: an ear with curvature <= 0 is refused with an
 *    error naming it (the user chose the corners); longer bridges are split.
 */
#ifndef CM_BOUNDARY_H
#define CM_BOUNDARY_H
#include "circlemap.h"
#include "mesh.h"
#include "topology.h"

typedef struct cm_boundary_plan {
    cm_boundary_kind kind;
    int32_t nv;
    uint8_t *vrow_kind;      /* nv: CM_VROW_* for each input vertex */
    double *vrow_target;     /* nv: radians */
    uint8_t *keep_two;       /* nv: boundary vertices that must keep >= 2 triangles */
    int32_t *splits;         /* input halfedges (3f+i) of the edges split at their
                                midpoint in the solver and in the output, increasing */
    int32_t n_splits;
    int32_t n_ear_splits;    /* of them, edges opposite an ear (input face count 1) */
    double bridge_slack;     /* radians: the slack of cm_bridges_find used */
    int32_t removed_vertex;  /* disk: the vertex removed with its faces, else -1 */
    int32_t center_vertex;   /* disk: the vertex sent to the centre, or -1 */
    int32_t corners[4];      /* rectangle corners, -1 unused */
    double kappa_sum;        /* sum of prescribed curvatures (radians) */
} cm_boundary_plan;

/* Resolve the options against the mesh. Errors name the corner (by its
 * position in the list) and the vertex. Caller frees with
 * cm_boundary_plan_free. */
cm_status cm_boundary_plan_create(const cm_mesh *mesh, const cm_topology *topo,
                                  const cm_options *opts,
                                  cm_boundary_plan **out, cm_error *err);
void cm_boundary_plan_free(cm_boundary_plan *p); /* accepts NULL */

/* Nearest vertex to a point (boundary vertices only if boundary_only);
 * ties go to the lowest index; -1 if none. */
int32_t cm_nearest_vertex(const cm_mesh *mesh, const cm_topology *topo,
                          const double p[3], int boundary_only);
#endif
