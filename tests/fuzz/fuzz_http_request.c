/* fuzz_http_request.c - libFuzzer over the daemon's request path behind the
 * HTTP library: the route table (server/router.c) and every handler
 * (routes_jobs.c, routes_service.c) with a real context: the data-directory
 * store in a temporary folder, the job index, the queue (its worker a stub
 * that takes jobs off it without running them), metrics and logs.
 *
 * Input: "METHOD PATH[?QUERY]\n" then "Name: value\n" header lines, an
 * empty line, and the body (the rest). Query values are percent-decoded as
 * the HTTP library does. Besides memory safety it checks what every answer
 * promises (a broken promise traps):
 *  - a status from 200 to 599 (204 and 304 without a body);
 *  - every 4xx/5xx is application/problem+json whose JSON has a string
 *    "code" and the same "status";
 *  - an application/json answer is JSON.
 * Replay the seeds: ./fuzz_http_request -runs=1 tests/fuzz/corpus/http_request
 */
#define _XOPEN_SOURCE 700 /* nftw */
#include "server.h"
#include "router.h"
#include <ftw.h>
#include <jansson.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define MAXKV 32

typedef struct fuzz_req {
    srv_req q;
    char method[16], path[256];
    int nh, nq;
    char *hk[MAXKV], *hv[MAXKV], *qk[MAXKV], *qv[MAXKV];
} fuzz_req;

static srv_ctx CTX;
static char DIR_[64];

static const char *find(char *const *k, char *const *v, int n, const char *name, int icase)
{
    for (int i = 0; i < n; i++)
        if (icase ? !strcasecmp(k[i], name) : !strcmp(k[i], name)) return v[i];
    return NULL;
}

static const char *get_header(const srv_req *q, const char *name)
{
    const fuzz_req *f = (const fuzz_req *)q;
    return find(f->hk, f->hv, f->nh, name, 1);
}

static const char *get_query(const srv_req *q, const char *name)
{
    const fuzz_req *f = (const fuzz_req *)q;
    return find(f->qk, f->qv, f->nq, name, 0);
}

static void stub_run(void *user, srv_job *job)
{
    srv_ctx *c = user;
    srv_jobs_release(c->jobs, job);
}

static int rm_one(const char *p, const struct stat *sb, int flag, struct FTW *ftw)
{
    (void)sb;
    (void)flag;
    (void)ftw;
    return remove(p);
}

static void cleanup(void)
{
    if (DIR_[0]) nftw(DIR_, rm_one, 16, FTW_DEPTH | FTW_PHYS);
}

static void setup(void)
{
    char *argv[] = {"fuzz_http_request", NULL};
    char msg[256];
    if (srv_config_load(&CTX.cfg, 1, argv, stdout, msg, sizeof msg) != 0) abort();
    CTX.cfg.max_wait = 0;          /* Prefer: wait must not hold the fuzzer */
    CTX.cfg.max_upload = 1 << 20;
    CTX.cfg.max_faces = 20000;
    snprintf(DIR_, sizeof DIR_, "/tmp/cm-fuzz-http.XXXXXX");
    if (!mkdtemp(DIR_)) abort();
    atexit(cleanup);
    snprintf(CTX.cfg.data_dir, sizeof CTX.cfg.data_dir, "%s", DIR_);
    FILE *null = fopen("/dev/null", "w");
    CTX.log = srv_log_create(null ? null : stderr);
    pthread_mutex_init(&CTX.ready_mu, NULL);
    atomic_init(&CTX.draining, 0);
    cm_error err;
    if (srv_store_fs_open(DIR_, &CTX.store, &err) != CM_OK) abort();
    CTX.jobs = srv_jobs_create((int64_t)(CTX.cfg.result_ttl * 1e6));
    CTX.metrics = srv_metrics_create();
    CTX.queue = srv_queue_create(8, 1, stub_run, &CTX);
    if (!CTX.log || !CTX.jobs || !CTX.metrics || !CTX.queue) abort();
}

static int hexv(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
}

