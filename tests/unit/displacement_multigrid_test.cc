// The iterative 3D solver with geometric multigrid on the displacement block
// (Mechanics/Displacement block preconditioner = geometric multigrid): the
// states of the direct solver, and GMRES counts that stay as the mesh is
// refined. Also run on 3 ranks (tests/CMakeLists.txt).
#include <myocem/base/input_error.h>
#include <myocem/mechanics/material.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include <gtest/gtest.h>

#include "central_activation.h"

#include <cmath>
#include <iostream>

using namespace myocem::mechanics;

namespace
{
  using Solver = QuasiStaticSolver::LinearSolver;
  using Block  = QuasiStaticSolver::DisplacementPreconditioner;

  /// The 12 x 2 x 2 cm cuboid as 6 x 1 x 1 cells refined @p refinements
  /// times, on the iterative solver with geometric multigrid.
  QuasiStaticSolver::Parameters refined_cuboid(const unsigned refinements)
  {
    QuasiStaticSolver::Parameters p;
    p.length                      = 12; // cm
    p.cells_x                     = 6;
    p.cells_y = p.cells_z         = 1;
    p.box_refinements             = refinements;
    p.linear_solver               = Solver::iterative;
    p.displacement_preconditioner = Block::geometric_multigrid;
    return p;
  }

  double iterations_per_solve(const QuasiStaticSolver &solver)
  {
    return double(solver.n_linear_iterations()) / solver.n_linear_solves();
  }
} // namespace

TEST(GeometricMultigrid, ReachesTheDirectSolversState)
{
  // Both ends clamped (every component of two faces), stretched, then γ
  // peaking at the centre: non-homogeneous, with the fiber term and the
  // active stress in K. And the paper's sliding ends (one component per
  // face) under an end force, the end face free, γ growing along x. Every
  // solve to 1e-10, so that the states are the direct solver's.
  const TransverselyIsotropicMuscle m;
  double                            clamped_stress[2], end_displacement[2];
  for (const bool multigrid : {false, true})
    {
      auto p             = refined_cuboid(1);
      p.clamped_ends     = true;
      p.linear_solver    = multigrid ? Solver::iterative : Solver::direct;
      p.linear_tolerance = 1e-10;
      QuasiStaticSolver clamped(m, p);
      stretch_and_activate_centre(clamped);
      clamped_stress[multigrid] = clamped.nominal_stress();
      EXPECT_EQ(clamped.n_linear_iterations() > 0, multigrid); // GMRES ran where it was asked for

      p.clamped_ends = false;
      QuasiStaticSolver sliding(m, p);
      sliding.set_active_stress([](const dealii::Point<3> &x) { return 0.02 * x[0]; });
      const double force = m.uniaxial_nominal_stress(1.15) * sliding.cross_section();
      for (int k = 1; k <= 4; ++k)
        sliding.solve_end_force(force * k / 4.0);
      end_displacement[multigrid] = sliding.end_displacement();
    }
  EXPECT_NEAR(clamped_stress[1], clamped_stress[0], 1e-8 * std::fabs(clamped_stress[0]));
  EXPECT_NEAR(end_displacement[1], end_displacement[0], 1e-8 * std::fabs(end_displacement[0]));
}

