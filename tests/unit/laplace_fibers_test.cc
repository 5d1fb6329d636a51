// Fibers traced through a Laplace potential: straight in a box, circular
// arcs in a quarter annulus (converging with the mesh), evenly seeded, no
// node outside the body; the fiber file written and read back.
#include <myocem/base/input_error.h>
#include <myocem/fibers/laplace_fibers.h>
#include <myocem/mechanics/fusiform_muscle.h>

#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/grid_tools.h>
#include <deal.II/grid/tria.h>

#include <gtest/gtest.h>

#include "same_pieces.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>

using namespace myocem;
using namespace myocem::fibers;

namespace
{
  /// r in [1, 2] cm, angle in [0, pi/2], z in [0, 0.5]: colorized ids 2
  /// (angle 0) and 3 (angle pi/2). The mesh lines across the quarter are
  /// not radial (a radial mesh shares the symmetry of the solution: its
  /// streamlines would be exact circles whatever the potential between
  /// the lines).
  void quarter_annulus(dealii::Triangulation<3> &mesh, const unsigned n)
  {
    dealii::GridGenerator::subdivided_hyper_rectangle(mesh, {n, 2 * n, 1}, dealii::Point<3>(1, 0, 0),
                                                      dealii::Point<3>(2, 1, 0.5), true);
    dealii::GridTools::transform(
      [](const dealii::Point<3> &p) {
        const double angle = M_PI / 2 * (p[1] + 0.15 * std::sin(M_PI * p[1]) * (p[0] - 1));
        return dealii::Point<3>(p[0] * std::cos(angle), p[0] * std::sin(angle), p[2]);
      },
      mesh);
  }

  /// The largest distance of the fibers' nodes from the arcs of their seeds (cm).
  double arc_error(LaplaceFibers &laplace, const std::vector<Fiber> &fibers)
  {
    double worst = 0;
    for (std::size_t f = 0; f < fibers.size(); ++f)
      {
        const auto  &seed = laplace.seeds()[f];
        const double r    = std::hypot(seed[0], seed[1]);
        for (const auto &x : fibers[f].nodes)
          worst = std::max(worst, std::hypot(std::hypot(x[0], x[1]) - r, x[2] - seed[2]));
      }
    return worst;
  }
} // namespace

TEST(LaplaceFibers, BoxGivesStraightFibersOverTheWholeLength)
{
  const auto box = [](dealii::Triangulation<3> &mesh) {
    dealii::GridGenerator::subdivided_hyper_rectangle(mesh, {8, 2, 2}, dealii::Point<3>(0, 0, 0),
                                                      dealii::Point<3>(4, 1, 1), true);
  };
  LaplaceFibers::Parameters p;
  p.n_fibers = 16;
  p.ds       = 0.05;
  LaplaceFibers laplace(box, p);
  const auto    fibers = laplace.trace();
  ASSERT_EQ(fibers.size(), 16u);
  for (std::size_t f = 0; f < fibers.size(); ++f)
    {
      const auto &n = fibers[f].nodes;
      EXPECT_NEAR(n.front()[0], 0.0, 1e-4 * p.ds);
      EXPECT_NEAR(n.back()[0], 4.0, 1e-4 * p.ds);
      for (std::size_t i = 0; i < n.size(); ++i)
        {
          // Straight along x through the seed (the nodes are rounded to 1e-8 cm).
          EXPECT_NEAR(n[i][1], laplace.seeds()[f][1], 0.5e-8 + 1e-15);
          EXPECT_NEAR(n[i][2], laplace.seeds()[f][2], 0.5e-8 + 1e-15);
          EXPECT_EQ(n[i][1], n[0][1]);
          EXPECT_EQ(n[i][2], n[0][2]);
          if (i > 0)
            {
              EXPECT_LE(n[i][0] - n[i - 1][0], p.ds * (1 + 1e-9) + 1e-8);
              EXPECT_GE(n[i][0] - n[i - 1][0], 0.5 * p.ds * (1 - 1e-9) - 1e-8);
            }
        }
      // The junction in the band 0.45 < phi < 0.55: x within 0.2 cm of the middle.
      EXPECT_NEAR(fibers[f].nmj, 2.0, 0.2 + 1e-9);
      EXPECT_NEAR(laplace.direction(dealii::Point<3>(n[3][0], n[3][1], n[3][2]))[0], 1.0, 1e-10);
    }
  // 16 seeds on a 1 x 1 section: even cover (each Voronoi area within
  // 10 % of the mean; no point of the section farther than one mean
  // spacing from a seed).
  const auto &c = laplace.coverage();
  EXPECT_NEAR(c.area, 1.0, 0.02);
  EXPECT_LT(c.area_variation, 0.1);
  EXPECT_LT(c.covering_radius, c.mean_spacing);
}

