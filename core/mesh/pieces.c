/* pieces.c - a triangle soup as manifold, consistently oriented,
 * edge-connected pieces (the rules are in pieces.h).
 *
 * Everything works on half-edges h = 3f+i, from tri[h] to tri[cm_next(h)],
 * and on corners, where corner h is face f's corner at tri[h]. A gluing
 * twin[h] (or -1) is built once and then only ever cut, bar the last step:
 *   - the referenced vertices are renumbered densely first (a map when nv is
 *     small against nf, a two-pass radix sort otherwise), so that a face
 *     subset of a large mesh costs what its faces cost, not what nv costs;
 *   - duplicates and undirected edges are found by stable counting sorts on
 *     those dense numbers (O(nf + referenced vertices));
 *   - the faces around a non-manifold edge are sorted by angle (qsort, the
 *     only O(k log k) step) and paired;
 *   - a breadth-first walk over twin orients each component and cuts the
 *     edges where it meets itself with the wrong orientation;
 *   - fans are the classes of a union-find over corners, linked through
 *     glued half-edges; one class is one vertex copy;
 *   - a counting sort of half-edges by their pair of classes finds copies
 *     joined by more than one edge (only possible around a non-manifold
 *     edge): those input edges are cut entirely and the classes recomputed.
 *     A class is a path or a cycle of corners, so it has at most one unglued
 *     half-edge leaving it and one entering; once an edge is cut entirely no
 *     two classes at its ends share more than those two, and cutting only
 *     splits classes elsewhere, so the second round settles (PIECES_ROUNDS
 *     is a guard). Opposite unglued half-edges between the same two classes
 *     are then glued, which closes both fans and changes no class;
 *   - pieces are the classes of a union-find over faces; the majority
 *     orientation is chosen per piece.
 * Union-find links the larger root under the smaller, so a root is the
 * lowest index of its class (which the numbering relies on), and halves
 * paths while finding; that is O(log n) amortized per operation at worst.
 */
#include "pieces.h"
#include "tri.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Rule 4's tolerances: a third vertex closer to the edge axis than this
 * fraction of its distance plus the edge length, or two faces closer than
 * this angle, leave the order around the edge undefined. */
#define PIECES_AXIS_TOL 1e-12
#define PIECES_ANGLE_TOL 1e-9
#define PIECES_MAX_FACES (INT32_MAX / 3)
#define PIECES_ROUNDS 4

enum { FACE_KEPT = 0, FACE_DUPLICATE = 1, FACE_LEFT_OUT = 2 };
enum { UNVISITED = 2 };

typedef struct spoke {
    double angle;
    int32_t h;
    int32_t dir; /* +1: the face runs lo -> hi along the edge, -1: hi -> lo */
} spoke;

typedef struct work {
    const double *pos;
    int32_t nf, nh, nl;   /* faces, half-edges (3 nf), referenced vertices */
    int32_t *l2in;        /* nl: input vertex of each dense vertex */
    int32_t *tri;         /* nh: dense vertex of each corner, -1 in left-out faces */
    uint8_t *state;       /* nf: FACE_* */
    int32_t *twin;        /* nh: glued half-edge or -1 */
    int32_t *edge_order;  /* n_edge: half-edges of kept faces sorted by undirected edge */
    int32_t n_edge;
    int32_t *edge_start;  /* nh: position in edge_order where h's edge starts */
    int32_t *cp;          /* nh: corner union-find, flattened after each build */
    int32_t *cid;         /* nh: dense class (vertex copy) of each corner */
    int32_t nclass;
    uint8_t *flip;        /* nf: reversed relative to the walk's root */
    int32_t *a, *b, *k1, *k2; /* nh scratch for the sorts */
    int32_t *cnt;         /* counting-sort buckets, cnt_cap + 1 */
    int32_t cnt_cap;
    spoke *sp;            /* spokes around one non-manifold edge */
    int32_t sp_cap;
} work;

static int32_t uf_find(int32_t *p, int32_t x)
{
    while (p[x] != x) {
        p[x] = p[p[x]];
        x = p[x];
    }
    return x;
}

