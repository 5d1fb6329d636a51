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

TEST(CellIntegrators, BlockEliminationOrderAvoidsFill)
{
  // An arrowhead: state 0 couples to all others. Pivoting on it first
  // fills the whole block; the minimum-fill order takes it last.
  const unsigned    mi = 6;
  std::vector<bool> arrow(mi * mi, false);
  for (unsigned i = 0; i < mi; ++i)
    arrow[i * mi + i] = arrow[i * mi] = arrow[i] = true;
  const auto fill = [&](const std::vector<unsigned> &order) {
    std::vector<bool> nz = arrow, done(mi, false);
    unsigned          created = 0;
    for (const unsigned p : order)
      {
        done[p] = true;
        for (unsigned i = 0; i < mi; ++i)
          for (unsigned j = 0; j < mi; ++j)
            if (!done[i] && !done[j] && nz[i * mi + p] && nz[p * mi + j] && !nz[i * mi + j])
              {
                nz[i * mi + j] = true;
                ++created;
              }
      }
    return created;
  };
  const auto order = TimeIntegrator::elimination_order(arrow, mi);
  ASSERT_EQ(order.size(), mi);
  EXPECT_EQ(fill({0, 1, 2, 3, 4, 5}), 20u);
  EXPECT_EQ(fill(order), 0u);
  // The shipped models' blocks fill little in that order.
  const CellModel model("shorten_2007_fast_heidlauf2014");
  for (const auto block : {TimeIntegrator::Block::ordinary, TimeIntegrator::Block::adaptive})
    {
      const TimeIntegrator integrator(model, TimeIntegrator::Scheme::semi_implicit, 1, block);
      EXPECT_LT(integrator.fill_in(), 20u);
    }
}

namespace
{
  BlockFactorKernel adaptive_or_ordinary_factorization(const GeneratedModel &m, const TimeIntegrator::Block which)
  {
    return which == TimeIntegrator::Block::adaptive ? m.factorize_adaptive_implicit : m.factorize_implicit;
  }
} // namespace

TEST(CellIntegrators, SemiImplicitStepEqualsDenseRosenbrockStep)
{
  // The planned sparse elimination (in its pivot order) against ROS2 with
  // a dense W = I - gamma dt J~ solved by Gaussian elimination with
  // partial pivoting, from the same kernel outputs, for both blocks of
  // both extended models, in the middle of a twitch (every state moving).
  constexpr double gamma = 1.7071067811865475;
  for (const char *name : {"shorten_2007_fast_heidlauf2014", "shorten_2007_slow_heidlauf2014"})
    for (const auto which : {TimeIntegrator::Block::ordinary, TimeIntegrator::Block::adaptive})
      for (const bool planned : {false, true})
      {
        const CellModel       model(name);
        const GeneratedModel &m  = model.kernels();
        const unsigned        ns = m.n_states;
        CellBatch             batch(1, ns, model.n_inputs());
        batch.set_all(model.initial_state());
        batch.input(model.input_index("sarcomere length"), 0) = 2.4;
        TimeIntegrator integrator(model, TimeIntegrator::Scheme::semi_implicit, 1, which);
        ASSERT_NE(adaptive_or_ordinary_factorization(m, which), nullptr) << "the generated elimination";
        if (planned) // the elimination planned at run time, as for a model without the generated one
          integrator.use_planned_elimination();
        for (int k = 0; k < 400; ++k) // 2 ms after a 0.5 ms pulse
          {
            batch.input(0, 0) = k < 100 ? 150.0 : 0.0;
            integrator.step(batch, k * 5e-3, 5e-3);
          }
        const bool      adaptive = which == TimeIntegrator::Block::adaptive;
        const unsigned  mi       = adaptive ? m.n_adaptive_implicit : m.n_implicit;
        const unsigned *S        = adaptive ? m.adaptive_implicit_states : m.implicit_states;
        const auto      kernel   = adaptive ? m.rhs_and_adaptive_jacobian : m.rhs_and_jacobian;
        const std::size_t ld     = batch.ld();
        const double      dt     = 0.05; // ms: a long step, far beyond the explicit limit
        std::vector<double> y(ns), f(ns * ld), diag(ns * ld), B(mi * mi * ld), f2(ns * ld), ys(ns * ld);
        for (unsigned k = 0; k < ns; ++k)
          y[k] = batch.state(k, 0);
        kernel(1, 0, batch.y(), ld, model.parameters().data(), batch.inputs(), f.data(), diag.data(), B.data());
        std::vector<double> W(ns * ns, 0.0);
        for (unsigned k = 0; k < ns; ++k)
          W[k * ns + k] = 1 - gamma * dt * diag[k * ld];
        for (unsigned r = 0; r < mi; ++r)
          {
            W[S[r] * ns + S[r]] = 1;
            for (unsigned c = 0; c < mi; ++c)
              {
                const double J = (adaptive ? m.adaptive_implicit_pattern : m.implicit_pattern)[r * mi + c] ?
                                   B[(r * mi + c) * ld] :
                                   0.0;
                W[S[r] * ns + S[c]] -= gamma * dt * J;
              }
          }
        const auto dense_solve = [&](std::vector<double> A, std::vector<double> x) {
          for (unsigned c = 0; c < ns; ++c)
            {
              unsigned p = c;
              for (unsigned r = c + 1; r < ns; ++r)
                if (std::fabs(A[r * ns + c]) > std::fabs(A[p * ns + c]))
                  p = r;
              for (unsigned j = 0; j < ns; ++j)
                std::swap(A[c * ns + j], A[p * ns + j]);
              std::swap(x[c], x[p]);
              for (unsigned r = c + 1; r < ns; ++r)
                {
                  const double l = A[r * ns + c] / A[c * ns + c];
                  for (unsigned j = c; j < ns; ++j)
                    A[r * ns + j] -= l * A[c * ns + j];
                  x[r] -= l * x[c];
                }
            }
          for (unsigned r = ns; r-- > 0;)
            {
              for (unsigned j = r + 1; j < ns; ++j)
                x[r] -= A[r * ns + j] * x[j];
              x[r] /= A[r * ns + r];
            }
          return x;
        };
        std::vector<double> rhs1(ns);
        for (unsigned k = 0; k < ns; ++k)
          rhs1[k] = f[k * ld];
        const auto k1 = dense_solve(W, rhs1);
        for (unsigned k = 0; k < ns; ++k)
          ys[k * ld] = y[k] + dt * k1[k];
        m.rhs(1, 0, ys.data(), ld, model.parameters().data(), batch.inputs(), f2.data());
        std::vector<double> rhs2(ns);
        for (unsigned k = 0; k < ns; ++k)
          rhs2[k] = f2[k * ld] - 2 * k1[k];
        const auto k2 = dense_solve(W, rhs2);
        integrator.step(batch, 2.0, dt);
        for (unsigned k = 0; k < ns; ++k)
          {
            const double expected = y[k] + dt * (1.5 * k1[k] + 0.5 * k2[k]);
            const double change   = std::fabs(expected - y[k]);
            EXPECT_NEAR(batch.state(k, 0), expected, 1e-9 * change + 1e-13 * std::fabs(y[k]) + 1e-300)
              << name << (adaptive ? " adaptive" : " ordinary") << (planned ? " planned" : " generated")
              << " state " << m.state_names[k];
          }
      }
}
