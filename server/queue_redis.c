/* queue_redis.c - the shared job queue on a Redis Stream (job_queue.h).
 *
 * Keys (P = the store's prefix, "cm:"):
 *   P queue              a stream of entries {id: <job id>}, one per job
 *                        waiting or held; consumer group "workers"
 *   P job:<id>:fence     the job's last fencing token (INCR per claim)
 * and the store's own keys (store_redis.c), which submit and finish write
 * in the same script as the queue, so a job is never recorded without its
 * place in the queue or the other way round.
 *
 * A job is delivered by XREADGROUP (a new entry) or taken over by
 * XAUTOCLAIM (an entry whose idle time passed the lease): the stream's
 * pending-entries list is the list of held jobs and an entry's idle time
 * is the age of its lease. A renew is an XCLAIM of the entry by its holder
 * with min-idle 0, which sets the idle time back to 0, inside a script
 * that first checks the job's fence still holds the holder's token: a
 * daemon that lost the job (and may not know yet) cannot take it back.
 * The take-over runs XAUTOCLAIM and the INCR of the fence in one script,
 * so no renew can slip between them. Entries are XACKed and XDELeted when
 * the job is finished, handed back (a new entry is added in the same
 * script) or dropped, so XLEN - pending is the number of jobs waiting: the
 * 429 limit of the cluster, checked inside submit's script.
 *
 * A Redis that lost the group (restarted without persistence) is noticed
 * by a NOGROUP error and the group made again, from the stream's start.
 */
#include "job_queue.h"
#include "circlemap_error.h"
#include "redis_conn.h"
#include "store.h"
#include "store_redis.h"
#include "util.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define GROUP "workers"

typedef struct redis_queue {
    srv_redis *r;
    char prefix[64];
    char ttl_ms[24]; /* the store's (srv_store_redis_ttl_ms) */
    char consumer[96];
    char lease[24]; /* ms, as text */
} redis_queue;

typedef char keybuf[256];

static void key_stream(const redis_queue *q, keybuf k) { snprintf(k, sizeof(keybuf), "%squeue", q->prefix); }
static void key_fence(const redis_queue *q, const char *id, keybuf k) { snprintf(k, sizeof(keybuf), "%sjob:%s:fence", q->prefix, id); }
static void key_of(const redis_queue *q, const char *id, const char *what, keybuf k)
{
    snprintf(k, sizeof(keybuf), "%sjob:%s:%s", q->prefix, id, what);
}

/* The group, made when missing (a fresh Redis, or one that lost it). */
#define LUA_GROUP \
    "local function group() local p = redis.pcall('XPENDING', KEYS[1], '" GROUP "')\n" \
    "  if type(p) == 'table' and p.err then redis.call('XGROUP', 'CREATE', KEYS[1], '" GROUP "', '0', 'MKSTREAM')\n" \
    "    p = redis.call('XPENDING', KEYS[1], '" GROUP "') end\n" \
    "  return redis.call('XLEN', KEYS[1]) - p[1] end\n"

/* KEYS: stream, record, blobs, jobs set. ARGV: record bytes, id, chunk base, capacity. */
static const char LUA_SUBMIT[] = LUA_GROUP SRV_LUA_PERSIST_BLOBS
    "if group() >= tonumber(ARGV[4]) then return 0 end\n"
    "redis.call('SET', KEYS[2], ARGV[1])\n"
    "redis.call('SADD', KEYS[4], ARGV[2])\n"
    "persist_blobs(KEYS[3], ARGV[3])\n"
    "redis.call('XADD', KEYS[1], '*', 'id', ARGV[2])\n"
    "return 1\n";

/* KEYS: stream. ARGV: consumer, lease ms, fence key prefix ("P job:"). */
static const char LUA_RECLAIM[] = LUA_GROUP
    "group()\n"
    "local r = redis.call('XAUTOCLAIM', KEYS[1], '" GROUP "', ARGV[1], ARGV[2], '0-0', 'COUNT', 1)\n"
    "local e = r[2][1]\n"
    "if not e then return false end\n"
    "local id = e[2][2]\n"
    "local f = redis.call('INCR', ARGV[3] .. id .. ':fence')\n"
    "return {e[1], id, f}\n";

/* KEYS: stream, fence. ARGV: consumer, entry, token. */
static const char LUA_RENEW[] =
    "if redis.call('GET', KEYS[2]) ~= ARGV[3] then return 0 end\n"
    "local r = redis.call('XCLAIM', KEYS[1], '" GROUP "', ARGV[1], 0, ARGV[2], 'JUSTID')\n"
    "if #r == 0 then return 0 end\n"
    "return 1\n";

