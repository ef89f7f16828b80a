/* test_overlap.c - tests of core/atlas/overlap.c: cm_orient2d against exact
 * integer arithmetic (near-degenerate, subnormal and huge inputs, where the
 * naive double formula fails), every touching / overlapping configuration
 * of two triangles, grid meshes (valid, and with a vertex dragged across a
 * neighbour), a random set against a brute-force O(n^2) count, flips, error
 * cases, the seam ratio of a cube cut into a cross, area-ratio percentiles
 * of a map with a known area distortion. */
#include "overlap.h"
#include "circlemap_error.h"
#include "testlib.h"
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* ---- exact reference ----------------------------------------------------- */

/* x = N 2^-56 with |N| < 2^61, or 0 when x is not on that grid (the caller
 * checks *ok). */
static int64_t fixed56(double x, int *ok)
{
    double s = ldexp(x, 56);
    if (!(fabs(s) < 0x1p61) || s != floor(s)) {
        *ok = 0;
        return 0;
    }
    return (int64_t)s;
}

/* Exact sign of det[b - a, c - a] for points on the 2^-56 grid in (-32, 32):
 * differences below 2^62, products below 2^124, all in __int128. */
static int exact_orient(const double *a, const double *b, const double *c)
{
    int ok = 1;
    __int128 ax = fixed56(a[0], &ok), ay = fixed56(a[1], &ok), bx = fixed56(b[0], &ok),
             by = fixed56(b[1], &ok), cx = fixed56(c[0], &ok), cy = fixed56(c[1], &ok);
    if (!ok) {
        fprintf(stderr, "exact_orient: input off the 2^-56 grid\n");
        cm_test_failures++;
        return 2;
    }
    __int128 det = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
    return (det > 0) - (det < 0);
}

static int naive_orient(const double *a, const double *b, const double *c)
{
    double det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    return (det > 0) - (det < 0);
}

/* A small deterministic generator (xorshift64*). */
static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static uint64_t rng_next(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 0x2545f4914f6cdd1dull;
}
static double rng_unit(void) { return (double)(rng_next() >> 11) * 0x1p-53; }
static int rng_int(int n) { return (int)(rng_next() % (uint64_t)n); }

/* Checks cm_orient2d on (a, b, c) against the exact sign, also with every
 * coordinate scaled by powers of two that push the products below the
 * subnormal range or above DBL_MAX (scaling by 2^k is exact here and keeps
 * the sign), and its symmetries. Returns 1 if the naive formula is wrong. */
static int check_orient_case(const double *a, const double *b, const double *c, int *wrong)
{
    int want = exact_orient(a, b, c);
    int got = cm_orient2d(a, b, c);
    if (got != want) (*wrong)++;
    if (cm_orient2d(b, c, a) != want || cm_orient2d(b, a, c) != -want) (*wrong)++;
    static const int scales[] = {-1010, -700, -520, -480, 470, 520, 700, 960};
    for (size_t s = 0; s < sizeof scales / sizeof scales[0]; s++) {
        int k = scales[s];
        double as[2] = {ldexp(a[0], k), ldexp(a[1], k)}, bs[2] = {ldexp(b[0], k), ldexp(b[1], k)},
               cs[2] = {ldexp(c[0], k), ldexp(c[1], k)};
        if (cm_orient2d(as, bs, cs) != want) (*wrong)++;
    }
    return naive_orient(a, b, c) != want;
}

static void test_orient_near_collinear(void)
{
    /* Points near the line y = x: a walks a 256 x 256 patch of ulps around
     * (0.5, 0.5); b, c are exactly on the line. The classic picture of the
     * naive formula's wrong signs. */
    int wrong = 0, naive_wrong = 0, zeros = 0, cases = 0;
    double b[2] = {12, 12}, c[2] = {24, 24};
    for (int i = 0; i < 256; i++)
        for (int j = 0; j < 256; j++) {
            double a[2] = {0.5 + i * 0x1p-53, 0.5 + j * 0x1p-53};
            naive_wrong += check_orient_case(a, b, c, &wrong);
            zeros += exact_orient(a, b, c) == 0;
            cases++;
        }
    CHECK_EQ_INT(wrong, 0);
    CHECK(naive_wrong > 100); /* the test would be pointless otherwise */
    CHECK_EQ_INT(zeros, 256); /* the diagonal i == j */
    printf("near y = x: %d cases, naive formula wrong on %d\n", cases, naive_wrong);

    /* Random near-degenerate triples: b, c random on the 2^-40 grid, a the
     * rounded midpoint (or another rounded point of the line) nudged by a
     * few units in the last place in each coordinate. */
    wrong = 0, naive_wrong = 0;
    int n = 20000, exact_zero = 0;
    for (int t = 0; t < n; t++) {
        double bb[2] = {floor(rng_unit() * 0x1p40) * 0x1p-40 * 8 - 4,
                        floor(rng_unit() * 0x1p40) * 0x1p-40 * 8 - 4};
        double cc[2] = {floor(rng_unit() * 0x1p40) * 0x1p-40 * 8 - 4,
                        floor(rng_unit() * 0x1p40) * 0x1p-40 * 8 - 4};
        double s = rng_unit();
        double a[2] = {bb[0] + s * (cc[0] - bb[0]), bb[1] + s * (cc[1] - bb[1])};
        for (int k = 0; k < 2; k++) {
            int nudge = rng_int(7) - 3;
            for (; nudge > 0; nudge--) a[k] = nextafter(a[k], INFINITY);
            for (; nudge < 0; nudge++) a[k] = nextafter(a[k], -INFINITY);
            /* keep a on the reference grid */
            a[k] = ldexp(nearbyint(ldexp(a[k], 56)), -56);
        }
        naive_wrong += check_orient_case(a, bb, cc, &wrong);
        exact_zero += exact_orient(a, bb, cc) == 0;
    }
    CHECK_EQ_INT(wrong, 0);
    CHECK(naive_wrong > 0);
    printf("random near-collinear: %d cases, %d exactly collinear, naive wrong on %d\n", n,
           exact_zero, naive_wrong);

    /* Small integers (exact in every stage), scaled as above. */
    wrong = 0;
    for (int t = 0; t < 5000; t++) {
        double p[3][2];
        for (int k = 0; k < 3; k++)
            for (int d = 0; d < 2; d++) p[k][d] = rng_int(9) - 4;
        check_orient_case(p[0], p[1], p[2], &wrong);
    }
    CHECK_EQ_INT(wrong, 0);
}

