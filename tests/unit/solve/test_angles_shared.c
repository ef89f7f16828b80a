/* test_angles_shared.c - stage 1 (core/solve/angles.c, angles_active.c) on a real
 * mesh: the angle QP of camelhead.obj (22704 faces, a disk) from the shared
 * mesh set, with natural boundary, weighted and unweighted, on the input
 * triangulation and on its intrinsic Delaunay triangulation (the
 * pipeline's default, core/mesh/intrinsic.c). Checks every constraint, prints
 * the method, iterations, factorizations, residuals, active counts and
 * time, and compares the active set's solution with the interior point's
 * where the active set converges (max |a_as - a_ipm| <= 1e-9 rad,
 * objectives to 1e-10 relative). On the intrinsic Delaunay triangulation
 * the active set must not fall back. The OBJ is read by a minimal parser
 * here ("v x y z", "f a b c"). Exits 77 (skipped) without the shared data.
 */
#include "angles.h"
#include "circlemap_error.h"
#include "intrinsic.h"
#include "tri.h"
#include "testlib.h"
#include <string.h>

/* Minimal OBJ: positions and triangles (1-based, "a/b/c" tolerated). */
static cm_tri *read_obj(const char *path, double **pos_out)
{
    size_t len;
    char *buf = cm_test_read_file(path, &len);
    if (!buf) return NULL;
    int32_t nv = 0, nf = 0;
    for (char *l = buf; l && *l; l = strchr(l, '\n') ? strchr(l, '\n') + 1 : NULL) {
        if (l[0] == 'v' && l[1] == ' ') nv++;
        if (l[0] == 'f' && l[1] == ' ') nf++;
    }
    double *pos = malloc(3 * (size_t)nv * sizeof *pos);
    cm_tri *t = cm_tri_create(nv, nf, nv, nf);
    int32_t iv = 0, jf = 0;
    for (char *l = buf; l && *l; l = strchr(l, '\n') ? strchr(l, '\n') + 1 : NULL) {
        char *e = l + 2;
        if (l[0] == 'v' && l[1] == ' ') {
            for (int k = 0; k < 3; k++) pos[3 * iv + k] = strtod(e, &e);
            iv++;
        } else if (l[0] == 'f' && l[1] == ' ') {
            for (int k = 0; k < 3; k++) {
                t->tri[3 * jf + k] = (int32_t)strtol(e, &e, 10) - 1;
                while (*e && *e != ' ' && *e != '\t' && *e != '\n') e++;
            }
            jf++;
        }
    }
    free(buf);
    cm_tri_build_twins(t, NULL);
    for (int32_t h = 0; h < 3 * nf; h++) {
        const double *a = pos + 3 * t->tri[h], *b = pos + 3 * t->tri[cm_next(h)];
        t->len[h] = sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                         (a[2] - b[2]) * (a[2] - b[2]));
    }
    *pos_out = pos;
    return t;
}

/* must_active: the active set has to solve it; compare: and agree with
 * the interior point. */
