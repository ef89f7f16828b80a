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
#include "half_edges.h"
#include "tri.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* 1 for the vertices of r on its boundary (an edge used by one face);
 * NULL on allocation failure. */
static uint8_t *boundary_flags(const cm_region *r)
{
    size_t nh = 3 * (size_t)r->nf;
    uint8_t *on = calloc((size_t)r->nv + 1, 1);
    int32_t *twin = malloc((nh + 1) * sizeof *twin);
    if (!on || !twin || cm_half_edge_twins(r->tri, r->nf, r->nv, twin) < 0) {
        free(on);
        free(twin);
        return NULL;
    }
    for (size_t h = 0; h < nh; h++)
        if (twin[h] < 0) {
            on[r->tri[h]] = 1;
            on[r->tri[h % 3 == 2 ? h - 2 : h + 1]] = 1;
        }
    free(twin);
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

static int32_t uf_find(int32_t *parent, int32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    return x;
}

typedef struct blob { double score; int32_t root, best; } blob;

static int blob_cmp(const void *x, const void *y)
{
    const blob *a = x, *b = y;
    if (a->score != b->score) return a->score > b->score ? -1 : 1;
    return a->root < b->root ? -1 : a->root > b->root;
}

int32_t cm_cones_next(const cm_region *r, const cm_region *target, const int32_t *rloc,
                      const cm_chart_map *map, const int32_t *terminals, int32_t nt,
                      int32_t *out, int32_t max_out, cm_status *status, cm_error *err)
{
    *status = CM_OK;
    size_t nv = (size_t)r->nv, nf = (size_t)target->nf;
    uint8_t *blocked = boundary_flags(r);
    int32_t *copies = calloc(nv + 1, sizeof *copies);
    double *score = calloc(nv + 1, sizeof *score), *fscore = calloc(nf + 1, sizeof *fscore);
    int32_t *parent = malloc((nf + 1) * sizeof *parent);
    int32_t *twin = malloc((3 * nf + 1) * sizeof *twin);
    blob *blobs = calloc(nf + 1, sizeof *blobs);
    int32_t n_out = 0;
    if (!blocked || !copies || !score || !fscore || !parent || !twin || !blobs ||
        cm_half_edge_twins(target->tri, target->nf, target->nv, twin) < 0) {
        *status = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
        goto done;
    }
    for (int32_t v = 0; v < target->nv; v++) copies[rloc[v]]++;
    for (size_t v = 0; v < nv; v++)
        if (copies[v] > 1) blocked[v] = 1;
    for (int32_t i = 0; i < nt; i++) blocked[terminals[i]] = 1;
    /* Face f of target is face f of r; the map's per-face log2 area ratio
     * is the judge's (chart_map.c). */
    int area = map->failure == CM_CHART_AREA;
    for (size_t f = 0; f < nf; f++) {
        const int32_t *t = target->tri + 3 * f;
        double a3 = cm_triangle_area3(target->pos + 3 * (size_t)t[0], target->pos + 3 * (size_t)t[1], target->pos + 3 * (size_t)t[2]);
        double lg = map->face_area_log2[f];
        double sc = area ? (lg < -1 ? a3 * (-1 - lg) : 0) : a3 * (map->face_qc[f] - 1);
        fscore[f] = sc;
        for (int k = 0; k < 3; k++) score[rloc[t[k]]] += sc;
    }
    /* Blobs: the faces that score, joined across the edges they share (for
     * QC, where every face scores a little, the whole chart is one blob).
     * Each blob's best vertex is a candidate, best blobs first: a chart
     * with several shrunk protrusions gets one slit into each in one go. */
    for (size_t f = 0; f < nf; f++) {
        parent[f] = (int32_t)f;
        blobs[f].best = -1;
    }
    for (size_t h = 0; h < 3 * nf; h++) {
        if (twin[h] < 0) continue;
        int32_t f = (int32_t)(h / 3), g = twin[h] / 3;
        if (fscore[f] > 0 && fscore[g] > 0) {
            int32_t a = uf_find(parent, f), b = uf_find(parent, g);
            if (a != b) parent[a < b ? b : a] = a < b ? a : b;
        }
    }
    int32_t nb = 0;
    for (size_t f = 0; f < nf; f++) {
        if (!(fscore[f] > 0)) continue;
        int32_t root = uf_find(parent, (int32_t)f);
        blob *bl = &blobs[root];
        bl->root = root;
        bl->score += fscore[f];
        const int32_t *t = target->tri + 3 * f;
        for (int k = 0; k < 3; k++) {
            int32_t v = rloc[t[k]];
            if (blocked[v] || !(score[v] > 0)) continue;
            if (bl->best < 0 || score[v] > score[bl->best] || (score[v] == score[bl->best] && v < bl->best))
                bl->best = v;
        }
    }
    /* compact: blobs[f] for f >= nb has not been read yet when nb is written */
    for (size_t f = 0; f < nf; f++)
        if (blobs[f].score > 0 && blobs[f].root == (int32_t)f && blobs[f].best >= 0) blobs[nb++] = blobs[f];
    qsort(blobs, (size_t)nb, sizeof *blobs, blob_cmp);
    for (int32_t i = 0; i < nb && n_out < max_out; i++) {
        if (blobs[i].score < 0.05 * blobs[0].score) break;
        out[n_out++] = blobs[i].best;
    }
done:
    free(blocked);
    free(copies);
    free(score);
    free(fscore);
    free(parent);
    free(twin);
    free(blobs);
    return n_out;
}
