#!/usr/bin/env bash
# test_cli_float32.sh - glTF stores TEXCOORD_0 as 32-bit floats; when that
# degrades a crowded map the CLI says so and the statistics count it.
#
# The alligator (a planar shared mesh) in a rectangle with automatic
# corners is a valid but crowded map (README, known limitations): faces down
# to 1e-23 of their area share, all correctly oriented in double. The test
# writes the mesh as a glTF (positions and indices in a data: URI buffer)
# and checks, with the real binary $CM_CLI:
#   - --boundary rectangle to .glb: exit 0, a warning on stderr naming the
#     float faces (also with -q), quality.float32_invalid_faces > 0, and that
#     count equals the faces whose area, recomputed here from the GLB's own
#     float TEXCOORD_0, is <= 0;
#   - the same map to OBJ: no warning (the doubles are kept);
#   - the natural boundary to .glb: float32_invalid_faces 0, no warning.
# Needs ../shared/data/meshes (exit 77, skipped, without it) and python3.
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_test_init test_cli_float32 alligator.obj
if ! command -v python3 >/dev/null; then echo "test_cli_float32: python3 is needed" >&2; exit 1; fi

# OBJ -> glTF 2.0 with one triangle primitive (float positions, uint32 indices)
python3 - "$MESH" "$TMP/alligator.gltf" <<'EOF' || { echo "test_cli_float32: cannot write the glTF"; exit 1; }
import base64, json, struct, sys
v, f = [], []
for line in open(sys.argv[1]):
    p = line.split()
    if p and p[0] == "v": v.append([float(x) for x in p[1:4]])
    elif p and p[0] == "f":
        idx = [int(x.split("/")[0]) for x in p[1:]]
        idx = [i - 1 if i > 0 else len(v) + i for i in idx]
        for k in range(1, len(idx) - 1): f += [idx[0], idx[k], idx[k + 1]]
pos = b"".join(struct.pack("<3f", *p) for p in v)
ind = struct.pack("<%dI" % len(f), *f)
buf = pos + ind
lo = [min(p[i] for p in v) for i in range(3)]
hi = [max(p[i] for p in v) for i in range(3)]
doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
       "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
       "buffers": [{"byteLength": len(buf),
                    "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
       "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
                       {"buffer": 0, "byteOffset": len(pos), "byteLength": len(ind)}],
       "accessors": [{"bufferView": 0, "componentType": 5126, "count": len(v), "type": "VEC3",
                      "min": lo, "max": hi},
                     {"bufferView": 1, "componentType": 5125, "count": len(f), "type": "SCALAR"}]}
json.dump(doc, open(sys.argv[2], "w"))
EOF

# float_faces GLB LIBDIR: faces of the GLB's primitive 0 whose TEXCOORD_0
# area is <= 0, read with tests/cli/gltfcheck.py's reader
cat >"$TMP/float_faces.py" <<'EOF'
import sys
sys.path.insert(0, sys.argv[2])
from gltfcheck import load, read_accessor
doc, buffers, problems = load(sys.argv[1])
prim = doc["meshes"][0]["primitives"][0]
uv = read_accessor(doc, buffers, prim["attributes"]["TEXCOORD_0"])
ind = [i[0] for i in read_accessor(doc, buffers, prim["indices"])]
bad = 0
for t in range(0, len(ind), 3):
    (ax, ay), (bx, by), (cx, cy) = uv[ind[t]], uv[ind[t + 1]], uv[ind[t + 2]]
    if (bx - ax) * (cy - ay) - (cx - ax) * (by - ay) <= 0: bad += 1
print(bad)
EOF
stat() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['quality']['float32_invalid_faces'])" "$1"; }

"$CLI" "$TMP/alligator.gltf" "$TMP/rect.glb" --boundary rectangle -q --stats "$TMP/rect.json" 2>"$TMP/err"
rc=$?
check "rectangle to glb exits 0 (got $rc)" '[[ $rc -eq 0 ]]'
check "the warning names the float faces, also with -q" 'grep -Eq "warning: .*32-bit floats, in which [0-9]+ faces" "$TMP/err"'
n_stat=$(stat "$TMP/rect.json" 2>/dev/null || echo -1)
n_glb=$(python3 "$TMP/float_faces.py" "$TMP/rect.glb" "$ROOT/tests/cli" 2>/dev/null || echo -2)
check "float32_invalid_faces > 0 (got $n_stat)" '[[ $n_stat -gt 0 ]]'
check "it counts the GLB's own degenerate faces ($n_stat vs $n_glb)" '[[ $n_stat -eq $n_glb ]]'

"$CLI" "$TMP/alligator.gltf" "$TMP/rect.obj" --format obj --boundary rectangle -q 2>"$TMP/err2"
rc=$?
check "rectangle to obj exits 0 (got $rc)" '[[ $rc -eq 0 ]]'
check "no float warning for OBJ" '! grep -q "32-bit floats" "$TMP/err2"'

"$CLI" "$TMP/alligator.gltf" "$TMP/nat.glb" -q --stats "$TMP/nat.json" 2>"$TMP/err3"
rc=$?
check "natural to glb exits 0 (got $rc)" '[[ $rc -eq 0 ]]'
check "natural: float32_invalid_faces 0" '[[ "$(stat "$TMP/nat.json")" == 0 ]]'
check "natural: no float warning" '! grep -q "32-bit floats" "$TMP/err3"'

cli_test_finish
