/* test_runtime_env.c - tests of progs/runtime_env.c's decision on
 * GLIBC_TUNABLES (cm_runtime_tunables): glibc.malloc.hugetlb=1 is added
 * when the kernel has transparent huge pages ("always" or "madvise"
 * selected) and the user has not set that tunable, appended to the
 * user's other tunables; nothing changes for "[never]", a missing file,
 * or a user's own glibc.malloc.hugetlb (0 included). */
#include "runtime_env.h"
#include "testlib.h"
#include <stdlib.h>
#include <string.h>

static void expect(const char *current, const char *thp, const char *want)
{
    char *got = cm_runtime_tunables(current, thp);
    if (!want) {
        CHECK(got == NULL);
    } else {
        CHECK(got != NULL);
        if (got) CHECK(strcmp(got, want) == 0);
    }
    free(got);
}

int main(void)
{
    const char *madvise = "always [madvise] never\n", *always = "[always] madvise never\n";
    expect(NULL, madvise, "glibc.malloc.hugetlb=1");
    expect(NULL, always, "glibc.malloc.hugetlb=1");
    expect("", madvise, "glibc.malloc.hugetlb=1");
    expect("glibc.malloc.arena_max=2", madvise, "glibc.malloc.arena_max=2:glibc.malloc.hugetlb=1");
    expect("glibc.malloc.hugetlb=0", madvise, NULL);   /* the user's choice */
    expect("glibc.malloc.arena_max=2:glibc.malloc.hugetlb=1", madvise, NULL);
    expect(NULL, "always madvise [never]\n", NULL);   /* no huge pages */
    expect(NULL, NULL, NULL);                          /* no THP in the kernel */
    expect(NULL, "garbage\n", NULL);
    return cm_test_finish("runtime_env");
}
