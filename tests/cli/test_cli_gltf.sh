#!/usr/bin/env bash
# test_cli_gltf.sh - the CLI reads and writes glTF 2.0 (.glb, .gltf).
#
# `circlemap IN OUT` takes glTF through core/include/circlemap_gltf.h, the wrapper the daemon
# uses, and must behave as the daemon does: weld by position unless
# --no-weld, refuse a file with several triangle primitives unless
# --mesh/--primitive picks one (the error lists them), and write the input
# document back with TEXCOORD_0 added to the mapped primitive.
#
# Part 1 needs nothing but python3: it writes small .gltf files with
# data: URI buffers (a bumpy grid split along a seam, as exporters split
# vertices along UV seams, with a NORMAL attribute, a material, a node
# transform and extras; optionally a second mesh) and checks
#   - .gltf -> .glb and .gltf: exit 0, TEXCOORD_0 on the primitive, a float
#     VEC2 accessor with the POSITION count, every value finite, not all
#     equal; the seam's duplicate vertices share their UV and the stats
#     count them as welded (welding is the default); nodes, materials, extras and NORMAL kept; the GLB's header
#     length equals the file's;
#   - a second run writes the same bytes;
#   - --no-weld keeps the seam apart: the grid is two pieces -> exit 3;
#   - the output format: .obj output has one vt per POSITION; a file without
#     an extension is sniffed (JSON / GLB magic) and written in its own
#     format; --format picks the format for OUT "-" (stdout);
#   - two triangle primitives without --mesh: exit 3 or 4, no output, the
#     message lists both; --mesh 1 maps mesh 1 only;
#   - bad files fail cleanly (exit 3, a message, no output file, no
#     signal): a truncated GLB, broken JSON, an index outside its accessor;
#   - an OBJ input cannot be written as glTF, nor take --primitive (exit 1).
# Part 2 runs on the shared glTF meshes ($CM_SHARED_MESHES, see its
# MANIFEST.md): camelhead-assimp.glb (a 22704-face disk written by assimp)
# maps with the same checks and the same bytes twice; a copy with a second
# primitive fails listing both, and maps with --mesh 0 --primitive 1; a
# truncated copy and Box-Draco.gltf (required Draco extension) fail cleanly;
# the strip and fan files map. Without the shared meshes part 2 cannot run:
# the script then exits 77 (skipped) after part 1 passed.
#
# The .gltf outputs checked here are written with --embed (data: URI
# buffers, which tests/cli/gltfcheck.py reads); the default .gltf + OUT.bin
# output and separate inputs are test_cli_gltf_separate.sh's.
#
# Run by ctest (which sets CM_CLI and CM_SHARED_MESHES); by hand:
#   CM_CLI=build/circlemap CM_SHARED_MESHES=../shared/data/meshes bash tests/cli/test_cli_gltf.sh
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
CLI="${CM_CLI:-$ROOT/build/circlemap}"
if [[ ! -x "$CLI" ]]; then
    echo "test_cli_gltf: CLI '$CLI' is not an executable (set CM_CLI)" >&2
    exit 1
fi
if ! command -v python3 >/dev/null; then
    echo "test_cli_gltf: python3 is needed to write and read the glTF files" >&2
    exit 1
fi

TMP="$(mktemp -d "${TMPDIR:-/tmp}/cm-cli-gltf.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT
pass=0
fail=0

ok() { pass=$((pass + 1)); echo "ok   $*"; }
bad() {
    fail=$((fail + 1))
    echo "FAIL $1"
    shift
    local l
    for l in "$@"; do [[ -z "$l" ]] || echo "       $l"; done
}

# run [ARGS...]: run the CLI; sets rc, err_text (stdout goes to $TMP/stdout).
run() {
    rc=0
    # --charts single: these are the one-disk glTF writer's checks (a disk
    # whose natural map misses the atlas bounds would otherwise be charts)
    "$CLI" "$@" --charts single >"$TMP/stdout" 2>"$TMP/stderr" </dev/null || rc=$?
    err_text="$(cat "$TMP/stderr")"
}
what() { printf 'exit %s; stderr: %s' "$rc" "$(head -c 600 <<<"${err_text:-<empty>}")"; }
sanitizer_clean() { ! grep -Eq 'AddressSanitizer|LeakSanitizer|runtime error:' <<<"$err_text"; }

