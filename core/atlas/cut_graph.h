/* cut_graph.h - cutting a connected, oriented manifold triangle mesh of any
 * genus and any number of boundary loops (or none) into one topological disk
 * (internal, atlas layer).
 *
 * The cut graph is built tree-cotree style (Eppstein, "Dynamic generators of
 * topologically embedded graphs", SODA 2003; Erickson and Whittlesey,
 * "Greedy optimal homotopy and homology generators", SODA 2005): a
 * shortest-path tree of the vertices, a maximum-weight spanning tree of the
 * dual graph among the remaining edges, and one cut path per leftover edge.
 * Edge weights are 3D lengths times the mean of a per-vertex "visibility
 * cost", so that seams prefer cheap (creased, curved, hidden) places.
 *
 * Reference block (who frees what):
 *   cm_cut_to_disk(pos, nv, tri, nf, cost, terms, nterms, &r, &err)
 *                              the cut disk; free with cm_cut_result_free
 *   cm_cut_result_free(r)      accepts NULL
 */
#ifndef CM_CUT_GRAPH_H
#define CM_CUT_GRAPH_H
#include "circlemap.h"

/* The cut disk. Every array is owned by the struct. New vertices are
 * numbered in the order of their input vertex, and the copies of one input
 * vertex in the order of their lowest corner (3*face + i), so that an
 * uncut mesh without unreferenced vertices keeps its numbering. */
typedef struct cm_cut_result {
    int32_t nv, nf;       /* vertices of the disk (input vertices in no face are
                             dropped, cut vertices appear once per wedge); nf as input */
    int32_t *vert_src;    /* nv: new vertex -> input vertex */
    int32_t *tri;         /* 3*nf: the input faces in the input order, corner for
                             corner, with new vertex indices */
    int32_t n_cut_edges;  /* interior input edges cut open (boundary edges excluded) */
    int32_t *cut_edges;   /* 2*n_cut_edges input vertex pairs (smaller index first) */
    int32_t generators;   /* cut paths that close a handle's loop: 2 * genus */
    int32_t holes_joined; /* cut paths that join two boundary loops: loops - 1 (0 closed) */
    double cut_length;    /* sum of the cut edges' 3D lengths (each counted once) */
} cm_cut_result;

/* Cut the mesh (pos: 3*nv coordinates; tri: 3*nf 0-based vertex indices,
 * one connected, manifold, consistently oriented surface; vertices in no
 * face are ignored) into one disk.
 *   vertex_cost  nv multipliers >= 0 of the edge lengths (an edge weighs its
 *                length times the mean of its ends' costs), or NULL for 1
 *   terminals    n_terminals vertices the cut must reach (cone points), or
 *                NULL when n_terminals is 0; repeats are ignored
 * With boundary, the boundary loops count as cut already: the cut joins
 * the extra loops to the others, opens every handle, and reaches every
 * terminal from the nearest boundary. Closed, it is rooted at the first
 * terminal (else at the vertex of lowest cost, lowest index on ties); a
 * closed genus-0 surface needs at least two terminals (CM_ERR_CLOSED
 * otherwise). A disk without terminals is returned uncut.
 * Fails with CM_ERR_EMPTY, CM_ERR_INDEX_RANGE, CM_ERR_NONFINITE (a
 * coordinate), CM_ERR_BAD_OPTION (a cost that is negative or not finite, a
 * terminal out of range or in no face), CM_ERR_DEGENERATE_FACE (a repeated
 * vertex), CM_ERR_NONMANIFOLD_EDGE / CM_ERR_ORIENTATION (err->index: the
 * first offending face), CM_ERR_NONMANIFOLD_VERTEX (err->index: the
 * vertex), CM_ERR_COMPONENTS, CM_ERR_CLOSED, CM_ERR_NOMEM, and
 * CM_ERR_INTERNAL when the cut mesh is not one disk (one boundary loop,
 * Euler characteristic 1) - a bug. On failure *out is NULL; on success the
 * caller frees *out with cm_cut_result_free. Deterministic: the same input
 * gives the same output bit for bit. O(n log n). */
cm_status cm_cut_to_disk(const double *pos, int32_t nv, const int32_t *tri, int32_t nf,
                         const double *vertex_cost, const int32_t *terminals, int32_t n_terminals,
                         cm_cut_result **out, cm_error *err);

void cm_cut_result_free(cm_cut_result *r); /* accepts NULL */
#endif
