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

/* A Lua function persist_blobs(hash key, chunk key base "P job:<id>:chunk:"):
 * the expiry that a job's blobs carry until its first record is written
 * (store_redis.c) is removed from the hash and every chunk it names. */
#define SRV_LUA_PERSIST_BLOBS \
    "local function persist_blobs(h, base)\n" \
    "  if redis.call('PTTL', h) > 0 then redis.call('PERSIST', h)\n" \
    "    local all = redis.call('HGETALL', h)\n" \
    "    for i = 1, #all, 2 do local g, n = string.match(all[i + 1], '^(%x+):(%d+):')\n" \
    "      for k = 0, tonumber(n) - 1 do redis.call('PERSIST', base .. all[i] .. ':' .. g .. ':' .. k) end end end end\n"
#endif
