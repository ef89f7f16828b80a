/* spool.h - request bodies written to disk as they arrive, and the cap on
 * upload bytes in flight.
 *
 * An upload is never held whole in memory while it arrives: its chunks go
 * through a 64 KiB buffer into an anonymous file (O_TMPFILE, or a file
 * unlinked at once) in the data directory's tmp/ folder, so nothing is left
 * behind by a crash. When the body is complete it is mapped read-only
 * (mmap) for the handler; the pages are the file's, so the kernel can drop
 * them under memory pressure.
 *
 * The in-flight counter holds the bytes of every upload between its first
 * byte and the end of its request (the declared Content-Length when there
 * is one, else the bytes received so far); a new upload that would take it
 * past the cap is refused (503 uploads_in_flight with Retry-After).
 */
#ifndef SRV_SPOOL_H
#define SRV_SPOOL_H
#include "circlemap.h"
#include <stdint.h>
#include <stddef.h>

typedef struct srv_spool srv_spool;

/* A new empty spool file in dir (which must exist). *out freed with
 * srv_spool_free. Errors: CM_ERR_NO_SPACE (the disk or quota is full),
 * CM_ERR_IO (message names dir and the system error), CM_ERR_NOMEM. The
 * same for srv_spool_write and srv_spool_map. */
cm_status srv_spool_open(const char *dir, srv_spool **out, cm_error *err);
/* Append n bytes. On failure the spool is unusable (free it). */
cm_status srv_spool_write(srv_spool *s, const void *data, size_t n, cm_error *err);
/* Flush and map the whole body read-only: *data valid until srv_spool_free
 * (an empty body maps to "" with *len 0). */
cm_status srv_spool_map(srv_spool *s, const char **data, size_t *len, cm_error *err);
/* Bytes written so far. */
uint64_t srv_spool_size(const srv_spool *s);
void srv_spool_free(srv_spool *s); /* unmaps, closes (the file goes with it); accepts NULL */

/* The in-flight counter. cap <= 0: no cap. NULL when out of memory. */
typedef struct srv_inflight srv_inflight;
srv_inflight *srv_inflight_create(int64_t cap);
void srv_inflight_free(srv_inflight *f); /* accepts NULL */
/* Take n bytes: 0, or -1 (nothing taken) when the cap would be passed. */
int srv_inflight_take(srv_inflight *f, int64_t n);
void srv_inflight_give(srv_inflight *f, int64_t n);
int64_t srv_inflight_bytes(const srv_inflight *f);
int64_t srv_inflight_cap(const srv_inflight *f);
#endif
