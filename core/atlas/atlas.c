/* atlas.c - cm_atlas_build: any triangle mesh cut into disk charts, each
 * flattened by the one-chart pipeline, packed into [0,1]^2 (the steps are
 * in circlemap_atlas.h).
 *
 * The chart loop keeps a FIFO of regions (region.h), starting with the
 * mesh's manifold pieces. A region that is a disk is mapped; one with holes
 * or handles is first cut to a disk (cut_graph.h), a closed genus-0 one
 * opened between two far-apart vertices (cones.h), and the cut disk is
 * mapped; a map that meets the bounds is a chart. A map that misses a QC
 * or area bound gets slits to the vertices that spoiled it (cones.h) and is
 * mapped again; one that overlaps itself is re-solved with projected
 * boundary curvatures first (chart_map.c, kappa.h). What still fails - or a
 * map the pipeline refused - is halved (cm_region_bisect) and both halves go
 * to the back of the queue. A single triangle is always a chart (laid out
 * as it is), so the loop ends. FIFO order, merging two threads' results in
 * that order, and deterministic halving give the same charts for the same
 * input.
 *
 * Not done yet (the later steps): cone singularities with chosen
 * angles in the energy (seamless cuts), seams placed by visibility
 * (creases, existing seams), user seams.
 */
#include "circlemap_atlas.h"
#include "circlemap_error.h"
#include "chart_map.h"
#include "cones.h"
#include "cut_graph.h"
#include "mesh.h"
#include "overlap.h"
#include "pack.h"
#include "pack_split.h"
#include "region.h"
#include "result.h"
#include "topology.h"
#include "tri.h"
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct cm_atlas {
    cm_result *single;      /* the mesh's own one-chart result, or NULL */
    int32_t n_uv;
    double *uv;             /* 2*n_uv */
    int32_t *uv_vertex;     /* n_uv */
    int32_t nf;
    int32_t *corner_uv;     /* 3*nf, input corner order */
    uint8_t *face_reversed; /* nf: written with corners 0, 2, 1 */
    int32_t *face_chart;    /* nf */
    double *face_qc;        /* nf */
    int32_t n_charts;
    cm_chart_info *charts;
    cm_atlas_stats stats;
};

void cm_atlas_free(cm_atlas *a)
{
    if (!a) return;
    cm_result_free(a->single);
    free(a->uv);
    free(a->uv_vertex);
    free(a->corner_uv);
    free(a->face_reversed);
    free(a->face_chart);
    free(a->face_qc);
    free(a->charts);
    free(a);
}

const cm_result *cm_atlas_single(const cm_atlas *a) { return a->single; }
size_t cm_atlas_uv_count(const cm_atlas *a) { return (size_t)a->n_uv; }
const double *cm_atlas_uv(const cm_atlas *a) { return a->uv; }
const int32_t *cm_atlas_uv_vertex(const cm_atlas *a) { return a->uv_vertex; }
const int32_t *cm_atlas_corner_uv(const cm_atlas *a) { return a->corner_uv; }
const uint8_t *cm_atlas_face_reversed(const cm_atlas *a) { return a->face_reversed; }
const int32_t *cm_atlas_face_chart(const cm_atlas *a) { return a->face_chart; }
const double *cm_atlas_face_qc(const cm_atlas *a) { return a->face_qc; }
const cm_chart_info *cm_atlas_charts(const cm_atlas *a, size_t *n)
{
    *n = (size_t)a->n_charts;
    return a->charts;
}
const cm_atlas_stats *cm_atlas_statistics(const cm_atlas *a) { return &a->stats; }

#define NOMEM() cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory")

/* Halving charts for packing (pack_split.h): at most this many charts, the
 * efficiency it aims at (issue goal: 0.65 of the square), the seam ratio it
 * may not exceed (the charts' goal of 8), and the halvings it may try. */
#define ATLAS_PACK_SPLIT_MAX_CHARTS 12
#define ATLAS_PACK_TARGET 0.65
#define ATLAS_PACK_SPLIT_MAX_SEAM 8.0
#define ATLAS_PACK_SPLIT_TRIALS 6
/* A chart whose 3D up has less than this share of its extent in the chart
 * (a floor, a ceiling) has no up direction for orient_up. */
#define ATLAS_UP_MIN 0.2

/* An accepted chart: its region and its map (both owned). */
typedef cm_chart_pair chart;

/* The work of one build; everything is freed in one place. */
typedef struct build {
    const cm_mesh *mesh;
    const cm_atlas_options *opts;
    cm_chart_bounds bounds;   /* the atlas's bounds */
    cm_chart_bounds loose;    /* the same with a looser QC mean, for a first pass */
    int max_charts;
    cm_region **queue;      /* FIFO: [head, tail) */
    size_t head, tail, cap;
    chart *charts;
    int32_t n_charts, cap_charts;
    cm_atlas_stats *st;
} build;

static cm_status push(build *B, cm_region *r, cm_error *err)
{
    if (B->tail == B->cap) {
        if (B->head > 0) {
            memmove(B->queue, B->queue + B->head, (B->tail - B->head) * sizeof *B->queue);
            B->tail -= B->head;
            B->head = 0;
        }
        if (B->tail == B->cap) {
            size_t cap = B->cap ? 2 * B->cap : 64;
            cm_region **q = realloc(B->queue, cap * sizeof *q);
            if (!q) { cm_region_free(r); return NOMEM(); }
            B->queue = q;
            B->cap = cap;
        }
    }
    B->queue[B->tail++] = r;
    return CM_OK;
}

