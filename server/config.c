/* config.c - the flag table of circlemapd and its parser (see config.h).
 *
 * One table row per setting gives the flag, the environment variable, the
 * kind of value, the default and the help line, so --help, the environment
 * and the flags can never disagree about what exists. */
#include "config.h"
#include "circlemap.h"
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef enum kind { K_STRING, K_SIZE, K_COUNT, K_COUNT64, K_SECONDS } kind;

typedef struct option_row {
    const char *flag;      /* without the leading "--" */
    kind kind;
    size_t offset;         /* into srv_config */
    size_t size;           /* of a K_STRING field */
    long long min;         /* K_COUNT/K_COUNT64/K_SIZE: smallest accepted value */
    const char *def;       /* default as text; NULL: computed (workers) or empty */
    const char *help;
} option_row;

#define STR(f) K_STRING, offsetof(srv_config, f), sizeof(((srv_config *)0)->f), 0
#define NUM(k, f, lo) k, offsetof(srv_config, f), 0, lo

static const option_row ROWS[] = {
    {"listen", STR(listen), "127.0.0.1:8080", "address to listen on, HOST:PORT or [IPv6]:PORT (port 0: any free port)"},
    {"data-dir", STR(data_dir), "./data", "directory for jobs and results (created if missing); with --store redis://, only the spool of uploads being received"},
    {"store", STR(store), "", "where jobs live: dir:PATH (the same as --data-dir PATH) or redis://HOST:PORT[/DB], shared by any number of daemons (no TLS: rediss:// is refused; see docs/scale-out.md) (default: --data-dir)"},
    {"redis-password-file", STR(redis_password_file), "", "file whose first line is the Redis password (AUTH); never give it on the command line"},
    {"lease-seconds", NUM(K_SECONDS, lease_seconds, 0), "15", "with --store redis://: a running job's lease, renewed every third of it; a daemon that stops renewing (killed, paused, cut off) loses the job to another daemon this long after its last renewal"},
    {"redis-timeout", NUM(K_SECONDS, redis_timeout, 0), "5", "connecting to Redis and each command may take this long before the store counts as unavailable (503 store_unavailable)"},
    {"workers", NUM(K_COUNT, workers, 1), NULL, "jobs run at once (default: the number of cores)"},
    {"queue-length", NUM(K_COUNT, queue_length, 1), "64", "jobs that may wait; more are refused with 429"},
    {"max-upload", NUM(K_SIZE, max_upload, 1), "256M", "largest request body, bytes (K/M/G suffixes); 413 beyond"},
    {"max-faces", NUM(K_COUNT64, max_faces, 1), "5000000", "largest mesh, triangles; 422 beyond"},
    {"max-memory", NUM(K_SIZE, max_memory, 0), NULL, "memory the running jobs may need together, by their estimates (K/M/G suffixes); more waits, a job needing more alone is refused with 422 too_large (default: the cgroup's memory limit, else 80 % of RAM, less 256M for the daemon)"},
    {"job-timeout", NUM(K_SECONDS, job_timeout, 0), "30m", "a job running longer is stopped and fails (s/m/h/d; 0: no limit)"},
    {"result-ttl", NUM(K_SECONDS, result_ttl, 0), "24h", "finished jobs and their results are deleted this long after they end (0: never)"},
    {"drain-seconds", NUM(K_SECONDS, drain_seconds, 0), "30", "at SIGTERM/SIGINT, running jobs get this long to finish before they are re-queued"},
    {"max-wait", NUM(K_SECONDS, max_wait, 0), "60", "cap of Prefer: wait=N, seconds"},
    {"max-attempts", NUM(K_COUNT, max_attempts, 1), "3", "runs of a job cut short by a crash, a restart or a full disk before it is failed"},
    {"connection-timeout", NUM(K_SECONDS, connection_timeout, 1), "30", "idle connections are closed after this many seconds"},
    {"header-timeout", NUM(K_SECONDS, header_timeout, 1), "10", "a request head must arrive within this long from the connection's start (a kept-alive request: from its request line); 408 and closed otherwise"},
    {"min-upload-rate", NUM(K_SIZE, min_upload_rate, 0), "1K", "an upload averaging fewer bytes/s over any 10 s window is cut off (K/M suffixes; 0: no minimum)"},
    {"max-inflight", NUM(K_SIZE, max_inflight, 0), NULL, "upload bytes being received at once, all connections together; 503 uploads_in_flight beyond (default: a quarter of the data directory's free space at start-up, at least --max-upload)"},
    {"http-threads", NUM(K_COUNT, http_threads, 1), "4", "threads serving HTTP connections, each an epoll loop (slow work runs on threads of its own)"},
    {"max-connections", NUM(K_COUNT, max_connections, 1), "4096", "connections at once (waiting for their head or served)"},
    {"per-ip-connections", NUM(K_COUNT, per_ip_connections, 0), "32", "connections at once from one address (0: no limit)"},
    {"token-file", STR(token_file), "", "file of bearer tokens, one per line; when set every job request needs one"},
    {"tls-cert", STR(tls_cert), "", "PEM certificate: serve HTTPS (with --tls-key)"},
    {"tls-key", STR(tls_key), "", "PEM private key for --tls-cert"},
};
#define NROWS (sizeof ROWS / sizeof ROWS[0])

