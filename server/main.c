/* main.c - circlemapd: start-up, recovery of the jobs in the data
 * directory, the janitor, signals and the drain at shutdown.
 *
 * Start-up order: settings (flags over environment over defaults), the
 * logger, signals blocked in every thread (main takes them with sigwait, so
 * no handler and no global state), the tokens, the store, the recovery of
 * jobs, the workers, the janitor, and the HTTP listener last. Before all
 * that, OPENBLAS_NUM_THREADS=1 and OMP_NUM_THREADS=1 unless set: the
 * workers already use the cores, and BLAS or OpenMP threads inside each
 * worker's CHOLMOD calls would only oversubscribe them.
 *
 * Recovery: every record in the store is read back. Finished jobs are
 * served again until their TTL passes; queued jobs and those that were
 * running when the process died (kill -9, power loss) are queued again in
 * creation order. A job interrupted --max-attempts times fails instead,
 * so a mesh that crashes the daemon cannot crash it forever.
 *
 * SIGTERM/SIGINT: drain. New jobs are refused (503 shutting_down, readyz
 * 503), workers take no new job, running jobs get --drain-seconds to end,
 * then are stopped through their progress callback and written back as
 * queued; queued jobs stay queued on disk; the HTTP listener stops last and
 * the process exits 0. A second signal during the drain stops the running
 * jobs at once.
 *
 * With --store redis:// the jobs wait in a queue that every daemon on the
 * same Redis shares (job_queue.h, queue_feed.c): recovery only reads the
 * records into the index, a feeder claims jobs as workers come free, and
 * a drain hands the claimed jobs back to that queue (those not started at
 * once, the running ones when the drain stops them).
 *
 * Expiry: the janitor removes finished jobs --result-ttl after they ended
 * (GET then gives 404, as for a job that never existed); a lookup treats an
 * expired job as gone even before the janitor's next round.
 */
#include "blas_select.h"
#include "runtime_env.h"
#include "server.h"
#include "memory_budget.h"
#include "circlemap_error.h"
#include "problem.h"
#include "queue_feed.h"
#include "shared_jobs.h"
#include "redis_conn.h"
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <sys/stat.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

typedef struct janitor {
    srv_ctx *ctx;
    pthread_t thread;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int stop;
} janitor;

static void expire_round(srv_ctx *ctx)
{
    srv_job *batch[64];
    size_t n;
    while ((n = srv_jobs_take_expired(ctx->jobs, srv_now_us(), batch, 64)) > 0) {
        for (size_t i = 0; i < n; i++) {
            cm_error err;
            if (srv_store_delete_job(ctx->store, batch[i]->id, &err) != CM_OK)
                srv_log_emit(ctx->log, "error", "store.error",
                             json_pack("{s:s,s:s}", "job_id", batch[i]->id, "message", err.message));
            if (ctx->shared && batch[i]->idem_key) srv_shared_forget_key(ctx, batch[i]);
            srv_job_event(ctx, "job.expired", batch[i], json_pack("{s:s}", "state", srv_state_name(batch[i]->state)));
            srv_jobs_release(ctx->jobs, batch[i]);
        }
        if (n < 64) break;
    }
}

static void *janitor_main(void *arg)
{
    janitor *jn = arg;
    /* a quarter of the TTL between rounds keeps a job at most 25% past its
     * time (lookups hide it at once anyway), within [0.25 s, 60 s] */
    double period = jn->ctx->cfg.result_ttl / 4;
    if (period < 0.25) period = 0.25;
    if (period > 60) period = 60;
    pthread_mutex_lock(&jn->mu);
    while (!jn->stop) {
        pthread_mutex_unlock(&jn->mu);
        if (jn->ctx->cfg.result_ttl > 0) expire_round(jn->ctx);
        pthread_mutex_lock(&jn->mu);
        int64_t until = srv_mono_us() + (int64_t)(period * 1e6);
        struct timespec ts = {(time_t)(until / 1000000), (long)(until % 1000000) * 1000};
        while (!jn->stop && pthread_cond_timedwait(&jn->cv, &jn->mu, &ts) != ETIMEDOUT) {}
    }
    pthread_mutex_unlock(&jn->mu);
    return NULL;
}

