/* blas_select.h - choose OpenBLAS's CPU kernels when it fell back to the
 * generic ones, and its and OpenMP's threads (see blas_select.c). For the
 * programs' main(), not for the library's callers. */
#ifndef CM_BLAS_SELECT_H
#define CM_BLAS_SELECT_H

/* The OPENBLAS_CORETYPE to run with, or NULL to keep the kernels: if
 * OpenBLAS is the BLAS, runs its generic "Prescott" kernels, the CPU has
 * AVX-512 (or AVX2 + FMA) and the user has not set OPENBLAS_CORETYPE,
 * "SkylakeX" (or "Haswell"). CM_BLAS_KEEP=1: NULL. OpenBLAS reads the
 * variable only when it is loaded: cm_runtime_reexec (runtime_env.h) sets
 * it and re-executes the program. Static string. */
const char *cm_blas_kernels_wanted(void);

/* Makes every OpenMP parallel region run with one thread (CHOLMOD's,
 * whose fixed 4-thread teams cost more than they gain on mesh matrices;
 * see blas_select.c), unless OMP_NUM_THREADS, OMP_THREAD_LIMIT or
 * OMP_MAX_ACTIVE_LEVELS is set, and OpenBLAS's thread pool to one thread
 * unless OPENBLAS_NUM_THREADS, GOTO_NUM_THREADS or OMP_NUM_THREADS is set.
 * CM_BLAS_KEEP=1 disables both. Process-wide: for the programs' main(),
 * after cm_runtime_reexec, before threads start. */
void cm_openmp_serialize(void);

/* libgomp's entry point for a parallel region, defined in blas_select.c so
 * that CHOLMOD's regions bind to it: after cm_openmp_serialize it runs the
 * region's body on the calling thread (no team is built), otherwise it
 * hands over to libgomp's own. Not called by the project itself. */
void GOMP_parallel(void (*fn)(void *), void *data, unsigned num_threads, unsigned flags);

/* OpenBLAS's thread count, or -1 when the BLAS is not OpenBLAS. */
int cm_blas_threads(void);

/* OpenBLAS's kernel set (e.g. "SkylakeX"), or "not OpenBLAS"; static. */
const char *cm_blas_core_name(void);
#endif
