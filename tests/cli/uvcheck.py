"""Check the UV map in an OBJ written by circlemap, independently of the C code.

usage: uvcheck.py OUT.obj [--json] [--require-bounds] [--max-seam R]
                   [--padding P [--resolution N] [--min-efficiency E]]

Reads v, vt and f v/vt (or v/vt/vn) lines and reports, over the faces with
a positive 3D area:
  flipped         faces whose UV triangle is clockwise or degenerate (exact)
  overlaps        pairs of UV triangles whose interiors intersect (exact,
                  with a uniform grid for the candidates; triangles that share
                  a UV vertex index touch there and are tested on the rest)
  qc_mean, qc_p99 quasi-conformal distortion sigma_max/sigma_min of each
                  face's affine map, area-weighted mean and 99th percentile
  area_p1         1st percentile (3D-area weighted) of log2 of the face's
                  share of the UV area over its share of the 3D area
  seam_ratio      3D length of the interior edges whose two faces use
                  different vt on an endpoint, over sqrt(3D area)
  charts          edge-connected groups of faces in UV (shared vt pairs)
  mirrored        charts whose signed UV area is negative (turned over)
  efficiency      UV area over the pages' area (page p is [p, p+1] x [0,1])
  gap_texels      smallest distance between the outlines (vt edges of one
                  face) of two charts, in texels of --resolution (default
                  1024), exact up to 8 texels (larger gaps print as 8)
  border_texels   smallest distance from a vt to its page's border, texels
The orientation test is exact: float determinants are accepted only when
their magnitude exceeds a bound on their rounding error, otherwise they are
recomputed with fractions.Fraction. --require-bounds exits 1 unless flipped
and overlaps are 0, qc_mean <= 1.05, qc_p99 <= 1.3 and area_p1 >= -2, and
seam_ratio <= R (default 8, the charts issue's goal); with --padding P
also mirrored 0, every vt inside its page, gap_texels and border_texels
>= P and efficiency >= E (default 0).
"""
import json, math, sys
from fractions import Fraction


def read_obj(path):
    pos, uv, faces = [], [], []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                pos.append(tuple(float(x) for x in line.split()[1:4]))
            elif line.startswith("vt "):
                uv.append(tuple(float(x) for x in line.split()[1:3]))
            elif line.startswith("f "):
                corners = []
                for c in line.split()[1:]:
                    parts = c.split("/")
                    v = int(parts[0])
                    t = int(parts[1]) if len(parts) > 1 and parts[1] else 0
                    v = v - 1 if v > 0 else len(pos) + v
                    t = t - 1 if t > 0 else len(uv) + t
                    corners.append((v, t))
                for k in range(1, len(corners) - 1):
                    faces.append((corners[0], corners[k], corners[k + 1]))
    return pos, uv, faces


def orient(a, b, c):
    """Sign of the 2D determinant (b-a) x (c-a), exactly."""
    d1 = (b[0] - a[0]) * (c[1] - a[1])
    d2 = (b[1] - a[1]) * (c[0] - a[0])
    det = d1 - d2
    bound = 1e-15 * (abs(d1) + abs(d2)) + 1e-300
    if abs(det) > bound:
        return 1 if det > 0 else -1
    fa = [Fraction(x) for x in a]
    fb = [Fraction(x) for x in b]
    fc = [Fraction(x) for x in c]
    e = (fb[0] - fa[0]) * (fc[1] - fa[1]) - (fb[1] - fa[1]) * (fc[0] - fa[0])
    return (e > 0) - (e < 0)


def seg_cross(p, q, r, s):
    """Open segments pq and rs cross at one interior point of both."""
    o1, o2 = orient(p, q, r), orient(p, q, s)
    o3, o4 = orient(r, s, p), orient(r, s, q)
    return o1 * o2 < 0 and o3 * o4 < 0


def strictly_inside(p, tri):
    a, b, c = tri
    return orient(a, b, p) > 0 and orient(b, c, p) > 0 and orient(c, a, p) > 0


