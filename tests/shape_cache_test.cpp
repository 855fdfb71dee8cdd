// shape_cache.h: a prepared shape written and read back matches as before; a corrupt, truncated
// or stale entry is an IoError saying why (never a wrong shape).
#include <spectral_corr/map_io.h>
#include <spectral_corr/pipeline.h>
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/shape_cache.h>

#include <catch2/catch.hpp>

#include "test_files.h"

#include <string>

using namespace spectral_corr;

namespace {
PipelineOptions small_options() {
  PipelineOptions o;
  o.num_samples = 50;
  o.threads = 2;
  return o;
}

ShapeCacheKey key_for(const std::string& content, const PipelineOptions& o) {
  return {content_hash(content), describe_shape_options(o)};
}
}  // namespace

TEST_CASE("content_hash: equal bytes give equal hashes, one changed byte another hash", "[shape_cache]") {
  const std::string a(1000, 'x');
  std::string b = a;
  CHECK(content_hash(a) == content_hash(b));
  for (size_t i : {size_t(0), size_t(7), size_t(500), size_t(999)}) {
    b = a;
    b[i] = 'y';
    CHECK(content_hash(a) != content_hash(b));
  }
  CHECK(content_hash(a) != content_hash(a.substr(1)));
  CHECK(content_hash("") != content_hash(std::string(1, '\0')));
}

TEST_CASE("describe_shape_options names exactly the options of the per-shape work", "[shape_cache]") {
  PipelineOptions o;
  const std::string base = describe_shape_options(o);
  PipelineOptions p = o;
  p.candidates.k = 9;  // per pair only
  p.refinement.iterations = 3;
  p.threads = 1;
  p.zoomout.initial_size = 10;  // the basis size is the final one
  p.zoomout.step = 2;
  CHECK(describe_shape_options(p) == base);
  for (int field = 0; field < 7; ++field) {
    p = o;
    if (field == 0) p.num_samples = 123;
    if (field == 1) p.radius_factor = 0.05;
    if (field == 2) p.seed = 3;
    if (field == 3) p.geodesics = GeodesicMethod::Exact;
    if (field == 4) p.zoomout.final_size = 200;  // above the verification's residual size: a larger basis
    if (field == 5) p.proxy.max_vertices = 0;
    if (field == 6) p.proxy.vertices = 3000;
    CHECK(describe_shape_options(p) != base);
  }
}

TEST_CASE("a prepared shape read back from the cache gives the same map", "[shape_cache]") {
  sc_test::TempDir dir("sc_shape_cache");
  const PipelineOptions o = small_options();
  const Mesh a = procedural::articulated_blob(3, 0.3, -0.2), b = procedural::articulated_blob(3, -0.5, 0.4);
  const PreparedShape A = prepare_shape(a, o), B = prepare_shape(b, o);
  const ShapeCacheKey ka = key_for("mesh a", o), kb = key_for("mesh b", o);
  CHECK(shape_cache_file_name(ka) != shape_cache_file_name(kb));
  save_prepared_shape(dir / "a", A, ka, {"a note"});
  save_prepared_shape(dir / "b", B, kb);
  CachedShape ca = load_prepared_shape(dir / "a", ka);
  CachedShape cb = load_prepared_shape(dir / "b", kb);
  CHECK(ca.notes == std::vector<std::string>{"a note"});
  CHECK(cb.notes.empty());
  CHECK_FALSE(ca.shape.solver);  // not stored: built again when needed
  CHECK((ca.shape.sampling.distances.array() == A.sampling.distances.array()).all());
  CHECK(ca.shape.sampling.base_vertices == A.sampling.base_vertices);
  REQUIRE(A.basis.functions.cols() == detail::basis_options(o).size);
  CHECK((ca.shape.basis.functions.array() == A.basis.functions.array()).all());
  CHECK((ca.shape.basis.values.array() == A.basis.values.array()).all());
  CHECK(ca.shape.basis.vertices == A.basis.vertices);
  REQUIRE(A.basis.neighbour_start.size() == A.basis.vertices.size() + 1);
  CHECK(ca.shape.basis.neighbour_start == A.basis.neighbour_start);
  CHECK(ca.shape.basis.neighbours == A.basis.neighbours);
  cb.shape.solver = std::make_shared<const GeodesicSolver>(cb.shape.mesh, o.geodesics);
  const MatchResult direct = match_prepared(A, B, o), cached = match_prepared(ca.shape, cb.shape, o);
  CHECK((direct.map.array() == cached.map.array()).all());
  CHECK(direct.base_dst == cached.base_dst);
  CHECK(direct.warnings == cached.warnings);
  // the same entry through bytes in memory (what the Python package pickles)
  const std::string bytes = prepared_shape_to_bytes(A, ka, {"a note"});
  CHECK(bytes == sc_test::read_file(dir / "a"));
  const CachedShape from_bytes = prepared_shape_from_bytes(bytes, ka, "pickled");
  CHECK((from_bytes.shape.basis.functions.array() == A.basis.functions.array()).all());
  CHECK(from_bytes.notes == ca.notes);
  CHECK_THROWS_WITH(prepared_shape_from_bytes(bytes.substr(0, bytes.size() - 1), ka, "pickled"),
                    Catch::Contains("pickled: shape cache entry is truncated"));
  CHECK_THROWS_WITH(prepared_shape_from_bytes(bytes, kb, "pickled"), Catch::Contains("another mesh"));
}

