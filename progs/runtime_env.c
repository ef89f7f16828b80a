/* runtime_env.c - re-executing the program with its environment tuned
 * (runtime_env.h). */
#include "runtime_env.h"
#include "blas_select.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define HUGETLB_KEY "glibc.malloc.hugetlb"
#define THP_ENABLED_FILE "/sys/kernel/mm/transparent_hugepage/enabled"

char *cm_runtime_tunables(const char *current, const char *thp_enabled)
{
    if (!thp_enabled || strstr(thp_enabled, "[never]") || !strchr(thp_enabled, '['))
        return NULL;   /* no huge pages to ask for */
    if (current && strstr(current, HUGETLB_KEY)) return NULL;   /* set by the user */
    const char *add = HUGETLB_KEY "=1";
    size_t n = (current && *current ? strlen(current) + 1 : 0) + strlen(add) + 1;
    char *out = malloc(n);
    if (!out) return NULL;
    if (current && *current) snprintf(out, n, "%s:%s", current, add);
    else snprintf(out, n, "%s", add);
    return out;
}

int cm_runtime_huge_pages(void)
{
    const char *t = getenv("GLIBC_TUNABLES");
    return t && strstr(t, HUGETLB_KEY "=1") != NULL;
}

/* The first line of path (at most cap - 1 bytes), or NULL. */
static char *read_line(const char *path, char *buf, size_t cap)
{
    FILE *f = fopen(path, "r");
    if (!f) return NULL;
    char *line = fgets(buf, (int)cap, f);
    fclose(f);
    return line;
}

void cm_runtime_reexec(char **argv)
{
    int changed = 0;
    const char *kernels = cm_blas_kernels_wanted();
    if (kernels && setenv("OPENBLAS_CORETYPE", kernels, 1) == 0) changed = 1;
    char thp[256];
    char *tunables = cm_runtime_tunables(getenv("GLIBC_TUNABLES"), read_line(THP_ENABLED_FILE, thp, sizeof thp));
    if (tunables && setenv("GLIBC_TUNABLES", tunables, 1) == 0) changed = 1;
    free(tunables);
    if (!changed) return;
    execv("/proc/self/exe", argv);
    /* exec failed: keep running as we are; the variables stay set, which
     * only matters to children, and they read them the same way */
}

void cm_runtime_reexec_for_input(char **argv, long long input_bytes)
{
    if (input_bytes >= 0 && input_bytes < CM_RUNTIME_REEXEC_MIN_BYTES) return;
    cm_runtime_reexec(argv);
}
