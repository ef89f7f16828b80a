/* pipeline_stages.h - the stages of cm_parameterize, each with what it reads
 * and what it makes (internal to pipeline*.c and stage_*.c).
 *
 * pipeline.c runs them in this order; the arrows are all that flows:
 *
 *   mesh, topology, boundary plan, options
 *   stage 0  cm_stage_intrinsic  -> cm_intrinsic_out {t, vrow_kind, vrow_target, cuts}
 *                                   cm_output_mesh {tri, src}  (the output's faces)
 *            cm_output_mesh_positions -> cm_output_mesh.pos
 *   stage 1  cm_stage_angles     -> cm_angles_out {alpha_hat, theta}
 *   stage 2  cm_stage_radii      -> cm_radii_out {rho, hessian}
 *   stage 3  cm_stage_layout     -> cm_layout_out {uv per vertex of t} (takes the hessian)
 *            cm_result_assemble  -> cm_result {uv, tri, tri_src, split_parents, boundary}
 *            cm_stage_interior, cm_stage_repair, cm_stage_spread: the result's uv, in place
 *
 * Conventions, so that each declaration below only says what differs:
 * a stage reads its *_in struct (const, every pointer borrowed for the
 * call only) and fills its *_out struct, which the caller owns and frees
 * with the matching *_free (accepts a zeroed struct, leaves it zeroed). On
 * failure the stage has freed what it made: its output is zeroed. A stage
 * writes its own fields of cm_stats *st and no others (the stages on the
 * result write res->stats). Errors: CM_ERR_NOMEM, and what the called
 * solvers return (their headers say which).
 */
#ifndef CM_PIPELINE_STAGES_H
#define CM_PIPELINE_STAGES_H
#include "boundary.h"
#include "ears.h"
#include "harmonic.h"
#include "mesh.h"
#include "progress.h"
#include "result.h"
#include "sparse.h"
#include "topology.h"
#include "tri.h"

/* ---- stage 0: the solver's triangulation (stage_intrinsic.c) ---- */

typedef struct cm_intrinsic_in {
    const cm_mesh *mesh;
    const cm_topology *topo;        /* the input's twins */
    const cm_boundary_plan *plan;   /* splits, rows, removed vertex, bridge slack */
    cm_boundary_kind boundary;      /* natural: no ears cut, no later bridges */
    cm_triangulation triangulation;
    const cm_progress *progress;
} cm_intrinsic_in;

typedef struct cm_intrinsic_out {
    cm_tri *t;               /* the solver's triangulation */
    uint8_t *vrow_kind;      /* t->nv + 1: CM_VROW_* of each vertex of t (NONE: a cut ear) */
    double *vrow_target;     /* t->nv + 1: radians */
    cm_ear_cut *cuts;        /* n_cuts sharp ears cut out of t (ears.h), or NULL */
    int32_t n_cuts;
} cm_intrinsic_out;

/* The output's mesh: the input's with the plan's bridges split as in the
 * solver (same numbering: new vertex k is the input's nv + k in both). */
typedef struct cm_output_mesh {
    int32_t nv, nf;          /* the input's nv + n_splits, nf + 2 n_splits */
    int32_t *tri;            /* 3*nf: numbered as the solver's before the disk's removal */
    int32_t *src;            /* nf + 1: the input face of each */
    double *pos;             /* 3*nv (cm_output_mesh_positions): a split vertex at
                                the 3D midpoint of its edge */
} cm_output_mesh;

/* Fills *out and the faces of *faces (tri, src, nv, nf; pos stays NULL).
 * Statistics: nondelaunay_edges_input, ears_cut, intrinsic_flips,
 * intrinsic_flips_skipped, intrinsic_splits. */
cm_status cm_stage_intrinsic(const cm_intrinsic_in *in, cm_intrinsic_out *out, cm_output_mesh *faces,
                             cm_stats *st, cm_error *err);
void cm_intrinsic_out_free(cm_intrinsic_out *o);

/* faces->pos from the input's positions and the split vertices' parents in
 * t (stage 0's). CM_ERR_INTERNAL if a split vertex has no input parents. */
cm_status cm_output_mesh_positions(cm_output_mesh *faces, const cm_mesh *m, const cm_tri *t, cm_error *err);
void cm_output_mesh_free(cm_output_mesh *o);

/* ---- stage 1: the angles (stage_angles.c, paper 2.3) ---- */

typedef struct cm_angles_in {
    const cm_tri *t;
    const uint8_t *vrow_kind;
    const double *vrow_target;
    const double *uv_nat;     /* disk: the natural map's UVs per input vertex (the
                                 targets, see disk_target_angles), else NULL */
    int32_t input_nv;         /* vertices of t below it are the input's */
    int32_t removed_vertex;   /* disk: the removed vertex, else -1 */
    const cm_options *opts;   /* boundary, max_qp_iterations, unweighted_angles,
                                 angle_margin, theta_margin */
    const cm_progress *progress;
} cm_angles_in;

