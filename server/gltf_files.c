/* gltf_files.c - external glTF buffers from multipart file parts (see
 * gltf_files.h). jansson reads and writes the document: its members keep
 * their order (JSON_PRESERVE_ORDER) and its numbers their values (reals
 * are written back with 17 significant digits). */
#include "gltf_files.h"
#include "circlemap_error.h"
#include <jansson.h>
#include <stdlib.h>
#include <string.h>

static int hexval(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* Percent-decode s into out (n bytes); -1 when it does not fit or has a
 * malformed escape or a NUL. */
static int percent_decode(const char *s, char *out, size_t n)
{
    size_t k = 0;
    for (; *s; s++) {
        char c = *s;
        if (c == '%') {
            int hi = hexval(s[1]), lo = hi >= 0 ? hexval(s[2]) : -1;
            if (lo < 0) return -1;
            c = (char)(hi * 16 + lo);
            if (!c) return -1;
            s += 2;
        }
        if (k + 1 >= n) return -1;
        out[k++] = c;
    }
    out[k] = 0;
    return 0;
}

static const char *skip_dot(const char *s)
{
    while (s[0] == '.' && s[1] == '/') s += 2;
    return s;
}

static char *base64_data_uri(const char *data, size_t len)
{
    static const char T[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    static const char PREFIX[] = "data:application/octet-stream;base64,";
    size_t out_len = sizeof PREFIX - 1 + (len + 2) / 3 * 4;
    char *o = malloc(out_len + 1), *p;
    if (!o) return NULL;
    memcpy(o, PREFIX, sizeof PREFIX - 1);
    p = o + sizeof PREFIX - 1;
    const unsigned char *d = (const unsigned char *)data;
    size_t i = 0;
    for (; i + 2 < len; i += 3) {
        unsigned v = (unsigned)d[i] << 16 | (unsigned)d[i + 1] << 8 | d[i + 2];
        *p++ = T[v >> 18];
        *p++ = T[(v >> 12) & 63];
        *p++ = T[(v >> 6) & 63];
        *p++ = T[v & 63];
    }
    if (i < len) {
        unsigned v = (unsigned)d[i] << 16 | (i + 1 < len ? (unsigned)d[i + 1] << 8 : 0);
        *p++ = T[v >> 18];
        *p++ = T[(v >> 12) & 63];
        *p++ = i + 1 < len ? T[(v >> 6) & 63] : '=';
        *p++ = '=';
    }
    *p = 0;
    return o;
}

cm_status srv_gltf_embed_files(const char *json, size_t len, const srv_file_part *files, size_t n, char **out,
                               size_t *out_len, size_t *used, cm_error *err)
{
    *out = NULL;
    *out_len = 0;
    if (used) *used = 0;
    if (n == 0) return CM_OK;
    json_error_t je;
    json_t *doc = json_loadb(json, len, 0, &je);
    if (!doc || !json_is_object(doc)) {
        json_decref(doc);
        return cm_fail(err, CM_ERR_PARSE, 0, doc ? -1 : je.line,
                       doc ? "the .gltf is not a JSON object" : "the .gltf is not JSON (line %d: %s)", je.line,
                       je.text);
    }
    json_t *buffers = json_object_get(doc, "buffers");
    if (buffers && !json_is_array(buffers)) {
        json_decref(doc);
        return cm_fail(err, CM_ERR_PARSE, 0, -1, "buffers: not an array");
    }
    char *seen = calloc(n, 1);
    if (!seen) {
        json_decref(doc);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    }
    cm_status s = CM_OK;
    for (size_t b = 0; b < json_array_size(buffers) && !s; b++) {
        json_t *uri = json_object_get(json_array_get(buffers, b), "uri");
        const char *u = json_string_value(uri);
        if (!u || !strncmp(u, "data:", 5)) continue;
        char want[1024];
        if (percent_decode(u, want, sizeof want) != 0) {
            s = cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)b,
                        "buffers[%zu].uri \"%.200s\": a malformed or too long percent-encoded URI", b, u);
            break;
        }
        size_t k = 0;
        while (k < n && strcmp(skip_dot(files[k].name), skip_dot(want))) k++;
        if (k == n) {
            char names[256] = "";
            for (size_t i = 0; i < n && strlen(names) < 200; i++)
                snprintf(names + strlen(names), sizeof names - strlen(names), "%s\"%s\"", i ? ", " : "",
                         files[i].name);
            s = cm_fail(err, CM_ERR_UNSUPPORTED, 0, (int64_t)b,
                        "buffers[%zu].uri \"%.200s\" is none of the uploaded file parts (%s): send it as -F "
                        "\"file=@PATH;filename=%.200s\"",
                        b, u, names, want);
            break;
        }
        char *data_uri = base64_data_uri(files[k].data, files[k].len);
        if (!data_uri || json_string_set(uri, data_uri) != 0) s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
        free(data_uri);
        if (!seen[k] && used) (*used)++;
        seen[k] = 1;
    }
    free(seen);
    if (!s) {
        *out = json_dumps(doc, JSON_COMPACT | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17));
        if (!*out) s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory writing the .gltf back");
        else *out_len = strlen(*out);
    }
    json_decref(doc);
    return s;
}
