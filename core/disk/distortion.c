/* distortion.c - output quality measured on the input's own faces.
 *
 * For every triangle the affine map from the 3D triangle (in its own plane)
 * to its UV triangle is formed; its Jacobian J has singular values
 * sigma_max >= sigma_min and the quasi-conformal distortion is
 * QC = sigma_max / sigma_min (the measure the paper reports in section 4,
 * "the ratio of the larger to the smaller eigen value of the Jacobian",
 * 1 = conformal). Also: flipped and collapsed faces, the smallest UV angle,
 * area distortion, area-weighted percentiles, and the number of
 * self-intersections of the UV boundary polygon.
 *
 * Thresholds (stated once), with M the largest |UV coordinate| and P a
 * face's UV perimeter:
 *   collapsed: |UV area| <= 8 eps M P                   -> face_qc = +inf
 *   flipped:   signed UV area < -8 eps M P (or NaN)     -> face_qc = +inf
 *   tiny:      valid, UV area <= 1e-14 * mean |UV area| (counted only)
 * 8 eps M P bounds the rounding error of the area computed from double
 * coordinates of magnitude M (each edge vector is off by ~eps M): below it
 * the face's orientation is not determined by its numbers, so it is
 * neither valid nor flipped. Conformal crowding makes faces much smaller
 * than that can still be valid: a rectangle map of the alligator has faces
 * of 1e-23 of their 3D area share, correctly shaped (QC <= 8.3); they are
 * counted as tiny (a texture gives them no texels) but not as failures.
 * (Until 2026-12-14 "collapsed" was the tiny criterion, which refused such
 * maps.)
 *   float32:   signed area <= 0 once the UVs are rounded to float (what
 *              glTF's TEXCOORD_0 stores; the area of the rounded points is
 *              computed in double, which is nearly exact for them): counted
 *              only, OBJ output keeps the doubles bit-exactly
 * Faces that are neither are "valid"; every mean, percentile, maximum and
 * area ratio is taken over valid faces only. Flipped and collapsed faces
 * already fail the hard requirement and are reported by count; letting an
 * infinite QC into a mean would only hide the other faces' numbers. With no
 * valid face at all, the QC statistics are +inf.
 * min_uv_angle covers every face: a flipped face counts as angle 0, a
 * collapsed one with its own (tiny) smallest angle.
 * Percentile p (area-weighted): the smallest face value q such that the 3D
 * area of the valid faces with QC <= q is >= p times their total area.
 * Cost: O(nf) plus a radix sort; 1.4M faces in about 0.2 s (-O2).
 */
#include "distortion.h"
#include "circlemap_error.h"
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define CM_TINY_REL 1e-14

double cm_uv_signed_area(const double *uv, int32_t a, int32_t b, int32_t c)
{
    /* Differences first: the cross product of edge vectors loses far less
     * than the shoelace sum of absolute coordinates when the triangle is
     * small compared with its distance from the origin. */
    double ux = uv[2 * b] - uv[2 * a], uy = uv[2 * b + 1] - uv[2 * a + 1];
    double vx = uv[2 * c] - uv[2 * a], vy = uv[2 * c + 1] - uv[2 * a + 1];
    return 0.5 * (ux * vy - uy * vx);
}

/* The face with its UVs rounded to float keeps a positive area. */
static int float_valid(const double *u0, const double *u1, const double *u2)
{
    double p[6] = {(float)u0[0], (float)u0[1], (float)u1[0], (float)u1[1], (float)u2[0], (float)u2[1]};
    return cm_uv_signed_area(p, 0, 1, 2) > 0;
}

double cm_uv_bad_tau(const double *uv, const int32_t *tri, int32_t nf)
{
    double umax = 0;
    for (size_t h = 0; h < 3 * (size_t)nf; h++) {
        double u = fabs(uv[2 * (size_t)tri[h]]), w = fabs(uv[2 * (size_t)tri[h] + 1]);
        if (isfinite(u)) umax = fmax(umax, u);
        if (isfinite(w)) umax = fmax(umax, w);
    }
    return CM_BAD_FACTOR * CM_ROUNDING_FACTOR * DBL_EPSILON * umax;
}

