#pragma once
// Number formatting for messages. Internal header.

#include <cstdio>
#include <string>

namespace hybridreg {

// printf formats are Python's format specs, so messages read as Python's
// would: "%g" is f"{x:g}", "%.3g" is f"{x:.3g}".
inline std::string FormatNumber(double value, const char* format = "%g") {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

// Three significant digits, f"{x:.3g}".
inline std::string FormatShort(double value) { return FormatNumber(value, "%.3g"); }

}  // namespace hybridreg
