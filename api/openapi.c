/* openapi.c - the OpenAPI 3.1 document of circlemapd, built with jansson.
 *
 * The document describes the API as the server really answers it: every
 * path, its parameters, request bodies (multipart with "mesh" and "spec"
 * parts, or a raw mesh body with the spec in the query), responses with
 * their schemas and headers, and the problem codes. Two things are added
 * mechanically because the server does them for every route: a HEAD
 * operation for every GET (head_of: server/http.c answers HEAD like GET
 * without the body) and the X-Request-Id header on every response
 * (add_request_ids). The boundary spec's schema is cm_spec_schema() itself,
 * so the published schema cannot drift from the parser; the statistics
 * schemas follow api/stats_json.c (Stats, one chart) and api/atlas_json.c
 * (AtlasStats, several charts) member by member (their tables below are
 * what to edit when those files change). A job's statistics are one of the
 * two: oneOf, told apart by their required groups. When a route in server/ changes what it
 * sends, change this file too: tests/integration/test_openapi_conformance.sh
 * checks real responses against the document and fails on anything it does
 * not describe.
 *
 * Objects are filled in a fixed order (jansson keeps insertion order), so
 * cm_openapi_text() gives the same bytes every time; the committed
 * api/openapi.json is that text, checked by tests/unit/test_openapi.c.
 */
#include "openapi.h"
#include "circlemap.h"
#include "problem.h"
#include "spec.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Allocation failures anywhere set fail; the document is then dropped. */
typedef struct doc {
    int fail;
} doc;

/* o[k] = v, stealing v; records a failure (a NULL o or v included). */
static json_t *put(doc *d, json_t *o, const char *k, json_t *v)
{
    if (json_object_set_new(o, k, v) != 0) d->fail = 1;
    return o;
}

static json_t *str(const char *s) { return json_string(s); }

static json_t *ref(const char *section, const char *name)
{
    char buf[160];
    snprintf(buf, sizeof buf, "#/components/%s/%s", section, name);
    return json_pack("{s:s}", "$ref", buf);
}

/* A pagination cursor: "<created_us>.<id>" (server/jobs.c). */
#define CURSOR_PATTERN "^[0-9]+\\.[0-9a-f]{32}$"

/* ---- schemas -------------------------------------------------------------- */

/* One member of a statistics group: 'i' integer, 'n' number or null (the
 * stats writer sends null for a non-finite value, e.g. QC max over a
 * flipped face), 'c' count that must be >= 0, 'm' the angle QP's method,
 * 'l' the layout's method, 'h' the interior's, 'w' the spread's weights or null,
 * 'r' the packing's rotation. */
typedef struct member {
    const char *name;
    char kind;
    const char *description;
} member;

static json_t *member_schema(const member *m)
{
    if (m->kind == 'n')
        return json_pack("{s:[s,s],s:s}", "type", "number", "null", "description", m->description);
    if (m->kind == 'c')
        return json_pack("{s:s,s:i,s:s}", "type", "integer", "minimum", 0, "description", m->description);
    if (m->kind == 'm')
        return json_pack("{s:s,s:[s,s],s:s}", "type", "string", "enum", "active_set", "interior_point",
                         "description", m->description);
    if (m->kind == 'b')
        return json_pack("{s:s,s:s}", "type", "boolean", "description", m->description);
    if (m->kind == 'h')
        return json_pack("{s:s,s:[s,s],s:s}", "type", "string", "enum", "harmonic", "circle",
                         "description", m->description);
    if (m->kind == 'w')
        return json_pack("{s:[s,s],s:[s,s,n],s:s}", "type", "string", "null", "enum", "cotan", "positive",
                         "description", m->description);
    if (m->kind == 'r')
        return json_pack("{s:s,s:[s,s,s],s:s}", "type", "string", "enum", "free", "quarter", "none",
                         "description", m->description);
    if (m->kind == 'l')
        return json_pack("{s:s,s:[s,s],s:s}", "type", "string", "enum", "traversal", "least_squares",
                         "description", m->description);
    return json_pack("{s:s,s:s}", "type", "integer", "description", m->description);
}

static json_t *group(doc *d, const char *description, const member *ms, size_t n)
{
    json_t *props = json_object(), *req = json_array();
    for (size_t i = 0; i < n; i++) {
        put(d, props, ms[i].name, member_schema(&ms[i]));
        if (json_array_append_new(req, str(ms[i].name))) d->fail = 1;
    }
    return json_pack("{s:s,s:s,s:o,s:o}", "type", "object", "description", description,
                     "properties", props, "required", req);
}

#define GROUP(d, desc, arr) group(d, desc, arr, sizeof arr / sizeof arr[0])

static const member ST_INPUT[] = {
    {"vertices", 'c', "vertices as read (after welding)"},
    {"triangles", 'c', "triangles as read (after triangulating polygons)"},
    {"input_faces", 'c', "faces in the file before triangulation"},
    {"polygons_triangulated", 'c', "faces with more than 3 sides"},
    {"welded_vertices", 'c', "vertices merged into another"},
    {"unreferenced_vertices", 'c', "vertices used by no face"},
    {"boundary_vertices", 'c', "vertices on the boundary loop"},
    {"ears", 'c', "boundary vertices with a single triangle"},
    {"ears_split", 'c', "of edges_split, the edges opposite an ear"},
    {"ears_cut", 'c', "boundary vertices on a straight side with two triangles and an angle below 0.7 rad (split ears, thin teeth) left out of the solver and placed on the segment between their boundary neighbours afterwards"},
    {"edges_split", 'c', "input edges between two boundary vertices that would cut off a straight run of a "
                         "prescribed boundary (disk, rectangle, polygon), split at their midpoint in the output: "
                         "one extra output vertex and two extra triangles each"},
};
static const member ST_INTRINSIC[] = {
    {"nondelaunay_edges_input", 'c', "interior edges of the input whose opposite angles sum to more than pi"},
    {"flips", 'c', "intrinsic edge flips (stage 0)"},
    {"flips_skipped", 'c', "flips refused because they would make a loop or a multi-edge"},
    {"splits", 'c', "edge splits in the solver's triangulation on straight sides: edges_split plus the "
                    "bridges that intrinsic flips made"},
};
static const member ST_ANGLES[] = {
    {"method", 'm', "the solver whose result this is: the active set, or its interior-point fallback"},
    {"iterations", 'c', "iterations of the angle QP (stage 1) by that method"},
    {"factorizations", 'c', "sparse Cholesky factorizations, both methods"},
    {"primal_residual", 'n', "max |A x - b| at the end, radians"},
    {"dual_residual", 'n', "max |grad L| at the end (scaled)"},
    {"gap", 'n', "complementarity s'z / m at the end"},
    {"objective", 'n', "objective value"},
    {"active_positivity", 'c', "angles at their lower margin"},
    {"active_delaunay", 'c', "interior edges with theta at its margin"},
    {"active_boundary", 'c', "boundary inequality rows at their bound"},
    {"angle_margin", 'n', "positivity margin, radians"},
    {"theta_margin", 'n', "Delaunay margin, radians"},
    {"relative_margin", 'n', "prescribed boundaries: every corner is kept at or above this fraction of its target angle (the bound capped at 0.3 rad, never below angle_margin); 0 when off (natural boundary, or the QP was infeasible with it and was solved with angle_margin alone)"},
    {"theta_min", 'n', "smallest intersection angle theta over all edges, radians"},
    {"theta_max", 'n', "largest intersection angle theta over all edges, radians"},
};
static const member ST_ENERGY[] = {
    {"iterations", 'c', "Newton iterations minimising the circle pattern energy (stage 2), both phases"},
    {"factorizations", 'c', "sparse Cholesky factorizations (an iteration near the optimum reuses the previous factor)"},
    {"phase1_iterations", 'c', "iterations with merged faces (0 if not used)"},
    {"merged_faces", 'c', "faces merged in phase 1"},
    {"gradient_norm", 'n', "max |dS/drho| at the end, radians"},
    {"roundoff_floor", 'n', "the round-off floor the gradient was judged against"},
};
static const member ST_LAYOUT[] = {
    {"residual", 'n', "max relative edge length mismatch of the planar layout (stage 3)"},
    {"traversal_residual", 'n', "the same for the traversal alone, before any least-squares fit"},
    {"roundoff_floor", 'n', "eps D / l_min (D the layout's diameter, l_min its shortest edge): the "
                            "relative length error that rounding the positions alone causes; above "
                            "1e-9 only on crowded maps, whose residual it bounds"},
    {"method", 'l', "traversal, or least_squares when the traversal was above 1e-9"},
    {"interior", 'h', "harmonic: the interior vertices placed cotan-harmonically on the input's faces "
                      "between the circle pattern's boundary (least conformal distortion there; the "
                      "default for the natural boundary, and for the others where its QC mean, p99 "
                      "and max are all no worse); circle: the circle pattern's own vertices (asked "
                      "for, not better, or the harmonic positions would have folded)"},
    {"interior_harmonic_bad", 'i', "faces flipped or unresolved under the harmonic positions (-1: not "
                                   "tried); above 0 the circle pattern's vertices were kept unless they "
                                   "had more"},
    {"interior_negative_weights", 'c', "interior edges with a negative cotan weight (non-Delaunay input edges)"},
    {"interior_residual", 'n', "max |b - L x| / max |b| of the harmonic solves (0 when not tried)"},
};
static const member ST_REPAIR[] = {
    {"flipped_before", 'c', "flipped UV faces before repair"},
    {"moved_vertices", 'c', "vertices moved by the repair"},
    {"budget_exhausted", 'b', "the repair's region solves used up their work budget (2e8 + 200 per face "
                              "Gauss-Seidel row updates, well under a second; the faces left got single-vertex "
                              "moves only)"},
    {"spread", 'n', "crowding fallback (disk, rectangle, polygon; spec crowding spread): the share "
                    "lambda of arc-length spacing mixed into the conformal boundary parameter, the "
                    "least-QC-mean of 1e-3 .. 1 that left no face bad; null: not used"},
    {"spread_weights", 'w', "the interior's weights in the crowding fallback: cotan, or positive "
                            "(cotangents floored at 0.01, an embedding for a convex boundary); null: "
                            "not used"},
    {"spread_boundary_weight", 'n', "the crowding fallback's positive weights with every edge from an "
                                    "interior vertex to a boundary vertex scaled by this (1: unscaled; "
                                    "0.3 .. 0.003 lift thin protrusions along a straight side off it); "
                                    "null: not used"},
    {"spread_corners_redrawn", 'b', "the crowding fallback redrew a polygon's corners (same turning angles, "
                                    "side lengths from the 3D boundary) because the conformal ones were crowded"},
    {"spread_bad_before", 'i', "bad (flipped or collapsed) faces of the conformal map the fallback "
                               "replaced or could not replace; -1: not tried"},
};
static const member ST_QC[] = {
    {"mean", 'n', "area-weighted mean"},
    {"p50", 'n', "area-weighted median"},
    {"p95", 'n', "area-weighted 95th percentile"},
    {"p99", 'n', "area-weighted 99th percentile"},
    {"p99_faces", 'n', "99th percentile by face count (the count that PEERS.md's figures match)"},
    {"max", 'n', "maximum (null when infinite: a flipped or collapsed face)"},
};
static const member ST_AREA[] = {
    {"log_mean", 'n', "area-weighted mean |log(UV area / 3D area)| after scaling to equal total area"},
    {"ratio_min", 'n', "smallest area ratio"},
    {"ratio_max", 'n', "largest area ratio"},
};
static const member ST_TIMES[] = {
    {"topology", 'n', "seconds"}, {"intrinsic", 'n', "seconds"}, {"angles", 'n', "seconds"},
    {"energy", 'n', "seconds"}, {"layout", 'n', "seconds"}, {"repair", 'n', "seconds"},
    {"statistics", 'n', "seconds"}, {"total", 'n', "seconds, the whole run"},
};

