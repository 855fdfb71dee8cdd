#pragma once
// What the two commands of the spectral_corr CLI share (spectral_corr.cpp: one pair; batch.cpp:
// many pairs): exit codes, the method's flags bound to PipelineOptions (one list, so both
// commands accept the same method options with the library's defaults), and the map header.
#include <spectral_corr/spectral_corr.h>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace sc_cli {

namespace sc = spectral_corr;

// Exit codes (documented in --help).
enum Exit : int { kOk = 0, kInternal = 1, kUsage = 2, kBadInput = 3, kSolver = 4, kOutput = 5, kPairsFailed = 6,
                  kInterrupted = 130 };

// The pipeline allocates and frees temporaries of a few megabytes by the hundred (ZoomOut's
// per-iteration matrices, the assignment's affinity matrices). glibc gives each such block a
// fresh mmap by default, whose pages fault in zeroed on first touch: ~195k page faults per 5k
// pair, about 7 % of its cycles (perf). Serving blocks up to 64 MB from the heap, and returning
// memory to the system only when 256 MB are free, reuses them: page faults 195k -> 57k per 5k
// pair, a few percent of the wall time, for 30-50 MB more peak RSS (bench/results/
// speed_2026-12-21.md). A process-wide policy, so the CLI sets it, not the library.
inline void tune_allocator() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
}

/// A file the command reads or writes, with the flag that named it ("MAP (-o)", "SRC").
struct NamedPath {
  std::string role, path;
};

/// \brief Whether two paths name the same file: the same inode when both exist, else the same
/// absolute path once symbolic links, "." and ".." are resolved (a file not yet written).
inline bool same_file(const std::string& a, const std::string& b) {
  namespace fs = std::filesystem;
  std::error_code ec_a, ec_b;
  if (fs::exists(a, ec_a) && fs::exists(b, ec_b)) {
    std::error_code ec;
    return fs::equivalent(a, b, ec);
  }
  std::error_code ec;
  const fs::path ca = fs::weakly_canonical(fs::absolute(a, ec), ec);
  const fs::path cb = fs::weakly_canonical(fs::absolute(b, ec), ec);
  return !ec && ca == cb;
}

/// \brief The first collision among a command's files: an output that is one of the inputs (a
/// typo in -o would silently replace a mesh with a map) or two outputs that are one file (the
/// second would silently replace the first). Empty paths are ignored.
/// \return a message naming both, or "" when every path is distinct
inline std::string path_collision(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs) {
  for (size_t o = 0; o < outputs.size(); ++o) {
    if (outputs[o].path.empty()) continue;
    for (const NamedPath& in : inputs)
      if (!in.path.empty() && same_file(outputs[o].path, in.path))
        return outputs[o].role + " '" + outputs[o].path + "' is the input " + in.role +
               ": an output must not overwrite an input";
    for (size_t p = 0; p < o; ++p)
      if (!outputs[p].path.empty() && same_file(outputs[o].path, outputs[p].path))
        return outputs[o].role + " '" + outputs[o].path + "' is also " + outputs[p].role +
               ": each output needs its own file";
  }
  return "";
}

inline std::string fixed(double x, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, x);
  return buf;
}

inline void add_method_options(CLI::App& app, sc::PipelineOptions& o) {
  app.add_option("-n,--samples", o.num_samples, "base vertices per shape")->check(CLI::Range(4, 100000))->capture_default_str();
  app.add_option("-r,--radius", o.radius_factor, "sampling radius as a fraction of sqrt(surface area); overrides --samples")
      ->check(CLI::Range(1e-4, 1.0));
  app.add_option("-k,--k", o.candidates.k, "candidate targets per source base vertex")->check(CLI::Range(1, 50))->capture_default_str();
  app.add_option("-c,--c", o.affinity.c_factor, "compatibility constant c as a multiple of the sampling radius")
      ->check(CLI::Range(0.01, 100.0))->capture_default_str();
  app.add_option("--relative-tolerance", o.affinity.relative_tolerance,
                 "distance mismatch tolerated in M in proportion to distance (cut-off c + this * d)")
      ->check(CLI::Range(0.0, 10.0))->capture_default_str();
  app.add_flag_callback("--area-scale", [&o] { o.geodesic_scale = false; },
                        "relative scale of the shapes from their surface areas instead of their mean geodesic distance");
  app.add_option("--neighbourhood", o.affinity.neighbourhood_factor,
                 "only base pairs closer than this many radii interact in M (0 = all; sparser M)")
      ->check(CLI::Range(0.0, 1000.0))->capture_default_str();
  static const std::map<std::string, sc::GeodesicMethod> methods = {
      {"heat", sc::GeodesicMethod::HeatIntrinsicDelaunay},
      {"heat-direct", sc::GeodesicMethod::HeatDirect},
      {"exact", sc::GeodesicMethod::Exact},
      {"fast-heat", sc::GeodesicMethod::FastHeat}};
  app.add_option("-g,--geodesics", o.geodesics, "geodesic method")
      ->transform(CLI::CheckedTransformer(methods))
      ->option_text("heat|heat-direct|exact|fast-heat (default " + sc::to_string(o.geodesics) + ")");
  app.add_option("--hypotheses", o.hypotheses, "alignment hypotheses carried through the assignment")
      ->check(CLI::Range(1, 48))->capture_default_str();
  app.add_option("--reassign", o.reassignment.rounds,
                 "rounds of re-deriving each hypothesis's candidates from its own assignment (0 = the paper)")
      ->check(CLI::Range(0, 20))->capture_default_str();
  app.add_option("--orient-rounds", o.reassignment.orientation_rounds,
                 "rounds of orientation-filtered reassignment (turn mixed maps into clean ones; 0 = off)")
      ->check(CLI::Range(0, 20))->capture_default_str();
  app.add_option("--improve-hypotheses", o.reassignment.hypotheses,
                 "alignment hypotheses that go through the reassignment rounds: the most consistent after "
                 "their first solve (0 = all)")
      ->check(CLI::Range(0, 48))->capture_default_str();
  app.add_option("--symmetry-maps", o.symmetry.max_self_maps,
                 "source self-maps (intrinsic symmetries) composed with the best solution as extra hypotheses (0 = off)")
      ->check(CLI::Range(0, 20))->capture_default_str();
  app.add_option("--opposite-rounds", o.symmetry.opposite_rounds,
                 "rounds cleaning the most consistent solution towards the other orientation: its twin, right where "
                 "it was flipped, is a hypothesis too (0 = off)")
      ->check(CLI::Range(0, 20))->capture_default_str();
  app.add_option("--improve-compositions", o.symmetry.improve_best,
                 "symmetry compositions that go through the reassignment rounds: the most consistent after their "
                 "first solve (0 = all)")
      ->check(CLI::Range(0, 48))->capture_default_str();
  app.add_option("--self-alignments", o.symmetry.self_alignments,
                 "self-alignment hypotheses solved to find the source's self-maps")
      ->check(CLI::Range(1, 47))->capture_default_str();
}

