/* test_pack.c - tests of core/atlas/pack.c, charts placed in [0,1]^2 at one
 * texel density by their outlines: a single rectangle fills the square up to
 * the padding with its aspect kept and turned to its own axes; random
 * rectangles and random star-shaped polygons of very different sizes and
 * densities land inside the padded square, at least the padding apart
 * (measured here by brute force over the outlines of every pair of charts),
 * rotated without mirrors, at one density, with the reported efficiency and
 * gaps; L-shaped charts interlock (the packing beats the charts' own box
 * fill, which no box packer can); points, repeated points and segments get
 * padded footprints; the same input gives the same bytes; a texel density
 * that does not fit one square is refused naming it, or spreads over pages
 * side by side when max_pages allows; bad input is refused naming the
 * chart; 2,000 small charts are packed (the time is printed). */
#include "pack.h"
#include "circlemap_error.h"
#include "testlib.h"
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct charts {
    int32_t n;
    cm_pack_chart *c;
    double *uv;      /* all charts' points, chart i from uv_at[i] */
    int32_t *tri;
    size_t *uv_at, *tri_at;
    size_t nuv, ntri, cap_uv, cap_tri;
} charts;

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static double rnd(void) /* [0, 1), xorshift64* */
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 2685821657736338717ull) >> 11) * 0x1.0p-53;
}
static double log_uniform(double lo, double hi) { return lo * pow(hi / lo, rnd()); }

static void charts_init(charts *s, int32_t cap)
{
    memset(s, 0, sizeof *s);
    s->c = calloc((size_t)cap, sizeof *s->c);
    s->uv_at = calloc((size_t)cap, sizeof *s->uv_at);
    s->tri_at = calloc((size_t)cap, sizeof *s->tri_at);
    s->cap_uv = 1024;
    s->cap_tri = 1024;
    s->uv = malloc(2 * s->cap_uv * sizeof(double));
    s->tri = malloc(3 * s->cap_tri * sizeof(int32_t));
}

static void charts_free(charts *s)
{
    free(s->c);
    free(s->uv_at);
    free(s->tri_at);
    free(s->uv);
    free(s->tri);
}

/* Append a chart (points copied); area3d = its UV area times f^2, or a given
 * area when f < 0 (then -f is the area). Pointers are fixed by charts_done. */
static void add_chart(charts *s, const double *uv, int32_t m, const int32_t *tri, int32_t nt,
                      double f)
{
    while (s->nuv + (size_t)m > s->cap_uv) {
        s->cap_uv *= 2;
        s->uv = realloc(s->uv, 2 * s->cap_uv * sizeof(double));
    }
    while (s->ntri + (size_t)nt > s->cap_tri) {
        s->cap_tri *= 2;
        s->tri = realloc(s->tri, 3 * s->cap_tri * sizeof(int32_t));
    }
    memcpy(s->uv + 2 * s->nuv, uv, 2 * (size_t)m * sizeof(double));
    if (nt) memcpy(s->tri + 3 * s->ntri, tri, 3 * (size_t)nt * sizeof(int32_t));
    double a = 0;
    for (int32_t t = 0; t < nt; t++) {
        const double *p = uv + 2 * tri[3 * t], *q = uv + 2 * tri[3 * t + 1],
                     *r = uv + 2 * tri[3 * t + 2];
        a += 0.5 * fabs((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]));
    }
    cm_pack_chart *c = &s->c[s->n];
    c->n_uv = m;
    c->n_tri = nt;
    c->area3d = f < 0 ? -f : a * f * f;
    s->uv_at[s->n] = s->nuv;
    s->tri_at[s->n] = s->ntri;
    s->nuv += (size_t)m;
    s->ntri += (size_t)nt;
    s->n++;
}

static void charts_done(charts *s)
{
    for (int32_t i = 0; i < s->n; i++) {
        s->c[i].uv = s->uv + 2 * s->uv_at[i];
        s->c[i].tri = s->c[i].n_tri ? s->tri + 3 * s->tri_at[i] : NULL;
    }
}

