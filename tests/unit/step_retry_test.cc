// Retry with smaller steps in the single-cell and fiber studies: Heun at
// twice its stable step (5e-4 ms on the PMR model; the explicit limit is
// about 4e-4 ms) overflows Ca_1 during the release of a twitch. With step
// halvings the run goes back to the last output and on at half the step,
// and then agrees with a run at that step from the start; without, it stops
// with exit status 3, naming the state and the time, and leaves the outputs
// up to the last good state.
#include "study_run.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;

namespace
{
  using study_run::read_text;
  using study_run::StudyRun;
  using study_run::summary_number;

  StudyRun run(const std::string &name, const std::string &prm)
  {
    return study_run::run("retry_" + name, prm);
  }

  // The run of @p rescued_prm is rescued by one halving (the log names the
  // failure by @p failure) and gives the summary numbers @p keys of the run
  // of @p halved_prm (at the halved step from the start) to 1e-5 relative.
  void expect_rescue(const std::string &name, const std::string &rescued_prm, const std::string &halved_prm,
                     const std::string &failure, const std::vector<std::string> &keys)
  {
    const StudyRun rescued = run(name + "_rescued", rescued_prm);
    ASSERT_EQ(rescued.status, 0) << rescued.log;
    EXPECT_EQ(summary_number(rescued.out / "summary.json", "step_halvings"), 1);
    EXPECT_NE(rescued.log.find(failure), std::string::npos) << rescued.log;
    const StudyRun halved = run(name + "_halved", halved_prm);
    ASSERT_EQ(halved.status, 0) << halved.log;
    for (const auto &key : keys)
      {
        const double a = summary_number(rescued.out / "summary.json", key);
        const double b = summary_number(halved.out / "summary.json", key);
        EXPECT_NEAR(a, b, 1e-5 * std::fabs(b)) << key;
      }
  }

  // A run that failed: exit status 3, no summary, a last_good_state.txt
  // and a message that @p pattern matches, whose groups 1 and 2 are the
  // time of the failure and the last good time: within the 0.1 ms window
  // before it. Returns the last good time (NaN if there was no match).
  double expect_failure(const StudyRun &failed, const std::string &pattern)
  {
    EXPECT_EQ(failed.status, 3) << failed.log;
    EXPECT_FALSE(fs::exists(failed.out / "summary.json"));
    EXPECT_TRUE(fs::exists(failed.out / "last_good_state.txt"));
    std::smatch m;
    if (!std::regex_search(failed.log, m, std::regex(pattern)))
      {
        ADD_FAILURE() << "no match of " << pattern << " in " << failed.log;
        return std::nan("");
      }
    const double t_bad = std::stod(m[1]), t_good = std::stod(m[2]);
    EXPECT_GT(t_bad, t_good);
    EXPECT_LE(t_bad, t_good + 0.1 + 1e-12);
    return t_good;
  }

  std::string single_cell(const std::string &dt, const unsigned halvings)
  {
    return "set Study type = single cell\n"
           "subsection Stimulus\n  set Amplitude = 150\n  set Pulse duration = 0.5\nend\n"
           "subsection Time stepping\n  set End time = 20\n  set Scheme = heun\n  set Time step = " +
           dt + "\n  set Maximum step halvings = " + std::to_string(halvings) +
           "\nend\nsubsection Output\n  set Output interval = 0.1\nend\n";
  }

  std::string half_sarcomere_twitch(const std::string &dt, const unsigned halvings)
  {
    return "set Study type = half sarcomere\n"
           "subsection Cell model\n  set Model = shorten_2007_fast_heidlauf2014\nend\n"
           "subsection Stimulus\n  set Amplitude = 150\n  set Pulse duration = 0.5\nend\n"
           "subsection Time stepping\n  set End time = 30\n  set Scheme = heun\n  set Time step = " +
           dt + "\n  set Maximum step halvings = " + std::to_string(halvings) +
           "\nend\nsubsection Half sarcomere\n  set Experiment = twitch\nend\n";
  }

  std::string fiber(const std::string &dt_split, const std::string &dt_0d, const unsigned halvings)
  {
    return "set Study type = fibers\n"
           "subsection Fibers\n  set Length = 2\n  set Fibers in y = 1\n  set Fibers in z = 1\n"
           "  set Node spacing = 0.01\nend\n"
           "subsection Monodomain\n  set Scheme = heun\n  set 0D step control = fixed\n  set Splitting time step = " +
           dt_split + "\n  set 1D time step = " + dt_split + "\n  set 0D time step = " + dt_0d +
           "\nend\nsubsection Time stepping\n  set End time = 7\n  set Maximum step halvings = " +
           std::to_string(halvings) + "\nend\nsubsection Output\n  set Output interval = 0.5\nend\n";
  }
} // namespace