TEST(LaplaceFibers, QuarterAnnulusFibersConvergeToCircularArcs)
{
  LaplaceFibers::Parameters p;
  p.origin    = 2;
  p.insertion = 3;
  p.n_fibers  = 6;
  p.ds        = 0.02;
  std::vector<double> errors;
  for (const unsigned n : {2u, 4u, 8u})
    {
      LaplaceFibers laplace([n](dealii::Triangulation<3> &mesh) { quarter_annulus(mesh, n); }, p);
      const auto    fibers = laplace.trace();
      ASSERT_EQ(fibers.size(), 6u);
      errors.push_back(arc_error(laplace, fibers));
      for (const auto &f : fibers)
        for (const auto &x : f.nodes)
          EXPECT_TRUE(laplace.in_muscle(dealii::Point<3>(x[0], x[1], x[2]))) << x[0] << ' ' << x[1] << ' ' << x[2];
      // Each fiber spans the quarter: from angle 0 to pi/2 (to the chords of the mesh).
      for (const auto &f : fibers)
        {
          EXPECT_LT(std::atan2(f.nodes.front()[1], f.nodes.front()[0]), 0.02);
          EXPECT_GT(std::atan2(f.nodes.back()[1], f.nodes.back()[0]), M_PI / 2 - 0.02);
        }
    }
  std::printf("quarter annulus: largest distance from the arcs %.3e / %.3e / %.3e cm (2 x 4, 4 x 8, 8 x 16 "
              "cells); orders %.2f, %.2f\n",
              errors[0], errors[1], errors[2], std::log2(errors[0] / errors[1]), std::log2(errors[1] / errors[2]));
  EXPECT_LT(errors[1], 0.35 * errors[0]); // at least second order: a quarter per halving
  EXPECT_LT(errors[2], 0.35 * errors[1]);
}

TEST(LaplaceFibers, MissingSurfaceIsRefused)
{
  LaplaceFibers::Parameters p;
  p.insertion = 7;
  EXPECT_THROW(LaplaceFibers([](dealii::Triangulation<3> &mesh) { dealii::GridGenerator::hyper_cube(mesh, 0, 1, true); },
                             p),
               InputError);
}

TEST(LaplaceFibers, FiberFileRoundTrip)
{
  LaplaceFibers::Parameters p;
  p.n_fibers = 3;
  p.ds       = 0.1;
  LaplaceFibers laplace(
    [](dealii::Triangulation<3> &mesh) {
      dealii::GridGenerator::subdivided_hyper_rectangle(mesh, {4, 1, 1}, dealii::Point<3>(0, 0, 0),
                                                        dealii::Point<3>(2, 1, 1), true);
    },
    p);
  auto          fibers = laplace.trace();
  fibers[1].motor_unit = 4;
  fibers[2].type       = 1;
  const auto path      = (std::filesystem::temp_directory_path() / "myocem_laplace_fibers.txt").string();
  write_fiber_file(path, fibers, "test");
  const auto back = read_fiber_file(path);
  ASSERT_EQ(back.size(), fibers.size());
  for (std::size_t f = 0; f < fibers.size(); ++f)
    {
      EXPECT_EQ(back[f].nodes, fibers[f].nodes);
      EXPECT_EQ(back[f].type, fibers[f].type);
      EXPECT_EQ(back[f].motor_unit, fibers[f].motor_unit);
      EXPECT_NEAR(back[f].nmj, fibers[f].nmj, 1e-12);
    }
  std::filesystem::remove(path);
}

