#!/usr/bin/env bash
# test_basic.sh - every endpoint of circlemapd once, the happy paths:
# probes, info, the OpenAPI document, metrics; a raw OBJ upload polled to
# the end with its result (one vt per vertex), statistics (no flipped face)
# and preview; multipart with a spec; GLB and embedded .gltf uploads with
# the result in all three formats; the job list with pagination; ETag and
# If-None-Match; Retry-After; HEAD; Prefer: wait.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

sample "$CM_T/s12.obj" 12
sample "$CM_T/s14.obj" 14
slow_sample "$CM_T/s36.obj" 3
NV=$(vertex_count "$CM_T/s12.obj")
start_daemon "$CM_T/data" --workers 2

# ---- the re-exec with malloc's huge pages (progs/runtime_env.h): where the
# kernel has transparent huge pages and the caller did not choose, the
# running daemon's environment asks glibc for them
if grep -q '\[\(always\|madvise\)\]' /sys/kernel/mm/transparent_hugepage/enabled 2>/dev/null \
    && [[ "${GLIBC_TUNABLES:-}" != *glibc.malloc.hugetlb* ]]; then
    check "the daemon runs with glibc.malloc.hugetlb=1" \
        grep -qz '^GLIBC_TUNABLES=.*glibc\.malloc\.hugetlb=1' "/proc/$DAEMON_PID/environ"
else
    note "no transparent huge pages here (or GLIBC_TUNABLES chooses): the re-exec check does not apply"
fi

# ---- service endpoints
req GET /healthz
expect_eq "healthz status" "$CODE" 200
expect_eq "healthz body" "$(cat "$CM_T/body")" "ok"
req GET /readyz
expect_eq "readyz status" "$CODE" 200
req GET /v1/info
expect_eq "info status" "$CODE" 200
expect_eq "info version" "$(body_get version)" "0.1.0"
expect_eq "info workers" "$(body_get limits.workers)" 2
expect_eq "info queue capacity" "$(body_get limits.queue_capacity)" 64
expect_eq "info max upload" "$(body_get limits.max_upload_bytes)" 268435456
expect_eq "info max faces" "$(body_get limits.max_faces)" 5000000
req GET /v1/openapi.json
expect_eq "openapi status" "$CODE" 200
check "GET /v1/openapi.json serves api/openapi.json byte for byte" cmp -s "$CM_T/body" "$CM_SOURCE_DIR/api/openapi.json"
req GET /metrics
expect_eq "metrics status" "$CODE" 200
check "metrics has queue depth" grep -q '^circlemap_queue_depth 0$' "$CM_T/body"
check "metrics content type" grep -qi 'text/plain; version=0.0.4' "$CM_T/headers"

# ---- raw OBJ, no spec: 202, Location, ETag, Retry-After, then poll
submit_obj "$CM_T/s12.obj"
expect_eq "POST raw OBJ status" "$CODE" 202
[[ "$JOB" =~ ^[0-9a-f]{32}$ ]] || fail "job id '$JOB' is not 32 hex digits (128 random bits)"
expect_eq "Location" "$(header Location)" "/v1/jobs/$JOB"
ETAG0=$(header ETag)
[[ -n "$ETAG0" ]] || fail "no ETag on the 202"
[[ "$(header Retry-After)" =~ ^[0-9]+$ ]] || fail "no Retry-After on a queued job's 202"
state=$(body_get state)
# a free worker may have taken the job between the enqueue and the answer
[[ "$state" == queued || "$state" == running ]] || fail "a new job is $state"
if [[ "$state" == queued ]]; then
    expect_eq "queued job stage" "$(body_get stage)" "null"
    expect_eq "queued job started_at" "$(body_get started_at)" "null"
fi
J1=$JOB
expect_eq "job 1 ends" "$(wait_final "$J1")" "succeeded"
req GET "/v1/jobs/$J1"
expect_eq "final progress" "$(body_get progress)" "1.0"
expect_eq "final stage" "$(body_get stage)" "statistics"
expect_eq "links.result" "$(body_get links.result)" "/v1/jobs/$J1/result"
expect_eq "status doc carries stats" "$(body_get stats.quality.flipped_faces)" 0
[[ "$(body_get finished_at)" =~ ^20[0-9][0-9]-[0-9][0-9]-[0-9][0-9]T.*Z$ ]] || fail "finished_at is not RFC 3339"
[[ -z "$(header Retry-After)" ]] || fail "Retry-After sent for a finished job"
ETAG1=$(header ETag)
[[ "$ETAG1" != "$ETAG0" ]] || fail "the ETag did not change from queued to succeeded"
req GET "/v1/jobs/$J1" -H "If-None-Match: $ETAG1"
expect_eq "If-None-Match with the current ETag" "$CODE" 304
expect_eq "304 repeats the ETag" "$(header ETag)" "$ETAG1"
req GET "/v1/jobs/$J1" -H "If-None-Match: $ETAG0"
expect_eq "If-None-Match with an old ETag" "$CODE" 200
req HEAD "/v1/jobs/$J1"
expect_eq "HEAD status" "$CODE" 200
check "HEAD has no body" bash -c "! grep -q '\"id\"' '$CM_T/body'"

