/* harmonic.c - the interior vertices on the input's faces (harmonic.h).
 *
 * L is the cotan Laplacian of the input faces in 3D restricted to the free
 * vertices: w_ij = (cot a + cot b) / 2 over the one or two corners opposite
 * edge ij, L_ii = sum_j w_ij over every neighbour, L_ij = -w_ij between two
 * free vertices; b_i = sum over fixed neighbours j of w_ij uv_j. L_ii is the
 * Dirichlet energy of vertex i's hat function, so it is positive even when
 * some w_ij are negative, and L (the energy with the boundary held) is
 * positive definite for a connected disk. Measured on the shared meshes
 * with natural boundary (area-weighted QC mean / p99 by face count, circle
 * pattern vertices -> these): bunny-bottomcut 1.1257 / 1.663 -> 1.1196 /
 * 1.587, spot-ballcut 1.1420 / 1.446 -> 1.1399 / 1.416, camelhead QC max
 * 26.6 -> 5.97, i.e. BFF's figures (which extends its boundary curve the same
 * way); lilium and snail unchanged to 3 digits.
 *
 * Tolerances: each coordinate is solved, then refined with the same
 * factor (at most MAX_REFINE times) until max |b - L x| <= REFINE_TOL max
 * |b|; the residual reached is reported. A factorization that is not
 * positive definite (rounding on extreme meshes) or a degenerate 3D face
 * keeps the given positions.
 */
#include "harmonic.h"
#include "distortion.h"
#include "circlemap_error.h"
#include "sparse.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define REFINE_TOL 1e-12
#define MAX_REFINE 3

/* cot of the corner at p between the edges to q and r; 0 and *ok = 0 when
 * the triangle is degenerate. */
static double cot_corner(const double *p, const double *q, const double *r, int *ok)
{
    double a[3], b[3];
    for (int k = 0; k < 3; k++) { a[k] = q[k] - p[k]; b[k] = r[k] - p[k]; }
    double cx = a[1] * b[2] - a[2] * b[1], cy = a[2] * b[0] - a[0] * b[2], cz = a[0] * b[1] - a[1] * b[0];
    double s = sqrt(cx * cx + cy * cy + cz * cz), c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    if (!(s > 0) || !isfinite(c / s)) { *ok = 0; return 0.0; }
    return c / s;
}

struct cm_harmonic {
    int32_t nv, ni;
    int32_t *idx;            /* nv: unknown of a free vertex, -1 fixed, -2 in no face */
    cm_sparse *sp;           /* L, factored; NULL: unusable (degenerate face, not PD) */
    size_t ncpl;             /* couplings of free vertices to fixed neighbours: */
    int32_t *cpl_row, *cpl_v;/*   b[cpl_row] += cpl_w * uv[cpl_v] */
    double *cpl_w;
    int64_t negative_weights;
};

void cm_harmonic_free(cm_harmonic *h)
{
    if (!h) return;
    cm_sparse_free(h->sp);
    free(h->idx);
    free(h->cpl_row);
    free(h->cpl_v);
    free(h->cpl_w);
    free(h);
}

/* Corner c of face f, (i, j, k) with k at the corner: half the weight of
 * edge ij (0 and *ok = 0 on a degenerate face). */
static double half_weight(const double *pos3, const int32_t *t, int c, double cot_floor, int32_t *i,
                          int32_t *j, int *ok)
{
    int32_t k = t[c];
    *i = t[(c + 1) % 3];
    *j = t[(c + 2) % 3];
    return 0.5 * fmax(cot_floor, cot_corner(pos3 + 3 * (size_t)k, pos3 + 3 * (size_t)*i, pos3 + 3 * (size_t)*j, ok));
}

/* L's upper triangle in two passes over the faces, without a triplet
 * list (at 1.1M faces that list would be 160 MB beside Newton's factor):
 * count the off-diagonals per column, fill them (duplicates included: an
 * interior edge comes from both its faces) with the diagonal summed apart,
 * then sort each short column by row, merge, and append the diagonal (the
 * largest row of its column). The couplings to fixed vertices are sized
 * exactly. Returns 0 when a face is degenerate (nothing built). */
