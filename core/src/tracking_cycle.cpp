// Explicit instantiations of the tracking cycle for the 7-joint LWA4D in double (hosts,
// Cortex-M7) and float (Cortex-M4F), compiled here with the shipping flags.

#include "spb/tracking_cycle.hpp"

#include "spb/lwa4d.hpp"

namespace spb {

template class TrackingCycle<kLwa4dDofs, double>;
template class TrackingCycle<kLwa4dDofs, float>;

}  // namespace spb
