// The progress a run hands its stages: a worker thread's view calls no callback but still hears
// the run's cancel, and both views stop once the flag of a failure beside them is set.
#include <gtest/gtest.h>

#include <atomic>

#include "core/error.hpp"
#include "core/progress.hpp"

namespace urbandict {
namespace {

int count_calls(double, const char*, void* user) {
  ++*static_cast<int*>(user);
  return 1;
}

TEST(Progress, AWorkersViewCallsNoCallbackAndHearsTheRunsCancel) {
  int calls = 0;
  std::atomic<bool> cancelled{false}, stop{false};
  const progress run(&count_calls, &calls, &cancelled);
  const progress worker = run.sub(0.2, 0.4).on_worker(&stop);
  worker.report(0.5, "on a worker");
  EXPECT_EQ(calls, 0);
  run.report(0.5, "on the run's thread");
  EXPECT_EQ(calls, 1);
  cancelled = true;
  EXPECT_THROW(worker.check(), interrupted);
}

TEST(Progress, StopsOnceTheFlagOfAFailureBesideItIsSet) {
  int calls = 0;
  std::atomic<bool> stop{false};
  const progress run(&count_calls, &calls, nullptr);
  const progress stopping = run.stopping_on(&stop), worker = run.on_worker(&stop);
  EXPECT_NO_THROW(stopping.report(0.1, "before"));
  EXPECT_NO_THROW(worker.check());
  EXPECT_EQ(calls, 1);
  stop = true;
  EXPECT_THROW(stopping.report(0.2, "after"), interrupted);
  EXPECT_THROW(worker.check(), interrupted);
  EXPECT_NO_THROW(run.check());  // the run's own view is not stopped by it
  EXPECT_EQ(calls, 1);
}

}  // namespace
}  // namespace urbandict
