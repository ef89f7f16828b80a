/* http.c - the libmicrohttpd glue: the daemons, request routing, method and
 * token checks, the upload spooled to disk with its size and in-flight
 * limits, slow handlers run off the event loops, sending srv_resp
 * responses, and one log line and one metrics sample per request. The only
 * file that includes microhttpd.h.
 *
 * Threading: no thread per connection. Plain HTTP: the gate (conn_gate.h)
 * accepts and waits for each connection's first request head, then hands
 * the socket to one of --http-threads libmicrohttpd daemons, each a single
 * epoll loop (MHD_USE_EPOLL, no listening socket of its own; a thread
 * pool cannot take handed-over sockets in 0.9.75). TLS: one daemon with a
 * pool of --http-threads epoll loops listens itself (the gate cannot read
 * encrypted heads), and the watcher gives it the head deadline. Either way
 * the watcher (conn_watch.h) enforces --header-timeout for later requests
 * on kept-alive connections and --min-upload-rate.
 *
 * A handler that may block -- a submission (parsing the mesh, fsync, and
 * Prefer: wait), a DELETE waiting for its job to stop -- runs on a thread of
 * its own while its connection is suspended (MHD_suspend_connection), so
 * the loops keep serving health, readiness and status in the meantime; the
 * thread resumes the connection with the response ready. Every other
 * handler is quick and runs on the loop.
 *
 * A request is handled in up to three calls of the access handler: the
 * headers (route, method, token, the smuggling checks for requests the gate
 * did not see, and for POST the cheap refusals: Content-Length over
 * --max-upload is 413 at once, before a byte of the body is read, past
 * --max-inflight 503; a full queue 429; a wrong media type 415), then the
 * body in chunks (written to a spool file while under --max-upload; past
 * it nothing more is kept and the request ends in 413: libmicrohttpd 0.9.75
 * cannot queue a response while a body is arriving, so the rest is read and
 * dropped, and a client that sends more than 64 MiB past the limit is
 * disconnected), then the end of the body, when the handler runs. A
 * response queued at the first call makes libmicrohttpd skip the body and
 * close the connection, so a refused upload costs the server nothing;
 * every other request is answered at its second call, which keeps the
 * connection open for the next request.
 */
#include "server.h"
#include "conn_gate.h"
#include "conn_watch.h"
#include "circlemap_error.h"
#include "problem.h"
#include "router.h"
#include "routes.h"
#include "spool.h"
#include "util.h"
#include <arpa/inet.h>
#include <errno.h>
#include <microhttpd.h>
#include <netdb.h>
#include <netinet/in.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <time.h>
#include <unistd.h>

#define MAX_OFFLOAD_THREADS 256 /* handlers off the loops at once; more run on the loop */
#define UPLOAD_RATE_WINDOW 10.0 /* seconds, of --min-upload-rate */
#define MHD_MEMORY_LIMIT (64u << 10) /* per connection: above the gate's 16 KiB head limit */

struct srv_http {
    srv_ctx *ctx;
    struct MHD_Daemon *d[64];
    int nd;
    atomic_uint next;          /* round robin over d for handed-over sockets */
    srv_gate *gate;            /* plain HTTP only */
    srv_watch *watch;
    srv_inflight *inflight;
    char spool_dir[1100];
    int port;
    char *cert, *key;
    pthread_mutex_t mu;        /* offloaded handlers: their count, for the stop */
    pthread_cond_t cv;
    int offloaded;
};

