// SceneRenderer's overlays: the faces picking names (hover, picks, conflicts), ghosts of a
// body at another pose, arrows for free degrees of freedom and plan markers. Everything here
// is drawn over the workcell, is never picked, and is cheap to change (no rebuild of the scene).

#include <vtkActor.h>
#include <vtkAppendPolyData.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellLocator.h>
#include <vtkCellPicker.h>
#include <vtkConeSource.h>
#include <vtkCoordinate.h>
#include <vtkDataArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkSphereSource.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkTubeFilter.h>
#include <vtkUnsignedCharArray.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "ui/render/polydata.hpp"
#include "ui/render/render_helpers.hpp"
#include "ui/render/scene_renderer.hpp"

namespace handey {
namespace {

const Eigen::Vector3d kHoverColor(1.0, 0.93, 0.15);
const Eigen::Vector3d kConflictColor(1.0, 0.12, 0.12);
const Eigen::Vector3d kTranslationColor(0.15, 0.75, 1.0);
const Eigen::Vector3d kRotationColor(1.0, 0.55, 0.1);

// A face's triangles and outline, lifted along its normal so it is drawn over the body's own
// surface without z-fighting (a tenth of a percent of the body's size, at least 0.1 mm).
vtkSmartPointer<vtkPolyData> facePolyData(const Polyhedron& poly, const Face& face) {
  const double diagonal = poly.bounds().isEmpty() ? 0.1 : poly.bounds().diagonal().norm();
  const Eigen::Vector3d lift = face.normal * std::clamp(1e-3 * diagonal, 1e-4, 2e-3);
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToDouble();
  auto polys = vtkSmartPointer<vtkCellArray>::New();
  auto lines = vtkSmartPointer<vtkCellArray>::New();
  std::map<int, vtkIdType> point_of;
  const auto point = [&](int vertex) {
    auto found = point_of.find(vertex);
    if (found != point_of.end()) return found->second;
    const Eigen::Vector3d p = poly.vertices()[vertex] + lift;
    const vtkIdType id = points->InsertNextPoint(p.data());
    point_of.emplace(vertex, id);
    return id;
  };
  for (int t : face.triangles) {
    if (t < 0 || t >= static_cast<int>(poly.triangles().size())) continue;
    const Eigen::Vector3i& tri = poly.triangles()[t];
    const vtkIdType ids[3] = {point(tri[0]), point(tri[1]), point(tri[2])};
    polys->InsertNextCell(3, ids);
  }
  for (const Loop& loop : face.outline) {
    if (loop.size() < 2) continue;
    lines->InsertNextCell(static_cast<vtkIdType>(loop.size() + 1));
    vtkIdType first = -1;
    for (const Eigen::Vector3d& v : loop) {
      const Eigen::Vector3d p = v + lift;
      const vtkIdType id = points->InsertNextPoint(p.data());
      if (first < 0) first = id;
      lines->InsertCellPoint(id);
    }
    lines->InsertCellPoint(first);
  }
  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points);
  data->SetPolys(polys);
  data->SetLines(lines);
  return data;
}

vtkSmartPointer<vtkActor> surfaceActor(vtkPolyData* data, const Eigen::Vector3d& color,
                                       double opacity) {
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(data);
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  vtkProperty* property = actor->GetProperty();
  property->SetColor(color.x(), color.y(), color.z());
  property->SetOpacity(opacity);
  property->SetAmbient(0.45);
  property->SetDiffuse(0.6);
  property->SetInterpolationToFlat();
  actor->PickableOff();
  return actor;
}

vtkSmartPointer<vtkPolyData> cone(const Eigen::Vector3d& tip, const Eigen::Vector3d& direction,
                                  double height, double radius) {
  vtkNew<vtkConeSource> source;
  const Eigen::Vector3d centre = tip - direction.normalized() * (0.5 * height);
  source->SetCenter(centre.data());
  source->SetDirection(direction.data());
  source->SetHeight(height);
  source->SetRadius(radius);
  source->SetResolution(20);
  source->Update();
  return source->GetOutput();
}

vtkSmartPointer<vtkPolyData> tube(const std::vector<Eigen::Vector3d>& path, double radius) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToDouble();
  auto lines = vtkSmartPointer<vtkCellArray>::New();
  lines->InsertNextCell(static_cast<vtkIdType>(path.size()));
  for (const Eigen::Vector3d& p : path) lines->InsertCellPoint(points->InsertNextPoint(p.data()));
  auto polyline = vtkSmartPointer<vtkPolyData>::New();
  polyline->SetPoints(points);
  polyline->SetLines(lines);
  vtkNew<vtkTubeFilter> filter;
  filter->SetInputData(polyline);
  filter->SetRadius(radius);
  filter->SetNumberOfSides(12);
  filter->CappingOn();
  filter->Update();
  return filter->GetOutput();
}

