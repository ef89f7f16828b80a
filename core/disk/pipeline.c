/* pipeline.c - cm_parameterize(): the stages in order, with timing,
 * progress and cancellation, and the assembly of the result.
 *
 *   topology  -> validate the input as a disk (topology.c)
 *   boundary  -> rows of the angle QP per vertex (boundary.c)
 *   stage 0   -> bridge splits (bridges.c, also in the output), intrinsic
 *                Delaunay triangulation (intrinsic.c)
 *   stage 1   -> angles (angles.c, paper 2.3)
 *   stage 2   -> radii (newton.c on energy.c, paper 2.1 and 2.4)
 *   stage 3   -> layout (layout.c, paper 2.5), then the disk map (disk.c),
 *                then the interior vertices on the input's faces (harmonic.c)
 *   repair    -> input faces that flip between the solved vertex UVs (repair.c)
 *   statistics-> distortion on the input's own faces (distortion.c)
 */
#include "angles.h"
#include "boundary.h"
#include "bridges.h"
#include "disk.h"
#include "ears.h"
#include "harmonic.h"
#include "distortion.h"
#include "circlemap_error.h"
#include "intrinsic.h"
#include "layout.h"
#include "mesh.h"
#include "newton.h"
#include "progress.h"
#include "repair.h"
#include "result.h"
#include "spread.h"
#include "topology.h"
#include "tri.h"
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

void cm_result_free(cm_result *r)
{
    if (!r) return;
    free(r->uv);
    free(r->tri);
    free(r->tri_src);
    free(r->split_parents);
    free(r->face_qc);
    free(r->boundary_loop);
    free(r);
}

const double *cm_result_uv(const cm_result *r) { return r->uv; }
size_t cm_result_vertex_count(const cm_result *r) { return (size_t)r->nv; }
const int32_t *cm_result_triangles(const cm_result *r) { return r->tri; }
size_t cm_result_triangle_count(const cm_result *r) { return (size_t)r->nf; }
const int32_t *cm_result_split_parents(const cm_result *r) { return r->split_parents; }
const double *cm_result_face_qc(const cm_result *r) { return r->face_qc; }
const cm_stats *cm_result_stats(const cm_result *r) { return &r->stats; }
const int32_t *cm_result_boundary_loop(const cm_result *r, size_t *n)
{
    *n = (size_t)r->n_boundary;
    return r->boundary_loop;
}

/* Log circumradius of a face from its lengths: R = abc / (4 area). */
static double log_circumradius(double a, double b, double c)
{
    double p = (a + b + c) * (-a + b + c) * (a - b + c) * (a + b - c);
    return log(a) + log(b) + log(c) - 0.5 * log(p > 0 ? p : 1e-300);
}

/* Working state of one run; everything is freed in one place. */
typedef struct run {
    const cm_mesh *mesh;
    cm_options opts;
    cm_progress progress;
    cm_topology *topo;
    cm_boundary_plan *plan;
    cm_tri *t;
    int32_t *out_tri;          /* 3*(nf + 2 n_splits): the input's faces with the plan's
                                  splits, numbered as the solver's before the removal */
    int32_t *out_src;          /* nf + 2 n_splits: input face of each */
    uint8_t *keep_two, *vrow_kind, *on_line, *in_layout, *fixed;
    double *vrow_target, *alpha, *alpha_hat, *theta, *rho, *uv_t, *pos_out;
    cm_sparse *hessian;   /* Newton's final Hessian, for the layout fit; freed after it */
    double *uv_nat;            /* disk: the natural map's UVs per input vertex */
    cm_ear_cut *cuts;          /* sharp ears cut out of the solver (ears.h) */
    int32_t n_cuts;
    pthread_t prep_thread;     /* cm_newton_prepare while the angle QP runs, then
                                  cm_harmonic_create while Newton runs */
    int prep_running;
    int prep_phase;            /* 0: Newton's analysis, 1: the harmonic factorization */
    cm_sparse *prep;           /* its result (NULL if it failed: Newton analyses itself) */
    cm_harmonic *harm;         /* the input's cotan Laplacian, factored (same thread) */
    cm_status harm_status;     /* its creation's status, and error */
    cm_error harm_err;
    uint8_t *harm_fixed;       /* its fixed vertices: the boundary loop */
    cm_result *res;
} run;

/* The Newton Hessian's analysis depends on the triangulation only, and
 * the harmonic interior's factorization on the 3D mesh only, so they run on
 * the second core: the analysis during the angle QP (which, like it, only
 * reads R->t; on 1.1M faces it took 1.5 s of Newton's 7), the harmonic
 * factorization (1.1 s at 363K faces) during Newton and the layout, which
 * only read R->out_tri and R->pos_out as it does. Not during the QP: its
 * factor (~450 MB at 1.1M faces) on top of the QP's peak took the whole
 * run from 1.39 to 1.85 GB there; after the QP, 1.39 -> ~1.6 GB (measured,
 * see the README). */
#define PREPARE_MIN_FACES 50000 /* Newton: below, the analysis costs less than a thread is worth */

static void *prepare_main(void *arg)
{
    run *R = arg;
    cm_error e;
    memset(&e, 0, sizeof e);
    if (R->prep_phase == 0 && cm_newton_prepare(R->t, &R->prep, &e) != CM_OK) R->prep = NULL;
    if (R->prep_phase == 1)
        R->harm_status = cm_harmonic_create(R->pos_out, R->res->nv, R->out_tri, R->res->nf,
                                            R->harm_fixed, &R->harm, &R->harm_err);
    return NULL;
}

