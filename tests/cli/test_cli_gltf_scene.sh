#!/usr/bin/env bash
# test_cli_gltf_scene.sh - a whole glTF scene through the CLI as one atlas.
#
# The document of tests/clients/make_test_gltf.py (made from the generated
# sample disk, so no ../shared is needed) has three triangle primitives in
# two meshes (mesh 0 instanced by two nodes, one primitive with an old
# TEXCOORD_0 that a textured material reads) and a LINES primitive. Without
# --mesh/--primitive the CLI maps all three into one atlas, as GLB and as
# .gltf: exit 0; every triangle primitive has a TEXCOORD_0 with one UV per
# vertex and the old set moved to TEXCOORD_1 with its material's textures
# remapped to it; the LINES primitive is byte for byte what it was; across
# the whole scene (all primitives' UV triangles together, read back by an
# independent Python reader) no UV triangle is clockwise or degenerate, no
# two overlap, no chart is mirrored, every chart is at least the 2 texels of
# padding from every other (outline to outline, at 1024) and from the
# border, everything inside [0,1]^2; the statistics list the three
# primitives, one untouched primitive and one instanced mesh; the Khronos
# validator (tests/clients, when installed) reports no error and no warning;
# a second run gives the same bytes; --group mesh packs a square per mesh
# (each checked alone the same way, and the two overlap each other) and
# --group material one per material; --texcoord 1 on the textured primitive
# writes TEXCOORD_1 and leaves TEXCOORD_0 and the material as they were, and
# on the whole scene is refused (exit 4) naming the primitive without a
# TEXCOORD_0; with --charts single the file is refused with exit 4 listing
# the primitives, as before.
#
# Run by ctest (which sets CM_CLI); by hand:
#   CM_CLI=build/circlemap bash tests/cli/test_cli_gltf_scene.sh
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_test_init test_cli_gltf_scene

"${CM_MAKE_SAMPLE:-$ROOT/build/make_sample}" "$TMP/sample.obj" >/dev/null 2>&1 || true
check "the sample disk was generated" '[[ -s "$TMP/sample.obj" ]]'
python3 "$ROOT/tests/clients/make_test_gltf.py" "$TMP/sample.obj" "$TMP/scene.glb" >/dev/null
python3 "$ROOT/tests/clients/make_test_gltf.py" "$TMP/sample.obj" "$TMP/scene.gltf" >/dev/null
check "the scene was generated" '[[ -s "$TMP/scene.glb" && -s "$TMP/scene.gltf" ]]'

