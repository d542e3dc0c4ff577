#pragma once
// Cooperative cancellation (Ctrl-C). A signal handler, or another thread,
// requests an interrupt; the core's long loops and every Ceres iteration poll
// it and throw Interrupted, so a solve stops within one loop step and returns
// nothing half-done. The Python module turns Interrupted into
// KeyboardInterrupt (cpp/bindings/common.hpp, Interruptible).

#include <exception>

namespace hybridreg {

class Interrupted : public std::exception {
 public:
  const char* what() const noexcept override { return "interrupted"; }
};

// Async-signal-safe: a lock-free atomic store.
void RequestInterrupt() noexcept;
void ClearInterrupt() noexcept;
bool InterruptRequested() noexcept;

// Throws Interrupted when an interrupt was requested.
inline void CheckInterrupt() {
  if (InterruptRequested()) throw Interrupted();
}

}  // namespace hybridreg