static json_t *stats_schema(doc *d)
{
    json_t *quality = json_pack("{s:s,s:s,s:{s:o,s:o,s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},"
                                "s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},"
                                "s:{s:[s,s],s:s}},"
                                "s:[s,s,s,s,s,s,s,s]}",
        "type", "object",
        "description", "quality of the map on the input's own faces",
        "properties",
        "qc", GROUP(d, "quasi-conformal distortion sigma_max / sigma_min of the affine map from each "
                       "3D triangle to its UV triangle (1 = conformal)", ST_QC),
        "area", GROUP(d, "area distortion", ST_AREA),
        "flipped_faces", "type", "integer", "minimum", 0, "description", "UV faces with negative orientation",
        "collapsed_faces", "type", "integer", "minimum", 0,
            "description", "UV faces whose area is within the rounding error of their coordinates "
                           "(8 eps M P: M the largest |UV coordinate|, P the face's perimeter): "
                           "orientation undetermined",
        "tiny_faces", "type", "integer", "minimum", 0,
            "description", "valid UV faces with area <= 1e-14 of the mean (conformal crowding: "
                           "correctly oriented and shaped, but too small to receive texels)",
        "float32_invalid_faces", "type", "integer", "minimum", 0,
            "description", "faces whose UV area is zero or negative once the UVs are rounded to "
                           "32-bit floats, as glTF's TEXCOORD_0 stores them (OBJ output keeps the "
                           "doubles exactly)",
        "boundary_self_intersections", "type", "integer", "minimum", 0,
            "description", "pairs of UV boundary edges that cross",
        "min_uv_angle_deg", "type", "number", "null", "description", "smallest UV triangle angle, degrees",
        "required", "qc", "area", "flipped_faces", "collapsed_faces", "tiny_faces", "float32_invalid_faces",
        "boundary_self_intersections",
        "min_uv_angle_deg");
    json_t *choices = json_pack("{s:s,s:s,s:{s:{s:s,s:s},s:{s:s,s:s},s:{s:s,s:{s:s,s:i},s:i,s:s}}}",
        "type", "object",
        "description", "what the run chose automatically (members present only when they apply)",
        "properties",
        "disk_center_vertex", "type", "integer", "description", "disk: the vertex mapped to the centre",
        "disk_removed_vertex", "type", "integer",
            "description", "disk: the vertex removed with its faces to make the centre a boundary",
        "corner_vertices", "type", "array", "items", "type", "integer", "minimum", 0, "maxItems", 4,
            "description", "rectangle: the four corner vertices");
    return json_pack("{s:s,s:s,s:s,s:{s:{s:s,s:s},s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o},"
                     "s:[s,s,s,s,s,s,s,s,s,s]}",
        "title", "Stats", "type", "object",
        "description", "The statistics document of a finished run (the same as the CLI's --stats). "
                       "Numbers that are not finite are null.",
        "properties",
        "version", "type", "string", "description", "circlemap version that made it",
        "input", GROUP(d, "the mesh as read", ST_INPUT),
        "intrinsic", GROUP(d, "stage 0: intrinsic Delaunay triangulation", ST_INTRINSIC),
        "angles", GROUP(d, "stage 1: the angle QP", ST_ANGLES),
        "energy", GROUP(d, "stage 2: Newton on the circle pattern energy", ST_ENERGY),
        "layout", GROUP(d, "stage 3: the planar layout", ST_LAYOUT),
        "repair", GROUP(d, "repair of flipped faces", ST_REPAIR),
        "quality", quality,
        "choices", choices,
        "times", GROUP(d, "wall-clock time per stage, seconds", ST_TIMES),
        "required", "version", "input", "intrinsic", "angles", "energy", "layout", "repair",
        "quality", "choices", "times");
}

