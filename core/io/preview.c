/* preview.c - SVG preview of a UV layout, faces coloured by their
 * quasi-conformal distortion (QC, see distortion.c and paper section 4,
 * whose figures 9 and 11 show the same kind of plot).
 *
 * Layout of the picture: the UV bounding box scaled uniformly into a
 * 1000 x 1000 px square at (20, 20), the v axis pointing up; a colour bar
 * with tick labels on the right; a caption with the statistics below.
 * Colours: Moreland's "cool to warm" diverging map (blue at QC = 1, grey
 * near 1.41, red at QC >= 2), with t = log2(QC) clamped to [0, 1], so the
 * scale is logarithmic in between; flipped or collapsed faces (QC = +inf
 * or not finite) are black.
 *
 * Size: coordinates are integers in units of 0.1 px (4-5 significant
 * digits) inside a scaled group. Below EDGE_LIMIT faces every face is its
 * own <polygon> with a thin edge stroke. From EDGE_LIMIT faces on, faces
 * are grouped into 64 colour buckets (plus black), each bucket one <path>
 * of relative moves, stroked in its own colour to hide anti-aliasing
 * seams; faces that round to zero area are dropped there (they would draw
 * nothing), except flipped ones, which are always drawn.
 * All numbers are formatted by hand: the output does not depend on the
 * C locale, and the same input gives the same bytes.
 */
#include "result.h"
#include "preview.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define VIEW 1000.0      /* px, side of the drawing square */
#define MARGIN 20        /* px */
#define SUB 10           /* coordinate units per px */
#define EDGE_LIMIT 20000 /* faces; at or above: fill only, bucketed */
#define NBUCKET 64

/* ---- text buffer ---------------------------------------------------------- */

typedef struct sbuf { char *p; size_t n, cap; int oom; } sbuf;

static void sb_put(sbuf *b, const char *s, size_t n)
{
    if (b->oom) return;
    if (b->n + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (cap < b->n + n + 1) cap *= 2;
        char *p = realloc(b->p, cap);
        if (!p) { b->oom = 1; return; }
        b->p = p;
        b->cap = cap;
    }
    memcpy(b->p + b->n, s, n);
    b->n += n;
    b->p[b->n] = 0;
}

static void sb_str(sbuf *b, const char *s) { sb_put(b, s, strlen(s)); }

static void sb_int(sbuf *b, long long v)
{
    char tmp[24];
    int k = 0;
    unsigned long long u = v < 0 ? 0ULL - (unsigned long long)v : (unsigned long long)v;
    do { tmp[k++] = (char)('0' + u % 10); u /= 10; } while (u);
    if (v < 0) tmp[k++] = '-';
    char out[24];
    for (int i = 0; i < k; i++) out[i] = tmp[k - 1 - i];
    sb_put(b, out, (size_t)k);
}

/* Fixed-point with `dec` decimals, independent of the locale. */
static void sb_fix(sbuf *b, double x, int dec)
{
    if (x != x) { sb_str(b, "nan"); return; }
    if (!isfinite(x) || fabs(x) >= 9e18) { sb_str(b, x < 0 ? "-inf" : "inf"); return; }
    if (fabs(x) >= 1e12) { sb_int(b, llround(x)); return; } /* decimals would overflow */
    long long scale = 1;
    for (int i = 0; i < dec; i++) scale *= 10;
    long long v = llround(x * (double)scale);
    if (v < 0) { sb_str(b, "-"); v = -v; }
    sb_int(b, v / scale);
    if (dec > 0) {
        char frac[24];
        long long r = v % scale;
        for (int i = dec - 1; i >= 0; i--) { frac[i] = (char)('0' + r % 10); r /= 10; }
        sb_str(b, ".");
        sb_put(b, frac, (size_t)dec);
    }
}

/* ---- colours ---------------------------------------------------------------- */

/* Moreland (2009) "Diverging Color Maps for Scientific Visualization",
 * cool-to-warm, sampled at t = 0, 1/8, ..., 1 (sRGB, 0-255); linear
 * interpolation between samples. */
static const unsigned char COOLWARM[9][3] = {
    {59, 76, 192}, {98, 130, 234}, {141, 176, 254}, {184, 208, 249}, {221, 221, 221},
    {245, 196, 173}, {244, 154, 123}, {222, 96, 77}, {180, 4, 38}};

