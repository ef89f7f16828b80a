/* test_repair.c - tests of core/disk/repair.c: folds made by hand on planar and
 * curved grids are repaired with few moved vertices; faces with only fixed
 * vertices are reported, not touched; the result is deterministic. The work
 * budget of the region solves (cm_repair_params.work_budget) and
 * cancellation through the progress callback, on a grid whose interior UVs
 * are scrambled (test_budget, test_cancel). */
#include "repair.h"
#include "distortion.h"
#include "testlib.h"
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double cm_now_test(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct grid {
    int n;            /* vertices per side */
    int32_t nv, nf;
    double *pos, *uv, *uv0;
    int32_t *tri;
    uint8_t *boundary;
} grid;

/* n x n grid with spacing 1, z = bump * (smooth bump), uv = (x, y). */
static grid make_grid(int n, double bump)
{
    grid g;
    g.n = n;
    g.nv = n * n;
    g.nf = 2 * (n - 1) * (n - 1);
    g.pos = malloc(3 * sizeof(double) * (size_t)g.nv);
    g.uv = malloc(2 * sizeof(double) * (size_t)g.nv);
    g.uv0 = malloc(2 * sizeof(double) * (size_t)g.nv);
    g.tri = malloc(3 * sizeof(int32_t) * (size_t)g.nf);
    g.boundary = calloc((size_t)g.nv, 1);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            int v = j * n + i;
            double x = i, y = j, c = 0.5 * (n - 1);
            g.pos[3 * v] = x;
            g.pos[3 * v + 1] = y;
            g.pos[3 * v + 2] = bump * exp(-((x - c) * (x - c) + (y - c) * (y - c)) / (0.1 * n * n));
            g.uv[2 * v] = x;
            g.uv[2 * v + 1] = y;
            g.boundary[v] = i == 0 || j == 0 || i == n - 1 || j == n - 1;
        }
    int f = 0;
    for (int j = 0; j + 1 < n; j++)
        for (int i = 0; i + 1 < n; i++) {
            int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
            /* alternate the diagonal so vertex degrees vary (4 and 8) */
            if ((i + j) % 2 == 0) {
                g.tri[3 * f] = a; g.tri[3 * f + 1] = b; g.tri[3 * f + 2] = d; f++;
                g.tri[3 * f] = a; g.tri[3 * f + 1] = d; g.tri[3 * f + 2] = c; f++;
            } else {
                g.tri[3 * f] = a; g.tri[3 * f + 1] = b; g.tri[3 * f + 2] = c; f++;
                g.tri[3 * f] = b; g.tri[3 * f + 1] = d; g.tri[3 * f + 2] = c; f++;
            }
        }
    return g;
}

static void free_grid(grid *g)
{
    free(g->pos); free(g->uv); free(g->uv0); free(g->tri); free(g->boundary);
}

static int64_t flipped(const grid *g)
{
    int64_t n = 0;
    for (int32_t f = 0; f < g->nf; f++)
        n += !(cm_uv_signed_area(g->uv, g->tri[3 * f], g->tri[3 * f + 1], g->tri[3 * f + 2]) > 0);
    return n;
}

/* Number of vertices within graph distance r of v. */
static int ring_size(const grid *g, int32_t v, int r)
{
    int *dist = malloc(sizeof(int) * (size_t)g->nv);
    for (int32_t i = 0; i < g->nv; i++) dist[i] = -1;
    dist[v] = 0;
    for (int d = 0; d < r; d++)
        for (int32_t f = 0; f < g->nf; f++) {
            int has = 0;
            for (int k = 0; k < 3; k++) has |= dist[g->tri[3 * f + k]] == d;
            if (!has) continue;
            for (int k = 0; k < 3; k++)
                if (dist[g->tri[3 * f + k]] < 0) dist[g->tri[3 * f + k]] = d + 1;
        }
    int n = 0;
    for (int32_t i = 0; i < g->nv; i++) n += dist[i] >= 0;
    free(dist);
    return n;
}

/* Vertices more than tol away from their uv0. */
static int changed(const grid *g, double tol)
{
    int n = 0;
    for (int32_t v = 0; v < g->nv; v++)
        n += fabs(g->uv[2 * v] - g->uv0[2 * v]) > tol || fabs(g->uv[2 * v + 1] - g->uv0[2 * v + 1]) > tol;
    return n;
}

static void print_rep(const char *what, const cm_repair_report *r)
{
    printf("%s: flipped %lld -> %lld, moved %lld, rounds %d, sweeps %lld, residual %.2e, rings %d, kernel %lld\n",
           what, (long long)r->flipped_before, (long long)r->flipped_after, (long long)r->moved_vertices,
           r->rounds, (long long)r->solver_sweeps, r->solver_residual, r->max_rings, (long long)r->kernel_moves);
}

