/* tangents_dump.c - test-only program behind tests/cli/test_tangents_reference.sh:
 * writes the corners of a test mesh for the npm MikkTSpace reference
 * (tests/clients/mikktspace_ref.mjs) and compares core/io/tangents.c's
 * tangents with what the reference wrote.
 *
 *   tangents_dump write CASE IN.bin
 *   tangents_dump compare CASE REF.bin [--allow N] [--explain POINTS]
 *
 * CASE is "randomS" (S a seed: random triangles over a small pool of
 * vertices, see make_random), "sphere" (a UV sphere: longitude seam split like a glTF exporter
 * splits it, pole rows of their own), "mirror" (a wavy sheet whose right
 * half mirrors the left half's UVs with the mirror line's vertices shared,
 * a v seam, a band of zero-UV-area triangles and degenerate triangles) or
 * a path to an OBJ file (positions as floats, area-weighted vertex normals,
 * UVs by planar projection along z, so front and back are mirrored and
 * silhouettes have zero-area UV triangles). The mesh is indexed; IN.bin has
 * it unindexed, as the reference wants.
 *
 * compare computes the tangents three ways (indexed, unindexed, and split
 * per vertex by cm_tangents_split) and checks, per corner:
 *   - indexed == unindexed bitwise (welding makes indexing irrelevant);
 *   - the split vertices carry exactly the corner tangents, and the number
 *     of split vertices is what the corners say;
 *   - against the reference: angle between the xyz < 1e-3 rad and the same
 *     w. Corners where the reference's tangent is the zero vector must be
 *     exactly those tangents.c repaired (stats.n_repaired), and are counted
 *     apart; a corner at one of the positions listed in POINTS (the ends of
 *     edges the reference pairs differently, from tests/cli/tangents_refpairs.py)
 *     may differ and is counted as explained; of the others at most N
 *     (default 0) may differ; differing corners are listed (first 20).
 * Prints one summary line "CASE: corners C, max angle A rad, differing D,
 * explained E, reference zero Z, split vertices S, degenerate T, default U,
 * repaired R, groups G" (A over the corners neither explained nor zero in
 * the reference). Exit 0 when all checks hold, 1 otherwise, 2 for a usage
 * or file error.
 */
#include "tangents.h"
#include "circlemap.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define ANGLE_TOL 1e-3

typedef struct {
    int32_t nv;
    float *pos, *nrm, *uv;
    int64_t ni;
    uint32_t *idx;
} tmesh;

static void tmesh_free(tmesh *m) { free(m->pos); free(m->nrm); free(m->uv); free(m->idx); }

static int tmesh_alloc(tmesh *m, int32_t nv, int64_t ni)
{
    m->nv = nv;
    m->ni = ni;
    m->pos = calloc((size_t)nv * 3 + 1, sizeof(float));
    m->nrm = calloc((size_t)nv * 3 + 1, sizeof(float));
    m->uv = calloc((size_t)nv * 2 + 1, sizeof(float));
    m->idx = calloc((size_t)ni + 1, sizeof(uint32_t));
    return m->pos && m->nrm && m->uv && m->idx;
}

static void set3(float *a, double x, double y, double z) { a[0] = (float)x; a[1] = (float)y; a[2] = (float)z; }

/* Longitude-latitude sphere, glTF style: seg+1 columns (the seam column
 * twice, u = 0 and 1), rings+1 rows (each pole row seg+1 vertices of one
 * position with different u). */
