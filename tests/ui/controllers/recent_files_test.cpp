// RecentFiles: most recent first, no duplicates, bounded, missing files hidden, persisted.

#include "ui/controllers/recent_files.hpp"

#include <gtest/gtest.h>

#include <QCoreApplication>
#include <QSettings>
#include <QSignalSpy>
#include <fstream>

#include "tests/support/test_support.hpp"

namespace handey {
namespace {

class RecentFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // Settings of this test go to a fresh folder, never to the user's configuration.
    QCoreApplication::setOrganizationName("HandeyTest");
    QCoreApplication::setApplicationName("recent_files_test");
    QSettings::setDefaultFormat(QSettings::IniFormat);
    QSettings::setPath(QSettings::IniFormat, QSettings::UserScope,
                       QString::fromStdString(test::tempDir()));
    QSettings().clear();
    dir_ = test::tempDir();
  }
  QString touch(const std::string& name) {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path) << "{}";
    return QString::fromStdString(path);
  }
  std::string dir_;
};

TEST_F(RecentFilesTest, MostRecentFirstWithoutDuplicatesAndBounded) {
  RecentFiles recent("recent/scenes", 3);
  QSignalSpy changed(&recent, &RecentFiles::changed);
  const QString a = touch("a.scene.json"), b = touch("b.scene.json"), c = touch("c.scene.json"),
                d = touch("d.scene.json");
  recent.add(a);
  recent.add(b);
  recent.add(a);
  EXPECT_EQ(recent.files(), (QStringList{a, b}));
  recent.add(c);
  recent.add(d);
  EXPECT_EQ(recent.files(), (QStringList{d, c, a}));
  EXPECT_EQ(changed.size(), 5);
}

TEST_F(RecentFilesTest, PersistsAndHidesFilesThatNoLongerExist) {
  const QString a = touch("a.scene.json"), b = touch("b.scene.json");
  {
    RecentFiles recent("recent/scenes");
    recent.add(a);
    recent.add(b);
  }
  std::remove(a.toStdString().c_str());
  RecentFiles again("recent/scenes");
  EXPECT_EQ(again.files(), (QStringList{b}));
  again.clear();
  EXPECT_TRUE(again.files().isEmpty());
}

}  // namespace
}  // namespace handey
