/* worker.c - one job run on a worker thread: read the stored upload, run
 * the pipeline with progress and cancellation, store the results, commit
 * the record.
 *
 * The run is cm_atlas_build (circlemap_atlas.h) with the spec's options:
 * a mesh that is one disk whose map meets the chart bounds, and every
 * prescribed boundary or "charts": "single", give the one-chart result,
 * whose outputs (write_outputs) are byte for byte what the one-chart
 * pipeline gave before atlases; any other mesh becomes an atlas of charts
 * (write_atlas_outputs: the OBJ with a vt per chart corner, the input glTF
 * with the mapped primitive split along the seams, the SVG of the square,
 * and the atlas's statistics document, as the CLI writes them). The
 * progress callback reaches every chart's map, so DELETE, the time limit
 * and a drain stop an atlas too; its stage and progress restart with each
 * chart but are shown monotone (srv_jobs_progress keeps the maximum).
 *
 * Order of writes for a succeeded job: every result blob first (each one
 * atomic), the record with state "succeeded" last. The record is the commit
 * point: after a crash before it, the job is still "running" on disk and
 * runs again at start-up; after it, every blob it names exists.
 *
 * Cancellation comes through the progress callback, which the pipeline
 * calls between iterations: DELETE (the job is forgotten and its files
 * removed), the time limit (the job fails with an error saying so) and the
 * drain deadline of a shutdown (the job goes back to "queued" on disk and
 * runs at the next start; that run does not count as an attempt).
 *
 * A full disk (CM_ERR_NO_SPACE from the store) while the results are
 * written is not the job's fault and may pass (the TTL expires old jobs, an
 * operator frees space): the blobs written so far are removed, so the run
 * gives back what it took, and the job goes back to "queued" with "retry"
 * in its status saying why. The run counts as an attempt; the next one
 * starts after RETRY_BASE_S doubling per attempt (5, 10, 20 s...), so a disk
 * that stays full costs a run per delay, not a spin. After --max-attempts
 * runs the job fails with code insufficient_storage. The worker waits the
 * delay out itself (no other thread or timer to own the job meanwhile),
 * woken early by DELETE or a drain, then puts the job at the back of the
 * queue, behind the jobs that waited meanwhile.
 *
 * A store that is unavailable (Redis down or refusing writes: store.h) is
 * waited for, not held against the job: reading the upload, writing the
 * results and the final record are tried again (0.5 s doubling to 5 s)
 * until they succeed, with the results kept in memory meanwhile; a drain
 * or DELETE ends the wait (the job then runs again wherever the store says
 * it stands). A job whose run fails is recorded as failed the same way.
 *
 * With a shared queue (--store redis://, job_queue.h) every write of the
 * run carries the job's fencing token, so a daemon that lost its lease
 * (paused, cut off) writes nothing once another daemon has the job; the
 * final record goes with the removal of the queue entry (finish), a run
 * stopped by a drain goes back to the shared queue at once (hand_back),
 * and a DELETE drops the entry. A lost lease (the heartbeat's renew or a
 * refused write tells) ends the run without a write.
 *
 * Memory after a job: glibc's malloc keeps what a job freed for the next
 * allocations of the same arena (one per worker thread, roughly). Its
 * default mmap threshold is dynamic: each large block freed raises it (up
 * to 32 MiB) and the trim threshold with it (to twice that), so the
 * pipeline's big arrays soon come from the arenas' heaps, and a heap's free
 * top of up to 64 MiB is never returned; malloc_trim does not help there,
 * as it shrinks only the main arena's top. So the daemon's resident set
 * climbed by ~150 MB over a burst of jobs and stayed there, without a leak.
 * Fixed thresholds end that: blocks of MALLOC_MMAP_THRESHOLD and more (the
 * factors, the per-face and per-edge arrays) are mapped for the job and
 * unmapped when it frees them (with glibc.malloc.hugetlb=1, the programs'
 * setting, the big ones get huge pages, so mapping afresh costs few page
 * faults: measured about 5 % more than with the default), the smaller
 * ones stay in the arenas, whose free tops are given back past
 * MALLOC_TRIM_THRESHOLD, and malloc_trim(0) after each job returns the
 * free pages inside the heaps. The roads not taken, measured the same way
 * (see the commit): malloc_trim alone (most of the growth stays), a fixed
 * trim threshold alone (the mmap threshold then stays at 128 KiB: a
 * quarter more page faults), M_ARENA_MAX 2 (worse: the workers and the
 * HTTP threads fragment the arenas they share). Set once, at the first
 * job: mallopt changes process-wide settings, and glibc has no per-job
 * arenas to ask for.
 */
