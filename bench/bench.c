/* bench.c - circlemap's benchmark: time and quality on the shared disk meshes.
 *
 * Not a test: it asserts nothing about the numbers, it measures them. For
 * each mesh it runs the whole user-visible pipeline the way the CLI does -
 * cm_obj_read_file, cm_parameterize, cm_obj_write - and prints one Markdown
 * table row: the read and write times, the per-stage times the library
 * reports (cm_stats.time_stage), the end-to-end time and time per face, the
 * peak resident memory, the iteration counts of the angle QP (stage 1) and
 * of Newton (stage 2), the distortion (QC = sigma_max / sigma_min, area
 * weighted mean, 99th percentile, max) and the number of flipped UV faces.
 * Beside them stand BFF's quality figures from PEERS.md (QC is a property of
 * the map, the same on any machine). Its times are not: PEERS.md's were
 * measured on another machine on another day, so no time of BFF's is
 * printed here; bench/bff_side_by_side.py runs both programs alternately
 * in one run for the ratio.
 *
 * Each mesh runs in its own forked child: the peak RSS that wait4() reports
 * for the child is then that mesh's alone (a process's high-water mark never
 * goes down, so measuring in one process would report the largest mesh so
 * far), and a crash on one mesh is reported in its row instead of ending the
 * whole run. The child sends its row back through a pipe as a plain struct.
 *
 * Usage: circlemap_bench [--quick] [--boundary natural|disk|rectangle]
 *                        [--dir DIR] [--mesh FILE]... [--markdown FILE]
 *                        [--out DIR] [FILE|DIR]...
 *   Default meshes: the disk meshes of the shared set, from --dir, else
 *   $CM_SHARED_MESHES, else ../shared/data/meshes (relative to the current
 *   directory). --quick runs only grid and snail. --mesh adds a file to the
 *   list (e.g. a subdivided camelhead from ../shared/tools/subdivide.py);
 *   FILE arguments replace the default list; a DIR argument is like --dir.
 *   --out DIR also writes each UV OBJ there (for an external checker).
 * Exit status: 0 when every mesh that exists ran, 1 when one failed or
 * crashed, 2 on a usage error. Missing default meshes are listed, not failed.
 */
#ifndef _DEFAULT_SOURCE
#define _DEFAULT_SOURCE /* wait4, strsignal; CMake defines it for every file */
#endif
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "blas_select.h"
#include "runtime_env.h"
#include "circlemap.h"

/* Boundary First Flattening (default mode) on the shared meshes, copied from
 * ../shared/data/meshes/PEERS.md ("What other parameterizers achieve on these
 * meshes"): faces and QC mean / p99 / max. For the planar meshes PEERS.md
 * gives a single "1.000" for QC, entered here as all three. */
typedef struct peer_row {
    const char *mesh;
    long faces;
    double bff_qc_mean, bff_qc_p99, bff_qc_max;
} peer_row;

static const peer_row PEERS[] = {
    {"camelhead", 22704, 1.074, 1.29, 5.98},
    {"bunny-bottomcut", 6548, 1.120, 1.59, 2.16},
    {"spot-ballcut", 5388, 1.141, 1.42, 1.56},
    {"lilium", 6590, 1.012, 1.02, 1.03},
    {"inspired_mesh", 4288, 1.002, 1.01, 1.01},
    {"snail", 1653, 1.019, 1.04, 1.04},
    {"alligator", 5981, 1.000, 1.000, 1.000},
    {"bump-domain", 8058, 1.000, 1.000, 1.000},
    {"grid", 256, 1.000, 1.000, 1.000},
};

static const char *const DEFAULT_MESHES[] = {
    "camelhead", "bunny-bottomcut", "spot-ballcut", "lilium", "inspired_mesh",
    "snail", "alligator", "bump-domain", "grid",
};
static const char *const QUICK_MESHES[] = {"grid", "snail"};

#define MAX_MESHES 256