TEST(StepRetry, SingleCellHeunBeyondItsLimitGoesOnAtHalfTheStep)
{
  expect_rescue("cell", single_cell("5e-4", 3), single_cell("2.5e-4", 0), "is not finite",
                {"peak_Vm_mV", "peak_Ca1_uM", "peak_A2_uM", "time_of_peak_A2_ms"});
}

TEST(StepRetry, SingleCellWithoutHalvingsStopsWithTheLastGoodState)
{
  // The message names the state, the time of the failure and the last good
  // time, which lies within the output interval before it.
  const StudyRun failed = run("cell_failed", single_cell("5e-4", 0));
  const double   t_good = expect_failure(failed, "state '[a-z_]*/Ca_1' is not finite at t = ([0-9.]+) ms.*"
                                                 "last_good_state.txt at t = ([0-9.]+) ms are written");
  // The timeseries ends at the last good state, all finite.
  const std::string csv  = read_text(failed.out / "timeseries.csv");
  const auto        last = csv.rfind('\n', csv.size() - 2);
  EXPECT_NEAR(std::stod(csv.substr(last + 1)), t_good, 1e-9) << csv.substr(last + 1);
  EXPECT_EQ(csv.find("nan"), std::string::npos);
}

TEST(StepRetry, FiberHeunBeyondItsLimitGoesOnAtHalfTheSteps)
{
  expect_rescue("fiber", fiber("1e-3", "5e-4", 2), fiber("5e-4", "2.5e-4", 0), "is not finite",
                {"conduction_velocity_m_per_s", "activation_time_at_end_ms"});
}

TEST(StepRetry, FiberWithoutHalvingsNamesStateNodeAndPosition)
{
  const StudyRun failed = run("fiber_failed", fiber("1e-3", "5e-4", 0));
  EXPECT_EQ(failed.status, 3) << failed.log;
  // The node where it arose: near the junction at 1 cm, before the
  // diffusion solve could spread it over the fiber.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(failed.log, m,
                                std::regex("Ca_1 is not finite at t = [0-9.]+ ms at node ([0-9]+) of fiber 0 "
                                           "\\(reference position ([0-9.]+), ")))
    << failed.log;
  EXPECT_NEAR(std::stod(m[2]), 0.01 * std::stod(m[1]), 1e-9);
  EXPECT_NEAR(std::stod(m[2]), 1.0, 0.3);
  EXPECT_FALSE(fs::exists(failed.out / "summary.json"));
  EXPECT_TRUE(fs::exists(failed.out / "timeseries.csv"));
  EXPECT_TRUE(fs::exists(failed.out / "fibers.pvd"));
}

// The half-sarcomere study: Heun at 5e-4 ms overflows in the calibration
// run of gamma (100 Hz), which goes on at 2.5e-4 ms, and so does the twitch.
TEST(StepRetry, HalfSarcomereHeunBeyondItsLimitGoesOnAtHalfTheStep)
{
  expect_rescue("half_sarcomere", half_sarcomere_twitch("5e-4", 3), half_sarcomere_twitch("2.5e-4", 0),
                "'razumova/Ca_1' of cell 0 is not finite", {"twitch_rise_time_ms", "peak_gamma", "B_max_uM_um"});
}

TEST(StepRetry, HalfSarcomereWithoutHalvingsStopsWithTheLastGoodState)
{
  const StudyRun failed = run("half_sarcomere_failed", half_sarcomere_twitch("5e-4", 0));
  expect_failure(failed, "nu = 3.4, theta = 1000: the calibration run of gamma .*: state 'razumova/Ca_1' of "
                         "cell 0 is not finite at t = ([0-9.]+) ms .*last good state at t = ([0-9.]+) ms is "
                         "written to last_good_state.txt");
  // The state file is one the single-cell study can start from (the input
  // is accepted and the run ends at its end time).
  const StudyRun resumed =
    run("half_sarcomere_resumed",
        "set Study type = single cell\nsubsection Cell model\n  set Model = shorten_2007_fast_heidlauf2014\n"
        "  set Initial state file = " + (failed.out / "last_good_state.txt").string() +
          "\nend\nsubsection Time stepping\n  set End time = 0.1\n  set Time step = 1e-4\nend\n");
  EXPECT_NE(resumed.status, 2) << resumed.log;
  EXPECT_TRUE(fs::exists(resumed.out / "final_state.txt")) << resumed.log;
}
