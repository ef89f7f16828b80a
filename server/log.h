/* log.h - structured logging: one JSON object per line on stderr, one line
 * per HTTP request (event "request") and per job event ("job.created",
 * "job.started", "job.succeeded", "job.failed", "job.canceled",
 * "job.requeued", "job.expired", "job.deleted"), plus start-up and shutdown
 * lines. Every line has "ts" (RFC 3339), "level" and "event" first, then the
 * event's own members. Lines are written whole under a mutex, so lines from
 * different threads never interleave.
 *
 *   srv_log_create(stream)   a logger writing to stream (not closed by free)
 *   srv_log_emit(l, level, event, fields)   fields: a JSON object (stolen) or NULL
 */
#ifndef SRV_LOG_H
#define SRV_LOG_H
#include <jansson.h>
#include <stdio.h>

typedef struct srv_log srv_log;

/* NULL on allocation failure. */
srv_log *srv_log_create(FILE *stream);
void srv_log_free(srv_log *l); /* accepts NULL */

/* Write one line. level is "info", "warn" or "error". fields is stolen (its
 * members are copied after ts/level/event); NULL means none. l may be NULL
 * (then nothing is written and fields is released). */
void srv_log_emit(srv_log *l, const char *level, const char *event, json_t *fields);
#endif
