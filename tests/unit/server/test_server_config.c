/* test_server_config.c - server/config.c: defaults, environment variables,
 * flags winning over them, both flag spellings, sizes and durations with
 * suffixes, and the refusals. */
#include "../../../server/config.c"
#include "testlib.h"
#include <stdlib.h>
#include <string.h>

static int load(srv_config *c, int argc, char **argv)
{
    char msg[256] = "";
    FILE *sink = fopen("/dev/null", "w");
    int rc = srv_config_load(c, argc, argv, sink ? sink : stdout, msg, sizeof msg);
    if (sink) fclose(sink);
    if (rc < 0) CHECK(msg[0] != 0);
    return rc;
}

int main(void)
{
    int64_t sz;
    double d;
    CHECK(srv_parse_size("256M", &sz) == 0 && sz == 256LL << 20);
    CHECK(srv_parse_size("1.5K", &sz) == 0 && sz == 1536);
    CHECK(srv_parse_size("2GiB", &sz) == 0 && sz == 2LL << 30);
    CHECK(srv_parse_size("100", &sz) == 0 && sz == 100);
    CHECK(srv_parse_size("7MB", &sz) == 0 && sz == 7LL << 20);
    CHECK(srv_parse_size("12Q", &sz) == -1);
    CHECK(srv_parse_size("-1", &sz) == -1);
    CHECK(srv_parse_size("", &sz) == -1);
    CHECK(srv_parse_duration("90", &d) == 0 && d == 90);
    CHECK(srv_parse_duration("90s", &d) == 0 && d == 90);
    CHECK(srv_parse_duration("1.5h", &d) == 0 && d == 5400);
    CHECK(srv_parse_duration("10m", &d) == 0 && d == 600);
    CHECK(srv_parse_duration("1d", &d) == 0 && d == 86400);
    CHECK(srv_parse_duration("5x", &d) == -1);
    CHECK(srv_parse_duration("5ms", &d) == -1);
    CHECK(srv_parse_duration("-3", &d) == -1);

    srv_config c;
    unsetenv("CIRCLEMAPD_WORKERS");
    unsetenv("CIRCLEMAPD_LISTEN");
    char *none[] = {"circlemapd", NULL};
    CHECK_EQ_INT(load(&c, 1, none), 0);
    CHECK(!strcmp(c.listen, "127.0.0.1:8080"));
    CHECK(!strcmp(c.data_dir, "./data"));
    CHECK_EQ_INT(c.max_upload, 256LL << 20);
    CHECK_EQ_INT(c.max_faces, 5000000);
    CHECK_EQ_INT(c.queue_length, 64);
    CHECK(c.workers >= 1);
    CHECK_NEAR(c.result_ttl, 86400, 0);
    CHECK_NEAR(c.max_wait, 60, 0);

    setenv("CIRCLEMAPD_WORKERS", "3", 1);
    setenv("CIRCLEMAPD_QUEUE_LENGTH", "9", 1);
    setenv("CIRCLEMAPD_LISTEN", "0.0.0.0:9000", 1);
    char *args[] = {"circlemapd", "--queue-length", "5", "--max-upload=1M", "--data-dir", "/tmp/x", NULL};
    CHECK_EQ_INT(load(&c, 6, args), 0);
    CHECK_EQ_INT(c.workers, 3);       /* from the environment */
    CHECK_EQ_INT(c.queue_length, 5);  /* the flag wins */
    CHECK_EQ_INT(c.max_upload, 1 << 20);
    CHECK(!strcmp(c.listen, "0.0.0.0:9000"));
    CHECK(!strcmp(c.data_dir, "/tmp/x"));

    setenv("CIRCLEMAPD_WORKERS", "zero", 1);
    CHECK_EQ_INT(load(&c, 1, none), -1); /* a bad variable is an error, not ignored */
    unsetenv("CIRCLEMAPD_WORKERS");
    unsetenv("CIRCLEMAPD_QUEUE_LENGTH");
    unsetenv("CIRCLEMAPD_LISTEN");

    char *bad1[] = {"circlemapd", "--workers", "0", NULL};
    CHECK_EQ_INT(load(&c, 3, bad1), -1);
    char *bad2[] = {"circlemapd", "--nope", NULL};
    CHECK_EQ_INT(load(&c, 2, bad2), -1);
    char *bad3[] = {"circlemapd", "--workers", NULL};
    CHECK_EQ_INT(load(&c, 2, bad3), -1);
    char *bad4[] = {"circlemapd", "stray", NULL};
    CHECK_EQ_INT(load(&c, 2, bad4), -1);
    char *bad5[] = {"circlemapd", "--tls-cert", "c.pem", NULL};
    CHECK_EQ_INT(load(&c, 3, bad5), -1);
    char *help[] = {"circlemapd", "--help", NULL};
    CHECK_EQ_INT(load(&c, 2, help), 1);
    char *ver[] = {"circlemapd", "--version", NULL};
    CHECK_EQ_INT(load(&c, 2, ver), 1);
    return cm_test_finish("test_server_config");
}
