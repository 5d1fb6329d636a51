// The homogenization of fiber values onto 3D points: a partition of unity,
// exact on the fibers, independent of the point set (the 3D mesh).
#include <myocem/coupling/fiber_ownership.h>
#include <myocem/coupling/fiber_to_tissue.h>
#include <myocem/fibers/fiber_set.h>

#include <deal.II/distributed/tria.h>
#include <deal.II/grid/grid_generator.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace myocem;

namespace
{
  std::vector<fibers::Fiber> grid_fibers()
  {
    fibers::BoxFibers box; // 12 x 2 x 2 cm, 2 x 2 fibers at y, z = 0.5, 1.5
    box.n_y = box.n_z = 2;
    box.ds            = 0.1;
    return fibers::make_box_fibers(box);
  }

  /// The quadrature-like points of an n_x x n_y x n_z grid of cells (cell centres).
  std::vector<dealii::Point<3>> cell_centres(unsigned nx, unsigned ny, unsigned nz)
  {
    std::vector<dealii::Point<3>> p;
    for (unsigned k = 0; k < nz; ++k)
      for (unsigned j = 0; j < ny; ++j)
        for (unsigned i = 0; i < nx; ++i)
          p.emplace_back(12.0 * (i + 0.5) / nx, 2.0 * (j + 0.5) / ny, 2.0 * (k + 0.5) / nz);
    return p;
  }

  /// A field along the fibers: fiber f's value at arc length s.
  std::vector<double> node_field(const std::vector<fibers::Fiber> &all, double (*g)(std::size_t, double))
  {
    std::vector<double> v;
    for (std::size_t f = 0; f < all.size(); ++f)
      for (const double s : all[f].arc_lengths())
        v.push_back(g(f, s));
    return v;
  }
} // namespace

TEST(FiberToTissue, ConstantFieldIsReproducedEverywhere)
{
  const auto                  all = grid_fibers();
  const auto                  points = cell_centres(48, 8, 8); // 384 cells of which none contains a fiber node at its centre
  const coupling::FiberToTissue op(all, points);
  std::vector<double>         out;
  op.apply_to_all_nodes(std::vector<double>(op.n_nodes(), 0.7), out);
  ASSERT_EQ(out.size(), points.size());
  for (const double v : out)
    EXPECT_NEAR(v, 0.7, 1e-14);
}

TEST(FiberToTissue, ValuesOnAFiberAreItsOwn)
{
  const auto all = grid_fibers();
  // On fiber 3 (y = z = 1.5) between two nodes: the linear interpolant.
  const std::vector<dealii::Point<3>> points{{3.05, 1.5, 1.5}, {7.0, 1.5, 1.5}};
  const coupling::FiberToTissue       op(all, points);
  std::vector<double>                 out;
  op.apply_to_all_nodes(node_field(all, [](std::size_t f, double s) { return f == 3 ? s : -1.0; }), out);
  EXPECT_NEAR(out[0], 3.05, 1e-6);
  EXPECT_NEAR(out[1], 7.0, 1e-6);
}

TEST(FiberToTissue, CentreOfFourFibersIsTheirMean)
{
  const auto                          all = grid_fibers();
  const std::vector<dealii::Point<3>> points{{5.0, 1.0, 1.0}};
  const coupling::FiberToTissue       op(all, points);
  std::vector<double>                 out;
  op.apply_to_all_nodes(node_field(all, [](std::size_t f, double) { return double(f); }), out);
  EXPECT_NEAR(out[0], 1.5, 1e-12); // (0 + 1 + 2 + 3) / 4
}

