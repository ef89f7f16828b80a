/* layout_lsq.c - stage 3, second half: a global least-squares layout, used
 * when the traversal of layout.c does not reproduce every edge length to
 * CM_LAYOUT_LSQ_THRESHOLD (1e-9 relative).
 *
 * Why it is needed: the traversal places each vertex once, from the first
 * face that reaches it. Newton stops at a gradient of ~1e-11 .. 5e-10 (its
 * round-off floor), so the corner angles around a vertex sum to 2 pi only
 * to that accuracy, and the mismatch accumulates along the traversal tree:
 * on curved meshes of 20k-1M faces the edges that close a cycle of the
 * tree were measured 1e-9 .. 2e-7 off. The local data are consistent to
 * the floor; only the accumulation is wrong, and it is mostly a drift of
 * the faces' rotations. Two linear least-squares fits spread it:
 *
 * 1. Rotations. Each face f has its target triangle in a local frame (its
 *    own lengths 2 r_f sin phi_h and angles phi_h) and a rotation psi_f
 *    (the direction of its first halfedge); the traversal gives psi_f to
 *    ~1e-8. Across an interior edge the two faces see the edge in
 *    opposite directions: psi_l + a_g = psi_k + a_h + pi (a_h the local
 *    direction of halfedge h; the 2 pi ambiguity is resolved by the
 *    traversal's psi). The corrections dpsi minimize the sum of squared
 *    violations with face 0 held: a graph Laplacian of the dual graph.
 *    Given Newton's final Hessian (a weighted Laplacian of the same graph
 *    with its factor), the violations are weighted by its weights and the
 *    fit is solved on that factor (rotations_by_hessian).
 * 2a. Rigid faces (with the Hessian only): one translation per face,
 *    fitted on the same factor (translations_by_hessian); kept when the
 *    result is within 1e-9, which makes step 2 unnecessary.
 * 2. Positions. With the rotations fixed every halfedge has a target
 *    vector t_h = l_h exp(i (psi_f + a_h)); the corrections du minimize
 *    sum_h |u_head - u_tail - t_h|^2 / l_h^2 (relative errors count) with
 *    one vertex held: a weighted graph Laplacian of the vertex graph,
 *    solved for the x and the y part with one factorization.
 * Both are solved for the correction to the traversal (small numbers, so
 * the right-hand sides carry the information at full relative precision).
 * Exact data give zero right-hand sides and come back unchanged.
 *
 * Cost (measured): a joint fit of positions and per-face similarities
 * (one 2 nv x 2 nv system) took 6.5 s on 363k faces, as long as Newton;
 * these two scalar Laplacians (nf - 1 and nv - 1 unknowns) are several
 * times cheaper, and on Newton's factor steps 1 and 2a cost a few solves
 * (363K: layout 1.1 -> 0.48 s).
 */
#include "layout.h"
#include "energy.h"
#include "circlemap_error.h"
#include "sparse.h"
#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Solve L x = b for the weighted graph Laplacian of n nodes and m edges
 * (ea[k], eb[k], weight w[k] > 0) with node `held` removed (its x is 0),
 * and the nodes with active[v] == 0 too (NULL: all active; inactive nodes
 * must have no edges),
 * for nrhs right-hand sides b[r * n + v] (the held node's entries are
 * ignored); x has the same layout (may alias b). Duplicate edges add up. */
