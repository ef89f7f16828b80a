/* test_occupancy.c - tests of core/atlas/occupancy.c against a brute force
 * on small grids (res 37, 64, 100, 130: inside one word, at a word's end,
 * across words): random footprints placed one after another where
 * cm_occupancy_find puts them; each found position is checked cell by cell
 * (no halo cell on a covered cell or outside the grid) and is the lowest
 * row, then lowest column, where that holds (every earlier position is
 * shown blocked by brute force); when find says there is no room, brute
 * force agrees; y_to limits the rows; the covered count equals the cover
 * cells placed. */
#include "occupancy.h"
#include "testlib.h"
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static uint64_t rng = 0x9E3779B97F4A7C15ull;
static double rnd(void)
{
    rng ^= rng >> 12; rng ^= rng << 25; rng ^= rng >> 27;
    return (double)((rng * 2685821657736338717ull) >> 11) * 0x1.0p-53;
}

/* Brute force: does fp fit at (x, y) on the grid occ (res x res bytes)? */
static int fits(const unsigned char *occ, int32_t res, const cm_footprint *fp, int32_t x,
                int32_t y)
{
    for (int32_t i = 0; i < fp->n_halo; i++)
        for (int32_t c = fp->halo[i].a; c <= fp->halo[i].b; c++) {
            int32_t X = x + c, Y = y + fp->halo[i].row;
            if (X < 0 || Y < 0 || X >= res || Y >= res || occ[(size_t)Y * res + X]) return 0;
        }
    return 1;
}

static void random_footprint(cm_footprint *fp, int32_t res)
{
    int32_t n = 3 + (int32_t)(rnd() * 6);
    double cx = 50 * rnd(), cy = 50 * rnd(), size = 0.5 + res * 0.15 * rnd(), P[18], seg[36];
    for (int32_t i = 0; i < n; i++) {
        double a = 2 * M_PI * (i + 0.7 * rnd()) / n, r = size * (0.2 + 0.8 * rnd());
        P[2 * i] = cx + r * cos(a);
        P[2 * i + 1] = cy + r * sin(a);
    }
    for (int32_t i = 0; i < n; i++) {
        int32_t j = (i + 1) % n;
        seg[4 * i] = P[2 * i]; seg[4 * i + 1] = P[2 * i + 1];
        seg[4 * i + 2] = P[2 * j]; seg[4 * i + 3] = P[2 * j + 1];
    }
    CHECK_EQ_INT(cm_footprint_build(fp, seg, n, NULL, 0, (int32_t)(rnd() * 3), NULL), CM_OK);
}

static void run(int32_t res)
{
    cm_occupancy *g;
    CHECK_EQ_INT(cm_occupancy_create(res, &g, NULL), CM_OK);
    unsigned char *occ = calloc((size_t)res * res, 1);
    cm_footprint fp;
    memset(&fp, 0, sizeof fp);
    int64_t cells = 0;
    int32_t placed = 0, refused = 0, not_lowest = 0, bad_fit = 0, wrong_refusal = 0;
    for (int t = 0; t < 120; t++) {
        random_footprint(&fp, res);
        int32_t x, y;
        int32_t y_to = rnd() < 0.2 ? (int32_t)(rnd() * res) : -1;
        if (cm_occupancy_find(g, &fp, y_to, &x, &y)) {
            if (!fits(occ, res, &fp, x, y) || (y_to >= 0 && y > y_to)) bad_fit++;
            for (int32_t yy = 0; yy <= y; yy++)
                for (int32_t xx = 0; xx < (yy == y ? x : res); xx++)
                    if (fits(occ, res, &fp, xx, yy)) not_lowest++;
            cm_occupancy_place(g, &fp, x, y);
            for (int32_t i = 0; i < fp.n_cover; i++)
                for (int32_t c = fp.cover[i].a; c <= fp.cover[i].b; c++) {
                    unsigned char *o = &occ[(size_t)(y + fp.cover[i].row) * res + x + c];
                    cells += !*o;
                    *o = 1;
                }
            placed++;
        } else {
            refused++;
            int32_t last = y_to >= 0 ? y_to : res - 1;
            for (int32_t yy = -fp.h; yy <= last; yy++)
                for (int32_t xx = -fp.w; xx < res; xx++)
                    if (fits(occ, res, &fp, xx, yy)) wrong_refusal++;
        }
    }
    CHECK_EQ_INT(bad_fit, 0);
    CHECK_EQ_INT(not_lowest, 0);
    CHECK_EQ_INT(wrong_refusal, 0);
    CHECK_EQ_INT(cm_occupancy_covered(g), cells);
    CHECK(placed > 5 && refused > 5);
    printf("res %d: %d placed, %d refused, %lld cells covered\n", (int)res, (int)placed,
           (int)refused, (long long)cells);
    cm_occupancy_clear(g);
    CHECK_EQ_INT(cm_occupancy_covered(g), 0);
    cm_footprint_release(&fp);
    free(occ);
    cm_occupancy_free(g);
}

int main(void)
{
    run(37);
    run(64);
    run(100);
    run(130);
    cm_occupancy *g;
    cm_error err;
    CHECK_EQ_INT(cm_occupancy_create(0, &g, &err), CM_ERR_BAD_OPTION);
    CHECK(g == NULL);
    cm_occupancy_free(NULL);
    return cm_test_finish("occupancy");
}
