/* harmonic.h - the interior vertices on the input's own faces (internal).
 *
 * The circle pattern is conformal on the intrinsic Delaunay triangulation;
 * the user's texture lives on the input's faces, which on real meshes are
 * often obtuse where that triangulation flipped edges (bunny-bottomcut: 88 %
 * of the 1 % worst faces touch a non-Delaunay input edge). With the
 * boundary the circle pattern found, the interior vertices are placed where
 * the input faces' conformal energy is least: for fixed boundary values the
 * area term of the least-squares conformal energy is constant, so this is
 * the cotan-harmonic extension of both coordinates (Dirichlet energy of the
 * piecewise-linear map on the input faces), one sparse Cholesky and two
 * solves. Cotan weights of non-Delaunay edges are negative, so the result
 * can fold where the circle pattern did not: it is then not used.
 */
#ifndef CM_HARMONIC_H
#define CM_HARMONIC_H
#include "circlemap.h"

typedef struct cm_harmonic_report {
    int used;                    /* 1: the harmonic positions were kept */
    int32_t interior_vertices;   /* unknowns of the solve */
    int64_t negative_weights;    /* edges between free vertices with a negative cotan weight */
    int64_t bad_before;          /* faces flipped or unresolved (repair.c's bound) before */
    int64_t bad_after;           /* the same for the harmonic positions (-1: no solve) */
    double residual;             /* max |L x - b| / max |b| over both coordinates */
    int refinements;             /* iterative refinement steps taken (both solves) */
} cm_harmonic_report;

/* The factored cotan Laplacian of one mesh's free vertices: it depends on
 * the 3D positions and the faces only, so the pipeline builds it on its
 * second core while Newton runs. Opaque. */
typedef struct cm_harmonic cm_harmonic;

/* L for the faces tri[3*nf] over the positions pos3[3*nv], free = every
 * vertex used by a face with fixed[v] == 0 (fixed may be NULL: none).
 * *out (free with cm_harmonic_free) is also returned when the mesh does
 * not allow the solve (a degenerate 3D face, L not positive definite in
 * rounding): cm_harmonic_apply then changes nothing. Errors: out of memory. */
cm_status cm_harmonic_create(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                             const uint8_t *fixed, cm_harmonic **out, cm_error *err);
/* The same with every corner's cotangent raised to at least cot_floor
 * (-INFINITY: the plain cotan Laplacian). With cot_floor > 0 every weight
 * is positive: an embedding for a convex boundary (Tutte, Floater), at the
 * price of conformality at the obtuse corners (spread.h). fixed_scale[nv]
 * (NULL: all 1): the weight of each edge from a free vertex v to a fixed
 * one is multiplied by fixed_scale[v] (> 0 keeps the weights positive). */
cm_status cm_harmonic_create_floored(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                                     const uint8_t *fixed, double cot_floor, const double *fixed_scale,
                                     cm_harmonic **out, cm_error *err);
void cm_harmonic_free(cm_harmonic *h); /* accepts NULL */

/* uv[2*nv] in/out (the same nv and faces as at create): the free
 * vertices get the cotan-harmonic extension of the fixed ones. The new
 * positions replace uv only if they leave no face bad (area <= 2
 * CM_ROUNDING_FACTOR eps M P, repair.c's bound) or fewer than uv had;
 * otherwise uv is unchanged and rep->used = 0. Vertices used by no face
 * are left alone. Deterministic; allocates only temporaries. Not
 * reentrant on one h (the solves use its workspaces). */
cm_status cm_harmonic_apply(cm_harmonic *h, const int32_t *tri, int32_t nf, double *uv,
                            cm_harmonic_report *rep, cm_error *err);

/* create + apply + free, for a single use. */
cm_status cm_harmonic_interior(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                               const uint8_t *fixed, double *uv, cm_harmonic_report *rep,
                               cm_error *err);
#endif
