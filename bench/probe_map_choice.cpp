// Probe: which intrinsic criterion tells a map from its half-turned twin on humans?
//
//   probe_map_choice SRC DST GT_SRC.vts GT_DST.vts MAP...
//
// Builds the ground-truth map (the .vts pairs as a partial seed, completed by ZoomOut), the flip-free
// step's descriptor candidate, and scores each of them and of the given maps by several criteria.
// For each map it prints: its distance to the truth (mean |x_t(T v) - x_t(T_true v)| / sqrt(area of
// the target)), the spectral residual in 30 and 120 functions, the pointwise WKS error from 30, 60
// and 120 eigenpairs, the descriptor energy at the map's C, and the orientation ratio. An experiment,
// not a test: bench/README.md reports what it found.
#include <spectral_corr/map_choice.h>
#include <spectral_corr/map_io.h>
#include <spectral_corr/mesh_io.h>
#include <spectral_corr/pipeline.h>

#include <cstdio>
#include <iostream>

namespace sc = spectral_corr;

namespace {
// the target basis row of each source basis row's image (-1: none), as spectral_residual takes it
Eigen::VectorXi image_rows(const sc::LaplaceBasis& s, const sc::LaplaceBasis& t, const sc::VertexMap& map,
                           Eigen::Index num_dst_vertices) {
  std::vector<int> trow(num_dst_vertices, -1);
  for (size_t r = 0; r < t.vertices.size(); ++r) trow[t.vertices[r]] = int(r);
  Eigen::VectorXi img(s.vertices.size());
  for (size_t r = 0; r < s.vertices.size(); ++r) {
    const int w = map(s.vertices[r]);
    img(r) = w >= 0 ? trow[w] : -1;
  }
  return img;
}

// mass-weighted mean squared distance of WKS descriptors along the map, in the source basis' rows
double wks_error(const sc::LaplaceBasis& s, const sc::LaplaceBasis& t, const sc::VertexMap& map, int basis_size) {
  sc::WaveKernelOptions o;
  o.basis_size = basis_size;
  const Eigen::MatrixXd ds = sc::wave_kernel_signature(s, o), dt = sc::wave_kernel_signature(t, o);
  std::vector<int> trow(t.vertices.back() + 1, -1);
  for (size_t r = 0; r < t.vertices.size(); ++r) trow[t.vertices[r]] = int(r);
  double sum = 0, mass = 0;
  for (size_t r = 0; r < s.vertices.size(); ++r) {
    const int w = map(s.vertices[r]);
    if (w < 0 || w >= int(trow.size()) || trow[w] < 0) continue;
    sum += s.mass(r) * (ds.row(r) - dt.row(trow[w])).squaredNorm();
    mass += s.mass(r);
  }
  return sum / mass;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 5) {
    std::cerr << "usage: probe_map_choice SRC DST GT_SRC.vts GT_DST.vts MAP...\n";
    return 2;
  }
  sc::PipelineOptions o;
  const sc::Mesh src_mesh = sc::read_mesh(argv[1]), dst_mesh = sc::read_mesh(argv[2]);
  const sc::PreparedShape S = sc::prepare_shape(src_mesh, o), T = sc::prepare_shape(dst_mesh, o);
  const std::vector<int> a = sc::read_index_list(argv[3], true), b = sc::read_index_list(argv[4], true);
  sc::VertexMap seed = sc::VertexMap::Constant(src_mesh.num_vertices(), -1);
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) seed(a[i]) = b[i];
  sc::ZoomOutOptions zo = o.zoomout;
  zo.global_search_size = 0;
  const sc::VertexMap truth = sc::zoomout(S.basis, T.basis, seed, zo, 2).map;

  const sc::FunctionalMapEnergy energy =
      sc::functional_map_energy(S.mesh, S.basis, T.mesh, T.basis, o.flip_free.descriptors);
  const Eigen::MatrixXd C = sc::minimize_functional_map_energy(energy);
  sc::VertexMap dseed = sc::point_map_from_functional_map(S.basis, T.basis, C, S.mesh.num_vertices(), 2);
  sc::ZoomOutOptions co = o.zoomout;
  co.global_search_size = 0;
  co.initial_size = 30;
  co.step = 10;
  const sc::VertexMap candidate = sc::zoomout(S.basis, T.basis, dseed, co, 2).map;

  std::vector<std::pair<std::string, sc::VertexMap>> maps = {{"truth", truth}, {"descriptor", candidate}};
  for (int i = 5; i < argc; ++i) maps.emplace_back(argv[i], sc::read_vertex_map(argv[i], src_mesh.num_vertices()));
  const double unit = std::sqrt(sc::surface_area(T.mesh));
  const sc::MapChoice choice = [&] {
    std::vector<sc::VertexMap> m;
    for (auto& p : maps) m.push_back(p.second);
    return sc::choose_map(energy, S.basis, T.basis, m);
  }();
  std::printf("%-12s %8s %9s %9s %9s %9s %9s %9s %7s\n", "map", "to_truth", "res30", "res120", "wks30", "wks60",
              "wks120", "energy", "orient");
  for (size_t m = 0; m < maps.size(); ++m) {
    const sc::VertexMap& map = maps[m].second;
    double d = 0;
    int n = 0;
    for (Eigen::Index v = 0; v < map.size(); ++v)
      if (map(v) >= 0 && truth(v) >= 0) d += (T.mesh.V.row(map(v)) - T.mesh.V.row(truth(v))).norm(), ++n;
    std::string name = maps[m].first;
    if (name.size() > 12) name = name.substr(name.size() - 12);
    std::printf("%-12s %8.4f %9.5f %9.5f %9.5f %9.5f %9.5f %9.4g %7.3f\n", name.c_str(), d / n / unit,
                sc::spectral_residual(S.basis, T.basis, image_rows(S.basis, T.basis, map, T.mesh.num_vertices()), 30),
                sc::spectral_residual(S.basis, T.basis, image_rows(S.basis, T.basis, map, T.mesh.num_vertices()), 120),
                wks_error(S.basis, T.basis, map, 30), wks_error(S.basis, T.basis, map, 60),
                wks_error(S.basis, T.basis, map, 120), choice.scores[m].energy, choice.scores[m].orientation_ratio);
  }
  return 0;
}
