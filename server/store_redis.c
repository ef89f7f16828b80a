/* store_redis.c - the job store on Redis (see store.h), so that several
 * daemons can share one store.
 *
 * Keys (P = the key prefix, "cm:" unless the options say otherwise):
 *   P jobs                          a set of the ids that have a record
 *   P job:<id>:record               the record (a string)
 *   P job:<id>:blobs                a hash: blob name -> "<gen>:<chunks>:<bytes>"
 *   P job:<id>:chunk:<name>:<gen>:<k> chunk k of the blob's version gen
 *
 * A blob is cut into chunks of at most chunk_bytes (4 MiB by default), so
 * that no one value comes near Redis's 512 MB string limit and no one
 * command moves more than a few MiB (a 256 MiB upload is 64 commands, each
 * well within the command timeout). Every put writes a new version under
 * a fresh random gen: the chunks but the last with SET, then one Lua script
 * (atomic in Redis) writes the last chunk, points the hash at the new
 * version and deletes the old version's chunks. A reader reads the hash,
 * then the chunks of the version it names; a version's chunks never change
 * once written, so a reader that finds them all has the blob whole, and
 * one that finds a chunk gone (a put replaced the version meanwhile) reads
 * again. put_record, delete_blob and delete_job are one script each, so
 * readers see every one of them whole or not at all.
 *
 * A job's blobs written before its first record (the upload, during a
 * submission) carry an expiry of ORPHAN_MS, which put_record removes: a
 * daemon that dies during a submission leaves nothing behind for long,
 * without the clean-up on open of store_fs.c, which a shared store cannot
 * do (another daemon may be in the middle of a submission). So does a
 * chunk written before its version's script ran (a put cut short).
 *
 * Durability: a put returns once Redis has acknowledged the script, which
 * survives a crash of Redis only with appendonly yes and appendfsync
 * always; srv_store_redis_open reports what the server is set to (with
 * everysec the last second of acknowledged writes may be lost, without
 * persistence everything since the last snapshot).
 *
 * The scripts name keys they build from their arguments, which a
 * standalone Redis (or one with replicas) allows and Redis Cluster does
 * not: Cluster is not supported.
 */
#include "store.h"
#include "circlemap_error.h"
#include "redis_conn.h"
#include "store_redis.h"
#include "util.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_CHUNK (4u << 20)
#define ORPHAN_MS "3600000"
#define READ_TRIES 5

typedef struct redis_store {
    srv_redis *r;
    char prefix[64];
    size_t chunk;
    char ttl_ms[24]; /* expire_final's ms ("0": none) */
} redis_store;

/* the old version's chunks, deleted (KEYS[1] the hash, ARGV base of the
 * chunk keys and the name) */
#define LUA_PARSE "local function parse(v) local g, n = string.match(v, '^(%x+):(%d+):') return g, tonumber(n) end\n"

/* A fenced write (ARGV[n] a token, not "0") goes on only while the job's
 * fence key (KEYS[m]) still holds that token (job_queue.h). */
#define LUA_FENCE(k, a) \
    "if ARGV[" a "] ~= '0' and redis.call('GET', KEYS[" k "]) ~= ARGV[" a "] then\n" \
    "  return redis.error_reply('FENCED a newer claim of the job exists') end\n"

/* KEYS: hash, record, last chunk, fence. ARGV: name, meta, last chunk's
 * bytes, chunk key base ("P job:<id>:chunk:<name>:"), chunks, gen, orphan
 * ms, fencing token ("0": none). */
static const char LUA_COMMIT_BLOB[] = LUA_PARSE LUA_FENCE("4", "8")
    "redis.call('SET', KEYS[3], ARGV[3])\n"
    "local old = redis.call('HGET', KEYS[1], ARGV[1])\n"
    "redis.call('HSET', KEYS[1], ARGV[1], ARGV[2])\n"
    "if old then local g, n = parse(old) for k = 0, n - 1 do redis.call('DEL', ARGV[4] .. g .. ':' .. k) end end\n"
    "local n = tonumber(ARGV[5])\n"
    "if redis.call('EXISTS', KEYS[2]) == 1 then\n"
    "  for k = 0, n - 1 do redis.call('PERSIST', ARGV[4] .. ARGV[6] .. ':' .. k) end\n"
    "else\n"
    "  for k = 0, n - 1 do redis.call('PEXPIRE', ARGV[4] .. ARGV[6] .. ':' .. k, ARGV[7]) end\n"
    "  redis.call('PEXPIRE', KEYS[1], ARGV[7])\n"
    "end\n"
    "return 1\n";

