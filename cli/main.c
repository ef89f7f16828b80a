/* main.c - the circlemap command-line tool: an OBJ in, an OBJ with UVs out,
 * plus the statistics document and an SVG preview, for shell scripts.
 * All the work is the library's; this file parses arguments, reports
 * progress and maps statuses to documented exit codes. */
#include "circlemap.h"
#include "stats_json.h"
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum {
    EXIT_OK = 0,
    EXIT_USAGE = 1,      /* bad command line */
    EXIT_INPUT = 2,      /* input file unreadable */
    EXIT_MESH = 3,       /* the mesh is invalid (parse or topology) */
    EXIT_BOUNDARY = 4,   /* boundary options invalid or infeasible */
    EXIT_SOLVER = 5,     /* a solver failed or did not converge */
    EXIT_OUTPUT = 6,     /* an output file could not be written */
    EXIT_CANCELED = 7    /* interrupted (SIGINT/SIGTERM) */
};

static const char usage_text[] =
    "usage: circlemap IN.obj OUT.obj [options]\n"
    "\n"
    "Discrete conformal UV map of a disk-topology triangle mesh with circle\n"
    "patterns (Kharevych, Springborn, Schroeder 2006) on its intrinsic Delaunay\n"
    "triangulation. OUT.obj gets one vt per vertex and faces v/vt.\n"
    "\n"
    "options:\n"
    "  --boundary KIND    natural (default) | curvature | polygon | rectangle | disk\n"
    "  --corners LIST     ';'-separated corners VERTEX:VALUE, VERTEX a 0-based index\n"
    "                     or a 3D point x,y,z (nearest boundary vertex):\n"
    "                       polygon:   turning angles in degrees, summing to 360\n"
    "                                  (90 convex corner, -90 reflex corner)\n"
    "                       curvature: kappa in radians (others 0), summing to 2 pi\n"
    "                       rectangle: four vertices (VALUE ignored); omitted =\n"
    "                                  chosen automatically\n"
    "  --center VERTEX    disk: the vertex mapped to the centre (index or x,y,z;\n"
    "                     default: the interior vertex nearest the area centroid)\n"
    "  --triangulation T  intrinsic (default: intrinsic Delaunay) | input (the paper's\n"
    "                     plain mode on the input's own triangles)\n"
    "  --weld             merge vertices with identical positions before solving\n"
    "  --unweighted       angle QP with the paper's plain sum of squares (default:\n"
    "                     weights 1/alpha^2, which protect small angles)\n"
    "  --angle-margin R   positivity margin of the angle QP, radians (default 1e-3)\n"
    "  --theta-margin R   Delaunay margin: every theta >= R, radians (default 1e-4)\n"
    "  --stats FILE       write the statistics document (JSON); '-' for stdout\n"
    "  --preview FILE     write an SVG of the UV layout coloured by distortion\n"
    "  --normalize        scale UVs into the unit square, keeping the aspect ratio\n"
    "  -q, --quiet        no progress and no summary on stderr\n"
    "  -h, --help         this text;  --version  the version\n"
    "\n"
    "exit codes: 0 ok, 1 usage, 2 input unreadable, 3 invalid mesh, 4 invalid or\n"
    "infeasible boundary options, 5 solver failure, 6 output not written,\n"
    "7 interrupted.\n";

static volatile sig_atomic_t interrupted = 0;
static void on_signal(int sig) { (void)sig; interrupted = 1; }

typedef struct progress_state {
    int bar;           /* draw a bar (stderr is a terminal) */
    int last_stage;
    int last_pct;
} progress_state;

static int on_progress(void *user, cm_stage stage, double fraction)
{
    progress_state *p = user;
    if (p->bar) {
        int pct = (int)(fraction * 100.0 + 0.5);
        if (pct > 100) pct = 100;
        if ((int)stage != p->last_stage || pct != p->last_pct) {
            int filled = pct / 5;
            fprintf(stderr, "\r%-10s [%.*s%*s] %3d%%", cm_stage_name(stage), filled,
                    "####################", 20 - filled, "", pct);
            fflush(stderr);
            p->last_stage = (int)stage;
            p->last_pct = pct;
        }
    }
    return interrupted ? 1 : 0;
}

/* Parse "x,y,z" or an integer index. */
static int parse_vertex_ref(const char *s, cm_vertex_ref *ref)
{
    memset(ref, 0, sizeof *ref);
    char *end;
    if (strchr(s, ',')) {
        ref->by_point = 1;
        for (int k = 0; k < 3; k++) {
            errno = 0;
            ref->point[k] = strtod(s, &end);
            if (end == s || errno) return 0;
            s = end;
            if (k < 2) {
                if (*s != ',') return 0;
                s++;
            }
        }
        return *s == 0;
    }
    errno = 0;
    long long v = strtoll(s, &end, 10);
    if (end == s || *end || errno || v < 0) return 0;
    ref->index = v;
    return 1;
}

