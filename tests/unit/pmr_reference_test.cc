// The shipped study prm/cell/pmr_shorten_twitch.prm against the published
// reference figures of the PMR fast-twitch model (the cell-model issue: the
// PMR model with a converged explicit integrator): Vm peaks at about 35.1 mV
// at 0.66 ms, Ca1 at about 97.4 uM, A2 rises from 0.230 to about 0.723 uM at
// about 15.0 ms. Required: within 1 %, with the generated kernel (Heun and
// the semi-implicit scheme) and with the CVODE reference.
#include "study_run.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <unistd.h>

namespace fs = std::filesystem;

namespace
{
  using study_run::summary_number;

  // Runs the shipped study with @p overrides appended; returns the summary path.
  std::string run_study(const std::string &name, const std::string &overrides)
  {
    const fs::path dir = fs::path(testing::TempDir()) / ("myocem_pmr_" + std::to_string(getpid()) + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    fs::copy_file(std::string(MYOCEM_SOURCE_DIR) + "/prm/cell/pmr_shorten_twitch.prm", dir / "study.prm");
    std::ofstream(dir / "study.prm", std::ios::app) << overrides;
    const std::string command = std::string(MYOCEM_BINARY) + " " + (dir / "study.prm").string() + " -o " +
                                (dir / "out").string() + " > /dev/null";
    EXPECT_EQ(std::system(command.c_str()), 0) << command;
    return (dir / "out" / "summary.json").string();
  }

  void expect_reference_figures(const std::string &summary)
  {
    const struct
    {
      const char *key;
      double      reference;
    } figures[] = {{"peak_Vm_mV", 35.1}, {"time_of_peak_Vm_ms", 0.66}, {"peak_Ca1_uM", 97.4},
                   {"peak_A2_uM", 0.723}, {"time_of_peak_A2_ms", 15.0}};
    for (const auto &f : figures)
      EXPECT_NEAR(summary_number(summary, f.key), f.reference, 0.01 * f.reference) << f.key;
  }
} // namespace

TEST(PmrReference, GeneratedKernelWithHeun)
{
  expect_reference_figures(run_study("heun", ""));
}

TEST(PmrReference, CvodeReferenceIntegrator)
{
  // 20 ms take in all peaks (A2 at 15 ms) and keep the test short.
  expect_reference_figures(run_study("cvode", "subsection Time stepping\n  set Scheme = cvode\n"
                                              "  set End time = 20\nend\n"));
}

TEST(PmrReference, SemiImplicitAtFiftyTimesTheStep)
{
  // dt = 5e-3 ms, ten times the explicit schemes' stability limit.
  expect_reference_figures(run_study("semi", "subsection Time stepping\n  set Scheme = semi implicit\n"
                                             "  set Time step = 5e-3\nend\n"));
}

TEST(PmrReference, A2StartsFromTheModelsInitialState)
{
  // The rise of A2 is from 0.230 uM: the shipped initial state.
  const std::string summary = run_study("initial", "subsection Time stepping\n  set End time = 20\nend\n");
  std::ifstream     csv(fs::path(summary).parent_path() / "timeseries.csv");
  std::string       header, first;
  std::getline(csv, header);
  std::getline(csv, first);
  std::stringstream        names(header), row(first);
  std::string              name, cell;
  std::vector<std::string> columns;
  std::vector<double>      values;
  while (std::getline(names, name, ','))
    columns.push_back(name);
  while (std::getline(row, cell, ','))
    values.push_back(std::stod(cell));
  const auto a2 = std::find(columns.begin(), columns.end(), "A2_uM");
  ASSERT_NE(a2, columns.end()) << header;
  EXPECT_NEAR(values.at(a2 - columns.begin()), 0.230, 1e-9) << header;
}
