// writeFileAtomically: the new content complete or the old one, permissions and symbolic links
// kept, a unique temporary per writer (threads saving one file at once), no temporary left
// after a failure, and a killed writer's temporary removed by the next write.
// writeFilesAtomically: files that belong together, all replaced or none.

#include "core/common/atomic_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "core/common/error.hpp"
#include "tests/support/test_support.hpp"

namespace fs = std::filesystem;

namespace handey {
namespace {

// Files in `dir` whose name starts with `name` + ".tmp.": the temporaries of that target.
std::vector<std::string> temporaries(const fs::path& dir, const std::string& name) {
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string file = entry.path().filename().string();
    if (file.rfind(name + ".tmp.", 0) == 0) out.push_back(file);
  }
  return out;
}

// The id of a process that has exited and been reaped: certainly not running.
pid_t deadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

TEST(AtomicFile, WritesAndReplacesWholeFilesAndLeavesNoTemporary) {
  const fs::path dir = test::tempDir();
  const std::string path = (dir / "a.json").string();
  writeFileAtomically(path, "first");
  EXPECT_EQ(readFile(path), "first");
  writeFileAtomically(path, std::string(100000, 'x'));
  EXPECT_EQ(readFile(path), std::string(100000, 'x'));
  writeFileAtomically(path, "");
  EXPECT_EQ(readFile(path), "");
  EXPECT_TRUE(temporaries(dir, "a.json").empty());
}

TEST(AtomicFile, KeepsThePermissionsOfTheFileItReplaces) {
  const fs::path dir = test::tempDir();
  const std::string path = (dir / "private.json").string();
  writeFileAtomically(path, "v1");
  fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write);
  writeFileAtomically(path, "v2");
  EXPECT_EQ(fs::status(path).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(readFile(path), "v2");
}

TEST(AtomicFile, WritesThroughASymbolicLinkAndKeepsTheLink) {
  const fs::path dir = test::tempDir();
  fs::create_directories(dir / "real");
  const fs::path target = dir / "real" / "scene.json";
  writeFileAtomically(target.string(), "old");
  const fs::path link = dir / "link.json";
  fs::create_symlink(target, link);
  writeFileAtomically(link.string(), "new");
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(readFile(target.string()), "new");
  EXPECT_TRUE(temporaries(dir, "link.json").empty());
  EXPECT_TRUE(temporaries(dir / "real", "scene.json").empty());
}

TEST(AtomicFile, AFailedWriteThrowsNamingThePathAndLeavesTheOldFileAndNoTemporary) {
  const fs::path dir = test::tempDir();
  // The folder does not exist: nothing can be created.
  test::expectError([&] { writeFileAtomically((dir / "missing" / "x.json").string(), "x"); },
                    (dir / "missing" / "x.json").string(), "", "cannot write");
  // The target is a folder: the rename fails after the temporary was written.
  const fs::path folder = dir / "taken";
  fs::create_directories(folder / "inside");
  test::expectError([&] { writeFileAtomically(folder.string(), "x"); }, folder.string(), "",
                    "cannot replace");
  EXPECT_TRUE(temporaries(dir, "taken").empty());
  EXPECT_TRUE(fs::is_directory(folder / "inside"));
}

TEST(AtomicFile, FilesWrittenTogetherAreAllReplacedOrNoneIs) {
  const fs::path dir = test::tempDir();
  const std::string png = (dir / "d.png").string(), camera = (dir / "d.json").string();
  writeFilesAtomically({{png, "map 1"}, {camera, "camera 1"}});
  EXPECT_EQ(readFile(png), "map 1");
  EXPECT_EQ(readFile(camera), "camera 1");
  // The second cannot be written (its folder is missing): the first keeps its old version.
  const std::string lost = (dir / "missing" / "d.json").string();
  test::expectError(
      [&] {
        writeFilesAtomically({{png, "map 2"}, {lost, "camera 2"}});
      },
      lost, "", "cannot write");
  EXPECT_EQ(readFile(png), "map 1");
  EXPECT_TRUE(temporaries(dir, "d.png").empty());
  // The first cannot be written: the second is not touched either.
  test::expectError(
      [&] {
        writeFilesAtomically({{lost, "x"}, {camera, "camera 2"}});
      },
      lost, "", "cannot write");
  EXPECT_EQ(readFile(camera), "camera 1");
  EXPECT_TRUE(temporaries(dir, "d.json").empty());
  writeFilesAtomically({{png, "map 2"}, {camera, "camera 2"}});
  EXPECT_EQ(readFile(png), "map 2");
  EXPECT_EQ(readFile(camera), "camera 2");
}

TEST(AtomicFile, ConcurrentWritersOfOneFileNeverShareATemporary) {
  const fs::path dir = test::tempDir();
  const std::string path = (dir / "shared.json").string();
  constexpr int kThreads = 4;
  constexpr int kWrites = 40;
  std::vector<std::string> contents;
  for (int t = 0; t < kThreads; ++t) contents.push_back(std::string(200000 + t, char('a' + t)));
  std::vector<std::thread> threads;
  std::vector<int> failures(kThreads, 0);
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kWrites; ++i) {
        try {
          writeFileAtomically(path, contents[static_cast<std::size_t>(t)]);
        } catch (const std::exception&) {
          ++failures[static_cast<std::size_t>(t)];
        }
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(failures[static_cast<std::size_t>(t)], 0);
  // One writer's content, whole: a shared temporary would have mixed two of them.
  const std::string final_content = readFile(path);
  EXPECT_TRUE(std::find(contents.begin(), contents.end(), final_content) != contents.end())
      << "size " << final_content.size();
  EXPECT_TRUE(temporaries(dir, "shared.json").empty());
}

TEST(AtomicFile, TheNextWriteRemovesTheTemporaryOfAKilledWriterOnly) {
  const fs::path dir = test::tempDir();
  const std::string path = (dir / "task.json").string();
  writeFileAtomically(path, "v1");
  const pid_t dead = deadPid();
  const fs::path stale = dir / ("task.json.tmp." + std::to_string(dead) + ".0");
  const fs::path stale_old_style = dir / ("task.json.tmp." + std::to_string(dead));
  // Process 1 (init) is running: its temporary, if it had one, is still being written.
  const fs::path live = dir / "task.json.tmp.1.0";
  const fs::path other = dir / "task.json.tmp.notes";  // not a temporary of ours
  for (const fs::path& p : {stale, stale_old_style, live, other})
    writeFileAtomically(p.string(), "x");
  writeFileAtomically(path, "v2");
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_FALSE(fs::exists(stale_old_style));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(other));
  EXPECT_EQ(readFile(path), "v2");
}

}  // namespace
}  // namespace handey
