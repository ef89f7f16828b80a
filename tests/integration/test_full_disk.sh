#!/usr/bin/env bash
# test_full_disk.sh - the daemon on a data directory whose file system
# fills up (a small tmpfs, filled with a file beside the data directory):
#  - a new job is refused with 507 insufficient_storage (problem+json) and
#    a Retry-After, both when nothing fits (the upload cannot even be
#    spooled) and when the spooled upload fits but the store's copy does
#    not; nothing is left of the refused job;
#  - a job that finished before is still served: status, result, stats
#    and preview, byte for byte as before the disk filled;
#  - a job whose results cannot be written goes back to the queue with
#    "retry" in its status (code insufficient_storage, the attempt count)
#    and its partial results removed, and succeeds once space is freed;
#  - with the disk kept full, the next run fails for good after
#    --max-attempts runs, with error code insufficient_storage (status 507)
#    and a detail that says so;
#  - a DELETE or a drain (SIGTERM) while a job waits out its retry delay
#    does not wait for the delay; after the drain the job runs at restart.
# Needs root and a kernel that lets it mount tmpfs: exits 77 (skipped)
# otherwise.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

[[ "$(id -u)" == 0 ]] || { echo "$CM_TEST_NAME: skipped: mounting a tmpfs needs root"; exit 77; }
slow_sample "$CM_T/slow.obj" 2
sample "$CM_T/small.obj" 10
# room for one job at a time with margin: its upload spooled and stored
# (2 U) or stored with its results (measured 3.2 U: result.obj, the
# preview, the statistics); the slow mesh's size depends on this machine's
# speed, hence a size from U
U=$(stat -c %s "$CM_T/slow.obj")
SIZE_KB=$(( (6 * U + 8 * 1048576) / 1024 ))
DISK="$CM_T/disk"
mkdir -p "$DISK"
if ! mount -t tmpfs -o "size=${SIZE_KB}k,mode=0755" tmpfs "$DISK" 2>"$CM_T/mount.err"; then
    echo "$CM_TEST_NAME: skipped: cannot mount a tmpfs (needs root and CAP_SYS_ADMIN): $(cat "$CM_T/mount.err" 2>/dev/null)"
    exit 77
fi
full_disk_cleanup() {
    local pid
    for pid in "${CM_PIDS[@]}"; do
        kill -9 "$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
    done
    umount "$DISK" 2>/dev/null || umount -l "$DISK" 2>/dev/null || true
    cm_cleanup
}
trap full_disk_cleanup EXIT

# fill [LEAVE]: fill the tmpfs up to LEAVE bytes of free space (default 0:
# full to the last page) with files beside the data directory.
fill() {
    local leave="${1:-0}" avail
    read -r avail < <(stat -f -c '%a %S' "$DISK" | awk '{ print $1 * $2 }')
    if (( avail > leave )); then
        head -c $((avail - leave)) /dev/zero >"$DISK/filler.$RANDOM" 2>/dev/null || true
    fi
    # tmpfs counts whole pages: top up to the last one when asked for full
    if (( leave == 0 )); then dd if=/dev/zero of="$DISK/filler.pages" bs=4096 2>/dev/null || true; fi
}
unfill() { rm -f "$DISK"/filler.*; }
free_bytes() { stat -f -c '%a %S' "$DISK" | awk '{ print $1 * $2 }'; }

note "tmpfs of $SIZE_KB KiB for an upload of $U bytes"
start_daemon "$DISK/data" --workers 1 --max-attempts 2 --result-ttl 0

# a job that finishes while there is room
submit_obj "$CM_T/small.obj"
expect_eq "job A accepted" "$CODE" 202
A=$JOB
expect_eq "job A ends" "$(wait_final "$A" 120)" succeeded
for what in result stats preview.svg; do
    req GET "/v1/jobs/$A/$what"
    expect_eq "A's $what before the disk fills" "$CODE" 200
    cp "$CM_T/body" "$CM_T/A.$what"
done