TEST(FiberToTissue, IndependentOfTheMesh)
{
  // The same material point gets the same value whatever other points (cells)
  // the operator is built for; no point of a fine mesh is left without a value.
  const auto all   = grid_fibers();
  auto       coarse = cell_centres(12, 2, 2), fine = cell_centres(96, 16, 16);
  const dealii::Point<3> probe(4.3, 0.2, 1.9);
  coarse.push_back(probe);
  fine.push_back(probe);
  const auto field = node_field(all, [](std::size_t f, double s) { return std::sin(s) + 0.1 * f; });
  std::vector<double> a, b;
  coupling::FiberToTissue(all, coarse).apply_to_all_nodes(field, a);
  coupling::FiberToTissue(all, fine).apply_to_all_nodes(field, b);
  EXPECT_DOUBLE_EQ(a.back(), b.back());
  const auto ones = std::vector<double>(all.size() * all[0].nodes.size(), 1.0);
  std::vector<double> c;
  coupling::FiberToTissue(all, fine).apply_to_all_nodes(ones, c);
  for (const double v : c)
    EXPECT_GT(v, 0.999);
}

TEST(FiberToTissue, SeriesFibersContributeWhereTheyLie)
{
  // Two compartments in series: a point in the first half takes the first
  // compartment's fibers' values only.
  fibers::BoxFibers box;
  box.n_y = box.n_z  = 2;
  box.ds             = 0.1;
  box.n_compartments = 2;
  const auto all     = fibers::make_box_fibers(box);
  const std::vector<dealii::Point<3>> points{{3.0, 1.0, 1.0}, {9.0, 1.0, 1.0}};
  const coupling::FiberToTissue       op(all, points);
  std::vector<double>                 values, out;
  for (const auto &f : all)
    values.insert(values.end(), f.nodes.size(), f.compartment == 0 ? 1.0 : 0.0);
  op.apply_to_all_nodes(values, out);
  EXPECT_NEAR(out[0], 1.0, 1e-12);
  EXPECT_NEAR(out[1], 0.0, 1e-12);
}

TEST(FiberToTissue, FiberDirectionIsTheNearestFibersTangent)
{
  // Two fibers: one along x at z = 0.5, one along the diagonal of the
  // x-y plane at z = 1.5; a point near each gets that fiber's direction.
  fibers::Fiber straight, diagonal;
  for (int i = 0; i <= 100; ++i)
    {
      straight.nodes.push_back({{0.1 * i, 1.0, 0.5}});
      diagonal.nodes.push_back({{0.05 * i, 0.05 * i, 1.5}});
    }
  const auto a0 = coupling::nearest_fiber_direction({straight, diagonal});
  const auto d1 = a0(dealii::Point<3>(3.0, 1.1, 0.6)), d2 = a0(dealii::Point<3>(2.0, 2.1, 1.4));
  EXPECT_NEAR(d1[0], 1.0, 1e-12);
  EXPECT_NEAR(d2[0], std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(d2[1], std::sqrt(0.5), 1e-12);
}

TEST(FiberOwnership, NodeWorkCountsTheFiberNodesOfACell)
{
  // Four cells along x of 1 cm; a fiber along the axis with nodes every
  // 0.25 cm from 0.125 to 3.875 cm (16 nodes, 4 in each cell), and a short
  // one in the last cell only (3 nodes).
  dealii::parallel::distributed::Triangulation<3> mesh(MPI_COMM_WORLD);
  dealii::GridGenerator::subdivided_hyper_rectangle(mesh, {4, 1, 1}, dealii::Point<3>(0, 0, 0),
                                                    dealii::Point<3>(4, 1, 1));
  std::vector<fibers::Fiber> all(2);
  for (int i = 0; i < 16; ++i)
    all[0].nodes.push_back({0.125 + 0.25 * i, 0.5, 0.5});
  for (int i = 0; i < 3; ++i)
    all[1].nodes.push_back({3.2 + 0.2 * i, 0.3, 0.6});
  const auto work = coupling::fiber_node_work(all, 0.5);
  for (const auto &cell : mesh.active_cell_iterators())
    EXPECT_DOUBLE_EQ(work(cell), 0.5 * (cell->center()[0] > 3 ? 7 : 4));
  // On one rank every fiber's middle node is in this rank's cells.
  const auto owner = coupling::fiber_owners_by_subdomain(all, mesh, MPI_COMM_WORLD);
  EXPECT_EQ(owner, std::vector<unsigned>({0, 0}));
}