vtkSmartPointer<vtkPolyData> append(const std::vector<vtkSmartPointer<vtkPolyData>>& parts) {
  vtkNew<vtkAppendPolyData> join;
  for (const auto& part : parts) join->AddInputData(part);
  join->Update();
  return join->GetOutput();
}

// Two unit axes perpendicular to `n` and to each other.
void perpendicular(const Eigen::Vector3d& n, Eigen::Vector3d* u, Eigen::Vector3d* v) {
  const Eigen::Vector3d helper =
      std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  *u = helper.cross(n).normalized();
  *v = n.cross(*u);
}

Eigen::Vector3d markerColor(SceneRenderer::Marker::Kind kind) {
  switch (kind) {
    case SceneRenderer::Marker::Kind::Grasp:
      return {0.2, 0.9, 0.35};
    case SceneRenderer::Marker::Kind::RegraspPlacement:
      return {1.0, 0.7, 0.1};
    case SceneRenderer::Marker::Kind::Placement:
      break;
  }
  return {0.35, 0.6, 1.0};
}

}  // namespace

void SceneRenderer::addOverlayProp(vtkProp* prop, const std::string& name) {
  prop->PickableOff();
  renderer_->AddViewProp(prop);
  props_.emplace_back(prop);
  PropInfo info;
  info.kind = PropInfo::Kind::Annotation;
  info.name = name;
  info_[prop] = info;
}

void SceneRenderer::removeOverlayProp(vtkProp* prop) {
  if (!prop) return;
  renderer_->RemoveViewProp(prop);
  info_.erase(prop);
  props_.erase(std::remove_if(props_.begin(), props_.end(),
                              [prop](const vtkSmartPointer<vtkProp>& p) { return p == prop; }),
               props_.end());
}

// --- picking ---

void SceneRenderer::setPickable(std::vector<std::string> bodies) {
  pickable_ = std::move(bodies);
  rebuildFacePickList();
  if (auto hover = hoveredFace(); hover && !isPickable(hover->first)) clearHover();
}

bool SceneRenderer::isPickable(const std::string& body) const {
  auto actor = body_actors_.find(body);
  if (actor == body_actors_.end()) return false;
  const PropInfo* info = infoOf(actor->second);
  if (!info || info->role == BodyRole::Clutter) return false;
  return pickable_.empty() ||
         std::find(pickable_.begin(), pickable_.end(), body) != pickable_.end();
}

