#!/usr/bin/env bash
# test_queue_full.sh - back-pressure: with --workers 1 --queue-length 1 and
# slow jobs, one runs, one waits, and the next submission is refused with
# 429 queue_full and a Retry-After (the refusal is made from the headers,
# before the upload is read); /readyz says 503 while the queue is full and
# 200 again once it drains; the refused job can be sent again and runs.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

slow_sample "$CM_T/slow.obj" 6   # seconds per run
sample "$CM_T/s12.obj" 12
start_daemon "$CM_T/data" --workers 1 --queue-length 1

submit_obj "$CM_T/slow.obj"
expect_eq "first job accepted" "$CODE" 202
A=$JOB
wait_busy "$A" 120 || fail "job A did not start"
submit_obj "$CM_T/slow.obj"
expect_eq "second job accepted (it waits)" "$CODE" 202
B=$JOB
# while A runs and B waits (the quick checks first: A runs for seconds only)
req GET "/v1/jobs/$A"
expect_eq "A still runs (else the checks below mean nothing)" "$(fast_get state)" running
req GET "/v1/jobs/$B"
expect_eq "B waits" "$(fast_get state)" queued
submit_obj "$CM_T/s12.obj"
expect_eq "third job while the queue is full" "$CODE" 429
expect_eq "its code" "$(fast_get code)" queue_full
[[ "$(header Retry-After)" =~ ^[1-9][0-9]*$ ]] || fail "429 without a positive Retry-After: '$(header Retry-After)'"
expect_eq "problem media type" "$(header Content-Type)" "application/problem+json"
req GET /readyz
expect_eq "readyz while full" "$CODE" 503
expect_eq "readyz code" "$(fast_get code)" queue_full
[[ -n "$(header Retry-After)" ]] || fail "readyz 503 without Retry-After"
req GET /metrics
expect_eq "queue depth metric" "$(metric circlemap_queue_depth)" 1
expect_eq "busy workers metric" "$(metric circlemap_workers_busy)" 1
# the same through multipart, and with an Idempotency-Key (decided after the key lookup)
req POST /v1/jobs -F "mesh=@$CM_T/s12.obj;type=model/obj"
expect_eq "multipart while full" "$CODE" 429
req POST /v1/jobs -H 'Content-Type: model/obj' -H 'Idempotency-Key: full-1' --data-binary "@$CM_T/s12.obj"
expect_eq "keyed while full" "$CODE" 429
[[ "$(header Retry-After)" =~ ^[1-9][0-9]*$ ]] || fail "keyed 429 without Retry-After"
req GET /healthz
expect_eq "healthz while full" "$CODE" 200
req GET /v1/info
expect_eq "queue capacity in /v1/info" "$(body_get limits.queue_capacity)" 1
req GET /metrics
check "429s counted" grep -q 'circlemap_http_requests_total{route="/v1/jobs",code="429"} 3$' "$CM_T/body"
req GET "/v1/jobs/$B"
expect_eq "B still waited through all that" "$(fast_get state)" queued

wait_state "$B" running 120 || fail "job B never started"
req GET /readyz
expect_eq "readyz once a place is free" "$CODE" 200
submit_obj "$CM_T/s12.obj"
expect_eq "resubmission accepted" "$CODE" 202
C=$JOB
for j in "$A" "$B" "$C"; do
    expect_eq "job $j ends" "$(wait_final "$j" 300)" succeeded
done
req GET /v1/jobs
expect_eq "three jobs, none lost" "$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["jobs"]))' "$CM_T/body")" 3

stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
