/* spec.c - the JSON boundary specification of a job: a strict parser into
 * cm_options, its canonical form, and its JSON Schema.
 *
 * The spec carries the same choices as the CLI (boundary kind, corners with
 * turning angles, curvatures, disk centre, triangulation, normalisation,
 * welding, glTF primitive, output format, keeping a folded map, the
 * angle solver's weights and margins under "solver", and the atlas of charts
 * a mesh that is not one disk becomes: "charts", "chart_bounds", "atlas",
 * the CLI's --charts, --max-qc-mean, --max-qc, --min-area, --resolution and
 * --padding, into the cm_atlas_options of circlemap_atlas.h). Boundary kinds follow the paper:
 * natural and prescribed curvature are section 2.3, the polygon is the
 * curvature case with the turning angle kappa_i = pi - (angle sum) at a few
 * corners and 0 elsewhere, the disk is section 2.3.1. Turning angles are in
 * degrees, curvatures in radians, like the CLI.
 *
 * Strict means: every unknown member, wrong type, out-of-range value, or a
 * member that the chosen boundary kind does not use is refused, with the
 * message starting with the JSON path of the offending value
 * ("$.corners[2].turning: expected a number"). Checks that need no mesh are
 * done here, so that a client hears about them when it submits the job:
 * the polygon turning angles must sum to 360 degrees and the curvatures to
 * 2 pi, with the tolerance boundary.c uses (1e-9 rad); a vertex index may be
 * named only once. Whether a vertex exists or is on the boundary needs the
 * mesh and is left to cm_parameterize.
 *
 * Malformed JSON is CM_ERR_PARSE with err->line the line, the column in the
 * message, and the path of the innermost value the parser was in (found by
 * rescanning the valid prefix, since jansson reports only a position).
 */
#include "spec.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Same tolerance as core/disk/boundary.c for the sums (radians). */
#define SPEC_SUM_TOL 1e-9
#define SPEC_MAX_INDEX 2147483647LL /* vertex and glTF indices are int32 */
#define SPEC_MAX_TEXCOORD 31        /* the CLI's --texcoord range */
#define SPEC_PATH_MAX 256           /* longer paths stop at an ancestor */
#define SPEC_KEY_MAX 64             /* longer member names stop the path too */
/* The margins core/solve/angles.c accepts (it refuses others with
 * CM_ERR_BAD_OPTION when the job runs; here the client hears at submit). */
#define SPEC_ANGLE_MARGIN_MAX (M_PI / 6)
#define SPEC_THETA_MARGIN_MAX (M_PI / 2)
/* The atlas's ranges, the CLI's (cli/main.c): texels per side of the
 * square, and the padding in texels (beyond 1e6 texels no atlas fits). */
#define SPEC_RESOLUTION_MIN 16
#define SPEC_RESOLUTION_MAX 8192
#define SPEC_MAX_PAGES 1024
#define SPEC_PADDING_MAX 1e6

/* ---- JSON paths ---------------------------------------------------------- */

typedef struct spec_path {
    char buf[SPEC_PATH_MAX];
    size_t len;
    int truncated; /* a segment did not fit: buf names an ancestor */
} spec_path;

static int is_ident(const char *s, size_t n)
{
    if (n == 0 || (s[0] >= '0' && s[0] <= '9')) return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_'))
            return 0;
    }
    return 1;
}

/* Append a segment (already formatted) or mark the path truncated; once
 * truncated, deeper segments are dropped so the path stays a real ancestor. */
static void path_append(spec_path *p, const char *seg, size_t n)
{
    if (p->truncated || p->len + n + 1 > sizeof p->buf) { p->truncated = 1; return; }
    memcpy(p->buf + p->len, seg, n);
    p->len += n;
    p->buf[p->len] = 0;
}

static void path_init(spec_path *p)
{
    p->buf[0] = '$';
    p->buf[1] = 0;
    p->len = 1;
    p->truncated = 0;
}

/* Member name, decoded (from jansson): .name when it is an identifier,
 * otherwise ["name"] with '"', '\\' and control characters escaped. */
static void path_push_key(spec_path *p, const char *key, size_t n)
{
    char seg[SPEC_KEY_MAX * 6 + 8];
    size_t k = 0;
    if (n > SPEC_KEY_MAX) { p->truncated = 1; return; }
    if (is_ident(key, n)) {
        seg[k++] = '.';
        memcpy(seg + k, key, n);
        k += n;
    } else {
        seg[k++] = '[';
        seg[k++] = '"';
        for (size_t i = 0; i < n; i++) {
            unsigned char c = (unsigned char)key[i];
            if (c == '"' || c == '\\') { seg[k++] = '\\'; seg[k++] = (char)c; }
            else if (c < 0x20) k += (size_t)snprintf(seg + k, sizeof seg - k, "\\u%04x", c);
            else seg[k++] = (char)c;
        }
        seg[k++] = '"';
        seg[k++] = ']';
    }
    path_append(p, seg, k);
}

static void path_push_index(spec_path *p, size_t i)
{
    char seg[32];
    int k = snprintf(seg, sizeof seg, "[%zu]", i);
    path_append(p, seg, (size_t)k);
}

/* Save/restore: segments are pushed and popped around each member. */
typedef struct { size_t len; int truncated; } path_mark;
static path_mark path_save(const spec_path *p) { path_mark m = {p->len, p->truncated}; return m; }
static void path_restore(spec_path *p, path_mark m)
{
    p->len = m.len;
    p->truncated = m.truncated;
    p->buf[p->len] = 0;
}

/* CM_ERR_BAD_OPTION with "PATH: message"; index is the corner's position
 * in its list, or -1. */
