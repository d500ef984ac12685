#include "core/perception/range_finder_sim.hpp"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "core/common/contract.hpp"
#include "core/common/error.hpp"

namespace handey {
namespace {

// One Embree device per process: creating one starts a thread pool (milliseconds), too much
// for each of the hundreds of renders of a localization run. Shared ownership keeps it alive
// as long as any simulator, whatever the destruction order at exit.
std::shared_ptr<RTCDeviceTy> sharedDevice() {
  static std::mutex mutex;
  static std::weak_ptr<RTCDeviceTy> weak;
  std::lock_guard<std::mutex> lock(mutex);
  std::shared_ptr<RTCDeviceTy> device = weak.lock();
  if (!device) {
    RTCDevice raw = rtcNewDevice(nullptr);
    if (raw == nullptr) {
      throw std::runtime_error("range finder simulation: cannot create the Embree device (" +
                               std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
    }
    device = std::shared_ptr<RTCDeviceTy>(raw, [](RTCDevice d) { rtcReleaseDevice(d); });
    weak = device;
  }
  return device;
}

// A body's triangles in the world, kept in double: Embree (single precision) only says which
// triangle a ray hits; the distance is recomputed exactly from these.
struct WorldMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  bool clutter = false;
};

void checkCamera(const CameraModel& c) {
  HANDEY_THROW_UNLESS(c.width > 0 && c.height > 0, "", "camera.width/height",
                      "image size must be positive, got " + std::to_string(c.width) + "x" +
                          std::to_string(c.height));
  HANDEY_THROW_UNLESS(
      std::isfinite(c.fx) && std::isfinite(c.fy) && c.fx > 0 && c.fy > 0, "", "camera.fx/fy",
      "focal lengths must be positive, got " + std::to_string(c.fx) + ", " + std::to_string(c.fy));
  HANDEY_THROW_UNLESS(std::isfinite(c.cx) && std::isfinite(c.cy), "", "camera.cx/cy",
                      "principal point must be finite");
  HANDEY_THROW_UNLESS(std::isfinite(c.min_range) && std::isfinite(c.max_range) &&
                          c.min_range >= 0 && c.min_range < c.max_range,
                      "", "camera.min_range/max_range",
                      "need 0 <= min_range < max_range, got " + std::to_string(c.min_range) + ", " +
                          std::to_string(c.max_range));
  HANDEY_THROW_UNLESS(isFinite(c.pose), "", "camera.pose", "pose must be finite");
}

void checkOptions(const RangeSimOptions& o) {
  HANDEY_THROW_UNLESS(std::isfinite(o.noise_sigma), "", "options.noise_sigma", "must be finite");
  HANDEY_THROW_UNLESS(
      std::isfinite(o.grazing_limit) && o.grazing_limit > 0 && o.grazing_limit <= M_PI / 2, "",
      "options.grazing_limit",
      "must be in (0, pi/2] radians, got " + std::to_string(o.grazing_limit));
  HANDEY_THROW_UNLESS(o.dropout_probability >= 0 && o.dropout_probability <= 1, "",
                      "options.dropout_probability",
                      "must be in [0, 1], got " + std::to_string(o.dropout_probability));
  HANDEY_THROW_UNLESS(std::isfinite(o.nonlinearity), "", "options.nonlinearity", "must be finite");
  HANDEY_THROW_UNLESS(std::isfinite(o.scale_error) && o.scale_error > -1, "", "options.scale_error",
                      "must be > -1, got " + std::to_string(o.scale_error));
}

}  // namespace

struct RangeFinderSim::Impl {
  std::shared_ptr<RTCDeviceTy> device;
  std::vector<WorldMesh> meshes;  // index = Embree geometry id
  double noise_sigma = 0.0;
  bool has_clutter = false;
  RTCScene full = nullptr;
  mutable std::once_flag no_clutter_once;
  mutable RTCScene no_clutter = nullptr;  // built on first use

  ~Impl() {
    if (full != nullptr) rtcReleaseScene(full);
    if (no_clutter != nullptr) rtcReleaseScene(no_clutter);
  }