def interiors_overlap(ti, tj, ui, uj):
    """ti, tj: vt index triples (counter-clockwise, non-degenerate)."""
    A = [ui[k] for k in range(3)]
    B = [uj[k] for k in range(3)]
    shared = set(ti) & set(tj)
    if len(shared) == 3:
        return True
    for i in range(3):
        for j in range(3):
            ea = (ti[i], ti[(i + 1) % 3])
            eb = (tj[j], tj[(j + 1) % 3])
            if set(ea) & set(eb):
                continue
            if seg_cross(A[i], A[(i + 1) % 3], B[j], B[(j + 1) % 3]):
                return True
    for k in range(3):
        if tj[k] not in ti and strictly_inside(B[k], A):
            return True
        if ti[k] not in tj and strictly_inside(A[k], B):
            return True
    if len(shared) == 2:
        # a shared edge: overlap iff the two other corners lie on the same side
        a, b = [x for x in ti if x in shared]
        oa = [x for x in ti if x not in shared][0]
        ob = [x for x in tj if x not in shared][0]
        pa, pb = ui[ti.index(a)], ui[ti.index(b)]
        s1 = orient(pa, pb, ui[ti.index(oa)])
        s2 = orient(pa, pb, uj[tj.index(ob)])
        return s1 * s2 > 0
    if len(shared) == 1:
        # a shared corner: overlap iff the wedges at that corner intersect
        s = shared.pop()
        ia, ja = ti.index(s), tj.index(s)
        p = ui[ia]
        a1, a2 = ui[(ia + 1) % 3], ui[(ia + 2) % 3]
        b1, b2 = uj[(ja + 1) % 3], uj[(ja + 2) % 3]
        def in_wedge(x, w1, w2):
            return orient(p, w1, x) > 0 and orient(p, x, w2) > 0
        if in_wedge(b1, a1, a2) or in_wedge(b2, a1, a2) or in_wedge(a1, b1, b2) or in_wedge(a2, b1, b2):
            return True
        if orient(p, a1, b1) == 0 and orient(p, a2, b2) == 0 and \
           (a1[0] - p[0]) * (b1[0] - p[0]) + (a1[1] - p[1]) * (b1[1] - p[1]) > 0:
            return True
    return False


