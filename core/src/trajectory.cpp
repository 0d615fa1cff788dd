// The precompiled trajectory instantiations (capacity kDefaultTrajectoryCapacity, double and
// float), built with the shipping flags; trajectory.hpp declares them extern.
#include "spb/trajectory.hpp"

namespace spb {

template class Trajectory<kDefaultTrajectoryCapacity, double>;
template class Trajectory<kDefaultTrajectoryCapacity, float>;
template Sample<double> Trajectory<kDefaultTrajectoryCapacity, double>::evaluate<Eval::Pose>(
    double, TrajectoryCursor&) const noexcept;
template Sample<double> Trajectory<kDefaultTrajectoryCapacity, double>::evaluate<Eval::Velocity>(
    double, TrajectoryCursor&) const noexcept;
template Sample<double> Trajectory<kDefaultTrajectoryCapacity, double>::evaluate<Eval::Acceleration>(
    double, TrajectoryCursor&) const noexcept;
template Sample<double> Trajectory<kDefaultTrajectoryCapacity, double>::evaluate<Eval::Jerk>(
    double, TrajectoryCursor&) const noexcept;
template Sample<float> Trajectory<kDefaultTrajectoryCapacity, float>::evaluate<Eval::Pose>(
    float, TrajectoryCursor&) const noexcept;
template Sample<float> Trajectory<kDefaultTrajectoryCapacity, float>::evaluate<Eval::Velocity>(
    float, TrajectoryCursor&) const noexcept;
template Sample<float> Trajectory<kDefaultTrajectoryCapacity, float>::evaluate<Eval::Acceleration>(
    float, TrajectoryCursor&) const noexcept;
template Sample<float> Trajectory<kDefaultTrajectoryCapacity, float>::evaluate<Eval::Jerk>(
    float, TrajectoryCursor&) const noexcept;

}  // namespace spb
