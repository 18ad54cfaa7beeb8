// SPDX-License-Identifier: MIT
// RingBuffer: wrap-around, gap detection by readers, and several readers against a writer (this
// one is meant to run under ThreadSanitizer too).
#include <atomic>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/ring_buffer.h"
#include "driver/sample.h"

namespace acceld::driver {
namespace {

Sample make_sample(uint64_t seq)
{
    Sample s;
    s.seq = seq;
    s.mono_ns = static_cast<int64_t>(seq) * 25'000'000;
    // Every field derived from seq, so a torn read would show as an inconsistency.
    s.counts = { static_cast<double>(seq), -static_cast<double>(seq), static_cast<double>(seq) * 0.5 };
    s.averaged = static_cast<uint16_t>(seq % 7 + 1);
    return s;
}

bool consistent(const Sample& s)
{
    return s.mono_ns == static_cast<int64_t>(s.seq) * 25'000'000 && s.counts[0] == static_cast<double>(s.seq)
        && s.counts[1] == -static_cast<double>(s.seq) && s.counts[2] == static_cast<double>(s.seq) * 0.5
        && s.averaged == s.seq % 7 + 1;
}

TEST(RingBufferTest, EmptyRingHasNothing)
{
    RingBuffer<Sample> ring(4);
    Sample out;
    EXPECT_FALSE(ring.latest(out));
    EXPECT_EQ(ring.read(0, out), RingBuffer<Sample>::ReadResult::kNotYet);
    EXPECT_EQ(ring.next_position(), 0u);
    EXPECT_EQ(ring.oldest_position(), 0u);
}

TEST(RingBufferTest, WrapAroundKeepsTheNewestCapacityItems)
{
    RingBuffer<Sample> ring(5);
    for (uint64_t i = 0; i < 13; ++i)
        ring.push(make_sample(i));
    EXPECT_EQ(ring.next_position(), 13u);
    EXPECT_EQ(ring.oldest_position(), 8u);
    Sample out;
    for (uint64_t pos = 0; pos < 8; ++pos)
        EXPECT_EQ(ring.read(pos, out), RingBuffer<Sample>::ReadResult::kOverwritten) << pos;
    for (uint64_t pos = 8; pos < 13; ++pos) {
        ASSERT_EQ(ring.read(pos, out), RingBuffer<Sample>::ReadResult::kOk) << pos;
        EXPECT_EQ(out.seq, pos);
        EXPECT_TRUE(consistent(out));
    }
    EXPECT_EQ(ring.read(13, out), RingBuffer<Sample>::ReadResult::kNotYet);
    ASSERT_TRUE(ring.latest(out));
    EXPECT_EQ(out.seq, 12u);
}

TEST(RingBufferTest, ZeroCapacityMeansOne)
{
    RingBuffer<Sample> ring(0);
    EXPECT_EQ(ring.capacity(), 1u);
    ring.push(make_sample(3));
    Sample out;
    ASSERT_TRUE(ring.latest(out));
    EXPECT_EQ(out.seq, 3u);
}

// A reader that falls behind detects the gap and how large it was, then resumes at the oldest.
TEST(RingBufferTest, SlowReaderDetectsTheGap)
{
    RingBuffer<Sample> ring(8);
    uint64_t cursor = 0;
    Sample out;
    for (uint64_t i = 0; i < 3; ++i)
        ring.push(make_sample(i));
    while (ring.read(cursor, out) == RingBuffer<Sample>::ReadResult::kOk)
        ++cursor;
    EXPECT_EQ(cursor, 3u);
    for (uint64_t i = 3; i < 20; ++i)
        ring.push(make_sample(i));
    ASSERT_EQ(ring.read(cursor, out), RingBuffer<Sample>::ReadResult::kOverwritten);
    const uint64_t resume = ring.oldest_position();
    EXPECT_EQ(resume - cursor, 9u); // items 3..11 were lost to this reader
    cursor = resume;
    std::vector<uint64_t> seen;
    while (ring.read(cursor, out) == RingBuffer<Sample>::ReadResult::kOk) {
        seen.push_back(out.seq);
        ++cursor;
    }
    EXPECT_EQ(seen.size(), 8u);
    EXPECT_EQ(seen.front(), 12u);
    EXPECT_EQ(seen.back(), 19u);
}

// Sequence numbers in the payload let a reader see a gap the writer made (lost device samples).
TEST(RingBufferTest, SequenceJumpsInThePayloadAreVisible)
{
    RingBuffer<Sample> ring(16);
    for (uint64_t seq : { 0, 1, 2, 7, 8 })
        ring.push(make_sample(seq));
    Sample out;
    uint64_t expected = 0;
    uint64_t gaps = 0;
    for (uint64_t pos = 0; ring.read(pos, out) == RingBuffer<Sample>::ReadResult::kOk; ++pos) {
        if (out.seq != expected)
            ++gaps;
        expected = out.seq + 1;
    }
    EXPECT_EQ(gaps, 1u);
}

TEST(RingBufferTest, SeveralReadersAgainstOneWriterSeeOrderedUntornItems)
{
    constexpr uint64_t kItems = 100'000;
    constexpr int kReaders = 4;
    RingBuffer<Sample> ring(64);
    std::atomic<bool> done { false };
    struct ReaderStats {
        uint64_t read = 0;
        uint64_t lost = 0;
        uint64_t torn = 0;
        uint64_t out_of_order = 0;
    };
    std::vector<ReaderStats> stats(kReaders);
    std::vector<std::thread> readers;
    for (int r = 0; r < kReaders; ++r) {
        readers.emplace_back([&, r] {
            ReaderStats& mine = stats[static_cast<size_t>(r)];
            uint64_t cursor = 0;
            uint64_t last_seq = 0;
            bool any = false;
            Sample out;
            for (;;) {
                const bool finished = done.load(std::memory_order_acquire);
                const auto result = ring.read(cursor, out);
                if (result == RingBuffer<Sample>::ReadResult::kOk) {
                    if (!consistent(out))
                        ++mine.torn;
                    if (out.seq != cursor || (any && out.seq <= last_seq))
                        ++mine.out_of_order;
                    last_seq = out.seq;
                    any = true;
                    ++mine.read;
                    ++cursor;
                } else if (result == RingBuffer<Sample>::ReadResult::kOverwritten) {
                    const uint64_t oldest = ring.oldest_position();
                    // Lapped mid-read, before the writer published its new head: this item is
                    // gone even though oldest_position() does not say so yet.
                    const uint64_t resume = oldest > cursor ? oldest : cursor + 1;
                    mine.lost += resume - cursor;
                    cursor = resume;
                } else if (finished) {
                    break;
                } else {
                    std::this_thread::yield();
                }
            }
        });
    }
    for (uint64_t i = 0; i < kItems; ++i)
        ring.push(make_sample(i));
    done.store(true, std::memory_order_release);
    for (auto& t : readers)
        t.join();
    for (const ReaderStats& s : stats) {
        EXPECT_EQ(s.torn, 0u);
        EXPECT_EQ(s.out_of_order, 0u);
        EXPECT_GT(s.read, 0u);
        // Every position was either read or knowingly skipped, never silently lost.
        EXPECT_EQ(s.read + s.lost, kItems);
    }
}

} // namespace
} // namespace acceld::driver