int cm_uv_face_bad(const double *uv, const int32_t *t, double tau)
{
    return !(cm_uv_signed_area(uv, t[0], t[1], t[2]) > tau * cm_uv_perimeter(uv, t[0], t[1], t[2]));
}

int64_t cm_uv_count_bad(const double *uv, const int32_t *tri, int32_t nf)
{
    double tau = cm_uv_bad_tau(uv, tri, nf);
    int64_t n = 0;
    for (int32_t f = 0; f < nf; f++) n += cm_uv_face_bad(uv, tri + 3 * (size_t)f, tau);
    return n;
}

int cm_uv_orientation(const double *uv, const int32_t *tri, int32_t nf)
{
    int64_t pos = 0, neg = 0;
    double area = 0;
    for (int32_t f = 0; f < nf; f++) {
        double a = cm_uv_signed_area(uv, tri[3 * f], tri[3 * f + 1], tri[3 * f + 2]);
        pos += a > 0;
        neg += a < 0;
        area += a;
    }
    return neg > pos || (neg == pos && area < 0) ? -1 : 1;
}

double cm_uv_perimeter(const double *uv, int32_t a, int32_t b, int32_t c)
{
    const double *u0 = uv + 2 * (size_t)a, *u1 = uv + 2 * (size_t)b, *u2 = uv + 2 * (size_t)c;
    return hypot(u1[0] - u0[0], u1[1] - u0[1]) + hypot(u2[0] - u1[0], u2[1] - u1[1]) +
           hypot(u0[0] - u2[0], u0[1] - u2[1]);
}

/* Degenerate: a == 0 or c == 0. */
int cm_triangle_frame(const double *p0, const double *p1, const double *p2,
                      double *a, double *b, double *c, double *area2)
{
    double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
    double e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
    double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                   e1[0] * e2[1] - e1[1] * e2[0]};
    double l1 = sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
    double an = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(l1 > 0) || !(an > 0) || !isfinite(an)) return 0;
    *a = l1;
    *b = (e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]) / l1;
    *c = an / l1; /* |e2| sin(angle at p0) */
    *area2 = an;
    return 1;
}

/* Smallest corner angle of a UV triangle, as the pair (|cross|, dot) at
 * its corner. It is the corner opposite the shortest side, and it is at
 * most 60 degrees, so dot > 0 and tan(angle) = |cross| / dot orders the
 * faces: the caller keeps the pair with the smallest ratio and takes one
 * atan2(|cross|, dot) at the end (accurate for needles, unlike acos), which
 * avoids an atan2 per face. */
static void min_corner(const double *u0, const double *u1, const double *u2, double *cr, double *dt)
{
    const double *p[3] = {u0, u1, u2};
    double best = INFINITY;
    int at = 0;
    for (int i = 0; i < 3; i++) { /* side opposite corner i */
        const double *x = p[(i + 1) % 3], *y = p[(i + 2) % 3];
        double dx = y[0] - x[0], dy = y[1] - x[1], l2 = dx * dx + dy * dy;
        if (l2 < best) { best = l2; at = i; }
    }
    const double *o = p[at], *x = p[(at + 1) % 3], *y = p[(at + 2) % 3];
    double ax = x[0] - o[0], ay = x[1] - o[1], bx = y[0] - o[0], by = y[1] - o[1];
    *cr = fabs(ax * by - ay * bx);
    *dt = ax * bx + ay * by;
}

typedef struct { double q, w; } qc_item;

/* Stable LSD radix sort of items by q, 16 bits per pass. Every q here is
 * finite and >= 1, so its IEEE-754 bit pattern read as an unsigned integer
 * orders like the value. Passes whose digit is the same for every item
 * (typically the sign/exponent bits) are skipped. Equal values keep face
 * order, so the result is deterministic; 1.4M faces sort in tens of ms where
 * qsort took ~0.3 s. tmp has n items; cnt 65536 + 1 entries. */