static cm_status add_chart(build *B, cm_region *r, cm_chart_map *m, cm_error *err)
{
    if (B->n_charts >= B->max_charts) {
        cm_region_free(r);
        cm_chart_map_free(m);
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1,
                       "the mesh needs more than %d charts to meet the bounds (max_charts)", B->max_charts);
    }
    if (B->n_charts == B->cap_charts) {
        int32_t cap = B->cap_charts ? 2 * B->cap_charts : 16;
        chart *c = realloc(B->charts, (size_t)cap * sizeof *c);
        if (!c) { cm_region_free(r); cm_chart_map_free(m); return NOMEM(); }
        B->charts = c;
        B->cap_charts = cap;
    }
    B->charts[B->n_charts].r = r;
    B->charts[B->n_charts].m = m;
    B->n_charts++;
    return CM_OK;
}

/* What processing one region produced, merged into the build in queue
 * order (so that two regions can be processed at once and the result is
 * the same as one after the other). */
typedef struct task {
    cm_region *r;              /* in: the region (consumed) */
    cm_region *chart;          /* out: an accepted chart and its map, or NULL */
    cm_chart_map *map;
    cm_region **children;      /* out: halves to queue, n_children */
    int32_t n_children;
    int32_t maps_tried, splits, cut_generators, holes_joined, slits, kappa;
    cm_status status;
    cm_error err;
} task;

static cm_status accept(task *T, cm_region *r, cm_chart_map *m)
{
    T->kappa += m->kappa_projected;
    r->kappa_projected = m->kappa_projected;
    T->chart = r;
    T->map = m;
    return CM_OK;
}

/* Halve r into the task's children; r is consumed. */
static cm_status split(task *T, cm_region *r, cm_error *err)
{
    uint8_t *side = malloc((size_t)r->nf + 1);
    if (!side) { cm_region_free(r); return NOMEM(); }
    cm_region **subs = NULL;
    int32_t n = 0;
    cm_status s = cm_region_bisect(r, side, err);
    if (s == CM_OK) s = cm_region_subsets(r, side, &subs, &n, err);
    free(side);
    cm_region_free(r);
    if (s != CM_OK) return s;
    T->splits++;
    T->children = subs;
    T->n_children = n;
    return CM_OK;
}

/* The disk that r's cut graph through the terminals makes (a new region,
 * with *rloc: its vertex -> r's vertex), or NULL when the cut cannot be made
 * (a closed genus-0 region without two terminals): the caller halves r. */
static cm_status cut_region(const cm_region *r, const int32_t *terminals, int32_t nt,
                            cm_region **out, int32_t **rloc, cm_error *err)
{
    *out = NULL;
    *rloc = NULL;
    cm_cut_result *c = NULL;
    cm_error e;
    cm_status s = cm_cut_to_disk(r->pos, r->nv, r->tri, r->nf, NULL, terminals, nt, &c, &e);
    if (s == CM_ERR_NOMEM) { if (err) *err = e; return s; }
    if (s != CM_OK) return CM_OK;
    cm_region *d = cm_region_create(c->nv, c->nf);
    int32_t *loc = malloc(((size_t)c->nv + 1) * sizeof *loc);
    if (!d || !loc) {
        cm_region_free(d);
        free(loc);
        cm_cut_result_free(c);
        return NOMEM();
    }
    for (int32_t v = 0; v < c->nv; v++) {
        memcpy(d->pos + 3 * (size_t)v, r->pos + 3 * (size_t)c->vert_src[v], 3 * sizeof *d->pos);
        d->vsrc[v] = r->vsrc[c->vert_src[v]];
        loc[v] = c->vert_src[v];
    }
    memcpy(d->tri, c->tri, 3 * (size_t)c->nf * sizeof *d->tri);
    memcpy(d->fsrc, r->fsrc, (size_t)r->nf * sizeof *d->fsrc); /* same face order */
    d->piece = r->piece;
    d->splits = r->splits;
    d->strict = r->strict;
    d->generators = c->generators;
    d->holes_joined = c->holes_joined;
    d->slits = nt;
    cm_cut_result_free(c);
    *out = d;
    *rloc = loc;
    return CM_OK;
}

/* Slits per region before it is halved instead: each costs a map of the
 * region, and a chart that needs more is better as two. */
#define MAX_SLITS 12

/* One region off the queue: a chart (as it is, or cut open along its cut
 * graph and slits to the vertices that spoil its map), or halves. */
