/* pipeline.c - cm_parameterize(): the stages in order, with timing,
 * progress and cancellation, and the assembly of the result.
 *
 *   topology  -> validate the input as a disk (topology.c)
 *   boundary  -> rows of the angle QP per vertex (boundary.c); the disk's
 *                natural map, a run of this pipeline of its own
 *   stage 0   -> bridge splits (bridges.c, also in the output), intrinsic
 *                Delaunay triangulation (intrinsic.c)     stage_intrinsic.c
 *   stage 1   -> angles (angles.c, paper 2.3)              stage_angles.c
 *   stage 2   -> radii (newton.c on energy.c, paper 2.1 and 2.4) stage_radii.c
 *   stage 3   -> layout (layout.c, paper 2.5), then the disk map (disk.c)
 *                                                         stage_layout.c
 *                then the result (pipeline_result.c) and its interior
 *                vertices on the input's faces (harmonic.c) stage_interior.c
 *   repair    -> input faces that flip between the solved vertex UVs (repair.c)
 *                                                         stage_repair.c
 *   statistics-> distortion on the input's own faces (distortion.c)
 *
 * What each stage reads and makes is in pipeline_stages.h; this file owns
 * every stage's output (struct pipeline) until the run ends, and runs the
 * second core's share (pipeline_prepare.h) alongside.
 */
#include "pipeline_prepare.h"
#include "pipeline_stages.h"
#include "circlemap_error.h"
#include "distortion.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The outputs of the stages so far, each owned here (freed by
 * pipeline_free), and what they share: the input and the options. */
typedef struct pipeline {
    const cm_mesh *mesh;
    cm_options opts;
    cm_progress progress;
    cm_topology *topo;
    cm_boundary_plan *plan;
    double *uv_nat;            /* disk: the natural map's UVs per input vertex */
    cm_intrinsic_out solver;   /* stage 0: the solver's triangulation and rows */
    cm_output_mesh faces;      /* stage 0: the output's faces and positions */
    uint8_t *harm_fixed;       /* the harmonic interior's fixed vertices: the
                                  boundary loop (NULL: circle pattern's interior) */
    cm_prepare prep;           /* the second core: borrows solver.t, faces, harm_fixed */
    cm_angles_out angles;      /* stage 1 */
    cm_radii_out radii;        /* stage 2 */
    cm_layout_out layout;      /* stage 3 */
    cm_result *res;
} pipeline;

static void pipeline_free(pipeline *P)
{
    cm_prepare_free(&P->prep); /* first: its thread reads the others */
    cm_layout_out_free(&P->layout);
    cm_radii_out_free(&P->radii);
    cm_angles_out_free(&P->angles);
    free(P->harm_fixed);
    cm_output_mesh_free(&P->faces);
    cm_intrinsic_out_free(&P->solver);
    free(P->uv_nat);
    cm_boundary_plan_free(P->plan);
    cm_topology_free(P->topo);
    cm_result_free(P->res);
}

#define NOMEM() cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory")
#define CANCELED(stage) cm_fail(err, CM_ERR_CANCELED, 0, -1, "canceled during %s", cm_stage_name(stage))

/* Run one stage with its timer and a cancellation check before it. */
#define STAGE(id, call)                                                       \
    do {                                                                      \
        if (cm_progress_tick(&P->progress, (id), 0.0)) return CANCELED(id);   \
        double t0_ = cm_now();                                                \
        cm_status s_ = (call);                                                \
        P->res->stats.time_stage[(id)] += cm_now() - t0_;                     \
        if (s_ != CM_OK) return s_;                                           \
    } while (0)

static cm_status check_options(const cm_options *o, cm_error *err)
{
    if (o->boundary < CM_BOUNDARY_NATURAL || o->boundary > CM_BOUNDARY_DISK)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "unknown boundary kind %d", (int)o->boundary);
    if (o->interior < CM_INTERIOR_AUTO || o->interior > CM_INTERIOR_CIRCLE)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "unknown interior %d", (int)o->interior);
    if (o->crowding != CM_CROWDING_SPREAD && o->crowding != CM_CROWDING_REFUSE)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "unknown crowding %d", (int)o->crowding);
    if (o->triangulation != CM_TRIANGULATION_INTRINSIC_DELAUNAY && o->triangulation != CM_TRIANGULATION_INPUT)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "unknown triangulation %d", (int)o->triangulation);
    return CM_OK;
}