static int make_sphere(tmesh *m, int seg, int rings)
{
    int32_t nv = (seg + 1) * (rings + 1);
    if (!tmesh_alloc(m, nv, 6 * (int64_t)seg * rings)) return 0;
    const double pi = 3.14159265358979323846;
    for (int j = 0; j <= rings; j++)
        for (int i = 0; i <= seg; i++) {
            int32_t v = j * (seg + 1) + i;
            double th = pi * j / rings, ph = 2 * pi * (i % seg) / seg;
            double x = sin(th) * cos(ph), y = cos(th), z = -sin(th) * sin(ph);
            set3(m->pos + 3 * v, 2 * x, 2 * y, 2 * z);
            set3(m->nrm + 3 * v, x, y, z);
            m->uv[2 * v] = (float)((double)i / seg);
            m->uv[2 * v + 1] = (float)((double)j / rings);
        }
    int64_t k = 0;
    for (int j = 0; j < rings; j++)
        for (int i = 0; i < seg; i++) {
            uint32_t a = (uint32_t)(j * (seg + 1) + i), b = a + 1, c = a + (uint32_t)(seg + 1), d = c + 1;
            /* at the poles one triangle of each quad is degenerate (two
             * corners at the pole): kept, the reference must handle it */
            m->idx[k++] = a; m->idx[k++] = c; m->idx[k++] = b;
            m->idx[k++] = b; m->idx[k++] = c; m->idx[k++] = d;
        }
    return 1;
}

/* n x n quads on a wavy sheet; left half u = x, right half u = 1 - x (the
 * mirror line's vertices shared); rows above the middle are a second UV
 * island (v shifted: the middle row duplicated); the bottom two rows have
 * one v (a band of zero-UV-area triangles around row 0); plus degenerate
 * triangles (see below). */
static int make_mirror(tmesh *m, int n)
{
    int half = n / 2;
    int32_t cols = n + 1, rows = n + 2; /* one extra row: the seam duplicate */
    int32_t nv = cols * rows + 6;
    if (!tmesh_alloc(m, nv, 6 * (int64_t)n * n + 12)) return 0;
    for (int r = 0; r < rows; r++)
        for (int i = 0; i < cols; i++) {
            int j = r <= half ? r : r - 1; /* grid row of this vertex row */
            int32_t v = r * cols + i;
            double x = (double)i / n, y = (double)j / n;
            double h = 0.15 * sin(3 * x + 1) * cos(2 * y);
            double hx = 0.45 * cos(3 * x + 1) * cos(2 * y), hy = -0.3 * sin(3 * x + 1) * sin(2 * y);
            double l = sqrt(hx * hx + hy * hy + 1);
            set3(m->pos + 3 * v, x, y, h);
            set3(m->nrm + 3 * v, -hx / l, -hy / l, 1 / l);
            double u = i <= half ? x : 1.0 - x;
            double vv = j <= 1 ? 0.0 : y;
            if (r > half) vv += 0.25; /* the upper island */
            m->uv[2 * v] = (float)u;
            m->uv[2 * v + 1] = (float)vv;
        }
    int64_t k = 0;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            int r0 = j < half ? j : j + 1; /* the upper island's rows are one further */
            uint32_t a = (uint32_t)(r0 * cols + i), b = a + 1, c = a + (uint32_t)cols, d = c + 1;
            m->idx[k++] = a; m->idx[k++] = b; m->idx[k++] = d;
            m->idx[k++] = a; m->idx[k++] = d; m->idx[k++] = c;
        }
    /* degenerate: across the v seam (two corners at one position, other
     * uv), a repeated index, and an isolated triangle whose three corners
     * share one position */
    uint32_t p = (uint32_t)(half * cols + 3), q = (uint32_t)(3 * cols + 2);
    m->idx[k++] = p; m->idx[k++] = p + (uint32_t)cols; m->idx[k++] = p + 1;
    m->idx[k++] = q; m->idx[k++] = q; m->idx[k++] = q + 1;
    int32_t iso = cols * rows;
    for (int s3 = 0; s3 < 3; s3++) {
        set3(m->pos + 3 * (iso + s3), 3, 3, 3);
        set3(m->nrm + 3 * (iso + s3), 0, 0, 1);
        m->uv[2 * (iso + s3)] = (float)(0.1 * s3);
        m->uv[2 * (iso + s3) + 1] = 0.5f;
        m->idx[k++] = (uint32_t)(iso + s3);
    }
    /* a collinear sliver with a proper UV triangle: not degenerate by the
     * reference's rule, but its corner angles are 0, pi, 0, so two of its
     * corners get the reference's zero tangent (repaired here) */
    for (int s3 = 0; s3 < 3; s3++) {
        set3(m->pos + 3 * (iso + 3 + s3), 4 + s3, 4, 0);
        set3(m->nrm + 3 * (iso + 3 + s3), 0, 0, 1);
        m->uv[2 * (iso + 3 + s3)] = s3 == 1 ? 1.0f : 0.0f;
        m->uv[2 * (iso + 3 + s3) + 1] = s3 == 2 ? 1.0f : 0.0f;
        m->idx[k++] = (uint32_t)(iso + 3 + s3);
    }
    m->ni = k;
    return 1;
}