void SceneRenderer::rebuildFacePickList() {
  face_picker_->InitializePickList();
  face_picker_->RemoveAllLocators();
  // With every body pickable, everything solid can hide a face (clutter is drawn see-through,
  // so it is looked through). Once the parts of a relation are chosen, only they are: the
  // operator points at A's and B's faces through the table, the arm or anything else, so a
  // face resting on the table can be picked from below.
  std::vector<vtkActor*> solid;
  for (const auto& [name, actor] : body_actors_) {
    const PropInfo* info = infoOf(actor);
    if (info && info->role != BodyRole::Clutter && isPickable(name)) solid.push_back(actor);
  }
  if (pickable_.empty()) {
    solid.insert(solid.end(), arm_actors_.begin(), arm_actors_.end());
    solid.insert(solid.end(), gripper_actors_.begin(), gripper_actors_.end());
  }
  for (vtkActor* actor : solid) {
    face_picker_->AddPickList(actor);
    // A locator per mesh keeps a pick fast enough to follow the cursor over big arm meshes.
    if (auto* data = vtkPolyData::SafeDownCast(actor->GetMapper()->GetInput())) {
      if (data->GetNumberOfCells() > 200) {
        vtkNew<vtkCellLocator> locator;
        locator->SetDataSet(data);
        locator->BuildLocator();
        face_picker_->AddLocator(locator);
      }
    }
  }
}

std::optional<PickHit> SceneRenderer::pickFace(double x, double y) const {
  if (!renderer_->GetRenderWindow()) return std::nullopt;
  if (!face_picker_->Pick(x, y, 0.0, renderer_)) return std::nullopt;
  const PropInfo* info = infoOf(face_picker_->GetActor());
  if (!info || info->kind != PropInfo::Kind::Body || !isPickable(info->name)) return std::nullopt;
  PickHit hit;
  hit.info = *info;
  double p[3];
  face_picker_->GetPickPosition(p);
  hit.point = Eigen::Vector3d(p[0], p[1], p[2]);
  const vtkIdType cell = face_picker_->GetCellId();
  if (auto* data = vtkPolyData::SafeDownCast(face_picker_->GetDataSet())) {
    if (vtkDataArray* faces = data->GetCellData()->GetArray(kFaceIndexArray)) {
      if (cell >= 0 && cell < faces->GetNumberOfTuples()) {
        hit.face = static_cast<int>(faces->GetTuple1(cell));
      }
    }
  }
  if (hit.face < 0) return std::nullopt;
  return hit;
}

// --- body poses ---

void SceneRenderer::setBodyPose(const std::string& name, const Pose& pose) {
  auto found = body_actors_.find(name);
  if (found == body_actors_.end()) return;
  body_poses_[name] = pose;
  auto matrix = toVtk(pose);
  found->second->SetUserMatrix(matrix);
  for (vtkActor* edges : body_edge_actors_[name]) edges->SetUserMatrix(matrix);
  for (auto& [key, overlay] : face_overlays_) {
    for (std::size_t i = 0; i < overlay.faces.size(); ++i) {
      if (overlay.faces[i].first == name) overlay.actors[i]->SetUserMatrix(matrix);
    }
  }
}

std::optional<Pose> SceneRenderer::bodyPose(const std::string& name) const {
  auto found = body_poses_.find(name);
  if (found == body_poses_.end()) return std::nullopt;
  return found->second;
}

PolyhedronPtr SceneRenderer::bodyGeometry(const std::string& name) const {
  auto found = body_actors_.find(name);
  if (found == body_actors_.end()) return nullptr;
  const PropInfo* info = infoOf(found->second);
  return info ? info->geometry : nullptr;
}

// --- face overlays ---

void SceneRenderer::setFaceOverlay(const std::string& key, const std::vector<FaceRef>& faces,
                                   const Eigen::Vector3d& color, double opacity) {
  clearFaceOverlay(key);
  FaceOverlay overlay;
  for (const FaceRef& ref : faces) {
    const PolyhedronPtr geometry = bodyGeometry(ref.first);
    if (!geometry || ref.second < 0 || ref.second >= static_cast<int>(geometry->faces().size())) {
      continue;
    }
    auto actor =
        surfaceActor(facePolyData(*geometry, geometry->faces()[ref.second]), color, opacity);
    actor->GetProperty()->SetLineWidth(3.0f);
    actor->GetProperty()->SetEdgeColor(color.x(), color.y(), color.z());
    if (auto pose = bodyPose(ref.first)) actor->SetUserMatrix(toVtk(*pose));
    addOverlayProp(actor, "face_overlay:" + key);
    overlay.faces.push_back(ref);
    overlay.actors.push_back(actor);
  }
  if (!overlay.faces.empty()) face_overlays_[key] = std::move(overlay);
}

