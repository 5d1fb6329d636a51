// Placing the seeds of a Laplace potential's fibers over the ranks
// (fibers::place_section_seeds): n seeds in a disc section sampled with 50
// lattice points per seed, 50 Lloyd iterations (the default).
//
//   build/bin/section_seeds_benchmark
//   mpirun -np 2 build/bin/section_seeds_benchmark
//
// BM_SectionSeeds/n/spread: spread 1, the samples dealt out in stripes
// across the section, as the cells of the ranks would hold them; spread 0,
// all samples on rank 0 (where rank 0 gathered them until session 35).
// Counters: the most samples and the most seeds received by a rank, and
// the largest rank's peak memory (VmHWM, over the whole process: run one
// case per process with --benchmark_filter to read it for that case).
#include <myocem/fibers/section_seeds.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/utilities.h>

#include <benchmark/benchmark.h>

#include "mpi_benchmark_main.h"

#include <cmath>

using namespace myocem;

namespace
{
  void BM_SectionSeeds(benchmark::State &state)
  {
    const std::size_t n      = state.range(0);
    const bool        spread = state.range(1) != 0;
    const MPI_Comm    comm   = MPI_COMM_WORLD;
    const unsigned    rank   = dealii::Utilities::MPI::this_mpi_process(comm);
    const unsigned    ranks  = dealii::Utilities::MPI::n_mpi_processes(comm);
    // A disc of 50 n lattice points: radius sqrt(50 n / π) spacings.
    const long long                       R = std::llround(std::sqrt(50.0 * n / M_PI));
    std::vector<std::array<long long, 2>> mine;
    for (long long i = -R; i <= R; ++i)
      {
        const unsigned owner = spread ? unsigned((i + R) * ranks / (2 * R + 1)) : 0;
        if (owner != rank)
          continue;
        for (long long j = -R; j <= R; ++j)
          if (i * i + j * j <= R * R)
            mine.push_back({{i, j}});
      }
    fibers::SectionSeeds placed;
    for (auto _ : state)
      {
        MPI_Barrier(comm);
        placed = fibers::place_section_seeds(mine, n, 50, comm);
        MPI_Barrier(comm); // the slowest rank's time
      }
    state.counters["seeds"]                  = n;
    state.counters["ranks"]                  = ranks;
    state.counters["samples"]                = placed.samples;
    state.counters["max_rank_samples"]       = dealii::Utilities::MPI::max(double(mine.size()), comm);
    state.counters["max_rank_seeds_received"] = dealii::Utilities::MPI::max(double(placed.max_seeds_received), comm);
    dealii::Utilities::System::MemoryStats memory;
    dealii::Utilities::System::get_memory_stats(memory);
    state.counters["max_rank_peak_MB"]       = dealii::Utilities::MPI::max(memory.VmHWM / 1024.0, comm);
    state.counters["area_variation"]         = placed.area_variation;
    state.counters["covering_radius"]        = placed.covering_radius / placed.mean_spacing;
  }
} // namespace

BENCHMARK(BM_SectionSeeds)
  ->Args({10000, 1})
  ->Args({10000, 0})
  ->Args({100000, 1})
  ->Args({100000, 0})
  ->Unit(benchmark::kMillisecond)
  ->Iterations(1);

int main(int argc, char **argv)
{
  return myocem::benchmarks::run_on_all_ranks(argc, argv);
}