/* One table row. Plain data only: it crosses the pipe from child to parent. */
typedef struct bench_row {
    char name[64];
    int missing;              /* the file does not exist: listed, not run */
    int ok;                   /* read, parameterize and write all succeeded */
    int crashed_signal;       /* set by the parent: the child died of it */
    char failed_step[16];     /* "read", "parameterize", "write", "output" */
    char status_name[32];
    char message[512];
    int64_t vertices, faces;
    double t_read, t_write, t_total;
    double t_stage[CM_STAGE_COUNT];
    int qp_iterations, newton_iterations;
    double qc_mean, qc_p99, qc_p99_faces, qc_max;
    int64_t flipped_faces;
    double peak_rss_mib;      /* set by the parent from wait4() */
} bench_row;

typedef struct bench_config {
    cm_boundary_kind boundary;
    const char *boundary_name;
    const char *out_dir;      /* NULL: do not keep the UV OBJs */
} bench_config;

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static const char *base_name(const char *path)
{
    const char *s = strrchr(path, '/');
    return s ? s + 1 : path;
}

/* The mesh's display name: the file name without a trailing ".obj". */
static void mesh_name(const char *path, char *out, size_t cap)
{
    snprintf(out, cap, "%s", base_name(path));
    size_t n = strlen(out);
    if (n > 4 && strcmp(out + n - 4, ".obj") == 0)
        out[n - 4] = '\0';
}

static const peer_row *find_peer(const char *name)
{
    for (size_t i = 0; i < sizeof PEERS / sizeof PEERS[0]; i++)
        if (strcmp(PEERS[i].mesh, name) == 0)
            return &PEERS[i];
    return NULL;
}

static void fail_row(bench_row *row, const char *step, const cm_error *err)
{
    row->ok = 0;
    snprintf(row->failed_step, sizeof row->failed_step, "%s", step);
    snprintf(row->status_name, sizeof row->status_name, "%s", cm_status_name(err->status));
    snprintf(row->message, sizeof row->message, "%s", err->message);
}

static int write_file(const char *path, const char *buf, size_t len)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    int rc = fwrite(buf, 1, len, f) == len ? 0 : -1;
    if (fclose(f) != 0)
        rc = -1;
    return rc;
}

/* The measured work, run in the child. Fills row; never exits. */
static void run_one(const char *path, const bench_config *cfg, bench_row *row)
{
    cm_error err = {0};
    cm_mesh *mesh = NULL;
    cm_result *result = NULL;
    char *buf = NULL;
    size_t len = 0;
    cm_options opts = {0};
    cm_obj_options read_opts = {0}; /* indices as given, like the CLI's default */
    opts.boundary = cfg->boundary;

    double t0 = now_seconds();
    if (cm_obj_read_file(path, &read_opts, &mesh, &err) != CM_OK) {
        fail_row(row, "read", &err);
        goto done;
    }
    double t1 = now_seconds();
    row->t_read = t1 - t0;
    row->vertices = (int64_t)cm_mesh_vertex_count(mesh);
    row->faces = (int64_t)cm_mesh_triangle_count(mesh);

    if (cm_parameterize(mesh, &opts, &result, &err) != CM_OK) {
        fail_row(row, "parameterize", &err);
        goto done;
    }
    double t2 = now_seconds();
    if (cm_obj_write(mesh, result, &buf, &len, &err) != CM_OK) {
        fail_row(row, "write", &err);
        goto done;
    }
    double t3 = now_seconds();
    row->t_write = t3 - t2;
    row->t_total = t3 - t0;

    const cm_stats *st = cm_result_stats(result);
    for (int s = 0; s < CM_STAGE_COUNT; s++)
        row->t_stage[s] = st->time_stage[s];
    row->qp_iterations = st->qp_iterations;
    row->newton_iterations = st->newton_iterations;
    row->qc_mean = st->qc_mean;
    row->qc_p99 = st->qc_p99;
    row->qc_p99_faces = st->qc_p99_faces;
    row->qc_max = st->qc_max;
    row->flipped_faces = st->flipped_faces;
    row->ok = 1;

    if (cfg->out_dir) {
        char out[4096];
        snprintf(out, sizeof out, "%s/%s-uv.obj", cfg->out_dir, row->name);
        if (write_file(out, buf, len) != 0) {
            row->ok = 0;
            snprintf(row->failed_step, sizeof row->failed_step, "output");
            snprintf(row->status_name, sizeof row->status_name, "io");
            snprintf(row->message, sizeof row->message, "cannot write %.400s: %s", out,
                     strerror(errno));
        }
    }
done:
    free(buf);
    cm_result_free(result);
    cm_mesh_free(mesh);
}