def check(path):
    pos, uv, faces = read_obj(path)
    area3 = []
    for (a, _), (b, _), (c, _) in faces:
        pa, pb, pc = pos[a], pos[b], pos[c]
        u = [pb[i] - pa[i] for i in range(3)]
        v = [pc[i] - pa[i] for i in range(3)]
        cr = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        area3.append(0.5 * math.sqrt(sum(x * x for x in cr)))
    tot3 = sum(area3)
    flipped = 0
    good = []
    qcs, logs = [], []
    areauv = []
    for k, f in enumerate(faces):
        t = [uv[c[1]] for c in f]
        s = orient(t[0], t[1], t[2])
        a2 = (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[1][1] - t[0][1]) * (t[2][0] - t[0][0])
        areauv.append(0.5 * a2)
        if area3[k] <= 0:
            continue
        if s <= 0:
            flipped += 1
            continue
        good.append(k)
    totuv = sum(areauv[k] for k in good) or 1.0
    for k in good:
        f = faces[k]
        P = [pos[c[0]] for c in f]
        T = [uv[c[1]] for c in f]
        # 3D triangle in a local orthonormal frame
        e1 = [P[1][i] - P[0][i] for i in range(3)]
        e2 = [P[2][i] - P[0][i] for i in range(3)]
        l1 = math.sqrt(sum(x * x for x in e1))
        x2 = sum(e1[i] * e2[i] for i in range(3)) / l1
        y2 = 2 * area3[k] / l1
        # J maps (l1,0),(x2,y2) to the UV edges
        du1 = (T[1][0] - T[0][0], T[1][1] - T[0][1])
        du2 = (T[2][0] - T[0][0], T[2][1] - T[0][1])
        a = du1[0] / l1
        c = du1[1] / l1
        b = (du2[0] - a * x2) / y2
        d = (du2[1] - c * x2) / y2
        s1 = a * a + b * b + c * c + d * d
        det = abs(a * d - b * c)
        disc = math.sqrt(max(s1 * s1 - 4 * det * det, 0.0))
        smax = math.sqrt((s1 + disc) / 2)
        smin = det / smax if smax > 0 else 0
        qcs.append((smax / smin if smin > 0 else float("inf"), area3[k]))
        r = (areauv[k] / totuv) / (area3[k] / tot3)
        logs.append((math.log2(r) if r > 0 else -60.0, area3[k]))

    def wpct(vals, p):
        vals = sorted(vals)
        tot = sum(w for _, w in vals)
        acc = 0.0
        for x, w in vals:
            acc += w
            if acc >= p / 100.0 * tot:
                return x
        return vals[-1][0] if vals else 0.0

    wsum = sum(w for _, w in qcs) or 1.0
    qc_mean = sum(q * w for q, w in qcs) / wsum
    # seams: interior edges whose two faces disagree on vt at an endpoint
    edge_faces = {}
    for k, f in enumerate(faces):
        for i in range(3):
            a, b = f[i], f[(i + 1) % 3]
            key = (min(a[0], b[0]), max(a[0], b[0]))
            edge_faces.setdefault(key, []).append({a[0]: a[1], b[0]: b[1]})
    seam = 0.0
    for (a, b), lst in edge_faces.items():
        if len(lst) < 2:
            continue
        if any(m != lst[0] for m in lst[1:]):
            seam += math.dist(pos[a], pos[b])
    # charts: faces joined by shared vt edges
    parent = list(range(len(faces)))
    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x
    vt_edge = {}
    for k, f in enumerate(faces):
        for i in range(3):
            a, b = f[i][1], f[(i + 1) % 3][1]
            key = (min(a, b), max(a, b))
            if key in vt_edge:
                parent[find(k)] = find(vt_edge[key])
            else:
                vt_edge[key] = k
    charts = len({find(k) for k in range(len(faces))})
    # overlaps on a grid
    overlaps = 0
    if good:
        xs = [uv[c[1]][0] for k in good for c in faces[k]]
        ys = [uv[c[1]][1] for k in good for c in faces[k]]
        x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
        n = max(1, int(math.sqrt(len(good))))
        w = (x1 - x0) / n or 1.0
        h = (y1 - y0) / n or 1.0
        grid = {}
        for k in good:
            t = [uv[c[1]] for c in faces[k]]
            i0 = int((min(p[0] for p in t) - x0) / w)
            i1 = int((max(p[0] for p in t) - x0) / w)
            j0 = int((min(p[1] for p in t) - y0) / h)
            j1 = int((max(p[1] for p in t) - y0) / h)
            for i in range(i0, min(i1, n) + 1):
                for j in range(j0, min(j1, n) + 1):
                    grid.setdefault((i, j), []).append(k)
        seen = set()
        def bbox(k):
            t = [uv[c[1]] for c in faces[k]]
            return (min(p[0] for p in t), max(p[0] for p in t), min(p[1] for p in t), max(p[1] for p in t))
        boxes = {k: bbox(k) for k in good}
        for cell in grid.values():
            for ii in range(len(cell)):
                for jj in range(ii + 1, len(cell)):
                    p, q = cell[ii], cell[jj]
                    key = (p, q) if p < q else (q, p)
                    if key in seen:
                        continue
                    seen.add(key)
                    bp, bq = boxes[p], boxes[q]
                    if bp[1] < bq[0] or bq[1] < bp[0] or bp[3] < bq[2] or bq[3] < bp[2]:
                        continue
                    ti = tuple(c[1] for c in faces[p])
                    tj = tuple(c[1] for c in faces[q])
                    if interiors_overlap(ti, tj, [uv[x] for x in ti], [uv[x] for x in tj]):
                        overlaps += 1
    pack = packing(uv, faces, area3, find)
    return {
        "faces": len(faces), "charts": charts, **pack, "flipped": flipped, "overlaps": overlaps,
        "qc_mean": qc_mean, "qc_p99": wpct(qcs, 99) if qcs else 1.0,
        "area_p1": wpct(logs, 1) if logs else 0.0,
        "seam_ratio": seam / math.sqrt(tot3) if tot3 > 0 else 0.0,
    }


