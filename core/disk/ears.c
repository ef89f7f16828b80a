/* ears.c - cutting sharp straight-side vertices out of the solver and
 * putting them back on their side (ears.h has the why). */
#include "ears.h"
#include "angles.h"
#include "distortion.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* v's two faces as (v, a, x) and (v, x, b): f1 holds the boundary halfedge
 * v -> a, f2 the boundary halfedge b -> v. 0 if they are not so. */
static int tooth_faces(const cm_tri *t, int32_t v, int32_t fa, int32_t fb, int32_t *f1, int32_t *f2,
                       cm_ear_cut *c)
{
    for (int swap = 0; swap < 2; swap++) {
        int32_t g1 = swap ? fb : fa, g2 = swap ? fa : fb;
        int i = -1, j = -1;
        for (int k = 0; k < 3; k++) {
            if (t->tri[3 * g1 + k] == v) i = k;
            if (t->tri[3 * g2 + k] == v) j = k;
        }
        if (i < 0 || j < 0) return 0;
        int32_t h_va = 3 * g1 + i, h_xv = 3 * g1 + (i + 2) % 3;   /* in g1 = (v, a, x) */
        int32_t h_vx = 3 * g2 + j, h_bv = 3 * g2 + (j + 2) % 3;   /* in g2 = (v, x, b) */
        if (t->twin[h_va] >= 0 || t->twin[h_bv] >= 0 || t->twin[h_xv] != h_vx) continue;
        c->v = v;
        c->a = t->tri[cm_next(h_va)];
        c->x = t->tri[h_xv];
        c->b = t->tri[h_bv];
        *f1 = g1;
        *f2 = g2;
        return c->a != c->b;
    }
    return 0;
}

