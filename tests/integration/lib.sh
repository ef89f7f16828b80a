# lib.sh - helpers for the daemon's integration tests (sourced, not run).
#
# Each test starts the real circlemapd ($CM_DAEMON) on 127.0.0.1 with port
# 0 (the kernel picks a free port; the daemon logs it in its "listening"
# line, which start_daemon reads), with a data directory under a fresh
# temporary directory, and drives it with curl. Every daemon started is
# killed by the EXIT trap, whatever happens. JSON is read with python3
# (jget), so jq is not needed.
#
# Environment (set by ctest): CM_DAEMON, CM_CLI, CM_MAKE_SAMPLE,
# CM_SHARED_MESHES, CM_SOURCE_DIR (whose tests/cli/uvcheck.py and
# gltfcheck.py atlas_check and gltf_atlas_check use).
#
# CM_TEST_STORE=redis (the integration_redis_* entries of ctest) runs the
# same test against the Redis store: start_daemon then starts one
# redis-server for the test (redis_lib.sh) and gives each distinct data
# directory a Redis database of its own (the first 0, the next 1, ...), so a
# daemon restarted on the same directory finds its jobs again and one
# started on a new directory starts empty, as with the local directory;
# the directory itself still holds the upload spool.

set -uo pipefail

CM_TEST_NAME="$(basename "${BASH_SOURCE[1]:-$0}" .sh)"
CM_PIDS=()
CM_T="$(mktemp -d "${TMPDIR:-/tmp}/cm-$CM_TEST_NAME.XXXXXX")"
CM_STARTS=0
CM_CHECKS=0

cm_cleanup() {
    local pid
    for pid in "${CM_PIDS[@]}"; do
        kill -9 "$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
    done
    if [[ "${CM_KEEP:-0}" == "1" ]]; then
        echo "$CM_TEST_NAME: kept $CM_T"
    else
        rm -rf "$CM_T"
    fi
}
trap cm_cleanup EXIT
source "$(dirname "${BASH_SOURCE[0]}")/redis_lib.sh"
declare -A CM_REDIS_DB=()

fail() {
    echo "FAIL ($CM_TEST_NAME): $*" >&2
    if [[ -n "${DAEMON_LOG:-}" && -f "$DAEMON_LOG" ]]; then
        echo "---- last lines of the daemon log $DAEMON_LOG ----" >&2
        tail -n 30 "$DAEMON_LOG" >&2
    fi
    exit 1
}

note() { echo "$CM_TEST_NAME: $*"; }

# check DESCRIPTION COMMAND...: run the command, fail with the description if it fails.
check() {
    local what="$1"
    shift
    CM_CHECKS=$((CM_CHECKS + 1))
    "$@" || fail "$what"
}

# expect_eq DESCRIPTION ACTUAL EXPECTED
expect_eq() {
    CM_CHECKS=$((CM_CHECKS + 1))
    [[ "$2" == "$3" ]] || fail "$1: got '$2', expected '$3'"
}

finish() {
    echo "$CM_TEST_NAME: $CM_CHECKS checks passed"
    exit 0
}

need_tools() {
    [[ -x "${CM_DAEMON:-}" ]] || fail "CM_DAEMON (${CM_DAEMON:-unset}) is not an executable: build the circlemapd target"
    command -v curl >/dev/null || fail "curl is needed (scripts/install-deps.sh installs it)"
    command -v python3 >/dev/null || fail "python3 is needed (scripts/install-deps.sh installs it)"
}