# The glTF reader and checker, shared by both parts: tests/cli/gltfcheck.py.

# The generator of part 1's files.
cat >"$TMP/gengltf.py" <<'EOF'
"""Write a small glTF with data: URI buffers.

usage: gengltf.py OUT.gltf [--two-meshes] [--bad-index]
A 7 x 7 vertex grid on a bump, 72 triangles, split along the column
x = 3 into two halves that duplicate the seam's 7 vertices (bitwise equal
positions), with NORMAL, a material, a node with a translation and a
non-uniform scale, and extras. --two-meshes adds a second mesh (a
2-triangle square) on its own node; --bad-index makes one index point past
the POSITION accessor."""
import base64, json, math, struct, sys

out = sys.argv[1]
two = "--two-meshes" in sys.argv
bad_index = "--bad-index" in sys.argv
n = 7
pos, nrm, idx = [], [], []
vid = {}
def vertex(c, r, side):
    # seam vertices (c == 3) exist once per side
    key = (c, r, side if c == 3 else 0)
    if key not in vid:
        x, y = c / (n - 1), r / (n - 1)
        z = 0.3 * math.exp(-6 * ((x - 0.4) ** 2 + (y - 0.55) ** 2)) + 0.1 * x * y
        vid[key] = len(pos)
        pos.append((x, y, z))
        nrm.append((0.0, 0.0, 1.0))
    return vid[key]
for r in range(n - 1):
    for c in range(n - 1):
        side = 0 if c < 3 else 1
        a, b = vertex(c, r, side), vertex(c + 1, r, side)
        cc, d = vertex(c + 1, r + 1, side), vertex(c, r + 1, side)
        idx += [a, b, cc, a, cc, d]
if bad_index:
    idx[17] = len(pos) + 5

blob = bytearray()
views, accessors = [], []
def add(data, target, comp, typ, count, minmax=None):
    while len(blob) % 4:
        blob.append(0)
    views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data), "target": target})
    blob.extend(data)
    acc = {"bufferView": len(views) - 1, "componentType": comp, "count": count, "type": typ}
    if minmax:
        acc["min"], acc["max"] = minmax
    accessors.append(acc)
    return len(accessors) - 1
def vec3s(vs):
    return b"".join(struct.pack("<3f", *v) for v in vs)
def bounds(vs):
    return [[min(v[k] for v in vs) for k in range(3)], [max(v[k] for v in vs) for k in range(3)]]
# positions are rounded to float32 first, so that min/max match the stored values
pos = [struct.unpack("<3f", struct.pack("<3f", *p)) for p in pos]
p_acc = add(vec3s(pos), 34962, 5126, "VEC3", len(pos), bounds(pos))
n_acc = add(vec3s(nrm), 34962, 5126, "VEC3", len(nrm))
i_acc = add(struct.pack(f"<{len(idx)}H", *idx), 34963, 5123, "SCALAR", len(idx))
meshes = [{"name": "grid", "primitives": [{"attributes": {"POSITION": p_acc, "NORMAL": n_acc},
                                           "indices": i_acc, "material": 0, "mode": 4}]}]
nodes = [{"name": "grid-node", "mesh": 0, "translation": [1.0, 2.0, 3.0], "scale": [1.0, 1.5, 1.0],
          "extras": {"kept": "yes"}}]
if two:
    sq = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.2), (0.0, 1.0, 0.0)]
    q_acc = add(vec3s(sq), 34962, 5126, "VEC3", 4, bounds(sq))
    qi_acc = add(struct.pack("<6H", 0, 1, 2, 0, 2, 3), 34963, 5123, "SCALAR", 6)
    meshes.append({"name": "square", "primitives": [{"attributes": {"POSITION": q_acc}, "indices": qi_acc}]})
    nodes.append({"name": "square-node", "mesh": 1, "translation": [5.0, 0.0, 0.0]})
