// The homogenization of fiber values onto 3D points: a partition of unity,
// exact on the fibers, independent of the point set (the 3D mesh).
#include <myocem/coupling/fiber_ownership.h>
#include <myocem/coupling/fiber_to_tissue.h>
#include <myocem/fibers/fiber_set.h>

#include "nearest_segment.h"

#include <deal.II/distributed/tria.h>
#include <deal.II/grid/grid_generator.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

using namespace myocem;

namespace
{
  /// n x n fibers of the 12 x 2 x 2 cm box at @p ds_cm in @p compartments.
  std::vector<fibers::Fiber> box_fibers(const unsigned n, const double ds_cm, const unsigned compartments = 1)
  {
    fibers::BoxFibers box;
    box.n_y = box.n_z  = n;
    box.ds             = ds_cm;
    box.n_compartments = compartments;
    return fibers::make_box_fibers(box);
  }

  std::vector<fibers::Fiber> grid_fibers() { return box_fibers(2, 0.1); } // 2 x 2 fibers at y, z = 0.5, 1.5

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
  const auto                          all = box_fibers(2, 0.1, 2);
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

namespace
{
  /// Arcs of helices of different radii, pitches and phases (curved fibers
  /// whose boxes overlap), each with its own node count.
  std::vector<fibers::Fiber> curved_fibers(const unsigned n)
  {
    std::vector<fibers::Fiber> all(n);
    for (unsigned f = 0; f < n; ++f)
      {
        const double   radius = 0.3 + 0.05 * (f % 7), phase = 0.9 * f, centre_y = 0.4 * (f % 5), centre_z = 0.35 * (f / 5);
        const unsigned nodes  = 40 + 13 * (f % 4);
        for (unsigned i = 0; i < nodes; ++i)
          {
            const double s = 6.0 * i / (nodes - 1); // cm along x
            all[f].nodes.push_back({{s, centre_y + radius * std::cos(0.7 * s + phase),
                                     centre_z + radius * std::sin(0.7 * s + phase)}});
          }
      }
    return all;
  }

