#!/usr/bin/env bash
# quickstart.sh - from a fresh checkout to a UV map, with the CLI and with
# the HTTP service, in one command.
#
# Usage: scripts/quickstart.sh [--no-serve | --serve]
#
# 1. Installs the missing Debian packages (scripts/install-deps.sh) and
#    builds Release into build/.
# 2. CLI: generates the project's own sample mesh (a curved disk from
#    tools/make_sample.c, so nothing needs downloading) and maps it with the
#    natural boundary:
#      sample.obj   the input mesh
#      uv.obj       the same mesh with one vt per vertex
#      uv.svg       a preview of the UV layout, faces coloured by distortion
#      stats.json   run statistics (distortion, iterations, timings)
# 3. Service: starts circlemapd on its embedded defaults - 127.0.0.1:8080
#    and the data directory ./data (here: OUT_DIR/data), nothing else to run
#    - and shows a curl session against it, each command printed before it
#    runs: POST the sample (Prefer: wait=30 answers with the final status),
#    GET the status, GET the result into uv-daemon.obj, GET the statistics,
#    GET /v1/info. The daemon's JSON log goes to OUT_DIR/circlemapd.log.
#    CM_PORT (or PORT) picks another port; when the default 8080 is taken,
#    a free port is used instead and the script says which.
# 4. Then, when standard input is a terminal (or with --serve), the daemon
#    stays in the foreground, its log shown, until Ctrl-C, which drains and
#    stops it; otherwise (CI, pipes, `</dev/null`, or --no-serve) it is
#    stopped with SIGTERM right after the session, and the script checks
#    that it exited cleanly.
#
# The files go to OUT_DIR (default: the current directory). The exit status
# is non-zero if any step fails: the build, the CLI, the daemon's start,
# any HTTP request (an HTTP error status counts), a job that does not
# succeed, a result without one vt per vertex, or an unclean daemon exit.
# Run your own mesh afterwards with build/circlemap IN.obj OUT.obj
# --preview OUT.svg, or POST it to the daemon as in the session.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT_DIR="${OUT_DIR:-$PWD}"

serve=auto
for arg in "$@"; do
    case "$arg" in
        --no-serve) serve=no ;;
        --serve) serve=yes ;;
        -h|--help) sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        *) echo "quickstart: unknown argument '$arg' (usage: scripts/quickstart.sh [--no-serve | --serve])" >&2; exit 2 ;;
    esac
done
if [[ "$serve" == auto ]]; then
    if [[ -t 0 ]]; then serve=yes; else serve=no; fi
fi

mkdir -p "$OUT_DIR"
OUT_DIR="$(cd "$OUT_DIR" && pwd)"

"$ROOT/scripts/install-deps.sh"
"$ROOT/scripts/build.sh" build -DCMAKE_BUILD_TYPE=Release

echo
echo "quickstart: generating the sample mesh"
"$ROOT/build/make_sample" "$OUT_DIR/sample.obj"

echo "quickstart: mapping it (natural boundary)"
cd "$OUT_DIR"
"$ROOT/build/circlemap" sample.obj uv.obj --preview uv.svg --stats stats.json

echo
echo "quickstart: summary of $OUT_DIR/stats.json"
# The stats document's layout belongs to the CLI; pick out the headline
# numbers wherever they sit in it, and show the whole file if it is not JSON.
python3 - stats.json <<'EOF' || cat stats.json
import json, sys

with open(sys.argv[1]) as f:
    doc = json.load(f)
# Every number under its own key and under "<parent>_<key>", so that both a
# flat {"qc_mean": ..} and a nested {"qc": {"mean": ..}} are found.
found = {}
def walk(node, parent):
    if isinstance(node, dict):
        for k, v in node.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                found.setdefault(k, v)
                if parent:
                    found.setdefault(parent + "_" + k, v)
            walk(v, k)
walk(doc, "")
rows = [(("vertices",), "vertices"), (("triangles",), "triangles"),
        (("qc_mean",), "QC mean (1 = conformal)"), (("qc_p99",), "QC 99th percentile"),
        (("qc_max",), "QC max"), (("flipped_faces",), "flipped UV faces"),
        (("qp_iterations", "angles_iterations"), "angle QP iterations"),
        (("newton_iterations", "energy_iterations"), "Newton iterations"),
        (("time_total", "times_total"), "total time, s")]
