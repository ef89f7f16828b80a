/* test_server_memory_budget.c - server/memory_budget.c and
 * core/disk/memory_model.c: the cgroup and meminfo readers on fake trees (v2,
 * v1, nested limits, a container's namespace, "max", v1's "no limit",
 * malformed files), the default budget from them, the estimate's shape
 * (monotone, options ordered, the upload counted) and its values against
 * the peaks measured for the README's table, the too_large document, and
 * the queue's admission: jobs whose estimates do not fit together run one
 * at a time, a job that fits alone always runs, "waiting_for". */
#include "../../../server/memory_budget.c"
#include "../../../server/jobs.c"
#include "../../../server/sha256.c"
#include "../../../server/queue.c"
#include "../../../server/util.c"
#include "testlib.h"
#include <stdatomic.h>
#include <sys/stat.h>
#include <unistd.h>

/* Stubs for what memory_budget.c's start-up and worker helpers call
 * (worker.c, log.c, metrics.c); never reached by the tests below. */
void srv_log_emit(srv_log *l, const char *level, const char *event, json_t *fields)
{
    (void)l, (void)level, (void)event;
    json_decref(fields);
}
cm_status srv_job_persist(srv_ctx *ctx, srv_job *job, cm_error *err)
{
    (void)ctx, (void)job, (void)err;
    return CM_OK;
}
void srv_job_event(srv_ctx *ctx, const char *event, srv_job *job, json_t *extra)
{
    (void)ctx, (void)event, (void)job;
    json_decref(extra);
}
void srv_metrics_job_finished(srv_metrics *m, const char *state, double run_seconds, double wait_seconds,
                              const cm_stats *stats)
{
    (void)m, (void)state, (void)run_seconds, (void)wait_seconds, (void)stats;
}

static char root[256];

static void put(const char *rel, const char *text)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", root, rel);
    /* make the directories on the way */
    for (char *p = path + strlen(root) + 1; *p; p++)
        if (*p == '/') {
            *p = 0;
            mkdir(path, 0755);
            *p = '/';
        }
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (f) {
        fputs(text, f);
        fclose(f);
    }
}

static int64_t limit_of(const char *self_rel)
{
    char cg[512], self[512];
    snprintf(cg, sizeof cg, "%s/cg", root);
    snprintf(self, sizeof self, "%s/%s", root, self_rel);
    return srv_memory_cgroup_limit(cg, self);
}

static void test_parse_limit(void)
{
    int64_t v = -7;
    CHECK(srv_memory_parse_limit("max\n", &v) == 0 && v == 0);
    CHECK(srv_memory_parse_limit("4294967296\n", &v) == 0 && v == 4294967296LL);
    CHECK(srv_memory_parse_limit("9223372036854771712\n", &v) == 0 && v == 0); /* v1: no limit */
    CHECK(srv_memory_parse_limit("99999999999999999999999\n", &v) == 0 && v == 0);
    CHECK(srv_memory_parse_limit("", &v) == -1);
    CHECK(srv_memory_parse_limit("4G\n", &v) == -1);
    CHECK(srv_memory_parse_limit("maximum\n", &v) == -1);
    CHECK(srv_memory_parse_limit("-5\n", &v) == -1);
}

static void test_cgroups(void)
{
    /* v2 in a container: the namespace shows "/", the limit is the root's */
    put("v2ns/self", "0::/\n");
    put("cg/memory.max", "4294967296\n");
    CHECK_EQ_INT(limit_of("v2ns/self"), 4294967296LL);
    /* v2 on a host: the smallest limit along the path wins */
    put("v2host/self", "0::/kubepods/pod1/ctr\n");
    put("cg/kubepods/memory.max", "max\n");
    put("cg/kubepods/pod1/memory.max", "2147483648\n");
    put("cg/kubepods/pod1/ctr/memory.max", "3221225472\n");
    CHECK_EQ_INT(limit_of("v2host/self"), 2147483648LL);
    /* a path the namespace does not show: the root's own file */
    put("v2gone/self", "0::/system.slice/other.service\n");
    CHECK_EQ_INT(limit_of("v2gone/self"), 4294967296LL);
    /* v1: memory controller's line, limit_in_bytes along the path */
    put("v1/self", "12:pids:/x\n4:memory,foo:/process_api/abc\n1:cpu:/\n");
    put("cg/memory/memory.limit_in_bytes", "9223372036854771712\n");
    put("cg/memory/process_api/memory.limit_in_bytes", "9223372036854771712\n");
    put("cg/memory/process_api/abc/memory.limit_in_bytes", "1073741824\n");
    CHECK_EQ_INT(limit_of("v1/self"), 1073741824LL);
    /* v1 without any limit */
    put("v1free/self", "4:memory:/process_api\n");
    CHECK_EQ_INT(limit_of("v1free/self"), 0);
    /* a malformed file is no limit, not a wrong one */
    put("v2bad/self", "0::/bad\n");
    put("cg/bad/memory.max", "lots\n");
    CHECK_EQ_INT(limit_of("v2bad/self"), 4294967296LL); /* the root's still applies */
    /* no /proc/self/cgroup at all: the roots' files are tried */
    CHECK_EQ_INT(limit_of("absent/self"), 4294967296LL);
}