/* Random triangles over a small pool of vertices whose attributes come from
 * small integer sets, so that the hard cases are frequent: welded
 * duplicates, repeated and coincident corners (degenerate), collinear and
 * zero-UV-area triangles, non-manifold edges, both orientations. */
static int make_random(tmesh *m, uint32_t seed)
{
    /* odd seeds: a coarser pool (more welded duplicates, more edges shared
     * by three or more triangles) */
    const int coarse = seed & 1;
    const int32_t nv = coarse ? 60 : 120;
    const int64_t nt = 400;
    const int np = coarse ? 3 : 5, nn = coarse ? 2 : 4, nu = coarse ? 3 : 5;
    if (!tmesh_alloc(m, nv, 3 * nt)) return 0;
    uint32_t x = seed;
#define RND(n) ((x = x * 1664525u + 1013904223u), (int)((x >> 8) % (uint32_t)(n)))
    static const float N[4][3] = {{0, 0, 1}, {0, 1, 0}, {0.6f, 0, 0.8f}, {-0.48f, 0.6f, 0.64f}};
    for (int32_t v = 0; v < nv; v++) {
        for (int k = 0; k < 3; k++) m->pos[3 * v + k] = (float)(RND(np) - 2);
        memcpy(m->nrm + 3 * v, N[RND(nn)], sizeof N[0]);
        m->uv[2 * v] = 0.25f * (float)RND(nu);
        m->uv[2 * v + 1] = 0.25f * (float)RND(nu);
    }
    for (int64_t c = 0; c < 3 * nt; c++) m->idx[c] = (uint32_t)RND(nv);
#undef RND
    return 1;
}

static int make_obj(tmesh *m, const char *path)
{
    cm_mesh *mesh = NULL;
    cm_error e;
    if (cm_obj_read_file(path, NULL, &mesh, &e) != CM_OK) {
        fprintf(stderr, "tangents_dump: %s: %s\n", path, e.message);
        return 0;
    }
    int32_t nv = (int32_t)cm_mesh_vertex_count(mesh);
    int64_t nt = (int64_t)cm_mesh_triangle_count(mesh);
    const double *P = cm_mesh_positions(mesh);
    const int32_t *T = cm_mesh_triangles(mesh);
    if (!tmesh_alloc(m, nv, 3 * nt)) { cm_mesh_free(mesh); return 0; }
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double *acc = calloc(3 * (size_t)nv + 1, sizeof *acc);
    if (!acc) { cm_mesh_free(mesh); return 0; }
    for (int32_t v = 0; v < nv; v++)
        for (int k = 0; k < 3; k++) {
            m->pos[3 * v + k] = (float)P[3 * v + k];
            if (P[3 * v + k] < lo[k]) lo[k] = P[3 * v + k];
            if (P[3 * v + k] > hi[k]) hi[k] = P[3 * v + k];
        }
    for (int64_t f = 0; f < nt; f++) {
        const int32_t *t = T + 3 * f;
        double e1[3], e2[3];
        for (int k = 0; k < 3; k++) { e1[k] = P[3 * t[1] + k] - P[3 * t[0] + k]; e2[k] = P[3 * t[2] + k] - P[3 * t[0] + k]; }
        double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        for (int c = 0; c < 3; c++)
            for (int k = 0; k < 3; k++) acc[3 * t[c] + k] += n[k];
        for (int c = 0; c < 3; c++) m->idx[3 * f + c] = (uint32_t)t[c];
    }
    double ext = hi[0] - lo[0] > hi[1] - lo[1] ? hi[0] - lo[0] : hi[1] - lo[1];
    if (!(ext > 0)) ext = 1;
    for (int32_t v = 0; v < nv; v++) {
        double *n = acc + 3 * v, l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (l > 0) set3(m->nrm + 3 * v, n[0] / l, n[1] / l, n[2] / l);
        else set3(m->nrm + 3 * v, 0, 0, 1);
        m->uv[2 * v] = (float)((P[3 * v] - lo[0]) / ext);
        m->uv[2 * v + 1] = (float)((P[3 * v + 1] - lo[1]) / ext);
    }
    free(acc);
    cm_mesh_free(mesh);
    return 1;
}

