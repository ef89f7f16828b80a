/* footprint.c - conservative cover and padding halo of a chart on the texel
 * grid, from its boundary segments.
 *
 * Work happens in the footprint's box (coordinates shifted by the box's
 * corner) on a bitmap of w x h cells: the boundary's cells are marked row
 * band by row band, the inside is filled along each row centre between
 * pairs of boundary crossings (half-open rule on the segments' y ranges, so
 * a vertex on the centre line is crossed once), the spans of the cover are
 * read off, and the halo is the cover grown by k cells along the rows and
 * then across k rows either side, in a second bitmap. See footprint.h for
 * why the two together keep charts at least k texels apart.
 */
#include "footprint.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define FOOTPRINT_MAX_SIDE (1 << 30)

typedef struct crossing {
    int32_t row;
    double x;
} crossing;

static void set_range(uint64_t *row, int32_t a, int32_t b)
{
    int32_t wa = a >> 6, wb = b >> 6;
    uint64_t ma = ~0ull << (a & 63), mb = ~0ull >> (63 - (b & 63));
    if (wa == wb) {
        row[wa] |= ma & mb;
        return;
    }
    row[wa] |= ma;
    for (int32_t w = wa + 1; w < wb; w++) row[w] = ~0ull;
    row[wb] |= mb;
}

static int grow(void **p, int32_t *cap, int32_t need, size_t size)
{
    if (need <= *cap) return 1;
    int32_t c = *cap ? *cap : 64;
    while (c < need) c = c > (INT32_MAX >> 1) ? INT32_MAX : 2 * c;
    void *q = realloc(*p, (size_t)c * size);
    if (!q) return 0;
    *p = q;
    *cap = c;
    return 1;
}

/* Append the spans of bitmap row r (nw words, w cells) to *spans. */
static int read_spans(const uint64_t *row, int32_t nw, int32_t r, cm_span **spans,
                      int32_t *n, int32_t *cap, int64_t *cells)
{
    int32_t x = 0, end = nw * 64;
    while (x < end) {
        int32_t w = x >> 6;
        uint64_t word = row[w] & (~0ull << (x & 63));
        if (!word) { x = (w + 1) * 64; continue; }
        int32_t a = w * 64 + __builtin_ctzll(word);
        /* the run ends at the first clear bit from a */
        int32_t b = a;
        for (;;) {
            int32_t wb = b >> 6;
            uint64_t inv = ~row[wb] & (~0ull << (b & 63));
            if (inv) { b = wb * 64 + __builtin_ctzll(inv); break; }
            b = (wb + 1) * 64;
            if (b >= end) break;
        }
        if (!grow((void **)spans, cap, *n + 1, sizeof **spans)) return 0;
        (*spans)[(*n)++] = (cm_span){r, a, b - 1};
        if (cells) *cells += b - a;
        x = b;
    }
    return 1;
}

/* Mark the cells of row band r that segment (x0,y0)-(x1,y1) (box
 * coordinates) passes within FOOTPRINT_EPS of. */
static void mark_segment_row(uint64_t *row, int32_t w, int32_t r, double x0, double y0,
                             double x1, double y1)
{
    double xa, xb;
    double dy = y1 - y0;
    if (dy == 0) {
        xa = fmin(x0, x1);
        xb = fmax(x0, x1);
    } else {
        double ta = (r - FOOTPRINT_EPS - y0) / dy, tb = (r + 1 + FOOTPRINT_EPS - y0) / dy;
        if (ta > tb) { double t = ta; ta = tb; tb = t; }
        ta = fmax(ta, 0);
        tb = fmin(tb, 1);
        if (ta > tb) return;
        double xa0 = x0 + ta * (x1 - x0), xb0 = x0 + tb * (x1 - x0);
        xa = fmin(xa0, xb0);
        xb = fmax(xa0, xb0);
    }
    int32_t a = (int32_t)floor(xa - FOOTPRINT_EPS), b = (int32_t)floor(xb + FOOTPRINT_EPS);
    if (a < 0) a = 0;
    if (b > w - 1) b = w - 1;
    if (a <= b) set_range(row, a, b);
}

void cm_footprint_release(cm_footprint *fp)
{
    if (!fp) return;
    free(fp->cover);
    free(fp->halo);
    free(fp->bits);
    free(fp->cross);
    free(fp->row_start);
    free(fp->xs);
    memset(fp, 0, sizeof *fp);
}

