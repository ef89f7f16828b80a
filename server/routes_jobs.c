/* routes_jobs.c - the job endpoints: POST and GET /v1/jobs, GET and DELETE
 * /v1/jobs/{id}, and the job's result, statistics and preview.
 *
 * Submission (srv_jobs_create), in the order that gives each refusal as
 * cheaply as possible and never loses an accepted job:
 *   1. shutting down -> 503; the upload's media type -> 415 (both also
 *      checked from the headers alone, before the body is read:
 *      srv_jobs_precheck, together with the queue -> 429)
 *   2. split the body (multipart parts "mesh" and "spec", at most one of
 *      each, or the raw mesh with ?spec=) -> 400 for a malformed request
 *   3. the spec (api/spec.h) -> 400 with the JSON path; turning angles or
 *      curvatures that do not sum to 360 degrees / 2 pi -> 422 (valid JSON
 *      and a valid spec, but a boundary no circle pattern can have)
 *   4. Idempotency-Key: payload hash = SHA-256 of the format, canonical
 *      spec and mesh bytes; the same key and hash -> the first job again,
 *      a different hash -> 409
 *   5. a place in the queue -> 429 (Retry-After) when full
 *   6. parse the mesh and the quick topology check (upload.h) -> 422,
 *      more triangles than --max-faces -> 422
 *   7. store the upload, then the record (both durable: fsync) -> only
 *      then the job is listed, queued, and answered 202 with Location; a
 *      full disk -> 507 insufficient_storage with Retry-After (what was
 *      written is removed again), a store that cannot be reached or
 *      refuses writes for now (Redis: store.h) -> 503 store_unavailable
 *      with Retry-After, any other store error -> 500 io.
 * Reading needs no space, so the results, statistics and previews of
 * finished jobs are served on a full disk as ever.
 * Prefer: wait=N then holds the answer until the job ends (condition
 * variable, no polling) or N seconds (capped by --max-wait) pass.
 *
 * Ownership: with bearer tokens a job belongs to the token that made it;
 * any other token gets 404 for it, as if it did not exist.
 */
#include "server.h"
#include "memory_budget.h"
#include "multipart.h"
#include "problem.h"
#include "sha256.h"
#include "spec.h"
#include "gltf_files.h"
#include "queue_feed.h"
#include "shared_jobs.h"
#include "upload.h"
#include "circlemap_error.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define MAX_KEY_LEN 255
#define MAX_PARTS 72 /* mesh, spec and up to 70 files */

/* Seconds a client should wait before asking again about a job. */
static int retry_after_for(srv_ctx *ctx, srv_state st)
{
    if (st == SRV_RUNNING) return 1;
    double mean = srv_metrics_mean_run_seconds(ctx->metrics);
    int s = mean > 0 ? (int)(mean + 0.999) : 1;
    return s < 1 ? 1 : s > 30 ? 30 : s;
}

/* A queued job that waits out a retry delay: the seconds left (at least 1),
 * else the usual estimate. */
static int retry_after_job(srv_ctx *ctx, srv_job *job, srv_state st)
{
    int64_t at = st == SRV_QUEUED ? srv_jobs_retry_at(ctx->jobs, job) : 0;
    if (at <= 0) return retry_after_for(ctx, st);
    int64_t left = (at - srv_now_us() + 999999) / 1000000;
    return left < 1 ? 1 : left > 3600 ? 3600 : (int)left;
}

/* For a full queue: roughly when a place frees up. */
static int retry_after_full(srv_ctx *ctx)
{
    srv_queue_stats qs;
    srv_queue_view(ctx, &qs);
    double mean = srv_metrics_mean_run_seconds(ctx->metrics);
    if (mean <= 0) return 5;
    double s = mean / (double)(qs.workers > 0 ? qs.workers : 1);
    int r = (int)(s + 0.999);
    return r < 1 ? 1 : r > 120 ? 120 : r;
}

/* The status document as the response, with its ETag; 304 when the
 * client's If-None-Match already names it. */
