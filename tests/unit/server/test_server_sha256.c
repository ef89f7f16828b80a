/* test_server_sha256.c - server/sha256.c against the FIPS 180-4 / NIST
 * example digests, and incremental hashing in odd pieces against one call. */
#include "../../../server/sha256.c"
#include "testlib.h"
#include <stdlib.h>
#include <string.h>

static void hex_of(const void *p, size_t n, char hex[65])
{
    uint8_t d[32];
    srv_sha256(p, n, d);
    srv_sha256_hex(d, hex);
}

int main(void)
{
    char hex[65];
    hex_of("", 0, hex);
    CHECK(!strcmp(hex, "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"));
    hex_of("abc", 3, hex);
    CHECK(!strcmp(hex, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"));
    const char *two = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"; /* 448 bits: padding spills */
    hex_of(two, strlen(two), hex);
    CHECK(!strcmp(hex, "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"));

    /* one million 'a' (NIST), fed in pieces of 1..97 bytes */
    size_t n = 1000000;
    char *a = malloc(n);
    CHECK(a != NULL);
    if (!a) return cm_test_finish("test_server_sha256");
    memset(a, 'a', n);
    hex_of(a, n, hex);
    CHECK(!strcmp(hex, "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0"));
    srv_sha256_ctx c;
    srv_sha256_init(&c);
    size_t off = 0, step = 1;
    while (off < n) {
        size_t k = step < n - off ? step : n - off;
        srv_sha256_update(&c, a + off, k);
        off += k;
        step = step % 97 + 1;
    }
    uint8_t d[32];
    char hex2[65];
    srv_sha256_final(&c, d);
    srv_sha256_hex(d, hex2);
    CHECK(!strcmp(hex, hex2));
    /* every length around the 55/56/64-byte padding boundaries: pieces = one call */
    for (size_t len = 50; len <= 130; len++) {
        hex_of(a, len, hex);
        srv_sha256_init(&c);
        srv_sha256_update(&c, a, len / 3);
        srv_sha256_update(&c, a + len / 3, len - len / 3);
        srv_sha256_final(&c, d);
        srv_sha256_hex(d, hex2);
        CHECK(!strcmp(hex, hex2));
    }
    free(a);
    return cm_test_finish("test_server_sha256");
}