static void uf_union(int32_t *p, int32_t x, int32_t y)
{
    x = uf_find(p, x);
    y = uf_find(p, y);
    if (x < y) p[y] = x;
    else if (y < x) p[x] = y;
}

/* Stable counting sort: out = the n elements of in ordered by key[element]
 * in [0, nkeys). nkeys <= w->cnt_cap. (in is not const only because gcc's
 * -Wmaybe-uninitialized takes a const pointer to freshly malloc'd scratch,
 * filled by the previous pass, for a read of uninitialized memory.) */
static void csort(work *w, int32_t *in, int32_t n, const int32_t *key, int32_t nkeys,
                  int32_t *out)
{
    int32_t *cnt = w->cnt;
    memset(cnt, 0, ((size_t)nkeys + 1) * sizeof *cnt);
    for (int32_t i = 0; i < n; i++) cnt[key[in[i]] + 1]++;
    for (int32_t k = 0; k < nkeys; k++) cnt[k + 1] += cnt[k];
    for (int32_t i = 0; i < n; i++) out[cnt[key[in[i]]]++] = in[i];
}

static int kept(const work *w, int32_t f) { return w->state[f] != FACE_LEFT_OUT; }

/* ---- dense vertices ------------------------------------------------------ */

/* Number the vertices of the faces that are not left out 0..nl-1 in
 * ascending input order. Returns 0 on allocation failure. */
static int densify(work *w, const int32_t *triangles, int32_t nv)
{
    int32_t nh = w->nh, nl = 0;
    if ((int64_t)nv <= 3 * (int64_t)w->nf + 1024) {
        int32_t *map = malloc((size_t)nv * sizeof *map);
        if (!map) return 0;
        memset(map, 0, (size_t)nv * sizeof *map);
        for (int32_t h = 0; h < nh; h++)
            if (kept(w, h / 3)) map[triangles[h]] = 1;
        for (int32_t v = 0; v < nv; v++) nl += map[v];
        w->l2in = malloc(((size_t)nl + 1) * sizeof *w->l2in);
        if (!w->l2in) { free(map); return 0; }
        nl = 0;
        for (int32_t v = 0; v < nv; v++)
            if (map[v]) { w->l2in[nl] = v; map[v] = nl++; }
        for (int32_t h = 0; h < nh; h++) w->tri[h] = kept(w, h / 3) ? map[triangles[h]] : -1;
        free(map);
    } else {
        /* Radix sort of the corners by vertex, 16 bits at a time. */
        int32_t m = 0;
        for (int32_t h = 0; h < nh; h++)
            if (kept(w, h / 3)) {
                w->a[m++] = h;
                w->k1[h] = triangles[h] & 0xffff;
                w->k2[h] = triangles[h] >> 16;
            }
        csort(w, w->a, m, w->k1, 0x10000, w->b);
        csort(w, w->b, m, w->k2, (nv >> 16) + 1, w->a);
        for (int32_t i = 0; i < m; i++)
            if (i == 0 || triangles[w->a[i]] != triangles[w->a[i - 1]]) nl++;
        w->l2in = malloc(((size_t)nl + 1) * sizeof *w->l2in);
        if (!w->l2in) return 0;
        nl = 0;
        for (int32_t h = 0; h < nh; h++) w->tri[h] = -1;
        for (int32_t i = 0; i < m; i++) {
            int32_t h = w->a[i];
            if (i == 0 || triangles[h] != triangles[w->a[i - 1]]) w->l2in[nl++] = triangles[h];
            w->tri[h] = nl - 1;
        }
    }
    w->nl = nl;
    return 1;
}

/* Components through shared vertices; uses k1 as the vertex union-find. */
static int32_t count_components(work *w)
{
    int32_t *p = w->k1, n = 0;
    for (int32_t v = 0; v < w->nl; v++) p[v] = v;
    for (int32_t f = 0; f < w->nf; f++)
        if (kept(w, f)) {
            uf_union(p, w->tri[3 * f], w->tri[3 * f + 1]);
            uf_union(p, w->tri[3 * f], w->tri[3 * f + 2]);
        }
    for (int32_t v = 0; v < w->nl; v++) n += uf_find(p, v) == v;
    return n;
}

