/* atlas_obj.c - a multi-chart atlas as Wavefront OBJ text.
 *
 *   # circlemap <version> atlas: C charts
 *   v  x y z      the input's vertices as read (%.17g), unchanged
 *   vt u v        one per UV vertex: a vertex on a seam has one per side
 *   vn x y z      the input's normals, when it had them
 *   f  a/t b/t c/t   (or a/t/n) per input triangle in input order; a
 *                 re-oriented triangle with its corners 0, 2, 1
 * The v indices stay the input's, so the 3D mesh reads back as it was
 * and only the vt differ along seams. Deterministic bytes.
 */
#include "circlemap_atlas.h"
#include "circlemap_error.h"
#include "text_buf.h"
#include "mesh.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LINE_BYTES 200 /* "f" and three "a/t/n" of 11 digits each, or "v" and three %.17g */

cm_status cm_atlas_obj_write(const cm_mesh *mesh, const cm_atlas *a,
                             char **buf, size_t *len, cm_error *err)
{
    cm_error_clear(err);
    if (!buf || !len) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_atlas_obj_write: buf or len is NULL");
    *buf = NULL;
    *len = 0;
    if (!mesh || !a) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_atlas_obj_write: mesh or atlas is NULL");
    if (cm_atlas_single(a))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_atlas_obj_write: a single-chart atlas is written with cm_obj_write");
    const double *uv = cm_atlas_uv(a);
    const int32_t *cuv = cm_atlas_corner_uv(a);
    const uint8_t *rev = cm_atlas_face_reversed(a);
    size_t n_uv = cm_atlas_uv_count(a);
    const cm_atlas_stats *st = cm_atlas_statistics(a);
    if ((int64_t)st->triangles != mesh->nf)
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1, "cm_atlas_obj_write: atlas of %lld triangles, mesh of %d",
                       (long long)st->triangles, mesh->nf);
    int normals = mesh->tri_vn && mesh->normals;
    cm_text_buf b = {NULL, 0, 0};
    if (cm_text_reserve(&b, 64 + (size_t)mesh->nv * 80 + n_uv * 56 + (size_t)mesh->nf * 40)) goto nomem;
    b.len += (size_t)snprintf(b.p + b.len, b.cap - b.len, "# circlemap %s atlas: %d charts\n",
                              CM_VERSION, st->charts);
    for (int32_t v = 0; v < mesh->nv; v++) {
        if (cm_text_reserve(&b, LINE_BYTES)) goto nomem;
        cm_text_line(&b, "v", mesh->pos + 3 * (size_t)v, 3);
    }
    for (size_t t = 0; t < n_uv; t++) {
        if (cm_text_reserve(&b, LINE_BYTES)) goto nomem;
        cm_text_line(&b, "vt", uv + 2 * t, 2);
    }
    if (mesh->normals)
        for (int32_t i = 0; i < mesh->nvn; i++) {
            if (cm_text_reserve(&b, LINE_BYTES)) goto nomem;
            cm_text_line(&b, "vn", mesh->normals + 3 * (size_t)i, 3);
        }
    static const int order[2][3] = {{0, 1, 2}, {0, 2, 1}};
    for (int32_t f = 0; f < mesh->nf; f++) {
        if (cm_text_reserve(&b, LINE_BYTES)) goto nomem;
        const int *o = order[rev[f] ? 1 : 0];
        int with_n = normals && mesh->tri_vn[3 * f] >= 0 && mesh->tri_vn[3 * f + 1] >= 0 && mesh->tri_vn[3 * f + 2] >= 0;
        b.p[b.len++] = 'f';
        for (int j = 0; j < 3; j++) {
            int k = o[j];
            b.p[b.len++] = ' ';
            cm_text_uint(&b, (int64_t)mesh->tri[3 * f + k] + 1);
            b.p[b.len++] = '/';
            cm_text_uint(&b, (int64_t)cuv[3 * f + k] + 1);
            if (with_n) {
                b.p[b.len++] = '/';
                cm_text_uint(&b, (int64_t)mesh->tri_vn[3 * f + k] + 1);
            }
        }
        b.p[b.len++] = '\n';
        b.p[b.len] = 0;
    }
    *buf = b.p;
    *len = b.len;
    return CM_OK;
nomem:
    free(b.p);
    return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory writing OBJ (%zu bytes so far)", b.len);
}
