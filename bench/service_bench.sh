#!/usr/bin/env bash
# service_bench.sh - the benchmark of circlemapd, the HTTP job service.
#
# A benchmark, not a test (not in ctest): it asserts nothing about the
# numbers, it measures them, and fails only when the service does (a job
# that does not succeed, a result that is not a mesh with UVs). It answers
# the three questions of the service issue:
#
#   1. Jobs per minute for a ~10K-face and a ~40K-face mesh with the default
#      number of workers (the core count): CLIENTS concurrent clients (default
#      twice the workers, so the queue never runs dry) submit for SECONDS
#      seconds each; a client's job is POST /v1/jobs (raw model/obj body,
#      Prefer: wait=60; polled when the wait runs out), GET .../result (checked
#      to be an OBJ with vt lines) and DELETE (so the data directory stays
#      small, as a well-behaved client does). Jobs per minute = succeeded jobs
#      / wall clock from the first submit to the last success.
#   2. p50/p99 latency of status polls under load: wrk runs GET
#      /v1/jobs/{id} of a running job (a large sample mesh, about 0.8M faces,
#      which runs for longer than the wrk window) for WRK_SECONDS while
#      two more clients keep submitting 40K-face jobs, so both workers
#      compute during the whole window. The script reports whether the polled
#      job was running for the whole window (from its started_at/finished_at).
#   3. The service's overhead over the CLI on the same mesh: the CLI's wall
#      time (median of 3 runs, `circlemap IN OUT.obj -q`, OPENBLAS_NUM_THREADS=1
#      as the daemon sets for its workers) against the service's
#      submit -> succeeded time with one client and an idle queue (median of
#      SINGLE_RUNS, Prefer: wait, which answers as soon as the job ends).
#      The service also writes the preview SVG, the stats document and the
#      upload with fsyncs; the CLI with --stats and --preview is timed too.
#      Wall times on a shared machine move with whatever else runs, so the
#      CPU time is reported too: the CLI's (rusage of the child) and the
#      daemon's per job (user + system from /proc/PID/stat over the runs,
#      HTTP handling, the upload check and the stores included), idle and
#      under load. The load average before and after is printed with them.
#
# The meshes are the project's own sample (tools/make_sample.c --rings N:
# 6 N^2 triangles; 41 rings = 10,086 faces, 82 rings = 40,344 faces), so the
# benchmark runs from a bare clone without ../shared.
#
# Steps: build Release (scripts/build.sh, targets circlemap, circlemapd,
# make_sample) into $BUILD_DIR, install wrk with apt-get if it is missing
# (Debian 12 package "wrk"; as root or through sudo; if that is impossible
# it falls back to autocannon through npx from the npm registry), start
# circlemapd on 127.0.0.1 port 0 (the kernel picks a free port) with a
# temporary data directory and default workers, run the phases above, stop
# the daemon, print a Markdown table. Everything it starts is stopped by the
# EXIT trap; the temporary directory is removed unless KEEP=1.
#
# Usage: bench/service_bench.sh
# Environment (defaults): BUILD_DIR (build-bench), SECONDS_PER_SIZE (60),
#   CLIENTS (2 x workers), SINGLE_RUNS (5), WRK_SECONDS (20), WRK_THREADS (2),
#   WRK_CONNECTIONS (8), LONG_RINGS (360), SMALL_RINGS (41), LARGE_RINGS (82),
#   MARKDOWN (a file to write the table to as well), KEEP (0), POLLER (wrk or
#   autocannon; default wrk, installed if missing).
# Needs: cmake and a compiler (scripts/install-deps.sh), curl, python3.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-build-bench}"
[[ "$BUILD_DIR" == /* ]] || BUILD_DIR="$ROOT/$BUILD_DIR"
SECONDS_PER_SIZE="${SECONDS_PER_SIZE:-60}"
SINGLE_RUNS="${SINGLE_RUNS:-5}"
WRK_SECONDS="${WRK_SECONDS:-20}"
WRK_THREADS="${WRK_THREADS:-2}"
WRK_CONNECTIONS="${WRK_CONNECTIONS:-8}"
LONG_RINGS="${LONG_RINGS:-360}"
SMALL_RINGS="${SMALL_RINGS:-41}"
LARGE_RINGS="${LARGE_RINGS:-82}"

say() { echo "service_bench: $*" >&2; }
die() { say "error: $*"; exit 1; }

command -v python3 >/dev/null || die "python3 is needed (scripts/install-deps.sh installs it)"
command -v curl >/dev/null || die "curl is needed (scripts/install-deps.sh installs it)"

# ---- build ---------------------------------------------------------------------
say "building Release into $BUILD_DIR"
JOBS="${JOBS:-2}" "$ROOT/scripts/build.sh" -t circlemap -t circlemapd -t make_sample "$BUILD_DIR" \
    -DCMAKE_BUILD_TYPE=Release -DCM_SANITIZE=OFF >"${TMPDIR:-/tmp}/service_bench.build.log" 2>&1 ||
    { tail -n 30 "${TMPDIR:-/tmp}/service_bench.build.log" >&2; die "the build failed"; }
CLI="$BUILD_DIR/circlemap"
DAEMON="$BUILD_DIR/circlemapd"
SAMPLE="$BUILD_DIR/make_sample"

# ---- the load generator for status polls ------------------------------------
POLLER="${POLLER:-}" # wrk or autocannon: forces the choice
if [[ -n "$POLLER" ]]; then
    [[ "$POLLER" == wrk || "$POLLER" == autocannon ]] || die "POLLER must be wrk or autocannon, not '$POLLER'"
elif command -v wrk >/dev/null; then
    POLLER=wrk
else
    say "wrk is missing: installing the Debian package wrk with apt-get"
    sudo_cmd=()
    [[ "$(id -u)" -eq 0 ]] || sudo_cmd=(sudo -n)
    if "${sudo_cmd[@]}" apt-get install -y wrk >/dev/null 2>&1 ||
        { "${sudo_cmd[@]}" apt-get update >/dev/null 2>&1 && "${sudo_cmd[@]}" apt-get install -y wrk >/dev/null 2>&1; }; then
        POLLER=wrk
    elif command -v npx >/dev/null; then
        say "apt-get could not install wrk: using autocannon from the npm registry (npx --yes autocannon)"
        POLLER=autocannon
    else
        die "neither wrk (apt-get install wrk) nor npx (for autocannon) is available"
    fi
fi

if [[ "$POLLER" == autocannon ]]; then # fetched now, so that the download is not timed
    npx --yes autocannon --version >/dev/null 2>&1 || die "npx could not fetch autocannon from the npm registry"
fi

TMP="$(mktemp -d "${TMPDIR:-/tmp}/cm-service-bench.XXXXXX")"
DAEMON_PID=""
LOAD_PID=""
cleanup() {
    local pid
    for pid in "$LOAD_PID" "$DAEMON_PID"; do
        [[ -n "$pid" ]] || continue
        kill "$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
    done
    if [[ "${KEEP:-0}" == 1 ]]; then say "kept $TMP"; else rm -rf "$TMP"; fi
}
trap cleanup EXIT

# ---- the client (python3, standard library) ---------------------------------------
cat >"$TMP/client.py" <<'EOF'
"""HTTP client side of service_bench.sh. Subcommands print one JSON object.

  cli CLI MESH RUNS [ARGS...]       wall time of the CLI (median of RUNS)
  single BASE MESH RUNS             one client, sequential jobs
  throughput BASE MESH CLIENTS SECONDS  concurrent clients, jobs per minute
  submit BASE MESH                  POST without waiting: the job id
  wait-running BASE ID TIMEOUT      until the job is running
  window BASE ID T0 T1              was the job running over [T0, T1] (epoch s)
  delete BASE ID                    DELETE the job
"""
import datetime, http.client, json, os, resource, statistics, subprocess, sys, threading, time, urllib.parse

FINAL = ("succeeded", "failed", "canceled")


class Client:
    def __init__(self, base):
        u = urllib.parse.urlsplit(base)
        self.host, self.port = u.hostname, u.port
        self.conn = None

    def request(self, method, path, body=None, headers=None):
        for attempt in (0, 1):  # one reconnect: a keep-alive connection the server closed
            try:
                if self.conn is None:
                    self.conn = http.client.HTTPConnection(self.host, self.port, timeout=300)
                self.conn.request(method, path, body=body, headers=headers or {})
                r = self.conn.getresponse()
                data = r.read()
                if r.getheader("Connection", "").lower() == "close":
                    self.conn.close()
                    self.conn = None
                return r.status, data
            except (http.client.HTTPException, OSError):
                if self.conn:
                    self.conn.close()
                self.conn = None
                if attempt:
                    raise

    def status(self, job_id):
        st, data = self.request("GET", f"/v1/jobs/{job_id}")
        if st != 200:
            raise RuntimeError(f"GET /v1/jobs/{job_id}: HTTP {st}: {data[:200]!r}")
        return json.loads(data)

    def run_job(self, body, fetch=True):
        """One job: submit (waiting), poll if needed, fetch and delete.
        Returns a dict of times (monotonic) and the final document."""
        t0 = time.monotonic()
        st, data = self.request("POST", "/v1/jobs", body,
                                {"Content-Type": "model/obj", "Prefer": "wait=60"})
        if st not in (200, 201, 202):
            raise RuntimeError(f"POST /v1/jobs: HTTP {st}: {data[:300]!r}")
        doc = json.loads(data)
        while doc["state"] not in FINAL:
            time.sleep(0.02)
            doc = self.status(doc["id"])
        t1 = time.monotonic()
        if doc["state"] != "succeeded":
            raise RuntimeError(f"job {doc['id']} {doc['state']}: {json.dumps(doc.get('error'))[:300]}")
        out = {"t_submit": t0, "t_success": t1, "doc": doc}
        if fetch:
            st, res = self.request("GET", f"/v1/jobs/{doc['id']}/result")
            if st != 200 or b"\nvt " not in res:
                raise RuntimeError(f"GET result of {doc['id']}: HTTP {st}, {len(res)} bytes, no vt lines")
            out["t_result"] = time.monotonic()
            out["result_bytes"] = len(res)
            self.request("DELETE", f"/v1/jobs/{doc['id']}")
        return out


def daemon_cpu():
    """CPU seconds (user + system) the daemon has used: unlike wall time,
    not inflated by other processes competing for the cores."""
    with open(f"/proc/{os.environ['CM_BENCH_DAEMON_PID']}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def iso(s):
    return datetime.datetime.strptime(s, "%Y-%m-%dT%H:%M:%S.%fZ").replace(
        tzinfo=datetime.timezone.utc).timestamp()


def pct(xs, p):
    xs = sorted(xs)
    k = min(len(xs) - 1, max(0, int(round(p / 100 * (len(xs) - 1)))))
    return xs[k]


def main():
    cmd, args = sys.argv[1], sys.argv[2:]
    if cmd == "cli":
        cli, mesh, runs, extra = args[0], args[1], int(args[2]), args[3:]
        times, cpu = [], []
        for k in range(runs):
            t0, c0 = time.monotonic(), children_cpu()
            subprocess.run([cli, mesh, sys.argv[0] + f".cli{k}.obj", "-q"] + extra, check=True)
            times.append(time.monotonic() - t0)
            cpu.append(children_cpu() - c0)
        print(json.dumps({"median_s": statistics.median(times), "runs_s": times,
                          "median_cpu_s": statistics.median(cpu)}))
    elif cmd == "single":
        c = Client(args[0])
        body = open(args[1], "rb").read()
        lat, res, run, queued = [], [], [], []
        c0 = daemon_cpu()
        for _ in range(int(args[2])):
            j = c.run_job(body)
            d = j["doc"]
            lat.append(j["t_success"] - j["t_submit"])
            res.append(j["t_result"] - j["t_submit"])
            run.append(iso(d["finished_at"]) - iso(d["started_at"]))
            queued.append(iso(d["started_at"]) - iso(d["created_at"]))
        print(json.dumps({"median_s": statistics.median(lat), "runs_s": lat,
                          "median_with_result_s": statistics.median(res),
                          "median_server_run_s": statistics.median(run),
                          "median_server_queued_s": statistics.median(queued),
                          "daemon_cpu_per_job_s": (daemon_cpu() - c0) / len(lat)}))
    elif cmd == "throughput":
        base, body = args[0], open(args[1], "rb").read()
        clients, seconds = int(args[2]), float(args[3])
        deadline = time.monotonic() + seconds
        c0 = daemon_cpu()
        done, errors, lock = [], [], threading.Lock()

        def worker():
            c = Client(base)
            while time.monotonic() < deadline:
                try:
                    j = c.run_job(body)
                    with lock:
                        done.append(j)
                except Exception as e:  # reported, and the benchmark fails
                    with lock:
                        errors.append(str(e))
                    return
        threads = [threading.Thread(target=worker) for _ in range(clients)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        out = {"jobs": len(done), "errors": errors[:5], "error_count": len(errors), "clients": clients,
               "daemon_cpu_per_job_s": (daemon_cpu() - c0) / max(1, len(done))}
        if done:
            first = min(j["t_submit"] for j in done)
            last = max(j["t_success"] for j in done)
            lat = [j["t_success"] - j["t_submit"] for j in done]
            run = [iso(j["doc"]["finished_at"]) - iso(j["doc"]["started_at"]) for j in done]
            out.update({"span_s": last - first, "jobs_per_min": len(done) / (last - first) * 60,
                        "latency_p50_s": pct(lat, 50), "latency_p99_s": pct(lat, 99),
                        "server_run_p50_s": pct(run, 50)})
        print(json.dumps(out))
    elif cmd == "submit":
        c = Client(args[0])
        st, data = c.request("POST", "/v1/jobs", open(args[1], "rb").read(), {"Content-Type": "model/obj"})
        if st != 202:
            raise SystemExit(f"POST /v1/jobs: HTTP {st}: {data[:300]!r}")
        print(json.dumps({"id": json.loads(data)["id"]}))
    elif cmd == "wait-running":
        c = Client(args[0])
        end = time.monotonic() + float(args[2])
        while True:
            d = c.status(args[1])
            if d["state"] == "running" or d["state"] in FINAL or time.monotonic() > end:
                print(json.dumps({"state": d["state"]}))
                return
            time.sleep(0.05)
    elif cmd == "window":
        d = Client(args[0]).status(args[1])
        t0, t1 = float(args[2]), float(args[3])
        started = iso(d["started_at"]) if d.get("started_at") else None
        finished = iso(d["finished_at"]) if d.get("finished_at") else None
        lo = max(t0, started) if started else t1
        hi = min(t1, finished) if finished else t1
        print(json.dumps({"state": d["state"], "running_fraction": max(0.0, hi - lo) / (t1 - t0),
                          "stage": d.get("stage"), "progress": d.get("progress")}))
    elif cmd == "delete":
        st, _ = Client(args[0]).request("DELETE", f"/v1/jobs/{args[1]}")
        print(json.dumps({"status": st}))
    else:
        raise SystemExit(f"unknown subcommand {cmd}")


main()
EOF
client() { python3 "$TMP/client.py" "$@"; }
jfield() { python3 -c 'import json,sys; d=json.loads(sys.argv[1]); v=d
for k in sys.argv[2].split("."): v=v[k]
print(v)' "$1" "$2"; }

# ---- the meshes -----------------------------------------------------------------
for r in "$SMALL_RINGS" "$LARGE_RINGS" "$LONG_RINGS"; do
    "$SAMPLE" "$TMP/sample-$r.obj" --rings "$r" 2>/dev/null || die "make_sample --rings $r failed"
done
faces() { echo $((6 * $1 * $1)); }

# ---- the daemon -----------------------------------------------------------------
LOG="$TMP/daemon.log"
"$DAEMON" --listen 127.0.0.1:0 --data-dir "$TMP/data" 2>"$LOG" &
DAEMON_PID=$!
export CM_BENCH_DAEMON_PID="$DAEMON_PID"
PORT=""
for _ in $(seq 1 300); do
    PORT=$(sed -n 's/.*"event":"listening".*"port":\([0-9]*\).*/\1/p' "$LOG" | head -n 1)
    [[ -n "$PORT" ]] && break
    kill -0 "$DAEMON_PID" 2>/dev/null || { cat "$LOG" >&2; die "circlemapd exited at start-up"; }
    sleep 0.1
done
[[ -n "$PORT" ]] || die "circlemapd did not log its port within 30 s"
BASE="http://127.0.0.1:$PORT"
INFO="$(curl -sf "$BASE/v1/info")" || die "GET /v1/info failed"
WORKERS="$(jfield "$INFO" limits.workers)"
CLIENTS="${CLIENTS:-$((2 * WORKERS))}"
say "circlemapd $(jfield "$INFO" version) on $BASE, $WORKERS workers (default), $(nproc) cores"

LOAD_BEFORE="$(cut -d' ' -f1-3 /proc/loadavg)"

# Warm-up: the first job pays for page faults and lazy library start-up.
client single "$BASE" "$TMP/sample-$SMALL_RINGS.obj" 1 >/dev/null || die "the warm-up job failed"

# ---- 3. overhead over the CLI (idle service, one client) -------------------------
declare -A CLI_S CLI_ALL_S SVC_S SVC_RES_S SVC_RUN_S JPM NJOBS SPAN LAT50 LAT99 RUN50 CLI_CPU SVC_CPU LOAD_CPU
for r in "$SMALL_RINGS" "$LARGE_RINGS"; do
    m="$TMP/sample-$r.obj"
    say "$(faces "$r") faces: CLI x3, service x$SINGLE_RUNS (one client, idle queue)"
    j="$(OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 client cli "$CLI" "$m" 3)"
    CLI_S[$r]="$(jfield "$j" median_s)"
    CLI_CPU[$r]="$(jfield "$j" median_cpu_s)"
    j="$(OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 client cli "$CLI" "$m" 3 --stats "$TMP/cli.json" --preview "$TMP/cli.svg")"
    CLI_ALL_S[$r]="$(jfield "$j" median_s)"
    j="$(client single "$BASE" "$m" "$SINGLE_RUNS")" || die "a single-client job failed"
    SVC_S[$r]="$(jfield "$j" median_s)"
    SVC_RES_S[$r]="$(jfield "$j" median_with_result_s)"
    SVC_RUN_S[$r]="$(jfield "$j" median_server_run_s)"
    SVC_CPU[$r]="$(jfield "$j" daemon_cpu_per_job_s)"
done

# ---- 1. jobs per minute ------------------------------------------------------------
for r in "$SMALL_RINGS" "$LARGE_RINGS"; do
    say "$(faces "$r") faces: $CLIENTS clients submitting for $SECONDS_PER_SIZE s"
    j="$(client throughput "$BASE" "$TMP/sample-$r.obj" "$CLIENTS" "$SECONDS_PER_SIZE")"
    [[ "$(jfield "$j" error_count)" == 0 ]] || die "jobs failed in the throughput run: $(jfield "$j" errors)"
    JPM[$r]="$(jfield "$j" jobs_per_min)"
    NJOBS[$r]="$(jfield "$j" jobs)"
    SPAN[$r]="$(jfield "$j" span_s)"
    LAT50[$r]="$(jfield "$j" latency_p50_s)"
    LAT99[$r]="$(jfield "$j" latency_p99_s)"
    RUN50[$r]="$(jfield "$j" server_run_p50_s)"
    LOAD_CPU[$r]="$(jfield "$j" daemon_cpu_per_job_s)"
done

# ---- 2. status polls under load ---------------------------------------------------
say "status polls: a $(faces "$LONG_RINGS")-face job running, 2 clients submitting $(faces "$LARGE_RINGS")-face jobs, $POLLER for $WRK_SECONDS s"
LONG_ID="$(jfield "$(client submit "$BASE" "$TMP/sample-$LONG_RINGS.obj")" id)" || die "cannot submit the long job"
st="$(jfield "$(client wait-running "$BASE" "$LONG_ID" 120)" state)"
[[ "$st" == running ]] || die "the long job is $st, not running"
client throughput "$BASE" "$TMP/sample-$LARGE_RINGS.obj" 2 "$((WRK_SECONDS + 3))" >"$TMP/load.json" &
LOAD_PID=$!
sleep 1
T0="$(date +%s.%N)"
if [[ "$POLLER" == wrk ]]; then
    wrk -t "$WRK_THREADS" -c "$WRK_CONNECTIONS" -d "${WRK_SECONDS}s" --latency -s "$ROOT/bench/poll.lua" \
        "$BASE/v1/jobs/$LONG_ID" >"$TMP/poll.out" 2>&1 || { cat "$TMP/poll.out" >&2; die "wrk failed"; }
    P="$(grep '^POLL_RESULT' "$TMP/poll.out")" || { cat "$TMP/poll.out" >&2; die "no POLL_RESULT line from wrk"; }
    pget() { sed -n "s/.* $1=\([0-9.]*\).*/\1/p" <<<"$P"; }
    RPS="$(pget rps)"; P50_MS="$(awk -v u="$(pget p50_us)" 'BEGIN{printf "%.2f", u/1000}')"
    P99_MS="$(awk -v u="$(pget p99_us)" 'BEGIN{printf "%.2f", u/1000}')"
    NREQ="$(pget requests)"; ERRS="$(( $(pget errors) + $(pget non2xx) ))"
else
    npx --yes autocannon -j -c "$WRK_CONNECTIONS" -d "$WRK_SECONDS" -H 'Accept: application/json' \
        "$BASE/v1/jobs/$LONG_ID" >"$TMP/poll.json" 2>"$TMP/poll.err" || { cat "$TMP/poll.err" >&2; die "autocannon failed"; }
    read -r RPS P50_MS P99_MS NREQ ERRS < <(python3 -c 'import json,sys; d=json.load(open(sys.argv[1]))
print("%.1f %.2f %.2f %d %d" % (d["requests"]["average"], d["latency"]["p50"], d["latency"]["p99"],
      d["requests"]["total"], d["errors"] + d["timeouts"] + d.get("non2xx", 0)))' "$TMP/poll.json")
fi
T1="$(date +%s.%N)"
W="$(client window "$BASE" "$LONG_ID" "$T0" "$T1")"
wait "$LOAD_PID" || die "the background load failed"
LOAD_PID=""
LOAD="$(cat "$TMP/load.json")"
[[ "$(jfield "$LOAD" error_count)" == 0 ]] || die "background jobs failed: $(jfield "$LOAD" errors)"
client delete "$BASE" "$LONG_ID" >/dev/null
RUNNING_PCT="$(awk -v f="$(jfield "$W" running_fraction)" 'BEGIN{printf "%.0f", 100*f}')"

kill -TERM "$DAEMON_PID" 2>/dev/null || true
wait "$DAEMON_PID" 2>/dev/null || true
DAEMON_PID=""

# ---- the table ----------------------------------------------------------------------
f3() { awk -v x="$1" 'BEGIN{printf "%.3f", x}'; }
f0() { awk -v x="$1" 'BEGIN{printf "%.0f", x}'; }
{
    echo "circlemapd service benchmark: $(date -u +%Y-%m-%d), $(nproc) cores, $WORKERS workers (default), Release build, sample meshes from make_sample --rings N; load average before $LOAD_BEFORE, after $(cut -d' ' -f1-3 /proc/loadavg) (other processes on the machine skew the figures)."
    echo
    echo "| mesh | faces | jobs/min ($CLIENTS clients) | jobs in run | run s | job latency p50 / p99 s under load | server-side run p50 s under load | CLI s (median of 3) | CLI with --stats --preview s | service submit->succeeded s (1 client, idle, median of $SINGLE_RUNS) | overhead over CLI | server-side run s (idle) | submit->result downloaded s |"
    echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    for r in "$SMALL_RINGS" "$LARGE_RINGS"; do
        ov_ms="$(awk -v s="${SVC_S[$r]}" -v c="${CLI_S[$r]}" 'BEGIN{printf "%+.0f ms (%.2fx)", 1000*(s-c), s/c}')"
        echo "| sample-$r | $(faces "$r") | $(f0 "${JPM[$r]}") | ${NJOBS[$r]} | $(awk -v x="${SPAN[$r]}" 'BEGIN{printf "%.1f", x}') | $(f3 "${LAT50[$r]}") / $(f3 "${LAT99[$r]}") | $(f3 "${RUN50[$r]}") | $(f3 "${CLI_S[$r]}") | $(f3 "${CLI_ALL_S[$r]}") | $(f3 "${SVC_S[$r]}") | $ov_ms | $(f3 "${SVC_RUN_S[$r]}") | $(f3 "${SVC_RES_S[$r]}") |"
    done
    echo
    echo "CPU time (user + system; less sensitive than wall time to other processes on the machine, though cache and memory contention still move it): the CLI's per run (median of 3), the daemon's per job (its /proc counters over the runs, HTTP handling included)."
    echo
    echo "| mesh | faces | CLI CPU s | service CPU s per job, 1 client | CPU overhead | service CPU s per job, $CLIENTS clients |"
    echo "|---|---:|---:|---:|---:|---:|"
    for r in "$SMALL_RINGS" "$LARGE_RINGS"; do
        echo "| sample-$r | $(faces "$r") | $(f3 "${CLI_CPU[$r]}") | $(f3 "${SVC_CPU[$r]}") | $(awk -v s="${SVC_CPU[$r]}" -v c="${CLI_CPU[$r]}" 'BEGIN{printf "%+.0f ms (%.2fx)", 1000*(s-c), s/c}') | $(f3 "${LOAD_CPU[$r]}") |"
    done
    echo
    echo "| status polls (GET /v1/jobs/{id}) | tool | connections | duration s | requests | req/s | p50 ms | p99 ms | errors | polled job running | background |"
    echo "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"
    echo "| $(faces "$LONG_RINGS")-face job, $WORKERS workers busy | $POLLER | $WRK_CONNECTIONS | $WRK_SECONDS | $NREQ | $(f0 "$RPS") | $P50_MS | $P99_MS | $ERRS | ${RUNNING_PCT}% of the window | $(jfield "$LOAD" jobs) jobs of $(faces "$LARGE_RINGS") faces from 2 clients |"
} | tee "${MARKDOWN:-/dev/null}"
