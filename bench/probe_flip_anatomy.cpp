// Probe: why does a human pair come out flipped? Two questions, on one pair with ground truth.
//
//   probe_flip_anatomy SRC DST GT_SRC.vts GT_DST.vts GT_SRC.sym.vts [BASE_MAP]
//
// 1. Does the objective prefer the wrong map? The ground-truth correspondence restricted to the
//    base vertices (each source base vertex's true image, snapped to the nearest target base
//    vertex) is scored, then solved from (its consistent candidates, one spectral solve) and
//    improved as the pipeline improves a hypothesis; with BASE_MAP (spectral_corr --base-map) the
//    pipeline's own base map is scored the same way. The WKS cost of each (mean over matched base
//    pairs of |d_s - d_t|^2 / (|d_s|^2 + |d_t|^2), WKS from 20 to 120 eigenpairs) says whether a
//    local descriptor could break a tie the consistency cannot.
// 2. Which self-maps does the source have? Every non-identity self-alignment hypothesis of its
//    MDS embedding is solved, improved by reassignment, and cleaned towards each orientation sign
//    (three orientation-filtered rounds), as candidates for the symmetry composition; each is
//    printed with its consistency, orientation vote, mean displacement and mean distance to the
//    true left/right mirror (GT_SRC.sym.vts), both in sampling radii.
//
// An experiment, not a test: bench/results/flip_anatomy_2026-12-18.md reports what it found.
#include <spectral_corr/map_io.h>
#include <spectral_corr/mesh_io.h>
#include <spectral_corr/pipeline.h>
#include <spectral_corr/wave_kernel_signature.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

namespace sc = spectral_corr;

namespace {
// the base vertex geodesically nearest to mesh vertex v (the sampling's rows hold the distances)
int nearest_base(const sc::Sampling& s, int v) {
  Eigen::Index i;
  s.distances.col(v).minCoeff(&i);
  return static_cast<int>(i);
}

// the mesh vertex of `given` nearest (Euclidean) to vertex v: where a .vts row stands for v
size_t nearest_row(const sc::Mesh& m, const std::vector<int>& given, int v) {
  size_t best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < given.size(); ++k) {
    const double d = (m.V.row(given[k]) - m.V.row(v)).squaredNorm();
    if (d < best_d) best_d = d, best = k;
  }
  return best;
}

void add_pair(sc::BaseAssignment& a, int i, int j) {
  a.src.push_back(i);
  a.dst.push_back(j);
  a.score.push_back(1);
  a.candidate.push_back(0);
}

// 'src dst score' lines of spectral_corr --base-map (vertex ids), snapped to base indices
sc::BaseAssignment read_base_map(const std::string& path, const sc::Sampling& s, const sc::Sampling& t) {
  sc::BaseAssignment a;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    int u, v;
    if (line.empty() || line[0] == '#' || std::sscanf(line.c_str(), "%d %d", &u, &v) != 2) continue;
    add_pair(a, nearest_base(s, u), nearest_base(t, v));
  }
  return a;
}

