/* occupancy.h - the atlas's texel grid: which cells charts cover, and where
 * the next chart fits (internal).
 *
 * A res x res bit grid; everything outside it counts as covered, so a
 * chart's halo must stay inside, which keeps its cover ceil(padding) cells
 * from the border. The fit test asks, for one row offset y at a time, at
 * which columns x none of the footprint's halo spans meets a covered cell,
 * for all x at once on 64-bit words: a span of length L at column a is free
 * at x when the run of L cells from x + a is free, and "some cell of the
 * next L is covered" is two shifted ORs of cached power-of-two levels
 * (level j of a row: some cell of the next 2^j is covered). Rows whose
 * longest free run is shorter than a span are skipped without that work.
 *
 * Reference block:
 *   cm_occupancy_create(res, &g, &err)      empty grid; cm_occupancy_free(g)
 *   cm_occupancy_find(g, fp, y_to, &x, &y)  lowest row <= y_to, then lowest column,
 *                                            where fp fits; 0 if nowhere
 *   cm_occupancy_place(g, fp, x, y)         mark fp's cover at (x, y)
 *   cm_occupancy_clear(g)                   empty again
 */
#ifndef CM_OCCUPANCY_H
#define CM_OCCUPANCY_H
#include "circlemap.h"
#include "footprint.h"
#include <stdint.h>

typedef struct cm_occupancy cm_occupancy;

/* An empty res x res grid (1 <= res <= 65536). *out is NULL on failure
 * (CM_ERR_BAD_OPTION, CM_ERR_NOMEM). The caller frees it with
 * cm_occupancy_free. */
cm_status cm_occupancy_create(int32_t res, cm_occupancy **out, cm_error *err);
void cm_occupancy_free(cm_occupancy *g);
void cm_occupancy_clear(cm_occupancy *g);

/* The lowest row y (at most y_to; y_to < 0: any) and in it the lowest
 * column x at which no halo cell of fp (its box cell (i, j) on grid cell
 * (x + i, y + j)) is covered or outside the grid. Returns 1 and sets *x, *y,
 * or 0 when there is none. */
int cm_occupancy_find(cm_occupancy *g, const cm_footprint *fp, int32_t y_to, int32_t *x,
                      int32_t *y);

/* Mark fp's cover at (x, y) (cells outside the grid are ignored: a found
 * position has none). */
void cm_occupancy_place(cm_occupancy *g, const cm_footprint *fp, int32_t x, int32_t y);

/* Covered cells of the grid (for the tests). */
int64_t cm_occupancy_covered(const cm_occupancy *g);
#endif
