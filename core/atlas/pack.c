/* pack.c - charts at one texel density in [0,1]^2 by their outlines: density
 * scale, base orientation, footprints on the texel grid, bottom-left
 * placement, a bisection on the global scale, and the measurement.
 *
 * Each chart is scaled by sqrt(area3d / uv area) so that all charts share
 * one density and turned to its base orientation (the minimum-area
 * rectangle of its convex hull along the axes: hull.h). Its outline is the
 * set of edges used by one of its triangles (a chart that folds uses its
 * hull instead). For one global scale S (texels per density unit) a trial
 * rasterizes every chart in each of its candidate turns (footprint.h) and,
 * largest box first, puts it where its turn ends lowest on the grid
 * (occupancy.h: lowest row, then column; ties to the smaller turn index), on
 * the first page with room. A trial fails when a chart finds no room and no
 * new page may be opened.
 *
 * Fitting the square: the largest S is bracketed below the area bound
 * res / sqrt(sum of areas) (halving the area until a trial succeeds) and
 * then bisected on a log scale for PACK_SEARCH_STEPS steps (the scale is
 * then within 2^(-1/2^(steps+1)) of the largest a trial found feasible:
 * about 0.5%). No monotonicity is assumed: the result is always a trial that
 * succeeded. With a texel density there is one trial at that scale.
 *
 * Why bottom-left on footprints: the footprint makes the padding exact by
 * construction (see footprint.h: any two charts end at least
 * ceil(padding) texels apart), and placing by the real outline lets a small
 * chart sit in the bay of a large one, which boxes cannot. The result is
 * measured, not trusted: the smallest distance between outlines of
 * different charts and to the borders (pack_gap.h), and a value below the
 * padding is returned as CM_ERR_INTERNAL.
 */
#include "pack.h"
#include "circlemap_error.h"
#include "footprint.h"
#include "hull.h"
#include "occupancy.h"
#include "pack_gap.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PACK_DEFAULT_RESOLUTION 1024
#define PACK_MAX_RESOLUTION 8192
#define PACK_DEFAULT_PADDING 2.0
#define PACK_SEARCH_STEPS 6
#define PACK_ALT_STEP 0.005   /* scale step of the other placing orders' tries */
#define PACK_ALT_STEPS 4
#define PACK_ALT_BELOW 0.65   /* the goal: packings that reach it are kept as found */
#define PACK_BRACKET_HALVINGS 60
#define PACK_MAX_TURNS 8

/* Per chart, fixed for the whole packing. */
typedef struct chart_geo {
    double density, uv_area;
    double c0, s0;        /* base orientation */
    int32_t n_turns;      /* the turns it may take: 8, 4 or 1 (upright, or no rotation) */
    double cx, cy;        /* centre of the chart's box, uv: the footprint is built about it,
                             so that charts far from their origin keep small coordinates */
    size_t seg_at;        /* outline segments: g->seg[4 * seg_at ...], n_seg of them */
    int32_t n_seg;
    size_t pt_at;         /* loose points: g->pts[2 * pt_at ...] */
    int32_t n_pts;
    double box_area;      /* of the base orientation, density units: the placing order */
    double perimeter;     /* of that box, density units: another placing order */
} chart_geo;

/* Where one chart went in a trial. */
typedef struct placed {
    int32_t turn, x, y, ox, oy, page;
} placed;

typedef struct packing {
    const cm_pack_chart *charts;
    int32_t n, res, k, n_turns, max_pages, orient_up, upright;
    const uint8_t *keep_up; /* with orient_up: which charts are held upright (NULL: all) */
    double pad;
    chart_geo *geo;
    double *seg, *pts;    /* outlines and loose points of all charts, chart frame */
    int32_t *order;       /* the placing order in use: one of the three below */
    int32_t *order_box, *order_area, *order_perimeter; /* largest first by each measure */
    double *work;         /* transformed segments or points of one chart */
    cm_footprint fp[PACK_MAX_TURNS];
    cm_occupancy **grid;  /* max_pages, created on demand */
    placed *cur, *best;
    int32_t trials, pages_cur, pages_best;
} packing;

typedef struct keyed { double key; int32_t i; } keyed;

static int cmp_keyed_desc(const void *a, const void *b)
{
    const keyed *p = a, *q = b;
    if (p->key != q->key) return p->key > q->key ? -1 : 1;
    return (p->i > q->i) - (p->i < q->i);
}

