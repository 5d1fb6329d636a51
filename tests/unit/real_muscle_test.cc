// The built-in fusiform muscle (shape, tags, volume against the integral of
// its radius profile, the curved variant), the tendon material against its
// closed form, and a muscle-tendon body that is stress-free in its reference
// state with one continuous pressure.
#include <myocem/mechanics/fusiform_muscle.h>
#include <myocem/mechanics/quasi_static_solver.h>
#include <myocem/mechanics/tendon_material.h>

#include <deal.II/base/quadrature_lib.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q1.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/grid_tools.h>
#include <deal.II/grid/manifold_lib.h>
#include <deal.II/grid/tria.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>
#include <vector>

using namespace myocem;
using namespace myocem::mechanics;

namespace
{
  /// Volume of the material ids of @p mesh (MappingQ1), cm^3.
  std::map<unsigned, double> volumes(const dealii::Triangulation<3> &mesh)
  {
    std::map<unsigned, double> v;
    for (const auto &cell : mesh.active_cell_iterators())
      v[cell->material_id()] += cell->measure();
    return v;
  }

  /// ∫ π r(x)² dx over [a, b] (Simpson, fine).
  double spindle_volume(const FusiformMuscle &s, const double a, const double b)
  {
    const int    n = 20000;
    const double h = (b - a) / n;
    double       sum = 0;
    for (int i = 0; i <= n; ++i)
      {
        const double r = s.radius(a + i * h);
        sum += (i == 0 || i == n ? 1 : i % 2 ? 4 : 2) * M_PI * r * r;
      }
    return sum * h / 3;
  }
} // namespace

TEST(FusiformMuscle, TagsAndVolumesConvergeToTheSpindle)
{
  FusiformMuscle shape;
  const double   L = shape.belly_length, T = shape.tendon_length;
  const double   exact_muscle = spindle_volume(shape, T, T + L);
  const double   exact_tendon = 2 * M_PI * shape.tendon_radius * shape.tendon_radius * T;
  std::vector<double> errors;
  for (const unsigned r : {1u, 2u})
    {
      shape.refinements = r;
      dealii::Triangulation<3> mesh;
      make_fusiform_muscle(shape, mesh);
      const auto v = volumes(mesh);
      ASSERT_EQ(v.size(), 2u);
      errors.push_back(std::fabs(v.at(FusiformMuscle::muscle_volume) - exact_muscle) / exact_muscle);
      EXPECT_NEAR(v.at(FusiformMuscle::tendon_volume), exact_tendon, 0.1 * exact_tendon);
      // Surfaces: origin at x = 0, insertion at x = L + 2T, the rest free.
      std::set<unsigned> ids;
      for (const auto &cell : mesh.active_cell_iterators())
        for (const auto f : cell->face_indices())
          if (cell->face(f)->at_boundary())
            {
              const auto id = cell->face(f)->boundary_id();
              ids.insert(id);
              const double x = cell->face(f)->center()[0];
              if (id == FusiformMuscle::origin)
                EXPECT_NEAR(x, 0.0, 1e-12);
              else if (id == FusiformMuscle::insertion)
                EXPECT_NEAR(x, L + 2 * T, 1e-12);
              else
                {
                  EXPECT_EQ(id, FusiformMuscle::free_surface);
                  // On the spindle: within the chord error of a circle.
                  const auto  &c = cell->face(f)->center();
                  const double r = std::hypot(c[1], c[2]);
                  EXPECT_LE(r, shape.radius(c[0]) * (1 + 1e-9) + 1e-3);
                  EXPECT_GE(r, shape.radius(c[0]) * 0.9);
                }
            }
      EXPECT_EQ(ids, (std::set<unsigned>{0, 1, 2}));
      // Tendon cells only beyond the belly.
      for (const auto &cell : mesh.active_cell_iterators())
        {
          const double x = cell->center()[0];
          EXPECT_EQ(cell->material_id(), x < T || x > T + L ? FusiformMuscle::tendon_volume
                                                             : FusiformMuscle::muscle_volume);
        }
    }
  // The polygonal section approaches the circle as h^2: a quarter per refinement.
  std::printf("fusiform belly volume error %.3e (1 refinement), %.3e (2)\n", errors[0], errors[1]);
  EXPECT_LT(errors[1], 0.35 * errors[0]);
}