/* Per-request state (MHD's con_cls). */
typedef struct request {
    srv_req req;
    srv_http *http;
    struct MHD_Connection *conn;
    srv_watch_conn *wc;
    char path[512];
    char method[16];
    char owner[65];
    char request_id[17];
    srv_spool *spool;
    int64_t inflight;  /* bytes taken from the in-flight counter */
    int64_t declared;  /* Content-Length, or -1 */
    uint64_t bytes_in;
    int too_large;     /* the body passed --max-upload: nothing more is kept */
    cm_status store_status; /* CM_OK, or why the body could not be kept (CM_ERR_NO_SPACE: disk full) */
    int busy;          /* the body would pass --max-inflight */
    int queued;        /* a response is queued */
    int offloaded;     /* the handler runs on a thread of its own */
    int ready;         /* that thread's response is in resp */
    srv_resp resp;
    char store_msg[512];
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

/* The checks every request gets at its first call, for requests whose head
 * the gate did not see (a kept-alive connection's later requests, TLS):
 * one Content-Length at most and not with Transfer-Encoding (RFC 9112 6.3:
 * 400 and close), no NUL in a query parameter (%00 would cut it short),
 * exactly one Host in HTTP/1.1 (the gate's rules, which the library is
 * more lenient about). */
typedef struct head_scan {
    int lengths, codings, hosts, nul;
    char nul_key[64];
} head_scan;

static enum MHD_Result scan_header(void *cls, enum MHD_ValueKind kind, const char *key, const char *value)
{
    (void)kind;
    (void)value;
    head_scan *h = cls;
    if (key && srv_strcaseeq(key, "Content-Length")) h->lengths++;
    if (key && srv_strcaseeq(key, "Transfer-Encoding")) h->codings++;
    if (key && srv_strcaseeq(key, "Host")) h->hosts++;
    return MHD_YES;
}

static enum MHD_Result scan_arg(void *cls, enum MHD_ValueKind kind, const char *key, size_t key_size,
                                const char *value, size_t value_size)
{
    (void)kind;
    head_scan *h = cls;
    if ((key && strlen(key) != key_size) || (value && strlen(value) != value_size)) {
        if (!h->nul++) snprintf(h->nul_key, sizeof h->nul_key, "%s", key ? key : "");
    }
    return MHD_YES;
}

static int strict_checks(request *rq, const char *version, srv_resp *r)
{
    head_scan h;
    memset(&h, 0, sizeof h);
    MHD_get_connection_values(rq->conn, MHD_HEADER_KIND, scan_header, &h);
    MHD_get_connection_values_n(rq->conn, MHD_GET_ARGUMENT_KIND, scan_arg, &h);
    const srv_req *q = &rq->req;
    if (h.lengths > 1) srv_resp_problem(r, q, 400, "bad_request", "Content-Length is given %d times", h.lengths);
    else if (h.lengths && h.codings)
        srv_resp_problem(r, q, 400, "bad_request", "Content-Length and Transfer-Encoding together (RFC 9112 6.3)");
    else if (h.nul)
        srv_resp_problem(r, q, 400, "bad_request", "query parameter \"%s\" holds %%00 (a NUL byte)", h.nul_key);
    else if (version && !strcmp(version, "HTTP/1.1") && h.hosts != 1)
        srv_resp_problem(r, q, 400, "bad_request",
                         h.hosts ? "Host is given %d times" : "an HTTP/1.1 request needs a Host header", h.hosts);
    else return 0;
    srv_resp_header(r, "Connection", "close");
    return 1;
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
    if (!srv_route_method_allowed(q->route, rq->method)) {
        srv_resp_problem(r, q, 405, "method_not_allowed", "%s is not allowed on %s (allowed: %s)", rq->method,
                         srv_route_name(q->route), srv_route_allowed_methods(q->route));
        srv_resp_header(r, "Allow", "%s", srv_route_allowed_methods(q->route));
        return 1;
    }
    if (ctx->tokens && srv_route_needs_token(q->route) &&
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
        if (end != cl && !errno) rq->declared = (int64_t)n;
    }
    if (srv_h_jobs_precheck(q, r) != 0) return 1;
    if (rq->declared > 0) {
        if (srv_inflight_take(rq->http->inflight, rq->declared) != 0) {
            srv_resp_problem(r, q, 503, "uploads_in_flight",
                             "%lld bytes of uploads are being received; %lld more would pass this server's limit of "
                             "%lld (--max-inflight)",
                             (long long)srv_inflight_bytes(rq->http->inflight), (long long)rq->declared,
                             (long long)srv_inflight_cap(rq->http->inflight));
            srv_resp_header(r, "Retry-After", "%d", 5);
            return 1;
        }
        rq->inflight = rq->declared;
    }
    return 0;
}

/* An offloaded handler's slot is free again (srv_http_stop waits for all). */
static void offload_done(srv_http *h)
{
    pthread_mutex_lock(&h->mu);
    if (--h->offloaded == 0) pthread_cond_broadcast(&h->cv);
    pthread_mutex_unlock(&h->mu);
}

static void *offload_main(void *arg)
{
    request *rq = arg;
    srv_http *h = rq->http;
    srv_route_dispatch(&rq->req, &rq->resp);
    rq->ready = 1;
    MHD_resume_connection(rq->conn);
    offload_done(h);
    return NULL;
}

/* Run the handler on a thread of its own (the connection suspended until
 * it is done); 0, or -1 when no thread could be had (then run it here). */
static int offload(request *rq)
{
    srv_http *h = rq->http;
    pthread_mutex_lock(&h->mu);
    int ok = h->offloaded < MAX_OFFLOAD_THREADS;
    if (ok) h->offloaded++;
    pthread_mutex_unlock(&h->mu);
    if (!ok) return -1;
    MHD_suspend_connection(rq->conn);
    rq->offloaded = 1;
    pthread_attr_t a;
    pthread_attr_init(&a);
    pthread_attr_setdetachstate(&a, PTHREAD_CREATE_DETACHED);
    pthread_t t;
    int rc = pthread_create(&t, &a, offload_main, rq);
    pthread_attr_destroy(&a);
    if (rc == 0) return 0;
    MHD_resume_connection(rq->conn);
    rq->offloaded = 0;
    offload_done(h);
    return -1;
}

static srv_watch_conn *watch_of(struct MHD_Connection *conn)
{
    const union MHD_ConnectionInfo *ci = MHD_get_connection_info(conn, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    return ci ? (srv_watch_conn *)ci->socket_context : NULL;
}

/* One body chunk: to the spool, within the limits. */
static void take_chunk(request *rq, const char *data, size_t n)
{
    srv_http *h = rq->http;
    rq->bytes_in += n;
    srv_watch_bytes(rq->wc, n);
    if (rq->too_large || rq->store_status || rq->busy) return;
    if (rq->bytes_in > (uint64_t)h->ctx->cfg.max_upload) {
        rq->too_large = 1; /* keep nothing more; answer 413 at the end */
        srv_spool_free(rq->spool);
        rq->spool = NULL;
        return;
    }
    if ((int64_t)rq->bytes_in > rq->inflight) { /* no (or a wrong) Content-Length: take as it comes */
        int64_t more = (int64_t)rq->bytes_in - rq->inflight;
        if (srv_inflight_take(h->inflight, more) != 0) {
            rq->busy = 1;
            srv_spool_free(rq->spool);
            rq->spool = NULL;
            return;
        }
        rq->inflight += more;
    }
    cm_error err;
    cm_status s = rq->spool ? CM_OK : srv_spool_open(h->spool_dir, &rq->spool, &err);
    if (!s) s = srv_spool_write(rq->spool, data, n, &err);
    if (s) {
        rq->store_status = s;
        snprintf(rq->store_msg, sizeof rq->store_msg, "%s", err.message);
        srv_spool_free(rq->spool);
        rq->spool = NULL;
    }
}

/* The end of an upload: the refusal its chunks earned, or the handler. */
static void end_upload(request *rq, srv_resp *resp)
{
    srv_req *q = &rq->req;
    srv_ctx *ctx = rq->http->ctx;
    if (rq->too_large) {
        srv_resp_problem(resp, q, 413, "payload_too_large",
                         "the upload is larger than this server's limit of %lld bytes (--max-upload)",
                         (long long)ctx->cfg.max_upload);
        return;
    }
    if (rq->busy) {
        srv_resp_problem(resp, q, 503, "uploads_in_flight",
                         "the uploads being received would pass this server's limit of %lld bytes (--max-inflight)",
                         (long long)srv_inflight_cap(rq->http->inflight));
        srv_resp_header(resp, "Retry-After", "%d", 5);
        return;
    }
    /* mapping flushes the last buffer: a small upload meets a full disk here */
    const char *data = "";
    size_t len = 0;
    cm_error err;
    if (!rq->store_status && rq->spool && (rq->store_status = srv_spool_map(rq->spool, &data, &len, &err)) != CM_OK)
        snprintf(rq->store_msg, sizeof rq->store_msg, "%s", err.message);
    if (rq->store_status == CM_ERR_NO_SPACE) {
        srv_resp_problem(resp, q, 507, "insufficient_storage", "the upload could not be kept: %s", rq->store_msg);
        srv_resp_header(resp, "Retry-After", "%d", SRV_RETRY_AFTER_NO_SPACE);
    } else if (rq->store_status) {
        srv_resp_problem(resp, q, 503, "out_of_memory", "the upload could not be kept: %s", rq->store_msg);
        srv_resp_header(resp, "Retry-After", "%d", 10);
    } else {
        q->body = data;
        q->body_len = len;
        if (offload(rq) == 0) return;
        srv_route_dispatch(&rq->req, resp);
    }
}

static void *on_uri(void *cls, const char *uri, struct MHD_Connection *conn)
{
    (void)cls;
    (void)uri;
    srv_watch_head(watch_of(conn)); /* a new request: its head is due */
    return NULL;
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *conn, const char *url, const char *method,
                                  const char *version, const char *upload_data, size_t *upload_data_size,
                                  void **con_cls)
{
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
        rq->declared = -1;
        rq->wc = watch_of(conn);
        uint8_t rid[8];
        if (srv_random_bytes(rid, sizeof rid) == 0) srv_hex(rid, sizeof rid, rq->request_id);
        snprintf(rq->path, sizeof rq->path, "%s", url);
        snprintf(rq->method, sizeof rq->method, "%s", method);
        srv_req *q = &rq->req;
        q->ctx = h->ctx;
        q->route = srv_route_match(url, q->job_id, sizeof q->job_id);
        q->method = rq->method;
        q->path = rq->path;
        q->owner = rq->owner;
        q->header = lookup_header;
        q->query = lookup_query;
        q->conn = conn;
        if (strict_checks(rq, version, &resp)) return send_resp(rq, &resp);
        /* Only an upload is refused at once: a response queued at this
         * first call makes libmicrohttpd skip the body and close the
         * connection, which is right for a refused upload but would end
         * keep-alive for every other request. */
        if (strcmp(rq->method, "POST") != 0) {
            srv_watch_handling(rq->wc);
            return MHD_YES;
        }
        if (first_checks(rq, &resp)) return send_resp(rq, &resp);
        srv_watch_body(rq->wc);
        return MHD_YES; /* the body comes next */
    }
    if (*upload_data_size) {
        size_t n = *upload_data_size;
        *upload_data_size = 0;
        take_chunk(rq, upload_data, n);
        /* a client sending far past the limit without Content-Length is cut off */
        if (rq->too_large && rq->bytes_in > (uint64_t)h->ctx->cfg.max_upload + (64u << 20)) return MHD_NO;
        return MHD_YES;
    }
    if (rq->queued) return MHD_YES;
    if (rq->offloaded) {
        if (!rq->ready) return MHD_YES; /* not ours to answer yet */
        rq->offloaded = 0;
        return send_resp(rq, &rq->resp);
    }
    srv_watch_handling(rq->wc);
    if (strcmp(rq->method, "POST") != 0) {
        if (first_checks(rq, &resp)) return send_resp(rq, &resp);
        /* a DELETE waits for its job to stop: off the loop (a POST is, by end_upload) */
        if (!strcmp(rq->method, "DELETE") && offload(rq) == 0) return MHD_YES;
        srv_route_dispatch(&rq->req, &resp);
        return send_resp(rq, &resp);
    }
    end_upload(rq, &resp);
    if (rq->offloaded) return MHD_YES;
    return send_resp(rq, &resp);
}

/* The address of sa as text ("" for other families), for the log. */
static void address_text(const struct sockaddr *sa, char *addr, size_t n)
{
    addr[0] = 0;
    if (sa && sa->sa_family == AF_INET)
        inet_ntop(AF_INET, &((const struct sockaddr_in *)(const void *)sa)->sin_addr, addr, (socklen_t)n);
    else if (sa && sa->sa_family == AF_INET6)
        inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)(const void *)sa)->sin6_addr, addr, (socklen_t)n);
}