#include "server.h"
#include "memory_budget.h"
#include "atlas_json.h"
#include "gltf_json.h"
#include "circlemap_atlas.h"
#include "circlemap_error.h"
#include "problem.h"
#include "stats_json.h"
#include "queue_feed.h"
#include "upload.h"
#include <malloc.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* malloc's fixed thresholds (see above): blocks from this size up are
 * mapped and unmapped on their own; an arena's free top past the trim
 * threshold is given back. */
#define MALLOC_MMAP_THRESHOLD (1 << 20)
#define MALLOC_TRIM_THRESHOLD (1 << 20)

static pthread_once_t malloc_once = PTHREAD_ONCE_INIT;

static void malloc_setup(void)
{
    mallopt(M_MMAP_THRESHOLD, MALLOC_MMAP_THRESHOLD);
    mallopt(M_TRIM_THRESHOLD, MALLOC_TRIM_THRESHOLD);
}

/* The first retry after a full disk waits this long; each next one twice as long, at most RETRY_MAX_S. */
#define RETRY_BASE_S 5.0
#define RETRY_MAX_S 300.0

/* While the store is unavailable (store.h), the next try after this long, doubling to at most STORE_WAIT_MAX_S. */
#define STORE_WAIT_BASE_S 0.5
#define STORE_WAIT_MAX_S 5.0

typedef struct run_state {
    srv_ctx *ctx;
    srv_job *job;
    int64_t written_mono; /* the record's last write from here (a shared queue's job) */
} run_state;

/* How often a job of a shared queue writes its record while it runs, so
 * that the other daemons show its stage and progress (shared_jobs.c). */
#define PROGRESS_WRITE_US 1000000

static int on_progress(void *user, cm_stage stage, double fraction)
{
    run_state *r = user;
    int64_t now = srv_mono_us();
    srv_cancel c = srv_jobs_progress(r->ctx->jobs, r->job, (int)stage, fraction, now);
    if (c == SRV_CANCEL_NONE && r->job->claim.fence > 0 && now - r->written_mono >= PROGRESS_WRITE_US) {
        r->written_mono = now;
        cm_error e;
        /* refused: a newer claim, or the job deleted on another daemon
         * (which removes its fence): either way the run is not ours now */
        if (srv_job_persist(r->ctx, r->job, &e) != CM_OK && srv_store_fenced(&e)) {
            srv_jobs_cancel_job(r->ctx->jobs, r->job, SRV_CANCEL_LEASE_LOST);
            c = SRV_CANCEL_LEASE_LOST;
        }
    }
    return c != SRV_CANCEL_NONE;
}

void srv_job_event(srv_ctx *ctx, const char *event, srv_job *job, json_t *extra)
{
    json_t *f = json_pack("{s:s}", "job_id", job->id);
    if (f && json_is_object(extra)) json_object_update(f, extra);
    json_decref(extra);
    srv_log_emit(ctx->log, strcmp(event, "job.failed") ? "info" : "warn", event, f);
}

