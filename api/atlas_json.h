/* atlas_json.h - the statistics document of a multi-chart atlas (JSON),
 * shared by the CLI and the daemon. A single-chart atlas keeps the
 * one-chart document (stats_json.h). */
#ifndef CM_ATLAS_JSON_H
#define CM_ATLAS_JSON_H
#include <jansson.h>
#include "circlemap_atlas.h"

/* A new JSON object: {"atlas": {...}, "input": {...}, "quality": {...},
 * "packing": {...}, "charts": [...], "times": {...}} (caller owns the
 * reference: json_decref). NULL on allocation failure. */
json_t *cm_atlas_stats_to_json(const cm_atlas *a);

/* The same as text (two-space indent, keys in a fixed order, trailing
 * newline); malloc'd, caller frees. NULL on allocation failure. */
char *cm_atlas_stats_to_json_text(const cm_atlas *a);
#endif