/// A ZoomOut's schedule as three flags: FLAG (final basis size, 0 = off), FLAG-start, FLAG-step.
inline void add_zoomout_schedule(CLI::App& app, const std::string& flag, sc::ZoomOutOptions& z,
                                 const std::string& what, const std::string& final_help) {
  app.add_option(flag, z.final_size, final_help)->check(CLI::Range(0, 1000))->capture_default_str();
  app.add_option(flag + "-start", z.initial_size, what + ": first basis size")
      ->check(CLI::Range(1, 1000))->capture_default_str();
  app.add_option(flag + "-step", z.step, what + ": basis growth per iteration")
      ->check(CLI::Range(1, 1000))->capture_default_str();
}

inline void add_refinement_options(CLI::App& app, sc::PipelineOptions& o) {
  app.add_option("--refine", o.refinement.iterations, "anchor refinement rounds (each costs one geodesic solve per anchor)")
      ->check(CLI::Range(0, 20))->capture_default_str();
  app.add_option("--refine-neighbours", o.refinement.neighbours, "anchors voting for each refined anchor")
      ->check(CLI::Range(3, 1000))->capture_default_str();
  app.add_flag_callback("--refine-unweighted", [&o] { o.refinement.inverse_distance_weights = false; },
                        "equal voter weights in the refinement");
  add_zoomout_schedule(app, "--zoomout", o.zoomout, "spectral refinement",
                       "spectral refinement: final Laplace-Beltrami basis size of ZoomOut (0 = off)");
  app.add_option("--zoomout-global", o.zoomout.global_search_size,
                 "spectral refinement: largest basis size whose point map searches every target vertex; larger "
                 "ones move each image locally (0 = global in every iteration)")
      ->check(CLI::Range(0, 1000))->capture_default_str();
  add_zoomout_schedule(app, "--polish", o.polish, "second ZoomOut",
                       "last, a second ZoomOut seeded by the chosen map: its final basis size (0 = off; needs --zoomout; "
                       "the bases are made this large)");
  app.add_option("--polish-global", o.polish.global_search_size,
                 "second ZoomOut: largest basis size whose point map searches every target vertex; larger ones "
                 "move each image locally (0 = global in every iteration: on FAUST 5k slightly more accurate, about "
                 "2.5x the run time)")
      ->check(CLI::Range(0, 1000))->capture_default_str();
  app.add_option("--extrinsic", o.extrinsic.iterations,
                 "last, rounds of the extrinsic refinement: the source deformed as rigidly as possible towards its "
                 "images, each vertex matched to the nearest target vertex (0 = off)")
      ->check(CLI::Range(0, 100))->capture_default_str();
  app.add_option("--verify", o.verification.max_candidates,
                 "solutions nearly as consistent as the chosen one, each extended to a dense map and judged by "
                 "the flip-free criterion, the chosen one included (0 or 1 = off; needs --zoomout)")
      ->check(CLI::Range(0, 20))->capture_default_str();
  app.add_option("--verify-size", o.verification.screening.final_size,
                 "basis size of the short ZoomOut each verified solution is judged after (the bases are made this large)")
      ->check(CLI::Range(2, 1000))->capture_default_str();
  app.add_option("--verify-residual-size", o.verification.residual_size,
                 "eigenfunctions the verified solutions' residual is measured in (0 = the flip-free "
                 "criterion's 30; above --verify-size it judges the functions a map was not refined in; "
                 "the bases are made this large)")
      ->check(CLI::Range(0, 1000))->capture_default_str();
  app.add_option("--verify-twin-separation", o.verification.twin_separation,
                 "with --verify-residual-size: that residual judges only a verified solution whose map lies "
                 "farther than this from the chosen one's (mean image distance over sqrt(area)), with "
                 "--verify-twin-margin; nearer ones are judged as without it (0 = it judges every one)")
      ->check(CLI::Range(0.0, 10.0))->capture_default_str();
  app.add_option("--verify-twin-margin", o.verification.twin_margin,
                 "relative residual gain a verified solution beyond --verify-twin-separation needs")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--verify-twin-curvature", o.verification.twin_curvature,
                 "a verified solution beyond --verify-twin-separation must also have a lower curvature "
                 "error than the chosen one's, and then wins by either residual (0 = by the residual of "
                 "--verify-residual-size alone)")
      ->capture_default_str();
  app.add_option("--verify-joint", o.verification.joint,
                 "judge the verified solutions by one score, their residual at --flip-free-size times their "
                 "trimmed curvature error, with --verify-joint-margin against the chosen one; the twin options "
                 "then do not decide (0 = the residual and twin rules)")
      ->capture_default_str();
  app.add_option("--verify-joint-margin", o.verification.joint_margin,
                 "relative joint-score gain a verified solution needs to replace the chosen one")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--verify-margin", o.verification.margin,
                 "relative residual gain a verified solution needs to replace the chosen one")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--flip-free", o.flip_free.enabled,
                 "after the spectral refinement, a descriptor functional-map candidate (WKS, orientation term) "
                 "and the choice between it and the refined map (0 = off; needs --zoomout)")
      ->capture_default_str();
  app.add_option("--flip-free-size", o.flip_free.descriptors.size, "basis size of the descriptor functional map")
      ->check(CLI::Range(2, 200))->capture_default_str();
  app.add_option("--flip-free-margin", o.flip_free.margin,
                 "relative residual gain the descriptor candidate needs to replace the refined map")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--flip-free-curvature", o.flip_free.curvature_margin,
                 "relative curvature-error gain with which an orientation-preserving descriptor candidate also "
                 "replaces the refined map (0 = off)")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--flip-free-veto", o.flip_free.curvature_veto,
                 "keep out a descriptor candidate that wins by its residual but has a higher curvature error (0 = off)")
      ->capture_default_str();
  app.add_option("--dense-anchors", o.dense.num_anchors, "nearest anchors in each vertex's geodesic signature")
      ->check(CLI::Range(1, 1000))->capture_default_str();
  app.add_option("--orient-neighbours", o.solve.orientation.neighbours, "anchors forming triangles in the orientation vote")
      ->check(CLI::Range(2, 100))->capture_default_str();
  app.add_option("--orient-skip", o.solve.orientation.skip, "nearest anchors skipped in the orientation vote")
      ->check(CLI::Range(0, 100))->capture_default_str();
  app.add_option("--proxy-above", o.proxy.max_vertices,
                 "meshes with more vertices are matched through a decimated proxy and the map lifted back (0 = never)")
      ->check(CLI::Range(0, 1000000000))->capture_default_str();
  app.add_option("--proxy-vertices", o.proxy.vertices, "vertex count of the decimated proxy")
      ->check(CLI::Range(100, 100000000))->capture_default_str();
  app.add_option("-s,--seed", o.seed, "seed of the sampling start vertex")->capture_default_str();
  app.add_option("-t,--threads", o.threads, "worker threads (0 = all cores); results do not depend on it")
      ->check(CLI::Range(0, 256))->capture_default_str();
}

/// The method's flags: add_method_options and add_refinement_options.
inline void add_all_method_options(CLI::App& app, sc::PipelineOptions& o) {
  add_method_options(app, o);
  add_refinement_options(app, o);
}

/// The first line of every dense map file this CLI writes.
inline const char* map_title() {
  return "spectral_corr " SPECTRAL_CORR_VERSION " dense map: line i = DST vertex of SRC vertex i (0-based, -1 unmatched)";
}

/// The options line of a map header.
inline std::string options_line(const sc::PipelineOptions& o, bool paper) {
  return "options " + sc::describe_options(o) + (paper ? " (--paper)" : "");
}

/// \brief The map's header: inputs and options only (no timings, no thread count), so the same
/// inputs and seed give a byte-identical file, from either command.
inline std::vector<std::string> map_header(const std::string& src_path, Eigen::Index src_vertices,
                                           const std::string& dst_path, Eigen::Index dst_vertices,
                                           const sc::PipelineOptions& o, bool paper) {
  return {map_title(), "src " + src_path + " (" + std::to_string(src_vertices) + " vertices)",
          "dst " + dst_path + " (" + std::to_string(dst_vertices) + " vertices)", options_line(o, paper)};
}

}  // namespace sc_cli
