/* test_pack_split.c - tests of core/atlas/pack_split.c: a long flat strip
 * (1 x 24, mapped as itself, so its map is exactly conformal) packs into a
 * small part of the square; halving it for packing must keep halves while
 * the efficiency is below the target, at least double the efficiency, keep
 * every input face in exactly one chart with the UV its parent gave each
 * of its corners (maps are restricted, not re-solved), and stop at the
 * seam bound: with a bound below the first halving's seam nothing is kept
 * and the chart is left as it was. */
#include "pack_split.h"
#include "circlemap_error.h"
#include "mesh.h"
#include "testlib.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { COLS = 97, ROWS = 5 }; /* vertices along and across the strip */

static cm_mesh *strip_mesh(void)
{
    cm_mesh *m = cm_mesh_alloc();
    m->nv = COLS * ROWS;
    m->nf = 2 * (COLS - 1) * (ROWS - 1);
    m->pos = malloc(3 * (size_t)m->nv * sizeof *m->pos);
    m->tri = malloc(3 * (size_t)m->nf * sizeof *m->tri);
    for (int r = 0; r < ROWS; r++)
        for (int c = 0; c < COLS; c++) {
            double *p = m->pos + 3 * (r * COLS + c);
            p[0] = 24.0 * c / (COLS - 1);
            p[1] = 1.0 * r / (ROWS - 1);
            p[2] = 0;
        }
    int32_t f = 0;
    for (int r = 0; r + 1 < ROWS; r++)
        for (int c = 0; c + 1 < COLS; c++) {
            int32_t a = r * COLS + c, b = a + 1, d = a + COLS, e = d + 1;
            int32_t *t = m->tri + 6 * f++;
            t[0] = a; t[1] = b; t[2] = e;
            t[3] = a; t[4] = e; t[5] = d;
        }
    return m;
}

/* The strip as one chart whose map is its own x, y. */
static void one_chart(const cm_mesh *m, cm_chart_pair **charts, int32_t *n, int32_t *cap)
{
    cm_region **regs = NULL;
    int32_t nr = 0;
    cm_pieces *P = NULL;
    CHECK_EQ_INT(cm_regions_from_mesh(m->pos, m->nv, m->tri, m->nf, &regs, &nr, &P, NULL), CM_OK);
    cm_pieces_free(P);
    CHECK_EQ_INT(nr, 1);
    cm_region *r = regs[0];
    free(regs);
    double *uv = malloc(2 * (size_t)r->nv * sizeof *uv), *qc = malloc((size_t)r->nf * sizeof *qc);
    for (int32_t v = 0; v < r->nv; v++) {
        uv[2 * v] = r->pos[3 * v];
        uv[2 * v + 1] = r->pos[3 * v + 1];
    }
    for (int32_t f = 0; f < r->nf; f++) qc[f] = 1;
    cm_chart_bounds b = {1.05, 1.3, -2};
    *cap = 4;
    *charts = calloc((size_t)*cap, sizeof **charts);
    (*charts)[0].r = r;
    CHECK_EQ_INT(cm_chart_map_judge(r, &b, uv, qc, &(*charts)[0].m, NULL), CM_OK);
    *n = 1;
    free(uv);
    free(qc);
}

static void free_charts(cm_chart_pair *c, int32_t n)
{
    for (int32_t i = 0; i < n; i++) {
        cm_region_free(c[i].r);
        cm_chart_map_free(c[i].m);
    }
    free(c);
}

int main(void)
{
    cm_mesh *m = strip_mesh();
    cm_chart_pair *charts = NULL;
    int32_t n = 0, cap = 0;
    one_chart(m, &charts, &n, &cap);
    cm_pack_split_options o;
    memset(&o, 0, sizeof o);
    o.target_efficiency = 0.65;
    o.max_seam_ratio = 100;
    o.max_splits = 6;
    o.bounds = (cm_chart_bounds){1.05, 1.3, -2};
    cm_pack_split_report rep;
    cm_error err;
    CHECK_EQ_INT(cm_pack_split(m, &charts, &n, &cap, &o, &rep, &err), CM_OK);
    printf("strip: %d halvings tried, %d kept, %d charts, efficiency %.3f -> %.3f, seam %.2f -> %.2f\n",
           (int)rep.trials, (int)rep.kept, (int)n, rep.efficiency_before, rep.efficiency_after,
           rep.seam_ratio_before, rep.seam_ratio_after);
    CHECK(rep.kept >= 1 && n == 1 + rep.kept);
    CHECK(rep.efficiency_after >= 2 * rep.efficiency_before);
    CHECK(rep.seam_ratio_after > rep.seam_ratio_before);
    /* every face once, each corner's UV the parent's (= the vertex's x, y) */
    int32_t *seen = calloc((size_t)m->nf, sizeof *seen), wrong = 0;
    for (int32_t i = 0; i < n; i++) {
        const cm_region *r = charts[i].r;
        for (int32_t f = 0; f < r->nf; f++) {
            seen[r->fsrc[f]]++;
            for (int k = 0; k < 3; k++) {
                int32_t v = r->tri[3 * f + k], V = r->vsrc[v];
                if (charts[i].m->uv[2 * v] != m->pos[3 * V] || charts[i].m->uv[2 * v + 1] != m->pos[3 * V + 1])
                    wrong++;
            }
        }
    }
    int32_t missing = 0;
    for (int32_t f = 0; f < m->nf; f++) missing += seen[f] != 1;
    CHECK_EQ_INT(missing, 0);
    CHECK_EQ_INT(wrong, 0);
    free(seen);
    free_charts(charts, n);

    /* a seam bound below the first halving: nothing kept, the chart as it was */
    one_chart(m, &charts, &n, &cap);
    const cm_region *before = charts[0].r;
    o.max_seam_ratio = 0.01;
    CHECK_EQ_INT(cm_pack_split(m, &charts, &n, &cap, &o, &rep, &err), CM_OK);
    CHECK_EQ_INT(rep.kept, 0);
    CHECK(rep.trials >= 1);
    CHECK_EQ_INT(n, 1);
    CHECK(charts[0].r == before);
    CHECK_NEAR(rep.efficiency_after, rep.efficiency_before, 0);
    free_charts(charts, n);
    cm_mesh_free(m);
    return cm_test_finish("pack_split");
}
