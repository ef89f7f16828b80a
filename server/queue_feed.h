/* queue_feed.h - the feeder and heartbeat threads between the shared queue
 * (job_queue.h) and this daemon's worker pool (queue.h); see queue_feed.c.
 * Only with a shared queue (--store redis://). */
#ifndef SRV_QUEUE_FEED_H
#define SRV_QUEUE_FEED_H
#include "server.h"

typedef struct srv_feed srv_feed;

/* Start claiming from q into ctx->queue and renewing leases every
 * lease_s / 3. The feed does not own q. Caller frees with srv_feed_free. */
cm_status srv_feed_start(srv_ctx *ctx, srv_shared_queue *q, double lease_s, srv_feed **out, cm_error *err);
/* No more claims; held jobs that have not started go back to the shared
 * queue at once. Returns how many went back. The heartbeat goes on for
 * the running ones. */
int srv_feed_stop(srv_feed *f);
/* The worker is done with a held job (finished, handed back, dropped,
 * lost): no more renewals. Accepts NULL f. */
void srv_feed_unhold(srv_feed *f, srv_job *j);
/* Stop (if not yet), end the heartbeat, free (accepts NULL). */
void srv_feed_free(srv_feed *f);
#endif