/* A w x h rectangle turned by angle about its corner, moved to (ox, oy). */
static void add_rect(charts *s, double w, double h, double angle, double ox, double oy, double f)
{
    double c = cos(angle), sn = sin(angle), p[4][2] = {{0, 0}, {w, 0}, {w, h}, {0, h}}, uv[8];
    for (int k = 0; k < 4; k++) {
        uv[2 * k] = ox + c * p[k][0] - sn * p[k][1];
        uv[2 * k + 1] = oy + sn * p[k][0] + c * p[k][1];
    }
    const int32_t tri[6] = {0, 1, 2, 0, 2, 3};
    add_chart(s, uv, 4, tri, 2, f);
}

/* A random star-shaped polygon: k in [5, 16] vertices round a centre at
 * random angles and radii in [0.3, 1] * size, squeezed in x by up to 5 and
 * turned at random; a triangle fan from the centre (point 0). */
static void add_star(charts *s, double size, double f)
{
    int32_t k = 5 + (int32_t)(rnd() * 12);
    double uv[2 * 17], ang[16], sum = 0, squeeze = 0.2 + 0.8 * rnd(), turn = 2 * M_PI * rnd();
    double ox = 10 * rnd() - 5, oy = 10 * rnd() - 5;
    int32_t tri[3 * 16];
    for (int32_t j = 0; j < k; j++) sum += (ang[j] = 0.2 + rnd());
    uv[0] = ox;
    uv[1] = oy;
    double a = 0;
    for (int32_t j = 0; j < k; j++) {
        double r = size * (0.3 + 0.7 * rnd()), x = squeeze * r * cos(a), y = r * sin(a);
        uv[2 + 2 * j] = ox + cos(turn) * x - sin(turn) * y;
        uv[3 + 2 * j] = oy + sin(turn) * x + cos(turn) * y;
        a += 2 * M_PI * ang[j] / sum;
        tri[3 * j] = 0;
        tri[3 * j + 1] = 1 + j;
        tri[3 * j + 2] = 1 + (j + 1) % k;
    }
    add_chart(s, uv, k + 1, tri, k, f);
}

static double signed_area(const double *p, const double *q, const double *r)
{
    return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
}

static double point_seg(const double *p, const double *a, const double *b)
{
    double dx = b[0] - a[0], dy = b[1] - a[1], l2 = dx * dx + dy * dy;
    double t = l2 > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2 : 0;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    return hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
}

static double seg_seg(const double *a, const double *b, const double *c, const double *d)
{
    double o1 = signed_area(a, b, c), o2 = signed_area(a, b, d);
    double o3 = signed_area(c, d, a), o4 = signed_area(c, d, b);
    if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0)))
        return 0;
    return fmin(fmin(point_seg(a, c, d), point_seg(b, c, d)),
                fmin(point_seg(c, a, b), point_seg(d, a, b)));
}

typedef struct expect {
    int res;
    double pad;
    double area_tol;   /* relative, UV area over 3D area; 0: 1e-9 */
} expect;

/* Outline segments (edges of one triangle; every point of a chart without
 * triangles as a zero-length segment) of the transformed chart. */
static int32_t outline(const cm_pack_chart *c, const double *uv, double *seg)
{
    int32_t m = 0;
    for (int32_t t = 0; t < c->n_tri; t++)
        for (int e = 0; e < 3; e++) {
            int32_t a = c->tri[3 * t + e], b = c->tri[3 * t + (e + 1) % 3], uses = 0;
            for (int32_t u = 0; u < c->n_tri; u++)
                for (int f = 0; f < 3; f++) {
                    int32_t x = c->tri[3 * u + f], y = c->tri[3 * u + (f + 1) % 3];
                    uses += (x == a && y == b) || (x == b && y == a);
                }
            if (uses % 2 == 1 || a == b) {
                double *s = seg + 4 * m++;
                s[0] = uv[2 * a]; s[1] = uv[2 * a + 1]; s[2] = uv[2 * b]; s[3] = uv[2 * b + 1];
            }
        }
    if (c->n_tri == 0)
        for (int32_t v = 0; v < c->n_uv; v++) {
            double *s = seg + 4 * m++;
            s[0] = s[2] = uv[2 * v];
            s[1] = s[3] = uv[2 * v + 1];
        }
    return m;
}

/* Everything the packer promises, checked from the transformed points; the
 * gap by brute force over all pairs of outline segments when there are at
 * most max_brute charts. */
