/* openapi.c - the OpenAPI 3.1 document of circlemapd, built with jansson.
 *
 * The document describes the API, not the server's code: every path, its
 * parameters, request bodies (multipart with "mesh" and "spec" parts, or a
 * raw mesh body with the spec in the query), responses with their schemas
 * and headers, and the problem codes. The boundary spec's schema is
 * cm_spec_schema() itself, so the published schema cannot drift from the
 * parser; the statistics schema follows api/stats_json.c member by member
 * (its table below is what to edit when that file changes).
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

/* ---- schemas -------------------------------------------------------------- */

/* One member of a statistics group: 'i' integer, 'n' number or null (the
 * stats writer sends null for a non-finite value, e.g. QC max over a
 * flipped face), 'c' count that must be >= 0, 'm' the angle QP's method. */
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
    {"ears_split", 'c', "ear triangles split in the output (extra output vertices)"},
};
static const member ST_INTRINSIC[] = {
    {"nondelaunay_edges_input", 'c', "interior edges of the input whose opposite angles sum to more than pi"},
    {"flips", 'c', "intrinsic edge flips (stage 0)"},
    {"flips_skipped", 'c', "flips refused because they would make a loop or a multi-edge"},
    {"splits", 'c', "intrinsic ear splits on straight sides"},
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
    {"theta_min", 'n', "smallest intersection angle theta over all edges, radians"},
    {"theta_max", 'n', "largest intersection angle theta over all edges, radians"},
};
static const member ST_ENERGY[] = {
    {"iterations", 'c', "Newton iterations minimising the circle pattern energy (stage 2), both phases"},
    {"phase1_iterations", 'c', "iterations with merged faces (0 if not used)"},
    {"merged_faces", 'c', "faces merged in phase 1"},
    {"gradient_norm", 'n', "max |dS/drho| at the end, radians"},
    {"roundoff_floor", 'n', "the round-off floor the gradient was judged against"},
};
static const member ST_LAYOUT[] = {
    {"residual", 'n', "max relative edge length mismatch of the planar layout (stage 3)"},
};
static const member ST_REPAIR[] = {
    {"flipped_before", 'c', "flipped UV faces before repair"},
    {"moved_vertices", 'c', "vertices moved by the repair"},
};
static const member ST_QC[] = {
    {"mean", 'n', "area-weighted mean"},
    {"p50", 'n', "area-weighted median"},
    {"p95", 'n', "area-weighted 95th percentile"},
    {"p99", 'n', "area-weighted 99th percentile"},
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
                                "s:{s:s,s:i,s:s},s:{s:[s,s],s:s}},s:[s,s,s,s,s,s]}",
        "type", "object",
        "description", "quality of the map on the input's own faces",
        "properties",
        "qc", GROUP(d, "quasi-conformal distortion sigma_max / sigma_min of the affine map from each "
                       "3D triangle to its UV triangle (1 = conformal)", ST_QC),
        "area", GROUP(d, "area distortion", ST_AREA),
        "flipped_faces", "type", "integer", "minimum", 0, "description", "UV faces with negative orientation",
        "collapsed_faces", "type", "integer", "minimum", 0,
            "description", "UV faces with area <= 1e-14 of the mean",
        "boundary_self_intersections", "type", "integer", "minimum", 0,
            "description", "pairs of UV boundary edges that cross",
        "min_uv_angle_deg", "type", "number", "null", "description", "smallest UV triangle angle, degrees",
        "required", "qc", "area", "flipped_faces", "collapsed_faces", "boundary_self_intersections",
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
        "infeasible, not_converged, canceled, unsupported, out_of_memory, io, internal) or an HTTP "
        "one (bad_request, unauthorized, not_found, method_not_allowed, not_acceptable, "
        "idempotency_conflict, job_not_finished, job_failed, payload_too_large, "
        "unsupported_media_type, queue_full, shutting_down). Clients should branch on \"code\", not "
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

static json_t *status_schema(void)
{
    return json_pack(
        "{s:s,s:s,s:s,s:{s:{s:s,s:s},s:{s:s,s:[s,s,s,s,s],s:s},"
        "s:{s:[s,s],s:[s,s,s,s,s,s,s,n],s:s},s:{s:s,s:i,s:i,s:s},"
        "s:{s:s,s:s,s:s},s:{s:[s,s],s:s,s:s},s:{s:[s,s],s:s,s:s},"
        "s:{s:[{s:s}],s:s},s:{s:[{s:s}],s:s},"
        "s:{s:s,s:s,s:{s:{s:s,s:s},s:{s:s,s:s},s:{s:s,s:s},s:{s:s,s:s}},s:[s]}},"
        "s:[s,s,s,s,s,s,s]}",
        "title", "StatusDocument", "type", "object",
        "description", "The state of one job.",
        "properties",
        "id", "type", "string", "description", "the job's id (opaque)",
        "state", "type", "string", "enum", "queued", "running", "succeeded", "failed", "canceled",
            "description", "queued and running are transient; the others are final",
        "stage", "type", "string", "null",
            "enum", "topology", "intrinsic", "angles", "energy", "layout", "repair", "statistics",
            "description", "the pipeline stage running now (or where it failed); null while queued",
        "progress", "type", "number", "minimum", 0, "maximum", 1,
            "description", "best estimate of the fraction done, 1 when succeeded",
        "created_at", "type", "string", "format", "date-time", "description", "RFC 3339, UTC",
        "started_at", "type", "string", "null", "format", "date-time",
            "description", "RFC 3339, UTC; null while queued",
        "finished_at", "type", "string", "null", "format", "date-time",
            "description", "RFC 3339, UTC; null until the job ends",
        "error", "allOf", "$ref", "#/components/schemas/Problem",
            "description", "when failed (or canceled): why",
        "stats", "allOf", "$ref", "#/components/schemas/Stats", "description", "when succeeded",
        "links", "type", "object", "description", "where to go next (result, stats and preview once succeeded)",
            "properties",
            "self", "type", "string", "format", "uri-reference",
            "result", "type", "string", "format", "uri-reference",
            "stats", "type", "string", "format", "uri-reference",
            "preview", "type", "string", "format", "uri-reference",
            "required", "self",
        "required", "id", "state", "progress", "created_at", "started_at", "finished_at", "links");
}

static json_t *info_schema(void)
{
    return json_pack(
        "{s:s,s:s,s:s,s:{s:{s:s,s:s},s:{s:s,s:s,s:{s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},"
        "s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},s:{s:s,s:i,s:s},s:{s:s,s:i,s:s}},s:[s,s,s,s,s,s]}},"
        "s:[s,s]}",
        "title", "Info", "type", "object",
        "description", "What this server is and what it accepts.",
        "properties",
        "version", "type", "string", "description", "circlemap version",
        "limits", "type", "object", "description", "limits and the queue's current state",
            "properties",
            "max_upload_bytes", "type", "integer", "minimum", 0,
                "description", "largest request body accepted (413 beyond)",
            "max_faces", "type", "integer", "minimum", 0,
                "description", "largest mesh accepted, in faces (422 beyond)",
            "job_time_limit_s", "type", "number", "minimum", 0,
                "description", "a job running longer is canceled, seconds",
            "workers", "type", "integer", "minimum", 1, "description", "jobs run at once",
            "queue_capacity", "type", "integer", "minimum", 0,
                "description", "jobs that may wait; more are refused with 429 or 503",
            "queue_depth", "type", "integer", "minimum", 0, "description", "jobs waiting now",
            "required", "max_upload_bytes", "max_faces", "job_time_limit_s", "workers",
            "queue_capacity", "queue_depth",
        "required", "version", "limits");
}

static json_t *job_list_schema(void)
{
    return json_pack("{s:s,s:s,s:s,s:{s:{s:s,s:{s:s},s:s},s:{s:[s,s],s:s}},s:[s,s]}",
        "title", "JobList", "type", "object",
        "description", "One page of jobs, newest first.",
        "properties",
        "jobs", "type", "array", "items", "$ref", "#/components/schemas/StatusDocument",
            "description", "status documents (without stats: follow links.stats)",
        "next", "type", "string", "null",
            "description", "cursor for the next page (pass as ?cursor=), null on the last page",
        "required", "jobs", "next");
}

/* ---- components: parameters, headers, responses ----------------------------- */

static json_t *headers_section(void)
{
    return json_pack(
        "{s:{s:s,s:{s:s,s:s}},s:{s:s,s:{s:s}},s:{s:s,s:{s:s,s:i}},s:{s:s,s:{s:s}},"
        "s:{s:s,s:{s:s}}}",
        "Location", "description", "the job's URL, /v1/jobs/{id}",
            "schema", "type", "string", "format", "uri-reference",
        "ETag", "description", "entity tag of the status document (changes when it does)",
            "schema", "type", "string",
        "Retry-After", "description", "seconds to wait before asking again",
            "schema", "type", "integer", "minimum", 0,
        "Allow", "description", "the methods this path supports",
            "schema", "type", "string",
        "Preference-Applied", "description", "wait=N when the request's Prefer: wait=N was honoured",
            "schema", "type", "string");
}

static json_t *parameters_section(void)
{
    return json_pack(
        "{s:{s:s,s:s,s:b,s:s,s:{s:s,s:i,s:i}}}",
        "JobId", "name", "id", "in", "path", "required", 1,
            "description", "the job's id, as in its status document",
            "schema", "type", "string", "minLength", 1, "maxLength", 64);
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
        "bad_option, with \"path\"), a bad multipart body or query parameter (bad_request).", NULL));
    put(d, r, "Unauthorized", problem_response(d,
        "The server requires a bearer token and the request had none or a wrong one (unauthorized).",
        json_pack("{s:{s:s,s:{s:s}}}", "WWW-Authenticate", "description", "Bearer",
                  "schema", "type", "string")));
    put(d, r, "NotFound", problem_response(d, "No job with this id (not_found).", NULL));
    put(d, r, "MethodNotAllowed", problem_response(d,
        "The path exists but not with this method (method_not_allowed).",
        json_pack("{s:o}", "Allow", ref("headers", "Allow"))));
    put(d, r, "NotFinished", problem_response(d,
        "The job has no result: still queued or running (job_not_finished, with Retry-After), or "
        "it failed or was canceled (job_failed: see the status document's error).", retry_after()));
    put(d, r, "PayloadTooLarge", problem_response(d,
        "The upload is larger than limits.max_upload_bytes of /v1/info (payload_too_large).", NULL));
    put(d, r, "UnsupportedMediaType", problem_response(d,
        "The body's media type is none of multipart/form-data, model/gltf-binary, model/gltf+json, "
        "model/obj (unsupported_media_type).", NULL));
    put(d, r, "Unprocessable", problem_response(d,
        "The request is well-formed but cannot be processed: the mesh cannot be read or "
        "parameterized, or the spec does not fit the mesh (code: the library status, e.g. "
        "not_a_disk, nonmanifold_edge, infeasible, unsupported; index and line when known).", NULL));
    put(d, r, "TooManyRequests", problem_response(d,
        "The job queue is full (queue_full); try again after Retry-After seconds.", retry_after()));
    put(d, r, "ServiceUnavailable", problem_response(d,
        "The server cannot take the request now: the queue is full or it is shutting down "
        "(queue_full, shutting_down, out_of_memory); try again after Retry-After seconds.", retry_after()));
    return r;
}

