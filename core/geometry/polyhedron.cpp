#include "core/geometry/polyhedron.hpp"

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "core/common/error.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Half-edge h of triangle h / 3 runs from corner h % 3 to the next corner.
int halfEdgeFrom(const std::vector<Eigen::Vector3i>& tris, int h) { return tris[h / 3][h % 3]; }
int halfEdgeTo(const std::vector<Eigen::Vector3i>& tris, int h) {
  return tris[h / 3][(h % 3 + 1) % 3];
}

std::string formatVector(const Eigen::Vector3d& v) {
  return "(" + std::to_string(v.x()) + ", " + std::to_string(v.y()) + ", " + std::to_string(v.z()) +
         ")";
}

// Unit vectors u, v with (u, v, n) right-handed, so that counter-clockwise in (u, v) is
// counter-clockwise about n.
std::pair<Eigen::Vector3d, Eigen::Vector3d> planeBasis(const Eigen::Vector3d& n) {
  Eigen::Vector3d helper =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  Eigen::Vector3d u = n.cross(helper).normalized();
  Eigen::Vector3d v = n.cross(u);
  return {u, v};
}

// Distance of b from the line through a and c, and whether b lies between them.
bool isCollinearBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                        const Eigen::Vector3d& c, double tolerance) {
  const Eigen::Vector3d ac = c - a;
  const double len = ac.norm();
  if (len <= tolerance) return false;
  const double distance = ac.cross(b - a).norm() / len;
  return distance <= tolerance && (b - a).dot(c - b) > 0.0;
}

// Small integer items filed under a vertex index: sorted once, then looked up by binary
// search (cheaper than a hash map for the few dozen items of one face or face pair).
class VertexBuckets {
 public:
  struct Range {
    const std::pair<int, int>* first;
    const std::pair<int, int>* last;
    [[nodiscard]] std::size_t size() const { return static_cast<std::size_t>(last - first); }
    [[nodiscard]] int front() const { return first->second; }
    struct Iterator {
      const std::pair<int, int>* p;
      int operator*() const { return p->second; }
      Iterator& operator++() {
        ++p;
        return *this;
      }
      bool operator!=(const Iterator& o) const { return p != o.p; }
    };
    [[nodiscard]] Iterator begin() const { return {first}; }
    [[nodiscard]] Iterator end() const { return {last}; }
  };
  void add(int vertex, int item) { entries_.emplace_back(vertex, item); }
  void sort() { std::sort(entries_.begin(), entries_.end()); }
  [[nodiscard]] Range range(int vertex) const {
    const auto lo =
        std::lower_bound(entries_.begin(), entries_.end(), std::make_pair(vertex, INT_MIN));
    const auto hi = std::lower_bound(lo, entries_.end(), std::make_pair(vertex + 1, INT_MIN));
    return {entries_.data() + (lo - entries_.begin()), entries_.data() + (hi - entries_.begin())};
  }

 private:
  std::vector<std::pair<int, int>> entries_;
};