static void test_orient_extremes(void)
{
    const double t = 0x1p-1074; /* the smallest subnormal */
    double o[2] = {0, 0}, x1[2] = {1, 0};
    double c1[2] = {-1e300, t}, c2[2] = {5, -t};
    CHECK_EQ_INT(cm_orient2d(o, x1, c1), 1);  /* det = 1 * t */
    CHECK_EQ_INT(cm_orient2d(o, x1, c2), -1); /* det = -t */
    /* All products underflow: det = (-t)(2t) - (t)(-2t) = 0, then -t^2. */
    double a[2] = {t, 0}, b[2] = {0, t}, c[2] = {-t, 2 * t}, d[2] = {-t, 3 * t};
    CHECK_EQ_INT(cm_orient2d(a, b, c), 0);
    CHECK_EQ_INT(cm_orient2d(a, b, d), -1);
    CHECK_EQ_INT(cm_orient2d(a, d, b), 1);
    CHECK_EQ_INT(naive_orient(a, b, d), 0); /* the double formula sees nothing */
    /* Differences and products overflow: det = -2 M t. */
    double m = DBL_MAX;
    double p[2] = {m, m}, q[2] = {-m, -m}, r0[2] = {0, 0}, r1[2] = {0, t}, r2[2] = {t, 0};
    CHECK_EQ_INT(cm_orient2d(p, q, r0), 0);
    CHECK_EQ_INT(cm_orient2d(p, q, r1), -1);
    CHECK_EQ_INT(cm_orient2d(p, q, r2), 1);
    /* Mixed magnitudes in one triple, from the origin: u x v = ux vy - uy vx
     * = 2^600 2^-600 - 2^-601 2^601 = 1 - 1 = 0, then vy nudged by one ulp
     * either way. */
    double u[2] = {0x1p600, 0x1p-601}, v[2] = {0x1p601, 0x1p-600};
    CHECK_EQ_INT(cm_orient2d(o, u, v), 0);
    v[1] = nextafter(v[1], INFINITY);
    CHECK_EQ_INT(cm_orient2d(o, u, v), 1);
    v[1] = nextafter(nextafter(0x1p-600, 0), 0);
    CHECK_EQ_INT(cm_orient2d(o, u, v), -1);
    /* Coincident points and non-finite input. */
    CHECK_EQ_INT(cm_orient2d(a, a, d), 0);
    double nan_pt[2] = {NAN, 0};
    CHECK_EQ_INT(cm_orient2d(o, x1, nan_pt), 0);
}

/* ---- two-triangle configurations ----------------------------------------- */

static int64_t pairs_of(const double *uv, int32_t nv, const int32_t *tri, int32_t nf,
                        cm_overlap_report *rep)
{
    cm_error err;
    cm_status st = cm_uv_overlap_count(uv, nv, tri, nf, NULL, rep, &err);
    CHECK_EQ_INT(st, CM_OK);
    if (nf == 2) {
        /* The pair predicate agrees, in both orders. */
        const double *A[3] = {uv + 2 * tri[0], uv + 2 * tri[1], uv + 2 * tri[2]};
        const double *B[3] = {uv + 2 * tri[3], uv + 2 * tri[4], uv + 2 * tri[5]};
        int o1 = cm_uv_triangles_overlap(A[0], A[1], A[2], B[0], B[1], B[2]);
        int o2 = cm_uv_triangles_overlap(B[2], B[0], B[1], A[1], A[2], A[0]);
        CHECK_EQ_INT(o1, rep->overlapping_pairs);
        CHECK_EQ_INT(o2, rep->overlapping_pairs);
    }
    return rep->overlapping_pairs;
}

