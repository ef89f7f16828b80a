/* test_spec.c - tests of api/spec.c: the boundary spec parser, its
 * canonical form and its schema. */
#include "spec.h"
#include "circlemap_gltf.h"
#include "testlib.h"
#include <math.h>
#include <string.h>

/* Parse a NUL-terminated text; NULL on error (err filled). */
static cm_spec *parse(const char *text, cm_error *err)
{
    cm_spec *s = (cm_spec *)1;
    cm_status st = cm_spec_parse(text, strlen(text), &s, err);
    if (st != CM_OK) {
        CHECK(s == NULL);
        return NULL;
    }
    CHECK(s != NULL);
    return s;
}

/* The text must fail with status and a message starting with "prefix". */
static void expect_error(const char *text, cm_status status, const char *prefix, int line)
{
    cm_error err;
    cm_spec *s = parse(text, &err);
    cm_test_checks++;
    if (s || err.status != status || strncmp(err.message, prefix, strlen(prefix)) != 0) {
        cm_test_failures++;
        fprintf(stderr, "%s:%d: spec %s: expected %s \"%s...\", got %s \"%s\"\n", __FILE__, line, text,
                cm_status_name(status), prefix, s ? "ok" : cm_status_name(err.status),
                s ? "" : err.message);
    }
    cm_spec_free(s);
}
#define EXPECT_ERROR(text, status, prefix) expect_error(text, status, prefix, __LINE__)

/* canonical text of a parsed spec; "" on error */
static char *canon(const char *text)
{
    cm_error err;
    cm_spec *s = parse(text, &err);
    if (!s) { fprintf(stderr, "unexpected error: %s\n", err.message); return NULL; }
    char *t = cm_spec_canonical_text(s);
    cm_spec_free(s);
    return t;
}

static void test_defaults(void)
{
    const char *texts[] = {"", "{}", "  \n\t{ }\r\n", " \n "};
    for (size_t i = 0; i < sizeof texts / sizeof texts[0]; i++) {
        cm_error err;
        cm_spec *s = parse(texts[i], &err);
        CHECK(s != NULL);
        if (!s) continue;
        CHECK_EQ_INT(s->options.boundary, CM_BOUNDARY_NATURAL);
        CHECK_EQ_INT(s->options.corner_count, 0);
        CHECK(s->options.corners == NULL);
        CHECK_EQ_INT(s->options.has_center, 0);
        CHECK_EQ_INT(s->options.triangulation, CM_TRIANGULATION_INTRINSIC_DELAUNAY);
        CHECK_EQ_INT(s->options.normalize, 0);
        CHECK_EQ_INT(s->weld, -1);
        CHECK_EQ_INT(s->has_primitive, 0);
        CHECK_EQ_INT(s->output[0], 0);
        CHECK_EQ_INT(s->options.keep_folded, 0);
        CHECK_EQ_INT(s->options.unweighted_angles, 0);
        CHECK(s->options.angle_margin == 0 && s->options.theta_margin == 0);
        char *t = cm_spec_canonical_text(s);
        CHECK_EQ_INT(s->options.interior, CM_INTERIOR_AUTO);
        CHECK(t && !strcmp(t, "{\"boundary\":\"natural\",\"interior\":\"auto\",\"normalize\":false,"
                              "\"triangulation\":\"intrinsic\"}"));
        free(t);
        cm_spec_free(s);
    }
    /* the length is what counts, not a NUL: "{}" followed by garbage */
    cm_spec *s = NULL;
    cm_error err;
    CHECK_EQ_INT(cm_spec_parse("{}xyz", 2, &s, &err), CM_OK);
    cm_spec_free(s);
    CHECK_EQ_INT(cm_spec_parse("{\"boundary\": \"disk\"}", 0, &s, &err), CM_OK);
    CHECK(s && s->options.boundary == CM_BOUNDARY_NATURAL);
    cm_spec_free(s);
    cm_spec_free(NULL);
}

static void test_polygon(void)
{
    cm_error err;
    cm_spec *s = parse("{\"boundary\": \"polygon\", \"corners\": ["
                       "{\"vertex\": 12, \"turning\": 90}, {\"point\": [0.1, -0.2, 3], \"turning\": 90},"
                       "{\"vertex\": 3, \"turning\": 135.5}, {\"vertex\": 7.0, \"turning\": 44.5}],"
                       "\"triangulation\": \"input\", \"normalize\": true, \"weld\": false,"
                       "\"output\": \"obj\"}", &err);
    CHECK(s != NULL);
    if (!s) { fprintf(stderr, "%s\n", err.message); return; }
    CHECK_EQ_INT(s->options.boundary, CM_BOUNDARY_POLYGON);
    CHECK_EQ_INT(s->options.corner_count, 4);
    CHECK(s->options.corners == s->corners);
    CHECK_EQ_INT(s->corners[0].vertex.by_point, 0);
    CHECK_EQ_INT(s->corners[0].vertex.index, 12);
    CHECK_NEAR(s->corners[0].value, 90, 0);
    CHECK(s->corners[1].vertex.by_point != 0);
    CHECK_NEAR(s->corners[1].vertex.point[0], 0.1, 0);
    CHECK_NEAR(s->corners[1].vertex.point[1], -0.2, 0);
    CHECK_NEAR(s->corners[1].vertex.point[2], 3, 0);
    CHECK_NEAR(s->corners[2].value, 135.5, 0);
    CHECK_EQ_INT(s->corners[3].vertex.index, 7); /* 7.0 is an integer, as in JSON Schema */
    CHECK_EQ_INT(s->options.triangulation, CM_TRIANGULATION_INPUT);
    CHECK_EQ_INT(s->options.normalize, 1);
    CHECK_EQ_INT(s->weld, 0);
    CHECK(!strcmp(s->output, "obj"));
    char *t = cm_spec_canonical_text(s);
    CHECK(t && !strcmp(t, "{\"boundary\":\"polygon\",\"corners\":[{\"turning\":90.0,\"vertex\":12},"
                          "{\"point\":[0.10000000000000001,-0.20000000000000001,3.0],\"turning\":90.0},"
                          "{\"turning\":135.5,\"vertex\":3},{\"turning\":44.5,\"vertex\":7}],"
                          "\"interior\":\"auto\",\"normalize\":true,\"output\":\"obj\",\"triangulation\":\"input\",\"weld\":false}"));
    if (t) fprintf(stderr, "canonical: %s\n", t);
    free(t);
    cm_spec_free(s);
}

