/* test_tangents.c - core/io/tangents.c: MikkTSpace tangents on meshes whose
 * answer is known from geometry (flat UV maps, a mirrored island, a
 * cylinder), the reference's rules for degenerate and zero-UV-area
 * triangles and mirrored seams, the split helper, and the errors.
 * The comparison with the reference itself is tests/cli/test_tangents_reference.sh. */
#include "tangents.h"
#include "testlib.h"
#include <math.h>
#include <stdint.h>
#include <string.h>

#define PI 3.14159265358979323846

static double len3(const float *t) { return sqrt((double)t[0] * t[0] + (double)t[1] * t[1] + (double)t[2] * t[2]); }

/* Every corner: finite, unit xyz, w = +-1. Returns how many are not. */
static int count_bad(const float *t, int64_t n)
{
    int bad = 0;
    for (int64_t c = 0; c < n; c++) {
        const float *a = t + 4 * c;
        if (!(isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2])) || fabs(len3(a) - 1) > 1e-5 ||
            !(a[3] == 1.0f || a[3] == -1.0f))
            bad++;
    }
    return bad;
}

/* A unit square in the xy plane (normal +z) as two triangles; uv_of maps
 * (x, y) to the uv of each corner. */
static void flat_quad(float *pos, float *nrm, float *uv, uint32_t *idx, double m00, double m01, double m10, double m11)
{
    const float xy[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (int v = 0; v < 4; v++) {
        pos[3 * v] = xy[v][0]; pos[3 * v + 1] = xy[v][1]; pos[3 * v + 2] = 0;
        nrm[3 * v] = 0; nrm[3 * v + 1] = 0; nrm[3 * v + 2] = 1;
        uv[2 * v] = (float)(m00 * xy[v][0] + m01 * xy[v][1]);
        uv[2 * v + 1] = (float)(m10 * xy[v][0] + m11 * xy[v][1]);
    }
    const uint32_t q[6] = {0, 1, 2, 0, 2, 3};
    memcpy(idx, q, sizeof q);
}

/* (u, v) = M (x, y): the tangent is dP/du, the first column of M^-1. */
static void check_flat(double m00, double m01, double m10, double m11, float want_w)
{
    float pos[12], nrm[12], uv[8], t[24], tv[16];
    uint32_t idx[6];
    flat_quad(pos, nrm, uv, idx, m00, m01, m10, m11);
    double det = m00 * m11 - m01 * m10, ex = m11 / det, ey = -m10 / det, el = sqrt(ex * ex + ey * ey);
    cm_tangent_stats st;
    cm_error e;
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 4, idx, 6, CM_TANGENT_SIGN_MIKK, t, &st, &e), CM_OK);
    for (int c = 0; c < 6; c++) {
        CHECK_NEAR(t[4 * c], ex / el, 1e-6);
        CHECK_NEAR(t[4 * c + 1], ey / el, 1e-6);
        CHECK_NEAR(t[4 * c + 2], 0, 1e-6);
        CHECK(t[4 * c + 3] == want_w);
    }
    CHECK_EQ_INT(st.n_split_vertices, 0);
    CHECK_EQ_INT(st.n_degenerate, 0);
    CHECK_EQ_INT(st.n_default, 0);
    CHECK_EQ_INT(st.n_groups, 4); /* one fan per vertex */
    /* per vertex: the same numbers, and glTF's sign is the opposite */
    CHECK_EQ_INT(cm_tangents_mikktspace(pos, nrm, uv, 4, idx, 6, CM_TANGENT_SIGN_GLTF, tv, &st, &e), CM_OK);
    for (int v = 0; v < 4; v++) {
        CHECK_NEAR(tv[4 * v], ex / el, 1e-6);
        CHECK_NEAR(tv[4 * v + 1], ey / el, 1e-6);
        CHECK(tv[4 * v + 3] == -want_w);
    }
}

static void test_flat(void)
{
    check_flat(1, 0, 0, 1, 1.0f);                                 /* u = x: (1, 0, 0), w = +1 */
    check_flat(cos(0.5), -sin(0.5), sin(0.5), cos(0.5), 1.0f);    /* rotated 0.5 rad */
    check_flat(2, 1, 0, 1, 1.0f);                                 /* sheared and scaled */
    check_flat(-1, 0, 0, 1, -1.0f);                               /* mirrored in u: (-1, 0, 0), w = -1 */
    check_flat(1, 0, 0, -1, -1.0f);                               /* mirrored in v: (1, 0, 0), w = -1 */
}