static void test_meminfo_and_default(void)
{
    put("meminfo", "MemFree:         100 kB\nMemTotal:       24681184 kB\nSwapTotal: 0 kB\n");
    put("meminfo-bad", "nothing here\n");
    char mi[512], bad[512], cg[512], self[512], how[320];
    snprintf(mi, sizeof mi, "%s/meminfo", root);
    snprintf(bad, sizeof bad, "%s/meminfo-bad", root);
    snprintf(cg, sizeof cg, "%s/cg", root);
    CHECK_EQ_INT(srv_memory_meminfo_total(mi), 24681184LL * 1024);
    CHECK_EQ_INT(srv_memory_meminfo_total(bad), 0);
    /* a cgroup limit (4 GiB) below the machine's memory: it, less the reserve */
    snprintf(self, sizeof self, "%s/v2ns/self", root);
    CHECK_EQ_INT(srv_memory_default_budget(cg, self, mi, how, sizeof how), 4294967296LL - SRV_MEMORY_RESERVE);
    CHECK(strstr(how, "cgroup") != NULL);
    /* no limit: 80 % of MemTotal, less the reserve */
    snprintf(self, sizeof self, "%s/v1free/self", root);
    char cg_none[512];
    snprintf(cg_none, sizeof cg_none, "%s/none", root); /* no root files either */
    CHECK_EQ_INT(srv_memory_default_budget(cg_none, self, mi, how, sizeof how),
                 24681184LL * 1024 / 5 * 4 - SRV_MEMORY_RESERVE);
    CHECK(strstr(how, "80 %") != NULL);
    /* a small limit keeps at least half of itself */
    put("cg/small/memory.max", "300000000\n");
    put("small/self", "0::/small\n");
    snprintf(self, sizeof self, "%s/small/self", root);
    CHECK_EQ_INT(srv_memory_default_budget(cg, self, mi, NULL, 0), 150000000);
    /* nothing readable: a small fixed budget rather than none */
    CHECK_EQ_INT(srv_memory_default_budget(cg_none, self, bad, how, sizeof how), 64LL << 20);
}

static srv_job *job_of(const char *id, int64_t triangles, int64_t bytes, const char *format, const char *spec)
{
    return srv_job_new(id, "", format, format, spec, NULL, "", bytes, triangles, 1);
}

