/* queue_feed.c - the daemon's side of the shared queue (job_queue.h): the
 * feeder thread that claims jobs into this daemon's worker pool, and the
 * heartbeat thread that renews the leases of the jobs it holds.
 *
 * The feeder claims one job when the pool has nothing waiting and a worker
 * free, so a daemon holds no more jobs than it can start (the others stay
 * in the shared queue for the other daemons). A claimed job's record is
 * read from the store: a job that is gone (deleted) or already final (a
 * late second delivery) is dropped; one that was running on a daemon that
 * died counts that run as an attempt, and after --max-attempts of them it
 * fails instead of running again, whichever daemons the runs were on.
 * The job then goes into the local index (adopting the copy already there
 * when this daemon took the submission, so its waiters see it) and into
 * the pool (srv_queue_push_recovered).
 *
 * The heartbeat renews every held job's lease three times per lease. A
 * renew that finds a newer claim means the lease was lost (this process
 * was paused or cut off longer than the lease): the job is asked to stop
 * (SRV_CANCEL_LEASE_LOST; its writes are refused by the fence anyway) or
 * taken out of the pool if it had not started.
 *
 * Drain: srv_feed_stop ends the claiming and hands every held job that has
 * not started back to the shared queue at once; the running ones are
 * handed back by their workers when the drain stops them.
 */
#include "queue_feed.h"
#include "circlemap_error.h"
#include "problem.h"
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define CLAIM_BLOCK_MS 500
#define MAX_HELD 256

struct srv_feed {
    srv_ctx *ctx;
    srv_shared_queue *q;
    int64_t lease_us;
    pthread_t feeder, heart;
    int started_feeder, started_heart;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int stop;       /* no more claims (drain or shutdown) */
    int quit;       /* the heartbeat ends too */
    srv_job *held[MAX_HELD];
    int nheld;
};

static void wait_us(srv_feed *f, int64_t us)
{
    int64_t until = srv_mono_us() + us;
    struct timespec ts = {(time_t)(until / 1000000), (long)(until % 1000000) * 1000};
    pthread_mutex_lock(&f->mu);
    if (!f->stop) pthread_cond_timedwait(&f->cv, &f->mu, &ts);
    pthread_mutex_unlock(&f->mu);
}

static int stopped(srv_feed *f)
{
    pthread_mutex_lock(&f->mu);
    int s = f->stop;
    pthread_mutex_unlock(&f->mu);
    return s;
}

/* Hold the job (a reference of the feed's own). 0 ok, -1 too many. */
static int hold(srv_feed *f, srv_job *j)
{
    pthread_mutex_lock(&f->mu);
    int ok = f->nheld < MAX_HELD;
    if (ok) f->held[f->nheld++] = j;
    pthread_mutex_unlock(&f->mu);
    if (ok) srv_jobs_retain(f->ctx->jobs, j);
    return ok ? 0 : -1;
}

void srv_feed_unhold(srv_feed *f, srv_job *j)
{
    if (!f) return;
    int found = 0;
    pthread_mutex_lock(&f->mu);
    for (int i = 0; i < f->nheld; i++)
        if (f->held[i] == j) {
            f->held[i] = f->held[--f->nheld];
            found = 1;
            break;
        }
    pthread_cond_broadcast(&f->cv);
    pthread_mutex_unlock(&f->mu);
    if (found) srv_jobs_release(f->ctx->jobs, j);
}

static void log_error(srv_feed *f, const char *event, const char *id, const cm_error *err)
{
    srv_log_emit(f->ctx->log, "error", event, json_pack("{s:s,s:s}", "job_id", id ? id : "", "message", err->message));
}

static void drop(srv_feed *f, const srv_claim *c, const char *why)
{
    cm_error err;
    if (f->q->ops->drop(f->q->impl, c, &err) != CM_OK) log_error(f, "queue.error", c->id, &err);
    srv_log_emit(f->ctx->log, "info", "queue.dropped", json_pack("{s:s,s:s}", "job_id", c->id, "reason", why));
}

