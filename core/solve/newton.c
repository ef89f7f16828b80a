/* newton.c - stage 2: minimize the circle-pattern energy S(rho) of paper
 * section 2.1 (Eq. 8) by Newton's method with a backtracking line search,
 * using the gradient of Eq. 9 and the Hessian of Eq. 10 (energy.h). The
 * paper used a black-box solver (Mosek); this is our own.
 *
 * Scale: S is linear along rho + c (1, ..., 1) (Eq. 10 has that null
 * space), so the variable holding face 0 keeps its starting value and is
 * removed from the system; the rest of the Hessian is a weighted graph
 * Laplacian of the dual graph with a Dirichlet row removed, positive
 * definite for a connected triangulation with every theta in (0, pi).
 *
 * Stiff edges. Across an edge with tiny theta, f(x) of Eq. 6 drops from
 * pi - theta to 0 within |x| ~ theta, so S has a kink of width theta there
 * and plain Newton from circumradii crawls (a prototype took > 200
 * iterations on a real mesh). The default is the mixed phase (see
 * mixed_phase below: each edge's angle is an unknown of its own, which
 * makes the kink smooth), then plain Newton to finish.
 *
 * Start. Given the angles theta came from (params.start_angles, the angle
 * QP's alpha-hat), rho starts at the least-squares fit of the sine law to
 * them and the mixed phase's angles at alpha-hat (sine_start); else rho is
 * the caller's (circumradii). Measured, iterations / factorizations with
 * the stale factors below: camelhead 7/4 from the circumradii, 4/2 from
 * the sine start.
 *
 * Phase 1 (optional, params.merge_theta > 0; the default before the mixed
 * phase existed, kept for comparison in the tests). Every interior edge
 * with theta < merge_theta merges its two faces into one variable
 * (union-find: a group's gradient is the sum of its faces' gradients, its
 * Hessian the sum of theirs, edges inside a group contribute nothing);
 * S restricted to that is minimized to max |grad| <= 1e-2 only (skipped if
 * the start is already that close), three sweeps of a nonlinear
 * Gauss-Seidel on the merged edges (relax_merged) set each stiff edge's x
 * to what its two faces want, and Newton solves the full problem from
 * there. At 5e-2 it took camelhead 10-18 iterations, but 106 on camelhead
 * subdivided once (90.8k faces) and 141 at 363k: the freed stiff edges
 * then flip from one side of their kink to the other.
 *
 * Stopping. max |grad| over the free variables <= tolerance (1e-10), or
 * stalled below a round-off floor computed at every iterate (max |grad| <=
 * floor and the last step gained less than a factor 2, or no acceptable
 * step exists there). The floor bounds the error of the computed gradient
 * itself: the gradient of a variable is a sum of terms 2 pi, 2 f,
 * 2 (pi - theta), each with an error of a few ulp, and 2 f(rho_k - rho_l)
 * inherits the rounding of rho itself amplified by |d(2f)/dx| = w_e (up to
 * 2 / theta for tiny theta):
 *   floor_v = 16 eps sum_{terms} |term| + 4 eps sum_e w_e (|rho_k| + |rho_l|),
 *   floor = max_v floor_v  (eps = DBL_EPSILON).
 * Line search: Armijo (c1 = 1e-4) on S, backtracking by quadratic
 * interpolation (see backtrack). Near the optimum the decrease
 * -g.d sinks below the round-off of S itself (about eps times the sum of
 * the magnitudes of its terms); when the predicted decrease is below
 * 1e-14 times that sum, a step is also accepted if it reduces max |grad|.
 *
 * Cost per iteration: O(nf) loops over faces and interior edges, one
 * CHOLMOD numeric factorization (the symbolic analysis is done once per
 * phase) and one solve; no allocation inside the loop. On a 980k-face grid
 * the O(nf) part (energy, gradient, Hessian values) took ~0.45 s of a
 * ~4-6 s iteration, the rest being CHOLMOD. Near the optimum an iteration
 * reuses the previous factor instead (newton_direction), and the caller
 * may keep the final Hessian with that factor (keep_hessian: the layout's
 * least-squares rotation fit solves with it).
 *
 * Report: iterations counts the mixed and the plain phase, phase1_iterations
 * phase 1; factorizations the numeric factorizations of all phases;
 * merged_faces is the number of faces in phase-1 groups of two or more;
 * gradient_norm and floor are those of the free variables at the end (the
 * derivative of the fixed face 0 is not reduced by Newton: it equals minus
 * the others' sum plus 2 pi nf - 2 sum_e (pi - theta_e), the defect of the
 * angle sums of Eqs. 3 and 5, which is zero for consistent theta). On
 * CM_OK and CM_ERR_NOT_CONVERGED rho receives the last iterate; on other
 * errors it is untouched.
 */
#include "newton.h"
#include "energy.h"
#include "circlemap_error.h"
#include "parallel.h"
#include "sparse.h"
#include <float.h>
#include <stdint.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI_HI 3.141592653589793116
#define PI_LO 1.2246467991473532e-16
#define DEFAULT_MAX_ITERATIONS 200
#define DEFAULT_TOLERANCE 1e-10
#define ARMIJO_C1 1e-4
#define MAX_BACKTRACKS 60
#define NOISE_FACTOR 1e-14
#define PHASE1_TOLERANCE 1e-2 /* phase 1 only gives a starting point */
#define RELAX_SWEEPS 3
#define MIXED_TOLERANCE 1e-8
#define MIXED_MAX_ITERATIONS 100
#define SINE_START_ABOVE 1e-6
#define PARALLEL_EDGES 16384 /* interior edges from which evaluations use two threads */

/* pi - theta without the 1.2e-16 error of M_PI (matters for theta near pi). */
static double pi_minus(double theta) { return (PI_HI - theta) + PI_LO; }

/* Everything Newton needs, allocated once by work_alloc. Face arrays have nf
 * entries, edge arrays ne (interior edges, each once), variable arrays up to
 * nf. */
typedef struct work {
    int32_t nf, ne;
    int32_t *ek, *el;        /* faces of interior edge e (halfedge h < twin) */
    cm_edge_consts *ec;      /* theta of e and its constants (energy.h) */
    double *clin;            /* per face: 2 pi - sum_bdy 2 (pi - theta), the
                                linear part of S and constant part of Eq. 9 */
    double *cmag;            /* per face: 2 pi + sum_bdy 2 (pi - theta), for the floor */
    double *rho, *rtrial;    /* current and trial rho per face */
    double *gface;           /* gradient per face */
    int32_t *var;            /* face -> variable, -1 for the fixed one */
    int32_t n;               /* number of variables of the current phase */
    int32_t *slot;           /* edge -> off-diagonal value index, or -1 */
    int32_t *colptr, *rowidx, *diag; /* Hessian pattern (upper), diag[v] */
    double *g, *gtrial, *d, *fl; /* per variable: gradient, trial gradient,
                                    step, floor accumulator */
    double *res;             /* per variable: residual of a stale-factor solve */
    double *gface1, *fl1, *dg1; /* the second half's gradient per face, floor and
                                   Hessian diagonal per variable (parallel
                                   evaluation, see eval_half), or NULL */
    int slots_unique;        /* every off-diagonal value belongs to one edge */
    int factorizations;      /* numeric factorizations, all phases */
    int have_S;              /* S_rho, mag_rho are S(rho) and its magnitude (energy()) at the */
    double S_rho, mag_rho;   /* current rho: the mixed phase's last accepted trial, which
                                newton_phase then need not evaluate again (the same bits) */
    cm_sparse *sp;
    cm_sparse *prepared;     /* cm_newton_prepare's analysed Hessian, or NULL */
} work;

