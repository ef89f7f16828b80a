/* layout.c - stage 3 (paper section 2.5): the triangles laid out in the
 * plane from the intersection angles theta and the log circumradii rho.
 *
 * In face k the angle opposite halfedge h is the inscribed angle
 * phi_h = f_e(rho_k - rho_l) of Eq. 6 (pi - theta_h on the boundary), so
 * the edge is |e_h| = 2 exp(rho_k) sin(phi_h). Faces are visited breadth
 * first over the dual graph from a central face. Each visited face knows
 * one edge together with its direction angle; its third vertex is placed
 * from that edge's start point with the known length and the direction
 * plus the corner angle, and its two other edges hand their directions
 * (direction +- a corner angle) to the neighbouring faces.
 *
 * Why directions are propagated as angles: recomputing each direction from
 * the two already placed points (atan2 or a rotation of the placed edge)
 * multiplies the relative round-off by the ratio of lengths at every step:
 * on a 14-ring disk that was found to grow 10x every two rings (5e-8 at
 * the rim), while summing corner angles adds one rounding per step
 * (test_layout: 1e-15 of the diameter on 14 and 30 rings).
 * A vertex is placed once, by the first face that reaches it; the other
 * faces' view of it enters only the residual. When that residual is above
 * 1e-9 (Newton's round-off accumulated along the tree), cm_layout_run
 * refits the whole layout by least squares (layout_lsq.c).
 *
 * Start face: the middle of a longest BFS path of the dual graph (BFS from
 * the component's lowest face to the farthest face A, BFS from A to the
 * farthest face B, then the face halfway back from B to A). That roughly
 * halves the depth of the layout tree compared with starting at a corner,
 * and with it the accumulated round-off. Its halfedge 0 starts at the
 * origin pointing along +x. A second component (the pipeline never makes
 * one) is laid out the same way, also at the origin.
 */
#include "layout.h"
#include "energy.h"
#include "circlemap_error.h"
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static cm_status layout_traversal(const cm_tri *t, const double *theta, const double *rho,
                                  cm_sparse **hessian, double *uv, cm_layout_report *rep, int refit,
                                  cm_error *err);

/* The face across halfedge h, or -1. */
static int32_t across(const cm_tri *t, int32_t h)
{
    int32_t g = t->twin[h];
    return g < 0 ? -1 : g / 3;
}

/* BFS over the dual graph from face s, over unvisited faces (dist < 0).
 * Fills dist and parent, appends the faces in visiting order to queue
 * (from index 0) and returns how many; the last one is farthest from s. */
static int32_t bfs(const cm_tri *t, int32_t s, int32_t *dist, int32_t *parent, int32_t *queue)
{
    int32_t head = 0, tail = 0;
    dist[s] = 0;
    parent[s] = -1;
    queue[tail++] = s;
    while (head < tail) {
        int32_t f = queue[head++];
        for (int i = 0; i < 3; i++) {
            int32_t n = across(t, 3 * f + i);
            if (n >= 0 && dist[n] < 0) {
                dist[n] = dist[f] + 1;
                parent[n] = f;
                queue[tail++] = n;
            }
        }
    }
    return tail;
}

/* The central face of seed's component (see the file comment); dist is
 * all -1 on entry and on return. */
static int32_t centre_face(const cm_tri *t, int32_t seed, int32_t *dist, int32_t *parent,
                           int32_t *queue)
{
    int32_t n = bfs(t, seed, dist, parent, queue);
    int32_t a = queue[n - 1];
    for (int32_t i = 0; i < n; i++) dist[queue[i]] = -1;
    n = bfs(t, a, dist, parent, queue);
    int32_t b = queue[n - 1];
    int32_t half = dist[b] / 2, c = b;
    for (int32_t i = 0; i < half; i++) c = parent[c];
    for (int32_t i = 0; i < n; i++) dist[queue[i]] = -1;
    return c;
}

/* phi of every halfedge (Eq. 6) and the edge length 2 exp(rho_k) sin phi,
 * checking that both are finite and the length positive. */