typedef struct edge_key { int32_t a, b, dir; } edge_key;

static int cmp_edge(const void *x, const void *y)
{
    const edge_key *p = x, *q = y;
    if (p->a != q->a) return p->a < q->a ? -1 : 1;
    return (p->b > q->b) - (p->b < q->b);
}

static double tri_signed_area(const double *uv, const int32_t *t)
{
    const double *a = uv + 2 * t[0], *b = uv + 2 * t[1], *c = uv + 2 * t[2];
    return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
}

static double chart_uv_area(const double *uv, const int32_t *tri, int32_t n_tri)
{
    double a = 0;
    for (int32_t t = 0; t < n_tri; t++) a += fabs(tri_signed_area(uv, tri + 3 * t));
    return a;
}

/* Turn j of a chart with base (c0, s0): the base followed by j steps of
 * 360 / n_turns degrees; quarter turns are exact. */
static void turn_of(int32_t j, int32_t n_turns, double c0, double s0, double *c, double *s)
{
    static const double r2 = 0.70710678118654752440;
    double cj, sj;
    int32_t eighths = n_turns == 8 ? j : 2 * j;
    switch (eighths & 7) {
    case 0: cj = 1; sj = 0; break;
    case 1: cj = r2; sj = r2; break;
    case 2: cj = 0; sj = 1; break;
    case 3: cj = -r2; sj = r2; break;
    case 4: cj = -1; sj = 0; break;
    case 5: cj = -r2; sj = -r2; break;
    case 6: cj = 0; sj = -1; break;
    default: cj = r2; sj = -r2; break;
    }
    *c = cj * c0 - sj * s0;
    *s = sj * c0 + cj * s0;
}

/* Outline segments (uv coordinates) of one chart into seg (room for 12 *
 * n_tri + 8 * n_uv doubles), loose points into pts; the hull when the
 * triangles do not all turn one way. ws: 3 * n_tri edge keys, and 4 * n_uv
 * + 4 doubles. */
static void chart_outline(const cm_pack_chart *ch, double *seg, int32_t *n_seg, double *pts,
                          int32_t *n_pts, edge_key *ek, double *hws, unsigned char *used)
{
    int32_t pos = 0, neg = 0;
    for (int32_t t = 0; t < ch->n_tri; t++) {
        double a = tri_signed_area(ch->uv, ch->tri + 3 * t);
        pos += a > 0;
        neg += a < 0;
    }
    *n_seg = *n_pts = 0;
    memset(used, 0, (size_t)ch->n_uv);
    for (int32_t j = 0; j < 3 * ch->n_tri; j++) used[ch->tri[j]] = 1;
    if (pos && neg) {
        /* A fold: the outline would not bound the chart; its hull does. */
        for (int32_t v = 0; v < ch->n_uv; v++) {
            hws[2 * v] = ch->uv[2 * v];
            hws[2 * v + 1] = ch->uv[2 * v + 1];
        }
        double *hull = hws + 2 * ch->n_uv;
        int32_t h = cm_hull_build(hws, ch->n_uv, hull);
        for (int32_t i = 0; i < h; i++) {
            int32_t j = (i + 1) % h;
            double *s = seg + 4 * (*n_seg)++;
            s[0] = hull[2 * i]; s[1] = hull[2 * i + 1];
            s[2] = hull[2 * j]; s[3] = hull[2 * j + 1];
        }
        return;
    }
    int32_t m = 0;
    for (int32_t t = 0; t < ch->n_tri; t++)
        for (int e = 0; e < 3; e++) {
            int32_t a = ch->tri[3 * t + e], b = ch->tri[3 * t + (e + 1) % 3];
            if (a == b) continue;
            ek[m++] = a < b ? (edge_key){a, b, 0} : (edge_key){b, a, 1};
        }
    qsort(ek, (size_t)m, sizeof *ek, cmp_edge);
    for (int32_t i = 0; i < m;) {
        int32_t j = i;
        while (j < m && ek[j].a == ek[i].a && ek[j].b == ek[i].b) j++;
        if ((j - i) & 1) { /* used an odd number of times: on the outline */
            double *s = seg + 4 * (*n_seg)++;
            s[0] = ch->uv[2 * ek[i].a]; s[1] = ch->uv[2 * ek[i].a + 1];
            s[2] = ch->uv[2 * ek[i].b]; s[3] = ch->uv[2 * ek[i].b + 1];
        }
        i = j;
    }
    for (int32_t v = 0; v < ch->n_uv; v++)
        if (!used[v]) {
            pts[2 * *n_pts] = ch->uv[2 * v];
            pts[2 * *n_pts + 1] = ch->uv[2 * v + 1];
            (*n_pts)++;
        }
    /* A chart whose triangles are all degenerate points has no outline:
     * its points stand for it. */
    if (*n_seg == 0)
        for (int32_t v = 0; v < ch->n_uv; v++)
            if (used[v]) {
                pts[2 * *n_pts] = ch->uv[2 * v];
                pts[2 * *n_pts + 1] = ch->uv[2 * v + 1];
                (*n_pts)++;
            }
}

