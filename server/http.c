/* http.c - the libmicrohttpd glue: the daemon, request routing, method and
 * token checks, upload collection with its size limit, sending srv_resp
 * responses, and one log line and one metrics sample per request. The only
 * file that includes microhttpd.h.
 *
 * Threading: MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_THREAD_PER_CONNECTION,
 * so a handler may block (Prefer: wait, a DELETE waiting for its job to
 * stop) without holding up other connections; --max-connections and
 * --per-ip-connections bound the threads, --connection-timeout idle ones.
 *
 * A request is handled in up to three calls of the access handler: the
 * headers (route, method, token, and for POST the cheap refusals: Content-
 * Length over --max-upload is 413 at once, before a byte of the body is
 * read; a full queue 429; a wrong media type 415), then the body in chunks
 * (appended while under --max-upload; past it nothing more is kept and the
 * request ends in 413: libmicrohttpd 0.9.75 cannot queue a response while
 * a body is arriving, so the rest is read and dropped, and a client that
 * sends more than 64 MiB past the limit is disconnected), then the end of
 * the body, when the handler runs. A response queued at the first call
 * makes libmicrohttpd skip the body and close the connection, so a refused
 * upload costs the server nothing; every other request is answered at its
 * second call, which keeps the connection open for the next request.
 */
#include "server.h"
#include "error.h"
#include "problem.h"
#include "routes.h"
#include <arpa/inet.h>
#include <errno.h>
#include <microhttpd.h>
#include <netdb.h>
#include <netinet/in.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

struct srv_http {
    struct MHD_Daemon *d;
    srv_ctx *ctx;
    int port;
    char *cert, *key;
};

/* Per-request state (MHD's con_cls). */
typedef struct request {
    srv_req req;
    srv_http *http;
    struct MHD_Connection *conn;
    char path[512];
    char method[16];
    char owner[65];
    char request_id[17];
    srv_buf body;
    uint64_t bytes_in;
    int too_large;    /* the body passed --max-upload: nothing more is kept */
    int nomem;        /* the body could not be kept */
    int queued;       /* a response is queued */
    int status;
    size_t bytes_out;
    int64_t t0;
} request;

static const char *lookup_header(const srv_req *q, const char *name)
{
    return MHD_lookup_connection_value((struct MHD_Connection *)q->conn, MHD_HEADER_KIND, name);
}

static const char *lookup_query(const srv_req *q, const char *name)
{
    return MHD_lookup_connection_value((struct MHD_Connection *)q->conn, MHD_GET_ARGUMENT_KIND, name);
}

/* The route of a path, and the job id in it. */
static srv_route match_route(const char *url, char *job_id, size_t n)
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

static const char *allowed_methods(srv_route r)
{
    switch (r) {
    case SRV_ROUTE_JOBS: return "GET, HEAD, POST";
    case SRV_ROUTE_JOB: return "GET, HEAD, DELETE";
    case SRV_ROUTE_NONE: return NULL;
    default: return "GET, HEAD";
    }
}

static int method_allowed(srv_route r, const char *m)
{
    if (!strcmp(m, "GET") || !strcmp(m, "HEAD")) return r != SRV_ROUTE_NONE;
    if (!strcmp(m, "POST")) return r == SRV_ROUTE_JOBS;
    if (!strcmp(m, "DELETE")) return r == SRV_ROUTE_JOB;
    return 0;
}

static int needs_token(srv_route r)
{
    return r != SRV_ROUTE_HEALTHZ && r != SRV_ROUTE_READYZ && r != SRV_ROUTE_OPENAPI && r != SRV_ROUTE_NONE;
}

/* Send r (its body is handed to MHD). */
static enum MHD_Result send_resp(request *rq, srv_resp *r)
{
    struct MHD_Response *m;
    if (r->body && r->len) {
        m = MHD_create_response_from_buffer(r->len, r->body, MHD_RESPMEM_MUST_FREE);
        if (m) r->body = NULL; /* MHD frees it */
    } else {
        m = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
    }
    if (!m) {
        srv_resp_clear(r);
        return MHD_NO;
    }
    if (r->content_type) MHD_add_response_header(m, MHD_HTTP_HEADER_CONTENT_TYPE, r->content_type);
    for (int i = 0; i < r->nheaders; i++) MHD_add_response_header(m, r->headers[i].name, r->headers[i].value);
    MHD_add_response_header(m, "X-Request-Id", rq->request_id);
    MHD_add_response_header(m, "X-Content-Type-Options", "nosniff");
    rq->status = r->status;
    rq->bytes_out = r->len;
    enum MHD_Result ok = MHD_queue_response(rq->conn, (unsigned)r->status, m);
    MHD_destroy_response(m);
    srv_resp_clear(r);
    if (ok == MHD_YES) rq->queued = 1;
    return ok;
}

