// SPDX-License-Identifier: MIT
// A fixed-capacity, overwrite-oldest ring of samples: one writer (the sampler), any number of
// readers on other threads, no allocation after construction and no lock at all. Each slot is a
// seqlock whose payload is held in atomic words (release stores, acquire loads), so readers never
// block the writer and a torn read is detected, not returned.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <type_traits>

namespace acceld {

template <typename T>
requires std::is_trivially_copyable_v<T>
class RingBuffer {
public:
    enum class ReadResult { kOk, kNotYet, kOverwritten };

    explicit RingBuffer(size_t capacity)
        : capacity_(capacity == 0 ? 1 : capacity)
        , slots_(new Slot[capacity_])
    {
    }

    size_t capacity() const { return capacity_; }

    // Writer only. Stores `item` at position next_position() and makes it visible to readers.
    void push(const T& item)
    {
        const uint64_t pos = head_.load(std::memory_order_relaxed);
        Slot& slot = slots_[pos % capacity_];
        slot.version.store(2 * pos + 1, std::memory_order_relaxed);
        uint64_t words[kWords] = {};
        std::memcpy(words, &item, sizeof(T));
        // Release on every word orders the odd version before it: a reader that sees any new word
        // also sees the slot marked as being rewritten (no fences, which ThreadSanitizer cannot model).
        for (size_t i = 0; i < kWords; ++i)
            slot.words[i].store(words[i], std::memory_order_release);
        slot.version.store(2 * pos + 2, std::memory_order_release);
        head_.store(pos + 1, std::memory_order_release);
    }

    // Number of items ever pushed: the position the next push will take.
    uint64_t next_position() const { return head_.load(std::memory_order_acquire); }

    // Oldest position still held (readers that fall behind it have lost items).
    uint64_t oldest_position() const
    {
        const uint64_t head = next_position();
        return head > capacity_ ? head - capacity_ : 0;
    }

    // Copies the item at `pos` into `out`. kNotYet: not written yet; kOverwritten: the writer has
    // lapped it, resume from oldest_position().
    ReadResult read(uint64_t pos, T& out) const
    {
        const Slot& slot = slots_[pos % capacity_];
        const uint64_t expected = 2 * pos + 2;
        const uint64_t before = slot.version.load(std::memory_order_acquire);
        if (before < expected)
            return ReadResult::kNotYet;
        if (before > expected)
            return ReadResult::kOverwritten;
        uint64_t words[kWords];
        for (size_t i = 0; i < kWords; ++i)
            words[i] = slot.words[i].load(std::memory_order_acquire);
        if (slot.version.load(std::memory_order_relaxed) != expected)
            return ReadResult::kOverwritten;
        std::memcpy(&out, words, sizeof(T));
        return ReadResult::kOk;
    }

    // The newest item, if any.
    bool latest(T& out) const
    {
        for (;;) {
            const uint64_t head = next_position();
            if (head == 0)
                return false;
            if (read(head - 1, out) == ReadResult::kOk)
                return true;
        }
    }

private:
    static constexpr size_t kWords = (sizeof(T) + sizeof(uint64_t) - 1) / sizeof(uint64_t);
    struct Slot {
        std::atomic<uint64_t> version { 0 };
        std::atomic<uint64_t> words[kWords] = {};
    };

    const size_t capacity_;
    std::unique_ptr<Slot[]> slots_;
    alignas(64) std::atomic<uint64_t> head_ { 0 };
};

} // namespace acceld
