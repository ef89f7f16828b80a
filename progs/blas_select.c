/* blas_select.c - OpenBLAS's kernels for this CPU, when it guessed wrong.
 *
 * Debian 12's OpenBLAS 0.3.21 (DYNAMIC_ARCH) recognises newer Xeons
 * (Cooper Lake, Sapphire Rapids) but has no kernel set for them and falls
 * back to the generic SSE3 "Prescott" kernels. CHOLMOD's supernodal
 * factorization spends its time in dgemm/dtrsm, and the Prescott dgemm is
 * about half as fast as the AVX-512 one here: measured on 363K faces,
 * the whole pipeline 22.0 / 21.5 s with the default kernels against
 * 19.4 / 17.6 s with OPENBLAS_CORETYPE=SkylakeX. OpenBLAS reads that
 * variable only when it is loaded, before main(), so the only way to
 * change kernels from inside the program is to set it and exec again
 * (runtime_env.c does, together with malloc's setting).
 *
 * Safety: only when the running core name is "Prescott" (the fallback, so
 * an explicit or correct choice is never overridden), only for kernels the
 * CPU supports (SkylakeX needs AVX-512 F/BW/DQ/VL, Haswell AVX2 + FMA),
 * never when OPENBLAS_CORETYPE is already set (which also stops a second
 * exec), and openblas_get_corename is looked up with dlsym, so with
 * another BLAS this does nothing.
 */
#include "blas_select.h"
#include <dlfcn.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

const char *cm_blas_kernels_wanted(void)
{
    if (getenv("OPENBLAS_CORETYPE") || getenv("CM_BLAS_KEEP")) return NULL;
    const char *(*corename)(void) = (const char *(*)(void))dlsym(RTLD_DEFAULT, "openblas_get_corename");
    if (!corename) return NULL;
    const char *name = corename();
    if (!name || strcasecmp(name, "prescott") != 0) return NULL;
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
        __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl"))
        return "SkylakeX";
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return "Haswell";
#endif
    return NULL;
}

/* CHOLMOD's supernodal factorization (SuiteSparse 5.12) opens an OpenMP
 * parallel region of 4 threads, fixed at its compile time, around the
 * zeroing and assembly of every supernode above 1024 entries. On meshes
 * those supernodes are small and many: the team's wake-ups and barriers
 * cost more than the work they share (measured, 1 BLAS thread: camelhead
 * 22.7K faces 0.50 -> 0.40 s end to end, energy stage 0.27 -> 0.21 s;
 * 363K faces with 2 BLAS threads 9.25 -> 8.21 s), and circlemapd's
 * workers, each factoring, would multiply the threads on two cores. A
 * user who sets any of the OpenMP variables that bound the team keeps the
 * choice.
 *
 * OpenBLAS's own pool goes to one thread too, unless OPENBLAS_NUM_THREADS
 * (or GOTO_NUM_THREADS, OMP_NUM_THREADS) is set: its second thread helps
 * the few large supernodes and then spins in sched_yield while the
 * program does everything else (31 % of all CPU samples at 1.45M faces,
 * perf), and on this 2-core machine that cost more than it gave. Measured
 * side by side (camelhead subdivided, natural boundary): 363K faces 5.39 /
 * 5.62 s with one thread against 6.95 / 7.11 s with two (with
 * OPENBLAS_THREAD_TIMEOUT=4, less spinning, still 6.11 s); 1.45M faces
 * 30.5 s against 35.2 s. */
static atomic_int omp_serialized; /* cm_openmp_serialize chose teams of one */

void cm_openmp_serialize(void)
{
    if (getenv("CM_BLAS_KEEP")) return;
    if (!getenv("OPENBLAS_NUM_THREADS") && !getenv("GOTO_NUM_THREADS") && !getenv("OMP_NUM_THREADS")) {
        void (*set_threads)(int) = (void (*)(int))dlsym(RTLD_DEFAULT, "openblas_set_num_threads");
        if (set_threads) set_threads(1);
        /* One thread asked for, the pool that OpenBLAS's pthread build
         * started when it was loaded (cores - 1 threads) still spins in
         * sched_yield until its timeout: 19 % of all samples of a camelhead
         * run under perf, on the core that Newton's second half of edges
         * (cm_run_halves) wants. blas_thread_shutdown_ (exported; OpenBLAS
         * calls it before fork) ends those threads; with one thread no
         * call starts them again. */
        void (*shutdown)(void) = (void (*)(void))dlsym(RTLD_DEFAULT, "blas_thread_shutdown_");
        if (set_threads && shutdown) shutdown();
    }
    if (getenv("OMP_MAX_ACTIVE_LEVELS") || getenv("OMP_THREAD_LIMIT") || getenv("OMP_NUM_THREADS")) return;
    void (*set_levels)(int) = (void (*)(int))dlsym(RTLD_DEFAULT, "omp_set_max_active_levels");
    if (set_levels) set_levels(0); /* no active parallel region: teams of one */
    atomic_store(&omp_serialized, 1);
}

/* libgomp's entry for every `#pragma omp parallel`, replaced here (the
 * executable's definition is the one CHOLMOD's reference binds to). With
 * teams of one, libgomp still allocates, initialises and frees a team per
 * region: CHOLMOD opens one per large supernode, about 350K regions on
 * 90.8K faces and millions on 1M, and perf put 6-7 % of all CPU samples
 * on 1M faces in that (libgomp's team set-up, memalign / free /
 * malloc_consolidate, their mutexes). A region outside any parallel
 * region runs its body on the calling thread, where omp_get_num_threads()
 * is 1 and omp_get_thread_num() 0, exactly as in a team of one (CHOLMOD's
 * bodies divide their loops by those two), so once cm_openmp_serialize has
 * chosen teams of one the body is called directly; before that, or when
 * the user kept OpenMP's threads, libgomp's own GOMP_parallel runs. */
typedef void (*gomp_parallel_fn)(void (*)(void *), void *, unsigned, unsigned);

void GOMP_parallel(void (*fn)(void *), void *data, unsigned num_threads, unsigned flags)
{
    if (atomic_load(&omp_serialized)) {
        fn(data);
        return;
    }
    static _Atomic(gomp_parallel_fn) next;
    gomp_parallel_fn real = atomic_load(&next);
    if (!real) {
        real = (gomp_parallel_fn)dlsym(RTLD_NEXT, "GOMP_parallel");
        if (!real) {
            fn(data); /* no libgomp: no other team to form */
            return;
        }
        atomic_store(&next, real);
    }
    real(fn, data, num_threads, flags);
}

const char *cm_blas_core_name(void)
{
    const char *(*corename)(void) = (const char *(*)(void))dlsym(RTLD_DEFAULT, "openblas_get_corename");
    const char *name = corename ? corename() : NULL;
    return name ? name : "not OpenBLAS";
}

int cm_blas_threads(void)
{
    int (*get)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "openblas_get_num_threads");
    return get ? get() : -1;
}
