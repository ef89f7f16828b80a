/* circlemap_atlas.h - whole models: any triangle mesh (several parts,
 * holes, handles, closed surfaces, non-manifold or inconsistently oriented
 * exports) cut into disk charts, each mapped by the one-chart pipeline
 * (cm_parameterize, natural boundary), and packed into [0,1]^2 at one
 * texel density.
 *
 * Reference block (who frees what):
 *   cm_atlas_build(mesh, opts, &atlas, &err)   charts, maps, packing; cm_atlas_free
 *   cm_atlas_single(atlas)                      the one-chart result when the
 *                                               mesh is a disk that met the bounds
 *                                               (owned by the atlas), else NULL
 *   cm_atlas_uv / _uv_vertex / _corner_uv / _face_chart / _charts / _statistics
 *                                               views owned by the atlas
 *   cm_atlas_obj_write(mesh, atlas, &buf, &len, &err)   OBJ text; free(buf)
 *   cm_atlas_svg_write(mesh, atlas, &buf, &len, &err)   SVG preview; free(buf)
 *
 * How a mesh becomes charts (core/atlas/atlas.c):
 *  1. A mesh that is one topological disk is mapped as it is
 *     (cm_parameterize with the given options); when that map meets the
 *     bounds below, it is the atlas's only chart and cm_atlas_single returns
 *     it (the output is then byte for byte the one-chart pipeline's).
 *  2. Otherwise the mesh is split into manifold, consistently oriented,
 *     edge-connected pieces (core/mesh/pieces.h: non-manifold edges and
 *     vertices split, faces re-oriented, duplicate faces apart).
 *  3. Each piece with holes or handles is cut to a disk along a short cut
 *     graph (core/atlas/cut_graph.h), a closed genus-0 piece between two
 *     far-apart vertices; a disk is mapped with the natural boundary. A map
 *     that misses a QC or area bound gets slits from its boundary to the
 *     vertices that spoiled it (core/atlas/cones.h: a boundary vertex's
 *     angle sum is free) and is mapped again; one that overlaps itself is
 *     re-solved with its boundary curvatures projected onto the condition
 *     for an embedding (core/atlas/kappa.h). What still fails is split in
 *     two and each part is treated the same way, until every chart meets
 *     the bounds.
 *  4. The charts are scaled to one texel density (UV area = 3D area) and
 *     packed without overlap (core/atlas/pack.h).
 * The bounds are per chart, so that they hold for the whole atlas (the QC
 * mean for the atlas's area-weighted mean: charts may first pass a looser
 * one): QC mean <= max_qc_mean, 99th percentile <= max_qc_p99, the 1st
 * percentile of log2(UV area share / 3D area share) >= min_area_log2, no
 * flipped face and no overlapping pair of UV triangles (an exact test).
 */
#ifndef CIRCLEMAP_ATLAS_H
#define CIRCLEMAP_ATLAS_H
#include "circlemap.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum cm_charts_mode {
    CM_CHARTS_AUTO = 0,   /* default: one chart when the mesh is a disk whose map meets
                             the bounds, else as many charts as the bounds need */
    CM_CHARTS_SINGLE = 1  /* the one-chart pipeline and its refusals (not_a_disk, ...) */
} cm_charts_mode;

/* Which turns a chart may take when packed; the base orientation lays the
 * minimum-area rectangle of the chart's convex hull along the axes. Never a
 * mirror. */
typedef enum cm_atlas_rotation {
    CM_ATLAS_ROTATE_FREE = 0, /* the base turned by multiples of 45 degrees */
    CM_ATLAS_ROTATE_QUARTER,  /* the base turned by multiples of 90 degrees */
    CM_ATLAS_ROTATE_NONE      /* as flattened */
} cm_atlas_rotation;

typedef struct cm_atlas_options {
    cm_options map;          /* the one-chart pipeline's options; boundaries other than
                                natural need a mesh that is one disk */
    cm_charts_mode charts;   /* 0: auto */
    double max_qc_mean;      /* 0: 1.05 */
    double max_qc_p99;       /* 0: 1.3 */
    double min_area_log2;    /* 0: -2 (1st percentile of the log2 area ratio); use a
                                large negative value, e.g. -1e9, to disable */
    int resolution;          /* texels per side of the square, 0: 1024 */
    double padding;          /* texels between charts and from the border, 0: 2 */
    cm_atlas_rotation rotation; /* 0: free */
    double texel_density;    /* texels per 3D unit; 0: the largest that fits one square */
    int max_pages;           /* with texel_density: squares side by side in u (page p is
                                [p, p + 1] x [0, 1], UDIM-style); 0: 1 */
    int orient_up;           /* nonzero: charts whose 3D +y (glTF's up) runs along them are
                                turned so that up points along +v (texture up) where that
                                costs at most 0.02 of packing efficiency (the largest are
                                released first when holding all costs more; see pack.c);
                                the others turn as rotation says */
    const int32_t *face_group; /* NULL: one atlas. Else a group id >= 0 per face (mesh->nf;
                                  read during cm_atlas_build only): each group's charts are
                                  packed into [0,1]^2 of their own (one texture per glTF mesh
                                  or material); faces of different groups must share no
                                  vertex (CM_ERR_BAD_OPTION names a chart that spans two) */
    int max_charts;          /* 0: 4096; beyond, CM_ERR_UNSUPPORTED names the count */
} cm_atlas_options;

