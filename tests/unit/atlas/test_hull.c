/* test_hull.c - tests of core/atlas/hull.c: the hull of random point sets
 * holds every point (none strictly outside an edge) and turns one way; the
 * base turn lays a rectangle of minimum area along the axes, against a
 * brute force over the directions of all point pairs (one side of the
 * minimum rectangle lies on a hull edge); it is a rotation; collinear and
 * repeated points give 2 and 1 hull points. */
#include "hull.h"
#include "testlib.h"
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

static uint64_t rng = 0xD1B54A32D192ED03ull;
static double rnd(void)
{
    rng ^= rng >> 12; rng ^= rng << 25; rng ^= rng >> 27;
    return (double)((rng * 2685821657736338717ull) >> 11) * 0x1.0p-53;
}

static double box_area(const double *p, int32_t m, double c, double s)
{
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (int32_t i = 0; i < m; i++) {
        double x = c * p[2 * i] - s * p[2 * i + 1], y = s * p[2 * i] + c * p[2 * i + 1];
        x0 = fmin(x0, x); x1 = fmax(x1, x); y0 = fmin(y0, y); y1 = fmax(y1, y);
    }
    return (x1 - x0) * (y1 - y0);
}

int main(void)
{
    int32_t outside = 0, not_min = 0, not_rot = 0, clockwise = 0;
    for (int t = 0; t < 200; t++) {
        int32_t m = 3 + (int32_t)(rnd() * 40);
        double p[2 * 43], q[2 * 43], hull[4 * 43];
        double sx = 0.1 + 3 * rnd(), turn = 2 * M_PI * rnd();
        for (int32_t i = 0; i < m; i++) {
            double x = sx * (rnd() - 0.5), y = rnd() - 0.5;
            p[2 * i] = q[2 * i] = cos(turn) * x - sin(turn) * y + 7;
            p[2 * i + 1] = q[2 * i + 1] = sin(turn) * x + cos(turn) * y - 3;
        }
        int32_t h = cm_hull_build(q, m, hull);
        for (int32_t e = 0; e < h; e++) {
            const double *a = hull + 2 * e, *b = hull + 2 * ((e + 1) % h);
            for (int32_t i = 0; i < m; i++)
                if ((b[0] - a[0]) * (p[2 * i + 1] - a[1]) - (b[1] - a[1]) * (p[2 * i] - a[0]) <
                    -1e-12)
                    outside++;
            const double *c = hull + 2 * ((e + 2) % h);
            if (h >= 3 && (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) <= 0)
                clockwise++;
        }
        double c, s;
        cm_hull_base_turn(hull, h, &c, &s);
        if (fabs(c * c + s * s - 1) > 1e-12) not_rot++;
        double got = box_area(p, m, c, s), best = INFINITY;
        for (int32_t i = 0; i < m; i++)
            for (int32_t j = i + 1; j < m; j++) {
                double dx = p[2 * j] - p[2 * i], dy = p[2 * j + 1] - p[2 * i + 1], l = hypot(dx, dy);
                if (l > 0) best = fmin(best, box_area(p, m, dx / l, -dy / l));
            }
        if (got > best * (1 + 1e-9)) not_min++;
    }
    CHECK_EQ_INT(outside, 0);
    CHECK_EQ_INT(clockwise, 0);
    CHECK_EQ_INT(not_rot, 0);
    CHECK_EQ_INT(not_min, 0);

    double line[8] = {0, 0, 2, 1, 4, 2, 1, 0.5}, same[6] = {1, 1, 1, 1, 1, 1}, hull[16];
    CHECK_EQ_INT(cm_hull_build(line, 4, hull), 2);
    double c, s;
    cm_hull_base_turn(hull, 2, &c, &s);
    CHECK_NEAR(s * 4 + c * 2, 0, 1e-12); /* (4, 2) turned onto the x axis: y' = s x + c y = 0 */
    CHECK_EQ_INT(cm_hull_build(same, 3, hull), 1);
    cm_hull_base_turn(hull, 1, &c, &s);
    CHECK(c == 1 && s == 0);
    return cm_test_finish("hull");
}
