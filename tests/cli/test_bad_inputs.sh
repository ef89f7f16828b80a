#!/usr/bin/env bash
# test_bad_inputs.sh - the CLI rejects every kind of bad mesh cleanly.
#
# Writes small OBJ files that are each wrong in exactly one way (see the
# table in tests/cli/README.md) into a temporary directory and runs
# `$CM_CLI IN.obj OUT.obj` on each. Every one must:
#   - exit with status 3 (invalid mesh), never with a signal (status >= 128)
#     and never with a sanitizer report,
#   - say on stderr what is wrong, with the keyword a user would search for
#     (matched case-insensitively: "out of range", "non-manifold", ...), and
#     for parse errors the line number,
#   - leave no output file behind.
# A valid mesh written the same way must map (exit 0), so that the failures
# are known to come from the defect and not from the harness.
# With $CM_SHARED_MESHES, real meshes that are not disks are checked too.
# The runs use --charts single, the one-disk pipeline whose refusals these
# are; the default (--charts auto) maps the valid non-disk meshes among
# them as atlases, which test_cli_charts.sh checks.
#
# Run by ctest (which sets CM_CLI); by hand:
#   CM_CLI=build/circlemap bash tests/cli/test_bad_inputs.sh
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
CLI="${CM_CLI:-$ROOT/build/circlemap}"
if [[ ! -x "$CLI" ]]; then
    echo "test_bad_inputs: CLI '$CLI' is not an executable (set CM_CLI)" >&2
    exit 1
fi

TMP="$(mktemp -d "${TMPDIR:-/tmp}/cm-bad-inputs.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT
pass=0
fail=0

# has_number TEXT N: TEXT contains N as a whole number (not inside 142).
has_number() {
    grep -Eq "(^|[^0-9])$2([^0-9]|\$)" <<<"$1"
}

# run_cli IN OUT [ARGS...]: sets rc, out_text, err_text.
run_cli() {
    local in="$1" out="$2"
    shift 2
    rc=0
    "$CLI" "$in" "$out" "$@" >"$TMP/stdout" 2>"$TMP/stderr" </dev/null || rc=$?
    out_text="$(cat "$TMP/stdout")"
    err_text="$(cat "$TMP/stderr")"
}

