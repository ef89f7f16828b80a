/* main.c - the circlemap command-line tool: a mesh in (OBJ, or glTF 2.0 as
 * .glb / .gltf), the same mesh with UVs out, plus the statistics document
 * and an SVG preview, for shell scripts.
 * All the work is the library's; this file parses arguments, picks the
 * formats, reports progress and maps statuses to documented exit codes.
 *
 * glTF goes through core/include/circlemap_gltf.h, the same wrapper the daemon uses
 * (server/upload.c, server/worker.c), with the same defaults: glTF input
 * is welded by position unless --no-weld (its vertices are split along
 * normal and UV seams), OBJ only with --weld; a file with several triangle
 * primitives needs --mesh/--primitive, and the error lists them. The
 * output of a glTF input is the input document with TEXCOORD_0 added (GLB
 * or .gltf), or OBJ; an OBJ input can only be written as OBJ, because the
 * wrapper writes glTF by editing the document it read.
 * A .gltf input's external buffers are read from files beside it and
 * nowhere else (gltf_files: the library refuses schemes, absolute paths and
 * '..' leaving the folder, realpath() here a symbolic link leading out); a
 * .gltf output writes its buffer to OUT.bin beside it unless --embed, and
 * relative image URIs are re-based onto OUT's folder. */
#include "blas_select.h"
#include "runtime_env.h"
#include "circlemap.h"
#include "circlemap_gltf.h"
#include "circlemap_error.h"
#include "circlemap_memory.h"
#include "stats_json.h"
#include "atlas_json.h"
#include "gltf_json.h"
#include "circlemap_atlas.h"
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <sys/stat.h>
#include <strings.h>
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
    "usage: circlemap IN OUT [options]\n"
    "\n"
    "Discrete conformal UV map of a disk-topology triangle mesh with circle\n"
    "patterns (Kharevych, Springborn, Schroeder 2006) on its intrinsic Delaunay\n"
    "triangulation.\n"
    "\n"
    "IN is Wavefront OBJ or glTF 2.0 (.glb or .gltf), told by its extension, else\n"
    "by its first bytes ('glTF' magic, a JSON '{'); IN '-' reads stdin, OUT '-'\n"
    "writes stdout. A .gltf's buffers are data: URIs or files beside it, named by\n"
    "relative URIs that stay inside IN's folder (no absolute path, scheme, '..'\n"
    "or symbolic link out of it; none for IN '-'); images are never read.\n"
    "OUT's format comes from its extension (.obj, .glb, .gltf), else --format,\n"
    "else IN's format. An OBJ output has one vt per vertex and faces v/vt; a\n"
    "glTF output is the input document with TEXCOORD_0 added to the mapped\n"
    "primitive and everything else kept. glTF output needs glTF input.\n"
    "A mesh mapped as several charts (see --charts) is packed into [0,1]^2: its\n"
    "OBJ keeps the v lines and has one vt per chart corner (f v/vt); its glTF\n"
    "primitive gets its vertices split along the seams, every attribute and\n"
    "morph target copied (the statistics list each new vertex's old one).\n"
    "A .gltf OUT writes its buffer to OUT.bin beside it (OUT's name with .gltf\n"
    "replaced by .bin; embedded with --embed, and for OUT '-'); relative image\n"
    "URIs are rewritten to reach the same files from OUT's folder.\n"
    "\n"
    "options:\n"
    "  --charts MODE      auto (default): a disk whose natural map meets the bounds\n"
    "                     is one chart as before; any other mesh (closed, holed,\n"
    "                     several parts, non-manifold) is cut into disk charts\n"
    "                     that each meet them, packed into [0,1]^2 | single: one\n"
    "                     disk only, refused otherwise (exit 3)\n"
    "  --max-qc Q         charts: bound on each chart's QC 99th percentile (1.3)\n"
    "  --max-qc-mean Q    charts: bound on each chart's QC mean (1.05)\n"
    "  --min-area A       charts: bound on the 1st percentile of log2 of a face's\n"
    "                     UV area share over its 3D area share (-2)\n"
    "  --resolution N     charts: texels per side of the atlas (1024)\n"
    "  --padding P        charts: texels between charts and from the border (2)\n"
    "  --rotation R       charts: turns a chart may take when packed: free (45-degree\n"
    "                     steps, default) | quarter (90-degree steps) | none; never\n"
    "                     a mirror\n"
    "  --orient O         charts: free (default) | up: a chart whose 3D +y runs along\n"
    "                     it is turned so that up is up in the texture (+v), at some\n"
    "                     cost in packing\n"
    "  --texel-density D  charts: texels per 3D unit instead of the largest that fits\n"
    "                     the square (refused when the charts do not fit --max-pages)\n"
    "  --max-pages N      charts, with --texel-density: squares to fill, side by side\n"
    "                     in u (page p is [p, p+1] x [0, 1], UDIM-style; default 1)\n"
    "  --boundary KIND    natural (default) | curvature | polygon | rectangle | disk\n"
    "                     (all but natural: one disk, one chart)\n"
    "  --corners LIST     ';'-separated corners VERTEX:VALUE, VERTEX a 0-based index\n"
    "                     or a 3D point x,y,z (nearest boundary vertex):\n"
    "                       polygon:   turning angles in degrees, summing to 360\n"
    "                                  (90 convex corner, -90 reflex corner)\n"
    "                       curvature: kappa in radians (others 0), summing to 2 pi\n"
    "                       rectangle: four vertices (VALUE ignored); omitted =\n"
    "                                  chosen automatically\n"
    "  --center VERTEX    disk: the vertex mapped to the centre (index or x,y,z;\n"
    "                     default: the interior vertex nearest the area centroid)\n"
    "  --interior I       auto (default: harmonic for natural; for the others the\n"
    "                     one of the two with no worse QC mean, p99 and max) |\n"
    "                     harmonic (interior vertices cotan-harmonic on the input's\n"
    "                     faces between the circle pattern's boundary, unless that\n"
    "                     folds) | circle (the circle pattern's own vertices)\n"
    "  --triangulation T  intrinsic (default: intrinsic Delaunay) | input (the\n"
    "                     input's own triangles; with --interior circle, the\n"
    "                     paper's plain method)\n"
    "  --weld             merge vertices with identical positions before solving\n"
    "                     (default for glTF input, off for OBJ)\n"
    "  --no-weld          keep vertices with identical positions apart (glTF:\n"
    "                     keep the file's seams; the default for OBJ)\n"
    "  --mesh N           glTF: map primitive --primitive (default 0) of mesh N\n"
    "  --primitive M      glTF: map primitive M of --mesh (default 0); without\n"
    "                     either, every triangle primitive of every mesh in one\n"
    "                     atlas (--charts auto, natural boundary: each primitive\n"
    "                     gets its own TEXCOORD_0, a mesh instanced by several\n"
    "                     nodes is mapped once, other primitives are kept as\n"
    "                     they are); with --charts single or another boundary,\n"
    "                     the file's only triangle primitive (a file with several\n"
    "                     is refused with exit 4 and a list of them)\n"
    "  --format F         obj | glb | gltf: OUT's format when its extension is\n"
    "                     none of these (e.g. OUT '-' for stdout)\n"
    "  --group G          glTF scene: scene (default: every primitive in one atlas)\n"
    "                     | mesh (one [0,1]^2 per glTF mesh) | material (one per\n"
    "                     material: the primitives that share a texture share\n"
    "                     the square)\n"
    "  --texcoord N       glTF OUT: write the UVs as TEXCOORD_N, replacing that set\n"
    "                     or appended after the last, other sets and materials\n"
    "                     untouched (a lightmap set); default 0: TEXCOORD_0, an\n"
    "                     old TEXCOORD_0 moved to the next free set and the\n"
    "                     material remapped to it\n"
    "  --embed            .gltf OUT: the buffer as a base64 data: URI inside OUT\n"
    "                     instead of the file OUT.bin\n"
    "  --unweighted       angle QP with the paper's plain sum of squares (default:\n"
    "                     weights 1/alpha^2, which protect small angles)\n"
    "  --angle-margin R   positivity margin of the angle QP, radians (default 1e-3)\n"
    "  --theta-margin R   Delaunay margin: every theta >= R, radians (default 1e-4)\n"
    "  --crowding C       spread (default) | refuse: a disk, rectangle or polygon map\n"
    "                     crowded below double precision (long protrusions, ragged\n"
    "                     cuts) gets its boundary spread towards arc length and its\n"
    "                     interior harmonic, the try with the least QC mean that\n"
    "                     leaves no face bad (statistics repair.spread; a warning\n"
    "                     on stderr), or is refused like a folded map\n"
    "  --keep-folded      write the map even if flipped or collapsed faces remain\n"
    "                     after repair (default: exit 5, nothing written)\n"
    "  --stats FILE       write the statistics document (JSON); '-' for stdout\n"
    "  --preview FILE     write an SVG of the UV layout coloured by distortion\n"
    "  --normalize        scale UVs into the unit square, keeping the aspect ratio\n"
    "  --dry-run          read the mesh and print the memory estimate on stdout\n"
    "                     (core/include/circlemap_memory.h; OUT may be left out), map nothing\n"
    "  -q, --quiet        no progress and no summary on stderr\n"
    "  -h, --help         this text;  --version  the version\n"
    "\n"
    "exit codes: 0 ok, 1 usage (also: glTF output asked for an OBJ input),\n"
    "2 input unreadable (also a buffer file beside a .gltf), 3 invalid mesh\n"
    "(malformed file, not a disk with --charts single, a glTF extension that cannot\n"
    "be read, a buffer\n"
    "URI refused), 4 invalid or infeasible options (boundary,\n"
    "corners, centre, glTF primitive), 5 solver failure, 6 output not written,\n"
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
    case CM_ERR_FOLDED:
    case CM_ERR_NOMEM:
    case CM_ERR_UNSUPPORTED:
    case CM_ERR_INTERNAL: return EXIT_SOLVER;
    default: return EXIT_MESH;
    }
}

