// fw::CorrLoader's worker thread: its stack is the helpers' bounded one (mlockall locks every thread's
// whole stack, so a default 8 MiB thread would lock 8 MiB for a parser that needs about 11 KB).
#include "firmware/corr_loader.hpp"

#include <pthread.h>

#include <memory>

#include "CppUTest/TestHarness.h"
#include "firmware/rt_thread.hpp"

TEST_GROUP(CorrLoader){};

TEST(CorrLoader, WorkerRunsOnTheHelpersBoundedStack) {
    auto buffer = std::make_unique<corr::CorrectionBuffer>();
    char text[64];
    fw::CorrLoader loader(*buffer, text, sizeof text);
    CHECK_TRUE(loader.workerRunning());
    pthread_attr_t attr;
    LONGS_EQUAL(0, pthread_getattr_np(loader.workerHandle(), &attr));
    std::size_t stack = 0;
    LONGS_EQUAL(0, pthread_attr_getstacksize(&attr, &stack));
    (void)pthread_attr_destroy(&attr);
    UNSIGNED_LONGS_EQUAL(fw::kHelperStack, stack);
}
