/* chart_map.c - one disk region through cm_parameterize (natural boundary,
 * the caller's other options) and the bounds check that decides whether it
 * is a chart or must be split (see chart_map.h).
 *
 * The bounds are judged on the region's own faces, as the atlas reports
 * them: QC per face from the pipeline's statistics (sigma_max/sigma_min of
 * the face's affine map), area-weighted; the area ratio as log2 of the
 * face's share of the chart's UV area over its share of the chart's 3D
 * area, so that the packer's common texel density (UV area = 3D area per
 * chart) leaves it unchanged in the atlas; flips and overlapping pairs by
 * the exact test of overlap.c (a natural-boundary map can overlap itself
 * even with every face positive). Such a map is re-solved once with its
 * boundary curvatures projected onto the paper's section 1 condition for an
 * embedding (kappa.c) before the caller splits anything.
 */
#include "chart_map.h"
#include "circlemap_error.h"
#include "kappa.h"
#include "overlap.h"
#include "tri.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void cm_chart_map_free(cm_chart_map *m)
{
    if (!m) return;
    free(m->uv);
    free(m->face_qc);
    free(m->face_area_log2);
    free(m);
}

typedef struct wv { double v, w; } wv;

static int wv_cmp(const void *a, const void *b)
{
    const wv *x = a, *y = b;
    return x->v < y->v ? -1 : x->v > y->v;
}

double cm_weighted_percentile(const double *values, const double *w, int32_t n, double pct)
{
    wv *a = malloc(((size_t)n + 1) * sizeof *a);
    if (!a) return NAN;
    double total = 0;
    int32_t m = 0;
    for (int32_t i = 0; i < n; i++) {
        if (!(w[i] > 0)) continue;
        a[m].v = values[i];
        a[m].w = w[i];
        total += w[i];
        m++;
    }
    double result = 0;
    if (m > 0 && total > 0) {
        qsort(a, (size_t)m, sizeof *a, wv_cmp);
        double acc = 0, goal = pct / 100.0 * total;
        result = a[m - 1].v;
        for (int32_t i = 0; i < m; i++) {
            acc += a[i].w;
            if (acc >= goal) { result = a[i].v; break; }
        }
    }
    free(a);
    return result;
}

static double tri_area2(const double *a, const double *b, const double *c)
{
    return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
}

/* A single triangle is laid out as it is in 3D (isometric, QC 1). */
static void map_single(const cm_region *r, cm_chart_map *m)
{
    const double *p = r->pos + 3 * (size_t)r->tri[0], *q = r->pos + 3 * (size_t)r->tri[1],
                 *t = r->pos + 3 * (size_t)r->tri[2];
    double e[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]}, g[3] = {t[0] - p[0], t[1] - p[1], t[2] - p[2]};
    double l = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    double x = l > 0 ? (e[0] * g[0] + e[1] * g[1] + e[2] * g[2]) / l : 0;
    double y = l > 0 ? 2 * cm_triangle_area3(p, q, t) / l : 0;
    for (int32_t v = 0; v < r->nv; v++) m->uv[2 * v] = m->uv[2 * v + 1] = 0;
    m->uv[2 * r->tri[1]] = l;
    m->uv[2 * r->tri[2]] = x;
    m->uv[2 * r->tri[2] + 1] = y;
    m->face_qc[0] = 1;
}

