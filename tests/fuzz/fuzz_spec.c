/* fuzz_spec.c - libFuzzer harness for cm_spec_parse (api/spec.c).
 *
 * Besides memory safety it checks the parser's promises:
 *  - an accepted spec has a canonical text that parses back to the same
 *    canonical text (so idempotency comparisons are stable);
 *  - a refused spec (parse or bad_option) has a message that starts with a
 *    JSON path, which cm_problem_from_error finds and reports as "path".
 * A broken promise traps, which libFuzzer reports as a crash.
 *
 * Build (also via CMake with -DCM_FUZZ=ON and clang):
 *   clang -g -O1 -fsanitize=fuzzer,address,undefined -D_DEFAULT_SOURCE -Icore -Iapi \
 *     tests/fuzz/fuzz_spec.c api/spec.c api/problem.c core/base/error.c -ljansson -o fuzz_spec
 * Replay the seeds: ./fuzz_spec -runs=1 tests/fuzz/corpus/spec
 */
#include "spec.h"
#include "problem.h"
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    cm_spec *s = NULL;
    cm_error err;
    cm_status st = cm_spec_parse((const char *)data, size, &s, &err);
    if (st == CM_OK) {
        if (!s) __builtin_trap();
        char *a = cm_spec_canonical_text(s);
        cm_spec_free(s);
        if (!a) return 0; /* out of memory */
        cm_spec *t = NULL;
        cm_error err2;
        if (cm_spec_parse(a, strlen(a), &t, &err2) != CM_OK) __builtin_trap();
        char *b = cm_spec_canonical_text(t);
        if (b && strcmp(a, b) != 0) __builtin_trap();
        free(a);
        free(b);
        cm_spec_free(t);
        return 0;
    }
    if (s) __builtin_trap();
    if (st == CM_ERR_PARSE || st == CM_ERR_BAD_OPTION) {
        if (err.message[0] != '$') __builtin_trap();
        json_t *p = cm_problem_from_error(&err, cm_http_status_for_spec(st));
        if (p) {
            if (!json_is_string(json_object_get(p, "path"))) __builtin_trap();
            if (json_integer_value(json_object_get(p, "status")) != 400) __builtin_trap();
            char *txt = cm_problem_text(p);
            free(txt);
            json_decref(p);
        }
    }
    return 0;
}
