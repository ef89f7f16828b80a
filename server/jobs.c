/* jobs.c - the job model, its state machine and the in-memory index (see
 * jobs.h).
 *
 * The index is a hash table on the id (chained, doubled when it gets
 * full), a second one on (owner, idempotency key), and a doubly linked list
 * sorted newest first for GET /v1/jobs. One mutex guards all of it and
 * every mutable field of every job: requests touch a job for microseconds,
 * and the pipeline reports progress between iterations (milliseconds
 * apart), so one lock is far from contended and rules out lock-order bugs.
 */
#include "jobs.h"
#include "sha256.h"
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

struct srv_jobs {
    pthread_mutex_t mu;
    pthread_cond_t changed;  /* broadcast on every state change */
    int64_t ttl_us;
    srv_job **byid, **bykey;
    size_t nbuckets, count;
    srv_job *newest, *oldest;
    int64_t by_state[SRV_STATE_COUNT];
    int woken;               /* srv_jobs_wake_all was called */
};

static const char *STATE_NAMES[SRV_STATE_COUNT] = {"queued", "running", "succeeded", "failed", "canceled"};

const char *srv_state_name(srv_state s)
{
    return (s >= 0 && s < SRV_STATE_COUNT) ? STATE_NAMES[s] : "unknown";
}

int srv_state_final(srv_state s) { return s == SRV_SUCCEEDED || s == SRV_FAILED || s == SRV_CANCELED; }

static size_t id_hash(const char *id) { return (size_t)srv_fnv1a64(id, strlen(id)); }

static size_t key_hash(const char *owner, const char *key)
{
    uint64_t h = srv_fnv1a64(owner, strlen(owner)) * 31;
    return (size_t)(h ^ srv_fnv1a64(key, strlen(key)));
}

srv_jobs *srv_jobs_create(int64_t ttl_us)
{
    srv_jobs *x = calloc(1, sizeof *x);
    if (!x) return NULL;
    x->nbuckets = 256;
    x->byid = calloc(x->nbuckets, sizeof *x->byid);
    x->bykey = calloc(x->nbuckets, sizeof *x->bykey);
    if (!x->byid || !x->bykey) {
        free(x->byid);
        free(x->bykey);
        free(x);
        return NULL;
    }
    x->ttl_us = ttl_us;
    pthread_mutex_init(&x->mu, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC); /* deadlines are monotonic */
    pthread_cond_init(&x->changed, &ca);
    pthread_condattr_destroy(&ca);
    return x;
}

static void job_free(srv_job *j)
{
    free(j->spec_text);
    free(j->idem_key);
    json_decref(j->error);
    json_decref(j->stats);
    json_decref(j->retry);
    free(j);
}

void srv_jobs_free(srv_jobs *x)
{
    if (!x) return;
    srv_job *j = x->newest;
    while (j) {
        srv_job *n = j->older;
        if (--j->refs == 0) job_free(j);
        j = n;
    }
    pthread_cond_destroy(&x->changed);
    pthread_mutex_destroy(&x->mu);
    free(x->byid);
    free(x->bykey);
    free(x);
}

static void copy_str(char *dst, size_t n, const char *src)
{
    snprintf(dst, n, "%s", src ? src : "");
}

srv_job *srv_job_new(const char *id, const char *owner, const char *format, const char *output,
                     const char *spec_text, const char *idem_key, const char *payload_hash,
                     int64_t mesh_bytes, int64_t triangles, int64_t created_us)
{
    srv_job *j = calloc(1, sizeof *j);
    if (!j) return NULL;
    copy_str(j->id, sizeof j->id, id);
    copy_str(j->owner, sizeof j->owner, owner);
    copy_str(j->format, sizeof j->format, format);
    copy_str(j->output, sizeof j->output, output);
    copy_str(j->payload_hash, sizeof j->payload_hash, payload_hash);
    j->spec_text = strdup(spec_text ? spec_text : "{}");
    j->idem_key = idem_key ? strdup(idem_key) : NULL;
    if (!j->spec_text || (idem_key && !j->idem_key)) {
        job_free(j);
        return NULL;
    }
    j->mesh_bytes = mesh_bytes;
    j->triangles = triangles;
    j->created_us = created_us;
    j->state = SRV_QUEUED;
    j->stage = -1;
    j->refs = 1;
    return j;
}

