// Fibers by number and by region (FiberCatalog), and what a rank builds
// from the fibers near its own points alone: the homogenization rows, the
// fiber direction and the fiber owners must be those of all fibers.
#include <myocem/coupling/fiber_ownership.h>
#include <myocem/coupling/fiber_to_tissue.h>
#include <myocem/fibers/fiber_catalog.h>
#include <myocem/fibers/motor_unit_catalog.h>
#include <myocem/base/input_error.h>

#include "nearest_segment.h"
#include "same_pieces.h"

#include <deal.II/base/mpi.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/grid/grid_generator.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <numeric>
#include <random>
#include <set>

using namespace myocem;

namespace
{
  fibers::BoxFibers box_of(const unsigned n_y, const unsigned n_z, const double ds, const unsigned compartments)
  {
    fibers::BoxFibers box;
    box.n_y            = n_y;
    box.n_z            = n_z;
    box.ds             = ds;
    box.n_compartments = compartments;
    return box;
  }

  /// Arcs about the z axis through a quarter annulus, 1 to 3 cm, at
  /// several heights: fibers that leave a box and come back into it.
  std::vector<fibers::Fiber> curved_fibers()
  {
    std::vector<fibers::Fiber> all;
    for (int r = 0; r < 5; ++r)
      for (int k = 0; k < 3; ++k)
        {
          fibers::Fiber f;
          const double  radius = 1 + 0.5 * r;
          for (int i = 0; i <= 60; ++i)
            {
              const double a = 1.5 * M_PI * i / 60; // three quarters of a circle
              f.nodes.push_back({{radius * std::cos(a), radius * std::sin(a), 0.3 * k}});
            }
          all.push_back(f);
        }
    return all;
  }

  /// The pieces of the fibers that meet @p box, by brute force: every
  /// segment tested, maximal runs of those that meet it.
  std::vector<std::tuple<std::size_t, std::size_t, std::size_t>> brute_force_pieces(
    const std::vector<fibers::Fiber> &all, const dealii::BoundingBox<3> &box)
  {
    std::vector<std::tuple<std::size_t, std::size_t, std::size_t>> out; // fiber, first node, node count
    const auto &[lo, hi] = box.get_boundary_points();
    for (std::size_t f = 0; f < all.size(); ++f)
      {
        const auto &x = all[f].nodes;
        std::size_t s = 0;
        while (s + 1 < x.size())
          {
            const auto meets = [&](const std::size_t i) {
              for (unsigned d = 0; d < 3; ++d)
                if (std::max(x[i][d], x[i + 1][d]) < lo[d] || std::min(x[i][d], x[i + 1][d]) > hi[d])
                  return false;
              return true;
            };
            if (!meets(s))
              {
                ++s;
                continue;
              }
            std::size_t e = s;
            while (e + 2 < x.size() && meets(e + 1))
              ++e;
            out.emplace_back(f, s, e - s + 2);
            s = e + 1;
          }
      }
    return out;
  }

  void expect_pieces_of_brute_force(const fibers::FiberCatalog &catalog, const std::vector<fibers::Fiber> &all,
                                    const dealii::BoundingBox<3> &box)
  {
    const auto expected = brute_force_pieces(all, box);
    const auto got      = catalog.pieces(box);
    ASSERT_EQ(got.size(), expected.size());
    for (std::size_t p = 0; p < got.size(); ++p)
      {
        const auto [f, first, n] = expected[p];
        EXPECT_EQ(got[p].fiber, f);
        EXPECT_EQ(got[p].first, first);
        EXPECT_EQ(got[p].first_global, catalog.first_node(f) + first);
        ASSERT_EQ(got[p].nodes.size(), n);
        for (std::size_t i = 0; i < n; ++i)
          EXPECT_EQ(got[p].nodes[i], all[f].nodes[first + i]);
      }
  }

  dealii::BoundingBox<3> random_box(std::mt19937 &g, const dealii::Point<3> &lo, const dealii::Point<3> &hi)
  {
    std::uniform_real_distribution<double> u(0, 1);
    dealii::Point<3>                       a, b;
    for (unsigned d = 0; d < 3; ++d)
      {
        const double s = lo[d] + (hi[d] - lo[d]) * u(g), t = lo[d] + (hi[d] - lo[d]) * u(g);
        a[d]           = std::min(s, t);
        b[d]           = std::max(s, t);
      }
    return dealii::BoundingBox<3>(std::make_pair(a, b));
  }
} // namespace