TEST(FusiformMuscle, CurvedVariantKeepsTheVolumeAndBends)
{
  FusiformMuscle shape;
  shape.refinements = 1;
  dealii::Triangulation<3> straight, curved;
  make_fusiform_muscle(shape, straight);
  shape.bend_radius = 6;
  make_fusiform_muscle(shape, curved);
  const auto a = volumes(straight), b = volumes(curved);
  // Bending about the centerline keeps the volume (∫ (R + y)/R dA = A).
  for (const auto &[id, v] : a)
    EXPECT_NEAR(b.at(id), v, 2e-3 * v) << id;
  // The ends turn: the insertion's centre lies off the axis, below it.
  dealii::Point<3> end;
  unsigned         n = 0;
  for (const auto &cell : curved.active_cell_iterators())
    for (const auto f : cell->face_indices())
      if (cell->face(f)->at_boundary() && cell->face(f)->boundary_id() == FusiformMuscle::insertion)
        end += cell->face(f)->center(), ++n;
  end /= n;
  // Half the length over the bend radius, about the middle x_mid.
  const double half  = shape.tendon_length + 0.5 * shape.belly_length;
  const double angle = half / shape.bend_radius;
  EXPECT_NEAR(end[1], shape.bend_radius * (std::cos(angle) - 1), 1e-3);
  EXPECT_NEAR(end[0], half + shape.bend_radius * std::sin(angle), 1e-3);
}

namespace
{
  /// The fusiform mesh as it was made before it had levels: deal.II's
  /// cylinder refined on its own manifolds (cylindrical hull, transfinite
  /// interior), every vertex then mapped onto the spindle.
  std::vector<std::array<double, 3>> mapped_refined_cylinder(const FusiformMuscle &shape)
  {
    dealii::Triangulation<3> cylinder;
    dealii::GridGenerator::subdivided_cylinder(cylinder, shape.cells_along, 1.0, 1.0);
    cylinder.set_all_manifold_ids(1);
    cylinder.set_all_manifold_ids_on_boundary(0, 0);
    cylinder.set_manifold(0, dealii::CylindricalManifold<3>(0));
    dealii::TransfiniteInterpolationManifold<3> interior;
    interior.initialize(cylinder);
    cylinder.set_manifold(1, interior);
    cylinder.refine_global(shape.refinements);
    std::vector<std::array<double, 3>> v;
    for (const auto &cell : cylinder.active_cell_iterators())
      for (const auto i : cell->vertex_indices())
        {
          const auto X = shape.from_cylinder(cell->vertex(i));
          v.push_back({{X[0], X[1], X[2]}});
        }
    return v;
  }

  /// The active cells' vertices of @p mesh, cell by cell.
  std::vector<std::array<double, 3>> cell_vertices(const dealii::Triangulation<3> &mesh)
  {
    std::vector<std::array<double, 3>> v;
    for (const auto &cell : mesh.active_cell_iterators())
      for (const auto i : cell->vertex_indices())
        v.push_back({{cell->vertex(i)[0], cell->vertex(i)[1], cell->vertex(i)[2]}});
    return v;
  }
} // namespace