TEST(LaplaceFibers, CurvedFusiformFibersFollowTheBendAndEndAtTheTendons)
{
  myocem::mechanics::FusiformMuscle shape;
  shape.refinements = 1;
  shape.bend_radius = 6;
  LaplaceFibers::Parameters p;
  p.muscle_volumes = {myocem::mechanics::FusiformMuscle::muscle_volume};
  p.n_fibers       = 20;
  p.ds             = 0.05;
  LaplaceFibers laplace([&](dealii::Triangulation<3> &mesh) { myocem::mechanics::make_fusiform_muscle(shape, mesh); },
                        p);
  const auto    fibers = laplace.trace();
  ASSERT_EQ(fibers.size(), 20u);
  // The belly spans the angles ±(L/2)/R about the middle x = T + L/2.
  const double half = 0.5 * shape.belly_length / shape.bend_radius, x_mid = shape.tendon_length + 0.5 * shape.belly_length;
  for (const auto &f : fibers)
    {
      for (const auto &x : f.nodes)
        ASSERT_TRUE(laplace.in_muscle(dealii::Point<3>(x[0], x[1], x[2])));
      // The ends lie on the tendon interfaces: at the angles ±half about
      // the bend's centre (x_mid, -R).
      for (const auto &[x, sign] : {std::pair{f.nodes.front(), -1.0}, std::pair{f.nodes.back(), 1.0}})
        EXPECT_NEAR(std::atan2(x[0] - x_mid, x[1] + shape.bend_radius), sign * half, 0.03);
      // The tangent at the ends turns with the bend.
      const auto  &a = f.nodes[f.nodes.size() - 2], &b = f.nodes.back();
      const double t[2] = {b[0] - a[0], b[1] - a[1]};
      EXPECT_GT((t[0] * std::cos(half) - t[1] * std::sin(half)) / std::hypot(t[0], t[1]), 0.97);
    }
}

TEST(LaplaceFibers, AnyFiberCountCoversTheSectionEvenly)
{
  // A disc-like section (the fusiform muscle's middle): 1, 7, 100 and 2 000
  // seeds. One seed sits near the centre; more seeds cover the section
  // with Voronoi areas within 10 % and no point farther than 1.1 mean
  // spacings from a seed (a hexagonal packing: 0.62).
  myocem::mechanics::FusiformMuscle shape;
  shape.refinements = 2;
  const auto fusiform = [&](dealii::Triangulation<3> &mesh) { myocem::mechanics::make_fusiform_muscle(shape, mesh); };
  LaplaceFibers::Parameters p;
  p.muscle_volumes = {myocem::mechanics::FusiformMuscle::muscle_volume};
  // MYOCEM_LAPLACE_SEEDS=100000 adds that count (minutes; doc/real_muscle.md).
  std::vector<unsigned> counts{1u, 7u, 100u, 2000u};
  if (const char *extra = std::getenv("MYOCEM_LAPLACE_SEEDS"))
    counts.push_back(unsigned(std::stoul(extra)));
  for (const unsigned n : counts)
    {
      p.n_fibers = n;
      LaplaceFibers laplace(fusiform, p);
      const auto   &seeds = laplace.place_seeds();
      const auto   &c     = laplace.coverage();
      ASSERT_EQ(seeds.size(), n);
      std::printf("%u seeds: area %.4f cm^2, area variation %.3f, covering radius %.3f mean spacings\n", n, c.area,
                  c.area_variation, c.covering_radius / c.mean_spacing);
      for (const auto &s : seeds)
        EXPECT_TRUE(laplace.in_muscle(s));
      if (n == 1)
        {
          EXPECT_LT(std::hypot(seeds[0][1], seeds[0][2]), 0.05);
          continue;
        }
      EXPECT_LT(c.area_variation, 0.1) << n;
      EXPECT_LT(c.covering_radius, 1.1 * c.mean_spacing) << n;
    }
}

