/* redis_conn.c - the URL parser and the connection pool of redis_conn.h.
 *
 * The pool is an array of slots under one mutex; a thread takes a free
 * slot (waiting on a condition variable, at most the command timeout, when
 * all are taken), runs its command without the lock, and gives the slot
 * back. The slot's hiredis context is made lazily and dropped on any
 * connection error, so the next user reconnects; the backoff after a failed
 * connect is shared by the whole pool (one Redis, one verdict).
 */
#include "redis_conn.h"
#include "circlemap_error.h"
#include "store.h"
#include "util.h"
#include <errno.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define BACKOFF_MIN_US 100000
#define BACKOFF_MAX_US 5000000
#define MAX_ARGS 64

typedef struct slot {
    redisContext *c;
    int busy;
} slot;

struct srv_redis {
    srv_redis_url url;
    char where[300];
    char *password;
    struct timeval tv;
    int64_t timeout_us;
    pthread_mutex_t mu;
    pthread_cond_t freed;
    slot *slots;
    int nslots;
    int64_t next_try_mono; /* after a failed connect: no attempt before this */
    int64_t backoff_us;
    char last_error[200];
};

cm_status srv_redis_url_parse(const char *url, srv_redis_url *out, cm_error *err)
{
    memset(out, 0, sizeof *out);
    if (!url) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "redis URL: none given");
    if (!strncmp(url, "rediss://", 9))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "redis URL '%.200s': rediss:// (TLS) is not supported: this build's hiredis (Debian 12: "
                       "0.14.1) has no TLS; use redis:// on a private network or through a TLS tunnel", url);
    if (strncmp(url, "redis://", 8) != 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "redis URL '%.200s': must start with redis://", url);
    const char *p = url + 8, *host_end, *after;
    const char *slash = strchr(p, '/');
    const char *at = strchr(p, '@');
    if (at && (!slash || at < slash))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "redis URL: a user or password in the URL is refused (it would show in process lists "
                       "and logs): give the password in --redis-password-file");
    if (*p == '[') {
        host_end = strchr(p, ']');
        if (!host_end || host_end == p + 1)
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "redis URL '%.200s': unterminated [IPv6] host", url);
        p++;
        after = host_end + 1;
    } else {
        host_end = p + strcspn(p, ":/?#");
        after = host_end;
    }
    size_t hn = (size_t)(host_end - p);
    if (hn == 0) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "redis URL '%.200s': no host", url);
    if (hn >= sizeof out->host) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "redis URL: host longer than %zu bytes", sizeof out->host - 1);
    memcpy(out->host, p, hn);
    out->host[hn] = 0;
    out->port = 6379;
    p = after;
    if (*p == ':') {
        char *end;
        errno = 0;
        long v = strtol(p + 1, &end, 10);
        if (end == p + 1 || errno || v < 1 || v > 65535)
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "redis URL '%.200s': the port must be 1 to 65535", url);
        out->port = (int)v;
        p = end;
    }
    if (*p == '/') {
        p++;
        if (*p) {
            char *end;
            errno = 0;
            long v = strtol(p, &end, 10);
            if (end == p || errno || v < 0 || v > 1000000 || *end || *p == '-' || *p == '+')
                return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                               "redis URL '%.200s': the database after the host must be a whole number >= 0", url);
            out->db = (int)v;
            p = end;
        }
    }
    if (*p) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "redis URL '%.200s': unexpected '%.40s' (the form is redis://HOST:PORT/DB)", url, p);
    return CM_OK;
}

cm_status srv_redis_read_password(const char *path, char **out, cm_error *err)
{
    *out = NULL;
    FILE *f = fopen(path, "r");
    if (!f) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "--redis-password-file %s: %s", path, strerror(errno));
    char buf[1024];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    int bad = ferror(f);
    fclose(f);
    buf[n] = 0;
    size_t len = strcspn(buf, "\r\n");
    buf[len] = 0;
    if (bad || len == 0) {
        memset(buf, 0, sizeof buf);
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "--redis-password-file %s: %s", path,
                       bad ? "cannot be read" : "empty first line");
    }
    *out = strdup(buf);
    memset(buf, 0, sizeof buf);
    if (!*out) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory reading --redis-password-file");
    return CM_OK;
}