# start_daemon DATADIR [FLAGS...]: start circlemapd, wait for it to listen.
# Sets DAEMON_PID, DAEMON_LOG, PORT, BASE.
start_daemon() {
    local dir="$1"
    shift
    CM_STARTS=$((CM_STARTS + 1))
    DAEMON_LOG="$CM_T/daemon.$CM_STARTS.log"
    # created here, so that the wait below never reads a file the daemon's
    # redirection has not opened yet ("sed: can't read ...")
    : >"$DAEMON_LOG"
    local -a store=()
    if [[ "${CM_TEST_STORE:-dir}" == redis ]]; then
        [[ -n "${REDIS_PID:-}" ]] || redis_start
        [[ -n "${CM_REDIS_DB[$dir]:-}" ]] || CM_REDIS_DB[$dir]=${#CM_REDIS_DB[@]}
        store=(--store "redis://127.0.0.1:$REDIS_PORT/${CM_REDIS_DB[$dir]}")
    fi
    "$CM_DAEMON" --listen 127.0.0.1:0 --data-dir "$dir" "${store[@]}" "$@" 2>"$DAEMON_LOG" &
    DAEMON_PID=$!
    CM_PIDS+=("$DAEMON_PID")
    PORT=""
    local i
    for i in $(seq 1 300); do
        PORT=$(sed -n 's/.*"event":"listening".*"port":\([0-9]*\).*/\1/p' "$DAEMON_LOG" | head -n 1)
        [[ -n "$PORT" ]] && break
        kill -0 "$DAEMON_PID" 2>/dev/null || fail "circlemapd exited at start-up (flags: $*)"
        sleep 0.1
    done
    [[ -n "$PORT" ]] || fail "circlemapd did not log its listening port within 30 s"
    BASE="http://127.0.0.1:$PORT"
}

# stop_daemon [SIGNAL]: signal the daemon (default TERM) and wait; sets DAEMON_RC.
stop_daemon() {
    local sig="${1:-TERM}"
    kill "-$sig" "$DAEMON_PID" 2>/dev/null || true
    DAEMON_RC=0
    wait "$DAEMON_PID" || DAEMON_RC=$?
}

# req METHOD PATH [CURL ARGS...]: one request; CODE = status, body in
# $CM_T/body, headers in $CM_T/headers.
req() {
    local m="$1" p="$2"
    shift 2
    local -a how=(-X "$m")
    [[ "$m" == "HEAD" ]] && how=(-I)
    CODE=$(curl -sS "${how[@]}" -o "$CM_T/body" -D "$CM_T/headers" -w '%{http_code}' "${CURL_EXTRA[@]}" "$@" "$BASE$p" 2>"$CM_T/curl.err") || CODE="000"
}
CURL_EXTRA=()

# header NAME: the value of a header of the last response.
header() { grep -i "^$1:" "$CM_T/headers" | tail -n 1 | cut -d: -f2- | tr -d '\r' | sed 's/^ *//'; }

# jget FILE PATH: a member of a JSON file ("a.b.0.c"); null when absent;
# objects, arrays and booleans as JSON.
jget() {
    python3 - "$1" "$2" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
for k in sys.argv[2].split("."):
    if k == "":
        continue
    if isinstance(d, list):
        d = d[int(k)] if int(k) < len(d) else None
    elif isinstance(d, dict):
        d = d.get(k)
    else:
        d = None
    if d is None:
        break
if d is None:
    print("null")
elif isinstance(d, (dict, list, bool)):
    print(json.dumps(d))
else:
    print(d)
EOF
}

# body_get PATH: jget on the last response body.
body_get() { jget "$CM_T/body" "$1"; }

# submit_obj FILE [SPEC-JSON] [CURL ARGS...]: raw OBJ upload; JOB = its id.
submit_obj() {
    local file="$1" spec="${2:-}"
    shift 2 2>/dev/null || shift $#
    local -a q=()
    [[ -n "$spec" ]] && q=(--url-query "spec=$spec")
    req POST /v1/jobs -H 'Content-Type: model/obj' --data-binary "@$file" "${q[@]}" "$@"
    JOB=$(body_get id)
}

# wait_final ID [SECONDS]: poll until the job is final; prints the state.
wait_final() {
    local id="$1" limit="${2:-120}" i state
    for i in $(seq 1 $((limit * 10))); do
        req GET "/v1/jobs/$id"
        if [[ "$CODE" == "200" ]]; then
            state=$(fast_get state)
            case "$state" in succeeded|failed|canceled) echo "$state"; return 0 ;; esac
        elif [[ "$CODE" != "000" ]]; then
            echo "http-$CODE"
            return 0
        fi
        sleep 0.1
    done
    echo "timeout"
}

# fast_get NAME: a top-level string member of the last (two-space indented)
# JSON response, without starting python; "null" for null.
fast_get() {
    sed -n -e "s/^  \"$1\": \"\(.*\)\",\{0,1\}\$/\1/p" -e "s/^  \"$1\": null,\{0,1\}\$/null/p" "$CM_T/body" | head -n 1
}

