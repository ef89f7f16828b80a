/* store_fs.c - the job store on a local directory (see store.h).
 *
 * Layout:
 *   DIR/lock                  flock()ed while a daemon owns DIR
 *   DIR/jobs/<id>/record.json the job's record: its existence is the job's
 *   DIR/jobs/<id>/<blob>      mesh upload, results, statistics, preview
 *   DIR/trash/                jobs being deleted
 *
 * Every write is the classic sequence: write a temporary ".<name>.tmp.<r>"
 * in the target's directory, fsync it, rename it over the target (atomic
 * on POSIX file systems), fsync the directory so the rename itself is on
 * disk. A new job directory is fsynced into DIR/jobs before anything is
 * written in it. Deletion renames the job directory into DIR/trash (one
 * atomic step, then an fsync of DIR/jobs) and only then removes the files,
 * so a crash half-way through never leaves a job with some blobs missing.
 * On open, leftovers are cleaned: the trash, temporary files, and job
 * directories without a record (a crash while a job was being submitted:
 * the client never got its 202, so nothing is lost).
 *
 * A full file system (ENOSPC, or EDQUOT for a quota) is CM_ERR_NO_SPACE, not
 * CM_ERR_IO, wherever a write can meet it (creating, writing, syncing or
 * renaming the temporary file, making a job directory): the daemon answers
 * 507 and retries a job's results later instead of failing it for good. A
 * failed write removes its temporary file, so it gives back what it took.
 * Reads need no space, so finished results are served on a full disk.
 */
#include "store.h"
#include "circlemap_error.h"
#include "util.h"
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#define RECORD_NAME "record.json"

typedef struct fs_store {
    char *dir;
    int dir_fd, jobs_fd, trash_fd, lock_fd;
} fs_store;

static int valid_blob_name(const char *s)
{
    size_t n = strlen(s);
    if (n == 0 || n > 64 || s[0] == '.') return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-'))
            return 0;
    }
    return 1;
}

static cm_status check_id(const char *id, cm_error *err)
{
    if (!srv_valid_job_id(id)) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "store: bad job id");
    return CM_OK;
}

/* Write all of buf to fd. */
static int write_all(int fd, const void *buf, size_t len)
{
    const char *p = buf;
    while (len > 0) {
        ssize_t n = write(fd, p, len);
        if (n < 0) {
            if (errno == EINTR) continue;
            return -1;
        }
        p += n;
        len -= (size_t)n;
    }
    return 0;
}

/* Atomically replace dirfd/name with data: temp file, fsync, rename, fsync dir. */
static cm_status write_atomic(int dirfd, const char *what, const char *name, const void *data,
                              size_t len, cm_error *err)
{
    uint8_t r[6];
    char rhex[13], tmp[128];
    if (srv_random_bytes(r, sizeof r) != 0) return cm_fail(err, CM_ERR_IO, 0, -1, "%s: no randomness", what);
    srv_hex(r, sizeof r, rhex);
    snprintf(tmp, sizeof tmp, ".%s.tmp.%s", name, rhex);
    int fd = openat(dirfd, tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) {
        int e = errno;
        return cm_fail(err, srv_status_for_errno(e), 0, -1, "%s: cannot create %s: %s", what, tmp, strerror(e));
    }
    if (write_all(fd, data, len) != 0 || fsync(fd) != 0) {
        int e = errno;
        close(fd);
        unlinkat(dirfd, tmp, 0);
        return cm_fail(err, srv_status_for_errno(e), 0, -1, "%s: cannot write %s (%zu bytes): %s", what, name, len,
                       strerror(e));
    }
    if (close(fd) != 0) {
        int e = errno;
        unlinkat(dirfd, tmp, 0);
        return cm_fail(err, srv_status_for_errno(e), 0, -1, "%s: cannot close %s: %s", what, name, strerror(e));
    }
    if (renameat(dirfd, tmp, dirfd, name) != 0) {
        int e = errno;
        unlinkat(dirfd, tmp, 0);
        return cm_fail(err, srv_status_for_errno(e), 0, -1, "%s: cannot rename %s: %s", what, name, strerror(e));
    }
    if (fsync(dirfd) != 0) {
        int e = errno;
        return cm_fail(err, srv_status_for_errno(e), 0, -1, "%s: cannot sync the directory of %s: %s", what, name,
                       strerror(e));
    }
    return CM_OK;
}

