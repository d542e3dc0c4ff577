// The one translation unit that instantiates the PN autodiff cost function.

#include "hybridreg/pn_cost.hpp"

namespace hybridreg {

ceres::CostFunction* HybridResidual::Create(const PnMeasurement& measurement) {
  return new ceres::AutoDiffCostFunction<HybridResidual, HybridResidual::kNumResiduals, 4, 3, 4, 3,
                                         4, 3>(new HybridResidual(measurement));
}

}  // namespace hybridreg
