// spectral_eval: score a dense map with the Princeton protocol (geodesic error on DST / sqrt(area)).
#include <spectral_corr/spectral_corr.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <numeric>
#include <random>
#include <sstream>

namespace sc = spectral_corr;

int main(int argc, char** argv) {
  std::string src_path, dst_path, map_path, gt_src, gt_dst, sym, gt_dst_sym, curve_path, geodesics = "heat";
  bool one_based = false, json = false;
  int samples = 0, threads = 0;
  unsigned seed = 0;
  CLI::App app{"spectral_eval: score a dense map against ground truth (Princeton protocol).\n"
               "Error per point = geodesic distance on DST between predicted and true image / sqrt(area(DST)).\n"};
  app.add_option("SRC", src_path, "source mesh")->required();
  app.add_option("DST", dst_path, "target mesh")->required();
  app.add_option("MAP", map_path, "dense map written by spectral_corr")->required();
  auto* a = app.add_option("--gt-src", gt_src, "source .vts (1-based): row k of A.vts corresponds to row k of B.vts");
  auto* b = app.add_option("--gt-dst", gt_dst, "target .vts (1-based)");
  a->needs(b);
  b->needs(a);
  app.add_option("--sym", sym, "per-vertex symmetry map of DST (0-based unless --one-based; TOSCA sym/*.sym are 1-based)");
  app.add_flag("--one-based", one_based, "the --sym file is 1-based");
  app.add_option("--gt-dst-sym", gt_dst_sym, "target .sym.vts (1-based): mirrored ground truth, with --gt-src/--gt-dst")
      ->needs(a);
  app.add_option("--samples", samples, "evaluate a seeded random subset of this many points (0 = all)")
      ->check(CLI::Range(0, 100000000));
  app.add_option("--seed", seed, "seed of the subset");
  app.add_option("--curve", curve_path, "write the cumulative error curve (threshold,fraction) as CSV");
  app.add_flag("--json", json, "print one JSON object instead of text");
  app.add_option("-g,--geodesics", geodesics, "geodesic method for the errors (exact is ~100x slower: use it with --samples)")
      ->check(CLI::IsMember({"heat", "heat-direct", "exact"}))->capture_default_str();
  app.add_option("-t,--threads", threads, "worker threads (0 = all cores)");
  app.footer("Exit status: 0 success, 2 usage error, 3 bad input, 5 cannot write the curve, 1 internal error.");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "spectral_eval: " << e.what() << "\n(run 'spectral_eval --help' for usage)\n";
    return 2;
  }
  try {
    if (!curve_path.empty()) sc::check_writable(curve_path);
    const sc::Mesh src = sc::read_mesh(src_path);
    const sc::Mesh dst = sc::read_mesh(dst_path);
    const sc::VertexMap map = sc::read_vertex_map(map_path, src.num_vertices());
    sc::GroundTruth gt;
    if (!gt_src.empty()) {
      gt.src = sc::read_index_list(gt_src, true);
      gt.dst = sc::read_index_list(gt_dst, true);
      if (gt.src.size() != gt.dst.size())
        throw sc::InvalidInputError(gt_src + " and " + gt_dst + " differ in length");
      if (!gt_dst_sym.empty()) gt.dst_sym = sc::read_index_list(gt_dst_sym, true);
    } else {
      if (src.num_vertices() > dst.num_vertices())
        throw sc::InvalidInputError("identity ground truth needs #V(SRC) <= #V(DST); give --gt-src/--gt-dst");
      gt = sc::identity_ground_truth(src.num_vertices());
    }
    if (!sym.empty()) {
      const std::vector<int> s = sc::read_index_list(sym, one_based);
      if (static_cast<Eigen::Index>(s.size()) != dst.num_vertices())
        throw sc::InvalidInputError(sym + ": " + std::to_string(s.size()) + " entries, DST has " +
                                    std::to_string(dst.num_vertices()) + " vertices");
      gt.dst_sym.clear();
      for (int t : gt.dst) gt.dst_sym.push_back(s[static_cast<size_t>(t)]);
    }
    if (samples > 0 && static_cast<size_t>(samples) < gt.size()) {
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
      gt = sub;
    }
    sc::validate_mesh(dst, dst_path);
    const sc::GeodesicSolver solver(dst, sc::parse_geodesic_method(geodesics));
    const int nt = threads <= 0 ? static_cast<int>(std::max(1u, std::thread::hardware_concurrency())) : threads;
    const sc::Evaluation ev = sc::evaluate_map(map, gt, solver, sc::surface_area(dst), nt);
    if (!curve_path.empty()) {
      std::string csv = "threshold,fraction\n";
      char buf[64];
      for (const auto& [t, f] : ev.curve()) {
        std::snprintf(buf, sizeof buf, "%.3f,%.6f\n", t, f);
        csv += buf;
      }
      sc::write_file_atomically(curve_path, csv);
    }
    char buf[512];
    if (json) {
      std::snprintf(buf, sizeof buf,
                    "{\"points\": %zu, \"mean\": %.6f, \"median\": %.6f, \"within_0.05\": %.4f, \"within_0.1\": %.4f, "
                    "\"within_0.25\": %.4f, \"flipped\": %s, \"symmetry_used\": %s, \"mean_direct\": %.6f, "
                    "\"mean_mirrored\": %s, \"geodesics\": \"%s\"}\n",
                    ev.points, ev.mean, ev.median, ev.within_005, ev.within_010, ev.within_025,
                    ev.flipped ? "true" : "false", ev.symmetry_used ? "true" : "false", ev.mean_direct,
                    ev.symmetry_used ? std::to_string(ev.mean_mirrored).c_str() : "null", geodesics.c_str());
    } else {
      std::snprintf(buf, sizeof buf,
                    "points %zu  mean %.4f  median %.4f  <=0.05 %.1f%%  <=0.10 %.1f%%  <=0.25 %.1f%%  %s\n", ev.points,
                    ev.mean, ev.median, 100 * ev.within_005, 100 * ev.within_010, 100 * ev.within_025,
                    !ev.symmetry_used ? "(no symmetry given)"
                    : ev.flipped      ? "FLIPPED (scored against the mirrored ground truth)"
                                      : "not flipped");
    }
    std::cout << buf;
    return 0;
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