# wait_state ID STATE [SECONDS]: poll until the job is in STATE; fails
# early (return 1) when the job ends in another state first.
wait_state() {
    local id="$1" want="$2" limit="${3:-60}" i st
    for i in $(seq 1 $((limit * 20))); do
        req GET "/v1/jobs/$id"
        st=$(fast_get state)
        [[ "$CODE" == "200" && "$st" == "$want" ]] && return 0
        case "$st" in succeeded|failed|canceled) return 1 ;; esac
        sleep 0.05
    done
    return 1
}

# wait_busy ID [SECONDS]: poll until the job runs past its topology stage
# (it has started solving); 1 if it ended or never got there.
wait_busy() {
    local id="$1" limit="${2:-120}" i st
    for i in $(seq 1 $((limit * 20))); do
        req GET "/v1/jobs/$id"
        st=$(fast_get state)
        if [[ "$st" == running ]]; then
            case "$(fast_get stage)" in topology|null|"") ;; *) return 0 ;; esac
        fi
        case "$st" in succeeded|failed|canceled) return 1 ;; esac
        sleep 0.05
    done
    return 1
}

# slow_sample OUT SECONDS: a sample mesh whose run takes at least SECONDS
# with the CLI on this machine (the solver's speed changes with the build
# type, the machine and the code, so a fixed ring count would make a job
# either too quick to catch in the middle or needlessly slow). Rings grow
# by about 1.4 (twice the triangles) per try until a run is measurable,
# then aim at 1.15 times the wanted time, assuming the time grows as
# rings^e with e measured on the last two tries (2, time linear in the
# triangles, until both are measurable; at most 3), and at most doubling
# the rings per try: the solver is superlinear, so one long jump from a
# small mesh overshot two- to threefold (a 4 s mesh took 12 s), which made
# the tests slow and let a stage without progress callbacks outlast
# test_timeout's margin. SLOW_RINGS gets the count.
# The probe counts the CLI's CPU time (user + system), not its wall time:
# on a loaded machine (parallel builds, other tests) the wall time of the
# probe swells and would pick a mesh too small, while the daemon's job
# needs at least the same CPU time, so its wall time can only be longer.
# (A wall-clock probe took 3.2 s on a mesh the daemon then ran in 1.2 s,
# under a --job-timeout of 1 s that the job was meant to run past.)
slow_sample() {
    local out="$1" want="$2" rings=24 ms wall prev_rings=0 prev_ms=0 next
    local TIMEFORMAT='%R %U %S' # wall, user and system seconds of `time`
    [[ -x "${CM_CLI:-}" ]] || fail "CM_CLI (${CM_CLI:-unset}) is needed to size a slow mesh"
    while :; do
        sample "$out" "$rings"
        # bash's time keyword: no GNU time needed; its report goes to the
        # group's stderr, the CLI's own output to /dev/null (the gsub: a
        # locale may print the seconds with a decimal comma)
        { time OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 "$CM_CLI" "$out" "$CM_T/slow_probe.obj" -q \
            >/dev/null 2>&1; } 2>"$CM_T/slow_probe.time" ||
            fail "the CLI failed on the $rings-ring sample"
        read -r wall ms < <(awk '{ gsub(/,/, "."); printf "%d %d\n", $1 * 1000, ($2 + $3) * 1000 }' "$CM_T/slow_probe.time")
        [[ "$ms" =~ ^[0-9]+$ ]] || fail "could not read the CLI's CPU time: $(cat "$CM_T/slow_probe.time")"
        if (( ms >= want * 1000 || rings >= 400 )); then break; fi
        if (( ms > 200 )); then
            next=$(python3 - "$rings" "$ms" "$prev_rings" "$prev_ms" "$want" <<'EOF'
import math, sys
r, ms, pr, pms, want = map(float, sys.argv[1:])
e = 2.0
if pr > 0 and pms > 50 and ms > pms:
    e = min(3.0, max(2.0, math.log(ms / pms) / math.log(r / pr)))
goal = r * (1.15 * want * 1000 / ms) ** (1 / e)
print(int(min(400, max(r * 1.2 + 1, min(goal, 2 * r)))))
EOF
            )
        else
            next=$(( rings * 14 / 10 + 1 ))
        fi
        prev_rings=$rings prev_ms=$ms rings=$next
    done
    SLOW_RINGS=$rings
    note "slow mesh: $rings rings, $ms ms CPU ($wall ms wall) with the CLI"
}