  /// The homogenized value at x by brute force: the closest point on every
  /// segment of every fiber, the k nearest fibers (ties to the lower
  /// index), inverse squared distance weights (eps = 1e-4 cm).
  double brute_force_value(const std::vector<fibers::Fiber> &all, const std::vector<double> &field,
                           const dealii::Point<3> &x, const unsigned k)
  {
    struct Nearest
    {
      double distance, value;
      std::size_t fiber;
    };
    std::vector<Nearest> nearest;
    std::size_t          first = 0;
    for (std::size_t f = 0; f < all.size(); ++f)
      {
        Nearest best{std::numeric_limits<double>::max(), 0, f};
        const auto &n = all[f].nodes;
        for (std::size_t i = 0; i + 1 < n.size(); ++i)
          {
            const dealii::Point<3> a(n[i][0], n[i][1], n[i][2]), b(n[i + 1][0], n[i + 1][1], n[i + 1][2]);
            const double           t = std::clamp(((x - a) * (b - a)) / (b - a).norm_square(), 0.0, 1.0);
            const double           d = (x - (a + t * (b - a))).norm();
            if (d < best.distance)
              best = {d, (1 - t) * field[first + i] + t * field[first + i + 1], f};
          }
        nearest.push_back(best);
        first += n.size();
      }
    std::sort(nearest.begin(), nearest.end(), [](const Nearest &a, const Nearest &b) {
      return a.distance < b.distance || (a.distance == b.distance && a.fiber < b.fiber);
    });
    double sum = 0, weighted = 0;
    for (unsigned c = 0; c < std::min<std::size_t>(k, nearest.size()); ++c)
      {
        const double w = 1 / (nearest[c].distance * nearest[c].distance + 1e-8);
        sum += w;
        weighted += w * nearest[c].value;
      }
    return weighted / sum;
  }
} // namespace

TEST(FiberToTissue, SearchGivesTheNearestFibersOfABruteForceSearch)
{
  // 40 curved fibers, points inside the bundle, around it and far from it
  // (where the nearest fibers are those whose ends are nearest), for k = 1,
  // 4 and 9: the search over boxes must find the fibers that looking at
  // every segment of every fiber finds.
  const auto          all = curved_fibers(40);
  std::vector<double> field;
  for (std::size_t f = 0; f < all.size(); ++f)
    for (std::size_t i = 0; i < all[f].nodes.size(); ++i)
      field.push_back(std::sin(0.37 * f + 0.11 * i) + 0.01 * f);
  std::vector<dealii::Point<3>> points;
  for (int i = 0; i < 600; ++i)
    {
      const double scale = i < 400 ? 1.0 : 6.0; // the last 200 far out
      points.emplace_back(3 + scale * 4 * std::sin(1.3 * i), 1 + scale * 1.5 * std::cos(0.7 * i),
                          1.2 + scale * 1.5 * std::sin(2.9 * i + 1));
    }
  for (const unsigned k : {1u, 4u, 9u})
    {
      const coupling::FiberToTissue op(all, points, k);
      std::vector<double>           out;
      op.apply_to_all_nodes(field, out);
      for (std::size_t p = 0; p < points.size(); ++p)
        EXPECT_NEAR(out[p], brute_force_value(all, field, points[p], k), 1e-10) << "point " << p << ", k = " << k;
    }
}

TEST(FiberToTissue, TiesAreResolvedAsByTheExhaustiveSearch)
{
  // 4 x 4 fibers in 12 compartments (SER·12) and the Gauss points of 24 x
  // 4 x 4 cells: the middle points of a cell lie midway between fiber rows,
  // so that two fibers tie for the 4th place at many of them. The R-tree
  // search must choose the same fibers there as the exhaustive search, with
  // which the shipped results were computed (the other points agree to the
  // rounding of the weights' sums).
  const auto                    all   = box_fibers(4, 0.01, 12);
  const double                  xi[3] = {0.5 - 0.5 * std::sqrt(0.6), 0.5, 0.5 + 0.5 * std::sqrt(0.6)};
  std::vector<dealii::Point<3>> points;
  for (unsigned i = 0; i < 24; ++i)
    for (unsigned j = 0; j < 4; ++j)
      for (unsigned k = 0; k < 4; ++k)
        for (const double a : xi)
          for (const double b : xi)
            for (const double c : xi)
              points.emplace_back((i + a) * 0.5, (j + b) * 0.5, (k + c) * 0.5);
  const coupling::FiberToTissue boxes(all, points, 4, 1e-4, coupling::NearestFiberSearch::boxes),
    exhaustive(all, points, 4, 1e-4, coupling::NearestFiberSearch::exhaustive);
  EXPECT_EQ(boxes.needed_nodes(), exhaustive.needed_nodes());
  std::vector<double> field(boxes.n_nodes());
  for (std::size_t n = 0; n < field.size(); ++n)
    field[n] = std::sin(0.001 * n * n + 0.3 * n);
  std::vector<double> a, b;
  boxes.apply_to_all_nodes(field, a);
  exhaustive.apply_to_all_nodes(field, b);
  for (std::size_t p = 0; p < points.size(); ++p)
    EXPECT_NEAR(a[p], b[p], 1e-14) << "point " << p;
}

TEST(FiberToTissue, FiberDirectionFollowsCurvedFibersLikeABruteForceSearch)
{
  // a0(X) against the tangent of the nearest segment over all segments.
  const auto all = curved_fibers(40);
  const auto a0  = coupling::nearest_fiber_direction(all);
  for (int i = 0; i < 300; ++i)
    {
      const dealii::Point<3> x(3 + 3.5 * std::sin(1.7 * i), 1 + 1.2 * std::cos(0.9 * i), 1.2 + std::sin(2.3 * i));
      const auto expected = nearest_segment_tangent(all, x);
      const auto got = a0(x);
      // A point nearest to a node between two segments may take either one.
      EXPECT_GT(got * expected, 0.99) << "point " << i;
    }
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