/* Rule 3: sort the kept faces by their sorted vertex triple (three stable
 * passes, least significant first) and mark all but the first of each run. */
static int32_t mark_duplicates(work *w)
{
    int32_t m = 0, dups = 0, *kx = w->cp, *ky = w->k2, *kz = w->k1;
    for (int32_t f = 0; f < w->nf; f++) {
        if (!kept(w, f)) continue;
        int32_t x = w->tri[3 * f], y = w->tri[3 * f + 1], z = w->tri[3 * f + 2], t;
        if (x > y) { t = x; x = y; y = t; }
        if (y > z) { t = y; y = z; z = t; }
        if (x > y) { t = x; x = y; y = t; }
        kx[f] = x;
        ky[f] = y;
        kz[f] = z;
        w->a[m++] = f;
    }
    csort(w, w->a, m, kz, w->nl, w->b);
    csort(w, w->b, m, ky, w->nl, w->a);
    csort(w, w->a, m, kx, w->nl, w->b);
    for (int32_t i = 1; i < m; i++) {
        int32_t f = w->b[i], g = w->b[i - 1];
        if (kx[f] == kx[g] && ky[f] == ky[g] && kz[f] == kz[g]) {
            w->state[f] = FACE_DUPLICATE;
            dups++;
        }
    }
    return dups;
}

/* ---- rule 4: edges --------------------------------------------------------- */

static void glue(work *w, int32_t h, int32_t g)
{
    w->twin[h] = g;
    w->twin[g] = h;
}

static int spoke_cmp(const void *x, const void *y)
{
    const spoke *s = x, *t = y;
    if (s->angle != t->angle) return s->angle < t->angle ? -1 : 1;
    return (s->h > t->h) - (s->h < t->h);
}

static double dot3(const double *x, const double *y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; }

/* Sort the k half-edges hs[] of one non-manifold edge by the angle of their
 * face's third vertex about the axis lo -> hi (counter-clockwise seen from
 * hi) and glue pairs; leaves everything cut when the order is undefined.
 * A face running lo -> hi has its normal turned towards increasing angle,
 * so for neighbours A then B in that order: A -1, B +1 bound a wedge both
 * face away from (the inside of a closed surface), A +1, B -1 one both face. */
