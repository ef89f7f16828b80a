/* hull.h - convex hull of a point set and the turn that lays its
 * minimum-area bounding rectangle along the axes (internal; the packer's
 * base orientation of a chart).
 *
 * Reference block:
 *   n = cm_hull_build(pts, m, hull)           Andrew's monotone chain, in place
 *   cm_hull_base_turn(hull, n, &c, &s)        rotating calipers
 * Nothing is allocated.
 */
#ifndef CM_HULL_H
#define CM_HULL_H
#include <stdint.h>

/* Sorts pts[0 .. 2m-1] (m points as x, y pairs) in place and writes the
 * convex hull, counter-clockwise without collinear points, to hull (room
 * for 4m doubles). Returns its number of points: 1 when all points are
 * equal, 2 when they are collinear. m >= 1. */
int32_t cm_hull_build(double *pts, int32_t m, double *hull);

/* The rotation [c -s; s c] (c^2 + s^2 = 1) that turns the hull's
 * minimum-area bounding rectangle (Freeman and Shapira: one side lies on a
 * hull edge) to the axes by the smallest angle; for 2 points, the turn that
 * lays the segment along x; for 1 point, the identity. Areas that agree to
 * 1e-12 relative count as a tie, which goes to the smaller rotation. */
void cm_hull_base_turn(const double *hull, int32_t n, double *c, double *s);
#endif
