/* memory_budget.c - the default of --max-memory from the cgroup or the
 * machine, and a job's memory estimate (see memory_budget.h).
 *
 * Why the smallest limit along the cgroup's ancestors: a limit set on a
 * parent (a pod's cgroup above its container's, a systemd slice) applies
 * to everything below it, and the kernel's OOM killer acts on whichever
 * is reached first. Why not memory.high: it throttles, it does not kill;
 * only memory.max (v1 memory.limit_in_bytes) makes the kernel kill. */
#include "memory_budget.h"
#include "circlemap_memory.h"
#include "server.h"
#include "problem.h"
#include "spec.h"
#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MIB (1024.0 * 1024.0)

int srv_memory_parse_limit(const char *text, int64_t *bytes)
{
    const char *p = text;
    while (*p == ' ' || *p == '\t') p++;
    if (!strncmp(p, "max", 3)) {
        p += 3;
        while (isspace((unsigned char)*p)) p++;
        if (*p) return -1;
        *bytes = 0;
        return 0;
    }
    if (!isdigit((unsigned char)*p)) return -1;
    char *end;
    errno = 0;
    unsigned long long v = strtoull(p, &end, 10);
    if (errno == ERANGE) v = ~0ULL; /* larger than any limit: none */
    while (isspace((unsigned char)*end)) end++;
    if (*end) return -1;
    /* cgroup v1 writes "no limit" as LONG_MAX rounded down to a page */
    *bytes = v >= (1ULL << 62) ? 0 : (int64_t)v;
    return 0;
}

/* The limit in one file; 0 none or unreadable (*found set when it was read). */
static int64_t read_limit(const char *path, int *found)
{
    FILE *f = fopen(path, "r");
    if (!f) return 0;
    char buf[64];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    int64_t v;
    if (srv_memory_parse_limit(buf, &v) != 0) return 0;
    *found = 1;
    return v;
}

/* Smallest nonzero limit of `file` in dir base+path and each ancestor up
 * to base itself; *found when at least the first directory existed. */
static int64_t walk_up(const char *base, const char *path, const char *file, int *found)
{
    char dir[2048];
    int n = snprintf(dir, sizeof dir, "%s%s", base, strcmp(path, "/") ? path : "");
    if (n < 0 || (size_t)n >= sizeof dir) return 0;
    size_t base_len = strlen(base);
    int64_t best = 0;
    for (;;) {
        size_t len = strlen(dir);
        while (len > base_len && dir[len - 1] == '/') dir[--len] = 0;
        char file_path[2200];
        snprintf(file_path, sizeof file_path, "%s/%s", dir, file);
        int here = 0;
        int64_t v = read_limit(file_path, &here);
        if (here) *found = 1;
        if (v > 0 && (best == 0 || v < best)) best = v;
        if (len <= base_len) break;
        char *slash = strrchr(dir + base_len, '/');
        if (!slash) break;
        *slash = 0;
    }
    return best;
}

static int64_t min_limit(int64_t a, int64_t b)
{
    if (a <= 0) return b;
    if (b <= 0) return a;
    return a < b ? a : b;
}

