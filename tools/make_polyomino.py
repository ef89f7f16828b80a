#!/usr/bin/env python3
"""make_polyomino.py SEED CELLS [--branchy] [--curved] > disk.obj - a random
disk of CELLS unit squares, each cut along a random diagonal.

The squares are added one at a time next to one already taken (--branchy:
mostly next to a square with at most one taken neighbour, which grows
one-square-wide corridors, fingers and pockets), skipping any square that
would enclose a hole or make two squares meet at a corner only, so the
result is always a disk: one component, one boundary loop, manifold.
--curved lifts it onto z = 0.15 sqrt(CELLS) sin(0.7 x) cos(0.5 y). The same
arguments give the same bytes (Python's random.Random(SEED)). For
robustness sweeps of the straight-sided and disk maps
(tests/cli/test_random_disks.sh). Standard library only."""
import math
import random
import sys

from squares_obj import write_squares

STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def encloses_hole(cells):
    """Whether the complement of cells, inside a box one wider, has a part
    that does not reach the box's edge."""
    xs = [c[0] for c in cells]
    ys = [c[1] for c in cells]
    x0, x1, y0, y1 = min(xs) - 1, max(xs) + 1, min(ys) - 1, max(ys) + 1
    seen, stack = {(x0, y0)}, [(x0, y0)]
    while stack:
        x, y = stack.pop()
        for dx, dy in STEPS:
            n = (x + dx, y + dy)
            if x0 <= n[0] <= x1 and y0 <= n[1] <= y1 and n not in cells and n not in seen:
                seen.add(n)
                stack.append(n)
    free = (x1 - x0 + 1) * (y1 - y0 + 1) - len(cells)
    return len(seen) != free


def corner_only_contact(cells, cell):
    """Whether adding cell makes a vertex around which the squares do not
    form one run (two squares touching at a corner only)."""
    x, y = cell
    for vx, vy in ((x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1)):
        ring = [(vx - 1, vy - 1), (vx, vy - 1), (vx, vy), (vx - 1, vy)]
        taken = [q in cells or q == cell for q in ring]
        if sum(1 for i in range(4) if taken[i] and not taken[i - 1]) > 1:
            return True
    return False


def main():
    args = [a for a in sys.argv[1:] if not a.startswith('--')]
    flags = set(a for a in sys.argv[1:] if a.startswith('--'))
    if len(args) != 2 or not flags <= {'--branchy', '--curved'}:
        sys.exit(__doc__.split('\n')[0])
    try:
        seed, ncell = int(args[0]), int(args[1])
    except ValueError:
        sys.exit('make_polyomino.py: SEED and CELLS are whole numbers')
    if ncell < 1:
        sys.exit('make_polyomino.py: CELLS must be at least 1 (got %d)' % ncell)
    rng = random.Random(seed)
    cells = {(0, 0)}
    attempts = 0
    while len(cells) < ncell and attempts < 200 * ncell:
        attempts += 1
        taken = sorted(cells)
        pool = taken
        if '--branchy' in flags and rng.random() < 0.9:
            tips = [q for q in taken if sum((q[0] + dx, q[1] + dy) in cells for dx, dy in STEPS) <= 1]
            pool = tips or taken
        c = rng.choice(pool)
        dx, dy = rng.choice(STEPS)
        n = (c[0] + dx, c[1] + dy)
        if n in cells or corner_only_contact(cells, n) or encloses_hole(cells | {n}):
            continue
        cells.add(n)
    squares = [(x, y, rng.random() < 0.5) for x, y in sorted(cells)]   # a random diagonal each
    amp = 0.15 * math.sqrt(ncell) if '--curved' in flags else 0.0
    write_squares(sys.stdout, squares, lambda x, y: amp * math.sin(0.7 * x) * math.cos(0.5 * y))


if __name__ == '__main__':
    main()
