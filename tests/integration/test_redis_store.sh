#!/usr/bin/env bash
# test_redis_store.sh - circlemapd on the Redis store (--store redis://),
# one daemon, a redis-server of the test's own (redis_lib.sh: a free
# loopback port, appendonly yes, appendfsync always). What the tests of the
# local directory check by looking into it (test_crash_restart, test_drain,
# test_cancel, test_ttl, test_idempotency), checked here in Redis with
# redis-cli, and what only Redis has:
#  - /v1/info names the store and the daemon's id; /readyz 200;
#  - a job's keys: the record (succeeded, its idempotency key), the blob
#    hash with the upload and every result, each expiring with the result
#    TTL (24 h by default), the submission's orphan expiry gone;
#    the result read back byte for byte;
#  - DELETE of a running job leaves no key of it; the janitor's TTL the same;
#    --result-ttl also by EXPIRE: a finished job's keys (its idempotency key
#    too) expire in Redis and go with no daemon running (its own killed),
#    the next daemon does not find it and takes the key for a new job;
#  - Redis stopped: POST 503 store_unavailable with Retry-After within a
#    second (no hang), /readyz 503 store_unavailable, a result read and a
#    status read 503 with Retry-After, the daemon alive; Redis back
#    (same port and append-only file): ready again within the backoff, the
#    old result the same bytes, new jobs accepted;
#  - a job whose run ends while Redis is down keeps its results and writes
#    them once Redis is back (succeeded, one vt per vertex);
#  - Redis out of memory (maxmemory 1): POST 503 store_unavailable naming
#    OOM, /readyz 503;
#  - kill -9 of the daemon mid-job: its record says running in Redis, the
#    next daemon on the same Redis takes it over once its lease has run out
#    (--lease-seconds 2) and runs it to the end;
#  - SIGTERM with a short --drain-seconds: the running job is queued again
#    in Redis and completes at the next start;
#  - kill -9 of redis-server during submissions (and of the daemon): after
#    both restart, every job answered 202 exists and completes;
#  - rediss:// refused at start with the reason (no TLS in hiredis 0.14); a
#    password: from --redis-password-file it works, without it the start
#    fails with NOAUTH, and the password is nowhere in the log.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
command -v redis-server >/dev/null || { echo "test_redis_store: redis-server is not installed (scripts/install-deps.sh): skipped"; exit 77; }

sample "$CM_T/s12.obj" 12
slow_sample "$CM_T/big.obj" 3
NBIG=$(vertex_count "$CM_T/big.obj")
NV=$(vertex_count "$CM_T/s12.obj")
redis_start
URL="redis://127.0.0.1:$REDIS_PORT/0"

# keys KEY-PATTERN: how many keys match (db 0)
keys() { rcli --scan --pattern "$1" | wc -l; }
# rec_state ID: the state in the job's record in Redis ("none" when absent)
rec_state() {
    rcli GET "cm:job:$1:record" | python3 -c 'import json, sys
t = sys.stdin.read().strip()
print(json.loads(t)["state"] if t else "none")'
}

start_daemon "$CM_T/data" --store "$URL" --workers 1
req GET /v1/info
expect_eq "info store" "$(body_get store)" redis
[[ "$(body_get daemon_id)" =~ ^.+-[0-9a-f]{8}$ ]] || fail "daemon_id '$(body_get daemon_id)' is not HOST-8hex"
req GET /readyz
expect_eq "readyz with Redis up" "$CODE" 200
check "the durability is logged" grep -q '"event":"store.durability".*appendfsync always' "$DAEMON_LOG"