static cm_status laplacian_solve(int32_t n, int64_t m, const int32_t *ea, const int32_t *eb,
                                 const double *w, int32_t held, const uint8_t *active, int nrhs,
                                 const double *b, double *x, cm_error *err)
{
    cm_status st = CM_OK;
    int32_t *idx = malloc((size_t)n * sizeof *idx), *colptr = NULL, *rowidx = NULL, *fill = NULL;
    double *rhs = NULL, *sol = NULL;
    cm_sparse *sp = NULL;
    if (!idx) goto nomem;
    int32_t N = 0;
    for (int32_t v = 0; v < n; v++) idx[v] = v == held || (active && !active[v]) ? -1 : N++;
    if (N == 0) {
        for (int64_t i = 0; i < (int64_t)nrhs * n; i++) x[i] = 0.0;
        goto done;
    }
    /* upper pattern: column max(i, j) gets row min(i, j), plus the diagonal */
    colptr = calloc((size_t)N + 1, sizeof *colptr);
    fill = malloc(((size_t)N + 1) * sizeof *fill);
    if (!colptr || !fill) goto nomem;
    for (int32_t c = 0; c < N; c++) colptr[c + 1] = 1;
    for (int64_t k = 0; k < m; k++) {
        int32_t i = idx[ea[k]], j = idx[eb[k]];
        if (i >= 0 && j >= 0 && i != j) colptr[(i > j ? i : j) + 1]++;
    }
    for (int32_t c = 0; c < N; c++) colptr[c + 1] += colptr[c];
    rowidx = malloc(((size_t)colptr[N] + 1) * sizeof *rowidx);
    if (!rowidx) goto nomem;
    memcpy(fill, colptr, (size_t)N * sizeof *fill);
    for (int64_t k = 0; k < m; k++) {
        int32_t i = idx[ea[k]], j = idx[eb[k]];
        if (i >= 0 && j >= 0 && i != j) rowidx[fill[i > j ? i : j]++] = i < j ? i : j;
    }
    for (int32_t c = 0; c < N; c++) rowidx[fill[c]++] = c;
    /* sort each column (short: a node's degree) and drop duplicates */
    int32_t out = 0;
    for (int32_t c = 0; c < N; c++) {
        int32_t lo = colptr[c], hi = colptr[c + 1], start = out;
        for (int32_t a = lo + 1; a < hi; a++) {
            int32_t r = rowidx[a], q = a - 1;
            while (q >= lo && rowidx[q] > r) { rowidx[q + 1] = rowidx[q]; q--; }
            rowidx[q + 1] = r;
        }
        for (int32_t a = lo; a < hi; a++)
            if (out == start || rowidx[out - 1] != rowidx[a]) rowidx[out++] = rowidx[a];
        colptr[c] = start;
    }
    colptr[N] = out;
    if ((st = cm_sparse_create(CM_SPARSE_SYMMETRIC_UPPER, N, N, colptr, rowidx, &sp, err)) != CM_OK)
        goto done;
    double *val = cm_sparse_values(sp);
    memset(val, 0, (size_t)out * sizeof *val);
    for (int64_t k = 0; k < m; k++) {
        int32_t i = idx[ea[k]], j = idx[eb[k]];
        if (i >= 0) val[colptr[i + 1] - 1] += w[k]; /* diagonal: last in its column */
        if (j >= 0) val[colptr[j + 1] - 1] += w[k];
        if (i < 0 || j < 0 || i == j) continue;
        int32_t c = i > j ? i : j, r = i < j ? i : j, lo = colptr[c], hi = colptr[c + 1] - 1;
        while (lo <= hi) { /* binary search for row r */
            int32_t mid = lo + (hi - lo) / 2;
            if (rowidx[mid] < r) lo = mid + 1;
            else hi = mid - 1;
        }
        val[lo] -= w[k];
    }
    if ((st = cm_sparse_factor(sp, 0.0, err)) != CM_OK) goto done;
    rhs = malloc((size_t)N * sizeof *rhs);
    sol = malloc((size_t)N * sizeof *sol);
    if (!rhs || !sol) goto nomem;
    for (int r = 0; r < nrhs; r++) {
        for (int32_t v = 0; v < n; v++)
            if (idx[v] >= 0) rhs[idx[v]] = b[(size_t)r * n + v];
        if ((st = cm_sparse_solve(sp, rhs, sol, err)) != CM_OK) goto done;
        for (int32_t v = 0; v < n; v++) x[(size_t)r * n + v] = idx[v] >= 0 ? sol[idx[v]] : 0.0;
    }
    goto done;
nomem:
    st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (least-squares layout, %d unknowns)", (int)n);
done:
    cm_sparse_free(sp);
    free(idx); free(colptr); free(rowidx); free(fill); free(rhs); free(sol);
    return st;
}

/* Face f's triangle in its local frame: v0 at 0, v1 at l_h0, v2 at
 * l_h2 e^{i phi_h1} (the angle at v0 is opposite h1 = v1 -> v2). */
static void local_frame(const double *phi, const double *len, int32_t f, double complex P[3])
{
    const double *ph = phi + 3 * f, *ln = len + 3 * f;
    P[0] = 0.0;
    P[1] = ln[0];
    P[2] = ln[2] * cexp(I * ph[1]);
}

/* Step 1 with Newton's final Hessian (see the file comment): the
 * rotation fit weighted by the Hessian weights w_e instead of 1, so that
 * its matrix is that Hessian and Newton's last factor (stale by one
 * iterate) with iterative refinement solves it without a factorization of
 * its own. Fills dpsi[nf] (dpsi[0] = 0) and sets *ok; *ok = 0 (refinement
 * did not reach FIT_RTOL) leaves the unit-weight fit to the caller. */
