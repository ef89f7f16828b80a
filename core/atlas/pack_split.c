/* pack_split.c - halve the charts that waste the square, keeping their maps.
 *
 * Each trial measures the whole atlas the way it will be made: a packing
 * (pack.h, the same options) for the efficiency, and the seam ratio from
 * corner ids (a chart's vertex per corner of each input face: overlap.h's
 * cm_seam_ratio counts the edges whose two faces disagree). The chart to
 * halve is the one whose minimum-area box (hull.h, at the chart's density)
 * exceeds its area the most; a chart whose halving was refused is not tried
 * again. Halves get their parent's UVs and per-face QC by input face and
 * input vertex (the halves' own numbering is new).
 */
#include "pack_split.h"
#include "circlemap_error.h"
#include "hull.h"
#include "mesh.h"
#include "overlap.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NOMEM() cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory splitting charts for packing")
/* How much the square on a chart's longer side counts beside its box when
 * choosing the chart to halve: enough to pick a long strip (whose box
 * wastes nothing), little enough that ragged charts come first. */
#define PACK_SPLIT_SQUARE_WEIGHT 0.05

static double uv_area(const cm_region *r, const double *uv)
{
    double a = 0;
    for (int32_t f = 0; f < r->nf; f++) {
        const double *p = uv + 2 * r->tri[3 * f], *q = uv + 2 * r->tri[3 * f + 1], *s = uv + 2 * r->tri[3 * f + 2];
        a += 0.5 * fabs((q[0] - p[0]) * (s[1] - p[1]) - (q[1] - p[1]) * (s[0] - p[0]));
    }
    return a;
}

/* 3D area that the chart's minimum-area box holds beyond the chart, plus a
 * little of what the square on the box's longer side holds beyond it (-1
 * when it cannot be measured): what a ragged or a long chart leaves empty.
 * ws: 6 * nv doubles. */
static double waste(const cm_chart_pair *c, double *ws)
{
    const cm_region *r = c->r;
    double a = uv_area(r, c->m->uv), a3 = cm_region_area(r);
    if (!(a > 0 && a3 > 0) || r->nv < 3) return -1;
    memcpy(ws, c->m->uv, 2 * (size_t)r->nv * sizeof *ws);
    double *hull = ws + 2 * (size_t)r->nv;
    int32_t h = cm_hull_build(ws, r->nv, hull);
    double cs, sn;
    cm_hull_base_turn(hull, h, &cs, &sn);
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (int32_t j = 0; j < h; j++) {
        double x = cs * hull[2 * j] - sn * hull[2 * j + 1], y = sn * hull[2 * j] + cs * hull[2 * j + 1];
        x0 = fmin(x0, x); x1 = fmax(x1, x);
        y0 = fmin(y0, y); y1 = fmax(y1, y);
    }
    const double side = fmax(x1 - x0, y1 - y0), k = a3 / a;
    return (x1 - x0) * (y1 - y0) * k - a3 + PACK_SPLIT_SQUARE_WEIGHT * (side * side * k - a3);
}

/* Efficiency of packing the charts, and the seam ratio they make. */
static cm_status evaluate(const cm_mesh *mesh, const cm_chart_pair *c, int32_t n, const cm_pack_options *po,
                          double *eff, double *seam, cm_error *err)
{
    cm_pack_chart *pc = calloc((size_t)n + 1, sizeof *pc);
    cm_pack_transform *tr = calloc((size_t)n + 1, sizeof *tr);
    int32_t *ids = malloc((3 * (size_t)mesh->nf + 1) * sizeof *ids);
    if (!pc || !tr || !ids) { free(pc); free(tr); free(ids); return NOMEM(); }
    for (int32_t i = 0; i < n; i++) {
        pc[i].uv = c[i].m->uv;
        pc[i].n_uv = c[i].r->nv;
        pc[i].tri = c[i].r->tri;
        pc[i].n_tri = c[i].r->nf;
        pc[i].area3d = cm_region_area(c[i].r);
    }
    cm_pack_report rep;
    cm_status s = cm_pack_charts(pc, n, po, tr, &rep, err);
    free(pc);
    free(tr);
    if (s != CM_OK) { free(ids); return s; }
    *eff = rep.efficiency;
    /* corner ids: chart base + chart vertex; corners in no chart get ids of
     * their own (they are seams all round, as in the atlas) */
    int32_t next = 0;
    for (int64_t k = 0; k < 3 * (int64_t)mesh->nf; k++) ids[k] = -1;
    for (int32_t i = 0; i < n; i++) {
        const cm_region *r = c[i].r;
        for (int32_t f = 0; f < r->nf; f++) {
            const int32_t F = r->fsrc[f], *it = mesh->tri + 3 * (size_t)F;
            for (int j = 0; j < 3; j++) {
                const int32_t v = r->tri[3 * f + j];
                for (int k = 0; k < 3; k++)
                    if (it[k] == r->vsrc[v] && ids[3 * (size_t)F + k] < 0) { ids[3 * (size_t)F + k] = next + v; break; }
            }
        }
        next += r->nv;
    }
    for (int64_t k = 0; k < 3 * (int64_t)mesh->nf; k++)
        if (ids[k] < 0) ids[k] = next++;
    cm_seam_report sr;
    s = cm_seam_ratio(mesh->pos, mesh->nv, mesh->tri, ids, mesh->nf, &sr, err);
    free(ids);
    if (s != CM_OK) return s;
    *seam = sr.ratio;
    return CM_OK;
}

