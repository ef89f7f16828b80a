/* test_server_store_redis.c - server/store_redis.c on a real redis-server
 * that the test starts on a free loopback port in a temporary directory
 * (appendonly yes, appendfsync always) and stops at the end; skipped (77)
 * when redis-server is not installed (scripts/install-deps.sh installs it).
 *
 * Checks the contract of store.h: records and blobs round-trip and are
 * replaced whole (blobs of several chunks with a small chunk size, and the
 * old version's chunks gone after a replace); a job is listed exactly when
 * it has a record; blobs without a record carry an expiry that the record
 * removes; delete_blob and delete_job leave no key of the job behind;
 * absent things read as NULL; bad ids and names are refused; threads
 * writing different jobs at once; a Redis over its maxmemory refuses
 * writes as unavailable (check_writable too) while reads go on; a paused
 * Redis (SIGSTOP) fails a command within the timeout, marked unavailable,
 * and works again after SIGCONT; a Redis killed and restarted on the same
 * port and directory still has every acknowledged write (the AOF) and is
 * reconnected to after the backoff; a password: the wrong one refused
 * without showing it, the right one accepted. */
#include "../../../server/store_redis.c"
#include "../../../server/redis_conn.c"
#include "../../../server/util.c"
#include "testlib.h"
#include <fcntl.h>
#include <netinet/in.h>
#include <pthread.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

/* store_fs.c's, which is not linked here */
void srv_store_close(srv_store *s)
{
    if (!s) return;
    s->ops->close(s->impl);
    free(s);
}

static char DIR_[] = "/tmp/cm-store-redis.XXXXXX";
static int PORT;
static pid_t REDIS = -1;

static int free_port(void)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t al = sizeof a;
    int port = -1;
    if (bind(fd, (struct sockaddr *)&a, sizeof a) == 0 && getsockname(fd, (struct sockaddr *)&a, &al) == 0)
        port = ntohs(a.sin_port);
    close(fd);
    return port;
}

/* A raw connection for looking behind the store's back. */
static redisContext *raw(void)
{
    struct timeval tv = {2, 0};
    redisContext *c = redisConnectWithTimeout("127.0.0.1", PORT, tv);
    if (c && c->err) {
        redisFree(c);
        return NULL;
    }
    return c;
}

static long long raw_int(const char *cmd, const char *arg)
{
    redisContext *c = raw();
    if (!c) return -999;
    redisReply *r = redisCommand(c, cmd, arg);
    long long v = r && r->type == REDIS_REPLY_INTEGER ? r->integer : r && r->type == REDIS_REPLY_ARRAY ? (long long)r->elements : -998;
    if (r) freeReplyObject(r);
    redisFree(c);
    return v;
}

static void raw_cmd(const char *cmd)
{
    redisContext *c = raw();
    if (!c) return;
    redisReply *r = redisCommand(c, cmd);
    if (r) freeReplyObject(r);
    redisFree(c);
}

static int start_redis(void)
{
    char port[16];
    snprintf(port, sizeof port, "%d", PORT);
    REDIS = fork();
    if (REDIS == 0) {
        int nul = open("/dev/null", O_WRONLY);
        if (nul >= 0) { dup2(nul, 1); dup2(nul, 2); }
        execlp("redis-server", "redis-server", "--port", port, "--bind", "127.0.0.1", "--dir", DIR_,
               "--appendonly", "yes", "--appendfsync", "always", "--save", "", "--daemonize", "no",
               (char *)NULL);
        _exit(127);
    }
    for (int i = 0; i < 100; i++) {
        redisContext *c = raw();
        if (c) {
            redisReply *r = redisCommand(c, "PING");
            int ok = r && r->type == REDIS_REPLY_STATUS;
            if (r) freeReplyObject(r);
            redisFree(c);
            if (ok) return 0;
        }
        int st;
        if (waitpid(REDIS, &st, WNOHANG) == REDIS) { REDIS = -1; return -1; }
        usleep(50000);
    }
    return -1;
}

