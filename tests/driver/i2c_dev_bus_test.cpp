// SPDX-License-Identifier: MIT
// I2cDevBus against a recording syscall interface: the exact ioctl requests it builds, without a
// kernel device.
#include <cstring>
#include <deque>
#include <vector>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>

#include "driver/i2c_dev_bus.h"

namespace acceld::driver {
namespace {

struct Call {
    unsigned long request = 0;
    unsigned long value = 0; // I2C_SLAVE's address
    // I2C_SMBUS
    uint8_t read_write = 0xFF;
    uint8_t command = 0;
    uint32_t size = 0;
    bool has_data = false;
    std::vector<uint8_t> block; // block[0] (the length) and what followed it, as sent
    // I2C_RDWR
    std::vector<i2c_msg> messages;
};

// Records every call and answers reads from a register file of 256 bytes.
class RecordingSyscalls final : public SyscallInterface {
public:
    unsigned long functionality = I2C_FUNC_SMBUS_BYTE_DATA | I2C_FUNC_SMBUS_I2C_BLOCK | I2C_FUNC_SMBUS_BYTE;
    int open_result = 7;
    std::deque<int> smbus_errors; // -errno results for the next I2C_SMBUS calls
    std::vector<Call> calls;
    std::string opened_path;
    int opened_flags = 0;
    int closed_fd = -1;
    uint8_t registers[256] = {};

    int open(const char* path, int flags) override
    {
        opened_path = path;
        opened_flags = flags;
        return open_result;
    }
    int ioctl_value(int fd, unsigned long request, unsigned long value) override
    {
        EXPECT_EQ(fd, open_result);
        Call call;
        call.request = request;
        call.value = value;
        calls.push_back(call);
        return 0;
    }
    int ioctl_pointer(int fd, unsigned long request, void* argument) override
    {
        EXPECT_EQ(fd, open_result);
        Call call;
        call.request = request;
        if (request == I2C_FUNCS) {
            *static_cast<unsigned long*>(argument) = functionality;
        } else if (request == I2C_SMBUS) {
            auto* data = static_cast<i2c_smbus_ioctl_data*>(argument);
            call.read_write = data->read_write;
            call.command = data->command;
            call.size = data->size;
            call.has_data = data->data != nullptr;
            if (data->data && data->size == I2C_SMBUS_I2C_BLOCK_DATA) {
                const size_t length = data->data->block[0];
                call.block.assign(data->data->block,
                    data->data->block + 1 + (data->read_write == I2C_SMBUS_WRITE ? length : 0));
            }
            if (data->data && data->size == I2C_SMBUS_BYTE_DATA && data->read_write == I2C_SMBUS_WRITE)
                call.block = { data->data->byte };
            calls.push_back(call);
            if (!smbus_errors.empty()) {
                const int rc = smbus_errors.front();
                smbus_errors.pop_front();
                return rc;
            }
            if (data->read_write == I2C_SMBUS_READ) {
                if (data->size == I2C_SMBUS_BYTE_DATA)
                    data->data->byte = registers[data->command];
                if (data->size == I2C_SMBUS_I2C_BLOCK_DATA)
                    for (size_t i = 0; i < data->data->block[0]; ++i)
                        data->data->block[1 + i] = registers[(data->command + i) & 0xFF];
            }
            return 0;
        } else if (request == I2C_RDWR) {
            auto* data = static_cast<i2c_rdwr_ioctl_data*>(argument);
            call.messages.assign(data->msgs, data->msgs + data->nmsgs);
        }
        calls.push_back(call);
        return 0;
    }
    int close(int fd) override
    {
        closed_fd = fd;
        return 0;
    }
};

class I2cDevBusTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        for (int i = 0; i < 256; ++i)
            sys.registers[i] = static_cast<uint8_t>(i ^ 0x5A);
    }
    std::unique_ptr<I2cDevBus> open_bus()
    {
        auto bus = I2cDevBus::open("/dev/i2c-1", sys);
        EXPECT_TRUE(bus.ok());
        sys.calls.clear();
        return std::move(bus).value();
    }
    RecordingSyscalls sys;
};

