// SPDX-License-Identifier: MIT
// /dev/i2c-N through the i2c-dev ioctls: I2C_FUNCS once, I2C_SLAVE per address, SMBus transfers.
#include "driver/i2c_dev_bus.h"

#include <algorithm>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>

namespace acceld::driver {
namespace {

std::string hex(unsigned long value)
{
    char text[24];
    std::snprintf(text, sizeof text, "0x%02lx", value);
    return text;
}

} // namespace

Result<std::unique_ptr<I2cDevBus>> I2cDevBus::open(const std::string& path, SyscallInterface& syscalls)
{
    const int fd = syscalls.open(path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0)
        return Error::from_errno(-fd, "open " + path);
    unsigned long functionality = 0;
    const int rc = syscalls.ioctl_pointer(fd, I2C_FUNCS, &functionality);
    if (rc < 0) {
        syscalls.close(fd);
        return Error::from_errno(-rc, "I2C_FUNCS on " + path + " (is it an i2c-dev device?)");
    }
    return std::unique_ptr<I2cDevBus>(new I2cDevBus(syscalls, path, fd, functionality));
}

I2cDevBus::I2cDevBus(SyscallInterface& syscalls, std::string path, int fd, unsigned long functionality)
    : syscalls_(syscalls)
    , path_(std::move(path))
    , fd_(fd)
    , functionality_(functionality)
{
}

I2cDevBus::~I2cDevBus()
{
    syscalls_.close(fd_);
}

Status I2cDevBus::select(uint8_t address)
{
    if (selected_address_ == address)
        return {};
    const int rc = syscalls_.ioctl_value(fd_, I2C_SLAVE, address);
    if (rc < 0) {
        selected_address_ = -1;
        return Error::from_errno(-rc, "I2C_SLAVE " + hex(address));
    }
    selected_address_ = address;
    return {};
}

Status I2cDevBus::require(unsigned long functions, const char* what) const
{
    if ((functionality_ & functions) == functions)
        return {};
    return Error(
        EOPNOTSUPP, path_ + " does not support " + what + " (I2C_FUNCS " + hex(functionality_) + ")");
}

Status I2cDevBus::smbus(uint8_t read_write, uint8_t command, uint32_t size, void* data, const char* what)
{
    i2c_smbus_ioctl_data request {};
    request.read_write = read_write;
    request.command = command;
    request.size = size;
    request.data = static_cast<i2c_smbus_data*>(data);
    const int rc = syscalls_.ioctl_pointer(fd_, I2C_SMBUS, &request);
    if (rc < 0)
        return Error(-rc, std::string(what) + ": " + std::strerror(-rc));
    return {};
}

Status I2cDevBus::rdwr(uint8_t address, std::span<const uint8_t> tx, std::span<uint8_t> rx)
{
    if (auto ok = require(I2C_FUNC_I2C, "plain I2C transfers (I2C_RDWR)"); !ok)
        return ok;
    if (tx.size() > UINT16_MAX || rx.size() > UINT16_MAX)
        return Error(EINVAL, "I2C_RDWR transfer too long");
    i2c_msg messages[2] {};
    uint32_t count = 0;
    if (!tx.empty()) {
        // The kernel only reads a write message's buffer; the cast drops const for its struct.
        messages[count++]
            = i2c_msg { address, 0, static_cast<uint16_t>(tx.size()), const_cast<uint8_t*>(tx.data()) };
    }
    if (!rx.empty())
        messages[count++] = i2c_msg { address, I2C_M_RD, static_cast<uint16_t>(rx.size()), rx.data() };
    i2c_rdwr_ioctl_data request { messages, count };
    const int rc = syscalls_.ioctl_pointer(fd_, I2C_RDWR, &request);
    if (rc < 0)
        return Error(-rc, std::string("I2C_RDWR: ") + std::strerror(-rc));
    return {};
}

Status I2cDevBus::transfer(uint8_t address, std::span<const uint8_t> tx, std::span<uint8_t> rx)
{
    if (tx.empty() && rx.empty())
        return Error(EINVAL, "empty I2C transfer");
    if (auto ok = select(address); !ok)
        return ok;

    if (tx.size() == 1 && !rx.empty()) {
        const uint8_t reg = tx[0];
        if (rx.size() == 1) {
            if (auto ok = require(I2C_FUNC_SMBUS_READ_BYTE_DATA, "SMBus read byte data"); !ok)
                return ok;
            i2c_smbus_data data {};
            if (auto ok = smbus(I2C_SMBUS_READ, reg, I2C_SMBUS_BYTE_DATA, &data, "SMBus read byte data"); !ok)
                return ok;
            rx[0] = data.byte;
            return {};
        }
        if (auto ok = require(I2C_FUNC_SMBUS_READ_I2C_BLOCK, "SMBus I2C block reads"); !ok)
            return ok;
        // Registers auto-increment, so a long read is several blocks at successive registers.
        for (size_t offset = 0; offset < rx.size(); offset += kMaxBlock) {
            const size_t length = std::min(kMaxBlock, rx.size() - offset);
            i2c_smbus_data data {};
            data.block[0] = static_cast<uint8_t>(length);
            const auto command = static_cast<uint8_t>(reg + offset);
            if (auto ok
                = smbus(I2C_SMBUS_READ, command, I2C_SMBUS_I2C_BLOCK_DATA, &data, "SMBus I2C block read");
                !ok)
                return ok;
            if (data.block[0] < length)
                return Error(EIO,
                    "SMBus I2C block read returned " + std::to_string(data.block[0]) + " of "
                        + std::to_string(length) + " bytes");
            std::memcpy(rx.data() + offset, &data.block[1], length);
        }
        return {};
    }

    if (rx.empty()) {
        if (tx.size() == 1) {
            if (auto ok = require(I2C_FUNC_SMBUS_WRITE_BYTE, "SMBus write byte"); !ok)
                return ok;
            return smbus(I2C_SMBUS_WRITE, tx[0], I2C_SMBUS_BYTE, nullptr, "SMBus write byte");
        }
        if (tx.size() == 2) {
            if (auto ok = require(I2C_FUNC_SMBUS_WRITE_BYTE_DATA, "SMBus write byte data"); !ok)
                return ok;
            i2c_smbus_data data {};
            data.byte = tx[1];
            return smbus(I2C_SMBUS_WRITE, tx[0], I2C_SMBUS_BYTE_DATA, &data, "SMBus write byte data");
        }
        if (auto ok = require(I2C_FUNC_SMBUS_WRITE_I2C_BLOCK, "SMBus I2C block writes"); !ok)
            return ok;
        const auto values = tx.subspan(1);
        for (size_t offset = 0; offset < values.size(); offset += kMaxBlock) {
            const size_t length = std::min(kMaxBlock, values.size() - offset);
            i2c_smbus_data data {};
            data.block[0] = static_cast<uint8_t>(length);
            std::memcpy(&data.block[1], values.data() + offset, length);
            const auto command = static_cast<uint8_t>(tx[0] + offset);
            if (auto ok
                = smbus(I2C_SMBUS_WRITE, command, I2C_SMBUS_I2C_BLOCK_DATA, &data, "SMBus I2C block write");
                !ok)
                return ok;
        }
        return {};
    }

    if (tx.empty() && rx.size() == 1 && (functionality_ & I2C_FUNC_SMBUS_READ_BYTE)) {
        i2c_smbus_data data {};
        if (auto ok = smbus(I2C_SMBUS_READ, 0, I2C_SMBUS_BYTE, &data, "SMBus read byte"); !ok)
            return ok;
        rx[0] = data.byte;
        return {};
    }
    // A multi-byte write followed by a read, or a bare read of several bytes: not SMBus.
    return rdwr(address, tx, rx);
}

} // namespace acceld::driver