void srv_jobs_retain(srv_jobs *x, srv_job *j)
{
    pthread_mutex_lock(&x->mu);
    j->refs++;
    pthread_mutex_unlock(&x->mu);
}

void srv_jobs_release(srv_jobs *x, srv_job *j)
{
    if (!j) return;
    pthread_mutex_lock(&x->mu);
    int last = --j->refs == 0;
    pthread_mutex_unlock(&x->mu);
    if (last) job_free(j);
}

/* Double both tables when the load passes 1 (under the mutex). On
 * allocation failure the tables just stay longer-chained. */
static void maybe_grow(srv_jobs *x)
{
    if (x->count < x->nbuckets) return;
    size_t nb = x->nbuckets * 2;
    srv_job **byid = calloc(nb, sizeof *byid), **bykey = calloc(nb, sizeof *bykey);
    if (!byid || !bykey) {
        free(byid);
        free(bykey);
        return;
    }
    for (srv_job *j = x->newest; j; j = j->older) {
        size_t b = id_hash(j->id) % nb;
        j->hnext = byid[b];
        byid[b] = j;
        if (j->idem_key) {
            size_t k = key_hash(j->owner, j->idem_key) % nb;
            j->knext = bykey[k];
            bykey[k] = j;
        }
    }
    free(x->byid);
    free(x->bykey);
    x->byid = byid;
    x->bykey = bykey;
    x->nbuckets = nb;
}

/* Newer first: by creation time, then by id. */
static int newer_than(const srv_job *a, const srv_job *b)
{
    if (a->created_us != b->created_us) return a->created_us > b->created_us;
    return strcmp(a->id, b->id) > 0;
}

/* Add to the list and tables (under the mutex). */
static void insert_locked(srv_jobs *x, srv_job *j, int pending)
{
    j->refs++;
    j->pending = pending;
    j->deleted = 0;
    /* sorted insert from the newest end: new jobs land at the head at once */
    srv_job *after = NULL, *p = x->newest;
    while (p && newer_than(p, j)) {
        after = p;
        p = p->older;
    }
    j->newer = after;
    j->older = p;
    if (after) after->older = j; else x->newest = j;
    if (p) p->newer = j; else x->oldest = j;
    x->count++;
    size_t b = id_hash(j->id) % x->nbuckets;
    j->hnext = x->byid[b];
    x->byid[b] = j;
    if (j->idem_key) {
        size_t k = key_hash(j->owner, j->idem_key) % x->nbuckets;
        j->knext = x->bykey[k];
        x->bykey[k] = j;
    }
    if (!pending) x->by_state[j->state]++;
    maybe_grow(x);
}

void srv_jobs_insert(srv_jobs *x, srv_job *j, int pending)
{
    pthread_mutex_lock(&x->mu);
    insert_locked(x, j, pending);
    pthread_mutex_unlock(&x->mu);
}

void srv_jobs_publish(srv_jobs *x, srv_job *j)
{
    pthread_mutex_lock(&x->mu);
    if (j->pending && !j->deleted) {
        j->pending = 0;
        x->by_state[j->state]++;
    }
    pthread_cond_broadcast(&x->changed);
    pthread_mutex_unlock(&x->mu);
}

static int expired(const srv_jobs *x, const srv_job *j, int64_t now_us)
{
    return x->ttl_us > 0 && srv_state_final(j->state) && j->finished_us > 0 &&
           j->finished_us + x->ttl_us <= now_us;
}

srv_job *srv_jobs_find(srv_jobs *x, const char *id, const char *owner)
{
    int64_t now = srv_now_us();
    pthread_mutex_lock(&x->mu);
    srv_job *j = x->byid[id_hash(id) % x->nbuckets];
    while (j && strcmp(j->id, id) != 0) j = j->hnext;
    if (j && (j->pending || strcmp(j->owner, owner) != 0 || expired(x, j, now))) j = NULL;
    if (j) j->refs++;
    pthread_mutex_unlock(&x->mu);
    return j;
}