TEST_F(I2cDevBusTest, OpenQueriesFunctionalityOnceAndClosesOnDestruction)
{
    {
        auto bus = I2cDevBus::open("/dev/i2c-1", sys);
        ASSERT_TRUE(bus.ok());
        EXPECT_EQ(sys.opened_path, "/dev/i2c-1");
        EXPECT_EQ(sys.opened_flags & O_ACCMODE, O_RDWR);
        ASSERT_EQ(sys.calls.size(), 1u);
        EXPECT_EQ(sys.calls[0].request, static_cast<unsigned long>(I2C_FUNCS));
        EXPECT_EQ((*bus)->functionality(), sys.functionality);
        EXPECT_EQ((*bus)->name(), "/dev/i2c-1");
    }
    EXPECT_EQ(sys.closed_fd, 7);
}

TEST_F(I2cDevBusTest, OpenFailureCarriesPathAndErrno)
{
    sys.open_result = -ENOENT;
    auto bus = I2cDevBus::open("/dev/i2c-9", sys);
    ASSERT_FALSE(bus.ok());
    EXPECT_EQ(bus.error().code(), ENOENT);
    EXPECT_EQ(bus.error().message(), "open /dev/i2c-9: No such file or directory");
}

TEST_F(I2cDevBusTest, SixByteBurstIsOneSmbusI2cBlockRead)
{
    auto bus = open_bus();
    const uint8_t tx[] = { 0x32 };
    uint8_t rx[6] = {};
    ASSERT_TRUE(bus->transfer(0x53, tx, rx).ok());
    ASSERT_EQ(sys.calls.size(), 2u);
    EXPECT_EQ(sys.calls[0].request, static_cast<unsigned long>(I2C_SLAVE));
    EXPECT_EQ(sys.calls[0].value, 0x53u);
    const Call& read = sys.calls[1];
    EXPECT_EQ(read.request, static_cast<unsigned long>(I2C_SMBUS));
    EXPECT_EQ(read.read_write, I2C_SMBUS_READ);
    EXPECT_EQ(read.command, 0x32);
    EXPECT_EQ(read.size, static_cast<uint32_t>(I2C_SMBUS_I2C_BLOCK_DATA));
    ASSERT_EQ(read.block.size(), 1u);
    EXPECT_EQ(read.block[0], 6); // the length asked for
    for (int i = 0; i < 6; ++i)
        EXPECT_EQ(rx[i], static_cast<uint8_t>((0x32 + i) ^ 0x5A));
}

TEST_F(I2cDevBusTest, SlaveAddressIsSetOnlyWhenItChanges)
{
    auto bus = open_bus();
    const uint8_t tx[] = { 0x00 };
    uint8_t rx[1];
    ASSERT_TRUE(bus->transfer(0x53, tx, rx).ok());
    ASSERT_TRUE(bus->transfer(0x53, tx, rx).ok());
    ASSERT_TRUE(bus->transfer(0x1D, tx, rx).ok());
    std::vector<unsigned long> slaves;
    for (const Call& c : sys.calls)
        if (c.request == static_cast<unsigned long>(I2C_SLAVE))
            slaves.push_back(c.value);
    EXPECT_EQ(slaves, (std::vector<unsigned long> { 0x53, 0x1D }));
}

TEST_F(I2cDevBusTest, SingleByteReadIsSmbusReadByteData)
{
    auto bus = open_bus();
    const uint8_t tx[] = { 0x00 };
    uint8_t rx[1] = {};
    ASSERT_TRUE(bus->transfer(0x53, tx, rx).ok());
    const Call& read = sys.calls.back();
    EXPECT_EQ(read.read_write, I2C_SMBUS_READ);
    EXPECT_EQ(read.command, 0x00);
    EXPECT_EQ(read.size, static_cast<uint32_t>(I2C_SMBUS_BYTE_DATA));
    EXPECT_EQ(rx[0], 0x5A);
}

TEST_F(I2cDevBusTest, SingleByteWriteIsSmbusWriteByteData)
{
    auto bus = open_bus();
    const uint8_t tx[] = { 0x2D, 0x08 };
    ASSERT_TRUE(bus->transfer(0x53, tx, {}).ok());
    const Call& write = sys.calls.back();
    EXPECT_EQ(write.read_write, I2C_SMBUS_WRITE);
    EXPECT_EQ(write.command, 0x2D);
    EXPECT_EQ(write.size, static_cast<uint32_t>(I2C_SMBUS_BYTE_DATA));
    EXPECT_EQ(write.block, (std::vector<uint8_t> { 0x08 }));
}

