#!/usr/bin/env bash
# test_memory_return.sh - the daemon gives memory back after a burst: 60
# jobs of a 51,894-face disk (the project's sample with 93 rings, so no
# shared data is needed) through --workers 2, then its resident set
# (VmRSS in /proc/PID/status) must be within 50 MB of what it was idle
# before the burst. Without the worker's malloc settings (server/worker.c)
# glibc kept the freed memory in the workers' arenas, with no leak: idle
# 10.4 MB, 171.6 MB after the 60 jobs (2026-12-25); with them 10.6 -> 18.7.
# The peak (VmHWM) must have gone well past the limit, or the check would
# prove nothing; the programs run with glibc.malloc.hugetlb=1 as usual
# (progs/runtime_env.c), which is part of what is measured.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
# Resident memory of a sanitizer build is mostly the sanitizer's (shadow
# memory, the quarantine of freed blocks): its figures say nothing about the
# daemon's, so this test runs in the Release stage only.
if [[ "${CM_SANITIZED:-0}" == 1 ]]; then
    echo "test_memory_return: a sanitizer build (CM_SANITIZED=1): memory figures not meaningful, skipped (run in the Release stage)"
    exit 77
fi
need_tools

JOBS=60
LIMIT_KB=$((50 * 1024))
sample "$CM_T/s93.obj" 93
[[ "$(grep -c '^f ' "$CM_T/s93.obj")" == 51894 ]] || fail "the 93-ring sample does not have 51894 faces"
start_daemon "$CM_T/data" --workers 2 --queue-length 100 --result-ttl 0

status_kb() { awk -v k="$1:" '$1 == k { print $2 }' "/proc/$DAEMON_PID/status"; }
tr '\0' '\n' <"/proc/$DAEMON_PID/environ" | grep -q 'glibc.malloc.hugetlb=1' ||
    note "the daemon runs without glibc.malloc.hugetlb=1 (no transparent huge pages here?)"
req GET /healthz
expect_eq "healthz" "$CODE" 200
sleep 1
IDLE=$(status_kb VmRSS)
[[ "$IDLE" =~ ^[0-9]+$ ]] || fail "no VmRSS for pid $DAEMON_PID"

ids=()
for i in $(seq 1 "$JOBS"); do
    submit_obj "$CM_T/s93.obj"
    [[ "$CODE" == 202 ]] || fail "job $i: got $CODE"
    ids+=("$JOB")
done
for j in "${ids[@]}"; do
    st=$(wait_final "$j" 600)
    [[ "$st" == succeeded ]] || fail "job $j ended $st"
done
CM_CHECKS=$((CM_CHECKS + 1))
sleep 1
AFTER=$(status_kb VmRSS)
PEAK=$(status_kb VmHWM)
note "VmRSS idle ${IDLE} kB, after $JOBS jobs ${AFTER} kB (+$((AFTER - IDLE)) kB), peak ${PEAK} kB"
(( PEAK - IDLE > LIMIT_KB )) ||
    fail "the burst peaked at only $((PEAK - IDLE)) kB over idle: the test would not see memory kept back"
CM_CHECKS=$((CM_CHECKS + 1))
(( AFTER - IDLE <= LIMIT_KB )) ||
    fail "after $JOBS jobs the daemon holds $((AFTER - IDLE)) kB more than idle (limit $LIMIT_KB kB)"
CM_CHECKS=$((CM_CHECKS + 1))
finish