# 1. the disk is full to the last page: new jobs get 507
fill
(( $(free_bytes) < 4096 )) || fail "the tmpfs still has $(free_bytes) bytes free after filling"
submit_obj "$CM_T/slow.obj"
expect_eq "raw upload on a full disk" "$CODE" 507
expect_eq "its code" "$(body_get code)" insufficient_storage
expect_eq "its status member" "$(body_get status)" 507
expect_eq "problem media type" "$(header Content-Type)" "application/problem+json"
[[ "$(header Retry-After)" =~ ^[1-9][0-9]*$ ]] || fail "507 without a positive Retry-After: '$(header Retry-After)'"
req POST /v1/jobs -F "mesh=@$CM_T/slow.obj;type=model/obj" -F 'spec={"boundary":"disk"}'
expect_eq "multipart upload on a full disk" "$CODE" 507
expect_eq "its code" "$(body_get code)" insufficient_storage
[[ "$(header Retry-After)" =~ ^[1-9][0-9]*$ ]] || fail "multipart 507 without a positive Retry-After"
# An upload smaller than the spool's 64 KiB buffer reaches the disk only
# when the spool is mapped for the handler: a full disk there is 507 too
submit_obj "$CM_T/small.obj"
expect_eq "small upload on a full disk" "$CODE $(body_get code)" "507 insufficient_storage"
[[ "$(header Retry-After)" =~ ^[1-9][0-9]*$ ]] || fail "small upload on a full disk without a positive Retry-After"

# finished results are still served
req GET "/v1/jobs/$A"
expect_eq "A's status on a full disk" "$CODE $(fast_get state)" "200 succeeded"
for what in result stats preview.svg; do
    req GET "/v1/jobs/$A/$what"
    expect_eq "A's $what on a full disk" "$CODE" 200
    check "A's $what is what it was" cmp -s "$CM_T/body" "$CM_T/A.$what"
done
req GET /v1/jobs
expect_eq "the job list on a full disk" "$CODE" 200
expect_eq "only A is listed" "$(body_get jobs.0.id) $(body_get jobs.1.id)" "$A null"

# 2. room for the spooled upload (data-dir/tmp) but not for the store's
# copy: the refusal comes from the store, and takes nothing with it
unfill
fill $((U + U / 2))
submit_obj "$CM_T/slow.obj"
expect_eq "an upload the store cannot keep" "$CODE" 507
expect_eq "its code" "$(body_get code)" insufficient_storage
check "refused by the store: $(body_get detail)" grep -q 'could not be stored' "$CM_T/body"
[[ "$(header Retry-After)" =~ ^[1-9][0-9]*$ ]] || fail "store 507 without a positive Retry-After"
expect_eq "nothing of it in the data directory" "$(ls "$DISK/data/jobs")" "$A"
unfill

# 3. the results of a running job meet a full disk: back to the queue,
# then done once there is room again
submit_obj "$CM_T/slow.obj"
expect_eq "job S accepted" "$CODE" 202
S=$JOB
wait_busy "$S" 120 || fail "job S did not start"
fill
wait_state "$S" queued 120 || fail "job S was not queued again after its results met a full disk"
req GET "/v1/jobs/$S"
expect_eq "S's retry reason" "$(body_get retry.reason.code)" insufficient_storage
expect_eq "S's retry counts the run" "$(body_get retry.attempts)" 1
[[ "$(body_get retry.not_before)" == 20* ]] || fail "S's retry has no time: $(body_get retry.not_before)"
check "S's retry detail says why: $(body_get retry.reason.detail)" grep -q 'data directory is full' "$CM_T/body"
[[ "$(header Retry-After)" =~ ^[1-9][0-9]*$ ]] || fail "S's status without Retry-After"
expect_eq "S has no error while it waits" "$(body_get error)" null
expect_eq "S's partial results were removed" "$(ls "$DISK/data/jobs/$S" | grep -c '^result\.\|^preview\|^stats')" 0
req GET "/v1/jobs/$S/result"
expect_eq "S's result while it waits" "$CODE $(body_get code)" "409 job_not_finished"
check "a requeue was logged" grep -q '"event":"job.requeued".*"reason":"no_space"' "$DAEMON_LOG"
unfill
expect_eq "S runs again and ends" "$(wait_final "$S" 120)" succeeded
req GET "/v1/jobs/$S"
expect_eq "S's retry is gone once it succeeded" "$(body_get retry)" null
req GET "/v1/jobs/$S/result"
expect_eq "S's result" "$CODE" 200
check "S's result has texture coordinates" grep -q '^vt ' "$CM_T/body"
check "S ran twice" grep -q "\"job.started\",\"job_id\":\"$S\".*\"attempt\":2" "$DAEMON_LOG"
note "S's files: $(du -sk "$DISK/data/jobs/$S" | cut -f1) KiB for an upload of $((U / 1024)) KiB"
req DELETE "/v1/jobs/$S"
expect_eq "S deleted (room for the next one)" "$CODE" 204