static void packing_free(packing *p)
{
    free(p->geo);
    free(p->seg);
    free(p->pts);
    free(p->order_box);
    free(p->work);
    for (int j = 0; j < PACK_MAX_TURNS; j++) cm_footprint_release(&p->fp[j]);
    if (p->grid)
        for (int32_t q = 0; q < p->max_pages; q++) cm_occupancy_free(p->grid[q]);
    free(p->grid);
    free(p->cur);
    free(p->best);
}

/* Outlines, densities, base turns and the placing order. */
static cm_status packing_init(packing *p, cm_error *err)
{
    const int32_t n = p->n;
    size_t n_seg_cap = 0, n_pt_cap = 0, max_tri = 0, max_uv = 1;
    for (int32_t i = 0; i < n; i++) {
        n_seg_cap += 3 * (size_t)p->charts[i].n_tri + 2 * (size_t)p->charts[i].n_uv;
        n_pt_cap += (size_t)p->charts[i].n_uv;
        if ((size_t)p->charts[i].n_tri > max_tri) max_tri = (size_t)p->charts[i].n_tri;
        if ((size_t)p->charts[i].n_uv > max_uv) max_uv = (size_t)p->charts[i].n_uv;
    }
    size_t max_work = 4 * (3 * max_tri + 2 * max_uv) + 2 * max_uv + 8;
    p->geo = calloc((size_t)n, sizeof *p->geo);
    p->seg = malloc((4 * n_seg_cap + 4) * sizeof *p->seg);
    p->pts = malloc((2 * n_pt_cap + 2) * sizeof *p->pts);
    p->order_box = malloc(3 * (size_t)n * sizeof *p->order_box);
    p->order_area = p->order_box ? p->order_box + n : NULL;
    p->order_perimeter = p->order_box ? p->order_box + 2 * (size_t)n : NULL;
    p->order = p->order_box;
    p->work = malloc(max_work * sizeof *p->work);
    p->grid = calloc((size_t)p->max_pages, sizeof *p->grid);
    p->cur = malloc((size_t)n * sizeof *p->cur);
    p->best = malloc((size_t)n * sizeof *p->best);
    edge_key *ek = malloc((3 * max_tri + 1) * sizeof *ek);
    double *hws = malloc((6 * max_uv + 4) * sizeof *hws);
    unsigned char *used = malloc(max_uv);
    keyed *keys = malloc((size_t)n * sizeof *keys);
    cm_status st = CM_OK;
    if (!p->geo || !p->seg || !p->pts || !p->order_box || !p->work || !p->grid || !p->cur ||
        !p->best || !ek || !hws || !used || !keys) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory packing %d charts", (int)n);
        goto done;
    }
    size_t seg_at = 0, pt_at = 0;
    for (int32_t i = 0; i < n; i++) {
        const cm_pack_chart *ch = &p->charts[i];
        chart_geo *g = &p->geo[i];
        g->uv_area = chart_uv_area(ch->uv, ch->tri, ch->n_tri);
        g->density = (g->uv_area > 0 && ch->area3d > 0) ? sqrt(ch->area3d / g->uv_area) : 1.0;
        g->seg_at = seg_at;
        g->pt_at = pt_at;
        chart_outline(ch, p->seg + 4 * seg_at, &g->n_seg, p->pts + 2 * pt_at, &g->n_pts, ek,
                      hws, used);
        seg_at += (size_t)g->n_seg;
        pt_at += (size_t)g->n_pts;
        for (int32_t v = 0; v < ch->n_uv; v++) {
            hws[2 * v] = ch->uv[2 * v];
            hws[2 * v + 1] = ch->uv[2 * v + 1];
        }
        double *hull = hws + 2 * ch->n_uv;
        int32_t h = cm_hull_build(hws, ch->n_uv, hull);
        double bx0 = INFINITY, by0 = INFINITY, bx1 = -INFINITY, by1 = -INFINITY;
        for (int32_t j = 0; j < h; j++) {
            bx0 = fmin(bx0, hull[2 * j]); bx1 = fmax(bx1, hull[2 * j]);
            by0 = fmin(by0, hull[2 * j + 1]); by1 = fmax(by1, hull[2 * j + 1]);
        }
        g->cx = 0.5 * (bx0 + bx1);
        g->cy = 0.5 * (by0 + by1);
        g->c0 = 1;
        g->s0 = 0;
        g->n_turns = p->n_turns;
        const double ux = ch->up[0], uy = ch->up[1], ul = hypot(ux, uy);
        if (p->orient_up && (!p->keep_up || p->keep_up[i]) && ul > 0 && isfinite(ul)) {
            /* R (ux, uy) = (0, ul): the turn by pi/2 - atan2(uy, ux) */
            g->c0 = uy / ul;
            g->s0 = ux / ul;
            g->n_turns = 1;
            p->upright++;
        } else if (p->n_turns > 1) {
            cm_hull_base_turn(hull, h, &g->c0, &g->s0);
        }
        double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
        for (int32_t j = 0; j < h; j++) {
            double x = g->c0 * hull[2 * j] - g->s0 * hull[2 * j + 1];
            double y = g->s0 * hull[2 * j] + g->c0 * hull[2 * j + 1];
            x0 = fmin(x0, x); x1 = fmax(x1, x);
            y0 = fmin(y0, y); y1 = fmax(y1, y);
        }
        g->box_area = (x1 - x0) * (y1 - y0) * g->density * g->density;
        g->perimeter = 2 * ((x1 - x0) + (y1 - y0)) * g->density;
    }
    /* three placing orders, largest first: by box area (the search's), by
     * the chart's own area and by its box's perimeter (the last try at a
     * larger scale: no one order packs every model best) */
    for (int k = 0; k < 3; k++) {
        int32_t *ord = k == 0 ? p->order_box : k == 1 ? p->order_area : p->order_perimeter;
        for (int32_t i = 0; i < n; i++) {
            const chart_geo *g = &p->geo[i];
            double key = k == 0 ? g->box_area : k == 1 ? g->uv_area * g->density * g->density : g->perimeter;
            keys[i] = (keyed){key, i};
        }
        qsort(keys, (size_t)n, sizeof *keys, cmp_keyed_desc);
        for (int32_t j = 0; j < n; j++) ord[j] = keys[j].i;
    }