static void test_configurations(void)
{
    cm_overlap_report r;
    /* 0 (0,0)  1 (1,0)  2 (0,1)  3 (1,1) */
    double sq[] = {0, 0, 1, 0, 0, 1, 1, 1};
    {   /* shared edge, opposite sides */
        int32_t t[] = {0, 1, 2, 1, 3, 2};
        CHECK_EQ_INT(pairs_of(sq, 4, t, 2, &r), 0);
        CHECK_EQ_INT(r.flipped, 0);
        CHECK_EQ_INT(r.first_pair[0], -1);
    }
    {   /* fold: the second face on the same side of the shared edge 1-2 */
        double uv[] = {0, 0, 1, 0, 0, 1, 0.3, 0.3};
        int32_t t[] = {0, 1, 2, 2, 1, 3};
        CHECK_EQ_INT(pairs_of(uv, 4, t, 2, &r), 1);
        CHECK_EQ_INT(r.flipped, 1);
        CHECK_EQ_INT(r.first_flipped, 1);
        CHECK_EQ_INT(r.first_pair[0], 0);
        CHECK_EQ_INT(r.first_pair[1], 1);
        /* folded beyond the shared edge's far vertex (the third corner
         * outside the first face) is still an overlap */
        double uv2[] = {0, 0, 1, 0, 0, 1, -0.5, -0.2};
        CHECK_EQ_INT(pairs_of(uv2, 4, t, 2, &r), 1);
    }
    {   /* shared vertex, wedges apart / wedges overlapping / one common ray */
        double uv[] = {0, 0, 1, 0, 0, 1, -1, 0, 0, -1, 1, 0.5, 0.5, 1, 2, 0, 1, -1};
        int32_t apart[] = {0, 1, 2, 0, 3, 4};
        CHECK_EQ_INT(pairs_of(uv, 9, apart, 2, &r), 0);
        int32_t inside[] = {0, 1, 2, 0, 5, 6};
        CHECK_EQ_INT(pairs_of(uv, 9, inside, 2, &r), 1);
        int32_t ray[] = {0, 1, 2, 0, 8, 7}; /* B's edge 0-7 runs along A's 0-1 */
        CHECK_EQ_INT(pairs_of(uv, 9, ray, 2, &r), 0);
        int32_t same_wedge[] = {0, 1, 2, 0, 7, 2}; /* (0,0) (2,0) (0,1) contains A */
        CHECK_EQ_INT(pairs_of(uv, 9, same_wedge, 2, &r), 1);
    }
    {   /* a T-junction: vertex 3 of the lower faces on the upper face's edge */
        double uv[] = {0, 0, 2, 0, 1, 1, 1, 0, 0.5, -1, 1.5, -1};
        int32_t t[] = {0, 1, 2, 0, 4, 3, 3, 5, 1, 3, 4, 5};
        CHECK_EQ_INT(pairs_of(uv, 6, t, 4, &r), 0);
        CHECK_EQ_INT(r.flipped, 0);
        /* the same junction vertex pushed 1e-12 into the upper face */
        uv[7] = 1e-12;
        CHECK(pairs_of(uv, 6, t, 4, &r) > 0);
        /* ... and by the smallest amount a double allows */
        uv[7] = 0x1p-1074;
        CHECK(pairs_of(uv, 6, t, 4, &r) > 0);
        uv[7] = -0x1p-1074; /* pulled out: the upper face is untouched */
        CHECK_EQ_INT(pairs_of(uv, 6, t, 4, &r), 0);
    }
    {   /* a vertex touching another face's edge from outside, one point */
        double uv[] = {0, 0, 1, 0, 0, 1, 0.5, 0, 1, -1, 0, -1};
        int32_t t[] = {0, 1, 2, 3, 5, 4};
        CHECK_EQ_INT(pairs_of(uv, 6, t, 2, &r), 0);
    }
    {   /* collinear overlapping edges: opposite sides, then same side */
        double uv[] = {0, 0, 1, 0, 0, 1, 0.5, 0, 1.5, 0, 1, -0.5, 0.25, 0, 0.75, 0, 0.5, 0.1,
                       2, 0, 2, 0.5};
        int32_t opp[] = {0, 1, 2, 3, 5, 4};
        CHECK_EQ_INT(pairs_of(uv, 11, opp, 2, &r), 0);
        int32_t base_inside[] = {0, 1, 2, 6, 7, 8}; /* base on A's edge, apex inside */
        CHECK_EQ_INT(pairs_of(uv, 11, base_inside, 2, &r), 1);
        /* same side, partial: (0.5,0) (2,0) (2,0.5) crosses A's hypotenuse */
        int32_t partial[] = {0, 1, 2, 3, 9, 10};
        CHECK_EQ_INT(pairs_of(uv, 11, partial, 2, &r), 1);
        /* edge along A's edge from outside, sharing the whole edge by
         * coordinates but not by index */
        double uv2[] = {0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0.5, -1};
        int32_t t2[] = {0, 1, 2, 3, 4, 5};
        CHECK_EQ_INT(pairs_of(uv2, 6, t2, 2, &r), 0);
        int32_t t3[] = {0, 1, 2, 4, 3, 2}; /* the same edge by coordinates, same side */
        CHECK_EQ_INT(pairs_of(uv2, 6, t3, 2, &r), 1);
    }
    {   /* nested: strictly inside; inside with corners on the boundary */
        double uv[] = {0, 0, 4, 0, 0, 4, 1, 1, 2, 1, 1, 2, 2, 0, 0, 2, 0.5, 0.5};
        int32_t strict[] = {0, 1, 2, 3, 4, 5};
        CHECK_EQ_INT(pairs_of(uv, 9, strict, 2, &r), 1);
        int32_t corner[] = {0, 1, 2, 0, 6, 7}; /* shares a corner, others on edges */
        CHECK_EQ_INT(pairs_of(uv, 9, corner, 2, &r), 1);
        int32_t touching[] = {0, 1, 2, 6, 8, 7}; /* (2,0) (0.5,0.5) (0,2): two on edges */
        CHECK_EQ_INT(pairs_of(uv, 9, touching, 2, &r), 1);
    }
    {   /* identical: same indices, reversed, duplicated coordinates */
        double uv[] = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
        int32_t same[] = {0, 1, 2, 0, 1, 2};
        CHECK_EQ_INT(pairs_of(uv, 6, same, 2, &r), 1);
        int32_t rev[] = {0, 1, 2, 0, 2, 1};
        CHECK_EQ_INT(pairs_of(uv, 6, rev, 2, &r), 1);
        CHECK_EQ_INT(r.flipped, 1);
        int32_t dup[] = {0, 1, 2, 4, 5, 3};
        CHECK_EQ_INT(pairs_of(uv, 6, dup, 2, &r), 1);
    }
    {   /* two far apart; a corner in common by coordinates only */
        double uv[] = {0, 0, 1, 0, 0, 1, 10, 10, 11, 10, 10, 11, 0, 0, -1, 0, 0, -1, 0.5, 0.5};
        int32_t far[] = {0, 1, 2, 3, 4, 5};
        CHECK_EQ_INT(pairs_of(uv, 10, far, 2, &r), 0);
        int32_t corner[] = {0, 1, 2, 6, 7, 8};
        CHECK_EQ_INT(pairs_of(uv, 10, corner, 2, &r), 0);
        int32_t wedge[] = {0, 1, 2, 6, 1, 9}; /* corner copy 6, wedges overlap */
        CHECK_EQ_INT(pairs_of(uv, 10, wedge, 2, &r), 1);
    }
    {   /* star of David: edges cross, no vertex inside the other */
        double uv[] = {0, 0, 3, 0, 1.5, 3, 0, 2, 1.5, -1, 3, 2};
        int32_t t[] = {0, 1, 2, 3, 4, 5};
        CHECK_EQ_INT(pairs_of(uv, 6, t, 2, &r), 1);
    }
    {   /* degenerate faces: counted, never in pairs, even inside another */
        double uv[] = {0, 0, 4, 0, 0, 4, 1, 1, 2, 2, 3, 3};
        int32_t t[] = {0, 1, 2, 3, 4, 5, 3, 3, 1};
        CHECK_EQ_INT(pairs_of(uv, 6, t, 3, &r), 0);
        CHECK_EQ_INT(r.degenerate, 2);
        CHECK_EQ_INT(r.flipped, 0);
        CHECK_EQ_INT(cm_uv_triangles_overlap(uv, uv + 2, uv + 4, uv + 6, uv + 8, uv + 10), 0);
    }
}

