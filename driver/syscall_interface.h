// SPDX-License-Identifier: MIT
// The system calls the /dev/i2c-N bus makes, behind an interface so that tests can check the exact
// ioctl requests without a kernel device. Every call returns its result, or -errno on failure.
#pragma once

namespace acceld::driver {

class SyscallInterface {
public:
    virtual ~SyscallInterface() = default;
    virtual int open(const char* path, int flags) = 0;
    // An ioctl whose argument is a value (I2C_SLAVE takes the address itself).
    virtual int ioctl_value(int fd, unsigned long request, unsigned long value) = 0;
    // An ioctl whose argument points at a structure (I2C_FUNCS, I2C_SMBUS, I2C_RDWR).
    virtual int ioctl_pointer(int fd, unsigned long request, void* argument) = 0;
    virtual int close(int fd) = 0;
};

// The real thing: open(2), ioctl(2), close(2).
SyscallInterface& system_syscalls();

} // namespace acceld::driver