doc = {
    "asset": {"version": "2.0", "generator": "test_cli_gltf.sh", "extras": {"note": "kept"}},
    "scene": 0,
    "scenes": [{"nodes": list(range(len(nodes)))}],
    "nodes": nodes,
    "meshes": meshes,
    "materials": [{"name": "paint", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.2, 0.1, 1.0]}}],
    "accessors": accessors,
    "bufferViews": views,
    "buffers": [{"byteLength": len(blob),
                 "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()}],
}
with open(out, "w") as f:
    json.dump(doc, f, indent=1)
EOF

check() { python3 "$ROOT/tests/cli/gltfcheck.py" "$@"; }
# expect_failure NAME FILE CODES [REGEX]: the last run exited with one of
# CODES (a regex), wrote no FILE, was not killed, said something (matching
# REGEX when given).
expect_failure() {
    local name="$1" file="$2" codes="$3" also="${4:-}"
    local -a why=()
    [[ $rc -lt 128 ]] || why+=("killed by signal $((rc - 128))")
    [[ "$rc" =~ ^($codes)$ ]] || why+=("exit $rc, expected $codes")
    [[ -n "$err_text" ]] || why+=("no message on stderr")
    [[ ! -e "$file" ]] || why+=("an output file was written")
    sanitizer_clean || why+=("sanitizer report on stderr")
    if [[ -n "$also" ]] && ! grep -Eiq -- "$also" <<<"$err_text"; then why+=("stderr does not match /$also/"); fi
    if [[ ${#why[@]} -eq 0 ]]; then ok "$name: exit $rc: $(head -n 1 <<<"$err_text" | head -c 160)"
    else bad "$name" "${why[@]}" "$(what)"; fi
}

# ============================== part 1: generated files =========================
G="$TMP/grid.gltf"
python3 "$TMP/gengltf.py" "$G" || bad "could not write the test glTF"

for ext in glb gltf; do
    run "$G" "$TMP/grid-out.$ext" --stats "$TMP/grid-stats.$ext.json" --embed
    if [[ $rc -eq 0 ]] && sanitizer_clean; then
        problems="$(check "$TMP/grid-out.$ext" "$G" --seam-equal)"
        if [[ -z "$problems" ]]; then ok ".gltf -> .$ext: TEXCOORD_0 added (POSITION count, finite, not constant), seam welded, the rest kept"
        else bad ".gltf -> .$ext" "$problems"; fi
    else
        bad ".gltf -> .$ext: expected exit 0" "$(what)"
    fi
done
if [[ "$(head -c 4 "$TMP/grid-out.glb" 2>/dev/null)" == glTF ]]; then ok ".glb output is GLB (magic)"
else bad ".glb output does not start with the GLB magic"; fi
if python3 -c 'import json,sys; json.load(open(sys.argv[1]))' "$TMP/grid-out.gltf" 2>/dev/null; then
    ok ".gltf output is JSON"
else
    bad ".gltf output is not a JSON document"
fi
# The statistics count the input's triangles and the welded seam duplicates.
problems="$(python3 - "$TMP/grid-stats.glb.json" "$G" <<'EOF'
import base64, json, struct, sys
st = json.load(open(sys.argv[1]))["input"]
doc = json.load(open(sys.argv[2]))
prim = doc["meshes"][0]["primitives"][0]
blob = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
acc = doc["accessors"][prim["attributes"]["POSITION"]]
view = doc["bufferViews"][acc["bufferView"]]
pos = [blob[view["byteOffset"] + 12 * k:view["byteOffset"] + 12 * k + 12] for k in range(acc["count"])]
tris = doc["accessors"][prim["indices"]]["count"] // 3
dups = len(pos) - len(set(pos))
if st.get("triangles") != tris:
    print(f"stats input.triangles {st.get('triangles')}, the file has {tris}")
if st.get("welded_vertices") != dups:
    print(f"stats input.welded_vertices {st.get('welded_vertices')}, the file has {dups} duplicate positions")
EOF
)"
if [[ -z "$problems" ]]; then ok "--stats with glTF input: the input's triangle count, every seam duplicate welded"
else bad "--stats with glTF input" "$problems"; fi

run "$G" "$TMP/grid-out2.glb"
if [[ $rc -eq 0 ]] && cmp -s "$TMP/grid-out.glb" "$TMP/grid-out2.glb"; then ok "a second run writes the same GLB bytes"
else bad "second run: expected exit 0 and identical bytes" "$(what)" "$(cmp "$TMP/grid-out.glb" "$TMP/grid-out2.glb" 2>&1)"; fi

run "$G" "$TMP/grid-seams.glb" --no-weld
expect_failure "--no-weld keeps the seam: two pieces" "$TMP/grid-seams.glb" 3 'component'
run "$G" "$TMP/grid-welded.glb" --weld
if [[ $rc -eq 0 ]] && cmp -s "$TMP/grid-out.glb" "$TMP/grid-welded.glb"; then ok "--weld is glTF's default (same bytes)"
else bad "--weld: expected exit 0 and the default's bytes" "$(what)"; fi

run "$G" "$TMP/grid-out.obj" -q
if [[ $rc -eq 0 ]]; then
    nvt="$(grep -c '^vt ' "$TMP/grid-out.obj")"
    npos="$(python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(d["accessors"][d["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]["count"])' "$G")"
    if [[ "$nvt" == "$npos" ]] && grep -Eq '^f [0-9]+/[0-9]+ ' "$TMP/grid-out.obj"; then ok ".gltf -> .obj: $nvt vt (one per POSITION), faces v/vt"
    else bad ".gltf -> .obj: $nvt vt lines for $npos positions, or faces not v/vt"; fi
else
    bad ".gltf -> .obj: expected exit 0" "$(what)"
fi

# Formats by content: no extension on either side.
cp "$G" "$TMP/grid-noext"
run "$TMP/grid-noext" "$TMP/grid-noext-out" --embed
if [[ $rc -eq 0 ]] && python3 -c 'import json,sys; json.load(open(sys.argv[1]))' "$TMP/grid-noext-out" 2>/dev/null &&
    [[ -z "$(check "$TMP/grid-noext-out" "$G")" ]]; then
    ok "glTF JSON without an extension is sniffed and written as .gltf JSON"
else
    bad "glTF JSON without an extension: expected exit 0 and a glTF JSON output" "$(what)"
fi
cp "$TMP/grid-out.glb" "$TMP/grid-glb-noext"
run "$TMP/grid-glb-noext" "$TMP/grid-glb-noext-out"
if [[ $rc -eq 0 && "$(head -c 4 "$TMP/grid-glb-noext-out")" == glTF ]]; then
    ok "GLB without an extension is sniffed by its magic and written as GLB"
else
    bad "GLB without an extension: expected exit 0 and a GLB output" "$(what)"
fi
run "$G" - --format glb -q
if [[ $rc -eq 0 ]] && cmp -s "$TMP/stdout" "$TMP/grid-out.glb"; then ok "--format glb with OUT '-': the GLB on stdout"
else bad "--format glb to stdout: expected exit 0 and the .glb bytes on stdout" "$(what)"; fi
run "$G" "$TMP/x.glb" --format nonsense
expect_failure "--format nonsense" "$TMP/x.glb" 1

# Several triangle primitives.
G2="$TMP/two.gltf"
python3 "$TMP/gengltf.py" "$G2" --two-meshes
run "$G2" "$TMP/two-out.glb"
expect_failure "two meshes, no --mesh" "$TMP/two-out.glb" '3|4' 'mesh 0 primitive 0'
if grep -Eiq 'mesh 1 primitive 0' <<<"$err_text"; then ok "the message lists mesh 1 primitive 0 too"
else bad "the message does not list mesh 1 primitive 0" "$(what)"; fi
run "$G2" "$TMP/two-m1.glb" --mesh 1
if [[ $rc -eq 0 ]]; then
    problems="$(check "$TMP/two-m1.glb" "$G2" --mesh 1 --primitive 0)"
    if [[ -z "$problems" ]]; then ok "--mesh 1: TEXCOORD_0 on mesh 1 primitive 0 only"
    else bad "--mesh 1" "$problems"; fi
else
    bad "--mesh 1: expected exit 0" "$(what)"
fi
run "$G2" "$TMP/two-m0.gltf" --mesh 0 --primitive 0 --embed
if [[ $rc -eq 0 && -z "$(check "$TMP/two-m0.gltf" "$G2" --mesh 0 --primitive 0 --seam-equal)" ]]; then
    ok "--mesh 0 --primitive 0: TEXCOORD_0 on the grid only"
else
    bad "--mesh 0 --primitive 0: expected exit 0 and UVs on mesh 0 only" "$(what)" \
        "$(check "$TMP/two-m0.gltf" "$G2" --mesh 0 --primitive 0 --seam-equal 2>&1)"
fi
run "$G2" "$TMP/two-p5.glb" --mesh 0 --primitive 5
expect_failure "--primitive 5 does not exist" "$TMP/two-p5.glb" 4 'primitive 5'
run "$G2" "$TMP/two-bad.glb" --mesh -1
expect_failure "--mesh -1" "$TMP/two-bad.glb" 1

# Bad files.
head -c 300 "$TMP/grid-out.glb" >"$TMP/trunc.glb"
run "$TMP/trunc.glb" "$TMP/trunc-out.glb"
expect_failure "truncated GLB (300 bytes)" "$TMP/trunc-out.glb" 3
head -c 200 "$G" >"$TMP/broken.gltf"
run "$TMP/broken.gltf" "$TMP/broken-out.glb"
expect_failure "broken JSON (.gltf cut at 200 bytes)" "$TMP/broken-out.glb" 3
python3 "$TMP/gengltf.py" "$TMP/badindex.gltf" --bad-index
run "$TMP/badindex.gltf" "$TMP/badindex-out.glb"
expect_failure "an index past the POSITION accessor" "$TMP/badindex-out.glb" 3 'range|index'
run "$TMP/no-such.glb" "$TMP/none.glb"
expect_failure "missing input" "$TMP/none.glb" 2 'no-such\.glb'

# OBJ input keeps to OBJ.
printf 'v 0 0 0\nv 1 0 0\nv 1 1 0.2\nv 0 1 0\nf 1 2 3\nf 1 3 4\n' >"$TMP/square.obj"
run "$TMP/square.obj" "$TMP/square.glb"
expect_failure "OBJ input, .glb output" "$TMP/square.glb" 1 'OBJ'
run "$TMP/square.obj" "$TMP/square.obj.out" --primitive 0
expect_failure "OBJ input with --primitive" "$TMP/square.obj.out" 1 'glTF'
run "$TMP/square.obj" "$TMP/square-out.obj" --no-weld
if [[ $rc -eq 0 ]] && grep -q '^vt ' "$TMP/square-out.obj"; then ok "OBJ input still maps to OBJ (--no-weld accepted)"
else bad "OBJ -> OBJ: expected exit 0" "$(what)"; fi

# ============================== part 2: shared meshes ==========================
M="${CM_SHARED_MESHES:-}"
if [[ -z "$M" || ! -f "$M/camelhead-assimp.glb" ]]; then
    echo "test_cli_gltf: $pass passed, $fail failed"
    [[ $fail -eq 0 ]] || exit 1
    echo "test_cli_gltf: skipped the shared-mesh part: '${M:-<CM_SHARED_MESHES unset>}/camelhead-assimp.glb' is absent"
    exit 77
fi

C="$M/camelhead-assimp.glb"
run "$C" "$TMP/camel.glb"
if [[ $rc -eq 0 ]] && sanitizer_clean; then
    problems="$(check "$TMP/camel.glb" "$C")"
    if [[ -z "$problems" ]]; then ok "camelhead-assimp.glb -> .glb: TEXCOORD_0 (POSITION count, finite, not constant), the rest kept"
    else bad "camelhead-assimp.glb -> .glb" "$problems"; fi
else
    bad "camelhead-assimp.glb: expected exit 0" "$(what)"
fi
run "$C" "$TMP/camel2.glb"
if [[ $rc -eq 0 ]] && cmp -s "$TMP/camel.glb" "$TMP/camel2.glb"; then ok "camelhead: a second run writes the same bytes"
else bad "camelhead second run: expected exit 0 and identical bytes" "$(what)"; fi
run "$C" "$TMP/camel.gltf" -q --embed
if [[ $rc -eq 0 && -z "$(check "$TMP/camel.gltf" "$C")" ]]; then ok "camelhead-assimp.glb -> .gltf"
else bad "camelhead -> .gltf" "$(what)" "$(check "$TMP/camel.gltf" "$C" 2>&1)"; fi

# A copy with a second primitive (the same geometry again): ambiguous.
python3 - "$C" "$TMP/camel-two.glb" <<'EOF'
import json, struct, sys
data = open(sys.argv[1], "rb").read()
jlen = struct.unpack("<I", data[12:16])[0]
doc = json.loads(data[20:20 + jlen])
rest = data[20 + jlen:]  # the BIN chunk, unchanged
prims = doc["meshes"][0]["primitives"]
prims.append(dict(prims[0]))
js = json.dumps(doc).encode()
js += b" " * (-len(js) % 4)
out = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + len(rest)) + struct.pack("<II", len(js), 0x4E4F534A) + js + rest
open(sys.argv[2], "wb").write(out)
EOF
run "$TMP/camel-two.glb" "$TMP/camel-two-out.glb"
expect_failure "camelhead with two primitives, no --primitive" "$TMP/camel-two-out.glb" '3|4' \
    'mesh 0 primitive 0.*mesh 0 primitive 1'
