// Private to the sources of mechanics::QuasiStaticSolver: geometric
// multigrid on the p4est hierarchy for the displacement block of the
// tangent, the alternative to the AMG V-cycle in the block preconditioner
// (Mechanics/Displacement block preconditioner = geometric multigrid).
#ifndef MYOCEM_SOURCE_MECHANICS_DISPLACEMENT_MULTIGRID_H
#define MYOCEM_SOURCE_MECHANICS_DISPLACEMENT_MULTIGRID_H

#include <myocem/mechanics/node_block_matrix.h>

#include <deal.II/base/index_set.h>
#include <deal.II/base/subscriptor.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/precondition.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_solver.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>

#include <memory>
#include <utility>
#include <vector>

namespace myocem::mechanics
{
  using namespace dealii;

  /// A boundary id and the displacement component that is zero on it in
  /// every Newton update.
  using ZeroDisplacement = std::pair<types::boundary_id, unsigned>;

  /**
   * One V-cycle of geometric multigrid for K, the displacement block of the
   * tangent, on the levels of a uniformly refined p4est mesh (built with
   * construct_multigrid_hierarchy).
   *
   * The coarse operators are Galerkin products, K_{l-1} = P_l^T K_l P_l,
   * with P_l the interpolation of the Q2 vector element from level l-1 to
   * level l (its prolongation matrices cell by cell): the tangent is
   * assembled once, on the active mesh, so that the levels need neither
   * the state (F, p, gamma, a0 at their quadrature points) nor an assembly
   * of their own, and every level sees the fiber term, the pressure and the
   * active stress exactly as the fine tangent has them. The zero
   * displacements of the update are kept on every level: P_l maps a
   * constrained dof only to the constrained dof at its place (an injection),
   * an unconstrained one only to unconstrained ones, so that the coarse
   * spaces are subspaces of the constrained fine one.
   *
   * Smoother: Chebyshev iteration of degree 3 around the point Jacobi
   * preconditioner, with the level's matrix in 3 x 3 float blocks for it
   * and the residuals (NodeBlockMatrix; unless asked for in double);
   * coarsest level: a direct solve (KLU).
   */
  class DisplacementMultigrid
  {
  public:
    /// @p mixed: the solver's dofs, (u_x, u_y, u_z, p) with the u block
    /// first (n_u dofs, owned_u of them here). Throws if the mesh is not
    /// uniformly refined at least once.
    /// @p single_precision: smoothing and residuals with the level
    /// matrices in float blocks (NodeBlockMatrix) where their rows allow.
    DisplacementMultigrid(const DoFHandler<3> &mixed, types::global_dof_index n_u, const IndexSet &owned_u,
                          MPI_Comm comm, bool single_precision = true);
    ~DisplacementMultigrid();

    /// The hierarchy for @p K (the u block, in the mixed numbering), whose
    /// constrained dofs are those of @p constraints; @p zero names the
    /// boundaries and components that carry them, for the levels.
    /// @p K_blocks: K's double blocks where the caller has them (GMRES's
    /// product, BlockTangent), from which the finest level's float blocks
    /// are rounded instead of being made from K again.
    void initialize(const TrilinosWrappers::SparseMatrix &K, const AffineConstraints<double> &constraints,
                    const std::vector<ZeroDisplacement> &zero, const NodeBlockMatrix<double> *K_blocks = nullptr);

    /// dst = one V-cycle applied to src (owned u dofs).
    void vmult(TrilinosWrappers::MPI::Vector &dst, const TrilinosWrappers::MPI::Vector &src) const;
    /// dst = K src with the finest level's matrix as the smoother has it
    /// (its float blocks, unless in double): for products inside the
    /// preconditioner, such as the least-squares commutator's.
    void vmult_finest(TrilinosWrappers::MPI::Vector &dst, const TrilinosWrappers::MPI::Vector &src) const;

    /// Levels, the coarsest (0) to the active mesh.
    unsigned n_levels() const { return fine_level + 1; }
    /// Levels whose smoothing and residuals use float blocks (0 in double;
    /// the coarsest has none: it is solved directly).
    /// @p only_mirrored: of those, the levels whose blocks were found
    /// symmetric and are stored by the blocks above the diagonal
    /// (NodeBlockMatrix::symmetric()).
    unsigned n_float_levels(bool only_mirrored = false) const;

  private:
    using Vector   = TrilinosWrappers::MPI::Vector;
    /// A level's matrix for smoothing and residuals: its 3 x 3 float
    /// blocks where they were made, else the double matrix itself.
    struct LevelOperator : public Subscriptor
    {
      const TrilinosWrappers::SparseMatrix *matrix = nullptr;
      NodeBlockMatrix<float>                blocks;
      bool                                  use_blocks = false;
      void vmult(Vector &dst, const Vector &src) const
      {
        if (use_blocks)
          blocks.vmult(dst, src);
        else
          matrix->vmult(dst, src);
      }
      types::global_dof_index m() const { return matrix->m(); }
      types::global_dof_index n() const { return matrix->n(); }
    };
    using Smoother = PreconditionChebyshev<LevelOperator, Vector, TrilinosWrappers::PreconditionJacobi>;

    /// P_level: level - 1 to level (level == fine_level: to the mixed u block).
    void make_prolongation(unsigned level, const AffineConstraints<double> &constraints);
    void v_cycle(unsigned level, Vector &x, const Vector &b) const;
    const TrilinosWrappers::SparseMatrix &matrix(unsigned level) const;

    const DoFHandler<3>                         &mixed;
    const types::global_dof_index                n_u;
    const IndexSet                               owned_u;
    const MPI_Comm                               comm;
    const bool                                   single_precision;
    FESystem<3>                                  fe_u; ///< Q2^3, the u part of the mixed element
    DoFHandler<3>                                dof_u;
    unsigned                                     fine_level = 0;
    std::vector<ZeroDisplacement>                zero_faces;     ///< those of the prolongations below
    std::vector<IndexSet>                        level_boundary; ///< constrained level dofs of dof_u
    std::vector<TrilinosWrappers::SparseMatrix>  prolongation;   ///< [l], l >= 1
    std::vector<TrilinosWrappers::SparseMatrix>  level_matrix;   ///< [l], l < fine_level
    const TrilinosWrappers::SparseMatrix        *fine = nullptr;
    std::vector<std::unique_ptr<Smoother>>       smoother; ///< [l], l >= 1
    std::vector<std::unique_ptr<LevelOperator>>  level_operator; ///< [l], l >= 1
    SolverControl                                coarse_control;
    std::unique_ptr<TrilinosWrappers::SolverDirect> coarse;
    mutable std::vector<Vector>                  x_level, b_level, r_level;
  };
} // namespace myocem::mechanics

#endif