static void work_free(work *w)
{
    free(w->ek); free(w->el); free(w->ec); free(w->clin); free(w->cmag);
    free(w->rho); free(w->rtrial); free(w->gface); free(w->var); free(w->slot);
    free(w->colptr); free(w->rowidx); free(w->diag);
    free(w->g); free(w->gtrial); free(w->d); free(w->fl); free(w->res);
    free(w->gface1); free(w->fl1); free(w->dg1);
    cm_sparse_free(w->sp);
    cm_sparse_free(w->prepared);
    memset(w, 0, sizeof *w);
}

static cm_status work_alloc(work *w, const cm_tri *t, const double *theta, cm_error *err)
{
    memset(w, 0, sizeof *w);
    int32_t nf = t->nf, ne = 0;
    for (int32_t h = 0; h < 3 * nf; h++)
        if (t->twin[h] > h) ne++;
    w->nf = nf;
    w->ne = ne;
    size_t F = (size_t)nf, E = (size_t)(ne ? ne : 1);
    w->ek = malloc(E * sizeof *w->ek);
    w->el = malloc(E * sizeof *w->el);
    w->ec = malloc(E * sizeof *w->ec);
    w->slot = malloc(E * sizeof *w->slot);
    w->clin = malloc(F * sizeof *w->clin);
    w->cmag = malloc(F * sizeof *w->cmag);
    w->rho = malloc(F * sizeof *w->rho);
    w->rtrial = malloc(F * sizeof *w->rtrial);
    w->gface = malloc(F * sizeof *w->gface);
    w->var = malloc(F * sizeof *w->var);
    w->colptr = malloc((F + 1) * sizeof *w->colptr);
    w->rowidx = malloc((F + E) * sizeof *w->rowidx);
    w->diag = malloc(F * sizeof *w->diag);
    w->g = malloc(F * sizeof *w->g);
    w->gtrial = malloc(F * sizeof *w->gtrial);
    w->d = malloc(F * sizeof *w->d);
    w->fl = malloc(F * sizeof *w->fl);
    w->res = malloc(F * sizeof *w->res);
    if (!w->ek || !w->el || !w->ec || !w->slot || !w->clin || !w->cmag || !w->rho ||
        !w->rtrial || !w->gface || !w->var || !w->colptr || !w->rowidx || !w->diag ||
        !w->g || !w->gtrial || !w->d || !w->fl || !w->res) {
        work_free(w);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (Newton workspace, %d faces)",
                       (int)nf);
    }
    if (ne >= PARALLEL_EDGES) { /* without them the evaluations stay serial */
        w->gface1 = malloc(F * sizeof *w->gface1);
        w->fl1 = malloc(F * sizeof *w->fl1);
        w->dg1 = malloc(F * sizeof *w->dg1);
        if (!w->gface1 || !w->fl1 || !w->dg1) {
            free(w->gface1); free(w->fl1); free(w->dg1);
            w->gface1 = w->fl1 = w->dg1 = NULL;
        }
    }
    int32_t e = 0;
    for (int32_t f = 0; f < nf; f++) { w->clin[f] = 2.0 * M_PI; w->cmag[f] = 2.0 * M_PI; }
    for (int32_t h = 0; h < 3 * nf; h++) {
        int32_t tw = t->twin[h];
        if (tw < 0) {
            w->clin[h / 3] -= 2.0 * pi_minus(theta[h]);
            w->cmag[h / 3] += 2.0 * fabs(pi_minus(theta[h]));
        } else if (tw > h) {
            w->ek[e] = h / 3;
            w->el[e] = tw / 3;
            cm_edge_consts_init(&w->ec[e], theta[h]);
            e++;
        }
    }
    return CM_OK;
}

/* ---- the energy and its derivatives at a face vector ----------------- */

typedef struct { double s, c; } ksum; /* Neumaier summation */
static void ksum_add(ksum *k, double v)
{
    double t = k->s + v;
    if (fabs(k->s) >= fabs(v)) k->c += (k->s - t) + v;
    else k->c += (v - t) + k->s;
    k->s = t;
}

/* ---- evaluations on two threads ---------------------------------------- */

/* The per-edge work of the evaluations below (a Clausen value, an atan2,
 * a sine per edge and call) is 2-3 s of Newton's 6 s on 1M faces, and the
 * second core is idle then. With at least PARALLEL_EDGES interior edges the
 * edges are split into two fixed halves (parallel.h): half 0 writes into
 * the work arrays, half 1 into its own (gface1, fl1, dg1, merged after
 * both returned; off-diagonal Hessian values are one edge's each, so both
 * halves write them in place). The split never depends on the machine, so
 * the results are the same bits with one core or two; below the bound, or
 * while faces are merged into groups (shared values), everything is one
 * half, the serial loop of before. */

enum { EVAL_ENERGY, EVAL_GRADIENT, EVAL_MIXED };

static double mixed_weight(double phi, const cm_edge_consts *c); /* the mixed phase's, below */
static double x_of_phi(double phi, double sin_theta, double h2);

typedef struct eval_half {
    int32_t e0, e1;          /* its interior edges */
    double *gf, *fl, *dg;    /* per face gradient, per variable floor and
                                Hessian diagonal (dg NULL: the values in place) */
    ksum S;                  /* energy */
    double m;                /* energy: sum of magnitudes */
    double M, wr;            /* mixed: merit part, worst scaled residual */
} eval_half;

typedef struct eval {
    int kind, hess;
    work *w;
    const double *rho, *phi; /* phi: the mixed phase's edge angles */
    double *R, *wm;          /* mixed: residual and weight per edge */
    double *vals;            /* Hessian values, when hess */
    int halves;
    eval_half h[2];
} eval;

/* Edge e's Hessian weight we into the values: the diagonals of its free
 * variables a, b (into dg instead when given) and their off-diagonal
 * entry; nothing inside a merged group or between two fixed faces. */
static void hessian_add(const work *w, double *vals, double *dg, int32_t e, int32_t a, int32_t b, double we)
{
    if (a == b) return;
    if (dg) {
        if (a >= 0) dg[a] += we;
        if (b >= 0) dg[b] += we;
    } else {
        if (a >= 0) vals[w->diag[a]] += we;
        if (b >= 0) vals[w->diag[b]] += we;
    }
    if (w->slot[e] >= 0) vals[w->slot[e]] -= we;
}

