/* test_pipeline_shared.c - every disk mesh of ../shared/data/meshes with
 * natural, disk and rectangle boundaries: zero flipped input faces, no
 * collapsed face, every theta in (0, pi), converged residuals, boundary on
 * the circle for the disk, and the same output bytes on a second run.
 * With natural boundary, the quality target: QC mean and p99 no worse than
 * BFF's in PEERS.md (figures below; its p99 is by face count, measured).
 * Maps crowded below double precision (list below) take the crowding
 * fallback and must beat the peer that also maps them; with crowding
 * refuse they are refused with a clear error.
 * Skipped (77) without the shared data. */
#include "circlemap.h"
#include "testlib.h"
#include <math.h>
#include <string.h>

static const char *disk_meshes[] = {
    "2triangles.obj", "grid.obj", "snail.obj", "inspired_mesh.obj", "alligator.obj",
    "spot-ballcut.obj", "lilium.obj", "bunny-bottomcut.obj", "bump-domain.obj", "camelhead.obj",
};

/* BFF's default mode per PEERS.md: area-weighted QC mean (3 decimals) and
 * 99th percentile (2 decimals; it matches our p99 by face count, not the
 * area-weighted one: bunny-bottomcut 1.587 / 1.584, spot-ballcut 1.416 /
 * 1.450). A figure passes when it is at most the peer's rounded up, i.e.
 * + half a unit of its last digit. check_pinned_quality below holds the
 * figures as they are now, to four digits. */
static const struct { const char *mesh; double mean, p99; } bff[] = {
    {"camelhead.obj", 1.074, 1.29}, {"bunny-bottomcut.obj", 1.120, 1.59},
    {"spot-ballcut.obj", 1.141, 1.42}, {"lilium.obj", 1.012, 1.02},
    {"inspired_mesh.obj", 1.002, 1.01}, {"snail.obj", 1.019, 1.04},
    {"alligator.obj", 1.000, 1.00}, {"bump-domain.obj", 1.000, 1.00}, {"grid.obj", 1.000, 1.00},
};

static void check_peer_quality(const char *name, const cm_stats *st)
{
    for (size_t i = 0; i < sizeof bff / sizeof *bff; i++) {
        if (strcmp(bff[i].mesh, name) != 0) continue;
        CHECK_LE(st->qc_mean, bff[i].mean + 0.0005);
        CHECK_LE(st->qc_p99_faces, bff[i].p99 + 0.005);
        CHECK_EQ_INT(st->interior_harmonic, 1);
        if (st->qc_mean > bff[i].mean + 0.0005 || st->qc_p99_faces > bff[i].p99 + 0.005)
            fprintf(stderr, "%s: QC mean %.4f p99 (faces) %.4f against BFF %.3f / %.2f\n", name,
                    st->qc_mean, st->qc_p99_faces, bff[i].mean, bff[i].p99);
    }
}

/* The natural map's quality as it stands, to four digits: QC mean, p99
 * (area-weighted) and p99 by face count. Speed work (issue 16) must leave
 * each within half a unit of the fourth decimal; a change that moves one
 * is a change of method and updates this table on purpose. */
static const struct { const char *mesh; double mean, p99, p99_faces; } pinned[] = {
    {"2triangles.obj", 1.0000, 1.0000, 1.0000},    {"grid.obj", 1.0000, 1.0000, 1.0000},
    {"snail.obj", 1.0186, 1.0467, 1.0413},         {"inspired_mesh.obj", 1.0020, 1.0087, 1.0090},
    {"alligator.obj", 1.0000, 1.0000, 1.0000},     {"spot-ballcut.obj", 1.1399, 1.4497, 1.4164},
    {"lilium.obj", 1.0117, 1.0248, 1.0244},        {"bunny-bottomcut.obj", 1.1196, 1.5836, 1.5872},
    {"bump-domain.obj", 1.0000, 1.0000, 1.0000},   {"camelhead.obj", 1.0735, 1.2268, 1.2910},
};

static void check_pinned_quality(const char *name, const cm_stats *st)
{
    for (size_t i = 0; i < sizeof pinned / sizeof *pinned; i++) {
        if (strcmp(pinned[i].mesh, name) != 0) continue;
        const double tol = 0.5e-4 + 1e-12;
        int ok = fabs(st->qc_mean - pinned[i].mean) <= tol && fabs(st->qc_p99 - pinned[i].p99) <= tol &&
                 fabs(st->qc_p99_faces - pinned[i].p99_faces) <= tol && st->flipped_faces == 0;
        CHECK(ok);
        if (!ok)
            fprintf(stderr, "%s: QC mean %.6f p99 %.6f p99 (faces) %.6f flips %lld, pinned %.4f / %.4f / %.4f / 0\n",
                    name, st->qc_mean, st->qc_p99, st->qc_p99_faces, (long long)st->flipped_faces,
                    pinned[i].mean, pinned[i].p99, pinned[i].p99_faces);
        return;
    }
    CHECK(0); /* every disk mesh has its pinned figures */
    fprintf(stderr, "%s: no pinned quality figures\n", name);
}

