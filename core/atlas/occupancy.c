/* occupancy.c - the texel grid of the atlas and the word-parallel fit test.
 *
 * Row layout: nw = res / 64 + 2 words, the bits from res on always set (the
 * outside is covered), so a shift towards lower columns that runs past the
 * last word only has to fill with ones. Level j of a row (j = 0 .. K,
 * 2^K <= res) has bit p set when a cell of [p, p + 2^j) is covered; then
 * "a cell of [p, p + L) is covered" is level j OR level j shifted by L - 2^j,
 * for 2^j <= L < 2^(j+1). Levels are rebuilt for the rows a placement
 * touches. Per row the longest free run is kept too: a footprint row with a
 * longer span cannot fit there at any column.
 *
 * The fit test at one row offset ORs, for every halo span, that run mask
 * shifted by the span's start into an accumulator; a zero bit left at x
 * means a fit at x. Footprint rows are taken bottom, top, then the middles
 * of ever finer halvings, and only the accumulator's words that still hold
 * a zero are computed, so most offsets are rejected after a few rows and
 * few words.
 */
#include "occupancy.h"
#include "circlemap_error.h"
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define OCC_MAX_RES 65536

struct cm_occupancy {
    int32_t res, nw, levels;
    uint64_t *lev;     /* levels * res * nw: level j of row r at ((j * res) + r) * nw */
    int32_t *run;      /* res: longest free run of each row */
    uint64_t *acc, *tmp, *tmp2;  /* nw each */
    /* find's workspace, res + 1 each: the longest halo span of each
     * footprint row, the index of its first span, the order rows are tested in */
    int32_t *span_max, *row_first, *order;
};

static uint64_t *level_row(const cm_occupancy *g, int32_t j, int32_t r)
{
    return g->lev + ((size_t)j * (size_t)g->res + (size_t)r) * (size_t)g->nw;
}

/* dst bit p = src bit p + s (s >= 0), ones from past the end; dst != src. */
static void shr_fill(uint64_t *dst, const uint64_t *src, int32_t nw, int32_t s)
{
    int32_t q = s >> 6, b = s & 63;
    for (int32_t i = 0; i < nw; i++) {
        int32_t a = i + q;
        uint64_t lo = a < nw ? src[a] : ~0ull;
        if (b == 0) { dst[i] = lo; continue; }
        uint64_t hi = a + 1 < nw ? src[a + 1] : ~0ull;
        dst[i] = (lo >> b) | (hi << (64 - b));
    }
}

static int32_t floor_log2(int32_t x)
{
    return 31 - __builtin_clz((unsigned)x);
}

/* The first column >= x whose bit is `set` (1 or 0), or res. */
static int32_t next_bit(const uint64_t *row, int32_t res, int32_t x, int set)
{
    while (x < res) {
        int32_t w = x >> 6;
        uint64_t word = (set ? row[w] : ~row[w]) & (~0ull << (x & 63));
        if (word) {
            int32_t c = w * 64 + __builtin_ctzll(word);
            return c < res ? c : res;
        }
        x = (w + 1) * 64;
    }
    return res;
}

/* The longest run of clear bits in the first res bits of row. */
static int32_t longest_free_run(const uint64_t *row, int32_t res)
{
    int32_t best = 0;
    for (int32_t x = next_bit(row, res, 0, 0); x < res;) {
        int32_t e = next_bit(row, res, x, 1);
        if (e - x > best) best = e - x;
        x = next_bit(row, res, e, 0);
    }
    return best;
}

static void rebuild_levels(cm_occupancy *g, int32_t r)
{
    for (int32_t j = 1; j < g->levels; j++) {
        uint64_t *prev = level_row(g, j - 1, r), *cur = level_row(g, j, r);
        shr_fill(cur, prev, g->nw, 1 << (j - 1));
        for (int32_t i = 0; i < g->nw; i++) cur[i] |= prev[i];
    }
    g->run[r] = longest_free_run(level_row(g, 0, r), g->res);
}

void cm_occupancy_clear(cm_occupancy *g)
{
    for (int32_t r = 0; r < g->res; r++) {
        uint64_t *row = level_row(g, 0, r);
        memset(row, 0, (size_t)g->nw * sizeof *row);
        row[g->res >> 6] |= ~0ull << (g->res & 63);
        for (int32_t i = (g->res >> 6) + 1; i < g->nw; i++) row[i] = ~0ull;
        rebuild_levels(g, r);
    }
}

