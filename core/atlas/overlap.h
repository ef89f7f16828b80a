/* overlap.h - exact UV validity of an atlas (internal): the orientation
 * predicate, flipped / degenerate faces and overlapping triangle pairs
 * counted with exact arithmetic, and two atlas statistics (seam length,
 * area-ratio percentiles).
 *
 * The atlas promise is "0 flipped faces and 0 overlapping UV triangle pairs";
 * cm_uv_overlap_count is the check that promise is measured with, so every
 * geometric decision in it is made by cm_orient2d, which is exact for all
 * finite doubles: nothing here depends on a tolerance.
 */
#ifndef CM_OVERLAP_H
#define CM_OVERLAP_H
#include "circlemap.h"

/* The sign of det[b - a, c - a] = (bx-ax)(cy-ay) - (by-ay)(cx-ax) of the
 * real numbers the doubles stand for: +1 when a, b, c turn counterclockwise,
 * -1 clockwise, 0 collinear (or two points equal). Exact for every finite
 * input, including subnormal and huge coordinates (no overflow or underflow
 * can change the answer). Non-finite input returns 0. Each argument is a
 * pointer to two doubles (x, y). */
int cm_orient2d(const double *a, const double *b, const double *c);

/* 1 when the open interiors of the triangles a0 a1 a2 and b0 b1 b2 (either
 * orientation) intersect, 0 when they are disjoint or only touch (at a
 * point, along part of an edge), and 0 whenever either triangle has zero
 * area. Exact (cm_orient2d only). The test cm_uv_overlap_count applies to
 * every candidate pair. */
int cm_uv_triangles_overlap(const double *a0, const double *a1, const double *a2,
                            const double *b0, const double *b1, const double *b2);

typedef struct cm_overlap_report {
    int64_t flipped;           /* faces with signed UV area < 0 (exact) */
    int64_t degenerate;        /* faces with UV area exactly 0 (collinear or repeated corners) */
    int64_t overlapping_pairs; /* unordered pairs of faces whose UV interiors intersect */
    int32_t first_flipped;     /* smallest flipped face index, or -1 */
    int32_t first_pair[2];     /* lexicographically smallest overlapping pair (i < j), or -1 -1 */
} cm_overlap_report;

/* Counts flipped, degenerate and overlapping UV faces.
 *   uv[2 * nv]       in   UV coordinates (x, y) per UV vertex
 *   tri[3 * nf]      in   UV vertex indices per face
 *   face_in_overlap  out  NULL, or nf flags: 1 for a face in at least one
 *                         overlapping pair, else 0 (degenerate faces: 0)
 *   out              out  the counts (reset to 0 / -1 on failure)
 * A pair overlaps when the open interiors of its two UV triangles intersect
 * (cm_uv_triangles_overlap): triangles that share a vertex or an edge, by
 * index or by bit-identical coordinates, and only touch there are not
 * counted; a fold (two faces on the same side of their shared edge) and two
 * identical triangles are. Degenerate faces are counted as degenerate and
 * never in pairs; flipped faces do take part in pairs.
 * Candidate pairs come from a uniform grid over the UV bounding box with
 * cells about the mean face size; each pair is tested once (in the cell
 * holding the low corner of the intersection of the two bounding boxes).
 * Expected cost O(nf) for a map whose faces do not pile up; k faces stacked
 * on the same spot cost O(k^2) (each of their pairs is counted). Memory:
 * about 85 bytes per face plus 4 per (face, cell) incidence (about 4 per
 * face on a mesh; 70 MB for 1M faces), freed before returning.
 * Deterministic; single-threaded.
 * Errors: CM_ERR_BAD_OPTION (negative counts, NULL arrays with nf > 0, NULL
 * out), CM_ERR_INDEX_RANGE (err->index = the face), CM_ERR_NONFINITE
 * (err->index = the UV vertex, of the first face that uses it),
 * CM_ERR_NOMEM. On failure face_in_overlap is all 0. */
cm_status cm_uv_overlap_count(const double *uv, int32_t nv, const int32_t *tri, int32_t nf,
                              uint8_t *face_in_overlap, cm_overlap_report *out, cm_error *err);

typedef struct cm_seam_report {
    double ratio;       /* length / sqrt(area3d); 0 if length is 0, +inf if area3d is 0 and length > 0 */
    double length;      /* total 3D length of the seam edges */
    double area3d;      /* total 3D area of the faces */
    int64_t seam_edges; /* number of input edges that are seams */
} cm_seam_report;

/* Seam measure of an atlas.
 *   pos[3 * nv]      in   3D positions of the input vertices
 *   tri[3 * nf]      in   input triangles (indices into pos)
 *   uv_tri[3 * nf]   in   the same faces' UV triangles (UV vertex indices,
 *                         corner k of uv_tri matching corner k of tri); the
 *                         UV indices are only compared, never dereferenced
 * An input edge {u, v} is a seam when it has two or more faces and two of
 * them disagree in UV: a different UV index at u or at v. Boundary edges
 * (one face) are not seams; a non-manifold edge is one when any two of its
 * faces disagree; edges of a face with a repeated input vertex joining that
 * vertex to itself are ignored. O(nf) expected.
 * Errors: CM_ERR_BAD_OPTION, CM_ERR_INDEX_RANGE (index = face),
 * CM_ERR_NONFINITE (index = vertex), CM_ERR_NOMEM; *out is zeroed then. */
cm_status cm_seam_ratio(const double *pos, int32_t nv, const int32_t *tri,
                        const int32_t *uv_tri, int32_t nf, cm_seam_report *out, cm_error *err);

/* log2 area ratio given to a face whose UV area is exactly 0 (and the
 * smallest value any face gets), so that a collapsed face shows up in the
 * low percentiles as a finite, recognisable number. */
#define CM_AREA_RATIO_FLOOR (-60.0)

/* Area-weighted percentiles of the per-face area distortion
 *   r_f = log2((uv_area_f / UV total) / (area3d_f / 3D total))
 * (0 = the face gets its fair share of the atlas, +1 = twice it).
 *   levels[nlevels]  in   percentiles in percent, each in [0, 100]
 *   values[nlevels]  out  values[i] = the smallest face value q such that
 *                         the 3D area of the faces with r <= q is at least
 *                         levels[i] percent of their total 3D area
 * UV areas are |signed area| (a flipped face is measured by its size; it is
 * reported by cm_uv_overlap_count); a face is collapsed when cm_orient2d
 * says its UV corners are collinear, and then r_f = CM_AREA_RATIO_FLOOR, as
 * is any r_f below it. Faces whose 3D area computes to 0 are skipped, in the
 * totals too. Only the faces' own UV areas enter the UV total (unused UV
 * space of the atlas does not). If every counted face is collapsed, every
 * value is CM_AREA_RATIO_FLOOR. O(nf log nf).
 * Errors: CM_ERR_BAD_OPTION (a level outside [0, 100] or NaN, NULL arrays),
 * CM_ERR_EMPTY (no face with positive 3D area), CM_ERR_INDEX_RANGE (index =
 * face), CM_ERR_NONFINITE (index = the vertex; 3D or UV as the message
 * says), CM_ERR_NOMEM; values are NaN on failure (when values is given). */
cm_status cm_area_ratio_percentiles(const double *pos, int32_t nv, const int32_t *tri,
                                    const double *uv, int32_t nuv, const int32_t *uv_tri,
                                    int32_t nf, const double *levels, int32_t nlevels,
                                    double *values, cm_error *err);
#endif
