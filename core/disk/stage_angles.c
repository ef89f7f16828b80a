/* stage_angles.c - stage 1 of cm_parameterize: the angles of the circle
 * pattern (paper 2.3) from the angle QP (angles.c).
 *
 * The targets are the solver triangulation's own corner angles, except for
 * the disk, whose targets come from its natural map (disk_target_angles).
 * Prescribed boundaries ask every corner to keep a share of its target
 * (RELATIVE_MARGIN); a QP that is infeasible with it is solved again with
 * the plain margin. The targets and margins are the stage's own scratch:
 * only the solution, alpha_hat and theta, leaves it.
 */
#include "pipeline_stages.h"
#include "angles.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NOMEM() cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory")

void cm_angles_out_free(cm_angles_out *o)
{
    if (!o) return;
    free(o->alpha_hat);
    free(o->theta);
    memset(o, 0, sizeof *o);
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
static void disk_target_angles(const cm_angles_in *in, double *alpha)
{
    const cm_tri *t = in->t;
    const double *uv_nat = in->uv_nat;
    const double *c = uv_nat + 2 * (size_t)in->removed_vertex;
    double *w = malloc(2 * (size_t)t->nv * sizeof *w);
    if (!w) return; /* keep the surface's angles */
    for (int32_t v = 0; v < t->nv; v++) {
        double x, y;
        if (v < in->input_nv) {
            x = uv_nat[2 * v]; y = uv_nat[2 * v + 1];
        } else { /* a split vertex: along its input edge */
            int32_t a = t->split_a[v], b = t->split_b[v];
            double s = t->split_t[v];
            x = (1 - s) * uv_nat[2 * a] + s * uv_nat[2 * b];
            y = (1 - s) * uv_nat[2 * a + 1] + s * uv_nat[2 * b + 1];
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
            for (int i = 0; i < 3; i++) alpha[3 * f + i] = ang[i];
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

/* The QP on allocated outputs; alpha[3 nf] is scratch for the targets. */
static cm_status solve(const cm_angles_in *in, double *alpha, cm_angles_out *out, cm_stats *st, cm_error *err)
{
    const cm_tri *t = in->t;
    const cm_options *o = in->opts;
    size_t nh = 3 * (size_t)t->nf;
    cm_tri_corner_angles(t, alpha);
    if (in->uv_nat) disk_target_angles(in, alpha);
    cm_angle_params ap;
    memset(&ap, 0, sizeof ap);
    ap.max_iterations = o->max_qp_iterations;
    ap.unweighted = o->unweighted_angles;
    ap.angle_margin = o->angle_margin;
    /* Delaunay margin 1e-4 rad, measured: with 1e-3 a random planar
     * Delaunay mesh with one near-cocircular edge no longer mapped to itself
     * (error 1e-5 of its diameter); with 1e-5 Newton needed 2-3 times the
     * iterations (camelhead 19, bunny-bottomcut 30: sharper kinks) and the
     * layout residual grew 20-fold; the QC figures are the same for all
     * three. */
    ap.theta_margin = o->theta_margin > 0 ? o->theta_margin : 1e-4;
    /* Prescribed boundaries: every corner keeps at least a quarter of its
     * target (at most 0.3 rad is asked), see RELATIVE_MARGIN. */
    double *cmargin = NULL;
    if (o->boundary != CM_BOUNDARY_NATURAL) {
        double am = ap.angle_margin > 0 ? ap.angle_margin : CM_DEFAULT_ANGLE_MARGIN;
        cmargin = malloc(nh * sizeof *cmargin);
        if (!cmargin) return NOMEM();
        for (size_t h = 0; h < nh; h++)
            cmargin[h] = fmax(am, fmin(RELATIVE_MARGIN_CAP, RELATIVE_MARGIN * alpha[h]));
        ap.corner_margin = cmargin;
    }
    cm_angle_report rep;
    memset(&rep, 0, sizeof rep);
    cm_status s = cm_angles_solve(t, alpha, in->vrow_kind, in->vrow_target, &ap, in->progress,
                                  out->alpha_hat, out->theta, &rep, err);
    st->qp_relative_margin = cmargin ? RELATIVE_MARGIN : 0;
    if (s == CM_ERR_INFEASIBLE && cmargin) { /* the plain margin is a weaker bound */
        ap.corner_margin = NULL;
        memset(&rep, 0, sizeof rep);
        cm_error_clear(err);
        s = cm_angles_solve(t, alpha, in->vrow_kind, in->vrow_target, &ap, in->progress,
                            out->alpha_hat, out->theta, &rep, err);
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

cm_status cm_stage_angles(const cm_angles_in *in, cm_angles_out *out, cm_stats *st, cm_error *err)
{
    size_t nh = 3 * (size_t)in->t->nf;
    double *alpha = malloc(nh * sizeof *alpha);
    out->alpha_hat = malloc(nh * sizeof *out->alpha_hat);
    out->theta = malloc(nh * sizeof *out->theta);
    cm_status s = alpha && out->alpha_hat && out->theta ? solve(in, alpha, out, st, err) : NOMEM();
    free(alpha);
    if (s != CM_OK) cm_angles_out_free(out);
    return s;
}