static void prepare_join(run *R)
{
    if (!R->prep_running) return;
    pthread_join(R->prep_thread, NULL);
    R->prep_running = 0;
}

static void run_free(run *R)
{
    prepare_join(R);
    cm_sparse_free(R->prep);
    cm_harmonic_free(R->harm);
    free(R->harm_fixed);
    cm_topology_free(R->topo);
    cm_boundary_plan_free(R->plan);
    cm_tri_free(R->t);
    free(R->out_tri); free(R->out_src);
    free(R->keep_two); free(R->vrow_kind); free(R->on_line); free(R->in_layout); free(R->fixed);
    free(R->vrow_target); free(R->alpha); free(R->alpha_hat); free(R->theta); free(R->rho);
    free(R->uv_t); free(R->pos_out); free(R->uv_nat); free(R->cuts);
    cm_sparse_free(R->hessian);
    cm_result_free(R->res);
}

#define NOMEM() cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory")
#define CANCELED(stage) cm_fail(err, CM_ERR_CANCELED, 0, -1, "canceled during %s", cm_stage_name(stage))

/* Row kind of a vertex the splits added to t: interior (2 pi), or on the
 * boundary (a split of the edge opposite the disk's removed vertex) bounded
 * like the removed vertex's other neighbours (at most pi). */
static cm_status rows_for_new_vertices(run *R, int32_t from, cm_error *err)
{
    cm_tri *t = R->t;
    uint8_t *kind = realloc(R->vrow_kind, (size_t)t->nv + 1);
    if (kind) R->vrow_kind = kind;
    double *target = realloc(R->vrow_target, ((size_t)t->nv + 1) * sizeof *target);
    if (target) R->vrow_target = target;
    uint8_t *keep = realloc(R->keep_two, (size_t)t->nv + 1);
    if (keep) R->keep_two = keep;
    uint8_t *on_bdy = calloc((size_t)t->nv + 1, 1);
    if (!kind || !target || !keep || !on_bdy) { free(on_bdy); return NOMEM(); }
    for (int32_t h = 0; h < 3 * t->nf; h++)
        if (t->twin[h] < 0) on_bdy[t->tri[h]] = 1;
    for (int32_t v = from; v < t->nv; v++) {
        R->vrow_kind[v] = on_bdy[v] ? CM_VROW_AT_MOST : CM_VROW_EQUAL;
        R->vrow_target[v] = on_bdy[v] ? M_PI : 2 * M_PI;
        R->keep_two[v] = 0;
    }
    free(on_bdy);
    return CM_OK;
}

/* Build the solver triangulation from the input, split the plan's bridges
 * (keeping a copy of the split faces for the output), remove the disk's
 * vertex, flip to intrinsic Delaunay, and split the bridges the flips made
 * (solver only: they are not input edges). */
static cm_status stage_intrinsic(run *R, cm_error *err)
{
    const cm_mesh *m = R->mesh;
    cm_stats *st = &R->res->stats;
    int32_t ns = R->plan->n_splits;
    R->t = cm_tri_create(m->nv, m->nf, m->nv + ns + 1, m->nf + 2 * ns + 1);
    if (!R->t) return NOMEM();
    cm_tri *t = R->t;
    memcpy(t->tri, m->tri, 3 * (size_t)m->nf * sizeof *t->tri);
    memcpy(t->twin, R->topo->twin, 3 * (size_t)m->nf * sizeof *t->twin);
    for (int32_t h = 0; h < 3 * m->nf; h++)
        t->len[h] = cm_dist3(m->pos + 3 * (size_t)t->tri[h], m->pos + 3 * (size_t)t->tri[cm_next(h)]);
    st->nondelaunay_edges_input = cm_intrinsic_count_nondelaunay(t, 1e-12);

    /* Bridges first, so that the solver's faces and the output's are the
     * same (same numbering; new vertex k is nv + k in both). */
    size_t nfo = (size_t)m->nf + 2 * (size_t)ns;
    R->out_src = malloc((nfo + 1) * sizeof *R->out_src);
    int32_t *he = malloc(((size_t)ns + 1) * sizeof *he);
    if (!R->out_src || !he) { free(he); return NOMEM(); }
    for (int32_t f = 0; f < m->nf; f++) R->out_src[f] = f;
    if (ns) memcpy(he, R->plan->splits, (size_t)ns * sizeof *he);
    cm_status s = cm_bridges_split(t, he, ns, R->out_src, err);
    free(he);
    if (s != CM_OK) return s;
    if ((size_t)t->nf != nfo || t->nv != m->nv + ns)
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "bridge splits made %d faces, %d vertices (expected %zu, %d)",
                       (int)t->nf, (int)t->nv, nfo, (int)(m->nv + ns));
    R->out_tri = malloc(3 * nfo * sizeof *R->out_tri);
    if (!R->out_tri) return NOMEM();
    memcpy(R->out_tri, t->tri, 3 * nfo * sizeof *R->out_tri);

    if (R->plan->removed_vertex >= 0 &&
        (s = cm_disk_remove_vertex(t, R->plan->removed_vertex, err)) != CM_OK)
        return s;

    R->vrow_kind = malloc((size_t)m->nv + 1);
    R->vrow_target = malloc(((size_t)m->nv + 1) * sizeof *R->vrow_target);
    R->keep_two = malloc((size_t)m->nv + 1);
    if (!R->vrow_kind || !R->vrow_target || !R->keep_two) return NOMEM();
    memcpy(R->vrow_kind, R->plan->vrow_kind, (size_t)m->nv);
    memcpy(R->vrow_target, R->plan->vrow_target, (size_t)m->nv * sizeof *R->vrow_target);
    memcpy(R->keep_two, R->plan->keep_two, (size_t)m->nv);
    if ((s = rows_for_new_vertices(R, m->nv, err)) != CM_OK) return s;
    /* Sharp vertices on straight sides leave the solver (ears.h). */
    if (R->opts.boundary != CM_BOUNDARY_NATURAL) {
        if ((s = cm_ears_cut(t, R->vrow_kind, R->vrow_target, CM_EAR_CUT_ANGLE, &R->cuts, &R->n_cuts,
                             err)) != CM_OK)
            return s;
        for (int32_t k = 0; k < R->n_cuts; k++) { /* in no face of the solver's */
            R->vrow_kind[R->cuts[k].v] = CM_VROW_NONE;
            R->keep_two[R->cuts[k].v] = 0;
        }
    }
    st->ears_cut = R->n_cuts;

    if (R->opts.triangulation == CM_TRIANGULATION_INTRINSIC_DELAUNAY) {
        cm_intrinsic_report rep;
        memset(&rep, 0, sizeof rep);
        if ((s = cm_intrinsic_delaunay(t, R->keep_two, &R->progress, &rep, err)) != CM_OK) return s;
        st->intrinsic_flips = rep.flips;
        st->intrinsic_flips_skipped = rep.skipped;
        /* A flip can join two boundary vertices across a straight run
         * (keep_two only stops it from making an ear): split those too. */
        if (R->opts.boundary != CM_BOUNDARY_NATURAL) {
            int32_t *more = NULL, nmore = 0, nv0 = t->nv;
            s = cm_bridges_find(t->tri, t->twin, t->nf, t->nv, R->vrow_kind, R->vrow_target, -1,
                                R->plan->bridge_slack, &more, &nmore, err);
            if (s == CM_OK) s = cm_bridges_split(t, more, nmore, NULL, err);
            free(more);
            if (s != CM_OK) return s;
            if ((s = rows_for_new_vertices(R, nv0, err)) != CM_OK) return s;
        }
    }
    st->intrinsic_splits = t->nv - m->nv;
    return CM_OK;
}