static void respond_status(srv_req *q, srv_resp *r, srv_job *job, int status, int check_etag)
{
    srv_ctx *ctx = q->ctx;
    json_t *doc = srv_job_status_doc(ctx->jobs, job, 1);
    srv_memory_status(ctx, job, doc); /* waiting_for, memory_estimate_bytes */
    json_t *st = doc ? json_object_get(doc, "state") : NULL;
    const char *state = json_is_string(st) ? json_string_value(st) : "";
    int final = strcmp(state, "queued") && strcmp(state, "running");
    srv_state sv = !strcmp(state, "queued") ? SRV_QUEUED : SRV_RUNNING;
    srv_resp_json(r, status, doc);
    if (r->status != status) return; /* out of memory */
    char etag[24];
    snprintf(etag, sizeof etag, "\"%016llx\"", (unsigned long long)srv_fnv1a64(r->body, r->len));
    srv_resp_header(r, "ETag", "%s", etag);
    srv_resp_header(r, "Cache-Control", "no-cache");
    if (!final) srv_resp_header(r, "Retry-After", "%d", retry_after_job(ctx, job, sv));
    if (status == 200 || status == 202) {
        if (q->route == SRV_ROUTE_JOBS) srv_resp_header(r, "Location", "/v1/jobs/%s", job->id);
    }
    const char *inm = check_etag ? q->header(q, "If-None-Match") : NULL;
    if (inm) {
        /* a list of entity tags or "*"; weak comparison (RFC 9110 13.1.2) */
        int match = 0;
        const char *p = inm;
        while (*p && !match) {
            while (*p == ' ' || *p == ',') p++;
            if (*p == '*') match = 1;
            if (!strncmp(p, "W/", 2)) p += 2;
            if (!strncmp(p, etag, strlen(etag))) match = 1;
            while (*p && *p != ',') p++;
        }
        if (match) {
            srv_resp_clear(r);
            r->status = 304;
            r->content_type = NULL;
        }
    }
}

/* A store error as the response: 503 store_unavailable while it may pass. */
static void store_error(srv_req *q, srv_resp *r, const cm_error *err)
{
    if (srv_store_unavailable(err)) {
        srv_resp_problem(r, q, 503, "store_unavailable", "the job store cannot be read now: %s", err->message);
        srv_resp_header(r, "Retry-After", "%d", SRV_RETRY_AFTER_STORE);
    } else {
        srv_resp_problem(r, q, err->status == CM_ERR_NOMEM ? 503 : 500, err->status == CM_ERR_NOMEM ? "out_of_memory" : "io",
                         "%s", err->message);
    }
}

/* A job of this owner, or a 404 in r (with a shared queue, read from the
 * store: shared_jobs.h; a store that cannot be read is 503). */
static srv_job *find_job(srv_req *q, srv_resp *r)
{
    srv_job *job = NULL;
    if (srv_valid_job_id(q->job_id)) {
        if (q->ctx->shared) {
            cm_error err;
            job = srv_shared_find(q->ctx, q->job_id, q->owner, &err);
            if (!job && err.status != CM_OK) {
                store_error(q, r, &err);
                return NULL;
            }
        } else {
            job = srv_jobs_find(q->ctx->jobs, q->job_id, q->owner);
        }
    }
    if (!job) srv_resp_problem(r, q, 404, "not_found", "no job %s", q->job_id);
    else snprintf(q->log_job_id, sizeof q->log_job_id, "%s", job->id);
    return job;
}

/* The wait=N of a Prefer header (RFC 7240), or -1. */
static double prefer_wait(const char *prefer)
{
    for (const char *p = prefer; p && *p; p++) {
        if ((p == prefer || p[-1] == ' ' || p[-1] == ',' || p[-1] == ';') && !strncmp(p, "wait=", 5)) {
            char *end;
            double v = strtod(p + 5, &end);
            if (end != p + 5 && v >= 0) return v;
        }
    }
    return -1;
}

/* Answer a submission: 202 now, or with Prefer: wait=N the final document
 * (200) if the job ends in time. */
static void respond_created(srv_req *q, srv_resp *r, srv_job *job)
{
    srv_ctx *ctx = q->ctx;
    double wait = prefer_wait(q->header(q, "Prefer"));
    double applied = wait;
    if (wait > ctx->cfg.max_wait) applied = ctx->cfg.max_wait;
    int final = 0;
    if (applied > 0) {
        int64_t until = srv_mono_us() + (int64_t)(applied * 1e6);
        final = ctx->shared ? srv_shared_wait_final(ctx, job, until) : srv_jobs_wait_final(ctx->jobs, job, until);
    }
    respond_status(q, r, job, final ? 200 : 202, 0);
    if (wait >= 0) srv_resp_header(r, "Preference-Applied", "wait=%g", applied); /* the wait as applied: 0.5 stays 0.5 */
}

