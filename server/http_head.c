/* http_head.c - the strict request-head check (see http_head.h).
 *
 * One pass over the lines. Each line must end in CRLF: a bare LF or CR is
 * refused rather than guessed at, since a server and a proxy that split
 * lines differently is how requests get smuggled. The limits are checked
 * as bytes arrive, so a head that can never be accepted is refused as soon
 * as it is known, not when it ends.
 */
#include "http_head.h"
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static int is_tchar(unsigned char c)
{
    /* RFC 9110 5.6.2 token characters */
    if ((c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z')) return 1;
    return c && strchr("!#$%&'*+-.^_`|~", c) != NULL;
}

static int ieq(const char *a, size_t n, const char *b)
{
    if (strlen(b) != n) return 0;
    for (size_t i = 0; i < n; i++) {
        unsigned char x = (unsigned char)a[i], y = (unsigned char)b[i];
        if (x >= 'A' && x <= 'Z') x = (unsigned char)(x + 32);
        if (y >= 'A' && y <= 'Z') y = (unsigned char)(y + 32);
        if (x != y) return 0;
    }
    return 1;
}

static srv_head_result refuse(srv_head_verdict *v, int status, const char *code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(v->message, sizeof v->message, fmt, ap);
    va_end(ap);
    v->status = status;
    v->code = code;
    return SRV_HEAD_REFUSED;
}

/* The end of the line starting at p: the index of its LF, -1 when not
 * received yet, -2 for a bare CR or LF, -3 for a NUL. */
static long line_end(const char *buf, size_t len, size_t p)
{
    for (size_t i = p; i < len; i++) {
        if (buf[i] == '\n') return (i > p && buf[i - 1] == '\r') ? (long)i : -2;
        if (buf[i] == '\r' && i + 1 < len && buf[i + 1] != '\n') return -2;
        if (buf[i] == 0) return -3;
    }
    return -1;
}

static srv_head_result request_line(const char *s, size_t n, const srv_head_limits *lim, srv_head_verdict *v)
{
    size_t i = 0;
    while (i < n && is_tchar((unsigned char)s[i])) i++;
    if (i == 0 || i >= n || s[i] != ' ')
        return refuse(v, 400, "bad_request", "the request line does not start with a method and one space");
    if (i >= sizeof v->method) return refuse(v, 400, "bad_request", "the method has %zu characters (at most 15)", i);
    memcpy(v->method, s, i);
    v->method[i] = 0;
    size_t t0 = ++i;
    while (i < n && s[i] != ' ') {
        unsigned char c = (unsigned char)s[i];
        if (c <= 0x20 || c >= 0x7f)
            return refuse(v, 400, "bad_request", "the request target has a control, space or non-ASCII byte at offset %zu",
                          i - t0);
        i++;
    }
    size_t tn = i - t0;
    snprintf(v->path, sizeof v->path, "%.*s", (int)(tn < sizeof v->path ? tn : sizeof v->path - 1), s + t0);
    if (tn > lim->max_target)
        return refuse(v, 414, "uri_too_long", "the request target has %zu bytes, more than this server's %zu", tn,
                      lim->max_target);
    if (tn == 0 || s[t0] != '/')
        return refuse(v, 400, "bad_request", "the request target must be a path starting with '/'");
    for (size_t k = t0; k + 2 < t0 + tn; k++)
        if (s[k] == '%' && s[k + 1] == '0' && s[k + 2] == '0')
            return refuse(v, 400, "bad_request", "the request target holds %%00 (a NUL byte) at offset %zu", k - t0);
    if (i >= n || s[i] != ' ') return refuse(v, 400, "bad_request", "the request line has no HTTP version");
    const char *ver = s + i + 1;
    size_t vn = n - i - 1;
    if (vn == 8 && (!memcmp(ver, "HTTP/1.1", 8) || !memcmp(ver, "HTTP/1.0", 8))) return SRV_HEAD_OK;
    if (vn == 8 && !memcmp(ver, "HTTP/", 5) && ver[5] >= '0' && ver[5] <= '9' && ver[6] == '.' && ver[7] >= '0' &&
        ver[7] <= '9')
        return refuse(v, 505, "http_version_not_supported", "HTTP version %.8s is not supported (HTTP/1.0 and 1.1 are)",
                      ver);
    return refuse(v, 400, "bad_request", "the request line does not end in SP HTTP/1.x");
}

srv_head_result srv_head_check(const char *buf, size_t len, const srv_head_limits *limits, srv_head_verdict *v)
{
    srv_head_limits lim = {16384, 8192, 100};
    if (limits) {
        if (limits->max_head) lim.max_head = limits->max_head;
        if (limits->max_target) lim.max_target = limits->max_target;
        if (limits->max_fields) lim.max_fields = limits->max_fields;
    }
    memset(v, 0, sizeof *v);
    size_t p = 0;
    while (p + 1 < len && buf[p] == '\r' && buf[p + 1] == '\n') p += 2; /* RFC 9112 2.2 */
    size_t start = p;
    int line = 0, fields = 0, hosts = 0, lengths = 0, codings = 0, http10 = 0;
    for (;;) {
        long e = line_end(buf, len, p);
        if (e == -3) return refuse(v, 400, "bad_request", "the request head holds a NUL byte");
        if (e == -2) return refuse(v, 400, "bad_request", "line %d of the request head ends in a bare CR or LF", line + 1);
        if (e == -1) {
            if (line == 0) {
                /* the request line so far: refuse an over-long target early */
                const char *sp = memchr(buf + p, ' ', len - p);
                if (sp) {
                    const char *sp2 = memchr(sp + 1, ' ', len - (size_t)(sp + 1 - buf));
                    size_t tn = sp2 ? (size_t)(sp2 - sp - 1) : len - (size_t)(sp + 1 - buf);
                    if (tn > lim.max_target)
                        return refuse(v, 414, "uri_too_long", "the request target has more than this server's %zu bytes",
                                      lim.max_target);
                }
            }
            if (len - start > lim.max_head)
                return refuse(v, 431, "header_too_large", "the request head has more than this server's %zu bytes",
                              lim.max_head);
            return SRV_HEAD_INCOMPLETE;
        }
        size_t end = (size_t)e; /* buf[end] == '\n', buf[end - 1] == '\r' */
        if (end + 1 - start > lim.max_head)
            return refuse(v, 431, "header_too_large", "the request head has more than this server's %zu bytes",
                          lim.max_head);
        const char *s = buf + p;
        size_t n = end - 1 - p;
        line++;
        if (line == 1) {
            srv_head_result r = request_line(s, n, &lim, v);
            if (r != SRV_HEAD_OK) return r;
            http10 = !memcmp(s + n - 3, "1.0", 3);
        } else if (n == 0) {
            break; /* the empty line: the end of the head */
        } else {
            if (s[0] == ' ' || s[0] == '\t')
                return refuse(v, 400, "bad_request", "header line %d is an obsolete line folding", line);
            if (++fields > lim.max_fields)
                return refuse(v, 431, "header_too_large", "the request has more than %d header fields", lim.max_fields);
            size_t k = 0;
            while (k < n && is_tchar((unsigned char)s[k])) k++;
            if (k == 0 || k >= n || s[k] != ':')
                return refuse(v, 400, "bad_request",
                              k < n && (s[k] == ' ' || s[k] == '\t')
                                  ? "header field %d has whitespace before its colon"
                                  : "header line %d is not NAME: VALUE",
                              line - 1);
            size_t a = k + 1, b = n;
            for (size_t c = a; c < n; c++) {
                unsigned char ch = (unsigned char)s[c];
                if ((ch < 0x20 && ch != '\t') || ch == 0x7f)
                    return refuse(v, 400, "bad_request", "header field %d (%.*s) has a control byte in its value",
                                  line - 1, (int)k, s);
            }
            while (a < b && (s[a] == ' ' || s[a] == '\t')) a++;
            while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t')) b--;
            const char *val = s + a;
            size_t vn = b - a;
            if (ieq(s, k, "host")) {
                hosts++;
            } else if (ieq(s, k, "content-length")) {
                if (++lengths > 1)
                    return refuse(v, 400, "bad_request", "Content-Length is given twice (header field %d)", line - 1);
                size_t d = 0;
                while (d < vn && val[d] >= '0' && val[d] <= '9') d++;
                if (vn == 0 || d != vn || vn > 18)
                    return refuse(v, 400, "bad_request", "Content-Length \"%.*s\" is not one decimal number",
                                  (int)(vn > 40 ? 40 : vn), val);
            } else if (ieq(s, k, "transfer-encoding")) {
                if (++codings > 1)
                    return refuse(v, 400, "bad_request", "Transfer-Encoding is given twice (header field %d)", line - 1);
                if (!ieq(val, vn, "chunked"))
                    return refuse(v, 501, "not_implemented",
                                  "Transfer-Encoding \"%.*s\" is not supported (only chunked)", (int)(vn > 40 ? 40 : vn),
                                  val);
            }
        }
        p = end + 1;
    }
    if (lengths && codings)
        return refuse(v, 400, "bad_request", "Content-Length and Transfer-Encoding together (RFC 9112 6.3)");
    if (codings && http10) return refuse(v, 400, "bad_request", "Transfer-Encoding in an HTTP/1.0 request");
    if (!http10 && hosts != 1)
        return refuse(v, 400, "bad_request", hosts ? "Host is given %d times" : "an HTTP/1.1 request needs a Host header",
                      hosts);
    v->head_len = p + 2; /* p is at the empty line's CR */
    return SRV_HEAD_OK;
}