static cm_status bad(cm_error *err, const spec_path *p, int64_t index, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static cm_status bad(cm_error *err, const spec_path *p, int64_t index, const char *fmt, ...)
{
    char msg[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return cm_fail(err, CM_ERR_BAD_OPTION, 0, index, "%s: %s", p->buf, msg);
}

static const char *type_name(const json_t *v)
{
    switch (json_typeof(v)) {
    case JSON_OBJECT: return "an object";
    case JSON_ARRAY: return "an array";
    case JSON_STRING: return "a string";
    case JSON_INTEGER: return "an integer";
    case JSON_REAL: return "a number";
    case JSON_TRUE: case JSON_FALSE: return "a boolean";
    case JSON_NULL: return "null";
    }
    return "a value";
}

/* A string value for a message: at most 32 bytes, printable ASCII only,
 * so that a hostile value cannot fill or garble the message. */
static void quote_value(const char *s, size_t n, char *out, size_t cap)
{
    size_t k = 0;
    out[k++] = '"';
    for (size_t i = 0; i < n && k + 6 < cap; i++) {
        if (i == 32) { memcpy(out + k, "...", 3); k += 3; break; }
        unsigned char c = (unsigned char)s[i];
        out[k++] = (c >= 0x20 && c < 0x7f && c != '"' && c != '\\') ? (char)c : '?';
    }
    out[k++] = '"';
    out[k] = 0;
}

/* ---- the path at a parse error --------------------------------------------- */

/* Rescan text[0..pos) (the part jansson consumed before failing) and leave
 * in p the path of the innermost value being parsed. The prefix may end in
 * the middle of anything, so the scan only tracks containers, member names
 * and element counts, and ignores what it does not understand. Member names
 * are taken raw from the text: the raw body of a JSON string is itself a
 * valid escaped string for the bracket form. */
static void path_at(const char *text, size_t pos, spec_path *p)
{
    enum { MAXD = 64 };
    struct { char kind; size_t index; size_t key_off, key_len; int has_key; } st[MAXD];
    size_t depth = 0, deep = 0; /* deep: levels beyond MAXD (not shown) */
    int expect_key = 0;
    size_t i = 0;
    while (i < pos) {
        char c = text[i];
        if (c == '"') {
            size_t start = ++i;
            while (i < pos && text[i] != '"') i += (text[i] == '\\') ? 2 : 1;
            if (i > pos) i = pos;
            size_t n = i - start;
            int closed = i < pos;
            if (closed) i++; /* closing quote */
            /* a name cut by the error is not a name: the object is the place */
            if (!deep && depth && st[depth - 1].kind == '{' && expect_key && closed) {
                st[depth - 1].key_off = start;
                st[depth - 1].key_len = n;
                st[depth - 1].has_key = 1;
                expect_key = 0;
            }
            continue;
        }
        if (c == '{' || c == '[') {
            if (depth < MAXD && !deep) {
                st[depth].kind = c;
                st[depth].index = 0;
                st[depth].has_key = 0;
                depth++;
            } else {
                deep++;
            }
            expect_key = (c == '{');
        } else if (c == '}' || c == ']') {
            if (deep) deep--;
            else if (depth) depth--;
            expect_key = 0;
        } else if (c == ',') {
            if (!deep && depth) {
                if (st[depth - 1].kind == '[') st[depth - 1].index++;
                else { st[depth - 1].has_key = 0; expect_key = 1; }
            }
        }
        i++;
    }
    path_init(p);
    for (size_t d = 0; d < depth; d++) {
        if (st[d].kind == '[') {
            /* the element being parsed: "[" at the end names element 0 */
            path_push_index(p, st[d].index);
        } else if (st[d].has_key) {
            const char *k = text + st[d].key_off;
            size_t n = st[d].key_len, j;
            /* the text failed to parse, so a name may hold anything: keep
             * printable ASCII names only, so the message stays UTF-8 */
            for (j = 0; j < n; j++)
                if ((unsigned char)k[j] < 0x20 || (unsigned char)k[j] >= 0x7f) break;
            if (j < n || n > SPEC_KEY_MAX) { p->truncated = 1; break; }
            if (is_ident(k, n)) {
                path_push_key(p, k, n);
            } else {
                char seg[SPEC_KEY_MAX + 8];
                seg[0] = '[';
                seg[1] = '"';
                memcpy(seg + 2, k, n);
                seg[n + 2] = '"';
                seg[n + 3] = ']';
                path_append(p, seg, n + 4);
            }
        } else {
            break; /* in an object between members: the object is the place */
        }
    }
}

/* ---- values ---------------------------------------------------------------- */

/* An integer 0..SPEC_MAX_INDEX. A real with no fractional part counts as an
 * integer, as in JSON Schema, so the published schema and the parser agree. */
static cm_status get_index(const json_t *v, const spec_path *p, int64_t index, int64_t *out, cm_error *err)
{
    if (json_is_integer(v)) {
        json_int_t x = json_integer_value(v);
        if (x < 0 || x > SPEC_MAX_INDEX)
            return bad(err, p, index, "expected an integer in 0..%lld, got %lld",
                       SPEC_MAX_INDEX, (long long)x);
        *out = (int64_t)x;
        return CM_OK;
    }
    if (json_is_real(v)) {
        double x = json_real_value(v);
        if (x != floor(x))
            return bad(err, p, index, "expected an integer, got %.17g", x);
        if (x < 0 || x > (double)SPEC_MAX_INDEX)
            return bad(err, p, index, "expected an integer in 0..%lld, got %.17g", SPEC_MAX_INDEX, x);
        *out = (int64_t)x;
        return CM_OK;
    }
    return bad(err, p, index, "expected a non-negative integer, got %s", type_name(v));
}

static cm_status get_number(const json_t *v, const spec_path *p, int64_t index, double *out, cm_error *err)
{
    if (!json_is_number(v))
        return bad(err, p, index, "expected a number, got %s", type_name(v));
    *out = json_number_value(v);
    if (!isfinite(*out)) /* jansson refuses overflow, but be sure */
        return bad(err, p, index, "expected a finite number");
    return CM_OK;
}

static cm_status get_bool(const json_t *v, const spec_path *p, int *out, cm_error *err)
{
    if (!json_is_boolean(v))
        return bad(err, p, -1, "expected true or false, got %s", type_name(v));
    *out = json_is_true(v) ? 1 : 0;
    return CM_OK;
}

/* A string from a fixed list; returns its position in *out. */
static cm_status get_enum(const json_t *v, const spec_path *p, const char *const *names, int n,
                          int *out, cm_error *err)
{
    char list[160] = "";
    size_t k = 0;
    for (int i = 0; i < n; i++)
        k += (size_t)snprintf(list + k, sizeof list - k, "%s%s", i ? ", " : "", names[i]);
    if (!json_is_string(v))
        return bad(err, p, -1, "expected one of %s, got %s", list, type_name(v));
    const char *s = json_string_value(v);
    size_t len = json_string_length(v);
    for (int i = 0; i < n; i++)
        if (strlen(names[i]) == len && memcmp(names[i], s, len) == 0) { *out = i; return CM_OK; }
    char q[48];
    quote_value(s, len, q, sizeof q);
    return bad(err, p, -1, "expected one of %s, got %s", list, q);
}

static const char *const BOUNDARY_NAMES[] = {"natural", "curvature", "polygon", "rectangle", "disk"};
static const char *const TRIANGULATION_NAMES[] = {"intrinsic", "input"};
static const char *const INTERIOR_NAMES[] = {"auto", "harmonic", "circle"};
static const char *const CROWDING_NAMES[] = {"spread", "refuse"};
static const char *const OUTPUT_NAMES[] = {"glb", "gltf", "obj"};
static const char *const CHARTS_NAMES[] = {"auto", "single"};

/* What the value member of a vertex reference means for each list. */
typedef enum ref_value {
    REF_NONE,      /* center: no value */
    REF_TURNING,   /* polygon corner: "turning" required, degrees in (-180, 180) */
    REF_RECT,      /* rectangle corner: "turning" optional, must be 90 */
    REF_KAPPA      /* curvature: "value" required, radians in (-pi, pi) */
} ref_value;

/* {"vertex": i} or {"point": [x, y, z]}, plus the value member of `kind`.
 * index is the position in the list (for err->index), or -1. */
static cm_status parse_ref(const json_t *o, spec_path *p, int64_t index, ref_value kind,
                           cm_vertex_ref *ref, double *value, cm_error *err)
{
    const char *vkey = kind == REF_KAPPA ? "value" : (kind == REF_NONE ? NULL : "turning");
    const char *allowed = kind == REF_NONE ? "vertex, point"
                        : kind == REF_KAPPA ? "vertex, point, value" : "vertex, point, turning";
    if (!json_is_object(o))
        return bad(err, p, index, "expected an object with \"vertex\" or \"point\", got %s", type_name(o));
    int has_vertex = 0, has_point = 0, has_value = 0;
    memset(ref, 0, sizeof *ref);
    if (value) *value = kind == REF_RECT ? 90.0 : 0.0;
    const char *key;
    size_t klen;
    json_t *v;
    json_object_keylen_foreach((json_t *)o, key, klen, v) {
        path_mark m = path_save(p);
        path_push_key(p, key, klen);
        cm_status st = CM_OK;
        if (klen == 6 && !memcmp(key, "vertex", 6)) {
            has_vertex = 1;
            st = get_index(v, p, index, &ref->index, err);
        } else if (klen == 5 && !memcmp(key, "point", 5)) {
            has_point = 1;
            ref->by_point = 1;
            if (!json_is_array(v))
                st = bad(err, p, index, "expected an array of 3 numbers, got %s", type_name(v));
            else if (json_array_size(v) != 3)
                st = bad(err, p, index, "expected 3 coordinates, got %zu", json_array_size(v));
            for (size_t j = 0; st == CM_OK && j < 3; j++) {
                path_mark m2 = path_save(p);
                path_push_index(p, j);
                st = get_number(json_array_get(v, j), p, index, &ref->point[j], err);
                path_restore(p, m2);
            }
        } else if (vkey && klen == strlen(vkey) && !memcmp(key, vkey, klen)) {
            has_value = 1;
            double x = 0;
            st = get_number(v, p, index, &x, err);
            if (st == CM_OK && kind == REF_TURNING && !(x > -180.0 && x < 180.0))
                st = bad(err, p, index, "turning angle %.17g is not in (-180, 180) degrees", x);
            else if (st == CM_OK && kind == REF_RECT && x != 90.0)
                st = bad(err, p, index, "a rectangle's corners turn by 90 degrees, got %.17g", x);
            else if (st == CM_OK && kind == REF_KAPPA && !(x > -M_PI && x < M_PI))
                st = bad(err, p, index, "curvature %.17g is not in (-pi, pi) radians", x);
            if (st == CM_OK) *value = x;
        } else {
            st = bad(err, p, index, "unknown field (expected %s)", allowed);
        }
        if (st != CM_OK) return st;
        path_restore(p, m);
    }
    if (has_vertex && has_point)
        return bad(err, p, index, "give either \"vertex\" or \"point\", not both");
    if (!has_vertex && !has_point)
        return bad(err, p, index, "needs \"vertex\" (an index) or \"point\" ([x, y, z])");
    if (!has_value && (kind == REF_TURNING || kind == REF_KAPPA))
        return bad(err, p, index, "needs \"%s\" (%s)", vkey,
                   kind == REF_KAPPA ? "the curvature in radians" : "the turning angle in degrees");
    return CM_OK;
}

static int cmp_pair(const void *a, const void *b)
{
    const int64_t *x = a, *y = b; /* (vertex, position) */
    if (x[0] != y[0]) return x[0] < y[0] ? -1 : 1;
    return x[1] < y[1] ? -1 : x[1] > y[1];
}

/* The first list position (in document order) whose vertex index repeats an
 * earlier one, in *dup (and the earlier position in *first); -1 if none.
 * O(n log n), since a hostile list may be long. */
static cm_status find_duplicate(const cm_corner *c, size_t n, int64_t *dup, int64_t *first)
{
    *dup = *first = -1;
    if (n < 2) return CM_OK;
    int64_t *pairs = malloc(2 * n * sizeof *pairs);
    if (!pairs) return CM_ERR_NOMEM;
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        if (c[i].vertex.by_point) continue;
        pairs[2 * m] = c[i].vertex.index;
        pairs[2 * m + 1] = (int64_t)i;
        m++;
    }
    qsort(pairs, m, 2 * sizeof *pairs, cmp_pair);
    for (size_t i = 1; i < m; i++)
        if (pairs[2 * i] == pairs[2 * i - 2]) {
            /* within a run of equal vertices, positions are sorted: the
             * second one is the earliest repeat of this vertex */
            if (*dup < 0 || pairs[2 * i + 1] < *dup) {
                *dup = pairs[2 * i + 1];
                *first = pairs[2 * i - 1];
            }
            while (i + 1 < m && pairs[2 * i + 2] == pairs[2 * i]) i++;
        }
    free(pairs);
    return CM_OK;
}

/* "corners" or "kappa": an array of references with values. */
static cm_status parse_list(const json_t *v, spec_path *p, ref_value kind, cm_spec *s, cm_error *err)
{
    if (!json_is_array(v))
        return bad(err, p, -1, "expected an array, got %s", type_name(v));
    size_t n = json_array_size(v);
    if (n) {
        s->corners = calloc(n, sizeof *s->corners);
        if (!s->corners) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory reading %s", p->buf);
    }
    for (size_t i = 0; i < n; i++) {
        path_mark m = path_save(p);
        path_push_index(p, i);
        cm_status st = parse_ref(json_array_get(v, i), p, (int64_t)i, kind,
                                 &s->corners[i].vertex, &s->corners[i].value, err);
        if (st != CM_OK) return st;
        path_restore(p, m);
    }
    s->options.corners = s->corners;
    s->options.corner_count = n;
    int64_t dup, first;
    if (find_duplicate(s->corners, n, &dup, &first) != CM_OK)
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory reading %s", p->buf);
    if (dup >= 0) {
        path_mark m = path_save(p);
        path_push_index(p, (size_t)dup);
        path_push_key(p, "vertex", 6);
        cm_status st = bad(err, p, dup, "vertex %lld is already named at index %lld of the list",
                           (long long)s->corners[dup].vertex.index, (long long)first);
        path_restore(p, m);
        return st;
    }
    return CM_OK;
}

/* "gltf": {"mesh": M, "primitive": P, "group": G, "texcoord": N}: the
 * CLI's --mesh and --primitive (one primitive, for one chart or a
 * prescribed boundary), --group (how a whole scene's primitives share
 * squares: scene, mesh or material) and --texcoord (the set the UVs go
 * to). "primitive" needs "mesh"; "group" is for a whole scene, so not with
 * "mesh". */
static const char *const GROUP_NAMES[] = {"scene", "mesh", "material"};

static cm_status parse_gltf(const json_t *v, spec_path *p, cm_spec *s, cm_error *err)
{
    if (!json_is_object(v))
        return bad(err, p, -1, "expected an object {\"mesh\": M, \"primitive\": P}, got %s", type_name(v));
    int has_mesh = 0, has_primitive = 0, has_group = 0;
    const char *key;
    size_t klen;
    json_t *x;
    json_object_keylen_foreach((json_t *)v, key, klen, x) {
        path_mark m = path_save(p);
        path_push_key(p, key, klen);
        int64_t idx = 0;
        int k = 0;
        cm_status st;
        if (klen == 4 && !memcmp(key, "mesh", 4)) {
            has_mesh = 1;
            st = get_index(x, p, -1, &idx, err);
            s->mesh_index = (int)idx;
        } else if (klen == 9 && !memcmp(key, "primitive", 9)) {
            has_primitive = 1;
            st = get_index(x, p, -1, &idx, err);
            s->primitive_index = (int)idx;
        } else if (klen == 5 && !memcmp(key, "group", 5)) {
            has_group = 1;
            st = get_enum(x, p, GROUP_NAMES, 3, &k, err);
            s->gltf_group = k;
        } else if (klen == 8 && !memcmp(key, "texcoord", 8)) {
            st = get_index(x, p, -1, &idx, err);
            if (st == CM_OK && idx > SPEC_MAX_TEXCOORD)
                st = bad(err, p, -1, "texcoord %lld is not a set index in [0, %d]", (long long)idx, SPEC_MAX_TEXCOORD);
            s->texcoord = (int)idx;
        } else {
            st = bad(err, p, -1, "unknown field (expected mesh, primitive, group, texcoord)");
        }
        if (st != CM_OK) return st;
        path_restore(p, m);
    }
    if (has_primitive && !has_mesh) return bad(err, p, -1, "\"primitive\" needs \"mesh\" (the glTF mesh index)");
    if (has_group && has_mesh) {
        path_mark m = path_save(p);
        path_push_key(p, "group", 5);
        cm_status st = bad(err, p, -1, "\"group\" shares squares among a whole scene's primitives; "
                                       "with \"mesh\" one primitive is mapped");
        path_restore(p, m);
        return st;
    }
    s->has_primitive = has_mesh;
    return CM_OK;
}

/* A margin in radians: finite, > 0 and < max. 0 (cm_options' "default")
 * is refused: omitting the member is how a spec asks for the default. */
static cm_status get_margin(const json_t *v, const spec_path *p, double max, const char *max_name,
                            double *out, cm_error *err)
{
    double x = 0;
    cm_status st = get_number(v, p, -1, &x, err);
    if (st != CM_OK) return st;
    if (!(x > 0 && x < max))
        return bad(err, p, -1, "margin %.17g is not in (0, %s) radians (omit it for the default)", x,
                   max_name);
    *out = x;
    return CM_OK;
}

/* "solver": {"unweighted": b, "angle_margin": r, "theta_margin": r}, the
 * CLI's --unweighted, --angle-margin and --theta-margin. */
static cm_status parse_solver(const json_t *v, spec_path *p, cm_spec *s, cm_error *err)
{
    if (!json_is_object(v))
        return bad(err, p, -1, "expected an object {\"unweighted\": B, \"angle_margin\": R, "
                   "\"theta_margin\": R}, got %s", type_name(v));
    const char *key;
    size_t klen;
    json_t *x;
    json_object_keylen_foreach((json_t *)v, key, klen, x) {
        path_mark m = path_save(p);
        path_push_key(p, key, klen);
        cm_status st;
        if (klen == 10 && !memcmp(key, "unweighted", 10))
            st = get_bool(x, p, &s->options.unweighted_angles, err);
        else if (klen == 12 && !memcmp(key, "angle_margin", 12))
            st = get_margin(x, p, SPEC_ANGLE_MARGIN_MAX, "pi/6", &s->options.angle_margin, err);
        else if (klen == 12 && !memcmp(key, "theta_margin", 12))
            st = get_margin(x, p, SPEC_THETA_MARGIN_MAX, "pi/2", &s->options.theta_margin, err);
        else
            st = bad(err, p, -1, "unknown field (expected unweighted, angle_margin, theta_margin)");
        if (st != CM_OK) return st;
        path_restore(p, m);
    }
    return CM_OK;
}

/* An integer in lo..hi; a real with no fractional part counts (as in
 * get_index). */
static cm_status get_int_range(const json_t *v, const spec_path *p, int64_t lo, int64_t hi, int64_t *out,
                               cm_error *err)
{
    double x;
    if (json_is_integer(v)) x = (double)json_integer_value(v);
    else if (json_is_real(v)) x = json_real_value(v);
    else return bad(err, p, -1, "expected an integer, got %s", type_name(v));
    if (x != floor(x)) return bad(err, p, -1, "expected an integer, got %.17g", x);
    if (x < (double)lo || x > (double)hi)
        return bad(err, p, -1, "expected an integer in %lld..%lld, got %.17g", (long long)lo, (long long)hi, x);
    *out = (int64_t)x;
    return CM_OK;
}

/* "chart_bounds": {"qc_mean": q, "qc_p99": q, "area_log2_p1": a}, the
 * CLI's --max-qc-mean, --max-qc and --min-area: what every chart's map
 * must meet (circlemap_atlas.h). A QC is at least 1, so a bound below 1
 * could never be met; the area bound is a log2 ratio below 0 (0 is the
 * library's "default", so it could not be asked for anyway). */
static cm_status parse_chart_bounds(const json_t *v, spec_path *p, cm_spec *s, cm_error *err)
{
    if (!json_is_object(v))
        return bad(err, p, -1, "expected an object {\"qc_mean\": Q, \"qc_p99\": Q, \"area_log2_p1\": A}, "
                   "got %s", type_name(v));
    const char *key;
    size_t klen;
    json_t *x;
    json_object_keylen_foreach((json_t *)v, key, klen, x) {
        path_mark m = path_save(p);
        path_push_key(p, key, klen);
        double d = 0;
        cm_status st;
        int qc_mean = klen == 7 && !memcmp(key, "qc_mean", 7), qc_p99 = klen == 6 && !memcmp(key, "qc_p99", 6);
        if (qc_mean || qc_p99) {
            st = get_number(x, p, -1, &d, err);
            if (st == CM_OK && !(d >= 1))
                st = bad(err, p, -1, "bound %.17g is below 1 (a QC is at least 1; omit it for the default)", d);
            if (st == CM_OK) *(qc_mean ? &s->atlas.max_qc_mean : &s->atlas.max_qc_p99) = d;
        } else if (klen == 12 && !memcmp(key, "area_log2_p1", 12)) {
            st = get_number(x, p, -1, &d, err);
            if (st == CM_OK && !(d < 0))
                st = bad(err, p, -1, "bound %.17g is not below 0 (a log2 area ratio: -2 is the default, "
                         "-1e9 no bound)", d);
            if (st == CM_OK) s->atlas.min_area_log2 = d;
        } else {
            st = bad(err, p, -1, "unknown field (expected qc_mean, qc_p99, area_log2_p1)");
        }
        if (st != CM_OK) return st;
        path_restore(p, m);
    }
    return CM_OK;
}

/* "atlas": {"resolution": n, "padding": t, "rotation": r, "orient": o,
 * "texel_density": d, "max_pages": p}, the CLI's --resolution, --padding,
 * --rotation, --orient, --texel-density and --max-pages: the square's
 * texels per side, the texels between charts and from its border, the
 * turns a chart may take, whether charts are turned so that 3D +y runs up
 * (where that costs little packing), texels per 3D unit instead of fitting
 * one square, and the squares a density may fill (only with
 * texel_density). */
static const char *const ORIENT_NAMES[] = {"free", "up"};

static cm_status parse_atlas(const json_t *v, spec_path *p, cm_spec *s, cm_error *err)
{
    if (!json_is_object(v))
        return bad(err, p, -1, "expected an object {\"resolution\": N, \"padding\": T}, got %s", type_name(v));
    const char *key;
    size_t klen;
    json_t *x;
    json_object_keylen_foreach((json_t *)v, key, klen, x) {
        path_mark m = path_save(p);
        path_push_key(p, key, klen);
        cm_status st = CM_OK; /* the rotation branch sets it only on a refusal */
        if (klen == 10 && !memcmp(key, "resolution", 10)) {
            int64_t r = 0;
            st = get_int_range(x, p, SPEC_RESOLUTION_MIN, SPEC_RESOLUTION_MAX, &r, err);
            if (st == CM_OK) s->atlas.resolution = (int)r;
        } else if (klen == 7 && !memcmp(key, "padding", 7)) {
            double d = 0;
            st = get_number(x, p, -1, &d, err);
            if (st == CM_OK && !(d > 0 && d <= SPEC_PADDING_MAX))
                st = bad(err, p, -1, "padding %.17g is not in (0, 1e6] texels (omit it for the default)", d);
            if (st == CM_OK) s->atlas.padding = d;
        } else if (klen == 8 && !memcmp(key, "rotation", 8)) {
            const char *r = json_string_value(x);
            if (!r) st = bad(err, p, -1, "expected \"free\", \"quarter\" or \"none\", got %s", type_name(x));
            else if (!strcmp(r, "free")) s->atlas.rotation = CM_ATLAS_ROTATE_FREE;
            else if (!strcmp(r, "quarter")) s->atlas.rotation = CM_ATLAS_ROTATE_QUARTER;
            else if (!strcmp(r, "none")) s->atlas.rotation = CM_ATLAS_ROTATE_NONE;
            else st = bad(err, p, -1, "unknown rotation (expected free, quarter or none)");
        } else if (klen == 13 && !memcmp(key, "texel_density", 13)) {
            double d = 0;
            st = get_number(x, p, -1, &d, err);
            if (st == CM_OK && !(d > 0 && isfinite(d)))
                st = bad(err, p, -1, "texel_density %.17g is not a positive number of texels per unit", d);
            if (st == CM_OK) s->atlas.texel_density = d;
        } else if (klen == 6 && !memcmp(key, "orient", 6)) {
            int k = 0;
            st = get_enum(x, p, ORIENT_NAMES, 2, &k, err);
            if (st == CM_OK) s->atlas.orient_up = k;
        } else if (klen == 9 && !memcmp(key, "max_pages", 9)) {
            int64_t r = 0;
            st = get_int_range(x, p, 1, SPEC_MAX_PAGES, &r, err);
            if (st == CM_OK) s->atlas.max_pages = (int)r;
        } else {
            st = bad(err, p, -1, "unknown field (expected resolution, padding, rotation, orient, "
                                 "texel_density, max_pages)");
        }
        if (st != CM_OK) return st;
        path_restore(p, m);
    }
    if (s->atlas.max_pages > 1 && s->atlas.texel_density == 0) {
        path_mark m = path_save(p);
        path_push_key(p, "max_pages", 9);
        cm_status st = bad(err, p, -1, "max_pages %d needs texel_density (fitting one square never "
                                       "needs a second)", s->atlas.max_pages);
        path_restore(p, m);
        return st;
    }
    return CM_OK;
}

/* Which boundary kinds use a member. */
static cm_status check_allowed(const char *member, cm_boundary_kind kind, spec_path *p, cm_error *err)
{
    const char *only = NULL;
    int ok = 1;
    if (!strcmp(member, "corners")) {
        ok = kind == CM_BOUNDARY_POLYGON || kind == CM_BOUNDARY_RECTANGLE;
        only = "polygon and rectangle";
    } else if (!strcmp(member, "kappa")) {
        ok = kind == CM_BOUNDARY_CURVATURE;
        only = "curvature";
    } else if (!strcmp(member, "center")) {
        ok = kind == CM_BOUNDARY_DISK;
        only = "disk";
    }
    if (ok) return CM_OK;
    return bad(err, p, -1, "not allowed with boundary \"%s\" (only with %s)", BOUNDARY_NAMES[kind], only);
}

static int all_space(const char *t, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (t[i] != ' ' && t[i] != '\t' && t[i] != '\n' && t[i] != '\r') return 0;
    return 1;
}

/* The checks across members, once all are read. has_atlas_member: bit 0
 * "chart_bounds" given, bit 1 "atlas" given: they shape charts, which only
 * charts auto with the natural boundary makes (a prescribed boundary maps
 * one disk as one chart, cm_atlas_build). */
static cm_status check_whole(const cm_spec *s, int has_list, int has_atlas_member, spec_path *p, cm_error *err)
{
    const cm_options *o = &s->options;
    path_mark m = path_save(p);
    cm_status st = CM_OK;
    if (has_atlas_member && (s->atlas.charts == CM_CHARTS_SINGLE || o->boundary != CM_BOUNDARY_NATURAL)) {
        const char *member = (has_atlas_member & 1) ? "chart_bounds" : "atlas";
        path_push_key(p, member, strlen(member));
        if (s->atlas.charts == CM_CHARTS_SINGLE)
            st = bad(err, p, -1, "not allowed with \"charts\": \"single\" (only with charts auto and the "
                     "natural boundary)");
        else
            st = bad(err, p, -1, "not allowed with boundary \"%s\" (only with the natural boundary: "
                     "a prescribed boundary maps one disk as one chart)", BOUNDARY_NAMES[o->boundary]);
        path_restore(p, m);
        return st;
    }
    if (o->boundary == CM_BOUNDARY_POLYGON || o->boundary == CM_BOUNDARY_CURVATURE) {
        int poly = o->boundary == CM_BOUNDARY_POLYGON;
        path_push_key(p, poly ? "corners" : "kappa", poly ? 7 : 5);
        if (!has_list)
            return bad(err, p, -1, "required with boundary \"%s\"", BOUNDARY_NAMES[o->boundary]);
        double sum = 0;
        for (size_t i = 0; i < o->corner_count; i++)
            sum += poly ? o->corners[i].value * M_PI / 180.0 : o->corners[i].value;
        if (fabs(sum - 2 * M_PI) > SPEC_SUM_TOL) {
            if (poly)
                st = bad(err, p, -1, "the turning angles sum to %.10g degrees; they must sum to 360",
                         sum * 180.0 / M_PI);
            else
                st = bad(err, p, -1, "the curvatures sum to %.12g rad; they must sum to 2 pi (%.12g)",
                         sum, 2 * M_PI);
        }
    } else if (o->boundary == CM_BOUNDARY_RECTANGLE && o->corner_count != 0 && o->corner_count != 4) {
        path_push_key(p, "corners", 7);
        st = bad(err, p, -1, "a rectangle takes 4 corners or none (chosen automatically), got %zu",
                 o->corner_count);
    }
    path_restore(p, m);
    return st;
}

cm_status cm_spec_parse(const char *text, size_t len, cm_spec **out, cm_error *err)
{
    cm_error_clear(err);
    *out = NULL;
    cm_spec *s = calloc(1, sizeof *s);
    if (!s) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    s->weld = -1;
    if (len == 0 || all_space(text, len)) { *out = s; return CM_OK; }

    spec_path path;
    path_init(&path);
    json_error_t jerr;
    /* DECODE_ANY: a scalar at the top is valid JSON of the wrong type, which
     * we report as such instead of as a syntax error. */
    json_t *root = json_loadb(text, len, JSON_REJECT_DUPLICATES | JSON_DECODE_ANY, &jerr);
    if (!root) {
        size_t pos = jerr.position > 0 ? (size_t)jerr.position : 0;
        if (pos > len) pos = len;
        /* jansson's position is after the offending token, which may close
         * the container the error is in ({"vertex": }): rescan up to the
         * token's start. Not for a duplicate name, which is the place. */
        const char *near = strstr(jerr.text, " near '");
        if (near && json_error_code(&jerr) != json_error_duplicate_key) {
            const char *tok = near + 7;
            size_t tl = strlen(tok);
            if (tl > 1 && tok[tl - 1] == '\'' && tl - 1 <= pos &&
                memcmp(text + pos - (tl - 1), tok, tl - 1) == 0)
                pos -= tl - 1;
        }
        path_at(text, pos, &path);
        cm_spec_free(s);
        if (json_error_code(&jerr) == json_error_out_of_memory)
            return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory parsing the spec");
        return cm_fail(err, CM_ERR_PARSE, jerr.line > 0 ? jerr.line : 1, -1,
                       "%s: malformed JSON at line %d, column %d: %s", path.buf,
                       jerr.line > 0 ? jerr.line : 1, jerr.column > 0 ? jerr.column : 1, jerr.text);
    }
    cm_status st = CM_OK;
    if (!json_is_object(root)) {
        st = bad(err, &path, -1, "expected an object, got %s", type_name(root));
        goto done;
    }
    /* The boundary first: what the other members may be depends on it. */
    json_t *b = json_object_get(root, "boundary");
    if (b) {
        int k = 0;
        path_push_key(&path, "boundary", 8);
        if ((st = get_enum(b, &path, BOUNDARY_NAMES, 5, &k, err)) != CM_OK) goto done;
        s->options.boundary = (cm_boundary_kind)k;
        path_init(&path);
    }
    int has_list = 0, has_atlas_member = 0;
    const char *key;
    size_t klen;
    json_t *v;
    json_object_keylen_foreach(root, key, klen, v) {
        path_init(&path);
        path_push_key(&path, key, klen);
        int k = 0;
        if (strlen(key) != klen) {
            st = bad(err, &path, -1, "unknown field");
        } else if (!strcmp(key, "boundary")) {
            continue; /* done above */
        } else if (!strcmp(key, "corners")) {
            if ((st = check_allowed(key, s->options.boundary, &path, err)) == CM_OK)
                st = parse_list(v, &path, s->options.boundary == CM_BOUNDARY_RECTANGLE ? REF_RECT : REF_TURNING, s, err);
            has_list = 1;
        } else if (!strcmp(key, "kappa")) {
            if ((st = check_allowed(key, s->options.boundary, &path, err)) == CM_OK)
                st = parse_list(v, &path, REF_KAPPA, s, err);
            has_list = 1;
        } else if (!strcmp(key, "center")) {
            if ((st = check_allowed(key, s->options.boundary, &path, err)) == CM_OK)
                st = parse_ref(v, &path, -1, REF_NONE, &s->options.center, NULL, err);
            s->options.has_center = 1;
        } else if (!strcmp(key, "triangulation")) {
            st = get_enum(v, &path, TRIANGULATION_NAMES, 2, &k, err);
            s->options.triangulation = k ? CM_TRIANGULATION_INPUT : CM_TRIANGULATION_INTRINSIC_DELAUNAY;
        } else if (!strcmp(key, "interior")) {
            st = get_enum(v, &path, INTERIOR_NAMES, 3, &k, err);
            s->options.interior = k == 2 ? CM_INTERIOR_CIRCLE : k == 1 ? CM_INTERIOR_HARMONIC : CM_INTERIOR_AUTO;
        } else if (!strcmp(key, "normalize")) {
            st = get_bool(v, &path, &s->options.normalize, err);
        } else if (!strcmp(key, "weld")) {
            st = get_bool(v, &path, &s->weld, err);
        } else if (!strcmp(key, "gltf")) {
            st = parse_gltf(v, &path, s, err);
        } else if (!strcmp(key, "keep_folded")) {
            st = get_bool(v, &path, &s->options.keep_folded, err);
        } else if (!strcmp(key, "crowding")) {
            st = get_enum(v, &path, CROWDING_NAMES, 2, &k, err);
            s->options.crowding = k ? CM_CROWDING_REFUSE : CM_CROWDING_SPREAD;
        } else if (!strcmp(key, "solver")) {
            st = parse_solver(v, &path, s, err);
        } else if (!strcmp(key, "output")) {
            if ((st = get_enum(v, &path, OUTPUT_NAMES, 3, &k, err)) == CM_OK)
                snprintf(s->output, sizeof s->output, "%s", OUTPUT_NAMES[k]);
        } else if (!strcmp(key, "charts")) {
            st = get_enum(v, &path, CHARTS_NAMES, 2, &k, err);
            s->atlas.charts = k ? CM_CHARTS_SINGLE : CM_CHARTS_AUTO;
        } else if (!strcmp(key, "chart_bounds")) {
            st = parse_chart_bounds(v, &path, s, err);
            has_atlas_member |= 1;
        } else if (!strcmp(key, "atlas")) {
            st = parse_atlas(v, &path, s, err);
            has_atlas_member |= 2;
        } else {
            st = bad(err, &path, -1, "unknown field (expected boundary, corners, kappa, center, "
                     "triangulation, interior, normalize, weld, gltf, output, keep_folded, crowding, solver, "
                     "charts, chart_bounds, atlas)");
        }
        if (st != CM_OK) goto done;
    }
    path_init(&path);
    st = check_whole(s, has_list, has_atlas_member, &path, err);
done:
    json_decref(root);
    if (st != CM_OK) { cm_spec_free(s); return st; }
    *out = s;
    return CM_OK;
}

void cm_spec_free(cm_spec *s)
{
    if (!s) return;
    free(s->corners);
    free(s);
}

/* ---- canonical form -------------------------------------------------------- */

/* Members are inserted in sorted order, so the document dumps the same with
 * or without JSON_SORT_KEYS. */
static json_t *ref_json(const cm_vertex_ref *r, const char *vkey, double value)
{
    json_t *o = json_object();
    if (!o) return NULL;
    int bad_alloc = 0;
    if (r->by_point) {
        json_t *pt = json_pack("[f,f,f]", r->point[0], r->point[1], r->point[2]);
        bad_alloc |= json_object_set_new(o, "point", pt);
    }
    if (vkey) bad_alloc |= json_object_set_new(o, vkey, json_real(value)); /* "turning" / "value" */
    if (!r->by_point) bad_alloc |= json_object_set_new(o, "vertex", json_integer((json_int_t)r->index));
    if (bad_alloc) { json_decref(o); return NULL; }
    return o;
}

json_t *cm_spec_to_json(const cm_spec *s)
{
    if (!s) return NULL;
    const cm_options *o = &s->options;
    const cm_atlas_options *a = &s->atlas;
    json_t *j = json_object();
    if (!j) return NULL;
    int fail = 0;
    /* the atlas members as keep_folded below: only when not the default */
    if (a->resolution > 0 || a->padding > 0 || a->rotation != CM_ATLAS_ROTATE_FREE ||
        a->texel_density > 0 || a->max_pages > 0 || a->orient_up) {
        static const char *const rotation[] = {"free", "quarter", "none"};
        json_t *at = json_object();
        if (!at) fail = 1;
        else {
            if (a->max_pages > 0) fail |= json_object_set_new(at, "max_pages", json_integer(a->max_pages));
            if (a->orient_up) fail |= json_object_set_new(at, "orient", json_string("up"));
            if (a->padding > 0) fail |= json_object_set_new(at, "padding", json_real(a->padding));
            if (a->resolution > 0) fail |= json_object_set_new(at, "resolution", json_integer(a->resolution));
            if (a->rotation != CM_ATLAS_ROTATE_FREE)
                fail |= json_object_set_new(at, "rotation", json_string(rotation[a->rotation]));
            if (a->texel_density > 0)
                fail |= json_object_set_new(at, "texel_density", json_real(a->texel_density));
            fail |= json_object_set_new(j, "atlas", at);
        }
    }
    fail |= json_object_set_new(j, "boundary", json_string(BOUNDARY_NAMES[o->boundary]));
    if (o->boundary == CM_BOUNDARY_DISK && o->has_center)
        fail |= json_object_set_new(j, "center", ref_json(&o->center, NULL, 0));
    if (a->max_qc_mean > 0 || a->max_qc_p99 > 0 || a->min_area_log2 != 0) {
        json_t *cb = json_object();
        if (!cb) fail = 1;
        else {
            if (a->min_area_log2 != 0) fail |= json_object_set_new(cb, "area_log2_p1", json_real(a->min_area_log2));
            if (a->max_qc_mean > 0) fail |= json_object_set_new(cb, "qc_mean", json_real(a->max_qc_mean));
            if (a->max_qc_p99 > 0) fail |= json_object_set_new(cb, "qc_p99", json_real(a->max_qc_p99));
            fail |= json_object_set_new(j, "chart_bounds", cb);
        }
    }
    if (a->charts == CM_CHARTS_SINGLE) fail |= json_object_set_new(j, "charts", json_string("single"));
    int poly = o->boundary == CM_BOUNDARY_POLYGON, rect = o->boundary == CM_BOUNDARY_RECTANGLE;
    int curv = o->boundary == CM_BOUNDARY_CURVATURE;
    json_t *list = NULL;
    if (poly || (rect && o->corner_count) || curv) {
        list = json_array();
        for (size_t i = 0; list && i < o->corner_count; i++)
            if (json_array_append_new(list, ref_json(&o->corners[i].vertex, curv ? "value" : "turning",
                                                     o->corners[i].value)))
                fail = 1;
        if (!curv) fail |= json_object_set_new(j, "corners", list);
    }
    /* "gltf" as the atlas members: group and texcoord only when asked */
    if (s->has_primitive || s->gltf_group || s->texcoord) {
        json_t *g = json_object();
        if (!g) fail = 1;
        else {
            if (s->gltf_group) fail |= json_object_set_new(g, "group", json_string(GROUP_NAMES[s->gltf_group]));
            if (s->has_primitive) {
                fail |= json_object_set_new(g, "mesh", json_integer(s->mesh_index));
                fail |= json_object_set_new(g, "primitive", json_integer(s->primitive_index));
            }
            if (s->texcoord) fail |= json_object_set_new(g, "texcoord", json_integer(s->texcoord));
            fail |= json_object_set_new(j, "gltf", g);
        }
    }
    if (curv) fail |= json_object_set_new(j, "kappa", list);
    /* keep_folded, crowding and solver only when they differ from the
     * defaults: a spec written before they existed keeps its canonical text,
     * so job records and Idempotency-Key hashes made then still match. */
    if (o->keep_folded) fail |= json_object_set_new(j, "keep_folded", json_true());
    if (o->crowding == CM_CROWDING_REFUSE) fail |= json_object_set_new(j, "crowding", json_string("refuse"));
    fail |= json_object_set_new(j, "normalize", json_boolean(o->normalize));
    if (s->output[0]) fail |= json_object_set_new(j, "output", json_string(s->output));
    if (o->unweighted_angles || o->angle_margin > 0 || o->theta_margin > 0) {
        json_t *sv = json_object();
        if (!sv) fail = 1;
        else {
            if (o->angle_margin > 0) fail |= json_object_set_new(sv, "angle_margin", json_real(o->angle_margin));
            if (o->theta_margin > 0) fail |= json_object_set_new(sv, "theta_margin", json_real(o->theta_margin));
            if (o->unweighted_angles) fail |= json_object_set_new(sv, "unweighted", json_true());
            fail |= json_object_set_new(j, "solver", sv);
        }
    }
    fail |= json_object_set_new(j, "triangulation",
        json_string(TRIANGULATION_NAMES[o->triangulation == CM_TRIANGULATION_INPUT]));
    fail |= json_object_set_new(j, "interior", json_string(INTERIOR_NAMES[o->interior == CM_INTERIOR_CIRCLE ? 2
                                                                      : o->interior == CM_INTERIOR_HARMONIC ? 1 : 0]));
    if (s->weld >= 0) fail |= json_object_set_new(j, "weld", json_boolean(s->weld));
    if (fail) { json_decref(j); return NULL; }
    return j;
}

char *cm_spec_canonical_text(const cm_spec *s)
{
    json_t *j = cm_spec_to_json(s);
    if (!j) return NULL;
    char *t = json_dumps(j, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
    json_decref(j);
    return t;
}

/* ---- JSON Schema ----------------------------------------------------------- */

/* {"vertex"} or {"point"}: oneOf with required makes "both" and "neither"
 * invalid, like the parser. */
static json_t *ref_schema(const char *description, const char *vkey, json_t *vschema, int value_required)
{
    json_t *props = json_pack("{s:{s:s,s:i,s:I,s:s},s:{s:s,s:{s:s},s:i,s:i,s:s}}",
        "vertex", "type", "integer", "minimum", 0, "maximum", (json_int_t)SPEC_MAX_INDEX,
        "description", "0-based vertex index (for glTF: element of the primitive's POSITION accessor)",
        "point", "type", "array", "items", "type", "number", "minItems", 3, "maxItems", 3,
        "description", "a 3D point [x, y, z]: the nearest (boundary) vertex is used");
    if (vkey) json_object_set_new(props, vkey, vschema);
    json_t *o = json_pack("{s:s,s:s,s:b,s:o,s:[{s:[s]},{s:[s]}]}",
        "type", "object", "description", description, "additionalProperties", 0,
        "properties", props, "oneOf", "required", "vertex", "required", "point");
    if (o && vkey && value_required) json_object_set_new(o, "required", json_pack("[s]", vkey));
    return o;
}

/* "if boundary is K then ...". A missing boundary is natural, so natural's
 * condition does not require the member. */
static json_t *when(const char *kind, json_t *then)
{
    json_t *cond = json_pack("{s:{s:{s:s}}}", "properties", "boundary", "const", kind);
    if (cond && strcmp(kind, "natural") != 0) json_object_set_new(cond, "required", json_pack("[s]", "boundary"));
    return json_pack("{s:o,s:o}", "if", cond, "then", then);
}

json_t *cm_spec_schema(void)
{
    json_t *turning = json_pack("{s:s,s:f,s:f,s:s}", "type", "number",
        "exclusiveMinimum", -180.0, "exclusiveMaximum", 180.0,
        "description", "turning angle in degrees: 90 for a convex right-angled corner, -90 for a reflex "
                       "one (required for polygon; for rectangle it may be given and must be 90)");
    json_t *kvalue = json_pack("{s:s,s:f,s:f,s:s}", "type", "number",
        "exclusiveMinimum", -M_PI, "exclusiveMaximum", M_PI,
        "description", "geodesic curvature kappa in radians (the turning angle)");
    json_t *corner = ref_schema("a boundary corner", "turning", turning, 0);
    json_t *kappa = ref_schema("a boundary vertex with its curvature", "value", kvalue, 1);
    json_t *center = ref_schema("the vertex mapped to the centre of the disk", NULL, NULL, 0);
    json_t *solver = json_pack(
        "{s:s,s:b,s:s,s:{s:{s:s,s:b,s:s},s:{s:s,s:i,s:f,s:s},s:{s:s,s:i,s:f,s:s}}}",
        "type", "object", "additionalProperties", 0,
        "description", "the angle solver's choices, as the CLI's --unweighted, --angle-margin and "
                       "--theta-margin; each member omitted means the default",
        "properties",
        "unweighted", "type", "boolean", "default", 0,
            "description", "angle QP with the paper's plain sum of squares (default: weights "
                           "1/alpha^2, which protect small angles)",
        "angle_margin", "type", "number", "exclusiveMinimum", 0, "exclusiveMaximum", SPEC_ANGLE_MARGIN_MAX,
            "description", "positivity margin of the angle QP: every corner angle >= it, radians "
                           "(default 1e-3)",
        "theta_margin", "type", "number", "exclusiveMinimum", 0, "exclusiveMaximum", SPEC_THETA_MARGIN_MAX,
            "description", "Delaunay margin: every intersection angle theta >= it, radians (default 1e-4)");
    json_t *props = json_pack(
        "{s:{s:s,s:[s,s,s,s,s],s:s,s:s},"
        " s:{s:s,s:o,s:s},"
        " s:{s:s,s:o,s:s},"
        " s:o,"
        " s:{s:s,s:[s,s],s:s,s:s},"
        " s:{s:s,s:[s,s,s],s:s,s:s},"
        " s:{s:s,s:b,s:s},"
        " s:{s:s,s:s},"
        " s:{s:s,s:b,s:[s],s:{s:{s:s,s:i,s:I},s:{s:s,s:i,s:I,s:i}},s:s},"
        " s:{s:s,s:[s,s,s],s:s},"
        " s:{s:s,s:b,s:s},"
        " s:o}",
        "boundary", "type", "string", "enum", "natural", "curvature", "polygon", "rectangle", "disk",
            "default", "natural",
            "description", "natural: free boundary; curvature: kappa per boundary vertex (others 0, "
                           "sum 2 pi); polygon: corners with turning angles (sum 360 degrees); "
                           "rectangle: four corners, given or chosen automatically; disk: the unit disk",
        "corners", "type", "array", "items", corner,
            "description", "polygon (required) and rectangle (4 corners, or none for automatic) only. "
                           "The turning angles of a polygon must sum to 360 degrees; a vertex index "
                           "may appear once",
        "kappa", "type", "array", "items", kappa,
            "description", "curvature only (required): the curvatures must sum to 2 pi; other "
                           "boundary vertices get 0",
        "center", center,
        "triangulation", "type", "string", "enum", "intrinsic", "input", "default", "intrinsic",
            "description", "intrinsic: run on the intrinsic Delaunay triangulation; input: on the "
                           "mesh's own triangles (with interior circle, the paper's plain method)",
        "interior", "type", "string", "enum", "auto", "harmonic", "circle", "default", "auto",
            "description", "auto: harmonic for the natural boundary; for the others harmonic where its "
                           "QC mean, p99 and max are all no worse than circle's, else circle; harmonic: "
                           "the interior vertices cotan-harmonic on the mesh's own faces between the "
                           "circle pattern's boundary (least conformal distortion there; the circle "
                           "pattern's vertices when that would fold); circle: the circle pattern's own "
                           "vertices",
        "normalize", "type", "boolean", "default", 0,
            "description", "scale and translate the UVs into the unit square keeping the aspect ratio",
        "weld", "type", "boolean",
            "description", "merge vertices with equal positions (default: false for OBJ, true for glTF)",
        "gltf", "type", "object", "additionalProperties", 0, "required", "mesh", "properties",
            "mesh", "type", "integer", "minimum", 0, "maximum", (json_int_t)SPEC_MAX_INDEX,
            "primitive", "type", "integer", "minimum", 0, "maximum", (json_int_t)SPEC_MAX_INDEX,
                "default", 0,
            "description", "which glTF primitive to map (default: the only triangle primitive)",
        "output", "type", "string", "enum", "glb", "gltf", "obj",
            "description", "format of the result (default: the input's format)",
        "keep_folded", "type", "boolean", "default", 0,
            "description", "return the map even if flipped or collapsed faces remain after repair "
                           "(the statistics count them); false: such a job fails with code \"folded\"",
        "solver", solver);
    if (props)
        json_object_set_new(props, "crowding", json_pack("{s:s,s:[s,s],s:s,s:s}",
            "type", "string", "enum", "spread", "refuse", "default", "spread",
            "description", "disk, rectangle and polygon only: when the conformal map is crowded below "
                           "double precision (long protrusions, ragged cuts), spread: the boundary is "
                           "moved along its sides towards arc-length spacing and the interior placed "
                           "harmonically, the try with the least QC mean that leaves no face bad "
                           "(statistics repair.spread says which); refuse: the job fails with code "
                           "\"folded\" (unless keep_folded)"));
    if (props) {
        json_object_set_new(props, "charts", json_pack("{s:s,s:[s,s],s:s,s:s}",
            "type", "string", "enum", "auto", "single", "default", "auto",
            "description", "auto: a mesh that is one disk whose natural map meets chart_bounds is one chart "
                           "(the one-chart map, as with single); any other mesh (closed, with holes or "
                           "handles, several parts, non-manifold) is cut into disk charts that each meet "
                           "them, packed into [0,1]^2 at one texel density (the statistics document is then "
                           "the atlas's); a boundary other than natural needs a mesh that is one disk "
                           "(bad_option otherwise). single: the one-chart pipeline and its refusals "
                           "(closed_surface, not_a_disk, several_boundary_loops, ...)"));
        json_object_set_new(props, "chart_bounds", json_pack(
            "{s:s,s:b,s:s,s:{s:{s:s,s:f,s:f,s:s},s:{s:s,s:f,s:f,s:s},s:{s:s,s:f,s:f,s:s}}}",
            "type", "object", "additionalProperties", 0,
            "description", "charts auto with the natural boundary only: what every chart's map must meet, "
                           "else it is cut further (the CLI's --max-qc-mean, --max-qc, --min-area); each "
                           "member omitted means the default",
            "properties",
            "qc_mean", "type", "number", "minimum", 1.0, "default", 1.05,
                "description", "area-weighted mean quasi-conformal distortion of a chart at most this",
            "qc_p99", "type", "number", "minimum", 1.0, "default", 1.3,
                "description", "99th percentile (area-weighted) of a chart's quasi-conformal distortion "
                               "at most this",
            "area_log2_p1", "type", "number", "exclusiveMaximum", 0.0, "default", -2.0,
                "description", "1st percentile of log2(UV area share / 3D area share) of a chart's faces "
                               "at least this (-1e9: no bound)"));
        json_object_set_new(props, "atlas", json_pack(
            "{s:s,s:b,s:s,s:{s:{s:s,s:i,s:i,s:i,s:s},s:{s:s,s:f,s:f,s:f,s:s},"
            "s:{s:s,s:[s,s,s],s:s,s:s},s:{s:s,s:f,s:s},s:{s:s,s:i,s:i,s:i,s:s}}}",
            "type", "object", "additionalProperties", 0,
            "description", "charts auto with the natural boundary only: how the charts are packed into "
                           "[0,1]^2 (the CLI's --resolution, --padding, --rotation, --texel-density, "
                           "--max-pages); each member omitted means the default",
            "properties",
            "resolution", "type", "integer", "minimum", SPEC_RESOLUTION_MIN, "maximum", SPEC_RESOLUTION_MAX,
                "default", 1024, "description", "texels per side of the square the padding is counted in",
            "padding", "type", "number", "exclusiveMinimum", 0.0, "maximum", SPEC_PADDING_MAX, "default", 2.0,
                "description", "texels between charts and from the square's border",
            "rotation", "type", "string", "enum", "free", "quarter", "none", "default", "free",
                "description", "turns a chart may take when packed: 45-degree steps, 90-degree steps or "
                               "none (never a mirror)",
            "texel_density", "type", "number", "exclusiveMinimum", 0.0,
                "description", "texels per 3D unit instead of the largest density that fits one square; "
                               "refused (422) when the charts do not fit max_pages squares",
            "max_pages", "type", "integer", "minimum", 1, "maximum", SPEC_MAX_PAGES, "default", 1,
                "description", "with texel_density only: squares to fill, side by side in u (page p is "
                               "[p, p+1] x [0, 1], UDIM-style)"));
    }
    if (props) {
        /* members added after the tables above, each beside its own */
        json_t *atlas_props = json_object_get(json_object_get(props, "atlas"), "properties");
        if (atlas_props)
            json_object_set_new(atlas_props, "orient", json_pack("{s:s,s:[s,s],s:s,s:s}",
                "type", "string", "enum", "free", "up", "default", "free",
                "description", "up: a chart is turned so that the 3D +y axis runs up (+v) in it where that "
                               "costs little packing (the statistics count the charts kept upright); "
                               "free: the turn that packs best"));
        json_object_set_new(props, "gltf", json_pack(
            "{s:s,s:b,s:s,s:{s:{s:s,s:i,s:I,s:s},s:{s:s,s:i,s:I,s:i,s:s},"
            "s:{s:s,s:[s,s,s],s:s,s:s},s:{s:s,s:i,s:i,s:i,s:s}},s:{s:[s]},s:{s:[s]},s:{s:{s:[s]}}}",
            "type", "object", "additionalProperties", 0,
            "description", "glTF input only. Without mesh, every triangle primitive of the scene is "
                           "mapped into one atlas (charts auto, natural boundary); with mesh (and "
                           "primitive) that one primitive",
            "properties",
            "mesh", "type", "integer", "minimum", 0, "maximum", (json_int_t)SPEC_MAX_INDEX,
                "description", "the glTF mesh whose primitive is mapped alone",
            "primitive", "type", "integer", "minimum", 0, "maximum", (json_int_t)SPEC_MAX_INDEX, "default", 0,
                "description", "which primitive of that mesh (default: its only triangle primitive)",
            "group", "type", "string", "enum", "scene", "mesh", "material", "default", "scene",
                "description", "a whole scene: one atlas square for all primitives, one per glTF mesh, "
                               "or one per material (primitives without one share a square)",
            "texcoord", "type", "integer", "minimum", 0, "maximum", SPEC_MAX_TEXCOORD, "default", 0,
                "description", "the set the UVs are written to: 0 puts them in TEXCOORD_0 and moves the "
                               "existing sets up (materials remapped); N > 0 replaces TEXCOORD_N and "
                               "leaves the other sets alone (422 when a primitive has fewer than N sets)",
            "dependentRequired", "primitive", "mesh",
            "if", "required", "mesh", "then", "not", "required", "group"));
    }
    /* chart_bounds and atlas shape charts, which only auto with the
     * natural boundary makes: refused otherwise, as the parser does */
    json_t *one_chart = json_pack("{s:{s:[{s:{s:{s:s}},s:[s]},{s:{s:{s:{s:s}}},s:[s]}]},s:{s:{s:b,s:b}}}",
        "if", "anyOf",
            "properties", "charts", "const", "single", "required", "charts",
            "properties", "boundary", "not", "const", "natural", "required", "boundary",
        "then", "properties", "chart_bounds", 0, "atlas", 0);
    json_t *rules = json_pack("[o,o,o,o,o,o]",
        when("natural", json_pack("{s:{s:b,s:b,s:b}}", "properties", "corners", 0, "kappa", 0, "center", 0)),
        when("curvature", json_pack("{s:[s],s:{s:b,s:b,s:{s:i}}}", "required", "kappa",
             "properties", "corners", 0, "center", 0, "kappa", "minItems", 1)),
        when("polygon", json_pack("{s:[s],s:{s:b,s:b,s:{s:i,s:{s:[s],s:{s:{s:s}}}}}}", "required", "corners",
             "properties", "kappa", 0, "center", 0, "corners", "minItems", 3,
             "items", "required", "turning", "properties", "turning", "type", "number")),
        when("rectangle", json_pack("{s:{s:b,s:b,s:{s:[{s:i},{s:i,s:i}],s:{s:{s:{s:f}}}}}}",
             "properties", "kappa", 0, "center", 0, "corners",
             "anyOf", "maxItems", 0, "minItems", 4, "maxItems", 4,
             "items", "properties", "turning", "const", 90.0)),
        when("disk", json_pack("{s:{s:b,s:b}}", "properties", "corners", 0, "kappa", 0)), one_chart);
    return json_pack("{s:s,s:s,s:s,s:b,s:o,s:o}",
        "title", "BoundarySpec", "description",
        "The boundary specification of a job. An empty body or {} means a natural boundary with "
        "the defaults (a mesh that is not one disk becomes an atlas of charts: see charts). Unknown "
        "members are refused. Sums (polygon 360 degrees, curvature 2 pi, "
        "within 1e-9 rad) and repeated vertex indices are checked by the server too; whether a "
        "vertex exists and lies on the boundary is checked when the job runs.",
        "type", "object", "additionalProperties", 0, "properties", props, "allOf", rules);
}
