#!/usr/bin/env bash
# test_memory_budget.sh - --max-memory (server/memory_budget.h) against
# measured memory, with meshes made from ../shared (skipped, exit 77,
# without it):
#
#   1. the model against the CLI: `circlemap --dry-run`'s peak_bytes is
#      never under the peak the CLI then reaches (VmHWM, the ru_maxrss of
#      the finished child) by more than 10 %, for the shared disks and
#      camelhead subdivided once, natural boundary, and for a few with disk
#      and rectangle (the larger meshes' figures, which take minutes, are
#      test_server_memory_budget's table);
#   2. a daemon with --max-memory 1500M --workers 2 given two ~800K-face
#      jobs (camelhead x64 cut to 800K faces with tools/grow_patch.py; each
#      estimated under 1500M, both together over it; "charts": "single",
#      the one-chart run the model was fitted to: by default this disk's
#      natural map misses the chart bounds and the atlas maps it 21 times
#      into 6 charts, 160 s a job instead of one map, which two jobs in a
#      row would take past the poll's 300 s) runs them one at a
#      time: polled every 0.2 s, never both running, the second seen
#      queued with waiting_for "memory" while the first runs, /v1/info
#      showing the budget and the first job's estimate in use; both
#      succeed; the daemon's VmHWM stays under 1.5 GB (1.5e9 bytes) and
#      its growth over the idle daemon is not above the estimate by more
#      than 10 %;
#   3. camelhead x64 (1.45M faces), estimated over 1500M, is refused with
#      422 too_large, whose detail gives the dry run's estimate and the
#      budget;
#   4. a job accepted under a large budget and recovered after kill -9 by
#      a daemon whose budget it exceeds alone fails with too_large instead
#      of running, while a small job recovered with it succeeds.
#
# The subdivided meshes are cached in $CM_MESH_CACHE (default
# ${TMPDIR:-/tmp}/circlemap-mesh-cache), since making them takes longer
# than the rest of the test.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
# Resident memory of a sanitizer build is mostly the sanitizer's (shadow
# memory, the quarantine of freed blocks): its figures say nothing about the
# daemon's, so this test runs in the Release stage only.
if [[ "${CM_SANITIZED:-0}" == 1 ]]; then
    echo "test_memory_budget: a sanitizer build (CM_SANITIZED=1): memory figures not meaningful, skipped (run in the Release stage)"
    exit 77
fi
need_tools
M="${CM_SHARED_MESHES:-}"
SUB="$M/../../tools/subdivide.py"
if [[ -z "$M" || ! -f "$M/camelhead.obj" || ! -f "$SUB" ]]; then
    echo "test_memory_budget: ../shared (meshes, tools/subdivide.py) not found: skipped"
    exit 77
fi
[[ -x "${CM_CLI:-}" ]] || fail "CM_CLI (${CM_CLI:-unset}) is needed"
SRC="${CM_SOURCE_DIR:?CM_SOURCE_DIR is set by ctest}"
CACHE="${CM_MESH_CACHE:-${TMPDIR:-/tmp}/circlemap-mesh-cache}"
mkdir -p "$CACHE" || fail "cannot make $CACHE"

# cached NAME TOOL IN COUNT: $CACHE/NAME made by `python3 TOOL IN OUT COUNT`
# unless it is there; written under a temporary name and moved into place,
# so a concurrent or interrupted run never sees half a file.
cached() {
    local f="$CACHE/$1"
    if [[ ! -s "$f" ]]; then
        python3 "$2" "$3" "$f.$$.tmp" "$4" >/dev/null || fail "$2 $3 $4 failed"
        mv "$f.$$.tmp" "$f"
    fi
    echo "$f"
}
X4=$(cached camelhead-x4.obj "$SUB" "$M/camelhead.obj" 1)
X64=$(cached camelhead-x64.obj "$SUB" "$M/camelhead.obj" 3)
P800=$(cached camelhead-patch-800K.obj "$SRC/tools/grow_patch.py" "$X64" 800000)

# dry NAME FILE [OPTIONS...]: the dry run's NAME value
dry() {
    local name="$1" file="$2"
    shift 2
    "$CM_CLI" "$file" --dry-run "$@" | awk -v n="$name" '$1 == n { print $2 }'
}

