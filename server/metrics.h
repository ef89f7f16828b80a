/* metrics.h - the daemon's counters and histograms, rendered in the
 * Prometheus text exposition format (version 0.0.4) for GET /metrics.
 *
 * Exposed (all prefixed circlemap_):
 *   http_requests_total{route,code}        counter, per route template and status
 *   http_request_duration_seconds          histogram, all requests
 *   jobs_submitted_total                   counter, accepted POSTs (not replays)
 *   jobs_finished_total{state}             counter: succeeded, failed, canceled
 *   jobs_requeued_total                    counter: runs cut short by a drain
 *   jobs{state}                            gauge: jobs known now, by state
 *   queue_depth, queue_capacity            gauges
 *   workers, workers_busy                  gauges
 *   stage_duration_seconds{stage}          histogram of cm_stats time per stage
 *   job_duration_seconds                   histogram, a run's wall time
 *   job_queue_wait_seconds                 histogram, created -> started
 *   uptime_seconds, build_info{version}    gauges
 * Counters are kept here under one mutex; the gauges come from the caller
 * at render time (srv_metrics_gauges), so there is one source of truth.
 */
#ifndef SRV_METRICS_H
#define SRV_METRICS_H
#include "circlemap.h"
#include "routes.h"
#include "util.h"

typedef struct srv_metrics srv_metrics;

typedef struct srv_metrics_gauges {
    int64_t jobs_by_state[5]; /* queued, running, succeeded, failed, canceled */
    int64_t queue_depth, queue_capacity;
    int64_t workers, workers_busy;
} srv_metrics_gauges;

srv_metrics *srv_metrics_create(void); /* NULL on allocation failure */
void srv_metrics_free(srv_metrics *m); /* accepts NULL */

void srv_metrics_request(srv_metrics *m, srv_route route, int status, double seconds);
void srv_metrics_job_submitted(srv_metrics *m);
/* A run ended: final state name ("succeeded", "failed", "canceled"), its
 * wall time, its queue wait, and its statistics (NULL unless succeeded). */
void srv_metrics_job_finished(srv_metrics *m, const char *state, double run_seconds,
                              double wait_seconds, const cm_stats *stats);
void srv_metrics_job_requeued(srv_metrics *m);
/* Mean run time of recent successful jobs (seconds; 0 when none yet), for
 * Retry-After estimates. */
double srv_metrics_mean_run_seconds(srv_metrics *m);

/* Append the exposition text to out; 0 ok, -1 on allocation failure. */
int srv_metrics_render(srv_metrics *m, const srv_metrics_gauges *g, srv_buf *out);
#endif
