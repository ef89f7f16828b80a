/* fuzz_multipart.c - libFuzzer harness for the daemon's multipart/form-data
 * reader (server/multipart.c): srv_multipart_boundary on a Content-Type
 * value and srv_multipart_parse on a body.
 *
 * Input: the Content-Type value up to the first '\n', then the body (an
 * input without '\n' is all Content-Type and an empty body). When the
 * Content-Type gives no boundary the body is still parsed, with the
 * boundary "XyZ", so that the body parser is reached from any input.
 *
 * Besides memory safety it checks the reader's promises; a broken one
 * traps, which libFuzzer reports as a crash:
 *  - a boundary it accepts has 1 to 70 characters and fits its buffer;
 *  - parse gives 0 (with at most max parts) or -1 with a message;
 *  - every part's bytes lie inside the body, after the previous part's,
 *    and never contain the delimiter "\r\n--B" (a part ends at the first
 *    one: RFC 2046 5.1.1), names and types are NUL-terminated in their
 *    fields;
 *  - srv_multipart_find finds the first part of a name and
 *    srv_multipart_count agrees with it (the duplicate-part check of
 *    POST /v1/jobs relies on the count).
 *
 * Build with -DCM_FUZZ=ON (clang), or by hand:
 *   clang -g -O1 -fsanitize=fuzzer,address,undefined -D_DEFAULT_SOURCE -Icore \
 *     tests/fuzz/fuzz_multipart.c -o fuzz_multipart
 * Replay the seeds: ./fuzz_multipart -runs=1 tests/fuzz/corpus/multipart
 * (tests/unit/test_fuzz_corpus.c replays them under ctest too).
 */
#include "../../server/multipart.c"
#include "../../server/util.c"
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define FUZZ_MAX_PARTS 8

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Nonzero when field (of size n) holds a NUL. */
static int terminated(const char *field, size_t n) { return memchr(field, 0, n) != NULL; }

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *in = (const char *)data;
    const char *nl = memchr(in, '\n', size);
    size_t ct_len = nl ? (size_t)(nl - in) : size;
    char *ct = malloc(ct_len + 1);
    if (!ct) return 0;
    memcpy(ct, in, ct_len);
    ct[ct_len] = 0;
    /* an exactly-sized copy of the body, so that reading past it is caught */
    size_t len = nl ? size - ct_len - 1 : 0;
    char *body = malloc(len ? len : 1);
    if (!body) {
        free(ct);
        return 0;
    }
    if (len) memcpy(body, nl + 1, len);

    char boundary[80];
    memset(boundary, 'x', sizeof boundary);
    if (srv_multipart_boundary(ct, boundary, sizeof boundary) == 0) {
        if (!terminated(boundary, sizeof boundary)) __builtin_trap();
        size_t bl = strlen(boundary);
        if (bl < 1 || bl > 70) __builtin_trap();
    } else {
        memcpy(boundary, "XyZ", 4);
    }
    /* a buffer too small for the boundary is refused, never overrun */
    char tiny[4];
    if (srv_multipart_boundary(ct, tiny, sizeof tiny) == 0 && strlen(tiny) > 3) __builtin_trap();

    srv_part parts[FUZZ_MAX_PARTS];
    size_t n = 12345;
    char msg[256] = "";
    int rc = srv_multipart_parse(boundary, body, len, parts, FUZZ_MAX_PARTS, &n, msg, sizeof msg);
    if (rc == 0) {
        if (n > FUZZ_MAX_PARTS) __builtin_trap();
        char delim[80];
        size_t bl = strlen(boundary);
        memcpy(delim, "\r\n--", 4);
        memcpy(delim + 4, boundary, bl);
        const char *prev_end = body;
        for (size_t i = 0; i < n; i++) {
            const srv_part *p = &parts[i];
            if (p->data < prev_end || p->len > len || p->data + p->len > body + len) __builtin_trap();
            if (find(p->data, p->len, delim, bl + 4) != NULL) __builtin_trap();
            if (!terminated(p->name, sizeof p->name) || !terminated(p->filename, sizeof p->filename) ||
                !terminated(p->content_type, sizeof p->content_type))
                __builtin_trap();
            prev_end = p->data + p->len;
            const srv_part *first = srv_multipart_find(parts, n, p->name);
            if (!first || first > p || strcmp(first->name, p->name)) __builtin_trap();
            size_t k = srv_multipart_count(parts, n, p->name);
            if (k < 1 || k > n) __builtin_trap();
            if ((k > 1) != (first != p || srv_multipart_find(parts + i + 1, n - i - 1, p->name) != NULL))
                __builtin_trap();
        }
    } else {
        if (rc != -1 || msg[0] == 0 || !terminated(msg, sizeof msg)) __builtin_trap();
    }
    free(body);
    free(ct);
    return 0;
}