static void client_address(struct MHD_Connection *conn, char *addr, size_t n)
{
    const union MHD_ConnectionInfo *ci = MHD_get_connection_info(conn, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
    address_text(ci ? ci->client_addr : NULL, addr, n);
}

static void on_completed(void *cls, struct MHD_Connection *conn, void **con_cls, enum MHD_RequestTerminationCode toe)
{
    srv_http *h = cls;
    srv_watch_idle(watch_of(conn));
    request *rq = *con_cls;
    if (!rq) return;
    *con_cls = NULL;
    double secs = (double)(srv_mono_us() - rq->t0) / 1e6;
    char addr[64];
    client_address(conn, addr, sizeof addr);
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
    if (rq->inflight) srv_inflight_give(h->inflight, rq->inflight);
    srv_spool_free(rq->spool);
    srv_resp_clear(&rq->resp);
    free(rq->req.owned);
    free(rq);
}

static void on_connection(void *cls, struct MHD_Connection *conn, void **socket_context,
                          enum MHD_ConnectionNotificationCode code)
{
    srv_http *h = cls;
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
        const union MHD_ConnectionInfo *ci = MHD_get_connection_info(conn, MHD_CONNECTION_INFO_CONNECTION_FD);
        *socket_context = ci ? srv_watch_add(h->watch, ci->connect_fd) : NULL;
        return;
    }
    srv_watch_remove(h->watch, *socket_context);
    *socket_context = NULL;
    if (h->gate) {
        const union MHD_ConnectionInfo *ci = MHD_get_connection_info(conn, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
        if (ci && ci->client_addr) srv_gate_closed(h->gate, ci->client_addr);
    }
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

/* The gate's callbacks: hand a checked socket to a loop; log an answer. */
static int gate_handoff(void *user, int fd, const struct sockaddr *sa, socklen_t len)
{
    srv_http *h = user;
    unsigned i = atomic_fetch_add(&h->next, 1) % (unsigned)h->nd;
    return MHD_add_connection(h->d[i], fd, sa, len) == MHD_YES ? 0 : -1;
}

static void gate_answered(void *user, const struct sockaddr *sa, const srv_head_verdict *v, double secs)
{
    srv_http *h = user;
    char addr[64];
    address_text(sa, addr, sizeof addr);
    srv_log_emit(h->ctx->log, "info", "request",
                 json_pack("{s:s,s:s,s:s,s:i,s:s,s:f,s:s,s:s}", "method", v->method, "path", v->path, "route",
                           "other", "status", v->status, "code", v->code ? v->code : "", "duration_ms", secs * 1e3,
                           "remote", addr, "refused_by", "gate"));
    srv_metrics_request(h->ctx->metrics, SRV_ROUTE_NONE, v->status, secs);
}

static void watch_closed(void *user, const char *why, double secs, size_t bytes)
{
    srv_http *h = user;
    srv_log_emit(h->ctx->log, "warn", "connection.cut",
                 json_pack("{s:s,s:f,s:I}", "reason", why, "phase_seconds", secs, "body_bytes", (json_int_t)bytes));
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

/* Raise the soft limit on descriptors so that --max-connections fits (each
 * connection is one; the store, logs and spool files need some more). */
static void fit_fd_limit(srv_ctx *ctx)
{
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) != 0) return;
    rlim_t want = (rlim_t)ctx->cfg.max_connections + 256;
    if (rl.rlim_cur >= want) return;
    rlim_t was = rl.rlim_cur;
    rl.rlim_cur = want < rl.rlim_max ? want : rl.rlim_max;
    setrlimit(RLIMIT_NOFILE, &rl);
    if (rl.rlim_cur < want)
        srv_log_emit(ctx->log, "warn", "limits.descriptors",
                     json_pack("{s:I,s:I,s:I}", "soft_limit_was", (json_int_t)was, "now", (json_int_t)rl.rlim_cur,
                               "max_connections_need", (json_int_t)want));
}

/* --max-inflight's default: a quarter of the data directory's free space,
 * at least one upload of --max-upload. */
static int64_t inflight_cap(const srv_ctx *ctx)
{
    int64_t cap = ctx->cfg.max_inflight;
    if (cap <= 0) {
        struct statvfs v;
        cap = statvfs(ctx->cfg.data_dir, &v) == 0 ? (int64_t)((double)v.f_bavail * (double)v.f_frsize / 4) : 0;
    }
    return cap < ctx->cfg.max_upload ? ctx->cfg.max_upload : cap;
}

/* The plain-HTTP listening socket for the gate. */
static cm_status open_listener(const srv_ctx *ctx, const struct sockaddr_storage *ss, socklen_t len, int *fd_out,
                               int *port, cm_error *err)
{
    int fd = socket(ss->ss_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) return cm_fail(err, CM_ERR_IO, 0, -1, "cannot make a socket for %s: %s", ctx->cfg.listen, strerror(errno));
    int one = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (bind(fd, (const struct sockaddr *)ss, len) != 0 || listen(fd, 1024) != 0) {
        int e = errno;
        close(fd);
        return cm_fail(err, CM_ERR_IO, 0, -1, "cannot listen on %s: %s", ctx->cfg.listen, strerror(e));
    }
    struct sockaddr_storage got;
    socklen_t glen = sizeof got;
    *port = 0;
    if (getsockname(fd, (struct sockaddr *)&got, &glen) == 0)
        *port = ntohs(got.ss_family == AF_INET6 ? ((struct sockaddr_in6 *)(void *)&got)->sin6_port
                                                : ((struct sockaddr_in *)(void *)&got)->sin_port);
    *fd_out = fd;
    return CM_OK;
}

static struct MHD_Daemon *start_daemon(srv_http *h, unsigned flags, const struct sockaddr_storage *ss, int pool)
{
    srv_ctx *ctx = h->ctx;
    struct MHD_OptionItem o[20];
    int n = 0;
#define OPT(k, v, p) (o[n].option = (k), o[n].value = (intptr_t)(v), o[n].ptr_value = (p), n++)
    OPT(MHD_OPTION_EXTERNAL_LOGGER, on_mhd_log, h);
    OPT(MHD_OPTION_NOTIFY_COMPLETED, on_completed, h);
    OPT(MHD_OPTION_NOTIFY_CONNECTION, on_connection, h);
    OPT(MHD_OPTION_URI_LOG_CALLBACK, on_uri, h);
    OPT(MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)(ctx->cfg.connection_timeout + 0.5), NULL);
    OPT(MHD_OPTION_CONNECTION_LIMIT, (unsigned)ctx->cfg.max_connections, NULL);
    OPT(MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)MHD_MEMORY_LIMIT, NULL);
    if (ss) {
        OPT(MHD_OPTION_SOCK_ADDR, 0, (void *)ss);
        OPT(MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)ctx->cfg.per_ip_connections, NULL);
        OPT(MHD_OPTION_LISTENING_ADDRESS_REUSE, 1, NULL);
    }
    if (pool > 1) OPT(MHD_OPTION_THREAD_POOL_SIZE, (unsigned)pool, NULL);
    if (h->cert) {
        OPT(MHD_OPTION_HTTPS_MEM_KEY, 0, h->key);
        OPT(MHD_OPTION_HTTPS_MEM_CERT, 0, h->cert);
    }
    OPT(MHD_OPTION_END, 0, NULL);
