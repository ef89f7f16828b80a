/* make_sample.c - writes the project's own sample mesh: a curved disk.
 *
 * The quick start and the CLI tests need a disk-topology mesh that exists on
 * every machine without the shared data set, so this standalone program (it
 * does not link the circlemap library, so that a bug there cannot hide in
 * the test input) generates one deterministically:
 *
 *   - a polar grid on the unit disk, squashed into an ellipse (semi-axes 1.2
 *     and 0.9) so that the natural boundary has something to do: a centre
 *     vertex and N rings (default 32), ring i holding 6 i vertices, so the
 *     triangles are close to equilateral near the centre and the rim has
 *     6 N vertices;
 *   - ring radii that are not uniform (spacing grows by a factor of about 1.7
 *     from the centre to the rim) and every other ring turned by half a
 *     sector, so the mesh has no mirror symmetry a solver could lean on;
 *   - lifted onto the curved height field
 *         z = 0.25 (x^2 - y^2) + 0.15 exp(-4 r^2) + 0.2 exp(-8 |p - (0.35,-0.2)|^2)
 *     (a saddle, a central bump and an off-centre bump), so the map is not
 *     trivially the identity.
 *
 * Consecutive rings are stitched by walking both rings by angle and always
 * advancing the one whose next vertex comes first, which gives 6(i-1) + 6i
 * triangles between rings i-1 and i and 6 N^2 triangles in all (6144 for
 * N = 32). Every triangle is counter-clockwise seen from +z (positive
 * orientation), and every rim vertex is in at least two triangles (no ears),
 * because the walk enters and leaves each outer vertex with a triangle.
 *
 * Output: Wavefront OBJ, positions printed with %.17g so the file is exact
 * and reproducible byte for byte on the same libm.
 *
 * Usage: make_sample [OUT.obj] [--rings N]     (OUT "-" is stdout)
 * Exit codes: 0 ok, 1 usage error, 2 cannot write the output.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_RINGS 32
#define MAX_RINGS 1000 /* 6 million triangles: a deliberate upper bound */

/* Radius of ring i of n as a fraction of the rim: r(t) = t (0.7 + 0.3 t)
 * has r(1) = 1 and dr/dt from 0.7 at the centre to 1.3 at the rim. */
static double ring_radius(int i, int n)
{
    double t = (double)i / (double)n;
    return t * (0.7 + 0.3 * t);
}

/* Angular offset of ring i, in units of its own sector: odd rings are
 * turned by half a sector. */
static double ring_offset(int i)
{
    return (i % 2) ? 0.5 : 0.0;
}

static int ring_size(int i)
{
    return i == 0 ? 1 : 6 * i;
}

/* Index of vertex j (0 <= j < ring_size(i)) of ring i; ring 0 is the
 * centre (index 0), ring i starts after 1 + 6 (1 + ... + (i-1)). */
static long ring_start(int i)
{
    return i == 0 ? 0 : 1 + 3L * i * (i - 1);
}

static double height(double x, double y)
{
    double r2 = x * x + y * y;
    double dx = x - 0.35, dy = y + 0.2;
    return 0.25 * (x * x - y * y) + 0.15 * exp(-4.0 * r2) +
           0.2 * exp(-8.0 * (dx * dx + dy * dy));
}

static int write_vertices(FILE *f, int rings)
{
    for (int i = 0; i <= rings; i++) {
        int n = ring_size(i);
        double r = ring_radius(i, rings);
        for (int j = 0; j < n; j++) {
            double a = 2.0 * M_PI * ((double)j + ring_offset(i)) / (double)n;
            double x = 1.2 * r * cos(a), y = 0.9 * r * sin(a);
            if (fprintf(f, "v %.17g %.17g %.17g\n", x, y, height(x, y)) < 0)
                return -1;
        }
    }
    return 0;
}

static int write_face(FILE *f, long a, long b, long c)
{
    return fprintf(f, "f %ld %ld %ld\n", a + 1, b + 1, c + 1) < 0 ? -1 : 0;
}