TEST(GeometricMultigrid, IterationsStayAsTheMeshIsRefined)
{
  // The homogeneous prestretch to 1.2 with the pressure mass for the Schur
  // complement, which is all but exact there (doc/scaling.md): the GMRES
  // iterations are then those of the V-cycle on K. From 2.0 k to 12.5 k
  // dofs they stay, where those of the AMG V-cycle grow.
  const TransverselyIsotropicMuscle m;
  double                            geometric[2], algebraic[2];
  for (const unsigned refinements : {1u, 2u})
    for (const Block block : {Block::geometric_multigrid, Block::algebraic_multigrid})
      {
        auto p                        = refined_cuboid(refinements);
        p.displacement_preconditioner = block;
        p.schur_approximation         = QuasiStaticSolver::SchurApproximation::pressure_mass;
        // Every solve at least 1e-2 deep, so that the counts are those of
        // the preconditioner rather than of how loosely a solve may stop.
        p.largest_linear_tolerance = 1e-2;
        // The unweighted residual: the automatic weight of the pressure
        // rows (4 with the pressure mass) is for the active state, where
        // the mass is poor; here it only adds solves deeper in p.
        p.pressure_residual_weight = 1;
        QuasiStaticSolver solver(m, p);
        solver.solve_stretch(1.2);
        EXPECT_NEAR(solver.nominal_stress(), m.uniaxial_nominal_stress(1.2),
                    1e-7 * m.uniaxial_nominal_stress(1.2));
        (block == Block::geometric_multigrid ? geometric : algebraic)[refinements - 1] = iterations_per_solve(solver);
        // Every level above the coarsest in float blocks, each found
        // symmetric: the Galerkin products P^T K P of the symmetric K are.
        if (block == Block::geometric_multigrid)
          {
            EXPECT_EQ(solver.n_float_multigrid_levels(), refinements);
            EXPECT_EQ(solver.n_mirrored_multigrid_levels(), refinements);
          }
      }
  std::cout << "GMRES iterations per solve, 2.0 k / 12.5 k dofs: geometric multigrid " << geometric[0] << " / "
            << geometric[1] << ", algebraic " << algebraic[0] << " / " << algebraic[1] << std::endl;
  EXPECT_LE(geometric[1], 1.1 * geometric[0]);
  EXPECT_LT(geometric[1], algebraic[1]);
}

TEST(GeometricMultigrid, IterationsStayAtPeakActivationWithTheDiscontinuousPressure)
{
  // Peak activation (doc/scaling.md, session 26): the benchmark's
  // PeakActivation, stretched to 1.2, then gamma peaking at the centre in
  // steps of 0.25 up to 1. With the discontinuous P1 pressure and its mass
  // for the Schur complement the GMRES counts hardly grow as the mesh is
  // refined (12.4, 14.0, 15.3 at 13 k, 96 k, 729 k dofs in the benchmark),
  // where with the continuous Q1 pressure and the commutator they double
  // per refinement (6.7, 13.4, 28.8). First the state against the direct
  // solver's.
  const TransverselyIsotropicMuscle m;
  const auto peak_activation = [](QuasiStaticSolver &solver) {
    stretch_and_activate_centre(solver, 1.2, {0.25, 0.5, 0.75, 1.0});
  };
  const auto discontinuous = [](const unsigned refinements) {
    auto p                   = refined_cuboid(refinements);
    p.discontinuous_pressure = true;
    p.schur_approximation    = QuasiStaticSolver::SchurApproximation::pressure_mass;
    return p;
  };
  {
    auto p             = discontinuous(1);
    p.linear_tolerance = 1e-10;
    p.adaptive_linear_tolerance = false;
    QuasiStaticSolver iterative(m, p);
    p.linear_solver = Solver::direct;
    QuasiStaticSolver direct(m, p);
    peak_activation(iterative);
    peak_activation(direct);
    EXPECT_NEAR(iterative.nominal_stress(), direct.nominal_stress(), 1e-8 * std::fabs(direct.nominal_stress()));
  }
  // The counts from 24 x 4 x 4 to 48 x 8 x 8 cells (13 k and 96 k dofs;
  // from 12 x 2 x 2 the coarsest mesh still adds some: 8.1 -> 10.9, and
  // the commutator's 4.1 -> 6.2).
  double counts[2];
  for (const unsigned refinements : {2u, 3u})
    {
      QuasiStaticSolver solver(m, discontinuous(refinements));
      peak_activation(solver);
      counts[refinements - 2] = iterations_per_solve(solver);
    }
  std::cout << "GMRES iterations per solve at peak activation, Q2-P1disc with the pressure mass, 24 x 4 x 4 / "
               "48 x 8 x 8 cells: "
            << counts[0] << " / " << counts[1] << std::endl;
  EXPECT_LE(counts[1], 1.2 * counts[0]);
}

TEST(GeometricMultigrid, NeedsAMeshRefinedAsAWhole)
{
  const TransverselyIsotropicMuscle m;
  EXPECT_THROW(QuasiStaticSolver(m, refined_cuboid(0)), myocem::InputError);
}