/* The bounds on a map in m->uv / m->face_qc; fills m->face_area_log2. */
static cm_status judge(const cm_region *r, const cm_chart_bounds *b, cm_chart_map *m, cm_error *err)
{
    size_t nf = (size_t)r->nf;
    double *a3 = malloc((nf + 1) * sizeof *a3), *lg = m->face_area_log2;
    int32_t *tri = r->tri;
    if (!a3) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    double t3 = 0, t2 = 0, qsum = 0;
    for (size_t f = 0; f < nf; f++) {
        a3[f] = cm_triangle_area3(r->pos + 3 * (size_t)tri[3 * f], r->pos + 3 * (size_t)tri[3 * f + 1],
                          r->pos + 3 * (size_t)tri[3 * f + 2]);
        double a2 = tri_area2(m->uv + 2 * (size_t)tri[3 * f], m->uv + 2 * (size_t)tri[3 * f + 1],
                              m->uv + 2 * (size_t)tri[3 * f + 2]);
        lg[f] = a2;
        t3 += a3[f];
        t2 += a2 > 0 ? a2 : 0;
        qsum += a3[f] * m->face_qc[f];
    }
    for (size_t f = 0; f < nf; f++) {
        double ratio = (t2 > 0 && t3 > 0 && a3[f] > 0) ? (lg[f] / t2) / (a3[f] / t3) : 0;
        lg[f] = ratio > 0 ? log2(ratio) : -60;
    }
    m->qc_mean = t3 > 0 ? qsum / t3 : 1;
    m->qc_p99 = cm_weighted_percentile(m->face_qc, a3, r->nf, 99);
    m->area_p1 = cm_weighted_percentile(lg, a3, r->nf, 1);
    free(a3);
    if (isnan(m->qc_p99) || isnan(m->area_p1)) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");

    cm_overlap_report rep;
    cm_status s = cm_uv_overlap_count(m->uv, r->nv, r->tri, r->nf, NULL, &rep, err);
    if (s != CM_OK) return s;
    m->flipped = rep.flipped + rep.degenerate;
    m->overlapping_pairs = rep.overlapping_pairs;

    m->ok = 0;
    m->failure = m->flipped ? CM_CHART_FLIPPED : m->overlapping_pairs ? CM_CHART_OVERLAP
               : m->qc_mean > b->max_qc_mean ? CM_CHART_QC_MEAN : m->qc_p99 > b->max_qc_p99 ? CM_CHART_QC_P99
               : m->area_p1 < b->min_area_log2 ? CM_CHART_AREA : CM_CHART_OK;
    if (m->flipped)
        snprintf(m->reason, sizeof m->reason, "%lld flipped or degenerate faces", (long long)m->flipped);
    else if (m->overlapping_pairs)
        snprintf(m->reason, sizeof m->reason, "%lld overlapping face pairs", (long long)m->overlapping_pairs);
    else if (m->qc_mean > b->max_qc_mean)
        snprintf(m->reason, sizeof m->reason, "QC mean %.4f > %.4f", m->qc_mean, b->max_qc_mean);
    else if (m->qc_p99 > b->max_qc_p99)
        snprintf(m->reason, sizeof m->reason, "QC p99 %.4f > %.4f", m->qc_p99, b->max_qc_p99);
    else if (m->area_p1 < b->min_area_log2)
        snprintf(m->reason, sizeof m->reason, "area ratio 1st percentile %.3f < %.3f", m->area_p1, b->min_area_log2);
    else
        m->ok = 1;
    return CM_OK;
}

static cm_chart_map *chart_map_alloc(const cm_region *r)
{
    cm_chart_map *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->uv = malloc(((size_t)r->nv * 2 + 1) * sizeof *m->uv);
    m->face_qc = malloc(((size_t)r->nf + 1) * sizeof *m->face_qc);
    m->face_area_log2 = malloc(((size_t)r->nf + 1) * sizeof *m->face_area_log2);
    if (!m->uv || !m->face_qc || !m->face_area_log2) {
        cm_chart_map_free(m);
        return NULL;
    }
    return m;
}

cm_status cm_chart_map_judge(const cm_region *r, const cm_chart_bounds *bounds,
                             const double *uv, const double *face_qc,
                             cm_chart_map **out, cm_error *err)
{
    *out = NULL;
    cm_chart_map *m = chart_map_alloc(r);
    if (!m) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    memcpy(m->uv, uv, 2 * (size_t)r->nv * sizeof *m->uv);
    memcpy(m->face_qc, face_qc, (size_t)r->nf * sizeof *m->face_qc);
    m->mapped = 1;
    cm_status s = judge(r, bounds, m, err);
    if (s != CM_OK) {
        cm_chart_map_free(m);
        return s;
    }
    *out = m;
    return CM_OK;
}

/* Copy a result's UVs and QC into m (same vertex and face counts). */
static void take_result(const cm_region *r, const cm_result *res, cm_chart_map *m)
{
    memcpy(m->uv, cm_result_uv(res), 2 * (size_t)r->nv * sizeof *m->uv);
    memcpy(m->face_qc, cm_result_face_qc(res), (size_t)r->nf * sizeof *m->face_qc);
    m->newton_iterations = cm_result_stats(res)->newton_iterations;
    m->mapped = 1;
}

