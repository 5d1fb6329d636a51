// Cost of quasi-static load steps of the 12 x 2 x 2 cm cuboid, with deal.II's
// TimerOutput breakdown (assembly of tangent and residuals, factorization or
// preconditioner setup, solves):
//  - Prestretch: 1 -> 1.2 in one load step (Newton to 1e-10), a cold start;
//  - TwitchStep: from the prestretched state, the load steps of a twitch's
//    active-stress field (gamma rising as a wave along the fibers, 1 ms of
//    it per step), the factorization kept across steps while it still
//    reduces the residual tenfold.
//
//   build/bin/mechanics_load_step_benchmark
//   mpirun -np 2 build/bin/mechanics_load_step_benchmark
//
//  - PeakActivation: from the prestretched state to gamma = 1 at the centre.
//
// Arguments: cells along x (24: 12.5 k dofs, 48: 88 k dofs, 72: 284 k dofs,
// 78: 359 k dofs, 96: 660 k dofs, all with the Q1 pressure; with P1DISC=1
// 48 gives 96.4 k, 72 313 k;
// the y and z counts are a sixth), linear solver (0 direct, 1 iterative).
// The counter linear_iterations_per_solve is the GMRES iterations per
// Newton iteration (0: direct).
#include <myocem/mechanics/material.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/timer.h>

#include <benchmark/benchmark.h>

#include "mpi_benchmark_main.h"

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

using namespace myocem::mechanics;

namespace
{
  double environment_number(const char *name, const double otherwise)
  {
    const char *value = std::getenv(name);
    return value ? std::atof(value) : otherwise;
  }

  QuasiStaticSolver::Parameters cuboid(const benchmark::State &state)
  {
    QuasiStaticSolver::Parameters p;
    p.length        = 12;
    p.cells_x       = state.range(0);
    p.cells_y       = p.cells_z = state.range(0) / 6;
    p.linear_solver = state.range(1) ? QuasiStaticSolver::LinearSolver::iterative : QuasiStaticSolver::LinearSolver::direct;
    p.refactorization_threshold = environment_number("REFACTORIZATION_THRESHOLD", p.refactorization_threshold);
    // EXACT_DISPLACEMENT_BLOCK=1: the iterative solver's K^-1 by MUMPS (its
    // GMRES iterations are then those of the Schur complement alone).
    p.exact_displacement_block = environment_number("EXACT_DISPLACEMENT_BLOCK", p.exact_displacement_block) != 0;
    // REUSE=0: a new tangent and preconditioner at every Newton iteration;
    // ADAPTIVE=0: every GMRES solve to the linear tolerance (1e-8).
    p.reuse_factorization       = environment_number("REUSE", p.reuse_factorization) != 0;
    p.adaptive_linear_tolerance = environment_number("ADAPTIVE", p.adaptive_linear_tolerance) != 0;
    p.largest_linear_tolerance  = environment_number("LARGEST_LINEAR_TOLERANCE", p.largest_linear_tolerance);
    // SCHUR=mass: the lumped pressure mass over mu for the Schur complement
    // (default: the least-squares commutator).
    // MG=geometric: geometric multigrid on K instead of the AMG V-cycle, the
    // box being 6 x 1 x 1 cells refined as a whole (cells along x = 6 * 2^n:
    // 24, 48, 96), so that it has the levels. MG_COARSE=n: n x n/6 x n/6
    // coarse cells instead (n a multiple of 6; 18 gives 72 along x after two
    // refinements, a size between 48 and 96 that MUMPS can still factorize).
    // Other cell counts are refused (so select the sizes with
    // --benchmark_filter: 78 has no levels).
    if (const char *mg = std::getenv("MG"))
      if (std::string(mg) == "geometric")
        {
          const unsigned coarse = unsigned(environment_number("MG_COARSE", 6));
          if (coarse % 6 != 0)
            throw std::runtime_error("MG_COARSE must be a multiple of 6");
          p.displacement_preconditioner = QuasiStaticSolver::DisplacementPreconditioner::geometric_multigrid;
          p.cells_x = coarse;
          p.cells_y = p.cells_z = coarse / 6;
          p.box_refinements     = 0;
          unsigned cells        = coarse;
          for (; cells < unsigned(state.range(0)); cells *= 2)
            ++p.box_refinements;
          if (cells != unsigned(state.range(0)))
            throw std::runtime_error("MG: the cells along x must be MG_COARSE times a power of 2");
        }
    // MG_DOUBLE=1: geometric multigrid's smoothing with the double
    // matrices instead of their float blocks.
    p.single_precision_smoothing = environment_number("MG_DOUBLE", 0) == 0;
    // C_CYCLES=n: the least-squares commutator's V-cycles on B D^-1 B^T
    // (default 1); EXACT_C=1: that matrix solved exactly (a diagnostic).
    p.commutator_cycles = unsigned(environment_number("C_CYCLES", p.commutator_cycles));
    p.exact_commutator_poisson = environment_number("EXACT_C", p.exact_commutator_poisson) != 0;
    // CUBE=1: a 2 cm cube of cells_x / 6 cells per edge instead of the
    // cuboid (the same gamma profile, centred at x = 6 cm: 0 to 1/3 of its
    // peak across the cube).
    if (environment_number("CUBE", 0) != 0)
      {
        p.length  = 2;
        p.cells_x = p.cells_y;
      }
    // P1DISC=1: the discontinuous P1 pressure (Q2-P1disc) instead of Q1.
    p.discontinuous_pressure = environment_number("P1DISC", p.discontinuous_pressure) != 0;
    if (const char *schur = std::getenv("SCHUR"))
      if (std::string(schur) == "mass")
        p.schur_approximation = QuasiStaticSolver::SchurApproximation::pressure_mass;
    // PRESSURE_WEIGHT=w: GMRES's weight of the pressure rows (default: the
    // solver's for the Schur complement approximation in use).
    p.pressure_residual_weight = environment_number("PRESSURE_WEIGHT", p.pressure_residual_weight);
    return p;
  }

