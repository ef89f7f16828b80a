/* test_pieces.c - tests of core/mesh/pieces.c (any triangle soup as
 * manifold, consistently oriented pieces): hand-built soups for each rule of
 * pieces.h, every piece checked by an independent manifold/orientation check
 * written here (sorted directed edges, fans by union-find over corners,
 * loops by walking boundary edges), and, when CM_SHARED_MESHES names a
 * folder, the shared meshes whose topology MANIFEST.md states. */
#include "testlib.h"
#include "circlemap.h"
#include "circlemap_error.h"
#include "mesh.h"
#include "pieces.h"
#include <stdint.h>
#include <string.h>

/* ---- the independent check --------------------------------------------- */

typedef struct dedge { int64_t key; int32_t h; } dedge;

static int64_t ekey(int32_t a, int32_t b) { return ((int64_t)a << 32) | (int64_t)(uint32_t)b; }

static int dedge_cmp(const void *x, const void *y)
{
    const dedge *s = x, *t = y;
    return (s->key > t->key) - (s->key < t->key);
}

static int32_t find_dedge(const dedge *e, int32_t n, int64_t key)
{
    int32_t lo = 0, hi = n;
    while (lo < hi) {
        int32_t mid = lo + (hi - lo) / 2;
        if (e[mid].key < key) lo = mid + 1;
        else hi = mid;
    }
    return lo < n && e[lo].key == key ? e[lo].h : -1;
}

static int32_t root(int32_t *p, int32_t x)
{
    while (p[x] != x) x = p[x] = p[p[x]];
    return x;
}

typedef struct shape { int ok; int32_t euler, loops; } shape;

/* Manifold and oriented in the vertex-index sense: each directed edge once
 * (so an undirected edge at most twice, then in opposite directions), every
 * vertex used and in one fan, boundary edges closing into loops. Also the
 * piece against the input: its faces ascending, each the input triangle
 * (reversed as (a,c,b) when face_reversed says so), vertices numbered in
 * order of first appearance. */
static shape check_piece(const cm_pieces *ps, int32_t q, const int32_t *tri_in, int32_t nv_in)
{
    const cm_piece *p = &ps->piece[q];
    shape r = {1, 0, 0};
    int32_t nh = 3 * p->nf, next_new = 0;
    for (int32_t j = 0; j < p->nf; j++) {
        int32_t f = p->face[j];
        if (j > 0 && f <= p->face[j - 1]) r.ok = 0;
        if (ps->face_piece[f] != q) r.ok = 0;
        const int32_t *t = p->tri + 3 * j, *u = tri_in + 3 * (size_t)f;
        int rev = ps->face_reversed[f];
        for (int k = 0; k < 3; k++) {
            if (t[k] < 0 || t[k] >= p->nv) { r.ok = 0; return r; }
            if (t[k] == next_new) next_new++;
            else if (t[k] > next_new) r.ok = 0;
            if (p->vert[t[k]] < 0 || p->vert[t[k]] >= nv_in) r.ok = 0;
            if (p->vert[t[k]] != u[rev && k ? 3 - k : k]) r.ok = 0;
        }
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) r.ok = 0;
    }
    if (next_new != p->nv) r.ok = 0;
    if (!r.ok) return r;
    dedge *e = malloc(((size_t)nh + 1) * sizeof *e);
    int32_t *uf = malloc(((size_t)nh + 1) * sizeof *uf);
    int32_t *cnt = calloc((size_t)p->nv + 1, sizeof *cnt);
    int32_t *out = malloc(((size_t)p->nv + 1) * sizeof *out);
    uint8_t *seen = calloc((size_t)nh + 1, 1);
    if (!e || !uf || !cnt || !out || !seen) { r.ok = 0; goto done; }
    for (int32_t h = 0; h < nh; h++) {
        int32_t nx = h % 3 == 2 ? h - 2 : h + 1;
        e[h].key = ekey(p->tri[h], p->tri[nx]);
        e[h].h = h;
        uf[h] = h;
    }
    qsort(e, (size_t)nh, sizeof *e, dedge_cmp);
    for (int32_t i = 1; i < nh; i++)
        if (e[i].key == e[i - 1].key) r.ok = 0;
    int32_t nb = 0;
    for (int32_t v = 0; v < p->nv; v++) out[v] = -1;
    for (int32_t h = 0; h < nh; h++) {
        int32_t nx = h % 3 == 2 ? h - 2 : h + 1, a = p->tri[h], b = p->tri[nx];
        int32_t g = find_dedge(e, nh, ekey(b, a));
        if (g < 0) {
            nb++;
            if (out[a] >= 0) r.ok = 0; /* two boundary edges leave a: two fans */
            out[a] = h;
            continue;
        }
        int32_t gn = g % 3 == 2 ? g - 2 : g + 1; /* g runs b -> a: corner at a is gn */
        int32_t x = root(uf, h), y = root(uf, gn);
        if (x != y) uf[x] = y;
        x = root(uf, nx);
        y = root(uf, g);
        if (x != y) uf[x] = y;
    }
    for (int32_t c = 0; c < nh; c++)
        if (root(uf, c) == c) cnt[p->tri[c]]++;
    for (int32_t v = 0; v < p->nv; v++)
        if (cnt[v] != 1) r.ok = 0;
    r.euler = p->nv - (nh + nb) / 2 + p->nf;
    for (int32_t h = 0; h < nh && r.ok; h++) {
        if (seen[h] || out[p->tri[h]] != h) continue;
        r.loops++;
        int32_t g = h, steps = 0;
        do {
            seen[g] = 1;
            int32_t nx = g % 3 == 2 ? g - 2 : g + 1;
            g = out[p->tri[nx]];
        } while (g >= 0 && g != h && ++steps <= nh);
        if (g != h) r.ok = 0;
    }
