// spectral_eval: score a dense map with the Princeton protocol (geodesic error on DST / sqrt(area)).
#include "cli_common.h"

#include <spectral_corr/spectral_corr.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <numeric>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace sc = spectral_corr;

namespace {

/// The command line.
struct EvalArgs {
  std::string src_path, dst_path, map_path, gt_src, gt_dst, sym, gt_dst_sym, curve_path, geodesics = "heat";
  bool one_based = false, json = false;
  int samples = 0, threads = 0;
  unsigned seed = 0;
};

/// Parse the command line into \p args.
/// \return the exit status when there is nothing more to do (help printed, usage error), else none
std::optional<int> parse(int argc, char** argv, EvalArgs& args) {
  CLI::App app{"spectral_eval: score a dense map against ground truth (Princeton protocol).\n"
               "Error per point = geodesic distance on DST between predicted and true image / sqrt(area(DST)).\n"};
  app.add_option("SRC", args.src_path, "source mesh")->required();
  app.add_option("DST", args.dst_path, "target mesh")->required();
  app.add_option("MAP", args.map_path, "dense map written by spectral_corr")->required();
  auto* a = app.add_option("--gt-src", args.gt_src,
                           "source .vts (1-based): row k of A.vts corresponds to row k of B.vts");
  auto* b = app.add_option("--gt-dst", args.gt_dst, "target .vts (1-based)");
  a->needs(b);
  b->needs(a);
  app.add_option("--sym", args.sym,
                 "per-vertex symmetry map of DST (0-based unless --one-based; TOSCA sym/*.sym are 1-based)");
  app.add_flag("--one-based", args.one_based, "the --sym file is 1-based");
  app.add_option("--gt-dst-sym", args.gt_dst_sym,
                 "target .sym.vts (1-based): mirrored ground truth, with --gt-src/--gt-dst")
      ->needs(a);
  app.add_option("--samples", args.samples, "evaluate a seeded random subset of this many points (0 = all)")
      ->check(CLI::Range(0, 100000000));
  app.add_option("--seed", args.seed, "seed of the subset");
  app.add_option("--curve", args.curve_path, "write the cumulative error curve (threshold,fraction) as CSV");
  app.add_flag("--json", args.json, "print one JSON object instead of text");
  app.add_option("-g,--geodesics", args.geodesics,
                 "geodesic method for the errors (exact is ~100x slower: use it with --samples)")
      ->check(CLI::IsMember({"heat", "heat-direct", "exact", "fast-heat"}))
      ->capture_default_str();
  app.add_option("-t,--threads", args.threads, "worker threads (0 = all cores)");
  app.footer("Exit status: 0 success, 2 usage error, 3 bad input, 5 cannot write the curve, 1 internal error.");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "spectral_eval: " << e.what() << "\n(run 'spectral_eval --help' for usage)\n";
    return 2;
  }
  return std::nullopt;
}

/// The pairs to score: from the .vts files, or the identity on SRC's vertices; then mirrored
/// through the --sym map when one is given.
sc::GroundTruth load_ground_truth(const EvalArgs& args, const sc::Mesh& src, const sc::Mesh& dst) {
  sc::GroundTruth gt;
  if (!args.gt_src.empty()) {
    gt.src = sc::read_index_list(args.gt_src, true);
    gt.dst = sc::read_index_list(args.gt_dst, true);
    if (gt.src.size() != gt.dst.size())
      throw sc::InvalidInputError(args.gt_src + " and " + args.gt_dst + " differ in length");
    if (!args.gt_dst_sym.empty()) gt.dst_sym = sc::read_index_list(args.gt_dst_sym, true);
  } else {
    if (src.num_vertices() > dst.num_vertices())
      throw sc::InvalidInputError("identity ground truth needs #V(SRC) <= #V(DST); give --gt-src/--gt-dst");
    gt = sc::identity_ground_truth(src.num_vertices());
  }
  if (!args.sym.empty()) {
    const std::vector<int> s = sc::read_index_list(args.sym, args.one_based);
    if (static_cast<Eigen::Index>(s.size()) != dst.num_vertices())
      throw sc::InvalidInputError(args.sym + ": " + std::to_string(s.size()) + " entries, DST has " +
                                  std::to_string(dst.num_vertices()) + " vertices");
    gt.dst_sym.clear();
    for (int t : gt.dst) gt.dst_sym.push_back(s[static_cast<size_t>(t)]);
  }
  return gt;
}