// Welds vertices closer than `tolerance`. Exact duplicates (most of them, in STL files) are
// merged first by sorting; the remaining distinct points go through a hash grid of cell size
// `tolerance`, each merged into the first earlier point within reach, so the result does not
// depend on hash order.
std::vector<int> weldVertices(const std::vector<Eigen::Vector3d>& vertices,
                              const std::vector<char>& used, double tolerance) {
  const int n = static_cast<int>(vertices.size());
  std::vector<int> representative(n, -1);
  std::vector<int> order;
  order.reserve(n);
  for (int i = 0; i < n; ++i) {
    if (used[i]) order.push_back(i);
  }
  auto lexicographic = [&](int x, int y) {
    const Eigen::Vector3d &p = vertices[x], &q = vertices[y];
    if (p.x() != q.x()) return p.x() < q.x();
    if (p.y() != q.y()) return p.y() < q.y();
    if (p.z() != q.z()) return p.z() < q.z();
    return x < y;
  };
  std::sort(order.begin(), order.end(), lexicographic);
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j < order.size() && vertices[order[j]] == vertices[order[i]]) {
      representative[order[j]] = order[i];  // order[i] is the lowest index of the group
      ++j;
    }
    i = j;
  }
  if (tolerance <= 0.0) return representative;

  struct CellHash {
    std::size_t operator()(const std::array<std::int64_t, 3>& c) const {
      std::uint64_t h = static_cast<std::uint64_t>(c[0]) * 73856093ULL;
      h ^= static_cast<std::uint64_t>(c[1]) * 19349663ULL;
      h ^= static_cast<std::uint64_t>(c[2]) * 83492791ULL;
      return static_cast<std::size_t>(h);
    }
  };
  // Cell -> most recent point in it; next_in_cell chains the earlier ones.
  std::unordered_map<std::array<std::int64_t, 3>, int, CellHash> grid;
  grid.reserve(order.size());
  std::vector<int> next_in_cell(n, -1);
  const double tol2 = tolerance * tolerance;
  for (int i = 0; i < n; ++i) {
    if (!used[i] || representative[i] != i) continue;  // only the distinct points
    const Eigen::Vector3d& p = vertices[i];
    const std::array<std::int64_t, 3> cell = {
        static_cast<std::int64_t>(std::floor(p.x() / tolerance)),
        static_cast<std::int64_t>(std::floor(p.y() / tolerance)),
        static_cast<std::int64_t>(std::floor(p.z() / tolerance))};
    int found = -1;
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = grid.find({cell[0] + dx, cell[1] + dy, cell[2] + dz});
          if (it == grid.end()) continue;
          for (int j = it->second; j >= 0; j = next_in_cell[j]) {
            if ((vertices[j] - p).squaredNorm() <= tol2 && (found < 0 || j < found)) found = j;
          }
        }
      }
    }
    if (found >= 0) {
      representative[i] = found;
    } else {
      auto [it, inserted] = grid.emplace(cell, i);
      if (!inserted) {
        next_in_cell[i] = it->second;
        it->second = i;
      }
    }
  }
  // Exact duplicates follow their group's point wherever it went.
  for (int i = 0; i < n; ++i) {
    if (used[i] && representative[i] != i) representative[i] = representative[representative[i]];
  }
  return representative;
}

}  // namespace

Polyhedron Polyhedron::fromTriangles(const std::vector<Eigen::Vector3d>& vertices,
                                     const std::vector<Eigen::Vector3i>& triangles,
                                     const std::string& source) {
  const int n = static_cast<int>(vertices.size());
  std::vector<char> used(vertices.size(), 0);
  Eigen::AlignedBox3d box;
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int v = triangles[t][k];
      if (v < 0 || v >= n) {
        throw InputError(source, "triangles",
                         "triangle " + std::to_string(t) + " refers to vertex " +
                             std::to_string(v) + " but there are " + std::to_string(n) +
                             " vertices");
      }
      if (!vertices[v].allFinite()) {
        throw InputError(
            source, "vertices",
            "vertex " + std::to_string(v) + " is not finite " + formatVector(vertices[v]));
      }
      used[v] = 1;
      box.extend(vertices[v]);
    }
  }
  const double diagonal = box.isEmpty() ? 0.0 : box.diagonal().norm();
  const std::vector<int> representative = weldVertices(vertices, used, kWeldDistanceRel * diagonal);

  // Keep welded vertices in their original order so that indices stay predictable.
  std::vector<int> new_index(vertices.size(), -1);
  std::vector<Eigen::Vector3i> kept;
  kept.reserve(triangles.size());
  for (const Eigen::Vector3i& tri : triangles) {
    const Eigen::Vector3i w(representative[tri[0]], representative[tri[1]], representative[tri[2]]);
    if (w[0] == w[1] || w[1] == w[2] || w[2] == w[0]) continue;  // collapsed by welding
    kept.push_back(w);
  }
  std::vector<char> referenced(vertices.size(), 0);
  for (const Eigen::Vector3i& tri : kept) {
    for (int k = 0; k < 3; ++k) referenced[tri[k]] = 1;
  }
  Polyhedron poly;
  poly.source_ = source;
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    if (!referenced[i]) continue;
    new_index[i] = static_cast<int>(poly.vertices_.size());
    poly.vertices_.push_back(vertices[i]);
  }
  poly.triangles_.reserve(kept.size());
  for (const Eigen::Vector3i& tri : kept) {
    poly.triangles_.emplace_back(new_index[tri[0]], new_index[tri[1]], new_index[tri[2]]);
  }
  poly.build();
  return poly;
}

Polyhedron Polyhedron::transformed(const Pose& pose) const {
  Polyhedron out;
  out.source_ = source_;
  out.vertices_.reserve(vertices_.size());
  for (const Eigen::Vector3d& v : vertices_) out.vertices_.push_back(pose * v);
  out.triangles_ = triangles_;
  out.build();
  return out;
}