int srv_parse_size(const char *s, int64_t *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || errno || !isfinite(v) || v < 0) return -1;
    double mul = 1;
    if (*end) {
        char u = *end;
        if (u == 'k' || u == 'K') mul = 1024.0;
        else if (u == 'm' || u == 'M') mul = 1024.0 * 1024;
        else if (u == 'g' || u == 'G') mul = 1024.0 * 1024 * 1024;
        else if (u != 'b' && u != 'B') return -1;
        end++;
        if (mul > 1 && (!strcmp(end, "iB") || !strcmp(end, "ib") || !strcmp(end, "B") || !strcmp(end, "b")))
            end += strlen(end);
        if (*end) return -1;
    }
    v *= mul;
    if (v > 9.0e18) return -1;
    *out = (int64_t)v;
    return 0;
}

int srv_parse_duration(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || errno || !isfinite(v) || v < 0) return -1;
    if (*end) {
        if (end[1]) return -1;
        switch (*end) {
        case 's': break;
        case 'm': v *= 60; break;
        case 'h': v *= 3600; break;
        case 'd': v *= 86400; break;
        default: return -1;
        }
    }
    *out = v;
    return 0;
}

static void env_name(const char *flag, char *out, size_t n)
{
    size_t k = (size_t)snprintf(out, n, "CIRCLEMAPD_");
    for (; *flag && k + 1 < n; flag++) out[k++] = *flag == '-' ? '_' : (char)(*flag & ~0x20);
    out[k] = 0;
}

static int set_value(srv_config *c, const option_row *r, const char *v, const char *from,
                     char *msg, size_t msg_len)
{
    char *base = (char *)c + r->offset;
    switch (r->kind) {
    case K_STRING:
        if (strlen(v) >= r->size) {
            snprintf(msg, msg_len, "%s: value too long (%zu bytes, at most %zu)", from, strlen(v), r->size - 1);
            return -1;
        }
        memcpy(base, v, strlen(v) + 1);
        return 0;
    case K_SIZE: {
        int64_t x;
        if (srv_parse_size(v, &x) != 0 || x < r->min) {
            snprintf(msg, msg_len, "%s: '%s' is not a size of at least %lld bytes (e.g. 64M)", from, v, r->min);
            return -1;
        }
        *(int64_t *)base = x;
        return 0;
    }
    case K_COUNT:
    case K_COUNT64: {
        char *end;
        errno = 0;
        long long x = strtoll(v, &end, 10);
        if (end == v || *end || errno || x < r->min || x > 2000000000LL) {
            snprintf(msg, msg_len, "%s: '%s' is not a whole number >= %lld", from, v, r->min);
            return -1;
        }
        if (r->kind == K_COUNT64) *(int64_t *)base = x;
        else *(int *)base = (int)x;
        return 0;
    }
    case K_SECONDS: {
        double x;
        if (srv_parse_duration(v, &x) != 0 || x < (double)r->min) {
            snprintf(msg, msg_len, "%s: '%s' is not a duration (e.g. 30, 90s, 10m, 24h)", from, v);
            return -1;
        }
        *(double *)base = x;
        return 0;
    }
    }
    return -1;
}

