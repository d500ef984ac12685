#include "ui/render/scene_renderer.hpp"

#include <vtkActor.h>
#include <vtkCallbackCommand.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellPicker.h>
#include <vtkCommand.h>
#include <vtkCoordinate.h>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkLightKit.h>
#include <vtkMatrix4x4.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkTexture.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "core/common/error.hpp"
#include "ui/render/polydata.hpp"
#include "ui/render/render_helpers.hpp"

namespace handey {
namespace {

Eigen::Vector3d defaultColor(BodyRole role) {
  switch (role) {
    case BodyRole::Part:
      return {0.85, 0.55, 0.2};
    case BodyRole::Clutter:
      return {0.62, 0.58, 0.5};
    case BodyRole::Obstacle:
      break;
  }
  return {0.62, 0.64, 0.68};
}

void extend(Eigen::AlignedBox3d* box, const Eigen::AlignedBox3d& local, const Pose& pose) {
  if (local.isEmpty()) return;
  for (int i = 0; i < 8; ++i) {
    box->extend(pose * local.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i)));
  }
}

// A stripe image: clutter is drawn hatched so it reads as "seen but not modelled".
vtkSmartPointer<vtkTexture> makeHatchTexture() {
  constexpr int kSize = 32;
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(kSize, kSize, 1);
  image->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  for (int y = 0; y < kSize; ++y) {
    for (int x = 0; x < kSize; ++x) {
      auto* px = static_cast<unsigned char*>(image->GetScalarPointer(x, y, 0));
      const bool stripe = ((x + y) % kSize) < kSize / 3;
      const unsigned char v = stripe ? 90 : 255;
      px[0] = px[1] = px[2] = v;
    }
  }
  auto texture = vtkSmartPointer<vtkTexture>::New();
  texture->SetInputData(image);
  texture->RepeatOn();
  texture->InterpolateOn();
  texture->MipmapOn();
  return texture;
}

// The 12 edges of an axis-aligned box, optionally cut into dashes (the paper draws the
// V-area as a dotted line on the table).
std::vector<Eigen::Vector3d> boxEdges(const AxisBox& box, double dash) {
  std::vector<Eigen::Vector3d> ends;
  const Eigen::Vector3d lo = box.min, hi = box.max;
  auto corner = [&](int i) {
    return Eigen::Vector3d((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                           (i & 4) ? hi.z() : lo.z());
  };
  for (int i = 0; i < 8; ++i) {
    for (int bit : {1, 2, 4}) {
      if (i & bit) continue;
      const Eigen::Vector3d a = corner(i), b = corner(i | bit);
      const double length = (b - a).norm();
      if (dash <= 0 || length <= dash) {
        ends.push_back(a);
        ends.push_back(b);
        continue;
      }
      const int n = std::max(1, static_cast<int>(std::floor(length / (2 * dash))));
      const double step = length / (2 * n - 1);  // dashes and gaps of equal length
      const Eigen::Vector3d dir = (b - a) / length;
      for (int k = 0; k < 2 * n - 1; k += 2) {
        ends.push_back(a + dir * (k * step));
        ends.push_back(a + dir * ((k + 1) * step));
      }
    }
  }
  return ends;
}

}  // namespace

vtkSmartPointer<vtkMatrix4x4> toVtk(const Pose& pose) {
  auto m = vtkSmartPointer<vtkMatrix4x4>::New();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m->SetElement(r, c, pose.matrix()(r, c));
  }
  return m;
}

vtkSmartPointer<vtkPolyData> linesPolyData(const std::vector<Eigen::Vector3d>& ends) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToDouble();
  auto lines = vtkSmartPointer<vtkCellArray>::New();
  for (std::size_t i = 0; i + 1 < ends.size(); i += 2) {
    const vtkIdType a = points->InsertNextPoint(ends[i].data());
    const vtkIdType b = points->InsertNextPoint(ends[i + 1].data());
    const vtkIdType ids[2] = {a, b};
    lines->InsertNextCell(2, ids);
  }
  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points);
  data->SetLines(lines);
  return data;
}

