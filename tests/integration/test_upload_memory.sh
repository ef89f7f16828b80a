#!/usr/bin/env bash
# test_upload_memory.sh - uploads in flight are spooled to disk, not held in
# memory: 20 uploads of 60 MiB each, stalled one byte short of their end,
# leave the daemon's resident memory under 200 MB (they were 1.24 GB when
# bodies were kept in memory); their spool files live in DATA/tmp and are
# gone (anonymous files) when the connections end; a new upload that would
# take the bytes in flight past --max-inflight is refused 503
# uploads_in_flight with Retry-After, and accepted again once they end.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
SLOW="$(dirname "${BASH_SOURCE[0]}")/slow_clients.py"
sample "$CM_T/s12.obj" 12
start_daemon "$CM_T/data" --workers 1 --min-upload-rate 0 --max-upload 64M --max-inflight 1230M
rss() { awk '/^VmRSS:/ {print $2}' "/proc/$DAEMON_PID/status"; }
idle=$(rss)
mkfifo "$CM_T/hold"
python3 "$SLOW" stall "$PORT" 20 60 < "$CM_T/hold" > "$CM_T/stall.out" &
STALL=$!
CM_PIDS+=("$STALL")
exec 7>"$CM_T/hold"
for _ in $(seq 600); do grep -q stalled "$CM_T/stall.out" 2>/dev/null && break; sleep 0.1; done
grep -q stalled "$CM_T/stall.out" || fail "the 20 uploads were not all sent within 60 s"
sleep 1
busy=$(rss)
note "VmRSS: idle $((idle / 1024)) MB, with 20 stalled 60 MiB uploads $((busy / 1024)) MB"
(( busy < 200 * 1024 )) || fail "20 stalled 60 MiB uploads took the daemon to $((busy / 1024)) MB (limit 200 MB)"
spooled=$(ls -l "/proc/$DAEMON_PID/fd" 2>/dev/null | grep -c "$CM_T/data/tmp/")
expect_eq "one spool file per stalled upload, in DATA/tmp" "$spooled" 20
# 20 x 60 MiB = 1200 MiB in flight: 200 MiB more pass --max-inflight 1230M
curl -sS -o "$CM_T/body" -D "$CM_T/headers" -w '%{http_code}' -H 'Content-Type: model/obj' \
    --data-binary @<(head -c $((40 << 20)) /dev/zero) "$BASE/v1/jobs" > "$CM_T/code" 2>/dev/null || true
# (the body is 40 MiB of zeros; the answer comes from the headers alone)
CODE=$(cat "$CM_T/code")
expect_eq "an upload past --max-inflight" "$CODE" 503
expect_eq "its problem code" "$(body_get code)" uploads_in_flight
[[ -n "$(header Retry-After)" ]] || fail "503 uploads_in_flight without Retry-After"
submit_obj "$CM_T/s12.obj" '{"boundary":"natural"}'
expect_eq "a small upload still fits beside them" "$CODE" 202
exec 7>&-
wait "$STALL"
sleep 1
left=$(ls -l "/proc/$DAEMON_PID/fd" 2>/dev/null | grep -c "$CM_T/data/tmp/")
expect_eq "no spool file left after the connections ended" "$left" 0
expect_eq "nothing left in DATA/tmp" "$(ls -A "$CM_T/data/tmp" | wc -l)" 0
curl -sS -o "$CM_T/body" -w '%{http_code}' -H 'Content-Type: model/obj' \
    --data-binary @<(head -c $((40 << 20)) /dev/zero) "$BASE/v1/jobs" > "$CM_T/code" 2>/dev/null || true
expect_eq "the 40 MiB upload once the others ended: taken (and refused as a mesh)" "$(cat "$CM_T/code")" 422
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