/* Exit code of a failed read: the reader's statuses differ from the
 * pipeline's in meaning (CM_ERR_UNSUPPORTED is a glTF extension that
 * cannot be read, so the file is what is wrong; CM_ERR_BAD_OPTION is a
 * missing or wrong --mesh/--primitive). */
static int exit_code_for_read(cm_status s)
{
    switch (s) {
    case CM_ERR_IO: return EXIT_INPUT;
    case CM_ERR_BAD_OPTION: return EXIT_BOUNDARY;
    case CM_ERR_NOMEM:
    case CM_ERR_INTERNAL: return EXIT_SOLVER;
    default: return EXIT_MESH;
    }
}

typedef enum mesh_format { FMT_UNKNOWN = 0, FMT_OBJ, FMT_GLB, FMT_GLTF } mesh_format;

static const char *format_name(mesh_format f)
{
    return f == FMT_OBJ ? "obj" : f == FMT_GLB ? "glb" : f == FMT_GLTF ? "gltf" : "unknown";
}

static mesh_format format_from_name(const char *name)
{
    if (!strcasecmp(name, "obj")) return FMT_OBJ;
    if (!strcasecmp(name, "glb")) return FMT_GLB;
    if (!strcasecmp(name, "gltf")) return FMT_GLTF;
    return FMT_UNKNOWN;
}

