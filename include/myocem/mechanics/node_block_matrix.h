// A copy of a sparse matrix in 3 x 3 blocks of floats, for the smoothing and
// residuals of the geometric multigrid V-cycle on the displacement block
// (source/mechanics/displacement_multigrid.cc).
#ifndef MYOCEM_MECHANICS_NODE_BLOCK_MATRIX_H
#define MYOCEM_MECHANICS_NODE_BLOCK_MATRIX_H

#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>

#include <memory>
#include <vector>

class Epetra_Vector;

namespace myocem::mechanics
{
  using namespace dealii;

  /**
   * A distributed sparse matrix stored as 3 x 3 blocks of floats, the rows
   * 3 k, 3 k + 1, 3 k + 2 of the global numbering in a block row and the
   * columns likewise (the x, y, z dofs of a node, where the Q2 vector
   * element numbers them so), with a double-precision product.
   *
   * Why: the V-cycle on K is a chain of sparse products (Chebyshev
   * smoothing, residuals), and a sparse product is bound by the bytes it
   * reads. Epetra's rows cost 12 B per entry (a double and an int); a
   * block of three float columns, padded to four rows, with one int costs
   * 5.8 B per entry, and its product runs in vectors of four lanes. A
   * preconditioner need not be exact: its matrix rounded to 7 digits
   * changes the GMRES iterations little (doc/scaling.md, session 27), while
   * GMRES's own product and the coarsest solve stay in double precision.
   *
   * Any matrix whose owned rows come in whole triples can be stored: an
   * entry missing from a block is a zero of it. Rows whose triples are not
   * owned together are refused (initialize() returns false).
   */
  class NodeBlockMatrix
  {
  public:
    using Vector    = TrilinosWrappers::MPI::Vector;
    using size_type = types::global_dof_index;

    NodeBlockMatrix();
    ~NodeBlockMatrix();

    /// Copies @p A (filled); false, and nothing stored, if its owned rows
    /// are not whole triples. Collective: the same answer on every rank.
    bool initialize(const TrilinosWrappers::SparseMatrix &A, MPI_Comm comm);

    /// dst = A src: the ghost columns of src brought in as Epetra does
    /// for A, then the block rows.
    void vmult(Vector &dst, const Vector &src) const;

    size_type m() const { return n_rows; }
    size_type n() const { return n_columns; }
    /// Stored floats over A's own entries (1: no zeros added).
    double fill_ratio() const { return fill; }

  private:
    const TrilinosWrappers::SparseMatrix *source = nullptr;
    size_type                              n_rows = 0, n_columns = 0;
    double                                 fill   = 0;
    std::vector<unsigned>                  block_row_start; ///< per block row, into block_column; then the end
    std::vector<unsigned>                  block_column;    ///< node column of each block
    /// A block's floats: its three columns of four rows, the fourth row a
    /// zero (so that a column is one vector of four lanes).
    static constexpr std::size_t           floats_per_block = 12;
    std::vector<float>                     values;          ///< floats_per_block per block, column by column
    std::vector<int>                       node_columns;    ///< per node column, A's local column of x, y, z (-1: none)
    mutable std::unique_ptr<Epetra_Vector> ghosted;         ///< src in A's column map
    mutable std::vector<double>            node_src;        ///< src by node columns
  };
} // namespace myocem::mechanics

#endif
