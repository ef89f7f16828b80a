/* jobs.h - the job model and its state machine, and the in-memory index of
 * every job the daemon knows (the store holds the durable copy).
 *
 * States and transitions:
 *
 *     queued --worker takes it--> running --pipeline ends--> succeeded | failed
 *       ^                           |  \--DELETE--> canceled (then forgotten)
 *       +---drain stops the run-----+   \--time limit--> failed
 *     queued --DELETE--> canceled (then forgotten)
 *     running, after a crash: queued again at start-up (attempts counts the
 *       runs; after --max-attempts it fails instead)
 *     running --results could not be stored (disk full)--> queued, with
 *       "retry" saying why and when it runs again (the run counts as an
 *       attempt; after --max-attempts it fails instead)
 *     succeeded | failed --result TTL--> forgotten (404)
 *
 * Every field of a job that changes is guarded by the index's one mutex;
 * the index's condition variable is broadcast on every change of state (not
 * on progress), which is what Prefer: wait and DELETE wait on. Jobs are
 * reference counted: the index holds one reference while the job is listed,
 * the queue one while it waits, each request or worker one while it uses
 * it; srv_jobs_release drops one and frees the job at zero.
 *
 * A job's record (srv_job_record_text) is the JSON document the store keeps:
 * everything needed to rebuild the job after a restart, including its
 * idempotency key and payload hash, so replays are recognised across
 * restarts too.
 */
#ifndef SRV_JOBS_H
#define SRV_JOBS_H
#include "circlemap.h"
#include "job_queue.h"
#include "util.h"
#include <jansson.h>
#include <pthread.h>

typedef enum srv_state {
    SRV_QUEUED = 0,
    SRV_RUNNING,
    SRV_SUCCEEDED,
    SRV_FAILED,
    SRV_CANCELED,
    SRV_STATE_COUNT
} srv_state;

const char *srv_state_name(srv_state s); /* "queued", ... */
int srv_state_final(srv_state s);        /* succeeded, failed, canceled */

/* Why a run is asked to stop (returned by the progress callback). */
typedef enum srv_cancel {
    SRV_CANCEL_NONE = 0,
    SRV_CANCEL_DELETE,    /* DELETE /v1/jobs/{id} */
    SRV_CANCEL_TIMEOUT,   /* --job-timeout */
    SRV_CANCEL_SHUTDOWN,  /* drain deadline: queue it again */
    SRV_CANCEL_LEASE_LOST /* a shared queue's lease ran out: another daemon has the job */
} srv_cancel;

typedef struct srv_job {
    /* fixed once created */
    char id[SRV_ID_LEN + 1];
    char owner[65];          /* token fingerprint, "" without tokens */
    char format[8];          /* the upload's: "obj", "glb", "gltf" */
    char output[8];          /* the result's default format */
    char *spec_text;         /* canonical spec JSON, owned */
    char *idem_key;          /* Idempotency-Key, owned, or NULL */
    char payload_hash[65];   /* sha256 of the upload and canonical spec */
    int64_t mesh_bytes, triangles;
    int64_t created_us;
    /* memory_budget.c's estimate, bytes: computed from the fields above on
     * first use and kept (0: not yet); read and written atomically, since a
     * status request and the queue may ask at once */
    int64_t memory_estimate;
    /* changing: under the index mutex */
    srv_state state;
    int stage;               /* cm_stage, or -1 (none yet) */
    double progress;         /* [0, 1] */
    int64_t started_us, finished_us; /* 0 = not yet */
    int attempts;            /* runs started */
    json_t *error;           /* problem document when failed/canceled, owned */
    json_t *stats;           /* statistics document when succeeded, owned */
    json_t *retry;           /* why a queued job waits to run again (a problem document), owned, or NULL */
    int64_t retry_at_us;     /* when it runs again (wall clock), with retry */
    /* run-time only, under the index mutex */
    int refs;
    srv_cancel cancel;
    int deleted;             /* no longer in the index (DELETE, expiry) */
    int pending;             /* being created: only idempotency lookups see it */
    int busy;                /* a worker holds it */
    int64_t deadline_mono;   /* run time limit (monotonic us), 0 = none */
    srv_claim claim;         /* from a shared queue (job_queue.h): set by the feeder before the job
                                enters the pool, read by its worker; fence 0 = not claimed */
    struct srv_job *newer, *older, *hnext, *knext;
} srv_job;