cm_status srv_job_persist(srv_ctx *ctx, srv_job *job, cm_error *err)
{
    if (srv_jobs_is_deleted(ctx->jobs, job)) return CM_OK; /* never bring a deleted job back */
    char *text = srv_job_record_text(ctx->jobs, job);
    if (!text) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory writing the record of job %s", job->id);
    cm_status s = srv_store_put_record_fenced(ctx->store, job->id, text, strlen(text), job->claim.fence, err);
    free(text);
    if (s) srv_log_emit(ctx->log, "error", "store.error",
                        json_pack("{s:s,s:s}", "job_id", job->id, "message", err ? err->message : ""));
    return s;
}

static cm_status put_blob(srv_ctx *ctx, srv_job *job, const char *name, const char *data, size_t len,
                          cm_error *err)
{
    return srv_store_put_blob_fenced(ctx->store, job->id, name, data, len, job->claim.fence, err);
}

/* What the writes need of the spec, which run_pipeline frees. */
typedef struct write_choice {
    int texcoord; /* the glTF set the UVs go to (cm_gltf_write_options.texcoord) */
} write_choice;

/* Every output of a succeeded run into the store; *stats_doc gets the
 * statistics document. */
static cm_status write_outputs(srv_ctx *ctx, srv_job *job, const cm_mesh *mesh, const cm_gltf *doc,
                               const cm_result *res, const write_choice *wc, json_t **stats_doc, cm_error *err)
{
    char *buf = NULL;
    size_t len = 0;
    cm_status s = cm_obj_write(mesh, res, &buf, &len, err);
    if (!s) s = put_blob(ctx, job, SRV_BLOB_RESULT_PREFIX "obj", buf, len, err);
    free(buf);
    for (int binary = 1; !s && doc && binary >= 0; binary--) {
        cm_gltf_write_options wo = {0};
        wo.binary = binary;
        wo.texcoord = wc->texcoord;
        buf = NULL;
        s = cm_gltf_write_ex(doc, mesh, res, &wo, &buf, &len, NULL, NULL, err);
        if (!s) s = put_blob(ctx, job, binary ? SRV_BLOB_RESULT_PREFIX "glb" : SRV_BLOB_RESULT_PREFIX "gltf",
                             buf, len, err);
        free(buf);
    }
    if (!s) {
        buf = NULL;
        s = cm_svg_write(mesh, res, &buf, &len, err);
        if (!s) s = put_blob(ctx, job, SRV_BLOB_PREVIEW, buf, len, err);
        free(buf);
    }
    if (!s) {
        *stats_doc = cm_stats_to_json(cm_result_stats(res));
        char *text = cm_stats_to_json_text(cm_result_stats(res));
        if (!*stats_doc || !text) s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory writing statistics");
        else s = put_blob(ctx, job, SRV_BLOB_STATS, text, strlen(text), err);
        free(text);
    }
    return s;
}

/* The outputs of a multi-chart atlas, the same blobs as write_outputs
 * (a glTF upload gets result.glb and result.gltf, the mesh's primitive
 * split along the seams). stats.json is cm_atlas_stats_to_json with, for
 * glTF, "gltf_vertex_origin": the input POSITION element each written
 * vertex copies (as the CLI's --stats), so a client can carry per-vertex
 * data of its own over; the status document's copy (*stats_doc) leaves
 * that array out, since it holds one number per vertex and the status
 * document is polled and kept in the job's record. */
