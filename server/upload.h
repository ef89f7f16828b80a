/* upload.h - reading an uploaded mesh: its format (from a media type, a
 * file name or its first bytes), parsing it with the spec's reading options
 * (weld, glTF primitive), and the quick check made before a job is
 * accepted.
 *
 * The check refuses only what the run would refuse. With "charts": "auto"
 * (the default) and the natural boundary the run is an atlas, which takes
 * any mesh the reader accepted (closed, holed, several parts, non-manifold:
 * cut into disk charts), so there is nothing to check. With "charts":
 * "single" or a prescribed boundary the run needs one disk, and the check
 * is a dry run of cm_parameterize stopped through the progress callback as
 * soon as the pipeline leaves its topology stage: by then the mesh has
 * been validated as a disk (manifold, oriented, one boundary loop, Euler
 * characteristic 1, no degenerate faces) and the spec resolved against it
 * (corners on the boundary, ears). It costs a few milliseconds per 10^5
 * faces and uses only the public API, so a POST with a bad mesh is
 * answered 422 at once instead of with a job that fails later. (For a
 * prescribed boundary on a mesh that is not a disk it gives the topology's
 * own code, closed_surface, not_a_disk, ..., where the run, cm_atlas_build,
 * would say bad_option: the same refusal, the more precise reason.)
 */
#ifndef SRV_UPLOAD_H
#define SRV_UPLOAD_H
#include "circlemap.h"
#include "circlemap_gltf.h"
#include "spec.h"

typedef enum srv_format { SRV_FMT_UNKNOWN = 0, SRV_FMT_OBJ, SRV_FMT_GLB, SRV_FMT_GLTF } srv_format;

const char *srv_format_name(srv_format f);        /* "obj", "glb", "gltf"; "" unknown */
const char *srv_format_media_type(srv_format f);  /* "model/obj", ... */
srv_format srv_format_from_name(const char *s);   /* "obj" -> SRV_FMT_OBJ, else UNKNOWN */
/* From a Content-Type value (parameters ignored); UNKNOWN for others,
 * including application/octet-stream. */
srv_format srv_format_from_media_type(const char *ct);
srv_format srv_format_from_filename(const char *name); /* by extension */
/* From the bytes: the GLB magic "glTF", a JSON object, else OBJ text. */
srv_format srv_format_sniff(const char *data, size_t len);

/* Parse the upload. OBJ: welded only when the spec says "weld": true; glTF:
 * welded unless "weld": false, the spec's primitive if given. *doc is set
 * (caller frees with cm_gltf_free) for glTF, NULL for OBJ; *mesh is the
 * caller's (cm_mesh_free). */
cm_status srv_mesh_read(srv_format f, const char *data, size_t len, const cm_spec *spec,
                        cm_mesh **mesh, cm_gltf **doc, cm_error *err);

/* The quick check (see above): CM_OK or the pipeline's refusal. spec NULL
 * means {} (charts auto, natural boundary): CM_OK. */
cm_status srv_mesh_check(const cm_mesh *mesh, const cm_spec *spec, cm_error *err);
#endif