/* Read dirfd/name whole; *data NULL when it does not exist. */
static cm_status read_whole(int dirfd, const char *what, const char *name, char **data, size_t *len,
                            cm_error *err)
{
    *data = NULL;
    if (len) *len = 0;
    int fd = openat(dirfd, name, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        if (errno == ENOENT) return CM_OK;
        return cm_fail(err, CM_ERR_IO, 0, -1, "%s: cannot open %s: %s", what, name, strerror(errno));
    }
    struct stat st;
    if (fstat(fd, &st) != 0) {
        int e = errno;
        close(fd);
        return cm_fail(err, CM_ERR_IO, 0, -1, "%s: cannot stat %s: %s", what, name, strerror(e));
    }
    size_t n = (size_t)st.st_size;
    char *buf = malloc(n + 1);
    if (!buf) {
        close(fd);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "%s: no memory for %s (%zu bytes)", what, name, n);
    }
    size_t got = 0;
    while (got < n) {
        ssize_t k = read(fd, buf + got, n - got);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) break;
        got += (size_t)k;
    }
    close(fd);
    if (got != n) {
        free(buf);
        return cm_fail(err, CM_ERR_IO, 0, -1, "%s: short read of %s (%zu of %zu bytes)", what, name, got, n);
    }
    buf[n] = 0;
    *data = buf;
    if (len) *len = n;
    return CM_OK;
}

/* Open the job's directory, creating it (and syncing DIR/jobs) if asked. */
static int open_job_dir(fs_store *s, const char *id, int create)
{
    if (create) {
        if (mkdirat(s->jobs_fd, id, 0755) == 0) {
            if (fsync(s->jobs_fd) != 0) return -1;
        } else if (errno != EEXIST) {
            return -1;
        }
    }
    return openat(s->jobs_fd, id, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
}

/* Remove every file of a directory, then the directory itself. */
static void remove_tree(int parent_fd, const char *name)
{
    int fd = openat(parent_fd, name, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        DIR *d = fdopendir(fd);
        if (d) {
            struct dirent *e;
            while ((e = readdir(d)) != NULL) {
                if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
                if (unlinkat(fd, e->d_name, 0) != 0 && errno == EISDIR) remove_tree(fd, e->d_name);
            }
            closedir(d); /* closes fd */
        } else {
            close(fd);
        }
    }
    unlinkat(parent_fd, name, AT_REMOVEDIR);
}

static cm_status fs_put_record(void *impl, const char *id, const char *data, size_t len, cm_error *err)
{
    fs_store *s = impl;
    cm_status st = check_id(id, err);
    if (st) return st;
    int fd = open_job_dir(s, id, 1);
    if (fd < 0) {
        int e = errno;
        return cm_fail(err, srv_status_for_errno(e), 0, -1, "store: job %s: cannot create its directory: %s", id,
                       strerror(e));
    }
    st = write_atomic(fd, "store: record", RECORD_NAME, data, len, err);
    close(fd);
    return st;
}

static cm_status fs_get_record(void *impl, const char *id, char **data, size_t *len, cm_error *err)
{
    fs_store *s = impl;
    *data = NULL;
    cm_status st = check_id(id, err);
    if (st) return st;
    int fd = open_job_dir(s, id, 0);
    if (fd < 0) {
        if (errno == ENOENT) return CM_OK;
        return cm_fail(err, CM_ERR_IO, 0, -1, "store: job %s: %s", id, strerror(errno));
    }
    st = read_whole(fd, "store: record", RECORD_NAME, data, len, err);
    close(fd);
    return st;
}

static cm_status fs_list_records(void *impl, char ***ids, size_t *n, cm_error *err)
{
    fs_store *s = impl;
    *ids = NULL;
    *n = 0;
    int fd = openat(s->jobs_fd, ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    DIR *d = fd >= 0 ? fdopendir(fd) : NULL;
    if (!d) {
        if (fd >= 0) close(fd);
        return cm_fail(err, CM_ERR_IO, 0, -1, "store: cannot list %s/jobs: %s", s->dir, strerror(errno));
    }
    size_t cap = 0;
    char **out = NULL;
    struct dirent *e;
    cm_status st = CM_OK;
    while ((e = readdir(d)) != NULL) {
        if (!srv_valid_job_id(e->d_name)) continue;
        struct stat sb;
        char path[sizeof e->d_name + sizeof RECORD_NAME + 2];
        snprintf(path, sizeof path, "%s/%s", e->d_name, RECORD_NAME);
        if (fstatat(s->jobs_fd, path, &sb, 0) != 0) continue;
        if (*n == cap) {
            cap = cap ? 2 * cap : 64;
            char **grown = realloc(out, cap * sizeof *out);
            if (!grown) { st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "store: no memory listing jobs"); break; }
            out = grown;
        }
        out[*n] = strdup(e->d_name);
        if (!out[*n]) { st = cm_fail(err, CM_ERR_NOMEM, 0, -1, "store: no memory listing jobs"); break; }
        (*n)++;
    }
    closedir(d);
    if (st) {
        for (size_t i = 0; i < *n; i++) free(out[i]);
        free(out);
        *n = 0;
        return st;
    }
    *ids = out;
    return CM_OK;
}

static cm_status fs_put_blob(void *impl, const char *id, const char *name, const void *data,
                             size_t len, cm_error *err)
{
    fs_store *s = impl;
    cm_status st = check_id(id, err);
    if (st) return st;
    if (!valid_blob_name(name) || !strcmp(name, RECORD_NAME))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "store: bad blob name '%s'", name);
    int fd = open_job_dir(s, id, 1);
    if (fd < 0) {
        int e = errno;
        return cm_fail(err, srv_status_for_errno(e), 0, -1, "store: job %s: cannot create its directory: %s", id,
                       strerror(e));
    }
    st = write_atomic(fd, "store: blob", name, data, len, err);
    close(fd);
    return st;
}