static cm_status write_atlas_outputs(srv_ctx *ctx, srv_job *job, const cm_mesh *mesh, const cm_gltf *doc,
                                     const cm_atlas *atlas, const write_choice *wc, json_t **stats_doc,
                                     cm_error *err)
{
    char *buf = NULL;
    size_t len = 0;
    int32_t *origin = NULL;
    size_t n_origin = 0;
    cm_gltf_write_report rep = {0};
    cm_status s = cm_atlas_obj_write(mesh, atlas, &buf, &len, err);
    if (!s) s = put_blob(ctx, job, SRV_BLOB_RESULT_PREFIX "obj", buf, len, err);
    free(buf);
    for (int binary = 1; !s && doc && binary >= 0; binary--) {
        cm_gltf_write_options wo = {0};
        wo.binary = binary;
        wo.texcoord = wc->texcoord;
        wo.report = &rep; /* the same for both files */
        buf = NULL;
        /* both files have the same vertices: the origin of the first serves */
        s = cm_gltf_write_atlas(doc, mesh, atlas, &wo, &buf, &len, NULL, NULL, binary ? &origin : NULL,
                                binary ? &n_origin : NULL, err);
        if (!s) s = put_blob(ctx, job, binary ? SRV_BLOB_RESULT_PREFIX "glb" : SRV_BLOB_RESULT_PREFIX "gltf",
                             buf, len, err);
        free(buf);
    }
    if (!s) {
        buf = NULL;
        s = cm_atlas_svg_write(mesh, atlas, &buf, &len, err);
        if (!s) s = put_blob(ctx, job, SRV_BLOB_PREVIEW, buf, len, err);
        free(buf);
    }
    if (!s) {
        *stats_doc = cm_atlas_stats_to_json(atlas);
        json_t *file = cm_atlas_stats_to_json(atlas);
        if (doc) { /* the scene's primitives, instances and tangents, in both */
            json_t *g = cm_gltf_scene_to_json(doc, &rep);
            if (!g || !*stats_doc || !file || json_object_set(*stats_doc, "gltf", g) ||
                json_object_set(file, "gltf", g)) {
                json_decref(*stats_doc);
                *stats_doc = NULL;
            }
            json_decref(g);
        }
        if (file && origin) {
            json_t *arr = json_array();
            for (size_t i = 0; arr && i < n_origin; i++)
                if (json_array_append_new(arr, json_integer(origin[i]))) { json_decref(arr); arr = NULL; }
            if (!arr || json_object_set_new(file, "gltf_vertex_origin", arr)) { json_decref(file); file = NULL; }
        }
        char *text = cm_json_document_text(file); /* takes file */
        if (!*stats_doc || !text) s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory writing statistics");
        else s = put_blob(ctx, job, SRV_BLOB_STATS, text, strlen(text), err);
        free(text);
    }
    free(origin);
    return s;
}

/* Remove whatever write_outputs stored before it failed (absent blobs are
 * no error), so that a run stopped by a full disk gives its space back. */
static void remove_outputs(srv_ctx *ctx, srv_job *job)
{
    static const char *const NAMES[] = {SRV_BLOB_RESULT_PREFIX "obj", SRV_BLOB_RESULT_PREFIX "glb",
                                        SRV_BLOB_RESULT_PREFIX "gltf", SRV_BLOB_PREVIEW, SRV_BLOB_STATS};
    for (size_t i = 0; i < sizeof NAMES / sizeof NAMES[0]; i++) {
        cm_error err;
        if (srv_store_delete_blob(ctx->store, job->id, NAMES[i], &err) != CM_OK)
            srv_log_emit(ctx->log, "error", "store.error",
                         json_pack("{s:s,s:s}", "job_id", job->id, "message", err.message));
    }
}

/* Seconds before run number attempts + 1 after a full disk. */
static double retry_delay(int attempts)
{
    double d = RETRY_BASE_S;
    for (int i = 1; i < attempts && d < RETRY_MAX_S; i++) d *= 2;
    return d < RETRY_MAX_S ? d : RETRY_MAX_S;
}

/* Wait until the job may run again, in steps short enough to see a drain
 * start (which does not wake the index); 0 when the delay has passed, -1
 * when it was cut short (DELETE, drain, shutdown). */
static int wait_retry(srv_ctx *ctx, srv_job *job, int64_t until_mono)
{
    for (;;) {
        if (atomic_load(&ctx->draining)) return -1;
        int64_t now = srv_mono_us();
        if (now >= until_mono) return 0;
        int64_t step = now + 250000 < until_mono ? now + 250000 : until_mono;
        if (srv_jobs_wait_interrupted(ctx->jobs, job, step)) return -1;
    }
}