#define FIT_RTOL 1e-8
#define FIT_REFINEMENTS 4
#define TRANSLATIONS_ENOUGH CM_LAYOUT_LSQ_THRESHOLD /* no vertex fit needed */
#define TRANSLATIONS_TRY 5e-7 /* traversal residual below which they are tried */
static cm_status rotations_by_hessian(const cm_tri *t, const double *theta, const double *rho,
                                      const double *a, const double *psi, cm_sparse *hessian,
                                      double *dpsi, int *ok, cm_error *err)
{
    int32_t nf = t->nf;
    double *b = calloc((size_t)nf, sizeof *b), *res = malloc((size_t)nf * sizeof *res);
    cm_status st = CM_OK;
    *ok = 0;
    if (!b || !res) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (least-squares layout, %d faces)", (int)nf);
        goto done;
    }
    for (int32_t h = 0; h < 3 * nf; h++) {
        int32_t g = t->twin[h];
        if (g <= h) continue;
        int32_t k = h / 3, l = g / 3;
        double c = a[h] - a[g] + M_PI, r = psi[l] - psi[k] - c;
        r -= 2.0 * M_PI * nearbyint(r / (2.0 * M_PI));
        double w = cm_edge_weight(rho[k] - rho[l], theta[h]);
        b[k] += w * r;
        b[l] -= w * r;
    }
    /* row f - 1 is face f; face 0 held */
    st = cm_sparse_solve_refined(hessian, b + 1, dpsi + 1, FIT_RTOL, FIT_REFINEMENTS, res, ok, err);
    dpsi[0] = 0.0;
done:
    free(b);
    free(res);
    return st;
}

/* Step 2 with Newton's final Hessian: instead of vertex positions, one
 * translation T_f per face, each face placed rigidly (its local triangle
 * P_f turned by the fitted psi_f, Q_f = e^{i psi_f} P_f), fitted so that
 * the two faces of every interior edge agree on both its endpoints,
 *   min sum_e w_e (|d_u|^2 + |d_v|^2),  d_x = (T_k + Q_k(x)) - (T_l + Q_l(x)),
 * weighted by the Hessian weights w_e again, with face 0 held: the normal
 * equations are that Hessian (A dT = b for the real and the imaginary
 * part), solved on Newton's factor like the rotations. Each vertex is then
 * the mean of its faces' placements. No factorization of the vertex
 * Laplacian (at 1.45M faces its analysis and factorization took ~4 s);
 * the caller keeps the result only if its residual is small enough, else
 * it fits the vertex positions. Measured, traversal -> translations ->
 * (vertex fit): camelhead 1.2e-9 -> 1.6e-11 (9.8e-12), bunny-bottomcut
 * 6.5e-8 -> 3.8e-11 (4.8e-11), 90.8K 6.3e-9 -> 3.8e-11 (2.3e-11), 363K
 * 2.2e-8 -> 2.4e-10 (5.6e-11), 1.45M 1.7e-7 -> 8.6e-10 (1.2e-10): about
 * 1/100 to 1/200 of the traversal's, so they are tried below a traversal
 * residual of 5e-7 and kept when within CM_LAYOUT_LSQ_THRESHOLD, the
 * layout's own requirement (until 2026-12-14: tried below 5e-8, kept below
 * 5e-10, so the 1.45M mesh paid the vertex fit's analysis and
 * factorization, about 3 s, for 1.2e-10 instead of 7.5e-10; its round-off
 * floor is 8.6e-10). out: uv of every vertex in a face. */
