// Ctrl-C during a solve: while the GIL is released, Python cannot run its
// SIGINT handler, so the forwarder's handler also sets the core's interrupt
// flag. Nested and concurrent solves share one installation.

#include <csignal>
#include <mutex>

#include "common.hpp"
#include "hybridreg/interrupt.hpp"

namespace hybridreg::bindings {
namespace {

std::mutex forwarder_mutex;
int forwarder_depth = 0;
bool forwarder_installed = false;
struct sigaction previous_action;

extern "C" void OnSigint(int signal_number) {
  RequestInterrupt();
  // Python's own handler: it marks the signal, so PyErr_CheckSignals raises.
  if (!(previous_action.sa_flags & SA_SIGINFO) && previous_action.sa_handler != SIG_DFL &&
      previous_action.sa_handler != SIG_IGN) {
    previous_action.sa_handler(signal_number);
  }
}

}  // namespace

SigintForwarder::SigintForwarder() {
  const std::lock_guard<std::mutex> lock(forwarder_mutex);
  if (forwarder_depth++ > 0) return;
  ClearInterrupt();
  struct sigaction current;
  if (sigaction(SIGINT, nullptr, &current) != 0) return;
  // Ctrl-C ignored, or left to kill the process: nothing to forward.
  if (current.sa_flags & SA_SIGINFO || current.sa_handler == SIG_DFL ||
      current.sa_handler == SIG_IGN) {
    return;
  }
  previous_action = current;
  struct sigaction action = {};
  action.sa_handler = OnSigint;
  sigemptyset(&action.sa_mask);
  forwarder_installed = sigaction(SIGINT, &action, nullptr) == 0;
}

SigintForwarder::~SigintForwarder() {
  const std::lock_guard<std::mutex> lock(forwarder_mutex);
  if (--forwarder_depth > 0) return;
  if (forwarder_installed) sigaction(SIGINT, &previous_action, nullptr);
  forwarder_installed = false;
  ClearInterrupt();
}

void RaiseKeyboardInterrupt() {
  // Python's handler ran when the signal came; let it raise (KeyboardInterrupt
  // by default, or whatever the user's handler does).
  if (PyErr_CheckSignals() != 0) throw py::error_already_set();
  PyErr_SetNone(PyExc_KeyboardInterrupt);
  throw py::error_already_set();
}

}  // namespace hybridreg::bindings
