#!/usr/bin/env bash
# test_auth.sh - bearer tokens (--token-file): requests without a token or
# with an unknown one get 401 with WWW-Authenticate (the probes and the
# OpenAPI document stay open); a job is visible only to the token that made
# it (another token gets 404 for its status, result and DELETE, and does
# not see it in the list, also after a restart); idempotency keys are per
# token; tokens are never written to the data directory.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

sample "$CM_T/s12.obj" 12
printf '# tokens for the test\nalpha-token-1234\n\n  beta-token-5678  \n' >"$CM_T/tokens"
DATA="$CM_T/data"
start_daemon "$DATA" --token-file "$CM_T/tokens"
ALPHA=(-H 'Authorization: Bearer alpha-token-1234')
BETA=(-H 'Authorization: Bearer beta-token-5678')

for p in /v1/jobs /v1/info /metrics /v1/jobs/0123456789abcdef0123456789abcdef; do
    req GET "$p"
    expect_eq "GET $p without a token" "$CODE" 401
    expect_eq "its code" "$(body_get code)" unauthorized
    check "WWW-Authenticate on $p" grep -qi '^WWW-Authenticate: Bearer' "$CM_T/headers"
done
req GET /v1/jobs -H 'Authorization: Bearer gamma'
expect_eq "unknown token" "$CODE" 401
req GET /v1/jobs -H 'Authorization: Basic YWxwaGE6eA=='
expect_eq "not a bearer token" "$CODE" 401
req POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$CM_T/s12.obj"
expect_eq "POST without a token" "$CODE" 401
for p in /healthz /readyz /v1/openapi.json; do
    req GET "$p"
    expect_eq "$p needs no token" "$CODE" 200
done
req GET /v1/info "${ALPHA[@]}"
expect_eq "info with a token" "$CODE" 200
expect_eq "info says authentication is on" "$(body_get authentication)" true

submit_obj "$CM_T/s12.obj" "" "${ALPHA[@]}" -H 'Idempotency-Key: shared-key'
expect_eq "alpha submits" "$CODE" 202
A=$JOB
CURL_EXTRA=("${ALPHA[@]}")
expect_eq "alpha's job" "$(wait_final "$A")" succeeded
CURL_EXTRA=()
for p in "/v1/jobs/$A" "/v1/jobs/$A/result" "/v1/jobs/$A/stats" "/v1/jobs/$A/preview.svg"; do
    req GET "$p" "${BETA[@]}"
    expect_eq "beta GET $p" "$CODE" 404
    req GET "$p" "${ALPHA[@]}"
    expect_eq "alpha GET $p" "$CODE" 200
done
req DELETE "/v1/jobs/$A" "${BETA[@]}"
expect_eq "beta cannot delete it" "$CODE" 404
req GET /v1/jobs "${BETA[@]}"
expect_eq "beta's list is empty" "$(body_get jobs)" "[]"
req GET /v1/jobs "${ALPHA[@]}"
expect_eq "alpha's list has the job" "$(body_get jobs.0.id)" "$A"

# the same Idempotency-Key under another token is another job
submit_obj "$CM_T/s12.obj" "" "${BETA[@]}" -H 'Idempotency-Key: shared-key'
expect_eq "beta with alpha's key" "$CODE" 202
B=$JOB
[[ "$B" != "$A" ]] || fail "beta got alpha's job through the idempotency key"
check "no token in the data directory" bash -c "! grep -rq -e alpha-token -e beta-token '$DATA'"

stop_daemon TERM
start_daemon "$DATA" --token-file "$CM_T/tokens"
req GET "/v1/jobs/$A" "${BETA[@]}"
expect_eq "beta after a restart" "$CODE" 404
req GET "/v1/jobs/$A" "${ALPHA[@]}"
expect_eq "alpha after a restart" "$CODE" 200
CURL_EXTRA=("${BETA[@]}")
expect_eq "beta's job" "$(wait_final "$B")" succeeded
CURL_EXTRA=()
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0

# a missing token file stops the start-up
"$CM_DAEMON" --listen 127.0.0.1:0 --data-dir "$DATA" --token-file "$CM_T/missing" 2>"$CM_T/missing.log"
expect_eq "start-up without its token file" "$?" 1
check "names the file" grep -q 'missing' "$CM_T/missing.log"
finish
