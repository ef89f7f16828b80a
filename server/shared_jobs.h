/* shared_jobs.h - answering for jobs of other daemons when the queue is
 * shared (--store redis://): the index as a cache of the store's records
 * (shared_jobs.c). Only called when ctx->shared is set. */
#ifndef SRV_SHARED_JOBS_H
#define SRV_SHARED_JOBS_H
#include "server.h"

/* The job as the store has it now, if this owner's and unexpired (a new
 * reference), else NULL: err->status CM_OK for no such job, else the
 * store's error (marked unavailable while Redis is away). */
srv_job *srv_shared_find(srv_ctx *ctx, const char *id, const char *owner, cm_error *err);
/* srv_jobs_wait_final for a job that may run on another daemon: the record
 * read again every 250 ms. Nonzero if final. */
int srv_shared_wait_final(srv_ctx *ctx, srv_job *job, int64_t deadline_mono);
/* The cache in line with the store before a listing (see shared_jobs.c). */
cm_status srv_shared_sync(srv_ctx *ctx, cm_error *err);
/* The job's key is free again (the job deleted, expired, or not made). */
void srv_shared_forget_key(srv_ctx *ctx, const srv_job *job);
#endif
