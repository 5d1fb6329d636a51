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
// Arguments: fibers per direction (2: 4 fibers, 4: 16 as in the paper's
// runs, 8: 64 on the same 3D mesh, for the cost and memory per fiber node),
// node spacing in um. Run one size per process
// (--benchmark_filter=BM_CoupledStep/8/100) for its own peak memory. Each iteration is one mechanics step of 1 ms
// during the rise of the twitch (from 5 ms on).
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

using namespace myocem;

namespace
{

  void BM_CoupledStep(benchmark::State &state)
  {
    const MPI_Comm                          comm = MPI_COMM_WORLD;
    const mechanics::TransverselyIsotropicMuscle material;
    mechanics::QuasiStaticSolver::Parameters geometry;
    geometry.length  = 12;
    geometry.cells_x = 24;
    geometry.cells_y = geometry.cells_z = 4;
    mechanics::QuasiStaticSolver solver(material, geometry, comm);
    for (int k = 1; k <= 4; ++k)
      solver.solve_stretch(1 + 0.05 * k);

    fibers::FiberParameters fp;
    fp.box.n_y = fp.box.n_z = state.range(0);
    fp.box.ds               = state.range(1) * 1e-4; // um -> cm
    fp.probes               = {0.6667, 0.8333};
    // The fiber time steps of the fig10 studies (doc/coupling.md).
    fp.monodomain.dt_splitting = 1e-2;
    fp.monodomain.dt_0d        = 5e-3;
    fp.monodomain.dt_1d        = 1e-2;
    const cell::Stimulus stimulus = cell::Stimulus::from_times(150, 0.5, {0.0});
    cell::CellModel      fast("shorten_2007_fast_heidlauf2014"), slow("shorten_2007_slow_heidlauf2014");
    for (cell::CellModel *m : {&fast, &slow})
      cell::apply_calibration(*m, cell::calibrate_active_stress(*m, fp.monodomain.scheme, fp.monodomain.dt_0d, 100,
                                                                400, 150, 0.5));
    coupling::CoupledMuscle::Parameters cp;
    coupling::CoupledMuscle muscle(solver, fibers::make_box_fibers(fp.box), fast, slow, fp, stimulus, cp, comm);
    muscle.initialize();
    double t = 0;
    for (; t < 5; t += 1)
      muscle.step(t, 0.2 * 12, nullptr);
    dealii::TimerOutput timer(comm, std::cout, dealii::TimerOutput::never, dealii::TimerOutput::wall_times);
    solver.set_timer(&timer);
    muscle.set_timer(&timer);
    const auto [cells_before, diffusion_before] = muscle.fiber_seconds();
    for (auto _ : state)
      {
        muscle.step(t, 0.2 * 12, nullptr);
        t += 1;
      }
    for (const auto &[section, seconds] : timer.get_summary_data(dealii::TimerOutput::total_wall_time))
      state.counters[section + " s/ms"] = seconds / state.iterations();
    // The fibers' section split by the fiber solvers' own clocks.
    const auto [cells_after, diffusion_after] = muscle.fiber_seconds();
    state.counters["  of which cell models s/ms"]   = (cells_after - cells_before) / state.iterations();
    state.counters["  of which 1D diffusion s/ms"] = (diffusion_after - diffusion_before) / state.iterations();
    const auto memory = dealii::Utilities::System::get_memory_stats;
    dealii::Utilities::System::MemoryStats stats;
    memory(stats);
    state.counters["peak_RSS_MB (rank 0)"] = stats.VmHWM / 1024.0;
    // Resident now, after the steps (the peak may come from the set-up).
    state.counters["RSS_MB after the steps (rank 0)"] = stats.VmRSS / 1024.0;
    const double nodes = double(fp.box.n_y * fp.box.n_z) * (std::lround(12.0 / fp.box.ds) + 1);
    state.counters["fiber_nodes"] = nodes;
    // Cell-milliseconds per core-second of the cell models alone and of
    // the whole fiber part (0D + 1D), over all ranks' cores.
    const double ranks  = dealii::Utilities::MPI::n_mpi_processes(comm);
    const double ms     = state.iterations();
    state.counters["cell-ms per core-s (cell models)"] = nodes * ms / (ranks * (cells_after - cells_before));
    state.counters["dofs_3d"]              = solver.n_dofs();
  }
} // namespace

BENCHMARK(BM_CoupledStep)->Args({2, 250})->Args({4, 100})->Args({8, 100})->Iterations(10)->Unit(benchmark::kMillisecond);

int main(int argc, char **argv)
{
  return myocem::benchmarks::run_on_all_ranks(argc, argv);
}
