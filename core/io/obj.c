/* obj.c - Wavefront OBJ reader: text in memory (buf, len) to a cm_mesh.
 *
 * This is the input side of the pipeline (the paper's section 2 starts from
 * "a triangle mesh"); nothing here is about circle patterns. The reader
 * keeps what the map needs (positions, triangles) and what the writer must
 * pass through (normals, and per corner which normal it used), and checks
 * everything it keeps: indices in range, coordinates finite, numbers
 * well-formed. Errors carry the 1-based line and quote the offending text.
 *
 * Design, for speed on 100 MB files:
 *  - two passes over the buffer. The first only counts v/vt/vn statements so
 *    the vertex and normal arrays are allocated once, and so that positive
 *    indices can be range-checked at once (a face may name a vertex defined
 *    further down; relative indices count only what came before).
 *  - no per-line allocation: triangles are emitted while a face is read
 *    (fan v0, v[i], v[i+1]) into arrays that grow geometrically.
 *  - numbers are parsed by a bounded parser that never reads past len
 *    (buf need not be NUL-terminated). Decimal numbers with at most 19
 *    significant digits and a power of ten |e| <= 22 are converted exactly
 *    (Clinger's fast path: one correctly rounded multiply or divide of two
 *    exact doubles); up to 19 digits with |e| <= 27 go through one
 *    x87 long-double operation with a check for the double-rounding case
 *    (this covers %.17g output); anything else is copied into a small local
 *    buffer and handed to strtod. Every number is correctly rounded, so a
 *    file written with %.17g reads back bit-exactly.
 *  - welding merges equal positions with a hash table (expected O(n)),
 *    keeping the lowest index of each group as its representative.
 */
#include "mesh.h"
#include "circlemap_error.h"
#include <errno.h>
#include <float.h>
#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- small lexical helpers --------------------------------------------- */

static int is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/* Next token in [*s, e): characters up to whitespace or '#'. A '#' at the
 * start of a token begins a comment that runs to the end of the line.
 * Returns 0 at the end of the line. */
static int next_token(const char **s, const char *e, const char **tok, size_t *n)
{
    const char *p = *s;
    while (p < e && is_space(*p)) p++;
    if (p == e || *p == '#') { *s = e; return 0; }
    const char *t = p;
    while (p < e && !is_space(*p) && *p != '#') p++;
    *tok = t;
    *n = (size_t)(p - t);
    *s = p;
    return 1;
}

/* Copy a token into out (NUL-terminated, at most 40 characters shown) for an
 * error message; non-printable bytes become '?'. */
static const char *quote(char out[48], const char *t, size_t n)
{
    size_t k = n < 40 ? n : 40, j = 0;
    for (size_t i = 0; i < k; i++) {
        unsigned char c = (unsigned char)t[i];
        out[j++] = (c >= 32 && c < 127 && c != '\'') ? (char)c : '?';
    }
    if (n > k) { out[j++] = '.'; out[j++] = '.'; out[j++] = '.'; }
    out[j] = 0;
    return out;
}

static int eq_nocase(const char *s, size_t n, const char *word)
{
    size_t w = strlen(word);
    if (n != w) return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (c >= 'A' && c <= 'Z') c = (char)(c - 'A' + 'a');
        if (c != word[i]) return 0;
    }
    return 1;
}

/* ---- numbers ------------------------------------------------------------ */

