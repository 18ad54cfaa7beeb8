// SPDX-License-Identifier: MIT
// Files named by a user (configuration, calibration, recordings, reports): read without blocking, so
// that a FIFO or a device in their place never hangs the caller, only when regular, and size-bounded;
// written atomically when they are files and in place (never renamed over) when they are not.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "common/status.h"

namespace acceld {

// An open regular file and its size at opening.
class RegularFile {
public:
    // Opens `path` read-only and non-blocking, then refuses anything but a regular file (EISDIR for a
    // directory, EINVAL for a FIFO, socket or device) and a file larger than `max_bytes` (EFBIG).
    // Errors from open(2) keep their errno (ENOENT, EACCES, EMFILE...).
    static Result<RegularFile> open(const std::string& path, size_t max_bytes);

    RegularFile(RegularFile&& other) noexcept;
    RegularFile& operator=(RegularFile&& other) noexcept;
    RegularFile(const RegularFile&) = delete;
    RegularFile& operator=(const RegularFile&) = delete;
    ~RegularFile();

    int fd() const { return fd_; }
    size_t size() const { return size_; }

    // The whole content, at most the bound given to open() (a file that grew past it is refused; a
    // file whose size reads 0, as in /proc, is read to its end).
    Result<std::string> read_all();

private:
    RegularFile(int fd, size_t size, size_t max_bytes, std::string path);

    int fd_ = -1;
    size_t size_ = 0;
    size_t max_bytes_ = 0;
    std::string path_;
};

// RegularFile::open then read_all.
Result<std::string> read_regular_file(const std::string& path, size_t max_bytes);

enum class SaveTarget {
    kAnyFile, // a pipe, terminal or device at `path` (/dev/stdout) is written in place
    kRegularFileOnly, // such a path is refused (the daemon's own state file)
};

// Absent or a regular file: writes a temporary file in the same directory (save_temporary_prefix),
// fsyncs it, renames it over `path` and fsyncs the directory, so a crash leaves either the old file or
// the new one. A symbolic link to a regular file: the same on the file it names, the link kept.
// Anything else (a FIFO, a terminal, /dev/stdout) is never renamed over: written in place (kAnyFile) or
// refused (kRegularFileOnly); a FIFO nobody reads is refused at once instead of blocking.
Status save_file(const std::string& path, std::string_view text, SaveTarget target = SaveTarget::kAnyFile);

// Whether save_file(path, ..., target) could write, found without writing: for a command that would
// otherwise learn only after a long recording that its output path is a directory or has none.
Status check_save_target(const std::string& path, SaveTarget target = SaveTarget::kAnyFile);

// ".<name>.acceld-save-" beside `path`: what save_file's temporaries start with (six mkstemp
// characters follow), a name no user gives a file.
std::string save_temporary_prefix(const std::string& path);

// Removes `path` (absent is fine) and syncs its directory, so that the removal survives a crash; a
// directory that cannot be synced is a warning for the caller (the file is gone), said in `warning`.
Status remove_file(const std::string& path, std::string* warning = nullptr);

// Moves a damaged state file out of the way of the next save, kept for inspection: to
// "<path>.corrupt-<UTC time>[-n]", never over an earlier one. The new name, or why it could not move.
Result<std::string> set_aside(const std::string& path);

// What a path names, in words for an error message: "a directory", "a FIFO", "a character device"...
std::string describe_file_type(unsigned mode);

// `text` quoted for an error message, cut to `max_chars` with the size left out said:
// "\"abc...\" (20971520 bytes)". Input from a user may be megabytes on one line.
std::string quoted_excerpt(std::string_view text, size_t max_chars = 60);

} // namespace acceld
