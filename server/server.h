/* server.h - the daemon's shared context: one per process, made by main.c
 * and handed to the HTTP layer, the route handlers, the workers and the
 * janitor. It owns nothing global: everything a thread needs is reached
 * from here.
 */
#ifndef SRV_SERVER_H
#define SRV_SERVER_H
#include "auth.h"
#include "config.h"
#include "job_queue.h"
#include "jobs.h"
#include "log.h"
#include "metrics.h"
#include "queue.h"
#include "store.h"
#include <pthread.h>
#include <stdatomic.h>

/* Blob names in the store. The result of a glTF upload is kept in all three
 * formats (GLB, glTF JSON, OBJ), since ?format= may ask for any of them
 * after the in-memory mesh is gone; an OBJ upload's only as OBJ. */
#define SRV_BLOB_MESH "mesh"
#define SRV_BLOB_STATS "stats.json"
#define SRV_BLOB_PREVIEW "preview.svg"
/* "result.obj", "result.glb", "result.gltf" */
#define SRV_BLOB_RESULT_PREFIX "result."

/* Retry-After of a 507 (a full disk, while spooling or storing an upload):
 * space comes back when finished jobs expire (the janitor looks every
 * quarter TTL, at most every 60 s) or an operator frees some, neither of
 * which can be predicted; half a minute. */
#define SRV_RETRY_AFTER_NO_SPACE 30

/* Retry-After of a 503 store_unavailable (Redis down, refusing writes):
 * the connection pool tries again within its backoff (at most 5 s), and an
 * outage usually lasts a failover or a restart; a few seconds. */
#define SRV_RETRY_AFTER_STORE 5

typedef struct srv_ctx {
    srv_config cfg;
    srv_log *log;
    srv_store *store;
    srv_jobs *jobs;
    srv_queue *queue;
    srv_metrics *metrics;
    srv_tokens *tokens;       /* NULL: no authentication */
    srv_shared_queue *shared; /* the queue shared with other daemons (--store redis://), or NULL */
    struct srv_feed *feed;    /* its feeder and heartbeat (queue_feed.h), or NULL */
    atomic_int draining;      /* SIGTERM seen: no new jobs */
    char daemon_id[80];       /* "<host>-<8 hex>", this process among those sharing a store */
    /* readiness: the store's writability, checked at most once a second */
    pthread_mutex_t ready_mu;
    int64_t ready_checked_mono;
    int ready_store_ok;
    int ready_store_unavailable; /* not ok for a reason that may pass (store.h) */
    char ready_msg[256];
} srv_ctx;

/* queue_feed.c: the queue's figures as clients see them: the local pool's,
 * with a shared queue its depth (the jobs waiting in the whole cluster)
 * and capacity (--queue-length) instead. */
void srv_queue_view(srv_ctx *ctx, srv_queue_stats *qs);

/* worker.c: run one job taken from the queue (the srv_run_fn). */
void srv_worker_run(void *user, srv_job *job);
/* worker.c: write the job's record to the store (logged on failure). */
cm_status srv_job_persist(srv_ctx *ctx, srv_job *job, cm_error *err);
/* worker.c: log a job event with the job's id, state and extra fields (stolen). */
void srv_job_event(srv_ctx *ctx, const char *event, srv_job *job, json_t *extra);

/* http.c: start serving; stop. */
typedef struct srv_http srv_http;
cm_status srv_http_start(srv_ctx *ctx, srv_http **out, cm_error *err);
/* The port actually bound (for --listen HOST:0). */
int srv_http_port(const srv_http *h);
/* The cap on upload bytes in flight in effect (--max-inflight or its default). */
int64_t srv_http_inflight_cap(const srv_http *h);
void srv_http_stop(srv_http *h); /* accepts NULL */
#endif
