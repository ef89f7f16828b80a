/* intrinsic.c - stage 0: the intrinsic Delaunay triangulation of the input
 * metric by Lawson edge flips on edge lengths, and intrinsic edge splits.
 *
 * Follows Fisher, Springborn, Bobenko, Schroeder 2007 ("An algorithm for
 * the construction of intrinsic Delaunay triangulations with applications
 * to digital geometry processing"): vertices never move and only edge
 * lengths are used, so the piecewise flat metric of the input is kept
 * exactly; every edge whose two opposite corner angles sum to more than pi
 * is replaced by the other diagonal of the quadrilateral formed by its two
 * triangles, whose length follows from laying those two triangles out in
 * the plane. The circle-pattern stages (paper sections 2.3-2.5) then see
 * theta = pi - alpha - alpha' in (0, pi) on every edge they can.
 *
 * Tolerance: an edge is non-Delaunay when alpha + alpha' > pi + 1e-12
 * (CM_DELAUNAY_TOL); the corner angles come from the half-angle formula of
 * tri.c, which is accurate to a few ulps even for needles, so the 1e-12
 * margin only keeps cocircular quads (squares of a grid) from flipping back
 * and forth on round-off. Most edges are decided without atan by comparing
 * tan^2 of the half angles (see nondelaunay()), which gives the same answer.
 *
 * A flip is refused when it would create a loop (the two opposite corners
 * are the same vertex), a second edge between the two opposite vertices, or
 * would leave a protected vertex (keep_two) with one triangle. rep->skipped
 * counts refusals once per edge state: an edge refused again after its
 * faces changed counts again, one merely re-tested does not; so
 * skipped >= nondelaunay_after. Everything else is an O(1) rewrite of the
 * two faces' tri/twin/len slots; the only allocations are done once up
 * front (a stack of halfedge slots, a flag byte per slot, a triangle
 * count per vertex: 9 bytes per face + 4 per vertex), so the inner loop
 * does not allocate. Measured: 0.25 s for 1.45M faces (451k flips).
 */
#include "intrinsic.h"
#include "circlemap_error.h"
#include <assert.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define CM_DELAUNAY_TOL 1e-12
/* Flips between progress reports (and cancellation checks). */
#define CM_FLIPS_PER_TICK 100000

/* Corner angle at the vertex opposite halfedge h, in h's face. */
static double opp_angle(const cm_tri *t, int32_t h)
{
    return cm_angle_from_lengths(t->len[h], t->len[cm_next(h)], t->len[cm_prev(h)]);
}

/* alpha + alpha' of the interior edge of h (twin must exist). */
static double opp_angle_sum(const cm_tri *t, int32_t h)
{
    return opp_angle(t, h) + opp_angle(t, t->twin[h]);
}

/* tan^2 of half the angle opposite side a: (s-b)(s-c) / (s (s-a)) in the
 * differences of tri.c's half-angle formula. 0 when the triangle is
 * degenerate (then only the angle formula's conventions apply). */
static int half_tan2(double a, double b, double c, double *q)
{
    double sa = (-a + b + c), sb = (a - b + c), sc = (a + b - c), s = (a + b + c);
    if (!(sa > 0 && sb > 0 && sc > 0)) return 0;
    *q = (sb * sc) / (s * sa);
    return 1;
}

/* alpha + alpha' > pi + tol for the interior edge of h. Fast path without
 * atan: with u, u' the half angles, u + u' > pi/2 iff Q = tan^2 u tan^2 u'
 * > 1. When both tan^2 are in [1e-6, 1e6] (sines of the angles >= 2e-3)
 * and |Q - 1| > 1e-6, the angle sum is at least 5e-10 away from pi, far
 * beyond |tol| <= 1e-9 and the round-off of either computation, so both
 * tests agree; otherwise the angles decide. */
static int nondelaunay(const cm_tri *t, int32_t h, double tol)
{
    int32_t g = t->twin[h];
    double q1, q2;
    if (fabs(tol) <= 1e-9 &&
        half_tan2(t->len[h], t->len[cm_next(h)], t->len[cm_prev(h)], &q1) &&
        half_tan2(t->len[g], t->len[cm_next(g)], t->len[cm_prev(g)], &q2) &&
        q1 >= 1e-6 && q1 <= 1e6 && q2 >= 1e-6 && q2 <= 1e6) {
        double Q = q1 * q2;
        if (Q > 1.0 + 1e-6) return 1;
        if (Q < 1.0 - 1e-6) return 0;
    }
    return opp_angle_sum(t, h) > M_PI + tol;
}

