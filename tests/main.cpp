// CppUTest runner for every unit suite. Prints "unit: N passed, M failed" last, which tests/run.sh sums.
#include "CppUTest/CommandLineTestRunner.h"
#include "CppUTest/TestPlugin.h"
#include "CppUTest/TestRegistry.h"
#include "CppUTest/TestResult.h"

namespace {
class CountingPlugin : public TestPlugin {
public:
    CountingPlugin() : TestPlugin("counting") {}
    void preTestAction(UtestShell&, TestResult& r) override { m_before = r.getFailureCount(); }
    void postTestAction(UtestShell&, TestResult& r) override {
        if (r.getFailureCount() > m_before) ++failed; else ++passed;
    }
    int passed = 0, failed = 0;
private:
    size_t m_before = 0;
};
}  // namespace

int main(int ac, char** av) {
    CountingPlugin counting;
    TestRegistry::getCurrentRegistry()->installPlugin(&counting);
    int rc = CommandLineTestRunner::RunAllTests(ac, av);
    std::printf("unit: %d passed, %d failed\n", counting.passed, counting.failed);
    return rc;
}