/* Repair g with its boundary fixed and check that all of its before
 * flipped faces are repaired. */
static void repair_all(grid *g, const char *what, int64_t before, cm_repair_report *rep)
{
    CHECK_EQ_INT(cm_repair_flips(g->pos, g->nv, g->tri, g->nf, g->boundary, g->uv, rep, NULL), CM_OK);
    print_rep(what, rep);
    CHECK_EQ_INT(rep->flipped_before, before);
    CHECK_EQ_INT(rep->flipped_after, 0);
    CHECK_EQ_INT(flipped(g), 0);
}

static void test_no_flips(void)
{
    grid g = make_grid(6, 0);
    memcpy(g.uv0, g.uv, 2 * sizeof(double) * (size_t)g.nv);
    cm_repair_report rep;
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &rep, NULL), CM_OK);
    CHECK_EQ_INT(rep.flipped_before, 0);
    CHECK_EQ_INT(rep.flipped_after, 0);
    CHECK_EQ_INT(rep.moved_vertices, 0);
    CHECK(memcmp(g.uv, g.uv0, 2 * sizeof(double) * (size_t)g.nv) == 0);
    free_grid(&g);
}

/* One interior vertex pushed past its neighbour. */
static void test_single_vertex(void)
{
    grid g = make_grid(11, 0);
    memcpy(g.uv0, g.uv, 2 * sizeof(double) * (size_t)g.nv);
    int32_t v = 5 * 11 + 5;
    g.uv[2 * v] += 1.4;
    g.uv[2 * v + 1] += 0.3;
    int64_t before = flipped(&g);
    CHECK(before >= 1 && before <= 6);
    cm_repair_report rep;
    cm_error err;
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &rep, &err), CM_OK);
    print_rep("single vertex", &rep);
    CHECK_EQ_INT(rep.flipped_before, before);
    CHECK_EQ_INT(rep.flipped_after, 0);
    CHECK_EQ_INT(flipped(&g), 0);
    CHECK(rep.moved_vertices >= 1);
    CHECK_LE(rep.moved_vertices, ring_size(&g, v, 2));
    /* The mesh is planar and uv0 its own geometry: mean-value weights
     * reproduce it, so the vertex returns home (to the solver tolerance). */
    CHECK_LE(fabs(g.uv[2 * v] - g.uv0[2 * v]) + fabs(g.uv[2 * v + 1] - g.uv0[2 * v + 1]), 1e-9);
    CHECK_EQ_INT(changed(&g, 1e-9), 0);
    CHECK_LE(rep.solver_residual, 1e-12);
    free_grid(&g);
}

/* A fold inside a crowded but correctly oriented patch: the 9x9 block
 * around the centre is shrunk by 1e-9 (its faces have 1e-18 of the mean
 * area, far below 1e-12 of it but well above the rounding of their
 * coordinates), then its centre vertex is pushed past its neighbour. Only
 * the flipped faces are bad (distortion.c's criterion, doubled): the repair
 * fixes them inside the patch and moves nothing outside it. Until
 * 2026-12-14 every face of the patch counted as bad and no region solve
 * could make them all good. */
static void test_crowded_patch(void)
{
    grid g = make_grid(21, 0);
    const double shrink = 1e-9, c = 10.0;
    for (int32_t v = 0; v < g.nv; v++) {
        int i = v % 21, j = v / 21;
        if (abs(i - 10) <= 4 && abs(j - 10) <= 4) {
            g.uv[2 * v] = c + shrink * (g.uv[2 * v] - c);
            g.uv[2 * v + 1] = c + shrink * (g.uv[2 * v + 1] - c);
        }
    }
    int32_t v = 10 * 21 + 10;
    g.uv[2 * v] += 1.4 * shrink;
    g.uv[2 * v + 1] += 0.3 * shrink;
    memcpy(g.uv0, g.uv, 2 * sizeof(double) * (size_t)g.nv);
    int64_t before = flipped(&g);
    CHECK(before >= 1 && before <= 6);
    cm_repair_report rep;
    repair_all(&g, "crowded patch", before, &rep);
    CHECK(rep.moved_vertices >= 1);
    CHECK_LE(rep.moved_vertices, ring_size(&g, v, 2));
    for (int32_t w = 0; w < g.nv; w++) {
        int i = w % 21, j = w / 21;
        if (abs(i - 10) > 4 || abs(j - 10) > 4)
            CHECK(g.uv[2 * w] == g.uv0[2 * w] && g.uv[2 * w + 1] == g.uv0[2 * w + 1]);
    }
    double *qc = malloc(sizeof(double) * (size_t)g.nf);
    cm_stats st;
    CHECK_EQ_INT(cm_distortion_compute(g.pos, g.tri, g.nf, g.uv, qc, &st, NULL), CM_OK);
    CHECK_EQ_INT(st.flipped_faces, 0);
    CHECK_EQ_INT(st.collapsed_faces, 0);
    CHECK(st.tiny_faces > 0); /* the patch is still crowded: reported, not failed */
    free(qc);
    free_grid(&g);
}

