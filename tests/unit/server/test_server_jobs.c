/* test_server_jobs.c - server/jobs.c, the job model: the state machine and
 * its per-state counts, records that round-trip, idempotency keys (same,
 * conflict, per owner, free again after removal), pages and cursors newest
 * first, progress that only moves forward, the time limit, expiry, and the
 * requeue of a run whose results met a full disk ("retry" in the status,
 * the attempt counted, the delay's wait cut short by a stop request). */
#include "../../../server/jobs.c"
#include "../../../server/sha256.c"
#include "../../../server/util.c"
#include "problem.h"
#include "testlib.h"
#include <string.h>

static srv_job *mk(const char *owner, const char *key, const char *hash, int64_t created)
{
    char id[SRV_ID_LEN + 1];
    srv_new_job_id(id);
    return srv_job_new(id, owner, "obj", "obj", "{\"boundary\":\"natural\"}", key, hash, 100, 10, created);
}

static int count_in_page(json_t *page) { return (int)json_array_size(json_object_get(page, "jobs")); }

int main(void)
{
    srv_jobs *x = srv_jobs_create(2 * 1000000); /* TTL 2 s */
    CHECK(x != NULL);
    if (!x) return cm_test_finish("test_server_jobs");
    int64_t t0 = srv_now_us();
    srv_job *a = mk("", NULL, "h1", t0);
    srv_job *b = mk("", NULL, "h2", t0 + 1);
    srv_job *c = mk("other", NULL, "h3", t0 + 2);
    srv_jobs_insert(x, a, 0);
    srv_jobs_insert(x, c, 0);
    srv_jobs_insert(x, b, 0); /* out of order: the list is still newest first */
    int64_t by[SRV_STATE_COUNT];
    srv_jobs_count(x, by);
    CHECK_EQ_INT(by[SRV_QUEUED], 3);

    srv_job *f = srv_jobs_find(x, a->id, "");
    CHECK(f == a);
    srv_jobs_release(x, f);
    CHECK(srv_jobs_find(x, a->id, "other") == NULL); /* another owner sees nothing */
    CHECK(srv_jobs_find(x, "0123456789abcdef0123456789abcdef", "") == NULL);

    /* state machine */
    CHECK_EQ_INT(srv_jobs_start_run(x, a, srv_now_us(), srv_mono_us() + 1000000000), 0);
    srv_jobs_count(x, by);
    CHECK_EQ_INT(by[SRV_QUEUED], 2);
    CHECK_EQ_INT(by[SRV_RUNNING], 1);
    CHECK_EQ_INT(a->attempts, 1);
    CHECK_EQ_INT(srv_jobs_progress(x, a, CM_STAGE_ENERGY, 0.5, srv_mono_us()), SRV_CANCEL_NONE);
    double p = a->progress;
    CHECK(p > 0.35 && p < 0.9);
    srv_jobs_progress(x, a, CM_STAGE_ANGLES, 0.9, srv_mono_us()); /* a late report of an earlier stage */
    CHECK_EQ_INT(a->stage, CM_STAGE_ENERGY);
    CHECK(a->progress == p);
    json_t *doc = srv_job_status_doc(x, a, 1);
    CHECK(doc && !strcmp(json_string_value(json_object_get(doc, "state")), "running"));
    CHECK(doc && !strcmp(json_string_value(json_object_get(doc, "stage")), "energy"));
    CHECK(doc && json_object_get(json_object_get(doc, "links"), "result") == NULL);
    json_decref(doc);
    /* the time limit */
    CHECK_EQ_INT(srv_jobs_progress(x, a, CM_STAGE_ENERGY, 0.6, srv_mono_us() + 2000000000LL), SRV_CANCEL_TIMEOUT);
    srv_jobs_finish(x, a, SRV_SUCCEEDED, json_pack("{s:i}", "n", 1), NULL, srv_now_us());
    CHECK_EQ_INT(srv_jobs_end_run(x, a), 0);
    srv_jobs_count(x, by);
    CHECK_EQ_INT(by[SRV_SUCCEEDED], 1);
    CHECK_EQ_INT(by[SRV_RUNNING], 0);
    doc = srv_job_status_doc(x, a, 1);
    CHECK(doc && json_real_value(json_object_get(doc, "progress")) == 1.0);
    CHECK(doc && json_object_get(doc, "expires_at") != NULL);
    CHECK(doc && json_object_get(doc, "stats") != NULL);
    CHECK(doc && json_object_get(json_object_get(doc, "links"), "preview") != NULL);
    json_decref(doc);

    /* requeue after a drain: back to queued, the attempt not counted */
    srv_jobs_start_run(x, b, srv_now_us(), 0);
    srv_jobs_requeue(x, b);
    srv_jobs_end_run(x, b);
    CHECK(b->state == SRV_QUEUED && b->attempts == 0 && b->stage == -1 && b->started_us == 0);

    /* requeue after a run whose results met a full disk: queued, the
     * attempt counted, "retry" in the status until the next run starts */
    srv_jobs_start_run(x, b, srv_now_us(), 0);
    int64_t at = srv_now_us() + 5 * 1000000;
    srv_jobs_requeue_retry(x, b, cm_problem_new(507, "insufficient_storage", "disk full"), at);
    CHECK(b->state == SRV_QUEUED && b->attempts == 1 && b->stage == -1 && b->started_us == 0);
    CHECK_EQ_INT(srv_jobs_retry_at(x, b), at);
    srv_jobs_count(x, by);
    CHECK_EQ_INT(by[SRV_RUNNING], 0);
    doc = srv_job_status_doc(x, b, 1);
    json_t *retry = doc ? json_object_get(doc, "retry") : NULL;
    CHECK(retry != NULL);
    CHECK(retry && !strcmp(json_string_value(json_object_get(json_object_get(retry, "reason"), "code")),
                           "insufficient_storage"));
    CHECK(retry && json_integer_value(json_object_get(retry, "attempts")) == 1);
    CHECK(retry && json_is_string(json_object_get(retry, "not_before")));
    CHECK(doc && json_object_get(doc, "error") == NULL && json_is_null(json_object_get(doc, "started_at")));
    json_decref(doc);
    /* the worker waits the delay out: a deadline passes (0), a DELETE or a
     * stop request cuts it short (nonzero) */
    int64_t w0 = srv_mono_us();
    CHECK_EQ_INT(srv_jobs_wait_interrupted(x, b, w0 + 20000), 0);
    CHECK(srv_mono_us() - w0 >= 20000);
    srv_jobs_cancel_running(x, SRV_CANCEL_SHUTDOWN); /* b is still held by its worker */
    CHECK_EQ_INT(srv_jobs_wait_interrupted(x, b, srv_mono_us() + 10 * 1000000), 1);
    CHECK_EQ_INT(srv_jobs_end_run(x, b), 0);
    /* the next run clears it */
    srv_jobs_start_run(x, b, srv_now_us(), 0);
    CHECK_EQ_INT(b->attempts, 2);
    CHECK_EQ_INT(srv_jobs_retry_at(x, b), 0);
    doc = srv_job_status_doc(x, b, 1);
    CHECK(doc && json_object_get(doc, "retry") == NULL);
    json_decref(doc);
    srv_jobs_requeue(x, b);
    srv_jobs_end_run(x, b);
    CHECK_EQ_INT(b->attempts, 1);
    b->attempts = 0; /* as before, for the checks below */

    /* records round-trip */
    char *rec = srv_job_record_text(x, a);
    CHECK(rec != NULL);
    char msg[256];
    srv_job *a2 = rec ? srv_job_from_record(rec, strlen(rec), msg, sizeof msg) : NULL;
    CHECK(a2 != NULL);
    if (a2) {
        CHECK(!strcmp(a2->id, a->id) && a2->state == SRV_SUCCEEDED && a2->created_us == a->created_us);
        CHECK(a2->finished_us == a->finished_us && a2->attempts == 1 && a2->stats != NULL);
        CHECK(!strcmp(a2->payload_hash, "h1") && a2->idem_key == NULL);
        srv_jobs_release(x, a2);
    }
    free(rec);
    CHECK(srv_job_from_record("{}", 2, msg, sizeof msg) == NULL);
    CHECK(srv_job_from_record("nope", 4, msg, sizeof msg) == NULL);

    /* pages: newest first, cursor, owner */
    json_t *page = srv_jobs_page(x, "", NULL, 1, &(int){0});
    CHECK(page && count_in_page(page) == 1);
    CHECK(page && !strcmp(json_string_value(json_object_get(json_array_get(json_object_get(page, "jobs"), 0), "id")), b->id));
    const char *next = page ? json_string_value(json_object_get(page, "next")) : NULL;
    CHECK(next != NULL);
    int bad = 0;
    json_t *page2 = next ? srv_jobs_page(x, "", next, 5, &bad) : NULL;
    CHECK(page2 && count_in_page(page2) == 1 && json_is_null(json_object_get(page2, "next")));
    CHECK(page2 && !strcmp(json_string_value(json_object_get(json_array_get(json_object_get(page2, "jobs"), 0), "id")), a->id));
    json_decref(page);
    json_decref(page2);
    CHECK(srv_jobs_page(x, "", "12.nothex", 5, &bad) == NULL && bad == 1);
    page = srv_jobs_page(x, "other", NULL, 5, &bad);
    CHECK(page && count_in_page(page) == 1);
    json_decref(page);

    /* idempotency keys */
    srv_job *k1 = mk("", "key", "hash-A", t0 + 10), *ex = NULL;
    CHECK_EQ_INT(srv_jobs_claim_key(x, k1, &ex), SRV_KEY_NONE);
    CHECK(srv_jobs_find(x, k1->id, "") == NULL); /* pending: not visible yet */
    srv_jobs_publish(x, k1);
    srv_job *k2 = mk("", "key", "hash-A", t0 + 11);
    CHECK_EQ_INT(srv_jobs_claim_key(x, k2, &ex), SRV_KEY_SAME);
    CHECK(ex == k1);
    srv_jobs_release(x, ex);
    srv_job *k3 = mk("", "key", "hash-B", t0 + 12);
    CHECK_EQ_INT(srv_jobs_claim_key(x, k3, &ex), SRV_KEY_CONFLICT);
    srv_job *k4 = mk("other", "key", "hash-B", t0 + 13); /* keys are per owner */
    CHECK_EQ_INT(srv_jobs_claim_key(x, k4, &ex), SRV_KEY_NONE);
    srv_jobs_publish(x, k4);
    CHECK_EQ_INT(srv_jobs_remove(x, k1, SRV_CANCEL_DELETE), SRV_QUEUED);
    CHECK(k1->state == SRV_CANCELED && k1->deleted);
    CHECK(srv_jobs_find(x, k1->id, "") == NULL);
    CHECK_EQ_INT(srv_jobs_claim_key(x, k3, &ex), SRV_KEY_NONE); /* free again */
    srv_jobs_publish(x, k3);
    srv_jobs_release(x, k1);
    srv_jobs_release(x, k2);
    srv_jobs_release(x, k3);
    srv_jobs_release(x, k4);

    /* expiry: a finished job is gone once its TTL passed */
    srv_job *out[8];
    CHECK_EQ_INT(srv_jobs_take_expired(x, srv_now_us(), out, 8), 0);
    CHECK_EQ_INT(srv_jobs_take_expired(x, srv_now_us() + 3 * 1000000, out, 8), 1);
    CHECK(out[0] == a);
    srv_jobs_release(x, out[0]);
    CHECK(srv_jobs_find(x, a->id, "") == NULL);
    srv_jobs_count(x, by);
    CHECK_EQ_INT(by[SRV_SUCCEEDED], 0);

    /* a deleted job cannot start */
    srv_jobs_remove(x, b, SRV_CANCEL_DELETE);
    CHECK_EQ_INT(srv_jobs_start_run(x, b, srv_now_us(), 0), -1);
    srv_jobs_release(x, a);
    srv_jobs_release(x, b);
    srv_jobs_release(x, c);
    srv_jobs_free(x);
    return cm_test_finish("test_server_jobs");
}