/* Disk targets (paper 2.3.1 with a better objective): the QP for the
 * straight-line polygon asks for angles close to the mesh's, but next to the
 * removed vertex r the polygon's coherent angles differ a lot from the
 * surface's (the polygon is the disk inverted about r), and the 3D angles
 * there made the QP fold or become infeasible. So the targets are the corner
 * angles of the natural map inverted about r: the natural map is conformal,
 * inversion is conformal, and the two pictures differ by a conformal map that
 * is smooth up to r, so these angles are what the polygon should have, to
 * first order. A face that comes out flipped or degenerate in the inverted
 * picture keeps its own angles. */
static void disk_target_angles(run *R)
{
    cm_tri *t = R->t;
    const double *c = R->uv_nat + 2 * (size_t)R->plan->removed_vertex;
    double *w = malloc(2 * (size_t)t->nv * sizeof *w);
    if (!w) return; /* keep the surface's angles */
    for (int32_t v = 0; v < t->nv; v++) {
        double x, y;
        if (v < R->mesh->nv) {
            x = R->uv_nat[2 * v]; y = R->uv_nat[2 * v + 1];
        } else { /* a split vertex: along its input edge */
            int32_t a = t->split_a[v], b = t->split_b[v];
            double s = t->split_t[v];
            x = (1 - s) * R->uv_nat[2 * a] + s * R->uv_nat[2 * b];
            y = (1 - s) * R->uv_nat[2 * a + 1] + s * R->uv_nat[2 * b + 1];
        }
        double dx = x - c[0], dy = y - c[1], d2 = dx * dx + dy * dy;
        w[2 * v] = d2 > 0 ? dx / d2 : 0;
        w[2 * v + 1] = d2 > 0 ? -dy / d2 : 0; /* conjugate: keep the orientation */
    }
    for (int32_t f = 0; f < t->nf; f++) {
        const int32_t *q = t->tri + 3 * (size_t)f;
        const double *a = w + 2 * q[0], *b = w + 2 * q[1], *d = w + 2 * q[2];
        double area = (b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]);
        double l[3];
        for (int i = 0; i < 3; i++) {
            const double *p0 = w + 2 * q[i], *p1 = w + 2 * q[(i + 1) % 3];
            l[i] = hypot(p1[0] - p0[0], p1[1] - p0[1]);
        }
        double lmax = fmax(l[0], fmax(l[1], l[2]));
        if (!(area > 1e-12 * lmax * lmax)) continue;
        double ang[3];
        int ok = 1;
        for (int i = 0; i < 3; i++) {
            ang[i] = cm_angle_from_lengths(l[i], l[(i + 1) % 3], l[(i + 2) % 3]);
            if (!(ang[i] > 1e-6)) ok = 0;
        }
        if (ok)
            for (int i = 0; i < 3; i++) R->alpha[3 * f + i] = ang[i];
    }
    free(w);
}

/* Relative positivity margin for prescribed boundaries: a corner may shrink
 * to a quarter of its target, not to angle_margin. Straightening a ragged
 * cut (spot-ballcut, bunny-bottomcut: boundary vertices alternating between
 * 35 and 330 degrees) drove corners next to it to the 1e-3 margin, and the
 * circle pattern then crowded whole runs of the boundary into a point below
 * double precision (log circumradii spanning 35-78). Measured, QC mean / p99 /
 * max and failures: with 1/4 capped at 0.3 rad, spot-ballcut's rectangle
 * 1.19 / 2.64 / 11.9 (was 25 collapsed faces) and disk 1.25 / 2.96 / 61 (50
 * collapsed), bunny-bottomcut's rectangle succeeds; camelhead, lilium,
 * inspired_mesh, bump-domain and grid are unchanged to four digits, snail
 * and alligator's QC max fall (19.7 -> 8.7, 8.3 -> 5.6). A global margin of
 * 0.05-0.2 rad also fixed spot-ballcut but raised camelhead's QC max 27 ->
 * 245 (its slivers were held up); ratio 0.35 made spot-ballcut's rectangle
 * infeasible, so an infeasible QP is solved again with angle_margin alone.
 * Natural maps keep the plain margin (no corner of theirs reaches it). */
