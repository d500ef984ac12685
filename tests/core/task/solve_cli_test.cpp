// handey-cli solve on the bundled workcell, and the bad inputs of a task file: each one
// is refused with exit 2 and a message naming the step, the relation and the field.

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/common/error.hpp"
#include "core/task/task.hpp"
#include "tests/support/test_support.hpp"

namespace handey::test {
namespace {

using nlohmann::json;

std::string scenePath() { return modelPath("scenes/figure1.scene.json"); }

std::string writeTask(const std::string& name, const std::string& steps_json) {
  const std::string path = tempDir() + "/" + name;
  std::ofstream(path) << "{\"format\": \"handey-task/1\", \"steps\": " << steps_json << "}\n";
  return path;
}

CliResult solve(const std::string& task) {
  return runCli("solve --scene '" + scenePath() + "' --task '" + task + "'");
}

TEST(SolveCli, Figure1TaskIsFullyDeterminedAndASitsInB) {
  const CliResult r = runCli("solve --scene '" + scenePath() + "' --task '" +
                             modelPath("tasks/figure1.task.json") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_TRUE(j["free_dof"].empty());
  EXPECT_TRUE(j["warnings"].empty()) << j["warnings"].dump();
  for (const char* key : {"pose_rel", "pose_world", "residuals", "conflicts", "alternatives"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  for (const auto& res : j["residuals"]) {
    EXPECT_LT(res["angle"].get<double>(), 1e-9);
    EXPECT_LT(res["distance"].get<double>(), 1e-9);
  }
}

TEST(SolveCli, PointFeaturesGiveTheSamePoseAsFaceIndices) {
  const CliResult by_index = runCli("solve --scene '" + scenePath() + "' --task '" +
                                    modelPath("tasks/figure1.task.json") + "'");
  const CliResult by_point = runCli("solve --scene '" + scenePath() + "' --task '" +
                                    modelPath("tasks/figure1_points.task.json") + "'");
  ASSERT_EQ(by_index.exit_code, 0) << by_index.err;
  ASSERT_EQ(by_point.exit_code, 0) << by_point.err;
  const json a = json::parse(by_index.out), b = json::parse(by_point.out);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(a["pose_world"]["xyz"][k].get<double>(), b["pose_world"]["xyz"][k].get<double>(),
                1e-12);
    EXPECT_NEAR(a["pose_world"]["rpy"][k].get<double>(), b["pose_world"]["rpy"][k].get<double>(),
                1e-12);
  }
  EXPECT_EQ(a["relations"], b["relations"]);
}

TEST(SolveCli, InconsistentRelationsExitOneAndNameTheConflict) {
  const std::string task =
      writeTask("conflict.task.json", R"([{"place": "A", "on": "B", "relations": [
      {"type": "against", "a": {"face": 0}, "b": {"face": 0}},
      {"type": "coplanar", "a": {"face": 0}, "b": {"face": 0}}]}])");
  const CliResult r = solve(task);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["status"], "inconsistent");
  EXPECT_EQ(j["conflicts"].size(), 2u);
}

struct BadTask {
  const char* name;
  const char* steps;
  std::vector<std::string> must_mention;
};

class SolveCliBadInput : public ::testing::TestWithParam<BadTask> {};