/* KEYS: record, hash, jobs set, fence. ARGV: record bytes, id, chunk base
 * ("P job:<id>:chunk:"), fencing token ("0": none), ttl ms of a final
 * record ("0": none). */
static const char LUA_PUT_RECORD[] = SRV_LUA_PERSIST_BLOBS SRV_LUA_EXPIRE_FINAL LUA_FENCE("4", "4")
    "redis.call('SET', KEYS[1], ARGV[1])\n"
    "redis.call('SADD', KEYS[3], ARGV[2])\n"
    "persist_blobs(KEYS[2], ARGV[3])\n"
    "expire_final(ARGV[1], ARGV[5], KEYS[1], KEYS[2], KEYS[4], ARGV[3])\n"
    "return 1\n";

/* KEYS: jobs set. ARGV: record key prefix ("P job:"). The ids whose record
 * exists; the others (expired: expire_final) leave the set. */
static const char LUA_LIST[] =
    "local out = {}\n"
    "for _, id in ipairs(redis.call('SMEMBERS', KEYS[1])) do\n"
    "  if redis.call('EXISTS', ARGV[1] .. id .. ':record') == 1 then out[#out + 1] = id\n"
    "  else redis.call('SREM', KEYS[1], id) end end\n"
    "return out\n";

/* KEYS: hash. ARGV: name, chunk key base ("P job:<id>:chunk:<name>:"). */
static const char LUA_DELETE_BLOB[] = LUA_PARSE
    "local old = redis.call('HGET', KEYS[1], ARGV[1])\n"
    "if not old then return 0 end\n"
    "redis.call('HDEL', KEYS[1], ARGV[1])\n"
    "local g, n = parse(old) for k = 0, n - 1 do redis.call('DEL', ARGV[2] .. g .. ':' .. k) end\n"
    "return 1\n";

/* KEYS: record, hash, jobs set, fence. ARGV: id, chunk key base ("P job:<id>:chunk:"). */
static const char LUA_DELETE_JOB[] = LUA_PARSE
    "local all = redis.call('HGETALL', KEYS[2])\n"
    "for i = 1, #all, 2 do local g, n = parse(all[i + 1])\n"
    "  for k = 0, n - 1 do redis.call('DEL', ARGV[2] .. all[i] .. ':' .. g .. ':' .. k) end end\n"
    "redis.call('DEL', KEYS[1], KEYS[2], KEYS[4])\n"
    "redis.call('SREM', KEYS[3], ARGV[1])\n"
    "return 1\n";

static int valid_blob_name(const char *s)
{
    size_t n = strlen(s);
    if (n == 0 || n > 64 || s[0] == '.') return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-')) return 0;
    }
    return 1;
}

static cm_status check_args(const char *id, const char *name, cm_error *err)
{
    if (!srv_valid_job_id(id)) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "store: bad job id");
    if (name && (!valid_blob_name(name) || !strcmp(name, "record.json")))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "store: bad blob name '%.80s'", name);
    return CM_OK;
}

/* Key names: they are short, so fixed buffers (ids and names are checked). */
typedef char keybuf[256];
typedef char chunkkey[320]; /* a keybuf base, the gen and the chunk number */

static void key_record(const redis_store *s, const char *id, keybuf k) { snprintf(k, sizeof(keybuf), "%sjob:%s:record", s->prefix, id); }
static void key_blobs(const redis_store *s, const char *id, keybuf k) { snprintf(k, sizeof(keybuf), "%sjob:%s:blobs", s->prefix, id); }
static void key_jobs(const redis_store *s, keybuf k) { snprintf(k, sizeof(keybuf), "%sjobs", s->prefix); }
static void key_fence(const redis_store *s, const char *id, keybuf k) { snprintf(k, sizeof(keybuf), "%sjob:%s:fence", s->prefix, id); }
static void key_job_chunks(const redis_store *s, const char *id, keybuf k) { snprintf(k, sizeof(keybuf), "%sjob:%s:chunk:", s->prefix, id); }
static void key_blob_chunks(const redis_store *s, const char *id, const char *name, keybuf k)
{
    snprintf(k, sizeof(keybuf), "%sjob:%s:chunk:%s:", s->prefix, id, name);
}