#define RELATIVE_MARGIN 0.25
#define RELATIVE_MARGIN_CAP 0.3 /* radians */

static cm_status stage_angles(run *R, cm_error *err)
{
    cm_tri *t = R->t;
    cm_stats *st = &R->res->stats;
    size_t nh = 3 * (size_t)t->nf;
    R->alpha = malloc(nh * sizeof *R->alpha);
    R->alpha_hat = malloc(nh * sizeof *R->alpha_hat);
    R->theta = malloc(nh * sizeof *R->theta);
    if (!R->alpha || !R->alpha_hat || !R->theta) return NOMEM();
    cm_tri_corner_angles(t, R->alpha);
    if (R->uv_nat) disk_target_angles(R);
    cm_angle_params ap;
    memset(&ap, 0, sizeof ap);
    ap.max_iterations = R->opts.max_qp_iterations;
    ap.unweighted = R->opts.unweighted_angles;
    ap.angle_margin = R->opts.angle_margin;
    /* Delaunay margin 1e-4 rad, measured: with 1e-3 a random planar
     * Delaunay mesh with one near-cocircular edge no longer mapped to itself
     * (error 1e-5 of its diameter); with 1e-5 Newton needed 2-3 times the
     * iterations (camelhead 19, bunny-bottomcut 30: sharper kinks) and the
     * layout residual grew 20-fold; the QC figures are the same for all
     * three. */
    ap.theta_margin = R->opts.theta_margin > 0 ? R->opts.theta_margin : 1e-4;
    /* Prescribed boundaries: every corner keeps at least a quarter of its
     * target (at most 0.3 rad is asked), see RELATIVE_MARGIN. */
    double *cmargin = NULL;
    if (R->opts.boundary != CM_BOUNDARY_NATURAL) {
        double am = ap.angle_margin > 0 ? ap.angle_margin : CM_DEFAULT_ANGLE_MARGIN;
        cmargin = malloc(nh * sizeof *cmargin);
        if (!cmargin) return NOMEM();
        for (size_t h = 0; h < nh; h++)
            cmargin[h] = fmax(am, fmin(RELATIVE_MARGIN_CAP, RELATIVE_MARGIN * R->alpha[h]));
        ap.corner_margin = cmargin;
    }
    cm_angle_report rep;
    memset(&rep, 0, sizeof rep);
    cm_status s = cm_angles_solve(t, R->alpha, R->vrow_kind, R->vrow_target, &ap, &R->progress,
                                  R->alpha_hat, R->theta, &rep, err);
    st->qp_relative_margin = cmargin ? RELATIVE_MARGIN : 0;
    if (s == CM_ERR_INFEASIBLE && cmargin) { /* the plain margin is a weaker bound */
        ap.corner_margin = NULL;
        memset(&rep, 0, sizeof rep);
        cm_error_clear(err);
        s = cm_angles_solve(t, R->alpha, R->vrow_kind, R->vrow_target, &ap, &R->progress,
                            R->alpha_hat, R->theta, &rep, err);
        st->qp_relative_margin = 0;
    }
    free(cmargin);
    st->qp_iterations = rep.iterations;
    st->qp_method = rep.method;
    st->qp_factorizations = rep.factorizations;
    st->qp_primal_residual = rep.primal_residual;
    st->qp_dual_residual = rep.dual_residual;
    st->qp_gap = rep.gap;
    st->qp_objective = rep.objective;
    st->qp_active_positivity = rep.active_positivity;
    st->qp_active_delaunay = rep.active_delaunay;
    st->qp_active_boundary = rep.active_boundary;
    st->qp_angle_margin = rep.angle_margin;
    st->qp_theta_margin = rep.theta_margin;
    st->theta_min = rep.theta_min;
    st->theta_max = rep.theta_max;
    return s;
}

static cm_status stage_energy(run *R, cm_error *err)
{
    cm_tri *t = R->t;
    cm_stats *st = &R->res->stats;
    R->rho = malloc(((size_t)t->nf + 1) * sizeof *R->rho);
    if (!R->rho) return NOMEM();
    for (int32_t f = 0; f < t->nf; f++)
        R->rho[f] = log_circumradius(t->len[3 * f], t->len[3 * f + 1], t->len[3 * f + 2]);
    cm_newton_params np;
    memset(&np, 0, sizeof np);
    np.max_iterations = R->opts.max_newton_iterations;
    np.keep_hessian = 1; /* the layout's least-squares fit reuses its factor */
    np.start_angles = R->alpha_hat; /* theta came from them: the sine-law start */
    np.prepared = R->prep;          /* Newton owns it now */
    R->prep = NULL;
    cm_newton_report rep;
    memset(&rep, 0, sizeof rep);
    cm_status s = cm_newton_solve(t, R->theta, R->rho, &np, &R->progress, &rep, err);
    st->newton_iterations = rep.iterations;
    st->newton_phase1_iterations = rep.phase1_iterations;
    st->newton_merged_faces = rep.merged_faces;
    st->newton_gradient_norm = rep.gradient_norm;
    st->newton_floor = rep.floor;
    st->newton_factorizations = rep.factorizations;
    R->hessian = rep.hessian;
    return s;
}

