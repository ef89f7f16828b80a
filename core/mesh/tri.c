/* tri.c - the solver triangulation: allocation, twins, corner angles. */
#include "tri.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

cm_tri *cm_tri_create(int32_t nv, int32_t nf, int32_t cap_v, int32_t cap_f)
{
    cm_tri *t = calloc(1, sizeof *t);
    if (!t) return NULL;
    t->nv = t->nv_input = nv;
    t->nf = nf;
    if (cap_v < nv) cap_v = nv;
    if (cap_f < nf) cap_f = nf;
    if (cm_tri_reserve(t, cap_v, cap_f) != CM_OK) { cm_tri_free(t); return NULL; }
    for (int32_t v = 0; v < cap_v; v++) { t->split_a[v] = t->split_b[v] = -1; t->split_t[v] = 0; }
    return t;
}

cm_status cm_tri_reserve(cm_tri *t, int32_t cap_v, int32_t cap_f)
{
    if (cap_f > t->cap_f) {
        size_t n = 3 * (size_t)cap_f;
        int32_t *tri = realloc(t->tri, n * sizeof *tri);
        if (!tri) return CM_ERR_NOMEM;
        t->tri = tri;
        int32_t *twin = realloc(t->twin, n * sizeof *twin);
        if (!twin) return CM_ERR_NOMEM;
        t->twin = twin;
        double *len = realloc(t->len, n * sizeof *len);
        if (!len) return CM_ERR_NOMEM;
        t->len = len;
        t->cap_f = cap_f;
    }
    if (cap_v > t->cap_v) {
        int32_t *a = realloc(t->split_a, (size_t)cap_v * sizeof *a);
        if (!a) return CM_ERR_NOMEM;
        t->split_a = a;
        int32_t *b = realloc(t->split_b, (size_t)cap_v * sizeof *b);
        if (!b) return CM_ERR_NOMEM;
        t->split_b = b;
        double *s = realloc(t->split_t, (size_t)cap_v * sizeof *s);
        if (!s) return CM_ERR_NOMEM;
        t->split_t = s;
        for (int32_t v = t->cap_v; v < cap_v; v++) { a[v] = b[v] = -1; s[v] = 0; }
        t->cap_v = cap_v;
    }
    return CM_OK;
}

cm_tri *cm_tri_clone(const cm_tri *t)
{
    cm_tri *c = cm_tri_create(t->nv, t->nf, t->cap_v, t->cap_f);
    if (!c) return NULL;
    c->nv_input = t->nv_input;
    memcpy(c->tri, t->tri, 3 * (size_t)t->nf * sizeof *t->tri);
    memcpy(c->twin, t->twin, 3 * (size_t)t->nf * sizeof *t->twin);
    memcpy(c->len, t->len, 3 * (size_t)t->nf * sizeof *t->len);
    memcpy(c->split_a, t->split_a, (size_t)t->nv * sizeof *t->split_a);
    memcpy(c->split_b, t->split_b, (size_t)t->nv * sizeof *t->split_b);
    memcpy(c->split_t, t->split_t, (size_t)t->nv * sizeof *t->split_t);
    return c;
}

void cm_tri_free(cm_tri *t)
{
    if (!t) return;
    free(t->tri);
    free(t->twin);
    free(t->len);
    free(t->split_a);
    free(t->split_b);
    free(t->split_t);
    free(t);
}

/* Sort key for matching halfedges: (min vertex, max vertex). */
typedef struct { int32_t lo, hi, h; } he_key;

static int he_key_cmp(const void *pa, const void *pb)
{
    const he_key *a = pa, *b = pb;
    if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
    if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
    return (a->h > b->h) - (a->h < b->h);
}

cm_status cm_tri_build_twins(cm_tri *t, cm_error *err)
{
    size_t nh = 3 * (size_t)t->nf;
    he_key *k = malloc((nh ? nh : 1) * sizeof *k);
    if (!k) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory building twins");
    for (size_t h = 0; h < nh; h++) {
        int32_t a = t->tri[h], b = t->tri[cm_next((int32_t)h)];
        k[h].lo = a < b ? a : b;
        k[h].hi = a < b ? b : a;
        k[h].h = (int32_t)h;
        t->twin[h] = -1;
    }
    qsort(k, nh, sizeof *k, he_key_cmp);
    for (size_t i = 0; i + 1 < nh; i++) {
        if (k[i].lo == k[i + 1].lo && k[i].hi == k[i + 1].hi) {
            t->twin[k[i].h] = k[i + 1].h;
            t->twin[k[i + 1].h] = k[i].h;
            i++;
        }
    }
    free(k);
    return CM_OK;
}

double cm_angle_from_lengths(double a, double b, double c)
{
    /* Half-angle formula tan(A/2) = sqrt((s-b)(s-c) / (s(s-a))), written with
     * differences that stay accurate for needles (Kahan's ordering is not
     * needed here: the differences below are exact sums of two lengths minus
     * a third, which lose no more than the inputs' own rounding). */
    double sa = (-a + b + c), sb = (a - b + c), sc = (a + b - c), s = (a + b + c);
    if (sb <= 0 || sc <= 0) return 0.0;
    if (sa <= 0) return M_PI;
    return 2.0 * atan(sqrt((sb * sc) / (s * sa)));
}

double cm_tri_corner_angle(const cm_tri *t, int32_t h)
{
    return cm_angle_from_lengths(t->len[h], t->len[cm_next(h)], t->len[cm_prev(h)]);
}

void cm_tri_corner_angles(const cm_tri *t, double *out)
{
    for (int32_t h = 0; h < 3 * t->nf; h++) out[h] = cm_tri_corner_angle(t, h);
}
