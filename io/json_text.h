// furrow — the few JSON-writing helpers of the run outputs (summary.json, run.json): numbers that read
// back exactly, escaped strings, a 64-bit hash in hex.
#pragma once

#include <cstdint>
#include <string>

namespace furrow {

/// A double with 17 significant digits; "null" if not finite.
std::string jsonNumber(double value);
/// A quoted, escaped JSON string.
std::string jsonString(const std::string& text);
/// 16 hex digits.
std::string hex(std::uint64_t value);

}  // namespace furrow
