/* circlemap.h - public interface of the circlemap library.
 *
 * circlemap computes a discrete conformal map of a disk-topology triangle mesh
 * to the plane with circle patterns (Kharevych, Springborn, Schroeder,
 * "Discrete Conformal Mappings via Circle Patterns", ACM TOG 25(2), 2006),
 * run on the intrinsic Delaunay triangulation of the mesh by default.
 *
 * Reference block (who frees what):
 *   cm_obj_read(buf, len, opts, &mesh, &err)   parse OBJ from memory; free with cm_mesh_free
 *   cm_mesh_create(pos, nv, tri, nf, &mesh, &err)  mesh from arrays (copied); cm_mesh_free
 *   cm_parameterize(mesh, opts, &result, &err) run the pipeline; free with cm_result_free
 *   cm_result_uv / cm_result_stats / ...       views into the result, owned by it
 *   cm_obj_write(mesh, result, &buf, &len, &err)  OBJ text; free(buf)
 *   cm_svg_write(mesh, result, &buf, &len, &err)        SVG text; free(buf)
 *
 * Conventions: every fallible call returns a cm_status (0 ok, negative error)
 * and takes a caller-owned cm_error *err last (may be NULL). Output pointers
 * are set to NULL on failure. Inputs are const and never retained. Options
 * structs are valid when zero-initialised; each field says what zero means.
 * The library never calls exit() or abort() on bad input and has no globals:
 * several threads may run cm_parameterize on different meshes at once.
 */
#ifndef CIRCLEMAP_H
#define CIRCLEMAP_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define CM_VERSION "0.1.0"

/* One status enum for the whole project; names say the cause. */
typedef enum cm_status {
    CM_OK = 0,
    CM_ERR_NOMEM = -1,              /* allocation failed */
    CM_ERR_IO = -2,                 /* file could not be read or written */
    CM_ERR_PARSE = -3,              /* malformed input text; err->line names the line */
    CM_ERR_EMPTY = -4,              /* no vertices or no faces */
    CM_ERR_INDEX_RANGE = -5,        /* a face refers to a vertex that does not exist */
    CM_ERR_NONFINITE = -6,          /* NaN or Inf coordinate */
    CM_ERR_DEGENERATE_FACE = -7,    /* zero-area face or repeated vertex in a face */
    CM_ERR_NONMANIFOLD_EDGE = -8,   /* an edge with more than two faces */
    CM_ERR_NONMANIFOLD_VERTEX = -9, /* a vertex whose faces form more than one fan */
    CM_ERR_ORIENTATION = -10,       /* neighbouring faces disagree on orientation */
    CM_ERR_COMPONENTS = -11,        /* more than one connected component */
    CM_ERR_BOUNDARY_LOOPS = -12,    /* more than one boundary loop */
    CM_ERR_CLOSED = -13,            /* no boundary: a closed surface */
    CM_ERR_NOT_DISK = -14,          /* one boundary loop but genus > 0 */
    CM_ERR_BAD_OPTION = -15,        /* an option is invalid (names which) */
    CM_ERR_INFEASIBLE = -16,        /* the boundary data admit no circle pattern */
    CM_ERR_NOT_CONVERGED = -17,     /* a solver stopped before its tolerance */
    CM_ERR_CANCELED = -18,          /* the progress callback asked to stop */
    CM_ERR_UNSUPPORTED = -19,       /* valid input this version cannot handle */
    CM_ERR_INTERNAL = -20,          /* a bug: please report */
    CM_ERR_FOLDED = -21,            /* the map still has flipped or collapsed faces after
                                       repair (cm_options.keep_folded returns it anyway) */
    CM_ERR_NO_SPACE = -22           /* storage full (ENOSPC, EDQUOT): may pass once space is freed */
} cm_status;

/* Error details, filled by the function that fails. index is the first
 * offending element (vertex, face, edge, corner: the message says which),
 * or -1; line is the 1-based input line for parse errors, or 0. */
typedef struct cm_error {
    cm_status status;
    int64_t index;
    int64_t line;
    char message[512];
} cm_error;

/* Stable lower-case name of a status ("nonmanifold_edge"); never NULL. */
const char *cm_status_name(cm_status s);

/* ---- meshes ------------------------------------------------------------ */

typedef struct cm_mesh cm_mesh; /* opaque, immutable after creation */

typedef struct cm_obj_options {
    int weld;       /* nonzero: merge vertices with bitwise-equal positions.
                       0 (default for OBJ): indices define the topology as given */
} cm_obj_options;

/* Parse Wavefront OBJ text from memory. Accepts v, vt, vn, f in the forms
 * v, v/vt, v//vn, v/vt/vn, negative (relative) indices, comments, CRLF and
 * a missing final newline; polygons are fan-triangulated. Other statements
 * (o, g, s, usemtl, mtllib, l, p) are ignored. The mesh is not yet checked
 * for being a disk: cm_parameterize does that. On error *out is NULL and
 * err names the line. Caller frees *out with cm_mesh_free. */
