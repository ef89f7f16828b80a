/* http_head.h - the strict check of an HTTP/1.1 request head (request line
 * and header fields, RFC 9112), made on the raw bytes before
 * libmicrohttpd sees them (conn_gate.c peeks them off the socket).
 *
 * Why here and not in libmicrohttpd: libmicrohttpd 0.9.75 answers a
 * malformed request line, an over-long URI or head and an unknown HTTP
 * version with HTML bodies of its own, and it takes the first of two
 * conflicting Content-Length headers (request smuggling). A head that
 * passes this check is one libmicrohttpd parses without an error of its
 * own, and every refusal here becomes a problem+json response with a code.
 *
 * Pure: no I/O, no allocation; the fuzz harness (tests/fuzz/fuzz_http_head.c)
 * and test_server_http_head drive it directly.
 */
#ifndef SRV_HTTP_HEAD_H
#define SRV_HTTP_HEAD_H
#include <stddef.h>

typedef struct srv_head_limits {
    size_t max_head;     /* bytes of request line + fields + the empty line; 0: 16384 */
    size_t max_target;   /* bytes of the request target; 0: 8192 */
    int max_fields;      /* header fields; 0: 100 */
} srv_head_limits;

typedef enum srv_head_result {
    SRV_HEAD_INCOMPLETE = 0, /* no end of head yet and under the limits: read more */
    SRV_HEAD_OK = 1,         /* a complete, acceptable head of head_len bytes */
    SRV_HEAD_REFUSED = -1    /* refused: status, code and message say why */
} srv_head_result;

typedef struct srv_head_verdict {
    size_t head_len;      /* OK: bytes up to and including the empty line */
    int status;           /* REFUSED: 400, 414, 431, 501 or 505 */
    const char *code;     /* REFUSED: problem code (static string) */
    char message[200];    /* REFUSED: what is wrong and where */
    char method[16];      /* OK or REFUSED after the request line parsed: the method */
    char path[128];       /* as far as known: the target, cut at 127 bytes (for logs) */
} srv_head_verdict;

/* Check the first len bytes received on a connection (they may hold more
 * than the head: a pipelined body). Leading empty lines are skipped
 * (RFC 9112 2.2). Refused: a request line that is not METHOD SP TARGET SP
 * HTTP/1.x CRLF (400; another HTTP version 505), a target over the limit
 * (414) or not in origin form or with a %00 (400), a head over the limit
 * or with too many fields (431), a bare LF or CR, a NUL, a field without
 * a colon, whitespace before the colon or an obsolete line folding (400),
 * HTTP/1.1 without exactly one Host (400), two Content-Length fields, one
 * that is not a single decimal number, Content-Length together with
 * Transfer-Encoding, Transfer-Encoding in HTTP/1.0 (400), a transfer coding
 * other than "chunked" (501). lim may be NULL (the defaults). */
srv_head_result srv_head_check(const char *buf, size_t len, const srv_head_limits *lim, srv_head_verdict *out);

#endif