static cm_status process(const build *B, task *T, cm_error *err)
{
    cm_region *r = T->r;
    T->r = NULL;
    int32_t loops, euler;
    cm_region_topology(r, &loops, &euler);
    int32_t terminals[MAX_SLITS + 2];
    int32_t nt = 0;
    cm_status s = CM_OK;
    if (r->nf > 1 && loops == 0 && euler == 2) {
        if ((s = cm_cones_initial(r, terminals, err)) != CM_OK) { cm_region_free(r); return s; }
        nt = 2;
    }
    int is_disk = loops == 1 && euler == 1;
    cm_chart_failure last_failure = CM_CHART_OK;
    double last_excess = INFINITY;
    for (;;) {
        cm_region *disk = NULL;
        int32_t *rloc = NULL;
        if (r->nf > 1 && (!is_disk || nt > 0)) {
            s = cut_region(r, terminals, nt, &disk, &rloc, err);
            if (s != CM_OK) { cm_region_free(r); return s; }
            if (!disk) break;
        }
        const cm_region *target = disk ? disk : r;
        cm_chart_map *m = NULL;
        T->maps_tried++;
        const cm_chart_bounds *bounds = r->strict ? &B->bounds : &B->loose;
        s = cm_chart_map_region(target, &B->opts->map, bounds, &m, err);
        if (s != CM_OK) { free(rloc); cm_region_free(disk); cm_region_free(r); return s; }
        if (m->ok || r->nf == 1) {
            free(rloc);
            if (disk) {
                T->cut_generators += disk->generators;
                T->holes_joined += disk->holes_joined;
                T->slits += disk->slits;
                cm_region_free(r);
                return accept(T, disk, m);
            }
            return accept(T, r, m);
        }
#ifdef CM_ATLAS_TRACE /* -DCM_ATLAS_TRACE: why each try failed, on stderr */
        fprintf(stderr, "atlas: region of %d faces (piece %d, %d splits, loops %d, euler %d, %d slits): %s\n",
                r->nf, r->piece, r->splits, loops, euler, nt, m->reason);
#endif
        int32_t next[4];
        int32_t n_next = 0;
        if (nt < MAX_SLITS && m->mapped &&
            (m->failure == CM_CHART_QC_MEAN || m->failure == CM_CHART_QC_P99 || m->failure == CM_CHART_AREA)) {
            int32_t *loc = rloc;
            int32_t *ident = NULL;
            if (!loc) {
                ident = malloc(((size_t)r->nv + 1) * sizeof *ident);
                if (!ident) { cm_chart_map_free(m); cm_region_free(r); return NOMEM(); }
                for (int32_t v = 0; v < r->nv; v++) ident[v] = v;
                loc = ident;
            }
            /* a slit that did not take a tenth off the excess of the
             * failing figure will not be followed by better ones */
            double excess = m->failure == CM_CHART_AREA ? bounds->min_area_log2 - m->area_p1
                          : m->failure == CM_CHART_QC_MEAN ? m->qc_mean - bounds->max_qc_mean
                          : m->qc_p99 - bounds->max_qc_p99;
            int32_t room = MAX_SLITS - nt < 4 ? MAX_SLITS - nt : 4;
            if (nt == 0 || m->failure != last_failure || excess < 0.9 * last_excess)
                n_next = cm_cones_next(r, target, loc, m, terminals, nt, next, room, &s, err);
            last_failure = m->failure;
            last_excess = excess;
            free(ident);
        }
        cm_chart_map_free(m);
        free(rloc);
        cm_region_free(disk);
        if (s != CM_OK) { cm_region_free(r); return s; }
        if (n_next == 0) break;
        for (int32_t i = 0; i < n_next; i++) terminals[nt++] = next[i];
    }
    return split(T, r, err);
}

/* A task on a thread: the status and error go into the task. */
typedef struct task_run { const build *B; task *T; } task_run;

static void *task_main(void *arg)
{
    task_run *tr = arg;
    cm_error_clear(&tr->T->err);
    tr->T->status = process(tr->B, tr->T, &tr->T->err);
    return NULL;
}

/* Merge a finished task into the build (queue order); frees what it
 * does not keep. */
static cm_status merge(build *B, task *T, cm_error *err)
{
    cm_status s = T->status;
    if (s != CM_OK && err) *err = T->err;
    B->st->maps_tried += T->maps_tried;
    B->st->splits += T->splits;
    B->st->cut_generators += T->cut_generators;
    B->st->holes_joined += T->holes_joined;
    B->st->slits += T->slits;
    B->st->kappa_projected += T->kappa;
    if (T->chart) {
        if (s == CM_OK) s = add_chart(B, T->chart, T->map, err);
        else { cm_region_free(T->chart); cm_chart_map_free(T->map); }
    }
    for (int32_t i = 0; i < T->n_children; i++) {
        if (s == CM_OK) s = push(B, T->children[i], err);
        else cm_region_free(T->children[i]);
    }
    free(T->children);
    cm_region_free(T->r);
    memset(T, 0, sizeof *T);
    return s;
}

/* Regions below this many faces are processed one at a time: a thread
 * costs more than their map. */
#define PARALLEL_MIN_FACES 2000

/* Process the queue until it is empty, two regions at a time when both
 * are big enough (the pipeline is single-threaded below 50K faces, and the
 * machine has two cores at least); merged in queue order, so the charts
 * are the same as with one thread. */
static cm_status drain_queue(build *B, cm_error *err)
{
    cm_status s = CM_OK;
    while (s == CM_OK && B->head < B->tail) {
        task T[2];
        memset(T, 0, sizeof T);
        int n = 1;
        T[0].r = B->queue[B->head++];
        if (B->head < B->tail && T[0].r->nf >= PARALLEL_MIN_FACES && B->queue[B->head]->nf >= PARALLEL_MIN_FACES) {
            T[1].r = B->queue[B->head++];
            n = 2;
        }
        pthread_t th;
        task_run tr[2] = {{B, &T[0]}, {B, &T[1]}};
        int threaded = n == 2 && pthread_create(&th, NULL, task_main, &tr[1]) == 0;
        task_main(&tr[0]);
        if (n == 2 && threaded) pthread_join(th, NULL);
        else if (n == 2) task_main(&tr[1]);
        for (int i = 0; i < n; i++) {
            cm_status m = merge(B, &T[i], s == CM_OK ? err : NULL);
            if (s == CM_OK) s = m;
        }
    }
    return s;
}

