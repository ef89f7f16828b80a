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
 *
 * Memory (srv_queue_set_memory): each job gets its estimate (a srv_need_fn,
 * asked once, when it is pushed), and a worker takes the first waiting job
 * only while the estimates of the running jobs and its own fit in the
 * budget, or when nothing runs (so a job always runs eventually, and one
 * larger than the budget alone runs by itself; the submission refuses
 * those, see memory_budget.h). Strictly first in, first out: a smaller job
 * behind one that does not fit waits too, since letting it pass could
 * starve the large one for as long as small jobs keep arriving (the road
 * not taken: backfilling with a reservation for the first job, which
 * needs run-time estimates the queue does not have).
 */
#ifndef SRV_QUEUE_H
#define SRV_QUEUE_H
#include "jobs.h"

typedef struct srv_queue srv_queue;

/* Called on a worker thread for each job taken; owns the job reference. */
typedef void (*srv_run_fn)(void *user, srv_job *job);

/* A job's memory estimate in bytes (>= 0); called without the queue's lock. */
typedef int64_t (*srv_need_fn)(void *user, const srv_job *job);

/* Start `workers` threads. NULL on failure (no threads left running). */
srv_queue *srv_queue_create(int capacity, int workers, srv_run_fn run, void *user);
/* Stop and join the workers (if not yet), free (accepts NULL). Jobs still
 * waiting are handed to release (may be NULL) so their references go back. */
void srv_queue_free(srv_queue *q, void (*release)(void *user, srv_job *job));

/* Set the memory budget (bytes; <= 0: none, the default) and the estimate
 * of a job (NULL: every job 0). Jobs already waiting keep the estimate
 * they had (0 before the first call): call it before the first push. */
void srv_queue_set_memory(srv_queue *q, int64_t budget, srv_need_fn need);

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

/* Why a waiting job waits: "memory" when the first waiting job's estimate
 * does not fit in what the running jobs leave of the budget (then every
 * job behind it waits for memory too), else "worker" (every worker is
 * busy, or one is about to take it). NULL when the job is not waiting in
 * this queue. *need (may be NULL) gets the job's estimate then. */
const char *srv_queue_waiting_for(srv_queue *q, const srv_job *job, int64_t *need);

typedef struct srv_queue_stats {
    int64_t depth, capacity, workers, busy;
    int64_t memory_budget;   /* bytes; 0: none */
    int64_t memory_in_use;   /* sum of the running jobs' estimates, bytes */
    int64_t memory_waiting;  /* 1 when the first waiting job waits for memory */
} srv_queue_stats;
void srv_queue_stats_get(srv_queue *q, srv_queue_stats *out);
#endif
