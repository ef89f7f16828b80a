/* stage_intrinsic.c - stage 0 of cm_parameterize: the solver's
 * triangulation and the output's faces.
 *
 * The solver's triangulation starts as the input's faces with their 3D edge
 * lengths. The plan's bridges (boundary.c) are split first, and the faces
 * are copied for the output at that point, so that the solver and the
 * output number their faces and new vertices alike. Then the disk's vertex
 * is removed, sharp ears on straight sides are cut out of the solver
 * (ears.h), the triangulation is flipped to intrinsic Delaunay
 * (intrinsic.c), and the bridges those flips made are split too (solver
 * only: they are not input edges). The rows of the angle QP, the plan's
 * for the input's vertices, follow every vertex a split adds.
 */
#include "pipeline_stages.h"
#include "angles.h"
#include "bridges.h"
#include "circlemap_error.h"
#include "disk.h"
#include "intrinsic.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NOMEM() cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory")

void cm_intrinsic_out_free(cm_intrinsic_out *o)
{
    if (!o) return;
    cm_tri_free(o->t);
    free(o->vrow_kind);
    free(o->vrow_target);
    free(o->cuts);
    memset(o, 0, sizeof *o);
}

void cm_output_mesh_free(cm_output_mesh *o)
{
    if (!o) return;
    free(o->tri);
    free(o->src);
    free(o->pos);
    memset(o, 0, sizeof *o);
}

/* Row kind of a vertex the splits added to t: interior (2 pi), or on the
 * boundary (a split of the edge opposite the disk's removed vertex) bounded
 * like the removed vertex's other neighbours (at most pi). The rows and
 * keep_two grow to t->nv + 1. */
static cm_status rows_for_new_vertices(const cm_tri *t, int32_t from, cm_intrinsic_out *out,
                                       uint8_t **keep_two, cm_error *err)
{
    uint8_t *kind = realloc(out->vrow_kind, (size_t)t->nv + 1);
    if (kind) out->vrow_kind = kind;
    double *target = realloc(out->vrow_target, ((size_t)t->nv + 1) * sizeof *target);
    if (target) out->vrow_target = target;
    uint8_t *keep = realloc(*keep_two, (size_t)t->nv + 1);
    if (keep) *keep_two = keep;
    uint8_t *on_bdy = calloc((size_t)t->nv + 1, 1);
    if (!kind || !target || !keep || !on_bdy) { free(on_bdy); return NOMEM(); }
    for (int32_t h = 0; h < 3 * t->nf; h++)
        if (t->twin[h] < 0) on_bdy[t->tri[h]] = 1;
    for (int32_t v = from; v < t->nv; v++) {
        out->vrow_kind[v] = on_bdy[v] ? CM_VROW_AT_MOST : CM_VROW_EQUAL;
        out->vrow_target[v] = on_bdy[v] ? M_PI : 2 * M_PI;
        keep[v] = 0;
    }
    free(on_bdy);
    return CM_OK;
}

/* Bridges first, so that the solver's faces and the output's are the same
 * (same numbering; new vertex k is nv + k in both). */
static cm_status split_plan_bridges(const cm_intrinsic_in *in, cm_tri *t, cm_output_mesh *faces,
                                    cm_error *err)
{
    const cm_mesh *m = in->mesh;
    int32_t ns = in->plan->n_splits;
    size_t nfo = (size_t)m->nf + 2 * (size_t)ns;
    faces->src = malloc((nfo + 1) * sizeof *faces->src);
    int32_t *he = malloc(((size_t)ns + 1) * sizeof *he);
    if (!faces->src || !he) { free(he); return NOMEM(); }
    for (int32_t f = 0; f < m->nf; f++) faces->src[f] = f;
    if (ns) memcpy(he, in->plan->splits, (size_t)ns * sizeof *he);
    cm_status s = cm_bridges_split(t, he, ns, faces->src, err);
    free(he);
    if (s != CM_OK) return s;
    if ((size_t)t->nf != nfo || t->nv != m->nv + ns)
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "bridge splits made %d faces, %d vertices (expected %zu, %d)",
                       (int)t->nf, (int)t->nv, nfo, (int)(m->nv + ns));
    faces->tri = malloc(3 * nfo * sizeof *faces->tri);
    if (!faces->tri) return NOMEM();
    memcpy(faces->tri, t->tri, 3 * nfo * sizeof *faces->tri);
    faces->nv = m->nv + ns;
    faces->nf = (int32_t)nfo;
    return CM_OK;
}

/* The stage on zeroed outputs; keep_two (the plan's, grown with t) is the
 * caller's to free. */