# sample OUT [RINGS]: the project's sample disk (tools/make_sample.c).
sample() {
    local out="$1" rings="${2:-12}"
    "$CM_MAKE_SAMPLE" "$out" --rings "$rings" >/dev/null 2>&1 || fail "make_sample $out --rings $rings failed"
}

# vertex_count OBJ / vt_count OBJ
vertex_count() { grep -c '^v ' "$1"; }
vt_count() { grep -c '^vt ' "$1"; }

# tetrahedron OUT: a closed surface (no boundary): refused with "charts":
# "single" (or a prescribed boundary), an atlas of charts by default.
tetrahedron() {
    cat >"$1" <<'EOF'
v 0 0 0
v 1 0 0
v 0 1 0
v 0 0 1
f 1 3 2
f 1 2 4
f 2 3 4
f 3 1 4
EOF
}

# obj_to_gltf IN.obj OUT (.glb or .gltf): a minimal glTF 2.0 document with
# the OBJ's positions and triangles (float32 POSITION, uint32 indices, one
# node), binary or with an embedded data: URI buffer.
obj_to_gltf() {
    python3 - "$1" "$2" <<'EOF'
import base64, json, struct, sys
src, out = sys.argv[1], sys.argv[2]
pos, tri = [], []
for line in open(src):
    p = line.split()
    if not p:
        continue
    if p[0] == "v":
        pos.append(tuple(float(x) for x in p[1:4]))
    elif p[0] == "f":
        idx = [int(t.split("/")[0]) - 1 for t in p[1:]]
        for k in range(1, len(idx) - 1):
            tri.append((idx[0], idx[k], idx[k + 1]))
pbytes = b"".join(struct.pack("<3f", *v) for v in pos)
ibytes = b"".join(struct.pack("<3I", *t) for t in tri)
buf = pbytes + ibytes
mins = [min(v[i] for v in pos) for i in range(3)]
maxs = [max(v[i] for v in pos) for i in range(3)]
doc = {
    "asset": {"version": "2.0", "generator": "circlemap integration test"},
    "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "name": "sample"}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
    "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3", "min": mins, "max": maxs},
        {"bufferView": 1, "componentType": 5125, "count": 3 * len(tri), "type": "SCALAR"},
    ],
    "bufferViews": [
        {"buffer": 0, "byteOffset": 0, "byteLength": len(pbytes), "target": 34962},
        {"buffer": 0, "byteOffset": len(pbytes), "byteLength": len(ibytes), "target": 34963},
    ],
    "buffers": [{"byteLength": len(buf)}],
}
if out.endswith(".glb"):
    js = json.dumps(doc).encode()
    js += b" " * ((4 - len(js) % 4) % 4)
    bb = buf + b"\0" * ((4 - len(buf) % 4) % 4)
    total = 12 + 8 + len(js) + 8 + len(bb)
    with open(out, "wb") as f:
        f.write(struct.pack("<4sII", b"glTF", 2, total))
        f.write(struct.pack("<I4s", len(js), b"JSON") + js)
        f.write(struct.pack("<I4s", len(bb), b"BIN\0") + bb)
else:
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(buf).decode()
    json.dump(doc, open(out, "w"))
EOF
}

# gltf_info FILE: "<vertices> <has TEXCOORD_0 0|1> <binary 0|1>" of a glTF result.
gltf_info() {
    python3 - "$1" <<'EOF'
import json, struct, sys
b = open(sys.argv[1], "rb").read()
binary = b[:4] == b"glTF"
if binary:
    n = struct.unpack("<I", b[12:16])[0]
    doc = json.loads(b[20:20 + n])
else:
    doc = json.loads(b)
prim = doc["meshes"][0]["primitives"][0]
count = doc["accessors"][prim["attributes"]["POSITION"]]["count"]
print(count, int("TEXCOORD_0" in prim["attributes"]), int(binary))
EOF
}

