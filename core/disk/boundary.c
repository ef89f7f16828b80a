/* boundary.c - boundary conditions resolved into QP rows (paper 2.3, 2.3.1).
 *
 * Rows: interior vertices sum to 2 pi; natural boundary vertices sum to at
 * most 2 pi (kappa > -pi); prescribed curvature kappa gives pi - kappa; the
 * disk removes one boundary vertex r with its faces, holds the rest of the
 * original boundary straight (kappa = 0) and bounds the curvature of r's
 * neighbours to be positive (sum at most pi), so that the boundary becomes
 * a line that an inversion (disk.c) turns into a circle.
 * See boundary.h for the treatment of ears and bridges: the edges to split
 * are found here on the input (cm_bridges_find) and split by the pipeline.
 */
#include "boundary.h"
#include "angles.h"
#include "bridges.h"
#include "circlemap_error.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int32_t cm_nearest_vertex(const cm_mesh *mesh, const cm_topology *topo,
                          const double p[3], int boundary_only)
{
    int32_t best = -1;
    double bd = INFINITY;
    for (int32_t v = 0; v < mesh->nv; v++) {
        if (topo->face_count[v] == 0) continue;
        if (boundary_only && !topo->is_boundary[v]) continue;
        double d = cm_dist3(mesh->pos + 3 * (size_t)v, p);
        if (d < bd) { bd = d; best = v; }
    }
    return best;
}

void cm_boundary_plan_free(cm_boundary_plan *p)
{
    if (!p) return;
    free(p->vrow_kind);
    free(p->vrow_target);
    free(p->keep_two);
    free(p->splits);
    free(p);
}

/* Resolve a vertex reference; which names it in messages ("corner 3"). */
static cm_status resolve_ref(const cm_mesh *mesh, const cm_topology *topo,
                             const cm_vertex_ref *ref, int boundary_only,
                             const char *which, int32_t *out, cm_error *err)
{
    if (ref->by_point) {
        if (!isfinite(ref->point[0]) || !isfinite(ref->point[1]) || !isfinite(ref->point[2]))
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "%s: point is not finite", which);
        *out = cm_nearest_vertex(mesh, topo, ref->point, boundary_only);
        if (*out < 0)
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "%s: no vertex to match", which);
        return CM_OK;
    }
    if (ref->index < 0 || ref->index >= mesh->nv)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, ref->index,
                       "%s: vertex %lld is out of range (the mesh has %d vertices)",
                       which, (long long)ref->index, (int)mesh->nv);
    int32_t v = (int32_t)ref->index;
    if (mesh->weld_rep) v = mesh->weld_rep[v];
    if (topo->face_count[v] == 0)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, ref->index,
                       "%s: vertex %lld is in no face", which, (long long)ref->index);
    if (boundary_only && !topo->is_boundary[v])
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, ref->index,
                       "%s: vertex %lld is not on the boundary", which, (long long)ref->index);
    *out = v;
    return CM_OK;
}

/* Sum of the 3D corner angles at each vertex (for geodesic turning). */
static double *vertex_angle_sums(const cm_mesh *m)
{
    double *s = calloc((size_t)m->nv, sizeof *s);
    if (!s) return NULL;
    for (int32_t f = 0; f < m->nf; f++) {
        const int32_t *t = m->tri + 3 * (size_t)f;
        for (int i = 0; i < 3; i++) {
            const double *p = m->pos + 3 * (size_t)t[i];
            const double *q = m->pos + 3 * (size_t)t[(i + 1) % 3];
            const double *r = m->pos + 3 * (size_t)t[(i + 2) % 3];
            double a = cm_dist3(q, r), b = cm_dist3(p, r), c = cm_dist3(p, q);
            s[t[i]] += cm_angle_from_lengths(a, b, c);
        }
    }
    return s;
}

/* Automatic rectangle corners: four boundary vertices spread evenly by 3D
 * arc length, starting from a vertex of high geodesic turning, each snapped
 * to an ear within 1/16 of the loop when there is one (an ear is best used
 * as a corner). Candidate starts: the vertex of largest turning and every
 * ear; the start with the best score (spread error plus a penalty per ear
 * left on a side) wins. Deterministic. */
