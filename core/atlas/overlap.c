/* overlap.c - exact UV validity of an atlas: orientation predicate,
 * flipped / degenerate / overlapping faces, seam length, area ratios.
 *
 * The atlas promise (0 flipped faces, 0 overlapping pairs) is checked here,
 * so the check itself must not have a tolerance: a pair of faces that
 * overlaps by 1e-30 is an overlap, two faces that share an edge are not,
 * whatever their size or distance from the origin.
 *
 * Orientation (cm_orient2d) in four stages, each exact where it answers
 * (after Shewchuk, "Adaptive Precision Floating-Point Arithmetic and Fast
 * Robust Geometric Predicates", 1997; the stages and bounds below are our
 * own derivation):
 *   A. the determinant of the differences in double, trusted when its
 *      magnitude exceeds 2^-51 s, s = |l| + |r| the two products' sum, and
 *      s >= 2^-960. The rounding error of the seven operations is below
 *      (3 eps + O(eps^2)) s with eps = 2^-53, so 4 eps leaves a margin of
 *      about eps s >= 2^-1013, which also covers the absolute error
 *      (<= 2^-1074 per product) of a product that underflows. Decides almost
 *      every call.
 *   B. when the four coordinate differences are exact (their two-sum tails
 *      are 0: Sterbenz, or coordinates on a common binary grid as in grid
 *      meshes) and in the safe range below, the determinant is two products,
 *      each split exactly into value + error with fma, and the sign of that
 *      four-term expansion.
 *   C. otherwise, when every coordinate is 0 or in [2^-485, 2^509], the six
 *      products of the expanded determinant ax by - ay bx + bx cy - by cx +
 *      cx ay - cy ax, split with fma (exact there: the product's error is a
 *      multiple of ulp(x) ulp(y) >= 2^-1074 and nothing overflows), summed
 *      into a non-overlapping expansion with error-free two-sums; its sign
 *      is the sign of its largest component.
 *   D. otherwise (subnormal or tiny coordinates, or huge ones) the six
 *      products as 106-bit integers times powers of two, summed exactly in
 *      two fixed 4352-bit accumulators (positive and negative terms).
 * Coincident points return 0 before B, so touching corners cost nothing.
 *
 * Overlap of two non-degenerate triangles is decided by separating edges:
 * two convex polygons have disjoint interiors iff some edge of one of them
 * has the other entirely on its closed outer side (the Minkowski difference
 * P - Q is a convex polygon whose edges are parallel to edges of P or Q; 0
 * is outside its interior iff one of its edge half-planes excludes 0
 * strictly or on the line). At most 18 orientations, no case analysis:
 * shared vertices, shared edges, T-junctions, collinear overlapping edges,
 * identical and nested triangles all fall out of the same test.
 *
 * Candidates: a uniform grid over the bounding box of the non-degenerate
 * faces, cell side the mean of their bounding-box sides (the number of cells
 * capped at 2 nf + 16); each face is listed in the cells its bounding box
 * covers. A pair is tested only in the cell whose indices are the larger of
 * the two faces' low cell indices, i.e. the cell of the low corner of the
 * intersection of their boxes (cell_of is monotone, so both faces are listed
 * there): every pair once, without a hash set. Boxes that meet with zero
 * area are skipped (their triangles' interiors cannot meet).
 */
#include "overlap.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- exact orientation ------------------------------------------------- */

/* s + e = a + b exactly (round to nearest, no overflow). */
static inline void two_sum(double a, double b, double *s, double *e)
{
    double x = a + b, bv = x - a, av = x - bv;
    *s = x;
    *e = (a - av) + (b - bv);
}

/* Sign of t[0] + ... + t[n-1] (n <= 16), exactly: grown into a
 * non-overlapping expansion of increasing magnitude, zeros dropped, whose
 * sign is that of its last (largest) component. */
static int expansion_sign(const double *t, int n)
{
    double e[16];
    int m = 0;
    for (int i = 0; i < n; i++) {
        double q = t[i];
        int k = 0;
        for (int j = 0; j < m; j++) {
            double s, err;
            two_sum(q, e[j], &s, &err);
            if (err != 0) e[k++] = err;
            q = s;
        }
        if (q != 0) e[k++] = q;
        m = k;
    }
    return m == 0 ? 0 : (e[m - 1] > 0 ? 1 : -1);
}

