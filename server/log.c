/* log.c - one JSON line per event on a stream (see log.h). A line that
 * cannot be built (out of memory) is replaced by a fixed line naming the
 * event, so that the log never silently loses the fact that something
 * happened. */
#include "log.h"
#include "util.h"
#include <pthread.h>
#include <stdlib.h>

struct srv_log {
    FILE *out;
    pthread_mutex_t mu;
};

srv_log *srv_log_create(FILE *stream)
{
    srv_log *l = calloc(1, sizeof *l);
    if (!l) return NULL;
    l->out = stream;
    pthread_mutex_init(&l->mu, NULL);
    return l;
}

void srv_log_free(srv_log *l)
{
    if (!l) return;
    pthread_mutex_destroy(&l->mu);
    free(l);
}

void srv_log_emit(srv_log *l, const char *level, const char *event, json_t *fields)
{
    if (!l) {
        json_decref(fields);
        return;
    }
    char ts[32];
    srv_rfc3339(srv_now_us(), ts);
    json_t *line = json_object();
    char *text = NULL;
    if (line) {
        json_object_set_new(line, "ts", json_string(ts));
        json_object_set_new(line, "level", json_string(level));
        json_object_set_new(line, "event", json_string(event));
        if (json_is_object(fields)) {
            const char *k;
            json_t *v;
            json_object_foreach(fields, k, v) json_object_set(line, k, v);
        }
        text = json_dumps(line, JSON_COMPACT | JSON_PRESERVE_ORDER | JSON_ENSURE_ASCII | JSON_REAL_PRECISION(6));
    }
    json_decref(line);
    json_decref(fields);
    pthread_mutex_lock(&l->mu);
    if (text)
        fprintf(l->out, "%s\n", text);
    else
        fprintf(l->out, "{\"ts\":\"%s\",\"level\":\"error\",\"event\":\"log.nomem\"}\n", ts);
    fflush(l->out);
    pthread_mutex_unlock(&l->mu);
    free(text);
}
