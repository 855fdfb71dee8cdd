// spectral_corr batch PAIRS -o OUTDIR: many pairs, each shape's work done once.
// A thin layer over spectral_corr::match_many (match_many.h): it reads the pair list, skips the
// pairs whose complete map is already there (resume), prepares each shape through the optional
// on-disk cache (shape_cache.h), writes every map atomically as its pair finishes, and reports
// progress, one line per failed pair, a summary CSV and the exit status.
#include "batch.h"
#include "cli_common.h"

#include <spectral_corr/match_many.h>
#include <spectral_corr/shape_cache.h>
#include <spectral_corr/spectral_corr.h>

#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace sc_cli {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BatchArgs {
  std::string pairs_file, out_dir, cache_dir;
  int jobs = 0;
  bool paper = false, quiet = false, verbose = false;
};

struct Shape {
  std::string path;          // as resolved from the PAIRS file; names the shape in the map header
  std::string name;          // in map file names
  bool needs_solver = false;  // the target of a pair still to run (anchor refinement)
};

struct Pair {
  int src = 0, dst = 0;
  int line = 0;          // in the PAIRS file
  std::string name;      // "cat0-cat1"
  std::string map_path;  // OUTDIR/cat0-cat1.map.txt
};

struct PairList {
  std::vector<Shape> shapes;
  std::vector<Pair> pairs;
  std::vector<std::string> notes;  // repeated pairs dropped
};

// ---- the pair list ---------------------------------------------------------------------------

/// Shape path as written in the PAIRS file: relative to the PAIRS file's directory, or absolute.
std::string resolve(const fs::path& pairs_dir, const std::string& token) {
  const fs::path p(token);
  return (p.is_absolute() ? p : pairs_dir / p).lexically_normal().string();
}

/// \throw sc::IoError naming the file and line
PairList read_pair_list(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw sc::IoError(file + ": cannot open the pair list");
  const fs::path dir = fs::path(file).parent_path();
  PairList list;
  std::map<std::string, int> shape_of;
  std::map<std::pair<int, int>, int> line_of_pair;
  auto shape_index = [&](const std::string& path) {
    const auto it = shape_of.emplace(path, static_cast<int>(list.shapes.size()));
    if (it.second) list.shapes.push_back({path, "", false});
    return it.first->second;
  };
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream tokens(line);
    std::vector<std::string> t;
    for (std::string s; tokens >> s;) t.push_back(s);
    if (t.empty()) continue;
    if (t.size() != 2)
      throw sc::IoError(file + ":" + std::to_string(number) + ": expected 'SRC DST' (two mesh paths), got " +
                        std::to_string(t.size()) + " fields");
    Pair p;
    p.src = shape_index(resolve(dir, t[0]));
    p.dst = shape_index(resolve(dir, t[1]));
    p.line = number;
    const auto seen = line_of_pair.emplace(std::make_pair(p.src, p.dst), number);
    if (!seen.second) {
      list.notes.push_back(file + ":" + std::to_string(number) + ": repeats the pair of line " +
                           std::to_string(seen.first->second) + ": matched once");
      continue;
    }
    list.pairs.push_back(p);
  }
  if (in.bad()) throw sc::IoError(file + ": read error");
  return list;
}

/// File name without directory and mesh extensions: "meshes/cat0.off.gz" -> "cat0".
std::string stem(const std::string& path) {
  std::string name = fs::path(path).filename().string();
  for (const char* ext : {".gz", ".off", ".obj", ".ply", ".stl", ".OFF", ".OBJ", ".PLY", ".STL"}) {
    const std::string e(ext);
    if (name.size() > e.size() && name.compare(name.size() - e.size(), e.size(), e) == 0) name.resize(name.size() - e.size());
  }
  return name;
}

/// The shape's name with its last \p depth parent directories: depth 1 "a/b/cat0.off" -> "b_cat0".
std::string name_with_dirs(const std::string& path, int depth, bool full_file_name) {
  fs::path p(path);
  std::string name = full_file_name ? p.filename().string() : stem(path);
  p = p.parent_path();
  for (int d = 0; d < depth && !p.empty() && p.filename() != "" && p != p.root_path(); ++d, p = p.parent_path())
    name = p.filename().string() + "_" + name;
  return name;
}

