/* chart_map.h - one region flattened by the one-chart pipeline and judged
 * against the atlas's bounds (internal to core/atlas).
 *
 *   cm_chart_map_region(r, opts, bounds, &map, err)   map a disk region; free
 *        with cm_chart_map_free. A map that the pipeline refuses (folded,
 *        not converged, degenerate faces ...) comes back with ok = 0 and the
 *        reason, not as an error: the caller splits the region. Only
 *        allocation failure and cancellation are errors.
 */
#ifndef CM_CHART_MAP_H
#define CM_CHART_MAP_H
#include "circlemap.h"
#include "region.h"

typedef struct cm_chart_bounds {
    double max_qc_mean, max_qc_p99, min_area_log2;
} cm_chart_bounds;

/* The first bound a map missed, in the order they are checked. */
typedef enum cm_chart_failure {
    CM_CHART_OK = 0,
    CM_CHART_REFUSED,      /* the pipeline gave no map (m->refused says why) */
    CM_CHART_FLIPPED,
    CM_CHART_OVERLAP,
    CM_CHART_QC_MEAN,
    CM_CHART_QC_P99,
    CM_CHART_AREA
} cm_chart_failure;

typedef struct cm_chart_map {
    int ok;                /* 1: mapped, and every bound holds */
    cm_chart_failure failure;
    int mapped;            /* 1: the pipeline gave a map (ok may still be 0) */
    cm_status refused;     /* the pipeline's status when it gave none */
    char reason[160];      /* which bound failed, or the pipeline's message */
    double *uv;            /* 2*r->nv, owned (NULL when not mapped) */
    double *face_qc;       /* r->nf, owned */
    double *face_area_log2;/* r->nf, owned: log2 of the face's share of the UV area
                              over its share of the 3D area (-60 for none) */
    double qc_mean, qc_p99, area_p1;
    int64_t flipped, overlapping_pairs;
    int newton_iterations; /* for the statistics */
    int kappa_projected;   /* 1: the natural map overlapped itself and this is the
                              re-solve with projected boundary curvatures */
} cm_chart_map;

cm_status cm_chart_map_region(const cm_region *r, const cm_options *opts,
                              const cm_chart_bounds *bounds, cm_chart_map **out,
                              cm_error *err);
void cm_chart_map_free(cm_chart_map *m); /* accepts NULL */

/* The bounds on a map made elsewhere (uv: 2*r->nv, face_qc: r->nf, both
 * copied): a new chart map with mapped = 1. Free with cm_chart_map_free. */
cm_status cm_chart_map_judge(const cm_region *r, const cm_chart_bounds *bounds,
                             const double *uv, const double *face_qc,
                             cm_chart_map **out, cm_error *err);

/* Area-weighted percentile (pct in [0,100]) of values[i] with weights w[i]
 * (n entries, weights >= 0); 0 when the weights sum to 0. Allocates
 * scratch; returns NAN on allocation failure. */
double cm_weighted_percentile(const double *values, const double *w, int32_t n, double pct);
#endif