/* The packer's options from the atlas's. */
static void pack_options(const cm_atlas_options *o, cm_pack_options *po)
{
    memset(po, 0, sizeof *po);
    po->resolution = o->resolution > 0 ? o->resolution : 1024;
    po->padding = o->padding > 0 ? o->padding : 2;
    po->rotation = o->rotation == CM_ATLAS_ROTATE_QUARTER ? CM_PACK_ROTATE_QUARTER
                   : o->rotation == CM_ATLAS_ROTATE_NONE  ? CM_PACK_ROTATE_NONE
                                                          : CM_PACK_ROTATE_FREE;
    po->texel_density = o->texel_density;
    po->max_pages = o->max_pages;
    po->orient_up = o->orient_up;
}

/* The group of each chart (cm_atlas_options.face_group; 0 without): that
 * of its faces, which must agree. */
static cm_status chart_groups(const build *B, int32_t *group, cm_error *err)
{
    const int32_t *fg = B->opts->face_group;
    for (int32_t i = 0; i < B->n_charts; i++) {
        const cm_region *r = B->charts[i].r;
        group[i] = 0;
        if (!fg || r->nf == 0) continue;
        group[i] = fg[r->fsrc[0]];
        if (group[i] < 0)
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, r->fsrc[0], "face_group of face %d is negative (%d)",
                           (int)r->fsrc[0], (int)group[i]);
        for (int32_t f = 1; f < r->nf; f++)
            if (fg[r->fsrc[f]] != group[i])
                return cm_fail(err, CM_ERR_BAD_OPTION, 0, r->fsrc[f],
                               "chart %d spans face groups %d and %d (faces %d and %d): faces of different "
                               "groups must not share a vertex", (int)i, (int)group[i], (int)fg[r->fsrc[f]],
                               (int)r->fsrc[0], (int)r->fsrc[f]);
    }
    return CM_OK;
}

/* Pack each group's charts into a square of its own (all charts one group
 * without face_group); the report is the groups' together: mean
 * efficiency, smallest gaps and density, most pages, trials and turns
 * summed. */
static cm_status pack_groups(const cm_pack_chart *pc, int32_t nc, const int32_t *group, const cm_pack_options *po,
                             cm_pack_transform *tr, cm_pack_report *rep, int32_t *n_groups, cm_error *err)
{
    int32_t gmax = 0;
    for (int32_t i = 0; i < nc; i++) gmax = group[i] > gmax ? group[i] : gmax;
    if (gmax == 0) {
        *n_groups = 1;
        return cm_pack_charts(pc, nc, po, tr, rep, err);
    }
    cm_pack_chart *sub = malloc(((size_t)nc + 1) * sizeof *sub);
    cm_pack_transform *st = malloc(((size_t)nc + 1) * sizeof *st);
    int32_t *idx = malloc(((size_t)nc + 1) * sizeof *idx);
    if (!sub || !st || !idx) { free(sub); free(st); free(idx); return NOMEM(); }
    cm_pack_report all;
    memset(&all, 0, sizeof all);
    all.min_gap_texels = all.min_border_texels = all.texels_per_unit = INFINITY;
    all.first_unscaled = -1;
    int32_t ng = 0;
    cm_status s = CM_OK;
    for (int32_t g = 0; g <= gmax && s == CM_OK; g++) {
        int32_t m = 0;
        for (int32_t i = 0; i < nc; i++)
            if (group[i] == g) { idx[m] = i; sub[m++] = pc[i]; }
        if (m == 0) continue;
        cm_pack_report r;
        s = cm_pack_charts(sub, m, po, st, &r, err);
        if (s != CM_OK) break;
        for (int32_t k = 0; k < m; k++) tr[idx[k]] = st[k];
        ng++;
        all.efficiency += r.efficiency;
        all.min_gap_texels = fmin(all.min_gap_texels, r.min_gap_texels);
        all.min_border_texels = fmin(all.min_border_texels, r.min_border_texels);
        all.texels_per_unit = fmin(all.texels_per_unit, r.texels_per_unit);
        all.charts += r.charts;
        if (r.first_unscaled >= 0 && all.first_unscaled < 0) all.first_unscaled = idx[r.first_unscaled];
        all.unscaled_charts += r.unscaled_charts;
        all.pages = r.pages > all.pages ? r.pages : all.pages;
        all.trials += r.trials;
        all.turned += r.turned;
    }
    free(sub);
    free(st);
    free(idx);
    if (s != CM_OK) return s;
    all.efficiency /= ng > 0 ? ng : 1;
    *rep = all;
    *n_groups = ng;
    return CM_OK;
}

/* The direction in a chart's uv that 3D +y (glTF's up) maps to: the
 * gradient of y over the uv plane, summed over the faces weighted by their
 * uv area (each face's gradient is M^-1 dy for its uv edge matrix M; times
 * det M / 2 that needs no division). Below ATLAS_UP_MIN of the chart's
 * scale (a floor, a ceiling: up is across the chart), none. */