  RTCScene build(bool with_clutter) const {
    RTCScene scene = rtcNewScene(device.get());
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);  // no rays slipping through shared edges
    for (size_t id = 0; id < meshes.size(); ++id) {
      const WorldMesh& mesh = meshes[id];
      if (mesh.triangles.empty() || (mesh.clutter && !with_clutter)) continue;
      RTCGeometry geometry = rtcNewGeometry(device.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                            RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                            mesh.vertices.size()));
      for (size_t i = 0; i < mesh.vertices.size(); ++i) {
        for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(mesh.vertices[i][k]);
      }
      auto* t = static_cast<unsigned*>(
          rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                  3 * sizeof(unsigned), mesh.triangles.size()));
      for (size_t i = 0; i < mesh.triangles.size(); ++i) {
        for (int k = 0; k < 3; ++k) t[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
      }
      rtcCommitGeometry(geometry);
      rtcAttachGeometryByID(scene, geometry, static_cast<unsigned>(id));
      rtcReleaseGeometry(geometry);
    }
    rtcCommitScene(scene);
    const RTCError error = rtcGetDeviceError(device.get());
    if (error != RTC_ERROR_NONE) {
      rtcReleaseScene(scene);
      throw std::runtime_error("range finder simulation: Embree scene build failed (" +
                               std::to_string(static_cast<int>(error)) + ")");
    }
    return scene;
  }

  RTCScene sceneFor(bool with_clutter) const {
    if (with_clutter || !has_clutter) return full;
    std::call_once(no_clutter_once, [this] { no_clutter = build(false); });
    return no_clutter;
  }
};

namespace {

std::vector<SimMesh> sceneMeshes(const Scene& scene) {
  std::vector<SimMesh> meshes;
  for (const Body& body : scene.bodies()) {
    HANDEY_THROW_UNLESS(body.geometry != nullptr, scene.source, "bodies." + body.name,
                        "body has no geometry");
    HANDEY_THROW_UNLESS(isFinite(body.pose), scene.source, "bodies." + body.name + ".pose",
                        "pose must be finite");
    meshes.push_back({body.geometry, body.pose, body.role == BodyRole::Clutter});
  }
  return meshes;
}

}  // namespace

RangeFinderSim::RangeFinderSim(const Scene& scene)
    : RangeFinderSim(sceneMeshes(scene), scene.range_finder.noise_sigma) {}

RangeFinderSim::RangeFinderSim(const std::vector<SimMesh>& meshes, double noise_sigma)
    : impl_(std::make_unique<Impl>()) {
  HANDEY_THROW_UNLESS(std::isfinite(noise_sigma), "", "noise_sigma", "must be finite");
  impl_->device = sharedDevice();
  impl_->noise_sigma = noise_sigma;
  for (size_t i = 0; i < meshes.size(); ++i) {
    const SimMesh& in = meshes[i];
    const std::string field = "meshes[" + std::to_string(i) + "]";
    HANDEY_THROW_UNLESS(in.geometry != nullptr, "", field, "mesh has no geometry");
    HANDEY_THROW_UNLESS(isFinite(in.pose), "", field + ".pose", "pose must be finite");
    WorldMesh mesh;
    mesh.clutter = in.clutter;
    mesh.vertices.reserve(in.geometry->vertices().size());
    for (const Eigen::Vector3d& p : in.geometry->vertices()) mesh.vertices.push_back(in.pose * p);
    mesh.triangles = in.geometry->triangles();
    impl_->has_clutter = impl_->has_clutter || (mesh.clutter && !mesh.triangles.empty());
    impl_->meshes.push_back(std::move(mesh));
  }
  impl_->full = impl_->build(true);
}

RangeFinderSim::~RangeFinderSim() = default;
RangeFinderSim::RangeFinderSim(RangeFinderSim&&) noexcept = default;
RangeFinderSim& RangeFinderSim::operator=(RangeFinderSim&&) noexcept = default;

double RangeFinderSim::sceneNoiseSigma() const { return impl_->noise_sigma; }

