#!/usr/bin/env bash
# test_cli_basic.sh - the CLI's everyday contract on the project's sample mesh.
#
# Checks, driving the real binary $CM_CLI:
#   - `--help` exits 0 and prints a usage line; no arguments and unknown
#     options exit 1 (usage error); an unknown --boundary exits 1 or 4;
#   - the sample mesh ($CM_MAKE_SAMPLE, a curved 6144-triangle disk) maps
#     with the natural boundary: exit 0, the output OBJ has the input's v
#     and f counts, one vt per v, every vt finite, faces as v/vt; the stats
#     JSON has the QC mean ("qc_mean", flat or as "qc": {"mean"}) in [1, 1.5) (a smooth mesh maps with a QC near
#     1; the peers reach 1.01-1.14 on the shared meshes) and no flipped face
#     when it reports flipped_faces; the SVG preview is an SVG document;
#   - a second run writes identical bytes (the library is deterministic);
#   - --normalize puts every vt in the unit square, touching its size 1;
#   - -q prints nothing on stdout;
#   - --boundary disk maps too (exit 0, one vt per v);
#   - a crowded disk (a 60 x 3 strip) is spread by default with a warning,
#     refused with exit 5 under --crowding refuse; an unknown --crowding
#     exits 1;
#   - a planar comb's automatic rectangle (tools/make_comb.py) is valid,
#     with the fallback's pocket weights named;
#   - a missing input exits 2 and names the file; an unwritable output
#     exits 6.
# Exit codes are listed in tests/cli/README.md.
#
# Run by ctest (which sets CM_CLI and CM_MAKE_SAMPLE); by hand:
#   CM_CLI=build/circlemap CM_MAKE_SAMPLE=build/make_sample bash tests/cli/test_cli_basic.sh
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
CLI="${CM_CLI:-$ROOT/build/circlemap}"
SAMPLE="${CM_MAKE_SAMPLE:-$ROOT/build/make_sample}"
for b in "$CLI" "$SAMPLE"; do
    if [[ ! -x "$b" ]]; then
        echo "test_cli_basic: '$b' is not an executable (set CM_CLI / CM_MAKE_SAMPLE)" >&2
        exit 1
    fi
done

TMP="$(mktemp -d "${TMPDIR:-/tmp}/cm-cli-basic.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT
pass=0
fail=0

ok() { pass=$((pass + 1)); echo "ok   $*"; }
bad() {
    fail=$((fail + 1))
    echo "FAIL $1"
    shift
    local l
    for l in "$@"; do echo "       $l"; done
}

# run [ARGS...]: run the CLI; sets rc, out_text, err_text.
run() {
    rc=0
    "$CLI" "$@" >"$TMP/stdout" 2>"$TMP/stderr" </dev/null || rc=$?
    out_text="$(cat "$TMP/stdout")"
    err_text="$(cat "$TMP/stderr")"
}
# what: the last run's output, for failure messages.
what() { printf 'exit %s; stderr: %s; stdout: %s' "$rc" "$(head -c 400 <<<"${err_text:-<empty>}")" \
    "$(head -c 200 <<<"${out_text:-<empty>}")"; }
sanitizer_clean() {
    ! grep -Eq 'AddressSanitizer|LeakSanitizer|runtime error:' <<<"$err_text"
}

# --- usage ---------------------------------------------------------------------
run --help
if [[ $rc -eq 0 ]] && grep -Eiq 'usage' <<<"$out_text$err_text"; then
    ok "--help exits 0 and prints usage"
else
    bad "--help" "$(what)"
fi

run
if [[ $rc -eq 1 && -n "$err_text" ]]; then ok "no arguments: exit 1 with a message"
else bad "no arguments: expected exit 1 and a message on stderr" "$(what)"; fi

run --definitely-not-an-option
if [[ $rc -eq 1 ]]; then ok "unknown option alone: exit 1"
else bad "unknown option alone: expected exit 1" "$(what)"; fi

"$SAMPLE" "$TMP/sample.obj" 2>/dev/null || { bad "make_sample failed"; }
run "$TMP/sample.obj" "$TMP/x.obj" --definitely-not-an-option
if [[ $rc -eq 1 && ! -e "$TMP/x.obj" ]]; then ok "unknown option after files: exit 1, no output"
else bad "unknown option after files: expected exit 1 and no output file" "$(what)"; fi

run "$TMP/sample.obj" "$TMP/x.obj" --boundary no-such-boundary
if [[ ($rc -eq 1 || $rc -eq 4) && ! -e "$TMP/x.obj" ]]; then ok "unknown --boundary: exit $rc"
else bad "unknown --boundary: expected exit 1 or 4 and no output file" "$(what)"; fi

# --- the sample mesh, natural boundary --------------------------------------------
run "$TMP/sample.obj" "$TMP/out.obj" --stats "$TMP/stats.json" --preview "$TMP/out.svg"
if [[ $rc -eq 0 ]] && sanitizer_clean; then ok "sample mesh maps (natural boundary)"
else bad "sample mesh: expected exit 0" "$(what)"; fi

