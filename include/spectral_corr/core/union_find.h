#pragma once
/// \file core/union_find.h
/// \brief Disjoint sets over 0..n-1 with path halving; the root of a set is its smallest element,
/// so component labels do not depend on the order in which elements are joined.

#include <algorithm>
#include <numeric>
#include <vector>

namespace spectral_corr {

class UnionFind {
 public:
  explicit UnionFind(int n) : parent_(static_cast<size_t>(std::max(0, n))) {
    std::iota(parent_.begin(), parent_.end(), 0);
  }
  /// Root (smallest element) of x's set.
  int find(int x) {
    while (parent_[static_cast<size_t>(x)] != x) {
      parent_[static_cast<size_t>(x)] = parent_[static_cast<size_t>(parent_[static_cast<size_t>(x)])];
      x = parent_[static_cast<size_t>(x)];
    }
    return x;
  }
  /// Join the sets of a and b; returns false if they were already one.
  bool unite(int a, int b) {
    const int ra = find(a), rb = find(b);
    if (ra == rb) return false;
    parent_[static_cast<size_t>(std::max(ra, rb))] = std::min(ra, rb);
    return true;
  }
  int size() const { return static_cast<int>(parent_.size()); }

 private:
  std::vector<int> parent_;
};

}  // namespace spectral_corr
