// Killed in the middle of a save: a writer process saves one file over and
// over, alternating two complete, different versions of a few megabytes (raw bytes through
// writeFileAtomically, and a task, a plan and a scene through their save functions). It is
// killed with SIGKILL at seeded random moments, many times; after every kill the file on disk
// must be exactly one of the two versions (compared whole, digests in the message), and at
// most the killed writer's own temporary may be left, which the next write removes.
//
// The writer is a fork of this test process (no exec), so it needs no program of its own.

#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <iostream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/common/atomic_file.hpp"
#include "core/common/digest.hpp"
#include "core/task/plan.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace fs = std::filesystem;

namespace handey {
namespace {

constexpr std::uint64_t kSeed = 12005;
// A kill lands up to this long after the writer reported its first complete save: several
// saves of a few megabytes, so it falls in every phase of one (open, write, sync, rename).
constexpr int kMaxDelayUs = 30000;
constexpr int kGuardMs = 60000;  // a writer that never reports a save: a hang, not a timing

std::string digestOf(const std::string& text) {
  Digest d;
  d.add(text);
  return d.hex();
}

std::vector<std::string> temporaries(const fs::path& dir, const std::string& name) {
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string file = entry.path().filename().string();
    if (file.rfind(name + ".tmp.", 0) == 0) out.push_back(file);
  }
  return out;
}

using SaveFunction = std::function<void(int version, const std::string& path)>;

// Saves `version`, then the other one, and so on, reporting each complete save on `report`,
// until killed.
[[noreturn]] void writeForever(const SaveFunction& save, const std::string& path, int version,
                               int report) {
  try {
    for (;; version ^= 1) {
      save(version, path);
      const char done = static_cast<char>('0' + version);
      if (::write(report, &done, 1) != 1) ::_exit(4);
    }
  } catch (...) {
    ::_exit(3);
  }
}

struct KillCounts {
  int kills = 0;
  int seen[2] = {0, 0};  ///< kills after which the file held version 0 / 1
  int interrupted = 0;   ///< kills that left the writer's temporary: it died inside a save
};

// Starts the writer `iterations` times and kills it at a seeded random moment each time.
KillCounts killDuringSaves(const SaveFunction& save, const fs::path& dir, const std::string& name,
                           int iterations, std::uint64_t seed) {
  const std::string path = (dir / name).string();
  std::string versions[2];
  for (int v = 0; v < 2; ++v) {
    // References saved by the same function in the same folder (relative paths match).
    const std::string reference = (dir / ("reference" + std::to_string(v) + "." + name)).string();
    save(v, reference);
    versions[v] = readFile(reference);
  }
  EXPECT_NE(versions[0], versions[1]);
  save(0, path);

  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> delay_us(0, kMaxDelayUs);
  KillCounts counts;
  for (int k = 0; k < iterations; ++k) {
    int fds[2];
    if (::pipe(fds) != 0) {
      ADD_FAILURE() << "pipe failed";
      break;
    }
    const pid_t writer = ::fork();
    if (writer == 0) {
      ::close(fds[0]);
      writeForever(save, path, k % 2, fds[1]);
    }
    ::close(fds[1]);
    pollfd ready{fds[0], POLLIN, 0};
    char first = 0;
    const bool started = ::poll(&ready, 1, kGuardMs) == 1 && ::read(fds[0], &first, 1) == 1;
    if (started) std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    ::kill(writer, SIGKILL);
    int status = 0;
    ::waitpid(writer, &status, 0);
    ::close(fds[0]);
    if (!started) {
      ADD_FAILURE() << "iteration " << k << ": the writer reported no complete save (exit status "
                    << status << ")";
      break;
    }
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        << "iteration " << k << ": the writer ended by itself (status " << status << ")";
    ++counts.kills;

    const std::string on_disk = readFile(path);
    const int which = on_disk == versions[0] ? 0 : on_disk == versions[1] ? 1 : -1;
    if (which < 0) {
      ADD_FAILURE() << "iteration " << k << " (seed " << seed << "): " << path << " is neither "
                    << "version: " << on_disk.size() << " bytes, digest " << digestOf(on_disk)
                    << "; version 0 has " << versions[0].size() << " bytes, digest "
                    << digestOf(versions[0]) << "; version 1 has " << versions[1].size()
                    << " bytes, digest " << digestOf(versions[1]);
      break;
    }
    ++counts.seen[which];
    const std::vector<std::string> temps = temporaries(dir, name);
    // The writers before it were removed by its first save; only its own may be left.
    EXPECT_LE(temps.size(), 1u) << "iteration " << k << ": " << temps.size() << " temporaries";
    counts.interrupted += temps.empty() ? 0 : 1;
  }
  // The next successful write cleans up what the last killed writer left.
  save(1, path);
  EXPECT_EQ(readFile(path), versions[1]);
  EXPECT_TRUE(temporaries(dir, name).empty());
  std::cout << name << ": " << counts.kills << " kills (seed " << seed << "), " << counts.seen[0]
            << " left version 0, " << counts.seen[1] << " version 1, " << counts.interrupted
            << " inside a save; " << versions[0].size() << " bytes a version\n";
  return counts;
}

void expectBothVersionsSeen(const KillCounts& counts, int iterations) {
  EXPECT_EQ(counts.kills, iterations);
  // The writers start with version 0 and 1 in turn, so both must be found on disk.
  EXPECT_GT(counts.seen[0], 0);
  EXPECT_GT(counts.seen[1], 0);
}

TEST(AtomicKill, RawBytesAreAlwaysTheOldOrTheNewVersionWhole) {
  std::string contents[2];
  for (int v = 0; v < 2; ++v) {
    std::mt19937_64 rng(kSeed + static_cast<std::uint64_t>(v));
    std::string& text = contents[v];
    text = "handey kill test, version " + std::to_string(v) + "\n";
    text.reserve(3u << 20);
    while (text.size() < (3u << 20)) {
      const std::uint64_t word = rng();
      text.append(reinterpret_cast<const char*>(&word), sizeof word);
    }
  }
  const SaveFunction save = [&](int v, const std::string& path) {
    writeFileAtomically(path, contents[v]);
  };
  constexpr int kIterations = 80;
  const KillCounts counts = killDuringSaves(save, test::tempDir(), "depth.png", kIterations, kSeed);
  expectBothVersionsSeen(counts, kIterations);
  // Nearly every kill lands inside a save (the writer does nothing else); at least one must,
  // or the test would not have tested anything.
  EXPECT_GT(counts.interrupted, 0);
}

TEST(AtomicKill, TaskFilesAreAlwaysTheOldOrTheNewVersionWhole) {
  Task tasks[2];
  for (int v = 0; v < 2; ++v) {
    TaskStep step;
    step.place = "A";
    step.on = "B";
    for (int i = 0; i < 4000; ++i) {
      Relation r;
      r.type = i % 3 == 0 ? RelationType::Parallel : RelationType::Against;
      r.a.face = i % 11;
      r.b.face = (i + v) % 7;
      if (r.type == RelationType::Parallel)
        r.sense = Sense::Same;
      else
        r.offset = 1e-4 * (i % 13) + 1e-3 * v;
      step.relations.push_back(r);
    }
    tasks[v].steps.push_back(step);
  }
  const SaveFunction save = [&](int v, const std::string& path) { saveTask(tasks[v], path); };
  constexpr int kIterations = 25;
  expectBothVersionsSeen(
      killDuringSaves(save, test::tempDir(), "a.task.json", kIterations, kSeed + 1), kIterations);
}

TEST(AtomicKill, PlanFilesAreAlwaysTheOldOrTheNewVersionWhole) {
  Plan plans[2];
  for (int v = 0; v < 2; ++v) {
    Plan& plan = plans[v];
    plan.status = Plan::Status::Ok;
    plan.scene = "figure1.scene.json";
    plan.scene_fingerprint = "kill-test-" + std::to_string(v);
    for (int m = 0; m < 20; ++m) {
      PlanOp op;
      op.kind = PlanOp::Kind::Move;
      op.purpose = "to the goal";
      op.planner = "line";
      for (int w = 0; w < 300; ++w) {
        Eigen::VectorXd q(6);
        for (int j = 0; j < 6; ++j) q[j] = 0.001 * (m + w + j) + 0.1 * v;
        op.path.push_back(q);
        op.times.push_back(0.01 * w);
      }
      plan.ops.push_back(op);
    }
  }
  const SaveFunction save = [&](int v, const std::string& path) { savePlan(plans[v], path); };
  constexpr int kIterations = 25;
  expectBothVersionsSeen(
      killDuringSaves(save, test::tempDir(), "f1.plan.json", kIterations, kSeed + 2), kIterations);
}

TEST(AtomicKill, SceneFilesAreAlwaysTheOldOrTheNewVersionWhole) {
  const Scene base = loadScene(test::modelPath("scenes/figure1.scene.json"));
  Scene scenes[2] = {base, base};
  for (int v = 0; v < 2; ++v) {
    for (int i = 0; i < 800; ++i) {
      test::addBox(scenes[v], "crate_" + std::to_string(i), BodyRole::Obstacle,
                   Eigen::Vector3d(0.01, 0.02, 0.03),
                   test::translation(0.001 * i, 0.002 * v, 1.0 + 0.0001 * i));
    }
  }
  const SaveFunction save = [&](int v, const std::string& path) { saveScene(scenes[v], path); };
  constexpr int kIterations = 25;
  expectBothVersionsSeen(
      killDuringSaves(save, test::tempDir(), "cell.scene.json", kIterations, kSeed + 3),
      kIterations);
}

}  // namespace
}  // namespace handey