/* The route's handler. */
static void dispatch(request *rq, srv_resp *r)
{
    srv_req *q = &rq->req;
    int post = !strcmp(rq->method, "POST"), del = !strcmp(rq->method, "DELETE");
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

/* The checks made from the request line and headers alone. Returns 1 with
 * r filled when the request is answered now. */
static int first_checks(request *rq, srv_resp *r)
{
    srv_req *q = &rq->req;
    srv_ctx *ctx = rq->http->ctx;
    if (q->route == SRV_ROUTE_NONE) {
        srv_resp_problem(r, q, 404, "not_found", "no such path: %s", rq->path);
        return 1;
    }
    if (!method_allowed(q->route, rq->method)) {
        srv_resp_problem(r, q, 405, "method_not_allowed", "%s is not allowed on %s (allowed: %s)", rq->method,
                         srv_route_name(q->route), allowed_methods(q->route));
        srv_resp_header(r, "Allow", "%s", allowed_methods(q->route));
        return 1;
    }
    if (ctx->tokens && needs_token(q->route) &&
        !srv_tokens_check(ctx->tokens, lookup_header(q, MHD_HTTP_HEADER_AUTHORIZATION), rq->owner)) {
        srv_resp_problem(r, q, 401, "unauthorized", "this server needs Authorization: Bearer <token>");
        srv_resp_header(r, "WWW-Authenticate", "Bearer realm=\"circlemapd\"");
        return 1;
    }
    if (strcmp(rq->method, "POST") != 0) return 0;
    const char *cl = lookup_header(q, MHD_HTTP_HEADER_CONTENT_LENGTH);
    if (cl) {
        char *end;
        errno = 0;
        unsigned long long n = strtoull(cl, &end, 10);
        if (end != cl && !errno && n > (unsigned long long)ctx->cfg.max_upload) {
            srv_resp_problem(r, q, 413, "payload_too_large",
                             "the upload has %llu bytes, more than this server's limit of %lld (--max-upload)", n,
                             (long long)ctx->cfg.max_upload);
            return 1;
        }
        if (end != cl && !errno && n > 0 && n <= (unsigned long long)ctx->cfg.max_upload) {
            /* reserve once: no copying while a big upload arrives */
            rq->body.data = malloc((size_t)n + 1);
            if (rq->body.data) {
                rq->body.cap = (size_t)n + 1;
                rq->body.data[0] = 0;
            }
        }
    }
    return srv_h_jobs_precheck(q, r) != 0;
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *conn, const char *url, const char *method,
                                  const char *version, const char *upload_data, size_t *upload_data_size,
                                  void **con_cls)
{
    (void)version;
    srv_http *h = cls;
    request *rq = *con_cls;
    srv_resp resp;
    memset(&resp, 0, sizeof resp);
    if (!rq) {
        rq = calloc(1, sizeof *rq);
        if (!rq) return MHD_NO;
        *con_cls = rq;
        rq->t0 = srv_mono_us();
        rq->http = h;
        rq->conn = conn;
        uint8_t rid[8];
        if (srv_random_bytes(rid, sizeof rid) == 0) srv_hex(rid, sizeof rid, rq->request_id);
        snprintf(rq->path, sizeof rq->path, "%s", url);
        snprintf(rq->method, sizeof rq->method, "%s", method);
        srv_req *q = &rq->req;
        q->ctx = h->ctx;
        q->route = match_route(url, q->job_id, sizeof q->job_id);
        q->method = rq->method;
        q->path = rq->path;
        q->owner = rq->owner;
        q->header = lookup_header;
        q->query = lookup_query;
        q->conn = conn;
        /* Only an upload is refused at once: a response queued at this
         * first call makes libmicrohttpd skip the body and close the
         * connection, which is right for a refused upload but would end
         * keep-alive for every other request. */
        if (strcmp(rq->method, "POST") != 0) return MHD_YES;
        if (first_checks(rq, &resp)) return send_resp(rq, &resp);
        return MHD_YES; /* the body comes next */
    }
    if (*upload_data_size) {
        size_t n = *upload_data_size;
        rq->bytes_in += n;
        *upload_data_size = 0;
        if (!rq->too_large && !rq->nomem) {
            if (rq->body.len + n > (size_t)h->ctx->cfg.max_upload) {
                rq->too_large = 1; /* keep nothing more; answer 413 at the end */
                srv_buf_free(&rq->body);
            } else if (srv_buf_append(&rq->body, upload_data, n) != 0) {
                rq->nomem = 1;
                srv_buf_free(&rq->body);
            }
        }
        /* a client sending far past the limit without Content-Length is cut off */
        if (rq->too_large && rq->bytes_in > (uint64_t)h->ctx->cfg.max_upload + (64u << 20)) return MHD_NO;
        return MHD_YES;
    }
    if (rq->queued) return MHD_YES;
    srv_req *q = &rq->req;
    if (strcmp(rq->method, "POST") != 0) {
        if (!first_checks(rq, &resp)) dispatch(rq, &resp);
    } else if (rq->too_large) {
        srv_resp_problem(&resp, q, 413, "payload_too_large",
                         "the upload is larger than this server's limit of %lld bytes (--max-upload)",
                         (long long)h->ctx->cfg.max_upload);
    } else if (rq->nomem) {
        srv_resp_problem(&resp, q, 503, "out_of_memory", "the upload could not be kept in memory");
        srv_resp_header(&resp, "Retry-After", "10");
    } else {
        q->body = rq->body.data ? rq->body.data : "";
        q->body_len = rq->body.len;
        dispatch(rq, &resp);
    }
    return send_resp(rq, &resp);
}

static void on_completed(void *cls, struct MHD_Connection *conn, void **con_cls, enum MHD_RequestTerminationCode toe)
{
    srv_http *h = cls;
    request *rq = *con_cls;
    if (!rq) return;
    *con_cls = NULL;
    double secs = (double)(srv_mono_us() - rq->t0) / 1e6;
    char addr[64] = "";
    const union MHD_ConnectionInfo *ci = MHD_get_connection_info(conn, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
    if (ci && ci->client_addr) {
        const struct sockaddr *sa = ci->client_addr;
        if (sa->sa_family == AF_INET)
            inet_ntop(AF_INET, &((const struct sockaddr_in *)(const void *)sa)->sin_addr, addr, sizeof addr);
        else if (sa->sa_family == AF_INET6)
            inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)(const void *)sa)->sin6_addr, addr, sizeof addr);
    }
    json_t *f = json_pack("{s:s,s:s,s:s,s:s,s:i,s:f,s:I,s:I,s:s}", "request_id", rq->request_id, "method",
                          rq->method, "path", rq->path, "route", srv_route_name(rq->req.route), "status",
                          rq->status, "duration_ms", secs * 1e3, "bytes_in", (json_int_t)rq->bytes_in,
                          "bytes_out", (json_int_t)rq->bytes_out, "remote", addr);
    if (f && rq->req.log_job_id[0]) json_object_set_new(f, "job_id", json_string(rq->req.log_job_id));
    if (f && toe != MHD_REQUEST_TERMINATED_COMPLETED_OK)
        json_object_set_new(f, "terminated", json_string(toe == MHD_REQUEST_TERMINATED_TIMEOUT_REACHED ? "timeout"
                                                         : toe == MHD_REQUEST_TERMINATED_CLIENT_ABORT ? "client_abort"
                                                         : toe == MHD_REQUEST_TERMINATED_DAEMON_SHUTDOWN ? "shutdown"
                                                         : "error"));
    srv_log_emit(h->ctx->log, rq->status >= 500 ? "error" : "info", "request", f);
    srv_metrics_request(h->ctx->metrics, rq->req.route, rq->status, secs);
    srv_buf_free(&rq->body);
    free(rq);
}