int srv_h_jobs_precheck(srv_req *q, srv_resp *r)
{
    srv_ctx *ctx = q->ctx;
    if (atomic_load(&ctx->draining)) {
        srv_resp_problem(r, q, 503, "shutting_down", "the server is shutting down and takes no new jobs");
        srv_resp_header(r, "Retry-After", "%d", 10);
        return -1;
    }
    const char *ct = q->header(q, "Content-Type");
    char boundary[80];
    if (!ct || (srv_multipart_boundary(ct, boundary, sizeof boundary) != 0 &&
                srv_format_from_media_type(ct) == SRV_FMT_UNKNOWN)) {
        if (ct && srv_strncaseeq(ct, "multipart/form-data", 19))
            srv_resp_problem(r, q, 400, "bad_request", "multipart/form-data without a valid boundary parameter");
        else
            srv_resp_problem(r, q, 415, "unsupported_media_type",
                             "Content-Type %s is none of multipart/form-data, model/gltf-binary, "
                             "model/gltf+json, model/obj", ct ? ct : "(none)");
        return -1;
    }
    srv_queue_stats qs;
    srv_queue_view(ctx, &qs); /* with a shared queue, the cluster's */
    if (qs.depth >= qs.capacity && !q->header(q, "Idempotency-Key")) {
        /* a keyed request may be a replay, which needs no place: decided later */
        srv_resp_problem(r, q, 429, "queue_full", "the job queue is full (%lld waiting); try again later",
                         (long long)qs.depth);
        srv_resp_header(r, "Retry-After", "%d", retry_after_full(ctx));
        return -1;
    }
    return 0;
}

/* The status for a spec error: 400, except for sums that cannot be met.
 * cm_spec_parse reports those as CM_ERR_BAD_OPTION too; they are told
 * apart by what they say, since the JSON was well-formed and valid. */
static int spec_error_status(const cm_error *e)
{
    if (e->status == CM_ERR_BAD_OPTION && strstr(e->message, "must sum to")) return 422;
    return cm_http_status_for_spec(e->status);
}

/* The parts of a submission. */
typedef struct upload {
    srv_format format;
    const char *mesh;
    size_t mesh_len;
    const char *spec;
    size_t spec_len;
    int external;  /* a .gltf whose buffers came as "file" parts */
} upload;

/* The "file" parts of a .gltf upload: its external buffers, embedded into
 * the stored document (gltf_files.h); u->mesh then points into q->owned. */
static int embed_files(srv_req *q, srv_resp *r, upload *u, const srv_part *parts, size_t n)
{
    srv_file_part files[MAX_PARTS];
    size_t nf = 0;
    for (size_t i = 0; i < n; i++) {
        if (strcmp(parts[i].name, "file")) continue;
        if (!parts[i].filename[0]) {
            srv_resp_problem(r, q, 400, "bad_request",
                             "a \"file\" part needs a filename: the relative URI it stands for (-F file=@scene.bin)");
            return -1;
        }
        for (size_t k = 0; k < nf; k++)
            if (!strcmp(files[k].name, parts[i].filename)) {
                srv_resp_problem(r, q, 400, "bad_request", "two \"file\" parts are named \"%s\"", parts[i].filename);
                return -1;
            }
        files[nf].name = parts[i].filename;
        files[nf].data = parts[i].data;
        files[nf].len = parts[i].len;
        nf++;
    }
    if (!nf) return 0;
    if (u->format != SRV_FMT_GLTF) {
        srv_resp_problem(r, q, 400, "bad_request",
                         "\"file\" parts hold the external buffers of a .gltf mesh; this mesh is %s",
                         u->format == SRV_FMT_GLB ? "a GLB (its buffer is inside)" : "an OBJ");
        return -1;
    }
    char *out = NULL;
    size_t out_len = 0;
    cm_error err;
    if (srv_gltf_embed_files(u->mesh, u->mesh_len, files, nf, &out, &out_len, NULL, &err) != CM_OK) {
        srv_resp_problem_doc(r, q, cm_problem_from_error(&err, err.status == CM_ERR_NOMEM ? 503 : 422));
        return -1;
    }
    q->owned = out;
    u->mesh = out;
    u->mesh_len = out_len;
    u->external = 1;
    return 0;
}

