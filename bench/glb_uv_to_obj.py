"""Write the first primitive of a GLB/glTF with TEXCOORD_0 as an OBJ with vt,
welding vertices with identical positions into one v (so that a peer's split
seam vertices read as seams, not as boundary), for tests/cli/uvcheck.py.

usage: glb_uv_to_obj.py IN.glb OUT.obj [--all-primitives]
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
    prims = [p for m in doc.get("meshes", []) for p in m["primitives"]]
    if "--all-primitives" not in sys.argv:
        prims = prims[:1]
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
