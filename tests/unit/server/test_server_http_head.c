/* test_server_http_head.c - server/http_head.c: heads that pass (with a
 * pipelined body, leading empty lines, HTTP/1.0 without Host), heads that
 * are not complete yet, and every refusal with its status and code: the
 * request line, bare LF/CR, NUL, fields, Host, Content-Length and
 * Transfer-Encoding (smuggling), the limits (414, 431) and versions (505). */
#include "../../../server/http_head.c"
#include "testlib.h"

static srv_head_verdict V;

static srv_head_result check(const char *s)
{
    return srv_head_check(s, strlen(s), NULL, &V);
}

static void refused(const char *s, int status, const char *code)
{
    srv_head_result r = check(s);
    CHECK_EQ_INT(r, SRV_HEAD_REFUSED);
    CHECK_EQ_INT(V.status, status);
    CHECK(V.code && !strcmp(V.code, code));
    CHECK(V.message[0] != 0);
    printf("  %d %s: %s\n", V.status, V.code ? V.code : "?", V.message);
}

int main(void)
{
    const char *get = "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";
    CHECK_EQ_INT(check(get), SRV_HEAD_OK);
    CHECK_EQ_INT((int)V.head_len, (int)strlen(get));
    CHECK(!strcmp(V.method, "GET") && !strcmp(V.path, "/healthz"));
    const char *post = "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\n\r\nv 0";
    CHECK_EQ_INT(check(post), SRV_HEAD_OK);
    CHECK_EQ_INT((int)V.head_len, (int)strlen(post) - 3);
    CHECK_EQ_INT(check("\r\n\r\nGET / HTTP/1.0\r\n\r\n"), SRV_HEAD_OK);
    CHECK_EQ_INT(check("GET / HTTP/1.1\r\nhost:x\r\nX-Empty:\r\n\r\n"), SRV_HEAD_OK);
    CHECK_EQ_INT(check("POST / HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: Chunked\r\n\r\n"), SRV_HEAD_OK);
    /* not complete yet: every prefix of a good head */
    for (size_t n = 0; n < strlen(get); n++) CHECK_EQ_INT(srv_head_check(get, n, NULL, &V), SRV_HEAD_INCOMPLETE);
    CHECK_EQ_INT(check("GET /healthz HTTP/1.1\r"), SRV_HEAD_INCOMPLETE);

    refused("GARBAGE\r\n\r\n", 400, "bad_request");
    refused("GET  / HTTP/1.1\r\nHost: x\r\n\r\n", 400, "bad_request");
    refused("GET / HTTP/1.1 \r\nHost: x\r\n\r\n", 400, "bad_request");
    refused("GET / HTTP/1.1\nHost: x\r\n\r\n", 400, "bad_request");
    refused("GET / HTTP/1.1\r\nHost: x\rX: y\r\n\r\n", 400, "bad_request");
    CHECK_EQ_INT(srv_head_check("GET / HTTP/1.1\r\nHost: \0\r\n\r\n", 28, NULL, &V), SRV_HEAD_REFUSED);
    CHECK_EQ_INT(V.status, 400);
    refused("GET / HTTP/1.1\r\nHost: x\r\nX-A : 1\r\n\r\n", 400, "bad_request");
    refused("GET / HTTP/1.1\r\nHost: x\r\nno colon\r\n\r\n", 400, "bad_request");
    refused("GET / HTTP/1.1\r\nHost: x\r\nX: 1\r\n 2\r\n\r\n", 400, "bad_request");
    refused("GET / HTTP/1.1\r\nHost: x\r\nX: a\x01b\r\n\r\n", 400, "bad_request");
    refused("GET / HTTP/1.1\r\n\r\n", 400, "bad_request");
    refused("GET / HTTP/1.1\r\nHost: a\r\nHost: b\r\n\r\n", 400, "bad_request");
    refused("GET http://x/ HTTP/1.1\r\nHost: x\r\n\r\n", 400, "bad_request");
    refused("GET /a%00b HTTP/1.1\r\nHost: x\r\n\r\n", 400, "bad_request");
    refused("GET /?spec=%00 HTTP/1.1\r\nHost: x\r\n\r\n", 400, "bad_request");
    refused("GET /\x7f HTTP/1.1\r\nHost: x\r\n\r\n", 400, "bad_request");
    refused("POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\nContent-Length: 3\r\n\r\n", 400, "bad_request");
    refused("POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 3, 3\r\n\r\n", 400, "bad_request");
    refused("POST / HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\n", 400, "bad_request");
    refused("POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999999999999999\r\n\r\n", 400, "bad_request");
    refused("POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\nTransfer-Encoding: chunked\r\n\r\n", 400, "bad_request");
    refused("POST / HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\nTransfer-Encoding: chunked\r\n\r\n", 400,
            "bad_request");
    refused("POST / HTTP/1.0\r\nTransfer-Encoding: chunked\r\n\r\n", 400, "bad_request");
    refused("POST / HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: gzip, chunked\r\n\r\n", 501, "not_implemented");
    refused("GET / HTTP/2.0\r\n\r\n", 505, "http_version_not_supported");
    refused("GET / HTTP/0.9\r\n\r\n", 505, "http_version_not_supported");
    refused("GET / HTTPS/1.1\r\n\r\n", 400, "bad_request");

    /* limits: a target over 8192 bytes is refused before the line ends; a
     * head over 16384 bytes before it ends; more than 100 fields */
    static char big[40000];
    memset(big, 'a', sizeof big);
    memcpy(big, "GET /", 5);
    CHECK_EQ_INT(srv_head_check(big, 9000, NULL, &V), SRV_HEAD_REFUSED);
    CHECK_EQ_INT(V.status, 414);
    memcpy(big, "GET / HTTP/1.1\r\nHost: x\r\nX: ", 28);
    CHECK_EQ_INT(srv_head_check(big, 16000, NULL, &V), SRV_HEAD_INCOMPLETE);
    CHECK_EQ_INT(srv_head_check(big, 17000, NULL, &V), SRV_HEAD_REFUSED);
    CHECK_EQ_INT(V.status, 431);
    char many[8192] = "GET / HTTP/1.1\r\nHost: x\r\n";
    for (int i = 0; i < 101; i++) snprintf(many + strlen(many), sizeof many - strlen(many), "X-%d: 1\r\n", i);
    strcat(many, "\r\n");
    refused(many, 431, "header_too_large");
    srv_head_limits small = {64, 16, 2};
    CHECK_EQ_INT(srv_head_check("GET /0123456789abcdefg HTTP/1.1\r\n", 33, &small, &V), SRV_HEAD_REFUSED);
    CHECK_EQ_INT(V.status, 414);
    return cm_test_finish("test_server_http_head");
}