vtkSmartPointer<vtkActor> lineActor(vtkPolyData* data, const Eigen::Vector3d& color, double width) {
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(data);
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(color.x(), color.y(), color.z());
  actor->GetProperty()->SetLineWidth(static_cast<float>(width));
  actor->GetProperty()->LightingOff();
  actor->PickableOff();
  return actor;
}

std::optional<StandardView> standardViewFromString(const std::string& name) {
  static const std::map<std::string, StandardView> kNames = {
      {"home", StandardView::Home}, {"front", StandardView::Front}, {"back", StandardView::Back},
      {"left", StandardView::Left}, {"right", StandardView::Right}, {"top", StandardView::Top},
      {"iso", StandardView::Iso},   {"v-area", StandardView::VArea}};
  auto found = kNames.find(name);
  if (found == kNames.end()) return std::nullopt;
  return found->second;
}

SceneRenderer::SceneRenderer()
    : renderer_(vtkSmartPointer<vtkRenderer>::New()),
      picker_(vtkSmartPointer<vtkCellPicker>::New()),
      face_picker_(vtkSmartPointer<vtkCellPicker>::New()),
      hatch_(makeHatchTexture()) {
  renderer_->GradientBackgroundOn();
  renderer_->SetBackground(0.32, 0.34, 0.38);   // bottom
  renderer_->SetBackground2(0.70, 0.74, 0.80);  // top
  renderer_->SetUseDepthPeeling(1);
  renderer_->SetMaximumNumberOfPeels(8);
  renderer_->SetOcclusionRatio(0.05);
  renderer_->UseFXAAOn();
  renderer_->RemoveAllLights();
  vtkNew<vtkLightKit> lights;
  lights->SetKeyLightIntensity(0.85);
  lights->AddLightsToRenderer(renderer_);
  picker_->SetTolerance(0.0005);
  face_picker_->SetTolerance(0.0005);
  face_picker_->PickFromListOn();
  bounds_.setEmpty();
  v_area_.setEmpty();
  vtkNew<vtkCallbackCommand> on_start;
  on_start->SetCallback(&SceneRenderer::onStartRender);
  on_start->SetClientData(this);
  start_observer_ = renderer_->AddObserver(vtkCommand::StartEvent, on_start);
}

SceneRenderer::~SceneRenderer() { renderer_->RemoveObserver(start_observer_); }

void SceneRenderer::onStartRender(vtkObject*, unsigned long, void* self, void*) {
  static_cast<SceneRenderer*>(self)->updateOverheadOpacity();
}

void SceneRenderer::findOverheadBodies() {
  overhead_.clear();
  if (bounds_.isEmpty()) return;
  const double middle = bounds_.center().z();
  const Eigen::Vector3d size = bounds_.sizes();
  const double footprint = size.x() * size.y();
  for (const auto& [name, actor] : body_actors_) {
    double b[6];
    actor->GetBounds(b);  // world bounds, user matrix included
    // Only what is high up and wide enough to hide the table (not the sensor under it).
    if (b[4] <= middle || (b[1] - b[0]) * (b[3] - b[2]) < 0.25 * footprint) continue;
    overhead_.push_back({actor, body_edge_actors_[name], b[4]});
  }
}

void SceneRenderer::updateOverheadOpacity() {
  const double camera_z = renderer_->GetActiveCamera()->GetPosition()[2];
  for (const Overhead& body : overhead_) {
    const bool xray = camera_z > body.bottom_z;
    body.surface->GetProperty()->SetOpacity(xray ? 0.18 : 1.0);
    body.surface->SetPickable(!xray);
    for (vtkActor* edges : body.edges) edges->GetProperty()->SetOpacity(xray ? 0.35 : 1.0);
  }
}

