#!/usr/bin/env bash
# test_openapi_conformance.sh - the daemon answers as api/openapi.json says.
#
# The OpenAPI document is written by hand (api/openapi.c); redocly lint
# (test_gltf_clients.sh) shows it is valid, this shows it is true. Real
# requests to two daemons cover every operation and the statuses the
# document lists for it: a plain one (--workers 1 --queue-length 1, to
# reach a full queue with slow jobs) and one with bearer tokens, an
# --max-upload just over the slow mesh and a short --job-timeout (401, 404 for another token's
# job, 413, a job that fails). Both kinds of statistics are exercised: one
# chart (Stats) and an atlas of several (AtlasStats: a closed tetrahedron
# as OBJ and as GLB, whose /stats has gltf_vertex_origin). Each exchange is recorded and
# tests/clients/check_responses.mjs checks it against the document: the
# operation and status are documented, every API header sent is documented
# with a value that fits, and a JSON body validates against its schema
# (Ajv) without members the schema does not name. A copy of the document
# without StatusDocument.expires_at must fail the check (negative control).
# Needs the npm clients (tests/clients/setup.sh: skipped without node/npm
# or the registry, except under CI=true).
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
source "$(dirname "${BASH_SOURCE[0]}")/../clients/setup.sh"
clients_setup
SRC="${CM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"

REC="$CM_T/records"
mkdir -p "$REC"
NREC=0
# rq NOTE METHOD PATH [CURL ARGS...]: req, then record the exchange.
rq() {
    local note="$1"
    shift
    : >"$CM_T/body" # curl leaves the file alone when there is no body (304, HEAD)
    req "$@"
    NREC=$((NREC + 1))
    local n
    n=$(printf '%03d' "$NREC")
    printf '{"method":"%s","url":"%s","note":"%s"}\n' "$1" "${2//\"/\\\"}" "${note//\"/\\\"}" >"$REC/$n.json"
    cp "$CM_T/headers" "$REC/$n.headers"
    cp "$CM_T/body" "$REC/$n.body"
}

sample "$CM_T/s12.obj" 12
sample "$CM_T/s10.obj" 10
obj_to_gltf "$CM_T/s10.obj" "$CM_T/s10.glb"
tetrahedron "$CM_T/tet.obj"
obj_to_gltf "$CM_T/tet.obj" "$CM_T/tet.glb"
slow_sample "$CM_T/slow.obj" 3
OBJ=(-H 'Content-Type: model/obj' --data-binary "@$CM_T/s12.obj")

# ---- daemon 1: no tokens -----------------------------------------------------
start_daemon "$CM_T/data1" --workers 1 --queue-length 1
for p in /healthz /readyz /metrics /v1/info /v1/openapi.json /v1/jobs; do
    rq "" GET "$p"
    expect_eq "GET $p" "$CODE" 200
    rq "" HEAD "$p"
    expect_eq "HEAD $p" "$CODE" 200
done

rq "wait for the end" POST /v1/jobs "${OBJ[@]}" -H 'Prefer: wait=60'
expect_eq "POST with Prefer: wait" "$CODE" 200
S=$(body_get id)
# The short wait must end before the job does, so it goes with the slow
# mesh (seconds of CPU): the 10-ring glTF sample finishes in about 9 ms in
# a Release build, inside the 10 ms wait, and was answered 200.
rq "a short wait" POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$CM_T/slow.obj" \
    -H 'Prefer: respond-async, wait=0.01'
expect_eq "POST with a short wait" "$CODE" 202
W=$(body_get id)
expect_eq "Preference-Applied as asked" "$(header Preference-Applied)" "wait=0.01"
rq "queued or running" GET "/v1/jobs/$W"
expect_eq "GET while not final" "$CODE" 200
[[ "$(fast_get state)" =~ ^(queued|running)$ ]] || fail "the slow job is $(fast_get state) right after a 10 ms wait"
expect_eq "the slow job" "$(wait_final "$W" 300)" succeeded
rq "a glTF upload" POST /v1/jobs -F "mesh=@$CM_T/s10.glb"
expect_eq "POST a glTF job" "$CODE" 202
G=$(body_get id)
expect_eq "$G" "$(wait_final "$G" 120)" succeeded
rq "" GET "/v1/jobs/$S"
expect_eq "GET succeeded job" "$CODE" 200
ETAG=$(header ETag)
rq "" HEAD "/v1/jobs/$S"
rq "etag matches" GET "/v1/jobs/$S" -H "If-None-Match: W/\"x\", $ETAG"
expect_eq "If-None-Match" "$CODE" 304
for p in result "result?format=obj" stats preview.svg; do
    rq "" GET "/v1/jobs/$S/$p"
    expect_eq "GET $p" "$CODE" 200
