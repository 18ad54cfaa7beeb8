// SPDX-License-Identifier: MIT
// Errors as values: nothing throws across a component boundary or the daemon's event loop.
#pragma once

#include <cerrno>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace acceld {

// What went wrong: an errno value (0 when the failure is not a system error) and a message that
// carries its own context, e.g. "read 6 bytes at 0x32 from 0x53 on /dev/i2c-1: Remote I/O error".
class Error {
public:
    Error() = default;
    Error(int code, std::string message)
        : code_(code)
        , message_(std::move(message))
    {
    }

    // An error from errno with the system's description appended to `what`.
    static Error from_errno(int code, std::string_view what)
    {
        return Error(code, std::string(what) + ": " + std::strerror(code));
    }

    int code() const { return code_; }
    const std::string& message() const { return message_; }

    // The same error, with `context` prepended ("loading calibration: ...").
    Error with_context(std::string_view context) const
    {
        return Error(code_, std::string(context) + ": " + message_);
    }

private:
    int code_ = 0;
    std::string message_;
};

// A value or the reason there is none.
template <typename T> class [[nodiscard]] Result {
public:
    Result(T value)
        : state_(std::move(value))
    {
    } // NOLINT(google-explicit-constructor)
    Result(Error error)
        : state_(std::move(error))
    {
    } // NOLINT(google-explicit-constructor)

    bool ok() const { return std::holds_alternative<T>(state_); }
    explicit operator bool() const { return ok(); }

    T& value() & { return std::get<T>(state_); }
    const T& value() const& { return std::get<T>(state_); }
    T&& value() && { return std::get<T>(std::move(state_)); }
    T* operator->() { return &value(); }
    const T* operator->() const { return &value(); }
    T& operator*() & { return value(); }
    const T& operator*() const& { return value(); }

    const Error& error() const { return std::get<Error>(state_); }

private:
    std::variant<T, Error> state_;
};

// Success, or the reason for failure.
template <> class [[nodiscard]] Result<void> {
public:
    Result() = default;
    Result(Error error)
        : error_(std::move(error))
    {
    } // NOLINT(google-explicit-constructor)

    bool ok() const { return !error_.has_value(); }
    explicit operator bool() const { return ok(); }
    const Error& error() const { return *error_; }

private:
    std::optional<Error> error_;
};

using Status = Result<void>;

} // namespace acceld