static void on_mhd_log(void *cls, const char *fmt, va_list ap)
{
    srv_http *h = cls;
    char msg[512];
    vsnprintf(msg, sizeof msg, fmt, ap);
    size_t n = strlen(msg);
    while (n && (msg[n - 1] == '\n' || msg[n - 1] == '\r')) msg[--n] = 0;
    srv_log_emit(h->ctx->log, "warn", "http.library", json_pack("{s:s}", "message", msg));
}

/* "host:port", "[v6]:port" or ":port" into a socket address. */
static cm_status parse_listen(const char *s, struct sockaddr_storage *ss, socklen_t *len, cm_error *err)
{
    char host[256];
    const char *port;
    if (s[0] == '[') {
        const char *rb = strchr(s, ']');
        if (!rb || rb[1] != ':') return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "--listen %s: expected [IPv6]:PORT", s);
        snprintf(host, sizeof host, "%.*s", (int)(rb - s - 1), s + 1);
        port = rb + 2;
    } else {
        const char *colon = strrchr(s, ':');
        if (!colon) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "--listen %s: expected HOST:PORT", s);
        snprintf(host, sizeof host, "%.*s", (int)(colon - s), s);
        port = colon + 1;
    }
    char *end;
    long p = strtol(port, &end, 10);
    if (end == port || *end || p < 0 || p > 65535)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "--listen %s: bad port '%s'", s, port);
    struct addrinfo hints, *ai = NULL;
    memset(&hints, 0, sizeof hints);
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
    int rc = getaddrinfo(host[0] ? host : NULL, port, &hints, &ai);
    if (rc != 0 || !ai) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "--listen %s: %s", s, gai_strerror(rc));
    memcpy(ss, ai->ai_addr, ai->ai_addrlen);
    *len = ai->ai_addrlen;
    freeaddrinfo(ai);
    return CM_OK;
}