static void up_direction(const cm_region *r, const double *uv, double up[2])
{
    double gx = 0, gy = 0, a = 0, a3 = 0;
    for (int32_t f = 0; f < r->nf; f++) {
        const int32_t *t = r->tri + 3 * (size_t)f;
        const double *p0 = uv + 2 * t[0], *p1 = uv + 2 * t[1], *p2 = uv + 2 * t[2];
        const double du1 = p1[0] - p0[0], dv1 = p1[1] - p0[1], du2 = p2[0] - p0[0], dv2 = p2[1] - p0[1];
        const double dy1 = r->pos[3 * t[1] + 1] - r->pos[3 * t[0] + 1], dy2 = r->pos[3 * t[2] + 1] - r->pos[3 * t[0] + 1];
        const double det = du1 * dv2 - dv1 * du2, sg = det > 0 ? 0.5 : det < 0 ? -0.5 : 0;
        gx += sg * (dv2 * dy1 - dv1 * dy2);
        gy += sg * (du1 * dy2 - du2 * dy1);
        a += 0.5 * fabs(det);
    }
    a3 = cm_region_area(r);
    up[0] = up[1] = 0;
    /* |gradient| is 3D length per uv length: over the uv area it sums to
     * about sqrt(a * a3) when the chart faces sideways */
    if (a > 0 && a3 > 0 && hypot(gx, gy) > ATLAS_UP_MIN * sqrt(a * a3)) {
        up[0] = gx;
        up[1] = gy;
    }
}

/* Pack the charts and lay the UVs, corners and per-face arrays out. */
static cm_status assemble(build *B, cm_atlas *A, cm_error *err)
{
    const cm_mesh *mesh = B->mesh;
    int32_t nc = B->n_charts;
    cm_pack_chart *pc = calloc((size_t)nc + 1, sizeof *pc);
    cm_pack_transform *tr = calloc((size_t)nc + 1, sizeof *tr);
    if (!pc || !tr) { free(pc); free(tr); return NOMEM(); }
    int64_t n_uv = 0;
    for (int32_t i = 0; i < nc; i++) {
        const cm_region *r = B->charts[i].r;
        pc[i].uv = B->charts[i].m->uv;
        pc[i].n_uv = r->nv;
        pc[i].tri = r->tri;
        pc[i].n_tri = r->nf;
        pc[i].area3d = cm_region_area(r);
        if (B->opts->orient_up) up_direction(r, B->charts[i].m->uv, pc[i].up);
        n_uv += r->nv;
    }
    cm_pack_options po;
    pack_options(B->opts, &po);
    cm_pack_report rep;
    double t0 = cm_now();
    int32_t *group = malloc(((size_t)nc + 1) * sizeof *group);
    cm_status s = group ? chart_groups(B, group, err) : NOMEM();
    if (s == CM_OK) s = pack_groups(pc, nc, group, &po, tr, &rep, &B->st->pack_groups, err);
    B->st->time_pack = cm_now() - t0;
    if (s != CM_OK) { free(pc); free(tr); free(group); return s; }
    B->st->pack_efficiency = rep.efficiency;
    B->st->pack_min_gap_texels = rep.min_gap_texels;
    B->st->pack_min_border_texels = rep.min_border_texels;
    B->st->texels_per_unit = rep.texels_per_unit;
    B->st->resolution = po.resolution;
    B->st->padding = po.padding;
    B->st->pack_pages = rep.pages;
    B->st->pack_trials = rep.trials;
    B->st->pack_turned = rep.turned;
    B->st->pack_upright = rep.upright;
    B->st->rotation = B->opts->rotation;

    /* Faces left out of every piece (a repeated vertex index) take the
     * first UV vertex of each corner's vertex, or one of their own at the
     * origin: their UV triangle is degenerate like their 3D one. */
    int32_t nf = mesh->nf;
    A->nf = nf;
    A->corner_uv = malloc((3 * (size_t)nf + 1) * sizeof *A->corner_uv);
    A->face_reversed = calloc((size_t)nf + 1, 1);
    A->face_chart = malloc(((size_t)nf + 1) * sizeof *A->face_chart);
    A->face_qc = calloc((size_t)nf + 1, sizeof *A->face_qc);
    A->charts = calloc((size_t)nc + 1, sizeof *A->charts);
    int32_t *first_uv = malloc(((size_t)mesh->nv + 1) * sizeof *first_uv);
    size_t cap_uv = (size_t)n_uv + 3 * (size_t)B->st->repeated_index_faces + 1;
    A->uv = malloc(2 * cap_uv * sizeof *A->uv);
    A->uv_vertex = malloc(cap_uv * sizeof *A->uv_vertex);
    if (!A->corner_uv || !A->face_reversed || !A->face_chart || !A->face_qc || !A->charts ||
        !first_uv || !A->uv || !A->uv_vertex) {
        free(pc); free(tr); free(first_uv); free(group);
        return NOMEM();
    }
    for (int32_t f = 0; f < nf; f++) {
        A->face_chart[f] = -1;
        A->corner_uv[3 * f] = A->corner_uv[3 * f + 1] = A->corner_uv[3 * f + 2] = -1;
    }
    for (int32_t v = 0; v < mesh->nv; v++) first_uv[v] = -1;
    int32_t base = 0;
    for (int32_t i = 0; i < nc; i++) {
        const cm_region *r = B->charts[i].r;
        const cm_chart_map *m = B->charts[i].m;
        cm_pack_apply(&tr[i], m->uv, r->nv, A->uv + 2 * (size_t)base);
        for (int32_t v = 0; v < r->nv; v++) {
            A->uv_vertex[base + v] = r->vsrc[v];
            if (first_uv[r->vsrc[v]] < 0) first_uv[r->vsrc[v]] = base + v;
        }
        for (int32_t f = 0; f < r->nf; f++) {
            int32_t F = r->fsrc[f];
            const int32_t *it = mesh->tri + 3 * (size_t)F;
            int32_t loc[3];
            for (int k = 0; k < 3; k++) {
                loc[k] = -1;
                for (int j = 0; j < 3; j++)
                    if (r->vsrc[r->tri[3 * f + j]] == it[k]) loc[k] = r->tri[3 * f + j];
                if (loc[k] < 0) {
                    free(pc); free(tr); free(first_uv); free(group);
                    return cm_fail(err, CM_ERR_INTERNAL, 0, F, "chart %d: face %d lost its corner %d", i, F, k);
                }
                A->corner_uv[3 * F + k] = base + loc[k];
            }
            /* Same cyclic order as the input, or reversed. */
            int32_t a = r->tri[3 * f];
            int k0 = loc[0] == a ? 0 : loc[1] == a ? 1 : 2;
            A->face_reversed[F] = loc[(k0 + 1) % 3] != r->tri[3 * f + 1];
            A->face_chart[F] = i;
            A->face_qc[F] = m->face_qc[f];
        }
        cm_chart_info *ci = &A->charts[i];
        ci->faces = r->nf;
        ci->uv_vertices = r->nv;
        ci->area3d = pc[i].area3d;
        ci->qc_mean = m->qc_mean;
        ci->qc_p99 = m->qc_p99;
        ci->area_p1 = m->area_p1;
        ci->piece = r->piece;
        ci->generators = r->generators;
        ci->holes_joined = r->holes_joined;
        ci->splits = r->splits;
        ci->group = group[i];
        ci->slits = r->slits;
        ci->kappa_projected = r->kappa_projected;
        base += r->nv;
    }
    for (int32_t f = 0; f < nf; f++) {
        if (A->face_chart[f] >= 0) continue;
        for (int k = 0; k < 3; k++) {
            int32_t v = mesh->tri[3 * f + k];
            if (first_uv[v] < 0) {
                A->uv[2 * (size_t)base] = A->uv[2 * (size_t)base + 1] = 0;
                A->uv_vertex[base] = v;
                first_uv[v] = base++;
            }
            A->corner_uv[3 * f + k] = first_uv[v];
        }
    }
    A->n_uv = base;
    A->n_charts = nc;
    free(pc);
    free(group);
    free(tr);
    free(first_uv);
    return CM_OK;
}