// The mesh is the coarse spindle refined as a whole through the cylinder's
// manifolds, so that geometric multigrid has its levels; its cells must be
// those of the cylinder refined first and mapped afterwards, straight and
// bent, vertex by vertex in the same order.
TEST(FusiformMuscle, LevelsAreTheMappedRefinedCylinder)
{
  for (const double bend : {0.0, 6.0})
    for (const unsigned r : {0u, 1u, 2u})
      {
        FusiformMuscle shape;
        shape.refinements = r;
        shape.bend_radius = bend;
        dealii::Triangulation<3> mesh;
        make_fusiform_muscle(shape, mesh);
        EXPECT_EQ(mesh.n_levels(), r + 1);
        EXPECT_EQ(mesh.n_cells(0), 5 * shape.cells_along);
        // No manifold left, on any level: a later refinement keeps the edges straight.
        for (const auto &cell : mesh.cell_iterators())
          {
            EXPECT_TRUE(cell->manifold_id() == dealii::numbers::flat_manifold_id);
            for (const auto l : cell->line_indices())
              EXPECT_TRUE(cell->line(l)->manifold_id() == dealii::numbers::flat_manifold_id);
          }
        const auto expected = mapped_refined_cylinder(shape);
        const auto got      = cell_vertices(mesh);
        ASSERT_EQ(got.size(), expected.size());
        double largest = 0;
        for (std::size_t k = 0; k < got.size(); ++k)
          for (unsigned d = 0; d < 3; ++d)
            largest = std::max(largest, std::fabs(got[k][d] - expected[k][d]));
        EXPECT_LT(largest, 1e-12) << "bend " << bend << ", " << r << " refinements";
        // The map and its inverse.
        for (const auto &X : mesh.get_vertices())
          {
            const auto back = shape.from_cylinder(shape.to_cylinder(X));
            EXPECT_LT(back.distance(X), 1e-13);
          }
      }
}

TEST(TendonMaterial, UniaxialStressMatchesTheFiberLaw)
{
  TendonMaterial tendon;
  // Toe region, linear region (C^1 at lambda*), and no fiber stress in compression.
  for (const double l : {0.97, 1.0, 1.01, 1.02, 1.03, 1.05})
    {
      const double expected = tendon.shear * (l - 1 / (l * l)) + tendon.fiber_stress(l) / l;
      EXPECT_NEAR(tendon.uniaxial_nominal_stress(l), expected, 1e-9 * std::max(1.0, std::fabs(expected)));
      // The generic uniaxial stress of Material (from stress(): S22 gives
      // the pressure) agrees with the closed form.
      EXPECT_NEAR(tendon.Material::uniaxial_nominal_stress(l), expected, 1e-9 * std::max(1.0, std::fabs(expected)));
    }
  EXPECT_EQ(tendon.fiber_stress(0.99), 0.0);
  EXPECT_NEAR(tendon.fiber_stress(1.02), 2700 * (std::exp(46.4 * 0.02) - 1), 1e-9);
  const double h = 1e-7;
  EXPECT_NEAR(tendon.fiber_stress(1.03 + h) - tendon.fiber_stress(1.03), tendon.fiber_stress(1.03) - tendon.fiber_stress(1.03 - h),
              1e-6 * tendon.fiber_stress(1.03) * h * 1e3);
}

TEST(TendonMaterial, MuscleTendonBodyIsStressFreeInItsReferenceState)
{
  // The fusiform muscle with its tendons, no prestretch: with one
  // continuous pressure the shifted stresses vanish at F = I, so the first
  // residual is zero and the end force too.
  auto muscle = std::make_shared<TransverselyIsotropicMuscle>();
  QuasiStaticSolver::Parameters p;
  auto                          shape = std::make_shared<FusiformMuscle>();
  shape->refinements                  = 0;
  shape->cells_along                  = 4;
  p.fusiform                          = shape;
  p.clamped_ends                      = true;
  p.volume_materials[FusiformMuscle::tendon_volume] = std::make_shared<TendonMaterial>();
  p.fiber_direction = [](const dealii::Point<3> &) { return dealii::Tensor<1, 3>({1.0, 0.0, 0.0}); };
  QuasiStaticSolver solver(*muscle, p, MPI_COMM_WORLD);
  EXPECT_EQ(solver.solve_stretch(1.0), 0u);
  EXPECT_NEAR(solver.reaction_force(), 0.0, 1e-10);
  // Stretched by 2 %: the stiff tendons leave the stretch to the muscle
  // belly, so the body pulls harder than the same body made of muscle
  // alone, whose thin ends take much of the stretch.
  solver.solve_stretch(1.02);
  const double with_tendons = solver.reaction_force();
  p.volume_materials.clear();
  QuasiStaticSolver all_muscle(*muscle, p, MPI_COMM_WORLD);
  all_muscle.solve_stretch(1.02);
  std::printf("end force at 2 %% stretch: %.4g with tendons, %.4g all muscle (kPa cm^2)\n", with_tendons,
              all_muscle.reaction_force());
  EXPECT_GT(with_tendons, 1.2 * all_muscle.reaction_force());
}
