// SPDX-License-Identifier: MIT
// Bounded retries with exponential backoff around single I2C transfers.
#include "driver/i2c_device.h"

#include <cerrno>
#include <cstdio>
#include <ctime>

#include "driver/iio_device.h"

namespace acceld::driver {

void sleep_for_ns(int64_t ns)
{
    if (ns <= 0)
        return;
    // A nanosleep this short (the FIFO read gap is 5 us) costs a context switch and the default
    // timer slack of 50 us, far more than the wait itself: spin on the clock instead.
    constexpr int64_t kSpinBelowNs = 20'000;
    if (ns <= kSpinBelowNs) {
        timespec now {};
        clock_gettime(CLOCK_MONOTONIC, &now);
        const int64_t end = now.tv_sec * 1'000'000'000LL + now.tv_nsec + ns;
        do
            clock_gettime(CLOCK_MONOTONIC, &now);
        while (now.tv_sec * 1'000'000'000LL + now.tv_nsec < end);
        return;
    }
    timespec ts { static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000) };
    while (clock_nanosleep(CLOCK_MONOTONIC, 0, &ts, &ts) == EINTR) { }
}

bool is_transient_i2c_error(int code)
{
    return code == EREMOTEIO || code == EIO || code == ETIMEDOUT || code == EAGAIN;
}

bool is_absence_error(int code)
{
    return code == EREMOTEIO || code == ENXIO || code == ENOENT || code == ENODEV || code == EACCES
        || code == EPERM;
}

I2cDevice::I2cDevice(I2cBus& bus, uint8_t address, RetryPolicy retry, SleepFunction sleep)
    : bus_(bus)
    , address_(address)
    , retry_(retry)
    , sleep_(std::move(sleep))
{
    if (retry_.attempts < 1)
        retry_.attempts = 1;
}

Status I2cDevice::with_retries(
    std::span<const uint8_t> tx, std::span<uint8_t> rx, const char* verb, size_t bytes, uint8_t reg)
{
    int64_t backoff = retry_.backoff_ns;
    for (int attempt = 1;; ++attempt) {
        Status status = bus_.transfer(address_, tx, rx);
        if (status.ok())
            return status;
        ++counters_.errors;
        const int code = status.error().code();
        if (attempt >= retry_.attempts || !is_transient_i2c_error(code)) {
            ++counters_.failures;
            char context[96];
            std::snprintf(context, sizeof context, "%s %zu byte%s at 0x%02x %s 0x%02x on ", verb, bytes,
                bytes == 1 ? "" : "s", reg, rx.empty() ? "to" : "from", address_);
            const std::string where = context + bus_.name();
            // With an errno the system's wording is the clearest; otherwise keep the bus's own text.
            if (code == 0)
                return status.error().with_context(where);
            Error error = Error::from_errno(code, where);
            if (code == EBUSY) { // i2c-dev refuses I2C_SLAVE for an address a kernel driver has claimed
                std::string hint = kernel_driver_hint(bus_.name(), address_);
                if (hint.empty())
                    hint
                        = "is a kernel driver bound to this address? acceld reads a part a kernel driver "
                          "owns "
                          "with [sensor] backend = \"iio\" and iio_device = \"<its IIO name>\" (docs/IIO.md)";
                return Error(code, error.message() + " (" + hint + ")");
            }
            return error;
        }
        ++counters_.retries;
        if (sleep_)
            sleep_(backoff);
        backoff *= retry_.backoff_multiplier;
    }
}

Result<uint8_t> I2cDevice::read_register(uint8_t reg)
{
    uint8_t value = 0;
    const uint8_t tx[1] = { reg };
    if (auto ok = with_retries(tx, std::span<uint8_t>(&value, 1), "read", 1, reg); !ok)
        return ok.error();
    return value;
}

Status I2cDevice::read_registers(uint8_t reg, std::span<uint8_t> out)
{
    const uint8_t tx[1] = { reg };
    return with_retries(tx, out, "read", out.size(), reg);
}

Status I2cDevice::write_register(uint8_t reg, uint8_t value)
{
    const uint8_t tx[2] = { reg, value };
    return with_retries(tx, {}, "write", 1, reg);
}

} // namespace acceld::driver
