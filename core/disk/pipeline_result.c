/* pipeline_result.c - the cm_result of cm_parameterize: its accessors and
 * free, and its assembly from the solver's layout and the output's mesh.
 *
 * The solver's vertices are the output's until the disk's removal (stage 0
 * splits the plan's bridges in both alike), so the output's UV of a vertex
 * is the solver's, of its weld representative for a welded duplicate.
 */
#include "pipeline_stages.h"
#include "circlemap_error.h"
#include "distortion.h"
#include <math.h>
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

cm_status cm_result_assemble(cm_result *res, const cm_mesh *m, const cm_topology *topo,
                             const cm_output_mesh *faces, const cm_tri *t, const double *uv_t,
                             cm_error *err)
{
    int32_t n_split = faces->nv - m->nv;
    res->nv = faces->nv;
    res->nf = faces->nf;
    res->uv = calloc(2 * (size_t)res->nv, sizeof *res->uv);
    res->tri = malloc(3 * (size_t)res->nf * sizeof *res->tri);
    res->tri_src = malloc((size_t)res->nf * sizeof *res->tri_src);
    res->face_qc = malloc((size_t)res->nf * sizeof *res->face_qc);
    res->boundary_loop = malloc(((size_t)topo->n_boundary + 1) * sizeof *res->boundary_loop);
    if (n_split) res->split_parents = malloc(2 * (size_t)n_split * sizeof *res->split_parents);
    if (!res->uv || !res->tri || !res->tri_src || !res->face_qc || !res->boundary_loop ||
        (n_split && !res->split_parents))
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    for (int32_t v = 0; v < m->nv; v++) {
        int32_t rep = m->weld_rep ? m->weld_rep[v] : v;
        res->uv[2 * v] = uv_t[2 * rep];
        res->uv[2 * v + 1] = uv_t[2 * rep + 1];
    }
    memcpy(res->tri, faces->tri, 3 * (size_t)res->nf * sizeof *res->tri);
    memcpy(res->tri_src, faces->src, (size_t)res->nf * sizeof *res->tri_src);
    for (int32_t k = 0; k < n_split; k++) {
        int32_t mv = m->nv + k;
        res->split_parents[2 * k] = t->split_a[mv];
        res->split_parents[2 * k + 1] = t->split_b[mv];
        res->uv[2 * mv] = uv_t[2 * mv];
        res->uv[2 * mv + 1] = uv_t[2 * mv + 1];
    }
    memcpy(res->boundary_loop, topo->boundary_loop, (size_t)topo->n_boundary * sizeof *res->boundary_loop);
    res->n_boundary = topo->n_boundary;
    /* The layout's orientation follows the input's; the disk map conjugates.
     * Make the majority of faces positive (cm_uv_orientation). */
    if (cm_uv_orientation(res->uv, res->tri, res->nf) < 0)
        for (int32_t v = 0; v < res->nv; v++) res->uv[2 * v] = -res->uv[2 * v];
    return CM_OK;
}

void cm_result_copy_welded(const cm_mesh *m, double *uv)
{
    const int32_t *weld = m->weld_rep;
    if (!weld) return;
    for (int32_t v = 0; v < m->nv; v++)
        if (weld[v] != v) {
            uv[2 * v] = uv[2 * weld[v]];
            uv[2 * v + 1] = uv[2 * weld[v] + 1];
        }
}

void cm_result_normalize(cm_result *res)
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
