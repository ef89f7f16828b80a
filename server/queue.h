/* queue.h - the bounded job queue and the pool of worker threads that
 * drain it.
 *
 * Capacity counts jobs waiting (not running): a submission first reserves a
 * place (srv_queue_reserve, refused when waiting + reserved reaches the
 * capacity), stores the job durably, then pushes it into the reserved
 * place, so the 429 decision is made before the upload is written and a
 * stored job always has its place. Jobs recovered at start-up are pushed
 * past the capacity: an accepted job is never dropped. First in, first out.
 *
 * The queue holds one job reference per waiting job (the pusher's, handed
 * over); the worker function gets it and must release it.
 */
#ifndef SRV_QUEUE_H
#define SRV_QUEUE_H
#include "jobs.h"

typedef struct srv_queue srv_queue;

/* Called on a worker thread for each job taken; owns the job reference. */
typedef void (*srv_run_fn)(void *user, srv_job *job);

/* Start `workers` threads. NULL on failure (no threads left running). */
srv_queue *srv_queue_create(int capacity, int workers, srv_run_fn run, void *user);
/* Stop and join the workers (if not yet), free (accepts NULL). Jobs still
 * waiting are handed to release (may be NULL) so their references go back. */
void srv_queue_free(srv_queue *q, void (*release)(void *user, srv_job *job));

/* 0: a place is reserved; -1: full; -2: stopped. */
int srv_queue_reserve(srv_queue *q);
void srv_queue_unreserve(srv_queue *q);
/* Into a reserved place. */
void srv_queue_push_reserved(srv_queue *q, srv_job *job);
/* Past the capacity (start-up recovery). */
void srv_queue_push_recovered(srv_queue *q, srv_job *job);
/* Take a waiting job out (DELETE); 1 if it was waiting (its reference is
 * then the caller's), 0 if not. */
int srv_queue_remove(srv_queue *q, srv_job *job);

/* Workers take no new job from now on; waiting jobs stay where they are. */
void srv_queue_stop(srv_queue *q);
/* Wait until no worker runs a job, or until deadline_mono (us); nonzero if idle. */
int srv_queue_wait_idle(srv_queue *q, int64_t deadline_mono);
/* Join the worker threads (after srv_queue_stop). */
void srv_queue_join(srv_queue *q);

typedef struct srv_queue_stats {
    int64_t depth, capacity, workers, busy;
} srv_queue_stats;
void srv_queue_stats_get(srv_queue *q, srv_queue_stats *out);
#endif
