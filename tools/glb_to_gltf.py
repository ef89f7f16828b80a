#!/usr/bin/env python3
"""glb_to_gltf.py - a .glb (or a .gltf with data: URI buffers) as a .gltf
exported "separate": the JSON, and each buffer in a file beside it.

usage: glb_to_gltf.py IN OUT.gltf [--bin NAME]

Buffer 0 (the GLB's BIN chunk, or the first data: URI buffer) goes to NAME
(default: OUT's name with .gltf replaced by .bin) in OUT's folder; further
buffers to NAME's stem + "-1.bin", "-2.bin", ... Each buffer's uri is its
file name percent-encoded (RFC 3986: "my mesh.bin" -> "my%20mesh.bin"),
and its byteLength the file's size. Everything else of the document is kept
as it is (bufferViews, images, extensions). Only the python3 standard
library is used; the tests make their .gltf + .bin pairs with it.
"""
import base64, json, os, struct, sys, urllib.parse


def load(path):
    """(document, [bytes of each buffer]) of a .glb or an embedded .gltf."""
    data = open(path, "rb").read()
    if data[:4] == b"glTF":
        jlen, jtype = struct.unpack("<II", data[12:20])
        if jtype != 0x4E4F534A:
            sys.exit(f"{path}: the first GLB chunk is not JSON")
        doc = json.loads(data[20:20 + jlen])
        off, bin_chunk = 20 + jlen, None
        if off + 8 <= len(data):
            blen, btype = struct.unpack("<II", data[off:off + 8])
            if btype == 0x004E4942:
                bin_chunk = data[off + 8:off + 8 + blen]
    else:
        doc, bin_chunk = json.loads(data), None
    bufs = []
    for i, b in enumerate(doc.get("buffers", [])):
        uri = b.get("uri")
        if uri is None and i == 0 and bin_chunk is not None:
            bufs.append(bin_chunk[:b["byteLength"]])
        elif uri is not None and uri.startswith("data:") and ";base64," in uri:
            bufs.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            sys.exit(f"{path}: buffer {i} is neither the BIN chunk nor a base64 data: URI")
    return doc, bufs


def main():
    args = sys.argv[1:]
    if len(args) not in (2, 4) or (len(args) == 4 and args[2] != "--bin"):
        sys.exit(__doc__.split("\n\n")[1])
    src, out = args[0], args[1]
    stem = os.path.basename(out)
    if stem.lower().endswith(".gltf"):
        stem = stem[:-5]
    name = args[3] if len(args) == 4 else stem + ".bin"
    doc, bufs = load(src)
    folder = os.path.dirname(out) or "."
    for i, data in enumerate(bufs):
        fname = name if i == 0 else f"{os.path.splitext(name)[0]}-{i}.bin"
        with open(os.path.join(folder, fname), "wb") as f:
            f.write(data)
        doc["buffers"][i]["uri"] = urllib.parse.quote(fname, safe="")
        doc["buffers"][i]["byteLength"] = len(data)
    with open(out, "w") as f:
        json.dump(doc, f, indent=1)


if __name__ == "__main__":
    main()
