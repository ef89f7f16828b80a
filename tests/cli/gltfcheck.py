"""Read a .glb/.gltf (GLB chunks or base64 data: URI buffers) and check the
UVs the CLI added. Prints one problem a line, nothing when all is well.

usage: gltfcheck.py OUT IN [--mesh M] [--primitive P] [--seam-equal]
  OUT, IN        the CLI's output and its input (for what must be kept)
  --mesh/--primitive  the primitive that must have TEXCOORD_0 (default 0 0);
                 no other primitive may gain one
  --seam-equal   vertices with equal positions must have equal UVs

As a module (tests/cli/test_cli_float32.sh): load(path) -> (doc, buffers,
problems) and read_accessor(doc, buffers, index) -> a tuple per element.
"""
import base64, json, math, struct, sys

def load(path):
    data = open(path, "rb").read()
    problems = []
    bin_chunk = None
    if data[:4] == b"glTF":
        if len(data) < 20:
            raise ValueError("GLB shorter than its header")
        version, total = struct.unpack("<II", data[4:12])
        if version != 2:
            problems.append(f"GLB version {version}, expected 2")
        if total != len(data):
            problems.append(f"GLB header says {total} bytes, the file has {len(data)}")
        jlen, jtype = struct.unpack("<II", data[12:20])
        if jtype != 0x4E4F534A:
            problems.append("first GLB chunk is not JSON")
        doc = json.loads(data[20:20 + jlen])
        off = 20 + jlen
        if off + 8 <= len(data):
            blen, btype = struct.unpack("<II", data[off:off + 8])
            if btype != 0x004E4942:
                problems.append("second GLB chunk is not BIN")
            bin_chunk = data[off + 8:off + 8 + blen]
    else:
        doc = json.loads(data)
    buffers = []
    for i, b in enumerate(doc.get("buffers", [])):
        uri = b.get("uri")
        if uri is None:
            buffers.append(bin_chunk or b"")
        elif uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            problems.append(f"buffer {i} has a non-data: URI {uri[:40]}")
            buffers.append(b"")
        if len(buffers[-1]) < b.get("byteLength", 0):
            problems.append(f"buffer {i} holds {len(buffers[-1])} bytes, byteLength {b['byteLength']}")
    return doc, buffers, problems

COMP = {5126: ("f", 4), 5125: ("I", 4), 5123: ("H", 2), 5121: ("B", 1)}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}

def read_accessor(doc, buffers, index):
    acc = doc["accessors"][index]
    fmt, size = COMP[acc["componentType"]]
    n = NCOMP[acc["type"]]
    view = doc["bufferViews"][acc["bufferView"]]
    stride = view.get("byteStride") or size * n
    base = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    buf = buffers[view["buffer"]]
    out = []
    for k in range(acc["count"]):
        o = base + k * stride
        if o + size * n > len(buf):
            raise ValueError(f"accessor {index} element {k} runs past its buffer")
        out.append(struct.unpack_from("<" + fmt * n, buf, o))
    return out

def main():
    args = sys.argv[1:]
    out_path, in_path = args[0], args[1]
    mesh = int(args[args.index("--mesh") + 1]) if "--mesh" in args else 0
    prim = int(args[args.index("--primitive") + 1]) if "--primitive" in args else 0
    seam_equal = "--seam-equal" in args
    try:
        doc, buffers, problems = load(out_path)
        src, _, _ = load(in_path)
    except Exception as e:  # a file that cannot be read is the finding
        print(f"cannot read the output as glTF: {e}")
        return
    for p in problems:
        print(p)
    for key in ("nodes", "scenes", "scene", "asset"):
        if key in src and doc.get(key) != src[key]:
            print(f"'{key}' changed: {json.dumps(src[key])[:200]} -> {json.dumps(doc.get(key))[:200]}")
    if len(doc.get("materials", [])) < len(src.get("materials", [])):
        print("materials were dropped")
    for mi, m in enumerate(src.get("meshes", [])):
        for pi, p in enumerate(m["primitives"]):
            got = doc["meshes"][mi]["primitives"][pi]
            for name in p["attributes"]:
                if name not in got["attributes"]:
                    print(f"mesh {mi} primitive {pi} lost attribute {name}")
            if p.get("material") is not None and got.get("material") is None:
                print(f"mesh {mi} primitive {pi} lost its material")
            if (mi, pi) != (mesh, prim) and "TEXCOORD_0" in got["attributes"] \
                    and "TEXCOORD_0" not in p["attributes"]:
                print(f"mesh {mi} primitive {pi} gained TEXCOORD_0 but was not the one mapped")
    target = doc["meshes"][mesh]["primitives"][prim]
    attrs = target["attributes"]
    if "TEXCOORD_0" not in attrs:
        print(f"mesh {mesh} primitive {prim} has no TEXCOORD_0 (attributes: {sorted(attrs)})")
        return
    acc = doc["accessors"][attrs["TEXCOORD_0"]]
    npos = doc["accessors"][attrs["POSITION"]]["count"]
    if acc["componentType"] != 5126 or acc["type"] != "VEC2":
        print(f"TEXCOORD_0 is componentType {acc['componentType']} {acc['type']}, expected 5126 VEC2")
        return
    if acc["count"] != npos:
        print(f"TEXCOORD_0 has {acc['count']} elements, POSITION {npos}")
    try:
        uv = read_accessor(doc, buffers, attrs["TEXCOORD_0"])
        pos = read_accessor(doc, buffers, attrs["POSITION"])
    except Exception as e:
        print(f"cannot read the accessors: {e}")
        return
    nonfinite = sum(1 for t in uv if not all(math.isfinite(c) for c in t))
    if nonfinite:
        print(f"{nonfinite} TEXCOORD_0 values are not finite")
    if len(set(uv)) < 2:
        print("every TEXCOORD_0 value is the same point")
    if seam_equal:
        first = {}
        differ = 0
        for k, p in enumerate(pos):
            j = first.setdefault(p, k)
            if uv[j] != uv[k]:
                differ += 1
        if differ:
            print(f"{differ} vertices have the position of an earlier vertex but another UV (not welded)")

if __name__ == "__main__":
    main()