TEST(FiberCatalog, BoxCatalogMakesTheBoxFibersOneByOne)
{
  const auto                     box = box_of(5, 3, 0.07, 2);
  const auto                     all = fibers::make_box_fibers(box);
  const fibers::BoxFiberCatalog catalog(box);
  ASSERT_EQ(catalog.n_fibers(), all.size());
  std::size_t node = 0;
  for (std::size_t f = 0; f < all.size(); ++f)
    {
      const auto fiber = catalog.fiber(f);
      EXPECT_EQ(fiber.nodes, all[f].nodes); // the same arithmetic: equal to the last bit
      EXPECT_EQ(fiber.nmj, all[f].nmj);
      EXPECT_EQ(fiber.compartment, all[f].compartment);
      EXPECT_EQ(catalog.first_node(f), node);
      EXPECT_EQ(catalog.n_nodes(f), all[f].nodes.size());
      for (std::size_t i = 0; i < all[f].nodes.size(); ++i)
        EXPECT_EQ(catalog.fiber_of_node(node + i), f);
      node += all[f].nodes.size();
    }
  EXPECT_EQ(catalog.n_nodes(), node);
}

TEST(FiberCatalog, PiecesAreTheSegmentsThatMeetTheBox)
{
  std::mt19937 g(7);
  {
    const auto                     box = box_of(5, 3, 0.07, 2);
    const fibers::BoxFiberCatalog catalog(box);
    const auto                     all = fibers::make_box_fibers(box);
    for (int trial = 0; trial < 200; ++trial)
      expect_pieces_of_brute_force(catalog, all, random_box(g, dealii::Point<3>(-1, -0.5, -0.5),
                                                            dealii::Point<3>(13, 2.5, 2.5)));
    // A box on a node and a box that is a point between nodes.
    const auto &x = all[7].nodes[20];
    expect_pieces_of_brute_force(catalog, all, dealii::BoundingBox<3>(std::make_pair(
                                                 dealii::Point<3>(x[0], x[1], x[2]), dealii::Point<3>(x[0], x[1], x[2]))));
  }
  {
    const auto                      all = curved_fibers();
    const fibers::ListFiberCatalog catalog(all);
    for (int trial = 0; trial < 200; ++trial)
      expect_pieces_of_brute_force(catalog, all, random_box(g, dealii::Point<3>(-3.5, -3.5, -0.2),
                                                            dealii::Point<3>(3.5, 3.5, 0.8)));
  }
}

