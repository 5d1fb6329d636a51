#include <myocem/cell/generated_model.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

// The kernels' inline exp against the long-double exp of the C library.
TEST(KernelExp, RelativeErrorBelowTwoUlp)
{
  std::mt19937 generator(7);
  for (const double range : {5.0, 50.0, 700.0})
    {
      std::uniform_real_distribution<double> uniform(-range, range);
      double                                 worst = 0;
      for (int i = 0; i < 200000; ++i)
        {
          const double      x     = uniform(generator);
          const long double exact = std::exp(static_cast<long double>(x));
          const double      error = std::fabs(static_cast<double>((myocem::cell::kernel_exp(x) - exact) / exact));
          worst                   = std::max(worst, error);
        }
      EXPECT_LT(worst, 4.5e-16) << "range " << range;
    }
  EXPECT_EQ(myocem::cell::kernel_exp(0.0), 1.0);
  EXPECT_NEAR(myocem::cell::kernel_exp(1.0), M_E, 4e-16 * M_E);
  // Clamped outside [-708, 709] instead of overflowing.
  EXPECT_TRUE(std::isfinite(myocem::cell::kernel_exp(1000.0)));
  EXPECT_GE(myocem::cell::kernel_exp(-1000.0), 0.0);
}