static cm_status choose_rectangle_corners(const cm_mesh *mesh, const cm_topology *topo,
                                          int32_t corners[4], cm_error *err)
{
    int32_t n = topo->n_boundary;
    const int32_t *loop = topo->boundary_loop;
    if (n < 4)
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                       "rectangle: the boundary has %d vertices, at least 4 are needed", (int)n);
    double *s = malloc(((size_t)n + 1) * sizeof *s);
    double *sums = vertex_angle_sums(mesh);
    int32_t *cand = malloc((size_t)n * sizeof *cand);
    if (!s || !sums || !cand) {
        free(s); free(sums); free(cand);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory choosing corners");
    }
    s[0] = 0;
    for (int32_t i = 0; i < n; i++)
        s[i + 1] = s[i] + cm_dist3(mesh->pos + 3 * (size_t)loop[i], mesh->pos + 3 * (size_t)loop[(i + 1) % n]);
    double S = s[n];
    int32_t nc = 0, best_turn = 0;
    for (int32_t i = 0; i < n; i++) {
        if (M_PI - sums[loop[i]] > M_PI - sums[loop[best_turn]]) best_turn = i;
        if (topo->face_count[loop[i]] == 1) cand[nc++] = i;
    }
    int32_t nears = nc;
    cand[nc++] = best_turn;
    double best_score = INFINITY;
    for (int32_t c = 0; c < nc; c++) {
        int32_t pick[4];
        for (int j = 0; j < 4; j++) {
            double target = fmod(s[cand[c]] + j * S / 4, S);
            int32_t bi = -1, be = -1;
            double bd = INFINITY, bde = INFINITY;
            for (int32_t i = 0; i < n; i++) {
                double d = fabs(s[i] - target);
                d = fmin(d, S - d);
                if (d < bd) { bd = d; bi = i; }
                if (topo->face_count[loop[i]] == 1 && d <= S / 16 && d < bde) { bde = d; be = i; }
            }
            pick[j] = be >= 0 ? be : bi;
        }
        int distinct = 1;
        for (int a = 0; a < 4; a++)
            for (int b = a + 1; b < 4; b++)
                if (pick[a] == pick[b]) distinct = 0;
        if (!distinct) continue;
        double spread = 0;
        for (int j = 0; j < 4; j++) {
            double gap = fmod(s[pick[(j + 1) % 4]] - s[pick[j]] + S, S);
            spread = fmax(spread, fabs(gap - S / 4));
        }
        int32_t left = nears;
        for (int j = 0; j < 4; j++)
            if (topo->face_count[loop[pick[j]]] == 1) left--;
        double score = spread / S + 0.05 * left;
        if (score < best_score) {
            best_score = score;
            for (int j = 0; j < 4; j++) corners[j] = loop[pick[j]];
        }
    }
    free(s); free(sums); free(cand);
    if (!isfinite(best_score)) {
        /* Fall back to four consecutive quarter positions by index. */
        for (int j = 0; j < 4; j++) corners[j] = loop[(int64_t)j * n / 4];
    }
    return CM_OK;
}

/* Faces at each vertex, compressed: faces of v are face[start[v]..start[v+1]). */
typedef struct vertex_faces { int32_t *start, *face; } vertex_faces;

static int vertex_faces_build(const cm_mesh *m, vertex_faces *vf)
{
    vf->start = calloc((size_t)m->nv + 1, sizeof *vf->start);
    vf->face = malloc((3 * (size_t)m->nf + 1) * sizeof *vf->face);
    if (!vf->start || !vf->face) return 0;
    for (size_t c = 0; c < 3 * (size_t)m->nf; c++) vf->start[m->tri[c] + 1]++;
    for (int32_t v = 0; v < m->nv; v++) vf->start[v + 1] += vf->start[v];
    int32_t *fill = malloc(((size_t)m->nv + 1) * sizeof *fill);
    if (!fill) return 0;
    memcpy(fill, vf->start, (size_t)m->nv * sizeof *fill);
    for (size_t c = 0; c < 3 * (size_t)m->nf; c++) vf->face[fill[m->tri[c]]++] = (int32_t)(c / 3);
    free(fill);
    return 1;
}

