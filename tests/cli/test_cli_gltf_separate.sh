#!/usr/bin/env bash
# test_cli_gltf_separate.sh - the CLI on glTF exported "separate" (.gltf +
# .bin, issue 18 part 1): buffers read from files beside the input and
# nowhere else; .gltf output with its buffer in OUT.bin or (--embed) inside.
#
# Part 1 uses the project's own files (tests/fuzz/corpus/gltf/textured.gltf:
# a square with a data: image and a relative image 'tex.png'), made separate
# by tools/glb_to_gltf.py with the buffer in "my mesh.bin" (uri
# "my%20mesh.bin": the name is percent-decoded). Checks:
#   - the separate input maps to the same TEXCOORD_0 bytes as the embedded
#     one, as .glb and as .gltf;
#   - a .gltf OUT writes OUT.bin (uri its basename, one buffer, byteLength
#     its size) and reads again with the CLI; --embed writes no file and a
#     data: buffer; OUT '-' embeds; a GLB OUT writes no .bin;
#   - relative image URIs are rewritten so that they reach the same file from
#     OUT's folder (also through folders with spaces); data: URIs unchanged;
#   - refused, each with a message naming the URI, no output, exit 3: an
#     absolute path, a file: URI, an http: URI, '../' leaving the folder, a
#     symbolic link to a file outside, a symbolic link to a folder outside;
#     a missing file is exit 2 naming it; stdin input cannot have one (exit
#     3); a symbolic link that stays inside is followed.
# Part 2 needs ../shared: camelhead-assimp.glb made separate maps to the same
# TEXCOORD_0 bytes as the .glb, and its .gltf output (OUT.bin) maps again to
# the same. Without the shared meshes the script exits 77 after part 1.
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_test_init test_cli_gltf_separate
SEEDS="$ROOT/tests/fuzz/corpus/gltf"
TOGLTF="$ROOT/tools/glb_to_gltf.py"

# gq.py: reads .glb / .gltf with data:, BIN or relative file buffers.
cat >"$TMP/gq.py" <<'PY'
import base64, json, os, struct, sys, urllib.parse
def load(path):
    data = open(path, "rb").read()
    binc = None
    if data[:4] == b"glTF":
        jlen = struct.unpack("<I", data[12:16])[0]
        doc = json.loads(data[20:20 + jlen])
        if 28 + jlen <= len(data):
            blen = struct.unpack("<I", data[20 + jlen:24 + jlen])[0]
            binc = data[28 + jlen:28 + jlen + blen]
    else:
        doc = json.loads(data)
    bufs = []
    for b in doc.get("buffers", []):
        u = b.get("uri")
        if u is None:
            bufs.append(binc)
        elif u.startswith("data:"):
            bufs.append(base64.b64decode(u.split(",", 1)[1]))
        else:
            bufs.append(open(os.path.join(os.path.dirname(path), urllib.parse.unquote(u)), "rb").read())
    return doc, bufs
def accessor_bytes(doc, bufs, ai):
    a = doc["accessors"][ai]
    v = doc["bufferViews"][a["bufferView"]]
    n = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[a["type"]] * {5126: 4, 5125: 4, 5123: 2, 5121: 1}[a["componentType"]]
    stride = v.get("byteStride") or n
    o = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    b = bufs[v["buffer"]]
    return b"".join(b[o + k * stride:o + k * stride + n] for k in range(a["count"]))
def prim(doc):
    return doc["meshes"][0]["primitives"][0]
cmd, path = sys.argv[1], sys.argv[2]
doc, bufs = load(path)
if cmd == "uv":      # the mapped primitive's TEXCOORD_0 and POSITION bytes, hex
    p = prim(doc)["attributes"]
    print(accessor_bytes(doc, bufs, p["TEXCOORD_0"]).hex(), accessor_bytes(doc, bufs, p["POSITION"]).hex())
elif cmd == "buffers":  # "count uri byteLength-matches-data"
    b = doc["buffers"]
    print(len(b), b[0].get("uri", "<BIN>")[:5] if b[0].get("uri", "").startswith("data:") else b[0].get("uri", "<BIN>"),
          all(len(bufs[i]) >= x["byteLength"] for i, x in enumerate(b)))
elif cmd == "images":
    print(" ".join(i.get("uri", "<view>")[:21] for i in doc.get("images", [])))
elif cmd == "same-file":  # an image uri of OUT reaches the same file as IN's
    src_path, i = sys.argv[3], int(sys.argv[4])
    src, _ = load(src_path)
    a = os.path.join(os.path.dirname(os.path.abspath(path)), urllib.parse.unquote(doc["images"][i]["uri"]))
    b = os.path.join(os.path.dirname(os.path.abspath(src_path)), urllib.parse.unquote(src["images"][i]["uri"]))
    print("same" if os.path.realpath(a) == os.path.realpath(b) else f"{os.path.realpath(a)} != {os.path.realpath(b)}")
PY
gq() { python3 "$TMP/gq.py" "$@" 2>&1; }
# run ARGS...: the CLI; rc, $TMP/err
run() { "$CLI" "$@" --charts single >"$TMP/stdout" 2>"$TMP/err" </dev/null; rc=$?; }
msg() { head -c 300 "$TMP/err" | tr '\n' ' '; }