done:
    free(e);
    free(uf);
    free(cnt);
    free(out);
    free(seen);
    return r;
}

/* Every piece checked, the per-piece fields compared with the independent
 * figures, and the bookkeeping of cm_pieces against the input. Returns the
 * number of pieces that failed. */
static int check_all(const cm_pieces *ps, const int32_t *tri_in, int32_t nv, int32_t nf)
{
    int failed = 0;
    int32_t in_pieces = 0, left_out = 0, reversed = 0;
    for (int32_t q = 0; q < ps->count; q++) {
        shape s = check_piece(ps, q, tri_in, nv);
        if (!s.ok || s.euler != ps->piece[q].euler || s.loops != ps->piece[q].boundary_loops) {
            failed++;
            fprintf(stderr, "piece %d: ok %d euler %d/%d loops %d/%d\n", q, s.ok, s.euler,
                    ps->piece[q].euler, s.loops, ps->piece[q].boundary_loops);
        }
        if (q > 0 && ps->piece[q].face[0] <= ps->piece[q - 1].face[0]) failed++;
        in_pieces += ps->piece[q].nf;
    }
    for (int32_t f = 0; f < nf; f++) {
        left_out += ps->face_piece[f] < 0;
        reversed += ps->face_reversed[f];
        if (ps->face_piece[f] < 0 && ps->face_reversed[f]) failed++;
    }
    CHECK_EQ_INT(failed, 0);
    CHECK_EQ_INT(in_pieces + left_out, nf);
    CHECK_EQ_INT(left_out, ps->repeated_index_faces);
    CHECK_EQ_INT(reversed, ps->faces_reversed);
    return failed;
}

static double build_seconds; /* of the last build, without the checks */

static cm_pieces *build(const double *pos, int32_t nv, const int32_t *tri, int32_t nf)
{
    cm_pieces *ps = NULL;
    cm_error e;
    double t0 = cm_now();
    cm_status s = cm_pieces_build(pos, nv, tri, nf, &ps, &e);
    build_seconds = cm_now() - t0;
    CHECK_EQ_INT(s, CM_OK);
    if (s) {
        fprintf(stderr, "cm_pieces_build: %s\n", e.message);
        return NULL;
    }
    check_all(ps, tri, nv, nf);
    return ps;
}

/* Same input, same bytes. */
static int same_pieces(const cm_pieces *x, const cm_pieces *y, int32_t nf)
{
    if (x->count != y->count) return 0;
    if (memcmp(x->face_piece, y->face_piece, (size_t)nf * sizeof *x->face_piece)) return 0;
    if (memcmp(x->face_reversed, y->face_reversed, (size_t)nf)) return 0;
    for (int32_t q = 0; q < x->count; q++) {
        const cm_piece *a = x->piece + q, *b = y->piece + q;
        if (a->nv != b->nv || a->nf != b->nf || a->euler != b->euler ||
            a->boundary_loops != b->boundary_loops)
            return 0;
        if (memcmp(a->vert, b->vert, (size_t)a->nv * sizeof *a->vert) ||
            memcmp(a->face, b->face, (size_t)a->nf * sizeof *a->face) ||
            memcmp(a->tri, b->tri, 3 * (size_t)a->nf * sizeof *a->tri))
            return 0;
    }
    return 1;
}

/* ---- soups ----------------------------------------------------------------- */

/* An nx by ny grid of squares in the plane z = 0, two triangles each,
 * counter-clockwise seen from +z. Vertex (i, j) is j*(nx+1)+i. */
static int32_t grid(int32_t nx, int32_t ny, double *pos, int32_t *tri)
{
    for (int32_t j = 0; j <= ny; j++)
        for (int32_t i = 0; i <= nx; i++) {
            double *p = pos + 3 * (j * (nx + 1) + i);
            p[0] = i;
            p[1] = j;
            p[2] = 0;
        }
    int32_t f = 0;
    for (int32_t j = 0; j < ny; j++)
        for (int32_t i = 0; i < nx; i++) {
            int32_t a = j * (nx + 1) + i, b = a + 1, c = a + nx + 2, d = a + nx + 1;
            int32_t *t = tri + 6 * f++;
            t[0] = a; t[1] = b; t[2] = c;
            t[3] = a; t[4] = c; t[5] = d;
        }
    return 2 * f;
}

