/* stage_interior.c - the interior vertices of cm_parameterize's result on
 * the input's own faces: the circle pattern's boundary with the interior
 * cotan-harmonic (harmonic.h), or the circle pattern's own vertices.
 *
 * The circle pattern is conformal on the intrinsic Delaunay triangulation,
 * the texture lives on the input's faces: the harmonic interior is taken
 * unless the options ask for the circle pattern's vertices or (auto with a
 * prescribed boundary) those are no worse. The factorization comes made
 * (the pipeline's second core builds it while Newton runs).
 */
#include "pipeline_stages.h"
#include "circlemap_error.h"
#include "distortion.h"
#include <stdlib.h>
#include <string.h>

cm_status cm_stage_interior(const cm_interior_in *in, cm_harmonic *h, cm_result *res, cm_error *err)
{
    cm_stats *st = &res->stats;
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
    int compare = in->interior == CM_INTERIOR_AUTO && in->boundary != CM_BOUNDARY_NATURAL;
    double *uv_circle = NULL;
    if (compare) {
        uv_circle = malloc(2 * (size_t)res->nv * sizeof *uv_circle);
        if (!uv_circle) {
            cm_harmonic_free(h);
            return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
        }
        memcpy(uv_circle, res->uv, 2 * (size_t)res->nv * sizeof *uv_circle);
    }
    cm_harmonic_report rep;
    cm_status s = cm_harmonic_apply(h, res->tri, res->nf, res->uv, &rep, err);
    cm_harmonic_free(h);
    if (s == CM_OK && compare && rep.used) {
        cm_stats hq, cq;
        memset(&hq, 0, sizeof hq);
        memset(&cq, 0, sizeof cq);
        /* res->face_qc is scratch until the statistics stage */
        s = cm_distortion_compute(in->pos, res->tri, res->nf, res->uv, res->face_qc, &hq, err);
        if (s == CM_OK)
            s = cm_distortion_compute(in->pos, res->tri, res->nf, uv_circle, res->face_qc, &cq, err);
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
    if (rep.used) cm_result_copy_welded(in->mesh, res->uv);
    return CM_OK;
}