done
rq "" HEAD "/v1/jobs/$S/result"
rq "" HEAD "/v1/jobs/$S/stats"
rq "" HEAD "/v1/jobs/$S/preview.svg"
rq "OBJ upload as glb" GET "/v1/jobs/$S/result?format=glb"
expect_eq "an OBJ job as glb" "$CODE" 422
rq "" GET "/v1/jobs/$S/result?format=ply"
expect_eq "unknown format" "$CODE" 400
for fmt in glb gltf obj; do
    rq "" GET "/v1/jobs/$G/result?format=$fmt"
    expect_eq "glTF job as $fmt" "$CODE" 200
done
# atlases: a closed mesh by default, as OBJ and as GLB
rq "an atlas" POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$CM_T/tet.obj" -H 'Prefer: wait=60'
expect_eq "POST a closed OBJ, waiting" "$CODE" 200
expect_eq "the atlas job" "$(body_get state)" succeeded
TA=$(body_get id)
rq "an atlas (glTF)" POST /v1/jobs -H 'Content-Type: model/gltf-binary' --data-binary "@$CM_T/tet.glb" -H 'Prefer: wait=60'
expect_eq "POST a closed GLB, waiting" "$CODE" 200
TG=$(body_get id)
for id in "$TA" "$TG"; do
    rq "atlas" GET "/v1/jobs/$id"
    expect_eq "GET an atlas job" "$CODE" 200
    for p in result stats preview.svg; do
        rq "atlas" GET "/v1/jobs/$id/$p"
        expect_eq "GET an atlas's $p" "$CODE" 200
    done
done
rq "atlas" GET "/v1/jobs/$TG/stats"
cp "$CM_T/body" "$CM_T/tg-stats.json"
expect_eq "the GLB atlas's /stats lists the vertex origins" \
    "$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1])).get("gltf_vertex_origin", [])) > 0)' "$CM_T/tg-stats.json")" True
rq "atlas" GET "/v1/jobs/$TG"
expect_eq "the status document's stats leave the vertex origins out" "$(body_get stats.gltf_vertex_origin)" null
expect_eq "... and have the atlas" "$(body_get stats.atlas.charts)" "$(jget "$CM_T/tg-stats.json" atlas.charts)"
for fmt in glb gltf obj; do
    rq "atlas" GET "/v1/jobs/$TG/result?format=$fmt"
    expect_eq "glTF atlas as $fmt" "$CODE" 200
done

# idempotency
KEY=(-H 'Idempotency-Key: conformance-1')
rq "first keyed" POST /v1/jobs "${OBJ[@]}" "${KEY[@]}" -H 'Prefer: wait=60'
expect_eq "keyed POST" "$CODE" 200
rq "replay" POST /v1/jobs "${OBJ[@]}" "${KEY[@]}"
expect_eq "replay (the usual 202, though the job has ended)" "$CODE" 202
expect_eq "replay header" "$(header Idempotent-Replayed)" true
rq "replay with a wait" POST /v1/jobs "${OBJ[@]}" "${KEY[@]}" -H 'Prefer: wait=5'
expect_eq "replay with a wait: final at once" "$CODE" 200
expect_eq "replay header" "$(header Idempotent-Replayed)" true
rq "other payload" POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$CM_T/s10.obj" "${KEY[@]}"
expect_eq "same key, other payload" "$CODE" 409
rq "" POST /v1/jobs "${OBJ[@]}" -H "Idempotency-Key: $(printf 'k%.0s' $(seq 1 300))"
expect_eq "key too long" "$CODE" 400