static void eval_edges(void *ctx, int part)
{
    eval *E = ctx;
    eval_half *h = &E->h[part];
    work *w = E->w;
    const double *rho = E->rho;
    const int32_t *var = w->var;
    for (int32_t e = h->e0; e < h->e1; e++) {
        int32_t k = w->ek[e], l = w->el[e];
        const cm_edge_consts *c = &w->ec[e];
        if (E->kind == EVAL_ENERGY) {
            double rk = rho[k], rl = rho[l];
            double a = cm_edge_energy(rk - rl, c), b = -c->eps * (rk + rl);
            ksum_add(&h->S, a);
            ksum_add(&h->S, b);
            h->m += fabs(a) + fabs(b);
            continue;
        }
        double pk, pl, we = 0;
        if (E->kind == EVAL_GRADIENT) {
            cm_edge_eval(rho[k] - rho[l], c, &pk, &pl, &we);
        } else {
            pk = E->phi[e];
            pl = c->eps - pk;
            double r = E->R[e] = (rho[k] - rho[l]) - x_of_phi(pk, c->sin_theta, c->h2);
            r /= c->theta;
            h->M += r * r;
            h->wr = fmax(h->wr, fabs(r));
            if (E->hess) we = E->wm[e] = mixed_weight(pk, c);
        }
        h->gf[k] -= 2.0 * pk;
        h->gf[l] -= 2.0 * pl;
        if (!E->hess) continue;
        int32_t a = var[k], b = var[l];
        if (E->kind == EVAL_GRADIENT) {
            if (a >= 0) h->fl[a] += 32.0 * DBL_EPSILON * fabs(pk);
            if (b >= 0) h->fl[b] += 32.0 * DBL_EPSILON * fabs(pl);
            if (a != b) { /* else inside a merged group (or both fixed) */
                double sens = 4.0 * DBL_EPSILON * we * (fabs(rho[k]) + fabs(rho[l]));
                if (a >= 0) h->fl[a] += sens;
                if (b >= 0) h->fl[b] += sens;
            }
        }
        hessian_add(w, E->vals, h->dg, e, a, b, we);
    }
}

/* An evaluation of `kind` at rho; half 0 accumulates into gf (the face
 * gradient, initialised by the caller) and the Hessian values vals. */
static eval eval_start(int kind, work *w, const double *rho, int hess, double *vals, double *gf)
{
    eval E;
    memset(&E, 0, sizeof E);
    E.kind = kind;
    E.hess = hess;
    E.w = w;
    E.rho = rho;
    E.vals = vals;
    E.h[0].gf = gf;
    return E;
}

/* Split the edges (two halves when allowed), run, merge half 1 into the
 * work arrays. The caller has initialised half 0's accumulators. */
static void eval_run(eval *E)
{
    work *w = E->w;
    int32_t n = w->n, nf = w->nf;
    E->halves = w->gface1 && w->slots_unique ? 2 : 1; /* gface1: ne >= PARALLEL_EDGES */
    E->h[0].e0 = 0;
    E->h[0].e1 = E->halves == 2 ? w->ne / 2 : w->ne;
    if (E->halves == 1) {
        eval_edges(E, 0);
        return;
    }
    eval_half *h1 = &E->h[1];
    h1->e0 = E->h[0].e1;
    h1->e1 = w->ne;
    h1->S = (ksum){0, 0};
    h1->m = h1->M = h1->wr = 0;
    h1->gf = w->gface1;
    h1->fl = w->fl1;
    h1->dg = w->dg1;
    if (E->kind != EVAL_ENERGY) memset(h1->gf, 0, (size_t)nf * sizeof *h1->gf);
    if (E->hess) {
        memset(h1->fl, 0, (size_t)n * sizeof *h1->fl);
        memset(h1->dg, 0, (size_t)n * sizeof *h1->dg);
    }
    cm_run_halves(eval_edges, E);
    if (E->kind != EVAL_ENERGY)
        for (int32_t f = 0; f < nf; f++) E->h[0].gf[f] += h1->gf[f];
    if (E->hess) {
        for (int32_t v = 0; v < n; v++) {
            E->vals[w->diag[v]] += h1->dg[v];
            if (E->kind == EVAL_GRADIENT) w->fl[v] += h1->fl[v];
        }
    }
    ksum_add(&E->h[0].S, h1->S.s);
    E->h[0].S.c += h1->S.c;
    E->h[0].m += h1->m;
    E->h[0].M += h1->M;
    E->h[0].wr = fmax(E->h[0].wr, h1->wr);
}

/* g[v] = the sum of the face gradients gf over variable v's faces. */
static void faces_to_variables(const work *w, const double *gf, double *g)
{
    for (int32_t v = 0; v < w->n; v++) g[v] = 0;
    for (int32_t f = 0; f < w->nf; f++)
        if (w->var[f] >= 0) g[w->var[f]] += gf[f];
}

/* S(rho) (Eq. 8) and, in *mag, the sum of the magnitudes of its terms
 * (the scale of its round-off). */
static double energy(work *w, const double *rho, double *mag)
{
    eval E = eval_start(EVAL_ENERGY, w, rho, 0, NULL, NULL);
    for (int32_t f = 0; f < w->nf; f++) {
        double v = w->clin[f] * rho[f];
        ksum_add(&E.h[0].S, v);
        E.h[0].m += fabs(v);
    }
    eval_run(&E);
    *mag = E.h[0].m;
    return E.h[0].S.s + E.h[0].S.c;
}

/* Gradient per variable into g (Eq. 9 per face, summed over each
 * variable's faces); returns max |g|. With hess != 0 also fills the
 * Hessian values (Eq. 10) and the round-off floor; returns the floor in
 * *floor. */
static double gradient(work *w, const double *rho, double *g, int hess, double *floor)
{
    double *gf = w->gface, *vals = hess ? cm_sparse_values(w->sp) : NULL;
    const int32_t *var = w->var;
    int32_t n = w->n;
    for (int32_t f = 0; f < w->nf; f++) gf[f] = w->clin[f];
    if (hess) {
        memset(vals, 0, (size_t)w->colptr[n] * sizeof *vals);
        for (int32_t v = 0; v < n; v++) w->fl[v] = 0;
        for (int32_t f = 0; f < w->nf; f++)
            if (var[f] >= 0) w->fl[var[f]] += 16.0 * DBL_EPSILON * w->cmag[f];
    }
    eval E = eval_start(EVAL_GRADIENT, w, rho, hess, vals, gf);
    E.h[0].fl = w->fl;
    eval_run(&E);
    faces_to_variables(w, gf, g);
    double gmax = 0;
    for (int32_t v = 0; v < n; v++) gmax = fmax(gmax, fabs(g[v]));
    if (hess) {
        double fm = 0;
        for (int32_t v = 0; v < n; v++) fm = fmax(fm, w->fl[v]);
        *floor = fm;
    }
    return gmax;
}

/* ---- the Hessian pattern of a phase ------------------------------------ */

/* Build the upper-triangle pattern for the variable map w->var (n
 * variables): the diagonal plus one entry per pair of different free
 * variables joined by an edge (several edges between two merged groups
 * share it). Two counting sorts (by row, then stably by column) give
 * sorted, duplicate-free columns in O(ne + n). Creates w->sp. */
