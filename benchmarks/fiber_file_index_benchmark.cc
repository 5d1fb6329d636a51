// Building the index of a fiber file (fibers::FileFiberCatalog): n x n box
// fibers of the 12 x 2 x 2 cm strong-scaling cuboid at 500 um (241 nodes
// each), written once by rank 0, then indexed by all ranks together. Each
// rank reads and parses its share of the file's bytes, so that the time
// falls with the rank count. A rank keeps the records of its block of the
// fibers (below 1 B per node of the block), and after localize() to its
// slab of the cuboid those of the fibers through the slab: both fall with
// the rank count, as the muscle's share of a rank does.
//
//   build/bin/fiber_file_index_benchmark
//   mpirun -np 2 build/bin/fiber_file_index_benchmark
//
// BM_FileCatalogIndex/n/shared: shared 1, the ranks share the reading;
// shared 0, every rank reads the whole file alone (the former way).
#include <myocem/fibers/fiber_catalog.h>

#include <deal.II/base/mpi.h>

#include <benchmark/benchmark.h>

#include "mpi_benchmark_main.h"
#include "strong_scaling_cuboid.h"

#include <cstdio>
#include <string>

using namespace myocem;

namespace
{
  std::string write_cuboid_fibers(const unsigned per_direction)
  {
    const std::string path = "fiber_file_index_benchmark_" + std::to_string(per_direction) + ".txt";
    if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
      {
        fibers::write_fiber_file(path, fibers::make_box_fibers(benchmarks::strong_scaling_cuboid(per_direction)),
                                 "fiber_file_index_benchmark");
      }
    MPI_Barrier(MPI_COMM_WORLD);
    return path;
  }

  void BM_FileCatalogIndex(benchmark::State &state)
  {
    const std::string path   = write_cuboid_fibers(state.range(0));
    const MPI_Comm    comm   = state.range(1) ? MPI_COMM_WORLD : MPI_COMM_SELF;
    std::size_t       nodes  = 0, bytes = 0, localized = 0, known = 0;
    for (auto _ : state)
      {
        MPI_Barrier(MPI_COMM_WORLD);
        const fibers::FileFiberCatalog catalog(path, comm);
        nodes = catalog.n_nodes();
        bytes = catalog.memory_consumption();
        MPI_Barrier(MPI_COMM_WORLD); // the slowest rank's time
        state.PauseTiming();
        // What a rank then knows of a slab of the cuboid in y, its share,
        // before it asks for a fiber (no cached nodes).
        const unsigned rank = dealii::Utilities::MPI::this_mpi_process(comm);
        const unsigned P    = dealii::Utilities::MPI::n_mpi_processes(comm);
        const auto     whole    = catalog.bounding_box();
        const auto    &[lo, hi] = whole.get_boundary_points();
        dealii::Point<3> a = lo, b = hi;
        a[1]                   = lo[1] + (hi[1] - lo[1]) * rank / P;
        b[1]                   = lo[1] + (hi[1] - lo[1]) * (rank + 1) / P;
        catalog.localize({dealii::BoundingBox<3>(std::make_pair(a, b))}, {}, comm);
        localized = dealii::Utilities::MPI::max(catalog.memory_consumption(), MPI_COMM_WORLD);
        known     = dealii::Utilities::MPI::max(catalog.n_known_fibers(), MPI_COMM_WORLD);
        bytes     = dealii::Utilities::MPI::max(bytes, MPI_COMM_WORLD);
        state.ResumeTiming();
      }
    state.counters["nodes"]                = nodes;
    state.counters["index_B_per_node"]     = double(bytes) / nodes;   // the largest rank's, after reading
    state.counters["localized_B_per_node"] = double(localized) / nodes; // after localize() to its slab
    state.counters["known_fibers"]         = known;
    state.counters["ranks"]                = dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD);
    MPI_Barrier(MPI_COMM_WORLD);
    if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
      std::remove(path.c_str());
  }
} // namespace

BENCHMARK(BM_FileCatalogIndex)->Args({32, 0})->Args({32, 1})->Args({64, 0})->Args({64, 1})->Iterations(3)
  ->Unit(benchmark::kMillisecond);

int main(int argc, char **argv)
{
  return myocem::benchmarks::run_on_all_ranks(argc, argv);
}