/* x * y splits exactly into fma's value and error when both are 0 or in
 * this range (see stage C above). */
static inline int safe_factor(double x)
{
    double ax = fabs(x);
    return x == 0 || (ax >= 0x1p-485 && ax <= 0x1p509);
}

/* Stage D: big integers. A 64-bit limb accumulator wide enough for six
 * products of doubles: a finite double is m 2^e with m < 2^53 and
 * -1126 <= e <= 971 (frexp normalises subnormals), so a product is below
 * 2^106 times 2^(e1+e2), e1 + e2 >= -2252, and below 2^2048. */
#define BIG_LIMBS 68
#define BIG_OFFSET 2252

static void big_add_u64(uint64_t *acc, uint64_t x, int bit)
{
    int limb = bit / 64, off = bit % 64;
    uint64_t lo = x << off, hi = off ? x >> (64 - off) : 0;
    uint64_t old = acc[limb];
    acc[limb] += lo;
    uint64_t carry = (acc[limb] < old) + hi;
    for (int i = limb + 1; carry && i < BIG_LIMBS; i++) {
        old = acc[i];
        acc[i] += carry;
        carry = acc[i] < old;
    }
}

static void big_mantissa(double x, uint64_t *m, int *e)
{
    int ex;
    double f = frexp(fabs(x), &ex); /* |x| = f 2^ex, f in [0.5, 1) */
    *m = (uint64_t)ldexp(f, 53);
    *e = ex - 53;
}

/* acc += |x y| exactly (x, y finite, nonzero). */
static void big_add_product(uint64_t *acc, double x, double y)
{
    uint64_t mx, my;
    int ex, ey;
    big_mantissa(x, &mx, &ex);
    big_mantissa(y, &my, &ey);
    /* 53 x 53 bits from 32-bit halves; each partial product fits 64 bits. */
    uint64_t xh = mx >> 32, xl = mx & 0xffffffffu, yh = my >> 32, yl = my & 0xffffffffu;
    int bit = ex + ey + BIG_OFFSET;
    big_add_u64(acc, xl * yl, bit);
    big_add_u64(acc, xh * yl, bit + 32);
    big_add_u64(acc, xl * yh, bit + 32);
    big_add_u64(acc, xh * yh, bit + 64);
}

static int orient_big(const double *a, const double *b, const double *c)
{
    /* det = ax by - ay bx + bx cy - by cx + cx ay - cy ax */
    const double f[6][2] = {{a[0], b[1]}, {a[1], b[0]}, {b[0], c[1]},
                            {b[1], c[0]}, {c[0], a[1]}, {c[1], a[0]}};
    uint64_t pos[BIG_LIMBS], neg[BIG_LIMBS];
    memset(pos, 0, sizeof pos);
    memset(neg, 0, sizeof neg);
    for (int i = 0; i < 6; i++) {
        double x = f[i][0], y = f[i][1];
        if (x == 0 || y == 0) continue;
        int positive = ((x > 0) == (y > 0)) == (i % 2 == 0);
        big_add_product(positive ? pos : neg, x, y);
    }
    for (int i = BIG_LIMBS - 1; i >= 0; i--)
        if (pos[i] != neg[i]) return pos[i] > neg[i] ? 1 : -1;
    return 0;
}