# ---- 1. the model against the CLI's measured peaks
# peak FILE [OPTIONS...]: the CLI's peak resident memory in bytes (it maps
# the file for real; ru_maxrss of the child, which includes its re-exec)
peak() {
    python3 - "$CM_CLI" "$@" <<'EOF'
import resource, subprocess, sys
cli, f, opts = sys.argv[1], sys.argv[2], sys.argv[3:]
r = subprocess.run([cli, f, "-", "--format", "obj", "-q"] + opts, stdout=subprocess.DEVNULL)
if r.returncode != 0:
    print("failed", r.returncode)
    sys.exit(0)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024)
EOF
}
printf '%-26s %-10s %9s %12s %12s %7s\n' mesh options faces "peak MiB" "estimate" ratio >"$CM_T/fit.txt"
fit() { # fit FILE [OPTIONS...]
    local f="$1" p e faces
    shift
    e=$(dry peak_bytes "$f" "$@")
    faces=$(dry triangles "$f" "$@")
    p=$(peak "$f" "$@")
    [[ "$p" =~ ^[0-9]+$ ]] || fail "the CLI failed on $f $*: $p"
    [[ "$e" =~ ^[0-9]+$ ]] || fail "no estimate for $f $*"
    python3 - "$(basename "$f")" "${*:-natural}" "$faces" "$p" "$e" >>"$CM_T/fit.txt" <<'EOF'
import sys
name, opts, faces, p, e = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
print("%-26s %-10s %9d %12.1f %12.1f %7.3f" % (name, opts.replace("--boundary ", ""), faces, p / 2**20, e / 2**20, e / p))
EOF
    CM_CHECKS=$((CM_CHECKS + 1))
    # never under the measured peak by more than 10 %
    python3 -c "import sys; sys.exit(0 if int(sys.argv[2]) >= 0.9 * int(sys.argv[1]) else 1)" "$p" "$e" ||
        { cat "$CM_T/fit.txt" >&2; fail "$f $*: estimate $e bytes is more than 10 % under the measured peak $p"; }
}
for f in snail inspired_mesh spot-ballcut alligator bunny-bottomcut lilium bump-domain camelhead; do
    fit "$M/$f.obj"
done
fit "$M/camelhead-assimp.glb"
fit "$X4"
for b in disk rectangle; do
    fit "$M/bunny-bottomcut.obj" --boundary "$b"
    fit "$M/camelhead.obj" --boundary "$b"
done
fit "$X4" --boundary disk
cat "$CM_T/fit.txt"

# ---- 2. two ~800K-face jobs under --max-memory 1500M, two workers
BUDGET=$((1500 * 1024 * 1024))
JOB_EST=$(dry job_bytes "$P800")
FACES=$(dry triangles "$P800")
note "$FACES-face patch: job estimate $((JOB_EST / 1048576)) MiB, budget 1500 MiB"
check "one 800K job fits the budget" test "$JOB_EST" -le "$BUDGET"
check "two 800K jobs do not fit it together" test $((2 * JOB_EST)) -gt "$BUDGET"

start_daemon "$CM_T/data" --max-memory 1500M --workers 2
hwm() { awk '$1 == "VmHWM:" { print $2 * 1024 }' "/proc/$DAEMON_PID/status"; }
rss() { awk '$1 == "VmRSS:" { print $2 * 1024 }' "/proc/$DAEMON_PID/status"; }
IDLE=$(rss)
req GET /v1/info
expect_eq "/v1/info limits.max_memory_bytes" "$(body_get limits.max_memory_bytes)" "$BUDGET"
expect_eq "/v1/info limits.memory_in_use_bytes when idle" "$(body_get limits.memory_in_use_bytes)" 0

