// See regular_file.h.
#include "common/regular_file.h"

#include <algorithm>
#include <cerrno>
#include <utility>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace acceld {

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
