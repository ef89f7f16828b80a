/* auth.h - optional bearer tokens (--token-file): one token per line
 * (blank lines and lines starting with '#' ignored, surrounding white space
 * trimmed). When tokens are loaded, every request except the probes and
 * the OpenAPI document needs "Authorization: Bearer <token>"; a job belongs
 * to the token that created it, identified by the token's SHA-256
 * fingerprint (what the job record stores, never the token itself), and is
 * invisible (404) to any other token.
 */
#ifndef SRV_AUTH_H
#define SRV_AUTH_H
#include "circlemap.h"

typedef struct srv_tokens srv_tokens;

/* Read the token file; CM_ERR_IO if unreadable, CM_ERR_EMPTY if it holds no
 * token. Caller frees with srv_tokens_free. */
cm_status srv_tokens_load(const char *path, srv_tokens **out, cm_error *err);
void srv_tokens_free(srv_tokens *t); /* accepts NULL */
int srv_tokens_count(const srv_tokens *t);

/* Check an Authorization header value (may be NULL). 1 and owner (64 hex
 * digits) when it is "Bearer <known token>", else 0. The comparison is over
 * fingerprints in constant time, so response times do not leak tokens. */
int srv_tokens_check(const srv_tokens *t, const char *authorization, char owner[65]);
#endif
