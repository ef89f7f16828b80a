/* stats_json.h - the statistics document (JSON), shared by the CLI and the
 * daemon. */
#ifndef CM_STATS_JSON_H
#define CM_STATS_JSON_H
#include <jansson.h>
#include "circlemap.h"

/* A new JSON object describing st (caller owns the reference: json_decref).
 * NULL on allocation failure. */
json_t *cm_stats_to_json(const cm_stats *st);

/* The same as text (two-space indent, keys in a fixed order, trailing
 * newline); malloc'd, caller frees. NULL on allocation failure. */
char *cm_stats_to_json_text(const cm_stats *st);

/* j as text (two-space indent, keys in their order, reals with 12
 * digits, a trailing newline); malloc'd, caller frees; NULL on allocation
 * failure. Takes j's reference (it is released). */
char *cm_json_document_text(json_t *j);

/* A JSON error object {"status": name, "message": ..., "index": ..,
 * "line": ..} for err. Caller owns the reference. */
json_t *cm_error_to_json(const cm_error *err);
#endif