static void test_estimate(void)
{
    cm_options o;
    memset(&o, 0, sizeof o);
    /* monotone in the faces, never below the per-face floor */
    int64_t prev = 0;
    for (int64_t f = 0; f <= 8000000; f = f ? f * 2 : 1000) {
        int64_t e = cm_memory_estimate(f, &o);
        CHECK(e > prev);
        prev = e;
    }
    CHECK_EQ_INT(cm_memory_estimate(22704, NULL), cm_memory_estimate(22704, &o));
    /* the classes' order: natural < rectangle (polygon, curvature) < the
     * input triangulation < disk (whose angle QP may need its interior point) */
    cm_options disk = o, rect = o, poly = o, input = o;
    disk.boundary = CM_BOUNDARY_DISK;
    rect.boundary = CM_BOUNDARY_RECTANGLE;
    poly.boundary = CM_BOUNDARY_POLYGON;
    input.triangulation = CM_TRIANGULATION_INPUT;
    CHECK(cm_memory_estimate(363264, &o) < cm_memory_estimate(363264, &rect));
    CHECK_EQ_INT(cm_memory_estimate(363264, &rect), cm_memory_estimate(363264, &poly));
    CHECK(cm_memory_estimate(363264, &rect) < cm_memory_estimate(363264, &input));
    CHECK(cm_memory_estimate(363264, &input) < cm_memory_estimate(363264, &disk));
    /* the peaks of the README's table (CLI VmHWM, KiB; OBJ files of the
     * bytes given): the estimate with the program's base is above each,
     * and for 200K faces and more not by more than 35 % above the class's
     * worst case (so a budget of estimates is not wasted; a disk on a mesh
     * whose QP keeps its active set is overestimated 2.4-3.3 times, the price
     * of covering the interior point) */
    const struct { const cm_options *o; int64_t faces, bytes, kib; } m[] = {
        {&o, 22704, 743987, 37416},        /* camelhead */
        {&o, 90816, 3233103, 139876},      /* x4 */
        {&o, 199712, 5821751, 332144},     /* a 316 x 316 grid */
        {&o, 274432, 9951652, 385624},     /* inspired_mesh x64 */
        {&o, 363264, 13996133, 534312},    /* camelhead x16 */
        {&o, 501329, 20116698, 748704},    /* 500K patch of x64 */
        {&o, 800001, 32567680, 1196140},   /* 800K patch */
        {&o, 1000003, 40893179, 1474572},  /* 1M patch */
        {&o, 1097728, 42645371, 1691692},  /* inspired_mesh x256 */
        {&o, 1453056, 59774245, 2294380},  /* camelhead x64 */
        {&disk, 363264, 13996133, 638416}, /* x16 */
        {&disk, 250000, 9698154, 875464}, /* 250K patch: the QP's interior point */
        {&disk, 501329, 20116698, 1902608},
        {&disk, 800001, 32567680, 3046836},
        {&rect, 363264, 13996133, 587512},
        {&rect, 501329, 20116698, 758128},
        {&input, 22704, 743987, 70840},
        {&input, 90816, 3233103, 306464},
        {&input, 363264, 13996133, 1387548},
        {NULL, 0, 0, 0}};
    for (int i = 0; m[i].o; i++) {
        double est = (double)(cm_memory_estimate_file(m[i].faces, m[i].o, m[i].bytes, 0) + CM_MEMORY_PROCESS_BASE);
        double peak = (double)m[i].kib * 1024;
        CHECK_LE(peak, est);
        int tight = m[i].o != &disk || m[i].kib * 1024.0 > 3.0 * 1024 * m[i].faces;
        if (m[i].faces >= 199712 && tight) CHECK_LE(est, 1.35 * peak);
    }
    /* the figures: 1.2 GB at 827K faces, 2.2 GB at 1.45M */
    CHECK_LE(1.2e9, (double)cm_memory_estimate(827000, &o));
    CHECK_LE(2.2e9, (double)cm_memory_estimate(1453056, &o));
    /* file bytes count: twice for OBJ, three times for glTF */
    int64_t base = cm_memory_estimate(100000, &o);
    CHECK_EQ_INT(cm_memory_estimate_file(100000, &o, 1000, 0), base + 2000);
    CHECK_EQ_INT(cm_memory_estimate_file(100000, &o, 1000, 1), base + 3000);

    /* a job's: from its fields, the spec's boundary counted */
    srv_job *a = job_of("a", 363264, 14000000, "obj", "{\"boundary\":\"natural\"}");
    srv_job *b = job_of("b", 363264, 14000000, "obj", "{\"boundary\":\"disk\"}");
    srv_job *c = job_of("c", 363264, 14000000, "glb", "{\"boundary\":\"natural\"}");
    srv_job *d = job_of("d", 363264, 14000000, "obj", "not json");
    CHECK_EQ_INT(srv_job_memory_estimate(a), cm_memory_estimate(363264, &o) + 28000000);
    CHECK_EQ_INT(srv_job_memory_estimate(b), cm_memory_estimate(363264, &disk) + 28000000);
    CHECK_EQ_INT(srv_job_memory_estimate(c), cm_memory_estimate(363264, &o) + 42000000);
    CHECK(srv_job_memory_estimate(d) >= srv_job_memory_estimate(b)); /* unreadable: the largest class */
    srv_job *e = job_of("e", 4000000, 0, "obj", "not json");
    srv_job *f = job_of("f", 4000000, 0, "obj", "{\"triangulation\":\"input\"}");
    CHECK(srv_job_memory_estimate(e) >= srv_job_memory_estimate(f));
    job_free(e);
    job_free(f);
    CHECK_EQ_INT(srv_job_memory_need(NULL, a), srv_job_memory_estimate(a));

    /* too_large: only above the budget, with both figures in the detail */
    int64_t ea = srv_job_memory_estimate(a);
    CHECK(srv_memory_too_large(a, ea, ea) == NULL);
    CHECK(srv_memory_too_large(a, ea, 0) == NULL);
    json_t *p = srv_memory_too_large(a, ea, ea - 1);
    CHECK(p != NULL);
    if (p) {
        CHECK_EQ_INT(json_integer_value(json_object_get(p, "status")), 422);
        CHECK(!strcmp(json_string_value(json_object_get(p, "code")), "too_large"));
        const char *detail = json_string_value(json_object_get(p, "detail"));
        char want[64];
        snprintf(want, sizeof want, "%.0f MiB", (double)ea / MIB);
        CHECK(detail && strstr(detail, want) && strstr(detail, "363264 triangles") &&
              strstr(detail, "--max-memory"));
        json_decref(p);
    }
    job_free(a);
    job_free(b);
    job_free(c);
    job_free(d);
}

