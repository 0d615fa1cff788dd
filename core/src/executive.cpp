// Explicit instantiations of the executive's templates for the shipped scalar types, so the
// headers are compiled with the shipping flags (no exceptions, no RTTI, no Eigen heap).

#include "spb/cyclic_executive.hpp"
#include "spb/latency_stats.hpp"
#include "spb/safe_stop.hpp"
#include "spb/spsc_ring.hpp"

namespace spb {

template class LatencyHistogram<2048>;
template class SafeStop<7, double>;
template class SafeStop<7, float>;
template class SpscRing<std::uint64_t, 1024>;

}  // namespace spb
