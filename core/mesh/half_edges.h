/* half_edges.h - the twin of every half-edge of a triangle list, from its
 * undirected edges sorted (internal). Half-edge h = 3f + i runs from
 * tri[h] to tri[next(h)]. */
#ifndef CM_HALF_EDGES_H
#define CM_HALF_EDGES_H
#include <stdint.h>

/* twin[h] (3*nf entries) = the other half-edge of h's undirected edge when
 * exactly two half-edges share it, else -1 (a boundary edge, or one of a
 * non-manifold edge's). Returns the number of undirected edges, or -1 when
 * memory runs out (twin is then unset). O(nf log nf), deterministic. */
int64_t cm_half_edge_twins(const int32_t *tri, int32_t nf, int32_t nv, int32_t *twin);
#endif
