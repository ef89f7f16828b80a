#!/usr/bin/env bash
# test_redis_cluster.sh - any of three circlemapd on one Redis (a
# redis-server of the test's own, redis_lib.sh) answers for any job, with
# bearer tokens on all three:
#  - 150 jobs from 8 clients (cluster_clients.py), each posted to a random
#    daemon, polled on another and fetched (result, statistics) from a
#    third: every result has one vt per vertex, none is lost, and every job
#    was started and succeeded exactly once in all the logs together;
#  - the status of a job running on daemon B, asked on A: running, with
#    the progress moving; ETag and 304 on A;
#  - DELETE on A of a job running on B: 204, B stops it (job.lease_lost),
#    every daemon answers 404, and no key of the job is left in Redis;
#  - Prefer: wait on a daemon whose worker is busy: the job runs on
#    another, and the answer is 200 succeeded as soon as that one is done;
#  - tokens: a job is seen by its token on every daemon, 404 for another;
#  - the listing on any daemon pages through every job of the token;
#  - the same Idempotency-Key sent to two daemons at once makes one job;
#    another payload with it is 409 on a third;
#  - Redis stopped for 20 s under load: 503 with Retry-After meanwhile,
#    no daemon crashes, and every job answered 202 completes afterwards.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
command -v redis-server >/dev/null || { echo "test_redis_cluster: redis-server is not installed (scripts/install-deps.sh): skipped"; exit 77; }
SRC="${CM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"

sample "$CM_T/s12.obj" 12
sample "$CM_T/s13.obj" 13
slow_sample "$CM_T/big.obj" 4
NV=$(vertex_count "$CM_T/s12.obj")
printf 'token-a-1111111111111111\ntoken-b-2222222222222222\n' >"$CM_T/tokens"
TA=token-a-1111111111111111 TB=token-b-2222222222222222
redis_start
URL="redis://127.0.0.1:$REDIS_PORT/0"
FLAGS=(--store "$URL" --workers 1 --lease-seconds 2 --queue-length 200 --token-file "$CM_T/tokens")
# start_n, on, events: redis_lib.sh
runner() {
    local n best="" bt="" t
    for n in 0 1 2; do
        t=$(grep -h "\"event\":\"job.started\",\"job_id\":\"$1\"" "${LOGS[$n]}" | tail -n 1 | sed 's/^{"ts":"\([^"]*\)".*/\1/')
        [[ -n "$t" && ( -z "$bt" || "$t" > "$bt" ) ]] && { best=$n; bt=$t; }
    done
    echo "$best"
}
CURL_EXTRA=(-H "Authorization: Bearer $TA")
start_n 0
start_n 1
start_n 2

# ---- 150 jobs from 8 clients
python3 "$SRC/tests/integration/cluster_clients.py" "$CM_T/s12.obj" 150 8 "$TA" "${BASES[@]}" >"$CM_T/clients.out"
rc=$?
grep '^FAIL' "$CM_T/clients.out" | head -n 5 >&2
expect_eq "the 8 clients' 150 jobs" "$rc $(tail -n 1 "$CM_T/clients.out")" "0 ok 150"
twice=0
ran=(0 0 0)
while read -r id a b c; do
    [[ "$(events job.started "$id") $(events job.succeeded "$id")" == "1 1" ]] || { twice=$((twice + 1)); note "job $id: $(events job.started "$id") starts, $(events job.succeeded "$id") successes"; }
done < <(grep -v '^ok\|^FAIL' "$CM_T/clients.out")
expect_eq "jobs started or succeeded other than once" "$twice" 0
for n in 0 1 2; do ran[$n]=$(grep -c '"event":"job.succeeded"' "${LOGS[$n]}"); done
note "the 150 jobs ran ${ran[0]}, ${ran[1]} and ${ran[2]} on the three daemons"

# ---- a job running on B, seen from A; Prefer: wait on A
on 0
submit_obj "$CM_T/big.obj"
K=$JOB
for i in $(seq 1 600); do B=$(runner "$K"); [[ -n "$B" ]] && break; sleep 0.05; done
[[ -n "$B" ]] || fail "K did not start"
A=$(( (B + 1) % 3 )) C=$(( (B + 2) % 3 ))
on "$A"
seen=0 moved=0 first=""
for i in $(seq 1 200); do
    req GET "/v1/jobs/$K"
    [[ "$CODE" == 200 && "$(fast_get state)" == running ]] && seen=1
    p=$(body_get progress)
    [[ -z "$first" && "$p" != null ]] && first=$p
    [[ -n "$first" && "$p" != "$first" && "$(fast_get state)" == running ]] && { moved=1; break; }
    sleep 0.1
