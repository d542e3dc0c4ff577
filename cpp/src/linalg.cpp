// The one instantiation of the dynamic-size eigen-decomposition (linalg.hpp).

#include "linalg.hpp"

namespace hybridreg {

SymmetricEigen EigenDecompose(const Eigen::MatrixXd& symmetric) {
  return SymmetricEigen(symmetric);
}

}  // namespace hybridreg
