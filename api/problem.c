/* problem.c - RFC 9457 problem documents for the daemon's error responses,
 * and the mapping from cm_status to HTTP status.
 *
 * The "type" of a problem names its code with a tag: URI (RFC 4151), which
 * RFC 9457 section 3.1.1 suggests for types that are not meant to be
 * dereferenced: the daemon serves no documentation pages, and the codes are
 * documented in its OpenAPI document instead. The "title" is fixed per
 * code, as the RFC wants ("SHOULD NOT change from occurrence to
 * occurrence"); what changed this time goes in "detail".
 */
#include "problem.h"
#include <stdlib.h>
#include <string.h>

#define CM_PROBLEM_TYPE_PREFIX "tag:circlemap,2025:problem/"

typedef struct code_title {
    const char *code;
    const char *title;
} code_title;

/* cm_status names (error.c) and the daemon's own HTTP-level codes. */
static const code_title TITLES[] = {
    {"out_of_memory", "Out of memory"},
    {"io", "Input/output error"},
    {"parse", "Malformed input"},
    {"empty", "Empty mesh"},
    {"index_out_of_range", "Index out of range"},
    {"nonfinite_coordinate", "Non-finite coordinate"},
    {"degenerate_face", "Degenerate face"},
    {"nonmanifold_edge", "Non-manifold edge"},
    {"nonmanifold_vertex", "Non-manifold vertex"},
    {"inconsistent_orientation", "Inconsistent face orientation"},
    {"several_components", "Mesh has several connected components"},
    {"several_boundary_loops", "Mesh has several boundary loops"},
    {"closed_surface", "Mesh is a closed surface"},
    {"not_a_disk", "Mesh is not a topological disk"},
    {"bad_option", "Invalid option"},
    {"infeasible", "Boundary data admit no circle pattern"},
    {"not_converged", "Solver did not converge"},
    {"folded", "The map folds"},
    {"canceled", "Job was canceled"},
    {"unsupported", "Unsupported input"},
    {"internal", "Internal error"},
    {"bad_request", "Malformed request"},
    {"unauthorized", "Missing or invalid bearer token"},
    {"not_found", "No such resource"},
    {"method_not_allowed", "Method not allowed"},
    {"not_acceptable", "Not acceptable"},
    {"idempotency_conflict", "Idempotency key reused with a different request"},
    {"job_not_finished", "Job has not finished"},
    {"job_failed", "Job did not succeed"},
    {"payload_too_large", "Upload too large"},
    {"unsupported_media_type", "Unsupported media type"},
    {"queue_full", "Job queue is full"},
    {"shutting_down", "Server is shutting down"},
    {"insufficient_storage", "Not enough storage space"},
    {"uri_too_long", "Request target too long"},
    {"header_too_large", "Request head too large"},
    {"http_version_not_supported", "HTTP version not supported"},
    {"not_implemented", "Not implemented"},
    {"request_timeout", "Request head or body too slow"},
    {"uploads_in_flight", "Too many bytes of uploads in flight"},
    {"too_large", "Job needs more memory than this server may use"},
};

const char *cm_problem_title(const char *code)
{
    if (!code) return NULL;
    for (size_t i = 0; i < sizeof TITLES / sizeof TITLES[0]; i++)
        if (!strcmp(TITLES[i].code, code)) return TITLES[i].title;
    return NULL;
}

const char *cm_http_reason(int s)
{
    switch (s) {
    case 200: return "OK";
    case 202: return "Accepted";
    case 204: return "No Content";
    case 304: return "Not Modified";
    case 400: return "Bad Request";
    case 401: return "Unauthorized";
    case 403: return "Forbidden";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    case 406: return "Not Acceptable";
    case 409: return "Conflict";
    case 410: return "Gone";
    case 411: return "Length Required";
    case 408: return "Request Timeout";
    case 413: return "Content Too Large";
    case 414: return "URI Too Long";
    case 415: return "Unsupported Media Type";
    case 422: return "Unprocessable Content";
    case 429: return "Too Many Requests";
    case 431: return "Request Header Fields Too Large";
    case 500: return "Internal Server Error";
    case 501: return "Not Implemented";
    case 503: return "Service Unavailable";
    case 505: return "HTTP Version Not Supported";
    case 507: return "Insufficient Storage";
    }
    return "Unknown";
}

int cm_http_status_for(cm_status s)
{
    switch (s) {
    case CM_OK: return 200;
    case CM_ERR_NOMEM: return 503; /* may pass: the client can retry */
    case CM_ERR_IO: return 500;
    case CM_ERR_PARSE:             /* of the mesh: the upload was well-formed HTTP */
    case CM_ERR_EMPTY:
    case CM_ERR_INDEX_RANGE:
    case CM_ERR_NONFINITE:
    case CM_ERR_DEGENERATE_FACE:
    case CM_ERR_NONMANIFOLD_EDGE:
    case CM_ERR_NONMANIFOLD_VERTEX:
    case CM_ERR_ORIENTATION:
    case CM_ERR_COMPONENTS:
    case CM_ERR_BOUNDARY_LOOPS:
    case CM_ERR_CLOSED:
    case CM_ERR_NOT_DISK:
    case CM_ERR_BAD_OPTION:        /* resolved against the mesh: a corner not on the boundary */
    case CM_ERR_INFEASIBLE:
    case CM_ERR_NOT_CONVERGED:
    case CM_ERR_UNSUPPORTED:
    case CM_ERR_FOLDED:
        return 422;
    case CM_ERR_CANCELED: return 409;
    case CM_ERR_INTERNAL: return 500;
    case CM_ERR_NO_SPACE: return 507; /* may pass: the client can retry once space is freed */
    }
    return 500;
}