static void sort_items(qc_item *it, qc_item *tmp, size_t *cnt, size_t n)
{
    qc_item *src = it, *dst = tmp;
    for (int pass = 0; pass < 4; pass++) {
        int shift = 16 * pass;
        memset(cnt, 0, 65537 * sizeof *cnt);
        for (size_t k = 0; k < n; k++) {
            uint64_t key;
            memcpy(&key, &src[k].q, sizeof key);
            cnt[((key >> shift) & 0xffff) + 1]++;
        }
        int trivial = 0;
        for (size_t d = 1; d <= 65536; d++)
            if (cnt[d] == n) { trivial = 1; break; }
        if (trivial) continue;
        for (size_t d = 0; d < 65536; d++) cnt[d + 1] += cnt[d];
        for (size_t k = 0; k < n; k++) {
            uint64_t key;
            memcpy(&key, &src[k].q, sizeof key);
            dst[cnt[(key >> shift) & 0xffff]++] = src[k];
        }
        qc_item *t = src; src = dst; dst = t;
    }
    if (src != it) memcpy(it, src, n * sizeof *it);
}

/* Area-weighted percentile: the smallest q among the face values such that
 * the 3D area of the faces with QC <= q is >= p * (total area). Items sorted
 * ascending; cum[] is the running sum of weights. */
static double weighted_percentile(const qc_item *it, const double *cum, size_t n, double p)
{
    double target = p * cum[n - 1];
    /* Binary search for the first k with cum[k] >= target. */
    size_t lo = 0, hi = n - 1;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (cum[mid] >= target) hi = mid; else lo = mid + 1;
    }
    return it[lo].q;
}

