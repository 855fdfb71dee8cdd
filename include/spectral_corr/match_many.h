#pragma once
/// \file match_many.h
/// \brief Many pairs over one set of shapes: each shape's own work (prepare_shape) is done once,
/// however many pairs it is in, and the pairs run side by side on all cores.
///
/// Scheduling: pairs start in list order, `jobs` at a time. A shape is prepared by the first pair
/// that needs it (the others wait for it) and dropped after the last pair of the list that uses
/// it, so the shapes in memory are the ones still needed. A shape whose preparation fails fails
/// exactly the pairs that use it, each with the shape's error; the other pairs go on. The maps do
/// not depend on `jobs` or on the thread count (every pair equals match() on its two meshes).

#include <spectral_corr/pipeline.h>
#include <spectral_corr/prepared_shape.h>
#include <spectral_corr/types.h>

#include <Eigen/Core>
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace spectral_corr {

/// Options of match_many (the method's options are the PipelineOptions).
struct ManyPairsOptions {
  /// Pairs matched at the same time (0 = one per thread of PipelineOptions::threads); each pair
  /// then runs on max(1, threads / jobs) threads. On 2 cores, 2 pairs of 1 thread and 1 pair of
  /// 2 threads took the same time within the noise (README, "Many pairs"). The maps do not
  /// depend on it.
  int jobs = 0;
  /// When set: once it reads true, no further pair starts (those left get PairError::Cancelled);
  /// pairs already running finish, unless cancel_running.
  const std::atomic<bool>* cancel = nullptr;
  /// With `cancel`: pairs already running stop too, at the start of their next stage (as a
  /// throwing progress function stops match()), with PairError::Cancelled.
  bool cancel_running = false;
};

/// Which exception ended a pair (the CLI maps them to its messages).
enum class PairError { None, InvalidInput, Io, Solver, OutOfMemory, Internal, Cancelled };

/// How one pair ended.
struct PairOutcome {
  int pair = -1;                      ///< index into the pair list
  PairError error = PairError::None;  ///< None: matched
  std::string message;                ///< the exception's message when not matched
  MatchResult result;                 ///< when matched
  /// wall time of the pair, including preparing (or waiting for) shapes not prepared before it
  double seconds = 0;
  bool ok() const { return error == PairError::None; }
};

/// \brief Prepares shape \p shape (called from a worker thread, at most once per shape and
/// match_many call; calls for different shapes may run at the same time). May throw: every pair
/// using the shape then fails with that exception.
using PrepareShapeFn = std::function<std::shared_ptr<const PreparedShape>(int shape)>;

/// Receives each pair's outcome when it finishes (from worker threads, never two calls at once).
using PairOutcomeFn = std::function<void(PairOutcome&&)>;

/// \brief Match every pair (src, dst) of shape indices, each shape prepared once by \p prepare.
/// \param num_shapes  shapes are 0 .. num_shapes - 1
/// \param pairs       #P (source, target) shape indices; a pair may repeat, a shape may be both
/// \param options     the method's options for every pair; options.progress is used only when
///                    pairs run one at a time (it need not be thread-safe)
/// \throw InvalidInputError for a shape index out of range (before any work); nothing else:
///        every failure of a pair is its outcome
void match_many(int num_shapes, const std::vector<std::pair<int, int>>& pairs, const PrepareShapeFn& prepare,
                const PipelineOptions& options, const PairOutcomeFn& done, const ManyPairsOptions& many = {});

/// \brief match_many over meshes in memory (e.g. numpy arrays): prepare_shape() of each.
/// \param shapes  the meshes (each V #V by 3, F #F by 3)
/// \param pairs   #P by 2 shape indices, row p = (source, target)
/// \return #P outcomes, in pair order
/// \throw InvalidInputError for \p pairs not #P by 2 or an index out of range
std::vector<PairOutcome> match_many(const std::vector<Mesh>& shapes, const Eigen::MatrixXi& pairs,
                                    const PipelineOptions& options, const ManyPairsOptions& many = {});

}  // namespace spectral_corr
