// The extracellular potential of one straight fiber in a large volume
// conductor against the analytic potential of its line source (sum of the
// point currents at its nodes in an infinite medium), isotropic and
// anisotropic (coordinate scaling), on graded meshes of two resolutions:
// the error must fall with the mesh and be within 5 % at 5-20 mm.
#include <myocem/emg/electrodes.h>
#include <myocem/emg/emg_recorder.h>
#include <myocem/emg/volume_conductor.h>

#include <deal.II/base/mpi.h>
#include <deal.II/grid/grid_generator.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <iostream>

namespace
{
  using dealii::Point;

  /// Steps from the fiber outwards: h0 growing by q until @p extent, mirrored.
  std::vector<double> graded(const double h0, const double q, const double extent)
  {
    std::vector<double> half;
    double              covered = 0, h = h0;
    while (covered < extent)
      {
        half.push_back(h);
        covered += h;
        h *= q;
      }
    half.back() -= covered - extent;
    std::vector<double> steps(half.rbegin(), half.rend());
    steps.insert(steps.end(), half.begin(), half.end());
    return steps;
  }

  struct Fiber
  {
    std::vector<std::size_t> offsets{0};
    std::vector<Point<3>>    nodes;
    std::vector<double>      vm, current;
  };

  /// A 6 cm fiber along x at y = z = 0 with an action potential (a smooth
  /// bump of Vm, 1/e half width 2.5 mm) centred at x = 3 cm.
  Fiber make_fiber()
  {
    Fiber f;
    for (int k = 0; k <= 600; ++k)
      {
        const double x = 0.01 * k;
        f.nodes.emplace_back(x, 0, 0);
        f.vm.push_back(-80 + 110 * std::exp(-std::pow((x - 3) / 0.25, 2)));
      }
    f.offsets.push_back(f.nodes.size());
    // G = sigma_i A of a fiber of 40 um radius and 3.828 mS/cm.
    myocem::emg::transmembrane_currents(f.offsets, f.nodes, f.vm, 3.828 * M_PI * 0.004 * 0.004, f.current);
    return f;
  }

  /// The line source's potential in an infinite medium with conductivity
  /// sigma_x along the fiber and sigma_t across (mV).
  double analytic(const Fiber &f, const Point<3> &x, const double sx, const double st)
  {
    double phi = 0;
    for (std::size_t k = 0; k < f.nodes.size(); ++k)
      {
        const auto d = x - f.nodes[k];
        phi += f.current[k] / std::sqrt(d[0] * d[0] / sx + (d[1] * d[1] + d[2] * d[2]) / st);
      }
    return phi / (4 * M_PI * std::sqrt(sx * st * st));
  }

  /// Largest relative error at the electrodes on a graded mesh (2 mm at the
  /// fiber) refined @p refinements times.
  double largest_error(const Fiber &fiber, const unsigned refinements, const double sx, const double st,
                       const std::vector<Point<3>> &electrodes)
  {
    dealii::parallel::distributed::Triangulation<3> tria(MPI_COMM_WORLD);
    const double                                    extent = 10;
    // Uniform cells of h0 along the fiber, growing by 20 % a cell outside
    // it and away from it.
    const double        h0 = 0.2, q = 1.2;
    const auto          side = graded(h0, q, extent);
    // In scaled coordinates (x / sqrt(sigma_x), y / sqrt(sigma_t)) the ends
    // are as far from the fiber as the sides.
    const double        extent_x = extent * std::sqrt(sx / st);
    const auto          ends     = graded(h0, q, extent_x);
    std::vector<double> x(ends.begin(), ends.begin() + ends.size() / 2);
    x.insert(x.end(), std::size_t(std::lround(6 / h0)), h0);
    x.insert(x.end(), ends.begin() + ends.size() / 2, ends.end());
    std::vector<std::vector<double>> steps{x, side, side};
    dealii::GridGenerator::subdivided_hyper_rectangle(tria, steps, Point<3>(-extent_x, -extent, -extent),
                                                      Point<3>(extent_x + 6, extent, extent));
    tria.refine_global(refinements);
    for (auto &cell : tria.active_cell_iterators())
      cell->set_material_id(myocem::emg::Material::muscle);
    myocem::emg::Conductivities sigma;
    sigma.intracellular_along  = 0;
    sigma.intracellular_across = 0;
    sigma.extracellular_along  = sx;
    sigma.extracellular_across = st;
    myocem::emg::VolumeConductor conductor(tria, sigma, dealii::Tensor<1, 3>({1., 0., 0.}),
                                           Point<3>(-extent_x, -extent, -extent), 1e-10);
    conductor.set_line_sources(fiber.nodes);
    conductor.set_probe_points(electrodes);
    conductor.solve_line_sources(fiber.current);
    const auto values = conductor.probe_values();
    double     worst  = 0;
    for (std::size_t i = 0; i < electrodes.size(); ++i)
      {
        const double exact = analytic(fiber, electrodes[i], sx, st);
        const double error = std::fabs(values[i] - exact) / std::fabs(exact);
        std::cout << "  " << tria.n_global_active_cells() << " cells, electrode (" << electrodes[i] << "): " << values[i] << " mV, analytic "
                  << exact << " mV, error " << 100 * error << " %" << std::endl;
        worst = std::max(worst, error);
      }
    return worst;
  }

