/* preview.h - the SVG drawing behind cm_svg_write, for the atlas's preview
 * too (internal). */
#ifndef CM_PREVIEW_H
#define CM_PREVIEW_H
#include "circlemap.h"

/* The SVG of a UV layout (result's uv, tri, face_qc, boundary_loop and the
 * QC figures of its stats). unit_squares > 0: draw [0, unit_squares] x
 * [0,1] with the border of each unit square (an atlas and its pages)
 * instead of the layout's bounding box. *buf is malloc'd. */
cm_status cm_svg_write_layout(const cm_result *result, int unit_squares,
                              char **buf, size_t *len, cm_error *err);
#endif