cm_status cm_ears_cut(cm_tri *t, const uint8_t *vrow_kind, const double *vrow_target,
                      double max_angle, cm_ear_cut **out, int32_t *n_out, cm_error *err)
{
    *out = NULL;
    *n_out = 0;
    size_t nv = (size_t)t->nv, nf = (size_t)t->nf;
    int32_t *cnt = calloc(nv, sizeof *cnt), *face = malloc(2 * nv * sizeof *face);
    int32_t *ka = malloc(nv * sizeof *ka), *map = calloc(nf + 1, sizeof *map);
    double *sum = calloc(nv, sizeof *sum);
    uint8_t *on_bdy = calloc(nv, 1);
    cm_ear_cut *cuts = NULL;
    int32_t *f12 = NULL, n = 0;
    cm_status st = CM_OK;
    if (!cnt || !face || !ka || !map || !sum || !on_bdy) goto nomem;
    for (size_t f = 0; f < nf; f++)
        for (int i = 0; i < 3; i++) {
            int32_t h = 3 * (int32_t)f + i, v = t->tri[cm_prev(h)]; /* the corner opposite h */
            if (cnt[v] < 2) face[2 * (size_t)v + cnt[v]] = (int32_t)f;
            cnt[v]++;
            sum[v] += cm_tri_corner_angle(t, h);
            if (t->twin[h] < 0) on_bdy[t->tri[h]] = on_bdy[t->tri[cm_next(h)]] = 1;
        }
    int32_t ncand = 0;
    for (size_t v = 0; v < nv; v++)
        ncand += cnt[v] == 2 && vrow_kind[v] == CM_VROW_EQUAL && vrow_target[v] == M_PI &&
                 sum[v] < max_angle;
    if (ncand == 0) goto done;
    cuts = malloc((size_t)ncand * sizeof *cuts);
    f12 = malloc(2 * (size_t)ncand * sizeof *f12);
    if (!cuts || !f12) goto nomem;
    for (size_t v = 0; v < nv; v++) {
        if (!(cnt[v] == 2 && vrow_kind[v] == CM_VROW_EQUAL && vrow_target[v] == M_PI &&
              sum[v] < max_angle))
            continue;
        int32_t g1, g2;
        cm_ear_cut c;
        if (!tooth_faces(t, (int32_t)v, face[2 * v], face[2 * v + 1], &g1, &g2, &c)) continue;
        if (on_bdy[c.x] || map[g1] || map[g2]) continue; /* x on the boundary, or faces taken */
        map[g1] = map[g2] = 1;
        cuts[n] = c;
        f12[2 * n] = g1;
        f12[2 * n + 1] = g2;
        n++;
    }
    /* No cut may make a second edge a-b. */
    for (size_t v = 0; v < nv; v++) ka[v] = -1;
    for (int32_t k = 0; k < n; k++) ka[cuts[k].a] = k; /* a is v's boundary successor: unique */
    uint8_t *drop = calloc((size_t)n + 1, 1);
    if (!drop) goto nomem;
    for (size_t h = 0; h < 3 * nf; h++) {
        int32_t u = t->tri[h], w = t->tri[cm_next((int32_t)h)];
        if (ka[u] >= 0 && cuts[ka[u]].b == w) drop[ka[u]] = 1;
        if (ka[w] >= 0 && cuts[ka[w]].b == u) drop[ka[w]] = 1;
    }
    int32_t kept = 0;
    for (int32_t k = 0; k < n; k++) {
        if (drop[k]) continue;
        cuts[kept] = cuts[k];
        f12[2 * kept] = f12[2 * k];
        f12[2 * kept + 1] = f12[2 * k + 1];
        kept++;
    }
    free(drop);
    n = kept;
    memset(map, 0, (nf + 1) * sizeof *map);
    for (int32_t k = 0; k < n; k++) {
        const cm_ear_cut *c = &cuts[k];
        int32_t g1 = f12[2 * k], g2 = f12[2 * k + 1];
        int32_t h_ax = -1, h_xb = -1;
        for (int i = 0; i < 3; i++) {
            if (t->tri[3 * g1 + i] == c->a) h_ax = 3 * g1 + i;
            if (t->tri[3 * g2 + i] == c->x) h_xb = 3 * g2 + i;
        }
        double l_ax = t->len[h_ax], l_xb = t->len[h_xb];
        int32_t tw_ax = t->twin[h_ax], tw_xb = t->twin[h_xb];
        int32_t g = 3 * g1;
        t->tri[g] = c->a; t->tri[g + 1] = c->x; t->tri[g + 2] = c->b;
        t->len[g] = l_ax; t->len[g + 1] = l_xb;
        t->len[g + 2] = sqrt(l_ax * l_ax + l_xb * l_xb - l_ax * l_xb); /* 60 degrees at x */
        t->twin[g] = tw_ax; t->twin[g + 1] = tw_xb; t->twin[g + 2] = -1;
        if (tw_ax >= 0) t->twin[tw_ax] = g;
        if (tw_xb >= 0) t->twin[tw_xb] = g + 1;
        map[g2] = -1;
    }
    int32_t nf2 = 0;
    for (size_t f = 0; f < nf; f++) map[f] = map[f] < 0 ? -1 : nf2++;
    for (size_t f = 0; f < nf; f++) {
        if (map[f] < 0) continue;
        for (int i = 0; i < 3; i++) {
            int32_t h = 3 * (int32_t)f + i, g = 3 * map[f] + i, tw = t->twin[h];
            t->tri[g] = t->tri[h];
            t->len[g] = t->len[h];
            t->twin[g] = (tw >= 0 && map[tw / 3] >= 0) ? 3 * map[tw / 3] + tw % 3 : -1;
        }
    }
    t->nf = nf2;
    if (n) { *out = cuts; cuts = NULL; }
    *n_out = n;
    goto done;
nomem:
    st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory looking for sharp boundary vertices");
done:
    free(cnt); free(face); free(ka); free(map); free(sum); free(on_bdy); free(cuts); free(f12);
    return st;
}

/* One output face: its vertices and its 3D triangle in a local frame (x
 * along the first edge: (0,0), (l1,0), (x2,y2), cm_triangle_frame). */
typedef struct place_face {
    int32_t v[3];
    double l1, x2, y2;
} place_face;

/* Conformal (MIPS) energy |J|_F^2 / det J of the map from the face's 3D
 * triangle to its UV triangle: 2 when conformal, +inf when not positive. */
static double mips(const place_face *f, const double *uv)
{
    const double *u0 = uv + 2 * (size_t)f->v[0], *u1 = uv + 2 * (size_t)f->v[1],
                 *u2 = uv + 2 * (size_t)f->v[2];
    if (!(f->y2 > 0)) return INFINITY;
    double ax = u1[0] - u0[0], ay = u1[1] - u0[1], bx = u2[0] - u0[0], by = u2[1] - u0[1];
    double det = (ax * by - ay * bx) / (f->l1 * f->y2);
    if (!(det > 0)) return INFINITY;
    double j11 = ax / f->l1, j21 = ay / f->l1;
    double j12 = (bx - ax * f->x2 / f->l1) / f->y2, j22 = (by - ay * f->x2 / f->l1) / f->y2;
    return (j11 * j11 + j12 * j12 + j21 * j21 + j22 * j22) / det;
}

