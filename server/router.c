/* router.c - the route table (see router.h). */
#include "router.h"
#include <string.h>

/* The route of a path, and the job id in it. */
srv_route srv_route_match(const char *url, char *job_id, size_t n)
{
    job_id[0] = 0;
    if (!strcmp(url, "/v1/jobs") || !strcmp(url, "/v1/jobs/")) return SRV_ROUTE_JOBS;
    if (!strcmp(url, "/v1/info")) return SRV_ROUTE_INFO;
    if (!strcmp(url, "/v1/openapi.json")) return SRV_ROUTE_OPENAPI;
    if (!strcmp(url, "/healthz")) return SRV_ROUTE_HEALTHZ;
    if (!strcmp(url, "/readyz")) return SRV_ROUTE_READYZ;
    if (!strcmp(url, "/metrics")) return SRV_ROUTE_METRICS;
    if (strncmp(url, "/v1/jobs/", 9) != 0) return SRV_ROUTE_NONE;
    const char *id = url + 9, *slash = strchr(id, '/');
    size_t len = slash ? (size_t)(slash - id) : strlen(id);
    if (len == 0 || len >= n || len > 64) return SRV_ROUTE_NONE;
    memcpy(job_id, id, len);
    job_id[len] = 0;
    if (!slash) return SRV_ROUTE_JOB;
    if (!strcmp(slash, "/result")) return SRV_ROUTE_JOB_RESULT;
    if (!strcmp(slash, "/stats")) return SRV_ROUTE_JOB_STATS;
    if (!strcmp(slash, "/preview.svg")) return SRV_ROUTE_JOB_PREVIEW;
    job_id[0] = 0;
    return SRV_ROUTE_NONE;
}

const char *srv_route_allowed_methods(srv_route r)
{
    switch (r) {
    case SRV_ROUTE_JOBS: return "GET, HEAD, POST";
    case SRV_ROUTE_JOB: return "GET, HEAD, DELETE";
    case SRV_ROUTE_NONE: return NULL;
    default: return "GET, HEAD";
    }
}

int srv_route_method_allowed(srv_route r, const char *m)
{
    if (!strcmp(m, "GET") || !strcmp(m, "HEAD")) return r != SRV_ROUTE_NONE;
    if (!strcmp(m, "POST")) return r == SRV_ROUTE_JOBS;
    if (!strcmp(m, "DELETE")) return r == SRV_ROUTE_JOB;
    return 0;
}

int srv_route_needs_token(srv_route r)
{
    return r != SRV_ROUTE_HEALTHZ && r != SRV_ROUTE_READYZ && r != SRV_ROUTE_OPENAPI && r != SRV_ROUTE_NONE;
}

/* The route's handler. */
void srv_route_dispatch(srv_req *q, srv_resp *r)
{
    int post = !strcmp(q->method, "POST"), del = !strcmp(q->method, "DELETE");
    switch (q->route) {
    case SRV_ROUTE_JOBS: post ? srv_h_jobs_create(q, r) : srv_h_jobs_list(q, r); break;
    case SRV_ROUTE_JOB: del ? srv_h_job_delete(q, r) : srv_h_job_get(q, r); break;
    case SRV_ROUTE_JOB_RESULT: srv_h_job_result(q, r); break;
    case SRV_ROUTE_JOB_STATS: srv_h_job_stats(q, r); break;
    case SRV_ROUTE_JOB_PREVIEW: srv_h_job_preview(q, r); break;
    case SRV_ROUTE_INFO: srv_h_info(q, r); break;
    case SRV_ROUTE_OPENAPI: srv_h_openapi(q, r); break;
    case SRV_ROUTE_HEALTHZ: srv_h_healthz(q, r); break;
    case SRV_ROUTE_READYZ: srv_h_readyz(q, r); break;
    case SRV_ROUTE_METRICS: srv_h_metrics(q, r); break;
    default: srv_resp_problem(r, q, 404, "not_found", "no such path"); break;
    }
    if (r->status == 0) srv_resp_problem(r, q, 500, "internal", "the handler gave no response");
}