namespace {

// Whether triangles (a0, a1, a2) and (b0, b1, b2) overlap by more than `eps` along every
// separating-axis candidate: both normals, the nine cross products of their edges and, for
// (nearly) coplanar ones, the in-plane normals of every edge. Triangles that only touch are
// separated by a zero gap on one of these axes (the faces of their Minkowski difference).
bool trianglesCross(const Eigen::Vector3d* a, const Eigen::Vector3d* b, double eps) {
  const auto separates = [&](const Eigen::Vector3d& axis) {
    const double n = axis.norm();
    if (n < 1e-14) return false;  // degenerate axis: tells nothing
    const Eigen::Vector3d u = axis / n;
    double a_lo = u.dot(a[0]), a_hi = a_lo, b_lo = u.dot(b[0]), b_hi = b_lo;
    for (int k = 1; k < 3; ++k) {
      a_lo = std::min(a_lo, u.dot(a[k]));
      a_hi = std::max(a_hi, u.dot(a[k]));
      b_lo = std::min(b_lo, u.dot(b[k]));
      b_hi = std::max(b_hi, u.dot(b[k]));
    }
    return a_hi <= b_lo + eps || b_hi <= a_lo + eps;
  };
  const Eigen::Vector3d ea[3] = {a[1] - a[0], a[2] - a[1], a[0] - a[2]};
  const Eigen::Vector3d eb[3] = {b[1] - b[0], b[2] - b[1], b[0] - b[2]};
  const Eigen::Vector3d na = ea[0].cross(ea[1]), nb = eb[0].cross(eb[1]);
  if (separates(na) || separates(nb)) return false;
  for (const Eigen::Vector3d& x : ea) {
    for (const Eigen::Vector3d& y : eb) {
      if (separates(x.cross(y))) return false;
    }
  }
  for (const Eigen::Vector3d& x : ea) {
    if (separates(na.cross(x))) return false;
  }
  for (const Eigen::Vector3d& y : eb) {
    if (separates(nb.cross(y))) return false;
  }
  return true;
}

}  // namespace

std::optional<std::pair<int, int>> Polyhedron::selfIntersection() const {
  const int n = static_cast<int>(triangles_.size());
  if (n < 2 || bounds_.isEmpty()) return std::nullopt;
  const double diagonal = bounds_.diagonal().norm();
  const double eps = 1e-9 * diagonal;
  // Cells about twice a typical triangle's size, no fewer than needed to keep them sparse.
  std::vector<Eigen::AlignedBox3d> box(static_cast<size_t>(n));
  double extent = 0.0;
  for (int t = 0; t < n; ++t) {
    for (int k = 0; k < 3; ++k) box[static_cast<size_t>(t)].extend(vertices_[triangles_[t][k]]);
    extent += box[static_cast<size_t>(t)].diagonal().norm();
  }
  double cell = std::max(2.0 * extent / n, diagonal / std::cbrt(4.0 * n));
  if (!(cell > 0.0)) return std::nullopt;
  const Eigen::Vector3d origin = bounds_.min();
  const auto cellOf = [&](const Eigen::Vector3d& p) {
    return ((p - origin) / cell).array().floor().cast<long long>().matrix().eval();
  };
  const auto key = [](long long x, long long y, long long z) {
    return (static_cast<unsigned long long>(x) * 73856093ull) ^
           (static_cast<unsigned long long>(y) * 19349663ull) ^
           (static_cast<unsigned long long>(z) * 83492791ull);
  };
  std::unordered_map<unsigned long long, std::vector<int>> grid;
  grid.reserve(static_cast<size_t>(n) * 2);
  for (int t = 0; t < n; ++t) {
    const auto lo = cellOf(box[static_cast<size_t>(t)].min());
    const auto hi = cellOf(box[static_cast<size_t>(t)].max());
    for (long long x = lo.x(); x <= hi.x(); ++x)
      for (long long y = lo.y(); y <= hi.y(); ++y)
        for (long long z = lo.z(); z <= hi.z(); ++z) grid[key(x, y, z)].push_back(t);
  }
  for (const auto& [k, members] : grid) {
    for (size_t i = 0; i < members.size(); ++i) {
      const int s = members[i];
      const Eigen::Vector3i& ts = triangles_[s];
      for (size_t j = i + 1; j < members.size(); ++j) {
        const int t = members[j];
        const Eigen::Vector3i& tt = triangles_[t];
        bool shared = false;
        for (int p = 0; p < 3 && !shared; ++p)
          for (int q = 0; q < 3 && !shared; ++q) shared = ts[p] == tt[q];
        if (shared) continue;
        const Eigen::AlignedBox3d both =
            box[static_cast<size_t>(s)].intersection(box[static_cast<size_t>(t)]);
        if (both.isEmpty()) continue;
        // Each pair once: in the cell of the lowest corner of their boxes' overlap.
        const auto c = cellOf(both.min());
        if (key(c.x(), c.y(), c.z()) != k) continue;
        const Eigen::Vector3d a[3] = {vertices_[ts[0]], vertices_[ts[1]], vertices_[ts[2]]};
        const Eigen::Vector3d b[3] = {vertices_[tt[0]], vertices_[tt[1]], vertices_[tt[2]]};
        if (trianglesCross(a, b, eps)) return std::make_pair(std::min(s, t), std::max(s, t));
      }
    }
  }
  return std::nullopt;
}