# ---- a job's keys
req POST /v1/jobs -H 'Content-Type: model/obj' -H 'Idempotency-Key: key-r1' --data-binary "@$CM_T/s12.obj"
expect_eq "POST" "$CODE" 202
A=$(body_get id)
expect_eq "job A" "$(wait_final "$A")" succeeded
expect_eq "A's record in Redis" "$(rec_state "$A")" succeeded
check "A's record has its idempotency key" bash -c "redis-cli -p $REDIS_PORT GET cm:job:$A:record | grep -q '\"idempotency_key\": \"key-r1\"'"
expect_eq "A is in the job set" "$(rcli SISMEMBER cm:jobs "$A")" 1
expect_eq "A's blobs" "$(rcli HKEYS "cm:job:$A:blobs" | sort | tr '\n' ' ')" "mesh preview.svg result.obj stats.json "
for k in $(rcli --scan --pattern "cm:job:$A:*"); do
    # the submission's orphan expiry (1 h) is gone: each key expires with
    # the default --result-ttl of 24 h (86400000 ms) counted from the end
    ttl=$(rcli PTTL "$k")
    check "$k expires with the result TTL, not the orphan expiry ($ttl ms)" \
        test "$ttl" -gt 3600000 -a "$ttl" -le 86400000
done
req GET "/v1/jobs/$A/result"
expect_eq "A's result" "$CODE" 200
expect_eq "one vt per vertex" "$(vt_count "$CM_T/body")" "$NV"
cp "$CM_T/body" "$CM_T/a.obj"

# ---- DELETE of a running job: nothing of it left
submit_obj "$CM_T/big.obj"
K=$JOB
wait_busy "$K" 300 || fail "the big job did not start solving"
check "K's upload is in Redis" test "$(keys "cm:job:$K:chunk:mesh:*")" -ge 1
req DELETE "/v1/jobs/$K"
expect_eq "DELETE" "$CODE" 204
expect_eq "no key of K left" "$(keys "cm:job:$K*")" 0
expect_eq "K is not in the job set" "$(rcli SISMEMBER cm:jobs "$K")" 0

# ---- Redis stopped
redis_stop TERM
t0=$(date +%s%N)
submit_obj "$CM_T/s12.obj"
t1=$(date +%s%N)
expect_eq "POST with Redis down" "$CODE" 503
expect_eq "its code" "$(fast_get code)" store_unavailable
[[ "$(header Retry-After)" =~ ^[0-9]+$ ]] || fail "503 store_unavailable without Retry-After"
(( (t1 - t0) / 1000000 < 2000 )) || fail "the 503 took $(( (t1 - t0) / 1000000 )) ms"
req GET /readyz
expect_eq "readyz with Redis down" "$CODE" 503
expect_eq "readyz code" "$(fast_get code)" store_unavailable
req GET "/v1/jobs/$A/result"
expect_eq "a result read with Redis down" "$CODE" 503
expect_eq "its code" "$(fast_get code)" store_unavailable
[[ "$(header Retry-After)" =~ ^[0-9]+$ ]] || fail "result 503 without Retry-After"
req GET "/v1/jobs/$A"
expect_eq "a status read with Redis down (the record is the job's state)" "$CODE" 503
expect_eq "its code" "$(fast_get code)" store_unavailable
[[ "$(header Retry-After)" =~ ^[0-9]+$ ]] || fail "status 503 without Retry-After"
req GET /healthz
expect_eq "alive" "$CODE" 200
redis_restart
ready=0
for i in $(seq 1 100); do req GET /readyz; [[ "$CODE" == 200 ]] && { ready=1; break; }; sleep 0.1; done
expect_eq "ready again within 10 s of Redis's return" "$ready" 1
req GET "/v1/jobs/$A/result"
expect_eq "A's result after the restart of Redis" "$CODE" 200
check "A's result is the same bytes" cmp -s "$CM_T/body" "$CM_T/a.obj"

# ---- a run that ends while Redis is down keeps its results
submit_obj "$CM_T/big.obj"
W=$JOB
wait_busy "$W" 300 || fail "job W did not start solving"
redis_stop TERM
for i in $(seq 1 600); do grep -q "\"event\":\"store.waiting\",\"job_id\":\"$W\"" "$DAEMON_LOG" && break; sleep 0.1; done
check "W waits for the store" grep -q "\"event\":\"store.waiting\",\"job_id\":\"$W\"" "$DAEMON_LOG"
sleep 1
redis_restart
# status reads are 503 until the daemon's connections are back (backoff up to 5 s)
for i in $(seq 1 100); do req GET /readyz; [[ "$CODE" == 200 ]] && break; sleep 0.1; done
expect_eq "ready again after Redis's second return" "$CODE" 200
expect_eq "W ends once Redis is back" "$(wait_final "$W" 120)" succeeded
req GET "/v1/jobs/$W/result"
expect_eq "W's result: one vt per vertex" "$(vt_count "$CM_T/body")" "$NBIG"
expect_eq "W's record in Redis" "$(rec_state "$W")" succeeded

