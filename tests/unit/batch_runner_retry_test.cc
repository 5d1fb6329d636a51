// Retry with smaller steps in cell::BatchRunner (the half-sarcomere study
// and the calibration of gamma): Heun at 5e-4 ms on the extended fast model
// overflows Ca_1 during the release of a twitch (its stable step is about
// 3e-4 ms).
#include <myocem/cell/batch_runner.h>
#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

using namespace myocem::cell;

namespace
{
  const Stimulus twitch = Stimulus::from_times(150, 0.5, {0.0});

  /// Records the times it is called at and the windows it is told of.
  struct Recorder
  {
    std::vector<double> step_times;
    std::vector<double> window_ends;

    void step(const double t) { step_times.push_back(t); }
    void window_done() { window_ends.push_back(step_times.empty() ? 0 : step_times.back()); }
  };

  void set_length(BatchRunner &run, const CellModel &model)
  {
    for (std::size_t c = 0; c < run.batch().n_cells(); ++c)
      run.batch().input(model.input_index("sarcomere length"), c) = 2.4;
  }

  /// Checks that the failure lies in the 0.1 ms window after its last good
  /// time, a window's start after the run began (the release of the
  /// twitch); returns that time.
  double expect_window_before(const BatchRunner::Failure &failure)
  {
    const double windows = failure.good_time / 0.1;
    EXPECT_NEAR(windows, std::round(windows), 1e-9);
    EXPECT_GT(failure.good_time, 0.0);
    EXPECT_GT(failure.time, failure.good_time);
    EXPECT_LE(failure.time, failure.good_time + 0.1 + 1e-12);
    return failure.good_time;
  }

  /// @p n cells of the extended fast model with Heun at 5e-4 ms, up to
  /// @p halvings halvings, at the optimal length.
  struct HeunBeyondItsLimit
  {
    HeunBeyondItsLimit(const std::size_t n, const unsigned halvings)
      : run(model, TimeIntegrator::Scheme::heun, 5e-4, n)
    {
      set_length(run, model);
      run.set_step_retry(halvings);
    }
    const CellModel model{"shorten_2007_fast_heidlauf2014"};
    BatchRunner     run;
    Recorder        observer;
  };
} // namespace

TEST(BatchRunnerRetry, ARetriedWindowStartsAgainAtHalfTheStepAndKeepsIt)
{
  HeunBeyondItsLimit heun(2, 3);
  auto &[model, run, observer] = heun;
  run.advance(5, twitch, observer);
  EXPECT_EQ(run.step_halvings(), 1u);
  EXPECT_EQ(run.last_failure().state, model.state_index_by_name("razumova/Ca_1"));
  const double t_good = expect_window_before(run.last_failure());
  // The observer saw each step of 5e-4 ms once: the retried window's first
  // try was taken back.
  ASSERT_EQ(observer.step_times.size(), 10000u);
  for (std::size_t i = 0; i < observer.step_times.size(); ++i)
    ASSERT_NEAR(observer.step_times[i], (i + 1) * 5e-4, 1e-12) << i;
  ASSERT_EQ(observer.window_ends.size(), 50u);
  EXPECT_NEAR(observer.window_ends.back(), 5, 1e-12);

  // The same as 5e-4 ms up to the window's start and 2.5e-4 ms from there,
  // to the last bit.
  BatchRunner coarse(model, TimeIntegrator::Scheme::heun, 5e-4, 2);
  set_length(coarse, model);
  coarse.advance(t_good, twitch);
  BatchRunner fine(model, TimeIntegrator::Scheme::heun, 5e-4, 2);
  set_length(fine, model);
  fine.set_step_retry(1, 1);
  fine.reset(coarse.state(0), t_good);
  fine.advance(5, twitch);
  for (unsigned k = 0; k < model.n_states(); ++k)
    for (std::size_t c = 0; c < 2; ++c)
      EXPECT_EQ(run.batch().state(k, c), fine.batch().state(k, c)) << k;
}

TEST(BatchRunnerRetry, SpentHalvingsLeaveTheBatchAtTheLastGoodState)
{
  HeunBeyondItsLimit heun(1, 0);
  auto &[model, run, observer] = heun;
  try
    {
      run.advance(5, twitch, observer);
      FAIL() << "Heun beyond its stable step did not fail";
    }
  catch (const BatchFailure &e)
    {
      const auto        &failure = run.last_failure();
      std::ostringstream expected;
      expected << "state 'razumova/Ca_1' of cell 0 is not finite at t = " << failure.time << " ms";
      const std::string message = e.what();
      EXPECT_NE(message.find(expected.str()), std::string::npos) << message;
      EXPECT_NE(message.find("after 0 halvings"), std::string::npos) << message;
      EXPECT_EQ(e.last_good_time, expect_window_before(failure));
      EXPECT_EQ(e.last_good_state, run.state(0));
      for (const double y : e.last_good_state)
        EXPECT_TRUE(std::isfinite(y));
    }
  const double t_good = run.last_failure().good_time;
  EXPECT_NEAR(run.time(), t_good, 1e-12);
  // The observer is back at the window's start: it saw the steps to it.
  ASSERT_EQ(observer.step_times.size(), std::size_t(std::lround(t_good / 5e-4)));
  EXPECT_NEAR(observer.step_times.back(), t_good, 1e-12);
}

TEST(BatchRunnerRetry, TheFailedCellIsNamed)
{
  // A NaN in one cell's start state fails every try, at every step size.
  const CellModel model("shorten_2007_fast_heidlauf2014");
  BatchRunner     run(model, TimeIntegrator::Scheme::semi_implicit, 1e-3, 11);
  set_length(run, model);
  run.set_step_retry(2);
  const unsigned Vm          = model.state_index("Vm");
  run.batch().state(Vm, 7) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(run.advance(1, twitch), BatchFailure);
  EXPECT_EQ(run.last_failure().cell, 7u);
  EXPECT_EQ(run.step_halvings(), 2u);
  EXPECT_EQ(run.time(), 0.0);
}

TEST(BatchRunnerRetry, WithoutFailuresTheRetryChangesNothing)
{
  const CellModel model("shorten_2007_fast_heidlauf2014");
  BatchRunner     checked(model, TimeIntegrator::Scheme::semi_implicit, 1e-3, 3);
  BatchRunner     unchecked(model, TimeIntegrator::Scheme::semi_implicit, 1e-3, 3);
  set_length(checked, model);
  set_length(unchecked, model);
  checked.set_step_retry(3);
  checked.advance(10, twitch);
  unchecked.advance(10, twitch);
  EXPECT_EQ(checked.step_halvings(), 0u);
  EXPECT_EQ(checked.state(2), unchecked.state(2));
}
