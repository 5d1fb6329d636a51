// Where the time of the coupled model goes per simulated millisecond: the
// 12 x 2 x 2 cm cuboid of the fig10 twitches (prestretched to 1.2, fixed
// ends, a single twitch at the fibers' centres), deal.II TimerOutput
// sections (fibers 0D + 1D, split by the fiber solvers' clocks into the
// cell models and the 1D diffusion; homogenization, 3D assembly, factorization,
// solves, transfer of the kinematics) and the peak resident memory.
//
//   build/bin/coupled_muscle_benchmark
//   mpirun -np 2 build/bin/coupled_muscle_benchmark
//
// BM_CoupledStep: arguments fibers per direction (2: 4 fibers, 4: 16 as in
// the paper's runs, 8: 64 on the same 3D mesh, for the cost and memory per
// fiber node), node spacing in um, 0D step control (0 fixed, 1 adaptive at
// the tolerance 3e-4, both at splitting 1e-2 / 0D 5e-3 ms; 2 adaptive at
// today's fig10 steps 5e-3 / 2.5e-3 ms and the default tolerance 1e-4). Run one size per process
// (--benchmark_filter=BM_CoupledStep/8/100/0) for its own peak memory. Each
// iteration is one mechanics step of 1 ms during the rise of the twitch
// (from 5 ms on).
// BM_CoupledTwitch: the whole 200 ms SPA twitch of fig10 (4 x 4 fibers,
// 100 um), argument the 0D step control: one iteration, for the
// cell-ms per core-second over a twitch (a minute or more per run).
#include <myocem/cell/active_stress_calibration.h>
#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/coupling/coupled_muscle.h>
#include <myocem/fibers/fiber_parameters.h>
#include <myocem/mechanics/material.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/timer.h>
#include <deal.II/base/utilities.h>

#include <benchmark/benchmark.h>

#include "mpi_benchmark_main.h"

#include <cmath>
#include <iostream>
#include <memory>

using namespace myocem;

namespace
{

  struct Setup
  {
    const mechanics::TransverselyIsotropicMuscle  material;
    std::unique_ptr<mechanics::QuasiStaticSolver> solver;
    fibers::FiberParameters                       fp;
    std::unique_ptr<cell::CellModel>              fast, slow;
    std::unique_ptr<coupling::CoupledMuscle>      muscle;
    double                                        time_simulated = 0; ///< ms since the start, for the step counts
  };

  /// The prestretched cuboid with @p per_direction^2 fibers at @p ds_um.
  void set_up(Setup &s, const long per_direction, const long ds_um, const long control, const MPI_Comm comm)
  {
    mechanics::QuasiStaticSolver::Parameters geometry;
    geometry.length  = 12;
    geometry.cells_x = 24;
    geometry.cells_y = geometry.cells_z = 4;
    s.solver = std::make_unique<mechanics::QuasiStaticSolver>(s.material, geometry, comm);
    for (int k = 1; k <= 4; ++k)
      s.solver->solve_stretch(1 + 0.05 * k);
    s.fp.box.n_y = s.fp.box.n_z = per_direction;
    s.fp.box.ds                 = ds_um * 1e-4; // um -> cm
    s.fp.probes                 = {0.6667, 0.8333};
    // The fiber time steps of the fig10 studies until session 7
    // (doc/coupling.md); control 2: those of today's fig10 studies, with
    // the default tolerance (every key figure within 0.5 % of the
    // converged reference, doc/performance.md).
    s.fp.monodomain.dt_splitting = control == 2 ? 5e-3 : 1e-2;
    s.fp.monodomain.dt_0d        = control == 2 ? 2.5e-3 : 5e-3;
    s.fp.monodomain.dt_1d        = control == 2 ? 5e-3 : 1e-2;
    if (control > 0)
      {
        s.fp.monodomain.step_control        = fibers::MonodomainSolver::StepControl::adaptive;
        s.fp.monodomain.multirate.tolerance = control == 2 ? 1e-4 : 3e-4;
      }
    const cell::Stimulus stimulus = cell::Stimulus::from_times(150, 0.5, {0.0});
    s.fast = std::make_unique<cell::CellModel>("shorten_2007_fast_heidlauf2014");
    s.slow = std::make_unique<cell::CellModel>("shorten_2007_slow_heidlauf2014");
    for (cell::CellModel *m : {s.fast.get(), s.slow.get()})
      cell::apply_calibration(*m, cell::calibrate_active_stress(*m, s.fp.monodomain.scheme, s.fp.monodomain.dt_0d,
                                                                100, 400, 150, 0.5));
    coupling::CoupledMuscle::Parameters cp;
    s.muscle = std::make_unique<coupling::CoupledMuscle>(*s.solver, fibers::make_box_fibers(s.fp.box), *s.fast,
                                                         *s.slow, s.fp, stimulus, cp, comm);
    s.muscle->initialize();
  }

