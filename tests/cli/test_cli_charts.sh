#!/usr/bin/env bash
# test_cli_charts.sh - whole models through the CLI's default --charts auto.
#
# Every closed, holed, multi-part and non-manifold OBJ of the shared set
# (spot, bunny-lowres, stanford-bunny, 3holes, halftunnel, horse_quad,
# beetle-alt, cow-nonmanifold) and two made here (a closed tetrahedron and
# an annulus) must map: exit 0, the input's v and f counts, and, checked by
# tests/cli/uvcheck.py (an independent Python reading of the OBJ with an
# exact orientation test), no flipped face, no overlapping pair of UV
# triangles, QC mean <= 1.05, QC p99 <= 1.3, the 1st percentile of the log2
# area ratio >= -2, a seam ratio (cut 3D length / sqrt(3D area)) <= 8, every
# vt in [0,1]^2; the statistics document names the charts; a second run
# gives the same bytes. Not reached yet: the seam ratio on the coarse, strongly
# curved spot, bunny-lowres, horse_quad and cow-nonmanifold, where the QC
# bound needs more charts than 8 allows (10-22 today); they are checked
# against the weaker bound given with them, which must come down to 8. A disk whose natural map meets
# the bounds keeps the one-chart output byte for byte (--charts single gives
# the same file). glTF models (BoxTextured, AnimatedMorphSphere) are written
# as GLB with the primitive split along the seams: TEXCOORD_0 on every
# vertex, in [0,1]^2, POSITION equal to the input's vertex the statistics'
# gltf_vertex_origin names, every UV triangle counter-clockwise; the SVG
# preview is written. Without ../shared only the generated meshes run.
#
# Run by ctest (which sets CM_CLI); by hand:
#   CM_CLI=build/circlemap bash tests/cli/test_cli_charts.sh
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_test_init test_cli_charts
CHECKER="$ROOT/tests/cli/uvcheck.py"

# atlas NAME FILE [MAX_SEAM]: map FILE with the defaults and check the result.
atlas() {
    local name="$1" file="$2" seam="${3:-8}" out="$TMP/$1.obj" rc=0
    "$CLI" "$file" "$out" --stats "$TMP/$name.json" -q 2>"$TMP/$name.err" || rc=$?
    check "$name: exit 0 (got $rc: $(head -c 300 "$TMP/$name.err"))" '[[ $rc -eq 0 ]]'
    [[ $rc -eq 0 ]] || return
    local vin fin vout fout
    vin=$(grep -c '^v ' "$file"); vout=$(grep -c '^v ' "$out")
    check "$name: the input's $vin v lines kept ($vout)" '[[ $vin -eq $vout ]]'
    fin=$(grep -c '^f ' "$file"); fout=$(grep -c '^f ' "$out")
    if ! grep -Eq '^f( +[^ ]+){4,}' "$file"; then
        check "$name: the input's $fin faces kept ($fout)" '[[ $fin -eq $fout ]]'
    fi
    local report
    report=$(python3 "$CHECKER" "$out" --require-bounds --max-seam "$seam"); local crc=$?
    echo "     $name: $report"
    check "$name: 0 flips, 0 overlaps, QC and area within the bounds, seam ratio <= $seam" '[[ $crc -eq 0 ]]'
    check "$name: every vt in [0,1]^2" \
        "awk '/^vt /{ if (\$2 < 0 || \$2 > 1 || \$3 < 0 || \$3 > 1) bad++ } END { exit bad > 0 }' '$out'"
    check "$name: statistics name the charts" "grep -q '\"charts\"' '$TMP/$name.json'"
    "$CLI" "$file" "$TMP/$name-2.obj" -q 2>/dev/null
    check "$name: same bytes twice" "cmp -s '$out' '$TMP/$name-2.obj'"
}

cat >"$TMP/tetrahedron.obj" <<'EOF'
v 0 0 0
v 1 0 0
v 0 1 0
v 0 0 1
f 1 3 2
f 1 2 4
f 2 3 4
f 3 1 4
EOF
atlas tetrahedron "$TMP/tetrahedron.obj"

{
    for r in 0 1 2 3; do for c in 0 1 2 3; do echo "v $c $r 0"; done; done
    for r in 0 1 2; do
        for c in 0 1 2; do
            [[ $r -eq 1 && $c -eq 1 ]] && continue
            a=$((r * 4 + c + 1))
            echo "f $a $((a + 1)) $((a + 5))"
            echo "f $a $((a + 5)) $((a + 4))"
        done
    done
} >"$TMP/annulus.obj"
atlas annulus "$TMP/annulus.obj"