done:
    free(ek);
    free(hws);
    free(used);
    free(keys);
    return st;
}

/* The footprint of chart i in turn j at scale S into p->fp[j]. */
static cm_status chart_footprint(packing *p, int32_t i, int32_t j, double S, cm_error *err)
{
    const chart_geo *g = &p->geo[i];
    double c, s;
    turn_of(j, g->n_turns, g->c0, g->s0, &c, &s);
    const double f = S * g->density;
    double *seg = p->work, *pts = p->work + 4 * (size_t)g->n_seg;
    const double *src = p->seg + 4 * g->seg_at;
    for (int32_t q = 0; q < 2 * g->n_seg; q++) {
        double u = src[2 * q] - g->cx, v = src[2 * q + 1] - g->cy;
        seg[2 * q] = f * (c * u - s * v);
        seg[2 * q + 1] = f * (s * u + c * v);
    }
    const double *ps = p->pts + 2 * g->pt_at;
    for (int32_t q = 0; q < g->n_pts; q++) {
        double u = ps[2 * q] - g->cx, v = ps[2 * q + 1] - g->cy;
        pts[2 * q] = f * (c * u - s * v);
        pts[2 * q + 1] = f * (s * u + c * v);
    }
    return cm_footprint_build(&p->fp[j], seg, g->n_seg, pts, g->n_pts, p->k, err);
}

/* One whole packing at scale S into p->cur. Returns 1 when every chart
 * found room, 0 when one did not (or on an error, set in *st). */