/* Wait before the next try of a store that is unavailable (store.h:
 * Redis down or refusing writes): 0.5 s doubling to 5 s with *tries; 0
 * when the time has passed, -1 when a drain, DELETE or shutdown cut it
 * short (then the caller gives up, and the job's record in the store is
 * whatever was last written: a drain or a restart runs it again). */
static int wait_store(srv_ctx *ctx, srv_job *job, int *tries, const cm_error *err)
{
    double d = STORE_WAIT_BASE_S;
    for (int i = 0; i < *tries && d < STORE_WAIT_MAX_S; i++) d *= 2;
    if (d > STORE_WAIT_MAX_S) d = STORE_WAIT_MAX_S;
    if (*tries == 0)
        srv_log_emit(ctx->log, "warn", "store.waiting",
                     json_pack("{s:s,s:s}", "job_id", job->id, "message", err->message));
    (*tries)++;
    return wait_retry(ctx, job, srv_mono_us() + (int64_t)(d * 1e6));
}

/* srv_job_persist, tried again while the store is unavailable (the
 * results are written already: the record is what makes them count). */
static void persist_until_stored(srv_ctx *ctx, srv_job *job)
{
    cm_error err;
    int tries = 0;
    while (srv_job_persist(ctx, job, &err) != CM_OK && srv_store_unavailable(&err) &&
           wait_store(ctx, job, &tries, &err) == 0) {}
}

/* The end of a run of a job claimed from the shared queue (job_queue.h):
 * its record, final or (back) queued again, and its queue entry in one
 * step, tried again while the store is unavailable. A newer claim (the
 * lease was lost) leaves everything to the daemon that has the job. */
static void commit_shared(srv_ctx *ctx, srv_job *job, int back)
{
    cm_error err;
    int tries = 0, lost = 0;
    for (;;) {
        char *text = srv_job_record_text(ctx->jobs, job);
        if (!text) {
            srv_log_emit(ctx->log, "error", "queue.error", json_pack("{s:s,s:s}", "job_id", job->id, "message", "out of memory"));
            return;
        }
        const srv_shared_queue_ops *o = ctx->shared->ops;
        cm_status s = back ? o->hand_back(ctx->shared->impl, &job->claim, text, strlen(text), &lost, &err)
                           : o->finish(ctx->shared->impl, &job->claim, text, strlen(text), &lost, &err);
        free(text);
        if (!s) break;
        if (!srv_store_unavailable(&err) || wait_store(ctx, job, &tries, &err) != 0) {
            srv_log_emit(ctx->log, "error", "queue.error", json_pack("{s:s,s:s}", "job_id", job->id, "message", err.message));
            return;
        }
    }
    if (lost)
        srv_job_event(ctx, "job.lease_lost", job, json_pack("{s:I,s:s}", "fence", (json_int_t)job->claim.fence,
                                                            "noticed_by", back ? "hand-back" : "finish"));
}

