// spectral_corr: dense point-to-point correspondence between two near-isometric meshes.
// A thin layer: the flags are bound to the library's PipelineOptions fields (their defaults are
// the library's), the output path is checked first, then spectral_corr::match runs and the map
// is written atomically.
#include "batch.h"
#include "cli_common.h"

#include <spectral_corr/core/parallel.h>
#include <spectral_corr/spectral_corr.h>

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>
#include <string>

namespace sc = spectral_corr;

namespace {

using namespace sc_cli;

// What the CLI adds to the library's options: files and output verbosity.
struct CliArgs {
  std::string src, dst, map_path, base_map_path, viz_prefix, hypothesis_dir;
  bool paper = false, quiet = false, verbose = false;
};

void add_file_options(CLI::App& app, CliArgs& a) {
  app.add_option("SRC", a.src, "source mesh (.off .obj .ply .stl, optionally .gz)")->required();
  app.add_option("DST", a.dst, "target mesh (same formats)")->required();
  app.add_option("-o,--output", a.map_path,
                 "dense map to write: #V(SRC) lines, line i = 0-based DST vertex of SRC vertex i")
      ->required();
  app.add_option("--base-map", a.base_map_path, "also write the sparse base map: 'src dst score' per line");
  app.add_option("--viz", a.viz_prefix,
                 "write PREFIX_src.ply and PREFIX_dst.ply colored through the map (open in MeshLab)");
  app.add_option("--hypothesis-maps", a.hypothesis_dir,
                 "diagnostics: also write every hypothesis' dense map (as the verification screens it) to "
                 "DIR/hypothesis_<n>.txt, n as in -v; DIR is created; the map is unchanged");
}

void describe_app(CLI::App& app, CliArgs& a) {
  app.add_flag("--paper", a.paper,
               "the paper's method: one alignment hypothesis, global affinity, area scale, no reassignment, "
               "symmetry composition, orientation preference or refinement (overrides those options)");
  auto* q = app.add_flag("-q,--quiet", a.quiet, "no progress or summary on stderr");
  app.add_flag("-v,--verbose", a.verbose, "per-stage timings and sizes on stderr")->excludes(q);
  app.set_version_flag("-V,--version", "spectral_corr " SPECTRAL_CORR_VERSION);
  app.footer(
      "Output: MAP is written atomically; after a failure no MAP exists and an existing MAP is untouched.\n"
      "Exit status: 0 success, 2 usage error, 3 bad input (unreadable/invalid mesh), 4 numerical failure,\n"
      "             5 cannot write the output, 1 internal error.\n"
      "Example: spectral_corr cat0.off cat1.off -o cat0-cat1.map --base-map cat0-cat1.base");
}

std::string hypothesis_path(const CliArgs& a, size_t number) {
  return (std::filesystem::path(a.hypothesis_dir) / ("hypothesis_" + std::to_string(number) + ".txt")).string();
}

std::string hypothesis_line(const sc::HypothesisReport& h, bool chosen, size_t number) {
  std::ostringstream s;
  s << "  hypothesis " << number << (chosen ? " (chosen)" : "")
    << (h.symmetry_composed      ? ": symmetry composition (" + std::to_string(h.symmetry_seeds) + " seeds)"
        : h.opposite_orientation ? ": the most consistent one cleaned towards the other orientation"
                                 : ": chamfer " + fixed(h.chamfer, 4) + (h.mirror ? " mirror" : ""))
    << ", |P| " << h.solve.candidates << ", nnz(M) " << h.solve.nonzeros << " ("
    << fixed(100.0 * h.solve.nonzeros / double(h.solve.candidates * h.solve.candidates), 1)
    << "%), Lanczos restarts " << h.solve.eigen_iterations << ", matched " << h.solve.matched
    << (h.reassignments ? " after " + std::to_string(h.reassignments) + " reassignment(s)" : "")
    << (h.orientation_rounds ? ", " + std::to_string(h.orientation_rounds) + " oriented" : "")
    << ", isometric error " << fixed(h.score.isometric_error, 4) << ", consistency " << fixed(h.score.consistency, 4)
    << ", orientation " << fixed(h.score.orientation, 2) << "\n";
  return s.str();
}

std::string verbose_report(const sc::MatchResult& r) {
  std::ostringstream s;
  s << "base vertices: source " << r.num_src_samples << " (r=" << fixed(r.src_radius, 4) << "), target "
    << r.num_dst_samples << " (r=" << fixed(r.dst_radius, 4) << ")\n";
  for (size_t h = 0; h < r.hypotheses.size(); ++h)
    s << hypothesis_line(r.hypotheses[h], static_cast<int>(h) == r.chosen_hypothesis, h + 1);
  for (const auto& v : r.verified)
    s << "  verified hypothesis " << v.hypothesis + 1 << (v.hypothesis == r.chosen_hypothesis ? " (chosen)" : "")
      << ": dense residual " << fixed(v.score.residual, 5)
      << (v.score.refined_residual != v.score.residual ? " (" + fixed(v.score.refined_residual, 5) + " at --flip-free-size)"
                                                         : "")
      << ", orientation ratio "
      << fixed(v.score.orientation_ratio, 3) << (v.score.orientation_ratio > 1 ? " (reverses)" : "")
      << (std::isnan(v.score.curvature_error) ? "" : ", curvature error " + fixed(v.score.curvature_error, 4))
      << (std::isnan(v.score.trimmed_curvature_error)
              ? ""
              : " (trimmed " + fixed(v.score.trimmed_curvature_error, 4) + "; joint score " +
                    fixed(v.score.refined_residual * v.score.trimmed_curvature_error, 5) + ")")
      << "\n";
  if (r.flip_free_curvature_errors.size() == 2)
    s << "  flip-free choice: curvature error of the refined map " << fixed(r.flip_free_curvature_errors[0], 4)
      << ", of the descriptor candidate " << fixed(r.flip_free_curvature_errors[1], 4) << "; "
      << (r.descriptor_map_chosen ? (r.descriptor_map_chosen_by_curvature ? "candidate chosen by its curvature"
                                                                           : "candidate chosen by its residual")
                                  : r.descriptor_map_vetoed_by_curvature
                                        ? "refined map kept (the candidate's lower residual vetoed by its curvature)"
                                        : "refined map kept")
      << "\n";
  if (r.extrinsic_seed_energy > 0)
    s << "  extrinsic refinement: " << (r.extrinsic_rejected ? "map kept" : std::to_string(r.extrinsic_changed) + " images changed")
      << " (criterion " << fixed(r.extrinsic_seed_energy, 4) << " -> " << fixed(r.extrinsic_energy, 4) << ")\n";
  const auto& t = r.timings;
  s << "time (s): geodesic setup " << fixed(t.geodesic_setup) << ", sampling " << fixed(t.sampling) << ", MDS+align "
    << fixed(t.embedding) << ", assignment " << fixed(t.assignment) << ", verification "
    << fixed(t.verification) << ", refinement " << fixed(t.refinement)
    << ", dense " << fixed(t.dense) << ", spectral refinement " << fixed(t.spectral_refinement)
     << ", flip-free choice " << fixed(t.flip_free) << ", extrinsic refinement " << fixed(t.extrinsic) << ", proxy " << fixed(t.proxy) << ", total "
    << fixed(t.total);
  if (r.src_proxy_vertices > 0 || r.dst_proxy_vertices > 0)
    s << "\nmatched through proxies of " << r.src_proxy_vertices << " (source) and " << r.dst_proxy_vertices
      << " (target) vertices (0 = the mesh itself)";
  return s.str();
}

// The map's header holds inputs and options only (no timings, no thread count), so the same
// inputs and seed give a byte-identical file.
std::vector<std::string> map_header(const CliArgs& a, const sc::Mesh& src, const sc::Mesh& dst,
                                    const sc::PipelineOptions& o) {
  return sc_cli::map_header(a.src, src.num_vertices(), a.dst, dst.num_vertices(), o, a.paper);
}

void write_outputs(const CliArgs& a, const sc::Mesh& src, const sc::Mesh& dst, const sc::MatchResult& r,
                   const std::vector<std::string>& header) {
  sc::write_vertex_map(a.map_path, r.map, header);
  if (!a.base_map_path.empty())
    sc::write_base_map(a.base_map_path, r.base_src, r.base_dst, r.base_score,
                       {"spectral_corr base map: src_vertex dst_vertex score", header[1], header[2]});
  if (!a.viz_prefix.empty()) {
    const Eigen::MatrixXd colors = sc::position_colors(src);
    sc::write_mesh(a.viz_prefix + "_src.ply", src, colors);
    sc::write_mesh(a.viz_prefix + "_dst.ply", dst, sc::transfer_colors(colors, r.map, dst));
  }
  for (size_t h = 0; h < r.hypothesis_maps.size(); ++h) {
    std::vector<std::string> lines = header;
    const sc::CandidateScore& score = r.hypothesis_map_scores[h];
    lines.push_back(hypothesis_line(r.hypotheses[h], static_cast<int>(h) == r.chosen_hypothesis, h + 1).substr(2));
    lines.back().pop_back();  // its newline
    lines.push_back("screened: dense residual " + fixed(score.residual, 5) + ", orientation ratio " +
                    fixed(score.orientation_ratio, 3) +
                    (std::isnan(score.curvature_error) ? "" : ", curvature error " + fixed(score.curvature_error, 4)));
    sc::write_vertex_map(hypothesis_path(a, h + 1), r.hypothesis_maps[h], lines);
  }
}


/// Whether \p path is one of the files `--hypothesis-maps DIR` writes: DIR/hypothesis_<n>.txt.
bool is_hypothesis_map(const std::string& path, const std::string& dir) {
  const std::filesystem::path p(path);
  const std::string name = p.filename().string(), prefix = "hypothesis_", suffix = ".txt";
  if (name.size() <= prefix.size() + suffix.size() || name.rfind(prefix, 0) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
    return false;
  const std::string number = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  if (number.find_first_not_of("0123456789") != std::string::npos) return false;
  return same_file(p.parent_path().empty() ? "." : p.parent_path().string(), dir);
}

/// The files this run writes, each named by its flag. A file that is also one of the hypothesis
/// maps is listed again under that role, so path_collision() reports it.
std::vector<NamedPath> output_files(const CliArgs& a) {
  std::vector<NamedPath> out = {{"MAP (-o)", a.map_path}, {"--base-map", a.base_map_path}};
  if (!a.viz_prefix.empty()) {
    out.push_back({"--viz's source mesh", a.viz_prefix + "_src.ply"});
    out.push_back({"--viz's target mesh", a.viz_prefix + "_dst.ply"});
  }
  if (!a.hypothesis_dir.empty())
    for (const NamedPath& file : std::vector<NamedPath>(out))
      if (is_hypothesis_map(file.path, a.hypothesis_dir)) out.push_back({"a --hypothesis-maps file", file.path});
  return out;
}

int run(const CliArgs& a, sc::PipelineOptions o) {
  auto log = [&](const std::string& s) {
    if (!a.quiet) std::cerr << "[spectral_corr] " << s << "\n";
  };
  int stage = kOutput;
  std::string files;  // pipeline errors say "source"/"target" but not which file: add the names
  // No output may be an input or another output (checked before anything is written).
  const std::string collision = path_collision({{"SRC", a.src}, {"DST", a.dst}}, output_files(a));
  if (!collision.empty()) {
    std::cerr << "spectral_corr: error: " << collision << "\n";
    return kUsage;
  }
  try {
    // Output paths first: a typo in -o must not cost a full run.
    sc::check_writable(a.map_path);
    if (!a.base_map_path.empty()) sc::check_writable(a.base_map_path);
    if (!a.viz_prefix.empty()) sc::check_writable(a.viz_prefix + "_src.ply");
    if (!a.hypothesis_dir.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(a.hypothesis_dir, ec);
      if (ec) throw sc::IoError("cannot create directory " + a.hypothesis_dir + ": " + ec.message());
      sc::check_writable(hypothesis_path(a, 1));
      o.keep_hypothesis_maps = true;
    }
    stage = kBadInput;
    // The two files side by side when threads allow (0.3 s of a 52k-vertex pair); on two
    // errors the source's is reported.
    sc::MeshReadReport src_report, dst_report;
    sc::Mesh src, dst;
    log("reading " + a.src);
    log("reading " + a.dst);
    sc::parallel_invoke(
        sc::resolve_threads(o.threads) >= 2,
        [&] {
          src = sc::read_mesh(a.src, &src_report);
          // read_mesh validated it but kept faces of zero area; the pipeline does not
          sc::require_nondegenerate_faces(src, a.src);
        },
        [&] {
          dst = sc::read_mesh(a.dst, &dst_report);
          sc::require_nondegenerate_faces(dst, a.dst);
        });
    for (const auto& w : src_report.warnings) log("warning: " + a.src + ": " + w);
    for (const auto& w : dst_report.warnings) log("warning: " + a.dst + ": " + w);
    if (!a.quiet) o.progress = log;
    stage = kSolver;
    files = " (SRC " + a.src + ", DST " + a.dst + ")";
    const sc::MatchResult r = sc::match(src, dst, o);
    files.clear();
    for (const auto& w : r.warnings) log("warning: " + w);
    if (a.verbose) log(verbose_report(r));
    stage = kOutput;
    write_outputs(a, src, dst, r, map_header(a, src, dst, o));
    log("wrote " + a.map_path + " (" + std::to_string(r.map.size()) + " vertices, " + std::to_string(r.base_src.size()) +
        " base pairs) in " + fixed(r.timings.total, 2) + " s");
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

}  // namespace

int main(int argc, char** argv) {
  sc_cli::tune_allocator();
  // `spectral_corr batch ...`: many pairs (batch.cpp). A mesh file cannot be called "batch":
  // read_mesh needs an extension.
  if (argc >= 2 && std::string(argv[1]) == "batch") return sc_cli::batch_main(argc - 1, argv + 1);
  CliArgs a;
  sc::PipelineOptions o;
  CLI::App app{
      "spectral_corr: dense point-to-point correspondence between two near-isometric triangle meshes\n"
      "by spectral assignment (Pan & Shapiro), with orientation-aware flip resolution.\n"};
  add_file_options(app, a);
  add_all_method_options(app, o);
  describe_app(app, a);
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "spectral_corr: " << e.what() << "\n(run 'spectral_corr --help' for usage)\n";
    return kUsage;
  }
  return run(a, a.paper ? sc::paper_options(o) : o);
}
