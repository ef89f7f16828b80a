/* memory_budget.h - the daemon's memory budget (--max-memory): where its
 * default comes from, and what one job is estimated to need of it.
 *
 * The budget bounds the sum of the estimates of the jobs running at once
 * (queue.c admits a job only while the running ones leave room for it, and
 * always when nothing runs); a job that alone needs more than the whole
 * budget is refused at submission with 422 too_large. The estimate is
 * core/include/circlemap_memory.h's peak of the pipeline plus what the worker holds
 * beside it (srv_job_memory_estimate below); the daemon's own footprint
 * (code, libraries, connections, uploads being received and checked) is
 * not in any estimate: it is the reserve the default leaves out.
 *
 * Default (--max-memory unset or 0): the memory limit of the process's
 * cgroup, else 80 % of the machine's memory (MemTotal of /proc/meminfo),
 * minus SRV_MEMORY_RESERVE (but never below half the limit). In a
 * container the cgroup is the container's, so the budget follows the pod's
 * memory limit without configuration.
 *
 * The readers take their paths, so the tests feed them fake trees.
 */
#ifndef SRV_MEMORY_BUDGET_H
#define SRV_MEMORY_BUDGET_H
#include "circlemap.h"
#include "jobs.h"
#include <jansson.h>
#include <stddef.h>
#include <stdint.h>

/* What the default budget leaves for the daemon itself: its code and
 * libraries (about 10 MiB resident), HTTP buffers, and the uploads being
 * received and checked at submission (not counted in any job's estimate).
 * Bytes. */
#define SRV_MEMORY_RESERVE (256LL << 20)

/* The text of a cgroup memory limit file: "max" (v2, no limit) gives 0,
 * a number of bytes gives it (v1's "no limit", 2^63 rounded down to a
 * page, and anything from 2^62 up give 0 too). 0 ok, -1 malformed. */
int srv_memory_parse_limit(const char *text, int64_t *bytes);

/* The memory limit that applies to the process: the smallest of the
 * limits of its cgroup and the cgroup's ancestors, read from
 * cgroup_root (normally "/sys/fs/cgroup") with the process's cgroup paths
 * from self_cgroup (normally "/proc/self/cgroup"): cgroup v2
 * <root><path>/memory.max, v1 <root>/memory<path>/memory.limit_in_bytes;
 * when the path is not found under the root (a container's cgroup
 * namespace shows the host's path), <root>/memory.max and
 * <root>/memory/memory.limit_in_bytes themselves. 0 when there is no
 * limit or nothing could be read. */
int64_t srv_memory_cgroup_limit(const char *cgroup_root, const char *self_cgroup);

/* MemTotal of a /proc/meminfo file, bytes; 0 when unreadable. */
int64_t srv_memory_meminfo_total(const char *meminfo);

/* The default budget (see above), bytes, > 0 (64 MiB when nothing could
 * be read at all). how (may be NULL) gets a sentence for the log saying
 * where it came from. */
int64_t srv_memory_default_budget(const char *cgroup_root, const char *self_cgroup,
                                  const char *meminfo, char *how, size_t how_len);

/* The bytes one job adds to the daemon while it runs: the pipeline's peak
 * for its triangles and spec (core/include/circlemap_memory.h; the vertex count is
 * not stored with a job, and the model does not need it) plus the upload
 * as the worker reads it (a glTF document stays in memory through the
 * run) and the result buffers written afterwards. Only the job's fields
 * fixed at creation are read (triangles, mesh_bytes, format, spec_text),
 * so the estimate at submission, in the queue and after a restart is the
 * same. A spec that no longer parses gets the largest option set's. */
int64_t srv_job_memory_estimate(const srv_job *job);

/* The srv_need_fn of queue.h: srv_job_memory_estimate (user unused). */
int64_t srv_job_memory_need(void *user, const srv_job *job);

/* When a job of `estimate` bytes cannot fit in `budget` (> 0) even alone:
 * a 422 problem document with code too_large whose detail gives both, in
 * MiB, and the job's triangles; NULL when it fits (or budget <= 0, or on
 * allocation failure). */
json_t *srv_memory_too_large(const srv_job *job, int64_t estimate, int64_t budget);

struct srv_ctx;
/* At start-up, after the queue is made and before any job is pushed: an
 * unset --max-memory (0) becomes the default (the real /sys/fs/cgroup,
 * /proc/self/cgroup, /proc/meminfo), which is logged ("memory.budget"
 * with the budget and where it came from), and the queue gets the budget
 * and srv_job_memory_need. */
void srv_memory_budget_start(struct srv_ctx *ctx);

/* On the worker, for a job it was just handed (state running): when the
 * job alone needs more than the budget (a job accepted before the budget
 * was lowered, recovered after a restart), fail it with the too_large
 * problem, store and log that, and return 1: the worker ends the run
 * there. 0 (nothing done) when it fits. */
int srv_memory_fail_too_large(struct srv_ctx *ctx, srv_job *job);

/* Add to a job's status document (doc may be NULL: nothing done) while
 * the job is queued or running: "memory_estimate_bytes", and for a queued
 * job "waiting_for" ("memory" or "worker", srv_queue_waiting_for). */
void srv_memory_status(struct srv_ctx *ctx, srv_job *job, json_t *doc);
#endif
