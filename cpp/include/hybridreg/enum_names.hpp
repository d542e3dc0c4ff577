#pragma once
// The name of each value of an enum, written once: next to each enum, a
// constexpr Names(Enum) returns its table; the core's messages read it through
// Name(value), and the bindings make the Python enum from it.

#include <array>
#include <cstddef>

namespace hybridreg {

template <typename Enum>
struct EnumName {
  Enum value;
  const char* name;
};

template <typename Enum, std::size_t N>
using EnumNames = std::array<EnumName<Enum>, N>;

// The name of `value` in its enum's table (found by argument-dependent
// lookup); "unknown" for a value outside it.
template <typename Enum>
const char* Name(Enum value) {
  for (const EnumName<Enum>& entry : Names(value)) {
    if (entry.value == value) return entry.name;
  }
  return "unknown";
}

}  // namespace hybridreg