void cm_occupancy_free(cm_occupancy *g)
{
    if (!g) return;
    free(g->lev);
    free(g->run);
    free(g->acc);
    free(g->span_max);
    free(g->row_first);
    free(g->order);
    free(g);
}

cm_status cm_occupancy_create(int32_t res, cm_occupancy **out, cm_error *err)
{
    *out = NULL;
    if (res < 1 || res > OCC_MAX_RES)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "grid of %d cells per side is outside 1..%d",
                       (int)res, OCC_MAX_RES);
    cm_occupancy *g = calloc(1, sizeof *g);
    if (!g) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for a %d-cell grid", (int)res);
    g->res = res;
    g->nw = res / 64 + 2;
    g->levels = floor_log2(res) + 1;
    g->lev = malloc((size_t)g->levels * (size_t)res * (size_t)g->nw * sizeof *g->lev);
    g->run = malloc((size_t)res * sizeof *g->run);
    g->acc = malloc(3 * (size_t)g->nw * sizeof *g->acc);
    g->span_max = malloc(((size_t)res + 1) * sizeof *g->span_max);
    g->row_first = malloc(((size_t)res + 1) * sizeof *g->row_first);
    g->order = malloc(((size_t)res + 1) * sizeof *g->order);
    if (!g->lev || !g->run || !g->acc || !g->span_max || !g->row_first || !g->order) {
        int levels = g->levels, nw = g->nw;
        cm_occupancy_free(g);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1,
                       "out of memory for a %d-cell grid (%d levels of %d words per row)",
                       (int)res, levels, nw);
    }
    g->tmp = g->acc + g->nw;
    g->tmp2 = g->tmp + g->nw;
    cm_occupancy_clear(g);
    *out = g;
    return CM_OK;
}

/* Word k of a row's mask "a cell of [p, p + L) is covered": level j OR
 * level j shifted down by d = L - 2^j (q words and b bits), ones past the
 * end. */
static inline uint64_t run_word(const uint64_t *lv, int32_t nw, int32_t k, int32_t q, int32_t b)
{
    if (k >= nw) return ~0ull;
    int32_t a = k + q;
    uint64_t lo = a < nw ? lv[a] : ~0ull;
    uint64_t sh = lo;
    if (b) {
        uint64_t hi = a + 1 < nw ? lv[a + 1] : ~0ull;
        sh = (lo >> b) | (hi << (64 - b));
    }
    return lv[k] | sh;
}

/* acc[lo..hi] |= (run mask of length L of row r) shifted down by a: only
 * the words that still hold a free column are computed. */
static void or_span(cm_occupancy *g, int32_t r, int32_t a, int32_t L, int32_t lo, int32_t hi)
{
    int32_t j = floor_log2(L), d = L - (1 << j);
    const uint64_t *lv = level_row(g, j, r);
    const int32_t nw = g->nw, dq = d >> 6, db = d & 63, aq = a >> 6, ab = a & 63;
    for (int32_t i = lo; i <= hi; i++) {
        uint64_t m0 = run_word(lv, nw, i + aq, dq, db);
        uint64_t w = m0;
        if (ab) w = (m0 >> ab) | (run_word(lv, nw, i + aq + 1, dq, db) << (64 - ab));
        g->acc[i] |= w;
    }
}

/* Whether the footprint fits at row offset y: the lowest free column, or
 * -1. Rows are taken in g->order (spread out first), so that most offsets
 * are rejected after a few rows; the words of acc that are all ones drop
 * out of [lo, hi] as rows are added. */
static int32_t test_offset(cm_occupancy *g, const cm_footprint *fp, int32_t y)
{
    const int32_t limit = g->res - fp->w + 1; /* columns 0 .. limit - 1 */
    int32_t lo = 0, hi = (limit - 1) >> 6;
    memset(g->acc, 0, (size_t)(hi + 1) * sizeof *g->acc);
    if ((limit & 63) != 0) g->acc[hi] |= ~0ull << (limit & 63);
    for (int32_t o = 0; o < fp->h; o++) {
        int32_t r = g->order[o];
        for (int32_t s = g->row_first[r]; s < g->row_first[r + 1]; s++) {
            const cm_span *sp = &fp->halo[s];
            or_span(g, y + r, sp->a, sp->b - sp->a + 1, lo, hi);
        }
        while (lo <= hi && g->acc[lo] == ~0ull) lo++;
        while (hi >= lo && g->acc[hi] == ~0ull) hi--;
        if (lo > hi) return -1;
    }
    for (int32_t w = lo; w <= hi; w++)
        if (g->acc[w] != ~0ull) return w * 64 + __builtin_ctzll(~g->acc[w]);
    return -1;
}