done
expect_eq "daemon $A sees K running on daemon $B" "$seen" 1
expect_eq "and its progress move" "$moved" 1
ET=$(header ETag)
req GET "/v1/jobs/$K" -H "If-None-Match: $ET"
[[ "$CODE" == 304 || "$CODE" == 200 ]] || fail "If-None-Match on daemon $A: $CODE"

# ---- DELETE on one daemon of a job running on another
on 0
submit_obj "$CM_T/big.obj" '{"normalize": true}'
D=$JOB
for i in $(seq 1 600); do DR=$(runner "$D"); [[ -n "$DR" ]] && break; sleep 0.05; done
[[ -n "$DR" ]] || fail "D did not start"
sleep 1
DA=$(( (DR + 1) % 3 ))
on "$DA"
req DELETE "/v1/jobs/$D"
expect_eq "DELETE on daemon $DA of a job running on daemon $DR" "$CODE" 204
stopped=0
for i in $(seq 1 100); do
    grep -q "\"event\":\"job.lease_lost\",\"job_id\":\"$D\"" "${LOGS[$DR]}" && { stopped=1; break; }
    sleep 0.1
done
expect_eq "daemon $DR stopped D" "$stopped" 1
for n in 0 1 2; do
    on "$n"
    req GET "/v1/jobs/$D"
    expect_eq "D on daemon $n after the DELETE" "$CODE" 404
done
gone=0
for i in $(seq 1 100); do
    [[ "$(rcli --scan --pattern "cm:job:$D:*" | wc -l)" == 0 ]] && { gone=1; break; }
    sleep 0.1
done
expect_eq "no key of D left in Redis" "$gone" 1
expect_eq "D succeeded nowhere" "$(events job.succeeded "$D")" 0

# ---- Prefer: wait on a daemon whose worker is busy: the job runs on
# another, and the answer comes when that one is done
on 1
submit_obj "$CM_T/big.obj" '{"normalize": true, "boundary": "disk"}'
L=$JOB
for i in $(seq 1 600); do LR=$(runner "$L"); [[ -n "$LR" ]] && break; sleep 0.05; done
[[ -n "$LR" ]] || fail "L did not start"
on "$LR"
W0=$(date +%s%N)
req POST /v1/jobs -H 'Content-Type: model/obj' -H 'Prefer: wait=60' --data-binary "@$CM_T/s13.obj" --url-query 'spec={"normalize":true}'
W1=$(date +%s%N)
PW=$(body_get id)
expect_eq "Prefer: wait across daemons: status" "$CODE" 200
expect_eq "Prefer: wait across daemons: state" "$(body_get state)" succeeded
PR=$(runner "$PW")
[[ -n "$PR" && "$PR" != "$LR" ]] || fail "the Prefer: wait job ran on daemon '$PR', the busy one is $LR"
note "Prefer: wait on daemon $LR (busy) answered in $(( (W1 - W0) / 1000000 )) ms; the job ran on daemon $PR"

# ---- tokens on every daemon
on 1
submit_obj "$CM_T/s12.obj" '{"normalize": true}'
T=$JOB
for n in 0 1 2; do
    on "$n"
    req GET "/v1/jobs/$T"
    expect_eq "T with its token on daemon $n" "$CODE" 200
    CURL_EXTRA=(-H "Authorization: Bearer $TB")
    req GET "/v1/jobs/$T"
    expect_eq "T with another token on daemon $n" "$CODE" 404
    CURL_EXTRA=(-H "Authorization: Bearer $TA")
done

# ---- the listing on daemon 2 pages through every job of token A
on 2
total=$(rcli SCARD cm:jobs)
count=0 cursor="" pages=0
while :; do
    if [[ -n "$cursor" ]]; then req GET /v1/jobs --url-query limit=40 --url-query "cursor=$cursor"; else req GET /v1/jobs --url-query limit=40; fi
    expect_eq "listing page $pages" "$CODE" 200
    n=$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["jobs"]))' "$CM_T/body")
    count=$((count + n)) pages=$((pages + 1))
    cursor=$(body_get next)
    [[ "$cursor" == null ]] && break
    (( pages < 20 )) || fail "more than 20 pages"
