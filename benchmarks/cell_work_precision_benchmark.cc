// Work and precision of one cell's twitch: the PMR twitch of
// doc/verification.md (shorten_2007_fast, 150 uA/cm^2 for 0.5 ms, 60 ms),
// by fixed semi-implicit steps and by the adaptive (multirate) steps of
// `Monodomain/0D step control = adaptive`, against CVODE at rtol = atol =
// 1e-10.
//
//   build/bin/cell_work_precision_benchmark [--benchmark_format=csv]
//
// Counters (machine-independent except the time):
//  - steps_per_ms: cell steps per simulated ms (the work);
//  - a2_error, ca_error: the largest difference over the samples (every
//    1 ms, where the coupled model reads the cells) of the attached
//    cross-bridges A2 and the myoplasmic Ca, relative to the largest value
//    of the reference;
//  - vm_error: the same for Vm (mV, absolute: it crosses zero).
// The adaptive runs use 0D parts of 5e-3 ms (half of the fig10 studies'
// 1e-2 ms Strang step), fine steps dt_0D of 5e-3 or 1e-3 ms, the largest
// step 1 ms. The time per iteration is that of one cell alone, not of a
// full batch (build/bin/cell_kernel_benchmark has those).
#include <myocem/cell/cell_model.h>
#include <myocem/cell/reference_integrator.h>
#include <myocem/cell/stimulus.h>
#include <myocem/cell/time_integrator.h>
#include <myocem/fibers/multirate_cells.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

using namespace myocem;

namespace
{
  constexpr double end_ms = 60, sample_ms = 1, pulse_ms = 0.5, amplitude = 150;

  const cell::CellModel &model()
  {
    static const cell::CellModel m("shorten_2007_fast");
    return m;
  }

  struct Samples
  {
    std::vector<double> a2, ca, vm;
    void                add(const std::vector<double> &y)
    {
      a2.push_back(y[model().state_index("A2")]);
      ca.push_back(y[model().state_index("Ca1")]);
      vm.push_back(y[model().state_index("Vm")]);
    }
  };

  std::vector<double> state_of(const cell::CellBatch &b)
  {
    std::vector<double> y(model().n_states());
    for (unsigned k = 0; k < y.size(); ++k)
      y[k] = b.state(k, 0);
    return y;
  }

  const Samples &reference()
  {
    static const Samples s = [] {
      Samples                   r;
      cell::ReferenceIntegrator cvode(model(), 1e-10, 1e-10);
      cvode.reset(model().initial_state(), 0);
      std::vector<double> inputs(model().n_inputs(), 0.0);
      inputs[0] = amplitude;
      cvode.advance(pulse_ms, inputs);
      inputs[0] = 0;
      for (double t = sample_ms; t <= end_ms + 1e-9; t += sample_ms)
        {
          cvode.advance(t, inputs);
          r.add(cvode.state());
        }
      return r;
    }();
    return s;
  }

  void report(benchmark::State &state, const Samples &s, const double steps)
  {
    const Samples &r       = reference();
    const auto     largest = [](const std::vector<double> &v) {
      double m = 0;
      for (double x : v)
        m = std::max(m, std::fabs(x));
      return m;
    };
    const auto difference = [](const std::vector<double> &a, const std::vector<double> &b) {
      double m = 0;
      for (std::size_t i = 0; i < a.size(); ++i)
        m = std::max(m, std::fabs(a[i] - b[i]));
      return m;
    };
    state.counters["steps_per_ms"] = steps / end_ms;
    state.counters["a2_error"]     = difference(s.a2, r.a2) / largest(r.a2);
    state.counters["ca_error"]     = difference(s.ca, r.ca) / largest(r.ca);
    state.counters["vm_error"]     = difference(s.vm, r.vm);
  }

  /// Fixed semi-implicit steps of range(0) ns.
  void BM_FixedSteps(benchmark::State &state)
  {
    const double          dt = state.range(0) * 1e-6; // ms
    cell::TimeIntegrator  integrator(model(), cell::TimeIntegrator::Scheme::semi_implicit, 1);
    const cell::Stimulus  pulse = cell::Stimulus::from_times(amplitude, pulse_ms, {0.0});
    Samples               s;
    double                steps = 0;
    for (auto _ : state)
      {
        cell::CellBatch cell(1, model().n_states(), model().n_inputs());
        cell.set_all(model().initial_state());
        s     = Samples();
        steps = 0;
        const long per_sample = std::lround(sample_ms / dt);
        for (long k = 0; k < std::lround(end_ms / dt); ++k)
          {
            cell.input(0, 0) = pulse.current((k + 0.5) * dt);
            integrator.step(cell, k * dt, dt);
            ++steps;
            if ((k + 1) % per_sample == 0)
              s.add(state_of(cell));
          }
      }
    report(state, s, steps);
  }

  /// Adaptive steps at the relative tolerance 10^(-range(0)/2), fine
  /// steps of range(1) ns.
  void BM_AdaptiveSteps(benchmark::State &state)
  {
    fibers::MultirateCells::Parameters p;
    p.tolerance          = std::pow(10.0, -0.5 * state.range(0));
    const double         tau   = 5e-3, dt_0d = state.range(1) * 1e-6;
    const cell::Stimulus pulse = cell::Stimulus::from_times(amplitude, pulse_ms, {0.0});
    Samples              s;
    double               steps = 0;
    for (auto _ : state)
      {
        // Not timed: the constructor's reference twitch for the error scales.
        state.PauseTiming();
        fibers::MultirateCells cells(model(), p, 1);
        cells.add_fiber(1, {0});
        state.ResumeTiming();
        cell::CellBatch cell(1, model().n_states(), model().n_inputs());
        cell.set_all(model().initial_state());
        s                     = Samples();
        const long per_sample = std::lround(sample_ms / tau);
        for (long k = 0; k < std::lround(end_ms / tau); ++k)
          {
            cells.advance(0, cell, k * tau, tau, dt_0d, pulse);
            if ((k + 1) % per_sample == 0)
              {
                cells.synchronize(0, cell, (k + 1) * tau, dt_0d);
                s.add(state_of(cell));
              }
          }
        steps = double(cells.cell_steps());
      }
    report(state, s, steps);
  }
} // namespace

BENCHMARK(BM_FixedSteps)->Arg(1000)->Arg(2000)->Arg(5000)->Arg(10000)->Arg(20000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AdaptiveSteps)
  ->ArgsProduct({benchmark::CreateDenseRange(4, 10, 1), {5000, 1000}})
  ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
