/* pack.h - placing flattened charts in the unit square at one texel density
 * (internal).
 *
 * The atlas cuts a model into disk charts and flattens each one conformally,
 * in its own scale. This packer brings them to one density (every chart's UV
 * area equal to its 3D area) and places them on the texel grid of the atlas
 * by their real outlines, not their boxes: each chart's footprint (the
 * texels it touches, grown by the padding: footprint.h) goes, largest chart
 * first, to the lowest row and then the leftmost column where it meets no
 * other chart's texels (occupancy.h), in whichever of its candidate
 * rotations ends lowest. Charts interlock: a small chart lands in the bay of
 * a large one. The global scale is the largest for which every chart fits
 * (bisection on whole packings), or a given texel density, then pages side
 * by side in u (UDIM-style tiles) when asked for. Rotations only, never a
 * mirror; the same input gives the same bytes.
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
    const int32_t *tri;  /* 3 * n_tri indices into uv: the outline (edges of one triangle)
                            and the UV area, the sum of |signed area| of the triangles; a
                            chart whose triangles do not all turn the same way (a fold) is
                            placed by its convex hull instead of its outline */
    int32_t n_tri;       /* >= 0 */
    double area3d;       /* >= 0: the chart's surface area in 3D */
    double up[2];        /* the direction in the chart's uv that its 3D "up" maps to (any
                            length), used with orient_up; (0, 0): none */
} cm_pack_chart;

/* Which turns a chart may take. The base orientation is the one that lays
 * the minimum-area rectangle of the chart's convex hull along the axes. */
typedef enum cm_pack_rotation {
    CM_PACK_ROTATE_FREE = 0, /* the base turned by multiples of 45 degrees (8 tries) */
    CM_PACK_ROTATE_QUARTER,  /* the base turned by multiples of 90 degrees (4 tries) */
    CM_PACK_ROTATE_NONE      /* as flattened */
} cm_pack_rotation;

/* All zero: 1024 texels, 2 texels of padding, free rotations, the largest
 * density that fits one square. */
typedef struct cm_pack_options {
    int resolution;       /* texels per side of the square, 1..8192; 0: 1024 */
    double padding;       /* texels between charts and from the border (> 0; 0: 2);
                             2 * padding must be below the resolution */
    cm_pack_rotation rotation;
    double texel_density; /* texels per 3D unit; 0: the largest that fits the square */
    int max_pages;        /* with texel_density: squares to fill, side by side in u
                             (page p is [p, p + 1] x [0, 1]); 0: 1 */
    int orient_up;        /* nonzero: charts with an up direction are turned so that it
                             points along +v, and only so, where that costs at most
                             PACK_UP_COST of efficiency against the free packing (fitting
                             one square; with a texel density all are held); rotation
                             applies to the others */
} cm_pack_options;

/* uv' = scale * [c -s; s c] * uv + (tx, ty); c^2 + s^2 = 1 up to rounding, so
 * the determinant is scale^2 > 0: never a mirror. */
typedef struct cm_pack_transform {
    double c, s, scale, tx, ty;
    int32_t page; /* tx includes it */
} cm_pack_transform;

/* Measured on the transformed charts, not taken from the plan. */
typedef struct cm_pack_report {
    double texels_per_unit;   /* texels per 3D unit, the same for every scaled chart */
    double efficiency;        /* sum of the charts' final UV areas over the pages' area */
    double min_gap_texels;    /* smallest distance between two charts (their boundary
                                 segments, Euclidean), exact up to PACK_GAP_HORIZON times
                                 the padding and reported as that beyond; INFINITY with a
                                 single chart */
    double min_border_texels; /* smallest distance from a chart to its page's border */
    int32_t charts;           /* n */
    int32_t unscaled_charts;  /* charts whose UV or 3D area is zero: their density scale is 1
                                 (their UV area cannot be made equal to their 3D area) */
    int32_t first_unscaled;   /* the first of them, or -1 */
    int32_t pages;            /* squares used */
    int32_t trials;           /* whole packings tried by the scale search */
    int32_t turned;           /* charts placed at another turn than their base orientation */
    int32_t upright;          /* charts turned so that their up points along +v */
} cm_pack_report;

/* Distances up to this many paddings are measured exactly. */
#define PACK_GAP_HORIZON 4

/* Place the n charts. On success out[0..n-1] (caller-allocated) holds the
 * transforms and rep (may be NULL) the measurements; on failure out and rep
 * are untouched. Errors: CM_ERR_EMPTY (n < 1, a chart without points),
 * CM_ERR_INDEX_RANGE (a triangle index; err->index is the chart),
 * CM_ERR_NONFINITE (a UV coordinate or an area), CM_ERR_BAD_OPTION (an
 * option out of range, a negative 3D area, NULL arrays, a texel_density whose
 * charts do not fit max_pages squares, more charts than the padding leaves
 * room for), CM_ERR_NOMEM. Deterministic: ties are broken by chart index. */
cm_status cm_pack_charts(const cm_pack_chart *charts, int32_t n, const cm_pack_options *opts,
                         cm_pack_transform *out, cm_pack_report *rep, cm_error *err);

/* out_uv[2n] = t applied to uv[2n] (the two may be the same array). */
void cm_pack_apply(const cm_pack_transform *t, const double *uv, int32_t n, double *out_uv);
#endif