/* Unit cube, vertex x + 2y + 4z; quads counter-clockwise seen from outside,
 * two triangles each (quad q is faces 2q, 2q+1). */
static const int32_t cube_quads[6][4] = {
    {0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};

static void cube(double *pos, int32_t *tri)
{
    for (int32_t v = 0; v < 8; v++) {
        pos[3 * v] = v & 1;
        pos[3 * v + 1] = (v >> 1) & 1;
        pos[3 * v + 2] = (v >> 2) & 1;
    }
    for (int q = 0; q < 6; q++) {
        const int32_t *c = cube_quads[q];
        int32_t *t = tri + 6 * q;
        t[0] = c[0]; t[1] = c[1]; t[2] = c[2];
        t[3] = c[0]; t[4] = c[2]; t[5] = c[3];
    }
}

static void reverse_face(int32_t *tri, int32_t f)
{
    int32_t t = tri[3 * f + 1];
    tri[3 * f + 1] = tri[3 * f + 2];
    tri[3 * f + 2] = t;
}

static double det3(const double *a, const double *b, const double *c)
{
    return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
           a[2] * (b[0] * c[1] - b[1] * c[0]);
}

/* Six times the signed volume a piece encloses (positive: outward normals). */
static double piece_volume(const cm_piece *p, const double *pos)
{
    double v = 0;
    for (int32_t j = 0; j < p->nf; j++)
        v += det3(pos + 3 * (size_t)p->vert[p->tri[3 * j]], pos + 3 * (size_t)p->vert[p->tri[3 * j + 1]],
                  pos + 3 * (size_t)p->vert[p->tri[3 * j + 2]]);
    return v;
}

/* The four faces of tetrahedron (v0..v3), each oriented away from the
 * vertex it misses (by the sign of the determinant, not by any rule of the
 * code under test); face k misses v[k]. */
static void tetra(const double *pos, const int32_t v[4], int32_t out[4][3])
{
    for (int k = 0; k < 4; k++) {
        int32_t t[3], n = 0;
        for (int j = 0; j < 4; j++)
            if (j != k) t[n++] = v[j];
        const double *a = pos + 3 * t[0], *b = pos + 3 * t[1], *c = pos + 3 * t[2], *o = pos + 3 * v[k];
        double u[3], w[3], x[3];
        for (int j = 0; j < 3; j++) {
            u[j] = b[j] - a[j];
            w[j] = c[j] - a[j];
            x[j] = o[j] - a[j];
        }
        if (det3(u, w, x) > 0) { int32_t s = t[1]; t[1] = t[2]; t[2] = s; }
        memcpy(out[k], t, sizeof t);
    }
}

/* ---- cases ----------------------------------------------------------------- */

static void test_disk(void)
{
    double gpos[3 * 16], pos[3 * 16];
    int32_t tri[3 * 18], label[16];
    int32_t nf = grid(3, 3, gpos, tri), n = 0;
    /* Renumber the grid's vertices in order of first appearance, the
     * numbering of a piece, so that "unchanged" means the same bytes. */
    for (int32_t v = 0; v < 16; v++) label[v] = -1;
    for (int32_t i = 0; i < 3 * nf; i++) {
        if (label[tri[i]] < 0) {
            memcpy(pos + 3 * n, gpos + 3 * tri[i], 3 * sizeof(double));
            label[tri[i]] = n++;
        }
        tri[i] = label[tri[i]];
    }
    cm_pieces *ps = build(pos, 16, tri, nf);
    if (!ps) return;
    CHECK_EQ_INT(ps->count, 1);
    CHECK_EQ_INT(ps->components, 1);
    const cm_piece *p = ps->piece;
    CHECK_EQ_INT(p->nf, nf);
    CHECK_EQ_INT(p->nv, 16);
    CHECK_EQ_INT(p->euler, 1);
    CHECK_EQ_INT(p->boundary_loops, 1);
    /* Unchanged: the piece's triangles are the input's, byte for byte. */
    CHECK(memcmp(p->tri, tri, sizeof tri) == 0);
    int ident = 1;
    for (int32_t v = 0; v < p->nv; v++) ident &= p->vert[v] == v;
    CHECK(ident);
    CHECK_EQ_INT(ps->faces_reversed + ps->vertices_split + ps->nonmanifold_edges +
                 ps->nonmanifold_vertices + ps->orientation_cuts + ps->duplicate_faces +
                 ps->repeated_index_faces + ps->unreferenced_vertices, 0);
    CHECK_EQ_INT(ps->first_nonmanifold_edge_face, -1);
    cm_pieces *again = build(pos, 16, tri, nf);
    if (again) CHECK(same_pieces(ps, again, nf));
    cm_pieces_free(again);
    cm_pieces_free(ps);
}

static void test_two_triangles_and_bowtie(void)
{
    double pos[3 * 6] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 0, 0, 6, 0, 0, 5, 1, 0};
    int32_t two[6] = {0, 1, 2, 3, 4, 5};
    cm_pieces *ps = build(pos, 6, two, 2);
    if (ps) {
        CHECK_EQ_INT(ps->count, 2);
        CHECK_EQ_INT(ps->components, 2);
        CHECK_EQ_INT(ps->vertices_split, 0);
        CHECK(ps->piece[0].face[0] == 0 && ps->piece[1].face[0] == 1);
        CHECK(ps->piece[1].vert[0] == 3 && ps->piece[1].vert[1] == 4 && ps->piece[1].vert[2] == 5);
    }
    cm_pieces_free(ps);
    /* Bowtie: two triangles sharing vertex 0 only. */
    int32_t bow[6] = {0, 1, 2, 0, 3, 4};
    double bpos[3 * 5] = {0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0};
    ps = build(bpos, 5, bow, 2);
    if (ps) {
        CHECK_EQ_INT(ps->components, 1);
        CHECK_EQ_INT(ps->count, 2);
        CHECK_EQ_INT(ps->vertices_split, 1);
        CHECK_EQ_INT(ps->nonmanifold_vertices, 1);
        CHECK_EQ_INT(ps->nonmanifold_edges, 0);
        CHECK(ps->piece[0].vert[0] == 0 && ps->piece[1].vert[0] == 0);
    }
    cm_pieces_free(ps);
}