static void pair_by_angle(work *w, const int32_t *hs, int32_t k)
{
    if (!w->pos) return;
    int32_t lo = w->tri[hs[0]], hi = w->tri[cm_next(hs[0])];
    if (lo > hi) { int32_t t = lo; lo = hi; hi = t; }
    const double *pa = w->pos + 3 * (size_t)w->l2in[lo], *pb = w->pos + 3 * (size_t)w->l2in[hi];
    double d[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
    double len = sqrt(dot3(d, d)), e1[3] = {0, 0, 0}, e2[3] = {0, 0, 0};
    if (!(len > 0) || !isfinite(len)) return;
    for (int j = 0; j < 3; j++) d[j] /= len;
    for (int32_t i = 0; i < k; i++) {
        int32_t h = hs[i];
        const double *pc = w->pos + 3 * (size_t)w->l2in[w->tri[cm_prev(h)]];
        double r[3] = {pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]};
        double t = dot3(r, d), rl0 = sqrt(dot3(r, r));
        for (int j = 0; j < 3; j++) r[j] -= t * d[j];
        double rl = sqrt(dot3(r, r));
        if (!(rl > PIECES_AXIS_TOL * (len + rl0)) || !isfinite(rl)) return;
        if (i == 0) {
            for (int j = 0; j < 3; j++) e1[j] = r[j] / rl;
            e2[0] = d[1] * e1[2] - d[2] * e1[1];
            e2[1] = d[2] * e1[0] - d[0] * e1[2];
            e2[2] = d[0] * e1[1] - d[1] * e1[0];
            w->sp[i].angle = 0;
        } else {
            double ang = atan2(dot3(r, e2), dot3(r, e1));
            w->sp[i].angle = ang < 0 ? ang + 2 * M_PI : ang;
        }
        w->sp[i].h = h;
        w->sp[i].dir = w->tri[h] == lo ? 1 : -1;
    }
    spoke *sp = w->sp;
    qsort(sp, (size_t)k, sizeof *sp, spoke_cmp);
    for (int32_t i = 0; i < k; i++) {
        double next = i + 1 < k ? sp[i + 1].angle : sp[0].angle + 2 * M_PI;
        if (!(next - sp[i].angle >= PIECES_ANGLE_TOL)) return;
    }
    int32_t brk = -1;
    for (int32_t i = 0; i < k && brk < 0; i++)
        if (sp[i].dir == sp[(i + 1) % k].dir) brk = i;
    if (brk < 0) { /* directions alternate all round (k even): two perfect
                      matchings; take the one of back-to-back pairs */
        for (int32_t i = 0; i < k; i++)
            if (sp[i].dir < 0) glue(w, sp[i].h, sp[(i + 1) % k].h);
        return;
    }
    /* Read the circle as a line starting after a break; in each run of
     * alternating directions pair neighbours, and in a run of odd length
     * leave out the end that makes the pairs back-to-back. */
    int32_t s = brk + 1, t = 0;
    while (t < k) {
        int32_t m = 1;
        while (t + m < k && sp[(s + t + m - 1) % k].dir != sp[(s + t + m) % k].dir) m++;
        int32_t q = (m % 2 == 1 && sp[(s + t) % k].dir > 0) ? 1 : 0;
        for (; q + 1 < m; q += 2) glue(w, sp[(s + t + q) % k].h, sp[(s + t + q + 1) % k].h);
        t += m;
    }
}

/* Sort the half-edges of kept faces by undirected edge (lo, hi, h), glue
 * manifold edges and pair non-manifold ones. Returns 0 on allocation failure. */
static int glue_edges(work *w, cm_pieces *out)
{
    int32_t m = 0;
    for (int32_t h = 0; h < w->nh; h++) {
        w->twin[h] = -1;
        if (w->state[h / 3] != FACE_KEPT) continue;
        int32_t x = w->tri[h], y = w->tri[cm_next(h)];
        w->k1[h] = x < y ? x : y;
        w->k2[h] = x < y ? y : x;
        w->a[m++] = h;
    }
    csort(w, w->a, m, w->k2, w->nl, w->b);
    csort(w, w->b, m, w->k1, w->nl, w->edge_order);
    w->n_edge = m;
    const int32_t *o = w->edge_order;
    for (int32_t i = 0, j; i < m; i = j) {
        for (j = i + 1; j < m && w->k1[o[j]] == w->k1[o[i]] && w->k2[o[j]] == w->k2[o[i]]; j++) {}
        for (int32_t p = i; p < j; p++) w->edge_start[o[p]] = i;
        int32_t k = j - i;
        if (k == 2) glue(w, o[i], o[i + 1]);
        if (k <= 2) continue;
        out->nonmanifold_edges++;
        if (out->first_nonmanifold_edge_face < 0 || o[i] / 3 < out->first_nonmanifold_edge_face)
            out->first_nonmanifold_edge_face = o[i] / 3;
        if (!w->pos) continue;
        if (k > w->sp_cap) {
            spoke *sp = realloc(w->sp, (size_t)k * sizeof *sp);
            if (!sp) return 0;
            w->sp = sp;
            w->sp_cap = k;
        }
        pair_by_angle(w, o + i, k);
    }
    return 1;
}

/* ---- rule 5: orientation ------------------------------------------------- */

/* Breadth-first over twin from each component's lowest face; flip[f] says
 * whether f is reversed relative to that face. Uses a as the queue. */
