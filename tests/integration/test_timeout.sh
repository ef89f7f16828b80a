#!/usr/bin/env bash
# test_timeout.sh - the per-job time limit: with --job-timeout 1, a job
# that needs several seconds is stopped through its progress callback
# soon after the limit and fails with an error that says so (code
# "canceled", the limit and the stage in the detail); its result is 409
# job_failed; the worker is free again and a small job succeeds.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

slow_sample "$CM_T/big.obj" 4
sample "$CM_T/s12.obj" 12
start_daemon "$CM_T/data" --workers 1 --job-timeout 1

req GET /v1/info
expect_eq "info job_time_limit_s" "$(body_get limits.job_time_limit_s)" 1.0
submit_obj "$CM_T/big.obj"
K=$JOB
expect_eq "the slow job" "$(wait_final "$K" 300)" failed
req GET "/v1/jobs/$K"
expect_eq "error code" "$(body_get error.code)" canceled
check "the detail names the limit" grep -q 'job-timeout' "$CM_T/body"
expect_eq "error instance" "$(body_get error.instance)" "/v1/jobs/$K"
python3 - "$CM_T/body" <<'EOF2' || fail "the job ran far past its limit"
import datetime, json, sys
d = json.load(open(sys.argv[1]))
f = lambda s: datetime.datetime.strptime(s, "%Y-%m-%dT%H:%M:%S.%fZ")
run = (f(d["finished_at"]) - f(d["started_at"])).total_seconds()
print("test_timeout: stopped after %.2f s (limit 1 s)" % run)
assert 1.0 <= run < 3.0, run
EOF2
[[ "$(body_get stage)" != null ]] || fail "a failed job without the stage it failed in"
req GET "/v1/jobs/$K/result"
expect_eq "result of the failed job" "$CODE" 409
expect_eq "its code" "$(body_get code)" job_failed
req GET "/v1/jobs/$K/preview.svg"
expect_eq "preview of the failed job" "$CODE" 409
submit_obj "$CM_T/s12.obj"
expect_eq "a small job after it" "$(wait_final "$JOB")" succeeded
req GET /metrics
expect_eq "failed counter" "$(metric 'circlemap_jobs_finished_total{state="failed"}')" 1
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