static int split_upload(srv_req *q, srv_resp *r, upload *u)
{
    const char *ct = q->header(q, "Content-Type");
    const char *qspec = q->query(q, "spec");
    char boundary[80];
    memset(u, 0, sizeof *u);
    if (ct && srv_multipart_boundary(ct, boundary, sizeof boundary) == 0) {
        srv_part parts[MAX_PARTS];
        size_t n = 0;
        char msg[256];
        if (srv_multipart_parse(boundary, q->body, q->body_len, parts, MAX_PARTS, &n, msg, sizeof msg) != 0) {
            srv_resp_problem(r, q, 400, "bad_request", "%s", msg);
            return -1;
        }
        for (size_t i = 0; i < n; i++)
            if (strcmp(parts[i].name, "mesh") && strcmp(parts[i].name, "spec") && strcmp(parts[i].name, "file")) {
                srv_resp_problem(r, q, 400, "bad_request",
                                 "unexpected multipart part \"%s\" (expected \"mesh\", \"spec\" and \"file\")",
                                 parts[i].name);
                return -1;
            }
        /* one value per name: a second "mesh" or "spec" is refused, since
         * taking either one would be a guess at what the client meant */
        static const char *const ONE_EACH[] = {"mesh", "spec"};
        for (size_t i = 0; i < 2; i++) {
            size_t k = srv_multipart_count(parts, n, ONE_EACH[i]);
            if (k > 1) {
                if (k == 2)
                    srv_resp_problem(r, q, 400, "bad_request", "the multipart body has two \"%s\" parts", ONE_EACH[i]);
                else
                    srv_resp_problem(r, q, 400, "bad_request", "the multipart body has %zu \"%s\" parts", k, ONE_EACH[i]);
                return -1;
            }
        }
        const srv_part *m = srv_multipart_find(parts, n, "mesh"), *s = srv_multipart_find(parts, n, "spec");
        if (!m) {
            srv_resp_problem(r, q, 400, "bad_request", "the multipart body has no \"mesh\" part");
            return -1;
        }
        if (s && qspec) {
            srv_resp_problem(r, q, 400, "bad_request", "the spec is given twice: as the \"spec\" part and as ?spec=");
            return -1;
        }
        u->mesh = m->data;
        u->mesh_len = m->len;
        u->format = srv_format_from_media_type(m->content_type);
        if (!u->format) u->format = srv_format_from_filename(m->filename);
        if (!u->format) u->format = srv_format_sniff(m->data, m->len);
        if (s) {
            u->spec = s->data;
            u->spec_len = s->len;
        } else if (qspec) {
            u->spec = qspec;
            u->spec_len = strlen(qspec);
        }
        if (embed_files(q, r, u, parts, n) != 0) return -1;
    } else {
        u->format = srv_format_from_media_type(ct);
        if (!u->format) {
            srv_resp_problem(r, q, 415, "unsupported_media_type", "Content-Type %s is not accepted", ct ? ct : "(none)");
            return -1;
        }
        u->mesh = q->body;
        u->mesh_len = q->body_len;
        if (qspec) {
            u->spec = qspec;
            u->spec_len = strlen(qspec);
        }
    }
    if (u->mesh_len == 0) {
        srv_resp_problem(r, q, 400, "bad_request", "the request holds no mesh");
        return -1;
    }
    return 0;
}

static void payload_hash(const upload *u, const char *canon, char hex[65])
{
    srv_sha256_ctx c;
    uint8_t d[32];
    static const char TAG[] = "circlemap-job-v1\n";
    srv_sha256_init(&c);
    srv_sha256_update(&c, TAG, sizeof TAG - 1);
    srv_sha256_update(&c, srv_format_name(u->format), strlen(srv_format_name(u->format)));
    srv_sha256_update(&c, "\n", 1);
    srv_sha256_update(&c, canon, strlen(canon) + 1); /* with its NUL: an unambiguous end */
    srv_sha256_update(&c, u->mesh, u->mesh_len);
    srv_sha256_final(&c, d);
    srv_sha256_hex(d, hex);
}

/* The cluster's side of an Idempotency-Key (a shared queue): 0 when the
 * key is this job's now; else the answer is in r (the replay of the job
 * that has the key, 409 for another payload, or a store error). */
