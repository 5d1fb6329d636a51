// The coupled muscle on a small cuboid: branching from a saved state
// reproduces the uninterrupted run exactly, and the active twitch pulls on
// the fixed ends.
#include <myocem/base/input_error.h>
#include <myocem/cell/active_stress_calibration.h>
#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/coupling/coupled_muscle.h>
#include <myocem/fibers/fiber_parameters.h>
#include <myocem/mechanics/material.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include <gtest/gtest.h>

using namespace myocem;

namespace
{
  coupling::CoupledMuscle::Parameters parameters(const unsigned max_step_halvings, const bool clip = false,
                                                 const bool extrapolate = false, const double cell_velocity_factor = 1)
  {
    coupling::CoupledMuscle::Parameters p;
    p.max_step_halvings    = max_step_halvings;
    p.clip_negative_gamma  = clip;
    p.extrapolate_body     = extrapolate;
    p.cell_velocity_factor = cell_velocity_factor;
    return p;
  }

  struct SmallMuscle
  {
    mechanics::TransverselyIsotropicMuscle material;
    cell::CellModel                        fast{"shorten_2007_fast_heidlauf2014"}, slow{"shorten_2007_slow_heidlauf2014"};
    std::unique_ptr<mechanics::QuasiStaticSolver> solver;
    std::unique_ptr<coupling::CoupledMuscle>      muscle;

    explicit SmallMuscle(const unsigned max_newton_iterations = 30, const unsigned max_step_halvings = 3,
                         const bool clip_negative_gamma = false, const bool extrapolate_body = false,
                         const double cell_velocity_factor = 1)
    {
      mechanics::QuasiStaticSolver::Parameters g;
      g.max_newton_iterations = max_newton_iterations;
      g.length  = 4;
      g.cells_x = 2;
      g.cells_y = g.cells_z = 1;
      solver                = std::make_unique<mechanics::QuasiStaticSolver>(material, g, MPI_COMM_WORLD);
      for (int k = 1; k <= 4; ++k)
        solver->solve_stretch(1 + 0.05 * k);
      fibers::FiberParameters fp;
      fp.box.length = 4;
      fp.box.n_y = fp.box.n_z = 2;
      fp.box.ds                  = 0.05;
      fp.probes                  = {0.6, 0.8};
      fp.monodomain.dt_splitting = 5e-3;
      fp.monodomain.dt_0d        = 2.5e-3;
      fp.monodomain.dt_1d        = 5e-3;
      for (cell::CellModel *m : {&fast, &slow})
        cell::apply_calibration(*m, cell::calibrate_active_stress(*m, fp.monodomain.scheme, 2.5e-3, 100, 100, 150, 0.5));
      muscle = std::make_unique<coupling::CoupledMuscle>(*solver, fibers::make_box_fibers(fp.box), fast, slow, fp,
                                                         cell::Stimulus::from_times(150, 0.5, {0.0}),
                                                         parameters(max_step_halvings, clip_negative_gamma,
                                                                    extrapolate_body, cell_velocity_factor),
                                                         MPI_COMM_WORLD);
      muscle->initialize();
    }
  };
} // namespace

TEST(CoupledMuscle, BranchFromASavedStateIsExact)
{
  SmallMuscle m;
  const double fixed = 0.2 * 4; // cm
  for (int k = 0; k < 6; ++k)
    m.muscle->step(k, fixed, nullptr);
  const auto saved = m.muscle->save_state();
  for (int k = 6; k < 9; ++k)
    m.muscle->step(k, fixed, nullptr);
  const double through = m.solver->nominal_stress(), length = m.muscle->min_sarcomere_length();
  m.muscle->restore_state(saved);
  for (int k = 6; k < 9; ++k)
    m.muscle->step(k, fixed, nullptr);
  EXPECT_NEAR(m.solver->nominal_stress(), through, 1e-12 * std::fabs(through));
  EXPECT_NEAR(m.muscle->min_sarcomere_length(), length, 1e-12);
}

TEST(CoupledMuscle, TwitchPullsOnTheFixedEnds)
{
  // After 9 ms of a twitch from the centres of 4 cm fibers the active
  // regions have shortened and the end reaction is above the passive one;
  // the coupling residual stays small.
  SmallMuscle  m;
  const double passive = m.solver->nominal_stress();
  for (int k = 0; k < 9; ++k)
    {
      m.muscle->step(k, 0.8, nullptr);
      EXPECT_LT(m.muscle->coupling_residual(), 0.02);
    }
  EXPECT_GT(m.solver->nominal_stress(), passive + 1.0); // kPa
  EXPECT_LT(m.muscle->min_sarcomere_length(), 2.4 - 1e-3);
}

namespace
{
  // The smallest gamma of the tissue (cell averages of the body output)
  // after a twitch of 6 ms and 4 ms of fast shortening, in which B falls
  // below B(0,0) and eq. 6 turns negative.
  double smallest_tissue_gamma_in_fast_shortening(const bool clip, const double cell_velocity_factor = 1,
                                                   double *end_stress = nullptr)
  {
    SmallMuscle m(30, 3, clip, false, cell_velocity_factor);
    double      u = 0.8, smallest = 1;
    for (int k = 0; k < 10; ++k)
      {
        if (k >= 6)
          u -= 0.02; // cm per ms: 5 specimen lengths per second
        m.muscle->step(k, u, nullptr);
        const auto body = m.solver->body_output();
        for (const auto &[name, values] : body.cell_fields)
          if (name == "gamma")
            for (const double g : values)
              smallest = std::min(smallest, g);
      }
    if (end_stress)
      *end_stress = m.solver->nominal_stress();
    return smallest;
  }
} // namespace

