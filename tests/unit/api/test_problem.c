/* test_problem.c - tests of api/problem.c: RFC 9457 problem documents and
 * the status mapping. */
#include "problem.h"
#include "spec.h"
#include "testlib.h"
#include <string.h>

static const char *sget(json_t *o, const char *k) { return json_string_value(json_object_get(o, k)); }
static long long iget(json_t *o, const char *k) { return (long long)json_integer_value(json_object_get(o, k)); }

/* The members RFC 9457 defines, with the right types, and ours. */
static void check_rfc9457(json_t *p, int status, const char *code)
{
    CHECK(json_is_object(p));
    CHECK(json_is_string(json_object_get(p, "type")));
    CHECK(json_is_string(json_object_get(p, "title")));
    CHECK(json_is_integer(json_object_get(p, "status")));
    CHECK_EQ_INT(iget(p, "status"), status);
    if (code) {
        CHECK(sget(p, "code") && !strcmp(sget(p, "code"), code));
        char type[128];
        snprintf(type, sizeof type, "tag:circlemap,2025:problem/%s", code);
        CHECK(sget(p, "type") && !strcmp(sget(p, "type"), type));
    }
}

static void test_new(void)
{
    json_t *p = cm_problem_new(404, "not_found", "no job abc");
    check_rfc9457(p, 404, "not_found");
    CHECK(!strcmp(sget(p, "title"), "No such resource"));
    CHECK(!strcmp(sget(p, "detail"), "no job abc"));
    CHECK(json_object_get(p, "instance") == NULL);
    CHECK_EQ_INT(cm_problem_set_instance(p, "/v1/jobs/abc"), 0);
    CHECK(!strcmp(sget(p, "instance"), "/v1/jobs/abc"));
    char *t = cm_problem_text(p);
    CHECK(t != NULL);
    if (t) {
        size_t n = strlen(t);
        CHECK(n > 0 && t[n - 1] == '\n');
        /* fixed member order: type first, then title, status, detail */
        const char *ty = strstr(t, "\"type\""), *ti = strstr(t, "\"title\""), *st = strstr(t, "\"status\"");
        const char *de = strstr(t, "\"detail\"");
        CHECK(ty && ti && st && de && ty < ti && ti < st && st < de);
        json_error_t e;
        json_t *back = json_loads(t, 0, &e);
        CHECK(back && json_equal(back, p));
        json_decref(back);
    }
    free(t);
    json_decref(p);

    /* no code: about:blank and the reason phrase, as RFC 9457 4.2.1 says */
    p = cm_problem_new(413, NULL, NULL);
    check_rfc9457(p, 413, NULL);
    CHECK(!strcmp(sget(p, "type"), "about:blank"));
    CHECK(!strcmp(sget(p, "title"), "Content Too Large"));
    CHECK(json_object_get(p, "detail") == NULL);
    CHECK(json_object_get(p, "code") == NULL);
    json_decref(p);

    /* an unknown code still gets a title */
    p = cm_problem_new(418, "teapot", "short and stout");
    CHECK(!strcmp(sget(p, "title"), "Unknown"));
    CHECK(!strcmp(sget(p, "code"), "teapot"));
    json_decref(p);

    /* a detail that is not UTF-8 is kept, with '?' for the bad bytes */
    p = cm_problem_new(422, "parse", "line 3: bad byte \xff\xfe here");
    CHECK(p && !strcmp(sget(p, "detail"), "line 3: bad byte ?? here"));
    json_decref(p);

    /* setters refuse NULL */
    CHECK_EQ_INT(cm_problem_set_index(NULL, 3), -1);
    CHECK_EQ_INT(cm_problem_set_path(NULL, "$"), -1);
    CHECK(cm_problem_text(NULL) == NULL);
}

