#!/usr/bin/env bash
# test_crash_restart.sh - durability: kill -9 in the middle of a job, start
# again on the same data directory: the interrupted job and the one queued
# behind it run to the end; a result finished before the crash is still
# served, byte for byte; nothing half-written is left behind. Then
# --max-attempts: a job interrupted that many times fails with a clear
# error instead of running forever.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

sample "$CM_T/s12.obj" 12
slow_sample "$CM_T/big.obj" 4  # seconds per run
NBIG=$(vertex_count "$CM_T/big.obj")
DATA="$CM_T/data"
start_daemon "$DATA" --workers 1

submit_obj "$CM_T/s12.obj"
F=$JOB
expect_eq "a job that finishes before the crash" "$(wait_final "$F")" succeeded
req GET "/v1/jobs/$F/result"
cp "$CM_T/body" "$CM_T/f_before.obj"

submit_obj "$CM_T/big.obj"
K=$JOB
submit_obj "$CM_T/s12.obj"
Q=$JOB
# kill once the big job is well into its run (past the topology stage)
wait_busy "$K" 300 || fail "the big job ended or never got past its topology stage before it could be interrupted"
stage=$(fast_get stage)
note "kill -9 while job $K is in stage $stage"
stop_daemon KILL
req GET /healthz
expect_eq "the daemon is gone" "$CODE" 000
python3 - "$DATA/jobs/$K/record.json" "$DATA/jobs/$Q/record.json" <<'EOF' || fail "records on disk after the crash are not running/queued"
import json, sys
assert json.load(open(sys.argv[1]))["state"] == "running"
assert json.load(open(sys.argv[2]))["state"] == "queued"
EOF

start_daemon "$DATA" --workers 1
check "recovery logged the interrupted job" grep -q "\"event\":\"job.recovered\",\"job_id\":\"$K\".*\"was_running\":true" "$DAEMON_LOG"
check "recovery summary" grep -q '"event":"recovery.done","finished":1,"queued":2,"failed":0' "$DAEMON_LOG"
req GET "/v1/jobs/$F/result"
expect_eq "finished result after the restart" "$CODE" 200
check "finished result unchanged" cmp -s "$CM_T/body" "$CM_T/f_before.obj"
expect_eq "interrupted job completes after the restart" "$(wait_final "$K" 600)" succeeded
expect_eq "queued job completes after the restart" "$(wait_final "$Q" 120)" succeeded
req GET "/v1/jobs/$K/result"
expect_eq "interrupted job's result: one vt per vertex" "$(vt_count "$CM_T/body")" "$NBIG"
req GET "/v1/jobs/$K/stats"
expect_eq "interrupted job's result: no flipped face" "$(body_get quality.flipped_faces)" 0
left=$(find "$DATA" -name '.*tmp*' | wc -l)
expect_eq "no temporary files left" "$left" 0
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0

# ---- --max-attempts 1: the next interruption fails the job for good
start_daemon "$DATA" --workers 1 --max-attempts 1
submit_obj "$CM_T/big.obj" '{"normalize": true}'
P=$JOB
wait_busy "$P" 300 || fail "job P did not start"
sleep 0.3
stop_daemon KILL
start_daemon "$DATA" --workers 1 --max-attempts 1
req GET "/v1/jobs/$P"
expect_eq "a job interrupted --max-attempts times" "$(body_get state)" failed
expect_eq "its error code" "$(body_get error.code)" internal
check "its error says why" grep -q 'max-attempts' "$CM_T/body"
req GET "/v1/jobs/$P/result"
expect_eq "result of the failed job" "$CODE" 409
expect_eq "its code" "$(body_get code)" job_failed
req GET "/v1/jobs/$K"
expect_eq "earlier jobs still served" "$(body_get state)" succeeded
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