static cm_status build_pattern(work *w, cm_error *err)
{
    int32_t n = w->n, ne = w->ne;
    int32_t *cnt = calloc((size_t)n + 2, sizeof *cnt);
    int32_t *byrow = malloc((size_t)(ne ? ne : 1) * sizeof *byrow);
    int32_t *bycol = malloc((size_t)(ne ? ne : 1) * sizeof *bycol);
    cm_status s = CM_OK;
    if (!cnt || !byrow || !bycol) {
        s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (Hessian pattern, %d variables)", (int)n);
        goto done;
    }
    int32_t m = 0; /* edges between two different free variables */
    for (int32_t e = 0; e < ne; e++) {
        int32_t a = w->var[w->ek[e]], b = w->var[w->el[e]];
        w->slot[e] = -1;
        if (a < 0 || b < 0 || a == b) continue;
        cnt[(a < b ? a : b) + 1]++;
        m++;
    }
    for (int32_t v = 0; v < n; v++) cnt[v + 1] += cnt[v];
    for (int32_t e = 0; e < ne; e++) {
        int32_t a = w->var[w->ek[e]], b = w->var[w->el[e]];
        if (a < 0 || b < 0 || a == b) continue;
        byrow[cnt[a < b ? a : b]++] = e;
    }
    memset(cnt, 0, ((size_t)n + 2) * sizeof *cnt);
    for (int32_t i = 0; i < m; i++) {
        int32_t a = w->var[w->ek[byrow[i]]], b = w->var[w->el[byrow[i]]];
        cnt[(a > b ? a : b) + 1]++;
    }
    for (int32_t v = 0; v < n; v++) cnt[v + 1] += cnt[v];
    for (int32_t i = 0; i < m; i++) {
        int32_t e = byrow[i], a = w->var[w->ek[e]], b = w->var[w->el[e]];
        bycol[cnt[a > b ? a : b]++] = e;
    }
    /* cnt[c] is now the end of column c's edges in bycol */
    int32_t nnz = 0, i = 0;
    for (int32_t c = 0; c < n; c++) {
        w->colptr[c] = nnz;
        int32_t last = -1;
        for (; i < cnt[c]; i++) {
            int32_t e = bycol[i], a = w->var[w->ek[e]], b = w->var[w->el[e]];
            int32_t r = a < b ? a : b;
            if (r != last) { w->rowidx[nnz++] = r; last = r; }
            w->slot[e] = nnz - 1;
        }
        w->diag[c] = nnz;
        w->rowidx[nnz++] = c;
    }
    w->colptr[n] = nnz;
    w->slots_unique = m == nnz - n; /* no two edges joining the same two variables */
    if (w->prepared && cm_sparse_same_pattern(w->prepared, n, w->colptr, w->rowidx)) {
        w->sp = w->prepared; /* analysed already (cm_newton_prepare) */
        w->prepared = NULL;
    } else {
        s = cm_sparse_create(CM_SPARSE_SYMMETRIC_UPPER, n, n, w->colptr, w->rowidx, &w->sp, err);
    }
    cm_sparse_free(w->prepared); /* not this phase's pattern: unused */
    w->prepared = NULL;
done:
    free(cnt);
    free(byrow);
    free(bycol);
    return s;
}

/* ---- one phase of Newton's method --------------------------------------- */

/* The next trial step after alpha failed the Armijo test: the minimizer of
 * the quadratic through S(0), S'(0) = slope < 0 and S(alpha) = St, kept in
 * [0.1, 0.5] alpha (Nocedal & Wright, Numerical Optimization, 3.5). Plain
 * halving took 6 energy evaluations for the first step on camelhead (the
 * step from circumradii is cut to 0.03); the quadratic lands there in 2-3.
 * A non-finite St only halves. */
static double backtrack(double alpha, double slope, double S, double St)
{
    double curv = St - S - slope * alpha; /* > 0 when Armijo failed */
    if (!isfinite(St) || !(curv > 0)) return 0.5 * alpha;
    double a = -slope * alpha * alpha / (2.0 * curv);
    return fmin(0.5 * alpha, fmax(0.1 * alpha, a));
}

/* Stale factors. Near the optimum the Hessian hardly changes from one
 * iterate to the next, and a solve with the previous iterate's factor,
 * refined with the current Hessian (cm_sparse_solve_refined) until
 * |H d - b| <= STALE_RESIDUAL |b| (max norms, at most STALE_REFINEMENTS
 * refinements), costs two or three solves and products instead of a
 * factorization. An inexact Newton step with forcing term 1e-2 still gains
 * two digits on top of the quadratic term. It is tried in plain Newton
 * from max |grad| <= STALE_GMAX and in the mixed phase from its residual
 * <= MIXED_STALE_BELOW; a refinement that does not converge falls back to
 * a factorization. Measured from the circumradii (iterations /
 * factorizations, without -> with): camelhead 6/6 -> 7/4, bunny-bottomcut
 * 6/6 -> 6/4, spot-ballcut 5/5 -> 6/3, camelhead x16 (363K) 5/5 -> 5/3;
 * results unchanged (QC to all printed digits, final gradients 1.7e-11 ..
 * 3e-11). */
#define STALE_GMAX 1e-6
#define MIXED_STALE_BELOW 1e-3
#define STALE_RESIDUAL 1e-2
#define STALE_REFINEMENTS 2

/* d = H^-1 b (b = w->gtrial, kept), from a stale factor when
 * worst <= stale_below and it is accurate enough, else from a new
 * factorization. */
static cm_status newton_direction(work *w, double worst, double stale_below, cm_error *err)
{
    cm_status s;
    if (worst <= stale_below && cm_sparse_has_factor(w->sp)) {
        int ok;
        s = cm_sparse_solve_refined(w->sp, w->gtrial, w->d, STALE_RESIDUAL, STALE_REFINEMENTS, w->res,
                                    &ok, err);
        if (s != CM_OK || ok) return s;
    }
    if ((s = cm_sparse_factor(w->sp, 0.0, err)) != CM_OK) return s;
    w->factorizations++;
    return cm_sparse_solve(w->sp, w->gtrial, w->d, err);
}

typedef struct phase_out {
    int iterations;
    double gmax, floor, energy;
} phase_out;

/* Minimize over the variables of w->var starting from w->rho (faces of one
 * variable must hold equal values; fixed faces are not moved). On return
 * w->rho holds the last accepted iterate. frac0, frac1: the progress range. */