/* g->order: the rows 0 .. h - 1 with the bottom and top first, then the
 * middles of ever finer halvings (every row once). */
static void spread_order(cm_occupancy *g, int32_t h)
{
    int32_t n = 0;
    g->order[n++] = 0;
    if (h > 1) g->order[n++] = h - 1;
    int32_t step = 1;
    while (step < h) step <<= 1;
    for (step >>= 1; step >= 1; step >>= 1)
        for (int32_t r = step; r < h - 1; r += 2 * step) g->order[n++] = r;
}

int cm_occupancy_find(cm_occupancy *g, const cm_footprint *fp, int32_t y_to, int32_t *x,
                      int32_t *y)
{
    if (fp->w > g->res || fp->h > g->res || fp->n_halo == 0) return 0;
    for (int32_t r = 0; r <= fp->h; r++) g->span_max[r] = 0;
    for (int32_t r = 0; r <= fp->h; r++) g->row_first[r] = fp->n_halo;
    for (int32_t s = fp->n_halo - 1; s >= 0; s--) {
        int32_t r = fp->halo[s].row, L = fp->halo[s].b - fp->halo[s].a + 1;
        if (L > g->span_max[r]) g->span_max[r] = L;
        g->row_first[r] = s;
    }
    for (int32_t r = fp->h - 1; r >= 0; r--) /* rows without spans start where the next does */
        if (g->row_first[r] > g->row_first[r + 1]) g->row_first[r] = g->row_first[r + 1];
    spread_order(g, fp->h);
    /* A grid row whose longest free run is below the shortest footprint
     * row's longest span fits no footprint row at all: every offset that
     * would lay the footprint over it is skipped at once. (A footprint row
     * without spans makes span_min 0, and nothing is skipped.) */
    int32_t span_min = INT32_MAX;
    for (int32_t r = 0; r < fp->h; r++)
        if (g->span_max[r] < span_min) span_min = g->span_max[r];
    int32_t last = g->res - fp->h;
    if (y_to >= 0 && y_to < last) last = y_to;
    for (int32_t yy = 0; yy <= last;) {
        int32_t bad = -1;
        for (int32_t o = 0; o < fp->h; o++) {
            int32_t r = g->order[o];
            if (g->span_max[r] > g->run[yy + r]) { bad = r; break; }
        }
        if (bad >= 0) {
            yy += g->run[yy + bad] < span_min ? bad + 1 : 1;
            continue;
        }
        int32_t xx = test_offset(g, fp, yy);
        if (xx >= 0) {
            *x = xx;
            *y = yy;
            return 1;
        }
        yy++;
    }
    return 0;
}

void cm_occupancy_place(cm_occupancy *g, const cm_footprint *fp, int32_t x, int32_t y)
{
    int32_t last = -1;
    for (int32_t s = 0; s < fp->n_cover; s++) {
        const cm_span *sp = &fp->cover[s];
        int32_t r = y + sp->row, a = x + sp->a, b = x + sp->b;
        if (r < 0 || r >= g->res) continue;
        if (a < 0) a = 0;
        if (b > g->res - 1) b = g->res - 1;
        if (a > b) continue;
        uint64_t *row = level_row(g, 0, r);
        for (int32_t c = a; c <= b;) {
            int32_t w = c >> 6, lo = c & 63, hi = (b >> 6) == w ? (b & 63) : 63;
            uint64_t m = (~0ull << lo) & (~0ull >> (63 - hi));
            row[w] |= m;
            c = w * 64 + hi + 1;
        }
        if (r != last) {
            if (last >= 0) rebuild_levels(g, last);
            last = r;
        }
    }
    if (last >= 0) rebuild_levels(g, last);
}

int64_t cm_occupancy_covered(const cm_occupancy *g)
{
    int64_t n = 0;
    for (int32_t r = 0; r < g->res; r++) {
        const uint64_t *row = level_row(g, 0, r);
        for (int32_t x = 0; x < g->res; x++) n += (row[x >> 6] >> (x & 63)) & 1;
    }
    return n;
}