static cm_status translations_by_hessian(const cm_tri *t, const double *theta, const double *rho,
                                         const double complex *Q, const double *uv_in,
                                         cm_sparse *hessian, double *uv_out, int *ok, cm_error *err)
{
    int32_t nf = t->nf, nv = t->nv;
    double complex *T = malloc((size_t)nf * sizeof *T);
    double *b = calloc(2 * (size_t)nf, sizeof *b), *x = malloc(2 * (size_t)nf * sizeof *x);
    double *res = malloc((size_t)nf * sizeof *res);
    int32_t *cnt = calloc((size_t)nv + 1, sizeof *cnt);
    cm_status st = CM_OK;
    *ok = 0;
    if (!T || !b || !x || !res || !cnt) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (least-squares layout, %d faces)", (int)nf);
        goto done;
    }
    for (int32_t f = 0; f < nf; f++) {
        double complex s = 0;
        for (int i = 0; i < 3; i++) {
            int32_t v = t->tri[3 * f + i];
            s += (uv_in[2 * v] + I * uv_in[2 * v + 1]) - Q[3 * f + i];
        }
        T[f] = s / 3.0;
    }
    double *bx = b, *by = b + nf;
    for (int32_t h = 0; h < 3 * nf; h++) {
        int32_t g = t->twin[h];
        if (g <= h) continue;
        int32_t k = h / 3, l = g / 3;
        /* h runs u -> v in face k (corners h%3, next); g runs v -> u in l */
        int32_t hu = h, hv = 3 * k + (h % 3 + 1) % 3, gv = g, gu = 3 * l + (g % 3 + 1) % 3;
        double complex d = (T[k] + Q[hu]) - (T[l] + Q[gu]) + (T[k] + Q[hv]) - (T[l] + Q[gv]);
        double w = 0.5 * cm_edge_weight(rho[k] - rho[l], theta[h]);
        bx[k] -= w * creal(d); by[k] -= w * cimag(d);
        bx[l] += w * creal(d); by[l] += w * cimag(d);
    }
    int okx = 0, oky = 0;
    if ((st = cm_sparse_solve_refined(hessian, bx + 1, x + 1, FIT_RTOL, FIT_REFINEMENTS, res, &okx, err)) != CM_OK)
        goto done;
    if ((st = cm_sparse_solve_refined(hessian, by + 1, x + nf + 1, FIT_RTOL, FIT_REFINEMENTS, res, &oky, err)) != CM_OK)
        goto done;
    if (!okx || !oky) goto done;
    x[0] = x[nf] = 0.0;
    for (int32_t f = 0; f < nf; f++) T[f] += x[f] + I * x[nf + f];
    for (int32_t h = 0; h < 3 * nf; h++) {
        int32_t v = t->tri[h];
        if (cnt[v]++ == 0) uv_out[2 * v] = uv_out[2 * v + 1] = 0.0;
        double complex p = T[h / 3] + Q[h];
        uv_out[2 * v] += creal(p);
        uv_out[2 * v + 1] += cimag(p);
    }
    for (int32_t v = 0; v < nv; v++)
        if (cnt[v]) { uv_out[2 * v] /= cnt[v]; uv_out[2 * v + 1] /= cnt[v]; }
    *ok = 1;
done:
    free(T); free(b); free(x); free(res); free(cnt);
    return st;
}