static cm_status stage_layout(run *R, cm_error *err)
{
    cm_tri *t = R->t;
    cm_stats *st = &R->res->stats;
    R->uv_t = calloc(2 * (size_t)t->nv, sizeof *R->uv_t);
    if (!R->uv_t) return NOMEM();
    cm_layout_report lrep;
    cm_status s = cm_layout_run(t, R->theta, R->rho, &R->hessian, R->uv_t, &lrep, err); /* frees it */
    st->layout_residual = lrep.residual;
    st->layout_traversal_residual = lrep.traversal_residual;
    st->layout_roundoff_floor = lrep.roundoff_floor;
    st->layout_least_squares = lrep.least_squares;
    if (s != CM_OK) return s;
    cm_ears_place(t, R->out_tri, R->mesh->nf + 2 * R->plan->n_splits, R->mesh->pos, R->cuts,
                  R->n_cuts, R->uv_t);
    if (R->plan->removed_vertex >= 0) {
        R->on_line = calloc((size_t)t->nv, 1);
        R->in_layout = calloc((size_t)t->nv, 1);
        if (!R->on_line || !R->in_layout) return NOMEM();
        for (int32_t h = 0; h < 3 * t->nf; h++) R->in_layout[t->tri[h]] = 1;
        for (int32_t k = 0; k < R->n_cuts; k++) R->in_layout[R->cuts[k].v] = 1;
        for (int32_t v = 0; v < R->mesh->nv; v++)
            /* Every original boundary vertex but r: the straight ones, and
             * r's two boundary neighbours, which end the straight run. */
            R->on_line[v] = R->topo->is_boundary[v] && v != R->plan->removed_vertex;
        double circle_res = 0;
        s = cm_disk_transform(R->uv_t, t->nv, R->on_line, R->in_layout, R->plan->removed_vertex,
                              R->plan->center_vertex, &circle_res, err);
        if (s != CM_OK) return s;
    }
    return CM_OK;
}

/* Output vertex and face counts and 3D positions: the input's, with the
 * plan's bridges split as in the solver (stage_intrinsic kept those faces);
 * a split vertex sits at the 3D midpoint of its edge. */
static cm_status output_positions(run *R, cm_error *err)
{
    const cm_mesh *m = R->mesh;
    cm_result *res = R->res;
    int32_t n_split = R->plan->n_splits;
    res->nv = m->nv + n_split;
    res->nf = m->nf + 2 * n_split;
    R->pos_out = malloc(3 * (size_t)res->nv * sizeof *R->pos_out);
    if (!R->pos_out) return NOMEM();
    memcpy(R->pos_out, m->pos, 3 * (size_t)m->nv * sizeof *R->pos_out);
    for (int32_t k = 0; k < n_split; k++) {
        int32_t mv = m->nv + k;
        int32_t p = R->t->split_a[mv], q = R->t->split_b[mv];
        if (p < 0 || p >= m->nv || q < 0 || q >= m->nv)
            return cm_fail(err, CM_ERR_INTERNAL, 0, k, "split vertex %d has parents %d, %d", (int)mv, (int)p, (int)q);
        for (int c = 0; c < 3; c++)
            R->pos_out[3 * (size_t)mv + c] = 0.5 * (m->pos[3 * (size_t)p + c] + m->pos[3 * (size_t)q + c]);
    }
    return CM_OK;
}

/* Output UVs, triangles and boundary (output_positions did the counts and
 * positions); a split vertex takes the solver's UV. */
static cm_status assemble(run *R, cm_error *err)
{
    const cm_mesh *m = R->mesh;
    cm_result *res = R->res;
    int32_t n_split = R->plan->n_splits;
    res->uv = calloc(2 * (size_t)res->nv, sizeof *res->uv);
    res->tri = malloc(3 * (size_t)res->nf * sizeof *res->tri);
    res->tri_src = malloc((size_t)res->nf * sizeof *res->tri_src);
    res->face_qc = malloc((size_t)res->nf * sizeof *res->face_qc);
    res->boundary_loop = malloc(((size_t)R->topo->n_boundary + 1) * sizeof *res->boundary_loop);
    if (n_split) res->split_parents = malloc(2 * (size_t)n_split * sizeof *res->split_parents);
    if (!res->uv || !res->tri || !res->tri_src || !res->face_qc || !res->boundary_loop ||
        (n_split && !res->split_parents))
        return NOMEM();
    for (int32_t v = 0; v < m->nv; v++) {
        int32_t rep = m->weld_rep ? m->weld_rep[v] : v;
        res->uv[2 * v] = R->uv_t[2 * rep];
        res->uv[2 * v + 1] = R->uv_t[2 * rep + 1];
    }
    memcpy(res->tri, R->out_tri, 3 * (size_t)res->nf * sizeof *res->tri);
    memcpy(res->tri_src, R->out_src, (size_t)res->nf * sizeof *res->tri_src);
    for (int32_t k = 0; k < n_split; k++) {
        int32_t mv = m->nv + k;
        res->split_parents[2 * k] = R->t->split_a[mv];
        res->split_parents[2 * k + 1] = R->t->split_b[mv];
        res->uv[2 * mv] = R->uv_t[2 * mv];
        res->uv[2 * mv + 1] = R->uv_t[2 * mv + 1];
    }
    memcpy(res->boundary_loop, R->topo->boundary_loop, (size_t)R->topo->n_boundary * sizeof *res->boundary_loop);
    res->n_boundary = R->topo->n_boundary;
    /* The layout's orientation follows the input's; the disk map conjugates.
     * Make the majority of faces positive (cm_uv_orientation). */
    if (cm_uv_orientation(res->uv, res->tri, res->nf) < 0)
        for (int32_t v = 0; v < res->nv; v++) res->uv[2 * v] = -res->uv[2 * v];
    return CM_OK;
}