/* KEYS: stream, fence, record, blobs, jobs set. ARGV: entry, token, record
 * bytes, id, chunk base, requeue (1: add a new entry), ttl ms of a final
 * record ("0": none). */
static const char LUA_FINISH[] = SRV_LUA_PERSIST_BLOBS SRV_LUA_EXPIRE_FINAL
    "if redis.call('GET', KEYS[2]) ~= ARGV[2] then return 0 end\n"
    "redis.call('SET', KEYS[3], ARGV[3])\n"
    "redis.call('SADD', KEYS[5], ARGV[4])\n"
    "persist_blobs(KEYS[4], ARGV[5])\n"
    "expire_final(ARGV[3], ARGV[7], KEYS[3], KEYS[4], KEYS[2], ARGV[5])\n"
    "redis.call('XACK', KEYS[1], '" GROUP "', ARGV[1])\n"
    "redis.call('XDEL', KEYS[1], ARGV[1])\n"
    "if ARGV[6] == '1' then redis.call('XADD', KEYS[1], '*', 'id', ARGV[4]) end\n"
    "return 1\n";

/* KEYS: stream, record, fence. ARGV: entry. A job without a record (it
 * was deleted) loses the fence its claim made again. */
static const char LUA_DROP[] =
    "redis.call('XACK', KEYS[1], '" GROUP "', ARGV[1])\n"
    "redis.call('XDEL', KEYS[1], ARGV[1])\n"
    "if #KEYS > 1 and redis.call('EXISTS', KEYS[2]) == 0 then redis.call('DEL', KEYS[3]) end\n"
    "return 1\n";

/* KEYS: stream. */
static const char LUA_DEPTH[] = LUA_GROUP "return group()\n";

/* EVAL; the integer reply into *out (may be NULL). */
static cm_status eval(redis_queue *q, const char *script, int nkeys, const char **keys, int nargs, const char **args,
                      const size_t *lens, int retry, redisReply **reply, cm_error *err)
{
    return srv_redis_eval(q->r, script, nkeys, keys, nargs, args, lens, retry, reply, err);
}

static int reply_int(const redisReply *r) { return r && r->type == REDIS_REPLY_INTEGER ? (int)r->integer : -1; }

static cm_status rq_submit(void *impl, const char *id, const char *record, size_t len, int64_t capacity, int *full,
                           cm_error *err)
{
    redis_queue *q = impl;
    *full = 0;
    keybuf ks, kr, kb, kj, base;
    key_stream(q, ks);
    key_of(q, id, "record", kr);
    key_of(q, id, "blobs", kb);
    snprintf(kj, sizeof kj, "%sjobs", q->prefix);
    key_of(q, id, "chunk:", base);
    char cap[24];
    snprintf(cap, sizeof cap, "%lld", (long long)capacity);
    const char *keys[4] = {ks, kr, kb, kj}, *args[4] = {record, id, base, cap};
    size_t lens[4] = {len, strlen(id), strlen(base), strlen(cap)};
    redisReply *rep = NULL;
    /* not sent twice: a second XADD would queue the job twice */
    cm_status st = eval(q, LUA_SUBMIT, 4, keys, 4, args, lens, 0, &rep, err);
    if (!st) *full = reply_int(rep) == 0;
    freeReplyObject(rep);
    return st;
}

static cm_status take_fence(redis_queue *q, const char *id, int64_t *fence, cm_error *err)
{
    keybuf kf;
    key_fence(q, id, kf);
    redisReply *rep = NULL;
    cm_status st = srv_redis_commandv(q->r, 0, &rep, err, 2, "INCR", kf);
    if (!st) *fence = rep->type == REDIS_REPLY_INTEGER ? rep->integer : 0;
    freeReplyObject(rep);
    return st;
}

/* An entry [id, [field, value, ...]] into c; 0 when it is one of ours. */
static int read_entry(const redisReply *e, srv_claim *c)
{
    if (!e || e->type != REDIS_REPLY_ARRAY || e->elements != 2 || e->element[0]->type != REDIS_REPLY_STRING) return -1;
    const redisReply *f = e->element[1];
    snprintf(c->entry, sizeof c->entry, "%s", e->element[0]->str);
    if (f->type != REDIS_REPLY_ARRAY || f->elements < 2 || f->element[1]->type != REDIS_REPLY_STRING) return -1;
    snprintf(c->id, sizeof c->id, "%s", f->element[1]->str);
    return srv_valid_job_id(c->id) ? 0 : -1;
}

