#include <spectral_corr/exceptions.h>
#include <spectral_corr/map_io.h>
#include <spectral_corr/shape_cache.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <type_traits>

#ifndef SPECTRAL_CORR_VERSION
#define SPECTRAL_CORR_VERSION "unknown"
#endif

namespace spectral_corr {

namespace {

constexpr char kMagic[8] = {'S', 'C', 'S', 'H', 'A', 'P', 'E', '\n'};
constexpr std::uint32_t kByteOrder = 0x01020304u;

std::uint64_t hash_bytes(const char* data, size_t size) {
  std::uint64_t h = 0xcbf29ce484222325ull ^ size;
  const std::uint64_t prime = 0x100000001b3ull;
  size_t i = 0;
  for (; i + 8 <= size; i += 8) {
    std::uint64_t w;
    std::memcpy(&w, data + i, 8);
    h = (h ^ w) * prime;
    h ^= h >> 29;
  }
  for (; i < size; ++i) h = (h ^ static_cast<unsigned char>(data[i])) * prime;
  h ^= h >> 32;
  return h * 0x9e3779b97f4a7c15ull;
}

std::string hex64(std::uint64_t x) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(x));
  return buf;
}

/// Appends plain values, strings and Eigen matrices to a byte string.
struct Writer {
  std::string bytes;
  template <class T>
  void put(const T& x) {
    static_assert(std::is_trivially_copyable<T>::value, "plain values only");
    bytes.append(reinterpret_cast<const char*>(&x), sizeof x);
  }
  void put_string(const std::string& s) {
    put<std::uint64_t>(s.size());
    bytes += s;
  }
  template <class Derived>
  void put_matrix(const Eigen::PlainObjectBase<Derived>& m) {
    put<std::int64_t>(m.rows());
    put<std::int64_t>(m.cols());
    bytes.append(reinterpret_cast<const char*>(m.data()), sizeof(typename Derived::Scalar) * m.size());
  }
};

/// Reads back what Writer wrote; every read is bounds-checked (an IoError naming \p path).
struct Reader {
  const std::string& bytes;
  size_t pos;
  const std::string& path;
  void need(size_t n) const {
    if (n > bytes.size() - pos) throw IoError(path + ": shape cache entry is truncated");
  }
  template <class T>
  T get() {
    need(sizeof(T));
    T x;
    std::memcpy(&x, bytes.data() + pos, sizeof x);
    pos += sizeof x;
    return x;
  }
  std::string get_string() {
    const auto n = get<std::uint64_t>();
    need(n);
    std::string s = bytes.substr(pos, n);
    pos += n;
    return s;
  }
  template <class M>
  void get_matrix(M& m) {
    const auto rows = get<std::int64_t>(), cols = get<std::int64_t>();
    using Scalar = typename M::Scalar;
    if (rows < 0 || cols < 0 || (cols > 0 && rows > static_cast<std::int64_t>(bytes.size() / sizeof(Scalar)) / cols))
      throw IoError(path + ": shape cache entry has a malformed matrix (" + std::to_string(rows) + " by " +
                    std::to_string(cols) + ")");
    if ((M::RowsAtCompileTime == 1 && rows != 1) || (M::ColsAtCompileTime == 1 && cols != 1))
      throw IoError(path + ": shape cache entry has a vector of the wrong shape");
    need(static_cast<size_t>(rows * cols) * sizeof(Scalar));
    m.resize(rows, cols);
    std::memcpy(m.data(), bytes.data() + pos, static_cast<size_t>(rows * cols) * sizeof(Scalar));
    pos += static_cast<size_t>(rows * cols) * sizeof(Scalar);
  }
};

std::string payload_of(const PreparedShape& s, const std::vector<std::string>& notes) {
  Writer w;
  w.put_matrix(s.mesh.V);
  w.put_matrix(s.mesh.F);
  w.put<double>(s.unit);
  w.put_matrix(s.components.mask);
  w.put<std::int32_t>(s.components.pieces);
  w.put<std::int64_t>(s.components.largest);
  const Eigen::VectorXi base = Eigen::Map<const Eigen::VectorXi>(s.sampling.base_vertices.data(),
                                                                 static_cast<Eigen::Index>(s.sampling.base_vertices.size()));
  w.put_matrix(base);
  w.put_matrix(s.sampling.distances);
  w.put<double>(s.sampling.radius);
  w.put_matrix(s.embedding.distances);
  w.put_matrix(s.embedding.mds.points);
  w.put_matrix(s.embedding.mds.eigenvalues);
  w.put_matrix(s.normals);
  w.put_matrix(s.basis.functions);
  w.put_matrix(s.basis.values);
  w.put_matrix(s.basis.mass);
  auto as_vector = [](const std::vector<int>& v) {
    return Eigen::VectorXi(Eigen::Map<const Eigen::VectorXi>(v.data(), static_cast<Eigen::Index>(v.size())));
  };
  w.put_matrix(as_vector(s.basis.vertices));
  w.put_matrix(as_vector(s.basis.neighbour_start));
  w.put_matrix(as_vector(s.basis.neighbours));
  w.put_matrix(s.proxy.original);
  w.put_matrix(s.proxy.full_positions);
  w.put_matrix(s.proxy.owner);
  w.put_matrix(s.proxy.corners);
  w.put_matrix(s.proxy.weights);
  w.put<double>(s.proxy_seconds);
  w.put<double>(s.sampling_seconds);
  w.put<double>(s.basis_seconds);
  w.put<std::uint64_t>(notes.size());
  for (const auto& n : notes) w.put_string(n);
  return std::move(w.bytes);
}

