/* runtime_env.h - the process environment the programs run best in, set
 * by re-executing them once (internal; for main(), not for the library's
 * callers: it may replace the running process).
 *
 * Two settings are read by libraries only when they are loaded, before
 * main(), so the only way to change them from inside the program is to
 * set them and exec the same program again:
 *  - OPENBLAS_CORETYPE, OpenBLAS's CPU kernels (blas_select.c decides);
 *  - GLIBC_TUNABLES' glibc.malloc.hugetlb=1: glibc's malloc then asks for
 *    transparent huge pages (madvise) for its large blocks and its heap.
 *    The pipeline's big arrays (CHOLMOD's factors, up to ~300 MB at 1M
 *    faces, Newton's and the QP's per-face buffers) are freshly mapped
 *    and first touched by memset or by their first write; with 4 KB pages
 *    that is one page fault per 4 KB, and in a virtual machine a fault
 *    is expensive. Measured on this project's 2-core VM (THP "madvise",
 *    2026-12-24, circlemap_bench): the 1.00M-face camelhead patch 13.9 /
 *    14.0 s -> 10.5 / 9.1 s, inspired_mesh x256 (1.10M) 12.7 -> 7.6 s,
 *    camelhead x64 (1.45M) 26.6 -> 17.0 s, camelhead 0.224 -> 0.186 s,
 *    peak memory the same (1434 MiB at 1M); perf before: 15 % of the
 *    samples in memset and its page faults.
 */
#ifndef CM_RUNTIME_ENV_H
#define CM_RUNTIME_ENV_H

/* The GLIBC_TUNABLES value to run with, given the current one (NULL:
 * unset) and the text of /sys/kernel/mm/transparent_hugepage/enabled
 * (NULL: not there): the current value with glibc.malloc.hugetlb=1
 * appended, or NULL to leave it as it is - when it already sets
 * glibc.malloc.hugetlb (the user's choice, 0 included) or when the kernel
 * has no transparent huge pages ("[never]" selected, or no file). The
 * result is malloc'ed (free it). Pure, for tests. */
char *cm_runtime_tunables(const char *current, const char *thp_enabled);

/* Call first thing in main(), before any thread starts: sets
 * OPENBLAS_CORETYPE (cm_blas_kernels_wanted) and GLIBC_TUNABLES
 * (cm_runtime_tunables) where they would change and, if either did,
 * re-executes /proc/self/exe with the same arguments, once (the new
 * values stop a second exec). Returns when nothing changed or the exec
 * failed (the program then runs as it is). CM_BLAS_KEEP=1 keeps the BLAS
 * kernels, a glibc.malloc.hugetlb in GLIBC_TUNABLES keeps malloc's
 * choice. */
void cm_runtime_reexec(char **argv);

/* cm_runtime_reexec for a run whose work is one mesh file of input_bytes
 * (< 0: unknown, e.g. standard input): below CM_RUNTIME_REEXEC_MIN_BYTES
 * the second exec (loading every library again, 7-12 ms measured) costs
 * more than huge pages and the BLAS kernels save on a mesh that small,
 * so the program runs as it is. */
#define CM_RUNTIME_REEXEC_MIN_BYTES (512L * 1024L)
void cm_runtime_reexec_for_input(char **argv, long long input_bytes);

/* Whether this process runs with glibc.malloc.hugetlb=1 (for reports). */
int cm_runtime_huge_pages(void);
#endif