/* Welded duplicates (in no face) take their representative's UV again
 * after a stage that moved vertices of res->uv. */
static void copy_welded(run *R)
{
    const int32_t *weld = R->mesh->weld_rep;
    double *uv = R->res->uv;
    if (!weld) return;
    for (int32_t v = 0; v < R->mesh->nv; v++)
        if (weld[v] != v) {
            uv[2 * v] = uv[2 * weld[v]];
            uv[2 * v + 1] = uv[2 * weld[v] + 1];
        }
}

/* The circle pattern's boundary with the interior cotan-harmonic on the
 * input's faces (harmonic.h), unless the options ask for the circle
 * pattern's own vertices or (auto, prescribed boundary) those are no
 * worse. Welded duplicates (in no face) copy their representative's UV
 * again. */
static cm_status stage_interior(run *R, cm_error *err)
{
    cm_result *res = R->res;
    cm_stats *st = &res->stats;
    st->interior_harmonic_bad = -1;
    if (!R->harm_fixed) return CM_OK;   /* the circle pattern's vertices asked for */
    prepare_join(R);
    cm_status s = R->harm_status;
    if (s != CM_OK) {
        *err = R->harm_err;
        return s;
    }
    if (!R->harm && (s = cm_harmonic_create(R->pos_out, res->nv, res->tri, res->nf, R->harm_fixed,
                                            &R->harm, err)) != CM_OK)
        return s;   /* the thread did not start */
    /* auto with a prescribed boundary: the harmonic interior only where it is
     * no worse in QC mean, p99 and max than the circle pattern's vertices.
     * Measured (circle -> harmonic): natural better on every shared mesh
     * (bunny-bottomcut 1.1257 / 1.688 / 4.16 -> 1.1196 / 1.584 / 2.16), so
     * it is taken there unless it folds; prescribed boundaries mixed:
     * camelhead's disk 1.0784 / 1.294 / 27.7 -> 1.0782 / 1.275 / 5.98 and
     * rectangle 1.0815 / 1.347 / 26.6 -> 1.0809 / 1.324 / 5.97, lilium's disk
     * max 1.68 -> 1.12, but alligator's rectangle 1.169 / 2.262 / 5.55 ->
     * 1.195 / 2.964 / 9.45 and grid's disk p99 2.50 -> 2.76: at corners
     * and in crowded parts the circle pattern can do better than a harmonic
     * fill between its boundary vertices. */
    int compare = R->opts.interior == CM_INTERIOR_AUTO && R->opts.boundary != CM_BOUNDARY_NATURAL;
    double *uv_circle = NULL;
    if (compare) {
        uv_circle = malloc(2 * (size_t)res->nv * sizeof *uv_circle);
        if (!uv_circle) return NOMEM();
        memcpy(uv_circle, res->uv, 2 * (size_t)res->nv * sizeof *uv_circle);
    }
    cm_harmonic_report rep;
    s = cm_harmonic_apply(R->harm, res->tri, res->nf, res->uv, &rep, err);
    cm_harmonic_free(R->harm);
    R->harm = NULL;
    if (s == CM_OK && compare && rep.used) {
        cm_stats hq, cq;
        memset(&hq, 0, sizeof hq);
        memset(&cq, 0, sizeof cq);
        /* res->face_qc is scratch until the statistics stage */
        s = cm_distortion_compute(R->pos_out, res->tri, res->nf, res->uv, res->face_qc, &hq, err);
        if (s == CM_OK)
            s = cm_distortion_compute(R->pos_out, res->tri, res->nf, uv_circle, res->face_qc, &cq, err);
        if (s == CM_OK && !(hq.qc_mean <= cq.qc_mean && hq.qc_p99 <= cq.qc_p99 && hq.qc_max <= cq.qc_max)) {
            memcpy(res->uv, uv_circle, 2 * (size_t)res->nv * sizeof *res->uv);
            rep.used = 0;
        }
    }
    free(uv_circle);
    if (s != CM_OK) return s;
    st->interior_harmonic = rep.used;
    st->interior_harmonic_bad = rep.interior_vertices > 0 ? rep.bad_after : 0;
    st->interior_negative_weights = rep.negative_weights;
    st->interior_residual = rep.residual;
    if (rep.used) copy_welded(R);
    return CM_OK;
}

static cm_status stage_repair(run *R, cm_error *err)
{
    cm_result *res = R->res;
    cm_stats *st = &res->stats;
    /* Prescribed shapes keep their boundary vertices; natural may move them. */
    if (R->opts.boundary != CM_BOUNDARY_NATURAL) {
        R->fixed = calloc((size_t)res->nv, 1);
        if (!R->fixed) return NOMEM();
        for (int32_t i = 0; i < res->n_boundary; i++) R->fixed[res->boundary_loop[i]] = 1;
        if (R->plan->removed_vertex >= 0) R->fixed[R->plan->removed_vertex] = 1;
    }
    cm_repair_report rep;
    memset(&rep, 0, sizeof rep);
    cm_status s = cm_repair_flips_progress(R->pos_out, res->nv, res->tri, res->nf, R->fixed, res->uv,
                                           &R->progress, &rep, err);
    st->flipped_before_repair = rep.flipped_before;
    st->repaired_vertices = rep.moved_vertices;
    st->repair_budget_exhausted = rep.budget_exhausted;
    return s;
}