ONE='{"charts":"single"}'
submit_obj "$P800" "$ONE"
expect_eq "the first 800K job accepted" "$CODE" 202
J1=$JOB
expect_eq "its status gives the estimate" "$(body_get memory_estimate_bytes)" "$JOB_EST"
check "the first job starts" wait_state "$J1" running 60
submit_obj "$P800" "$ONE"
expect_eq "the second 800K job accepted" "$CODE" 202
J2=$JOB
both=0 saw_memory=0 saw_in_use="" s1="" s2=""
for i in $(seq 1 1500); do # 300 s at most
    req GET "/v1/jobs/$J1"
    s1=$(fast_get state)
    req GET "/v1/jobs/$J2"
    s2=$(fast_get state)
    if [[ "$s1" == running && "$s2" == running ]]; then both=1; fi
    if [[ "$s1" == running && "$s2" == queued && "$(fast_get waiting_for)" == memory ]]; then
        if [[ $saw_memory == 0 ]]; then
            req GET /v1/info
            saw_in_use=$(body_get limits.memory_in_use_bytes)
        fi
        saw_memory=1
    fi
    case "$s1/$s2" in
        succeeded/succeeded | failed/* | */failed | canceled/* | */canceled) break ;;
    esac
    sleep 0.2
done
expect_eq "never both jobs running at once" "$both" 0
expect_eq "the second seen queued, waiting_for memory, while the first ran" "$saw_memory" 1
expect_eq "/v1/info memory_in_use_bytes while the first ran" "$saw_in_use" "$JOB_EST"
expect_eq "the first 800K job" "$s1" succeeded
expect_eq "the second 800K job" "$s2" succeeded
PEAK=$(hwm)
note "daemon: idle $((IDLE / 1048576)) MiB, VmHWM $((PEAK / 1048576)) MiB, job estimate $((JOB_EST / 1048576)) MiB"
check "the daemon's VmHWM ($PEAK bytes) stays under 1.5 GB" test "$PEAK" -lt 1500000000
check "the daemon's growth ($((PEAK - IDLE)) bytes) is not over the estimate by more than 10 %" \
    python3 -c "import sys; sys.exit(0 if int(sys.argv[2]) >= 0.9 * int(sys.argv[1]) else 1)" "$((PEAK - IDLE))" "$JOB_EST"

# ---- 3. a job that alone exceeds the budget is refused at submission
X64_EST=$(dry job_bytes "$X64")
check "camelhead x64 is estimated over the budget" test "$X64_EST" -gt "$BUDGET"
submit_obj "$X64"
expect_eq "camelhead x64 under --max-memory 1500M" "$CODE" 422
expect_eq "its problem code" "$(body_get code)" too_large
DETAIL=$(body_get detail)
MIB_EST=$(python3 -c "import sys; print('%.0f MiB' % (int(sys.argv[1]) / 2**20))" "$X64_EST")
check "the detail gives the estimate ($MIB_EST): $DETAIL" grep -qF "$MIB_EST" <<<"$DETAIL"
check "the detail gives the budget (1500 MiB): $DETAIL" grep -qF "1500 MiB" <<<"$DETAIL"
req GET /v1/jobs
expect_eq "the refused job was not listed" "$(body_get jobs.2)" null
stop_daemon
expect_eq "the daemon exits 0 at SIGTERM" "$DAEMON_RC" 0

# ---- 4. recovered jobs under a budget one of them no longer fits
start_daemon "$CM_T/data4" --workers 1 --max-memory 1G
submit_obj "$X4"
expect_eq "camelhead x4 accepted under 1G" "$CODE" 202
BIG=$JOB
submit_obj "$M/camelhead.obj"
expect_eq "camelhead accepted under 1G" "$CODE" 202
SMALL=$JOB
stop_daemon KILL
X4_EST=$(dry job_bytes "$X4")
C_EST=$(dry job_bytes "$M/camelhead.obj")
LOW=$(((X4_EST + C_EST) / 2))
check "camelhead fits $LOW bytes, camelhead x4 does not" test "$C_EST" -le "$LOW" -a "$X4_EST" -gt "$LOW"
start_daemon "$CM_T/data4" --workers 1 --max-memory "$LOW"
expect_eq "the recovered camelhead x4" "$(wait_final "$BIG" 60)" failed
req GET "/v1/jobs/$BIG"
expect_eq "its error code" "$(body_get error.code)" too_large
expect_eq "its error status" "$(body_get error.status)" 422
expect_eq "the recovered camelhead" "$(wait_final "$SMALL" 60)" succeeded
stop_daemon
finish
