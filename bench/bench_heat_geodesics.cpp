// Benchmark of our heat method (heat_geodesics.h) against CGAL's (geodesics.h): construction
// time, per-source query time (1 and 2 threads, measured interleaved run by run, medians) and
// the relative mean error against CGAL's exact geodesics, on a 5k and a 52k TOSCA mesh. Also
// Eigen's own SimplicialLDLT solve of a dense block of right-hand sides against column by column.
//
// Usage: bench_heat_geodesics [runs] [sources] [exact_sources_small] [exact_sources_big] [mesh ...]
//   runs     interleaved repetitions, median reported (default 5)
//   sources  sources per timed batch (default 32)
//   exact_sources_small / _big  sources compared with the exact method on meshes below / above
//            10000 vertices (default 5 / 2; the exact method costs ~0.3 s / ~10 s per source)
//   mesh     paths (default: tosca_r5k cat0 and tosca michael0 from the shared data)
#include <spectral_corr/exceptions.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/heat_geodesics.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/mesh_io.h>

#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <vector>

using namespace spectral_corr;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double relative_mean_error(const Eigen::VectorXd& d, const Eigen::VectorXd& ref) {
  return (d - ref).cwiseAbs().mean() / ref.mean();
}

/// One method under test: its build time and a batch query.
struct Method {
  std::string name;
  std::function<Eigen::MatrixXd(const std::vector<int>&, int)> query;
  double build_s = 0;
  std::vector<double> t1, t2;  ///< per-source seconds, 1 and 2 threads, one entry per run
  double error = 0;
};

/// Eigen's SimplicialLDLT of the plain M + tL (cotan, uniform t = mean edge^2): a dense block of
/// k right-hand sides in one solve() against k single-column solves.
void eigen_block_probe(const Mesh& m, int runs) {
  const Eigen::Index nv = m.num_vertices();
  std::vector<Eigen::Triplet<double>> tr;
  double mean_edge = 0;
  for (Eigen::Index f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int i = m.F(f, k), j = m.F(f, (k + 1) % 3), o = m.F(f, (k + 2) % 3);
      const Eigen::Vector3d a = m.V.row(i) - m.V.row(o), b = m.V.row(j) - m.V.row(o);
      const double w = 0.5 * a.dot(b) / std::max(a.cross(b).norm(), 1e-300);
      tr.emplace_back(i, j, -w), tr.emplace_back(j, i, -w), tr.emplace_back(i, i, w), tr.emplace_back(j, j, w);
      mean_edge += (m.V.row(j) - m.V.row(i)).norm();
    }
  mean_edge /= 3.0 * static_cast<double>(m.num_faces());
  Eigen::SparseMatrix<double> L(nv, nv), A(nv, nv);
  L.setFromTriplets(tr.begin(), tr.end());
  A = L * (mean_edge * mean_edge);
  for (Eigen::Index i = 0; i < nv; ++i) A.coeffRef(i, i) += mean_edge * mean_edge;  // M ~ h^2 I
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
  for (int k : {8, 32}) {
    Eigen::MatrixXd B = Eigen::MatrixXd::Random(nv, k), X(nv, k);
    std::vector<double> block, cols;
    for (int r = 0; r < runs; ++r) {
      auto t0 = Clock::now();
      X = ldlt.solve(B);
      block.push_back(seconds_since(t0) / k);
      t0 = Clock::now();
      for (int c = 0; c < k; ++c) X.col(c) = ldlt.solve(B.col(c));
      cols.push_back(seconds_since(t0) / k);
    }
    std::printf("  Eigen SimplicialLDLT, %2d right-hand sides: %.3f ms per column as one dense block, "
                "%.3f ms column by column\n",
                k, 1e3 * median(block), 1e3 * median(cols));
  }
}

