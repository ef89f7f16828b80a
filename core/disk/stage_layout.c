/* stage_layout.c - stage 3 of cm_parameterize: the vertices of the solver's
 * triangulation in the plane (paper 2.5, layout.c), then, for the disk, the
 * polygon sent onto the unit disk (disk.c).
 *
 * The layout places the circle pattern's faces from theta and rho; the ears
 * stage 0 cut out of the solver are put back on their sides where their two
 * output faces are closest to conformal (ears.h). The disk's layout is a
 * polygon with the removed vertex at infinity; cm_disk_transform inverts it
 * into the disk.
 */
#include "pipeline_stages.h"
#include "circlemap_error.h"
#include "disk.h"
#include "layout.h"
#include <stdlib.h>
#include <string.h>

#define NOMEM() cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory")

void cm_layout_out_free(cm_layout_out *o)
{
    if (!o) return;
    free(o->uv);
    memset(o, 0, sizeof *o);
}

/* The polygon onto the unit disk: on_line and in_layout are its scratch. */
static cm_status to_disk(const cm_layout_in *in, double *uv, cm_error *err)
{
    const cm_tri *t = in->solver->t;
    uint8_t *on_line = calloc((size_t)t->nv, 1);
    uint8_t *in_layout = calloc((size_t)t->nv, 1);
    cm_status s = CM_OK;
    if (!on_line || !in_layout) {
        s = NOMEM();
    } else {
        for (int32_t h = 0; h < 3 * t->nf; h++) in_layout[t->tri[h]] = 1;
        for (int32_t k = 0; k < in->solver->n_cuts; k++) in_layout[in->solver->cuts[k].v] = 1;
        for (int32_t v = 0; v < in->mesh->nv; v++)
            /* Every original boundary vertex but r: the straight ones, and
             * r's two boundary neighbours, which end the straight run. */
            on_line[v] = in->topo->is_boundary[v] && v != in->removed_vertex;
        double circle_res = 0;
        s = cm_disk_transform(uv, t->nv, on_line, in_layout, in->removed_vertex, in->center_vertex,
                              &circle_res, err);
    }
    free(on_line);
    free(in_layout);
    return s;
}

cm_status cm_stage_layout(const cm_layout_in *in, cm_sparse **hessian, cm_layout_out *out, cm_stats *st,
                          cm_error *err)
{
    const cm_tri *t = in->solver->t;
    out->uv = calloc(2 * (size_t)t->nv, sizeof *out->uv);
    if (!out->uv) return NOMEM();
    cm_layout_report lrep;
    cm_status s = cm_layout_run(t, in->theta, in->rho, hessian, out->uv, &lrep, err); /* frees it */
    st->layout_residual = lrep.residual;
    st->layout_traversal_residual = lrep.traversal_residual;
    st->layout_roundoff_floor = lrep.roundoff_floor;
    st->layout_least_squares = lrep.least_squares;
    if (s == CM_OK) {
        cm_ears_place(t, in->faces->tri, in->faces->nf, in->mesh->pos, in->solver->cuts, in->solver->n_cuts,
                      out->uv);
        if (in->removed_vertex >= 0) s = to_disk(in, out->uv, err);
    }
    if (s != CM_OK) cm_layout_out_free(out);
    return s;
}
