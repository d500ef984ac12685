#include "core/perception/edges.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "core/common/error.hpp"

namespace handey {

const char* edgeKindName(EdgeKind kind) {
  switch (kind) {
    case EdgeKind::Jump:
      return "jump";
    case EdgeKind::Crease:
      return "crease";
    default:
      return "none";
  }
}

namespace {

constexpr const char* kWhere = "EdgeOptions";

void checkOptions(const EdgeOptions& o) {
  auto positive = [](double x) { return std::isfinite(x) && x > 0.0; };
  auto nonneg = [](double x) { return std::isfinite(x) && x >= 0.0; };
  HANDEY_THROW_UNLESS(nonneg(o.jump_absolute), kWhere, "jump_absolute",
                      "must be finite and >= 0, got " + std::to_string(o.jump_absolute));
  HANDEY_THROW_UNLESS(nonneg(o.jump_relative), kWhere, "jump_relative",
                      "must be finite and >= 0, got " + std::to_string(o.jump_relative));
  HANDEY_THROW_UNLESS(o.jump_absolute + o.jump_relative > 0.0, kWhere, "jump_absolute",
                      "jump_absolute and jump_relative are both 0");
  HANDEY_THROW_UNLESS(nonneg(o.step_min), kWhere, "step_min",
                      "must be finite and >= 0, got " + std::to_string(o.step_min));
  HANDEY_THROW_UNLESS(positive(o.step_sigmas), kWhere, "step_sigmas",
                      "must be finite and > 0, got " + std::to_string(o.step_sigmas));
  HANDEY_THROW_UNLESS(o.normal_window >= 1 && o.normal_window <= 10, kWhere, "normal_window",
                      "must be in [1, 10], got " + std::to_string(o.normal_window));
  HANDEY_THROW_UNLESS(positive(o.crease_angle) && o.crease_angle < 3.14159, kWhere, "crease_angle",
                      "must be in (0, pi), got " + std::to_string(o.crease_angle));
  HANDEY_THROW_UNLESS(o.min_support >= 2, kWhere, "min_support",
                      "must be >= 2, got " + std::to_string(o.min_support));
  HANDEY_THROW_UNLESS(nonneg(o.min_length), kWhere, "min_length",
                      "must be finite and >= 0, got " + std::to_string(o.min_length));
  HANDEY_THROW_UNLESS(positive(o.max_point_distance), kWhere, "max_point_distance",
                      "must be finite and > 0, got " + std::to_string(o.max_point_distance));
  HANDEY_THROW_UNLESS(nonneg(o.noise_sigma), kWhere, "noise_sigma",
                      "must be finite and >= 0, got " + std::to_string(o.noise_sigma));
  HANDEY_THROW_UNLESS(positive(o.split_tolerance_px), kWhere, "split_tolerance_px",
                      "must be finite and > 0, got " + std::to_string(o.split_tolerance_px));
  HANDEY_THROW_UNLESS(o.jump_gap_px >= 0 && o.jump_gap_px <= 1000, kWhere, "jump_gap_px",
                      "must be in [0, 1000], got " + std::to_string(o.jump_gap_px));
  HANDEY_THROW_UNLESS(nonneg(o.merge_gap_px), kWhere, "merge_gap_px",
                      "must be finite and >= 0, got " + std::to_string(o.merge_gap_px));
}

void checkMap(const DepthMap& map) {
  HANDEY_THROW_UNLESS(
      map.width() > 0 && map.height() > 0, "depth map", "size",
      "has no pixels (" + std::to_string(map.width()) + " x " + std::to_string(map.height()) + ")");
  HANDEY_THROW_UNLESS(map.data().size() == static_cast<size_t>(map.width()) * map.height(),
                      "depth map", "size",
                      "holds " + std::to_string(map.data().size()) + " depths for " +
                          std::to_string(map.width()) + " x " + std::to_string(map.height()));
  const CameraModel& c = map.camera();
  HANDEY_THROW_UNLESS(std::isfinite(c.fx) && std::isfinite(c.fy) && c.fx > 0 && c.fy > 0 &&
                          std::isfinite(c.cx) && std::isfinite(c.cy),
                      "depth map", "camera", "focal lengths must be positive and finite");
}

}  // namespace

namespace {

// Working arrays of one edge detection, kept per thread between calls: fresh pages of a
// dozen megabytes cost more than the detection itself (page faults), so they are reused.
struct Scratch {
  std::vector<float> inv, bad, bad_h, pa, pb, pc, pvar, nx, ny, nz, response;
  std::vector<double> box_h, ramp_h, square_h;
  std::vector<uint8_t> unclean, best_dir, is_step;
};

Scratch& threadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

// Runs body(v0, v1) over bands of the rows [begin, end) on the task pool. For the steps whose
// rows are independent (each row writes only its own pixels, from inputs no row writes): the
// result does not depend on the threads. Isolated: a thread waiting for the others takes none
// of a caller's other tasks (another detection on this thread would reuse its scratch).
template <typename Body>
void forRowBands(int begin, int end, const Body& body) {
  if (begin >= end) return;
  tbb::this_task_arena::isolate([&] {
    tbb::parallel_for(tbb::blocked_range<int>(begin, end, 16),
                      [&](const tbb::blocked_range<int>& rows) { body(rows.begin(), rows.end()); });
  });
}

// A window whose residuals vary more than this many times the map's median fits no plane (it
// straddles a crease, or lies on a curved surface): its plane extrapolates badly.
constexpr float kStepPlanarity = 3.0f;

// One detection's map, options and sizes, shared by its steps.
struct Detection {
  const DepthMap& map;
  const EdgeOptions& options;
  const std::vector<float>& depth;
  int width, height;
  size_t n;
  int r;  // the plane windows are (2r+1)^2 (options.normal_window)
  float jump_abs, jump_rel;
};

// The plane fit's normalisers over a full window.
struct WindowSums {
  float full_count;  // pixels in the window
  double ka, kc;     // 1 / sum of k^2 over the window, 1 / full_count
};

WindowSums windowSums(int r) {
  const int side = 2 * r + 1;
  float ramp2 = 0.0f;  // sum of k^2 over -r..r
  for (int k = -r; k <= r; ++k) ramp2 += static_cast<float>(k * k);
  const float full_count = static_cast<float>(side * side);
  const double ramp_norm = static_cast<double>(side) * ramp2;  // sum of k^2 over the window
  return {full_count, 1.0 / ramp_norm, 1.0 / full_count};
}

// Inverse depth (0 = no return) and the "bad" mask: no return (either side of a jump is
// added by the jump steps).
void inverseDepth(const Detection& det, Scratch& scratch) {
  const std::vector<float>& depth = det.depth;
  const size_t n = det.n;
  std::vector<float>& inv = scratch.inv;
  std::vector<float>& bad = scratch.bad;
  inv.resize(n);
  bad.resize(n);
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(depth[i])) {
      throw InputError("depth map", "depth",
                       "not finite at pixel (" + std::to_string(i % det.width) + ", " +
                           std::to_string(i / det.width) + ")");
    }
  }
  for (size_t i = 0; i < n; ++i) {
    const float z = depth[i];
    inv[i] = z > 0.0f ? 1.0f / z : 0.0f;
    bad[i] = z > 0.0f ? 0.0f : 1.0f;
  }
}