srv_job *srv_jobs_find_any(srv_jobs *x, const char *id)
{
    pthread_mutex_lock(&x->mu);
    srv_job *j = x->byid[id_hash(id) % x->nbuckets];
    while (j && strcmp(j->id, id) != 0) j = j->hnext;
    if (j) j->refs++;
    pthread_mutex_unlock(&x->mu);
    return j;
}

static void reset_run_locked(srv_job *j)
{
    j->started_us = 0;
    j->finished_us = 0;
    j->stage = -1;
    j->progress = 0;
    j->cancel = SRV_CANCEL_NONE;
}

void srv_jobs_queued_again(srv_jobs *x, srv_job *j)
{
    pthread_mutex_lock(&x->mu);
    reset_run_locked(j);
    j->state = SRV_QUEUED; /* not in the index: no counts to keep */
    pthread_mutex_unlock(&x->mu);
}

srv_key_match srv_jobs_claim_key(srv_jobs *x, srv_job *cand, srv_job **existing)
{
    *existing = NULL;
    int64_t now = srv_now_us();
    pthread_mutex_lock(&x->mu);
    for (;;) {
        srv_job *j = x->bykey[key_hash(cand->owner, cand->idem_key) % x->nbuckets];
        while (j && !(j->idem_key && !strcmp(j->idem_key, cand->idem_key) &&
                      !strcmp(j->owner, cand->owner) && !expired(x, j, now)))
            j = j->knext; /* an expired job's key is free again */
        if (!j) {
            insert_locked(x, cand, 1);
            pthread_mutex_unlock(&x->mu);
            return SRV_KEY_NONE;
        }
        if (strcmp(j->payload_hash, cand->payload_hash) != 0) {
            pthread_mutex_unlock(&x->mu);
            return SRV_KEY_CONFLICT;
        }
        if (!j->pending) {
            j->refs++;
            *existing = j;
            pthread_mutex_unlock(&x->mu);
            return SRV_KEY_SAME;
        }
        if (x->woken) { /* shutting down: do not wait for the other request */
            pthread_mutex_unlock(&x->mu);
            return SRV_KEY_CONFLICT;
        }
        /* the same request is being stored by another connection: wait for it
         * to be published (or to fail, which removes it), then look again */
        pthread_cond_wait(&x->changed, &x->mu);
    }
}

/* Unlink from the list and both tables (under the mutex). */
static void unlink_job(srv_jobs *x, srv_job *j)
{
    if (j->newer) j->newer->older = j->older; else x->newest = j->older;
    if (j->older) j->older->newer = j->newer; else x->oldest = j->newer;
    j->newer = j->older = NULL;
    srv_job **pp = &x->byid[id_hash(j->id) % x->nbuckets];
    while (*pp && *pp != j) pp = &(*pp)->hnext;
    if (*pp) *pp = j->hnext;
    if (j->idem_key) {
        pp = &x->bykey[key_hash(j->owner, j->idem_key) % x->nbuckets];
        while (*pp && *pp != j) pp = &(*pp)->knext;
        if (*pp) *pp = j->knext;
    }
    j->hnext = j->knext = NULL;
    x->count--;
    if (!j->pending) x->by_state[j->state]--;
}

srv_state srv_jobs_remove(srv_jobs *x, srv_job *j, srv_cancel why)
{
    pthread_mutex_lock(&x->mu);
    srv_state was = j->state;
    int drop = 0;
    if (!j->deleted) {
        unlink_job(x, j);
        j->deleted = 1;
        drop = 1;
        if (!srv_state_final(j->state)) {
            j->state = SRV_CANCELED;
            j->finished_us = srv_now_us();
            j->cancel = why;
        }
    }
    pthread_cond_broadcast(&x->changed);
    int last = drop && --j->refs == 0; /* the index's reference */
    pthread_mutex_unlock(&x->mu);
    if (last) job_free(j);
    return was;
}

/* Wait on the condition until deadline (monotonic us). */
static int timed_wait(srv_jobs *x, int64_t deadline_mono)
{
    struct timespec ts = {(time_t)(deadline_mono / 1000000), (long)(deadline_mono % 1000000) * 1000};
    return pthread_cond_timedwait(&x->changed, &x->mu, &ts);
}