/* A strip of quads whose two far corners are the same vertex: one piece in
 * which that vertex appears twice (a fan plus another fan in one piece). */
static void test_pinched_strip(void)
{
    double pos[3 * 10];
    int32_t tri[3 * 8];
    int32_t nf = grid(4, 1, pos, tri); /* vertices 0..4 bottom, 5..9 top; 9 unused below */
    for (int32_t i = 0; i < 3 * nf; i++)
        if (tri[i] == 9) tri[i] = 5; /* top-right corner := top-left corner */
    cm_pieces *ps = build(pos, 9, tri, nf);
    if (ps) {
        CHECK_EQ_INT(ps->count, 1);
        CHECK_EQ_INT(ps->vertices_split, 1);
        CHECK_EQ_INT(ps->nonmanifold_vertices, 1);
        int32_t copies = 0;
        for (int32_t v = 0; v < ps->piece[0].nv; v++) copies += ps->piece[0].vert[v] == 5;
        CHECK_EQ_INT(copies, 2);
        CHECK_EQ_INT(ps->piece[0].euler, 1);
        CHECK_EQ_INT(ps->piece[0].boundary_loops, 1);
    }
    cm_pieces_free(ps);
}

/* Three faces on edge 0-1 (the x axis). Face 0 runs 0->1 with its third
 * vertex at angle 0 about +x, face 1 runs 1->0 at 90 degrees, face 2 runs
 * 0->1 at 180 (or, with flip_b, face 1 at 270). A face running 0->1 has its
 * normal turned towards increasing angle, so at 90 the wedge 90..180 is the
 * one faces 1 and 2 turn their backs to: they are glued, face 0 is cut off.
 * At 270 the back-to-back wedge is 270..360 between faces 1 and 0. */
static void test_book(void)
{
    for (int variant = 0; variant < 3; variant++) {
        double pos[3 * 5] = {0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, 0, 1, 0.5, -1, 0};
        if (variant == 1) pos[3 * 3 + 2] = -1; /* face 1's apex at 270 degrees */
        int32_t tri[9] = {0, 1, 2, 1, 0, 3, 0, 1, 4};
        cm_pieces *ps = build(variant == 2 ? NULL : pos, 5, tri, 3);
        if (!ps) continue;
        CHECK_EQ_INT(ps->nonmanifold_edges, 1);
        CHECK_EQ_INT(ps->first_nonmanifold_edge_face, 0);
        CHECK_EQ_INT(ps->components, 1);
        if (variant == 2) { /* no positions: all cut apart */
            CHECK_EQ_INT(ps->count, 3);
            CHECK_EQ_INT(ps->vertices_split, 4);
        } else {
            CHECK_EQ_INT(ps->count, 2);
            CHECK_EQ_INT(ps->vertices_split, 2);
            CHECK_EQ_INT(ps->nonmanifold_vertices, 2);
            int32_t alone = variant == 0 ? 0 : 2;
            CHECK(ps->face_piece[1] == ps->face_piece[3 - alone - 1]);
            CHECK(ps->face_piece[alone] != ps->face_piece[1]);
            CHECK_EQ_INT(ps->piece[ps->face_piece[1]].nf, 2);
            CHECK_EQ_INT(ps->piece[ps->face_piece[1]].euler, 1);
            CHECK_EQ_INT(ps->faces_reversed, 0);
        }
        cm_pieces_free(ps);
    }
    /* Two apexes at the same angle: the order is undefined, all cut apart. */
    double pos[3 * 5] = {0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, 2, 0, 0.5, -1, 0};
    int32_t tri[9] = {0, 1, 2, 1, 0, 3, 0, 1, 4};
    cm_pieces *ps = build(pos, 5, tri, 3);
    if (ps) CHECK_EQ_INT(ps->count, 3);
    cm_pieces_free(ps);
}