// Jumps between 4-neighbours; the near pixel is the edge (the far one is background seen
// past the outline). A return next to no return is not a jump: returns are lost at grazing
// angles on a continuous surface as well as past an outline.
void markJumps(const Detection& det, EdgeMap& edges, std::vector<float>& bad) {
  const std::vector<float>& depth = det.depth;
  const int width = det.width, height = det.height;
  const float jump_abs = det.jump_abs, jump_rel = det.jump_rel;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const size_t i = static_cast<size_t>(v) * width + u;
      const float z = depth[i];
      if (!(z > 0.0f)) continue;
      const size_t nbr[2] = {u + 1 < width ? i + 1 : i, v + 1 < height ? i + width : i};
      for (size_t j : nbr) {
        if (j == i) continue;
        const float zj = depth[j];
        if (!(zj > 0.0f) || std::abs(z - zj) <= jump_abs + jump_rel * std::min(z, zj)) continue;
        edges.kind[z < zj ? i : j] = EdgeKind::Jump;
        bad[i] = bad[j] = 1.0f;
      }
    }
  }
}

// Jumps across a short run of missing returns, along rows and columns.
void markJumpsAcrossGaps(const Detection& det, EdgeMap& edges, std::vector<float>& bad) {
  const std::vector<float>& depth = det.depth;
  const int width = det.width, height = det.height;
  const float jump_abs = det.jump_abs, jump_rel = det.jump_rel;
  auto across = [&](size_t i, size_t j) {
    const float z = depth[i], zj = depth[j];
    if (std::abs(z - zj) <= jump_abs + jump_rel * std::min(z, zj)) return;
    edges.kind[z < zj ? i : j] = EdgeKind::Jump;
    bad[i] = bad[j] = 1.0f;
  };
  const int gap = det.options.jump_gap_px;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u + 1 < width; ++u) {
      const size_t i = static_cast<size_t>(v) * width + u;
      if (!(depth[i] > 0.0f) || depth[i + 1] > 0.0f) continue;
      int k = u + 1;
      while (k < width && k - u - 1 < gap && !(depth[static_cast<size_t>(v) * width + k] > 0.0f))
        ++k;
      if (k < width && depth[static_cast<size_t>(v) * width + k] > 0.0f)
        across(i, static_cast<size_t>(v) * width + k);
    }
  }
  for (int u = 0; u < width; ++u) {
    for (int v = 0; v + 1 < height; ++v) {
      const size_t i = static_cast<size_t>(v) * width + u;
      if (!(depth[i] > 0.0f) || depth[i + width] > 0.0f) continue;
      int k = v + 1;
      while (k < height && k - v - 1 < gap && !(depth[static_cast<size_t>(k) * width + u] > 0.0f))
        ++k;
      if (k < height && depth[static_cast<size_t>(k) * width + u] > 0.0f)
        across(i, static_cast<size_t>(k) * width + u);
    }
  }
}

// The row sums of the plane fit's separable box and ramp filters (and of the squares and the
// bad mask), over 2r+1 pixels of each row. They are kept in double: the fits' residuals (the
// noise, below) are small differences of sums of squares.
void rowWindowSums(const Detection& det, Scratch& scratch) {
  const size_t n = det.n;
  const int width = det.width, height = det.height, r = det.r;
  std::vector<double>& box_h = scratch.box_h;
  std::vector<double>& ramp_h = scratch.ramp_h;
  std::vector<double>& square_h = scratch.square_h;
  std::vector<float>& bad_h = scratch.bad_h;
  box_h.resize(n);
  ramp_h.resize(n);
  square_h.resize(n);
  bad_h.resize(n);
  forRowBands(0, height, [&](int v_begin, int v_end) {
    for (int v = v_begin; v < v_end; ++v) {
      const size_t row = static_cast<size_t>(v) * width;
      const float* in = scratch.inv.data() + row;
      const float* bd = scratch.bad.data() + row;
      double* bh = box_h.data() + row;
      double* rh = ramp_h.data() + row;
      double* sh = square_h.data() + row;
      float* dh = bad_h.data() + row;
      std::fill(bh, bh + width, 0.0);
      std::fill(rh, rh + width, 0.0);
      std::fill(sh, sh + width, 0.0);
      std::fill(dh, dh + width, 0.0f);
      for (int k = -r; k <= r; ++k) {
        const double dk = static_cast<double>(k);
        for (int u = r; u < width - r; ++u) {
          const double w = in[u + k];
          bh[u] += w;
          rh[u] += dk * w;
          sh[u] += w * w;
          dh[u] += bd[u + k];
        }
      }
    }
  });
}

