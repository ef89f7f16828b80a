/* obj_write.c - the mapped mesh as Wavefront OBJ text: the input's 3D
 * vertices with the computed UVs (the output of the paper's section 2.5
 * layout) as vt, and the faces with matching v/vt indices.
 *
 * Layout of the text:
 *   # circlemap <version>
 *   v  x y z      input vertices, then one per ear split (midpoint of its parents)
 *   vt u v        one per output vertex, same order (so v index == vt index)
 *   vn x y z      the input's normals, when it had them
 *   f  a/a b/b c/c        or a/a/n ... when the face's source triangle has normals
 * Numbers are written with %.17g so positions and UVs read back bit-exactly.
 * The bytes depend only on the inputs (deterministic).
 */
#include "mesh.h"
#include "result.h"
#include "circlemap_error.h"
#include "text_buf.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The longest line written: "f " and three corners "a/a/n " of up to
 * 11 characters each, or "v " and three %.17g numbers (at most 24
 * characters each, e.g. -1.2345678901234567e-308). */
#define LINE_MAX_BYTES 160

/* One face corner: " a/a" or " a/a/n" (1-based). */
static void ob_corner(cm_text_buf *b, int32_t v, int32_t n)
{
    b->p[b->len++] = ' ';
    cm_text_uint(b, (int64_t)v + 1);
    b->p[b->len++] = '/';
    cm_text_uint(b, (int64_t)v + 1);
    if (n >= 0) {
        b->p[b->len++] = '/';
        cm_text_uint(b, (int64_t)n + 1);
    }
}

/* Normal index (0-based, -1 none) of output corner vertex x of a triangle
 * that comes from input triangle src. A split vertex takes the normal of the
 * source corner at its first parent. */
static int32_t corner_normal(const cm_mesh *m, const cm_result *r, int32_t src, int32_t x)
{
    if (x >= m->nv) {
        int32_t k = x - m->nv;
        if (!r->split_parents) return -1;
        x = r->split_parents[2 * k];
    }
    for (int j = 0; j < 3; j++)
        if (m->tri[3 * src + j] == x) return m->tri_vn[3 * src + j];
    return -1;
}

cm_status cm_obj_write(const cm_mesh *mesh, const cm_result *result,
                       char **buf, size_t *len, cm_error *err)
{
    cm_error_clear(err);
    if (!buf || !len) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_obj_write: buf or len is NULL");
    *buf = NULL;
    *len = 0;
    if (!mesh || !result) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_obj_write: mesh or result is NULL");

    /* The result must belong to this mesh; a mismatch is a caller bug. */
    const cm_mesh *m = mesh;
    const cm_result *r = result;
    int32_t extra = r->nv - m->nv;
    if (extra < 0 || !r->uv || (r->nf > 0 && !r->tri) || (extra > 0 && !r->split_parents))
        return cm_fail(err, CM_ERR_INTERNAL, 0, -1,
                       "cm_obj_write: result (%d vertices) does not match the mesh (%d vertices)",
                       r->nv, m->nv);
    for (int32_t k = 0; k < 2 * extra; k++) {
        int32_t a = r->split_parents[k];
        if (a < 0 || a >= m->nv)
            return cm_fail(err, CM_ERR_INTERNAL, 0, k / 2,
                           "cm_obj_write: split vertex %d has parent %d out of range", k / 2, a);
    }
    for (int64_t c = 0; c < 3 * (int64_t)r->nf; c++) {
        if (r->tri[c] < 0 || r->tri[c] >= r->nv)
            return cm_fail(err, CM_ERR_INTERNAL, 0, c / 3,
                           "cm_obj_write: output triangle %lld has vertex %d out of range",
                           (long long)(c / 3), r->tri[c]);
    }
    /* Per-corner normals need to know each output triangle's source. */
    int normals = m->tri_vn && m->normals && r->tri_src;
    if (normals)
        for (int32_t o = 0; o < r->nf; o++)
            if (r->tri_src[o] < 0 || r->tri_src[o] >= m->nf)
                return cm_fail(err, CM_ERR_INTERNAL, 0, o,
                               "cm_obj_write: output triangle %d has source %d out of range",
                               o, r->tri_src[o]);

    cm_text_buf b = {NULL, 0, 0};
    /* A size estimate saves most of the doubling copies. */
    size_t est = 64 + (size_t)r->nv * 110 + (size_t)m->nvn * 60 + (size_t)r->nf * 50;
    if (cm_text_reserve(&b, est) != 0) goto nomem;
    b.len += (size_t)snprintf(b.p + b.len, b.cap - b.len, "# circlemap %s\n", CM_VERSION);

    for (int32_t v = 0; v < r->nv; v++) {
        double x, y, z;
        if (v < m->nv) {
            const double *p = m->pos + 3 * (size_t)v;
            x = p[0], y = p[1], z = p[2];
        } else {
            int32_t k = v - m->nv;
            const double *a = m->pos + 3 * (size_t)r->split_parents[2 * k];
            const double *c = m->pos + 3 * (size_t)r->split_parents[2 * k + 1];
            x = 0.5 * (a[0] + c[0]), y = 0.5 * (a[1] + c[1]), z = 0.5 * (a[2] + c[2]);
        }
        if (cm_text_reserve(&b, LINE_MAX_BYTES) != 0) goto nomem;
        double xyz[3] = {x, y, z};
        cm_text_line(&b, "v", xyz, 3);
    }
    for (int32_t v = 0; v < r->nv; v++) {
        if (cm_text_reserve(&b, LINE_MAX_BYTES) != 0) goto nomem;
        cm_text_line(&b, "vt", r->uv + 2 * (size_t)v, 2);
    }
    if (m->normals) {
        for (int32_t i = 0; i < m->nvn; i++) {
            const double *n = m->normals + 3 * (size_t)i;
            if (cm_text_reserve(&b, LINE_MAX_BYTES) != 0) goto nomem;
            cm_text_line(&b, "vn", n, 3);
        }
    }
    for (int32_t o = 0; o < r->nf; o++) {
        const int32_t *t = r->tri + 3 * (size_t)o;
        int32_t n[3] = {-1, -1, -1};
        if (normals)
            for (int j = 0; j < 3; j++) n[j] = corner_normal(m, r, r->tri_src[o], t[j]);
        if (cm_text_reserve(&b, LINE_MAX_BYTES) != 0) goto nomem;
        /* A face either has a normal on every corner or on none: mixed
         * corner forms in one face are refused by many readers. */
        int with_n = n[0] >= 0 && n[1] >= 0 && n[2] >= 0;
        b.p[b.len++] = 'f';
        for (int j = 0; j < 3; j++) ob_corner(&b, t[j], with_n ? n[j] : -1);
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