static void check_layout(const charts *s, const cm_pack_transform *tr, const cm_pack_report *r,
                         expect e)
{
    enum { max_brute = 400 };
    double eff = 0, border = INFINITY, density = r->texels_per_unit / e.res;
    int32_t outside = 0, mirrored = 0, off_density = 0, unscaled = 0, pages = 0;
    double **seg = calloc((size_t)s->n, sizeof *seg);
    int32_t *nseg = calloc((size_t)s->n, sizeof *nseg);
    for (int32_t i = 0; i < s->n; i++) {
        const cm_pack_chart *c = &s->c[i];
        double *uv = malloc(2 * (size_t)c->n_uv * sizeof(double));
        cm_pack_apply(&tr[i], c->uv, c->n_uv, uv);
        if (!(tr[i].scale > 0) || fabs(tr[i].c * tr[i].c + tr[i].s * tr[i].s - 1) > 1e-12)
            mirrored++;
        if (tr[i].page + 1 > pages) pages = tr[i].page + 1;
        for (int32_t j = 0; j < c->n_uv; j++) {
            double x = uv[2 * j] - tr[i].page, y = uv[2 * j + 1];
            if (!(x >= 0 && x <= 1 && y >= 0 && y <= 1)) outside++;
            border = fmin(border, fmin(fmin(x, y), fmin(1 - x, 1 - y)));
        }
        double a = 0, a0 = 0;
        for (int32_t t = 0; t < c->n_tri; t++) {
            const int32_t *f = c->tri + 3 * t;
            double sa = signed_area(uv + 2 * f[0], uv + 2 * f[1], uv + 2 * f[2]);
            double s0 = signed_area(c->uv + 2 * f[0], c->uv + 2 * f[1], c->uv + 2 * f[2]);
            if ((sa > 0 && s0 < 0) || (sa < 0 && s0 > 0)) mirrored++;
            a += 0.5 * fabs(sa);
            a0 += 0.5 * fabs(s0);
        }
        eff += a;
        if (a0 > 0 && c->area3d > 0) {
            if (fabs(a / c->area3d / (density * density) - 1) > (e.area_tol > 0 ? e.area_tol : 1e-9))
                off_density++;
        } else {
            unscaled++;
        }
        if (s->n <= max_brute) {
            seg[i] = malloc((12 * (size_t)c->n_tri + 4 * (size_t)c->n_uv + 4) * sizeof(double));
            nseg[i] = outline(c, uv, seg[i]);
        }
        free(uv);
    }
    CHECK_EQ_INT(outside, 0);
    CHECK_EQ_INT(mirrored, 0);
    CHECK_EQ_INT(off_density, 0);
    CHECK_EQ_INT(unscaled, r->unscaled_charts);
    CHECK_EQ_INT(r->charts, s->n);
    CHECK_EQ_INT(r->pages, pages);
    CHECK(border * e.res >= e.pad);
    CHECK(r->min_gap_texels >= e.pad);
    CHECK(r->min_border_texels >= e.pad);
    CHECK_NEAR(r->min_border_texels, border * e.res, 1e-9);
    CHECK_NEAR(r->efficiency, eff / pages, 1e-12);
    CHECK(r->efficiency <= 1);
    if (s->n <= max_brute) {
        double gap = INFINITY;
        for (int32_t i = 0; i < s->n; i++)
            for (int32_t j = i + 1; j < s->n; j++)
                for (int32_t p = 0; p < nseg[i]; p++)
                    for (int32_t q = 0; q < nseg[j]; q++) {
                        const double *a = seg[i] + 4 * p, *b = seg[j] + 4 * q;
                        gap = fmin(gap, seg_seg(a, a + 2, b, b + 2));
                    }
        gap *= e.res;
        CHECK(gap >= e.pad);
        if (s->n > 1) CHECK_NEAR(r->min_gap_texels, fmin(gap, PACK_GAP_HORIZON * e.pad), 1e-9);
        else CHECK(isinf(r->min_gap_texels));
    }
    for (int32_t i = 0; i < s->n; i++) free(seg[i]);
    free(seg);
    free(nseg);
}

