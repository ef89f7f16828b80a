/* conn_gate.c - accept, peek and check the first request head, hand over
 * (see conn_gate.h).
 *
 * One thread, one epoll set: the listening socket (level-triggered), a
 * wake-up eventfd for stopping, and every waiting connection
 * (edge-triggered, so that bytes left unread by the peek do not wake the
 * thread again until more arrive). All connections get the same timeout,
 * so two FIFO lists in accept order (waiting for a head, lingering after
 * a refusal) give the next deadline at their front without a heap.
 */
#define _GNU_SOURCE /* accept4, O_TMPFILE, mkostemp */
#include "conn_gate.h"
#include "circlemap_error.h"
#include "problem.h"
#include "util.h"
#include <errno.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#define LINGER_US 2000000 /* reading and dropping after a refusal */
#define TICK_MS 250       /* at most this long between deadline checks */
#define IP_BUCKETS 1024

typedef enum pend_state { PEND_HEAD, PEND_LINGER } pend_state;

typedef struct pending {
    int fd;
    pend_state state;
    struct sockaddr_storage sa;
    socklen_t salen;
    int64_t t0, deadline; /* deadline: the head's (PEND_HEAD) or the lingering's end */
    int got_bytes;        /* PEND_HEAD: some of the head has arrived */
    struct pending *prev, *next;
} pending;

typedef struct plist {
    pending *first, *last;
} plist;

/* One address and its open connections. */
typedef struct ip_count {
    unsigned char key[17]; /* family byte + 16 address bytes */
    int n;
    struct ip_count *next;
} ip_count;

struct srv_gate {
    srv_gate_config cfg;
    int ep, wake;
    pthread_t thread;
    atomic_int stop;
    plist heads, lingering;
    char *peek;          /* max_head + 1 bytes, the thread's own */
    size_t peek_len;
    /* connection counts, shared with the library's threads */
    pthread_mutex_t mu;
    int total;
    ip_count *ips[IP_BUCKETS];
    int64_t accept_paused_until; /* out of file descriptors: try again then */
};

static void plist_push(plist *l, pending *p)
{
    p->next = NULL;
    p->prev = l->last;
    if (l->last) l->last->next = p;
    else l->first = p;
    l->last = p;
}

static void plist_remove(plist *l, pending *p)
{
    if (p->prev) p->prev->next = p->next;
    else l->first = p->next;
    if (p->next) p->next->prev = p->prev;
    else l->last = p->prev;
    p->prev = p->next = NULL;
}

static void ip_key(const struct sockaddr *sa, unsigned char key[17])
{
    memset(key, 0, 17);
    key[0] = (unsigned char)sa->sa_family;
    if (sa->sa_family == AF_INET) memcpy(key + 1, &((const struct sockaddr_in *)(const void *)sa)->sin_addr, 4);
    else if (sa->sa_family == AF_INET6)
        memcpy(key + 1, &((const struct sockaddr_in6 *)(const void *)sa)->sin6_addr, 16);
}

static unsigned ip_hash(const unsigned char key[17])
{
    return (unsigned)(srv_fnv1a64(key, 17) % IP_BUCKETS);
}

/* Count a new connection from sa; 0, or -1 when a limit is reached (not counted). */
static int count_in(srv_gate *g, const struct sockaddr *sa)
{
    unsigned char key[17];
    ip_key(sa, key);
    unsigned h = ip_hash(key);
    int rc = 0;
    pthread_mutex_lock(&g->mu);
    ip_count *c = g->ips[h];
    while (c && memcmp(c->key, key, 17)) c = c->next;
    if (g->total >= g->cfg.max_connections || (g->cfg.per_ip > 0 && c && c->n >= g->cfg.per_ip)) {
        rc = -1;
    } else {
        if (!c && (c = calloc(1, sizeof *c)) != NULL) {
            memcpy(c->key, key, 17);
            c->next = g->ips[h];
            g->ips[h] = c;
        }
        if (!c) rc = -1;
        else {
            c->n++;
            g->total++;
        }
    }
    pthread_mutex_unlock(&g->mu);
    return rc;
}

