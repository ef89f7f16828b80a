/* store_redis.h - what the Redis store (store_redis.c) shares with the
 * Redis queue (queue_redis.c), which writes a job's record in the same
 * scripts as its queue entries. */
#ifndef SRV_STORE_REDIS_H
#define SRV_STORE_REDIS_H
#include "redis_conn.h"
#include "store.h"

/* The store's connections and key prefix, or NULL when s is not a Redis
 * store. Owned by the store. */
srv_redis *srv_store_redis_conn(srv_store *s, const char **prefix);

/* How long a finished job's keys live in Redis, in milliseconds as text
 * ("0": for ever), from srv_store_redis_options.result_ttl_s. */
const char *srv_store_redis_ttl_ms(srv_store *s);

/* A Lua function persist_blobs(hash key, chunk key base "P job:<id>:chunk:"):
 * the expiry that a job's blobs carry until its first record is written
 * (store_redis.c) is removed from the hash and every chunk it names. */
#define SRV_LUA_PERSIST_BLOBS \
    "local function persist_blobs(h, base)\n" \
    "  if redis.call('PTTL', h) > 0 then redis.call('PERSIST', h)\n" \
    "    local all = redis.call('HGETALL', h)\n" \
    "    for i = 1, #all, 2 do local g, n = string.match(all[i + 1], '^(%x+):(%d+):')\n" \
    "      for k = 0, tonumber(n) - 1 do redis.call('PERSIST', base .. all[i] .. ':' .. g .. ':' .. k) end end end end\n"
/* A Lua function expire_final(record bytes, ms, record key, blobs hash,
 * fence key, chunk key base "P job:<id>:chunk:"): when ms > 0 and the
 * record's state is final (succeeded, failed, canceled), every key of the
 * job gets that expiry (--result-ttl by Redis itself, so that a finished job
 * goes even when no daemon holds it any more: its own died), and so does
 * its idempotency key (the record's idempotency_fp) while it names the job.
 * The jobs set keeps its id until a listing finds the record gone. */
#define SRV_LUA_EXPIRE_FINAL \
    "local function expire_final(rec, ms, kr, kh, kf, base)\n" \
    "  if tonumber(ms) <= 0 then return end\n" \
    "  local ok, d = pcall(cjson.decode, rec)\n" \
    "  if not ok or type(d) ~= 'table' then return end\n" \
    "  local st = d['state']\n" \
    "  if st ~= 'succeeded' and st ~= 'failed' and st ~= 'canceled' then return end\n" \
    "  redis.call('PEXPIRE', kr, ms)\n" \
    "  redis.call('PEXPIRE', kf, ms)\n" \
    "  if type(d['idempotency_fp']) == 'string' then\n" \
    "    local ki = string.match(kr, '^(.*)job:') .. 'idem:' .. d['idempotency_fp']\n" \
    "    if redis.call('GET', ki) == d['id'] then redis.call('PEXPIRE', ki, ms) end end\n" \
    "  if redis.call('PEXPIRE', kh, ms) == 1 then\n" \
    "    local all = redis.call('HGETALL', kh)\n" \
    "    for i = 1, #all, 2 do local g, n = string.match(all[i + 1], '^(%x+):(%d+):')\n" \
    "      for k = 0, tonumber(n) - 1 do redis.call('PEXPIRE', base .. all[i] .. ':' .. g .. ':' .. k, ms) end end end end\n"
#endif
