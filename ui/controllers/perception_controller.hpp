#pragma once
// The perception panel's behaviour: a depth map (simulated from the scene or
// read from a file) shown in false colour with its range, the depth under the cursor, the
// segments extracted from it and, once the part is located, the model's edges projected at the
// located pose, the matched ones told from the rest. No widgets: the view draws what this gives.

#include <Eigen/Core>
#include <QColor>
#include <QImage>
#include <QObject>
#include <QPointF>
#include <QString>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/common/pose.hpp"
#include "core/perception/depth_map.hpp"
#include "core/perception/localizer.hpp"
#include "core/world/scene.hpp"

namespace handey {

class PerceptionController : public QObject {
  Q_OBJECT

 public:
  /// A line in the image (pixels, u right, v down).
  struct ImageLine {
    QPointF a, b;
    bool matched = false;  ///< a scene segment matched to a model edge, or a matched model edge
    int index = -1;        ///< the segment's or the model edge's index
  };

  explicit PerceptionController(QObject* parent = nullptr);

  bool hasMap() const { return map_.has_value(); }
  /// Valid while hasMap().
  const DepthMap& map() const { return *map_; }
  /// Depth range of the returns (m), the ends of the colour bar; 0 and 0 without returns.
  double minDepth() const { return min_depth_; }
  double maxDepth() const { return max_depth_; }
  /// The map in false colour (near = warm, far = cold, no return = black), ARGB32.
  QImage falseColour() const;
  /// The colour of a depth at fraction t of the range (0 = nearest).
  static QColor colourAt(double t);
  /// A vertical colour bar, nearest at the top.
  QImage colourBar(int width, int height) const;
  /// Depth (m) at pixel (u, v), nothing outside the image or without a return.
  std::optional<double> depthAt(int u, int v) const;

  /// The segments of the last locate (or of the map, once extracted), in pixels.
  const std::vector<ImageLine>& segments() const { return segments_; }
  /// The model's edges at the located pose, in pixels (edges behind the camera left out).
  const std::vector<ImageLine>& modelEdges() const { return model_edges_; }
  bool isLocated() const { return report_.has_value() && report_->found; }
  /// Meaningful when isLocated().
  Pose locatedPose() const;
  double score() const { return report_ ? report_->best.score : 0.0; }
  /// Other poses that score as well (world), for the operator to compare.
  std::vector<Pose> alternatives() const;
  /// Why the part was not found ("" when it was or nothing was tried).
  QString notFoundReason() const;
  /// When the alternatives hold poses the map cannot tell apart: how a second look would (the
  /// turn of the part before the range finder), or that none would. "" otherwise.
  QString secondLookAdvice() const { return second_look_advice_; }
  /// The table the last located map shows against the scene's, when out of place (a
  /// depth-scale error, a moved camera): the discrepancy in words; "" when within the limits.
  QString calibrationWarning() const { return calibration_warning_; }
  /// The depth noise the last locate used (m): measured on the map, or the scene's figure.
  double noiseUsed() const { return noise_used_; }

 public slots:
  /// Renders the scene's range finder (clutter included) with the given seed.
  bool acquire(const Scene& scene, std::uint64_t seed = 1);
  /// Reads a 16-bit PNG depth map and its camera JSON; errors name the file.
  bool loadDepth(const QString& png_path, const QString& camera_path);
  /// Locates `part` of the scene in the map (the V-area, resting on the table).
  bool locate(const Scene& scene, const QString& part);
  /// Forgets the map and the located pose (the world they were of has changed): mapChanged.
  void clear();

 signals:
  void mapChanged();
  void locateFinished(bool found, double score);
  void errorOccurred(const QString& message);

 private:
  void setMap(DepthMap map);

  std::optional<DepthMap> map_;
  double min_depth_ = 0.0, max_depth_ = 0.0;
  std::optional<LocateReport> report_;
  PolyhedronPtr model_;
  std::vector<ImageLine> segments_;
  std::vector<ImageLine> model_edges_;
  QString second_look_advice_;
  QString calibration_warning_;
  double noise_used_ = 0.0;
};

}  // namespace handey