static int make_case(tmesh *m, const char *name)
{
    memset(m, 0, sizeof *m);
    if (strcmp(name, "sphere") == 0) return make_sphere(m, 32, 16);
    if (strcmp(name, "mirror") == 0) return make_mirror(m, 16);
    if (strncmp(name, "random", 6) == 0) return make_random(m, (uint32_t)strtoul(name + 6, NULL, 10));
    return make_obj(m, name);
}

/* The mesh unindexed: corner c's attributes at c. */
static int deindex(const tmesh *m, tmesh *d)
{
    memset(d, 0, sizeof *d);
    if (!tmesh_alloc(d, (int32_t)m->ni, 0)) return 0;
    free(d->idx);
    d->idx = NULL;
    for (int64_t c = 0; c < m->ni; c++) {
        uint32_t v = m->idx[c];
        memcpy(d->pos + 3 * c, m->pos + 3 * (size_t)v, 3 * sizeof(float));
        memcpy(d->nrm + 3 * c, m->nrm + 3 * (size_t)v, 3 * sizeof(float));
        memcpy(d->uv + 2 * c, m->uv + 2 * (size_t)v, 2 * sizeof(float));
    }
    return 1;
}

static int write_corners(const tmesh *d, const char *path)
{
    FILE *f = fopen(path, "wb");
    if (!f) { perror(path); return 0; }
    int32_t n = d->nv;
    int ok = fwrite("CMTG", 1, 4, f) == 4 && fwrite(&n, 4, 1, f) == 1 &&
             fwrite(d->pos, sizeof(float), 3 * (size_t)n, f) == 3 * (size_t)n &&
             fwrite(d->nrm, sizeof(float), 3 * (size_t)n, f) == 3 * (size_t)n &&
             fwrite(d->uv, sizeof(float), 2 * (size_t)n, f) == 2 * (size_t)n;
    if (fclose(f) != 0) ok = 0;
    return ok;
}

static float *read_ref(const char *path, int32_t n)
{
    FILE *f = fopen(path, "rb");
    if (!f) { perror(path); return NULL; }
    char magic[4];
    int32_t got = -1;
    float *t = malloc(16 * (size_t)n + 16);
    if (!t || fread(magic, 1, 4, f) != 4 || memcmp(magic, "CMTR", 4) != 0 || fread(&got, 4, 1, f) != 1 ||
        got != n || fread(t, sizeof(float), 4 * (size_t)n, f) != 4 * (size_t)n) {
        fprintf(stderr, "tangents_dump: %s: not the reference's answer for %d corners\n", path, (int)n);
        free(t);
        t = NULL;
    }
    fclose(f);
    return t;
}

static double angle_between(const float *a, const float *b)
{
    double c[3] = {(double)a[1] * b[2] - (double)a[2] * b[1], (double)a[2] * b[0] - (double)a[0] * b[2],
                   (double)a[0] * b[1] - (double)a[1] * b[0]};
    double s = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    double d = (double)a[0] * b[0] + (double)a[1] * b[1] + (double)a[2] * b[2];
    return atan2(s, d);
}

