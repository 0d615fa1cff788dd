// Eigen peers: Quaterniond::slerp (the textbook orientation interpolation) and the damped
// pseudo-inverse of eq. 32 through JacobiSVD (the textbook baseline for spb's, which avoids the
// SVD). Both rows use the same damping threshold and the same Jacobians.
#include <Eigen/SVD>

#include <cmath>
#include <string>
#include <vector>

#include "harness.hpp"
#include "spb/damped_pseudo_inverse.hpp"
#include "scenario.hpp"

namespace spb::bench {
namespace {

std::unique_ptr<Runner> make_slerp() {
  const std::vector<PoseWaypoint> w = evaluation_path();
  struct State {
    Eigen::Quaterniond q1, q2;
    std::vector<double> u;
    std::size_t i = 0;
  };
  State s{w[1].q, w[2].q, spread(0.0, 1.0), 0};
  auto eval = [s]() mutable {
    const double u = s.u[s.i];
    s.i = s.i + 1 == s.u.size() ? 0 : s.i + 1;
    return s.q1.slerp(u, s.q2);
  };
  auto verify = [](const Eigen::Quaterniond& q) {
    return std::abs(q.norm() - 1.0) < 1e-12 ? std::string() : std::string("slerp not unit");
  };
  return make_runner(eval, verify);
}

std::unique_ptr<Runner> make_svd_pinv() {
  struct State {
    std::vector<Eigen::Matrix<double, 6, 7>> J;
    std::size_t i = 0;
  };
  State s;
  for (const ControlInput& c : control_inputs()) s.J.push_back(lwa4_jacobian(c.q));
  auto eval = [s]() mutable {
    const Eigen::Matrix<double, 6, 7>& J = s.J[s.i];
    s.i = s.i + 1 == s.J.size() ? 0 : s.i + 1;
    const Eigen::JacobiSVD<Eigen::Matrix<double, 6, 7>> svd(J, Eigen::ComputeFullU |
                                                                   Eigen::ComputeFullV);
    const Eigen::Matrix<double, 6, 1> sigma = svd.singularValues();
    const Eigen::Matrix<double, 6, 1> gain =
        sigma.cwiseQuotient(sigma.array().square().max(kSMin * kSMin).matrix());
    const Eigen::Matrix<double, 7, 6> pinv =
        svd.matrixV().leftCols<6>() * gain.asDiagonal() * svd.matrixU().transpose();
    return std::make_pair(J, pinv);
  };
  auto verify = [](const std::pair<Eigen::Matrix<double, 6, 7>, Eigen::Matrix<double, 7, 6>>& r) {
    spb::DampedPseudoInverse<7, double> spb_pinv;
    if (!spb_pinv.compute(r.first, kSMin).ok()) return std::string("spb pseudo-inverse failed");
    const double scale = 1.0 + r.second.norm();
    return (r.second - spb_pinv.matrix()).norm() < 1e-9 * scale
               ? std::string()
               : std::string("JacobiSVD eq. 32 pseudo-inverse differs from spb's");
  };
  return make_runner(eval, verify);
}

}  // namespace

void add_peer_eigen_cases(std::vector<Case>& cases) {
  cases.push_back({"eigen.slerp", Section::Evaluation, "peer: Eigen Quaterniond::slerp", "",
                   false, kPeriod, "", 0, make_slerp});
  cases.push_back({"eigen.svd_pinv", Section::Control,
                   "peer: Eigen JacobiSVD damped pseudo-inverse (eq. 32), 6x7", "", false, kPeriod, "", 0,
                   make_svd_pinv});
}

}  // namespace spb::bench