# expect_invalid NAME FILE KEYWORD_REGEX [--line N] [--number N] [--also REGEX]
# The CLI must exit 3 on FILE with KEYWORD_REGEX on stderr (and the line
# number N / the number N / the extra regex when given).
expect_invalid() {
    local name="$1" file="$2" regex="$3"
    shift 3
    local -a problems=()
    local out="$TMP/out-$name.obj"
    rm -f "$out"
    run_cli "$file" "$out" --charts single
    if [[ $rc -ge 128 ]]; then
        problems+=("killed by signal $((rc - 128)) (exit $rc)")
    elif [[ $rc -ne 3 ]]; then
        problems+=("exit status $rc, expected 3 (invalid mesh)")
    fi
    if grep -Eq 'AddressSanitizer|LeakSanitizer|runtime error:|UndefinedBehaviorSanitizer' <<<"$err_text"; then
        problems+=("sanitizer report on stderr")
    fi
    if ! grep -Eiq -- "$regex" <<<"$err_text"; then
        problems+=("stderr does not match /$regex/")
    fi
    while [[ $# -gt 0 ]]; do
        case "$1" in
            --line)
                has_number "$err_text" "$2" || problems+=("stderr does not name line $2")
                ;;
            --number)
                has_number "$err_text" "$2" || problems+=("stderr does not name the number $2")
                ;;
            --also)
                grep -Eiq -- "$2" <<<"$err_text" || problems+=("stderr does not match /$2/")
                ;;
        esac
        shift 2
    done
    if [[ -e "$out" ]]; then
        problems+=("an output file was written although the input is invalid")
    fi
    if [[ ${#problems[@]} -eq 0 ]]; then
        pass=$((pass + 1))
        echo "ok   $name: exit 3: $(head -n 1 <<<"$err_text")"
    else
        fail=$((fail + 1))
        echo "FAIL $name:"
        local p
        for p in "${problems[@]}"; do echo "       - $p"; done
        echo "       stderr was: ${err_text:-<empty>}" | head -n 8
        [[ -z "$out_text" ]] || echo "       stdout was: $(head -n 3 <<<"$out_text")"
    fi
}

# A 3 x 3 grid of vertices on a gentle bump, 8 triangles, a valid disk.
# Vertex k (1-based) is at column (k-1)%3, row (k-1)/3.
grid_vertices() {
    cat <<'EOF'
v 0 0 0
v 1 0 0.1
v 2 0 0
v 0 1 0.1
v 1 1 0.3
v 2 1 0.1
v 0 2 0
v 1 2 0.1
v 2 2 0
EOF
}
grid_faces() {
    cat <<'EOF'
f 1 2 5
f 1 5 4
f 2 3 6
f 2 6 5
f 4 5 8
f 4 8 7
f 5 6 9
f 5 9 8
EOF
}

# --- the control: the same kind of file, but valid --------------------------
{ echo "# valid 3x3 grid"; grid_vertices; grid_faces; } >"$TMP/valid.obj"
run_cli "$TMP/valid.obj" "$TMP/valid-out.obj"
if [[ $rc -eq 0 && -s "$TMP/valid-out.obj" ]]; then
    pass=$((pass + 1))
    echo "ok   control: a valid 8-triangle grid maps (exit 0)"
else
    fail=$((fail + 1))
    echo "FAIL control: a valid 8-triangle grid gave exit $rc (expected 0 and an output file)"
    echo "       stderr was: ${err_text:-<empty>}" | head -n 8
fi

# --- files wrong in one way each ---------------------------------------------
: >"$TMP/empty.obj"
expect_invalid empty "$TMP/empty.obj" 'empty|no vertices|no faces|no triangles'

{ echo "# vertices only"; grid_vertices; } >"$TMP/only-vertices.obj"
expect_invalid only-vertices "$TMP/only-vertices.obj" 'no faces|no triangles|empty|0 faces'

# Line 7 refers to vertex 42 of 4: the message must name both.
cat >"$TMP/index-range.obj" <<'EOF'
# a square with one bad index on line 7
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
f 1 2 3
f 1 3 42
EOF
expect_invalid index-out-of-range "$TMP/index-range.obj" 'out of range' --line 7 --number 42

# A relative index reaching before the first vertex (line 6).
cat >"$TMP/negative-index.obj" <<'EOF'
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
f 1 2 3
f -1 -2 -9
EOF
expect_invalid negative-index-out-of-range "$TMP/negative-index.obj" 'out of range' --line 6

# OBJ indices start at 1: 0 is no vertex (line 5).
cat >"$TMP/zero-index.obj" <<'EOF'
v 0 0 0
v 1 0 0
v 1 1 0
f 1 2 3
f 0 1 2
EOF
expect_invalid zero-index "$TMP/zero-index.obj" 'out of range|invalid|index' --line 5

{ echo "# NaN coordinate in vertex 5"; grid_vertices | sed '5s/.*/v 1 nan 0.3/'; grid_faces; } \
    >"$TMP/nan.obj"
expect_invalid nan-coordinate "$TMP/nan.obj" 'nan|non-?finite|not finite'

{ echo "# infinite coordinate in vertex 5"; grid_vertices | sed '5s/.*/v 1 1 1e999/'; grid_faces; } \
    >"$TMP/inf.obj"
expect_invalid inf-coordinate "$TMP/inf.obj" 'inf|non-?finite|not finite|overflow|range'

# Three collinear vertices make the first face.
cat >"$TMP/zero-area.obj" <<'EOF'
v 0 0 0
v 1 0 0
v 2 0 0
v 1 1 0
f 1 2 3
f 1 3 4
EOF
expect_invalid zero-area-face "$TMP/zero-area.obj" 'zero-area|zero area|degenerate'

{ grid_vertices; grid_faces | sed '3s/.*/f 2 3 3/'; } >"$TMP/repeated.obj"
expect_invalid repeated-vertex-in-face "$TMP/repeated.obj" 'degenerate|repeated|duplicate|twice|zero-area|zero area'

# Three triangles on the edge 1-2.
cat >"$TMP/nm-edge.obj" <<'EOF'
v 0 0 0
v 1 0 0
v 0.5 1 0
v 0.5 -1 0
v 0.5 0 1
f 1 2 3
f 2 1 4
f 1 2 5
EOF
expect_invalid nonmanifold-edge "$TMP/nm-edge.obj" 'non-?manifold' --also 'edge'

# Two triangles sharing only vertex 1 (a bow tie). Edge-disconnected, so
# "two components" is an acceptable diagnosis too.
cat >"$TMP/bowtie.obj" <<'EOF'
v 0 0 0
v 1 -0.5 0
v 1 0.5 0
v -1 -0.5 0
v -1 0.5 0
f 1 2 3
f 1 5 4
EOF
expect_invalid bowtie-vertex "$TMP/bowtie.obj" 'non-?manifold|bow-?tie|component'

# A pinched ring: unit squares (col,row) (0,0) (0,-1) (1,-1) (2,-1) (2,0)
# (2,1) (1,1) go around the missing square (1,0), and the first and last
# touch only at the point (1,1). The mesh is edge-connected, so the only
# right diagnosis is the vertex whose triangles form two fans.
pinched() {
    local -A id=()
    local n=0 c r cell
    local cells="0,0 0,-1 1,-1 2,-1 2,0 2,1 1,1"
    local verts="" faces=""
    vid() { # vertex index of point ($1,$2), creating it on first use
        local key="$1,$2"
        if [[ -z "${id[$key]:-}" ]]; then
            n=$((n + 1))
            id[$key]=$n
            verts+="v $1 $2 0"$'\n'
        fi
        v_out=${id[$key]}
    }
    local a b cc d v_out
    for cell in $cells; do
        c=${cell%,*}; r=${cell#*,}
        vid "$c" "$r"; a=$v_out
        vid $((c + 1)) "$r"; b=$v_out
        vid $((c + 1)) $((r + 1)); cc=$v_out
        vid "$c" $((r + 1)); d=$v_out
        faces+="f $a $b $cc"$'\n'"f $a $cc $d"$'\n'
    done
    printf '# pinched ring\n%s%s' "$verts" "$faces"
}
pinched >"$TMP/pinched.obj"
expect_invalid pinched-vertex "$TMP/pinched.obj" 'non-?manifold' --also 'vert'

# The second triangle runs the shared edge 1-3 in the same direction.
cat >"$TMP/orientation.obj" <<'EOF'
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
f 1 2 3
f 1 4 3
EOF
expect_invalid inconsistent-orientation "$TMP/orientation.obj" 'orient'

cat >"$TMP/two-components.obj" <<'EOF'
v 0 0 0
v 1 0 0
v 0 1 0
v 5 0 0
v 6 0 0
v 5 1 0
f 1 2 3
f 4 5 6
EOF
expect_invalid two-components "$TMP/two-components.obj" 'component'

# A 4 x 4 vertex grid without its middle square: an annulus.
annulus() {
    local r c a
    echo "# annulus: 3x3 squares without the middle one"
    for r in 0 1 2 3; do for c in 0 1 2 3; do echo "v $c $r 0"; done; done
    for r in 0 1 2; do
        for c in 0 1 2; do
            [[ $r -eq 1 && $c -eq 1 ]] && continue
            a=$((r * 4 + c + 1))
            echo "f $a $((a + 1)) $((a + 5))"
            echo "f $a $((a + 5)) $((a + 4))"
        done
    done
}
annulus >"$TMP/annulus.obj"
expect_invalid annulus "$TMP/annulus.obj" 'boundary loop|hole'

cat >"$TMP/tetrahedron.obj" <<'EOF'
# closed tetrahedron, outward orientation
v 0 0 0
v 1 0 0
v 0 1 0
v 0 0 1
f 1 3 2
f 1 2 4
f 2 3 4
f 3 1 4
EOF
expect_invalid closed-tetrahedron "$TMP/tetrahedron.obj" 'closed|no boundary'

# Line 6 has a face with two vertices.
cat >"$TMP/two-vertex-face.obj" <<'EOF'
v 0 0 0
v 1 0 0
v 1 1 0
f 1 2 3
# next line is bad
f 1 2
EOF
expect_invalid face-with-2-vertices "$TMP/two-vertex-face.obj" \
    'at least 3|at least three|fewer than 3|fewer than three|too few|only 2|2 vertices|two vertices|less than 3' \
    --line 6

# Line 3 has a vertex with two coordinates.
printf 'v 0 0 0\nv 1 0 0\nv 1 1\nf 1 2 3\n' >"$TMP/short-vertex.obj"
expect_invalid vertex-with-2-coordinates "$TMP/short-vertex.obj" \
    'coordinate|expected|parse|malformed|invalid|number' --line 3

printf 'hello world\n\001\002\003\377 garbage \033[31m\nv 1 2 x\nf a b c\n' >"$TMP/garbage.obj"
expect_invalid garbage-text "$TMP/garbage.obj" \
    'parse|malformed|invalid|expected|number|unknown|unrecognized|syntax|empty|no vertices|no faces'

# --- real meshes that are not disks (shared data set) ------------------------
if [[ -n "${CM_SHARED_MESHES:-}" && -d "${CM_SHARED_MESHES}" ]]; then
    m="$CM_SHARED_MESHES"
    [[ -f "$m/3holes.obj" ]] && expect_invalid shared-3holes "$m/3holes.obj" 'closed|no boundary'
    [[ -f "$m/beetle-alt.obj" ]] && expect_invalid shared-beetle-alt "$m/beetle-alt.obj" 'boundary loop'
    [[ -f "$m/cow-nonmanifold.obj" ]] && \
        expect_invalid shared-cow-nonmanifold "$m/cow-nonmanifold.obj" 'non-?manifold' --also 'vert'
    [[ -f "$m/horse_quad.obj" ]] && expect_invalid shared-horse_quad "$m/horse_quad.obj" 'closed|no boundary'
    [[ -f "$m/halftunnel.obj" ]] && expect_invalid shared-halftunnel "$m/halftunnel.obj" 'boundary loop'
else
    echo "note: CM_SHARED_MESHES not set or missing: shared non-disk meshes not checked"
fi

echo "test_bad_inputs: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