TEST(FiberCatalog, NearbyPiecesGiveTheRowsOfAllFibers)
{
  // Points in small regions, inside the fiber grid and beyond its edge
  // (where the nearest fibers are farther than the first margin), and
  // points between the two compartments of a series fiber.
  std::mt19937                           g(3);
  std::uniform_real_distribution<double> u(0, 1);
  const auto                             check = [&](const fibers::FiberCatalog &catalog,
                                                      const std::vector<fibers::Fiber> &all,
                                                      const dealii::Point<3> &lo, const dealii::Point<3> &hi) {
    std::vector<dealii::Point<3>> points;
    for (int i = 0; i < 60; ++i)
      points.emplace_back(lo[0] + (hi[0] - lo[0]) * u(g), lo[1] + (hi[1] - lo[1]) * u(g),
                          lo[2] + (hi[2] - lo[2]) * u(g));
    const coupling::FiberToTissue reference(all, points);
    const auto                    nearby = coupling::FiberToTissue::from_nearby_pieces(catalog, points);
    ASSERT_EQ(nearby->needed_nodes(), reference.needed_nodes());
    std::vector<double> values(catalog.n_nodes());
    for (auto &v : values)
      v = u(g);
    std::vector<double> a, b;
    reference.apply_to_all_nodes(values, a);
    nearby->apply_to_all_nodes(values, b);
    for (std::size_t p = 0; p < points.size(); ++p)
      EXPECT_NEAR(b[p], a[p], 1e-14) << "point " << p;
    // The region's pieces hold fewer nodes than the muscle, or the test
    // would not test the margin.
    std::size_t held = 0;
    for (const auto &piece : catalog.pieces(dealii::BoundingBox<3>(points)))
      held += piece.nodes.size();
    EXPECT_LT(held, catalog.n_nodes());
  };
  const auto                     box = box_of(6, 6, 0.1, 2);
  const fibers::BoxFiberCatalog catalog(box);
  const auto                     all = fibers::make_box_fibers(box);
  check(catalog, all, dealii::Point<3>(2, 0.6, 0.6), dealii::Point<3>(2.4, 0.9, 0.9));
  check(catalog, all, dealii::Point<3>(8, 1.9, 0), dealii::Point<3>(8.3, 2.0, 0.1)); // a corner, beyond the grid
  check(catalog, all, dealii::Point<3>(5.9, 1, 1), dealii::Point<3>(6.1, 1.2, 1.2)); // the compartments meet
  // Points along a diagonal (a partition cut on a diagonal): many cubes of
  // points whose pieces overlap and are merged.
  {
    const auto                     dense_box = box_of(16, 16, 0.1, 1);
    const fibers::BoxFiberCatalog catalog(dense_box);
    const auto                     all = fibers::make_box_fibers(dense_box);
    std::vector<dealii::Point<3>>  diagonal;
    for (int i = 0; i < 400; ++i)
      {
        const double s = u(g);
        diagonal.emplace_back(12 * s + 0.1 * u(g), 0.3 + 1.4 * s + 0.05 * u(g), 1.7 - 1.4 * s + 0.05 * u(g));
      }
    const coupling::FiberToTissue reference(all, diagonal);
    const auto                    nearby = coupling::FiberToTissue::from_nearby_pieces(catalog, diagonal);
    ASSERT_EQ(nearby->needed_nodes(), reference.needed_nodes());
    std::vector<double> values(catalog.n_nodes()), a, b;
    for (auto &v : values)
      v = u(g);
    reference.apply_to_all_nodes(values, a);
    nearby->apply_to_all_nodes(values, b);
    for (std::size_t p = 0; p < diagonal.size(); ++p)
      EXPECT_NEAR(b[p], a[p], 1e-14) << "point " << p;
    // Far fewer nodes than the diagonal's bounding box (nearly the whole
    // muscle) holds.
    EXPECT_LT(nearby->setup_geometry_bytes(), sizeof(fibers::Point) * catalog.n_nodes() / 4);
  }
  const auto                      arcs = curved_fibers();
  const fibers::ListFiberCatalog list(arcs);
  check(list, arcs, dealii::Point<3>(0.2, 1.2, 0), dealii::Point<3>(0.6, 1.6, 0.6));
  check(list, arcs, dealii::Point<3>(-0.3, -0.3, 0), dealii::Point<3>(0.3, 0.3, 0.6)); // the centre, far from all
}

TEST(FiberCatalog, DirectionFromNearbyPiecesIsThatOfAllFibers)
{
  // Against the tangent of the nearest segment of all fibers, by brute
  // force; also far outside the fibers (the cubes' margins grow) and at
  // the centre of the arcs.
  std::mt19937                           g(5);
  std::uniform_real_distribution<double> u(0, 1);
  const auto                             arcs   = curved_fibers();
  const auto                             nearby = coupling::nearest_fiber_direction(
    std::shared_ptr<const fibers::FiberCatalog>(std::make_shared<fibers::ListFiberCatalog>(arcs)));
  for (int i = 0; i < 500; ++i)
    {
      const dealii::Point<3> x(-5 + 10 * u(g), -5 + 10 * u(g), -0.5 + 1.5 * u(g));
      // A point nearest to a node between two segments may take either one.
      EXPECT_GT(nearby(x) * nearest_segment_tangent(arcs, x), 0.99) << x;
    }
  const auto box = box_of(4, 4, 0.1, 3);
  const auto cat = coupling::nearest_fiber_direction(std::make_shared<const fibers::BoxFiberCatalog>(box));
  for (int i = 0; i < 200; ++i)
    {
      const dealii::Point<3> x(-1 + 14 * u(g), -1 + 4 * u(g), -1 + 4 * u(g));
      EXPECT_EQ(cat(x), (dealii::Tensor<1, 3>({1.0, 0.0, 0.0}))) << x;
    }
}