static void test_curvature_rectangle_disk(void)
{
    cm_error err;
    char text[256];
    /* curvature: the kappas go into corners[].value, radians */
    snprintf(text, sizeof text, "{\"boundary\":\"curvature\",\"kappa\":[{\"vertex\":0,\"value\":%.17g},"
             "{\"vertex\":5,\"value\":%.17g},{\"point\":[1,2,3],\"value\":%.17g}]}",
             M_PI / 2, M_PI, M_PI / 2);
    /* pi is outside (-pi, pi): refused at the value's path */
    EXPECT_ERROR(text, CM_ERR_BAD_OPTION, "$.kappa[1].value: ");
    snprintf(text, sizeof text, "{\"boundary\":\"curvature\",\"kappa\":[{\"vertex\":0,\"value\":%.17g},"
             "{\"vertex\":5,\"value\":%.17g},{\"point\":[1,2,3],\"value\":%.17g}]}",
             M_PI / 2, M_PI * 0.75, M_PI * 0.75);
    cm_spec *s = parse(text, &err);
    CHECK(s != NULL);
    if (s) {
        CHECK_EQ_INT(s->options.boundary, CM_BOUNDARY_CURVATURE);
        CHECK_EQ_INT(s->options.corner_count, 3);
        CHECK_NEAR(s->corners[1].value, M_PI * 0.75, 0);
        CHECK_EQ_INT(s->corners[1].vertex.index, 5);
        CHECK(s->corners[2].vertex.by_point);
        json_t *j = cm_spec_to_json(s);
        CHECK(json_is_array(json_object_get(j, "kappa")));
        CHECK(json_object_get(j, "corners") == NULL);
        json_decref(j);
        cm_spec_free(s);
    } else {
        fprintf(stderr, "%s\n", err.message);
    }

    /* rectangle: automatic, or four corners whose turning may be given as 90 */
    s = parse("{\"boundary\":\"rectangle\"}", &err);
    CHECK(s && s->options.boundary == CM_BOUNDARY_RECTANGLE && s->options.corner_count == 0);
    cm_spec_free(s);
    s = parse("{\"boundary\":\"rectangle\",\"corners\":[]}", &err);
    CHECK(s && s->options.corner_count == 0);
    cm_spec_free(s);
    s = parse("{\"boundary\":\"rectangle\",\"corners\":[{\"vertex\":1},{\"vertex\":2,\"turning\":90},"
              "{\"vertex\":3},{\"point\":[0,0,0]}]}", &err);
    CHECK(s && s->options.corner_count == 4);
    if (s) {
        CHECK_NEAR(s->corners[0].value, 90, 0);
        CHECK_NEAR(s->corners[3].value, 90, 0);
        char *t = cm_spec_canonical_text(s);
        CHECK(t && strstr(t, "{\"turning\":90.0,\"vertex\":1}") != NULL);
        free(t);
    }
    cm_spec_free(s);

    /* disk: centre by vertex or point, or automatic */
    s = parse("{\"boundary\":\"disk\",\"center\":{\"vertex\":5}}", &err);
    CHECK(s && s->options.boundary == CM_BOUNDARY_DISK && s->options.has_center &&
          !s->options.center.by_point && s->options.center.index == 5);
    cm_spec_free(s);
    s = parse("{\"boundary\":\"disk\",\"center\":{\"point\":[0.5,0.25,-1e-3]}}", &err);
    CHECK(s && s->options.has_center && s->options.center.by_point &&
          s->options.center.point[2] == -1e-3);
    cm_spec_free(s);
    s = parse("{\"boundary\":\"disk\"}", &err);
    CHECK(s && !s->options.has_center);
    cm_spec_free(s);

    /* glTF selection */
    s = parse("{\"gltf\":{\"mesh\":2,\"primitive\":1},\"weld\":true,\"output\":\"glb\"}", &err);
    CHECK(s && s->has_primitive && s->mesh_index == 2 && s->primitive_index == 1 && s->weld == 1 &&
          !strcmp(s->output, "glb"));
    cm_spec_free(s);
    s = parse("{\"gltf\":{\"mesh\":3}}", &err);
    CHECK(s && s->has_primitive && s->mesh_index == 3 && s->primitive_index == 0);
    cm_spec_free(s);
}

/* Two spellings of the same spec have the same canonical text, and the
 * canonical text parses back to itself. */
static void test_canonical(void)
{
    const char *pairs[][2] = {
        {"{\"normalize\":false,\"boundary\":\"natural\"}", "{}"},
        {"{\"boundary\":\"rectangle\",\"corners\":[{\"vertex\":1},{\"vertex\":2},{\"vertex\":3},{\"vertex\":4}]}",
         "{\"corners\":[{\"turning\":90,\"vertex\":1},{\"vertex\":2},{\"vertex\":3},{\"vertex\":4.0}],"
         "\"boundary\":\"rectangle\",\"triangulation\":\"intrinsic\"}"},
        {"{\"boundary\":\"rectangle\",\"corners\":[]}", "{\"boundary\":\"rectangle\"}"},
        {"{\"output\":\"gltf\",\"gltf\":{\"primitive\":0,\"mesh\":1}}", "{\"gltf\":{\"mesh\":1},\"output\":\"gltf\"}"},
        {"{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":1,\"turning\":120},{\"vertex\":2,\"turning\":120},"
         "{\"turning\":120,\"vertex\":3}]}",
         "{\"corners\":[{\"turning\":1.2e2,\"vertex\":1},{\"vertex\":2,\"turning\":120.0},"
         "{\"vertex\":3,\"turning\":120}],\"boundary\":\"polygon\"}"},
    };
    for (size_t i = 0; i < sizeof pairs / sizeof pairs[0]; i++) {
        char *a = canon(pairs[i][0]), *b = canon(pairs[i][1]);
        CHECK(a && b && !strcmp(a, b));
        if (a && b && strcmp(a, b)) fprintf(stderr, "  %s\n  %s\n", a, b);
        char *c = a ? canon(a) : NULL;
        CHECK(c && !strcmp(a, c));
        free(a); free(b); free(c);
    }
    char *x = canon("{\"boundary\":\"disk\"}"), *y = canon("{\"boundary\":\"disk\",\"center\":{\"vertex\":0}}");
    CHECK(x && y && strcmp(x, y) != 0); /* automatic centre differs from vertex 0 */
    free(x); free(y);
}

/* keep_folded and solver (the CLI's --keep-folded, --unweighted,
 * --angle-margin, --theta-margin): into cm_options, and into the canonical
 * text only when not the default. */