/* The halves of chart c with their parent's UVs and QC: *out (n_out pairs)
 * or none (*n_out 0) when the chart does not fall in two. face_of: mesh->nf
 * entries of workspace. */
static cm_status halve(const cm_chart_pair *c, const cm_chart_bounds *bounds, int32_t *face_of,
                       cm_chart_pair **out, int32_t *n_out, cm_error *err)
{
    const cm_region *r = c->r;
    *out = NULL;
    *n_out = 0;
    uint8_t *side = malloc((size_t)r->nf + 1);
    if (!side) return NOMEM();
    cm_region **subs = NULL;
    int32_t ns = 0;
    cm_status s = cm_region_bisect(r, side, err);
    if (s == CM_OK) s = cm_region_subsets(r, side, &subs, &ns, err);
    free(side);
    if (s != CM_OK) return s;
    cm_chart_pair *p = calloc((size_t)ns + 1, sizeof *p);
    if (!p) s = NOMEM();
    for (int32_t f = 0; s == CM_OK && f < r->nf; f++) face_of[r->fsrc[f]] = f;
    for (int32_t i = 0; s == CM_OK && i < ns; i++) {
        cm_region *h = subs[i];
        double *uv = malloc((2 * (size_t)h->nv + 1) * sizeof *uv);
        double *qc = malloc(((size_t)h->nf + 1) * sizeof *qc);
        if (!uv || !qc) { free(uv); free(qc); s = NOMEM(); break; }
        for (int32_t f = 0; f < h->nf; f++) {
            const int32_t pf = face_of[h->fsrc[f]];
            qc[f] = c->m->face_qc[pf];
            for (int j = 0; j < 3; j++) {
                const int32_t v = h->tri[3 * f + j];
                for (int k = 0; k < 3; k++) {
                    const int32_t pv = r->tri[3 * pf + k];
                    if (r->vsrc[pv] == h->vsrc[v]) {
                        uv[2 * v] = c->m->uv[2 * pv];
                        uv[2 * v + 1] = c->m->uv[2 * pv + 1];
                        break;
                    }
                }
            }
        }
        h->kappa_projected = r->kappa_projected;
        h->generators = r->generators;
        h->holes_joined = r->holes_joined;
        h->slits = r->slits;
        h->strict = r->strict;
        s = cm_chart_map_judge(h, bounds, uv, qc, &p[i].m, err);
        free(uv);
        free(qc);
        p[i].r = h;
        subs[i] = NULL;
    }
    for (int32_t i = 0; i < ns; i++) cm_region_free(subs[i]);
    free(subs);
    if (s != CM_OK) {
        for (int32_t i = 0; p && i < ns; i++) { cm_region_free(p[i].r); cm_chart_map_free(p[i].m); }
        free(p);
        return s;
    }
    *out = p;
    *n_out = ns;
    return CM_OK;
}

