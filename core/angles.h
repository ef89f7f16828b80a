/* angles.h - stage 1: the angle QP of paper section 2.3 (internal).
 *
 * minimize   sum_h w_h (a_h - alpha_h)^2            (w_h = 1/alpha_h^2 by default)
 * subject to a_h >= angle_margin                    positivity
 *            a_h + a_twin(h) <= pi - theta_margin   local Delaunay, interior edges
 *            sum of a over each face = pi           triangle sums
 *            sum of a at v = target[v]              vertex rows of kind EQUAL
 *            sum of a at v <= target[v] - theta_margin   rows of kind AT_MOST
 * a primal-dual interior-point method whose Newton systems reduce to one
 * sparse Cholesky (CHOLMOD) of size nf + (vertex rows) per iteration.
 * The corners of vertex v are the halfedges h with tri[prev(h)] == v.
 */
#ifndef CM_ANGLES_H
#define CM_ANGLES_H
#include "tri.h"
#include "progress.h"

enum { CM_VROW_NONE = 0, CM_VROW_EQUAL = 1, CM_VROW_AT_MOST = 2 };

typedef struct cm_angle_params {
    double angle_margin;   /* 0: default (see angles.c) */
    double theta_margin;   /* 0: default */
    int unweighted;        /* nonzero: the paper's plain sum of squares */
    int max_iterations;    /* 0: 200 */
    double tolerance;      /* 0: 1e-12 on residuals and gap */
} cm_angle_params;

typedef struct cm_angle_report {
    int iterations;
    double primal_residual, dual_residual, gap, objective;
    int64_t active_positivity, active_delaunay, active_boundary;
    double angle_margin, theta_margin;  /* used */
    double min_angle;                   /* smallest a_h */
    double theta_min, theta_max;
} cm_angle_report;

/* vrow_kind[v], vrow_target[v] for v < t->nv (radians). alpha[3nf] are the
 * target angles (the triangulation's own). Outputs alpha_hat[3nf] and
 * theta[3nf] (theta per halfedge: pi - a_h - a_twin for interior edges,
 * pi - a_h on the boundary). Infeasible data gives CM_ERR_INFEASIBLE with
 * a message. */
cm_status cm_angles_solve(const cm_tri *t, const double *alpha,
                          const uint8_t *vrow_kind, const double *vrow_target,
                          const cm_angle_params *params, const cm_progress *progress,
                          double *alpha_hat, double *theta,
                          cm_angle_report *rep, cm_error *err);
#endif