/* Pack, check, pack again and compare the bytes. */
static cm_status pack_checked(const charts *s, const cm_pack_options *o, expect e,
                              cm_pack_transform *tr, cm_pack_report *r)
{
    cm_error err;
    cm_status st = cm_pack_charts(s->c, s->n, o, tr, r, &err);
    CHECK_EQ_INT(st, CM_OK);
    if (st != CM_OK) {
        fprintf(stderr, "pack: %s\n", err.message);
        return st;
    }
    check_layout(s, tr, r, e);
    cm_pack_transform *tr2 = malloc((size_t)s->n * sizeof *tr2);
    cm_pack_report r2;
    CHECK_EQ_INT(cm_pack_charts(s->c, s->n, o, tr2, &r2, NULL), CM_OK);
    CHECK(memcmp(tr, tr2, (size_t)s->n * sizeof *tr2) == 0);
    CHECK(memcmp(r, &r2, sizeof r2) == 0);
    free(tr2);
    return st;
}

/* A 3 x 1 rectangle (density 2) tilted by 0.5 rad: it is turned back to its
 * axes and fills the square's width up to the padding (within the cells its
 * outline touches and the search's 0.3%), aspect 3. Without rotation its
 * tilted bounding box fills the square instead. */
static void test_one_chart(void)
{
    charts s;
    charts_init(&s, 1);
    add_rect(&s, 3, 1, 0.5, 10, -4, 2);
    charts_done(&s);
    cm_pack_transform tr;
    cm_pack_report r;
    const double side = 1 - 4.0 / 1024;
    cm_pack_options quarter = {.rotation = CM_PACK_ROTATE_QUARTER};
    double eff_quarter = 0;
    if (pack_checked(&s, &quarter, (expect){.res = 1024, .pad = 2}, &tr, &r) == CM_OK) {
        double uv[8];
        cm_pack_apply(&tr, s.c[0].uv, 4, uv);
        double x0 = fmin(fmin(uv[0], uv[2]), fmin(uv[4], uv[6]));
        double x1 = fmax(fmax(uv[0], uv[2]), fmax(uv[4], uv[6]));
        double y0 = fmin(fmin(uv[1], uv[3]), fmin(uv[5], uv[7]));
        double y1 = fmax(fmax(uv[1], uv[3]), fmax(uv[5], uv[7]));
        double w = x1 - x0, h = y1 - y0;
        CHECK(fmax(w, h) <= side && fmax(w, h) >= 0.99 * (side - 2.0 / 1024));
        CHECK_NEAR(fmax(w, h) / fmin(w, h), 3, 1e-9);
        CHECK_NEAR(r.texels_per_unit, fmax(w, h) * 1024 / 6, 1e-6 * r.texels_per_unit);
        CHECK_NEAR(r.efficiency, w * h, 1e-12);
        eff_quarter = r.efficiency;
        CHECK_EQ_INT(r.unscaled_charts, 0);
        CHECK_EQ_INT(r.first_unscaled, -1);
    }
    /* Free turns stand it on its diagonal: its box's larger side is then
     * 2 sqrt 2 instead of 3, the square holds it larger. */
    if (pack_checked(&s, NULL, (expect){.res = 1024, .pad = 2}, &tr, &r) == CM_OK) {
        double uv[8];
        cm_pack_apply(&tr, s.c[0].uv, 4, uv);
        double w = fmax(fmax(uv[0], uv[2]), fmax(uv[4], uv[6])) - fmin(fmin(uv[0], uv[2]), fmin(uv[4], uv[6]));
        double h = fmax(fmax(uv[1], uv[3]), fmax(uv[5], uv[7])) - fmin(fmin(uv[1], uv[3]), fmin(uv[5], uv[7]));
        CHECK_NEAR(w / h, 1, 1e-9);
        CHECK(r.efficiency > 1.1 * eff_quarter);
    }
    cm_pack_options o = {.rotation = CM_PACK_ROTATE_NONE, .resolution = 512, .padding = 5};
    if (pack_checked(&s, &o, (expect){.res = 512, .pad = 5}, &tr, &r) == CM_OK) {
        CHECK(tr.c == 1 && tr.s == 0);
        CHECK_EQ_INT(r.turned, 0);
        double bw = 3 * cos(0.5) + sin(0.5), bh = 3 * sin(0.5) + cos(0.5);
        double got = tr.scale * fmax(bw, bh);
        CHECK(got <= 1 - 10.0 / 512 && got >= 0.99 * (1 - 12.0 / 512));
    }
    charts_free(&s);
}

/* n random charts: rectangles with sides and densities over three and two
 * decades, stars over three decades, in random order. */