TEST(GeometricMultigrid, FloatSmoothingKeepsTheStateAndTheIterations)
{
  // The V-cycle's smoothing and residuals with the level matrices in float
  // blocks (the default) against the double matrices: the same converged
  // state, as Newton's test decides it, and nearly the same GMRES counts,
  // at the peak of the central activation with either pressure element.
  const TransverselyIsotropicMuscle m;
  for (const bool discontinuous : {false, true})
    {
      double stress[2], iterations[2];
      for (const bool single : {false, true})
        {
          auto p                       = refined_cuboid(1);
          p.discontinuous_pressure     = discontinuous;
          p.schur_approximation        = discontinuous ? QuasiStaticSolver::SchurApproximation::pressure_mass
                                                       : QuasiStaticSolver::SchurApproximation::least_squares_commutator;
          p.single_precision_smoothing = single;
          QuasiStaticSolver solver(m, p);
          stretch_and_activate_centre(solver);
          stress[single]     = solver.nominal_stress();
          iterations[single] = iterations_per_solve(solver);
          // 6 x 1 x 1 cells refined once: one level above the coarse one,
          // and it is smoothed on float blocks exactly when asked for; the
          // tangent's displacement block, at peak activation too, is found
          // symmetric (a hyperelastic energy's), so stored by its blocks
          // above the diagonal.
          EXPECT_EQ(solver.n_float_multigrid_levels(), single ? 1u : 0u);
          EXPECT_EQ(solver.n_mirrored_multigrid_levels(), single ? 1u : 0u);
        }
      std::cout << (discontinuous ? "Q2-P1disc" : "Q2-Q1") << ": GMRES iterations per solve, double " << iterations[0]
                << ", float blocks " << iterations[1] << std::endl;
      EXPECT_NEAR(stress[1], stress[0], 1e-7 * std::fabs(stress[0]));
      EXPECT_LE(iterations[1], 1.05 * iterations[0]);
      EXPECT_GE(iterations[1], 0.95 * iterations[0]);
    }
}

TEST(GeometricMultigrid, PressureResidualWeightSavesNewtonIterationsWithThePressureMass)
{
  // With the pressure mass the Schur complement approximation is poor in
  // the active state, and a loose GMRES solve (the adaptive tolerance)
  // stops with the incompressibility rows hardly reduced: the Newton step
  // then changes the volume, the line search cuts it, and modified Newton
  // renews its tangent. Weighting the pressure rows of GMRES's residual
  // (doc/scaling.md, session 28) keeps the converged state and takes fewer
  // Newton iterations and renewals (65 and 23 against 55 and 14 here with
  // the weight 4; 53 and 23 against 41 and 15 with 3 in the benchmark's
  // PeakActivation at 24 x 4 x 4 cells).
  const TransverselyIsotropicMuscle m;
  double       stress[2];
  unsigned     newton[2], renewals[2];
  for (const unsigned k : {0u, 1u})
    {
      auto p                     = refined_cuboid(2);
      p.discontinuous_pressure   = true;
      p.schur_approximation      = QuasiStaticSolver::SchurApproximation::pressure_mass;
      p.pressure_residual_weight = k == 0 ? 1.0 : 4.0;
      QuasiStaticSolver solver(m, p);
      stretch_and_activate_centre(solver, 1.2, {0.25, 0.5, 0.75, 1.0});
      stress[k]   = solver.nominal_stress();
      newton[k]   = solver.n_linear_solves();
      renewals[k] = solver.n_factorizations();
    }
  std::cout << "Q2-P1disc with the pressure mass at peak activation, pressure residual weight 1 / 4: " << newton[0]
            << " / " << newton[1] << " Newton iterations, " << renewals[0] << " / " << renewals[1] << " renewals"
            << std::endl;
  EXPECT_NEAR(stress[1], stress[0], 1e-8 * std::fabs(stress[0]));
  EXPECT_LT(newton[1], 0.9 * newton[0]);
  EXPECT_LT(renewals[1], 0.8 * renewals[0]);
}
