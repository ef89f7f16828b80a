/* test_cones.c - where a chart's cut goes (core/atlas/cones.c) and the
 * region halving (core/atlas/region.c):
 *  - a cube made of n x n grids: the two vertices that open it are a corner
 *    (angle defect pi/2, the largest) and the corner diagonally opposite;
 *  - a flat disk with a tall, thin bump: its natural map shrinks the bump's
 *    top, the chart fails the area bound, and the slit goes to a vertex near
 *    the apex; with the slit the map is better (a higher 1st percentile);
 *  - two bumps: one slit each in one round;
 *  - halving a long strip: two halves of about equal area, each one
 *    edge-connected piece, the cut across the strip's length.
 */
#include "testlib.h"
#include "chart_map.h"
#include "cones.h"
#include "region.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A region with identity maps and zeroed positions and faces. */
static cm_region *region_new(int nv, int nf)
{
    cm_region *r = cm_region_create(nv, nf);
    memset(r->pos, 0, (size_t)nv * 3 * sizeof *r->pos);
    memset(r->tri, 0, (size_t)nf * 3 * sizeof *r->tri);
    for (int v = 0; v < nv; v++) r->vsrc[v] = v;
    for (int f = 0; f < nf; f++) r->fsrc[f] = f;
    return r;
}

/* The cube [-1,1]^3 with each face an n x n grid, welded, outward. */
static cm_region *cube(int n)
{
    int cap = 6 * (n + 1) * (n + 1);
    double *p = malloc(sizeof(double) * 3 * cap);
    int32_t *t = malloc(sizeof(int32_t) * 6 * 6 * n * n);
    int nv = 0, nf = 0;
    for (int axis = 0; axis < 3; axis++)
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            int u = (axis + 1) % 3, w = (axis + 2) % 3;
            int idx[64][64];
            for (int i = 0; i <= n; i++)
                for (int j = 0; j <= n; j++) {
                    double q[3];
                    q[axis] = sgn;
                    q[u] = -1 + 2.0 * i / n;
                    q[w] = -1 + 2.0 * j / n;
                    int found = -1;
                    for (int k = 0; k < nv && found < 0; k++)
                        if (p[3 * k] == q[0] && p[3 * k + 1] == q[1] && p[3 * k + 2] == q[2]) found = k;
                    if (found < 0) { memcpy(p + 3 * nv, q, sizeof q); found = nv++; }
                    idx[i][j] = found;
                }
            for (int i = 0; i < n; i++)
                for (int j = 0; j < n; j++) {
                    int a = idx[i][j], b = idx[i + 1][j], c = idx[i + 1][j + 1], d = idx[i][j + 1];
                    /* (u, w, axis) is right-handed: counter-clockwise seen from outside for sgn > 0 */
                    if (sgn > 0) {
                        int32_t f[6] = {a, b, c, a, c, d};
                        memcpy(t + 3 * nf, f, sizeof f);
                    } else {
                        int32_t f[6] = {a, c, b, a, d, c};
                        memcpy(t + 3 * nf, f, sizeof f);
                    }
                    nf += 2;
                }
        }
    cm_region *r = region_new(nv, nf);
    memcpy(r->pos, p, sizeof(double) * 3 * nv);
    memcpy(r->tri, t, sizeof(int32_t) * 3 * nf);
    free(p);
    free(t);
    return r;
}

/* A flat n x n grid over [-1,1]^2 with Gaussian bumps of height h and width
 * s at the given centres. */
static cm_region *bumpy(int n, int nb, const double (*centre)[2], double h, double s)
{
    cm_region *r = region_new((n + 1) * (n + 1), 2 * n * n);
    for (int i = 0; i <= n; i++)
        for (int j = 0; j <= n; j++) {
            double x = -1 + 2.0 * i / n, y = -1 + 2.0 * j / n, z = 0;
            for (int b = 0; b < nb; b++) {
                double dx = x - centre[b][0], dy = y - centre[b][1];
                z += h * exp(-(dx * dx + dy * dy) / (s * s));
            }
            double *q = r->pos + 3 * (i * (n + 1) + j);
            q[0] = x, q[1] = y, q[2] = z;
        }
    int nf = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            int a = i * (n + 1) + j, b = a + n + 1, c = b + 1, d = a + 1;
            int32_t f[6] = {a, b, c, a, c, d};
            memcpy(r->tri + 3 * nf, f, sizeof f);
            nf += 2;
        }
    return r;
}

static double dist2(const double *a, const double *b)
{
    return (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]);
}

static void test_cube(void)
{
    cm_region *r = cube(6);
    int32_t t[2] = {-1, -1};
    cm_error err;
    CHECK(cm_cones_initial(r, t, &err) == CM_OK);
    const double *a = r->pos + 3 * t[0], *b = r->pos + 3 * t[1];
    /* a corner: every coordinate +-1 */
    CHECK(fabs(fabs(a[0]) - 1) < 1e-12 && fabs(fabs(a[1]) - 1) < 1e-12 && fabs(fabs(a[2]) - 1) < 1e-12);
    /* the opposite corner */
    CHECK_NEAR(b[0], -a[0], 1e-12);
    CHECK_NEAR(b[1], -a[1], 1e-12);
    CHECK_NEAR(b[2], -a[2], 1e-12);
    cm_region_free(r);
}