cm_status cm_obj_read(const char *buf, size_t len, const cm_obj_options *opts,
                      cm_mesh **out, cm_error *err);

/* Read a whole file and call cm_obj_read. */
cm_status cm_obj_read_file(const char *path, const cm_obj_options *opts,
                           cm_mesh **out, cm_error *err);

/* Build a mesh from arrays (copied): positions is 3*nv doubles, triangles
 * 3*nf 0-based indices, counter-clockwise seen from outside. Indices and
 * coordinates are checked. Caller frees *out with cm_mesh_free. */
cm_status cm_mesh_create(const double *positions, size_t nv,
                         const int32_t *triangles, size_t nf,
                         cm_mesh **out, cm_error *err);

void cm_mesh_free(cm_mesh *m); /* accepts NULL */

size_t cm_mesh_vertex_count(const cm_mesh *m);
size_t cm_mesh_triangle_count(const cm_mesh *m);
const double *cm_mesh_positions(const cm_mesh *m);   /* 3 per vertex */
const int32_t *cm_mesh_triangles(const cm_mesh *m);  /* 3 per triangle */

/* ---- options ----------------------------------------------------------- */

typedef enum cm_boundary_kind {
    CM_BOUNDARY_NATURAL = 0,   /* free boundary (paper 2.3: angle sum < 2 pi) */
    CM_BOUNDARY_CURVATURE,     /* kappa per boundary vertex, radians, default 0 */
    CM_BOUNDARY_POLYGON,       /* corners with turning angles in degrees, sum 360 */
    CM_BOUNDARY_RECTANGLE,     /* four corners chosen automatically (or given) */
    CM_BOUNDARY_DISK           /* unit disk (paper 2.3.1) */
} cm_boundary_kind;

typedef enum cm_triangulation {
    CM_TRIANGULATION_INTRINSIC_DELAUNAY = 0, /* default: stage 0 edge flips */
    CM_TRIANGULATION_INPUT = 1               /* the input's own triangles (with
                                                CM_INTERIOR_CIRCLE: the paper's plain method) */
} cm_triangulation;

/* Where the interior vertices go once the circle pattern has given the
 * boundary (harmonic.h). */
typedef enum cm_interior {
    CM_INTERIOR_AUTO = 0,      /* default: harmonic for the natural boundary; for the
                                  prescribed ones harmonic only where its QC mean,
                                  p99 and max are all no worse than circle's */
    CM_INTERIOR_HARMONIC = 1,  /* cotan-harmonic on the input's faces, the least
                                  conformal distortion there; the circle pattern's
                                  own vertices if it would fold */
    CM_INTERIOR_CIRCLE = 2     /* the circle pattern's vertices (the paper's layout) */
} cm_interior;

/* What a prescribed-boundary map (disk, rectangle, polygon) does when the
 * conformal map is crowded below double precision (spread.h). */
typedef enum cm_crowding {
    CM_CROWDING_SPREAD = 0,    /* default: give every boundary edge a share of
                                  its side and place the interior harmonically,
                                  the least change that leaves no face bad */
    CM_CROWDING_REFUSE = 1     /* CM_ERR_FOLDED (or the folded map with keep_folded) */
} cm_crowding;

/* A vertex named by index or by a 3D point (nearest vertex; nearest
 * boundary vertex where a boundary vertex is required). */
typedef struct cm_vertex_ref {
    int by_point;        /* 0: use index; nonzero: use point */
    int64_t index;       /* 0-based vertex index in the input */
    double point[3];
} cm_vertex_ref;

/* A boundary vertex with a value: turning angle in degrees for polygons
 * and rectangles, curvature kappa in radians for CM_BOUNDARY_CURVATURE. */
typedef struct cm_corner {
    cm_vertex_ref vertex;
    double value;
} cm_corner;

typedef enum cm_stage {
    CM_STAGE_TOPOLOGY = 0,
    CM_STAGE_INTRINSIC,
    CM_STAGE_ANGLES,
    CM_STAGE_ENERGY,
    CM_STAGE_LAYOUT,
    CM_STAGE_REPAIR,
    CM_STAGE_STATISTICS,
    CM_STAGE_COUNT
} cm_stage;

const char *cm_stage_name(cm_stage s); /* "angles", ...; never NULL */
const char *cm_boundary_name(cm_boundary_kind k); /* "natural", ...; never NULL */

/* Progress: called between iterations with the stage and a fraction in
 * [0,1] (a best estimate). Return nonzero to cancel: cm_parameterize then
 * returns CM_ERR_CANCELED soon after. May be called from the calling
 * thread only. */
