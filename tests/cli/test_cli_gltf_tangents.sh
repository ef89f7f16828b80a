#!/usr/bin/env bash
# test_cli_gltf_tangents.sh - TANGENT after new UVs: kept or recomputed.
#
# On the generated make_test_gltf scene (no ../shared needed) the textured
# disk primitive has NORMAL, TANGENT and a normal map reading TEXCOORD_0:
#  - by default the old TEXCOORD_0 moves to TEXCOORD_1 with the normal map,
#    so the tangents still fit it: kept (the statistics' gltf says 1 kept, 0
#    recomputed), and every written vertex's TANGENT is its input vertex's;
#  - a variant whose normal map reads TEXCOORD_1, mapped with --texcoord 1
#    (the set the normal map samples is replaced): the tangents are
#    recomputed, and agree corner by corner with the MikkTSpace reference
#    (npm mikktspace, run on the output's POSITION, NORMAL and TEXCOORD_1,
#    its w negated for glTF as glTF-Transform does) within 1e-3 rad and the
#    same sign; unit length, orthogonal to the normal; the Khronos validator
#    reports no error and no warning. The reference part needs node and
#    tests/clients installed (npm ci): exit 77 without them, a failure under
#    CI=true.
#
# Run by ctest (which sets CM_CLI); by hand:
#   CM_CLI=build/circlemap bash tests/cli/test_cli_gltf_tangents.sh
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_test_init test_cli_gltf_tangents

"${CM_MAKE_SAMPLE:-$ROOT/build/make_sample}" "$TMP/sample.obj" >/dev/null 2>&1 || true
python3 "$ROOT/tests/clients/make_test_gltf.py" "$TMP/sample.obj" "$TMP/scene.glb" >/dev/null
check "the scene was generated" '[[ -s "$TMP/scene.glb" ]]'

rc=0
"$CLI" "$TMP/scene.glb" "$TMP/out.glb" -q --stats "$TMP/out.json" 2>"$TMP/out.err" || rc=$?
check "default: exit 0 (got $rc: $(head -c 300 "$TMP/out.err"))" '[[ $rc -eq 0 ]]'
if [[ $rc -eq 0 ]]; then
    problems=$(cd "$ROOT/tests/cli" && python3 - "$TMP/out.glb" "$TMP/scene.glb" "$TMP/out.json" <<'PY'
import json, sys
import gltfcheck
doc, bufs, probs = gltfcheck.load(sys.argv[1])
idoc, ibufs, _ = gltfcheck.load(sys.argv[2])
st = json.load(open(sys.argv[3]))
g = st["gltf"]
if g.get("tangents_kept") != 1 or g.get("tangents_recomputed") != 0:
    probs.append("statistics: kept %s, recomputed %s (want 1, 0)" % (g.get("tangents_kept"), g.get("tangents_recomputed")))
part = [p for p in g["primitives"] if p["mesh"] == 1 and p["primitive"] == 1][0]
p, ip = doc["meshes"][1]["primitives"][1], idoc["meshes"][1]["primitives"][1]
t = gltfcheck.read_accessor(doc, bufs, p["attributes"]["TANGENT"])
it = gltfcheck.read_accessor(idoc, ibufs, ip["attributes"]["TANGENT"])
origin = st["gltf_vertex_origin"]
# the written vertices of this primitive follow those of the primitives before it
before = sum(len(gltfcheck.read_accessor(doc, bufs, doc["meshes"][q["mesh"]]["primitives"][q["primitive"]]["attributes"]["POSITION"]))
             for q in g["primitives"] if (q["mesh"], q["primitive"]) < (1, 1))
bad = sum(1 for k in range(len(t)) if tuple(t[k]) != tuple(it[origin[before + k] - part["first_vertex"]]))
if bad:
    probs.append("%d written vertices do not carry their input vertex's TANGENT" % bad)
print("; ".join(probs))
PY
)
    check "default: tangents kept, each vertex's the input's (${problems:-ok})" '[[ -z "$problems" ]]'
fi

