/* region.h - a part of the input mesh on its way to becoming a chart: a
 * small standalone mesh (positions, triangles) that remembers which input
 * vertex and face each of its own comes from (internal to core/atlas).
 *
 *   cm_regions_from_mesh(pos, nv, tri, nf, &regs, &n, &pieces, err)
 *        the manifold pieces of any triangle soup as regions; free each
 *        with cm_region_free, the array with free, *pieces with cm_pieces_free
 *   cm_region_subsets(r, side, &regs, &n, err)  the faces of r with side 0,
 *        then those with side 1, each split into manifold pieces again
 *   cm_region_bisect(r, side, err)   a side (0/1) per face: two halves of
 *        about equal 3D area along a short cut
 *   cm_region_topology(r, &loops, &euler)  boundary loops, V - E + F
 */
#ifndef CM_REGION_H
#define CM_REGION_H
#include "circlemap.h"
#include "pieces.h"
#include <stdint.h>

typedef struct cm_region {
    int32_t nv, nf;
    double *pos;      /* 3*nv, owned */
    int32_t *tri;     /* 3*nf, owned: manifold, consistently oriented */
    int32_t *vsrc;    /* nv, owned: the input vertex of each vertex */
    int32_t *fsrc;    /* nf, owned: the input face of each face */
    int32_t piece;    /* the input piece it belongs to */
    int32_t splits;   /* halvings between the piece and it */
    int32_t generators, holes_joined; /* cut graph applied to it (0, 0: none) */
    int32_t slits;    /* cuts from its boundary to a vertex (cones.h) */
    int kappa_projected; /* its chart's map was re-solved with projected curvatures */
    int strict;       /* judged by the atlas's QC mean bound itself, not the
                         looser per-chart one (atlas.c) */
} cm_region;

/* A region of nv vertices and nf faces with its arrays allocated and not
 * filled (piece, splits, ... zero), or NULL when memory runs out. Free
 * with cm_region_free. */
cm_region *cm_region_create(int32_t nv, int32_t nf);
void cm_region_free(cm_region *r); /* accepts NULL */

/* The pieces (pieces.h) of an input mesh as regions, in piece order; the
 * pieces themselves are returned too (for their statistics) and must be
 * freed by the caller with cm_pieces_free. */
cm_status cm_regions_from_mesh(const double *pos, int32_t nv, const int32_t *tri, int32_t nf,
                               cm_region ***out, int32_t *n_out, cm_pieces **pieces_out,
                               cm_error *err);

/* Faces of r whose side[f] == 0 and then those with side[f] == 1, each set
 * split into its manifold, edge-connected pieces (a half may touch itself at
 * a vertex or fall apart). splits = r->splits + 1. Caller frees each region
 * and the array. */
cm_status cm_region_subsets(const cm_region *r, const uint8_t *side,
                            cm_region ***out, int32_t *n_out, cm_error *err);

/* Halve r (nf >= 2): the faces nearer (geodesically, over the dual graph of
 * face centroids) to one end of the region's longest extent than the
 * difference that splits the 3D area in two go to side 0, the others to
 * side 1; both sides are non-empty. side has nf entries. */
cm_status cm_region_bisect(const cm_region *r, uint8_t *side, cm_error *err);

/* Boundary loops and Euler characteristic (V - E + F over referenced
 * vertices) of a manifold region; a disk has 1 and 1. */
void cm_region_topology(const cm_region *r, int32_t *loops, int32_t *euler);

/* Total 3D area of the region's faces. */
double cm_region_area(const cm_region *r);
#endif