/* A vertex pushed across two rings, on a curved surface: many faces fold
 * over; the repair still ends flip-free. */
static void test_big_fold(void)
{
    grid g = make_grid(15, 3.0);
    int32_t v = 7 * 15 + 7;
    g.uv[2 * v] += 2.6;
    g.uv[2 * v + 1] -= 0.4;
    memcpy(g.uv0, g.uv, 2 * sizeof(double) * (size_t)g.nv);
    int64_t before = flipped(&g);
    CHECK(before >= 2);
    cm_repair_report rep;
    repair_all(&g, "two-ring fold", before, &rep);
    CHECK_EQ_INT(rep.moved_vertices, changed(&g, 0));
    CHECK_LE(rep.moved_vertices, ring_size(&g, v, 5));
    /* Boundary vertices are fixed: untouched. */
    for (int32_t w = 0; w < g.nv; w++)
        if (g.boundary[w]) CHECK(g.uv[2 * w] == g.uv0[2 * w] && g.uv[2 * w + 1] == g.uv0[2 * w + 1]);
    /* Quality: no face collapsed either. */
    double *qc = malloc(sizeof(double) * (size_t)g.nf);
    cm_stats st;
    CHECK_EQ_INT(cm_distortion_compute(g.pos, g.tri, g.nf, g.uv, qc, &st, NULL), CM_OK);
    CHECK_EQ_INT(st.flipped_faces, 0);
    CHECK_EQ_INT(st.collapsed_faces, 0);
    printf("two-ring fold after repair: qc max %.3f mean %.4f\n", st.qc_max, st.qc_mean);
    free(qc);

    /* Deterministic: the same input gives the same bytes. */
    double *first = malloc(2 * sizeof(double) * (size_t)g.nv);
    memcpy(first, g.uv, 2 * sizeof(double) * (size_t)g.nv);
    memcpy(g.uv, g.uv0, 2 * sizeof(double) * (size_t)g.nv);
    cm_repair_report rep2;
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &rep2, NULL), CM_OK);
    CHECK(memcmp(first, g.uv, 2 * sizeof(double) * (size_t)g.nv) == 0);
    CHECK_EQ_INT(rep2.moved_vertices, rep.moved_vertices);
    free(first);
    free_grid(&g);
}

/* Two neighbouring vertices swapped: a tangle of several vertices. */
static void test_swap(void)
{
    grid g = make_grid(12, 1.0);
    int32_t a = 6 * 12 + 5, b = a + 1;
    double t0 = g.uv[2 * a], t1 = g.uv[2 * a + 1];
    g.uv[2 * a] = g.uv[2 * b]; g.uv[2 * a + 1] = g.uv[2 * b + 1];
    g.uv[2 * b] = t0; g.uv[2 * b + 1] = t1;
    int64_t before = flipped(&g);
    CHECK(before >= 2);
    cm_repair_report rep;
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &rep, NULL), CM_OK);
    print_rep("swap", &rep);
    CHECK_EQ_INT(rep.flipped_after, 0);
    CHECK_EQ_INT(flipped(&g), 0);
    free_grid(&g);
}

/* A vortex: vertices within radius R of the centre rotated by an angle
 * falling from `twist` at the centre to 0 at R; strong twists fold many
 * faces over several rings. */
static void test_twist(double twist, double R)
{
    grid g = make_grid(21, 2.0);
    double c = 10;
    for (int32_t v = 0; v < g.nv; v++) {
        double x = g.uv[2 * v] - c, y = g.uv[2 * v + 1] - c, r = sqrt(x * x + y * y);
        if (r >= R) continue;
        double a = twist * (1 - r / R) * (1 - r / R);
        g.uv[2 * v] = c + cos(a) * x - sin(a) * y;
        g.uv[2 * v + 1] = c + sin(a) * x + cos(a) * y;
    }
    memcpy(g.uv0, g.uv, 2 * sizeof(double) * (size_t)g.nv);
    int64_t before = flipped(&g);
    CHECK(before >= 4);
    cm_repair_report rep;
    double t0 = cm_now_test();
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &rep, NULL), CM_OK);
    double dt = cm_now_test() - t0;
    char what[64];
    snprintf(what, sizeof what, "twist %.1f rad radius %.1f (%.3f s)", twist, R, dt);
    print_rep(what, &rep);
    CHECK_EQ_INT(rep.flipped_before, before);
    CHECK_EQ_INT(rep.flipped_after, 0);
    CHECK_EQ_INT(flipped(&g), 0);
    CHECK_EQ_INT(rep.moved_vertices, changed(&g, 0));
    free_grid(&g);
}