static int orient_slow(const double *a, const double *b, const double *c)
{
    if (!isfinite(a[0]) || !isfinite(a[1]) || !isfinite(b[0]) || !isfinite(b[1]) ||
        !isfinite(c[0]) || !isfinite(c[1]))
        return 0;
    if ((a[0] == b[0] && a[1] == b[1]) || (b[0] == c[0] && b[1] == c[1]) ||
        (a[0] == c[0] && a[1] == c[1]))
        return 0;

    /* B: exact differences. */
    double d[4], tail[4];
    two_sum(a[0], -c[0], &d[0], &tail[0]);
    two_sum(b[1], -c[1], &d[1], &tail[1]);
    two_sum(a[1], -c[1], &d[2], &tail[2]);
    two_sum(b[0], -c[0], &d[3], &tail[3]);
    if (tail[0] == 0 && tail[1] == 0 && tail[2] == 0 && tail[3] == 0 && safe_factor(d[0]) &&
        safe_factor(d[1]) && safe_factor(d[2]) && safe_factor(d[3])) {
        double t[4];
        t[0] = d[0] * d[1];
        t[1] = fma(d[0], d[1], -t[0]);
        t[2] = -(d[2] * d[3]);
        t[3] = -fma(d[2], d[3], -(d[2] * d[3]));
        return expansion_sign(t, 4);
    }

    /* C: six products of coordinates. */
    if (safe_factor(a[0]) && safe_factor(a[1]) && safe_factor(b[0]) && safe_factor(b[1]) &&
        safe_factor(c[0]) && safe_factor(c[1])) {
        /* Negative terms take a negated first factor, so every pair
         * (value, error) is formed the same way. */
        const double f[6][2] = {{a[0], b[1]}, {-a[1], b[0]}, {b[0], c[1]},
                                {-b[1], c[0]}, {c[0], a[1]}, {-c[1], a[0]}};
        double t[12];
        for (int i = 0; i < 6; i++) {
            double p = f[i][0] * f[i][1];
            t[2 * i] = fma(f[i][0], f[i][1], -p);
            t[2 * i + 1] = p;
        }
        return expansion_sign(t, 12);
    }

    /* D: out of the fma range. */
    return orient_big(a, b, c);
}

/* Stage A, inline for the pair tests. */
static inline int orient(const double *a, const double *b, const double *c)
{
    double acx = a[0] - c[0], bcx = b[0] - c[0];
    double acy = a[1] - c[1], bcy = b[1] - c[1];
    double l = acx * bcy, r = acy * bcx;
    double det = l - r, s = fabs(l) + fabs(r);
    if (s >= 0x1p-960) { /* false for NaN; +inf fails both tests below */
        double bound = 0x1p-51 * s;
        if (det > bound) return 1;
        if (-det > bound) return -1;
    }
    return orient_slow(a, b, c);
}

int cm_orient2d(const double *a, const double *b, const double *c)
{
    return orient(a, b, c);
}

/* ---- triangle pairs ------------------------------------------------------ */

/* Some edge of P (orientation sp != 0) has all of Q on its closed outer
 * side. Corners of Q that are corners of P by index (same pointer) lie on
 * the edge's line or beyond it, so they are skipped without a predicate. */
static int separated(const double *const P[3], int sp, const double *const Q[3])
{
    for (int e = 0; e < 3; e++) {
        const double *p = P[e], *q = P[e == 2 ? 0 : e + 1];
        int k;
        for (k = 0; k < 3; k++) {
            if (Q[k] == p || Q[k] == q) continue;
            if (sp * orient(p, q, Q[k]) > 0) break;
        }
        if (k == 3) return 1;
    }
    return 0;
}

static int overlap_signed(const double *const P[3], int sp, const double *const Q[3], int sq)
{
    return !separated(P, sp, Q) && !separated(Q, sq, P);
}

int cm_uv_triangles_overlap(const double *a0, const double *a1, const double *a2,
                            const double *b0, const double *b1, const double *b2)
{
    const double *const P[3] = {a0, a1, a2}, *const Q[3] = {b0, b1, b2};
    int sp = orient(a0, a1, a2), sq = orient(b0, b1, b2);
    if (sp == 0 || sq == 0) return 0;
    return overlap_signed(P, sp, Q, sq);
}

/* ---- the count ----------------------------------------------------------- */

typedef struct face_box {
    double x0, y0, x1, y1; /* UV bounding box */
    int32_t cx0, cy0;      /* grid cell of (x0, y0) */
    int32_t face;          /* index into tri */
    int32_t sign;          /* orientation, +1 or -1 */
} face_box;

static inline double min3(double a, double b, double c)
{
    double m = a < b ? a : b;
    return m < c ? m : c;
}

static inline double max3(double a, double b, double c)
{
    double m = a > b ? a : b;
    return m > c ? m : c;
}