// The planes, residual variances and normals of the windows that hold no bad pixel, from the
// row sums; every other pixel is left unknown (NaN) and marked unclean.
void fitCleanPlanes(const Detection& det, const WindowSums& sums, Scratch& scratch) {
  const size_t n = det.n;
  const int width = det.width, height = det.height, r = det.r;
  const CameraModel& cam = det.map.camera();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float full_count = sums.full_count;
  const double ka = sums.ka, kc = sums.kc;
  std::vector<float>& pa = scratch.pa;  // the plane's slopes a, b
  std::vector<float>& pb = scratch.pb;
  std::vector<float>& pc = scratch.pc;      // its value c at the centre, and the variance of
  std::vector<float>& pvar = scratch.pvar;  // the window's residuals in depth (m^2; clean
                                            // windows only)
  std::vector<uint8_t>& unclean = scratch.unclean;  // the window holds a bad pixel or leaves
  std::vector<float>& nx = scratch.nx;              // the image
  std::vector<float>& ny = scratch.ny;
  std::vector<float>& nz = scratch.nz;
  for (std::vector<float>* a : {&pa, &pb, &pc, &pvar, &nx, &ny, &nz}) a->resize(n);
  unclean.resize(n);
  const float fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
  const float cx = static_cast<float>(cam.cx), cy = static_cast<float>(cam.cy);
  forRowBands(0, height, [&](int v_begin, int v_end) {
    std::vector<double> sum_w(width), sum_u(width), sum_v(width), sum_sq(width);
    std::vector<float> sum_bad(width);
    for (int v = v_begin; v < v_end; ++v) {
      const size_t row = static_cast<size_t>(v) * width;
      for (std::vector<float>* a : {&pa, &pb, &pc, &pvar, &nx, &ny, &nz}) {
        std::fill(a->begin() + row, a->begin() + row + width, nan);
      }
      std::fill(unclean.begin() + row, unclean.begin() + row + width, 1);
      if (v < r || v >= height - r) continue;
      std::fill(sum_w.begin(), sum_w.end(), 0.0);
      std::fill(sum_u.begin(), sum_u.end(), 0.0);
      std::fill(sum_v.begin(), sum_v.end(), 0.0);
      std::fill(sum_sq.begin(), sum_sq.end(), 0.0);
      std::fill(sum_bad.begin(), sum_bad.end(), 0.0f);
      for (int k = -r; k <= r; ++k) {
        const size_t row_k = static_cast<size_t>(v + k) * width;
        const double dk = static_cast<double>(k);
        const double* bh = scratch.box_h.data() + row_k;
        const double* rh = scratch.ramp_h.data() + row_k;
        const double* sh = scratch.square_h.data() + row_k;
        const float* dh = scratch.bad_h.data() + row_k;
        for (int u = r; u < width - r; ++u) {
          sum_w[u] += bh[u];
          sum_u[u] += rh[u];
          sum_v[u] += dk * bh[u];
          sum_sq[u] += sh[u];
          sum_bad[u] += dh[u];
        }
      }
      const float dv = static_cast<float>(v) - cy;
      for (int u = r; u < width - r; ++u) {
        const bool ok = sum_bad[u] < 0.5f;
        const float a = static_cast<float>(sum_u[u] * ka), b = static_cast<float>(sum_v[u] * ka),
                    c = static_cast<float>(sum_w[u] * kc);
        // Normal towards the sensor: -(a fx, b fy, c - a (u - cx) - b (v - cy)), normalised.
        const float qx = a * fx, qy = b * fy, qz = c - a * (static_cast<float>(u) - cx) - b * dv;
        const float s = -1.0f / std::sqrt(qx * qx + qy * qy + qz * qz);
        if (!ok) continue;
        pa[row + u] = a;
        pb[row + u] = b;
        pc[row + u] = c;
        // Residual sum of squares of the fit (the basis 1, du, dv is orthogonal over the window).
        const double residual =
            sum_sq[u] - sum_w[u] * sum_w[u] * kc - (sum_u[u] * sum_u[u] + sum_v[u] * sum_v[u]) * ka;
        const double c2 = static_cast<double>(c) * c;  // dz = -dw / w^2
        pvar[row + u] =
            static_cast<float>(std::max(residual, 0.0) / ((full_count - 3.0) * c2 * c2));
        nx[row + u] = qx * s;
        ny[row + u] = qy * s;
        nz[row + u] = qz * s;
        unclean[row + u] = 0;
      }
    }
  });
}

// Gated fits near jumps, missing returns and the image border: only the pixels of the
// centre's surface, so that no normal mixes both sides of a jump.
void fitGatedPlanes(const Detection& det, const WindowSums& sums, Scratch& scratch) {
  const std::vector<float>& depth = det.depth;
  const int width = det.width, height = det.height, r = det.r;
  const CameraModel& cam = det.map.camera();
  const float jump_abs = det.jump_abs, jump_rel = det.jump_rel;
  const int min_gated = std::max(6, static_cast<int>(0.4 * sums.full_count));
  forRowBands(0, height, [&](int v_begin, int v_end) {
    for (int v = v_begin; v < v_end; ++v) {
      for (int u = 0; u < width; ++u) {
        const size_t i = static_cast<size_t>(v) * width + u;
        if (!scratch.unclean[i]) continue;
        const float zc = depth[i];
        if (!(zc > 0.0f)) continue;
        const float gate = jump_abs + jump_rel * zc;
        double s_n = 0, s_u = 0, s_v = 0, s_uu = 0, s_uv = 0, s_vv = 0, s_w = 0, s_uw = 0, s_vw = 0;
        for (int dv = -r; dv <= r; ++dv) {
          const int vv = v + dv;
          if (vv < 0 || vv >= height) continue;
          for (int du = -r; du <= r; ++du) {
            const int uu = u + du;
            if (uu < 0 || uu >= width) continue;
            const size_t j = static_cast<size_t>(vv) * width + uu;
            const float z = depth[j];
            if (!(z > 0.0f) || std::abs(z - zc) > gate) continue;
            const double w = scratch.inv[j];
            s_n += 1;
            s_u += du;
            s_v += dv;
            s_uu += du * du;
            s_uv += du * dv;
            s_vv += dv * dv;
            s_w += w;
            s_uw += du * w;
            s_vw += dv * w;
          }
        }
        if (s_n < min_gated) continue;
        Eigen::Matrix3d m;
        m << s_uu, s_uv, s_u, s_uv, s_vv, s_v, s_u, s_v, s_n;
        // The pixels must spread in both image directions (a line of pixels fixes no plane).
        if (!(m.determinant() > 1e-3 * s_n * s_n * s_n)) continue;
        const Eigen::Vector3d abc = m.inverse() * Eigen::Vector3d(s_uw, s_vw, s_w);
        const Eigen::Vector3d q(abc[0] * cam.fx, abc[1] * cam.fy,
                                abc[2] - abc[0] * (u - cam.cx) - abc[1] * (v - cam.cy));
        if (!(q.norm() > 0.0)) continue;
        const Eigen::Vector3d nrm = -q.normalized();
        scratch.pa[i] = static_cast<float>(abc[0]);
        scratch.pb[i] = static_cast<float>(abc[1]);
        scratch.nx[i] = static_cast<float>(nrm.x());
        scratch.ny[i] = static_cast<float>(nrm.y());
        scratch.nz[i] = static_cast<float>(nrm.z());
      }
    }
  });
}

// The four directions of the crease and step tests.
constexpr int kDirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};

