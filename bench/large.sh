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
#   BLAS thread was slower on this 2-core machine, see core/blas_select.c).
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
args=()
for l in "${levels[@]}"; do
    f="$OUT/camelhead-x$((4 ** l)).obj"
    if [[ ! -s "$f" ]]; then
        echo "large.sh: subdividing camelhead $l time(s) -> $f" >&2
        python3 "$tool" "$src" "$f.tmp" "$l" >/dev/null
        mv "$f.tmp" "$f"
    fi
    args+=("$f")
done
if [[ "${PATCH:-1}" != 0 ]]; then
    x64="$OUT/camelhead-x64.obj"
    if [[ ! -s "$x64" ]]; then
        echo "large.sh: subdividing camelhead 3 times -> $x64" >&2
        python3 "$tool" "$src" "$x64.tmp" 3 >/dev/null
        mv "$x64.tmp" "$x64"
    fi
    f="$OUT/camelhead-patch-1M.obj"
    if [[ ! -s "$f" ]]; then
        echo "large.sh: cutting a 1M-face patch out of $x64 -> $f" >&2
        python3 "$ROOT/tools/grow_patch.py" "$x64" "$f.tmp" 1000000 >/dev/null
        mv "$f.tmp" "$f"
    fi
    args+=("$f")
fi
if [[ "${INSPIRED:-1}" != 0 ]]; then
    f="$OUT/inspired_mesh-x256.obj"
    if [[ ! -s "$f" ]]; then
        echo "large.sh: subdividing inspired_mesh 4 times -> $f" >&2
        python3 "$tool" "$SHARED/data/meshes/inspired_mesh.obj" "$f.tmp" 4 >/dev/null
        mv "$f.tmp" "$f"
    fi
    args+=("$f")
fi
"$BUILD/circlemap_bench" --markdown "$OUT/large.md" "${args[@]}"