cm_status cm_distortion_compute(const double *pos3, const int32_t *tri, int32_t nf,
                                const double *uv, double *face_qc,
                                cm_stats *st, cm_error *err)
{
    if (!pos3 || !tri || !uv || !face_qc || !st)
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "cm_distortion_compute: NULL argument");
    if (nf <= 0)
        return cm_fail(err, CM_ERR_EMPTY, 0, -1, "cm_distortion_compute: no faces (nf = %d)", (int)nf);

    double *a3 = malloc((size_t)nf * sizeof *a3);   /* 3D area per face */
    double *auv = malloc((size_t)nf * sizeof *auv); /* signed UV area per face */
    qc_item *items = malloc((size_t)nf * sizeof *items);
    qc_item *tmp = malloc((size_t)nf * sizeof *tmp);
    double *cum = malloc((size_t)nf * sizeof *cum);
    size_t *cnt = malloc(65537 * sizeof *cnt);
    if (!a3 || !auv || !items || !tmp || !cum || !cnt) {
        free(a3); free(auv); free(items); free(tmp); free(cum); free(cnt);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory computing distortion of %d faces", (int)nf);
    }

    /* Pass 1: areas; the collapse threshold needs the mean |UV area|. */
    double sum_abs_uv = 0;
    int64_t degenerate3 = 0, first_degenerate3 = -1;
    for (int32_t f = 0; f < nf; f++) {
        const int32_t *t = tri + 3 * (size_t)f;
        double a, b, c, area2;
        if (!cm_triangle_frame(pos3 + 3 * (size_t)t[0], pos3 + 3 * (size_t)t[1], pos3 + 3 * (size_t)t[2],
                         &a, &b, &c, &area2)) {
            if (first_degenerate3 < 0) first_degenerate3 = f;
            degenerate3++;
            area2 = 0;
        }
        a3[f] = 0.5 * area2;
        auv[f] = cm_uv_signed_area(uv, t[0], t[1], t[2]);
        if (isfinite(auv[f])) sum_abs_uv += fabs(auv[f]);
    }
    if (degenerate3) {
        free(a3); free(auv); free(items); free(tmp); free(cum); free(cnt);
        /* Topology refuses zero-area faces, so this is a caller bug or a
         * non-finite position that slipped through. */
        return cm_fail(err, CM_ERR_DEGENERATE_FACE, 0, first_degenerate3,
                       "%lld faces have zero or non-finite 3D area (first: face %lld)",
                       (long long)degenerate3, (long long)first_degenerate3);
    }
    double tiny_tol = CM_TINY_REL * (sum_abs_uv / (double)nf);
    double umax = 0; /* M of the thresholds */
    for (int64_t c = 0; c < 3 * (int64_t)nf; c++) {
        umax = fmax(umax, fabs(uv[2 * (size_t)tri[c]]));
        umax = fmax(umax, fabs(uv[2 * (size_t)tri[c] + 1]));
    }

    /* Pass 2: per-face QC and the sums over valid faces. */
    int64_t flipped = 0, collapsed = 0, tiny = 0, float_bad = 0;
    double best_cross = 1, best_dot = 0; /* ratio +inf: no face seen yet */
    int any_flipped = 0;
    size_t nvalid = 0;
    double sum_a3_valid = 0, sum_auv_valid = 0, sum_qc_w = 0, qc_max = 0;
    for (int32_t f = 0; f < nf; f++) {
        const int32_t *t = tri + 3 * (size_t)f;
        const double *u0 = uv + 2 * (size_t)t[0], *u1 = uv + 2 * (size_t)t[1], *u2 = uv + 2 * (size_t)t[2];
        double A = auv[f];
        if (!float_valid(u0, u1, u2)) float_bad++;
        double P = cm_uv_perimeter(uv, t[0], t[1], t[2]);
        int resolved = fabs(A) > CM_ROUNDING_FACTOR * DBL_EPSILON * umax * P;
        if (!(A > 0) && !(resolved == 0 && A == A)) { /* flipped, or NaN */
            flipped++;
            face_qc[f] = INFINITY;
            any_flipped = 1; /* a flipped face counts as angle 0 */
            continue;
        }
        if (!(A > 0)) { /* unresolved, non-positive: collapsed, angle 0 */
            collapsed++;
            face_qc[f] = INFINITY;
            any_flipped = 1;
            continue;
        }
        double cr, dt;
        min_corner(u0, u1, u2, &cr, &dt);
        if (cr * best_dot < best_cross * dt) { best_cross = cr; best_dot = dt; } /* cr/dt < best */
        if (!resolved) {
            collapsed++;
            face_qc[f] = INFINITY;
            continue;
        }
        if (A <= tiny_tol) tiny++;
        /* J = U P^-1 with P = [[a, b], [0, c]] the local 3D frame and U the
         * UV edge vectors as columns. */
        double a, b, c, area2;
        cm_triangle_frame(pos3 + 3 * (size_t)t[0], pos3 + 3 * (size_t)t[1], pos3 + 3 * (size_t)t[2],
                    &a, &b, &c, &area2);
        double U11 = u1[0] - u0[0], U12 = u2[0] - u0[0];
        double U21 = u1[1] - u0[1], U22 = u2[1] - u0[1];
        double J11 = U11 / a, J21 = U21 / a;
        double J12 = (U12 - b * J11) / c, J22 = (U22 - b * J21) / c;
        /* Closed-form singular values of a 2x2 matrix: split J into its
         * conformal part (E, H) and anticonformal part (F, G); then
         * sigma_max = |(E,H)| + |(F,G)| and sigma_min = det / sigma_max.
         * det is taken from the two areas rather than J11 J22 - J12 J21: it
         * is the same quantity, computed with less cancellation, and it is
         * exactly the sign test used for "flipped". */
        double E = 0.5 * (J11 + J22), F = 0.5 * (J11 - J22);
        double G = 0.5 * (J21 + J12), H = 0.5 * (J21 - J12);
        /* sqrt rather than hypot: J's entries are far from overflow and
         * hypot costs a third of the loop. */
        double smax = sqrt(E * E + H * H) + sqrt(F * F + G * G);
        double det = A / a3[f];
        double q = smax * smax / det;
        if (q < 1) q = 1; /* round-off below 1 for exact similarities */
        face_qc[f] = q;
        items[nvalid].q = q;
        items[nvalid].w = a3[f];
        nvalid++;
        sum_a3_valid += a3[f];
        sum_auv_valid += A;
        sum_qc_w += a3[f] * q;
        if (q > qc_max) qc_max = q;
    }

    st->flipped_faces = flipped;
    st->collapsed_faces = collapsed;
    st->tiny_faces = tiny;
    st->float32_invalid_faces = float_bad;
    st->min_uv_angle = any_flipped ? 0 : (best_dot > 0 || best_cross == 0 ? atan2(best_cross, best_dot) : M_PI);
    if (nvalid == 0) {
        st->qc_mean = st->qc_max = st->qc_p50 = st->qc_p95 = st->qc_p99 = st->qc_p99_faces = INFINITY;
        st->area_log_mean = INFINITY;
        st->area_ratio_min = 0;
        st->area_ratio_max = INFINITY;
    } else {
        st->qc_mean = sum_qc_w / sum_a3_valid;
        st->qc_max = qc_max;
        sort_items(items, tmp, cnt, nvalid);
        double run = 0;
        for (size_t k = 0; k < nvalid; k++) { run += items[k].w; cum[k] = run; }
        st->qc_p50 = weighted_percentile(items, cum, nvalid, 0.50);
        st->qc_p95 = weighted_percentile(items, cum, nvalid, 0.95);
        st->qc_p99 = weighted_percentile(items, cum, nvalid, 0.99);
        /* by count: the smallest q with at least 99 % of the valid faces at
         * or below it (PEERS.md's p99 figures match this count, not the area-weighted one) */
        size_t k99 = (size_t)ceil(0.99 * (double)nvalid);
        st->qc_p99_faces = items[k99 > 0 ? k99 - 1 : 0].q;

        /* Area distortion r_f = (A_uv / sum A_uv) / (A_3d / sum A_3d) over
         * valid faces: 1 when the map scales every face alike. */
        double norm = sum_a3_valid / sum_auv_valid, sum_log = 0;
        double rmin = INFINITY, rmax = 0;
        for (int32_t f = 0; f < nf; f++) {
            if (!isfinite(face_qc[f])) continue;
            double r = (auv[f] / a3[f]) * norm;
            sum_log += a3[f] * fabs(log(r));
            if (r < rmin) rmin = r;
            if (r > rmax) rmax = r;
        }
        st->area_log_mean = sum_log / sum_a3_valid;
        st->area_ratio_min = rmin;
        st->area_ratio_max = rmax;
    }
    free(a3); free(auv); free(items); free(tmp); free(cum); free(cnt);
    return CM_OK;
}

