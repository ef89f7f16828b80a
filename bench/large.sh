#!/usr/bin/env bash
# large.sh - the benchmark on large meshes made by subdivision.
#
# Subdivides ../shared/data/meshes/camelhead.obj (22.7K faces) with
# ../shared/tools/subdivide.py 1, 2 and 3 times (90.8K, 363K and 1.45M faces)
# and inspired_mesh.obj (4288 faces) 4 times (1.10M faces: the issue's
# "1M-face mesh", gently curved where camelhead is strongly), and cuts a
# 1.00M-face disk out of camelhead x64 with tools/grow_patch.py (the 1M-face
# mesh at camelhead's curvature and sliver structure), caches them in
# $OUT (default build/bench-large/) and runs circlemap_bench on them, each in
# its own process (peak memory per mesh). Prints the Markdown table and
# writes it to $OUT/large.md. A benchmark, not a test: nothing is asserted.
#
# Usage: bench/large.sh [LEVEL...]   (camelhead levels, default: 1 2 3;
#        INSPIRED=0 leaves out inspired_mesh x256, PATCH=0 the 1M patch)
# Environment: BUILD (default build), SHARED (default ../shared),
#   OPENBLAS_NUM_THREADS (default 1, the programs' own default: a second
#   BLAS thread was slower on this 2-core machine, see progs/blas_select.c).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${BUILD:-$ROOT/build}"
SHARED="${SHARED:-$ROOT/../shared}"
OUT="${OUT:-$BUILD/bench-large}"
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
levels=("$@")
[[ ${#levels[@]} -gt 0 ]] || levels=(1 2 3)

src="$SHARED/data/meshes/camelhead.obj"
tool="$SHARED/tools/subdivide.py"
if [[ ! -f "$src" || ! -f "$tool" ]]; then
    echo "large.sh: $src or $tool not found (the shared data set is not beside this clone)" >&2
    exit 77
fi
if [[ ! -x "$BUILD/circlemap_bench" ]]; then
    echo "large.sh: $BUILD/circlemap_bench not built (scripts/build.sh $BUILD -DCMAKE_BUILD_TYPE=Release)" >&2
    exit 1
fi
mkdir -p "$OUT"
# cached FILE WHAT TOOL IN ARGS...: unless FILE exists, run
# `python3 TOOL IN FILE.tmp ARGS...` (both tools take input, output, then
# their count) and move the result into place, saying WHAT.
cached() {
    local f="$1" what="$2" tool="$3" in="$4"
    shift 4
    if [[ ! -s "$f" ]]; then
        echo "large.sh: $what -> $f" >&2
        python3 "$tool" "$in" "$f.tmp" "$@" >/dev/null
        mv "$f.tmp" "$f"
    fi
}
args=()
for l in "${levels[@]}"; do
    f="$OUT/camelhead-x$((4 ** l)).obj"
    cached "$f" "subdividing camelhead $l time(s)" "$tool" "$src" "$l"
    args+=("$f")
done
if [[ "${PATCH:-1}" != 0 ]]; then
    x64="$OUT/camelhead-x64.obj"
    cached "$x64" "subdividing camelhead 3 times" "$tool" "$src" 3
    f="$OUT/camelhead-patch-1M.obj"
    cached "$f" "cutting a 1M-face patch out of $x64" "$ROOT/tools/grow_patch.py" "$x64" 1000000
    args+=("$f")
fi
if [[ "${INSPIRED:-1}" != 0 ]]; then
    f="$OUT/inspired_mesh-x256.obj"
    cached "$f" "subdividing inspired_mesh 4 times" "$tool" "$SHARED/data/meshes/inspired_mesh.obj" 4
    args+=("$f")
fi
"$BUILD/circlemap_bench" --markdown "$OUT/large.md" "${args[@]}"
