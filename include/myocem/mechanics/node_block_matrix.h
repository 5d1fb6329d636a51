// A copy of a sparse matrix in 3 x 3 blocks of floats or doubles: in floats
// for the smoothing and residuals of the geometric multigrid V-cycle on the
// displacement block (source/mechanics/displacement_multigrid.cc), in
// doubles for GMRES's product with K (source/mechanics/block_tangent.h).
#ifndef MYOCEM_MECHANICS_NODE_BLOCK_MATRIX_H
#define MYOCEM_MECHANICS_NODE_BLOCK_MATRIX_H

#include <deal.II/base/aligned_vector.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>

#include <memory>
#include <vector>

class Epetra_Vector;

namespace myocem::mechanics
{
  using namespace dealii;

  /**
   * A distributed sparse matrix stored as 3 x 3 blocks of @p Number (float
   * or double), the rows 3 k, 3 k + 1, 3 k + 2 of the global numbering in a
   * block row and the columns likewise (the x, y, z dofs of a node, where
   * the Q2 vector element numbers them so), with a double-precision
   * product.
   *
   * Why: the V-cycle on K is a chain of sparse products (Chebyshev
   * smoothing, residuals), and a sparse product is bound by the bytes it
   * reads. Epetra's rows cost 12 B per entry (a double and an int); a
   * block of nine floats with one int costs 4.4 B per entry. A
   * preconditioner need not be exact: its matrix rounded to 7 digits
   * changes the GMRES iterations little (doc/scaling.md, session 27), while
   * GMRES's own product (in double blocks) and the coarsest solve stay in
   * double precision.
   *
   * A symmetric matrix (K and its Galerkin products are: the tangent of a
   * hyperelastic energy) is stored by its diagonal blocks and the blocks
   * above them among the rank's own rows, each such block serving its
   * mirror image too (A_ji = A_ij^T): 2.2 B per entry of those rows in
   * floats, 4.2 B in doubles. The blocks of the ghost columns are stored
   * whole, their mirrors being rows of another rank. Whether A is
   * symmetric is tested entry by entry against its mirror as stored: in
   * floats to 1e-6 of A's largest entry (rounding to floats changes an
   * entry by up to 6e-8 of itself), in doubles to 1e-12 of it; a matrix
   * that is not is stored whole.
   *
   * Any matrix whose owned rows come in whole triples can be stored: an
   * entry missing from a block is a zero of it. Rows whose triples are not
   * owned together are refused (initialize() returns false).
   */
  template <typename Number>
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

    /// The same blocks as @p other's, its numbers rounded to @p Number: a
    /// float copy of a double one without a second pass over A's entries
    /// (the V-cycle's finest level from GMRES's K). Collective.
    template <typename Other>
    void initialize(const NodeBlockMatrix<Other> &other, MPI_Comm comm);

    /// dst = A src: the ghost columns of src brought in as Epetra does
    /// for A, then the block rows.
    void vmult(Vector &dst, const Vector &src) const;

    size_type m() const { return n_rows; }
    size_type n() const { return n_columns; }
    /// Entries the blocks stand for (the stored ones and, when symmetric,
    /// their mirrors) over A's own entries (1: no zeros added).
    double fill_ratio() const { return fill; }
    /// Whether the blocks above the diagonal stand for those below.
    bool symmetric() const { return mirrored; }
    /// Bytes of the blocks and their column numbers, summed over the ranks.
    double stored_bytes() const { return bytes; }

  private:
    template <typename>
    friend class NodeBlockMatrix;

    const TrilinosWrappers::SparseMatrix *source = nullptr;
    size_type                              n_rows = 0, n_columns = 0;
    double                                 fill   = 0, bytes = 0;
    bool                                   mirrored = false;
    /// Per block row, into block_column; then the end. When symmetric, a
    /// block row's first block is its diagonal block and the blocks up to
    /// mirrored_end stand for their mirrors too.
    std::vector<unsigned>                  block_row_start;
    std::vector<unsigned>                  mirrored_end;
    /// Node column of each block: the rank's own nodes first, numbered as
    /// their block rows, then the ghost nodes.
    std::vector<unsigned>                  block_column;
    /// A block's nine numbers, column by column. The product reads a
    /// column as a vector of four lanes whose fourth lane (the next column's
    /// first entry) it discards: three numbers of padding follow the last
    /// block.
    static constexpr std::size_t           numbers_per_block = 9;
    std::vector<Number>                    values;
    std::vector<int>                       node_columns;    ///< per node column, A's local column of x, y, z (-1: none)
    mutable std::unique_ptr<Epetra_Vector> ghosted;         ///< src in A's column map
    mutable std::vector<double>            node_src;        ///< src by node columns
    /// The owned rows' sums, four doubles per node, aligned to 32 B.
    mutable AlignedVector<double>          node_dst;
  };
} // namespace myocem::mechanics

#endif
