/* pack.c - charts at one texel density in [0,1]^2: density scale, rotating
 * calipers, shelf packing, a bisection on the global scale.
 *
 * Each chart is first scaled by sqrt(area3d / uv area) so that all charts
 * share one density, then turned so that the minimum-area rectangle of its
 * convex hull (Freeman and Shapira: one side lies on a hull edge; the
 * rotating calipers find it in O(h) after Andrew's monotone-chain hull) is
 * axis-aligned, by the smallest such rotation. The rectangles, grown by the
 * padding, go to a first-fit decreasing-height shelf packer (tallest first,
 * ties by chart index; each item on the first shelf with room, else on a new
 * shelf). Whether a global scale fits is decided by running the packer, so
 * the scale is found by bisection with a fixed number of steps between 0 and
 * an area and side-length bound, once with every box laid wider than tall
 * and once stood taller than wide; the larger scale wins.
 *
 * Why shelves: they are simple to get exactly right, O(n * open shelves),
 * and their gaps are correct by construction. A skyline or a guillotine
 * packer, and packing the charts' outlines instead of their boxes, are
 * the later, tighter step.
 *
 * The padding is enforced on the transformed coordinates, not only on the
 * plan: the packer adds a margin of 1e-6 texel plus a bound on the rounding
 * of scale * R * uv + t (which grows with |uv| when a chart lies far from its
 * origin), and the report is measured from the transformed points; a gap
 * below the padding there would be a bug and is returned as CM_ERR_INTERNAL.
 */
#include "pack.h"
#include "circlemap_error.h"
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PACK_DEFAULT_RESOLUTION 1024
#define PACK_DEFAULT_PADDING 2.0
#define PACK_MARGIN_TEXELS 1e-6
#define PACK_BISECTION_STEPS 64
/* Calipers candidates whose areas agree to this relative amount count as a
 * tie, which goes to the smaller rotation (an axis-aligned rectangle stays). */
#define PACK_AREA_TIE 1e-12

typedef struct pt { double x, y; } pt;
typedef struct keyed { double key; int32_t i; } keyed;

/* Per chart, after density scaling and the calipers' rotation (c, s), in
 * 3D units: the box [x0, x1] x [y0, y1] of the rotated, scaled points. */
typedef struct chart_frame {
    double density;   /* sqrt(area3d / uv area), or 1 */
    double c, s;
    double x0, y0, x1, y1;
    double reach;     /* density * max(|u| + |v|): the size of the rounding in apply */
} chart_frame;

typedef struct packer {
    int32_t n;
    double P, L;      /* padding plus margin, and the side of the region items live in */
    double *w, *h;    /* the orientation's box sides, 3D units */
    double wmin;
    int32_t *order;   /* tallest first, ties by index */
    keyed *keys;      /* n: sorting workspace */
    double *shelf_y, *shelf_fill;
    double *X, *Y;    /* lower-left corners of the padded items in [0, L]^2 */
    int32_t steps;
} packer;

static int cmp_pt(const void *a, const void *b)
{
    const pt *p = a, *q = b;
    if (p->x != q->x) return p->x < q->x ? -1 : 1;
    if (p->y != q->y) return p->y < q->y ? -1 : 1;
    return 0;
}

/* Descending key, then ascending index: a total order, so qsort's
 * instability cannot show. */
static int cmp_keyed_desc(const void *a, const void *b)
{
    const keyed *p = a, *q = b;
    if (p->key != q->key) return p->key > q->key ? -1 : 1;
    return (p->i > q->i) - (p->i < q->i);
}

static int cmp_keyed_asc(const void *a, const void *b)
{
    const keyed *p = a, *q = b;
    if (p->key != q->key) return p->key < q->key ? -1 : 1;
    return (p->i > q->i) - (p->i < q->i);
}

