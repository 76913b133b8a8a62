// Google Benchmark entry point for every bench in tests/bench/.
#include <benchmark/benchmark.h>
BENCHMARK_MAIN();