static int32_t orient(work *w)
{
    int32_t cuts = 0, *queue = w->a;
    for (int32_t f = 0; f < w->nf; f++) w->flip[f] = w->state[f] == FACE_KEPT ? UNVISITED : 0;
    for (int32_t root = 0; root < w->nf; root++) {
        if (w->flip[root] != UNVISITED) continue;
        int32_t head = 0, tail = 0;
        w->flip[root] = 0;
        queue[tail++] = root;
        while (head < tail) {
            int32_t f = queue[head++];
            for (int32_t h = 3 * f; h < 3 * f + 3; h++) {
                int32_t g = w->twin[h];
                if (g < 0) continue;
                uint8_t want = (uint8_t)(w->flip[f] ^ (w->tri[g] == w->tri[h]));
                if (w->flip[g / 3] == UNVISITED) {
                    w->flip[g / 3] = want;
                    queue[tail++] = g / 3;
                } else if (w->flip[g / 3] != want) {
                    w->twin[h] = w->twin[g] = -1;
                    cuts++;
                }
            }
        }
    }
    return cuts;
}

/* ---- rule 6: fans -------------------------------------------------------- */

/* Corner classes: corners at one vertex linked through glued half-edges.
 * Fills cp (flattened: cp[c] is the lowest corner of c's class) and cid
 * (dense, numbered by that lowest corner). */
static void corner_classes(work *w)
{
    int32_t *p = w->cp;
    for (int32_t c = 0; c < w->nh; c++) p[c] = c;
    for (int32_t h = 0; h < w->nh; h++) {
        int32_t g = w->twin[h];
        if (g < h) continue;
        if (w->tri[g] == w->tri[h]) {
            uf_union(p, h, g);
            uf_union(p, cm_next(h), cm_next(g));
        } else {
            uf_union(p, h, cm_next(g));
            uf_union(p, cm_next(h), g);
        }
    }
    w->nclass = 0;
    for (int32_t c = 0; c < w->nh; c++) {
        if (!kept(w, c / 3)) { w->cid[c] = -1; continue; }
        p[c] = uf_find(p, c);
        w->cid[c] = p[c] == c ? w->nclass++ : w->cid[p[c]];
    }
}

/* Input vertices (of non-duplicate faces) with more than one class. */
static int32_t count_split_vertices(work *w)
{
    int32_t *per = w->k1, n = 0;
    memset(per, 0, (size_t)w->nl * sizeof *per);
    for (int32_t c = 0; c < w->nh; c++)
        if (w->state[c / 3] == FACE_KEPT && w->cp[c] == c && ++per[w->tri[c]] == 2) n++;
    return n;
}

/* Tail and head class of h as it will be written (relative orientation). */
static void ends(const work *w, int32_t h, int32_t *tail, int32_t *head)
{
    int32_t x = w->cid[h], y = w->cid[cm_next(h)];
    if (w->flip[h / 3]) { *tail = y; *head = x; }
    else { *tail = x; *head = y; }
}

/* Make classes (vertex copies) joined by at most one edge; see the file
 * comment. fresh: the classes of the current twin are already computed.
 * Returns CM_OK, or CM_ERR_INTERNAL if the rounds do not settle. */