void SceneRenderer::clearFaceOverlay(const std::string& key) {
  auto found = face_overlays_.find(key);
  if (found == face_overlays_.end()) return;
  for (auto& actor : found->second.actors) removeOverlayProp(actor);
  face_overlays_.erase(found);
}

std::vector<SceneRenderer::FaceRef> SceneRenderer::faceOverlay(const std::string& key) const {
  auto found = face_overlays_.find(key);
  return found == face_overlays_.end() ? std::vector<FaceRef>{} : found->second.faces;
}

std::vector<vtkActor*> SceneRenderer::faceOverlayActors(const std::string& key) const {
  std::vector<vtkActor*> actors;
  auto found = face_overlays_.find(key);
  if (found == face_overlays_.end()) return actors;
  for (const auto& actor : found->second.actors) actors.push_back(actor);
  return actors;
}

void SceneRenderer::highlightFace(const std::string& body, int face) {
  if (hoveredFace() == std::optional<FaceRef>(FaceRef(body, face))) return;
  setFaceOverlay("hover", {{body, face}}, kHoverColor, 0.85);
}

void SceneRenderer::clearHover() { clearFaceOverlay("hover"); }

std::optional<SceneRenderer::FaceRef> SceneRenderer::hoveredFace() const {
  const std::vector<FaceRef> faces = faceOverlay("hover");
  if (faces.empty()) return std::nullopt;
  return faces.front();
}

void SceneRenderer::setConflictFaces(const std::vector<FaceRef>& faces) {
  setFaceOverlay("conflict", faces, kConflictColor, 0.8);
}

// --- ghosts ---

void SceneRenderer::setGhost(const std::string& key, const std::string& body, const Pose& pose,
                             const Eigen::Vector3d& color, double opacity) {
  const PolyhedronPtr geometry = bodyGeometry(body);
  if (!geometry) return;
  auto found = ghosts_.find(key);
  if (found == ghosts_.end() || found->second.body != body) {
    clearGhost(key);
    Ghost ghost;
    ghost.body = body;
    ghost.surface = surfaceActor(toPolyData(*geometry), color, opacity);
    ghost.edges = lineActor(creaseEdges(*geometry), color, 2.0);
    addOverlayProp(ghost.surface, "ghost:" + key);
    addOverlayProp(ghost.edges, "ghost_edges:" + key);
    found = ghosts_.emplace(key, std::move(ghost)).first;
  }
  Ghost& ghost = found->second;
  ghost.surface->GetProperty()->SetColor(color.x(), color.y(), color.z());
  ghost.surface->GetProperty()->SetOpacity(opacity);
  ghost.edges->GetProperty()->SetColor(color.x(), color.y(), color.z());
  auto matrix = toVtk(pose);
  ghost.surface->SetUserMatrix(matrix);
  ghost.edges->SetUserMatrix(matrix);
}

void SceneRenderer::clearGhost(const std::string& key) {
  auto found = ghosts_.find(key);
  if (found == ghosts_.end()) return;
  removeOverlayProp(found->second.surface);
  removeOverlayProp(found->second.edges);
  ghosts_.erase(found);
}