int64_t srv_memory_cgroup_limit(const char *cgroup_root, const char *self_cgroup)
{
    FILE *f = fopen(self_cgroup, "r");
    char v1_path[1024] = "", v2_path[1024] = "";
    int have_v1 = 0, have_v2 = 0;
    if (f) {
        char line[1400];
        while (fgets(line, sizeof line, f)) {
            line[strcspn(line, "\r\n")] = 0;
            /* "hierarchy-id:controllers:path" */
            char *c1 = strchr(line, ':'), *c2 = c1 ? strchr(c1 + 1, ':') : NULL;
            if (!c2 || strlen(c2 + 1) >= sizeof v1_path) continue;
            *c1 = *c2 = 0;
            const char *ctrls = c1 + 1, *path = c2 + 1;
            if (!strcmp(line, "0") && !*ctrls) {
                snprintf(v2_path, sizeof v2_path, "%s", path);
                have_v2 = 1;
            } else {
                for (const char *t = ctrls; t && *t; t = strchr(t, ',') ? strchr(t, ',') + 1 : NULL)
                    if (!strncmp(t, "memory", 6) && (t[6] == ',' || !t[6])) {
                        snprintf(v1_path, sizeof v1_path, "%s", path);
                        have_v1 = 1;
                    }
            }
        }
        fclose(f);
    }
    int64_t limit = 0;
    char base[1100];
    if (have_v1 || !have_v2) {
        snprintf(base, sizeof base, "%s/memory", cgroup_root);
        int found = 0;
        int64_t v = have_v1 ? walk_up(base, v1_path, "memory.limit_in_bytes", &found) : 0;
        if (!found) v = read_limit(strcat(base, "/memory.limit_in_bytes"), &found);
        limit = min_limit(limit, v);
    }
    if (have_v2 || !have_v1) {
        int found = 0;
        int64_t v = have_v2 ? walk_up(cgroup_root, v2_path, "memory.max", &found) : 0;
        if (!found) {
            snprintf(base, sizeof base, "%s/memory.max", cgroup_root);
            v = read_limit(base, &found);
        }
        limit = min_limit(limit, v);
    }
    return limit;
}

int64_t srv_memory_meminfo_total(const char *meminfo)
{
    FILE *f = fopen(meminfo, "r");
    if (!f) return 0;
    char line[256];
    int64_t total = 0;
    while (fgets(line, sizeof line, f)) {
        unsigned long long kib;
        char unit[8] = "";
        if (sscanf(line, "MemTotal: %llu %7s", &kib, unit) >= 1) {
            total = (int64_t)kib * (strcmp(unit, "kB") && unit[0] ? 1 : 1024);
            break;
        }
    }
    fclose(f);
    return total;
}

int64_t srv_memory_default_budget(const char *cgroup_root, const char *self_cgroup,
                                  const char *meminfo, char *how, size_t how_len)
{
    int64_t cg = srv_memory_cgroup_limit(cgroup_root, self_cgroup);
    int64_t total = srv_memory_meminfo_total(meminfo);
    int64_t limit;
    const char *from;
    char hbuf[256];
    if (cg > 0 && (total == 0 || cg < total)) {
        limit = cg;
        from = "the cgroup's memory limit";
    } else if (total > 0) {
        limit = total / 5 * 4;
        from = "80 % of the machine's memory";
    } else {
        if (how) snprintf(how, how_len, "neither a cgroup limit nor MemTotal could be read: 64 MiB");
        return 64LL << 20;
    }
    int64_t budget = limit - SRV_MEMORY_RESERVE;
    if (budget < limit / 2) budget = limit / 2;
    snprintf(hbuf, sizeof hbuf, "%s (%.0f MiB) less %.0f MiB for the daemon itself", from, (double)limit / MIB,
             (double)(limit - budget) / MIB);
    if (how) snprintf(how, how_len, "%s", hbuf);
    return budget;
}

/* The estimate from the job's fixed fields (parses its spec). */
static int64_t estimate_now(const srv_job *job)
{
    cm_spec *spec = NULL;
    int gltf = strcmp(job->format, "obj") != 0;
    if (job->spec_text && cm_spec_parse(job->spec_text, strlen(job->spec_text), &spec, NULL) == CM_OK) {
        int64_t e = cm_memory_estimate_file(job->triangles, &spec->options, job->mesh_bytes, gltf);
        cm_spec_free(spec);
        return e;
    }
    /* cannot happen for a job the daemon accepted; be safe rather than
     * small: the larger of the two largest classes at this size */
    cm_options disk, input;
    memset(&disk, 0, sizeof disk);
    disk.boundary = CM_BOUNDARY_DISK;
    input = disk;
    input.triangulation = CM_TRIANGULATION_INPUT;
    int64_t a = cm_memory_estimate_file(job->triangles, &disk, job->mesh_bytes, gltf);
    int64_t b = cm_memory_estimate_file(job->triangles, &input, job->mesh_bytes, gltf);
    return a > b ? a : b;
}