/* Whether boundary loop position i is within `reach` steps of an ear (a
 * boundary vertex with one face). The disk construction removes a
 * boundary vertex with its faces; next to a split ear (bridges.h) that
 * left thin faces along the circle: inspired_mesh's default choice, one
 * step from an ear, gave QC max 73.5 and mean 1.086; twelve other boundary
 * vertices picked at random all gave max 2.9-4.6 and mean 1.052. */
#define EAR_KEEPOUT 3
static int near_ear(const cm_topology *topo, int32_t i, int32_t reach)
{
    int32_t n = topo->n_boundary;
    for (int32_t d = -reach; d <= reach; d++)
        if (topo->face_count[topo->boundary_loop[((i + d) % n + n) % n]] <= 2) return 1;
    return 0;
}

/* Disk: can boundary vertex r be removed with its faces, leaving a disk?
 * Its faces form one fan (the topology has checked that); the fan's inner
 * vertices must be interior vertices, i.e. an edge from r to a boundary
 * vertex must be a boundary edge. */
static int removable(const cm_mesh *m, const cm_topology *topo, const vertex_faces *vf, int32_t r)
{
    if (!topo->is_boundary[r] || topo->face_count[r] >= m->nf) return 0;
    for (int32_t k = vf->start[r]; k < vf->start[r + 1]; k++) {
        int32_t f = vf->face[k];
        const int32_t *t = m->tri + 3 * (size_t)f;
        int at = t[0] == r ? 0 : t[1] == r ? 1 : 2;
        /* halfedge 3f+at runs r -> t[at+1]; halfedge 3f+at+2 runs t[at+2] -> r */
        int32_t x1 = t[(at + 1) % 3], h1 = 3 * f + at;
        int32_t x2 = t[(at + 2) % 3], h2 = 3 * f + (at + 2) % 3;
        if (topo->is_boundary[x1] && topo->twin[h1] >= 0) return 0;
        if (topo->is_boundary[x2] && topo->twin[h2] >= 0) return 0;
    }
    return 1;
}

/* The bridges to split (bridges.h) for the rows already in p, ignoring the
 * faces of removed (-1: none), plus the input halfedge extra (-1: none);
 * the list is increasing, one halfedge per edge. The slack is twice the
 * larger of the QP's margins (angle margin default 1e-3 rad in angles.c):
 * a side that may turn by no more than that cannot hold two positive
 * angles at the bridge's ends. */
