// SPDX-License-Identifier: MIT
// Reconnection delays: doubling from a minimum to a maximum, each drawn in [d/2, d] from a seeded
// generator, so that many bridges that lost one broker do not all come back in the same instant.
#pragma once

#include <algorithm>
#include <cstdint>
#include <random>

namespace acceld::mqtt {

class Backoff {
public:
    Backoff(double min_s, double max_s, uint64_t seed)
        : min_(min_s)
        , max_(max_s)
        , current_(min_s)
        , rng_(seed)
    {
    }
    // The delay before the next attempt; each call doubles the next one, up to the maximum.
    double next()
    {
        const double d = current_;
        current_ = std::min(current_ * 2, max_);
        std::uniform_real_distribution<double> jitter(0.5, 1.0);
        return std::max(min_ / 2, d * jitter(rng_));
    }
    void reset() { current_ = min_; }
    double max() const { return max_; }

private:
    double min_;
    double max_;
    double current_;
    std::mt19937_64 rng_;
};

} // namespace acceld::mqtt
