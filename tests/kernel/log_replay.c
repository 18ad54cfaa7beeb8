// SPDX-License-Identifier: MIT
/* log_replay: reads the log that the kernel's dm-log-writes target keeps, for the power-cut test. It
 * lists the log's entries, and replays a range of them onto a device or an image file, so that the
 * test can give a file system exactly what the disk held after any entry: a power cut there.
 *
 * usage: log_replay list LOG
 *            one line per entry: "INDEX SECTOR SECTORS FLAGS [MARK]"; FLAGS are letters, W a write
 *            (data), F a flush, U FUA, D a discard, M a mark, m metadata; "-" for none (an empty entry)
 *        log_replay replay LOG BASE TARGET COUNT
 *            makes TARGET (a block device, or a file) hold BASE (an image of the disk as the log began)
 *            with the data of the first COUNT entries written at their sectors (marks and flushes have
 *            none; a discard is replayed as zeros, since what is read after one is unspecified).
 *            Only the blocks that differ from what TARGET holds are written, through its own page
 *            cache, so that a file system mounted from it next reads exactly this, and nothing it
 *            cached from what an earlier replay and mount left there.
 *
 * The format (Documentation/admin-guide/device-mapper/log-writes.rst, drivers/md/dm-log-writes.c): a
 * super block at byte 0, then from the next logical block each entry's header in one block of the
 * log's sector size (a mark's text follows the header in that block), then its data, SECTORS blocks
 * of that size. Entries come in the order the writes reached the disk, not its cache: a write
 * appears only once a flush that covers it completed, FUA writes as soon as they completed.
 */
#define _GNU_SOURCE
#include <endian.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

enum {
    LOG_FLUSH_FLAG = 1 << 0,
    LOG_FUA_FLAG = 1 << 1,
    LOG_DISCARD_FLAG = 1 << 2,
    LOG_MARK_FLAG = 1 << 3,
    LOG_METADATA_FLAG = 1 << 4,
};
#define WRITE_LOG_MAGIC 0x6a736677736872ULL
#define WRITE_LOG_VERSION 1ULL

struct log_write_super {
    uint64_t magic;
    uint64_t version;
    uint64_t nr_entries;
    uint32_t sectorsize;
} __attribute__((packed));

struct log_write_entry {
    uint64_t sector;
    uint64_t nr_sectors;
    uint64_t flags;
    uint64_t data_len;
} __attribute__((packed));

struct log {
    int fd;
    uint64_t entries;
    uint32_t sectorsize;
    off_t next; /* byte offset of the next entry's header */
    uint64_t index;
};

static void die(const char* what)
{
    fprintf(stderr, "log_replay: %s: %s\n", what, errno ? strerror(errno) : "bad log");
    exit(1);
}

static void read_exactly(int fd, void* buf, size_t len, off_t at, const char* what)
{
    size_t done = 0;
    while (done < len) {
        const ssize_t n = pread(fd, (char*)buf + done, len - done, at + (off_t)done);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0) {
            if (n == 0)
                errno = 0;
            die(what);
        }
        done += (size_t)n;
    }
}

static void write_exactly(int fd, const void* buf, size_t len, off_t at)
{
    size_t done = 0;
    while (done < len) {
        const ssize_t n = pwrite(fd, (const char*)buf + done, len - done, at + (off_t)done);
        if (n < 0 && errno == EINTR)
            continue;
        if (n < 0)
            die("writing the target");
        done += (size_t)n;
    }
}

static void open_log(struct log* log, const char* path)
{
    log->fd = open(path, O_RDONLY | O_CLOEXEC);
    if (log->fd < 0)
        die(path);
    struct log_write_super super;
    read_exactly(log->fd, &super, sizeof super, 0, "reading the log's super block");
    errno = 0;
    if (le64toh(super.magic) != WRITE_LOG_MAGIC || le64toh(super.version) != WRITE_LOG_VERSION)
        die("not a dm-log-writes log (magic or version)");
    log->entries = le64toh(super.nr_entries);
    log->sectorsize = le32toh(super.sectorsize);
    if (log->sectorsize < 512 || (log->sectorsize & (log->sectorsize - 1)) != 0)
        die("the log's sector size is not a power of two of at least 512");
    log->next = log->sectorsize;
    log->index = 0;
}