/* Read, parse and run; fills *atlas (or err) and *wc. */
static cm_status run_pipeline(srv_ctx *ctx, srv_job *job, cm_mesh **mesh, cm_gltf **doc,
                              cm_atlas **atlas, write_choice *wc, cm_error *err)
{
    char *bytes = NULL;
    size_t len = 0;
    cm_spec *spec = NULL;
    int32_t *face_group = NULL;
    cm_status s;
    int tries = 0;
    while ((s = srv_store_get_blob(ctx->store, job->id, SRV_BLOB_MESH, &bytes, &len, err)) != CM_OK &&
           srv_store_unavailable(err) && wait_store(ctx, job, &tries, err) == 0) {}
    if (!s && !bytes) s = cm_fail(err, CM_ERR_IO, 0, -1, "the stored upload of job %s is missing", job->id);
    if (!s) s = cm_spec_parse(job->spec_text, strlen(job->spec_text), &spec, err);
    if (!s) s = srv_mesh_read(srv_format_from_name(job->format), bytes, len, spec, mesh, doc, err);
    free(bytes); /* the parsed mesh is all the run needs */
    if (!s) s = cm_gltf_face_groups(*doc, *mesh, (cm_gltf_grouping)spec->gltf_group, &face_group, err);
    if (!s) {
        run_state rs = {ctx, job, srv_mono_us()};
        cm_atlas_options o = spec->atlas;
        o.map.progress = on_progress;
        o.map.progress_user = &rs;
        o.face_group = face_group;
        wc->texcoord = spec->texcoord;
        s = cm_atlas_build(*mesh, &o, atlas, err);
    }
    free(face_group);
    cm_spec_free(spec);
    return s;
}

static json_t *job_problem(const srv_job *job, const cm_error *err)
{
    json_t *p = cm_problem_from_error(err, 0);
    char inst[64];
    snprintf(inst, sizeof inst, "/v1/jobs/%s", job->id);
    if (p) cm_problem_set_instance(p, inst);
    return p;
}

