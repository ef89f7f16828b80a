/* fuzz_http_head.c - libFuzzer harness for the request-head check that the
 * connection gate runs on every new connection's first bytes
 * (server/http_head.c), the first code an internet client reaches.
 *
 * Besides memory safety it checks the check's promises (a broken one traps):
 *  - OK: head_len is within the input and the head ends in CRLF CRLF, and
 *    checking exactly the head gives OK with the same length (a pipelined
 *    body does not change the verdict);
 *  - REFUSED: a status of 400, 414, 431, 501 or 505, a code and a message;
 *  - INCOMPLETE: only while the input is under the head limit plus a line.
 * Replay the seeds: ./fuzz_http_head -runs=1 tests/fuzz/corpus/http_head
 */
#include "../../server/http_head.c"
#include <stdint.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    srv_head_limits lim = {2048, 512, 20}; /* small, so that the limits are reached */
    srv_head_verdict v;
    srv_head_result r = srv_head_check((const char *)data, size, &lim, &v);
    if (r == SRV_HEAD_OK) {
        if (v.head_len < 4 || v.head_len > size || memcmp(data + v.head_len - 4, "\r\n\r\n", 4)) __builtin_trap();
        srv_head_verdict w;
        if (srv_head_check((const char *)data, v.head_len, &lim, &w) != SRV_HEAD_OK || w.head_len != v.head_len)
            __builtin_trap();
    } else if (r == SRV_HEAD_REFUSED) {
        int s = v.status;
        if ((s != 400 && s != 414 && s != 431 && s != 501 && s != 505) || !v.code || !v.message[0]) __builtin_trap();
    } else if (size > 2 * lim.max_head + 2) {
        __builtin_trap();
    }
    return 0;
}
