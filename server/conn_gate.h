/* conn_gate.h - the front door of the plain-HTTP listener: one thread with
 * epoll that accepts connections, waits for each one's first request head
 * without spending a thread or a libmicrohttpd connection on it, checks
 * that head strictly (http_head.h), and only then hands the socket to the
 * HTTP library.
 *
 * What it gives the daemon:
 *  - a deadline for the first request head (header_timeout): a client that
 *    sends its head one line a second is answered 408 and closed when the
 *    deadline passes, however often it sends;
 *  - problem+json answers (with a code) for heads the library would refuse
 *    with an HTML page of its own (malformed request line, 414, 431, 505)
 *    and for smuggling attempts it would accept (two Content-Length fields,
 *    Content-Length with Transfer-Encoding), always followed by closing;
 *  - the connection limits (total and per address), counted over the
 *    connections waiting here and those handed over, so that slow clients
 *    cannot push normal requests out.
 * The bytes are only peeked (MSG_PEEK), never consumed: the library reads
 * the same head again after the handover.
 *
 * A refused head is answered and the socket shut for writing, then read and
 * discarded for up to 2 s before it is closed (closing a socket with
 * unread input makes the kernel send a reset, which can destroy the answer
 * before the client reads it).
 */
#ifndef SRV_CONN_GATE_H
#define SRV_CONN_GATE_H
#include "circlemap.h"
#include "http_head.h"
#include <sys/socket.h>

typedef struct srv_gate srv_gate;

typedef struct srv_gate_config {
    int listen_fd;            /* bound and listening; the gate owns and closes it */
    double header_timeout;    /* seconds from accept to a complete first head */
    double idle_timeout;      /* seconds a connection may send nothing at all; 0: no limit */
    int max_connections;      /* at once, waiting here plus handed over */
    int per_ip;               /* at once from one address; 0: no limit */
    srv_head_limits limits;   /* zero: the defaults of http_head.h */
    /* Hand over a socket whose first head passed the check. The callee owns
     * fd from then on (closes it on failure too); returns 0, or -1 when the
     * library refused it (the gate then forgets the connection). */
    int (*handoff)(void *user, int fd, const struct sockaddr *sa, socklen_t len);
    /* A request answered by the gate itself (refused head, head deadline),
     * for the log and metrics. May be NULL. */
    void (*answered)(void *user, const struct sockaddr *sa, const srv_head_verdict *v, double seconds);
    void *user;
} srv_gate_config;

/* Start the gate's thread. On failure nothing is left running and
 * cfg->listen_fd is closed. *out freed with srv_gate_stop. */
cm_status srv_gate_start(const srv_gate_config *cfg, srv_gate **out, cm_error *err);

/* A handed-over connection has ended (the library closed it): its place
 * in the limits is free again. Any thread. */
void srv_gate_closed(srv_gate *g, const struct sockaddr *sa);

/* Stop accepting, close every connection still waiting here and join the
 * thread; srv_gate_closed still works afterwards (the library closes the
 * connections handed over when it stops). Accepts NULL; idempotent. */
void srv_gate_stop(srv_gate *g);
/* Stop if not stopped, then free. Accepts NULL. */
void srv_gate_free(srv_gate *g);
#endif
