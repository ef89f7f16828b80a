/* cones.c - the vertices a chart's cut should reach (see cones.h).
 *
 * Curvature is what a flat chart cannot hold: at a vertex whose 3D angle sum
 * is 2 pi - d, every flattening must change its angles by d in total, and
 * where d is large compared with what the neighbours can absorb, the faces
 * around it are far from conformal (QC well above 1) or, at the tip of a
 * protrusion, shrunk (the conformal factor is small there). A vertex on the
 * chart's boundary has no angle-sum constraint under the natural boundary
 * condition, so the remedy is to bring the boundary to it. The score is
 * measured on the map that failed, so each slit goes where the last map was
 * worst, not where a curvature estimate guesses.
 */
#include "cones.h"
#include "circlemap_error.h"
#include "tri.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

static int key_cmp(const void *x, const void *y)
{
    int64_t a = *(const int64_t *)x, b = *(const int64_t *)y;
    return a < b ? -1 : a > b;
}

/* 1 for the vertices of r on its boundary (an edge used by one face);
 * NULL on allocation failure. */
static uint8_t *boundary_flags(const cm_region *r)
{
    size_t nh = 3 * (size_t)r->nf;
    uint8_t *on = calloc((size_t)r->nv + 1, 1);
    int64_t *key = malloc((nh + 1) * sizeof *key);
    if (!on || !key) { free(on); free(key); return NULL; }
    for (size_t h = 0; h < nh; h++) {
        int32_t a = r->tri[h], b = r->tri[h % 3 == 2 ? h - 2 : h + 1];
        int32_t lo = a < b ? a : b, hi = a < b ? b : a;
        key[h] = (int64_t)lo * r->nv + hi;
    }
    qsort(key, nh, sizeof *key, key_cmp);
    for (size_t i = 0; i < nh;) {
        size_t j = i + 1;
        while (j < nh && key[j] == key[i]) j++;
        if (j - i == 1) {
            on[key[i] / r->nv] = 1;
            on[key[i] % r->nv] = 1;
        }
        i = j;
    }
    free(key);
    return on;
}

/* Angle defect 2 pi - (sum of the 3D angles) of every vertex of r. */
static void angle_defects(const cm_region *r, double *defect)
{
    for (int32_t v = 0; v < r->nv; v++) defect[v] = 2 * M_PI;
    for (int32_t f = 0; f < r->nf; f++)
        for (int k = 0; k < 3; k++) {
            const double *a = r->pos + 3 * (size_t)r->tri[3 * f + k];
            const double *b = r->pos + 3 * (size_t)r->tri[3 * f + (k + 1) % 3];
            const double *c = r->pos + 3 * (size_t)r->tri[3 * f + (k + 2) % 3];
            double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
            double w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
            double x = u[1] * w[2] - u[2] * w[1], y = u[2] * w[0] - u[0] * w[2], z = u[0] * w[1] - u[1] * w[0];
            defect[r->tri[3 * f + k]] -= atan2(sqrt(x * x + y * y + z * z), u[0] * w[0] + u[1] * w[1] + u[2] * w[2]);
        }
}

cm_status cm_cones_initial(const cm_region *r, int32_t t[2], cm_error *err)
{
    size_t nv = (size_t)r->nv;
    double *defect = malloc((nv + 1) * sizeof *defect), *dist = malloc((nv + 1) * sizeof *dist);
    if (!defect || !dist) {
        free(defect);
        free(dist);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    }
    angle_defects(r, defect);
    int32_t best = 0;
    for (int32_t v = 1; v < r->nv; v++)
        if (defect[v] > defect[best]) best = v;
    /* the farthest vertex along edges (Bellman-Ford sweeps over the faces:
     * regions are small enough, and it needs no adjacency) */
    for (size_t v = 0; v < nv; v++) dist[v] = INFINITY;
    dist[best] = 0;
    for (int changed = 1, sweep = 0; changed && sweep < r->nv; sweep++) {
        changed = 0;
        for (int32_t f = 0; f < r->nf; f++)
            for (int k = 0; k < 3; k++) {
                int32_t a = r->tri[3 * f + k], b = r->tri[3 * f + (k + 1) % 3];
                const double *p = r->pos + 3 * (size_t)a, *q = r->pos + 3 * (size_t)b;
                double l = sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                                (p[2] - q[2]) * (p[2] - q[2]));
                if (dist[a] + l < dist[b]) { dist[b] = dist[a] + l; changed = 1; }
                if (dist[b] + l < dist[a]) { dist[a] = dist[b] + l; changed = 1; }
            }
    }
    int32_t far = best == 0 ? 1 : 0;
    for (int32_t v = 0; v < r->nv; v++)
        if (v != best && isfinite(dist[v]) && dist[v] > dist[far]) far = v;
    t[0] = best;
    t[1] = far;
    free(defect);
    free(dist);
    return CM_OK;
}

int32_t cm_cones_next(const cm_region *r, const cm_region *target, const int32_t *rloc,
                      const cm_chart_map *map, const int32_t *terminals, int32_t nt,
                      cm_status *status, cm_error *err)
{
    *status = CM_OK;
    size_t nv = (size_t)r->nv;
    uint8_t *blocked = boundary_flags(r);
    int32_t *copies = calloc(nv + 1, sizeof *copies);
    double *score = calloc(nv + 1, sizeof *score);
    int32_t best = -1;
    if (!blocked || !copies || !score) {
        *status = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
        goto done;
    }
    for (int32_t v = 0; v < target->nv; v++) copies[rloc[v]]++;
    for (size_t v = 0; v < nv; v++)
        if (copies[v] > 1) blocked[v] = 1;
    for (int32_t i = 0; i < nt; i++) blocked[terminals[i]] = 1;
    /* Face f of target is face f of r. */
    double t3 = 0, t2 = 0;
    for (int32_t f = 0; f < target->nf; f++) {
        const int32_t *t = target->tri + 3 * (size_t)f;
        const double *a = map->uv + 2 * (size_t)t[0], *b = map->uv + 2 * (size_t)t[1], *c = map->uv + 2 * (size_t)t[2];
        double a2 = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
        t2 += a2 > 0 ? a2 : 0;
        t3 += cm_triangle_area3(target->pos + 3 * (size_t)t[0], target->pos + 3 * (size_t)t[1], target->pos + 3 * (size_t)t[2]);
    }
    int area = map->failure == CM_CHART_AREA;
    for (int32_t f = 0; f < target->nf; f++) {
        const int32_t *t = target->tri + 3 * (size_t)f;
        double a3 = cm_triangle_area3(target->pos + 3 * (size_t)t[0], target->pos + 3 * (size_t)t[1], target->pos + 3 * (size_t)t[2]);
        double s;
        if (area) {
            const double *a = map->uv + 2 * (size_t)t[0], *b = map->uv + 2 * (size_t)t[1], *c = map->uv + 2 * (size_t)t[2];
            double a2 = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
            double ratio = (a2 > 0 && a3 > 0 && t2 > 0 && t3 > 0) ? (a2 / t2) / (a3 / t3) : 0;
            double lg = ratio > 0 ? log2(ratio) : -60;
            s = lg < -1 ? a3 * (-1 - lg) : 0;
        } else {
            s = a3 * (map->face_qc[f] - 1);
        }
        for (int k = 0; k < 3; k++) score[rloc[t[k]]] += s;
    }
    for (size_t v = 0; v < nv; v++)
        if (!blocked[v] && score[v] > 0 && (best < 0 || score[v] > score[best])) best = (int32_t)v;
done:
    free(blocked);
    free(copies);
    free(score);
    return best;
}
