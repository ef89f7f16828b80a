#!/usr/bin/env bash
# test_drain.sh - SIGTERM: the daemon stops taking jobs (POST 503
# shutting_down with Retry-After, /readyz 503) but keeps answering status
# requests; the running job finishes within --drain-seconds; the queued one
# is not started and stays queued on disk; the exit status is 0 and the
# next start runs the queued job. With a short --drain-seconds a long job
# is stopped through its progress callback, written back as queued, and
# completed after the restart.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

slow_sample "$CM_T/mid.obj" 5   # seconds
sample "$CM_T/s12.obj" 12
DATA="$CM_T/data"

# ---- part 1: the running job finishes, the queued one waits for the next start
start_daemon "$DATA" --workers 1 --drain-seconds 60
submit_obj "$CM_T/mid.obj"
M=$JOB
submit_obj "$CM_T/s12.obj"
Q=$JOB
wait_busy "$M" 300 || fail "job M did not start"
kill -TERM "$DAEMON_PID"
for i in $(seq 1 100); do grep -q '"event":"drain.start"' "$DAEMON_LOG" && break; sleep 0.05; done
submit_obj "$CM_T/s12.obj"
expect_eq "POST while draining" "$CODE" 503
expect_eq "its code" "$(fast_get code)" shutting_down
[[ "$(header Retry-After)" =~ ^[0-9]+$ ]] || fail "503 without Retry-After"
req GET /readyz
expect_eq "readyz while draining" "$CODE" 503
expect_eq "readyz code" "$(fast_get code)" shutting_down
req GET "/v1/jobs/$M"
expect_eq "status requests still answered" "$CODE" 200
DAEMON_RC=0
wait "$DAEMON_PID" || DAEMON_RC=$?
expect_eq "exit status after the drain" "$DAEMON_RC" 0
python3 - "$DATA/jobs/$M/record.json" "$DATA/jobs/$Q/record.json" <<'EOF2' || fail "after the drain M should be succeeded and Q queued on disk"
import json, sys
assert json.load(open(sys.argv[1]))["state"] == "succeeded"
assert json.load(open(sys.argv[2]))["state"] == "queued"
EOF2
check "Q was never started" bash -c "! grep -q '\"event\":\"job.started\",\"job_id\":\"$Q\"' '$DAEMON_LOG'"
check "drain summary" grep -q '"event":"drain.done","requeued_running":0,"left_queued":1' "$DAEMON_LOG"

start_daemon "$DATA" --workers 1 --drain-seconds 1
expect_eq "the queued job runs after the restart" "$(wait_final "$Q")" succeeded
req GET "/v1/jobs/$M/result"
expect_eq "M's result is served" "$CODE" 200

# ---- part 2: a job longer than --drain-seconds is re-queued
submit_obj "$CM_T/mid.obj" '{"normalize": true}'
L=$JOB
wait_busy "$L" 300 || fail "the long job did not start solving"
t0=$(date +%s%N)
stop_daemon TERM
t1=$(date +%s%N)
expect_eq "exit status" "$DAEMON_RC" 0
note "drain with a running job took $(( (t1 - t0) / 1000000 )) ms (--drain-seconds 1)"
check "the long job was re-queued" grep -q "\"event\":\"job.requeued\",\"job_id\":\"$L\"" "$DAEMON_LOG"
check "drain summary" grep -q '"event":"drain.done","requeued_running":1' "$DAEMON_LOG"
python3 - "$DATA/jobs/$L/record.json" <<'EOF2' || fail "the re-queued job is not queued on disk"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["state"] == "queued" and r["attempts"] == 0 and r["started_us"] == 0, r
EOF2
start_daemon "$DATA" --workers 1
req GET "/v1/jobs/$L"
expect_eq "after the restart the long job is queued or running" \
    "$([[ "$(body_get state)" == queued || "$(body_get state)" == running ]] && echo yes)" yes
expect_eq "the long job completes after the restart" "$(wait_final "$L" 600)" succeeded
req GET "/v1/jobs/$L/stats"
expect_eq "its result has no flipped face" "$(body_get quality.flipped_faces)" 0

# ---- SIGINT drains the same way
stop_daemon INT
expect_eq "exit status after SIGINT" "$DAEMON_RC" 0
finish