/* Run one mesh in a child process and collect its row and peak RSS. */
static void run_in_child(const char *path, const bench_config *cfg, bench_row *row)
{
    int fd[2];
    memset(row, 0, sizeof *row);
    mesh_name(path, row->name, sizeof row->name);
    if (access(path, R_OK) != 0) {
        row->missing = 1;
        return;
    }
    fflush(NULL); /* or the child would repeat whatever stdio still holds */
    if (pipe(fd) != 0) {
        snprintf(row->failed_step, sizeof row->failed_step, "fork");
        snprintf(row->message, sizeof row->message, "pipe: %s", strerror(errno));
        return;
    }
    pid_t pid = fork();
    if (pid < 0) {
        snprintf(row->failed_step, sizeof row->failed_step, "fork");
        snprintf(row->message, sizeof row->message, "fork: %s", strerror(errno));
        close(fd[0]);
        close(fd[1]);
        return;
    }
    if (pid == 0) {
        close(fd[0]);
        run_one(path, cfg, row);
        const char *p = (const char *)row;
        size_t left = sizeof *row;
        while (left > 0) {
            ssize_t w = write(fd[1], p, left);
            if (w < 0 && errno == EINTR)
                continue;
            if (w <= 0)
                _exit(3);
            p += w;
            left -= (size_t)w;
        }
        close(fd[1]);
        _exit(0);
    }
    close(fd[1]);
    bench_row got;
    size_t have = 0;
    while (have < sizeof got) {
        ssize_t r = read(fd[0], (char *)&got + have, sizeof got - have);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            break;
        have += (size_t)r;
    }
    close(fd[0]);
    int status = 0;
    struct rusage ru;
    memset(&ru, 0, sizeof ru);
    while (wait4(pid, &status, 0, &ru) < 0 && errno == EINTR) {
    }
    if (have == sizeof got)
        *row = got;
    row->peak_rss_mib = (double)ru.ru_maxrss / 1024.0; /* Linux: KiB */
    if (WIFSIGNALED(status)) {
        row->ok = 0;
        row->crashed_signal = WTERMSIG(status);
        snprintf(row->failed_step, sizeof row->failed_step, "crash");
        snprintf(row->status_name, sizeof row->status_name, "signal %d", row->crashed_signal);
        snprintf(row->message, sizeof row->message, "killed by signal %d (%s)",
                 row->crashed_signal, strsignal(row->crashed_signal));
    } else if (have != sizeof got) {
        row->ok = 0;
        snprintf(row->failed_step, sizeof row->failed_step, "child");
        snprintf(row->message, sizeof row->message,
                 "child exited with status %d without a result",
                 WIFEXITED(status) ? WEXITSTATUS(status) : -1);
    }
}