static cm_status newton_phase(work *w, int max_iterations, double tol, const cm_progress *progress,
                              double frac0, double frac1, phase_out *out, cm_error *err)
{
    cm_status s;
    int32_t n = w->n;
    memset(out, 0, sizeof *out);
    double mag, S, fl = 0;
    if (w->have_S) { /* computed at this very rho by the mixed phase */
        S = w->S_rho;
        mag = w->mag_rho;
        w->have_S = 0;
    } else {
        S = energy(w, w->rho, &mag);
    }
    out->energy = S;
    if (n == 0) return CM_OK; /* every face is in the fixed variable */
    double gmax = gradient(w, w->rho, w->g, 1, &fl), g0 = gmax, gprev = INFINITY, pmax = 0;
    for (int it = 0;; it++) {
        out->iterations = it;
        out->gmax = gmax;
        out->floor = fl;
        out->energy = S;
        if (gmax <= tol) return CM_OK;
        /* at the floor and the last step gained less than a factor 2: stalled */
        if (gmax <= fl && gmax > 0.5 * gprev) return CM_OK;
        if (it >= max_iterations)
            return cm_fail(err, CM_ERR_NOT_CONVERGED, 0, -1,
                           "Newton: %d iterations, max |grad| %.3g > tolerance %.3g (floor %.3g)",
                           it, gmax, tol, fl);
        /* progress: share of the way from g0 to the tolerance in log scale,
         * never decreasing */
        double goal = fmax(tol, fl), p = 1.0;
        if (g0 > goal) p = fmin(1.0, fmax(0.0, log(g0 / gmax) / log(g0 / goal)));
        pmax = p = fmax(p, pmax);
        if (cm_progress_tick(progress, CM_STAGE_ENERGY, frac0 + (frac1 - frac0) * p))
            return cm_fail(err, CM_ERR_CANCELED, 0, -1, "canceled during Newton iteration %d", it);

        for (int32_t v = 0; v < n; v++) w->gtrial[v] = -w->g[v];
        if ((s = newton_direction(w, gmax, STALE_GMAX, err)) != CM_OK) return s;
        double slope = 0; /* g . d < 0 for a positive definite H */
        for (int32_t v = 0; v < n; v++) slope += w->g[v] * w->d[v];
        if (!(slope < 0)) {
            if (gmax <= fl) return CM_OK;
            return cm_fail(err, CM_ERR_NOT_CONVERGED, 0, it,
                           "Newton: no descent direction at iteration %d (g.d = %.3g, max |grad| %.3g, floor %.3g)",
                           it, slope, gmax, fl);
        }
        double alpha = 1.0, St = S, magt = mag;
        int accepted = 0;
        for (int bt = 0; bt < MAX_BACKTRACKS && !accepted; bt++) {
            for (int32_t f = 0; f < w->nf; f++)
                w->rtrial[f] = w->var[f] >= 0 ? w->rho[f] + alpha * w->d[w->var[f]] : w->rho[f];
            St = energy(w, w->rtrial, &magt);
            if (St <= S + ARMIJO_C1 * alpha * slope) {
                accepted = 1;
            } else if (-alpha * slope <= NOISE_FACTOR * mag) {
                /* S cannot resolve this step: judge it by the gradient */
                if (gradient(w, w->rtrial, w->gtrial, 0, NULL) < gmax) accepted = 1;
            }
            if (!accepted) alpha = backtrack(alpha, slope, S, St);
        }
        if (!accepted) {
            if (gmax <= fl) return CM_OK;
            return cm_fail(err, CM_ERR_NOT_CONVERGED, 0, it,
                           "Newton: line search failed at iteration %d (max |grad| %.3g, floor %.3g)",
                           it, gmax, fl);
        }
        double *tmp = w->rho;
        w->rho = w->rtrial;
        w->rtrial = tmp;
        S = St;
        mag = magt;
        gprev = gmax;
        gmax = gradient(w, w->rho, w->g, 1, &fl);
    }
}

/* ---- the mixed phase: stiff edges carry their angle ------------------- */

/* Across an edge with tiny theta, f(x) is a smoothed step of width theta:
 * away from the step the edge's Hessian weight w = -2 f'(x) ~ 2 theta / x^2
 * says "moving x is cheap" while moving it across the step changes the
 * angle by pi - theta. Newton then proposes to jump across, the line search
 * cuts the step to a length that still crosses, and the iterates flip x
 * from one side of the step to the other for dozens of iterations (seen on
 * camelhead subdivided to 363k faces: 100 of 141 iterations). In the
 * angle phi = f(x) the same relation is smooth: x = g(phi) =
 * log(sin(theta + phi) / sin(phi)). So for every interior edge this phase
 * keeps phi as an unknown of its own (for an edge with large theta it makes
 * no difference: measured, restricting it to theta < 0.1 gave the same
 * iteration counts or one more) and solves the optimality system
 *   G_v(rho, phi) = 0  (Eq. 9 per variable, the edge's angle taken from phi),
 *   R_e = x_e - g(phi_e) = 0,  x_e = rho_k - rho_l,
 * by Newton. Eliminating dphi_e = -(w_e / 2) (R_e + dx_e) with
 * w_e = 2 / |g'(phi_e)| = 2 sin(phi) sin(theta + phi) / sin(theta) leaves
 * the Hessian of Eq. 10 with w_e in place of w(x_e) (same pattern, same
 * symbolic analysis) and the right-hand side -(G + sum_e w_e R_e (e_k - e_l)).
 * Where phi = f(x) this is exactly the Newton step; elsewhere it moves phi
 * smoothly and lets x follow. Step length: phi stays inside (0, pi - theta)
 * (at most 0.995 of the way to a bound), then Armijo backtracking on S
 * itself along drho (phi is auxiliary; S is the convex function being
 * minimized, so the iterates still only go downhill), judged by the
 * gradient when S cannot resolve the step, as in newton_phase. If drho is
 * not a descent direction of S (possible while phi and x disagree), the
 * merit is M = |G|^2 + sum_e (R_e / theta_e)^2 instead (the Newton step is
 * a descent direction of any fixed weighting of the residuals). The phase
 * stops at max(|G|, |R_e| / theta_e) <= MIXED_TOLERANCE, after
 * MIXED_MAX_ITERATIONS, or when no step is accepted; plain Newton
 * (newton_phase) then finishes on S with the stopping test stated at the
 * top of this file (1-2 iterations after a converged mixed phase).
 *
 * Measured (Newton iterations in all, theta from the angle QP, rho from
 * circumradii; before: phase 1 merging at 5e-2 + relaxation + plain Newton):
 *                        before   mixed
 *   camelhead (22.7k)      18       6
 *   bunny-bottomcut        15       6
 *   spot-ballcut            6       5
 *   camelhead x4 (90.8k)  106       5
 * (Residual merit instead of S: spot-ballcut took 78, the step cut to 1e-4
 * for dozens of iterations; starting from phase 1's merged point instead of
 * circumradii: 90.8k stalled.) */
/* An edge angle kept off the bounds of (0, pi - theta), where g is infinite. */
static double phi_inside(double phi, const cm_edge_consts *c)
{
    return fmin(fmax(phi, 1e-3 * c->eps), (1.0 - 1e-3) * c->eps);
}

/* The mixed edge's Hessian weight w_e = 2 / |g'(phi)| and x = g(phi), the
 * inverse of phi = f(x) (also used by relax_merged). */
static double mixed_weight(double phi, const cm_edge_consts *c)
{
    return 2.0 * sin(phi) * sin(c->theta + phi) / c->sin_theta;
}

/* h2 = 2 sin^2(theta / 2), cm_edge_consts' h2 (precomputed: one sine less
 * per edge and evaluation, the same bits). */
static double x_of_phi(double phi, double sin_theta, double h2)
{
    return log1p(sin_theta / tan(phi) - h2);
}

/* G per variable, R per edge, the merit M (returned) and the largest of
 * |G| and |R_e| / theta_e (*worst); with wm != NULL also the mixed weights
 * per edge into wm and the Hessian values with them. */
static double mixed_eval(work *w, const double *rho, const double *phi, double *G, double *R,
                         double *wm, double *worst)
{
    int hess = wm != NULL;
    double *gf = w->gface, *vals = hess ? cm_sparse_values(w->sp) : NULL;
    int32_t n = w->n;
    for (int32_t f = 0; f < w->nf; f++) gf[f] = w->clin[f];
    if (hess) memset(vals, 0, (size_t)w->colptr[n] * sizeof *vals);
    eval E = eval_start(EVAL_MIXED, w, rho, hess, vals, gf);
    E.phi = phi;
    E.R = R;
    E.wm = wm;
    eval_run(&E);
    double M = E.h[0].M, wr = E.h[0].wr;
    faces_to_variables(w, gf, G);
    for (int32_t v = 0; v < n; v++) {
        M += G[v] * G[v];
        wr = fmax(wr, fabs(G[v]));
    }
    *worst = wr;
    return M;
}