/* One free vertex whose neighbours are all fixed and scattered: the
 * region cannot grow, the Tutte position may lie outside the one-ring's
 * kernel, and the kernel fallback must find a place whenever one exists.
 * Existence is checked independently by sampling a 300 x 300 lattice. */
static void test_kernel_fallback(void)
{
    uint64_t s = 7;
    int kernel_cases = 0, unsolvable = 0, trials = 0;
    for (int trial = 0; trial < 300; trial++) {
        grid g = make_grid(7, 0);
        int32_t v = 3 * 7 + 3;
        uint8_t *fixed = malloc((size_t)g.nv);
        memset(fixed, 1, (size_t)g.nv);
        fixed[v] = 0;
        const int32_t nb[8] = {2 * 7 + 2, 2 * 7 + 3, 2 * 7 + 4, 3 * 7 + 4, 4 * 7 + 4, 4 * 7 + 3, 4 * 7 + 2, 3 * 7 + 2};
        for (int k = 0; k < 8; k++) {
            s = s * 6364136223846793005ULL + 1442695040888963407ULL;
            double r = 0.05 + 1.5 * ((double)(s >> 11) / 9007199254740992.0);
            s = s * 6364136223846793005ULL + 1442695040888963407ULL;
            double a = 1.6 * ((double)(s >> 11) / 9007199254740992.0 - 0.5); /* angular jitter */
            double x = g.uv[2 * nb[k]] - 3, y = g.uv[2 * nb[k] + 1] - 3;
            g.uv[2 * nb[k]] = 3 + r * (cos(a) * x - sin(a) * y);
            g.uv[2 * nb[k] + 1] = 3 + r * (sin(a) * x + cos(a) * y);
        }
        g.uv[2 * v] += 1.5;
        int64_t before = flipped(&g);
        /* Only faces at v may be flipped for the test to be meaningful. */
        int64_t at_v = 0;
        for (int32_t f = 0; f < g.nf; f++) {
            const int32_t *t = g.tri + 3 * f;
            if (!(cm_uv_signed_area(g.uv, t[0], t[1], t[2]) > 0)) at_v += t[0] == v || t[1] == v || t[2] == v;
        }
        if (before == 0 || at_v != before) { free(fixed); free_grid(&g); continue; }
        trials++;
        double home[2] = {g.uv[2 * v], g.uv[2 * v + 1]};
        cm_repair_report rep;
        CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, fixed, g.uv, &rep, NULL), CM_OK);
        CHECK_EQ_INT(rep.flipped_after, flipped(&g));
        CHECK_LE(rep.moved_vertices, 1);
        if (rep.kernel_moves) kernel_cases++;
        if (rep.flipped_after == 0) { free(fixed); free_grid(&g); continue; }
        /* Not repaired: then no lattice point may make v's faces positive. */
        CHECK(g.uv[2 * v] == home[0] && g.uv[2 * v + 1] == home[1]);
        int exists = 0;
        for (int i = 0; i <= 300 && !exists; i++)
            for (int j = 0; j <= 300 && !exists; j++) {
                g.uv[2 * v] = 1.5 + 3.0 * i / 300;
                g.uv[2 * v + 1] = 1.5 + 3.0 * j / 300;
                exists = 1;
                for (int32_t f = 0; f < g.nf && exists; f++) {
                    const int32_t *t = g.tri + 3 * f;
                    if (t[0] == v || t[1] == v || t[2] == v)
                        exists = cm_uv_signed_area(g.uv, t[0], t[1], t[2]) > 0;
                }
            }
        CHECK(!exists);
        unsolvable++;
        free(fixed);
        free_grid(&g);
    }
    printf("kernel fallback: %d trials, %d used the kernel, %d without any valid position\n",
           trials, kernel_cases, unsolvable);
    CHECK(trials >= 50);
    CHECK(kernel_cases >= 1);
}

/* A flipped face whose three vertices are fixed cannot be repaired: it is
 * reported in flipped_after and unrepairable_faces, and the repair still
 * fixes what it can elsewhere. */
