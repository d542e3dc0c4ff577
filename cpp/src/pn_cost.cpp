// The one translation unit that instantiates the PN autodiff cost function.

#include "hybridreg/pn_cost.hpp"

namespace hybridreg {

ceres::CostFunction* HybridResidual::Create(const Pose& tracker_from_marker,
                                            const Pose& base_from_flange,
                                            const Pose& platform_from_tool, double w_rot,
                                            double w_trans) {
  return new ceres::AutoDiffCostFunction<HybridResidual, HybridResidual::kNumResiduals, 4, 3,
                                         4, 3, 4, 3>(
      new HybridResidual(
          PnMeasurement(tracker_from_marker, base_from_flange, platform_from_tool, w_rot, w_trans)));
}

}  // namespace hybridreg