typedef int (*cm_progress_fn)(void *user, cm_stage stage, double fraction);

typedef struct cm_options {
    cm_boundary_kind boundary;         /* 0: natural */
    const cm_corner *corners;          /* polygon/curvature/rectangle: NULL = none
                                          (rectangle: choose automatically) */
    size_t corner_count;
    int has_center;                    /* disk: 0 = automatic (vertex nearest
                                          the area centroid) */
    cm_vertex_ref center;
    cm_triangulation triangulation;    /* 0: intrinsic Delaunay */
    cm_interior interior;              /* 0: auto */
    int normalize;                     /* nonzero: scale/translate UVs into the
                                          unit square keeping aspect ratio;
                                          0: UVs in the solution's own scale,
                                          which matches the 3D surface area */
    cm_progress_fn progress;           /* NULL: no reports */
    void *progress_user;
    int max_newton_iterations;         /* 0: 200 */
    int max_qp_iterations;             /* 0: 200 */
    int unweighted_angles;             /* 0: angle QP weights 1/alpha^2 (as in
                                          angle-based flattening); nonzero: the
                                          paper's plain sum of squares */
    double angle_margin;               /* radians; 0: the solver's default */
    double theta_margin;               /* radians; 0: 1e-4 (every theta >= it) */
    int keep_folded;                   /* 0: a map with flipped or collapsed faces
                                          left after repair is CM_ERR_FOLDED (no
                                          result); nonzero: return it anyway, the
                                          statistics count the defects */
    cm_crowding crowding;              /* 0: spread (prescribed boundaries only) */
} cm_options;

/* ---- results ----------------------------------------------------------- */

/* Statistics of one run. Times are wall-clock seconds. QC is the
 * quasi-conformal distortion sigma_max/sigma_min of the affine map from a 3D
 * input triangle to its UV triangle (1 = conformal). */
typedef struct cm_stats {
    /* input */
    int64_t vertices, triangles;        /* as read (after welding) */
    int64_t input_faces;                /* faces in the file before triangulation */
    int64_t polygons_triangulated;      /* faces with more than 3 sides */
    int64_t welded_vertices;            /* vertices merged into another */
    int64_t unreferenced_vertices;
    int64_t boundary_vertices;
    int64_t ears;                       /* boundary vertices with one triangle */
    int64_t ears_split;                 /* of edges_split, those opposite an ear */
    int64_t ears_cut;                   /* straight-side vertices with two triangles and an
                                           angle below 0.7 rad (split ears, teeth) left out
                                           of the solver and put on their side afterwards */
    /* stage 0 */
    int64_t nondelaunay_edges_input;    /* interior edges with alpha_k+alpha_l > pi */
    int64_t intrinsic_flips;
    int64_t intrinsic_flips_skipped;    /* flips refused: would make a loop or multi-edge */
    int64_t intrinsic_splits;           /* solver edge splits (straight sides): edges_split
                                           plus the bridges made by flips */
    /* stage 1 */
    int qp_iterations;
    int qp_method;                      /* 0 active set, 1 interior point */
    int qp_factorizations;              /* sparse Cholesky factorizations */
    double qp_primal_residual;          /* max |A x - b| (radians) */
    double qp_dual_residual;            /* max |grad L| (scaled) */
    double qp_gap;                      /* complementarity s'z / m */
    double qp_objective;
    int64_t qp_active_positivity;       /* angles at their lower margin */
    int64_t qp_active_delaunay;         /* interior edges with theta at its margin */
    int64_t qp_active_boundary;         /* boundary inequality rows at their bound */
    double qp_angle_margin;             /* radians, positivity margin */
    double qp_theta_margin;             /* radians, Delaunay margin */
    double qp_relative_margin;          /* prescribed boundaries: each corner >= this times
                                           its target angle (capped at 0.3 rad); 0: off */
    double theta_min, theta_max;        /* over all edges, radians */
    /* stage 2 */
    int newton_iterations;              /* total, both phases */
    int newton_phase1_iterations;       /* with merged faces (0 if not used) */
    int64_t newton_merged_faces;
    double newton_gradient_norm;        /* max |dS/drho| at the end, radians */
    double newton_floor;                /* the round-off floor it was judged at */
    int newton_factorizations;          /* sparse Cholesky factorizations (fewer
                                           than iterations when one reused an
                                           earlier factor) */
    /* stage 3 */
    double layout_residual;             /* max relative edge length mismatch */
    double layout_traversal_residual;   /* the same for the traversal alone */
    double layout_roundoff_floor;       /* eps D / l_min: what rounding the positions
                                           alone causes (crowded maps: > 1e-9) */
    int layout_least_squares;           /* 1: refitted by least squares (traversal > 1e-9) */
    int interior_harmonic;              /* 1: interior vertices cotan-harmonic (harmonic.h) */
    int64_t interior_harmonic_bad;      /* faces the harmonic positions left bad (-1: not tried) */
    int64_t interior_negative_weights;  /* edges with a negative cotan weight among them */
    double interior_residual;           /* max |b - L x| / max |b| of its solves */
    /* repair */
    int64_t flipped_before_repair;
    int64_t repaired_vertices;
    /* crowding fallback (spread.h), prescribed boundaries */
    double spread_lambda;               /* arc-length share mixed into the boundary (0: not used) */
    int spread_positive_weights;        /* 1: the interior needed positive weights */
    double spread_boundary_weight;      /* their free-to-fixed edges scaled by this (1: not) */
    int spread_corners_redrawn;         /* 1: polygon corners moved (side lengths by 3D arc length) */
    int64_t spread_bad_before;          /* bad faces of the conformal map it replaced (-1: not tried) */
    /* output quality (on the input's own faces) */
    int64_t flipped_faces;
    int64_t collapsed_faces;            /* |UV area| within the rounding error of
                                           its coordinates (distortion.c) */
    int64_t tiny_faces;                 /* valid, UV area <= 1e-14 of the mean
                                           (conformal crowding; not a failure) */
    int64_t float32_invalid_faces;      /* faces whose area is <= 0 once the UVs
                                           are rounded to float (glTF output) */
    int64_t boundary_self_intersections;
    double min_uv_angle;                /* radians, smallest UV triangle angle */
    double qc_mean, qc_max, qc_p50, qc_p95, qc_p99; /* area-weighted */
    double qc_p99_faces;                /* 99th percentile by face count (as PEERS.md's) */
    double area_log_mean;               /* area-weighted mean |log(area ratio)| */
    double area_ratio_min, area_ratio_max;
    /* times, seconds */
    double time_stage[CM_STAGE_COUNT];
    double time_total;
    /* choices made */
    int64_t disk_center_vertex;         /* -1 unless disk */
    int64_t disk_removed_vertex;
    int64_t corner_vertices[4];         /* rectangle corners, -1 unused */
    /* straight sides (disk, rectangle, polygon): input edges between two
     * boundary vertices that would cut off a straight run (every ear's
     * opposite edge among them), split at their midpoint in the output: one
     * extra output vertex and two extra triangles each */
    int64_t edges_split;
    int repair_budget_exhausted;        /* 1: the repair's region solves hit their
                                           work budget (repair.c: 2e8 + 200 nf row updates) */
} cm_stats;

