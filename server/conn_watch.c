/* conn_watch.c - the connection watcher (see conn_watch.h).
 *
 * A list of connections under one mutex, scanned by one thread every
 * TICK_US. The scan is O(connections); at the few thousand connections
 * the daemon allows that is microseconds, and it avoids a timer structure
 * that every phase change would have to update.
 */
#include "conn_watch.h"
#include "util.h"
#include <errno.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>

#define TICK_US 250000

typedef enum phase { PH_HEAD, PH_BODY, PH_HANDLING, PH_IDLE, PH_DEAD } phase;

struct srv_watch_conn {
    struct srv_watch *w;
    int fd;
    struct sockaddr_storage peer;
    socklen_t peer_len;
    phase ph;
    int64_t t0;           /* start of the phase */
    int64_t wstart;       /* PH_BODY: start of the rate window */
    size_t bytes, wbytes; /* PH_BODY: body bytes so far; at the window's start */
    struct srv_watch_conn *prev, *next;
};

struct srv_watch {
    srv_watch_config cfg;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int stop;
    pthread_t thread;
    srv_watch_conn *first;
};

/* Shut c's socket down if it still is the one c was made for. Called with
 * the mutex held, so c cannot be removed (and its descriptor closed and
 * reused) meanwhile; the peer check covers a library that closes the
 * descriptor before telling us. */
static void kill_conn(srv_watch *w, srv_watch_conn *c, const char *why, int64_t now)
{
    struct sockaddr_storage peer;
    socklen_t len = sizeof peer;
    if (getpeername(c->fd, (struct sockaddr *)&peer, &len) == 0 && len == c->peer_len &&
        !memcmp(&peer, &c->peer, len))
        shutdown(c->fd, SHUT_RDWR);
    if (w->cfg.closed) w->cfg.closed(w->cfg.user, why, (double)(now - c->t0) / 1e6, c->bytes);
    c->ph = PH_DEAD;
}

static void scan(srv_watch *w, int64_t now)
{
    int64_t head = (int64_t)(w->cfg.header_timeout * 1e6);
    int64_t idle = (int64_t)((w->cfg.idle_timeout + w->cfg.header_timeout) * 1e6);
    int64_t window = (int64_t)(w->cfg.window * 1e6);
    for (srv_watch_conn *c = w->first; c; c = c->next) {
        switch (c->ph) {
        case PH_HEAD:
            if (now - c->t0 > head) kill_conn(w, c, "head", now);
            break;
        case PH_IDLE:
            if (now - c->t0 > idle) kill_conn(w, c, "idle", now);
            break;
        case PH_BODY:
            if (w->cfg.min_rate > 0 && window > 0 && now - c->wstart >= window) {
                double got = (double)(c->bytes - c->wbytes), want = w->cfg.min_rate * w->cfg.window;
                if (got < want) kill_conn(w, c, "upload_rate", now);
                else {
                    c->wstart = now;
                    c->wbytes = c->bytes;
                }
            }
            break;
        default: break;
        }
    }
}

static void *watch_main(void *arg)
{
    srv_watch *w = arg;
    pthread_mutex_lock(&w->mu);
    while (!w->stop) {
        scan(w, srv_mono_us());
        int64_t until = srv_mono_us() + TICK_US;
        struct timespec ts = {(time_t)(until / 1000000), (long)(until % 1000000) * 1000};
        while (!w->stop && pthread_cond_timedwait(&w->cv, &w->mu, &ts) != ETIMEDOUT) {}
    }
    pthread_mutex_unlock(&w->mu);
    return NULL;
}

srv_watch *srv_watch_create(const srv_watch_config *cfg)
{
    srv_watch *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->cfg = *cfg;
    pthread_mutex_init(&w->mu, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&w->cv, &ca);
    pthread_condattr_destroy(&ca);
    if (pthread_create(&w->thread, NULL, watch_main, w) != 0) {
        pthread_cond_destroy(&w->cv);
        pthread_mutex_destroy(&w->mu);
        free(w);
        return NULL;
    }
    return w;
}

void srv_watch_free(srv_watch *w)
{
    if (!w) return;
    pthread_mutex_lock(&w->mu);
    w->stop = 1;
    pthread_cond_signal(&w->cv);
    pthread_mutex_unlock(&w->mu);
    pthread_join(w->thread, NULL);
    while (w->first) {
        srv_watch_conn *c = w->first;
        w->first = c->next;
        free(c);
    }
    pthread_cond_destroy(&w->cv);
    pthread_mutex_destroy(&w->mu);
    free(w);
}

srv_watch_conn *srv_watch_add(srv_watch *w, int fd)
{
    if (!w) return NULL;
    srv_watch_conn *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->w = w;
    c->fd = fd;
    c->peer_len = sizeof c->peer;
    if (getpeername(fd, (struct sockaddr *)&c->peer, &c->peer_len) != 0) c->peer_len = 0;
    c->ph = PH_HEAD;
    c->t0 = srv_mono_us();
    pthread_mutex_lock(&w->mu);
    c->next = w->first;
    if (w->first) w->first->prev = c;
    w->first = c;
    pthread_mutex_unlock(&w->mu);
    return c;
}

void srv_watch_remove(srv_watch *w, srv_watch_conn *c)
{
    if (!w || !c) return;
    pthread_mutex_lock(&w->mu);
    if (c->prev) c->prev->next = c->next;
    else w->first = c->next;
    if (c->next) c->next->prev = c->prev;
    pthread_mutex_unlock(&w->mu);
    free(c);
}

/* Enter phase ph now (a connection already shut down stays so). */
static void set_phase(srv_watch_conn *c, phase ph)
{
    if (!c) return;
    pthread_mutex_lock(&c->w->mu);
    if (c->ph != PH_DEAD && c->ph != ph) {
        c->ph = ph;
        c->t0 = srv_mono_us();
        if (ph == PH_BODY) {
            c->wstart = c->t0;
            c->bytes = c->wbytes = 0;
        }
    }
    pthread_mutex_unlock(&c->w->mu);
}

void srv_watch_head(srv_watch_conn *c) { set_phase(c, PH_HEAD); }
void srv_watch_body(srv_watch_conn *c) { set_phase(c, PH_BODY); }
void srv_watch_handling(srv_watch_conn *c) { set_phase(c, PH_HANDLING); }
void srv_watch_idle(srv_watch_conn *c) { set_phase(c, PH_IDLE); }

void srv_watch_bytes(srv_watch_conn *c, size_t n)
{
    if (!c) return;
    pthread_mutex_lock(&c->w->mu);
    c->bytes += n;
    pthread_mutex_unlock(&c->w->mu);
}