static void colour_at(double t, int rgb[3])
{
    if (!(t > 0)) t = 0;
    if (t > 1) t = 1;
    double x = t * 8;
    int i = (int)x;
    if (i > 7) i = 7;
    double w = x - i;
    for (int k = 0; k < 3; k++)
        rgb[k] = (int)lround((1 - w) * COOLWARM[i][k] + w * COOLWARM[i + 1][k]);
}

/* t in [0, 1] of a QC value; -1 for "black" (flipped / not finite). */
static double qc_t(double qc)
{
    if (!isfinite(qc) || !(qc > 0)) return -1;
    double t = log2(qc);
    return t < 0 ? 0 : (t > 1 ? 1 : t);
}

static void sb_colour(sbuf *b, double t)
{
    static const char hex[] = "0123456789abcdef";
    char s[8] = "#000000";
    if (t >= 0) {
        int rgb[3];
        colour_at(t, rgb);
        for (int k = 0; k < 3; k++) { s[1 + 2 * k] = hex[rgb[k] >> 4]; s[2 + 2 * k] = hex[rgb[k] & 15]; }
    }
    sb_put(b, s, 7);
}

/* ---- geometry ---------------------------------------------------------------- */

typedef struct view { double umin, vmax, s, ox, oy; } view;

/* Vertex position in units of 1/SUB px inside the drawing square. */
static void to_px(const view *w, const double *uv, int32_t v, long long *x, long long *y)
{
    *x = llround(((uv[2 * (size_t)v] - w->umin) * w->s + w->ox) * SUB);
    *y = llround(((w->vmax - uv[2 * (size_t)v + 1]) * w->s + w->oy) * SUB);
}

static int finite_uv(const double *uv, int32_t v)
{
    return isfinite(uv[2 * (size_t)v]) && isfinite(uv[2 * (size_t)v + 1]);
}

static int face_ok(const cm_result *r, int32_t f)
{
    const int32_t *t = r->tri + 3 * (size_t)f;
    for (int i = 0; i < 3; i++)
        if (t[i] < 0 || t[i] >= r->nv || !finite_uv(r->uv, t[i])) return 0;
    return 1;
}

static void faces_polygons(sbuf *b, const cm_result *r, const view *w)
{
    sb_str(b, "<g stroke=\"#303030\" stroke-width=\"2\" stroke-linejoin=\"round\">\n");
    for (int32_t f = 0; f < r->nf; f++) {
        if (!face_ok(r, f)) continue;
        sb_str(b, "<polygon points=\"");
        for (int i = 0; i < 3; i++) {
            long long x, y;
            to_px(w, r->uv, r->tri[3 * (size_t)f + i], &x, &y);
            if (i) sb_str(b, " ");
            sb_int(b, x);
            sb_str(b, ",");
            sb_int(b, y);
        }
        sb_str(b, "\" fill=\"");
        sb_colour(b, r->face_qc ? qc_t(r->face_qc[f]) : 0.5);
        sb_str(b, "\"/>\n");
    }
    sb_str(b, "</g>\n");
}

static int bucket_of(const cm_result *r, int32_t f)
{
    double t = r->face_qc ? qc_t(r->face_qc[f]) : 0.5;
    if (t < 0) return NBUCKET; /* black, drawn last */
    int k = (int)(t * NBUCKET);
    return k >= NBUCKET ? NBUCKET - 1 : k;
}

static cm_status faces_buckets(sbuf *b, const cm_result *r, const view *w)
{
    /* Counting sort of the faces by bucket, index order inside a bucket. */
    int32_t start[NBUCKET + 2] = {0};
    int32_t *order = malloc((size_t)r->nf * sizeof *order);
    if (!order) return CM_ERR_NOMEM;
    for (int32_t f = 0; f < r->nf; f++) start[bucket_of(r, f) + 1]++;
    for (int k = 0; k <= NBUCKET; k++) start[k + 1] += start[k];
    int32_t fill[NBUCKET + 1];
    memcpy(fill, start, sizeof fill);
    for (int32_t f = 0; f < r->nf; f++) order[fill[bucket_of(r, f)]++] = f;

    for (int k = 0; k <= NBUCKET; k++) {
        if (start[k] == start[k + 1]) continue;
        int black = k == NBUCKET;
        double t = black ? -1 : (k + 0.5) / NBUCKET;
        sb_str(b, "<path fill=\"");
        sb_colour(b, t);
        sb_str(b, "\" stroke=\"");
        sb_colour(b, t);
        sb_str(b, black ? "\" stroke-width=\"10\" d=\"" : "\" stroke-width=\"3\" d=\"");
        long long cx = 0, cy = 0; /* current point: start of the last subpath */
        int first = 1;
        for (int32_t i = start[k]; i < start[k + 1]; i++) {
            int32_t f = order[i];
            if (!face_ok(r, f)) continue;
            long long x[3], y[3];
            for (int j = 0; j < 3; j++) to_px(w, r->uv, r->tri[3 * (size_t)f + j], &x[j], &y[j]);
            long long cr = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]);
            if (cr == 0 && !black) continue;
            if (first) { sb_str(b, "M"); sb_int(b, x[0]); sb_str(b, " "); sb_int(b, y[0]); first = 0; }
            else { sb_str(b, "m"); sb_int(b, x[0] - cx); sb_str(b, " "); sb_int(b, y[0] - cy); }
            sb_str(b, "l"); sb_int(b, x[1] - x[0]); sb_str(b, " "); sb_int(b, y[1] - y[0]);
            sb_str(b, " "); sb_int(b, x[2] - x[1]); sb_str(b, " "); sb_int(b, y[2] - y[1]);
            sb_str(b, "z");
            cx = x[0];
            cy = y[0];
        }
        sb_str(b, "\"/>\n");
    }
    free(order);
    return CM_OK;
}