/* The queue with a budget: each test job's estimate is its triangle count
 * (as bytes), and its run blocks until the test lets it end. */
#define NJ 5
static struct {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    srv_job *jobs[NJ];
    int running[NJ], release[NJ], ran[NJ];
    int64_t in_use, max_in_use;
} H = {PTHREAD_MUTEX_INITIALIZER, PTHREAD_COND_INITIALIZER, {0}, {0}, {0}, {0}, 0, 0};

static int64_t need_of(void *user, const srv_job *job)
{
    (void)user;
    return job->triangles;
}

static void run_job(void *user, srv_job *job)
{
    (void)user;
    pthread_mutex_lock(&H.mu);
    int i = 0;
    while (i < NJ && H.jobs[i] != job) i++;
    CHECK(i < NJ);
    if (i < NJ) {
        H.running[i] = 1;
        H.in_use += job->triangles;
        if (H.in_use > H.max_in_use) H.max_in_use = H.in_use;
        pthread_cond_broadcast(&H.cv);
        while (!H.release[i]) pthread_cond_wait(&H.cv, &H.mu);
        H.running[i] = 0;
        H.in_use -= job->triangles;
        H.ran[i] = 1;
        pthread_cond_broadcast(&H.cv);
    }
    pthread_mutex_unlock(&H.mu);
}

/* Wait up to 5 s until flag[i] is set; its value. */
static int wait_flag(int *flag, int i)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    ts.tv_sec += 5;
    pthread_mutex_lock(&H.mu);
    while (!flag[i] && pthread_cond_timedwait(&H.cv, &H.mu, &ts) == 0) {}
    int v = flag[i];
    pthread_mutex_unlock(&H.mu);
    return v;
}

static int flag_now(int *flag, int i)
{
    pthread_mutex_lock(&H.mu);
    int v = flag[i];
    pthread_mutex_unlock(&H.mu);
    return v;
}

static void let_end(int i)
{
    pthread_mutex_lock(&H.mu);
    H.release[i] = 1;
    pthread_cond_broadcast(&H.cv);
    pthread_mutex_unlock(&H.mu);
}

static void settle(void)
{
    struct timespec ts = {0, 150 * 1000 * 1000}; /* long enough for a wrongly woken worker to start */
    nanosleep(&ts, NULL);
}