/// Names unique among the shapes: the stem, with as many parent directories as it takes when two
/// shapes share a stem (same basename in different directories), else the full file name.
void name_shapes(std::vector<Shape>& shapes) {
  for (auto& s : shapes) s.name = stem(s.path);
  for (int round = 0; round < 64; ++round) {
    std::map<std::string, std::vector<size_t>> by_name;
    for (size_t i = 0; i < shapes.size(); ++i) by_name[shapes[i].name].push_back(i);
    bool clash = false;
    for (const auto& entry : by_name) {
      if (entry.second.size() < 2) continue;
      clash = true;
      for (size_t i : entry.second) shapes[i].name = name_with_dirs(shapes[i].path, round + 1, round >= 32);
    }
    if (!clash) return;
  }
}

/// Map file names "SRC-DST.map.txt" in \p out_dir; a name two pairs would share gets "_2", "_3".
void name_pairs(PairList& list, const std::string& out_dir) {
  name_shapes(list.shapes);
  std::map<std::string, int> uses;
  for (auto& p : list.pairs) {
    p.name = list.shapes[p.src].name + "-" + list.shapes[p.dst].name;
    const int n = ++uses[p.name];
    if (n > 1) p.name += "_" + std::to_string(n);
    p.map_path = (fs::path(out_dir) / (p.name + ".map.txt")).string();
  }
}

// ---- resume: is a pair's map already complete? -----------------------------------------------

/// "# src PATH (N vertices)" -> N, or -1 when the line is not that.
long long header_count(const std::string& line, const std::string& prefix) {
  const std::string suffix = " vertices)";
  if (line.compare(0, prefix.size(), prefix) != 0 || line.size() < prefix.size() + suffix.size() ||
      line.compare(line.size() - suffix.size(), suffix.size(), suffix) != 0)
    return -1;
  const std::string digits = line.substr(prefix.size(), line.size() - prefix.size() - suffix.size());
  if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 12) return -1;
  return std::stoll(digits);
}

/// \brief Whether \p map_path holds a complete map of this pair with these options: the header
/// this command writes (title, both paths, the options line), then exactly #V(src) lines, each
/// a vertex of the target or -1, and a final newline. Anything else is redone.
bool map_complete(const std::string& map_path, const std::string& src, const std::string& dst,
                  const std::string& options) {
  std::ifstream in(map_path, std::ios::binary);
  if (!in) return false;
  std::string line;
  const std::string want_title = std::string("# ") + map_title();
  if (!std::getline(in, line) || line != want_title) return false;
  if (!std::getline(in, line)) return false;
  const long long nv_src = header_count(line, "# src " + src + " (");
  if (!std::getline(in, line)) return false;
  const long long nv_dst = header_count(line, "# dst " + dst + " (");
  if (nv_src < 0 || nv_dst < 0 || !std::getline(in, line) || line != "# " + options) return false;
  long long rows = 0;
  while (std::getline(in, line)) {
    if (in.eof()) return false;  // the last line has no newline: cut short
    if (line.empty() || line.size() > 11) return false;
    char* end = nullptr;
    const long long v = std::strtoll(line.c_str(), &end, 10);
    if (*end != '\0' || std::to_string(v) != line || v < -1 || v >= nv_dst) return false;
    ++rows;
  }
  return rows == nv_src;
}

// ---- stderr: lines from any thread, and a progress line on a terminal ----------------------

class Log {
 public:
  Log(bool quiet, bool verbose) : quiet_(quiet), verbose_(verbose), tty_(::isatty(2) == 1) {}
  /// Notes and warnings (not with -q).
  void info(const std::string& s) {
    if (!quiet_) line("[batch] " + s);
  }
  /// Only with -v.
  void detail(const std::string& s) {
    if (verbose_) line("[batch] " + s);
  }
  /// Errors: always.
  void error(const std::string& s) { line("spectral_corr batch: " + s); }
  /// Redrawn in place on a terminal (not with -q); elsewhere \p otherwise is logged instead.
  void progress(const std::string& s, const std::string& otherwise) {
    if (quiet_) return;
    if (!tty_) return info(otherwise);
    std::lock_guard<std::mutex> lock(mutex_);
    progress_ = s;
    std::cerr << "\r\033[K" << progress_ << std::flush;
  }
  /// Ends the progress line (before the final summary).
  void end_progress() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!progress_.empty()) std::cerr << "\r\033[K" << std::flush;
    progress_.clear();
  }

 private:
  void line(const std::string& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (tty_ && !progress_.empty()) std::cerr << "\r\033[K";
    std::cerr << s << "\n";
    if (tty_ && !progress_.empty()) std::cerr << progress_;
    std::cerr << std::flush;
  }
  bool quiet_, verbose_, tty_;
  std::mutex mutex_;
  std::string progress_;
};

