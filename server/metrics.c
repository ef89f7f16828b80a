/* metrics.c - counters and histograms in the Prometheus text format (see
 * metrics.h). Histograms use fixed upper bounds chosen for this workload:
 * HTTP requests from a millisecond to a minute (Prefer: wait holds a
 * request up to --max-wait), job stages from a millisecond to an hour. */
#include "metrics.h"
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

static const double HTTP_BOUNDS[] = {0.001, 0.005, 0.01, 0.05, 0.1, 0.5, 1, 5, 10, 30, 60};
static const double JOB_BOUNDS[] = {0.001, 0.01, 0.1, 0.5, 1, 2, 5, 10, 30, 60, 300, 900, 3600};
#define NHTTP (sizeof HTTP_BOUNDS / sizeof HTTP_BOUNDS[0])
#define NJOB (sizeof JOB_BOUNDS / sizeof JOB_BOUNDS[0])

/* Status codes the daemon sends; anything else is counted under "other". */
static const int CODES[] = {200, 202, 204, 304, 400, 401, 404, 405, 409, 410,
                            413, 415, 422, 429, 500, 503};
#define NCODES (sizeof CODES / sizeof CODES[0])

static const char *STATES[5] = {"queued", "running", "succeeded", "failed", "canceled"};

typedef struct histogram {
    uint64_t counts[16]; /* per bound (not cumulative); [nb] is +Inf */
    double sum;
    uint64_t count;
} histogram;

struct srv_metrics {
    pthread_mutex_t mu;
    int64_t start_us;
    uint64_t requests[SRV_ROUTE_COUNT][NCODES + 1];
    histogram http;
    uint64_t submitted, requeued;
    uint64_t finished[3]; /* succeeded, failed, canceled */
    histogram stage[CM_STAGE_COUNT];
    histogram run, wait;
    double recent_mean;   /* exponential moving average of successful run times */
    int have_recent;
};

static void observe(histogram *h, const double *bounds, size_t nb, double v)
{
    size_t i = 0;
    while (i < nb && v > bounds[i]) i++;
    h->counts[i]++;
    h->sum += v;
    h->count++;
}

srv_metrics *srv_metrics_create(void)
{
    srv_metrics *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    pthread_mutex_init(&m->mu, NULL);
    m->start_us = srv_mono_us();
    return m;
}

void srv_metrics_free(srv_metrics *m)
{
    if (!m) return;
    pthread_mutex_destroy(&m->mu);
    free(m);
}

void srv_metrics_request(srv_metrics *m, srv_route route, int status, double seconds)
{
    size_t c = NCODES;
    for (size_t i = 0; i < NCODES; i++)
        if (CODES[i] == status) c = i;
    if ((int)route < 0 || route >= SRV_ROUTE_COUNT) route = SRV_ROUTE_NONE;
    pthread_mutex_lock(&m->mu);
    m->requests[route][c]++;
    observe(&m->http, HTTP_BOUNDS, NHTTP, seconds);
    pthread_mutex_unlock(&m->mu);
}

void srv_metrics_job_submitted(srv_metrics *m)
{
    pthread_mutex_lock(&m->mu);
    m->submitted++;
    pthread_mutex_unlock(&m->mu);
}

void srv_metrics_job_requeued(srv_metrics *m)
{
    pthread_mutex_lock(&m->mu);
    m->requeued++;
    pthread_mutex_unlock(&m->mu);
}

void srv_metrics_job_finished(srv_metrics *m, const char *state, double run_seconds,
                              double wait_seconds, const cm_stats *stats)
{
    pthread_mutex_lock(&m->mu);
    for (int i = 0; i < 3; i++)
        if (!strcmp(state, STATES[2 + i])) m->finished[i]++;
    observe(&m->run, JOB_BOUNDS, NJOB, run_seconds);
    observe(&m->wait, JOB_BOUNDS, NJOB, wait_seconds);
    if (stats) {
        for (int s = 0; s < CM_STAGE_COUNT; s++) observe(&m->stage[s], JOB_BOUNDS, NJOB, stats->time_stage[s]);
        /* weight 0.2: follows a change of workload within a few jobs */
        m->recent_mean = m->have_recent ? 0.8 * m->recent_mean + 0.2 * run_seconds : run_seconds;
        m->have_recent = 1;
    }
    pthread_mutex_unlock(&m->mu);
}

double srv_metrics_mean_run_seconds(srv_metrics *m)
{
    pthread_mutex_lock(&m->mu);
    double v = m->have_recent ? m->recent_mean : 0;
    pthread_mutex_unlock(&m->mu);
    return v;
}

static int render_histogram(srv_buf *o, const char *name, const char *labels, const histogram *h,
                            const double *bounds, size_t nb)
{
    uint64_t cum = 0;
    const char *sep = labels[0] ? "," : "";
    int rc = 0;
    for (size_t i = 0; i < nb; i++) {
        cum += h->counts[i];
        rc |= srv_buf_printf(o, "%s_bucket{%s%sle=\"%g\"} %llu\n", name, labels, sep, bounds[i],
                             (unsigned long long)cum);
    }
    cum += h->counts[nb];
    rc |= srv_buf_printf(o, "%s_bucket{%s%sle=\"+Inf\"} %llu\n", name, labels, sep, (unsigned long long)cum);
    if (labels[0]) {
        rc |= srv_buf_printf(o, "%s_sum{%s} %.9g\n%s_count{%s} %llu\n", name, labels, h->sum, name,
                             labels, (unsigned long long)h->count);
    } else {
        rc |= srv_buf_printf(o, "%s_sum %.9g\n%s_count %llu\n", name, h->sum, name,
                             (unsigned long long)h->count);
    }
    return rc;
}