void Polyhedron::requireNoSelfIntersection(const std::string& what) const {
  const auto pair = selfIntersection();
  if (!pair) return;
  throw InputError(source_, what,
                   "the mesh intersects itself (triangles " + std::to_string(pair->first) +
                       " and " + std::to_string(pair->second) +
                       " cross): it encloses no single solid, so its volume and centre of "
                       "mass would count the overlap twice");
}

void Polyhedron::requireClosed(const std::string& what) const {
  if (closed_) return;
  std::string message;
  if (triangles_.empty()) {
    message = "mesh is not closed (it has no triangles)";
  } else {
    message = "mesh is not closed (" + std::to_string(boundary_edge_count_) + " boundary edges, " +
              std::to_string(non_manifold_edge_count_) + " non-manifold or inconsistently " +
              "oriented edges); a closed, consistently oriented surface is needed";
  }
  throw InputError(source_, what, message);
}

double Polyhedron::windingNumber(const Eigen::Vector3d& point) const {
  // Sum of the solid angles of the triangles seen from the point (Van Oosterom and
  // Strackee), robust where ray casting meets edges and vertices.
  double total = 0.0;
  for (const Eigen::Vector3i& tri : triangles_) {
    const Eigen::Vector3d a = vertices_[tri[0]] - point;
    const Eigen::Vector3d b = vertices_[tri[1]] - point;
    const Eigen::Vector3d c = vertices_[tri[2]] - point;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double numerator = a.dot(b.cross(c));
    const double denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    total += 2.0 * std::atan2(numerator, denominator);
  }
  return total / (4.0 * kPi);
}

bool Polyhedron::contains(const Eigen::Vector3d& point) const {
  if (!bounds_.contains(point)) return false;
  return std::abs(windingNumber(point)) > 0.5;
}

void Polyhedron::computeAdjacency() {
  const int half_edge_count = static_cast<int>(triangles_.size()) * 3;
  twin_.assign(half_edge_count, -1);
  boundary_edge_count_ = 0;
  non_manifold_edge_count_ = 0;
  // Half-edges bucketed by their start vertex (counting sort): the twin of a -> b is found
  // among b's few outgoing half-edges, in linear time and without hashing.
  const int vertex_count = static_cast<int>(vertices_.size());
  std::vector<int> start(vertex_count + 1, 0);
  for (int h = 0; h < half_edge_count; ++h) ++start[halfEdgeFrom(triangles_, h) + 1];
  for (int v = 0; v < vertex_count; ++v) start[v + 1] += start[v];
  std::vector<int> fill(start.begin(), start.end() - 1);
  std::vector<int> outgoing(half_edge_count);
  for (int h = 0; h < half_edge_count; ++h) outgoing[fill[halfEdgeFrom(triangles_, h)]++] = h;

  for (int h = 0; h < half_edge_count; ++h) {
    const int a = halfEdgeFrom(triangles_, h), b = halfEdgeTo(triangles_, h);
    int same = 0, opposite = 0, opposite_edge = -1, lowest = h;
    for (int i = start[a]; i < start[a + 1]; ++i) {
      if (halfEdgeTo(triangles_, outgoing[i]) != b) continue;
      ++same;
      lowest = std::min(lowest, outgoing[i]);
    }
    for (int i = start[b]; i < start[b + 1]; ++i) {
      if (halfEdgeTo(triangles_, outgoing[i]) != a) continue;
      ++opposite;
      opposite_edge = outgoing[i];
      lowest = std::min(lowest, outgoing[i]);
    }
    if (same == 1 && opposite == 1) {
      twin_[h] = opposite_edge;
    } else if (lowest == h) {  // count each undirected edge once, at its lowest half-edge
      if (same == 1 && opposite == 0) {
        ++boundary_edge_count_;
      } else {
        ++non_manifold_edge_count_;
      }
    }
  }
  closed_ = !triangles_.empty() && boundary_edge_count_ == 0 && non_manifold_edge_count_ == 0;
}

