/* redis_conn.h - the daemon's connections to Redis: the URL, a small pool
 * of blocking hiredis connections shared by every thread, reconnection with
 * backoff, AUTH from a file, and timeouts on connecting and on every
 * command, so that a Redis that is down, slow or refusing writes gives a
 * clear error in bounded time and never a hang.
 *
 * Why a pool and not a connection per thread: the HTTP layer starts
 * handler threads of its own (http.c runs slow handlers off the loops), so
 * the set of threads is not known up front; a pool of a few connections,
 * each used by one thread at a time, serves them all, and a request that
 * finds every connection busy waits at most the command timeout.
 *
 * Reconnection: a connection that fails (I/O error, EOF, timeout) is
 * dropped and made again on its next use. After a failed connect, every
 * use fails at once (without touching the network) until the backoff has
 * passed: 100 ms, doubling to at most 5 s, back to 100 ms on success. So
 * a Redis that is down costs each request microseconds, not a connect
 * timeout, and the daemon tries again a few times a second at most.
 *
 * Errors: a Redis that cannot be reached, answers late, or refuses the
 * command for a reason that may pass (OOM over maxmemory, READONLY
 * replica, LOADING, MASTERDOWN, BUSY script, NOAUTH/WRONGPASS, MISCONF) is
 * CM_ERR_IO marked unavailable (srv_store_mark_unavailable, store.h), which
 * the daemon answers with 503 store_unavailable and Retry-After; any other
 * error reply (a wrong type: a bug or a foreign key) is plain CM_ERR_IO.
 * Messages name the command's first word and the server's reply; they
 * never contain the password or the values sent.
 *
 * TLS: Debian 12's hiredis (0.14.1) is built without TLS support, so a
 * rediss:// URL is refused with an error saying so (a TLS tunnel such as
 * stunnel, or a private network, is the way until then).
 */
#ifndef SRV_REDIS_CONN_H
#define SRV_REDIS_CONN_H
#include "circlemap.h"
#include <hiredis/hiredis.h>
#include <stddef.h>

typedef struct srv_redis_url {
    char host[256]; /* a name, an IPv4 address, or an IPv6 address without its brackets */
    int port;       /* 6379 when the URL gives none */
    int db;         /* the database SELECTed on every connection, 0 when none */
} srv_redis_url;

/* Parse redis://HOST[:PORT][/DB] (HOST may be [IPv6]). Refused with
 * CM_ERR_BAD_OPTION and a message naming the reason: another scheme,
 * rediss:// (no TLS in this hiredis), a user or password in the URL (the
 * password comes from --redis-password-file), a port outside 1-65535, a
 * database outside 0-15... (any whole number >= 0 is accepted: the server
 * says how many it has), a query or anything after the database. */
cm_status srv_redis_url_parse(const char *url, srv_redis_url *out, cm_error *err);

typedef struct srv_redis srv_redis;

/* A pool of `pool` connections (>= 1) to url, none made yet (the first
 * command connects). password: NULL or "" for none; copied, and wiped from
 * memory at free. timeout_s (> 0) bounds connecting and each command.
 * Caller frees with srv_redis_free; *out NULL on failure. */
cm_status srv_redis_create(const srv_redis_url *url, const char *password, double timeout_s, int pool,
                           srv_redis **out, cm_error *err);
void srv_redis_free(srv_redis *r); /* accepts NULL */

/* Read a password file: its first line without the line end (a file made
 * with echo works). *out malloc'd (caller wipes and frees); an empty file or
 * one that cannot be read is CM_ERR_BAD_OPTION naming the path, never the
 * content. */
cm_status srv_redis_read_password(const char *path, char **out, cm_error *err);

/* Run one command (argv[i] of lens[i] bytes) on a pooled connection and
 * return its reply in *reply (caller frees with freeReplyObject; NULL on
 * failure). An error reply is a failure (see above). A command that failed
 * on a reused connection because the connection had been closed (Redis
 * restarted) is sent once more on a fresh one when `retry` is nonzero:
 * pass it only for commands that may safely run twice. */
cm_status srv_redis_command(srv_redis *r, int argc, const char **argv, const size_t *lens, int retry,
                            redisReply **reply, cm_error *err);
/* EVAL script with nkeys keys and nargs arguments (lens: their lengths,
 * NULL: strlen), through srv_redis_command (retry, reply as there); at most
 * 16 keys and arguments together. */
cm_status srv_redis_eval(srv_redis *r, const char *script, int nkeys, const char **keys, int nargs,
                         const char **args, const size_t *lens, int retry, redisReply **reply, cm_error *err);

/* The same with NUL-terminated arguments (no binary data). */
cm_status srv_redis_commandv(srv_redis *r, int retry, redisReply **reply, cm_error *err, int argc, ...);

/* "HOST:PORT/DB" for logs (no password). */
const char *srv_redis_where(const srv_redis *r);
#endif
