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
# vt in [0,1]^2, no mirrored chart, every chart at least the 2 texels of
# padding from every other (outline to outline) and from the border at
# 1024 texels, the packing efficiency (UV area / square) at least the floor
# given with the model (the goal is 0.65; models of one to three charts
# cannot reach it: their outline is what it is); the statistics document
# names the charts; with --orient up the charts of spot held upright (the
# statistics' count, where that costs at most 0.02 of efficiency) have their
# 3D +y along +v (an independent reading of the OBJ: the uv gradient of y,
# summed over each chart), at most 0.02 below the free packing; a texel density 1.4 times the fitted one spreads spot
# over several pages side by side in u, each checked the same way; a second run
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

# atlas NAME FILE [MAX_SEAM [MIN_EFFICIENCY]]: map FILE with the defaults and
# check the result.
atlas() {
    local name="$1" file="$2" seam="${3:-8}" eff="${4:-0}" out="$TMP/$1.obj" rc=0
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
    report=$(python3 "$CHECKER" "$out" --require-bounds --max-seam "$seam" --padding 2 \
             --resolution 1024 --min-efficiency "$eff"); local crc=$?
    echo "     $name: $report"
    check "$name: 0 flips, 0 overlaps, QC and area within the bounds, seam ratio <= $seam, no mirror, gaps >= 2 texels, efficiency >= $eff" '[[ $crc -eq 0 ]]'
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
    # efficiency floors a little below what they reach (goal 0.65)
    [[ -f "$M/3holes.obj" ]] && atlas 3holes "$M/3holes.obj" 8 0.35
    [[ -f "$M/halftunnel.obj" ]] && atlas halftunnel "$M/halftunnel.obj" 8 0.62
    [[ -f "$M/beetle-alt.obj" ]] && atlas beetle-alt "$M/beetle-alt.obj" 8 0.45
    [[ -f "$M/stanford-bunny.obj" ]] && atlas stanford-bunny "$M/stanford-bunny.obj" 8 0.41
    # the weaker seam bound these reach today (goal: 8)
    [[ -f "$M/spot.obj" ]] && atlas spot "$M/spot.obj" 12 0.645
    [[ -f "$M/bunny-lowres.obj" ]] && atlas bunny-lowres "$M/bunny-lowres.obj" 10 0.63
    [[ -f "$M/horse_quad.obj" ]] && atlas horse_quad "$M/horse_quad.obj" 16 0.62
    [[ -f "$M/cow-nonmanifold.obj" ]] && atlas cow-nonmanifold "$M/cow-nonmanifold.obj" 25 0.68
    # --orient up: the charts held upright (where that costs at most 0.02 of
    # the square's efficiency) have their 3D +y along +v
    if [[ -f "$M/spot.obj" ]]; then
        rc=0
        "$CLI" "$M/spot.obj" "$TMP/spot-up.obj" -q --orient up --stats "$TMP/spot-up.json" 2>/dev/null || rc=$?
        check "spot --orient up: exit 0 (got $rc)" '[[ $rc -eq 0 ]]'
        if [[ $rc -eq 0 ]]; then
            report=$(python3 "$CHECKER" "$TMP/spot-up.obj" --require-bounds --max-seam 12 --padding 2); crc=$?
            check "spot --orient up: within the bounds and padding" '[[ $crc -eq 0 ]]'
            upright=$(python3 - "$TMP/spot-up.obj" <<'PY'
import math, sys
pos, uv, faces = [], [], []
for line in open(sys.argv[1]):
    p = line.split()
    if not p: continue
    if p[0] == "v": pos.append(tuple(map(float, p[1:4])))
    elif p[0] == "vt": uv.append(tuple(map(float, p[1:3])))
    elif p[0] == "f": faces.append([tuple(int(x) - 1 for x in c.split("/")[:2]) for c in p[1:4]])
parent = list(range(len(faces)))
def find(x):
    while parent[x] != x:
        parent[x] = parent[parent[x]]; x = parent[x]
    return x
edge = {}
for k, f in enumerate(faces):
    for i in range(3):
        key = tuple(sorted((f[i][1], f[(i + 1) % 3][1])))
        if key in edge: parent[find(k)] = find(edge[key])
        else: edge[key] = k
acc = {}
for k, f in enumerate(faces):
    (a, ta), (b, tb), (c, tc) = f
    du1, dv1 = uv[tb][0] - uv[ta][0], uv[tb][1] - uv[ta][1]
    du2, dv2 = uv[tc][0] - uv[ta][0], uv[tc][1] - uv[ta][1]
    dy1, dy2 = pos[b][1] - pos[a][1], pos[c][1] - pos[a][1]
    det = du1 * dv2 - dv1 * du2
    sg = 0.5 if det > 0 else -0.5 if det < 0 else 0
    g = acc.setdefault(find(k), [0.0, 0.0, 0.0, 0.0])
    g[0] += sg * (dv2 * dy1 - dv1 * dy2); g[1] += sg * (du1 * dy2 - du2 * dy1)
    g[2] += abs(det) / 2
    e1 = [pos[b][i] - pos[a][i] for i in range(3)]; e2 = [pos[c][i] - pos[a][i] for i in range(3)]
    cr = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
    g[3] += 0.5 * math.sqrt(sum(x * x for x in cr))
up = off = 0
for gx, gy, a, a3 in acc.values():
    if a > 0 and math.hypot(gx, gy) > 0.2 * math.sqrt(a * a3):
        up += 1
        if abs(math.atan2(gx, gy)) > 1e-6: off += 1
print(up, off)
PY
)
            read -r n_up n_off <<<"$upright"
            held=$(python3 -c "import json; print(json.load(open('$TMP/spot-up.json'))['packing']['upright'])")
            check "spot --orient up: the $held charts held upright have it along +v ($((n_up - n_off)) of $n_up with an up do)" \
                '[[ $held -gt 0 && $((n_up - n_off)) -ge $held ]]'
            if [[ -s "$TMP/spot.json" ]]; then
                check "spot --orient up: efficiency within 0.02 of the free packing's" \
                    "python3 -c \"import json; u = json.load(open('$TMP/spot-up.json'))['packing']['efficiency']; f = json.load(open('$TMP/spot.json'))['packing']['efficiency']; exit(not u >= f - 0.02 - 1e-12)\""
            fi
        fi
    fi
    # a texel density beyond one square: pages side by side in u
    if [[ -f "$M/spot.obj" && -s "$TMP/spot.json" ]]; then
        d=$(python3 -c "import json; print(1.4 * json.load(open('$TMP/spot.json'))['packing']['texels_per_unit'])")
        rc=0
        "$CLI" "$M/spot.obj" "$TMP/spot-pages.obj" -q --texel-density "$d" --max-pages 4 \
            --stats "$TMP/spot-pages.json" --preview "$TMP/spot-pages.svg" 2>"$TMP/spot-pages.err" || rc=$?
        check "spot at density $d: exit 0 (got $rc: $(head -c 300 "$TMP/spot-pages.err"))" '[[ $rc -eq 0 ]]'
        if [[ $rc -eq 0 ]]; then
            report=$(python3 "$CHECKER" "$TMP/spot-pages.obj" --require-bounds --max-seam 12 --padding 2); crc=$?
            echo "     spot, pages: $report"
            check "spot at density $d: several pages, each within the bounds and padding" \
                '[[ $crc -eq 0 ]] && grep -Eq "pages=[2-4] " <<<"$report"'
            pages=$(python3 -c "import json; print(json.load(open('$TMP/spot-pages.json'))['packing']['pages'])")
            check "spot at density $d: the preview draws the $pages page squares" \
                '[[ $(grep -c "stroke-width=\"4\"" "$TMP/spot-pages.svg") -eq $pages ]]'
            check "spot at density $d: statistics say the same pages and density" \
                "python3 -c \"import json,sys; p=json.load(open('$TMP/spot-pages.json'))['packing']; sys.exit(not (p['pages'] >= 2 and abs(p['texels_per_unit'] - $d) < 1e-9 * $d))\""
        fi
        rc=0
        "$CLI" "$M/spot.obj" "$TMP/spot-one.obj" -q --texel-density "$d" 2>"$TMP/spot-one.err" || rc=$?
        check "spot at density $d on one page: refused with exit 4 naming texel_density" \
            '[[ $rc -eq 4 ]] && grep -q texel_density "$TMP/spot-one.err"'
    fi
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
