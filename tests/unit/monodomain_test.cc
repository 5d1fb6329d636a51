// The monodomain solver on fibers: travelling waves, the orders of the
// operator splittings, compartments and the stimulus at every resolution.
#include <myocem/base/input_error.h>
#include <myocem/fibers/monodomain.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace myocem;
using fibers::MonodomainSolver;

namespace
{
  std::vector<fibers::Fiber> one_fiber(double length, double ds, double nmj_fraction, unsigned compartments = 1)
  {
    fibers::BoxFibers box;
    box.length         = length;
    box.ds             = ds;
    box.nmj_fraction   = nmj_fraction;
    box.n_compartments = compartments;
    return fibers::make_box_fibers(box);
  }

  // Runs to @p end and returns the solver.
  std::unique_ptr<MonodomainSolver> run(const cell::CellModel &model, std::vector<fibers::Fiber> f,
                                        MonodomainSolver::Parameters p, const cell::Stimulus &stim, double end)
  {
    auto solver = std::make_unique<MonodomainSolver>(model, std::move(f), p);
    solver->set_stimulus(stim);
    const long n = std::lround(end / p.dt_splitting);
    for (long k = 0; k < n; ++k)
      solver->step(k * p.dt_splitting);
    return solver;
  }

  double activation_at(const MonodomainSolver &s, double position)
  {
    const auto arc = s.fiber(0).arc_lengths();
    for (std::size_t i = 0; i < arc.size(); ++i)
      if (std::fabs(arc[i] - position) < 1e-9)
        return s.activation_times(0)[i];
    return std::nan("");
  }
} // namespace

TEST(Monodomain, HodgkinHuxleyTravellingWave)
{
  // A wave started at one end travels at constant speed: equal times over
  // equal distances away from the stimulus and the far end.
  const cell::CellModel        hh("hodgkin_huxley_1952");
  MonodomainSolver::Parameters p;
  p.scheme       = cell::TimeIntegrator::Scheme::heun;
  p.dt_0d        = 5e-4;
  p.dt_1d        = 1e-3;
  p.dt_splitting = 1e-3;
  const auto s   = run(hh, one_fiber(4, 0.01, 0.0), p, cell::Stimulus::from_times(40, 1, {0.0}), 25);
  const double t1 = activation_at(*s, 1.0), t2 = activation_at(*s, 2.0), t3 = activation_at(*s, 3.0);
  ASSERT_TRUE(std::isfinite(t1) && std::isfinite(t3)) << t1 << " " << t3;
  EXPECT_NEAR(t2 - t1, t3 - t2, 0.01 * (t3 - t1));
  EXPECT_GT(t2, t1);
}

TEST(Monodomain, BistableFrontMovesAtItsClosedFormSpeed)
{
  // The cubic membrane of models/bistable_cable.cellml, du/dt = k u (u - a)
  // (1 - u) with k = g / Cm, carries a front at c = sqrt(k D / 2) (1 - 2a),
  // D = sigma / (Am Cm): a check of the cable operator, of its units and of
  // the capacitance it takes from the cell model that needs no reference run.
  // Measured between 1.5 and 3 cm of a 4 cm fiber excited at one end; the
  // error falls as ds^2 (doc/fibers.md: 0.54, 0.14, 0.034, 0.0085 % at 200
  // to 25 um). Cm = 2 with g = 20 keeps k and halves D.
  for (const double cm : {1.0, 2.0})
    {
      cell::CellModel model("bistable_cable");
      model.set_parameter("membrane/Cm", cm);
      model.set_parameter("membrane/g", 10.0 * cm); // mS/cm^2: k = 10 /ms
      const double V_r = model.parameter("membrane/V_r"), V_p = model.parameter("membrane/V_p");
      const double a   = (model.parameter("membrane/V_a") - V_r) / (V_p - V_r); // 0.25
      const MonodomainSolver::Parameters defaults;
      const double D     = defaults.conductivity / (defaults.surface_to_volume * cm); // cm^2/ms
      const double k     = model.parameter("membrane/g") / cm;                        // 1/ms
      const double exact = std::sqrt(k * D / 2.0) * (1 - 2 * a);                      // cm/ms
      const auto   speed = [&](double ds) {
        MonodomainSolver::Parameters p;
        p.scheme         = cell::TimeIntegrator::Scheme::heun;
        p.dt_splitting   = 5e-4;
        p.dt_1d          = 5e-4;
        p.dt_0d          = 2.5e-4;
        p.stimulus_width = 0.4;
        const auto s = run(model, one_fiber(4, ds, 0.0), p, cell::Stimulus::from_times(300, 0.5, {0.0}),
                           3.0 / exact + 2.0);
        return 1.5 / (activation_at(*s, 3.0) - activation_at(*s, 1.5));
      };
      const double e50 = speed(0.005) / exact - 1, e25 = speed(0.0025) / exact - 1;
      EXPECT_LT(std::fabs(e25), 2.5e-4 * cm) << "Cm = " << cm;
      EXPECT_NEAR(std::log2(e50 / e25), 2.0, 0.3) << "Cm = " << cm << ": errors " << e50 << " " << e25;
      if (cm == 1.0)
        {
          // The studies' adaptive 0D steps (semi-implicit, tolerance 1e-4,
          // their default steps) stay within 0.25 % of it (doc/fibers.md:
          // 0.06-0.12 % fast at 25 um, where the fixed steps are 0.01 % off).
          MonodomainSolver::Parameters p;
          p.step_control   = MonodomainSolver::StepControl::adaptive;
          p.stimulus_width = 0.4;
          const auto s = run(model, one_fiber(4, 0.0025, 0.0), p, cell::Stimulus::from_times(300, 0.5, {0.0}),
                             3.0 / exact + 2.0);
          const double adaptive = 1.5 / (activation_at(*s, 3.0) - activation_at(*s, 1.5)) / exact - 1;
          EXPECT_LT(std::fabs(adaptive), 2.5e-3) << adaptive;
          EXPECT_GT(std::fabs(adaptive), std::fabs(e25)) << adaptive; // it is the coarser of the two
        }
    }
}