static int cmp_created(const void *a, const void *b)
{
    const srv_job *x = *(srv_job *const *)a, *y = *(srv_job *const *)b;
    if (x->created_us != y->created_us) return x->created_us < y->created_us ? -1 : 1;
    return strcmp(x->id, y->id);
}

/* Read every record back; jobs to run again into *todo (ascending creation). */
static cm_status recover(srv_ctx *ctx, srv_job ***todo, size_t *ntodo, cm_error *err)
{
    char **ids = NULL;
    size_t n = 0;
    *todo = NULL;
    *ntodo = 0;
    cm_status s = srv_store_list_records(ctx->store, &ids, &n, err);
    if (s) return s;
    srv_job **all = calloc(n ? n : 1, sizeof *all);
    if (!all) {
        for (size_t i = 0; i < n; i++) free(ids[i]);
        free(ids);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory recovering %zu jobs", n);
    }
    size_t m = 0, finished = 0, requeued = 0, failed = 0;
    for (size_t i = 0; i < n; i++) {
        char *text = NULL, msg[256];
        size_t len = 0;
        cm_error e;
        if (srv_store_get_record(ctx->store, ids[i], &text, &len, &e) != CM_OK || !text) {
            srv_log_emit(ctx->log, "error", "recovery.unreadable",
                         json_pack("{s:s,s:s}", "job_id", ids[i], "message", text ? "" : e.message));
            free(text);
            continue;
        }
        srv_job *j = srv_job_from_record(text, len, msg, sizeof msg);
        free(text);
        if (!j) {
            /* kept on disk for a person to look at; not served */
            srv_log_emit(ctx->log, "error", "recovery.bad_record", json_pack("{s:s,s:s}", "job_id", ids[i], "message", msg));
            continue;
        }
        all[m++] = j;
    }
    for (size_t i = 0; i < n; i++) free(ids[i]);
    free(ids);
    qsort(all, m, sizeof *all, cmp_created);
    srv_job **run = calloc(m ? m : 1, sizeof *run);
    if (!run) {
        for (size_t i = 0; i < m; i++) srv_jobs_release(ctx->jobs, all[i]);
        free(all);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory recovering jobs");
    }
    size_t r = 0;
    for (size_t i = 0; i < m; i++) {
        srv_job *j = all[i];
        int was_running = j->state == SRV_RUNNING;
        if (ctx->shared) {
            /* the shared queue says what runs where: the index is a cache
             * of the records, and the jobs waiting or running elsewhere are
             * left to the queue (a dead daemon's are taken over after
             * their lease) */
            srv_jobs_insert(ctx->jobs, j, 0);
            srv_jobs_release(ctx->jobs, j);
            finished += srv_state_final(j->state) != 0;
            continue;
        }
        if (was_running && j->attempts >= ctx->cfg.max_attempts) {
            cm_error e;
            cm_fail(&e, CM_ERR_INTERNAL, 0, -1,
                    "the server stopped %d times while running this job (crash, kill or power loss); it is not "
                    "tried again (--max-attempts %d)", j->attempts, ctx->cfg.max_attempts);
            json_t *p = cm_problem_from_error(&e, 500);
            char inst[64];
            snprintf(inst, sizeof inst, "/v1/jobs/%s", j->id);
            if (p) cm_problem_set_instance(p, inst);
            j->state = SRV_FAILED;
            j->finished_us = srv_now_us();
            j->error = p;
            failed++;
        } else if (was_running || j->state == SRV_QUEUED) {
            j->state = SRV_QUEUED;
            j->started_us = 0;
            j->stage = -1;
            j->progress = 0;
            run[r++] = j;
        } else {
            finished++;
        }
        srv_jobs_insert(ctx->jobs, j, 0);
        cm_error perr;
        if (j->state == SRV_FAILED && was_running) srv_job_persist(ctx, j, &perr);
        if (was_running || j->state == SRV_QUEUED)
            srv_job_event(ctx, j->state == SRV_QUEUED ? "job.recovered" : "job.failed", j,
                          json_pack("{s:s,s:b,s:i}", "state", srv_state_name(j->state), "was_running", was_running,
                                    "attempts", j->attempts));
        if (j->state != SRV_QUEUED) srv_jobs_release(ctx->jobs, j); /* the index keeps its own */
    }
    requeued = r;
    free(all);
    srv_log_emit(ctx->log, "info", "recovery.done",
                 json_pack("{s:I,s:I,s:I}", "finished", (json_int_t)finished, "queued", (json_int_t)requeued,
                           "failed", (json_int_t)failed));
    *todo = run; /* each holds the reference from srv_job_from_record: the queue's */
    *ntodo = r;
    return CM_OK;
}

