#!/usr/bin/env bash
# test_soak.sh - a bounded soak on loopback: for CM_SOAK_SECONDS (30 under
# ctest; .ci/run runs it again for 600) good, bad and slow clients at once
# (tests/integration/soak_clients.py) while the daemon is killed with -9
# and restarted on the same port and data directory every fifth of the
# time. Afterwards: every job that was answered 202 ends succeeded (none is
# lost by a kill), every bad request got a problem document, and the last
# daemon's descriptors and threads return to their idle figures and its
# resident memory to within 50 MB of it.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
SECONDS_TOTAL="${CM_SOAK_SECONDS:-30}"
mkdir -p "$CM_T/meshes"
sample "$CM_T/meshes/s8.obj" 8
sample "$CM_T/meshes/s12.obj" 12
sample "$CM_T/meshes/s20.obj" 20
FLAGS=(--workers 2 --queue-length 32 --header-timeout 5 --max-upload 16M --max-attempts 10)
start_daemon "$CM_T/data" "${FLAGS[@]}"
FIXED="$PORT"
FLAGS+=(--listen "127.0.0.1:$FIXED")
stop_daemon KILL
start_daemon "$CM_T/data" "${FLAGS[@]}"
expect_eq "the daemon listens on the fixed port" "$PORT" "$FIXED"

python3 "$(dirname "${BASH_SOURCE[0]}")/soak_clients.py" "$PORT" "$SECONDS_TOTAL" "$CM_T/meshes" "$CM_T/soak.json" &
LOAD=$!
CM_PIDS+=("$LOAD")
kills=0
step=$(( SECONDS_TOTAL / 5 ))
(( step >= 5 )) || step=5
t_end=$(( $(date +%s) + SECONDS_TOTAL ))
while (( $(date +%s) + step < t_end )); do
    sleep "$step"
    kill -9 "$DAEMON_PID"
    wait "$DAEMON_PID" 2>/dev/null || true
    kills=$((kills + 1))
    start_daemon "$CM_T/data" "${FLAGS[@]}"
done
wait "$LOAD"
note "kill -9 and restart $kills times in $SECONDS_TOTAL s"
(( kills >= 3 )) || fail "only $kills restarts"
read -r accepted good bad bad_ok results unexpected < <(python3 -c '
import json,sys; d=json.load(open(sys.argv[1]))
print(len(d["accepted"]), d["good"], d["bad"], d["bad_ok"], d["results"], len(d["unexpected"]))
' "$CM_T/soak.json")
note "jobs answered 202: $accepted (results fetched: $results); bad requests: $bad, answered as problems: $bad_ok"
(( accepted >= 20 )) || fail "only $accepted jobs were accepted in $SECONDS_TOTAL s"
(( bad >= 20 )) || fail "only $bad bad requests were made"
expect_eq "unexpected answers" "$unexpected $(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["unexpected"][:3])' "$CM_T/soak.json")" "0 []"

# every accepted job ends succeeded (the last restart recovered the rest)
STATES="$(dirname "${BASH_SOURCE[0]}")/soak_states.py"
read -r n_ok n_other first_other < <(python3 "$STATES" "$PORT" "$CM_T/soak.json")
note "accepted jobs: $n_ok succeeded, $n_other not ($first_other)"
expect_eq "accepted jobs that did not succeed" "$n_other" 0
expect_eq "accepted jobs that succeeded" "$n_ok" "$accepted"

# idle figures of the last daemon: measured now (idle, after the load), then
# after a second burst of jobs and slow clients
sleep 2
fds() { ls "/proc/$DAEMON_PID/fd" | wc -l; }
threads() { awk '/^Threads:/ {print $2}' "/proc/$DAEMON_PID/status"; }
rss() { awk '/^VmRSS:/ {print $2}' "/proc/$DAEMON_PID/status"; }
fd0=$(fds); th0=$(threads); rss0=$(rss)
python3 "$(dirname "${BASH_SOURCE[0]}")/soak_clients.py" "$PORT" 20 "$CM_T/meshes" "$CM_T/soak2.json"
read -r n_ok n_other first_other < <(python3 "$STATES" "$PORT" "$CM_T/soak2.json")
expect_eq "second burst: jobs that did not succeed ($first_other)" "$n_other" 0
sleep 12 # past --header-timeout: the slow connections are gone
fd1=$(fds); th1=$(threads); rss1=$(rss)
note "idle: $fd0 fds, $th0 threads, $((rss0 / 1024)) MB; after a burst: $fd1 fds, $th1 threads, $((rss1 / 1024)) MB"
expect_eq "descriptors back to the idle figure" "$fd1" "$fd0"
expect_eq "threads back to the idle figure" "$th1" "$th0"
(( rss1 - rss0 < 50 * 1024 )) || fail "resident memory $((rss1 / 1024)) MB, idle $((rss0 / 1024)) MB: not within 50 MB"
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
