/* pack_gap.h - the smallest distance between the outlines of different
 * charts (internal; the packer's measurement of its own result).
 *
 * Reference block:
 *   cm_pack_gap(seg, n, horizon, &gap, &err)   Euclidean, exact below horizon
 */
#ifndef CM_PACK_GAP_H
#define CM_PACK_GAP_H
#include "circlemap.h"
#include <stddef.h>
#include <stdint.h>

typedef struct cm_gap_segment {
    double x0, y0, x1, y1;
    int32_t chart;
} cm_gap_segment;

/* *gap = the smallest distance between two segments of different charts
 * (0 when two cross or touch) if it is below horizon (> 0), else horizon;
 * INFINITY when all segments belong to one chart or n == 0. A uniform grid
 * of cells of side horizon holds each segment's box grown by horizon / 2,
 * so any two segments closer than horizon share a cell. Errors:
 * CM_ERR_BAD_OPTION (horizon not positive and finite, a non-finite
 * coordinate), CM_ERR_NOMEM. */
cm_status cm_pack_gap(const cm_gap_segment *seg, size_t n, double horizon, double *gap,
                      cm_error *err);
#endif