TEST_P(SolveCliBadInput, IsRefusedWithExitTwoNamingTheField) {
  const BadTask& bad = GetParam();
  const std::string task = writeTask(std::string(bad.name) + ".task.json", bad.steps);
  const CliResult r = solve(task);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find(bad.name), std::string::npos) << "message should name the file: " << r.err;
  for (const auto& word : bad.must_mention) {
    EXPECT_NE(r.err.find(word), std::string::npos) << "'" << word << "' not in: " << r.err;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Catalogue, SolveCliBadInput,
    ::testing::Values(
        BadTask{
            "unknown_part",
            R"([{"place": "Q", "on": "B", "relations": [{"type": "against", "a": {"face": 0}, "b": {"face": 0}}]}])",
            {"steps[0].place", "'Q'"}},
        BadTask{
            "face_out_of_range",
            R"([{"place": "A", "on": "B", "relations": [{"type": "against", "a": {"face": 0}, "b": {"face": 0}}, {"type": "against", "a": {"face": 999}, "b": {"face": 1}}]}])",
            {"steps[0]", "relations[1].a.face", "999"}},
        BadTask{
            "point_on_no_face",
            R"([{"place": "A", "on": "B", "relations": [{"type": "against", "a": {"point": [5, 5, 5], "normal": [0, 0, -1]}, "b": {"face": 0}}]}])",
            {"steps[0]", "relations[0].a.point"}},
        BadTask{
            "self_relation",
            R"([{"place": "A", "on": "A", "relations": [{"type": "against", "a": {"face": 0}, "b": {"face": 1}}]}])",
            {"steps[0].on", "itself"}},
        BadTask{
            "non_planar_feature",
            R"([{"place": "A", "on": "B", "relations": [{"type": "against", "a": {"edge": 3}, "b": {"face": 1}}]}])",
            {"steps[0].relations[0].a", "planar"}},
        BadTask{
            "unknown_type",
            R"([{"place": "A", "on": "B", "relations": [{"type": "glued", "a": {"face": 0}, "b": {"face": 1}}]}])",
            {"steps[0].relations[0].type", "glued"}},
        BadTask{
            "unknown_key",
            R"([{"place": "A", "on": "B", "relations": [{"type": "against", "a": {"face": 0}, "b": {"face": 1}, "ofset": 0.1}]}])",
            {"steps[0].relations[0]", "ofset"}},
        BadTask{
            "clutter_as_b",
            R"([{"place": "A", "on": "clutter_1", "relations": [{"type": "against", "a": {"face": 0}, "b": {"face": 1}}]}])",
            {"steps[0].on", "clutter"}}),
    [](const ::testing::TestParamInfo<BadTask>& info) { return std::string(info.param.name); });

TEST(SolveCli, PointWithTheWrongNormalIsNamed) {
  // Take a real point of A's face 0 from `faces`, and give it a normal it does not have.
  const CliResult faces = runCli("faces --scene '" + scenePath() + "' --part A");
  ASSERT_EQ(faces.exit_code, 0) << faces.err;
  const json f = json::parse(faces.out)["faces"][0];
  const auto c = f["centroid"];
  const auto n = f["normal"];
  const std::string wrong = "[" + std::to_string(-n[0].get<double>()) + ", " +
                            std::to_string(-n[1].get<double>()) + ", " +
                            std::to_string(-n[2].get<double>()) + "]";
  const std::string task =
      writeTask("wrong_normal.task.json",
                "[{\"place\": \"A\", \"on\": \"B\", \"relations\": [{\"type\": \"against\", \"a\": "
                "{\"point\": " +
                    c.dump() + ", \"normal\": " + wrong + "}, \"b\": {\"face\": 0}}]}]");
  const CliResult r = solve(task);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("relations[0].a.normal"), std::string::npos) << r.err;
}

TEST(TaskFile, RoundTripKeepsEveryRelation) {
  const Task task = loadTask(modelPath("tasks/figure1.task.json"));
  const std::string path = tempDir() + "/copy.task.json";
  saveTask(task, path);
  const Task again = loadTask(path);
  ASSERT_EQ(again.steps.size(), task.steps.size());
  ASSERT_EQ(again.steps[0].relations.size(), task.steps[0].relations.size());
  for (size_t i = 0; i < task.steps[0].relations.size(); ++i) {
    const Relation& a = task.steps[0].relations[i];
    const Relation& b = again.steps[0].relations[i];
    EXPECT_EQ(a.type, b.type);
    EXPECT_EQ(a.a.face, b.a.face);
    EXPECT_EQ(a.b.face, b.b.face);
    EXPECT_EQ(a.sense, b.sense);
    EXPECT_EQ(a.offset, b.offset);
  }
}

}  // namespace
}  // namespace handey::test