/* "<host name>-<8 hex digits>": the pod's or machine's name, for people,
 * and random digits, since one machine may run several daemons (and a pod
 * keeps its name across restarts). 0 ok. */
static int make_daemon_id(char *out, size_t n)
{
    char host[64] = "circlemapd";
    if (gethostname(host, sizeof host) != 0 || !host[0]) snprintf(host, sizeof host, "circlemapd");
    host[sizeof host - 1] = 0;
    uint8_t r[4];
    char hex[9];
    if (srv_random_bytes(r, sizeof r) != 0) return -1;
    srv_hex(r, sizeof r, hex);
    snprintf(out, n, "%.60s-%s", host, hex);
    return 0;
}

/* The store --store names: the data directory, or Redis (whose password
 * file is read here and wiped from memory once the pool has its copy). */
static cm_status open_store(srv_ctx *ctx, cm_error *err)
{
    if (strncmp(ctx->cfg.store, "redis", 5) != 0) return srv_store_fs_open(ctx->cfg.data_dir, &ctx->store, err);
    /* the data directory still holds the spool of uploads being received */
    char dir[sizeof ctx->cfg.data_dir];
    snprintf(dir, sizeof dir, "%s", ctx->cfg.data_dir);
    for (char *p = dir + 1;; p++) {
        if (*p == '/' || *p == 0) {
            char c = *p;
            *p = 0;
            if (mkdir(dir, 0755) != 0 && errno != EEXIST)
                return cm_fail(err, CM_ERR_IO, 0, -1, "cannot create the data directory %s (the upload spool): %s",
                               ctx->cfg.data_dir, strerror(errno));
            *p = c;
            if (!c) break;
        }
    }
    char *pw = NULL;
    if (ctx->cfg.redis_password_file[0] && srv_redis_read_password(ctx->cfg.redis_password_file, &pw, err) != CM_OK)
        return err->status;
    srv_store_redis_options o = {ctx->cfg.store, pw, ctx->cfg.redis_timeout, ctx->cfg.workers + 8, 0, NULL,
                                 ctx->cfg.result_ttl};
    char durability[256];
    cm_status s = srv_store_redis_open(&o, &ctx->store, durability, sizeof durability, err);
    if (pw) {
        memset(pw, 0, strlen(pw));
        free(pw);
    }
    if (s) return s;
    srv_log_emit(ctx->log, strstr(durability, "appendfsync always") ? "info" : "warn", "store.durability",
                 json_pack("{s:s,s:s}", "store", ctx->cfg.store, "durability", durability));
    return CM_OK;
}

static void release_queued(void *user, srv_job *job)
{
    srv_ctx *ctx = user;
    srv_jobs_release(ctx->jobs, job);
}