/* api/atlas_json.c, group by group. */
static const member AT_ATLAS[] = {
    {"charts", 'c', "charts in the atlas"},
    {"single", 'b', "the mesh's own one-chart map (always false here: a single-chart run has the Stats "
                    "document)"},
    {"cut_generators", 'c', "cut-graph generators (handles and holes) cut open, all pieces together"},
    {"holes_joined", 'c', "boundary loops joined to others by a cut"},
    {"slits", 'c', "cuts from a chart's boundary to a vertex that spoiled its map"},
    {"kappa_projected", 'c', "charts whose natural map overlapped itself, made valid by re-solving with "
                             "their boundary curvatures projected onto the embedding condition"},
    {"splits", 'c', "halvings of regions whose map missed a bound"},
    {"maps_tried", 'c', "one-chart maps computed, accepted or not"},
    {"uv_vertices", 'c', "UV vertices: a vertex on a seam has one per chart side"},
};
static const member AT_INPUT[] = {
    {"vertices", 'c', "vertices as read (after welding)"},
    {"triangles", 'c', "triangles as read"},
    {"components", 'c', "vertex-connected components"},
    {"pieces", 'c', "manifold, consistently oriented, edge-connected pieces the mesh was split into"},
    {"nonmanifold_edges", 'c', "edges with more than two triangles (split apart)"},
    {"nonmanifold_vertices", 'c', "vertices whose triangles form several fans (split apart)"},
    {"vertices_split", 'c', "vertex copies made by those splits"},
    {"faces_reversed", 'c', "triangles re-oriented to agree with their piece"},
    {"orientation_cuts", 'c', "edges cut because no orientation agrees across them (Moebius-like)"},
    {"unreferenced_vertices", 'c', "vertices used by no triangle"},
    {"repeated_index_faces", 'c', "triangles with a vertex index twice (in no chart)"},
    {"duplicate_faces", 'c', "triangles repeating another's vertices (put in another piece)"},
};
static const member AT_QUALITY[] = {
    {"qc_mean", 'n', "area-weighted mean quasi-conformal distortion over the atlas"},
    {"qc_p99", 'n', "area-weighted 99th percentile of it"},
    {"qc_max", 'n', "its maximum (null when infinite)"},
    {"area_log2_p1", 'n', "1st percentile of log2(UV area share / 3D area share) over the faces"},
    {"area_log2_p5", 'n', "5th percentile of it"},
    {"area_log2_p50", 'n', "its median"},
    {"seam_length", 'n', "3D length of the cuts between charts"},
    {"seam_ratio", 'n', "seam_length / sqrt(3D area)"},
    {"flipped_faces", 'c', "UV faces with negative orientation (exact test)"},
    {"degenerate_uv_faces", 'c', "UV faces of zero area (exact test)"},
    {"overlapping_pairs", 'c', "pairs of UV triangles that overlap (exact test)"},
};
static const member AT_PACKING[] = {
    {"resolution", 'c', "texels per side of the square (spec atlas.resolution)"},
    {"padding", 'n', "texels between charts and from the border asked for (spec atlas.padding)"},
    {"rotation", 'r', "turns the charts could take (spec atlas.rotation)"},
    {"efficiency", 'n', "UV area of the charts / area of the pages"},
    {"min_gap_texels", 'n', "smallest distance between the outlines of two charts, texels (exact up to "
                            "4 paddings, reported as that beyond; null with one chart)"},
    {"min_border_texels", 'n', "smallest distance between a chart and its page's border, texels"},
    {"texels_per_unit", 'n', "texels per unit of 3D length (one density for every chart)"},
    {"pages", 'c', "squares used, side by side in u (more than 1 only with atlas.texel_density)"},
    {"trials", 'c', "whole packings tried by the scale search"},
    {"turned", 'c', "charts packed at another turn than their base orientation"},
    {"split_trials", 'c', "charts halved for packing, tried (few-chart atlases below 0.65 of the square)"},
    {"split_kept", 'c', "of them, kept (the packing gained and the seam ratio stayed <= 8)"},
    {"upright", 'c', "charts turned so that their 3D up points along +v (the CLI's --orient up)"},
    {"groups", 'c', "squares packed apart (the CLI's --group mesh|material), 1 for one atlas; efficiency is "
                    "then the groups' mean, the gaps and texels_per_unit their smallest"},
};
static const member AT_CHART[] = {
    {"faces", 'c', "triangles"},
    {"uv_vertices", 'c', "UV vertices"},
    {"area3d", 'n', "3D area"},
    {"qc_mean", 'n', "area-weighted mean quasi-conformal distortion"},
    {"qc_p99", 'n', "its area-weighted 99th percentile"},
    {"area_log2_p1", 'n', "1st percentile of the log2 area ratio within the chart"},
    {"piece", 'c', "the input piece it comes from"},
    {"generators", 'c', "cut-graph generators that opened it (0: none)"},
    {"holes_joined", 'c', "boundary loops its cut joined"},
    {"slits", 'c', "cuts from its boundary to a vertex that spoiled its map"},
    {"splits", 'c', "halvings between its piece and it"},
    {"kappa_projected", 'b', "its natural map overlapped itself and was re-solved with its boundary "
                             "curvatures projected onto the embedding condition"},
    {"group", 'c', "the square it is packed in (0 for one atlas)"},
};
static const member AT_TIMES[] = {
    {"pieces", 'n', "seconds, splitting into pieces"},
    {"charts", 'n', "seconds, cutting and mapping the charts"},
    {"pack_split", 'n', "seconds, halving charts for packing (trial packings included)"},
    {"pack", 'n', "seconds, packing"},
    {"check", 'n', "seconds, the exact flip and overlap check"},
    {"total", 'n', "seconds, the whole run"},
};

static const member AT_GLTF_PART[] = {
    {"mesh", 'c', "its glTF mesh"},
    {"primitive", 'c', "its index in the mesh's primitives"},
    {"triangles", 'c', "its triangles"},
    {"vertices", 'c', "its vertices as read"},
    {"first_vertex", 'c', "where its vertices start in the mesh's numbering (gltf_vertex_origin's)"},
    {"first_triangle", 'c', "where its triangles start in the mesh's numbering"},
};
static const member AT_GLTF[] = {
    {"untouched_primitives", 'c', "primitives that are not triangles (or have none), written back as read"},
    {"instanced_meshes", 'c', "meshes referenced by several nodes: mapped once, their instances share the UVs"},
    {"tangents_recomputed", 'c', "primitives whose TANGENT was recomputed by MikkTSpace from the new UVs "
                                 "(their normal map samples the set the UVs went to)"},
    {"tangents_kept", 'c', "primitives whose TANGENT was kept (their normal map samples another set, or "
                           "they have no normal map or NORMAL)"},
    {"tangent_vertices_inexact", 'c', "vertices whose corners want different tangents (a mirrored UV seam "
                                      "inside one vertex): the first corner's is written"},
};

/* The "gltf" member of a scene atlas's statistics (api/gltf_json.c). */
static json_t *atlas_gltf_schema(doc *d)
{
    json_t *g = GROUP(d, "glTF uploads: the primitives mapped into the atlas, those left untouched, "
                         "instancing and tangents", AT_GLTF);
    json_t *props = json_object_get(g, "properties"), *req = json_object_get(g, "required");
    put(d, props, "primitives", json_pack("{s:s,s:s,s:o}", "type", "array", "description",
                                          "the triangle primitives mapped, in the mesh's order",
                                          "items", GROUP(d, "one primitive", AT_GLTF_PART)));
    if (!req || json_array_append_new(req, str("primitives"))) d->fail = 1;
    return g;
}

static json_t *atlas_stats_schema(doc *d)
{
    json_t *chart = GROUP(d, "one chart", AT_CHART);
    json_t *gltf = atlas_gltf_schema(d);
    return json_pack("{s:s,s:s,s:s,s:{s:o,s:o,s:o,s:o,s:{s:s,s:s,s:o},s:o,s:{s:s,s:{s:s,s:i},s:s},s:o},"
                     "s:[s,s,s,s,s,s]}",
        "title", "AtlasStats", "type", "object",
        "description", "The statistics document of a run that made several charts (spec charts auto, "
                       "on a mesh that is not one disk or whose one-chart map missed chart_bounds): the "
                       "same as the CLI's --stats then. Numbers that are not finite are null.",
        "properties",
        "atlas", GROUP(d, "the charts and how they were made", AT_ATLAS),
        "input", GROUP(d, "what splitting the mesh into pieces found and repaired", AT_INPUT),
        "quality", GROUP(d, "over the whole atlas, on faces with a 3D area", AT_QUALITY),
        "packing", GROUP(d, "the charts in [0,1]^2 at one texel density", AT_PACKING),
        "charts", "type", "array", "description", "one object per chart", "items", chart,
        "times", GROUP(d, "wall-clock time per step, seconds", AT_TIMES),
        "gltf_vertex_origin", "type", "array", "items", "type", "integer", "minimum", 0,
            "description", "glTF uploads, in GET /v1/jobs/{id}/stats only (not in the status document): "
                           "for each vertex of the written primitive, in order, the element of the input "
                           "primitive's POSITION accessor it copies (a seam vertex is written once per chart "
                           "side), so that per-vertex data of the client's own can follow",
        "gltf", gltf,
        "required", "atlas", "input", "quality", "packing", "charts", "times");
}

static json_t *problem_schema(void)
{
    return json_pack(
        "{s:s,s:s,s:s,s:{s:{s:s,s:s,s:s},s:{s:s,s:s},s:{s:s,s:i,s:i,s:s},s:{s:s,s:s},"
        "s:{s:s,s:s,s:s},s:{s:s,s:s},s:{s:s,s:s},s:{s:s,s:i,s:s},s:{s:s,s:s}},s:[s,s,s,s]}",
        "title", "Problem", "type", "object",
        "description",
        "An error (RFC 9457 problem details, media type application/problem+json). \"code\" names "
        "the cause: a library status (parse, empty, index_out_of_range, nonfinite_coordinate, "
        "degenerate_face, nonmanifold_edge, nonmanifold_vertex, inconsistent_orientation, "
        "several_components, several_boundary_loops, closed_surface, not_a_disk, bad_option, "
        "infeasible, not_converged, folded (flipped or collapsed faces left after repair), canceled "
        "(also a job stopped by the time limit), unsupported, "
        "out_of_memory, io, insufficient_storage (the server's disk is full: 507), internal) or an HTTP "
        "one (bad_request, unauthorized, not_found, method_not_allowed, not_acceptable, "
        "idempotency_conflict, job_not_finished, job_failed, payload_too_large, "
        "unsupported_media_type, queue_full, shutting_down, store_unavailable, too_large, uploads_in_flight, request_timeout, "
        "uri_too_long, header_too_large, not_implemented, http_version_not_supported). Clients should branch on \"code\", not "
        "on \"title\" or \"detail\".",
        "properties",
        "type", "type", "string", "format", "uri-reference",
            "description", "tag:circlemap,2025:problem/<code> (not meant to be dereferenced)",
        "title", "type", "string", "description", "short summary, the same for every occurrence of the code",
        "status", "type", "integer", "minimum", 400, "maximum", 599, "description", "the HTTP status",
        "detail", "type", "string",
            "description", "what went wrong this time; for a spec, it starts with the JSON path",
        "instance", "type", "string", "format", "uri-reference",
            "description", "the request path or the job's URL",
        "code", "type", "string", "description", "the cause, see above",
        "path", "type", "string",
            "description", "JSON path of the offending value in the boundary spec ($.corners[2].turning)",
        "index", "type", "integer", "minimum", 0,
            "description", "first offending element: vertex, face, corner, ... (the detail says which)",
        "line", "type", "integer",
            "description", "1-based line of the mesh or spec text for parse errors",
        "required", "type", "title", "status", "code");
}