void SceneRenderer::setArmGhost(const Eigen::VectorXd& q, double gripper_opening,
                                const Eigen::Vector3d& color, double opacity) {
  if (!arm_ || q.size() != arm_->dof()) return;
  const std::size_t n = arm_actors_.size() + gripper_actors_.size();
  if (arm_ghost_.size() != n) {
    clearArmGhost();
    // The same geometry as the drawn arm (its mappers shared), translucent.
    for (std::size_t i = 0; i < n; ++i) {
      vtkActor* drawn =
          i < arm_actors_.size() ? arm_actors_[i] : gripper_actors_[i - arm_actors_.size()];
      auto ghost = vtkSmartPointer<vtkActor>::New();
      ghost->SetMapper(drawn->GetMapper());
      addOverlayProp(ghost, "arm_ghost");
      arm_ghost_.push_back(ghost);
    }
  }
  for (const auto& ghost : arm_ghost_) {
    ghost->GetProperty()->SetColor(color.x(), color.y(), color.z());
    ghost->GetProperty()->SetOpacity(opacity);
  }
  const std::vector<Pose> link_poses = arm_->linkPoses(q);
  for (std::size_t i = 0; i < arm_actors_.size(); ++i) {
    const auto& [link, origin] = arm_geometry_[i];
    if (link < 0 || link >= static_cast<int>(link_poses.size())) continue;
    arm_ghost_[i]->SetUserMatrix(toVtk(link_poses[link] * origin));
  }
  if (!gripper_) return;
  const Pose frame = arm_->toolPose(q) * gripper_->mountPose();
  const double opening = std::isfinite(gripper_opening) ? gripper_->clampOpening(gripper_opening)
                                                        : gripper_->openingMax();
  for (std::size_t i = 0; i < gripper_actors_.size(); ++i) {
    arm_ghost_[arm_actors_.size() + i]->SetUserMatrix(
        toVtk(frame * gripper_->boxPose(static_cast<int>(i), opening)));
  }
}

void SceneRenderer::clearArmGhost() {
  for (const auto& ghost : arm_ghost_) removeOverlayProp(ghost);
  arm_ghost_.clear();
}

vtkActor* SceneRenderer::ghostActor(const std::string& key) const {
  auto found = ghosts_.find(key);
  return found == ghosts_.end() ? nullptr : found->second.surface.Get();
}

// --- freedom arrows ---

void SceneRenderer::setFreedomArrows(const Pose& frame, const std::vector<FreeDof>& free_dof,
                                     const Eigen::Vector3d& anchor, double length) {
  clearFreedomArrows();
  const double l = length > 0 ? length : 0.06;
  for (const FreeDof& dof : free_dof) {
    const Eigen::Vector3d axis = (frame.linear() * dof.axis).normalized();
    if (!axis.allFinite()) continue;
    vtkSmartPointer<vtkPolyData> glyph;
    Eigen::Vector3d color;
    if (dof.kind == FreeDof::Kind::Translation) {
      // A double arrow: A may slide either way.
      const Eigen::Vector3d a = anchor - axis * (0.5 * l), b = anchor + axis * (0.5 * l);
      const double head = 0.22 * l;
      glyph = append({tube({a + axis * head, b - axis * head}, 0.025 * l),
                      cone(b, axis, head, 0.08 * l), cone(a, -axis, head, 0.08 * l)});
      color = kTranslationColor;
    } else {
      // A ring about the axis, where the axis passes nearest A, with an arrowhead at its end.
      const Eigen::Vector3d point = frame * dof.point;
      const Eigen::Vector3d centre = point + axis * (anchor - point).dot(axis);
      Eigen::Vector3d u, v;
      perpendicular(axis, &u, &v);
      const double radius = 0.4 * l;
      const double sweep = 1.7 * M_PI;
      std::vector<Eigen::Vector3d> arc;
      for (int i = 0; i <= 48; ++i) {
        const double t = sweep * i / 48.0;
        arc.push_back(centre + radius * (std::cos(t) * u + std::sin(t) * v));
      }
      const Eigen::Vector3d tangent = -std::sin(sweep) * u + std::cos(sweep) * v;
      const double head = 0.2 * l;
      glyph =
          append({tube(arc, 0.025 * l), cone(arc.back() + tangent * head, tangent, head, 0.08 * l),
                  tube({centre - axis * (0.6 * l), centre + axis * (0.6 * l)}, 0.01 * l)});
      color = kRotationColor;
    }
    auto actor = surfaceActor(glyph, color, 1.0);
    actor->GetProperty()->SetInterpolationToGouraud();
    addOverlayProp(actor, "freedom_arrow");
    arrow_props_.push_back(actor);
    arrow_actors_.push_back(actor);
  }
}