static cm_status face_angles(const cm_tri *t, const double *theta, const double *rho,
                             double *phi, double *len, cm_error *err)
{
    for (int32_t k = 0; k < t->nf; k++) {
        double d = 2.0 * exp(rho[k]);
        for (int32_t h = 3 * k; h < 3 * k + 3; h++) {
            int32_t l = across(t, h);
            double p = l >= 0 ? cm_edge_phi(rho[k] - rho[l], theta[h]) : M_PI - theta[h];
            double e = d * sin(p);
            if (!isfinite(p) || !isfinite(e) || !(e > 0.0))
                return cm_fail(err, CM_ERR_INTERNAL, 0, k,
                               "layout: face %d has a non-finite or non-positive edge "
                               "(halfedge %d: theta %g, rho %g, phi %g, length %g)",
                               (int)k, (int)h, theta[h], rho[k], p, e);
            phi[h] = p;
            len[h] = e;
        }
    }
    return CM_OK;
}

/* Place vertex v at p + len * (cos dir, sin dir) unless already placed. */
static void place(double *uv, uint8_t *placed, int32_t v, const double *p, double len, double dir)
{
    if (placed[v]) return;
    uv[2 * v] = p[0] + len * cos(dir);
    uv[2 * v + 1] = p[1] + len * sin(dir);
    placed[v] = 1;
}

/* Largest relative edge-length mismatch over every halfedge, i.e. both
 * faces' view of each edge; NaN-safe (returns NaN if any is). */
double cm_layout_residual(const cm_tri *t, const double *len, const double *uv)
{
    double res = 0.0;
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        int32_t a = t->tri[h], b = t->tri[cm_next(h)];
        double l = len[h], dx = uv[2 * a] - uv[2 * b], dy = uv[2 * a + 1] - uv[2 * b + 1];
        double dl = sqrt(dx * dx + dy * dy);
        double e = fabs(dl - l) / l;
        if (!(e <= res)) res = e;  /* also catches NaN */
    }
    return res;
}

/* eps D / l_min, see cm_layout_report. */
static double roundoff_floor(const cm_tri *t, const double *len, const double *uv)
{
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY}, lmin = INFINITY;
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        const double *p = uv + 2 * (size_t)t->tri[h];
        for (int i = 0; i < 2; i++) { lo[i] = fmin(lo[i], p[i]); hi[i] = fmax(hi[i], p[i]); }
        lmin = fmin(lmin, len[h]);
    }
    double D = hypot(hi[0] - lo[0], hi[1] - lo[1]);
    return lmin > 0 ? DBL_EPSILON * D / lmin : INFINITY;
}

cm_status cm_layout(const cm_tri *t, const double *theta, const double *rho,
                    double *uv, double *residual, cm_error *err)
{
    cm_layout_report rep;
    cm_status s = layout_traversal(t, theta, rho, NULL, uv, &rep, 0, err);
    if (residual) *residual = s == CM_OK ? rep.residual : 0.0;
    return s;
}

cm_status cm_layout_run(const cm_tri *t, const double *theta, const double *rho,
                        cm_sparse **hessian, double *uv, cm_layout_report *rep, cm_error *err)
{
    cm_layout_report r;
    cm_status s = layout_traversal(t, theta, rho, hessian, uv, &r, 1, err);
    if (rep) *rep = r;
    return s;
}