/* The positions of POINTS ("x y z" per line), *n of them; NULL path: none. */
static float *read_points(const char *path, int *n)
{
    *n = 0;
    if (!path) return NULL;
    FILE *f = fopen(path, "r");
    if (!f) { perror(path); return NULL; }
    float *p = NULL;
    double x, y, z;
    int cap = 0;
    while (fscanf(f, "%lf %lf %lf", &x, &y, &z) == 3) {
        if (*n == cap) {
            cap = cap ? 2 * cap : 16;
            float *q = realloc(p, 3 * (size_t)cap * sizeof *q);
            if (!q) break;
            p = q;
        }
        p[3 * *n] = (float)x; p[3 * *n + 1] = (float)y; p[3 * *n + 2] = (float)z;
        (*n)++;
    }
    fclose(f);
    return p;
}

static int compare(const char *name, const char *ref_path, long allow, const char *explain_path)
{
    int n_pts = 0;
    float *pts = read_points(explain_path, &n_pts);
    tmesh m, d;
    if (!make_case(&m, name)) return 2;
    if (!deindex(&m, &d)) { tmesh_free(&m); return 2; }
    int32_t nc = (int32_t)m.ni;
    float *ref = read_ref(ref_path, nc);
    float *ours = malloc(16 * (size_t)nc + 16), *flat = malloc(16 * (size_t)nc + 16);
    uint32_t *sidx = malloc(4 * (size_t)nc + 4);
    int32_t *src = NULL, n_out = 0;
    float *stan = NULL;
    cm_tangent_stats st, st2, st3;
    cm_error e;
    int fails = 0;
    if (!ref || !ours || !flat || !sidx) { fails = -1; goto done; }
    if (cm_tangents_mikktspace_corners(m.pos, m.nrm, m.uv, m.nv, m.idx, m.ni, CM_TANGENT_SIGN_MIKK, ours, &st, &e) != CM_OK ||
        cm_tangents_mikktspace_corners(d.pos, d.nrm, d.uv, d.nv, NULL, d.nv, CM_TANGENT_SIGN_MIKK, flat, &st2, &e) != CM_OK ||
        cm_tangents_split(m.pos, m.nrm, m.uv, m.nv, m.idx, m.ni, CM_TANGENT_SIGN_MIKK, &src, &stan, sidx, &n_out, &st3, &e) != CM_OK) {
        fprintf(stderr, "%s: tangents failed: %s\n", name, e.message);
        fails = -1;
        goto done;
    }
    if (memcmp(ours, flat, 16 * (size_t)nc) != 0) {
        int64_t c = 0;
        while (memcmp(ours + 4 * c, flat + 4 * c, 16) == 0) c++;
        printf("FAIL %s: indexed and unindexed tangents differ (first at corner %lld)\n", name, (long long)c);
        fails++;
    }
    /* the split mesh: every corner's vertex carries that corner's tangent,
     * from the right source vertex, and the split count is what the corners say */
    int32_t split = 0;
    {
        int64_t *first = malloc(8 * (size_t)m.nv + 8);
        uint8_t *mark = calloc((size_t)m.nv + 1, 1);
        for (int32_t v = 0; v < m.nv; v++) first[v] = -1;
        for (int64_t c = 0; c < nc; c++) {
            uint32_t v = m.idx[c], s = sidx[c];
            if ((int32_t)s >= n_out || src[s] != (int32_t)v || memcmp(stan + 4 * (size_t)s, ours + 4 * c, 16) != 0) {
                printf("FAIL %s: split vertex %u of corner %lld is wrong\n", name, s, (long long)c);
                fails++;
                break;
            }
            if (first[v] < 0) first[v] = c;
            else if (!mark[v] && memcmp(ours + 4 * first[v], ours + 4 * c, 16) != 0) { mark[v] = 1; split++; }
        }
        free(first);
        free(mark);
    }
    if (split != st.n_split_vertices || split != st3.n_split_vertices || (split > 0) != (n_out > m.nv)) {
        printf("FAIL %s: %d vertices have corners with different tangents; stats say %d, split made %d extra\n",
               name, (int)split, (int)st.n_split_vertices, (int)(n_out - m.nv));
        fails++;
    }
    double max_angle = 0;
    long differ = 0, ref_zero = 0, explained = 0;
    for (int64_t c = 0; c < nc; c++) {
        const float *a = ours + 4 * c, *b = ref + 4 * c;
        if (b[0] == 0 && b[1] == 0 && b[2] == 0 && a[3] == b[3]) {
            ref_zero++;
            continue;
        }
        double ang = angle_between(a, b);
        if (!(ang < ANGLE_TOL) || a[3] != b[3]) {
            const float *p = m.pos + 3 * (size_t)m.idx[c];
            int at = 0;
            for (int q = 0; q < n_pts && !at; q++)
                at = p[0] == pts[3 * q] && p[1] == pts[3 * q + 1] && p[2] == pts[3 * q + 2];
            if (at) {
                printf("  corner %lld (triangle %lld, vertex %u) differs at an edge the reference pairs otherwise: explained, %.3g rad\n",
                       (long long)c, (long long)(c / 3), m.idx[c], ang);
                explained++;
                continue;
            }
        }
        if (ang > max_angle) max_angle = ang;
        if (!(ang < ANGLE_TOL) || a[3] != b[3]) {
            if (differ < 20)
                printf("  corner %lld (triangle %lld, vertex %u): ours (%.6f %.6f %.6f %g) reference (%.6f %.6f %.6f %g), %.3g rad\n",
                       (long long)c, (long long)(c / 3), m.idx[c], a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3], ang);
            differ++;
        }
    }
    printf("%s: corners %lld, max angle %.3g rad, differing %ld (allowed %ld), explained %ld, reference zero %ld, split vertices %d, degenerate %lld, default %lld, repaired %lld, groups %lld\n",
           name, (long long)nc, max_angle, differ, allow, explained, ref_zero, (int)st.n_split_vertices, (long long)st.n_degenerate,
           (long long)st.n_default, (long long)st.n_repaired, (long long)st.n_groups);
    if (ref_zero != st.n_repaired) {
        printf("FAIL %s: the reference has %ld zero tangents, tangents.c repaired %lld corners\n", name, ref_zero,
               (long long)st.n_repaired);
        fails++;
    }
    if (differ > allow) {
        printf("FAIL %s: %ld corners differ from the reference by >= %g rad or in w\n", name, differ, ANGLE_TOL);
        fails++;
    }
