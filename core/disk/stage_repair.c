/* stage_repair.c - the last changes cm_parameterize makes to its result's
 * UVs: the repair of faces that flip between the solved vertices
 * (repair.h), and for a disk or polygon map that stays crowded, the spread
 * of its boundary (spread.h).
 *
 * Both work on the output's faces and 3D positions. Prescribed shapes keep
 * their boundary through the repair; the spread redraws it, straight
 * between the corners or on the unit circle.
 */
#include "pipeline_stages.h"
#include "circlemap_error.h"
#include "repair.h"
#include "spread.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NOMEM() cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory")

cm_status cm_stage_repair(const cm_repair_in *in, cm_result *res, cm_error *err)
{
    cm_stats *st = &res->stats;
    /* Prescribed shapes keep their boundary vertices; natural may move them. */
    uint8_t *fixed = NULL;
    if (in->boundary != CM_BOUNDARY_NATURAL) {
        fixed = calloc((size_t)res->nv, 1);
        if (!fixed) return NOMEM();
        for (int32_t i = 0; i < res->n_boundary; i++) fixed[res->boundary_loop[i]] = 1;
        if (in->removed_vertex >= 0) fixed[in->removed_vertex] = 1;
    }
    cm_repair_report rep;
    memset(&rep, 0, sizeof rep);
    cm_status s = cm_repair_flips_progress(in->pos, res->nv, res->tri, res->nf, fixed, res->uv,
                                           in->progress, &rep, err);
    free(fixed);
    st->flipped_before_repair = rep.flipped_before;
    st->repaired_vertices = rep.moved_vertices;
    st->repair_budget_exhausted = rep.budget_exhausted;
    return s;
}

/* The crowding fallback (spread.h) for a disk or polygon map that still
 * has bad faces: the sides are straight between the corners (the vertices
 * whose prescribed turning is not 0), or the unit circle, held at the
 * removed vertex. */
cm_status cm_stage_spread(const cm_spread_in *in, cm_result *res, cm_error *err)
{
    cm_stats *st = &res->stats;
    const cm_boundary_plan *plan = in->plan;
    int disk = in->disk;
    uint8_t *corner = calloc((size_t)res->nv + 1, 1);
    double *turning = disk ? NULL : calloc((size_t)res->nv + 1, sizeof *turning);
    if (!corner || (!disk && !turning)) {
        free(corner);
        return NOMEM();
    }
    for (int32_t i = 0; i < res->n_boundary; i++) {
        int32_t v = res->boundary_loop[i];
        corner[v] = disk ? v == plan->removed_vertex : fabs(plan->vrow_target[v] - M_PI) > 1e-12;
        if (turning) turning[v] = M_PI - plan->vrow_target[v];
    }
    if (disk && plan->removed_vertex < 0 && res->n_boundary > 0) corner[res->boundary_loop[0]] = 1;
    cm_spread_report rep;
    cm_status s = cm_spread_boundary(in->pos, res->nv, res->tri, res->nf, res->boundary_loop,
                                     res->n_boundary, corner, turning, disk, 0.0, 0.0, res->uv, &rep, err);
    free(corner);
    free(turning);
    st->spread_corners_redrawn = rep.corners_redrawn;
    st->spread_bad_before = rep.bad_before;
    st->spread_lambda = rep.lambda;
    st->spread_positive_weights = rep.positive_weights;
    st->spread_boundary_weight = rep.boundary_weight;
    if (s == CM_OK && rep.lambda > 0) cm_result_copy_welded(in->mesh, res->uv);
    return s;
}