static void face_bounds(const double *uv, const int32_t *t, face_box *b)
{
    const double *p = uv + 2 * t[0], *q = uv + 2 * t[1], *r = uv + 2 * t[2];
    b->x0 = min3(p[0], q[0], r[0]);
    b->x1 = max3(p[0], q[0], r[0]);
    b->y0 = min3(p[1], q[1], r[1]);
    b->y1 = max3(p[1], q[1], r[1]);
}

/* Grid cell coordinate of x: floor((x - origin) / side), clamped to n - 1.
 * Halved operands keep x - origin finite for any finite doubles; the
 * result is monotone in x, which the once-per-pair rule relies on. */
static inline int32_t cell_of(double x, double origin_half, double side_half, int32_t n)
{
    double t = (0.5 * x - origin_half) / side_half;
    return t >= (double)n ? n - 1 : (int32_t)t;
}

static void report_reset(cm_overlap_report *out)
{
    out->flipped = out->degenerate = out->overlapping_pairs = 0;
    out->first_flipped = -1;
    out->first_pair[0] = out->first_pair[1] = -1;
}

/* The candidate grid over the live (non-degenerate) faces. The faces' boxes
 * are stored sorted by their low cell (row-major), so that the boxes a cell
 * lists lie close together in memory whatever the input's face order. */
typedef struct grid {
    double ox_half, oy_half, side_half; /* origin and cell side, halved */
    int32_t gx, gy;
    face_box *box;  /* [live], sorted by (cy0, cx0) */
    size_t *start;  /* [gx gy + 1]: cell c lists items[start[c] .. start[c + 1]) */
    int32_t *items; /* positions in box, ascending within a cell */
} grid;

/* Origin and cell side: side the mean box side of the live faces, enlarged
 * until the grid has at most 2 live + 16 cells (and 2^30): a few huge faces
 * or a sparse atlas would otherwise ask for far more cells than there are
 * faces. ext_half is the sum of the live faces' larger half box sides. */
static void grid_size(double x0, double y0, double x1, double y1, double ext_half, int64_t live,
                      grid *g)
{
    double wh = 0.5 * x1 - 0.5 * x0, hh = 0.5 * y1 - 0.5 * y0;
    double side = ext_half / (double)live;
    if (!(side > 0)) side = wh > hh ? wh : hh;
    if (!(side > 0)) side = 1;
    double cap = fmin(2.0 * (double)live + 16, 0x1p30); /* gx, gy fit int32_t */
    double gxd = fmax(1, ceil(wh / side)), gyd = fmax(1, ceil(hh / side));
    if (gxd * gyd > cap) side *= sqrt(gxd * gyd / cap);
    for (;;) {
        gxd = fmax(1, ceil(wh / side));
        gyd = fmax(1, ceil(hh / side));
        if (gxd * gyd <= cap) break;
        side *= 1.0625;
    }
    g->ox_half = 0.5 * x0;
    g->oy_half = 0.5 * y0;
    g->side_half = side;
    g->gx = (int32_t)gxd;
    g->gy = (int32_t)gyd;
}

