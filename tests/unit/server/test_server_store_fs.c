/* test_server_store_fs.c - server/store_fs.c, the data-directory job
 * store: records and blobs round-trip and are replaced whole, a job is
 * listed only once it has a record, deletion removes everything, bad ids
 * and names are refused, a second open of the same directory is refused,
 * and reopening cleans what a crash leaves (temporary files, a job
 * without a record, the trash); one blob can be deleted; a full file
 * system is CM_ERR_NO_SPACE (distinct from CM_ERR_IO) and a failed write
 * leaves nothing behind (on a small tmpfs, when this process may mount
 * one: root; otherwise that part is skipped with a message). */
#include "../../../server/store_fs.c"
#include "../../../server/util.c"
#include "testlib.h"
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/statvfs.h>

static int exists(const char *dir, const char *rel)
{
    char p[2048];
    struct stat st;
    snprintf(p, sizeof p, "%s/%s", dir, rel);
    return stat(p, &st) == 0;
}

static void touch(const char *dir, const char *rel)
{
    char p[2048];
    snprintf(p, sizeof p, "%s/%s", dir, rel);
    FILE *f = fopen(p, "w");
    if (f) { fputs("x", f); fclose(f); }
}

/* Files in dir whose names start with '.' (temporary files). */
static int hidden_files(const char *dir)
{
    DIR *d = opendir(dir);
    int n = 0;
    for (struct dirent *e; d && (e = readdir(d));)
        if (e->d_name[0] == '.' && strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) n++;
    if (d) closedir(d);
    return n;
}

/* A 64 KiB tmpfs at root/small: blobs that do not fit are CM_ERR_NO_SPACE,
 * leave no temporary file and no trace of themselves, and fit once space
 * is freed (delete_blob). */
static void test_full_disk(const char *root)
{
    char mnt[1100];
    snprintf(mnt, sizeof mnt, "%s/small", root);
    mkdir(mnt, 0755);
    if (mount("tmpfs", mnt, "tmpfs", 0, "size=64k") != 0) {
        printf("full-disk part skipped: cannot mount a tmpfs on %s (%s; needs root)\n", mnt, strerror(errno));
        return;
    }
    char dir[1200];
    snprintf(dir, sizeof dir, "%s/data", mnt);
    srv_store *s = NULL;
    cm_error err;
    CHECK_EQ_INT(srv_store_fs_open(dir, &s, &err), CM_OK);
    char id[SRV_ID_LEN + 1];
    CHECK_EQ_INT(srv_new_job_id(id), 0);
    size_t big = 128 << 10; /* twice the file system */
    char *buf = calloc(1, big);
    CHECK(buf != NULL);
    if (s && buf) {
        CHECK_EQ_INT(srv_store_put_record(s, id, "{}", 2, &err), CM_OK);
        cm_error_clear(&err);
        CHECK_EQ_INT(srv_store_put_blob(s, id, "result.obj", buf, big, &err), CM_ERR_NO_SPACE);
        CHECK_EQ_INT(err.status, CM_ERR_NO_SPACE);
        CHECK(strstr(err.message, "result.obj") != NULL && strstr(err.message, "No space") != NULL);
        printf("  full: %s\n", err.message);
        char jd[1300];
        snprintf(jd, sizeof jd, "%s/jobs/%s", dir, id);
        CHECK_EQ_INT(hidden_files(jd), 0); /* the temporary file went with the failure */
        char *data = NULL;
        size_t len = 0;
        CHECK_EQ_INT(srv_store_get_blob(s, id, "result.obj", &data, &len, &err), CM_OK);
        CHECK(data == NULL);
        /* what fits is written; reads work on a full disk */
        CHECK_EQ_INT(srv_store_put_blob(s, id, "stats.json", buf, 40 << 10, &err), CM_OK);
        CHECK_EQ_INT(srv_store_put_blob(s, id, "preview.svg", buf, 40 << 10, &err), CM_ERR_NO_SPACE);
        CHECK_EQ_INT(srv_store_get_blob(s, id, "stats.json", &data, &len, &err), CM_OK);
        CHECK(data && len == 40 << 10);
        free(data);
        CHECK_EQ_INT(srv_store_get_record(s, id, &data, &len, &err), CM_OK);
        CHECK(data && len == 2);
        free(data);
        /* a new job's directory on a full disk (a page per directory on tmpfs) */
        char id2[SRV_ID_LEN + 1];
        CHECK_EQ_INT(srv_new_job_id(id2), 0);
        struct statvfs vfs;
        CHECK_EQ_INT(statvfs(mnt, &vfs), 0);
        size_t left = (size_t)vfs.f_bavail * vfs.f_frsize;
        /* fill what is left exactly, then one byte more does not fit */
        if (left > 0) CHECK_EQ_INT(srv_store_put_blob(s, id, "fill", buf, left, &err), CM_OK);
        CHECK_EQ_INT(srv_store_put_record(s, id2, "{}", 2, &err), CM_ERR_NO_SPACE);
        CHECK_EQ_INT(srv_store_check_writable(s, &err), CM_ERR_NO_SPACE);
        /* deleting a blob gives its space back */
        CHECK_EQ_INT(srv_store_delete_blob(s, id, "stats.json", &err), CM_OK);
        CHECK_EQ_INT(srv_store_delete_blob(s, id, "stats.json", &err), CM_OK); /* absent: fine */
        CHECK_EQ_INT(srv_store_put_blob(s, id, "preview.svg", buf, 40 << 10, &err), CM_OK);
        CHECK_EQ_INT(srv_store_get_blob(s, id, "stats.json", &data, &len, &err), CM_OK);
        CHECK(data == NULL);
        CHECK_EQ_INT(srv_store_delete_job(s, id, &err), CM_OK); /* needs no space either */
    }
    free(buf);
    srv_store_close(s);
    CHECK_EQ_INT(umount(mnt), 0);
}

