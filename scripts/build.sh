#!/usr/bin/env bash
# build.sh - configure and build circlemap into one build directory.
#
# Usage: scripts/build.sh [-t TARGET]... DIR [CMAKE_ARG]...
#   DIR is relative to the repository root unless absolute; the CMake
#   arguments are passed to the configure step as they are, e.g.
#     scripts/build.sh build -DCMAKE_BUILD_TYPE=Release
#     scripts/build.sh -t fuzz_obj build-fuzz -DCMAKE_C_COMPILER=clang -DCM_FUZZ=ON
#   Without -t every target is built. JOBS (default: the number of cores)
#   sets the parallelism. It does not install packages: scripts/install-deps.sh
#   does that, and quickstart.sh / test.sh call both.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
JOBS="${JOBS:-$(nproc 2>/dev/null || echo 2)}"

targets=()
while [[ $# -gt 0 && "$1" == "-t" ]]; do
    [[ $# -ge 2 ]] || { echo "build.sh: -t needs a target" >&2; exit 1; }
    targets+=(--target "$2")
    shift 2
done
if [[ $# -lt 1 ]]; then
    echo "usage: scripts/build.sh [-t TARGET]... DIR [CMAKE_ARG]..." >&2
    exit 1
fi
dir="$1"
shift
[[ "$dir" == /* ]] || dir="$ROOT/$dir"

echo "build.sh: configuring $dir ($*)"
cmake -S "$ROOT" -B "$dir" "$@"
echo "build.sh: building $dir with $JOBS jobs${targets[*]:+ (${targets[*]})}"
cmake --build "$dir" -j "$JOBS" "${targets[@]}"