static const double k_pow10[23] = {
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11,
    1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* Parse the whole token s[0..n) as a decimal floating-point number:
 * [+-] (digits [. digits] | . digits) [(e|E) [+-] digits], or [+-] nan,
 * inf, infinity (any case; reported as non-finite by the caller).
 * Hexadecimal floats are not OBJ and are refused. Returns 0 on success,
 * -1 when malformed, -2 when longer than the slow path's buffer. */
static int parse_double(const char *s, size_t n, double *out)
{
    size_t i = 0;
    int neg = 0;
    if (i < n && (s[i] == '+' || s[i] == '-')) { neg = s[i] == '-'; i++; }
    if (i < n && (s[i] == 'n' || s[i] == 'N' || s[i] == 'i' || s[i] == 'I')) {
        if (eq_nocase(s + i, n - i, "nan")) { *out = neg ? -NAN : NAN; return 0; }
        if (eq_nocase(s + i, n - i, "inf") || eq_nocase(s + i, n - i, "infinity")) {
            *out = neg ? -INFINITY : INFINITY;
            return 0;
        }
        return -1;
    }
    uint64_t mant = 0;
    int ndig = 0, any = 0, dropped = 0;
    int64_t dexp = 0;
    while (i < n && s[i] >= '0' && s[i] <= '9') {
        int d = s[i++] - '0';
        any = 1;
        if (mant == 0 && d == 0) continue;           /* leading zero */
        if (ndig < 19) { mant = mant * 10 + (uint64_t)d; ndig++; }
        else { dexp++; if (d) dropped = 1; }
    }
    if (i < n && s[i] == '.') {
        i++;
        while (i < n && s[i] >= '0' && s[i] <= '9') {
            int d = s[i++] - '0';
            any = 1;
            if (mant == 0 && d == 0) { dexp--; continue; }
            if (ndig < 19) { mant = mant * 10 + (uint64_t)d; ndig++; dexp--; }
            else if (d) dropped = 1;
        }
    }
    if (!any) return -1;
    if (i < n && (s[i] == 'e' || s[i] == 'E')) {
        i++;
        int eneg = 0, edig = 0;
        int64_t ex = 0;
        if (i < n && (s[i] == '+' || s[i] == '-')) { eneg = s[i] == '-'; i++; }
        while (i < n && s[i] >= '0' && s[i] <= '9') {
            if (ex < 1000000) ex = ex * 10 + (s[i] - '0');
            i++;
            edig++;
        }
        if (!edig) return -1;
        dexp += eneg ? -ex : ex;
    }
    if (i != n) return -1;
    if (mant == 0) { *out = neg ? -0.0 : 0.0; return 0; }
    if (!dropped && mant <= (UINT64_C(1) << 53) && dexp >= -22 && dexp <= 22) {
        /* Both operands are exact doubles, so the one IEEE operation rounds
         * the exact decimal value correctly. */
        double d = (double)mant;
        d = dexp < 0 ? d / k_pow10[-dexp] : d * k_pow10[dexp];
        *out = neg ? -d : d;
        return 0;
    }
#if LDBL_MANT_DIG == 64
    /* Middle path (x87 80-bit long double, 64-bit significand): up to 19
     * digits are exact in it, and so is 10^k for k <= 27 (5^27 < 2^64),
     * so r = mant * 10^dexp carries a single rounding of at most half a
     * long-double ulp. Rounding r to double then gives the correctly
     * rounded result unless r lies within one long-double ulp of a point
     * halfway between two doubles (its 11 bits below double precision
     * near 0x400): only then is strtod asked. Results lie in [1e-27, 1e46],
     * far from subnormals, so double precision is the full 53 bits. */
    if (!dropped && dexp >= -27 && dexp <= 27) {
        static const long double p10l[28] = {
            1e0L, 1e1L, 1e2L, 1e3L, 1e4L, 1e5L, 1e6L, 1e7L, 1e8L, 1e9L, 1e10L, 1e11L, 1e12L, 1e13L,
            1e14L, 1e15L, 1e16L, 1e17L, 1e18L, 1e19L, 1e20L, 1e21L, 1e22L, 1e23L, 1e24L, 1e25L,
            1e26L, 1e27L};
        long double r = (long double)mant;
        r = dexp < 0 ? r / p10l[-dexp] : r * p10l[dexp];
        int ex;
        uint64_t bits = (uint64_t)ldexpl(frexpl(r, &ex), 64);
        unsigned low = (unsigned)(bits & 0x7FF);
        if (low < 0x3FF || low > 0x401) {
            double d = (double)r;
            *out = neg ? -d : d;
            return 0;
        }
    }
#endif
    /* Slow path: strtod on a NUL-terminated copy. strtod follows the
     * current locale's decimal point, so '.' is translated to it. */
    char tmp[320];
    const char *dp = localeconv()->decimal_point;
    size_t dpl = (dp && *dp) ? strlen(dp) : 1;
    if (!dp || !*dp) dp = ".";
    if (n + dpl >= sizeof tmp) return -2;
    size_t j = 0;
    for (size_t k = 0; k < n; k++) {
        if (s[k] == '.') { memcpy(tmp + j, dp, dpl); j += dpl; }
        else tmp[j++] = s[k];
    }
    tmp[j] = 0;
    char *endp = NULL;
    double d = strtod(tmp, &endp);
    if (endp != tmp + j) return -1;
    *out = d;
    return 0;
}

/* Parse a whole token as a decimal integer with optional sign. Magnitudes
 * above 1e15 are clamped (they are out of range anyway). */
static int parse_index(const char *s, size_t n, int64_t *out)
{
    size_t i = 0;
    int neg = 0;
    if (i < n && (s[i] == '+' || s[i] == '-')) { neg = s[i] == '-'; i++; }
    if (i == n) return -1;
    int64_t v = 0;
    for (; i < n; i++) {
        if (s[i] < '0' || s[i] > '9') return -1;
        if (v < INT64_C(1000000000000000)) v = v * 10 + (s[i] - '0');
    }
    *out = neg ? -v : v;
    return 0;
}

/* ---- the parser ---------------------------------------------------------- */

typedef struct obj_parser {
    cm_mesh *m;
    cm_error *err;
    int64_t line;             /* current 1-based line */
    int64_t total_v, total_vt, total_vn; /* from the counting pass */
    int64_t seen_v, seen_vt, seen_vn;    /* defined so far (for relative indices) */
    size_t cap_f;             /* triangle capacity of tri, tri_line, tri_vn */
} obj_parser;

typedef enum { KW_OTHER, KW_V, KW_VT, KW_VN, KW_F } keyword;

/* The statement keyword of a line [s, e), and the rest after it. Both passes
 * use this so they agree on which lines are vertices. */
static keyword line_keyword(const char *s, const char *e, const char **rest)
{
    const char *t;
    size_t n;
    if (!next_token(&s, e, &t, &n)) { *rest = e; return KW_OTHER; }
    *rest = s;
    if (n == 1 && t[0] == 'v') return KW_V;
    if (n == 1 && t[0] == 'f') return KW_F;
    if (n == 2 && t[0] == 'v' && t[1] == 't') return KW_VT;
    if (n == 2 && t[0] == 'v' && t[1] == 'n') return KW_VN;
    return KW_OTHER;
}

/* Parse up to max numbers from the rest of a line into vals; *count gets
 * how many there were (reading stops at max+1 so the caller can refuse
 * extra values). */
static cm_status read_numbers(obj_parser *P, const char *s, const char *e, const char *what,
                              double *vals, int max, int *count)
{
    const char *t;
    size_t n;
    int k = 0;
    while (k <= max && next_token(&s, e, &t, &n)) {
        double d = 0;
        int r = parse_double(t, n, &d);
        if (r != 0) {
            char q[48];
            return cm_fail(P->err, CM_ERR_PARSE, P->line, -1,
                           r == -2 ? "line %lld: number '%s' in a %s statement is too long"
                                   : "line %lld: malformed number '%s' in a %s statement",
                           (long long)P->line, quote(q, t, n), what);
        }
        if (k < max) vals[k] = d;
        k++;
    }
    *count = k;
    return CM_OK;
}

static cm_status parse_vertex(obj_parser *P, const char *s, const char *e)
{
    /* v x y z [w], also the common x y z r g b [a] with vertex colours;
     * only x y z are kept, every value must be a number. */
    double vals[7];
    int k;
    cm_status st = read_numbers(P, s, e, "v", vals, 7, &k);
    if (st) return st;
    if (k < 3)
        return cm_fail(P->err, CM_ERR_PARSE, P->line, -1,
                       "line %lld: vertex needs 3 coordinates, found %d", (long long)P->line, k);
    if (k > 7)
        return cm_fail(P->err, CM_ERR_PARSE, P->line, -1,
                       "line %lld: vertex has more than 7 values", (long long)P->line);
    int64_t v = P->seen_v++;
    if (!isfinite(vals[0]) || !isfinite(vals[1]) || !isfinite(vals[2]))
        return cm_fail(P->err, CM_ERR_NONFINITE, P->line, v,
                       "line %lld: vertex %lld has a non-finite coordinate (%g, %g, %g)",
                       (long long)P->line, (long long)v, vals[0], vals[1], vals[2]);
    double *p = P->m->pos + 3 * v;
    p[0] = vals[0];
    p[1] = vals[1];
    p[2] = vals[2];
    return CM_OK;
}

static cm_status parse_normal(obj_parser *P, const char *s, const char *e)
{
    double vals[3];
    int k;
    cm_status st = read_numbers(P, s, e, "vn", vals, 3, &k);
    if (st) return st;
    if (k != 3)
        return cm_fail(P->err, CM_ERR_PARSE, P->line, -1,
                       "line %lld: normal needs 3 values, found %d%s", (long long)P->line,
                       k > 3 ? 4 : k, k > 3 ? " or more" : "");
    int64_t i = P->seen_vn++;
    /* Normals are only passed through to the output, but a NaN there would
     * be written back out; refuse it like a coordinate. */
    if (!isfinite(vals[0]) || !isfinite(vals[1]) || !isfinite(vals[2]))
        return cm_fail(P->err, CM_ERR_NONFINITE, P->line, i,
                       "line %lld: normal %lld is not finite (%g, %g, %g)",
                       (long long)P->line, (long long)i, vals[0], vals[1], vals[2]);
    memcpy(P->m->normals + 3 * i, vals, sizeof vals);
    return CM_OK;
}

static cm_status parse_texcoord(obj_parser *P, const char *s, const char *e)
{
    /* vt u [v [w]]: validated and counted, values not kept. */
    double vals[3];
    int k;
    cm_status st = read_numbers(P, s, e, "vt", vals, 3, &k);
    if (st) return st;
    if (k < 1 || k > 3)
        return cm_fail(P->err, CM_ERR_PARSE, P->line, -1,
                       "line %lld: texture coordinate needs 1 to 3 values, found %s",
                       (long long)P->line, k ? "more than 3" : "none");
    P->seen_vt++;
    return CM_OK;
}

/* Turn an index as written (1-based, or negative = relative to what was
 * defined so far) into a 0-based one. err->index is the index as written. */
static cm_status resolve(obj_parser *P, int64_t raw, int64_t seen, int64_t total,
                         const char *what, int64_t *out)
{
    if (raw == 0)
        return cm_fail(P->err, CM_ERR_PARSE, P->line, 0,
                       "line %lld: %s index 0 in a face (OBJ indices start at 1)",
                       (long long)P->line, what);
    int64_t i = raw < 0 ? seen + raw : raw - 1;
    if (raw < 0 && i < 0)
        return cm_fail(P->err, CM_ERR_INDEX_RANGE, P->line, raw,
                       "line %lld: relative %s index %lld out of range (only %lld defined before this line)",
                       (long long)P->line, what, (long long)raw, (long long)seen);
    if (i >= total)
        return cm_fail(P->err, CM_ERR_INDEX_RANGE, P->line, raw,
                       "line %lld: %s index %lld out of range (the file has %lld)",
                       (long long)P->line, what, (long long)raw, (long long)total);
    *out = i;
    return CM_OK;
}

/* Parse a face corner v, v/vt, v//vn or v/vt/vn. *vn is -1 when absent. */
static cm_status parse_corner(obj_parser *P, const char *t, size_t n, int32_t *v, int32_t *vn)
{
    /* Split at the slashes: at most two are allowed. */
    const char *part[3] = {t, NULL, NULL};
    size_t len[3] = {n, 0, 0};
    int parts = 1;
    const char *e = t + n, *sl = memchr(t, '/', n);
    while (sl && parts <= 3) {
        len[parts - 1] = (size_t)(sl - part[parts - 1]);
        if (parts == 3) { parts = 4; break; }
        part[parts] = sl + 1;
        len[parts] = (size_t)(e - part[parts]);
        parts++;
        sl = memchr(sl + 1, '/', (size_t)(e - (sl + 1)));
    }
    char q[48];
    /* Allowed: "v", "v/vt", "v/vt/vn", "v//vn". */
    if (parts > 3 || len[0] == 0 || (parts == 2 && len[1] == 0) || (parts == 3 && len[2] == 0))
        return cm_fail(P->err, CM_ERR_PARSE, P->line, -1,
                       "line %lld: malformed face corner '%s' (expected v, v/vt, v//vn or v/vt/vn)",
                       (long long)P->line, quote(q, t, n));
    int64_t raw[3] = {0, 0, 0}, idx;
    for (int k = 0; k < parts; k++) {
        if (k == 1 && len[1] == 0) continue; /* v//vn */
        if (parse_index(part[k], len[k], &raw[k]) != 0)
            return cm_fail(P->err, CM_ERR_PARSE, P->line, -1,
                           "line %lld: malformed index in face corner '%s'", (long long)P->line,
                           quote(q, t, n));
    }
    cm_status st = resolve(P, raw[0], P->seen_v, P->total_v, "vertex", &idx);
    if (st) return st;
    *v = (int32_t)idx;
    if (parts >= 2 && len[1] > 0) {
        st = resolve(P, raw[1], P->seen_vt, P->total_vt, "texture coordinate", &idx);
        if (st) return st;
    }
    *vn = -1;
    if (parts == 3) {
        st = resolve(P, raw[2], P->seen_vn, P->total_vn, "normal", &idx);
        if (st) return st;
        *vn = (int32_t)idx;
    }
    return CM_OK;
}

static cm_status grow_faces(obj_parser *P)
{
    cm_mesh *m = P->m;
    size_t cap = P->cap_f ? 2 * P->cap_f : 1024;
    if (cap > (size_t)(INT32_MAX / 3)) cap = (size_t)(INT32_MAX / 3);
    int32_t *tri = realloc(m->tri, 3 * cap * sizeof *tri);
    if (!tri) goto nomem;
    m->tri = tri;
    int32_t *tl = realloc(m->tri_line, cap * sizeof *tl);
    if (!tl) goto nomem;
    m->tri_line = tl;
    if (m->tri_vn) {
        int32_t *tv = realloc(m->tri_vn, 3 * cap * sizeof *tv);
        if (!tv) goto nomem;
        m->tri_vn = tv;
    }
    P->cap_f = cap;
    return CM_OK;
nomem:
    return cm_fail(P->err, CM_ERR_NOMEM, P->line, -1, "out of memory at line %lld (%lld triangles)",
                   (long long)P->line, (long long)m->nf);
}

static cm_status emit_triangle(obj_parser *P, const int32_t v[3], const int32_t vn[3])
{
    cm_mesh *m = P->m;
    if ((size_t)m->nf >= P->cap_f) {
        if ((size_t)m->nf >= (size_t)(INT32_MAX / 3))
            return cm_fail(P->err, CM_ERR_UNSUPPORTED, P->line, -1,
                           "line %lld: more than %d triangles", (long long)P->line, INT32_MAX / 3);
        cm_status st = grow_faces(P);
        if (st) return st;
    }
    if (P->line > INT32_MAX)
        return cm_fail(P->err, CM_ERR_UNSUPPORTED, P->line, -1,
                       "line %lld: files of more than %d lines are not supported",
                       (long long)P->line, INT32_MAX);
    if (!m->tri_vn && (vn[0] >= 0 || vn[1] >= 0 || vn[2] >= 0)) {
        /* First corner with a normal: from here on normals are tracked;
         * earlier corners had none. */
        m->tri_vn = malloc(3 * P->cap_f * sizeof *m->tri_vn);
        if (!m->tri_vn)
            return cm_fail(P->err, CM_ERR_NOMEM, P->line, -1, "out of memory at line %lld",
                           (long long)P->line);
        for (size_t c = 0; c < 3 * (size_t)m->nf; c++) m->tri_vn[c] = -1;
    }
    size_t f = (size_t)m->nf++;
    memcpy(m->tri + 3 * f, v, 3 * sizeof *v);
    if (m->tri_vn) memcpy(m->tri_vn + 3 * f, vn, 3 * sizeof *vn);
    m->tri_line[f] = (int32_t)P->line;
    return CM_OK;
}

static cm_status parse_face(obj_parser *P, const char *s, const char *e)
{
    const char *t;
    size_t n;
    int32_t tv[3], tn[3];   /* fan triangle being built: v0, v[i-1], v[i] */
    int64_t corners = 0;
    while (next_token(&s, e, &t, &n)) {
        int32_t v = 0, vn = -1;
        cm_status st = parse_corner(P, t, n, &v, &vn);
        if (st) return st;
        if (corners < 2) {
            tv[corners] = v;
            tn[corners] = vn;
        } else {
            if (corners > 2) { tv[1] = tv[2]; tn[1] = tn[2]; }
            tv[2] = v;
            tn[2] = vn;
            st = emit_triangle(P, tv, tn);
            if (st) return st;
        }
        corners++;
    }
    if (corners < 3)
        return cm_fail(P->err, CM_ERR_PARSE, P->line, -1,
                       "line %lld: face with %lld corner%s (needs at least 3)",
                       (long long)P->line, (long long)corners, corners == 1 ? "" : "s");
    P->m->input_faces++;
    if (corners > 3) P->m->polygons_triangulated++;
    return CM_OK;
}

/* ---- welding -------------------------------------------------------------- */

static uint64_t mix64(uint64_t x)
{
    x ^= x >> 30;
    x *= UINT64_C(0xbf58476d1ce4e5b9);
    x ^= x >> 27;
    x *= UINT64_C(0x94d049bb133111eb);
    x ^= x >> 31;
    return x;
}

static uint64_t coord_bits(double d)
{
    uint64_t u;
    if (d == 0) d = 0.0; /* -0.0 and 0.0 are the same position */
    memcpy(&u, &d, sizeof u);
    return u;
}

/* Merge vertices with equal positions: weld_rep[v] = lowest index with the
 * same position, triangles rewritten to representatives. Open addressing
 * with linear probing in a table at most half full; positions compare with
 * == (finite values only, so -0.0 == 0.0 and nothing is NaN). */
static cm_status weld(cm_mesh *m, cm_error *err)
{
    size_t nv = (size_t)m->nv, size = 16;
    while (size < 2 * nv) size *= 2;
    int32_t *table = malloc(size * sizeof *table);
    m->weld_rep = malloc((nv ? nv : 1) * sizeof *m->weld_rep);
    if (!table || !m->weld_rep) {
        free(table);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory welding %zu vertices", nv);
    }
    for (size_t i = 0; i < size; i++) table[i] = -1;
    size_t mask = size - 1;
    int64_t welded = 0;
    for (size_t v = 0; v < nv; v++) {
        const double *p = m->pos + 3 * v;
        uint64_t h = mix64(coord_bits(p[0]) ^ mix64(coord_bits(p[1]) ^ mix64(coord_bits(p[2]))));
        size_t slot = (size_t)h & mask;
        for (;;) {
            int32_t w = table[slot];
            if (w < 0) { table[slot] = (int32_t)v; m->weld_rep[v] = (int32_t)v; break; }
            const double *q = m->pos + 3 * (size_t)w;
            if (q[0] == p[0] && q[1] == p[1] && q[2] == p[2]) {
                m->weld_rep[v] = w;
                welded++;
                break;
            }
            slot = (slot + 1) & mask;
        }
    }
    free(table);
    for (size_t c = 0; c < 3 * (size_t)m->nf; c++) m->tri[c] = m->weld_rep[m->tri[c]];
    m->welded_vertices = welded;
    return CM_OK;
}

/* ---- entry points ------------------------------------------------------- */

cm_status cm_obj_read(const char *buf, size_t len, const cm_obj_options *opts,
                      cm_mesh **out, cm_error *err)
{
    cm_error_clear(err);
    if (!out) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_obj_read: out is NULL");
    *out = NULL;
    if (!buf && len) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_obj_read: buf is NULL");
    if (!buf) buf = "";
    const char *end = buf + len, *p = buf;
    if (len >= 3 && (unsigned char)buf[0] == 0xEF && (unsigned char)buf[1] == 0xBB &&
        (unsigned char)buf[2] == 0xBF)
        p += 3; /* UTF-8 byte order mark */
    const char *start = p;

    /* Pass 1: count the vertex, texture and normal statements. */
    obj_parser P;
    memset(&P, 0, sizeof P);
    P.err = err;
    while (p < end) {
        const char *eol = memchr(p, '\n', (size_t)(end - p));
        const char *le = eol ? eol : end, *rest;
        switch (line_keyword(p, le, &rest)) {
        case KW_V: P.total_v++; break;
        case KW_VT: P.total_vt++; break;
        case KW_VN: P.total_vn++; break;
        default: break;
        }
        p = eol ? eol + 1 : end;
    }
    if (P.total_v == 0) return cm_fail(err, CM_ERR_EMPTY, 0, -1, "OBJ has no vertices ('v' lines)");
    if (P.total_v > INT32_MAX || P.total_vn > INT32_MAX)
        return cm_fail(err, CM_ERR_UNSUPPORTED, 0, -1, "OBJ has more than %d vertices or normals",
                       INT32_MAX);

    cm_status st = CM_OK;
    cm_mesh *m = P.m = cm_mesh_alloc();
    if (!m) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    m->pos = malloc(3 * (size_t)P.total_v * sizeof *m->pos);
    if (P.total_vn) m->normals = malloc(3 * (size_t)P.total_vn * sizeof *m->normals);
    if (!m->pos || (P.total_vn && !m->normals)) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory for %lld vertices", (long long)P.total_v);
        goto fail;
    }

    /* Pass 2: parse. */
    p = start;
    while (p < end) {
        const char *eol = memchr(p, '\n', (size_t)(end - p));
        const char *le = eol ? eol : end, *rest;
        P.line++;
        switch (line_keyword(p, le, &rest)) {
        case KW_V: st = parse_vertex(&P, rest, le); break;
        case KW_VT: st = parse_texcoord(&P, rest, le); break;
        case KW_VN: st = parse_normal(&P, rest, le); break;
        case KW_F: st = parse_face(&P, rest, le); break;
        default: break; /* comments, o g s usemtl mtllib l p and unknown statements */
        }
        if (st) goto fail;
        p = eol ? eol + 1 : end;
    }
    m->nv = (int32_t)P.seen_v;
    m->nvn = (int32_t)P.seen_vn;
    if (m->nf == 0) {
        st = cm_fail(err, CM_ERR_EMPTY, 0, -1, "OBJ has no faces ('f' lines); %d vertices", m->nv);
        goto fail;
    }
    /* Give back the growth slack. */
    {
        int32_t *t = realloc(m->tri, 3 * (size_t)m->nf * sizeof *t);
        if (t) m->tri = t;
        int32_t *l = realloc(m->tri_line, (size_t)m->nf * sizeof *l);
        if (l) m->tri_line = l;
        if (m->tri_vn) {
            int32_t *n = realloc(m->tri_vn, 3 * (size_t)m->nf * sizeof *n);
            if (n) m->tri_vn = n;
        }
    }
    if (opts && opts->weld) {
        st = weld(m, err);
        if (st) goto fail;
    }
    *out = m;
    return CM_OK;
fail:
    cm_mesh_free(m);
    return st;
}

