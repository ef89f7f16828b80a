/* atlas_json.c - cm_atlas_stats as a JSON document (jansson).
 *
 * Groups: atlas (charts and how they were made), input (what the pieces
 * stage found and repaired), quality (over the whole atlas: QC, log2 area
 * ratio percentiles, seams, the exact flip and overlap counts), packing,
 * charts (one object per chart) and times. Non-finite numbers are null. */
#include "atlas_json.h"
#include "stats_json.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

static json_t *num(double x) { return isfinite(x) ? json_real(x) : json_null(); }

json_t *cm_atlas_stats_to_json(const cm_atlas *a)
{
    const cm_atlas_stats *s = cm_atlas_statistics(a);
    json_t *root = json_object();
    if (!root) return NULL;
    json_t *at = json_pack("{s:i,s:b,s:i,s:i,s:i,s:i,s:i,s:i,s:I}",
        "charts", s->charts, "single", s->single != 0,
        "cut_generators", s->cut_generators, "holes_joined", s->holes_joined, "slits", s->slits,
        "kappa_projected", s->kappa_projected,
        "splits", s->splits, "maps_tried", s->maps_tried,
        "uv_vertices", (json_int_t)s->uv_vertices);
    json_t *in = json_pack("{s:I,s:I,s:i,s:i,s:i,s:i,s:i,s:i,s:i,s:i,s:i,s:i}",
        "vertices", (json_int_t)s->vertices, "triangles", (json_int_t)s->triangles,
        "components", s->components, "pieces", s->pieces,
        "nonmanifold_edges", s->nonmanifold_edges, "nonmanifold_vertices", s->nonmanifold_vertices,
        "vertices_split", s->vertices_split, "faces_reversed", s->faces_reversed,
        "orientation_cuts", s->orientation_cuts, "unreferenced_vertices", s->unreferenced_vertices,
        "repeated_index_faces", s->repeated_index_faces, "duplicate_faces", s->duplicate_faces);
    json_t *q = json_pack("{s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:I,s:I,s:I}",
        "qc_mean", num(s->qc_mean), "qc_p99", num(s->qc_p99), "qc_max", num(s->qc_max),
        "area_log2_p1", num(s->area_p1), "area_log2_p5", num(s->area_p5),
        "area_log2_p50", num(s->area_p50),
        "seam_length", num(s->seam_length), "seam_ratio", num(s->seam_ratio),
        "flipped_faces", (json_int_t)s->flipped_faces,
        "degenerate_uv_faces", (json_int_t)s->degenerate_uv_faces,
        "overlapping_pairs", (json_int_t)s->overlapping_pairs);
    static const char *const rotation[] = {"free", "quarter", "none"};
    json_t *pk = json_pack("{s:i,s:o,s:s,s:o,s:o,s:o,s:o,s:i,s:i,s:i,s:i,s:i,s:i,s:i}",
        "resolution", s->resolution, "padding", num(s->padding),
        "rotation", rotation[s->rotation >= 0 && s->rotation <= 2 ? s->rotation : 0],
        "efficiency", num(s->pack_efficiency), "min_gap_texels", num(s->pack_min_gap_texels),
        "min_border_texels", num(s->pack_min_border_texels),
        "texels_per_unit", num(s->texels_per_unit), "pages", s->pack_pages,
        "trials", s->pack_trials, "turned", s->pack_turned,
        "split_trials", s->pack_split_trials, "split_kept", s->pack_split_kept,
        "groups", s->pack_groups, "upright", s->pack_upright);
    json_t *ch = json_array();
    size_t n = 0;
    const cm_chart_info *ci = cm_atlas_charts(a, &n);
    for (size_t i = 0; ch && i < n; i++)
        json_array_append_new(ch, json_pack("{s:i,s:i,s:o,s:o,s:o,s:o,s:i,s:i,s:i,s:i,s:i,s:b,s:i}",
            "faces", ci[i].faces, "uv_vertices", ci[i].uv_vertices, "area3d", num(ci[i].area3d),
            "qc_mean", num(ci[i].qc_mean), "qc_p99", num(ci[i].qc_p99),
            "area_log2_p1", num(ci[i].area_p1), "piece", ci[i].piece,
            "generators", ci[i].generators, "holes_joined", ci[i].holes_joined,
            "slits", ci[i].slits, "splits", ci[i].splits, "kappa_projected", ci[i].kappa_projected != 0,
            "group", ci[i].group));
    json_t *t = json_pack("{s:o,s:o,s:o,s:o,s:o,s:o}",
        "pieces", num(s->time_pieces), "charts", num(s->time_charts),
        "pack_split", num(s->time_pack_split), "pack", num(s->time_pack),
        "check", num(s->time_check), "total", num(s->time_total));
    if (!at || !in || !q || !pk || !ch || !t) {
        json_decref(at); json_decref(in); json_decref(q); json_decref(pk); json_decref(ch); json_decref(t);
        json_decref(root);
        return NULL;
    }
    json_object_set_new(root, "atlas", at);
    json_object_set_new(root, "input", in);
    json_object_set_new(root, "quality", q);
    json_object_set_new(root, "packing", pk);
    json_object_set_new(root, "charts", ch);
    json_object_set_new(root, "times", t);
    return root;
}

char *cm_atlas_stats_to_json_text(const cm_atlas *a)
{
    return cm_json_document_text(cm_atlas_stats_to_json(a));
}
