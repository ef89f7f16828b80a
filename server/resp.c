/* resp.c - building responses for the route handlers (see routes.h): JSON
 * documents, problem documents, owned buffers and extra headers. Kept apart
 * from http.c so that the handlers never need the HTTP library. */
#include "routes.h"
#include "problem.h"
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *ROUTE_NAMES[SRV_ROUTE_COUNT] = {
    "/v1/jobs", "/v1/jobs/{id}", "/v1/jobs/{id}/result", "/v1/jobs/{id}/stats",
    "/v1/jobs/{id}/preview.svg", "/v1/info", "/v1/openapi.json", "/healthz", "/readyz",
    "/metrics", "other",
};

const char *srv_route_name(srv_route r)
{
    return (r >= 0 && r < SRV_ROUTE_COUNT) ? ROUTE_NAMES[r] : "other";
}

void srv_resp_header(srv_resp *r, const char *name, const char *fmt, ...)
{
    if (r->nheaders >= SRV_RESP_MAX_HEADERS) return;
    int i = r->nheaders++;
    snprintf(r->headers[i].name, sizeof r->headers[i].name, "%s", name);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->headers[i].value, sizeof r->headers[i].value, fmt, ap);
    va_end(ap);
}

void srv_resp_clear(srv_resp *r)
{
    free(r->body);
    r->body = NULL;
    r->len = 0;
}

void srv_resp_take(srv_resp *r, int status, const char *content_type, char *body, size_t len)
{
    srv_resp_clear(r);
    r->status = status;
    r->content_type = content_type;
    r->body = body;
    r->len = len;
}

/* The last resort when even a problem document cannot be built. */
static void nomem(srv_resp *r)
{
    static const char T[] = "{\"type\":\"about:blank\",\"title\":\"Internal Server Error\",\"status\":500,\"code\":\"out_of_memory\"}\n";
    char *b = malloc(sizeof T);
    if (b) memcpy(b, T, sizeof T);
    srv_resp_take(r, 500, CM_PROBLEM_MEDIA_TYPE, b, b ? sizeof T - 1 : 0);
}

void srv_resp_json(srv_resp *r, int status, json_t *doc)
{
    char *text = doc ? json_dumps(doc, JSON_INDENT(2) | JSON_PRESERVE_ORDER) : NULL;
    json_decref(doc);
    if (!text) {
        nomem(r);
        return;
    }
    size_t n = strlen(text);
    char *b = realloc(text, n + 2);
    if (!b) {
        free(text);
        nomem(r);
        return;
    }
    b[n] = '\n';
    b[n + 1] = 0;
    srv_resp_take(r, status, "application/json", b, n + 1);
}

void srv_resp_problem_doc(srv_resp *r, const srv_req *q, json_t *p)
{
    if (!p) {
        nomem(r);
        return;
    }
    if (q && q->path && !json_object_get(p, "instance")) cm_problem_set_instance(p, q->path);
    json_t *st = json_object_get(p, "status");
    int status = json_is_integer(st) ? (int)json_integer_value(st) : 500;
    char *text = cm_problem_text(p);
    json_decref(p);
    if (!text) {
        nomem(r);
        return;
    }
    srv_resp_take(r, status, CM_PROBLEM_MEDIA_TYPE, text, strlen(text));
}

void srv_resp_problem(srv_resp *r, const srv_req *q, int status, const char *code, const char *fmt, ...)
{
    char detail[1024];
    detail[0] = 0;
    if (fmt) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(detail, sizeof detail, fmt, ap);
        va_end(ap);
    }
    srv_resp_problem_doc(r, q, cm_problem_new(status, code, fmt ? detail : NULL));
}
