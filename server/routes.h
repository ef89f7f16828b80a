/* routes.h - what the route handlers see of a request and give back, and
 * the routes themselves. http.c (the only file that talks to
 * libmicrohttpd) matches the URL to a route, checks the method and the
 * bearer token, collects the body, and calls the route's handler with an
 * srv_req; the handler fills an srv_resp, which http.c sends. So the
 * handlers (routes_jobs.c, routes_service.c) are plain C on bytes and
 * JSON, with no HTTP library in sight.
 */
#ifndef SRV_ROUTES_H
#define SRV_ROUTES_H
#include <jansson.h>
#include <stddef.h>
#include <stdint.h>

struct srv_ctx;

typedef enum srv_route {
    SRV_ROUTE_JOBS = 0,     /* /v1/jobs                 GET, POST */
    SRV_ROUTE_JOB,          /* /v1/jobs/{id}            GET, DELETE */
    SRV_ROUTE_JOB_RESULT,   /* /v1/jobs/{id}/result     GET */
    SRV_ROUTE_JOB_STATS,    /* /v1/jobs/{id}/stats      GET */
    SRV_ROUTE_JOB_PREVIEW,  /* /v1/jobs/{id}/preview.svg GET */
    SRV_ROUTE_INFO,         /* /v1/info                 GET */
    SRV_ROUTE_OPENAPI,      /* /v1/openapi.json         GET */
    SRV_ROUTE_HEALTHZ,      /* /healthz                 GET */
    SRV_ROUTE_READYZ,       /* /readyz                  GET */
    SRV_ROUTE_METRICS,      /* /metrics                 GET */
    SRV_ROUTE_NONE,         /* anything else: 404 */
    SRV_ROUTE_COUNT
} srv_route;

/* The route's label in logs and metrics ("/v1/jobs/{id}"). */
const char *srv_route_name(srv_route r);

/* A request as a handler sees it. Strings are valid for the call. */
typedef struct srv_req {
    struct srv_ctx *ctx;
    srv_route route;
    const char *method;        /* "GET", "POST", ... (HEAD is served as GET) */
    const char *path;          /* without the query */
    char job_id[72];           /* the {id} of job routes, as given ("" otherwise) */
    const char *owner;         /* fingerprint of the bearer token, "" without tokens */
    const char *body;          /* the request body (POST), len bytes */
    size_t body_len;
    /* headers and query parameters, looked up by http.c */
    const char *(*header)(const struct srv_req *r, const char *name);
    const char *(*query)(const struct srv_req *r, const char *name);
    void *conn;                /* http.c's connection, for header/query */
    char log_job_id[40];       /* set by a handler: the job the request was about */
    void *owned;               /* set by a handler: a buffer freed with the request (body may point into it) */
} srv_req;

#define SRV_RESP_MAX_HEADERS 8

/* A response: status, body (malloc'd, owned; may be NULL), media type
 * (a static string) and extra headers. */
typedef struct srv_resp {
    int status;
    const char *content_type;
    char *body;
    size_t len;
    int nheaders;
    struct { char name[32]; char value[256]; } headers[SRV_RESP_MAX_HEADERS];
} srv_resp;

/* Add a header (value printf-formatted, cut at 255 bytes). */
void srv_resp_header(srv_resp *r, const char *name, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* Body = the JSON document (two-space indent, trailing newline); the
 * reference is stolen. On allocation failure the response becomes a 500. */
void srv_resp_json(srv_resp *r, int status, json_t *doc);
/* Body = an owned buffer (taken over: freed with the response). */
void srv_resp_take(srv_resp *r, int status, const char *content_type, char *body, size_t len);
/* A problem+json response (api/problem.h) with code and detail (may be
 * NULL) and the request path as instance. */
void srv_resp_problem(srv_resp *r, const srv_req *q, int status, const char *code,
                      const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;
/* The same from a problem object (stolen); instance set if absent. */
void srv_resp_problem_doc(srv_resp *r, const srv_req *q, json_t *problem);
void srv_resp_clear(srv_resp *r); /* frees the body */

/* Handlers (routes_jobs.c). */
void srv_h_jobs_list(srv_req *q, srv_resp *r);
void srv_h_jobs_create(srv_req *q, srv_resp *r);
void srv_h_job_get(srv_req *q, srv_resp *r);
void srv_h_job_delete(srv_req *q, srv_resp *r);
void srv_h_job_result(srv_req *q, srv_resp *r);
void srv_h_job_stats(srv_req *q, srv_resp *r);
void srv_h_job_preview(srv_req *q, srv_resp *r);
/* The cheap checks of a POST /v1/jobs made from its headers alone, before
 * the body is read (shutting down, queue full, Content-Type): 0 to go on,
 * else r is filled with the refusal. */
int srv_h_jobs_precheck(srv_req *q, srv_resp *r);

/* Handlers (routes_service.c). */
void srv_h_info(srv_req *q, srv_resp *r);
void srv_h_openapi(srv_req *q, srv_resp *r);
void srv_h_healthz(srv_req *q, srv_resp *r);
void srv_h_readyz(srv_req *q, srv_resp *r);
void srv_h_metrics(srv_req *q, srv_resp *r);
#endif