static void test_queue(void)
{
    /* budget 100; estimates 60, 60, 30, 150 (more than the budget alone), 10 */
    static const int64_t need[NJ] = {60, 60, 30, 150, 10};
    char id[8];
    for (int i = 0; i < NJ; i++) {
        snprintf(id, sizeof id, "j%d", i);
        H.jobs[i] = job_of(id, need[i], 0, "obj", "{}");
    }
    srv_queue *q = srv_queue_create(8, 3, run_job, NULL);
    CHECK(q != NULL);
    if (!q) return;
    srv_queue_set_memory(q, 100, need_of);
    for (int i = 0; i < NJ; i++) CHECK(srv_queue_reserve(q) == 0);
    srv_queue_push_reserved(q, H.jobs[0]);
    CHECK(wait_flag(H.running, 0));
    srv_queue_push_reserved(q, H.jobs[1]);
    srv_queue_push_reserved(q, H.jobs[2]);
    settle();
    /* 60 + 60 > 100: the second waits though two workers are idle, the
     * third (30, which would fit) waits behind it */
    CHECK(!flag_now(H.running, 1));
    CHECK(!flag_now(H.running, 2));
    int64_t n = -1;
    const char *why = srv_queue_waiting_for(q, H.jobs[1], &n);
    CHECK(why && !strcmp(why, "memory"));
    CHECK_EQ_INT(n, 60);
    why = srv_queue_waiting_for(q, H.jobs[2], NULL);
    CHECK(why && !strcmp(why, "memory"));
    CHECK(srv_queue_waiting_for(q, H.jobs[0], NULL) == NULL); /* running, not waiting */
    srv_queue_stats st;
    srv_queue_stats_get(q, &st);
    CHECK_EQ_INT(st.memory_budget, 100);
    CHECK_EQ_INT(st.memory_in_use, 60);
    CHECK_EQ_INT(st.memory_waiting, 1);
    CHECK_EQ_INT(st.depth, 2);
    /* the first ends: the second starts, and the third beside it (90) */
    let_end(0);
    CHECK(wait_flag(H.running, 1));
    CHECK(wait_flag(H.running, 2));
    srv_queue_stats_get(q, &st);
    CHECK_EQ_INT(st.memory_in_use, 90);
    /* 150 alone is more than the budget: it waits until nothing runs, then
     * runs by itself; the 10 behind it waits meanwhile though it would fit */
    srv_queue_push_reserved(q, H.jobs[3]);
    srv_queue_push_reserved(q, H.jobs[4]);
    settle();
    CHECK(!flag_now(H.running, 3));
    CHECK(!flag_now(H.running, 4));
    let_end(1);
    settle();
    CHECK(!flag_now(H.running, 3)); /* 30 still runs */
    let_end(2);
    CHECK(wait_flag(H.running, 3));
    settle();
    CHECK(!flag_now(H.running, 4));
    let_end(3);
    CHECK(wait_flag(H.running, 4));
    let_end(4);
    CHECK(wait_flag(H.ran, 4));
    CHECK(srv_queue_wait_idle(q, srv_mono_us() + 5000000));
    srv_queue_stats_get(q, &st);
    CHECK_EQ_INT(st.memory_in_use, 0);
    CHECK_EQ_INT(st.memory_waiting, 0);
    for (int i = 0; i < NJ; i++) CHECK(flag_now(H.ran, i));
    /* never more than the budget at once, except the one job alone */
    CHECK_EQ_INT(H.max_in_use, 150);

    /* without a budget the three workers take three jobs at once */
    srv_queue_set_memory(q, 0, need_of);
    for (int i = 0; i < 3; i++) {
        H.ran[i] = H.release[i] = 0;
        CHECK(srv_queue_reserve(q) == 0);
        srv_queue_push_reserved(q, H.jobs[i]);
    }
    for (int i = 0; i < 3; i++) CHECK(wait_flag(H.running, i));
    why = srv_queue_waiting_for(q, H.jobs[0], NULL);
    CHECK(why == NULL);
    for (int i = 0; i < 3; i++) let_end(i);
    for (int i = 0; i < 3; i++) CHECK(wait_flag(H.ran, i));
    srv_queue_free(q, NULL);
    for (int i = 0; i < NJ; i++) job_free(H.jobs[i]);
}

int main(void)
{
    snprintf(root, sizeof root, "%s/cm-memory-budget.XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    if (!mkdtemp(root)) {
        fprintf(stderr, "cannot make a temporary directory\n");
        return 1;
    }
    test_parse_limit();
    test_cgroups();
    test_meminfo_and_default();
    test_estimate();
    test_queue();
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", root);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", root);
    return cm_test_finish("server_memory_budget");
}
