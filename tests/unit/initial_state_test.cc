// `Cell model/Initial state file` in every study: the cells start from the
// state file, and so does the active stress calibration (B(0, 0) and
// B(fs_max, 0) follow the state); type I fibers have an entry of their own.
// Before, only the single-cell study read the file and the others ignored
// it without a word.
#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/cell/active_stress_calibration.h>
#include <myocem/cell/cell_model.h>
#include <myocem/cell/state_file.h>

#include <deal.II/base/parameter_handler.h>

#include "study_run.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;
using namespace myocem;

namespace
{
  using study_run::fresh_directory;
  using study_run::summary_number;

  // A state of @p model other than its CellML initial values: every state
  // scaled by 1 + 1e-3 (k + 1), Vm set to -85 mV.
  std::vector<double> other_state(const cell::CellModel &model)
  {
    auto y = model.initial_state();
    for (std::size_t k = 0; k < y.size(); ++k)
      y[k] *= 1 + 1e-3 * double(k + 1);
    y[model.state_index("Vm")] = -85;
    return y;
  }

  // The model parsed from @p prm_text (written next to the state files).
  cell::CellModel parsed(const fs::path &dir, const std::string &prm_text)
  {
    std::ofstream(dir / "cell.prm") << prm_text;
    dealii::ParameterHandler prm;
    cell::CellModel::declare_parameters(prm);
    prm.enter_subsection("Cell model");
    cell::CellModel::declare_initial_state_entry(prm, "Initial state file of type I fibers", "`Model`");
    prm.leave_subsection();
    const ParameterFile file((dir / "cell.prm").string());
    file.parse_into(prm);
    cell::CellModel model("shorten_2007_fast");
    model.parse_parameters(prm, file);
    return model;
  }

} // namespace

TEST(InitialState, TheCellModelStartsFromTheStateFileRelativeToThePrm)
{
  const fs::path        dir = fresh_directory("state_model");
  const cell::CellModel plain("shorten_2007_fast");
  const auto            y = other_state(plain);
  cell::write_state_file((dir / "state.txt").string(), plain, y, 0.0);
  const cell::CellModel model =
    parsed(dir, "subsection Cell model\n  set Model = shorten_2007_fast\n  set Initial state file = state.txt\nend\n");
  ASSERT_EQ(model.initial_state().size(), y.size());
  for (std::size_t k = 0; k < y.size(); ++k)
    EXPECT_EQ(model.initial_state()[k], y[k]) << k;
  // Without the entry: the CellML values.
  const cell::CellModel none = parsed(dir, "subsection Cell model\n  set Model = shorten_2007_fast\nend\n");
  EXPECT_EQ(none.initial_state(), plain.initial_state());
}

TEST(InitialState, AStateFileOfAnotherModelNamesThePrmLineAndTheStateFileLine)
{
  const fs::path        dir = fresh_directory("state_other_model");
  const cell::CellModel hh("hodgkin_huxley_1952");
  cell::write_state_file((dir / "hh.txt").string(), hh, hh.initial_state(), 0.0);
  try
    {
      parsed(dir, "subsection Cell model\n  set Model = shorten_2007_fast\n  set Initial state file = hh.txt\nend\n");
      FAIL() << "a Hodgkin-Huxley state was taken for the Shorten model";
    }
  catch (const InputError &e)
    {
      const std::string what = e.what();
      EXPECT_NE(what.find("cell.prm:3: entry 'Cell model/Initial state file'"), std::string::npos) << what;
      EXPECT_NE(what.find("hh.txt:"), std::string::npos) << what;
    }
}