static double cross3(pt o, pt a, pt b)
{
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

/* Andrew's monotone chain. Sorts p[0..m-1] in place; writes the hull,
 * counter-clockwise without collinear points, to hull (room for 2m);
 * returns its size: 1 when all points are equal, 2 when they are collinear. */
static int32_t convex_hull(pt *p, int32_t m, pt *hull)
{
    qsort(p, (size_t)m, sizeof *p, cmp_pt);
    if (m == 1 || (p[0].x == p[m - 1].x && p[0].y == p[m - 1].y)) {
        hull[0] = p[0];
        return 1;
    }
    int32_t k = 0;
    for (int32_t i = 0; i < m; i++) {
        while (k >= 2 && cross3(hull[k - 2], hull[k - 1], p[i]) <= 0) k--;
        hull[k++] = p[i];
    }
    for (int32_t i = m - 2, lo = k + 1; i >= 0; i--) {
        while (k >= lo && cross3(hull[k - 2], hull[k - 1], p[i]) <= 0) k--;
        hull[k++] = p[i];
    }
    return k - 1; /* the last point repeats the first */
}

/* Of the four directions u turned by multiples of 90 degrees, the one
 * closest to +x (at exactly 45 degrees, the one above the axis): mapping it
 * to +x is the smallest rotation giving the same box. */
static pt nearest_to_x(pt u)
{
    pt cand[4] = {{u.x, u.y}, {-u.y, u.x}, {-u.x, -u.y}, {u.y, -u.x}};
    pt best = cand[0];
    for (int k = 1; k < 4; k++)
        if (cand[k].x > best.x || (cand[k].x == best.x && cand[k].y > best.y)) best = cand[k];
    return best;
}

static double proj(pt p, double ux, double uy) { return p.x * ux + p.y * uy; }

/* The unit direction of the hull edge on which the minimum-area bounding
 * rectangle lies, already turned to the nearest of +x (nearest_to_x).
 * Rotating calipers on the counter-clockwise hull H[0..h-1], h >= 3: for
 * edge i the extreme points along the edge (r, then l going round) and
 * away from it (t) only move forward, so each index goes round at most
 * once; the step guards only stop rounding noise from looping. */
static pt min_area_direction(const pt *H, int32_t h)
{
    int64_t r = 1, t = 1, l = 1;
    double best = INFINITY;
    pt bestd = {1, 0};
    for (int32_t i = 0; i < h; i++) {
        pt a = H[i], b = H[(i + 1) % h];
        double ex = b.x - a.x, ey = b.y - a.y, len = hypot(ex, ey);
        if (!(len > 0)) continue;
        double ux = ex / len, uy = ey / len, nx = -uy, ny = ux;
        if (r < i + 1) r = i + 1;
        for (int32_t g = 0; g < h && proj(H[(r + 1) % h], ux, uy) > proj(H[r % h], ux, uy); g++)
            r++;
        if (t < r) t = r;
        for (int32_t g = 0; g < h && proj(H[(t + 1) % h], nx, ny) > proj(H[t % h], nx, ny); g++)
            t++;
        if (l < t) l = t;
        for (int32_t g = 0; g < h && proj(H[(l + 1) % h], ux, uy) < proj(H[l % h], ux, uy); g++)
            l++;
        double width = proj(H[r % h], ux, uy) - proj(H[l % h], ux, uy);
        double height = proj(H[t % h], nx, ny) - proj(a, nx, ny);
        double area = width * height;
        pt d = nearest_to_x((pt){ux, uy});
        if (area < best * (1 - PACK_AREA_TIE) ||
            (area <= best * (1 + PACK_AREA_TIE) && d.x > bestd.x)) {
            best = area;
            bestd = d;
        }
    }
    return bestd;
}

/* The frame of one chart: density, rotation, box. ws holds 3 * n_uv points. */
static void chart_frame_compute(const cm_pack_chart *ch, double uv_area, int rotate,
                                pt *ws, chart_frame *f)
{
    f->density = (uv_area > 0 && ch->area3d > 0) ? sqrt(ch->area3d / uv_area) : 1.0;
    double reach = 0;
    for (int32_t j = 0; j < ch->n_uv; j++) {
        ws[j].x = ch->uv[2 * j];
        ws[j].y = ch->uv[2 * j + 1];
        double r = fabs(ws[j].x) + fabs(ws[j].y);
        if (r > reach) reach = r;
    }
    f->reach = f->density * reach;
    pt *hull = ws + ch->n_uv;
    int32_t h = convex_hull(ws, ch->n_uv, hull);
    pt d = {1, 0};
    if (rotate && h == 2) {
        double ex = hull[1].x - hull[0].x, ey = hull[1].y - hull[0].y, len = hypot(ex, ey);
        d = nearest_to_x((pt){ex / len, ey / len});
    } else if (rotate && h >= 3) {
        d = min_area_direction(hull, h);
    }
    /* R maps d to +x: R = [c -s; s c] with c = d.x, s = -d.y. */
    f->c = d.x;
    f->s = -d.y;
    f->x0 = f->y0 = INFINITY;
    f->x1 = f->y1 = -INFINITY;
    for (int32_t j = 0; j < h; j++) {
        double x = f->c * hull[j].x - f->s * hull[j].y;
        double y = f->s * hull[j].x + f->c * hull[j].y;
        if (x < f->x0) f->x0 = x;
        if (x > f->x1) f->x1 = x;
        if (y < f->y0) f->y0 = y;
        if (y > f->y1) f->y1 = y;
    }
    f->x0 *= f->density;
    f->x1 *= f->density;
    f->y0 *= f->density;
    f->y1 *= f->density;
}

/* Whether chart i is turned a further 90 degrees in orientation `tall`
 * (1: taller than wide, 0: wider than tall, -1: as the calipers left it). */
static int quarter_turn(const chart_frame *f, int tall)
{
    double w = f->x1 - f->x0, h = f->y1 - f->y0;
    if (tall < 0) return 0;
    return tall ? w > h : h > w;
}

/* First-fit decreasing height at global scale S (UV units per 3D unit).
 * Returns 1 and fills X, Y and *used (the height of the shelves) when every
 * item fits in [0, L]^2. Item sides S * side + P only grow with the side, so
 * the order computed once holds at every S; a shelf is closed for good once
 * even the narrowest item cannot join it. */
static int shelf_pack(packer *k, double S, double *used)
{
    const double P = k->P, L = k->L, wmin = S * k->wmin + P;
    int32_t ns = 0, open = 0;
    double top = 0;
    k->steps++;
    for (int32_t j = 0; j < k->n; j++) {
        int32_t i = k->order[j];
        double w = S * k->w[i] + P, h = S * k->h[i] + P;
        if (!(w <= L && h <= L)) return 0;
        while (open < ns && k->shelf_fill[open] + wmin > L) open++;
        int32_t q = open;
        while (q < ns && !(k->shelf_fill[q] + w <= L)) q++;
        if (q == ns) {
            if (!(top + h <= L)) return 0;
            k->shelf_y[ns] = top;
            k->shelf_fill[ns] = 0;
            ns++;
            top += h;
        }
        k->X[i] = k->shelf_fill[q];
        k->Y[i] = k->shelf_y[q];
        k->shelf_fill[q] += w;
    }
    *used = top;
    return 1;
}

/* Set the orientation's sides and order. */
static void packer_orient(packer *k, const chart_frame *fr, int tall)
{
    k->wmin = INFINITY;
    for (int32_t i = 0; i < k->n; i++) {
        double w = fr[i].x1 - fr[i].x0, h = fr[i].y1 - fr[i].y0;
        if (quarter_turn(&fr[i], tall)) { double t = w; w = h; h = t; }
        k->w[i] = w;
        k->h[i] = h;
        if (w < k->wmin) k->wmin = w;
        k->keys[i] = (keyed){h, i};
    }
    qsort(k->keys, (size_t)k->n, sizeof *k->keys, cmp_keyed_desc);
    for (int32_t j = 0; j < k->n; j++) k->order[j] = k->keys[j].i;
}

/* An upper bound on the scale: every side fits, the areas fit. Infinite
 * when every box is a point. */
static double scale_bound(const packer *k, double P, double L)
{
    double wmax = 0, hmax = 0, area = 0;
    for (int32_t i = 0; i < k->n; i++) {
        if (k->w[i] > wmax) wmax = k->w[i];
        if (k->h[i] > hmax) hmax = k->h[i];
        area += k->w[i] * k->h[i];
    }
    double b = INFINITY;
    if (wmax > 0) b = fmin(b, (L - P) / wmax);
    if (hmax > 0) b = fmin(b, (L - P) / hmax);
    if (area > 0) b = fmin(b, L / sqrt(area));
    return b;
}

/* The largest scale at which the packer fits, by bisection with a fixed
 * number of steps (the packer decides, so no monotonicity is assumed: the
 * result is always a scale that was tested and fits). -1 when not even
 * points fit. Every box a point: any scale fits; 1 is returned. */
static double largest_scale(packer *k)
{
    double used;
    if (!shelf_pack(k, 0, &used)) return -1;
    double lo = 0, hi = scale_bound(k, k->P, k->L);
    if (!isfinite(hi)) return 1;
    if (shelf_pack(k, hi, &used)) return hi;
    for (int s = 0; s < PACK_BISECTION_STEPS; s++) {
        double mid = lo + 0.5 * (hi - lo);
        if (!(mid > lo && mid < hi)) break;
        if (shelf_pack(k, mid, &used)) lo = mid;
        else hi = mid;
    }
    return lo;
}

static double tri_area(const double *a, const double *b, const double *c)
{
    return 0.5 * fabs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
}

static double chart_uv_area(const double *uv, const int32_t *tri, int32_t n_tri)
{
    double a = 0;
    for (int32_t t = 0; t < n_tri; t++)
        a += tri_area(uv + 2 * tri[3 * t], uv + 2 * tri[3 * t + 1], uv + 2 * tri[3 * t + 2]);
    return a;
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

void cm_pack_apply(const cm_pack_transform *t, const double *uv, int32_t n, double *out_uv)
{
    for (int32_t j = 0; j < n; j++) {
        double u = uv[2 * j], v = uv[2 * j + 1];
        out_uv[2 * j] = t->scale * (t->c * u - t->s * v) + t->tx;
        out_uv[2 * j + 1] = t->scale * (t->s * u + t->c * v) + t->ty;
    }
}

/* The report, measured on the transformed points. box holds 4n, keys n,
 * ws 2 * max n_uv doubles. */
static void measure(const cm_pack_chart *charts, int32_t n, const cm_pack_transform *tr,
                    int res, double *box, keyed *keys, double *ws, cm_pack_report *rep)
{
    double eff = 0, border = INFINITY;
    for (int32_t i = 0; i < n; i++) {
        const cm_pack_chart *ch = &charts[i];
        cm_pack_apply(&tr[i], ch->uv, ch->n_uv, ws);
        double *b = box + 4 * (size_t)i;
        b[0] = b[1] = INFINITY;
        b[2] = b[3] = -INFINITY;
        for (int32_t j = 0; j < ch->n_uv; j++) {
            b[0] = fmin(b[0], ws[2 * j]);
            b[1] = fmin(b[1], ws[2 * j + 1]);
            b[2] = fmax(b[2], ws[2 * j]);
            b[3] = fmax(b[3], ws[2 * j + 1]);
        }
        eff += chart_uv_area(ws, ch->tri, ch->n_tri);
        border = fmin(border, fmin(fmin(b[0], b[1]), fmin(1 - b[2], 1 - b[3])));
        keys[i] = (keyed){b[0], i};
    }
    /* Sweep in x: once a box starts more than the best gap right of a's
     * right side, neither it nor any later one can beat the best. */
    qsort(keys, (size_t)n, sizeof *keys, cmp_keyed_asc);
    double gap = INFINITY;
    for (int32_t p = 0; p < n; p++) {
        const double *a = box + 4 * (size_t)keys[p].i;
        for (int32_t q = p + 1; q < n; q++) {
            const double *b = box + 4 * (size_t)keys[q].i;
            if (b[0] - a[2] >= gap) break;
            double gx = fmax(b[0] - a[2], a[0] - b[2]);
            double gy = fmax(b[1] - a[3], a[1] - b[3]);
            gap = fmin(gap, fmax(gx, gy));
        }
    }
    rep->efficiency = eff;
    rep->min_gap_texels = gap * res;
    rep->min_border_texels = border * res;
}

typedef struct pack_ws {
    chart_frame *fr;
    double *w, *h, *shelf_y, *shelf_fill, *X, *Y, *box, *uvws;
    int32_t *order;
    keyed *keys;
    pt *pts;
    cm_pack_transform *tr;
} pack_ws;

static void pack_ws_free(pack_ws *s)
{
    free(s->fr);
    free(s->w);
    free(s->h);
    free(s->shelf_y);
    free(s->shelf_fill);
    free(s->X);
    free(s->Y);
    free(s->box);
    free(s->uvws);
    free(s->order);
    free(s->keys);
    free(s->pts);
    free(s->tr);
}

static int pack_ws_alloc(pack_ws *s, size_t n, size_t max_uv)
{
    memset(s, 0, sizeof *s);
    s->fr = malloc(n * sizeof *s->fr);
    s->w = malloc(n * sizeof(double));
    s->h = malloc(n * sizeof(double));
    s->shelf_y = malloc(n * sizeof(double));
    s->shelf_fill = malloc(n * sizeof(double));
    s->X = malloc(n * sizeof(double));
    s->Y = malloc(n * sizeof(double));
    s->box = malloc(4 * n * sizeof(double));
    s->uvws = malloc(2 * max_uv * sizeof(double));
    s->order = malloc(n * sizeof(int32_t));
    s->keys = malloc(n * sizeof(keyed));
    s->pts = malloc(3 * max_uv * sizeof(pt));
    s->tr = malloc(n * sizeof(cm_pack_transform));
    return s->fr && s->w && s->h && s->shelf_y && s->shelf_fill && s->X && s->Y && s->box &&
           s->uvws && s->order && s->keys && s->pts && s->tr;
}

/* The orientation (-1 none, 0 wide, 1 tall) and the global scale: with a
 * density, the orientation that fits it in the lower pile of shelves;
 * without, the one with the larger scale. Ties go to the first tried. */
static cm_status choose_scale(packer *k, const chart_frame *fr, const cm_pack_options *o,
                              int res, double pad, int *best_t, double *best_S, cm_error *err)
{
    const double want = o->texel_density / res; /* 0: search */
    const int n_orient = o->no_rotation ? 1 : 2;
    double best_used = INFINITY;
    *best_t = -2;
    *best_S = -1;
    for (int t = 0; t < n_orient; t++) {
        int tall = o->no_rotation ? -1 : t;
        packer_orient(k, fr, tall);
        double used = 0, S = want > 0 ? (shelf_pack(k, want, &used) ? want : -1) : largest_scale(k);
        if (S < 0) continue;
        if (want > 0 ? used < best_used : S > *best_S) {
            best_used = used;
            *best_t = tall;
            *best_S = S;
        }
    }
    if (*best_S >= 0) return CM_OK;
    if (want == 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "%d charts with %g texels of padding do not fit a %d-texel square "
                       "even as points", (int)k->n, pad, res);
    double fits = -1;
    for (int t = 0; t < n_orient; t++) {
        packer_orient(k, fr, o->no_rotation ? -1 : t);
        fits = fmax(fits, largest_scale(k));
    }
    if (fits < 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "texel_density %g: %d charts with %g texels of padding do not fit "
                       "a %d-texel square at any density", o->texel_density, (int)k->n,
                       pad, res);
    return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                   "texel_density %g texels per unit: the %d charts do not fit one %d-texel "
                   "square (at most %.6g texels per unit fit)", o->texel_density, (int)k->n,
                   res, fits * res);
}

/* The frames, the orientation and scale, the transforms into s->tr and the
 * report into r, for validated charts and resolved options. */
static cm_status pack(const cm_pack_chart *charts, int32_t n, const cm_pack_options *o,
                      int res, double pad, pack_ws *s, cm_pack_report *r, cm_error *err)
{
    memset(r, 0, sizeof *r);
    r->charts = n;
    r->first_unscaled = -1;
    double reach = 0;
    for (int32_t i = 0; i < n; i++) {
        double a = chart_uv_area(charts[i].uv, charts[i].tri, charts[i].n_tri);
        chart_frame_compute(&charts[i], a, !o->no_rotation, s->pts, &s->fr[i]);
        if (!(a > 0 && charts[i].area3d > 0) && r->unscaled_charts++ == 0)
            r->first_unscaled = i;
        reach = fmax(reach, s->fr[i].reach);
    }

    packer k = {.n = n, .w = s->w, .h = s->h, .order = s->order, .keys = s->keys,
                .shelf_y = s->shelf_y, .shelf_fill = s->shelf_fill, .X = s->X, .Y = s->Y};
    /* The margin bounds the rounding of apply at the largest scale any
     * orientation can reach (the bounds without the margin are larger). */
    const double pad_uv = pad / res;
    double S_reach = o->texel_density / res;
    for (int t = 0; t < (o->no_rotation ? 1 : 2) && S_reach == 0; t++) {
        packer_orient(&k, s->fr, o->no_rotation ? -1 : t);
        double b = scale_bound(&k, pad_uv, 1 - pad_uv);
        S_reach = fmax(S_reach, isfinite(b) ? b : 1);
    }
    k.P = pad_uv + PACK_MARGIN_TEXELS / res + 8 * DBL_EPSILON * (1 + 2 * S_reach * reach);
    k.L = 1 - k.P;

    int best_t;
    double S, used;
    cm_status st = choose_scale(&k, s->fr, o, res, pad, &best_t, &S, err);
    if (st != CM_OK) return st;
    packer_orient(&k, s->fr, best_t);
    if (!shelf_pack(&k, S, &used))
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "pack: scale %g fitted once but not again", S);
    for (int32_t i = 0; i < n; i++) {
        const chart_frame *f = &s->fr[i];
        cm_pack_transform *t = &s->tr[i];
        double x0 = f->x0, y0 = f->y0;
        t->c = f->c;
        t->s = f->s;
        if (quarter_turn(f, best_t)) { /* then (x, y) -> (-y, x) */
            t->c = -f->s;
            t->s = f->c;
            x0 = -f->y1;
            y0 = f->x0;
        }
        t->scale = S * f->density;
        t->tx = k.P + k.X[i] - S * x0;
        t->ty = k.P + k.Y[i] - S * y0;
    }
    measure(charts, n, s->tr, res, s->box, s->keys, s->uvws, r);
    r->texels_per_unit = S * res;
    r->standing = best_t;
    r->search_steps = k.steps;
    if (!(r->min_gap_texels >= pad && r->min_border_texels >= pad))
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1,
                       "pack: measured gaps %g (boxes) and %g (border) texels are below the "
                       "padding %g", r->min_gap_texels, r->min_border_texels, pad);
    return CM_OK;
}