/* Cylinder of radius 1 around y, u = phi / 2 pi, v = y, the seam column
 * split: by symmetry every tangent is exactly d/dphi. */
static void test_cylinder(void)
{
    enum { S = 24, R = 4, NV = (S + 1) * (R + 1), NI = 6 * S * R };
    static float pos[3 * NV], nrm[3 * NV], uv[2 * NV], t[4 * NI], tv[4 * NV];
    static uint32_t idx[NI];
    for (int j = 0; j <= R; j++)
        for (int i = 0; i <= S; i++) {
            int v = j * (S + 1) + i;
            double ph = 2 * PI * i / S;
            pos[3 * v] = (float)cos(ph); pos[3 * v + 1] = (float)(0.5 * j); pos[3 * v + 2] = (float)-sin(ph);
            nrm[3 * v] = (float)cos(ph); nrm[3 * v + 1] = 0; nrm[3 * v + 2] = (float)-sin(ph);
            uv[2 * v] = (float)i / S; uv[2 * v + 1] = (float)j / R;
        }
    int k = 0;
    for (int j = 0; j < R; j++)
        for (int i = 0; i < S; i++) {
            uint32_t a = (uint32_t)(j * (S + 1) + i), b = a + 1, c = a + S + 1, d = c + 1;
            idx[k++] = a; idx[k++] = b; idx[k++] = d;
            idx[k++] = a; idx[k++] = d; idx[k++] = c;
        }
    cm_tangent_stats st;
    cm_error e;
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, NV, idx, NI, CM_TANGENT_SIGN_MIKK, t, &st, &e), CM_OK);
    double worst = 0;
    int wrong_w = 0;
    for (int c = 0; c < NI; c++) {
        double ph = 2 * PI * (idx[c] % (S + 1)) / S;
        double ex = -sin(ph), ez = -cos(ph);
        double d = fabs(t[4 * c] - ex) + fabs(t[4 * c + 1]) + fabs(t[4 * c + 2] - ez);
        if (d > worst) worst = d;
        if (t[4 * c + 3] != 1.0f) wrong_w++;
    }
    CHECK_LE(worst, 1e-5);
    CHECK_EQ_INT(wrong_w, 0);
    CHECK_EQ_INT(st.n_split_vertices, 0);
    CHECK_EQ_INT(st.n_groups, NV);
    CHECK_EQ_INT(cm_tangents_mikktspace(pos, nrm, uv, NV, idx, NI, CM_TANGENT_SIGN_MIKK, tv, NULL, &e), CM_OK);
    int mismatch = 0;
    for (int c = 0; c < NI; c++)
        if (memcmp(tv + 4 * idx[c], t + 4 * c, 16) != 0) mismatch++;
    CHECK_EQ_INT(mismatch, 0);

    /* indexing does not matter: the same cylinder unindexed welds back */
    static float dp[3 * NI], dn[3 * NI], du[2 * NI], dt[4 * NI];
    for (int c = 0; c < NI; c++) {
        memcpy(dp + 3 * c, pos + 3 * idx[c], 12);
        memcpy(dn + 3 * c, nrm + 3 * idx[c], 12);
        memcpy(du + 2 * c, uv + 2 * idx[c], 8);
    }
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(dp, dn, du, NI, NULL, NI, CM_TANGENT_SIGN_MIKK, dt, NULL, &e), CM_OK);
    CHECK(memcmp(dt, t, sizeof t) == 0);

    /* corner order inside each triangle does not matter beyond rounding */
    static uint32_t rot[NI];
    static float rt[4 * NI];
    for (int f = 0; f < NI / 3; f++)
        for (int i = 0; i < 3; i++) rot[3 * f + i] = idx[3 * f + (i + 1) % 3];
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, NV, rot, NI, CM_TANGENT_SIGN_MIKK, rt, NULL, &e), CM_OK);
    double rd = 0;
    for (int f = 0; f < NI / 3; f++)
        for (int i = 0; i < 3; i++)
            for (int q = 0; q < 4; q++) {
                double dd = fabs(rt[4 * (3 * f + i) + q] - t[4 * (3 * f + (i + 1) % 3) + q]);
                if (dd > rd) rd = dd;
            }
    CHECK_LE(rd, 1e-6);
}

