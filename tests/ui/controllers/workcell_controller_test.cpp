// WorkcellController: loading the bundled workcell, and load errors that leave the previous
// workcell in place and say which file is wrong.

#include "ui/controllers/workcell_controller.hpp"

#include <gtest/gtest.h>

#include <QCoreApplication>
#include <QFileInfo>
#include <QSignalSpy>
#include <fstream>
#include <limits>

#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

QCoreApplication& app() {
  static int argc = 1;
  static char name[] = "handey_test_ui_controllers";
  static char* argv[] = {name, nullptr};
  static QCoreApplication instance(argc, argv);
  return instance;
}

class WorkcellControllerTest : public ::testing::Test {
 protected:
  void SetUp() override { app(); }
  const QString figure1 = QString::fromStdString(test::modelPath("scenes/figure1.scene.json"));
};

std::string writeFile(const std::string& name, const std::string& text) {
  const std::string path = test::tempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST_F(WorkcellControllerTest, LoadsFigure1WithEveryBodyAndTheArm) {
  WorkcellController workcell;
  QSignalSpy loaded(&workcell, &WorkcellController::sceneLoaded);
  QSignalSpy errors(&workcell, &WorkcellController::errorOccurred);
  QSignalSpy status(&workcell, &WorkcellController::statusChanged);

  ASSERT_TRUE(workcell.loadScene(figure1)) << "errors: " << errors.size();
  EXPECT_EQ(loaded.size(), 1);
  EXPECT_EQ(errors.size(), 0);
  ASSERT_TRUE(workcell.hasScene());
  const Scene reference = loadScene(figure1.toStdString());
  EXPECT_EQ(workcell.scene().bodies().size(), reference.bodies().size());
  EXPECT_GE(workcell.scene().bodies().size(), 8u);
  for (const char* name : {"table", "A", "B"}) {
    EXPECT_NE(workcell.scene().findBody(name), nullptr) << name;
  }
  ASSERT_NE(workcell.arm(), nullptr);
  EXPECT_EQ(workcell.arm()->dof(), 6);
  EXPECT_EQ(workcell.configuration().size(), 6);
  // Without a saved state the arm stands at home.
  if (reference.state.q.empty() && reference.robot.home.size() == 6) {
    for (int i = 0; i < 6; ++i)
      EXPECT_DOUBLE_EQ(workcell.configuration()[i], reference.robot.home[i]);
  }
  ASSERT_FALSE(status.isEmpty());
  EXPECT_TRUE(status.last().at(0).toString().contains("bodies"));
}

TEST_F(WorkcellControllerTest, MissingSceneIsAnErrorNamingTheFileAndKeepsThePreviousScene) {
  WorkcellController workcell;
  ASSERT_TRUE(workcell.loadScene(figure1));
  const std::size_t bodies = workcell.scene().bodies().size();
  QSignalSpy loaded(&workcell, &WorkcellController::sceneLoaded);
  QSignalSpy errors(&workcell, &WorkcellController::errorOccurred);

  const QString missing = QString::fromStdString(test::tempDir() + "/no_such.scene.json");
  EXPECT_FALSE(workcell.loadScene(missing));
  EXPECT_EQ(loaded.size(), 0);
  ASSERT_EQ(errors.size(), 1);
  EXPECT_TRUE(errors.first().at(0).toString().contains("no_such.scene.json"))
      << errors.first().at(0).toString().toStdString();
  ASSERT_TRUE(workcell.hasScene());
  EXPECT_EQ(workcell.scene().bodies().size(), bodies);
  EXPECT_EQ(workcell.scenePath(), QFileInfo(figure1).absoluteFilePath());
  EXPECT_NE(workcell.arm(), nullptr);
}

TEST_F(WorkcellControllerTest, MalformedSceneIsAnErrorNamingTheFile) {
  WorkcellController workcell;
  ASSERT_TRUE(workcell.loadScene(figure1));
  QSignalSpy errors(&workcell, &WorkcellController::errorOccurred);
  const std::string bad = writeFile("broken.scene.json", "{\"format\": \"handey-scene/1\", ");
  EXPECT_FALSE(workcell.loadScene(QString::fromStdString(bad)));
  ASSERT_EQ(errors.size(), 1);
  EXPECT_TRUE(errors.first().at(0).toString().contains("broken.scene.json"))
      << errors.first().at(0).toString().toStdString();
  EXPECT_EQ(workcell.scene().bodies().size(), loadScene(figure1.toStdString()).bodies().size());
}

TEST_F(WorkcellControllerTest, UnknownKeyIsAnErrorAndNothingIsLoaded) {
  WorkcellController workcell;
  QSignalSpy errors(&workcell, &WorkcellController::errorOccurred);
  const std::string bad =
      writeFile("typo.scene.json", R"({"format": "handey-scene/1", "bodeis": []})");
  EXPECT_FALSE(workcell.loadScene(QString::fromStdString(bad)));
  ASSERT_EQ(errors.size(), 1);
  EXPECT_TRUE(errors.first().at(0).toString().contains("typo.scene.json"));
  EXPECT_FALSE(workcell.hasScene());
  EXPECT_EQ(workcell.arm(), nullptr);
}

TEST_F(WorkcellControllerTest, RejectsAConfigurationOfTheWrongSizeOrOutsideTheLimits) {
  WorkcellController workcell;
  ASSERT_TRUE(workcell.loadScene(figure1));
  const Eigen::VectorXd before = workcell.configuration();
  QSignalSpy changed(&workcell, &WorkcellController::configurationChanged);
  QSignalSpy errors(&workcell, &WorkcellController::errorOccurred);

  EXPECT_FALSE(workcell.setConfiguration(Eigen::VectorXd::Zero(5)));
  Eigen::VectorXd far = before;
  far[0] = workcell.arm()->joints()[0].upper + 1.0;
  EXPECT_FALSE(workcell.setConfiguration(far));
  Eigen::VectorXd nan = before;
  nan[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(workcell.setConfiguration(nan));
  EXPECT_EQ(errors.size(), 3);
  EXPECT_EQ(changed.size(), 0);
  EXPECT_TRUE(workcell.configuration().isApprox(before));

  Eigen::VectorXd inside = before;
  const Joint& j = workcell.arm()->joints()[1];
  inside[1] = 0.5 * (j.lower + j.upper);
  EXPECT_TRUE(workcell.setConfiguration(inside));
  EXPECT_EQ(changed.size(), 1);
  EXPECT_DOUBLE_EQ(workcell.configuration()[1], inside[1]);
}

TEST_F(WorkcellControllerTest, SavesTheWorldAsItIsAndRefusesAPlaceItCannotWrite) {
  WorkcellController workcell;
  ASSERT_TRUE(workcell.loadScene(figure1));
  // The operator's world after an execution: A moved.
  Scene world = workcell.scene();
  Pose moved = world.body("A").pose;
  moved.translation() += Eigen::Vector3d(0.01, 0.02, 0.0);
  world.setPose("A", moved);
  const QString path = QString::fromStdString(test::tempDir() + "/saved.scene.json");
  QSignalSpy errors(&workcell, &WorkcellController::errorOccurred);
  ASSERT_TRUE(workcell.saveScene(path, &world));
  EXPECT_EQ(errors.count(), 0);
  const Scene back = loadScene(path.toStdString());  // meshes found from the new place
  EXPECT_EQ(back.bodies().size(), world.bodies().size());
  EXPECT_LT((back.body("A").pose.translation() - moved.translation()).norm(), 1e-9);
  // Without a world, the loaded scene.
  ASSERT_TRUE(workcell.saveScene(path));
  EXPECT_LT((loadScene(path.toStdString()).body("A").pose.translation() -
             workcell.scene().body("A").pose.translation())
                .norm(),
            1e-9);
  const QString nowhere = QString::fromStdString(test::tempDir() + "/no/such/dir/x.scene.json");
  EXPECT_FALSE(workcell.saveScene(nowhere));
  ASSERT_EQ(errors.count(), 1);
  EXPECT_TRUE(errors.last().at(0).toString().contains(nowhere));
  EXPECT_FALSE(QFileInfo::exists(nowhere));
}

}  // namespace
}  // namespace handey