/* Quality of the whole atlas from the final UVs: QC, area percentiles,
 * seams, and the exact flip and overlap count (overlap.h). */
static cm_status measure(const cm_mesh *mesh, cm_atlas *A, cm_error *err)
{
    cm_atlas_stats *st = &A->stats;
    int32_t nf = mesh->nf;
    double *a3 = malloc(((size_t)nf + 1) * sizeof *a3);
    int32_t *otri = malloc((3 * (size_t)nf + 1) * sizeof *otri);
    if (!a3 || !otri) { free(a3); free(otri); return NOMEM(); }
    double t3 = 0, q = 0;
    int32_t m = 0;
    for (int32_t f = 0; f < nf; f++) {
        const int32_t *t = mesh->tri + 3 * (size_t)f;
        a3[f] = A->face_chart[f] >= 0 ? cm_triangle_area3(mesh->pos + 3 * (size_t)t[0], mesh->pos + 3 * (size_t)t[1],
                                              mesh->pos + 3 * (size_t)t[2]) : 0;
        t3 += a3[f];
        q += a3[f] * A->face_qc[f];
        if (a3[f] > 0 && A->face_qc[f] > st->qc_max) st->qc_max = A->face_qc[f];
        if (A->face_chart[f] < 0 || !(a3[f] > 0)) continue;
        int32_t c[3] = {A->corner_uv[3 * f], A->corner_uv[3 * f + 1], A->corner_uv[3 * f + 2]};
        if (A->face_reversed[f]) { int32_t x = c[1]; c[1] = c[2]; c[2] = x; }
        memcpy(otri + 3 * (size_t)m, c, sizeof c);
        m++;
    }
    st->qc_mean = t3 > 0 ? q / t3 : 1;
    st->qc_p99 = cm_weighted_percentile(A->face_qc, a3, nf, 99);
    free(a3);
    static const double levels[3] = {1, 5, 50};
    double pct[3] = {0, 0, 0};
    cm_status s = cm_area_ratio_percentiles(mesh->pos, mesh->nv, mesh->tri, A->uv, A->n_uv, A->corner_uv,
                                            nf, levels, 3, pct, err);
    st->area_p1 = pct[0];
    st->area_p5 = pct[1];
    st->area_p50 = pct[2];
    /* Overlaps within each packing group (groups have squares of their
     * own, which lie on top of each other by design). */
    int32_t gmax = 0;
    for (int32_t i = 0; i < A->n_charts; i++) gmax = A->charts[i].group > gmax ? A->charts[i].group : gmax;
    st->flipped_faces = st->degenerate_uv_faces = st->overlapping_pairs = 0;
    int32_t *gtri = gmax > 0 ? malloc((3 * (size_t)m + 1) * sizeof *gtri) : NULL;
    if (gmax > 0 && !gtri) s = NOMEM();
    for (int32_t g = 0; g <= gmax && s == CM_OK; g++) {
        const int32_t *t = otri;
        int32_t mg = m;
        if (gmax > 0) {
            mg = 0;
            int32_t k = 0;
            for (int32_t f = 0; f < nf; f++) {
                const int32_t c = A->face_chart[f];
                if (c < 0 || !(cm_triangle_area3(mesh->pos + 3 * (size_t)mesh->tri[3 * f],
                                                 mesh->pos + 3 * (size_t)mesh->tri[3 * f + 1],
                                                 mesh->pos + 3 * (size_t)mesh->tri[3 * f + 2]) > 0))
                    continue;
                if (A->charts[c].group == g) memcpy(gtri + 3 * (size_t)mg++, otri + 3 * (size_t)k, 3 * sizeof *gtri);
                k++;
            }
            t = gtri;
            if (mg == 0) continue;
        }
        cm_overlap_report rep;
        s = cm_uv_overlap_count(A->uv, A->n_uv, t, mg, NULL, &rep, err);
        if (s != CM_OK) break;
        st->flipped_faces += rep.flipped;
        st->degenerate_uv_faces += rep.degenerate;
        st->overlapping_pairs += rep.overlapping_pairs;
    }
    free(gtri);
    free(otri);
    if (s != CM_OK) return s;
    cm_seam_report sr;
    s = cm_seam_ratio(mesh->pos, mesh->nv, mesh->tri, A->corner_uv, nf, &sr, err);
    if (s != CM_OK) return s;
    st->seam_length = sr.length;
    st->seam_ratio = sr.ratio;
    return CM_OK;
}