static void print_header(FILE *f, const bench_config *cfg, size_t n)
{
    fprintf(f, "circlemap %s benchmark: %zu mesh(es), boundary %s, BLAS kernels %s, "
               "%d BLAS thread(s), malloc huge pages %s. Times in seconds; "
               "BFF QC is Boundary First Flattening's from PEERS.md (speed: "
               "bench/bff_side_by_side.py, both programs in one run).\n\n",
            CM_VERSION, n, cfg->boundary_name, cm_blas_core_name(), cm_blas_threads(),
            cm_runtime_huge_pages() ? "on" : "off");
    fprintf(f, "| mesh | faces | read s |");
    for (int s = 0; s < CM_STAGE_COUNT; s++)
        fprintf(f, " %s s |", cm_stage_name((cm_stage)s));
    fprintf(f, " write s | total s | us/face | peak MiB | QP it | Newton it |"
               " QC mean | QC p99 | QC p99 faces | QC max | flips | BFF QC mean / p99 |\n");
    fprintf(f, "|---|---:|---:|");
    for (int s = 0; s < CM_STAGE_COUNT; s++)
        fprintf(f, "---:|");
    fprintf(f, "---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
}

static void print_row(FILE *f, const bench_row *r)
{
    const peer_row *peer = find_peer(r->name);
    char bff_qc[48] = "-";
    if (peer) snprintf(bff_qc, sizeof bff_qc, "%.3f / %.2f", peer->bff_qc_mean, peer->bff_qc_p99);
    if (!r->ok) { /* the row names the failing step; the notes below say why */
        char faces[32] = "-", peak[32] = "";
        if (r->faces)
            snprintf(faces, sizeof faces, "%lld", (long long)r->faces);
        if (r->peak_rss_mib > 0)
            snprintf(peak, sizeof peak, "%.1f", r->peak_rss_mib);
        fprintf(f, "| %s | %s | %s: %s |", r->name, faces, r->missing ? "missing" : r->failed_step,
                r->missing ? "not found" : (r->status_name[0] ? r->status_name : "-"));
        for (int s = 0; s < CM_STAGE_COUNT; s++)
            fprintf(f, " |");
        fprintf(f, " | | | %s | | | | | | | | %s |\n", peak, bff_qc);
        return;
    }
    fprintf(f, "| %s | %lld | %.3f |", r->name, (long long)r->faces, r->t_read);
    for (int s = 0; s < CM_STAGE_COUNT; s++)
        fprintf(f, " %.3f |", r->t_stage[s]);
    fprintf(f, " %.3f | %.3f | %.1f | %.1f | %d | %d | %.4f | %.3f | %.3f | %.3g | %lld | %s |\n",
            r->t_write, r->t_total, r->faces > 0 ? 1e6 * r->t_total / (double)r->faces : 0.0,
            r->peak_rss_mib, r->qp_iterations, r->newton_iterations, r->qc_mean, r->qc_p99,
            r->qc_p99_faces, r->qc_max, (long long)r->flipped_faces, bff_qc);
}

static void print_notes(FILE *f, const bench_row *rows, size_t n)
{
    int any = 0;
    for (size_t i = 0; i < n; i++) {
        const bench_row *r = &rows[i];
        if (r->ok)
            continue;
        if (!any)
            fprintf(f, "\n");
        any = 1;
        if (r->missing)
            fprintf(f, "- %s: file not found, not run\n", r->name);
        else
            fprintf(f, "- %s: failed at %s (%s, %lld faces read): %s\n", r->name, r->failed_step,
                    r->status_name[0] ? r->status_name : "-", (long long)r->faces, r->message);
    }
}

static void print_table(FILE *f, const bench_config *cfg, const bench_row *rows, size_t n)
{
    print_header(f, cfg, n);
    for (size_t i = 0; i < n; i++)
        print_row(f, &rows[i]);
    print_notes(f, rows, n);
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: circlemap_bench [--quick] [--boundary natural|disk|rectangle]\n"
            "                       [--dir DIR] [--mesh FILE]... [--markdown FILE]\n"
            "                       [--out DIR] [FILE|DIR]...\n"
            "  Times read -> cm_parameterize -> write on the shared disk meshes\n"
            "  (--dir, else $CM_SHARED_MESHES, else ../shared/data/meshes) and prints\n"
            "  a Markdown table with BFF's quality figures from PEERS.md beside ours.\n"
            "  --quick: grid and snail only. --mesh FILE: add a mesh. FILE arguments\n"
            "  replace the default list. --out DIR: keep the UV OBJs.\n");
}

