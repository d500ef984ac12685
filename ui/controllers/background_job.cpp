#include "ui/controllers/background_job.hpp"

#include <QObject>
#include <QThread>
#include <utility>

namespace handey {

BackgroundJob::~BackgroundJob() {
  if (thread_) {
    thread_->wait();
    delete thread_;
  }
}

void BackgroundJob::start(QObject* context, std::function<void()> work,
                          std::function<void()> done) {
  thread_ = QThread::create(std::move(work));
  // finished is emitted in the job's thread; the context object makes this a queued call in
  // the owner's thread.
  QObject::connect(thread_, &QThread::finished, context, [this, done = std::move(done)] {
    thread_->wait();
    thread_->deleteLater();
    thread_ = nullptr;
    done();
  });
  thread_->start();
}

void BackgroundJob::wait() {
  if (thread_) thread_->wait();
}

}  // namespace handey