int cm_http_status_for_spec(cm_status s)
{
    if (s == CM_ERR_PARSE || s == CM_ERR_BAD_OPTION) return 400;
    return cm_http_status_for(s);
}

/* A JSON string of s. Messages may hold bytes that are not UTF-8 (a mesh
 * parser quoting its input, or a message cut at its buffer's end inside a
 * character), which json_string refuses: then every non-ASCII byte becomes
 * '?', so the rest of the message is still sent. */
static json_t *utf8_string(const char *s)
{
    json_t *j = json_string(s);
    if (j) return j;
    size_t n = strlen(s);
    char *c = malloc(n + 1);
    if (!c) return NULL;
    for (size_t i = 0; i <= n; i++) c[i] = ((unsigned char)s[i] >= 0x80) ? '?' : s[i];
    j = json_string(c);
    free(c);
    return j;
}

json_t *cm_problem_new(int http_status, const char *code, const char *detail)
{
    const char *title = cm_problem_title(code);
    json_t *p = json_object();
    if (!p) return NULL;
    int fail = 0;
    if (code) {
        size_t n = strlen(CM_PROBLEM_TYPE_PREFIX) + strlen(code) + 1;
        char *type = malloc(n);
        if (!type) { json_decref(p); return NULL; }
        memcpy(type, CM_PROBLEM_TYPE_PREFIX, sizeof CM_PROBLEM_TYPE_PREFIX - 1);
        memcpy(type + sizeof CM_PROBLEM_TYPE_PREFIX - 1, code, strlen(code) + 1);
        fail |= json_object_set_new(p, "type", json_string(type));
        free(type);
    } else {
        fail |= json_object_set_new(p, "type", json_string("about:blank"));
    }
    /* an unknown code still gets a title: the status's reason phrase */
    fail |= json_object_set_new(p, "title", json_string(title ? title : cm_http_reason(http_status)));
    fail |= json_object_set_new(p, "status", json_integer(http_status));
    if (detail) fail |= json_object_set_new(p, "detail", utf8_string(detail));
    if (code) fail |= json_object_set_new(p, "code", json_string(code));
    if (fail) { json_decref(p); return NULL; }
    return p;
}

int cm_problem_set_instance(json_t *p, const char *instance)
{
    if (!p || !instance) return -1;
    return json_object_set_new(p, "instance", utf8_string(instance));
}

int cm_problem_set_index(json_t *p, int64_t index)
{
    if (!p) return -1;
    return json_object_set_new(p, "index", json_integer((json_int_t)index));
}

int cm_problem_set_line(json_t *p, int64_t line)
{
    if (!p) return -1;
    return json_object_set_new(p, "line", json_integer((json_int_t)line));
}

int cm_problem_set_path(json_t *p, const char *path)
{
    if (!p || !path) return -1;
    return json_object_set_new(p, "path", utf8_string(path));
}

static int ident_char(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}

/* Length of the JSON path that msg starts with, if it is followed by ": ",
 * else 0. The grammar is what spec.c writes: "$" then any of .name, [N],
 * ["escaped name"]. */
static size_t path_prefix(const char *msg)
{
    size_t i = 0;
    if (msg[i++] != '$') return 0;
    for (;;) {
        if (msg[i] == '.') {
            size_t j = ++i;
            while (ident_char(msg[i])) i++;
            if (i == j) return 0;
        } else if (msg[i] == '[' && msg[i + 1] == '"') {
            i += 2;
            while (msg[i] && msg[i] != '"') i += (msg[i] == '\\' && msg[i + 1]) ? 2 : 1;
            if (msg[i] != '"' || msg[i + 1] != ']') return 0;
            i += 2;
        } else if (msg[i] == '[') {
            size_t j = ++i;
            while (msg[i] >= '0' && msg[i] <= '9') i++;
            if (i == j || msg[i] != ']') return 0;
            i++;
        } else {
            break;
        }
    }
    return (msg[i] == ':' && msg[i + 1] == ' ') ? i : 0;
}

json_t *cm_problem_from_error(const cm_error *err, int http_status)
{
    if (!err) return NULL;
    if (http_status == 0) http_status = cm_http_status_for(err->status);
    char msg[sizeof err->message + 1];
    memcpy(msg, err->message, sizeof err->message);
    msg[sizeof err->message] = 0; /* be safe with an unterminated message */
    json_t *p = cm_problem_new(http_status, cm_status_name(err->status), msg[0] ? msg : NULL);
    if (!p) return NULL;
    int fail = 0;
    if (err->index >= 0) fail |= cm_problem_set_index(p, err->index);
    if (err->line > 0) fail |= cm_problem_set_line(p, err->line);
    size_t n = path_prefix(msg);
    if (n) {
        msg[n] = 0;
        fail |= cm_problem_set_path(p, msg);
    }
    if (fail) { json_decref(p); return NULL; }
    return p;
}

char *cm_problem_text(const json_t *p)
{
    if (!p) return NULL;
    char *t = json_dumps(p, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
    if (!t) return NULL;
    size_t n = strlen(t);
    char *out = realloc(t, n + 2);
    if (!out) { free(t); return NULL; }
    out[n] = '\n';
    out[n + 1] = 0;
    return out;
}