/* Two tetrahedra sharing edge 0-1 (the x axis): A's wedge spans angles
 * 0..90 about +x, B's 180..270. The faces at the edge are listed
 * interleaved (A, B, A, B), so pairing in input order would glue A to B.
 * Glued by angle, each tetrahedron closes on its own: two closed pieces.
 * With slivers (tetrahedra with apexes at 30/60 and 210/240, inside A's and
 * B's wedges) the maximum matching around the edge glues A to B across the
 * empty wedges; the copies of 0 and 1 are then joined by two edges, the edge
 * is cut apart and each tetrahedron's two faces glued again between its own
 * copies: four closed pieces. Without positions, all cut apart, and the same
 * re-gluing gives two closed tetrahedra. */
static void test_wedges(void)
{
    double c30 = cos(M_PI / 6), s30 = 0.5;
    double pos[3 * 10] = {0, 0, 0, 1, 0, 0,
                          0.5, 1, 0, 0.5, 0, 1,          /* A: 0 and 90 degrees */
                          0.5, -1, 0, 0.5, 0, -1,        /* B: 180 and 270 */
                          0.5, c30, s30, 0.5, s30, c30,  /* sliver in A: 30 and 60 */
                          0.5, -c30, -s30, 0.5, -s30, -c30}; /* in B: 210 and 240 */
    int32_t va[4] = {0, 1, 2, 3}, vb[4] = {0, 1, 4, 5}, vs[4] = {0, 1, 6, 7}, vt[4] = {0, 1, 8, 9};
    int32_t ta[4][3], tb[4][3], ts[4][3], tt[4][3];
    tetra(pos, va, ta);
    tetra(pos, vb, tb);
    tetra(pos, vs, ts);
    tetra(pos, vt, tt);
    /* Faces 2 and 3 of each tetrahedron contain edge 0-1 (they miss v2, v3). */
    int32_t tri[3 * 16];
    const int32_t (*order[8])[3] = {&ta[2], &tb[2], &ta[3], &tb[3], &ta[0], &ta[1], &tb[0], &tb[1]};
    for (int i = 0; i < 8; i++) memcpy(tri + 3 * i, *order[i], 3 * sizeof(int32_t));
    for (int pass = 0; pass < 2; pass++) {
        cm_pieces *ps = build(pass ? NULL : pos, 10, tri, 8);
        if (!ps) continue;
        CHECK_EQ_INT(ps->count, 2);
        CHECK_EQ_INT(ps->nonmanifold_edges, 1);
        CHECK_EQ_INT(ps->vertices_split, 2);
        CHECK(ps->face_piece[0] == ps->face_piece[2] && ps->face_piece[0] == ps->face_piece[4] &&
              ps->face_piece[0] == ps->face_piece[5]);
        CHECK(ps->face_piece[1] == ps->face_piece[3] && ps->face_piece[1] == ps->face_piece[6] &&
              ps->face_piece[1] == ps->face_piece[7]);
        CHECK(ps->face_piece[0] != ps->face_piece[1]);
        for (int32_t q = 0; q < ps->count; q++) {
            CHECK_EQ_INT(ps->piece[q].euler, 2);
            CHECK_EQ_INT(ps->piece[q].boundary_loops, 0);
            CHECK(piece_volume(ps->piece + q, pos) > 0);
        }
        CHECK_EQ_INT(ps->faces_reversed, 0);
        cm_pieces_free(ps);
    }
    int32_t tri2[3 * 16];
    const int32_t (*order2[16])[3] = {&ta[2], &tb[2], &ts[2], &tt[2], &ta[3], &tb[3], &ts[3], &tt[3],
                                      &ta[0], &ta[1], &tb[0], &tb[1], &ts[0], &ts[1], &tt[0], &tt[1]};
    for (int i = 0; i < 16; i++) memcpy(tri2 + 3 * i, *order2[i], 3 * sizeof(int32_t));
    cm_pieces *ps = build(pos, 10, tri2, 16);
    if (ps) {
        CHECK_EQ_INT(ps->count, 4);
        CHECK_EQ_INT(ps->vertices_split, 6);
        for (int32_t t = 0; t < 4; t++) {
            int32_t q = ps->face_piece[t];
            CHECK(ps->face_piece[t + 4] == q && ps->face_piece[8 + 2 * t] == q &&
                  ps->face_piece[9 + 2 * t] == q);
        }
        for (int32_t q = 0; q < ps->count; q++) {
            CHECK_EQ_INT(ps->piece[q].nf, 4);
            CHECK_EQ_INT(ps->piece[q].euler, 2);
            CHECK_EQ_INT(ps->piece[q].boundary_loops, 0);
        }
    }
    cm_pieces_free(ps);
}

