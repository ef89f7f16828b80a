/* test_fuzz_corpus.c - replays the stored fuzz corpus (tests/fuzz/corpus/obj)
 * through the same calls as tests/fuzz/fuzz_obj.c, so that every input the
 * fuzzer once found interesting stays a regression test under the normal
 * (sanitizer) build. Each file must either read or fail with a status and a
 * message; a mesh that reads goes through cm_topology_build(require_disk=1),
 * which must likewise succeed or refuse cleanly. The multipart corpus
 * (tests/fuzz/corpus/multipart) goes through fuzz_multipart.c's own entry
 * point, which traps on a broken promise. Needs CM_SOURCE_DIR (set by
 * ctest); exits 77 without it. */
#include "../../fuzz/fuzz_multipart.c"
#include "testlib.h"
#include "circlemap.h"
#include "topology.h"
#include <dirent.h>
#include <string.h>

/* A failure must say why: status set, a non-empty message. */
static void check_error(cm_status s, const cm_error *e, const char *file, const char *what)
{
    CHECK(s < 0 && s >= CM_ERR_INTERNAL);
    CHECK(s != CM_ERR_INTERNAL && s != CM_ERR_NOMEM);
    CHECK_EQ_INT(e->status, s);
    CHECK(e->message[0] != 0);
    printf("  %-32s %-9s %s: %s\n", file, what, cm_status_name(s), e->message);
}

int main(void)
{
    const char *src = getenv("CM_SOURCE_DIR");
    if (!src) {
        printf("CM_SOURCE_DIR not set: skipped\n");
        return CM_TEST_SKIP;
    }
    char dir[1024], path[2048];
    snprintf(dir, sizeof dir, "%s/tests/fuzz/corpus/obj", src);
    DIR *d = opendir(dir);
    CHECK(d != NULL);
    int files = 0, meshes = 0, disks = 0;
    for (struct dirent *de; d && (de = readdir(d));) {
        if (de->d_name[0] == '.') continue;
        snprintf(path, sizeof path, "%s/%s", dir, de->d_name);
        size_t len = 0;
        char *text = cm_test_read_file(path, &len);
        CHECK(text != NULL);
        if (!text) continue;
        /* An exactly-sized copy: reading past len is caught by ASan. */
        char *buf = malloc(len ? len : 1);
        memcpy(buf, text, len);
        free(text);
        files++;
        cm_obj_options opts = {(int)(len & 1)};
        cm_mesh *mesh = (cm_mesh *)&mesh;
        cm_error err;
        cm_status s = cm_obj_read(buf, len, &opts, &mesh, &err);
        if (s != CM_OK) {
            CHECK(mesh == NULL);
            mesh = NULL;
            check_error(s, &err, de->d_name, "read");
        } else {
            meshes++;
            CHECK(cm_mesh_vertex_count(mesh) > 0 && cm_mesh_triangle_count(mesh) > 0);
            cm_topology *topo = NULL;
            s = cm_topology_build(mesh, 1, &topo, &err);
            if (s != CM_OK) {
                CHECK(topo == NULL);
                check_error(s, &err, de->d_name, "topology");
            } else {
                disks++;
                CHECK(topo->loops == 1 && topo->euler == 1 && topo->n_boundary >= 3);
                printf("  %-32s disk, %d boundary vertices\n", de->d_name, topo->n_boundary);
            }
            cm_topology_free(topo);
        }
        cm_mesh_free(mesh);
        free(buf);
    }
    if (d) closedir(d);
    CHECK(files >= 8);
    printf("fuzz corpus: %d files, %d read, %d disks\n", files, meshes, disks);

    snprintf(dir, sizeof dir, "%s/tests/fuzz/corpus/multipart", src);
    d = opendir(dir);
    CHECK(d != NULL);
    files = 0;
    for (struct dirent *de; d && (de = readdir(d));) {
        if (de->d_name[0] == '.') continue;
        snprintf(path, sizeof path, "%s/%s", dir, de->d_name);
        size_t len = 0;
        char *text = cm_test_read_file(path, &len);
        CHECK(text != NULL);
        if (!text) continue;
        LLVMFuzzerTestOneInput((const uint8_t *)text, len); /* copies what it reads: exact sizes */
        free(text);
        files++;
    }
    if (d) closedir(d);
    CHECK(files >= 8);
    printf("multipart corpus: %d files\n", files);
    return cm_test_finish("fuzz_corpus");
}