int srv_jobs_wait_final(srv_jobs *x, srv_job *j, int64_t deadline_mono)
{
    pthread_mutex_lock(&x->mu);
    while (!srv_state_final(j->state) && !x->woken && srv_mono_us() < deadline_mono)
        if (timed_wait(x, deadline_mono) == ETIMEDOUT) break;
    int fin = srv_state_final(j->state);
    pthread_mutex_unlock(&x->mu);
    return fin;
}

int srv_jobs_wait_idle(srv_jobs *x, srv_job *j, int64_t deadline_mono)
{
    pthread_mutex_lock(&x->mu);
    while (j->busy && srv_mono_us() < deadline_mono)
        if (timed_wait(x, deadline_mono) == ETIMEDOUT) break;
    int idle = !j->busy;
    pthread_mutex_unlock(&x->mu);
    return idle;
}

void srv_jobs_wake_all(srv_jobs *x)
{
    pthread_mutex_lock(&x->mu);
    x->woken = 1;
    pthread_cond_broadcast(&x->changed);
    pthread_mutex_unlock(&x->mu);
}

/* Change state keeping the per-state counts (under the mutex). */
static void set_state(srv_jobs *x, srv_job *j, srv_state s)
{
    if (!j->deleted && !j->pending) {
        x->by_state[j->state]--;
        x->by_state[s]++;
    }
    j->state = s;
    pthread_cond_broadcast(&x->changed);
}

int srv_jobs_start_run(srv_jobs *x, srv_job *j, int64_t now_us, int64_t deadline_mono)
{
    pthread_mutex_lock(&x->mu);
    if (j->deleted) {
        pthread_mutex_unlock(&x->mu);
        return -1;
    }
    j->busy = 1;
    j->attempts++;
    j->started_us = now_us;
    j->finished_us = 0;
    j->stage = CM_STAGE_TOPOLOGY;
    j->progress = 0;
    j->deadline_mono = deadline_mono;
    j->cancel = SRV_CANCEL_NONE;
    json_decref(j->retry); /* the reason of a retry lasts until it runs */
    j->retry = NULL;
    j->retry_at_us = 0;
    set_state(x, j, SRV_RUNNING);
    pthread_mutex_unlock(&x->mu);
    return 0;
}

/* Overall progress from a stage and its own fraction: the stages' typical
 * shares of the run time (stage 2, Newton, dominates on large meshes). */
static double overall(int stage, double f)
{
    static const double START[CM_STAGE_COUNT + 1] = {0.0, 0.02, 0.05, 0.35, 0.90, 0.95, 0.98, 1.0};
    if (stage < 0 || stage >= CM_STAGE_COUNT) return 0;
    if (!(f >= 0)) f = 0;
    if (f > 1) f = 1;
    return START[stage] + f * (START[stage + 1] - START[stage]);
}

srv_cancel srv_jobs_progress(srv_jobs *x, srv_job *j, int stage, double fraction, int64_t now_mono)
{
    pthread_mutex_lock(&x->mu);
    double p = overall(stage, fraction);
    if (stage >= j->stage) {
        j->stage = stage;
        /* three decimals: enough to show motion, few enough changes of the ETag */
        double r = (double)(int64_t)(p * 1000.0 + 0.5) / 1000.0;
        if (r > j->progress) j->progress = r;
    }
    if (j->cancel == SRV_CANCEL_NONE && j->deadline_mono > 0 && now_mono >= j->deadline_mono)
        j->cancel = SRV_CANCEL_TIMEOUT;
    srv_cancel c = j->cancel;
    pthread_mutex_unlock(&x->mu);
    return c;
}

void srv_jobs_finish(srv_jobs *x, srv_job *j, srv_state state, json_t *stats, json_t *error,
                     int64_t now_us)
{
    pthread_mutex_lock(&x->mu);
    json_decref(j->stats);
    json_decref(j->error);
    j->stats = stats;
    j->error = error;
    j->finished_us = now_us;
    if (state == SRV_SUCCEEDED) {
        j->progress = 1;
        j->stage = CM_STAGE_STATISTICS;
    }
    if (!j->deleted) set_state(x, j, state);
    pthread_mutex_unlock(&x->mu);
}

