// The Gauss point mean (the paper code's geometric homogenization): every
// fiber node in exactly one row, that of the Gauss point of its cell nearest
// to it, on every rank count; which points stay empty follows from where the
// fibers lie in the cells.
#include <myocem/coupling/gauss_point_mean.h>
#include <myocem/fibers/fiber_catalog.h>
#include <myocem/mechanics/material.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/quadrature.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>

using namespace myocem;

namespace
{
  /// A 4 x 2 x 2 cm box in cubes of 1 cm, and box fibers @p per_cell x
  /// @p per_cell to a cell column, nodes every 0.05 cm (on the faces x = 1,
  /// 2, 3 too, which belong to the cell on their right).
  struct BoxWithFibers
  {
    mechanics::TransverselyIsotropicMuscle        material;
    std::unique_ptr<mechanics::QuasiStaticSolver> solver;
    std::shared_ptr<fibers::BoxFiberCatalog>      catalog;

    /// The mesh @p cells_x cm long (the fibers 4 cm).
    explicit BoxWithFibers(const unsigned per_cell, const unsigned cells_x = 4)
    {
      mechanics::QuasiStaticSolver::Parameters g;
      g.length  = cells_x;
      g.width   = 2;
      g.height  = 2;
      g.cells_x = cells_x;
      g.cells_y = g.cells_z = 2;
      solver                = std::make_unique<mechanics::QuasiStaticSolver>(material, g, MPI_COMM_WORLD);
      fibers::BoxFibers box;
      box.length = 4;
      box.width = box.height = 2;
      box.n_y = box.n_z = 2 * per_cell;
      box.ds            = 0.05;
      catalog           = std::make_shared<fibers::BoxFiberCatalog>(box);
    }

    fibers::Point node(const std::size_t global) const
    {
      const std::size_t f = catalog->fiber_of_node(global);
      return catalog->fiber(f).nodes[global - catalog->first_node(f)];
    }
  };

  /// The rows checked against the definition, computed here by hand for
  /// the axis-parallel cubes: each node of a row lies in the row's cell
  /// (closed) and no other Gauss point of the cell is nearer to it; every
  /// node of the muscle is in exactly one row over all ranks. Returns the
  /// number of non-empty rows per cell (the same for all cells, else -1).
  int check_rows(const BoxWithFibers &b, const coupling::FiberToTissue &rows)
  {
    const auto               &quadrature = b.solver->get_cell_quadrature();
    std::vector<unsigned>     times_assigned(b.catalog->n_nodes(), 0);
    std::size_t               row        = 0;
    int                       per_cell   = -2;
    for (const auto &cell : b.solver->get_triangulation().active_cell_iterators())
      if (cell->is_locally_owned())
        {
          const auto [lo, hi] = cell->bounding_box().get_boundary_points();
          int non_empty       = 0;
          for (unsigned q = 0; q < quadrature.size(); ++q, ++row)
            {
              const auto nodes = rows.row_nodes(row);
              non_empty += !nodes.empty();
              for (const std::size_t n : nodes)
                {
                  ++times_assigned[n];
                  const auto       x = b.node(n);
                  dealii::Point<3> xi;
                  for (unsigned d = 0; d < 3; ++d)
                    {
                      xi[d] = (x[d] - lo[d]) / (hi[d] - lo[d]);
                      EXPECT_GE(xi[d], -1e-12);
                      EXPECT_LE(xi[d], 1 + 1e-12);
                    }
                  double nearest = std::numeric_limits<double>::max();
                  for (unsigned r = 0; r < quadrature.size(); ++r)
                    nearest = std::min(nearest, xi.distance(quadrature.point(r)));
                  EXPECT_LE(xi.distance(quadrature.point(q)), nearest + 1e-12) << "node " << n;
                }
            }
          per_cell = per_cell == -2 || per_cell == non_empty ? non_empty : -1;
        }
    EXPECT_EQ(row, b.solver->quadrature_points().size());
    dealii::Utilities::MPI::sum(times_assigned, MPI_COMM_WORLD, times_assigned);
    for (std::size_t n = 0; n < times_assigned.size(); ++n)
      {
        // Every node inside the mesh once, those beyond its end never.
        const bool inside = b.node(n)[0] <= b.solver->specimen_length() + 1e-12;
        EXPECT_EQ(times_assigned[n], inside ? 1u : 0u) << "node " << n;
      }
    return per_cell;
  }
} // namespace

TEST(GaussPointMean, OneFiberPerCellColumnReachesOnlyTheMiddleGaussColumn)
{
  // The fiber at a column's centre, xi = (., 1/2, 1/2): the 3 Gauss points
  // on the cell's axis take all of its nodes, the other 24 of 27 none.
  const BoxWithFibers b(1);
  const auto          rows = coupling::gauss_point_mean(*b.catalog, *b.solver);
  EXPECT_EQ(check_rows(b, *rows), 3);
  EXPECT_EQ(rows->n_points_without_nodes(), 24 * b.solver->quadrature_points().size() / 27);
  // A constant field is that constant where there are nodes, 0 elsewhere.
  std::vector<double> values;
  rows->apply_to_all_nodes(std::vector<double>(b.catalog->n_nodes(), 7.0), values);
  for (std::size_t p = 0; p < values.size(); ++p)
    EXPECT_DOUBLE_EQ(values[p], rows->row_nodes(p).empty() ? 0.0 : 7.0);
}

TEST(GaussPointMean, ThreeByThreeFibersPerCellColumnReachEveryGaussPoint)
{
  // Fibers at xi = 1/6, 1/2, 5/6 across: each nearest to one of the Gauss
  // abscissae 0.113, 0.5, 0.887, so every point gets nodes.
  const BoxWithFibers b(3);
  const auto          rows = coupling::gauss_point_mean(*b.catalog, *b.solver);
  EXPECT_EQ(check_rows(b, *rows), 27);
  EXPECT_EQ(rows->n_points_without_nodes(), 0u);
  // The mean of the x coordinate lies within the point's third of the cell.
  std::vector<double> x(b.catalog->n_nodes()), values;
  for (std::size_t n = 0; n < x.size(); ++n)
    x[n] = b.node(n)[0];
  rows->apply_to_all_nodes(x, values);
  for (std::size_t p = 0; p < values.size(); ++p)
    EXPECT_NEAR(values[p], b.solver->quadrature_points()[p][0], 1.0 / 6 + 1e-12);
}

TEST(GaussPointMean, NodesBeyondTheMeshReachNoPoint)
{
  // The 4 cm fibers in a 3 cm mesh: the nodes beyond x = 3 are in no row
  // (check_rows()), and the entries of the rows are the nodes inside.
  const BoxWithFibers b(1, 3);
  const auto          rows    = coupling::gauss_point_mean(*b.catalog, *b.solver);
  EXPECT_EQ(check_rows(b, *rows), 3);
  const std::size_t   entries = dealii::Utilities::MPI::sum(rows->n_entries(), MPI_COMM_WORLD);
  std::size_t         inside  = 0;
  for (std::size_t n = 0; n < b.catalog->n_nodes(); ++n)
    inside += b.node(n)[0] <= b.solver->specimen_length() + 1e-12;
  EXPECT_LT(inside, b.catalog->n_nodes()); // some nodes do lie beyond
  EXPECT_EQ(entries, inside);
}
