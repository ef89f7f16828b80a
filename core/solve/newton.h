/* newton.h - stage 2: Newton's method with a line search on the energy of
 * energy.h, one CHOLMOD symbolic analysis reused across iterations; the
 * scale is fixed by holding rho of face 0 (internal). */
#ifndef CM_NEWTON_H
#define CM_NEWTON_H
#include "tri.h"
#include "progress.h"
#include "sparse.h"

typedef struct cm_newton_params {
    int max_iterations;       /* 0: 200 per phase */
    double tolerance;         /* 0: 1e-10 on max |grad| */
    double merge_theta;       /* > 0: first a phase 1 that merges faces across edges
                                 with theta below this (see newton.c); <= 0 (the
                                 default): none, the mixed phase handles them */
    int keep_hessian;         /* 1: hand the final Hessian to the caller
                                 (cm_newton_report.hessian) */
    const double *start_angles; /* NULL, or per halfedge the angle opposite it in
                                 its face, with start_angles[h] +
                                 start_angles[twin h] = pi - theta[h] (the angle
                                 QP's alpha-hat): then Newton starts from the
                                 least-squares fit of the sine law to these angles
                                 (newton.c, "Start") instead of the given rho
                                 (rho of face 0 is kept); ignored with
                                 merge_theta > 0 */
    cm_sparse *prepared;      /* NULL, or cm_newton_prepare's result for this
                                 triangulation: its analysis is used (owned by
                                 cm_newton_solve from the call on, used or not) */
} cm_newton_params;

typedef struct cm_newton_report {
    int iterations, phase1_iterations;
    int64_t merged_faces;
    double gradient_norm;     /* max |dS/drho_t| at the end */
    double floor;             /* round-off floor used to judge convergence */
    double energy;
    int factorizations;       /* numeric Cholesky factorizations (the other
                                 iterations reused an earlier factor) */
    cm_sparse *hessian;       /* with keep_hessian, on CM_OK, if a factorization
                                 was made: the Hessian of Eq. 10 at the returned
                                 rho, a weighted Laplacian of the dual graph over
                                 faces 1 .. nf-1 (face f is row f - 1; face 0 is
                                 held) with weights cm_edge_weight(rho_k - rho_l,
                                 theta), and the factor of the last iteration's
                                 Hessian (stale: use cm_sparse_solve_refined).
                                 Owned by the caller (cm_sparse_free); else NULL. */
} cm_newton_report;

/* The Hessian's pattern for triangulation t (the dual graph over faces
 * 1 .. nf-1) with its symbolic analysis (CHOLMOD's AMD ordering, a large
 * part of Newton's cost on large meshes), for cm_newton_params.prepared.
 * Reads t only, so it may run in another thread while the angle QP, which
 * also only reads t, runs. *out is NULL for a single face. Caller owns *out. */
cm_status cm_newton_prepare(const cm_tri *t, cm_sparse **out, cm_error *err);

/* rho[nf]: in, a starting point (e.g. log circumradii); out, the minimizer.
 * CM_ERR_NOT_CONVERGED if neither the tolerance nor the floor is reached. */
cm_status cm_newton_solve(const cm_tri *t, const double *theta, double *rho,
                          const cm_newton_params *params, const cm_progress *progress,
                          cm_newton_report *rep, cm_error *err);
#endif