static void make_random(charts *s, int32_t n, double smin, double smax)
{
    charts_init(s, n);
    for (int32_t i = 0; i < n; i++) {
        double f = log_uniform(0.1, 10);
        if (rnd() < 0.5)
            add_rect(s, log_uniform(smin, smax), log_uniform(smin, smax), 2 * M_PI * rnd(),
                     100 * rnd() - 50, 100 * rnd() - 50, f);
        else
            add_star(s, log_uniform(smin, smax), f);
    }
    charts_done(s);
}

static void test_random(void)
{
    charts s;
    make_random(&s, 300, 1e-3, 1);
    cm_pack_transform *tr = malloc((size_t)s.n * sizeof *tr);
    cm_pack_report r;
    pack_checked(&s, NULL, (expect){.res = 1024, .pad = 2}, tr, &r);
    printf("random 300: %.4g texels/unit, efficiency %.3f, gaps %.4g / border %.4g texels, "
           "%d turned, %d trials\n", r.texels_per_unit, r.efficiency, r.min_gap_texels,
           r.min_border_texels, (int)r.turned, (int)r.trials);
    cm_pack_options o = {.resolution = 4096, .padding = 3.5};
    pack_checked(&s, &o, (expect){.res = 4096, .pad = 3.5}, tr, &r);
    o.rotation = CM_PACK_ROTATE_NONE;
    pack_checked(&s, &o, (expect){.res = 4096, .pad = 3.5}, tr, &r);
    int32_t identity = 0;
    for (int32_t i = 0; i < s.n; i++) identity += tr[i].c == 1 && tr[i].s == 0;
    CHECK_EQ_INT(identity, s.n);
    free(tr);
    charts_free(&s);

    /* Charts 1e7 from their origin: the padding holds in spite of the
     * rounding of scale * R * uv + t; that rounding, about 1e-16 of 1e7 over
     * sides down to 0.01, is what is left of the areas' agreement. */
    charts_init(&s, 40);
    for (int32_t i = 0; i < 40; i++)
        add_rect(&s, log_uniform(0.01, 1), log_uniform(0.01, 1), rnd(), 1e7 * rnd(),
                 -1e7 * rnd(), 1);
    charts_done(&s);
    tr = malloc((size_t)s.n * sizeof *tr);
    pack_checked(&s, NULL, (expect){.res = 1024, .pad = 2, .area_tol = 1e-6}, tr, &r);
    free(tr);
    charts_free(&s);
}

/* A single point, five equal points with a zero-area triangle, a segment
 * and a chart without triangles among ordinary charts: padded boxes all. */
static void test_degenerate(void)
{
    charts s;
    charts_init(&s, 12);
    for (int32_t i = 0; i < 4; i++) add_star(&s, 0.5, 1);
    const double point[2] = {3, 4}, same[10] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
    const double seg[6] = {0, 0, 1, 2, 2, 4}, cloud[8] = {0, 0, 1, 0, 1, 1, 0, 1};
    const int32_t t_same[3] = {0, 1, 2}, t_seg[3] = {0, 1, 2};
    add_chart(&s, point, 1, NULL, 0, 1);
    add_chart(&s, same, 5, t_same, 1, -1.0);
    add_chart(&s, seg, 3, t_seg, 1, -2.0);
    add_chart(&s, cloud, 4, NULL, 0, 1);
    for (int32_t i = 0; i < 4; i++) add_rect(&s, 0.1, 0.3, 0.2, 0, 0, 1);
    charts_done(&s);
    cm_pack_transform tr[12];
    cm_pack_report r;
    if (pack_checked(&s, NULL, (expect){.res = 1024, .pad = 2}, tr, &r) == CM_OK) {
        CHECK_EQ_INT(r.unscaled_charts, 4);
        CHECK_EQ_INT(r.first_unscaled, 4);
        CHECK(tr[4].scale > 0 && tr[5].scale > 0); /* scaled by the global scale only */
        CHECK_NEAR(tr[4].scale, r.texels_per_unit / 1024, 1e-12 * tr[4].scale);
    }
    charts_free(&s);

    /* Only points: 50 of them fit; 1000 do not fit 64 texels with padding 2. */
    charts_init(&s, 1000);
    for (int32_t i = 0; i < 1000; i++) {
        double p[2] = {rnd(), rnd()};
        add_chart(&s, p, 1, NULL, 0, 1);
    }
    charts_done(&s);
    cm_pack_transform *many = malloc(1000 * sizeof *many);
    int32_t n = s.n;
    s.n = 50;
    pack_checked(&s, NULL, (expect){.res = 1024, .pad = 2}, many, &r);
    s.n = n;
    cm_pack_options o = {.resolution = 64};
    cm_error err;
    CHECK_EQ_INT(cm_pack_charts(s.c, s.n, &o, many, &r, &err), CM_ERR_BAD_OPTION);
    CHECK(strstr(err.message, "padding") != NULL);
    free(many);
    charts_free(&s);
}

