// SPDX-License-Identifier: MIT
// I2cBus over the kernel's i2c-dev interface (/dev/i2c-N). Register reads and writes go through the
// SMBus ioctls (byte data, I2C block), which both the Raspberry Pi's controller and the kernel's
// i2c-stub accept; I2C_RDWR is used only for transfers SMBus cannot express, and only when the
// adapter reports plain I2C.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "common/status.h"
#include "driver/i2c_bus.h"
#include "driver/syscall_interface.h"

namespace acceld::driver {

class I2cDevBus final : public I2cBus {
public:
    // The SMBus I2C-block ioctl moves at most this many bytes; longer reads and writes are split.
    static constexpr size_t kMaxBlock = 32;

    // Opens `path` read-write and reads the adapter's functionality (I2C_FUNCS) once.
    static Result<std::unique_ptr<I2cDevBus>> open(
        const std::string& path, SyscallInterface& syscalls = system_syscalls());

    ~I2cDevBus() override;
    I2cDevBus(const I2cDevBus&) = delete;
    I2cDevBus& operator=(const I2cDevBus&) = delete;

    // tx = {register}, rx of 1 byte: SMBus read byte data. tx = {register}, rx of 2+ bytes: SMBus I2C
    // block reads of up to 32 bytes each (the register advances with each block). tx = {register,
    // value}: SMBus write byte data. tx = {register, values...}: SMBus I2C block writes. tx = {byte}:
    // SMBus write byte; rx of 1 byte alone: SMBus read byte. Anything else needs I2C_RDWR.
    Status transfer(uint8_t address, std::span<const uint8_t> tx, std::span<uint8_t> rx) override;
    const std::string& name() const override { return path_; }

    // The I2C_FUNCS mask the adapter reported.
    unsigned long functionality() const { return functionality_; }

private:
    I2cDevBus(SyscallInterface& syscalls, std::string path, int fd, unsigned long functionality);

    Status select(uint8_t address);
    Status require(unsigned long functions, const char* what) const;
    Status smbus(uint8_t read_write, uint8_t command, uint32_t size, void* data, const char* what);
    Status rdwr(uint8_t address, std::span<const uint8_t> tx, std::span<uint8_t> rx);

    SyscallInterface& syscalls_;
    std::string path_;
    int fd_;
    unsigned long functionality_;
    int selected_address_ = -1; // I2C_SLAVE is issued only when the address changes
};

} // namespace acceld::driver
