// Private to the sources of mechanics::QuasiStaticSolver: the
// preconditioner of its iterative linear solver (quasi_static_newton.cc),
// complete where the solver's constructor and destructor are compiled.
#ifndef MYOCEM_SOURCE_MECHANICS_BLOCK_PRECONDITIONER_H
#define MYOCEM_SOURCE_MECHANICS_BLOCK_PRECONDITIONER_H

#include <deal.II/base/index_set.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>

#include <vector>

namespace myocem::mechanics
{
  using namespace dealii;

  /**
   * Block-diagonal preconditioner of the saddle-point tangent
   * [[K, B^T], [B, 0]]: one AMG V-cycle on the displacement block K (with the
   * translations as its near null space) and the inverse of the lumped
   * pressure mass matrix times μ for the Schur complement.
   */
  class BlockPreconditioner
  {
  public:
    BlockPreconditioner(const TrilinosWrappers::SparseMatrix &K, const std::vector<std::vector<bool>> &modes,
                        const IndexSet &owned_u, const IndexSet &owned_p, types::global_dof_index n_u,
                        const std::vector<double> &scaled_mass, MPI_Comm comm)
      : owned_u(owned_u)
      , owned_p(owned_p)
      , n_u(n_u)
      , scaled_mass(scaled_mass)
      , src_u(owned_u, comm)
      , dst_u(owned_u, comm)
    {
      TrilinosWrappers::PreconditionAMG::AdditionalData data;
      data.elliptic              = true;
      data.higher_order_elements = true;
      data.smoother_sweeps       = 2;
      data.aggregation_threshold = 0.02;
      data.constant_modes        = modes;
      amg.initialize(K, data);
    }

    void vmult(TrilinosWrappers::MPI::Vector &dst, const TrilinosWrappers::MPI::Vector &src) const
    {
      for (const auto i : owned_u)
        src_u(i) = src(i);
      src_u.compress(VectorOperation::insert);
      amg.vmult(dst_u, src_u);
      for (const auto i : owned_u)
        dst(i) = dst_u(i);
      std::size_t k = 0;
      for (const auto i : owned_p)
        {
          dst(n_u + i) = src(n_u + i) / scaled_mass[k];
          ++k;
        }
      dst.compress(VectorOperation::insert);
    }

  private:
    const IndexSet                        &owned_u, &owned_p;
    const types::global_dof_index          n_u;
    const std::vector<double>             &scaled_mass;
    TrilinosWrappers::PreconditionAMG      amg;
    mutable TrilinosWrappers::MPI::Vector  src_u, dst_u;
  };
} // namespace myocem::mechanics

#endif