static void test_solver(void)
{
    cm_error err;
    cm_spec *s = parse("{\"boundary\":\"disk\",\"keep_folded\":true,"
                       "\"solver\":{\"unweighted\":true,\"angle_margin\":0.002,\"theta_margin\":5e-5}}", &err);
    CHECK(s != NULL);
    if (!s) { fprintf(stderr, "%s\n", err.message); return; }
    CHECK_EQ_INT(s->options.boundary, CM_BOUNDARY_DISK);
    CHECK_EQ_INT(s->options.keep_folded, 1);
    CHECK_EQ_INT(s->options.unweighted_angles, 1);
    CHECK(s->options.angle_margin == 0.002);
    CHECK(s->options.theta_margin == 5e-5);
    char *t = cm_spec_canonical_text(s);
    CHECK(t && !strcmp(t, "{\"boundary\":\"disk\",\"interior\":\"auto\",\"keep_folded\":true,\"normalize\":false,"
                          "\"solver\":{\"angle_margin\":0.002,\"theta_margin\":5.0000000000000002e-5,"
                          "\"unweighted\":true},\"triangulation\":\"intrinsic\"}"));
    if (t) fprintf(stderr, "canonical: %s\n", t);
    /* the canonical text parses back to the same options */
    cm_spec *s2 = t ? parse(t, &err) : NULL;
    CHECK(s2 && s2->options.keep_folded == 1 && s2->options.unweighted_angles == 1 &&
          s2->options.angle_margin == 0.002 && s2->options.theta_margin == 5e-5);
    cm_spec_free(s2);
    free(t);
    cm_spec_free(s);

    /* one member at a time; the others stay at their defaults */
    s = parse("{\"solver\":{\"theta_margin\":0.01}}", &err);
    CHECK(s && s->options.theta_margin == 0.01 && s->options.angle_margin == 0 &&
          !s->options.unweighted_angles && !s->options.keep_folded);
    cm_spec_free(s);
    s = parse("{\"solver\":{\"unweighted\":false,\"angle_margin\":0.5}}", &err); /* 0.5 < pi/6 */
    CHECK(s && s->options.angle_margin == 0.5 && !s->options.unweighted_angles);
    cm_spec_free(s);

    /* defaults spelt out mean the same as nothing; each choice differs */
    const char *same[] = {"{\"keep_folded\":false}", "{\"solver\":{}}", "{\"solver\":{\"unweighted\":false}}",
                          "{\"keep_folded\":false,\"solver\":{\"unweighted\":false}}"};
    char *none = canon("{}");
    for (size_t i = 0; i < sizeof same / sizeof same[0]; i++) {
        char *a = canon(same[i]);
        CHECK(a && none && !strcmp(a, none));
        free(a);
    }
    const char *differ[] = {"{\"keep_folded\":true}", "{\"solver\":{\"unweighted\":true}}",
                            "{\"solver\":{\"angle_margin\":0.001}}", "{\"solver\":{\"theta_margin\":0.001}}",
                            "{\"solver\":{\"angle_margin\":0.0011}}"};
    char *seen[sizeof differ / sizeof differ[0]];
    for (size_t i = 0; i < sizeof differ / sizeof differ[0]; i++) {
        seen[i] = canon(differ[i]);
        CHECK(seen[i] && none && strcmp(seen[i], none) != 0);
        for (size_t k = 0; k < i; k++) CHECK(seen[i] && seen[k] && strcmp(seen[i], seen[k]) != 0);
        char *back = seen[i] ? canon(seen[i]) : NULL;
        CHECK(back && !strcmp(back, seen[i]));
        free(back);
    }
    for (size_t i = 0; i < sizeof differ / sizeof differ[0]; i++) free(seen[i]);
    free(none);
    /* member order inside "solver" does not matter */
    char *a = canon("{\"solver\":{\"theta_margin\":0.01,\"unweighted\":true}}");
    char *b = canon("{\"solver\":{\"unweighted\":true,\"theta_margin\":1e-2}}");
    CHECK(a && b && !strcmp(a, b));
    free(a); free(b);

    /* wrong types and unknown members, at their paths */
    EXPECT_ERROR("{\"keep_folded\": 1}", CM_ERR_BAD_OPTION, "$.keep_folded: expected true or false, got an integer");
    EXPECT_ERROR("{\"keep_folded\": \"true\"}", CM_ERR_BAD_OPTION, "$.keep_folded: expected true or false, got a string");
    EXPECT_ERROR("{\"solver\": true}", CM_ERR_BAD_OPTION, "$.solver: expected an object");
    EXPECT_ERROR("{\"solver\": []}", CM_ERR_BAD_OPTION, "$.solver: expected an object");
    EXPECT_ERROR("{\"solver\": {\"unweighted\": 1}}", CM_ERR_BAD_OPTION,
                 "$.solver.unweighted: expected true or false, got an integer");
    EXPECT_ERROR("{\"solver\": {\"angle_margin\": \"1e-3\"}}", CM_ERR_BAD_OPTION,
                 "$.solver.angle_margin: expected a number, got a string");
    EXPECT_ERROR("{\"solver\": {\"theta_margin\": null}}", CM_ERR_BAD_OPTION,
                 "$.solver.theta_margin: expected a number, got null");
    EXPECT_ERROR("{\"solver\": {\"margin\": 0.1}}", CM_ERR_BAD_OPTION,
                 "$.solver.margin: unknown field (expected unweighted, angle_margin, theta_margin)");
    EXPECT_ERROR("{\"solver\": {\"unweighted\": true, \"keep_folded\": true}}", CM_ERR_BAD_OPTION,
                 "$.solver.keep_folded: unknown field");
    EXPECT_ERROR("{\"unweighted\": true}", CM_ERR_BAD_OPTION, "$.unweighted: unknown field");
    EXPECT_ERROR("{\"angle_margin\": 0.001}", CM_ERR_BAD_OPTION, "$.angle_margin: unknown field");
    EXPECT_ERROR("{\"solver\": {\"unweighted\": true, \"unweighted\": false}}", CM_ERR_PARSE,
                 "$.solver.unweighted: malformed JSON");
    /* out-of-range margins: the ranges core/solve/angles.c accepts, (0, pi/6) and (0, pi/2) */
    char text[160];
    const char *bad_angle[] = {"0", "-1e-3", "0.0", "-0.0", "2", "1e300"};
    for (size_t i = 0; i < sizeof bad_angle / sizeof bad_angle[0]; i++) {
        snprintf(text, sizeof text, "{\"solver\":{\"angle_margin\":%s}}", bad_angle[i]);
        EXPECT_ERROR(text, CM_ERR_BAD_OPTION, "$.solver.angle_margin: margin ");
        snprintf(text, sizeof text, "{\"solver\":{\"theta_margin\":%s}}", bad_angle[i]);
        EXPECT_ERROR(text, CM_ERR_BAD_OPTION, "$.solver.theta_margin: margin ");
    }
    snprintf(text, sizeof text, "{\"solver\":{\"angle_margin\":%.17g}}", M_PI / 6);
    EXPECT_ERROR(text, CM_ERR_BAD_OPTION, "$.solver.angle_margin: margin ");
    snprintf(text, sizeof text, "{\"solver\":{\"angle_margin\":%.17g}}", nextafter(M_PI / 6, 0));
    s = parse(text, &err);
    CHECK(s && s->options.angle_margin == nextafter(M_PI / 6, 0));
    cm_spec_free(s);
    /* pi/6 < 0.6 < pi/2: a theta margin, not an angle margin */
    EXPECT_ERROR("{\"solver\":{\"angle_margin\":0.6}}", CM_ERR_BAD_OPTION,
                 "$.solver.angle_margin: margin 0.59999999999999998 is not in (0, pi/6) radians");
    s = parse("{\"solver\":{\"theta_margin\":0.6}}", &err);
    CHECK(s && s->options.theta_margin == 0.6);
    cm_spec_free(s);
    snprintf(text, sizeof text, "{\"solver\":{\"theta_margin\":%.17g}}", M_PI / 2);
    EXPECT_ERROR(text, CM_ERR_BAD_OPTION, "$.solver.theta_margin: margin ");
    /* the first offending member in document order, inside solver too */
    EXPECT_ERROR("{\"solver\":{\"theta_margin\":2,\"angle_margin\":-1}}", CM_ERR_BAD_OPTION,
                 "$.solver.theta_margin: ");
    /* err->index is -1 outside the lists */
    CHECK(parse("{\"solver\":{\"angle_margin\":-1}}", &err) == NULL);
    CHECK_EQ_INT(err.index, -1);
}

/* charts, chart_bounds, atlas (the CLI's --charts, --max-qc-mean, --max-qc,
 * --min-area, --resolution, --padding): into cm_atlas_options, whose map
 * is the one-chart options; in the canonical text only when not the
 * default. */
