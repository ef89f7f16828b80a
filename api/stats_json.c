/* stats_json.c - cm_stats as a JSON document (jansson).
 *
 * Groups follow the pipeline: input, intrinsic (stage 0), angles (stage 1),
 * energy (stage 2), layout (stage 3), repair, quality, times. Non-finite
 * numbers (an infinite QC max when a face flipped) are written as null,
 * since JSON has no infinity. */
#include "stats_json.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

static json_t *num(double x) { return isfinite(x) ? json_real(x) : json_null(); }

json_t *cm_stats_to_json(const cm_stats *s)
{
    json_t *root = json_object();
    if (!root) return NULL;
    json_t *in = json_pack("{s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:I}",
        "vertices", (json_int_t)s->vertices, "triangles", (json_int_t)s->triangles,
        "input_faces", (json_int_t)s->input_faces,
        "polygons_triangulated", (json_int_t)s->polygons_triangulated,
        "welded_vertices", (json_int_t)s->welded_vertices,
        "unreferenced_vertices", (json_int_t)s->unreferenced_vertices,
        "boundary_vertices", (json_int_t)s->boundary_vertices,
        "ears", (json_int_t)s->ears, "ears_split", (json_int_t)s->ears_split,
        "ears_cut", (json_int_t)s->ears_cut,
        "edges_split", (json_int_t)s->edges_split);
    json_t *intr = json_pack("{s:I,s:I,s:I,s:I}",
        "nondelaunay_edges_input", (json_int_t)s->nondelaunay_edges_input,
        "flips", (json_int_t)s->intrinsic_flips,
        "flips_skipped", (json_int_t)s->intrinsic_flips_skipped,
        "splits", (json_int_t)s->intrinsic_splits);
    json_t *ang = json_pack("{s:s,s:i,s:i,s:o,s:o,s:o,s:o,s:I,s:I,s:I,s:o,s:o,s:o,s:o,s:o}",
        "method", s->qp_method ? "interior_point" : "active_set",
        "iterations", s->qp_iterations, "factorizations", s->qp_factorizations,
        "primal_residual", num(s->qp_primal_residual),
        "dual_residual", num(s->qp_dual_residual),
        "gap", num(s->qp_gap), "objective", num(s->qp_objective),
        "active_positivity", (json_int_t)s->qp_active_positivity,
        "active_delaunay", (json_int_t)s->qp_active_delaunay,
        "active_boundary", (json_int_t)s->qp_active_boundary,
        "angle_margin", num(s->qp_angle_margin), "theta_margin", num(s->qp_theta_margin),
        "relative_margin", num(s->qp_relative_margin),
        "theta_min", num(s->theta_min), "theta_max", num(s->theta_max));
    json_t *en = json_pack("{s:i,s:i,s:i,s:I,s:o,s:o}",
        "iterations", s->newton_iterations,
        "factorizations", s->newton_factorizations,
        "phase1_iterations", s->newton_phase1_iterations,
        "merged_faces", (json_int_t)s->newton_merged_faces,
        "gradient_norm", num(s->newton_gradient_norm),
        "roundoff_floor", num(s->newton_floor));
    json_t *lay = json_pack("{s:o,s:o,s:o,s:s,s:s,s:I,s:I,s:o}", "residual", num(s->layout_residual),
        "traversal_residual", num(s->layout_traversal_residual),
        "roundoff_floor", num(s->layout_roundoff_floor),
        "method", s->layout_least_squares ? "least_squares" : "traversal",
        "interior", s->interior_harmonic ? "harmonic" : "circle",
        "interior_harmonic_bad", (json_int_t)s->interior_harmonic_bad,
        "interior_negative_weights", (json_int_t)s->interior_negative_weights,
        "interior_residual", num(s->interior_residual));
    json_t *rep = json_pack("{s:I,s:I,s:b,s:o,s:o,s:o,s:b,s:I}",
        "flipped_before", (json_int_t)s->flipped_before_repair,
        "moved_vertices", (json_int_t)s->repaired_vertices,
        "budget_exhausted", s->repair_budget_exhausted != 0,
        "spread", s->spread_lambda > 0 ? json_real(s->spread_lambda) : json_null(),
        "spread_weights", s->spread_lambda > 0 ? json_string(s->spread_positive_weights ? "positive" : "cotan")
                                               : json_null(),
        "spread_boundary_weight", s->spread_lambda > 0 ? json_real(s->spread_boundary_weight) : json_null(),
        "spread_corners_redrawn", s->spread_lambda > 0 && s->spread_corners_redrawn,
        "spread_bad_before", (json_int_t)s->spread_bad_before);
    json_t *qc = json_pack("{s:o,s:o,s:o,s:o,s:o,s:o}",
        "mean", num(s->qc_mean), "p50", num(s->qc_p50), "p95", num(s->qc_p95),
        "p99", num(s->qc_p99), "p99_faces", num(s->qc_p99_faces), "max", num(s->qc_max));
    json_t *area = json_pack("{s:o,s:o,s:o}",
        "log_mean", num(s->area_log_mean), "ratio_min", num(s->area_ratio_min),
        "ratio_max", num(s->area_ratio_max));
    json_t *q = json_pack("{s:o,s:o,s:I,s:I,s:I,s:I,s:I,s:o}",
        "qc", qc, "area", area,
        "flipped_faces", (json_int_t)s->flipped_faces,
        "collapsed_faces", (json_int_t)s->collapsed_faces,
        "tiny_faces", (json_int_t)s->tiny_faces,
        "float32_invalid_faces", (json_int_t)s->float32_invalid_faces,
        "boundary_self_intersections", (json_int_t)s->boundary_self_intersections,
        "min_uv_angle_deg", num(s->min_uv_angle * 180.0 / M_PI));
    json_t *times = json_object();
    json_t *choices = json_object();
    if (!in || !intr || !ang || !en || !lay || !rep || !q || !times || !choices) {
        json_decref(in); json_decref(intr); json_decref(ang); json_decref(en);
        json_decref(lay); json_decref(rep); json_decref(q); json_decref(times);
        json_decref(choices); json_decref(root);
        return NULL;
    }
    for (int k = 0; k < CM_STAGE_COUNT; k++)
        json_object_set_new(times, cm_stage_name((cm_stage)k), num(s->time_stage[k]));
    json_object_set_new(times, "total", num(s->time_total));
    if (s->disk_center_vertex >= 0 || s->disk_removed_vertex >= 0) {
        json_object_set_new(choices, "disk_center_vertex", json_integer(s->disk_center_vertex));
        json_object_set_new(choices, "disk_removed_vertex", json_integer(s->disk_removed_vertex));
    }
    if (s->corner_vertices[0] >= 0) {
        json_t *c = json_array();
        for (int j = 0; j < 4; j++)
            if (s->corner_vertices[j] >= 0) json_array_append_new(c, json_integer(s->corner_vertices[j]));
        json_object_set_new(choices, "corner_vertices", c);
    }
    json_object_set_new(root, "version", json_string(CM_VERSION));
    json_object_set_new(root, "input", in);
    json_object_set_new(root, "intrinsic", intr);
    json_object_set_new(root, "angles", ang);
    json_object_set_new(root, "energy", en);
    json_object_set_new(root, "layout", lay);
    json_object_set_new(root, "repair", rep);
    json_object_set_new(root, "quality", q);
    json_object_set_new(root, "choices", choices);
    json_object_set_new(root, "times", times);
    return root;
}

char *cm_json_document_text(json_t *j)
{
    if (!j) return NULL;
    char *txt = json_dumps(j, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(12));
    json_decref(j);
    if (!txt) return NULL;
    size_t n = strlen(txt);
    char *out = malloc(n + 2);
    if (out) { memcpy(out, txt, n); out[n] = '\n'; out[n + 1] = 0; }
    free(txt);
    return out;
}

char *cm_stats_to_json_text(const cm_stats *st)
{
    return cm_json_document_text(cm_stats_to_json(st));
}

json_t *cm_error_to_json(const cm_error *err)
{
    return json_pack("{s:s,s:s,s:I,s:I}", "status", cm_status_name(err->status),
                     "message", err->message, "index", (json_int_t)err->index,
                     "line", (json_int_t)err->line);
}