int64_t cm_intrinsic_count_nondelaunay(const cm_tri *t, double tol)
{
    int64_t n = 0;
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        int32_t g = t->twin[h];
        if (g > h && nondelaunay(t, h, tol)) n++;
    }
    return n;
}

/* Is there an edge between c and d? Walks the corners of c (both ways when
 * c is on the boundary), looking at the two other vertices of each corner's
 * face. The walk visits each corner of c at most once, and c has exactly
 * ncorner corners, so the counter also bounds it when c's star passes
 * through the same face twice. e0 is a halfedge leaving c. */
static int adjacent(const cm_tri *t, int32_t c, int32_t d, int32_t e0, int32_t ncorner)
{
    assert(t->tri[e0] == c);
    (void)c;
    int32_t e = e0, steps = 0;
    for (;;) {
        if (t->tri[cm_next(e)] == d || t->tri[cm_prev(e)] == d) return 1;
        if (++steps >= ncorner) return 0;
        int32_t tw = t->twin[cm_prev(e)];  /* the next halfedge leaving c, turning ccw */
        if (tw < 0) break;
        e = tw;
        if (e == e0) return 0;
    }
    /* Hit the boundary: walk the other (clockwise) way from e0. */
    e = e0;
    for (;;) {
        int32_t tw = t->twin[e];
        if (tw < 0) return 0;
        e = cm_next(tw);
        if (t->tri[cm_next(e)] == d || t->tri[cm_prev(e)] == d) return 1;
        if (++steps >= ncorner) return 0;
    }
}

/* Length of the diagonal c-d of the quadrilateral made of the triangles
 * (a,b,c) and (b,a,d), laid out in the plane on both sides of a-b. With A
 * the quad's angle at a (sum of the two triangles' angles there), the law
 * of cosines |cd|^2 = p^2 + q^2 - 2 p q cos A is rewritten as
 * (p - q)^2 + 4 p q sin^2(A/2): a sum of non-negative terms, so no
 * cancellation when A is small. */
static double flipped_length(double lab, double lbc, double lca, double lad, double ldb)
{
    double A = cm_angle_from_lengths(lbc, lca, lab) + cm_angle_from_lengths(ldb, lad, lab);
    double s = sin(0.5 * A), dq = lca - lad;
    return sqrt(dq * dq + 4.0 * lca * lad * s * s);
}

/* Flip the edge of h (interior). Faces f0 = (a,b,c) [h: a->b] and
 * f1 = (b,a,d) [g: b->a] become (c,a,d) and (d,b,c); the new diagonal sits
 * in slot 2 of both faces. Caller has checked c != d, so none of the four
 * outer halfedges belongs to f0 or f1. */
static void flip(cm_tri *t, int32_t h, int32_t *ncorner)
{
    int32_t g = t->twin[h];
    int32_t f0 = h / 3, f1 = g / 3;
    int32_t hn = cm_next(h), hp = cm_prev(h), gn = cm_next(g), gp = cm_prev(g);
    int32_t a = t->tri[h], b = t->tri[hn], c = t->tri[hp], d = t->tri[gp];
    int32_t o_bc = t->twin[hn], o_ca = t->twin[hp], o_ad = t->twin[gn], o_db = t->twin[gp];
    double lab = t->len[h], lbc = t->len[hn], lca = t->len[hp];
    double lad = t->len[gn], ldb = t->len[gp];
    double lcd = flipped_length(lab, lbc, lca, lad, ldb);
    int32_t p = 3 * f0, q = 3 * f1;

    /* f0 = (c, a, d): c->a, a->d, d->c */
    t->tri[p] = c;     t->twin[p] = o_ca;       t->len[p] = lca;
    t->tri[p + 1] = a; t->twin[p + 1] = o_ad;   t->len[p + 1] = lad;
    t->tri[p + 2] = d; t->twin[p + 2] = q + 2;  t->len[p + 2] = lcd;
    /* f1 = (d, b, c): d->b, b->c, c->d */
    t->tri[q] = d;     t->twin[q] = o_db;       t->len[q] = ldb;
    t->tri[q + 1] = b; t->twin[q + 1] = o_bc;   t->len[q + 1] = lbc;
    t->tri[q + 2] = c; t->twin[q + 2] = p + 2;  t->len[q + 2] = lcd;
    if (o_ca >= 0) t->twin[o_ca] = p;
    if (o_ad >= 0) t->twin[o_ad] = p + 1;
    if (o_db >= 0) t->twin[o_db] = q;
    if (o_bc >= 0) t->twin[o_bc] = q + 1;
    ncorner[a]--; ncorner[b]--; ncorner[c]++; ncorner[d]++;
}

