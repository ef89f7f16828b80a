#!/usr/bin/env python3
"""make_comb.py FINGERS LENGTH [BASE] > comb.obj - a planar comb of unit
squares: a base of (2 FINGERS - 1) x BASE squares (default BASE 2) with
FINGERS fingers one square wide and LENGTH squares long on every other
column, each square cut along its diagonal (x, y)-(x+1, y+1), faces
counter-clockwise. The same shape as test_pipeline's comb(): the stress
case for straight-sided maps, whose fingers lie with both walls on one side
of a rectangle (README, known limitations). Standard library only."""
import sys

from squares_obj import write_squares


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__.split('\n')[0])
    try:
        fingers, length = int(sys.argv[1]), int(sys.argv[2])
        base = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    except ValueError:
        sys.exit('make_comb.py: FINGERS, LENGTH and BASE are whole numbers')
    if fingers < 1 or length < 0 or base < 1:
        sys.exit('make_comb.py: need FINGERS >= 1, LENGTH >= 0, BASE >= 1 (got %d, %d, %d)'
                 % (fingers, length, base))
    width = 2 * fingers - 1
    squares = [(x, y, True) for y in range(base + length) for x in range(width)
               if y < base or x % 2 == 0]   # odd columns above the base: gaps between fingers
    write_squares(sys.stdout, squares)


if __name__ == '__main__':
    main()