TEST_CASE("a shape matched through a proxy keeps its lift in the cache", "[shape_cache][proxy]") {
  sc_test::TempDir dir("sc_shape_cache");
  PipelineOptions o = small_options();
  o.proxy.max_vertices = 500;  // the 642-vertex blobs go through 400-vertex proxies
  o.proxy.vertices = 400;
  const PreparedShape A = prepare_shape(procedural::articulated_blob(3, 0.3, -0.2), o);
  const PreparedShape B = prepare_shape(procedural::articulated_blob(3, -0.5, 0.4), o);
  REQUIRE_FALSE(A.proxy.empty());
  CHECK(A.mesh.V.rows() < 450);
  const ShapeCacheKey ka = key_for("mesh a", o), kb = key_for("mesh b", o);
  save_prepared_shape(dir / "a", A, ka);
  save_prepared_shape(dir / "b", B, kb);
  CachedShape ca = load_prepared_shape(dir / "a", ka), cb = load_prepared_shape(dir / "b", kb);
  CHECK(ca.shape.proxy.original == A.proxy.original);
  CHECK(ca.shape.proxy.owner == A.proxy.owner);
  CHECK(ca.shape.proxy.corners == A.proxy.corners);
  CHECK((ca.shape.proxy.weights.array() == A.proxy.weights.array()).all());
  CHECK((ca.shape.proxy.full_positions.array() == A.proxy.full_positions.array()).all());
  cb.shape.solver = std::make_shared<const GeodesicSolver>(cb.shape.mesh, o.geodesics);
  const MatchResult direct = match_prepared(A, B, o), cached = match_prepared(ca.shape, cb.shape, o);
  REQUIRE(direct.map.size() == 642);
  CHECK(direct.map == cached.map);
  // a lift that disagrees with the proxy's size is caught on load
  PreparedShape bad = A;
  bad.proxy.original.conservativeResize(bad.proxy.original.size() - 1);
  save_prepared_shape(dir / "bad", bad, ka);
  CHECK_THROWS_WITH(load_prepared_shape(dir / "bad", ka), Catch::Contains("inconsistent"));
}

TEST_CASE("a corrupt, truncated or stale cache entry is rejected, saying why", "[shape_cache]") {
  sc_test::TempDir dir("sc_shape_cache");
  const PipelineOptions o = small_options();
  const PreparedShape A = prepare_shape(procedural::articulated_blob(3, 0.3, -0.2), o);
  const ShapeCacheKey key = key_for("mesh a", o);
  const std::string path = dir / "a.scshape";
  save_prepared_shape(path, A, key);
  const std::string good = sc_test::read_file(path);
  REQUIRE(good.size() > 10000);
  CHECK_NOTHROW(load_prepared_shape(path, key));

  auto rejected = [&](const std::string& bytes, const ShapeCacheKey& k, const std::string& why) {
    sc_test::write_file(path, bytes);
    CHECK_THROWS_AS(load_prepared_shape(path, k), IoError);
    CHECK_THROWS_WITH(load_prepared_shape(path, k), Catch::Contains(why));
  };
  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x10;  // one bit in the distance rows
  rejected(flipped, key, "corrupt");
  rejected(good.substr(0, good.size() - 100), key, "truncated");
  rejected(good.substr(0, 20), key, "truncated");
  rejected(good + "x", key, "extra bytes");
  rejected("not a cache file at all", key, "not a shape cache entry");
  rejected("", key, "truncated");
  // stale: another mesh content or other per-shape options than the entry was made for
  rejected(good, key_for("mesh b", o), "another mesh");
  PipelineOptions other = o;
  other.num_samples = 51;
  rejected(good, key_for("mesh a", other), "other options");
  std::string old_format = good;
  old_format[12] = static_cast<char>(shape_cache_format + 1);  // the u32 after magic and byte-order marker
  rejected(old_format, key, "format");
  CHECK_THROWS_WITH(load_prepared_shape(dir / "missing", key), Catch::Contains("cannot open"));
}