static cm_status mixed_phase(work *w, const double *phi_start, int max_iterations, double tol,
                             const cm_progress *progress, double frac0, double frac1,
                             int *iterations, cm_error *err)
{
    int32_t n = w->n, ne = w->ne;
    *iterations = 0;
    if (n == 0 || ne == 0) return CM_OK;
    double *phi = malloc((size_t)ne * sizeof *phi), *pt = malloc((size_t)ne * sizeof *pt);
    double *R = malloc((size_t)ne * sizeof *R), *dphi = malloc((size_t)ne * sizeof *dphi);
    double *Rs = malloc((size_t)ne * sizeof *Rs), *wm = malloc((size_t)ne * sizeof *wm);
    cm_status s = CM_OK;
    if (!phi || !pt || !R || !dphi || !Rs || !wm) {
        s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (Newton mixed phase)");
        goto out;
    }
    for (int32_t e = 0; e < ne; e++) {
        double pk, pl, we;
        if (phi_start) pk = phi_start[e];
        else cm_edge_eval(w->rho[w->ek[e]] - w->rho[w->el[e]], &w->ec[e], &pk, &pl, &we);
        phi[e] = phi_inside(pk, &w->ec[e]); /* start at f(x) or the given angle */
    }
    double worst, M = mixed_eval(w, w->rho, phi, w->g, R, wm, &worst), w0 = worst;
    /* S and the magnitude of its terms at w->rho, carried from the line
     * search's accepted trial when it computed them */
    double S = 0, mag = 0, pmax = 0;
    int have_S = 0;
    for (int it = 0;; it++) {
        *iterations = it;
        if (worst <= tol || it >= max_iterations) break; /* newton_phase finishes */
        double p = w0 > tol ? fmin(1.0, fmax(0.0, log(w0 / worst) / log(w0 / tol))) : 1.0;
        pmax = p = fmax(p, pmax); /* the residual may grow for a step: progress does not */
        if (cm_progress_tick(progress, CM_STAGE_ENERGY, frac0 + (frac1 - frac0) * p)) {
            s = cm_fail(err, CM_ERR_CANCELED, 0, -1, "canceled during Newton iteration %d", it);
            goto out;
        }
        /* right-hand side -(G + sum_e w_e R_e (e_k - e_l)) */
        for (int32_t v = 0; v < n; v++) w->gtrial[v] = -w->g[v];
        for (int32_t e = 0; e < ne; e++) {
            int32_t a = w->var[w->ek[e]], b = w->var[w->el[e]];
            if (a == b) continue;
            if (a >= 0) w->gtrial[a] -= wm[e] * R[e];
            if (b >= 0) w->gtrial[b] += wm[e] * R[e];
        }
        /* iteration 0 after the sine start: its factor is of this very
         * matrix (sine_start), the refined solve is exact at once */
        if ((s = newton_direction(w, worst, it == 0 && phi_start ? INFINITY : MIXED_STALE_BELOW, err)) != CM_OK) goto out;
        /* dphi_e and the longest step that keeps every phi inside its interval */
        double amax = 1.0;
        for (int32_t e = 0; e < ne; e++) {
            const cm_edge_consts *c = &w->ec[e];
            int32_t a = w->var[w->ek[e]], b = w->var[w->el[e]];
            double dx = (a >= 0 ? w->d[a] : 0.0) - (b >= 0 ? w->d[b] : 0.0);
            double dp = -0.5 * wm[e] * (R[e] + dx);
            dphi[e] = dp;
            if (dp < 0) amax = fmin(amax, 0.995 * phi[e] / -dp);
            else if (dp > 0) amax = fmin(amax, 0.995 * (c->eps - phi[e]) / dp);
        }
        /* energy merit: slope of S along d from the true gradient (w->fl is
         * scratch here); the residual merit M if d does not descend on S */
        double slope = 0;
        gradient(w, w->rho, w->fl, 0, NULL);
        for (int32_t v = 0; v < n; v++) slope += w->fl[v] * w->d[v];
        if (!have_S) S = energy(w, w->rho, &mag);
        int use_S = slope < 0;
        double alpha = amax, St = 0, magt = 0, wt;
        int accepted = 0;
        for (int bt = 0; bt < MAX_BACKTRACKS && !accepted; bt++) {
            for (int32_t f = 0; f < w->nf; f++)
                w->rtrial[f] = w->var[f] >= 0 ? w->rho[f] + alpha * w->d[w->var[f]] : w->rho[f];
            for (int32_t e = 0; e < ne; e++) pt[e] = phi[e] + alpha * dphi[e];
            if (use_S) {
                St = energy(w, w->rtrial, &magt);
                if (St <= S + ARMIJO_C1 * alpha * slope) accepted = 1;
                else if (-alpha * slope <= NOISE_FACTOR * mag) accepted = 1;
                else alpha = backtrack(alpha, slope, S, St);
            } else if (mixed_eval(w, w->rtrial, pt, w->fl, Rs, NULL, &wt) <= (1.0 - 2e-4 * alpha) * M) {
                accepted = 1;
            } else {
                alpha *= 0.5;
            }
        }
        if (!accepted) break; /* leave the rest to newton_phase */
        double *tmp = w->rho;
        w->rho = w->rtrial;
        w->rtrial = tmp;
        memcpy(phi, pt, (size_t)ne * sizeof *phi);
        have_S = use_S;
        S = St;
        mag = magt;
        M = mixed_eval(w, w->rho, phi, w->g, R, wm, &worst);
    }
    /* S and mag belong to w->rho when the last accepted step computed them */
    w->have_S = s == CM_OK && have_S;
    w->S_rho = S;
    w->mag_rho = mag;
out:
    free(phi); free(pt); free(R); free(dphi); free(Rs); free(wm);
    return s;
}

/* ---- phase 1: merging across tiny theta -------------------------------- */

static int32_t uf_find(int32_t *parent, int32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]]; /* path halving */
        x = parent[x];
    }
    return x;
}

/* Set w->var to the merged variables (the group of face 0 fixed) and
 * average w->rho within each group (the fixed group takes face 0's value).
 * Uses w->var as the union-find forest and w->gface, w->fl, w->rowidx as
 * scratch (build_pattern fills rowidx afterwards). Returns the number of
 * faces in groups of two or more. */
static int64_t merge_groups(work *w, double merge_theta)
{
    int32_t nf = w->nf, *parent = w->var;
    for (int32_t f = 0; f < nf; f++) parent[f] = f;
    for (int32_t e = 0; e < w->ne; e++) {
        if (!(w->ec[e].theta < merge_theta)) continue;
        int32_t a = uf_find(parent, w->ek[e]), b = uf_find(parent, w->el[e]);
        if (a != b) parent[a < b ? b : a] = a < b ? a : b; /* root = smallest face */
    }
    for (int32_t f = 0; f < nf; f++) parent[f] = uf_find(parent, f);
    /* now parent[f] is the smallest face of f's group; face 0's group has
     * root 0. Sizes and sums per root in w->gface, w->fl (face-indexed). */
    double *sum = w->gface, *size = w->fl;
    for (int32_t f = 0; f < nf; f++) { sum[f] = 0; size[f] = 0; }
    for (int32_t f = 0; f < nf; f++) { sum[parent[f]] += w->rho[f]; size[parent[f]] += 1; }
    int64_t merged = 0;
    for (int32_t f = 0; f < nf; f++) {
        int32_t r = parent[f];
        if (size[r] > 1) merged++;
        w->rho[f] = r == 0 ? w->rho[0] : sum[r] / size[r];
    }
    /* number the roots other than 0 (root == f exactly for roots) */
    int32_t n = 0;
    int32_t *id = (int32_t *)w->rowidx; /* nf + ne >= nf entries of scratch */
    for (int32_t f = 0; f < nf; f++) id[f] = parent[f] == f && f != 0 ? n++ : -1;
    for (int32_t f = 0; f < nf; f++) w->var[f] = id[parent[f]];
    w->n = n;
    return merged;
}