void srv_jobs_requeue(srv_jobs *x, srv_job *j)
{
    pthread_mutex_lock(&x->mu);
    j->started_us = 0;
    j->finished_us = 0;
    j->stage = -1;
    j->progress = 0;
    if (j->attempts > 0) j->attempts--;
    j->cancel = SRV_CANCEL_NONE;
    if (!j->deleted) set_state(x, j, SRV_QUEUED);
    pthread_mutex_unlock(&x->mu);
}

void srv_jobs_requeue_retry(srv_jobs *x, srv_job *j, json_t *reason, int64_t retry_at_us)
{
    pthread_mutex_lock(&x->mu);
    j->started_us = 0;
    j->finished_us = 0;
    j->stage = -1;
    j->progress = 0;
    json_decref(j->retry);
    j->retry = reason;
    j->retry_at_us = retry_at_us;
    if (!j->deleted) set_state(x, j, SRV_QUEUED);
    pthread_mutex_unlock(&x->mu);
}

int srv_jobs_wait_interrupted(srv_jobs *x, srv_job *j, int64_t deadline_mono)
{
    pthread_mutex_lock(&x->mu);
    int stop;
    while (!(stop = j->deleted || j->cancel != SRV_CANCEL_NONE || x->woken) && srv_mono_us() < deadline_mono)
        if (timed_wait(x, deadline_mono) == ETIMEDOUT) break;
    stop = j->deleted || j->cancel != SRV_CANCEL_NONE || x->woken;
    pthread_mutex_unlock(&x->mu);
    return stop;
}

int64_t srv_jobs_retry_at(srv_jobs *x, srv_job *j)
{
    pthread_mutex_lock(&x->mu);
    int64_t t = j->retry && j->state == SRV_QUEUED ? j->retry_at_us : 0;
    pthread_mutex_unlock(&x->mu);
    return t;
}

int srv_jobs_end_run(srv_jobs *x, srv_job *j)
{
    pthread_mutex_lock(&x->mu);
    j->busy = 0;
    j->deadline_mono = 0;
    int d = j->deleted;
    pthread_cond_broadcast(&x->changed);
    pthread_mutex_unlock(&x->mu);
    return d;
}

int srv_jobs_is_busy(srv_jobs *x, srv_job *j)
{
    pthread_mutex_lock(&x->mu);
    int b = j->busy;
    pthread_mutex_unlock(&x->mu);
    return b;
}

int srv_jobs_is_deleted(srv_jobs *x, srv_job *j)
{
    pthread_mutex_lock(&x->mu);
    int d = j->deleted;
    pthread_mutex_unlock(&x->mu);
    return d;
}

srv_cancel srv_jobs_cancel_reason(srv_jobs *x, srv_job *j)
{
    pthread_mutex_lock(&x->mu);
    srv_cancel c = j->cancel;
    pthread_mutex_unlock(&x->mu);
    return c;
}

void srv_jobs_cancel_job(srv_jobs *x, srv_job *j, srv_cancel why)
{
    pthread_mutex_lock(&x->mu);
    if (j->cancel == SRV_CANCEL_NONE) j->cancel = why;
    pthread_cond_broadcast(&x->changed);
    pthread_mutex_unlock(&x->mu);
}

void srv_jobs_refresh(srv_jobs *x, srv_job *j, const srv_job *from)
{
    pthread_mutex_lock(&x->mu);
    if (!j->busy && !j->deleted) {
        j->stage = from->stage;
        j->progress = from->progress;
        j->started_us = from->started_us;
        j->finished_us = from->finished_us;
        j->attempts = from->attempts;
        json_decref(j->error);
        j->error = from->error ? json_incref(from->error) : NULL;
        json_decref(j->stats);
        j->stats = from->stats ? json_incref(from->stats) : NULL;
        if (j->state != from->state) set_state(x, j, from->state);
    }
    pthread_mutex_unlock(&x->mu);
}

int srv_jobs_not_final_elsewhere(srv_jobs *x, srv_job *j)
{
    pthread_mutex_lock(&x->mu);
    int r = !srv_state_final(j->state) && !j->busy;
    pthread_mutex_unlock(&x->mu);
    return r;
}

static int cmp_id(const void *a, const void *b) { return strcmp(*(const char *const *)a, *(const char *const *)b); }