# 4. the disk stays full: after --max-attempts 2 runs the job fails
submit_obj "$CM_T/slow.obj"
expect_eq "job T accepted" "$CODE" 202
T=$JOB
wait_busy "$T" 120 || fail "job T did not start"
fill
wait_state "$T" queued 120 || fail "job T was not queued again"
expect_eq "T fails on its second run" "$(wait_final "$T" 180)" failed
req GET "/v1/jobs/$T"
expect_eq "T's error code" "$(body_get error.code)" insufficient_storage
expect_eq "T's error status" "$(body_get error.status)" 507
check "T's detail names the limit: $(body_get error.detail)" grep -q 'in 2 runs (--max-attempts 2)' "$CM_T/body"
req GET "/v1/jobs/$T/result"
expect_eq "T's result" "$CODE $(body_get code)" "409 job_failed"
# A is still served after all that
req GET "/v1/jobs/$A/result"
expect_eq "A's result at the end" "$CODE" 200
check "A's result unchanged" cmp -s "$CM_T/body" "$CM_T/A.result"
req DELETE "/v1/jobs/$T"
expect_eq "T deleted" "$CODE" 204
unfill

# 5. a DELETE while a job waits out its retry delay: answered at once, the
# job and its files gone
submit_obj "$CM_T/slow.obj"
expect_eq "job R accepted" "$CODE" 202
R=$JOB
wait_busy "$R" 120 || fail "job R did not start"
fill
wait_state "$R" queued 120 || fail "job R was not queued again"
t0=$(date +%s%N)
req DELETE "/v1/jobs/$R"
ms=$(( ($(date +%s%N) - t0) / 1000000 ))
expect_eq "R deleted while it waits" "$CODE" 204
(( ms < 3000 )) || fail "the DELETE of a job waiting for its retry took $ms ms (its delay is 5 s)"
req GET "/v1/jobs/$R"
expect_eq "R is gone" "$CODE" 404
[[ ! -e "$DISK/data/jobs/$R" ]] || fail "R's files are still there: $(ls "$DISK/data/jobs/$R")"
unfill

# 6. a drain while a job waits out its retry delay does not wait for it;
# the job runs after the restart
submit_obj "$CM_T/slow.obj"
expect_eq "job Q accepted" "$CODE" 202
Q=$JOB
wait_busy "$Q" 120 || fail "job Q did not start"
fill
wait_state "$Q" queued 120 || fail "job Q was not queued again"
t0=$(date +%s%N)
stop_daemon TERM
ms=$(( ($(date +%s%N) - t0) / 1000000 ))
expect_eq "the drain's exit code" "$DAEMON_RC" 0
(( ms < 3000 )) || fail "the drain took $ms ms with a job waiting for its retry (its delay is 5 s)"
unfill
start_daemon "$DISK/data" --workers 1 --max-attempts 2 --result-ttl 0
expect_eq "Q runs after the restart" "$(wait_final "$Q" 120)" succeeded
req GET "/v1/jobs/$A/result"
expect_eq "A's result after the restart" "$CODE" 200
stop_daemon TERM
expect_eq "the last exit code" "$DAEMON_RC" 0
finish