static void test_cube_orientation(void)
{
    double pos[24];
    int32_t tri[36];
    /* One face reversed: fixed. */
    cube(pos, tri);
    reverse_face(tri, 7);
    cm_pieces *ps = build(pos, 8, tri, 12);
    if (ps) {
        CHECK_EQ_INT(ps->count, 1);
        CHECK_EQ_INT(ps->faces_reversed, 1);
        CHECK_EQ_INT(ps->face_reversed[7], 1);
        CHECK_EQ_INT(ps->piece[0].euler, 2);
        CHECK_EQ_INT(ps->piece[0].boundary_loops, 0);
        CHECK(piece_volume(ps->piece, pos) > 0);
        CHECK_EQ_INT(ps->orientation_cuts, 0);
    }
    cm_pieces_free(ps);
    /* Four of six sides (8 of 12 faces) reversed: the majority stays, the
     * other 4 faces turn and the cube comes out inside-out. */
    cube(pos, tri);
    for (int32_t f = 2; f < 10; f++) reverse_face(tri, f);
    ps = build(pos, 8, tri, 12);
    if (ps) {
        CHECK_EQ_INT(ps->faces_reversed, 4);
        CHECK(ps->face_reversed[0] && ps->face_reversed[1] && ps->face_reversed[10] &&
              ps->face_reversed[11]);
        CHECK(piece_volume(ps->piece, pos) < 0);
    }
    cm_pieces_free(ps);
    /* Three sides reversed, faces 0-5: a tie, face 0 keeps its own. */
    cube(pos, tri);
    for (int32_t f = 0; f < 6; f++) reverse_face(tri, f);
    ps = build(pos, 8, tri, 12);
    if (ps) {
        CHECK_EQ_INT(ps->faces_reversed, 6);
        CHECK_EQ_INT(ps->face_reversed[0], 0);
        CHECK(piece_volume(ps->piece, pos) < 0);
    }
    cm_pieces_free(ps);
}

static void test_cylinder_and_moebius(void)
{
    enum { N = 6 };
    double pos[3 * 2 * N];
    int32_t tri[3 * 2 * N];
    for (int twist = 0; twist < 2; twist++) {
        /* top_i = i, bottom_i = N + i; a twisted band swaps them at the seam. */
        for (int32_t i = 0; i < N; i++) {
            double th = 2 * M_PI * i / N, ct = twist ? cos(th / 2) : 0, st = twist ? sin(th / 2) : 1;
            for (int s = 0; s < 2; s++) {
                double off = s ? -0.3 : 0.3, *p = pos + 3 * (s * N + i);
                p[0] = (1 + off * ct) * cos(th);
                p[1] = (1 + off * ct) * sin(th);
                p[2] = off * st;
            }
        }
        for (int32_t i = 0; i < N; i++) {
            int32_t t0 = i, b0 = N + i, t1 = (i + 1) % N, b1 = N + (i + 1) % N;
            if (twist && i == N - 1) { t1 = N; b1 = 0; }
            int32_t *t = tri + 6 * i;
            t[0] = t0; t[1] = b0; t[2] = b1;
            t[3] = t0; t[4] = b1; t[5] = t1;
        }
        cm_pieces *ps = build(pos, 2 * N, tri, 2 * N);
        if (!ps) continue;
        CHECK_EQ_INT(ps->count, 1);
        CHECK_EQ_INT(ps->orientation_cuts, twist ? 1 : 0);
        CHECK_EQ_INT(ps->piece[0].euler, twist ? 1 : 0);
        CHECK_EQ_INT(ps->piece[0].boundary_loops, twist ? 1 : 2);
        CHECK_EQ_INT(ps->vertices_split, twist ? 2 : 0);
        CHECK_EQ_INT(ps->nonmanifold_vertices, 0);
        cm_pieces_free(ps);
    }
}

static void test_duplicates(void)
{
    double pos[3 * 5] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 9, 9, 9};
    /* A square, a copy of face 0 (rotated) and an opposite copy of face 1. */
    int32_t tri[12] = {0, 1, 2, 0, 2, 3, 1, 2, 0, 0, 3, 2};
    cm_pieces *ps = build(pos, 5, tri, 4);
    if (ps) {
        CHECK_EQ_INT(ps->duplicate_faces, 2);
        CHECK_EQ_INT(ps->count, 3);
        CHECK(ps->face_piece[0] == ps->face_piece[1]);
        CHECK(ps->face_piece[2] != ps->face_piece[0] && ps->face_piece[3] != ps->face_piece[0] &&
              ps->face_piece[2] != ps->face_piece[3]);
        CHECK_EQ_INT(ps->piece[ps->face_piece[0]].euler, 1);
        CHECK_EQ_INT(ps->piece[ps->face_piece[2]].nf, 1);
        CHECK_EQ_INT(ps->vertices_split, 6);
        CHECK_EQ_INT(ps->nonmanifold_edges, 0);
        CHECK_EQ_INT(ps->nonmanifold_vertices, 0);
        CHECK_EQ_INT(ps->faces_reversed, 0);
        CHECK_EQ_INT(ps->unreferenced_vertices, 1);
    }
    cm_pieces_free(ps);
    /* A pillow: two opposite copies of one triangle stay two open triangles. */
    int32_t pillow[6] = {0, 1, 2, 0, 2, 1};
    ps = build(pos, 3, pillow, 2);
    if (ps) {
        CHECK_EQ_INT(ps->count, 2);
        CHECK_EQ_INT(ps->duplicate_faces, 1);
        for (int32_t q = 0; q < ps->count; q++) {
            CHECK_EQ_INT(ps->piece[q].boundary_loops, 1);
            CHECK_EQ_INT(ps->piece[q].euler, 1);
        }
        CHECK_EQ_INT(ps->faces_reversed, 0);
    }
    cm_pieces_free(ps);
}