typedef struct srv_jobs srv_jobs;

/* ttl_us: a finished job is treated as gone this long after it ended (0:
 * never). NULL on allocation failure. */
srv_jobs *srv_jobs_create(int64_t ttl_us);
void srv_jobs_free(srv_jobs *x); /* accepts NULL; releases the index's references */

/* A new job with one reference (the caller's), not yet in the index.
 * Strings are copied. NULL on allocation failure. */
srv_job *srv_job_new(const char *id, const char *owner, const char *format, const char *output,
                     const char *spec_text, const char *idem_key, const char *payload_hash,
                     int64_t mesh_bytes, int64_t triangles, int64_t created_us);

void srv_jobs_retain(srv_jobs *x, srv_job *j);
void srv_jobs_release(srv_jobs *x, srv_job *j); /* accepts NULL job */

/* Add to the index (takes a reference of its own). With pending, the job is
 * seen only by srv_jobs_find_key until srv_jobs_publish. */
void srv_jobs_insert(srv_jobs *x, srv_job *j, int pending);
void srv_jobs_publish(srv_jobs *x, srv_job *j);

/* A listed, unexpired job with this id and owner (a new reference), or NULL. */
srv_job *srv_jobs_find(srv_jobs *x, const char *id, const char *owner);
/* The job with this id in the index, whatever its owner, expiry or
 * pending state (a new reference), or NULL: the feeder's lookup. */
srv_job *srv_jobs_find_any(srv_jobs *x, const char *id);
/* A job (not yet in the index) read from a record that said running or
 * queued, made queued to run again (its attempts kept). */
void srv_jobs_queued_again(srv_jobs *x, srv_job *j);
/* The indexed copy j takes what the store's record (from, read by the
 * feeder) says of the runs: queued, with from's attempts. */
void srv_jobs_adopt(srv_jobs *x, srv_job *j, const srv_job *from);
/* The cached copy j takes the record's view of the job (from, read from
 * the store): state, stage, progress, times, attempts, error, statistics;
 * nothing when this daemon runs j (its copy is the newer) or j was removed. */
void srv_jobs_refresh(srv_jobs *x, srv_job *j, const srv_job *from);
/* Nonzero when j is not final and no worker of this daemon holds it: its
 * state may have moved on elsewhere. */
int srv_jobs_not_final_elsewhere(srv_jobs *x, srv_job *j);
/* Remove the listed jobs whose id is not among ids (n of them), but those
 * being created or run here. */
void srv_jobs_keep_only(srv_jobs *x, const char *const *ids, size_t n);
/* Ask this job's run to stop with `why` (if it was not asked already). */
void srv_jobs_cancel_job(srv_jobs *x, srv_job *j, srv_cancel why);

typedef enum srv_key_match { SRV_KEY_NONE = 0, SRV_KEY_SAME, SRV_KEY_CONFLICT } srv_key_match;

/* Claim j's idempotency key (j->owner, j->idem_key, j->payload_hash set)
 * in one step: when no listed job has the key, j is inserted as pending
 * (srv_jobs_insert(x, j, 1)) and SRV_KEY_NONE returned; when the job that
 * has it was made with the same payload hash, SRV_KEY_SAME and *existing (a
 * new reference); a different hash gives SRV_KEY_CONFLICT. A job with the
 * same key and hash that is still being created by another request is
 * waited for (a client retrying before its first attempt was answered). */
srv_key_match srv_jobs_claim_key(srv_jobs *x, srv_job *j, srv_job **existing);

/* Forget the job: not found any more, its key free again. A job that had
 * not ended becomes canceled (and its run, if any, is asked to stop with
 * `why`). Returns the state it had. Waiters are woken. */
srv_state srv_jobs_remove(srv_jobs *x, srv_job *j, srv_cancel why);

/* Wait until the job is final or removed, or until deadline_mono (us), or
 * until srv_jobs_wake_all. Returns nonzero if it is final. */
