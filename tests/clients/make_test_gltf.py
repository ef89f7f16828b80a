#!/usr/bin/env python3
"""make_test_gltf.py - a glTF 2.0 document with everything a result must keep.

Usage: python3 make_test_gltf.py SAMPLE.obj OUT.gltf|OUT.glb

Why: the shared meshes have one primitive each and few of the parts that
the daemon must leave intact (the textured box is closed and refused). This
file, made from the project's own sample disk (tools/make_sample.c), has
  - a node tree: a root with translation, rotation and a non-uniform scale,
    a child given by a matrix, each with extras;
  - mesh 0 "marker": one two-triangle primitive with NORMAL, used by two
    nodes (the second a grandchild), with a material;
  - mesh 1 "sampled" with three primitives: 0 a quad with COLOR_0 (uint8,
    normalized) and 16-bit indices; 1 the sample disk with NORMAL, TANGENT,
    an existing TEXCOORD_0 (a planar projection) and a custom _WEIGHT
    attribute, 32-bit indices, positions and normals interleaved in one
    view (byteStride 24), and a textured material whose base colour and
    normal map read TEXCOORD_0; 2 LINES (mode 1) along some of the disk's
    edges, which is no triangle primitive and must be left alone;
  - an animation (translation of the marker), a sampler, a PNG image (a
    data: URI in .gltf, a bufferView in .glb), extras on the asset, the
    scene, a mesh, a primitive and a material.
So the document has three triangle primitives: a submission must name one (the spec's
"gltf": {"mesh": 1, "primitive": 1}) or get a 422 listing them.
Deterministic: the same OBJ gives the same bytes. Standard library only.
"""
import base64
import json
import math
import struct
import sys
import zlib


def read_obj(path):
    pos, tri = [], []
    for line in open(path):
        p = line.split()
        if not p:
            continue
        if p[0] == "v":
            pos.append(tuple(float(x) for x in p[1:4]))
        elif p[0] == "f":
            idx = [int(t.split("/")[0]) - 1 for t in p[1:]]
            for k in range(1, len(idx) - 1):
                tri.append((idx[0], idx[k], idx[k + 1]))
    if not pos or not tri:
        sys.exit(f"make_test_gltf: {path} has no vertices or no faces")
    return pos, tri


def png_2x2():
    """A 2x2 RGBA PNG (checker), written by hand: no imaging library."""
    raw = b"".join(b"\0" + row for row in (b"\xff\0\0\xff\0\0\xff\xff", b"\0\xff\0\xff\xff\xff\xff\xff"))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 2, 2, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def vertex_normals(pos, tri):
    n = [[0.0, 0.0, 0.0] for _ in pos]
    for a, b, c in tri:
        u = [pos[b][i] - pos[a][i] for i in range(3)]
        v = [pos[c][i] - pos[a][i] for i in range(3)]
        cr = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        for k in (a, b, c):
            for i in range(3):
                n[k][i] += cr[i]
    out = []
    for x in n:
        l = math.sqrt(sum(c * c for c in x)) or 1.0
        out.append(tuple(c / l for c in x))
    return out


class Builder:
    """One buffer, its views and accessors, 4-byte aligned."""

    def __init__(self):
        self.data = bytearray()
        self.views, self.accessors = [], []

    def view(self, blob, target=None, stride=None):
        while len(self.data) % 4:
            self.data += b"\0"
        v = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(blob)}
        if stride:
            v["byteStride"] = stride
        if target:
            v["target"] = target
        self.data += blob
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, view, ctype, count, typ, offset=0, normalized=False, minmax=None):
        a = {"bufferView": view, "componentType": ctype, "count": count, "type": typ}
        if offset:
            a["byteOffset"] = offset
        if normalized:
            a["normalized"] = True
        if minmax:
            a["min"], a["max"] = minmax
        self.accessors.append(a)
        return len(self.accessors) - 1

    def floats(self, rows, typ, target=34962, minmax=False):
        n = len(rows[0])
        blob = b"".join(struct.pack(f"<{n}f", *r) for r in rows)
        mm = None
        if minmax:
            # min/max of the values as stored (float32), as the spec wants
            st = [struct.unpack(f"<{n}f", struct.pack(f"<{n}f", *r)) for r in rows]
            mm = ([min(r[i] for r in st) for i in range(n)], [max(r[i] for r in st) for i in range(n)])
        return self.accessor(self.view(blob, target), 5126, len(rows), typ, minmax=mm)