static int shared_key(srv_req *q, srv_resp *r, srv_job *job, const char *key)
{
    srv_ctx *ctx = q->ctx;
    char fp[65], other[40];
    int taken = 0;
    cm_error err;
    srv_shared_key_fingerprint(job->owner, key, fp);
    if (ctx->shared->ops->claim_key(ctx->shared->impl, fp, job->id, other, &taken, &err) != CM_OK) {
        store_error(q, r, &err);
        return 1;
    }
    if (!taken) return 0;
    /* the job that has the key may still be being stored by another daemon */
    srv_job *existing = NULL;
    for (int i = 0; i < 100 && !existing; i++) {
        existing = srv_shared_find(ctx, other, q->owner, &err);
        if (!existing && err.status != CM_OK) {
            store_error(q, r, &err);
            return 1;
        }
        if (!existing) usleep(100000);
    }
    if (!existing) { /* its submission failed without forgetting the key */
        if (ctx->shared->ops->forget_key(ctx->shared->impl, fp, other, &err) != CM_OK) {}
        srv_resp_problem(r, q, 503, "store_unavailable",
                         "a request with Idempotency-Key \"%s\" did not complete; try again", key);
        srv_resp_header(r, "Retry-After", "1");
        return 1;
    }
    if (strcmp(existing->payload_hash, job->payload_hash) != 0) {
        srv_resp_problem(r, q, 409, "idempotency_conflict",
                         "Idempotency-Key \"%s\" was used before with a different mesh or spec", key);
    } else {
        snprintf(q->log_job_id, sizeof q->log_job_id, "%s", existing->id);
        respond_created(q, r, existing);
        srv_resp_header(r, "Idempotent-Replayed", "true");
    }
    srv_jobs_release(ctx->jobs, existing);
    return 1;
}

/* Steps 6 and 7 of the submission for a job that holds a queue place. */
static int accept_job(srv_req *q, srv_resp *r, const upload *u, const cm_spec *spec, srv_job *job)
{
    srv_ctx *ctx = q->ctx;
    cm_mesh *mesh = NULL;
    cm_gltf *doc = NULL;
    cm_error err;
    cm_status s = srv_mesh_read(u->format, u->mesh, u->mesh_len, spec, &mesh, &doc, &err);
    if (!s && (int64_t)cm_mesh_triangle_count(mesh) > ctx->cfg.max_faces) {
        srv_resp_problem(r, q, 422, "unsupported",
                         "the mesh has %zu triangles, more than this server's limit of %lld (--max-faces)",
                         cm_mesh_triangle_count(mesh), (long long)ctx->cfg.max_faces);
        cm_mesh_free(mesh);
        cm_gltf_free(doc);
        return -1;
    }
    if (mesh) job->triangles = (int64_t)cm_mesh_triangle_count(mesh);
    json_t *too_large = s ? NULL : srv_memory_too_large(job, srv_job_memory_estimate(job), ctx->cfg.max_memory);
    if (too_large) { /* 422 too_large: it could never run here (memory_budget.h) */
        srv_resp_problem_doc(r, q, too_large);
        cm_mesh_free(mesh);
        cm_gltf_free(doc);
        return -1;
    }
    if (!s) s = srv_mesh_check(mesh, spec, &err);
    cm_mesh_free(mesh);
    cm_gltf_free(doc);
    if (s) {
        srv_resp_problem_doc(r, q, cm_problem_from_error(&err, 0));
        return -1;
    }
    s = srv_store_put_blob(ctx->store, job->id, SRV_BLOB_MESH, u->mesh, u->mesh_len, &err);
    int full = 0;
    if (!s && ctx->shared) { /* the record and the place in the shared queue in one step */
        char *text = srv_job_record_text(ctx->jobs, job);
        s = text ? ctx->shared->ops->submit(ctx->shared->impl, job->id, text, strlen(text), ctx->cfg.queue_length,
                                            &full, &err)
                 : cm_fail(&err, CM_ERR_NOMEM, 0, -1, "out of memory writing the record of job %s", job->id);
        free(text);
    } else if (!s) {
        s = srv_job_persist(ctx, job, &err);
    }
    if (!s && full) { /* the cluster's queue filled up meanwhile */
        cm_error derr;
        srv_store_delete_job(ctx->store, job->id, &derr);
        srv_resp_problem(r, q, 429, "queue_full", "the job queue is full; try again later");
        srv_resp_header(r, "Retry-After", "%d", retry_after_full(ctx));
        return -1;
    }
    if (s) {
        cm_error derr;
        srv_store_delete_job(ctx->store, job->id, &derr);
        srv_log_emit(ctx->log, "error", "store.error", json_pack("{s:s,s:s}", "job_id", job->id, "message", err.message));
        if (s == CM_ERR_NO_SPACE) { /* may pass: say so, and when to try again */
            srv_resp_problem(r, q, 507, "insufficient_storage",
                             "the upload could not be stored, the server's data directory is full: %s", err.message);
            srv_resp_header(r, "Retry-After", "%d", SRV_RETRY_AFTER_NO_SPACE);
            return -1;
        }
        if (srv_store_unavailable(&err)) { /* Redis down or refusing writes: may pass */
            srv_resp_problem(r, q, 503, "store_unavailable", "the job store cannot take the job now: %s", err.message);
            srv_resp_header(r, "Retry-After", "%d", SRV_RETRY_AFTER_STORE);
            return -1;
        }
        srv_resp_problem(r, q, s == CM_ERR_NOMEM ? 503 : 500, s == CM_ERR_NOMEM ? "out_of_memory" : "io",
                         "the upload could not be stored: %s", err.message);
        return -1;
    }
    return 0;
}

