/* store.h - the job store: the NARROW interface between the daemon and
 * where jobs live, so that a backend shared by several daemons (an object
 * store, a database) can replace the local data directory without touching
 * the HTTP or pipeline code. A job is a record (its JSON document, opaque
 * bytes here) and named blobs (the upload, the results, the statistics).
 *
 * Contract every backend keeps:
 *  - put_record and put_blob replace their target atomically and durably:
 *    when they return CM_OK the new bytes survive a crash (kill -9, power
 *    loss), and a reader sees either the old bytes or the new, never a mix;
 *  - a job exists (list_records names it, get_record finds it) exactly when
 *    its record exists; blobs put before the job's first record and never
 *    followed by one (a crash during submission) are removed by the backend
 *    on open;
 *  - delete_job removes the record and every blob atomically as far as
 *    readers are concerned (after it returns nothing of the job is found);
 *    deleting a job that does not exist is not an error;
 *  - get_record/get_blob of something absent return CM_OK with *data NULL;
 *  - calls on different jobs may run concurrently from any thread; the
 *    daemon never writes one job from two threads at once.
 *  - a put that fails leaves the target as it was and takes no space
 *    (nothing half-written is left behind);
 *  - delete_blob removes one blob (the job and its other blobs stay);
 *    removing one that does not exist is not an error.
 * Errors are CM_ERR_IO (or CM_ERR_NOMEM, CM_ERR_BAD_OPTION for a bad id or
 * name) with a message naming the operation, the job and the system error;
 * a write refused for lack of space (ENOSPC, EDQUOT: the disk or a quota is
 * full) is CM_ERR_NO_SPACE instead, so that the daemon can tell a client to
 * come back later (507) and run a job's write again once space is freed,
 * where any other I/O error is final. A backend on a service (Redis) that
 * cannot be reached, answers too late or refuses writes for a while (out of
 * memory, a read-only replica) fails with CM_ERR_IO marked unavailable
 * (srv_store_mark_unavailable): the daemon answers 503 store_unavailable
 * with Retry-After, and a worker keeps its results and writes them again
 * once the service is back, instead of failing the job.
 *
 * Ids are what util.h makes (32 hex digits); blob names are 1-64 bytes of
 * [a-z0-9._-], not starting with '.'.
 */
#ifndef SRV_STORE_H
#define SRV_STORE_H
#include "circlemap.h"
#include <stddef.h>
#include <stdint.h>

typedef struct srv_store_ops {
    const char *name; /* the store's kind: "dir", "redis" (logs, /v1/info) */
    cm_status (*put_record)(void *impl, const char *id, const char *data, size_t len, cm_error *err);
    /* *data malloc'd (NUL-terminated, caller frees) or NULL when absent. */
    cm_status (*get_record)(void *impl, const char *id, char **data, size_t *len, cm_error *err);
    /* *ids: malloc'd array of malloc'd ids (free each, then the array). */
    cm_status (*list_records)(void *impl, char ***ids, size_t *n, cm_error *err);
    cm_status (*put_blob)(void *impl, const char *id, const char *name, const void *data,
                          size_t len, cm_error *err);
    cm_status (*get_blob)(void *impl, const char *id, const char *name, char **data,
                          size_t *len, cm_error *err);
    cm_status (*delete_blob)(void *impl, const char *id, const char *name, cm_error *err);
    cm_status (*delete_job)(void *impl, const char *id, cm_error *err);
    /* CM_OK when a write would succeed now (the readiness probe). */
    cm_status (*check_writable)(void *impl, cm_error *err);
    void (*close)(void *impl);
    /* put_record and put_blob that only write while `fence` is still the
     * job's latest fencing token (job_queue.h); else nothing is written and
     * the error is marked fenced (srv_store_fenced). NULL in a backend
     * without a shared queue: the wrappers below then write unfenced. */
    cm_status (*put_record_fenced)(void *impl, const char *id, const char *data, size_t len, int64_t fence,
                                   cm_error *err);
    cm_status (*put_blob_fenced)(void *impl, const char *id, const char *name, const void *data, size_t len,
                                 int64_t fence, cm_error *err);
} srv_store_ops;

typedef struct srv_store {
    const srv_store_ops *ops;
    void *impl;
} srv_store;