/* Two quads side by side sharing the edge x = 1; the right one's u mirrored
 * (u = 2 - x) so the shared vertices have one uv: they belong to two fans of
 * opposite orientation, so their corners get two tangents. */
static void test_mirror_seam(void)
{
    float pos[18], nrm[18], uv[12], t[48];
    uint32_t idx[12] = {0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4};
    for (int v = 0; v < 6; v++) {
        float x = (float)(v % 3), y = (float)(v / 3);
        pos[3 * v] = x; pos[3 * v + 1] = y; pos[3 * v + 2] = 0;
        nrm[3 * v] = 0; nrm[3 * v + 1] = 0; nrm[3 * v + 2] = 1;
        uv[2 * v] = x <= 1 ? x : 2 - x;
        uv[2 * v + 1] = y;
    }
    cm_tangent_stats st;
    cm_error e;
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 6, idx, 12, CM_TANGENT_SIGN_MIKK, t, &st, &e), CM_OK);
    for (int c = 0; c < 12; c++) {
        int right = c >= 6;
        CHECK_NEAR(t[4 * c], right ? -1 : 1, 1e-6);
        CHECK_NEAR(t[4 * c + 1], 0, 1e-6);
        CHECK(t[4 * c + 3] == (right ? -1.0f : 1.0f));
    }
    CHECK_EQ_INT(st.n_split_vertices, 2); /* vertices 1 and 4 */
    CHECK_EQ_INT(st.first_split_vertex, 1);
    CHECK_EQ_INT(count_bad(t, 12), 0);

    int32_t *src = NULL, n_out = 0;
    float *tan = NULL;
    uint32_t out[12];
    CHECK_EQ_INT(cm_tangents_split(pos, nrm, uv, 6, idx, 12, CM_TANGENT_SIGN_MIKK, &src, &tan, out, &n_out, &st, &e), CM_OK);
    CHECK_EQ_INT(n_out, 8);
    if (src && tan && n_out == 8) {
        for (int v = 0; v < 6; v++) CHECK_EQ_INT(src[v], v);
        CHECK(src[6] == 1 || src[6] == 4);
        CHECK(src[7] == 1 || src[7] == 4);
        CHECK(src[6] != src[7]);
        for (int c = 0; c < 12; c++) {
            CHECK((int32_t)out[c] < n_out && src[out[c]] == (int32_t)idx[c]);
            CHECK(memcmp(tan + 4 * out[c], t + 4 * c, 16) == 0);
        }
    }
    free(src);
    free(tan);

    /* glTF's sign is exactly the reference's negated, xyz unchanged */
    float g[48];
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 6, idx, 12, CM_TANGENT_SIGN_GLTF, g, NULL, &e), CM_OK);
    int diff = 0;
    for (int c = 0; c < 12; c++)
        if (g[4 * c] != t[4 * c] || g[4 * c + 1] != t[4 * c + 1] || g[4 * c + 2] != t[4 * c + 2] || g[4 * c + 3] != -t[4 * c + 3])
            diff++;
    CHECK_EQ_INT(diff, 0);
}

/* Degenerate and zero-UV-area triangles beside a good quad: every corner
 * finite and unit, and the reference's rules for each kind. */