/* One chart: its faces, quality and placement. */
typedef struct cm_chart_info {
    int32_t faces;
    int32_t uv_vertices;
    double area3d;
    double qc_mean, qc_p99;      /* area-weighted, on the chart */
    double area_p1;              /* 1st percentile of log2 area ratio within the chart */
    int32_t piece;               /* the manifold piece it comes from */
    int32_t generators, holes_joined; /* the cut graph that opened it (0, 0: none) */
    int32_t slits;               /* cuts from its boundary to a vertex that spoiled its map */
    int32_t kappa_projected;     /* 1: curvature boundary projected (no self-overlap) */
    int32_t splits;              /* halvings between its piece and it */
    int32_t group;               /* the square it is packed in (face_group), 0 without */
} cm_chart_info;

typedef struct cm_atlas_stats {
    /* input */
    int64_t vertices, triangles;
    int32_t components, pieces;
    int32_t nonmanifold_edges, nonmanifold_vertices, vertices_split;
    int32_t faces_reversed, orientation_cuts;
    int32_t unreferenced_vertices, repeated_index_faces, duplicate_faces;
    /* charts */
    int32_t charts;
    int32_t single;              /* 1: the mesh's own one-chart map (cm_atlas_single) */
    int32_t cut_generators, holes_joined, slits, splits, maps_tried;
    int32_t kappa_projected;     /* charts whose natural map overlapped itself, made
                                    valid with projected boundary curvatures */
    int64_t uv_vertices;
    /* quality over the whole atlas (faces with a 3D area) */
    double qc_mean, qc_p99, qc_max;
    double area_p1, area_p5, area_p50;   /* log2 area ratio percentiles */
    double seam_length, seam_ratio;      /* cut 3D length; / sqrt(3D area) */
    int64_t flipped_faces, degenerate_uv_faces, overlapping_pairs;
    /* packing */
    double pack_efficiency;              /* UV area / the pages' area */
    double pack_min_gap_texels;          /* smallest distance between two charts' outlines,
                                            exact up to 4 paddings (reported as that beyond) */
    double pack_min_border_texels, texels_per_unit;
    int resolution;
    double padding;
    int32_t pack_pages, pack_trials, pack_turned; /* squares used, packings tried, charts
                                                     not in their base orientation */
    int32_t pack_split_trials, pack_split_kept;   /* charts halved for packing: tried, kept */
    int32_t pack_upright;                         /* charts turned so that their up is +v */
    int32_t pack_groups;                          /* squares packed apart (face_group), 1 without;
                                                     efficiency is then their mean, the gaps their
                                                     smallest, texels_per_unit the smallest */
    cm_atlas_rotation rotation;
    /* times, seconds */
    double time_pieces, time_charts, time_pack_split, time_pack, time_check, time_total;
} cm_atlas_stats;

typedef struct cm_atlas cm_atlas; /* opaque */

/* Build the atlas of any triangle mesh. On failure *out is NULL and err
 * says why. The same mesh and options give bit-identical results. Free with
 * cm_atlas_free. */
cm_status cm_atlas_build(const cm_mesh *mesh, const cm_atlas_options *opts,
                         cm_atlas **out, cm_error *err);
void cm_atlas_free(cm_atlas *a); /* accepts NULL */

/* The one-chart result when stats.single (write it with cm_obj_write, the
 * glTF writer and cm_svg_write as before); NULL otherwise. Owned by a. */
const cm_result *cm_atlas_single(const cm_atlas *a);

/* UV vertices (2 doubles each, in [0,1]^2) and the input vertex each one
 * belongs to; a vertex on a seam has one UV vertex per chart side. */
size_t cm_atlas_uv_count(const cm_atlas *a);
const double *cm_atlas_uv(const cm_atlas *a);
const int32_t *cm_atlas_uv_vertex(const cm_atlas *a);
/* 3 per input triangle, in the input's corner order: the UV vertex of each
 * corner. A triangle with a repeated vertex index (stats.repeated_index_faces)
 * is in no chart: its corners take the first UV vertex of their vertex (a
 * degenerate UV triangle, as its 3D one is). */
const int32_t *cm_atlas_corner_uv(const cm_atlas *a);
/* Per input triangle, 1 when its piece was re-oriented (stats.faces_reversed):
 * writers emit its corners in the order 0, 2, 1 so that every UV triangle is
 * counter-clockwise. */
const uint8_t *cm_atlas_face_reversed(const cm_atlas *a);
const int32_t *cm_atlas_face_chart(const cm_atlas *a);   /* per input triangle, -1 left out */
const double *cm_atlas_face_qc(const cm_atlas *a);       /* per input triangle, 0 left out */
const cm_chart_info *cm_atlas_charts(const cm_atlas *a, size_t *n);
const cm_atlas_stats *cm_atlas_statistics(const cm_atlas *a);

/* OBJ text of a multi-chart atlas: the input's v lines (and vn) as read,
 * one vt per UV vertex, faces v/vt (v/vt/vn) in input order (re-oriented
 * ones with corners 0, 2, 1). For stats.single use cm_obj_write.
 * *buf is malloc'd and NUL-terminated; caller frees it. */
cm_status cm_atlas_obj_write(const cm_mesh *mesh, const cm_atlas *a,
                             char **buf, size_t *len, cm_error *err);

/* SVG preview: the unit square, every chart's faces coloured by QC (as
 * cm_svg_write does for one chart), the square's border. A single-chart
 * atlas gets cm_svg_write's picture. *buf is malloc'd; caller frees it. */
cm_status cm_atlas_svg_write(const cm_mesh *mesh, const cm_atlas *a,
                             char **buf, size_t *len, cm_error *err);

#ifdef __cplusplus
}
#endif
#endif
