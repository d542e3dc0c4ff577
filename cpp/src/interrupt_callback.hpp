#pragma once
// A Ceres iteration callback that aborts the solve when an interrupt was
// requested (hybridreg/interrupt.hpp); the caller then calls CheckInterrupt().

#include <ceres/iteration_callback.h>

#include "hybridreg/interrupt.hpp"

namespace hybridreg {

class InterruptCallback final : public ceres::IterationCallback {
 public:
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    return InterruptRequested() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }
};

}  // namespace hybridreg
