#!/usr/bin/env bash
# test_spec_solver.sh - the spec's "keep_folded" and "solver" members (the
# CLI's --keep-folded, --unweighted, --angle-margin, --theta-margin) reach
# the job: bad values are refused at submission with 400 and their JSON
# path; the margins a job ran with are the ones its statistics report; the
# canonical spec tells keep_folded apart for Idempotency-Key; and on
# bunny-bottomcut (../shared, skipped with exit 77 without it) a disk job
# with "crowding":"refuse", whose map stays folded, fails with code
# "folded" unless keep_folded is
# true, when it succeeds with the defects counted in its statistics.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

sample "$CM_T/s12.obj" 12
start_daemon "$CM_T/data" --workers 2

# ---- refusals at submission, with the path of the value
bad_spec() { # bad_spec SPEC PATH
    submit_obj "$CM_T/s12.obj" "$1"
    expect_eq "$1: status" "$CODE" 400
    expect_eq "$1: code" "$(body_get code)" bad_option
    expect_eq "$1: path" "$(body_get path)" "$2"
}
bad_spec '{"solver":{"angle_margin":0}}' '$.solver.angle_margin'
bad_spec '{"solver":{"angle_margin":-0.001}}' '$.solver.angle_margin'
bad_spec '{"solver":{"angle_margin":0.6}}' '$.solver.angle_margin'      # > pi/6
bad_spec '{"solver":{"theta_margin":1.6}}' '$.solver.theta_margin'      # > pi/2
bad_spec '{"solver":{"theta_margin":"1e-4"}}' '$.solver.theta_margin'
bad_spec '{"solver":{"unweighted":"yes"}}' '$.solver.unweighted'
bad_spec '{"solver":{"margin":0.01}}' '$.solver.margin'
bad_spec '{"solver":[]}' '$.solver'
bad_spec '{"keep_folded":1}' '$.keep_folded'
submit_obj "$CM_T/s12.obj" '{"solver":{"angle_margin":0.6}}'
check "the detail names the range" grep -q '(0, pi/6)' "$CM_T/body"

# ---- the margins and weights reach the solver
submit_obj "$CM_T/s12.obj" '{"solver":{"angle_margin":0.002,"theta_margin":0.0005,"unweighted":true}}'
expect_eq "solver spec accepted" "$CODE" 202
S=$JOB
submit_obj "$CM_T/s12.obj" '{}'
D=$JOB
expect_eq "job with solver margins" "$(wait_final "$S" 120)" succeeded
expect_eq "job with defaults" "$(wait_final "$D" 120)" succeeded
req GET "/v1/jobs/$S/stats"
cp "$CM_T/body" "$CM_T/s.stats.json"
req GET "/v1/jobs/$D/stats"
cp "$CM_T/body" "$CM_T/d.stats.json"
expect_eq "angle margin used" "$(jget "$CM_T/s.stats.json" angles.angle_margin)" 0.002
expect_eq "theta margin used" "$(jget "$CM_T/s.stats.json" angles.theta_margin)" 0.0005
DA=$(jget "$CM_T/d.stats.json" angles.angle_margin)
DT=$(jget "$CM_T/d.stats.json" angles.theta_margin)
[[ "$DA" != 0.002 && "$DA" != null && "$DT" != 0.0005 && "$DT" != null ]] ||
    fail "the default job reports margins $DA, $DT: the solver spec leaked or is missing"
note "margins: given 0.002, 0.0005; defaults $DA, $DT"

# ---- keep_folded is part of the payload for Idempotency-Key
post_key() { # post_key KEY FILE SPEC
    req POST /v1/jobs -H 'Content-Type: model/obj' -H "Idempotency-Key: $1" --data-binary "@$2" --url-query "spec=$3"
}
post_key kf "$CM_T/s12.obj" '{"boundary":"disk"}'
expect_eq "keyed POST" "$CODE" 202
K=$(body_get id)
post_key kf "$CM_T/s12.obj" '{"boundary":"disk","keep_folded":false,"solver":{}}'
expect_eq "defaults spelt out: the same payload" "$(body_get id)" "$K"
post_key kf "$CM_T/s12.obj" '{"boundary":"disk","keep_folded":true}'
expect_eq "keep_folded true: another payload" "$CODE" 409
post_key kf "$CM_T/s12.obj" '{"boundary":"disk","solver":{"unweighted":true}}'
expect_eq "unweighted: another payload" "$CODE" 409
expect_eq "keyed job" "$(wait_final "$K" 120)" succeeded

# ---- keep_folded on a mesh whose disk map folds
M="${CM_SHARED_MESHES:-}"
if [[ -z "$M" || ! -f "$M/bunny-bottomcut.obj" ]]; then
    echo "test_spec_solver: ../shared/data/meshes/bunny-bottomcut.obj not found: the keep_folded part is skipped"
    exit 77
fi
# (its conformal disk map is crowded below double precision: by default the
# crowding fallback spreads it into a valid map; "crowding":"refuse" keeps
# the conformal map, which folds)
submit_obj "$M/bunny-bottomcut.obj" '{"boundary":"disk","keep_folded":false,"crowding":"refuse"}'
expect_eq "bunny disk accepted" "$CODE" 202
F=$JOB
submit_obj "$M/bunny-bottomcut.obj" '{"boundary":"disk","keep_folded":true,"crowding":"refuse"}'
expect_eq "bunny disk keep_folded accepted" "$CODE" 202
KF=$JOB
submit_obj "$M/bunny-bottomcut.obj" '{"boundary":"disk"}'
expect_eq "bunny disk (default crowding) accepted" "$CODE" 202
SP=$JOB
expect_eq "folded map refused" "$(wait_final "$F" 300)" failed
req GET "/v1/jobs/$F"
expect_eq "error code" "$(body_get error.code)" folded
check "the detail points at keep_folded" grep -q keep_folded "$CM_T/body"
expect_eq "folded map kept" "$(wait_final "$KF" 300)" succeeded
req GET "/v1/jobs/$KF/stats"
FL=$(body_get quality.flipped_faces)
CO=$(body_get quality.collapsed_faces)
[[ "$FL" =~ ^[0-9]+$ && "$CO" =~ ^[0-9]+$ && $((FL + CO)) -gt 0 ]] ||
    fail "the kept map should count its defects, got flipped $FL, collapsed $CO"
note "bunny-bottomcut disk kept with $FL flipped and $CO collapsed faces"
req GET "/v1/jobs/$KF/result"
expect_eq "the kept map's result" "$CODE" 200
expect_eq "one vt per vertex of the result" "$(vt_count "$CM_T/body")" "$(vertex_count "$CM_T/body")"
expect_eq "crowded map spread" "$(wait_final "$SP" 300)" succeeded
req GET "/v1/jobs/$SP/stats"
expect_eq "spread: no flipped face" "$(body_get quality.flipped_faces)" 0
expect_eq "spread: no collapsed face" "$(body_get quality.collapsed_faces)" 0
LAMBDA=$(body_get repair.spread)
[[ "$LAMBDA" =~ ^[0-9.e+-]+$ ]] || fail "repair.spread should be a number, got '$LAMBDA'"
note "bunny-bottomcut disk spread with lambda $LAMBDA"
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