# ============================== part 1: the project's files =====================
IN="$TMP/in dir"
mkdir -p "$IN" "$TMP/out dir" "$TMP/outside"
cp "$SEEDS/textured.gltf" "$TMP/embedded.gltf"
python3 "$TOGLTF" "$SEEDS/textured.gltf" "$IN/tex.gltf" --bin "my mesh.bin"
check "glb_to_gltf.py wrote 'my mesh.bin' with uri my%20mesh.bin" \
    '[[ -f "$IN/my mesh.bin" ]] && grep -q "\"uri\": \"my%20mesh.bin\"" "$IN/tex.gltf"'

run "$TMP/embedded.gltf" "$TMP/ref.glb" -q
check "the embedded form maps (exit $rc)" '[[ $rc -eq 0 ]]'
ref_uv="$(gq uv "$TMP/ref.glb")"
run "$IN/tex.gltf" "$TMP/out dir/sep.glb" -q
check "the separate form maps (exit $rc: $(msg))" '[[ $rc -eq 0 ]]'
check "separate and embedded inputs give the same TEXCOORD_0 and POSITION bytes (.glb)" \
    '[[ -n "$ref_uv" && "$(gq uv "$TMP/out dir/sep.glb")" == "$ref_uv" ]]'
check "a GLB output writes no .bin" '[[ ! -e "$TMP/out dir/sep.bin" ]]'

run "$IN/tex.gltf" "$TMP/out dir/sep.gltf" -q
check ".gltf output (exit $rc: $(msg))" '[[ $rc -eq 0 && -f "$TMP/out dir/sep.gltf" ]]'
check ".gltf output writes OUT.bin beside it" '[[ -s "$TMP/out dir/sep.bin" ]]'
check ".gltf output: one buffer, uri sep.bin, byteLength within the file ($(gq buffers "$TMP/out dir/sep.gltf"))" \
    '[[ "$(gq buffers "$TMP/out dir/sep.gltf")" == "1 sep.bin True" ]]'
check "its byteLength is the .bin's size" \
    '[[ -s "$TMP/out dir/sep.bin" && "$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[\"buffers\"][0][\"byteLength\"])" "$TMP/out dir/sep.gltf")" == "$(stat -c %s "$TMP/out dir/sep.bin")" ]]'
check "the same UV bytes through OUT.bin" '[[ "$(gq uv "$TMP/out dir/sep.gltf")" == "$ref_uv" ]]'
check "the data: image is unchanged" \
    '[[ "$(gq images "$TMP/out dir/sep.gltf")" == "data:image/png;base64 ../in%20dir/tex.png" ]]'
check "the rewritten image URI reaches IN's tex.png from OUT's folder" \
    '[[ "$(gq same-file "$TMP/out dir/sep.gltf" "$IN/tex.gltf" 1)" == same ]]'
run "$TMP/out dir/sep.gltf" "$TMP/out dir/again.glb" -q
check "the .gltf + .bin output reads again with the CLI (exit $rc: $(msg))" '[[ $rc -eq 0 ]]'
check "... and maps to the same UVs" '[[ "$(gq uv "$TMP/out dir/again.glb")" == "$ref_uv" ]]'
run "$IN/tex.gltf" "$IN/beside.gltf" -q
check "an output beside the input keeps 'tex.png' as it is" \
    '[[ $rc -eq 0 && "$(gq images "$IN/beside.gltf")" == "data:image/png;base64 tex.png" ]]'
mkdir -p "$IN/deeper/x"
run "$IN/tex.gltf" "$IN/deeper/x/d.glb" -q
check "a GLB output two folders down: ../../tex.png, the same file (the data: image moved into BIN)" \
    '[[ $rc -eq 0 && "$(gq images "$IN/deeper/x/d.glb")" == "<view> ../../tex.png" &&
        "$(gq same-file "$IN/deeper/x/d.glb" "$IN/tex.gltf" 1)" == same ]]'

run "$IN/tex.gltf" "$TMP/out dir/emb.gltf" --embed -q
check "--embed: exit $rc, no emb.bin" '[[ $rc -eq 0 && ! -e "$TMP/out dir/emb.bin" ]]'
check "--embed: the buffer is a data: URI ($(gq buffers "$TMP/out dir/emb.gltf"))" \
    '[[ "$(gq buffers "$TMP/out dir/emb.gltf")" == "1 data: True" ]]'
check "--embed: the same UVs" '[[ "$(gq uv "$TMP/out dir/emb.gltf")" == "$ref_uv" ]]'
(cd "$TMP/out dir" && "$CLI" "$IN/tex.gltf" - --format gltf -q --charts single >stdout.gltf 2>/dev/null)
check "OUT '-' embeds: a data: buffer on stdout, no '-.bin'" \
    '[[ "$(gq buffers "$TMP/out dir/stdout.gltf")" == "1 data: True" && ! -e "$TMP/out dir/-.bin" ]]'
check "--help names --embed" '[[ "$("$CLI" --help)" == *"--embed "*"OUT.bin"* ]]'