void SceneRenderer::clear() {
  for (auto& prop : props_) renderer_->RemoveViewProp(prop);
  props_.clear();
  info_.clear();
  body_actors_.clear();
  body_edge_actors_.clear();
  arm_.reset();
  arm_actors_.clear();
  arm_edge_actors_.clear();
  arm_geometry_.clear();
  gripper_actors_.clear();
  gripper_.reset();
  overhead_.clear();
  bounds_.setEmpty();
  v_area_.setEmpty();
  face_overlays_.clear();
  ghosts_.clear();
  arm_ghost_.clear();
  arrow_actors_.clear();
  arrow_props_.clear();
  markers_.clear();
  body_poses_.clear();
  rebuildFacePickList();
}

vtkActor* SceneRenderer::addSurface(const PolyhedronPtr& geometry, const Eigen::Vector3d& color,
                                    const PropInfo& info, bool hatched) {
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(toPolyData(*geometry, hatched ? 0.012 : 0.0));
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  vtkProperty* property = actor->GetProperty();
  property->SetColor(color.x(), color.y(), color.z());
  property->SetInterpolationToFlat();
  property->SetAmbient(0.15);
  property->SetDiffuse(0.8);
  property->SetSpecular(0.25);
  property->SetSpecularPower(30);
  if (hatched) {
    actor->SetTexture(hatch_);
    property->SetOpacity(0.55);
  }
  renderer_->AddActor(actor);
  props_.push_back(actor);
  info_[actor] = info;

  // Crease edges over the shading, the outline a CAD view draws.
  auto edges = lineActor(creaseEdges(*geometry), color * (hatched ? 0.55 : 0.35), 1.2);
  renderer_->AddActor(edges);
  props_.push_back(edges);
  PropInfo edge_info = info;
  edge_info.kind = PropInfo::Kind::BodyEdges;
  info_[edges] = edge_info;
  if (info.kind == PropInfo::Kind::Body) {
    body_edge_actors_[info.name].push_back(edges);
  } else if (info.kind == PropInfo::Kind::ArmLink || info.kind == PropInfo::Kind::Gripper) {
    arm_edge_actors_.push_back(edges);
  }
  return actor;
}

void SceneRenderer::setScene(const Scene& scene, ArmModelPtr arm, const Eigen::VectorXd& q) {
  clear();
  int index = 0;
  for (const Body& body : scene.bodies()) {
    PolyhedronPtr geometry = body.geometry;
    if (!geometry && body.shape.kind == Shape::Kind::Box) {
      geometry = std::make_shared<const Polyhedron>(Polyhedron::box(body.shape.box));
    }
    if (!geometry) {
      ++index;
      continue;
    }
    PropInfo info;
    info.kind = PropInfo::Kind::Body;
    info.name = body.name;
    info.index = index++;
    info.geometry = geometry;
    info.role = body.role;
    const Eigen::Vector3d color = body.color.value_or(defaultColor(body.role));
    const bool clutter = body.role == BodyRole::Clutter;
    body_actors_[body.name] = addSurface(geometry, clutter ? color * 0.85 : color, info, clutter);
    extend(&bounds_, geometry->bounds(), body.pose);
  }
  updateBodyPoses(scene);

  arm_ = std::move(arm);
  if (arm_) {
    for (std::size_t li = 0; li < arm_->links().size(); ++li) {
      const Link& link = arm_->links()[li];
      for (const LinkGeometry& visual : link.visual) {
        if (!visual.shape) continue;
        PropInfo info;
        info.kind = PropInfo::Kind::ArmLink;
        info.name = link.name;
        info.index = static_cast<int>(li);
        info.geometry = visual.shape;
        arm_actors_.push_back(addSurface(visual.shape, visual.color, info, false));
        arm_geometry_.emplace_back(static_cast<int>(li), visual.origin);
      }
    }
    try {
      gripper_.emplace(scene.gripper);
    } catch (const InputError&) {
      gripper_.reset();  // the loader reports a bad gripper; the arm is still worth showing
    }
    if (gripper_) {
      const std::array<Eigen::Vector3d, 4> colors = {
          {{0.25, 0.27, 0.3}, {0.55, 0.6, 0.66}, {0.78, 0.8, 0.84}, {0.78, 0.8, 0.84}}};
      for (int i = 0; i < 4; ++i) {
        PropInfo info;
        info.kind = PropInfo::Kind::Gripper;
        info.name = Gripper::kBoxNames[static_cast<std::size_t>(i)];
        info.index = i;
        info.geometry = std::make_shared<const Polyhedron>(Polyhedron::box(gripper_->boxSize(i)));
        gripper_actors_.push_back(
            addSurface(info.geometry, colors[static_cast<std::size_t>(i)], info, false));
      }
    }
    growing_bounds_ = true;
    setArmConfiguration(q, scene.state.gripper_opening);
    growing_bounds_ = false;
  }
  addAnnotations(scene);
  findOverheadBodies();
  addFloor();
  rebuildFacePickList();
}