/* Fills g->box (sorted by low cell), g->start and g->items. */
static cm_status grid_fill(const double *uv, const int32_t *tri, const int8_t *sign, int32_t nf,
                           int64_t live, grid *g, cm_error *err)
{
    size_t ncell = (size_t)g->gx * (size_t)g->gy;
    g->start = calloc(ncell + 1, sizeof *g->start);
    g->box = malloc((size_t)live * sizeof *g->box);
    int32_t *key = malloc((size_t)nf * sizeof *key);
    if (!g->start || !g->box || !key) {
        free(key);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "overlap grid: no memory for %zu cells, %lld faces",
                       ncell, (long long)live);
    }
    /* Counting sort of the live faces by low cell; start[] doubles as the
     * cursor and is rebuilt for the lists below. */
    for (int32_t f = 0; f < nf; f++) {
        if (!sign[f]) continue;
        face_box b;
        face_bounds(uv, tri + 3 * f, &b);
        int32_t cx = cell_of(b.x0, g->ox_half, g->side_half, g->gx);
        int32_t cy = cell_of(b.y0, g->oy_half, g->side_half, g->gy);
        key[f] = (int32_t)((size_t)cy * g->gx + cx);
        g->start[key[f] + 1]++;
    }
    for (size_t c = 0; c < ncell; c++) g->start[c + 1] += g->start[c];
    for (int32_t f = 0; f < nf; f++) {
        if (!sign[f]) continue;
        face_box *b = &g->box[g->start[key[f]]++];
        face_bounds(uv, tri + 3 * f, b);
        b->cx0 = (int32_t)((size_t)key[f] % g->gx);
        b->cy0 = (int32_t)((size_t)key[f] / g->gx);
        b->face = f;
        b->sign = sign[f];
    }
    free(key);

    memset(g->start, 0, (ncell + 1) * sizeof *g->start);
    size_t total = 0;
    for (int64_t i = 0; i < live; i++) {
        const face_box *b = &g->box[i];
        int32_t cx1 = cell_of(b->x1, g->ox_half, g->side_half, g->gx);
        int32_t cy1 = cell_of(b->y1, g->oy_half, g->side_half, g->gy);
        for (int32_t cy = b->cy0; cy <= cy1; cy++)
            for (int32_t cx = b->cx0; cx <= cx1; cx++) g->start[(size_t)cy * g->gx + cx + 1]++;
        total += (size_t)(cx1 - b->cx0 + 1) * (size_t)(cy1 - b->cy0 + 1);
    }
    for (size_t c = 0; c < ncell; c++) g->start[c + 1] += g->start[c];
    size_t *fill = malloc(ncell * sizeof *fill);
    g->items = total < SIZE_MAX / sizeof(int32_t) ? malloc((total ? total : 1) * sizeof(int32_t)) : NULL;
    if (!g->items || !fill) {
        free(fill);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1,
                       "overlap grid: no memory for %zu face-cell entries", total);
    }
    memcpy(fill, g->start, ncell * sizeof *fill);
    for (int64_t i = 0; i < live; i++) {
        const face_box *b = &g->box[i];
        int32_t cx1 = cell_of(b->x1, g->ox_half, g->side_half, g->gx);
        int32_t cy1 = cell_of(b->y1, g->oy_half, g->side_half, g->gy);
        for (int32_t cy = b->cy0; cy <= cy1; cy++)
            for (int32_t cx = b->cx0; cx <= cx1; cx++)
                g->items[fill[(size_t)cy * g->gx + cx]++] = (int32_t)i;
    }
    free(fill);
    return CM_OK;
}

/* Tests every candidate pair once; fills the pair fields of out. */
static void grid_pairs(const grid *g, const double *uv, const int32_t *tri, uint8_t *flag,
                       cm_overlap_report *out)
{
    for (int32_t cy = 0; cy < g->gy; cy++)
        for (int32_t cx = 0; cx < g->gx; cx++) {
            size_t c = (size_t)cy * g->gx + cx;
            for (size_t i = g->start[c]; i < g->start[c + 1]; i++) {
                const face_box *a = &g->box[g->items[i]];
                const int32_t *ta = tri + 3 * (size_t)a->face;
                const double *const P[3] = {uv + 2 * ta[0], uv + 2 * ta[1], uv + 2 * ta[2]};
                for (size_t j = i + 1; j < g->start[c + 1]; j++) {
                    const face_box *b = &g->box[g->items[j]];
                    if ((a->cx0 > b->cx0 ? a->cx0 : b->cx0) != cx ||
                        (a->cy0 > b->cy0 ? a->cy0 : b->cy0) != cy)
                        continue; /* tested in another cell */
                    if (!(a->x0 < b->x1 && b->x0 < a->x1 && a->y0 < b->y1 && b->y0 < a->y1))
                        continue;
                    const int32_t *tb = tri + 3 * (size_t)b->face;
                    const double *const Q[3] = {uv + 2 * tb[0], uv + 2 * tb[1], uv + 2 * tb[2]};
                    if (!overlap_signed(P, a->sign, Q, b->sign)) continue;
                    int32_t f0 = a->face < b->face ? a->face : b->face;
                    int32_t f1 = a->face < b->face ? b->face : a->face;
                    if (out->overlapping_pairs++ == 0 || f0 < out->first_pair[0] ||
                        (f0 == out->first_pair[0] && f1 < out->first_pair[1])) {
                        out->first_pair[0] = f0;
                        out->first_pair[1] = f1;
                    }
                    if (flag) flag[f0] = flag[f1] = 1;
                }
            }
        }
}

