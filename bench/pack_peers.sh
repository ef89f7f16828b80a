#!/usr/bin/env bash
# pack_peers.sh - the atlas packing of circlemap beside xatlas's, in one run.
#
#   bench/pack_peers.sh [MESH ...]     (names in ../shared/data/meshes or paths)
#
# Both get the same mesh (xatlas as a GLB of positions and indices made by
# the peer's to-glb.mjs) at 1024 texels with 2 texels of padding, alternately,
# RUNS times each (default 3); times are medians. circlemap's packing time is
# its statistics' times.pack, xatlas's is packCharts() alone
# (bench/xatlas_timed.mjs, the same unwrap() path as gltf-transform with
# Atlas.generate() split into its two calls). Both outputs are judged by
# tests/cli/uvcheck.py: efficiency = UV area / square (xatlas also reports
# its own "utilization", counted on its texel raster), the smallest gap
# between the outlines of two charts and to the border, in texels, mirrored
# charts (signed UV area below zero) and overlapping UV triangle pairs
# (exact). One Markdown row per mesh.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CM="${CIRCLEMAP:-$ROOT/build/circlemap}"
RUNS="${RUNS:-3}"
SHARED="$ROOT/../shared"
DATA="$SHARED/data/meshes"
XATLAS_DIR="${XATLAS_DIR:-/tmp/xatlas-peer}"
CHECK="$ROOT/tests/cli/uvcheck.py"
TOOBJ="$ROOT/bench/glb_uv_to_obj.py"
[[ -x "$CM" ]] || { echo "pack_peers: no circlemap at $CM (set CIRCLEMAP)" >&2; exit 2; }
[[ -d "$DATA" ]] || { echo "pack_peers: $DATA not found" >&2; exit 77; }
command -v node >/dev/null && command -v npm >/dev/null || { echo "pack_peers: needs node and npm" >&2; exit 77; }
if [[ ! -d "$XATLAS_DIR/node_modules" ]]; then
    rm -rf "$XATLAS_DIR" && cp -r "$SHARED/peers/xatlas" "$XATLAS_DIR" &&
        (cd "$XATLAS_DIR" && npm install --no-audit --no-fund >/dev/null 2>&1)
fi
[[ -d "$XATLAS_DIR/node_modules" ]] || { echo "pack_peers: xatlas peer not installed" >&2; exit 77; }
cp "$ROOT/bench/xatlas_timed.mjs" "$XATLAS_DIR/"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
median() { sort -n | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

echo "| mesh | program | charts | efficiency | smallest gap / border, texels | mirrored | overlaps | pack s | pack / xatlas's | job s |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for name in ${@:-spot bunny-lowres stanford-bunny 3holes halftunnel horse_quad beetle-alt cow-nonmanifold}; do
    in="$name"; [[ -f "$in" ]] || in="$DATA/$name.obj"
    [[ -f "$in" ]] || { echo "pack_peers: no mesh $name" >&2; continue; }
    base="$(basename "$in" .obj)"
    rm -f "$TMP"/*.t "$TMP"/*.p
    node "$XATLAS_DIR/to-glb.mjs" "$in" "$TMP/in.glb" >/dev/null 2>&1
    for i in $(seq 1 "$RUNS"); do
        /usr/bin/time -f '%e' -o "$TMP/t" "$CM" "$in" "$TMP/cm.obj" -q --stats "$TMP/cm.json" && cat "$TMP/t" >> "$TMP/cm.t"
        python3 -c "import json; print(json.load(open('$TMP/cm.json'))['times']['pack'])" >> "$TMP/cm.p"
        (cd "$XATLAS_DIR" && /usr/bin/time -f '%e' -o "$TMP/t" node xatlas_timed.mjs "$TMP/in.glb" "$TMP/xa.glb" \
            --resolution 1024 --padding 2 2>"$TMP/xa.err") && cat "$TMP/t" >> "$TMP/xa.t"
        python3 -c "import json; print(json.loads(open('$TMP/xa.err').read().strip().splitlines()[-1])['pack_s'])" >> "$TMP/xa.p"
    done
    python3 "$TOOBJ" "$TMP/xa.glb" "$TMP/xa.obj"
    xp=$(median < "$TMP/xa.p")
    for tag in cm xa; do
        python3 "$CHECK" "$TMP/$tag.obj" --json --resolution 1024 > "$TMP/$tag.check" || continue
        python3 - "$TMP/$tag.check" "$base" "$tag" "$(median < "$TMP/$tag.p")" "$xp" "$(median < "$TMP/$tag.t")" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
name = {"cm": "circlemap", "xa": "xatlas"}[sys.argv[3]]
p, xp, t = float(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
print("| %s | %s | %d | %.3f | %.2f / %.2f | %d | %d | %.3f | %.2f | %.2f |" % (
    sys.argv[2], name, r["charts"], r["efficiency"], r["gap_texels"], r["border_texels"], r["mirrored"],
    r["overlaps"], p, p / xp if xp > 0 else 0, t))
PY
    done
done