/* Statistics that are -1 ("none") until a stage says otherwise. */
static void stats_defaults(cm_stats *st)
{
    st->disk_center_vertex = st->disk_removed_vertex = -1;
    st->spread_bad_before = -1;
    st->interior_harmonic_bad = -1;
    for (int j = 0; j < 4; j++) st->corner_vertices[j] = -1;
}

/* The input's statistics, from the mesh, its topology and the plan. */
static void input_stats(const cm_mesh *mesh, const cm_topology *topo, const cm_boundary_plan *plan, cm_stats *st)
{
    st->vertices = mesh->nv;
    st->triangles = mesh->nf;
    st->input_faces = mesh->input_faces ? mesh->input_faces : mesh->nf;
    st->polygons_triangulated = mesh->polygons_triangulated;
    st->welded_vertices = mesh->welded_vertices;
    st->unreferenced_vertices = topo->unreferenced - mesh->welded_vertices > 0
                                    ? topo->unreferenced - mesh->welded_vertices : 0;
    st->boundary_vertices = topo->n_boundary;
    for (int32_t i = 0; i < topo->n_boundary; i++)
        if (topo->face_count[topo->boundary_loop[i]] == 1) st->ears++;
    st->ears_split = plan->n_ear_splits;
    st->edges_split = plan->n_splits;
    st->disk_center_vertex = plan->center_vertex;
    st->disk_removed_vertex = plan->removed_vertex;
    for (int j = 0; j < 4; j++) st->corner_vertices[j] = plan->corners[j];
}

/* The disk's targets come from the natural map (disk_target_angles in
 * stage_angles.c): this pipeline on the same mesh with the natural
 * boundary and the circle pattern's interior. *uv_nat (malloc'd, 2 per
 * input vertex, caller frees; NULL on failure) gets its UVs; its stage
 * times are added to st's, its other statistics dropped. */
static cm_status natural_map(const cm_mesh *mesh, const cm_options *opts, double **uv_nat, cm_stats *st,
                             cm_error *err)
{
    cm_options nat = *opts;
    nat.boundary = CM_BOUNDARY_NATURAL;
    nat.corners = NULL;
    nat.corner_count = 0;
    nat.has_center = 0;
    nat.normalize = 0;
    nat.interior = CM_INTERIOR_CIRCLE;  /* the targets read the circle pattern's angles */
    cm_result *rn = NULL;
    *uv_nat = NULL;
    cm_status s = cm_parameterize(mesh, &nat, &rn, err);
    if (s != CM_OK) return s;
    *uv_nat = rn->uv;
    rn->uv = NULL;
    for (int k = 0; k < CM_STAGE_COUNT; k++) st->time_stage[k] += rn->stats.time_stage[k];
    cm_result_free(rn);
    return CM_OK;
}

/* The harmonic interior with the factorization the second core made
 * while Newton ran (or makes now, if it could not start). */
static cm_status interior(pipeline *P, cm_error *err)
{
    if (!P->harm_fixed) return CM_OK;   /* the circle pattern's vertices asked for */
    cm_harmonic *h = NULL;
    cm_status s = cm_prepare_take_harmonic(&P->prep, &h, err);
    if (s != CM_OK) return s;
    cm_interior_in in = {.mesh = P->mesh, .pos = P->faces.pos, .interior = P->opts.interior,
                         .boundary = P->opts.boundary};
    return cm_stage_interior(&in, h, P->res, err);
}

/* Crowded below double precision (a disk or polygon of a mesh with long
 * protrusions or a ragged cut): the least spread of the boundary that
 * gives a valid map, unless refused. */