double wks_cost(const sc::BaseAssignment& a, const sc::PreparedShape& S, const sc::PreparedShape& T, int basis_size) {
  sc::WaveKernelOptions o;
  o.basis_size = basis_size;
  const Eigen::MatrixXd ds = sc::wave_kernel_signature(S.basis, o), dt = sc::wave_kernel_signature(T.basis, o);
  std::vector<int> srow(S.mesh.num_vertices(), -1), trow(T.mesh.num_vertices(), -1);
  for (size_t r = 0; r < S.basis.vertices.size(); ++r) srow[S.basis.vertices[r]] = int(r);
  for (size_t r = 0; r < T.basis.vertices.size(); ++r) trow[T.basis.vertices[r]] = int(r);
  double sum = 0;
  int n = 0;
  for (int q = 0; q < a.size(); ++q) {
    const int r = srow[S.sampling.base_vertices[a.src[q]]], t = trow[T.sampling.base_vertices[a.dst[q]]];
    if (r < 0 || t < 0) continue;
    sum += (ds.row(r) - dt.row(t)).squaredNorm() / (ds.row(r).squaredNorm() + dt.row(t).squaredNorm());
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 6) {
    std::cerr << "usage: probe_flip_anatomy SRC DST GT_SRC.vts GT_DST.vts GT_SRC.sym.vts [BASE_MAP]\n";
    return 2;
  }
  const sc::PipelineOptions o;
  const sc::Mesh src_mesh = sc::read_mesh(argv[1]), dst_mesh = sc::read_mesh(argv[2]);
  const sc::PreparedShape S = sc::prepare_shape(src_mesh, o), T = sc::prepare_shape(dst_mesh, o);
  const std::vector<int> gt_src = sc::read_index_list(argv[3], true), gt_dst = sc::read_index_list(argv[4], true),
                         gt_src_mirror = sc::read_index_list(argv[5], true);
  const sc::BaseEmbedding E =
      sc::align_base_embeddings(S.embedding, T.embedding, S.unit, T.unit, o.alignment, o.geodesic_scale);
  const sc::AffinityParameters params =
      sc::resolve_affinity(o.affinity, 0.5 * (S.sampling.radius + T.sampling.radius * E.scale));
  const std::vector<int>&bs = S.sampling.base_vertices, &bt = T.sampling.base_vertices;
  const sc::SampledShape A{S.mesh, bs, E.src_distances, S.normals}, B{T.mesh, bt, E.dst_distances, T.normals};

  // 1. the truth on the base vertices, one source base vertex per target base vertex
  sc::BaseAssignment truth;
  std::vector<char> taken(bt.size(), 0);
  for (size_t i = 0; i < bs.size(); ++i) {
    const int j = nearest_base(T.sampling, gt_dst[nearest_row(S.mesh, gt_src, bs[i])]);
    if (!taken[j]) taken[j] = 1, add_pair(truth, int(i), j);
  }
  auto report = [&](const char* what, const sc::BaseAssignment& a) {
    const sc::SolutionScore s = sc::score_assignment(a, A, B, params, o.solve.orientation, S.unit);
    std::printf("%-22s matched %3d consistency %.4f isometric %.4f orientation %+.2f  WKS cost", what, a.size(),
                s.consistency, s.isometric_error, s.orientation);
    for (int k : {20, 30, 60, 120}) std::printf(" k%d %.3f", k, wks_cost(a, S, T, k));
    std::printf("\n");
  };
  report("truth on base vertices", truth);
  const sc::CandidateSet P =
      sc::candidates_from_assignment(truth, E.src_distances, E.dst_distances, params, o.candidates);
  const sc::SpectralSolution solved = sc::solve_candidates(P, A, B, params, o.solve, S.unit);
  report("solved from the truth", solved.assignment);
  const sc::ImprovedHypothesis improved =
      sc::improve_solution(solved, A, B, params, o.candidates, o.solve, o.reassignment, S.unit);
  report("... and improved", improved.solution.assignment);
  if (argc > 6) report("pipeline's base map", read_base_map(argv[6], S.sampling, T.sampling));

  // 2. the source's self-maps
  const int n = static_cast<int>(bs.size());
  std::vector<int> mirror(n);
  for (int i = 0; i < n; ++i) mirror[i] = nearest_base(S.sampling, gt_src_mirror[nearest_row(S.mesh, gt_src, bs[i])]);
  const Eigen::MatrixXd& D = S.embedding.distances;
  const double radius = S.sampling.radius;
  const sc::AffinityParameters self_params = sc::resolve_affinity(o.affinity, radius);
  const sc::SampledShape self{S.mesh, bs, D, S.normals};
  auto show = [&](const char* what, const sc::SpectralSolution& s) {
    double moved = 0, to_mirror = 0;
    const sc::BaseAssignment& a = s.assignment;
    for (int q = 0; q < a.size(); ++q) moved += D(a.src[q], a.dst[q]), to_mirror += D(mirror[a.src[q]], a.dst[q]);
    std::printf("  %-12s matched %3d consistency %.4f orientation %+.2f moved %5.2f r  from the mirror %5.2f r\n", what,
                a.size(), s.score.consistency, s.score.orientation, moved / a.size() / radius,
                to_mirror / a.size() / radius);
  };
  const sc::Alignment alignment =
      sc::align_embeddings(S.embedding.mds.points, S.embedding.mds.points, S.unit, S.unit, o.alignment);
  for (size_t h = 0; h < alignment.hypotheses.size() && h <= size_t(o.symmetry.self_alignments); ++h) {
    if (alignment.hypotheses[h].rotation == Eigen::Matrix3d::Identity()) continue;
    std::printf("self-alignment %zu (chamfer %.4f%s)\n", h, alignment.hypotheses[h].chamfer,
                alignment.hypotheses[h].mirror ? ", mirror" : "");
    const sc::CandidateSet Q = sc::nearest_candidates(alignment.aligned_src(h), alignment.dst_points, o.candidates);
    const sc::SpectralSolution first = sc::solve_candidates(Q, self, self, self_params, o.solve, S.unit);
    show("first solve", first);
    const sc::SpectralSolution plain =
        sc::improve_by_reassignment(first, self, self, self_params, o.candidates, o.solve, o.reassignment, S.unit)
            .solution;
    show("reassigned", plain);
    for (const double sign : {1.0, -1.0}) {
      sc::SpectralSolution cleaned = plain;
      for (int round = 0; round < 3 && cleaned.assignment.size() >= 3; ++round) {
        const sc::OrientationAgreement agrees(cleaned.assignment, self, self, sign, o.solve.orientation.neighbours);
        const sc::CandidateSet R =
            sc::candidates_from_assignment(cleaned.assignment, D, D, self_params, o.candidates, agrees);
        if (R.size() == 0) break;
        cleaned = sc::solve_candidates(R, self, self, self_params, o.solve, S.unit);
      }
      show(sign > 0 ? "cleaned +" : "cleaned -", cleaned);
    }
  }
  return 0;
}