cm_status cm_uv_overlap_count(const double *uv, int32_t nv, const int32_t *tri, int32_t nf,
                              uint8_t *face_in_overlap, cm_overlap_report *out, cm_error *err)
{
    if (!out) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "overlap count: out is NULL");
    report_reset(out);
    if (nf < 0 || nv < 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "overlap count: negative count (nv %d, nf %d)",
                       (int)nv, (int)nf);
    if (nf > 0 && (!uv || !tri))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "overlap count: %s is NULL with %d faces",
                       !uv ? "uv" : "tri", (int)nf);
    if (face_in_overlap && nf > 0) memset(face_in_overlap, 0, (size_t)nf);
    for (int32_t f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            int32_t v = tri[3 * f + k];
            if (v < 0 || v >= nv)
                return cm_fail(err, CM_ERR_INDEX_RANGE, 0, f,
                               "UV face %d refers to UV vertex %d, outside 0..%d", (int)f, (int)v,
                               (int)nv - 1);
            if (!isfinite(uv[2 * v]) || !isfinite(uv[2 * v + 1]))
                return cm_fail(err, CM_ERR_NONFINITE, 0, v,
                               "UV vertex %d (corner %d of face %d) is not finite (%g, %g)", (int)v,
                               k, (int)f, uv[2 * v], uv[2 * v + 1]);
        }
    if (nf == 0) return CM_OK;

    int8_t *sign = malloc((size_t)nf);
    if (!sign) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "overlap count: no memory for %d faces", (int)nf);
    int64_t live = 0;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY, ext_half = 0;
    for (int32_t f = 0; f < nf; f++) {
        const int32_t *t = tri + 3 * f;
        int s = orient(uv + 2 * t[0], uv + 2 * t[1], uv + 2 * t[2]);
        sign[f] = (int8_t)s;
        if (s == 0) {
            out->degenerate++;
            continue;
        }
        if (s < 0 && out->flipped++ == 0) out->first_flipped = f;
        live++;
        face_box b;
        face_bounds(uv, t, &b);
        x0 = b.x0 < x0 ? b.x0 : x0;
        y0 = b.y0 < y0 ? b.y0 : y0;
        x1 = b.x1 > x1 ? b.x1 : x1;
        y1 = b.y1 > y1 ? b.y1 : y1;
        double w = 0.5 * b.x1 - 0.5 * b.x0, h = 0.5 * b.y1 - 0.5 * b.y0;
        ext_half += w > h ? w : h;
    }
    cm_status st = CM_OK;
    if (live >= 2) {
        grid g = {0};
        grid_size(x0, y0, x1, y1, ext_half, live, &g);
        st = grid_fill(uv, tri, sign, nf, live, &g, err);
        if (st == CM_OK) grid_pairs(&g, uv, tri, face_in_overlap, out);
        free(g.box);
        free(g.start);
        free(g.items);
    }
    free(sign);
    if (st != CM_OK) {
        report_reset(out);
        if (face_in_overlap) memset(face_in_overlap, 0, (size_t)nf);
    }
    return st;
}

/* ---- seams --------------------------------------------------------------- */

/* One face's view of an input edge {u < v}: the UV indices it gives u and v. */
typedef struct edge_side {
    int32_t v, uv_u, uv_v;
} edge_side;

static int edge_side_cmp(const void *pa, const void *pb)
{
    const edge_side *a = pa, *b = pb;
    return (a->v > b->v) - (a->v < b->v);
}

/* Index and finiteness checks of tri[3 nf] against pos[3 nv] (or 2 nv). */
static cm_status check_faces(const double *pos, int dim, int32_t nv, const int32_t *tri, int32_t nf,
                             const char *what, cm_error *err)
{
    for (int32_t f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            int32_t v = tri[3 * f + k];
            if (v < 0 || v >= nv)
                return cm_fail(err, CM_ERR_INDEX_RANGE, 0, f, "%s face %d refers to vertex %d, outside 0..%d",
                               what, (int)f, (int)v, (int)nv - 1);
            for (int d = 0; d < dim; d++)
                if (!isfinite(pos[(size_t)dim * v + d]))
                    return cm_fail(err, CM_ERR_NONFINITE, 0, v,
                                   "%s vertex %d (corner %d of face %d) has a non-finite coordinate",
                                   what, (int)v, k, (int)f);
        }
    return CM_OK;
}