static void solve_and_check(const char *name, const cm_tri *t, int unweighted, int must_active, int compare)
{
    int32_t nh = 3 * t->nf, nv = t->nv;
    double *alpha = malloc(nh * sizeof *alpha), *ah = malloc(nh * sizeof *ah);
    double *th = malloc(nh * sizeof *th), *target = malloc(nv * sizeof *target);
    double *sum = calloc(nv, sizeof *sum);
    uint8_t *kind = malloc(nv), *bd = calloc(nv, 1);
    cm_tri_corner_angles(t, alpha);
    for (int32_t h = 0; h < nh; h++)
        if (t->twin[h] < 0) bd[t->tri[h]] = bd[t->tri[cm_next(h)]] = 1;
    for (int32_t v = 0; v < nv; v++) {
        kind[v] = bd[v] ? CM_VROW_AT_MOST : CM_VROW_EQUAL;
        target[v] = 2 * M_PI;
    }
    cm_angle_params prm = {0};
    prm.unweighted = unweighted;
    cm_angle_report rep;
    cm_error err;
    double t0 = cm_now();
    cm_status st = cm_angles_solve(t, alpha, kind, target, &prm, NULL, ah, th, &rep, &err);
    double el = cm_now() - t0;
    CHECK_EQ_INT(st, CM_OK);
    if (st != CM_OK) fprintf(stderr, "  %s\n", err.message);
    if (must_active) CHECK_EQ_INT(rep.method, CM_ANGLE_METHOD_ACTIVE_SET);
    printf("%s %s: %s, %d iterations (active set %d, fallback reason %d), %d factorizations + %d by low-rank update, "
           "%d analyses, factor nnz %.3g; %.3f s, objective %.10g\n"
           "  primal %.2e rad, dual %.2e rad, gap %.2e rad^2; active positivity %lld, Delaunay %lld, "
           "boundary %lld; min angle %.4g, theta [%.4g, %.4g]\n",
           name, unweighted ? "unweighted" : "weighted",
           rep.method == CM_ANGLE_METHOD_ACTIVE_SET ? "active set" : "interior point", rep.iterations,
           rep.active_set_iterations, rep.fallback, rep.factorizations, rep.reused_factorizations, rep.analyses,
           rep.factor_nnz, el, rep.objective, rep.primal_residual,
           rep.dual_residual, rep.gap, (long long)rep.active_positivity, (long long)rep.active_delaunay,
           (long long)rep.active_boundary, rep.min_angle, rep.theta_min, rep.theta_max);
    CHECK_LE(rep.iterations, 40);
    int bad_face = 0, bad_vertex = 0, bad_pos = 0, bad_del = 0;
    for (int32_t f = 0; f < t->nf; f++)
        if (fabs(ah[3 * f] + ah[3 * f + 1] + ah[3 * f + 2] - M_PI) > 1e-10) bad_face++;
    for (int32_t h = 0; h < nh; h++) {
        sum[t->tri[cm_prev(h)]] += ah[h];
        if (!(ah[h] > 0) || ah[h] < rep.angle_margin - 1e-12) bad_pos++;
        int32_t g = t->twin[h];
        if (g >= 0 && (!(ah[h] + ah[g] < M_PI) || M_PI - ah[h] - ah[g] < rep.theta_margin - 1e-12)) bad_del++;
    }
    for (int32_t v = 0; v < nv; v++) {
        if (kind[v] == CM_VROW_EQUAL && fabs(sum[v] - target[v]) > 1e-10) bad_vertex++;
        if (kind[v] == CM_VROW_AT_MOST && sum[v] > target[v] - rep.theta_margin + 1e-10) bad_vertex++;
    }
    CHECK_EQ_INT(bad_face, 0);
    CHECK_EQ_INT(bad_vertex, 0);
    CHECK_EQ_INT(bad_pos, 0);
    CHECK_EQ_INT(bad_del, 0);
    CHECK_LE(rep.primal_residual, 1e-12);
    CHECK_LE(rep.dual_residual, 1e-12);
    CHECK_LE(rep.gap, 1e-12);
    if (compare && st == CM_OK) {
        double *a2 = malloc(nh * sizeof *a2);
        cm_angle_report r2;
        /* the interior point to 1e-13: at its default 1e-12 it can stop
         * 1.6e-9 rad away from the optimum (input unweighted), while the
         * active set's vertex is exact to rounding */
        prm.force_method = CM_ANGLE_FORCE_INTERIOR_POINT;
        prm.tolerance = 1e-13;
        t0 = cm_now();
        CHECK_EQ_INT(cm_angles_solve(t, alpha, kind, target, &prm, NULL, a2, th, &r2, &err), CM_OK);
        double el2 = cm_now() - t0;
        double dmax = 0;
        for (int32_t h = 0; h < nh; h++) dmax = fmax(dmax, fabs(ah[h] - a2[h]));
        CHECK_LE(dmax, 1e-9);
        CHECK_NEAR(rep.objective, r2.objective, 1e-10 * r2.objective);
        CHECK_EQ_INT(rep.active_delaunay, r2.active_delaunay);
        CHECK_EQ_INT(rep.active_positivity, r2.active_positivity);
        printf("  interior point: %d iterations, %.3f s (%.1fx the time); max |a - a_ipm| %.2e rad, "
               "objective %.10g (relative difference %.1e)\n", r2.iterations, el2, el2 / el, dmax,
               r2.objective, fabs(rep.objective - r2.objective) / r2.objective);
        free(a2);
    }
    free(alpha); free(ah); free(th); free(target); free(sum); free(kind); free(bd);
}

int main(int argc, char **argv)
{
    const char *dir = cm_test_shared_meshes();
    char path[4096];
    if (argc > 1) {
        snprintf(path, sizeof path, "%s", argv[1]); /* any triangle OBJ, for timing */
    } else {
        if (!dir) return CM_TEST_SKIP;
        snprintf(path, sizeof path, "%s/camelhead.obj", dir);
    }
    double *pos = NULL;
    cm_tri *t = read_obj(path, &pos);
    if (!t) {
        if (argc > 1) { fprintf(stderr, "cannot read %s\n", path); return 1; }
        return CM_TEST_SKIP;
    }
    printf("%s: %d vertices, %d faces\n", path, (int)t->nv, (int)t->nf);
    /* the input triangulation, weighted: long strips of slivers on which
     * the working set oscillates; the interior point then solves it */
    solve_and_check("input", t, 0, 0, 0);
    solve_and_check("input", t, 1, 0, 1);
    cm_tri *d = cm_tri_clone(t);
    cm_intrinsic_report irep;
    cm_error err;
    CHECK_EQ_INT(cm_intrinsic_delaunay(d, NULL, NULL, &irep, &err), CM_OK);
    printf("intrinsic Delaunay: %lld flips\n", (long long)irep.flips);
    solve_and_check("intrinsic Delaunay", d, 0, 1, 1);
    solve_and_check("intrinsic Delaunay", d, 1, 1, 1);
    cm_tri_free(d);
    cm_tri_free(t);
    free(pos);
    return cm_test_finish("angles_shared");
}
