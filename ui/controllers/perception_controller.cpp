#include "ui/controllers/perception_controller.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include "core/common/error.hpp"
#include "core/perception/depth_io.hpp"
#include "core/perception/map_quality.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/perception/second_look.hpp"

namespace handey {
namespace {

QPointF pixel(const CameraModel& camera, const Eigen::Vector3d& p_camera) {
  const Eigen::Vector2d uv = camera.project(p_camera);
  return {uv.x(), uv.y()};
}

}  // namespace

PerceptionController::PerceptionController(QObject* parent) : QObject(parent) {}

QColor PerceptionController::colourAt(double t) {
  // Red (near), yellow, green, cyan, blue (far): five stops, linear between.
  static const std::array<std::array<double, 3>, 5> stops = {{{0.86, 0.13, 0.10},
                                                              {0.98, 0.85, 0.20},
                                                              {0.30, 0.78, 0.35},
                                                              {0.20, 0.75, 0.85},
                                                              {0.15, 0.25, 0.75}}};
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * (stops.size() - 1);
  const size_t k = std::min(static_cast<size_t>(t), stops.size() - 2);
  const double f = t - static_cast<double>(k);
  std::array<int, 3> c{};
  for (int i = 0; i < 3; ++i) {
    c[static_cast<size_t>(i)] =
        static_cast<int>(std::lround(255.0 * ((1 - f) * stops[k][static_cast<size_t>(i)] +
                                              f * stops[k + 1][static_cast<size_t>(i)])));
  }
  return QColor(c[0], c[1], c[2]);
}

void PerceptionController::clear() {
  map_.reset();
  min_depth_ = max_depth_ = 0.0;
  report_.reset();
  segments_.clear();
  model_edges_.clear();
  second_look_advice_.clear();
  emit mapChanged();
}

void PerceptionController::setMap(DepthMap map) {
  min_depth_ = 0.0;
  max_depth_ = 0.0;
  bool first = true;
  for (float d : map.data()) {
    if (!(d > 0.0f)) continue;
    if (first) {
      min_depth_ = max_depth_ = d;
      first = false;
    }
    min_depth_ = std::min(min_depth_, static_cast<double>(d));
    max_depth_ = std::max(max_depth_, static_cast<double>(d));
  }
  map_ = std::move(map);
  report_.reset();
  segments_.clear();
  model_edges_.clear();
  emit mapChanged();
}

QImage PerceptionController::falseColour() const {
  if (!map_) return {};
  QImage image(map_->width(), map_->height(), QImage::Format_ARGB32);
  const double span = std::max(max_depth_ - min_depth_, 1e-9);
  for (int v = 0; v < map_->height(); ++v) {
    auto* row = reinterpret_cast<QRgb*>(image.scanLine(v));
    for (int u = 0; u < map_->width(); ++u) {
      const float d = map_->at(u, v);
      row[u] = d > 0.0f ? colourAt((d - min_depth_) / span).rgb() : qRgb(0, 0, 0);
    }
  }
  return image;
}

QImage PerceptionController::colourBar(int width, int height) const {
  QImage image(std::max(width, 1), std::max(height, 1), QImage::Format_ARGB32);
  for (int y = 0; y < image.height(); ++y) {
    const QRgb c = colourAt(image.height() > 1 ? double(y) / (image.height() - 1) : 0.0).rgb();
    auto* row = reinterpret_cast<QRgb*>(image.scanLine(y));
    for (int x = 0; x < image.width(); ++x) row[x] = c;
  }
  return image;
}

std::optional<double> PerceptionController::depthAt(int u, int v) const {
  if (!map_ || u < 0 || v < 0 || u >= map_->width() || v >= map_->height()) return std::nullopt;
  const float d = map_->at(u, v);
  if (!(d > 0.0f)) return std::nullopt;
  return static_cast<double>(d);
}

Pose PerceptionController::locatedPose() const {
  return isLocated() ? report_->best.model_in_world : Pose::Identity();
}

std::vector<Pose> PerceptionController::alternatives() const {
  std::vector<Pose> out;
  if (!report_) return out;
  for (const PoseHypothesis& h : report_->alternatives) out.push_back(h.model_in_world);
  return out;
}

QString PerceptionController::notFoundReason() const {
  return report_ && !report_->found ? QString::fromStdString(report_->stage.reason) : QString();
}

bool PerceptionController::acquire(const Scene& scene, std::uint64_t seed) {
  try {
    RangeSimOptions options;
    options.seed = seed;
    setMap(renderDepth(scene, CameraModel::fromRangeFinder(scene.range_finder), options));
    return true;
  } catch (const std::exception& e) {
    emit errorOccurred(QString::fromStdString(e.what()));
    return false;
  }
}

bool PerceptionController::loadDepth(const QString& png_path, const QString& camera_path) {
  try {
    setMap(readDepthPng(png_path.toStdString(), camera_path.toStdString()));
    return true;
  } catch (const std::exception& e) {
    emit errorOccurred(QString::fromStdString(e.what()));
    return false;
  }
}

namespace {

// What a second look would do for the poses the map leaves open (second_look.hpp).
QString adviseSecondLook(const Scene& scene, const Localizer& localizer, const LocateReport& report,
                         const DepthMap& map, const SearchRegion& region) {
  if (!report.found || report.alternatives.empty()) return QString();
  const std::vector<Pose> candidates = lookCandidates(report);
  const int distinct = distinctPoses(candidates, localizer.symmetries());
  if (distinct < 2) return QString();
  const SecondLookOptions options =
      lookOptionsFor(scene, localizer, map, region, candidates.front());
  const SecondLookPlan plan = planSecondLook(localizer, candidates, map.camera(), options);
  if (!plan.informative) {
    return PerceptionController::tr(
               "The map cannot tell %1 distinct poses apart, and no turn of the part that the "
               "arm can show the range finder would show the difference.")
        .arg(distinct);
  }
  return PerceptionController::tr(
             "The map cannot tell %1 distinct poses apart: lifted above the V-area and given a "
             "%2 (one the arm can reach), the part would show the range finder which (%3 of %4 "
             "pairs differ there).")
      .arg(distinct)
      .arg(QString::fromStdString(plan.turn))
      .arg(plan.pairs_told_apart)
      .arg(plan.pairs);
}

}  // namespace

bool PerceptionController::locate(const Scene& scene, const QString& part) {
  if (!map_) {
    emit errorOccurred(tr("no depth map: acquire or open one first"));
    return false;
  }
  const Body* body = scene.findBody(part.toStdString());
  if (body == nullptr || body->role != BodyRole::Part || !body->geometry) {
    emit errorOccurred(tr("'%1' is not a part of the scene").arg(part));
    return false;
  }
  try {
    LocateOptions options;
    // The map's own noise; the scene's figure where the map is too broken up to measure.
    const NoiseEstimate noise = estimateDepthNoise(*map_);
    options.noise_sigma = std::max(noise.ok ? noise.sigma : scene.range_finder.noise_sigma, 5e-4);
    noise_used_ = options.noise_sigma;
    const TableCheck table = checkTable(*map_, scene);
    calibration_warning_ = table.warn ? QString::fromStdString(table.message) : QString();
    options.use_region = true;
    options.region = {scene.v_area.min, scene.v_area.max};
    options.resting_on_support = true;
    const Localizer localizer(body->geometry);
    report_ = localizer.locate(*map_, options);
    model_ = body->geometry;
    second_look_advice_ = adviseSecondLook(scene, localizer, *report_, *map_, options.region);
  } catch (const std::exception& e) {
    emit errorOccurred(QString::fromStdString(e.what()));
    return false;
  }
  const CameraModel& camera = map_->camera();
  std::set<int> matched_segments, matched_edges;
  if (report_->found) {
    for (const SegmentMatch& m : report_->best.matches) {
      matched_segments.insert(m.segment);
      matched_edges.insert(m.edge);
    }
  }
  segments_.clear();
  for (size_t k = 0; k < report_->segments.size(); ++k) {
    const Segment3& s = report_->segments[k];
    if (!(s.p0.z() > 0.0) || !(s.p1.z() > 0.0)) continue;
    segments_.push_back({pixel(camera, s.p0), pixel(camera, s.p1),
                         matched_segments.count(static_cast<int>(k)) > 0, static_cast<int>(k)});
  }
  model_edges_.clear();
  if (report_->found) {
    const Pose& pose = report_->best.model_in_camera;
    for (const Edge& e : model_->edges()) {
      const Eigen::Vector3d a = pose * e.p0, b = pose * e.p1;
      if (!(a.z() > 0.0) || !(b.z() > 0.0)) continue;
      model_edges_.push_back(
          {pixel(camera, a), pixel(camera, b), matched_edges.count(e.index) > 0, e.index});
    }
  }
  emit locateFinished(report_->found, report_->found ? report_->best.score : 0.0);
  return report_->found;
}

}  // namespace handey
