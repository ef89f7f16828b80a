/* disk.c - paper section 2.3.1: from the straight-line polygon to the disk.
 *
 * The vertices of the original boundary (but the removed vertex's
 * neighbours) were laid out with curvature 0, so they lie on one line L.
 * Inversion in the unit circle about a point O on the far side of L maps L
 * to a circle through O and the polygon into that circle; the removed vertex,
 * "at infinity" in the polygon picture, goes to O. The composition of
 * inversion, conjugation (inversion reverses orientation), scaling to the
 * unit disk and a disk automorphism z -> (z - a)/(1 - conj(a) z) that sends
 * the centre vertex to 0 is unique up to rotation whatever O is, so O only
 * affects round-off: it is put at the distance of half the segment's length
 * from L, opposite its midpoint. The rotation is fixed by sending the
 * removed vertex to the bottom of the circle (angle -pi/2).
 */
#include "disk.h"
#include "circlemap_error.h"
#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

cm_status cm_disk_remove_vertex(cm_tri *t, int32_t r, cm_error *err)
{
    int32_t *map = malloc(((size_t)t->nf + 1) * sizeof *map);
    if (!map) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory removing vertex %d", (int)r);
    int32_t nf = 0;
    for (int32_t f = 0; f < t->nf; f++) {
        const int32_t *v = t->tri + 3 * (size_t)f;
        map[f] = (v[0] == r || v[1] == r || v[2] == r) ? -1 : nf++;
    }
    for (int32_t f = 0; f < t->nf; f++) {
        if (map[f] < 0) continue;
        for (int i = 0; i < 3; i++) {
            int32_t h = 3 * f + i, g = 3 * map[f] + i;
            int32_t tw = t->twin[h];
            int32_t ntw = (tw >= 0 && map[tw / 3] >= 0) ? 3 * map[tw / 3] + tw % 3 : -1;
            t->tri[g] = t->tri[h];
            t->len[g] = t->len[h];
            t->twin[g] = ntw;
        }
    }
    t->nf = nf;
    free(map);
    return CM_OK;
}

cm_status cm_disk_transform(double *uv, int32_t nv, const uint8_t *on_line,
                            const uint8_t *in_layout, int32_t r, int32_t c,
                            double *circle_residual, cm_error *err)
{
    /* Fit L through the on-line vertices (principal axis). */
    double mx = 0, my = 0;
    int64_t n = 0;
    for (int32_t v = 0; v < nv; v++)
        if (on_line[v]) { mx += uv[2 * v]; my += uv[2 * v + 1]; n++; }
    if (n < 2) return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "disk: %lld vertices on the line", (long long)n);
    mx /= (double)n;
    my /= (double)n;
    double sxx = 0, sxy = 0, syy = 0;
    for (int32_t v = 0; v < nv; v++) {
        if (!on_line[v]) continue;
        double dx = uv[2 * v] - mx, dy = uv[2 * v + 1] - my;
        sxx += dx * dx; sxy += dx * dy; syy += dy * dy;
    }
    double ang = 0.5 * atan2(2 * sxy, sxx - syy);
    double dx = cos(ang), dy = sin(ang);   /* direction of L */
    double nx = -dy, ny = dx;              /* normal */
    /* orient the normal towards the polygon; extent of the segment */
    double side = 0, tmin = INFINITY, tmax = -INFINITY;
    for (int32_t v = 0; v < nv; v++) {
        if (!in_layout[v]) continue;
        double px = uv[2 * v] - mx, py = uv[2 * v + 1] - my;
        side += px * nx + py * ny;
        if (on_line[v]) {
            double s = px * dx + py * dy;
            tmin = fmin(tmin, s);
            tmax = fmax(tmax, s);
        }
    }
    if (side < 0) { nx = -nx; ny = -ny; }
    double half = 0.5 * (tmax - tmin);
    if (!(half > 0)) return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "disk: degenerate line");
    double smid = 0.5 * (tmax + tmin);
    double ox = mx + smid * dx - half * nx, oy = my + smid * dy - half * ny;
    /* In coordinates scaled by 1/half around O, L is at distance 1; the
     * image of L under inversion in the unit circle is the circle of centre
     * n/2 and radius 1/2. */
    double complex centre = 0.5 * (nx + I * ny);
    double complex *w = malloc((size_t)nv * sizeof *w);
    if (!w) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (disk map)");
    for (int32_t v = 0; v < nv; v++) {
        if (v == r) {
            w[v] = 0; /* infinity goes to O */
        } else if (in_layout[v]) {
            double complex z = ((uv[2 * v] - ox) + I * (uv[2 * v + 1] - oy)) / half;
            w[v] = 1.0 / conj(z); /* inversion z -> z/|z|^2 */
        } else {
            w[v] = 0;
        }
        /* to the unit disk, then conjugate to restore the orientation */
        w[v] = conj((w[v] - centre) * 2.0);
    }
    if (c >= 0) {
        double complex a = w[c];
        for (int32_t v = 0; v < nv; v++)
            if (in_layout[v] || v == r) w[v] = (w[v] - a) / (1.0 - conj(a) * w[v]);
    }
    double complex rot = cexp(I * (-M_PI / 2 - carg(w[r])));
    double res = 0;
    for (int32_t v = 0; v < nv; v++) {
        if (!in_layout[v] && v != r) continue;
        w[v] *= rot;
        uv[2 * v] = creal(w[v]);
        uv[2 * v + 1] = cimag(w[v]);
        if (on_line[v]) res = fmax(res, fabs(cabs(w[v]) - 1.0));
    }
    free(w);
    *circle_residual = res;
    return CM_OK;
}