for ext in glb gltf; do
    out="$TMP/out-$ext.$ext" rc=0
    "$CLI" "$TMP/scene.$ext" "$out" -q --embed --stats "$TMP/$ext.json" 2>"$TMP/$ext.err" || rc=$?
    check "$ext: exit 0 (got $rc: $(head -c 300 "$TMP/$ext.err"))" '[[ $rc -eq 0 ]]'
    [[ $rc -eq 0 ]] || continue
    problems=$(cd "$ROOT/tests/cli" && python3 - "$out" "$TMP/scene.$ext" "$TMP/$ext.json" <<'PY'
import json, sys
import gltfcheck
out, inp, stats = sys.argv[1:4]
doc, bufs, probs = gltfcheck.load(out)
idoc, ibufs, iprobs = gltfcheck.load(inp)
st = json.load(open(stats))
tri = [(mi, pi) for mi, m in enumerate(idoc["meshes"]) for pi, p in enumerate(m["primitives"])
       if p.get("mode", 4) in (4, 5, 6)]
for mi, pi in tri:
    p = doc["meshes"][mi]["primitives"][pi]
    a = p["attributes"]
    if "TEXCOORD_0" not in a:
        probs.append("mesh %d primitive %d has no TEXCOORD_0" % (mi, pi)); continue
    n = len(gltfcheck.read_accessor(doc, bufs, a["POSITION"]))
    if len(gltfcheck.read_accessor(doc, bufs, a["TEXCOORD_0"])) != n:
        probs.append("mesh %d primitive %d: TEXCOORD_0 count differs from POSITION's %d" % (mi, pi, n))
    ip = idoc["meshes"][mi]["primitives"][pi]
    if "TEXCOORD_0" in ip["attributes"]:
        if "TEXCOORD_1" not in a:
            probs.append("mesh %d primitive %d: the old TEXCOORD_0 was not kept as TEXCOORD_1" % (mi, pi))
        mat = doc["materials"][p["material"]]
        for key in ("baseColorTexture",):
            t = mat.get("pbrMetallicRoughness", {}).get(key)
            if t is not None and t.get("texCoord", 0) != 1:
                probs.append("material %d: %s does not read TEXCOORD_1" % (p["material"], key))
        t = mat.get("normalTexture")
        if t is not None and t.get("texCoord", 0) != 1:
            probs.append("material %d: normalTexture does not read TEXCOORD_1" % p["material"])
for mi, m in enumerate(idoc["meshes"]):
    for pi, ip in enumerate(m["primitives"]):
        if ip.get("mode", 4) in (4, 5, 6):
            continue
        p = doc["meshes"][mi]["primitives"][pi]
        if p.get("mode") != ip.get("mode"):
            probs.append("untouched mesh %d primitive %d changed mode" % (mi, pi))
        for k, acc in ip["attributes"].items():
            if k not in p["attributes"] or gltfcheck.read_accessor(doc, bufs, p["attributes"][k]) != \
                    gltfcheck.read_accessor(idoc, ibufs, acc):
                probs.append("untouched mesh %d primitive %d: %s changed" % (mi, pi, k))
g = st.get("gltf", {})
if len(g.get("primitives", [])) != len(tri):
    probs.append("statistics list %d primitives, not %d" % (len(g.get("primitives", [])), len(tri)))
if g.get("untouched_primitives") != 1:
    probs.append("statistics: untouched_primitives %s, not 1" % g.get("untouched_primitives"))
if g.get("instanced_meshes") != 1:
    probs.append("statistics: instanced_meshes %s, not 1" % g.get("instanced_meshes"))
print("; ".join(probs))
PY
)
    check "$ext: every triangle primitive has UVs, old set and material kept, lines untouched, stats (${problems:-ok})" \
        '[[ -z "$problems" ]]'
    python3 "$ROOT/bench/glb_uv_to_obj.py" "$out" "$TMP/$ext-uv.obj" --all-primitives
    report=$(python3 "$ROOT/tests/cli/uvcheck.py" "$TMP/$ext-uv.obj" --json --resolution 1024)
    echo "     $ext: $report"
    check "$ext: the whole scene: no flip, no overlap, no mirror, inside, gaps and border >= 2 texels" \
        "python3 -c \"import json,sys; r=json.loads(sys.argv[1]); sys.exit(not (r['flipped'] == 0 and r['overlaps'] == 0 and r['mirrored'] == 0 and r['inside'] and r['pages'] == 1 and r['gap_texels'] >= 2 and r['border_texels'] >= 2))\" '$report'"
    "$CLI" "$TMP/scene.$ext" "$TMP/again.$ext" -q --embed 2>/dev/null
    check "$ext: same bytes twice" "cmp -s '$out' '$TMP/again.$ext'"
    if clients_ready && [[ -d "$ROOT/tests/clients/node_modules/gltf-validator" ]]; then
        v=$(cd "$ROOT/tests/clients" && node validate_gltf.mjs "$out" 2>&1); vrc=$?
        echo "     $ext: $(tail -1 <<<"$v")"
        check "$ext: the Khronos validator reports no error and no warning" \
            '[[ $vrc -eq 0 ]] && grep -q "0 errors, 0 warnings" <<<"$v"'
    elif [[ "${CI:-}" == "true" ]]; then
        check "$ext: node and tests/clients (npm ci) are installed under CI" false
    else
        echo "note: tests/clients not installed (tests/clients/setup.sh): the validator was not run (skipped)"
    fi
done

# --group mesh: a square per mesh, each checked alone; --group material: as
# many squares as the triangle primitives have materials.
rc=0
"$CLI" "$TMP/scene.glb" "$TMP/gm.glb" -q --group mesh --stats "$TMP/gm.json" 2>"$TMP/gm.err" || rc=$?
check "--group mesh: exit 0 (got $rc: $(head -c 300 "$TMP/gm.err"))" '[[ $rc -eq 0 ]]'
if [[ $rc -eq 0 ]]; then
    check "--group mesh: 2 groups, no overlap within them" \
        "python3 -c \"import json,sys; d=json.load(open('$TMP/gm.json')); sys.exit(not (d['packing']['groups'] == 2 and d['quality']['overlapping_pairs'] == 0 and sorted({c['group'] for c in d['charts']}) == [0, 1]))\""
    for mesh in 0 1; do
        python3 "$ROOT/bench/glb_uv_to_obj.py" "$TMP/gm.glb" "$TMP/gm$mesh.obj" --all-primitives --mesh $mesh
        report=$(python3 "$ROOT/tests/cli/uvcheck.py" "$TMP/gm$mesh.obj" --json --resolution 1024)
        echo "     group mesh $mesh: $report"
        check "--group mesh: mesh $mesh alone: no flip, overlap or mirror, inside, gaps and border >= 2 texels" \
            "python3 -c \"import json,sys; r=json.loads(sys.argv[1]); sys.exit(not (r['flipped'] == 0 and r['overlaps'] == 0 and r['mirrored'] == 0 and r['inside'] and r['gap_texels'] >= 2 and r['border_texels'] >= 2))\" '$report'"
    done
    python3 "$ROOT/bench/glb_uv_to_obj.py" "$TMP/gm.glb" "$TMP/gm-all.obj" --all-primitives
    report=$(python3 "$ROOT/tests/cli/uvcheck.py" "$TMP/gm-all.obj" --json --resolution 1024)
    check "--group mesh: the two squares lie on top of each other (overlaps across meshes)" \
        "python3 -c \"import json,sys; sys.exit(not json.loads(sys.argv[1])['overlaps'] > 0)\" '$report'"