// ---- shapes: read, prepare or load from the cache ------------------------------------------

struct ShapeCounters {
  std::atomic<int> prepared{0}, loaded{0}, rejected{0};
};

/// The bytes of a mesh file; when they cannot be read, read_mesh's own error for the file.
std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::error_code ec;
  if (!in || fs::is_directory(path, ec)) {
    sc::read_mesh(path);  // throws the reader's message (missing file, a directory, unreadable)
    throw sc::IoError(path + ": cannot read the file");
  }
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw sc::IoError(path + ": read error");
  return bytes;
}

/// prepare_shape for match_many: the mesh file read once, through the cache when there is one.
class ShapeLoader {
 public:
  ShapeLoader(const std::vector<Shape>& shapes, const sc::PipelineOptions& o, const std::string& cache_dir, Log& log)
      : shapes_(shapes), o_(o), cache_dir_(cache_dir), log_(log), vertices_(shapes.size(), 0) {}

  std::shared_ptr<const sc::PreparedShape> operator()(int i) {
    const Shape& shape = shapes_[i];
    std::string bytes = read_bytes(shape.path);
    sc::ShapeCacheKey key;
    std::string entry;
    if (!cache_dir_.empty()) {
      key = {sc::content_hash(bytes), sc::describe_shape_options(o_)};
      entry = (fs::path(cache_dir_) / sc::shape_cache_file_name(key)).string();
      if (auto cached = from_cache(i, key, entry)) return cached;
    }
    sc::MeshReadReport report;
    const sc::Mesh mesh = sc::read_mesh_from_memory(std::move(bytes), shape.path, &report);
    for (const auto& w : report.warnings) log_.info("warning: " + shape.path + ": " + w);
    auto prepared = std::make_shared<sc::PreparedShape>(sc::prepare_shape(mesh, o_, shape.path));
    if (!shape.needs_solver) prepared->solver.reset();  // only a target's is used again
    if (!entry.empty()) {
      try {
        sc::save_prepared_shape(entry, *prepared, key, report.warnings);
      } catch (const sc::IoError& e) {
        log_.info(std::string("warning: cannot write the cache entry (the batch goes on): ") + e.what());
      }
    }
    ++counters.prepared;
    set_vertices(i, prepared->mesh.num_vertices());
    log_.detail("prepared " + shape.path + " (" + std::to_string(prepared->mesh.num_vertices()) + " vertices) in " +
                fixed(prepared->setup_seconds + prepared->sampling_seconds + prepared->basis_seconds, 2) + " s");
    return prepared;
  }

  /// #V of a shape once it was prepared (0 before).
  Eigen::Index vertices(int i) {
    std::lock_guard<std::mutex> lock(mutex_);
    return vertices_[i];
  }

  ShapeCounters counters;

 private:
  /// The cached entry (with the solver built when the shape is a target), or null when there is
  /// none or it cannot be trusted (then it is recomputed and overwritten).
  std::shared_ptr<const sc::PreparedShape> from_cache(int i, const sc::ShapeCacheKey& key, const std::string& entry) {
    std::error_code ec;
    if (!fs::exists(entry, ec)) return nullptr;
    sc::CachedShape c;
    try {
      c = sc::load_prepared_shape(entry, key);
    } catch (const sc::IoError& e) {
      ++counters.rejected;
      log_.info(std::string("cache entry rejected, recomputing ") + shapes_[i].path + ": " + e.what());
      return nullptr;
    }
    for (const auto& w : c.notes) log_.info("warning: " + shapes_[i].path + ": " + w);
    if (shapes_[i].needs_solver) c.shape.solver = std::make_shared<const sc::GeodesicSolver>(c.shape.mesh, o_.geodesics);
    ++counters.loaded;
    set_vertices(i, c.shape.mesh.num_vertices());
    log_.detail("loaded " + shapes_[i].path + " from the cache (" + entry + ")");
    return std::make_shared<const sc::PreparedShape>(std::move(c.shape));
  }

  void set_vertices(int i, Eigen::Index n) {
    std::lock_guard<std::mutex> lock(mutex_);
    vertices_[i] = n;
  }

