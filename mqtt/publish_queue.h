// SPDX-License-Identifier: MIT
// The bridge's bounded queue of messages not yet handed to the broker connection: while the broker is
// away, or while the connection has not drained what it already has. Full: the oldest is dropped and
// counted, so the newest readings go out first when the broker is back and memory stays bounded.
#pragma once

#include <cstdint>
#include <deque>
#include <string>

namespace acceld::mqtt {

struct OutgoingMessage {
    std::string topic;
    std::string payload;
    int qos = 0;
    bool retain = false;
};

class PublishQueue {
public:
    explicit PublishQueue(size_t limit)
        : limit_(limit)
    {
    }
    void push(OutgoingMessage m)
    {
        if (queue_.size() >= limit_) {
            queue_.pop_front();
            ++dropped_;
        }
        queue_.push_back(std::move(m));
    }
    bool empty() const { return queue_.empty(); }
    size_t size() const { return queue_.size(); }
    size_t limit() const { return limit_; }
    const OutgoingMessage& front() const { return queue_.front(); }
    void pop() { queue_.pop_front(); }
    uint64_t dropped() const { return dropped_; }

private:
    size_t limit_;
    std::deque<OutgoingMessage> queue_;
    uint64_t dropped_ = 0;
};

} // namespace acceld::mqtt
