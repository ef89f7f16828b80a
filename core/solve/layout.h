/* layout.h - stage 3 (paper section 2.5): edge lengths from the radii and
 * the triangles laid out in the plane (internal). Directions are
 * propagated as angles (sums of corner angles), not recomputed from placed
 * points, so round-off does not grow ring by ring. */
#ifndef CM_LAYOUT_H
#define CM_LAYOUT_H
#include "tri.h"
#include "sparse.h"

/* uv[2*nv]: out; vertices in no face are left untouched. *residual: the
 * largest relative mismatch |  |p_i - p_j| - l_ij | / l_ij over all edges,
 * with l_ij = 2 r_k sin phi_k from the face where it was laid out.
 * Face angles: phi of halfedge h in face k is cm_edge_phi(rho_k - rho_l,
 * theta_h) for interior edges, pi - theta_h on the boundary. */
cm_status cm_layout(const cm_tri *t, const double *theta, const double *rho,
                    double *uv, double *residual, cm_error *err);

/* Relative edge-length accuracy below which the traversal is kept; above
 * it cm_layout_run refits by least squares (layout_lsq.c). */
#define CM_LAYOUT_LSQ_THRESHOLD 1e-9

typedef struct cm_layout_report {
    double residual;           /* of the returned layout (as above) */
    double traversal_residual; /* of the traversal alone */
    int least_squares;         /* 1 if the least-squares fit was used */
    int fit_reused_hessian;    /* 1 if its rotation step solved with Newton's factor */
    int fit_rigid_faces;       /* 1 if the faces' translations fitted on that factor
                                  were enough (no vertex fit, layout_lsq.c) */
    double roundoff_floor;     /* eps D / l_min (D the layout's bounding-box
                                  diagonal, l_min its shortest edge): the
                                  relative length error that rounding the
                                  positions alone can cause; above 1e-9 only
                                  on crowded maps (faces below ~1e-7 of the
                                  chart), whose residual it bounds instead */
} cm_layout_report;

/* cm_layout, then the least-squares fit when the traversal's residual is
 * above CM_LAYOUT_LSQ_THRESHOLD (kept only if it is better; a fit that
 * fails numerically keeps the traversal, least_squares = 0). hessian:
 * NULL, or Newton's final Hessian at this rho (newton.h, keep_hessian),
 * which the fit's rotation step then uses instead of a factorization of
 * its own. The call takes it over: it is freed (*hessian = NULL) as soon
 * as the rotation step is done, before the position fit allocates its
 * factor (the two factors together raised the peak memory by a third:
 * 338 -> 462 MiB at 363K faces). */
cm_status cm_layout_run(const cm_tri *t, const double *theta, const double *rho,
                        cm_sparse **hessian, double *uv, cm_layout_report *rep, cm_error *err);

/* Largest relative edge-length mismatch |  |p_i - p_j| - len[h] | / len[h]
 * over every halfedge (both faces' view of each edge); NaN if any is. */
double cm_layout_residual(const cm_tri *t, const double *len, const double *uv);

/* layout_lsq.c: the global least-squares layout. phi and len per halfedge
 * (as in cm_layout), uv in: a layout (two of its vertices stay pinned),
 * out: the fit. hessian, theta, rho: as for cm_layout_run (theta and rho
 * are read only with a hessian; all three may be NULL; *hessian is freed
 * and set to NULL). *reused_hessian
 * (may be NULL): 1 if the rotation step used the hessian's factor (0: no
 * hessian, or its refinement did not converge and a factorization of the
 * unit-weight Laplacian was made); *rigid_faces (may be NULL): 1 if the
 * position step was the face-translation fit on the hessian's factor. */
cm_status cm_layout_least_squares(const cm_tri *t, const double *phi, const double *len,
                                  cm_sparse **hessian, const double *theta, const double *rho,
                                  double *uv, int *reused_hessian, int *rigid_faces, cm_error *err);
#endif