/* ---- paths ---------------------------------------------------------------------- */

/* The responses every operation can give besides its own. */
static void common_responses(doc *d, json_t *responses, int authenticated)
{
    if (authenticated) put(d, responses, "401", ref("responses", "Unauthorized"));
    put(d, responses, "405", ref("responses", "MethodNotAllowed"));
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

static json_t *status_headers(doc *d, int with_location)
{
    json_t *h = json_object();
    if (with_location) put(d, h, "Location", ref("headers", "Location"));
    put(d, h, "ETag", ref("headers", "ETag"));
    put(d, h, "Retry-After", ref("headers", "Retry-After"));
    return h;
}

static json_t *post_jobs(doc *d)
{
    json_t *params = json_pack(
        "[{s:s,s:s,s:s,s:{s:s,s:i,s:i}},"
        " {s:s,s:s,s:s,s:{s:s,s:s},s:s},"
        " {s:s,s:s,s:s,s:{s:{s:o}}}]",
        "name", "Idempotency-Key", "in", "header",
            "description", "A client-chosen key. The same key with the same payload (mesh bytes and "
                           "canonical spec) returns the job made the first time; the same key with a "
                           "different payload is refused with 409 (idempotency_conflict).",
            "schema", "type", "string", "minLength", 1, "maxLength", 255,
        "name", "Prefer", "in", "header",
            "description", "wait=N (RFC 7240): hold the response up to N seconds; if the job ends in "
                           "that time the final status document comes with 200, else 202 as usual.",
            "schema", "type", "string", "pattern", "^wait=[0-9]+$", "example", "wait=10",
        "name", "spec", "in", "query",
            "description", "The boundary spec as URL-encoded JSON, with a raw mesh body only (with "
                           "multipart, send the spec as the \"spec\" part). Absent: natural boundary.",
            "content", "application/json", "schema", ref("schemas", "BoundarySpec"));
    json_t *multipart = json_pack(
        "{s:{s:s,s:[s],s:{s:{s:s,s:s,s:s},s:o}},s:{s:{s:s},s:{s:s}}}",
        "schema", "type", "object", "required", "mesh", "properties",
            "mesh", "type", "string", "contentMediaType", "application/octet-stream",
                "description", "the mesh file: .glb, .gltf (buffers embedded as data: URIs) or .obj; "
                               "the format comes from the part's Content-Type, else from the file name's "
                               "extension, else from the content",
            "spec", ref("schemas", "BoundarySpec"),
        "encoding",
            "mesh", "contentType", "model/gltf-binary, model/gltf+json, model/obj, application/octet-stream",
            "spec", "contentType", "application/json");
    json_t *body = json_pack(
        "{s:s,s:b,s:{s:o,s:{s:{s:s,s:s}},s:{s:{s:s,s:s}},s:{s:{s:s,s:s}}}}",
        "description", "The mesh and the boundary spec: multipart/form-data with parts \"mesh\" and "
                       "\"spec\", or the mesh alone as the body with the spec in the query.",
        "required", 1,
        "content",
            "multipart/form-data", multipart,
            "model/gltf-binary", "schema", "type", "string", "contentMediaType", "model/gltf-binary",
            "model/gltf+json", "schema", "type", "string", "contentMediaType", "model/gltf+json",
            "model/obj", "schema", "type", "string", "contentMediaType", "model/obj");
    json_t *ok_headers = status_headers(d, 1);
    put(d, ok_headers, "Preference-Applied", ref("headers", "Preference-Applied"));
    json_t *responses = json_pack("{s:{s:s,s:o,s:{s:{s:o}}},s:{s:s,s:o,s:{s:{s:o}}}}",
        "200", "description", "With Prefer: wait=N, the job ended within N seconds: its final status "
                              "document (succeeded, failed or canceled).",
            "headers", ok_headers,
            "content", "application/json", "schema", ref("schemas", "StatusDocument"),
        "202", "description", "The job is queued (or, for a repeated Idempotency-Key, the existing "
                              "job): its status document.",
            "headers", status_headers(d, 1),
            "content", "application/json", "schema", ref("schemas", "StatusDocument"));
    put(d, responses, "400", ref("responses", "BadRequest"));
    put(d, responses, "409", problem_response(d,
        "The Idempotency-Key was used before with a different payload (idempotency_conflict).", NULL));
    put(d, responses, "413", ref("responses", "PayloadTooLarge"));
    put(d, responses, "415", ref("responses", "UnsupportedMediaType"));
    put(d, responses, "422", ref("responses", "Unprocessable"));
    put(d, responses, "429", ref("responses", "TooManyRequests"));
    put(d, responses, "503", ref("responses", "ServiceUnavailable"));
    json_t *op = operation(d, "createJob", "jobs", "Submit a mesh to parameterize",
        "Queues a job that computes a conformal UV map of the uploaded disk-topology mesh with the "
        "boundary given by the spec. The spec is checked now (400 with the JSON path of the first "
        "problem); the mesh is read and checked when the job runs, so mesh errors appear in the "
        "status document's error (state failed). Poll the Location, or use Prefer: wait=N.",
        params, body, responses, 1);
    return op;
}

static json_t *list_jobs(doc *d)
{
    json_t *params = json_pack("[{s:s,s:s,s:s,s:{s:s,s:i,s:i,s:i}},{s:s,s:s,s:s,s:{s:s}}]",
        "name", "limit", "in", "query", "description", "jobs per page",
            "schema", "type", "integer", "minimum", 1, "maximum", 100, "default", 20,
        "name", "cursor", "in", "query", "description", "the \"next\" of the previous page",
            "schema", "type", "string");
    json_t *responses = json_pack("{s:o}", "200", json_body("A page of jobs, newest first.", "JobList"));
    put(d, responses, "400", ref("responses", "BadRequest"));
    return operation(d, "listJobs", "jobs", "List jobs",
        "The jobs the server knows, newest first, a page at a time.", params, NULL, responses, 1);
}

static json_t *get_job(doc *d)
{
    json_t *ok = json_body("The status document. Retry-After is sent while the job is queued or running.",
                           "StatusDocument");
    put(d, ok, "headers", status_headers(d, 0));
    json_t *responses = json_pack("{s:o,s:{s:s,s:{s:o}}}", "200", ok,
        "304", "description", "Not modified: the ETag matches If-None-Match.",
            "headers", "ETag", ref("headers", "ETag"));
    put(d, responses, "404", ref("responses", "NotFound"));
    json_t *params = json_pack("[{s:s,s:s,s:s,s:{s:s}}]", "name", "If-None-Match", "in", "header",
        "description", "an ETag from an earlier response: 304 if unchanged", "schema", "type", "string");
    return operation(d, "getJob", "jobs", "Get a job's status",
        "The job's state, stage and progress; its error when failed; its statistics when succeeded.",
        params, NULL, responses, 1);
}

static json_t *delete_job(doc *d)
{
    json_t *responses = json_pack("{s:{s:s}}", "204",
        "description", "The job was canceled if it was queued or running, and deleted with its result.");
    put(d, responses, "404", ref("responses", "NotFound"));
    return operation(d, "deleteJob", "jobs", "Cancel and delete a job",
        "Cancels the job if it has not ended, then forgets it: later requests for it give 404.",
        NULL, NULL, responses, 1);
}

static json_t *get_result(doc *d)
{
    json_t *params = json_pack("[{s:s,s:s,s:s,s:{s:s,s:[s,s,s]}}]",
        "name", "format", "in", "query",
        "description", "the format to return; default: the spec's output, else the input's format. "
                       "A glTF input can be returned as any of the three; an OBJ input as obj only "
                       "(422, unsupported, for glb or gltf).",
        "schema", "type", "string", "enum", "glb", "gltf", "obj");
    json_t *responses = json_pack(
        "{s:{s:s,s:{s:{s:s,s:{s:s}}},s:{s:{s:{s:s,s:s}},s:{s:{s:s,s:s}},s:{s:{s:s,s:s}}}}}",
        "200", "description", "The input mesh with its UVs: glTF with TEXCOORD_0 added to the chosen "
                              "primitive (everything else kept), or OBJ with one vt per vertex.",
            "headers", "Content-Disposition", "description", "attachment; filename=\"<id>.<format>\"",
                "schema", "type", "string",
            "content",
                "model/gltf-binary", "schema", "type", "string", "contentMediaType", "model/gltf-binary",
                "model/gltf+json", "schema", "type", "string", "contentMediaType", "model/gltf+json",
                "model/obj", "schema", "type", "string", "contentMediaType", "model/obj");
    put(d, responses, "400", ref("responses", "BadRequest"));
    put(d, responses, "404", ref("responses", "NotFound"));
    put(d, responses, "409", ref("responses", "NotFinished"));
    put(d, responses, "422", ref("responses", "Unprocessable"));
    return operation(d, "getJobResult", "jobs", "Download the mesh with UVs",
        "The result of a succeeded job.", params, NULL, responses, 1);
}

static json_t *get_stats(doc *d)
{
    json_t *responses = json_pack("{s:o}", "200", json_body("The statistics document.", "Stats"));
    put(d, responses, "404", ref("responses", "NotFound"));
    put(d, responses, "409", ref("responses", "NotFinished"));
    return operation(d, "getJobStats", "jobs", "Get a job's statistics",
        "Distortion, solver residuals, iteration counts and times of a succeeded job.",
        NULL, NULL, responses, 1);
}

static json_t *get_preview(doc *d)
{
    json_t *responses = json_pack("{s:{s:s,s:{s:{s:{s:s}}}}}",
        "200", "description", "An SVG drawing of the UV layout, faces coloured by quasi-conformal "
                              "distortion, with a legend.",
            "content", "image/svg+xml", "schema", "type", "string");
    put(d, responses, "404", ref("responses", "NotFound"));
    put(d, responses, "409", ref("responses", "NotFinished"));
    return operation(d, "getJobPreview", "jobs", "Get a picture of the UV layout",
        "A preview of a succeeded job's UV map.", NULL, NULL, responses, 1);
}

static json_t *text_response(const char *description, const char *example)
{
    return json_pack("{s:s,s:{s:{s:{s:s},s:s}}}", "description", description,
                     "content", "text/plain", "schema", "type", "string", "example", example);
}

static json_t *paths_section(doc *d)
{
    json_t *p = json_object();
    json_t *jobs = json_object();
    put(d, jobs, "get", list_jobs(d));
    put(d, jobs, "post", post_jobs(d));
    put(d, p, "/v1/jobs", jobs);

    json_t *job = json_pack("{s:[o]}", "parameters", ref("parameters", "JobId"));
    put(d, job, "get", get_job(d));
    put(d, job, "delete", delete_job(d));
    put(d, p, "/v1/jobs/{id}", job);

    json_t *res = json_pack("{s:[o]}", "parameters", ref("parameters", "JobId"));
    put(d, res, "get", get_result(d));
    put(d, p, "/v1/jobs/{id}/result", res);

    json_t *st = json_pack("{s:[o]}", "parameters", ref("parameters", "JobId"));
    put(d, st, "get", get_stats(d));
    put(d, p, "/v1/jobs/{id}/stats", st);

    json_t *pv = json_pack("{s:[o]}", "parameters", ref("parameters", "JobId"));
    put(d, pv, "get", get_preview(d));
    put(d, p, "/v1/jobs/{id}/preview.svg", pv);

    put(d, p, "/v1/info", json_pack("{s:o}", "get", operation(d, "getInfo", "service",
        "Get the server's version and limits", "Version, limits and the queue's state.", NULL, NULL,
        json_pack("{s:o}", "200", json_body("The info document.", "Info")), 1)));

    put(d, p, "/v1/openapi.json", json_pack("{s:o}", "get", operation(d, "getOpenApi", "service",
        "Get this document", "The OpenAPI 3.1 description of the API.", NULL, NULL,
        json_pack("{s:{s:s,s:{s:{s:{s:s}}}}}", "200", "description", "This document.",
                  "content", "application/json", "schema", "type", "object"), 0)));

    put(d, p, "/healthz", json_pack("{s:o}", "get", operation(d, "getHealth", "service",
        "Liveness probe", "200 while the process serves requests.", NULL, NULL,
        json_pack("{s:o}", "200", text_response("Alive.", "ok\n")), 0)));

    json_t *ready = json_pack("{s:o}", "200", text_response("Ready to accept jobs.", "ready\n"));
    put(d, ready, "503", ref("responses", "ServiceUnavailable"));
    put(d, p, "/readyz", json_pack("{s:o}", "get", operation(d, "getReadiness", "service",
        "Readiness probe", "200 when a POST /v1/jobs would be accepted now; 503 when the queue is "
        "full or the server is shutting down.", NULL, NULL, ready, 0)));

    put(d, p, "/metrics", json_pack("{s:o}", "get", operation(d, "getMetrics", "service",
        "Prometheus metrics", "Counters and gauges in the Prometheus text exposition format "
        "(Content-Type text/plain; version=0.0.4): requests by status, jobs by final state, queue "
        "depth, job durations.", NULL, NULL,
        json_pack("{s:o}", "200", text_response("Metrics.", "circlemap_queue_depth 0\n")), 1)));
    return p;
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
        "HTTP API of circlemapd: upload a disk-topology triangle mesh (glTF or OBJ) with a boundary "
        "spec, and get back the mesh with conformal UVs computed with circle patterns (Kharevych, "
        "Springborn, Schroeder 2006), its statistics and a preview. Jobs run in the background: "
        "POST /v1/jobs answers 202 with the job's status document and its Location, which the "
        "client polls (Retry-After says how often) until the state is final. Errors are RFC 9457 "
        "problem documents (application/problem+json) whose \"code\" names the cause. When the "
        "server is started with a bearer token, every operation except the probes and this "
        "document needs Authorization: Bearer <token>.",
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
    put(&d, schemas, "StatusDocument", status_schema());
    put(&d, schemas, "JobList", job_list_schema());
    put(&d, schemas, "Stats", stats_schema(&d));
    put(&d, schemas, "Problem", problem_schema());
    put(&d, schemas, "Info", info_schema());
    json_t *components = json_object();
    put(&d, components, "schemas", schemas);
    put(&d, components, "parameters", parameters_section());
    put(&d, components, "headers", headers_section());
    put(&d, components, "responses", responses_section(&d));
    put(&d, components, "securitySchemes", json_pack("{s:{s:s,s:s,s:s}}", "bearerAuth",
        "type", "http", "scheme", "bearer",
        "description", "Needed only when the server was started with a token (then for every "
                       "operation but /healthz, /readyz and /v1/openapi.json)."));
    put(&d, root, "components", components);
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
