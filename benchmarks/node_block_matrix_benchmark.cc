// The sparse products of the iterative solver with K: Epetra's double rows
// against mechanics::NodeBlockMatrix's 3 x 3 blocks in floats (the geometric
// multigrid V-cycle's) and doubles (GMRES's), and the blocks' set-up, on the
// matrix of linear elasticity (Q2 vector element) of the 12 x 2 x 2 cm
// cuboid, the sparsity of the tangent's displacement block.
//
//   build/bin/node_block_matrix_benchmark
//   mpirun -np 2 build/bin/node_block_matrix_benchmark
//
// Argument: cells along x (24: 12 k u dofs, 48: 84 k, 96: 640 k; the y and
// z counts a sixth).
#include <myocem/mechanics/node_block_matrix.h>

#include <deal.II/base/quadrature_lib.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/lac/trilinos_sparsity_pattern.h>

#include <benchmark/benchmark.h>

#include "mpi_benchmark_main.h"

using namespace dealii;

namespace
{
  /// The cuboid's elasticity matrix (mu = 1, lambda = 10) and vectors of
  /// its rows.
  struct Elasticity
  {
    parallel::distributed::Triangulation<3> mesh{MPI_COMM_WORLD};
    FESystem<3>                             fe{FE_Q<3>(2), 3};
    DoFHandler<3>                           dofs;
    TrilinosWrappers::SparseMatrix          K;
    TrilinosWrappers::MPI::Vector           x, y;

    explicit Elasticity(const unsigned cells_x)
    {
      const unsigned across = std::max(1u, cells_x / 6);
      GridGenerator::subdivided_hyper_rectangle(mesh, {cells_x, across, across}, Point<3>(), Point<3>(12, 2, 2));
      dofs.reinit(mesh);
      dofs.distribute_dofs(fe);
      const IndexSet owned = dofs.locally_owned_dofs();
      IndexSet       relevant;
      DoFTools::extract_locally_relevant_dofs(dofs, relevant);
      TrilinosWrappers::SparsityPattern pattern(owned, owned, relevant, MPI_COMM_WORLD);
      DoFTools::make_sparsity_pattern(dofs, pattern);
      pattern.compress();
      K.reinit(pattern);
      const QGauss<3>                      quadrature(3);
      FEValues<3>                          values(fe, quadrature, update_gradients | update_JxW_values);
      const unsigned                       n = fe.n_dofs_per_cell();
      FullMatrix<double>                   local(n, n);
      std::vector<types::global_dof_index> indices(n);
      for (const auto &cell : dofs.active_cell_iterators())
        if (cell->is_locally_owned())
          {
            values.reinit(cell);
            local = 0;
            for (unsigned q = 0; q < quadrature.size(); ++q)
              for (unsigned i = 0; i < n; ++i)
                for (unsigned j = 0; j < n; ++j)
                  {
                    const unsigned ci = fe.system_to_component_index(i).first;
                    const unsigned cj = fe.system_to_component_index(j).first;
                    const auto    &gi = values.shape_grad(i, q), &gj = values.shape_grad(j, q);
                    local(i, j) += ((ci == cj ? gi * gj : 0.0) + 10.0 * gi[ci] * gj[cj]) * values.JxW(q);
                  }
            cell->get_dof_indices(indices);
            K.add(indices, local);
          }
      K.compress(VectorOperation::add);
      x.reinit(owned, MPI_COMM_WORLD);
      y.reinit(owned, MPI_COMM_WORLD);
      for (const auto i : owned)
        x(i) = 1.0 + 1e-3 * double(i % 101);
      x.compress(VectorOperation::insert);
    }
  };

  void BM_EpetraProduct(benchmark::State &state)
  {
    Elasticity e(state.range(0));
    for (auto _ : state)
      e.K.vmult(e.y, e.x);
    state.counters["entries"] = double(e.K.n_nonzero_elements());
  }

  /// The copy's product: in floats (the V-cycle's) or doubles (GMRES's
  /// product with K).
  template <typename Number>
  void BM_NodeBlockProduct(benchmark::State &state)
  {
    Elasticity                                 e(state.range(0));
    myocem::mechanics::NodeBlockMatrix<Number> blocks;
    if (!blocks.initialize(e.K, MPI_COMM_WORLD))
      {
        state.SkipWithError("the rows are not in whole triples");
        return;
      }
    for (auto _ : state)
      blocks.vmult(e.y, e.x);
    state.counters["fill_ratio"]      = blocks.fill_ratio();
    state.counters["symmetric"]       = blocks.symmetric();
    state.counters["bytes_per_entry"] = blocks.stored_bytes() / double(e.K.n_nonzero_elements());
  }

  /// A copy's set-up (at every renewal of the tangent), in floats (the
  /// V-cycle's) or doubles (GMRES's product with K).
  template <typename Number>
  void BM_NodeBlockInitialize(benchmark::State &state)
  {
    Elasticity                                 e(state.range(0));
    myocem::mechanics::NodeBlockMatrix<Number> blocks;
    for (auto _ : state)
      blocks.initialize(e.K, MPI_COMM_WORLD);
    state.counters["symmetric"] = blocks.symmetric();
  }
} // namespace

BENCHMARK_TEMPLATE(BM_NodeBlockInitialize, float)->Arg(24)->Arg(48)->Iterations(5)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_NodeBlockInitialize, double)->Arg(24)->Arg(48)->Iterations(5)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EpetraProduct)->Arg(24)->Arg(48)->Iterations(200)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_NodeBlockProduct, float)->Arg(24)->Arg(48)->Iterations(200)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_NodeBlockProduct, double)->Arg(24)->Arg(48)->Iterations(200)->Unit(benchmark::kMillisecond);

int main(int argc, char **argv)
{
  return myocem::benchmarks::run_on_all_ranks(argc, argv);
}