req GET "/v1/jobs/$J1/result"
expect_eq "result status" "$CODE" 200
expect_eq "result media type" "$(header Content-Type)" "model/obj"
expect_eq "Content-Disposition" "$(header Content-Disposition)" "attachment; filename=\"$J1.obj\""
expect_eq "one vt per vertex" "$(vt_count "$CM_T/body")" "$NV"
req GET "/v1/jobs/$J1/stats"
expect_eq "stats status" "$CODE" 200
expect_eq "stats: no flipped face" "$(body_get quality.flipped_faces)" 0
expect_eq "stats: triangles" "$(body_get input.triangles)" 864
req GET "/v1/jobs/$J1/preview.svg"
expect_eq "preview status" "$CODE" 200
expect_eq "preview media type" "$(header Content-Type)" "image/svg+xml"
check "preview is SVG" grep -q '<svg' "$CM_T/body"
req GET "/v1/jobs/$J1/result?format=glb"
expect_eq "an OBJ upload as glb" "$CODE" 422
expect_eq "its code" "$(body_get code)" "unsupported"
req GET "/v1/jobs/$J1/result?format=png"
expect_eq "unknown result format" "$CODE" 400

# ---- multipart with a spec (rectangle, corners chosen automatically)
req POST /v1/jobs -F "mesh=@$CM_T/s14.obj;type=model/obj" \
    -F 'spec={"boundary":"rectangle","normalize":true};type=application/json'
expect_eq "multipart POST" "$CODE" 202
J2=$(body_get id)
expect_eq "job 2 ends" "$(wait_final "$J2")" "succeeded"
req GET "/v1/jobs/$J2/stats"
expect_eq "rectangle: four corners chosen" "$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["choices"]["corner_vertices"]))' "$CM_T/body")" 4
req GET "/v1/jobs/$J2/result"
python3 - "$CM_T/body" <<'EOF' || fail "normalized UVs are not inside the unit square"
import sys
for line in open(sys.argv[1]):
    if line.startswith("vt "):
        u, v = map(float, line.split()[1:3])
        assert -1e-9 <= u <= 1 + 1e-9 and -1e-9 <= v <= 1 + 1e-9, line
EOF

# ---- glTF: GLB raw, .gltf (data: URI) multipart known by its file name only
obj_to_gltf "$CM_T/s12.obj" "$CM_T/s12.glb"
obj_to_gltf "$CM_T/s12.obj" "$CM_T/s12.gltf"
req POST /v1/jobs -H 'Content-Type: model/gltf-binary' --data-binary "@$CM_T/s12.glb"
expect_eq "POST GLB" "$CODE" 202
J3=$(body_get id)
req POST /v1/jobs -F "mesh=@$CM_T/s12.gltf;type=application/octet-stream;filename=mesh.gltf"
expect_eq "POST .gltf multipart" "$CODE" 202
J4=$(body_get id)
expect_eq "GLB job ends" "$(wait_final "$J3")" "succeeded"
expect_eq ".gltf job ends" "$(wait_final "$J4")" "succeeded"
req GET "/v1/jobs/$J3/result"
expect_eq "GLB result media type" "$(header Content-Type)" "model/gltf-binary"
cp "$CM_T/body" "$CM_T/r3.glb"
expect_eq "GLB result: vertices, TEXCOORD_0, binary" "$(gltf_info "$CM_T/r3.glb")" "$NV 1 1"
req GET "/v1/jobs/$J3/result?format=gltf"
expect_eq "GLB as .gltf media type" "$(header Content-Type)" "model/gltf+json"
cp "$CM_T/body" "$CM_T/r3.gltf"
expect_eq "GLB as .gltf" "$(gltf_info "$CM_T/r3.gltf")" "$NV 1 0"
req GET "/v1/jobs/$J3/result?format=obj"
expect_eq "GLB as OBJ: one vt per vertex" "$(vt_count "$CM_T/body")" "$NV"
req GET "/v1/jobs/$J4/result"
cp "$CM_T/body" "$CM_T/r4.gltf"
expect_eq ".gltf result stays .gltf" "$(gltf_info "$CM_T/r4.gltf")" "$NV 1 0"

