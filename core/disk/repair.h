/* repair.h - local repair of input faces that flip between the solved
 * vertex UVs (internal). The intrinsic triangulation's layout is flip-free,
 * but drawing the input's own faces between its vertices can flip a few. */
#ifndef CM_REPAIR_H
#define CM_REPAIR_H
#include "circlemap.h"
#include "progress.h"

typedef struct cm_repair_report {
    int64_t flipped_before;   /* input faces with UV area <= 0 before repair */
    int64_t flipped_after;
    int64_t moved_vertices;   /* vertices whose UV the repair changed */
    int rounds;               /* region solves attempted + kernel sweeps */
    int64_t solver_sweeps;    /* Gauss-Seidel sweeps over all region solves */
    double solver_residual;   /* largest final relative update of an accepted solve */
    int max_rings;            /* largest ring count k of an accepted region */
    int64_t kernel_moves;     /* vertices moved by the one-ring kernel fallback */
    int64_t unrepairable_faces; /* flipped faces whose three vertices are all fixed */
    int budget_exhausted;     /* 1: the region solves hit the work budget (repair.c) */
    double work;              /* Gauss-Seidel row entries spent */
    double work_budget;       /* the budget they had (params, or the default) */
} cm_repair_report;

/* Optional settings; a zeroed struct (or NULL) gives the defaults. */
typedef struct cm_repair_params {
    double work_budget;       /* Gauss-Seidel row entries shared by all region
                                 solves; 0: the default 2e8 + 200 nf (repair.c) */
} cm_repair_params;

/* uv[2*nv] in/out. fixed[nv]: vertices that must not move (boundary
 * vertices on prescribed shapes), may be NULL. Only vertices near flipped
 * faces move. Deterministic. */
cm_status cm_repair_flips(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                          const uint8_t *fixed, double *uv,
                          cm_repair_report *rep, cm_error *err);

/* The same with a progress callback (may be NULL), asked between faces and
 * inside long region solves and kernel sweeps: a cancel returns
 * CM_ERR_CANCELED with the moves made so far kept (each left the faces it
 * touched good; a region solve in progress is undone). */
cm_status cm_repair_flips_progress(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                                   const uint8_t *fixed, double *uv, const cm_progress *progress,
                                   cm_repair_report *rep, cm_error *err);

/* The same with settings (params may be NULL). A work_budget that is
 * negative or not finite is CM_ERR_BAD_OPTION. */
cm_status cm_repair_flips_params(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                                 const uint8_t *fixed, double *uv, const cm_repair_params *params,
                                 const cm_progress *progress, cm_repair_report *rep, cm_error *err);
#endif