// Creases: the normals of windows on opposite sides of the pixel (offset r, so that the
// windows meet at the pixel and neither straddles a crease through it) differ; then
// non-maximum suppression across the edge leaves one-pixel-wide ridges.
void markCreases(const Detection& det, EdgeMap& edges, Scratch& scratch) {
  const int width = det.width, height = det.height;
  const int s = det.r;
  const auto& dirs = kDirs;
  const std::vector<float>& nx = scratch.nx;
  const std::vector<float>& ny = scratch.ny;
  const std::vector<float>& nz = scratch.nz;
  const std::vector<float>& pa = scratch.pa;
  const std::vector<float>& pb = scratch.pb;
  const std::vector<float>& inv = scratch.inv;
  const std::vector<float>& bad = scratch.bad;
  std::vector<float>& response = scratch.response;
  std::vector<uint8_t>& best_dir = scratch.best_dir;
  response.assign(det.n, 0.0f);
  best_dir.assign(det.n, 0);
  forRowBands(s, height - s, [&](int v_begin, int v_end) {
    for (int v = v_begin; v < v_end; ++v) {
      const size_t row = static_cast<size_t>(v) * width;
      float* best = response.data() + row;
      for (int d = 0; d < 4; ++d) {
        const ptrdiff_t off = s * (static_cast<ptrdiff_t>(dirs[d][1]) * width + dirs[d][0]);
        const float* ax = nx.data() + row - off;
        const float* ay = ny.data() + row - off;
        const float* az = nz.data() + row - off;
        const float* bx = nx.data() + row + off;
        const float* by = ny.data() + row + off;
        const float* bz = nz.data() + row + off;
        for (int u = s; u < width - s; ++u) {
          const float resp = 1.0f - (ax[u] * bx[u] + ay[u] * by[u] + az[u] * bz[u]);
          best[u] = resp > best[u] ? resp : best[u];  // NaN (a normal unknown) never wins
        }
      }
    }
  });
  // Candidates are checked in full: a continuous surface between the two windows (no bad
  // pixel on the way, and no step in depth larger than the planes' slopes explain: a depth
  // step below the jump threshold, where an outline meets the surface behind it, is not a
  // crease).
  const EdgeOptions& options = det.options;
  const float min_resp = static_cast<float>(1.0 - std::cos(options.crease_angle));
  const float step_tol = static_cast<float>(
      std::max(0.5 * options.jump_absolute, 4.0 * std::sqrt(2.0) * options.noise_sigma));
  auto continuous = [&](size_t i, int d) {
    const int du = dirs[d][0], dv = dirs[d][1];
    const ptrdiff_t step = static_cast<ptrdiff_t>(dv) * width + du;
    const size_t ia = i - s * step, ib = i + s * step;
    if (std::isnan(nz[ia]) || std::isnan(nz[ib])) return false;
    const float slope =
        std::max(std::abs(pa[ia] * du + pb[ia] * dv), std::abs(pa[ib] * du + pb[ib] * dv));
    const float tol = slope + step_tol * inv[i] * inv[i];  // in inverse depth
    for (int k = -s; k < s; ++k) {
      const size_t q = i + k * step;
      if (bad[q] != 0.0f || bad[q + step] != 0.0f) return false;
      if (std::abs(inv[q + step] - inv[q]) > tol) return false;
    }
    return true;
  };
  // Each pixel's response becomes that of its best continuous direction, from the normals and
  // depths alone: the rows are independent.
  forRowBands(s, height - s, [&](int v_begin, int v_end) {
    for (int v = v_begin; v < v_end; ++v) {
      for (int u = s; u < width - s; ++u) {
        const size_t i = static_cast<size_t>(v) * width + u;
        if (!(response[i] > min_resp)) continue;
        float best = 0.0f;
        int best_d = 0;
        if (bad[i] == 0.0f) {
          for (int d = 0; d < 4; ++d) {
            const ptrdiff_t off = s * (static_cast<ptrdiff_t>(dirs[d][1]) * width + dirs[d][0]);
            const size_t ia = i - off, ib = i + off;
            const float resp = 1.0f - (nx[ia] * nx[ib] + ny[ia] * ny[ib] + nz[ia] * nz[ib]);
            if (resp > best && continuous(i, d)) {
              best = resp;
              best_d = d;
            }
          }
        }
        response[i] = best;
        best_dir[i] = static_cast<uint8_t>(best_d);
      }
    }
  });
  forRowBands(s + 1, height - s - 1, [&](int v_begin, int v_end) {
    for (int v = v_begin; v < v_end; ++v) {
      for (int u = s + 1; u < width - s - 1; ++u) {
        const size_t i = static_cast<size_t>(v) * width + u;
        const float resp = response[i];
        if (!(resp > min_resp)) continue;
        const int d = best_dir[i];
        const ptrdiff_t step = static_cast<ptrdiff_t>(dirs[d][1]) * width + dirs[d][0];
        if (resp >= response[i + step] && resp > response[i - step])
          edges.kind[i] = EdgeKind::Crease;
      }
    }
  });
}

// The map's noise, as the median variance of the clean fits' residuals (depth, m^2).
float medianNoiseVariance(const Detection& det, const std::vector<float>& pvar) {
  const int width = det.width, height = det.height, r = det.r;
  std::vector<float> sample;  // a grid of windows is plenty for a median
  for (int v = r; v < height - r; v += 4) {
    for (int u = r; u < width - r; u += 4) {
      const float var = pvar[static_cast<size_t>(v) * width + u];
      if (!std::isnan(var)) sample.push_back(var);
    }
  }
  if (sample.empty()) sample.push_back(0.0f);
  std::nth_element(sample.begin(), sample.begin() + sample.size() / 2, sample.end());
  // Below 0.1 mm the noise is under any sensor's depth resolution (a noise-free map).
  return std::max(sample[sample.size() / 2], 1e-8f);
}