/* Nonlinear Gauss-Seidel on the merged edges, run between the phases.
 * Phase 1 leaves x = 0 across each merged edge, so f(x) = (pi - theta)/2
 * there, while the full problem wants some other angle phi: with theta
 * tiny the edge is stiff (w ~ 2 / theta) and Newton from x = 0 converges
 * only linearly for several iterations (f is like atan(theta / x)). For
 * each merged edge (faces k, l) we solve the stiff part exactly, holding
 * the other edges' angles: the angle phi_k that equalizes the two face
 * gradients, g_k = A_k - 2 phi_k = g_l = A_l - 2 (pi - theta - phi_k), is
 * phi_k = (A_k - A_l + 2 (pi - theta)) / 4, and f(x) = phi inverts to
 *   x = log(sin(theta + phi) / sin(phi)) = log1p(sin th cot phi - 2 sin^2(th/2)).
 * rho_k and rho_l move by +-dx/2 (only the free one if the other is fixed),
 * so g_k + g_l changes only through the neighbouring soft edges. */
static double face_gradient(const cm_tri *t, const double *theta, const double *rho,
                            const work *w, int32_t k)
{
    double g = w->clin[k];
    for (int32_t h = 3 * k; h < 3 * k + 3; h++) {
        int32_t tw = t->twin[h];
        if (tw >= 0) g -= 2.0 * cm_edge_phi(rho[k] - rho[tw / 3], theta[h]);
    }
    return g;
}

static void relax_merged(work *w, const cm_tri *t, const double *theta, const int32_t *mh,
                         int32_t nm, int sweeps)
{
    double *rho = w->rho;
    for (int sw = 0; sw < sweeps; sw++) {
        for (int32_t i = 0; i < nm; i++) {
            int32_t h = mh[i], k = h / 3, l = t->twin[h] / 3;
            if (k == l) continue;
            double th = theta[h], eps = pi_minus(th), x = rho[k] - rho[l];
            double pk = cm_edge_phi(x, th), pl = cm_edge_phi(-x, th);
            double ak = face_gradient(t, theta, rho, w, k) + 2.0 * pk;
            double al = face_gradient(t, theta, rho, w, l) + 2.0 * pl;
            double phi = 0.25 * (ak - al + 2.0 * eps);
            /* keep phi inside (0, pi - theta), where f is invertible */
            phi = fmin(fmax(phi, 1e-3 * eps), (1.0 - 1e-3) * eps);
            double hh = sin(0.5 * th), xn = x_of_phi(phi, sin(th), 2.0 * hh * hh), dx = xn - x;
            if (w->var[k] < 0) rho[l] -= dx;
            else if (w->var[l] < 0) rho[k] += dx;
            else { rho[k] += 0.5 * dx; rho[l] -= 0.5 * dx; }
        }
    }
}

/* The sine-law start: with angles phi_h given per halfedge (phi_h +
 * phi_twin = pi - theta), an exact circle pattern with those angles has
 * x_e = rho_k - rho_l = g(phi_h) = log(sin phi_twin / sin phi_h) on every
 * interior edge (x = g(phi) is the inverse of Eq. 6, and sin(theta + phi_h)
 * = sin phi_twin). The alpha-hat of the angle QP satisfy the face and
 * vertex sums but not the sine conditions around vertices, so no rho fits
 * all edges; the least-squares rho, min sum_e (rho_k - rho_l - x_e)^2 with
 * face 0 held, is one Laplacian solve on the Hessian's own pattern. With
 * the mixed phase started at phi = alpha-hat (where every face sum of Eq. 9
 * already holds) only the sine inconsistency is left to remove. The fit is
 * weighted by the mixed weights w_e(phi) (Newton's own metric), so its
 * matrix is the mixed phase's first Hessian and that iteration reuses this
 * factor (measured: camelhead 7 iterations / 4 factorizations from the
 * circumradii -> 4 / 2, bunny-bottomcut 6 / 4 -> 4 / 2, spot-ballcut
 * 6 / 3 -> 4 / 2). Fills phi_e[ne] (face k's angle per interior edge,
 * kept inside its interval) and w->rho. */
static cm_status sine_start(work *w, const cm_tri *t, const double *ang, double *phi_e, cm_error *err)
{
    int32_t e = 0, n = w->n;
    double *vals = cm_sparse_values(w->sp), *b = w->gtrial, rho0 = w->rho[0];
    memset(vals, 0, (size_t)w->colptr[n] * sizeof *vals);
    for (int32_t v = 0; v < n; v++) b[v] = 0.0;
    for (int32_t h = 0; h < 3 * t->nf; h++) {
        int32_t g = t->twin[h];
        if (g <= h) continue;
        int32_t a = w->var[w->ek[e]], c = w->var[w->el[e]];
        const cm_edge_consts *ce = &w->ec[e];
        double ph = phi_e[e] = phi_inside(ang[h], ce);
        double x = x_of_phi(ph, ce->sin_theta, ce->h2), we = mixed_weight(ph, ce);
        hessian_add(w, vals, NULL, e, a, c, we);
        if (a != c) { /* else both fixed */
            if (a >= 0) b[a] += we * (x + (c < 0 ? rho0 : 0.0));
            if (c >= 0) b[c] += we * (-x + (a < 0 ? rho0 : 0.0));
        }
        e++;
    }
    cm_status s = cm_sparse_factor(w->sp, 0.0, err);
    if (s != CM_OK) return s;
    w->factorizations++;
    if ((s = cm_sparse_solve(w->sp, b, w->d, err)) != CM_OK) return s;
    for (int32_t f = 0; f < w->nf; f++)
        if (w->var[f] >= 0) w->rho[f] = w->d[w->var[f]];
    return CM_OK;
}

static void identity_vars(work *w)
{
    for (int32_t f = 0; f < w->nf; f++) w->var[f] = f - 1; /* face 0 -> -1 */
    w->n = w->nf - 1;
}

/* ---- the entry point --------------------------------------------------- */