/* The mesh as one region (identity maps), to judge its own one-chart map. */
static cm_region *whole_region(const cm_mesh *mesh)
{
    cm_region *r = cm_region_create(mesh->nv, mesh->nf);
    if (!r) return NULL;
    memcpy(r->pos, mesh->pos, 3 * (size_t)mesh->nv * sizeof *r->pos);
    memcpy(r->tri, mesh->tri, 3 * (size_t)mesh->nf * sizeof *r->tri);
    for (int32_t v = 0; v < mesh->nv; v++) r->vsrc[v] = v;
    for (int32_t f = 0; f < mesh->nf; f++) r->fsrc[f] = f;
    return r;
}

/* Statistics of a single-chart atlas from the pipeline's own. */
static void single_stats(cm_atlas *A)
{
    const cm_stats *s = cm_result_stats(A->single);
    cm_atlas_stats *st = &A->stats;
    st->charts = 1;
    st->single = 1;
    st->pieces = 1;
    st->components = 1;
    st->uv_vertices = (int64_t)cm_result_vertex_count(A->single);
    st->qc_mean = s->qc_mean;
    st->qc_p99 = s->qc_p99;
    st->qc_max = s->qc_max;
    st->flipped_faces = s->flipped_faces;
    st->unreferenced_vertices = (int32_t)s->unreferenced_vertices;
}

/* The one-chart pipeline on the mesh as it is. *res is NULL (and CM_OK
 * returned) when the mesh is not a disk in auto mode. */
static cm_status try_single(const cm_mesh *mesh, const cm_atlas_options *o, int required,
                            cm_result **res, cm_error *err)
{
    *res = NULL;
    if (!required) {
        cm_topology *t = NULL;
        cm_status s = cm_topology_build(mesh, 1, &t, NULL);
        cm_topology_free(t);
        if (s != CM_OK) return CM_OK;
    }
    return cm_parameterize(mesh, &o->map, res, err);
}

