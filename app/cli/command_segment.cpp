// handey-cli segment: what a capture shows without any model: the support plane (the table),
// the world frame built on it, and each object standing on it with its bounding box and
// whether a box explains it (the table segmentation the real-capture checks use).

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/perception/capture_frame.hpp"
#include "core/perception/cloud_segmentation.hpp"
#include "core/perception/depth_io.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

Outcome runSegment(const Args& args, std::ostream& err) {
  const bool has_depth = args.has("depth"), has_cloud = args.has("cloud");
  if (has_depth == has_cloud) {
    throw InputError("", "--cloud", "give either --cloud X.pcd or --depth D.png --camera C.json");
  }
  std::string source;
  DepthMap map;
  if (has_cloud) {
    if (args.has("camera")) throw InputError("", "--camera", "goes with --depth, not --cloud");
    source = args.require("cloud");
    map = readPcd(source);
  } else {
    source = args.require("depth");
    const Scene scene = args.has("scene") ? loadScene(args.require("scene")) : Scene();
    map = readDepthArgs(args, scene);
  }
  const CaptureFrame frame = frameFromSupport(map);
  if (!frame.found) throw InputError(source, "support plane", frame.reason);
  const DepthMap placed = inCaptureFrame(map, frame);
  // The plane in the new frame is z = 0 by construction; the segmentation works there.
  SupportPlane plane = frame.plane;
  plane.normal = Eigen::Vector3d::UnitZ();
  plane.offset = 0.0;
  const Segmentation seg = segmentObjects(placed, plane);

  Json objects = Json::array();
  int boxes = 0;
  for (const SegmentedObject& o : seg.objects) {
    Json object = {{"pixels", static_cast<int>(o.pixels.size())},
                   {"box_min", toJson(o.box_min)},
                   {"box_max", toJson(o.box_max)},
                   {"box_like", o.box_like}};
    if (o.box.ok) {
      object["box"] = Json{{"pose", poseToJson(o.box.pose)},
                           {"size", toJson(o.box.size)},
                           {"faces", o.box.faces},
                           {"explained", o.box.explained_fraction},
                           {"rms", o.box.rms}};
    }
    boxes += o.box_like ? 1 : 0;
    objects.push_back(std::move(object));
  }
  const Json out = {
      {"source", source},
      {"plane", Json{{"normal_in_capture", toJson(frame.plane.normal)},
                     {"offset_in_capture", frame.plane.offset},
                     {"rms", frame.plane.rms},
                     {"inliers", static_cast<int>(frame.plane.inliers.size())}}},
      {"world_frame",
       Json{
           {"from", "support plane"},
           {"note",
            "the table is the support plane (z = 0, z up); boxes and the V-area are in this frame"},
           {"camera_pose", poseToJson(placed.camera().pose)},
           {"v_area", Json{{"min", toJson(frame.v_area.min)}, {"max", toJson(frame.v_area.max)}}}}},
      {"patches", seg.patches},
      {"objects", objects}};
  err << "handey-cli segment: " << seg.objects.size() << " object(s) on the support plane ("
      << boxes << " box-like), plane rms " << frame.plane.rms * 1000.0 << " mm\n";
  return {out, 0};
}

}  // namespace handey::cli