/* Half the density that fits is kept as given; 1.5 times is refused with a
 * message naming texel_density, and the outputs are untouched. */
static void test_density(void)
{
    charts s;
    make_random(&s, 60, 0.01, 1);
    cm_pack_transform *tr = malloc((size_t)s.n * sizeof *tr);
    cm_pack_report r, r2;
    if (pack_checked(&s, NULL, (expect){.res = 1024, .pad = 2}, tr, &r) == CM_OK) {
        cm_pack_options o = {.texel_density = 0.5 * r.texels_per_unit};
        if (pack_checked(&s, &o, (expect){.res = 1024, .pad = 2}, tr, &r2) == CM_OK) {
            CHECK_NEAR(r2.texels_per_unit, o.texel_density, 1e-12 * o.texel_density);
            CHECK_NEAR(r2.efficiency, 0.25 * r.efficiency, 1e-9);
        }
        o.texel_density = 1.5 * r.texels_per_unit;
        memset(tr, 0x5a, (size_t)s.n * sizeof *tr);
        memset(&r2, 0x5a, sizeof r2);
        cm_error err;
        CHECK_EQ_INT(cm_pack_charts(s.c, s.n, &o, tr, &r2, &err), CM_ERR_BAD_OPTION);
        CHECK(strstr(err.message, "texel_density") != NULL);
        printf("refused: %s\n", err.message);
        unsigned char *p = (unsigned char *)tr, *q = (unsigned char *)&r2;
        int32_t touched = 0;
        for (size_t b = 0; b < (size_t)s.n * sizeof *tr; b++) touched += p[b] != 0x5a;
        for (size_t b = 0; b < sizeof r2; b++) touched += q[b] != 0x5a;
        CHECK_EQ_INT(touched, 0);
    }
    free(tr);
    charts_free(&s);
}

/* 60 L-shaped charts (a unit square without its upper right 0.7 x 0.7:
 * 0.51 of their box) of sizes within a factor 3: an L fits in the bay of
 * another, so the packing beats the box fill 0.51, which no packing of the
 * boxes can; without turns it still must. Quarter turns give the same
 * gaps guarantee. */
static void test_interlock(void)
{
    charts s;
    charts_init(&s, 60);
    for (int32_t i = 0; i < 60; i++) {
        double z = log_uniform(1, 3);
        const double L[12] = {0, 0, z, 0, z, 0.3 * z, 0.3 * z, 0.3 * z, 0.3 * z, z, 0, z};
        const int32_t t[12] = {0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5};
        add_chart(&s, L, 6, t, 4, 1);
    }
    charts_done(&s);
    cm_pack_transform tr[60];
    cm_pack_report r;
    const cm_pack_rotation modes[3] = {CM_PACK_ROTATE_FREE, CM_PACK_ROTATE_QUARTER,
                                       CM_PACK_ROTATE_NONE};
    for (int m = 0; m < 3; m++) {
        cm_pack_options o = {.rotation = modes[m]};
        if (pack_checked(&s, &o, (expect){.res = 1024, .pad = 2}, tr, &r) != CM_OK) continue;
        printf("L shapes, rotation %d: efficiency %.3f, %d turned, %d trials\n", m,
               r.efficiency, (int)r.turned, (int)r.trials);
        CHECK(r.efficiency > 0.51);
        if (modes[m] == CM_PACK_ROTATE_QUARTER)
            for (int32_t i = 0; i < s.n; i++) CHECK(fabs(tr[i].c * tr[i].s) < 1e-12);
    }
    charts_free(&s);
}