int srv_metrics_render(srv_metrics *m, const srv_metrics_gauges *g, srv_buf *o)
{
    int rc = 0;
    pthread_mutex_lock(&m->mu);
    rc |= srv_buf_printf(o, "# HELP circlemap_build_info The circlemap version serving.\n"
                            "# TYPE circlemap_build_info gauge\ncirclemap_build_info{version=\"%s\"} 1\n",
                         CM_VERSION);
    rc |= srv_buf_printf(o, "# HELP circlemap_uptime_seconds Seconds since the daemon started.\n"
                            "# TYPE circlemap_uptime_seconds gauge\ncirclemap_uptime_seconds %.3f\n",
                         (double)(srv_mono_us() - m->start_us) / 1e6);
    rc |= srv_buf_printf(o, "# HELP circlemap_http_requests_total HTTP requests by route and status.\n"
                            "# TYPE circlemap_http_requests_total counter\n");
    for (int r = 0; r < SRV_ROUTE_COUNT; r++)
        for (size_t c = 0; c <= NCODES; c++) {
            if (!m->requests[r][c]) continue;
            char code[8];
            if (c < NCODES) snprintf(code, sizeof code, "%d", CODES[c]);
            else snprintf(code, sizeof code, "other");
            rc |= srv_buf_printf(o, "circlemap_http_requests_total{route=\"%s\",code=\"%s\"} %llu\n",
                                 srv_route_name((srv_route)r), code, (unsigned long long)m->requests[r][c]);
        }
    rc |= srv_buf_printf(o, "# HELP circlemap_http_request_duration_seconds Time to answer a request.\n"
                            "# TYPE circlemap_http_request_duration_seconds histogram\n");
    rc |= render_histogram(o, "circlemap_http_request_duration_seconds", "", &m->http, HTTP_BOUNDS, NHTTP);
    rc |= srv_buf_printf(o, "# HELP circlemap_jobs_submitted_total Jobs accepted (202), not counting replays.\n"
                            "# TYPE circlemap_jobs_submitted_total counter\ncirclemap_jobs_submitted_total %llu\n",
                         (unsigned long long)m->submitted);
    rc |= srv_buf_printf(o, "# HELP circlemap_jobs_finished_total Job runs that ended, by final state.\n"
                            "# TYPE circlemap_jobs_finished_total counter\n");
    for (int i = 0; i < 3; i++)
        rc |= srv_buf_printf(o, "circlemap_jobs_finished_total{state=\"%s\"} %llu\n", STATES[2 + i],
                             (unsigned long long)m->finished[i]);
    rc |= srv_buf_printf(o, "# HELP circlemap_jobs_requeued_total Runs stopped by a shutdown and queued again.\n"
                            "# TYPE circlemap_jobs_requeued_total counter\ncirclemap_jobs_requeued_total %llu\n",
                         (unsigned long long)m->requeued);
    rc |= srv_buf_printf(o, "# HELP circlemap_jobs Jobs known to the server now, by state.\n"
                            "# TYPE circlemap_jobs gauge\n");
    for (int i = 0; i < 5; i++)
        rc |= srv_buf_printf(o, "circlemap_jobs{state=\"%s\"} %lld\n", STATES[i], (long long)g->jobs_by_state[i]);
    rc |= srv_buf_printf(o, "# HELP circlemap_queue_depth Jobs waiting for a worker.\n"
                            "# TYPE circlemap_queue_depth gauge\ncirclemap_queue_depth %lld\n"
                            "# HELP circlemap_queue_capacity Jobs that may wait (--queue-length).\n"
                            "# TYPE circlemap_queue_capacity gauge\ncirclemap_queue_capacity %lld\n"
                            "# HELP circlemap_workers Worker threads (--workers).\n"
                            "# TYPE circlemap_workers gauge\ncirclemap_workers %lld\n"
                            "# HELP circlemap_workers_busy Workers running a job now.\n"
                            "# TYPE circlemap_workers_busy gauge\ncirclemap_workers_busy %lld\n",
                         (long long)g->queue_depth, (long long)g->queue_capacity, (long long)g->workers,
                         (long long)g->workers_busy);
    rc |= srv_buf_printf(o, "# HELP circlemap_stage_duration_seconds Pipeline stage times of succeeded jobs.\n"
                            "# TYPE circlemap_stage_duration_seconds histogram\n");
    for (int s = 0; s < CM_STAGE_COUNT; s++) {
        char labels[64];
        snprintf(labels, sizeof labels, "stage=\"%s\"", cm_stage_name((cm_stage)s));
        rc |= render_histogram(o, "circlemap_stage_duration_seconds", labels, &m->stage[s], JOB_BOUNDS, NJOB);
    }
    rc |= srv_buf_printf(o, "# HELP circlemap_job_duration_seconds Wall time of job runs.\n"
                            "# TYPE circlemap_job_duration_seconds histogram\n");
    rc |= render_histogram(o, "circlemap_job_duration_seconds", "", &m->run, JOB_BOUNDS, NJOB);
    rc |= srv_buf_printf(o, "# HELP circlemap_job_queue_wait_seconds Time from submission to start.\n"
                            "# TYPE circlemap_job_queue_wait_seconds histogram\n");
    rc |= render_histogram(o, "circlemap_job_queue_wait_seconds", "", &m->wait, JOB_BOUNDS, NJOB);
    pthread_mutex_unlock(&m->mu);
    return rc ? -1 : 0;
}