// The signed step response of every pixel pair (i, i + step) in its best direction (> 0: the
// side of i is nearer; > 1 in size: a step), into scratch.response and scratch.best_dir.
void stepResponse(const Detection& det, const WindowSums& sums, float noise_var, Scratch& scratch) {
  const int width = det.width, height = det.height, r = det.r;
  const EdgeOptions& options = det.options;
  const auto& dirs = kDirs;
  const double ka = sums.ka, kc = sums.kc;
  const float max_var = kStepPlanarity * noise_var;
  const float reach = static_cast<float>(r) + 0.5f;  // window centre to the pair's middle
  float threshold2[4];                               // squared step threshold (depth) per direction
  for (int d = 0; d < 4; ++d) {
    const float len2 = static_cast<float>(dirs[d][0] * dirs[d][0] + dirs[d][1] * dirs[d][1]);
    // Variance of the difference of two planes extrapolated by `reach`.
    const double var = 2.0 * noise_var * (kc + reach * reach * len2 * ka);
    threshold2[d] = static_cast<float>(std::max(options.step_min * options.step_min,
                                                options.step_sigmas * options.step_sigmas * var));
  }
  std::vector<float>& response = scratch.response;
  std::vector<uint8_t>& best_dir = scratch.best_dir;
  std::fill(response.begin(), response.end(), 0.0f);
  std::fill(best_dir.begin(), best_dir.end(), 0);
  const int m = 2 * r + 1;
  // Rows in bands, each pixel's directions in order.
  forRowBands(m, height - m, [&](int v_begin, int v_end) {
    for (int d = 0; d < 4; ++d) {
      const float du = static_cast<float>(dirs[d][0]), dv = static_cast<float>(dirs[d][1]);
      const ptrdiff_t step = static_cast<ptrdiff_t>(dirs[d][1]) * width + dirs[d][0];
      const float inv_threshold2 = 1.0f / threshold2[d];
      for (int v = v_begin; v < v_end; ++v) {
        const size_t row = static_cast<size_t>(v) * width;
        const ptrdiff_t oa = -r * step, ob = (r + 1) * step;
        float* best = response.data() + row;
        uint8_t* dir = best_dir.data() + row;
        const float* pa_a = scratch.pa.data() + row + oa;
        const float* pb_a = scratch.pb.data() + row + oa;
        const float* pc_a = scratch.pc.data() + row + oa;
        const float* var_a = scratch.pvar.data() + row + oa;
        const float* pa_b = scratch.pa.data() + row + ob;
        const float* pb_b = scratch.pb.data() + row + ob;
        const float* pc_b = scratch.pc.data() + row + ob;
        const float* var_b = scratch.pvar.data() + row + ob;
        for (int u = m; u < width - m; ++u) {
          const float slope_a = pa_a[u] * du + pb_a[u] * dv, slope_b = pa_b[u] * du + pb_b[u] * dv;
          const float wa = pc_a[u] + reach * slope_a;
          const float wb = pc_b[u] - reach * slope_b;
          // Two planes meeting anywhere between i and i + step (a crease, not a step) differ
          // at the middle by up to half their difference of slope.
          const float excess = std::abs(wa - wb) - 0.5f * std::abs(slope_a - slope_b);
          const float q = wa * wb;                                         // dz = dw / (wa wb)
          const bool planar = var_a[u] <= max_var && var_b[u] <= max_var;  // NaN: unclean
          // A step when excess / q exceeds the threshold; tested without dividing, since
          // almost every pixel stops here.
          const float excess2 = excess * excess * inv_threshold2;
          if (!(planar && excess > 0.0f && excess2 > q * q)) continue;
          const float resp = excess2 / (q * q);
          if (resp > std::abs(best[u])) {
            best[u] = wa > wb ? resp : -resp;
            dir[u] = static_cast<uint8_t>(d);
          }
        }
      }
    }
  });
}

// Non-maximum suppression of the step response along its direction keeps one pair per
// crossing, and its near pixel is labelled a jump, as a jump's is, unless it touches no other
// jump or step pixel: the pixels of a real step line up, a false alarm of the noise stands
// alone.
void markJoinedSteps(const Detection& det, EdgeMap& edges, Scratch& scratch) {
  const int width = det.width, height = det.height, r = det.r;
  const auto& dirs = kDirs;
  const std::vector<float>& response = scratch.response;
  const int m = 2 * r + 1;
  std::vector<uint8_t>& is_step = scratch.is_step;
  is_step.assign(det.n, 0);
  std::vector<size_t> steps;
  for (int v = m + 1; v < height - m - 1; ++v) {
    for (int u = m + 1; u < width - m - 1; ++u) {
      const size_t i = static_cast<size_t>(v) * width + u;
      const float resp = std::abs(response[i]);
      if (!(resp > 1.0f)) continue;
      const int d = scratch.best_dir[i];
      const ptrdiff_t along = static_cast<ptrdiff_t>(dirs[d][1]) * width + dirs[d][0];
      if (resp >= std::abs(response[i + along]) && resp > std::abs(response[i - along])) {
        const size_t near = response[i] > 0.0f ? i : i + along;
        is_step[near] = 1;
        steps.push_back(near);
      }
    }
  }
  for (size_t i : steps) {
    bool joined = false;
    for (int dv = -1; dv <= 1 && !joined; ++dv) {
      for (int du = -1; du <= 1; ++du) {
        const size_t j = i + static_cast<ptrdiff_t>(dv) * width + du;
        if (j != i && (is_step[j] || edges.kind[j] == EdgeKind::Jump)) joined = true;
      }
    }
    if (joined) edges.kind[i] = EdgeKind::Jump;
  }
}

void detectInto(const DepthMap& map, const EdgeOptions& options, EdgeMap& edges, Scratch& scratch) {
  checkMap(map);
  checkOptions(options);
  const int width = map.width(), height = map.height();
  const size_t n = static_cast<size_t>(width) * height;
  const Detection det{map,
                      options,
                      map.data(),
                      width,
                      height,
                      n,
                      options.normal_window,
                      static_cast<float>(options.jump_absolute),
                      static_cast<float>(options.jump_relative)};

  edges.width = width;
  edges.height = height;
  edges.kind.assign(n, EdgeKind::None);

  inverseDepth(det, scratch);
  markJumps(det, edges, scratch.bad);
  if (options.jump_gap_px > 0) markJumpsAcrossGaps(det, edges, scratch.bad);

  // Planes 1/z = a du + b dv + c over (2r+1)^2 windows (du, dv: pixel offsets from the
  // centre), and their normals. A plane in space is exactly that in a pinhole image, and depth
  // is the only noisy coordinate, so this least-squares fit weighs the data as the sensor errs.
  // Planes and normals are kept as separate arrays so that the loops vectorise (NaN = unknown).
  // Where a window holds no bad pixel the fit is a pair of separable box and ramp filters;
  // elsewhere a gated fit keeps only the pixels of the centre's surface.
  const WindowSums sums = windowSums(det.r);
  rowWindowSums(det, scratch);
  fitCleanPlanes(det, sums, scratch);
  fitGatedPlanes(det, sums, scratch);

  markCreases(det, edges, scratch);

  // Steps: depth discontinuities below the jump threshold (the rim of a thin plate on the
  // table), which neighbouring depths cannot tell from noise but planes fitted on either side
  // can. For the pixel pair (i, i + step), the planes of the windows that end at i and start
  // at i + step (clean windows only: no jump or missing return inside) are extrapolated to the
  // pair's middle; their difference is a step when it exceeds step_min and step_sigmas times
  // its standard deviation. A window fitting its plane much worse than the map's noise (it
  // straddles a crease, or lies on a curved surface) extrapolates badly and is not used.
  stepResponse(det, sums, medianNoiseVariance(det, scratch.pvar), scratch);
  markJoinedSteps(det, edges, scratch);

  edges.normals.resize(n);
  for (size_t i = 0; i < n; ++i) {
    edges.normals[i] = std::isnan(scratch.nz[i])
                           ? Eigen::Vector3f::Zero()
                           : Eigen::Vector3f(scratch.nx[i], scratch.ny[i], scratch.nz[i]);
  }
}

}  // namespace