// Also run on 3 and 4 ranks (tests/CMakeLists.txt).
TEST(FiberOwnership, DirectoryGivesTheOwnersOfTheWholeList)
{
  dealii::parallel::distributed::Triangulation<3> mesh(MPI_COMM_WORLD);
  dealii::GridGenerator::subdivided_hyper_rectangle(mesh, {6, 2, 2}, dealii::Point<3>(0, 0, 0),
                                                    dealii::Point<3>(12, 2, 2));
  mesh.refine_global(1);
  for (const unsigned compartments : {1u, 3u})
    {
      const auto                      box = box_of(5, 4, 0.25, compartments);
      const auto                      all = fibers::make_box_fibers(box);
      const fibers::BoxFiberCatalog  catalog(box);
      const auto                      expected = coupling::fiber_owners_by_subdomain(all, mesh, MPI_COMM_WORLD);
      const coupling::FiberOwnership ownership(catalog, coupling::FiberDistribution::subdomain, mesh, MPI_COMM_WORLD);
      const unsigned                  rank = dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD);
      std::vector<std::size_t>        mine, every;
      for (std::size_t f = 0; f < all.size(); ++f)
        {
          if (expected[f] == rank)
            mine.push_back(f);
          // Each rank asks for another subset, with repeats.
          if ((f + rank) % 3 != 0)
            every.push_back(f);
        }
      every.push_back(every.front());
      EXPECT_EQ(ownership.owned(), mine);
      const auto owners = ownership.owners_of(every);
      for (const auto f : every)
        EXPECT_EQ(owners.at(f), expected[f]) << "fiber " << f;
      EXPECT_EQ(owners.size(), std::set<std::size_t>(every.begin(), every.end()).size());
      // In blocks: the blocks of fiber_owners_in_blocks().
      const auto blocks = fibers::fiber_owners_in_blocks(all.size(), dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD));
      const coupling::FiberOwnership in_blocks(catalog, coupling::FiberDistribution::blocks, mesh, MPI_COMM_WORLD);
      for (const auto &[f, owner] : in_blocks.owners_of(every))
        EXPECT_EQ(owner, blocks[f]);
      // The directory holds a block of the fibers (4 B each), the owner
      // its own (8 B each), some n / P of either: not all of them.
      const std::size_t share = all.size() / dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD) + 2;
      EXPECT_LE(ownership.memory_consumption(), sizeof(ownership) + 2 * sizeof(std::vector<unsigned>) + 12 * share);
    }
}

TEST(FiberOwnership, NodeWorkFromTheCatalogIsThatOfAllFibers)
{
  dealii::parallel::distributed::Triangulation<3> mesh(MPI_COMM_WORLD);
  dealii::GridGenerator::subdivided_hyper_rectangle(mesh, {7, 3, 2}, dealii::Point<3>(0, 0, 0),
                                                    dealii::Point<3>(12, 2, 2));
  const auto box     = box_of(5, 4, 0.1, 2);
  const auto direct  = coupling::fiber_node_work(fibers::make_box_fibers(box), 0.03);
  const auto catalog = coupling::fiber_node_work(std::make_shared<const fibers::BoxFiberCatalog>(box), 0.03);
  double     total   = 0;
  for (const auto &cell : mesh.active_cell_iterators())
    {
      EXPECT_EQ(catalog(cell), direct(cell));
      total += catalog(cell);
    }
  EXPECT_GT(total, 0.03 * fibers::BoxFiberCatalog(box).n_nodes() - 1e-9); // every node counted (some twice, on faces)
}

namespace
{
  /// Arcs like curved_fibers(), @p nodes_per_fiber nodes each (several
  /// runs of the file catalog's tree), with varied types, junctions,
  /// compartments and motor units, written to a file of this rank's own.
  std::string write_long_arcs(const unsigned nodes_per_fiber, const std::string &name)
  {
    std::vector<fibers::Fiber> all;
    for (int r = 0; r < 5; ++r)
      for (int k = 0; k < 3; ++k)
        {
          fibers::Fiber f;
          const double  radius = 1 + 0.5 * r;
          for (unsigned i = 0; i < nodes_per_fiber; ++i)
            {
              const double a = 1.5 * M_PI * i / (nodes_per_fiber - 1);
              f.nodes.push_back({{radius * std::cos(a), radius * std::sin(a), 0.3 * k}});
            }
          f.type        = 1 + (r + k) % 2;
          f.compartment = k;
          f.motor_unit  = 3 * r + k;
          f.nmj         = (0.2 + 0.1 * r) * f.arc_lengths().back();
          all.push_back(f);
        }
    const std::string path =
      name + "_" + std::to_string(dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD)) + ".txt";
    fibers::write_fiber_file(path, all, "FiberCatalog test fibers");
    return path;
  }
} // namespace