static void test_repeated_index(void)
{
    double pos[3 * 5] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 2, 2, 0};
    int32_t tri[12] = {0, 1, 2, 3, 3, 4, 0, 2, 3, 1, 1, 1};
    cm_pieces *ps = build(pos, 5, tri, 4);
    if (ps) {
        CHECK_EQ_INT(ps->repeated_index_faces, 2);
        CHECK_EQ_INT(ps->face_piece[1], -1);
        CHECK_EQ_INT(ps->face_piece[3], -1);
        CHECK_EQ_INT(ps->count, 1);
        CHECK_EQ_INT(ps->piece[0].nf, 2);
        CHECK_EQ_INT(ps->unreferenced_vertices, 1); /* vertex 4 is only in face 1 */
        CHECK_EQ_INT(ps->components, 1);
    }
    cm_pieces_free(ps);
    /* Nothing but such faces: no pieces, not an error. */
    ps = build(pos, 5, tri + 9, 1);
    if (ps) {
        CHECK_EQ_INT(ps->count, 0);
        CHECK_EQ_INT(ps->unreferenced_vertices, 5);
    }
    cm_pieces_free(ps);
}

static void test_errors(void)
{
    double pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    int32_t tri[9] = {0, 1, 2, 0, 2, 1, 2, 7, 0};
    cm_pieces *ps = (cm_pieces *)&ps;
    cm_error e;
    CHECK_EQ_INT(cm_pieces_build(pos, 3, tri, 3, &ps, &e), CM_ERR_INDEX_RANGE);
    CHECK_EQ_INT(e.status, CM_ERR_INDEX_RANGE);
    CHECK_EQ_INT(e.index, 2);
    CHECK(strstr(e.message, "face 2") != NULL);
    CHECK(ps == NULL);
    tri[4] = -1;
    CHECK_EQ_INT(cm_pieces_build(pos, 3, tri, 3, &ps, &e), CM_ERR_INDEX_RANGE);
    CHECK_EQ_INT(e.index, 1);
    CHECK_EQ_INT(cm_pieces_build(pos, 3, tri, 0, &ps, &e), CM_ERR_EMPTY);
    CHECK(ps == NULL);
    CHECK_EQ_INT(cm_pieces_build(pos, 3, tri, 0, &ps, NULL), CM_ERR_EMPTY);
    cm_pieces_free(NULL);
}

/* A face subset of a large vertex array (the partitioner's case): the grid's
 * vertices scattered over 200,000 indices give the same pieces, with vert
 * pointing at the scattered indices. */
static void test_subset_of_large_array(void)
{
    enum { NV = 200000 };
    double gpos[3 * 25];
    int32_t gtri[3 * 32];
    int32_t nf = grid(4, 4, gpos, gtri);
    double *pos = calloc(3 * (size_t)NV, sizeof *pos);
    int32_t map[25], tri[3 * 32];
    if (!pos) { CHECK(pos != NULL); return; }
    for (int32_t v = 0; v < 25; v++) {
        map[v] = (int32_t)((v * 7919 + 65530) % NV); /* spans both 16-bit halves */
        memcpy(pos + 3 * map[v], gpos + 3 * v, 3 * sizeof(double));
    }
    for (int32_t i = 0; i < 3 * nf; i++) tri[i] = map[gtri[i]];
    cm_pieces *a = build(gpos, 25, gtri, nf), *b = build(pos, NV, tri, nf);
    if (a && b) {
        CHECK_EQ_INT(b->unreferenced_vertices, NV - 25);
        CHECK_EQ_INT(a->count, b->count);
        CHECK_EQ_INT(a->piece[0].nv, b->piece[0].nv);
        CHECK(memcmp(a->piece[0].tri, b->piece[0].tri, 3 * (size_t)nf * sizeof(int32_t)) == 0);
        int same = 1;
        for (int32_t v = 0; v < a->piece[0].nv; v++) same &= b->piece[0].vert[v] == map[a->piece[0].vert[v]];
        CHECK(same);
        CHECK_EQ_INT(b->piece[0].euler, 1);
    }
    cm_pieces_free(a);
    cm_pieces_free(b);
    free(pos);
}