  const std::vector<Shape>& shapes_;
  const sc::PipelineOptions& o_;
  const std::string cache_dir_;
  Log& log_;
  std::mutex mutex_;
  std::vector<Eigen::Index> vertices_;
};

// ---- outcomes: maps, progress, the summary CSV ---------------------------------------------

struct Row {
  std::string status = "pending";  // ok, skipped (complete map already there), failed, interrupted, pending
  double seconds = 0;
  int base_pairs = -1;
  std::string warnings, error;
};

std::string csv(const std::string& field) {
  if (field.find_first_of(",\"\n\r") == std::string::npos) return field;
  std::string q = "\"";
  for (char c : field) q += (c == '"') ? std::string("\"\"") : std::string(1, c == '\n' || c == '\r' ? ' ' : c);
  return q + "\"";
}

std::string duration(double seconds) {
  const long s = static_cast<long>(seconds + 0.5);
  if (s < 60) return std::to_string(s) + "s";
  if (s < 3600) return std::to_string(s / 60) + "m" + std::to_string(s % 60) + "s";
  return std::to_string(s / 3600) + "h" + std::to_string(s % 3600 / 60) + "m";
}

std::string describe_error(sc::PairError e) {
  switch (e) {
    case sc::PairError::Solver: return "numerical failure";
    case sc::PairError::OutOfMemory: return "out of memory";
    case sc::PairError::Internal: return "internal error";
    case sc::PairError::Cancelled: return "interrupted";
    default: return "error";
  }
}

/// Receives the outcomes (one at a time: match_many serializes them), writes the maps, keeps the
/// summary rows and the progress line.
class Results {
 public:
  Results(const PairList& list, const std::string& out_dir, const sc::PipelineOptions& o, bool paper, Log& log,
          ShapeLoader& shapes)
      : list_(list), summary_path_((fs::path(out_dir) / "summary.csv").string()), options_(o), paper_(paper),
        log_(log), shapes_(shapes) {
    rows.resize(list.pairs.size());
  }

  void start(std::vector<int> pending) {
    pending_ = std::move(pending);
    t0_ = last_summary_ = Clock::now();
  }

  void on_outcome(sc::PairOutcome&& out) {
    const int index = pending_[out.pair];
    const Pair& p = list_.pairs[index];
    Row& row = rows[index];
    row.seconds = out.seconds;
    if (out.ok()) write_map(p, out.result, row);
    if (!out.ok()) {
      row.status = out.error == sc::PairError::Cancelled ? "interrupted" : "failed";
      row.error = describe_error(out.error) + ": " + out.message;
      if (out.error != sc::PairError::Cancelled)
        log_.error("pair " + p.name + " failed (SRC " + list_.shapes[p.src].path + ", DST " + list_.shapes[p.dst].path +
                   "): " + row.error);
    }
    if (row.status == "failed") ++failed;
    if (row.status != "interrupted") ++finished_;
    report_progress(p, row, out);
    if (Clock::now() - last_summary_ > std::chrono::seconds(10)) write_summary();
  }

  /// OUTDIR/summary.csv, atomically; rows in the order of the pair list.
  void write_summary() {
    std::string s = "pair,src,dst,map,status,seconds,base_pairs,warnings,error\n";
    for (size_t i = 0; i < rows.size(); ++i) {
      const Pair& p = list_.pairs[i];
      const Row& r = rows[i];
      s += csv(p.name) + "," + csv(list_.shapes[p.src].path) + "," + csv(list_.shapes[p.dst].path) + "," +
           csv(fs::path(p.map_path).filename().string()) + "," + r.status + "," + fixed(r.seconds, 2) + "," +
           (r.base_pairs >= 0 ? std::to_string(r.base_pairs) : std::string()) + "," + csv(r.warnings) + "," +
           csv(r.error) + "\n";
    }
    sc::write_file_atomically(summary_path_, s);
    last_summary_ = Clock::now();
  }