static cm_status settle_classes(work *w, int fresh)
{
    for (int round = 0; round < PIECES_ROUNDS; round++) {
        if (round > 0 || !fresh) corner_classes(w);
        int32_t m = 0, bad = 0;
        for (int32_t h = 0; h < w->nh; h++) {
            if (!kept(w, h / 3)) continue;
            int32_t x = w->cid[h], y = w->cid[cm_next(h)];
            w->k1[h] = x < y ? x : y;
            w->k2[h] = x < y ? y : x;
            w->a[m++] = h;
        }
        csort(w, w->a, m, w->k2, w->nclass, w->b);
        csort(w, w->b, m, w->k1, w->nclass, w->a);
        const int32_t *o = w->a;
        int32_t nre = 0; /* pairs to re-glue, collected at the front of b */
        for (int32_t i = 0, j; i < m; i = j) {
            for (j = i + 1; j < m && w->k1[o[j]] == w->k1[o[i]] && w->k2[o[j]] == w->k2[o[i]]; j++) {}
            if (j - i == 1) continue;
            if (j - i == 2) {
                int32_t h = o[i], g = o[i + 1], th, hh, tg, hg;
                if (w->twin[h] == g) continue;
                ends(w, h, &th, &hh);
                ends(w, g, &tg, &hg);
                if (w->twin[h] < 0 && w->twin[g] < 0 && th == hg && hh == tg) {
                    w->b[2 * nre] = h;
                    w->b[2 * nre + 1] = g;
                    nre++;
                    continue;
                }
            }
            /* Cut every face at the input edges of this group apart. */
            for (int32_t p = i; p < j; p++) {
                if (w->state[o[p] / 3] != FACE_KEPT) continue; /* duplicates are never here */
                int32_t s = w->edge_start[o[p]];
                for (int32_t e = s; e < w->n_edge && w->edge_start[w->edge_order[e]] == s; e++) {
                    int32_t h = w->edge_order[e];
                    if (w->twin[h] >= 0) w->twin[w->twin[h]] = -1;
                    w->twin[h] = -1;
                }
            }
            bad++;
        }
        if (bad) continue;
        for (int32_t r = 0; r < nre; r++) glue(w, w->b[2 * r], w->b[2 * r + 1]);
        return CM_OK;
    }
    return CM_ERR_INTERNAL;
}

/* ---- rule 7: pieces ------------------------------------------------------ */

void cm_pieces_free(cm_pieces *p)
{
    if (!p) return;
    if (p->piece) {
        free(p->piece[0].vert);
        free(p->piece[0].face);
        free(p->piece[0].tri);
    }
    free(p->piece);
    free(p->face_piece);
    free(p->face_reversed);
    free(p);
}

/* Faces into pieces, majority orientation, numbering, loops and Euler
 * characteristics. Returns 1, 0 on allocation failure (out->piece then
 * NULL), -1 if a boundary walk does not close (a bug: the storage is
 * attached to out either way). */
