/* util.h - small helpers the daemon's files share: clocks, RFC 3339 time
 * stamps, random job ids, a growable byte buffer and a non-cryptographic
 * hash for ETags.
 *
 * Job ids are 128 bits from getrandom(2) written as 32 lower-case hex
 * digits: unguessable (a job is visible to whoever knows its id when the
 * server runs without tokens) and safe as a file name. */
#ifndef SRV_UTIL_H
#define SRV_UTIL_H
#include "circlemap.h"
#include <stddef.h>
#include <stdint.h>

#define SRV_ID_LEN 32 /* hex digits of a job id */

/* Wall clock (CLOCK_REALTIME), microseconds since 1970: job time stamps. */
int64_t srv_now_us(void);
/* Monotonic clock (CLOCK_MONOTONIC), microseconds: durations and deadlines. */
int64_t srv_mono_us(void);

/* "2025-12-14T13:59:00.123Z" (RFC 3339, UTC, milliseconds) into out. */
void srv_rfc3339(int64_t us, char out[32]);

/* n random bytes from getrandom(2); 0 ok, -1 if the kernel gave none. */
int srv_random_bytes(void *buf, size_t n);

/* A new job id (SRV_ID_LEN hex digits and NUL); 0 ok, -1 no randomness. */
int srv_new_job_id(char out[SRV_ID_LEN + 1]);

/* Nonzero when s is exactly SRV_ID_LEN lower-case hex digits. */
int srv_valid_job_id(const char *s);

/* Lower-case hex of n bytes into out (2 n + 1 bytes). */
void srv_hex(const uint8_t *in, size_t n, char *out);

/* FNV-1a, 64 bits: the ETag of a status document (not a security hash). */
uint64_t srv_fnv1a64(const void *data, size_t n);

/* A growable byte buffer; data is NUL-terminated while len < cap. */
typedef struct srv_buf {
    char *data;
    size_t len, cap;
} srv_buf;

/* Append n bytes; 0 ok, -1 on allocation failure (buffer unchanged). */
int srv_buf_append(srv_buf *b, const void *p, size_t n);
/* Append printf-formatted text; 0 ok, -1 on allocation failure. */
int srv_buf_printf(srv_buf *b, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void srv_buf_free(srv_buf *b);

/* Case-insensitive ASCII comparison of the first n bytes / whole strings. */
int srv_strncaseeq(const char *a, const char *b, size_t n);
int srv_strcaseeq(const char *a, const char *b);
/* The status for a failed system call's errno: a full device or quota
 * (ENOSPC, EDQUOT) is CM_ERR_NO_SPACE, the one a caller may wait out (the
 * daemon answers 507 and retries results later), anything else CM_ERR_IO. */
cm_status srv_status_for_errno(int e);
#endif