cm_status srv_redis_create(const srv_redis_url *url, const char *password, double timeout_s, int pool,
                           srv_redis **out, cm_error *err)
{
    *out = NULL;
    if (pool < 1 || !(timeout_s > 0))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "redis: pool of %d connections, timeout %g s", pool, timeout_s);
    srv_redis *r = calloc(1, sizeof *r);
    if (!r) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "redis: out of memory");
    r->slots = calloc((size_t)pool, sizeof *r->slots);
    r->password = password && *password ? strdup(password) : NULL;
    if (!r->slots || (password && *password && !r->password)) {
        free(r->slots);
        free(r->password);
        free(r);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "redis: out of memory");
    }
    r->url = *url;
    r->nslots = pool;
    r->timeout_us = (int64_t)(timeout_s * 1e6);
    r->tv.tv_sec = (time_t)(r->timeout_us / 1000000);
    r->tv.tv_usec = (suseconds_t)(r->timeout_us % 1000000);
    r->backoff_us = BACKOFF_MIN_US;
    snprintf(r->where, sizeof r->where, strchr(url->host, ':') ? "[%s]:%d/%d" : "%s:%d/%d", url->host, url->port,
             url->db);
    pthread_mutex_init(&r->mu, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&r->freed, &ca);
    pthread_condattr_destroy(&ca);
    *out = r;
    return CM_OK;
}

void srv_redis_free(srv_redis *r)
{
    if (!r) return;
    for (int i = 0; i < r->nslots; i++)
        if (r->slots[i].c) redisFree(r->slots[i].c);
    free(r->slots);
    if (r->password) {
        memset(r->password, 0, strlen(r->password));
        free(r->password);
    }
    pthread_cond_destroy(&r->freed);
    pthread_mutex_destroy(&r->mu);
    free(r);
}

const char *srv_redis_where(const srv_redis *r) { return r->where; }

/* An error reply that may pass by itself (see redis_conn.h). */
static int transient_reply(const char *s)
{
    static const char *const PREFIXES[] = {"OOM", "READONLY", "LOADING", "MASTERDOWN", "BUSY", "NOAUTH",
                                           "WRONGPASS", "MISCONF", "TRYAGAIN", "CLUSTERDOWN", "NOREPLICAS"};
    for (size_t i = 0; i < sizeof PREFIXES / sizeof PREFIXES[0]; i++)
        if (!strncmp(s, PREFIXES[i], strlen(PREFIXES[i]))) return 1;
    return 0;
}