TEST(FiberCatalog, FileCatalogReadsTheFibersOfTheListAgain)
{
  const std::string              path = write_long_arcs(400, "file_catalog_arcs");
  const auto                     all  = fibers::read_fiber_file(path);
  const fibers::ListFiberCatalog list(all);
  const fibers::FileFiberCatalog file(path);
  ASSERT_EQ(file.n_fibers(), all.size());
  EXPECT_EQ(file.n_nodes(), list.n_nodes());
  EXPECT_EQ(file.spacing(), list.spacing());
  EXPECT_EQ(file.bounding_box().get_boundary_points(), list.bounding_box().get_boundary_points());
  // Out of order, so that fibers come from the file and from the cache.
  for (const std::size_t f : {7, 0, 14, 7, 3, 14, 1, 2, 4, 5, 6, 8, 9, 10, 11, 12, 13})
    {
      const auto fiber = file.fiber(f);
      EXPECT_EQ(fiber.nodes, all[f].nodes);
      EXPECT_EQ(fiber.nmj, all[f].nmj);
      EXPECT_EQ(fiber.type, all[f].type);
      EXPECT_EQ(fiber.compartment, all[f].compartment);
      EXPECT_EQ(fiber.motor_unit, all[f].motor_unit);
      EXPECT_EQ(file.first_node(f), list.first_node(f));
      EXPECT_EQ(file.n_nodes(f), list.n_nodes(f));
    }
  for (std::size_t node = 0; node < list.n_nodes(); node += 37)
    EXPECT_EQ(file.fiber_of_node(node), list.fiber_of_node(node));
  std::mt19937 g(11);
  for (int trial = 0; trial < 200; ++trial)
    expect_pieces_of_brute_force(file, all, random_box(g, dealii::Point<3>(-3.5, -3.5, -0.2),
                                                       dealii::Point<3>(3.5, 3.5, 0.8)));
  std::remove(path.c_str());
}

TEST(FiberCatalog, FileCatalogHoldsNoNodesOnceBuilt)
{
  // Four times the nodes: the list grows by their 24 B each and more, the
  // file's index by a box per 128 of them, below 1 B per node.
  const std::string sparse = write_long_arcs(200, "file_catalog_sparse"), dense = write_long_arcs(800, "file_catalog_dense");
  const fibers::ListFiberCatalog list_sparse(fibers::read_fiber_file(sparse)), list_dense(fibers::read_fiber_file(dense));
  const fibers::FileFiberCatalog file_sparse(sparse), file_dense(dense);
  const double added_nodes = double(list_dense.n_nodes() - list_sparse.n_nodes());
  EXPECT_GE((list_dense.memory_consumption() - list_sparse.memory_consumption()) / added_nodes,
            sizeof(fibers::Point));
  EXPECT_LT((file_dense.memory_consumption() - file_sparse.memory_consumption()) / added_nodes, 1.0);
  EXPECT_LT(10 * file_dense.memory_consumption(), list_dense.memory_consumption());
  std::remove(sparse.c_str());
  std::remove(dense.c_str());
}

TEST(FiberCatalog, FileCatalogNamesTheLineOfABadNode)
{
  const std::string path = "file_catalog_bad_" +
                           std::to_string(dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD)) + ".txt";
  {
    std::ofstream out(path);
    out << "fiber type=2\n0 0 0\n1 0 0\nfiber\n0 1 0\n1 x 0\n";
  }
  try
    {
      fibers::FileFiberCatalog catalog(path);
      ADD_FAILURE() << "a bad node was accepted";
    }
  catch (const InputError &e)
    {
      EXPECT_NE(std::string(e.what()).find(path + ":6:"), std::string::npos) << e.what();
    }
  std::remove(path.c_str());
}

namespace
{
  /// A file that rank 0 writes and every rank then reads (its name).
  std::string shared_file(const std::string &name, const std::string &text)
  {
    if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
      {
        std::ofstream out(name);
        out << text;
      }
    MPI_Barrier(MPI_COMM_WORLD);
    return name;
  }