/* By the path's extension (case-insensitive); UNKNOWN for others and "-". */
static mesh_format format_from_path(const char *path)
{
    const char *slash = strrchr(path, '/');
    const char *dot = strrchr(slash ? slash + 1 : path, '.');
    return dot ? format_from_name(dot + 1) : FMT_UNKNOWN;
}

/* By the first bytes, as the daemon sniffs an upload without a name: the
 * GLB magic, a JSON object (after white space and a UTF-8 byte order
 * mark), else OBJ text, whose parser names what is wrong if it is not. */
static mesh_format format_sniff(const char *buf, size_t len)
{
    if (len >= 4 && !memcmp(buf, "glTF", 4)) return FMT_GLB;
    size_t i = 0;
    if (len >= 3 && !memcmp(buf, "\xEF\xBB\xBF", 3)) i = 3;
    while (i < len && (buf[i] == ' ' || buf[i] == '\t' || buf[i] == '\r' || buf[i] == '\n')) i++;
    return i < len && buf[i] == '{' ? FMT_GLTF : FMT_OBJ;
}

/* The whole file (or stdin for "-") into a malloc'd buffer,
 * NUL-terminated (not counted). 0 with errno set on failure. Reads until
 * EOF rather than trusting a size, so a pipe works too. */
static int read_file(const char *path, char **out, size_t *out_len)
{
    int is_stdin = !strcmp(path, "-");
    FILE *f = is_stdin ? stdin : fopen(path, "rb");
    if (!f) return 0;
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc(cap);
    int e = buf ? 0 : ENOMEM;
    while (!e) {
        if (cap - len < 2) {
            char *nb = cap > SIZE_MAX / 2 ? NULL : realloc(buf, 2 * cap);
            if (!nb) { e = ENOMEM; break; }
            buf = nb;
            cap *= 2;
        }
        size_t got = fread(buf + len, 1, cap - len - 1, f);
        len += got;
        if (got == 0) {
            if (ferror(f)) e = errno ? errno : EIO;
            break;
        }
    }
    if (!is_stdin) fclose(f);
    if (e) { free(buf); errno = e; return 0; }
    buf[len] = 0;
    *out = buf;
    *out_len = len;
    return 1;
}

/* ---- glTF files beside the input and the output ------------------------ */

static int write_file(const char *path, const char *buf, size_t len);

/* The folder of `path`, resolved by realpath(); malloc'd, NULL on failure. */
static char *dir_realpath(const char *path)
{
    char *copy = strdup(path);
    if (!copy) return NULL;
    char *slash = strrchr(copy, '/');
    const char *dir = copy;
    if (!slash) dir = ".";
    else if (slash == copy) dir = "/";
    else *slash = 0;
    char *real = realpath(dir, NULL);
    free(copy);
    return real;
}

/* s percent-encoded as a URI path (RFC 3986: unreserved characters and,
 * with keep_slash, '/' as they are); malloc'd. */
static char *uri_encode(const char *s, int keep_slash)
{
    char *out = malloc(3 * strlen(s) + 1), *o = out;
    if (!out) return NULL;
    for (const unsigned char *c = (const unsigned char *)s; *c; c++) {
        if ((*c >= 'A' && *c <= 'Z') || (*c >= 'a' && *c <= 'z') || (*c >= '0' && *c <= '9') || *c == '-' ||
            *c == '.' || *c == '_' || *c == '~' || (keep_slash && *c == '/'))
            *o++ = (char)*c;
        else
            o += sprintf(o, "%%%02X", *c);
    }
    *o = 0;
    return out;
}

/* External buffers of a glTF input, read from files beside it and only
 * there: the library has refused schemes, absolute paths and '..' leaving
 * the folder before asking; here realpath() catches a symbolic link (of the
 * file or of a folder on the way) that leads out of it. */