# the list
rq "" GET "/v1/jobs?limit=1"
expect_eq "first page" "$CODE" 200
NEXT=$(body_get next)
[[ "$NEXT" != null ]] || fail "a page of 1 of several jobs without next"
rq "" GET "/v1/jobs?limit=1&cursor=$NEXT"
expect_eq "next page" "$CODE" 200
rq "" GET "/v1/jobs?cursor=nonsense"
expect_eq "bad cursor" "$CODE" 400
rq "" GET "/v1/jobs?limit=0"
expect_eq "bad limit" "$CODE" 400

# refusals
rq "" GET /v1/jobs/0123456789abcdef0123456789abcdef
expect_eq "unknown job" "$CODE" 404
rq "" GET /v1/jobs/not-an-id/stats
expect_eq "malformed id" "$CODE" 404
rq "" DELETE /v1/jobs/0123456789abcdef0123456789abcdef
expect_eq "DELETE unknown job" "$CODE" 404
rq "" PUT /v1/jobs "${OBJ[@]}"
expect_eq "PUT /v1/jobs" "$CODE" 405
rq "" POST /v1/info "${OBJ[@]}"
expect_eq "POST /v1/info" "$CODE" 405
rq "" DELETE "/v1/jobs/$S/result"
expect_eq "DELETE a result" "$CODE" 405
rq "" POST /v1/jobs -H 'Content-Type: text/plain' --data-binary "@$CM_T/s12.obj"
expect_eq "text/plain" "$CODE" 415
rq "" POST /v1/jobs -H 'Content-Type: multipart/form-data' --data-binary "@$CM_T/s12.obj"
expect_eq "multipart without boundary" "$CODE" 400
rq "" POST /v1/jobs -F 'spec={}'
expect_eq "multipart without mesh" "$CODE" 400
rq "" POST /v1/jobs "${OBJ[@]}" --url-query 'spec={"boundary":'
expect_eq "spec not JSON" "$CODE" 400
rq "" POST /v1/jobs "${OBJ[@]}" --url-query 'spec={"colour":"red"}'
expect_eq "unknown spec member" "$CODE" 400
rq "" POST /v1/jobs "${OBJ[@]}" --url-query \
    'spec={"boundary":"polygon","corners":[{"vertex":0,"turning":90},{"vertex":1,"turning":90},{"vertex":2,"turning":90}]}'
expect_eq "turning angles summing to 270" "$CODE" 422
rq "" POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$CM_T/tet.obj" --url-query 'spec={"charts":"single"}'
expect_eq "closed mesh as one chart" "$CODE" 422
rq "" POST /v1/jobs "${OBJ[@]}" --url-query 'spec={"atlas":{"padding":0}}'
expect_eq "atlas padding 0" "$CODE" 400

# a running job, a queued one, a full queue
submit_obj "$CM_T/slow.obj"
A=$JOB
wait_busy "$A" 120 || fail "the slow job did not start"
rq "queued" POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$CM_T/slow.obj"
expect_eq "second slow job waits" "$CODE" 202
B=$(body_get id)
rq "queue full" POST /v1/jobs "${OBJ[@]}"
expect_eq "queue full" "$CODE" 429
rq "queue full" GET /readyz
expect_eq "not ready" "$CODE" 503
rq "running" GET "/v1/jobs/$A"
rq "running" GET "/v1/jobs/$A/result"
expect_eq "result of a running job" "$CODE" 409
rq "queued" GET "/v1/jobs/$B/stats"
expect_eq "stats of a queued job" "$CODE" 409
rq "queued" DELETE "/v1/jobs/$B"
expect_eq "DELETE queued" "$CODE" 204
rq "running" DELETE "/v1/jobs/$A"
expect_eq "DELETE running" "$CODE" 204
stop_daemon TERM
expect_eq "daemon 1 exit status" "$DAEMON_RC" 0