/* ---- boundary self-intersections ----------------------------------------- */

/* Orientation predicate sign(det[b - a, c - a]), exact for finite doubles
 * barring overflow/underflow. A static filter decides almost every call:
 * the determinant of the differences is trusted when its magnitude exceeds
 * 3.3306690738754716e-16 * (|dx1 dy2| + |dy1 dx2|) (Shewchuk's ccwerrboundA,
 * (3 + 16 eps) eps). Otherwise the determinant is expanded into six products
 * of input coordinates, each split exactly with fma into value + error, and
 * the twelve terms are summed into a non-overlapping expansion with
 * error-free two-sums; the sign of its largest component is exact. */
static void two_sum(double a, double b, double *s, double *e)
{
    double x = a + b, bv = x - a, av = x - bv;
    *s = x;
    *e = (a - av) + (b - bv);
}

static int orient_exact(const double *a, const double *b, const double *c)
{
    /* det = (ax by - ay bx) + (bx cy - by cx) + (cx ay - cy ax) */
    double p[6] = {a[0] * b[1], -(a[1] * b[0]), b[0] * c[1], -(b[1] * c[0]), c[0] * a[1], -(c[1] * a[0])};
    double terms[12];
    terms[0] = p[0]; terms[1] = fma(a[0], b[1], -p[0]);
    terms[2] = p[1]; terms[3] = -fma(a[1], b[0], p[1]);
    terms[4] = p[2]; terms[5] = fma(b[0], c[1], -p[2]);
    terms[6] = p[3]; terms[7] = -fma(b[1], c[0], p[3]);
    terms[8] = p[4]; terms[9] = fma(c[0], a[1], -p[4]);
    terms[10] = p[5]; terms[11] = -fma(c[1], a[0], p[5]);
    /* Grow-expansion: e[] stays non-overlapping and ordered by magnitude. */
    double e[12];
    int m = 0;
    for (int i = 0; i < 12; i++) {
        double q = terms[i];
        for (int j = 0; j < m; j++) {
            double s, err;
            two_sum(q, e[j], &s, &err);
            e[j] = err;
            q = s;
        }
        e[m++] = q;
    }
    for (int j = m - 1; j >= 0; j--)
        if (e[j] != 0) return e[j] > 0 ? 1 : -1;
    return 0;
}

