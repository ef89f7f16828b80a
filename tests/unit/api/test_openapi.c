/* test_openapi.c - tests of api/openapi.c: the OpenAPI document is
 * complete, self-consistent, agrees with the spec schema, the statistics
 * writer and the problem writer, and equals the committed api/openapi.json
 * byte for byte. Whether it describes what the daemon really sends is
 * checked on real responses by tests/integration/test_openapi_conformance.sh.
 *
 * To regenerate api/openapi.json after changing the document (or the spec
 * schema it embeds), run this test with CM_WRITE_OPENAPI set to the path:
 *   CM_WRITE_OPENAPI=$PWD/api/openapi.json build/test_openapi
 * It then writes the file instead of comparing (the other checks still run).
 */
#include "atlas_json.h"
#include "circlemap_atlas.h"
#include "openapi.h"
#include "problem.h"
#include "spec.h"
#include "stats_json.h"
#include "testlib.h"
#include <string.h>

/* The object a local "#/a/b/c" reference names, or NULL. */
static json_t *resolve(json_t *root, const char *ref)
{
    if (strncmp(ref, "#/", 2) != 0) return NULL;
    char buf[256];
    snprintf(buf, sizeof buf, "%s", ref + 2);
    json_t *cur = root;
    for (char *tok = strtok(buf, "/"); tok && cur; tok = strtok(NULL, "/"))
        cur = json_object_get(cur, tok);
    return cur;
}

/* Every "$ref" in v resolves; returns how many there were. */
static int check_refs(json_t *root, json_t *v)
{
    int n = 0;
    if (json_is_object(v)) {
        const char *k;
        json_t *x;
        json_object_foreach(v, k, x) {
            if (!strcmp(k, "$ref") && json_is_string(x)) {
                n++;
                json_t *target = resolve(root, json_string_value(x));
                CHECK(target != NULL);
                if (!target) fprintf(stderr, "  unresolved $ref %s\n", json_string_value(x));
            } else {
                n += check_refs(root, x);
            }
        }
    } else if (json_is_array(v)) {
        size_t i;
        json_t *x;
        json_array_foreach(v, i, x) n += check_refs(root, x);
    }
    return n;
}

/* Every member of the instance is a property of the schema, and every
 * required property is present; recursive over objects. */
static void check_members(json_t *schema, json_t *inst, const char *where)
{
    json_t *props = json_object_get(schema, "properties");
    const char *k;
    json_t *x;
    json_object_foreach(inst, k, x) {
        json_t *ps = json_object_get(props, k);
        CHECK(ps != NULL);
        if (!ps) { fprintf(stderr, "  %s.%s is not in the schema\n", where, k); continue; }
        if (json_is_object(x)) {
            char w[128];
            snprintf(w, sizeof w, "%s.%s", where, k);
            check_members(ps, x, w);
        }
    }
    size_t i;
    json_array_foreach(json_object_get(schema, "required"), i, x) {
        int present = json_object_get(inst, json_string_value(x)) != NULL;
        CHECK(present);
        if (!present) fprintf(stderr, "  %s.%s is required but absent\n", where, json_string_value(x));
    }
}

