/* gltf_files.h - a .gltf upload whose buffers live in separate files ("-F
 * mesh=@scene.gltf -F file=@scene.bin"): the buffers are taken from the
 * multipart "file" parts named by their URIs and embedded as data: URIs,
 * so that the stored upload is one self-contained document that the
 * worker, a restart and Idempotency-Key treat like any other.
 *
 * Only the parts are looked at: a buffer URI is matched, percent-decoded,
 * against the parts' file names ("./" in front of either is ignored) and
 * never opened as a path, so no URI can make the daemon read a file or a
 * network address. Image URIs are kept as they are (never read).
 */
#ifndef SRV_GLTF_FILES_H
#define SRV_GLTF_FILES_H
#include "circlemap.h"
#include <stddef.h>

typedef struct srv_file_part {
    const char *name; /* the part's filename: the relative URI it satisfies */
    const char *data;
    size_t len;
} srv_file_part;

/* json/len: the .gltf text. With n == 0, *out is NULL (nothing to do).
 * Otherwise *out (malloc'd, NUL-terminated, *out_len bytes; caller frees)
 * is the document with every buffer whose uri is not a data: URI given the
 * matching part's bytes as a base64 data: URI, members in their order.
 * Errors: CM_ERR_PARSE (not JSON, with its line; "buffers" not an array),
 * CM_ERR_UNSUPPORTED (a buffer URI no part satisfies: the message names the
 * URI, the buffer's index and the parts given), CM_ERR_NOMEM. *used: how
 * many parts satisfied a buffer (may be NULL). */
cm_status srv_gltf_embed_files(const char *json, size_t len, const srv_file_part *files, size_t n, char **out,
                               size_t *out_len, size_t *used, cm_error *err);
#endif