/// A seeded random subset of \p samples pairs, in their original order (all pairs when
/// \p samples is 0 or not smaller than their number).
sc::GroundTruth subsample(const sc::GroundTruth& gt, int samples, unsigned seed) {
  if (samples <= 0 || static_cast<size_t>(samples) >= gt.size()) return gt;
  std::vector<size_t> idx(gt.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::mt19937 rng(seed);
  std::shuffle(idx.begin(), idx.end(), rng);
  idx.resize(static_cast<size_t>(samples));
  std::sort(idx.begin(), idx.end());
  sc::GroundTruth sub;
  for (size_t k : idx) {
    sub.src.push_back(gt.src[k]);
    sub.dst.push_back(gt.dst[k]);
    if (!gt.dst_sym.empty()) sub.dst_sym.push_back(gt.dst_sym[k]);
  }
  return sub;
}

/// The Princeton errors of \p map on DST.
sc::Evaluation score(const EvalArgs& args, const sc::Mesh& dst, const sc::VertexMap& map,
                     const sc::GroundTruth& gt) {
  sc::validate_mesh(dst, args.dst_path);
  const sc::GeodesicSolver solver(dst, sc::parse_geodesic_method(args.geodesics));
  return sc::evaluate_map(map, gt, solver, sc::surface_area(dst), sc::resolve_threads(args.threads));
}

/// The cumulative error curve as CSV (threshold,fraction), written atomically.
void write_curve(const std::string& path, const sc::Evaluation& ev) {
  std::string csv = "threshold,fraction\n";
  char buf[64];
  for (const auto& [t, f] : ev.curve()) {
    std::snprintf(buf, sizeof buf, "%.3f,%.6f\n", t, f);
    csv += buf;
  }
  sc::write_file_atomically(path, csv);
}

/// The one-line summary on stdout: text, or a JSON object.
void report(const sc::Evaluation& ev, const EvalArgs& args) {
  char buf[512];
  if (args.json) {
    std::snprintf(buf, sizeof buf,
                  "{\"points\": %zu, \"mean\": %.6f, \"median\": %.6f, \"within_0.05\": %.4f, \"within_0.1\": %.4f, "
                  "\"within_0.25\": %.4f, \"flipped\": %s, \"symmetry_used\": %s, \"mean_direct\": %.6f, "
                  "\"mean_mirrored\": %s, \"geodesics\": \"%s\"}\n",
                  ev.points, ev.mean, ev.median, ev.within_005, ev.within_010, ev.within_025,
                  ev.flipped ? "true" : "false", ev.symmetry_used ? "true" : "false", ev.mean_direct,
                  ev.symmetry_used ? std::to_string(ev.mean_mirrored).c_str() : "null", args.geodesics.c_str());
  } else {
    std::snprintf(buf, sizeof buf,
                  "points %zu  mean %.4f  median %.4f  <=0.05 %.1f%%  <=0.10 %.1f%%  <=0.25 %.1f%%  %s\n", ev.points,
                  ev.mean, ev.median, 100 * ev.within_005, 100 * ev.within_010, 100 * ev.within_025,
                  !ev.symmetry_used ? "(no symmetry given)"
                  : ev.flipped      ? "FLIPPED (scored against the mirrored ground truth)"
                                    : "not flipped");
  }
  std::cout << buf;
}

/// The curve's output errors, told apart from the inputs' (exit 5, not 3).
struct CurveError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Load, score, report.
void run(const EvalArgs& args) {
  if (!args.curve_path.empty()) {
    try {
      sc::check_writable(args.curve_path);
    } catch (const sc::IoError& e) {
      throw CurveError(e.what());
    }
  }
  const sc::Mesh src = sc::read_mesh(args.src_path);
  const sc::Mesh dst = sc::read_mesh(args.dst_path);
  const sc::VertexMap map = sc::read_vertex_map(args.map_path, src.num_vertices());
  const sc::GroundTruth gt = subsample(load_ground_truth(args, src, dst), args.samples, args.seed);
  const sc::Evaluation ev = score(args, dst, map, gt);
  if (!args.curve_path.empty()) {
    try {
      write_curve(args.curve_path, ev);
    } catch (const sc::IoError& e) {
      throw CurveError(e.what());
    }
  }
  report(ev, args);
}

}  // namespace

int main(int argc, char** argv) {
  EvalArgs args;
  if (const std::optional<int> status = parse(argc, argv, args)) return *status;
  const std::string collision = sc_cli::path_collision(
      {{"SRC", args.src_path}, {"DST", args.dst_path}, {"MAP", args.map_path}, {"--gt-src", args.gt_src},
       {"--gt-dst", args.gt_dst}, {"--sym", args.sym}, {"--gt-dst-sym", args.gt_dst_sym}},
      {{"--curve", args.curve_path}});
  if (!collision.empty()) {
    std::cerr << "spectral_eval: error: " << collision << "\n";
    return 2;
  }
  try {
    run(args);
    return 0;
  } catch (const CurveError& e) {
    std::cerr << "spectral_eval: error: " << e.what() << "\n";
    return 5;
  } catch (const sc::IoError& e) {
    std::cerr << "spectral_eval: error: " << e.what() << "\n";
    return 3;
  } catch (const sc::InvalidInputError& e) {
    std::cerr << "spectral_eval: error: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "spectral_eval: internal error: " << e.what() << "\n";
    return 1;
  }
}
