/* problem.h - error documents of the daemon: application/problem+json
 * (RFC 9457 "Problem Details for HTTP APIs").
 *
 *   cm_problem_new(status, code, detail)     a new problem object; json_decref
 *   cm_problem_from_error(err, status)       one from a cm_error; json_decref
 *   cm_problem_set_instance / _index / _line / _path   add members
 *   cm_problem_text(p)                       the body to send; free()
 *   cm_http_status_for(s), cm_http_status_for_spec(s)  which HTTP status
 *
 * A problem object has the RFC 9457 members "type" (a tag: URI naming the
 * code, "tag:circlemap,2025:problem/<code>", not meant to be dereferenced),
 * "title" (fixed per code), "status" (the HTTP status), "detail" (this
 * occurrence, e.g. the cm_error message), "instance" (when set: the request
 * path or job URL), and the extension members "code" (a cm_status_name or
 * one of the HTTP-level codes below), "index", "line" (for mesh and spec
 * errors, when known) and "path" (the JSON path of the offending value of a
 * boundary spec).
 *
 * HTTP-level codes: bad_request (400), unauthorized (401), not_found (404),
 * method_not_allowed (405), not_acceptable (406), idempotency_conflict
 * (409), job_not_finished (409), job_failed (409), payload_too_large (413),
 * unsupported_media_type (415), queue_full (429 or 503), shutting_down
 * (503), internal (500), too_large (422), uploads_in_flight (503),
 * insufficient_storage (507), and those of a refused request head:
 * request_timeout (408), uri_too_long (414), header_too_large (431),
 * not_implemented (501), http_version_not_supported (505).
 */
#ifndef CM_PROBLEM_H
#define CM_PROBLEM_H
#include <jansson.h>
#include "circlemap.h"

/* The media type to send a problem with. */
#define CM_PROBLEM_MEDIA_TYPE "application/problem+json"

/* A new problem object {type, title, status, detail, code}. code NULL means
 * none: type "about:blank" and title the HTTP reason phrase, as RFC 9457
 * says. detail may be NULL (then left out). Caller owns the reference;
 * NULL on allocation failure. */
json_t *cm_problem_new(int http_status, const char *code, const char *detail);

/* One for a failed call: code cm_status_name(err->status), detail the
 * message, index (when >= 0), line (when > 0), and path when the message
 * starts with a JSON path ("$.corners[2]: ..."), as cm_spec_parse writes.
 * http_status 0 means cm_http_status_for(err->status). */
json_t *cm_problem_from_error(const cm_error *err, int http_status);

/* Add or replace a member; return 0, or -1 on allocation failure or a NULL
 * problem. */
int cm_problem_set_instance(json_t *problem, const char *instance);
int cm_problem_set_index(json_t *problem, int64_t index);
int cm_problem_set_line(json_t *problem, int64_t line);
int cm_problem_set_path(json_t *problem, const char *path);

/* The body: two-space indented JSON, members in insertion order, trailing
 * newline. malloc'd, caller frees; NULL on allocation failure. */
char *cm_problem_text(const json_t *problem);

/* The HTTP status for a failed job or an upload the server parsed: 422 for
 * a mesh or options that cannot be parameterized (parse errors of the mesh,
 * topology, degenerate or non-finite input, bad options, infeasible
 * boundary data, no convergence, unsupported content), 409 for canceled,
 * 503 for out of memory, 507 for a full disk (CM_ERR_NO_SPACE, code
 * insufficient_storage), 500 for I/O and internal errors, 200 for CM_OK.
 *
 * The caller knows where an error came from: for the boundary spec of a
 * request use cm_http_status_for_spec instead, which gives 400 for
 * CM_ERR_PARSE and CM_ERR_BAD_OPTION (a malformed request, not an
 * unprocessable mesh) and otherwise the same as cm_http_status_for. */
int cm_http_status_for(cm_status s);
int cm_http_status_for_spec(cm_status s);

/* The fixed title for a code (cm_status_name or HTTP-level), or NULL if the
 * code is not known. */
const char *cm_problem_title(const char *code);

/* The reason phrase of an HTTP status ("Unprocessable Content"), or
 * "Unknown" for one not used by the daemon. */
const char *cm_http_reason(int http_status);
#endif
