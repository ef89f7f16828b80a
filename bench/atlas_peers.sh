#!/usr/bin/env bash
# atlas_peers.sh - whole models through circlemap, BFF and xatlas in one run,
# each output judged by the same independent checker (tests/cli/uvcheck.py).
#
#   bench/atlas_peers.sh [MESH ...]     (names in ../shared/data/meshes or paths)
#
# Needs ../shared/peers/bff (built on first use by its build.sh) and, for
# xatlas, node/npm (../shared/peers/xatlas is copied to $XATLAS_DIR, default
# /tmp/xatlas-peer, and npm-installed once). The three programs run
# alternately, RUNS times each (default 3), and each time is a median of
# whole-process wall times (read, chart, pack, write), so that the ratios
# are measured side by side; one Markdown row per mesh and program:
#   charts, QC mean / p99, log2 area ratio 1st percentile, seam ratio,
#   flipped (UV faces against the 3D orientation: xatlas mirrors charts),
#   overlapping pairs, seconds, ratio to circlemap.
# BFF runs in its default mode (cones and cuts on closed parts, its own
# packing); xatlas through gltf-transform's unwrap() at 1024 texels and 2 of
# padding, grouped by scene. CIRCLEMAP names the binary (default
# build/circlemap).
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CM="${CIRCLEMAP:-$ROOT/build/circlemap}"
RUNS="${RUNS:-3}"
SHARED="$ROOT/../shared"
DATA="$SHARED/data/meshes"
BFF_DIR="$SHARED/peers/bff"
XATLAS_DIR="${XATLAS_DIR:-/tmp/xatlas-peer}"
CHECK="$ROOT/tests/cli/uvcheck.py"
TOOBJ="$ROOT/bench/glb_uv_to_obj.py"
[[ -x "$CM" ]] || { echo "atlas_peers: no circlemap at $CM (set CIRCLEMAP)" >&2; exit 2; }
[[ -d "$DATA" ]] || { echo "atlas_peers: $DATA not found" >&2; exit 77; }
BFF="$BFF_DIR/bin/bff-command-line"
[[ -x "$BFF" ]] || "$BFF_DIR/build.sh" >&2 || BFF=""
have_xatlas=0
if command -v node >/dev/null && command -v npm >/dev/null; then
    if [[ ! -d "$XATLAS_DIR/node_modules" ]]; then
        rm -rf "$XATLAS_DIR" && cp -r "$SHARED/peers/xatlas" "$XATLAS_DIR" &&
            (cd "$XATLAS_DIR" && npm install --no-audit --no-fund >/dev/null 2>&1)
    fi
    [[ -d "$XATLAS_DIR/node_modules" ]] && have_xatlas=1
fi
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT

median() { sort -n | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
# timed TAG CMD...: appends the wall time to $TMP/TAG.t
timed() {
    local tag="$1"; shift
    /usr/bin/time -f '%e' -o "$TMP/t" "$@" >/dev/null 2>"$TMP/$tag.err" || return 1
    cat "$TMP/t" >> "$TMP/$tag.t"
}

echo "| mesh | program | charts | QC mean / p99 | log2 area p1 | seam ratio | flipped | overlaps | s | time / circlemap |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for m in "${@:-spot bunny-lowres stanford-bunny 3holes halftunnel horse_quad beetle-alt cow-nonmanifold}"; do
  for name in $m; do
    in="$name"; [[ -f "$in" ]] || in="$DATA/$name.obj"
    [[ -f "$in" ]] || { echo "atlas_peers: no mesh $name" >&2; continue; }
    base="$(basename "$in" .obj)"
    rm -f "$TMP"/*.t
    [[ $have_xatlas -eq 1 ]] && node "$XATLAS_DIR/to-glb.mjs" "$in" "$TMP/in.glb" >/dev/null 2>&1
    for i in $(seq 1 "$RUNS"); do
        timed cm "$CM" "$in" "$TMP/cm.obj" -q
        [[ -n "$BFF" ]] && timed bff "$BFF" "$in" "$TMP/bff.obj"
        [[ $have_xatlas -eq 1 ]] && timed xa node "$XATLAS_DIR/unwrap-opts.mjs" "$TMP/in.glb" "$TMP/xa.glb" \
            --resolution 1024 --padding 2 --group-by scene
    done
    [[ $have_xatlas -eq 1 && -f "$TMP/xa.glb" ]] && python3 "$TOOBJ" "$TMP/xa.glb" "$TMP/xa.obj"
    cm_t=$(median < "$TMP/cm.t" 2>/dev/null)
    for tag in cm bff xa; do
        [[ -f "$TMP/$tag.t" && -f "$TMP/$tag.obj" ]] || continue
        t=$(median < "$TMP/$tag.t")
        python3 "$CHECK" "$TMP/$tag.obj" --json > "$TMP/$tag.json" || continue
        python3 - "$TMP/$tag.json" "$base" "$tag" "$t" "$cm_t" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
name = {"cm": "circlemap", "bff": "BFF", "xa": "xatlas"}[sys.argv[3]]
t, ct = float(sys.argv[4]), float(sys.argv[5])
print("| %s | %s | %d | %.4f / %.3f | %.2f | %.2f | %d | %d | %.2f | %.2f |" % (
    sys.argv[2], name, r["charts"], r["qc_mean"], r["qc_p99"], r["area_p1"], r["seam_ratio"],
    r["flipped"], r["overlaps"], t, t / ct if ct > 0 else 0))
PY
    done
  done
done