static int trial(packing *p, double S, cm_status *st, cm_error *err)
{
    p->trials++;
    p->pages_cur = 0;
    for (int32_t jo = 0; jo < p->n; jo++) {
        int32_t i = p->order[jo];
        int found = 0;
        for (int32_t q = 0; q < p->max_pages && !found; q++) {
            if (q == p->pages_cur) {
                if (!p->grid[q]) {
                    *st = cm_occupancy_create(p->res, &p->grid[q], err);
                    if (*st != CM_OK) return 0;
                } else {
                    cm_occupancy_clear(p->grid[q]);
                }
                p->pages_cur++;
            }
            placed best = {-1, 0, 0, 0, 0, q};
            int32_t best_top = 0;
            for (int32_t j = 0; j < p->geo[i].n_turns; j++) {
                *st = chart_footprint(p, i, j, S, err);
                if (*st != CM_OK) return 0;
                const cm_footprint *fp = &p->fp[j];
                int32_t y_to = best.turn < 0 ? -1 : best_top - fp->h;
                if (best.turn >= 0 && y_to < 0) continue;
                int32_t x, y;
                if (!cm_occupancy_find(p->grid[q], fp, y_to, &x, &y)) continue;
                int32_t top = y + fp->h;
                if (best.turn < 0 || top < best_top ||
                    (top == best_top && (y < best.y || (y == best.y && x < best.x)))) {
                    best = (placed){j, x, y, fp->ox, fp->oy, q};
                    best_top = top;
                }
            }
            if (best.turn < 0) continue;
            cm_occupancy_place(p->grid[q], &p->fp[best.turn], best.x, best.y);
            p->cur[i] = best;
            found = 1;
        }
        if (!found) return 0;
    }
    return 1;
}

static void keep_best(packing *p)
{
    memcpy(p->best, p->cur, (size_t)p->n * sizeof *p->best);
    p->pages_best = p->pages_cur;
}

/* The largest scale of the search (fitting) or the given one (density). */
static cm_status choose_scale(packing *p, double want, double *S_out, cm_error *err)
{
    cm_status st = CM_OK;
    if (want > 0) {
        if (trial(p, want, &st, err)) {
            keep_best(p);
            *S_out = want;
            return CM_OK;
        }
        if (st != CM_OK) return st;
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "texel_density %g texels per unit: the %d charts do not fit %d "
                       "%d-texel square%s with %g texels of padding", want, (int)p->n,
                       p->max_pages, p->res, p->max_pages > 1 ? "s" : "", p->pad);
    }
    double area = 0, side = 0;
    for (int32_t i = 0; i < p->n; i++) {
        const chart_geo *g = &p->geo[i];
        area += g->uv_area * g->density * g->density;
        side = fmax(side, sqrt(g->box_area));
    }
    double hi = area > 0 ? p->res / sqrt(area) : side > 0 ? p->res / side : 1;
    double lo = hi * M_SQRT1_2;
    int ok = 0;
    for (int h = 0; h < PACK_BRACKET_HALVINGS && !ok; h++) {
        ok = trial(p, lo, &st, err);
        if (st != CM_OK) return st;
        if (ok) keep_best(p);
        else { hi = lo; lo *= M_SQRT1_2; }
    }
    if (!ok)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "%d charts with %g texels of padding do not fit a %d-texel square "
                       "at any scale", (int)p->n, p->pad, p->res);
    double S = lo;
    for (int step = 0; step < PACK_SEARCH_STEPS; step++) {
        double mid = sqrt(lo * hi);
        if (!(mid > lo && mid < hi)) break;
        if (trial(p, mid, &st, err)) {
            keep_best(p);
            lo = S = mid;
        } else {
            if (st != CM_OK) return st;
            hi = mid;
        }
    }
    /* Below PACK_ALT_BELOW of the square (the charts' area at S over the
     * square's), the other orders, from just above the scale found: kept
     * while they fit (PACK_ALT_STEPS steps of PACK_ALT_STEP at most each). */
    int32_t *alt[2] = {p->order_area, p->order_perimeter};
    const double covered = area * S * S / ((double)p->res * p->res);
    for (int a = 0; a < 2 && p->n > 1 && covered < PACK_ALT_BELOW; a++) {
        p->order = alt[a];
        for (int k = 0; k < PACK_ALT_STEPS; k++) {
            double next = S * (1 + PACK_ALT_STEP);
            if (!trial(p, next, &st, err)) {
                if (st != CM_OK) return st;
                break;
            }
            keep_best(p);
            S = next;
        }
    }
    p->order = p->order_box;
    *S_out = S;
    return CM_OK;
}