void SceneRenderer::updateBodyPoses(const Scene& scene) {
  for (const Body& body : scene.bodies()) setBodyPose(body.name, body.pose);
}

void SceneRenderer::setArmConfiguration(const Eigen::VectorXd& q, double gripper_opening) {
  if (!arm_ || q.size() != arm_->dof()) return;
  const std::vector<Pose> link_poses = arm_->linkPoses(q);
  for (std::size_t i = 0; i < arm_actors_.size(); ++i) {
    const auto& [link, origin] = arm_geometry_[i];
    if (link < 0 || link >= static_cast<int>(link_poses.size())) continue;
    const Pose world = link_poses[link] * origin;
    auto matrix = toVtk(world);
    arm_actors_[i]->SetUserMatrix(matrix);
    arm_edge_actors_[i]->SetUserMatrix(matrix);
    if (growing_bounds_) extend(&bounds_, info_[arm_actors_[i]].geometry->bounds(), world);
  }
  if (!gripper_) return;
  const Pose frame = arm_->toolPose(q) * gripper_->mountPose();
  const double opening = std::isfinite(gripper_opening) ? gripper_->clampOpening(gripper_opening)
                                                        : gripper_->openingMax();
  const std::size_t first_edge = arm_actors_.size();
  for (std::size_t i = 0; i < gripper_actors_.size(); ++i) {
    const Pose world = frame * gripper_->boxPose(static_cast<int>(i), opening);
    auto matrix = toVtk(world);
    gripper_actors_[i]->SetUserMatrix(matrix);
    arm_edge_actors_[first_edge + i]->SetUserMatrix(matrix);
    if (growing_bounds_) extend(&bounds_, info_[gripper_actors_[i]].geometry->bounds(), world);
  }
}