void Polyhedron::computeMassProperties() {
  surface_area_ = 0.0;
  volume_ = 0.0;
  center_of_mass_.setZero();
  // Tetrahedra from the box centre instead of the origin keep the sums well conditioned for
  // parts far from their frame origin.
  const Eigen::Vector3d ref = bounds_.isEmpty() ? Eigen::Vector3d(Eigen::Vector3d::Zero())
                                                : Eigen::Vector3d(bounds_.center());
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
  Eigen::Vector3d area_moment = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3i& tri : triangles_) {
    const Eigen::Vector3d a = vertices_[tri[0]] - ref;
    const Eigen::Vector3d b = vertices_[tri[1]] - ref;
    const Eigen::Vector3d c = vertices_[tri[2]] - ref;
    const double area = 0.5 * (b - a).cross(c - a).norm();
    surface_area_ += area;
    area_moment += area * (a + b + c) / 3.0;
    const double vol = a.dot(b.cross(c)) / 6.0;
    volume_ += vol;
    moment += vol * (a + b + c) / 4.0;
  }
  if (std::abs(volume_) > 0.0) {
    center_of_mass_ = ref + moment / volume_;
  } else if (surface_area_ > 0.0) {
    center_of_mass_ = ref + area_moment / surface_area_;
  } else {
    center_of_mass_ = ref;
  }
}

void Polyhedron::build() {
  faces_.clear();
  edges_.clear();
  triangle_face_.clear();
  bounds_.setEmpty();
  for (const Eigen::Vector3i& tri : triangles_) {
    for (int k = 0; k < 3; ++k) bounds_.extend(vertices_[tri[k]]);
  }
  computeAdjacency();
  computeMassProperties();
  if (closed_ && volume_ < 0.0) {
    // Inside-out: flip every triangle so that normals point out of the solid.
    for (Eigen::Vector3i& tri : triangles_) std::swap(tri[1], tri[2]);
    computeAdjacency();
    computeMassProperties();
  }
  const double diagonal = bounds_.isEmpty() ? 0.0 : bounds_.diagonal().norm();
  extractFaces(kCoplanarDistanceRel * diagonal);
  extractEdges(kCoplanarDistanceRel * diagonal);
}