static cm_status fs_get_blob(void *impl, const char *id, const char *name, char **data, size_t *len,
                             cm_error *err)
{
    fs_store *s = impl;
    *data = NULL;
    cm_status st = check_id(id, err);
    if (st) return st;
    if (!valid_blob_name(name)) return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "store: bad blob name '%s'", name);
    int fd = open_job_dir(s, id, 0);
    if (fd < 0) {
        if (errno == ENOENT) return CM_OK;
        return cm_fail(err, CM_ERR_IO, 0, -1, "store: job %s: %s", id, strerror(errno));
    }
    st = read_whole(fd, "store: blob", name, data, len, err);
    close(fd);
    return st;
}

static cm_status fs_delete_blob(void *impl, const char *id, const char *name, cm_error *err)
{
    fs_store *s = impl;
    cm_status st = check_id(id, err);
    if (st) return st;
    if (!valid_blob_name(name) || !strcmp(name, RECORD_NAME))
        return cm_fail(err, CM_ERR_BAD_OPTION, 0, -1, "store: bad blob name '%s'", name);
    int fd = open_job_dir(s, id, 0);
    if (fd < 0) {
        if (errno == ENOENT) return CM_OK;
        return cm_fail(err, CM_ERR_IO, 0, -1, "store: job %s: %s", id, strerror(errno));
    }
    if (unlinkat(fd, name, 0) != 0) {
        int e = errno;
        close(fd);
        if (e == ENOENT) return CM_OK;
        return cm_fail(err, CM_ERR_IO, 0, -1, "store: job %s: cannot remove %s: %s", id, name, strerror(e));
    }
    /* the unlink on disk before the caller counts on the blob being gone */
    int rc = fsync(fd);
    int e = errno;
    close(fd);
    if (rc != 0) return cm_fail(err, CM_ERR_IO, 0, -1, "store: job %s: cannot sync its directory: %s", id, strerror(e));
    return CM_OK;
}

static cm_status fs_delete_job(void *impl, const char *id, cm_error *err)
{
    fs_store *s = impl;
    cm_status st = check_id(id, err);
    if (st) return st;
    uint8_t r[6];
    char rhex[13], dst[SRV_ID_LEN + 16];
    if (srv_random_bytes(r, sizeof r) != 0) return cm_fail(err, CM_ERR_IO, 0, -1, "store: no randomness");
    srv_hex(r, sizeof r, rhex);
    snprintf(dst, sizeof dst, "%s.%s", id, rhex);
    if (renameat(s->jobs_fd, id, s->trash_fd, dst) != 0) {
        if (errno == ENOENT) return CM_OK;
        return cm_fail(err, CM_ERR_IO, 0, -1, "store: job %s: cannot move it to the trash: %s", id, strerror(errno));
    }
    if (fsync(s->jobs_fd) != 0)
        return cm_fail(err, CM_ERR_IO, 0, -1, "store: job %s: cannot sync %s/jobs: %s", id, s->dir, strerror(errno));
    remove_tree(s->trash_fd, dst);
    return CM_OK;
}

static cm_status fs_check_writable(void *impl, cm_error *err)
{
    fs_store *s = impl;
    static const char probe[] = "probe\n";
    cm_status st = write_atomic(s->dir_fd, "store: probe", "probe", probe, sizeof probe - 1, err);
    if (st) return st;
    unlinkat(s->dir_fd, "probe", 0);
    return CM_OK;
}

static void fs_close(void *impl)
{
    fs_store *s = impl;
    if (!s) return;
    if (s->jobs_fd >= 0) close(s->jobs_fd);
    if (s->trash_fd >= 0) close(s->trash_fd);
    if (s->dir_fd >= 0) close(s->dir_fd);
    if (s->lock_fd >= 0) close(s->lock_fd); /* releases the flock */
    free(s->dir);
    free(s);
}

