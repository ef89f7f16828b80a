/* pack.h - placing flattened charts in the unit square at one texel density
 * (internal).
 *
 * The atlas cuts a model into disk charts and flattens each one conformally,
 * in its own scale. This packer brings them to one density (every chart's UV
 * area equal to its 3D area), turns each to the smallest-area bounding
 * rectangle of its convex hull (rotating calipers; rotations only, never a
 * mirror), and places the rectangles, grown by the padding, with a shelf
 * packer in [0,1]^2 at the largest global scale that fits (or at a given
 * texel density). It is simple and correct rather than tight: a box gap is
 * never below the padding, and the same input gives the same bytes.
 *
 * Reference block:
 *   cm_pack_charts(charts, n, opts, out, &rep, &err)  one transform per chart
 *                                                   into the caller's out[n]
 *   cm_pack_apply(&out[i], uv, n_uv, out_uv)        the chart's final UVs
 * Nothing is allocated for the caller; inputs are never retained.
 */
#ifndef CM_PACK_H
#define CM_PACK_H
#include "circlemap.h"
#include <stdint.h>

/* One chart, as flattened. */
typedef struct cm_pack_chart {
    const double *uv;    /* 2 * n_uv: the chart's vertices in its own flattening */
    int32_t n_uv;        /* >= 1; a single point (or all points equal) is a valid chart */
    const int32_t *tri;  /* 3 * n_tri indices into uv; only used for the UV area, the sum
                            of |signed area| of the triangles (folds do not cancel) */
    int32_t n_tri;       /* >= 0 */
    double area3d;       /* >= 0: the chart's surface area in 3D */
} cm_pack_chart;

/* All zero: 1024 texels, 2 texels of padding, rotations, the largest density
 * that fits. */
typedef struct cm_pack_options {
    int resolution;       /* texels per side of the square; 0: 1024 */
    double padding;       /* texels from a chart's box to any other box and to the border
                             (> 0; 0: 2); 2 * padding must be below the resolution */
    int no_rotation;      /* 0: turn each chart to the minimum-area rectangle of its convex
                             hull, all stood taller than wide or all laid wider than tall,
                             whichever gives the larger scale; nonzero: keep orientations */
    double texel_density; /* texels per 3D unit; 0: the largest that fits the square */
} cm_pack_options;

/* uv' = scale * [c -s; s c] * uv + (tx, ty); c^2 + s^2 = 1 up to rounding, so
 * the determinant is scale^2 > 0: never a mirror. */
typedef struct cm_pack_transform {
    double c, s, scale, tx, ty;
} cm_pack_transform;

/* Measured on the transformed charts, not taken from the plan. */
typedef struct cm_pack_report {
    double texels_per_unit;   /* texels per 3D unit, the same for every scaled chart */
    double efficiency;        /* sum of the charts' final UV areas (the square's area is 1) */
    double min_gap_texels;    /* smallest gap between two charts' bounding boxes, the larger of
                                 the x and the y separation; INFINITY with a single chart */
    double min_border_texels; /* smallest distance from a box to the square's border */
    int32_t charts;           /* n */
    int32_t unscaled_charts;  /* charts whose UV or 3D area is zero: their density scale is 1
                                 (their UV area cannot be made equal to their 3D area) */
    int32_t first_unscaled;   /* the first of them, or -1 */
    int32_t standing;         /* 1: boxes stood taller than wide, 0: laid wider than tall,
                                 -1: no_rotation */
    int32_t search_steps;     /* feasibility tests of the scale search, all orientations */
} cm_pack_report;

/* Place the n charts. On success out[0..n-1] (caller-allocated) holds the
 * transforms and rep (may be NULL) the measurements; on failure out and rep
 * are untouched. Errors: CM_ERR_EMPTY (n < 1, a chart without points),
 * CM_ERR_INDEX_RANGE (a triangle index; err->index is the chart),
 * CM_ERR_NONFINITE (a UV coordinate or an area), CM_ERR_BAD_OPTION (an
 * option out of range, a negative 3D area, NULL arrays, a texel_density whose
 * charts do not fit one square, more charts than the padding leaves room
 * for), CM_ERR_NOMEM. Deterministic: ties are broken by chart index. */
cm_status cm_pack_charts(const cm_pack_chart *charts, int32_t n, const cm_pack_options *opts,
                         cm_pack_transform *out, cm_pack_report *rep, cm_error *err);

/* out_uv[2n] = t applied to uv[2n] (the two may be the same array). */
void cm_pack_apply(const cm_pack_transform *t, const double *uv, int32_t n, double *out_uv);
#endif
