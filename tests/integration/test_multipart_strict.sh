#!/usr/bin/env bash
# test_multipart_strict.sh - a multipart upload has at most one "mesh" and
# one "spec" part: a second one (curl -F mesh=@a -F mesh=@b) is refused with
# 400 bad_request naming the part, rather than running the first and
# silently dropping the other; no job is made for a refused upload. One of
# each still works, and the part names are matched exactly.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

sample "$CM_T/a.obj" 6
sample "$CM_T/b.obj" 8
start_daemon "$CM_T/data" --workers 1

# detail_has TEXT: the last problem's detail contains TEXT
detail_has() { [[ "$(body_get detail)" == *"$1"* ]]; }

req POST /v1/jobs -F "mesh=@$CM_T/a.obj;type=model/obj" -F "mesh=@$CM_T/b.obj;type=model/obj"
expect_eq "two mesh parts" "$CODE" 400
expect_eq "its code" "$(fast_get code)" bad_request
expect_eq "problem media type" "$(header Content-Type)" "application/problem+json"
check "the detail names the part: $(body_get detail)" detail_has 'the multipart body has two "mesh" parts'

req POST /v1/jobs -F "mesh=@$CM_T/a.obj;type=model/obj" -F 'spec={"boundary":"disk"};type=application/json' \
    -F 'spec={};type=application/json'
expect_eq "two spec parts" "$CODE" 400
expect_eq "its code" "$(fast_get code)" bad_request
check "the detail names the part: $(body_get detail)" detail_has 'the multipart body has two "spec" parts'

req POST /v1/jobs -F "mesh=@$CM_T/a.obj" -F "mesh=@$CM_T/a.obj" -F "mesh=@$CM_T/b.obj"
expect_eq "three mesh parts" "$CODE" 400
check "the detail counts them: $(body_get detail)" detail_has 'the multipart body has 3 "mesh" parts'

# the same bytes twice are refused too: the rule is about the request, not the content
req POST /v1/jobs -F "mesh=@$CM_T/a.obj" -F "mesh=@$CM_T/a.obj"
expect_eq "the same mesh twice" "$CODE" 400

req GET /v1/jobs
expect_eq "no job was made for the refused uploads" "$(body_get jobs.0.id)" null

# one of each: accepted and run
req POST /v1/jobs -F "mesh=@$CM_T/a.obj;type=model/obj" -F 'spec={"boundary":"disk"};type=application/json'
expect_eq "one mesh and one spec" "$CODE" 202
A=$(body_get id)
expect_eq "it runs" "$(wait_final "$A" 120)" succeeded
# names are case-sensitive (RFC 7578 form field names): "Mesh" is an unknown part, not a second mesh
req POST /v1/jobs -F "mesh=@$CM_T/a.obj" -F "Mesh=@$CM_T/b.obj"
expect_eq "a Mesh part beside mesh" "$CODE" 400
check "refused as an unexpected part: $(body_get detail)" detail_has 'unexpected multipart part "Mesh"'

req GET /v1/jobs
expect_eq "only the good job is listed" "$(body_get jobs.0.id) $(body_get jobs.1.id)" "$A null"
finish