  /// The catalog read in shares by all ranks against the one that one
  /// reader made of the whole file: the same numbers, fibers and pieces.
  void expect_same_catalogs(const fibers::FileFiberCatalog &shared, const fibers::FileFiberCatalog &one)
  {
    // Every rank asks about every fiber: it first takes them all.
    shared.localize({one.bounding_box()}, {}, MPI_COMM_WORLD);
    EXPECT_EQ(shared.n_known_fibers(), one.n_fibers());
    ASSERT_EQ(shared.n_fibers(), one.n_fibers());
    EXPECT_EQ(shared.n_nodes(), one.n_nodes());
    EXPECT_EQ(shared.spacing(), one.spacing());
    EXPECT_EQ(shared.bounding_box().get_boundary_points(), one.bounding_box().get_boundary_points());
    for (std::size_t f = 0; f < one.n_fibers(); ++f)
      {
        EXPECT_EQ(shared.first_node(f), one.first_node(f));
        EXPECT_EQ(shared.n_nodes(f), one.n_nodes(f));
        const auto a = shared.fiber(f), b = one.fiber(f);
        EXPECT_EQ(a.nodes, b.nodes);
        EXPECT_EQ(a.nmj, b.nmj);
        EXPECT_EQ(a.type, b.type);
        EXPECT_EQ(a.motor_unit, b.motor_unit);
      }
    std::mt19937 g(5);
    const auto   whole    = one.bounding_box();
    const auto  &[lo, hi] = whole.get_boundary_points();
    for (int trial = 0; trial < 100; ++trial)
      expect_same_pieces(shared, one, random_box(g, lo + (lo - hi) * 0.1, hi + (hi - lo) * 0.1));
  }

  /// The InputError message of reading @p path in shares ("" if none).
  std::string error_reading_in_shares(const std::string &path)
  {
    try
      {
        fibers::FileFiberCatalog catalog(path, MPI_COMM_WORLD);
      }
    catch (const InputError &e)
      {
        return e.what();
      }
    return "";
  }
} // namespace

TEST(FiberCatalog, FileCatalogReadInSharesIsThatOfOneReader)
{
  // 15 fibers of 400 nodes: on 3 and 4 ranks the shares end inside fibers
  // and inside lines.
  std::string path;
  if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
    path = write_long_arcs(400, "file_catalog_shares");
  path = dealii::Utilities::MPI::broadcast(MPI_COMM_WORLD, path, 0);
  expect_same_catalogs(fibers::FileFiberCatalog(path, MPI_COMM_WORLD), fibers::FileFiberCatalog(path));
  MPI_Barrier(MPI_COMM_WORLD);
  if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
    std::remove(path.c_str());
}

TEST(FiberCatalog, FileCatalogReadInSharesOfATinyFile)
{
  // Fewer bytes per share than a line has: most shares hold no `fiber`
  // line, one fiber's nodes lie in several shares, comments and blank lines
  // come first.
  const std::string path = shared_file("file_catalog_tiny.txt", "# two fibers\n\nfiber type=1 junction=0.25\n0 0 0\n"
                                                                "1 0 0\n2 0.5 0 # a comment\nfiber\n0 1 0\n1 1 0\n");
  const fibers::FileFiberCatalog shared(path, MPI_COMM_WORLD), one(path);
  EXPECT_EQ(one.n_fibers(), 2u);
  EXPECT_EQ(one.n_nodes(), 5u);
  expect_same_catalogs(shared, one);
  MPI_Barrier(MPI_COMM_WORLD);
  if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
    std::remove(path.c_str());
}

