// Cost of the generated cell kernels per cell and step, on batches of 1 k to
// 100 k cells, against a plain cell-by-cell loop of the same model.
//
//   build/bin/cell_kernel_benchmark [--benchmark_filter=...]
//
// Counters: ns_per_cell_step (per core; the benchmark is single-threaded) and
// bytes_per_cell_step (the arrays that one step streams through memory, as
// counted from the scheme: states, stage values and derivatives).
#include <myocem/cell/batch_runner.h>
#include <myocem/cell/cell_model.h>
#include <myocem/cell/time_integrator.h>

#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

using namespace myocem::cell;

namespace
{
  const char *model_name = "shorten_2007_fast";

  /// ns_per_cell_step of a benchmark whose iterations each take
  /// @p cell_steps_per_iteration cell-steps.
  void set_ns_per_cell_step(benchmark::State &state, const double cell_steps_per_iteration)
  {
    state.counters["ns_per_cell_step"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * cell_steps_per_iteration * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  }

  void set_counters(benchmark::State &state, std::size_t n_cells, double arrays_per_step, unsigned n_states)
  {
    const double cell_steps = static_cast<double>(state.iterations()) * n_cells;
    set_ns_per_cell_step(state, static_cast<double>(n_cells));
    state.counters["bytes_per_cell_step"] = arrays_per_step * n_states * sizeof(double);
    state.SetItemsProcessed(static_cast<int64_t>(cell_steps));
  }

  CellBatch excited_batch(const CellModel &model, std::size_t n)
  {
    CellBatch batch(n, model.n_states(), model.n_inputs());
    batch.set_all(model.initial_state());
    // Spread the cells over different phases so that no branch or value is
    // shared: stimulate every 7th cell.
    for (std::size_t c = 0; c < n; c += 7)
      batch.input(0, c) = 150.0;
    return batch;
  }

  void BM_GeneratedRhs(benchmark::State &state)
  {
    const CellModel   model(model_name);
    const std::size_t n     = state.range(0);
    CellBatch         batch = excited_batch(model, n);
    AlignedArray      dydt(model.n_states() * batch.ld());
    for (auto _ : state)
      {
        model.kernels().rhs(n, 0.0, batch.y(), batch.ld(), model.parameters().data(), batch.inputs(),
                            dydt.data());
        benchmark::ClobberMemory();
      }
    set_counters(state, n, 2, model.n_states());
  }

  // The kernel of the semi-implicit scheme alone: f, diagonal and block of J.
  void BM_GeneratedJacobianKernel(benchmark::State &state)
  {
    const CellModel   model(model_name);
    const std::size_t n     = state.range(0);
    CellBatch         batch = excited_batch(model, n);
    const unsigned    m     = model.kernels().n_implicit;
    AlignedArray      dydt(model.n_states() * batch.ld()), diag(model.n_states() * batch.ld()),
      block(m * m * batch.ld());
    for (auto _ : state)
      {
        model.kernels().rhs_and_jacobian(n, 0.0, batch.y(), batch.ld(), model.parameters().data(),
                                         batch.inputs(), dydt.data(), diag.data(), block.data());
        benchmark::ClobberMemory();
      }
    set_counters(state, n, 3 + double(m * m) / model.n_states(), model.n_states());
  }

  void step_benchmark(benchmark::State &state, TimeIntegrator::Scheme scheme, double arrays,
                      const char *name = model_name)
  {
    CellModel         model(name);
    const std::size_t n     = state.range(0);
    CellBatch         batch = excited_batch(model, n);
    if (model.n_inputs() > 1) // the extended model: at the optimal length
      for (std::size_t c = 0; c < n; ++c)
        batch.input(model.input_index("sarcomere length"), c) = 2.4;
    TimeIntegrator    integrator(model, scheme, n);
    double            t = 0;
    for (auto _ : state)
      {
        integrator.step(batch, t, 1e-4);
        t += 1e-4;
        benchmark::ClobberMemory();
      }
    set_counters(state, n, arrays, model.n_states());
  }

  // Heun: rhs(y)->k1, y+dt k1->ys, rhs(ys)->k2, y+=...: 11 array passes.
  void BM_GeneratedHeunStep(benchmark::State &state)
  {
    step_benchmark(state, TimeIntegrator::Scheme::heun, 11);
  }

  // Rush-Larsen: rhs and diagonal (y -> f, J), then y update: 6 array passes.
  void BM_GeneratedRushLarsenStep(benchmark::State &state)
  {
    step_benchmark(state, TimeIntegrator::Scheme::rush_larsen, 6);
  }

  // Semi-implicit ROS2: Jacobian kernel (f, diagonal, block), block LU,
  // two block solves, one rhs; about 8 array passes plus the block's.
  void BM_GeneratedSemiImplicitStep(benchmark::State &state)
  {
    step_benchmark(state, TimeIntegrator::Scheme::semi_implicit, 10);
  }

  // The Heidlauf & Roehrle 2014 extension (58 states) with the same schemes:
  // the extension must stay within 15 % of the base model's cost.
  void BM_ExtendedHeunStep(benchmark::State &state)
  {
    step_benchmark(state, TimeIntegrator::Scheme::heun, 11, "shorten_2007_fast_heidlauf2014");
  }
  void BM_ExtendedSemiImplicitStep(benchmark::State &state)
  {
    step_benchmark(state, TimeIntegrator::Scheme::semi_implicit, 10, "shorten_2007_fast_heidlauf2014");
  }

  // The error-controlled semi-implicit step of the adaptive 0D steps
  // (MultirateCells), with the ordinary block (fine steps) or the adaptive
  // one (coarse steps), on the batch sizes that a fiber's due nodes form:
  // from one SIMD register to a whole fiber. Counters: the planned
  // factorization's operations and fill-in (each operation is one pass
  // over the batch).
  void step_with_error_benchmark(benchmark::State &state, const TimeIntegrator::Block block,
                                 const bool planned = false)
  {
    const CellModel   model("shorten_2007_fast_heidlauf2014");
    const std::size_t n     = state.range(0);
    CellBatch         batch = excited_batch(model, n);
    for (std::size_t c = 0; c < n; ++c)
      batch.input(model.input_index("sarcomere length"), c) = 2.4;
    TimeIntegrator               integrator(model, TimeIntegrator::Scheme::semi_implicit, n, block);
    if (planned)
      integrator.use_planned_elimination();
    TimeIntegrator::ErrorWeights weights;
    weights.absolute.assign(model.n_states(), 1e-6);
    weights.relative = 1e-4;
    AlignedArray dt(batch.ld()), error(batch.ld());
    std::fill(dt.data(), dt.data() + n, 2.5e-3);
    double t = 0;
    for (auto _ : state)
      {
        integrator.step_with_error(batch, t, dt.data(), weights, error.data());
        t += 2.5e-3;
        benchmark::ClobberMemory();
      }
    set_ns_per_cell_step(state, static_cast<double>(n));
    state.counters["factorization_operations"] = integrator.factorization_operations();
    state.counters["fill_in"]                  = integrator.fill_in();
  }
  void BM_StepWithErrorOrdinaryBlock(benchmark::State &state)
  {
    step_with_error_benchmark(state, TimeIntegrator::Block::ordinary);
  }
  void BM_StepWithErrorAdaptiveBlock(benchmark::State &state)
  {
    step_with_error_benchmark(state, TimeIntegrator::Block::adaptive);
  }
  // The same with the elimination planned at run time (one pass over the
  // batch per operation) instead of the model's generated one.
  void BM_StepWithErrorAdaptiveBlockPlanned(benchmark::State &state)
  {
    step_with_error_benchmark(state, TimeIntegrator::Block::adaptive, true);
  }

  // The lever of lookup tables for the functions of Vm alone (openCARP,
  // Chaste): in the Shorten models' right-hand side about half of the
  // arithmetic (26 of 43 exp/log calls) depends on vS or vT alone, and 32
  // such values feed the rest. A table with linear interpolation replaces
  // each by two gathers and an FMA. Measured on one function of the
  // Hodgkin-Huxley form, alpha(V) = a (V - V0) / (1 - exp(-(V - V0) / k))
  // with a second exp, beta(V) = b exp(-(V - V0) / l), i.e. two exp and a
  // division, against the same pair from two tables at dV = 0.01 mV.
  // Counter max_relative_error: the tables' largest error over the range.
  struct VmRates
  {
    static constexpr double v_low = -150, v_high = 100, dv = 0.01; // mV
    std::vector<double>     alpha, beta;                          // at v_low + i dv
    static double           alpha_of(const double v)
    {
      const double z = v + 40.0;
      return std::fabs(z) < 1e-7 ? 1.0 : 0.1 * z / (1.0 - myocem::cell::kernel_exp(-0.1 * z));
    }
    static double beta_of(const double v) { return 4.0 * myocem::cell::kernel_exp(-(v + 65.0) / 18.0); }
    VmRates()
    {
      const std::size_t n = std::size_t((v_high - v_low) / dv) + 2;
      for (std::size_t i = 0; i < n; ++i)
        {
          alpha.push_back(alpha_of(v_low + i * dv));
          beta.push_back(beta_of(v_low + i * dv));
        }
    }
  };

  std::vector<double> membrane_potentials(const std::size_t n)
  {
    std::vector<double> v(n);
    for (std::size_t c = 0; c < n; ++c)
      v[c] = -90.0 + 130.0 * ((c * 2654435761u) % 1000) / 1000.0; // spread over [-90, 40) mV
    return v;
  }

  void BM_VmRatesComputed(benchmark::State &state)
  {
    const std::size_t   n = state.range(0);
    const auto          v = membrane_potentials(n);
    std::vector<double> out(n);
    for (auto _ : state)
      {
        const double *MYOCEM_RESTRICT V = v.data();
        double *MYOCEM_RESTRICT       o = out.data();
#pragma omp simd
        for (std::size_t c = 0; c < n; ++c)
          {
            const double z = V[c] + 40.0;
            o[c] = 0.1 * z / (1.0 - myocem::cell::kernel_exp(-0.1 * z)) + 4.0 * myocem::cell::kernel_exp(-(V[c] + 65.0) / 18.0);
          }
        benchmark::ClobberMemory();
      }
    set_ns_per_cell_step(state, static_cast<double>(n));
  }

  void BM_VmRatesFromTables(benchmark::State &state)
  {
    const std::size_t   n = state.range(0);
    const auto          v = membrane_potentials(n);
    const VmRates       tables;
    std::vector<double> out(n);
    for (auto _ : state)
      {
        const double *MYOCEM_RESTRICT V = v.data();
        const double *MYOCEM_RESTRICT A = tables.alpha.data();
        const double *MYOCEM_RESTRICT B = tables.beta.data();
        double *MYOCEM_RESTRICT       o = out.data();
#pragma omp simd
        for (std::size_t c = 0; c < n; ++c)
          {
            const double x = (std::fmin(std::fmax(V[c], VmRates::v_low), VmRates::v_high - VmRates::dv) - VmRates::v_low) *
                             (1.0 / VmRates::dv);
            const int    i = static_cast<int>(x);
            const double f = x - i;
            o[c] = A[i] + f * (A[i + 1] - A[i]) + B[i] + f * (B[i + 1] - B[i]);
          }
        benchmark::ClobberMemory();
      }
    set_ns_per_cell_step(state, static_cast<double>(n));
    double worst = 0;
    for (double u = -90; u < 40; u += 0.001234)
      {
        const double x = (u - VmRates::v_low) / VmRates::dv;
        const int    i = static_cast<int>(x);
        const double f = x - i;
        for (const auto *t : {&tables.alpha, &tables.beta})
          {
            const double exact = t == &tables.alpha ? VmRates::alpha_of(u) : VmRates::beta_of(u);
            const double table = (*t)[i] + f * ((*t)[i + 1] - (*t)[i]);
            worst              = std::max(worst, std::fabs(table - exact) / std::fabs(exact));
          }
      }
    state.counters["max_relative_error"] = worst;
  }

  // The lever of a shorter polynomial in the kernels' exp (kernel_exp:
  // Taylor degree 13 after the reduction to |r| <= ln 2 / 2, 2 ulp): the
  // same reduction with degree @p degree, its cost per value and its
  // largest relative error against std::exp (counter max_relative_error).
  template <int degree>
  double shorter_exp(double x)
  {
    x              = std::fmin(std::fmax(x, -708.0), 709.0);
    const double k = std::nearbyint(x * 1.4426950408889634);
    const double r = (x - k * 6.93147180369123816490e-01) - k * 1.90821492927058770002e-10;
    double       c = 1, p = 0;
    double       coefficients[degree + 1];
    for (int i = 0; i <= degree; ++i, c /= i)
      coefficients[i] = c;
    for (int i = degree; i >= 0; --i)
      p = p * r + coefficients[i];
    return p * myocem::cell::kernel_pow2(k);
  }

  // A rational approximation instead: the [4/4] Pade approximant of e^r
  // after the same reduction, e^r ~ (E + r O) / (E - r O) with E, O even
  // polynomials in r (truncation about 3e-12 at |r| = ln 2 / 2): eight
  // operations and a division instead of thirteen FMAs.
  double pade_exp(double x)
  {
    x              = std::fmin(std::fmax(x, -708.0), 709.0);
    const double k = std::nearbyint(x * 1.4426950408889634);
    const double r = (x - k * 6.93147180369123816490e-01) - k * 1.90821492927058770002e-10;
    const double r2 = r * r;
    const double E  = 1.0 + r2 * (3.0 / 28.0 + r2 * (1.0 / 1680.0));
    const double O  = r * (0.5 + r2 * (1.0 / 84.0));
    const double p  = (E + O) / (E - O);
    return p * myocem::cell::kernel_pow2(k);
  }

  /// degree 13: kernel_exp; 0: pade_exp; else shorter_exp<degree>.
  template <int degree>
  double exp_variant(const double x)
  {
    if constexpr (degree == 13)
      return myocem::cell::kernel_exp(x);
    else if constexpr (degree == 0)
      return pade_exp(x);
    else
      return shorter_exp<degree>(x);
  }

  template <int degree>
  void BM_ExpOfDegree(benchmark::State &state)
  {
    const std::size_t   n = state.range(0);
    auto                x = membrane_potentials(n);
    std::vector<double> out(n);
    for (double &v : x)
      v *= 0.1;
    for (auto _ : state)
      {
        const double *MYOCEM_RESTRICT X = x.data();
        double *MYOCEM_RESTRICT       o = out.data();
#pragma omp simd
        for (std::size_t c = 0; c < n; ++c)
          o[c] = exp_variant<degree>(X[c]);
        benchmark::ClobberMemory();
      }
    set_ns_per_cell_step(state, static_cast<double>(n));
    double worst = 0;
    for (double u = -30; u < 30; u += 0.000777)
      {
        const double e = exp_variant<degree>(u);
        worst          = std::max(worst, std::fabs(e - std::exp(u)) / std::exp(u));
      }
    state.counters["max_relative_error"] = worst;
  }

  // The extended model's semi-implicit step through cell::BatchRunner, as
  // the half-sarcomere study runs it: with its retry (every state of every
  // cell checked after each step, the batch copied at each 0.1 ms window's
  // start) against the same steps of the integrator alone
  // (BM_ExtendedSemiImplicitStep): the price of the check.
  void BM_BatchRunnerSemiImplicitStep(benchmark::State &state)
  {
    const CellModel   model("shorten_2007_fast_heidlauf2014");
    const std::size_t n = state.range(0);
    BatchRunner       run(model, TimeIntegrator::Scheme::semi_implicit, 1e-4, n);
    for (std::size_t c = 0; c < n; ++c)
      run.batch().input(model.input_index("sarcomere length"), c) = 2.4;
    run.set_step_retry(3);
    const Stimulus none = Stimulus::from_times(0, 0.5, {});
    for (auto _ : state)
      {
        run.advance(run.time() + 0.1, none); // one window of 1000 steps
        benchmark::ClobberMemory();
      }
    set_ns_per_cell_step(state, 1000.0 * n);
  }

  // What the runner did before it checked anything: the stimulus of the
  // step's middle set in every cell, then the step.
  void BM_UncheckedStepLoop(benchmark::State &state)
  {
    const CellModel   model("shorten_2007_fast_heidlauf2014");
    const std::size_t n = state.range(0);
    CellBatch         batch(n, model.n_states(), model.n_inputs());
    batch.set_all(model.initial_state());
    for (std::size_t c = 0; c < n; ++c)
      batch.input(model.input_index("sarcomere length"), c) = 2.4;
    TimeIntegrator integrator(model, TimeIntegrator::Scheme::semi_implicit, n);
    const Stimulus none = Stimulus::from_times(0, 0.5, {});
    double         t    = 0;
    for (auto _ : state)
      {
        for (int i = 0; i < 1000; ++i, t += 1e-4)
          {
            const double I = none.current(t + 0.5e-4);
            for (std::size_t c = 0; c < n; ++c)
              batch.input(0, c) = I;
            integrator.step(batch, t, 1e-4);
          }
        benchmark::ClobberMemory();
      }
    set_ns_per_cell_step(state, 1000.0 * n);
  }

  // The same model integrated cell by cell: each cell's states contiguous
  // (array of structures) and the kernel called once per cell, as a plain
  // scalar loop would do.
  void BM_CellByCellHeunStep(benchmark::State &state)
  {
    const CellModel     model(model_name);
    const std::size_t   n  = state.range(0);
    const unsigned      ns = model.n_states();
    std::vector<double> y(n * ns), k1(ns), k2(ns), ys(ns), stim(n, 0.0);
    for (std::size_t c = 0; c < n; ++c)
      {
        for (unsigned k = 0; k < ns; ++k)
          y[c * ns + k] = model.initial_state()[k];
        if (c % 7 == 0)
          stim[c] = 150.0;
      }
    const double *p  = model.parameters().data();
    const double  dt = 1e-4;
    for (auto _ : state)
      {
        for (std::size_t c = 0; c < n; ++c)
          {
            double *yc = &y[c * ns];
            model.kernels().rhs(1, 0.0, yc, 1, p, &stim[c], k1.data());
            for (unsigned k = 0; k < ns; ++k)
              ys[k] = yc[k] + dt * k1[k];
            model.kernels().rhs(1, dt, ys.data(), 1, p, &stim[c], k2.data());
            for (unsigned k = 0; k < ns; ++k)
              yc[k] += 0.5 * dt * (k1[k] + k2[k]);
          }
        benchmark::ClobberMemory();
      }
    set_counters(state, n, 11, ns);
  }
} // namespace

BENCHMARK(BM_GeneratedRhs)->Arg(1000)->Arg(10000)->Arg(100000);
BENCHMARK(BM_GeneratedJacobianKernel)->Arg(1000)->Arg(10000);
BENCHMARK(BM_GeneratedHeunStep)->Arg(64)->Arg(1000)->Arg(10000)->Arg(100000);
BENCHMARK(BM_GeneratedRushLarsenStep)->Arg(1000)->Arg(10000)->Arg(100000);
BENCHMARK(BM_GeneratedSemiImplicitStep)->Arg(1000)->Arg(10000)->Arg(100000);
BENCHMARK(BM_ExtendedHeunStep)->Arg(1000)->Arg(10000);
BENCHMARK(BM_ExtendedSemiImplicitStep)->Arg(22)->Arg(1000)->Arg(10000);
BENCHMARK(BM_StepWithErrorOrdinaryBlock)->Arg(8)->Arg(32)->Arg(128)->Arg(1200);
BENCHMARK(BM_StepWithErrorAdaptiveBlock)->Arg(8)->Arg(32)->Arg(128)->Arg(1200);
BENCHMARK(BM_StepWithErrorAdaptiveBlockPlanned)->Arg(8)->Arg(32)->Arg(128)->Arg(1200);
BENCHMARK(BM_VmRatesComputed)->Arg(1000);
BENCHMARK(BM_VmRatesFromTables)->Arg(1000);
BENCHMARK_TEMPLATE(BM_ExpOfDegree, 13)->Arg(1000);
BENCHMARK_TEMPLATE(BM_ExpOfDegree, 10)->Arg(1000);
BENCHMARK_TEMPLATE(BM_ExpOfDegree, 8)->Arg(1000);
BENCHMARK_TEMPLATE(BM_ExpOfDegree, 0)->Arg(1000); // the Pade approximant
BENCHMARK(BM_BatchRunnerSemiImplicitStep)->Arg(22)->Arg(1000);
BENCHMARK(BM_UncheckedStepLoop)->Arg(22)->Arg(1000);
BENCHMARK(BM_CellByCellHeunStep)->Arg(1000)->Arg(10000);

BENCHMARK_MAIN();