TEST(CoupledMuscle, NegativeActiveStressIsClippedOnlyWhenAsked)
{
  EXPECT_LT(smallest_tissue_gamma_in_fast_shortening(false), -1e-4);
  EXPECT_GE(smallest_tissue_gamma_in_fast_shortening(true), 0.0);
}

TEST(CoupledMuscle, CellVelocityFactorSetsHowStronglyShorteningActs)
{
  // The fast shortening above (4 ms at 5 specimen lengths per second) with
  // the cells seeing the physical rate, half of it and none (Paper
  // compatibility/Cell velocity factor): the less of the rate the cells
  // see, the less force the shortening costs them (measured: 2.38, 3.33
  // and 4.33 kPa at the end).
  const double factors[3] = {1.0, 0.5, 0.0};
  double       stress[3];
  for (int k = 0; k < 3; ++k)
    smallest_tissue_gamma_in_fast_shortening(false, factors[k], &stress[k]);
  EXPECT_LT(stress[0], 0.9 * stress[1]);
  EXPECT_LT(stress[1], 0.9 * stress[2]);
}

TEST(CoupledMuscle, ExtrapolatedBodyNeedsFewerNewtonIterationsForTheSameTwitch)
{
  // Both predictors converge to the same solution (Newton tolerance); the
  // extrapolation in time starts closer to it while gamma rises smoothly.
  SmallMuscle plain, extrapolated(30, 3, false, true);
  unsigned    its_plain = 0, its_extrapolated = 0;
  for (int k = 0; k < 12; ++k)
    {
      its_plain += plain.muscle->step(k, 0.8, nullptr);
      its_extrapolated += extrapolated.muscle->step(k, 0.8, nullptr);
      EXPECT_NEAR(extrapolated.solver->nominal_stress(), plain.solver->nominal_stress(),
                  1e-7 * std::fabs(plain.solver->nominal_stress()));
    }
  EXPECT_NEAR(extrapolated.muscle->min_sarcomere_length(), plain.muscle->min_sarcomere_length(), 1e-8);
  EXPECT_LT(its_extrapolated, its_plain) << its_extrapolated << " against " << its_plain;
}

TEST(CoupledMuscle, AFailedStepIsRetriedAsTwoHalfSteps)
{
  // The step from t = 6 ms fails at its full size; its two halves run. The
  // twitch goes on as without the failure, within the time-discretization
  // error of the one halved step (halving dt_3D throughout changes the
  // twitch by < 0.3 %, doc/coupling.md).
  SmallMuscle  reference, retried;
  const double fixed = 0.2 * 4; // cm
  retried.muscle->fault_injection = [](const double t, const double dt) {
    if (t == 6 && dt == 1)
      throw NumericalFailure("injected");
  };
  for (auto *m : {&reference, &retried})
    {
      for (int k = 0; k < 6; ++k)
        m->muscle->step(k, fixed, nullptr);
      for (int k = 6; k < 12; ++k)
        m->muscle->step(k, fixed, nullptr);
    }
  EXPECT_EQ(reference.muscle->step_halvings(), 0u);
  EXPECT_EQ(retried.muscle->step_halvings(), 1u);
  const double active = reference.solver->nominal_stress() - retried.material.uniaxial_nominal_stress(1.2);
  EXPECT_GT(active, 1.0); // kPa: the twitch is on
  EXPECT_NEAR(retried.solver->nominal_stress(), reference.solver->nominal_stress(), 0.01 * active);
  EXPECT_NE(retried.solver->nominal_stress(), reference.solver->nominal_stress()); // the halves did run
  EXPECT_NEAR(retried.solver->end_displacement(), fixed, 1e-12);
}

TEST(CoupledMuscle, AStepThatKeepsFailingLeavesTheLastGoodState)
{
  // Failing at every size: after 3 halvings (0.125 ms) the step gives up,
  // names the smallest step, and the muscle is back at t = 6 ms, from where
  // the run can go on exactly as a branch from a saved state.
  SmallMuscle m;
  for (int k = 0; k < 6; ++k)
    m.muscle->step(k, 0.8, nullptr);
  const auto   saved  = m.muscle->save_state();
  const double stress = m.solver->nominal_stress(), length = m.muscle->min_sarcomere_length();
  m.muscle->fault_injection = [](double, double) { throw NumericalFailure("injected"); };
  try
    {
      m.muscle->step(6, 0.79, nullptr);
      FAIL() << "no NumericalFailure";
    }
  catch (const NumericalFailure &e)
    {
      EXPECT_NE(std::string(e.what()).find("in a step of 0.125 ms after 3 halvings"), std::string::npos) << e.what();
    }
  EXPECT_EQ(m.solver->nominal_stress(), stress);
  EXPECT_EQ(m.muscle->min_sarcomere_length(), length);
  m.muscle->fault_injection = nullptr;
  m.muscle->step(6, 0.8, nullptr);
  const double after_failure = m.solver->nominal_stress();
  m.muscle->restore_state(saved);
  m.muscle->step(6, 0.8, nullptr);
  EXPECT_NEAR(after_failure, m.solver->nominal_stress(), 1e-12 * std::fabs(after_failure));
}

TEST(CoupledMuscle, NoHalvingsMeansTheFirstFailureStops)
{
  SmallMuscle m(30, 0);
  m.muscle->fault_injection = [](double, double) { throw NumericalFailure("injected"); };
  EXPECT_THROW(m.muscle->step(0, 0.8, nullptr), NumericalFailure);
  EXPECT_EQ(m.muscle->step_halvings(), 0u);
}
