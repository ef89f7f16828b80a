#!/usr/bin/env bash
# test_cli_gltf_refs.sh - the CLI refuses glTF references that are not
# indices of their array (issue 13 item 5), naming the JSON path.
#
# tinygltf keeps index fields in an int, so before the reader checked the
# JSON itself `indices` 2^40 read as accessor 0, POSITION 2^32 + 1 as
# accessor 1, a bufferView 2^32 + 1 as view 1, a sparse count 2^40 as 0, and
# a node.mesh past the meshes was ignored: each file mapped, as a different
# mesh. The cases are the fuzz seeds tests/fuzz/corpus/gltf/ref_*.gltf (the
# corpus square with one field changed), plus the first one as GLB. Each
# must exit 3 (invalid mesh), say "parse" and the field's JSON path on
# stderr, and write no output. The unchanged square must still map.
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_test_init test_cli_gltf_refs
SEEDS="$ROOT/tests/fuzz/corpus/gltf"

"$CLI" "$SEEDS/square.gltf" "$TMP/square.glb" -q 2>"$TMP/err"
rc=$?
check "the corpus square maps (exit $rc)" '[[ $rc -eq 0 && -s "$TMP/square.glb" ]]'

# refuse FILE PATH-TEXT: exit 3, "parse", the JSON path, no output.
refuse() {
    local in="$1" needle="$2" name
    name="$(basename "$in")"
    rm -f "$TMP/out.glb"
    "$CLI" "$in" "$TMP/out.glb" -q 2>"$TMP/err"
    rc=$?
    check "$name: exit 3 (got $rc)" '[[ $rc -eq 3 ]]'
    check "$name: stderr says parse and '$needle' ($(head -c 200 "$TMP/err"))" \
        'grep -q "parse" "$TMP/err" && grep -qF -- "$needle" "$TMP/err"'
    check "$name: no output" '[[ ! -e "$TMP/out.glb" ]]'
}
refuse "$SEEDS/ref_indices_2p40.gltf" "meshes[0].primitives[0].indices: 1099511627776 is not an index (0..1 of accessors)"
refuse "$SEEDS/ref_position_2p32p1.gltf" "meshes[0].primitives[0].attributes.POSITION: 4294967297 is not an index"
refuse "$SEEDS/ref_view_2p32p1.gltf" "accessors[1].bufferView: 4294967297 is not an index"
refuse "$SEEDS/ref_sparse_count_2p40.gltf" "accessors[1].sparse.count: 1099511627776 is not a non-negative integer"
refuse "$SEEDS/ref_node_mesh_past.gltf" "nodes[1].mesh: 5 is not an index (0..0 of meshes)"
refuse "$SEEDS/ref_indices_negative.gltf" "meshes[0].primitives[0].indices: -1 is not an index"
refuse "$SEEDS/ref_indices_fraction.gltf" "meshes[0].primitives[0].indices: 0.5 is not an index"

# The same as GLB: the corpus square.glb with indices 2^40 in its JSON chunk.
python3 - "$SEEDS/square.glb" "$TMP/indices.glb" <<'PY'
import json, struct, sys
data = open(sys.argv[1], "rb").read()
jlen = struct.unpack("<I", data[12:16])[0]
doc = json.loads(data[20:20 + jlen])
doc["meshes"][0]["primitives"][0]["indices"] = 2 ** 40
js = json.dumps(doc).encode()
js += b" " * (-len(js) % 4)
rest = data[20 + jlen:]
out = b"glTF" + struct.pack("<II", 2, 20 + len(js) + len(rest)) + struct.pack("<I", len(js)) + b"JSON" + js + rest
open(sys.argv[2], "wb").write(out)
PY
refuse "$TMP/indices.glb" "meshes[0].primitives[0].indices: 1099511627776 is not an index"

cli_test_finish