void cm_pack_apply(const cm_pack_transform *t, const double *uv, int32_t n, double *out_uv)
{
    for (int32_t j = 0; j < n; j++) {
        double u = uv[2 * j], v = uv[2 * j + 1];
        out_uv[2 * j] = t->scale * (t->c * u - t->s * v) + t->tx;
        out_uv[2 * j + 1] = t->scale * (t->s * u + t->c * v) + t->ty;
    }
}

/* Efficiency, gaps and borders, from the transformed charts. */
static cm_status measure(packing *p, const cm_pack_transform *tr, cm_pack_report *r,
                         cm_error *err)
{
    size_t n_seg = 0, max_uv = 1;
    for (int32_t i = 0; i < p->n; i++) {
        n_seg += (size_t)p->geo[i].n_seg + (size_t)p->geo[i].n_pts;
        if ((size_t)p->charts[i].n_uv > max_uv) max_uv = (size_t)p->charts[i].n_uv;
    }
    cm_gap_segment *gs = malloc((n_seg + 1) * sizeof *gs);
    double *uv = malloc(2 * max_uv * sizeof *uv);
    if (!gs || !uv) {
        free(gs);
        free(uv);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory measuring %d charts", (int)p->n);
    }
    const double res = p->res;
    double eff = 0, border = INFINITY;
    size_t m = 0;
    for (int32_t i = 0; i < p->n; i++) {
        const cm_pack_chart *ch = &p->charts[i];
        const chart_geo *g = &p->geo[i];
        const double page = tr[i].page;
        cm_pack_apply(&tr[i], ch->uv, ch->n_uv, uv);
        eff += chart_uv_area(uv, ch->tri, ch->n_tri);
        for (int32_t v = 0; v < ch->n_uv; v++) {
            double x = uv[2 * v] - page, y = uv[2 * v + 1];
            border = fmin(border, fmin(fmin(x, y), fmin(1 - x, 1 - y)));
        }
        cm_pack_apply(&tr[i], p->seg + 4 * g->seg_at, 2 * g->n_seg, p->work);
        for (int32_t q = 0; q < g->n_seg; q++, m++) {
            const double *s = p->work + 4 * q;
            gs[m] = (cm_gap_segment){s[0] * res, s[1] * res, s[2] * res, s[3] * res, i};
        }
        /* loose points as segments of length zero */
        cm_pack_apply(&tr[i], p->pts + 2 * g->pt_at, g->n_pts, p->work);
        for (int32_t q = 0; q < g->n_pts; q++, m++) {
            const double *s = p->work + 2 * q;
            gs[m] = (cm_gap_segment){s[0] * res, s[1] * res, s[0] * res, s[1] * res, i};
        }
    }
    double gap;
    cm_status st = cm_pack_gap(gs, m, PACK_GAP_HORIZON * p->pad, &gap, err);
    free(gs);
    free(uv);
    if (st != CM_OK) return st;
    r->efficiency = eff / (p->pages_best > 0 ? p->pages_best : 1);
    r->min_gap_texels = gap;
    r->min_border_texels = border * res;
    return CM_OK;
}

static cm_status check_chart(const cm_pack_chart *ch, int32_t i, cm_error *err)
{
    if (ch->n_uv < 1 || !ch->uv)
        return cm_fail(err, CM_ERR_EMPTY, 0, i, "chart %d has no UV points (n_uv %d)",
                       (int)i, (int)ch->n_uv);
    if (ch->n_tri < 0 || (ch->n_tri > 0 && !ch->tri))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, i,
                       "chart %d: %d triangles %s", (int)i, (int)ch->n_tri,
                       ch->n_tri < 0 ? "is a negative count" : "but no triangle array");
    for (int32_t j = 0; j < 2 * ch->n_uv; j++)
        if (!isfinite(ch->uv[j]))
            return cm_fail(err, CM_ERR_NONFINITE, 0, i, "chart %d: UV point %d is not finite",
                           (int)i, (int)(j / 2));
    for (int32_t j = 0; j < 3 * ch->n_tri; j++)
        if (ch->tri[j] < 0 || ch->tri[j] >= ch->n_uv)
            return cm_fail(err, CM_ERR_INDEX_RANGE, 0, i,
                           "chart %d: triangle %d refers to point %d (the chart has %d)",
                           (int)i, (int)(j / 3), (int)ch->tri[j], (int)ch->n_uv);
    if (!isfinite(ch->area3d))
        return cm_fail(err, CM_ERR_NONFINITE, 0, i, "chart %d: area3d is not finite", (int)i);
    if (ch->area3d < 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, i, "chart %d: area3d %g is negative",
                       (int)i, ch->area3d);
    return CM_OK;
}