# atlas_check NAME INPUT.obj RESULT.obj STATS.json [MAX_SEAM]: RESULT is a
# multi-chart atlas of INPUT: the input's v lines and triangles (its f
# lines when they are triangles), tests/cli/uvcheck.py's exact check with
# --require-bounds (0 flipped faces, 0 overlapping pairs of UV triangles,
# the default chart bounds) and a seam ratio at most MAX_SEAM (default 30),
# every vt in [0,1]^2, and STATS with atlas.charts >= 1.
atlas_check() {
    local name="$1" in="$2" out="$3" stats="$4" seam="${5:-30}"
    local src="${CM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}" report rc=0 charts
    expect_eq "$name: the input's v lines" "$(vertex_count "$out")" "$(vertex_count "$in")"
    expect_eq "$name: the input's triangles" "$(grep -c '^f ' "$out")" "$(triangle_count "$in")"
    report=$(python3 "$src/tests/cli/uvcheck.py" "$out" --require-bounds --max-seam "$seam") || rc=$?
    note "$name: $report"
    expect_eq "$name: uvcheck.py --require-bounds --max-seam $seam ($report)" "$rc" 0
    check "$name: every vt in [0,1]^2" \
        awk '/^vt /{ if ($2 < 0 || $2 > 1 || $3 < 0 || $3 > 1) bad++ } END { exit bad > 0 }' "$out"
    charts=$(jget "$stats" atlas.charts)
    CM_CHECKS=$((CM_CHECKS + 1))
    [[ "$charts" =~ ^[0-9]+$ ]] && (( charts >= 1 )) || fail "$name: atlas.charts is '$charts' in the statistics"
}

# triangle_count OBJ: the triangles of its faces (an n-gon counts n - 2).
triangle_count() { awk '/^f /{ n += NF - 3 } END { print n + 0 }' "$1"; }

# is_svg FILE: the file is an SVG document.
is_svg() { head -c 400 "$1" | grep -q '<svg'; }

# gltf_atlas_check RESULT INPUT STATS [MESH PRIMITIVE]: problems of a glTF
# atlas result (.glb/.gltf) of INPUT's primitive (default mesh 0
# primitive 0), read with tests/cli/
# gltfcheck.py: TEXCOORD_0 on every vertex, in [0,1]^2; STATS'
# gltf_vertex_origin naming for each written vertex an input POSITION
# element equal to its own; every UV triangle counter-clockwise. Prints
# the problems, "; "-separated, nothing when there are none.
gltf_atlas_check() {
    local src="${CM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
    (cd "$src/tests/cli" && python3 - "$1" "$2" "$3" "${4:-0}" "${5:-0}" <<'EOF'
import json, sys
import gltfcheck
out, inp, stats = sys.argv[1:4]
mi, pi = int(sys.argv[4]), int(sys.argv[5])
doc, bufs, probs = gltfcheck.load(out)
idoc, ibufs, iprobs = gltfcheck.load(inp)
st = json.load(open(stats))
prim = doc["meshes"][mi]["primitives"][pi]
if "TEXCOORD_0" not in prim["attributes"]:
    print("no TEXCOORD_0")
    sys.exit(0)
ipos = gltfcheck.read_accessor(idoc, ibufs, idoc["meshes"][mi]["primitives"][pi]["attributes"]["POSITION"])
pos = gltfcheck.read_accessor(doc, bufs, prim["attributes"]["POSITION"])
uv = gltfcheck.read_accessor(doc, bufs, prim["attributes"]["TEXCOORD_0"])
idx = gltfcheck.read_accessor(doc, bufs, prim["indices"])
origin = st.get("gltf_vertex_origin", [])
if len(uv) != len(pos):
    probs.append("TEXCOORD_0 count %d != POSITION count %d" % (len(uv), len(pos)))
if len(origin) != len(pos):
    probs.append("gltf_vertex_origin has %d entries for %d vertices" % (len(origin), len(pos)))
if any(not (0 <= c <= 1) for t in uv for c in t):
    probs.append("a UV outside [0,1]^2")
for k, o in enumerate(origin[:len(pos)]):
    if not (0 <= o < len(ipos)) or tuple(pos[k]) != tuple(ipos[o]):
        probs.append("vertex %d: POSITION differs from input vertex %d" % (k, o))
        break
flat = [i[0] if isinstance(i, (list, tuple)) else i for i in idx]
if len(flat) < 3:
    probs.append("no triangles")
for t in range(0, len(flat) - 2, 3):
    a, b, c = (uv[flat[t + j]] for j in range(3))
    if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) <= 0:
        probs.append("UV triangle %d not counter-clockwise" % (t // 3))
        break
print("; ".join(probs))
EOF
    )
}

# metric NAME_WITH_LABELS: its value in the last /metrics response body.
metric() { awk -v n="$1" '$1 == n { print $2; exit }' "$CM_T/body"; }
