#include <spectral_corr/pipeline.h>

#include <chrono>
#include <exception>
#include <thread>

namespace spectral_corr {

MatchResult match(const Mesh& src, const Mesh& dst, const PipelineOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  validate_mesh(src, "source mesh");
  validate_mesh(dst, "target mesh");
  if (options.progress) options.progress("building geodesic solvers (" + to_string(options.geodesics) + ")");
  // The two factorizations are independent: build them side by side when threads allow.
  std::unique_ptr<GeodesicSolver> src_solver, dst_solver;
  const int threads =
      options.threads <= 0 ? static_cast<int>(std::max(1u, std::thread::hardware_concurrency())) : options.threads;
  detail::run_both(
      threads >= 2, [&] { src_solver = std::make_unique<GeodesicSolver>(src, options.geodesics); },
      [&] { dst_solver = std::make_unique<GeodesicSolver>(dst, options.geodesics); });
  const double setup = detail::seconds_since(t0);
  MatchResult result = match_with(src, *src_solver, dst, *dst_solver, options);
  result.timings.geodesic_setup = setup;
  result.timings.total += setup;
  return result;
}

}  // namespace spectral_corr