TEST(InitialState, TheCalibrationFollowsTheInitialState)
{
  cell::CellModel model("shorten_2007_fast_heidlauf2014");
  const auto      scheme    = cell::TimeIntegrator::Scheme::semi_implicit;
  const auto      from_file = cell::calibrate_active_stress(model, scheme, 2e-3, 100, 400, 150, 0.5);
  auto            y         = model.initial_state();
  const unsigned  a2        = model.state_index("A2");
  y[a2] *= 0.5;
  model.set_initial_state(y);
  const auto before = cell::n_computed_calibrations();
  const auto halved = cell::calibrate_active_stress(model, scheme, 2e-3, 100, 400, 150, 0.5);
  EXPECT_EQ(cell::n_computed_calibrations(), before + 1); // not the cached one of the other state
  EXPECT_NEAR(halved.B_rest, 0.5 * from_file.B_rest, 1e-15); // B(0, 0) = [A2]_0 x0
  EXPECT_THROW(model.set_initial_state(std::vector<double>(3, 0.0)), InputError);
}

TEST(InitialState, TheFiberStudyStartsFromTheStateFile)
{
  // Near the junction, a rested cell (1 s unstimulated in the single-cell
  // study) conducts 5.6 % faster than one that starts from the CellML
  // file's initial state, which is not at rest and relaxes over the first
  // 20 ms (doc/fibers.md: 1.935 against 1.832 m/s 0.25 to 0.75 cm from the
  // junction at 100 um).
  const auto rest = study_run::run(
    "state_rest", "set Study type = single cell\n"
                  "subsection Stimulus\n  set Protocol = none\nend\n"
                  "subsection Time stepping\n  set End time = 1000\n  set Time step = 1e-3\n"
                  "  set Scheme = semi implicit\nend\nsubsection Output\n  set Output interval = 100\nend\n");
  ASSERT_EQ(rest.status, 0) << rest.log;
  const std::string fibers = "set Study type = fibers\n"
                             "subsection Fibers\n  set Length = 3\n  set Node spacing = 0.01\n"
                             "  set Probe positions = 0.58333333, 0.75\nend\n"
                             "subsection Monodomain\n  set 0D step control = fixed\nend\n"
                             "subsection Time stepping\n  set End time = 10\nend\n"
                             "subsection Output\n  set Output interval = 5\nend\n";
  const auto from_file = study_run::run("state_from_file", fibers);
  ASSERT_EQ(from_file.status, 0) << from_file.log;
  const auto rested = study_run::run("state_rested", fibers + "subsection Cell model\n  set Initial state file = " +
                                                       (rest.out / "final_state.txt").string() + "\nend\n");
  ASSERT_EQ(rested.status, 0) << rested.log;
  const double v_file   = summary_number(from_file.out / "summary.json", "conduction_velocity_m_per_s");
  const double v_rested = summary_number(rested.out / "summary.json", "conduction_velocity_m_per_s");
  ASSERT_TRUE(std::isfinite(v_file) && std::isfinite(v_rested)) << v_file << " " << v_rested;
  EXPECT_GT(v_rested / v_file - 1, 0.04) << v_file << " " << v_rested;
  EXPECT_LT(v_rested / v_file - 1, 0.07) << v_file << " " << v_rested;
}

TEST(InitialState, ASingleCellRunWithoutAPulseWritesARestedStateAndSucceeds)
{
  // The slow model only relaxes without a pulse: its twitch peaks do not
  // exist, and before `Protocol = none` the run ended with exit status 3
  // ("could not measure") although its final state was what was asked for.
  const auto rest = study_run::run(
    "state_slow_rest", "set Study type = single cell\n"
                       "subsection Cell model\n  set Model = shorten_2007_slow_heidlauf2014\nend\n"
                       "subsection Stimulus\n  set Protocol = none\nend\n"
                       "subsection Time stepping\n  set End time = 100\n  set Time step = 1e-3\n"
                       "  set Scheme = semi implicit\nend\n"
                       "subsection Output\n  set Output interval = 10\nend\n");
  EXPECT_EQ(rest.status, 0) << rest.log;
  const cell::CellModel slow("shorten_2007_slow_heidlauf2014");
  const auto            rested = cell::read_state_file((rest.out / "final_state.txt").string(), slow);
  EXPECT_NE(rested[slow.state_index("Vm")], slow.initial_state()[slow.state_index("Vm")]);
}
