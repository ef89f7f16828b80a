/* disk.h - the disk map of paper section 2.3.1 (internal): remove a
 * boundary vertex with its faces, map the rest to a polygon whose original
 * boundary is one straight line, invert in a circle centred on the other
 * side of the line, reinsert the vertex at the centre of inversion, and move
 * the chosen centre vertex to the origin with a Moebius map of the disk. */
#ifndef CM_DISK_H
#define CM_DISK_H
#include "tri.h"

/* Remove every face of t that has vertex r (faces are compacted in order,
 * twins into removed faces become -1). face_map may be NULL. */
cm_status cm_disk_remove_vertex(cm_tri *t, int32_t r, cm_error *err);

/* uv[2*nv] in/out: the polygon layout becomes the unit disk. on_line[v]
 * marks the vertices laid out on the straight side; r is the removed
 * vertex (its uv is set to the image of infinity), c the vertex sent to the
 * centre (-1: none). *circle_residual: largest | |uv| - 1 | over on_line
 * vertices after the map. */
cm_status cm_disk_transform(double *uv, int32_t nv, const uint8_t *on_line,
                            const uint8_t *in_layout, int32_t r, int32_t c,
                            double *circle_residual, cm_error *err);
#endif