  const std::string& summary_path() const { return summary_path_; }
  double elapsed() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }

  int failed = 0;
  std::vector<Row> rows;

 private:
  void write_map(const Pair& p, const sc::MatchResult& r, Row& row) {
    const std::string &src = list_.shapes[p.src].path, &dst = list_.shapes[p.dst].path;
    try {
      sc::write_vertex_map(p.map_path, r.map, map_header(src, r.map.size(), dst, shapes_.vertices(p.dst), options_, paper_));
      row.status = "ok";
      row.base_pairs = static_cast<int>(r.base_src.size());
      for (const auto& w : r.warnings) {
        row.warnings += (row.warnings.empty() ? "" : "; ") + w;
        log_.info("warning: " + p.name + ": " + w);
      }
    } catch (const sc::IoError& e) {
      row.status = "failed";
      row.error = std::string("cannot write the map: ") + e.what();
      log_.error("pair " + p.name + " failed: " + row.error);
    }
  }

  void report_progress(const Pair& p, const Row& row, const sc::PairOutcome& out) {
    const double t = elapsed(), rate = finished_ / std::max(t, 1e-9);
    const int total = static_cast<int>(pending_.size());
    std::string bar = "[batch] " + std::to_string(finished_) + "/" + std::to_string(total) + " pairs";
    if (failed) bar += " (" + std::to_string(failed) + " failed)";
    bar += ", " + fixed(rate * 60, 1) + " pairs/min";
    if (finished_ < total) bar += ", about " + duration((total - finished_) / std::max(rate, 1e-9)) + " left";
    log_.progress(bar, std::to_string(finished_) + "/" + std::to_string(total) + " " + p.name + ": " + row.status +
                           (row.base_pairs >= 0 ? ", " + std::to_string(row.base_pairs) + " base pairs" : "") + ", " +
                           fixed(row.seconds, 2) + " s");
    if (out.ok()) {
      const auto& tm = out.result.timings;
      log_.detail(p.name + ": MDS+align " + fixed(tm.embedding) + " s, assignment " + fixed(tm.assignment) +
                  " s, verification " + fixed(tm.verification) + " s, refinement " + fixed(tm.refinement) + " s, dense " + fixed(tm.dense) + " s");
    }
  }

  const PairList& list_;
  const std::string summary_path_;
  const sc::PipelineOptions& options_;
  const bool paper_;
  Log& log_;
  ShapeLoader& shapes_;
  std::vector<int> pending_;  // match_many's pair index -> index into list_.pairs
  int finished_ = 0;
  Clock::time_point t0_, last_summary_;
};

// ---- the command -----------------------------------------------------------------------------

std::atomic<bool> g_interrupted{false};

extern "C" void on_interrupt(int signal) {
  g_interrupted = true;
  std::signal(signal, SIG_DFL);  // a second Ctrl-C ends the process at once
}

/// Pairs whose complete map is there already are skipped; the others' targets need a solver.
std::vector<int> pending_pairs(PairList& list, const sc::PipelineOptions& o, bool paper, Results& results) {
  std::vector<int> pending;
  for (size_t i = 0; i < list.pairs.size(); ++i) {
    const Pair& p = list.pairs[i];
    if (map_complete(p.map_path, list.shapes[p.src].path, list.shapes[p.dst].path, options_line(o, paper))) {
      results.rows[i].status = "skipped";
      continue;
    }
    pending.push_back(static_cast<int>(i));
    if (o.refinement.iterations > 0) list.shapes[p.dst].needs_solver = true;
  }
  return pending;
}

void make_directory(const std::string& dir, const char* what) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw sc::IoError(dir + ": cannot create the " + what + " directory" +
                                                      (ec ? ": " + ec.message() : std::string()));
  if (::access(dir.c_str(), W_OK) != 0) throw sc::IoError(dir + ": the " + what + " directory is not writable");
}

int run_pairs(PairList& list, const BatchArgs& a, const sc::PipelineOptions& o, Log& log) {
  ShapeLoader loader(list.shapes, o, a.cache_dir, log);
  Results results(list, a.out_dir, o, a.paper, log, loader);
  const std::vector<int> pending = pending_pairs(list, o, a.paper, results);
  const size_t skipped = list.pairs.size() - pending.size();
  log.info(std::to_string(list.pairs.size()) + " pairs of " + std::to_string(list.shapes.size()) + " shapes" +
           (skipped ? ", " + std::to_string(skipped) + " already done (complete maps in " + a.out_dir + ")" : ""));
  std::vector<std::pair<int, int>> pairs;
  for (int i : pending) pairs.emplace_back(list.pairs[i].src, list.pairs[i].dst);
  results.start(pending);
  sc::ManyPairsOptions many;
  many.jobs = a.jobs;
  many.cancel = &g_interrupted;
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  sc::match_many(static_cast<int>(list.shapes.size()), pairs, std::ref(loader), o,
                 [&](sc::PairOutcome&& out) { results.on_outcome(std::move(out)); }, many);
  log.end_progress();
  results.write_summary();
  const ShapeCounters& c = loader.counters;
  log.info(std::to_string(pending.size() - results.failed) + " pairs matched, " + std::to_string(skipped) +
           " skipped, " + std::to_string(results.failed) + " failed; shapes: " + std::to_string(c.prepared) +
           " prepared, " + std::to_string(c.loaded) + " loaded from cache" +
           (c.rejected ? " (" + std::to_string(c.rejected) + " cache entries rejected)" : std::string()) + "; " +
           fixed(results.elapsed(), 1) + " s; summary: " + results.summary_path());
  if (g_interrupted) {
    log.error("interrupted: the maps written so far are complete; run the same command again to resume");
    return kInterrupted;
  }
  return results.failed ? kPairsFailed : kOk;
}

