/* circlemap_memory.h - how much memory cm_parameterize will need, told from
 * the mesh's size and the options before anything runs, so that a caller
 * (circlemapd's queue, circlemap --dry-run) can decide whether a run fits.
 *
 * The model is fitted to measured peaks (VmHWM of the CLI; the README's
 * "Memory budget" has the table, memory_model.c the classes) and is meant
 * as an upper bound: for every measured mesh and option set it is above
 * the peak (by 6-25 % on meshes of 200K faces and more), so that a budget
 * made of estimates is not exceeded and not much wasted. The peak grows a
 * little faster than the faces (the sparse Cholesky factors of the
 * Newton and angle systems fill in like n log n on a surface), so the
 * per-face cost rises with log2 of the faces.
 *
 *   cm_memory_estimate(faces, opts)   bytes the run adds to a process: the
 *                                     mesh, every stage's arrays, the
 *                                     factors, the result
 *   cm_memory_estimate_file(...)      the same with the file read and the
 *                                     result written (CLI, daemon worker)
 *   CM_MEMORY_PROCESS_BASE            what a program linked with the
 *                                     library takes before any mesh
 *
 * The vertex count is not an input: on the meshes measured, more vertices
 * per face (strips: V/F 0.75 against a grid's 0.5) needed less memory,
 * not more, since a strip's factors fill in less. What does matter is the
 * boundary kind (a disk can cost 2.4 times the natural boundary, when the
 * angle QP falls back to its interior point) and the triangulation (see
 * memory_model.c).
 */
#ifndef CM_MEMORY_MODEL_H
#define CM_MEMORY_MODEL_H
#include "circlemap.h"
#include <stdint.h>

/* Resident bytes of the CLI (or the daemon) before it reads a mesh: the
 * code, CHOLMOD, OpenBLAS, libc. */
#define CM_MEMORY_PROCESS_BASE (10LL << 20) /* measured: 9.2 MiB, a 256-face run */

/* Upper bound of the bytes a cm_parameterize run on a mesh of `faces`
 * triangles adds to the process's peak (the mesh itself included). opts
 * may be NULL (the defaults). faces <= 0 gives the model's constant. */
int64_t cm_memory_estimate(int64_t faces, const cm_options *opts);

/* The same for a program that reads a file of `file_bytes` (OBJ, or glTF
 * when gltf is nonzero), maps it and writes the result, as the CLI and a
 * circlemapd worker do: the run plus the file's bytes as read and the
 * result's buffers (an OBJ result is text with a vt line per vertex,
 * about twice its input; a glTF document is kept through the run and
 * written again). Counted whole, as if they were all alive at the peak:
 * after the run the pipeline's freed memory is not always given back to
 * the system, so the buffers written then can come on top of it. */
int64_t cm_memory_estimate_file(int64_t faces, const cm_options *opts, int64_t file_bytes, int gltf);
#endif