/* Stitch ring i-1 (inner, m vertices) to ring i (outer, n vertices). The
 * next inner/outer vertex angles are compared in units of a full turn;
 * advancing the outer ring makes (in_p, out_q, out_q+1), advancing the inner
 * one makes (in_p, out_q, in_p+1), both counter-clockwise (see the header).
 * Ties go to the outer ring so that the choice is deterministic. */
static int write_band(FILE *f, int i)
{
    int m = ring_size(i - 1), n = ring_size(i);
    long in0 = ring_start(i - 1), out0 = ring_start(i);
    if (i == 1) { /* fan around the centre */
        for (int q = 0; q < n; q++)
            if (write_face(f, in0, out0 + q, out0 + (q + 1) % n) < 0)
                return -1;
        return 0;
    }
    int p = 0, q = 0;
    while (p < m || q < n) {
        double next_in = ((double)(p + 1) + ring_offset(i - 1)) / (double)m;
        double next_out = ((double)(q + 1) + ring_offset(i)) / (double)n;
        long a = in0 + p % m, b = out0 + q % n;
        int advance_outer = (p == m) || (q < n && next_out <= next_in);
        if (advance_outer) {
            if (write_face(f, a, b, out0 + (q + 1) % n) < 0)
                return -1;
            q++;
        } else {
            if (write_face(f, a, b, in0 + (p + 1) % m) < 0)
                return -1;
            p++;
        }
    }
    return 0;
}

static void usage(FILE *f)
{
    fprintf(f, "usage: make_sample [OUT.obj] [--rings N]\n"
               "  Writes a deterministic curved disk mesh (default OUT sample.obj,\n"
               "  N %d rings: 6 N^2 triangles). OUT \"-\" writes to stdout.\n",
            DEFAULT_RINGS);
}

int main(int argc, char **argv)
{
    const char *out = "sample.obj";
    int rings = DEFAULT_RINGS, have_out = 0;
    for (int k = 1; k < argc; k++) {
        if (strcmp(argv[k], "--help") == 0 || strcmp(argv[k], "-h") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(argv[k], "--rings") == 0) {
            char *end = NULL;
            long v;
            if (k + 1 >= argc) {
                fprintf(stderr, "make_sample: --rings needs a value\n");
                return 1;
            }
            errno = 0;
            v = strtol(argv[++k], &end, 10);
            if (errno || *end || v < 1 || v > MAX_RINGS) {
                fprintf(stderr, "make_sample: --rings must be an integer in 1..%d, got '%s'\n",
                        MAX_RINGS, argv[k]);
                return 1;
            }
            rings = (int)v;
        } else if (argv[k][0] == '-' && argv[k][1] != '\0') {
            fprintf(stderr, "make_sample: unknown option '%s'\n", argv[k]);
            usage(stderr);
            return 1;
        } else if (!have_out) {
            out = argv[k];
            have_out = 1;
        } else {
            fprintf(stderr, "make_sample: more than one output file given ('%s')\n", argv[k]);
            return 1;
        }
    }

    int to_stdout = strcmp(out, "-") == 0;
    FILE *f = to_stdout ? stdout : fopen(out, "w");
    if (!f) {
        fprintf(stderr, "make_sample: cannot write '%s': %s\n", out, strerror(errno));
        return 2;
    }
    long nv = ring_start(rings) + ring_size(rings), nf = 6L * rings * rings;
    int rc = fprintf(f, "# circlemap sample mesh: curved elliptic disk, %d rings, %ld vertices, "
                        "%ld triangles (tools/make_sample.c)\n", rings, nv, nf) < 0 ? -1 : 0;
    if (rc == 0)
        rc = write_vertices(f, rings);
    for (int i = 1; rc == 0 && i <= rings; i++)
        rc = write_band(f, i);
    if (fflush(f) != 0)
        rc = -1;
    if (!to_stdout && fclose(f) != 0)
        rc = -1;
    if (rc != 0) {
        fprintf(stderr, "make_sample: writing '%s' failed: %s\n", out, strerror(errno));
        return 2;
    }
    if (!to_stdout)
        fprintf(stderr, "make_sample: wrote %s (%ld vertices, %ld triangles)\n", out, nv, nf);
    return 0;
}