done:
    free(pts);
    free(ref); free(ours); free(flat); free(sidx); free(src); free(stan);
    tmesh_free(&m);
    tmesh_free(&d);
    return fails < 0 ? 2 : fails > 0 ? 1 : 0;
}

int main(int argc, char **argv)
{
    if (argc >= 4 && strcmp(argv[1], "write") == 0) {
        tmesh m, d;
        if (!make_case(&m, argv[2])) return 2;
        int ok = deindex(&m, &d) && write_corners(&d, argv[3]);
        tmesh_free(&m);
        tmesh_free(&d);
        return ok ? 0 : 2;
    }
    if (argc >= 4 && strcmp(argv[1], "compare") == 0) {
        long allow = 0;
        const char *explain = NULL;
        for (int i = 4; i + 1 < argc; i += 2) {
            if (strcmp(argv[i], "--allow") == 0) allow = strtol(argv[i + 1], NULL, 10);
            else if (strcmp(argv[i], "--explain") == 0) explain = argv[i + 1];
            else { fprintf(stderr, "tangents_dump: unknown option %s\n", argv[i]); return 2; }
        }
        return compare(argv[2], argv[3], allow, explain);
    }
    fprintf(stderr, "usage: tangents_dump write CASE IN.bin | compare CASE REF.bin [--allow N] [--explain POINTS]\n");
    return 2;
}
