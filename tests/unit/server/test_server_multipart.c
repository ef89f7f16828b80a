/* test_server_multipart.c - server/multipart.c: the boundary parameter,
 * parts with names, file names and types, binary data that contains CR, LF
 * and partial boundaries, preamble and epilogue, the malformed bodies
 * that must be refused, and counting parts that share a name. */
#include "../../../server/multipart.c"
#include "../../../server/util.c"
#include "testlib.h"
#include <string.h>

static int parse(const char *b, const char *body, size_t len, srv_part *parts, size_t *n)
{
    char msg[256];
    int rc = srv_multipart_parse(b, body, len, parts, 8, n, msg, sizeof msg);
    if (rc) fprintf(stderr, "  (refused: %s)\n", msg);
    return rc;
}

int main(void)
{
    char b[80];
    CHECK_EQ_INT(srv_multipart_boundary("multipart/form-data; boundary=abc123", b, sizeof b), 0);
    CHECK(!strcmp(b, "abc123"));
    CHECK_EQ_INT(srv_multipart_boundary("Multipart/Form-Data;boundary=\"a b;c\"", b, sizeof b), 0);
    CHECK(!strcmp(b, "a b;c"));
    CHECK_EQ_INT(srv_multipart_boundary("multipart/form-data; charset=x; boundary=q", b, sizeof b), 0);
    CHECK(!strcmp(b, "q"));
    CHECK_EQ_INT(srv_multipart_boundary("multipart/form-data", b, sizeof b), -1);
    CHECK_EQ_INT(srv_multipart_boundary("multipart/mixed; boundary=x", b, sizeof b), -1);
    CHECK_EQ_INT(srv_multipart_boundary("multipart/form-dataX; boundary=x", b, sizeof b), -1);
    CHECK_EQ_INT(srv_multipart_boundary("multipart/form-data; boundary=", b, sizeof b), -1);
    char longb[200] = "multipart/form-data; boundary=";
    memset(longb + strlen(longb), 'x', 71);
    CHECK_EQ_INT(srv_multipart_boundary(longb, b, sizeof b), -1); /* RFC 2046: at most 70 */

    /* two parts, binary data with CRLF, "--" and a near-boundary inside */
    static const char body[] =
        "preamble to ignore\r\n"
        "--XyZ\r\n"
        "Content-Disposition: form-data; name=\"mesh\"; filename=\"a b.obj\"\r\n"
        "content-type: model/obj\r\n"
        "\r\n"
        "v 0 0 0\r\n--XY\r\n--XyQ\0bin\r\n"
        "\r\n--XyZ  \r\n"
        "Content-Disposition: form-data; name=spec\r\n"
        "\r\n"
        "{\"boundary\":\"disk\"}"
        "\r\n--XyZ--\r\nepilogue";
    srv_part parts[8];
    size_t n = 0;
    CHECK_EQ_INT(parse("XyZ", body, sizeof body - 1, parts, &n), 0);
    CHECK_EQ_INT(n, 2);
    const srv_part *m = srv_multipart_find(parts, n, "mesh"), *s = srv_multipart_find(parts, n, "spec");
    CHECK(m && s);
    if (m && s) {
        static const char want[] = "v 0 0 0\r\n--XY\r\n--XyQ\0bin\r\n";
        CHECK_EQ_INT(m->len, sizeof want - 1);
        CHECK(m->len == sizeof want - 1 && !memcmp(m->data, want, m->len));
        CHECK(!strcmp(m->filename, "a b.obj"));
        CHECK(!strcmp(m->content_type, "model/obj"));
        CHECK_EQ_INT(s->len, 19);
        CHECK(!memcmp(s->data, "{\"boundary\":\"disk\"}", 19));
        CHECK(!strcmp(s->filename, ""));
        CHECK(!strcmp(s->content_type, ""));
    }
    CHECK(srv_multipart_find(parts, n, "other") == NULL);

    /* an empty part is fine */
    static const char empty[] = "--b\r\nContent-Disposition: form-data; name=\"x\"\r\n\r\n\r\n--b--";
    CHECK_EQ_INT(parse("b", empty, sizeof empty - 1, parts, &n), 0);
    CHECK_EQ_INT(n, 1);
    CHECK_EQ_INT(parts[0].len, 0);

    /* refusals */
    static const char *bad[] = {
        "no boundary at all",
        "--b\r\nContent-Disposition: form-data; name=\"x\"\r\n\r\ndata without an end",
        "--b\r\nContent-Disposition: form-data; name=\"x\"\r\n",                /* headers never end */
        "--b\r\nContent-Type: text/plain\r\n\r\nx\r\n--b--",                      /* no disposition */
        "--b\r\nContent-Disposition: attachment; name=\"x\"\r\n\r\nx\r\n--b--",   /* not form-data */
        "--b\r\nContent-Disposition: form-data\r\n\r\nx\r\n--b--",               /* no name */
        "--b\r\nbroken header line\r\n\r\nx\r\n--b--",                             /* no colon */
        "--bjunk\r\nContent-Disposition: form-data; name=\"x\"\r\n\r\nx\r\n--b--", /* delimiter line */
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char msg[256] = "";
        int rc = srv_multipart_parse("b", bad[i], strlen(bad[i]), parts, 8, &n, msg, sizeof msg);
        CHECK_EQ_INT(rc, -1);
        CHECK(msg[0] != 0);
    }
    /* more parts than room */
    static const char three[] = "--b\r\nContent-Disposition: form-data; name=a\r\n\r\n1\r\n"
                                "--b\r\nContent-Disposition: form-data; name=b\r\n\r\n2\r\n"
                                "--b\r\nContent-Disposition: form-data; name=c\r\n\r\n3\r\n--b--";
    char msg[256];
    CHECK_EQ_INT(srv_multipart_parse("b", three, sizeof three - 1, parts, 2, &n, msg, sizeof msg), -1);
    CHECK_EQ_INT(srv_multipart_parse("b", three, sizeof three - 1, parts, 3, &n, msg, sizeof msg), 0);
    CHECK_EQ_INT(n, 3);
    CHECK(n == 3 && parts[2].len == 1 && parts[2].data[0] == '3');

    /* two parts with one name parse (RFC 7578 allows it); srv_multipart_count
     * tells the caller, which refuses a second "mesh" or "spec" */
    static const char twice[] = "--b\r\nContent-Disposition: form-data; name=mesh; filename=a.obj\r\n\r\nA\r\n"
                                "--b\r\nContent-Disposition: form-data; name=spec\r\n\r\n{}\r\n"
                                "--b\r\nContent-Disposition: form-data; name=\"mesh\"; filename=b.obj\r\n\r\nB\r\n--b--";
    CHECK_EQ_INT(parse("b", twice, sizeof twice - 1, parts, &n), 0);
    CHECK_EQ_INT(n, 3);
    CHECK_EQ_INT(srv_multipart_count(parts, n, "mesh"), 2);
    CHECK_EQ_INT(srv_multipart_count(parts, n, "spec"), 1);
    CHECK_EQ_INT(srv_multipart_count(parts, n, "other"), 0);
    CHECK_EQ_INT(srv_multipart_count(parts, 0, "mesh"), 0);
    m = srv_multipart_find(parts, n, "mesh");
    CHECK(m && m->len == 1 && m->data[0] == 'A' && !strcmp(m->filename, "a.obj"));
    /* names compare exactly: "Mesh" is another name (form field names are case-sensitive) */
    static const char cased[] = "--b\r\nContent-Disposition: form-data; name=mesh\r\n\r\nA\r\n"
                                "--b\r\nContent-Disposition: form-data; name=Mesh\r\n\r\nB\r\n--b--";
    CHECK_EQ_INT(parse("b", cased, sizeof cased - 1, parts, &n), 0);
    CHECK_EQ_INT(srv_multipart_count(parts, n, "mesh"), 1);
    return cm_test_finish("test_server_multipart");
}
