/* kappa.h - boundary curvatures that guarantee an embedding (internal):
 * the natural map's turning angles projected onto the set the circle
 * pattern paper (Kharevych, Springborn, Schroeder 2006, section 1) proves
 * gives a global embedding, and the curvature-boundary re-solve with them.
 *
 * A disk chart mapped with the natural boundary can overlap itself (a
 * spiral, a long curled strip): its boundary turns by more than pi the
 * wrong way along some run. The paper's condition: with prescribed boundary
 * curvatures kappa (turning angle per boundary vertex, summing to 2 pi)
 * such that every run of consecutive boundary vertices has a kappa sum
 * >= -pi, the circle pattern map is an embedding. cm_kappa_project finds
 * the feasible kappa closest (Euclidean) to the natural one.
 */
#ifndef CM_KAPPA_H
#define CM_KAPPA_H
#include "circlemap.h"

/* Tolerance of the projection: the result's largest violation (of a run
 * bound or of the total 2 pi) is at most CM_KAPPA_TOL * max(1, max |kappa0|),
 * and an input within that is already "feasible" (returned unchanged). */
#define CM_KAPPA_TOL 1e-12

typedef struct cm_kappa_report {
    int32_t iterations;      /* dual active-set steps (constraint additions and drops) */
    int32_t active;          /* run constraints active at the solution */
    int changed;             /* 0: the input was feasible and copied bit for bit */
    double violation_before; /* max(0, -pi - min run sum, |sum - 2 pi|) of kappa0 */
    double violation_after;  /* the same of the result */
    double distance;         /* ||kappa - kappa0||_2 */
    double min_run_before;   /* smallest sum over a proper run (length 1 .. n-1) of kappa0 */
    double min_run_after;    /* the same of the result */
} cm_kappa_report;

/* Largest violation of the embedding condition by kappa[0..n-1] (cyclic):
 * max(0, -pi - m, |sum - 2 pi|) where m is the smallest sum over a run of
 * 1 .. n-1 consecutive entries (wrapping allowed); *min_run receives m (or
 * +inf for n = 1) when not NULL. O(n) (prefix sums, a Kadane-type scan).
 * Returns NaN when an entry is not finite or n < 1. */
double cm_kappa_violation(const double *kappa, int32_t n, double *min_run);

/* Euclidean projection of kappa0[0..n-1] (boundary vertices in loop order,
 * cyclic) onto { kappa : every run of 1 .. n-1 consecutive entries sums to
 * >= -pi, sum kappa = 2 pi }, into kappa[0..n-1] (may equal kappa0).
 * In prefix sums S_0 = 0, S_k = sum_{i<k} kappa_i, S_n = 2 pi the runs
 * are [i, j) with sum S_j - S_i and the wrapping [j, n) + [0, i) with sum
 * 2 pi - (S_j - S_i), so the set is -pi <= S_j - S_i <= 3 pi for all
 * 0 <= i < j <= n (with S_n = 2 pi).
 * Method: Goldfarb-Idnani's dual active-set method with Hessian I: start
 * from the projection onto the total alone, add the most violated run
 * (found in O(n) by cm_kappa_violation's scan), step along its projected
 * normal, drop an active run whose multiplier reaches 0 on the way (which
 * also handles a new run that depends linearly on the active ones, e.g.
 * the union of two adjacent active runs). Every step keeps the multipliers
 * >= 0 and the active runs tight, so at the end the KKT conditions hold.
 * After each addition the primal point is recomputed from the active set
 * (Gram system of the m active runs, entries their O(1) overlap lengths).
 * Cost per step: O(n + m^3) with m active runs; the number of steps is
 * typically a small multiple of m (finite in exact arithmetic): measured
 * 1 step for a spiral strip's natural kappa (n 246), 444 steps / 280 active
 * runs / 1.9 s for n 4000 of random +-1 noise (the worst case tried). Memory
 * O(n + m^2), freed before returning.
 * rep (may be NULL) receives the counts and violations.
 * Errors: CM_ERR_BAD_OPTION (n < 1, NULL arrays), CM_ERR_NONFINITE (index =
 * the entry), CM_ERR_NOT_CONVERGED (step limit 20 n + 100 hit, or the end
 * violation above the tolerance: kappa holds the last point), CM_ERR_NOMEM. */
cm_status cm_kappa_project(const double *kappa0, int32_t n, double *kappa,
                           cm_kappa_report *rep, cm_error *err);

/* The same with every run's sum >= run_min (<= -pi + something small: a
 * margin above -pi keeps the boundary's parts apart instead of touching,
 * so that rounding, e.g. in the packer's rotation, cannot make them
 * overlap). */
cm_status cm_kappa_project_min(const double *kappa0, int32_t n, double run_min, double *kappa,
                               cm_kappa_report *rep, cm_error *err);

/* The margin cm_kappa_embed keeps above -pi (radians): runs turn by at
 * least -pi + 0.1, about 5.7 degrees of clearance. */
#define CM_KAPPA_CLEARANCE 0.1

/* Natural boundary curvature of a disk map:
 *   kappa[i] = pi - (sum of the UV angles of the faces at loop[i])
 * with signed angles (a flipped face's angle counts negatively), so that
 * the sum is 2 pi for every map of a disk whose boundary winds once.
 *   uv[2 * nv], tri[3 * nf]   the map (UV vertex indices per face)
 *   loop[n]                   boundary vertices in order, interior on the left
 *   kappa[n]                  out
 * O(nf + n). Errors: CM_ERR_BAD_OPTION (NULL arrays, n < 1),
 * CM_ERR_INDEX_RANGE (index = the face, or the loop entry),
 * CM_ERR_NONFINITE (index = the UV vertex). */
cm_status cm_kappa_of_map(const double *uv, int32_t nv, const int32_t *tri, int32_t nf,
                          const int32_t *loop, int32_t n, double *kappa, cm_error *err);

/* cm_parameterize of mesh with base's options (NULL: defaults) but the
 * curvature boundary, kappa[i] prescribed at input vertex loop[i]
 * (n entries: every boundary vertex, summing to 2 pi within 1e-9).
 * allow_splits 0: a result with edges_split > 0 (the pipeline split edges
 * that cut off a straight run: more output vertices than input ones) is
 * refused with CM_ERR_UNSUPPORTED, *out NULL, the message giving the count;
 * nonzero: returned (its vertices are the input's followed by the splits).
 * Caller frees *out with cm_result_free. Errors: those of cm_parameterize
 * (CM_ERR_INFEASIBLE names a vertex whose kappa its faces cannot take),
 * CM_ERR_BAD_OPTION, CM_ERR_NOMEM, CM_ERR_UNSUPPORTED as above. */
cm_status cm_kappa_resolve(const cm_mesh *mesh, const cm_options *base, const int32_t *loop,
                           const double *kappa, int32_t n, int allow_splits,
                           cm_result **out, cm_error *err);

/* The whole fix for a natural map that overlaps: kappa of natural (its
 * UVs, triangles and boundary loop), projected with runs >= -pi +
 * CM_KAPPA_CLEARANCE (rep), and, when the
 * projection changed it, cm_kappa_resolve with allow_splits 0. When kappa
 * was already feasible *out is NULL and CM_OK is returned (rep->changed 0:
 * the natural map already satisfies the condition; nothing to redo).
 * natural must have as many vertices as mesh (no edge splits), else
 * CM_ERR_UNSUPPORTED. Caller frees *out with cm_result_free. */
cm_status cm_kappa_embed(const cm_mesh *mesh, const cm_options *base, const cm_result *natural,
                         cm_result **out, cm_kappa_report *rep, cm_error *err);
#endif