# the variant: the normal map reads TEXCOORD_1 (a second name for the old set)
python3 - "$TMP/scene.glb" "$TMP/scene1.glb" <<'PY'
import json, struct, sys
b = open(sys.argv[1], "rb").read()
jl = struct.unpack("<I", b[12:16])[0]
doc = json.loads(b[20:20 + jl])
rest = b[20 + jl:]
p = doc["meshes"][1]["primitives"][1]
p["attributes"]["TEXCOORD_1"] = p["attributes"]["TEXCOORD_0"]
doc["materials"][p["material"]]["normalTexture"]["texCoord"] = 1
j = json.dumps(doc, separators=(",", ":")).encode()
j += b" " * (-len(j) % 4)
out = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(j) + len(rest)) + struct.pack("<II", len(j), 0x4E4F534A) + j + rest
open(sys.argv[2], "wb").write(out)
PY
rc=0
"$CLI" "$TMP/scene1.glb" "$TMP/out1.glb" -q --texcoord 1 --mesh 1 --primitive 1 2>"$TMP/out1.err" || rc=$?
check "--texcoord 1 over the normal map's set: exit 0 (got $rc: $(head -c 300 "$TMP/out1.err"))" '[[ $rc -eq 0 ]]'
[[ $rc -eq 0 ]] || cli_test_finish
# corners of the output primitive as the reference's input file
(cd "$ROOT/tests/cli" && python3 - "$TMP/out1.glb" "$TMP/corners.bin" "$TMP/ours.txt") <<'PY'
import math, struct, sys
import gltfcheck
doc, bufs, probs = gltfcheck.load(sys.argv[1])
p = doc["meshes"][1]["primitives"][1]
a = p["attributes"]
pos = gltfcheck.read_accessor(doc, bufs, a["POSITION"])
nrm = gltfcheck.read_accessor(doc, bufs, a["NORMAL"])
uv = gltfcheck.read_accessor(doc, bufs, a["TEXCOORD_1"])
tan = gltfcheck.read_accessor(doc, bufs, a["TANGENT"])
idx = [i[0] if isinstance(i, (list, tuple)) else i for i in gltfcheck.read_accessor(doc, bufs, p["indices"])]
n = len(idx)
with open(sys.argv[2], "wb") as f:
    f.write(b"CMTG" + struct.pack("<i", n))
    for arr, k in ((pos, 3), (nrm, 3), (uv, 2)):
        for c in idx:
            f.write(struct.pack("<%df" % k, *arr[c][:k]))
bad_len = sum(1 for t in tan if abs(math.sqrt(t[0] ** 2 + t[1] ** 2 + t[2] ** 2) - 1) > 1e-3)
bad_orth = sum(1 for t, m in zip(tan, nrm) if abs(t[0] * m[0] + t[1] * m[1] + t[2] * m[2]) > 1e-3)
with open(sys.argv[3], "w") as f:
    f.write("%d %d\n" % (bad_len, bad_orth))
    for c in idx:
        f.write(" ".join(repr(x) for x in tan[c]) + "\n")
PY
read -r bad_len bad_orth < "$TMP/ours.txt"
check "recomputed tangents: unit length ($bad_len off) and orthogonal to the normal ($bad_orth off)" \
    '[[ $bad_len -eq 0 && $bad_orth -eq 0 ]]'
if clients_ready && [[ -d "$ROOT/tests/clients/node_modules/mikktspace" ]]; then
    (cd "$ROOT/tests/clients" && node mikktspace_ref.mjs "$TMP/corners.bin" "$TMP/ref.bin")
    agree=$(python3 - "$TMP/ref.bin" "$TMP/ours.txt" <<'PY'
import math, struct, sys
b = open(sys.argv[1], "rb").read()
n = struct.unpack("<i", b[4:8])[0]
ref = struct.unpack("<%df" % (4 * n), b[8:8 + 16 * n])
ours = [list(map(float, l.split())) for l in open(sys.argv[2]).read().splitlines()[1:]]
worst, differ = 0.0, 0
for c in range(n):
    r, o = ref[4 * c:4 * c + 4], ours[c]
    rn = math.sqrt(sum(x * x for x in r[:3])) or 1
    on = math.sqrt(sum(x * x for x in o[:3])) or 1
    cosang = max(-1.0, min(1.0, sum(r[i] * o[i] for i in range(3)) / (rn * on)))
    ang = math.acos(cosang)
    worst = max(worst, ang)
    if ang > 1e-3 or o[3] != -r[3]:
        differ += 1
print(n, differ, "%.3g" % worst)
PY
)
    read -r n differ worst <<<"$agree"
    echo "     $n corners compared with the reference: $differ differ, largest angle $worst rad"
    check "recomputed tangents agree with the MikkTSpace reference on every corner ($differ of $n differ)" \
        '[[ $n -gt 0 && $differ -eq 0 ]]'
    v=$(cd "$ROOT/tests/clients" && node validate_gltf.mjs "$TMP/out1.glb" 2>&1); vrc=$?
    check "the validator reports no error and no warning ($(tail -1 <<<"$v"))" \
        '[[ $vrc -eq 0 ]] && grep -q "0 errors, 0 warnings" <<<"$v"'
elif [[ "${CI:-}" == "true" ]]; then
    check "node and tests/clients (npm ci) are installed under CI" false
else
    echo "note: node or tests/clients/node_modules/mikktspace missing: the reference comparison was skipped"
    cli_test_finish
    exit 77
fi
cli_test_finish