static int assemble(work *w, cm_pieces *out)
{
    int32_t nf = w->nf, nh = w->nh, *fp = w->k1, np = 0;
    for (int32_t f = 0; f < nf; f++) fp[f] = f;
    for (int32_t h = 0; h < nh; h++)
        if (w->twin[h] > h) uf_union(fp, h / 3, w->twin[h] / 3);
    int32_t nkept = 0;
    for (int32_t f = 0; f < nf; f++) {
        if (!kept(w, f)) { out->face_piece[f] = -1; continue; }
        int32_t r = uf_find(fp, f);
        out->face_piece[f] = r == f ? np++ : out->face_piece[r];
        nkept++;
    }
    /* piece[0] holds the pools even when every face was left out (np 0). */
    int32_t *vpool = malloc(((size_t)w->nclass + 1) * sizeof *vpool);
    int32_t *fpool = malloc(((size_t)nkept + 1) * sizeof *fpool);
    int32_t *tpool = malloc((3 * (size_t)nkept + 1) * sizeof *tpool);
    cm_piece *pc = calloc((size_t)np + 1, sizeof *pc);
    int32_t *flips = calloc((size_t)np + 1, sizeof *flips);
    int32_t *local = malloc(((size_t)w->nclass + 1) * sizeof *local);
    int32_t *out_bnd = malloc(((size_t)w->nclass + 1) * sizeof *out_bnd);
    int ok = pc && vpool && fpool && tpool && flips && local && out_bnd;
    if (!ok) {
        free(vpool);
        free(fpool);
        free(tpool);
        free(pc);
        free(flips);
        free(local);
        free(out_bnd);
        return 0;
    }
    pc[0].vert = vpool;
    pc[0].face = fpool;
    pc[0].tri = tpool;
    out->piece = pc;
    out->count = np;

    /* Majority orientation per piece: the first face of a piece is its root
     * (lowest index), so ties keep its own orientation. */
    for (int32_t f = 0; f < nf; f++)
        if (kept(w, f)) {
            pc[out->face_piece[f]].nf++;
            flips[out->face_piece[f]] += w->flip[f];
        }
    for (int32_t f = 0; f < nf; f++) {
        if (!kept(w, f)) { out->face_reversed[f] = 0; continue; }
        int32_t q = out->face_piece[f];
        int64_t fl = flips[q], n = pc[q].nf;
        uint8_t turn = 2 * fl > n || (2 * fl == n && w->flip[uf_find(fp, f)]);
        out->face_reversed[f] = (uint8_t)(w->flip[f] ^ turn);
        out->faces_reversed += out->face_reversed[f];
    }
    /* Storage: faces and vertices in piece order. */
    for (int32_t c = 0; c < nh; c++)
        if (kept(w, c / 3) && w->cp[c] == c) pc[out->face_piece[c / 3]].nv++;
    int32_t voff = 0, foff = 0;
    for (int32_t q = 0; q < np; q++) {
        pc[q].vert = vpool + voff;
        pc[q].face = fpool + foff;
        pc[q].tri = tpool + 3 * (size_t)foff;
        voff += pc[q].nv;
        foff += pc[q].nf;
        pc[q].nv = pc[q].nf = 0;
    }
    for (int32_t f = 0; f < nf; f++)
        if (kept(w, f)) {
            cm_piece *p = pc + out->face_piece[f];
            p->face[p->nf++] = f;
        }
    for (int32_t c = 0; c < w->nclass; c++) local[c] = -1;
    for (int32_t q = 0; q < np; q++) {
        cm_piece *p = pc + q;
        for (int32_t j = 0; j < p->nf; j++) {
            int32_t f = p->face[j], rev = out->face_reversed[f];
            for (int k = 0; k < 3; k++) {
                int32_t c = 3 * f + (rev && k ? 3 - k : k), id = w->cid[c];
                if (local[id] < 0) {
                    local[id] = p->nv;
                    p->vert[p->nv++] = w->l2in[w->tri[c]];
                }
                p->tri[3 * j + k] = local[id];
            }
        }
    }
    /* Boundary loops: each class has at most one unglued half-edge leaving
     * it, so following them from class to class walks each loop once. */
    for (int32_t c = 0; c < w->nclass; c++) out_bnd[c] = -1;
    for (int32_t q = 0; q < np; q++) pc[q].euler = 0; /* unglued half-edges, for now */
    for (int32_t h = 0; h < nh; h++) {
        if (!kept(w, h / 3) || w->twin[h] >= 0) continue;
        int32_t x = w->cid[h], y = w->cid[cm_next(h)];
        out_bnd[out->face_reversed[h / 3] ? y : x] = h;
        pc[out->face_piece[h / 3]].euler++;
    }
    uint8_t *seen = (uint8_t *)w->b; /* nh bytes fit in nh int32 */
    memset(seen, 0, (size_t)(uint32_t)nh);
    for (int32_t h = 0; h < nh; h++) {
        if (!kept(w, h / 3) || w->twin[h] >= 0 || seen[h]) continue;
        pc[out->face_piece[h / 3]].boundary_loops++;
        int32_t g = h;
        for (int32_t steps = 0; g >= 0 && !seen[g] && steps < nh; steps++) {
            seen[g] = 1;
            int32_t x = w->cid[g], y = w->cid[cm_next(g)];
            g = out_bnd[out->face_reversed[g / 3] ? x : y];
        }
        if (g != h) ok = 0; /* a walk that does not close: not manifold */
    }
    for (int32_t q = 0; q < np; q++) {
        int64_t e = (3 * (int64_t)pc[q].nf + pc[q].euler) / 2;
        pc[q].euler = (int32_t)(pc[q].nv - e + pc[q].nf);
    }
    free(flips);
    free(local);
    free(out_bnd);
    return ok ? 1 : -1;
}

static void work_free(work *w)
{
    free(w->l2in);
    free(w->tri);
    free(w->state);
    free(w->twin);
    free(w->edge_order);
    free(w->edge_start);
    free(w->cp);
    free(w->cid);
    free(w->flip);
    free(w->a);
    free(w->b);
    free(w->k1);
    free(w->k2);
    free(w->cnt);
    free(w->sp);
}