static void outline(sbuf *b, const cm_result *r, const view *w)
{
    if (!r->boundary_loop || r->n_boundary < 2) return;
    for (int32_t i = 0; i < r->n_boundary; i++) {
        int32_t v = r->boundary_loop[i];
        if (v < 0 || v >= r->nv || !finite_uv(r->uv, v)) return;
    }
    sb_str(b, "<path fill=\"none\" stroke=\"#000000\" stroke-width=\"8\" stroke-linejoin=\"round\" d=\"");
    for (int32_t i = 0; i < r->n_boundary; i++) {
        long long x, y;
        to_px(w, r->uv, r->boundary_loop[i], &x, &y);
        sb_str(b, i ? " L" : "M");
        sb_int(b, x);
        sb_str(b, " ");
        sb_int(b, y);
    }
    sb_str(b, " Z\"/>\n");
}

/* ---- legend and caption ------------------------------------------------------- */

#define BAR_X 1060
#define BAR_TOP 120
#define BAR_H 800

static void legend(sbuf *b)
{
    sb_str(b, "<defs><linearGradient id=\"qcbar\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">\n");
    for (int i = 0; i <= 8; i++) {
        sb_str(b, "<stop offset=\"");
        sb_fix(b, i / 8.0, 3);
        sb_str(b, "\" stop-color=\"");
        sb_colour(b, i / 8.0);
        sb_str(b, "\"/>\n");
    }
    sb_str(b, "</linearGradient></defs>\n");
    sb_str(b, "<g font-family=\"sans-serif\" font-size=\"14\" fill=\"#000000\">\n");
    sb_str(b, "<text x=\"1060\" y=\"105\" font-weight=\"bold\">QC</text>\n");
    sb_str(b, "<rect x=\"1060\" y=\"120\" width=\"24\" height=\"800\" fill=\"url(#qcbar)\" stroke=\"#000000\" stroke-width=\"0.5\"/>\n");
    static const double ticks[5] = {1.0, 1.1, 1.25, 1.5, 2.0};
    static const char *labels[5] = {"1.0", "1.1", "1.25", "1.5", "2+"};
    for (int i = 0; i < 5; i++) {
        double y = BAR_TOP + BAR_H * (1 - log2(ticks[i]));
        sb_str(b, "<line x1=\"1084\" x2=\"1090\" y1=\"");
        sb_fix(b, y, 1);
        sb_str(b, "\" y2=\"");
        sb_fix(b, y, 1);
        sb_str(b, "\" stroke=\"#000000\"/>\n<text x=\"1094\" y=\"");
        sb_fix(b, y + 5, 1);
        sb_str(b, "\">");
        sb_str(b, labels[i]);
        sb_str(b, "</text>\n");
    }
    sb_str(b, "<rect x=\"1060\" y=\"950\" width=\"24\" height=\"20\" fill=\"#000000\"/>\n");
    sb_str(b, "<text x=\"1094\" y=\"965\">flipped</text>\n</g>\n");
}

static void caption(sbuf *b, const cm_result *r)
{
    const cm_stats *s = &r->stats;
    sb_str(b, "<text x=\"20\" y=\"1050\" font-family=\"sans-serif\" font-size=\"16\">faces ");
    sb_int(b, r->nf);
    sb_str(b, " | QC mean ");
    sb_fix(b, s->qc_mean, 4);
    sb_str(b, " p99 ");
    sb_fix(b, s->qc_p99, 4);
    sb_str(b, " max ");
    sb_fix(b, s->qc_max, 4);
    sb_str(b, " | flipped ");
    sb_int(b, s->flipped_faces);
    sb_str(b, " | collapsed ");
    sb_int(b, s->collapsed_faces);
    sb_str(b, "</text>\n<text x=\"20\" y=\"1075\" font-family=\"sans-serif\" font-size=\"14\">area |log ratio| mean ");
    sb_fix(b, s->area_log_mean, 4);
    sb_str(b, " | min UV angle ");
    sb_fix(b, s->min_uv_angle * (180.0 / M_PI), 3);
    sb_str(b, " deg | boundary self-intersections ");
    sb_int(b, s->boundary_self_intersections);
    sb_str(b, "</text>\n");
}

cm_status cm_svg_write(const cm_mesh *mesh, const cm_result *result,
                       char **buf, size_t *len, cm_error *err)
{
    (void)mesh; /* everything drawn is in the result */
    return cm_svg_write_layout(result, 0, buf, len, err);
}

cm_status cm_svg_write_layout(const cm_result *result, int unit_squares,
                              char **buf, size_t *len, cm_error *err)
{
    if (buf) *buf = NULL;
    if (len) *len = 0;
    if (!result || !buf || !len)
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "cm_svg_write: NULL argument");
    if (result->nf <= 0 || result->nv <= 0 || !result->uv || !result->tri)
        return cm_fail(err, CM_ERR_EMPTY, 0, -1, "cm_svg_write: nothing to draw (%d vertices, %d faces)",
                       (int)result->nv, (int)result->nf);

    double umin = INFINITY, umax = -INFINITY, vmin = INFINITY, vmax = -INFINITY;
    for (int32_t v = 0; v < result->nv; v++) {
        if (!finite_uv(result->uv, v)) continue;
        umin = fmin(umin, result->uv[2 * (size_t)v]); umax = fmax(umax, result->uv[2 * (size_t)v]);
        vmin = fmin(vmin, result->uv[2 * (size_t)v + 1]); vmax = fmax(vmax, result->uv[2 * (size_t)v + 1]);
    }
    view w = {0, 0, 1, MARGIN, MARGIN};
    if (unit_squares > 0) {
        /* an atlas: the whole squares (pages side by side in u), so that
         * the padding shows */
        umin = 0, umax = unit_squares, vmin = 0, vmax = 1;
    }
    if (umin <= umax) {
        double ext = fmax(umax - umin, vmax - vmin);
        w.umin = umin;
        w.vmax = vmax;
        w.s = ext > 0 ? VIEW / ext : 1;
        w.ox = MARGIN + 0.5 * (VIEW - (umax - umin) * w.s); /* centre the short side */
        w.oy = MARGIN + 0.5 * (VIEW - (vmax - vmin) * w.s);
    }

    sbuf b = {0};
    sb_str(&b, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
               "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1200\" height=\"1100\" viewBox=\"0 0 1200 1100\">\n"
               "<title>circlemap UV layout coloured by quasi-conformal distortion</title>\n"
               "<rect width=\"1200\" height=\"1100\" fill=\"#ffffff\"/>\n");
    sb_str(&b, "<g transform=\"scale(0.1)\">\n");
    cm_status st = CM_OK;
    if (result->nf < EDGE_LIMIT) faces_polygons(&b, result, &w);
    else st = faces_buckets(&b, result, &w);
    outline(&b, result, &w);
    for (int p = 0; p < unit_squares; p++) {
        char r[200];
        snprintf(r, sizeof r,
                 "<rect x=\"%lld\" y=\"%lld\" width=\"%lld\" height=\"%lld\" fill=\"none\" "
                 "stroke=\"#000000\" stroke-width=\"4\"/>\n",
                 llround(((p - w.umin) * w.s + w.ox) * SUB), llround(((w.vmax - 1) * w.s + w.oy) * SUB),
                 llround(w.s * SUB), llround(w.s * SUB));
        sb_str(&b, r);
    }
    sb_str(&b, "</g>\n");
    legend(&b);
    caption(&b, result);
    sb_str(&b, "</svg>\n");
    if (st != CM_OK || b.oom) {
        free(b.p);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory writing the SVG of %d faces", (int)result->nf);
    }
    *buf = b.p;
    *len = b.n;
    return CM_OK;
}
