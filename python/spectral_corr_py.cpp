// spectral_corr._core: the nanobind binding of the library. A thin layer, like the CLI
// (apps/spectral_corr.cpp): keyword options are bound to the library's PipelineOptions fields
// under the CLI's flag names (their defaults are the library's), the meshes are validated by the
// same library calls, and spectral_corr::match runs with the GIL released. The public Python face
// (mesh duck-typing, array conversion, result classes) is python/spectral_corr/__init__.py.
// Many pairs: match_many (spectral_corr::match_many), and prepare_shape / match_prepared over a
// picklable PreparedShape (its bytes are a shape cache entry, shape_cache.h) for schedulers such
// as Dask (python/spectral_corr/dask.py).
#include <spectral_corr/spectral_corr.h>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace nb = nanobind;
namespace sc = spectral_corr;
using namespace nb::literals;

namespace {

/// #V by 3 vertex positions and #F by 3 0-based triangles as the Python layer passes them
/// (it converts any float/int array to these layouts first).
using PointArray = nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;
using TriangleArray = nb::ndarray<const std::int32_t, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;
using IndexArray = nb::ndarray<const std::int32_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using PairArray = nb::ndarray<const std::int32_t, nb::shape<-1, 2>, nb::c_contig, nb::device::cpu>;
using RowMatrixX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMatrixX3i = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// The library's mesh from the two arrays (a copy: the library keeps Eigen column-major data).
sc::Mesh to_mesh(const PointArray& V, const TriangleArray& F) {
  sc::Mesh mesh;
  mesh.V = Eigen::Map<const RowMatrixX3d>(V.data(), static_cast<Eigen::Index>(V.shape(0)), 3);
  mesh.F = Eigen::Map<const RowMatrixX3i>(F.data(), static_cast<Eigen::Index>(F.shape(0)), 3);
  return mesh;
}

/// A 1-d numpy array owning a copy of \p values.
template <class T>
nb::ndarray<nb::numpy, T, nb::ndim<1>> to_numpy(const std::vector<T>& values) {
  auto* owned = new std::vector<T>(values);
  nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
  return nb::ndarray<nb::numpy, T, nb::ndim<1>>(owned->data(), {owned->size()}, owner);
}

// ---- options: the CLI's flag names bound to PipelineOptions fields ------------------------------

/// A numeric option: its CLI name (long flag without "--", '-' as '_'), the field it sets and the
/// range the CLI accepts (CLI::Range in apps/spectral_corr.cpp; python/tests/test_options.py
/// compares both against `spectral_corr --help`).
template <class T>
struct NumberOption {
  const char* name;
  T& (*field)(sc::PipelineOptions&);
  double lo, hi;
};
/// A CLI flag: true sets the field to `value_when_set`.
struct FlagOption {
  const char* name;
  bool& (*field)(sc::PipelineOptions&);
  bool value_when_set;
};
using O = sc::PipelineOptions;

const NumberOption<int> int_options[] = {
    {"samples", [](O& o) -> int& { return o.num_samples; }, 4, 100000},
    {"k", [](O& o) -> int& { return o.candidates.k; }, 1, 50},
    {"hypotheses", [](O& o) -> int& { return o.hypotheses; }, 1, 48},
    {"reassign", [](O& o) -> int& { return o.reassignment.rounds; }, 0, 20},
    {"orient_rounds", [](O& o) -> int& { return o.reassignment.orientation_rounds; }, 0, 20},
    {"improve_hypotheses", [](O& o) -> int& { return o.reassignment.hypotheses; }, 0, 48},
    {"symmetry_maps", [](O& o) -> int& { return o.symmetry.max_self_maps; }, 0, 20},
    {"opposite_rounds", [](O& o) -> int& { return o.symmetry.opposite_rounds; }, 0, 20},
    {"self_alignments", [](O& o) -> int& { return o.symmetry.self_alignments; }, 1, 47},
    {"improve_compositions", [](O& o) -> int& { return o.symmetry.improve_best; }, 0, 48},
    {"refine", [](O& o) -> int& { return o.refinement.iterations; }, 0, 20},
    {"refine_neighbours", [](O& o) -> int& { return o.refinement.neighbours; }, 3, 1000},
    {"zoomout", [](O& o) -> int& { return o.zoomout.final_size; }, 0, 1000},
    {"zoomout_start", [](O& o) -> int& { return o.zoomout.initial_size; }, 1, 1000},
    {"zoomout_step", [](O& o) -> int& { return o.zoomout.step; }, 1, 1000},
    {"zoomout_global", [](O& o) -> int& { return o.zoomout.global_search_size; }, 0, 1000},
    {"polish", [](O& o) -> int& { return o.polish.final_size; }, 0, 1000},
    {"polish_start", [](O& o) -> int& { return o.polish.initial_size; }, 1, 1000},
    {"polish_step", [](O& o) -> int& { return o.polish.step; }, 1, 1000},
    {"polish_global", [](O& o) -> int& { return o.polish.global_search_size; }, 0, 1000},
    {"extrinsic", [](O& o) -> int& { return o.extrinsic.iterations; }, 0, 100},
    {"verify", [](O& o) -> int& { return o.verification.max_candidates; }, 0, 20},
    {"verify_size", [](O& o) -> int& { return o.verification.screening.final_size; }, 2, 1000},
    {"verify_residual_size", [](O& o) -> int& { return o.verification.residual_size; }, 0, 1000},
    {"flip_free_size", [](O& o) -> int& { return o.flip_free.descriptors.size; }, 2, 200},
    {"dense_anchors", [](O& o) -> int& { return o.dense.num_anchors; }, 1, 1000},
    {"orient_neighbours", [](O& o) -> int& { return o.solve.orientation.neighbours; }, 2, 100},
    {"orient_skip", [](O& o) -> int& { return o.solve.orientation.skip; }, 0, 100},
    {"proxy_above", [](O& o) -> int& { return o.proxy.max_vertices; }, 0, 1e9},
    {"proxy_vertices", [](O& o) -> int& { return o.proxy.vertices; }, 100, 1e8},
    {"threads", [](O& o) -> int& { return o.threads; }, 0, 256},
};
const NumberOption<unsigned> unsigned_options[] = {
    {"seed", [](O& o) -> unsigned& { return o.seed; }, 0, 4294967295.0},
};
const NumberOption<double> real_options[] = {
    {"radius", [](O& o) -> double& { return o.radius_factor; }, 1e-4, 1.0},
    {"c", [](O& o) -> double& { return o.affinity.c_factor; }, 0.01, 100.0},
    {"relative_tolerance", [](O& o) -> double& { return o.affinity.relative_tolerance; }, 0.0, 10.0},
    {"neighbourhood", [](O& o) -> double& { return o.affinity.neighbourhood_factor; }, 0.0, 1000.0},
    {"verify_margin", [](O& o) -> double& { return o.verification.margin; }, 0.0, 1.0},
    {"verify_twin_separation", [](O& o) -> double& { return o.verification.twin_separation; }, 0.0, 10.0},
    {"verify_twin_margin", [](O& o) -> double& { return o.verification.twin_margin; }, 0.0, 1.0},
    {"verify_joint_margin", [](O& o) -> double& { return o.verification.joint_margin; }, 0.0, 1.0},
    {"flip_free_margin", [](O& o) -> double& { return o.flip_free.margin; }, 0.0, 1.0},
    {"flip_free_curvature", [](O& o) -> double& { return o.flip_free.curvature_margin; }, 0.0, 1.0},
};
const FlagOption flag_options[] = {
    {"area_scale", [](O& o) -> bool& { return o.geodesic_scale; }, false},
    {"refine_unweighted", [](O& o) -> bool& { return o.refinement.inverse_distance_weights; }, false},
};
constexpr const char* kGeodesics = "geodesics";
constexpr const char* kPaper = "paper";
/// Bools on by default: the CLI's `--flip-free 0|1`, `--verify-twin-curvature 0|1`, `--verify-joint 0|1`,
/// `--flip-free-veto 0|1`.
struct BoolOption {
  const char* name;
  bool& (*field)(sc::PipelineOptions&);
};
const BoolOption bool_options[] = {
    {"verify_twin_curvature", [](O& o) -> bool& { return o.verification.twin_curvature; }},
    {"verify_joint", [](O& o) -> bool& { return o.verification.joint; }},
    {"flip_free", [](O& o) -> bool& { return o.flip_free.enabled; }},
    {"flip_free_veto", [](O& o) -> bool& { return o.flip_free.curvature_veto; }},
};

std::string python_type_name(nb::handle h) { return nb::type_name(h.type()).c_str(); }

std::string value_text(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

/// The CLI's flag of an option name: "--" and '_' as '-'.
std::string cli_flag(const char* name) {
  std::string flag = std::string("--") + name;
  std::replace(flag.begin(), flag.end(), '_', '-');
  return flag;
}

[[noreturn]] void out_of_range(const char* name, const std::string& value, double lo, double hi) {
  throw nb::value_error(("option " + std::string(name) + "=" + value + " is outside [" + value_text(lo) + ", " +
                         value_text(hi) + "] (the range of the CLI's " + cli_flag(name) + ")")
                            .c_str());
}

/// An integer option's value: a Python int or numpy integer (not a bool, not a float).
template <class T>
T integer_value(const NumberOption<T>& opt, nb::handle h, T current) {
  if (PyBool_Check(h.ptr()) || !PyIndex_Check(h.ptr()))
    throw nb::type_error(("option " + std::string(opt.name) + " must be an int, got " + python_type_name(h)).c_str());
  nb::object index = nb::steal(PyNumber_Index(h.ptr()));
  if (!index.is_valid()) throw nb::python_error();
  int overflow = 0;
  const long long v = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
  if (overflow != 0) out_of_range(opt.name, nb::cast<std::string>(nb::str(index)), opt.lo, opt.hi);
  // the library's default is always accepted back (e.g. radius=0 means "use samples")
  if (static_cast<double>(v) == static_cast<double>(current)) return current;
  if (v < opt.lo || v > opt.hi) out_of_range(opt.name, std::to_string(v), opt.lo, opt.hi);
  return static_cast<T>(v);
}

/// A real option's value: any real number (int, float, numpy scalar), finite.
double real_value(const NumberOption<double>& opt, nb::handle h, double current) {
  if (PyBool_Check(h.ptr()) || !PyNumber_Check(h.ptr()))
    throw nb::type_error(("option " + std::string(opt.name) + " must be a number, got " + python_type_name(h)).c_str());
  const double v = PyFloat_AsDouble(h.ptr());
  if (v == -1.0 && PyErr_Occurred()) {
    PyErr_Clear();
    throw nb::type_error(("option " + std::string(opt.name) + " must be a real number, got " + python_type_name(h)).c_str());
  }
  if (v == current) return current;
  if (!(v >= opt.lo && v <= opt.hi)) {
    out_of_range(opt.name, nb::cast<std::string>(nb::str(h)), opt.lo, opt.hi);
  }
  return v;
}

bool flag_value(const char* name, nb::handle h) {
  if (!PyBool_Check(h.ptr()))
    throw nb::type_error(("option " + std::string(name) + " must be True or False, got " + python_type_name(h)).c_str());
  return h.ptr() == Py_True;
}

/// Every keyword option name (the CLI's long flags without "--", '-' as '_').
std::vector<std::string> option_names() {
  std::vector<std::string> names;
  for (const auto& o : int_options) names.push_back(o.name);
  for (const auto& o : unsigned_options) names.push_back(o.name);
  for (const auto& o : real_options) names.push_back(o.name);
  for (const auto& o : flag_options) names.push_back(o.name);
  names.push_back(kGeodesics);
  names.push_back(kPaper);
  for (const auto& o : bool_options) names.push_back(o.name);
  return names;
}

/// PipelineOptions{} with the keyword options applied, as the CLI applies its flags: --paper
/// last, over the others (sc::paper_options).
/// \throw TypeError for an unknown name or a value of the wrong type, ValueError out of range
sc::PipelineOptions options_from(const nb::dict& kwargs) {
  sc::PipelineOptions o;
  bool paper = false;
  for (auto [key, value] : kwargs) {
    const std::string name = nb::cast<std::string>(key);
    bool known = false;
    for (const auto& opt : int_options)
      if (name == opt.name) {
        opt.field(o) = integer_value(opt, value, opt.field(o));
        known = true;
      }
    for (const auto& opt : unsigned_options)
      if (name == opt.name) {
        opt.field(o) = integer_value(opt, value, opt.field(o));
        known = true;
      }
    for (const auto& opt : real_options)
      if (name == opt.name) {
        opt.field(o) = real_value(opt, value, opt.field(o));
        known = true;
      }
    for (const auto& opt : flag_options)
      if (name == opt.name) {
        if (flag_value(opt.name, value)) opt.field(o) = opt.value_when_set;
        known = true;
      }
    if (name == kGeodesics) {
      if (!PyUnicode_Check(value.ptr()))
        throw nb::type_error(("option geodesics must be a str, got " + python_type_name(value)).c_str());
      o.geodesics = sc::parse_geodesic_method(nb::cast<std::string>(value));  // ValueError naming the choices
      known = true;
    }
    if (name == kPaper) {
      paper = flag_value(kPaper, value);
      known = true;
    }
    for (const auto& opt : bool_options)
      if (name == opt.name) {
        opt.field(o) = flag_value(opt.name, value);
        known = true;
      }
    if (!known) {
      std::string all;
      for (const auto& n : option_names()) all += (all.empty() ? "" : ", ") + n;
      throw nb::type_error(("unexpected keyword argument '" + name + "' (options: " + all + ", progress)").c_str());
    }
  }
  return paper ? sc::paper_options(o) : o;
}

/// The options as keyword values (the library's defaults for PipelineOptions{}).
nb::dict options_dict(sc::PipelineOptions o) {
  nb::dict d;
  for (const auto& opt : int_options) d[opt.name] = opt.field(o);
  for (const auto& opt : unsigned_options) d[opt.name] = opt.field(o);
  for (const auto& opt : real_options) d[opt.name] = opt.field(o);
  for (const auto& opt : flag_options) d[opt.name] = opt.field(o) == opt.value_when_set;
  d[kGeodesics] = sc::to_string(o.geodesics);
  d[kPaper] = false;
  for (const auto& opt : bool_options) d[opt.name] = opt.field(o);
  return d;
}

// ---- progress and Ctrl-C ---------------------------------------------------------------------

/// Thrown out of the progress function when a Python exception is pending (Ctrl-C's
/// KeyboardInterrupt, or one raised by the user's callable); it carries no Python object through
/// the library, the exception itself waits in the thread's Python error indicator.
struct PythonErrorPending : std::exception {
  const char* what() const noexcept override { return "a Python exception stopped the match"; }
};

/// The pipeline's progress function: with the GIL held, runs Python's signal handlers (Ctrl-C
/// raises KeyboardInterrupt there) and then the user's callable, if any, with the stage's line.
/// The callable is held through a shared_ptr: copies of the function made without the GIL then
/// never touch a Python reference count. The caller drops the last copy with the GIL held.
sc::ProgressFn python_progress(nb::object callable) {
  auto held = std::make_shared<nb::object>(std::move(callable));
  return [held](const std::string& line) {
    nb::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) throw PythonErrorPending();
    if (held->is_none()) return;
    try {
      (*held)(line);
    } catch (nb::python_error& e) {
      e.restore();
      throw PythonErrorPending();
    }
  };
}

// ---- results ---------------------------------------------------------------------------------

nb::dict hypothesis_dict(const sc::HypothesisReport& h) {
  nb::dict d;
  d["chamfer"] = h.chamfer;
  d["mirror"] = h.mirror;
  d["symmetry_composed"] = h.symmetry_composed;
  d["symmetry_seeds"] = h.symmetry_seeds;
  d["opposite_orientation"] = h.opposite_orientation;
  d["reassignments"] = h.reassignments;
  d["orientation_rounds"] = h.orientation_rounds;
  d["candidates"] = h.solve.candidates;
  d["nonzeros"] = h.solve.nonzeros;
  d["eigen_iterations"] = h.solve.eigen_iterations;
  d["matched"] = h.solve.matched;
  d["isometric_error"] = h.score.isometric_error;
  d["consistency"] = h.score.consistency;
  d["orientation"] = h.score.orientation;
  return d;
}

nb::dict result_dict(sc::MatchResult& r, const sc::PipelineOptions& o, std::vector<std::string> warnings) {
  nb::dict d;
  d["map"] = nb::cast(std::move(r.map));
  d["base_src"] = to_numpy(r.base_src);
  d["base_dst"] = to_numpy(r.base_dst);
  d["base_score"] = to_numpy(r.base_score);
  d["num_src_samples"] = r.num_src_samples;
  d["num_dst_samples"] = r.num_dst_samples;
  d["src_radius"] = r.src_radius;
  d["dst_radius"] = r.dst_radius;
  nb::list hypotheses;
  for (const auto& h : r.hypotheses) hypotheses.append(hypothesis_dict(h));
  d["hypotheses"] = hypotheses;
  d["chosen_hypothesis"] = r.chosen_hypothesis;
  const sc::StageTimings& t = r.timings;
  nb::dict timings;
  timings["geodesic_setup"] = t.geodesic_setup;
  timings["sampling"] = t.sampling;
  timings["embedding"] = t.embedding;
  timings["assignment"] = t.assignment;
  timings["verification"] = t.verification;
  timings["refinement"] = t.refinement;
  timings["dense"] = t.dense;
  timings["spectral_refinement"] = t.spectral_refinement;
  timings["flip_free"] = t.flip_free;
  timings["extrinsic"] = t.extrinsic;
  timings["proxy"] = t.proxy;
  timings["total"] = t.total;
  d["timings"] = timings;
  warnings.insert(warnings.end(), r.warnings.begin(), r.warnings.end());
  d["warnings"] = warnings;
  d["options"] = sc::describe_options(o);
  return d;
}

/// Validate and orient one input mesh the way the CLI's reader does (validate_mesh, then
/// orient_faces_consistently); a repair becomes a warning.
void prepare(sc::Mesh& mesh, const std::string& where, std::vector<std::string>& warnings) {
  sc::validate_mesh(mesh, where);
  const Eigen::Index flipped = sc::orient_faces_consistently(mesh, where);
  if (flipped > 0)
    warnings.push_back(where + ": " + std::to_string(flipped) + " faces were flipped to a consistent, outward winding");
}

nb::dict match(const PointArray& V_src, const TriangleArray& F_src, const PointArray& V_dst,
               const TriangleArray& F_dst, const nb::dict& kwargs, nb::object progress) {
  sc::PipelineOptions o = options_from(kwargs);
  sc::Mesh src = to_mesh(V_src, F_src), dst = to_mesh(V_dst, F_dst);
  o.progress = python_progress(std::move(progress));
  std::vector<std::string> warnings;
  sc::MatchResult r;
  try {
    nb::gil_scoped_release no_gil;
    prepare(src, "source mesh", warnings);
    prepare(dst, "target mesh", warnings);
    r = sc::match(src, dst, o);
  } catch (const PythonErrorPending&) {
    throw nb::python_error();  // the pending KeyboardInterrupt (or the callable's exception)
  }
  o.progress = nullptr;
  return result_dict(r, o, std::move(warnings));
}

// ---- many pairs ------------------------------------------------------------------------------

/// The per-shape warnings of \p src and \p dst (once when they are the same shape).
std::vector<std::string> shape_notes(const std::vector<std::vector<std::string>>& notes, int src, int dst) {
  std::vector<std::string> w = notes[src];
  if (dst != src) w.insert(w.end(), notes[dst].begin(), notes[dst].end());
  return w;
}

const char* error_kind(sc::PairError e) {
  switch (e) {
    case sc::PairError::InvalidInput: return "invalid input";
    case sc::PairError::Io: return "io";
    case sc::PairError::Solver: return "numerical failure";
    case sc::PairError::OutOfMemory: return "out of memory";
    case sc::PairError::Cancelled: return "cancelled";
    default: return "internal error";
  }
}

/// \brief Run \p work (no GIL) on a second thread while this one, with the GIL every 0.1 s, runs
/// Python's signal handlers; on Ctrl-C it sets \p cancel and waits for \p work to return.
/// \return whether a Python exception (KeyboardInterrupt) is pending
template <class Work>
bool run_interruptible(std::atomic<bool>& cancel, Work&& work) {
  std::atomic<bool> finished{false};
  bool interrupted = false;
  nb::gil_scoped_release no_gil;
  sc::parallel_invoke(
      true,
      [&] {
        for (int tick = 1; !finished; ++tick) {
          std::this_thread::sleep_for(std::chrono::milliseconds(10));
          if (tick % 10 != 0 || interrupted) continue;
          nb::gil_scoped_acquire gil;
          if (PyErr_CheckSignals() != 0) {
            interrupted = true;
            cancel = true;
          }
        }
      },
      [&] {
        try {
          work();
        } catch (...) {
          finished = true;
          throw;
        }
        finished = true;
      });
  return interrupted;
}

/// spectral_corr::match_many over meshes in memory: each shape validated and oriented as match()
/// does, prepared once; one dict per pair (a result, or {"error", "message"}). Shape i is named
/// "shape ids[i]" in messages.
nb::list match_many(const std::vector<PointArray>& Vs, const std::vector<TriangleArray>& Fs,
                    const std::vector<int>& ids, const PairArray& P, const nb::dict& kwargs, int jobs) {
  sc::PipelineOptions o = options_from(kwargs);
  if (Vs.size() != Fs.size() || Vs.size() != ids.size())
    throw nb::value_error("match_many: as many vertex arrays, face arrays and ids as shapes");
  std::vector<sc::Mesh> meshes;
  for (size_t i = 0; i < Vs.size(); ++i) meshes.push_back(to_mesh(Vs[i], Fs[i]));
  std::vector<std::pair<int, int>> pairs;
  for (size_t p = 0; p < P.shape(0); ++p) pairs.emplace_back(P(p, 0), P(p, 1));
  std::vector<std::vector<std::string>> notes(meshes.size());
  auto prepare_one = [&](int i) {
    const std::string where = "shape " + std::to_string(ids[i]);
    prepare(meshes[i], where, notes[i]);  // each shape is prepared at most once: no race
    return std::make_shared<const sc::PreparedShape>(sc::prepare_shape(meshes[i], o, where));
  };
  std::vector<sc::PairOutcome> outcomes(pairs.size());
  std::atomic<bool> cancel{false};
  sc::ManyPairsOptions many;
  many.jobs = jobs;
  many.cancel = &cancel;
  many.cancel_running = true;
  const bool interrupted = run_interruptible(cancel, [&] {
    sc::match_many(static_cast<int>(meshes.size()), pairs, prepare_one, o,
                   [&](sc::PairOutcome&& out) { outcomes[out.pair] = std::move(out); }, many);
  });
  if (interrupted) throw nb::python_error();  // the pending KeyboardInterrupt
  nb::list out;
  for (size_t p = 0; p < pairs.size(); ++p) {
    sc::PairOutcome& oc = outcomes[p];
    if (oc.ok()) {
      out.append(result_dict(oc.result, o, shape_notes(notes, pairs[p].first, pairs[p].second)));
    } else {
      nb::dict d;
      d["error"] = error_kind(oc.error);
      d["message"] = oc.message;
      out.append(d);
    }
  }
  return out;
}

/// A prepared shape for Python: the library's, with the key it was prepared under (checked
/// against each pair's options), the repairs made to it, and its solver built on first use as
/// a target (it is not pickled).
struct PyPreparedShape {
  std::shared_ptr<sc::PreparedShape> shape;
  sc::ShapeCacheKey key;
  std::vector<std::string> notes;
  bool from_cache = false;
  std::shared_ptr<std::mutex> solver_mutex = std::make_shared<std::mutex>();