int main(int argc, char **argv)
{
    cm_runtime_reexec(argv); /* may re-exec; see progs/runtime_env.h */
    cm_openmp_serialize();
    /* OpenBLAS and libgomp read their thread counts in constructors that
     * run when the libraries are loaded, before main: a setenv here would
     * come too late, so the daemon sets them and starts itself again once
     * (execv keeps the pid, so supervisors and tests see one process). */
    if (!getenv("OPENBLAS_NUM_THREADS") || !getenv("OMP_NUM_THREADS")) {
        setenv("OPENBLAS_NUM_THREADS", "1", 0);
        setenv("OMP_NUM_THREADS", "1", 0); /* CHOLMOD's OpenMP loops, likewise */
        execv("/proc/self/exe", argv);
        /* no /proc: go on; the settings still reach threads made later */
    }

    srv_ctx ctx;
    memset(&ctx, 0, sizeof ctx);
    char msg[512];
    int rc = srv_config_load(&ctx.cfg, argc, argv, stdout, msg, sizeof msg);
    if (rc > 0) return 0;
    if (rc < 0) {
        fprintf(stderr, "circlemapd: %s\n", msg);
        return 1;
    }
    ctx.log = srv_log_create(stderr);
    if (!ctx.log) {
        fprintf(stderr, "circlemapd: out of memory\n");
        return 1;
    }
    pthread_mutex_init(&ctx.ready_mu, NULL);
    atomic_init(&ctx.draining, 0);

    sigset_t sigs;
    sigemptyset(&sigs);
    sigaddset(&sigs, SIGTERM);
    sigaddset(&sigs, SIGINT);
    pthread_sigmask(SIG_BLOCK, &sigs, NULL); /* inherited by every thread made below */
    signal(SIGPIPE, SIG_IGN);

    cm_error err;
    int exit_code = 1;
    srv_http *http = NULL;
    janitor jn;
    memset(&jn, 0, sizeof jn);
    int janitor_started = 0;
    srv_job **todo = NULL;
    size_t ntodo = 0;

    if (ctx.cfg.token_file[0] && srv_tokens_load(ctx.cfg.token_file, &ctx.tokens, &err) != CM_OK) goto fatal;
    if (make_daemon_id(ctx.daemon_id, sizeof ctx.daemon_id) != 0) {
        cm_fail(&err, CM_ERR_IO, 0, -1, "no randomness for the daemon's id");
        goto fatal;
    }
    if (open_store(&ctx, &err) != CM_OK) goto fatal;
    if (!strcmp(ctx.store->ops->name, "redis") &&
        srv_shared_queue_redis_open(ctx.store, ctx.daemon_id, (int64_t)(ctx.cfg.lease_seconds * 1000), &ctx.shared,
                                    &err) != CM_OK)
        goto fatal;
    ctx.jobs = srv_jobs_create((int64_t)(ctx.cfg.result_ttl * 1e6));
    ctx.metrics = srv_metrics_create();
    if (!ctx.jobs || !ctx.metrics) {
        cm_fail(&err, CM_ERR_NOMEM, 0, -1, "out of memory");
        goto fatal;
    }
    if (recover(&ctx, &todo, &ntodo, &err) != CM_OK) goto fatal;
    ctx.queue = srv_queue_create(ctx.cfg.queue_length, ctx.cfg.workers, srv_worker_run, &ctx);
    if (!ctx.queue) {
        for (size_t i = 0; i < ntodo; i++) srv_jobs_release(ctx.jobs, todo[i]);
        free(todo);
        cm_fail(&err, CM_ERR_NOMEM, 0, -1, "cannot start %d worker threads", ctx.cfg.workers);
        goto fatal;
    }
    srv_memory_budget_start(&ctx); /* --max-memory (or its default) into the queue, before any push */
    for (size_t i = 0; i < ntodo; i++) srv_queue_push_recovered(ctx.queue, todo[i]);
    free(todo);
    if (ctx.shared && srv_feed_start(&ctx, ctx.shared, ctx.cfg.lease_seconds, &ctx.feed, &err) != CM_OK) goto fatal;

    jn.ctx = &ctx;
    pthread_mutex_init(&jn.mu, NULL);
    pthread_cond_init(&jn.cv, NULL);
    {
        pthread_condattr_t ca;
        pthread_condattr_init(&ca);
        pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
        pthread_cond_destroy(&jn.cv);
        pthread_cond_init(&jn.cv, &ca);
        pthread_condattr_destroy(&ca);
    }
    if (pthread_create(&jn.thread, NULL, janitor_main, &jn) != 0) {
        cm_fail(&err, CM_ERR_NOMEM, 0, -1, "cannot start the janitor thread");
        goto fatal;
    }
    janitor_started = 1;

    if (srv_http_start(&ctx, &http, &err) != CM_OK) goto fatal;
    srv_log_emit(ctx.log, "info", "listening",
                 json_pack("{s:s,s:i,s:s,s:s,s:s,s:s,s:i,s:i,s:I,s:I,s:I,s:f,s:f,s:b,s:b}", "version", CM_VERSION, "port",
                           srv_http_port(http), "listen", ctx.cfg.listen, "data_dir", ctx.cfg.data_dir, "store",
                           ctx.store->ops->name, "daemon_id", ctx.daemon_id, "workers",
                           ctx.cfg.workers, "queue_length", ctx.cfg.queue_length, "max_upload",
                           (json_int_t)ctx.cfg.max_upload, "max_inflight", (json_int_t)srv_http_inflight_cap(http),
                           "max_faces", (json_int_t)ctx.cfg.max_faces,
                           "job_timeout_s", ctx.cfg.job_timeout, "result_ttl_s", ctx.cfg.result_ttl, "tls",
                           ctx.cfg.tls_cert[0] != 0, "tokens", ctx.tokens != NULL));

    int sig = 0;
    while (sigwait(&sigs, &sig) != 0) {}
    srv_log_emit(ctx.log, "info", "drain.start",
                 json_pack("{s:s,s:f}", "signal", sig == SIGTERM ? "SIGTERM" : "SIGINT", "drain_seconds",
                           ctx.cfg.drain_seconds));
    atomic_store(&ctx.draining, 1);
    srv_queue_stop(ctx.queue);
    /* a shared queue gets the claimed jobs that had not started back at once */
    int handed_back = srv_feed_stop(ctx.feed);
    int64_t deadline = srv_mono_us() + (int64_t)(ctx.cfg.drain_seconds * 1e6);
    /* wait for running jobs, in short steps so a second signal is seen */
    sigset_t pending;
    while (!srv_queue_wait_idle(ctx.queue, srv_mono_us() + 100000 < deadline ? srv_mono_us() + 100000 : deadline)) {
        sigpending(&pending);
        if (sigismember(&pending, SIGTERM) || sigismember(&pending, SIGINT)) {
            sigwait(&sigs, &sig);
            srv_log_emit(ctx.log, "info", "drain.hurry", json_pack("{s:s}", "reason", "second signal"));
            break;
        }
        if (srv_mono_us() >= deadline) break;
    }
    int stopped = srv_jobs_cancel_running(ctx.jobs, SRV_CANCEL_SHUTDOWN);
    srv_queue_join(ctx.queue);
    srv_jobs_wake_all(ctx.jobs);
    srv_http_stop(http);
    http = NULL;
    srv_queue_stats qs;
    srv_queue_stats_get(ctx.queue, &qs);
    srv_log_emit(ctx.log, "info", "drain.done",
                 json_pack("{s:i,s:I,s:i}", "requeued_running", stopped, "left_queued", (json_int_t)qs.depth,
                           "handed_back", handed_back));
    exit_code = 0;
    goto done;

fatal:
    srv_log_emit(ctx.log, "error", "startup.failed", json_pack("{s:s,s:s}", "code", cm_status_name(err.status),
                                                               "message", err.message));
    fprintf(stderr, "circlemapd: %s\n", err.message);
done:
    srv_http_stop(http);
    if (janitor_started) {
        pthread_mutex_lock(&jn.mu);
        jn.stop = 1;
        pthread_cond_signal(&jn.cv);
        pthread_mutex_unlock(&jn.mu);
        pthread_join(jn.thread, NULL);
    }
    if (jn.ctx) {
        pthread_cond_destroy(&jn.cv);
        pthread_mutex_destroy(&jn.mu);
    }
    srv_feed_free(ctx.feed);
    srv_queue_free(ctx.queue, release_queued);
    srv_shared_queue_close(ctx.shared);
    srv_jobs_free(ctx.jobs);
    srv_metrics_free(ctx.metrics);
    srv_store_close(ctx.store);
    srv_tokens_free(ctx.tokens);
    pthread_mutex_destroy(&ctx.ready_mu);
    srv_log_emit(ctx.log, "info", "exit", json_pack("{s:i}", "code", exit_code));
    srv_log_free(ctx.log);
    return exit_code;
}