static int orient(const double *a, const double *b, const double *c)
{
    double l = (b[0] - a[0]) * (c[1] - a[1]);
    double r = (b[1] - a[1]) * (c[0] - a[0]);
    double det = l - r;
    double bound = 3.3306690738754716e-16 * (fabs(l) + fabs(r));
    if (det > bound) return 1;
    if (-det > bound) return -1;
    return orient_exact(a, b, c);
}

/* Closed segments p1p2 and q1q2 share at least one point. */
static int segments_meet(const double *p1, const double *p2, const double *q1, const double *q2)
{
    int o1 = orient(p1, p2, q1), o2 = orient(p1, p2, q2);
    int o3 = orient(q1, q2, p1), o4 = orient(q1, q2, p2);
    if (o1 == 0 && o2 == 0) {
        /* Collinear (then o3 == o4 == 0 too): overlap of the projections. */
        for (int k = 0; k < 2; k++) {
            double plo = fmin(p1[k], p2[k]), phi = fmax(p1[k], p2[k]);
            double qlo = fmin(q1[k], q2[k]), qhi = fmax(q1[k], q2[k]);
            if (phi < qlo || qhi < plo) return 0;
        }
        return 1;
    }
    return o1 * o2 <= 0 && o3 * o4 <= 0;
}

/* Segments i and j (i != j) of an n-gon share a polygon vertex. */
static int adjacent(int32_t i, int32_t j, int32_t n)
{
    int32_t d = i > j ? i - j : j - i;
    return d == 1 || d == n - 1;
}

/* Uniform grid over the polygon's bounding box with about n cells. Each
 * segment is entered in the cells its bounding box covers; a segment whose
 * box covers more than LONG_CELLS cells is kept on a separate "long" list
 * and tested against every segment by bounding box (there are few: their
 * total length is bounded by the perimeter). A pair sharing several cells
 * is counted once, in the cell holding the lower-left corner of the
 * intersection of the two boxes. Expected O(n) to O(n^1.5) for mesh
 * boundaries; the worst case is O(n^2). Returns -1 when a loop vertex has a
 * non-finite UV or memory runs out (no count is possible then). */
#define LONG_CELLS 64