cm_status cm_obj_read_file(const char *path, const cm_obj_options *opts,
                           cm_mesh **out, cm_error *err)
{
    cm_error_clear(err);
    if (!out) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_obj_read_file: out is NULL");
    *out = NULL;
    if (!path) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "cm_obj_read_file: path is NULL");
    FILE *f = fopen(path, "rb");
    if (!f) return cm_fail(err, CM_ERR_IO, 0, -1, "cannot open '%s': %s", path, strerror(errno));
    /* Size hint from seeking; the read loop below also works when the
     * stream cannot seek (a pipe), growing the buffer as needed. */
    size_t cap = 1 << 16, len = 0;
    if (fseek(f, 0, SEEK_END) == 0) {
        long sz = ftell(f);
        if (sz > 0) cap = (size_t)sz + 1;
        rewind(f);
    }
    char *buf = malloc(cap);
    if (!buf) { fclose(f); return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory reading '%s'", path); }
    for (;;) {
        if (len == cap) {
            char *nb = realloc(buf, 2 * cap);
            if (!nb) {
                free(buf);
                fclose(f);
                return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory reading '%s'", path);
            }
            buf = nb;
            cap *= 2;
        }
        size_t got = fread(buf + len, 1, cap - len, f);
        len += got;
        if (got == 0) break;
    }
    int bad = ferror(f);
    fclose(f);
    if (bad) {
        free(buf);
        return cm_fail(err, CM_ERR_IO, 0, -1, "error reading '%s'", path);
    }
    cm_status st = cm_obj_read(buf, len, opts, out, err);
    free(buf);
    return st;
}