CachedShape shape_from_payload(Reader& r) {
  CachedShape c;
  PreparedShape& s = c.shape;
  r.get_matrix(s.mesh.V);
  r.get_matrix(s.mesh.F);
  s.unit = r.get<double>();
  r.get_matrix(s.components.mask);
  s.components.pieces = r.get<std::int32_t>();
  s.components.largest = r.get<std::int64_t>();
  Eigen::VectorXi base;
  r.get_matrix(base);
  s.sampling.base_vertices.assign(base.data(), base.data() + base.size());
  r.get_matrix(s.sampling.distances);
  s.sampling.radius = r.get<double>();
  r.get_matrix(s.embedding.distances);
  r.get_matrix(s.embedding.mds.points);
  r.get_matrix(s.embedding.mds.eigenvalues);
  r.get_matrix(s.normals);
  r.get_matrix(s.basis.functions);
  r.get_matrix(s.basis.values);
  r.get_matrix(s.basis.mass);
  auto get_vector = [&r](std::vector<int>& out) {
    Eigen::VectorXi v;
    r.get_matrix(v);
    out.assign(v.data(), v.data() + v.size());
  };
  get_vector(s.basis.vertices);
  get_vector(s.basis.neighbour_start);
  get_vector(s.basis.neighbours);
  r.get_matrix(s.proxy.original);
  r.get_matrix(s.proxy.full_positions);
  r.get_matrix(s.proxy.owner);
  r.get_matrix(s.proxy.corners);
  r.get_matrix(s.proxy.weights);
  s.proxy_seconds = r.get<double>();
  s.sampling_seconds = r.get<double>();
  s.basis_seconds = r.get<double>();
  const auto num_notes = r.get<std::uint64_t>();
  for (std::uint64_t i = 0; i < num_notes; ++i) c.notes.push_back(r.get_string());
  if (r.pos != r.bytes.size()) throw IoError(r.path + ": shape cache entry has trailing bytes");
  return c;
}

/// The sizes a payload must agree on (a hash collision or a writer bug must not reach a stage).
void check_consistent(const PreparedShape& s, const std::string& path) {
  const Eigen::Index nv = s.mesh.V.rows(), n = static_cast<Eigen::Index>(s.sampling.base_vertices.size());
  bool ok = s.mesh.V.cols() == 3 && s.mesh.F.cols() == 3 && s.components.mask.size() == nv &&
            s.sampling.distances.rows() == n && s.sampling.distances.cols() == nv && s.normals.rows() == nv &&
            s.normals.cols() == 3 && (s.embedding.distances.size() == 0 || s.embedding.distances.rows() == n);
  const LaplaceBasis& b = s.basis;
  ok = ok && b.functions.rows() == static_cast<Eigen::Index>(b.vertices.size()) &&
       b.mass.size() == b.functions.rows() && b.values.size() == b.functions.cols();
  for (int v : s.sampling.base_vertices) ok = ok && v >= 0 && v < nv;
  for (int v : b.vertices) ok = ok && v >= 0 && v < nv;
  // the edge graph: #n + 1 ascending offsets from 0 to #neighbours, rows in range (or no basis)
  const auto nb = static_cast<int>(b.vertices.size());
  ok = ok && (nb == 0 ? b.neighbour_start.size() <= 1 : b.neighbour_start.size() == b.vertices.size() + 1);
  ok = ok && (b.neighbour_start.empty() ||
              (b.neighbour_start.front() == 0 && b.neighbour_start.back() == static_cast<int>(b.neighbours.size()) &&
               std::is_sorted(b.neighbour_start.begin(), b.neighbour_start.end())));
  for (int w : b.neighbours) ok = ok && w >= 0 && w < nb;
  if (s.mesh.F.size() > 0) ok = ok && s.mesh.F.minCoeff() >= 0 && s.mesh.F.maxCoeff() < nv;
  // the lift: one original vertex per proxy vertex, one owner, triangle and weights per given vertex
  const ProxyLift& p = s.proxy;
  const Eigen::Index nf = p.full_positions.rows();
  if (p.empty()) {
    ok = ok && nf == 0 && p.owner.size() == 0 && p.corners.size() == 0 && p.weights.size() == 0;
  } else {
    ok = ok && p.original.size() == nv && p.full_positions.cols() == 3 && p.owner.size() == nf &&
         p.corners.rows() == nf && p.corners.cols() == 3 && p.weights.rows() == nf && p.weights.cols() == 3;
    ok = ok && p.original.minCoeff() >= 0 && p.original.maxCoeff() < nf;
    ok = ok && (nf == 0 || (p.owner.minCoeff() >= -1 && p.owner.maxCoeff() < nv && p.corners.minCoeff() >= 0 &&
                            p.corners.maxCoeff() < nv));
  }
  if (!ok) throw IoError(path + ": shape cache entry is inconsistent (sizes or indices disagree)");
}