static cm_status spread_if_crowded(pipeline *P, cm_error *err)
{
    cm_stats *st = &P->res->stats;
    cm_result *res = P->res;
    if (!((st->flipped_faces > 0 || st->collapsed_faces > 0) && P->opts.crowding == CM_CROWDING_SPREAD &&
          (P->opts.boundary == CM_BOUNDARY_DISK || P->opts.boundary == CM_BOUNDARY_RECTANGLE ||
           P->opts.boundary == CM_BOUNDARY_POLYGON)))
        return CM_OK;
    /* timed as the repair it extends; no STAGE: progress stays monotonic */
    double t0 = cm_now();
    cm_spread_in in = {.mesh = P->mesh, .pos = P->faces.pos, .plan = P->plan,
                       .disk = P->opts.boundary == CM_BOUNDARY_DISK};
    cm_status s = cm_stage_spread(&in, res, err);
    if (s == CM_OK && st->spread_lambda > 0)
        s = cm_distortion_compute(P->faces.pos, res->tri, res->nf, res->uv, res->face_qc, st, err);
    st->time_stage[CM_STAGE_REPAIR] += cm_now() - t0;
    if (s != CM_OK) return s;
    st->boundary_self_intersections = cm_boundary_self_intersections(res->uv, res->boundary_loop, res->n_boundary);
    return CM_OK;
}

/* A folded map is not a parameterization: refuse it unless asked to
 * keep it (on crowded disk/rectangle maps of ragged meshes, see the
 * README's known limitations, the repair cannot always unfold). */
static cm_status refuse_folded(const pipeline *P, cm_error *err)
{
    const cm_stats *st = &P->res->stats;
    if (!(st->flipped_faces > 0 || st->collapsed_faces > 0) || P->opts.keep_folded) return CM_OK;
    const double *rho = P->radii.rho;
    double lo = INFINITY, hi = -INFINITY;
    for (int32_t f = 0; f < P->solver.t->nf; f++) { lo = fmin(lo, rho[f]); hi = fmax(hi, rho[f]); }
    const char *spread = st->spread_bad_before >= 0 ? " and boundary spreading (its best try left faces bad)" : "";
    return cm_fail(err, CM_ERR_FOLDED, 0, -1,
                   "the %s map folds or crowds: %lld flipped faces and %lld faces smaller than "
                   "the rounding error of their UV coordinates (collapsed) of %lld remain after "
                   "repair%s (conformal crowding: log circumradii span %.3g; the natural boundary "
                   "avoids this); keep_folded / --keep-folded returns the map anyway",
                   cm_boundary_name(P->opts.boundary), (long long)st->flipped_faces,
                   (long long)st->collapsed_faces, (long long)P->res->nf, spread, hi - lo);
}

