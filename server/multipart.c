/* multipart.c - multipart/form-data parsing (see multipart.h).
 *
 * The body is
 *     [preamble CRLF] --B [LWSP] CRLF part { CRLF --B [LWSP] CRLF part } CRLF --B-- [epilogue]
 * where a part is its header lines, an empty line, and its bytes. Each part
 * ends where the next "CRLF --B" starts (RFC 2046 5.1.1: the boundary must
 * not occur in the data, which the client guarantees by its choice of B).
 */
#include "multipart.h"
#include "util.h"
#include <stdio.h>
#include <string.h>

/* First occurrence of needle in hay, or NULL (memmem is a GNU extension). */
static const char *find(const char *hay, size_t hlen, const char *needle, size_t nlen)
{
    if (nlen == 0 || hlen < nlen) return NULL;
    const char *end = hay + hlen - nlen + 1;
    for (const char *p = hay; p < end;) {
        const char *q = memchr(p, needle[0], (size_t)(end - p));
        if (!q) return NULL;
        if (!memcmp(q, needle, nlen)) return q;
        p = q + 1;
    }
    return NULL;
}

static int is_lws(char c) { return c == ' ' || c == '\t'; }

/* Value of parameter `key` in a header value like `form-data; name="x"`
 * (quoted with backslash escapes, or a bare token). 1 found, 0 not, -1 too long. */
static int header_param(const char *v, size_t vlen, const char *key, char *out, size_t out_len)
{
    size_t klen = strlen(key);
    size_t i = 0;
    /* skip the first token (the disposition type or media type) */
    while (i < vlen && v[i] != ';') i++;
    while (i < vlen) {
        i++; /* past ';' */
        while (i < vlen && is_lws(v[i])) i++;
        size_t ks = i;
        while (i < vlen && v[i] != '=' && v[i] != ';') i++;
        size_t ke = i;
        while (ke > ks && is_lws(v[ke - 1])) ke--;
        int match = (ke - ks == klen) && srv_strncaseeq(v + ks, key, klen);
        if (i >= vlen || v[i] == ';') continue; /* a parameter without value */
        i++; /* past '=' */
        while (i < vlen && is_lws(v[i])) i++;
        size_t o = 0;
        int too_long = 0;
        if (i < vlen && v[i] == '"') {
            i++;
            while (i < vlen && v[i] != '"') {
                if (v[i] == '\\' && i + 1 < vlen) i++;
                if (o + 1 < out_len) { if (match) out[o++] = v[i]; } else too_long = 1;
                i++;
            }
            if (i < vlen) i++; /* closing quote */
            while (i < vlen && v[i] != ';') i++;
        } else {
            while (i < vlen && v[i] != ';') {
                if (!is_lws(v[i])) {
                    if (o + 1 < out_len) { if (match) out[o++] = v[i]; } else too_long = 1;
                }
                i++;
            }
        }
        if (match) {
            out[o] = 0;
            return too_long ? -1 : 1;
        }
    }
    return 0;
}

int srv_multipart_boundary(const char *ct, char *out, size_t out_len)
{
    static const char T[] = "multipart/form-data";
    size_t n = strlen(ct);
    while (n && is_lws(*ct)) { ct++; n--; }
    if (n < sizeof T - 1 || !srv_strncaseeq(ct, T, sizeof T - 1)) return -1;
    char c = ct[sizeof T - 1];
    if (c != ';' && c != ' ' && c != '\t' && c != 0) return -1;
    char b[128];
    if (header_param(ct, n, "boundary", b, sizeof b) != 1) return -1;
    size_t bl = strlen(b);
    if (bl < 1 || bl > 70 || bl + 1 > out_len) return -1;
    memcpy(out, b, bl + 1);
    return 0;
}

