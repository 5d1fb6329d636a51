#ifndef MYOCEM_BENCHMARKS_MPI_BENCHMARK_MAIN_H
#define MYOCEM_BENCHMARKS_MPI_BENCHMARK_MAIN_H

// main() of a benchmark of collective (MPI) code: every rank runs the same
// benchmarks with fixed iteration counts, rank 0 reports.
#include <deal.II/base/mpi.h>

#include <benchmark/benchmark.h>

namespace myocem::benchmarks
{
  class SilentReporter : public benchmark::BenchmarkReporter
  {
  public:
    bool ReportContext(const Context &) override { return true; }
    void ReportRuns(const std::vector<Run> &) override {}
  };

  inline int run_on_all_ranks(int argc, char **argv)
  {
    dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
    benchmark::Initialize(&argc, argv);
    if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
      benchmark::RunSpecifiedBenchmarks();
    else
      {
        SilentReporter silent;
        benchmark::RunSpecifiedBenchmarks(&silent);
      }
    return 0;
  }
} // namespace myocem::benchmarks

#endif
