// SPDX-License-Identifier: MIT
// The kernel's open/ioctl/close behind SyscallInterface, with errno folded into the return value.
#include "driver/syscall_interface.h"

#include <cerrno>

#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

namespace acceld::driver {
namespace {

int result_or_errno(int rc)
{
    return rc < 0 ? -errno : rc;
}

class SystemSyscalls final : public SyscallInterface {
public:
    int open(const char* path, int flags) override { return result_or_errno(::open(path, flags)); }
    int ioctl_value(int fd, unsigned long request, unsigned long value) override
    {
        return result_or_errno(::ioctl(fd, request, value));
    }
    int ioctl_pointer(int fd, unsigned long request, void* argument) override
    {
        return result_or_errno(::ioctl(fd, request, argument));
    }
    int close(int fd) override { return result_or_errno(::close(fd)); }
};

} // namespace

SyscallInterface& system_syscalls()
{
    static SystemSyscalls syscalls;
    return syscalls;
}

} // namespace acceld::driver
