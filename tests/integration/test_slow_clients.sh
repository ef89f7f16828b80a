#!/usr/bin/env bash
# test_slow_clients.sh - slow and hostile clients do not take the service
# down: 1000 connections from 40 loopback addresses (127.0.0.2 and up, so
# the per-address limit does not hide it), each sending one header line a
# second, leave /healthz, /readyz and a job's status answering within 100 ms
# and the daemon's thread count flat; a head whose lines come every 2 s is
# answered 408 problem+json at --header-timeout; the second head of a
# kept-alive connection sent a byte at a time is cut off --header-timeout
# after its request line; an upload
# slower than --min-upload-rate is cut off, a fast one is not.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
SLOW="$(dirname "${BASH_SOURCE[0]}")/slow_clients.py"
ulimit -n 8192 2>/dev/null || ulimit -n "$(ulimit -Hn)"
(( $(ulimit -n) >= 1100 )) || { echo "test_slow_clients: cannot open 1100 descriptors (ulimit -n $(ulimit -n)): skipped"; exit 77; }

sample "$CM_T/s12.obj" 12
start_daemon "$CM_T/data" --workers 1 --header-timeout 30 --connection-timeout 40 --min-upload-rate 2K
submit_obj "$CM_T/s12.obj" '{"boundary":"natural"}'
expect_eq "a job for the status checks" "$CODE" 202
JOB=$(body_get id)
expect_eq "the job ends" "$(wait_final "$JOB")" succeeded
sleep 0.5
threads_idle=$(awk '/^Threads:/ {print $2}' "/proc/$DAEMON_PID/status")

# ---- 1000 slowloris connections
python3 "$SLOW" loris "$PORT" 1000 12 > "$CM_T/loris.out" &
LORIS=$!
CM_PIDS+=("$LORIS")
for _ in $(seq 100); do grep -q '"open"' "$CM_T/loris.out" 2>/dev/null && break; sleep 0.1; done
expect_eq "1000 slow connections opened" "$(head -n 1 "$CM_T/loris.out")" '{"open": 1000}'
sleep 2
worst=0
for i in $(seq 10); do
    for path in /healthz /readyz "/v1/jobs/$JOB"; do
        out=$(curl -sS -m 5 -o /dev/null -w '%{http_code} %{time_total}' "$BASE$path")
        code=${out% *}
        t=${out#* }
        expect_eq "GET $path with 1000 slow connections open" "$code" 200
        worst=$(python3 -c "print(max($worst, $t))")
    done
    sleep 0.3
done
note "slowest of 30 answers with 1000 slow connections open: $worst s"
python3 -c "import sys; sys.exit(0 if $worst < 0.1 else 1)" || fail "an answer took $worst s (over 100 ms) with 1000 slow connections open"
threads_busy=$(awk '/^Threads:/ {print $2}' "/proc/$DAEMON_PID/status")
note "threads: $threads_idle idle, $threads_busy with 1000 slow connections"
(( threads_busy <= threads_idle )) || fail "the daemon went from $threads_idle to $threads_busy threads under slow clients"
wait "$LORIS"
expect_eq "the slow connections were still open (not yet past --header-timeout 30)" \
    "$(python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).readlines()[1])["open_at_end"])' "$CM_T/loris.out")" 1000
stop_daemon TERM

# ---- the head deadline, the kept-alive head, the upload rate
start_daemon "$CM_T/data2" --workers 1 --header-timeout 3 --connection-timeout 30 --min-upload-rate 2K
out=$(python3 "$SLOW" drip "$PORT" 2)
note "a head with a line every 2 s: $out"
ans=$(python3 -c 'import json,sys; d=json.loads(sys.argv[1]); print(d["answer"], 1 if 2.5 < d["seconds"] < 6 else 0)' "$out")
expect_eq "a dripping head is answered 408 at --header-timeout 3" "$ans" "HTTP/1.1 408 Request Timeout 1"
out=$(python3 "$SLOW" keepalive_drip "$PORT" 0.5)
note "a kept-alive connection's second head, a byte every 0.5 s: $out"
# its 23-byte request line takes 11.5 s (the library tells us of a request
# only once its line is complete); the rest of the head is then due within
# --header-timeout 3: cut at about 14.5 s, not at the idle timeout (30 s)
ans=$(python3 -c 'import json,sys; d=json.loads(sys.argv[1]); print(d["first"], d["answer"], 1 if 13 < d["seconds"] < 18 else 0)' "$out")
expect_eq "the second head is cut off --header-timeout after its request line" "$ans" "HTTP/1.1 200 OK closed 1"
out=$(python3 "$SLOW" trickle "$PORT" 100 1000000)
note "an upload at 100 bytes/s (minimum 2K/s): $out"
ans=$(python3 -c 'import json,sys; d=json.loads(sys.argv[1]); print(d["answer"], 1 if 9 < d["seconds"] < 16 else 0)' "$out")
expect_eq "a slow upload is cut off after one 10 s window" "$ans" "closed 1"
grep -q '"event":"connection.cut","reason":"upload_rate"' "$DAEMON_LOG" || fail "no connection.cut upload_rate log line"
grep -q '"event":"connection.cut","reason":"head"' "$DAEMON_LOG" || fail "no connection.cut head log line"
submit_obj "$CM_T/s12.obj" '{"boundary":"natural"}'
expect_eq "a normal upload still goes through" "$CODE" 202
req GET /healthz
expect_eq "healthz afterwards" "$CODE" 200
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