/* Parse "A:val;B:val;..." (":val" optional when need_value is 0). */
static int parse_corners(const char *arg, int need_value, cm_corner **out, size_t *count, char *why, size_t whylen)
{
    size_t cap = 8, n = 0;
    cm_corner *c = malloc(cap * sizeof *c);
    char *copy = strdup(arg);
    if (!c || !copy) { free(c); free(copy); snprintf(why, whylen, "out of memory"); return 0; }
    char *save = NULL;
    for (char *tok = strtok_r(copy, ";", &save); tok; tok = strtok_r(NULL, ";", &save)) {
        while (*tok == ' ') tok++;
        if (!*tok) continue;
        if (n == cap) {
            cm_corner *g = realloc(c, 2 * cap * sizeof *c);
            if (!g) { free(c); free(copy); snprintf(why, whylen, "out of memory"); return 0; }
            c = g;
            cap *= 2;
        }
        char *colon = strrchr(tok, ':');
        double value = 0;
        if (colon) {
            *colon = 0;
            char *end;
            value = strtod(colon + 1, &end);
            if (end == colon + 1 || *end) {
                snprintf(why, whylen, "corner %zu: '%s' is not a number", n + 1, colon + 1);
                free(c); free(copy); return 0;
            }
        } else if (need_value) {
            snprintf(why, whylen, "corner %zu: '%s' has no ':VALUE'", n + 1, tok);
            free(c); free(copy); return 0;
        }
        if (!parse_vertex_ref(tok, &c[n].vertex)) {
            snprintf(why, whylen, "corner %zu: '%s' is neither a vertex index nor x,y,z", n + 1, tok);
            free(c); free(copy); return 0;
        }
        c[n].value = value;
        n++;
    }
    free(copy);
    *out = c;
    *count = n;
    return 1;
}

static int exit_code_for(cm_status s)
{
    switch (s) {
    case CM_OK: return EXIT_OK;
    case CM_ERR_IO: return EXIT_INPUT;
    case CM_ERR_BAD_OPTION:
    case CM_ERR_INFEASIBLE: return EXIT_BOUNDARY;
    case CM_ERR_CANCELED: return EXIT_CANCELED;
    case CM_ERR_NOT_CONVERGED:
    case CM_ERR_NOMEM:
    case CM_ERR_UNSUPPORTED:
    case CM_ERR_INTERNAL: return EXIT_SOLVER;
    default: return EXIT_MESH;
    }
}

/* Write buf to path through a temporary file and a rename, so that a
 * failed or interrupted run never leaves a truncated output. */
static int write_file(const char *path, const char *buf, size_t len)
{
    if (strcmp(path, "-") == 0) return fwrite(buf, 1, len, stdout) == len && fflush(stdout) == 0;
    size_t n = strlen(path) + 16;
    char *tmp = malloc(n);
    if (!tmp) return 0;
    snprintf(tmp, n, "%s.tmp%ld", path, (long)getpid());
    FILE *f = fopen(tmp, "wb");
    int ok = f && fwrite(buf, 1, len, f) == len;
    if (f && fclose(f) != 0) ok = 0;
    if (ok && rename(tmp, path) != 0) ok = 0;
    if (!ok) remove(tmp);
    free(tmp);
    return ok;
}