def main():
    if len(sys.argv) != 3 or not sys.argv[2].endswith((".gltf", ".glb")):
        sys.exit("usage: make_test_gltf.py SAMPLE.obj OUT.gltf|OUT.glb")
    pos, tri = read_obj(sys.argv[1])
    b = Builder()

    # mesh 0: a two-triangle square with normals
    sq = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    m0_pos = b.floats(sq, "VEC3", minmax=True)
    m0_nrm = b.floats([(0, 0, 1)] * 4, "VEC3")
    m0_idx = b.accessor(b.view(struct.pack("<6H", 0, 1, 2, 0, 2, 3), 34963), 5123, 6, "SCALAR")

    # mesh 1 primitive 0: a quad with 8-bit normalized colours, 16-bit indices
    q = [(2, 0, 0), (3, 0, 0), (3, 1, 0.5), (2, 1, 0.5)]
    p0_pos = b.floats(q, "VEC3", minmax=True)
    cols = bytes([255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255])
    p0_col = b.accessor(b.view(cols, 34962), 5121, 4, "VEC4", normalized=True)
    p0_idx = b.accessor(b.view(struct.pack("<6H", 0, 1, 2, 0, 2, 3), 34963), 5123, 6, "SCALAR")

    # mesh 1 primitive 1: the sample disk; positions and normals interleaved
    nrm = vertex_normals(pos, tri)
    inter = b"".join(struct.pack("<6f", *p, *n) for p, n in zip(pos, nrm))
    iv = b.view(inter, 34962, stride=24)
    st = [struct.unpack("<3f", struct.pack("<3f", *p)) for p in pos]
    mm = ([min(r[i] for r in st) for i in range(3)], [max(r[i] for r in st) for i in range(3)])
    p1_pos = b.accessor(iv, 5126, len(pos), "VEC3", minmax=mm)
    p1_nrm = b.accessor(iv, 5126, len(pos), "VEC3", offset=12)
    tang = []
    for n in nrm:  # a unit tangent orthogonal to the normal, handedness +1
        t = (n[2], 0.0, -n[0]) if abs(n[1]) < 0.9 else (1.0, 0.0, 0.0)
        d = sum(t[i] * n[i] for i in range(3))
        t = [t[i] - d * n[i] for i in range(3)]
        l = math.sqrt(sum(c * c for c in t))
        tang.append((t[0] / l, t[1] / l, t[2] / l, 1.0))
    p1_tan = b.floats(tang, "VEC4")
    lo = [min(p[i] for p in pos) for i in range(2)]
    hi = [max(p[i] for p in pos) for i in range(2)]
    old_uv = [((p[0] - lo[0]) / (hi[0] - lo[0]), (p[1] - lo[1]) / (hi[1] - lo[1])) for p in pos]
    p1_uv = b.floats(old_uv, "VEC2")
    p1_w = b.floats([(float(i % 7),) for i in range(len(pos))], "SCALAR")
    p1_idx = b.accessor(b.view(b"".join(struct.pack("<3I", *t) for t in tri), 34963), 5125, 3 * len(tri), "SCALAR")

    # mesh 1 primitive 2: lines along the first ring's edges
    lines = [(t[0], t[1]) for t in tri[:12]]
    p2_idx = b.accessor(b.view(b"".join(struct.pack("<2H", *e) for e in lines), 34963), 5123, 2 * len(lines), "SCALAR")

    # animation: the marker moves up and back
    times = b.accessor(b.view(struct.pack("<3f", 0, 1, 2)), 5126, 3, "SCALAR", minmax=([0], [2]))
    moves = b.accessor(b.view(struct.pack("<9f", 0, 0, 0, 0, 0.5, 0, 0, 0, 0)), 5126, 3, "VEC3")

    png = png_2x2()
    out = sys.argv[2]
    if out.endswith(".glb"):  # a GLB keeps its image in the BIN chunk (a data: URI there is a warning)
        image = {"name": "checker.png", "bufferView": b.view(png), "mimeType": "image/png"}
    else:
        image = {"name": "checker.png", "uri": "data:image/png;base64," + base64.b64encode(png).decode()}
    doc = {
        "asset": {"version": "2.0", "generator": "circlemap tests/clients/make_test_gltf.py",
                  "extras": {"made_for": "circlemapd client checks"}},
        "scene": 0,
        "scenes": [{"name": "scene", "nodes": [0], "extras": {"scene_note": 1}}],
        "nodes": [
            {"name": "root", "children": [1, 2], "translation": [0.5, -1, 2],
             "rotation": [0, 0.38268343236, 0, 0.92387953251], "scale": [1, 2, 0.5],
             "extras": {"role": "root"}},
            {"name": "disk", "mesh": 1,
             "matrix": [1, 0, 0, 0, 0, 0, -1, 0, 0, 1, 0, 0, 0, 0, 3, 1], "extras": {"role": "disk"}},
            {"name": "marker", "mesh": 0, "translation": [-2, 0, 0], "children": [3]},
            {"name": "marker-copy", "mesh": 0, "scale": [0.5, 0.5, 0.5], "translation": [0, 0, 1]},
        ],
        "meshes": [
            {"name": "marker", "primitives": [
                {"attributes": {"POSITION": m0_pos, "NORMAL": m0_nrm}, "indices": m0_idx, "material": 0}]},
            {"name": "sampled", "extras": {"source": "make_sample"}, "primitives": [
                {"attributes": {"POSITION": p0_pos, "COLOR_0": p0_col}, "indices": p0_idx, "material": 0},
                {"attributes": {"POSITION": p1_pos, "NORMAL": p1_nrm, "TANGENT": p1_tan,
                                "TEXCOORD_0": p1_uv, "_WEIGHT": p1_w},
                 "indices": p1_idx, "material": 1, "mode": 4, "extras": {"mapped": "here"}},
                {"attributes": {"POSITION": p1_pos}, "indices": p2_idx, "mode": 1},
            ]},
        ],
        "materials": [
            {"name": "plain", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.6, 0.2, 1],
                                                       "metallicFactor": 0, "roughnessFactor": 0.7}},
            {"name": "checker", "extras": {"look": "checker"}, "doubleSided": True,
             "pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 0},
                                      "metallicFactor": 0.1},
             "normalTexture": {"index": 0, "texCoord": 0, "scale": 0.5}},
        ],
        "textures": [{"name": "checker", "sampler": 0, "source": 0}],
        "samplers": [{"magFilter": 9728, "minFilter": 9728, "wrapS": 33071, "wrapT": 33071}],
        "images": [image],
        "animations": [{"name": "bob", "samplers": [{"input": times, "output": moves, "interpolation": "LINEAR"}],
                        "channels": [{"sampler": 0, "target": {"node": 2, "path": "translation"}}]}],
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{"byteLength": len(b.data)}],
    }
    if out.endswith(".glb"):
        js = json.dumps(doc, separators=(",", ":")).encode()
        js += b" " * ((4 - len(js) % 4) % 4)
        bb = bytes(b.data) + b"\0" * ((4 - len(b.data) % 4) % 4)
        doc_len = 12 + 8 + len(js) + 8 + len(bb)
        with open(out, "wb") as f:
            f.write(struct.pack("<4sII", b"glTF", 2, doc_len))
            f.write(struct.pack("<I4s", len(js), b"JSON") + js)
            f.write(struct.pack("<I4s", len(bb), b"BIN\0") + bb)
    else:
        doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(bytes(b.data)).decode()
        with open(out, "w") as f:
            json.dump(doc, f, indent=1)
    print(f"make_test_gltf: wrote {out} ({len(pos)} disk vertices, {len(tri)} disk triangles)")


main()