static cm_status layout_traversal(const cm_tri *t, const double *theta, const double *rho,
                                  cm_sparse **hessian, double *uv, cm_layout_report *rep, int refit,
                                  cm_error *err)
{
    int32_t nf = t->nf;
    memset(rep, 0, sizeof *rep);
    if (nf == 0) return CM_OK;
    size_t n = (size_t)nf;
    double *phi = malloc(3 * n * sizeof *phi);
    double *len = malloc(3 * n * sizeof *len);
    double *dir = malloc(n * sizeof *dir);       /* direction of entry[f] */
    int32_t *entry = malloc(n * sizeof *entry);  /* the halfedge f was entered by */
    int32_t *dist = malloc(n * sizeof *dist);
    int32_t *parent = malloc(n * sizeof *parent);
    int32_t *queue = malloc(n * sizeof *queue);
    uint8_t *placed = calloc(t->nv > 0 ? (size_t)t->nv : 1, 1);
    cm_status st = CM_OK;
    if (!phi || !len || !dir || !entry || !dist || !parent || !queue || !placed) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for the layout (%d faces)", (int)nf);
        goto done;
    }
    st = face_angles(t, theta, rho, phi, len, err);
    if (st != CM_OK) goto done;

    for (int32_t f = 0; f < nf; f++) dist[f] = -1;
    /* entry[f] >= 0 marks a face as reached by the layout traversal. */
    for (int32_t f = 0; f < nf; f++) entry[f] = -1;
    for (int32_t seed = 0; seed < nf; seed++) {
        if (entry[seed] >= 0) continue;
        int32_t s = centre_face(t, seed, dist, parent, queue);
        int32_t h0 = 3 * s;
        const double origin[2] = {0.0, 0.0};
        int32_t a0 = t->tri[h0];
        if (!placed[a0]) { uv[2 * a0] = 0.0; uv[2 * a0 + 1] = 0.0; placed[a0] = 1; }
        place(uv, placed, t->tri[cm_next(h0)], origin, len[h0], 0.0);
        entry[s] = h0;
        dir[s] = 0.0;
        int32_t head = 0, tail = 0;
        queue[tail++] = s;
        while (head < tail) {
            int32_t f = queue[head++];
            int32_t h = entry[f], hn = cm_next(h), hp = cm_prev(h);
            int32_t a = t->tri[h], c = t->tri[hp];
            double d = dir[f];
            /* In the ccw face (a, b, c): the angle at a is phi[hn], at b
             * phi[hp]; a->c points along d + phi[hn], c->b along d - phi[hp]. */
            double dac = d + phi[hn], dcb = d - phi[hp];
            place(uv, placed, c, uv + 2 * a, len[hp], dac);
            int32_t g = t->twin[hp];                 /* runs a->c */
            if (g >= 0 && entry[g / 3] < 0) {
                entry[g / 3] = g;
                dir[g / 3] = dac;
                queue[tail++] = g / 3;
            }
            g = t->twin[hn];                         /* runs c->b */
            if (g >= 0 && entry[g / 3] < 0) {
                entry[g / 3] = g;
                dir[g / 3] = dcb;
                queue[tail++] = g / 3;
            }
            /* The entry edge's own twin is the face we came from. The
             * start face also hands its first edge to the face beyond. */
            if (f == s) {
                g = t->twin[h];                      /* runs b->a */
                if (g >= 0 && entry[g / 3] < 0) {
                    entry[g / 3] = g;
                    dir[g / 3] = d + M_PI;
                    queue[tail++] = g / 3;
                }
            }
        }
    }

    double res = cm_layout_residual(t, len, uv);
    if (!isfinite(res)) {
        st = cm_fail(err, CM_ERR_INTERNAL, 0, -1, "layout produced non-finite positions");
        goto done;
    }
    rep->residual = rep->traversal_residual = res;
    rep->roundoff_floor = roundoff_floor(t, len, uv);
    if (refit && res > CM_LAYOUT_LSQ_THRESHOLD) {
        size_t nuv = 2 * (size_t)t->nv;
        double *fit = malloc((nuv ? nuv : 1) * sizeof *fit);
        if (!fit) {
            st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for the layout (%d faces)", (int)nf);
            goto done;
        }
        memcpy(fit, uv, nuv * sizeof *fit);
        /* A fit that cannot be computed keeps the traversal: on crowded
         * maps (log radii spanning 60-80) the weights 1 / l^2 span more
         * than a double's range and CHOLMOD finds the Laplacian not
         * positive definite. Only running out of memory is an error. */
        cm_error fit_err;
        int reused = 0, rigid = 0;
        cm_status fs = cm_layout_least_squares(t, phi, len, hessian, theta, rho, fit, &reused, &rigid,
                                               &fit_err);
        double r2 = fs == CM_OK ? cm_layout_residual(t, len, fit) : NAN;
        if (fs == CM_OK && r2 < res) {
            memcpy(uv, fit, nuv * sizeof *fit);
            rep->residual = r2;
            rep->least_squares = 1;
            rep->fit_reused_hessian = reused;
            rep->fit_rigid_faces = rigid;
        }
        free(fit);
        if (fs == CM_ERR_NOMEM) {
            if (err) *err = fit_err;
            st = fs;
            goto done;
        }
    }

done:
    if (hessian) { /* not needed by a traversal alone */
        cm_sparse_free(*hessian);
        *hessian = NULL;
    }
    free(phi);
    free(len);
    free(dir);
    free(entry);
    free(dist);
    free(parent);
    free(queue);
    free(placed);
    return st;
}
