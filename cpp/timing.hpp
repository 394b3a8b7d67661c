// Wall-clock time of the solver stages, in seconds, on the steady clock (never jumps).
#pragma once
#include <chrono>

namespace eyelens {

using Clock = std::chrono::steady_clock;

// Seconds from t0 until now.
inline double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace eyelens
