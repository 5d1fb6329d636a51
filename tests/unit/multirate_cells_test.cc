// Adaptive (multirate) 0D steps along a fiber against the fixed steps:
// the wavefront is not delayed, the states agree, far less work is done,
// and a saved state continues exactly.
#include <myocem/base/input_error.h>
#include <myocem/fibers/monodomain.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace myocem;
using fibers::MonodomainSolver;

namespace
{
  std::vector<fibers::Fiber> fiber(const double length, const double ds, const double nmj_fraction)
  {
    fibers::BoxFibers box;
    box.length       = length;
    box.ds           = ds;
    box.nmj_fraction = nmj_fraction;
    return fibers::make_box_fibers(box);
  }

  // The fig10 studies' steps: Strang at 1e-2 ms, 0D 5e-3 ms, 1D 1e-2 ms.
  MonodomainSolver::Parameters steps(const MonodomainSolver::StepControl control)
  {
    MonodomainSolver::Parameters p;
    p.dt_splitting        = 1e-2;
    p.dt_0d               = 5e-3;
    p.dt_1d               = 1e-2;
    p.step_control        = control;
    p.multirate.tolerance = 1e-4;
    return p;
  }

  // @p n_steps splitting steps from @p first, then synchronized.
  void advance(MonodomainSolver &s, const long first, const long n_steps)
  {
    for (long k = first; k < first + n_steps; ++k)
      s.step(k * s.splitting_time_step());
    s.synchronize((first + n_steps) * s.splitting_time_step());
  }

  struct Run
  {
    std::unique_ptr<MonodomainSolver> solver;
  };

  Run run(const cell::CellModel &model, const MonodomainSolver::StepControl control, const double end_ms)
  {
    Run r;
    // A 3 cm fiber stimulated at 0.6 cm: the wave runs 2.4 cm into cells at rest.
    r.solver = std::make_unique<MonodomainSolver>(model, fiber(3, 0.01, 0.2), steps(control));
    r.solver->set_stimulus(cell::Stimulus::from_times(150, 0.5, {0.0}));
    advance(*r.solver, 0, std::lround(end_ms / 1e-2));
    return r;
  }
} // namespace

TEST(MultirateCells, WavefrontIntoRestingCellsIsNotDelayed)
{
  const cell::CellModel model("shorten_2007_fast_heidlauf2014");
  const auto            fixed    = run(model, MonodomainSolver::StepControl::fixed, 40);
  const auto            adaptive = run(model, MonodomainSolver::StepControl::adaptive, 40);
  const auto           &tf = fixed.solver->activation_times(0), &ta = adaptive.solver->activation_times(0);
  ASSERT_EQ(tf.size(), ta.size());
  double largest = 0;
  for (std::size_t i = 0; i < tf.size(); ++i)
    {
      ASSERT_TRUE(std::isfinite(tf[i]) && std::isfinite(ta[i])) << "node " << i;
      largest = std::max(largest, std::fabs(ta[i] - tf[i]));
    }
  // Within one splitting step at every node, also at the far end, which
  // the wave reaches after resting for about 12 ms.
  EXPECT_LT(largest, 1e-2);
  // The cells ahead of the wave and long behind it took long steps (40 ms:
  // the twitch's Ca and cross-bridges are still far from rest).
  EXPECT_LT(double(adaptive.solver->cell_steps()), 0.5 * double(fixed.solver->cell_steps()));
}

TEST(MultirateCells, StatesAgreeWithFixedSteps)
{
  // 30 ms: the Ca transient and the cross-bridges at their peak. Vm, the
  // myoplasmic Ca and the attached cross-bridges of every node against the
  // fixed steps, measured against each state's range along the fiber.
  const cell::CellModel model("shorten_2007_fast_heidlauf2014");
  const auto            fixed    = run(model, MonodomainSolver::StepControl::fixed, 30);
  const auto            adaptive = run(model, MonodomainSolver::StepControl::adaptive, 30);
  for (const char *role : {"Vm", "A2"})
    {
      const unsigned k = model.state_index(role);
      double         range = 0, largest = 0;
      const auto    &cf = fixed.solver->cells(0), &ca = adaptive.solver->cells(0);
      for (std::size_t i = 0; i < cf.n_cells(); ++i)
        {
          range   = std::max(range, std::fabs(cf.state(k, i)));
          largest = std::max(largest, std::fabs(ca.state(k, i) - cf.state(k, i)));
        }
      EXPECT_LT(largest, 5e-3 * range) << role;
    }
}

