#!/usr/bin/env python3
"""tangents_refpairs.py - which edges the MikkTSpace reference pairs
differently from core/io/tangents.c, for test_tangents_reference.sh.

Usage: tangents_refpairs.py IN.bin   (the corner file of tangents_dump write)
Prints the positions ("x y z", one per line) of both ends of every edge
whose neighbour pairing differs; nothing when none does.

Why: the reference (mikktspace.c, and the Rust port inside npm mikktspace)
builds triangle neighbours by sorting edges on (lower welded vertex, higher
welded vertex, triangle), in three quicksort passes where the second and
third sort each run when the key changes, so the last run is never sorted.
Edges there can pair with a later triangle, or not at all, where a sorted
list pairs the first compatible triangles (as tangents.c does). Which edges
fall in that run depends on the reference's welded vertex numbers (a corner
number face*4 + corner, chosen by its position grid), so this script models
exactly those steps: the welding grid and its recursive split, the stable
move of degenerate triangles to the end, the edge quicksort with its seed,
and the pairing; then it pairs the same edges fully sorted and prints the
edges where the two disagree. A tangent can only change at the two ends of
such an edge (a tangent space is a fan around one vertex), so the test lets
a corner differ from the reference only at those positions, and counts it.

This is a model of the reference for explaining differences, written from
its published behaviour; the library does not reproduce the unsorted run.
Float arithmetic is rounded to float32 where the reference computes in
float (the grid cell and the split plane).
"""
import struct
import sys

CELLS = 2048
SEED = 39871946


def f32(x):
    return struct.unpack('<f', struct.pack('<f', x))[0]


