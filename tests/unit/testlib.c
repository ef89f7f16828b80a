/* testlib.c - the test helpers of testlib.h. */
#include "testlib.h"
#include <string.h>
#include <sys/stat.h>

int cm_test_failures = 0;
int cm_test_checks = 0;

int cm_test_finish(const char *suite)
{
    printf("%s: %d checks, %d failed\n", suite, cm_test_checks, cm_test_failures);
    return cm_test_failures ? 1 : 0;
}

static const char *existing_dir(const char *env)
{
    const char *d = getenv(env);
    struct stat st;
    if (!d || stat(d, &st) != 0 || !S_ISDIR(st.st_mode)) return NULL;
    return d;
}

const char *cm_test_shared_meshes(void) { return existing_dir("CM_SHARED_MESHES"); }
const char *cm_test_shared_reference(void) { return existing_dir("CM_SHARED_REFERENCE"); }

char *cm_test_read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) != 0) { fclose(f); return NULL; }
    long n = ftell(f);
    if (n < 0) { fclose(f); return NULL; }
    rewind(f);
    char *buf = malloc((size_t)n + 1);
    if (!buf) { fclose(f); return NULL; }
    size_t got = fread(buf, 1, (size_t)n, f);
    fclose(f);
    buf[got] = 0;
    if (len) *len = got;
    return buf;
}