void Polyhedron::extractFaces(double distance_tolerance) {
  const int tri_count = static_cast<int>(triangles_.size());
  std::vector<Eigen::Vector3d> area_vector(tri_count);  // 2 * area * unit normal
  std::vector<double> area(tri_count);
  std::vector<char> thin(tri_count);
  // Below this height a triangle's normal, computed from rounded (often single precision)
  // coordinates, is too noisy for the angle test, and a tilt it might have moves its
  // vertices less than the distance tolerance, which then decides alone.
  const double thin_height = distance_tolerance / kCoplanarAngle;
  const double cos_tolerance = std::cos(kCoplanarAngle);
  for (int t = 0; t < tri_count; ++t) {
    const Eigen::Vector3d& a = vertices_[triangles_[t][0]];
    const Eigen::Vector3d& b = vertices_[triangles_[t][1]];
    const Eigen::Vector3d& c = vertices_[triangles_[t][2]];
    area_vector[t] = (b - a).cross(c - a);
    area[t] = 0.5 * area_vector[t].norm();
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    thin[t] = static_cast<char>(longest <= 0.0 || 2.0 * area[t] / longest < thin_height);
  }

  // Faces grow from their largest triangle, whose normal is the most accurate, and are then
  // renumbered by their lowest triangle index.
  std::vector<int> seeds(tri_count);
  std::iota(seeds.begin(), seeds.end(), 0);
  std::stable_sort(seeds.begin(), seeds.end(), [&](int x, int y) { return area[x] > area[y]; });
  std::vector<int> group(tri_count, -1);
  std::vector<int> group_min_triangle;
  std::vector<int> queue;
  queue.reserve(tri_count);
  for (int seed : seeds) {
    if (group[seed] >= 0) continue;
    const int g = static_cast<int>(group_min_triangle.size());
    group_min_triangle.push_back(seed);
    group[seed] = g;
    Eigen::Vector3d normal_sum = area_vector[seed];
    Eigen::Vector3d centroid_sum =
        area[seed] *
        (vertices_[triangles_[seed][0]] + vertices_[triangles_[seed][1]] +
         vertices_[triangles_[seed][2]]) /
        3.0;
    double area_sum = area[seed];
    queue.clear();
    queue.push_back(seed);
    for (std::size_t qi = 0; qi < queue.size(); ++qi) {
      const int s = queue[qi];
      for (int k = 0; k < 3; ++k) {
        const int twin = twin_[3 * s + k];
        if (twin < 0) continue;
        const int t = twin / 3;
        if (group[t] >= 0) continue;
        const double normal_norm = normal_sum.norm();
        if (normal_norm <= 0.0) continue;
        const Eigen::Vector3d n = normal_sum / normal_norm;
        const Eigen::Vector3d centre =
            area_sum > 0.0 ? Eigen::Vector3d(centroid_sum / area_sum) : vertices_[triangles_[s][0]];
        bool coplanar = true;
        for (int j = 0; j < 3 && coplanar; ++j) {
          coplanar = std::abs(n.dot(vertices_[triangles_[t][j]] - centre)) <= distance_tolerance;
        }
        if (!coplanar) continue;
        if (area[t] > 0.0) {
          const double cos_angle = n.dot(area_vector[t]) / (2.0 * area[t]);
          if (cos_angle <= 0.0) continue;
          if (!thin[t] && cos_angle < cos_tolerance) continue;
        }
        group[t] = g;
        group_min_triangle[g] = std::min(group_min_triangle[g], t);
        normal_sum += area_vector[t];
        centroid_sum += area[t] *
                        (vertices_[triangles_[t][0]] + vertices_[triangles_[t][1]] +
                         vertices_[triangles_[t][2]]) /
                        3.0;
        area_sum += area[t];
        queue.push_back(t);
      }
    }
  }

  const int group_count = static_cast<int>(group_min_triangle.size());
  std::vector<int> order(group_count);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int x, int y) { return group_min_triangle[x] < group_min_triangle[y]; });
  std::vector<int> face_of_group(group_count);
  for (int i = 0; i < group_count; ++i) face_of_group[order[i]] = i;

  faces_.assign(group_count, Face());
  triangle_face_.assign(tri_count, -1);
  for (int t = 0; t < tri_count; ++t) {
    const int f = face_of_group[group[t]];
    triangle_face_[t] = f;
    faces_[f].triangles.push_back(t);  // ascending, since t ascends
  }
  for (int f = 0; f < group_count; ++f) {
    Face& face = faces_[f];
    face.index = f;
    Eigen::Vector3d normal_sum = Eigen::Vector3d::Zero();
    Eigen::Vector3d centroid_sum = Eigen::Vector3d::Zero();
    double area_sum = 0.0;
    for (int t : face.triangles) {
      normal_sum += area_vector[t];
      centroid_sum += area[t] *
                      (vertices_[triangles_[t][0]] + vertices_[triangles_[t][1]] +
                       vertices_[triangles_[t][2]]) /
                      3.0;
      area_sum += area[t];
    }
    face.area = area_sum;
    face.normal = normal_sum.norm() > 0.0 ? Eigen::Vector3d(normal_sum.normalized())
                                          : Eigen::Vector3d::Zero();
    face.centroid = area_sum > 0.0 ? Eigen::Vector3d(centroid_sum / area_sum)
                                   : vertices_[triangles_[face.triangles[0]][0]];
    face.offset = face.normal.dot(face.centroid);
    face.outline = traceOutline(face, distance_tolerance);
  }
}