/* The crowding fallback (spread.h) for a disk or polygon map that still
 * has bad faces: the sides are straight between the corners (the vertices
 * whose prescribed turning is not 0), or the unit circle, held at the
 * removed vertex. */
static cm_status stage_spread(run *R, cm_error *err)
{
    cm_result *res = R->res;
    cm_stats *st = &res->stats;
    int disk = R->opts.boundary == CM_BOUNDARY_DISK;
    uint8_t *corner = calloc((size_t)res->nv + 1, 1);
    double *turning = disk ? NULL : calloc((size_t)res->nv + 1, sizeof *turning);
    if (!corner || (!disk && !turning)) {
        free(corner);
        return NOMEM();
    }
    for (int32_t i = 0; i < res->n_boundary; i++) {
        int32_t v = res->boundary_loop[i];
        corner[v] = disk ? v == R->plan->removed_vertex : fabs(R->plan->vrow_target[v] - M_PI) > 1e-12;
        if (turning) turning[v] = M_PI - R->plan->vrow_target[v];
    }
    if (disk && R->plan->removed_vertex < 0 && res->n_boundary > 0) corner[res->boundary_loop[0]] = 1;
    cm_spread_report rep;
    cm_status s = cm_spread_boundary(R->pos_out, res->nv, res->tri, res->nf, res->boundary_loop,
                                     res->n_boundary, corner, turning, disk, 0.0, 0.0, res->uv, &rep, err);
    free(corner);
    free(turning);
    st->spread_corners_redrawn = rep.corners_redrawn;
    st->spread_bad_before = rep.bad_before;
    st->spread_lambda = rep.lambda;
    st->spread_positive_weights = rep.positive_weights;
    st->spread_boundary_weight = rep.boundary_weight;
    if (s == CM_OK && rep.lambda > 0) copy_welded(R);
    return s;
}

static void normalize_uv(cm_result *res)
{
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (int32_t v = 0; v < res->nv; v++)
        for (int k = 0; k < 2; k++) {
            lo[k] = fmin(lo[k], res->uv[2 * v + k]);
            hi[k] = fmax(hi[k], res->uv[2 * v + k]);
        }
    double ext = fmax(hi[0] - lo[0], hi[1] - lo[1]);
    if (!(ext > 0)) return;
    for (int32_t v = 0; v < res->nv; v++)
        for (int k = 0; k < 2; k++) res->uv[2 * v + k] = (res->uv[2 * v + k] - lo[k]) / ext;
}

/* Run one stage with its timer and a cancellation check before it. */
#define STAGE(id, call)                                                       \
    do {                                                                      \
        if (cm_progress_tick(&R.progress, (id), 0.0)) { s = CANCELED(id); goto fail; } \
        double t0_ = cm_now();                                                \
        s = (call);                                                           \
        R.res->stats.time_stage[(id)] += cm_now() - t0_;                      \
        if (s != CM_OK) goto fail;                                            \
    } while (0)