static void position3(const cm_tri *t, const double *pos, int32_t v, double out[3])
{
    if (v < t->nv_input) {
        memcpy(out, pos + 3 * (size_t)v, 3 * sizeof *out);
        return;
    }
    const double *a = pos + 3 * (size_t)t->split_a[v], *b = pos + 3 * (size_t)t->split_b[v];
    double s = t->split_t[v];
    for (int k = 0; k < 3; k++) out[k] = (1 - s) * a[k] + s * b[k];
}

static void face_frame(const cm_tri *t, const double *pos, const int32_t *q, place_face *f)
{
    double p[3][3], area2;
    memcpy(f->v, q, sizeof f->v);
    for (int i = 0; i < 3; i++) position3(t, pos, q[i], p[i]);
    if (!cm_triangle_frame(p[0], p[1], p[2], &f->l1, &f->x2, &f->y2, &area2))
        f->l1 = 1, f->x2 = 0, f->y2 = 0; /* degenerate: mips() says +inf */
}

/* Energy of v's faces with v at a + s (b - a) (written into uv). */
static double energy_at(const place_face *fs, int nfs, const cm_ear_cut *c, double s, double *uv)
{
    for (int k = 0; k < 2; k++)
        uv[2 * (size_t)c->v + k] = uv[2 * (size_t)c->a + k] + s * (uv[2 * (size_t)c->b + k] - uv[2 * (size_t)c->a + k]);
    double e = 0;
    for (int i = 0; i < nfs; i++) e += mips(&fs[i], uv);
    return e;
}

void cm_ears_place(const cm_tri *t, const int32_t *tri, int32_t nf, const double *pos,
                   const cm_ear_cut *cuts, int32_t n, double *uv)
{
    if (n <= 0) return;
    int32_t *which = malloc((size_t)t->nv * sizeof *which);
    place_face *fs = calloc(2 * (size_t)n, sizeof *fs);
    int *nfs = calloc((size_t)n, sizeof *nfs);
    if (which && fs && nfs) {
        for (int32_t v = 0; v < t->nv; v++) which[v] = -1;
        for (int32_t k = 0; k < n; k++) which[cuts[k].v] = k;
        for (int32_t f = 0; f < nf; f++)
            for (int i = 0; i < 3; i++) {
                int32_t k = which[tri[3 * (size_t)f + i]];
                if (k >= 0 && nfs[k] < 2) face_frame(t, pos, tri + 3 * (size_t)f, &fs[2 * (size_t)k + nfs[k]++]);
            }
    }
    for (int32_t k = 0; k < n; k++) {
        const cm_ear_cut *c = &cuts[k];
        double best = 0.5;
        if (fs && nfs) {
            const place_face *f = fs + 2 * (size_t)k;
            /* A grid of 32, then golden sections around its best: the
             * energy is a barrier where either face degenerates. */
            double be = INFINITY;
            for (int i = 0; i < 32; i++) {
                double s = (i + 0.5) / 32, e = energy_at(f, nfs[k], c, s, uv);
                if (e < be) { be = e; best = s; }
            }
            if (isfinite(be)) {
                double lo = fmax(best - 1.0 / 32, 1e-9), hi = fmin(best + 1.0 / 32, 1 - 1e-9);
                const double g = 0.5 * (sqrt(5.0) - 1);
                double s1 = hi - g * (hi - lo), s2 = lo + g * (hi - lo);
                double e1 = energy_at(f, nfs[k], c, s1, uv), e2 = energy_at(f, nfs[k], c, s2, uv);
                for (int it = 0; it < 40; it++) {
                    if (e1 < e2) { hi = s2; s2 = s1; e2 = e1; s1 = hi - g * (hi - lo); e1 = energy_at(f, nfs[k], c, s1, uv); }
                    else { lo = s1; s1 = s2; e1 = e2; s2 = lo + g * (hi - lo); e2 = energy_at(f, nfs[k], c, s2, uv); }
                }
                double sm = 0.5 * (lo + hi), em = energy_at(f, nfs[k], c, sm, uv);
                if (em < be) best = sm;
            }
        }
        energy_at(NULL, 0, c, best, uv); /* write the best */
    }
    free(which); free(fs); free(nfs);
}