cm_status cm_footprint_build(cm_footprint *fp, const double *seg, int32_t n_seg,
                             const double *pts, int32_t n_pts, int32_t k, cm_error *err)
{
    fp->n_cover = fp->n_halo = 0;
    fp->cover_cells = 0;
    fp->k = k;
    if (n_seg <= 0 && n_pts <= 0)
        return cm_fail(err, CM_ERR_EMPTY, 0, -1, "footprint of nothing (no segment, no point)");
    double xmin = INFINITY, ymin = INFINITY, xmax = -INFINITY, ymax = -INFINITY;
    for (int32_t i = 0; i < 2 * n_seg; i++) {
        double x = seg[2 * i], y = seg[2 * i + 1];
        xmin = fmin(xmin, x); xmax = fmax(xmax, x);
        ymin = fmin(ymin, y); ymax = fmax(ymax, y);
    }
    for (int32_t i = 0; i < n_pts; i++) {
        double x = pts[2 * i], y = pts[2 * i + 1];
        xmin = fmin(xmin, x); xmax = fmax(xmax, x);
        ymin = fmin(ymin, y); ymax = fmax(ymax, y);
    }
    double fx0 = floor(xmin - FOOTPRINT_EPS) - k, fy0 = floor(ymin - FOOTPRINT_EPS) - k;
    double fw = floor(xmax + FOOTPRINT_EPS) + k - fx0 + 1;
    double fh = floor(ymax + FOOTPRINT_EPS) + k - fy0 + 1;
    if (!(fw <= FOOTPRINT_MAX_SIDE && fh <= FOOTPRINT_MAX_SIDE && fabs(fx0) < FOOTPRINT_MAX_SIDE &&
          fabs(fy0) < FOOTPRINT_MAX_SIDE))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "footprint box %.0f x %.0f cells at (%.0f, %.0f) is beyond 2^30",
                       fw, fh, fx0, fy0);
    int32_t w = (int32_t)fw, h = (int32_t)fh, nw = (w + 63) / 64;
    fp->w = w;
    fp->h = h;
    fp->ox = (int32_t)fx0;
    fp->oy = (int32_t)fy0;
    size_t words = (size_t)nw * (size_t)h;
    if (2 * words > fp->cap_bits) {
        uint64_t *b = realloc(fp->bits, 2 * words * sizeof *b);
        if (!b) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for a %d x %d footprint", w, h);
        fp->bits = b;
        fp->cap_bits = 2 * words;
    }
    uint64_t *cov = fp->bits, *hal = fp->bits + words;
    memset(cov, 0, 2 * words * sizeof *cov);

    /* The boundary's cells, and the crossings of the row centres. */
    size_t n_cross = 0;
    for (int32_t i = 0; i < n_seg; i++) {
        double x0 = seg[4 * i] - fx0, y0 = seg[4 * i + 1] - fy0;
        double x1 = seg[4 * i + 2] - fx0, y1 = seg[4 * i + 3] - fy0;
        int32_t r0 = (int32_t)floor(fmin(y0, y1) - FOOTPRINT_EPS);
        int32_t r1 = (int32_t)floor(fmax(y0, y1) + FOOTPRINT_EPS);
        for (int32_t r = r0 < 0 ? 0 : r0; r <= r1 && r < h; r++)
            mark_segment_row(cov + (size_t)r * nw, w, r, x0, y0, x1, y1);
        double lo = fmin(y0, y1), hi = fmax(y0, y1);
        /* centres c = r + 0.5 with lo <= c < hi */
        int32_t c0 = (int32_t)ceil(lo - 0.5), c1 = (int32_t)ceil(hi - 0.5) - 1;
        if (c1 >= c0) n_cross += (size_t)(c1 - c0 + 1);
    }
    if (n_cross > 0) {
        if (n_cross * sizeof(crossing) > fp->cap_cross * sizeof(double)) {
            size_t nd = (n_cross * sizeof(crossing) + sizeof(double) - 1) / sizeof(double);
            double *c = realloc(fp->cross, nd * sizeof(double));
            if (!c) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for %zu crossings", n_cross);
            fp->cross = c;
            fp->cap_cross = nd;
        }
        crossing *cr = (crossing *)(void *)fp->cross;
        size_t m = 0;
        for (int32_t i = 0; i < n_seg; i++) {
            double x0 = seg[4 * i] - fx0, y0 = seg[4 * i + 1] - fy0;
            double x1 = seg[4 * i + 2] - fx0, y1 = seg[4 * i + 3] - fy0;
            double lo = fmin(y0, y1), hi = fmax(y0, y1);
            int32_t c0 = (int32_t)ceil(lo - 0.5), c1 = (int32_t)ceil(hi - 0.5) - 1;
            for (int32_t r = c0; r <= c1; r++) {
                double c = r + 0.5;
                cr[m++] = (crossing){r, x0 + (c - y0) * (x1 - x0) / (y1 - y0)};
            }
        }
        /* by row (a counting sort: rows are few and known), then by x
         * within each row (a handful of crossings: insertion sort) */
        if (h + 2 > fp->cap_rows) {
            int32_t *rs = realloc(fp->row_start, ((size_t)h + 2) * sizeof *rs);
            if (!rs) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for %d footprint rows", h);
            fp->row_start = rs;
            fp->cap_rows = h + 2;
        }
        if (m > fp->cap_xs) {
            double *x = realloc(fp->xs, m * sizeof *x);
            if (!x) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for %zu crossings", m);
            fp->xs = x;
            fp->cap_xs = m;
        }
        int32_t *rs = fp->row_start;
        memset(rs, 0, ((size_t)h + 2) * sizeof *rs);
        for (size_t i = 0; i < m; i++)
            if (cr[i].row >= 0 && cr[i].row < h) rs[cr[i].row + 1]++;
        for (int32_t r = 0; r < h; r++) rs[r + 1] += rs[r];
        for (size_t i = 0; i < m; i++)
            if (cr[i].row >= 0 && cr[i].row < h) fp->xs[rs[cr[i].row]++] = cr[i].x;
        /* rs[r] is now the end of row r; its start is rs[r - 1] (0 for r = 0) */
        for (int32_t r = 0; r < h; r++) {
            int32_t a0 = r == 0 ? 0 : rs[r - 1], a1 = rs[r];
            double *xr = fp->xs + a0;
            for (int32_t i = 1; i < a1 - a0; i++) {
                double x = xr[i];
                int32_t j = i - 1;
                while (j >= 0 && xr[j] > x) { xr[j + 1] = xr[j]; j--; }
                xr[j + 1] = x;
            }
            for (int32_t i = 0; i + 1 < a1 - a0; i += 2) {
                int32_t a = (int32_t)ceil(xr[i] - 0.5), b = (int32_t)floor(xr[i + 1] - 0.5);
                if (a < 0) a = 0;
                if (b > w - 1) b = w - 1;
                if (a <= b) set_range(cov + (size_t)r * nw, a, b);
            }
        }
    }
    for (int32_t i = 0; i < n_pts; i++) {
        double x = pts[2 * i] - fx0, y = pts[2 * i + 1] - fy0;
        int32_t a = (int32_t)floor(x - FOOTPRINT_EPS), b = (int32_t)floor(x + FOOTPRINT_EPS);
        int32_t r0 = (int32_t)floor(y - FOOTPRINT_EPS), r1 = (int32_t)floor(y + FOOTPRINT_EPS);
        for (int32_t r = r0; r <= r1; r++) set_range(cov + (size_t)r * nw, a, b);
    }

    /* Cover spans; the halo along the rows into hal, then across rows. */
    for (int32_t r = 0; r < h; r++) {
        int32_t first = fp->n_cover;
        if (!read_spans(cov + (size_t)r * nw, nw, r, &fp->cover, &fp->n_cover, &fp->cap_cover,
                        &fp->cover_cells))
            goto nomem;
        for (int32_t s = first; s < fp->n_cover; s++) {
            int32_t a = fp->cover[s].a - k, b = fp->cover[s].b + k;
            set_range(hal + (size_t)r * nw, a < 0 ? 0 : a, b > w - 1 ? w - 1 : b);
        }
    }
    /* Rows grown by k either side, reusing cov (its spans are read). */
    memset(cov, 0, words * sizeof *cov);
    for (int32_t r = 0; r < h; r++) {
        const uint64_t *src = hal + (size_t)r * nw;
        int32_t q0 = r - k < 0 ? 0 : r - k, q1 = r + k > h - 1 ? h - 1 : r + k;
        for (int32_t q = q0; q <= q1; q++) {
            uint64_t *dst = cov + (size_t)q * nw;
            for (int32_t j = 0; j < nw; j++) dst[j] |= src[j];
        }
    }
    for (int32_t r = 0; r < h; r++)
        if (!read_spans(cov + (size_t)r * nw, nw, r, &fp->halo, &fp->n_halo, &fp->cap_halo, NULL))
            goto nomem;
    return CM_OK;
nomem:
    fp->n_cover = fp->n_halo = 0;
    return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for the spans of a %d x %d footprint",
                   w, h);
}
