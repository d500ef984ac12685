#pragma once
// One job at a time in a thread of its own (planning, executing, connecting to the robot), its
// result taken in the owner's thread once the thread has ended. What a job computes and how it
// is cancelled (an atomic flag the job's options point at) stay with the owner.

#include <functional>

class QObject;
class QThread;

namespace handey {

class BackgroundJob {
 public:
  BackgroundJob() = default;
  BackgroundJob(const BackgroundJob&) = delete;
  BackgroundJob& operator=(const BackgroundJob&) = delete;
  /// Waits for a job still running (the owner asks it to stop first).
  ~BackgroundJob();

  /// A job was started and its `done` has not been called yet.
  bool running() const { return thread_ != nullptr; }

  /// Runs `work` in a new thread. `done` is called in `context`'s thread, from its event loop,
  /// after `work` has returned and the thread has ended; running() is false by then, so `done`
  /// may start the next job. Only one job at a time: the caller checks running() first.
  void start(QObject* context, std::function<void()> work, std::function<void()> done);

  /// Blocks until a running job's `work` has returned (its `done` is not called here). The
  /// owner calls it in its destructor, before its members the job may use are destroyed.
  void wait();

 private:
  QThread* thread_ = nullptr;
};

}  // namespace handey