static char *read_text_file(const char *path, cm_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        cm_fail(err, CM_ERR_IO, 0, -1, "cannot read %s: %s", path, strerror(errno));
        return NULL;
    }
    srv_buf b = {0};
    char chunk[4096];
    size_t n;
    while ((n = fread(chunk, 1, sizeof chunk, f)) > 0)
        if (srv_buf_append(&b, chunk, n) != 0) {
            fclose(f);
            srv_buf_free(&b);
            cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory reading %s", path);
            return NULL;
        }
    fclose(f);
    if (!b.data) srv_buf_append(&b, "", 0);
    return b.data;
}

cm_status srv_http_start(srv_ctx *ctx, srv_http **out, cm_error *err)
{
    *out = NULL;
    struct sockaddr_storage ss;
    socklen_t slen = 0;
    cm_status s = parse_listen(ctx->cfg.listen, &ss, &slen, err);
    if (s) return s;
    srv_http *h = calloc(1, sizeof *h);
    if (!h) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    h->ctx = ctx;
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_THREAD_PER_CONNECTION | MHD_USE_ERROR_LOG;
    if (ss.ss_family == AF_INET6) flags |= MHD_USE_IPv6;
    if (ctx->cfg.tls_cert[0]) {
        if (MHD_is_feature_supported(MHD_FEATURE_TLS) != MHD_YES) {
            free(h);
            return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "this libmicrohttpd was built without TLS");
        }
        h->cert = read_text_file(ctx->cfg.tls_cert, err);
        h->key = h->cert ? read_text_file(ctx->cfg.tls_key, err) : NULL;
        if (!h->cert || !h->key) {
            free(h->cert);
            free(h);
            return err ? err->status : CM_ERR_IO;
        }
        flags |= MHD_USE_TLS;
    }
    struct MHD_OptionItem tls_opts[] = {
        {MHD_OPTION_HTTPS_MEM_KEY, 0, h->key},
        {MHD_OPTION_HTTPS_MEM_CERT, 0, h->cert},
        {MHD_OPTION_END, 0, NULL},
    };
    h->d = MHD_start_daemon(flags, 0, NULL, NULL, on_request, h,
                            MHD_OPTION_EXTERNAL_LOGGER, on_mhd_log, h,
                            MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&ss,
                            MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)(ctx->cfg.connection_timeout + 0.5),
                            MHD_OPTION_CONNECTION_LIMIT, (unsigned)ctx->cfg.max_connections,
                            MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)ctx->cfg.per_ip_connections,
                            MHD_OPTION_NOTIFY_COMPLETED, on_completed, h,
                            MHD_OPTION_ARRAY, h->cert ? tls_opts : tls_opts + 2,
                            MHD_OPTION_END);
    if (!h->d) {
        free(h->cert);
        free(h->key);
        free(h);
        return cm_fail(err, CM_ERR_IO, 0, -1, "cannot listen on %s (address in use, or not allowed)", ctx->cfg.listen);
    }
    const union MHD_DaemonInfo *di = MHD_get_daemon_info(h->d, MHD_DAEMON_INFO_BIND_PORT);
    h->port = di ? (int)di->port : 0;
    *out = h;
    return CM_OK;
}

int srv_http_port(const srv_http *h) { return h ? h->port : 0; }

void srv_http_stop(srv_http *h)
{
    if (!h) return;
    MHD_stop_daemon(h->d);
    free(h->cert);
    free(h->key);
    free(h);
}
