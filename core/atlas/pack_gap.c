/* pack_gap.c - closest pair of segments from different charts, on a grid.
 *
 * Each segment is entered in every grid cell its box, grown by horizon / 2,
 * covers; entries are sorted by cell, and within a cell every pair from two
 * charts is measured (segment distance: 0 if they cross, else the least of
 * the four endpoint-to-segment distances). The grid's side is the horizon,
 * so a segment enters few cells unless it is long; a segment longer than
 * CM_GAP_MAX_CELLS cells per axis (far beyond any chart's boundary edge in
 * a packed atlas) is refused as CM_ERR_BAD_OPTION rather than flooding the
 * grid.
 */
#include "pack_gap.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdlib.h>

#define CM_GAP_MAX_CELLS 4096

typedef struct entry {
    uint64_t cell;
    int32_t seg;
} entry;

static int cmp_entry(const void *a, const void *b)
{
    const entry *p = a, *q = b;
    if (p->cell != q->cell) return p->cell < q->cell ? -1 : 1;
    return (p->seg > q->seg) - (p->seg < q->seg);
}

static double orient(double ax, double ay, double bx, double by, double cx, double cy)
{
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

static double point_segment(double px, double py, const cm_gap_segment *s)
{
    double dx = s->x1 - s->x0, dy = s->y1 - s->y0, l2 = dx * dx + dy * dy;
    double t = l2 > 0 ? ((px - s->x0) * dx + (py - s->y0) * dy) / l2 : 0;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    return hypot(px - (s->x0 + t * dx), py - (s->y0 + t * dy));
}

static double segment_distance(const cm_gap_segment *a, const cm_gap_segment *b)
{
    double d1 = orient(a->x0, a->y0, a->x1, a->y1, b->x0, b->y0);
    double d2 = orient(a->x0, a->y0, a->x1, a->y1, b->x1, b->y1);
    double d3 = orient(b->x0, b->y0, b->x1, b->y1, a->x0, a->y0);
    double d4 = orient(b->x0, b->y0, b->x1, b->y1, a->x1, a->y1);
    if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
        return 0;
    double d = point_segment(a->x0, a->y0, b);
    d = fmin(d, point_segment(a->x1, a->y1, b));
    d = fmin(d, point_segment(b->x0, b->y0, a));
    return fmin(d, point_segment(b->x1, b->y1, a));
}

cm_status cm_pack_gap(const cm_gap_segment *seg, size_t n, double horizon, double *gap,
                      cm_error *err)
{
    *gap = INFINITY;
    if (!(horizon > 0 && isfinite(horizon)))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "gap horizon %g is not positive", horizon);
    int several = 0;
    for (size_t i = 0; i < n; i++) {
        if (!(isfinite(seg[i].x0) && isfinite(seg[i].y0) && isfinite(seg[i].x1) &&
              isfinite(seg[i].y1)))
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, (int64_t)i,
                           "gap: segment %zu has a non-finite end", i);
        if (seg[i].chart != seg[0].chart) several = 1;
    }
    if (!several) return CM_OK;
    const double half = 0.5 * horizon;
    size_t cap = 0;
    for (size_t i = 0; i < n; i++) {
        double cx0 = floor((fmin(seg[i].x0, seg[i].x1) - half) / horizon);
        double cx1 = floor((fmax(seg[i].x0, seg[i].x1) + half) / horizon);
        double cy0 = floor((fmin(seg[i].y0, seg[i].y1) - half) / horizon);
        double cy1 = floor((fmax(seg[i].y0, seg[i].y1) + half) / horizon);
        if (cx1 - cx0 >= CM_GAP_MAX_CELLS || cy1 - cy0 >= CM_GAP_MAX_CELLS ||
            fabs(cx0) > 1e9 || fabs(cy0) > 1e9 || fabs(cx1) > 1e9 || fabs(cy1) > 1e9)
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, (int64_t)i,
                           "gap: segment %zu spans more than %d cells of %g", i,
                           CM_GAP_MAX_CELLS, horizon);
        cap += (size_t)((cx1 - cx0 + 1) * (cy1 - cy0 + 1));
    }
    entry *e = malloc((cap + 1) * sizeof *e);
    if (!e) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for %zu gap cells", cap);
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        int64_t cx0 = (int64_t)floor((fmin(seg[i].x0, seg[i].x1) - half) / horizon);
        int64_t cx1 = (int64_t)floor((fmax(seg[i].x0, seg[i].x1) + half) / horizon);
        int64_t cy0 = (int64_t)floor((fmin(seg[i].y0, seg[i].y1) - half) / horizon);
        int64_t cy1 = (int64_t)floor((fmax(seg[i].y0, seg[i].y1) + half) / horizon);
        for (int64_t cy = cy0; cy <= cy1; cy++)
            for (int64_t cx = cx0; cx <= cx1; cx++)
                e[m++] = (entry){((uint64_t)(cy + (1ll << 31)) << 32) | (uint64_t)(cx + (1ll << 31)),
                                 (int32_t)i};
    }
    qsort(e, m, sizeof *e, cmp_entry);
    double best = horizon;
    for (size_t a = 0; a < m;) {
        size_t b = a;
        while (b < m && e[b].cell == e[a].cell) b++;
        for (size_t i = a; i < b; i++)
            for (size_t j = i + 1; j < b; j++) {
                const cm_gap_segment *p = &seg[e[i].seg], *q = &seg[e[j].seg];
                if (p->chart == q->chart) continue;
                double d = segment_distance(p, q);
                if (d < best) best = d;
            }
        a = b;
    }
    free(e);
    *gap = best;
    return CM_OK;
}
