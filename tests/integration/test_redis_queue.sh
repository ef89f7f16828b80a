#!/usr/bin/env bash
# test_redis_queue.sh - three circlemapd on one Redis (a redis-server of
# the test's own, redis_lib.sh), sharing its queue (a Stream with a
# consumer group, leases of --lease-seconds 2, fencing tokens):
#  - jobs posted to each daemon run on some daemon, each exactly once
#    (one job.started and one job.succeeded in all the logs together), and
#    their records in Redis end succeeded;
#  - kill -9 of the daemon running a job: after the lease another daemon
#    takes the job over (queue.reclaimed) and finishes it; the record counts
#    two attempts; exactly one job.succeeded; the result (read from the
#    daemon that finished it) has one vt per vertex;
#  - kill -STOP of the daemon running a job, past the lease: another daemon
#    finishes it; kill -CONT: the paused daemon learns it lost the lease
#    (job.lease_lost) and writes nothing: the record and the result's
#    version in Redis are the ones of the first finish, and the paused
#    daemon never logs job.succeeded for it;
#  - --max-attempts counts runs on all daemons: a job whose daemon is
#    killed twice with --max-attempts 2 fails with the reason;
#  - the queue limit is the cluster's: with --queue-length 2 and every
#    worker busy, two jobs wait and the next POST is 429 on every daemon;
#  - drain: SIGTERM to the daemon running a job (--drain-seconds 0) hands
#    the job back at once: another daemon takes it in well under the lease.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
command -v redis-server >/dev/null || { echo "test_redis_queue: redis-server is not installed (scripts/install-deps.sh): skipped"; exit 77; }

sample "$CM_T/s12.obj" 12
slow_sample "$CM_T/big.obj" 4
NBIG=$(vertex_count "$CM_T/big.obj")
redis_start
URL="redis://127.0.0.1:$REDIS_PORT/0"
FLAGS=(--store "$URL" --workers 1 --lease-seconds 2 --queue-length 2 --drain-seconds 0)

# start_n, on, events: redis_lib.sh
# rec JOB MEMBER: a member of the job's record in Redis
rec() {
    rcli GET "cm:job:$1:record" | python3 -c 'import json, sys
t = sys.stdin.read().strip()
print(json.loads(t).get(sys.argv[1]) if t else "none")' "$2"
}
# wait_rec JOB STATE [SECONDS]: until the record says STATE
wait_rec() {
    local i
    for i in $(seq 1 $(( ${3:-120} * 10 ))); do
        [[ "$(rec "$1" state)" == "$2" ]] && return 0
        sleep 0.1
    done
    return 1
}
# runner JOB: the number of the daemon that started the job last (by the
# time stamps of the job.started lines of the current daemons' logs)
runner() {
    local n best="" bt="" t
    for n in 0 1 2; do
        t=$(grep -h "\"event\":\"job.started\",\"job_id\":\"$1\"" "${LOGS[$n]}" | tail -n 1 | sed 's/^{"ts":"\([^"]*\)".*/\1/')
        [[ -n "$t" && ( -z "$bt" || "$t" > "$bt" ) ]] && { best=$n; bt=$t; }
    done
    echo "$best"
}
# wait_running JOB: until a daemon has started it
wait_running() {
    local i
    for i in $(seq 1 600); do
        [[ -n "$(runner "$1")" && "$(rec "$1" state)" == running ]] && return 0
        sleep 0.05
    done
    return 1
}
# wait_started JOB: until a daemon has started it, then 1 s more (the
# record is written at the start of a run, not at each progress report)
wait_started() {
    local i
    for i in $(seq 1 600); do
        if [[ -n "$(runner "$1")" && "$(rec "$1" state)" == running ]]; then sleep 1; return 0; fi
        sleep 0.05
    done
    return 1
}

start_n 0
start_n 1
start_n 2

# ---- jobs posted to each daemon, each run exactly once
SMALL=()
for i in $(seq 0 8); do
    on $((i % 3))
    submit_obj "$CM_T/s12.obj"
    expect_eq "POST $i" "$CODE" 202
    SMALL+=("$JOB")
done
for j in "${SMALL[@]}"; do
    check "job $j ends succeeded in Redis" wait_rec "$j" succeeded 120
done
sleep 0.5
for j in "${SMALL[@]}"; do
    expect_eq "job $j started once" "$(events job.started "$j")" 1
    expect_eq "job $j succeeded once" "$(events job.succeeded "$j")" 1
done
ran_on=$(for j in "${SMALL[@]}"; do runner "$j"; done | sort -u | wc -l)
note "the 9 small jobs ran on $ran_on daemons"

# ---- kill -9 of the daemon running a job
on 0
submit_obj "$CM_T/big.obj"
K=$JOB
check "K starts" wait_started "$K"
H=$(runner "$K")
note "K runs on daemon $H: kill -9"
kill -9 "${PIDS[$H]}"
wait "${PIDS[$H]}" 2>/dev/null
check "another daemon finishes K" wait_rec "$K" succeeded 300
F=$(runner "$K")
[[ "$F" != "$H" ]] || fail "K finished on the daemon that was killed"
expect_eq "K's attempts" "$(rec "$K" attempts)" 2
expect_eq "K succeeded once" "$(events job.succeeded "$K")" 1
check "K was taken over" grep -q "\"event\":\"queue.reclaimed\",\"job_id\":\"$K\"" "${LOGS[$F]}"
on "$F"
req GET "/v1/jobs/$K/result"
expect_eq "K's result from daemon $F" "$CODE" 200
expect_eq "K's result: one vt per vertex" "$(vt_count "$CM_T/body")" "$NBIG"
start_n "$H"

