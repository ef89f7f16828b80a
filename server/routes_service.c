/* routes_service.c - the endpoints about the server itself: GET /v1/info
 * (version and limits), /v1/openapi.json (api/openapi.h), the probes
 * /healthz and /readyz, and /metrics (metrics.h).
 *
 * Liveness: 200 whenever the process answers. Readiness: 200 exactly when
 * a POST /v1/jobs could be accepted now, i.e. the server is not draining,
 * the job queue has a free place, and the store accepts a write (a small
 * file written, fsynced and removed, or a key SET in Redis, at most once a
 * second so that a busy probe does not turn into an fsync storm); 503 with
 * the reason otherwise (store_unavailable while Redis cannot be written).
 */
#include "server.h"
#include "openapi.h"
#include "problem.h"
#include <stdlib.h>
#include <string.h>

void srv_h_info(srv_req *q, srv_resp *r)
{
    srv_ctx *ctx = q->ctx;
    srv_queue_stats qs;
    srv_queue_view(ctx, &qs);
    json_t *doc = json_pack("{s:s,s:s,s:s,s:{s:I,s:I,s:f,s:I,s:I,s:I,s:f,s:f,s:I,s:I},s:[s,s,s],s:b}",
        "version", CM_VERSION,
        "store", ctx->store->ops->name,   /* "dir" or "redis" */
        "daemon_id", ctx->daemon_id,
        "limits",
        "max_upload_bytes", (json_int_t)ctx->cfg.max_upload,
        "max_faces", (json_int_t)ctx->cfg.max_faces,
        "job_time_limit_s", ctx->cfg.job_timeout,
        "workers", (json_int_t)qs.workers,
        "queue_capacity", (json_int_t)qs.capacity,
        "queue_depth", (json_int_t)qs.depth,
        "result_ttl_s", ctx->cfg.result_ttl,
        "max_wait_s", ctx->cfg.max_wait,
        "max_memory_bytes", (json_int_t)qs.memory_budget,       /* memory_budget.h */
        "memory_in_use_bytes", (json_int_t)qs.memory_in_use,    /* running jobs' estimates */
        "input_formats", "glb", "gltf", "obj",
        "authentication", ctx->tokens != NULL);
    srv_resp_json(r, 200, doc);
}

void srv_h_openapi(srv_req *q, srv_resp *r)
{
    char *text = cm_openapi_text();
    if (!text) {
        srv_resp_problem(r, q, 503, "out_of_memory", NULL);
        return;
    }
    srv_resp_take(r, 200, "application/json", text, strlen(text));
}

static void plain(srv_resp *r, int status, const char *text)
{
    char *b = strdup(text);
    srv_resp_take(r, status, "text/plain; charset=utf-8", b, b ? strlen(b) : 0);
}

void srv_h_healthz(srv_req *q, srv_resp *r)
{
    (void)q;
    plain(r, 200, "ok\n");
}

/* The store probe, cached for a second: 1 writable, 0 not (an I/O
 * error), -1 not for now (a service that cannot be reached: store.h). */
static int store_ready(srv_ctx *ctx, char *msg, size_t msg_len)
{
    int64_t now = srv_mono_us();
    pthread_mutex_lock(&ctx->ready_mu);
    if (ctx->ready_checked_mono == 0 || now - ctx->ready_checked_mono >= 1000000) {
        cm_error err;
        cm_status s = srv_store_check_writable(ctx->store, &err);
        ctx->ready_store_ok = s == CM_OK;
        ctx->ready_store_unavailable = s != CM_OK && srv_store_unavailable(&err);
        snprintf(ctx->ready_msg, sizeof ctx->ready_msg, "%.200s", s ? err.message : "");
        ctx->ready_checked_mono = now;
    }
    int ok = ctx->ready_store_ok ? 1 : ctx->ready_store_unavailable ? -1 : 0;
    snprintf(msg, msg_len, "%s", ctx->ready_msg);
    pthread_mutex_unlock(&ctx->ready_mu);
    return ok;
}

void srv_h_readyz(srv_req *q, srv_resp *r)
{
    srv_ctx *ctx = q->ctx;
    char msg[256];
    int ready;
    srv_queue_stats qs;
    srv_queue_view(ctx, &qs);
    if (atomic_load(&ctx->draining)) {
        srv_resp_problem(r, q, 503, "shutting_down", "the server is shutting down");
        srv_resp_header(r, "Retry-After", "10");
    } else if (qs.depth >= qs.capacity) {
        srv_resp_problem(r, q, 503, "queue_full", "the job queue is full (%lld of %lld waiting)",
                         (long long)qs.depth, (long long)qs.capacity);
        srv_resp_header(r, "Retry-After", "5");
    } else if ((ready = store_ready(ctx, msg, sizeof msg)) != 1) {
        srv_resp_problem(r, q, 503, ready < 0 ? "store_unavailable" : "io", "the job store cannot be written: %s", msg);
        srv_resp_header(r, "Retry-After", "%d", ready < 0 ? SRV_RETRY_AFTER_STORE : 10);
    } else {
        plain(r, 200, "ready\n");
    }
}

void srv_h_metrics(srv_req *q, srv_resp *r)
{
    srv_ctx *ctx = q->ctx;
    srv_metrics_gauges g;
    memset(&g, 0, sizeof g);
    srv_jobs_count(ctx->jobs, g.jobs_by_state);
    srv_queue_stats qs;
    srv_queue_view(ctx, &qs);
    g.queue_depth = qs.depth;
    g.queue_capacity = qs.capacity;
    g.workers = qs.workers;
    g.workers_busy = qs.busy;
    srv_buf b = {0};
    if (srv_metrics_render(ctx->metrics, &g, &b) != 0) {
        srv_buf_free(&b);
        srv_resp_problem(r, q, 503, "out_of_memory", NULL);
        return;
    }
    srv_resp_take(r, 200, "text/plain; version=0.0.4; charset=utf-8", b.data, b.len);
}