/* Parse one part's header block [h, hend) into part. */
static int parse_headers(const char *h, const char *hend, srv_part *part, size_t index, char *msg,
                         size_t msg_len)
{
    int have_disp = 0;
    while (h < hend) {
        const char *eol = find(h, (size_t)(hend - h), "\r\n", 2);
        if (!eol) eol = hend;
        const char *colon = memchr(h, ':', (size_t)(eol - h));
        if (!colon) {
            snprintf(msg, msg_len, "multipart part %zu: a header line without ':'", index);
            return -1;
        }
        const char *v = colon + 1;
        while (v < eol && is_lws(*v)) v++;
        size_t nlen = (size_t)(colon - h), vlen = (size_t)(eol - v);
        if (nlen == 19 && srv_strncaseeq(h, "Content-Disposition", 19)) {
            if (vlen < 9 || !srv_strncaseeq(v, "form-data", 9) || (vlen > 9 && v[9] != ';' && !is_lws(v[9]))) {
                snprintf(msg, msg_len, "multipart part %zu: Content-Disposition is not form-data", index);
                return -1;
            }
            if (header_param(v, vlen, "name", part->name, sizeof part->name) != 1) {
                snprintf(msg, msg_len, "multipart part %zu: Content-Disposition has no (or a too long) name", index);
                return -1;
            }
            if (header_param(v, vlen, "filename", part->filename, sizeof part->filename) < 0) {
                snprintf(msg, msg_len, "multipart part %zu: file name too long", index);
                return -1;
            }
            have_disp = 1;
        } else if (nlen == 12 && srv_strncaseeq(h, "Content-Type", 12)) {
            while (vlen && is_lws(v[vlen - 1])) vlen--;
            if (vlen >= sizeof part->content_type) {
                snprintf(msg, msg_len, "multipart part %zu: Content-Type too long", index);
                return -1;
            }
            memcpy(part->content_type, v, vlen);
            part->content_type[vlen] = 0;
        }
        h = eol + 2;
    }
    if (!have_disp) {
        snprintf(msg, msg_len, "multipart part %zu has no Content-Disposition", index);
        return -1;
    }
    return 0;
}

int srv_multipart_parse(const char *boundary, const char *body, size_t len, srv_part *parts,
                        size_t max_parts, size_t *n, char *msg, size_t msg_len)
{
    char delim[80];
    size_t bl = strlen(boundary);
    *n = 0;
    if (bl < 1 || bl > 70) {
        snprintf(msg, msg_len, "multipart boundary must have 1 to 70 characters");
        return -1;
    }
    delim[0] = '\r'; delim[1] = '\n'; delim[2] = '-'; delim[3] = '-';
    memcpy(delim + 4, boundary, bl);
    size_t dl = bl + 4; /* "\r\n--B" */
    const char *end = body + len, *p;
    if (len >= dl - 2 && !memcmp(body, delim + 2, dl - 2)) {
        p = body + dl - 2;
    } else {
        const char *q = find(body, len, delim, dl);
        if (!q) {
            snprintf(msg, msg_len, "multipart body has no boundary line \"--%s\"", boundary);
            return -1;
        }
        p = q + dl;
    }
    for (;;) {
        /* p is just past a delimiter */
        if (end - p >= 2 && p[0] == '-' && p[1] == '-') return 0; /* closing delimiter */
        while (p < end && is_lws(*p)) p++;
        if (end - p < 2 || p[0] != '\r' || p[1] != '\n') {
            snprintf(msg, msg_len, "multipart boundary line %zu does not end in CRLF", *n + 1);
            return -1;
        }
        p += 2;
        if (*n == max_parts) {
            snprintf(msg, msg_len, "multipart body has more than %zu parts", max_parts);
            return -1;
        }
        srv_part *part = &parts[*n];
        memset(part, 0, sizeof *part);
        const char *hend;
        if (end - p >= 2 && p[0] == '\r' && p[1] == '\n') {
            hend = p; /* no headers */
        } else {
            hend = find(p, (size_t)(end - p), "\r\n\r\n", 4);
            if (!hend) {
                snprintf(msg, msg_len, "multipart part %zu: headers do not end", *n + 1);
                return -1;
            }
        }
        if (parse_headers(p, hend, part, *n + 1, msg, msg_len) != 0) return -1;
        const char *data = hend + (hend == p ? 2 : 4);
        const char *next = find(data, (size_t)(end - data), delim, dl);
        if (!next) {
            snprintf(msg, msg_len, "multipart part %zu (\"%s\") is not closed by a boundary line",
                     *n + 1, part->name);
            return -1;
        }
        part->data = data;
        part->len = (size_t)(next - data);
        (*n)++;
        p = next + dl;
    }
}

const srv_part *srv_multipart_find(const srv_part *parts, size_t n, const char *name)
{
    for (size_t i = 0; i < n; i++)
        if (!strcmp(parts[i].name, name)) return &parts[i];
    return NULL;
}

size_t srv_multipart_count(const srv_part *parts, size_t n, const char *name)
{
    size_t k = 0;
    for (size_t i = 0; i < n; i++)
        if (!strcmp(parts[i].name, name)) k++;
    return k;
}