# ---- kill -STOP past the lease, then -CONT
on 1
submit_obj "$CM_T/big.obj" '{"normalize": true}'
P=$JOB
check "P starts" wait_started "$P"
H=$(runner "$P")
note "P runs on daemon $H: kill -STOP"
kill -STOP "${PIDS[$H]}"
check "another daemon finishes P" wait_rec "$P" succeeded 300
F=$(runner "$P")
[[ "$F" != "$H" ]] || fail "P finished on the paused daemon"
V1=$(rcli HGET "cm:job:$P:blobs" result.obj)
T1=$(rec "$P" finished_us)
kill -CONT "${PIDS[$H]}"
lost=0
for i in $(seq 1 200); do
    grep -q "\"event\":\"job.lease_lost\",\"job_id\":\"$P\"" "${LOGS[$H]}" && { lost=1; break; }
    sleep 0.1
done
expect_eq "the paused daemon learns it lost P's lease" "$lost" 1
sleep 1
expect_eq "P's result is the first one" "$(rcli HGET "cm:job:$P:blobs" result.obj)" "$V1"
expect_eq "P's record is the first one" "$(rec "$P" finished_us)" "$T1"
expect_eq "P succeeded once" "$(events job.succeeded "$P")" 1
check "the paused daemon still serves" bash -c "curl -sf -o /dev/null ${BASES[$H]}/healthz"

# ---- the cluster's queue limit: every worker busy, two waiting, then 429
BUSY=()
for n in 0 1 2; do
    on "$n"
    submit_obj "$CM_T/big.obj" "{\"normalize\": true, \"boundary\": \"disk\"}"
    expect_eq "a long job on daemon $n" "$CODE" 202
    BUSY+=("$JOB")
done
for j in "${BUSY[@]}"; do check "job $j starts" wait_running "$j"; done
for i in 1 2; do
    on 0
    submit_obj "$CM_T/s12.obj" "{\"normalize\": true}"
    expect_eq "waiting job $i" "$CODE" 202
    BUSY+=("$JOB")
done
for n in 0 1 2; do
    on "$n"
    submit_obj "$CM_T/s12.obj"
    expect_eq "POST to daemon $n with 2 waiting in the cluster" "$CODE" 429
    [[ "$(header Retry-After)" =~ ^[0-9]+$ ]] || fail "429 without Retry-After"
done
on 0
req GET /v1/info
expect_eq "info queue depth (the cluster's)" "$(body_get limits.queue_depth)" 2

# ---- drain hands the running job back at once
# the long job started last has the most of its run left
J=""
for j in "${BUSY[2]}" "${BUSY[1]}" "${BUSY[0]}"; do
    [[ "$(rec "$j" state)" == running ]] && { J=$j; break; }
done
[[ -n "$J" ]] || fail "none of the three long jobs is running any more"
H=$(runner "$J")
t0=$(date +%s%N)
kill -TERM "${PIDS[$H]}"
wait "${PIDS[$H]}"
expect_eq "the drained daemon's exit status" "$?" 0
check "the drained daemon handed $J back" grep -q "\"event\":\"job.requeued\",\"job_id\":\"$J\"" "${LOGS[$H]}"
# at the drained daemon's exit the job is back: queued in its record, a
# new entry in the stream (waiting, not held by anyone)
expect_eq "$J's record after the drain" "$(rec "$J" state)" queued
entry=$(rcli XRANGE cm:queue - + | grep -B2 -x "$J" | head -n 1)
[[ "$entry" =~ ^[0-9]+-[0-9]+$ ]] || fail "no entry of $J in the stream after the drain"
expect_eq "its entry is waiting, held by no daemon" "$(rcli XPENDING cm:queue workers "$entry" "$entry" 1 | grep -c -- "$entry")" 0
for j in "${BUSY[@]}"; do check "job $j completes" wait_rec "$j" succeeded 300; done
check "another daemon took $J as a new delivery (no lease had to run out)" \
    bash -c "cat ${LOGS[*]} | grep -q '\"event\":\"queue.claimed\",\"job_id\":\"$J\".*\"reclaimed\":0'"
for j in "${BUSY[@]}"; do expect_eq "job $j succeeded once" "$(events job.succeeded "$j")" 1; done
start_n "$H"

# ---- --max-attempts across daemons
for n in 0 1 2; do kill -TERM "${PIDS[$n]}"; wait "${PIDS[$n]}"; done
FLAGS+=(--max-attempts 2)
start_n 0
start_n 1
on 0
submit_obj "$CM_T/big.obj" '{"normalize": true, "boundary": "disk"}'
M=$JOB
for round in 1 2; do
    check "M starts (run $round)" wait_started "$M"
    H=$(runner "$M")
    note "M run $round on daemon $H: kill -9"
    kill -9 "${PIDS[$H]}"
    wait "${PIDS[$H]}" 2>/dev/null
    start_n "$H"
    [[ "$round" == 1 ]] && { for i in $(seq 1 100); do [[ "$(rec "$M" attempts)" == 2 ]] && break; sleep 0.1; done; }
done
check "M fails after two cut-short runs" wait_rec "$M" failed 60
check "its error names --max-attempts" bash -c "redis-cli -p $REDIS_PORT GET cm:job:$M:record | grep -q 'max-attempts 2'"
finish
