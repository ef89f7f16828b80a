/* footprint.h - the texels a chart covers, and those its padding keeps free
 * (internal).
 *
 * The packer places charts on the texel grid of the atlas. A chart's cover
 * is every cell (texel) its region touches, found conservatively: every
 * point within FOOTPRINT_EPS texels of the chart lies in a cover cell, so
 * rounding in the final transform cannot carry a point out of its cells.
 * The halo is the cover grown by k = ceil(padding) cells in x and y (a
 * square): if no cell of one chart's halo is a cover cell of another, any
 * two of their cells are more than k cells apart in x or in y, so the charts
 * themselves are at least k >= padding texels apart. Both are kept as row
 * spans, which is what the occupancy grid's fit test consumes.
 *
 * The region is given by its boundary segments (edges used by one triangle)
 * and loose points: cells a segment passes through are marked, and a cell
 * whose centre lies inside the boundary (even-odd rule along the row) is
 * filled. A cell that meets the region without meeting its boundary lies
 * wholly inside, centre included, so the two together cover the region;
 * the cost is the boundary's length plus the cells, not the triangles.
 *
 * Reference block:
 *   cm_footprint_build(&fp, seg, n_seg, pts, n_pts, k, &err)   fills fp (reuses its arrays)
 *   cm_footprint_release(&fp)                                    frees them
 */
#ifndef CM_FOOTPRINT_H
#define CM_FOOTPRINT_H
#include "circlemap.h"
#include <stdint.h>

/* How far (texels) beyond the chart the cover reaches at least. */
#define FOOTPRINT_EPS 1e-6

/* Cells a..b (inclusive) of one row, in the footprint's box. */
typedef struct cm_span {
    int32_t row, a, b;
} cm_span;

/* A footprint: its box is w x h cells; the point p (texel coordinates of
 * the chart's frame) lies in box cell floor(p) - (ox, oy). Spans are sorted
 * by row, then a; they never overlap. */
typedef struct cm_footprint {
    int32_t w, h;
    int32_t ox, oy;
    int32_t k;              /* halo width, cells */
    cm_span *cover, *halo;
    int32_t n_cover, n_halo;
    int64_t cover_cells;
    /* owned workspace, grown as needed */
    int32_t cap_cover, cap_halo;
    uint64_t *bits;
    size_t cap_bits;
    double *cross;
    size_t cap_cross;
    int32_t *row_start;
    int32_t cap_rows;
    double *xs;
    size_t cap_xs;
} cm_footprint;

/* The footprint of the segments seg[4 * i .. 4 * i + 3] = (x0, y0, x1, y1)
 * and the points pts[2 * j], pts[2 * j + 1] (texels, finite), with a halo of
 * k >= 0 cells. fp must be zeroed before its first use; its arrays are reused
 * and grown (free them with cm_footprint_release). Errors: CM_ERR_EMPTY (no
 * segment and no point), CM_ERR_BAD_OPTION (a box wider or taller than
 * 2^30 cells), CM_ERR_NOMEM; on error fp's spans are empty. */
cm_status cm_footprint_build(cm_footprint *fp, const double *seg, int32_t n_seg,
                             const double *pts, int32_t n_pts, int32_t k, cm_error *err);

/* Free fp's arrays and zero it (accepts a zeroed footprint). */
void cm_footprint_release(cm_footprint *fp);
#endif
