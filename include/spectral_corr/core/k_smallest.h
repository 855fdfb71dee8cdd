#pragma once
/// \file core/k_smallest.h
/// \brief The one "k smallest, ties broken by index" selection of the library. Every stage that
/// picks nearest anchors, best candidates or nearest neighbours goes through it, so they all use
/// the same total order (key, then index) and the results never depend on the sort algorithm.

#include <algorithm>
#include <numeric>
#include <vector>

namespace spectral_corr {

/// \brief Order the indices 0..n-1 so that the first min(k, n) are the k with the smallest
/// `key(i)`, ascending, equal keys by ascending index (the rest in unspecified order).
/// \param n      number of indices
/// \param k      how many to select; clamped to [0, n]
/// \param key    `double key(int i)` (pass the negated value to select the largest)
/// \param[out] order  resized to n; reused between calls to avoid allocations in hot loops
template <class Key>
void k_smallest(int n, int k, Key&& key, std::vector<int>& order) {
  order.resize(static_cast<size_t>(std::max(0, n)));
  std::iota(order.begin(), order.end(), 0);
  k = std::max(0, std::min(k, n));
  auto less = [&](int x, int y) {
    const auto kx = key(x), ky = key(y);
    return kx < ky || (kx == ky && x < y);
  };
  // a full sort is faster than a heap-based partial sort of everything; same (total) order
  if (k >= n)
    std::sort(order.begin(), order.end(), less);
  else
    std::partial_sort(order.begin(), order.begin() + k, order.end(), less);
}

/// \brief The indices of the min(k, n) smallest keys, ascending (ties by index).
template <class Key>
std::vector<int> k_smallest(int n, int k, Key&& key) {
  std::vector<int> order;
  k_smallest(n, k, key, order);
  order.resize(static_cast<size_t>(std::max(0, std::min(k, n))));
  return order;
}

}  // namespace spectral_corr