static void count_out(srv_gate *g, const struct sockaddr *sa)
{
    unsigned char key[17];
    ip_key(sa, key);
    unsigned h = ip_hash(key);
    pthread_mutex_lock(&g->mu);
    ip_count **pp = &g->ips[h];
    while (*pp && memcmp((*pp)->key, key, 17)) pp = &(*pp)->next;
    if (*pp) {
        g->total--;
        if (--(*pp)->n == 0) {
            ip_count *dead = *pp;
            *pp = dead->next;
            free(dead);
        }
    }
    pthread_mutex_unlock(&g->mu);
}

void srv_gate_closed(srv_gate *g, const struct sockaddr *sa)
{
    if (g && sa) count_out(g, sa);
}

static void drop(srv_gate *g, pending *p, plist *from)
{
    plist_remove(from, p);
    epoll_ctl(g->ep, EPOLL_CTL_DEL, p->fd, NULL);
    close(p->fd);
    count_out(g, (const struct sockaddr *)&p->sa);
    free(p);
}

/* Answer v as problem+json, shut the write side, and linger. */
static void answer(srv_gate *g, pending *p, srv_head_verdict *v)
{
    json_t *doc = cm_problem_new(v->status, v->code, v->message);
    if (doc && v->path[0]) cm_problem_set_instance(doc, v->path);
    char *body = doc ? cm_problem_text(doc) : NULL;
    json_decref(doc);
    char head[512];
    size_t blen = body ? strlen(body) : 0;
    int hn = snprintf(head, sizeof head,
                      "HTTP/1.1 %d %s\r\nContent-Type: " CM_PROBLEM_MEDIA_TYPE "\r\nContent-Length: %zu\r\n"
                      "Connection: close\r\nX-Content-Type-Options: nosniff\r\n%s\r\n",
                      v->status, cm_http_reason(v->status), blen,
                      v->status == 408 || v->status == 503 ? "Retry-After: 1\r\n" : "");
    /* a few hundred bytes into an empty socket buffer: one send suffices;
     * if the client does not read, what is lost is its own answer */
    if (send(p->fd, head, (size_t)hn, MSG_NOSIGNAL | MSG_DONTWAIT | (blen ? MSG_MORE : 0)) == hn && blen)
        (void)send(p->fd, body, blen, MSG_NOSIGNAL | MSG_DONTWAIT);
    free(body);
    if (g->cfg.answered)
        g->cfg.answered(g->cfg.user, (const struct sockaddr *)&p->sa, v, (double)(srv_mono_us() - p->t0) / 1e6);
    shutdown(p->fd, SHUT_WR);
    plist_remove(&g->heads, p);
    p->state = PEND_LINGER;
    p->deadline = srv_mono_us() + LINGER_US;
    plist_push(&g->lingering, p);
}

static void on_head_event(srv_gate *g, pending *p)
{
    ssize_t n = recv(p->fd, g->peek, g->peek_len, MSG_PEEK | MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
        drop(g, p, &g->heads); /* the client went away before its head ended */
        return;
    }
    if (n < 0) return;
    p->got_bytes = 1;
    srv_head_verdict v;
    srv_head_result r = srv_head_check(g->peek, (size_t)n, &g->cfg.limits, &v);
    if (r == SRV_HEAD_INCOMPLETE) return;
    if (r == SRV_HEAD_REFUSED) {
        answer(g, p, &v);
        return;
    }
    plist_remove(&g->heads, p);
    epoll_ctl(g->ep, EPOLL_CTL_DEL, p->fd, NULL);
    struct sockaddr_storage sa = p->sa;
    socklen_t salen = p->salen;
    int fd = p->fd;
    free(p);
    if (g->cfg.handoff(g->cfg.user, fd, (const struct sockaddr *)&sa, salen) != 0)
        count_out(g, (const struct sockaddr *)&sa);
}

