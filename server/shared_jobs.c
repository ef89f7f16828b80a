/* shared_jobs.c - any daemon answers for any job, with a shared queue
 * (--store redis://): the in-memory index (jobs.h) is then only a cache of
 * the records in the store, which every daemon reads again when it is
 * asked about a job.
 *
 * A lookup (srv_shared_find) reads the job's record: absent means the job
 * is gone (deleted on another daemon, or expired) and the cached copy is
 * removed (a run of it here is asked to stop); present, it must belong to
 * the asking token (else not found, as on one daemon), and the cached copy
 * takes the record's state, stage, progress, times, attempts, error and
 * statistics, unless this daemon is running the job, whose own copy is
 * the newer. The daemon running a job writes its record at most once a
 * second from the progress reports (worker.c), so other daemons see the
 * stage and progress move.
 *
 * Prefer: wait for a job another daemon runs is a short poll of the record
 * (every POLL_US), between waits on the cache's condition variable, which
 * a run here still wakes at once.
 *
 * Listing (srv_shared_sync): the ids in the store that the cache lacks are
 * read in, the cached jobs the store lacks are dropped, and the cached jobs
 * that are not final are read again; the page then comes from the cache.
 */
#include "shared_jobs.h"
#include "circlemap_error.h"
#include "sha256.h"
#include <stdlib.h>
#include <string.h>

#define POLL_US 250000

/* The record of id into a job (one reference, not indexed); *gone when
 * there is none. */
static cm_status read_record(srv_ctx *ctx, const char *id, srv_job **out, int *gone, cm_error *err)
{
    *out = NULL;
    *gone = 0;
    char *text = NULL, msg[256];
    size_t len = 0;
    cm_status s = srv_store_get_record(ctx->store, id, &text, &len, err);
    if (s) return s;
    if (!text) {
        *gone = 1;
        return CM_OK;
    }
    *out = srv_job_from_record(text, len, msg, sizeof msg);
    free(text);
    if (!*out) return cm_fail(err, CM_ERR_IO, 0, -1, "job %s: %s", id, msg);
    return CM_OK;
}

/* Bring the cached copy of id in line with its record (see the top). A
 * new reference to it, or NULL (*gone: no such job). */
static srv_job *refresh(srv_ctx *ctx, const char *id, int *gone, cm_error *err)
{
    srv_job *fresh = NULL;
    if (read_record(ctx, id, &fresh, gone, err) != CM_OK) return NULL;
    srv_job *cached = srv_jobs_find_any(ctx->jobs, id);
    if (*gone) {
        if (cached) {
            srv_jobs_remove(ctx->jobs, cached, SRV_CANCEL_DELETE);
            srv_jobs_release(ctx->jobs, cached);
        }
        return NULL;
    }
    if (cached) {
        srv_jobs_refresh(ctx->jobs, cached, fresh);
        srv_jobs_release(ctx->jobs, fresh);
        return cached;
    }
    srv_jobs_insert(ctx->jobs, fresh, 0); /* the index's reference; ours stays the caller's */
    return fresh;
}

srv_job *srv_shared_find(srv_ctx *ctx, const char *id, const char *owner, cm_error *err)
{
    cm_error_clear(err);
    int gone = 0;
    srv_job *j = refresh(ctx, id, &gone, err);
    if (!j) return NULL;
    /* the same answer as the cache's lookup: owner, expiry, pending */
    srv_job *found = srv_jobs_find(ctx->jobs, id, owner);
    srv_jobs_release(ctx->jobs, j);
    return found;
}

int srv_shared_wait_final(srv_ctx *ctx, srv_job *job, int64_t deadline_mono)
{
    for (;;) {
        int64_t now = srv_mono_us();
        int64_t step = now + POLL_US < deadline_mono ? now + POLL_US : deadline_mono;
        if (srv_jobs_wait_final(ctx->jobs, job, step)) return 1;
        if (srv_mono_us() >= deadline_mono || atomic_load(&ctx->draining)) return 0;
        if (srv_jobs_is_deleted(ctx->jobs, job)) return 0;
        cm_error err;
        int gone = 0;
        srv_job *j = refresh(ctx, job->id, &gone, &err);
        if (j) srv_jobs_release(ctx->jobs, j);
        if (gone) return 0;
    }
}

cm_status srv_shared_sync(srv_ctx *ctx, cm_error *err)
{
    char **ids = NULL;
    size_t n = 0;
    cm_status s = srv_store_list_records(ctx->store, &ids, &n, err);
    if (s) return s;
    for (size_t i = 0; i < n && !s; i++) {
        srv_job *cached = srv_jobs_find_any(ctx->jobs, ids[i]);
        int stale = !cached || srv_jobs_not_final_elsewhere(ctx->jobs, cached);
        if (cached) srv_jobs_release(ctx->jobs, cached);
        if (!stale) continue;
        int gone = 0;
        srv_job *j = refresh(ctx, ids[i], &gone, err);
        if (j) srv_jobs_release(ctx->jobs, j);
        else if (!gone) s = err ? err->status : CM_ERR_IO;
    }
    /* cached jobs that the store no longer has: deleted elsewhere */
    if (!s) srv_jobs_keep_only(ctx->jobs, (const char *const *)ids, n);
    for (size_t i = 0; i < n; i++) free(ids[i]);
    free(ids);
    return s;
}

void srv_shared_forget_key(srv_ctx *ctx, const srv_job *job)
{
    if (!job->idem_key) return;
    char fp[65];
    cm_error err;
    srv_shared_key_fingerprint(job->owner, job->idem_key, fp);
    if (ctx->shared->ops->forget_key(ctx->shared->impl, fp, job->id, &err) != CM_OK)
        srv_log_emit(ctx->log, "error", "queue.error", json_pack("{s:s,s:s}", "job_id", job->id, "message", err.message));
}
