// Private to the sources of mechanics::QuasiStaticSolver: the saddle-point
// tangent as the iterative solver's operator, from its blocks.
#ifndef MYOCEM_SOURCE_MECHANICS_BLOCK_TANGENT_H
#define MYOCEM_SOURCE_MECHANICS_BLOCK_TANGENT_H

#include <myocem/mechanics/node_block_matrix.h>

#include <deal.II/base/index_set.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>

#include <algorithm>

namespace myocem::mechanics
{
  using namespace dealii;

  /**
   * A rank's part of a vector of the mixed problem holds its owned u dofs
   * first and its owned p dofs after them (the u dofs are numbered first,
   * and a rank owns one range of each): the blocks are copied as two runs
   * of the local array, without a global-to-local lookup per entry.
   */
  namespace blocks
  {
    /// The owned u (@p pressure false) or p entries of @p whole into @p part.
    inline void extract(const TrilinosWrappers::MPI::Vector &whole, TrilinosWrappers::MPI::Vector &part,
                        const bool pressure)
    {
      const std::size_t n_u = whole.locally_owned_size() - (pressure ? part.locally_owned_size() : 0);
      const auto        first = whole.begin() + (pressure ? n_u : 0);
      std::copy(first, first + part.locally_owned_size(), part.begin());
    }

    /// The owned u or p entries of @p whole from @p part.
    inline void insert(TrilinosWrappers::MPI::Vector &whole, const TrilinosWrappers::MPI::Vector &part,
                       const bool pressure)
    {
      const std::size_t n_u = whole.locally_owned_size() - (pressure ? part.locally_owned_size() : 0);
      std::copy(part.begin(), part.end(), whole.begin() + (pressure ? n_u : 0));
    }
  } // namespace blocks

  /**
   * The tangent [[K, B^T], [B, 0]] of the mixed u-p problem applied from
   * its blocks K and B^T, which the block preconditioner needs anyway:
   * the iterative solver does not assemble (or hold) the whole tangent
   * beside them, a second copy of K. The u dofs come first in the
   * numbering, [0, n_u), the pressure dofs after them; the p-p block is
   * zero (the pressure is a Lagrange multiplier). With a pressure row
   * weight w its pressure rows are w B: GMRES on it, with a right-hand side
   * weighed alike (weighted()), has the same solution and a residual that
   * counts the incompressibility w times.
   *
   * K is applied from a copy in 3 x 3 double blocks (NodeBlockMatrix),
   * by its blocks above the diagonal where it is symmetric, as the
   * tangent of a hyperelastic energy is: the same product to the rounding
   * of the sums from a third of the bytes that Epetra's rows read. The copy
   * is made at construction: a new K needs a new BlockTangent.
   */
  class BlockTangent
  {
  public:
    BlockTangent(const TrilinosWrappers::SparseMatrix &K, const TrilinosWrappers::SparseMatrix &Bt,
                 const IndexSet &owned_u, const IndexSet &owned_p, const MPI_Comm comm,
                 const double pressure_row_weight = 1.0)
      : pressure_row_weight(pressure_row_weight)
      , K(K)
      , Bt(Bt)
      , src_u(owned_u, comm)
      , dst_u(owned_u, comm)
      , work_u(owned_u, comm)
      , src_p(owned_p, comm)
      , dst_p(owned_p, comm)
    {
      K_in_blocks = K_blocks.initialize(K, comm);
    }

    void vmult(TrilinosWrappers::MPI::Vector &dst, const TrilinosWrappers::MPI::Vector &src) const
    {
      blocks::extract(src, src_u, false);
      blocks::extract(src, src_p, true);
      if (K_in_blocks)
        K_blocks.vmult(dst_u, src_u);
      else
        K.vmult(dst_u, src_u);
      Bt.vmult(work_u, src_p);
      dst_u += work_u;
      Bt.Tvmult(dst_p, src_u);
      blocks::insert(dst, dst_u, false);
      blocks::insert(dst, dst_p, true);
      weigh(dst);
    }

    /// K's double blocks, if its rows allowed them (else nullptr).
    const NodeBlockMatrix<double> *displacement_blocks() const { return K_in_blocks ? &K_blocks : nullptr; }

    /// @p b with its pressure entries weighted: the right-hand side of the
    /// weighted system (@p b itself at weight 1, else a copy held here).
    const TrilinosWrappers::MPI::Vector &weighted(const TrilinosWrappers::MPI::Vector &b) const
    {
      if (pressure_row_weight == 1.0)
        return b;
      weighted_rhs = b;
      weigh(weighted_rhs);
      return weighted_rhs;
    }

    const double pressure_row_weight;

  private:
    /// The pressure entries of @p whole times the pressure row weight.
    void weigh(TrilinosWrappers::MPI::Vector &whole) const
    {
      if (pressure_row_weight != 1.0)
        std::for_each(whole.end() - dst_p.locally_owned_size(), whole.end(),
                      [this](double &v) { v *= pressure_row_weight; });
    }

    const TrilinosWrappers::SparseMatrix &K, &Bt;
    NodeBlockMatrix<double>               K_blocks;
    bool                                  K_in_blocks = false;
    mutable TrilinosWrappers::MPI::Vector src_u, dst_u, work_u, src_p, dst_p, weighted_rhs;
  };
} // namespace myocem::mechanics

#endif
