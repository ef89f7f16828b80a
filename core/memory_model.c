/* memory_model.c - the peak memory of a cm_parameterize run as a function
 * of the faces and the options (see memory_model.h).
 *
 *   estimate(F) = BASE + F * per_face(opts) * (1 + GROWTH * max(0, log2(F / F0)))
 *
 * per_face is the largest measured peak per face, at F0 faces, of the
 * option class (natural; a prescribed boundary: disk, rectangle, polygon,
 * curvature, which the automatic interior solves twice; the input's own
 * triangulation, whose angle system is not Delaunay and fills in more),
 * raised by a margin; GROWTH is the rise per doubling of F seen between
 * 90K and 1.45M faces (the factors' fill). BASE covers what a small mesh
 * needs whatever its size (CHOLMOD's workspace, the stage buffers' first
 * blocks). The measurements behind the numbers are the README's table.
 */
#include "memory_model.h"
#include <math.h>
#include <stdint.h>

#define KIB 1024.0

/* bytes of any run, however small */
#define BASE (8.0 * 1024 * KIB)
/* faces at which per_face is given; below it the per-face cost is not
 * taken lower (small meshes' peaks are mostly BASE) */
#define F0 100000.0
/* relative rise of the per-face cost per doubling of the faces above F0 */
#define GROWTH 0.035

/* bytes per face at F0, by option class */
#define PER_FACE_NATURAL (1.55 * KIB)
#define PER_FACE_PRESCRIBED (1.85 * KIB)
#define PER_FACE_INPUT (4.2 * KIB)

int64_t cm_memory_estimate(int64_t faces, const cm_options *opts)
{
    double f = faces > 0 ? (double)faces : 0;
    double per_face = PER_FACE_NATURAL;
    if (opts && opts->triangulation == CM_TRIANGULATION_INPUT) per_face = PER_FACE_INPUT;
    else if (opts && opts->boundary != CM_BOUNDARY_NATURAL) per_face = PER_FACE_PRESCRIBED;
    double growth = f > F0 ? 1 + GROWTH * log2(f / F0) : 1;
    double e = BASE + f * per_face * growth;
    return e > 9.0e18 ? (int64_t)9.0e18 : (int64_t)e;
}

int64_t cm_memory_estimate_file(int64_t faces, const cm_options *opts, int64_t file_bytes, int gltf)
{
    int64_t up = file_bytes > 0 ? file_bytes : 0;
    int64_t held = gltf ? 3 * up : 2 * up;
    int64_t e = cm_memory_estimate(faces, opts);
    return e > INT64_MAX - held ? INT64_MAX : e + held;
}