void SceneRenderer::addAnnotations(const Scene& scene) {
  auto add = [this](vtkSmartPointer<vtkProp> prop, const std::string& name) {
    renderer_->AddViewProp(prop);
    props_.push_back(prop);
    PropInfo info;
    info.kind = PropInfo::Kind::Annotation;
    info.name = name;
    info_[prop] = info;
  };
  auto label = [&](const std::string& text, const Eigen::Vector3d& at,
                   const Eigen::Vector3d& color) {
    // A 2-D overlay anchored at a world point: never hidden behind the geometry it names.
    auto actor = vtkSmartPointer<vtkTextActor>::New();
    actor->SetInput(text.c_str());
    actor->GetPositionCoordinate()->SetCoordinateSystemToWorld();
    actor->GetPositionCoordinate()->SetValue(at.x(), at.y(), at.z());
    vtkTextProperty* style = actor->GetTextProperty();
    style->SetFontSize(13);
    style->SetColor(color.x(), color.y(), color.z());
    style->SetBold(true);
    style->SetShadow(true);
    style->SetJustificationToLeft();
    style->SetVerticalJustificationToBottom();
    actor->PickableOff();
    add(actor, "label:" + text);
  };

  const auto box_ok = [](const AxisBox& b) { return (b.max.array() > b.min.array()).all(); };
  if (box_ok(scene.v_area)) {
    const Eigen::Vector3d green(0.15, 0.85, 0.3);
    add(lineActor(linesPolyData(boxEdges(scene.v_area, 0.015)), green, 2.0), "v_area");
    label("V-area",
          Eigen::Vector3d(scene.v_area.max.x(), scene.v_area.min.y(), scene.v_area.min.z()), green);
    bounds_.extend(scene.v_area.min);
    bounds_.extend(scene.v_area.max);
    v_area_ = Eigen::AlignedBox3d(scene.v_area.min, scene.v_area.max);
  }
  if (box_ok(scene.regrasp_area)) {
    const Eigen::Vector3d blue(0.25, 0.55, 1.0);
    add(lineActor(linesPolyData(boxEdges(scene.regrasp_area, 0.0)), blue, 2.0), "regrasp_area");
    label("regrasp area",
          Eigen::Vector3d(scene.regrasp_area.max.x(), scene.regrasp_area.min.y(),
                          scene.regrasp_area.min.z()),
          blue);
    bounds_.extend(scene.regrasp_area.min);
    bounds_.extend(scene.regrasp_area.max);
  }

  // The range finder's view frustum, drawn down to the V-area (or its working range).
  const RangeFinderSpec& rf = scene.range_finder;
  if (rf.width > 0 && rf.height > 0 && rf.fx > 0 && rf.fy > 0 && rf.max_range > 0) {
    const Eigen::Vector3d origin = rf.pose.translation();
    const Eigen::Vector3d axis = rf.pose.linear().col(2);
    double depth = rf.max_range;
    if (box_ok(scene.v_area)) {
      // Where the optical axis meets the V-area's floor, so the pyramid ends on the table.
      const double dz = axis.z();
      if (std::abs(dz) > 1e-6) {
        const double t = (scene.v_area.min.z() - origin.z()) / dz;
        if (t > 0) depth = t;
      }
    }
    depth = std::clamp(depth, std::max(rf.min_range, 0.05), rf.max_range);
    const std::array<Eigen::Vector2d, 4> pixels = {{
        {0.0, 0.0},
        {double(rf.width), 0.0},
        {double(rf.width), double(rf.height)},
        {0.0, double(rf.height)},
    }};
    std::array<Eigen::Vector3d, 4> far_corners;
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector3d ray((pixels[i].x() - rf.cx) / rf.fx, (pixels[i].y() - rf.cy) / rf.fy,
                                1.0);
      far_corners[i] = rf.pose * (ray * depth);
    }
    std::vector<Eigen::Vector3d> ends;
    for (int i = 0; i < 4; ++i) {
      ends.push_back(origin);
      ends.push_back(far_corners[i]);
      ends.push_back(far_corners[i]);
      ends.push_back(far_corners[(i + 1) % 4]);
    }
    const Eigen::Vector3d yellow(1.0, 0.85, 0.2);
    auto frustum = lineActor(linesPolyData(ends), yellow, 1.5);
    frustum->GetProperty()->SetOpacity(0.85);
    add(frustum, "range_finder_frustum");
    label("range finder", origin + rf.pose.linear().col(0) * 0.12, yellow);
    bounds_.extend(origin);
  }
}