void srv_jobs_keep_only(srv_jobs *x, const char *const *ids, size_t n)
{
    const char **sorted = malloc((n ? n : 1) * sizeof *sorted);
    if (!sorted) return; /* keep everything: a later listing tries again */
    memcpy(sorted, ids, n * sizeof *sorted);
    qsort(sorted, n, sizeof *sorted, cmp_id);
    for (;;) {
        srv_job *victim = NULL;
        pthread_mutex_lock(&x->mu);
        for (srv_job *j = x->newest; j && !victim; j = j->older) {
            const char *id = j->id;
            if (!j->pending && !j->busy && !bsearch(&id, sorted, n, sizeof *sorted, cmp_id)) {
                victim = j;
                j->refs++;
            }
        }
        pthread_mutex_unlock(&x->mu);
        if (!victim) break;
        srv_jobs_remove(x, victim, SRV_CANCEL_DELETE);
        srv_jobs_release(x, victim);
    }
    free(sorted);
}

void srv_jobs_adopt(srv_jobs *x, srv_job *j, const srv_job *from)
{
    pthread_mutex_lock(&x->mu);
    reset_run_locked(j);
    j->attempts = from->attempts;
    if (!j->deleted && j->state != SRV_QUEUED) set_state(x, j, SRV_QUEUED);
    pthread_mutex_unlock(&x->mu);
}

int srv_jobs_cancel_running(srv_jobs *x, srv_cancel why)
{
    int n = 0;
    pthread_mutex_lock(&x->mu);
    for (srv_job *j = x->newest; j; j = j->older)
        if (j->busy && j->cancel == SRV_CANCEL_NONE) {
            j->cancel = why;
            n++;
        }
    pthread_mutex_unlock(&x->mu);
    return n;
}

size_t srv_jobs_take_expired(srv_jobs *x, int64_t now_us, srv_job **out, size_t max)
{
    size_t n = 0;
    pthread_mutex_lock(&x->mu);
    srv_job *j = x->oldest;
    while (j && n < max) {
        srv_job *next = j->newer;
        if (!j->pending && !j->busy && expired(x, j, now_us)) {
            unlink_job(x, j);
            j->deleted = 1;
            out[n++] = j; /* the index's reference passes to the caller */
        }
        j = next;
    }
    if (n) pthread_cond_broadcast(&x->changed);
    pthread_mutex_unlock(&x->mu);
    return n;
}

void srv_jobs_count(srv_jobs *x, int64_t by_state[SRV_STATE_COUNT])
{
    pthread_mutex_lock(&x->mu);
    memcpy(by_state, x->by_state, sizeof x->by_state);
    pthread_mutex_unlock(&x->mu);
}

static json_t *time_or_null(int64_t us)
{
    if (us <= 0) return json_null();
    char t[32];
    srv_rfc3339(us, t);
    return json_string(t);
}

/* The status document (under the mutex). */
static json_t *status_doc_locked(srv_jobs *x, const srv_job *j, int with_stats)
{
    char self[64], link[96];
    snprintf(self, sizeof self, "/v1/jobs/%s", j->id);
    json_t *d = json_object();
    json_t *links = json_object();
    if (!d || !links) {
        json_decref(d);
        json_decref(links);
        return NULL;
    }
    int fail = 0;
    fail |= json_object_set_new(d, "id", json_string(j->id));
    fail |= json_object_set_new(d, "state", json_string(srv_state_name(j->state)));
    fail |= json_object_set_new(d, "stage", j->stage >= 0 ? json_string(cm_stage_name((cm_stage)j->stage)) : json_null());
    fail |= json_object_set_new(d, "progress", json_real(j->progress));
    fail |= json_object_set_new(d, "created_at", time_or_null(j->created_us));
    fail |= json_object_set_new(d, "started_at", time_or_null(j->started_us));
    fail |= json_object_set_new(d, "finished_at", time_or_null(j->finished_us));
    if (srv_state_final(j->state) && x->ttl_us > 0 && j->finished_us > 0)
        fail |= json_object_set_new(d, "expires_at", time_or_null(j->finished_us + x->ttl_us));
    if (j->error) fail |= json_object_set(d, "error", j->error);
    if (j->retry && j->state == SRV_QUEUED)
        fail |= json_object_set_new(d, "retry", json_pack("{s:O,s:o,s:i}", "reason", j->retry,
                                                          "not_before", time_or_null(j->retry_at_us),
                                                          "attempts", j->attempts));
    if (with_stats && j->stats) fail |= json_object_set(d, "stats", j->stats);
    fail |= json_object_set_new(links, "self", json_string(self));
    if (j->state == SRV_SUCCEEDED) {
        snprintf(link, sizeof link, "%s/result", self);
        fail |= json_object_set_new(links, "result", json_string(link));
        snprintf(link, sizeof link, "%s/stats", self);
        fail |= json_object_set_new(links, "stats", json_string(link));
        snprintf(link, sizeof link, "%s/preview.svg", self);
        fail |= json_object_set_new(links, "preview", json_string(link));
    }
    fail |= json_object_set_new(d, "links", links);
    if (fail) {
        json_decref(d);
        return NULL;
    }
    return d;
}

