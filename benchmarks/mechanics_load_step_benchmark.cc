// Cost of one quasi-static load step of the 12 x 2 x 2 cm cuboid (stretch
// 1 -> 1.2 in one step, Newton to 1e-10) with deal.II's TimerOutput
// breakdown: assembly of tangent and residuals, factorization, solves.
//
//   build/bin/mechanics_load_step_benchmark [--benchmark_filter=...]
//
// Mesh 24 x 4 x 4 (12.5 k dofs). (48 x 8 x 8, 88 k dofs, takes minutes with
// the direct solver: add ->Arg(48) to measure it.)
#include <myocem/mechanics/material.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include <deal.II/base/timer.h>

#include <benchmark/benchmark.h>

#include <iostream>

using namespace myocem::mechanics;

namespace
{
  void BM_LoadStep(benchmark::State &state)
  {
    const TransverselyIsotropicMuscle material;
    QuasiStaticSolver::Parameters     p;
    p.length  = 12;
    p.cells_x = state.range(0);
    p.cells_y = p.cells_z = state.range(0) / 6;
    for (auto _ : state)
      {
        state.PauseTiming();
        QuasiStaticSolver   solver(material, p);
        dealii::TimerOutput timer(std::cout, dealii::TimerOutput::summary, dealii::TimerOutput::wall_times);
        solver.set_timer(&timer);
        state.ResumeTiming();
        state.counters["newton_iterations"] = solver.solve_stretch(1.2);
        state.counters["dofs"]              = solver.n_dofs();
      }
  }
} // namespace

BENCHMARK(BM_LoadStep)->Arg(24)->Iterations(1)->Unit(benchmark::kSecond);

BENCHMARK_MAIN();