/* Prefix an error's message with what was being done (the mark stays). */
static cm_status context(cm_error *err, cm_status st, const char *what, const char *id)
{
    if (st && err) {
        char msg[sizeof err->message];
        snprintf(msg, sizeof msg, "%s", err->message);
        snprintf(err->message, sizeof err->message, "store: %s of job %s: %.400s", what, id, msg);
    }
    return st;
}

static cm_status run_script(redis_store *s, const char *script, int nkeys, const char **keys, int nargs,
                            const char **args, const size_t *arg_lens, cm_error *err)
{
    redisReply *rep = NULL;
    /* every script sets values to what they are given: safe to send twice */
    cm_status st = srv_redis_eval(s->r, script, nkeys, keys, nargs, args, arg_lens, 1, &rep, err);
    freeReplyObject(rep);
    if (st && err && !srv_store_unavailable(err) && strstr(err->message, "FENCED")) err->line = SRV_STORE_FENCED_LINE;
    return st;
}

static cm_status rs_put_record_fenced(void *impl, const char *id, const char *data, size_t len, int64_t fence,
                                      cm_error *err)
{
    redis_store *s = impl;
    cm_status st = check_args(id, NULL, err);
    if (st) return st;
    keybuf kr, kb, kj, base, kf;
    key_record(s, id, kr);
    key_blobs(s, id, kb);
    key_jobs(s, kj);
    key_job_chunks(s, id, base);
    key_fence(s, id, kf);
    char tok[24];
    snprintf(tok, sizeof tok, "%lld", (long long)(fence > 0 ? fence : 0));
    const char *keys[4] = {kr, kb, kj, kf}, *args[5] = {data, id, base, tok, s->ttl_ms};
    size_t lens[5] = {len, strlen(id), strlen(base), strlen(tok), strlen(s->ttl_ms)};
    return context(err, run_script(s, LUA_PUT_RECORD, 4, keys, 5, args, lens, err), "writing the record", id);
}

static cm_status rs_put_record(void *impl, const char *id, const char *data, size_t len, cm_error *err)
{
    return rs_put_record_fenced(impl, id, data, len, 0, err);
}

/* GET key into *data (malloc'd, NUL-terminated; NULL when absent). */
static cm_status get_string(redis_store *s, const char *key, char **data, size_t *len, cm_error *err)
{
    *data = NULL;
    if (len) *len = 0;
    redisReply *rep = NULL;
    cm_status st = srv_redis_commandv(s->r, 1, &rep, err, 2, "GET", key);
    if (st) return st;
    if (rep->type == REDIS_REPLY_STRING) {
        char *b = malloc(rep->len + 1);
        if (!b) {
            freeReplyObject(rep);
            return cm_fail(err, CM_ERR_NOMEM, 0, -1, "no memory for %zu bytes", rep->len);
        }
        memcpy(b, rep->str, rep->len);
        b[rep->len] = 0;
        *data = b;
        if (len) *len = rep->len;
    } else if (rep->type != REDIS_REPLY_NIL) {
        freeReplyObject(rep);
        return cm_fail(err, CM_ERR_IO, 0, -1, "%s is not a string (type %d)", key, rep->type);
    }
    freeReplyObject(rep);
    return CM_OK;
}

static cm_status rs_get_record(void *impl, const char *id, char **data, size_t *len, cm_error *err)
{
    redis_store *s = impl;
    *data = NULL;
    cm_status st = check_args(id, NULL, err);
    if (st) return st;
    keybuf kr;
    key_record(s, id, kr);
    return context(err, get_string(s, kr, data, len, err), "reading the record", id);
}