/* Kept on the job: status polls of a running job ask for it every time,
 * and it depends only on fields fixed at submission. Two threads may both
 * compute it; they store the same value. */
int64_t srv_job_memory_estimate(const srv_job *job)
{
    int64_t *cache = (int64_t *)&job->memory_estimate;
    int64_t e = __atomic_load_n(cache, __ATOMIC_RELAXED);
    if (e > 0) return e;
    e = estimate_now(job);
    /* a job still being submitted (a concurrent replay of its key may ask)
     * has no triangle count yet: not kept */
    if (e > 0 && job->triangles > 0) __atomic_store_n(cache, e, __ATOMIC_RELAXED);
    return e;
}

int64_t srv_job_memory_need(void *user, const srv_job *job)
{
    (void)user;
    return srv_job_memory_estimate(job);
}

json_t *srv_memory_too_large(const srv_job *job, int64_t estimate, int64_t budget)
{
    if (budget <= 0 || estimate <= budget) return NULL;
    char detail[512];
    snprintf(detail, sizeof detail,
             "the job is estimated to need %.0f MiB of memory (%lld triangles), more than this server's "
             "budget of %.0f MiB for running jobs (--max-memory); it could never run here",
             (double)estimate / MIB, (long long)job->triangles, (double)budget / MIB);
    return cm_problem_new(422, "too_large", detail);
}

void srv_memory_budget_start(srv_ctx *ctx)
{
    char how[320] = "--max-memory";
    if (ctx->cfg.max_memory <= 0)
        ctx->cfg.max_memory = srv_memory_default_budget("/sys/fs/cgroup", "/proc/self/cgroup", "/proc/meminfo",
                                                        how, sizeof how);
    srv_queue_set_memory(ctx->queue, ctx->cfg.max_memory, srv_job_memory_need);
    srv_log_emit(ctx->log, "info", "memory.budget",
                 json_pack("{s:I,s:f,s:s}", "max_memory", (json_int_t)ctx->cfg.max_memory, "max_memory_mib",
                           (double)ctx->cfg.max_memory / MIB, "from", how));
}

int srv_memory_fail_too_large(srv_ctx *ctx, srv_job *job)
{
    int64_t need = srv_job_memory_estimate(job);
    json_t *problem = srv_memory_too_large(job, need, ctx->cfg.max_memory);
    if (!problem) return 0;
    char inst[64];
    snprintf(inst, sizeof inst, "/v1/jobs/%s", job->id);
    cm_problem_set_instance(problem, inst);
    srv_jobs_finish(ctx->jobs, job, SRV_FAILED, NULL, problem, srv_now_us());
    cm_error perr;
    srv_job_persist(ctx, job, &perr);
    srv_metrics_job_finished(ctx->metrics, "failed", 0, 0, NULL);
    srv_job_event(ctx, "job.failed", job,
                  json_pack("{s:s,s:I,s:I}", "code", "too_large", "memory_estimate", (json_int_t)need,
                            "max_memory", (json_int_t)ctx->cfg.max_memory));
    return 1;
}

void srv_memory_status(srv_ctx *ctx, srv_job *job, json_t *doc)
{
    const char *state = doc ? json_string_value(json_object_get(doc, "state")) : NULL;
    if (!state) return;
    int64_t need = -1;
    if (!strcmp(state, "queued")) {
        const char *why = srv_queue_waiting_for(ctx->queue, job, &need);
        if (why) json_object_set_new(doc, "waiting_for", json_string(why));
    }
    if (need < 0 && (!strcmp(state, "queued") || !strcmp(state, "running"))) need = srv_job_memory_estimate(job);
    if (need >= 0) json_object_set_new(doc, "memory_estimate_bytes", json_integer((json_int_t)need));
}