static double area3(const double *pos, const int32_t *t)
{
    const double *p = pos + 3 * (size_t)t[0], *q = pos + 3 * (size_t)t[1], *r = pos + 3 * (size_t)t[2];
    const double u[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]};
    const double w[3] = {r[0] - p[0], r[1] - p[1], r[2] - p[2]};
    double c0 = u[1] * w[2] - u[2] * w[1], c1 = u[2] * w[0] - u[0] * w[2], c2 = u[0] * w[1] - u[1] * w[0];
    return 0.5 * sqrt(c0 * c0 + c1 * c1 + c2 * c2);
}

cm_status cm_seam_ratio(const double *pos, int32_t nv, const int32_t *tri,
                        const int32_t *uv_tri, int32_t nf, cm_seam_report *out, cm_error *err)
{
    if (!out) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "seam ratio: out is NULL");
    memset(out, 0, sizeof *out);
    if (nf < 0 || nv < 0 || (nf > 0 && (!pos || !tri || !uv_tri)))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "seam ratio: negative count or NULL array (nv %d, nf %d)", (int)nv, (int)nf);
    cm_status st = check_faces(pos, 3, nv, tri, nf, "input", err);
    if (st != CM_OK) return st;
    if (nf == 0) return CM_OK;

    /* Bucket each face's edges by their smaller vertex (counting sort), then
     * sort each bucket by the larger one: O(nf) for bounded valence. */
    size_t *start = calloc((size_t)nv + 1, sizeof *start);
    edge_side *side = malloc(3 * (size_t)nf * sizeof *side);
    if (!start || !side) {
        free(start);
        free(side);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "seam ratio: no memory for %d faces", (int)nf);
    }
    for (int32_t f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            int32_t a = tri[3 * f + k], b = tri[3 * f + (k + 1) % 3];
            if (a != b) start[(a < b ? a : b) + 1]++;
        }
    for (int32_t v = 0; v < nv; v++) start[v + 1] += start[v];
    double area = 0;
    for (int32_t f = 0; f < nf; f++) {
        area += area3(pos, tri + 3 * f);
        for (int k = 0; k < 3; k++) {
            int k1 = (k + 1) % 3;
            int32_t a = tri[3 * f + k], b = tri[3 * f + k1];
            if (a == b) continue;
            edge_side e;
            if (a < b) { e.v = b; e.uv_u = uv_tri[3 * f + k]; e.uv_v = uv_tri[3 * f + k1]; }
            else { e.v = a; e.uv_u = uv_tri[3 * f + k1]; e.uv_v = uv_tri[3 * f + k]; }
            /* start[u] is advanced as a cursor and restored below. */
            side[start[a < b ? a : b]++] = e;
        }
    }
    for (int32_t v = nv; v > 0; v--) start[v] = start[v - 1];
    start[0] = 0;

    double length = 0;
    int64_t seams = 0;
    for (int32_t u = 0; u < nv; u++) {
        edge_side *s = side + start[u];
        size_t n = start[u + 1] - start[u];
        if (n > 1) qsort(s, n, sizeof *s, edge_side_cmp);
        for (size_t i = 0; i < n;) {
            size_t j = i + 1;
            int disagree = 0;
            for (; j < n && s[j].v == s[i].v; j++)
                disagree |= s[j].uv_u != s[i].uv_u || s[j].uv_v != s[i].uv_v;
            if (disagree) {
                const double *p = pos + 3 * (size_t)u, *q = pos + 3 * (size_t)s[i].v;
                double dx = q[0] - p[0], dy = q[1] - p[1], dz = q[2] - p[2];
                length += sqrt(dx * dx + dy * dy + dz * dz);
                seams++;
            }
            i = j;
        }
    }
    free(start);
    free(side);
    out->length = length;
    out->area3d = area;
    out->seam_edges = seams;
    out->ratio = length == 0 ? 0 : (area > 0 ? length / sqrt(area) : INFINITY);
    return CM_OK;
}

/* ---- area ratios --------------------------------------------------------- */

