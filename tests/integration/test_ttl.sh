#!/usr/bin/env bash
# test_ttl.sh - expiry: with --result-ttl 2, a finished job is served with its expires_at until then, and afterwards it is
# gone: 404 (as for a job that never existed) for the status and the
# result, and its files are removed from the data directory by the
# janitor. Expiry also applies across a restart.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

sample "$CM_T/s12.obj" 12
DATA="$CM_T/data"
start_daemon "$DATA" --result-ttl 2

# two finished jobs (B, with a polygon boundary, takes longer, so it goes first)
submit_obj "$CM_T/s12.obj" '{"boundary":"polygon","corners":[{"vertex":397,"turning":120},{"vertex":421,"turning":120},{"vertex":445,"turning":120}]}'
B=$JOB
expect_eq "job B" "$(wait_final "$B")" succeeded
submit_obj "$CM_T/s12.obj"
A=$JOB
expect_eq "job A" "$(wait_final "$A")" succeeded
req GET "/v1/jobs/$A"
expect_eq "status before expiry" "$CODE" 200
python3 - "$CM_T/body" <<'EOF2' || fail "expires_at is not finished_at + 2 s"
import datetime, json, sys
d = json.load(open(sys.argv[1]))
f = lambda s: datetime.datetime.strptime(s, "%Y-%m-%dT%H:%M:%S.%fZ")
assert abs((f(d["expires_at"]) - f(d["finished_at"])).total_seconds() - 2) < 0.01, d
EOF2
req GET "/v1/jobs/$A/result"
expect_eq "result before expiry" "$CODE" 200
check "files before expiry" test -f "$DATA/jobs/$A/result.obj"

sleep 3.2
req GET "/v1/jobs/$A"
expect_eq "status after expiry" "$CODE" 404
req GET "/v1/jobs/$A/result"
expect_eq "result after expiry" "$CODE" 404
req GET "/v1/jobs/$B"
expect_eq "the other job expired too" "$CODE" 404
check "the janitor removed A's files" test ! -e "$DATA/jobs/$A"
check "the janitor removed B's files" test ! -e "$DATA/jobs/$B"
check "expiry is logged" grep -q "\"event\":\"job.expired\",\"job_id\":\"$A\"" "$DAEMON_LOG"
req GET /v1/jobs
expect_eq "the list is empty" "$(body_get jobs)" "[]"

# across a restart: finished under a long TTL, restarted with a short one
stop_daemon TERM
start_daemon "$DATA" --result-ttl 1h
submit_obj "$CM_T/s12.obj"
C=$JOB
expect_eq "job C" "$(wait_final "$C")" succeeded
stop_daemon TERM
sleep 1.2
start_daemon "$DATA" --result-ttl 1
req GET "/v1/jobs/$C"
expect_eq "expired at start-up" "$CODE" 404
sleep 0.8
check "its files are removed after the restart" test ! -e "$DATA/jobs/$C"
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