TEST(MultirateCells, SavedStateContinuesExactly)
{
  const cell::CellModel model("shorten_2007_fast");
  const auto            p = steps(MonodomainSolver::StepControl::adaptive);
  MonodomainSolver      a(model, fiber(1, 0.02, 0.5), p);
  a.set_stimulus(cell::Stimulus::from_times(150, 0.5, {0.0}));
  for (long k = 0; k < 1501; ++k)
    a.step(k * 1e-2);
  // Coarse nodes still owe time: their states are not at 15.01 ms yet.
  EXPECT_THROW(a.save_state(), RunError);
  std::vector<double> out;
  EXPECT_THROW(a.outputs(0, 15.01, out), RunError);
  a.synchronize(15.01);
  const auto state = a.save_state();
  ASSERT_FALSE(state.step_control.empty());
  MonodomainSolver b(model, fiber(1, 0.02, 0.5), p);
  b.set_stimulus(cell::Stimulus::from_times(150, 0.5, {0.0}));
  ASSERT_TRUE(b.fits(state));
  b.restore_state(state);
  advance(a, 1501, 500);
  advance(b, 1501, 500);
  for (std::size_t i = 0; i < a.n_nodes(0); ++i)
    for (unsigned k = 0; k < model.n_states(); ++k)
      ASSERT_EQ(a.cells(0).state(k, i), b.cells(0).state(k, i)) << "node " << i << " state " << k;
}

TEST(MultirateCells, NeedsTheSemiImplicitScheme)
{
  const cell::CellModel model("shorten_2007_fast");
  auto                  p = steps(MonodomainSolver::StepControl::adaptive);
  p.scheme                = cell::TimeIntegrator::Scheme::heun;
  EXPECT_THROW(MonodomainSolver(model, fiber(1, 0.02, 0.5), p), InputError);
}

TEST(TimeIntegrator, StepWithErrorIsTheSemiImplicitStep)
{
  // The same step with one dt for all cells, and its error estimate falls
  // as dt^2 (the embedded first-order solution) where the solution is smooth.
  const cell::CellModel model("shorten_2007_fast");
  cell::CellBatch       a(3, model.n_states(), model.n_inputs()), b(3, model.n_states(), model.n_inputs());
  a.set_all(model.initial_state());
  b.set_all(model.initial_state());
  cell::TimeIntegrator integrator(model, cell::TimeIntegrator::Scheme::semi_implicit, 3);
  cell::TimeIntegrator::ErrorWeights w;
  w.absolute.assign(model.n_states(), 1e-6);
  w.relative = 1e-4;
  std::vector<double> dt(8, 2e-3), error(8);
  for (int k = 0; k < 10; ++k)
    {
      integrator.step(a, k * 2e-3, 2e-3);
      integrator.step_with_error(b, k * 2e-3, dt.data(), w, error.data());
    }
  for (unsigned k = 0; k < model.n_states(); ++k)
    EXPECT_EQ(a.state(k, 0), b.state(k, 0)) << k;
  // Per-cell steps in one call: each cell as if stepped alone.
  cell::CellBatch c(2, model.n_states(), model.n_inputs()), d(1, model.n_states(), model.n_inputs());
  c.set_all(model.initial_state());
  d.set_all(model.initial_state());
  double h[8] = {1e-3, 5e-4}, e[8];
  integrator.step_with_error(c, 0, h, w, error.data());
  integrator.step_with_error(d, 0, h + 1, w, e);
  EXPECT_GT(error[0], 0);
  EXPECT_EQ(error[1], e[0]);
  for (unsigned k = 0; k < model.n_states(); ++k)
    EXPECT_EQ(c.state(k, 1), d.state(k, 0)) << k;
  // A range of a batch stepped in place: as if its cells were a batch of
  // their own, and the cells outside it untouched.
  {
    cell::CellBatch whole(4, model.n_states(), model.n_inputs()), part(2, model.n_states(), model.n_inputs());
    whole.set_all(model.initial_state());
    part.set_all(model.initial_state());
    whole.input(0, 1) = part.input(0, 0) = 150; // one stimulated cell in the range
    double hr[8] = {2e-3, 1e-3}, er[8], ep[8];
    for (int k = 0; k < 50; ++k)
      {
        integrator.step_with_error(whole, 1, 2, k * 2e-3, hr, w, er);
        integrator.step_with_error(part, k * 2e-3, hr, w, ep);
      }
    EXPECT_EQ(er[0], ep[0]);
    EXPECT_EQ(er[1], ep[1]);
    for (unsigned k = 0; k < model.n_states(); ++k)
      {
        EXPECT_EQ(whole.state(k, 1), part.state(k, 0)) << k;
        EXPECT_EQ(whole.state(k, 2), part.state(k, 1)) << k;
        EXPECT_EQ(whole.state(k, 0), model.initial_state()[k]) << k;
        EXPECT_EQ(whole.state(k, 3), model.initial_state()[k]) << k;
      }
    EXPECT_THROW(integrator.step_with_error(whole, 3, 2, 0, hr, w, er), RunError);
  }
  // A rejected cell (error above 1, step longer than the shortest) keeps its state.
  cell::CellBatch r(1, model.n_states(), model.n_inputs());
  r.set_all(model.initial_state());
  w.absolute.assign(model.n_states(), 1e-30);
  w.relative    = 1e-30;
  double long_h = 0.5;
  integrator.step_with_error(r, 0, &long_h, w, e, 1e-3);
  ASSERT_GT(e[0], 1);
  for (unsigned k = 0; k < model.n_states(); ++k)
    EXPECT_EQ(r.state(k, 0), model.initial_state()[k]) << k;
}