# ---- Redis out of memory
rcli CONFIG SET maxmemory-policy noeviction >/dev/null
rcli CONFIG SET maxmemory 1 >/dev/null
submit_obj "$CM_T/s12.obj"
expect_eq "POST with Redis over maxmemory" "$CODE" 503
expect_eq "its code" "$(fast_get code)" store_unavailable
check "the detail names OOM" grep -q OOM "$CM_T/body"
sleep 1.1 # the readiness probe's cache
req GET /readyz
expect_eq "readyz with Redis over maxmemory" "$CODE" 503
rcli CONFIG SET maxmemory 0 >/dev/null
sleep 1.1
req GET /readyz
expect_eq "readyz after maxmemory 0" "$CODE" 200

# ---- kill -9 of the daemon mid-job: the next daemon runs it
submit_obj "$CM_T/big.obj"
C=$JOB
wait_busy "$C" 300 || fail "job C did not start solving"
stop_daemon KILL
expect_eq "C's record after the kill" "$(rec_state "$C")" running
start_daemon "$CM_T/data" --store "$URL" --workers 1 --drain-seconds 0.3 --lease-seconds 2
expect_eq "C completes on the next daemon" "$(wait_final "$C" 300)" succeeded
check "C was taken over after its lease" grep -q "\"event\":\"queue.reclaimed\",\"job_id\":\"$C\".*\"was_running\":true" "$DAEMON_LOG"
req GET "/v1/jobs/$A/result"
check "A's result after the daemon's restart" cmp -s "$CM_T/body" "$CM_T/a.obj"

# ---- drain: the running job goes back to queued in Redis
submit_obj "$CM_T/big.obj" '{"normalize": true}'
D=$JOB
wait_busy "$D" 300 || fail "job D did not start solving"
stop_daemon TERM
expect_eq "exit status of the drain" "$DAEMON_RC" 0
expect_eq "D's record after the drain" "$(rec_state "$D")" queued

# ---- kill -9 of Redis during submissions
start_daemon "$CM_T/data" --store "$URL" --workers 1 --queue-length 64 --lease-seconds 2
ACKED=()
for i in $(seq 1 24); do
    submit_obj "$CM_T/s12.obj"
    [[ "$CODE" == 202 ]] && ACKED+=("$JOB")
    [[ "$i" == 12 ]] && redis_stop KILL
    [[ "$i" == 18 ]] && redis_restart
    [[ "$i" -ge 18 && "$CODE" != 202 ]] && sleep 0.3
done
note "${#ACKED[@]} of 24 submissions answered 202 around the kill of Redis"
check "some answered 202 before the kill" test "${#ACKED[@]}" -ge 12
stop_daemon KILL # what is in Redis is all the next daemon knows
start_daemon "$CM_T/data" --store "$URL" --workers 1 --lease-seconds 2
for j in "${ACKED[@]}" "$D"; do
    expect_eq "acknowledged job $j completes" "$(wait_final "$j" 120)" succeeded
done
stop_daemon TERM

# ---- the TTL removes every key of a finished job
start_daemon "$CM_T/data" --store "redis://127.0.0.1:$REDIS_PORT/1" --result-ttl 1
submit_obj "$CM_T/s12.obj"
T=$JOB
expect_eq "job T" "$(wait_final "$T")" succeeded
check "T's keys exist" test "$(rcli -n 1 --scan --pattern "cm:job:$T:*" | wc -l)" -ge 3
for i in $(seq 1 50); do [[ "$(rcli -n 1 --scan --pattern "cm:job:$T:*" | wc -l)" == 0 ]] && break; sleep 0.1; done
expect_eq "no key of T after its TTL" "$(rcli -n 1 --scan --pattern "cm:job:$T:*" | wc -l)" 0
stop_daemon TERM

