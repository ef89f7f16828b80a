/* hull.c - Andrew's monotone chain hull and the rotating calipers.
 *
 * The calipers walk the hull's edges once: for edge i the extreme points
 * along the edge (r, then l going round) and away from it (t) only move
 * forward, so each index goes round at most once (the step guards only
 * stop rounding noise from looping). Of the four directions an edge gives
 * when turned by multiples of 90 degrees, the one closest to +x is used:
 * mapping it to +x is the smallest rotation giving the same rectangle.
 */
#include "hull.h"
#include <math.h>
#include <stdlib.h>

#define HULL_AREA_TIE 1e-12

typedef struct pt { double x, y; } pt;

static int cmp_pt(const void *a, const void *b)
{
    const pt *p = a, *q = b;
    if (p->x != q->x) return p->x < q->x ? -1 : 1;
    if (p->y != q->y) return p->y < q->y ? -1 : 1;
    return 0;
}

static double cross3(pt o, pt a, pt b)
{
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

int32_t cm_hull_build(double *pts, int32_t m, double *hull_xy)
{
    pt *p = (pt *)(void *)pts, *hull = (pt *)(void *)hull_xy;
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

static pt nearest_to_x(pt u)
{
    pt cand[4] = {{u.x, u.y}, {-u.y, u.x}, {-u.x, -u.y}, {u.y, -u.x}};
    pt best = cand[0];
    for (int k = 1; k < 4; k++)
        if (cand[k].x > best.x || (cand[k].x == best.x && cand[k].y > best.y)) best = cand[k];
    return best;
}

static double proj(pt p, double ux, double uy) { return p.x * ux + p.y * uy; }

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
        if (area < best * (1 - HULL_AREA_TIE) ||
            (area <= best * (1 + HULL_AREA_TIE) && d.x > bestd.x)) {
            best = area;
            bestd = d;
        }
    }
    return bestd;
}

void cm_hull_base_turn(const double *hull_xy, int32_t n, double *c, double *s)
{
    const pt *hull = (const pt *)(const void *)hull_xy;
    pt d = {1, 0};
    if (n == 2) {
        double ex = hull[1].x - hull[0].x, ey = hull[1].y - hull[0].y, len = hypot(ex, ey);
        d = nearest_to_x((pt){ex / len, ey / len});
    } else if (n >= 3) {
        d = min_area_direction(hull, n);
    }
    /* R maps d to +x: R = [c -s; s c] with c = d.x, s = -d.y. */
    *c = d.x;
    *s = -d.y;
}
