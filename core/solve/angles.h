/* angles.h - stage 1: the angle QP of paper section 2.3 (internal).
 *
 * minimize   sum_h w_h (a_h - alpha_h)^2            (w_h = 1/alpha_h^2 by default)
 * subject to a_h >= angle_margin                    positivity
 *            a_h + a_twin(h) <= pi - theta_margin   local Delaunay, interior edges
 *            sum of a over each face = pi           triangle sums
 *            sum of a at v = target[v]              vertex rows of kind EQUAL
 *            sum of a at v <= target[v] - theta_margin   rows of kind AT_MOST
 * Two solvers: a primal-dual active-set method (angles_active.c, the
 * default: a few sparse Cholesky factorizations of a 1-ring matrix over the
 * vertex rows) and, as its fallback, a primal-dual interior-point method
 * (angles.c) whose Newton systems reduce to one sparse Cholesky of size
 * nf + (vertex rows) per iteration.
 * The corners of vertex v are the halfedges h with tri[prev(h)] == v.
 */
#ifndef CM_ANGLES_H
#define CM_ANGLES_H
#include "tri.h"
#include "progress.h"

enum { CM_VROW_NONE = 0, CM_VROW_EQUAL = 1, CM_VROW_AT_MOST = 2 };

/* cm_angle_params.force_method */
enum { CM_ANGLE_AUTO = 0,                  /* active set, interior point if it fails */
       CM_ANGLE_FORCE_ACTIVE_SET = 1,      /* active set only: its failure is returned */
       CM_ANGLE_FORCE_INTERIOR_POINT = 2 };
/* cm_angle_report.method */
enum { CM_ANGLE_METHOD_ACTIVE_SET = 0, CM_ANGLE_METHOD_INTERIOR_POINT = 1 };
/* cm_angle_report.fallback: why the active set gave up (0: it did not) */
enum { CM_ANGLE_FALLBACK_NONE = 0,
       CM_ANGLE_FALLBACK_ITERATIONS = 1,   /* iteration cap reached */
       CM_ANGLE_FALLBACK_CYCLE = 2,        /* oscillation: a working set came back, or the
                                              count of infeasible pairs stopped falling */
       CM_ANGLE_FALLBACK_SINGULAR = 3,     /* dependent or inconsistent working rows */
       CM_ANGLE_FALLBACK_ACCURACY = 4 };   /* residuals above tolerance at the end */

#define CM_DEFAULT_ANGLE_MARGIN 1e-3 /* radians (angles.c says why) */

typedef struct cm_angle_params {
    double angle_margin;   /* 0: default (see angles.c) */
    double theta_margin;   /* 0: default */
    int unweighted;        /* nonzero: the paper's plain sum of squares */
    int max_iterations;    /* 0: 200; the active set stops at min(this, 50) */
    double tolerance;      /* 0: 1e-12 on residuals and gap */
    int force_method;      /* 0 (CM_ANGLE_AUTO): active set, then interior point */
    const double *corner_margin; /* 3*nf or NULL: a_h >= corner_margin[h] instead of
                                    angle_margin (each >= angle_margin) */
} cm_angle_params;

typedef struct cm_angle_report {
    int iterations;             /* of the method whose result this is */
    double primal_residual, dual_residual, gap, objective;
    int64_t active_positivity, active_delaunay, active_boundary;
    double angle_margin, theta_margin;  /* used */
    double min_angle;                   /* smallest a_h */
    double theta_min, theta_max;
    int method;                 /* CM_ANGLE_METHOD_*: the one whose result this is */
    int active_set_iterations;  /* run by the active set (also when it fell back) */
    int factorizations;         /* numeric Cholesky factorizations, both methods */
    int reused_factorizations;  /* active-set iterations solved through an earlier factor (low-rank update) */
    int analyses;               /* symbolic analyses (new sparsity patterns) */
    int fallback;               /* CM_ANGLE_FALLBACK_* */
    double factor_nnz;          /* nonzeros of the last Cholesky factor */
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

/* Between angles.c and angles_active.c only. */

/* The checks on the vertex rows described in angles.c (rows impossible on
 * their own; Gauss-Bonnet when every row is EQUAL). *drop gets the EQUAL
 * row left out as dependent, or -1. */
cm_status cm_angles_check_rows(const cm_tri *t, const uint8_t *vrow_kind, const double *vrow_target,
                               double angle_margin, double theta_margin, int32_t *drop, cm_error *err);

/* The active-set solver (angles_active.c). p has every default resolved;
 * inputs already validated; drop from cm_angles_check_rows. Returns
 * CM_ERR_NOT_CONVERGED with rep->fallback set when the caller should fall
 * back to the interior point; fills rep's active-set fields either way. */
cm_status cm_angles_active_set(const cm_tri *t, const double *alpha,
                               const uint8_t *vrow_kind, const double *vrow_target, int32_t drop,
                               const cm_angle_params *p, const cm_progress *progress,
                               double *alpha_hat, double *theta,
                               cm_angle_report *rep, cm_error *err);
#endif