void SceneRenderer::clearFreedomArrows() {
  for (auto& actor : arrow_props_) removeOverlayProp(actor);
  arrow_props_.clear();
  arrow_actors_.clear();
}

// --- plan markers ---

void SceneRenderer::setMarkers(const std::vector<Marker>& markers, double size) {
  clearMarkers();
  const double s = size > 0 ? size : 0.04;
  for (const Marker& marker : markers) {
    const Eigen::Vector3d color = markerColor(marker.kind);
    const Eigen::Vector3d origin = marker.pose.translation();
    // The part frame's axes (x red, y green, z blue) and a pin over it in the kind's colour.
    std::vector<vtkSmartPointer<vtkPolyData>> parts;
    std::vector<Eigen::Vector3d> colors;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d axis = marker.pose.linear().col(k);
      parts.push_back(tube({origin, origin + axis * s}, 0.04 * s));
      colors.push_back(Eigen::Vector3d::Unit(k) * 0.9);
    }
    const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
    parts.push_back(cone(origin + up * (0.35 * s), -up, 0.5 * s, 0.15 * s));
    colors.push_back(color);
    vtkNew<vtkSphereSource> ball;
    const Eigen::Vector3d top = origin + up * (0.95 * s);
    ball->SetCenter(top.data());
    ball->SetRadius(0.18 * s);
    ball->SetThetaResolution(16);
    ball->SetPhiResolution(12);
    ball->Update();
    parts.emplace_back(ball->GetOutput());
    colors.push_back(color);
    for (std::size_t i = 0; i < parts.size(); ++i) {
      vtkNew<vtkUnsignedCharArray> rgb;
      rgb->SetName("Colors");
      rgb->SetNumberOfComponents(3);
      for (vtkIdType c = 0; c < parts[i]->GetNumberOfCells(); ++c) {
        rgb->InsertNextTuple3(255 * colors[i].x(), 255 * colors[i].y(), 255 * colors[i].z());
      }
      parts[i]->GetPointData()->SetNormals(nullptr);
      parts[i]->GetCellData()->SetScalars(rgb);
    }
    MarkerProps props;
    props.glyph = surfaceActor(append(parts), color, 1.0);
    props.glyph->GetMapper()->SetScalarModeToUseCellData();
    props.glyph->GetMapper()->ScalarVisibilityOn();
    addOverlayProp(props.glyph, "marker:" + marker.label);

    props.caption = vtkSmartPointer<vtkTextActor>::New();
    props.caption->SetInput(marker.label.c_str());
    const Eigen::Vector3d at = origin + up * (1.2 * s);
    props.caption->GetPositionCoordinate()->SetCoordinateSystemToWorld();
    props.caption->GetPositionCoordinate()->SetValue(at.x(), at.y(), at.z());
    vtkTextProperty* style = props.caption->GetTextProperty();
    style->SetFontSize(12);
    style->SetColor(color.x(), color.y(), color.z());
    style->SetBold(true);
    style->SetShadow(true);
    style->SetJustificationToCentered();
    style->SetVerticalJustificationToBottom();
    addOverlayProp(props.caption, "marker_caption:" + marker.label);
    markers_.push_back(std::move(props));
  }
}

void SceneRenderer::clearMarkers() {
  for (auto& marker : markers_) {
    removeOverlayProp(marker.glyph);
    removeOverlayProp(marker.caption);
  }
  markers_.clear();
}

vtkActor* SceneRenderer::markerActor(int i) const {
  if (i < 0 || i >= markerCount()) return nullptr;
  return markers_[static_cast<std::size_t>(i)].glyph;
}

}  // namespace handey