cm_status cm_layout_least_squares(const cm_tri *t, const double *phi, const double *len,
                                  cm_sparse **hessian, const double *theta, const double *rho,
                                  double *uv, int *reused_hessian, int *rigid_faces, cm_error *err)
{
    int32_t nv = t->nv, nf = t->nf;
    if (reused_hessian) *reused_hessian = 0;
    if (rigid_faces) *rigid_faces = 0;
    if (nf == 0) return CM_OK;
    size_t H = 3 * (size_t)nf;
    cm_status st = CM_OK;
    double *a = malloc(H * sizeof *a);              /* local direction per halfedge */
    double *psi = malloc((size_t)nf * sizeof *psi); /* rotation per face */
    /* calloc, not malloc: GCC's -Wmaybe-uninitialized cannot see that
     * laplacian_solve reads only the m entries written */
    int32_t *ea = calloc(H, sizeof *ea), *eb = calloc(H, sizeof *eb);
    double *w = calloc(H, sizeof *w);
    double *b = calloc(2 * (H > (size_t)nv ? H : (size_t)nv), sizeof *b);
    uint8_t *used = calloc((size_t)nv + 1, 1);
    if (!a || !psi || !ea || !eb || !w || !b || !used) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (least-squares layout, %d faces)", (int)nf);
        goto done;
    }
    /* local frames and the traversal's rotation */
    for (int32_t f = 0; f < nf; f++) {
        double complex P[3];
        local_frame(phi, len, f, P);
        for (int i = 0; i < 3; i++) a[3 * f + i] = carg(P[(i + 1) % 3] - P[i]);
        int32_t v0 = t->tri[3 * f], v1 = t->tri[3 * f + 1];
        psi[f] = atan2(uv[2 * v1 + 1] - uv[2 * v0 + 1], uv[2 * v1] - uv[2 * v0]);
    }

    /* 1. rotations: psi_l - psi_k = a_h - a_g + pi (mod 2 pi) per interior edge */
    int64_t m = 0;
    int by_hessian = 0;
    if (hessian && *hessian && nf > 1 && cm_sparse_has_factor(*hessian)) {
        if ((st = rotations_by_hessian(t, theta, rho, a, psi, *hessian, b, &by_hessian, err)) != CM_OK)
            goto done;
    }
    for (int32_t f = 0; f < nf && !by_hessian; f++) b[f] = 0.0;
    for (int32_t h = 0; h < 3 * nf && !by_hessian; h++) {
        int32_t g = t->twin[h];
        if (g <= h) continue;
        int32_t k = h / 3, l = g / 3;
        double c = a[h] - a[g] + M_PI, r = psi[l] - psi[k] - c;
        r -= 2.0 * M_PI * nearbyint(r / (2.0 * M_PI)); /* the violation, near 0 */
        ea[m] = k; eb[m] = l; w[m] = 1.0; m++;
        /* min sum (dpsi_l - dpsi_k + r)^2: row k gets +r, row l gets -r */
        b[k] += r;
        b[l] -= r;
    }
    double *dpsi = b; /* solved in place */
    if (!by_hessian && (st = laplacian_solve(nf, m, ea, eb, w, 0, NULL, 1, b, dpsi, err)) != CM_OK)
        goto done;
    for (int32_t f = 0; f < nf; f++) psi[f] += dpsi[f];
    if (reused_hessian) *reused_hessian = by_hessian;

    /* 2a. with the Hessian: rigid faces, fitted translations, tried when
     * the traversal is within TRANSLATIONS_TRY (see translations_by_hessian
     * for the measurements; refitting the rotations from the new layout
     * and the translations again did not help: 363K 2.4e-10, then 3.0e-10,
     * 1.5e-10) */
    if (by_hessian && cm_layout_residual(t, len, uv) <= TRANSLATIONS_TRY) {
        double complex *Q = malloc(H * sizeof *Q);
        double *cand = malloc(2 * (size_t)nv * sizeof *cand);
        int ok = 0;
        if (!Q || !cand) {
            free(Q); free(cand);
            st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (least-squares layout, %d faces)", (int)nf);
            goto done;
        }
        for (int32_t f = 0; f < nf; f++) {
            double complex R = cexp(I * psi[f]);
            local_frame(phi, len, f, Q + 3 * f);
            for (int i = 0; i < 3; i++) Q[3 * f + i] *= R;
        }
        memcpy(cand, uv, 2 * (size_t)nv * sizeof *cand);
        st = translations_by_hessian(t, theta, rho, Q, uv, *hessian, cand, &ok, err);
        int accepted = st == CM_OK && ok && cm_layout_residual(t, len, cand) <= TRANSLATIONS_ENOUGH;
        if (accepted) memcpy(uv, cand, 2 * (size_t)nv * sizeof *uv);
        if (accepted && rigid_faces) *rigid_faces = 1;
        free(Q);
        free(cand);
        if (st != CM_OK || accepted) goto done;
    }
    if (hessian) { /* not needed again; its factor is as large as the next one */
        cm_sparse_free(*hessian);
        *hessian = NULL;
    }

    /* 2. positions: u_head - u_tail = t_h, weight 1 / l_h^2, vertex of
     * face 0 held; b holds the x then the y right-hand side */
    m = 0;
    for (size_t i = 0; i < 2 * (size_t)nv; i++) b[i] = 0.0;
    for (int32_t h = 0; h < 3 * nf; h++) {
        int32_t i = t->tri[h], j = t->tri[cm_next(h)];
        double ang = psi[h / 3] + a[h], wh = 1.0 / (len[h] * len[h]);
        double sx = (uv[2 * j] - uv[2 * i]) - len[h] * cos(ang);
        double sy = (uv[2 * j + 1] - uv[2 * i + 1]) - len[h] * sin(ang);
        ea[m] = i; eb[m] = j; w[m] = wh; m++;
        /* min w |du_j - du_i + s|^2: row i gets +w s, row j gets -w s */
        b[i] += wh * sx; b[j] -= wh * sx;
        b[nv + i] += wh * sy; b[nv + j] -= wh * sy;
        used[i] = used[j] = 1;
    }
    double *du = b;
    if ((st = laplacian_solve(nv, m, ea, eb, w, t->tri[0], used, 2, b, du, err)) != CM_OK) goto done;
    for (int32_t v = 0; v < nv; v++) {
        if (!used[v]) continue; /* vertices in no face stay as they are */
        if (!isfinite(du[v]) || !isfinite(du[nv + v])) {
            st = cm_fail(err, CM_ERR_INTERNAL, 0, v, "least-squares layout: vertex %d not finite", (int)v);
            goto done;
        }
    }
    for (int32_t v = 0; v < nv; v++) {
        if (!used[v]) continue;
        uv[2 * v] += du[v];
        uv[2 * v + 1] += du[nv + v];
    }
done:
    if (hessian) {
        cm_sparse_free(*hessian);
        *hessian = NULL;
    }
    free(a); free(psi); free(ea); free(eb); free(w); free(b); free(used);
    return st;
}