void srv_h_jobs_create(srv_req *q, srv_resp *r)
{
    srv_ctx *ctx = q->ctx;
    if (srv_h_jobs_precheck(q, r) != 0) return;
    upload u;
    if (split_upload(q, r, &u) != 0) return;

    cm_spec *spec = NULL;
    cm_error err;
    if (cm_spec_parse(u.spec ? u.spec : "", u.spec_len, &spec, &err) != CM_OK) {
        srv_resp_problem_doc(r, q, cm_problem_from_error(&err, spec_error_status(&err)));
        return;
    }
    srv_format out = srv_format_from_name(spec->output);
    if (!out) out = u.external ? SRV_FMT_GLB : u.format; /* separate files in, one GLB out */
    if (u.format == SRV_FMT_OBJ && out != SRV_FMT_OBJ) {
        srv_resp_problem(r, q, 422, "unsupported", "an OBJ upload can only be returned as OBJ, not as \"%s\"",
                         spec->output);
        cm_spec_free(spec);
        return;
    }
    char *canon = cm_spec_canonical_text(spec);
    if (!canon) {
        cm_spec_free(spec);
        srv_resp_problem(r, q, 503, "out_of_memory", NULL);
        return;
    }
    const char *key = q->header(q, "Idempotency-Key");
    if (key && (strlen(key) < 1 || strlen(key) > MAX_KEY_LEN)) {
        free(canon);
        cm_spec_free(spec);
        srv_resp_problem(r, q, 400, "bad_request", "Idempotency-Key must have 1 to %d characters", MAX_KEY_LEN);
        return;
    }
    char hash[65], id[SRV_ID_LEN + 1];
    payload_hash(&u, canon, hash);
    srv_job *job = NULL;
    if (srv_new_job_id(id) == 0)
        job = srv_job_new(id, q->owner, srv_format_name(u.format), srv_format_name(out), canon, key, hash,
                          (int64_t)u.mesh_len, 0, srv_now_us());
    free(canon);
    if (!job) {
        cm_spec_free(spec);
        srv_resp_problem(r, q, 503, "out_of_memory", "no job could be made (memory or randomness)");
        return;
    }
    if (key) {
        srv_job *existing = NULL;
        srv_key_match m = srv_jobs_claim_key(ctx->jobs, job, &existing);
        if (m != SRV_KEY_NONE) {
            srv_jobs_release(ctx->jobs, job);
            cm_spec_free(spec);
            if (m == SRV_KEY_CONFLICT) {
                srv_resp_problem(r, q, 409, "idempotency_conflict",
                                 "Idempotency-Key \"%s\" was used before with a different mesh or spec", key);
                return;
            }
            snprintf(q->log_job_id, sizeof q->log_job_id, "%s", existing->id);
            respond_created(q, r, existing);
            srv_resp_header(r, "Idempotent-Replayed", "true");
            srv_jobs_release(ctx->jobs, existing);
            return;
        }
    }
    if (key && ctx->shared && shared_key(q, r, job, key) != 0) { /* answered: a replay, 409, 503 */
        srv_jobs_remove(ctx->jobs, job, SRV_CANCEL_NONE);
        srv_jobs_release(ctx->jobs, job);
        cm_spec_free(spec);
        return;
    }
    /* a shared queue decides in submit's own step (accept_job) */
    int rc = ctx->shared ? (atomic_load(&ctx->draining) ? -2 : 0) : srv_queue_reserve(ctx->queue);
    if (rc != 0) {
        if (key) srv_jobs_remove(ctx->jobs, job, SRV_CANCEL_NONE);
        srv_jobs_release(ctx->jobs, job);
        cm_spec_free(spec);
        if (rc == -2) {
            srv_resp_problem(r, q, 503, "shutting_down", "the server is shutting down and takes no new jobs");
            srv_resp_header(r, "Retry-After", "%d", 10);
        } else {
            srv_resp_problem(r, q, 429, "queue_full", "the job queue is full; try again later");
            srv_resp_header(r, "Retry-After", "%d", retry_after_full(ctx));
        }
        return;
    }
    /* with a shared queue, any daemon's feeder may take the job as soon as
     * it is submitted: it must find this copy in the index (pending) */
    if (ctx->shared && !key) srv_jobs_insert(ctx->jobs, job, 1);
    if (accept_job(q, r, &u, spec, job) != 0) {
        if (!ctx->shared) srv_queue_unreserve(ctx->queue);
        if (key && ctx->shared) srv_shared_forget_key(ctx, job);
        if (key || ctx->shared) srv_jobs_remove(ctx->jobs, job, SRV_CANCEL_NONE);
        srv_jobs_release(ctx->jobs, job);
        cm_spec_free(spec);
        return;
    }
    cm_spec_free(spec);
    if (key || ctx->shared) srv_jobs_publish(ctx->jobs, job);
    else srv_jobs_insert(ctx->jobs, job, 0);
    if (!ctx->shared) { /* a shared queue's feeders take it from there */
        srv_jobs_retain(ctx->jobs, job); /* the queue's reference */
        srv_queue_push_reserved(ctx->queue, job);
    }
    srv_metrics_job_submitted(ctx->metrics);
    snprintf(q->log_job_id, sizeof q->log_job_id, "%s", job->id);
    srv_job_event(ctx, "job.created", job,
                  json_pack("{s:s,s:I,s:I,s:s}", "format", job->format, "bytes", (json_int_t)job->mesh_bytes,
                            "triangles", (json_int_t)job->triangles, "spec", job->spec_text));
    respond_created(q, r, job);
    srv_jobs_release(ctx->jobs, job);
}