fi
rc=0
"$CLI" "$TMP/scene.glb" "$TMP/gmat.glb" -q --group material --stats "$TMP/gmat.json" 2>"$TMP/gmat.err" || rc=$?
want=$(python3 - "$TMP/scene.glb" <<'PY'
import json, struct, sys
b = open(sys.argv[1], "rb").read()
d = json.loads(b[20:20 + struct.unpack("<I", b[12:16])[0]])
print(len({p.get("material", -1) for m in d["meshes"] for p in m["primitives"] if p.get("mode", 4) in (4, 5, 6)}))
PY
)
check "--group material: exit 0 and $want groups, no overlap within them (got $rc)" \
    "[[ $rc -eq 0 ]] && python3 -c \"import json,sys; d=json.load(open('$TMP/gmat.json')); sys.exit(not (d['packing']['groups'] == $want and d['quality']['overlapping_pairs'] == 0))\""
rc=0
"$CLI" "$TMP/sample.obj" "$TMP/obj-group.obj" -q --group mesh 2>/dev/null || rc=$?
check "--group mesh on an OBJ: a usage error (exit 1, got $rc)" '[[ $rc -eq 1 ]]'

# --texcoord 1: a lightmap set beside the old one, material untouched; a
# primitive without TEXCOORD_0 cannot take it (a gap) and is named.
rc=0
"$CLI" "$TMP/scene.glb" "$TMP/tc1.glb" -q --texcoord 1 --mesh 1 --primitive 1 2>"$TMP/tc1.err" || rc=$?
check "--texcoord 1 on the textured primitive: exit 0 (got $rc: $(head -c 300 "$TMP/tc1.err"))" '[[ $rc -eq 0 ]]'
if [[ $rc -eq 0 ]]; then
    problems=$(cd "$ROOT/tests/cli" && python3 - "$TMP/tc1.glb" "$TMP/scene.glb" <<'PY'
import sys
import gltfcheck
doc, bufs, probs = gltfcheck.load(sys.argv[1])
idoc, ibufs, iprobs = gltfcheck.load(sys.argv[2])
p, ip = doc["meshes"][1]["primitives"][1], idoc["meshes"][1]["primitives"][1]
a = p["attributes"]
n = len(gltfcheck.read_accessor(doc, bufs, a["POSITION"]))
if "TEXCOORD_1" not in a or len(gltfcheck.read_accessor(doc, bufs, a["TEXCOORD_1"])) != n:
    probs.append("no TEXCOORD_1 with one UV per vertex")
old = gltfcheck.read_accessor(idoc, ibufs, ip["attributes"]["TEXCOORD_0"])
new0 = gltfcheck.read_accessor(doc, bufs, a["TEXCOORD_0"])
if n == len(old) and new0 != old:
    probs.append("TEXCOORD_0 changed")
def norm(v):  # "texCoord": 0 is the default a writer may leave out
    if isinstance(v, dict):
        return {k: norm(x) for k, x in v.items() if not (k == "texCoord" and x == 0)}
    return [norm(x) for x in v] if isinstance(v, list) else v
if norm(doc["materials"][p["material"]]) != norm(idoc["materials"][ip["material"]]):
    probs.append("the material changed")
if "TEXCOORD_2" in a:
    probs.append("a TEXCOORD_2 appeared")
print("; ".join(probs))
PY
)
    check "--texcoord 1: TEXCOORD_1 written, TEXCOORD_0 and the material as they were (${problems:-ok})" \
        '[[ -z "$problems" ]]'
fi
rc=0
"$CLI" "$TMP/scene.glb" "$TMP/tc-bad.glb" -q --texcoord 1 2>"$TMP/tc-bad.err" || rc=$?
check "--texcoord 1 on the whole scene: exit 4 naming mesh 0 primitive 0, which has no set (got $rc)" \
    '[[ $rc -eq 4 ]] && grep -q "mesh 0 primitive 0 has 0 TEXCOORD sets" "$TMP/tc-bad.err" && [[ ! -e "$TMP/tc-bad.glb" ]]'

rc=0
"$CLI" "$TMP/scene.glb" "$TMP/single.glb" -q --charts single 2>"$TMP/single.err" || rc=$?
check "--charts single: refused with exit 4 listing the primitives (got $rc)" \
    '[[ $rc -eq 4 ]] && grep -q "mesh 1 primitive 1" "$TMP/single.err"'
cli_test_finish