std::vector<Loop> Polyhedron::traceOutline(const Face& face, double distance_tolerance) const {
  // Boundary half-edges of the face: those whose twin is missing or in another face. The
  // face lies to their left about its normal.
  std::vector<int> boundary;
  for (int t : face.triangles) {
    for (int k = 0; k < 3; ++k) {
      const int h = 3 * t + k;
      const int twin = twin_[h];
      if (twin < 0 || triangle_face_[twin / 3] != face.index) boundary.push_back(h);
    }
  }
  VertexBuckets outgoing;
  for (int i = 0; i < static_cast<int>(boundary.size()); ++i) {
    outgoing.add(halfEdgeFrom(triangles_, boundary[i]), i);
  }
  outgoing.sort();
  const Eigen::Vector3d n = face.normal.norm() > 0.0 ? face.normal : Eigen::Vector3d::UnitZ();
  const std::pair<Eigen::Vector3d, Eigen::Vector3d> basis = planeBasis(n);
  const Eigen::Vector3d u = basis.first;
  const Eigen::Vector3d v = basis.second;
  auto planar = [&](const Eigen::Vector3d& d) { return Eigen::Vector2d(d.dot(u), d.dot(v)); };

  std::vector<char> visited(boundary.size(), 0);
  std::vector<std::vector<int>> loops;  // vertex indices
  for (int start = 0; start < static_cast<int>(boundary.size()); ++start) {
    if (visited[start]) continue;
    std::vector<int> loop;
    int current = start;
    while (current >= 0 && !visited[current]) {
      visited[current] = 1;
      const int from = halfEdgeFrom(triangles_, boundary[current]);
      const int to = halfEdgeTo(triangles_, boundary[current]);
      loop.push_back(from);
      const auto candidates = outgoing.range(to);
      int next = -1;
      if (candidates.size() == 1) {
        next = candidates.front();
      } else {
        // Where loops touch at a vertex, take the outgoing edge with the smallest clockwise
        // turn from the way back, so that each loop encloses one piece of the face.
        const Eigen::Vector2d back = planar(vertices_[from] - vertices_[to]);
        double best = 1e300;
        for (int c : candidates) {
          if (visited[c] && c != start) continue;
          const Eigen::Vector2d out =
              planar(vertices_[halfEdgeTo(triangles_, boundary[c])] - vertices_[to]);
          double cw = std::atan2(back.x() * out.y() - back.y() * out.x(), back.dot(out));
          cw = -cw;  // clockwise angle from `back` to `out`
          if (cw <= 0.0) cw += 2.0 * kPi;
          if (cw < best) {
            best = cw;
            next = c;
          }
        }
      }
      current = next;
    }
    if (loop.size() >= 3) loops.push_back(std::move(loop));
  }

  // Drop vertices that lie on the straight line between their neighbours.
  for (std::vector<int>& loop : loops) {
    bool changed = true;
    while (changed && loop.size() > 3) {
      changed = false;
      std::vector<int> kept;
      kept.reserve(loop.size());
      const std::size_t m = loop.size();
      for (std::size_t i = 0; i < m; ++i) {
        const int prev = kept.empty() ? loop[(i + m - 1) % m] : kept.back();
        const int next = loop[(i + 1) % m];
        if (isCollinearBetween(vertices_[prev], vertices_[loop[i]], vertices_[next],
                               distance_tolerance)) {
          changed = true;
        } else {
          kept.push_back(loop[i]);
        }
      }
      if (kept.size() < 3) break;
      loop = std::move(kept);
    }
    // Start at the lowest vertex index so that the outline does not depend on traversal.
    std::rotate(loop.begin(), std::min_element(loop.begin(), loop.end()), loop.end());
  }

  std::vector<double> signed_area(loops.size(), 0.0);
  for (std::size_t i = 0; i < loops.size(); ++i) {
    const std::vector<int>& loop = loops[i];
    for (std::size_t j = 0; j < loop.size(); ++j) {
      const Eigen::Vector2d p = planar(vertices_[loop[j]]);
      const Eigen::Vector2d q = planar(vertices_[loop[(j + 1) % loop.size()]]);
      signed_area[i] += 0.5 * (p.x() * q.y() - p.y() * q.x());
    }
  }
  std::vector<int> order(loops.size());
  std::iota(order.begin(), order.end(), 0);
  if (!order.empty()) {
    const auto outer = std::max_element(
        order.begin(), order.end(), [&](int x, int y) { return signed_area[x] < signed_area[y]; });
    std::iter_swap(order.begin(), outer);
    std::sort(order.begin() + 1, order.end(),
              [&](int x, int y) { return loops[x][0] < loops[y][0]; });
  }
  std::vector<Loop> outline;
  outline.reserve(loops.size());
  for (int i : order) {
    Loop points;
    points.reserve(loops[i].size());
    for (int vi : loops[i]) points.push_back(vertices_[vi]);
    outline.push_back(std::move(points));
  }
  return outline;
}

