#include "server/sim/math.h"

#include <cmath>

#include "gtest/gtest.h"

namespace evo::sim {
namespace {

TEST(SinCosTest, MatchesLibmClosely) {
  double worst = 0;
  for (int i = -200000; i <= 200000; ++i) {
    const double x = i * 0.01;
    const SinCosResult r = SinCos(x);
    worst = std::max(worst, std::fabs(r.sin - std::sin(x)));
    worst = std::max(worst, std::fabs(r.cos - std::cos(x)));
  }
  EXPECT_LT(worst, 4e-16);
}

}  // namespace
}  // namespace evo::sim
