/* distortion.h - output quality on the input's own faces (internal):
 * quasi-conformal distortion sigma_max/sigma_min of the affine map from each
 * 3D triangle to its UV triangle, area distortion, flips, collapsed faces,
 * smallest UV angle, boundary self-intersections. */
#ifndef CM_DISTORTION_H
#define CM_DISTORTION_H
#include "circlemap.h"

/* Fills face_qc[nf] (+inf for flipped or collapsed faces) and, in st, the
 * fields flipped_faces, collapsed_faces, min_uv_angle, qc_*, area_*.
 * Percentiles and means are weighted by 3D area. Deterministic. */
cm_status cm_distortion_compute(const double *pos3, const int32_t *tri, int32_t nf,
                                const double *uv, double *face_qc,
                                cm_stats *st, cm_error *err);

/* Pairs of non-adjacent boundary edges of the closed polygon
 * loop[0..n-1] (vertex indices into uv) that cross. O(n log n) expected.
 * Touching (a vertex on a non-adjacent edge, collinear overlap) counts;
 * predicates are exact. Returns -1 if a loop vertex's UV is not finite or
 * memory runs out. */
int64_t cm_boundary_self_intersections(const double *uv, const int32_t *loop, int32_t n);

/* A UV face is resolved in double when |signed area| > CM_ROUNDING_FACTOR *
 * DBL_EPSILON * M * P (M the largest |UV coordinate|, P its perimeter):
 * distortion.c's collapse bound, which repair.c keeps a factor 2 above. */
#define CM_ROUNDING_FACTOR 8.0

/* repair.c's and harmonic.c's "bad" face: flipped, or not resolved with a
 * margin, i.e. area <= tau P with tau = CM_BAD_FACTOR CM_ROUNDING_FACTOR eps
 * M (twice the collapse bound above). cm_uv_bad_tau gives tau for the
 * faces tri[3*nf], M the largest finite |UV coordinate| of their vertices;
 * cm_uv_face_bad tests face t[0..2] (NaN is bad). */
#define CM_BAD_FACTOR 2.0
double cm_uv_bad_tau(const double *uv, const int32_t *tri, int32_t nf);
int cm_uv_face_bad(const double *uv, const int32_t *t, double tau);
/* The number of bad faces among tri[3*nf], with their own tau. */
int64_t cm_uv_count_bad(const double *uv, const int32_t *tri, int32_t nf);

/* +1 when the faces tri[3*nf] are mostly positively oriented in uv, -1
 * when mostly negatively: by count, not by summed area, which a few huge
 * faces can dominate (the disk's faces at its removed vertex on a crowded
 * map); a tie goes to the sign of the summed area (+1 if 0). */
int cm_uv_orientation(const double *uv, const int32_t *tri, int32_t nf);

/* Signed area of UV triangle (a,b,c). */
double cm_uv_signed_area(const double *uv, int32_t a, int32_t b, int32_t c);

/* Perimeter of UV triangle (a,b,c). */
double cm_uv_perimeter(const double *uv, int32_t a, int32_t b, int32_t c);

/* The 3D triangle p0 p1 p2 in a local 2D frame: p0 at the origin, p1 at
 * (a, 0), p2 at (b, c) with c > 0; *area2 = twice its area. Returns 0 (and
 * leaves the outputs unset) for a degenerate triangle. */
int cm_triangle_frame(const double *p0, const double *p1, const double *p2,
                      double *a, double *b, double *c, double *area2);
#endif