/* {"type": [t, "null"], "format": "date-time", "description": ...} */
static json_t *time_member(const char *description, int nullable)
{
    if (nullable)
        return json_pack("{s:[s,s],s:s,s:s}", "type", "string", "null", "format", "date-time",
                         "description", description);
    return json_pack("{s:s,s:s,s:s}", "type", "string", "format", "date-time", "description", description);
}

static json_t *link_member(const char *description)
{
    return json_pack("{s:s,s:s,s:s}", "type", "string", "format", "uri-reference", "description", description);
}

static json_t *status_schema(doc *d)
{
    json_t *p = json_object();
    put(d, p, "id", json_pack("{s:s,s:s,s:s}", "type", "string", "pattern", "^[0-9a-f]{32}$",
        "description", "the job's id: 32 lowercase hex digits, 128 random bits"));
    put(d, p, "state", json_pack("{s:s,s:[s,s,s,s,s],s:s}", "type", "string",
        "enum", "queued", "running", "succeeded", "failed", "canceled",
        "description", "queued and running are transient; the others are final. A job that passes "
                       "the time limit (limits.job_time_limit_s) is failed, with error.code "
                       "canceled; canceled itself is only seen by a request that was waiting on "
                       "the job (Prefer: wait) when a DELETE removed it"));
    put(d, p, "stage", json_pack("{s:[s,s],s:[s,s,s,s,s,s,s,n],s:s}", "type", "string", "null",
        "enum", "topology", "intrinsic", "angles", "energy", "layout", "repair", "statistics",
        "description", "the pipeline stage running now, where it failed, or statistics once "
                       "succeeded; null while queued"));
    put(d, p, "progress", json_pack("{s:s,s:i,s:i,s:s}", "type", "number", "minimum", 0, "maximum", 1,
        "description", "best estimate of the fraction done (three decimals, never decreasing during "
                       "a run), 1 when succeeded"));
    put(d, p, "waiting_for", json_pack("{s:s,s:[s,s],s:s}", "type", "string", "enum", "memory", "worker",
        "description", "while queued, why: memory when the first waiting job's memory estimate does not "
                       "fit in what the running jobs' estimates leave of limits.max_memory_bytes (jobs "
                       "start in submission order, so every job behind it waits for memory too), worker "
                       "when every worker is busy; absent otherwise"));
    put(d, p, "memory_estimate_bytes", json_pack("{s:s,s:i,s:s}", "type", "integer", "minimum", 0,
        "description", "while queued or running, the memory this job is counted for against "
                       "limits.max_memory_bytes (an upper bound of its peak, from its size and spec); "
                       "absent once it has ended"));
    put(d, p, "created_at", time_member("when the job was accepted; RFC 3339, UTC", 0));
    put(d, p, "started_at", time_member("when its (last) run started; RFC 3339, UTC; null while queued", 1));
    put(d, p, "finished_at", time_member("when it ended; RFC 3339, UTC; null until then", 1));
    put(d, p, "expires_at", time_member(
        "once the job has ended, when it and its result are deleted (finished_at + "
        "limits.result_ttl_s); absent while it runs and when results never expire "
        "(result_ttl_s 0)", 0));
    put(d, p, "error", json_pack("{s:[o],s:s}", "allOf", ref("schemas", "Problem"),
        "description", "when failed: why, as a problem document whose instance is the job's URL "
                       "(its status is the HTTP status the same error gets at submission)"));
    put(d, p, "retry", json_pack("{s:s,s:s,s:{s:{s:[o],s:s},s:o,s:{s:s,s:i,s:s}},s:[s,s,s]}",
        "type", "object",
        "description", "while queued after a run whose results could not be stored because the "
                       "server's disk was full: why, and when it runs again. That run counts against "
                       "the server's --max-attempts; once they are used up the job fails with "
                       "error.code insufficient_storage. Absent otherwise (also once the job runs again)",
        "properties",
            "reason", "allOf", ref("schemas", "Problem"),
                "description", "a problem document, code insufficient_storage, status 507",
            "not_before", time_member("when the next run starts at the earliest; RFC 3339, UTC", 0),
            "attempts", "type", "integer", "minimum", 1, "description", "runs so far",
        "required", "reason", "not_before", "attempts"));
    put(d, p, "stats", json_pack("{s:[o,o],s:s}", "oneOf", ref("schemas", "Stats"), ref("schemas", "AtlasStats"),
        "description", "when succeeded (not in the job list: follow links.stats): Stats for one chart, "
                       "AtlasStats for several (without gltf_vertex_origin)"));
    json_t *links = json_object();
    put(d, links, "self", link_member("this document"));
    put(d, links, "result", link_member("the mesh with UVs, once succeeded"));
    put(d, links, "stats", link_member("the statistics document, once succeeded"));
    put(d, links, "preview", link_member("the SVG preview, once succeeded"));
    put(d, p, "links", json_pack("{s:s,s:s,s:o,s:[s]}", "type", "object",
        "description", "where to go next", "properties", links, "required", "self"));
    return json_pack("{s:s,s:s,s:s,s:o,s:[s,s,s,s,s,s,s,s]}",
        "title", "StatusDocument", "type", "object",
        "description", "The state of one job.",
        "properties", p,
        "required", "id", "state", "stage", "progress", "created_at", "started_at", "finished_at", "links");
}

static json_t *info_schema(void)
{
    return json_pack(
        "{s:s,s:s,s:s,s:{s:{s:s,s:s},"
        "s:{s:s,s:s,s:{s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},"
        "s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},"
        "s:{s:s,s:i,s:s}},s:[s,s,s,s,s,s,s,s,s,s]},"
        "s:{s:s,s:{s:s,s:[s,s,s]},s:s},s:{s:s,s:s}},"
        "s:[s,s,s,s]}",
        "title", "Info", "type", "object",
        "description", "What this server is and what it accepts.",
        "properties",
        "version", "type", "string", "description", "circlemap version",
        "limits", "type", "object", "description", "limits and the queue's current state",
            "properties",
            "max_upload_bytes", "type", "integer", "minimum", 0,
                "description", "largest request body accepted (413 beyond; --max-upload)",
            "max_faces", "type", "integer", "minimum", 0,
                "description", "largest mesh accepted, in triangles (422 beyond; --max-faces)",
            "job_time_limit_s", "type", "number", "minimum", 0,
                "description", "a run longer than this fails (error code canceled), seconds; 0: no "
                               "limit (--job-timeout)",
            "workers", "type", "integer", "minimum", 1, "description", "jobs run at once (--workers)",
            "queue_capacity", "type", "integer", "minimum", 0,
                "description", "jobs that may wait (--queue-length); more are refused with 429",
            "queue_depth", "type", "integer", "minimum", 0, "description", "jobs waiting now",
            "result_ttl_s", "type", "number", "minimum", 0,
                "description", "a finished job and its result are deleted this long after it ended, "
                               "seconds; 0: never (--result-ttl)",
            "max_wait_s", "type", "number", "minimum", 0,
                "description", "the longest Prefer: wait=N honoured, seconds (--max-wait)",
            "max_memory_bytes", "type", "integer", "minimum", 0,
                "description", "what the memory estimates of the jobs running at once may add up to "
                               "(--max-memory; by default the cgroup's memory limit, else 80 % of the "
                               "machine's memory, less 256 MiB); a job waits while it does not fit beside "
                               "the running ones, and one that alone needs more is refused (422 too_large)",
            "memory_in_use_bytes", "type", "integer", "minimum", 0,
                "description", "the running jobs' memory estimates added up, now",
            "required", "max_upload_bytes", "max_faces", "job_time_limit_s", "workers",
            "queue_capacity", "queue_depth", "result_ttl_s", "max_wait_s", "max_memory_bytes",
            "memory_in_use_bytes",
        "input_formats", "type", "array", "items", "type", "string", "enum", "glb", "gltf", "obj",
            "description", "mesh formats POST /v1/jobs accepts",
        "authentication", "type", "boolean",
            "description", "true when the server needs Authorization: Bearer <token> (--token-file)",
        "required", "version", "limits", "input_formats", "authentication");
}

/* Info's store and daemon_id members (the scale-out: docs/scale-out.md). */
static json_t *info_with_store(doc *d, json_t *info)
{
    json_t *props = json_object_get(info, "properties"), *req = json_object_get(info, "required");
    put(d, props, "store", json_pack("{s:s,s:[s,s],s:s}", "type", "string", "enum", "dir", "redis",
        "description", "where jobs live: dir, this server's data directory (--data-dir), or redis, "
                       "a Redis that several servers may share (--store redis://)"));
    put(d, props, "daemon_id", json_pack("{s:s,s:i,s:s}", "type", "string", "minLength", 1,
        "description", "this server process: its host name and 8 random hex digits, new at every "
                       "start (tells apart the servers behind one address)"));
    if (!req || json_array_append_new(req, json_string("store")) || json_array_append_new(req, json_string("daemon_id")))
        d->fail = 1;
    return info;
}

