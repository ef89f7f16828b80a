/* spread.h - the last resort for crowded prescribed-boundary maps (internal).
 *
 * A conformal map onto a disk or a polygon shrinks long protrusions and thin
 * teeth of the boundary exponentially in their length-to-width ratio (the
 * alligator's legs and tail, bunny-bottomcut's comb of ears): below double
 * precision no method that writes doubles can resolve them, and the map is
 * left with collapsed or flipped faces. This builds a valid map of the same
 * shape instead, as close to the conformal one as the ladder below allows:
 *
 *  1. The boundary vertices stay on the same shape and in the same order,
 *     but each side (the run between two corners; the disk's whole circle,
 *     one vertex held) is reparameterized: with s the conformal map's
 *     parameter along it (angle, or length along the straight side; steps
 *     that rounding made negative count as 0) and u the 3D arc length
 *     along the side (both as fractions of the side), the new parameter is
 *     (1 - lambda) s + lambda u, so every boundary edge gets at least
 *     lambda times its arc-length share and for small lambda the uncrowded
 *     arcs keep their conformal proportions.
 *  2. The interior vertices are the cotan-harmonic extension on the input's
 *     faces (harmonic.h); where negative cotan weights fold it, the same
 *     with every corner's cotangent raised to POSITIVE_COT_FLOOR: positive
 *     symmetric weights, for which Tutte's and Floater's theorems make the
 *     map an embedding whenever the boundary is strictly convex (a disk);
 *     on a polygon's straight sides too once no edge joins two vertices of
 *     one side through the interior (the bridges are split) - in exact
 *     arithmetic. In rounding a protrusion whose both walls lie on one
 *     side (a one-cell-wide finger of a comb on a rectangle's side) is
 *     still lost: its interior vertices are lifted off the side by a
 *     factor that shrinks geometrically along it. Hence the pocket
 *     weights: the same positive weights with the edges from each pocket
 *     vertex (one whose boundary neighbours on some side are not
 *     contiguous along it) to the boundary scaled by 0.1, 1e-2, 1e-3 or
 *     1e-4, so that those vertices follow their interior neighbours and
 *     the finger folds into nested arches over its stretch of the side.
 *  3. lambda runs through 1e-3, 0.01, 0.03, 0.1, 0.3, 1, each with the
 *     first weights (cotan, positive, the pocket scales when there are
 *     pockets) that leave no face bad by repair.c's bound (area within the
 *     rounding error of its coordinates, or flipped); if no try is valid
 *     or the best still has a face above QC 1000, a second pass tries the
 *     remaining weights at every lambda. Of the valid tries the one with
 *     the least QC mean is kept.
 *  4. A polygon (rectangle) is tried as it is and redrawn: its corners can
 *     be crowded too (whole sides below rounding), so the same turning
 *     angles with side lengths from the 3D boundary (least squares under
 *     closure) give a second shape for the same ladder.
 * The result is not conformal where the conformal map was crowded; the
 * statistics say how far it is from it (QC per face) and the report says
 * which lambda and weights it took.
 */
#ifndef CM_SPREAD_H
#define CM_SPREAD_H
#include "circlemap.h"

typedef struct cm_spread_report {
    double lambda;           /* arc-length share of the kept boundary (0: nothing kept) */
    int positive_weights;    /* 1: the floored cotan weights were needed */
    double boundary_weight;  /* the scale of the pocket vertices' edges to the boundary (1: none) */
    int32_t pocket_vertices; /* interior vertices spanning a pocket of one side (spread.c) */
    int corners_redrawn;     /* 1: a polygon's corners were moved (side lengths by arc length) */
    int64_t bad_before;      /* faces bad in the given map */
    int64_t bad_after;       /* faces bad in the best try (0 when kept) */
    int tries;               /* harmonic solves done */
} cm_spread_report;

/* uv[2*nv] in/out over pos3[3*nv] and tri[3*nf]; loop[nloop] the boundary
 * in order, corner[nv] (1: the vertex ends a side; at least one on the
 * loop); disk != 0: the sides are arcs of the circle through the loop's
 * vertices about centre (cx, cy) and the corners keep their UVs, else
 * straight segments between their corners, and with turning[nv] (radians
 * at the corners; NULL: the corners stay) the polygon is also tried
 * redrawn with the same turning angles and side lengths as close to the
 * 3D lengths of the sides as closure allows (the first corner held). uv changes only when a try leaves no
 * face bad (rep->lambda > 0). Deterministic; allocates only temporaries.
 * Errors: out of memory, a loop without a corner (internal). */
cm_status cm_spread_boundary(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                             const int32_t *loop, int32_t nloop, const uint8_t *corner,
                             const double *turning, int disk, double cx, double cy, double *uv,
                             cm_spread_report *rep, cm_error *err);
#endif
