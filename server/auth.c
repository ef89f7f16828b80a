/* auth.c - bearer tokens from a file (see auth.h). Only fingerprints are
 * kept in memory after loading. */
#include "auth.h"
#include "circlemap_error.h"
#include "sha256.h"
#include "util.h"
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct srv_tokens {
    int n;
    uint8_t (*fp)[32];
};

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

cm_status srv_tokens_load(const char *path, srv_tokens **out, cm_error *err)
{
    *out = NULL;
    FILE *f = fopen(path, "r");
    if (!f) return cm_fail(err, CM_ERR_IO, 0, -1, "cannot read the token file %s: %s", path, strerror(errno));
    srv_tokens *t = calloc(1, sizeof *t);
    if (!t) {
        fclose(f);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory reading %s", path);
    }
    char line[4096];
    int cap = 0;
    int64_t lineno = 0;
    while (fgets(line, sizeof line, f)) {
        lineno++;
        char *s = line, *e = line + strlen(line);
        while (s < e && is_space(*s)) s++;
        while (e > s && is_space(e[-1])) e--;
        if (s == e || *s == '#') continue;
        for (char *p = s; p < e; p++)
            if (is_space(*p)) {
                fclose(f);
                srv_tokens_free(t);
                return cm_fail(err, CM_ERR_PARSE, lineno, -1, "%s line %lld: a token must not contain white space",
                               path, (long long)lineno);
            }
        if (t->n == cap) {
            cap = cap ? 2 * cap : 8;
            void *g = realloc(t->fp, (size_t)cap * sizeof *t->fp);
            if (!g) {
                fclose(f);
                srv_tokens_free(t);
                return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory reading %s", path);
            }
            t->fp = g;
        }
        srv_sha256(s, (size_t)(e - s), t->fp[t->n++]);
    }
    fclose(f);
    if (t->n == 0) {
        srv_tokens_free(t);
        return cm_fail(err, CM_ERR_EMPTY, 0, -1, "the token file %s holds no token", path);
    }
    *out = t;
    return CM_OK;
}

void srv_tokens_free(srv_tokens *t)
{
    if (!t) return;
    free(t->fp);
    free(t);
}

int srv_tokens_count(const srv_tokens *t) { return t ? t->n : 0; }

int srv_tokens_check(const srv_tokens *t, const char *auth, char owner[65])
{
    owner[0] = 0;
    if (!t || !auth) return 0;
    while (*auth == ' ') auth++;
    if (!srv_strncaseeq(auth, "Bearer ", 7)) return 0;
    const char *tok = auth + 7;
    while (*tok == ' ') tok++;
    size_t n = strlen(tok);
    while (n && is_space(tok[n - 1])) n--;
    if (n == 0) return 0;
    uint8_t fp[32];
    srv_sha256(tok, n, fp);
    int found = -1;
    for (int i = 0; i < t->n; i++) {
        uint8_t diff = 0;
        for (int k = 0; k < 32; k++) diff |= (uint8_t)(fp[k] ^ t->fp[i][k]);
        if (diff == 0) found = i;
    }
    if (found < 0) return 0;
    srv_sha256_hex(fp, owner);
    return 1;
}