static void test_charts(void)
{
    cm_error err;
    cm_spec *s = parse("{\"charts\":\"auto\",\"chart_bounds\":{\"qc_mean\":1.1,\"qc_p99\":1.5,"
                       "\"area_log2_p1\":-3},\"atlas\":{\"resolution\":2048,\"padding\":4.5},"
                       "\"normalize\":true}", &err);
    CHECK(s != NULL);
    if (!s) { fprintf(stderr, "%s\n", err.message); return; }
    CHECK_EQ_INT(s->atlas.charts, CM_CHARTS_AUTO);
    CHECK(s->atlas.max_qc_mean == 1.1 && s->atlas.max_qc_p99 == 1.5 && s->atlas.min_area_log2 == -3);
    CHECK_EQ_INT(s->atlas.resolution, 2048);
    CHECK(s->atlas.padding == 4.5);
    CHECK_EQ_INT(s->atlas.max_charts, 0); /* not a spec member: the library's default */
    /* options is atlas.map: one storage */
    CHECK((void *)&s->options == (void *)&s->atlas.map);
    CHECK_EQ_INT(s->atlas.map.normalize, 1);
    CHECK_EQ_INT(s->atlas.map.boundary, CM_BOUNDARY_NATURAL);
    char *t = cm_spec_canonical_text(s);
    CHECK(t && !strcmp(t, "{\"atlas\":{\"padding\":4.5,\"resolution\":2048},\"boundary\":\"natural\","
                          "\"chart_bounds\":{\"area_log2_p1\":-3.0,\"qc_mean\":1.1000000000000001,"
                          "\"qc_p99\":1.5},\"interior\":\"auto\",\"normalize\":true,"
                          "\"triangulation\":\"intrinsic\"}"));
    if (t) fprintf(stderr, "canonical: %s\n", t);
    cm_spec *s2 = t ? parse(t, &err) : NULL;
    CHECK(s2 && s2->atlas.max_qc_mean == 1.1 && s2->atlas.max_qc_p99 == 1.5 && s2->atlas.min_area_log2 == -3 &&
          s2->atlas.resolution == 2048 && s2->atlas.padding == 4.5 && s2->atlas.charts == CM_CHARTS_AUTO);
    char *t2 = s2 ? cm_spec_canonical_text(s2) : NULL;
    CHECK(t && t2 && !strcmp(t, t2));
    free(t2);
    cm_spec_free(s2);
    free(t);
    cm_spec_free(s);

    /* single, with and without a prescribed boundary */
    s = parse("{\"charts\":\"single\"}", &err);
    CHECK(s && s->atlas.charts == CM_CHARTS_SINGLE && s->options.boundary == CM_BOUNDARY_NATURAL);
    cm_spec_free(s);
    s = parse("{\"boundary\":\"disk\",\"charts\":\"single\",\"center\":{\"vertex\":2}}", &err);
    CHECK(s && s->atlas.charts == CM_CHARTS_SINGLE && s->atlas.map.boundary == CM_BOUNDARY_DISK &&
          s->atlas.map.has_center && s->atlas.map.center.index == 2);
    cm_spec_free(s);
    /* the bounds at their edges: 1 is a QC bound that can be asked for,
     * any negative area bound too; the atlas's ranges are inclusive */
    s = parse("{\"chart_bounds\":{\"qc_mean\":1,\"qc_p99\":1.0,\"area_log2_p1\":-1e9},"
              "\"atlas\":{\"resolution\":16,\"padding\":1e6}}", &err);
    CHECK(s && s->atlas.max_qc_mean == 1 && s->atlas.max_qc_p99 == 1 && s->atlas.min_area_log2 == -1e9 &&
          s->atlas.resolution == 16 && s->atlas.padding == 1e6);
    cm_spec_free(s);
    s = parse("{\"atlas\":{\"resolution\":8192.0,\"padding\":1e-9}}", &err);
    CHECK(s && s->atlas.resolution == 8192 && s->atlas.padding == 1e-9);
    cm_spec_free(s);
    s = parse("{\"atlas\":{\"rotation\":\"quarter\",\"texel_density\":250.5,\"max_pages\":3}}", &err);
    CHECK(s && s->atlas.rotation == CM_ATLAS_ROTATE_QUARTER && s->atlas.texel_density == 250.5 &&
          s->atlas.max_pages == 3);
    if (s) {
        char *c = cm_spec_canonical_text(s);
        CHECK(c && strstr(c, "\"max_pages\":3") && strstr(c, "\"rotation\":\"quarter\"") &&
              strstr(c, "\"texel_density\":250.5"));
        free(c);
    }
    cm_spec_free(s);
    s = parse("{\"atlas\":{\"rotation\":\"none\"}}", &err);
    CHECK(s && s->atlas.rotation == CM_ATLAS_ROTATE_NONE);
    cm_spec_free(s);

    /* defaults spelt out mean the same as nothing; each choice differs */
    const char *same[] = {"{\"charts\":\"auto\"}", "{\"chart_bounds\":{}}", "{\"atlas\":{}}",
                          "{\"charts\":\"auto\",\"chart_bounds\":{},\"atlas\":{}}"};
    char *none = canon("{}");
    for (size_t i = 0; i < sizeof same / sizeof same[0]; i++) {
        char *a = canon(same[i]);
        CHECK(a && none && !strcmp(a, none));
        free(a);
    }
    const char *differ[] = {"{\"charts\":\"single\"}", "{\"chart_bounds\":{\"qc_mean\":1.05}}",
                            "{\"chart_bounds\":{\"qc_p99\":1.05}}", "{\"chart_bounds\":{\"area_log2_p1\":-2}}",
                            "{\"atlas\":{\"resolution\":1024}}", "{\"atlas\":{\"padding\":2}}",
                            "{\"atlas\":{\"padding\":2,\"resolution\":1024}}",
                            "{\"charts\":\"single\",\"boundary\":\"rectangle\"}"};
    char *seen[sizeof differ / sizeof differ[0]];
    for (size_t i = 0; i < sizeof differ / sizeof differ[0]; i++) {
        seen[i] = canon(differ[i]);
        CHECK(seen[i] && none && strcmp(seen[i], none) != 0);
        for (size_t k = 0; k < i; k++) CHECK(seen[i] && seen[k] && strcmp(seen[i], seen[k]) != 0);
        char *back = seen[i] ? canon(seen[i]) : NULL;
        CHECK(back && !strcmp(back, seen[i]));
        free(back);
    }
    for (size_t i = 0; i < sizeof differ / sizeof differ[0]; i++) free(seen[i]);
    free(none);
    /* member order and number spelling do not matter */
    char *a = canon("{\"atlas\":{\"resolution\":512,\"padding\":3},\"chart_bounds\":{\"qc_p99\":2,\"qc_mean\":1.2}}");
    char *b = canon("{\"chart_bounds\":{\"qc_mean\":1.2,\"qc_p99\":2.0},\"atlas\":{\"padding\":3.0,\"resolution\":5.12e2}}");
    CHECK(a && b && !strcmp(a, b));
    free(a); free(b);

    /* wrong types, values out of range, unknown members: at their paths */
    EXPECT_ERROR("{\"charts\": \"many\"}", CM_ERR_BAD_OPTION, "$.charts: expected one of auto, single, got \"many\"");
    EXPECT_ERROR("{\"charts\": 1}", CM_ERR_BAD_OPTION, "$.charts: expected one of auto, single, got an integer");
    EXPECT_ERROR("{\"charts\": null}", CM_ERR_BAD_OPTION, "$.charts: expected one of auto, single, got null");
    EXPECT_ERROR("{\"chart_bounds\": []}", CM_ERR_BAD_OPTION, "$.chart_bounds: expected an object");
    EXPECT_ERROR("{\"chart_bounds\": 1.3}", CM_ERR_BAD_OPTION, "$.chart_bounds: expected an object");
    EXPECT_ERROR("{\"chart_bounds\": {\"qc_mean\": 0.99}}", CM_ERR_BAD_OPTION,
                 "$.chart_bounds.qc_mean: bound 0.98999999999999999 is below 1");
    EXPECT_ERROR("{\"chart_bounds\": {\"qc_p99\": 0}}", CM_ERR_BAD_OPTION, "$.chart_bounds.qc_p99: bound 0 is below 1");
    EXPECT_ERROR("{\"chart_bounds\": {\"qc_p99\": -1.5}}", CM_ERR_BAD_OPTION, "$.chart_bounds.qc_p99: bound -1.5 is below 1");
    EXPECT_ERROR("{\"chart_bounds\": {\"qc_p99\": \"1.3\"}}", CM_ERR_BAD_OPTION,
                 "$.chart_bounds.qc_p99: expected a number, got a string");
    EXPECT_ERROR("{\"chart_bounds\": {\"area_log2_p1\": 0}}", CM_ERR_BAD_OPTION,
                 "$.chart_bounds.area_log2_p1: bound 0 is not below 0");
    EXPECT_ERROR("{\"chart_bounds\": {\"area_log2_p1\": -0.0}}", CM_ERR_BAD_OPTION,
                 "$.chart_bounds.area_log2_p1: bound -0 is not below 0");
    EXPECT_ERROR("{\"chart_bounds\": {\"area_log2_p1\": 2}}", CM_ERR_BAD_OPTION,
                 "$.chart_bounds.area_log2_p1: bound 2 is not below 0");
    EXPECT_ERROR("{\"chart_bounds\": {\"area_log2_p1\": true}}", CM_ERR_BAD_OPTION,
                 "$.chart_bounds.area_log2_p1: expected a number, got a boolean");
    EXPECT_ERROR("{\"chart_bounds\": {\"qc_max\": 2}}", CM_ERR_BAD_OPTION,
                 "$.chart_bounds.qc_max: unknown field (expected qc_mean, qc_p99, area_log2_p1)");
    EXPECT_ERROR("{\"atlas\": true}", CM_ERR_BAD_OPTION, "$.atlas: expected an object");
    EXPECT_ERROR("{\"atlas\": {\"resolution\": 15}}", CM_ERR_BAD_OPTION,
                 "$.atlas.resolution: expected an integer in 16..8192, got 15");
    EXPECT_ERROR("{\"atlas\": {\"resolution\": 8193}}", CM_ERR_BAD_OPTION,
                 "$.atlas.resolution: expected an integer in 16..8192, got 8193");
    EXPECT_ERROR("{\"atlas\": {\"resolution\": -1024}}", CM_ERR_BAD_OPTION,
                 "$.atlas.resolution: expected an integer in 16..8192, got -1024");
    EXPECT_ERROR("{\"atlas\": {\"resolution\": 9223372036854775807}}", CM_ERR_BAD_OPTION,
                 "$.atlas.resolution: expected an integer in 16..8192");
    EXPECT_ERROR("{\"atlas\": {\"resolution\": 1024.5}}", CM_ERR_BAD_OPTION,
                 "$.atlas.resolution: expected an integer, got 1024.5");
    EXPECT_ERROR("{\"atlas\": {\"resolution\": \"1024\"}}", CM_ERR_BAD_OPTION,
                 "$.atlas.resolution: expected an integer, got a string");
    EXPECT_ERROR("{\"atlas\": {\"padding\": 0}}", CM_ERR_BAD_OPTION, "$.atlas.padding: padding 0 is not in (0, 1e6]");
    EXPECT_ERROR("{\"atlas\": {\"padding\": -2}}", CM_ERR_BAD_OPTION, "$.atlas.padding: padding -2 is not in (0, 1e6]");
    EXPECT_ERROR("{\"atlas\": {\"padding\": 1000000.5}}", CM_ERR_BAD_OPTION,
                 "$.atlas.padding: padding 1000000.5 is not in (0, 1e6]");
    EXPECT_ERROR("{\"atlas\": {\"padding\": null}}", CM_ERR_BAD_OPTION, "$.atlas.padding: expected a number, got null");
    EXPECT_ERROR("{\"atlas\": {\"size\": 3}}", CM_ERR_BAD_OPTION,
                 "$.atlas.size: unknown field (expected resolution, padding, rotation, orient, "
                 "texel_density, max_pages)");
    EXPECT_ERROR("{\"atlas\": {\"rotation\": \"any\"}}", CM_ERR_BAD_OPTION,
                 "$.atlas.rotation: unknown rotation (expected free, quarter or none)");
    EXPECT_ERROR("{\"atlas\": {\"rotation\": 90}}", CM_ERR_BAD_OPTION,
                 "$.atlas.rotation: expected \"free\", \"quarter\" or \"none\", got an integer");
    EXPECT_ERROR("{\"atlas\": {\"texel_density\": 0}}", CM_ERR_BAD_OPTION,
                 "$.atlas.texel_density: texel_density 0 is not a positive number");
    EXPECT_ERROR("{\"atlas\": {\"max_pages\": 0, \"texel_density\": 5}}", CM_ERR_BAD_OPTION,
                 "$.atlas.max_pages: expected an integer in 1..1024, got 0");
    EXPECT_ERROR("{\"atlas\": {\"max_pages\": 2}}", CM_ERR_BAD_OPTION,
                 "$.atlas.max_pages: max_pages 2 needs texel_density");
    EXPECT_ERROR("{\"atlas\": {\"padding\": 2, \"padding\": 3}}", CM_ERR_PARSE, "$.atlas.padding: malformed JSON");
    EXPECT_ERROR("{\"resolution\": 1024}", CM_ERR_BAD_OPTION, "$.resolution: unknown field");
    EXPECT_ERROR("{\"max_qc\": 1.3}", CM_ERR_BAD_OPTION, "$.max_qc: unknown field");
    /* chart_bounds and atlas only where charts are made: charts auto and
     * the natural boundary, whatever the order of the members */
    EXPECT_ERROR("{\"charts\": \"single\", \"chart_bounds\": {\"qc_mean\": 1.1}}", CM_ERR_BAD_OPTION,
                 "$.chart_bounds: not allowed with \"charts\": \"single\" (only with charts auto and the natural boundary)");
    EXPECT_ERROR("{\"atlas\": {}, \"charts\": \"single\"}", CM_ERR_BAD_OPTION,
                 "$.atlas: not allowed with \"charts\": \"single\"");
    EXPECT_ERROR("{\"atlas\": {\"padding\": 4}, \"boundary\": \"disk\"}", CM_ERR_BAD_OPTION,
                 "$.atlas: not allowed with boundary \"disk\" (only with the natural boundary");
    EXPECT_ERROR("{\"boundary\": \"rectangle\", \"chart_bounds\": {}}", CM_ERR_BAD_OPTION,
                 "$.chart_bounds: not allowed with boundary \"rectangle\"");
    /* a member's own error comes before the rule across members */
    EXPECT_ERROR("{\"charts\": \"single\", \"chart_bounds\": {\"qc_mean\": 0}}", CM_ERR_BAD_OPTION,
                 "$.chart_bounds.qc_mean: bound 0 is below 1");
    CHECK(parse("{\"charts\":\"single\",\"atlas\":{}}", &err) == NULL);
    CHECK_EQ_INT(err.index, -1);
    CHECK(parse("{\"atlas\":{\"resolution\":3}}", &err) == NULL);
    CHECK_EQ_INT(err.index, -1);
}