cm_status cm_pieces_build(const double *positions, int32_t nv, const int32_t *triangles,
                          int32_t nf, cm_pieces **out, cm_error *err)
{
    if (!out) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "no output pointer");
    *out = NULL;
    if (nf <= 0 || nv <= 0)
        return cm_fail(err, CM_ERR_EMPTY, 0, -1, "no %s (%d vertices, %d faces)",
                       nf <= 0 ? "faces" : "vertices", nv, nf);
    if (!triangles) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "no triangle array");
    if (nf > PIECES_MAX_FACES)
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "%d faces: at most %d are supported",
                       nf, PIECES_MAX_FACES);
    int32_t nh = 3 * nf;
    for (int32_t h = 0; h < nh; h++)
        if (triangles[h] < 0 || triangles[h] >= nv)
            return cm_fail(err, CM_ERR_INDEX_RANGE, 0, h / 3,
                           "face %d refers to vertex %d, outside 0..%d", h / 3, triangles[h], nv - 1);

    cm_status st = CM_ERR_NOMEM;
    int r;
    cm_pieces *p = calloc(1, sizeof *p);
    work w;
    memset(&w, 0, sizeof w);
    w.pos = positions;
    w.nf = nf;
    w.nh = nh;
    size_t hsz = (size_t)nh * sizeof(int32_t);
    w.cnt_cap = nh > 0x10000 ? nh : 0x10000; /* >= nl, nclass, radix digits */
    w.tri = malloc(hsz);
    w.state = malloc((size_t)nf);
    w.twin = malloc(hsz);
    w.edge_order = malloc(hsz);
    w.edge_start = malloc(hsz);
    w.cp = malloc(hsz);
    w.cid = malloc(hsz);
    w.flip = malloc((size_t)nf);
    w.a = malloc(hsz);
    w.b = malloc(hsz);
    w.k1 = malloc(hsz);
    w.k2 = malloc(hsz);
    w.cnt = malloc(((size_t)w.cnt_cap + 1) * sizeof *w.cnt);
    if (p) {
        p->face_piece = malloc((size_t)nf * sizeof *p->face_piece);
        p->face_reversed = malloc((size_t)nf);
    }
    if (!p || !p->face_piece || !p->face_reversed || !w.tri || !w.state || !w.twin ||
        !w.edge_order || !w.edge_start || !w.cp || !w.cid || !w.flip || !w.a || !w.b ||
        !w.k1 || !w.k2 || !w.cnt)
        goto fail;
    p->first_nonmanifold_edge_face = -1;

    for (int32_t f = 0; f < nf; f++) {
        const int32_t *t = triangles + 3 * (size_t)f;
        w.state[f] = (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) ? FACE_LEFT_OUT : FACE_KEPT;
        p->repeated_index_faces += w.state[f] == FACE_LEFT_OUT;
    }
    if (!densify(&w, triangles, nv)) goto fail;
    p->unreferenced_vertices = nv - w.nl;
    p->components = count_components(&w);
    p->duplicate_faces = mark_duplicates(&w);
    if (!glue_edges(&w, p)) goto fail;

    corner_classes(&w);
    p->nonmanifold_vertices = count_split_vertices(&w);
    p->orientation_cuts = orient(&w);
    st = settle_classes(&w, p->orientation_cuts == 0);
    if (st != CM_OK) {
        cm_fail(err, st, 0, -1, "vertex copies did not settle in %d rounds", PIECES_ROUNDS);
        goto out_fail;
    }
    p->vertices_split = w.nclass - w.nl;
    r = assemble(&w, p);
    if (r == 0) { st = CM_ERR_NOMEM; goto fail; }
    if (r < 0) {
        st = cm_fail(err, CM_ERR_INTERNAL, 0, -1, "a boundary loop of the pieces does not close");
        goto out_fail;
    }
    work_free(&w);
    *out = p;
    cm_error_clear(err);
    return CM_OK;

fail:
    cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory splitting %d faces into pieces", nf);
    st = CM_ERR_NOMEM;
out_fail:
    work_free(&w);
    cm_pieces_free(p);
    return st;
}