EdgeMap detectEdges(const DepthMap& map, const EdgeOptions& options) {
  EdgeMap edges;
  detectInto(map, options, edges, threadScratch());
  return edges;
}

void detectEdges(const DepthMap& map, const EdgeOptions& options, EdgeMap& edges) {
  detectInto(map, options, edges, threadScratch());
}

namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;
constexpr double kMaxCosToRay = 0.98;  // segments within 11.5 degrees of the line of sight

struct Line3 {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d dir = Eigen::Vector3d::UnitX();
  double distance(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d d = p - point;
    return (d - d.dot(dir) * dir).norm();
  }
};

// Least-squares line (principal direction) through the selected points.
Line3 principalLine(const std::vector<Eigen::Vector3d>& pts, const std::vector<int>& sel) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int k : sel) mean += pts[k];
  mean /= static_cast<double>(sel.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int k : sel) {
    const Eigen::Vector3d d = pts[k] - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Line3 line;
  line.point = mean;
  line.dir = eig.eigenvectors().col(2).normalized();
  return line;
}

struct FitContext {
  const DepthMap& map;
  const EdgeOptions& options;
  double tolerance;  // max_point_distance + 3 sigma
};

// One chain piece: its pixels in chain order and their points.
struct Piece {
  std::vector<int> pixels;
  std::vector<Eigen::Vector3d> points;
};

Segment3 makeSegment(const Line3& line, const Piece& piece, const std::vector<int>& sel,
                     EdgeKind kind) {
  Segment3 seg;
  seg.kind = kind;
  double tmin = std::numeric_limits<double>::infinity(), tmax = -tmin, ss = 0.0;
  for (int k : sel) {
    const double t = (piece.points[k] - line.point).dot(line.dir);
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
    const double d = line.distance(piece.points[k]);
    ss += d * d;
    seg.pixels.push_back(piece.pixels[k]);
  }
  seg.p0 = line.point + tmin * line.dir;
  seg.p1 = line.point + tmax * line.dir;
  seg.residual = sel.empty() ? 0.0 : std::sqrt(ss / sel.size());
  std::sort(seg.pixels.begin(), seg.pixels.end());
  return seg;
}

// A straight edge seen in a depth map crosses the lines of sight: a line nearly along them
// passes close to the points of any cluster of neighbouring pixels whatever their depths
// (noise, or a scatter of surfaces), so it proves nothing. Its supporting pixels also follow
// its image: a chain of n pixels spans at least about n / 2 pixels of image.
bool plausible(const DepthMap& map, const Segment3& seg) {
  const Eigen::Vector3d ray = seg.midpoint().normalized();
  const double along = std::abs(ray.dot(seg.direction()));
  if (!(along < kMaxCosToRay)) return false;
  const double image_length = (map.camera().project(seg.p1) - map.camera().project(seg.p0)).norm();
  return image_length >= 0.4 * static_cast<double>(seg.pixels.size());
}

// Robust line through a piece: the best of a few deterministic two-point candidates, then
// least squares over the inliers, repeated until the inlier set settles.
bool robustLine(const Piece& piece, double tol, Line3* line, std::vector<int>* inliers) {
  const int n = static_cast<int>(piece.points.size());
  if (n < 2) return false;
  const int cand[][2] = {
      {0, n - 1}, {n / 10, n - 1 - n / 10}, {n / 4, n - 1 - n / 4}, {0, n / 2}, {n / 2, n - 1}};
  int best_count = -1;
  double best_cost = 0.0;
  Line3 best;
  for (const auto& c : cand) {
    if (c[0] >= c[1]) continue;
    const Eigen::Vector3d d = piece.points[c[1]] - piece.points[c[0]];
    if (!(d.norm() > 1e-9)) continue;
    Line3 l;
    l.point = piece.points[c[0]];
    l.dir = d.normalized();
    int count = 0;
    double cost = 0.0;
    for (const auto& p : piece.points) {
      const double dist = l.distance(p);
      if (dist < tol) {
        ++count;
        cost += dist;
      }
    }
    if (count > best_count || (count == best_count && cost < best_cost)) {
      best_count = count;
      best_cost = cost;
      best = l;
    }
  }
  if (best_count < 2) return false;
  std::vector<int> sel;
  for (int iter = 0; iter < 6; ++iter) {
    std::vector<int> next;
    for (int k = 0; k < n; ++k) {
      if (best.distance(piece.points[k]) < tol) next.push_back(k);
    }
    if (next.size() < 2) return false;
    if (next == sel) break;
    sel = std::move(next);
    best = principalLine(piece.points, sel);
  }
  *line = best;
  *inliers = sel;
  return true;
}

// Fits a piece; inlier runs interrupted by more than a few chain steps are separate
// segments, and runs of outliers long enough are fitted in turn (a bend in depth).
void fitPiece(const FitContext& ctx, const Piece& piece, EdgeKind kind, int depth_left,
              std::vector<Segment3>* out) {
  constexpr int kMinPieceSize = 5;
  const int n = static_cast<int>(piece.pixels.size());
  if (n < kMinPieceSize) return;
  Line3 line;
  std::vector<int> inl;
  if (!robustLine(piece, ctx.tolerance, &line, &inl)) return;
  std::vector<uint8_t> is_in(n, 0);
  for (int k : inl) is_in[k] = 1;
  const int max_gap = std::max(2, static_cast<int>(ctx.options.merge_gap_px));
  // Inlier runs.
  std::vector<int> run;
  auto flushRun = [&]() {
    if (static_cast<int>(run.size()) >= kMinPieceSize) {
      Segment3 seg = makeSegment(principalLine(piece.points, run), piece, run, kind);
      if (plausible(ctx.map, seg)) out->push_back(std::move(seg));
    }
    run.clear();
  };
  int last = -1000000;
  for (int k = 0; k < n; ++k) {
    if (!is_in[k]) continue;
    if (k - last > max_gap) flushRun();
    run.push_back(k);
    last = k;
  }
  flushRun();
  if (depth_left <= 0) return;
  // Outlier runs.
  Piece sub;
  auto flushSub = [&]() {
    if (static_cast<int>(sub.pixels.size()) >= kMinPieceSize) {
      fitPiece(ctx, sub, kind, depth_left - 1, out);
    }
    sub.pixels.clear();
    sub.points.clear();
  };
  for (int k = 0; k < n; ++k) {
    if (is_in[k]) {
      flushSub();
      continue;
    }
    sub.pixels.push_back(piece.pixels[k]);
    sub.points.push_back(piece.points[k]);
  }
  flushSub();
}

