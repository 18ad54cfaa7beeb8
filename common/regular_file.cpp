// SPDX-License-Identifier: MIT
// See regular_file.h.
#include "common/regular_file.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <utility>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace acceld {
namespace {

class Fd {
public:
    explicit Fd(int fd)
        : fd_(fd)
    {
    }
    ~Fd()
    {
        if (fd_ >= 0)
            ::close(fd_);
    }
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    int get() const { return fd_; }
    int release()
    {
        const int fd = fd_;
        fd_ = -1;
        return fd;
    }

private:
    int fd_;
};

// Temporaries are named ".<file>.acceld-save-XXXXXX": a name no user gives a file, so that cleaning up
// after a killed save never removes "calibration.json.backup" or "calibration.json.2024q1".
constexpr std::string_view kTemporaryTag = ".acceld-save-";

std::string directory_of(const std::string& path)
{
    const size_t slash = path.rfind('/');
    return slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
}

std::string save_temporary_prefix_of(const std::string& path)
{
    const size_t slash = path.rfind('/');
    const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
    const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
    return dir + "." + name + std::string(kTemporaryTag);
}

Status write_all(int fd, std::string_view text, const std::string& what)
{
    size_t done = 0;
    while (done < text.size()) {
        const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
        if (n < 0 && errno == EINTR)
            continue;
        if (n < 0)
            return Error::from_errno(errno, "writing " + what);
        done += static_cast<size_t>(n);
    }
    return {};
}

// Writes to what `path` already is (a pipe, a terminal, /dev/stdout) without replacing it.
Status write_in_place(const std::string& path, std::string_view text)
{
    // O_NONBLOCK for the open only: a FIFO nobody reads gives ENXIO instead of a hang.
    Fd fd(::open(path.c_str(), O_WRONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC));
    if (fd.get() < 0) {
        if (errno == ENXIO)
            return Error(ENXIO, path + ": a FIFO that nobody reads");
        return Error::from_errno(errno, "opening " + path);
    }
    struct stat st { };
    if (::fstat(fd.get(), &st) != 0)
        return Error::from_errno(errno, "writing " + path);
    if (S_ISREG(st.st_mode) || S_ISDIR(st.st_mode) || S_ISBLK(st.st_mode))
        return Error(EINVAL, path + ": changed while being written, not written");
    const int flags = ::fcntl(fd.get(), F_GETFL);
    if (flags < 0 || ::fcntl(fd.get(), F_SETFL, flags & ~O_NONBLOCK) != 0)
        return Error::from_errno(errno, "writing " + path);
    if (auto s = write_all(fd.get(), text, path); !s)
        return s;
    if (::close(fd.release()) != 0)
        return Error::from_errno(errno, "closing " + path);
    return {};
}

Status save_atomically(const std::string& path, std::string_view text)
{
    const std::string dir = directory_of(path);
    std::string tmp = save_temporary_prefix_of(path) + "XXXXXX";
    Fd fd(::mkstemp(tmp.data()));
    if (fd.get() < 0)
        return Error::from_errno(errno, "creating a temporary file for " + path);
    auto fail = [&](const Error& e) {
        ::unlink(tmp.c_str());
        return e;
    };
    if (::fchmod(fd.get(), 0644) != 0)
        return fail(Error::from_errno(errno, "setting the mode of " + tmp));
    if (auto s = write_all(fd.get(), text, tmp); !s)
        return fail(s.error());
    if (::fsync(fd.get()) != 0)
        return fail(Error::from_errno(errno, "syncing " + tmp));
    if (::close(fd.release()) != 0)
        return fail(Error::from_errno(errno, "closing " + tmp));
    if (::rename(tmp.c_str(), path.c_str()) != 0)
        return fail(Error::from_errno(errno, "renaming " + tmp + " to " + path));
    Fd dfd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
    if (dfd.get() < 0)
        return Error::from_errno(errno, "opening directory " + dir);
    if (::fsync(dfd.get()) != 0)
        return Error::from_errno(errno, "syncing directory " + dir);
    return {};
}

} // namespace