static void test_degenerate(void)
{
    /* 0-3: the quad; 4: a copy of vertex 2 with another uv; 5-7: three
     * corners at one position; 8-10: a triangle whose uvs are one point
     * (zero UV area), 11-13 a collinear sliver (zero 3D area, not
     * degenerate by the reference's rule: positions differ) */
    float pos[14 * 3], nrm[14 * 3], uv[14 * 2];
    uint32_t idx[] = {0, 1, 2, 0, 2, 3,   /* good quad */
                      2, 2, 3,            /* repeated index: degenerate */
                      1, 4, 2,            /* 4 has 2's position: degenerate */
                      5, 6, 7,            /* one position, no good triangle: default */
                      8, 9, 10,           /* zero UV area, alone: default */
                      11, 12, 13};        /* collinear sliver with a UV triangle */
    flat_quad(pos, nrm, uv, idx, 1, 0, 0, 1);
    for (int v = 4; v < 14; v++) {
        nrm[3 * v] = 0; nrm[3 * v + 1] = 0; nrm[3 * v + 2] = 1;
    }
    memcpy(pos + 12, pos + 6, 12);
    uv[8] = 0.3f; uv[9] = 0.7f;
    for (int v = 5; v < 8; v++) { pos[3 * v] = 5; pos[3 * v + 1] = 5; pos[3 * v + 2] = 5; uv[2 * v] = 0.1f * v; uv[2 * v + 1] = 0; }
    for (int v = 8; v < 11; v++) { pos[3 * v] = 3 + (float)(v - 8); pos[3 * v + 1] = (float)(v == 10); pos[3 * v + 2] = 0; uv[2 * v] = 0.5f; uv[2 * v + 1] = 0.5f; }
    for (int v = 11; v < 14; v++) { pos[3 * v] = 7 + (float)(v - 11); pos[3 * v + 1] = 0; pos[3 * v + 2] = 0; }
    uv[22] = 0; uv[23] = 0; uv[24] = 1; uv[25] = 0; uv[26] = 0; uv[27] = 1;
    const int64_t ni = (int64_t)(sizeof idx / sizeof idx[0]);
    float t[4 * 21];
    cm_tangent_stats st;
    cm_error e;
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 14, idx, ni, CM_TANGENT_SIGN_MIKK, t, &st, &e), CM_OK);
    CHECK_EQ_INT(count_bad(t, ni), 0);
    CHECK_EQ_INT(st.n_degenerate, 3);
    /* corners of degenerate triangles at vertices 2 and 3 copy the quad's */
    CHECK(memcmp(t + 4 * 6, t + 4 * 2, 16) == 0);
    CHECK(memcmp(t + 4 * 7, t + 4 * 2, 16) == 0);
    CHECK(memcmp(t + 4 * 8, t + 4 * 5, 16) == 0);
    CHECK(memcmp(t + 4 * 9, t + 4 * 1, 16) == 0);
    CHECK(memcmp(t + 4 * 11, t + 4 * 2, 16) == 0);
    /* vertex 4 (degenerate only): nothing to copy, the default */
    CHECK(t[4 * 10] == 1.0f && t[4 * 10 + 1] == 0.0f && t[4 * 10 + 3] == -1.0f);
    for (int c = 12; c < 18; c++) CHECK(t[4 * c] == 1.0f && t[4 * c + 1] == 0.0f && t[4 * c + 2] == 0.0f && t[4 * c + 3] == -1.0f);
    CHECK_EQ_INT(st.n_default, 7);
    /* the sliver: projected onto the normal's plane its edges are parallel,
     * so its angles are 0 or pi: two corners weigh nothing (zero tangent in
     * the reference, repaired to unit here), the pi corner gets dP/du */
    CHECK_EQ_INT(st.n_repaired, 2);
    CHECK_NEAR(t[4 * 19], 1, 1e-6);
    CHECK_NEAR(t[4 * 19 + 1], 0, 1e-6);
}

/* Normals along the tangent direction: the projected tangent is zero, the
 * reference would output a zero vector; here a unit one perpendicular to
 * the normal (counted). */
static void test_repaired(void)
{
    float pos[12], nrm[12], uv[8], t[24];
    uint32_t idx[6];
    flat_quad(pos, nrm, uv, idx, 1, 0, 0, 1);
    for (int v = 0; v < 4; v++) { nrm[3 * v] = 1; nrm[3 * v + 1] = 0; nrm[3 * v + 2] = 0; }
    cm_tangent_stats st;
    cm_error e;
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 4, idx, 6, CM_TANGENT_SIGN_MIKK, t, &st, &e), CM_OK);
    CHECK_EQ_INT(st.n_repaired, 6);
    CHECK_EQ_INT(count_bad(t, 6), 0);
    for (int c = 0; c < 6; c++) CHECK_NEAR(t[4 * c], 0, 1e-6); /* perpendicular to (1, 0, 0) */
}

/* A zero-UV-area triangle between good ones joins their fan: its corner at
 * a shared vertex gets the fan's tangent (not the default). */