// Douglas-Peucker split of a pixel chain (image coordinates) into straight pieces.
void splitChain(const std::vector<int>& chain, int width, double eps,
                std::vector<std::pair<int, int>>* ranges) {
  std::vector<std::pair<int, int>> stack = {{0, static_cast<int>(chain.size()) - 1}};
  while (!stack.empty()) {
    auto [a, b] = stack.back();
    stack.pop_back();
    const double ua = chain[a] % width, va = chain[a] / width;
    const double ub = chain[b] % width, vb = chain[b] / width;
    const double lu = ub - ua, lv = vb - va, len = std::hypot(lu, lv);
    double worst = 0.0;
    int at = -1;
    for (int k = a + 1; k < b; ++k) {
      const double du = chain[k] % width - ua, dv = chain[k] / width - va;
      const double d = len > 1e-9 ? std::abs(du * lv - dv * lu) / len : std::hypot(du, dv);
      if (d > worst) {
        worst = d;
        at = k;
      }
    }
    if (at >= 0 && worst > eps) {
      // Push the later half first so that pieces come out in chain order.
      stack.push_back({at, b});
      stack.push_back({a, at});
    } else {
      ranges->push_back({a, b});
    }
  }
}

// Douglas-Peucker split of a piece in space: two edges can project to one image line (the
// top and the chamfer edges of an end face seen from above) and still bend in depth. The
// points are smoothed along the chain first (a box of 5), so that depth noise does not split.
void splitInSpace(const Piece& piece, double eps, std::vector<Piece>* out) {
  const int n = static_cast<int>(piece.points.size());
  if (n < 2) return;
  std::vector<Eigen::Vector3d> smooth(n);
  for (int k = 0; k < n; ++k) {
    const int lo = std::max(0, k - 2), hi = std::min(n - 1, k + 2);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int j = lo; j <= hi; ++j) sum += piece.points[j];
    smooth[k] = sum / (hi - lo + 1);
  }
  std::vector<std::pair<int, int>> stack = {{0, n - 1}}, ranges;
  while (!stack.empty()) {
    auto [a, b] = stack.back();
    stack.pop_back();
    Line3 chord;
    chord.point = smooth[a];
    const Eigen::Vector3d d = smooth[b] - smooth[a];
    const bool degenerate = !(d.norm() > 1e-9);
    if (!degenerate) chord.dir = d.normalized();
    double worst = 0.0;
    int at = -1;
    for (int k = a + 1; k < b; ++k) {
      const double dist = degenerate ? (smooth[k] - smooth[a]).norm() : chord.distance(smooth[k]);
      if (dist > worst) {
        worst = dist;
        at = k;
      }
    }
    if (at >= 0 && worst > eps) {
      stack.push_back({at, b});
      stack.push_back({a, at});
    } else {
      ranges.push_back({a, b});
    }
  }
  for (const auto& [a, b] : ranges) {
    Piece sub;
    sub.pixels.assign(piece.pixels.begin() + a, piece.pixels.begin() + b + 1);
    sub.points.assign(piece.points.begin() + a, piece.points.begin() + b + 1);
    out->push_back(std::move(sub));
  }
}

