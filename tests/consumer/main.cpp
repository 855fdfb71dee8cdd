// Matches an icosphere to a rotated copy of itself through the installed library.
#include <spectral_corr/spectral_corr.h>

#include <iostream>

int main() {
  namespace sc = spectral_corr;
  const sc::Mesh a = sc::procedural::icosphere(2);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const sc::Mesh b = sc::procedural::rigidly_moved(a, R, Eigen::Vector3d(1, 0, 0));
  sc::PipelineOptions options;
  options.num_samples = 30;
  const sc::MatchResult r = sc::match(a, b, options);
  std::cout << "consumer: mapped " << r.map.size() << " vertices\n";
  return r.map.size() == a.num_vertices() ? 0 : 1;
}