/* Canonical texts written before charts existed (by the parser of commit
 * 01c1727, the last without them): job records and Idempotency-Key hashes
 * made then must keep matching, so each spec must still give exactly the
 * text it gave then. */
/* The whole-scene choices: gltf.group and gltf.texcoord, atlas.orient;
 * written into the canonical text only when asked, so that older specs
 * keep their text. */
static void test_scene_options(void)
{
    cm_error err;
    cm_spec *s = parse("{\"gltf\":{\"group\":\"material\",\"texcoord\":2},\"atlas\":{\"orient\":\"up\"}}", &err);
    CHECK(s && !s->has_primitive && s->gltf_group == CM_GLTF_GROUP_MATERIAL && s->texcoord == 2 &&
          s->atlas.orient_up == 1);
    if (s) {
        char *c = cm_spec_canonical_text(s);
        CHECK(c && strstr(c, "\"gltf\":{\"group\":\"material\",\"texcoord\":2}") &&
              strstr(c, "\"orient\":\"up\""));
        /* the canonical text parses back to the same choices */
        cm_spec *b = c ? parse(c, &err) : NULL;
        CHECK(b && b->gltf_group == CM_GLTF_GROUP_MATERIAL && b->texcoord == 2 && b->atlas.orient_up == 1);
        cm_spec_free(b);
        free(c);
    }
    cm_spec_free(s);
    s = parse("{\"gltf\":{\"mesh\":1,\"texcoord\":1}}", &err);
    CHECK(s && s->has_primitive && s->mesh_index == 1 && s->texcoord == 1 && s->gltf_group == 0);
    cm_spec_free(s);
    /* the defaults spelt out are the empty spec's text */
    char *none = canon("{}");
    const char *same[] = {"{\"gltf\":{}}", "{\"gltf\":{\"group\":\"scene\"}}", "{\"gltf\":{\"texcoord\":0}}",
                          "{\"atlas\":{\"orient\":\"free\"}}"};
    for (size_t i = 0; i < sizeof same / sizeof same[0]; i++) {
        char *c = canon(same[i]);
        CHECK(c && none && !strcmp(c, none));
        if (c && none && strcmp(c, none)) fprintf(stderr, "  %s -> %s, {} -> %s\n", same[i], c, none);
        free(c);
    }
    free(none);
}

static void test_old_canonical(void)
{
    static const char *const old[][2] = {
        {"{}", "{\"boundary\":\"natural\",\"interior\":\"auto\",\"normalize\":false,\"triangulation\":\"intrinsic\"}"},
        {"{\"boundary\":\"disk\",\"center\":{\"vertex\":3},\"weld\":true,\"output\":\"obj\"}",
         "{\"boundary\":\"disk\",\"center\":{\"vertex\":3},\"interior\":\"auto\",\"normalize\":false,"
         "\"output\":\"obj\",\"triangulation\":\"intrinsic\",\"weld\":true}"},
        {"{\"boundary\":\"rectangle\",\"keep_folded\":true,\"crowding\":\"refuse\",\"solver\":{\"unweighted\":true,"
         "\"angle_margin\":0.002}}",
         "{\"boundary\":\"rectangle\",\"crowding\":\"refuse\",\"interior\":\"auto\",\"keep_folded\":true,"
         "\"normalize\":false,\"solver\":{\"angle_margin\":0.002,\"unweighted\":true},\"triangulation\":\"intrinsic\"}"},
        {"{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":1,\"turning\":90},{\"point\":[0.5,0.25,-1],\"turning\":90},"
         "{\"vertex\":3,\"turning\":90},{\"vertex\":4,\"turning\":90}],\"gltf\":{\"mesh\":1,\"primitive\":2},"
         "\"normalize\":true,\"triangulation\":\"input\",\"interior\":\"circle\"}",
         "{\"boundary\":\"polygon\",\"corners\":[{\"turning\":90.0,\"vertex\":1},{\"point\":[0.5,0.25,-1.0],"
         "\"turning\":90.0},{\"turning\":90.0,\"vertex\":3},{\"turning\":90.0,\"vertex\":4}],\"gltf\":{\"mesh\":1,"
         "\"primitive\":2},\"interior\":\"circle\",\"normalize\":true,\"triangulation\":\"input\"}"},
        {"{\"boundary\":\"curvature\",\"kappa\":[{\"vertex\":2,\"value\":2},{\"vertex\":5,\"value\":2},"
         "{\"vertex\":9,\"value\":2.2831853071795862}],\"solver\":{\"theta_margin\":1e-3}}",
         "{\"boundary\":\"curvature\",\"interior\":\"auto\",\"kappa\":[{\"value\":2.0,\"vertex\":2},{\"value\":2.0,"
         "\"vertex\":5},{\"value\":2.2831853071795862,\"vertex\":9}],\"normalize\":false,\"solver\":"
         "{\"theta_margin\":0.001},\"triangulation\":\"intrinsic\"}"},
        {"{\"weld\":false,\"output\":\"gltf\"}",
         "{\"boundary\":\"natural\",\"interior\":\"auto\",\"normalize\":false,\"output\":\"gltf\","
         "\"triangulation\":\"intrinsic\",\"weld\":false}"},
    };
    for (size_t i = 0; i < sizeof old / sizeof old[0]; i++) {
        char *t = canon(old[i][0]);
        CHECK(t && !strcmp(t, old[i][1]));
        if (t && strcmp(t, old[i][1])) fprintf(stderr, "  now  %s\n  then %s\n", t, old[i][1]);
        /* and the old text itself is still its own canonical form */
        char *u = canon(old[i][1]);
        CHECK(u && !strcmp(u, old[i][1]));
        free(t);
        free(u);
    }
}

