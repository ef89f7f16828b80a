/* memory_model.c - the peak memory of a cm_parameterize run as a function
 * of the faces and the options (see circlemap_memory.h).
 *
 *   estimate(F) = BASE + F * per_face(opts) * (1 + growth * max(0, log2(F / F0)))
 *
 * per_face is the largest measured peak per face at F0 = 200K faces of the
 * option class, raised a little; growth is the rise per doubling of F
 * seen above it (the sparse factors fill in like n log n). Below F0 the
 * per-face cost is not taken lower, which overestimates small meshes
 * (their peaks are mostly the program's own base) but never by much in
 * bytes. The classes, from the measurements (CLI VmHWM less the 9.1 MiB
 * of an empty run, per face; the README's "Memory budget" has the table):
 *
 *  - natural boundary (the default): 1.24-1.48 KiB on the shared meshes
 *    and camelhead subdivided up to 800K faces, 1.53-1.57 KiB at 1.1M and
 *    1.45M, 1.62 KiB on a regular 200K-face grid (the worst fill of all):
 *    1.65 KiB, growth 3 % per doubling;
 *  - disk: 1.26-1.73 KiB on most meshes, but 3.46-3.80 KiB on patches cut
 *    out of camelhead x64 (250K-800K faces), where the angle QP's active
 *    set gives up and the interior point takes over (29 iterations, 31
 *    factorizations of a larger system): 4.0 KiB, growth 3 %;
 *  - rectangle: up to 1.59 KiB on the same meshes, including those
 *    patches; polygon and curvature (not measured: their corners are the
 *    user's) are given the rectangle's figure: 1.8 KiB, growth 3 %;
 *  - the input's own triangulation (--triangulation input): 2.7 KiB at
 *    22.7K faces, 3.27 at 90.8K, 3.82 at 363K, rising about 9 % per
 *    doubling (its angle system is not Delaunay): 3.6 KiB at F0, growth
 *    10 %; not measured above 363K (a run there took 211 s).
 * The interior mode (harmonic or circle) is not a class: circle measured
 * at most as much as harmonic, and auto is what the classes were measured
 * with. Nor is the vertex count: strips with more vertices per face than
 * a grid (0.75 against 0.5) needed less, 1.10 KiB per face at 200K.
 *
 * What no class covers: a mesh on which the natural boundary's or the
 * rectangle's angle QP gives up would need about the disk's figure; none
 * of the measured ones did.
 */
#include "circlemap_memory.h"
#include <math.h>
#include <stdint.h>

#define KIB 1024.0

/* bytes of any run, however small (CHOLMOD's workspace, first blocks) */
#define BASE (2.0 * 1024 * KIB)
/* faces at which per_face is given */
#define F0 200000.0

typedef struct model_class {
    double per_face; /* bytes per face at F0 and below */
    double growth;   /* relative rise per doubling above F0 */
} model_class;

static const model_class NATURAL = {1.65 * KIB, 0.03};
static const model_class DISK = {4.0 * KIB, 0.03};
static const model_class CORNERS = {1.8 * KIB, 0.03}; /* rectangle, polygon, curvature */
static const model_class INPUT = {3.6 * KIB, 0.10};

static model_class class_of(const cm_options *o)
{
    if (!o) return NATURAL;
    if (o->triangulation == CM_TRIANGULATION_INPUT) return INPUT;
    switch (o->boundary) {
    case CM_BOUNDARY_NATURAL: return NATURAL;
    case CM_BOUNDARY_DISK: return DISK;
    default: return CORNERS;
    }
}

int64_t cm_memory_estimate(int64_t faces, const cm_options *opts)
{
    model_class c = class_of(opts);
    double f = faces > 0 ? (double)faces : 0;
    double g = f > F0 ? 1 + c.growth * log2(f / F0) : 1;
    double e = BASE + f * c.per_face * g;
    return e > 9.0e18 ? (int64_t)9.0e18 : (int64_t)e;
}

int64_t cm_memory_estimate_file(int64_t faces, const cm_options *opts, int64_t file_bytes, int gltf)
{
    int64_t up = file_bytes > 0 ? file_bytes : 0;
    if (up > INT64_MAX / 4) up = INT64_MAX / 4;
    int64_t held = gltf ? 3 * up : 2 * up;
    int64_t e = cm_memory_estimate(faces, opts);
    return e > INT64_MAX - held ? INT64_MAX : e + held;
}