run "$TMP/camel-two.glb" "$TMP/camel-two-p1.glb" --mesh 0 --primitive 1 -q
if [[ $rc -eq 0 && -z "$(check "$TMP/camel-two-p1.glb" "$TMP/camel-two.glb" --mesh 0 --primitive 1)" ]]; then
    ok "camelhead with two primitives, --mesh 0 --primitive 1: UVs on primitive 1 only"
else
    bad "--mesh 0 --primitive 1 on the two-primitive camelhead" "$(what)" \
        "$(check "$TMP/camel-two-p1.glb" "$TMP/camel-two.glb" --mesh 0 --primitive 1 2>&1)"
fi

for cut in 12 1000 300000; do
    head -c "$cut" "$C" >"$TMP/camel-cut.glb"
    run "$TMP/camel-cut.glb" "$TMP/camel-cut-out.glb"
    expect_failure "camelhead-assimp.glb truncated to $cut bytes" "$TMP/camel-cut-out.glb" 3
done

if [[ -f "$M/Box-Draco.gltf" ]]; then
    run "$M/Box-Draco.gltf" "$TMP/draco.glb"
    expect_failure "Box-Draco.gltf (required Draco extension)" "$TMP/draco.glb" 3 'KHR_draco_mesh_compression'
fi
for f in Mesh_PrimitiveMode_04-embedded.gltf Mesh_PrimitiveMode_05-embedded.gltf SimpleSparseAccessor.gltf; do
    [[ -f "$M/$f" ]] || continue
    run "$M/$f" "$TMP/small.gltf" -q --embed
    if [[ $rc -eq 0 && -z "$(check "$TMP/small.gltf" "$M/$f")" ]]; then ok "$f maps"
    else bad "$f" "$(what)" "$(check "$TMP/small.gltf" "$M/$f" 2>&1)"; fi
done

echo "test_cli_gltf: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