  /// LOG=1: Newton's residuals (and GMRES counts) of every load step of
  /// TwitchStep and PeakActivation, from rank 0.
  std::ostream *newton_log()
  {
    return environment_number("LOG", 0) != 0 && dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0
             ? &std::cout
             : nullptr;
  }

  /// gamma of a twitch travelling from the centre (6 cm) to both ends at
  /// 0.2 cm/ms, rising over 15 ms behind the front (shape only, not physiology).
  double twitch_gamma(const dealii::Point<3> &x, const double t)
  {
    const double behind = t - std::fabs(x[0] - 6.0) / 0.2;
    return behind <= 0 ? 0.0 : 0.3 * (1 - std::exp(-behind / 15.0));
  }

  void report(dealii::TimerOutput &timer, benchmark::State &state, const QuasiStaticSolver &solver)
  {
    std::ostringstream out;
    for (const auto &[section, seconds] : timer.get_summary_data(dealii::TimerOutput::total_wall_time))
      state.counters[section + " s"] = seconds;
    state.counters["dofs"]           = solver.n_dofs();
    state.counters["factorizations"] = solver.n_factorizations();
    state.counters["linear_iterations_per_solve"] =
      solver.n_linear_solves() > 0 ? double(solver.n_linear_iterations()) / solver.n_linear_solves() : 0.0;
  }

  void BM_Prestretch(benchmark::State &state)
  {
    const TransverselyIsotropicMuscle material;
    for (auto _ : state)
      {
        state.PauseTiming();
        QuasiStaticSolver   solver(material, cuboid(state));
        dealii::TimerOutput timer(MPI_COMM_WORLD, std::cout, dealii::TimerOutput::never,
                                  dealii::TimerOutput::wall_times);
        solver.set_timer(&timer);
        state.ResumeTiming();
        state.counters["newton_iterations"] = solver.solve_stretch(1.2);
        report(timer, state, solver);
      }
  }