void srv_h_jobs_list(srv_req *q, srv_resp *r)
{
    const char *ls = q->query(q, "limit"), *cursor = q->query(q, "cursor");
    int limit = 20;
    if (ls) {
        char *end;
        long v = strtol(ls, &end, 10);
        if (end == ls || *end || v < 1 || v > 100) {
            srv_resp_problem(r, q, 400, "bad_request", "limit must be a whole number from 1 to 100, got \"%s\"", ls);
            return;
        }
        limit = (int)v;
    }
    int bad = 0;
    cm_error err;
    if (q->ctx->shared && srv_shared_sync(q->ctx, &err) != CM_OK) { /* the cache in line with the store */
        store_error(q, r, &err);
        return;
    }
    json_t *page = srv_jobs_page(q->ctx->jobs, q->owner, cursor, limit, &bad);
    if (bad) {
        srv_resp_problem(r, q, 400, "bad_request", "cursor \"%s\" is not one this server gave out", cursor);
        return;
    }
    srv_resp_json(r, 200, page);
    srv_resp_header(r, "Cache-Control", "no-cache");
}

void srv_h_job_get(srv_req *q, srv_resp *r)
{
    srv_job *job = find_job(q, r);
    if (!job) return;
    respond_status(q, r, job, 200, 1);
    srv_jobs_release(q->ctx->jobs, job);
}

void srv_h_job_delete(srv_req *q, srv_resp *r)
{
    srv_ctx *ctx = q->ctx;
    srv_job *job = find_job(q, r);
    if (!job) return;
    srv_state was = srv_jobs_remove(ctx->jobs, job, SRV_CANCEL_DELETE);
    if (was == SRV_QUEUED && srv_queue_remove(ctx->queue, job)) {
        if (job->claim.fence > 0) { /* claimed here, not started: its entry goes too */
            cm_error qerr;
            if (ctx->shared->ops->drop(ctx->shared->impl, &job->claim, &qerr) != CM_OK)
                srv_log_emit(ctx->log, "error", "queue.error", json_pack("{s:s,s:s}", "job_id", job->id, "message", qerr.message));
            srv_feed_unhold(ctx->feed, job);
        }
        srv_jobs_release(ctx->jobs, job);
    }
    /* waiting in a shared queue: the entry is dropped by the daemon that
     * claims it and finds no record */
    /* a running job stops at its next progress report; wait (bounded) so
     * that its files are gone when the client gets its 204 */
    int idle = srv_jobs_wait_idle(ctx->jobs, job, srv_mono_us() + 10 * 1000000);
    cm_error err;
    /* with a shared queue the job may run on another daemon: removing its
     * record and fence there stops it at its next progress write */
    if ((idle || ctx->shared) && srv_store_delete_job(ctx->store, job->id, &err) != CM_OK)
        srv_log_emit(ctx->log, "error", "store.error", json_pack("{s:s,s:s}", "job_id", job->id, "message", err.message));
    if (ctx->shared && job->idem_key) srv_shared_forget_key(ctx, job);
    if (!srv_state_final(was)) {
        double run = job->started_us ? (double)(srv_now_us() - job->started_us) / 1e6 : 0;
        srv_metrics_job_finished(ctx->metrics, "canceled", run, 0, NULL);
        srv_job_event(ctx, "job.canceled", job, json_pack("{s:s,s:s}", "state", "canceled", "was", srv_state_name(was)));
    }
    srv_job_event(ctx, "job.deleted", job, json_pack("{s:s,s:b}", "was", srv_state_name(was), "files_removed", idle));
    srv_jobs_release(ctx->jobs, job);
    r->status = 204;
}

