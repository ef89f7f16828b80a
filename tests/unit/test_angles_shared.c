/* test_angles_shared.c - stage 1 (core/angles.c) on a real mesh: the angle
 * QP of camelhead.obj (22704 faces, a disk) from the shared mesh set, with
 * natural boundary, weighted and unweighted. Checks every constraint and
 * prints iterations, residuals, active counts and time. The OBJ is read by
 * a minimal parser here ("v x y z", "f a b c") so that this test depends
 * on angles.c alone. Exits 77 (skipped) without the shared data.
 */
#include "angles.h"
#include "error.h"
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

static void solve_and_check(const cm_tri *t, int unweighted)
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
    printf("%s: %d iterations, %.3f s (%.1f ms/iteration), objective %.6g\n"
           "  primal %.2e rad, dual %.2e rad, gap %.2e rad^2; active positivity %lld, Delaunay %lld, "
           "boundary %lld; min angle %.4g, theta [%.4g, %.4g]\n",
           unweighted ? "unweighted" : "weighted", rep.iterations, el,
           1e3 * el / (rep.iterations ? rep.iterations : 1), rep.objective, rep.primal_residual,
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
    solve_and_check(t, 0);
    solve_and_check(t, 1);
    cm_tri_free(t);
    free(pos);
    return cm_test_finish("angles_shared");
}