std::string read_whole_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open shape cache entry");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw IoError(path + ": read error");
  return bytes;
}

}  // namespace

std::uint64_t content_hash(const std::string& bytes) { return hash_bytes(bytes.data(), bytes.size()); }

std::string describe_shape_options(const PipelineOptions& o) {
  char radius[64];
  std::snprintf(radius, sizeof radius, "%.17g", o.radius_factor);
  return "geodesics=" + to_string(o.geodesics) + " samples=" + std::to_string(o.num_samples) + " radius=" + radius +
         " seed=" + std::to_string(o.seed) + " basis=" + std::to_string(detail::basis_options(o).size) +
         " proxy=" + std::to_string(o.proxy.max_vertices) + ":" + std::to_string(o.proxy.vertices);
}

std::string shape_cache_file_name(const ShapeCacheKey& key) {
  return hex64(key.mesh_hash) + "-" + hex64(content_hash(key.options)) + ".scshape";
}

std::string prepared_shape_to_bytes(const PreparedShape& shape, const ShapeCacheKey& key,
                                    const std::vector<std::string>& notes) {
  const std::string payload = payload_of(shape, notes);
  Writer w;
  w.bytes.append(kMagic, sizeof kMagic);
  w.put<std::uint32_t>(kByteOrder);
  w.put<std::uint32_t>(shape_cache_format);
  w.put_string(SPECTRAL_CORR_VERSION);
  w.put<std::uint64_t>(key.mesh_hash);
  w.put_string(key.options);
  w.put<std::uint64_t>(payload.size());
  w.put<std::uint64_t>(content_hash(payload));
  w.bytes += payload;
  return std::move(w.bytes);
}

CachedShape prepared_shape_from_bytes(const std::string& bytes, const ShapeCacheKey& key, const std::string& path) {
  Reader r{bytes, 0, path};
  r.need(sizeof kMagic);
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) throw IoError(path + ": not a shape cache entry");
  r.pos = sizeof kMagic;
  if (r.get<std::uint32_t>() != kByteOrder) throw IoError(path + ": shape cache entry of another byte order");
  const auto format = r.get<std::uint32_t>();
  if (format != shape_cache_format)
    throw IoError(path + ": shape cache format " + std::to_string(format) + ", this build reads " +
                  std::to_string(shape_cache_format));
  const std::string version = r.get_string();
  if (version != SPECTRAL_CORR_VERSION)
    throw IoError(path + ": shape cache entry of spectral_corr " + version + ", this is " SPECTRAL_CORR_VERSION);
  if (r.get<std::uint64_t>() != key.mesh_hash) throw IoError(path + ": shape cache entry of another mesh file content");
  const std::string options = r.get_string();
  if (options != key.options)
    throw IoError(path + ": shape cache entry made with other options (" + options + ", now " + key.options + ")");
  const auto size = r.get<std::uint64_t>();
  const auto hash = r.get<std::uint64_t>();
  if (size != bytes.size() - r.pos)
    throw IoError(path + ": shape cache entry is truncated or has extra bytes (payload " +
                  std::to_string(bytes.size() - r.pos) + " bytes, header says " + std::to_string(size) + ")");
  if (hash_bytes(bytes.data() + r.pos, bytes.size() - r.pos) != hash) throw IoError(path + ": shape cache entry is corrupt (payload hash)");
  CachedShape c = shape_from_payload(r);
  check_consistent(c.shape, path);
  return c;
}

void save_prepared_shape(const std::string& path, const PreparedShape& shape, const ShapeCacheKey& key,
                         const std::vector<std::string>& notes) {
  write_file_atomically(path, prepared_shape_to_bytes(shape, key, notes));
}

CachedShape load_prepared_shape(const std::string& path, const ShapeCacheKey& key) {
  return prepared_shape_from_bytes(read_whole_file(path), key, path);
}

}  // namespace spectral_corr