/* A claimed job into the pool (see the top of the file). */
static void take(srv_feed *f, const srv_claim *c)
{
    srv_ctx *ctx = f->ctx;
    char *text = NULL, msg[256];
    size_t len = 0;
    cm_error err;
    if (srv_store_get_record(ctx->store, c->id, &text, &len, &err) != CM_OK) {
        /* left held: the lease runs out and it is claimed again */
        log_error(f, "queue.error", c->id, &err);
        return;
    }
    if (!text) {
        drop(f, c, "deleted");
        return;
    }
    srv_job *fresh = srv_job_from_record(text, len, msg, sizeof msg);
    free(text);
    if (!fresh) {
        srv_log_emit(ctx->log, "error", "recovery.bad_record", json_pack("{s:s,s:s}", "job_id", c->id, "message", msg));
        drop(f, c, "bad record");
        return;
    }
    if (srv_state_final(fresh->state)) {
        drop(f, c, "already final");
        srv_jobs_release(ctx->jobs, fresh);
        return;
    }
    int was_running = fresh->state == SRV_RUNNING;
    srv_job *j = srv_jobs_find_any(ctx->jobs, c->id);
    if (j && srv_jobs_is_busy(ctx->jobs, j)) {
        /* this daemon's own lease ran out (renewals failed) while a worker
         * here still runs the job: that run's writes are fenced out now, and
         * this claim is left to run out too, so the job runs again wherever
         * it is claimed next (never twice at once on one srv_job) */
        srv_job_event(ctx, "queue.reclaimed_own", j, json_pack("{s:I}", "fence", (json_int_t)c->fence));
        srv_jobs_release(ctx->jobs, j);
        srv_jobs_release(ctx->jobs, fresh);
        return;
    }
    if (j) {
        srv_jobs_adopt(ctx->jobs, j, fresh);
        srv_jobs_release(ctx->jobs, fresh);
    } else {
        j = fresh;
        srv_jobs_queued_again(ctx->jobs, j);
        srv_jobs_insert(ctx->jobs, j, 0); /* the index's reference; j's own stays ours */
    }
    j->claim = *c;
    srv_job_event(ctx, c->reclaimed ? "queue.reclaimed" : "queue.claimed", j,
                  json_pack("{s:i,s:b,s:I,s:i}", "attempts", j->attempts, "was_running", was_running, "fence",
                            (json_int_t)c->fence, "reclaimed", c->reclaimed));
    if (was_running && j->attempts >= ctx->cfg.max_attempts) {
        cm_error e;
        cm_fail(&e, CM_ERR_INTERNAL, 0, -1,
                "the job's run was cut short %d times (a daemon killed, stopped or cut off from Redis while it ran "
                "it); it is not tried again (--max-attempts %d)", j->attempts, ctx->cfg.max_attempts);
        json_t *p = cm_problem_from_error(&e, 500);
        char inst[64];
        snprintf(inst, sizeof inst, "/v1/jobs/%s", j->id);
        if (p) cm_problem_set_instance(p, inst);
        srv_jobs_finish(ctx->jobs, j, SRV_FAILED, NULL, p, srv_now_us());
        char *rec = srv_job_record_text(ctx->jobs, j);
        int lost = 0;
        if (!rec || f->q->ops->finish(f->q->impl, c, rec, strlen(rec), &lost, &err) != CM_OK)
            log_error(f, "queue.error", c->id, rec ? &err : &(cm_error){CM_ERR_NOMEM, -1, 0, "out of memory"});
        free(rec);
        srv_job_event(ctx, "job.failed", j, json_pack("{s:s,s:i}", "reason", "max_attempts", "attempts", j->attempts));
        srv_jobs_release(ctx->jobs, j);
        return;
    }
    if (hold(f, j) != 0) { /* cannot renew it: let another daemon have it */
        char *rec = srv_job_record_text(ctx->jobs, j);
        int lost = 0;
        if (rec) f->q->ops->hand_back(f->q->impl, c, rec, strlen(rec), &lost, &err);
        free(rec);
        srv_jobs_release(ctx->jobs, j);
        return;
    }
    srv_queue_push_recovered(ctx->queue, j); /* our reference passes to the pool */
}

static void *feeder_main(void *arg)
{
    srv_feed *f = arg;
    srv_ctx *ctx = f->ctx;
    int64_t last_error_log = 0;
    while (!stopped(f)) {
        srv_queue_stats qs;
        srv_queue_stats_get(ctx->queue, &qs);
        if (qs.depth > 0 || qs.busy >= qs.workers) {
            wait_us(f, 50000);
            continue;
        }
        srv_claim c;
        int got = 0;
        cm_error err;
        if (f->q->ops->claim(f->q->impl, CLAIM_BLOCK_MS, &c, &got, &err) != CM_OK) {
            if (srv_mono_us() - last_error_log > 10000000) { /* once per 10 s while it lasts */
                log_error(f, "queue.error", NULL, &err);
                last_error_log = srv_mono_us();
            }
            wait_us(f, 500000);
            continue;
        }
        if (!got) continue;
        if (stopped(f)) { /* a drain began during the claim: give it back */
            drop(f, &c, "draining (the lease runs out for another daemon)");
            continue;
        }
        take(f, &c);
    }
    return NULL;
}