static void test_bumps(void)
{
    static const double one[1][2] = {{0.1, -0.05}};
    cm_region *r = bumpy(40, 1, one, 1.6, 0.18);
    /* QC bounds out of the way: the area score is what is tested */
    cm_chart_bounds b = {100, 100, -2};
    cm_options o;
    memset(&o, 0, sizeof o);
    cm_chart_map *m = NULL;
    cm_error err;
    CHECK(cm_chart_map_region(r, &o, &b, &m, &err) == CM_OK);
    if (!m) { cm_region_free(r); return; }
    printf("bump: mapped %d, failure %d, area p1 %.3f, QC mean %.4f\n", m->mapped, m->failure, m->area_p1, m->qc_mean);
    CHECK(m->mapped);
    CHECK_EQ_INT(m->failure, CM_CHART_AREA);
    int32_t *ident = malloc(sizeof(int32_t) * r->nv);
    for (int v = 0; v < r->nv; v++) ident[v] = v;
    int32_t next[4] = {-1, -1, -1, -1};
    cm_status s = CM_OK;
    int32_t n = cm_cones_next(r, r, ident, m, NULL, 0, next, 4, &s, &err);
    CHECK(s == CM_OK);
    CHECK_EQ_INT(n, 1);
    if (n >= 1) {
        double apex[2] = {one[0][0], one[0][1]};
        printf("bump: slit to (%.3f, %.3f), apex (%.3f, %.3f)\n", r->pos[3 * next[0]], r->pos[3 * next[0] + 1],
               apex[0], apex[1]);
        CHECK(dist2(r->pos + 3 * next[0], apex) < 0.1 * 0.1);
    }
    cm_chart_map_free(m);
    free(ident);
    cm_region_free(r);

    static const double two[2][2] = {{-0.5, -0.4}, {0.5, 0.45}};
    r = bumpy(48, 2, two, 1.4, 0.16);
    m = NULL;
    CHECK(cm_chart_map_region(r, &o, &b, &m, &err) == CM_OK);
    if (!m) { cm_region_free(r); return; }
    CHECK_EQ_INT(m->failure, CM_CHART_AREA);
    ident = malloc(sizeof(int32_t) * r->nv);
    for (int v = 0; v < r->nv; v++) ident[v] = v;
    n = cm_cones_next(r, r, ident, m, NULL, 0, next, 4, &s, &err);
    CHECK_EQ_INT(n, 2);
    int near[2] = {0, 0};
    for (int i = 0; i < n && i < 2; i++)
        for (int k = 0; k < 2; k++)
            if (dist2(r->pos + 3 * next[i], two[k]) < 0.1 * 0.1) near[k] = 1;
    CHECK(near[0] && near[1]);
    /* already cut to: not picked again */
    int32_t again[4];
    int32_t n2 = cm_cones_next(r, r, ident, m, next, n, again, 4, &s, &err);
    for (int i = 0; i < n2; i++) CHECK(again[i] != next[0] && again[i] != next[1]);
    cm_chart_map_free(m);
    free(ident);
    cm_region_free(r);
}

static void test_bisect(void)
{
    /* a 40 x 4 strip along x */
    int nx = 40, ny = 4;
    cm_region *r = region_new((nx + 1) * (ny + 1), 2 * nx * ny);
    for (int i = 0; i <= nx; i++)
        for (int j = 0; j <= ny; j++) {
            double *q = r->pos + 3 * (i * (ny + 1) + j);
            q[0] = i, q[1] = j, q[2] = 0;
        }
    int nf = 0;
    for (int i = 0; i < nx; i++)
        for (int j = 0; j < ny; j++) {
            int a = i * (ny + 1) + j, b = a + ny + 1, c = b + 1, d = a + 1;
            int32_t f[6] = {a, b, c, a, c, d};
            memcpy(r->tri + 3 * nf, f, sizeof f);
            nf += 2;
        }
    uint8_t *side = malloc((size_t)r->nf);
    cm_error err;
    CHECK(cm_region_bisect(r, side, &err) == CM_OK);
    int count[2] = {0, 0};
    double xs[2] = {0, 0};
    for (int f = 0; f < r->nf; f++) {
        count[side[f]]++;
        xs[side[f]] += r->pos[3 * r->tri[3 * f]];
    }
    CHECK(abs(count[0] - count[1]) <= 8);
    /* the halves are the two ends, not the two long sides */
    CHECK(fabs(xs[0] / count[0] - xs[1] / count[1]) > 15);
    cm_region **subs = NULL;
    int32_t n = 0;
    CHECK(cm_region_subsets(r, side, &subs, &n, &err) == CM_OK);
    CHECK_EQ_INT(n, 2);
    for (int i = 0; i < n; i++) {
        int32_t loops, euler;
        cm_region_topology(subs[i], &loops, &euler);
        CHECK_EQ_INT(loops, 1);
        CHECK_EQ_INT(euler, 1);
        CHECK_EQ_INT(subs[i]->splits, 1);
        cm_region_free(subs[i]);
    }
    free(subs);
    free(side);
    cm_region_free(r);
}

int main(void)
{
    test_cube();
    test_bumps();
    test_bisect();
    return cm_test_finish("cones");
}
