// The fiber direction from a mesh data field: read per hexahedron from the
// Gmsh file, matched to the cells whatever order GridIn gives them, and the
// same solution as the equivalent function of position.
#include <myocem/base/input_error.h>
#include <myocem/mechanics/gmsh_element_data.h>
#include <myocem/mechanics/material.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <memory>

using namespace myocem::mechanics;

namespace
{
  // meshes/specimen_4x2x2_turning_fibers.msh: 4 x 2 x 2 cells of 1 cm on the
  // 4 x 2 x 2 cm specimen, a0 = (cos t, sin t, 0), t = 30 deg (i + 1/2) / 4 in
  // the i-th layer along x.
  const std::string mesh = MYOCEM_SOURCE_DIR "/meshes/specimen_4x2x2_turning_fibers.msh";
  double            angle(const double x) { return M_PI / 6 * (std::floor(x) + 0.5) / 4; }

  QuasiStaticSolver::Parameters gmsh_specimen()
  {
    QuasiStaticSolver::Parameters p;
    p.mesh_file       = mesh;
    p.start_face      = 1;
    p.end_face        = 2;
    p.symmetry_face_y = 3;
    p.symmetry_face_z = 5;
    return p;
  }

  double stress_at(const QuasiStaticSolver::Parameters &p, const double lambda)
  {
    const TransverselyIsotropicMuscle m;
    QuasiStaticSolver                 solver(m, p);
    solver.set_active_stress(0.3);
    for (int k = 1; k <= 4; ++k)
      solver.solve_stretch(1 + (lambda - 1) * k / 4.0);
    return solver.nominal_stress();
  }
} // namespace

TEST(GmshElementData, ReadsOneDirectionPerHexahedron)
{
  const auto field = read_gmsh_element_vectors(mesh, "fiber_direction");
  ASSERT_EQ(field.values.size(), 16u);
  for (std::size_t e = 0; e < 16; ++e)
    {
      const double t = angle(field.centroids[e][0]);
      EXPECT_NEAR(field.values[e][0], std::cos(t), 1e-15);
      EXPECT_NEAR(field.values[e][1], std::sin(t), 1e-15);
      EXPECT_NEAR(field.values[e][2], 0.0, 1e-15);
    }
  EXPECT_NEAR(field.at(dealii::Point<3>(2.5, 1.5, 0.5), 1e-9, mesh)[1], std::sin(angle(2.5)), 1e-15);
  EXPECT_THROW(field.at(dealii::Point<3>(2.0, 1.5, 0.5), 1e-9, mesh), myocem::InputError);
}

TEST(GmshElementData, ErrorsNameTheFileAndTheProblem)
{
  try
    {
      read_gmsh_element_vectors(mesh, "no_such_view");
      FAIL();
    }
  catch (const myocem::InputError &e)
    {
      EXPECT_NE(std::string(e.what()).find("has no $ElementData view called 'no_such_view'"), std::string::npos);
    }
  // A scalar view, and a value for an element that is not a hexahedron.
  const std::string bad = "gmsh_element_data_test_bad.msh";
  for (const std::string &data : {std::string("1\n\"fiber_direction\"\n1\n0.0\n3\n0\n1\n1\n41 1\n"),
                                  std::string("1\n\"fiber_direction\"\n1\n0.0\n3\n0\n3\n1\n1 1 0 0\n")})
    {
      std::ifstream in(MYOCEM_SOURCE_DIR "/meshes/specimen_4x2x2.msh");
      std::ofstream out(bad);
      out << in.rdbuf() << "$ElementData\n" << data << "$EndElementData\n";
      out.close();
      try
        {
          read_gmsh_element_vectors(bad, "fiber_direction");
          FAIL();
        }
      catch (const myocem::InputError &e)
        {
          const std::string what = e.what();
          EXPECT_EQ(what.rfind(bad + ":", 0), 0u) << what; // file:line: first
          EXPECT_TRUE(what.find("has 1 components") != std::string::npos ||
                      what.find("element 1 of $ElementData 'fiber_direction' is not a hexahedron") != std::string::npos)
            << what;
        }
    }
}

TEST(GmshElementData, MeshFieldEqualsTheSameFunctionOfPosition)
{
  auto from_mesh                     = gmsh_specimen();
  from_mesh.element_fiber_directions = std::make_shared<const ElementVectors>(read_gmsh_element_vectors(mesh, "fiber_direction"));
  auto from_function                 = gmsh_specimen();
  from_function.fiber_direction      = [](const dealii::Point<3> &x) {
    return dealii::Tensor<1, 3>({std::cos(angle(x[0])), std::sin(angle(x[0])), 0.0});
  };
  const double mesh_field = stress_at(from_mesh, 1.15), function = stress_at(from_function, 1.15);
  const double along_x = stress_at(gmsh_specimen(), 1.15);
  EXPECT_NEAR(mesh_field, function, 1e-10 * std::fabs(function));
  // The turning fibers carry less of the load along x than aligned ones.
  EXPECT_LT(mesh_field, 0.98 * along_x);
}