static cm_status rs_list_records(void *impl, char ***ids, size_t *n, cm_error *err)
{
    redis_store *s = impl;
    *ids = NULL;
    *n = 0;
    keybuf kj, kp;
    key_jobs(s, kj);
    snprintf(kp, sizeof kp, "%sjob:", s->prefix);
    redisReply *rep = NULL;
    cm_status st = srv_redis_commandv(s->r, 1, &rep, err, 5, "EVAL", LUA_LIST, "1", kj, kp);
    if (st) return context(err, st, "listing", "(all)");
    if (rep->type != REDIS_REPLY_ARRAY) {
        freeReplyObject(rep);
        return cm_fail(err, CM_ERR_IO, 0, -1, "store: %s is not a set", kj);
    }
    char **out = calloc(rep->elements ? rep->elements : 1, sizeof *out);
    size_t m = 0;
    if (!out) {
        freeReplyObject(rep);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "store: no memory listing %zu jobs", rep->elements);
    }
    for (size_t i = 0; i < rep->elements; i++) {
        redisReply *e = rep->element[i];
        if (e->type != REDIS_REPLY_STRING || e->len != SRV_ID_LEN || !srv_valid_job_id(e->str)) continue;
        if (!(out[m] = strdup(e->str))) {
            for (size_t k = 0; k < m; k++) free(out[k]);
            free(out);
            freeReplyObject(rep);
            return cm_fail(err, CM_ERR_NOMEM, 0, -1, "store: no memory listing jobs");
        }
        m++;
    }
    freeReplyObject(rep);
    *ids = out;
    *n = m;
    return CM_OK;
}

static cm_status rs_put_blob_fenced(void *impl, const char *id, const char *name, const void *data, size_t len,
                                    int64_t fence, cm_error *err)
{
    redis_store *s = impl;
    cm_status st = check_args(id, name, err);
    if (st) return st;
    uint8_t rnd[8];
    char gen[17];
    if (srv_random_bytes(rnd, sizeof rnd) != 0) return cm_fail(err, CM_ERR_IO, 0, -1, "store: no randomness");
    srv_hex(rnd, sizeof rnd, gen);
    size_t nchunks = len == 0 ? 1 : (len + s->chunk - 1) / s->chunk;
    keybuf base;
    chunkkey key;
    key_blob_chunks(s, id, name, base);
    const char *p = data;
    for (size_t k = 0; k + 1 < nchunks; k++) {
        snprintf(key, sizeof key, "%s%s:%zu", base, gen, k);
        const char *argv[5] = {"SET", key, p + k * s->chunk, "PX", ORPHAN_MS};
        size_t lens[5] = {3, strlen(key), s->chunk, 2, strlen(ORPHAN_MS)};
        redisReply *rep = NULL;
        st = srv_redis_command(s->r, 5, argv, lens, 1, &rep, err);
        freeReplyObject(rep);
        if (st) {
            /* give back what was written (it expires anyway if this fails too) */
            for (size_t j = 0; j < k; j++) {
                cm_error ignored;
                snprintf(key, sizeof key, "%s%s:%zu", base, gen, j);
                if (srv_redis_commandv(s->r, 1, &rep, &ignored, 2, "DEL", key) == CM_OK) freeReplyObject(rep);
            }
            return context(err, st, "writing blob", id);
        }
    }
    keybuf kb, kr, kf;
    chunkkey last;
    key_blobs(s, id, kb);
    key_record(s, id, kr);
    key_fence(s, id, kf);
    char tok[24];
    snprintf(tok, sizeof tok, "%lld", (long long)(fence > 0 ? fence : 0));
    snprintf(last, sizeof last, "%s%s:%zu", base, gen, nchunks - 1);
    char meta[64], nch[24];
    snprintf(meta, sizeof meta, "%s:%zu:%zu", gen, nchunks, len);
    snprintf(nch, sizeof nch, "%zu", nchunks);
    size_t off = (nchunks - 1) * s->chunk;
    const char *keys[4] = {kb, kr, last, kf};
    const char *args[8] = {name, meta, len ? p + off : "", base, nch, gen, ORPHAN_MS, tok};
    size_t lens[8] = {strlen(name), strlen(meta), len - off, strlen(base), strlen(nch), strlen(gen), strlen(ORPHAN_MS),
                      strlen(tok)};
    st = run_script(s, LUA_COMMIT_BLOB, 4, keys, 8, args, lens, err);
    if (st) {
        for (size_t j = 0; j + 1 < nchunks; j++) {
            cm_error ignored;
            redisReply *rep = NULL;
            snprintf(key, sizeof key, "%s%s:%zu", base, gen, j);
            if (srv_redis_commandv(s->r, 1, &rep, &ignored, 2, "DEL", key) == CM_OK) freeReplyObject(rep);
        }
    }
    return context(err, st, "writing blob", id);
}

static cm_status rs_put_blob(void *impl, const char *id, const char *name, const void *data, size_t len,
                             cm_error *err)
{
    return rs_put_blob_fenced(impl, id, name, data, len, 0, err);
}