cm_status cm_pack_charts(const cm_pack_chart *charts, int32_t n, const cm_pack_options *opts,
                         cm_pack_transform *out, cm_pack_report *rep, cm_error *err)
{
    cm_pack_options o = {0};
    if (opts) o = *opts;
    if (n < 1) return cm_fail(err, CM_ERR_EMPTY, 0, -1, "no charts to pack (n = %d)", (int)n);
    if (!charts || !out)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "%s is NULL", charts ? "out" : "charts");
    if (o.resolution < 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "resolution %d is negative", o.resolution);
    int res = o.resolution ? o.resolution : PACK_DEFAULT_RESOLUTION;
    if (!isfinite(o.padding) || o.padding < 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "padding %g texels is negative or not finite", o.padding);
    double pad = o.padding > 0 ? o.padding : PACK_DEFAULT_PADDING;
    if (!(2 * pad < res))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "padding %g texels leaves no room in a %d-texel square", pad, res);
    if (!isfinite(o.texel_density) || o.texel_density < 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "texel_density %g is negative or not finite", o.texel_density);
    int32_t max_uv = 1;
    for (int32_t i = 0; i < n; i++) {
        cm_status st = check_chart(&charts[i], i, err);
        if (st != CM_OK) return st;
        if (charts[i].n_uv > max_uv) max_uv = charts[i].n_uv;
    }

    pack_ws s;
    cm_pack_report r;
    cm_status st;
    if (!pack_ws_alloc(&s, (size_t)n, (size_t)max_uv))
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory packing %d charts", (int)n);
    else
        st = pack(charts, n, &o, res, pad, &s, &r, err);
    if (st == CM_OK) {
        memcpy(out, s.tr, (size_t)n * sizeof *out);
        if (rep) *rep = r;
    }
    pack_ws_free(&s);
    return st;
}
