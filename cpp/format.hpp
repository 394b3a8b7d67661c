// Numbers in messages. One rule for every message of the core: the shortest text that reads
// back as the same double (%g style, independent of the locale), so a value echoed from the
// input shows exactly what was given (0.1, not 0.10000000000000001) and two values that differ
// never print alike (a grid end 1e-12 off R_lens, a pressure radius that repeats its neighbour).
#pragma once
#include <charconv>
#include <string>

namespace eyelens {

inline std::string format_number(double x) {
    char b[32];  // the longest shortest form, -1.2345678901234567e-308, has 24 characters
    const auto end = std::to_chars(b, b + sizeof b, x, std::chars_format::general).ptr;
    return std::string(b, end);
}

}  // namespace eyelens
