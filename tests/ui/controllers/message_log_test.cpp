// MessageLog: keeps entries with their level, bounded, and announces each one.

#include "ui/controllers/message_log.hpp"

#include <gtest/gtest.h>

#include <QSignalSpy>

#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

TEST(MessageLogTest, KeepsLevelsInOrderAndDropsTheOldestBeyondCapacity) {
  MessageLog log(nullptr, 3);
  QSignalSpy added(&log, &MessageLog::entryAdded);
  log.info("one");
  log.error("two");
  log.warning("three");
  log.info("four");
  EXPECT_EQ(added.size(), 4);
  ASSERT_EQ(log.entries().size(), 3);
  EXPECT_EQ(log.entries()[0].text, "two");
  EXPECT_EQ(log.entries()[0].level, LogEntry::Level::Error);
  EXPECT_EQ(log.entries()[2].text, "four");
  EXPECT_TRUE(MessageLog::format(log.entries()[0]).contains("[error] two"));
  EXPECT_FALSE(MessageLog::format(log.entries()[2]).contains("[error]"));
}

TEST(MessageLogTest, FollowsAControllersStatusAndErrors) {
  MessageLog log;
  WorkcellController workcell;
  log.follow(&workcell);
  emit workcell.statusChanged("loading");
  EXPECT_FALSE(workcell.loadScene("/nonexistent/folder/x.scene.json"));
  ASSERT_GE(log.entries().size(), 2);
  EXPECT_EQ(log.entries().front().text, "loading");
  EXPECT_EQ(log.entries().back().level, LogEntry::Level::Error);
  EXPECT_TRUE(log.entries().back().text.contains("x.scene.json"));
}

}  // namespace
}  // namespace handey