Status remove_file(const std::string& path, std::string* warning)
{
    if (::unlink(path.c_str()) != 0 && errno != ENOENT)
        return Error::from_errno(errno, "removing " + path);
    const std::string dir = directory_of(path);
    Fd dfd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
    if ((dfd.get() < 0 || ::fsync(dfd.get()) != 0) && warning)
        *warning = Error::from_errno(errno, "syncing " + dir).message();
    return {};
}

Result<std::string> set_aside(const std::string& path)
{
    char stamp[32];
    const std::time_t now = std::time(nullptr);
    std::tm tm {};
    gmtime_r(&now, &tm);
    std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
    // Never over an earlier one: two corrupt files in the same second get "-2", "-3"...
    for (int n = 1; n < 1000; ++n) {
        const std::string aside = path + ".corrupt-" + stamp + (n == 1 ? "" : "-" + std::to_string(n));
        if (::renameat2(AT_FDCWD, path.c_str(), AT_FDCWD, aside.c_str(), RENAME_NOREPLACE) == 0)
            return aside;
        if (errno == EEXIST)
            continue;
        if (errno != EINVAL && errno != ENOSYS)
            return Error(errno, std::strerror(errno));
        // A file system without RENAME_NOREPLACE: link() refuses an existing name too.
        if (::link(path.c_str(), aside.c_str()) == 0) {
            ::unlink(path.c_str());
            return aside;
        }
        if (errno != EEXIST)
            return Error(errno, std::strerror(errno));
    }
    return Error(EEXIST, "no free name");
}

std::string save_temporary_prefix(const std::string& path)
{
    return save_temporary_prefix_of(path);
}

Status save_file(const std::string& path, std::string_view text, SaveTarget target)
{
    struct stat link { };
    if (::lstat(path.c_str(), &link) != 0) {
        if (errno != ENOENT)
            return Error::from_errno(errno, "looking at " + path);
        return save_atomically(path, text); // absent: created whole or not at all
    }
    if (S_ISREG(link.st_mode))
        return save_atomically(path, text);
    struct stat st { };
    if (::stat(path.c_str(), &st) != 0)
        return Error::from_errno(errno, path + ": a symbolic link to nothing, not written");
    if (S_ISREG(st.st_mode)) {
        // A link to a file: replace the file it names and keep the link.
        char* real = ::realpath(path.c_str(), nullptr);
        if (real == nullptr)
            return Error::from_errno(errno, "resolving " + path);
        const std::string target_path = real;
        std::free(real);
        return save_atomically(target_path, text);
    }
    if (target == SaveTarget::kRegularFileOnly || S_ISDIR(st.st_mode) || S_ISBLK(st.st_mode))
        return Error(
            EINVAL, path + ": " + describe_file_type(st.st_mode) + ", not a regular file: not written");
    return write_in_place(path, text);
}

Status check_save_target(const std::string& path, SaveTarget target)
{
    struct stat st { };
    if (::stat(path.c_str(), &st) == 0) {
        if (S_ISDIR(st.st_mode) || S_ISBLK(st.st_mode)
            || (target == SaveTarget::kRegularFileOnly && !S_ISREG(st.st_mode)))
            return Error(EINVAL, path + ": " + describe_file_type(st.st_mode) + ", not a regular file");
        if (!S_ISREG(st.st_mode))
            return {}; // written in place, as save_file does
    } else if (errno != ENOENT) {
        return Error::from_errno(errno, "looking at " + path);
    }
    // A file is saved through a temporary beside it: its directory must take one.
    const std::string dir = directory_of(path);
    if (::stat(dir.c_str(), &st) != 0)
        return Error::from_errno(errno, path + ": its directory " + dir);
    if (!S_ISDIR(st.st_mode))
        return Error(
            ENOTDIR, path + ": " + dir + " is " + describe_file_type(st.st_mode) + ", not a directory");
    if (::access(dir.c_str(), W_OK) != 0)
        return Error::from_errno(errno, path + ": its directory " + dir);
    return {};
}