static inline cm_status srv_store_put_record(srv_store *s, const char *id, const char *data,
                                             size_t len, cm_error *err)
{ return s->ops->put_record(s->impl, id, data, len, err); }
static inline cm_status srv_store_get_record(srv_store *s, const char *id, char **data,
                                             size_t *len, cm_error *err)
{ return s->ops->get_record(s->impl, id, data, len, err); }
static inline cm_status srv_store_list_records(srv_store *s, char ***ids, size_t *n, cm_error *err)
{ return s->ops->list_records(s->impl, ids, n, err); }
static inline cm_status srv_store_put_blob(srv_store *s, const char *id, const char *name,
                                           const void *data, size_t len, cm_error *err)
{ return s->ops->put_blob(s->impl, id, name, data, len, err); }
static inline cm_status srv_store_get_blob(srv_store *s, const char *id, const char *name,
                                           char **data, size_t *len, cm_error *err)
{ return s->ops->get_blob(s->impl, id, name, data, len, err); }
static inline cm_status srv_store_delete_blob(srv_store *s, const char *id, const char *name,
                                              cm_error *err)
{ return s->ops->delete_blob(s->impl, id, name, err); }
static inline cm_status srv_store_delete_job(srv_store *s, const char *id, cm_error *err)
{ return s->ops->delete_job(s->impl, id, err); }
static inline cm_status srv_store_check_writable(srv_store *s, cm_error *err)
{ return s->ops->check_writable(s->impl, err); }
/* fence 0: no fencing (a job not claimed from a shared queue). */
static inline cm_status srv_store_put_record_fenced(srv_store *s, const char *id, const char *data, size_t len,
                                                    int64_t fence, cm_error *err)
{
    return fence > 0 && s->ops->put_record_fenced ? s->ops->put_record_fenced(s->impl, id, data, len, fence, err)
                                                  : s->ops->put_record(s->impl, id, data, len, err);
}
static inline cm_status srv_store_put_blob_fenced(srv_store *s, const char *id, const char *name, const void *data,
                                                  size_t len, int64_t fence, cm_error *err)
{
    return fence > 0 && s->ops->put_blob_fenced ? s->ops->put_blob_fenced(s->impl, id, name, data, len, fence, err)
                                                : s->ops->put_blob(s->impl, id, name, data, len, err);
}

/* Close and free (accepts NULL). */
void srv_store_close(srv_store *s);

/* The mark of an unavailable service (see above): err->line, which has no
 * other meaning for a store error. */
#define SRV_STORE_UNAVAILABLE_LINE (-503)
static inline void srv_store_mark_unavailable(cm_error *err)
{ if (err) err->line = SRV_STORE_UNAVAILABLE_LINE; }
static inline int srv_store_unavailable(const cm_error *err)
{ return err && err->status == CM_ERR_IO && err->line == SRV_STORE_UNAVAILABLE_LINE; }
/* The mark of a fenced write refused because a newer claim of the job exists. */
#define SRV_STORE_FENCED_LINE (-409)
static inline int srv_store_fenced(const cm_error *err)
{ return err && err->status == CM_ERR_IO && err->line == SRV_STORE_FENCED_LINE; }

/* The local data-directory backend (store_fs.c): dir/jobs/<id>/record.json
 * and dir/jobs/<id>/<blob>, written as a temporary file, fsync, rename,
 * fsync of the directory. Creates dir if missing, takes an exclusive lock
 * on dir/lock (a second daemon on the same directory is refused with
 * CM_ERR_IO), removes half-written files and jobs without a record.
 * Caller closes with srv_store_close. */
cm_status srv_store_fs_open(const char *dir, srv_store **out, cm_error *err);

/* The Redis backend (store_redis.c; keys, chunks and scripts described
 * there), shared by any number of daemons. */
typedef struct srv_store_redis_options {
    const char *url;       /* redis://HOST[:PORT][/DB] (redis_conn.h) */
    const char *password;  /* NULL: none (AUTH is not sent) */
    double timeout_s;      /* connect and command timeout; 0: 5 s */
    int pool;              /* connections; 0: 8 */
    size_t chunk_bytes;    /* largest value of one key; 0: 4 MiB */
    const char *prefix;    /* of every key; NULL: "cm:" */
    double result_ttl_s;   /* a finished job's keys expire in Redis this long after its
                              final record is written (--result-ttl); 0: never */
} srv_store_redis_options;
/* Connects (PING) and fills durability (may be NULL with len 0) with what
 * the server's persistence settings keep of acknowledged writes. A Redis
 * that cannot be reached is CM_ERR_IO marked unavailable. Caller closes
 * with srv_store_close. */
cm_status srv_store_redis_open(const srv_store_redis_options *o, srv_store **out, char *durability,
                               size_t durability_len, cm_error *err);
#endif
