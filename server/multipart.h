/* multipart.h - multipart/form-data (RFC 7578 on RFC 2046 section 5.1) of
 * an upload that is already in memory: the parts' names, file names,
 * content types and byte ranges, without copying the data.
 *
 *   srv_multipart_boundary(content_type, buf, n)  the boundary parameter
 *   srv_multipart_parse(boundary, body, len, parts, max, &n, msg, msg_len)
 *   srv_multipart_find(parts, n, name), srv_multipart_count(parts, n, name)
 *
 * The parser is strict where ambiguity could hide data (every delimiter
 * line must end in CRLF, the closing delimiter must be present, a part
 * needs a Content-Disposition of form-data with a name) and lenient where
 * clients differ harmlessly (preamble and epilogue, header name case,
 * quoted or bare parameter values, linear white space after a delimiter).
 */
#ifndef SRV_MULTIPART_H
#define SRV_MULTIPART_H
#include <stddef.h>

typedef struct srv_part {
    char name[64];          /* the form field name */
    char filename[256];     /* "" when none */
    char content_type[128]; /* "" when none (RFC 7578: text/plain) */
    const char *data;       /* into the body passed to srv_multipart_parse */
    size_t len;
} srv_part;

/* Copy the boundary parameter of a "multipart/form-data; boundary=..."
 * Content-Type into out. 0 ok, -1 when it is not multipart/form-data or
 * has no valid boundary (1 to 70 characters). */
int srv_multipart_boundary(const char *content_type, char *out, size_t out_len);

/* Split body into at most max_parts parts. 0 ok (*n parts), -1 malformed
 * (a message for a 400 in msg). */
int srv_multipart_parse(const char *boundary, const char *body, size_t len, srv_part *parts,
                        size_t max_parts, size_t *n, char *msg, size_t msg_len);

/* The first part named name, or NULL. */
const srv_part *srv_multipart_find(const srv_part *parts, size_t n, const char *name);

/* How many parts are named name. RFC 7578 (section 4.3) lets a form send
 * several parts under one name; a caller that takes one value per name
 * checks this is at most 1, so that a second value is refused instead of
 * silently ignored (which one "wins" would be a guess). */
size_t srv_multipart_count(const srv_part *parts, size_t n, const char *name);
#endif