typedef struct gltf_files {
    char *dir;    /* the input's folder, resolved; NULL for stdin (nothing is read) */
    char **data;  /* the files read, kept until cm_gltf_read has copied them */
    size_t n;
    int io_error; /* the last refusal was a file that could not be read (exit 2) */
} gltf_files;

static int resolve_beside(void *user, const char *uri, const void **data, size_t *len, char *why, size_t why_len)
{
    gltf_files *g = user;
    g->io_error = 0;
    size_t n = strlen(g->dir) + strlen(uri) + 2, dl = strlen(g->dir);
    char *path = malloc(n), *real = NULL, *bytes = NULL, **grown = NULL;
    size_t nbytes = 0;
    int ok = 0;
    if (!path) { snprintf(why, why_len, "out of memory"); return 1; }
    snprintf(path, n, "%s/%s", g->dir, uri);
    if (!(real = realpath(path, NULL))) {
        g->io_error = 1;
        snprintf(why, why_len, "%s: %s", path, strerror(errno));
    } else if (strncmp(real, g->dir, dl) != 0 || (real[dl] != '/' && dl > 1)) {
        snprintf(why, why_len, "%s resolves to %s, outside the input's folder %s (a symbolic link out of it "
                 "is not followed)", path, real, g->dir);
    } else if (!read_file(real, &bytes, &nbytes)) {
        g->io_error = 1;
        snprintf(why, why_len, "%s: %s", real, strerror(errno));
    } else if (!(grown = realloc(g->data, (g->n + 1) * sizeof *g->data))) {
        snprintf(why, why_len, "out of memory");
        free(bytes);
    } else {
        g->data = grown;
        g->data[g->n++] = bytes;
        *data = bytes;
        *len = nbytes;
        ok = 1;
    }
    free(real);
    free(path);
    return ok ? 0 : 1;
}

static void gltf_files_free(gltf_files *g)
{
    for (size_t i = 0; i < g->n; i++) free(g->data[i]);
    free(g->data);
    free(g->dir);
}

/* The path from folder `from` to folder `to` (both resolved, absolute),
 * percent-encoded and ending in '/'; NULL when they are the same (or out of
 * memory). */
static char *relative_folder(const char *from, const char *to)
{
    size_t k = 0, common = 0;
    while (from[k] && from[k] == to[k]) {
        k++;
        if (from[k - 1] == '/') common = k;
    }
    if ((from[k] == 0 || from[k] == '/') && (to[k] == 0 || to[k] == '/')) common = k;
    const char *up = from + common, *down = to + common;
    while (*down == '/') down++;
    size_t ups = 0;
    for (const char *c = up; *c; c++)
        if (*c != '/' && (c == up || c[-1] == '/')) ups++;
    if (ups == 0 && *down == 0) return NULL;
    size_t n = 3 * ups + strlen(down) + 2;
    char *rel = malloc(n);
    if (!rel) return NULL;
    rel[0] = 0;
    for (size_t i = 0; i < ups; i++) strcat(rel, "../");
    if (*down) {
        strcat(rel, down);
        strcat(rel, "/");
    }
    char *enc = uri_encode(rel, 1);
    free(rel);
    return enc;
}

/* OUT.bin for a .gltf OUT: its name with .gltf replaced by .bin, or .bin
 * appended to another name; malloc'd. */
static char *bin_path_for(const char *outp)
{
    size_t n = strlen(outp);
    char *p = malloc(n + 5);
    if (!p) return NULL;
    memcpy(p, outp, n + 1);
    if (n >= 5 && !strcasecmp(p + n - 5, ".gltf")) p[n - 5] = 0;
    strcat(p, ".bin");
    return p;
}

/* glTF output: the document (GLB, or .gltf), with a .gltf file's buffer
 * written to OUT.bin first (unless embed or OUT is stdout) and named by
 * its basename, and relative image URIs re-based from IN's folder onto
 * OUT's. *buf is the document for the caller to write. */
/* The glTF output of a one-chart result (res) or of a multi-chart atlas
 * (atlas, res NULL: then *origin gets the written vertices' input vertices,
 * free it). */
static cm_status write_gltf(const cm_gltf *doc, const cm_mesh *mesh, const cm_result *res,
                            const cm_atlas *atlas, int32_t **origin, size_t *n_origin, const char *in,
                            const char *outp, int binary, int embed, int texcoord, cm_gltf_write_report *rep,
                            char **buf, size_t *len, cm_error *err)
{
    cm_gltf_write_options wo = {0};
    wo.binary = binary;
    wo.texcoord = texcoord;
    wo.report = rep;
    const int to_file = strcmp(outp, "-") != 0;
    char *bin_path = NULL, *bin_uri = NULL, *din = NULL, *dout = NULL, *prefix = NULL;
    uint8_t *bin = NULL;
    size_t bin_len = 0;
    cm_status s = CM_OK;
    if (!binary && !embed && to_file) {
        const char *base;
        if (!(bin_path = bin_path_for(outp)) ||
            !(bin_uri = uri_encode((base = strrchr(bin_path, '/')) ? base + 1 : bin_path, 0)))
            s = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
        wo.buffer_uri = bin_uri;
    }
    if (!s && to_file && strcmp(in, "-") != 0 && (din = dir_realpath(in)) && (dout = dir_realpath(outp)))
        wo.image_uri_prefix = prefix = relative_folder(dout, din);
    if (!s && atlas) s = cm_gltf_write_atlas(doc, mesh, atlas, &wo, buf, len, &bin, &bin_len, origin, n_origin, err);
    else if (!s) s = cm_gltf_write_ex(doc, mesh, res, &wo, buf, len, &bin, &bin_len, err);
    if (!s && bin_path) {
        errno = 0;
        if (!write_file(bin_path, (const char *)bin, bin_len)) {
            s = cm_fail(err, CM_ERR_IO, 0, -1, "%s: %s", bin_path, strerror(errno ? errno : EIO));
            free(*buf);
            *buf = NULL;
        }
    }
    free(bin);
    free(bin_path);
    free(bin_uri);
    free(din);
    free(dout);
    free(prefix);
    return s;
}