static void test_fixed_only(void)
{
    grid g = make_grid(8, 0);
    uint8_t *fixed = calloc((size_t)g.nv, 1);
    memcpy(fixed, g.boundary, (size_t)g.nv);
    /* Face 0 is (0, 1, 9) at the grid's corner; fix its interior vertex 9
     * too and move it outside so face 0 flips. */
    int32_t f0[3] = {g.tri[0], g.tri[1], g.tri[2]};
    for (int k = 0; k < 3; k++) fixed[f0[k]] = 1;
    g.uv[2 * 9] = -0.5; /* vertex 9 = (1, 1) to (-0.5, -0.5) */
    g.uv[2 * 9 + 1] = -0.5;
    /* And an unrelated repairable fold in the interior. */
    int32_t v = 4 * 8 + 4;
    g.uv[2 * v] += 1.3;
    int64_t before = flipped(&g);
    cm_repair_report rep;
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, fixed, g.uv, &rep, NULL), CM_OK);
    print_rep("fixed-only", &rep);
    CHECK_EQ_INT(rep.flipped_before, before);
    CHECK(rep.flipped_after >= 1);
    CHECK_EQ_INT(rep.flipped_after, flipped(&g));
    int64_t all_fixed = 0;
    for (int32_t f = 0; f < g.nf; f++)
        all_fixed += cm_uv_signed_area(g.uv, g.tri[3 * f], g.tri[3 * f + 1], g.tri[3 * f + 2]) <= 0 &&
                     fixed[g.tri[3 * f]] && fixed[g.tri[3 * f + 1]] && fixed[g.tri[3 * f + 2]];
    CHECK(all_fixed >= 1);
    CHECK_EQ_INT(rep.unrepairable_faces, all_fixed);
    /* Face 0 is still flipped and its vertices did not move. */
    CHECK(cm_uv_signed_area(g.uv, g.tri[0], g.tri[1], g.tri[2]) <= 0);
    CHECK(g.uv[2 * 9] == -0.5 && g.uv[2 * 9 + 1] == -0.5);
    /* The interior fold is gone: every flipped face left has a fixed
     * vertex. */
    for (int32_t f = 0; f < g.nf; f++) {
        if (cm_uv_signed_area(g.uv, g.tri[3 * f], g.tri[3 * f + 1], g.tri[3 * f + 2]) > 0) continue;
        CHECK(fixed[g.tri[3 * f]] || fixed[g.tri[3 * f + 1]] || fixed[g.tri[3 * f + 2]]);
    }
    free(fixed);
    free_grid(&g);
}

/* Natural boundary (fixed == NULL): a boundary vertex pushed inward past
 * the first interior row. Boundary vertices may move when needed. */
static void test_natural_boundary(void)
{
    grid g = make_grid(10, 0.5);
    int32_t v = 0 * 10 + 4; /* bottom row */
    g.uv[2 * v + 1] = 1.6;
    memcpy(g.uv0, g.uv, 2 * sizeof(double) * (size_t)g.nv);
    int64_t before = flipped(&g);
    CHECK(before >= 1);
    cm_repair_report rep;
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, NULL, g.uv, &rep, NULL), CM_OK);
    print_rep("natural boundary", &rep);
    CHECK_EQ_INT(rep.flipped_after, 0);
    CHECK_EQ_INT(flipped(&g), 0);
    CHECK_EQ_INT(rep.moved_vertices, changed(&g, 0));

    /* With the boundary prescribed (all boundary vertices fixed), the same
     * fold is repaired by moving interior vertices out of the way, if at
     * all: the pushed boundary vertex itself must stay. */
    memcpy(g.uv, g.uv0, 2 * sizeof(double) * (size_t)g.nv);
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &rep, NULL), CM_OK);
    print_rep("prescribed boundary", &rep);
    CHECK(g.uv[2 * v + 1] == 1.6);
    CHECK_EQ_INT(rep.flipped_after, flipped(&g));
    free_grid(&g);

    /* An ear: corner vertex 9 of a planar 10 x 10 grid lies in one face,
     * (8, 9, 19), whose vertices are all on the boundary. Folded over, it
     * cannot be repaired with the boundary fixed; with a natural boundary
     * the boundary vertices are freed and the ear's shape is restored. */
    g = make_grid(10, 0);
    memcpy(g.uv0, g.uv, 2 * sizeof(double) * (size_t)g.nv);
    g.uv[2 * 9] = 8.5;
    g.uv[2 * 9 + 1] = 1.5;
    CHECK_EQ_INT(flipped(&g), 1);
    double *keep = malloc(2 * sizeof(double) * (size_t)g.nv);
    memcpy(keep, g.uv, 2 * sizeof(double) * (size_t)g.nv);
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &rep, NULL), CM_OK);
    print_rep("ear, boundary fixed", &rep);
    CHECK_EQ_INT(rep.flipped_after, 1);
    CHECK_EQ_INT(rep.unrepairable_faces, 1);
    CHECK(memcmp(keep, g.uv, 2 * sizeof(double) * (size_t)g.nv) == 0);
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, NULL, g.uv, &rep, NULL), CM_OK);
    print_rep("ear, natural boundary", &rep);
    CHECK_EQ_INT(rep.flipped_after, 0);
    CHECK_EQ_INT(flipped(&g), 0);
    CHECK_LE(rep.moved_vertices, 4);
    CHECK_LE(fabs(g.uv[2 * 9] - 9) + fabs(g.uv[2 * 9 + 1]), 1e-9);
    CHECK_EQ_INT(changed(&g, 1e-9), 0);
    free(keep);
    free_grid(&g);
}