/* Why the flip of h would be refused: 0 if allowed. */
static int refused(const cm_tri *t, int32_t h, const uint8_t *keep_two, const int32_t *ncorner)
{
    int32_t g = t->twin[h];
    int32_t a = t->tri[h], b = t->tri[cm_next(h)];
    int32_t c = t->tri[cm_prev(h)], d = t->tri[cm_prev(g)];
    if (c == d) return 1;                                    /* loop */
    if (keep_two && ((keep_two[a] && ncorner[a] == 2) || (keep_two[b] && ncorner[b] == 2)))
        return 1;                                            /* would leave an ear */
    /* Walk around the endpoint with fewer corners. */
    if (ncorner[c] <= ncorner[d]) return adjacent(t, c, d, cm_prev(h), ncorner[c]);
    return adjacent(t, d, c, cm_prev(g), ncorner[d]);
}

/* Per-slot flags. ON_STACK is set exactly while the slot is on the stack;
 * a flip may change which edge a stacked slot holds, which is harmless
 * because popping looks at the slot's current edge. REFUSED marks an edge
 * whose flip was refused and which has not changed since, so that the
 * re-sweep does not count it twice. */
enum { ON_STACK = 1, REFUSED = 2 };

/* Push the edge of halfedge e if interior and not already on the stack
 * through either of its slots. */
static void push(const cm_tri *t, int32_t e, int32_t *stack, int64_t *top, uint8_t *mark)
{
    int32_t tw = t->twin[e];
    if (tw < 0 || (mark[e] & ON_STACK) || (mark[tw] & ON_STACK)) return;
    mark[e] |= ON_STACK;
    stack[(*top)++] = e;
}

/* After a flip of faces with slots p.. and q..: the six slots hold new
 * edges, and the outer halves of the four outer edges face new corners. */
static void clear_refused(const cm_tri *t, int32_t p, int32_t q, uint8_t *mark)
{
    for (int i = 0; i < 3; i++) {
        mark[p + i] &= (uint8_t)~REFUSED;
        mark[q + i] &= (uint8_t)~REFUSED;
    }
    for (int i = 0; i < 2; i++) {
        if (t->twin[p + i] >= 0) mark[t->twin[p + i]] &= (uint8_t)~REFUSED;
        if (t->twin[q + i] >= 0) mark[t->twin[q + i]] &= (uint8_t)~REFUSED;
    }
}