TEST(FiberCatalog, FileCatalogReadInSharesNamesTheLineOfABadNodeOnEveryRank)
{
  // A bad node near the end (read by the last share's reader), and one near
  // the start of a file whose later shares are good: every rank throws,
  // with the line counted from the start of the file.
  const int   n_good = 40; // fibers of three lines each
  std::string good;
  for (int f = 0; f < n_good; ++f)
    good += "fiber type=2\n" + std::to_string(f) + " 0 0\n" + std::to_string(f) + " 1 0\n";
  const std::string late  = shared_file("file_catalog_bad_late.txt", good + "fiber\n0 1 0\n1 x 0\n");
  const std::string early = shared_file("file_catalog_bad_early.txt", "fiber\n0 0 0\n0 0 0\n" + good);
  const std::string none  = shared_file("file_catalog_no_fibers.txt", "# nothing\n\n");
  const std::string e_late = error_reading_in_shares(late), e_early = error_reading_in_shares(early),
                    e_none = error_reading_in_shares(none);
  EXPECT_NE(e_late.find(late + ":" + std::to_string(3 * n_good + 3) + ":"), std::string::npos) << e_late;
  EXPECT_NE(e_early.find(early + ":3: a node repeats"), std::string::npos) << e_early;
  EXPECT_NE(e_none.find("no fibers"), std::string::npos) << e_none;
  MPI_Barrier(MPI_COMM_WORLD);
  if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
    for (const auto &p : {late, early, none})
      std::remove(p.c_str());
}

namespace
{
  /// 0, 1, ..., n - 1.
  std::vector<std::size_t> all_numbers(const std::size_t n)
  {
    std::vector<std::size_t> numbers(n);
    std::iota(numbers.begin(), numbers.end(), std::size_t(0));
    return numbers;
  }

  /// Every fiber of @p catalog against @p all (geometry, unit, type).
  void expect_fibers(const fibers::FiberCatalog &catalog, const std::vector<fibers::Fiber> &all)
  {
    ASSERT_EQ(catalog.n_fibers(), all.size());
    for (std::size_t f = 0; f < all.size(); ++f)
      {
        const auto x = catalog.fiber(f);
        EXPECT_EQ(x.nodes, all[f].nodes);
        EXPECT_EQ(x.nmj, all[f].nmj);
        EXPECT_EQ(x.motor_unit, all[f].motor_unit) << f;
        EXPECT_EQ(x.type, all[f].type) << f;
        EXPECT_EQ(x.compartment, all[f].compartment);
      }
  }
} // namespace

TEST(FiberCatalog, MotorUnitCatalogGivesTheTerritoriesOfAllFibersWithoutTheirNodes)
{
  // 12 x 12 box fibers in 2 compartments, 15 units: the territories from
  // the junction points that the ranks share are those of the list of all
  // fibers, whatever the rank count (the unit filter runs this on 3 and 4).
  fibers::MotorNeuronPool::Parameters p;
  p.n_units = 15;
  p.seed    = 3;
  const fibers::MotorNeuronPool pool(p);
  const auto                    box = box_of(12, 12, 0.02, 2);
  auto                          all = fibers::make_box_fibers(box);
  pool.assign_territories(all);
  const auto base = std::make_shared<const fibers::BoxFiberCatalog>(box);
  const fibers::MotorUnitFiberCatalog catalog(base, pool, MPI_COMM_WORLD);
  expect_fibers(catalog, all);
  std::set<unsigned> units;
  for (const auto &f : all)
    units.insert(f.motor_unit);
  EXPECT_EQ(units.size(), p.n_units);
  EXPECT_EQ(catalog.n_nodes(), base->n_nodes());
  // On top of the base catalog a tree of cuts (a few nodes per unit) and
  // the units' types: nothing per fiber, no node.
  EXPECT_LE(catalog.memory_consumption() - base->memory_consumption(), sizeof(catalog) + 2 * 64 * p.n_units);
  const auto bigger = std::make_shared<const fibers::BoxFiberCatalog>(box_of(40, 40, 0.02, 2));
  const fibers::MotorUnitFiberCatalog with_more_fibers(bigger, pool, MPI_COMM_WORLD);
  EXPECT_EQ(with_more_fibers.memory_consumption() - bigger->memory_consumption(),
            catalog.memory_consumption() - base->memory_consumption());
  const fibers::ListFiberCatalog list(all);
  EXPECT_LT(20 * catalog.memory_consumption(), list.memory_consumption());
}

TEST(FiberCatalog, MotorUnitCatalogOverAFiberFileIsThatOfTheFileReadWhole)
{
  std::string path;
  if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
    path = write_long_arcs(60, "motor_unit_catalog_arcs");
  path = dealii::Utilities::MPI::broadcast(MPI_COMM_WORLD, path, 0);
  fibers::MotorNeuronPool::Parameters p;
  p.n_units = 4;
  const fibers::MotorNeuronPool pool(p);
  auto                          all = fibers::read_fiber_file(path);
  pool.assign_territories(all);
  const fibers::MotorUnitFiberCatalog catalog(std::make_shared<const fibers::FileFiberCatalog>(path, MPI_COMM_WORLD),
                                              pool, MPI_COMM_WORLD);
  catalog.localize({}, all_numbers(all.size()), MPI_COMM_WORLD); // every fiber, by number
  expect_fibers(catalog, all);
  MPI_Barrier(MPI_COMM_WORLD);
  if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
    std::remove(path.c_str());
}