TEST_F(I2cDevBusTest, MultiByteWriteIsSmbusI2cBlockWrite)
{
    auto bus = open_bus();
    const uint8_t tx[] = { 0x1E, 0x01, 0x02, 0x03 };
    ASSERT_TRUE(bus->transfer(0x53, tx, {}).ok());
    const Call& write = sys.calls.back();
    EXPECT_EQ(write.read_write, I2C_SMBUS_WRITE);
    EXPECT_EQ(write.command, 0x1E);
    EXPECT_EQ(write.size, static_cast<uint32_t>(I2C_SMBUS_I2C_BLOCK_DATA));
    EXPECT_EQ(write.block, (std::vector<uint8_t> { 3, 0x01, 0x02, 0x03 }));
}

TEST_F(I2cDevBusTest, ReadsLongerThan32BytesAreSplitAtSuccessiveRegisters)
{
    auto bus = open_bus();
    const uint8_t tx[] = { 0x10 };
    uint8_t rx[40] = {};
    ASSERT_TRUE(bus->transfer(0x53, tx, rx).ok());
    ASSERT_EQ(sys.calls.size(), 3u); // I2C_SLAVE, then two blocks
    EXPECT_EQ(sys.calls[1].command, 0x10);
    EXPECT_EQ(sys.calls[1].block[0], 32);
    EXPECT_EQ(sys.calls[2].command, 0x30);
    EXPECT_EQ(sys.calls[2].block[0], 8);
    for (int i = 0; i < 40; ++i)
        EXPECT_EQ(rx[i], static_cast<uint8_t>((0x10 + i) ^ 0x5A));
}

TEST_F(I2cDevBusTest, ErrnoFromTheKernelComesBackAsTheErrorCode)
{
    auto bus = open_bus();
    sys.smbus_errors.push_back(-EREMOTEIO);
    const uint8_t tx[] = { 0x32 };
    uint8_t rx[6];
    auto status = bus->transfer(0x53, tx, rx);
    ASSERT_FALSE(status.ok());
    EXPECT_EQ(status.error().code(), EREMOTEIO);
    EXPECT_NE(status.error().message().find("Remote I/O error"), std::string::npos);
}

TEST_F(I2cDevBusTest, BlockReadsNeedTheFunctionality)
{
    sys.functionality = I2C_FUNC_SMBUS_BYTE_DATA;
    auto bus = open_bus();
    const uint8_t tx[] = { 0x32 };
    uint8_t rx[6];
    auto status = bus->transfer(0x53, tx, rx);
    ASSERT_FALSE(status.ok());
    EXPECT_EQ(status.error().code(), EOPNOTSUPP);
    EXPECT_NE(status.error().message().find("SMBus I2C block reads"), std::string::npos);
    for (const Call& c : sys.calls)
        EXPECT_NE(c.request, static_cast<unsigned long>(I2C_SMBUS));
}

TEST_F(I2cDevBusTest, WriteThenReadUsesI2cRdwrOnlyWithPlainI2c)
{
    const uint8_t tx[] = { 0x32, 0x00 };
    uint8_t rx[2];
    {
        auto bus = open_bus(); // i2c-stub-like: SMBus only
        auto status = bus->transfer(0x53, tx, rx);
        ASSERT_FALSE(status.ok());
        EXPECT_EQ(status.error().code(), EOPNOTSUPP);
    }
    sys.functionality |= I2C_FUNC_I2C;
    auto bus = open_bus();
    ASSERT_TRUE(bus->transfer(0x53, tx, rx).ok());
    const Call& rdwr = sys.calls.back();
    EXPECT_EQ(rdwr.request, static_cast<unsigned long>(I2C_RDWR));
    ASSERT_EQ(rdwr.messages.size(), 2u);
    EXPECT_EQ(rdwr.messages[0].addr, 0x53);
    EXPECT_EQ(rdwr.messages[0].flags, 0);
    EXPECT_EQ(rdwr.messages[0].len, 2);
    EXPECT_EQ(rdwr.messages[1].flags, I2C_M_RD);
    EXPECT_EQ(rdwr.messages[1].len, 2);
}

TEST_F(I2cDevBusTest, EmptyTransferIsRejected)
{
    auto bus = open_bus();
    auto status = bus->transfer(0x53, {}, {});
    ASSERT_FALSE(status.ok());
    EXPECT_EQ(status.error().code(), EINVAL);
    EXPECT_TRUE(sys.calls.empty());
}

} // namespace
} // namespace acceld::driver
