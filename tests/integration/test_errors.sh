#!/usr/bin/env bash
# test_errors.sh - every refusal of circlemapd with its status, problem
# document (application/problem+json, "code", "path"/"index"/"line" where
# they apply) and headers: 400 (bad spec with its JSON path, bad multipart,
# bad Idempotency-Key), 404, 405 with Allow, 413 (from Content-Length at
# once, and while a chunked upload arrives), 415, 422 (a closed mesh with
# "charts": "single" or a prescribed boundary, polygon angles summing to
# 350 degrees, a corner off the boundary, a malformed OBJ, more faces than
# --max-faces, an OBJ asked to become glTF, a glTF buffer outside the
# upload). The closed mesh that "charts": "single" refuses is taken by
# default and becomes an atlas of charts.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

sample "$CM_T/s12.obj" 12     # 864 triangles, 41 kB
sample "$CM_T/s20.obj" 20     # 2400 triangles, 113 kB
tetrahedron "$CM_T/tet.obj"
start_daemon "$CM_T/data" --workers 1 --max-upload 80000 --max-faces 2000

# problem CODE STATUS: the last response is a problem document with them
problem() {
    expect_eq "status" "$CODE" "$2"
    expect_eq "problem media type" "$(header Content-Type)" "application/problem+json"
    local got
    got=$(python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(d.get("code"), d.get("status"), d.get("type"), bool(d.get("title")))' "$CM_T/body")
    expect_eq "problem code, status, type, title" "$got" "$1 $2 tag:circlemap,2025:problem/$1 True"
}

# ---- 400: the spec
submit_obj "$CM_T/s12.obj" '{"boundary": '
problem parse 400
[[ "$(body_get line)" =~ ^[0-9]+$ ]] || fail "a JSON syntax error without its line"
submit_obj "$CM_T/s12.obj" '{"boundry": "disk"}'
problem bad_option 400
expect_eq "unknown member path" "$(body_get path)" '$.boundry'
submit_obj "$CM_T/s12.obj" '{"boundary": "polygon", "corners": [{"vertex": 400, "turning": "ninety"}]}'
problem bad_option 400
expect_eq "wrong type path" "$(body_get path)" '$.corners[0].turning'
req POST /v1/jobs -F "mesh=@$CM_T/s12.obj;type=model/obj" -F 'spec={"normalize": 1};type=application/json'
problem bad_option 400
expect_eq "multipart spec path" "$(body_get path)" '$.normalize'
expect_eq "instance" "$(body_get instance)" "/v1/jobs"
submit_obj "$CM_T/s12.obj" '{"charts": "many"}'
problem bad_option 400
expect_eq "charts path" "$(body_get path)" '$.charts'
submit_obj "$CM_T/s12.obj" '{"atlas": {"resolution": 8}}'
problem bad_option 400
expect_eq "atlas resolution path" "$(body_get path)" '$.atlas.resolution'
submit_obj "$CM_T/s12.obj" '{"chart_bounds": {"qc_p99": 0.5}}'
problem bad_option 400
expect_eq "chart bound path" "$(body_get path)" '$.chart_bounds.qc_p99'
submit_obj "$CM_T/s12.obj" '{"charts": "single", "chart_bounds": {"qc_mean": 1.1}}'
problem bad_option 400
expect_eq "chart bounds with one chart: path" "$(body_get path)" '$.chart_bounds'

# ---- 400: the request
req POST /v1/jobs -F 'spec={};type=application/json'
problem bad_request 400
req POST /v1/jobs -F "mesh=@$CM_T/s12.obj" -F "colour=blue"
problem bad_request 400
req POST /v1/jobs -H 'Content-Type: multipart/form-data; boundary=xyz' --data-binary 'not multipart at all'
problem bad_request 400
req POST /v1/jobs -H 'Content-Type: multipart/form-data' --data-binary 'x'
problem bad_request 400
req POST /v1/jobs -H 'Content-Type: model/obj' --data-binary ''
problem bad_request 400
LONGKEY=$(printf 'k%.0s' $(seq 1 300))
req POST /v1/jobs -H 'Content-Type: model/obj' -H "Idempotency-Key: $LONGKEY" --data-binary "@$CM_T/s12.obj"
problem bad_request 400

# ---- 404
req GET /v1/jobs/0123456789abcdef0123456789abcdef
problem not_found 404
req GET /v1/jobs/not-an-id/result
problem not_found 404
req DELETE /v1/jobs/0123456789abcdef0123456789abcdef
problem not_found 404
req GET /v2/jobs
problem not_found 404
req GET /v1/jobs/0123456789abcdef0123456789abcdef/nothing
problem not_found 404

# ---- 405 with Allow
req DELETE /v1/jobs
problem method_not_allowed 405
expect_eq "Allow on /v1/jobs" "$(header Allow)" "GET, HEAD, POST"
req POST /v1/jobs/0123456789abcdef0123456789abcdef
problem method_not_allowed 405
expect_eq "Allow on a job" "$(header Allow)" "GET, HEAD, DELETE"
req PUT /v1/info
problem method_not_allowed 405
expect_eq "Allow on /v1/info" "$(header Allow)" "GET, HEAD"
req POST /metrics
problem method_not_allowed 405

# ---- 413: Content-Length over the limit is refused before the body is read
req POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$CM_T/s20.obj"
problem payload_too_large 413
# ... and a chunked upload (no Content-Length) is cut off while it arrives
req POST /v1/jobs -H 'Content-Type: model/obj' -H 'Transfer-Encoding: chunked' --data-binary "@$CM_T/s20.obj"
problem payload_too_large 413
req GET /v1/info
expect_eq "info max_upload_bytes" "$(body_get limits.max_upload_bytes)" 80000

# ---- 415
req POST /v1/jobs -H 'Content-Type: text/plain' --data-binary "@$CM_T/s12.obj"
problem unsupported_media_type 415
req POST /v1/jobs --data-binary "@$CM_T/s12.obj"
problem unsupported_media_type 415
req POST /v1/jobs -H 'Content-Type: application/octet-stream' --data-binary "@$CM_T/s12.obj"
problem unsupported_media_type 415

# ---- 422: meshes and boundaries that cannot be parameterized
# a closed mesh, refused at submission where one disk is needed: with
# "charts": "single" and with a prescribed boundary
submit_obj "$CM_T/tet.obj" '{"charts": "single"}'
problem closed_surface 422
submit_obj "$CM_T/tet.obj" '{"boundary": "disk"}'
problem closed_surface 422
# the rim of the 12-ring sample is its last 72 vertices (6 per ring step):
# 0-based 397..468; four of them with turning angles summing to 350
submit_obj "$CM_T/s12.obj" '{"boundary":"polygon","corners":[{"vertex":397,"turning":90},{"vertex":415,"turning":90},{"vertex":433,"turning":90},{"vertex":451,"turning":80}]}'
expect_eq "angle sum status" "$CODE" 422
# bad_option today (api/spec.c); infeasible if the spec parser reports sums that way
[[ "$(body_get code)" == bad_option || "$(body_get code)" == infeasible ]] || fail "angle sum code $(body_get code)"
expect_eq "angle sum path" "$(body_get path)" '$.corners'
check "the detail names the sum" grep -q '350' "$CM_T/body"
submit_obj "$CM_T/s12.obj" '{"boundary":"polygon","corners":[{"vertex":0,"turning":90},{"vertex":415,"turning":90},{"vertex":433,"turning":90},{"vertex":451,"turning":90}]}'
expect_eq "a corner at the centre vertex" "$CODE" 422
expect_eq "its index names the corner" "$(body_get index)" 0
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n' >"$CM_T/bad.obj"
submit_obj "$CM_T/bad.obj"
problem parse 422
expect_eq "OBJ parse error line" "$(body_get line)" 4
sample "$CM_T/s19.obj" 19    # 2166 triangles > --max-faces 2000, 98 kB > --max-upload: make it smaller
python3 - "$CM_T/s19.obj" "$CM_T/s19small.obj" <<'EOF'
import sys
with open(sys.argv[2], "w") as out:
    for line in open(sys.argv[1]):
        p = line.split()
        if p and p[0] == "v":
            out.write("v %.5g %.5g %.5g\n" % tuple(float(x) for x in p[1:4]))
        else:
            out.write(line)
EOF
submit_obj "$CM_T/s19small.obj"
problem unsupported 422
check "the detail names the limit" grep -q 'max-faces' "$CM_T/body"
req POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$CM_T/s12.obj" --url-query 'spec={"output":"glb"}'
problem unsupported 422
# a .gltf whose buffer is an external file: refused, nothing outside the upload is read
obj_to_gltf "$CM_T/s12.obj" "$CM_T/ext.gltf"
python3 - "$CM_T/ext.gltf" <<'EOF2'
import json, sys
d = json.load(open(sys.argv[1]))
d["buffers"][0]["uri"] = "../../../etc/passwd"
json.dump(d, open(sys.argv[1], "w"))
EOF2
req POST /v1/jobs -H 'Content-Type: model/gltf+json' --data-binary "@$CM_T/ext.gltf"
problem unsupported 422
check "the detail names the URI" grep -q 'passwd' "$CM_T/body"

# nothing of the refused submissions was kept
req GET /v1/jobs
expect_eq "no job was made" "$(body_get jobs)" "[]"
n=$(find "$CM_T/data/jobs" -mindepth 1 | wc -l)
expect_eq "nothing stored" "$n" 0

# a valid request still works after all that
submit_obj "$CM_T/s12.obj"
expect_eq "valid submission" "$CODE" 202
expect_eq "and it succeeds" "$(wait_final "$JOB")" succeeded

# the closed mesh by default: an atlas of charts
submit_obj "$CM_T/tet.obj"
expect_eq "the closed mesh with the default spec" "$CODE" 202
expect_eq "and it succeeds" "$(wait_final "$JOB")" succeeded
req GET "/v1/jobs/$JOB/result"
expect_eq "its result" "$CODE" 200
cp "$CM_T/body" "$CM_T/tet-atlas.obj"
req GET "/v1/jobs/$JOB/stats"
cp "$CM_T/body" "$CM_T/tet-atlas.json"
atlas_check tetrahedron "$CM_T/tet.obj" "$CM_T/tet-atlas.obj" "$CM_T/tet-atlas.json"
req GET "/v1/jobs/$JOB/preview.svg"
expect_eq "its preview" "$CODE" 200
check "the preview is an SVG" is_svg "$CM_T/body"

req GET /metrics
check "422s are counted" grep -q 'circlemap_http_requests_total{route="/v1/jobs",code="422"} ' "$CM_T/body"
check "413s are counted" grep -q 'circlemap_http_requests_total{route="/v1/jobs",code="413"} 2$' "$CM_T/body"

stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