static void test_errors(void)
{
    /* malformed JSON: CM_ERR_PARSE, line and column, path of the place */
    cm_error err;
    CHECK(parse("{\"boundary\": \"polygon\",\n \"corners\": [\n  {\"vertex\": 1,}\n]}", &err) == NULL);
    CHECK_EQ_INT(err.status, CM_ERR_PARSE);
    CHECK_EQ_INT(err.line, 3);
    CHECK(strncmp(err.message, "$.corners[0]: malformed JSON at line 3, column ", 47) == 0);
    fprintf(stderr, "parse error: %s\n", err.message);
    EXPECT_ERROR("{\"a\": [1, 2", CM_ERR_PARSE, "$.a[1]: malformed JSON at line 1");
    EXPECT_ERROR("{", CM_ERR_PARSE, "$: malformed JSON at line 1");
    EXPECT_ERROR("{} x", CM_ERR_PARSE, "$: malformed JSON at line 1, column ");
    EXPECT_ERROR("{\"boundary\": nope}", CM_ERR_PARSE, "$.boundary: malformed JSON");
    EXPECT_ERROR("{\"we ird\": {\"x\": tru}}", CM_ERR_PARSE, "$[\"we ird\"].x: malformed JSON");
    /* duplicate keys, top level and nested, named by path */
    EXPECT_ERROR("{\"boundary\": \"disk\",\n \"boundary\": \"disk\"}", CM_ERR_PARSE, "$.boundary: malformed JSON at line 2");
    CHECK(parse("{\"boundary\": \"disk\",\n \"boundary\": \"disk\"}", &err) == NULL);
    CHECK(strstr(err.message, "duplicate") != NULL);
    CHECK_EQ_INT(err.line, 2);
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":1,\"turning\":90},"
                 "{\"vertex\":2,\"turning\":90,\"vertex\":3}]}", CM_ERR_PARSE, "$.corners[1].vertex: malformed JSON");
    /* top level must be an object */
    EXPECT_ERROR("[]", CM_ERR_BAD_OPTION, "$: expected an object, got an array");
    EXPECT_ERROR("\"natural\"", CM_ERR_BAD_OPTION, "$: expected an object, got a string");
    EXPECT_ERROR("42", CM_ERR_BAD_OPTION, "$: expected an object");
    EXPECT_ERROR("null", CM_ERR_BAD_OPTION, "$: expected an object, got null");

    /* unknown fields, top level and nested */
    EXPECT_ERROR("{\"boundry\": \"disk\"}", CM_ERR_BAD_OPTION, "$.boundry: unknown field");
    EXPECT_ERROR("{\"odd key\": 1}", CM_ERR_BAD_OPTION, "$[\"odd key\"]: unknown field");
    EXPECT_ERROR("{\"q\\\"uote\": 1}", CM_ERR_BAD_OPTION, "$[\"q\\\"uote\"]: unknown field");
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":1,\"turning\":180,\"x\":1}]}",
                 CM_ERR_BAD_OPTION, "$.corners[0].turning: turning angle 180 is not in (-180, 180)");
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":1,\"turning\":90},{\"vertex\":2,\"turning\":90,\"x\":1}]}",
                 CM_ERR_BAD_OPTION, "$.corners[1].x: unknown field (expected vertex, point, turning)");
    EXPECT_ERROR("{\"boundary\":\"disk\",\"center\":{\"vertex\":1,\"turning\":3}}",
                 CM_ERR_BAD_OPTION, "$.center.turning: unknown field (expected vertex, point)");
    EXPECT_ERROR("{\"gltf\":{\"mesh\":0,\"primitives\":1}}", CM_ERR_BAD_OPTION, "$.gltf.primitives: unknown field");
    EXPECT_ERROR("{\"boundary\":\"curvature\",\"kappa\":[{\"vertex\":1,\"turning\":1}]}",
                 CM_ERR_BAD_OPTION, "$.kappa[0].turning: unknown field (expected vertex, point, value)");

    /* wrong types */
    EXPECT_ERROR("{\"boundary\": 3}", CM_ERR_BAD_OPTION, "$.boundary: expected one of natural, curvature, polygon, rectangle, disk, got an integer");
    EXPECT_ERROR("{\"boundary\": \"square\"}", CM_ERR_BAD_OPTION, "$.boundary: expected one of natural, curvature, polygon, rectangle, disk, got \"square\"");
    EXPECT_ERROR("{\"normalize\": 1}", CM_ERR_BAD_OPTION, "$.normalize: expected true or false, got an integer");
    EXPECT_ERROR("{\"weld\": \"yes\"}", CM_ERR_BAD_OPTION, "$.weld: expected true or false, got a string");
    EXPECT_ERROR("{\"triangulation\": \"delaunay\"}", CM_ERR_BAD_OPTION, "$.triangulation: expected one of intrinsic, input");
    EXPECT_ERROR("{\"output\": \"stl\"}", CM_ERR_BAD_OPTION, "$.output: expected one of glb, gltf, obj, got \"stl\"");
    EXPECT_ERROR("{\"output\": null}", CM_ERR_BAD_OPTION, "$.output: expected one of glb, gltf, obj, got null");
    EXPECT_ERROR("{\"gltf\": 0}", CM_ERR_BAD_OPTION, "$.gltf: expected an object");
    EXPECT_ERROR("{\"gltf\": {\"primitive\": 0}}", CM_ERR_BAD_OPTION, "$.gltf: \"primitive\" needs \"mesh\"");
    EXPECT_ERROR("{\"gltf\": {\"group\": \"node\"}}", CM_ERR_BAD_OPTION, "$.gltf.group: expected one of scene, mesh, material, got \"node\"");
    EXPECT_ERROR("{\"gltf\": {\"group\": \"mesh\", \"mesh\": 0}}", CM_ERR_BAD_OPTION, "$.gltf.group: \"group\" shares squares");
    EXPECT_ERROR("{\"gltf\": {\"texcoord\": 32}}", CM_ERR_BAD_OPTION, "$.gltf.texcoord: texcoord 32 is not a set index in [0, 31]");
    EXPECT_ERROR("{\"gltf\": {\"texcoord\": -1}}", CM_ERR_BAD_OPTION, "$.gltf.texcoord: expected an integer in 0..2147483647, got -1");
    EXPECT_ERROR("{\"atlas\": {\"orient\": \"down\"}}", CM_ERR_BAD_OPTION, "$.atlas.orient: expected one of free, up, got \"down\"");
    EXPECT_ERROR("{\"gltf\": {\"mesh\": -1}}", CM_ERR_BAD_OPTION, "$.gltf.mesh: expected an integer in 0..2147483647, got -1");
    EXPECT_ERROR("{\"gltf\": {\"mesh\": 0, \"primitive\": 0.5}}", CM_ERR_BAD_OPTION, "$.gltf.primitive: expected an integer, got 0.5");
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":{}}", CM_ERR_BAD_OPTION, "$.corners: expected an array, got an object");
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":1,\"turning\":90},{\"vertex\":2,\"turning\":90},"
                 "{\"vertex\":3,\"turning\":\"90\"}]}", CM_ERR_BAD_OPTION, "$.corners[2].turning: expected a number, got a string");
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":[7]}", CM_ERR_BAD_OPTION, "$.corners[0]: expected an object");
    /* vertex references */
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":-3,\"turning\":90}]}",
                 CM_ERR_BAD_OPTION, "$.corners[0].vertex: expected an integer in 0..2147483647, got -3");
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":4294967296,\"turning\":90}]}",
                 CM_ERR_BAD_OPTION, "$.corners[0].vertex: expected an integer in 0..2147483647");
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":\"1\",\"turning\":90}]}",
                 CM_ERR_BAD_OPTION, "$.corners[0].vertex: expected a non-negative integer, got a string");
    EXPECT_ERROR("{\"boundary\":\"disk\",\"center\":{\"point\":[1,2]}}",
                 CM_ERR_BAD_OPTION, "$.center.point: expected 3 coordinates, got 2");
    EXPECT_ERROR("{\"boundary\":\"disk\",\"center\":{\"point\":[1,2,\"3\"]}}",
                 CM_ERR_BAD_OPTION, "$.center.point[2]: expected a number, got a string");
    EXPECT_ERROR("{\"boundary\":\"disk\",\"center\":{\"point\":\"1,2,3\"}}",
                 CM_ERR_BAD_OPTION, "$.center.point: expected an array of 3 numbers, got a string");
    EXPECT_ERROR("{\"boundary\":\"disk\",\"center\":{\"vertex\":1,\"point\":[1,2,3]}}",
                 CM_ERR_BAD_OPTION, "$.center: give either \"vertex\" or \"point\", not both");
    EXPECT_ERROR("{\"boundary\":\"disk\",\"center\":{}}", CM_ERR_BAD_OPTION, "$.center: needs \"vertex\"");
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":1,\"turning\":90},{\"vertex\":2}]}",
                 CM_ERR_BAD_OPTION, "$.corners[1]: needs \"turning\"");
    EXPECT_ERROR("{\"boundary\":\"curvature\",\"kappa\":[{\"vertex\":1}]}", CM_ERR_BAD_OPTION, "$.kappa[0]: needs \"value\"");
    EXPECT_ERROR("{\"boundary\":\"rectangle\",\"corners\":[{\"vertex\":1,\"turning\":-90}]}",
                 CM_ERR_BAD_OPTION, "$.corners[0].turning: a rectangle's corners turn by 90 degrees");

    /* members the boundary does not use */
    EXPECT_ERROR("{\"corners\": []}", CM_ERR_BAD_OPTION, "$.corners: not allowed with boundary \"natural\"");
    EXPECT_ERROR("{\"boundary\":\"natural\",\"corners\":[{\"vertex\":1,\"turning\":90}]}",
                 CM_ERR_BAD_OPTION, "$.corners: not allowed with boundary \"natural\" (only with polygon and rectangle)");
    EXPECT_ERROR("{\"center\": {\"vertex\": 0}, \"boundary\": \"polygon\"}", CM_ERR_BAD_OPTION,
                 "$.center: not allowed with boundary \"polygon\" (only with disk)");
    EXPECT_ERROR("{\"center\": {\"vertex\": 0}}", CM_ERR_BAD_OPTION, "$.center: not allowed with boundary \"natural\"");
    EXPECT_ERROR("{\"boundary\":\"disk\",\"kappa\":[]}", CM_ERR_BAD_OPTION, "$.kappa: not allowed with boundary \"disk\" (only with curvature)");
    EXPECT_ERROR("{\"boundary\":\"curvature\",\"corners\":[]}", CM_ERR_BAD_OPTION, "$.corners: not allowed with boundary \"curvature\"");

    /* checks across members */
    EXPECT_ERROR("{\"boundary\":\"polygon\"}", CM_ERR_BAD_OPTION, "$.corners: required with boundary \"polygon\"");
    EXPECT_ERROR("{\"boundary\":\"curvature\"}", CM_ERR_BAD_OPTION, "$.kappa: required with boundary \"curvature\"");
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":1,\"turning\":90},{\"vertex\":2,\"turning\":90},"
                 "{\"vertex\":3,\"turning\":90}]}", CM_ERR_BAD_OPTION,
                 "$.corners: the turning angles sum to 270 degrees; they must sum to 360");
    EXPECT_ERROR("{\"boundary\":\"curvature\",\"kappa\":[{\"vertex\":1,\"value\":3}]}", CM_ERR_BAD_OPTION,
                 "$.kappa: the curvatures sum to 3 rad");
    EXPECT_ERROR("{\"boundary\":\"rectangle\",\"corners\":[{\"vertex\":1},{\"vertex\":2},{\"vertex\":3}]}",
                 CM_ERR_BAD_OPTION, "$.corners: a rectangle takes 4 corners or none (chosen automatically), got 3");
    EXPECT_ERROR("{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":1,\"turning\":120},{\"vertex\":2,\"turning\":120},"
                 "{\"vertex\":1,\"turning\":120}]}", CM_ERR_BAD_OPTION,
                 "$.corners[2].vertex: vertex 1 is already named at index 0");
    EXPECT_ERROR("{\"boundary\":\"rectangle\",\"corners\":[{\"vertex\":5},{\"vertex\":9},{\"vertex\":9},{\"vertex\":5}]}",
                 CM_ERR_BAD_OPTION, "$.corners[2].vertex: vertex 9 is already named at index 1");
    CHECK(parse("{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":1,\"turning\":120},{\"vertex\":2,\"turning\":120},"
                "{\"vertex\":1,\"turning\":120}]}", &err) == NULL);
    CHECK_EQ_INT(err.index, 2);
    /* interior: auto (default), harmonic or circle, canonical each way */
    {
        cm_spec *s = parse("{\"interior\":\"circle\"}", &err);
        CHECK(s != NULL);
        if (s) {
            CHECK_EQ_INT(s->options.interior, CM_INTERIOR_CIRCLE);
            char *t = cm_spec_canonical_text(s);
            CHECK(t && strstr(t, "\"interior\":\"circle\"") != NULL);
            free(t);
            cm_spec_free(s);
        }
    }
    {
        cm_spec *s = parse("{\"interior\":\"harmonic\"}", &err);
        CHECK(s != NULL);
        if (s) CHECK_EQ_INT(s->options.interior, CM_INTERIOR_HARMONIC);
        cm_spec_free(s);
    }
    EXPECT_ERROR("{\"interior\": \"tutte\"}", CM_ERR_BAD_OPTION, "$.interior: expected one of auto, harmonic, circle, got \"tutte\"");
    /* crowding: spread (default, absent from the canonical text, so older
     * job records keep their hashes) or refuse (written) */
    {
        cm_spec *s = parse("{\"boundary\":\"disk\",\"crowding\":\"refuse\"}", &err);
        cm_spec *d = parse("{\"boundary\":\"disk\",\"crowding\":\"spread\"}", &err);
        cm_spec *n = parse("{\"boundary\":\"disk\"}", &err);
        CHECK(s && d && n);
        if (s && d && n) {
            CHECK_EQ_INT(s->options.crowding, CM_CROWDING_REFUSE);
            CHECK_EQ_INT(d->options.crowding, CM_CROWDING_SPREAD);
            CHECK_EQ_INT(n->options.crowding, CM_CROWDING_SPREAD);
            char *ts = cm_spec_canonical_text(s), *td = cm_spec_canonical_text(d), *tn = cm_spec_canonical_text(n);
            CHECK(ts && strstr(ts, "\"crowding\":\"refuse\"") != NULL);
            CHECK(td && tn && !strcmp(td, tn) && !strstr(td, "crowding"));
            free(ts);
            free(td);
            free(tn);
        }
        cm_spec_free(s);
        cm_spec_free(d);
        cm_spec_free(n);
    }
    EXPECT_ERROR("{\"crowding\": \"squeeze\"}", CM_ERR_BAD_OPTION, "$.crowding: expected one of spread, refuse, got \"squeeze\"");
    /* the boundary is checked before the others */
    EXPECT_ERROR("{\"zzz\": 1, \"boundary\": \"hex\"}", CM_ERR_BAD_OPTION, "$.boundary: ");
    /* the first offending member in document order */
    EXPECT_ERROR("{\"normalize\": 0, \"weld\": 0}", CM_ERR_BAD_OPTION, "$.normalize: ");
    /* a long hostile value is quoted short */
    char big[600];
    memset(big, 'x', sizeof big);
    memcpy(big, "{\"output\":\"", 11);
    memcpy(big + sizeof big - 3, "\"}", 3);
    EXPECT_ERROR(big, CM_ERR_BAD_OPTION, "$.output: expected one of glb, gltf, obj, got \"xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx...\"");
    /* a member name too long for a path: the path stops at the parent */
    char longkey[200];
    snprintf(longkey, sizeof longkey, "{\"gltf\":{\"mesh\":0,\"%0100d\":1}}", 0);
    EXPECT_ERROR(longkey, CM_ERR_BAD_OPTION, "$.gltf: unknown field");
}