TEST(LaplaceFibers, CatalogTracedInBlocksIsThatOfTheListOfAllFibers)
{
  // φ on a mesh over the ranks, each rank tracing a block of the seeds
  // through the others' cells: the fibers of one rank alone, and a catalog that keeps a block of
  // them with the same fibers, numbers, box and pieces as the list of all
  // (the unit filter runs this on 3 and 4 ranks), in few rounds of messages.
  const auto annulus = [](dealii::Triangulation<3> &mesh) { quarter_annulus(mesh, 3); };
  LaplaceFibers::Parameters p;
  p.n_fibers = 21;
  p.ds       = 0.02;
  p.refinements = 1;
  const auto laplace = std::make_shared<LaplaceFibers>(annulus, p, MPI_COMM_WORLD);
  auto       all     = laplace->trace();
  LaplaceFibers alone(annulus, p, MPI_COMM_SELF);
  const auto    serial = alone.trace();
  ASSERT_EQ(all.size(), serial.size());
  double worst = 0;
  for (std::size_t f = 0; f < all.size(); ++f)
    {
      ASSERT_EQ(all[f].nodes.size(), serial[f].nodes.size()) << f;
      for (std::size_t i = 0; i < all[f].nodes.size(); ++i)
        for (unsigned d = 0; d < 3; ++d)
          worst = std::max(worst, std::fabs(all[f].nodes[i][d] - serial[f].nodes[i][d]));
      worst = std::max(worst, std::fabs(all[f].nmj - serial[f].nmj));
    }
  // The nodes are rounded to 1e-8 cm: the same bits, or (odds of about
  // 2e-6 per coordinate) one rounding step apart.
  EXPECT_LE(worst, 1.000001e-8);
  // A streamline moves to the rank whose cells it enters, so that the
  // tracing takes a round of messages per crossing, not one per point of a
  // Runge–Kutta step in another rank's cells.
  std::size_t longest = 0;
  for (const auto &f : all)
    longest = std::max(longest, f.nodes.size());
  const std::size_t rounds = laplace->coverage().tracing_rounds;
  if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
    std::printf("traced in %zu rounds of messages; the longest fiber has %zu nodes\n", rounds, longest);
  // (Without the moves: 263 to 265 rounds on 2 to 8 ranks; with them 2 to 14,
  // and 2 to 3 since the ranks answer in their ghost cells and have a box
  // per coarse cell.)
  EXPECT_LT(rounds, longest / 2);
  for (auto &f : all)
    f.type = 1;
  const ListFiberCatalog    list(all);
  const LaplaceFiberCatalog catalog(laplace, 1, MPI_COMM_WORLD);
  const unsigned            rank  = dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD);
  const unsigned            ranks = dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD);
  EXPECT_EQ(catalog.n_known_fibers(), all.size() * (rank + 1) / ranks - all.size() * rank / ranks); // its block
  catalog.localize({list.bounding_box()}, {}, MPI_COMM_WORLD);          // every rank asks about every fiber
  EXPECT_EQ(catalog.n_known_fibers(), all.size());
  ASSERT_EQ(catalog.n_fibers(), all.size());
  EXPECT_EQ(catalog.n_nodes(), list.n_nodes());
  EXPECT_EQ(catalog.spacing(), list.spacing());
  EXPECT_EQ(catalog.bounding_box().get_boundary_points(), list.bounding_box().get_boundary_points());
  for (std::size_t f = 0; f < all.size(); ++f)
    {
      const auto x = catalog.fiber(f);
      EXPECT_EQ(x.nodes, all[f].nodes);
      EXPECT_EQ(x.nmj, all[f].nmj);
      EXPECT_EQ(x.type, 1u);
      EXPECT_EQ(catalog.first_node(f), list.first_node(f));
    }
  // Values at points of any rank: those of the rank alone.
  std::vector<dealii::Point<3>> points;
  for (unsigned k = 0; k < 7; ++k)
    {
      const double angle = 0.2 * k + 0.05 * rank, r = 1.1 + 0.13 * k;
      points.emplace_back(r * std::cos(angle), r * std::sin(angle), 0.07 * k);
    }
  points.emplace_back(5, 5, 5); // outside
  const auto got = laplace->values(points);
  for (std::size_t k = 0; k + 1 < points.size(); ++k)
    {
      EXPECT_EQ(got[k].where, LaplaceFibers::Value::muscle);
      EXPECT_NEAR(got[k].phi, alone.potential(points[k]), 1e-11);
      EXPECT_LT((laplace->directions({points[k]})[0] - alone.direction(points[k])).norm(), 1e-10);
    }
  EXPECT_EQ(got.back().where, LaplaceFibers::Value::outside);
  for (const double half : {0.1, 0.3, 0.8})
    for (const double angle : {0.2, 0.9, 1.4})
      {
        const dealii::Point<3>       c(1.5 * std::cos(angle), 1.5 * std::sin(angle), 0.25);
        const dealii::Tensor<1, 3>   d({half, half, half});
        expect_same_pieces(catalog, list, dealii::BoundingBox<3>(std::make_pair(c - d, c + d)));
      }
}