int64_t cm_boundary_self_intersections(const double *uv, const int32_t *loop, int32_t n)
{
    if (!uv || !loop || n < 4) return 0;
    double xmin = INFINITY, ymin = INFINITY, xmax = -INFINITY, ymax = -INFINITY;
    for (int32_t i = 0; i < n; i++) {
        const double *p = uv + 2 * (size_t)loop[i];
        if (!isfinite(p[0]) || !isfinite(p[1])) return -1;
        xmin = fmin(xmin, p[0]); xmax = fmax(xmax, p[0]);
        ymin = fmin(ymin, p[1]); ymax = fmax(ymax, p[1]);
    }
    double w = xmax - xmin, h = ymax - ymin;
    double cell = sqrt(w * h / (double)n);
    double ext = fmax(w, h);
    if (!(cell >= ext / (double)n)) cell = ext / (double)n; /* thin boxes */
    if (!(cell > 0)) cell = 1; /* all points coincide */
    int64_t gx = (int64_t)(w / cell) + 1, gy = (int64_t)(h / cell) + 1;

    /* Cell ranges per segment. */
    int32_t *c0 = malloc(4 * (size_t)n * sizeof *c0);
    uint8_t *is_long = calloc((size_t)n, 1);
    int64_t *count = calloc((size_t)(gx * gy + 1), sizeof *count);
    int32_t *longs = malloc((size_t)n * sizeof *longs);
    int32_t *items = NULL;
    int64_t result = 0;
    if (!c0 || !is_long || !count || !longs) { result = -1; goto done; }
    int32_t nlong = 0;
    for (int32_t i = 0; i < n; i++) {
        const double *p = uv + 2 * (size_t)loop[i], *q = uv + 2 * (size_t)loop[(i + 1) % n];
        int32_t x0 = (int32_t)((fmin(p[0], q[0]) - xmin) / cell), x1 = (int32_t)((fmax(p[0], q[0]) - xmin) / cell);
        int32_t y0 = (int32_t)((fmin(p[1], q[1]) - ymin) / cell), y1 = (int32_t)((fmax(p[1], q[1]) - ymin) / cell);
        if (x1 >= gx) x1 = (int32_t)gx - 1;
        if (y1 >= gy) y1 = (int32_t)gy - 1;
        c0[4 * i] = x0; c0[4 * i + 1] = x1; c0[4 * i + 2] = y0; c0[4 * i + 3] = y1;
        if ((int64_t)(x1 - x0 + 1) * (y1 - y0 + 1) > LONG_CELLS) {
            is_long[i] = 1;
            longs[nlong++] = i;
            continue;
        }
        for (int32_t y = y0; y <= y1; y++)
            for (int32_t x = x0; x <= x1; x++) count[(int64_t)y * gx + x + 1]++;
    }
    /* Counting sort of (cell, segment) entries: offsets, then fill. */
    for (int64_t k = 0; k < gx * gy; k++) count[k + 1] += count[k];
    items = malloc((size_t)(count[gx * gy] + 1) * sizeof *items);
    if (!items) { result = -1; goto done; }
    {
        int64_t *fill = count; /* reuse: fill[k] advances from the start of cell k */
        for (int32_t i = 0; i < n; i++) {
            if (is_long[i]) continue;
            for (int32_t y = c0[4 * i + 2]; y <= c0[4 * i + 3]; y++)
                for (int32_t x = c0[4 * i]; x <= c0[4 * i + 1]; x++)
                    items[fill[(int64_t)y * gx + x]++] = i;
        }
        /* fill[k] is now the end of cell k, i.e. the start of cell k + 1. */
        for (int64_t k = 0; k < gx * gy; k++) {
            int64_t lo = k ? fill[k - 1] : 0, hi = fill[k];
            int32_t cx = (int32_t)(k % gx), cy = (int32_t)(k / gx);
            for (int64_t s = lo; s < hi; s++) {
                int32_t i = items[s];
                for (int64_t t = s + 1; t < hi; t++) {
                    int32_t j = items[t];
                    if (adjacent(i, j, n)) continue;
                    int32_t ix = c0[4 * i] > c0[4 * j] ? c0[4 * i] : c0[4 * j];
                    int32_t iy = c0[4 * i + 2] > c0[4 * j + 2] ? c0[4 * i + 2] : c0[4 * j + 2];
                    if (ix != cx || iy != cy) continue; /* counted in another cell */
                    const double *p1 = uv + 2 * (size_t)loop[i], *p2 = uv + 2 * (size_t)loop[(i + 1) % n];
                    const double *q1 = uv + 2 * (size_t)loop[j], *q2 = uv + 2 * (size_t)loop[(j + 1) % n];
                    if (segments_meet(p1, p2, q1, q2)) result++;
                }
            }
        }
    }
    /* Long segments against everything (long pairs once: j > i). */
    for (int32_t a = 0; a < nlong; a++) {
        int32_t i = longs[a];
        const double *p1 = uv + 2 * (size_t)loop[i], *p2 = uv + 2 * (size_t)loop[(i + 1) % n];
        double bx0 = fmin(p1[0], p2[0]), bx1 = fmax(p1[0], p2[0]);
        double by0 = fmin(p1[1], p2[1]), by1 = fmax(p1[1], p2[1]);
        for (int32_t j = 0; j < n; j++) {
            if (j == i || adjacent(i, j, n) || (is_long[j] && j < i)) continue;
            const double *q1 = uv + 2 * (size_t)loop[j], *q2 = uv + 2 * (size_t)loop[(j + 1) % n];
            if (fmax(q1[0], q2[0]) < bx0 || fmin(q1[0], q2[0]) > bx1 ||
                fmax(q1[1], q2[1]) < by0 || fmin(q1[1], q2[1]) > by1) continue;
            if (segments_meet(p1, p2, q1, q2)) result++;
        }
    }
done:
    free(c0); free(is_long); free(count); free(longs); free(items);
    return result;
}