static cm_status rs_get_blob(void *impl, const char *id, const char *name, char **data, size_t *len,
                             cm_error *err)
{
    redis_store *s = impl;
    *data = NULL;
    if (len) *len = 0;
    cm_status st = check_args(id, name, err);
    if (st) return st;
    keybuf kb, base;
    chunkkey key;
    key_blobs(s, id, kb);
    key_blob_chunks(s, id, name, base);
    for (int attempt = 0; attempt < READ_TRIES; attempt++) {
        redisReply *rep = NULL;
        st = srv_redis_commandv(s->r, 1, &rep, err, 3, "HGET", kb, name);
        if (st) return context(err, st, "reading blob", id);
        if (rep->type == REDIS_REPLY_NIL) {
            freeReplyObject(rep);
            return CM_OK;
        }
        char gen[17] = "";
        size_t nchunks = 0, total = 0;
        /* the chunks' own lengths are added up and checked against the
         * total, so daemons with different chunk sizes read each other's */
        int ok = rep->type == REDIS_REPLY_STRING && sscanf(rep->str, "%16[0-9a-f]:%zu:%zu", gen, &nchunks, &total) == 3 &&
                 nchunks >= 1;
        freeReplyObject(rep);
        if (!ok) return cm_fail(err, CM_ERR_IO, 0, -1, "store: job %s: blob %s: malformed version entry", id, name);
        char *buf = malloc(total + 1);
        if (!buf) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "store: no memory for blob %s of job %s (%zu bytes)", name, id, total);
        size_t got = 0;
        int gone = 0;
        for (size_t k = 0; k < nchunks && !gone; k++) {
            snprintf(key, sizeof key, "%s%s:%zu", base, gen, k);
            st = srv_redis_commandv(s->r, 1, &rep, err, 2, "GET", key);
            if (st) {
                free(buf);
                return context(err, st, "reading blob", id);
            }
            if (rep->type != REDIS_REPLY_STRING) gone = 1;
            else if (got + rep->len > total) {
                freeReplyObject(rep);
                free(buf);
                return cm_fail(err, CM_ERR_IO, 0, -1, "store: job %s: blob %s is longer than its %zu bytes", id, name, total);
            } else {
                memcpy(buf + got, rep->str, rep->len);
                got += rep->len;
            }
            freeReplyObject(rep);
        }
        if (gone) { /* replaced while it was read: read the new version */
            free(buf);
            continue;
        }
        if (got != total) {
            free(buf);
            return cm_fail(err, CM_ERR_IO, 0, -1, "store: job %s: blob %s has %zu of its %zu bytes", id, name, got, total);
        }
        buf[total] = 0;
        *data = buf;
        if (len) *len = total;
        return CM_OK;
    }
    return cm_fail(err, CM_ERR_IO, 0, -1, "store: job %s: blob %s was replaced %d times while it was read", id, name,
                   READ_TRIES);
}

static cm_status rs_delete_blob(void *impl, const char *id, const char *name, cm_error *err)
{
    redis_store *s = impl;
    cm_status st = check_args(id, name, err);
    if (st) return st;
    keybuf kb, base;
    key_blobs(s, id, kb);
    key_blob_chunks(s, id, name, base);
    const char *keys[1] = {kb}, *args[2] = {name, base};
    return context(err, run_script(s, LUA_DELETE_BLOB, 1, keys, 2, args, NULL, err), "removing a blob", id);
}

static cm_status rs_delete_job(void *impl, const char *id, cm_error *err)
{
    redis_store *s = impl;
    cm_status st = check_args(id, NULL, err);
    if (st) return st;
    keybuf kr, kb, kj, base, kf;
    key_record(s, id, kr);
    key_blobs(s, id, kb);
    key_jobs(s, kj);
    key_job_chunks(s, id, base);
    key_fence(s, id, kf);
    const char *keys[4] = {kr, kb, kj, kf}, *args[2] = {id, base};
    return context(err, run_script(s, LUA_DELETE_JOB, 4, keys, 2, args, NULL, err), "deleting", id);
}

static cm_status rs_check_writable(void *impl, cm_error *err)
{
    redis_store *s = impl;
    keybuf k;
    snprintf(k, sizeof k, "%sprobe", s->prefix);
    redisReply *rep = NULL;
    /* a write, so that OOM (maxmemory) and READONLY show, not only a dead server */
    cm_status st = srv_redis_commandv(s->r, 1, &rep, err, 5, "SET", k, "1", "PX", "10000");
    freeReplyObject(rep);
    return st;
}