/* Strict non-negative int for --mesh / --primitive. */
static int parse_index(const char *s, int *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end || errno || v < 0 || v > 0x7fffffffL) return 0;
    *out = (int)v;
    return 1;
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

/* --dry-run: what the model says this run would need, as "name value"
 * lines: peak_bytes is this program's (CM_MEMORY_PROCESS_BASE included),
 * job_bytes what circlemapd counts against --max-memory for the same file. */
static void print_estimate(const cm_mesh *mesh, const cm_options *opts, size_t file_bytes, int gltf)
{
    int64_t f = (int64_t)cm_mesh_triangle_count(mesh);
    int64_t job = cm_memory_estimate_file(f, opts, (int64_t)file_bytes, gltf);
    printf("triangles %lld\nvertices %lld\npeak_bytes %lld\npeak_mib %.1f\njob_bytes %lld\n", (long long)f,
           (long long)cm_mesh_vertex_count(mesh), (long long)(job + CM_MEMORY_PROCESS_BASE),
           (double)(job + CM_MEMORY_PROCESS_BASE) / (1024.0 * 1024.0), (long long)job);
}

/* A multi-chart atlas: OBJ with a vt per chart corner, or the input glTF
 * with the mapped primitive split along the seams (the statistics then
 * list each written vertex's input vertex, "gltf_vertex_origin"); the
 * atlas statistics document; the SVG preview of the square; a summary line. */
static int write_atlas(const cm_mesh *mesh, const cm_gltf *doc, const cm_atlas *atlas, const char *in,
                       const char *outp, mesh_format out_format, int embed, int texcoord, const char *preview_path,
                       const char *stats_path, int quiet)
{
    const cm_atlas_stats *st = cm_atlas_statistics(atlas);
    cm_error err;
    char *buf = NULL;
    size_t len = 0;
    int32_t *origin = NULL;
    size_t n_origin = 0;
    cm_gltf_write_report trep = {0};
    errno = 0;
    cm_status s = out_format == FMT_OBJ ? cm_atlas_obj_write(mesh, atlas, &buf, &len, &err)
                                        : write_gltf(doc, mesh, NULL, atlas, &origin, &n_origin, in, outp,
                                                     out_format == FMT_GLB, embed, texcoord, &trep, &buf, &len,
                                                     &err);
    if (s != CM_OK || !write_file(outp, buf, len)) {
        fprintf(stderr, "circlemap: cannot write %s: %s\n", outp, s != CM_OK ? err.message : strerror(errno));
        free(buf);
        free(origin);
        return EXIT_OUTPUT;
    }
    free(buf);
    buf = NULL;
    if (preview_path && ((s = cm_atlas_svg_write(mesh, atlas, &buf, &len, &err)) != CM_OK ||
                         !write_file(preview_path, buf, len))) {
        fprintf(stderr, "circlemap: cannot write %s: %s\n", preview_path, s != CM_OK ? err.message : strerror(errno));
        free(buf);
        free(origin);
        return EXIT_OUTPUT;
    }
    free(buf);
    if (stats_path) {
        json_t *j = cm_atlas_stats_to_json(atlas);
        if (j && origin) {
            json_t *arr = json_array();
            for (size_t i = 0; arr && i < n_origin; i++) json_array_append_new(arr, json_integer(origin[i]));
            json_object_set_new(j, "gltf_vertex_origin", arr);
        }
        if (j && doc) json_object_set_new(j, "gltf", cm_gltf_scene_to_json(doc, &trep));
        char *txt = cm_json_document_text(j);
        if (!txt || !write_file(stats_path, txt, strlen(txt))) {
            fprintf(stderr, "circlemap: cannot write %s\n", stats_path);
            free(txt);
            free(origin);
            return EXIT_OUTPUT;
        }
        free(txt);
    }
    free(origin);
    if (!quiet)
        fprintf(stderr,
                "circlemap: %lld triangles in %d pieces, %d charts; QC mean %.4f p99 %.4f; "
                "log2 area p1 %.3f; seam ratio %.3f; flipped %lld; overlapping pairs %lld; "
                "packing %.3f; %.2f s\n",
                (long long)st->triangles, st->pieces, st->charts, st->qc_mean, st->qc_p99, st->area_p1,
                st->seam_ratio, (long long)st->flipped_faces, (long long)st->overlapping_pairs,
                st->pack_efficiency, st->time_total);
    return EXIT_OK;
}