cm_status cm_pack_split(const cm_mesh *mesh, cm_chart_pair **charts, int32_t *n, int32_t *cap,
                        const cm_pack_split_options *o, cm_pack_split_report *rep, cm_error *err)
{
    cm_pack_split_report R;
    memset(&R, 0, sizeof R);
    double eff = 0, seam = 0;
    cm_status s = evaluate(mesh, *charts, *n, &o->pack, &eff, &seam, err);
    if (s != CM_OK) return s;
    R.efficiency_before = R.efficiency_after = eff;
    R.seam_ratio_before = R.seam_ratio_after = seam;
    int32_t max_nv = 1;
    for (int32_t i = 0; i < *n; i++)
        if ((*charts)[i].r->nv > max_nv) max_nv = (*charts)[i].r->nv;
    double *ws = malloc(6 * (size_t)max_nv * sizeof *ws);
    int32_t *face_of = malloc(((size_t)mesh->nf + 1) * sizeof *face_of);
    uint8_t *tried = calloc((size_t)*cap + 1, 1);
    if (!ws || !face_of || !tried) { free(ws); free(face_of); free(tried); return NOMEM(); }
    for (int t = 0; t < o->max_splits && eff < o->target_efficiency; t++) {
        int32_t w = -1;
        double most = 0;
        for (int32_t i = 0; i < *n; i++) {
            const cm_chart_pair *c = &(*charts)[i];
            if (tried[i] || c->r->nf < PACK_SPLIT_MIN_FACES) continue;
            double x = waste(c, ws);
            if (x > most) { most = x; w = i; }
        }
        if (w < 0) break;
        tried[w] = 1;
        R.trials++;
        cm_chart_pair *halves = NULL;
        int32_t nh = 0;
        s = halve(&(*charts)[w], &o->bounds, face_of, &halves, &nh, err);
        if (s != CM_OK) break;
        /* Each half must meet what its parent met: the p99 and area bounds,
         * and a QC mean within the bound or the parent's own. */
        const cm_chart_map *pm = (*charts)[w].m;
        int halves_ok = nh >= 2;
        for (int32_t i = 0; i < nh && halves_ok; i++) {
            const cm_chart_map *hm = halves[i].m;
            halves_ok = hm->flipped == 0 && hm->overlapping_pairs == 0 &&
                        hm->qc_p99 <= o->bounds.max_qc_p99 && hm->area_p1 >= o->bounds.min_area_log2 &&
                        hm->qc_mean <= fmax(o->bounds.max_qc_mean, pm->qc_mean);
        }
        if (!halves_ok) {
            for (int32_t i = 0; i < nh; i++) { cm_region_free(halves[i].r); cm_chart_map_free(halves[i].m); }
            free(halves);
            continue;
        }
        /* the trial: chart w replaced by its halves, in place */
        int32_t m = *n - 1 + nh;
        cm_chart_pair *trial = malloc((size_t)m * sizeof *trial);
        if (!trial) { s = NOMEM(); }
        double eff2 = 0, seam2 = 0;
        if (s == CM_OK) {
            memcpy(trial, *charts, (size_t)w * sizeof *trial);
            memcpy(trial + w, halves, (size_t)nh * sizeof *trial);
            memcpy(trial + w + nh, *charts + w + 1, (size_t)(*n - w - 1) * sizeof *trial);
            s = evaluate(mesh, trial, m, &o->pack, &eff2, &seam2, err);
        }
        int keep = s == CM_OK && eff2 >= eff + PACK_SPLIT_MIN_GAIN && seam2 <= o->max_seam_ratio;
        if (keep && m > *cap) {
            cm_chart_pair *grown = realloc(*charts, (size_t)m * sizeof *grown);
            uint8_t *t2 = realloc(tried, (size_t)m + 1);
            if (grown) *charts = grown;
            if (t2) tried = t2;
            if (!grown || !t2) { s = NOMEM(); keep = 0; }
            else *cap = m;
        }
        if (keep) {
            cm_region_free((*charts)[w].r);
            cm_chart_map_free((*charts)[w].m);
            memcpy(*charts, trial, (size_t)m * sizeof *trial);
            memmove(tried + w + nh, tried + w + 1, (size_t)(*n - w - 1));
            memset(tried + w, 0, (size_t)nh);
            *n = m;
            eff = eff2;
            seam = seam2;
            R.kept++;
        } else {
            for (int32_t i = 0; i < nh; i++) { cm_region_free(halves[i].r); cm_chart_map_free(halves[i].m); }
        }
        free(trial);
        free(halves);
        if (s != CM_OK) break;
    }
    free(ws);
    free(face_of);
    free(tried);
    R.efficiency_after = eff;
    R.seam_ratio_after = seam;
    if (rep) *rep = R;
    return s;
}
