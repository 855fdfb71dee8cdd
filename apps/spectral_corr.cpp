// spectral_corr: dense point-to-point correspondence between two near-isometric meshes.
// A thin layer: parse options, check the output path, call spectral_corr::match, write files.
#include <spectral_corr/spectral_corr.h>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>

namespace sc = spectral_corr;

namespace {

// Exit codes (documented in --help).
enum Exit : int { kOk = 0, kInternal = 1, kUsage = 2, kBadInput = 3, kSolver = 4, kOutput = 5 };

struct Cli {
  std::string src, dst, map_path, base_map_path, viz_prefix;
  int samples = 400;
  double radius = 0;
  int k = 5;
  double c = 2.5;
  double neighbourhood = 5;
  double relative_tolerance = 0;
  bool area_scale = false;
  std::string geodesics = "heat";
  unsigned seed = 0;
  int threads = 0;
  int hypotheses = 8;
  int reassign = 2;
  int orient_rounds = 2;
  int symmetry_maps = 3;
  int refine = 3;
  int refine_neighbours = 1000;
  bool refine_unweighted = false;
  int dense_anchors = 16;
  int orient_neighbours = 6, orient_skip = 0;
  bool paper_mode = false;  // no orientation preference, one hypothesis
  bool quiet = false, verbose = false;
};

std::string fmt(double x, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, x);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  Cli a;
  CLI::App app{
      "spectral_corr: dense point-to-point correspondence between two near-isometric triangle meshes\n"
      "by spectral assignment (Pan & Shapiro), with orientation-aware flip resolution.\n"};
  app.add_option("SRC", a.src, "source mesh (.off .obj .ply .stl, optionally .gz)")->required();
  app.add_option("DST", a.dst, "target mesh (same formats)")->required();
  app.add_option("-o,--output", a.map_path,
                 "dense map to write: #V(SRC) lines, line i = 0-based DST vertex of SRC vertex i")
      ->required();
  app.add_option("--base-map", a.base_map_path, "also write the sparse base map: 'src dst score' per line");
  app.add_option("--viz", a.viz_prefix,
                 "write PREFIX_src.ply and PREFIX_dst.ply colored through the map (open in MeshLab)");
  app.add_option("-n,--samples", a.samples, "base vertices per shape")->check(CLI::Range(4, 100000))->capture_default_str();
  app.add_option("-r,--radius", a.radius,
                 "sampling radius as a fraction of sqrt(surface area); overrides --samples")
      ->check(CLI::Range(1e-4, 1.0));
  app.add_option("-k,--k", a.k, "candidate targets per source base vertex")->check(CLI::Range(1, 50))->capture_default_str();
  app.add_option("-c,--c", a.c, "compatibility constant c as a multiple of the sampling radius")
      ->check(CLI::Range(0.01, 100.0))->capture_default_str();
  app.add_option("--relative-tolerance", a.relative_tolerance,
                 "distance mismatch tolerated in M in proportion to distance (cut-off c + this * d)")
      ->check(CLI::Range(0.0, 10.0))->capture_default_str();
  app.add_flag("--area-scale", a.area_scale,
               "relative scale of the shapes from their surface areas instead of their mean geodesic distance");
  app.add_option("--neighbourhood", a.neighbourhood,
                 "only base pairs closer than this many radii interact in M (0 = all; sparser M)")
      ->check(CLI::Range(0.0, 1000.0))->capture_default_str();
  app.add_option("-g,--geodesics", a.geodesics, "geodesic method")
      ->check(CLI::IsMember({"heat", "heat-direct", "exact"}))->capture_default_str();
  app.add_option("--hypotheses", a.hypotheses, "alignment hypotheses carried through the assignment")
      ->check(CLI::Range(1, 48))->capture_default_str();
  app.add_option("--reassign", a.reassign,
                 "rounds of re-deriving each hypothesis's candidates from its own assignment (0 = the paper)")
      ->check(CLI::Range(0, 20))->capture_default_str();
  app.add_option("--orient-rounds", a.orient_rounds,
                 "rounds of orientation-filtered reassignment (turn mixed maps into clean ones; 0 = off)")
      ->check(CLI::Range(0, 20))->capture_default_str();
  app.add_option("--symmetry-maps", a.symmetry_maps,
                 "source self-maps (intrinsic symmetries) composed with the best solution as extra hypotheses")
      ->check(CLI::Range(0, 20))->capture_default_str();
  app.add_option("--refine", a.refine, "anchor refinement rounds (each costs one geodesic solve per anchor)")
      ->check(CLI::Range(0, 20))->capture_default_str();
  app.add_option("--refine-neighbours", a.refine_neighbours, "anchors voting for each refined anchor")
      ->check(CLI::Range(3, 1000))->capture_default_str();
  app.add_flag("--refine-unweighted", a.refine_unweighted, "equal voter weights in the refinement");
  app.add_option("--dense-anchors", a.dense_anchors, "nearest anchors in each vertex's geodesic signature")
      ->check(CLI::Range(1, 1000))->capture_default_str();
  app.add_option("--orient-neighbours", a.orient_neighbours, "anchors forming triangles in the orientation vote")
      ->check(CLI::Range(2, 100))->capture_default_str();
  app.add_option("--orient-skip", a.orient_skip, "nearest anchors skipped in the orientation vote")
      ->check(CLI::Range(0, 100))->capture_default_str();
  app.add_flag("--paper", a.paper_mode, "the paper's method: one alignment hypothesis, no orientation test");
  app.add_option("-s,--seed", a.seed, "seed of the sampling start vertex")->capture_default_str();
  app.add_option("-t,--threads", a.threads, "worker threads (0 = all cores); results do not depend on it")
      ->check(CLI::Range(0, 256))->capture_default_str();
  auto* q = app.add_flag("-q,--quiet", a.quiet, "no progress or summary on stderr");
  app.add_flag("-v,--verbose", a.verbose, "per-stage timings and sizes on stderr")->excludes(q);
  app.footer(
      "Output: MAP is written atomically; after a failure no MAP exists and an existing MAP is untouched.\n"
      "Exit status: 0 success, 2 usage error, 3 bad input (unreadable/invalid mesh), 4 numerical failure,\n"
      "             5 cannot write the output, 1 internal error.\n"
      "Example: spectral_corr cat0.off cat1.off -o cat0-cat1.map --base-map cat0-cat1.base");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "spectral_corr: " << e.what() << "\n(run 'spectral_corr --help' for usage)\n";
    return kUsage;
  }

  auto log = [&](const std::string& s) {
    if (!a.quiet) std::cerr << "[spectral_corr] " << s << "\n";
  };
  int stage = kBadInput;
  // Errors from inside the pipeline say "source"/"target" but not which file: add the names.
  std::string files;
  try {
    // Output paths first: a typo in -o must not cost a full run.
    stage = kOutput;
    sc::check_writable(a.map_path);
    if (!a.base_map_path.empty()) sc::check_writable(a.base_map_path);
    if (!a.viz_prefix.empty()) sc::check_writable(a.viz_prefix + "_src.ply");

    stage = kBadInput;
    log("reading " + a.src);
    sc::MeshReadReport src_report, dst_report;
    const sc::Mesh src = sc::read_mesh(a.src, &src_report);
    log("reading " + a.dst);
    const sc::Mesh dst = sc::read_mesh(a.dst, &dst_report);
    for (const auto& w : src_report.warnings) log("warning: " + a.src + ": " + w);
    for (const auto& w : dst_report.warnings) log("warning: " + a.dst + ": " + w);
    sc::validate_mesh(src, a.src);
    sc::validate_mesh(dst, a.dst);

    sc::PipelineOptions o;
    o.geodesics = sc::parse_geodesic_method(a.geodesics);
    o.num_samples = a.samples;
    o.radius_factor = a.radius;
    o.seed = a.seed;
    o.candidates.k = a.k;
    o.affinity.c_factor = a.c;
    o.affinity.neighbourhood_factor = a.paper_mode ? 0.0 : a.neighbourhood;
    o.affinity.relative_tolerance = a.relative_tolerance;
    o.geodesic_scale = !a.area_scale && !a.paper_mode;
    o.hypotheses = a.paper_mode ? 1 : a.hypotheses;
    o.reassign_rounds = a.paper_mode ? 0 : a.reassign;
    o.orientation_rounds = a.paper_mode ? 0 : a.orient_rounds;
    o.symmetry_maps = a.paper_mode ? 0 : a.symmetry_maps;
    o.prefer_orientation_preserving = !a.paper_mode;
    o.refinement.iterations = a.paper_mode ? 0 : a.refine;
    o.refinement.neighbours = a.refine_neighbours;
    o.refinement.inverse_distance_weights = !a.refine_unweighted;
    o.dense.num_anchors = a.dense_anchors;
    o.orientation.neighbours = a.orient_neighbours;
    o.orientation.skip = a.orient_skip;
    o.threads = a.threads;
    if (!a.quiet) o.progress = [&](const std::string& s) { log(s); };

    stage = kSolver;
    files = " (SRC " + a.src + ", DST " + a.dst + ")";
    const sc::MatchResult r = sc::match(src, dst, o);
    files.clear();
    for (const auto& w : r.warnings) log("warning: " + w);

    if (a.verbose) {
      std::ostringstream s;
      s << "base vertices: source " << r.num_src_samples << " (r=" << fmt(r.src_radius, 4) << "), target "
        << r.num_dst_samples << " (r=" << fmt(r.dst_radius, 4) << ")\n";
      for (size_t h = 0; h < r.hypotheses.size(); ++h) {
        const auto& hr = r.hypotheses[h];
        s << "  hypothesis " << h + 1 << (static_cast<int>(h) == r.chosen_hypothesis ? " (chosen)" : "")
          << (hr.symmetry_composed ? ": symmetry composition (" + std::to_string(hr.repaired) + " seeds)"
                                   : ": chamfer " + fmt(hr.chamfer, 4) + (hr.mirror ? " mirror" : ""))
          << ", |P| " << hr.candidates
          << ", nnz(M) " << hr.nonzeros << " (" << fmt(100.0 * hr.nonzeros / double(hr.candidates * hr.candidates), 1)
          << "%), Lanczos restarts " << hr.eigen_iterations << ", matched " << hr.matched
          << (hr.reassignments ? " after " + std::to_string(hr.reassignments) + " reassignment(s)" : "")
          << (hr.orientation_rounds ? ", " + std::to_string(hr.orientation_rounds) + " oriented" : "") << ", isometric error "
          << fmt(hr.isometric_error, 4) << ", consistency " << fmt(hr.consistency, 4) << ", orientation " << fmt(hr.orientation, 2) << "\n";
      }
      const auto& t = r.timings;
      s << "time (s): geodesic setup " << fmt(t.geodesic_setup) << ", sampling " << fmt(t.sampling) << ", MDS+align "
        << fmt(t.embedding) << ", assignment " << fmt(t.assignment) << ", refinement " << fmt(t.refinement) << ", dense " << fmt(t.dense) << ", total "
        << fmt(t.total);
      log(s.str());
    }

    // The header holds inputs and options only (no timings, no thread count), so the same
    // inputs and seed give a byte-identical file.
    stage = kOutput;
    const std::vector<std::string> header = {
        "spectral_corr " SPECTRAL_CORR_VERSION " dense map: line i = DST vertex of SRC vertex i (0-based, -1 unmatched)",
        "src " + a.src + " (" + std::to_string(src.num_vertices()) + " vertices)",
        "dst " + a.dst + " (" + std::to_string(dst.num_vertices()) + " vertices)",
        "options samples=" + std::to_string(a.samples) + " radius=" + fmt(a.radius, 4) + " k=" + std::to_string(a.k) +
            " c=" + fmt(a.c, 3) + " neighbourhood=" + fmt(a.neighbourhood, 2) + " relative_tolerance=" + fmt(a.relative_tolerance, 3) + (o.geodesic_scale ? " geodesic_scale" : " area_scale") + " geodesics=" + a.geodesics +
            " hypotheses=" + std::to_string(o.hypotheses) + " reassign=" + std::to_string(o.reassign_rounds) + " orient_rounds=" + std::to_string(o.orientation_rounds) + " symmetry_maps=" + std::to_string(o.symmetry_maps) + " refine=" + std::to_string(o.refinement.iterations) +
            " refine_neighbours=" + std::to_string(a.refine_neighbours) + " dense_anchors=" + std::to_string(a.dense_anchors) +
            " orient=" + std::to_string(a.orient_neighbours) + "/" + std::to_string(a.orient_skip) + (a.paper_mode ? " paper" : "") +
            " seed=" + std::to_string(a.seed)};
    sc::write_vertex_map(a.map_path, r.map, header);
    if (!a.base_map_path.empty())
      sc::write_base_map(a.base_map_path, r.base_src, r.base_dst, r.base_score,
                         {"spectral_corr base map: src_vertex dst_vertex score", header[1], header[2]});
    if (!a.viz_prefix.empty()) {
      const Eigen::MatrixXd colors = sc::position_colors(src);
      sc::write_mesh(a.viz_prefix + "_src.ply", src, colors);
      sc::write_mesh(a.viz_prefix + "_dst.ply", dst, sc::transfer_colors(colors, r.map, dst));
    }
    log("wrote " + a.map_path + " (" + std::to_string(r.map.size()) + " vertices, " + std::to_string(r.base_src.size()) +
        " base pairs) in " + fmt(r.timings.total, 2) + " s");
    return kOk;
  } catch (const sc::IoError& e) {
    std::cerr << "spectral_corr: error: " << e.what() << "\n";
    return stage == kOutput ? kOutput : kBadInput;
  } catch (const sc::InvalidInputError& e) {
    std::cerr << "spectral_corr: error: " << e.what() << files << "\n";
    return kBadInput;
  } catch (const sc::SolverError& e) {
    std::cerr << "spectral_corr: numerical failure: " << e.what() << files << "\n";
    return kSolver;
  } catch (const std::bad_alloc&) {
    std::cerr << "spectral_corr: out of memory\n";
    return kInternal;
  } catch (const std::exception& e) {
    std::cerr << "spectral_corr: internal error: " << e.what() << "\n";
    return kInternal;
  }
}