cm_status cm_intrinsic_delaunay(cm_tri *t, const uint8_t *keep_two,
                                const cm_progress *progress,
                                cm_intrinsic_report *rep, cm_error *err)
{
    cm_intrinsic_report r = {0, 0, 0, 0};
    size_t nh = 3 * (size_t)t->nf;
    int32_t *stack = malloc((nh ? nh : 1) * sizeof *stack);
    uint8_t *mark = calloc(nh ? nh : 1, 1);
    int32_t *ncorner = calloc(t->nv > 0 ? (size_t)t->nv : 1, sizeof *ncorner);
    cm_status st = CM_OK;
    if (!stack || !mark || !ncorner) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for the flip queue (%zu halfedges)", nh);
        goto done;
    }
    for (size_t h = 0; h < nh; h++) ncorner[t->tri[h]]++;

    int64_t top = 0, nedges = 0;
    for (int32_t h = 0; h < (int32_t)nh; h++) {
        int32_t g = t->twin[h];
        if (g < 0 || g > h) nedges++;
        if (g > h && nondelaunay(t, h, CM_DELAUNAY_TOL)) {
            r.nondelaunay_before++;
            push(t, h, stack, &top, mark);
        }
    }
    /* Each flip lowers the Delaunay energy, so this cap is only a guard
     * against a bug (or NaN lengths) looping forever. */
    int64_t cap = 50 * nedges + 1000, next_tick = CM_FLIPS_PER_TICK;

    /* Refused edges can become flippable when a flip elsewhere removes the
     * edge that blocked them without touching their faces; so after the
     * stack runs dry, re-sweep once more whenever the last round flipped. */
    for (;;) {
        int64_t flips_round = r.flips;
        while (top > 0) {
            int32_t h = stack[--top];
            mark[h] &= (uint8_t)~ON_STACK;
            int32_t g = t->twin[h];
            if (g < 0 || !nondelaunay(t, h, CM_DELAUNAY_TOL)) continue;
            if (refused(t, h, keep_two, ncorner)) {
                if (!((mark[h] | mark[g]) & REFUSED)) r.skipped++;
                mark[h] |= REFUSED;
                continue;
            }
            flip(t, h, ncorner);
            r.flips++;
            /* The four outer edges of the quad now face new corners. */
            int32_t p = 3 * (h / 3), q = 3 * (g / 3);
            clear_refused(t, p, q, mark);
            push(t, p, stack, &top, mark);
            push(t, p + 1, stack, &top, mark);
            push(t, q, stack, &top, mark);
            push(t, q + 1, stack, &top, mark);
            if (r.flips > cap) {
                st = cm_fail(err, CM_ERR_INTERNAL, 0, h,
                             "edge flips did not terminate: %lld flips on %lld edges (halfedge %d)",
                             (long long)r.flips, (long long)nedges, (int)h);
                goto done;
            }
            if (r.flips >= next_tick) {
                next_tick += CM_FLIPS_PER_TICK;
                double frac = (double)r.flips / (double)(r.flips + top);
                if (cm_progress_tick(progress, CM_STAGE_INTRINSIC, frac)) {
                    st = cm_fail(err, CM_ERR_CANCELED, 0, -1, "canceled after %lld edge flips",
                                 (long long)r.flips);
                    goto done;
                }
            }
        }
        if (r.flips == flips_round || r.skipped == 0) break;
        int64_t again = 0;
        for (int32_t h = 0; h < (int32_t)nh; h++) {
            int32_t g = t->twin[h];
            if (g > h && nondelaunay(t, h, CM_DELAUNAY_TOL)) {
                push(t, h, stack, &top, mark);
                again++;
            }
        }
        if (again == 0) break;
    }
    r.nondelaunay_after = cm_intrinsic_count_nondelaunay(t, CM_DELAUNAY_TOL);
    (void)cm_progress_tick(progress, CM_STAGE_INTRINSIC, 1.0);

done:
    if (rep) *rep = r;
    free(stack);
    free(mark);
    free(ncorner);
    return st;
}

/* |cv| for v on side a-b of a triangle at distance m from a, where the
 * triangle's angle at a is A and |ca| = p: law of cosines in the
 * cancellation-free form (p - m)^2 + 4 p m sin^2(A/2) (this is Stewart's
 * theorem for the cevian c-v, written without its differences of squares). */
static double cevian(double p, double m, double A)
{
    double s = sin(0.5 * A), dq = p - m;
    return sqrt(dq * dq + 4.0 * p * m * s * s);
}

/* |xv| for the corner x opposite halfedge e (e: u->w, length l) and v at
 * fraction s from u, measured from the nearer endpoint of e. */
static double cevian_in_face(const cm_tri *t, int32_t e, double s)
{
    double l = t->len[e], lwx = t->len[cm_next(e)], lxu = t->len[cm_prev(e)];
    if (s <= 0.5) return cevian(lxu, s * l, cm_angle_from_lengths(lwx, lxu, l));
    return cevian(lwx, (1.0 - s) * l, cm_angle_from_lengths(lxu, lwx, l));
}

