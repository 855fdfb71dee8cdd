// Tests of the shared helpers in include/spectral_corr/core/.
#include <spectral_corr/core/k_smallest.h>
#include <spectral_corr/core/parallel.h>
#include <spectral_corr/core/union_find.h>

#include <catch2/catch.hpp>

#include <atomic>
#include <stdexcept>
#include <vector>

using namespace spectral_corr;

TEST_CASE("k_smallest: ascending keys, equal keys by index, k clamped", "[core]") {
  const std::vector<double> key = {3.0, 1.0, 2.0, 1.0, 0.5, 2.0};
  const auto first = k_smallest(6, 4, [&](int i) { return key[static_cast<size_t>(i)]; });
  CHECK(first == std::vector<int>{4, 1, 3, 2});
  const auto all = k_smallest(6, 99, [&](int i) { return key[static_cast<size_t>(i)]; });
  CHECK(all == std::vector<int>{4, 1, 3, 2, 5, 0});
  CHECK(k_smallest(6, 0, [&](int i) { return key[static_cast<size_t>(i)]; }).empty());
  // the largest, by negated keys: ties still by index
  const auto largest = k_smallest(6, 3, [&](int i) { return -key[static_cast<size_t>(i)]; });
  CHECK(largest == std::vector<int>{0, 2, 5});
}

TEST_CASE("parallel_for covers every index once, on any thread count", "[core]") {
  for (int threads : {0, 1, 2, 3, 7}) {
    for (int n : {0, 1, 5, 100}) {
      std::vector<std::atomic<int>> hits(static_cast<size_t>(n));
      for (auto& h : hits) h = 0;
      parallel_for(n, threads, [&](int begin, int end) {
        for (int i = begin; i < end; ++i) ++hits[static_cast<size_t>(i)];
      });
      for (auto& h : hits) CHECK(h == 1);
    }
  }
}

TEST_CASE("parallel_for and parallel_invoke join every thread, then rethrow", "[core]") {
  std::atomic<int> finished{0};
  CHECK_THROWS_AS(parallel_for(8, 4,
                               [&](int begin, int) {
                                 if (begin == 0) throw std::runtime_error("chunk 0");
                                 ++finished;
                               }),
                  std::runtime_error);
  CHECK(finished == 3);  // the other chunks ran to the end
  bool second_ran = false;
  CHECK_THROWS_WITH(parallel_invoke(
                        true, [] { throw std::runtime_error("first"); }, [&] { second_ran = true; }),
                    "first");
  CHECK(second_ran);
  CHECK_THROWS_WITH(parallel_invoke(
                        true, [] {}, [] { throw std::runtime_error("second"); }),
                    "second");
  CHECK(resolve_threads(3) == 3);
  CHECK(resolve_threads(0) >= 1);
}

TEST_CASE("UnionFind: roots are the smallest element of each set", "[core]") {
  UnionFind sets(6);
  CHECK(sets.unite(4, 2));
  CHECK(sets.unite(5, 4));
  CHECK_FALSE(sets.unite(2, 5));
  CHECK(sets.unite(3, 1));
  CHECK(sets.find(5) == 2);
  CHECK(sets.find(4) == 2);
  CHECK(sets.find(3) == 1);
  CHECK(sets.find(0) == 0);
  CHECK(sets.size() == 6);
}