  void BM_TwitchStep(benchmark::State &state)
  {
    const TransverselyIsotropicMuscle material;
    QuasiStaticSolver                 solver(material, cuboid(state));
    solver.solve_stretch(1.2);
    dealii::TimerOutput timer(MPI_COMM_WORLD, std::cout, dealii::TimerOutput::never, dealii::TimerOutput::wall_times);
    solver.set_timer(&timer);
    // EXTRAPOLATE=1: Newton starts each step from the last two solutions
    // extrapolated linearly in time, as the muscle study does by default
    // (`Mechanics predictor = extrapolation`); otherwise from the last one.
    const bool extrapolate = environment_number("EXTRAPOLATE", 0) != 0;
    std::optional<dealii::TrilinosWrappers::MPI::Vector> previous;
    double   t          = 5;
    unsigned iterations = 0, steps = 0;
    for (auto _ : state)
      {
        t += 1;
        solver.set_active_stress([t](const dealii::Point<3> &x) { return twitch_gamma(x, t); });
        if (!extrapolate)
          iterations += solver.solve_stretch(1.2, newton_log());
        else
          {
            const dealii::TrilinosWrappers::MPI::Vector at_t = solver.owned_solution();
            if (previous)
              solver.extrapolate(*previous, 1.0); // steps of 1 ms
            iterations += solver.solve_end_displacement(0.2 * solver.specimen_length(), newton_log(), !previous);
            previous = at_t;
          }
        ++steps;
      }
    state.counters["newton_iterations_per_step"] = double(iterations) / steps;
    report(timer, state, solver);
  }
  /// Peak activation: from the prestretched state, gamma rising to 1 at the
  /// centre and falling linearly to 0 at the ends (a uniform gamma keeps the
  /// homogeneous state in equilibrium: no Newton step), reached in load
  /// steps of 0.25. The centre shortens against the stretched ends; the
  /// anisotropic terms are then at their stiffest.
  /// Diagnostics (doc/scaling.md, session 23): STRETCH (the prestretch, 1.2),
  /// GAMMA_SCALE (the peak gamma, 1) and GAMMA_DROP (the fall of gamma from
  /// the centre to the ends, relative to its peak: 1).
  void BM_PeakActivation(benchmark::State &state)
  {
    const TransverselyIsotropicMuscle material;
    for (auto _ : state)
      {
        state.PauseTiming();
        QuasiStaticSolver solver(material, cuboid(state));
        const double stretch = environment_number("STRETCH", 1.2);
        solver.solve_stretch(stretch);
        dealii::TimerOutput timer(MPI_COMM_WORLD, std::cout, dealii::TimerOutput::never,
                                  dealii::TimerOutput::wall_times);
        solver.set_timer(&timer);
        const unsigned passive_solves = solver.n_linear_solves(), passive_iterations = solver.n_linear_iterations();
        state.ResumeTiming();
        unsigned iterations = 0;
        const double drop  = environment_number("GAMMA_DROP", 1.0);
        const double scale = environment_number("GAMMA_SCALE", 1.0);
        for (const double g : {0.25, 0.5, 0.75, 1.0})
          {
            const double gamma = scale * g;
            solver.set_active_stress([gamma, drop](const dealii::Point<3> &x) {
              return gamma * (1 - drop * std::fabs(x[0] - 6.0) / 6.0);
            });
            iterations += solver.solve_stretch(stretch, newton_log());
          }
        state.counters["newton_iterations"] = iterations;
        report(timer, state, solver);
        const unsigned solves = solver.n_linear_solves() - passive_solves;
        state.counters["linear_iterations_per_solve"] =
          solves > 0 ? double(solver.n_linear_iterations() - passive_iterations) / solves : 0.0;
      }
  }
} // namespace

BENCHMARK(BM_Prestretch)->Args({24, 0})->Args({24, 1})->Args({48, 0})->Args({48, 1})->Args({78, 0})->Args({78, 1})
  ->Args({96, 1})->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_TwitchStep)->Args({24, 0})->Args({24, 1})->Args({48, 0})->Args({48, 1})->Args({72, 0})->Args({72, 1})
  ->Iterations(20)->Unit(benchmark::kMillisecond);
// 24: 12.5 k dofs, 48: 88 k, 78: 359 k, 96: 660 k.
BENCHMARK(BM_PeakActivation)->Args({24, 0})->Args({24, 1})->Args({48, 0})->Args({48, 1})->Args({78, 0})->Args({78, 1})
  ->Args({96, 1})->Iterations(1)->Unit(benchmark::kSecond);

int main(int argc, char **argv)
{
  return myocem::benchmarks::run_on_all_ranks(argc, argv);
}