def seg_dist(p, q, r, s):
    if seg_cross(p, q, r, s):
        return 0.0
    def ps(x, a, b):
        dx, dy = b[0] - a[0], b[1] - a[1]
        l2 = dx * dx + dy * dy
        t = 0.0 if l2 == 0 else max(0.0, min(1.0, ((x[0] - a[0]) * dx + (x[1] - a[1]) * dy) / l2))
        return math.hypot(x[0] - a[0] - t * dx, x[1] - a[1] - t * dy)
    return min(ps(p, r, s), ps(q, r, s), ps(r, p, q), ps(s, p, q))


RES = [1024]


def packing(uv, faces, area3, find):
    res = RES[0]
    signed = {}
    tot = 0.0
    for k, f in enumerate(faces):
        t = [uv[c[1]] for c in f]
        a2 = (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[1][1] - t[0][1]) * (t[2][0] - t[0][0])
        signed[find(k)] = signed.get(find(k), 0.0) + 0.5 * a2
        tot += abs(0.5 * a2)
    mirrored = sum(1 for a in signed.values() if a < 0)
    used = sorted({c[1] for f in faces for c in f})
    pages = (int(math.floor(max(uv[t][0] for t in used))) + 1) if used else 1
    inside = all(0 <= uv[t][1] <= 1 and 0 <= uv[t][0] <= pages for t in used)
    border = min((min(uv[t][0] - math.floor(uv[t][0]), uv[t][1],
                      1 - (uv[t][0] - math.floor(uv[t][0])), 1 - uv[t][1]) for t in used),
                 default=0.0) * res
    # outline segments: vt edges used by one face
    count = {}
    for k, f in enumerate(faces):
        for i in range(3):
            a, b = f[i][1], f[(i + 1) % 3][1]
            key = (min(a, b), max(a, b))
            if key in count:
                count[key][0] += 1
            else:
                count[key] = [1, find(k)]
    segs = [(uv[a], uv[b], c[1]) for (a, b), c in count.items() if c[0] % 2 == 1 and a != b]
    horizon = 8.0 / res
    grid = {}
    for i, (p, q, ch) in enumerate(segs):
        x0 = int(math.floor((min(p[0], q[0]) - horizon / 2) / horizon))
        x1 = int(math.floor((max(p[0], q[0]) + horizon / 2) / horizon))
        y0 = int(math.floor((min(p[1], q[1]) - horizon / 2) / horizon))
        y1 = int(math.floor((max(p[1], q[1]) + horizon / 2) / horizon))
        for gx in range(x0, x1 + 1):
            for gy in range(y0, y1 + 1):
                grid.setdefault((gx, gy), []).append(i)
    gap = horizon
    for cell in grid.values():
        for ii in range(len(cell)):
            for jj in range(ii + 1, len(cell)):
                a, b = segs[cell[ii]], segs[cell[jj]]
                if a[2] == b[2]:
                    continue
                gap = min(gap, seg_dist(a[0], a[1], b[0], b[1]))
    return {"mirrored": mirrored, "pages": pages, "inside": inside,
            "efficiency": tot / pages, "gap_texels": gap * res, "border_texels": border}


def main():
    args = sys.argv[1:]
    if not args:
        print(__doc__)
        return 2
    if "--resolution" in args:
        RES[0] = int(args[args.index("--resolution") + 1])
    r = check(args[0])
    if "--json" in args:
        print(json.dumps(r))
    else:
        print(" ".join("%s=%s" % (k, ("%.4g" % v) if isinstance(v, float) else v) for k, v in r.items()))
    max_seam = float(args[args.index("--max-seam") + 1]) if "--max-seam" in args else 8.0
    if "--require-bounds" in args:
        ok = (r["flipped"] == 0 and r["overlaps"] == 0 and r["qc_mean"] <= 1.05 and
              r["qc_p99"] <= 1.3 and r["area_p1"] >= -2 and r["seam_ratio"] <= max_seam)
        if "--padding" in args:
            pad = float(args[args.index("--padding") + 1])
            eff = float(args[args.index("--min-efficiency") + 1]) if "--min-efficiency" in args else 0.0
            ok = ok and (r["mirrored"] == 0 and r["inside"] and r["gap_texels"] >= pad and
                         r["border_texels"] >= pad and r["efficiency"] >= eff)
        return 0 if ok else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