static const srv_store_ops FS_OPS = {
    "dir", fs_put_record, fs_get_record, fs_list_records, fs_put_blob,
    fs_get_blob, fs_delete_blob, fs_delete_job, fs_check_writable, fs_close,
    NULL, NULL, /* one daemon per directory: nothing to fence */
};

void srv_store_close(srv_store *s)
{
    if (!s) return;
    s->ops->close(s->impl);
    free(s);
}

/* mkdir -p for the data directory itself. */
static int mkdir_p(const char *path)
{
    char buf[1024];
    size_t n = strlen(path);
    if (n == 0 || n >= sizeof buf) return -1;
    memcpy(buf, path, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (buf[i] == '/' || buf[i] == 0) {
            char c = buf[i];
            buf[i] = 0;
            if (mkdir(buf, 0755) != 0 && errno != EEXIST) return -1;
            buf[i] = c;
        }
    }
    return 0;
}

static int open_subdir(int dirfd, const char *name)
{
    if (mkdirat(dirfd, name, 0755) != 0 && errno != EEXIST) return -1;
    return openat(dirfd, name, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
}

/* Empty the trash; in each job directory remove temporary files, and remove
 * job directories that have no record. */
static void clean_up(fs_store *s)
{
    int fd = openat(s->trash_fd, ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    DIR *d = fd >= 0 ? fdopendir(fd) : NULL;
    if (d) {
        struct dirent *e;
        while ((e = readdir(d)) != NULL)
            if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) remove_tree(s->trash_fd, e->d_name);
        closedir(d);
    } else if (fd >= 0) {
        close(fd);
    }
    fd = openat(s->jobs_fd, ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    d = fd >= 0 ? fdopendir(fd) : NULL;
    if (!d) {
        if (fd >= 0) close(fd);
        return;
    }
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
        if (e->d_name[0] == '.') { unlinkat(s->jobs_fd, e->d_name, 0); continue; }
        if (!srv_valid_job_id(e->d_name)) continue; /* not ours: leave it alone */
        int jfd = openat(s->jobs_fd, e->d_name, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (jfd < 0) continue;
        struct stat sb;
        if (fstatat(jfd, RECORD_NAME, &sb, 0) != 0) {
            close(jfd);
            remove_tree(s->jobs_fd, e->d_name);
            continue;
        }
        DIR *jd = fdopendir(jfd);
        if (!jd) { close(jfd); continue; }
        struct dirent *f;
        while ((f = readdir(jd)) != NULL)
            if (f->d_name[0] == '.' && strstr(f->d_name, ".tmp.")) unlinkat(dirfd(jd), f->d_name, 0);
        closedir(jd);
    }
    closedir(d);
    fsync(s->jobs_fd);
}

cm_status srv_store_fs_open(const char *dir, srv_store **out, cm_error *err)
{
    *out = NULL;
    if (mkdir_p(dir) != 0)
        return cm_fail(err, CM_ERR_IO, 0, -1, "store: cannot create the data directory %s: %s", dir, strerror(errno));
    fs_store *s = calloc(1, sizeof *s);
    srv_store *st = calloc(1, sizeof *st);
    if (!s || !st || !(s->dir = strdup(dir))) {
        free(s ? s->dir : NULL);
        free(s);
        free(st);
        return cm_fail(err, CM_ERR_NOMEM, 0, -1, "store: out of memory");
    }
    s->jobs_fd = s->trash_fd = s->lock_fd = -1;
    s->dir_fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    cm_status rc = CM_OK;
    if (s->dir_fd < 0) {
        rc = cm_fail(err, CM_ERR_IO, 0, -1, "store: cannot open %s: %s", dir, strerror(errno));
        goto fail;
    }
    s->lock_fd = openat(s->dir_fd, "lock", O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (s->lock_fd < 0) {
        rc = cm_fail(err, CM_ERR_IO, 0, -1, "store: cannot create %s/lock: %s", dir, strerror(errno));
        goto fail;
    }
    if (flock(s->lock_fd, LOCK_EX | LOCK_NB) != 0) {
        rc = cm_fail(err, CM_ERR_IO, 0, -1, "store: %s is in use by another circlemapd (%s/lock is locked)",
                     dir, dir);
        goto fail;
    }
    s->jobs_fd = open_subdir(s->dir_fd, "jobs");
    s->trash_fd = open_subdir(s->dir_fd, "trash");
    if (s->jobs_fd < 0 || s->trash_fd < 0) {
        rc = cm_fail(err, CM_ERR_IO, 0, -1, "store: cannot create %s/jobs or %s/trash: %s", dir, dir, strerror(errno));
        goto fail;
    }
    fsync(s->dir_fd);
    clean_up(s);
    st->ops = &FS_OPS;
    st->impl = s;
    *out = st;
    return CM_OK;
fail:
    fs_close(s);
    free(st);
    return rc;
}
