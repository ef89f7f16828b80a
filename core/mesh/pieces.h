/* pieces.h - any triangle soup as a list of manifold, consistently oriented,
 * edge-connected pieces (internal).
 *
 * The one-chart pipeline wants a topological disk; whole models come with
 * several components, non-manifold edges and vertices, faces of both
 * orientations, unreferenced vertices, duplicated faces and faces with a
 * repeated vertex index. cm_pieces_build resolves all of that
 * combinatorially (positions only order the faces around a non-manifold
 * edge) and hands a later stage pieces it can cut into disk charts. It
 * takes plain arrays, not a cm_mesh, so that it can be re-run on face
 * subsets of a piece chosen by a partitioner; its cost follows the number
 * of faces, not the number of vertices of the arrays the subset indexes.
 *
 * The rules, applied in this order:
 *  1. An index outside [0, nv) is CM_ERR_INDEX_RANGE naming the first such
 *     face (err->index); nf <= 0 or nv <= 0 is CM_ERR_EMPTY.
 *  2. A face with a repeated index, (a,a,b), is left out: face_piece -1,
 *     counted in repeated_index_faces.
 *  3. A face with the same vertex set as an earlier face (either
 *     orientation) is a duplicate: it becomes a one-triangle piece of its
 *     own, so that no chart stacks two copies onto one place and a pair of
 *     opposite copies never closes into a two-triangle "pillow". Duplicates
 *     take no part in rules 4-6 and are not counted as non-manifold.
 *  4. An edge with k > 2 faces (non-manifold) is split: its faces are
 *     sorted by the angle of their third vertex about the edge axis, and
 *     faces next to each other in that order that use the edge in opposite
 *     directions (they bound a common wedge) are glued, as many pairs as
 *     possible. Where the maximum can be reached in several ways, pairs whose
 *     faces turn their backs to the wedge between them are preferred (the
 *     wedge is the inside of a closed surface with outward normals), so two
 *     closed surfaces touching along an edge come apart as two closed
 *     surfaces. The faces left over are cut apart there (the edge is
 *     boundary for them). Without positions, or when the edge has zero
 *     length, a third vertex lies on the axis (within 1e-12 relative) or two
 *     faces are less than 1e-9 rad apart, all faces at the edge are cut
 *     apart.
 *  5. Orientation: per edge-connected component, a breadth-first walk from
 *     the lowest-index face makes the faces consistent; an edge across which
 *     the walk meets a conflict is cut (orientation_cuts: a non-orientable
 *     component, e.g. a Moebius strip, becomes orientable). Per final piece
 *     the orientation that reverses fewer faces is kept; on a tie the
 *     piece's lowest-index face keeps its own. A reversed face (a,b,c) is
 *     written (a,c,b).
 *  6. Vertices: the faces at a vertex form fans (faces linked through the
 *     glued edges at that vertex); a vertex with several fans gets one copy
 *     per fan. Should two copies still be joined by more than one edge (two
 *     sheets touching along a non-manifold edge and again elsewhere around
 *     its ends), all faces at that input edge are cut apart and the fans
 *     recomputed; two boundary half-edges that end up running in opposite
 *     directions between the same two copies are glued. So every piece is
 *     manifold in the plain vertex-index sense: each directed edge at most
 *     once, each vertex one fan.
 *  7. Pieces are the edge-connected components that result, ordered by their
 *     lowest input face; a piece's faces are in input order and its vertices
 *     are numbered in order of first appearance in its triangles. The same
 *     input gives the same bytes.
 * Cost: O(nf log nf) at worst (sorting the faces around non-manifold edges);
 * linear counting sorts and union-find otherwise.
 */
#ifndef CM_PIECES_H
#define CM_PIECES_H
#include "circlemap.h"

typedef struct cm_piece {
    int32_t nv, nf;
    int32_t *vert;   /* nv: the input vertex each piece vertex copies (a vertex
                        split at a non-manifold point appears in several
                        pieces, or several times in one piece) */
    int32_t *face;   /* nf: the input face of each piece face, ascending */
    int32_t *tri;    /* 3*nf: piece-local vertex indices; manifold, consistently
                        oriented */
    int32_t boundary_loops;
    int32_t euler;   /* V - E + F of the piece; a disk has 1 loop and euler 1 */
} cm_piece;

typedef struct cm_pieces {
    int32_t count;
    cm_piece *piece;          /* count pieces, owned; their vert, face and tri
                                 point into storage owned by this struct: never
                                 free them one by one */
    int32_t *face_piece;      /* input nf: piece of each input face, -1 if left out */
    uint8_t *face_reversed;   /* input nf: 1 if the face's orientation was reversed */
    /* what was found, for the statistics */
    int32_t components;          /* input components (faces connected through shared
                                    vertices; left-out faces do not connect) */
    int32_t nonmanifold_edges;   /* undirected edges with more than two faces
                                    (duplicates not counted) */
    int32_t nonmanifold_vertices;/* input vertices whose faces form more than one fan
                                    after the edge split (before orientation cuts,
                                    duplicates not counted) */
    int32_t vertices_split;      /* extra vertex copies made, all causes (non-manifold
                                    vertices, orientation cuts, duplicates) */
    int32_t faces_reversed;
    int32_t orientation_cuts;    /* edges cut because a component is not orientable */
    int32_t unreferenced_vertices;/* input vertices in no piece (in no face, or only in
                                    faces with a repeated index) */
    int32_t repeated_index_faces;/* faces like (a,a,b): left out, face_piece -1 */
    int32_t duplicate_faces;     /* faces with the same vertex set as an earlier face */
    int32_t first_nonmanifold_edge_face; /* lowest input face on a non-manifold
                                    edge, -1 if none (for messages) */
} cm_pieces;

/* Split triangles (3*nf 0-based indices into nv vertices) into pieces, by
 * the rules above. positions (3*nv doubles) only order the faces around
 * non-manifold edges and may be NULL: such edges are then cut apart
 * entirely. Inputs are not retained. On success *out is set and the caller
 * frees it with cm_pieces_free; on failure (CM_ERR_EMPTY, CM_ERR_INDEX_RANGE
 * naming the face, CM_ERR_BAD_OPTION for a NULL triangles or out,
 * CM_ERR_UNSUPPORTED above 715,827,882 faces, CM_ERR_NOMEM) *out is NULL.
 * Every face having a repeated index is not an error: count is then 0. */
cm_status cm_pieces_build(const double *positions, int32_t nv, const int32_t *triangles,
                          int32_t nf, cm_pieces **out, cm_error *err);

void cm_pieces_free(cm_pieces *p); /* accepts NULL */
#endif
