#!/usr/bin/env python3
"""grow_patch.py IN.obj OUT.obj FACES [SEED] - a disk-shaped patch of about
FACES faces cut from a triangle mesh, for benchmarks at a chosen size.

The patch grows breadth-first over edge-adjacent faces from face SEED
(default 0) until it has FACES faces; faces it encloses (components of the
rest that touch no boundary edge of the input) are added back, so a disk
input gives a disk (check with ../shared/tools/meshinfo.py). Vertices are
renumbered in order of first use by the input's vertex order, faces keep
the input's order and orientation: the same input gives the same bytes.
Used by bench/large.sh for a 1M-face patch of camelhead x64 (1.45M faces).
Reads `v` and triangle `f` lines only (v, v/vt, v//vn, v/vt/vn; positive
indices). Standard library only."""
import collections
import sys


def read_obj(path):
    verts, faces = [], []
    with open(path) as f:
        for line in f:
            if line.startswith('v '):
                verts.append(line.rstrip('\n'))
            elif line.startswith('f '):
                idx = [int(t.split('/')[0]) - 1 for t in line.split()[1:]]
                if len(idx) != 3:
                    sys.exit('grow_patch.py: %s: only triangles are supported (a face with %d corners)'
                             % (path, len(idx)))
                faces.append(tuple(idx))
    return verts, faces


def face_adjacency(faces):
    by_edge = collections.defaultdict(list)
    for f, (a, b, c) in enumerate(faces):
        for u, v in ((a, b), (b, c), (c, a)):
            by_edge[(u, v) if u < v else (v, u)].append(f)
    adj = [[] for _ in faces]
    on_boundary = bytearray(len(faces))
    for fs in by_edge.values():
        if len(fs) == 2:
            adj[fs[0]].append(fs[1])
            adj[fs[1]].append(fs[0])
        elif len(fs) == 1:
            on_boundary[fs[0]] = 1
    return adj, on_boundary


def grow(adj, seed, target):
    inside = bytearray(len(adj))
    inside[seed] = 1
    count, queue = 1, collections.deque([seed])
    while queue and count < target:
        for g in adj[queue.popleft()]:
            if not inside[g] and count < target:
                inside[g] = 1
                count += 1
                queue.append(g)
    return inside


def fill_enclosed(adj, on_boundary, inside):
    """Add every component of the outside that touches no input boundary."""
    seen = bytearray(len(adj))
    for f in range(len(adj)):
        if inside[f] or seen[f]:
            continue
        comp, touches, i = [f], False, 0
        seen[f] = 1
        while i < len(comp):
            g = comp[i]
            i += 1
            touches = touches or bool(on_boundary[g])
            for h in adj[g]:
                if not inside[h] and not seen[h]:
                    seen[h] = 1
                    comp.append(h)
        if not touches:
            for g in comp:
                inside[g] = 1


def main():
    if len(sys.argv) not in (4, 5):
        sys.exit(__doc__)
    src, dst, target = sys.argv[1], sys.argv[2], int(sys.argv[3])
    seed = int(sys.argv[4]) if len(sys.argv) == 5 else 0
    verts, faces = read_obj(src)
    if not 0 <= seed < len(faces) or target < 1:
        sys.exit('grow_patch.py: seed %d or size %d out of range (%d faces)' % (seed, target, len(faces)))
    adj, on_boundary = face_adjacency(faces)
    inside = grow(adj, seed, target)
    fill_enclosed(adj, on_boundary, inside)
    keep = [t for f, t in enumerate(faces) if inside[f]]
    used = sorted(set(v for t in keep for v in t))
    new = {v: i + 1 for i, v in enumerate(used)}
    with open(dst, 'w') as out:
        out.write('# grow_patch.py: %d faces of %s grown from face %d\n' % (len(keep), src.split('/')[-1], seed))
        for v in used:
            out.write(verts[v] + '\n')
        for a, b, c in keep:
            out.write('f %d %d %d\n' % (new[a], new[b], new[c]))
    print(len(used), len(keep))


if __name__ == '__main__':
    main()