json_t *srv_job_status_doc(srv_jobs *x, srv_job *j, int with_stats)
{
    pthread_mutex_lock(&x->mu);
    json_t *d = status_doc_locked(x, j, with_stats);
    pthread_mutex_unlock(&x->mu);
    return d;
}

/* Cursor "<created_us>.<id>": the last job of the previous page. */
static int parse_cursor(const char *c, int64_t *created, char id[SRV_ID_LEN + 1])
{
    char *end;
    errno = 0;
    long long t = strtoll(c, &end, 10);
    if (end == c || errno || *end != '.' || t < 0) return -1;
    if (!srv_valid_job_id(end + 1)) return -1;
    *created = t;
    memcpy(id, end + 1, SRV_ID_LEN + 1);
    return 0;
}

json_t *srv_jobs_page(srv_jobs *x, const char *owner, const char *cursor, int limit, int *bad_cursor)
{
    *bad_cursor = 0;
    srv_job key;
    int have_cursor = cursor && *cursor;
    if (have_cursor && parse_cursor(cursor, &key.created_us, key.id) != 0) {
        *bad_cursor = 1;
        return NULL;
    }
    json_t *page = json_object(), *arr = json_array();
    if (!page || !arr) {
        json_decref(page);
        json_decref(arr);
        return NULL;
    }
    int64_t now = srv_now_us();
    int fail = 0, n = 0;
    const srv_job *last = NULL;
    char next[64] = "";
    pthread_mutex_lock(&x->mu);
    for (srv_job *j = x->newest; j; j = j->older) {
        if (j->pending || strcmp(j->owner, owner) != 0 || expired(x, j, now)) continue;
        if (have_cursor && !newer_than(&key, j)) continue; /* at or before the cursor */
        if (n == limit) { /* one more exists: the page needs a next link */
            snprintf(next, sizeof next, "%lld.%s", (long long)last->created_us, last->id);
            break;
        }
        json_t *d = status_doc_locked(x, j, 0);
        fail |= !d || json_array_append_new(arr, d);
        last = j;
        n++;
    }
    pthread_mutex_unlock(&x->mu);
    fail |= json_object_set_new(page, "jobs", arr);
    fail |= json_object_set_new(page, "next", next[0] ? json_string(next) : json_null());
    if (fail) {
        json_decref(page);
        return NULL;
    }
    return page;
}

void srv_shared_key_fingerprint(const char *owner, const char *key, char fp[65])
{
    srv_sha256_ctx c;
    uint8_t d[32];
    static const char TAG[] = "circlemap-idempotency-v1\n";
    srv_sha256_init(&c);
    srv_sha256_update(&c, TAG, sizeof TAG - 1);
    srv_sha256_update(&c, owner, strlen(owner) + 1); /* with its NUL: an unambiguous end */
    srv_sha256_update(&c, key, strlen(key));
    srv_sha256_final(&c, d);
    srv_sha256_hex(d, fp);
}