/* Interior UVs replaced by uniform random points in the grid's square
 * (fixed seed): nearly every interior face folds. The boundary stays. */
static void scramble(grid *g, uint64_t seed)
{
    uint64_t s = seed;
    for (int32_t v = 0; v < g->nv; v++) {
        if (g->boundary[v]) continue;
        for (int k = 0; k < 2; k++) {
            s = s * 6364136223846793005ULL + 1442695040888963407ULL;
            g->uv[2 * v + k] = (g->n - 1) * ((double)(s >> 11) / 9007199254740992.0);
        }
    }
}

static int64_t count_nonfinite(const grid *g)
{
    int64_t n = 0;
    for (int32_t i = 0; i < 2 * g->nv; i++) n += !isfinite(g->uv[i]);
    return n;
}

/* Largest row count of one region's system: a region is at most every
 * vertex, its rows have one entry per vertex and two per incident face. */
static double max_region_entries(const grid *g) { return (double)g->nv + 6.0 * g->nf; }

/* The budget: by default (2e8 + 200 nf) a 30 x 30 scrambled grid is
 * repaired without exhausting it; with exactly the work that took, the
 * same bytes come out and the flag stays 0; one row entry less and the
 * flag is set; a budget of a twentieth leaves the rest to the kernel
 * sweeps, spends the budget to within one sweep, and still ends finite
 * with no more flips than before. */