static void test_schema(void)
{
    json_t *sc = cm_spec_schema();
    CHECK(json_is_object(sc));
    CHECK(json_is_false(json_object_get(sc, "additionalProperties")));
    json_t *props = json_object_get(sc, "properties");
    const char *members[] = {"boundary", "corners", "kappa", "center", "triangulation", "interior", "normalize",
                             "weld", "gltf", "output", "keep_folded", "crowding", "solver", "charts",
                             "chart_bounds", "atlas"};
    CHECK_EQ_INT(json_object_size(props), sizeof members / sizeof members[0]);
    for (size_t i = 0; i < sizeof members / sizeof members[0]; i++)
        CHECK(json_object_get(props, members[i]) != NULL);
    json_t *kinds = json_object_get(json_object_get(props, "boundary"), "enum");
    CHECK_EQ_INT(json_array_size(kinds), 5);
    /* every boundary kind in the schema parses, and nothing else does */
    for (size_t i = 0; i < json_array_size(kinds); i++) {
        char text[64];
        const char *k = json_string_value(json_array_get(kinds, i));
        snprintf(text, sizeof text, "{\"boundary\":\"%s\"}", k);
        cm_error err;
        cm_spec *s = NULL;
        cm_status st = cm_spec_parse(text, strlen(text), &s, &err);
        /* polygon and curvature need their lists: refused for that reason only */
        if (!strcmp(k, "polygon") || !strcmp(k, "curvature"))
            CHECK(st == CM_ERR_BAD_OPTION && strstr(err.message, "required"));
        else
            CHECK(st == CM_OK);
        cm_spec_free(s);
    }
    json_t *corner = json_object_get(json_object_get(props, "corners"), "items");
    CHECK(json_is_false(json_object_get(corner, "additionalProperties")));
    CHECK_EQ_INT(json_array_size(json_object_get(corner, "oneOf")), 2);
    CHECK_EQ_INT(json_array_size(json_object_get(sc, "allOf")), 6);
    /* solver: closed, and its margin bounds are the parser's */
    json_t *solver = json_object_get(props, "solver");
    CHECK(json_is_false(json_object_get(solver, "additionalProperties")));
    json_t *sp = json_object_get(solver, "properties");
    CHECK_EQ_INT(json_object_size(sp), 3);
    CHECK(json_is_string(json_object_get(json_object_get(sp, "unweighted"), "type")));
    CHECK(json_is_string(json_object_get(json_object_get(props, "keep_folded"), "type")));
    const char *margins[] = {"angle_margin", "theta_margin"};
    for (int i = 0; i < 2; i++) {
        json_t *m = json_object_get(sp, margins[i]);
        double lo = json_number_value(json_object_get(m, "exclusiveMinimum"));
        double hi = json_number_value(json_object_get(m, "exclusiveMaximum"));
        CHECK(json_is_number(json_object_get(m, "exclusiveMaximum")) && hi > 0);
        char text[128];
        cm_spec *s = NULL;
        cm_error err;
        /* the bounds are refused, just inside them is accepted */
        double probe[] = {lo, hi, nextafter(lo, 1), nextafter(hi, 0)};
        for (int k = 0; k < 4; k++) {
            snprintf(text, sizeof text, "{\"solver\":{\"%s\":%.17g}}", margins[i], probe[k]);
            cm_status st = cm_spec_parse(text, strlen(text), &s, &err);
            CHECK_EQ_INT(st, k < 2 ? CM_ERR_BAD_OPTION : CM_OK);
            cm_spec_free(s);
            s = NULL;
        }
    }
    /* charts: the parser's names */
    json_t *modes = json_object_get(json_object_get(props, "charts"), "enum");
    CHECK_EQ_INT(json_array_size(modes), 2);
    for (size_t i = 0; i < json_array_size(modes); i++) {
        char text[64];
        snprintf(text, sizeof text, "{\"charts\":\"%s\"}", json_string_value(json_array_get(modes, i)));
        cm_spec *s = NULL;
        cm_error err;
        CHECK_EQ_INT(cm_spec_parse(text, strlen(text), &s, &err), CM_OK);
        cm_spec_free(s);
    }
    /* chart_bounds and atlas: closed, and their bounds are the parser's:
     * a bound refused where the schema excludes it, accepted just inside */
    static const struct { const char *group, *member, *fmt; } lim[] = {
        {"chart_bounds", "qc_mean", "%.17g"}, {"chart_bounds", "qc_p99", "%.17g"},
        {"chart_bounds", "area_log2_p1", "%.17g"}, {"atlas", "resolution", "%.0f"}, {"atlas", "padding", "%.17g"},
    };
    for (size_t i = 0; i < sizeof lim / sizeof lim[0]; i++) {
        json_t *g = json_object_get(props, lim[i].group);
        CHECK(json_is_false(json_object_get(g, "additionalProperties")));
        json_t *m = json_object_get(json_object_get(g, "properties"), lim[i].member);
        CHECK(m != NULL);
        static const char *const kw[] = {"minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"};
        int bounds = 0;
        for (int k = 0; k < 4; k++) {
            json_t *b = json_object_get(m, kw[k]);
            if (!b) continue;
            bounds++;
            double x = json_number_value(b), up = k % 2 == 0 ? 1 : -1; /* towards the inside */
            int integer = !strcmp(lim[i].member, "resolution");
            double outside = k < 2 ? x - up * (integer ? 1 : fabs(x) * 1e-12 + 1e-300) : x;
            double inside = k < 2 ? x : x + up * (fabs(x) * 1e-12 + 1e-12);
            char val[64], text[160];
            cm_spec *s = NULL;
            cm_error err;
            snprintf(val, sizeof val, lim[i].fmt, outside);
            snprintf(text, sizeof text, "{\"%s\":{\"%s\":%s}}", lim[i].group, lim[i].member, val);
            CHECK_EQ_INT(cm_spec_parse(text, strlen(text), &s, &err), CM_ERR_BAD_OPTION);
            cm_spec_free(s);
            s = NULL;
            snprintf(val, sizeof val, lim[i].fmt, inside);
            snprintf(text, sizeof text, "{\"%s\":{\"%s\":%s}}", lim[i].group, lim[i].member, val);
            CHECK_EQ_INT(cm_spec_parse(text, strlen(text), &s, &err), CM_OK);
            cm_spec_free(s);
        }
        CHECK(bounds >= 1);
    }
    CHECK_EQ_INT(json_integer_value(json_object_get(json_object_get(json_object_get(json_object_get(props, "atlas"),
                                                    "properties"), "resolution"), "minimum")), 16);
    json_decref(sc);
}

int main(void)
{
    test_defaults();
    test_polygon();
    test_curvature_rectangle_disk();
    test_canonical();
    test_solver();
    test_charts();
    test_scene_options();
    test_old_canonical();
    test_errors();
    test_schema();
    return cm_test_finish("spec");
}
