// SPDX-License-Identifier: MIT
/* save_stepper.so: an LD_PRELOAD library for the power-cut test that stops a process (SIGSTOP) right
 * after each step of a save under a directory: after a write to a file there, after an fsync of a file
 * or of the directory, after a rename or an unlink there. The test cuts the power (or marks the write
 * log) while the process stands between two steps, then lets it go on with SIGCONT. Nothing else
 * changes: each call is libc's own, made first and its result returned.
 *
 * Environment: ACCELD_STEP_UNDER, the directory (its path and everything under it); ACCELD_STEP_LOG,
 * a file to which each stop first appends a line "after CALL PATH = RESULT". It stops only while that
 * file exists (the test creates it for the operations it steps through), and never without both.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/syscall.h>
#include <unistd.h>

/* Whether a path (absolute, or relative to the working directory) is the directory or under it. */
static int under(const char* path)
{
    const char* dir = getenv("ACCELD_STEP_UNDER");
    if (dir == NULL || path == NULL || getenv("ACCELD_STEP_LOG") == NULL)
        return 0;
    char absolute[4096];
    if (path[0] != '/') {
        char cwd[2048];
        if (getcwd(cwd, sizeof cwd) == NULL)
            return 0;
        snprintf(absolute, sizeof absolute, "%s/%s", cwd, path);
        path = absolute;
    }
    size_t n = strlen(dir);
    while (n > 1 && dir[n - 1] == '/')
        n--;
    return strncmp(path, dir, n) == 0 && (path[n] == '\0' || path[n] == '/');
}

static int fd_path(int fd, char* out, size_t size)
{
    char link[64];
    snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
    const ssize_t n = readlink(link, out, size - 1);
    if (n < 0)
        return 0;
    out[n] = '\0';
    return 1;
}

/* Appends the step to the log with raw system calls (never through the wrappers here), then stops. */
static void stop_after(const char* call, const char* path, long result)
{
    const int saved = errno;
    const int fd
        = (int)syscall(SYS_openat, AT_FDCWD, getenv("ACCELD_STEP_LOG"), O_WRONLY | O_APPEND | O_CLOEXEC);
    if (fd >= 0) {
        char line[4200];
        const int len = snprintf(line, sizeof line, "after %s %s = %ld\n", call, path, result);
        syscall(SYS_write, fd, line, len > 0 && (size_t)len < sizeof line ? (size_t)len : 0);
        syscall(SYS_close, fd);
        raise(SIGSTOP);
    }
    errno = saved;
}

typedef ssize_t (*write_fn)(int, const void*, size_t);
typedef int (*fsync_fn)(int);
typedef int (*rename_fn)(const char*, const char*);
typedef int (*unlink_fn)(const char*);

/* libc's own function of that name, the next one after this library. */
static void* next(const char* name)
{
    void* f = dlsym(RTLD_NEXT, name);
    if (f == NULL)
        abort();
    return f;
}

ssize_t write(int fd, const void* buf, size_t count)
{
    static write_fn real;
    if (real == NULL)
        real = (write_fn)next("write");
    const ssize_t n = real(fd, buf, count);
    char path[4096];
    if (fd > 2 && fd_path(fd, path, sizeof path) && under(path))
        stop_after("write", path, (long)n);
    return n;
}

int fsync(int fd)
{
    static fsync_fn real;
    if (real == NULL)
        real = (fsync_fn)next("fsync");
    const int rc = real(fd);
    char path[4096];
    if (fd_path(fd, path, sizeof path) && under(path))
        stop_after("fsync", path, rc);
    return rc;
}

int rename(const char* from, const char* to)
{
    static rename_fn real;
    if (real == NULL)
        real = (rename_fn)next("rename");
    const int rc = real(from, to);
    if (under(to))
        stop_after("rename", to, rc);
    return rc;
}

int unlink(const char* path)
{
    static unlink_fn real;
    if (real == NULL)
        real = (unlink_fn)next("unlink");
    const int rc = real(path);
    if (under(path))
        stop_after("unlink", path, rc);
    return rc;
}