typedef struct cm_result cm_result; /* opaque */

/* Run the whole pipeline on a mesh. On success *out holds UVs for every
 * input vertex and the statistics; on failure *out is NULL and err says why
 * (and, for bad meshes, the count and the first offending index). The same
 * mesh and options give bit-identical results. Free with cm_result_free. */
cm_status cm_parameterize(const cm_mesh *mesh, const cm_options *opts,
                          cm_result **out, cm_error *err);

void cm_result_free(cm_result *r); /* accepts NULL */

/* UVs, 2 per output vertex. Output vertices are the input's vertices in
 * order, followed by edges_split extra vertices (see cm_result_triangles). */
const double *cm_result_uv(const cm_result *r);
size_t cm_result_vertex_count(const cm_result *r);
/* Output triangles, 3 per triangle: the input's in order; an edge split
 * replaces the edge's two triangles in place by a half of each and appends
 * the two other halves at the end (input's nf + 2 edges_split in all; the
 * mesh stays conforming). */
const int32_t *cm_result_triangles(const cm_result *r);
size_t cm_result_triangle_count(const cm_result *r);
/* Extra output vertex k (k < edges_split) lies in 3D at the midpoint of the
 * input edge (a, b): parents[2k], parents[2k+1]. */
const int32_t *cm_result_split_parents(const cm_result *r);
const double *cm_result_face_qc(const cm_result *r); /* per output triangle */
/* The boundary loop of the output, in order (interior on the left). */
const int32_t *cm_result_boundary_loop(const cm_result *r, size_t *n);
const cm_stats *cm_result_stats(const cm_result *r);

/* ---- output ------------------------------------------------------------ */

/* OBJ text: the input's vertices (%.17g), one vt per vertex (%.17g), the
 * normals when the input had them, faces v/vt or v/vt/vn in input order.
 * *buf is malloc'd and NUL-terminated; caller frees it. */
cm_status cm_obj_write(const cm_mesh *mesh, const cm_result *result,
                       char **buf, size_t *len, cm_error *err);

/* SVG preview of the UV layout, faces coloured by QC, with a legend.
 * *buf is malloc'd; caller frees it. */
cm_status cm_svg_write(const cm_mesh *mesh, const cm_result *result,
                       char **buf, size_t *len, cm_error *err);

#ifdef __cplusplus
}
#endif
#endif
