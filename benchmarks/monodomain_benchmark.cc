// Cost of a monodomain splitting step on one fiber against the cell
// integration alone: the difference is the diffusion solve and the splitting
// overhead, which must stay below 15 % of the step.
//
//   build/bin/monodomain_benchmark
#include <myocem/cell/time_integrator.h>
#include <myocem/fibers/monodomain.h>

#include <benchmark/benchmark.h>

using namespace myocem;

namespace
{
  fibers::MonodomainSolver::Parameters parameters()
  {
    fibers::MonodomainSolver::Parameters p; // Strang, dt 2e-3 ms, 0D 1e-3 (two substeps), 1D 2e-3
    return p;
  }

  std::vector<fibers::Fiber> fiber(const std::size_t nodes)
  {
    fibers::BoxFibers box;
    box.length = 12;
    box.ds     = 12.0 / (nodes - 1);
    return fibers::make_box_fibers(box);
  }

  void BM_FiberSplittingStep(benchmark::State &state)
  {
    const cell::CellModel    model("shorten_2007_fast");
    fibers::MonodomainSolver solver(model, fiber(state.range(0)), parameters());
    solver.set_stimulus(cell::Stimulus::from_times(150, 0.5, {0.0}));
    double t = 0;
    for (auto _ : state)
      {
        solver.step(t);
        t += parameters().dt_splitting;
      }
    state.counters["ns_per_node_step"] = benchmark::Counter(
      state.iterations() * state.range(0) * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  }

  // The 0D part of the same step alone: two semi-implicit steps of 1e-3 ms.
  void BM_FiberCellsOnly(benchmark::State &state)
  {
    const cell::CellModel model("shorten_2007_fast");
    const std::size_t     n = state.range(0);
    cell::CellBatch       batch(n, model.n_states(), model.n_inputs());
    batch.set_all(model.initial_state());
    cell::TimeIntegrator integrator(model, parameters().scheme, n);
    double               t = 0;
    for (auto _ : state)
      {
        integrator.step(batch, t, 1e-3);
        integrator.step(batch, t + 1e-3, 1e-3);
        t += 2e-3;
      }
    state.counters["ns_per_node_step"] = benchmark::Counter(
      state.iterations() * n * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  }
} // namespace

BENCHMARK(BM_FiberSplittingStep)->Arg(1201)->Arg(4801);
BENCHMARK(BM_FiberCellsOnly)->Arg(1201)->Arg(4801);

BENCHMARK_MAIN();