DepthMap RangeFinderSim::render(const CameraModel& camera, const RangeSimOptions& options) const {
  checkCamera(camera);
  checkOptions(options);
  const double sigma = options.noise_sigma < 0 ? impl_->noise_sigma : options.noise_sigma;
  const double cos_limit = std::cos(options.grazing_limit);
  const double mid = 0.5 * (camera.min_range + camera.max_range);
  const RTCScene scene = impl_->sceneFor(options.include_clutter);

  DepthMap map(camera);
  const Eigen::Matrix3d rotation = camera.pose.linear();
  const Eigen::Vector3d origin = camera.pose.translation();
  // Embree's float distance only selects the triangle; a margin keeps surfaces at max_range.
  const auto t_far = static_cast<float>(camera.max_range * 1.001 + 1e-3);

  // Turns Embree's hit into the measurement: exact distance from the double-precision
  // triangle, grazing test, range window, non-linearity and scale.
  auto measure = [&](int u, int v, const Eigen::Vector3d& d_cam, const Eigen::Vector3d& d,
                     unsigned geom_id, unsigned prim_id, float t_hit) {
    const WorldMesh& mesh = impl_->meshes[geom_id];
    const Eigen::Vector3i& tri = mesh.triangles[prim_id];
    const Eigen::Vector3d& a = mesh.vertices[tri[0]];
    const Eigen::Vector3d n = (mesh.vertices[tri[1]] - a).cross(mesh.vertices[tri[2]] - a);
    const double n_norm = n.norm();
    const double n_dot_d = n.dot(d);
    if (n_norm <= 0 || std::abs(n_dot_d) < cos_limit * n_norm) return;  // grazing
    double range = t_hit;
    if (std::abs(n_dot_d) > 1e-12 * n_norm) range = n.dot(a - origin) / n_dot_d;
    if (range < camera.min_range || range > camera.max_range) return;
    const double measured = (1.0 + options.scale_error) *
                            (range + options.nonlinearity * (range - mid) * (range - mid));
    map.at(u, v) = static_cast<float>(measured * d_cam.z());
  };
  auto directions = [&](int u, int v, Eigen::Vector3d& d_cam, Eigen::Vector3d& d) {
    d_cam = camera.unproject(u, v, 1.0).normalized();
    d = rotation * d_cam;
  };

  // Packets of 8 neighbouring pixels are coherent rays: about twice the single-ray speed.
  const bool packets =
      rtcGetDeviceProperty(impl_->device.get(), RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED) != 0;
  // Each pixel's ray is cast and measured on its own: bands of rows on the task pool give the
  // same map whatever the threads (isolated: a waiting thread takes none of a caller's tasks).
  auto castRows = [&](int v_begin, int v_end) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    if (packets) {
      context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
      constexpr int kPacket = 8;
      Eigen::Vector3d d_cam[kPacket], d[kPacket];
      for (int v = v_begin; v < v_end; ++v) {
        for (int u0 = 0; u0 < camera.width; u0 += kPacket) {
          alignas(32) int valid[kPacket];
          alignas(32) RTCRayHit8 rh;
          for (int i = 0; i < kPacket; ++i) {
            const int u = u0 + i;
            valid[i] = u < camera.width ? -1 : 0;
            directions(std::min(u, camera.width - 1), v, d_cam[i], d[i]);
            rh.ray.org_x[i] = static_cast<float>(origin.x());
            rh.ray.org_y[i] = static_cast<float>(origin.y());
            rh.ray.org_z[i] = static_cast<float>(origin.z());
            rh.ray.dir_x[i] = static_cast<float>(d[i].x());
            rh.ray.dir_y[i] = static_cast<float>(d[i].y());
            rh.ray.dir_z[i] = static_cast<float>(d[i].z());
            rh.ray.tnear[i] = 0.0f;
            rh.ray.tfar[i] = t_far;
            rh.ray.time[i] = 0.0f;
            rh.ray.mask[i] = 0xFFFFFFFFu;
            rh.ray.id[i] = 0;
            rh.ray.flags[i] = 0;
            rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
          }
          rtcIntersect8(valid, scene, &context, &rh);
          for (int i = 0; i < kPacket && u0 + i < camera.width; ++i) {
            if (rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) continue;
            measure(u0 + i, v, d_cam[i], d[i], rh.hit.geomID[i], rh.hit.primID[i], rh.ray.tfar[i]);
          }
        }
      }
    } else {
      for (int v = v_begin; v < v_end; ++v) {
        for (int u = 0; u < camera.width; ++u) {
          Eigen::Vector3d d_cam, d;
          directions(u, v, d_cam, d);
          RTCRayHit rh;
          rh.ray.org_x = static_cast<float>(origin.x());
          rh.ray.org_y = static_cast<float>(origin.y());
          rh.ray.org_z = static_cast<float>(origin.z());
          rh.ray.dir_x = static_cast<float>(d.x());
          rh.ray.dir_y = static_cast<float>(d.y());
          rh.ray.dir_z = static_cast<float>(d.z());
          rh.ray.tnear = 0.0f;
          rh.ray.tfar = t_far;
          rh.ray.time = 0.0f;
          rh.ray.mask = 0xFFFFFFFFu;
          rh.ray.id = 0;
          rh.ray.flags = 0;
          rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
          rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
          rtcIntersect1(scene, &context, &rh);
          if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
          measure(u, v, d_cam, d, rh.hit.geomID, rh.hit.primID, rh.ray.tfar);
        }
      }
    }
  };
  tbb::this_task_arena::isolate([&] {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, camera.height, 8),
        [&](const tbb::blocked_range<int>& rows) { castRows(rows.begin(), rows.end()); });
  });

  // Random effects in a second pass, pixel by pixel in row-major order, so the stream of
  // draws (hence the map) depends only on the seed and the geometry.
  if (sigma > 0 || options.dropout_probability > 0) {
    std::mt19937_64 rng(options.seed);
    std::normal_distribution<double> noise(0.0, sigma > 0 ? sigma : 1.0);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    for (float& depth : map.data()) {
      if (depth <= 0.0f) continue;
      if (options.dropout_probability > 0 && uniform(rng) < options.dropout_probability) {
        depth = 0.0f;
        continue;
      }
      if (sigma > 0) depth = static_cast<float>(depth + noise(rng));
    }
  }
  for (float& depth : map.data()) {
    if (!(depth > 0.0f)) depth = 0.0f;
  }
  return map;
}