static int build(cm_harmonic *h, const double *pos3, const int32_t *tri, int32_t nf, double cot_floor,
                 const double *fixed_scale, cm_error *err, cm_status *st)
{
    int32_t ni = h->ni;
    int32_t *colptr = calloc((size_t)ni + 2, sizeof *colptr), *rowidx = NULL, *fill = NULL;
    double *diag = calloc((size_t)ni + 1, sizeof *diag), *val = NULL;
    int ok = 1, built = 0;
    *st = CM_OK;
    if (!colptr || !diag) goto nomem;
    size_t ncpl = 0;
    for (int32_t f = 0; f < nf && ok; f++)
        for (int c = 0; c < 3; c++) {
            int32_t i, j;
            half_weight(pos3, tri + 3 * (size_t)f, c, cot_floor, &i, &j, &ok);
            int32_t a = h->idx[i], b = h->idx[j];
            if (a >= 0 && b >= 0) colptr[(a > b ? a : b) + 1]++;
            else ncpl += a >= 0 || b >= 0;
        }
    if (!ok) goto out;   /* a degenerate 3D face: the given positions stay */
    for (int32_t c = 0; c < ni; c++) colptr[c + 1] += colptr[c] + 1;   /* + the diagonal */
    size_t cap = (size_t)colptr[ni];
    rowidx = malloc((cap + 1) * sizeof *rowidx);
    val = malloc((cap + 1) * sizeof *val);
    fill = malloc(((size_t)ni + 1) * sizeof *fill);
    h->cpl_row = malloc((ncpl + 1) * sizeof *h->cpl_row);
    h->cpl_v = malloc((ncpl + 1) * sizeof *h->cpl_v);
    h->cpl_w = malloc((ncpl + 1) * sizeof *h->cpl_w);
    if (!rowidx || !val || !fill || !h->cpl_row || !h->cpl_v || !h->cpl_w) goto nomem;
    memcpy(fill, colptr, (size_t)ni * sizeof *fill);
    for (int32_t f = 0; f < nf; f++)
        for (int c = 0; c < 3; c++) {
            int32_t i, j;
            double w = half_weight(pos3, tri + 3 * (size_t)f, c, cot_floor, &i, &j, &ok);
            int32_t a = h->idx[i], b = h->idx[j];
            if (fixed_scale && (a >= 0) != (b >= 0)) w *= fixed_scale[a >= 0 ? i : j];   /* free to fixed */
            if (a >= 0) diag[a] += w;
            if (b >= 0) diag[b] += w;
            if (a >= 0 && b >= 0) {
                int32_t q = fill[a > b ? a : b]++;
                rowidx[q] = a < b ? a : b;
                val[q] = -w;
            } else if (a >= 0 || b >= 0) {
                h->cpl_row[h->ncpl] = a >= 0 ? a : b;
                h->cpl_v[h->ncpl] = a >= 0 ? j : i;
                h->cpl_w[h->ncpl++] = w;
            }
        }
    int32_t nz = 0;
    for (int32_t c = 0; c < ni; c++) {
        int32_t lo = colptr[c], hi = fill[c];   /* the off-diagonals */
        for (int32_t p = lo + 1; p < hi; p++) {   /* insertion sort by row */
            int32_t r = rowidx[p], q = p;
            double w = val[p];
            while (q > lo && rowidx[q - 1] > r) { rowidx[q] = rowidx[q - 1]; val[q] = val[q - 1]; q--; }
            rowidx[q] = r;
            val[q] = w;
        }
        colptr[c] = nz;
        for (int32_t p = lo; p < hi; p++) {
            if (nz > colptr[c] && rowidx[nz - 1] == rowidx[p]) { val[nz - 1] += val[p]; continue; }
            rowidx[nz] = rowidx[p];
            val[nz] = val[p];
            nz++;
        }
        for (int32_t p = colptr[c]; p < nz; p++) h->negative_weights += val[p] > 0;   /* L_ij = -w_ij > 0 */
        rowidx[nz] = c;
        val[nz++] = diag[c];
    }
    colptr[ni] = nz;
    *st = cm_sparse_create(CM_SPARSE_SYMMETRIC_UPPER, ni, ni, colptr, rowidx, &h->sp, err);
    if (*st == CM_OK) {
        memcpy(cm_sparse_values(h->sp), val, (size_t)nz * sizeof *val);
        built = 1;
    }
    goto out;
nomem:
    *st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (harmonic interior, %d faces)", (int)nf);
out:
    free(colptr);
    free(rowidx);
    free(fill);
    free(val);
    free(diag);
    return built;
}

cm_status cm_harmonic_create(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                             const uint8_t *fixed, cm_harmonic **out, cm_error *err)
{
    return cm_harmonic_create_floored(pos3, nv, tri, nf, fixed, -INFINITY, NULL, out, err);
}