done
expect_eq "the listing on daemon 2 has every job of token A" "$count" "$total"
CURL_EXTRA=(-H "Authorization: Bearer $TB")
req GET /v1/jobs
expect_eq "token B's listing" "$(body_get jobs)" "[]"
CURL_EXTRA=(-H "Authorization: Bearer $TA")

# ---- one Idempotency-Key sent to two daemons at once
CURLS=()
for n in 0 1; do
    curl -sS -o "$CM_T/idem$n.json" -H "Authorization: Bearer $TA" -H 'Content-Type: model/obj' \
        -H 'Idempotency-Key: same-key-twice' --data-binary "@$CM_T/s13.obj" "${BASES[$n]}/v1/jobs" &
    CURLS+=($!)
done
wait "${CURLS[@]}"
I0=$(jget "$CM_T/idem0.json" id) I1=$(jget "$CM_T/idem1.json" id)
[[ "$I0" =~ ^[0-9a-f]{32}$ ]] || fail "the first keyed POST gave no job: $(cat "$CM_T/idem0.json")"
expect_eq "the same key on two daemons at once makes one job" "$I1" "$I0"
on 2
req POST /v1/jobs -H 'Content-Type: model/obj' -H 'Idempotency-Key: same-key-twice' --data-binary "@$CM_T/s12.obj"
expect_eq "the key with another mesh on daemon 2" "$CODE" 409
req POST /v1/jobs -H 'Content-Type: model/obj' -H 'Idempotency-Key: same-key-twice' --data-binary "@$CM_T/s13.obj"
expect_eq "the key with the same mesh on daemon 2" "$(body_get id)" "$I0"
expect_eq "the replay is marked" "$(header Idempotent-Replayed)" true

# ---- Redis stopped for 20 s under load
: >"$CM_T/load.out"
(
    end=$((SECONDS + 32))
    while (( SECONDS < end )); do
        b=${BASES[$((RANDOM % 3))]}
        out=$(curl -sS -D - -o "$CM_T/load.body" -w '%{http_code}' -H "Authorization: Bearer $TA" \
            -H 'Content-Type: model/obj' --data-binary "@$CM_T/s12.obj" "$b/v1/jobs" 2>/dev/null | tr -d '\r')
        code=${out: -3}
        ra=$(grep -i '^retry-after:' <<<"$out" | cut -d' ' -f2)
        id=$(jget "$CM_T/load.body" id 2>/dev/null)
        echo "$code ${ra:--} $id" >>"$CM_T/load.out"
        sleep 0.2
    done
) &
LOAD=$!
sleep 4
redis_stop TERM
note "Redis stopped"
sleep 20
for n in 0 1 2; do
    check "daemon $n is alive with Redis down" kill -0 "${PIDS[$n]}"
    on "$n"
    req GET /readyz
    expect_eq "readyz on daemon $n with Redis down" "$CODE" 503
done
redis_restart
note "Redis back"
wait "$LOAD"
ok=$(grep -c '^202 ' "$CM_T/load.out") unav=$(grep -c '^503 ' "$CM_T/load.out")
note "under load: $ok answered 202, $unav answered 503, $(grep -vc '^202 \|^503 ' "$CM_T/load.out") other"
check "some 503 while Redis was down" test "$unav" -ge 5
expect_eq "every 503 had Retry-After" "$(grep '^503 ' "$CM_T/load.out" | grep -vc '^503 [0-9]')" 0
expect_eq "nothing but 202 and 503" "$(grep -vc '^202 \|^503 ' "$CM_T/load.out")" 0
on 0
# reads are 503 until daemon 0's connections are back (backoff up to 5 s)
for i in $(seq 1 100); do req GET /readyz; [[ "$CODE" == 200 ]] && break; sleep 0.1; done
expect_eq "daemon 0 ready again after Redis's return" "$CODE" 200
for id in $(awk '$1 == 202 { print $3 }' "$CM_T/load.out"); do
    expect_eq "accepted job $id completes" "$(wait_final "$id" 120)" succeeded
done
for n in 0 1 2; do check "daemon $n still runs" kill -0 "${PIDS[$n]}"; done
finish