char *srv_job_record_text(srv_jobs *x, srv_job *j)
{
    json_error_t je;
    json_t *spec = json_loads(j->spec_text, 0, &je);
    pthread_mutex_lock(&x->mu);
    json_t *r = json_pack("{s:i,s:s,s:s,s:s,s:s,s:o,s:o,s:s,s:I,s:I,s:I,s:s,s:i,s:f,s:I,s:I,s:i}",
        "version", 1, "id", j->id, "owner", j->owner, "format", j->format, "output", j->output,
        "spec", spec ? spec : json_object(),
        "idempotency_key", j->idem_key ? json_string(j->idem_key) : json_null(),
        "payload_sha256", j->payload_hash, "mesh_bytes", (json_int_t)j->mesh_bytes,
        "triangles", (json_int_t)j->triangles, "created_us", (json_int_t)j->created_us,
        "state", srv_state_name(j->state), "stage", j->stage, "progress", j->progress,
        "started_us", (json_int_t)j->started_us, "finished_us", (json_int_t)j->finished_us,
        "attempts", j->attempts);
    if (r && j->idem_key) { /* the key's name in a shared store (store_redis.h's expire_final) */
        char fp[65];
        srv_shared_key_fingerprint(j->owner, j->idem_key, fp);
        json_object_set_new(r, "idempotency_fp", json_string(fp));
    }
    if (r && j->error) json_object_set(r, "error", j->error);
    if (r && j->stats) json_object_set(r, "stats", j->stats);
    pthread_mutex_unlock(&x->mu);
    if (!r) return NULL;
    char *text = json_dumps(r, JSON_INDENT(1) | JSON_PRESERVE_ORDER);
    json_decref(r);
    return text;
}

srv_job *srv_job_from_record(const char *text, size_t len, char *msg, size_t msg_len)
{
    json_error_t je;
    json_t *r = json_loadb(text, len, 0, &je);
    if (!r) {
        snprintf(msg, msg_len, "record is not JSON: line %d: %s", je.line, je.text);
        return NULL;
    }
    int version = 0, stage = -1, attempts = 0;
    const char *id = NULL, *owner = NULL, *format = NULL, *output = NULL, *hash = NULL, *state = NULL;
    json_t *spec = NULL, *key = NULL;
    json_int_t bytes = 0, tris = 0, created = 0, started = 0, finished = 0;
    double progress = 0;
    if (json_unpack_ex(r, &je, 0, "{s:i,s:s,s:s,s:s,s:s,s:o,s:o,s:s,s:I,s:I,s:I,s:s,s:i,s:F,s:I,s:I,s:i}",
                       "version", &version, "id", &id, "owner", &owner, "format", &format,
                       "output", &output, "spec", &spec, "idempotency_key", &key,
                       "payload_sha256", &hash, "mesh_bytes", &bytes, "triangles", &tris,
                       "created_us", &created, "state", &state, "stage", &stage,
                       "progress", &progress, "started_us", &started, "finished_us", &finished,
                       "attempts", &attempts) != 0) {
        snprintf(msg, msg_len, "record is missing members: %s", je.text);
        json_decref(r);
        return NULL;
    }
    srv_state st = SRV_STATE_COUNT;
    for (int s = 0; s < SRV_STATE_COUNT; s++)
        if (!strcmp(state, STATE_NAMES[s])) st = (srv_state)s;
    if (version != 1 || !srv_valid_job_id(id) || st == SRV_STATE_COUNT || (key && !json_is_string(key) && !json_is_null(key))) {
        snprintf(msg, msg_len, "record version %d, id or state not understood", version);
        json_decref(r);
        return NULL;
    }
    char *spec_text = json_dumps(spec, JSON_COMPACT | JSON_SORT_KEYS);
    srv_job *j = spec_text ? srv_job_new(id, owner, format, output, spec_text,
                                         json_is_string(key) ? json_string_value(key) : NULL, hash,
                                         bytes, tris, created)
                           : NULL;
    free(spec_text);
    if (!j) {
        snprintf(msg, msg_len, "out of memory reading a record");
        json_decref(r);
        return NULL;
    }
    j->state = st;
    j->stage = stage >= -1 && stage < CM_STAGE_COUNT ? stage : -1;
    j->progress = progress;
    j->started_us = started;
    j->finished_us = finished;
    j->attempts = attempts;
    json_t *e = json_object_get(r, "error"), *s = json_object_get(r, "stats");
    if (json_is_object(e)) j->error = json_incref(e);
    if (json_is_object(s)) j->stats = json_incref(s);
    json_decref(r);
    return j;
}
