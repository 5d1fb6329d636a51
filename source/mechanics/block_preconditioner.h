// Private to the sources of mechanics::QuasiStaticSolver: the
// preconditioner of its iterative linear solver (quasi_static_newton.cc),
// complete where the solver's constructor and destructor are compiled.
#ifndef MYOCEM_SOURCE_MECHANICS_BLOCK_PRECONDITIONER_H
#define MYOCEM_SOURCE_MECHANICS_BLOCK_PRECONDITIONER_H

#include "block_tangent.h"
#include "displacement_multigrid.h"

#include <deal.II/base/index_set.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_solver.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>

#include <Epetra_MultiVector.h>
#include <Teuchos_ParameterList.hpp>

#include <cmath>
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
   * six rigid-body motions as its near null space) and, for the Schur
   * complement S = -B K^-1 B^T of the incompressible solid, one of
   *
   *  - -M_p / μ, the lumped pressure mass matrix over the shear modulus
   *    (spectrally equivalent to S for an isotropic incompressible solid,
   *    Elman, Silvester & Wathen);
   *  - with @p least_squares_commutator, the least-squares commutator
   *    (@p pressure_coupling = B^T, which both use for B^T z_p):
   *    S^-1 ≈ -C^-1 (B D^-1 K D^-1 B^T) C^-1 with C = B D^-1 B^T and
   *    D = |diag(K)|, C^-1 @p commutator_cycles AMG V-cycles (a stationary
   *    iteration; on fine meshes one V-cycle resolves C's wide stencil
   *    poorly, which shows in solves to tight tolerances: doc/scaling.md).
   *    It is built from the tangent
   *    itself, so that it follows where the pressure, the fiber term and
   *    the active stress make K differ from μ times a Laplacian.
   *
   * With exact blocks GMRES would converge in two iterations; the count
   * then depends only on how well the V-cycles and the Schur complement
   * approximation stand in for K and S. With @p multigrid (initialized for
   * K) its geometric V-cycle takes the AMG V-cycle's place; with @p exact_K
   * a direct solve does (a diagnostic: doc/scaling.md), and with
   * @p exact_C one of C.
   */
  class BlockPreconditioner
  {
  public:
    BlockPreconditioner(const TrilinosWrappers::SparseMatrix &K, const TrilinosWrappers::SparseMatrix &pressure_coupling,
                        const bool least_squares_commutator,
                        const std::vector<std::vector<double>> &rigid_body_modes, const IndexSet &owned_u,
                        const IndexSet &owned_p,
                        const std::vector<double> &scaled_mass, MPI_Comm comm, bool exact_K,
                        const DisplacementMultigrid *multigrid = nullptr, const unsigned commutator_cycles = 1,
                        const bool exact_C = false)
      : K(K)
      , Bt(pressure_coupling)
      , commutator(least_squares_commutator)
      , owned_u(owned_u)
      , owned_p(owned_p)
      , scaled_mass(scaled_mass)
      , multigrid(multigrid)
      , commutator_cycles(commutator_cycles)
      , src_u(owned_u, comm)
      , dst_u(owned_u, comm)
    {
      TrilinosWrappers::PreconditionAMG::AdditionalData data;
      data.elliptic              = true;
      data.higher_order_elements = true;
      data.smoother_sweeps       = 2; // 1, 3, 4 sweeps or two V-cycles: slower (doc/scaling.md)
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
      else if (!multigrid)
        amg.initialize(K, list);
      if (commutator)
        set_up_commutator(comm, exact_C);
      else
        {
          src_p.reinit(owned_p, comm);
          work_u.reinit(owned_u, comm);
        }
    }

    void vmult(TrilinosWrappers::MPI::Vector &dst, const TrilinosWrappers::MPI::Vector &src) const
    {
      // z_p, into dst's pressure block; then r_u - B^T z_p.
      if (commutator)
        {
          apply_commutator(src);
          src_p *= -1.0;
        }
      else
        {
          blocks::extract(src, src_p, true);
          auto z = src_p.begin();
          for (std::size_t k = 0; k < scaled_mass.size(); ++k)
            z[k] = -z[k] / scaled_mass[k];
        }
      blocks::insert(dst, src_p, true);
      Bt.vmult(work_u, src_p); // B^T z_p, from B^T alone
      blocks::extract(src, src_u, false);
      src_u -= work_u;
      if (exact)
        exact->solve(dst_u, src_u);
      else if (multigrid)
        multigrid->vmult(dst_u, src_u);
      else
        amg.vmult(dst_u, src_u);
      blocks::insert(dst, dst_u, false);
    }

  private:
    /// D^-1 = 1 / |diag K| and C = B D^-1 B^T with its V-cycle.
    void set_up_commutator(MPI_Comm comm, const bool exact_C)
    {
      inverse_diagonal.reinit(owned_u, comm);
      for (const auto i : owned_u)
        {
          const double d      = std::fabs(K.diag_element(i));
          inverse_diagonal(i) = d > 0 ? 1.0 / d : 0.0;
        }
      inverse_diagonal.compress(VectorOperation::insert);
      Bt.Tmmult(poisson, Bt, inverse_diagonal);
      TrilinosWrappers::PreconditionAMG::AdditionalData data;
      data.elliptic              = true;
      data.higher_order_elements = false;
      data.smoother_sweeps       = 2;
      data.aggregation_threshold = 0.02;
      if (exact_C)
        {
          exact_poisson = std::make_unique<TrilinosWrappers::SolverDirect>(
            control, TrilinosWrappers::SolverDirect::AdditionalData(false, "Amesos_Mumps"));
          exact_poisson->initialize(poisson);
        }
      else
        poisson_amg.initialize(poisson, data);
      src_p.reinit(owned_p, comm);
      work_p.reinit(owned_p, comm);
      poisson_residual.reinit(owned_p, comm);
      poisson_correction.reinit(owned_p, comm);
      work_u.reinit(owned_u, comm);
      work_Ku.reinit(owned_u, comm);
    }

    /// x ≈ C^-1 b: V-cycles as a stationary iteration, x += V(b - C x).
    void apply_poisson_inverse(TrilinosWrappers::MPI::Vector &x, const TrilinosWrappers::MPI::Vector &b) const
    {
      if (exact_poisson)
        {
          exact_poisson->solve(x, b);
          return;
        }
      poisson_amg.vmult(x, b);
      for (unsigned cycle = 1; cycle < commutator_cycles; ++cycle)
        {
          poisson.vmult(poisson_residual, x);
          poisson_residual.sadd(-1.0, 1.0, b);
          poisson_amg.vmult(poisson_correction, poisson_residual);
          x += poisson_correction;
        }
    }

    /// src_p = C^-1 B D^-1 K D^-1 B^T C^-1 r_p (the sign is the caller's).
    void apply_commutator(const TrilinosWrappers::MPI::Vector &src) const
    {
      blocks::extract(src, work_p, true);
      apply_poisson_inverse(src_p, work_p);
      Bt.vmult(work_u, src_p);
      work_u.scale(inverse_diagonal);
      if (multigrid) // K's float blocks: a preconditioner need not be exact
        multigrid->vmult_finest(work_Ku, work_u);
      else
        K.vmult(work_Ku, work_u);
      work_Ku.scale(inverse_diagonal);
      Bt.Tvmult(work_p, work_Ku);
      apply_poisson_inverse(src_p, work_p);
    }

    const TrilinosWrappers::SparseMatrix &K;
    const TrilinosWrappers::SparseMatrix &Bt;         // B^T, for either approximation
    const bool                            commutator; // false: the pressure mass
    const IndexSet                       &owned_u, &owned_p;
    const std::vector<double>            &scaled_mass;
    const DisplacementMultigrid          *multigrid; // null: the AMG V-cycle
    const unsigned                        commutator_cycles; // V-cycles on C per application of C^-1
    std::unique_ptr<Epetra_MultiVector>   modes;
    TrilinosWrappers::PreconditionAMG     amg;
    SolverControl                                   control; // unused by a direct solver
    std::unique_ptr<TrilinosWrappers::SolverDirect> exact;   // K^-1 exactly, if asked for
    mutable TrilinosWrappers::MPI::Vector src_u, dst_u;
    // The least-squares commutator's.
    TrilinosWrappers::MPI::Vector         inverse_diagonal;
    TrilinosWrappers::SparseMatrix        poisson; // B D^-1 B^T
    TrilinosWrappers::PreconditionAMG     poisson_amg;
    std::unique_ptr<TrilinosWrappers::SolverDirect> exact_poisson; // C^-1 exactly, if asked for
    mutable TrilinosWrappers::MPI::Vector poisson_residual, poisson_correction;
    mutable TrilinosWrappers::MPI::Vector src_p, work_p, work_u, work_Ku;
  };
} // namespace myocem::mechanics

#endif