std::string describe_file_type(unsigned mode)
{
    switch (mode & S_IFMT) {
    case S_IFREG:
        return "a regular file";
    case S_IFDIR:
        return "a directory";
    case S_IFIFO:
        return "a FIFO";
    case S_IFSOCK:
        return "a socket";
    case S_IFCHR:
        return "a character device";
    case S_IFBLK:
        return "a block device";
    case S_IFLNK:
        return "a symbolic link";
    default:
        return "not a regular file";
    }
}

std::string quoted_excerpt(std::string_view text, size_t max_chars)
{
    if (text.size() <= max_chars)
        return "\"" + std::string(text) + "\"";
    return "\"" + std::string(text.substr(0, max_chars)) + "...\" (" + std::to_string(text.size())
        + " bytes)";
}

RegularFile::RegularFile(int fd, size_t size, size_t max_bytes, std::string path)
    : fd_(fd)
    , size_(size)
    , max_bytes_(max_bytes)
    , path_(std::move(path))
{
}

RegularFile::RegularFile(RegularFile&& other) noexcept
    : fd_(std::exchange(other.fd_, -1))
    , size_(other.size_)
    , max_bytes_(other.max_bytes_)
    , path_(std::move(other.path_))
{
}

RegularFile& RegularFile::operator=(RegularFile&& other) noexcept
{
    if (this != &other) {
        if (fd_ >= 0)
            ::close(fd_);
        fd_ = std::exchange(other.fd_, -1);
        size_ = other.size_;
        max_bytes_ = other.max_bytes_;
        path_ = std::move(other.path_);
    }
    return *this;
}

RegularFile::~RegularFile()
{
    if (fd_ >= 0)
        ::close(fd_);
}

Result<RegularFile> RegularFile::open(const std::string& path, size_t max_bytes)
{
    // O_NONBLOCK: opening a FIFO with no writer (or a tty, a device) returns at once instead of waiting.
    const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
    if (fd < 0)
        return Error::from_errno(errno, "opening " + path);
    RegularFile file(fd, 0, max_bytes, path);
    struct stat st { };
    if (::fstat(fd, &st) != 0)
        return Error::from_errno(errno, "reading " + path);
    if (S_ISDIR(st.st_mode))
        return Error(EISDIR, path + ": a directory, not a file");
    if (!S_ISREG(st.st_mode))
        return Error(EINVAL, path + ": " + describe_file_type(st.st_mode) + ", not a regular file");
    if (st.st_size < 0 || static_cast<unsigned long long>(st.st_size) > max_bytes)
        return Error(EFBIG,
            path + ": " + std::to_string(st.st_size) + " bytes, larger than the limit of "
                + std::to_string(max_bytes));
    file.size_ = static_cast<size_t>(st.st_size);
    return file;
}

Result<std::string> RegularFile::read_all()
{
    // One byte beyond the bound tells a file that grew past it from one that ends there.
    std::string text(size_ < max_bytes_ ? size_ + 1 : max_bytes_ + 1, '\0');
    size_t done = 0;
    for (;;) {
        if (done == text.size()) {
            if (done > max_bytes_)
                return Error(
                    EFBIG, path_ + ": larger than the limit of " + std::to_string(max_bytes_) + " bytes");
            text.resize(std::min(max_bytes_ + 1, std::max<size_t>(text.size() * 2, 4096)));
        }
        const ssize_t n = ::pread(fd_, text.data() + done, text.size() - done, static_cast<off_t>(done));
        if (n < 0 && errno == EINTR)
            continue;
        if (n < 0)
            return Error::from_errno(errno, "reading " + path_);
        if (n == 0)
            break;
        done += static_cast<size_t>(n);
    }
    text.resize(done);
    return text;
}

Result<std::string> read_regular_file(const std::string& path, size_t max_bytes)
{
    auto file = RegularFile::open(path, max_bytes);
    if (!file)
        return file.error();
    return file->read_all();
}

} // namespace acceld