void srv_worker_run(void *user, srv_job *job)
{
    srv_ctx *ctx = user;
    srv_jobs *jobs = ctx->jobs;
    pthread_once(&malloc_once, malloc_setup);
    int64_t t0 = srv_mono_us(), now = srv_now_us();
    int64_t deadline = ctx->cfg.job_timeout > 0 ? t0 + (int64_t)(ctx->cfg.job_timeout * 1e6) : 0;
    if (srv_jobs_start_run(jobs, job, now, deadline) != 0) { /* deleted while it waited */
        if (job->claim.fence > 0) {
            cm_error qerr;
            if (ctx->shared->ops->drop(ctx->shared->impl, &job->claim, &qerr) != CM_OK)
                srv_log_emit(ctx->log, "error", "queue.error", json_pack("{s:s,s:s}", "job_id", job->id, "message", qerr.message));
            srv_feed_unhold(ctx->feed, job);
        }
        srv_jobs_release(jobs, job);
        return;
    }
    double waited = (double)(now - job->created_us) / 1e6;
    cm_error perr;
    int shared = job->claim.fence > 0; /* claimed from the shared queue */
    if (srv_job_persist(ctx, job, &perr) != CM_OK && srv_store_fenced(&perr)) {
        /* a newer claim exists already: the job is another daemon's */
        srv_job_event(ctx, "job.lease_lost", job, json_pack("{s:I,s:s}", "fence", (json_int_t)job->claim.fence,
                                                            "noticed_by", "start"));
        srv_jobs_requeue(jobs, job);
        srv_jobs_end_run(jobs, job);
        srv_feed_unhold(ctx->feed, job);
        srv_jobs_release(jobs, job);
        return;
    }
    srv_job_event(ctx, "job.started", job, json_pack("{s:i,s:f,s:s}", "attempt", job->attempts, "queued_s", waited,
                                                     "daemon_id", ctx->daemon_id));
    if (srv_memory_fail_too_large(ctx, job)) { /* alone more than --max-memory: memory_budget.h */
        if (shared) {
            commit_shared(ctx, job, 0);
            srv_feed_unhold(ctx->feed, job);
        }
        srv_jobs_end_run(jobs, job);
        srv_jobs_release(jobs, job);
        return;
    }

    cm_mesh *mesh = NULL;
    cm_gltf *doc = NULL;
    cm_atlas *atlas = NULL;
    int64_t requeue_after = 0; /* nonzero: back into the queue at this time (monotonic us) */
    cm_error err;
    cm_error_clear(&err);
    write_choice wc = {0};
    cm_status s = run_pipeline(ctx, job, &mesh, &doc, &atlas, &wc, &err);
    const cm_result *res = atlas ? cm_atlas_single(atlas) : NULL; /* owned by atlas */
    json_t *stats = NULL;
    if (!s) {
        /* a store that is unavailable keeps the results here until it is back */
        int tries = 0;
        do {
            json_decref(stats);
            stats = NULL;
            s = res ? write_outputs(ctx, job, mesh, doc, res, &wc, &stats, &err)
                    : write_atlas_outputs(ctx, job, mesh, doc, atlas, &wc, &stats, &err);
        } while (s && srv_store_unavailable(&err) && wait_store(ctx, job, &tries, &err) == 0);
    }
    double run_s = (double)(srv_mono_us() - t0) / 1e6;
    srv_cancel why = srv_jobs_cancel_reason(jobs, job);
    if (s && srv_store_unavailable(&err) && atomic_load(&ctx->draining)) {
        /* a drain ended the wait for the store: the job goes back as queued */
        s = CM_ERR_CANCELED;
        why = SRV_CANCEL_SHUTDOWN;
    }
    if (s && srv_store_fenced(&err)) { /* a write refused: the lease was lost */
        s = CM_ERR_CANCELED;
        why = SRV_CANCEL_LEASE_LOST;
    }

    if (s == CM_OK) {
        /* a multi-chart atlas has no one-chart statistics: its stage
         * times are its charts' together, so the metrics leave them out */
        const cm_stats *st = res ? cm_result_stats(res) : NULL;
        const cm_atlas_stats *as = cm_atlas_statistics(atlas);
        srv_jobs_finish(jobs, job, SRV_SUCCEEDED, stats, NULL, srv_now_us());
        stats = NULL;
        if (shared) commit_shared(ctx, job, 0);
        else persist_until_stored(ctx, job);
        srv_metrics_job_finished(ctx->metrics, "succeeded", run_s, waited, st);
        if (st)
            srv_job_event(ctx, "job.succeeded", job,
                          json_pack("{s:f,s:I,s:I,s:f}", "run_s", run_s, "triangles", (json_int_t)st->triangles,
                                    "flipped_faces", (json_int_t)st->flipped_faces, "qc_max", st->qc_max));
        else
            srv_job_event(ctx, "job.succeeded", job,
                          json_pack("{s:f,s:I,s:i,s:I,s:I}", "run_s", run_s, "triangles",
                                    (json_int_t)as->triangles, "charts", as->charts, "flipped_faces",
                                    (json_int_t)as->flipped_faces, "overlapping_pairs",
                                    (json_int_t)as->overlapping_pairs));
    } else if (s == CM_ERR_CANCELED && why == SRV_CANCEL_LEASE_LOST) {
        /* another daemon has the job: nothing of this run is written */
        srv_jobs_requeue(jobs, job);
        srv_job_event(ctx, "job.lease_lost", job, json_pack("{s:f,s:I,s:s}", "run_s", run_s, "fence",
                                                            (json_int_t)job->claim.fence, "noticed_by", "run"));
    } else if (s == CM_ERR_CANCELED && why == SRV_CANCEL_SHUTDOWN) {
        srv_jobs_requeue(jobs, job);
        if (shared) commit_shared(ctx, job, 1); /* back at once: any daemon takes it */
        else srv_job_persist(ctx, job, &perr);
        srv_metrics_job_requeued(ctx->metrics);
        srv_job_event(ctx, "job.requeued", job, json_pack("{s:f,s:s}", "run_s", run_s, "reason", "shutdown"));
    } else if (s == CM_ERR_CANCELED && why == SRV_CANCEL_DELETE) {
        /* the DELETE handler counted and logged the cancellation */
        if (shared) {
            cm_error qerr;
            if (ctx->shared->ops->drop(ctx->shared->impl, &job->claim, &qerr) != CM_OK)
                srv_log_emit(ctx->log, "error", "queue.error", json_pack("{s:s,s:s}", "job_id", job->id, "message", qerr.message));
        }
        srv_job_event(ctx, "job.run_stopped", job, json_pack("{s:f}", "run_s", run_s));
    } else if (s == CM_ERR_NO_SPACE && job->attempts < ctx->cfg.max_attempts) {
        remove_outputs(ctx, job);
        double delay = retry_delay(job->attempts);
        char msg[sizeof err.message];
        snprintf(msg, sizeof msg, "%s", err.message);
        cm_fail(&err, CM_ERR_NO_SPACE, 0, -1,
                "the results could not be stored, the data directory is full (run %d of at most %d, "
                "--max-attempts); the job runs again in %g s: %.300s", job->attempts, ctx->cfg.max_attempts,
                delay, msg);
        srv_jobs_requeue_retry(jobs, job, job_problem(job, &err), srv_now_us() + (int64_t)(delay * 1e6));
        srv_job_persist(ctx, job, &perr);
        srv_job_event(ctx, "job.requeued", job,
                      json_pack("{s:f,s:s,s:i,s:f,s:s}", "run_s", run_s, "reason", "no_space", "attempt",
                                job->attempts, "retry_in_s", delay, "message", msg));
        requeue_after = srv_mono_us() + (int64_t)(delay * 1e6);
    } else {
        if (s == CM_ERR_NO_SPACE) {
            remove_outputs(ctx, job);
            char msg[sizeof err.message];
            snprintf(msg, sizeof msg, "%s", err.message);
            cm_fail(&err, CM_ERR_NO_SPACE, 0, -1,
                    "the results could not be stored, the data directory is full, in %d runs (--max-attempts "
                    "%d); the job is not tried again: %.300s", job->attempts, ctx->cfg.max_attempts, msg);
        }
        if (s == CM_ERR_CANCELED && why == SRV_CANCEL_TIMEOUT) {
            int stage = job->stage;
            cm_fail(&err, CM_ERR_CANCELED, 0, -1,
                    "the job ran longer than the server's time limit of %g s (--job-timeout) and was "
                    "stopped in stage %s", ctx->cfg.job_timeout,
                    stage >= 0 ? cm_stage_name((cm_stage)stage) : "topology");
        }
        json_t *problem = job_problem(job, &err);
        srv_jobs_finish(jobs, job, SRV_FAILED, NULL, problem, srv_now_us());
        if (shared) commit_shared(ctx, job, 0);
        else persist_until_stored(ctx, job);
        srv_metrics_job_finished(ctx->metrics, "failed", run_s, waited, NULL);
        srv_job_event(ctx, "job.failed", job,
                      json_pack("{s:f,s:s,s:s}", "run_s", run_s, "code", cm_status_name(err.status),
                                "message", err.message));
    }
    json_decref(stats);
    cm_atlas_free(atlas); /* with its one-chart result */
    cm_gltf_free(doc);
    cm_mesh_free(mesh);
    malloc_trim(0); /* the free pages inside the heaps back to the system (see above) */
    /* a retry waits out its delay first (a drain or DELETE cuts it short:
     * on disk the job is queued, so it runs at the next start) */
    int again = requeue_after && wait_retry(ctx, job, requeue_after) == 0;
    if (shared) srv_feed_unhold(ctx->feed, job); /* the run's end, whichever it was: no more renewals */
    int deleted = srv_jobs_end_run(jobs, job);
    if (again && !deleted) {
        /* the reference passes to the queue; a DELETE from now on finds the
         * job there, or its next worker finds it deleted */
        srv_queue_push_recovered(ctx->queue, job);
        return;
    }
    if (deleted) { /* deleted while it ran: its files go too */
        cm_error derr;
        if (srv_store_delete_job(ctx->store, job->id, &derr) != CM_OK)
            srv_log_emit(ctx->log, "error", "store.error",
                         json_pack("{s:s,s:s}", "job_id", job->id, "message", derr.message));
    }
    srv_jobs_release(jobs, job);
}