/* ---- brute force and meshes ---------------------------------------------- */

/* The O(nf^2) count with the same predicate. */
static int64_t brute_pairs(const double *uv, const int32_t *tri, int32_t nf, uint8_t *flag,
                           int32_t first[2])
{
    int64_t n = 0;
    memset(flag, 0, (size_t)nf);
    first[0] = first[1] = -1;
    for (int32_t i = 0; i < nf; i++) {
        const int32_t *a = tri + 3 * i;
        for (int32_t j = i + 1; j < nf; j++) {
            const int32_t *b = tri + 3 * j;
            if (!cm_uv_triangles_overlap(uv + 2 * a[0], uv + 2 * a[1], uv + 2 * a[2], uv + 2 * b[0],
                                         uv + 2 * b[1], uv + 2 * b[2]))
                continue;
            if (n++ == 0) { first[0] = i; first[1] = j; }
            flag[i] = flag[j] = 1;
        }
    }
    return n;
}

/* Runs the grid count and compares it with the brute force. */
static void check_against_brute(const double *uv, int32_t nv, const int32_t *tri, int32_t nf,
                                cm_overlap_report *r)
{
    uint8_t *flag = malloc((size_t)nf), *bflag = malloc((size_t)nf);
    int32_t first[2];
    cm_error err;
    memset(flag, 7, (size_t)nf);
    CHECK_EQ_INT(cm_uv_overlap_count(uv, nv, tri, nf, flag, r, &err), CM_OK);
    int64_t want = brute_pairs(uv, tri, nf, bflag, first);
    CHECK_EQ_INT(r->overlapping_pairs, want);
    CHECK_EQ_INT(r->first_pair[0], first[0]);
    CHECK_EQ_INT(r->first_pair[1], first[1]);
    int64_t flips = 0, degen = 0, first_flip = -1, flag_diff = 0;
    for (int32_t f = 0; f < nf; f++) {
        int s = cm_orient2d(uv + 2 * tri[3 * f], uv + 2 * tri[3 * f + 1], uv + 2 * tri[3 * f + 2]);
        if (s < 0 && flips++ == 0) first_flip = f;
        degen += s == 0;
        flag_diff += flag[f] != bflag[f];
    }
    CHECK_EQ_INT(r->flipped, flips);
    CHECK_EQ_INT(r->degenerate, degen);
    CHECK_EQ_INT(r->first_flipped, first_flip);
    CHECK_EQ_INT(flag_diff, 0);
    free(flag);
    free(bflag);
}

/* n x n vertices, spacing h, rotated by angle, diagonals alternating. */
static void make_grid(int n, double h, double angle, double **uv, int32_t **tri, int32_t *nv,
                      int32_t *nf)
{
    *nv = n * n;
    *nf = 2 * (n - 1) * (n - 1);
    *uv = malloc(2 * sizeof(double) * (size_t)*nv);
    *tri = malloc(3 * sizeof(int32_t) * (size_t)*nf);
    double c = cos(angle), s = sin(angle);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            double x = h * i, y = h * j;
            (*uv)[2 * (j * n + i)] = c * x - s * y;
            (*uv)[2 * (j * n + i) + 1] = s * x + c * y;
        }
    int f = 0;
    for (int j = 0; j + 1 < n; j++)
        for (int i = 0; i + 1 < n; i++) {
            int32_t a = j * n + i, b = a + 1, d = a + n, e = d + 1;
            int32_t *t = *tri + 3 * f;
            if ((i + j) % 2 == 0) {
                t[0] = a; t[1] = b; t[2] = e; t[3] = a; t[4] = e; t[5] = d;
            } else {
                t[0] = a; t[1] = b; t[2] = d; t[3] = b; t[4] = e; t[5] = d;
            }
            f += 2;
        }
}