int srv_jobs_wait_final(srv_jobs *x, srv_job *j, int64_t deadline_mono);
/* Wait until no worker holds the job, or deadline_mono; nonzero if free. */
int srv_jobs_wait_idle(srv_jobs *x, srv_job *j, int64_t deadline_mono);
/* Stop every wait now and from now on (shutdown). */
void srv_jobs_wake_all(srv_jobs *x);

/* State changes made by the worker (all broadcast). start_run marks the
 * job running and held by the worker; -1 (nothing changed) if it was
 * deleted while it waited. */
int srv_jobs_start_run(srv_jobs *x, srv_job *j, int64_t now_us, int64_t deadline_mono);
/* Progress from the pipeline; returns the cancel reason (NONE: go on). A
 * passed deadline sets SRV_CANCEL_TIMEOUT. */
srv_cancel srv_jobs_progress(srv_jobs *x, srv_job *j, int stage, double fraction, int64_t now_mono);
/* Final: succeeded (stats stolen) or failed/canceled (error stolen). */
void srv_jobs_finish(srv_jobs *x, srv_job *j, srv_state state, json_t *stats, json_t *error,
                     int64_t now_us);
/* Back to queued (a drain stopped the run; the attempt is not counted). */
void srv_jobs_requeue(srv_jobs *x, srv_job *j);
/* Back to queued after a run that could not store its results, to run again
 * at retry_at_us: the attempt counts, and the status document shows
 * "retry" with reason (a problem document, stolen) until the next run
 * starts. */
void srv_jobs_requeue_retry(srv_jobs *x, srv_job *j, json_t *reason, int64_t retry_at_us);
/* Wait until deadline_mono unless the job is removed, asked to stop (any
 * srv_cancel) or srv_jobs_wake_all is called first: then nonzero. The
 * worker waits out a retry delay with it. */
int srv_jobs_wait_interrupted(srv_jobs *x, srv_job *j, int64_t deadline_mono);
/* When a job waiting to be retried runs again (wall clock us), 0 if it is not. */
int64_t srv_jobs_retry_at(srv_jobs *x, srv_job *j);
/* The worker lets go of the job; returns nonzero if it was deleted meanwhile. */
int srv_jobs_end_run(srv_jobs *x, srv_job *j);
/* Nonzero while a worker of this daemon holds the job. */
int srv_jobs_is_busy(srv_jobs *x, srv_job *j);
/* Nonzero once the job was removed from the index. */
int srv_jobs_is_deleted(srv_jobs *x, srv_job *j);
/* Why the job's run was asked to stop (NONE if it was not). */
srv_cancel srv_jobs_cancel_reason(srv_jobs *x, srv_job *j);
/* Ask every running job to stop with `why`; returns how many. */
int srv_jobs_cancel_running(srv_jobs *x, srv_cancel why);

/* Remove finished jobs whose TTL passed at now_us; *out gets up to max of
 * them (references the caller releases). Returns the count. */
size_t srv_jobs_take_expired(srv_jobs *x, int64_t now_us, srv_job **out, size_t max);

/* Jobs listed now, by state. */
void srv_jobs_count(srv_jobs *x, int64_t by_state[SRV_STATE_COUNT]);

/* The status document of the job (stats included if with_stats). Caller
 * owns the reference; NULL on allocation failure. */
json_t *srv_job_status_doc(srv_jobs *x, srv_job *j, int with_stats);

/* A page of this owner's jobs, newest first, after cursor (NULL: from the
 * newest): {"jobs": [...], "next": cursor or null}. *bad_cursor is set
 * when cursor is malformed (then NULL is returned). */
json_t *srv_jobs_page(srv_jobs *x, const char *owner, const char *cursor, int limit, int *bad_cursor);

/* The job's record as JSON text (malloc'd), or NULL on allocation failure. */
char *srv_job_record_text(srv_jobs *x, srv_job *j);
/* A job (one reference, not in the index) from a record; NULL with a
 * message when the record is not one of ours. */
srv_job *srv_job_from_record(const char *text, size_t len, char *msg, size_t msg_len);
/* The cluster-wide name of (owner, Idempotency-Key): 64 hex digits. */
void srv_shared_key_fingerprint(const char *owner, const char *key, char fp[65]);

#endif
