/* queue.c - the bounded FIFO of waiting jobs and the worker threads (see
 * queue.h). A linked list of nodes so that DELETE can take a waiting job
 * out of the middle; one mutex, one condition for "work or stop" and one
 * for "a worker became idle". With a memory budget, "work" means a first
 * job that fits: it is broadcast whenever room is made (a run ends, the
 * first job is taken out), since every idle worker waits on the same
 * first job. */
#include "queue.h"
#include <errno.h>
#include <stdlib.h>
#include <time.h>

typedef struct node {
    srv_job *job;
    int64_t need;   /* memory estimate, bytes */
    struct node *next, *prev;
} node;

struct srv_queue {
    pthread_mutex_t mu;
    pthread_cond_t work, idle;
    node *head, *tail;
    int64_t depth, reserved, capacity;
    int64_t budget, in_use;  /* memory: bytes; budget 0 = none */
    srv_need_fn need;
    int busy, stopped, joined;
    int nthreads;
    pthread_t *threads;
    srv_run_fn run;
    void *user;
};

/* Nonzero when the first waiting job may start now (under the mutex):
 * there is one, and it fits beside the running jobs or nothing runs. */
static int head_fits(const srv_queue *q)
{
    if (!q->head) return 0;
    if (q->budget <= 0 || q->in_use == 0) return 1;
    return q->head->need <= q->budget - q->in_use;
}

static void *worker_main(void *arg)
{
    srv_queue *q = arg;
    pthread_mutex_lock(&q->mu);
    for (;;) {
        while (!q->stopped && !head_fits(q)) pthread_cond_wait(&q->work, &q->mu);
        if (q->stopped) break;
        node *n = q->head;
        q->head = n->next;
        if (q->head) q->head->prev = NULL; else q->tail = NULL;
        q->depth--;
        q->busy++;
        int64_t need = n->need;
        q->in_use += need;
        /* the next job may fit too (a budget lets several start at once) */
        if (head_fits(q)) pthread_cond_signal(&q->work);
        pthread_mutex_unlock(&q->mu);
        srv_job *job = n->job;
        free(n);
        q->run(q->user, job);
        pthread_mutex_lock(&q->mu);
        q->busy--;
        q->in_use -= need;
        pthread_cond_broadcast(&q->idle);
        if (q->budget > 0 && q->head) pthread_cond_broadcast(&q->work);
    }
    pthread_mutex_unlock(&q->mu);
    return NULL;
}

srv_queue *srv_queue_create(int capacity, int workers, srv_run_fn run, void *user)
{
    srv_queue *q = calloc(1, sizeof *q);
    if (!q) return NULL;
    q->threads = calloc((size_t)workers, sizeof *q->threads);
    if (!q->threads) {
        free(q);
        return NULL;
    }
    q->capacity = capacity;
    q->run = run;
    q->user = user;
    pthread_mutex_init(&q->mu, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&q->work, NULL);
    pthread_cond_init(&q->idle, &ca);
    pthread_condattr_destroy(&ca);
    for (int i = 0; i < workers; i++) {
        if (pthread_create(&q->threads[i], NULL, worker_main, q) != 0) {
            srv_queue_free(q, NULL);
            return NULL;
        }
        q->nthreads++;
    }
    return q;
}

void srv_queue_stop(srv_queue *q)
{
    pthread_mutex_lock(&q->mu);
    q->stopped = 1;
    pthread_cond_broadcast(&q->work);
    pthread_mutex_unlock(&q->mu);
}

void srv_queue_join(srv_queue *q)
{
    srv_queue_stop(q);
    if (q->joined) return;
    for (int i = 0; i < q->nthreads; i++) pthread_join(q->threads[i], NULL);
    q->joined = 1;
}

void srv_queue_free(srv_queue *q, void (*release)(void *user, srv_job *job))
{
    if (!q) return;
    srv_queue_join(q);
    node *n = q->head;
    while (n) {
        node *next = n->next;
        if (release) release(q->user, n->job);
        free(n);
        n = next;
    }
    pthread_cond_destroy(&q->work);
    pthread_cond_destroy(&q->idle);
    pthread_mutex_destroy(&q->mu);
    free(q->threads);
    free(q);
}

int srv_queue_reserve(srv_queue *q)
{
    pthread_mutex_lock(&q->mu);
    int rc = 0;
    if (q->stopped) rc = -2;
    else if (q->depth + q->reserved >= q->capacity) rc = -1;
    else q->reserved++;
    pthread_mutex_unlock(&q->mu);
    return rc;
}

