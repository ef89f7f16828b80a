/* test_server_redis_conn.c - server/redis_conn.c without a server: the
 * URL parser (host, port, database, IPv6, the defaults) and its refusals
 * (rediss:// named as unsupported for want of TLS in hiredis 0.14, a
 * password in the URL, bad ports and databases, trailing text), the
 * password file (first line only, empty refused, the message never holding
 * the content), and a pool that cannot connect failing fast, marked
 * unavailable, within the backoff instead of the connect timeout. */
#include "../../../server/redis_conn.c"
#include "../../../server/util.c"
#include "testlib.h"
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <netinet/in.h>
#include <unistd.h>

static int parses(const char *url, const char *host, int port, int db)
{
    srv_redis_url u;
    cm_error err;
    if (srv_redis_url_parse(url, &u, &err) != CM_OK) {
        fprintf(stderr, "'%s' refused: %s\n", url, err.message);
        return 0;
    }
    return !strcmp(u.host, host) && u.port == port && u.db == db;
}

static int refused(const char *url, const char *needle)
{
    srv_redis_url u;
    cm_error err;
    cm_error_clear(&err);
    if (srv_redis_url_parse(url, &u, &err) == CM_OK) return 0;
    if (err.status != CM_ERR_BAD_OPTION) return 0;
    if (needle && !strstr(err.message, needle)) {
        fprintf(stderr, "'%s': message '%s' lacks '%s'\n", url, err.message, needle);
        return 0;
    }
    return 1;
}

int main(void)
{
    CHECK(parses("redis://127.0.0.1:6380/2", "127.0.0.1", 6380, 2));
    CHECK(parses("redis://redis", "redis", 6379, 0));
    CHECK(parses("redis://redis/", "redis", 6379, 0));
    CHECK(parses("redis://redis.default.svc:7000", "redis.default.svc", 7000, 0));
    CHECK(parses("redis://[::1]:6390/15", "::1", 6390, 15));
    CHECK(parses("redis://[fe80::1]", "fe80::1", 6379, 0));
    CHECK(refused("rediss://redis:6379", "TLS"));
    CHECK(refused("rediss://redis:6379", "hiredis"));
    CHECK(refused("http://redis:6379", "redis://"));
    CHECK(refused("redis://:secret@redis:6379", "--redis-password-file"));
    CHECK(refused("redis://user:secret@redis", "--redis-password-file"));
    CHECK(refused("redis://", "no host"));
    CHECK(refused("redis://:6379", "no host"));
    CHECK(refused("redis://redis:0", "port"));
    CHECK(refused("redis://redis:65536", "port"));
    CHECK(refused("redis://redis:x", "port"));
    CHECK(refused("redis://redis:6379/x", "database"));
    CHECK(refused("redis://redis:6379/-1", "database"));
    CHECK(refused("redis://redis:6379/1/2", "database"));
    CHECK(refused("redis://redis:6379?db=1", "unexpected"));
    CHECK(refused("redis://[::1", "IPv6"));
    CHECK(refused(NULL, NULL));

    /* the password file */
    char dir[] = "/tmp/cm-redis-conn.XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char path[128];
    snprintf(path, sizeof path, "%s/pw", dir);
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (f) {
        fputs("s3cret-value\nsecond line\n", f);
        fclose(f);
    }
    char *pw = NULL;
    cm_error err;
    CHECK(srv_redis_read_password(path, &pw, &err) == CM_OK && pw && !strcmp(pw, "s3cret-value"));
    free(pw);
    f = fopen(path, "w");
    if (f) {
        fputs("\n", f);
        fclose(f);
    }
    CHECK(srv_redis_read_password(path, &pw, &err) == CM_ERR_BAD_OPTION && pw == NULL);
    CHECK(strstr(err.message, "empty") != NULL);
    unlink(path);
    CHECK(srv_redis_read_password(path, &pw, &err) == CM_ERR_BAD_OPTION && strstr(err.message, path));
    rmdir(dir);

    /* nothing listens on a port just closed: the first command fails with
     * the connect error, the next ones at once (backoff), all marked */
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t al = sizeof a;
    CHECK(bind(fd, (struct sockaddr *)&a, sizeof a) == 0 && getsockname(fd, (struct sockaddr *)&a, &al) == 0);
    close(fd);
    char url[64];
    snprintf(url, sizeof url, "redis://127.0.0.1:%d", ntohs(a.sin_port));
    srv_redis_url u;
    srv_redis *r = NULL;
    CHECK(srv_redis_url_parse(url, &u, &err) == CM_OK);
    CHECK(srv_redis_create(&u, "pw-not-in-messages", 2.0, 2, &r, &err) == CM_OK);
    redisReply *rep = NULL;
    CHECK(srv_redis_commandv(r, 1, &rep, &err, 1, "PING") == CM_ERR_IO && rep == NULL);
    CHECK(srv_store_unavailable(&err));
    CHECK(strstr(err.message, "unreachable") != NULL);
    CHECK(strstr(err.message, "pw-not-in-messages") == NULL);
    int64_t t0 = srv_mono_us();
    for (int i = 0; i < 100; i++) CHECK(srv_redis_commandv(r, 1, &rep, &err, 1, "PING") == CM_ERR_IO);
    CHECK_LE((double)(srv_mono_us() - t0), 50000.0); /* no network while backing off */
    CHECK(strstr(err.message, "next attempt") != NULL);
    CHECK(srv_store_unavailable(&err));
    srv_redis_free(r);
    srv_redis_free(NULL);
    return cm_test_finish("test_server_redis_conn");
}