# Refusals: the input's buffer uri replaced.
# refuse NAME URI CODE REGEX: tex.gltf with buffer 0 at URI must exit CODE,
# name the URI on stderr, match REGEX, and write nothing.
refuse() {
    local name="$1" uri="$2" code="$3" re="$4"
    python3 - "$IN/tex.gltf" "$IN/bad.gltf" "$uri" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
d["buffers"][0]["uri"] = sys.argv[3]
json.dump(d, open(sys.argv[2], "w"))
PY
    rm -f "$TMP/out dir/bad.glb"
    run "$IN/bad.gltf" "$TMP/out dir/bad.glb" -q
    check "$name: exit $code (got $rc: $(msg))" '[[ $rc -eq $code ]]'
    check "$name: the message names '$uri' and matches /$re/" 'grep -qF -- "$uri" "$TMP/err" && grep -Eq -- "$re" "$TMP/err"'
    check "$name: no output" '[[ ! -e "$TMP/out dir/bad.glb" ]]'
}
cp "$IN/my mesh.bin" "$TMP/outside/real.bin"
cp "$IN/my mesh.bin" "$TMP/parent.bin"
refuse "absolute path" "$TMP/outside/real.bin" 3 "absolute path"
refuse "file: URI" "file://$TMP/outside/real.bin" 3 "URI scheme \(file:\)"
refuse "http: URI" "http://127.0.0.1:9/real.bin" 3 "URI scheme \(http:\)"
refuse "../ leaving the folder" "../parent.bin" 3 "leaves the document's folder"
refuse "percent-encoded ../" "%2E%2E/parent.bin" 3 "leaves the document's folder"
ln -s "$TMP/outside/real.bin" "$IN/link.bin"
refuse "a symbolic link to a file outside" "link.bin" 3 "outside the input's folder"
ln -s "$TMP/outside" "$IN/sub"
refuse "a symbolic link to a folder outside" "sub/real.bin" 3 "outside the input's folder"
refuse "a missing file" "nope.bin" 2 "nope\.bin: No such file"
ln -s "my mesh.bin" "$IN/alias.bin"
python3 - "$IN/tex.gltf" "$IN/alias.gltf" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
d["buffers"][0]["uri"] = "alias.bin"
json.dump(d, open(sys.argv[2], "w"))
PY
run "$IN/alias.gltf" "$TMP/out dir/alias.glb" -q
check "a symbolic link inside the folder is followed (exit $rc: $(msg))" \
    '[[ $rc -eq 0 && "$(gq uv "$TMP/out dir/alias.glb")" == "$ref_uv" ]]'
"$CLI" - "$TMP/out dir/stdin.glb" -q --charts single <"$IN/tex.gltf" 2>"$TMP/err"
rc=$?
check "stdin input with an external buffer: exit 3, naming it, nothing read ($(msg))" \
    '[[ $rc -eq 3 ]] && grep -qF "my%20mesh.bin" "$TMP/err" && [[ ! -e "$TMP/out dir/stdin.glb" ]]'

# ============================== part 2: shared meshes ==========================
SHARED="${CM_SHARED_MESHES:-$ROOT/../shared/data/meshes}"
if [[ ! -f "$SHARED/camelhead-assimp.glb" ]]; then
    [[ $fails -eq 0 ]] || cli_test_finish
    echo "test_cli_gltf_separate: part 1 passed; $SHARED/camelhead-assimp.glb not found: part 2 skipped"
    exit 77
fi
mkdir -p "$TMP/camel"
python3 "$TOGLTF" "$SHARED/camelhead-assimp.glb" "$TMP/camel/camelhead.gltf"
run "$SHARED/camelhead-assimp.glb" "$TMP/camel-ref.glb" -q
camel_uv="$(gq uv "$TMP/camel-ref.glb")"
check "camelhead-assimp.glb maps (exit $rc)" '[[ $rc -eq 0 && ${#camel_uv} -gt 1000 ]]'
run "$TMP/camel/camelhead.gltf" "$TMP/camel-sep.glb" -q
check "camelhead as .gltf + camelhead.bin: the same TEXCOORD_0 and POSITION bytes as the .glb (exit $rc)" \
    '[[ $rc -eq 0 && "$(gq uv "$TMP/camel-sep.glb")" == "$camel_uv" ]]'
check "... and the same output bytes as the .glb" 'cmp -s "$TMP/camel-ref.glb" "$TMP/camel-sep.glb"'
run "$SHARED/camelhead-assimp.glb" "$TMP/camel/out.gltf" -q
check "camelhead .glb -> .gltf + out.bin (exit $rc)" '[[ $rc -eq 0 && -s "$TMP/camel/out.bin" && "$(gq uv "$TMP/camel/out.gltf")" == "$camel_uv" ]]'
run "$TMP/camel/out.gltf" "$TMP/camel-again.glb" -q
check "its output reads again and maps to the same UVs (exit $rc)" \
    '[[ $rc -eq 0 && "$(gq uv "$TMP/camel-again.glb")" == "$camel_uv" ]]'

cli_test_finish
