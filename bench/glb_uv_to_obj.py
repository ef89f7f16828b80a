"""Write the first primitive of a GLB/glTF with TEXCOORD_0 as an OBJ with vt,
welding vertices with identical positions into one v (so that a peer's split
seam vertices read as seams, not as boundary), for tests/cli/uvcheck.py.

usage: glb_uv_to_obj.py IN.glb OUT.obj [--all-primitives] [--mesh M]

--all-primitives: every TRIANGLES primitive with a TEXCOORD_0, in mesh and
primitive order (their local positions, not transformed by any node);
--mesh M: only those of mesh M.
"""
import os, sys
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "cli"))
import gltfcheck


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    doc, bufs, probs = gltfcheck.load(sys.argv[1])
    if probs:
        print("\n".join(probs), file=sys.stderr)
        return 1
    only = int(sys.argv[sys.argv.index("--mesh") + 1]) if "--mesh" in sys.argv else None
    prims = [p for mi, m in enumerate(doc.get("meshes", [])) for p in m["primitives"] if only in (None, mi)]
    if "--all-primitives" not in sys.argv:
        prims = prims[:1]
    else:  # the triangle primitives with UVs (points and lines are not charts)
        prims = [p for p in prims if p.get("mode", 4) == 4 and "TEXCOORD_0" in p["attributes"]]
    vid, vs, vts, faces = {}, [], [], []
    for p in prims:
        pos = gltfcheck.read_accessor(doc, bufs, p["attributes"]["POSITION"])
        uv = gltfcheck.read_accessor(doc, bufs, p["attributes"]["TEXCOORD_0"])
        idx = gltfcheck.read_accessor(doc, bufs, p["indices"]) if "indices" in p else [[i] for i in range(len(pos))]
        idx = [i[0] if isinstance(i, (list, tuple)) else i for i in idx]
        base_t = len(vts)
        local = []
        for k, q in enumerate(pos):
            key = tuple(q)
            if key not in vid:
                vid[key] = len(vs)
                vs.append(key)
            local.append(vid[key])
            vts.append(tuple(uv[k]))
        for t in range(0, len(idx) - 2, 3):
            faces.append(tuple((local[idx[t + j]], base_t + idx[t + j]) for j in range(3)))
    with open(sys.argv[2], "w") as f:
        for v in vs:
            f.write("v %.17g %.17g %.17g\n" % v)
        for t in vts:
            f.write("vt %.17g %.17g\n" % t)
        for fc in faces:
            f.write("f " + " ".join("%d/%d" % (a + 1, b + 1) for a, b in fc) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