static cm_status unavailable(cm_error *err, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
static cm_status unavailable(cm_error *err, const char *fmt, ...)
{
    char msg[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    cm_fail(err, CM_ERR_IO, 0, -1, "%s", msg);
    srv_store_mark_unavailable(err);
    return CM_ERR_IO;
}

/* Take a free slot, waiting at most the timeout; -1 when none came free. */
static int take_slot(srv_redis *r)
{
    int64_t deadline = srv_mono_us() + r->timeout_us;
    pthread_mutex_lock(&r->mu);
    for (;;) {
        for (int i = 0; i < r->nslots; i++)
            if (!r->slots[i].busy) {
                r->slots[i].busy = 1;
                pthread_mutex_unlock(&r->mu);
                return i;
            }
        struct timespec ts = {(time_t)(deadline / 1000000), (long)(deadline % 1000000) * 1000};
        if (pthread_cond_timedwait(&r->freed, &r->mu, &ts) == ETIMEDOUT) break;
    }
    pthread_mutex_unlock(&r->mu);
    return -1;
}

static void give_slot(srv_redis *r, int i)
{
    pthread_mutex_lock(&r->mu);
    r->slots[i].busy = 0;
    pthread_cond_signal(&r->freed);
    pthread_mutex_unlock(&r->mu);
}

/* Note a failed connect (backoff) or a good one (reset), under the lock. */
static void connect_result(srv_redis *r, int ok, const char *why)
{
    pthread_mutex_lock(&r->mu);
    if (ok) {
        r->backoff_us = BACKOFF_MIN_US;
        r->next_try_mono = 0;
    } else {
        r->next_try_mono = srv_mono_us() + r->backoff_us;
        r->backoff_us = r->backoff_us * 2 > BACKOFF_MAX_US ? BACKOFF_MAX_US : r->backoff_us * 2;
        snprintf(r->last_error, sizeof r->last_error, "%.190s", why);
    }
    pthread_mutex_unlock(&r->mu);
}

/* A simple command on a fresh context during the handshake; 0 ok. */
static int handshake(redisContext *c, int argc, const char **argv, char *why, size_t why_len)
{
    redisReply *rep = redisCommandArgv(c, argc, argv, NULL);
    if (!rep) {
        snprintf(why, why_len, "%s: %s", argv[0], c->errstr[0] ? c->errstr : "no reply");
        return -1;
    }
    int bad = rep->type == REDIS_REPLY_ERROR;
    if (bad) snprintf(why, why_len, "%s refused: %.150s", argv[0], rep->str ? rep->str : "");
    freeReplyObject(rep);
    return bad ? -1 : 0;
}

/* Make the slot's connection if it has none; 0 ok. */
static cm_status ensure_connected(srv_redis *r, slot *s, cm_error *err)
{
    if (s->c) return CM_OK;
    pthread_mutex_lock(&r->mu);
    int64_t wait = r->next_try_mono - srv_mono_us();
    char last[200];
    snprintf(last, sizeof last, "%s", r->last_error);
    pthread_mutex_unlock(&r->mu);
    if (wait > 0)
        return unavailable(err, "redis at %s is unreachable (%s); next attempt in %lld ms", r->where, last,
                           (long long)(wait / 1000));
    char why[200] = "";
    redisContext *c = redisConnectWithTimeout(r->url.host, r->url.port, r->tv);
    if (!c || c->err) {
        snprintf(why, sizeof why, "connect: %s", c ? c->errstr : "out of memory");
        if (c) redisFree(c);
        connect_result(r, 0, why);
        return unavailable(err, "redis at %s is unreachable (%s)", r->where, why);
    }
    redisSetTimeout(c, r->tv);
    redisEnableKeepAlive(c);
    int bad = 0;
    if (r->password) {
        const char *a[2] = {"AUTH", r->password};
        bad = handshake(c, 2, a, why, sizeof why);
    }
    if (!bad && r->url.db != 0) {
        char db[16];
        snprintf(db, sizeof db, "%d", r->url.db);
        const char *a[2] = {"SELECT", db};
        bad = handshake(c, 2, a, why, sizeof why);
    }
    if (bad) {
        redisFree(c);
        connect_result(r, 0, why);
        return unavailable(err, "redis at %s: %s", r->where, why);
    }
    connect_result(r, 1, NULL);
    s->c = c;
    return CM_OK;
}

cm_status srv_redis_command(srv_redis *r, int argc, const char **argv, const size_t *lens, int retry,
                            redisReply **reply, cm_error *err)
{
    *reply = NULL;
    int i = take_slot(r);
    if (i < 0)
        return unavailable(err, "redis at %s: every one of the %d connections stayed busy for %g s", r->where,
                           r->nslots, (double)r->timeout_us / 1e6);
    slot *s = &r->slots[i];
    cm_status st = CM_OK;
    for (int attempt = 0;; attempt++) {
        int reused = s->c != NULL;
        if ((st = ensure_connected(r, s, err)) != CM_OK) break;
        redisReply *rep = redisCommandArgv(s->c, argc, argv, lens);
        if (rep) {
            if (rep->type == REDIS_REPLY_ERROR) {
                const char *msg = rep->str ? rep->str : "";
                if (transient_reply(msg)) st = unavailable(err, "redis at %s: %.20s: %.300s", r->where, argv[0], msg);
                else st = cm_fail(err, CM_ERR_IO, 0, -1, "redis at %s: %.20s: %.300s", r->where, argv[0], msg);
                freeReplyObject(rep);
            } else {
                *reply = rep;
            }
            break;
        }
        int e = errno, cerr = s->c->err;
        char why[160];
        snprintf(why, sizeof why, "%s", s->c->errstr[0] ? s->c->errstr : "no reply");
        redisFree(s->c);
        s->c = NULL;
        int timed_out = cerr == REDIS_ERR_IO && (e == EAGAIN || e == EWOULDBLOCK);
        /* a connection Redis closed while it sat in the pool (a restart,
         * its timeout setting) fails at its next use: once more, afresh */
        if (retry && reused && !timed_out && attempt == 0) continue;
        st = unavailable(err, "redis at %s: %.20s: %s%s", r->where, argv[0], timed_out ? "no answer within the timeout: " : "",
                         why);
        break;
    }
    give_slot(r, i);
    return st;
}

cm_status srv_redis_commandv(srv_redis *r, int retry, redisReply **reply, cm_error *err, int argc, ...)
{
    const char *argv[MAX_ARGS];
    if (argc < 1 || argc > MAX_ARGS) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "redis: %d arguments", argc);
    va_list ap;
    va_start(ap, argc);
    for (int i = 0; i < argc; i++) argv[i] = va_arg(ap, const char *);
    va_end(ap);
    return srv_redis_command(r, argc, argv, NULL, retry, reply, err);
}

cm_status srv_redis_eval(srv_redis *r, const char *script, int nkeys, const char **keys, int nargs,
                         const char **args, const size_t *lens, int retry, redisReply **reply, cm_error *err)
{
    const char *argv[19];
    size_t alen[19];
    if (nkeys < 0 || nargs < 0 || nkeys + nargs > 16)
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "redis: EVAL with %d keys and %d arguments", nkeys, nargs);
    char nk[8];
    snprintf(nk, sizeof nk, "%d", nkeys);
    int argc = 0;
    argv[argc] = "EVAL", alen[argc++] = 4;
    argv[argc] = script, alen[argc++] = strlen(script);
    argv[argc] = nk, alen[argc++] = strlen(nk);
    for (int i = 0; i < nkeys; i++) argv[argc] = keys[i], alen[argc++] = strlen(keys[i]);
    for (int i = 0; i < nargs; i++) argv[argc] = args[i], alen[argc++] = lens ? lens[i] : strlen(args[i]);
    return srv_redis_command(r, argc, argv, alen, retry, reply, err);
}