static cm_status build(const cm_intrinsic_in *in, cm_intrinsic_out *out, cm_output_mesh *faces,
                       uint8_t **keep_two, cm_stats *st, cm_error *err)
{
    const cm_mesh *m = in->mesh;
    const cm_boundary_plan *plan = in->plan;
    int32_t ns = plan->n_splits;
    out->t = cm_tri_create(m->nv, m->nf, m->nv + ns + 1, m->nf + 2 * ns + 1);
    if (!out->t) return NOMEM();
    cm_tri *t = out->t;
    memcpy(t->tri, m->tri, 3 * (size_t)m->nf * sizeof *t->tri);
    memcpy(t->twin, in->topo->twin, 3 * (size_t)m->nf * sizeof *t->twin);
    for (int32_t h = 0; h < 3 * m->nf; h++)
        t->len[h] = cm_dist3(m->pos + 3 * (size_t)t->tri[h], m->pos + 3 * (size_t)t->tri[cm_next(h)]);
    st->nondelaunay_edges_input = cm_intrinsic_count_nondelaunay(t, 1e-12);

    cm_status s = split_plan_bridges(in, t, faces, err);
    if (s != CM_OK) return s;

    if (plan->removed_vertex >= 0 && (s = cm_disk_remove_vertex(t, plan->removed_vertex, err)) != CM_OK)
        return s;

    out->vrow_kind = malloc((size_t)m->nv + 1);
    out->vrow_target = malloc(((size_t)m->nv + 1) * sizeof *out->vrow_target);
    *keep_two = malloc((size_t)m->nv + 1);
    if (!out->vrow_kind || !out->vrow_target || !*keep_two) return NOMEM();
    memcpy(out->vrow_kind, plan->vrow_kind, (size_t)m->nv);
    memcpy(out->vrow_target, plan->vrow_target, (size_t)m->nv * sizeof *out->vrow_target);
    memcpy(*keep_two, plan->keep_two, (size_t)m->nv);
    if ((s = rows_for_new_vertices(t, m->nv, out, keep_two, err)) != CM_OK) return s;
    /* Sharp vertices on straight sides leave the solver (ears.h). */
    if (in->boundary != CM_BOUNDARY_NATURAL) {
        if ((s = cm_ears_cut(t, out->vrow_kind, out->vrow_target, CM_EAR_CUT_ANGLE, &out->cuts, &out->n_cuts,
                             err)) != CM_OK)
            return s;
        for (int32_t k = 0; k < out->n_cuts; k++) { /* in no face of the solver's */
            out->vrow_kind[out->cuts[k].v] = CM_VROW_NONE;
            (*keep_two)[out->cuts[k].v] = 0;
        }
    }
    st->ears_cut = out->n_cuts;

    if (in->triangulation == CM_TRIANGULATION_INTRINSIC_DELAUNAY) {
        cm_intrinsic_report rep;
        memset(&rep, 0, sizeof rep);
        if ((s = cm_intrinsic_delaunay(t, *keep_two, in->progress, &rep, err)) != CM_OK) return s;
        st->intrinsic_flips = rep.flips;
        st->intrinsic_flips_skipped = rep.skipped;
        /* A flip can join two boundary vertices across a straight run
         * (keep_two only stops it from making an ear): split those too. */
        if (in->boundary != CM_BOUNDARY_NATURAL) {
            int32_t *more = NULL, nmore = 0, nv0 = t->nv;
            s = cm_bridges_find(t->tri, t->twin, t->nf, t->nv, out->vrow_kind, out->vrow_target, -1,
                                plan->bridge_slack, &more, &nmore, err);
            if (s == CM_OK) s = cm_bridges_split(t, more, nmore, NULL, err);
            free(more);
            if (s != CM_OK) return s;
            if ((s = rows_for_new_vertices(t, nv0, out, keep_two, err)) != CM_OK) return s;
        }
    }
    st->intrinsic_splits = t->nv - m->nv;
    return CM_OK;
}

cm_status cm_stage_intrinsic(const cm_intrinsic_in *in, cm_intrinsic_out *out, cm_output_mesh *faces,
                             cm_stats *st, cm_error *err)
{
    memset(out, 0, sizeof *out);
    memset(faces, 0, sizeof *faces);
    uint8_t *keep_two = NULL;
    cm_status s = build(in, out, faces, &keep_two, st, err);
    free(keep_two);
    if (s != CM_OK) {
        cm_intrinsic_out_free(out);
        cm_output_mesh_free(faces);
    }
    return s;
}

cm_status cm_output_mesh_positions(cm_output_mesh *faces, const cm_mesh *m, const cm_tri *t, cm_error *err)
{
    int32_t n_split = faces->nv - m->nv;
    faces->pos = malloc(3 * (size_t)faces->nv * sizeof *faces->pos);
    if (!faces->pos) return NOMEM();
    memcpy(faces->pos, m->pos, 3 * (size_t)m->nv * sizeof *faces->pos);
    for (int32_t k = 0; k < n_split; k++) {
        int32_t mv = m->nv + k;
        int32_t p = t->split_a[mv], q = t->split_b[mv];
        if (p < 0 || p >= m->nv || q < 0 || q >= m->nv) {
            free(faces->pos);
            faces->pos = NULL;
            return cm_fail(err, CM_ERR_INTERNAL, 0, k, "split vertex %d has parents %d, %d", (int)mv, (int)p, (int)q);
        }
        for (int c = 0; c < 3; c++)
            faces->pos[3 * (size_t)mv + c] = 0.5 * (m->pos[3 * (size_t)p + c] + m->pos[3 * (size_t)q + c]);
    }
    return CM_OK;
}