static json_t *job_list_schema(void)
{
    return json_pack("{s:s,s:s,s:s,s:{s:{s:s,s:{s:s},s:s},s:{s:[s,s],s:s,s:s}},s:[s,s]}",
        "title", "JobList", "type", "object",
        "description", "One page of the jobs of this bearer token (all jobs without tokens), newest "
                       "first (by creation time, then by id); expired jobs are left out.",
        "properties",
        "jobs", "type", "array", "items", "$ref", "#/components/schemas/StatusDocument",
            "description", "status documents (without stats: follow links.stats)",
        "next", "type", "string", "null", "pattern", CURSOR_PATTERN,
            "description", "cursor for the next page (pass as ?cursor=), null on the last page. It "
                           "names the position after the last job of this page (its creation time "
                           "in microseconds since 1970, a dot, its id), not the job itself, so it "
                           "stays valid when that job is deleted.",
        "required", "jobs", "next");
}

/* ---- components: parameters, headers, responses ----------------------------- */

/* One header object: a description and a string or integer schema. */
static json_t *header_obj(const char *description, const char *type)
{
    return json_pack("{s:s,s:{s:s}}", "description", description, "schema", "type", type);
}

static json_t *headers_section(doc *d)
{
    json_t *h = json_object();
    put(d, h, "X-Request-Id", json_pack("{s:s,s:{s:s,s:s}}",
        "description", "a random id of this request, sent on every response (also on errors) and "
                       "logged with the request: quote it when reporting a problem",
        "schema", "type", "string", "pattern", "^[0-9a-f]{16}$"));
    put(d, h, "Location", json_pack("{s:s,s:{s:s,s:s}}", "description", "the job's URL, /v1/jobs/{id}",
        "schema", "type", "string", "format", "uri-reference"));
    put(d, h, "ETag", header_obj("strong entity tag of the status document (a hash of its bytes: it "
                                 "changes exactly when the document does); send it back in If-None-Match",
                                 "string"));
    put(d, h, "Cache-Control", header_obj("no-cache: a cache must revalidate (If-None-Match) before "
                                          "reusing a status document or a job list", "string"));
    put(d, h, "Retry-After", json_pack("{s:s,s:{s:s,s:i}}",
        "description", "seconds to wait before asking again: 1 while the job runs, about the mean run "
                       "time while it is queued; for a full queue about when a place frees up",
        "schema", "type", "integer", "minimum", 0));
    put(d, h, "Allow", header_obj("the methods this path supports, e.g. GET, HEAD, DELETE", "string"));
    put(d, h, "Preference-Applied", header_obj(
        "wait=N (RFC 7240) whenever the request's Prefer had a wait: N is the number of seconds "
        "actually waited at most (the request's N, capped by limits.max_wait_s of /v1/info)", "string"));
    put(d, h, "Idempotent-Replayed", json_pack("{s:s,s:{s:s,s:[s]}}",
        "description", "true when the response is for a job made by an earlier request with the same "
                       "Idempotency-Key and payload (no new job was made)",
        "schema", "type", "string", "enum", "true"));
    put(d, h, "WWW-Authenticate", header_obj("Bearer realm=\"circlemapd\"", "string"));
    put(d, h, "Content-Disposition", header_obj("attachment; filename=\"<id>.<format>\"", "string"));
    return h;
}

static json_t *parameters_section(void)
{
    return json_pack(
        "{s:{s:s,s:s,s:b,s:s,s:{s:s,s:s}}}",
        "JobId", "name", "id", "in", "path", "required", 1,
            "description", "the job's id, as in its status document: 32 lowercase hex digits (128 "
                           "random bits). Any other id, or the id of a job made with another bearer "
                           "token, gives 404.",
            "schema", "type", "string", "pattern", "^[0-9a-f]{32}$");
}

/* A problem response; extra headers (a JSON object of header refs) or NULL. */
static json_t *problem_response(doc *d, const char *description, json_t *headers)
{
    json_t *r = json_pack("{s:s}", "description", description);
    if (headers) put(d, r, "headers", headers);
    put(d, r, "content", json_pack("{s:{s:o}}", CM_PROBLEM_MEDIA_TYPE, "schema", ref("schemas", "Problem")));
    return r;
}

static json_t *retry_after(void) { return json_pack("{s:o}", "Retry-After", ref("headers", "Retry-After")); }

static json_t *responses_section(doc *d)
{
    json_t *r = json_object();
    put(d, r, "BadRequest", problem_response(d,
        "Malformed request: a spec that is not valid JSON or not a valid spec (code parse or "
        "bad_option, \"path\" the JSON path of the first problem), a multipart body without a "
        "\"mesh\" part, with an unknown part or without a boundary parameter, the spec given both "
        "as a part and in the query, an empty mesh, an Idempotency-Key longer than 255 characters, "
        "or a bad query parameter (bad_request). Also a request head the server refuses before any "
        "route: a malformed request line, a bare LF, a NUL, whitespace before a colon, a folded "
        "line, HTTP/1.1 without exactly one Host, two Content-Length fields or one with "
        "Transfer-Encoding (request smuggling, RFC 9112 6.3), a target not starting with / or "
        "holding %00, and %00 in a query parameter; the connection is then closed.", NULL));
    put(d, r, "Unauthorized", problem_response(d,
        "The server was started with bearer tokens (--token-file) and the request had no "
        "Authorization: Bearer header or a token it does not know (unauthorized). There is no 403: "
        "a job made with another token is answered 404, as if it did not exist.",
        json_pack("{s:o}", "WWW-Authenticate", ref("headers", "WWW-Authenticate"))));
    put(d, r, "NotFound", problem_response(d,
        "No job with this id for this token: never made, deleted, expired (limits.result_ttl_s "
        "after it ended), or made with another bearer token (not_found).", NULL));
    put(d, r, "MethodNotAllowed", problem_response(d,
        "The path exists but not with this method (method_not_allowed); Allow lists the methods "
        "it has.", json_pack("{s:o}", "Allow", ref("headers", "Allow"))));
    put(d, r, "NotFinished", problem_response(d,
        "The job has no result: still queued or running (job_not_finished, with Retry-After), or "
        "it failed or was canceled (job_failed; the detail repeats the status document's "
        "error.detail).", retry_after()));
    put(d, r, "PayloadTooLarge", problem_response(d,
        "The upload is larger than limits.max_upload_bytes of /v1/info (payload_too_large). With "
        "a Content-Length over the limit the answer comes before the body is read, and the "
        "connection is closed.", NULL));
    put(d, r, "UnsupportedMediaType", problem_response(d,
        "The body's media type is none of multipart/form-data, model/gltf-binary, model/gltf+json, "
        "model/obj, or there is no Content-Type (unsupported_media_type).", NULL));
    put(d, r, "Unprocessable", problem_response(d,
        "The request is well-formed but cannot be processed. At submission the mesh is read and, "
        "with spec charts single or a boundary other than natural, its topology checked, so these "
        "come now rather than as a failed job: a mesh that cannot be read (parse, "
        "index_out_of_range, nonfinite_coordinate, ...), is not a disk where one is needed "
        "(closed_surface, several_boundary_loops, several_components, nonmanifold_edge, "
        "nonmanifold_vertex, not_a_disk, ...; with charts auto and the natural boundary any mesh is "
        "taken), has more triangles than limits.max_faces or a "
        "required glTF extension that cannot be read (unsupported), a glTF with several triangle "
        "primitives and none chosen (bad_option; the detail lists them as \"mesh M primitive P "
        "(N triangles)\"), corners or curvatures that do not sum to 360 degrees / 2 pi, or a "
        "spec that does not fit the mesh (bad_option: a vertex out of range or not on the "
        "boundary). \"index\" and \"line\" tell where when known. Also a glb or gltf result "
        "asked for an OBJ upload (unsupported), and a job whose memory estimate (from its triangles, "
        "boundary kind, triangulation and upload size) is more than limits.max_memory_bytes, so that it "
        "could never run here (too_large; the detail gives the estimate and the budget in MiB).", NULL));
    put(d, r, "InsufficientStorage", problem_response(d,
        "The server's disk is full (insufficient_storage): the upload could not be kept. Finished "
        "jobs are still served (status, result, stats, preview); try again after Retry-After "
        "seconds, by when old jobs may have expired or space been freed.", retry_after()));
    put(d, r, "TooManyRequests", problem_response(d,
        "The job queue is full (queue_full): limits.queue_depth has reached limits.queue_capacity; "
        "try again after Retry-After seconds.", retry_after()));
    put(d, r, "ServiceUnavailable", problem_response(d,
        "The server cannot take the job now: it is shutting down (shutting_down, Retry-After 10), "
        "the uploads being received would pass --max-inflight bytes together (uploads_in_flight, "
        "Retry-After 5; with a Content-Length the answer comes before the body is read), the job "
        "store (Redis, --store redis://) cannot be reached or refuses writes for now "
        "(store_unavailable, Retry-After 5), or it is out of memory (out_of_memory); try again "
        "later.", retry_after()));
    put(d, r, "StoreUnavailable", problem_response(d,
        "The job store (Redis, --store redis://) cannot be reached or answers with an error that may "
        "pass (store_unavailable); try again after Retry-After seconds.", retry_after()));
    put(d, r, "RequestTimeout", problem_response(d,
        "The request head did not arrive within --header-timeout seconds of the connection's start "
        "(request_timeout); the connection is closed. An upload slower than --min-upload-rate is "
        "cut off without an answer.", NULL));
    put(d, r, "UriTooLong", problem_response(d,
        "The request target is longer than 8192 bytes (uri_too_long); the connection is closed.", NULL));
    put(d, r, "HeaderTooLarge", problem_response(d,
        "The request head is longer than 16384 bytes or has more than 100 fields (header_too_large); "
        "the connection is closed.", NULL));
    put(d, r, "NotImplemented", problem_response(d,
        "A Transfer-Encoding other than chunked (not_implemented); the connection is closed.", NULL));
    put(d, r, "VersionNotSupported", problem_response(d,
        "An HTTP version other than 1.0 and 1.1 (http_version_not_supported); the connection is "
        "closed.", NULL));
    put(d, r, "InternalError", problem_response(d,
        "The job store could not be read or written (io; the detail says what failed), or another "
        "internal error (internal).", NULL));
    return r;
}