static cm_status check_options(const cm_pack_options *o, int *res, double *pad, int *pages,
                               cm_error *err)
{
    if (o->resolution < 0 || o->resolution > PACK_MAX_RESOLUTION)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "resolution %d is outside 1..%d",
                       o->resolution, PACK_MAX_RESOLUTION);
    *res = o->resolution ? o->resolution : PACK_DEFAULT_RESOLUTION;
    if (!isfinite(o->padding) || o->padding < 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "padding %g texels is negative or not finite", o->padding);
    *pad = o->padding > 0 ? o->padding : PACK_DEFAULT_PADDING;
    if (!(2 * *pad < *res))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "padding %g texels leaves no room in a %d-texel square", *pad, *res);
    if (!isfinite(o->texel_density) || o->texel_density < 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "texel_density %g is negative or not finite", o->texel_density);
    if (o->rotation < CM_PACK_ROTATE_FREE || o->rotation > CM_PACK_ROTATE_NONE)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "rotation %d is not a cm_pack_rotation",
                       (int)o->rotation);
    if (o->max_pages < 0 || o->max_pages > 1024)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "max_pages %d is outside 0..1024",
                       o->max_pages);
    if (o->max_pages > 1 && o->texel_density == 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "max_pages %d needs a texel_density (fitting one square never needs "
                       "a second)", o->max_pages);
    *pages = o->max_pages ? o->max_pages : 1;
    return CM_OK;
}

/* One packing of the checked charts with options o (res, pad, pages from
 * check_options); keep_up as in packing. */
static cm_status pack_once(const cm_pack_chart *charts, int32_t n, const cm_pack_options *opts, int res,
                           double pad, int pages, const uint8_t *keep_up, cm_pack_transform *out,
                           cm_pack_report *rep, cm_error *err)
{
    const cm_pack_options o = *opts;
    cm_status st;
    packing p;
    memset(&p, 0, sizeof p);
    p.charts = charts;
    p.n = n;
    p.res = res;
    p.pad = pad;
    p.k = (int32_t)ceil(pad);
    p.max_pages = pages;
    p.n_turns = o.rotation == CM_PACK_ROTATE_FREE ? 8 : o.rotation == CM_PACK_ROTATE_QUARTER ? 4 : 1;
    p.orient_up = o.orient_up != 0;
    p.keep_up = keep_up;
    /* calloc: the bytes between the fields are zero too (same bytes twice) */
    cm_pack_transform *tr = calloc((size_t)n, sizeof *tr);
    cm_pack_report r;
    memset(&r, 0, sizeof r);
    double S = 0;
    st = tr ? packing_init(&p, err)
            : cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory packing %d charts", (int)n);
    if (st == CM_OK) st = choose_scale(&p, o.texel_density, &S, err);
    if (st == CM_OK) {
        r.charts = n;
        r.first_unscaled = -1;
        for (int32_t i = 0; i < n; i++) {
            const chart_geo *g = &p.geo[i];
            const placed *pl = &p.best[i];
            if (!(g->uv_area > 0 && charts[i].area3d > 0) && r.unscaled_charts++ == 0)
                r.first_unscaled = i;
            double c, s;
            turn_of(pl->turn, g->n_turns, g->c0, g->s0, &c, &s);
            /* uv' = scale R (uv - centre) + (x - ox, y - oy) / res + (page, 0) */
            cm_pack_transform *t = &tr[i];
            t->c = c;
            t->s = s;
            t->scale = S * g->density / res;
            t->tx = (double)(pl->x - pl->ox) / res + pl->page -
                    t->scale * (c * g->cx - s * g->cy);
            t->ty = (double)(pl->y - pl->oy) / res - t->scale * (s * g->cx + c * g->cy);
            t->page = pl->page;
            r.turned += pl->turn != 0;
        }
        r.pages = p.pages_best;
        r.upright = p.upright;
        r.trials = p.trials;
        r.texels_per_unit = S;
        st = measure(&p, tr, &r, err);
    }
    if (st == CM_OK && !(r.min_gap_texels >= pad && r.min_border_texels >= pad))
        st = cm_fail(err, CM_ERR_INTERNAL, 0, -1,
                     "pack: measured gaps %g (between charts) and %g (border) texels are "
                     "below the padding %g", r.min_gap_texels, r.min_border_texels, pad);
    if (st == CM_OK) {
        memcpy(out, tr, (size_t)n * sizeof *out);
        if (rep) *rep = r;
    }
    free(tr);
    packing_free(&p);
    return st;
}