# check_obj IN OUT [--unit-square]: prints problems, one a line; none when good.
check_obj() {
    python3 - "$@" <<'EOF'
import math, sys
src, out = sys.argv[1], sys.argv[2]
unit = "--unit-square" in sys.argv[3:]
def count(path):
    n = {"v": 0, "vt": 0, "f": 0}
    lines = {"vt": [], "f": []}
    with open(path) as f:
        for line in f:
            t = line.split()
            if t and t[0] in n:
                n[t[0]] += 1
                if t[0] in lines:
                    lines[t[0]].append(t)
    return n, lines
ni, _ = count(src)
no, lines = count(out)
if no["v"] != ni["v"]:
    print(f"output has {no['v']} v lines, input {ni['v']}")
if no["vt"] != no["v"]:
    print(f"output has {no['vt']} vt lines for {no['v']} v lines")
if no["f"] != ni["f"]:
    print(f"output has {no['f']} f lines, input {ni['f']}")
bad = 0
us, vs = [], []
for t in lines["vt"]:
    try:
        u, v = float(t[1]), float(t[2])
    except (IndexError, ValueError):
        bad += 1
        continue
    if not (math.isfinite(u) and math.isfinite(v)):
        bad += 1
    else:
        us.append(u); vs.append(v)
if bad:
    print(f"{bad} vt lines are not two finite numbers")
nf = sum(1 for t in lines["f"] if not all("/" in x and x.split("/")[1] for x in t[1:]))
if nf:
    print(f"{nf} f lines are not in v/vt form (first: {' '.join(lines['f'][0])})")
if us and max(max(us) - min(us), max(vs) - min(vs)) <= 0:
    print("all UVs are the same point")
if unit and us:
    lo, hi = min(min(us), min(vs)), max(max(us), max(vs))
    if lo < -1e-9 or hi > 1 + 1e-9:
        print(f"--normalize: UVs span [{lo:.17g}, {hi:.17g}], not inside [0, 1]")
    size = max(max(us) - min(us), max(vs) - min(vs))
    if abs(size - 1) > 1e-9:
        print(f"--normalize: the larger UV side is {size:.17g}, expected 1")
EOF
}

if [[ -f "$TMP/out.obj" ]]; then
    problems="$(check_obj "$TMP/sample.obj" "$TMP/out.obj")"
    if [[ -z "$problems" ]]; then ok "output OBJ: v/f counts kept, one finite vt per v, faces v/vt"
    else bad "output OBJ" "$problems"; fi
else
    bad "output OBJ: $TMP/out.obj was not written"
fi

# The stats document may be flat ("qc_mean") or nested ("qc": {"mean"}):
# every number is looked up under its key and under "<parent>_<key>".
if [[ -f "$TMP/stats.json" ]]; then
    problems="$(python3 - "$TMP/stats.json" <<'EOF'
import json, sys
doc = json.load(open(sys.argv[1]))
found = {}
def walk(node, parent):
    if isinstance(node, dict):
        for k, v in node.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                found.setdefault(k, v)
                if parent:
                    found.setdefault(parent + "_" + k, v)
            walk(v, k)
    elif isinstance(node, list):
        for v in node:
            walk(v, parent)
walk(doc, "")
q = found.get("qc_mean")
if q is None:
    print("no qc_mean (nor qc.mean) number in the stats document")
elif not (1.0 <= q < 1.5):
    print(f"qc_mean {q} is not in [1, 1.5)")
if found.get("flipped_faces", 0) != 0:
    print(f"flipped_faces is {found['flipped_faces']}")
EOF
)"
    if [[ -z "$problems" ]]; then ok "stats JSON: qc_mean in [1, 1.5), no flipped faces"
    else bad "stats JSON" "$problems"; fi
else
    bad "stats JSON missing ($TMP/stats.json)"
fi

if [[ -f "$TMP/out.svg" ]] && grep -q '<svg' "$TMP/out.svg" && grep -q '</svg>' "$TMP/out.svg"; then
    ok "SVG preview is an SVG document"
else
    bad "SVG preview missing or not an SVG document"
fi

run "$TMP/sample.obj" "$TMP/out2.obj"
if [[ $rc -eq 0 ]] && cmp -s "$TMP/out.obj" "$TMP/out2.obj"; then
    ok "a second run writes identical bytes"
else
    bad "second run: expected exit 0 and the same bytes" "$(what)" \
        "$(cmp "$TMP/out.obj" "$TMP/out2.obj" 2>&1 | head -n 1)"
fi

# --- options -------------------------------------------------------------------
run "$TMP/sample.obj" "$TMP/norm.obj" --normalize
if [[ $rc -eq 0 ]]; then
    problems="$(check_obj "$TMP/sample.obj" "$TMP/norm.obj" --unit-square)"
    if [[ -z "$problems" ]]; then ok "--normalize: UVs in the unit square, larger side 1"
    else bad "--normalize" "$problems"; fi
else
    bad "--normalize: expected exit 0" "$(what)"
fi

run "$TMP/sample.obj" "$TMP/quiet.obj" -q
if [[ $rc -eq 0 && -z "$out_text" && -s "$TMP/quiet.obj" ]]; then ok "-q: nothing on stdout"
else bad "-q: expected exit 0, an output file and an empty stdout" "$(what)"; fi

