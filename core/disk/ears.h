/* ears.h - sharp vertices on a straight side, cut out of the solver
 * (internal).
 *
 * An ear (a boundary vertex v with the single triangle (v, a, b)) on a
 * straight side has its edge a-b split at a midpoint m (bridges.h), so that
 * v has two corners that can open to pi. The conformal map must open the
 * ear's angle beta to pi, and near a sharp ear that is locally
 * z -> z^(pi / beta): the faces at a 3-degree ear shrink by (h / L)^57, far
 * below double precision. A thin tooth (a boundary vertex with two faces and
 * a small angle) is the same. bunny-bottomcut and spot-ballcut have such
 * ears on their cut, and their disk and rectangle maps collapsed there.
 *
 * So a straight-side vertex v with two faces (v, a, x), (v, x, b), x
 * interior, and an angle below a limit is cut off: the solver's
 * triangulation replaces its two faces by one face (a, x, b) whose edge
 * b-a is a boundary edge of the straight side, with the angle at x set to
 * 60 degrees (its other sides are the old edges a-x, x-b; for a split ear,
 * whose x is the midpoint of a-b, an equilateral face); the angle QP
 * reshapes it like any face. (120 degrees, x closer to the line, measured
 * worse: bunny-bottomcut's rectangle QC mean 4.83 against 1.68.) After the layout, v is put on the segment a-b
 * where its two output faces are closest to conformal (cm_ears_place). Only
 * v's own two faces are distorted; the rest of the map no longer sees it.
 */
#ifndef CM_EARS_H
#define CM_EARS_H
#include "tri.h"

typedef struct cm_ear_cut {
    int32_t v, a, x, b; /* the faces (v, a, x), (v, x, b) became (a, x, b) */
} cm_ear_cut;

/* Angle sum below which a straight-side vertex is cut: 0.7 rad (40 degrees),
 * where z^(pi / beta) has exponent 4.5. Measured on the shared meshes: the
 * only ones cut are on bunny-bottomcut (3) and spot-ballcut (2 to 4); its
 * rectangle map's QC mean 37.8 -> 1.68 (a 34-degree ear's face had QC
 * 3.7e5), spot-ballcut's disk 1.255 -> 1.311, QC max 61 -> 90. At 1.0 rad
 * and above spot-ballcut's disk map flipped a face, at 1.6 rad the cut
 * faces of bump-domain and grid had QC 100. */
#define CM_EAR_CUT_ANGLE 0.7

/* Find and cut: every vertex v of t with vrow_kind EQUAL and target pi,
 * exactly two faces whose angles at v sum to less than max_angle, the
 * vertex x they share interior, and no edge a-b in t yet.
 * *out (malloc'd, caller frees; NULL when none) gets the cuts in increasing
 * v. Face indices of t are compacted (order kept). CM_ERR_NOMEM. */
cm_status cm_ears_cut(cm_tri *t, const uint8_t *vrow_kind, const double *vrow_target,
                      double max_angle, cm_ear_cut **out, int32_t *n_out, cm_error *err);

/* Put each cut's v on the segment a-b of uv (2 per vertex of t; a and b
 * must be placed) where the sum of the conformal (MIPS) energies
 * |J|^2 / det J of v's two output faces (tri, nf: the output's faces)
 * against their 3D triangles is least (pos: the input's positions; a split
 * vertex sits on its edge at t->split_t). Deterministic. */
void cm_ears_place(const cm_tri *t, const int32_t *tri, int32_t nf, const double *pos,
                   const cm_ear_cut *cuts, int32_t n, double *uv);
#endif