# ---- Prefer: wait
req POST /v1/jobs -H 'Content-Type: model/obj' -H 'Prefer: wait=60' --data-binary "@$CM_T/s12.obj"
expect_eq "Prefer: wait on a quick job answers with the final document" "$CODE" 200
expect_eq "its state" "$(body_get state)" "succeeded"
expect_eq "Preference-Applied" "$(header Preference-Applied)" "wait=60"
J5=$(body_get id)
expect_eq "Location with Prefer: wait" "$(header Location)" "/v1/jobs/$J5"
req POST /v1/jobs -H 'Content-Type: model/obj' -H 'Prefer: wait=600' --data-binary "@$CM_T/s12.obj"
expect_eq "wait is capped at --max-wait" "$(header Preference-Applied)" "wait=60"
J6=$(body_get id)

# ---- Retry-After while queued or running: a slower job
submit_obj "$CM_T/s36.obj"
J7=$JOB
req GET "/v1/jobs/$J7"
state=$(body_get state)
[[ "$state" == queued || "$state" == running ]] || fail "a just-submitted slow job is $state"
[[ "$(header Retry-After)" =~ ^[0-9]+$ ]] || fail "no Retry-After while $state"
req GET "/v1/jobs/$J7/result"
expect_eq "result of an unfinished job" "$CODE" 409
expect_eq "its code" "$(body_get code)" "job_not_finished"
[[ "$(header Retry-After)" =~ ^[0-9]+$ ]] || fail "no Retry-After on job_not_finished"
# a running job's progress and stage move, and each change gives a new ETag
wait_busy "$J7" 120 || fail "the slow job never ran"
E_RUN=$(header ETag)
expect_eq "slow job ends" "$(wait_final "$J7" 300)" "succeeded"
[[ "$(header ETag)" != "$E_RUN" ]] || fail "the ETag did not change from running to succeeded"

# ---- the list: newest first, pages
ALL=("$J7" "$J6" "$J5" "$J4" "$J3" "$J2" "$J1")
req GET /v1/jobs
expect_eq "list status" "$CODE" 200
expect_eq "list newest first" "$(body_get jobs.0.id)" "$J7"
expect_eq "list without stats" "$(body_get jobs.0.stats)" "null"
expect_eq "one page holds all" "$(body_get next)" "null"
seen=()
cursor=""
for page in 1 2 3 4 5 6 7 8; do
    if [[ -z "$cursor" ]]; then req GET "/v1/jobs?limit=2"; else req GET "/v1/jobs?limit=2&cursor=$cursor"; fi
    expect_eq "page $page status" "$CODE" 200
    n=$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["jobs"]))' "$CM_T/body")
    for k in $(seq 0 $((n - 1))); do seen+=("$(body_get "jobs.$k.id")"); done
    cursor=$(body_get next)
    [[ "$cursor" == null ]] && break
    expect_eq "a full page before a next" "$n" 2
done
expect_eq "pages walk every job in order" "${seen[*]}" "${ALL[*]}"
req GET "/v1/jobs?limit=0"
expect_eq "limit 0" "$CODE" 400
req GET "/v1/jobs?cursor=garbage"
expect_eq "bad cursor" "$CODE" 400

# ---- metrics after work
req GET /metrics
expect_eq "succeeded count" "$(metric 'circlemap_jobs_finished_total{state="succeeded"}')" 7
expect_eq "jobs gauge" "$(metric 'circlemap_jobs{state="succeeded"}')" 7
check "stage histogram" grep -q '^circlemap_stage_duration_seconds_count{stage="energy"} 7$' "$CM_T/body"
check "requests by route and code" grep -q '^circlemap_http_requests_total{route="/v1/jobs",code="202"} ' "$CM_T/body"

# ---- one JSON log line per request and per job event
python3 - "$DAEMON_LOG" "$J1" <<'EOF' || fail "the log is not one JSON object per line with request and job events"
import json, sys
events = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
assert all("ts" in e and "level" in e and "event" in e for e in events)
reqs = [e for e in events if e["event"] == "request"]
assert any(e["path"] == "/v1/jobs" and e["status"] == 202 and e["method"] == "POST" for e in reqs)
mine = [e["event"] for e in events if e.get("job_id") == sys.argv[2] and e["event"].startswith("job.")]
assert mine[:3] == ["job.created", "job.started", "job.succeeded"], mine
EOF

stop_daemon TERM
expect_eq "exit status after SIGTERM" "$DAEMON_RC" 0
finish