run "$TMP/sample.obj" "$TMP/disk.obj" --boundary disk
if [[ $rc -eq 0 ]]; then
    problems="$(check_obj "$TMP/sample.obj" "$TMP/disk.obj")"
    if [[ -z "$problems" ]]; then ok "--boundary disk maps"
    else bad "--boundary disk output" "$problems"; fi
else
    bad "--boundary disk: expected exit 0" "$(what)"
fi

run "$TMP/sample.obj" "$TMP/circle.obj" --interior circle --stats "$TMP/circle.json"
if [[ $rc -eq 0 ]] && grep -q '"interior": *"circle"' "$TMP/circle.json" \
    && grep -q '"interior": *"harmonic"' "$TMP/stats.json"; then
    ok "--interior circle: the circle pattern's vertices (default natural: harmonic)"
else
    bad "--interior circle: expected exit 0 and layout.interior circle / harmonic by default" "$(what)"
fi

# a 60 x 3 planar strip: its conformal disk map crowds below double
# precision at the ends, so by default the boundary is spread (a warning
# on stderr, repair.spread in the stats); --crowding refuse exits 5
awk 'BEGIN { W = 60; H = 3;
  for (j = 0; j <= H; j++) for (i = 0; i <= W; i++) printf "v %d %d 0\n", i, j;
  for (j = 0; j < H; j++) for (i = 0; i < W; i++) { a = j * (W + 1) + i + 1; b = a + 1; c = a + W + 2; d = a + W + 1;
    printf "f %d %d %d\nf %d %d %d\n", a, b, c, a, c, d } }' > "$TMP/strip.obj"
run "$TMP/strip.obj" "$TMP/strip-uv.obj" --boundary disk -q --stats "$TMP/strip.json"
if [[ $rc -eq 0 && -s "$TMP/strip-uv.obj" ]] && grep -q "boundary was spread" <<<"$err_text" \
    && grep -q '"spread_weights": *"' "$TMP/strip.json"; then
    ok "crowded disk: spread by default, with a warning even with -q"
else
    bad "crowded disk: expected exit 0, the spread warning and repair.spread_weights" "$(what)"
fi
run "$TMP/strip.obj" "$TMP/strip-refused.obj" --boundary disk -q --crowding refuse
if [[ $rc -eq 5 && ! -e "$TMP/strip-refused.obj" ]] && grep -q "crowds" <<<"$err_text"; then
    ok "--crowding refuse: exit 5, no output"
else
    bad "--crowding refuse: expected exit 5 and no output" "$(what)"
fi
# a planar comb (tools/make_comb.py: 9 fingers one square wide, 14 long):
# its automatic rectangle folds the fingers that lie on one side (the
# crowding fallback's pocket weights); refused with exit 5 before them
python3 "$ROOT/tools/make_comb.py" 9 14 > "$TMP/comb.obj"
run "$TMP/comb.obj" "$TMP/comb-uv.obj" --boundary rectangle -q --stats "$TMP/comb.json"
if [[ $rc -eq 0 && -s "$TMP/comb-uv.obj" ]] && grep -q "boundary edges x" <<<"$err_text" \
    && grep -q '"spread_boundary_weight": *0\.' "$TMP/comb.json" \
    && grep -q '"flipped_faces": *0,' "$TMP/comb.json" && grep -q '"collapsed_faces": *0,' "$TMP/comb.json"; then
    ok "comb rectangle: valid, pocket weights named in the warning and the stats"
else
    bad "comb rectangle: expected exit 0, no flipped or collapsed face, repair.spread_boundary_weight < 1" "$(what)"
fi
run "$TMP/strip.obj" "$TMP/strip-bogus.obj" --crowding squeeze
if [[ $rc -eq 1 ]] && grep -q "unknown crowding 'squeeze'" <<<"$err_text"; then
    ok "unknown --crowding: exit 1, named"
else
    bad "unknown --crowding: expected exit 1 naming it" "$(what)"
fi

run "$TMP/sample.obj" "$TMP/tutte.obj" --interior tutte
if [[ $rc -eq 1 && ! -e "$TMP/tutte.obj" ]] && grep -q "unknown interior 'tutte'" <<<"$err_text"; then
    ok "unknown --interior: exit 1, named, no output"
else
    bad "unknown --interior: expected exit 1 naming it and no output file" "$(what)"
fi

# --- file errors -----------------------------------------------------------------
run "$TMP/no-such-input.obj" "$TMP/y.obj"
if [[ $rc -eq 2 ]] && grep -q 'no-such-input.obj' <<<"$err_text"; then
    ok "missing input: exit 2, names the file"
else
    bad "missing input: expected exit 2 and the file name on stderr" "$(what)"
fi

run "$TMP/sample.obj" "$TMP/no-such-dir/out.obj"
if [[ $rc -eq 6 ]]; then ok "unwritable output: exit 6"
else bad "unwritable output: expected exit 6" "$(what)"; fi

echo "test_cli_basic: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