/* The shared mesh dir/name, or NULL (a failed check, the reason printed). */
static cm_mesh *read_mesh(const char *dir, const char *name)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    cm_mesh *m = NULL;
    cm_error err;
    cm_status s = cm_obj_read_file(path, NULL, &m, &err);
    CHECK_EQ_INT(s, CM_OK);
    if (s != CM_OK) { fprintf(stderr, "%s: %s\n", name, err.message); return NULL; }
    return m;
}

/* Maps whose conformal version is crowded below double precision and that
 * take the crowding fallback (spread.h) by default, with DCP-circle's QC
 * mean from PEERS.md (CGAL's discrete conformal map with the boundary on a
 * circle by arc length: the peer that also gives these a valid disk; BFF's
 * disk mode flips on both). Every other map must not need the fallback.
 *  - alligator, disk: the legs and tail behind narrow necks shrink
 *    exponentially with the neck's length over its width (18 flipped, 1475
 *    collapsed faces in the conformal map; tools/disk_crowding.py sizes
 *    them at 2e-15 from the Green's function alone);
 *  - bunny-bottomcut, disk: the comb of ears and 330-degree notches on its
 *    cut (vertices 3009-3034) crowds below double precision (4 flipped, 26
 *    collapsed). */
static const struct { const char *mesh; cm_boundary_kind kind; double peer_mean; } spread_cases[] = {
    {"alligator.obj", CM_BOUNDARY_DISK, 10.7}, {"bunny-bottomcut.obj", CM_BOUNDARY_DISK, 2.77},
};

static int spread_case(const char *mesh, cm_boundary_kind kind, double *peer_mean)
{
    for (size_t i = 0; i < sizeof spread_cases / sizeof *spread_cases; i++)
        if (spread_cases[i].kind == kind && strcmp(spread_cases[i].mesh, mesh) == 0) {
            *peer_mean = spread_cases[i].peer_mean;
            return 1;
        }
    return 0;
}