# ---- the TTL by Redis itself (EXPIRE): the job's daemon killed once the
# job is done, so no janitor holds it; its keys still go, and a new
# daemon does not find it
start_daemon "$CM_T/data" --store "redis://127.0.0.1:$REDIS_PORT/1" --result-ttl 2
submit_obj "$CM_T/s12.obj" "" -H 'Idempotency-Key: ttl-key-e'
E=$JOB
expect_eq "job E" "$(wait_final "$E")" succeeded
IK=$(rcli -n 1 --scan --pattern 'cm:idem:*' | head -n 1)
check "E's idempotency key exists" test -n "$IK"
ttl=$(rcli -n 1 PTTL "$IK")
check "E's idempotency key expires with it ($ttl ms)" test "$ttl" -gt 0 -a "$ttl" -le 2000
ttl=$(rcli -n 1 PTTL "cm:job:$E:record")
check "E's record expires in Redis ($ttl ms of 2000)" test "$ttl" -gt 0 -a "$ttl" -le 2000
ttl=$(rcli -n 1 PTTL "cm:job:$E:blobs")
check "E's blobs expire in Redis ($ttl ms)" test "$ttl" -gt 0 -a "$ttl" -le 2000
stop_daemon KILL
for i in $(seq 1 60); do [[ "$(rcli -n 1 --scan --pattern "cm:job:$E:*" | wc -l)" == 0 ]] && break; sleep 0.1; done
expect_eq "no key of E after its TTL, with no daemon running" "$(rcli -n 1 --scan --pattern "cm:job:$E:*" | wc -l)" 0
start_daemon "$CM_T/data" --store "redis://127.0.0.1:$REDIS_PORT/1" --result-ttl 2
req GET "/v1/jobs/$E"
expect_eq "E is not found by the next daemon" "$CODE" 404
expect_eq "and the jobs set no longer names it" "$(rcli -n 1 SISMEMBER cm:jobs "$E")" 0
expect_eq "no idempotency key is left" "$(rcli -n 1 --scan --pattern 'cm:idem:*' | wc -l)" 0
t0=$SECONDS
submit_obj "$CM_T/s12.obj" "" -H 'Idempotency-Key: ttl-key-e'
expect_eq "the key again makes a new job at once" "$CODE $((SECONDS - t0 <= 2))" "202 1"
check "a new job, not E" test "$JOB" != "$E"
stop_daemon TERM

# ---- rediss:// and passwords
"$CM_DAEMON" --listen 127.0.0.1:0 --data-dir "$CM_T/data" --store "rediss://127.0.0.1:$REDIS_PORT" 2>"$CM_T/tls.log"
expect_eq "rediss:// is refused at start" "$?" 1
check "the refusal names TLS and hiredis" grep -q 'rediss:// (TLS) is not supported.*hiredis' "$CM_T/tls.log"
rcli CONFIG SET requirepass 'pw-of-the-test-4711' >/dev/null
printf 'pw-of-the-test-4711\n' >"$CM_T/redis.pw"
"$CM_DAEMON" --listen 127.0.0.1:0 --data-dir "$CM_T/data" --store "$URL" 2>"$CM_T/noauth.log"
expect_eq "no password: the start fails" "$?" 1
check "the failure says NOAUTH" grep -q 'NOAUTH' "$CM_T/noauth.log"
start_daemon "$CM_T/data" --store "$URL" --redis-password-file "$CM_T/redis.pw"
submit_obj "$CM_T/s12.obj"
expect_eq "POST with the password" "$CODE" 202
expect_eq "the job" "$(wait_final "$JOB")" succeeded
stop_daemon TERM
check "the password is not in any log" bash -c "! grep -rq 'pw-of-the-test-4711' '$CM_T'/daemon.*.log '$CM_T/noauth.log'"
finish