static void test_statuses(void)
{
    /* every library status: a 4xx/5xx, a title, and the right class */
    for (int s = CM_ERR_NO_SPACE; s <= CM_ERR_NOMEM; s++) {
        int h = cm_http_status_for((cm_status)s);
        CHECK(h >= 400 && h <= 599);
        CHECK(cm_problem_title(cm_status_name((cm_status)s)) != NULL);
        CHECK(strcmp(cm_http_reason(h), "Unknown") != 0);
        int hs = cm_http_status_for_spec((cm_status)s);
        if (s == CM_ERR_PARSE || s == CM_ERR_BAD_OPTION) CHECK_EQ_INT(hs, 400);
        else CHECK_EQ_INT(hs, h);
    }
    CHECK_EQ_INT(cm_http_status_for(CM_OK), 200);
    const cm_status mesh[] = {CM_ERR_PARSE, CM_ERR_EMPTY, CM_ERR_INDEX_RANGE, CM_ERR_NONFINITE,
        CM_ERR_DEGENERATE_FACE, CM_ERR_NONMANIFOLD_EDGE, CM_ERR_NONMANIFOLD_VERTEX, CM_ERR_ORIENTATION,
        CM_ERR_COMPONENTS, CM_ERR_BOUNDARY_LOOPS, CM_ERR_CLOSED, CM_ERR_NOT_DISK, CM_ERR_BAD_OPTION,
        CM_ERR_INFEASIBLE, CM_ERR_NOT_CONVERGED, CM_ERR_UNSUPPORTED};
    for (size_t i = 0; i < sizeof mesh / sizeof mesh[0]; i++) CHECK_EQ_INT(cm_http_status_for(mesh[i]), 422);
    CHECK_EQ_INT(cm_http_status_for(CM_ERR_INTERNAL), 500);
    CHECK_EQ_INT(cm_http_status_for(CM_ERR_IO), 500);
    CHECK_EQ_INT(cm_http_status_for(CM_ERR_NOMEM), 503);
    CHECK_EQ_INT(cm_http_status_for(CM_ERR_CANCELED), 409);
    CHECK_EQ_INT(cm_http_status_for(CM_ERR_NO_SPACE), 507); /* a full disk: retry later */
    CHECK(!strcmp(cm_status_name(CM_ERR_NO_SPACE), "insufficient_storage"));
    /* every HTTP-level code of problem.h has a title */
    const char *http[] = {"bad_request", "unauthorized", "not_found", "method_not_allowed",
        "not_acceptable", "idempotency_conflict", "job_not_finished", "job_failed",
        "payload_too_large", "unsupported_media_type", "queue_full", "shutting_down", "internal"};
    for (size_t i = 0; i < sizeof http / sizeof http[0]; i++) CHECK(cm_problem_title(http[i]) != NULL);
    CHECK(cm_problem_title("no_such_code") == NULL);
    CHECK(cm_problem_title(NULL) == NULL);
}

static void test_from_error(void)
{
    /* a mesh error: index and line, no path, 422 by default */
    cm_error err = {CM_ERR_NONMANIFOLD_EDGE, 17, 0, "3 edges have more than two faces; the first is edge 17"};
    json_t *p = cm_problem_from_error(&err, 0);
    check_rfc9457(p, 422, "nonmanifold_edge");
    CHECK(!strcmp(sget(p, "title"), "Non-manifold edge"));
    CHECK(!strcmp(sget(p, "detail"), err.message));
    CHECK_EQ_INT(iget(p, "index"), 17);
    CHECK(json_object_get(p, "line") == NULL);
    CHECK(json_object_get(p, "path") == NULL);
    json_decref(p);

    cm_error perr = {CM_ERR_PARSE, -1, 12, "line 12: 'f 1 2' has fewer than 3 vertices"};
    p = cm_problem_from_error(&perr, 0);
    check_rfc9457(p, 422, "parse");
    CHECK_EQ_INT(iget(p, "line"), 12);
    CHECK(json_object_get(p, "index") == NULL);
    json_decref(p);

    /* spec errors, from the real parser: 400 with the path */
    struct { const char *spec, *path; cm_status status; } cases[] = {
        {"{\"boundary\":\"polygon\",\"corners\":[{\"vertex\":1,\"turning\":90},{\"vertex\":2,\"turning\":90},"
         "{\"vertex\":3,\"turning\":\"x\"}]}", "$.corners[2].turning", CM_ERR_BAD_OPTION},
        {"{\"odd key\": 1}", "$[\"odd key\"]", CM_ERR_BAD_OPTION},
        {"{\"a\\\"b\": 1}", "$[\"a\\\"b\"]", CM_ERR_BAD_OPTION},
        {"[1]", "$", CM_ERR_BAD_OPTION},
        {"{\"boundary\": \"disk\",\n\"center\": {\"vertex\": }}", "$.center.vertex", CM_ERR_PARSE},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        cm_spec *s = NULL;
        cm_error e;
        cm_status st = cm_spec_parse(cases[i].spec, strlen(cases[i].spec), &s, &e);
        CHECK_EQ_INT(st, cases[i].status);
        p = cm_problem_from_error(&e, cm_http_status_for_spec(st));
        check_rfc9457(p, 400, cm_status_name(cases[i].status));
        const char *path = sget(p, "path");
        CHECK(path && !strcmp(path, cases[i].path));
        if (!path || strcmp(path, cases[i].path))
            fprintf(stderr, "  path %s, expected %s (message %s)\n", path ? path : "(none)", cases[i].path, e.message);
        CHECK(!strcmp(sget(p, "detail"), e.message));
        if (st == CM_ERR_PARSE) CHECK_EQ_INT(iget(p, "line"), 2);
        if (i == 0) CHECK_EQ_INT(iget(p, "index"), 2);
        json_decref(p);
        cm_spec_free(s);
    }

    /* a message that only looks like a path is not one */
    const char *notpaths[] = {"$ 5 corners", "$.: x", "$[x]: y", "$.a", "cost: $5", "$[\"open: x"};
    for (size_t i = 0; i < sizeof notpaths / sizeof notpaths[0]; i++) {
        cm_error e = {CM_ERR_BAD_OPTION, -1, 0, ""};
        snprintf(e.message, sizeof e.message, "%s", notpaths[i]);
        p = cm_problem_from_error(&e, 0);
        CHECK(p && json_object_get(p, "path") == NULL);
        json_decref(p);
    }
    CHECK(cm_problem_from_error(NULL, 400) == NULL);
}

int main(void)
{
    test_new();
    test_statuses();
    test_from_error();
    return cm_test_finish("problem");
}