/* Charts of s whose up direction points exactly along +v under tr. */
static int32_t count_upright(const charts *s, const cm_pack_transform *tr)
{
    int32_t up = 0;
    for (int32_t i = 0; i < s->n; i++) {
        double ux = s->c[i].up[0], uy = s->c[i].up[1], l = hypot(ux, uy);
        if (!(l > 0)) continue;
        double x = tr[i].c * ux - tr[i].s * uy, y = tr[i].s * ux + tr[i].c * uy;
        if (fabs(x) <= 1e-12 * l && y > 0) up++;
    }
    return up;
}

/* orient_up, "where it costs little": the charts counted upright point
 * their up along +v (and every other promise holds), the packing is within
 * PACK_UP_COST (0.02) of the free packing's efficiency or, if no chart could
 * be held upright at that cost, the free packing itself (0 upright). Charts
 * whose upright turn costs nothing (squares already upright) are all held
 * upright. */
static void test_orient_up(void)
{
    charts s;
    make_random(&s, 40, 0.05, 1);
    for (int32_t i = 0; i < s.n; i += 2) {
        double a = 2 * M_PI * rnd();
        s.c[i].up[0] = cos(a) * (0.5 + rnd());
        s.c[i].up[1] = sin(a) * (0.5 + rnd());
    }
    cm_pack_transform *tr = malloc((size_t)s.n * sizeof *tr);
    cm_pack_report r, rf;
    cm_pack_options o = {.orient_up = 1}, f = {0};
    if (pack_checked(&s, &f, (expect){.res = 1024, .pad = 2}, tr, &rf) == CM_OK &&
        pack_checked(&s, &o, (expect){.res = 1024, .pad = 2}, tr, &r) == CM_OK) {
        int32_t up = count_upright(&s, tr);
        CHECK(up >= r.upright);
        CHECK(r.upright <= (s.n + 1) / 2);
        CHECK(r.upright == 0 ? r.efficiency == rf.efficiency : r.efficiency >= rf.efficiency - 0.02 - 1e-12);
        printf("orient up, random charts: %d of %d upright, efficiency %.3f (free %.3f), %d trials\n",
               (int)r.upright, (int)(s.n + 1) / 2, r.efficiency, rf.efficiency, (int)r.trials);
    }
    charts_free(&s);
    /* 30 equal squares, upright in their own frame: holding them costs nothing */
    charts q;
    charts_init(&q, 30);
    for (int32_t i = 0; i < 30; i++) {
        add_rect(&q, 1, 1, 0, 0, 0, 1);
        q.c[i].up[0] = 0;
        q.c[i].up[1] = 1;
    }
    charts_done(&q);
    if (pack_checked(&q, &o, (expect){.res = 1024, .pad = 2}, tr, &r) == CM_OK) {
        CHECK_EQ_INT(r.upright, 30);
        CHECK_EQ_INT(count_upright(&q, tr), 30);
        printf("orient up, squares: %d upright, efficiency %.3f\n", (int)r.upright, r.efficiency);
    }
    free(tr);
    charts_free(&q);
}

/* A density twice the one that fits one square spreads over pages side
 * by side when max_pages allows (each page checked like the first), is
 * refused with one page, and max_pages without a density is refused. */
static void test_pages(void)
{
    charts s;
    charts_init(&s, 200);
    for (int32_t i = 0; i < 200; i++) add_star(&s, log_uniform(0.1, 0.3), 1);
    charts_done(&s);
    cm_pack_transform *tr = malloc((size_t)s.n * sizeof *tr);
    cm_pack_report r, r2;
    if (pack_checked(&s, NULL, (expect){.res = 1024, .pad = 2}, tr, &r) == CM_OK) {
        cm_pack_options o = {.texel_density = 2 * r.texels_per_unit, .max_pages = 8};
        if (pack_checked(&s, &o, (expect){.res = 1024, .pad = 2}, tr, &r2) == CM_OK) {
            printf("pages: %d at 1.5 x the density, efficiency %.3f\n", (int)r2.pages,
                   r2.efficiency);
            CHECK(r2.pages >= 4 && r2.pages <= 8);
        }
        o.max_pages = 1;
        cm_error err;
        CHECK_EQ_INT(cm_pack_charts(s.c, s.n, &o, tr, &r2, &err), CM_ERR_BAD_OPTION);
        o = (cm_pack_options){.max_pages = 2};
        CHECK_EQ_INT(cm_pack_charts(s.c, s.n, &o, tr, &r2, &err), CM_ERR_BAD_OPTION);
        CHECK(strstr(err.message, "max_pages") != NULL);
    }
    free(tr);
    charts_free(&s);
}

