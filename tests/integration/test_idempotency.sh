#!/usr/bin/env bash
# test_idempotency.sh - Idempotency-Key on POST /v1/jobs: the same key with
# the same payload (mesh bytes and canonical spec) gives back the job made
# the first time (also when the spec is written differently but means the
# same, when four clients send it at once, and after a restart); the same
# key with a different mesh or spec is refused with 409
# idempotency_conflict; another key makes another job.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

sample "$CM_T/s12.obj" 12
sample "$CM_T/s13.obj" 13
DATA="$CM_T/data"
start_daemon "$DATA"

post() { # post KEY FILE SPEC
    req POST /v1/jobs -H 'Content-Type: model/obj' -H "Idempotency-Key: $1" --data-binary "@$2" --url-query "spec=$3"
}

post key-1 "$CM_T/s12.obj" '{"boundary":"disk"}'
expect_eq "first POST" "$CODE" 202
A=$(body_get id)
post key-1 "$CM_T/s12.obj" '{"boundary":"disk"}'
expect_eq "replay status" "$CODE" 202
expect_eq "replay gives the same job" "$(body_get id)" "$A"
expect_eq "replay is marked" "$(header Idempotent-Replayed)" true
expect_eq "replay Location" "$(header Location)" "/v1/jobs/$A"
post key-1 "$CM_T/s12.obj" '{ "triangulation": "intrinsic",  "boundary": "disk" }'
expect_eq "the same spec written differently is the same payload" "$(body_get id)" "$A"
post key-1 "$CM_T/s12.obj" '{"boundary":"natural"}'
expect_eq "same key, other spec" "$CODE" 409
expect_eq "its code" "$(body_get code)" idempotency_conflict
post key-1 "$CM_T/s13.obj" '{"boundary":"disk"}'
expect_eq "same key, other mesh" "$CODE" 409
post key-2 "$CM_T/s12.obj" '{"boundary":"disk"}'
expect_eq "other key" "$CODE" 202
B=$(body_get id)
[[ "$B" != "$A" ]] || fail "another key gave the same job"

# a replay of a finished job answers at once, with Prefer: wait too
expect_eq "job A ends" "$(wait_final "$A")" succeeded
req POST /v1/jobs -H 'Content-Type: model/obj' -H 'Idempotency-Key: key-1' -H 'Prefer: wait=10' \
    --data-binary "@$CM_T/s12.obj" --url-query 'spec={"boundary":"disk"}'
expect_eq "replay of a finished job with Prefer: wait" "$CODE" 200
expect_eq "its state" "$(body_get state)" succeeded

# four clients at once with a fresh key: one job
pids=()
for c in 1 2 3 4; do
    curl -sS -o "$CM_T/par$c.json" -H 'Content-Type: model/obj' -H 'Idempotency-Key: key-par' \
        --data-binary "@$CM_T/s13.obj" "$BASE/v1/jobs" &
    pids+=($!)
done
for p in "${pids[@]}"; do wait "$p" || fail "a concurrent POST failed"; done
ids=$(for c in 1 2 3 4; do python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["id"])' "$CM_T/par$c.json"; done | sort -u)
expect_eq "concurrent replays made one job" "$(echo "$ids" | wc -l)" 1
P=$ids
req GET /v1/jobs
expect_eq "three jobs in all" "$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["jobs"]))' "$CM_T/body")" 3
check "the key is stored with the job" grep -q '"idempotency_key": "key-1"' "$DATA/jobs/$A/record.json"

# after a restart, from the record
stop_daemon TERM
start_daemon "$DATA"
post key-1 "$CM_T/s12.obj" '{"boundary":"disk"}'
expect_eq "replay after a restart" "$(body_get id)" "$A"
post key-1 "$CM_T/s13.obj" '{"boundary":"disk"}'
expect_eq "conflict after a restart" "$CODE" 409
req POST /v1/jobs -H 'Content-Type: model/obj' -H 'Idempotency-Key: key-par' --data-binary "@$CM_T/s13.obj"
expect_eq "concurrent key after a restart" "$(body_get id)" "$P"

# a deleted job frees its key
req DELETE "/v1/jobs/$A"
expect_eq "DELETE" "$CODE" 204
post key-1 "$CM_T/s13.obj" '{"boundary":"disk"}'
expect_eq "the key is free after DELETE" "$CODE" 202
[[ "$(body_get id)" != "$A" ]] || fail "a deleted job came back"
for j in "$B" "$P" "$(body_get id)"; do wait_final "$j" >/dev/null; done
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
