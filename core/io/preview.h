/* preview.h - the SVG drawing behind cm_svg_write, for the atlas's preview
 * too (internal). */
#ifndef CM_PREVIEW_H
#define CM_PREVIEW_H
#include "circlemap.h"

/* The SVG of a UV layout (result's uv, tri, face_qc, boundary_loop and the
 * QC figures of its stats). unit_square: draw [0,1]^2 and its border (an
 * atlas) instead of the layout's bounding box. *buf is malloc'd. */
cm_status cm_svg_write_layout(const cm_result *result, int unit_square,
                              char **buf, size_t *len, cm_error *err);
#endif