static void stop_redis(int sig)
{
    if (REDIS <= 0) return;
    kill(REDIS, sig);
    waitpid(REDIS, NULL, 0);
    REDIS = -1;
}

static srv_store *open_store(const char *password, size_t chunk, cm_error *err)
{
    char url[64];
    snprintf(url, sizeof url, "redis://127.0.0.1:%d/0", PORT);
    srv_store_redis_options o = {url, password, 1.0, 4, chunk, NULL, 0};
    srv_store *s = NULL;
    char dur[256];
    if (srv_store_redis_open(&o, &s, dur, sizeof dur, err) != CM_OK) return NULL;
    CHECK(strstr(dur, "appendfsync always") != NULL);
    return s;
}

static int same_blob(srv_store *s, const char *id, const char *name, const char *want, size_t n)
{
    char *d = NULL;
    size_t len = 0;
    cm_error err;
    if (srv_store_get_blob(s, id, name, &d, &len, &err) != CM_OK || !d) return 0;
    int ok = len == n && memcmp(d, want, n) == 0 && d[len] == 0;
    free(d);
    return ok;
}

typedef struct writer { srv_store *s; int k; int bad; } writer;

static void *write_many(void *arg)
{
    writer *w = arg;
    for (int i = 0; i < 20; i++) {
        char id[33], data[64];
        snprintf(id, sizeof id, "%08x%024d", 0xab000000u + (unsigned)w->k, i);
        snprintf(data, sizeof data, "{\"writer\": %d, \"i\": %d}", w->k, i);
        cm_error err;
        if (srv_store_put_blob(w->s, id, "mesh", data, strlen(data), &err) != CM_OK ||
            srv_store_put_record(w->s, id, data, strlen(data), &err) != CM_OK || !same_blob(w->s, id, "mesh", data, strlen(data)))
            w->bad++;
    }
    return NULL;
}