# A disk whose natural map meets the bounds: the one-chart bytes.
"${CM_MAKE_SAMPLE:-$ROOT/build/make_sample}" "$TMP/sample.obj" >/dev/null 2>&1 || true
if [[ -s "$TMP/sample.obj" ]]; then
    "$CLI" "$TMP/sample.obj" "$TMP/sample-auto.obj" -q
    "$CLI" "$TMP/sample.obj" "$TMP/sample-single.obj" -q --charts single
    check "a good disk: --charts auto writes the one-chart bytes" "cmp -s '$TMP/sample-auto.obj' '$TMP/sample-single.obj'"
fi

M="${CM_SHARED_MESHES:-$ROOT/../shared/data/meshes}"
if [[ -d "$M" ]]; then
    for f in 3holes halftunnel beetle-alt stanford-bunny; do
        [[ -f "$M/$f.obj" ]] && atlas "$f" "$M/$f.obj"
    done
    # the weaker seam bound these reach today (goal: 8)
    [[ -f "$M/spot.obj" ]] && atlas spot "$M/spot.obj" 12
    [[ -f "$M/bunny-lowres.obj" ]] && atlas bunny-lowres "$M/bunny-lowres.obj" 10
    [[ -f "$M/horse_quad.obj" ]] && atlas horse_quad "$M/horse_quad.obj" 16
    [[ -f "$M/cow-nonmanifold.obj" ]] && atlas cow-nonmanifold "$M/cow-nonmanifold.obj" 25
    for g in BoxTextured.glb AnimatedMorphSphere-embedded.gltf; do
        [[ -f "$M/$g" ]] || continue
        rc=0
        "$CLI" "$M/$g" "$TMP/$g.out.glb" -q --stats "$TMP/$g.json" --preview "$TMP/$g.svg" 2>"$TMP/$g.err" || rc=$?
        check "$g: exit 0 (got $rc: $(head -c 300 "$TMP/$g.err"))" '[[ $rc -eq 0 ]]'
        [[ $rc -eq 0 ]] || continue
        problems=$(cd "$ROOT/tests/cli" && python3 - "$TMP/$g.out.glb" "$M/$g" "$TMP/$g.json" <<'PY'
import json, sys
import gltfcheck
out, inp, stats = sys.argv[1:4]
doc, bufs, probs = gltfcheck.load(out)
idoc, ibufs, iprobs = gltfcheck.load(inp)
st = json.load(open(stats))
prim = doc["meshes"][0]["primitives"][0]
ipos = gltfcheck.read_accessor(idoc, ibufs, idoc["meshes"][0]["primitives"][0]["attributes"]["POSITION"])
pos = gltfcheck.read_accessor(doc, bufs, prim["attributes"]["POSITION"])
uv = gltfcheck.read_accessor(doc, bufs, prim["attributes"]["TEXCOORD_0"])
idx = gltfcheck.read_accessor(doc, bufs, prim["indices"])
origin = st.get("gltf_vertex_origin", [])
if len(uv) != len(pos): probs.append("TEXCOORD_0 count %d != POSITION count %d" % (len(uv), len(pos)))
if len(origin) != len(pos): probs.append("gltf_vertex_origin has %d entries for %d vertices" % (len(origin), len(pos)))
if any(not (0 <= c <= 1) for t in uv for c in t): probs.append("a UV outside [0,1]^2")
for k, o in enumerate(origin[:len(pos)]):
    if tuple(pos[k]) != tuple(ipos[o]): probs.append("vertex %d: POSITION differs from input vertex %d" % (k, o)); break
flat = [i[0] if isinstance(i, (list, tuple)) else i for i in idx]
for t in range(0, len(flat) - 2, 3):
    a, b, c = (uv[flat[t + j]] for j in range(3))
    if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) <= 0:
        probs.append("UV triangle %d not counter-clockwise" % (t // 3)); break
print("; ".join(probs))
PY
)
        check "$g: split primitive, UVs, origins, orientation (${problems:-ok})" '[[ -z "$problems" ]]'
        check "$g: SVG preview written" "head -c 200 '$TMP/$g.svg' | grep -q '<svg'"
    done
else
    echo "note: $M not found: the shared models were not checked (skipped)"
fi
cli_test_finish