static void rs_close(void *impl)
{
    redis_store *s = impl;
    if (!s) return;
    srv_redis_free(s->r);
    free(s);
}

static const srv_store_ops REDIS_OPS = {
    "redis", rs_put_record, rs_get_record, rs_list_records, rs_put_blob,
    rs_get_blob, rs_delete_blob, rs_delete_job, rs_check_writable, rs_close,
    rs_put_record_fenced, rs_put_blob_fenced,
};

const char *srv_store_redis_ttl_ms(srv_store *st)
{
    if (!st || st->ops != &REDIS_OPS) return "0";
    return ((redis_store *)st->impl)->ttl_ms;
}

srv_redis *srv_store_redis_conn(srv_store *st, const char **prefix)
{
    if (!st || st->ops != &REDIS_OPS) return NULL;
    redis_store *s = st->impl;
    if (prefix) *prefix = s->prefix;
    return s->r;
}

/* CONFIG GET name -> its value into out ("?" when CONFIG is refused, as
 * managed services often rename it). */
static void config_get(redis_store *s, const char *name, char *out, size_t n)
{
    redisReply *rep = NULL;
    cm_error e;
    snprintf(out, n, "?");
    if (srv_redis_commandv(s->r, 1, &rep, &e, 3, "CONFIG", "GET", name) != CM_OK) return;
    if (rep->type == REDIS_REPLY_ARRAY && rep->elements == 2 && rep->element[1]->type == REDIS_REPLY_STRING)
        snprintf(out, n, "%s", rep->element[1]->str);
    freeReplyObject(rep);
}

cm_status srv_store_redis_open(const srv_store_redis_options *o, srv_store **out, char *durability,
                               size_t durability_len, cm_error *err)
{
    *out = NULL;
    if (durability_len) durability[0] = 0;
    srv_redis_url url;
    cm_status st = srv_redis_url_parse(o->url, &url, err);
    if (st) return st;
    redis_store *s = calloc(1, sizeof *s);
    srv_store *store = calloc(1, sizeof *store);
    if (!s || !store) {
        free(s);
        free(store);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "store: out of memory");
    }
    snprintf(s->prefix, sizeof s->prefix, "%s", o->prefix && *o->prefix ? o->prefix : "cm:");
    s->chunk = o->chunk_bytes ? o->chunk_bytes : DEFAULT_CHUNK;
    snprintf(s->ttl_ms, sizeof s->ttl_ms, "%lld",
             o->result_ttl_s > 0 ? (long long)ceil(o->result_ttl_s * 1000.0) : 0LL);
    st = srv_redis_create(&url, o->password, o->timeout_s > 0 ? o->timeout_s : 5.0, o->pool > 0 ? o->pool : 8, &s->r, err);
    if (st) {
        free(s);
        free(store);
        return st;
    }
    redisReply *rep = NULL;
    st = srv_redis_commandv(s->r, 1, &rep, err, 1, "PING");
    freeReplyObject(rep);
    if (st) {
        rs_close(s);
        free(store);
        return st;
    }
    if (durability_len) {
        char aof[16], fsync_[16], save[64];
        config_get(s, "appendonly", aof, sizeof aof);
        config_get(s, "appendfsync", fsync_, sizeof fsync_);
        config_get(s, "save", save, sizeof save);
        if (!strcmp(aof, "yes") && !strcmp(fsync_, "always"))
            snprintf(durability, durability_len, "appendonly yes, appendfsync always: every acknowledged write survives a crash of Redis");
        else if (!strcmp(aof, "yes"))
            snprintf(durability, durability_len, "appendonly yes, appendfsync %s: a crash of Redis (or its machine) may lose the last second of acknowledged jobs and results", fsync_);
        else if (!strcmp(aof, "?"))
            snprintf(durability, durability_len, "unknown (CONFIG GET refused): make sure the server runs with appendonly yes and appendfsync always");
        else
            snprintf(durability, durability_len, "no append-only file (save \"%s\"): a crash of Redis loses every job since its last snapshot", save);
    }
    store->ops = &REDIS_OPS;
    store->impl = s;
    *out = store;
    return CM_OK;
}