void SceneRenderer::addFloor() {
  const Eigen::AlignedBox3d box =
      bounds_.isEmpty() ? Eigen::AlignedBox3d(Eigen::Vector3d(-1, -1, 0), Eigen::Vector3d(1, 1, 1))
                        : bounds_;
  // The floor is the lowest point of the workcell (z = 0 when the scene stands on it).
  const double z = std::min(0.0, box.min().z()) - 1e-4;
  const double step = 0.25;
  const double margin = 0.5;
  const double x0 = std::floor((box.min().x() - margin) / step) * step;
  const double x1 = std::ceil((box.max().x() + margin) / step) * step;
  const double y0 = std::floor((box.min().y() - margin) / step) * step;
  const double y1 = std::ceil((box.max().y() + margin) / step) * step;
  std::vector<Eigen::Vector3d> ends;
  for (double x = x0; x <= x1 + 1e-9; x += step) {
    ends.emplace_back(x, y0, z);
    ends.emplace_back(x, y1, z);
  }
  for (double y = y0; y <= y1 + 1e-9; y += step) {
    ends.emplace_back(x0, y, z);
    ends.emplace_back(x1, y, z);
  }
  auto grid = lineActor(linesPolyData(ends), Eigen::Vector3d(0.5, 0.52, 0.56), 1.0);
  grid->UseBoundsOff();  // fitting the view ignores the grid
  renderer_->AddActor(grid);
  props_.push_back(grid);
  info_[grid] = PropInfo{PropInfo::Kind::Annotation, "floor_grid", -1, nullptr, {}};
}

Eigen::AlignedBox3d SceneRenderer::workcellBounds() const { return bounds_; }

void SceneRenderer::setView(StandardView view) {
  // Directions from the focal point to the camera. "Front" looks along +y: the operator
  // stands on the -y side of the table, facing the robot.
  Eigen::Vector3d to_camera(0, -1, 0);
  Eigen::Vector3d up(0, 0, 1);
  switch (view) {
    case StandardView::Home:
    case StandardView::VArea:
      to_camera = Eigen::Vector3d(0.55, -1.0, 0.45);
      break;
    case StandardView::Front:
      to_camera = Eigen::Vector3d(0, -1, 0);
      break;
    case StandardView::Back:
      to_camera = Eigen::Vector3d(0, 1, 0);
      break;
    case StandardView::Left:
      to_camera = Eigen::Vector3d(-1, 0, 0);
      break;
    case StandardView::Right:
      to_camera = Eigen::Vector3d(1, 0, 0);
      break;
    case StandardView::Top:
      to_camera = Eigen::Vector3d(0, 0, 1);
      up = Eigen::Vector3d(0, 1, 0);
      break;
    case StandardView::Iso:
      to_camera = Eigen::Vector3d(1, -1, 1);
      break;
  }
  const Eigen::AlignedBox3d box =
      bounds_.isEmpty() ? Eigen::AlignedBox3d(Eigen::Vector3d(-1, -1, 0), Eigen::Vector3d(1, 1, 1))
                        : bounds_;
  const Eigen::Vector3d centre = box.center();
  const Eigen::Vector3d position = centre + to_camera.normalized() * 5.0;
  vtkCamera* camera = renderer_->GetActiveCamera();
  camera->SetFocalPoint(centre.data());
  camera->SetPosition(position.data());
  camera->SetViewUp(up.data());
  camera->SetViewAngle(30.0);
  if (view == StandardView::VArea && !v_area_.isEmpty()) {
    focusOn(v_area_, 1.05);
  } else {
    fitView();
  }
}

void SceneRenderer::fitView() { focusOn(bounds_, 1.0); }

