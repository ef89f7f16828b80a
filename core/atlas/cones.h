/* cones.h - where a chart's cut should reach (internal to core/atlas).
 *
 * A natural-boundary map leaves every boundary vertex's angle sum free, so a
 * cut through a vertex frees its curvature exactly as a cone singularity
 * with a free angle would: the chart loop cuts a slit from the chart's
 * boundary to the vertex that spoils the map most, re-maps, and repeats
 * (circlemap_atlas.h). These pick the vertices.
 *
 *   cm_cones_initial(r, t)   two vertices to open a closed genus-0 region:
 *        the one of largest angle defect and the one farthest from it
 *   cm_cones_next(r, target, rloc, map, failure)  the vertex of r whose
 *        neighbourhood spoils the map of target (r cut open: target vertex
 *        v is r's vertex rloc[v], faces in r's order) most, or -1
 */
#ifndef CM_CONES_H
#define CM_CONES_H
#include "chart_map.h"
#include "region.h"

cm_status cm_cones_initial(const cm_region *r, int32_t t[2], cm_error *err);

/* The r-vertex, not on r's boundary nor on target's cut, with the largest
 * score: for an area failure the area-weighted compression (log2 area
 * ratio below -1) of its faces, otherwise the area-weighted QC excess of
 * its faces. -1 when no vertex scores (or on allocation failure: then
 * err is set and *status CM_ERR_NOMEM). */
int32_t cm_cones_next(const cm_region *r, const cm_region *target, const int32_t *rloc,
                      const cm_chart_map *map, const int32_t *terminals, int32_t nt,
                      int32_t *out, int32_t max_out, cm_status *status, cm_error *err);
#endif