void Polyhedron::extractEdges(double distance_tolerance) {
  // Every mesh edge between two faces, directed as in the lower face's triangle (so that
  // face lies to its left about its normal).
  struct MeshEdge {
    int face_a, face_b, from, to;
  };
  std::vector<MeshEdge> mesh_edges;
  const int half_edge_count = static_cast<int>(twin_.size());
  for (int h = 0; h < half_edge_count; ++h) {
    const int twin = twin_[h];
    if (twin < h) continue;  // boundary edges and the second half of each pair
    const int fh = triangle_face_[h / 3], ft = triangle_face_[twin / 3];
    if (fh == ft) continue;
    const int lower = fh < ft ? h : twin;
    mesh_edges.push_back({std::min(fh, ft), std::max(fh, ft), halfEdgeFrom(triangles_, lower),
                          halfEdgeTo(triangles_, lower)});
  }
  std::sort(mesh_edges.begin(), mesh_edges.end(), [](const MeshEdge& x, const MeshEdge& y) {
    return std::tie(x.face_a, x.face_b, x.from) < std::tie(y.face_a, y.face_b, y.from);
  });

  struct Run {
    int face_a, face_b, lowest_vertex, first, last;
  };
  std::vector<Run> runs;
  for (std::size_t i = 0; i < mesh_edges.size();) {
    std::size_t j = i;
    while (j < mesh_edges.size() && mesh_edges[j].face_a == mesh_edges[i].face_a &&
           mesh_edges[j].face_b == mesh_edges[i].face_b) {
      ++j;
    }
    // Chain the edges of this face pair into polylines, breaking where the chain branches.
    VertexBuckets out_of, into;
    for (std::size_t e = i; e < j; ++e) {
      out_of.add(mesh_edges[e].from, static_cast<int>(e));
      into.add(mesh_edges[e].to, static_cast<int>(e));
    }
    out_of.sort();
    into.sort();
    auto simple = [&](int vertex) {
      return out_of.range(vertex).size() == 1 && into.range(vertex).size() == 1;
    };
    auto corner = [&](int e_in, int e_out) {
      return !isCollinearBetween(vertices_[mesh_edges[e_in].from], vertices_[mesh_edges[e_in].to],
                                 vertices_[mesh_edges[e_out].to], distance_tolerance);
    };
    std::vector<char> used(j - i, 0);
    auto walk = [&](int first) {
      // Follows the chain from `first`, emitting a run at every corner or branch.
      int run_start = first;
      int current = first;
      int lowest = std::min(mesh_edges[first].from, mesh_edges[first].to);
      while (true) {
        used[current - i] = 1;
        const int to = mesh_edges[current].to;
        int next = -1;
        if (simple(to)) {
          const int candidate = out_of.range(to).front();
          if (!used[candidate - i]) next = candidate;
        }
        if (next < 0 || corner(current, next)) {
          runs.push_back({mesh_edges[i].face_a, mesh_edges[i].face_b, lowest, run_start, current});
          if (next < 0) break;
          run_start = next;
          lowest = std::min(mesh_edges[next].from, mesh_edges[next].to);
        } else {
          lowest = std::min(lowest, mesh_edges[next].to);
        }
        current = next;
      }
    };
    // Open chains start where the chain does not continue backwards.
    for (std::size_t e = i; e < j; ++e) {
      if (!used[e - i] && !simple(mesh_edges[e].from)) walk(static_cast<int>(e));
    }
    // Closed chains start at a corner (any edge when the loop has none).
    for (std::size_t e = i; e < j; ++e) {
      if (used[e - i]) continue;
      int start = static_cast<int>(e);
      int probe = start;
      do {
        const int prev = into.range(mesh_edges[probe].from).front();
        if (corner(prev, probe)) {
          start = probe;
          break;
        }
        probe = prev;
      } while (probe != static_cast<int>(e));
      walk(start);
    }
    i = j;
  }

  std::sort(runs.begin(), runs.end(), [](const Run& x, const Run& y) {
    return std::tie(x.face_a, x.face_b, x.lowest_vertex) <
           std::tie(y.face_a, y.face_b, y.lowest_vertex);
  });
  edges_.reserve(runs.size());
  for (const Run& run : runs) {
    Edge edge;
    edge.index = static_cast<int>(edges_.size());
    edge.face_a = run.face_a;
    edge.face_b = run.face_b;
    edge.p0 = vertices_[mesh_edges[run.first].from];
    edge.p1 = vertices_[mesh_edges[run.last].to];
    const Eigen::Vector3d& na = faces_[run.face_a].normal;
    const Eigen::Vector3d& nb = faces_[run.face_b].normal;
    const Eigen::Vector3d direction = (edge.p1 - edge.p0).normalized();
    // Turning angle from face a to face b about the edge; positive where the solid is convex.
    const double turn = std::atan2(na.cross(nb).dot(direction), na.dot(nb));
    edge.dihedral = kPi - turn;
    edge.convex = edge.dihedral < kPi;
    edges_.push_back(edge);
  }
}

Eigen::Vector3d closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  }
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

}  // namespace handey