static void test_group_with_any(void)
{
    /* a fan around vertex 0: triangles (0,1,2) good, (0,2,3) zero UV area
     * (3's uv on the line through 0's and 2's), (0,3,4) good */
    float pos[15], nrm[15], uv[10], t[36];
    uint32_t idx[9] = {0, 1, 2, 0, 2, 3, 0, 3, 4};
    const float P[5][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {-1, 1}};
    const float U[5][2] = {{0, 0}, {1, 0}, {1, 1}, {2, 2}, {-1, 1}};
    for (int v = 0; v < 5; v++) {
        pos[3 * v] = P[v][0]; pos[3 * v + 1] = P[v][1]; pos[3 * v + 2] = 0;
        nrm[3 * v] = 0; nrm[3 * v + 1] = 0; nrm[3 * v + 2] = 1;
        uv[2 * v] = U[v][0]; uv[2 * v + 1] = U[v][1];
    }
    cm_tangent_stats st;
    cm_error e;
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 5, idx, 9, CM_TANGENT_SIGN_MIKK, t, &st, &e), CM_OK);
    CHECK_EQ_INT(count_bad(t, 9), 0);
    CHECK_EQ_INT(st.n_default, 0);
    /* vertex 0's three corners: one fan, one tangent */
    CHECK(memcmp(t + 0, t + 12, 16) == 0);
    CHECK(memcmp(t + 0, t + 24, 16) == 0);
    /* vertex 2's corners: in the fan of (0,1,2), the zero-area one too */
    CHECK(memcmp(t + 4 * 2, t + 4 * 4, 16) == 0);
}

/* Three triangles on one edge (non-manifold): the first two pair, the third
 * stays alone; everything finite and unit. */
static void test_nonmanifold(void)
{
    float pos[15] = {0, 0, 0, 1, 0, 0, 0.5f, 1, 0, 0.5f, -1, 0, 0.5f, 0, 1};
    float nrm[15], uv[10] = {0, 0, 1, 0, 0.5f, 1, 0.5f, -1, 0.5f, 0.3f};
    uint32_t idx[9] = {0, 1, 2, 1, 0, 3, 1, 0, 4};
    for (int v = 0; v < 5; v++) { nrm[3 * v] = 0; nrm[3 * v + 1] = 0; nrm[3 * v + 2] = 1; }
    float t[36];
    cm_error e;
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 5, idx, 9, CM_TANGENT_SIGN_MIKK, t, NULL, &e), CM_OK);
    CHECK_EQ_INT(count_bad(t, 9), 0);
}

/* Coordinates whose squares under- or overflow float: the reference's
 * arithmetic gives zero, Inf or NaN there; the output stays finite and unit. */
static void test_extreme_scale(void)
{
    const double scales[3] = {1e-25, 1e25, 3e37};
    for (int k = 0; k < 3; k++) {
        float pos[12], nrm[12], uv[8], t[24];
        uint32_t idx[6];
        flat_quad(pos, nrm, uv, idx, 1, 0, 0, 1);
        for (int i = 0; i < 12; i++) pos[i] = (float)(pos[i] * scales[k]);
        cm_tangent_stats st;
        cm_error e;
        CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 4, idx, 6, CM_TANGENT_SIGN_MIKK, t, &st, &e), CM_OK);
        CHECK_EQ_INT(count_bad(t, 6), 0);
        /* uv huge too */
        for (int i = 0; i < 8; i++) uv[i] = (float)(uv[i] * scales[k]);
        CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 4, idx, 6, CM_TANGENT_SIGN_MIKK, t, &st, &e), CM_OK);
        CHECK_EQ_INT(count_bad(t, 6), 0);
    }
}

/* A disc of 3000 triangles around one vertex: the centre's fan is larger
 * than the subgroup test's cap and is one subgroup; with uv = xy every
 * tangent is still (1, 0, 0). */
static void test_big_fan(void)
{
    enum { K = 3000 };
    static float pos[3 * (K + 1)], nrm[3 * (K + 1)], uv[2 * (K + 1)], t[4 * 3 * K];
    static uint32_t idx[3 * K];
    for (int v = 0; v <= K; v++) {
        double a = 2 * PI * v / K;
        pos[3 * v] = v == K ? 0 : (float)cos(a);
        pos[3 * v + 1] = v == K ? 0 : (float)sin(a);
        pos[3 * v + 2] = 0;
        nrm[3 * v] = 0; nrm[3 * v + 1] = 0; nrm[3 * v + 2] = 1;
        uv[2 * v] = pos[3 * v];
        uv[2 * v + 1] = pos[3 * v + 1];
    }
    for (int f = 0; f < K; f++) {
        idx[3 * f] = K;
        idx[3 * f + 1] = (uint32_t)f;
        idx[3 * f + 2] = (uint32_t)((f + 1) % K);
    }
    cm_tangent_stats st;
    cm_error e;
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, K + 1, idx, 3 * K, CM_TANGENT_SIGN_MIKK, t, &st, &e), CM_OK);
    CHECK_EQ_INT(count_bad(t, 3 * K), 0);
    CHECK_EQ_INT(st.n_split_vertices, 0);
    CHECK_EQ_INT(st.n_groups, K + 1);
    double worst = 0;
    for (int c = 0; c < 3 * K; c++) {
        double d = fabs(t[4 * c] - 1) + fabs(t[4 * c + 1]) + fabs(t[4 * c + 2]) + fabs(t[4 * c + 3] - 1);
        if (d > worst) worst = d;
    }
    CHECK_LE(worst, 1e-5);
}