typedef struct cm_angles_out {
    double *alpha_hat;        /* 3*t->nf: the QP's angles */
    double *theta;            /* 3*t->nf: intersection angles per halfedge */
} cm_angles_out;

/* Statistics: qp_*, theta_min, theta_max. */
cm_status cm_stage_angles(const cm_angles_in *in, cm_angles_out *out, cm_stats *st, cm_error *err);
void cm_angles_out_free(cm_angles_out *o);

/* ---- stage 2: the radii (stage_radii.c, paper 2.1 and 2.4) ---- */

typedef struct cm_radii_in {
    const cm_tri *t;
    const double *alpha_hat, *theta;   /* stage 1's */
    int max_iterations;                /* cm_options.max_newton_iterations */
    const cm_progress *progress;
} cm_radii_in;

typedef struct cm_radii_out {
    double *rho;              /* t->nf + 1: log circumradii, Newton's minimizer */
    cm_sparse *hessian;       /* Newton's final Hessian for the layout's fit, or NULL */
} cm_radii_out;

/* analysis: NULL or cm_newton_prepare's for t, taken over (freed on every
 * path). Statistics: newton_*. */
cm_status cm_stage_radii(const cm_radii_in *in, cm_sparse *analysis, cm_radii_out *out, cm_stats *st,
                         cm_error *err);
void cm_radii_out_free(cm_radii_out *o);

/* ---- stage 3: the layout (stage_layout.c, paper 2.5), and the disk map ---- */

typedef struct cm_layout_in {
    const cm_mesh *mesh;            /* positions, for placing the cut ears */
    const cm_topology *topo;        /* is_boundary: the disk's straight side */
    const cm_intrinsic_out *solver; /* t and the cut ears */
    const cm_output_mesh *faces;    /* the output's faces, for placing the cut ears */
    const double *theta, *rho;      /* stages 1 and 2 */
    int32_t removed_vertex, center_vertex; /* disk: the plan's, else -1 */
} cm_layout_in;

typedef struct cm_layout_out {
    double *uv;               /* 2*t->nv: per vertex of t */
} cm_layout_out;

/* *hessian (stage 2's) is taken over: freed, *hessian = NULL, as soon as
 * the fit no longer needs it (cm_layout_run). Statistics: layout_*. */
cm_status cm_stage_layout(const cm_layout_in *in, cm_sparse **hessian, cm_layout_out *out, cm_stats *st,
                          cm_error *err);
void cm_layout_out_free(cm_layout_out *o);

/* ---- the result (pipeline_result.c) ---- */

/* res (allocated, stats in progress) gets nv, nf, uv (per output vertex
 * from uv_t, stage 3's, welded duplicates their representative's),
 * copies of the faces and their sources, split_parents (from t), face_qc
 * (scratch until the statistics), the boundary loop; the orientation is
 * made positive. On failure res keeps what was allocated (cm_result_free). */
cm_status cm_result_assemble(cm_result *res, const cm_mesh *m, const cm_topology *topo,
                             const cm_output_mesh *faces, const cm_tri *t, const double *uv_t,
                             cm_error *err);
/* Welded duplicates (in no face) take their representative's UV again
 * after a stage that moved vertices of uv. */
void cm_result_copy_welded(const cm_mesh *m, double *uv);
/* Scale and translate res->uv into [0,1]^2 (the longer side 1). */
void cm_result_normalize(cm_result *res);

/* ---- on the result's faces (stage_interior.c, stage_repair.c) ---- */

typedef struct cm_interior_in {
    const cm_mesh *mesh;      /* weld_rep */
    const double *pos;        /* the output's positions */
    cm_interior interior;
    cm_boundary_kind boundary;
} cm_interior_in;

/* The interior vertices of res->uv cotan-harmonic (h: the factorization
 * for the output's faces with the boundary loop fixed, taken over and
 * freed right after its solve) where the options and the comparison ask
 * for it. Statistics: interior_*. */
cm_status cm_stage_interior(const cm_interior_in *in, cm_harmonic *h, cm_result *res, cm_error *err);

typedef struct cm_repair_in {
    const double *pos;        /* the output's positions */
    cm_boundary_kind boundary;
    int32_t removed_vertex;   /* disk: the plan's, else -1 */
    const cm_progress *progress;
} cm_repair_in;

/* Flipped faces of res->uv repaired (repair.h). Statistics:
 * flipped_before_repair, repaired_vertices, repair_budget_exhausted. */
cm_status cm_stage_repair(const cm_repair_in *in, cm_result *res, cm_error *err);

typedef struct cm_spread_in {
    const cm_mesh *mesh;            /* weld_rep */
    const double *pos;              /* the output's positions */
    const cm_boundary_plan *plan;   /* removed vertex, boundary targets (the corners) */
    int disk;                       /* 1: the unit circle, 0: a polygon */
} cm_spread_in;

/* The crowding fallback (spread.h) on res->uv. Statistics: spread_*. */
cm_status cm_stage_spread(const cm_spread_in *in, cm_result *res, cm_error *err);
#endif
