#!/usr/bin/env bash
# quickstart.sh - from a fresh checkout to a UV map in one command.
#
# Installs the missing Debian packages (scripts/install-deps.sh), builds
# Release into build/, generates the project's own sample mesh (a curved disk
# from tools/make_sample.c, so nothing needs downloading) and maps it with
# the CLI using the natural boundary:
#
#   sample.obj   the input mesh
#   uv.obj       the same mesh with one vt per vertex
#   uv.svg       a preview of the UV layout, faces coloured by distortion
#   stats.json   run statistics (distortion, iterations, timings)
#
# The files go to OUT_DIR (default: the current directory). Run your own mesh
# afterwards with: build/circlemap IN.obj OUT.obj --preview OUT.svg
#
# Later: the HTTP daemon (server/) is not part of the quick start yet; when
# it lands, this script will also start it on loopback and send it the same
# sample mesh, so that one command still shows the whole product working.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT_DIR="${OUT_DIR:-$PWD}"
mkdir -p "$OUT_DIR"
OUT_DIR="$(cd "$OUT_DIR" && pwd)"

"$ROOT/scripts/install-deps.sh"
"$ROOT/scripts/build.sh" build -DCMAKE_BUILD_TYPE=Release

echo
echo "quickstart: generating the sample mesh"
"$ROOT/build/make_sample" "$OUT_DIR/sample.obj"

echo "quickstart: mapping it (natural boundary)"
cd "$OUT_DIR"
"$ROOT/build/circlemap" sample.obj uv.obj --preview uv.svg --stats stats.json

echo
echo "quickstart: summary of $OUT_DIR/stats.json"
# The stats document's layout belongs to the CLI; pick out the headline
# numbers wherever they sit in it, and show the whole file if it is not JSON.
python3 - stats.json <<'EOF' || cat stats.json
import json, sys

with open(sys.argv[1]) as f:
    doc = json.load(f)
# Every number under its own key and under "<parent>_<key>", so that both a
# flat {"qc_mean": ..} and a nested {"qc": {"mean": ..}} are found.
found = {}
def walk(node, parent):
    if isinstance(node, dict):
        for k, v in node.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                found.setdefault(k, v)
                if parent:
                    found.setdefault(parent + "_" + k, v)
            walk(v, k)
walk(doc, "")
rows = [(("vertices",), "vertices"), (("triangles",), "triangles"),
        (("qc_mean",), "QC mean (1 = conformal)"), (("qc_p99",), "QC 99th percentile"),
        (("qc_max",), "QC max"), (("flipped_faces",), "flipped UV faces"),
        (("qp_iterations", "angles_iterations"), "angle QP iterations"),
        (("newton_iterations", "energy_iterations"), "Newton iterations"),
        (("time_total", "times_total"), "total time, s")]
shown = 0
for keys, label in rows:
    key = next((k for k in keys if k in found), None)
    if key is not None:
        v = found[key]
        print(f"  {label:26s} {v:.6g}" if isinstance(v, float) else f"  {label:26s} {v}")
        shown += 1
if not shown:
    print(json.dumps(doc, indent=2))
EOF
echo
echo "quickstart: wrote $OUT_DIR/uv.obj and $OUT_DIR/uv.svg (open the SVG in a browser)"
