/* openapi.h - the OpenAPI 3.1 description of circlemapd's HTTP API, built
 * in C so the daemon can serve it (GET /v1/openapi.json) without reading a
 * file, and so it is made from the same code as the spec's JSON Schema
 * (cm_spec_schema) and the problem codes.
 *
 *   cm_openapi_document()   the document; json_decref
 *   cm_openapi_text()       the document as served; free()
 *
 * api/openapi.json in the repository is cm_openapi_text() committed, for
 * readers and linters (npx @redocly/cli lint api/openapi.json). The unit
 * test tests/unit/test_openapi.c fails when the two differ; to regenerate
 * the file after changing api/openapi.c or api/spec.c, run the test with
 * CM_WRITE_OPENAPI set to the path to write:
 *
 *   CM_WRITE_OPENAPI=$PWD/api/openapi.json build/test_openapi
 */
#ifndef CM_OPENAPI_H
#define CM_OPENAPI_H
#include <jansson.h>

/* The whole document (members in a fixed, readable order). Caller owns the
 * reference; NULL on allocation failure. */
json_t *cm_openapi_document(void);

/* The document as text: two-space indent, members in insertion order,
 * trailing newline; the same bytes on every call. malloc'd, caller frees;
 * NULL on allocation failure. */
char *cm_openapi_text(void);
#endif
