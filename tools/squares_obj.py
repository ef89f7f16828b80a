"""squares_obj.py - writes a mesh of unit squares as OBJ, each square cut
into two triangles; shared by make_comb.py and make_polyomino.py (run them
from anywhere: Python puts their directory on the import path). Standard
library only."""


def write_squares(out, squares, height=None):
    """squares: (x, y, along_main) per unit square [x, x+1] x [y, y+1] in
    output order; along_main cuts it along (x, y)-(x+1, y+1), else along
    (x+1, y)-(x, y+1); faces counter-clockwise. Vertices are numbered in
    order of first use; height(x, y) gives z ('%.6f'), None writes z 0."""
    ids, verts, faces = {}, [], []

    def vertex(x, y):
        if (x, y) not in ids:
            ids[(x, y)] = len(verts) + 1
            verts.append((x, y))
        return ids[(x, y)]

    for x, y, along_main in squares:
        a, b, c, d = vertex(x, y), vertex(x + 1, y), vertex(x + 1, y + 1), vertex(x, y + 1)
        faces += [(a, b, c), (a, c, d)] if along_main else [(a, b, d), (b, c, d)]
    for x, y in verts:
        if height is None:
            out.write('v %d %d 0\n' % (x, y))
        else:
            out.write('v %d %d %.6f\n' % (x, y, height(x, y)))
    for f in faces:
        out.write('f %d %d %d\n' % f)