static void test_paths(json_t *doc)
{
    static const struct { const char *path, *methods; } want[] = {
        {"/v1/jobs", "get head post"},
        {"/v1/jobs/{id}", "get head delete"},
        {"/v1/jobs/{id}/result", "get head"},
        {"/v1/jobs/{id}/stats", "get head"},
        {"/v1/jobs/{id}/preview.svg", "get head"},
        {"/v1/info", "get head"},
        {"/healthz", "get head"},
        {"/readyz", "get head"},
        {"/metrics", "get head"},
        {"/v1/openapi.json", "get head"},
    };
    json_t *paths = json_object_get(doc, "paths");
    CHECK_EQ_INT(json_object_size(paths), sizeof want / sizeof want[0]);
    json_t *ids = json_object();
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
        json_t *item = json_object_get(paths, want[i].path);
        CHECK(item != NULL);
        if (!item) { fprintf(stderr, "  missing path %s\n", want[i].path); continue; }
        char methods[40];
        snprintf(methods, sizeof methods, "%s", want[i].methods);
        for (char *m = strtok(methods, " "); m; m = strtok(NULL, " ")) {
            json_t *op = json_object_get(item, m);
            CHECK(op != NULL);
            if (!op) { fprintf(stderr, "  missing %s %s\n", m, want[i].path); continue; }
            const char *id = json_string_value(json_object_get(op, "operationId"));
            CHECK(id != NULL);
            if (id) {
                CHECK(json_object_get(ids, id) == NULL); /* unique */
                json_object_set_new(ids, id, json_true());
            }
            CHECK(json_is_string(json_object_get(op, "summary")));
            json_t *resp = json_object_get(op, "responses");
            int has_2xx = 0;
            const char *code;
            json_t *r;
            json_object_foreach(resp, code, r) has_2xx |= code[0] == '2';
            CHECK(has_2xx);
            CHECK(json_object_get(resp, "405") != NULL);
            /* every response names X-Request-Id (server/http.c sends it on all) */
            json_object_foreach(resp, code, r) {
                json_t *target = json_object_get(r, "$ref") ? resolve(doc, json_string_value(json_object_get(r, "$ref"))) : r;
                int has_id = json_object_get(json_object_get(target, "headers"), "X-Request-Id") != NULL;
                CHECK(has_id);
                if (!has_id) fprintf(stderr, "  %s %s %s: no X-Request-Id\n", m, want[i].path, code);
            }
        }
        /* HEAD answers what GET answers, without a body */
        json_t *get = json_object_get(item, "get"), *head = json_object_get(item, "head");
        if (get && head) {
            const char *code;
            json_t *r;
            CHECK_EQ_INT(json_object_size(json_object_get(head, "responses")),
                         json_object_size(json_object_get(get, "responses")));
            json_object_foreach(json_object_get(get, "responses"), code, r)
                CHECK(json_object_get(json_object_get(head, "responses"), code) != NULL);
            json_object_foreach(json_object_get(head, "responses"), code, r)
                CHECK(json_object_get(r, "$ref") || !json_object_get(r, "content"));
        }
    }
    json_decref(ids);
    /* the details the issue asks for */
    json_t *post = json_object_get(json_object_get(paths, "/v1/jobs"), "post");
    json_t *content = json_object_get(json_object_get(post, "requestBody"), "content");
    const char *media[] = {"multipart/form-data", "model/gltf-binary", "model/gltf+json", "model/obj"};
    for (size_t i = 0; i < 4; i++) CHECK(json_object_get(content, media[i]) != NULL);
    json_t *parts = json_object_get(json_object_get(json_object_get(content, "multipart/form-data"),
                                                    "schema"), "properties");
    CHECK(json_object_get(parts, "mesh") && json_object_get(parts, "spec"));
    const char *codes[] = {"200", "202", "400", "401", "405", "409", "413", "415", "422", "429", "503"};
    for (size_t i = 0; i < sizeof codes / sizeof codes[0]; i++)
        CHECK(json_object_get(json_object_get(post, "responses"), codes[i]) != NULL);
    json_t *h202 = json_object_get(json_object_get(json_object_get(post, "responses"), "202"), "headers");
    CHECK(json_object_get(h202, "Location") != NULL);
    CHECK(json_object_get(h202, "Retry-After") != NULL);
    CHECK(json_object_get(h202, "Preference-Applied") != NULL);  /* sent whenever Prefer had a wait */
    CHECK(json_object_get(h202, "Idempotent-Replayed") != NULL); /* a replayed Idempotency-Key */
    json_t *h200 = json_object_get(json_object_get(json_object_get(post, "responses"), "200"), "headers");
    CHECK(json_object_get(h200, "Idempotent-Replayed") != NULL);
    CHECK(json_object_get(h200, "Retry-After") == NULL); /* a final document: no Retry-After */
    CHECK(json_object_get(json_object_get(post, "responses"), "500") != NULL);
    json_t *get = json_object_get(json_object_get(paths, "/v1/jobs/{id}"), "get");
    CHECK(json_object_get(json_object_get(get, "responses"), "304") != NULL);
    CHECK(json_object_get(json_object_get(json_object_get(json_object_get(get, "responses"), "304"),
                                          "headers"), "ETag") != NULL);
    CHECK(json_object_get(json_object_get(json_object_get(json_object_get(get, "responses"), "200"),
                                          "headers"), "ETag") != NULL);
    json_t *del = json_object_get(json_object_get(paths, "/v1/jobs/{id}"), "delete");
    CHECK(json_object_get(json_object_get(del, "responses"), "204") != NULL);
}

