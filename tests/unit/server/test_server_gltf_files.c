/* test_server_gltf_files.c - server/gltf_files.c: external buffers taken
 * from file parts by their percent-decoded URIs (with "./" ignored),
 * embedded as base64 data: URIs (checked against known encodings of 0-4
 * bytes), data: URIs and images left alone, member order kept, and the
 * refusals: a URI no part satisfies (named, with the buffer's index),
 * malformed escapes, a document that is not JSON. */
#include "../../../server/gltf_files.c"
#include "testlib.h"

static char *embed(const char *json, const srv_file_part *f, size_t n, cm_status *s, cm_error *e, size_t *used)
{
    char *out = NULL;
    size_t len = 0;
    *s = srv_gltf_embed_files(json, strlen(json), f, n, &out, &len, used, e);
    if (out) CHECK_EQ_INT((long long)len, (long long)strlen(out));
    return out;
}

int main(void)
{
    cm_error e;
    cm_status s;
    size_t used = 99;
    /* nothing to do without parts */
    char *out = embed("{\"buffers\":[{\"uri\":\"a.bin\"}]}", NULL, 0, &s, &e, &used);
    CHECK(s == CM_OK && out == NULL && used == 0);

    const char *doc = "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"byteLength\":3,\"uri\":\"my%20mesh.bin\"},"
                      "{\"uri\":\"data:application/octet-stream;base64,AAAA\",\"byteLength\":3},"
                      "{\"byteLength\":1,\"uri\":\"./sub/b.bin\"}],\"images\":[{\"uri\":\"tex.png\"}],\"x\":0.1}";
    srv_file_part parts[] = {{"my mesh.bin", "abc", 3}, {"sub/b.bin", "\xff", 1}, {"unused.png", "z", 1}};
    out = embed(doc, parts, 3, &s, &e, &used);
    CHECK_EQ_INT(s, CM_OK);
    CHECK_EQ_INT((int)used, 2);
    CHECK(out && strstr(out, "\"uri\":\"data:application/octet-stream;base64,YWJj\""));
    CHECK(out && strstr(out, "\"uri\":\"data:application/octet-stream;base64,/w==\""));
    CHECK(out && strstr(out, "base64,AAAA\""));           /* a data: URI stays */
    CHECK(out && strstr(out, "\"images\":[{\"uri\":\"tex.png\"}]")); /* images are never read */
    CHECK(out && strstr(out, "{\"asset\":") == out);      /* member order kept */
    CHECK(out && strstr(out, "\"x\":0.10000000000000001") != NULL); /* the real as it was (17 digits) */
    free(out);

    /* base64 of 0..4 bytes */
    const char *want[] = {"base64,\"", "base64,YQ==\"", "base64,YWI=\"", "base64,YWJj\"", "base64,YWJjZA==\""};
    for (int k = 0; k <= 4; k++) {
        srv_file_part p = {"a.bin", "abcd", (size_t)k};
        out = embed("{\"buffers\":[{\"uri\":\"a.bin\"}]}", &p, 1, &s, &e, NULL);
        CHECK(s == CM_OK && out && strstr(out, want[k]));
        free(out);
    }

    /* refusals */
    srv_file_part one = {"scene.bin", "x", 1};
    out = embed("{\"buffers\":[{\"uri\":\"data:,\"},{\"uri\":\"other.bin\"}]}", &one, 1, &s, &e, NULL);
    CHECK(s == CM_ERR_UNSUPPORTED && !out);
    CHECK(strstr(e.message, "buffers[1].uri \"other.bin\"") && strstr(e.message, "\"scene.bin\""));
    CHECK_EQ_INT((int)e.index, 1);
    printf("  %s\n", e.message);
    out = embed("{\"buffers\":[{\"uri\":\"a%2\"}]}", &one, 1, &s, &e, NULL);
    CHECK(s == CM_ERR_UNSUPPORTED && strstr(e.message, "percent"));
    out = embed("{\"buffers\":[{\"uri\":\"a%00b\"}]}", &one, 1, &s, &e, NULL);
    CHECK(s == CM_ERR_UNSUPPORTED);
    out = embed("{\"buffers\":[{\"uri\":\"/etc/passwd\"}]}", &one, 1, &s, &e, NULL);
    CHECK(s == CM_ERR_UNSUPPORTED && strstr(e.message, "/etc/passwd")); /* never opened: just not a part */
    out = embed("{\"buffers\": [", &one, 1, &s, &e, NULL);
    CHECK(s == CM_ERR_PARSE && strstr(e.message, "not JSON"));
    out = embed("{\"buffers\":{}}", &one, 1, &s, &e, NULL);
    CHECK(s == CM_ERR_PARSE);
    return cm_test_finish("test_server_gltf_files");
}