void SceneRenderer::focusOn(const Eigen::AlignedBox3d& box, double zoom) {
  if (box.isEmpty()) {
    renderer_->ResetCamera();
    return;
  }
  // Keeps the view direction and moves the camera back just enough for all eight corners of
  // the box to fit both the vertical and the horizontal field of view (ResetCamera fits a
  // bounding sphere, which leaves a wide box small on a wide window).
  vtkCamera* camera = renderer_->GetActiveCamera();
  const Eigen::Vector3d centre = box.center();
  Eigen::Vector3d forward = Eigen::Map<const Eigen::Vector3d>(camera->GetDirectionOfProjection());
  Eigen::Vector3d up = Eigen::Map<const Eigen::Vector3d>(camera->GetViewUp());
  forward.normalize();
  Eigen::Vector3d right = forward.cross(up).normalized();
  up = right.cross(forward);
  double aspect = 4.0 / 3.0;
  if (vtkRenderWindow* window = renderer_->GetRenderWindow()) {
    const int* size = window->GetSize();
    const double* vp = renderer_->GetViewport();
    const double w = size[0] * (vp[2] - vp[0]), h = size[1] * (vp[3] - vp[1]);
    if (w > 0 && h > 0) aspect = w / h;
  }
  const double margin = 1.06 / std::max(zoom, 1e-3);
  const double tan_v = std::tan(0.5 * camera->GetViewAngle() * M_PI / 180.0) / margin;
  const double tan_h = tan_v * aspect;
  std::array<Eigen::Vector3d, 8> corners;
  for (int i = 0; i < 8; ++i) {
    corners[i] = box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i));
  }
  // First guess: the distance at which every corner fits when the view is centred on the box
  // centre; then a few rounds of panning to centre the corners' projection and moving in
  // or out until the tighter of the two directions is just filled.
  double distance = 0;
  for (const Eigen::Vector3d& corner : corners) {
    const Eigen::Vector3d p = corner - centre;
    const double along = p.dot(forward);
    distance = std::max(distance, std::abs(p.dot(right)) / tan_h - along);
    distance = std::max(distance, std::abs(p.dot(up)) / tan_v - along);
  }
  distance = std::max(distance, 1e-3);
  Eigen::Vector3d target = centre;
  for (int round = 0; round < 6; ++round) {
    const Eigen::Vector3d eye = target - forward * distance;
    double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
    for (const Eigen::Vector3d& corner : corners) {
      const Eigen::Vector3d p = corner - eye;
      const double depth = std::max(p.dot(forward), 1e-6);
      x0 = std::min(x0, p.dot(right) / depth);
      x1 = std::max(x1, p.dot(right) / depth);
      y0 = std::min(y0, p.dot(up) / depth);
      y1 = std::max(y1, p.dot(up) / depth);
    }
    target += (right * 0.5 * (x0 + x1) + up * 0.5 * (y0 + y1)) * distance;
    const double fill = std::max((x1 - x0) / (2 * tan_h), (y1 - y0) / (2 * tan_v));
    distance *= fill;
  }
  const Eigen::Vector3d position = target - forward * distance;
  camera->SetFocalPoint(target.data());
  camera->SetPosition(position.data());
  camera->SetViewUp(up.data());
  renderer_->ResetCameraClippingRange();
}

const PropInfo* SceneRenderer::infoOf(vtkProp* prop) const {
  auto found = info_.find(prop);
  return found == info_.end() ? nullptr : &found->second;
}

vtkActor* SceneRenderer::bodyActor(const std::string& name) const {
  auto found = body_actors_.find(name);
  return found == body_actors_.end() ? nullptr : found->second;
}

std::optional<PickHit> SceneRenderer::pick(double x, double y) const {
  if (!renderer_->GetRenderWindow()) return std::nullopt;
  if (!picker_->Pick(x, y, 0.0, renderer_)) return std::nullopt;
  const PropInfo* info = infoOf(picker_->GetActor());
  if (!info) return std::nullopt;
  PickHit hit;
  hit.info = *info;
  double p[3];
  picker_->GetPickPosition(p);
  hit.point = Eigen::Vector3d(p[0], p[1], p[2]);
  const vtkIdType cell = picker_->GetCellId();
  if (auto* data = vtkPolyData::SafeDownCast(picker_->GetDataSet())) {
    if (vtkDataArray* faces = data->GetCellData()->GetArray(kFaceIndexArray)) {
      if (cell >= 0 && cell < faces->GetNumberOfTuples()) {
        hit.face = static_cast<int>(faces->GetTuple1(cell));
      }
    }
  }
  return hit;
}

Eigen::Vector2d SceneRenderer::project(const Eigen::Vector3d& world) const {
  renderer_->SetWorldPoint(world.x(), world.y(), world.z(), 1.0);
  renderer_->WorldToDisplay();
  double d[3];
  renderer_->GetDisplayPoint(d);
  return {d[0], d[1]};
}

}  // namespace handey