/* The upright turn "where it costs little": with orient_up, fitting one
 * square, a packing that holds every chart with an up direction upright is
 * kept when its efficiency is at most PACK_UP_COST below the free
 * packing's; otherwise the largest charts (by 3D area, whose turns matter
 * most to the packing) are released from it, a quarter, a half, then all
 * but the smallest quarter, and the first packing within the cost is kept;
 * failing that, the free one (no chart upright). At most five packings. */
#define PACK_UP_COST 0.02

static int cmp_area_desc(const void *a, const void *b)
{
    const keyed *p = a, *q = b;
    return cmp_keyed_desc(p, q);
}

cm_status cm_pack_charts(const cm_pack_chart *charts, int32_t n, const cm_pack_options *opts,
                         cm_pack_transform *out, cm_pack_report *rep, cm_error *err)
{
    cm_pack_options o = {0};
    if (opts) o = *opts;
    if (n < 1) return cm_fail(err, CM_ERR_EMPTY, 0, -1, "no charts to pack (n = %d)", (int)n);
    if (!charts || !out)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "%s is NULL", charts ? "out" : "charts");
    int res = 0, pages = 1;
    double pad = 0;
    cm_status st = check_options(&o, &res, &pad, &pages, err);
    if (st != CM_OK) return st;
    for (int32_t i = 0; i < n; i++) {
        st = check_chart(&charts[i], i, err);
        if (st != CM_OK) return st;
    }
    if (!o.orient_up || o.texel_density > 0 || n < 2)
        return pack_once(charts, n, &o, res, pad, pages, NULL, out, rep, err);

    cm_pack_report r_up, r_free, r_try;
    cm_pack_transform *t_try = malloc((size_t)n * sizeof *t_try);
    uint8_t *keep = malloc((size_t)n);
    keyed *by_area = malloc((size_t)n * sizeof *by_area);
    if (!t_try || !keep || !by_area) {
        free(t_try); free(keep); free(by_area);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory packing %d charts", (int)n);
    }
    memset(&r_up, 0, sizeof r_up);
    st = pack_once(charts, n, &o, res, pad, pages, NULL, out, &r_up, err);
    int32_t trials = r_up.trials;
    cm_pack_options f = o;
    f.orient_up = 0;
    if (st == CM_OK && r_up.upright > 0) {
        st = pack_once(charts, n, &f, res, pad, pages, NULL, t_try, &r_free, err);
        trials += r_free.trials;
    }
    if (st == CM_OK && r_up.upright > 0 && r_up.efficiency < r_free.efficiency - PACK_UP_COST) {
        for (int32_t i = 0; i < n; i++) by_area[i] = (keyed){charts[i].area3d, i};
        qsort(by_area, (size_t)n, sizeof *by_area, cmp_area_desc);
        int found = 0;
        static const int quarters[] = {1, 2, 3};
        cm_pack_transform *t_best = malloc((size_t)n * sizeof *t_best);
        if (!t_best) st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory packing %d charts", (int)n);
        else memcpy(t_best, t_try, (size_t)n * sizeof *t_best); /* the free packing */
        for (size_t q = 0; st == CM_OK && !found && q < sizeof quarters / sizeof *quarters; q++) {
            int32_t released = (int32_t)(((int64_t)n * quarters[q] + 3) / 4);
            memset(keep, 1, (size_t)n);
            for (int32_t j = 0; j < released; j++) keep[by_area[j].i] = 0;
            st = pack_once(charts, n, &o, res, pad, pages, keep, t_try, &r_try, err);
            if (st != CM_OK) break;
            trials += r_try.trials;
            if (r_try.upright > 0 && r_try.efficiency >= r_free.efficiency - PACK_UP_COST) {
                found = 1;
                memcpy(t_best, t_try, (size_t)n * sizeof *t_best);
                r_up = r_try;
            }
        }
        if (st == CM_OK) {
            memcpy(out, t_best, (size_t)n * sizeof *out);
            if (!found) r_up = r_free;
        }
        free(t_best);
    }
    free(t_try);
    free(keep);
    free(by_area);
    if (st == CM_OK && rep) {
        *rep = r_up;
        rep->trials = trials;
    }
    return st;
}