shown = 0
for keys, label in rows:
    key = next((k for k in keys if k in found), None)
    if key is not None:
        v = found[key]
        print(f"  {label:26s} {v:.6g}" if isinstance(v, float) else f"  {label:26s} {v}")
        shown += 1
if not shown:
    print(json.dumps(doc, indent=2))
EOF
echo
echo "quickstart: wrote $OUT_DIR/uv.obj and $OUT_DIR/uv.svg (open the SVG in a browser)"

# ---------------------------------------------------------------- the service
DAEMON="$ROOT/build/circlemapd"
LOG="$OUT_DIR/circlemapd.log"
DAEMON_PID=""
TAIL_PID=""

# Whatever ends the script (an error under set -e, Ctrl-C, the end), the
# daemon it started goes with it: SIGTERM (a drain), then SIGKILL if it is
# still there after its drain time.
cleanup() {
    local rc=$?
    set +e
    [[ -n "$TAIL_PID" ]] && kill "$TAIL_PID" 2>/dev/null
    [[ -n "${SHOWN:-}" ]] && rm -f "$SHOWN"
    if [[ -n "$DAEMON_PID" ]] && kill -0 "$DAEMON_PID" 2>/dev/null; then
        kill -TERM "$DAEMON_PID" 2>/dev/null
        for _ in $(seq 1 350); do kill -0 "$DAEMON_PID" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$DAEMON_PID" 2>/dev/null
    fi
    exit "$rc"
}
trap cleanup EXIT

# start_daemon [ARGS...]: start circlemapd in OUT_DIR (so its default
# ./data is OUT_DIR/data), wait for its "listening" log line; sets
# DAEMON_PID and PORT. Returns 2 when the address was in use, 1 on any
# other failure.
start_daemon() {
    : >"$LOG"
    "$DAEMON" "$@" 2>>"$LOG" &
    DAEMON_PID=$!
    PORT=""
    for _ in $(seq 1 300); do
        PORT=$(sed -n 's/.*"event":"listening".*"port":\([0-9]*\).*/\1/p' "$LOG" | head -n 1)
        [[ -n "$PORT" ]] && return 0
        if ! kill -0 "$DAEMON_PID" 2>/dev/null; then
            wait "$DAEMON_PID" 2>/dev/null || true
            DAEMON_PID=""
            grep -q 'circlemapd: cannot listen on' "$LOG" && return 2
            return 1
        fi
        sleep 0.1
    done
    echo "quickstart: circlemapd did not start listening within 30 s (log: $LOG)" >&2
    return 1
}

daemon_failed() {
    echo "quickstart: circlemapd did not start:" >&2
    grep '^circlemapd:' "$LOG" >&2 || tail -n 5 "$LOG" >&2
    if grep -q 'in use' "$LOG" && ! grep -q 'cannot listen' "$LOG"; then
        echo "quickstart: another circlemapd owns $OUT_DIR/data (an earlier quickstart still serving?);" \
             "stop it, or run with OUT_DIR=somewhere-else" >&2
    fi
    exit 1
}

want_port="${CM_PORT:-${PORT:-}}"
echo
if [[ -n "$want_port" ]]; then
    echo "quickstart: starting circlemapd on 127.0.0.1:$want_port (CM_PORT/PORT), data directory ./data"
    rc=0
    start_daemon --listen "127.0.0.1:$want_port" || rc=$?
    (( rc == 0 )) || daemon_failed
else
    echo "quickstart: starting circlemapd on its defaults (127.0.0.1:8080, data directory ./data)"
    rc=0
    start_daemon || rc=$?
    if (( rc == 2 )); then
        echo "quickstart: 127.0.0.1:8080 is in use; letting the kernel pick a free port instead"
        rc=0
        start_daemon --listen 127.0.0.1:0 || rc=$?
        (( rc == 0 )) && echo "quickstart: circlemapd listens on port $PORT instead of 8080"
    fi
    (( rc == 0 )) || daemon_failed
fi
BASE="http://127.0.0.1:$PORT"
echo "quickstart: circlemapd (pid $DAEMON_PID) serves $BASE; log: $LOG"

