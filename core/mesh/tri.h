/* tri.h - the triangulation the solver stages work on (internal).
 *
 * Stage 0 builds it from the input mesh (edge lengths from 3D positions),
 * flips it to intrinsic Delaunay and may split edges; stages 1-3 only read
 * its connectivity and lengths. Halfedge h = 3*f + i runs from tri[h] to
 * tri[cm_next(h)]; the corner opposite h is at vertex tri[cm_prev(h)], so
 * every corner angle is indexed by the halfedge it faces (alpha[h]).
 * twin[h] is the opposite halfedge, -1 on the boundary; len[h] == len[twin[h]].
 * Connectivity is by halfedge, so loops and multi-edges would be representable,
 * but stage 0 refuses flips that create them.
 */
#ifndef CM_TRI_H
#define CM_TRI_H
#include <math.h>
#include <stdint.h>
#include "circlemap.h"

typedef struct cm_tri {
    int32_t nv;        /* vertices; the first nv_input are the input's */
    int32_t nv_input;
    int32_t nf;
    int32_t cap_v, cap_f;  /* allocated capacity (splits grow nv, nf) */
    int32_t *tri;      /* 3*cap_f */
    int32_t *twin;     /* 3*cap_f */
    double *len;       /* 3*cap_f */
    int32_t *split_a, *split_b; /* cap_v: for vertices >= nv_input, the edge
                                   endpoints it was inserted between, else -1 */
    double *split_t;   /* cap_v: position along (a,b) in [0,1] */
} cm_tri;

/* Euclidean distance of two 3D points (edge lengths from positions). */
static inline double cm_dist3(const double *a, const double *b)
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

/* Area of the 3D triangle a b c. */
static inline double cm_triangle_area3(const double *a, const double *b, const double *c)
{
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double x = u[1] * w[2] - u[2] * w[1], y = u[2] * w[0] - u[0] * w[2], z = u[0] * w[1] - u[1] * w[0];
    return 0.5 * sqrt(x * x + y * y + z * z);
}

static inline int32_t cm_next(int32_t h) { return (h % 3 == 2) ? h - 2 : h + 1; }
static inline int32_t cm_prev(int32_t h) { return (h % 3 == 0) ? h + 2 : h - 1; }

/* Allocate with room for cap_v vertices and cap_f faces. NULL on failure. */
cm_tri *cm_tri_create(int32_t nv, int32_t nf, int32_t cap_v, int32_t cap_f);
/* Deep copy; NULL on failure. */
cm_tri *cm_tri_clone(const cm_tri *t);
void cm_tri_free(cm_tri *t); /* accepts NULL */
/* Grow capacity (keeps content). CM_ERR_NOMEM on failure, t unchanged. */
cm_status cm_tri_reserve(cm_tri *t, int32_t cap_v, int32_t cap_f);

/* Fill twin[] from tri[] (edges matched by their vertex pair). Assumes a
 * manifold, consistently oriented input (topology has checked). */
cm_status cm_tri_build_twins(cm_tri *t, cm_error *err);

/* The corner angle opposite halfedge h from the three lengths of its face,
 * by the half-angle formula (accurate for needle triangles). */
double cm_tri_corner_angle(const cm_tri *t, int32_t h);

/* All corner angles: out[h] for h < 3*nf. */
void cm_tri_corner_angles(const cm_tri *t, double *out);

/* Angle opposite side a in a triangle with sides a, b, c (half-angle form). */
double cm_angle_from_lengths(double a, double b, double c);
#endif