TEST(LaplaceFibers, GhostCellsAnswerWithTheOwnersBits)
{
  // A rank answers a point well inside one of its ghost cells from its own
  // cells, with the bits that the cell's owner gives: the same vertices,
  // the same unit point and φ's ghost values (the unit filter runs this on
  // 3 and 4 ranks).
  const MPI_Comm comm  = MPI_COMM_WORLD;
  const unsigned ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
  if (ranks < 2)
    GTEST_SKIP() << "needs several ranks";
  LaplaceFibers::Parameters p;
  p.refinements = 1;
  const LaplaceFibers laplace([](dealii::Triangulation<3> &mesh) { quarter_annulus(mesh, 3); }, p, comm);
  // A lattice over the annulus' box, its offsets keeping the points off the
  // cells' faces.
  std::vector<dealii::Point<3>> points;
  for (unsigned i = 0; i < 40; ++i)
    for (unsigned j = 0; j < 40; ++j)
      for (unsigned k = 0; k < 5; ++k)
        points.emplace_back(0.05 * (i + 0.3137), 0.05 * (j + 0.4159), 0.1 * (k + 0.2653));
  const auto inside = laplace.values(points); // collective, with the other ranks' answers
  // What this rank answers alone: φ and the direction, or NaN.
  std::vector<double> mine(4 * points.size(), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t i = 0; i < points.size(); ++i)
    try
      {
        mine[4 * i] = laplace.potential(points[i]);
        const auto a = laplace.direction(points[i]);
        for (unsigned d = 0; d < 3; ++d)
          mine[4 * i + 1 + d] = a[d];
      }
    catch (const RunError &)
      {}
  const auto  all         = dealii::Utilities::MPI::all_gather(comm, mine);
  std::size_t by_several  = 0, in_body = 0;
  for (std::size_t i = 0; i < points.size(); ++i)
    {
      unsigned answers = 0;
      for (unsigned r = 0; r < ranks; ++r)
        if (!std::isnan(all[r][4 * i]))
          {
            ++answers;
            for (unsigned q = 0; q < r; ++q)
              if (!std::isnan(all[q][4 * i]))
                {
                  for (unsigned c = 0; c < 4; ++c)
                    ASSERT_EQ(all[r][4 * i + c], all[q][4 * i + c])
                      << "point " << points[i] << ", ranks " << q << ", " << r;
                }
          }
      if (inside[i].where != LaplaceFibers::Value::outside)
        {
          ++in_body;
          EXPECT_GE(answers, 1u) << points[i]; // its owner at least
          if (!std::isnan(mine[4 * i]))
            {
              EXPECT_EQ(mine[4 * i], inside[i].phi) << points[i];
            }
        }
      else
        EXPECT_EQ(answers, 0u) << points[i];
      by_several += answers > 1;
    }
  // Off the faces only the owner's cells hold a point: so the points that
  // several ranks answer are those in ghost cells.
  EXPECT_GT(in_body, points.size() / 4);
  EXPECT_GT(by_several, in_body / 20);
  if (dealii::Utilities::MPI::this_mpi_process(comm) == 0)
    std::printf("%zu of %zu points in the body answered by several ranks\n", by_several, in_body);
}