# show ARGS...: print a curl command as it could be typed, run it, and
# print what it wrote to standard output (also kept in $SHOWN), cut after
# 16 lines so the session stays readable. --fail-with-body makes an HTTP
# error status a failure and still prints the problem document that says why.
SHOWN="$(mktemp "${TMPDIR:-/tmp}/quickstart.XXXXXX")"
show() {
    local a out=() n
    for a in "$@"; do
        if [[ "$a" =~ ^[A-Za-z0-9_@%+=:,./-]+$ ]]; then out+=("$a"); else out+=("'${a//\'/\'\\\'\'}'"); fi
    done
    printf '\n$ %s\n' "${out[*]}"
    local rc=0
    "$@" >"$SHOWN" || rc=$?
    head -n 16 "$SHOWN"
    n=$(wc -l <"$SHOWN")
    (( n <= 16 )) || echo "  ... ($((n - 16)) more lines)"
    return "$rc"
}

# json FILE KEY: a top-level member of a JSON file
json() { python3 -c 'import json,sys; v=json.load(open(sys.argv[1])).get(sys.argv[2]); print("" if v is None else v)' "$1" "$2"; }

C=(curl -sS --fail-with-body)
show "${C[@]}" -H 'Content-Type: model/obj' -H 'Prefer: wait=30' \
    --data-binary @sample.obj "$BASE/v1/jobs"
JOB=$(json "$SHOWN" id)
STATE=$(json "$SHOWN" state)
[[ -n "$JOB" ]] || { echo "quickstart: the POST answer has no job id" >&2; exit 1; }
[[ "$STATE" == succeeded ]] || { echo "quickstart: job $JOB is '$STATE' after Prefer: wait=30, not 'succeeded'" >&2; exit 1; }

show "${C[@]}" "$BASE/v1/jobs/$JOB"
show "${C[@]}" -o uv-daemon.obj "$BASE/v1/jobs/$JOB/result"
nv=$(grep -c '^v ' uv-daemon.obj || true)
nvt=$(grep -c '^vt ' uv-daemon.obj || true)
echo "(uv-daemon.obj: $nv vertices, $nvt texture coordinates)"
if [[ "$nv" -eq 0 || "$nv" != "$nvt" ]]; then
    echo "quickstart: the daemon's result does not have one vt per vertex" >&2
    exit 1
fi
show "${C[@]}" "$BASE/v1/jobs/$JOB/stats"
show "${C[@]}" "$BASE/v1/info"

echo
echo "quickstart: the CLI wrote uv.obj, the service uv-daemon.obj, both in $OUT_DIR"
if [[ "$serve" == yes ]]; then
    echo "quickstart: circlemapd keeps serving $BASE (try: curl $BASE/v1/jobs);" \
         "its log follows. Ctrl-C stops it."
    tail -n 0 -f "$LOG" &
    TAIL_PID=$!
    # A terminal's Ctrl-C reaches the daemon too (same process group) and
    # starts its drain; a signal sent to this script alone does not, so it
    # is passed on as SIGTERM when no drain has started within a second.
    # Not both: a second signal makes the daemon stop running jobs at once.
    stop_signal() {
        echo
        echo "quickstart: stopping circlemapd (it drains first)"
        for _ in $(seq 1 10); do
            grep -q '"event":"drain.start"' "$LOG" && return 0
            sleep 0.1
        done
        kill -TERM "$DAEMON_PID" 2>/dev/null || true
    }
    trap stop_signal INT TERM
    # wait returns above 128 when our trap interrupts it; then wait again
    # for the drain to finish (127: already reaped, rc holds its status).
    rc=0
    while :; do
        r=0
        wait "$DAEMON_PID" || r=$?
        (( r == 127 )) && break
        rc=$r
        (( r > 128 )) || break
    done
else
    echo "quickstart: stopping circlemapd (stdin is not a terminal, or --no-serve; --serve keeps it running)"
    kill -TERM "$DAEMON_PID"
    rc=0
    wait "$DAEMON_PID" || rc=$?
fi
DAEMON_PID=""
trap - INT TERM
if [[ "$rc" -ne 0 ]]; then
    echo "quickstart: circlemapd exited with status $rc (log: $LOG)" >&2
    exit 1
fi
echo "quickstart: circlemapd stopped cleanly; jobs and results stay in $OUT_DIR/data"
