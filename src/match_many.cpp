#include <spectral_corr/core/parallel.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/match_many.h>

#include <algorithm>
#include <chrono>
#include <future>
#include <mutex>
#include <new>

namespace spectral_corr {

namespace {

/// Prepared shapes shared by the pairs: prepared on first use, dropped after the last use.
class ShapeStore {
 public:
  ShapeStore(int num_shapes, const std::vector<std::pair<int, int>>& pairs, const PrepareShapeFn& prepare)
      : prepare_(prepare), remaining_(num_shapes, 0), started_(num_shapes, false), shapes_(num_shapes) {
    for (const auto& p : pairs) {
      ++remaining_[p.first];
      ++remaining_[p.second];
    }
  }

  /// The prepared shape, preparing it on this thread when no pair asked for it before.
  /// \throw what the preparation threw
  std::shared_ptr<const PreparedShape> acquire(int shape) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (started_[shape]) {
      std::shared_future<std::shared_ptr<const PreparedShape>> f = shapes_[shape];
      lock.unlock();
      return f.get();
    }
    started_[shape] = true;
    std::promise<std::shared_ptr<const PreparedShape>> promise;
    shapes_[shape] = promise.get_future().share();
    lock.unlock();
    try {
      promise.set_value(prepare_(shape));
    } catch (...) {
      promise.set_exception(std::current_exception());
    }
    return shapes_future(shape).get();
  }

  /// One use of \p shape is over: after its last, the store lets go of it.
  void release(int shape) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (--remaining_[shape] == 0) shapes_[shape] = {};
  }

 private:
  std::shared_future<std::shared_ptr<const PreparedShape>> shapes_future(int shape) {
    std::lock_guard<std::mutex> lock(mutex_);
    return shapes_[shape];
  }

  const PrepareShapeFn& prepare_;
  std::mutex mutex_;
  std::vector<int> remaining_;
  std::vector<bool> started_;
  std::vector<std::shared_future<std::shared_ptr<const PreparedShape>>> shapes_;
};

/// Thrown out of a running pair's progress function once ManyPairsOptions::cancel reads true.
struct PairCancelled : std::exception {
  const char* what() const noexcept override { return "cancelled"; }
};

/// Run \p work, turning an exception into the outcome's error and message.
template <class Work>
void run_guarded(PairOutcome& out, Work&& work) {
  try {
    work();
  } catch (const PairCancelled& e) {
    out.error = PairError::Cancelled;
    out.message = e.what();
  } catch (const InvalidInputError& e) {
    out.error = PairError::InvalidInput;
    out.message = e.what();
  } catch (const IoError& e) {
    out.error = PairError::Io;
    out.message = e.what();
  } catch (const SolverError& e) {
    out.error = PairError::Solver;
    out.message = e.what();
  } catch (const std::bad_alloc&) {
    out.error = PairError::OutOfMemory;
    out.message = "out of memory";
  } catch (const std::exception& e) {
    out.error = PairError::Internal;
    out.message = e.what();
  } catch (...) {
    out.error = PairError::Internal;
    out.message = "unknown exception";
  }
}

}  // namespace

void match_many(int num_shapes, const std::vector<std::pair<int, int>>& pairs, const PrepareShapeFn& prepare,
                const PipelineOptions& options, const PairOutcomeFn& done, const ManyPairsOptions& many) {
  for (size_t p = 0; p < pairs.size(); ++p)
    if (pairs[p].first < 0 || pairs[p].first >= num_shapes || pairs[p].second < 0 || pairs[p].second >= num_shapes)
      throw InvalidInputError("match_many: pair " + std::to_string(p) + " (" + std::to_string(pairs[p].first) + ", " +
                              std::to_string(pairs[p].second) + ") names a shape outside [0, " +
                              std::to_string(num_shapes) + ")");
  if (pairs.empty()) return;
  const int threads = resolve_threads(options.threads);
  const int jobs = std::min<int>(many.jobs > 0 ? many.jobs : threads, static_cast<int>(pairs.size()));
  PipelineOptions pair_options = options;
  pair_options.threads = std::max(1, threads / jobs);
  if (jobs > 1) pair_options.progress = nullptr;  // not called from several threads at once
  if (many.cancel && many.cancel_running) {
    pair_options.progress = [inner = pair_options.progress, cancel = many.cancel](const std::string& line) {
      if (cancel->load()) throw PairCancelled();
      if (inner) inner(line);
    };
  }
  ShapeStore store(num_shapes, pairs, prepare);
  std::mutex done_mutex;
  parallel_for_each(static_cast<int>(pairs.size()), jobs, [&](int p) {
    const auto t0 = std::chrono::steady_clock::now();
    PairOutcome out;
    out.pair = p;
    const int s = pairs[p].first, d = pairs[p].second;
    if (many.cancel && many.cancel->load()) {
      out.error = PairError::Cancelled;
      out.message = "cancelled";
    } else {
      run_guarded(out, [&] {
        const std::shared_ptr<const PreparedShape> src = store.acquire(s);
        const std::shared_ptr<const PreparedShape> dst = store.acquire(d);
        out.result = match_prepared(*src, *dst, pair_options);
      });
    }
    store.release(s);
    store.release(d);
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::lock_guard<std::mutex> lock(done_mutex);
    if (done) done(std::move(out));
  });
}

std::vector<PairOutcome> match_many(const std::vector<Mesh>& shapes, const Eigen::MatrixXi& pairs,
                                    const PipelineOptions& options, const ManyPairsOptions& many) {
  if (pairs.cols() != 2 && pairs.size() > 0)
    throw InvalidInputError("match_many: pairs must be #P by 2, got " + std::to_string(pairs.rows()) + " by " +
                            std::to_string(pairs.cols()));
  std::vector<std::pair<int, int>> list;
  for (Eigen::Index p = 0; p < pairs.rows() && pairs.size() > 0; ++p) list.emplace_back(pairs(p, 0), pairs(p, 1));
  std::vector<PairOutcome> outcomes(list.size());
  auto prepare = [&](int i) {
    return std::make_shared<const PreparedShape>(prepare_shape(shapes[i], options, "shape " + std::to_string(i)));
  };
  match_many(static_cast<int>(shapes.size()), list, prepare, options,
             [&](PairOutcome&& o) { outcomes[o.pair] = std::move(o); }, many);
  return outcomes;
}

}  // namespace spectral_corr