/* A natural map that overlaps itself, re-solved with its boundary
 * curvatures projected onto the paper's embedding condition (every run of
 * boundary vertices turns by >= -pi: kappa.h), and judged again; kept when
 * it is valid. Leaves m as it was otherwise. */
static cm_status try_kappa(const cm_region *r, const cm_mesh *mesh, const cm_options *o, const cm_result *natural,
                           const cm_chart_bounds *bounds, cm_chart_map *m, cm_error *err)
{
    cm_result *fixed = NULL;
    cm_kappa_report rep;
    cm_error e;
    cm_status s = cm_kappa_embed(mesh, o, natural, &fixed, &rep, &e);
    if (s == CM_ERR_NOMEM || s == CM_ERR_CANCELED) {
        if (err) *err = e;
        return s;
    }
    if (s != CM_OK || !fixed) return CM_OK; /* nothing better: the caller halves the chart */
    cm_chart_map *k = chart_map_alloc(r);
    if (!k) {
        cm_result_free(fixed);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    }
    take_result(r, fixed, k);
    cm_result_free(fixed);
    s = judge(r, bounds, k, err);
    if (s == CM_OK && k->failure != CM_CHART_FLIPPED && k->failure != CM_CHART_OVERLAP) {
        /* valid: it replaces the natural map, even if a QC or area bound
         * still fails (then slits or halving go on from the valid map) */
        double *uv = m->uv, *qc = m->face_qc, *lg = m->face_area_log2;
        *m = *k;
        m->kappa_projected = 1;
        k->uv = uv;
        k->face_qc = qc;
        k->face_area_log2 = lg;
    }
    cm_chart_map_free(k);
    return s;
}

cm_status cm_chart_map_region(const cm_region *r, const cm_options *opts,
                              const cm_chart_bounds *bounds, cm_chart_map **out,
                              cm_error *err)
{
    *out = NULL;
    cm_chart_map *m = chart_map_alloc(r);
    if (!m) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    cm_status s = CM_OK;
    int judged = 0;
    if (r->nf == 1) {
        map_single(r, m);
        m->mapped = 1;
    } else {
        cm_mesh *mesh = NULL;
        cm_result *res = NULL;
        cm_error e;
        cm_options o = *opts;
        o.boundary = CM_BOUNDARY_NATURAL;
        o.corners = NULL;
        o.corner_count = 0;
        o.has_center = 0;
        o.normalize = 0;
        o.keep_folded = 0;
        s = cm_mesh_create(r->pos, (size_t)r->nv, r->tri, (size_t)r->nf, &mesh, &e);
        if (s == CM_OK) s = cm_parameterize(mesh, &o, &res, &e);
        if (s == CM_OK && (cm_result_vertex_count(res) != (size_t)r->nv ||
                           cm_result_triangle_count(res) != (size_t)r->nf)) {
            s = CM_ERR_INTERNAL;
            snprintf(e.message, sizeof e.message, "natural map changed the mesh (%zu vertices, %zu faces)",
                     cm_result_vertex_count(res), cm_result_triangle_count(res));
        }
        if (s == CM_OK) {
            take_result(r, res, m);
            s = judge(r, bounds, m, &e);
            if (s == CM_OK && m->failure == CM_CHART_OVERLAP) s = try_kappa(r, mesh, &o, res, bounds, m, &e);
            if (s == CM_OK) judged = 1;
        }
        cm_result_free(res);
        cm_mesh_free(mesh);
        if (s == CM_ERR_NOMEM || s == CM_ERR_CANCELED) {
            cm_chart_map_free(m);
            if (err) *err = e;
            return s;
        }
        if (s != CM_OK) {
            m->refused = s;
            m->failure = CM_CHART_REFUSED;
            snprintf(m->reason, sizeof m->reason, "%s: %.120s", cm_status_name(s), e.message);
            *out = m;
            return CM_OK;
        }
    }
    if (!judged && (s = judge(r, bounds, m, err)) != CM_OK) {
        cm_chart_map_free(m);
        return s;
    }
    *out = m;
    return CM_OK;
}