static void on_linger_event(srv_gate *g, pending *p)
{
    char sink[4096];
    for (;;) {
        ssize_t n = recv(p->fd, sink, sizeof sink, MSG_DONTWAIT);
        if (n > 0) continue;
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
        if (n < 0 && errno == EINTR) continue;
        drop(g, p, &g->lingering); /* EOF or error: the client has our answer or is gone */
        return;
    }
}

static void accept_all(srv_gate *g)
{
    if (srv_mono_us() < g->accept_paused_until) return;
    for (;;) {
        struct sockaddr_storage sa;
        socklen_t len = sizeof sa;
        int fd = accept4(g->cfg.listen_fd, (struct sockaddr *)&sa, &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) {
            if (errno == EINTR || errno == ECONNABORTED) continue;
            if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM)
                g->accept_paused_until = srv_mono_us() + 100000; /* let connections end first */
            return;
        }
        if (count_in(g, (const struct sockaddr *)&sa) != 0) {
            close(fd); /* over a connection limit: refused as the library did */
            continue;
        }
        pending *p = calloc(1, sizeof *p);
        if (!p) {
            close(fd);
            count_out(g, (const struct sockaddr *)&sa);
            continue;
        }
        p->fd = fd;
        p->sa = sa;
        p->salen = len;
        p->t0 = srv_mono_us();
        p->deadline = p->t0 + (int64_t)(g->cfg.header_timeout * 1e6);
        p->state = PEND_HEAD;
        struct epoll_event ev = {.events = EPOLLIN | EPOLLRDHUP | EPOLLET, .data.ptr = p};
        if (epoll_ctl(g->ep, EPOLL_CTL_ADD, fd, &ev) != 0) {
            close(fd);
            count_out(g, (const struct sockaddr *)&sa);
            free(p);
            continue;
        }
        plist_push(&g->heads, p);
        on_head_event(g, p); /* the head may be there already */
    }
}

/* Connections are in accept order and every deadline is accept time plus a
 * constant: walk from the front while the earlier of the two has passed. A
 * connection that sent nothing is closed silently at the idle timeout (as
 * the library would); one that began a head and did not end it is answered
 * 408 at the head deadline. */
static void expire(srv_gate *g, int64_t now)
{
    int64_t idle = (int64_t)(g->cfg.idle_timeout * 1e6), head = (int64_t)(g->cfg.header_timeout * 1e6);
    int64_t soonest = idle > 0 && idle < head ? idle : head; /* after accept, the first deadline of any */
    for (pending *p = g->heads.first, *next; p && p->t0 + soonest <= now; p = next) {
        next = p->next;
        if (!p->got_bytes && idle > 0 && p->t0 + idle <= now) {
            drop(g, p, &g->heads);
        } else if (p->deadline <= now) {
            srv_head_verdict v;
            memset(&v, 0, sizeof v);
            v.status = 408;
            v.code = "request_timeout";
            snprintf(v.message, sizeof v.message, "the request head did not arrive within %g s (--header-timeout)",
                     g->cfg.header_timeout);
            answer(g, p, &v);
        }
    }
    while (g->lingering.first && g->lingering.first->deadline <= now) drop(g, g->lingering.first, &g->lingering);
}

static int next_timeout_ms(srv_gate *g, int64_t now)
{
    int64_t t = now + TICK_MS * 1000;
    if (g->heads.first) {
        int64_t idle = g->heads.first->t0 + (int64_t)(g->cfg.idle_timeout * 1e6);
        if (g->heads.first->deadline < t) t = g->heads.first->deadline;
        if (!g->heads.first->got_bytes && g->cfg.idle_timeout > 0 && idle < t) t = idle;
    }
    if (g->lingering.first && g->lingering.first->deadline < t) t = g->lingering.first->deadline;
    if (g->accept_paused_until > now && g->accept_paused_until < t) t = g->accept_paused_until;
    int64_t ms = (t - now + 999) / 1000;
    return ms < 0 ? 0 : (int)ms;
}

