/* job_queue.h - the queue several daemons share, beside store.h: the
 * narrow interface between the daemon and where the jobs wait when more
 * than one process may run them. Every daemon still has its own pool of
 * workers (queue.h: the in-process queue, the memory budget); with a shared
 * queue, a feeder (queue_feed.c) takes jobs from the shared queue into that
 * pool one at a time, as workers come free, instead of the submissions
 * pushing into it directly. The Redis Stream in queue_redis.c is the one
 * implementation; with the local data directory there is no shared queue
 * (one daemon, queue.h alone).
 *
 * Delivery is at least once. A job taken (claim) is held by its daemon
 * under a lease that the daemon renews (renew) more often than it
 * expires; a daemon that stops renewing (killed, paused, cut off) loses the
 * job, and the next claim anywhere after the lease has run out takes it
 * again. Every claim gets a fencing token, larger than every earlier
 * token of that job; the job's writes (store.h's fenced puts) and the
 * final steps below carry it and are refused once a newer claim exists, so
 * a daemon that lost its lease and wakes up cannot overwrite the results of
 * the daemon that took the job over: a result is written once.
 *
 * Contract:
 *  - submit commits a new job: its record (as put_record) and its place in
 *    the queue in one atomic step, refused (*full) when `capacity` jobs
 *    already wait (not counting those held by a daemon): the 429 limit is
 *    the cluster's;
 *  - claim gives the oldest job whose lease ran out, else the next new one
 *    (waiting up to block_ms for one); *got 0 when there is none;
 *  - renew, finish, hand_back and drop set *lost (and change nothing) when a
 *    newer claim of the job exists;
 *  - finish writes the final record and removes the job from the queue;
 *    hand_back writes the record (queued again) and puts the job back so
 *    that any daemon can claim it at once; drop removes it without a
 *    record (the job was deleted, or was already final);
 *  - depth counts the jobs waiting (not held) in the whole cluster.
 * Errors are store.h's: CM_ERR_IO, marked unavailable while the service
 * cannot be reached.
 */
#ifndef SRV_JOB_QUEUE_H
#define SRV_JOB_QUEUE_H
#include "circlemap.h"
#include <stddef.h>
#include <stdint.h>

typedef struct srv_claim {
    char id[40];       /* the job's id */
    char entry[48];    /* the queue's own name of this delivery */
    int64_t fence;     /* the fencing token of this claim (>= 1) */
    int reclaimed;     /* 1: taken over after another daemon's lease ran out */
} srv_claim;

typedef struct srv_shared_queue_ops {
    const char *name;
    cm_status (*submit)(void *impl, const char *id, const char *record, size_t len, int64_t capacity, int *full,
                        cm_error *err);
    cm_status (*claim)(void *impl, int block_ms, srv_claim *out, int *got, cm_error *err);
    cm_status (*renew)(void *impl, const srv_claim *c, int *lost, cm_error *err);
    cm_status (*finish)(void *impl, const srv_claim *c, const char *record, size_t len, int *lost, cm_error *err);
    cm_status (*hand_back)(void *impl, const srv_claim *c, const char *record, size_t len, int *lost,
                           cm_error *err);
    cm_status (*drop)(void *impl, const srv_claim *c, cm_error *err);
    cm_status (*depth)(void *impl, int64_t *waiting, cm_error *err);
    void (*close)(void *impl);
    /* Idempotency keys of the cluster (key: a fingerprint of the token and
     * the Idempotency-Key): claim_key sets key -> id when no job has it
     * (*taken 0), else gives the id of the job that has it in other
     * (*taken 1); forget_key removes it if it still names id. */
    cm_status (*claim_key)(void *impl, const char *key, const char *id, char other[40], int *taken, cm_error *err);
    cm_status (*forget_key)(void *impl, const char *key, const char *id, cm_error *err);
} srv_shared_queue_ops;

typedef struct srv_shared_queue {
    const srv_shared_queue_ops *ops;
    void *impl;
} srv_shared_queue;

void srv_shared_queue_close(srv_shared_queue *q); /* accepts NULL */

/* The Redis Stream queue (queue_redis.c) on the connections of a Redis
 * store (store_redis.c: the same server, database and key prefix, so the
 * scripts can write a job's record and its queue entry at once).
 * consumer: this daemon's name in the consumer group (its daemon id);
 * lease_ms: how long a claim lasts without a renew. Caller closes with
 * srv_shared_queue_close (before the store). */
struct srv_store;
cm_status srv_shared_queue_redis_open(struct srv_store *store, const char *consumer, int64_t lease_ms,
                                      srv_shared_queue **out, cm_error *err);
#endif