void bench_mesh(const std::string& path, int runs, int num_sources, int exact_sources) {
  Mesh mesh = read_mesh(path);
  const Eigen::Index flipped = orient_faces_consistently(mesh, path);
  const Eigen::Index nv = mesh.num_vertices();
  std::printf("\n%s: %ld vertices, %ld faces (%ld re-oriented)\n", path.c_str(), static_cast<long>(nv),
              static_cast<long>(mesh.num_faces()), static_cast<long>(flipped));
  std::fflush(stdout);
  std::vector<int> sources, exact_src;
  for (int i = 0; i < num_sources; ++i) sources.push_back(static_cast<int>((static_cast<long>(i) * 7919 + 11) % nv));
  for (int i = 0; i < exact_sources; ++i)
    exact_src.push_back(static_cast<int>((static_cast<long>(i) * 104729 + 3) % nv));

  std::vector<Method> methods;
  std::vector<std::shared_ptr<void>> keep;  // the solvers
  auto add_cgal = [&](GeodesicMethod g) {
    const auto t0 = Clock::now();
    auto s = std::make_shared<GeodesicSolver>(mesh, g);
    Method m;
    m.name = "CGAL " + to_string(g);
    m.query = [s](const std::vector<int>& src, int th) { return s->distances_from(src, th); };
    m.build_s = seconds_since(t0);
    s->distances_from(sources, 2);  // warm-up: the second thread's engine
    keep.push_back(s);
    methods.push_back(std::move(m));
  };
  auto add_ours = [&](const std::string& name, HeatGeodesicsOptions o) {
    const auto t0 = Clock::now();
    auto s = std::make_shared<HeatGeodesics>(mesh, o);
    Method m;
    m.name = name;
    m.query = [s](const std::vector<int>& src, int th) { return s->distances_from(src, th); };
    m.build_s = seconds_since(t0);
    std::printf("  %-28s flips %ld, refused %ld, non-Delaunay left %ld, mollify eps %.2g h\n", name.c_str(),
                s->stats().flips, s->stats().refused_flips, s->stats().non_delaunay_edges,
                s->stats().max_mollify_epsilon);
    keep.push_back(s);
    methods.push_back(std::move(m));
  };
  add_cgal(GeodesicMethod::HeatIntrinsicDelaunay);
  add_cgal(GeodesicMethod::HeatDirect);
  HeatGeodesicsOptions o;
  o.block_size = 1;
  add_ours("fast-heat (block 1)", o);
  o.block_size = 4;
  add_ours("fast-heat (block 4)", o);
  o.block_size = 8;
  add_ours("fast-heat (block 8)", o);
  o.block_size = 16;
  add_ours("fast-heat (block 16)", o);
  o.block_size = 8;
  o.intrinsic_delaunay = false;
  add_ours("fast-heat, no flips (block 8)", o);

  for (int r = 0; r < runs; ++r)
    for (Method& m : methods)
      for (int th : {1, 2}) {
        const auto t0 = Clock::now();
        const Eigen::MatrixXd D = m.query(sources, th);
        (th == 1 ? m.t1 : m.t2).push_back(seconds_since(t0) / num_sources);
      }

  // accuracy against the exact method
  const auto te = Clock::now();
  const GeodesicSolver exact(mesh, GeodesicMethod::Exact);
  const Eigen::MatrixXd E = exact.distances_from(exact_src, 2);
  const double exact_s = seconds_since(te) / exact_sources;
  for (Method& m : methods) {
    const Eigen::MatrixXd D = m.query(exact_src, 1);
    double sum = 0;
    for (int i = 0; i < exact_sources; ++i) sum += relative_mean_error(D.row(i).transpose(), E.row(i).transpose());
    m.error = sum / exact_sources;
  }
  std::printf("  %-30s %9s %12s %12s %14s\n", "method", "build s", "ms/src 1th", "ms/src 2th", "rel err exact");
  for (const Method& m : methods)
    std::printf("  %-30s %9.3f %12.3f %12.3f %14.4f\n", m.name.c_str(), m.build_s, 1e3 * median(m.t1),
                1e3 * median(m.t2), m.error);
  std::printf("  (%d runs x %d sources interleaved; error: mean over %d sources of mean|d - exact| / mean exact;"
              " exact %.2f s per source)\n",
              runs, num_sources, exact_sources, exact_s);
  eigen_block_probe(mesh, runs);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::atoi(argv[1]) : 5;
  const int num_sources = argc > 2 ? std::atoi(argv[2]) : 32;
  const int exact_small = argc > 3 ? std::atoi(argv[3]) : 5;
  const int exact_big = argc > 4 ? std::atoi(argv[4]) : 2;
  std::vector<std::string> paths;
  for (int i = 5; i < argc; ++i) paths.push_back(argv[i]);
  if (paths.empty())
    paths = {std::string(SC_SHARED_DATA) + "/tosca_r5k/meshes/cat0.off.gz",
             std::string(SC_SHARED_DATA) + "/tosca/meshes/michael0.off.gz"};
  try {
    for (const std::string& p : paths) {
      const Mesh probe = read_mesh(p);
      bench_mesh(p, runs, num_sources, probe.num_vertices() < 10000 ? exact_small : exact_big);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_heat_geodesics: %s\n", e.what());
    return 1;
  }
  return 0;
}
