// The generated kernels and the fixed-step integrators against the CVODE
// reference: agreement of the Shorten model's twitch, and the convergence
// orders of the schemes on the Hodgkin-Huxley model.
#include <myocem/cell/cell_model.h>
#include <myocem/cell/reference_integrator.h>
#include <myocem/cell/stimulus.h>
#include <myocem/cell/time_integrator.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace myocem::cell;

namespace
{
  // Fixed-step run of one cell; the pulse is held over each step at its
  // value in the middle of the step.
  std::vector<double> run_fixed(const CellModel &model, TimeIntegrator::Scheme scheme, const Stimulus &stim,
                                double end, double dt)
  {
    CellBatch      batch(1, model.n_states(), model.n_inputs());
    TimeIntegrator integrator(model, scheme, 1);
    batch.set_all(model.initial_state());
    const long n = std::lround(end / dt);
    for (long i = 0; i < n; ++i)
      {
        batch.input(0, 0) = stim.current((i + 0.5) * dt);
        integrator.step(batch, i * dt, dt);
      }
    std::vector<double> y(model.n_states());
    for (unsigned k = 0; k < model.n_states(); ++k)
      y[k] = batch.state(k, 0);
    return y;
  }

  std::vector<double> run_reference(const CellModel &model, const Stimulus &stim, double end)
  {
    ReferenceIntegrator ref(model, 1e-11, 1e-11);
    ref.reset(model.initial_state(), 0.0);
    // Breakpoints at the pulse edges, the inputs constant in between.
    std::vector<double> edges;
    for (double t : stim.onsets(end))
      {
        edges.push_back(t);
        edges.push_back(t + stim.duration());
      }
    edges.push_back(end);
    for (double edge : edges)
      if (edge > ref.time() && edge <= end)
        ref.advance(edge, {stim.current(0.5 * (ref.time() + edge))});
    return ref.state();
  }

  double relative_error(const std::vector<double> &a, const std::vector<double> &b, unsigned k)
  {
    return std::fabs(a[k] - b[k]) / std::max(std::fabs(b[k]), 1e-12);
  }
} // namespace

TEST(CellIntegrators, ShortenTwitchMatchesTheReference)
{
  const CellModel model("shorten_2007_fast");
  const auto      stim = Stimulus::from_times(150, 0.5, {0.0});
  const auto      ref  = run_reference(model, stim, 10.0);
  const auto      heun = run_fixed(model, TimeIntegrator::Scheme::heun, stim, 10.0, 1e-4);
  for (const char *role : {"Vm", "Ca1", "A1", "A2", "D2"})
    EXPECT_LT(relative_error(heun, ref, model.state_index(role)), 1e-5) << role;
}

TEST(CellIntegrators, ConvergenceOrdersOnHodgkinHuxley)
{
  const CellModel model("hodgkin_huxley_1952");
  const auto      stim = Stimulus::from_times(20, 1.0, {1.0});
  const double    end  = 6.0; // in the upstroke's aftermath: sensitive to errors
  const auto      ref  = run_reference(model, stim, end);
  const unsigned  V    = model.state_index("Vm");
  const unsigned  n    = model.state_index("n");
  // (No implicit block in this model: the semi-implicit scheme runs with the
  // diagonal W, and a W-method keeps its order 2 for any W.)
  for (auto scheme : {TimeIntegrator::Scheme::explicit_euler, TimeIntegrator::Scheme::heun,
                      TimeIntegrator::Scheme::rush_larsen, TimeIntegrator::Scheme::semi_implicit})
    {
      const double dt = 4e-3;
      const auto   a  = run_fixed(model, scheme, stim, end, dt);
      const auto   b  = run_fixed(model, scheme, stim, end, dt / 2);
      const auto   c  = run_fixed(model, scheme, stim, end, dt / 4);
      for (unsigned k : {V, n})
        {
          const double e1 = std::fabs(a[k] - ref[k]), e2 = std::fabs(b[k] - ref[k]),
                       e3 = std::fabs(c[k] - ref[k]);
          const double observed = std::log2(e2 / e3);
          EXPECT_NEAR(observed, TimeIntegrator::order(scheme), 0.15)
            << "scheme " << static_cast<int>(scheme) << " state " << k << " errors " << e1 << " " << e2
            << " " << e3;
        }
    }
}

TEST(CellIntegrators, SemiImplicitSchemeOnShortenIsSecondOrderBeyondTheExplicitLimit)
{
  // Steps of 2 to 8 us lie beyond the explicit schemes' limit (Heun and
  // Euler blow up above about 4e-4 ms): the implicit block (sparse LU of 15
  // states) carries the stiff Ca exchange. Errors of the Ca and cross-bridge
  // states at t = 10 ms against CVODE shrink with order 2 (asserted for the
  // fast model; the slow one's errors at that instant are too close to a
  // sign change to show an order, so only their size is asserted).
  for (const char *name : {"shorten_2007_fast", "shorten_2007_slow"})
    {
      const CellModel model(name);
      ASSERT_GT(model.kernels().n_implicit, 0u);
      const auto stim = Stimulus::from_times(150, 0.5, {0.0});
      const auto ref  = run_reference(model, stim, 10.0);
      const auto a    = run_fixed(model, TimeIntegrator::Scheme::semi_implicit, stim, 10.0, 8e-3);
      const auto b    = run_fixed(model, TimeIntegrator::Scheme::semi_implicit, stim, 10.0, 4e-3);
      const auto c    = run_fixed(model, TimeIntegrator::Scheme::semi_implicit, stim, 10.0, 2e-3);
      for (const char *role : {"Ca1", "A2"})
        {
          const unsigned k = model.state_index(role);
          const double   e1 = std::fabs(a[k] - ref[k]), e2 = std::fabs(b[k] - ref[k]),
                       e3 = std::fabs(c[k] - ref[k]);
          EXPECT_LT(relative_error(c, ref, k), 2e-3) << name << " " << role;
          if (std::string(name) != "shorten_2007_fast")
            continue;
          EXPECT_NEAR(std::log2(e1 / e2), 2.0, 0.4) << name << " " << role << " " << e1 << " " << e2;
          EXPECT_NEAR(std::log2(e2 / e3), 2.0, 0.4) << name << " " << role << " " << e2 << " " << e3;
        }
    }
}
