/* bridges.h - edges that a straight-sided boundary makes degenerate, and
 * their midpoint splits (internal).
 *
 * With a prescribed boundary (disk, rectangle, polygon, curvature) a run of
 * boundary vertices with turning <= 0 must be laid out straight (or reflex).
 * An interior edge (a, b) whose two endpoints are both on the boundary -- a
 * "bridge"; the edge opposite an ear is the shortest one -- cuts the disk in
 * two. If the boundary path from a to b on one side turns by a total
 * kappa <= 0 with no free vertex on it, the region between that path and the
 * edge has its whole outline on one line: the angle sums force
 * alpha_a + alpha_b = sum kappa <= 0 inside it (Euler's formula on the
 * region), so the angle QP is infeasible and an input face drawn there
 * collapses. Splitting the edge at its midpoint gives the region a vertex
 * off the line and makes it a proper polygon. A second, rarer case: an
 * interior edge whose two opposite corners are both ears with prescribed
 * angles summing to at least pi (a square of two triangles mapped to a
 * rectangle) needs theta <= 0 on that edge; its split fixes that too.
 */
#ifndef CM_BRIDGES_H
#define CM_BRIDGES_H
#include "tri.h"

/* The edges of a triangulation that must be split, one halfedge per edge
 * (the smaller of h and twin[h]), in increasing order.
 *   tri, twin    3*nf halfedge arrays (tri.h conventions; twin -1 on the boundary)
 *   vrow_kind    nv: CM_VROW_* of each vertex (angles.h); a boundary vertex
 *                with CM_VROW_AT_MOST is free (it may turn as it needs)
 *   vrow_target  nv: angle sum of EQUAL rows; kappa = pi - target
 *   removed      a vertex whose faces are ignored (the disk's), or -1
 *   slack        radians: a side with no free vertex needs sum kappa > slack,
 *                and two prescribed ear angles across an edge must sum to
 *                less than pi - slack
 * *out is malloc'd (caller frees; NULL when *n_out is 0). Errors:
 * CM_ERR_NOMEM, CM_ERR_INTERNAL when the faces left do not have a single
 * boundary loop. */
cm_status cm_bridges_find(const int32_t *tri, const int32_t *twin, int32_t nf, int32_t nv,
                          const uint8_t *vrow_kind, const double *vrow_target,
                          int32_t removed, double slack,
                          int32_t **out, int32_t *n_out, cm_error *err);

/* Split the edges of halfedges he[0..n-1] of t at their midpoints, in order
 * (cm_intrinsic_split_edge: the new vertex of he[k] is the k-th vertex
 * appended to t). he[] is working storage: an entry is updated when a split
 * rewrites the face that holds it (its contents on return are unspecified).
 * Each face holding an edge must not share a second edge with its
 * neighbour across it (true of the input and of stage 0). src, when not NULL, has room for t->nf + 2 n entries and
 * holds the source of each face (any int32 label): a new face gets the label
 * of the face it was cut from. */
cm_status cm_bridges_split(cm_tri *t, int32_t *he, int32_t n, int32_t *src, cm_error *err);
#endif