cm_status cm_harmonic_create_floored(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                                     const uint8_t *fixed, double cot_floor,
                                     const double *fixed_scale, cm_harmonic **out, cm_error *err)
{
    *out = NULL;
    cm_harmonic *h = calloc(1, sizeof *h);
    cm_status st = CM_OK;
    if (!h) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (harmonic interior)");
    h->nv = nv;
    h->idx = malloc((nv ? (size_t)nv : 1) * sizeof *h->idx);
    if (!h->idx) {
        cm_harmonic_free(h);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (harmonic interior, %d vertices)", (int)nv);
    }
    for (int32_t v = 0; v < nv; v++) h->idx[v] = -2;
    for (size_t k = 0; k < 3 * (size_t)nf; k++) h->idx[tri[k]] = -1;
    for (int32_t v = 0; v < nv; v++)
        if (h->idx[v] == -1 && !(fixed && fixed[v])) h->idx[v] = h->ni++;
    if (h->ni > 0 && build(h, pos3, tri, nf, cot_floor, fixed_scale, err, &st)) {
        st = cm_sparse_factor(h->sp, 0.0, err);
        if (st == CM_ERR_NOT_CONVERGED) {   /* not positive definite in rounding */
            cm_error_clear(err);
            cm_sparse_free(h->sp);
            h->sp = NULL;
            st = CM_OK;
        }
    }
    if (st != CM_OK) {
        cm_harmonic_free(h);
        return st;
    }
    *out = h;
    return CM_OK;
}

cm_status cm_harmonic_apply(cm_harmonic *h, const int32_t *tri, int32_t nf, double *uv,
                            cm_harmonic_report *rep, cm_error *err)
{
    memset(rep, 0, sizeof *rep);
    int32_t ni = h->ni, nv = h->nv;
    rep->interior_vertices = ni;
    rep->negative_weights = h->negative_weights;
    rep->bad_before = cm_uv_count_bad(uv, tri, nf);
    rep->bad_after = -1;
    if (ni == 0 || !h->sp) return CM_OK;
    cm_status st = CM_OK;
    double *b = malloc((size_t)ni * sizeof *b), *x = malloc((size_t)ni * sizeof *x);
    double *res = malloc((size_t)ni * sizeof *res), *uvh = malloc(2 * (size_t)nv * sizeof *uvh);
    if (!b || !x || !res || !uvh) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory (harmonic interior, %d unknowns)", (int)ni);
        goto out;
    }
    memcpy(uvh, uv, 2 * (size_t)nv * sizeof *uvh);
    for (int c = 0; c < 2; c++) {
        memset(b, 0, (size_t)ni * sizeof *b);
        for (size_t k = 0; k < h->ncpl; k++) b[h->cpl_row[k]] += h->cpl_w[k] * uv[2 * (size_t)h->cpl_v[k] + c];
        double rel = 0;
        int ok, steps = 0;
        if ((st = cm_sparse_solve_refined_report(h->sp, b, x, REFINE_TOL, MAX_REFINE, res, &ok, &rel,
                                                 &steps, err)) != CM_OK)
            goto out;
        rep->refinements += steps;
        rep->residual = fmax(rep->residual, rel);   /* kept when not ok: reported, judged by the faces */
        for (int32_t v = 0; v < nv; v++)
            if (h->idx[v] >= 0) uvh[2 * (size_t)v + c] = x[h->idx[v]];
    }
    rep->bad_after = cm_uv_count_bad(uvh, tri, nf);
    if (rep->bad_after == 0 || rep->bad_after < rep->bad_before) {
        memcpy(uv, uvh, 2 * (size_t)nv * sizeof *uv);
        rep->used = 1;
    }
out:
    free(b);
    free(x);
    free(res);
    free(uvh);
    return st;
}

cm_status cm_harmonic_interior(const double *pos3, int32_t nv, const int32_t *tri, int32_t nf,
                               const uint8_t *fixed, double *uv, cm_harmonic_report *rep,
                               cm_error *err)
{
    cm_harmonic *h = NULL;
    memset(rep, 0, sizeof *rep);
    cm_status st = cm_harmonic_create(pos3, nv, tri, nf, fixed, &h, err);
    if (st == CM_OK) st = cm_harmonic_apply(h, tri, nf, uv, rep, err);
    cm_harmonic_free(h);
    return st;
}