  std::vector<Point<3>> electrodes()
  {
    // Above the action potential, 5 to 20 mm from the fiber, in y, z and diagonally.
    return {Point<3>(3, 0.5, 0), Point<3>(3, 1.0, 0), Point<3>(3, 0, 1.5), Point<3>(3, 2.0, 0),
            Point<3>(3, 0.7071, 0.7071), Point<3>(3.5, 1.0, 0)};
  }

  void check_convergence(const double sx, const double st)
  {
    const Fiber fiber = make_fiber();
    // The currents of a fiber add up to zero (no current through its ends).
    double sum = 0, largest = 0;
    for (const double i : fiber.current)
      {
        sum += i;
        largest = std::max(largest, std::fabs(i));
      }
    EXPECT_LT(std::fabs(sum), 1e-12 * largest);
    // MYOCEM_EMG_LEVELS=3 adds a third mesh (doc/emg.md's table).
    const char    *levels_text = std::getenv("MYOCEM_EMG_LEVELS");
    const unsigned levels      = levels_text ? std::max(2, std::atoi(levels_text)) : 2;
    std::vector<double> errors;
    for (unsigned r = 0; r < levels; ++r)
      {
        errors.push_back(largest_error(fiber, r, sx, st, electrodes()));
        std::cout << "refinements " << r << ": largest error " << 100 * errors.back() << " %" << std::endl;
      }
    EXPECT_LT(errors[1], 0.5 * errors[0]);
    EXPECT_LT(errors[1], 0.05);
  }
} // namespace

TEST(VolumeConductor, LineSourceOfAStraightFiberIsotropic)
{
  check_convergence(5.0, 5.0);
}

TEST(VolumeConductor, LineSourceOfAStraightFiberAnisotropic)
{
  check_convergence(5.0, 1.0);
}

TEST(Electrodes, ChannelsOfAGrid)
{
  myocem::emg::ElectrodeLayout layout;
  layout.rows    = 3;
  layout.columns = 2;
  EXPECT_EQ(layout.channel_names().size(), 6u + 4u + 2u);
  const auto ch = layout.channels({1, 2, 4, 8, 16, 32});
  EXPECT_DOUBLE_EQ(ch[6], 4 - 1);       // sd r0 c0
  EXPECT_DOUBLE_EQ(ch[9], 32 - 8);      // sd r1 c1
  EXPECT_DOUBLE_EQ(ch[10], 16 - 8 + 1); // dd r1 c0
  EXPECT_DOUBLE_EQ(ch[11], 32 - 16 + 2);
}

TEST(Electrodes, GridPositionsOnTheFaces)
{
  // A 3 x 2 grid at 1 cm centred at x = 5, across = 1 on a 10 x 2 x 3 cm box
  // with a 0.5 cm fat layer: on top rows go along x, columns along y.
  myocem::emg::ElectrodeLayout layout;
  layout.rows    = 3;
  layout.columns = 2;
  layout.spacing = 1;
  layout.along   = 5;
  layout.across  = 1;
  const std::array<double, 3> box{{10, 2, 3}};
  auto                        p = layout.points(box, 0.5);
  ASSERT_EQ(p.size(), 6u);
  EXPECT_DOUBLE_EQ(p[0][0], 4);
  EXPECT_DOUBLE_EQ(p[0][1], 0.5);
  EXPECT_DOUBLE_EQ(p[0][2], 3.5);
  EXPECT_DOUBLE_EQ(p[5][0], 6);
  EXPECT_DOUBLE_EQ(p[5][1], 1.5);
  // Turned: rows follow each other across the fibers.
  layout.rows_along_fibers = false;
  p                        = layout.points(box, 0.5);
  EXPECT_DOUBLE_EQ(p[0][0], 4.5);
  EXPECT_DOUBLE_EQ(p[0][1], 0);
  EXPECT_DOUBLE_EQ(p[5][0], 5.5);
  EXPECT_DOUBLE_EQ(p[5][1], 2);
  // On the front face the columns go along z, y is the skin's.
  layout.face = myocem::emg::ElectrodeLayout::Face::front;
  p           = layout.points(box, 0.5);
  EXPECT_DOUBLE_EQ(p[0][1], -0.5);
  EXPECT_DOUBLE_EQ(p[0][2], 0);
}
