// Explicit instantiations of the kinematics and control templates for the 7-joint LWA4D in
// double (hosts, Cortex-M7) and float (Cortex-M4F), compiled here with the shipping flags.

#include "spb/chain.hpp"
#include "spb/damped_pseudo_inverse.hpp"
#include "spb/lwa4d.hpp"
#include "spb/workspace_controller.hpp"

namespace spb {

template class Chain<kLwa4dDofs, double>;
template class Chain<kLwa4dDofs, float>;
template class DampedPseudoInverse<kLwa4dDofs, double>;
template class DampedPseudoInverse<kLwa4dDofs, float>;
template class WorkspaceController<kLwa4dDofs, double>;
template class WorkspaceController<kLwa4dDofs, float>;

}  // namespace spb
