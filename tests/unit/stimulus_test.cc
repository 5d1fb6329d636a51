#include <myocem/cell/stimulus.h>

#include <gtest/gtest.h>

using myocem::cell::Stimulus;

TEST(Stimulus, PulsesAreHalfOpenIntervals)
{
  const auto s = Stimulus::from_times(150, 0.5, {0.0, 50.0});
  EXPECT_EQ(s.current(-0.1), 0.0);
  EXPECT_EQ(s.current(0.0), 150.0);
  EXPECT_EQ(s.current(0.49), 150.0);
  EXPECT_EQ(s.current(0.5), 0.0);
  EXPECT_EQ(s.current(50.25), 150.0);
  EXPECT_EQ(s.onsets(49.0).size(), 1u);
}