static int is_dir(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

int main(int argc, char **argv)
{
    cm_runtime_reexec(argv); /* may re-exec; see progs/runtime_env.h */
    cm_openmp_serialize();
    bench_config cfg = {CM_BOUNDARY_NATURAL, "natural", NULL};
    const char *dir = NULL, *markdown = NULL;
    const char *extra[MAX_MESHES], *files[MAX_MESHES];
    size_t n_extra = 0, n_files = 0;
    int quick = 0;

    for (int k = 1; k < argc; k++) {
        const char *a = argv[k];
        int has_value = k + 1 < argc;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(a, "--quick") == 0) {
            quick = 1;
        } else if ((strcmp(a, "--boundary") == 0 || strcmp(a, "--dir") == 0 ||
                    strcmp(a, "--mesh") == 0 || strcmp(a, "--markdown") == 0 ||
                    strcmp(a, "--out") == 0) && !has_value) {
            fprintf(stderr, "circlemap_bench: %s needs a value\n", a);
            return 2;
        } else if (strcmp(a, "--boundary") == 0) {
            const char *v = argv[++k];
            if (strcmp(v, "natural") == 0)
                cfg.boundary = CM_BOUNDARY_NATURAL;
            else if (strcmp(v, "disk") == 0)
                cfg.boundary = CM_BOUNDARY_DISK;
            else if (strcmp(v, "rectangle") == 0)
                cfg.boundary = CM_BOUNDARY_RECTANGLE;
            else {
                fprintf(stderr, "circlemap_bench: --boundary must be natural, disk or "
                                "rectangle, got '%s'\n", v);
                return 2;
            }
            cfg.boundary_name = v;
        } else if (strcmp(a, "--dir") == 0) {
            dir = argv[++k];
        } else if (strcmp(a, "--markdown") == 0) {
            markdown = argv[++k];
        } else if (strcmp(a, "--out") == 0) {
            cfg.out_dir = argv[++k];
        } else if (strcmp(a, "--mesh") == 0 || (a[0] != '-' && !is_dir(a))) {
            const char *v = strcmp(a, "--mesh") == 0 ? argv[++k] : a;
            const char **list = strcmp(a, "--mesh") == 0 ? extra : files;
            size_t *count = strcmp(a, "--mesh") == 0 ? &n_extra : &n_files;
            if (*count >= MAX_MESHES) {
                fprintf(stderr, "circlemap_bench: more than %d meshes\n", MAX_MESHES);
                return 2;
            }
            list[(*count)++] = v;
        } else if (a[0] != '-') {
            dir = a;
        } else {
            fprintf(stderr, "circlemap_bench: unknown option '%s'\n", a);
            usage(stderr);
            return 2;
        }
    }
    if (!dir)
        dir = getenv("CM_SHARED_MESHES");
    if (!dir || !*dir)
        dir = "../shared/data/meshes";

    /* The run list: FILE arguments, or the default (or quick) names in dir;
     * then the --mesh extras. */
    static char paths[MAX_MESHES][4096];
    size_t n = 0;
    if (n_files > 0) {
        for (size_t i = 0; i < n_files; i++)
            snprintf(paths[n++], sizeof paths[0], "%s", files[i]);
    } else {
        const char *const *names = quick ? QUICK_MESHES : DEFAULT_MESHES;
        size_t count = quick ? sizeof QUICK_MESHES / sizeof QUICK_MESHES[0]
                             : sizeof DEFAULT_MESHES / sizeof DEFAULT_MESHES[0];
        for (size_t i = 0; i < count; i++)
            snprintf(paths[n++], sizeof paths[0], "%s/%s.obj", dir, names[i]);
    }
    for (size_t i = 0; i < n_extra && n < MAX_MESHES; i++)
        snprintf(paths[n++], sizeof paths[0], "%s", extra[i]);

    if (n_files == 0 && n_extra == 0 && !is_dir(dir)) {
        printf("circlemap_bench: mesh directory %s not found (set CM_SHARED_MESHES or "
               "--dir); nothing to measure\n", dir);
        return 0;
    }

    static bench_row rows[MAX_MESHES];
    int failures = 0;
    for (size_t i = 0; i < n; i++) {
        fprintf(stderr, "circlemap_bench: %s ...\n", paths[i]);
        run_in_child(paths[i], &cfg, &rows[i]);
        if (!rows[i].ok && !rows[i].missing)
            failures++;
        if (rows[i].ok)
            fprintf(stderr, "circlemap_bench:   %lld faces in %.3f s, QC mean %.4f\n",
                    (long long)rows[i].faces, rows[i].t_total, rows[i].qc_mean);
        else
            fprintf(stderr, "circlemap_bench:   %s %s\n",
                    rows[i].missing ? "missing" : "FAILED:",
                    rows[i].missing ? "" : rows[i].message);
    }

    print_table(stdout, &cfg, rows, n);
    if (markdown) {
        FILE *f = fopen(markdown, "w");
        if (!f) {
            fprintf(stderr, "circlemap_bench: cannot write %s: %s\n", markdown, strerror(errno));
            return 1;
        }
        print_table(f, &cfg, rows, n);
        if (fclose(f) != 0) {
            fprintf(stderr, "circlemap_bench: writing %s failed\n", markdown);
            return 1;
        }
    }
    return failures ? 1 : 0;
}