cm_status cm_intrinsic_split_edge(cm_tri *t, int32_t h, double s,
                                  int32_t *new_vertex, cm_error *err)
{
    if (new_vertex) *new_vertex = -1;
    if (h < 0 || h >= 3 * t->nf)
        return cm_fail(err, CM_ERR_INTERNAL, 0, h, "split of halfedge %d out of range (%d faces)",
                       (int)h, (int)t->nf);
    if (!(s > 0.0 && s < 1.0))
        return cm_fail(err, CM_ERR_INTERNAL, 0, h, "split fraction %g of halfedge %d not in (0,1)",
                       s, (int)h);
    int32_t g = t->twin[h];
    int32_t addf = g >= 0 ? 2 : 1;
    /* The rewrite below assumes the two faces share only the split edge
     * (true unless a vertex has two triangles sharing two edges, which
     * neither the input nor the refused flips produce). */
    int32_t tn = t->twin[cm_next(h)], tp = t->twin[cm_prev(h)];
    if (g >= 0 && ((tn >= 0 && tn / 3 == g / 3) || (tp >= 0 && tp / 3 == g / 3)))
        return cm_fail(err, CM_ERR_INTERNAL, 0, h,
                       "faces %d and %d share two edges; cannot split halfedge %d",
                       (int)(h / 3), (int)(g / 3), (int)h);
    if (t->nv >= INT32_MAX - 1 || t->nf >= INT32_MAX / 3 - 2)
        return cm_fail(err, CM_ERR_NOMEM, 0, h, "triangulation too large to split (%d faces)",
                       (int)t->nf);
    if (t->nv + 1 > t->cap_v || t->nf + addf > t->cap_f) {
        /* Grow by half again so that many splits stay amortised O(1). */
        int64_t cv = t->cap_v, cf = t->cap_f;
        if (t->nv + 1 > cv) cv = t->nv + 1 + cv / 2;
        if (t->nf + addf > cf) cf = t->nf + addf + cf / 2;
        if (cv > INT32_MAX - 1) cv = INT32_MAX - 1;
        if (cf > INT32_MAX / 3 - 1) cf = INT32_MAX / 3 - 1;
        if (cm_tri_reserve(t, (int32_t)cv, (int32_t)cf) != CM_OK)
            return cm_fail(err, CM_ERR_NOMEM, 0, h, "out of memory splitting halfedge %d", (int)h);
    }

    int32_t hn = cm_next(h), hp = cm_prev(h);
    int32_t a = t->tri[h], b = t->tri[hn], c = t->tri[hp];
    int32_t o_bc = t->twin[hn], o_ca = t->twin[hp];
    double l = t->len[h], lbc = t->len[hn], lca = t->len[hp];
    double lav = s * l, lvb = (1.0 - s) * l;
    double lcv = cevian_in_face(t, h, s);
    int32_t v = t->nv++;
    t->split_a[v] = a;
    t->split_b[v] = b;
    t->split_t[v] = s;

    int32_t f0 = h / 3, f2 = t->nf, p = 3 * f0, r = 3 * f2;
    int32_t q = -1, w = -1; /* slots of f1 and f3 when interior */
    if (g >= 0) { q = 3 * (g / 3); w = 3 * (t->nf + 1); }

    /* Read f1's data before f0's slots are rewritten (f1 != f0: a face has
     * no edge twinned with itself, as there are no loops). */
    int32_t d = -1, o_ad = -1, o_db = -1;
    double lad = 0, ldb = 0, ldv = 0;
    if (g >= 0) {
        int32_t gn = cm_next(g), gp = cm_prev(g);
        d = t->tri[gp];
        o_ad = t->twin[gn];
        o_db = t->twin[gp];
        lad = t->len[gn];
        ldb = t->len[gp];
        ldv = cevian_in_face(t, g, 1.0 - s); /* g runs b->a: v at 1-s from b */
    }

    /* f0 = (a, v, c): a->v, v->c, c->a */
    t->tri[p] = a;     t->twin[p] = g >= 0 ? w : -1; t->len[p] = lav;
    t->tri[p + 1] = v; t->twin[p + 1] = r + 2;       t->len[p + 1] = lcv;
    t->tri[p + 2] = c; t->twin[p + 2] = o_ca;        t->len[p + 2] = lca;
    /* f2 = (v, b, c): v->b, b->c, c->v */
    t->tri[r] = v;     t->twin[r] = g >= 0 ? q : -1; t->len[r] = lvb;
    t->tri[r + 1] = b; t->twin[r + 1] = o_bc;        t->len[r + 1] = lbc;
    t->tri[r + 2] = c; t->twin[r + 2] = p + 1;       t->len[r + 2] = lcv;
    if (o_ca >= 0) t->twin[o_ca] = p + 2;
    if (o_bc >= 0) t->twin[o_bc] = r + 1;
    if (g >= 0) {
        /* f1 = (b, v, d): b->v, v->d, d->b */
        t->tri[q] = b;     t->twin[q] = r;        t->len[q] = lvb;
        t->tri[q + 1] = v; t->twin[q + 1] = w + 2; t->len[q + 1] = ldv;
        t->tri[q + 2] = d; t->twin[q + 2] = o_db; t->len[q + 2] = ldb;
        /* f3 = (v, a, d): v->a, a->d, d->v */
        t->tri[w] = v;     t->twin[w] = p;        t->len[w] = lav;
        t->tri[w + 1] = a; t->twin[w + 1] = o_ad; t->len[w + 1] = lad;
        t->tri[w + 2] = d; t->twin[w + 2] = q + 1; t->len[w + 2] = ldv;
        if (o_db >= 0) t->twin[o_db] = q + 2;
        if (o_ad >= 0) t->twin[o_ad] = w + 1;
    }
    t->nf += addf;
    if (new_vertex) *new_vertex = v;
    return CM_OK;
}
