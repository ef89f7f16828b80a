#!/usr/bin/env bash
# test_cancel.sh - DELETE /v1/jobs/{id}: a running job is canceled between
# two iterations of the pipeline (through its progress callback; the worker
# is free again long before the run would have ended), a client waiting on
# it with Prefer: wait sees state "canceled", its files are gone from the
# data directory when the 204 arrives, and later requests get 404. Also a
# queued job and a finished one.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

slow_sample "$CM_T/big.obj" 5  # seconds per run
sample "$CM_T/s12.obj" 12
DATA="$CM_T/data"
start_daemon "$DATA" --workers 1

# a client holding a Prefer: wait on the big job
curl -sS -o "$CM_T/waiter.json" -D "$CM_T/waiter.h" -H 'Content-Type: model/obj' -H 'Prefer: wait=60' \
    --data-binary "@$CM_T/big.obj" "$BASE/v1/jobs" &
WAITER=$!
for i in $(seq 1 200); do
    req GET /v1/jobs
    K=$(body_get jobs.0.id)
    [[ "$K" != null ]] && break
    sleep 0.05
done
[[ "$K" != null ]] || fail "the waiting client's job never appeared"
wait_busy "$K" 300 || fail "the big job did not start solving"
check "its files exist" test -f "$DATA/jobs/$K/record.json"
submit_obj "$CM_T/s12.obj"
Q=$JOB
expect_eq "a job waits behind it" "$(body_get state)" queued

t0=$(date +%s%N)
req DELETE "/v1/jobs/$K"
t1=$(date +%s%N)
expect_eq "DELETE of a running job" "$CODE" 204
note "DELETE of the running job answered in $(( (t1 - t0) / 1000000 )) ms"
check "its files are gone when the 204 arrives" test ! -e "$DATA/jobs/$K"
req GET "/v1/jobs/$K"
expect_eq "GET after DELETE" "$CODE" 404
req GET "/v1/jobs/$K/result"
expect_eq "result after DELETE" "$CODE" 404
req DELETE "/v1/jobs/$K"
expect_eq "DELETE again" "$CODE" 404
wait "$WAITER" || fail "the waiting client's curl failed"
expect_eq "the waiting client sees the cancellation" \
    "$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["state"])' "$CM_T/waiter.json")" canceled
check "with status 200 (final)" grep -q '^HTTP/1.1 200' "$CM_T/waiter.h"
check "the log has job.canceled for it" grep -q "\"event\":\"job.canceled\",\"job_id\":\"$K\",\"state\":\"canceled\",\"was\":\"running\"" "$DAEMON_LOG"
check "the run stopped" grep -q "\"event\":\"job.run_stopped\",\"job_id\":\"$K\"" "$DAEMON_LOG"
# the worker is free: the small job behind it runs now
expect_eq "the next job runs at once" "$(wait_final "$Q" 60)" succeeded

# ---- a queued job: taken out of the queue, never run
submit_obj "$CM_T/big.obj"
K2=$JOB
wait_busy "$K2" 300 || fail "K2 did not start"
submit_obj "$CM_T/s12.obj"
Q2=$JOB
req DELETE "/v1/jobs/$Q2"
expect_eq "DELETE of a queued job" "$CODE" 204
check "its files are gone" test ! -e "$DATA/jobs/$Q2"
check "it never started" bash -c "! grep -q '\"event\":\"job.started\",\"job_id\":\"$Q2\"' '$DAEMON_LOG'"
req DELETE "/v1/jobs/$K2"
expect_eq "DELETE of K2" "$CODE" 204

# ---- a finished job
req DELETE "/v1/jobs/$Q"
expect_eq "DELETE of a finished job" "$CODE" 204
check "its files are gone" test ! -e "$DATA/jobs/$Q"
req GET "/v1/jobs/$Q/stats"
expect_eq "its stats after DELETE" "$CODE" 404
req GET /v1/jobs
expect_eq "no job left" "$(body_get jobs)" "[]"
req GET /metrics
expect_eq "canceled counter" "$(metric 'circlemap_jobs_finished_total{state="canceled"}')" 3
left=$(find "$DATA/jobs" "$DATA/trash" -mindepth 1 | wc -l)
expect_eq "nothing left in the store" "$left" 0

stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
