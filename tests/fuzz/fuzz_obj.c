/* fuzz_obj.c - libFuzzer harness for the OBJ reader and the topology checks:
 * any bytes must give either a mesh or a clean error, never a crash, a leak
 * or undefined behaviour. Odd-sized inputs are read with welding on so both
 * paths are covered; a mesh that reads is then checked as a disk.
 * Build with -DCM_FUZZ=ON (clang), or by hand:
 *   clang -g -O1 -fsanitize=fuzzer,address,undefined -D_DEFAULT_SOURCE -Icore \
 *     tests/fuzz/fuzz_obj.c core/io/obj.c core/mesh/mesh.c core/mesh/topology.c core/base/error.c core/mesh/tri.c -lm
 * and run it on a copy of tests/fuzz/corpus/obj. */
#include <stddef.h>
#include <stdint.h>
#include "circlemap.h"
#include "topology.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    cm_obj_options opts = {(int)(size & 1)};
    cm_mesh *mesh = NULL;
    cm_error err;
    if (cm_obj_read((const char *)data, size, &opts, &mesh, &err) == CM_OK) {
        cm_topology *topo = NULL;
        cm_topology_build(mesh, 1, &topo, &err);
        cm_topology_free(topo);
    }
    cm_mesh_free(mesh);
    return 0;
}