void srv_queue_unreserve(srv_queue *q)
{
    pthread_mutex_lock(&q->mu);
    if (q->reserved > 0) q->reserved--;
    pthread_mutex_unlock(&q->mu);
}

void srv_queue_set_memory(srv_queue *q, int64_t budget, srv_need_fn need)
{
    pthread_mutex_lock(&q->mu);
    q->budget = budget > 0 ? budget : 0;
    q->need = need;
    pthread_cond_broadcast(&q->work);
    pthread_mutex_unlock(&q->mu);
}

/* A node for the job with its estimate (asked before the mutex is taken:
 * the estimate parses the job's spec). A node that cannot be allocated is
 * retried: dropping an accepted job is not an option, and it is tiny. */
static node *make_node(srv_queue *q, srv_job *job)
{
    pthread_mutex_lock(&q->mu);
    srv_need_fn need = q->need;
    pthread_mutex_unlock(&q->mu);
    node *n;
    while (!(n = calloc(1, sizeof *n))) {
        struct timespec ts = {0, 10 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    n->job = job;
    n->need = need ? need(q->user, job) : 0;
    if (n->need < 0) n->need = 0;
    return n;
}

/* Append (under the mutex). */
static void append(srv_queue *q, node *n)
{
    n->prev = q->tail;
    if (q->tail) q->tail->next = n; else q->head = n;
    q->tail = n;
    q->depth++;
    if (head_fits(q)) pthread_cond_signal(&q->work);
}

void srv_queue_push_reserved(srv_queue *q, srv_job *job)
{
    node *n = make_node(q, job);
    pthread_mutex_lock(&q->mu);
    if (q->reserved > 0) q->reserved--;
    append(q, n);
    pthread_mutex_unlock(&q->mu);
}

void srv_queue_push_recovered(srv_queue *q, srv_job *job)
{
    node *n = make_node(q, job);
    pthread_mutex_lock(&q->mu);
    append(q, n);
    pthread_mutex_unlock(&q->mu);
}

int srv_queue_remove(srv_queue *q, srv_job *job)
{
    pthread_mutex_lock(&q->mu);
    node *n = q->head;
    while (n && n->job != job) n = n->next;
    if (n) {
        if (n->prev) n->prev->next = n->next; else q->head = n->next;
        if (n->next) n->next->prev = n->prev; else q->tail = n->prev;
        q->depth--;
        /* the first job gone, the next may fit where it did not */
        if (head_fits(q)) pthread_cond_broadcast(&q->work);
    }
    pthread_mutex_unlock(&q->mu);
    int found = n != NULL;
    free(n);
    return found;
}

int srv_queue_wait_idle(srv_queue *q, int64_t deadline_mono)
{
    pthread_mutex_lock(&q->mu);
    while (q->busy > 0) {
        struct timespec ts = {(time_t)(deadline_mono / 1000000), (long)(deadline_mono % 1000000) * 1000};
        if (pthread_cond_timedwait(&q->idle, &q->mu, &ts) == ETIMEDOUT) break;
    }
    int idle = q->busy == 0;
    pthread_mutex_unlock(&q->mu);
    return idle;
}

/* Under the mutex: the first job waits for memory, not for a worker. */
static int head_blocked_by_memory(const srv_queue *q)
{
    return q->head && q->budget > 0 && q->in_use > 0 && q->head->need > q->budget - q->in_use;
}

const char *srv_queue_waiting_for(srv_queue *q, const srv_job *job, int64_t *need)
{
    pthread_mutex_lock(&q->mu);
    const node *n = q->head;
    while (n && n->job != job) n = n->next;
    const char *why = NULL;
    if (n) {
        why = head_blocked_by_memory(q) ? "memory" : "worker";
        if (need) *need = n->need;
    }
    pthread_mutex_unlock(&q->mu);
    return why;
}

void srv_queue_stats_get(srv_queue *q, srv_queue_stats *out)
{
    pthread_mutex_lock(&q->mu);
    out->depth = q->depth;
    out->capacity = q->capacity;
    out->workers = q->nthreads;
    out->busy = q->busy;
    out->memory_budget = q->budget;
    out->memory_in_use = q->in_use;
    out->memory_waiting = head_blocked_by_memory(q);
    pthread_mutex_unlock(&q->mu);
}