  /// The cache entry's bytes.
  nb::bytes to_bytes() const {
    std::string b;
    {
      nb::gil_scoped_release no_gil;
      b = sc::prepared_shape_to_bytes(*shape, key, notes);
    }
    return nb::bytes(b.data(), b.size());
  }
};

/// The key of a mesh in memory: a hash of its arrays' bytes (as given) and the per-shape options.
sc::ShapeCacheKey memory_key(const PointArray& V, const TriangleArray& F, const sc::PipelineOptions& o) {
  std::string bytes(reinterpret_cast<const char*>(V.data()), V.size() * sizeof(double));
  bytes.append(reinterpret_cast<const char*>(F.data()), F.size() * sizeof(std::int32_t));
  return {sc::content_hash(bytes), sc::describe_shape_options(o)};
}

/// prepare_shape of one mesh, validated and oriented as match() does; through the cache
/// directory when given (a missing, stale or corrupt entry is recomputed and rewritten).
PyPreparedShape prepare_shape(const PointArray& V, const TriangleArray& F, const nb::dict& kwargs,
                              const std::string& where, const std::string& cache_dir) {
  const sc::PipelineOptions o = options_from(kwargs);
  PyPreparedShape out;
  out.key = memory_key(V, F, o);
  sc::Mesh mesh = to_mesh(V, F);
  nb::gil_scoped_release no_gil;
  std::string entry, rejected;
  if (!cache_dir.empty()) {
    entry = (std::filesystem::path(cache_dir) / sc::shape_cache_file_name(out.key)).string();
    std::error_code ec;
    if (std::filesystem::exists(entry, ec)) {
      try {
        sc::CachedShape c = sc::load_prepared_shape(entry, out.key);
        out.shape = std::make_shared<sc::PreparedShape>(std::move(c.shape));
        out.notes = std::move(c.notes);
        out.from_cache = true;
        return out;
      } catch (const sc::IoError& e) {
        rejected = std::string("cache entry rejected, recomputed: ") + e.what();  // never trusted
      }
    }
  }
  prepare(mesh, where, out.notes);
  out.shape = std::make_shared<sc::PreparedShape>(sc::prepare_shape(mesh, o, where));
  if (!entry.empty()) {
    try {
      std::error_code ec;
      std::filesystem::create_directories(cache_dir, ec);
      sc::save_prepared_shape(entry, *out.shape, out.key, out.notes);
    } catch (const sc::IoError& e) {
      out.notes.push_back(std::string("cannot write the cache entry: ") + e.what());
    }
  }
  if (!rejected.empty()) out.notes.push_back(rejected);
  return out;
}

/// match_prepared on two prepared shapes, both prepared with the per-shape options of \p kwargs.
nb::dict match_prepared(PyPreparedShape& src, PyPreparedShape& dst, const nb::dict& kwargs, nb::object progress) {
  sc::PipelineOptions o = options_from(kwargs);
  const std::string want = sc::describe_shape_options(o);
  for (const PyPreparedShape* s : {&src, &dst})
    if (s->key.options != want)
      throw nb::value_error(("match_prepared: the " + std::string(s == &src ? "source" : "target") +
                             " shape was prepared with other options (" + s->key.options + ") than the pair's (" +
                             want + ")")
                                .c_str());
  o.progress = python_progress(std::move(progress));
  sc::MatchResult r;
  try {
    nb::gil_scoped_release no_gil;
    if (o.refinement.iterations > 0) {
      std::lock_guard<std::mutex> lock(*dst.solver_mutex);
      if (!dst.shape->solver)
        dst.shape->solver = std::make_shared<const sc::GeodesicSolver>(dst.shape->mesh, o.geodesics);
    }
    r = sc::match_prepared(*src.shape, *dst.shape, o);
  } catch (const PythonErrorPending&) {
    throw nb::python_error();
  }
  o.progress = nullptr;
  std::vector<std::string> notes = src.notes;
  if (&dst != &src) notes.insert(notes.end(), dst.notes.begin(), dst.notes.end());
  return result_dict(r, o, std::move(notes));
}

// ---- reading and evaluating ------------------------------------------------------------------

nb::tuple read_mesh(const std::string& path) {
  sc::MeshReadReport report;
  sc::Mesh mesh;
  try {
    nb::gil_scoped_release no_gil;
    mesh = sc::read_mesh(path, &report);
  } catch (const sc::IoError& e) {
    std::error_code ec;
    if (std::filesystem::exists(path, ec)) throw;
    // a missing file: FileNotFoundError (an OSError), with the reader's own message
    nb::object error = nb::handle(PyExc_FileNotFoundError)(std::string(e.what()));
    PyErr_SetObject(PyExc_FileNotFoundError, error.ptr());
    throw nb::python_error();
  }
  RowMatrixX3d V = mesh.V;
  RowMatrixX3i F = mesh.F;
  return nb::make_tuple(nb::cast(std::move(V)), nb::cast(std::move(F)), nb::cast(report.warnings));
}

nb::dict evaluate(const IndexArray& map, const PointArray& V_dst, const TriangleArray& F_dst,
                  const IndexArray& gt_src, const IndexArray& gt_dst, const IndexArray& gt_dst_sym,
                  const std::string& geodesics, int threads) {
  sc::VertexMap m = Eigen::Map<const Eigen::VectorXi>(map.data(), static_cast<Eigen::Index>(map.shape(0)));
  const sc::Mesh dst = to_mesh(V_dst, F_dst);
  sc::GroundTruth gt;
  gt.src.assign(gt_src.data(), gt_src.data() + gt_src.shape(0));
  gt.dst.assign(gt_dst.data(), gt_dst.data() + gt_dst.shape(0));
  gt.dst_sym.assign(gt_dst_sym.data(), gt_dst_sym.data() + gt_dst_sym.shape(0));  // empty: no mirror
  const sc::GeodesicMethod method = sc::parse_geodesic_method(geodesics);
  sc::Evaluation ev;
  {
    nb::gil_scoped_release no_gil;
    // as apps/spectral_eval.cpp: validate the target, one solver, the Princeton errors
    sc::validate_mesh(dst, "target mesh");
    const sc::GeodesicSolver solver(dst, method);
    ev = sc::evaluate_map(m, gt, solver, sc::surface_area(dst), sc::resolve_threads(threads));
  }
  nb::dict d;
  d["points"] = ev.points;
  d["mean"] = ev.mean;
  d["median"] = ev.median;
  d["within_005"] = ev.within_005;
  d["within_010"] = ev.within_010;
  d["within_025"] = ev.within_025;
  d["flipped"] = ev.flipped;
  d["symmetry_used"] = ev.symmetry_used;
  d["mean_direct"] = ev.mean_direct;
  d["mean_mirrored"] = ev.mean_mirrored;
  d["errors"] = to_numpy(ev.errors);
  std::vector<double> thresholds, fractions;
  for (const auto& [t, f] : ev.curve()) thresholds.push_back(t), fractions.push_back(f);
  d["curve_thresholds"] = to_numpy(thresholds);
  d["curve_fractions"] = to_numpy(fractions);
  return d;
}

/// Library exceptions as Python's: bad input ValueError, files OSError, numerics RuntimeError.
void translate(const std::exception_ptr& p, void*) {
  try {
    std::rethrow_exception(p);
  } catch (const sc::InvalidInputError& e) {
    PyErr_SetString(PyExc_ValueError, e.what());
  } catch (const sc::IoError& e) {
    PyErr_SetString(PyExc_OSError, e.what());
  } catch (const sc::SolverError& e) {
    PyErr_SetString(PyExc_RuntimeError, e.what());
  }
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "spectral_corr's C++ binding; use the spectral_corr package, not this module.";
  m.attr("version") = SPECTRAL_CORR_VERSION;
  nb::register_exception_translator(translate);
  m.def("read_mesh", &read_mesh, "path"_a, "(V, F, warnings): V #V by 3 float64, F #F by 3 int32 (0-based)");
  m.def("match", &match, "V_src"_a, "F_src"_a, "V_dst"_a, "F_dst"_a, "options"_a, "progress"_a.none(),
        "spectral_corr::match on validated, oriented copies of the meshes; a dict of results");
  m.def("evaluate", &evaluate, "map"_a, "V_dst"_a, "F_dst"_a, "gt_src"_a, "gt_dst"_a, "gt_dst_sym"_a,
        "geodesics"_a, "threads"_a, "Princeton errors of a map (evaluate_map); a dict");
  m.def("match_many", &match_many, "V"_a, "F"_a, "ids"_a, "pairs"_a, "options"_a, "jobs"_a,
        "spectral_corr::match_many on validated, oriented copies of the meshes; one dict per pair "
        "(a result, or error and message)");
  nb::class_<PyPreparedShape>(m, "PreparedShape", "one shape's own work (prepared_shape.h); picklable")
      .def_prop_ro("num_vertices", [](const PyPreparedShape& s) { return s.shape->mesh.num_vertices(); })
      .def_prop_ro("num_samples", [](const PyPreparedShape& s) { return s.shape->sampling.base_vertices.size(); })
      .def_prop_ro("basis_size", [](const PyPreparedShape& s) { return s.shape->basis.functions.cols(); })
      .def_prop_ro("options", [](const PyPreparedShape& s) { return s.key.options; })
      .def_prop_ro("notes", [](const PyPreparedShape& s) { return s.notes; })
      .def_prop_ro("from_cache", [](const PyPreparedShape& s) { return s.from_cache; })
      .def_prop_ro("cache_file_name", [](const PyPreparedShape& s) { return sc::shape_cache_file_name(s.key); })
      .def("to_bytes", &PyPreparedShape::to_bytes, "the shape cache entry's bytes (without the solver)")
      .def("__getstate__",
           [](const PyPreparedShape& s) {
             return nb::make_tuple(s.key.mesh_hash, s.key.options, s.from_cache, s.to_bytes());
           })
      .def("__setstate__", [](PyPreparedShape& s, const nb::tuple& state) {
        if (state.size() != 4) throw nb::value_error("PreparedShape: malformed pickle state");
        new (&s) PyPreparedShape();
        s.key.mesh_hash = nb::cast<std::uint64_t>(state[0]);
        s.key.options = nb::cast<std::string>(state[1]);
        s.from_cache = nb::cast<bool>(state[2]);
        nb::bytes b = nb::cast<nb::bytes>(state[3]);
        std::string bytes(b.c_str(), b.size());
        nb::gil_scoped_release no_gil;
        sc::CachedShape c = sc::prepared_shape_from_bytes(bytes, s.key, "pickled prepared shape");
        s.shape = std::make_shared<sc::PreparedShape>(std::move(c.shape));
        s.notes = std::move(c.notes);
      });
  m.def("prepare_shape", &prepare_shape, "V"_a, "F"_a, "options"_a, "where"_a, "cache_dir"_a,
        "prepare_shape on a validated, oriented copy of the mesh (through the cache directory if not empty)");
  m.def("match_prepared", &match_prepared, "src"_a, "dst"_a, "options"_a, "progress"_a.none(),
        "match_prepared on two prepared shapes; a dict of results as match's");
  m.def("option_names", &option_names, "the keyword options of match (the CLI's long flag names)");
  m.def("default_options", [] { return options_dict(sc::PipelineOptions{}); },
        "the keyword options' defaults: the library's PipelineOptions{}, the CLI's defaults");
  m.def("describe_options", [](const nb::dict& kwargs) { return sc::describe_options(options_from(kwargs)); },
        "options"_a, "the options line the CLI writes into the map header");
}