static void test_budget(void)
{
    grid g = make_grid(30, 1.0);
    scramble(&g, 12345);
    memcpy(g.uv0, g.uv, 2 * sizeof(double) * (size_t)g.nv);
    int64_t before = flipped(&g);
    CHECK(before > g.nf / 4);
    size_t bytes = 2 * sizeof(double) * (size_t)g.nv;
    double *ref = malloc(bytes);
    cm_repair_report rep, r2;
    cm_error err;

    /* default budget, through the old entry point and the new one */
    double t0 = cm_now_test();
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &rep, &err), CM_OK);
    double dt = cm_now_test() - t0;
    printf("scrambled 30x30, default budget (%.3f s): flipped %lld -> %lld, rounds %d, sweeps %lld, kernel %lld, "
           "work %.4g of %.4g, exhausted %d\n", dt, (long long)rep.flipped_before, (long long)rep.flipped_after,
           rep.rounds, (long long)rep.solver_sweeps, (long long)rep.kernel_moves, rep.work, rep.work_budget,
           rep.budget_exhausted);
    CHECK_EQ_INT(rep.flipped_before, before);
    CHECK_EQ_INT(rep.flipped_after, 0);
    CHECK_EQ_INT(flipped(&g), 0);
    CHECK_EQ_INT(count_nonfinite(&g), 0);
    CHECK_EQ_INT(rep.budget_exhausted, 0);
    CHECK(rep.work_budget == 2e8 + 200.0 * g.nf);
    CHECK(rep.work > 0);
    CHECK_LE(rep.work, rep.work_budget);
    /* each sweep costs at least one entry per region vertex */
    CHECK(rep.work >= (double)rep.solver_sweeps);
    memcpy(ref, g.uv, bytes);
    memcpy(g.uv, g.uv0, bytes);
    cm_repair_params prm = {0};
    CHECK_EQ_INT(cm_repair_flips_params(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &prm, NULL, &r2, &err), CM_OK);
    CHECK(memcmp(ref, g.uv, bytes) == 0);
    CHECK(r2.work == rep.work);

    /* exactly the work spent: the same solves, the same result */
    memcpy(g.uv, g.uv0, bytes);
    prm.work_budget = rep.work;
    CHECK_EQ_INT(cm_repair_flips_params(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &prm, NULL, &r2, &err), CM_OK);
    CHECK_EQ_INT(r2.budget_exhausted, 0);
    CHECK(r2.work == rep.work);
    CHECK(r2.work_budget == rep.work);
    CHECK(memcmp(ref, g.uv, bytes) == 0);
    /* one entry less: the last solve stops a sweep short */
    memcpy(g.uv, g.uv0, bytes);
    prm.work_budget = rep.work - 1;
    CHECK_EQ_INT(cm_repair_flips_params(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &prm, NULL, &r2, &err), CM_OK);
    CHECK_EQ_INT(r2.budget_exhausted, 1);
    CHECK_LE(r2.work, prm.work_budget);
    CHECK_EQ_INT(count_nonfinite(&g), 0);
    CHECK_EQ_INT(r2.flipped_after, flipped(&g));

    /* a twentieth */
    memcpy(g.uv, g.uv0, bytes);
    prm.work_budget = floor(rep.work / 20);
    t0 = cm_now_test();
    CHECK_EQ_INT(cm_repair_flips_params(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &prm, NULL, &r2, &err), CM_OK);
    dt = cm_now_test() - t0;
    printf("scrambled 30x30, budget %.4g (%.3f s): flipped %lld -> %lld, rounds %d, sweeps %lld, kernel %lld, "
           "work %.4g, exhausted %d\n", prm.work_budget, dt, (long long)r2.flipped_before,
           (long long)r2.flipped_after, r2.rounds, (long long)r2.solver_sweeps, (long long)r2.kernel_moves, r2.work,
           r2.budget_exhausted);
    CHECK_EQ_INT(r2.budget_exhausted, 1);
    CHECK_LE(r2.work, prm.work_budget);
    CHECK(prm.work_budget - r2.work < max_region_entries(&g));
    /* the first region solve spends it all (a twentieth of what the default
     * run's needed); after it only kernel sweeps, at most 50 */
    CHECK(r2.solver_sweeps > 0);
    CHECK(r2.kernel_moves > 0);
    CHECK_LE(r2.rounds, 1 + 50);
    CHECK_EQ_INT(count_nonfinite(&g), 0);
    CHECK_EQ_INT(r2.flipped_after, flipped(&g));
    CHECK_LE(r2.flipped_after, before);
    /* boundary untouched */
    int moved_fixed = 0;
    for (int32_t v = 0; v < g.nv; v++)
        moved_fixed += g.boundary[v] && (g.uv[2 * v] != g.uv0[2 * v] || g.uv[2 * v + 1] != g.uv0[2 * v + 1]);
    CHECK_EQ_INT(moved_fixed, 0);
    /* deterministic under a budget too */
    memcpy(ref, g.uv, bytes);
    memcpy(g.uv, g.uv0, bytes);
    CHECK_EQ_INT(cm_repair_flips_params(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &prm, NULL, &rep, &err), CM_OK);
    CHECK(memcmp(ref, g.uv, bytes) == 0);
    CHECK(rep.work == r2.work);

    /* bad budgets */
    prm.work_budget = -1;
    CHECK_EQ_INT(cm_repair_flips_params(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &prm, NULL, &rep, &err),
                 CM_ERR_BAD_OPTION);
    prm.work_budget = NAN;
    CHECK_EQ_INT(cm_repair_flips_params(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &prm, NULL, &rep, &err),
                 CM_ERR_BAD_OPTION);
    free(ref);
    free_grid(&g);
}

/* Cancels at call `at` (0: never), snapshots the UVs there and counts
 * calls after it, which must not come. Fractions in [0, 1], never back. */
typedef struct cancel_log {
    int calls, at, after, backwards;
    double last;
    const grid *g;
    double *snap;
} cancel_log;

static int cancel_cb(void *user, cm_stage stage, double fraction)
{
    cancel_log *l = user;
    CHECK_EQ_INT(stage, CM_STAGE_REPAIR);
    CHECK(fraction >= 0 && fraction <= 1);
    if (l->at > 0 && l->calls >= l->at) { l->after++; return 1; }
    if (fraction < l->last) l->backwards++;
    l->last = fraction;
    if (++l->calls != l->at) return 0;
    memcpy(l->snap, l->g->uv, 2 * sizeof(double) * (size_t)l->g->nv);
    return 1;
}

/* Cancel at call k: CM_ERR_CANCELED, exactly k calls, finite UVs with no
 * more flips than the input, and the UVs as they were when the cancel was
 * asked (nothing moves afterwards) - or, with in_solve, as they were before
 * the solve that was running then (the input's: it is undone), which
 * differ from the snapshot since that solve had moved vertices. */
