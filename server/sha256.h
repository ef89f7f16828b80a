/* sha256.h - SHA-256 (FIPS 180-4), for the daemon's two fingerprints: the
 * payload hash behind Idempotency-Key (mesh bytes + canonical spec) and the
 * owner of a job (a hash of the bearer token, so no token is written to the
 * data directory). Not used for anything that needs a MAC or a KDF.
 *
 *   srv_sha256_init(&c); srv_sha256_update(&c, p, n)...; srv_sha256_final(&c, out)
 *   srv_sha256(p, n, out)         one call for one buffer
 *   srv_sha256_hex(digest, hex)   65 bytes: 64 lower-case hex digits and NUL
 */
#ifndef SRV_SHA256_H
#define SRV_SHA256_H
#include <stddef.h>
#include <stdint.h>

typedef struct srv_sha256_ctx {
    uint32_t h[8];
    uint64_t bytes;     /* message length so far */
    uint8_t block[64];  /* pending input, block_len bytes */
    size_t block_len;
} srv_sha256_ctx;

void srv_sha256_init(srv_sha256_ctx *c);
void srv_sha256_update(srv_sha256_ctx *c, const void *data, size_t n);
void srv_sha256_final(srv_sha256_ctx *c, uint8_t out[32]);
void srv_sha256(const void *data, size_t n, uint8_t out[32]);
void srv_sha256_hex(const uint8_t digest[32], char hex[65]);
#endif