/* ---- paths ---------------------------------------------------------------------- */

/* The responses every operation can give besides its own. */
static void common_responses(doc *d, json_t *responses, int authenticated)
{
    if (authenticated) put(d, responses, "401", ref("responses", "Unauthorized"));
    put(d, responses, "405", ref("responses", "MethodNotAllowed"));
    /* refused from the request head alone, before any route (the gate, http_head.h) */
    put(d, responses, "408", ref("responses", "RequestTimeout"));
    put(d, responses, "414", ref("responses", "UriTooLong"));
    put(d, responses, "431", ref("responses", "HeaderTooLarge"));
    put(d, responses, "501", ref("responses", "NotImplemented"));
    put(d, responses, "505", ref("responses", "VersionNotSupported"));
}

/* An operation object; params and body may be NULL. Steals params, body
 * and responses. */
static json_t *operation(doc *d, const char *id, const char *tag, const char *summary,
                         const char *description, json_t *params, json_t *body,
                         json_t *responses, int authenticated)
{
    common_responses(d, responses, authenticated);
    json_t *op = json_pack("{s:s,s:[s],s:s,s:s}", "operationId", id, "tags", tag,
                           "summary", summary, "description", description);
    /* no bearer token needed: probes and the API's own description */
    if (!authenticated) put(d, op, "security", json_array());
    if (params) put(d, op, "parameters", params);
    if (body) put(d, op, "requestBody", body);
    put(d, op, "responses", responses);
    return op;
}

static json_t *json_body(const char *description, const char *schema)
{
    return json_pack("{s:s,s:{s:{s:o}}}", "description", description,
                     "content", "application/json", "schema", ref("schemas", schema));
}

/* The headers of a status document response (respond_status in
 * server/routes_jobs.c): Location on POST only, Retry-After unless final. */
static json_t *status_headers(doc *d, int with_location, int with_retry)
{
    json_t *h = json_object();
    if (with_location) put(d, h, "Location", ref("headers", "Location"));
    put(d, h, "ETag", ref("headers", "ETag"));
    put(d, h, "Cache-Control", ref("headers", "Cache-Control"));
    if (with_retry) put(d, h, "Retry-After", ref("headers", "Retry-After"));
    return h;
}

/* The headers of a POST /v1/jobs answer with a status document. */
static json_t *created_headers(doc *d, int with_retry)
{
    json_t *h = status_headers(d, 1, with_retry);
    put(d, h, "Preference-Applied", ref("headers", "Preference-Applied"));
    put(d, h, "Idempotent-Replayed", ref("headers", "Idempotent-Replayed"));
    return h;
}

static json_t *post_jobs(doc *d)
{
    json_t *params = json_pack(
        "[{s:s,s:s,s:s,s:{s:s,s:i,s:i}},"
        " {s:s,s:s,s:s,s:{s:s},s:s},"
        " {s:s,s:s,s:s,s:{s:{s:o}}}]",
        "name", "Idempotency-Key", "in", "header",
            "description", "A client-chosen key, 1 to 255 characters, kept per bearer token until its "
                           "job expires. The same key with the same payload (format, canonical spec "
                           "and mesh bytes) returns the job made the first time (200 or 202 with "
                           "Idempotent-Replayed: true, even when the queue is full); the same key "
                           "with a different payload is refused with 409 (idempotency_conflict).",
            "schema", "type", "string", "minLength", 1, "maxLength", 255,
        "name", "Prefer", "in", "header",
            "description", "A preference list (RFC 7240) with wait=N, N seconds (a decimal number): "
                           "hold the response until the job ends or N seconds pass (at most "
                           "limits.max_wait_s). If the job ends in time the final status document "
                           "comes with 200, else 202 as usual; either way Preference-Applied says "
                           "the wait applied. Other preferences are ignored.",
            "schema", "type", "string", "example", "wait=10",
        "name", "spec", "in", "query",
            "description", "The boundary spec as URL-encoded JSON. With a raw mesh body, or with a "
                           "multipart body that has no \"spec\" part (both at once: 400). Absent, "
                           "empty or {}: natural boundary with the defaults.",
            "content", "application/json", "schema", ref("schemas", "BoundarySpec"));
    json_t *multipart = json_pack(
        "{s:{s:s,s:[s],s:{s:{s:s,s:s,s:s},s:o,s:{s:s,s:{s:s,s:s},s:i,s:s}}},s:{s:{s:s},s:{s:s},s:{s:s}}}",
        "schema", "type", "object", "required", "mesh", "properties",
            "mesh", "type", "string", "contentMediaType", "application/octet-stream",
                "description", "the mesh file: .glb, .gltf or .obj; the format comes from the part's "
                               "Content-Type, else from the file name's extension, else from the content "
                               "('glTF' magic: glb; '{': gltf; else obj). A .gltf's buffers are data: URIs "
                               "or come as \"file\" parts",
            "spec", ref("schemas", "BoundarySpec"),
            "file", "type", "array", "items", "type", "string", "contentMediaType", "application/octet-stream",
                "maxItems", 70,
                "description", "the external buffers of a .gltf mesh exported \"separate\" (-F "
                               "file=@scene.bin): each part's filename is the relative URI it satisfies "
                               "(matched percent-decoded, \"./\" ignored; a sub-folder through the "
                               "filename, -F \"file=@a.bin;filename=sub/a.bin\"). Buffers resolve only "
                               "against these parts, never against files of the server; one no part "
                               "satisfies is 422 naming its URI; parts no buffer names (textures) are "
                               "ignored. With file parts the result is a GLB unless the spec's output asks "
                               "for gltf (then buffers as data: URIs). --max-upload counts all parts together",
        "encoding",
            "mesh", "contentType", "model/gltf-binary, model/gltf+json, model/obj, application/octet-stream",
            "spec", "contentType", "application/json",
            "file", "contentType", "application/octet-stream");
    json_t *body = json_pack(
        "{s:s,s:b,s:{s:o,s:{s:{s:s,s:s}},s:{s:{s:s,s:s}},s:{s:{s:s,s:s}}}}",
        "description", "The mesh and the boundary spec: multipart/form-data with parts \"mesh\", "
                       "\"spec\" and, for a .gltf with separate buffers, \"file\" (no others; one \"mesh\" "
                       "and at most one \"spec\"), or the mesh alone as the body with the spec in the query.",
        "required", 1,
        "content",
            "multipart/form-data", multipart,
            "model/gltf-binary", "schema", "type", "string", "contentMediaType", "model/gltf-binary",
            "model/gltf+json", "schema", "type", "string", "contentMediaType", "model/gltf+json",
            "model/obj", "schema", "type", "string", "contentMediaType", "model/obj");
    json_t *responses = json_pack("{s:{s:s,s:o,s:{s:{s:o}}},s:{s:s,s:o,s:{s:{s:o}}}}",
        "200", "description", "With Prefer: wait=N, the job ended within the wait: its final status "
                              "document (succeeded with stats, failed with error, or canceled).",
            "headers", created_headers(d, 0),
            "content", "application/json", "schema", ref("schemas", "StatusDocument"),
        "202", "description", "The job is queued (or, for a repeated Idempotency-Key, the existing "
                              "job, in whatever state it is): its status document.",
            "headers", created_headers(d, 1),
            "content", "application/json", "schema", ref("schemas", "StatusDocument"));
    put(d, responses, "400", ref("responses", "BadRequest"));
    put(d, responses, "409", problem_response(d,
        "The Idempotency-Key was used before with a different payload (idempotency_conflict).", NULL));
    put(d, responses, "413", ref("responses", "PayloadTooLarge"));
    put(d, responses, "415", ref("responses", "UnsupportedMediaType"));
    put(d, responses, "422", ref("responses", "Unprocessable"));
    put(d, responses, "429", ref("responses", "TooManyRequests"));
    put(d, responses, "500", ref("responses", "InternalError"));
    put(d, responses, "503", ref("responses", "ServiceUnavailable"));
    put(d, responses, "507", ref("responses", "InsufficientStorage"));
    return operation(d, "createJob", "jobs", "Submit a mesh to parameterize",
        "Queues a job that computes a conformal UV map of the uploaded mesh with the boundary given "
        "by the spec: one chart for a disk, an atlas of disk charts for any other mesh (spec charts "
        "auto, the default, with the natural boundary). Before anything is read, a shutting-down "
        "server answers 503, a full queue 429 and an unknown media type 415 (from the headers alone). "
        "Then the spec is checked (400 with the JSON path of the first problem), and the mesh is read "
        "(422: unreadable, several primitives and none chosen, too many triangles, ...) and, with "
        "charts single or a boundary other than natural, its topology checked (422: not a disk, "
        "non-manifold, ...), so an accepted job has a readable mesh that its run can take. What only the solver can "
        "find (infeasible boundary data, no convergence) and the time limit show later as state "
        "failed with the error in the status document. The upload and the job record are stored "
        "durably before the 202. Poll the Location (Retry-After says when), or use Prefer: wait=N.",
        params, body, responses, 1);
}

