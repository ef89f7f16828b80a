/* upload.c - formats, parsing and the submission check of an uploaded mesh
 * (see upload.h). */
#include "upload.h"
#include "circlemap_error.h"
#include "util.h"
#include <string.h>

static const char *NAMES[] = {"", "obj", "glb", "gltf"};
static const char *MEDIA[] = {"application/octet-stream", "model/obj", "model/gltf-binary", "model/gltf+json"};

const char *srv_format_name(srv_format f) { return (f >= 0 && f <= SRV_FMT_GLTF) ? NAMES[f] : ""; }
const char *srv_format_media_type(srv_format f) { return (f >= 0 && f <= SRV_FMT_GLTF) ? MEDIA[f] : MEDIA[0]; }

srv_format srv_format_from_name(const char *s)
{
    if (!s) return SRV_FMT_UNKNOWN;
    for (int f = SRV_FMT_OBJ; f <= SRV_FMT_GLTF; f++)
        if (!strcmp(s, NAMES[f])) return (srv_format)f;
    return SRV_FMT_UNKNOWN;
}

srv_format srv_format_from_media_type(const char *ct)
{
    if (!ct) return SRV_FMT_UNKNOWN;
    while (*ct == ' ' || *ct == '\t') ct++;
    size_t n = strcspn(ct, "; \t");
    for (int f = SRV_FMT_OBJ; f <= SRV_FMT_GLTF; f++)
        if (strlen(MEDIA[f]) == n && srv_strncaseeq(ct, MEDIA[f], n)) return (srv_format)f;
    return SRV_FMT_UNKNOWN;
}

srv_format srv_format_from_filename(const char *name)
{
    const char *dot = name ? strrchr(name, '.') : NULL;
    if (!dot) return SRV_FMT_UNKNOWN;
    if (srv_strcaseeq(dot, ".obj")) return SRV_FMT_OBJ;
    if (srv_strcaseeq(dot, ".glb")) return SRV_FMT_GLB;
    if (srv_strcaseeq(dot, ".gltf")) return SRV_FMT_GLTF;
    return SRV_FMT_UNKNOWN;
}

srv_format srv_format_sniff(const char *data, size_t len)
{
    if (len >= 4 && !memcmp(data, "glTF", 4)) return SRV_FMT_GLB;
    size_t i = 0;
    if (len >= 3 && !memcmp(data, "\xEF\xBB\xBF", 3)) i = 3; /* UTF-8 byte order mark */
    while (i < len && (data[i] == ' ' || data[i] == '\t' || data[i] == '\r' || data[i] == '\n')) i++;
    if (i < len && data[i] == '{') return SRV_FMT_GLTF;
    return SRV_FMT_OBJ;
}

cm_status srv_mesh_read(srv_format f, const char *data, size_t len, const cm_spec *spec,
                        cm_mesh **mesh, cm_gltf **doc, cm_error *err)
{
    *mesh = NULL;
    *doc = NULL;
    if (f == SRV_FMT_OBJ) {
        if (spec && (spec->gltf_group || spec->texcoord))
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "the upload is OBJ: gltf.%s is for glTF input",
                           spec->gltf_group ? "group" : "texcoord");
        cm_obj_options o = {0};
        o.weld = spec && spec->weld == 1;
        return cm_obj_read(data, len, &o, mesh, err);
    }
    if (f == SRV_FMT_GLB || f == SRV_FMT_GLTF) {
        cm_gltf_options g = {0};
        g.keep_seams = spec && spec->weld == 0;
        if (spec && spec->has_primitive) {
            g.has_primitive = 1;
            g.mesh_index = spec->mesh_index;
            g.primitive_index = spec->primitive_index;
        }
        /* A whole scene makes one atlas (as the CLI): one chart, or another
         * boundary than natural, needs one primitive. */
        g.all_primitives = !spec || (spec->atlas.charts == CM_CHARTS_AUTO &&
                                     spec->options.boundary == CM_BOUNDARY_NATURAL);
        cm_status s = cm_gltf_read(data, len, &g, doc, mesh, err);
        /* a set the document cannot take is refused before the work */
        if (!s && spec && spec->texcoord > 0 && spec->output[0] != 'o')
            s = cm_gltf_check_texcoord(*doc, spec->texcoord, err);
        if (s) {
            cm_mesh_free(*mesh);
            cm_gltf_free(*doc);
            *mesh = NULL;
            *doc = NULL;
        }
        return s;
    }
    return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "unknown mesh format");
}

/* Stop the dry run once the pipeline moves past its topology stage. */
static int stop_after_topology(void *user, cm_stage stage, double fraction)
{
    (void)fraction;
    int *passed = user;
    if (stage != CM_STAGE_TOPOLOGY) {
        *passed = 1;
        return 1;
    }
    return 0;
}

cm_status srv_mesh_check(const cm_mesh *mesh, const cm_spec *spec, cm_error *err)
{
    /* charts auto with the natural boundary maps any mesh the reader gave
     * (cm_atlas_build cuts what is not a disk into charts): nothing the
     * run would refuse is known before it runs */
    if (!spec || (spec->atlas.charts == CM_CHARTS_AUTO && spec->options.boundary == CM_BOUNDARY_NATURAL)) {
        cm_error_clear(err);
        return CM_OK;
    }
    cm_options o;
    if (spec) o = spec->options;
    else memset(&o, 0, sizeof o);
    int passed = 0;
    o.progress = stop_after_topology;
    o.progress_user = &passed;
    cm_result *r = NULL;
    cm_status s = cm_parameterize(mesh, &o, &r, err);
    cm_result_free(r); /* only if the pipeline finished without reporting progress */
    if (s == CM_ERR_CANCELED && passed) {
        cm_error_clear(err);
        return CM_OK;
    }
    return s;
}