static cm_status rq_claim(void *impl, int block_ms, srv_claim *out, int *got, cm_error *err)
{
    redis_queue *q = impl;
    memset(out, 0, sizeof *out);
    *got = 0;
    keybuf ks, fp;
    key_stream(q, ks);
    snprintf(fp, sizeof fp, "%sjob:", q->prefix);
    const char *keys[1] = {ks}, *args[3] = {q->consumer, q->lease, fp};
    redisReply *rep = NULL;
    cm_status st = eval(q, LUA_RECLAIM, 1, keys, 3, args, NULL, 0, &rep, err);
    if (st) return st;
    if (rep->type == REDIS_REPLY_ARRAY && rep->elements == 3 && rep->element[0]->type == REDIS_REPLY_STRING &&
        rep->element[1]->type == REDIS_REPLY_STRING && rep->element[2]->type == REDIS_REPLY_INTEGER) {
        snprintf(out->entry, sizeof out->entry, "%s", rep->element[0]->str);
        snprintf(out->id, sizeof out->id, "%s", rep->element[1]->str);
        out->fence = rep->element[2]->integer;
        out->reclaimed = 1;
        freeReplyObject(rep);
        *got = srv_valid_job_id(out->id);
        return CM_OK;
    }
    freeReplyObject(rep);
    rep = NULL;
    char block[16];
    snprintf(block, sizeof block, "%d", block_ms);
    const char *argv[11] = {"XREADGROUP", "GROUP", GROUP, q->consumer, "COUNT", "1", "BLOCK", block, "STREAMS", ks, ">"};
    /* not sent twice: a delivery lost with its answer is taken over after the lease */
    st = srv_redis_command(q->r, 11, argv, NULL, 0, &rep, err);
    if (st) return st;
    int ok = rep->type == REDIS_REPLY_ARRAY && rep->elements == 1 && rep->element[0]->type == REDIS_REPLY_ARRAY &&
             rep->element[0]->elements == 2 && rep->element[0]->element[1]->type == REDIS_REPLY_ARRAY &&
             rep->element[0]->element[1]->elements >= 1;
    int mine = ok && read_entry(rep->element[0]->element[1]->element[0], out) == 0;
    freeReplyObject(rep);
    if (ok && !mine) { /* not an entry of ours: acknowledge it away */
        cm_error ignored;
        const char *dk[1] = {ks}, *da[1] = {out->entry};
        if (out->entry[0] && eval(q, LUA_DROP, 1, dk, 1, da, NULL, 1, &rep, &ignored) == CM_OK) freeReplyObject(rep);
        return CM_OK;
    }
    if (!mine) return CM_OK;
    if ((st = take_fence(q, out->id, &out->fence, err)) != CM_OK) return st;
    *got = 1;
    return CM_OK;
}

static cm_status rq_renew(void *impl, const srv_claim *c, int *lost, cm_error *err)
{
    redis_queue *q = impl;
    *lost = 0;
    keybuf ks, kf;
    key_stream(q, ks);
    key_fence(q, c->id, kf);
    char tok[24];
    snprintf(tok, sizeof tok, "%lld", (long long)c->fence);
    const char *keys[2] = {ks, kf}, *args[3] = {q->consumer, c->entry, tok};
    redisReply *rep = NULL;
    cm_status st = eval(q, LUA_RENEW, 2, keys, 3, args, NULL, 1, &rep, err);
    if (!st) *lost = reply_int(rep) != 1;
    freeReplyObject(rep);
    return st;
}

static cm_status finish_or_back(redis_queue *q, const srv_claim *c, const char *record, size_t len, int requeue,
                                int *lost, cm_error *err)
{
    *lost = 0;
    keybuf ks, kf, kr, kb, kj, base;
    key_stream(q, ks);
    key_fence(q, c->id, kf);
    key_of(q, c->id, "record", kr);
    key_of(q, c->id, "blobs", kb);
    snprintf(kj, sizeof kj, "%sjobs", q->prefix);
    key_of(q, c->id, "chunk:", base);
    char tok[24];
    snprintf(tok, sizeof tok, "%lld", (long long)c->fence);
    const char *keys[5] = {ks, kf, kr, kb, kj};
    const char *args[7] = {c->entry, tok, record, c->id, base, requeue ? "1" : "0", q->ttl_ms};
    size_t lens[7] = {strlen(c->entry), strlen(tok), len, strlen(c->id), strlen(base), 1, strlen(q->ttl_ms)};
    redisReply *rep = NULL;
    /* finish may be sent twice (the second finds its entry gone: no
     * harm); a hand-back not, as a second XADD would queue the job twice */
    cm_status st = eval(q, LUA_FINISH, 5, keys, 7, args, lens, !requeue, &rep, err);
    if (!st) *lost = reply_int(rep) != 1;
    freeReplyObject(rep);
    return st;
}

static cm_status rq_finish(void *impl, const srv_claim *c, const char *record, size_t len, int *lost, cm_error *err)
{
    return finish_or_back(impl, c, record, len, 0, lost, err);
}