/* Reads the next entry's header (and a mark's text into mark[0..size)); false at the end. */
static int next_entry(struct log* log, struct log_write_entry* entry, off_t* data_at, char* mark, size_t size)
{
    if (log->index >= log->entries)
        return 0;
    char block[4096];
    const size_t header = log->sectorsize < sizeof block ? log->sectorsize : sizeof block;
    read_exactly(log->fd, block, header, log->next, "reading an entry");
    memcpy(entry, block, sizeof *entry);
    entry->sector = le64toh(entry->sector);
    entry->nr_sectors = le64toh(entry->nr_sectors);
    entry->flags = le64toh(entry->flags);
    entry->data_len = le64toh(entry->data_len);
    mark[0] = '\0';
    if (entry->flags & LOG_MARK_FLAG) {
        size_t len = entry->data_len;
        if (len > header - sizeof *entry)
            len = header - sizeof *entry;
        if (len >= size)
            len = size - 1;
        memcpy(mark, block + sizeof *entry, len);
        mark[len] = '\0';
    }
    *data_at = log->next + log->sectorsize;
    log->next = *data_at;
    if (!(entry->flags & LOG_DISCARD_FLAG))
        log->next += (off_t)(entry->nr_sectors * log->sectorsize);
    log->index++;
    return 1;
}

static void describe(const struct log_write_entry* e, char* out)
{
    char* p = out;
    if (e->nr_sectors && !(e->flags & (LOG_DISCARD_FLAG | LOG_MARK_FLAG)))
        *p++ = 'W';
    if (e->flags & LOG_FLUSH_FLAG)
        *p++ = 'F';
    if (e->flags & LOG_FUA_FLAG)
        *p++ = 'U';
    if (e->flags & LOG_DISCARD_FLAG)
        *p++ = 'D';
    if (e->flags & LOG_MARK_FLAG)
        *p++ = 'M';
    if (e->flags & LOG_METADATA_FLAG)
        *p++ = 'm';
    if (p == out)
        *p++ = '-';
    *p = '\0';
}

static int list(const char* path)
{
    struct log log;
    open_log(&log, path);
    struct log_write_entry e;
    off_t data_at;
    char mark[4096];
    char flags[8];
    while (next_entry(&log, &e, &data_at, mark, sizeof mark)) {
        describe(&e, flags);
        printf("%" PRIu64 " %" PRIu64 " %" PRIu64 " %s%s%s\n", log.index - 1, e.sector, e.nr_sectors, flags,
            mark[0] ? " " : "", mark);
    }
    return 0;
}

/* BASE, whole, in memory. */
static char* read_image(const char* base, size_t* size)
{
    const int in = open(base, O_RDONLY | O_CLOEXEC);
    struct stat st;
    if (in < 0 || fstat(in, &st) != 0)
        die(base);
    *size = (size_t)st.st_size;
    char* image = malloc(*size ? *size : 1);
    if (image == NULL)
        die("allocating the image");
    read_exactly(in, image, *size, 0, base);
    close(in);
    return image;
}

static int replay(const char* path, const char* base, const char* target, uint64_t count)
{
    struct log log;
    open_log(&log, path);
    size_t size;
    char* image = read_image(base, &size);
    struct log_write_entry e;
    off_t data_at;
    char mark[8];
    while (log.index < count && next_entry(&log, &e, &data_at, mark, sizeof mark)) {
        if ((e.flags & LOG_MARK_FLAG) || e.nr_sectors == 0)
            continue;
        const uint64_t at = e.sector * log.sectorsize;
        const uint64_t len = e.nr_sectors * log.sectorsize;
        if (at > size || len > size - at) {
            errno = 0;
            die("an entry beyond the end of the base image");
        }
        if (e.flags & LOG_DISCARD_FLAG)
            memset(image + at, 0, len);
        else
            read_exactly(log.fd, image + at, len, data_at, "reading an entry's data");
    }
    if (log.index < count) {
        errno = 0;
        die("the log has fewer entries than asked for");
    }
    close(log.fd);
    const int out = open(target, O_RDWR | O_CLOEXEC);
    if (out < 0)
        die(target);
    enum { BLOCK = 4096 };
    static char held[1 << 20];
    for (size_t at = 0; at < size; at += sizeof held) {
        const size_t n = size - at < sizeof held ? size - at : sizeof held;
        const ssize_t got = pread(out, held, n, (off_t)at);
        if (got < 0)
            die(target);
        for (size_t b = 0; b < n; b += BLOCK) {
            const size_t len = n - b < BLOCK ? n - b : BLOCK;
            if ((size_t)got < b + len || memcmp(held + b, image + at + b, len) != 0)
                write_exactly(out, image + at + b, len, (off_t)(at + b));
        }
    }
    if (fsync(out) != 0 || close(out) != 0)
        die(target);
    free(image);
    return 0;
}

int main(int argc, char** argv)
{
    if (argc == 3 && strcmp(argv[1], "list") == 0)
        return list(argv[2]);
    if (argc == 6 && strcmp(argv[1], "replay") == 0) {
        char* end;
        const unsigned long long count = strtoull(argv[5], &end, 10);
        if (*end == '\0' && argv[5][0] != '\0')
            return replay(argv[2], argv[3], argv[4], count);
    }
    fprintf(stderr, "usage: log_replay list LOG\n       log_replay replay LOG BASE TARGET COUNT\n");
    return 64;
}