static void test_grids(void)
{
    cm_overlap_report r;
    cm_error err;
    double *uv;
    int32_t *tri, nv, nf;
    /* Axis-aligned on a binary grid, then rotated (rounded coordinates:
     * grid lines become only nearly straight). */
    static const double angles[] = {0, 0.3, 1.1};
    for (size_t k = 0; k < 3; k++) {
        make_grid(40, 0.125, angles[k], &uv, &tri, &nv, &nf);
        check_against_brute(uv, nv, tri, nf, &r);
        CHECK_EQ_INT(r.overlapping_pairs, 0);
        CHECK_EQ_INT(r.flipped, 0);
        CHECK_EQ_INT(r.degenerate, 0);
        free(uv);
        free(tri);
    }
    /* A larger one through the grid only (brute force would be slow). */
    make_grid(300, 1.0 / 299, 0.2, &uv, &tri, &nv, &nf);
    CHECK_EQ_INT(cm_uv_overlap_count(uv, nv, tri, nf, NULL, &r, &err), CM_OK);
    CHECK_EQ_INT(r.overlapping_pairs, 0);
    CHECK_EQ_INT(r.flipped, 0);
    free(uv);
    free(tri);

    /* One interior vertex dragged across its right neighbour. */
    int n = 16;
    make_grid(n, 0.1, 0, &uv, &tri, &nv, &nf);
    int32_t v = 7 * n + 7;
    uv[2 * v] += 0.15;
    uv[2 * v + 1] += 0.03;
    uint8_t *flag = malloc((size_t)nf);
    check_against_brute(uv, nv, tri, nf, &r);
    CHECK(r.overlapping_pairs > 0);
    CHECK(r.flipped > 0);
    CHECK_EQ_INT(cm_uv_overlap_count(uv, nv, tri, nf, flag, &r, &err), CM_OK);
    /* Every overlapping pair has a face at v (the others did not move), and
     * the flags mark exactly the faces in some pair. */
    int64_t bad_pairs = 0, flagged = 0, flagged_far = 0;
    for (int32_t i = 0; i < nf; i++) {
        int at_i = tri[3 * i] == v || tri[3 * i + 1] == v || tri[3 * i + 2] == v;
        flagged += flag[i];
        /* a flagged face is at v or within one ring of it */
        if (flag[i]) {
            int near = at_i;
            for (int k = 0; k < 3 && !near; k++) {
                int32_t w = tri[3 * i + k];
                near = abs(w % n - v % n) <= 2 && abs(w / n - v / n) <= 2;
            }
            flagged_far += !near;
        }
        for (int32_t j = i + 1; j < nf; j++) {
            int at_j = tri[3 * j] == v || tri[3 * j + 1] == v || tri[3 * j + 2] == v;
            const int32_t *a = tri + 3 * i, *b = tri + 3 * j;
            if (cm_uv_triangles_overlap(uv + 2 * a[0], uv + 2 * a[1], uv + 2 * a[2], uv + 2 * b[0],
                                        uv + 2 * b[1], uv + 2 * b[2]) &&
                !at_i && !at_j)
                bad_pairs++;
        }
    }
    CHECK_EQ_INT(bad_pairs, 0);
    CHECK_EQ_INT(flagged_far, 0);
    CHECK(flagged >= 3);
    printf("dragged vertex: %lld pairs, %lld flipped, %lld faces flagged\n",
           (long long)r.overlapping_pairs, (long long)r.flipped, (long long)flagged);
    free(flag);
    free(uv);
    free(tri);
}

/* Random small triangles whose corners are mostly on a coarse binary grid
 * (so touching, collinear and coincident configurations are common), some
 * by shared index, some by duplicated coordinates, some jittered. */
static void test_random_set(void)
{
    const int G = 48, nf = 2500;
    int32_t nv = 2 * G * G + 3 * nf;
    double *uv = malloc(2 * sizeof(double) * (size_t)nv);
    int32_t *tri = malloc(3 * sizeof(int32_t) * (size_t)nf);
    for (int k = 0; k < 2; k++)
        for (int i = 0; i < G * G; i++) {
            uv[2 * (k * G * G + i)] = (double)(i % G) / 64;
            uv[2 * (k * G * G + i) + 1] = (double)(i / G) / 64;
        }
    int32_t next = 2 * G * G;
    for (int f = 0; f < nf; f++) {
        int cx = rng_int(G - 4), cy = rng_int(G - 4);
        for (int k = 0; k < 3; k++) {
            int gx = cx + rng_int(5), gy = cy + rng_int(5), kind = rng_int(8);
            int32_t id = gy * G + gx;
            if (kind < 5) {
                tri[3 * f + k] = id;
            } else if (kind < 7) {
                tri[3 * f + k] = G * G + id;
            } else {
                uv[2 * next] = (gx + rng_unit()) / 64;
                uv[2 * next + 1] = (gy + rng_unit()) / 64;
                tri[3 * f + k] = next++;
            }
        }
    }
    cm_overlap_report r;
    check_against_brute(uv, next, tri, nf, &r);
    CHECK(r.overlapping_pairs > 0);
    CHECK(r.degenerate > 0);
    CHECK(r.flipped > 0);
    printf("random set: %d faces, %lld pairs, %lld flipped, %lld degenerate\n", nf,
           (long long)r.overlapping_pairs, (long long)r.flipped, (long long)r.degenerate);

    /* Spread out, few overlaps: each face's corners copied (own indices)
     * and moved by its own random offset of whole cells on a larger board. */
    double *uv2 = malloc(2 * sizeof(double) * 3 * (size_t)nf);
    int32_t *tri2 = malloc(3 * sizeof(int32_t) * (size_t)nf);
    for (int f = 0; f < nf; f++) {
        double ox = rng_int(200), oy = rng_int(200);
        for (int k = 0; k < 3; k++) {
            int32_t w = tri[3 * f + k];
            uv2[2 * (3 * f + k)] = uv[2 * w] + ox / 64;
            uv2[2 * (3 * f + k) + 1] = uv[2 * w + 1] + oy / 64;
            tri2[3 * f + k] = 3 * f + k;
        }
    }
    check_against_brute(uv2, 3 * nf, tri2, nf, &r);
    printf("spread random set: %lld pairs\n", (long long)r.overlapping_pairs);
    free(uv2);
    free(tri2);
    free(uv);
    free(tri);
}