/* Every step on P (mesh, opts, progress and an allocated res set). */
static cm_status run_stages(pipeline *P, cm_error *err)
{
    const cm_mesh *mesh = P->mesh;
    cm_stats *st = &P->res->stats;
    cm_status s;
    STAGE(CM_STAGE_TOPOLOGY, cm_topology_build(mesh, 1, &P->topo, err));
    STAGE(CM_STAGE_TOPOLOGY, cm_boundary_plan_create(mesh, P->topo, &P->opts, &P->plan, err));
    input_stats(mesh, P->topo, P->plan, st);
    int32_t removed = P->plan->removed_vertex;
    if (removed >= 0 && (s = natural_map(mesh, &P->opts, &P->uv_nat, st, err)) != CM_OK) return s;

    cm_intrinsic_in in0 = {.mesh = mesh, .topo = P->topo, .plan = P->plan, .boundary = P->opts.boundary,
                           .triangulation = P->opts.triangulation, .progress = &P->progress};
    STAGE(CM_STAGE_INTRINSIC, cm_stage_intrinsic(&in0, &P->solver, &P->faces, st, err));
    const cm_tri *t = P->solver.t;
    /* no STAGE: progress stays monotonic */
    if ((s = cm_output_mesh_positions(&P->faces, mesh, t, err)) != CM_OK) return s;
    /* Every boundary but with --interior circle tries the harmonic interior
     * (cm_stage_interior decides). */
    if (P->opts.interior != CM_INTERIOR_CIRCLE) {
        P->harm_fixed = calloc((size_t)P->faces.nv + 1, 1);
        if (!P->harm_fixed) return NOMEM();
        for (int32_t i = 0; i < P->topo->n_boundary; i++) P->harm_fixed[P->topo->boundary_loop[i]] = 1;
    }

    /* The second core analyses Newton's Hessian while the QP runs, then
     * factors the harmonic interior while Newton and the layout run (not
     * during the QP: the two peaks would add up, pipeline_prepare.c). */
    cm_prepare_analysis_start(&P->prep, t);
    cm_angles_in in1 = {.t = t, .vrow_kind = P->solver.vrow_kind, .vrow_target = P->solver.vrow_target,
                        .uv_nat = P->uv_nat, .input_nv = mesh->nv, .removed_vertex = removed,
                        .opts = &P->opts, .progress = &P->progress};
    STAGE(CM_STAGE_ANGLES, cm_stage_angles(&in1, &P->angles, st, err));
    cm_prepare_join(&P->prep);
    if (P->harm_fixed)
        cm_prepare_harmonic_start(&P->prep, P->faces.pos, P->faces.nv, P->faces.tri, P->faces.nf, P->harm_fixed);

    cm_radii_in in2 = {.t = t, .alpha_hat = P->angles.alpha_hat, .theta = P->angles.theta,
                       .max_iterations = P->opts.max_newton_iterations, .progress = &P->progress};
    STAGE(CM_STAGE_ENERGY, cm_stage_radii(&in2, cm_prepare_take_analysis(&P->prep), &P->radii, st, err));

    cm_layout_in in3 = {.mesh = mesh, .topo = P->topo, .solver = &P->solver, .faces = &P->faces,
                        .theta = P->angles.theta, .rho = P->radii.rho, .removed_vertex = removed,
                        .center_vertex = P->plan->center_vertex};
    STAGE(CM_STAGE_LAYOUT, cm_stage_layout(&in3, &P->radii.hessian, &P->layout, st, err));
    STAGE(CM_STAGE_LAYOUT, cm_result_assemble(P->res, mesh, P->topo, &P->faces, t, P->layout.uv, err));
    STAGE(CM_STAGE_LAYOUT, interior(P, err));

    cm_repair_in inr = {.pos = P->faces.pos, .boundary = P->opts.boundary, .removed_vertex = removed,
                        .progress = &P->progress};
    STAGE(CM_STAGE_REPAIR, cm_stage_repair(&inr, P->res, err));
    cm_result *res = P->res;
    STAGE(CM_STAGE_STATISTICS, cm_distortion_compute(P->faces.pos, res->tri, res->nf, res->uv, res->face_qc, st, err));
    st->boundary_self_intersections = cm_boundary_self_intersections(res->uv, res->boundary_loop, res->n_boundary);
    if ((s = spread_if_crowded(P, err)) != CM_OK) return s;
    if ((s = refuse_folded(P, err)) != CM_OK) return s;
    if (P->opts.normalize) cm_result_normalize(res);
    return CM_OK;
}

cm_status cm_parameterize(const cm_mesh *mesh, const cm_options *opts,
                          cm_result **out, cm_error *err)
{
    pipeline P;
    memset(&P, 0, sizeof P);
    *out = NULL;
    cm_error_clear(err);
    if (!mesh) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "no mesh");
    P.mesh = mesh;
    if (opts) P.opts = *opts;
    P.progress.fn = P.opts.progress;
    P.progress.user = P.opts.progress_user;
    cm_status s = check_options(&P.opts, err);
    if (s != CM_OK) return s;
    double t_start = cm_now();
    P.res = calloc(1, sizeof *P.res);
    if (!P.res) return NOMEM();
    stats_defaults(&P.res->stats);
    s = run_stages(&P, err);
    if (s == CM_OK) {
        P.res->stats.time_total = cm_now() - t_start;
        *out = P.res;
        P.res = NULL;
    }
    pipeline_free(&P);
    return s;
}
