// Explicit instantiations so that the time parameterization is compiled with the shipping
// flags (no exceptions, no RTTI, no Eigen heap) for both scalar types.

#include "spb/time_parameterization.hpp"

namespace spb {

template SphericalBlendBound<double> spherical_blend_bound<double>(const Eigen::Matrix<double, 3, 1>&,
                                                                   const Eigen::Matrix<double, 3, 1>&,
                                                                   double) noexcept;
template SphericalBlendBound<float> spherical_blend_bound<float>(const Eigen::Matrix<float, 3, 1>&,
                                                                 const Eigen::Matrix<float, 3, 1>&,
                                                                 float) noexcept;
template class TimeParameterization<64, double>;
template class TimeParameterization<64, float>;

}  // namespace spb