static void cancel_run(grid *g, const cm_repair_params *prm, int k, int in_solve, const char *what)
{
    size_t bytes = 2 * sizeof(double) * (size_t)g->nv;
    memcpy(g->uv, g->uv0, bytes);
    int64_t before = flipped(g);
    cancel_log l = {0, k, 0, 0, 0.0, g, malloc(bytes)};
    cm_progress pr = {cancel_cb, &l};
    cm_repair_report rep;
    cm_error err;
    double t0 = cm_now_test();
    cm_status st = cm_repair_flips_params(g->pos, g->nv, g->tri, g->nf, g->boundary, g->uv, prm, &pr, &rep, &err);
    double dt = cm_now_test() - t0;
    CHECK_EQ_INT(st, CM_ERR_CANCELED);
    CHECK_EQ_INT(l.calls, k);
    CHECK_EQ_INT(l.after, 0);
    if (in_solve) {
        CHECK(memcmp(g->uv0, g->uv, bytes) == 0);
        CHECK(memcmp(l.snap, g->uv, bytes) != 0);
    } else {
        CHECK(memcmp(l.snap, g->uv, bytes) == 0);
    }
    CHECK_EQ_INT(count_nonfinite(g), 0);
    CHECK_LE(flipped(g), before);
    CHECK_LE(rep.work, rep.work_budget);
    printf("  %s: canceled at call %d after %.3f s, work %.4g, flipped %lld -> %lld\n", what, k, dt, rep.work,
           (long long)before, (long long)flipped(g));
    free(l.snap);
}

/* Cancellation: with the default budget the one big region solve of the
 * scrambled grid reports from inside (every 1e7 row entries), so a cancel
 * at the first call stops it and undoes it (the UVs are the input's);
 * with a small budget the calls come between faces and from the kernel
 * sweeps, and a cancel at any of them stops at once. */
static void test_cancel(void)
{
    grid g = make_grid(30, 1.0);
    scramble(&g, 12345);
    memcpy(g.uv0, g.uv, 2 * sizeof(double) * (size_t)g.nv);
    size_t bytes = 2 * sizeof(double) * (size_t)g.nv;
    double *ref = malloc(bytes);
    cm_repair_report rep, r2;
    cm_error err;
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, &rep, &err), CM_OK);
    memcpy(ref, g.uv, bytes);
    CHECK(rep.work >= 2e7);   /* precondition: at least two reports inside the solve */

    cm_repair_params def = {0}, small = {0};
    small.work_budget = floor(rep.work / 20);
    const cm_repair_params *sets[2] = {&def, &small};
    const char *names[2] = {"default budget", "small budget"};
    for (int s = 0; s < 2; s++) {
        /* never canceled: same bytes as without a callback */
        memcpy(g.uv, g.uv0, bytes);
        cancel_log l = {0, 0, 0, 0, 0.0, &g, NULL};
        cm_progress pr = {cancel_cb, &l};
        CHECK_EQ_INT(cm_repair_flips_params(g.pos, g.nv, g.tri, g.nf, g.boundary, g.uv, sets[s], &pr, &r2, &err),
                     CM_OK);
        if (s == 0) {
            CHECK(memcmp(ref, g.uv, bytes) == 0);
            CHECK(r2.work == rep.work);
        }
        CHECK_EQ_INT(l.backwards, 0);
        int n = l.calls;
        printf("scrambled 30x30, %s: %d progress calls, work %.4g\n", names[s], n, r2.work);
        if (s == 0) {
            /* inside the solve: one call per 1e7 entries, before any face is done */
            CHECK(n >= 2);
            cancel_run(&g, sets[s], 1, 1, names[s]);
            cancel_run(&g, sets[s], 2, 1, names[s]);
        } else {
            CHECK(n >= 10);
            int ks[5] = {1, 3, n / 2, n - 1, n};
            for (int i = 0; i < 5; i++) cancel_run(&g, sets[s], ks[i], 0, names[s]);
        }
    }
    free(ref);
    free_grid(&g);
}

static void test_errors(void)
{
    grid g = make_grid(4, 0);
    cm_error err;
    g.tri[5] = 99;
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, g.nf, NULL, g.uv, NULL, &err), CM_ERR_INDEX_RANGE);
    CHECK_EQ_INT(err.index, 1);
    CHECK_EQ_INT(cm_repair_flips(g.pos, g.nv, g.tri, 0, NULL, g.uv, NULL, &err), CM_ERR_EMPTY);
    free_grid(&g);
}

int main(void)
{
    test_no_flips();
    test_single_vertex();
    test_crowded_patch();
    test_big_fold();
    test_swap();
    test_twist(8.0, 3.0);
    test_twist(4.0, 4.5);
    test_kernel_fallback();
    test_fixed_only();
    test_natural_boundary();
    test_budget();
    test_cancel();
    test_errors();
    return cm_test_finish("repair");
}
