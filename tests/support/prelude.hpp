// Forced include for every test file: standard and library headers must come before CppUTest's
// operator-new macros (its memory-leak detector redefines new), so they are all pulled in here first.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>
#include <Eigen/Dense>
#include <erfa.h>
