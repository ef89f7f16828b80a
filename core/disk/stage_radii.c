/* stage_radii.c - stage 2 of cm_parameterize: the circumradii of the
 * circle pattern for stage 1's angles (paper 2.1 and 2.4), by Newton's
 * method on the energy (newton.c, energy.c).
 *
 * Newton starts from the log circumradii of the solver's faces, or from the
 * sine-law fit to alpha_hat, and keeps its final Hessian: the layout's
 * least-squares fit reuses its factor instead of making one of its own.
 */
#include "pipeline_stages.h"
#include "circlemap_error.h"
#include "newton.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

void cm_radii_out_free(cm_radii_out *o)
{
    if (!o) return;
    free(o->rho);
    cm_sparse_free(o->hessian);
    memset(o, 0, sizeof *o);
}

/* Log circumradius of a face from its lengths: R = abc / (4 area). */
static double log_circumradius(double a, double b, double c)
{
    double p = (a + b + c) * (-a + b + c) * (a - b + c) * (a + b - c);
    return log(a) + log(b) + log(c) - 0.5 * log(p > 0 ? p : 1e-300);
}

cm_status cm_stage_radii(const cm_radii_in *in, cm_sparse *analysis, cm_radii_out *out, cm_stats *st,
                         cm_error *err)
{
    const cm_tri *t = in->t;
    out->rho = malloc(((size_t)t->nf + 1) * sizeof *out->rho);
    if (!out->rho) {
        cm_sparse_free(analysis);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    }
    for (int32_t f = 0; f < t->nf; f++)
        out->rho[f] = log_circumradius(t->len[3 * f], t->len[3 * f + 1], t->len[3 * f + 2]);
    cm_newton_params np;
    memset(&np, 0, sizeof np);
    np.max_iterations = in->max_iterations;
    np.keep_hessian = 1; /* the layout's least-squares fit reuses its factor */
    np.start_angles = in->alpha_hat; /* theta came from them: the sine-law start */
    np.prepared = analysis;          /* Newton owns it now */
    cm_newton_report rep;
    memset(&rep, 0, sizeof rep);
    cm_status s = cm_newton_solve(t, in->theta, out->rho, &np, in->progress, &rep, err);
    st->newton_iterations = rep.iterations;
    st->newton_phase1_iterations = rep.phase1_iterations;
    st->newton_merged_faces = rep.merged_faces;
    st->newton_gradient_norm = rep.gradient_norm;
    st->newton_floor = rep.floor;
    st->newton_factorizations = rep.factorizations;
    out->hessian = rep.hessian;
    if (s != CM_OK) cm_radii_out_free(out);
    return s;
}