int main(int argc, char **argv)
{
    const char *in = NULL, *outp = NULL, *stats_path = NULL, *preview_path = NULL;
    const char *corners_arg = NULL, *center_arg = NULL;
    cm_options opts;
    cm_obj_options oo;
    memset(&opts, 0, sizeof opts);
    memset(&oo, 0, sizeof oo);
    int quiet = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_next = i + 1 < argc;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) { fputs(usage_text, stdout); return EXIT_OK; }
        else if (!strcmp(a, "--version")) { printf("circlemap %s\n", CM_VERSION); return EXIT_OK; }
        else if (!strcmp(a, "-q") || !strcmp(a, "--quiet")) quiet = 1;
        else if (!strcmp(a, "--normalize")) opts.normalize = 1;
        else if (!strcmp(a, "--weld")) oo.weld = 1;
        else if (!strcmp(a, "--unweighted")) opts.unweighted_angles = 1;
        else if (!strcmp(a, "--angle-margin") && has_next) opts.angle_margin = atof(argv[++i]);
        else if (!strcmp(a, "--theta-margin") && has_next) opts.theta_margin = atof(argv[++i]);
        else if (!strcmp(a, "--boundary") && has_next) {
            const char *k = argv[++i];
            if (!strcmp(k, "natural")) opts.boundary = CM_BOUNDARY_NATURAL;
            else if (!strcmp(k, "curvature")) opts.boundary = CM_BOUNDARY_CURVATURE;
            else if (!strcmp(k, "polygon")) opts.boundary = CM_BOUNDARY_POLYGON;
            else if (!strcmp(k, "rectangle")) opts.boundary = CM_BOUNDARY_RECTANGLE;
            else if (!strcmp(k, "disk")) opts.boundary = CM_BOUNDARY_DISK;
            else { fprintf(stderr, "circlemap: unknown boundary '%s'\n", k); return EXIT_USAGE; }
        } else if (!strcmp(a, "--triangulation") && has_next) {
            const char *k = argv[++i];
            if (!strcmp(k, "intrinsic")) opts.triangulation = CM_TRIANGULATION_INTRINSIC_DELAUNAY;
            else if (!strcmp(k, "input")) opts.triangulation = CM_TRIANGULATION_INPUT;
            else { fprintf(stderr, "circlemap: unknown triangulation '%s'\n", k); return EXIT_USAGE; }
        } else if (!strcmp(a, "--corners") && has_next) corners_arg = argv[++i];
        else if (!strcmp(a, "--center") && has_next) center_arg = argv[++i];
        else if (!strcmp(a, "--stats") && has_next) stats_path = argv[++i];
        else if (!strcmp(a, "--preview") && has_next) preview_path = argv[++i];
        else if (a[0] == '-' && a[1] != 0) {
            fprintf(stderr, "circlemap: unknown or incomplete option '%s' (see --help)\n", a);
            return EXIT_USAGE;
        } else if (!in) in = a;
        else if (!outp) outp = a;
        else { fprintf(stderr, "circlemap: unexpected argument '%s'\n", a); return EXIT_USAGE; }
    }
    if (!in || !outp) { fputs(usage_text, stderr); return EXIT_USAGE; }

    cm_corner *corners = NULL;
    if (corners_arg) {
        char why[256];
        int need_value = opts.boundary == CM_BOUNDARY_POLYGON || opts.boundary == CM_BOUNDARY_CURVATURE;
        if (!parse_corners(corners_arg, need_value, &corners, &opts.corner_count, why, sizeof why)) {
            fprintf(stderr, "circlemap: --corners: %s\n", why);
            return EXIT_USAGE;
        }
        opts.corners = corners;
    }
    if (center_arg) {
        if (!parse_vertex_ref(center_arg, &opts.center)) {
            fprintf(stderr, "circlemap: --center: '%s' is neither a vertex index nor x,y,z\n", center_arg);
            free(corners);
            return EXIT_USAGE;
        }
        opts.has_center = 1;
    }

    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    progress_state ps = {(!quiet && isatty(STDERR_FILENO)), -1, -1};
    opts.progress = on_progress;
    opts.progress_user = &ps;

    cm_error err;
    cm_mesh *mesh = NULL;
    cm_result *res = NULL;
    int code = EXIT_OK;
    cm_status s = cm_obj_read_file(in, &oo, &mesh, &err);
    if (s != CM_OK) {
        fprintf(stderr, "circlemap: %s: %s: %s\n", in, cm_status_name(s), err.message);
        free(corners);
        return exit_code_for(s);
    }
    s = cm_parameterize(mesh, &opts, &res, &err);
    if (ps.bar) fputs("\r\033[K", stderr);
    if (s != CM_OK) {
        fprintf(stderr, "circlemap: %s: %s: %s\n", in, cm_status_name(s), err.message);
        code = exit_code_for(s);
        goto done;
    }
    char *buf = NULL;
    size_t len = 0;
    if ((s = cm_obj_write(mesh, res, &buf, &len, &err)) != CM_OK || !write_file(outp, buf, len)) {
        fprintf(stderr, "circlemap: cannot write %s: %s\n", outp, s != CM_OK ? err.message : strerror(errno));
        free(buf);
        code = EXIT_OUTPUT;
        goto done;
    }
    free(buf);
    if (preview_path) {
        buf = NULL;
        if ((s = cm_svg_write(mesh, res, &buf, &len, &err)) != CM_OK || !write_file(preview_path, buf, len)) {
            fprintf(stderr, "circlemap: cannot write %s: %s\n", preview_path, s != CM_OK ? err.message : strerror(errno));
            free(buf);
            code = EXIT_OUTPUT;
            goto done;
        }
        free(buf);
    }
    const cm_stats *st = cm_result_stats(res);
    if (stats_path) {
        char *txt = cm_stats_to_json_text(st);
        if (!txt || !write_file(stats_path, txt, strlen(txt))) {
            fprintf(stderr, "circlemap: cannot write %s\n", stats_path);
            free(txt);
            code = EXIT_OUTPUT;
            goto done;
        }
        free(txt);
    }
    if (!quiet)
        fprintf(stderr,
                "circlemap: %lld triangles; QC mean %.4f p99 %.4f max %.4g; flipped %lld; "
                "boundary crossings %lld; %.2f s\n",
                (long long)st->triangles, st->qc_mean, st->qc_p99, st->qc_max,
                (long long)st->flipped_faces, (long long)st->boundary_self_intersections,
                st->time_total);
done:
    cm_result_free(res);
    cm_mesh_free(mesh);
    free(corners);
    return code;
}
