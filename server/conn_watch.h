/* conn_watch.h - deadlines for connections the HTTP library holds: the
 * request head (--header-timeout) of every request after the first (the
 * gate checks the first; with TLS the gate is not used and this covers all
 * of them), the upload rate (--min-upload-rate over a window), and a
 * kept-alive connection that starts a request and never ends its head.
 *
 * libmicrohttpd 0.9.75 has only an idle timeout, which every byte resets,
 * so a client sending a byte now and then holds a connection for ever.
 * The watcher's thread looks at every connection four times a second and
 * shuts down (shutdown(2), SHUT_RDWR: the library then sees the connection
 * end and closes it itself) those past their deadline. Before shutting a
 * socket down it checks that the descriptor still belongs to the same peer,
 * so a descriptor number reused by a new connection is never touched.
 */
#ifndef SRV_CONN_WATCH_H
#define SRV_CONN_WATCH_H
#include <stddef.h>

typedef struct srv_watch srv_watch;
typedef struct srv_watch_conn srv_watch_conn;

typedef struct srv_watch_config {
    double header_timeout;   /* seconds for a request head */
    double idle_timeout;     /* the library's idle timeout (seconds) */
    double min_rate;         /* bytes/s an upload must average over each window; 0: none */
    double window;           /* seconds of that window */
    /* a connection shut down: why ("head", "upload_rate", "idle"), for the log; may be NULL */
    void (*closed)(void *user, const char *why, double seconds, size_t bytes);
    void *user;
} srv_watch_config;

/* NULL when out of memory or no thread could start. */
srv_watch *srv_watch_create(const srv_watch_config *cfg);
void srv_watch_free(srv_watch *w); /* joins the thread; accepts NULL */

/* A new connection on socket fd: its first head is due within the header
 * timeout. NULL when out of memory (the connection is then not watched). */
srv_watch_conn *srv_watch_add(srv_watch *w, int fd);
/* The connection has ended: forget it (c is freed). Accepts NULL. */
void srv_watch_remove(srv_watch *w, srv_watch_conn *c);

/* Phases of the connection's current request (all accept NULL). */
void srv_watch_head(srv_watch_conn *c);      /* a request line arrived: head due */
void srv_watch_body(srv_watch_conn *c);      /* head done, body arriving: rate applies */
void srv_watch_bytes(srv_watch_conn *c, size_t n); /* n body bytes arrived */
void srv_watch_handling(srv_watch_conn *c);  /* the server is working or answering: no deadline */
void srv_watch_idle(srv_watch_conn *c);      /* answered; kept alive for the next request */
#endif
