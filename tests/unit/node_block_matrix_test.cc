// mechanics::NodeBlockMatrix: the product of a matrix in 3 x 3 float blocks
// is that of the matrix rounded to floats, exactly up to the order of the
// sums, whatever the rank count (also run on 3 ranks: tests/CMakeLists.txt),
// with rows that miss entries of their blocks, for a matrix stored whole and
// for a symmetric one stored by its blocks above the diagonal; in double
// blocks it is the matrix's own product; a matrix whose rows are not whole
// triples is refused.
#include <myocem/mechanics/node_block_matrix.h>

#include <deal.II/base/index_set.h>
#include <deal.II/base/mpi.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/trilinos_sparsity_pattern.h>
#include <deal.II/numerics/vector_tools.h>

#include <Epetra_CrsMatrix.h>
#include <gtest/gtest.h>

#include <cmath>

using namespace dealii;
using FloatBlocks  = myocem::mechanics::NodeBlockMatrix<float>;
using DoubleBlocks = myocem::mechanics::NodeBlockMatrix<double>;

namespace
{
  /// An entry of the matrix that depends on its indices alone (so that
  /// every rank count makes the same matrix), with digits beyond a float's.
  double entry(const types::global_dof_index i, const types::global_dof_index j)
  {
    return std::sin(0.37 * double(i) + 1.91 * double(j)) + (i == j ? 30.0 : 0.0) + 1e-9 * double(j % 7);
  }

  /// Which matrix a Pair holds: entry(i, j); its symmetric part's pattern,
  /// entry(min, max); or that with 1e-4 added below the diagonal (an
  /// asymmetry of some 3e-6 of the largest entries, 1e-4 of the smallest:
  /// far above the rounding of a float, 6e-8 of an entry).
  enum class Symmetry
  {
    none,
    exact,
    nearly
  };

  double entry(const types::global_dof_index i, const types::global_dof_index j, const Symmetry symmetry)
  {
    if (symmetry == Symmetry::none)
      return entry(i, j);
    return entry(std::min(i, j), std::max(i, j)) + (symmetry == Symmetry::nearly && i > j ? 1e-4 : 0.0);
  }

  /// The Q2 vector element's pattern on a 4 x 2 x 2 box, its entries
  /// entry(i, j) and their copies rounded to float; with @p constrained,
  /// the rows of the dofs on x = 0 keep only their diagonal, as
  /// AffineConstraints leaves them (blocks with entries missing).
  struct Pair
  {
    parallel::distributed::Triangulation<3> mesh{MPI_COMM_WORLD};
    FESystem<3>                             fe{FE_Q<3>(2), 3};
    DoFHandler<3>                           dofs;
    TrilinosWrappers::SparseMatrix          exact, rounded;
    IndexSet                                owned;

    explicit Pair(const bool constrained, const Symmetry symmetry = Symmetry::none)
    {
      GridGenerator::subdivided_hyper_rectangle(mesh, {4, 2, 2}, Point<3>(), Point<3>(4, 2, 2), true);
      dofs.reinit(mesh);
      dofs.distribute_dofs(fe);
      owned = dofs.locally_owned_dofs();
      IndexSet relevant;
      DoFTools::extract_locally_relevant_dofs(dofs, relevant);
      AffineConstraints<double> constraints(relevant);
      if (constrained)
        VectorTools::interpolate_boundary_values(dofs, 0, Functions::ZeroFunction<3>(3), constraints);
      constraints.close();
      TrilinosWrappers::SparsityPattern pattern(owned, owned, relevant, MPI_COMM_WORLD);
      DoFTools::make_sparsity_pattern(dofs, pattern, constraints, false);
      pattern.compress();
      exact.reinit(pattern);
      rounded.reinit(pattern);
      // Every entry of the pattern, row by row (the columns from Epetra's
      // view of the row).
      const Epetra_CrsMatrix              &E = exact.trilinos_matrix();
      std::vector<types::global_dof_index> columns;
      std::vector<double>                  values, rounded_values;
      for (int r = 0; r < E.NumMyRows(); ++r)
        {
          int     n     = 0;
          double *view  = nullptr;
          int    *local = nullptr;
          E.ExtractMyRowView(r, n, view, local);
          const types::global_dof_index row = E.RowMap().GID(r);
          columns.resize(n);
          values.resize(n);
          rounded_values.resize(n);
          for (int k = 0; k < n; ++k)
            {
              columns[k]        = E.ColMap().GID(local[k]);
              values[k]         = entry(row, columns[k], symmetry);
              rounded_values[k] = double(float(values[k]));
            }
          exact.set(row, columns, values);
          rounded.set(row, columns, rounded_values);
        }
      exact.compress(VectorOperation::insert);
      rounded.compress(VectorOperation::insert);
    }

    TrilinosWrappers::MPI::Vector vector() const
    {
      TrilinosWrappers::MPI::Vector x(owned, MPI_COMM_WORLD);
      for (const auto i : owned)
        x(i) = std::cos(0.013 * double(i)) + 0.5;
      x.compress(VectorOperation::insert);
      return x;
    }
  };

  /// max |a - b| over max |b|, over all ranks.
  double relative_difference(const TrilinosWrappers::MPI::Vector &a, const TrilinosWrappers::MPI::Vector &b)
  {
    TrilinosWrappers::MPI::Vector d(a);
    d -= b;
    return d.linfty_norm() / b.linfty_norm();
  }

