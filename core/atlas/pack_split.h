/* pack_split.h - halving charts whose outlines waste the square, before
 * packing (internal to core/atlas).
 *
 * A chart's share of the square is bounded by its outline: one long or
 * ring-shaped chart leaves most of the square empty however it is placed.
 * Cutting such a chart in two costs seam length but lets the halves fill
 * the square better. A half keeps its part of the chart's map as it is (the
 * restriction of a map that met the bounds, so every face's distortion is
 * unchanged and no new overlap can appear), which makes a trial cheap: no
 * solve, one packing. The chart whose minimum-area box wastes the most area
 * (a long strip's square counts a little too) is halved
 * (cm_region_bisect), the halves are kept when each meets what its parent
 * met (the QC p99 and area bounds, a QC mean within the bound or the
 * parent's own: a half's statistics differ from the whole's), the packing
 * gains at least PACK_SPLIT_MIN_GAIN and the seam ratio stays within the
 * bound, and the loop goes on while the efficiency is below the target.
 *
 *   cm_pack_split(mesh, &charts, &n, &cap, &o, &rep, &err)
 */
#ifndef CM_PACK_SPLIT_H
#define CM_PACK_SPLIT_H
#include "chart_map.h"
#include "circlemap.h"
#include "pack.h"
#include "region.h"

/* A chart: its region and map, both owned by whoever holds the array. */
typedef struct cm_chart_pair {
    cm_region *r;
    cm_chart_map *m;
} cm_chart_pair;

#define PACK_SPLIT_MIN_GAIN 0.01 /* efficiency a split must add to be kept */
#define PACK_SPLIT_MIN_FACES 16  /* smaller charts are not halved */

typedef struct cm_pack_split_options {
    cm_pack_options pack;         /* how the atlas will be packed */
    double target_efficiency;     /* stop once the packing reaches it (e.g. 0.65) */
    double max_seam_ratio;        /* a split may not take the seam ratio above this */
    int max_splits;               /* trials at most */
    cm_chart_bounds bounds;       /* the bounds each half must meet (see above) */
} cm_pack_split_options;

typedef struct cm_pack_split_report {
    int32_t trials, kept;         /* halvings tried, and kept */
    double efficiency_before, efficiency_after;
    double seam_ratio_before, seam_ratio_after;
} cm_pack_split_report;

/* Halve charts of (*charts)[0 .. *n - 1] (the mesh's charts, *cap entries
 * allocated; the array may be reallocated) while the packing is below the
 * target. Charts replaced are freed; the halves are appended in place of
 * the chart (order stays deterministic). rep may be NULL. Errors:
 * CM_ERR_NOMEM, and whatever packing returns (the charts are then as they
 * were before the failing trial). */
cm_status cm_pack_split(const cm_mesh *mesh, cm_chart_pair **charts, int32_t *n, int32_t *cap,
                        const cm_pack_split_options *o, cm_pack_split_report *rep, cm_error *err);
#endif
