/* spec.h - the JSON boundary specification of a job (jansson), the same
 * choices as the CLI. Example:
 *
 *   {"boundary": "polygon",
 *    "corners": [{"vertex": 12, "turning": 90}, {"point": [0.1, 0.2, 0.3], "turning": 90}, ...],
 *    "center": {"vertex": 5},            (disk)
 *    "kappa": [{"vertex": 3, "value": 0.5}, ...],   (curvature, radians)
 *    "triangulation": "intrinsic" | "input",
 *    "normalize": true,
 *    "weld": true,                       (OBJ: default false; glTF: default true)
 *    "gltf": {"mesh": 0, "primitive": 0},
 *    "output": "glb" | "gltf" | "obj",   (default: the input's format)
 *    "keep_folded": false,               (true: a folded map is returned, not CM_ERR_FOLDED)
 *    "solver": {"unweighted": false,     (CLI --unweighted)
 *               "angle_margin": 1e-3,    (radians, in (0, pi/6); omitted: the solver's default)
 *               "theta_margin": 1e-4},   (radians, in (0, pi/2); omitted: the solver's default)
 *    "charts": "auto" | "single",        (CLI --charts; default auto: any mesh, cut into
 *                                         disk charts when it is not a disk whose map is good)
 *    "chart_bounds": {"qc_mean": 1.05,   (>= 1, CLI --max-qc-mean)
 *                     "qc_p99": 1.3,     (>= 1, CLI --max-qc)
 *                     "area_log2_p1": -2},  (< 0, CLI --min-area)
 *    "atlas": {"resolution": 1024,       (texels per side, 16..8192, CLI --resolution)
 *              "padding": 2,             (texels, in (0, 1e6], CLI --padding)
 *              "rotation": "free",       (free | quarter | none, CLI --rotation)
 *              "texel_density": 100,     (texels per 3D unit, > 0, CLI --texel-density)
 *              "max_pages": 1}}          (1..1024, only with texel_density, CLI --max-pages)
 *
 * No spec, or {}, means natural boundary with the defaults. Unknown fields
 * and wrong types are refused with the field's JSON path ("$.corners[2].turning").
 * "chart_bounds" and "atlas" are refused with "charts": "single" or a
 * boundary other than natural, which always make one chart.
 */
#ifndef CM_SPEC_H
#define CM_SPEC_H
#include <jansson.h>
#include "circlemap.h"
#include "circlemap_atlas.h"

typedef struct cm_spec {
    /* The run's options for cm_atlas_build: charts, bounds and packing in
     * atlas, the one-chart choices in atlas.map. options is atlas.map under
     * its older name (the same storage, an anonymous union: map is the first
     * member of cm_atlas_options), for code that needs only the one-chart
     * choices, e.g. the memory estimate. Zero means the default in both, as
     * the library's option structs say. corners point into the spec's own
     * array. */
    union {
        cm_atlas_options atlas;
        cm_options options;
    };
    cm_corner *corners;      /* owned */
    int weld;                /* -1 default for the format, 0 no, 1 yes */
    int has_primitive;
    int mesh_index, primitive_index;
    int gltf_group;          /* cm_gltf_grouping: how a scene's primitives share squares */
    int texcoord;            /* the glTF set the UVs go to (0: TEXCOORD_0, older sets move up) */
    char output[8];          /* "" default, or "glb", "gltf", "obj" */
} cm_spec;

/* Parse text (len bytes, not necessarily NUL-terminated; len 0 or only
 * whitespace means {}). On error returns CM_ERR_BAD_OPTION (or CM_ERR_PARSE
 * for malformed JSON, with err->line the line and the column in the
 * message; CM_ERR_NOMEM) with err->message starting with the JSON path and
 * ": " ("$.corners[2].turning: expected a number, got a string"); err->index
 * is the position in "corners"/"kappa" for errors inside one, else -1.
 * Checked here besides types: polygon turning angles sum to 360 degrees,
 * curvatures to 2 pi (1e-9 rad, as core/disk/boundary.c), a rectangle has 0 or
 * 4 corners, a vertex index is named once, the margins are in the ranges
 * core/solve/angles.c accepts, the chart bounds and the atlas's resolution
 * and padding in the CLI's ranges, and "chart_bounds" / "atlas" only with
 * charts auto and the natural boundary. Caller frees with cm_spec_free. */
cm_status cm_spec_parse(const char *text, size_t len, cm_spec **out, cm_error *err);
void cm_spec_free(cm_spec *s); /* accepts NULL */

/* The spec as canonical JSON (for job records and idempotency checks):
 * members in sorted order, defaults explicit ("boundary", "normalize",
 * "triangulation" always; a rectangle corner's "turning": 90), members the
 * boundary kind does not use left out, "weld", "gltf", "output" only
 * when given (their defaults depend on the upload's format), "keep_folded",
 * the "solver" members, "charts" and the "chart_bounds" and "atlas" members
 * only when not the default (so canonical texts from before they existed
 * stay the same, and with them job records and Idempotency-Key hashes; a
 * margin, bound, resolution or padding given equal to the library's
 * default still differs from none, since the spec does not restate the
 * library's defaults). Two specs that
 * mean the same give the same document, and the document parses back to
 * itself. Caller owns the reference; NULL on allocation failure. */
json_t *cm_spec_to_json(const cm_spec *s);

/* cm_spec_to_json as compact text with sorted keys (malloc'd, caller frees;
 * NULL on allocation failure): compare or hash it for Idempotency-Key. */
char *cm_spec_canonical_text(const cm_spec *s);

/* The JSON Schema of the spec (draft 2020-12 subset usable in OpenAPI 3.1;
 * the sums above are stated in descriptions, not in the schema). Caller
 * owns the reference. */
json_t *cm_spec_schema(void);
#endif