int run_batch(const BatchArgs& a, const sc::PipelineOptions& o) {
  Log log(a.quiet, a.verbose);
  int stage = kBadInput;
  try {
    PairList list = read_pair_list(a.pairs_file);
    for (const auto& n : list.notes) log.info(n);
    stage = kOutput;
    make_directory(a.out_dir, "output");
    if (!a.cache_dir.empty()) make_directory(a.cache_dir, "cache");
    name_pairs(list, a.out_dir);
    return run_pairs(list, a, o, log);
  } catch (const sc::IoError& e) {
    log.error(std::string("error: ") + e.what());
    return stage;
  } catch (const std::bad_alloc&) {
    log.error("out of memory");
    return kInternal;
  } catch (const std::exception& e) {
    log.error(std::string("internal error: ") + e.what());
    return kInternal;
  }
}

void describe_batch(CLI::App& app, BatchArgs& a) {
  app.add_option("PAIRS", a.pairs_file,
                 "pair list: 'SRC DST' per line (mesh paths, relative to the PAIRS file's directory or absolute; "
                 "'#' starts a comment; blank lines are skipped)")
      ->required();
  app.add_option("-o,--output", a.out_dir, "directory of the maps (created if missing): SRC-DST.map.txt per pair, "
                                           "and summary.csv")
      ->required();
  app.add_option("--cache", a.cache_dir,
                 "keep each shape's own work in this directory (created if missing) and reuse it in later batches "
                 "(entries are checked on load; a corrupt or stale one is recomputed)");
  app.add_option("-j,--jobs", a.jobs, "pairs matched at the same time (0 = one per thread); each runs on "
                                      "threads/jobs threads")
      ->check(CLI::Range(0, 256))->capture_default_str();
  app.add_flag("--paper", a.paper, "the paper's method (as for a single pair)");
  auto* q = app.add_flag("-q,--quiet", a.quiet, "no progress, notes or summary on stderr (failed pairs are still named)");
  app.add_flag("-v,--verbose", a.verbose, "per-shape and per-pair timings on stderr")->excludes(q);
  app.footer(
      "Each distinct shape is read, factored, sampled and embedded once, however many pairs it is in, and\n"
      "dropped after its last pair. Maps are written atomically as pairs finish; a map named SRC-DST.map.txt\n"
      "(names from the file names; directory names are added when two shapes share one) that is already\n"
      "complete with the same header (paths, options) is skipped, so a batch killed at any point and run\n"
      "again finishes the rest with the same maps. summary.csv: pair,src,dst,map,status,seconds,base_pairs,\n"
      "warnings,error (status ok, skipped, failed, interrupted).\n"
      "Exit status: 0 every pair matched (or already done), 6 some pairs failed (each named on stderr and in\n"
      "             summary.csv; the others are written), 2 usage error, 3 unreadable or malformed PAIRS,\n"
      "             5 cannot create or write OUTDIR or the cache directory, 130 interrupted (run again to\n"
      "             resume), 1 internal error.\n"
      "Example: spectral_corr batch pairs.txt -o maps --cache shape_cache");
}

}  // namespace

int batch_main(int argc, char** argv) {
  BatchArgs a;
  sc::PipelineOptions o;
  CLI::App app{"spectral_corr batch: dense correspondences for many pairs of meshes, each shape's work done once.\n"};
  app.name("spectral_corr batch");
  describe_batch(app, a);
  add_all_method_options(app, o);
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "spectral_corr batch: " << e.what() << "\n(run 'spectral_corr batch --help' for usage)\n";
    return kUsage;
  }
  return run_batch(a, a.paper ? sc::paper_options(o) : o);
}

}  // namespace sc_cli