def main():
    buf = open(sys.argv[1], 'rb').read()
    if buf[:4] != b'CMTG':
        sys.exit('tangents_refpairs: not a CMTG file')
    n = struct.unpack('<i', buf[4:8])[0]
    a = struct.unpack('<%df' % (8 * n), buf[8:8 + 32 * n])
    P = [a[3 * c:3 * c + 3] for c in range(n)]
    N = [a[3 * n + 3 * c:3 * n + 3 * c + 3] for c in range(n)]
    T = [a[6 * n + 2 * c:6 * n + 2 * c + 2] for c in range(n)]
    nt = n // 3

    def corner(idx):  # the reference's vertex number -> corner
        return (idx >> 2) * 3 + (idx & 3)

    def pos(idx):
        return P[corner(idx)]

    def attr(idx):
        c = corner(idx)
        return (P[c], N[c], T[c])

    # welding: a grid of CELLS slabs along the longest axis of the bounding
    # box (grown from corner 0 with if / else-if per axis, as written), then
    # per slab a recursive split at the middle of the longest axis until a
    # leaf, where each corner takes the number of the first equal corner
    ids = [4 * (c // 3) + c % 3 for c in range(n)]
    if n == 0:
        return
    lo, hi = list(pos(0)), list(pos(0))
    for idx in ids[1:]:
        p = pos(idx)
        for k in range(3):
            if lo[k] > p[k]:
                lo[k] = p[k]
            elif hi[k] < p[k]:
                hi[k] = p[k]
    d = [f32(hi[k] - lo[k]) for k in range(3)]
    ch = 1 if d[1] > d[0] and d[1] > d[2] else 2 if d[2] > d[0] else 0

    def cell(v):
        den = f32(hi[ch] - lo[ch])
        x = f32(CELLS * f32(f32(v - lo[ch]) / den)) if den != 0 else 0.0
        i = int(x) if x == x else 0
        return min(max(i, 0), CELLS - 1)

    cells = {}
    for i, idx in enumerate(ids):
        cells.setdefault(cell(pos(idx)[ch]), []).append(i)

    def merge(tmp, left, right):
        vs = [t[0] for t in tmp[left:right + 1]]
        mn, mx = list(vs[0]), list(vs[0])
        for v in vs[1:]:
            for k in range(3):
                if mn[k] > v[k]:
                    mn[k] = v[k]
                elif mx[k] < v[k]:
                    mx[k] = v[k]
        dx, dy, dz = (f32(mx[k] - mn[k]) for k in range(3))
        c = 1 if dy > dx and dy > dz else 2 if dz > dx else 0
        sep = f32(0.5 * f32(mx[c] + mn[c]))
        if sep >= mx[c] or sep <= mn[c]:
            for l in range(left, right + 1):
                i = tmp[l][1]
                for l2 in range(left, l):
                    i2 = tmp[l2][1]
                    if attr(ids[i]) == attr(ids[i2]):
                        ids[i] = ids[i2]
                        break
            return
        il, ir = left, right
        while il < ir:
            ready_l = False
            while not ready_l and il < ir:
                ready_l = tmp[il][0][c] >= sep
                if not ready_l:
                    il += 1
            ready_r = False
            while not ready_r and il < ir:
                ready_r = tmp[ir][0][c] < sep
                if not ready_r:
                    ir -= 1
            if ready_l and ready_r:
                tmp[il], tmp[ir] = tmp[ir], tmp[il]
                il += 1
                ir -= 1
        if il == ir:
            if tmp[ir][0][c] < sep:
                il += 1
            else:
                ir -= 1
        if left < ir:
            merge(tmp, left, ir)
        if il < right:
            merge(tmp, il, right)

    sys.setrecursionlimit(10000)
    for k in sorted(cells):
        ent = cells[k]
        if len(ent) >= 2:
            merge([(pos(ids[i]), i) for i in ent], 0, len(ent) - 1)

    # degenerate triangles (two corners at one position) go to the end; the
    # good ones keep their order
    def degenerate(t):
        p = [pos(ids[3 * t + i]) for i in range(3)]
        return p[0] == p[1] or p[0] == p[2] or p[1] == p[2]

    good = [t for t in range(nt) if not degenerate(t)]
    tri = [ids[3 * t:3 * t + 3] for t in good]

    def edges():
        e = []
        for f, v in enumerate(tri):
            for i in range(3):
                a0, a1 = v[i], v[(i + 1) % 3]
                e.append([min(a0, a1), max(a0, a1), f])
        return e

    def quicksort(e, left, right, ch, seed):
        m = right - left + 1
        if m < 2:
            return
        if m == 2:
            if e[left][ch] > e[right][ch]:
                e[left], e[right] = e[right], e[left]
            return
        t = seed & 31
        t = ((seed << t) | (seed >> (32 - t))) & 0xffffffff if t else seed
        seed = (seed + t + 3) & 0xffffffff
        l, r = left, right
        mid = e[l + seed % m][ch]
        while True:
            while e[l][ch] < mid:
                l += 1
            while e[r][ch] > mid:
                r -= 1
            if l <= r:
                e[l], e[r] = e[r], e[l]
                l += 1
                r -= 1
            if l > r:
                break
        if left < r:
            quicksort(e, left, r, ch, seed)
        if l < right:
            quicksort(e, l, right, ch, seed)

    def pair(e):
        nb = [[-1] * 3 for _ in tri]

        def edge_of(f, i0, i1):
            v = tri[f]
            if v[0] in (i0, i1):
                return (0, v[0], v[1]) if v[1] in (i0, i1) else (2, v[2], v[0])
            return (1, v[1], v[2])

        for i, (i0, i1, f) in enumerate(e):
            ea, a0, a1 = edge_of(f, i0, i1)
            if nb[f][ea] != -1:
                continue
            j = i + 1
            while j < len(e) and e[j][0] == i0 and e[j][1] == i1:
                t = e[j][2]
                eb, b0, b1 = edge_of(t, i0, i1)
                if a0 == b1 and a1 == b0 and nb[t][eb] == -1:
                    nb[f][ea] = t
                    nb[t][eb] = f
                    break
                j += 1
        return nb

    e = edges()
    if e:
        quicksort(e, 0, len(e) - 1, 0, SEED)
        for key in (1, 2):  # by the higher vertex within runs of the lower, then by triangle
            s = 0
            for i in range(1, len(e)):
                if e[s][:key] != e[i][:key]:
                    quicksort(e, s, i - 1, key, SEED)
                    s = i
    ref = pair(e)
    full = pair(sorted(edges()))
    seen = set()
    for f in range(len(tri)):
        for k in range(3):
            if ref[f][k] != full[f][k]:
                for idx in (tri[f][k], tri[f][(k + 1) % 3]):
                    p = pos(idx)
                    if p not in seen:
                        seen.add(p)
                        print('%r %r %r' % p)


if __name__ == '__main__':
    main()