static void run_one(const char *dir, const char *name, cm_boundary_kind kind)
{
    cm_mesh *m = read_mesh(dir, name);
    if (!m) return;
    cm_error err;
    cm_status s;
    cm_options o;
    memset(&o, 0, sizeof o);
    o.boundary = kind;
    char *bytes[2] = {NULL, NULL};
    size_t len[2] = {0, 0};
    for (int run = 0; run < 2; run++) {
        cm_result *r = NULL;
        s = cm_parameterize(m, &o, &r, &err);
        if (s != CM_OK) {
            fprintf(stderr, "%s %s: %s: %s\n", name, cm_boundary_name(kind), cm_status_name(s), err.message);
            CHECK_EQ_INT(s, CM_OK);
            break;
        }
        const cm_stats *st = cm_result_stats(r);
        if (run == 0) {
            printf("%-20s %-9s F=%-6lld QC mean %.4f p99 %.4f (faces %.4f) max %.4g | flips %lld (before repair %lld, "
                   "moved %lld) crossings %lld | minangle %.3g deg | QP %d it res %.1e active %lld/%lld | "
                   "Newton %d(+%d) it grad %.1e | layout %.1e | %.2f s\n",
                   name, cm_boundary_name(kind), (long long)st->triangles, st->qc_mean, st->qc_p99,
                   st->qc_p99_faces, st->qc_max,
                   (long long)st->flipped_faces, (long long)st->flipped_before_repair,
                   (long long)st->repaired_vertices, (long long)st->boundary_self_intersections,
                   st->min_uv_angle * 180 / M_PI, st->qp_iterations, st->qp_primal_residual,
                   (long long)st->qp_active_positivity, (long long)st->qp_active_delaunay,
                   st->newton_iterations, st->newton_phase1_iterations, st->newton_gradient_norm,
                   st->layout_residual, st->time_total);
            CHECK_EQ_INT(st->flipped_faces, 0);
            CHECK_EQ_INT(st->collapsed_faces, 0);
            double peer_mean = 0;
            if (spread_case(name, kind, &peer_mean)) {
                printf("%-20s %-9s spread lambda %g (%s weights, boundary weight %g), %lld bad faces "
                       "replaced; QC mean %.4f against DCP-circle's %.2f\n", name, cm_boundary_name(kind),
                       st->spread_lambda, st->spread_positive_weights ? "positive" : "cotan",
                       st->spread_boundary_weight, (long long)st->spread_bad_before, st->qc_mean, peer_mean);
                CHECK(st->spread_lambda > 0);
                CHECK(st->spread_bad_before > 0);
                CHECK_LE(st->qc_mean, peer_mean);
                CHECK_EQ_INT(st->float32_invalid_faces, 0);
            } else {
                CHECK(st->spread_lambda == 0);
                CHECK_EQ_INT(st->spread_bad_before, -1);
            }
            if (kind == CM_BOUNDARY_NATURAL) {
                check_peer_quality(name, st);
                check_pinned_quality(name, st);
            }
            CHECK(st->min_uv_angle > 0);
            CHECK(st->theta_min > 0 && st->theta_max < M_PI);
            CHECK_LE(st->qp_primal_residual, 1e-9);
            CHECK_LE(st->newton_gradient_norm, fmax(1e-10, st->newton_floor));
            /* The traversal inherits Newton's residual gradient (stiff
             * edges at the theta margin leave ~3e-10), amplified along the
             * tree (measured up to 1e-7 on bunny-bottomcut); above 1e-9 the
             * least-squares fit (layout_lsq.c) takes over: measured
             * 3e-11 .. 2.5e-10. A crowded map (alligator rectangle: faces
             * down to 1e-23 of their area share) is held to its round-off
             * floor eps D / l_min instead (there 1e-2; residual 1.4e-3). */
            CHECK_LE(st->layout_residual, fmax(1e-9, st->layout_roundoff_floor));
            CHECK(st->layout_residual <= st->layout_traversal_residual);
            /* the removed vertex next to a sharp boundary corner gave
             * inspired_mesh's disk a face of QC 73.5 (boundary.c,
             * near_ear); it is 3.1 now */
            if (kind == CM_BOUNDARY_DISK && strcmp(name, "inspired_mesh.obj") == 0)
                CHECK_LE(st->qc_max, 10.0);
            if (kind == CM_BOUNDARY_DISK) {
                const double *uv = cm_result_uv(r);
                size_t nb = 0;
                const int32_t *loop = cm_result_boundary_loop(r, &nb);
                double e = 0;
                for (size_t i = 0; i < nb; i++)
                    e = fmax(e, fabs(hypot(uv[2 * loop[i]], uv[2 * loop[i] + 1]) - 1));
                CHECK(nb >= 3);
                CHECK_LE(e, 1e-9);
            }
        }
        s = cm_obj_write(m, r, &bytes[run], &len[run], &err);
        CHECK_EQ_INT(s, CM_OK);
        cm_result_free(r);
    }
    if (bytes[0] && bytes[1]) CHECK(len[0] == len[1] && memcmp(bytes[0], bytes[1], len[0]) == 0);
    free(bytes[0]);
    free(bytes[1]);
    cm_mesh_free(m);
}

/* With crowding refuse, a spread case is the clean refusal it was before
 * the fallback: CM_ERR_FOLDED with a message, no result. */
static void run_refused(const char *dir, const char *name, cm_boundary_kind kind)
{
    cm_mesh *m = read_mesh(dir, name);
    if (!m) return;
    cm_error err;
    memset(&err, 0, sizeof err);
    cm_options o;
    memset(&o, 0, sizeof o);
    o.boundary = kind;
    o.crowding = CM_CROWDING_REFUSE;
    cm_result *r = NULL;
    cm_status s = cm_parameterize(m, &o, &r, &err);
    printf("%-20s %-9s crowding refuse: %s: %s\n", name, cm_boundary_name(kind), cm_status_name(s),
           s == CM_OK ? "succeeded" : err.message);
    CHECK_EQ_INT(s, CM_ERR_FOLDED);
    CHECK(strstr(err.message, "crowd") != NULL);
    CHECK(r == NULL);
    cm_result_free(r);
    cm_mesh_free(m);
}

int main(void)
{
    const char *dir = cm_test_shared_meshes();
    if (!dir) {
        printf("pipeline_shared: ../shared/data/meshes not found: skipped\n");
        return CM_TEST_SKIP;
    }
    const cm_boundary_kind kinds[] = {CM_BOUNDARY_NATURAL, CM_BOUNDARY_DISK, CM_BOUNDARY_RECTANGLE};
    int spread = 0;
    for (size_t i = 0; i < sizeof disk_meshes / sizeof *disk_meshes; i++)
        for (int k = 0; k < 3; k++) {
            double peer = 0;
            if (spread_case(disk_meshes[i], kinds[k], &peer)) {
                run_refused(dir, disk_meshes[i], kinds[k]);
                spread++;
            }
            run_one(dir, disk_meshes[i], kinds[k]);
        }
    printf("pipeline_shared: %d maps took the crowding fallback (refused with crowding refuse)\n", spread);
    return cm_test_finish("pipeline_shared");
}