static void test_components(json_t *doc)
{
    json_t *comp = json_object_get(doc, "components");
    json_t *schemas = json_object_get(comp, "schemas");
    const char *names[] = {"BoundarySpec", "StatusDocument", "JobList", "Stats", "AtlasStats", "Problem", "Info"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        CHECK(json_object_get(schemas, names[i]) != NULL);
    /* the spec schema is the parser's own */
    json_t *spec = cm_spec_schema();
    CHECK(json_equal(spec, json_object_get(schemas, "BoundarySpec")));
    json_decref(spec);
    /* members the server sends that an older document missed */
    json_t *sprops = json_object_get(json_object_get(schemas, "StatusDocument"), "properties");
    CHECK(json_object_get(sprops, "expires_at") != NULL);
    json_t *iprops = json_object_get(json_object_get(schemas, "Info"), "properties");
    const char *info_members[] = {"input_formats", "authentication"};
    for (size_t i = 0; i < 2; i++) CHECK(json_object_get(iprops, info_members[i]) != NULL);
    json_t *lprops = json_object_get(json_object_get(iprops, "limits"), "properties");
    CHECK(json_object_get(lprops, "result_ttl_s") && json_object_get(lprops, "max_wait_s"));
    json_t *bearer = json_object_get(json_object_get(comp, "securitySchemes"), "bearerAuth");
    CHECK(bearer && !strcmp(json_string_value(json_object_get(bearer, "scheme")), "bearer"));
    CHECK(!strcmp(json_string_value(json_object_get(doc, "openapi")), "3.1.0"));
    CHECK(!strcmp(json_string_value(json_object_get(json_object_get(doc, "info"), "version")), CM_VERSION));
    CHECK(json_object_get(json_object_get(doc, "info"), "license") != NULL);
    json_t *server = json_array_get(json_object_get(doc, "servers"), 0);
    CHECK(!strcmp(json_string_value(json_object_get(server, "url")), "http://127.0.0.1:8080"));
    int refs = check_refs(doc, doc);
    CHECK(refs > 50);
    fprintf(stderr, "openapi: %d $refs, all resolve\n", refs);

    /* the statistics writer's document fits the Stats schema (choices
     * filled so that its optional members are there too) */
    cm_stats st;
    memset(&st, 0, sizeof st);
    st.disk_center_vertex = 3;
    st.disk_removed_vertex = 4;
    for (int j = 0; j < 4; j++) st.corner_vertices[j] = j;
    json_t *sj = cm_stats_to_json(&st);
    CHECK(sj != NULL);
    check_members(json_object_get(schemas, "Stats"), sj, "stats");
    json_decref(sj);

    /* the atlas writer's document of a real multi-chart atlas (a closed
     * tetrahedron) fits AtlasStats, and a job's stats are one of the two */
    static const double tet_pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    static const int32_t tet_tri[] = {0, 2, 1, 0, 1, 3, 1, 2, 3, 2, 0, 3};
    cm_mesh *tet = NULL;
    cm_atlas *atlas = NULL;
    cm_atlas_options ao;
    memset(&ao, 0, sizeof ao);
    cm_error aerr;
    CHECK_EQ_INT(cm_mesh_create(tet_pos, 4, tet_tri, 4, &tet, &aerr), CM_OK);
    if (tet) CHECK_EQ_INT(cm_atlas_build(tet, &ao, &atlas, &aerr), CM_OK);
    CHECK(atlas && !cm_atlas_single(atlas));
    json_t *aj = atlas ? cm_atlas_stats_to_json(atlas) : NULL;
    CHECK(aj != NULL);
    json_t *atlas_schema = json_object_get(schemas, "AtlasStats");
    if (aj) {
        json_object_set_new(aj, "gltf_vertex_origin", json_pack("[i,i]", 0, 1)); /* GET /stats of a glTF */
        check_members(atlas_schema, aj, "atlas_stats");
        json_t *ch = json_object_get(aj, "charts");
        CHECK(json_array_size(ch) >= 1);
        check_members(json_object_get(json_object_get(json_object_get(atlas_schema, "properties"), "charts"),
                                      "items"), json_array_get(ch, 0), "atlas_stats.charts[0]");
    }
    json_decref(aj);
    cm_atlas_free(atlas);
    cm_mesh_free(tet);
    /* gltf_vertex_origin is documented but optional: the status document
     * and OBJ uploads have none */
    CHECK(json_object_get(json_object_get(atlas_schema, "properties"), "gltf_vertex_origin") != NULL);
    size_t ri;
    json_t *rv;
    json_array_foreach(json_object_get(atlas_schema, "required"), ri, rv)
        CHECK(strcmp(json_string_value(rv), "gltf_vertex_origin") != 0);
    CHECK_EQ_INT(json_array_size(json_object_get(atlas_schema, "required")), 6);
    json_t *one_of = json_object_get(json_object_get(sprops, "stats"), "oneOf");
    CHECK_EQ_INT(json_array_size(one_of), 2);

    /* and the problem writer's fits Problem */
    cm_error err = {CM_ERR_BAD_OPTION, 2, 7, "$.corners[2].turning: expected a number"};
    json_t *pj = cm_problem_from_error(&err, 400);
    cm_problem_set_instance(pj, "/v1/jobs");
    check_members(json_object_get(schemas, "Problem"), pj, "problem");
    json_decref(pj);
}

static void test_committed(void)
{
    char *text = cm_openapi_text();
    CHECK(text != NULL);
    if (!text) return;
    char *again = cm_openapi_text();
    CHECK(again && !strcmp(text, again)); /* deterministic */
    free(again);
    /* it is valid JSON that reads back to the document */
    json_error_t jerr;
    json_t *back = json_loads(text, JSON_REJECT_DUPLICATES, &jerr);
    json_t *doc = cm_openapi_document();
    CHECK(back && json_equal(back, doc));
    json_decref(back);
    json_decref(doc);

    const char *out = getenv("CM_WRITE_OPENAPI");
    if (out && *out) {
        FILE *f = fopen(out, "wb");
        CHECK(f != NULL);
        if (f) {
            CHECK(fwrite(text, 1, strlen(text), f) == strlen(text));
            CHECK(fclose(f) == 0);
            fprintf(stderr, "openapi: wrote %s (%zu bytes)\n", out, strlen(text));
        }
        free(text);
        return;
    }
    const char *src = getenv("CM_SOURCE_DIR");
    char path[1024];
    snprintf(path, sizeof path, "%s/api/openapi.json", src && *src ? src : ".");
    size_t len = 0;
    char *committed = cm_test_read_file(path, &len);
    CHECK(committed != NULL);
    if (!committed) {
        fprintf(stderr, "openapi: cannot read %s (set CM_SOURCE_DIR)\n", path);
    } else {
        int same = len == strlen(text) && memcmp(committed, text, len) == 0;
        CHECK(same);
        if (!same) {
            size_t i = 0;
            while (i < len && text[i] && committed[i] == text[i]) i++;
            fprintf(stderr, "openapi: %s differs from cm_openapi_text() at byte %zu; regenerate with\n"
                    "  CM_WRITE_OPENAPI=%s <build>/test_openapi\n", path, i, path);
        }
    }
    free(committed);
    free(text);
}

int main(void)
{
    json_t *doc = cm_openapi_document();
    CHECK(doc != NULL);
    if (doc) {
        test_paths(doc);
        test_components(doc);
    }
    json_decref(doc);
    test_committed();
    return cm_test_finish("openapi");
}
