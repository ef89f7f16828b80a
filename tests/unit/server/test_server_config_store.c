/* test_server_config_store.c - server/config.c's store settings: --store
 * dir:PATH sets the data directory (so --data-dir and dir: are one
 * thing), redis:// and rediss:// pass to the store (which refuses rediss://
 * itself, saying why), anything else is refused; CIRCLEMAPD_STORE; the
 * password file only with a Redis store; --redis-timeout above 0. */
#include "../../../server/config.c"
#include "testlib.h"
#include <stdlib.h>
#include <string.h>

static int load(srv_config *c, int argc, char **argv, char *msg, size_t n)
{
    FILE *sink = fopen("/dev/null", "w");
    msg[0] = 0;
    int rc = srv_config_load(c, argc, argv, sink ? sink : stdout, msg, n);
    if (sink) fclose(sink);
    return rc;
}

int main(void)
{
    srv_config c;
    char msg[256];
    unsetenv("CIRCLEMAPD_STORE");
    char *a0[] = {"circlemapd", NULL};
    CHECK(load(&c, 1, a0, msg, sizeof msg) == 0);
    CHECK(!strcmp(c.store, "") && !strcmp(c.data_dir, "./data"));
    CHECK_NEAR(c.redis_timeout, 5.0, 0);

    char *a1[] = {"circlemapd", "--store", "dir:/tmp/elsewhere", NULL};
    CHECK(load(&c, 3, a1, msg, sizeof msg) == 0 && !strcmp(c.data_dir, "/tmp/elsewhere"));

    char *a2[] = {"circlemapd", "--store=redis://127.0.0.1:6390/3", "--redis-password-file", "/run/pw",
                  "--redis-timeout", "250ms", NULL};
    CHECK(load(&c, 5, a2, msg, sizeof msg) == -1); /* 250ms is not a duration of config.h */
    char *a3[] = {"circlemapd", "--store=redis://127.0.0.1:6390/3", "--redis-password-file", "/run/pw",
                  "--redis-timeout", "0.25", NULL};
    CHECK(load(&c, 6, a3, msg, sizeof msg) == 0);
    CHECK(!strcmp(c.store, "redis://127.0.0.1:6390/3") && !strcmp(c.redis_password_file, "/run/pw"));
    CHECK_NEAR(c.redis_timeout, 0.25, 1e-12);
    CHECK(!strcmp(c.data_dir, "./data")); /* the spool's */

    char *a4[] = {"circlemapd", "--store", "rediss://redis:6379", NULL};
    CHECK(load(&c, 3, a4, msg, sizeof msg) == 0); /* refused by the store, with the reason */

    char *a5[] = {"circlemapd", "--store", "s3://bucket", NULL};
    CHECK(load(&c, 3, a5, msg, sizeof msg) == -1 && strstr(msg, "dir:PATH") && strstr(msg, "redis://"));
    char *a6[] = {"circlemapd", "--store", "dir:", NULL};
    CHECK(load(&c, 3, a6, msg, sizeof msg) == -1 && strstr(msg, "path"));
    char *a7[] = {"circlemapd", "--redis-password-file", "/run/pw", NULL};
    CHECK(load(&c, 3, a7, msg, sizeof msg) == -1 && strstr(msg, "--store redis"));
    char *a8[] = {"circlemapd", "--store", "redis://r", "--redis-timeout", "0", NULL};
    CHECK(load(&c, 5, a8, msg, sizeof msg) == -1 && strstr(msg, "--redis-timeout"));

    setenv("CIRCLEMAPD_STORE", "redis://from-env:7000", 1);
    CHECK(load(&c, 1, a0, msg, sizeof msg) == 0 && !strcmp(c.store, "redis://from-env:7000"));
    CHECK(load(&c, 3, a1, msg, sizeof msg) == 0 && !strcmp(c.store, "dir:/tmp/elsewhere")); /* the flag wins */
    unsetenv("CIRCLEMAPD_STORE");
    return cm_test_finish("test_server_config_store");
}