/* Random soups on a few vertices (many non-manifold edges and vertices,
 * duplicates, both orientations, repeated indices): every piece must pass
 * the independent check, with positions, on a flat layout (many angles
 * equal) and without positions. A fixed linear congruential sequence keeps
 * the cases the same from run to run. */
static void test_random_soups(void)
{
    uint32_t seed = 12345;
#define NEXT() (seed = seed * 1664525u + 1013904223u, seed >> 8)
    int failed = 0, nonmanifold = 0;
    for (int trial = 0; trial < 300; trial++) {
        int32_t nv = 4 + (int32_t)(NEXT() % 9), nf = 1 + (int32_t)(NEXT() % 40);
        double pos[3 * 12];
        int32_t tri[3 * 40];
        for (int32_t i = 0; i < 3 * nv; i++)
            pos[i] = trial % 3 == 1 && i % 3 == 2 ? 0 : (double)(NEXT() % 1000) / 999.0;
        for (int32_t i = 0; i < 3 * nf; i++) tri[i] = (int32_t)(NEXT() % (uint32_t)nv);
        cm_pieces *ps = NULL;
        cm_error e;
        cm_status s = cm_pieces_build(trial % 3 == 2 ? NULL : pos, nv, tri, nf, &ps, &e);
        if (s != CM_OK) { failed++; fprintf(stderr, "trial %d: %s\n", trial, e.message); continue; }
        failed += check_all(ps, tri, nv, nf) != 0;
        nonmanifold += ps->nonmanifold_edges > 0;
        cm_pieces_free(ps);
    }
#undef NEXT
    CHECK_EQ_INT(failed, 0);
    CHECK(nonmanifold > 100); /* the soups do exercise rule 4 */
}

/* ---- shared meshes --------------------------------------------------------- */

typedef struct expect {
    const char *file;
    int32_t count, loops, euler, unreferenced, nonmanifold_vertices, vertices_split;
} expect;

static void test_shared(const char *dir)
{
    /* From MANIFEST.md: cow is closed genus 0 but for one pinch vertex; the
     * bunny has 5 scan holes and 1113 unreferenced vertices; beetle-alt 11
     * loops, halftunnel 3 (its quads fan-triangulated), 3holes closed genus
     * 3. All are one component; euler = 2 - 2g - loops. */
    static const expect cases[] = {
        {"cow-nonmanifold.obj", 1, 0, 2, 0, 1, 1},
        {"stanford-bunny.obj", 1, 5, -3, 1113, 0, 0},
        {"beetle-alt.obj", 1, 11, -9, 0, 0, 0},
        {"halftunnel.obj", 1, 3, -1, 0, 0, 0},
        {"3holes.obj", 1, 0, -4, 0, 0, 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", dir, cases[i].file);
        cm_mesh *m = NULL;
        cm_error e;
        cm_status s = cm_obj_read_file(path, NULL, &m, &e);
        CHECK_EQ_INT(s, CM_OK);
        if (s) { fprintf(stderr, "%s: %s\n", path, e.message); continue; }
        cm_pieces *ps = build(m->pos, m->nv, m->tri, m->nf);
        if (ps) {
            printf("%s: %d faces, %d pieces, euler %d, loops %d, split %d, %.1f ms\n", cases[i].file,
                   m->nf, ps->count, ps->piece[0].euler, ps->piece[0].boundary_loops,
                   ps->vertices_split, 1e3 * build_seconds);
            CHECK_EQ_INT(ps->components, 1);
            CHECK_EQ_INT(ps->count, cases[i].count);
            CHECK_EQ_INT(ps->piece[0].boundary_loops, cases[i].loops);
            CHECK_EQ_INT(ps->piece[0].euler, cases[i].euler);
            CHECK_EQ_INT(ps->unreferenced_vertices, cases[i].unreferenced);
            CHECK_EQ_INT(ps->nonmanifold_vertices, cases[i].nonmanifold_vertices);
            CHECK_EQ_INT(ps->vertices_split, cases[i].vertices_split);
            CHECK_EQ_INT(ps->nonmanifold_edges, 0);
            CHECK_EQ_INT(ps->orientation_cuts, 0);
            CHECK_EQ_INT(ps->faces_reversed, 0);
            CHECK_EQ_INT(ps->piece[0].nf, m->nf);
        }
        cm_pieces_free(ps);
        cm_mesh_free(m);
    }
}

int main(void)
{
    test_disk();
    test_two_triangles_and_bowtie();
    test_pinched_strip();
    test_book();
    test_wedges();
    test_cube_orientation();
    test_cylinder_and_moebius();
    test_duplicates();
    test_repeated_index();
    test_errors();
    test_subset_of_large_array();
    test_random_soups();
    const char *dir = cm_test_shared_meshes();
    if (dir) test_shared(dir);
    else printf("test_pieces: CM_SHARED_MESHES not set or missing: shared meshes skipped\n");
    return cm_test_finish("test_pieces");
}
