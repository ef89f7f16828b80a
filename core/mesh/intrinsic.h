/* intrinsic.h - stage 0: the intrinsic Delaunay triangulation by Lawson
 * edge flips on edge lengths (Fisher, Springborn, Bobenko, Schroeder 2007),
 * and intrinsic edge splits (internal). Vertices never move; only
 * connectivity and lengths change, so the metric is the input's. */
#ifndef CM_INTRINSIC_H
#define CM_INTRINSIC_H
#include "tri.h"
#include "progress.h"

typedef struct cm_intrinsic_report {
    int64_t nondelaunay_before;  /* interior edges with alpha+alpha' > pi (+1e-12) */
    int64_t nondelaunay_after;   /* left because their flip was refused */
    int64_t flips;
    int64_t skipped;             /* flips refused (loop, multi-edge, protected vertex) */
} cm_intrinsic_report;

/* Interior edges whose two opposite angles sum to more than pi + tol. */
int64_t cm_intrinsic_count_nondelaunay(const cm_tri *t, double tol);

/* Flip non-Delaunay interior edges until none is left (or only refused
 * ones). A flip is refused when it would create a loop (an edge from a
 * vertex to itself) or a second edge between two vertices, or when
 * keep_two[v] is set for an endpoint v that would be left with a single
 * triangle (straight boundary sides need two). keep_two may be NULL.
 * Terminates: every flip lowers the Delaunay energy. */
cm_status cm_intrinsic_delaunay(cm_tri *t, const uint8_t *keep_two,
                                const cm_progress *progress,
                                cm_intrinsic_report *rep, cm_error *err);

/* Split the edge of halfedge h at fraction s in (0,1) from tri[h], adding
 * one vertex (index *new_vertex) and two faces (or one on a boundary edge);
 * lengths of the new edges follow from the flat metric of the faces
 * (Stewart's theorem). t grows as needed. */
cm_status cm_intrinsic_split_edge(cm_tri *t, int32_t h, double s,
                                  int32_t *new_vertex, cm_error *err);
#endif