# ---- daemon 2: tokens, small uploads, a short time limit -----------------------
printf 'alpha-token-1234\nbeta-token-5678\n' >"$CM_T/tokens"
MAXUP=$(( $(stat -c %s "$CM_T/slow.obj") + 65536 ))   # the slow mesh fits, big.obj does not
head -c $((MAXUP + 1)) /dev/zero >"$CM_T/big.obj"
start_daemon "$CM_T/data2" --token-file "$CM_T/tokens" --max-upload "$MAXUP" --job-timeout 1
ALPHA=(-H 'Authorization: Bearer alpha-token-1234')
BETA=(-H 'Authorization: Bearer beta-token-5678')
rq "no token" GET /v1/info
expect_eq "no token" "$CODE" 401
rq "wrong token" GET /v1/jobs -H 'Authorization: Bearer gamma'
expect_eq "wrong token" "$CODE" 401
rq "no token" POST /v1/jobs "${OBJ[@]}"
expect_eq "POST without a token" "$CODE" 401
for p in /healthz /readyz /v1/openapi.json; do
    rq "no token" GET "$p"
    expect_eq "$p without a token" "$CODE" 200
done
rq "" GET /v1/info "${ALPHA[@]}"
expect_eq "info with a token" "$CODE" 200
rq "too large" POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$CM_T/big.obj" "${ALPHA[@]}"
expect_eq "over --max-upload" "$CODE" 413
sample "$CM_T/s16.obj" 16
rq "" POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$CM_T/s16.obj" "${ALPHA[@]}"
expect_eq "alpha submits" "$CODE" 202
T=$(body_get id)
rq "another token's job" GET "/v1/jobs/$T" "${BETA[@]}"
expect_eq "beta cannot see it" "$CODE" 404
CURL_EXTRA=("${ALPHA[@]}")
expect_eq "alpha's job" "$(wait_final "$T" 120)" succeeded
CURL_EXTRA=()
# a job that passes the time limit (the 3 s mesh, --job-timeout 1) fails
rq "" POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$CM_T/slow.obj" "${ALPHA[@]}"
expect_eq "slow job accepted" "$CODE" 202
F=$(body_get id)
CURL_EXTRA=("${ALPHA[@]}")
expect_eq "slow job passes --job-timeout" "$(wait_final "$F" 120)" failed
CURL_EXTRA=()
rq "failed" GET "/v1/jobs/$F" "${ALPHA[@]}"
expect_eq "its error code" "$(body_get error.code)" canceled
rq "failed" GET "/v1/jobs/$F/result" "${ALPHA[@]}"
expect_eq "result of a failed job" "$CODE" 409
expect_eq "its code" "$(body_get code)" job_failed
stop_daemon TERM
expect_eq "daemon 2 exit status" "$DAEMON_RC" 0

# ---- the check ------------------------------------------------------------------
CM_CHECKS=$((CM_CHECKS + 1))
"$NODE" "$CLIENTS_DIR/check_responses.mjs" "$SRC/api/openapi.json" "$REC" >"$CM_T/check.txt" 2>&1 || {
    cat "$CM_T/check.txt" >&2
    fail "responses that api/openapi.json does not describe"
}
note "$(tail -n 1 "$CM_T/check.txt")"
pairs=$(sed -n 's/.* \([0-9]*\) distinct .*/\1/p' "$CM_T/check.txt")
CM_CHECKS=$((CM_CHECKS + 1))
(( pairs >= 45 )) || fail "only $pairs distinct (operation, status) pairs were exercised"
# negative control: the document without StatusDocument.expires_at
python3 - "$SRC/api/openapi.json" "$CM_T/no-expires.json" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
del d["components"]["schemas"]["StatusDocument"]["properties"]["expires_at"]
json.dump(d, open(sys.argv[2], "w"))
EOF
CM_CHECKS=$((CM_CHECKS + 1))
"$NODE" "$CLIENTS_DIR/check_responses.mjs" "$CM_T/no-expires.json" "$REC" >"$CM_T/check-neg.txt" 2>&1 &&
    fail "check_responses.mjs passed a document without StatusDocument.expires_at"
grep -q "expires_at" "$CM_T/check-neg.txt" || fail "the negative control failed for another reason: $(tail -n 3 "$CM_T/check-neg.txt")"
finish