static void test_errors(void)
{
    cm_overlap_report r;
    cm_error err;
    double uv[] = {0, 0, 1, 0, 0, 1, 1, 1};
    uint8_t flag[2] = {9, 9};
    int32_t bad[] = {0, 1, 2, 1, 4, 2};
    CHECK_EQ_INT(cm_uv_overlap_count(uv, 4, bad, 2, flag, &r, &err), CM_ERR_INDEX_RANGE);
    CHECK_EQ_INT(err.index, 1);
    CHECK(strstr(err.message, "face 1") != NULL);
    CHECK_EQ_INT(r.overlapping_pairs, 0);
    CHECK_EQ_INT(r.first_pair[0], -1);
    CHECK_EQ_INT(flag[0] + flag[1], 0);
    int32_t neg[] = {0, 1, -1};
    CHECK_EQ_INT(cm_uv_overlap_count(uv, 4, neg, 1, NULL, &r, &err), CM_ERR_INDEX_RANGE);
    CHECK_EQ_INT(err.index, 0);
    int32_t ok[] = {0, 1, 2, 1, 3, 2};
    uv[7] = NAN;
    CHECK_EQ_INT(cm_uv_overlap_count(uv, 4, ok, 2, NULL, &r, &err), CM_ERR_NONFINITE);
    CHECK_EQ_INT(err.index, 3);
    uv[7] = INFINITY;
    CHECK_EQ_INT(cm_uv_overlap_count(uv, 4, ok, 2, NULL, &r, NULL), CM_ERR_NONFINITE);
    uv[7] = 1;
    CHECK_EQ_INT(cm_uv_overlap_count(uv, 4, ok, 2, NULL, NULL, &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(cm_uv_overlap_count(NULL, 4, ok, 2, NULL, &r, &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(cm_uv_overlap_count(uv, 4, ok, -1, NULL, &r, &err), CM_ERR_BAD_OPTION);
    /* Empty and single inputs are fine. */
    CHECK_EQ_INT(cm_uv_overlap_count(NULL, 0, NULL, 0, NULL, &r, &err), CM_OK);
    CHECK_EQ_INT(r.first_flipped, -1);
    CHECK_EQ_INT(cm_uv_overlap_count(uv, 4, ok, 1, NULL, &r, &err), CM_OK);
    CHECK_EQ_INT(r.overlapping_pairs, 0);
    /* An unreferenced non-finite UV vertex is not an error. */
    double uv5[] = {0, 0, 1, 0, 0, 1, 1, 1, NAN, NAN};
    CHECK_EQ_INT(cm_uv_overlap_count(uv5, 5, ok, 2, NULL, &r, &err), CM_OK);
}

/* ---- seams ----------------------------------------------------------------- */

/* A unit cube (vertex x + 2y + 4z) unfolded into a Latin cross: Front
 * (y = 0) at [0,1]^2, Top, Back, Bottom stacked above it, Left and Right
 * beside it. Each quad: 4 cube vertices counterclockwise seen from outside
 * and their net points; the net point (u, v) is UV vertex (u + 1) + 4 v. */
static const int cube_quads[6][4] = {
    {0, 1, 5, 4}, {4, 5, 7, 6}, {6, 7, 3, 2}, {2, 3, 1, 0}, {2, 0, 4, 6}, {1, 3, 7, 5}};
static const int cube_net[6][4][2] = {
    {{0, 0}, {1, 0}, {1, 1}, {0, 1}}, {{0, 1}, {1, 1}, {1, 2}, {0, 2}},
    {{0, 2}, {1, 2}, {1, 3}, {0, 3}}, {{0, 3}, {1, 3}, {1, 4}, {0, 4}},
    {{-1, 0}, {0, 0}, {0, 1}, {-1, 1}}, {{1, 0}, {2, 0}, {2, 1}, {1, 1}}};

static void test_seam_cube(void)
{
    double pos[24], uv[40];
    int32_t tri[36], uvt[36];
    for (int v = 0; v < 8; v++) {
        pos[3 * v] = v & 1;
        pos[3 * v + 1] = (v >> 1) & 1;
        pos[3 * v + 2] = (v >> 2) & 1;
    }
    for (int u = -1; u <= 2; u++)
        for (int w = 0; w <= 4; w++) {
            uv[2 * ((u + 1) + 4 * w)] = u;
            uv[2 * ((u + 1) + 4 * w) + 1] = w;
        }
    static const int split[2][3] = {{0, 1, 2}, {0, 2, 3}};
    for (int q = 0; q < 6; q++)
        for (int h = 0; h < 2; h++)
            for (int k = 0; k < 3; k++) {
                int c = split[h][k];
                tri[3 * (2 * q + h) + k] = cube_quads[q][c];
                uvt[3 * (2 * q + h) + k] = (cube_net[q][c][0] + 1) + 4 * cube_net[q][c][1];
            }
    /* The net is an unfolding: every UV edge as long as its 3D edge, every
     * face positive, no overlap. */
    double worst = 0;
    for (int f = 0; f < 12; f++)
        for (int k = 0; k < 3; k++) {
            const double *p = pos + 3 * tri[3 * f + k], *q = pos + 3 * tri[3 * f + (k + 1) % 3];
            const double *a = uv + 2 * uvt[3 * f + k], *b = uv + 2 * uvt[3 * f + (k + 1) % 3];
            double l3 = sqrt((q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) +
                             (q[2] - p[2]) * (q[2] - p[2]));
            double l2 = hypot(b[0] - a[0], b[1] - a[1]);
            worst = fmax(worst, fabs(l3 - l2));
        }
    CHECK_LE(worst, 0);
    cm_overlap_report r;
    cm_error err;
    CHECK_EQ_INT(cm_uv_overlap_count(uv, 20, uvt, 12, NULL, &r, &err), CM_OK);
    CHECK_EQ_INT(r.flipped, 0);
    CHECK_EQ_INT(r.overlapping_pairs, 0);

    /* A cube has 12 edges; the cross keeps 5 hinges (a spanning tree of
     * the 6 faces), so 7 unit edges are cut; the face diagonals are not. */
    cm_seam_report s;
    CHECK_EQ_INT(cm_seam_ratio(pos, 8, tri, uvt, 12, &s, &err), CM_OK);
    CHECK_EQ_INT(s.seam_edges, 7);
    CHECK_NEAR(s.length, 7, 1e-12);
    CHECK_NEAR(s.area3d, 6, 1e-12);
    CHECK_NEAR(s.ratio, 7 / sqrt(6.0), 1e-12);

    /* One UV index per cube vertex (a map that is not an atlas): no seam. */
    CHECK_EQ_INT(cm_seam_ratio(pos, 8, tri, tri, 12, &s, &err), CM_OK);
    CHECK_EQ_INT(s.seam_edges, 0);
    CHECK_EQ_INT(s.ratio, 0);
}

static void test_seam_small(void)
{
    cm_seam_report s;
    cm_error err;
    /* An open unit square, two faces: only the diagonal 0-2 is interior. */
    double pos[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5, 0.5, 1};
    int32_t tri[] = {0, 1, 2, 0, 2, 3};
    int32_t same[] = {0, 1, 2, 0, 2, 3};
    CHECK_EQ_INT(cm_seam_ratio(pos, 5, tri, same, 2, &s, &err), CM_OK);
    CHECK_EQ_INT(s.seam_edges, 0);
    int32_t cut[] = {0, 1, 2, 4, 5, 3}; /* second face's copy of 0 and 2 */
    CHECK_EQ_INT(cm_seam_ratio(pos, 5, tri, cut, 2, &s, &err), CM_OK);
    CHECK_EQ_INT(s.seam_edges, 1);
    CHECK_NEAR(s.length, sqrt(2.0), 1e-15);
    CHECK_NEAR(s.ratio, sqrt(2.0), 1e-15); /* area 1 */
    int32_t half[] = {0, 1, 2, 0, 5, 3}; /* differs at one endpoint only */
    CHECK_EQ_INT(cm_seam_ratio(pos, 5, tri, half, 2, &s, &err), CM_OK);
    CHECK_EQ_INT(s.seam_edges, 1);
    /* Non-manifold: a third face on the diagonal (apex 4 above it). Two
     * faces agree, the third does not: one seam; all agreeing: none. */
    int32_t tri3[] = {0, 1, 2, 0, 2, 3, 2, 0, 4};
    int32_t agree[] = {0, 1, 2, 0, 2, 3, 2, 0, 4};
    CHECK_EQ_INT(cm_seam_ratio(pos, 5, tri3, agree, 3, &s, &err), CM_OK);
    CHECK_EQ_INT(s.seam_edges, 0);
    int32_t third[] = {0, 1, 2, 0, 2, 3, 7, 0, 4};
    CHECK_EQ_INT(cm_seam_ratio(pos, 5, tri3, third, 3, &s, &err), CM_OK);
    CHECK_EQ_INT(s.seam_edges, 1);
    CHECK_NEAR(s.length, sqrt(2.0), 1e-15);
    /* Errors. */
    int32_t bad[] = {0, 1, 5};
    CHECK_EQ_INT(cm_seam_ratio(pos, 5, bad, bad, 1, &s, &err), CM_ERR_INDEX_RANGE);
    CHECK_EQ_INT(err.index, 0);
    pos[1] = NAN;
    CHECK_EQ_INT(cm_seam_ratio(pos, 5, tri, same, 2, &s, &err), CM_ERR_NONFINITE);
    CHECK_EQ_INT(err.index, 0);
    CHECK_EQ_INT(s.seam_edges, 0);
    CHECK_EQ_INT(cm_seam_ratio(pos, 5, tri, same, 2, NULL, &err), CM_ERR_BAD_OPTION);
}

/* ---- area ratios ----------------------------------------------------------- */

static void test_area_percentiles(void)
{
    /* A strip of 10 unit squares in 3D; in UV the first 3 are stretched to
     * width 2. UV total 13, 3D total 10: the wide faces get
     * log2((2/13)/(1/10)) = log2(20/13) on 30% of the area, the others
     * log2(10/13) on 70%. */
    enum { N = 10, K = 3 };
    double pos[3 * 2 * (N + 1)], uv[2 * 2 * (N + 1) + 8];
    int32_t tri[3 * 2 * N + 9], uvt[3 * 2 * N + 9];
    for (int i = 0; i <= N; i++)
        for (int j = 0; j < 2; j++) {
            int v = 2 * i + j;
            pos[3 * v] = i;
            pos[3 * v + 1] = j;
            pos[3 * v + 2] = 0.25 * i; /* tilted: areas are 3D, not planar */
            uv[2 * v] = i <= K ? 2.0 * i : 2.0 * K + (i - K);
            uv[2 * v + 1] = j;
        }
    /* with the tilt each 3D square has area sqrt(1 + 1/16); the ratios are
     * relative, so the expected values do not change */
    for (int i = 0; i < N; i++) {
        int32_t a = 2 * i, b = 2 * i + 2, c = 2 * i + 3, d = 2 * i + 1;
        int32_t t[6] = {a, b, c, a, c, d};
        memcpy(tri + 6 * i, t, sizeof t);
        memcpy(uvt + 6 * i, t, sizeof t);
    }
    int32_t nv = 2 * (N + 1), nf = 2 * N;
    double levels[] = {0, 1, 5, 50, 69, 71, 95, 99, 100}, val[9];
    cm_error err;
    CHECK_EQ_INT(cm_area_ratio_percentiles(pos, nv, tri, uv, nv, uvt, nf, levels, 9, val, &err),
                 CM_OK);
    double narrow = log2(10.0 / 13), wide = log2(20.0 / 13);
    for (int l = 0; l < 9; l++) CHECK_NEAR(val[l], levels[l] < 70 ? narrow : wide, 1e-12);

    /* Invariant under scaling and moving the UVs. */
    double uvs[2 * 2 * (N + 1)];
    for (int v = 0; v < nv; v++) {
        uvs[2 * v] = 1e-3 * uv[2 * v] + 0.5;
        uvs[2 * v + 1] = 1e-3 * uv[2 * v + 1] - 7;
    }
    double val2[9];
    CHECK_EQ_INT(cm_area_ratio_percentiles(pos, nv, tri, uvs, nv, uvt, nf, levels, 9, val2, &err),
                 CM_OK);
    for (int l = 0; l < 9; l++) CHECK_NEAR(val2[l], val[l], 1e-9);

    /* A face with zero 3D area is skipped; a collapsed UV face sits at the
     * floor. Extra 3D vertices 22..24 (collinear), UV vertices 22..24. */
    double pos2[3 * 2 * (N + 1) + 9], uv2[2 * 2 * (N + 1) + 6];
    memcpy(pos2, pos, sizeof pos);
    memcpy(uv2, uv, sizeof(double) * 2 * (size_t)nv);
    double extra3[] = {0, 5, 0, 1, 5, 0, 2, 5, 0}, extra2[] = {0, 5, 1, 5, 0, 6};
    memcpy(pos2 + 3 * nv, extra3, sizeof extra3);
    memcpy(uv2 + 2 * nv, extra2, sizeof extra2);
    int32_t tri2[3 * 2 * N + 6], uvt2[3 * 2 * N + 6];
    memcpy(tri2, tri, sizeof(int32_t) * 3 * (size_t)nf);
    memcpy(uvt2, uvt, sizeof(int32_t) * 3 * (size_t)nf);
    int32_t zero3[] = {22, 23, 24}, zuv[] = {22, 23, 24};
    memcpy(tri2 + 3 * nf, zero3, sizeof zero3);
    memcpy(uvt2 + 3 * nf, zuv, sizeof zuv);
    CHECK_EQ_INT(cm_area_ratio_percentiles(pos2, nv + 3, tri2, uv2, nv + 3, uvt2, nf + 1, levels, 9,
                                           val2, &err), CM_OK);
    for (int l = 0; l < 9; l++) CHECK_NEAR(val2[l], val[l], 1e-12);
    /* Now collapse face 0 in UV (corner 2's UV onto the line of 0 and 1):
     * its 3D share 1/20 = 5% of the area is at the floor. */
    int32_t collapsed[3] = {0, 2, 22};
    double uvc[2 * 2 * (N + 1) + 6];
    memcpy(uvc, uv2, sizeof uvc);
    uvc[2 * 22] = 1.5;
    uvc[2 * 22 + 1] = 0; /* (0,0) (2,0) (1.5,0) */
    int32_t uvt3[3 * 2 * N];
    memcpy(uvt3, uvt, sizeof uvt3);
    memcpy(uvt3, collapsed, sizeof collapsed);
    double lv[] = {1, 4.9, 5.1, 50};
    double v3[4];
    CHECK_EQ_INT(cm_area_ratio_percentiles(pos, nv, tri, uvc, nv + 3, uvt3, nf, lv, 4, v3, &err),
                 CM_OK);
    CHECK_EQ_INT(v3[0], CM_AREA_RATIO_FLOOR);
    CHECK_EQ_INT(v3[1], CM_AREA_RATIO_FLOOR);
    CHECK(v3[2] > CM_AREA_RATIO_FLOOR);
    CHECK(v3[3] > CM_AREA_RATIO_FLOOR && v3[3] < 0);

    /* Errors. */
    double badlev[] = {50, 101};
    CHECK_EQ_INT(cm_area_ratio_percentiles(pos, nv, tri, uv, nv, uvt, nf, badlev, 2, v3, &err),
                 CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(err.index, 1);
    CHECK(isnan(v3[0]));
    double nanlev[] = {NAN};
    CHECK_EQ_INT(cm_area_ratio_percentiles(pos, nv, tri, uv, nv, uvt, nf, nanlev, 1, v3, &err),
                 CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(cm_area_ratio_percentiles(pos2, nv + 3, zero3, uv2, nv + 3, zuv, 1, lv, 1, v3, &err),
                 CM_ERR_EMPTY);
    int32_t outside[] = {0, 2, 99};
    CHECK_EQ_INT(cm_area_ratio_percentiles(pos, nv, tri, uv, nv, outside, 1, lv, 1, v3, &err),
                 CM_ERR_INDEX_RANGE);
    CHECK(strstr(err.message, "UV") != NULL);
    uv2[3] = INFINITY;
    CHECK_EQ_INT(cm_area_ratio_percentiles(pos, nv, tri, uv2, nv, uvt, nf, lv, 1, v3, &err),
                 CM_ERR_NONFINITE);
    CHECK_EQ_INT(err.index, 1);
}

int main(void)
{
    test_orient_near_collinear();
    test_orient_extremes();
    test_configurations();
    test_grids();
    test_random_set();
    test_errors();
    test_seam_cube();
    test_seam_small();
    test_area_percentiles();
    return cm_test_finish("overlap");
}