#undef OPT
    return MHD_start_daemon(flags, 0, NULL, NULL, on_request, h, MHD_OPTION_ARRAY, o, MHD_OPTION_END);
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
    pthread_mutex_init(&h->mu, NULL);
    pthread_condattr_t ca; /* srv_http_stop's deadline is monotonic */
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&h->cv, &ca);
    pthread_condattr_destroy(&ca);
    atomic_init(&h->next, 0);
    fit_fd_limit(ctx);
    snprintf(h->spool_dir, sizeof h->spool_dir, "%s/tmp", ctx->cfg.data_dir);
    if (mkdir(h->spool_dir, 0700) != 0 && errno != EEXIST) {
        s = cm_fail(err, CM_ERR_IO, 0, -1, "cannot create %s for uploads: %s", h->spool_dir, strerror(errno));
        goto fail;
    }
    h->inflight = srv_inflight_create(inflight_cap(ctx));
    srv_watch_config wc = {ctx->cfg.header_timeout, ctx->cfg.connection_timeout, (double)ctx->cfg.min_upload_rate,
                           UPLOAD_RATE_WINDOW, watch_closed, h};
    h->watch = srv_watch_create(&wc);
    if (!h->inflight || !h->watch) {
        s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory starting the HTTP layer");
        goto fail;
    }
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_ALLOW_SUSPEND_RESUME | MHD_USE_ERROR_LOG;
    int loops = ctx->cfg.http_threads < 1 ? 1 : ctx->cfg.http_threads > 64 ? 64 : ctx->cfg.http_threads;
    if (ctx->cfg.tls_cert[0]) {
        if (MHD_is_feature_supported(MHD_FEATURE_TLS) != MHD_YES) {
            s = cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "this libmicrohttpd was built without TLS");
            goto fail;
        }
        h->cert = read_text_file(ctx->cfg.tls_cert, err);
        h->key = h->cert ? read_text_file(ctx->cfg.tls_key, err) : NULL;
        if (!h->cert || !h->key) {
            s = err ? err->status : CM_ERR_IO;
            goto fail;
        }
        flags |= MHD_USE_TLS | (ss.ss_family == AF_INET6 ? MHD_USE_IPv6 : 0);
        h->d[0] = start_daemon(h, flags, &ss, loops);
        h->nd = h->d[0] ? 1 : 0;
        const union MHD_DaemonInfo *di = h->nd ? MHD_get_daemon_info(h->d[0], MHD_DAEMON_INFO_BIND_PORT) : NULL;
        h->port = di ? (int)di->port : 0;
        if (!h->nd) {
            s = cm_fail(err, CM_ERR_IO, 0, -1, "cannot listen on %s (address in use, or not allowed)", ctx->cfg.listen);
            goto fail;
        }
    } else {
        for (h->nd = 0; h->nd < loops; h->nd++) {
            h->d[h->nd] = start_daemon(h, flags | MHD_USE_NO_LISTEN_SOCKET, NULL, 1);
            if (!h->d[h->nd]) {
                s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "cannot start HTTP loop %d of %d", h->nd + 1, loops);
                goto fail;
            }
        }
        srv_gate_config gc;
        memset(&gc, 0, sizeof gc);
        s = open_listener(ctx, &ss, slen, &gc.listen_fd, &h->port, err);
        if (s) goto fail;
        gc.header_timeout = ctx->cfg.header_timeout;
        gc.idle_timeout = ctx->cfg.connection_timeout;
        gc.max_connections = ctx->cfg.max_connections;
        gc.per_ip = ctx->cfg.per_ip_connections;
        gc.handoff = gate_handoff;
        gc.answered = gate_answered;
        gc.user = h;
        s = srv_gate_start(&gc, &h->gate, err);
        if (s) goto fail;
    }
    *out = h;
    return CM_OK;
fail:
    srv_http_stop(h);
    return s;
}

int srv_http_port(const srv_http *h) { return h ? h->port : 0; }

int64_t srv_http_inflight_cap(const srv_http *h) { return h ? srv_inflight_cap(h->inflight) : 0; }

void srv_http_stop(srv_http *h)
{
    if (!h) return;
    srv_gate_stop(h->gate); /* no new connections */
    /* handlers running off the loops resume their connections when done
     * (their waits end: main woke every waiter before stopping us) */
    int64_t until = srv_mono_us() + 90 * 1000000LL;
    struct timespec ts = {(time_t)(until / 1000000), (long)(until % 1000000) * 1000};
    pthread_mutex_lock(&h->mu);
    while (h->offloaded > 0 && pthread_cond_timedwait(&h->cv, &h->mu, &ts) != ETIMEDOUT) {}
    pthread_mutex_unlock(&h->mu);
    for (int i = 0; i < h->nd; i++) MHD_stop_daemon(h->d[i]);
    srv_watch_free(h->watch);
    srv_gate_free(h->gate);
    srv_inflight_free(h->inflight);
    pthread_cond_destroy(&h->cv);
    pthread_mutex_destroy(&h->mu);
    free(h->cert);
    free(h->key);
    free(h);
}
