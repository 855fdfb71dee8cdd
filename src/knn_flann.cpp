// FLANN is used only in this translation unit.
#include <spectral_corr/core/k_smallest.h>
#include <spectral_corr/core/parallel.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/knn.h>

#include <flann/flann.hpp>

#include <algorithm>
#include <string>
#include <vector>

namespace spectral_corr {

struct KnnIndex::Impl {
  // FLANN wants row-major contiguous storage that outlives the index.
  std::vector<double> storage;
  Eigen::Index rows = 0, cols = 0;
  std::unique_ptr<flann::Index<flann::L2<double>>> tree;  // null: linear scan
  Eigen::MatrixXd points;                                  // column-major copy for the scan
};

KnnIndex::KnnIndex(const Eigen::MatrixXd& points, const KnnIndexOptions& options) : impl_(std::make_unique<Impl>()) {
  if (points.rows() == 0 || points.cols() == 0)
    throw InvalidInputError("KnnIndex: empty point set (" + std::to_string(points.rows()) + " by " +
                            std::to_string(points.cols()) + ")");
  if (!points.allFinite()) throw InvalidInputError("KnnIndex: point set has non-finite coordinates");
  impl_->rows = points.rows();
  impl_->cols = points.cols();
  if (points.cols() <= options.max_tree_dimension) {
    impl_->storage.resize(static_cast<size_t>(points.size()));
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        impl_->storage.data(), points.rows(), points.cols()) = points;
    flann::Matrix<double> data(impl_->storage.data(), static_cast<size_t>(points.rows()),
                               static_cast<size_t>(points.cols()));
    impl_->tree = std::make_unique<flann::Index<flann::L2<double>>>(
        data, flann::KDTreeSingleIndexParams(12));
    impl_->tree->buildIndex();
  } else {
    impl_->points = points;
  }
}

KnnIndex::~KnnIndex() = default;
KnnIndex::KnnIndex(KnnIndex&&) noexcept = default;
KnnIndex& KnnIndex::operator=(KnnIndex&&) noexcept = default;
Eigen::Index KnnIndex::size() const { return impl_->rows; }
Eigen::Index KnnIndex::dimension() const { return impl_->cols; }

namespace {
// Sort each row's neighbours by (distance, index) so equal distances come out in a fixed order.
void sort_rows(KnnResult& r) {
  const Eigen::Index k = r.indices.cols();
  std::vector<std::pair<double, int>> row(static_cast<size_t>(k));
  for (Eigen::Index q = 0; q < r.indices.rows(); ++q) {
    for (Eigen::Index j = 0; j < k; ++j) row[j] = {r.squared_dist(q, j), r.indices(q, j)};
    std::sort(row.begin(), row.end());
    for (Eigen::Index j = 0; j < k; ++j) {
      r.squared_dist(q, j) = row[j].first;
      r.indices(q, j) = row[j].second;
    }
  }
}
}  // namespace

KnnResult KnnIndex::query(const Eigen::MatrixXd& queries, int k, int threads) const {
  if (queries.cols() != impl_->cols)
    throw InvalidInputError("KnnIndex::query: queries have dimension " + std::to_string(queries.cols()) +
                            ", index has " + std::to_string(impl_->cols));
  if (k < 1) throw InvalidInputError("KnnIndex::query: k must be >= 1, got " + std::to_string(k));
  if (!queries.allFinite()) throw InvalidInputError("KnnIndex::query: non-finite query coordinates");
  k = static_cast<int>(std::min<Eigen::Index>(k, impl_->rows));
  const Eigen::Index nq = queries.rows();
  KnnResult result;
  result.indices.resize(nq, k);
  result.squared_dist.resize(nq, k);
  if (nq == 0) return result;
  threads = resolve_threads(threads);

  if (impl_->tree) {
    std::vector<double> q(static_cast<size_t>(queries.size()));
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        q.data(), nq, queries.cols()) = queries;
    std::vector<int> idx(static_cast<size_t>(nq * k));
    std::vector<double> dist(static_cast<size_t>(nq * k));
    flann::Matrix<double> qm(q.data(), static_cast<size_t>(nq), static_cast<size_t>(queries.cols()));
    flann::Matrix<int> im(idx.data(), static_cast<size_t>(nq), static_cast<size_t>(k));
    flann::Matrix<double> dm(dist.data(), static_cast<size_t>(nq), static_cast<size_t>(k));
    flann::SearchParams params(flann::FLANN_CHECKS_UNLIMITED);
    params.cores = threads;
    params.sorted = true;
    impl_->tree->knnSearch(qm, im, dm, static_cast<size_t>(k), params);
    for (Eigen::Index i = 0; i < nq; ++i)
      for (int j = 0; j < k; ++j) {
        result.indices(i, j) = idx[static_cast<size_t>(i * k + j)];
        result.squared_dist(i, j) = dist[static_cast<size_t>(i * k + j)];
      }
  } else {
    // Linear scan: |q - p|^2 = |q|^2 - 2 q.p + |p|^2 in blocks of queries (one GEMM per block).
    const Eigen::MatrixXd& P = impl_->points;
    const Eigen::VectorXd pn = P.rowwise().squaredNorm();
    auto run = [&](Eigen::Index begin, Eigen::Index end) {
      const Eigen::Index block = 256;
      std::vector<int> order;  // k_smallest's buffer, reused per query
      for (Eigen::Index b = begin; b < end; b += block) {
        const Eigen::Index nb = std::min(block, end - b);
        Eigen::MatrixXd d2 = -2.0 * P * queries.middleRows(b, nb).transpose();  // #P by nb
        d2.colwise() += pn;
        for (Eigen::Index c = 0; c < nb; ++c) {
          const double qn = queries.row(b + c).squaredNorm();
          k_smallest(static_cast<int>(P.rows()), k, [&](int x) { return d2(x, c); }, order);
          for (int j = 0; j < k; ++j) {
            result.indices(b + c, j) = order[static_cast<size_t>(j)];
            result.squared_dist(b + c, j) = std::max(0.0, d2(order[static_cast<size_t>(j)], c) + qn);
          }
        }
      }
    };
    parallel_for(nq, threads, run);
  }
  sort_rows(result);
  return result;
}

}  // namespace spectral_corr
