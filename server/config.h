/* config.h - circlemapd's settings: command-line flags, each also an
 * environment variable (CIRCLEMAPD_<NAME>, upper case, '-' as '_'); a flag
 * wins over its variable, a variable over the default. `--help` prints the
 * table (srv_config_usage).
 *
 * Sizes accept a suffix K, M, G (powers of 1024; KiB, MiB, GiB too),
 * durations a suffix s, m, h, d (seconds when none; fractions allowed).
 */
#ifndef SRV_CONFIG_H
#define SRV_CONFIG_H
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

typedef struct srv_config {
    char listen[256];            /* HOST:PORT, [IPv6]:PORT; port 0 = any free port */
    char data_dir[1024];         /* the local store, or with --store redis:// the upload spool only */
    char store[1024];            /* "" or "dir:PATH" (the local directory), "redis://HOST:PORT[/DB]" */
    char redis_password_file[1024]; /* "" = no AUTH */
    double redis_timeout;        /* seconds to connect to Redis and for each command */
    double lease_seconds;        /* a claimed job's lease in the shared queue */
    int64_t max_upload;          /* bytes of a request body */
    int64_t max_faces;           /* triangles of a mesh */
    int64_t max_memory;          /* bytes the running jobs' estimates may add up to; 0 = the default
                                    (memory_budget.h: the cgroup's limit or 80 % of RAM, less a reserve) */
    double job_timeout;          /* seconds a job may run; 0 = no limit */
    int workers;                 /* jobs run at once */
    int queue_length;            /* jobs that may wait */
    double result_ttl;           /* seconds a finished job is kept; 0 = forever */
    double drain_seconds;        /* grace period for running jobs at SIGTERM */
    double max_wait;             /* cap of Prefer: wait=N, seconds */
    int max_attempts;            /* runs of a job interrupted by restarts before it fails */
    double connection_timeout;   /* idle connection closed after this, seconds */
    double header_timeout;       /* a request head must arrive within this, seconds */
    int64_t min_upload_rate;     /* bytes/s an upload must average over each 10 s; 0 = no minimum */
    int64_t max_inflight;        /* upload bytes being received at once; 0 = the default (main.c) */
    int http_threads;            /* threads serving connections (epoll loops) */
    int max_connections;         /* connections at once */
    int per_ip_connections;      /* connections at once from one address; 0 = no limit */
    char token_file[1024];       /* "" = no authentication */
    char tls_cert[1024];         /* "" = plain HTTP */
    char tls_key[1024];
} srv_config;

/* Defaults, then the environment (getenv), then argv. Returns 0 ok, 1 when
 * --help or --version was handled (text written to out: exit 0), -1 on a
 * bad value or unknown flag (message in msg: exit 1). */
int srv_config_load(srv_config *c, int argc, char **argv, FILE *out, char *msg, size_t msg_len);

/* The usage text with every flag, its variable and its default. */
void srv_config_usage(FILE *out);

/* "1.5M" -> 1572864; 0 ok, -1 malformed. */
int srv_parse_size(const char *s, int64_t *out);
/* "90s", "1.5h", "2" -> seconds; 0 ok, -1 malformed or negative. */
int srv_parse_duration(const char *s, double *out);
#endif