static void *heart_main(void *arg)
{
    srv_feed *f = arg;
    srv_ctx *ctx = f->ctx;
    for (;;) {
        int64_t until = srv_mono_us() + f->lease_us / 3;
        pthread_mutex_lock(&f->mu);
        while (!f->quit) {
            struct timespec ts = {(time_t)(until / 1000000), (long)(until % 1000000) * 1000};
            if (pthread_cond_timedwait(&f->cv, &f->mu, &ts) == ETIMEDOUT) break;
        }
        if (f->quit) {
            pthread_mutex_unlock(&f->mu);
            break;
        }
        srv_job *snap[MAX_HELD];
        int n = f->nheld;
        for (int i = 0; i < n; i++) snap[i] = f->held[i];
        for (int i = 0; i < n; i++) srv_jobs_retain(ctx->jobs, snap[i]);
        pthread_mutex_unlock(&f->mu);
        for (int i = 0; i < n; i++) {
            int lost = 0;
            cm_error err;
            if (f->q->ops->renew(f->q->impl, &snap[i]->claim, &lost, &err) != CM_OK) {
                log_error(f, "lease.renew_failed", snap[i]->id, &err);
            } else if (lost) {
                srv_job_event(ctx, "job.lease_lost", snap[i], json_pack("{s:I,s:s}", "fence",
                              (json_int_t)snap[i]->claim.fence, "noticed_by", "heartbeat"));
                srv_jobs_cancel_job(ctx->jobs, snap[i], SRV_CANCEL_LEASE_LOST);
                if (srv_queue_remove(ctx->queue, snap[i])) { /* had not started */
                    srv_jobs_release(ctx->jobs, snap[i]); /* the pool's reference */
                    srv_feed_unhold(f, snap[i]);
                }
            }
            srv_jobs_release(ctx->jobs, snap[i]);
        }
    }
    return NULL;
}

cm_status srv_feed_start(srv_ctx *ctx, srv_shared_queue *q, double lease_s, srv_feed **out, cm_error *err)
{
    *out = NULL;
    srv_feed *f = calloc(1, sizeof *f);
    if (!f) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    f->ctx = ctx;
    f->q = q;
    f->lease_us = (int64_t)(lease_s * 1e6);
    pthread_mutex_init(&f->mu, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&f->cv, &ca);
    pthread_condattr_destroy(&ca);
    f->started_heart = pthread_create(&f->heart, NULL, heart_main, f) == 0;
    f->started_feeder = f->started_heart && pthread_create(&f->feeder, NULL, feeder_main, f) == 0;
    if (!f->started_feeder) {
        srv_feed_free(f);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "cannot start the queue feeder's threads");
    }
    *out = f;
    return CM_OK;
}

int srv_feed_stop(srv_feed *f)
{
    if (!f) return 0;
    pthread_mutex_lock(&f->mu);
    f->stop = 1;
    pthread_cond_broadcast(&f->cv);
    pthread_mutex_unlock(&f->mu);
    if (f->started_feeder) {
        pthread_join(f->feeder, NULL);
        f->started_feeder = 0;
    }
    /* the held jobs still in the pool (not started) go back at once */
    srv_ctx *ctx = f->ctx;
    srv_job *snap[MAX_HELD];
    pthread_mutex_lock(&f->mu);
    int n = f->nheld;
    for (int i = 0; i < n; i++) snap[i] = f->held[i];
    for (int i = 0; i < n; i++) srv_jobs_retain(ctx->jobs, snap[i]);
    pthread_mutex_unlock(&f->mu);
    int back = 0;
    for (int i = 0; i < n; i++) {
        if (srv_queue_remove(ctx->queue, snap[i])) {
            char *rec = srv_job_record_text(ctx->jobs, snap[i]);
            int lost = 0;
            cm_error err;
            if (rec && f->q->ops->hand_back(f->q->impl, &snap[i]->claim, rec, strlen(rec), &lost, &err) != CM_OK)
                log_error(f, "queue.error", snap[i]->id, &err);
            free(rec);
            srv_job_event(ctx, "job.requeued", snap[i], json_pack("{s:s}", "reason", "shutdown, not started"));
            srv_jobs_release(ctx->jobs, snap[i]); /* the pool's reference */
            srv_feed_unhold(f, snap[i]);
            back++;
        }
        srv_jobs_release(ctx->jobs, snap[i]);
    }
    return back;
}

void srv_feed_free(srv_feed *f)
{
    if (!f) return;
    srv_feed_stop(f);
    pthread_mutex_lock(&f->mu);
    f->quit = 1;
    pthread_cond_broadcast(&f->cv);
    pthread_mutex_unlock(&f->mu);
    if (f->started_heart) pthread_join(f->heart, NULL);
    for (int i = 0; i < f->nheld; i++) srv_jobs_release(f->ctx->jobs, f->held[i]);
    pthread_cond_destroy(&f->cv);
    pthread_mutex_destroy(&f->mu);
    free(f);
}

void srv_queue_view(srv_ctx *ctx, srv_queue_stats *qs)
{
    srv_queue_stats_get(ctx->queue, qs);
    if (!ctx->shared) return;
    int64_t waiting = 0;
    cm_error err;
    /* Redis away: the local figure (nothing waits here), and the POST that
     * follows gets its 503 from the store */
    if (ctx->shared->ops->depth(ctx->shared->impl, &waiting, &err) == CM_OK) qs->depth = waiting;
    qs->capacity = ctx->cfg.queue_length;
}
