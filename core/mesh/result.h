/* result.h - the cm_result struct (internal). Built by pipeline.c, read by
 * the writers (obj_write.c, preview.c). */
#ifndef CM_RESULT_H
#define CM_RESULT_H
#include "circlemap.h"

struct cm_result {
    int32_t nv;             /* output vertices: input's nv + edges_split */
    int32_t nf;             /* output triangles: input's nf + 2 edges_split */
    double *uv;             /* 2*nv, owned */
    int32_t *tri;           /* 3*nf, owned (see cm_result_triangles) */
    int32_t *tri_src;       /* nf: the input triangle each output triangle comes from */
    int32_t *split_parents; /* 2*edges_split, owned, or NULL */
    double *face_qc;        /* nf, owned */
    int32_t *boundary_loop; /* n_boundary output vertices in boundary order, owned */
    int32_t n_boundary;
    cm_stats stats;
};
#endif