static cm_status plan_splits(const cm_mesh *mesh, const cm_topology *topo, const cm_options *opts,
                             int32_t removed, int32_t extra, cm_boundary_plan *p, cm_error *err)
{
    p->bridge_slack = 2 * fmax(1e-3, fmax(opts->angle_margin, opts->theta_margin));
    int32_t *list = NULL, n = 0;
    cm_status st = cm_bridges_find(mesh->tri, topo->twin, mesh->nf, mesh->nv, p->vrow_kind, p->vrow_target,
                                   removed, p->bridge_slack, &list, &n, err);
    if (st != CM_OK) return st;
    if (extra >= 0 && topo->twin[extra] >= 0) {
        int32_t e = extra < topo->twin[extra] ? extra : topo->twin[extra];
        int32_t *l = realloc(list, ((size_t)n + 1) * sizeof *l);
        if (!l) { free(list); return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory"); }
        list = l;
        int32_t i = n;
        while (i > 0 && list[i - 1] > e) { list[i] = list[i - 1]; i--; }
        if (i > 0 && list[i - 1] == e) { /* already there: undo the shift */
            memmove(list + i, list + i + 1, (size_t)(n - i) * sizeof *list);
        } else {
            list[i] = e;
            n++;
        }
    }
    p->splits = list;
    p->n_splits = n;
    p->n_ear_splits = 0;
    for (int32_t k = 0; k < n; k++) {
        int32_t h = list[k], g = topo->twin[h];
        int32_t d = mesh->tri[cm_prev(h)], e = mesh->tri[cm_prev(g)];
        p->n_ear_splits += topo->face_count[d] == 1 || topo->face_count[e] == 1;
    }
    return CM_OK;
}

static cm_status plan_disk(const cm_mesh *mesh, const cm_topology *topo,
                           const cm_options *opts, cm_boundary_plan *p, cm_error *err)
{
    cm_status st;
    int32_t c = -1;
    if (opts->has_center) {
        if ((st = resolve_ref(mesh, topo, &opts->center, 0, "disk centre", &c, err)) != CM_OK)
            return st;
        if (topo->is_boundary[c])
            return cm_fail(err, CM_ERR_BAD_OPTION, 0, c,
                           "disk centre: vertex %d is on the boundary, which maps to the circle",
                           (int)c);
    } else {
        /* the interior vertex nearest the area centroid */
        double cen[3] = {0, 0, 0}, area = 0;
        for (int32_t f = 0; f < mesh->nf; f++) {
            const int32_t *t = mesh->tri + 3 * (size_t)f;
            const double *a = mesh->pos + 3 * (size_t)t[0], *b = mesh->pos + 3 * (size_t)t[1],
                         *q = mesh->pos + 3 * (size_t)t[2];
            double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
            double w[3] = {q[0] - a[0], q[1] - a[1], q[2] - a[2]};
            double cx = u[1] * w[2] - u[2] * w[1], cy = u[2] * w[0] - u[0] * w[2],
                   cz = u[0] * w[1] - u[1] * w[0];
            double A = 0.5 * sqrt(cx * cx + cy * cy + cz * cz);
            for (int k = 0; k < 3; k++) cen[k] += A * (a[k] + b[k] + q[k]) / 3.0;
            area += A;
        }
        for (int k = 0; k < 3; k++) cen[k] /= area;
        double bd = INFINITY;
        for (int32_t v = 0; v < mesh->nv; v++) {
            if (topo->face_count[v] == 0 || topo->is_boundary[v]) continue;
            double d = cm_dist3(mesh->pos + 3 * (size_t)v, cen);
            if (d < bd) { bd = d; c = v; }
        }
    }
    p->center_vertex = c;
    /* removed vertex: removable, most faces, then farthest from the centre
     * (or from vertex 0 of the loop when there is no interior vertex) */
    const double *ref = mesh->pos + 3 * (size_t)(c >= 0 ? c : topo->boundary_loop[0]);
    int32_t r = -1;
    double rd = -1;
    vertex_faces vf = {NULL, NULL};
    if (!vertex_faces_build(mesh, &vf)) {
        free(vf.start); free(vf.face);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    }
    /* The chain of r's neighbours must turn by 2 pi in total (Gauss-Bonnet:
     * the rest of the boundary is straight), so the more faces r has, the
     * more vertices share that turning and the milder the polygon: prefer
     * the removable vertex with the most faces, then the farthest, away
     * from ears and sharp corners (near_ear) unless every one is near one. */
    int32_t rk = 0, nb = topo->n_boundary;
    for (int pass = 0; pass < 2 && r < 0; pass++)
        for (int32_t i = 0; i < nb; i++) {
            int32_t v = topo->boundary_loop[i];
            int32_t k = topo->face_count[v];
            double d = cm_dist3(mesh->pos + 3 * (size_t)v, ref);
            if (pass == 0 && near_ear(topo, i, EAR_KEEPOUT)) continue;
            if ((k > rk || (k == rk && d > rd)) && removable(mesh, topo, &vf, v)) { rk = k; rd = d; r = v; }
        }
    free(vf.start);
    free(vf.face);
    if (r < 0)
        return cm_fail(err, CM_ERR_INFEASIBLE, 0, -1,
                       "disk: no boundary vertex can be removed with its faces leaving a disk "
                       "(every boundary vertex has an interior edge to another boundary vertex)");
    p->removed_vertex = r;
    /* rows */
    uint8_t *nbr = calloc((size_t)mesh->nv, 1);
    if (!nbr) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    int32_t chord = -1; /* r's one face (r, x, y): the halfedge y -> x of the other face */
    for (int32_t f = 0; f < mesh->nf; f++) {
        const int32_t *t = mesh->tri + 3 * (size_t)f;
        if (t[0] != r && t[1] != r && t[2] != r) continue;
        for (int i = 0; i < 3; i++)
            if (t[i] != r) nbr[t[i]] = 1;
        int at = t[0] == r ? 0 : t[1] == r ? 1 : 2;
        chord = topo->twin[3 * f + (at + 1) % 3];
    }
    p->vrow_kind[r] = CM_VROW_NONE;
    for (int32_t v = 0; v < mesh->nv; v++) {
        if (v == r || topo->face_count[v] == 0) continue;
        if (nbr[v]) {
            p->vrow_kind[v] = CM_VROW_AT_MOST;
            p->vrow_target[v] = M_PI;
        } else if (topo->is_boundary[v]) {
            p->vrow_kind[v] = CM_VROW_EQUAL;
            p->vrow_target[v] = M_PI;
            p->keep_two[v] = 1;
        }
    }
    free(nbr);
    /* With one face, r's neighbours x, y are both on the line of the rest
     * of the boundary and the new boundary is the single edge x-y along the
     * same line: the whole polygon is degenerate. Splitting x-y gives the
     * new boundary a free vertex (the edge is interior in the input: its
     * other face survives, or r would not be removable). */
    if (topo->face_count[r] != 1) chord = -1;
    return plan_splits(mesh, topo, opts, r, chord, p, err);
}

cm_status cm_boundary_plan_create(const cm_mesh *mesh, const cm_topology *topo,
                                  const cm_options *opts,
                                  cm_boundary_plan **out, cm_error *err)
{
    *out = NULL;
    cm_status st = CM_OK;
    cm_boundary_plan *p = calloc(1, sizeof *p);
    if (!p) return cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
    int32_t nv = mesh->nv;
    p->kind = opts->boundary;
    p->nv = nv;
    p->removed_vertex = p->center_vertex = -1;
    for (int j = 0; j < 4; j++) p->corners[j] = -1;
    p->vrow_kind = calloc((size_t)nv, 1);
    p->vrow_target = calloc((size_t)nv, sizeof *p->vrow_target);
    p->keep_two = calloc((size_t)nv, 1);
    double *kappa = calloc((size_t)nv, sizeof *kappa);
    uint8_t *is_corner = calloc((size_t)nv, 1);
    if (!p->vrow_kind || !p->vrow_target || !p->keep_two || !kappa || !is_corner) {
        st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "out of memory");
        goto done;
    }
    for (int32_t v = 0; v < nv; v++) {
        if (topo->face_count[v] == 0) continue;
        p->vrow_kind[v] = CM_VROW_EQUAL;
        p->vrow_target[v] = 2 * M_PI;
    }
    switch (opts->boundary) {
    case CM_BOUNDARY_NATURAL:
        if (opts->corner_count)
            { st = cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "natural boundary takes no corners"); goto done; }
        for (int32_t i = 0; i < topo->n_boundary; i++) {
            int32_t v = topo->boundary_loop[i];
            p->vrow_kind[v] = CM_VROW_AT_MOST;
            p->vrow_target[v] = 2 * M_PI;
        }
        break;
    case CM_BOUNDARY_DISK:
        if (opts->corner_count)
            { st = cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "disk boundary takes no corners (use the centre)"); goto done; }
        st = plan_disk(mesh, topo, opts, p, err);
        goto done;
    case CM_BOUNDARY_CURVATURE:
    case CM_BOUNDARY_POLYGON:
    case CM_BOUNDARY_RECTANGLE: {
        int is_poly = opts->boundary == CM_BOUNDARY_POLYGON;
        int is_rect = opts->boundary == CM_BOUNDARY_RECTANGLE;
        if (is_poly && opts->corner_count == 0)
            { st = cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "polygon boundary needs corners (vertex:turning-degrees)"); goto done; }
        if (is_rect && opts->corner_count != 0 && opts->corner_count != 4)
            { st = cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "rectangle takes 4 corners or none (automatic), got %zu", opts->corner_count); goto done; }
        if (is_rect && opts->corner_count == 0) {
            if ((st = choose_rectangle_corners(mesh, topo, p->corners, err)) != CM_OK) goto done;
            for (int j = 0; j < 4; j++) { kappa[p->corners[j]] = M_PI / 2; is_corner[p->corners[j]] = 1; }
        } else {
            for (size_t j = 0; j < opts->corner_count; j++) {
                char which[48];
                snprintf(which, sizeof which, "corner %zu", j + 1);
                int32_t v;
                if ((st = resolve_ref(mesh, topo, &opts->corners[j].vertex, 1, which, &v, err)) != CM_OK) goto done;
                if (is_corner[v])
                    { st = cm_fail(err, CM_ERR_BAD_OPTION, 0, v, "%s: vertex %d is given twice", which, (int)v); goto done; }
                double val = opts->corners[j].value;
                if (!isfinite(val))
                    { st = cm_fail(err, CM_ERR_BAD_OPTION, 0, v, "%s: value is not finite", which); goto done; }
                is_corner[v] = 1;
                kappa[v] = is_rect ? M_PI / 2 : is_poly ? val * M_PI / 180.0 : val;
                if (is_rect && j < 4) p->corners[j] = v;
            }
        }
        double sum = 0;
        for (int32_t i = 0; i < topo->n_boundary; i++) sum += kappa[topo->boundary_loop[i]];
        p->kappa_sum = sum;
        if (fabs(sum - 2 * M_PI) > 1e-9) {
            if (is_poly)
                st = cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                             "polygon: the turning angles sum to %.10g degrees; they must sum to 360",
                             sum * 180.0 / M_PI);
            else
                st = cm_fail(err, CM_ERR_BAD_OPTION, 0, -1,
                             "curvature: the boundary curvatures sum to %.12g rad; they must sum to 2 pi (%.12g)",
                             sum, 2 * M_PI);
            goto done;
        }
        for (int32_t i = 0; i < topo->n_boundary; i++) {
            int32_t v = topo->boundary_loop[i];
            double target = M_PI - kappa[v];
            int32_t k = topo->face_count[v];
            if (k == 1 && kappa[v] <= 0 && is_rect) {
                /* an ear on a side: its opposite edge is a bridge, split below */
            } else if (k == 1 && kappa[v] <= 0) {
                st = cm_fail(err, CM_ERR_INFEASIBLE, 0, v,
                             "vertex %d is an ear (a boundary vertex with one triangle) on a straight "
                             "or reflex part of the boundary: its one angle would have to be %.6g degrees; "
                             "make it a corner with a positive turning angle", (int)v, target * 180 / M_PI);
                goto done;
            } else if (target <= 0 || target >= k * M_PI) {
                st = cm_fail(err, CM_ERR_INFEASIBLE, 0, v,
                             "vertex %d: turning %.6g degrees needs an angle sum of %.6g degrees, "
                             "impossible with its %d triangles", (int)v, kappa[v] * 180 / M_PI,
                             target * 180 / M_PI, (int)k);
                goto done;
            }
            p->vrow_kind[v] = CM_VROW_EQUAL;
            p->vrow_target[v] = target;
            if (kappa[v] <= 0) p->keep_two[v] = 1;
        }
        st = plan_splits(mesh, topo, opts, -1, -1, p, err);
        break;
    }
    default:
        st = cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "unknown boundary kind %d", (int)opts->boundary);
        goto done;
    }
done:
    free(kappa);
    free(is_corner);
    if (st != CM_OK) { cm_boundary_plan_free(p); return st; }
    *out = p;
    return CM_OK;
}