TEST(FiberCatalog, FileCatalogRankKnowsOnlyItsBlockAndTheFibersNearItsRegion)
{
  // 12 straight fibers per rank, stacked in z (0.1 cm apart); rank r asks
  // about the slab of the blocks of rank P - 1 - r. It knows its block (12)
  // and the fibers through that slab (12), whatever the rank count: no
  // record, number or box per fiber of the muscle.
  const unsigned rank = dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD);
  const unsigned P    = dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD);
  const unsigned per  = 12;
  std::vector<fibers::Fiber> all(per * P);
  for (std::size_t f = 0; f < all.size(); ++f)
    for (unsigned i = 0; i <= 200; ++i)
      all[f].nodes.push_back({{0.01 * i, 0.5, 0.1 * (f + 0.5)}});
  std::string path;
  if (rank == 0)
    {
      path = "file_catalog_slabs.txt";
      fibers::write_fiber_file(path, all, "FiberCatalog test fibers in slabs");
    }
  path = dealii::Utilities::MPI::broadcast(MPI_COMM_WORLD, path, 0);
  const fibers::ListFiberCatalog list(all);
  const fibers::FileFiberCatalog file(path, MPI_COMM_WORLD);
  EXPECT_EQ(file.n_known_fibers(), per); // its block alone
  const unsigned               other = P - 1 - rank;
  const dealii::BoundingBox<3> slab(
    std::make_pair(dealii::Point<3>(-0.1, 0, 0.1 * per * other + 0.01), dealii::Point<3>(2.1, 1, 0.1 * per * (other + 1) - 0.01)));
  file.localize({slab}, {}, MPI_COMM_WORLD);
  EXPECT_EQ(file.n_known_fibers(), other == rank ? per : 2 * per);
  EXPECT_FALSE(file.beyond_regions());
  expect_same_pieces(file, list, slab);
  expect_same_pieces(file, list, dealii::BoundingBox<3>(std::make_pair(dealii::Point<3>(0.5, 0.4, 0.1 * per * other + 0.2),
                                                                     dealii::Point<3>(0.7, 0.6, 0.1 * per * other + 0.4))));
  for (std::size_t f = per * other; f < per * (other + 1); ++f)
    {
      EXPECT_EQ(file.fiber(f).nodes, all[f].nodes);
      EXPECT_EQ(file.first_node(f), list.first_node(f));
      EXPECT_EQ(file.fiber_of_node(list.first_node(f) + 7), f);
    }
  EXPECT_FALSE(file.beyond_regions());
  if (P > 2 && other != rank)
    {
      // Asked beyond the slab, it says so; asked about a fiber it does not
      // know, it refuses.
      const dealii::Tensor<1, 3>   half_cm({0.0, 0.0, 0.5});
      const dealii::BoundingBox<3> taller(std::make_pair(dealii::Point<3>(slab.get_boundary_points().first - half_cm),
                                                         dealii::Point<3>(slab.get_boundary_points().second + half_cm)));
      file.pieces(taller);
      EXPECT_TRUE(file.beyond_regions());
      unsigned q = 0; // a block that is neither its own nor the slab's
      while (q == rank || q == other)
        ++q;
      EXPECT_THROW(file.fiber(per * q), std::logic_error);
      EXPECT_THROW(file.first_node(per * q + 1), std::logic_error);
    }
  // A fiber asked for by number comes from its block rank.
  const std::size_t wanted = (per * (rank + 2) + 3) % (per * P);
  file.localize({slab}, {wanted}, MPI_COMM_WORLD);
  EXPECT_FALSE(file.beyond_regions());
  EXPECT_EQ(file.fiber(wanted).nodes, all[wanted].nodes);
  EXPECT_EQ(file.n_nodes(wanted), all[wanted].nodes.size());
  MPI_Barrier(MPI_COMM_WORLD);
  if (rank == 0)
    std::remove(path.c_str());
}