int main(void)
{
    if (system("command -v redis-server >/dev/null 2>&1") != 0) {
        printf("test_server_store_redis: redis-server is not installed (scripts/install-deps.sh): skipped\n");
        return CM_TEST_SKIP;
    }
    signal(SIGPIPE, SIG_IGN);
    CHECK(mkdtemp(DIR_) != NULL);
    PORT = free_port();
    if (start_redis() != 0) {
        fprintf(stderr, "redis-server did not start on port %d\n", PORT);
        return 1;
    }
    cm_error err;
    srv_store *s = open_store(NULL, 1000, &err);
    CHECK(s != NULL);
    if (!s) { stop_redis(SIGKILL); return cm_test_finish("test_server_store_redis"); }
    CHECK(!strcmp(s->ops->name, "redis"));
    const char *A = "0123456789abcdef0123456789abcdef", *B = "fedcba9876543210fedcba9876543210";

    /* absent */
    char *d = (char *)1;
    size_t len = 7;
    CHECK(srv_store_get_record(s, A, &d, &len, &err) == CM_OK && d == NULL);
    d = (char *)1;
    CHECK(srv_store_get_blob(s, A, "mesh", &d, &len, &err) == CM_OK && d == NULL);
    CHECK(srv_store_delete_job(s, A, &err) == CM_OK);
    CHECK(srv_store_delete_blob(s, A, "mesh", &err) == CM_OK);

    /* a blob of 10.5 chunks before the record: listed only with its record,
     * expiring until then */
    size_t big = 10500;
    char *blob = malloc(big), *blob2 = malloc(2 * big);
    for (size_t i = 0; i < big; i++) blob[i] = (char)(i * 7919 % 251);
    for (size_t i = 0; i < 2 * big; i++) blob2[i] = (char)(i * 31 % 253);
    CHECK(srv_store_put_blob(s, A, "mesh", blob, big, &err) == CM_OK);
    CHECK(same_blob(s, A, "mesh", blob, big));
    char **ids = NULL;
    size_t n = 9;
    CHECK(srv_store_list_records(s, &ids, &n, &err) == CM_OK && n == 0);
    free(ids);
    CHECK(raw_int("PTTL %s", "cm:job:0123456789abcdef0123456789abcdef:blobs") > 0);
    CHECK_EQ_INT(raw_int("KEYS %s", "cm:job:0123456789abcdef0123456789abcdef:chunk:*"), 11);
    const char *rec = "{\"state\": \"queued\"}";
    CHECK(srv_store_put_record(s, A, rec, strlen(rec), &err) == CM_OK);
    CHECK_EQ_INT(raw_int("PTTL %s", "cm:job:0123456789abcdef0123456789abcdef:blobs"), -1);
    {
        redisContext *c = raw();
        redisReply *r = c ? redisCommand(c, "KEYS cm:job:%s:chunk:*", A) : NULL;
        int persisted = r && r->type == REDIS_REPLY_ARRAY && r->elements == 11;
        for (size_t i = 0; persisted && i < r->elements; i++) {
            redisReply *t = redisCommand(c, "PTTL %s", r->element[i]->str);
            persisted = t && t->integer == -1;
            if (t) freeReplyObject(t);
        }
        CHECK(persisted);
        if (r) freeReplyObject(r);
        if (c) redisFree(c);
    }
    CHECK(srv_store_list_records(s, &ids, &n, &err) == CM_OK && n == 1 && !strcmp(ids[0], A));
    for (size_t i = 0; i < n; i++) free(ids[i]);
    free(ids);
    CHECK(srv_store_get_record(s, A, &d, &len, &err) == CM_OK && d && len == strlen(rec) && !strcmp(d, rec));
    free(d);

    /* replaced whole, the old chunks gone; an empty blob; a blob of exactly one chunk */
    CHECK(srv_store_put_blob(s, A, "mesh", blob2, 2 * big, &err) == CM_OK);
    CHECK(same_blob(s, A, "mesh", blob2, 2 * big));
    CHECK_EQ_INT(raw_int("KEYS %s", "cm:job:0123456789abcdef0123456789abcdef:chunk:*"), 21);
    CHECK(srv_store_put_blob(s, A, "mesh", blob, 1000, &err) == CM_OK && same_blob(s, A, "mesh", blob, 1000));
    CHECK_EQ_INT(raw_int("KEYS %s", "cm:job:0123456789abcdef0123456789abcdef:chunk:*"), 1);
    CHECK(srv_store_put_blob(s, A, "stats.json", "", 0, &err) == CM_OK && same_blob(s, A, "stats.json", "", 0));
    CHECK(srv_store_put_blob(s, A, "result.obj", blob, big, &err) == CM_OK);
    const char *rec2 = "{\"state\": \"succeeded\"}";
    CHECK(srv_store_put_record(s, A, rec2, strlen(rec2), &err) == CM_OK);
    CHECK(srv_store_get_record(s, A, &d, &len, &err) == CM_OK && d && !strcmp(d, rec2));
    free(d);

    /* bad ids and names */
    CHECK(srv_store_put_record(s, "../etc", "x", 1, &err) == CM_ERR_BAD_OPTION);
    CHECK(srv_store_put_blob(s, A, ".hidden", "x", 1, &err) == CM_ERR_BAD_OPTION);
    CHECK(srv_store_put_blob(s, A, "record.json", "x", 1, &err) == CM_ERR_BAD_OPTION);
    CHECK(srv_store_put_blob(s, A, "a:b", "x", 1, &err) == CM_ERR_BAD_OPTION);
    CHECK(srv_store_get_blob(s, "ABCDEF", "mesh", &d, &len, &err) == CM_ERR_BAD_OPTION);

    /* delete_blob: one goes, the rest stay */
    CHECK(srv_store_delete_blob(s, A, "result.obj", &err) == CM_OK);
    d = (char *)1;
    CHECK(srv_store_get_blob(s, A, "result.obj", &d, &len, &err) == CM_OK && d == NULL);
    CHECK(same_blob(s, A, "mesh", blob, 1000));

    /* a second job; delete_job leaves nothing of A */
    CHECK(srv_store_put_blob(s, B, "mesh", "v 0 0 0\n", 8, &err) == CM_OK);
    CHECK(srv_store_put_record(s, B, rec, strlen(rec), &err) == CM_OK);
    CHECK(srv_store_delete_job(s, A, &err) == CM_OK);
    CHECK_EQ_INT(raw_int("KEYS %s", "cm:job:0123456789abcdef0123456789abcdef*"), 0);
    CHECK(srv_store_list_records(s, &ids, &n, &err) == CM_OK && n == 1 && !strcmp(ids[0], B));
    for (size_t i = 0; i < n; i++) free(ids[i]);
    free(ids);
    CHECK(same_blob(s, B, "mesh", "v 0 0 0\n", 8));

    /* threads at once */
    pthread_t th[4];
    writer w[4];
    for (int k = 0; k < 4; k++) {
        w[k] = (writer){s, k, 0};
        pthread_create(&th[k], NULL, write_many, &w[k]);
    }
    for (int k = 0; k < 4; k++) {
        pthread_join(th[k], NULL);
        CHECK_EQ_INT(w[k].bad, 0);
    }
    CHECK(srv_store_list_records(s, &ids, &n, &err) == CM_OK && n == 81);
    for (size_t i = 0; i < n; i++) free(ids[i]);
    free(ids);

    /* over maxmemory: writes refused as unavailable, reads go on */
    CHECK(srv_store_check_writable(s, &err) == CM_OK);
    raw_cmd("CONFIG SET maxmemory-policy noeviction");
    raw_cmd("CONFIG SET maxmemory 1");
    CHECK(srv_store_check_writable(s, &err) == CM_ERR_IO && srv_store_unavailable(&err) && strstr(err.message, "OOM"));
    CHECK(srv_store_put_record(s, B, rec2, strlen(rec2), &err) == CM_ERR_IO && srv_store_unavailable(&err));
    CHECK(srv_store_get_record(s, B, &d, &len, &err) == CM_OK && d && !strcmp(d, rec)); /* unchanged */
    free(d);
    raw_cmd("CONFIG SET maxmemory 0");
    CHECK(srv_store_check_writable(s, &err) == CM_OK);

    /* paused: a bounded failure, then back */
    kill(REDIS, SIGSTOP);
    int64_t t0 = srv_mono_us();
    CHECK(srv_store_check_writable(s, &err) == CM_ERR_IO && srv_store_unavailable(&err));
    double waited = (double)(srv_mono_us() - t0) / 1e6;
    CHECK_LE(waited, 3.5); /* the 1 s timeout, perhaps twice (connect + command) */
    kill(REDIS, SIGCONT);
    int back = 0;
    for (int i = 0; i < 100 && !back; i++) {
        back = srv_store_check_writable(s, &err) == CM_OK;
        if (!back) usleep(100000);
    }
    CHECK(back);

    /* killed and restarted: the acknowledged writes are there (AOF always) */
    stop_redis(SIGKILL);
    CHECK(srv_store_get_record(s, B, &d, &len, &err) == CM_ERR_IO && srv_store_unavailable(&err) && d == NULL);
    CHECK(start_redis() == 0);
    back = 0;
    for (int i = 0; i < 100 && !back; i++) {
        back = srv_store_get_record(s, B, &d, &len, &err) == CM_OK;
        if (!back) usleep(100000);
    }
    CHECK(back && d && !strcmp(d, rec));
    free(d);
    CHECK(srv_store_list_records(s, &ids, &n, &err) == CM_OK && n == 81);
    for (size_t i = 0; i < n; i++) free(ids[i]);
    free(ids);

    /* --result-ttl by Redis: a final record gives every key of its job the
     * expiry (record, blobs hash, each chunk), a record that is not final
     * none; once they are gone the job is not listed, and the listing takes
     * its id out of the jobs set */
    {
        char url[64];
        snprintf(url, sizeof url, "redis://127.0.0.1:%d/0", PORT);
        srv_store_redis_options o = {url, NULL, 1.0, 2, 1000, NULL, 0.5};
        srv_store *t = NULL;
        CHECK(srv_store_redis_open(&o, &t, NULL, 0, &err) == CM_OK);
        const char *C = "c0ffee00c0ffee00c0ffee00c0ffee00";
        if (t) {
            CHECK(srv_store_put_blob(t, C, "mesh", blob, 2500, &err) == CM_OK);
            CHECK(srv_store_put_record(t, C, rec, strlen(rec), &err) == CM_OK);
            CHECK_EQ_INT(raw_int("PTTL %s", "cm:job:c0ffee00c0ffee00c0ffee00c0ffee00:record"), -1);
            CHECK(srv_store_put_blob(t, C, "result.obj", blob, 1500, &err) == CM_OK);
            CHECK(srv_store_put_record(t, C, rec2, strlen(rec2), &err) == CM_OK);
            long long tr = raw_int("PTTL %s", "cm:job:c0ffee00c0ffee00c0ffee00c0ffee00:record");
            CHECK(tr > 0 && tr <= 500);
            CHECK(raw_int("PTTL %s", "cm:job:c0ffee00c0ffee00c0ffee00c0ffee00:blobs") > 0);
            redisContext *c = raw();
            redisReply *r = c ? redisCommand(c, "KEYS cm:job:%s:chunk:*", C) : NULL;
            int expiring = r && r->type == REDIS_REPLY_ARRAY && r->elements == 5; /* 3 + 2 chunks */
            for (size_t i = 0; expiring && i < r->elements; i++) {
                redisReply *q = redisCommand(c, "PTTL %s", r->element[i]->str);
                expiring = q && q->integer > 0;
                if (q) freeReplyObject(q);
            }
            CHECK(expiring);
            if (r) freeReplyObject(r);
            if (c) redisFree(c);
            usleep(800000);
            CHECK_EQ_INT(raw_int("KEYS %s", "cm:job:c0ffee00c0ffee00c0ffee00c0ffee00*"), 0);
            d = (char *)1;
            CHECK(srv_store_get_record(t, C, &d, &len, &err) == CM_OK && d == NULL);
            CHECK_EQ_INT(raw_int("SISMEMBER cm:jobs %s", C), 1); /* until a listing */
            CHECK(srv_store_list_records(t, &ids, &n, &err) == CM_OK && n == 81);
            for (size_t i = 0; i < n; i++) {
                CHECK(strcmp(ids[i], C) != 0);
                free(ids[i]);
            }
            free(ids);
            CHECK_EQ_INT(raw_int("SISMEMBER cm:jobs %s", C), 0);
            srv_store_close(t);
        }
    }
    srv_store_close(s);

    /* a password */
    raw_cmd("CONFIG SET requirepass pw-4711");
    s = open_store("wrong-pw", 0, &err);
    CHECK(s == NULL && srv_store_unavailable(&err) && strstr(err.message, "AUTH") && !strstr(err.message, "wrong-pw"));
    s = open_store(NULL, 0, &err);
    CHECK(s == NULL && strstr(err.message, "NOAUTH"));
    s = open_store("pw-4711", 0, &err);
    CHECK(s != NULL);
    if (s) CHECK(same_blob(s, B, "mesh", "v 0 0 0\n", 8));
    srv_store_close(s);
    srv_store_close(NULL);

    free(blob);
    free(blob2);
    stop_redis(SIGTERM);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", DIR_);
    CHECK(system(cmd) == 0);
    return cm_test_finish("test_server_store_redis");
}