static cm_status rq_hand_back(void *impl, const srv_claim *c, const char *record, size_t len, int *lost,
                              cm_error *err)
{
    return finish_or_back(impl, c, record, len, 1, lost, err);
}

static cm_status rq_drop(void *impl, const srv_claim *c, cm_error *err)
{
    redis_queue *q = impl;
    keybuf ks, kr, kf;
    key_stream(q, ks);
    key_of(q, c->id, "record", kr);
    key_fence(q, c->id, kf);
    const char *keys[3] = {ks, kr, kf}, *args[1] = {c->entry};
    redisReply *rep = NULL;
    cm_status st = eval(q, LUA_DROP, 3, keys, 1, args, NULL, 1, &rep, err);
    freeReplyObject(rep);
    return st;
}

static cm_status rq_depth(void *impl, int64_t *waiting, cm_error *err)
{
    redis_queue *q = impl;
    *waiting = 0;
    keybuf ks;
    key_stream(q, ks);
    const char *keys[1] = {ks};
    redisReply *rep = NULL;
    cm_status st = eval(q, LUA_DEPTH, 1, keys, 0, NULL, NULL, 1, &rep, err);
    if (!st && rep->type == REDIS_REPLY_INTEGER) *waiting = rep->integer < 0 ? 0 : rep->integer;
    freeReplyObject(rep);
    return st;
}

static cm_status rq_claim_key(void *impl, const char *key, const char *id, char other[40], int *taken, cm_error *err)
{
    redis_queue *q = impl;
    *taken = 0;
    other[0] = 0;
    keybuf k;
    snprintf(k, sizeof k, "%sidem:%s", q->prefix, key);
    redisReply *rep = NULL;
    /* SET NX decides between two daemons given the same key at once */
    cm_status st = srv_redis_commandv(q->r, 1, &rep, err, 4, "SET", k, id, "NX");
    if (st) return st;
    int set = rep->type == REDIS_REPLY_STATUS;
    freeReplyObject(rep);
    if (set) return CM_OK;
    if ((st = srv_redis_commandv(q->r, 1, &rep, err, 2, "GET", k)) != CM_OK) return st;
    if (rep->type == REDIS_REPLY_STRING) {
        snprintf(other, 40, "%s", rep->str);
        *taken = !strcmp(other, id) ? 0 : 1;
    }
    freeReplyObject(rep);
    return CM_OK;
}

static cm_status rq_forget_key(void *impl, const char *key, const char *id, cm_error *err)
{
    redis_queue *q = impl;
    keybuf k;
    snprintf(k, sizeof k, "%sidem:%s", q->prefix, key);
    const char *keys[1] = {k}, *args[1] = {id};
    redisReply *rep = NULL;
    cm_status st = eval(q, "if redis.call('GET', KEYS[1]) == ARGV[1] then redis.call('DEL', KEYS[1]) end return 1", 1,
                        keys, 1, args, NULL, 1, &rep, err);
    freeReplyObject(rep);
    return st;
}

static void rq_close(void *impl) { free(impl); }

static const srv_shared_queue_ops REDIS_QUEUE_OPS = {
    "redis", rq_submit, rq_claim, rq_renew, rq_finish, rq_hand_back, rq_drop, rq_depth, rq_close,
    rq_claim_key, rq_forget_key,
};

void srv_shared_queue_close(srv_shared_queue *q)
{
    if (!q) return;
    q->ops->close(q->impl);
    free(q);
}

cm_status srv_shared_queue_redis_open(struct srv_store *store, const char *consumer, int64_t lease_ms,
                                      srv_shared_queue **out, cm_error *err)
{
    *out = NULL;
    const char *prefix = NULL;
    srv_redis *r = srv_store_redis_conn(store, &prefix);
    if (!r) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "the shared queue needs the Redis store");
    if (lease_ms < 100) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "a lease of %lld ms is too short", (long long)lease_ms);
    redis_queue *q = calloc(1, sizeof *q);
    srv_shared_queue *sq = calloc(1, sizeof *sq);
    if (!q || !sq) {
        free(q);
        free(sq);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    }
    q->r = r;
    snprintf(q->prefix, sizeof q->prefix, "%s", prefix);
    snprintf(q->ttl_ms, sizeof q->ttl_ms, "%s", srv_store_redis_ttl_ms(store));
    snprintf(q->consumer, sizeof q->consumer, "%s", consumer);
    snprintf(q->lease, sizeof q->lease, "%lld", (long long)lease_ms);
    sq->ops = &REDIS_QUEUE_OPS;
    sq->impl = q;
    int64_t waiting;
    cm_status st = rq_depth(q, &waiting, err); /* makes the group if it is missing */
    if (st) {
        srv_shared_queue_close(sq);
        return st;
    }
    *out = sq;
    return CM_OK;
}
