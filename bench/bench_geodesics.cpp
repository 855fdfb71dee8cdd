// Benchmark of GeodesicSolver: factorization (constructor) time and per-source query time for
// heat (intrinsic Delaunay), heat-direct and exact, on a 5k and a ~50k TOSCA mesh.
//
// Usage: bench_geodesics [data_dir] [runs] [sources]
//   data_dir  folder holding tosca_r5k/ and tosca/ (default: the build's SC_SHARED_DATA)
//   runs      repetitions, median reported (default 5)
//   sources   sources per run (default 20)
//
// Meshes are read with a small gzipped-OFF parser here (header counts checked) and re-oriented
// with orient_faces_consistently, so the numbers do not depend on the state of mesh_io.
#include <spectral_corr/exceptions.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/mesh_checks.h>

#include <zlib.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

using namespace spectral_corr;

namespace {

Mesh read_off_gz(const std::string& path) {
  gzFile gz = gzopen(path.c_str(), "rb");
  if (!gz) throw IoError("cannot open " + path);
  std::string text;
  std::vector<char> buf(1 << 16);
  int n;
  while ((n = gzread(gz, buf.data(), static_cast<unsigned>(buf.size()))) > 0) text.append(buf.data(), static_cast<size_t>(n));
  gzclose(gz);
  std::istringstream in(text);
  std::string magic;
  long nv = 0, nf = 0, ne = 0;
  in >> magic >> nv >> nf >> ne;
  if (magic != "OFF" || nv <= 0 || nf <= 0) throw IoError(path + ": not a triangle OFF file");
  Mesh m;
  m.V.resize(nv, 3);
  m.F.resize(nf, 3);
  for (long i = 0; i < nv; ++i) in >> m.V(i, 0) >> m.V(i, 1) >> m.V(i, 2);
  for (long f = 0; f < nf; ++f) {
    int k = 0;
    in >> k >> m.F(f, 0) >> m.F(f, 1) >> m.F(f, 2);
    if (k != 3) throw IoError(path + ": face " + std::to_string(f) + " is not a triangle");
  }
  if (!in) throw IoError(path + ": truncated (header says " + std::to_string(nv) + " vertices, " +
                         std::to_string(nf) + " faces)");
  return m;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void bench(const std::string& name, const Mesh& mesh, GeodesicMethod method, int runs, int num_sources) {
  std::vector<double> factor_times;
  std::vector<double> per_source;
  const int factor_runs = std::max(1, std::min(runs, 3));
  std::vector<int> sources;
  for (int i = 0; i < num_sources; ++i)
    sources.push_back(static_cast<int>((static_cast<long>(i) * 7919 + 11) % mesh.num_vertices()));
  long fallbacks = 0;
  double threaded = 0;
  for (int r = 0; r < factor_runs; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    GeodesicSolver solver(mesh, method);
    factor_times.push_back(seconds_since(t0));
    if (r + 1 < factor_runs) continue;
    for (int q = 0; q < runs; ++q) {
      t0 = std::chrono::steady_clock::now();
      const Eigen::MatrixXd D = solver.distances_from(sources, 1);
      per_source.push_back(seconds_since(t0) / num_sources);
    }
    // two threads: the first batch builds a second engine per component (a second factorization)
    solver.distances_from(sources, 2);
    t0 = std::chrono::steady_clock::now();
    solver.distances_from(sources, 2);
    threaded = seconds_since(t0) / num_sources;
    fallbacks = solver.num_exact_fallbacks();
  }
  std::printf("%-10s %7ld %-12s  factor %8.3f s   per source %8.2f ms (1 thread)  %8.2f ms (2 threads)"
              "   [%d x %d sources, exact fallbacks %ld]\n",
              name.c_str(), static_cast<long>(mesh.num_vertices()), to_string(method).c_str(), median(factor_times),
              1e3 * median(per_source), 1e3 * threaded, runs, num_sources, fallbacks);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string data = argc > 1 ? argv[1] : SC_SHARED_DATA;
  const int runs = argc > 2 ? std::atoi(argv[2]) : 5;
  const int num_sources = argc > 3 ? std::atoi(argv[3]) : 20;
  try {
    struct Input {
      std::string name, path;
      bool run_exact;
    };
    const Input inputs[] = {{"cat0-5k", data + "/tosca_r5k/meshes/cat0.off.gz", true},
                            {"david0", data + "/tosca/meshes/david0.off.gz", true}};
    for (const Input& in : inputs) {
      Mesh mesh = read_off_gz(in.path);
      const Eigen::Index flipped = orient_faces_consistently(mesh, in.path);
      std::printf("%s: %ld vertices, %ld faces, %ld faces re-oriented\n", in.path.c_str(),
                  static_cast<long>(mesh.num_vertices()), static_cast<long>(mesh.num_faces()),
                  static_cast<long>(flipped));
      bench(in.name, mesh, GeodesicMethod::HeatIntrinsicDelaunay, runs, num_sources);
      bench(in.name, mesh, GeodesicMethod::HeatDirect, runs, num_sources);
      // exact (~0.26 s per source at 5k, ~11 s at 53k): 3 runs x 5 sources on the 5k mesh,
      // one run of 3 sources on the big one
      if (mesh.num_vertices() <= 10000)
        bench(in.name, mesh, GeodesicMethod::Exact, std::min(runs, 3), std::min(num_sources, 5));
      else
        bench(in.name, mesh, GeodesicMethod::Exact, 1, 3);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_geodesics: %s\n", e.what());
    return 1;
  }
  return 0;
}