// 8-connected chains of edge pixels of one kind, traced greedily (4-neighbours first) in both
// directions from the first unvisited pixel in raster order.
std::vector<std::vector<int>> traceChains(const EdgeMap& edges, EdgeKind kind) {
  const int width = edges.width, height = edges.height;
  std::vector<uint8_t> visited(edges.kind.size(), 0);
  const int order[8][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}, {1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
  auto next = [&](int i) -> int {
    const int u = i % width, v = i / width;
    for (const auto& o : order) {
      const int uu = u + o[0], vv = v + o[1];
      if (uu < 0 || vv < 0 || uu >= width || vv >= height) continue;
      const int j = vv * width + uu;
      if (!visited[j] && edges.kind[j] == kind) return j;
    }
    return -1;
  };
  std::vector<std::vector<int>> chains;
  for (int i = 0; i < static_cast<int>(edges.kind.size()); ++i) {
    if (edges.kind[i] != kind || visited[i]) continue;
    std::vector<int> forward = {i};
    visited[i] = 1;
    for (int j = next(i); j >= 0; j = next(j)) {
      visited[j] = 1;
      forward.push_back(j);
    }
    std::vector<int> backward;
    for (int j = next(i); j >= 0; j = next(j)) {
      visited[j] = 1;
      backward.push_back(j);
    }
    std::vector<int> chain(backward.rbegin(), backward.rend());
    chain.insert(chain.end(), forward.begin(), forward.end());
    chains.push_back(std::move(chain));
  }
  return chains;
}

double pixelGap(const DepthMap& map, const Segment3& a, const Segment3& b) {
  const CameraModel& c = map.camera();
  const Eigen::Vector2d a0 = c.project(a.p0), a1 = c.project(a.p1);
  const Eigen::Vector2d b0 = c.project(b.p0), b1 = c.project(b.p1);
  // Gap along a's image line between the two intervals (negative when they overlap).
  const Eigen::Vector2d d = (a1 - a0).normalized();
  const double ta0 = 0.0, ta1 = (a1 - a0).dot(d);
  const double tb0 = (b0 - a0).dot(d), tb1 = (b1 - a0).dot(d);
  const double lo = std::max(ta0, std::min(tb0, tb1)), hi = std::min(ta1, std::max(tb0, tb1));
  return lo - hi;
}

// Distance in pixels from the image of p to the image line of segment a.
double imageOffset(const DepthMap& map, const Segment3& a, const Eigen::Vector3d& p) {
  const Eigen::Vector2d a0 = map.camera().project(a.p0), a1 = map.camera().project(a.p1);
  const Eigen::Vector2d d = a1 - a0;
  const double len = d.norm();
  const Eigen::Vector2d q = map.camera().project(p) - a0;
  if (len < 1e-9) return q.norm();
  return std::abs(d.x() * q.y() - d.y() * q.x()) / len;
}

constexpr double kMergeOffsetPx = 2.0;

// Merges collinear segments of one kind separated by a small gap (or overlapping), when the
// union still fits one line.
void mergeCollinear(const FitContext& ctx, std::vector<Segment3>* segs) {
  const double min_cos = std::cos(5.0 * kDegree);  // directions of pieces to merge
  const DepthMap& map = ctx.map;
  const int width = map.width();
  const double gap = ctx.options.merge_gap_px + 1.0;
  std::sort(segs->begin(), segs->end(), [](const Segment3& a, const Segment3& b) {
    if (a.pixels.size() != b.pixels.size()) return a.pixels.size() > b.pixels.size();
    return a.pixels.front() < b.pixels.front();
  });
  // Image bounding boxes of the end points, grown by the gap, to skip most pairs cheaply.
  struct Box {
    double u0, v0, u1, v1;
  };
  auto boxOf = [&](const Segment3& s) {
    const Eigen::Vector2d a = map.camera().project(s.p0), b = map.camera().project(s.p1);
    return Box{std::min(a.x(), b.x()) - gap, std::min(a.y(), b.y()) - gap,
               std::max(a.x(), b.x()) + gap, std::max(a.y(), b.y()) + gap};
  };
  std::vector<Box> boxes;
  for (const Segment3& s : *segs) boxes.push_back(boxOf(s));
  std::vector<uint8_t> alive(segs->size(), 1);
  for (size_t i = 0; i < segs->size(); ++i) {
    if (!alive[i]) continue;
    bool grown = true;
    while (grown) {
      grown = false;
      for (size_t j = 0; j < segs->size(); ++j) {
        if (j == i || !alive[j]) continue;
        const Box& bi = boxes[i];
        const Box& bj = boxes[j];
        if (bi.u1 < bj.u0 || bj.u1 < bi.u0 || bi.v1 < bj.v0 || bj.v1 < bi.v0) continue;
        Segment3& a = (*segs)[i];
        const Segment3& b = (*segs)[j];
        if (a.kind != b.kind) continue;
        if (std::abs(a.direction().dot(b.direction())) < min_cos) continue;
        Line3 la;
        la.point = a.p0;
        la.dir = a.direction();
        const double tol = 2.0 * ctx.tolerance;
        if (la.distance(b.p0) > tol || la.distance(b.p1) > tol) continue;
        // On one image line too: the two sides of a thin strip are parallel and close in
        // space (within the noise tolerance) but a few pixels apart; merged, the line would
        // run across the strip.
        if (imageOffset(map, a, b.p0) > kMergeOffsetPx ||
            imageOffset(map, a, b.p1) > kMergeOffsetPx)
          continue;
        if (pixelGap(map, a, b) > gap || pixelGap(map, b, a) > gap) continue;
        Piece piece;
        std::vector<int> all = a.pixels;
        all.insert(all.end(), b.pixels.begin(), b.pixels.end());
        std::sort(all.begin(), all.end());
        all.erase(std::unique(all.begin(), all.end()), all.end());
        for (int p : all) {
          piece.pixels.push_back(p);
          piece.points.push_back(map.pointCamera(p % width, p / width));
        }
        std::vector<int> sel(all.size());
        std::iota(sel.begin(), sel.end(), 0);
        const Line3 l = principalLine(piece.points, sel);
        std::vector<int> in_sel;
        for (int k = 0; k < static_cast<int>(all.size()); ++k) {
          if (l.distance(piece.points[k]) < ctx.tolerance) in_sel.push_back(k);
        }
        if (in_sel.size() < 0.95 * all.size()) continue;
        Segment3 m = makeSegment(principalLine(piece.points, in_sel), piece, in_sel, a.kind);
        if (m.residual > 1.5 * std::max(a.residual, b.residual) + 0.25 * ctx.tolerance) continue;
        if (!plausible(map, m)) continue;
        a = std::move(m);
        boxes[i] = boxOf(a);
        alive[j] = 0;
        grown = true;
      }
    }
  }
  std::vector<Segment3> kept;
  for (size_t i = 0; i < segs->size(); ++i) {
    if (alive[i]) kept.push_back(std::move((*segs)[i]));
  }
  *segs = std::move(kept);
}

}  // namespace

std::vector<Segment3> fitSegments(const DepthMap& map, const EdgeMap& edges,
                                  const EdgeOptions& options) {
  checkMap(map);
  checkOptions(options);
  if (edges.width != map.width() || edges.height != map.height() ||
      edges.kind.size() != map.data().size()) {
    throw InputError("edge map", "size",
                     std::to_string(edges.width) + " x " + std::to_string(edges.height) +
                         " does not match the depth map's " + std::to_string(map.width()) + " x " +
                         std::to_string(map.height()));
  }
  const int width = map.width();
  FitContext ctx{map, options, options.max_point_distance + 3.0 * options.noise_sigma};
  std::vector<Segment3> segs;
  for (EdgeKind kind : {EdgeKind::Jump, EdgeKind::Crease}) {
    for (const std::vector<int>& chain : traceChains(edges, kind)) {
      if (chain.size() < 5) continue;
      std::vector<std::pair<int, int>> ranges;
      splitChain(chain, width, options.split_tolerance_px, &ranges);
      for (const auto& [a, b] : ranges) {
        Piece piece;
        for (int k = a; k <= b; ++k) {
          const int p = chain[k];
          if (!map.valid(p % width, p / width)) continue;
          piece.pixels.push_back(p);
          piece.points.push_back(map.pointCamera(p % width, p / width));
        }
        std::vector<Piece> pieces;
        splitInSpace(piece, options.max_point_distance, &pieces);
        for (const Piece& straight : pieces) fitPiece(ctx, straight, kind, 2, &segs);
      }
    }
  }
  mergeCollinear(ctx, &segs);
  std::vector<Segment3> out;
  for (Segment3& s : segs) {
    if (static_cast<int>(s.pixels.size()) >= options.min_support &&
        s.length() >= options.min_length)
      out.push_back(std::move(s));
  }
  std::sort(out.begin(), out.end(), [](const Segment3& a, const Segment3& b) {
    const double la = a.length(), lb = b.length();
    if (la != lb) return la > lb;
    return a.pixels.front() < b.pixels.front();
  });
  return out;
}

std::vector<Segment3> extractSegments(const DepthMap& map, const EdgeOptions& options) {
  thread_local EdgeMap edges;  // reused, see Scratch
  detectInto(map, options, edges, threadScratch());
  return fitSegments(map, edges, options);
}

}  // namespace handey
