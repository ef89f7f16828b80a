/* test_footprint.c - tests of core/atlas/footprint.c against a brute force:
 * random triangles and polygons (as their outline segments) at random
 * offsets and scales; every cell a sample point of the region (dense
 * samples in each triangle, and the vertices) falls in is a cover cell, no
 * cover cell lies farther than one cell from the region's box, and the
 * halo is exactly the cover grown by k cells in x and y (checked cell by
 * cell against the spans); spans are sorted and disjoint. A lone point and
 * a zero-length segment give one cell and a (2k+1)^2 halo. */
#include "footprint.h"
#include "testlib.h"
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static uint64_t rng = 0x2545F4914F6CDD1Dull;
static double rnd(void)
{
    rng ^= rng >> 12; rng ^= rng << 25; rng ^= rng >> 27;
    return (double)((rng * 2685821657736338717ull) >> 11) * 0x1.0p-53;
}

/* Whether box cell (x, y) is in the spans. */
static int in_spans(const cm_span *s, int32_t n, int32_t x, int32_t y)
{
    for (int32_t i = 0; i < n; i++)
        if (s[i].row == y && s[i].a <= x && x <= s[i].b) return 1;
    return 0;
}

static void check_spans_sorted(const cm_span *s, int32_t n, int32_t w, int32_t h)
{
    int32_t bad = 0;
    for (int32_t i = 0; i < n; i++) {
        if (s[i].a > s[i].b || s[i].a < 0 || s[i].b >= w || s[i].row < 0 || s[i].row >= h) bad++;
        if (i > 0 && (s[i].row < s[i - 1].row ||
                      (s[i].row == s[i - 1].row && s[i].a <= s[i - 1].b + 1)))
            bad++;
    }
    CHECK_EQ_INT(bad, 0);
}

/* A random polygon: n points on a star round (cx, cy), as segments. */
static void one_polygon(cm_footprint *fp, int32_t k)
{
    int32_t n = 3 + (int32_t)(rnd() * 10);
    double cx = 200 * rnd() - 100, cy = 200 * rnd() - 100, size = 0.3 + 20 * rnd();
    double P[2 * 13], seg[4 * 13];
    for (int32_t i = 0; i < n; i++) {
        double a = 2 * M_PI * (i + 0.8 * rnd()) / n, r = size * (0.3 + 0.7 * rnd());
        P[2 * i] = cx + r * cos(a);
        P[2 * i + 1] = cy + r * sin(a);
    }
    for (int32_t i = 0; i < n; i++) {
        int32_t j = (i + 1) % n;
        seg[4 * i] = P[2 * i]; seg[4 * i + 1] = P[2 * i + 1];
        seg[4 * i + 2] = P[2 * j]; seg[4 * i + 3] = P[2 * j + 1];
    }
    cm_error err;
    CHECK_EQ_INT(cm_footprint_build(fp, seg, n, NULL, 0, k, &err), CM_OK);
    check_spans_sorted(fp->cover, fp->n_cover, fp->w, fp->h);
    check_spans_sorted(fp->halo, fp->n_halo, fp->w, fp->h);
    /* samples of the fan triangles from the centre of the star */
    int32_t missed = 0;
    for (int32_t i = 0; i < n; i++) {
        int32_t j = (i + 1) % n;
        for (int s = 0; s < 400; s++) {
            double u = rnd(), v = rnd();
            if (u + v > 1) { u = 1 - u; v = 1 - v; }
            double x = cx + u * (P[2 * i] - cx) + v * (P[2 * j] - cx);
            double y = cy + u * (P[2 * i + 1] - cy) + v * (P[2 * j + 1] - cy);
            int32_t X = (int32_t)floor(x) - fp->ox, Y = (int32_t)floor(y) - fp->oy;
            if (!in_spans(fp->cover, fp->n_cover, X, Y)) missed++;
        }
        int32_t X = (int32_t)floor(P[2 * i]) - fp->ox, Y = (int32_t)floor(P[2 * i + 1]) - fp->oy;
        if (!in_spans(fp->cover, fp->n_cover, X, Y)) missed++;
    }
    CHECK_EQ_INT(missed, 0);
    /* halo = cover grown by k (Chebyshev), cell by cell */
    int32_t wrong = 0;
    for (int32_t y = 0; y < fp->h; y++)
        for (int32_t x = 0; x < fp->w; x++) {
            int near = 0;
            for (int32_t dy = -k; dy <= k && !near; dy++)
                for (int32_t dx = -k; dx <= k && !near; dx++)
                    near = in_spans(fp->cover, fp->n_cover, x + dx, y + dy);
            if (near != in_spans(fp->halo, fp->n_halo, x, y)) wrong++;
        }
    CHECK_EQ_INT(wrong, 0);
    /* the cover is no larger than the polygon's box grown by a cell */
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (int32_t i = 0; i < n; i++) {
        x0 = fmin(x0, P[2 * i]); x1 = fmax(x1, P[2 * i]);
        y0 = fmin(y0, P[2 * i + 1]); y1 = fmax(y1, P[2 * i + 1]);
    }
    int32_t far = 0;
    for (int32_t i = 0; i < fp->n_cover; i++) {
        double cy0 = fp->cover[i].row + fp->oy;
        double ca = fp->cover[i].a + fp->ox, cb = fp->cover[i].b + fp->ox;
        if (cy0 < floor(y0) - 1 || cy0 > floor(y1) + 1 || ca < floor(x0) - 1 || cb > floor(x1) + 1)
            far++;
    }
    CHECK_EQ_INT(far, 0);
    /* the cover's area is close to the polygon's: at most its area plus a
     * band of two cells along the boundary */
    double area = 0, perim = 0;
    for (int32_t i = 0; i < n; i++) {
        int32_t j = (i + 1) % n;
        area += 0.5 * (P[2 * i] * P[2 * j + 1] - P[2 * j] * P[2 * i + 1]);
        perim += hypot(P[2 * j] - P[2 * i], P[2 * j + 1] - P[2 * i + 1]);
    }
    CHECK(fp->cover_cells <= fabs(area) + 2 * perim + 4 * n + 4);
}

int main(void)
{
    cm_footprint fp;
    memset(&fp, 0, sizeof fp);
    for (int t = 0; t < 60; t++) one_polygon(&fp, t % 4);

    const double pt[2] = {5.5, -3.25}, zero[4] = {2.5, 2.5, 2.5, 2.5};
    CHECK_EQ_INT(cm_footprint_build(&fp, NULL, 0, pt, 1, 2, NULL), CM_OK);
    CHECK_EQ_INT(fp.cover_cells, 1);
    CHECK_EQ_INT(fp.w, 5);
    CHECK_EQ_INT(fp.h, 5);
    CHECK_EQ_INT(fp.n_halo, 5);
    CHECK(in_spans(fp.cover, fp.n_cover, 5 - fp.ox, -4 - fp.oy));
    CHECK_EQ_INT(cm_footprint_build(&fp, zero, 1, NULL, 0, 0, NULL), CM_OK);
    CHECK_EQ_INT(fp.cover_cells, 1);
    cm_error err;
    CHECK_EQ_INT(cm_footprint_build(&fp, NULL, 0, NULL, 0, 1, &err), CM_ERR_EMPTY);
    const double huge[4] = {0, 0, 3e9, 1};
    CHECK_EQ_INT(cm_footprint_build(&fp, huge, 1, NULL, 0, 1, &err), CM_ERR_BAD_OPTION);
    cm_footprint_release(&fp);
    cm_footprint_release(&fp); /* a released footprint is zeroed */
    return cm_test_finish("footprint");
}