static void test_errors(void)
{
    charts s;
    charts_init(&s, 3);
    add_star(&s, 1, 1);
    add_star(&s, 1, 1);
    add_star(&s, 1, 1);
    charts_done(&s);
    cm_pack_transform tr[3];
    cm_error err;
    CHECK_EQ_INT(cm_pack_charts(s.c, 0, NULL, tr, NULL, &err), CM_ERR_EMPTY);
    CHECK_EQ_INT(cm_pack_charts(NULL, 3, NULL, tr, NULL, &err), CM_ERR_BAD_OPTION);
    cm_pack_options o = {.padding = -1};
    CHECK_EQ_INT(cm_pack_charts(s.c, 3, &o, tr, NULL, &err), CM_ERR_BAD_OPTION);
    CHECK(strstr(err.message, "padding") != NULL);
    o = (cm_pack_options){.padding = 8, .resolution = 16};
    CHECK_EQ_INT(cm_pack_charts(s.c, 3, &o, tr, NULL, &err), CM_ERR_BAD_OPTION);
    o = (cm_pack_options){.resolution = -3};
    CHECK_EQ_INT(cm_pack_charts(s.c, 3, &o, tr, NULL, &err), CM_ERR_BAD_OPTION);
    o = (cm_pack_options){.texel_density = NAN};
    CHECK_EQ_INT(cm_pack_charts(s.c, 3, &o, tr, NULL, &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(cm_pack_charts(s.c, 3, NULL, tr, NULL, NULL), CM_OK); /* err may be NULL */

    s.tri[3 * (s.tri_at[1] + 2) + 1] = 99;
    CHECK_EQ_INT(cm_pack_charts(s.c, 3, NULL, tr, NULL, &err), CM_ERR_INDEX_RANGE);
    CHECK_EQ_INT(err.index, 1);
    CHECK(strstr(err.message, "chart 1: triangle 2") != NULL);
    s.tri[3 * (s.tri_at[1] + 2) + 1] = 2;
    s.uv[2 * s.uv_at[2] + 3] = NAN;
    CHECK_EQ_INT(cm_pack_charts(s.c, 3, NULL, tr, NULL, &err), CM_ERR_NONFINITE);
    CHECK_EQ_INT(err.index, 2);
    s.uv[2 * s.uv_at[2] + 3] = 0;
    s.c[0].area3d = -1;
    CHECK_EQ_INT(cm_pack_charts(s.c, 3, NULL, tr, NULL, &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(err.index, 0);
    s.c[0].area3d = 1;
    s.c[1].n_uv = 0;
    CHECK_EQ_INT(cm_pack_charts(s.c, 3, NULL, tr, NULL, &err), CM_ERR_EMPTY);
    CHECK_EQ_INT(err.index, 1);
    charts_free(&s);
}

/* 2,000 small charts of sizes within a decade at 2048 texels. */
static void test_many(void)
{
    charts s;
    make_random(&s, 2000, 0.1, 1);
    cm_pack_transform *tr = malloc((size_t)s.n * sizeof *tr);
    cm_pack_report r;
    double t0 = cm_now();
    cm_status st = cm_pack_charts(s.c, s.n, &(cm_pack_options){.resolution = 2048}, tr, &r, NULL);
    double dt = cm_now() - t0;
    CHECK_EQ_INT(st, CM_OK);
    if (st == CM_OK) {
        printf("2000 charts: %.3f s, efficiency %.3f, %.4g texels/unit, %d tests\n", dt,
               r.efficiency, r.texels_per_unit, (int)r.trials);
        check_layout(&s, tr, &r, (expect){.res = 2048, .pad = 2});
        /* Charts within a decade of each other leave far less than half the
         * square empty; a packer below that is broken, not just loose. */
        CHECK(r.efficiency > 0.5);
    }
    free(tr);
    charts_free(&s);
}

int main(void)
{
    test_one_chart();
    test_random();
    test_degenerate();
    test_density();
    test_interlock();
    test_orient_up();
    test_pages();
    test_errors();
    test_many();
    return cm_test_finish("pack");
}