/* The size of the input file when argv[1] names one (the usual
 * `circlemap IN OUT ...`), else -1: the re-exec's choice (runtime_env.h). */
static long long input_size(int argc, char **argv)
{
    struct stat sb;
    if (argc < 2 || argv[1][0] == '-' || stat(argv[1], &sb) != 0 || !S_ISREG(sb.st_mode)) return -1;
    return (long long)sb.st_size;
}

int main(int argc, char **argv)
{
    cm_runtime_reexec_for_input(argv, input_size(argc, argv)); /* may re-exec; see progs/runtime_env.h */
    cm_openmp_serialize();
    const char *in = NULL, *outp = NULL, *stats_path = NULL, *preview_path = NULL;
    const char *corners_arg = NULL, *center_arg = NULL;
    cm_atlas_options ao;
    memset(&ao, 0, sizeof ao);
    cm_options opts;
    memset(&opts, 0, sizeof opts);
    cm_gltf_options go;
    memset(&go, 0, sizeof go);
    int quiet = 0, dry_run = 0;
    int weld = -1; /* -1: the format's default (glTF welds, OBJ does not) */
    int has_mesh = 0, has_prim = 0;
    int embed = 0; /* --embed: a .gltf output keeps its buffer inside */
    int texcoord = 0; /* --texcoord N: the glTF set the new UVs go to */
    int group = 0;    /* --group: 0 scene, 1 mesh, 2 material */
    int32_t *face_group = NULL;
    mesh_format out_format = FMT_UNKNOWN;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_next = i + 1 < argc;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) { fputs(usage_text, stdout); return EXIT_OK; }
        else if (!strcmp(a, "--version")) { printf("circlemap %s\n", CM_VERSION); return EXIT_OK; }
        else if (!strcmp(a, "-q") || !strcmp(a, "--quiet")) quiet = 1;
        else if (!strcmp(a, "--normalize")) opts.normalize = 1;
        else if (!strcmp(a, "--dry-run")) dry_run = 1;
        else if (!strcmp(a, "--weld")) weld = 1;
        else if (!strcmp(a, "--no-weld")) weld = 0;
        else if (!strcmp(a, "--embed")) embed = 1;
        else if ((!strcmp(a, "--mesh") || !strcmp(a, "--primitive")) && has_next) {
            int is_mesh = a[2] == 'm';
            if (!parse_index(argv[++i], is_mesh ? &go.mesh_index : &go.primitive_index)) {
                fprintf(stderr, "circlemap: %s: '%s' is not a non-negative integer\n", a, argv[i]);
                return EXIT_USAGE;
            }
            if (is_mesh) has_mesh = 1;
            else has_prim = 1;
        } else if (!strcmp(a, "--format") && has_next) {
            if (!(out_format = format_from_name(argv[++i]))) {
                fprintf(stderr, "circlemap: --format: '%s' is none of obj, glb, gltf\n", argv[i]);
                return EXIT_USAGE;
            }
        } else if (!strcmp(a, "--unweighted")) opts.unweighted_angles = 1;
        else if (!strcmp(a, "--keep-folded")) opts.keep_folded = 1;
        else if (!strcmp(a, "--crowding") && has_next) {
            const char *k = argv[++i];
            if (!strcmp(k, "spread")) opts.crowding = CM_CROWDING_SPREAD;
            else if (!strcmp(k, "refuse")) opts.crowding = CM_CROWDING_REFUSE;
            else { fprintf(stderr, "circlemap: unknown crowding '%s' (spread or refuse)\n", k); return EXIT_USAGE; }
        }
        else if (!strcmp(a, "--charts") && has_next) {
            const char *k = argv[++i];
            if (!strcmp(k, "auto")) ao.charts = CM_CHARTS_AUTO;
            else if (!strcmp(k, "single")) ao.charts = CM_CHARTS_SINGLE;
            else { fprintf(stderr, "circlemap: unknown charts mode '%s' (auto or single)\n", k); return EXIT_USAGE; }
        } else if ((!strcmp(a, "--max-qc") || !strcmp(a, "--max-qc-mean") || !strcmp(a, "--min-area") ||
                    !strcmp(a, "--padding")) && has_next) {
            char *end = NULL;
            const char *v = argv[++i];
            double x = strtod(v, &end);
            int bad = end == v || *end || !isfinite(x);
            if (!strcmp(a, "--max-qc")) { bad |= x < 1; ao.max_qc_p99 = x; }
            else if (!strcmp(a, "--max-qc-mean")) { bad |= x < 1; ao.max_qc_mean = x; }
            else if (!strcmp(a, "--min-area")) { bad |= x >= 0; ao.min_area_log2 = x; }
            else { bad |= x <= 0 || x > 1e6; ao.padding = x; }
            if (bad) {
                fprintf(stderr, "circlemap: %s: '%s' is not a valid value (QC bounds >= 1, --min-area < 0, "
                        "--padding > 0)\n", a, v);
                return EXIT_USAGE;
            }
        } else if (!strcmp(a, "--resolution") && has_next) {
            int r = 0;
            if (!parse_index(argv[++i], &r) || r < 16 || r > 8192) {
                fprintf(stderr, "circlemap: --resolution: '%s' is not an integer in [16, 8192]\n", argv[i]);
                return EXIT_USAGE;
            }
            ao.resolution = (int)r;
        } else if (!strcmp(a, "--rotation") && has_next) {
            const char *k = argv[++i];
            if (!strcmp(k, "free")) ao.rotation = CM_ATLAS_ROTATE_FREE;
            else if (!strcmp(k, "quarter")) ao.rotation = CM_ATLAS_ROTATE_QUARTER;
            else if (!strcmp(k, "none")) ao.rotation = CM_ATLAS_ROTATE_NONE;
            else { fprintf(stderr, "circlemap: unknown rotation '%s' (free, quarter or none)\n", k); return EXIT_USAGE; }
        } else if (!strcmp(a, "--texel-density") && has_next) {
            char *end = NULL;
            const char *v = argv[++i];
            double x = strtod(v, &end);
            if (end == v || *end || !isfinite(x) || !(x > 0)) {
                fprintf(stderr, "circlemap: --texel-density: '%s' is not a positive number of texels per unit\n", v);
                return EXIT_USAGE;
            }
            ao.texel_density = x;
        } else if (!strcmp(a, "--orient") && has_next) {
            const char *k = argv[++i];
            if (!strcmp(k, "up")) ao.orient_up = 1;
            else if (!strcmp(k, "free")) ao.orient_up = 0;
            else { fprintf(stderr, "circlemap: unknown orient '%s' (up or free)\n", k); return EXIT_USAGE; }
        } else if (!strcmp(a, "--group") && has_next) {
            const char *k = argv[++i];
            if (!strcmp(k, "scene")) group = 0;
            else if (!strcmp(k, "mesh")) group = 1;
            else if (!strcmp(k, "material")) group = 2;
            else { fprintf(stderr, "circlemap: unknown group '%s' (scene, mesh or material)\n", k); return EXIT_USAGE; }
        } else if (!strcmp(a, "--texcoord") && has_next) {
            int r = 0;
            if (!parse_index(argv[++i], &r) || r > 31) {
                fprintf(stderr, "circlemap: --texcoord: '%s' is not a set index in [0, 31]\n", argv[i]);
                return EXIT_USAGE;
            }
            texcoord = r;
        } else if (!strcmp(a, "--max-pages") && has_next) {
            int r = 0;
            if (!parse_index(argv[++i], &r) || r < 1 || r > 1024) {
                fprintf(stderr, "circlemap: --max-pages: '%s' is not an integer in [1, 1024]\n", argv[i]);
                return EXIT_USAGE;
            }
            ao.max_pages = r;
        }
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
        } else if (!strcmp(a, "--interior") && has_next) {
            const char *k = argv[++i];
            if (!strcmp(k, "auto")) opts.interior = CM_INTERIOR_AUTO;
            else if (!strcmp(k, "harmonic")) opts.interior = CM_INTERIOR_HARMONIC;
            else if (!strcmp(k, "circle")) opts.interior = CM_INTERIOR_CIRCLE;
            else { fprintf(stderr, "circlemap: unknown interior '%s' (auto, harmonic or circle)\n", k); return EXIT_USAGE; }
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
    if (dry_run && !outp) outp = "-"; /* nothing is written */
    if (!in || !outp) { fputs(usage_text, stderr); return EXIT_USAGE; }
    if (format_from_path(outp)) out_format = format_from_path(outp);
    go.has_primitive = has_mesh || has_prim;
    go.keep_seams = weld == 0;
    /* A whole glTF scene makes one atlas; one chart needs one primitive. */
    go.all_primitives = ao.charts == CM_CHARTS_AUTO && opts.boundary == CM_BOUNDARY_NATURAL;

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
    cm_gltf *doc = NULL;
    cm_result *res = NULL;
    cm_atlas *atlas = NULL;
    int code = EXIT_OK;
    cm_status s;
    char *bytes = NULL;
    size_t nbytes = 0;
    if (!read_file(in, &bytes, &nbytes)) {
        fprintf(stderr, "circlemap: cannot read %s: %s\n", in, strerror(errno));
        free(corners);
        return EXIT_INPUT;
    }
    mesh_format in_format = format_from_path(in);
    if (!in_format) in_format = format_sniff(bytes, nbytes);
    if (!out_format) out_format = in_format;
    if (in_format == FMT_OBJ && out_format != FMT_OBJ) {
        fprintf(stderr, "circlemap: %s is OBJ, which can only be written as OBJ, not as %s (%s): "
                "glTF output is the input glTF document with UVs added\n", in, format_name(out_format), outp);
        code = EXIT_USAGE;
    } else if (in_format == FMT_OBJ && go.has_primitive) {
        fprintf(stderr, "circlemap: %s is OBJ: --mesh and --primitive are for glTF input\n", in);
        code = EXIT_USAGE;
    } else if (in_format == FMT_OBJ && group) {
        fprintf(stderr, "circlemap: %s is OBJ: --group mesh|material is for glTF input\n", in);
        code = EXIT_USAGE;
    }
    if (code != EXIT_OK) {
        free(bytes);
        free(corners);
        return code;
    }
    if (in_format == FMT_OBJ) {
        cm_obj_options oo = {0};
        oo.weld = weld == 1;
        s = cm_obj_read(bytes, nbytes, &oo, &mesh, &err);
    } else {
        gltf_files gf = {strcmp(in, "-") ? dir_realpath(in) : NULL, NULL, 0, 0};
        if (gf.dir) {
            go.resolve = resolve_beside;
            go.resolve_user = &gf;
        }
        s = cm_gltf_read(bytes, nbytes, &go, &doc, &mesh, &err);
        if (s == CM_ERR_UNSUPPORTED && gf.io_error) s = CM_ERR_IO; /* a buffer file unreadable: exit 2 */
        gltf_files_free(&gf);
    }
    free(bytes); /* the parsed mesh and document are all that is needed */
    if (s != CM_OK) {
        fprintf(stderr, "circlemap: %s (%s): %s: %s\n", in, format_name(in_format), cm_status_name(s),
                err.message);
        free(corners);
        return exit_code_for_read(s);
    }
    /* A set the document cannot take is refused before the work. */
    if (doc && texcoord > 0 && out_format != FMT_OBJ && (s = cm_gltf_check_texcoord(doc, texcoord, &err)) != CM_OK) {
        fprintf(stderr, "circlemap: %s: %s: %s\n", in, cm_status_name(s), err.message);
        code = EXIT_BOUNDARY;
        goto done;
    }
    if (dry_run) {
        print_estimate(mesh, &opts, nbytes, in_format != FMT_OBJ);
        goto done;
    }
    ao.map = opts;
    if (doc && group) {
        /* one square per glTF mesh or material */
        if ((s = cm_gltf_face_groups(doc, mesh, (cm_gltf_grouping)group, &face_group, &err)) != CM_OK) {
            fprintf(stderr, "circlemap: %s: %s\n", cm_status_name(s), err.message);
            code = exit_code_for(s);
            goto done;
        }
        ao.face_group = face_group;
    }
    s = cm_atlas_build(mesh, &ao, &atlas, &err);
    if (ps.bar) fputs("\r\033[K", stderr);
    if (s != CM_OK) {
        fprintf(stderr, "circlemap: %s: %s: %s\n", in, cm_status_name(s), err.message);
        code = exit_code_for(s);
        goto done;
    }
    char *buf = NULL;
    size_t len = 0;
    errno = 0;
    if (!cm_atlas_single(atlas)) {
        code = write_atlas(mesh, doc, atlas, in, outp, out_format, embed, texcoord, preview_path, stats_path, quiet);
        goto done;
    }
    res = (cm_result *)cm_atlas_single(atlas);
    s = out_format == FMT_OBJ ? cm_obj_write(mesh, res, &buf, &len, &err)
                              : write_gltf(doc, mesh, res, NULL, NULL, NULL, in, outp, out_format == FMT_GLB, embed,
                                           texcoord, NULL, &buf, &len, &err);
    if (s != CM_OK || !write_file(outp, buf, len)) {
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
    /* the map is valid but not conformal where it was crowded: say so
     * (even with -q, like the float warning below) */
    if (st->spread_lambda > 0) {
        char weights[96] = "";
        if (st->spread_positive_weights && st->spread_boundary_weight < 1)
            snprintf(weights, sizeof weights, ", positive interior weights, boundary edges x%g",
                     st->spread_boundary_weight);
        else if (st->spread_positive_weights)
            snprintf(weights, sizeof weights, ", positive interior weights");
        fprintf(stderr,
                "circlemap: warning: the conformal %s map was crowded below double precision (%lld "
                "faces bad); its boundary was spread (lambda %g towards arc length%s): QC mean %.4f, "
                "max %.4g (--crowding refuse refuses instead)\n",
                cm_boundary_name(opts.boundary), (long long)st->spread_bad_before, st->spread_lambda,
                weights, st->qc_mean, st->qc_max);
    }
    /* glTF stores TEXCOORD_0 as floats: say when that degrades the map
     * (even with -q: the file is not what the statistics describe) */
    if (out_format != FMT_OBJ && st->float32_invalid_faces > 0)
        fprintf(stderr,
                "circlemap: warning: %s stores UVs as 32-bit floats, in which %lld faces have zero or "
                "negative area (a crowded map: %lld faces below 1e-14 of the mean area); an OBJ "
                "output keeps the doubles\n",
                outp, (long long)st->float32_invalid_faces, (long long)st->tiny_faces);
done:
    free(face_group);
    cm_atlas_free(atlas); /* owns res */
    cm_gltf_free(doc);
    cm_mesh_free(mesh);
    free(corners);
    return code;
}
