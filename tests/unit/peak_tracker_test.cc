#include <myocem/base/peak_tracker.h>

#include <gtest/gtest.h>

#include <cmath>

TEST(PeakTracker, ParabolaIsExactForAQuadraticSignal)
{
  myocem::PeakTracker p;
  const double        h = 0.3;
  for (int i = 0; i < 20; ++i)
    {
      const double t = i * h;
      p.add(t, 5.0 - 2.0 * (t - 2.345) * (t - 2.345));
    }
  EXPECT_NEAR(p.peak_time(), 2.345, 1e-12);
  EXPECT_NEAR(p.peak_value(), 5.0, 1e-12);
}

TEST(PeakTracker, InterpolationBeatsTheSampleGrid)
{
  myocem::PeakTracker p;
  const double        h = 0.05;
  for (int i = 0; i < 100; ++i)
    p.add(i * h, std::sin(i * h)); // maximum at pi/2
  EXPECT_NEAR(p.peak_time(), M_PI / 2, 1e-4);
  EXPECT_NEAR(p.peak_value(), 1.0, 1e-6);
}

TEST(PeakTracker, NoPeakBeforeThreeSamples)
{
  myocem::PeakTracker p;
  p.add(0, 1);
  p.add(1, 2);
  EXPECT_TRUE(std::isnan(p.peak_value()));
}
