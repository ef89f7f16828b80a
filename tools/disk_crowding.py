#!/usr/bin/env python3
"""disk_crowding.py - how small the faces of a mesh's conformal disk map get,
estimated without the circle pattern (standard library only).

log|f| of the disk map f with f(c) = 0 is 2 pi G(c, .), G the Green's
function of the surface with Dirichlet boundary; on the mesh: A phi = -2 pi e_c
with the cotan Laplacian A (phi = 0 on the boundary), solved by conjugate
gradients. A face's size in the disk is about |f| |grad phi| h (h = sqrt of
its 3D area). Where that falls below ~2e-14 (the collapse bound of
core/disk/distortion.h for a face at the unit circle) no double-precision map
can resolve the face, whatever the method. The estimate has its own floor:
phi is accurate to ~1e-15 absolute, so sizes near it are noise, and faces
with all three vertices on the boundary read 0.

Usage: disk_crowding.py MESH.obj CENTRE_VERTEX [AXIS]
  Prints the size quantiles and the smallest size per slab of 5 % of the
  bounding box along AXIS (0, 1, 2 = x, y, z; default: the longest axis).
"""
import math
import sys


def load_obj(path):
    pos, tri = [], []
    with open(path) as fh:
        for line in fh:
            p = line.split()
            if not p:
                continue
            if p[0] == 'v':
                pos.append(tuple(float(x) for x in p[1:4]))
            elif p[0] == 'f':
                idx = [int(x.split('/')[0]) for x in p[1:]]
                idx = [i - 1 if i > 0 else len(pos) + i for i in idx]
                for k in range(1, len(idx) - 1):
                    tri.append((idx[0], idx[k], idx[k + 1]))
    return pos, tri


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    return math.sqrt(dot(a, a))


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    pos, tri = load_obj(sys.argv[1])
    centre = int(sys.argv[2])
    n = len(pos)
    weight, count = {}, {}
    for f in tri:
        for i in range(3):
            a, b = f[(i + 1) % 3], f[(i + 2) % 3]
            key = (min(a, b), max(a, b))
            count[key] = count.get(key, 0) + 1
            e1, e2 = sub(pos[a], pos[f[i]]), sub(pos[b], pos[f[i]])
            weight[key] = weight.get(key, 0.0) + 0.5 * dot(e1, e2) / norm(cross(e1, e2))
    boundary = set()
    for key, c in count.items():
        if c == 1:
            boundary.update(key)
    if centre in boundary or not 0 <= centre < n:
        sys.exit('disk_crowding: the centre must be an interior vertex')
    nbr = [[] for _ in range(n)]
    for (a, b), w in weight.items():
        nbr[a].append((b, w))
        nbr[b].append((a, w))
    free = [v for v in range(n) if v not in boundary and nbr[v]]

    def apply(x):
        return {v: sum(w * (x[v] - x.get(u, 0.0)) for u, w in nbr[v]) for v in free}

    x = {v: 0.0 for v in free}
    r = {v: 0.0 for v in free}
    r[centre] = -2 * math.pi
    p, rr = dict(r), sum(val * val for val in r.values())
    for it in range(20 * len(free)):
        ap = apply(p)
        alpha = rr / sum(p[v] * ap[v] for v in free)
        for v in free:
            x[v] += alpha * p[v]
            r[v] -= alpha * ap[v]
        rn = sum(val * val for val in r.values())
        if rn < 1e-32:
            break
        for v in free:
            p[v] = r[v] + rn / rr * p[v]
        rr = rn
    phi = [x.get(v, 0.0) for v in range(n)]
    sizes = []
    for f in tri:
        if centre in f:
            continue
        p0, p1, p2 = (pos[i] for i in f)
        a, b, c = (phi[i] for i in f)
        e1, e2 = sub(p1, p0), sub(p2, p0)
        nn = cross(e1, e2)
        a2 = dot(nn, nn)
        ce2, e1c = cross(nn, e2), cross(e1, nn)
        grad = tuple(((b - a) * ce2[k] + (c - a) * e1c[k]) / a2 for k in range(3))
        mid = tuple((p0[k] + p1[k] + p2[k]) / 3 for k in range(3))
        sizes.append((math.exp((a + b + c) / 3) * norm(grad) * math.sqrt(math.sqrt(a2) / 2), mid))
    lo = [min(q[k] for q in pos) for k in range(3)]
    hi = [max(q[k] for q in pos) for k in range(3)]
    axis = int(sys.argv[3]) if len(sys.argv) > 3 else max(range(3), key=lambda k: hi[k] - lo[k])
    s = sorted(t[0] for t in sizes)
    print('%s: %d faces, CG %d iterations; face size in the disk: min %.2e, 0.1%% %.2e, 1%% %.2e, '
          'median %.2e, max %.2e' % (sys.argv[1], len(tri), it + 1, s[0], s[len(s) // 1000],
                                     s[len(s) // 100], s[len(s) // 2], s[-1]))
    slabs = {}
    width = (hi[axis] - lo[axis]) / 20 or 1.0
    for size, mid in sizes:
        k = min(19, int((mid[axis] - lo[axis]) / width))
        slabs[k] = min(slabs.get(k, math.inf), size)
    print('smallest per slab along axis %d: ' % axis +
          ' '.join('%.3g:%.0e' % (lo[axis] + k * width, v) for k, v in sorted(slabs.items())))


if __name__ == '__main__':
    main()