static json_t *list_jobs(doc *d)
{
    json_t *params = json_pack("[{s:s,s:s,s:s,s:{s:s,s:i,s:i,s:i}},{s:s,s:s,s:s,s:{s:s,s:s}}]",
        "name", "limit", "in", "query", "description", "jobs per page, 1 to 100 (else 400)",
            "schema", "type", "integer", "minimum", 1, "maximum", 100, "default", 20,
        "name", "cursor", "in", "query",
            "description", "the \"next\" of the previous page; absent or empty: the first page. A "
                           "value not of that form gives 400.",
            "schema", "type", "string", "pattern", CURSOR_PATTERN);
    json_t *ok = json_body("A page of jobs, newest first.", "JobList");
    put(d, ok, "headers", json_pack("{s:o}", "Cache-Control", ref("headers", "Cache-Control")));
    json_t *responses = json_pack("{s:o}", "200", ok);
    put(d, responses, "400", ref("responses", "BadRequest"));
    put(d, responses, "503", ref("responses", "StoreUnavailable"));
    return operation(d, "listJobs", "jobs", "List jobs",
        "The jobs of this bearer token (all jobs when the server has no tokens), newest first, a "
        "page at a time. Jobs are listed until they expire.", params, NULL, responses, 1);
}

static json_t *get_job(doc *d)
{
    json_t *ok = json_body("The status document (with stats once succeeded). Retry-After is sent "
                           "while the job is queued or running.", "StatusDocument");
    put(d, ok, "headers", status_headers(d, 0, 1));
    json_t *responses = json_pack("{s:o,s:{s:s,s:o}}", "200", ok,
        "304", "description", "Not modified: If-None-Match names the current ETag. No body; the same "
                              "headers as the 200 would have (Retry-After while the job runs).",
            "headers", status_headers(d, 0, 1));
    put(d, responses, "404", ref("responses", "NotFound"));
    put(d, responses, "503", ref("responses", "StoreUnavailable"));
    json_t *params = json_pack("[{s:s,s:s,s:s,s:{s:s}}]", "name", "If-None-Match", "in", "header",
        "description", "ETags from earlier responses (a comma-separated list, W/ prefixes allowed, "
                       "or *): 304 when one is the current ETag", "schema", "type", "string");
    return operation(d, "getJob", "jobs", "Get a job's status",
        "The job's state, stage and progress; its error when failed; its statistics when succeeded. "
        "Cheap to poll: send the ETag back in If-None-Match and wait Retry-After seconds between "
        "polls.", params, NULL, responses, 1);
}

static json_t *delete_job(doc *d)
{
    json_t *responses = json_pack("{s:{s:s}}", "204",
        "description", "The job was canceled if it was queued or running, and deleted with its files.");
    put(d, responses, "404", ref("responses", "NotFound"));
    put(d, responses, "503", ref("responses", "StoreUnavailable"));
    return operation(d, "deleteJob", "jobs", "Cancel and delete a job",
        "Cancels the job if it has not ended and forgets it: later requests for it give 404. A "
        "running job stops at its solver's next iteration; the answer waits for that (up to 10 s) "
        "so that the job's files are gone when it comes.", NULL, NULL, responses, 1);
}

static json_t *get_result(doc *d)
{
    json_t *params = json_pack("[{s:s,s:s,s:s,s:{s:s,s:[s,s,s]}}]",
        "name", "format", "in", "query",
        "description", "the format to return; default: the spec's output, else the input's format. "
                       "A glTF input can be returned as any of the three; an OBJ input as obj only "
                       "(422, unsupported, for glb or gltf). Another value: 400.",
        "schema", "type", "string", "enum", "glb", "gltf", "obj");
    json_t *responses = json_pack(
        "{s:{s:s,s:{s:o},s:{s:{s:{s:s,s:s}},s:{s:{s:s,s:s}},s:{s:{s:s,s:s}}}}}",
        "200", "description", "The input mesh with its UVs: glTF with TEXCOORD_0 added to the chosen "
                              "primitive (an existing TEXCOORD_0 moves to the first free TEXCOORD_n, "
                              "with the texture references that used it; nodes, transforms, "
                              "materials, other attributes and primitives, animations and extras "
                              "kept; a GLB carries its buffer and data: images in the BIN chunk), "
                              "or OBJ with one vt per vertex and v/vt faces. An atlas of several "
                              "charts: the glTF primitive's vertices split along the seams (every "
                              "attribute and morph target copied; the statistics' gltf_vertex_origin "
                              "names each one's input vertex), the OBJ with the input's v lines and "
                              "one vt per chart corner.",
            "headers", "Content-Disposition", ref("headers", "Content-Disposition"),
            "content",
                "model/gltf-binary", "schema", "type", "string", "contentMediaType", "model/gltf-binary",
                "model/gltf+json", "schema", "type", "string", "contentMediaType", "model/gltf+json",
                "model/obj", "schema", "type", "string", "contentMediaType", "model/obj");
    put(d, responses, "400", ref("responses", "BadRequest"));
    put(d, responses, "404", ref("responses", "NotFound"));
    put(d, responses, "409", ref("responses", "NotFinished"));
    put(d, responses, "422", ref("responses", "Unprocessable"));
    put(d, responses, "500", ref("responses", "InternalError"));
    put(d, responses, "503", ref("responses", "StoreUnavailable"));
    return operation(d, "getJobResult", "jobs", "Download the mesh with UVs",
        "The result of a succeeded job.", params, NULL, responses, 1);
}

static json_t *get_stats(doc *d)
{
    json_t *responses = json_pack("{s:{s:s,s:{s:{s:{s:[o,o]}}}}}", "200",
        "description", "The statistics document: Stats for one chart, AtlasStats for several.",
        "content", "application/json", "schema", "oneOf", ref("schemas", "Stats"), ref("schemas", "AtlasStats"));
    put(d, responses, "404", ref("responses", "NotFound"));
    put(d, responses, "409", ref("responses", "NotFinished"));
    put(d, responses, "500", ref("responses", "InternalError"));
    put(d, responses, "503", ref("responses", "StoreUnavailable"));
    return operation(d, "getJobStats", "jobs", "Get a job's statistics",
        "Distortion, solver residuals, iteration counts and the time of each pipeline stage of a "
        "succeeded job (the status document's stats, as a file); for an atlas of several charts, "
        "the charts, their quality and packing, with gltf_vertex_origin for a glTF upload.",
        NULL, NULL, responses, 1);
}

static json_t *get_preview(doc *d)
{
    json_t *responses = json_pack("{s:{s:s,s:{s:{s:{s:s}}}}}",
        "200", "description", "An SVG drawing of the UV layout, faces coloured by quasi-conformal "
                              "distortion, with a legend (for an atlas: the unit square with every "
                              "chart).",
            "content", "image/svg+xml", "schema", "type", "string");
    put(d, responses, "404", ref("responses", "NotFound"));
    put(d, responses, "409", ref("responses", "NotFinished"));
    put(d, responses, "500", ref("responses", "InternalError"));
    put(d, responses, "503", ref("responses", "StoreUnavailable"));
    return operation(d, "getJobPreview", "jobs", "Get a picture of the UV layout",
        "A preview of a succeeded job's UV map.", NULL, NULL, responses, 1);
}

static json_t *text_response(const char *description, const char *example)
{
    return json_pack("{s:s,s:{s:{s:{s:s},s:s}}}", "description", description,
                     "content", "text/plain", "schema", "type", "string", "example", example);
}

/* The HEAD operation of a GET one: the server answers HEAD on every GET
 * path with the same status and headers and no body (server/http.c). */