typedef struct ratio_item {
    double r, w; /* log2 area ratio, 3D area */
} ratio_item;

static int ratio_item_cmp(const void *pa, const void *pb)
{
    const ratio_item *a = pa, *b = pb;
    return (a->r > b->r) - (a->r < b->r);
}

cm_status cm_area_ratio_percentiles(const double *pos, int32_t nv, const int32_t *tri,
                                    const double *uv, int32_t nuv, const int32_t *uv_tri,
                                    int32_t nf, const double *levels, int32_t nlevels,
                                    double *values, cm_error *err)
{
    if (values)
        for (int32_t i = 0; i < nlevels; i++) values[i] = NAN;
    if (nf < 0 || nv < 0 || nuv < 0 || nlevels < 0 || (nlevels > 0 && (!levels || !values)) ||
        (nf > 0 && (!pos || !tri || !uv || !uv_tri)))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "area ratio percentiles: negative count or NULL array (nv %d, nuv %d, nf %d, "
                       "%d levels)", (int)nv, (int)nuv, (int)nf, (int)nlevels);
    for (int32_t i = 0; i < nlevels; i++)
        if (!(levels[i] >= 0 && levels[i] <= 100))
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, i,
                           "area ratio percentiles: level %d is %g, not in [0, 100]", (int)i, levels[i]);
    cm_status st = check_faces(pos, 3, nv, tri, nf, "input", err);
    if (st == CM_OK) st = check_faces(uv, 2, nuv, uv_tri, nf, "UV", err);
    if (st != CM_OK) return st;

    ratio_item *it = malloc(((size_t)nf + 1) * sizeof *it);
    double *cum = malloc(((size_t)nf + 1) * sizeof *cum);
    if (!it || !cum) {
        free(it);
        free(cum);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "area ratio percentiles: no memory for %d faces",
                       (int)nf);
    }
    /* it[].r holds the UV area until the totals are known. */
    size_t n = 0;
    double tot3 = 0, totuv = 0;
    for (int32_t f = 0; f < nf; f++) {
        double a3 = area3(pos, tri + 3 * f);
        if (!(a3 > 0)) continue;
        const int32_t *t = uv_tri + 3 * f;
        const double *p = uv + 2 * (size_t)t[0], *q = uv + 2 * (size_t)t[1], *r = uv + 2 * (size_t)t[2];
        double auv = 0;
        if (orient(p, q, r) != 0) {
            double ux = q[0] - p[0], uy = q[1] - p[1], vx = r[0] - p[0], vy = r[1] - p[1];
            auv = 0.5 * fabs(ux * vy - uy * vx);
            /* Orientation is exact, the area rounded: a face the predicate
             * calls non-degenerate is never measured as collapsed. */
            if (!(auv > 0)) auv = 0x1p-1074;
        }
        it[n].r = auv;
        it[n].w = a3;
        tot3 += a3;
        totuv += auv;
        n++;
    }
    if (n == 0) {
        free(it);
        free(cum);
        return cm_fail(err, CM_ERR_EMPTY, 0, -1,
                       "area ratio percentiles: none of the %d faces has a positive 3D area", (int)nf);
    }
    /* Logs of each factor separately: the quotients could underflow. */
    double lt3 = log2(tot3), ltuv = totuv > 0 ? log2(totuv) : 0;
    for (size_t i = 0; i < n; i++) {
        double r = it[i].r > 0 ? log2(it[i].r) - ltuv - log2(it[i].w) + lt3 : -INFINITY;
        it[i].r = r < CM_AREA_RATIO_FLOOR ? CM_AREA_RATIO_FLOOR : r;
    }
    qsort(it, n, sizeof *it, ratio_item_cmp);
    double acc = 0;
    for (size_t i = 0; i < n; i++) cum[i] = acc += it[i].w;
    for (int32_t l = 0; l < nlevels; l++) {
        double target = levels[l] / 100.0 * acc;
        size_t lo = 0, hi = n - 1; /* first i with cum[i] >= target */
        while (lo < hi) {
            size_t mid = lo + (hi - lo) / 2;
            if (cum[mid] >= target) hi = mid;
            else lo = mid + 1;
        }
        values[l] = it[lo].r;
    }
    free(it);
    free(cum);
    return CM_OK;
}