  /// The TimerOutput sections and the fiber solvers' clocks per simulated ms.
  void report(benchmark::State &state, Setup &s, const dealii::TimerOutput &timer, const double ms,
              const std::pair<double, double> &before, const MPI_Comm comm)
  {
    for (const auto &[section, seconds] : timer.get_summary_data(dealii::TimerOutput::total_wall_time))
      state.counters[section + " s/ms"] = seconds / ms;
    // The fibers' section split by the fiber solvers' own clocks.
    const auto [cells_after, diffusion_after] = s.muscle->fiber_seconds();
    state.counters["  of which cell models s/ms"]   = (cells_after - before.first) / ms;
    state.counters["  of which 1D diffusion s/ms"] = (diffusion_after - before.second) / ms;
    const auto memory = dealii::Utilities::System::get_memory_stats;
    dealii::Utilities::System::MemoryStats stats;
    memory(stats);
    state.counters["peak_RSS_MB (rank 0)"] = stats.VmHWM / 1024.0;
    // Resident now, after the steps (the peak may come from the set-up).
    state.counters["RSS_MB after the steps (rank 0)"] = stats.VmRSS / 1024.0;
    const double nodes            = double(s.muscle->n_fiber_nodes());
    state.counters["fiber_nodes"] = nodes;
    // Cell-milliseconds per core-second of the cell models alone, over all
    // ranks' cores (the slowest rank's clock).
    const double ranks                                = dealii::Utilities::MPI::n_mpi_processes(comm);
    state.counters["cell-ms per core-s (cell models)"] = nodes * ms / (ranks * (cells_after - before.first));
    state.counters["cell steps per node and ms"]       = s.muscle->cell_steps() / (nodes * s.time_simulated);
    state.counters["dofs_3d"]                          = s.solver->n_dofs();
  }

  void BM_CoupledStep(benchmark::State &state)
  {
    const MPI_Comm comm = MPI_COMM_WORLD;
    Setup          s;
    set_up(s, state.range(0), state.range(1), state.range(2), comm);
    double t = 0;
    for (; t < 5; t += 1)
      s.muscle->step(t, 0.2 * 12, nullptr);
    dealii::TimerOutput timer(comm, std::cout, dealii::TimerOutput::never, dealii::TimerOutput::wall_times);
    s.solver->set_timer(&timer);
    s.muscle->set_timer(&timer);
    const auto before = s.muscle->fiber_seconds();
    for (auto _ : state)
      {
        s.muscle->step(t, 0.2 * 12, nullptr);
        t += 1;
      }
    s.time_simulated = t;
    report(state, s, timer, state.iterations(), before, comm);
  }

  void BM_CoupledTwitch(benchmark::State &state)
  {
    const MPI_Comm comm = MPI_COMM_WORLD;
    Setup          s;
    set_up(s, 4, 100, state.range(0), comm);
    dealii::TimerOutput timer(comm, std::cout, dealii::TimerOutput::never, dealii::TimerOutput::wall_times);
    s.solver->set_timer(&timer);
    s.muscle->set_timer(&timer);
    const auto before = s.muscle->fiber_seconds();
    for (auto _ : state)
      for (double t = 0; t < 200; t += 1)
        s.muscle->step(t, 0.2 * 12, nullptr);
    s.time_simulated = 200;
    report(state, s, timer, 200, before, comm);
  }
} // namespace

BENCHMARK(BM_CoupledStep)
  ->Args({2, 250, 0})
  ->Args({4, 100, 0})
  ->Args({8, 100, 0})
  ->Args({4, 100, 1})
  ->Iterations(10)
  ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CoupledTwitch)->Arg(0)->Arg(1)->Arg(2)->Iterations(1)->Unit(benchmark::kSecond);

int main(int argc, char **argv)
{
  return myocem::benchmarks::run_on_all_ranks(argc, argv);
}