/* In place, as the HTTP library does for query parameters. */
static void unescape(char *s)
{
    char *o = s;
    for (; *s; s++) {
        if (*s == '%' && hexv(s[1]) >= 0 && hexv(s[2]) >= 0) {
            *o++ = (char)(hexv(s[1]) * 16 + hexv(s[2]));
            s += 2;
        } else if (*s == '+') {
            *o++ = ' ';
        } else {
            *o++ = *s;
        }
    }
    *o = 0;
}

static void check_response(const srv_resp *r)
{
    if (r->status < 200 || r->status > 599) __builtin_trap();
    if ((r->status == 204 || r->status == 304) && r->len) __builtin_trap();
    int json = r->content_type && !strcmp(r->content_type, "application/json");
    int problem = r->content_type && !strcmp(r->content_type, "application/problem+json");
    if (r->status >= 400 && !problem) __builtin_trap();
    if (json || problem) {
        json_error_t je;
        json_t *doc = json_loadb(r->body, r->len, 0, &je);
        if (!doc) __builtin_trap();
        if (problem && (!json_is_string(json_object_get(doc, "code")) ||
                        json_integer_value(json_object_get(doc, "status")) != r->status))
            __builtin_trap();
        json_decref(doc);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!CTX.store) setup();
    char *buf = malloc(size + 1);
    if (!buf) return 0;
    memcpy(buf, data, size);
    buf[size] = 0;
    fuzz_req f;
    memset(&f, 0, sizeof f);
    /* request line */
    char *line_end = memchr(buf, '\n', size);
    if (!line_end) {
        free(buf);
        return 0;
    }
    *line_end = 0;
    char *sp = strchr(buf, ' ');
    if (!sp || (size_t)(sp - buf) >= sizeof f.method) {
        free(buf);
        return 0;
    }
    memcpy(f.method, buf, (size_t)(sp - buf));
    char *target = sp + 1, *qm = strchr(target, '?');
    if (qm) *qm = 0;
    snprintf(f.path, sizeof f.path, "%s", target);
    if (qm)
        for (char *tok = strtok(qm + 1, "&"); tok && f.nq < MAXKV; tok = strtok(NULL, "&")) {
            char *eq = strchr(tok, '=');
            if (eq) *eq = 0;
            unescape(tok);
            f.qk[f.nq] = tok;
            f.qv[f.nq] = eq ? eq + 1 : tok + strlen(tok);
            if (eq) unescape(eq + 1);
            f.nq++;
        }
    /* headers up to an empty line; the body after it */
    char *p = line_end + 1, *end = buf + size;
    while (p < end) {
        char *nl = memchr(p, '\n', (size_t)(end - p));
        if (!nl) nl = end;
        *nl = 0;
        if (nl == p) {
            p = nl + 1;
            break;
        }
        char *colon = strchr(p, ':');
        if (colon && f.nh < MAXKV) {
            *colon = 0;
            char *v = colon + 1;
            while (*v == ' ') v++;
            f.hk[f.nh] = p;
            f.hv[f.nh] = v;
            f.nh++;
        }
        p = nl + 1;
    }
    const char *body = p < end ? p : "";
    size_t body_len = p < end ? (size_t)(end - p) : 0;

    srv_req *q = &f.q;
    q->ctx = &CTX;
    q->method = f.method;
    q->path = f.path;
    q->owner = "";
    q->header = get_header;
    q->query = get_query;
    q->route = srv_route_match(f.path, q->job_id, sizeof q->job_id);
    q->body = body;
    q->body_len = body_len;
    srv_resp r;
    memset(&r, 0, sizeof r);
    if (q->route != SRV_ROUTE_NONE && srv_route_method_allowed(q->route, f.method)) {
        if (!strcmp(f.method, "POST") && srv_h_jobs_precheck(q, &r) != 0) {
            /* refused from the headers alone */
        } else {
            srv_route_dispatch(q, &r);
        }
        check_response(&r);
    }
    srv_resp_clear(&r);
    free(q->owned);
    free(buf);
    return 0;
}