  /// How far the blocks' product of the pair's vector lies from the rounded
  /// and from the exact matrix's products (relative_difference).
  struct Distances
  {
    double to_rounded, to_exact;
  };

  template <typename Blocks>
  Distances product_distances(const Blocks &blocks, const Pair &pair)
  {
    const auto x = pair.vector();
    auto       y = x, y_rounded = x, y_exact = x;
    blocks.vmult(y, x);
    pair.rounded.vmult(y_rounded, x);
    pair.exact.vmult(y_exact, x);
    return {relative_difference(y, y_rounded), relative_difference(y, y_exact)};
  }
} // namespace

TEST(NodeBlockMatrix, ProductIsThatOfTheMatrixRoundedToFloats)
{
  for (const bool constrained : {false, true})
    {
      const Pair      pair(constrained);
      FloatBlocks blocks;
      ASSERT_TRUE(blocks.initialize(pair.exact, MPI_COMM_WORLD));
      EXPECT_FALSE(blocks.symmetric());
      EXPECT_EQ(blocks.m(), pair.exact.m());
      EXPECT_EQ(blocks.n(), pair.exact.n());
      const auto d = product_distances(blocks, pair);
      // The rounded matrix's product, to the rounding of the sums...
      EXPECT_LT(d.to_rounded, 1e-13) << "constrained rows: " << constrained;
      // ...and so not the exact one's, which it approximates to float
      // precision.
      EXPECT_GT(d.to_exact, 1e-10);
      EXPECT_LT(d.to_exact, 1e-6);
      // The blocks hold every entry once; the diagonal rows of constrained
      // dofs add zeros to fill their blocks.
      if (constrained)
        EXPECT_GT(blocks.fill_ratio(), 1.0);
      else
        EXPECT_DOUBLE_EQ(blocks.fill_ratio(), 1.0);
    }
}

TEST(NodeBlockMatrix, SymmetricMatrixIsStoredByItsUpperBlocks)
{
  for (const bool constrained : {false, true})
    {
      const Pair      pair(constrained, Symmetry::exact), whole(constrained, Symmetry::none);
      FloatBlocks blocks, whole_blocks;
      ASSERT_TRUE(blocks.initialize(pair.exact, MPI_COMM_WORLD));
      ASSERT_TRUE(whole_blocks.initialize(whole.exact, MPI_COMM_WORLD));
      EXPECT_TRUE(blocks.symmetric());
      // The mirrored blocks give the rounded matrix's product as the
      // stored ones do, to the rounding of the sums; the blocks stand for
      // every entry once.
      const auto d = product_distances(blocks, pair);
      EXPECT_LT(d.to_rounded, 1e-13) << "constrained rows: " << constrained;
      EXPECT_GT(d.to_exact, 1e-10);
      if (!constrained)
        {
          EXPECT_DOUBLE_EQ(blocks.fill_ratio(), 1.0);
        }
      // Fewer bytes than the same pattern stored whole: on one rank, a
      // little over half (the diagonal blocks are stored whole); with more
      // ranks, the ghost columns' blocks are stored whole as well.
      const double share = blocks.stored_bytes() / whole_blocks.stored_bytes();
      EXPECT_LT(share, Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD) == 1 ? 0.6 : 0.9);
      EXPECT_GT(share, 0.5);
    }
  // An asymmetry of 1e-4 against entries of 30 is found: stored whole,
  // with the rounded matrix's product.
  const Pair      nearly(true, Symmetry::nearly);
  FloatBlocks blocks;
  ASSERT_TRUE(blocks.initialize(nearly.exact, MPI_COMM_WORLD));
  EXPECT_FALSE(blocks.symmetric());
  EXPECT_LT(product_distances(blocks, nearly).to_rounded, 1e-13);
}

TEST(NodeBlockMatrix, DoubleBlocksGiveTheMatrixProduct)
{
  // GMRES's product with K: the matrix's own to the rounding of the sums,
  // stored whole or, symmetric, by its blocks above the diagonal; an
  // asymmetry of 1e-4 is found.
  for (const bool constrained : {false, true})
    for (const Symmetry symmetry : {Symmetry::none, Symmetry::exact, Symmetry::nearly})
      {
        const Pair   pair(constrained, symmetry);
        DoubleBlocks blocks;
        ASSERT_TRUE(blocks.initialize(pair.exact, MPI_COMM_WORLD));
        EXPECT_EQ(blocks.symmetric(), symmetry == Symmetry::exact);
        EXPECT_LT(product_distances(blocks, pair).to_exact, 1e-14)
          << "constrained rows: " << constrained << ", symmetry " << int(symmetry);
      }
}

TEST(NodeBlockMatrix, RefusesRowsThatAreNotWholeTriples)
{
  // Eight rows on one rank: the last triple is not whole.
  const IndexSet                 rows = complete_index_set(8);
  TrilinosWrappers::SparseMatrix A(rows, rows, MPI_COMM_SELF, 1);
  for (unsigned i = 0; i < 8; ++i)
    A.set(i, i, 1.0 + i);
  A.compress(VectorOperation::insert);
  FloatBlocks blocks;
  EXPECT_FALSE(blocks.initialize(A, MPI_COMM_SELF));
}