std::vector<SimMesh> movedBy(const std::vector<SimMesh>& solids, const Pose& motion) {
  std::vector<SimMesh> out = solids;
  for (SimMesh& solid : out) solid.pose = motion * solid.pose;
  return out;
}

CameraModel cropToSolids(const CameraModel& camera, const std::vector<SimMesh>& solids) {
  const Pose world_to_camera = camera.pose.inverse();
  double u_min = std::numeric_limits<double>::infinity(), v_min = u_min;
  double u_max = -u_min, v_max = -u_min;
  for (const SimMesh& solid : solids) {
    HANDEY_REQUIRE(solid.geometry != nullptr, "a solid without geometry");
    for (const Eigen::Vector3d& p : solid.geometry->vertices()) {
      const Eigen::Vector3d c = world_to_camera * (solid.pose * p);
      if (!(c.z() > 1e-6)) return camera;
      const Eigen::Vector2d uv = camera.project(c);
      u_min = std::min(u_min, uv.x());
      u_max = std::max(u_max, uv.x());
      v_min = std::min(v_min, uv.y());
      v_max = std::max(v_max, uv.y());
    }
  }
  CameraModel crop = camera;
  if (!(u_max >= u_min)) {  // no vertex at all
    crop.width = crop.height = 1;
    crop.cx = -1e6;
    return crop;
  }
  // Clamped in double first: a vertex just in front of the camera projects far outside.
  const double w = camera.width, h = camera.height;
  const int u0 = static_cast<int>(std::clamp(std::floor(u_min) - 2, 0.0, w));
  const int v0 = static_cast<int>(std::clamp(std::floor(v_min) - 2, 0.0, h));
  const int u1 = static_cast<int>(std::clamp(std::ceil(u_max) + 2, -1.0, w - 1));
  const int v1 = static_cast<int>(std::clamp(std::ceil(v_max) + 2, -1.0, h - 1));
  if (u1 < u0 || v1 < v0) {  // outside the image: a one-pixel window that sees nothing of them
    crop.width = crop.height = 1;
    crop.cx = -1e6;
    return crop;
  }
  crop.width = u1 - u0 + 1;
  crop.height = v1 - v0 + 1;
  crop.cx = camera.cx - u0;
  crop.cy = camera.cy - v0;
  return crop;
}

DepthMap renderDepth(const Scene& scene, const CameraModel& camera,
                     const RangeSimOptions& options) {
  return RangeFinderSim(scene).render(camera, options);
}

}  // namespace handey