void srv_config_usage(FILE *out)
{
    fprintf(out,
            "usage: circlemapd [options]\n\n"
            "circlemapd serves circlemap (discrete conformal UV maps with circle patterns)\n"
            "as an HTTP job service: POST /v1/jobs, GET /v1/jobs/{id}, ... (see\n"
            "GET /v1/openapi.json). Every option can also be set with the environment\n"
            "variable shown; a flag wins over its variable.\n\noptions:\n");
    for (size_t i = 0; i < NROWS; i++) {
        char env[64];
        env_name(ROWS[i].flag, env, sizeof env);
        fprintf(out, "  --%-20s %s\n  %-22s   env %s", ROWS[i].flag, ROWS[i].help, "", env);
        if (ROWS[i].def && *ROWS[i].def) fprintf(out, ", default %s", ROWS[i].def);
        fputc('\n', out);
    }
    fprintf(out, "  --help                 this text\n  --version              the version\n\n"
                 "signals: SIGTERM/SIGINT drain (no new jobs, running ones get --drain-seconds,\n"
                 "the rest stay queued on disk) and exit 0.\n");
}

int srv_config_load(srv_config *c, int argc, char **argv, FILE *out, char *msg, size_t msg_len)
{
    memset(c, 0, sizeof *c);
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    c->workers = cores > 0 ? (int)cores : 1;
    for (size_t i = 0; i < NROWS; i++)
        if (ROWS[i].def && set_value(c, &ROWS[i], ROWS[i].def, ROWS[i].flag, msg, msg_len) != 0)
            return -1; /* a bad default: a bug in the table */
    for (size_t i = 0; i < NROWS; i++) {
        char env[64];
        env_name(ROWS[i].flag, env, sizeof env);
        const char *v = getenv(env);
        if (v && set_value(c, &ROWS[i], v, env, msg, msg_len) != 0) return -1;
    }
    for (int a = 1; a < argc; a++) {
        const char *arg = argv[a];
        if (!strcmp(arg, "--help") || !strcmp(arg, "-h")) {
            srv_config_usage(out);
            return 1;
        }
        if (!strcmp(arg, "--version")) {
            fprintf(out, "circlemapd %s\n", CM_VERSION);
            return 1;
        }
        if (strncmp(arg, "--", 2) != 0) {
            snprintf(msg, msg_len, "unexpected argument '%s' (see --help)", arg);
            return -1;
        }
        const char *name = arg + 2, *eq = strchr(name, '=');
        size_t nlen = eq ? (size_t)(eq - name) : strlen(name);
        const option_row *r = NULL;
        for (size_t i = 0; i < NROWS; i++)
            if (strlen(ROWS[i].flag) == nlen && !strncmp(ROWS[i].flag, name, nlen)) r = &ROWS[i];
        if (!r) {
            snprintf(msg, msg_len, "unknown option '%s' (see --help)", arg);
            return -1;
        }
        const char *v = eq ? eq + 1 : NULL;
        if (!v) {
            if (a + 1 >= argc) {
                snprintf(msg, msg_len, "option --%s needs a value", r->flag);
                return -1;
            }
            v = argv[++a];
        }
        char from[64];
        snprintf(from, sizeof from, "--%s", r->flag);
        if (set_value(c, r, v, from, msg, msg_len) != 0) return -1;
    }
    if ((c->tls_cert[0] != 0) != (c->tls_key[0] != 0)) {
        snprintf(msg, msg_len, "--tls-cert and --tls-key go together");
        return -1;
    }
    if (!strncmp(c->store, "dir:", 4)) {
        if (!c->store[4] || strlen(c->store + 4) >= sizeof c->data_dir) {
            snprintf(msg, msg_len, "--store dir:PATH needs a path (of at most %zu bytes)", sizeof c->data_dir - 1);
            return -1;
        }
        memmove(c->data_dir, c->store + 4, strlen(c->store + 4) + 1);
    } else if (c->store[0] && strncmp(c->store, "redis://", 8) && strncmp(c->store, "rediss://", 9)) {
        snprintf(msg, msg_len, "--store '%.200s': give dir:PATH or redis://HOST:PORT[/DB]", c->store);
        return -1;
    }
    if (c->redis_password_file[0] && strncmp(c->store, "redis", 5)) {
        snprintf(msg, msg_len, "--redis-password-file goes with --store redis://...");
        return -1;
    }
    if (!(c->lease_seconds >= 0.3)) {
        snprintf(msg, msg_len, "--lease-seconds must be at least 0.3 s");
        return -1;
    }
    if (!(c->redis_timeout > 0)) {
        snprintf(msg, msg_len, "--redis-timeout must be more than 0 s");
        return -1;
    }
    if (!c->data_dir[0]) {
        snprintf(msg, msg_len, "--data-dir must not be empty");
        return -1;
    }
    return 0;
}