cm_status cm_parameterize(const cm_mesh *mesh, const cm_options *opts,
                          cm_result **out, cm_error *err)
{
    run R;
    cm_status s;
    memset(&R, 0, sizeof R);
    *out = NULL;
    cm_error_clear(err);
    if (!mesh) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "no mesh");
    R.mesh = mesh;
    if (opts) R.opts = *opts;
    R.progress.fn = R.opts.progress;
    R.progress.user = R.opts.progress_user;
    if (R.opts.boundary < CM_BOUNDARY_NATURAL || R.opts.boundary > CM_BOUNDARY_DISK)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "unknown boundary kind %d", (int)R.opts.boundary);
    if (R.opts.interior < CM_INTERIOR_AUTO || R.opts.interior > CM_INTERIOR_CIRCLE)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "unknown interior %d", (int)R.opts.interior);
    if (R.opts.crowding != CM_CROWDING_SPREAD && R.opts.crowding != CM_CROWDING_REFUSE)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "unknown crowding %d", (int)R.opts.crowding);
    if (R.opts.triangulation != CM_TRIANGULATION_INTRINSIC_DELAUNAY &&
        R.opts.triangulation != CM_TRIANGULATION_INPUT)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "unknown triangulation %d", (int)R.opts.triangulation);
    double t_start = cm_now();
    R.res = calloc(1, sizeof *R.res);
    if (!R.res) return NOMEM();
    cm_stats *st = &R.res->stats;
    st->disk_center_vertex = st->disk_removed_vertex = -1;
    st->spread_bad_before = -1;
    for (int j = 0; j < 4; j++) st->corner_vertices[j] = -1;

    STAGE(CM_STAGE_TOPOLOGY, cm_topology_build(mesh, 1, &R.topo, err));
    STAGE(CM_STAGE_TOPOLOGY, cm_boundary_plan_create(mesh, R.topo, &R.opts, &R.plan, err));
    st->vertices = mesh->nv;
    st->triangles = mesh->nf;
    st->input_faces = mesh->input_faces ? mesh->input_faces : mesh->nf;
    st->polygons_triangulated = mesh->polygons_triangulated;
    st->welded_vertices = mesh->welded_vertices;
    st->unreferenced_vertices = R.topo->unreferenced - mesh->welded_vertices > 0
                                    ? R.topo->unreferenced - mesh->welded_vertices : 0;
    st->boundary_vertices = R.topo->n_boundary;
    for (int32_t i = 0; i < R.topo->n_boundary; i++)
        if (R.topo->face_count[R.topo->boundary_loop[i]] == 1) st->ears++;
    st->ears_split = R.plan->n_ear_splits;
    st->edges_split = R.plan->n_splits;
    st->disk_center_vertex = R.plan->center_vertex;
    st->disk_removed_vertex = R.plan->removed_vertex;
    for (int j = 0; j < 4; j++) st->corner_vertices[j] = R.plan->corners[j];

    if (R.plan->removed_vertex >= 0) {
        /* The disk's targets come from the natural map (disk_target_angles). */
        cm_options nat = R.opts;
        nat.boundary = CM_BOUNDARY_NATURAL;
        nat.corners = NULL;
        nat.corner_count = 0;
        nat.has_center = 0;
        nat.normalize = 0;
        nat.interior = CM_INTERIOR_CIRCLE;  /* the targets read the circle pattern's angles */
        cm_result *rn = NULL;
        if ((s = cm_parameterize(mesh, &nat, &rn, err)) != CM_OK) goto fail;
        R.uv_nat = rn->uv;
        rn->uv = NULL;
        for (int k = 0; k < CM_STAGE_COUNT; k++) st->time_stage[k] += rn->stats.time_stage[k];
        cm_result_free(rn);
    }
    STAGE(CM_STAGE_INTRINSIC, stage_intrinsic(&R, err));
    if ((s = output_positions(&R, err)) != CM_OK) goto fail;   /* no STAGE: progress stays monotonic */
    /* Every boundary but with --interior circle tries the harmonic interior
     * (stage_interior decides). */
    if (R.opts.interior != CM_INTERIOR_CIRCLE) {
        R.harm_fixed = calloc((size_t)R.res->nv + 1, 1);
        if (!R.harm_fixed) { s = NOMEM(); goto fail; }
        for (int32_t i = 0; i < R.topo->n_boundary; i++) R.harm_fixed[R.topo->boundary_loop[i]] = 1;
    }
    /* Newton's analysis is worth a thread only where it is a large part of the run. */
    if (R.t->nf >= PREPARE_MIN_FACES && pthread_create(&R.prep_thread, NULL, prepare_main, &R) == 0)
        R.prep_running = 1;
    STAGE(CM_STAGE_ANGLES, stage_angles(&R, err));
    prepare_join(&R);
    R.prep_phase = 1;
    if (R.harm_fixed && pthread_create(&R.prep_thread, NULL, prepare_main, &R) == 0)
        R.prep_running = 1;
    STAGE(CM_STAGE_ENERGY, stage_energy(&R, err));
    STAGE(CM_STAGE_LAYOUT, stage_layout(&R, err));
    STAGE(CM_STAGE_LAYOUT, assemble(&R, err));
    STAGE(CM_STAGE_LAYOUT, stage_interior(&R, err));
    STAGE(CM_STAGE_REPAIR, stage_repair(&R, err));
    STAGE(CM_STAGE_STATISTICS, cm_distortion_compute(R.pos_out, R.res->tri, R.res->nf, R.res->uv,
                                                     R.res->face_qc, st, err));
    st->boundary_self_intersections =
        cm_boundary_self_intersections(R.res->uv, R.res->boundary_loop, R.res->n_boundary);
    /* Crowded below double precision (a disk or polygon of a mesh with long
     * protrusions or a ragged cut): the least spread of the boundary that
     * gives a valid map, unless refused. */
    if ((st->flipped_faces > 0 || st->collapsed_faces > 0) && R.opts.crowding == CM_CROWDING_SPREAD &&
        (R.opts.boundary == CM_BOUNDARY_DISK || R.opts.boundary == CM_BOUNDARY_RECTANGLE ||
         R.opts.boundary == CM_BOUNDARY_POLYGON)) {
        /* timed as the repair it extends; no STAGE: progress stays monotonic */
        double t0 = cm_now();
        s = stage_spread(&R, err);
        if (s == CM_OK && st->spread_lambda > 0)
            s = cm_distortion_compute(R.pos_out, R.res->tri, R.res->nf, R.res->uv, R.res->face_qc, st, err);
        st->time_stage[CM_STAGE_REPAIR] += cm_now() - t0;
        if (s != CM_OK) goto fail;
        st->boundary_self_intersections =
            cm_boundary_self_intersections(R.res->uv, R.res->boundary_loop, R.res->n_boundary);
    }
    /* A folded map is not a parameterization: refuse it unless asked to
     * keep it (on crowded disk/rectangle maps of ragged meshes, see the
     * README's known limitations, the repair cannot always unfold). */
    if ((st->flipped_faces > 0 || st->collapsed_faces > 0) && !R.opts.keep_folded) {
        double lo = INFINITY, hi = -INFINITY;
        for (int32_t f = 0; f < R.t->nf; f++) { lo = fmin(lo, R.rho[f]); hi = fmax(hi, R.rho[f]); }
        const char *spread = st->spread_bad_before >= 0 ? " and boundary spreading (its best try left faces bad)" : "";
        s = cm_fail(err, CM_ERR_FOLDED, 0, -1,
                    "the %s map folds or crowds: %lld flipped faces and %lld faces smaller than "
                    "the rounding error of their UV coordinates (collapsed) of %lld remain after "
                    "repair%s (conformal crowding: log circumradii span %.3g; the natural boundary "
                    "avoids this); keep_folded / --keep-folded returns the map anyway",
                    cm_boundary_name(R.opts.boundary), (long long)st->flipped_faces,
                    (long long)st->collapsed_faces, (long long)R.res->nf, spread, hi - lo);
        goto fail;
    }
    if (R.opts.normalize) normalize_uv(R.res);
    st->time_total = cm_now() - t_start;
    *out = R.res;
    R.res = NULL;
    run_free(&R);
    return CM_OK;
fail:
    run_free(&R);
    return s;
}