cm_status cm_atlas_build(const cm_mesh *mesh, const cm_atlas_options *opts,
                         cm_atlas **out, cm_error *err)
{
    cm_error_clear(err);
    if (!out) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_atlas_build: out is NULL");
    *out = NULL;
    if (!mesh || !opts) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_atlas_build: mesh or options is NULL");
    double t0 = cm_now();
    cm_atlas *A = calloc(1, sizeof *A);
    if (!A) return NOMEM();
    cm_atlas_stats *st = &A->stats;
    st->vertices = mesh->nv;
    st->triangles = mesh->nf;
    build B;
    memset(&B, 0, sizeof B);
    B.mesh = mesh;
    B.opts = opts;
    B.st = st;
    B.bounds.max_qc_mean = opts->max_qc_mean > 0 ? opts->max_qc_mean : 1.05;
    B.bounds.max_qc_p99 = opts->max_qc_p99 > 0 ? opts->max_qc_p99 : 1.3;
    B.bounds.min_area_log2 = opts->min_area_log2 != 0 ? opts->min_area_log2 : -2;
    B.loose = B.bounds;
    B.loose.max_qc_mean = 1 + 3 * (B.bounds.max_qc_mean - 1);
    B.max_charts = opts->max_charts > 0 ? opts->max_charts : 4096;
    cm_status s = CM_OK;

    /* 1. Single: the one-chart pipeline, when asked for, when a prescribed
     * boundary needs it, or when the mesh is a disk whose map is good. */
    int prescribed = opts->map.boundary != CM_BOUNDARY_NATURAL;
    if (opts->charts == CM_CHARTS_SINGLE || prescribed) {
        if (opts->charts != CM_CHARTS_SINGLE) {
            cm_topology *t = NULL;
            cm_error e;
            s = cm_topology_build(mesh, 1, &t, &e);
            cm_topology_free(t);
            if (s != CM_OK) {
                cm_atlas_free(A);
                return cm_fail(err, CM_ERR_BAD_OPTION, 0, e.index,
                               "the %s boundary maps one disk as a single chart, and this mesh is not one (%s): "
                               "use the natural boundary for charts", cm_boundary_name(opts->map.boundary), e.message);
            }
        }
        s = try_single(mesh, opts, 1, &A->single, err);
        if (s != CM_OK) { cm_atlas_free(A); return s; }
        single_stats(A);
        st->time_total = cm_now() - t0;
        *out = A;
        return CM_OK;
    }
    cm_result *res = NULL;
    cm_error e1;
    s = try_single(mesh, opts, 0, &res, &e1);
    if (s == CM_ERR_NOMEM || s == CM_ERR_CANCELED) { cm_atlas_free(A); if (err) *err = e1; return s; }
    if (s == CM_OK && res) {
        cm_region *whole = whole_region(mesh);
        /* judged by the same code as every chart */
        cm_chart_map *cm = NULL;
        if (whole) s = cm_chart_map_judge(whole, &B.bounds, cm_result_uv(res), cm_result_face_qc(res), &cm, err);
        else s = NOMEM();
        cm_region_free(whole);
        if (s != CM_OK) { cm_result_free(res); cm_atlas_free(A); return s; }
        int ok = cm->ok;
        st->area_p1 = cm->area_p1;
        st->overlapping_pairs = cm->overlapping_pairs;
        cm_chart_map_free(cm);
        st->maps_tried++;
        if (ok) {
            A->single = res;
            single_stats(A);
            st->time_total = cm_now() - t0;
            *out = A;
            return CM_OK;
        }
        cm_result_free(res);
    }

    /* 2. Pieces, 3. the chart loop, 4. packing. */
    double tp = cm_now();
    cm_region **regs = NULL;
    int32_t nreg = 0;
    cm_pieces *P = NULL;
    s = cm_regions_from_mesh(mesh->pos, mesh->nv, mesh->tri, mesh->nf, &regs, &nreg, &P, err);
    if (s != CM_OK) { cm_atlas_free(A); return s; }
    st->components = P->components;
    st->pieces = P->count;
    st->nonmanifold_edges = P->nonmanifold_edges;
    st->nonmanifold_vertices = P->nonmanifold_vertices;
    st->vertices_split = P->vertices_split;
    st->faces_reversed = P->faces_reversed;
    st->orientation_cuts = P->orientation_cuts;
    st->unreferenced_vertices = P->unreferenced_vertices;
    st->repeated_index_faces = P->repeated_index_faces;
    st->duplicate_faces = P->duplicate_faces;
    cm_pieces_free(P);
    st->time_pieces = cm_now() - tp;
    double tc = cm_now();
    for (int32_t i = 0; i < nreg; i++) {
        if (s == CM_OK) s = push(&B, regs[i], err);
        else cm_region_free(regs[i]);
    }
    free(regs);
    /* The QC mean bound holds for the atlas when it holds for its area-
     * weighted mean over the charts, so charts may first pass a looser
     * bound; then, while the atlas's mean is above the bound, the chart
     * that adds most to the excess is made again under the bound itself. */
    for (;;) {
        s = drain_queue(&B, err);
        if (s != CM_OK) break;
        double area = 0, excess = 0, worst = 0;
        int32_t w = -1;
        for (int32_t i = 0; i < B.n_charts; i++) {
            double a = cm_region_area(B.charts[i].r), e = a * (B.charts[i].m->qc_mean - 1);
            area += a;
            excess += e;
            if (!B.charts[i].r->strict && e > worst) { worst = e; w = i; }
        }
        if (w < 0 || area <= 0 || 1 + excess / area <= B.bounds.max_qc_mean) break;
        cm_region *r = B.charts[w].r;
        cm_chart_map_free(B.charts[w].m);
        B.charts[w] = B.charts[--B.n_charts];
        r->strict = 1;
        s = push(&B, r, err);
    }
    st->time_charts = cm_now() - tc;
    /* 5. A few charts whose outlines leave the square mostly empty are
     * halved, keeping their maps, while that pays (pack_split.h). Many
     * charts pack well already, a texel density fixes the scale, and
     * groups pack apart (not measured by its trials). */
    if (s == CM_OK && B.n_charts <= ATLAS_PACK_SPLIT_MAX_CHARTS && opts->texel_density == 0 && !opts->face_group) {
        double ts = cm_now();
        cm_pack_split_options so;
        memset(&so, 0, sizeof so);
        pack_options(opts, &so.pack);
        so.target_efficiency = ATLAS_PACK_TARGET;
        so.max_seam_ratio = ATLAS_PACK_SPLIT_MAX_SEAM;
        so.max_splits = ATLAS_PACK_SPLIT_TRIALS;
        so.bounds = B.bounds;
        cm_pack_split_report sr;
        s = cm_pack_split(mesh, &B.charts, &B.n_charts, &B.cap_charts, &so, &sr, err);
        st->pack_split_trials = sr.trials;
        st->pack_split_kept = sr.kept;
        st->time_pack_split = cm_now() - ts;
    }
    if (s == CM_OK) s = assemble(&B, A, err);
    double tk = cm_now();
    if (s == CM_OK) s = measure(mesh, A, err);
    st->time_check = cm_now() - tk;
    st->charts = A->n_charts;
    st->uv_vertices = A->n_uv;
    for (size_t i = B.head; i < B.tail; i++) cm_region_free(B.queue[i]);
    free(B.queue);
    for (int32_t i = 0; i < B.n_charts; i++) {
        cm_region_free(B.charts[i].r);
        cm_chart_map_free(B.charts[i].m);
    }
    free(B.charts);
    if (s != CM_OK) { cm_atlas_free(A); return s; }
    st->time_total = cm_now() - t0;
    *out = A;
    return CM_OK;
}