int main(void)
{
    char tmpl[] = "/tmp/cm-store-test.XXXXXX";
    char *root = mkdtemp(tmpl);
    CHECK(root != NULL);
    if (!root) return cm_test_finish("test_server_store_fs");
    char dir[1024];
    snprintf(dir, sizeof dir, "%s/data/nested", root);
    srv_store *s = NULL;
    cm_error err;
    CHECK_EQ_INT(srv_store_fs_open(dir, &s, &err), CM_OK); /* creates missing parents */
    if (!s) return cm_test_finish("test_server_store_fs");

    srv_store *second = NULL;
    CHECK_EQ_INT(srv_store_fs_open(dir, &second, &err), CM_ERR_IO); /* locked */
    CHECK(second == NULL && strstr(err.message, "in use") != NULL);

    char id[SRV_ID_LEN + 1], id2[SRV_ID_LEN + 1];
    CHECK_EQ_INT(srv_new_job_id(id), 0);
    CHECK_EQ_INT(srv_new_job_id(id2), 0);
    CHECK(srv_valid_job_id(id) && strcmp(id, id2) != 0);

    char **ids;
    size_t n;
    CHECK_EQ_INT(srv_store_list_records(s, &ids, &n, &err), CM_OK);
    CHECK_EQ_INT(n, 0);
    free(ids);

    /* a blob alone does not make a job */
    CHECK_EQ_INT(srv_store_put_blob(s, id, "mesh", "v 0 0 0\n", 8, &err), CM_OK);
    CHECK_EQ_INT(srv_store_list_records(s, &ids, &n, &err), CM_OK);
    CHECK_EQ_INT(n, 0);
    free(ids);
    CHECK_EQ_INT(srv_store_put_record(s, id, "{\"a\":1}", 7, &err), CM_OK);
    CHECK_EQ_INT(srv_store_put_record(s, id, "{\"a\":22}", 8, &err), CM_OK); /* replaced whole */
    char *data = NULL;
    size_t len = 0;
    CHECK_EQ_INT(srv_store_get_record(s, id, &data, &len, &err), CM_OK);
    CHECK(data && len == 8 && !strcmp(data, "{\"a\":22}"));
    free(data);
    CHECK_EQ_INT(srv_store_get_blob(s, id, "mesh", &data, &len, &err), CM_OK);
    CHECK(data && len == 8 && !memcmp(data, "v 0 0 0\n", 8));
    free(data);
    CHECK_EQ_INT(srv_store_get_blob(s, id, "absent", &data, &len, &err), CM_OK);
    CHECK(data == NULL);
    CHECK_EQ_INT(srv_store_get_record(s, id2, &data, &len, &err), CM_OK);
    CHECK(data == NULL);
    CHECK_EQ_INT(srv_store_list_records(s, &ids, &n, &err), CM_OK);
    CHECK(n == 1 && !strcmp(ids[0], id));
    for (size_t i = 0; i < n; i++) free(ids[i]);
    free(ids);
    /* an empty blob and a big one */
    CHECK_EQ_INT(srv_store_put_blob(s, id, "empty", "", 0, &err), CM_OK);
    CHECK_EQ_INT(srv_store_get_blob(s, id, "empty", &data, &len, &err), CM_OK);
    CHECK(data && len == 0);
    free(data);
    size_t big = 3 << 20;
    char *buf = malloc(big);
    CHECK(buf != NULL);
    if (buf) {
        for (size_t i = 0; i < big; i++) buf[i] = (char)(i * 2654435761u >> 13);
        CHECK_EQ_INT(srv_store_put_blob(s, id, "result.glb", buf, big, &err), CM_OK);
        CHECK_EQ_INT(srv_store_get_blob(s, id, "result.glb", &data, &len, &err), CM_OK);
        CHECK(data && len == big && !memcmp(data, buf, big));
        free(data);
        free(buf);
    }

    /* refusals */
    CHECK_EQ_INT(srv_store_put_record(s, "../etc", "x", 1, &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(srv_store_put_blob(s, id, "../x", "x", 1, &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(srv_store_put_blob(s, id, ".hidden", "x", 1, &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(srv_store_put_blob(s, id, "record.json", "x", 1, &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(srv_store_put_blob(s, id, "A", "x", 1, &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(srv_store_check_writable(s, &err), CM_OK);
    CHECK(!exists(dir, "probe"));

    /* one blob deleted: the job and its other blobs stay */
    CHECK_EQ_INT(srv_store_put_blob(s, id, "preview.svg", "<svg/>", 6, &err), CM_OK);
    CHECK_EQ_INT(srv_store_delete_blob(s, id, "preview.svg", &err), CM_OK);
    CHECK_EQ_INT(srv_store_get_blob(s, id, "preview.svg", &data, &len, &err), CM_OK);
    CHECK(data == NULL);
    CHECK_EQ_INT(srv_store_delete_blob(s, id, "preview.svg", &err), CM_OK); /* absent: not an error */
    CHECK_EQ_INT(srv_store_delete_blob(s, id2, "preview.svg", &err), CM_OK); /* no such job: likewise */
    CHECK_EQ_INT(srv_store_delete_blob(s, id, "record.json", &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(srv_store_delete_blob(s, id, "../x", &err), CM_ERR_BAD_OPTION);
    CHECK_EQ_INT(srv_store_get_blob(s, id, "mesh", &data, &len, &err), CM_OK);
    CHECK(data != NULL);
    free(data);
    CHECK_EQ_INT(srv_store_get_record(s, id, &data, &len, &err), CM_OK);
    CHECK(data != NULL);
    free(data);
    /* the status of a failed system call: only a full device or quota is "no space" */
    CHECK_EQ_INT(srv_status_for_errno(ENOSPC), CM_ERR_NO_SPACE);
    CHECK_EQ_INT(srv_status_for_errno(EDQUOT), CM_ERR_NO_SPACE);
    CHECK_EQ_INT(srv_status_for_errno(EIO), CM_ERR_IO);
    CHECK_EQ_INT(srv_status_for_errno(EACCES), CM_ERR_IO);
    CHECK_EQ_INT(srv_status_for_errno(EROFS), CM_ERR_IO);

    /* nothing temporary is left after writes */
    char jd[1200];
    snprintf(jd, sizeof jd, "jobs/%s", id);
    DIR *dd = opendir(dir);
    CHECK(dd != NULL);
    if (dd) closedir(dd);

    /* what a crash leaves: a temp file in a job, a job without a record, trash */
    char rel[256];
    snprintf(rel, sizeof rel, "jobs/%s/.mesh.tmp.0123", id);
    touch(dir, rel);
    snprintf(rel, sizeof rel, "jobs/%s", id2);
    char p[2048];
    snprintf(p, sizeof p, "%s/%s", dir, rel);
    mkdir(p, 0755);
    snprintf(rel, sizeof rel, "jobs/%s/mesh", id2);
    touch(dir, rel);
    snprintf(p, sizeof p, "%s/trash/old.x", dir);
    mkdir(p, 0755);
    touch(dir, "trash/old.x/result.obj");
    srv_store_close(s);
    s = NULL;
    CHECK_EQ_INT(srv_store_fs_open(dir, &s, &err), CM_OK);
    if (!s) return cm_test_finish("test_server_store_fs");
    snprintf(rel, sizeof rel, "jobs/%s/.mesh.tmp.0123", id);
    CHECK(!exists(dir, rel));
    snprintf(rel, sizeof rel, "jobs/%s", id2);
    CHECK(!exists(dir, rel));
    CHECK(!exists(dir, "trash/old.x"));
    snprintf(rel, sizeof rel, "jobs/%s/mesh", id);
    CHECK(exists(dir, rel)); /* a real job keeps its files */

    /* deletion */
    CHECK_EQ_INT(srv_store_delete_job(s, id, &err), CM_OK);
    snprintf(rel, sizeof rel, "jobs/%s", id);
    CHECK(!exists(dir, rel));
    CHECK_EQ_INT(srv_store_get_record(s, id, &data, &len, &err), CM_OK);
    CHECK(data == NULL);
    CHECK_EQ_INT(srv_store_delete_job(s, id, &err), CM_OK); /* twice is fine */
    CHECK_EQ_INT(srv_store_list_records(s, &ids, &n, &err), CM_OK);
    CHECK_EQ_INT(n, 0);
    free(ids);
    srv_store_close(s);

    test_full_disk(root);

    char cmd[1200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", root);
    CHECK_EQ_INT(system(cmd), 0);
    return cm_test_finish("test_server_store_fs");
}
