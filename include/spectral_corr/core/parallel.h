#pragma once
/// \file core/parallel.h
/// \brief The one way the library runs work on several threads: a thread count resolved in one
/// place, a parallel-for over contiguous index ranges and a two-job parallel invoke. Both always
/// join every thread they started and then rethrow the first exception (a std::thread left
/// joinable, or an exception escaping one, would terminate the process).

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace spectral_corr {

/// Worker threads for a requested count: 0 (or less) means every hardware thread, at least 1.
inline int resolve_threads(int requested) {
  if (requested > 0) return requested;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

/// \brief Call `body(begin, end)` on `threads` contiguous chunks of [0, n): chunk t is
/// [n t / T, n (t + 1) / T) with T = min(threads, n). Chunk 0 runs on the calling thread.
/// \param threads  as resolve_threads (0 = all cores)
/// \throw the first exception thrown by any chunk, after every thread has been joined
template <class Index, class Body>
void parallel_for(Index n, int threads, Body&& body) {
  if (n <= 0) return;
  const Index num_chunks = std::max<Index>(1, std::min<Index>(static_cast<Index>(resolve_threads(threads)), n));
  if (num_chunks == 1) {
    body(Index(0), n);
    return;
  }
  std::exception_ptr first_error;
  std::mutex error_mutex;
  auto run_chunk = [&](Index t) {
    try {
      body(n * t / num_chunks, n * (t + 1) / num_chunks);
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!first_error) first_error = std::current_exception();
    }
  };
  std::vector<std::thread> workers;
  workers.reserve(static_cast<size_t>(num_chunks - 1));
  for (Index t = 1; t < num_chunks; ++t) workers.emplace_back(run_chunk, t);
  run_chunk(Index(0));
  for (auto& w : workers) w.join();
  if (first_error) std::rethrow_exception(first_error);
}

/// \brief Call `job(i)` for every i in [0, n) on up to `threads` threads, each thread taking the
/// next unstarted index (dynamic scheduling: for a few jobs of uneven cost, such as the
/// hypotheses of the assignment). Results must not depend on which thread ran a job.
/// \throw the first exception thrown by a job, after every thread has been joined; jobs not yet
///        started when a job throws are skipped
template <class Job>
void parallel_for_each(int n, int threads, Job&& job) {
  if (n <= 0) return;
  std::atomic<int> next{0};
  std::atomic<bool> failed{false};
  parallel_for(std::min(n, resolve_threads(threads)), threads, [&](int, int) {
    for (int i = next++; i < n && !failed; i = next++) {
      try {
        job(i);
      } catch (...) {
        failed = true;
        throw;
      }
    }
  });
}

/// \brief Run two independent jobs, side by side when `parallel` (else one after the other).
/// \throw the first job's exception, else the second's, after both have finished
template <class First, class Second>
void parallel_invoke(bool parallel, First&& first, Second&& second) {
  if (!parallel) {
    first();
    second();
    return;
  }
  std::exception_ptr second_error;
  std::thread worker([&] {
    try {
      second();
    } catch (...) {
      second_error = std::current_exception();
    }
  });
  std::exception_ptr first_error;
  try {
    first();
  } catch (...) {
    first_error = std::current_exception();
  }
  worker.join();
  if (first_error) std::rethrow_exception(first_error);
  if (second_error) std::rethrow_exception(second_error);
}

}  // namespace spectral_corr
