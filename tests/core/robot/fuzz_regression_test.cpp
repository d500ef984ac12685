// Regressions found by fuzzing the URDF reader (tests/fuzz, README "Fuzzing"), inputs inline.

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "core/common/error.hpp"
#include "core/robot/arm_model.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

std::string writeUrdf(const std::string& name, const std::string& joints) {
  const std::string path = test::tempDir() + "/" + name;
  std::ofstream(path) << "<robot name=\"r\"><link name=\"base\"/><link name=\"l1\"/>"
                         "<link name=\"l2\"/><link name=\"l3\"/>"
                      << joints << "</robot>\n";
  return path;
}

std::string revolute(const std::string& name, const std::string& parent, const std::string& child) {
  return "<joint name=\"" + name + "\" type=\"revolute\"><parent link=\"" + parent +
         "\"/><child link=\"" + child +
         "\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" "
         "velocity=\"1\"/></joint>";
}

void expectRefused(const std::string& path, const std::string& joint, const std::string& text) {
  try {
    ArmModel::loadUrdf(path);
    FAIL() << path << " was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.field(), "joint '" + joint + "'") << e.what();
    EXPECT_NE(e.detail().find(text), std::string::npos) << e.what();
  }
}

// fuzz_urdf: the PUMA's joint6 with its child changed to link2 gave link2 a second parent and
// closed a loop link2 .. link5; urdfdom built the cycle (and leaked it). When its root was still
// unique the model was returned, and walking the chain to the tool link followed the loop for
// ever (a recursion that overflowed the stack, with no tool link named).
TEST(UrdfFuzzRegression, ALinkWithTwoParentJointsIsRefused) {
  const std::string path =
      writeUrdf("two_parents.urdf", revolute("j1", "base", "l1") + revolute("j2", "l1", "l2") +
                                        revolute("j3", "l2", "l3") +
                                        "<joint name=\"j4\" type=\"fixed\"><parent link=\"l3\"/>"
                                        "<child link=\"l2\"/></joint>");
  expectRefused(path, "j4", "already the child of joint 'j2'");
}

TEST(UrdfFuzzRegression, JointsThatCloseALoopAreRefused) {
  // Every link has one parent, but l1 -> l2 -> l3 -> l1 hangs off nothing: a loop, no chain.
  const std::string path =
      writeUrdf("loop.urdf", revolute("j2", "l1", "l2") + revolute("j3", "l2", "l3") +
                                 revolute("j4", "l3", "l1"));
  try {
    ArmModel::loadUrdf(path);
    FAIL() << "a loop of joints was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(e.detail().find("loop"), std::string::npos) << e.what();
  }
}

TEST(UrdfFuzzRegression, TheTreeCheckLeavesAValidChainAlone) {
  const std::string path =
      writeUrdf("chain.urdf", revolute("j1", "base", "l1") + revolute("j2", "l1", "l2") +
                                  revolute("j3", "l2", "l3"));
  const ArmModelPtr arm = ArmModel::loadUrdf(path);
  EXPECT_EQ(arm->dof(), 3);
  EXPECT_EQ(arm->toolLink(), "l3");
}

}  // namespace
}  // namespace handey