static void test_errors(void)
{
    float pos[12], nrm[12], uv[8], t[32];
    uint32_t idx[6];
    cm_error e;
    cm_tangent_stats st;
    flat_quad(pos, nrm, uv, idx, 1, 0, 0, 1);
    idx[4] = 7;
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 4, idx, 6, CM_TANGENT_SIGN_MIKK, t, NULL, &e), CM_ERR_INDEX_RANGE);
    CHECK_EQ_INT(e.index, 4);
    CHECK(strstr(e.message, "index 4") != NULL);
    idx[4] = 2;
    nrm[3 * 2 + 1] = NAN;
    CHECK_EQ_INT(cm_tangents_mikktspace(pos, nrm, uv, 4, idx, 6, CM_TANGENT_SIGN_MIKK, t, NULL, &e), CM_ERR_NONFINITE);
    CHECK_EQ_INT(e.index, 2);
    CHECK(strstr(e.message, "normal") != NULL);
    nrm[3 * 2 + 1] = 0;
    uv[7] = INFINITY;
    CHECK_EQ_INT(cm_tangents_mikktspace(pos, nrm, uv, 4, idx, 6, CM_TANGENT_SIGN_MIKK, t, NULL, &e), CM_ERR_NONFINITE);
    CHECK_EQ_INT(e.index, 3);
    uv[7] = 1;
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 4, idx, 5, CM_TANGENT_SIGN_MIKK, t, NULL, &e), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, 4, NULL, 6, CM_TANGENT_SIGN_MIKK, t, NULL, &e), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(NULL, nrm, uv, 4, idx, 6, CM_TANGENT_SIGN_MIKK, t, NULL, &e), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(cm_tangents_mikktspace_corners(pos, nrm, uv, -1, idx, 6, CM_TANGENT_SIGN_MIKK, t, NULL, NULL), CM_ERR_BAD_OPTION);
    int32_t *src = (int32_t *)1;
    float *tan = (float *)1;
    int32_t n_out = 5;
    uint32_t out[6];
    idx[0] = 9;
    CHECK_EQ_INT(cm_tangents_split(pos, nrm, uv, 4, idx, 6, CM_TANGENT_SIGN_MIKK, &src, &tan, out, &n_out, NULL, &e), CM_ERR_INDEX_RANGE);
    CHECK(src == NULL && tan == NULL && n_out == 0);
    CHECK_EQ_INT(e.index, 0);
    /* no triangles: fine, and unused vertices get (1, 0, 0, 1) */
    CHECK_EQ_INT(cm_tangents_mikktspace(pos, nrm, uv, 4, idx, 0, CM_TANGENT_SIGN_MIKK, t, &st, &e), CM_OK);
    CHECK_EQ_INT(st.n_triangles, 0);
    CHECK(t[0] == 1.0f && t[1] == 0.0f && t[2] == 0.0f && t[3] == 1.0f && t[15] == 1.0f);
    /* a non-indexed primitive with unused trailing vertices */
    flat_quad(pos, nrm, uv, idx, 1, 0, 0, 1);
    CHECK_EQ_INT(cm_tangents_mikktspace(pos, nrm, uv, 4, NULL, 3, CM_TANGENT_SIGN_MIKK, t, &st, &e), CM_OK);
    CHECK_NEAR(t[0], 1, 1e-6);
    CHECK(t[12] == 1.0f && t[15] == 1.0f);
}

int main(void)
{
    test_flat();
    test_cylinder();
    test_mirror_seam();
    test_degenerate();
    test_repaired();
    test_group_with_any();
    test_nonmanifold();
    test_extreme_scale();
    test_big_fan();
    test_errors();
    return cm_test_finish("test_tangents");
}