namespace
{
  /// Traces the fibers of @p make with and without the ghost cells: the
  /// same fibers to the bit, in no more rounds of messages nor moves between
  /// the ranks; returns both coverages.
  std::pair<LaplaceFibers::Coverage, LaplaceFibers::Coverage>
  trace_with_and_without_ghost_cells(const LaplaceFibers::MeshMaker &make, LaplaceFibers::Parameters p,
                                     const char *what)
  {
    p.trace_in_ghost_cells = true;
    LaplaceFibers with(make, p, MPI_COMM_WORLD);
    p.trace_in_ghost_cells = false;
    LaplaceFibers without(make, p, MPI_COMM_WORLD);
    const auto    a = with.trace(), b = without.trace();
    EXPECT_EQ(a.size(), b.size()) << what;
    for (std::size_t f = 0; f < std::min(a.size(), b.size()); ++f)
      {
        EXPECT_EQ(a[f].nodes, b[f].nodes) << what << ", fiber " << f;
        EXPECT_EQ(a[f].nmj, b[f].nmj) << what << ", fiber " << f;
      }
    const auto &c_with = with.coverage(), &c_without = without.coverage();
    if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
      std::printf("%s: with the ghost cells %zu rounds and %zu moves, without %zu and %zu\n", what,
                  c_with.tracing_rounds, c_with.tracing_moves, c_without.tracing_rounds, c_without.tracing_moves);
    EXPECT_LE(c_with.tracing_rounds, c_without.tracing_rounds) << what;
    EXPECT_LE(c_with.tracing_moves, c_without.tracing_moves) << what;
    return {c_with, c_without};
  }
} // namespace

TEST(LaplaceFibers, GhostCellsKeepTheFibersInFewerRounds)
{
  // The same fibers, bit for bit, whether the ranks answer from their ghost
  // cells or from their owned cells alone, in no more rounds of messages
  // and moves between the ranks; on 8 ranks, whose subdomains the fusiform
  // muscle's fibers run along as well as across, in far fewer: a streamline
  // goes on through the cells around a rank's own and moves only where it
  // leaves them (unit/laplace_tracing.mpi-8; the unit filter also runs this
  // on 3 and 4 ranks, where p4est cuts the spindle across the fibers and
  // every crossing needs a move). In the quarter annulus streamlines leave
  // through the free surface: the exit is found by bisection, a round per
  // step where a point outside the body lies in another rank's box, and a
  // step that starts in a ghost cell goes on at the cell's owner, which has
  // fewer such boxes around it (on 3 ranks 2 rounds; 9 when the ghost
  // cell's rank asks).
  myocem::mechanics::FusiformMuscle shape;
  shape.cells_along = 10;
  shape.refinements = 1;
  LaplaceFibers::Parameters p;
  p.muscle_volumes = {myocem::mechanics::FusiformMuscle::muscle_volume};
  p.n_fibers       = 60;
  p.ds             = 0.05;
  const auto [with, without] = trace_with_and_without_ghost_cells(
    [&](dealii::Triangulation<3> &mesh) { myocem::mechanics::make_fusiform_muscle(shape, mesh); }, p, "fusiform");
  if (dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD) >= 8)
    {
      // (Measured: 5 rounds and 365 moves against 27 and 1 401.)
      EXPECT_LT(2 * with.tracing_rounds, without.tracing_rounds);
      EXPECT_LT(2 * with.tracing_moves, without.tracing_moves);
    }
  LaplaceFibers::Parameters q;
  q.n_fibers    = 21;
  q.ds          = 0.02;
  q.refinements = 1;
  trace_with_and_without_ghost_cells([](dealii::Triangulation<3> &mesh) { quarter_annulus(mesh, 3); }, q,
                                     "quarter annulus");
}