/* Addresses that mark the listening socket's and the wake-up's events. */
static int LISTEN_TAG, WAKE_TAG;

static void *gate_main(void *arg)
{
    srv_gate *g = arg;
    struct epoll_event evs[64];
    while (!atomic_load(&g->stop)) {
        int n = epoll_wait(g->ep, evs, 64, next_timeout_ms(g, srv_mono_us()));
        for (int i = 0; i < n && !atomic_load(&g->stop); i++) {
            void *ptr = evs[i].data.ptr;
            if (ptr == &LISTEN_TAG) accept_all(g);
            else if (ptr != &WAKE_TAG) {
                pending *p = ptr;
                if (p->state == PEND_HEAD) on_head_event(g, p);
                else on_linger_event(g, p);
            }
        }
        int64_t now = srv_mono_us();
        expire(g, now);
        if (g->accept_paused_until && now >= g->accept_paused_until) {
            g->accept_paused_until = 0;
            accept_all(g);
        }
    }
    return NULL;
}

cm_status srv_gate_start(const srv_gate_config *cfg, srv_gate **out, cm_error *err)
{
    *out = NULL;
    srv_gate *g = calloc(1, sizeof *g);
    if (!g) {
        close(cfg->listen_fd);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    }
    g->cfg = *cfg;
    if (!g->cfg.limits.max_head) g->cfg.limits.max_head = 16384;
    g->peek_len = g->cfg.limits.max_head + 1;
    g->peek = malloc(g->peek_len);
    pthread_mutex_init(&g->mu, NULL);
    atomic_init(&g->stop, 0);
    g->ep = epoll_create1(EPOLL_CLOEXEC);
    g->wake = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    struct epoll_event lev = {.events = EPOLLIN, .data.ptr = &LISTEN_TAG};
    struct epoll_event wev = {.events = EPOLLIN, .data.ptr = &WAKE_TAG};
    if (!g->peek || g->ep < 0 || g->wake < 0 || epoll_ctl(g->ep, EPOLL_CTL_ADD, cfg->listen_fd, &lev) != 0 ||
        epoll_ctl(g->ep, EPOLL_CTL_ADD, g->wake, &wev) != 0 || pthread_create(&g->thread, NULL, gate_main, g) != 0) {
        cm_status s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "cannot start the connection gate: %s", strerror(errno));
        if (g->ep >= 0) close(g->ep);
        if (g->wake >= 0) close(g->wake);
        close(cfg->listen_fd);
        pthread_mutex_destroy(&g->mu);
        free(g->peek);
        free(g);
        return s;
    }
    *out = g;
    return CM_OK;
}

void srv_gate_stop(srv_gate *g)
{
    if (!g || g->ep < 0) return;
    atomic_store(&g->stop, 1);
    uint64_t one = 1;
    (void)!write(g->wake, &one, sizeof one);
    pthread_join(g->thread, NULL);
    while (g->heads.first) drop(g, g->heads.first, &g->heads);
    while (g->lingering.first) drop(g, g->lingering.first, &g->lingering);
    close(g->cfg.listen_fd);
    close(g->wake);
    close(g->ep);
    g->ep = g->wake = -1;
}

void srv_gate_free(srv_gate *g)
{
    if (!g) return;
    if (g->ep >= 0) srv_gate_stop(g);
    for (int i = 0; i < IP_BUCKETS; i++)
        while (g->ips[i]) {
            ip_count *c = g->ips[i];
            g->ips[i] = c->next;
            free(c);
        }
    pthread_mutex_destroy(&g->mu);
    free(g->peek);
    free(g);
}