TEST(Monodomain, StrangIsSecondAndGodunovFirstOrder)
{
  // Activation time at the far end of a Hodgkin-Huxley fiber against a run
  // at a 16 times smaller splitting step; the 0D steps are kept small so that
  // the splitting error dominates.
  const cell::CellModel hh("hodgkin_huxley_1952");
  const auto            stim = cell::Stimulus::from_times(40, 1, {0.0});
  const auto            end_time = [&](MonodomainSolver::Splitting splitting, double dt) {
    MonodomainSolver::Parameters p;
    p.scheme       = cell::TimeIntegrator::Scheme::heun;
    p.splitting    = splitting;
    p.dt_splitting = dt;
    p.dt_1d        = dt;
    p.dt_0d        = 2.5e-5;
    const auto s   = run(hh, one_fiber(1, 0.02, 0.0), p, stim, 12);
    return activation_at(*s, 1.0);
  };
  for (auto splitting : {MonodomainSolver::Splitting::strang, MonodomainSolver::Splitting::godunov})
    {
      const double reference = end_time(splitting, 2.5e-4);
      const double e1 = std::fabs(end_time(splitting, 4e-3) - reference);
      const double e2 = std::fabs(end_time(splitting, 2e-3) - reference);
      const double order    = std::log2(e1 / e2);
      const double expected = splitting == MonodomainSolver::Splitting::strang ? 2.0 : 1.0;
      EXPECT_NEAR(order, expected, 0.35) << "errors " << e1 << " " << e2;
    }
}

TEST(Monodomain, ActionPotentialStopsAtCompartmentEnds)
{
  // SER·2 with only the first compartment stimulated: its fibers activate
  // end to end, those of the second never (no electrical coupling).
  const cell::CellModel        model("shorten_2007_fast");
  MonodomainSolver::Parameters p;
  auto                         fibers = one_fiber(2, 0.01, 0.5, 2);
  ASSERT_EQ(fibers.size(), 2u);
  auto solver = std::make_unique<MonodomainSolver>(model, fibers, p);
  solver->set_stimulus(cell::Stimulus::from_times(150, 0.5, {0.0}));
  solver->set_firing([](const fibers::Fiber &f) { return f.compartment == 0; });
  for (long k = 0; k < 5000; ++k) // 10 ms: 0.5 cm at about 0.19 cm/ms
    solver->step(k * p.dt_splitting);
  for (double t : solver->activation_times(0))
    EXPECT_TRUE(std::isfinite(t));
  for (double t : solver->activation_times(1))
    EXPECT_TRUE(std::isnan(t));
  // The one fiber's wave reached both of its ends, at the compartment border too.
  EXPECT_LT(solver->activation_times(0).back(), 10.0);
}

TEST(Monodomain, StimulusFiresAtEveryResolution)
{
  // 150 uA/cm^2 for 0.5 ms over 1 mm around the junction fires the Shorten
  // fiber at every node spacing of the convergence table (a single node does
  // not: the stimulus is given as a length, not a node).
  const cell::CellModel model("shorten_2007_fast");
  for (double ds : {0.02, 0.01, 0.005, 0.0025})
    {
      MonodomainSolver::Parameters p;
      const auto s = run(model, one_fiber(1, ds, 0.5), p, cell::Stimulus::from_times(150, 0.5, {0.0}), 6);
      for (double t : s->activation_times(0))
        ASSERT_TRUE(std::isfinite(t)) << "ds = " << ds;
    }
}

TEST(Monodomain, InconsistentTimeStepsAreRefused)
{
  MonodomainSolver::Parameters p;
  p.dt_splitting = 2e-3;
  p.dt_0d        = 3e-4; // (dt/2) / dt_0D = 3.33 under Strang
  EXPECT_THROW(MonodomainSolver::check_time_steps(p), InputError);
  p.dt_0d = 5e-4;
  p.dt_1d = 3e-3; // larger than the splitting step
  EXPECT_THROW(MonodomainSolver::check_time_steps(p), InputError);
  p.dt_1d = 1e-3;
  EXPECT_NO_THROW(MonodomainSolver::check_time_steps(p));
}