/* A succeeded job, or the 404/409 in r. */
static srv_job *finished_job(srv_req *q, srv_resp *r)
{
    srv_job *job = find_job(q, r);
    if (!job) return NULL;
    json_t *doc = srv_job_status_doc(q->ctx->jobs, job, 0);
    const char *state = doc ? json_string_value(json_object_get(doc, "state")) : NULL;
    if (state && !strcmp(state, "succeeded")) {
        json_decref(doc);
        return job;
    }
    if (state && (!strcmp(state, "queued") || !strcmp(state, "running"))) {
        srv_resp_problem(r, q, 409, "job_not_finished", "job %s is %s", job->id, state);
        srv_resp_header(r, "Retry-After", "%d", retry_after_job(q->ctx, job, !strcmp(state, "queued") ? SRV_QUEUED : SRV_RUNNING));
    } else {
        json_t *e = doc ? json_object_get(doc, "error") : NULL;
        const char *why = e ? json_string_value(json_object_get(e, "detail")) : NULL;
        srv_resp_problem(r, q, 409, "job_failed", "job %s %s%s%s", job->id, state ? state : "did not succeed",
                         why ? ": " : "", why ? why : "");
    }
    json_decref(doc);
    srv_jobs_release(q->ctx->jobs, job);
    return NULL;
}

/* Send a stored blob of a succeeded job. */
static void send_blob(srv_req *q, srv_resp *r, srv_job *job, const char *name, const char *media)
{
    char *data = NULL;
    size_t len = 0;
    cm_error err;
    cm_status s = srv_store_get_blob(q->ctx->store, job->id, name, &data, &len, &err);
    if (s && srv_store_unavailable(&err)) {
        srv_resp_problem(r, q, 503, "store_unavailable", "the job store cannot be read now: %s", err.message);
        srv_resp_header(r, "Retry-After", "%d", SRV_RETRY_AFTER_STORE);
        return;
    }
    if (s) {
        srv_resp_problem(r, q, s == CM_ERR_NOMEM ? 503 : 500, s == CM_ERR_NOMEM ? "out_of_memory" : "io", "%s",
                         err.message);
        return;
    }
    if (!data) { /* deleted or expired between the lookup and now */
        srv_resp_problem(r, q, 404, "not_found", "job %s has no %s (any more)", job->id, name);
        return;
    }
    srv_resp_take(r, 200, media, data, len);
}

void srv_h_job_result(srv_req *q, srv_resp *r)
{
    const char *fs = q->query(q, "format");
    srv_format want = SRV_FMT_UNKNOWN;
    if (fs && !(want = srv_format_from_name(fs))) {
        srv_resp_problem(r, q, 400, "bad_request", "format must be glb, gltf or obj, got \"%s\"", fs);
        return;
    }
    srv_job *job = finished_job(q, r);
    if (!job) return;
    if (!want) want = srv_format_from_name(job->output);
    if (srv_format_from_name(job->format) == SRV_FMT_OBJ && want != SRV_FMT_OBJ) {
        srv_resp_problem(r, q, 422, "unsupported", "job %s had an OBJ upload: its result is available as obj only",
                         job->id);
    } else {
        char name[32];
        snprintf(name, sizeof name, SRV_BLOB_RESULT_PREFIX "%s", srv_format_name(want));
        send_blob(q, r, job, name, srv_format_media_type(want));
        if (r->status == 200)
            srv_resp_header(r, "Content-Disposition", "attachment; filename=\"%s.%s\"", job->id, srv_format_name(want));
    }
    srv_jobs_release(q->ctx->jobs, job);
}

void srv_h_job_stats(srv_req *q, srv_resp *r)
{
    srv_job *job = finished_job(q, r);
    if (!job) return;
    send_blob(q, r, job, SRV_BLOB_STATS, "application/json");
    srv_jobs_release(q->ctx->jobs, job);
}

void srv_h_job_preview(srv_req *q, srv_resp *r)
{
    srv_job *job = finished_job(q, r);
    if (!job) return;
    send_blob(q, r, job, SRV_BLOB_PREVIEW, "image/svg+xml");
    srv_jobs_release(q->ctx->jobs, job);
}
