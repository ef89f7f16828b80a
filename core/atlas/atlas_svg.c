/* atlas_svg.c - the SVG preview of a multi-chart atlas: the unit square
 * with every chart's faces coloured by QC, the square's border drawn so
 * that the padding between the charts and to the border shows. The
 * drawing is preview.c's (the one-chart preview), given a one-off
 * cm_result that views the atlas's arrays. */
#include "circlemap_atlas.h"
#include "circlemap_error.h"
#include "mesh.h"
#include "preview.h"
#include "result.h"
#include <stdlib.h>
#include <string.h>

cm_status cm_atlas_svg_write(const cm_mesh *mesh, const cm_atlas *a,
                             char **buf, size_t *len, cm_error *err)
{
    cm_error_clear(err);
    if (!buf || !len || !mesh || !a)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_atlas_svg_write: NULL argument");
    *buf = NULL;
    *len = 0;
    if (cm_atlas_single(a)) return cm_svg_write(mesh, cm_atlas_single(a), buf, len, err);
    const int32_t *cu = cm_atlas_corner_uv(a), *fc = cm_atlas_face_chart(a);
    const uint8_t *rev = cm_atlas_face_reversed(a);
    const double *qc = cm_atlas_face_qc(a);
    const cm_atlas_stats *st = cm_atlas_statistics(a);
    int32_t nf = mesh->nf, m = 0;
    int32_t *tri = malloc((3 * (size_t)nf + 1) * sizeof *tri);
    double *fq = malloc(((size_t)nf + 1) * sizeof *fq);
    if (!tri || !fq) {
        free(tri);
        free(fq);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    }
    for (int32_t f = 0; f < nf; f++) {
        if (fc[f] < 0) continue; /* a repeated vertex index: nothing to draw */
        tri[3 * m] = cu[3 * f];
        tri[3 * m + 1] = cu[3 * f + (rev[f] ? 2 : 1)];
        tri[3 * m + 2] = cu[3 * f + (rev[f] ? 1 : 2)];
        fq[m++] = qc[f];
    }
    struct cm_result view;
    memset(&view, 0, sizeof view);
    view.nv = (int32_t)cm_atlas_uv_count(a);
    view.nf = m;
    view.uv = (double *)cm_atlas_uv(a);
    view.tri = tri;
    view.face_qc = fq;
    view.stats.qc_mean = st->qc_mean;
    view.stats.qc_p99 = st->qc_p99;
    view.stats.qc_max = st->qc_max;
    view.stats.flipped_faces = st->flipped_faces;
    view.stats.collapsed_faces = st->degenerate_uv_faces;
    cm_status s = cm_svg_write_layout(&view, st->pack_pages > 1 ? st->pack_pages : 1, buf, len, err);
    free(tri);
    free(fq);
    return s;
}