static json_t *head_of(doc *d, json_t *get)
{
    const char *gid = json_string_value(json_object_get(get, "operationId"));
    const char *summary = json_string_value(json_object_get(get, "summary"));
    char id[64], sum[160];
    /* getJob -> headJob, listJobs -> headJobs */
    const char *rest = !strncmp(gid, "get", 3) ? gid + 3 : !strncmp(gid, "list", 4) ? gid + 4 : gid;
    snprintf(id, sizeof id, "head%s", rest);
    snprintf(sum, sizeof sum, "%s (headers only)", summary);
    json_t *head = json_deep_copy(get);
    if (!head) { d->fail = 1; return NULL; }
    put(d, head, "operationId", str(id));
    put(d, head, "summary", str(sum));
    put(d, head, "description", str("The same as GET (status and headers, e.g. ETag or "
                                     "Content-Length) without the body."));
    const char *code;
    json_t *r;
    json_object_foreach(json_object_get(head, "responses"), code, r)
        if (!json_object_get(r, "$ref")) json_object_del(r, "content");
    return head;
}

/* A path item with a GET operation (and its HEAD); parameters may be NULL. */
static json_t *get_item(doc *d, json_t *parameters, json_t *get)
{
    json_t *item = json_object();
    if (parameters) put(d, item, "parameters", parameters);
    put(d, item, "get", get);
    put(d, item, "head", head_of(d, get));
    return item;
}

static json_t *job_param(void) { return json_pack("[o]", ref("parameters", "JobId")); }

static json_t *paths_section(doc *d)
{
    json_t *p = json_object();
    json_t *jobs = get_item(d, NULL, list_jobs(d));
    put(d, jobs, "post", post_jobs(d));
    put(d, p, "/v1/jobs", jobs);

    json_t *job = get_item(d, job_param(), get_job(d));
    put(d, job, "delete", delete_job(d));
    put(d, p, "/v1/jobs/{id}", job);
    put(d, p, "/v1/jobs/{id}/result", get_item(d, job_param(), get_result(d)));
    put(d, p, "/v1/jobs/{id}/stats", get_item(d, job_param(), get_stats(d)));
    put(d, p, "/v1/jobs/{id}/preview.svg", get_item(d, job_param(), get_preview(d)));

    put(d, p, "/v1/info", get_item(d, NULL, operation(d, "getInfo", "service",
        "Get the server's version and limits", "Version, limits, the queue's state, the input "
        "formats and whether bearer tokens are needed.", NULL, NULL,
        json_pack("{s:o}", "200", json_body("The info document.", "Info")), 1)));

    put(d, p, "/v1/openapi.json", get_item(d, NULL, operation(d, "getOpenApi", "service",
        "Get this document", "The OpenAPI 3.1 description of the API (no token needed).", NULL, NULL,
        json_pack("{s:{s:s,s:{s:{s:{s:s}}}}}", "200", "description", "This document.",
                  "content", "application/json", "schema", "type", "object"), 0)));

    put(d, p, "/healthz", get_item(d, NULL, operation(d, "getHealth", "service",
        "Liveness probe", "200 while the process serves requests (no token needed).", NULL, NULL,
        json_pack("{s:o}", "200", text_response("Alive.", "ok\n")), 0)));

    json_t *ready = json_pack("{s:o}", "200", text_response("Ready to accept jobs.", "ready\n"));
    put(d, ready, "503", problem_response(d,
        "Not ready: shutting down (shutting_down), the job queue is full (queue_full), or the job "
        "store cannot be written (io; store_unavailable while Redis cannot be reached or refuses "
        "writes); with Retry-After.", retry_after()));
    put(d, p, "/readyz", get_item(d, NULL, operation(d, "getReadiness", "service",
        "Readiness probe", "200 exactly when a POST /v1/jobs could be accepted now: the server is "
        "not draining, the queue has a free place and the job store takes a write (checked at most "
        "once a second); 503 otherwise. No token needed.", NULL, NULL, ready, 0)));

    put(d, p, "/metrics", get_item(d, NULL, operation(d, "getMetrics", "service",
        "Prometheus metrics", "The Prometheus text exposition format (Content-Type text/plain; "
        "version=0.0.4): circlemap_build_info, circlemap_uptime_seconds, "
        "circlemap_http_requests_total{route,code}, circlemap_http_request_duration_seconds "
        "(histogram), circlemap_jobs_submitted_total, circlemap_jobs_finished_total{state}, "
        "circlemap_jobs_requeued_total, circlemap_jobs{state}, circlemap_queue_depth, "
        "circlemap_queue_capacity, circlemap_workers, circlemap_workers_busy and "
        "circlemap_stage_duration_seconds{stage} (histogram, succeeded jobs), among others.", NULL, NULL,
        json_pack("{s:o}", "200", text_response("Metrics.", "circlemap_queue_depth 0\n")), 1)));
    return p;
}

/* X-Request-Id on every response object that is not a $ref (the ones in
 * components/responses get it there), as server/http.c sends it. */
static void add_request_id(doc *d, json_t *responses)
{
    const char *code;
    json_t *r;
    json_object_foreach(responses, code, r) {
        if (json_object_get(r, "$ref")) continue;
        json_t *h = json_object_get(r, "headers");
        if (!h) {
            h = json_object();
            put(d, r, "headers", h);
        }
        put(d, h, "X-Request-Id", ref("headers", "X-Request-Id"));
    }
}

static void add_request_ids(doc *d, json_t *root)
{
    const char *path, *method;
    json_t *item, *op;
    json_object_foreach(json_object_get(root, "paths"), path, item)
        json_object_foreach(item, method, op)
            if (strcmp(method, "parameters")) add_request_id(d, json_object_get(op, "responses"));
    add_request_id(d, json_object_get(json_object_get(root, "components"), "responses"));
}

json_t *cm_openapi_document(void)
{
    doc d = {0};
    json_t *root = json_object();
    put(&d, root, "openapi", str("3.1.0"));
    put(&d, root, "info", json_pack("{s:s,s:s,s:s,s:{s:s,s:s}}",
        "title", "circlemapd",
        "version", CM_VERSION,
        "description",
        "HTTP API of circlemapd: upload a triangle mesh (glTF or OBJ) with a boundary spec, and get "
        "back the mesh with conformal UVs computed with circle patterns (Kharevych, Springborn, "
        "Schroeder 2006), its statistics and a preview. A disk is one chart; any other mesh (closed, "
        "with holes or handles, several parts, non-manifold) is cut into disk charts packed into "
        "[0,1]^2, unless the spec asks for charts single. Jobs run in the background: "
        "POST /v1/jobs answers 202 with the job's status document and its Location, which the "
        "client polls (Retry-After says how often; ETag and If-None-Match make a poll cheap) until "
        "the state is final, or the client asks to wait with Prefer: wait=N. Jobs and results are "
        "stored durably and survive a restart until limits.result_ttl_s after they end. Errors "
        "are RFC 9457 problem documents (application/problem+json) whose \"code\" names the "
        "cause. Every GET path also answers HEAD. Every response carries X-Request-Id (also "
        "logged) and X-Content-Type-Options: nosniff. When the server is started with bearer "
        "tokens, every operation except the probes and this document needs Authorization: Bearer "
        "<token> (401 otherwise), and a job is visible only to the token that made it (404 for "
        "any other).",
        "license", "name", "MIT", "identifier", "MIT"));
    put(&d, root, "servers", json_pack("[{s:s,s:s}]", "url", "http://127.0.0.1:8080",
                                       "description", "the default listen address"));
    put(&d, root, "security", json_pack("[{s:[]},{}]", "bearerAuth"));
    put(&d, root, "tags", json_pack("[{s:s,s:s},{s:s,s:s}]",
        "name", "jobs", "description", "Parameterization jobs: submit, poll, download, delete.",
        "name", "service", "description", "The server itself: info, probes, metrics, this document."));
    put(&d, root, "paths", paths_section(&d));

    json_t *schemas = json_object();
    put(&d, schemas, "BoundarySpec", cm_spec_schema());
    put(&d, schemas, "StatusDocument", status_schema(&d));
    put(&d, schemas, "JobList", job_list_schema());
    put(&d, schemas, "Stats", stats_schema(&d));
    put(&d, schemas, "AtlasStats", atlas_stats_schema(&d));
    put(&d, schemas, "Problem", problem_schema());
    put(&d, schemas, "Info", info_with_store(&d, info_schema()));
    json_t *components = json_object();
    put(&d, components, "schemas", schemas);
    put(&d, components, "parameters", parameters_section());
    put(&d, components, "headers", headers_section(&d));
    put(&d, components, "responses", responses_section(&d));
    put(&d, components, "securitySchemes", json_pack("{s:{s:s,s:s,s:s}}", "bearerAuth",
        "type", "http", "scheme", "bearer",
        "description", "Needed only when the server was started with a token (then for every "
                       "operation but /healthz, /readyz and /v1/openapi.json)."));
    put(&d, root, "components", components);
    add_request_ids(&d, root);
    if (d.fail) { json_decref(root); return NULL; }
    return root;
}

char *cm_openapi_text(void)
{
    json_t *j = cm_openapi_document();
    if (!j) return NULL;
    char *t = json_dumps(j, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17));
    json_decref(j);
    if (!t) return NULL;
    size_t n = strlen(t);
    char *out = realloc(t, n + 2);
    if (!out) { free(t); return NULL; }
    out[n] = '\n';
    out[n + 1] = 0;
    return out;
}