static cm_status newton_solve(const cm_tri *t, const double *theta, double *rho,
                              const cm_newton_params *params, cm_sparse **prepared,
                              const cm_progress *progress, cm_newton_report *rep, cm_error *err)
{
    cm_newton_params p;
    memset(&p, 0, sizeof p);
    if (params) p = *params;
    if (rep) memset(rep, 0, sizeof *rep);
    if (p.max_iterations < 0 || !(p.tolerance >= 0) || isnan(p.merge_theta))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "Newton: max_iterations %d, tolerance %g, merge_theta %g (need >= 0, >= 0, a number)",
                       p.max_iterations, p.tolerance, p.merge_theta);
    int maxit = p.max_iterations ? p.max_iterations : DEFAULT_MAX_ITERATIONS;
    double tol = p.tolerance > 0 ? p.tolerance : DEFAULT_TOLERANCE;
    double merge_theta = p.merge_theta > 0 ? p.merge_theta : -1.0; /* phase 1 only on request */
    if (t->nf <= 0) return cm_fail(err, CM_ERR_EMPTY, 0, -1, "Newton: no faces");

    /* Contract checks: theta in (0, pi) on every halfedge, rho finite. */
    int64_t bad = 0, first = -1;
    for (int32_t h = 0; h < 3 * t->nf; h++)
        if (!(theta[h] > 0 && theta[h] < M_PI)) { if (!bad++) first = h; }
    if (bad)
        return cm_fail(err, CM_ERR_INTERNAL, 0, first,
                       "Newton: %lld halfedges have theta outside (0, pi), first %lld (theta %g)",
                       (long long)bad, (long long)first, theta[first]);
    for (int32_t f = 0; f < t->nf; f++)
        if (!isfinite(rho[f])) { if (!bad++) first = f; }
    if (bad)
        return cm_fail(err, CM_ERR_INTERNAL, 0, first,
                       "Newton: %lld faces have a non-finite starting rho, first %lld",
                       (long long)bad, (long long)first);

    work w;
    cm_status s = work_alloc(&w, t, theta, err);
    if (s != CM_OK) return s;
    memcpy(w.rho, rho, (size_t)t->nf * sizeof *rho);
    phase_out o1 = {0, 0, 0, 0}, o2 = {0, 0, 0, 0};
    int64_t merged = 0;
    int has_tiny = 0;
    for (int32_t e = 0; e < w.ne && merge_theta > 0; e++)
        if (w.ec[e].theta < merge_theta) { has_tiny = 1; break; }
    if (has_tiny) {
        /* A start already within phase 1's tolerance gains nothing from
         * merging (which moves it to x = 0 across the merged edges). */
        identity_vars(&w);
        if (gradient(&w, w.rho, w.g, 0, NULL) <= PHASE1_TOLERANCE) has_tiny = 0;
    }

    double split = 0.0; /* progress share of phase 1 */
    int32_t *mh = NULL, nm = 0; /* merged edges, by halfedge */
    if (has_tiny) {
        mh = malloc((size_t)w.ne * sizeof *mh);
        if (!mh) {
            s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (Newton phase 1)");
            goto done;
        }
        for (int32_t h = 0; h < 3 * t->nf; h++)
            if (t->twin[h] > h && theta[h] < merge_theta) mh[nm++] = h;
        merged = merge_groups(&w, merge_theta);
        split = 0.3;
        s = build_pattern(&w, err);
        if (s != CM_OK) goto done;
        /* The restricted problem only provides a starting point: not
         * converging it to the full tolerance is no failure. */
        cm_error e1;
        s = newton_phase(&w, maxit, PHASE1_TOLERANCE > tol ? PHASE1_TOLERANCE : tol, progress,
                         0.0, split, &o1, &e1);
        if (s == CM_ERR_NOT_CONVERGED) s = CM_OK;
        if (s != CM_OK) {
            if (err) *err = e1;
            goto done;
        }
        cm_sparse_free(w.sp);
        w.sp = NULL;
    }
    identity_vars(&w);
    if (nm) relax_merged(&w, t, theta, mh, nm, RELAX_SWEEPS);
    w.prepared = *prepared; /* build_pattern adopts or frees it */
    *prepared = NULL;
    s = build_pattern(&w, err);
    if (s != CM_OK) goto done;
    int mixed_it = 0;
    double *phi_start = NULL;
    /* A start already near the optimum (a planar Delaunay mesh's circumradii
     * are the solution) gains nothing from the sine-law fit, which costs a
     * factorization: it is used when max |grad| at the given rho is above
     * SINE_START_ABOVE. */
    if (p.start_angles && !nm && gradient(&w, w.rho, w.g, 0, NULL) > SINE_START_ABOVE) {
        if (!(phi_start = malloc((size_t)(w.ne ? w.ne : 1) * sizeof *phi_start))) {
            s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (Newton start)");
            goto done;
        }
        if ((s = sine_start(&w, t, p.start_angles, phi_start, err)) != CM_OK) {
            free(phi_start);
            goto done;
        }
    }
    /* max_iterations bounds the mixed and the plain phase together */
    s = mixed_phase(&w, phi_start, maxit < MIXED_MAX_ITERATIONS ? maxit : MIXED_MAX_ITERATIONS,
                    MIXED_TOLERANCE, progress, split, split + 0.5 * (1.0 - split), &mixed_it, err);
    free(phi_start);
    if (s != CM_OK) goto done;
    split += 0.5 * (1.0 - split);
    s = newton_phase(&w, maxit - mixed_it, tol, progress, split, 1.0, &o2, err);
    o2.iterations += mixed_it;
    if (s == CM_OK || s == CM_ERR_NOT_CONVERGED)
        memcpy(rho, w.rho, (size_t)t->nf * sizeof *rho); /* the last iterate either way */

done:
    if (rep) {
        rep->iterations = o2.iterations;
        rep->phase1_iterations = o1.iterations;
        rep->merged_faces = merged;
        rep->gradient_norm = o2.gmax;
        rep->floor = o2.floor;
        rep->energy = o2.energy;
        rep->factorizations = w.factorizations;
        rep->hessian = NULL;
        if (s == CM_OK && p.keep_hessian && w.sp && cm_sparse_has_factor(w.sp)) {
            rep->hessian = w.sp; /* identity_vars: variable f - 1, see newton.h */
            w.sp = NULL;
        }
    }
    free(mh);
    work_free(&w);
    return s;
}

cm_status cm_newton_solve(const cm_tri *t, const double *theta, double *rho,
                          const cm_newton_params *params, const cm_progress *progress,
                          cm_newton_report *rep, cm_error *err)
{
    cm_sparse *prepared = params ? params->prepared : NULL; /* ours from here on */
    cm_status s = newton_solve(t, theta, rho, params, &prepared, progress, rep, err);
    cm_sparse_free(prepared); /* unless it was used */
    return s;
}

cm_status cm_newton_prepare(const cm_tri *t, cm_sparse **out, cm_error *err)
{
    *out = NULL;
    work w;
    memset(&w, 0, sizeof w);
    int32_t nf = t->nf, ne = 0;
    for (int32_t h = 0; h < 3 * nf; h++)
        if (t->twin[h] > h) ne++;
    if (nf < 2) return CM_OK;
    w.nf = nf;
    w.ne = ne;
    size_t F = (size_t)nf, E = (size_t)(ne ? ne : 1);
    w.ek = malloc(E * sizeof *w.ek);
    w.el = malloc(E * sizeof *w.el);
    w.slot = malloc(E * sizeof *w.slot);
    w.var = malloc(F * sizeof *w.var);
    w.colptr = malloc((F + 1) * sizeof *w.colptr);
    w.rowidx = malloc((F + E) * sizeof *w.rowidx);
    w.diag = malloc(F * sizeof *w.diag);
    cm_status s = CM_OK;
    if (!w.ek || !w.el || !w.slot || !w.var || !w.colptr || !w.rowidx || !w.diag) {
        s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (Hessian pattern, %d faces)", (int)nf);
        goto done;
    }
    int32_t e = 0; /* the edges in work_alloc's order */
    for (int32_t h = 0; h < 3 * nf; h++)
        if (t->twin[h] > h) { w.ek[e] = h / 3; w.el[e] = t->twin[h] / 3; e++; }
    identity_vars(&w);
    if ((s = build_pattern(&w, err)) != CM_OK) goto done;
    if ((s = cm_sparse_analyze(w.sp, err)) != CM_OK) goto done;
    *out = w.sp;
    w.sp = NULL;
done:
    work_free(&w);
    return s;
}
