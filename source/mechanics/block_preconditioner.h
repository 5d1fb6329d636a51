// Private to the sources of mechanics::QuasiStaticSolver: the
// preconditioner of its iterative linear solver (quasi_static_newton.cc),
// complete where the solver's constructor and destructor are compiled.
#ifndef MYOCEM_SOURCE_MECHANICS_BLOCK_PRECONDITIONER_H
#define MYOCEM_SOURCE_MECHANICS_BLOCK_PRECONDITIONER_H

#include <deal.II/base/index_set.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_solver.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>

#include <Epetra_MultiVector.h>
#include <Teuchos_ParameterList.hpp>

#include <memory>
#include <vector>

namespace myocem::mechanics
{
  using namespace dealii;

  /**
   * Block upper-triangular preconditioner of the saddle-point tangent
   * [[K, B^T], [B, 0]] (right preconditioning of GMRES):
   *
   *   z_p = S^-1 r_p,   z_u = K^-1 (r_u - B^T z_p),
   *
   * with K^-1 one AMG V-cycle (Trilinos ML, smoothed aggregation with the
   * six rigid-body motions as its near null space) and the Schur complement
   * S = -B K^-1 B^T of the incompressible solid replaced by -M_p / μ, the
   * lumped pressure mass matrix over the shear modulus (spectrally
   * equivalent to it for an isotropic incompressible solid, Elman, Silvester
   * & Wathen). With exact blocks GMRES would converge in two iterations;
   * the count then depends only on how well the V-cycle and M_p / μ stand
   * in for K and S, not on the mesh size. With @p exact_K the V-cycle is
   * replaced by a direct solve of K (a diagnostic: doc/scaling.md).
   */
  class BlockPreconditioner
  {
  public:
    BlockPreconditioner(const TrilinosWrappers::SparseMatrix &tangent, const TrilinosWrappers::SparseMatrix &K,
                        const std::vector<std::vector<double>> &rigid_body_modes, const IndexSet &owned,
                        const IndexSet &owned_u, const IndexSet &owned_p, types::global_dof_index n_u,
                        const std::vector<double> &scaled_mass, MPI_Comm comm, bool exact_K = false)
      : tangent(tangent)
      , owned_u(owned_u)
      , owned_p(owned_p)
      , n_u(n_u)
      , scaled_mass(scaled_mass)
      , src_u(owned_u, comm)
      , dst_u(owned_u, comm)
      , pressure_only(owned, comm)
      , coupling(owned, comm)
    {
      TrilinosWrappers::PreconditionAMG::AdditionalData data;
      data.elliptic              = true;
      data.higher_order_elements = true;
      data.smoother_sweeps       = 2;
      data.aggregation_threshold = 0.02;
      Teuchos::ParameterList              list;
      std::unique_ptr<Epetra_MultiVector> unused;
      data.set_parameters(list, unused, K);
      // The rigid-body modes, in the layout of K's rows (the owned u dofs in order).
      const Epetra_Map &map = K.trilinos_matrix().RowMap();
      modes                 = std::make_unique<Epetra_MultiVector>(map, int(rigid_body_modes.size()));
      for (std::size_t r = 0; r < rigid_body_modes.size(); ++r)
        for (std::size_t k = 0; k < rigid_body_modes[r].size(); ++k)
          (*modes)[r][k] = rigid_body_modes[r][k];
      list.set("PDE equations", 3);
      list.set("null space: type", "pre-computed");
      list.set("null space: dimension", modes->NumVectors());
      list.set("null space: vectors", modes->Values());
      if (exact_K) // the diagnostic of Parameters::exact_displacement_block
        {
          exact = std::make_unique<TrilinosWrappers::SolverDirect>(
            control, TrilinosWrappers::SolverDirect::AdditionalData(false, "Amesos_Mumps"));
          exact->initialize(K);
        }
      else
        amg.initialize(K, list);
    }

    void vmult(TrilinosWrappers::MPI::Vector &dst, const TrilinosWrappers::MPI::Vector &src) const
    {
      pressure_only = 0;
      std::size_t k = 0;
      for (const auto i : owned_p)
        {
          const double z = -src(n_u + i) / scaled_mass[k++];
          dst(n_u + i)           = z;
          pressure_only(n_u + i) = z;
        }
      pressure_only.compress(VectorOperation::insert);
      tangent.vmult(coupling, pressure_only); // B^T z_p in the u rows
      for (const auto i : owned_u)
        src_u(i) = src(i) - coupling(i);
      src_u.compress(VectorOperation::insert);
      if (exact)
        exact->solve(dst_u, src_u);
      else
        amg.vmult(dst_u, src_u);
      for (const auto i : owned_u)
        dst(i) = dst_u(i);
      dst.compress(VectorOperation::insert);
    }

  private:
    const TrilinosWrappers::SparseMatrix &tangent;
    const IndexSet                       &owned_u, &owned_p;
    const types::global_dof_index         n_u;
    const std::vector<double>            &scaled_mass;
    std::unique_ptr<Epetra_MultiVector>   modes;
    TrilinosWrappers::PreconditionAMG     amg;
    SolverControl                                   control; // unused by a direct solver
    std::unique_ptr<TrilinosWrappers::SolverDirect> exact;   // K^-1 exactly, if asked for
    mutable TrilinosWrappers::MPI::Vector src_u, dst_u, pressure_only, coupling;
  };
} // namespace myocem::mechanics

#endif
