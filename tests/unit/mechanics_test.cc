// The mixed u-p solver against the closed-form homogeneous uniaxial stretch.
#include <myocem/mechanics/material.h>
#include <myocem/base/input_error.h>
#include <myocem/mechanics/material_points.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include <gtest/gtest.h>

#include "central_activation.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace myocem::mechanics;

namespace
{
  QuasiStaticSolver::Parameters small_box()
  {
    QuasiStaticSolver::Parameters p;
    p.cells_x = 2;
    p.cells_y = 1;
    p.cells_z = 1;
    return p;
  }
} // namespace

TEST(Mechanics, ClosedFormOfTheUniaxialStretch)
{
  // 2c10 (l - l^-2) + 2c01 (1 - l^-3) + b1 (l^(d1-1) - l^-1) in kPa; the
  // issue quotes 0.312, 4.748 and -0.691 N/cm^2 at 1.2, 1.4 and 0.8.
  const TransverselyIsotropicMuscle m;
  EXPECT_NEAR(0.1 * m.uniaxial_nominal_stress(1.2), 0.312, 5e-4);
  EXPECT_NEAR(0.1 * m.uniaxial_nominal_stress(1.4), 4.748, 5e-4);
  EXPECT_NEAR(0.1 * m.uniaxial_nominal_stress(0.8), -0.691, 5e-4);
  EXPECT_EQ(m.uniaxial_nominal_stress(1.0), 0.0);
  EXPECT_DOUBLE_EQ(m.reference_pressure(), 2 * m.c10 + 4 * m.c01);
}

TEST(Mechanics, HomogeneousStretchToSolverTolerance)
{
  const TransverselyIsotropicMuscle m;
  for (const double lambda : {1.2, 0.8})
    {
      QuasiStaticSolver solver(m, small_box());
      unsigned          last = 0;
      for (int k = 1; k <= 4; ++k)
        last = solver.solve_stretch(1 + (lambda - 1) * k / 4.0);
      EXPECT_NEAR(solver.nominal_stress(), m.uniaxial_nominal_stress(lambda),
                  1e-9 * std::fabs(m.uniaxial_nominal_stress(lambda)));
      // Equal and opposite reactions on the two end faces.
      EXPECT_NEAR(solver.reaction_force() + solver.reaction_force_at_start(), 0.0,
                  1e-9 * std::fabs(solver.reaction_force()));
      EXPECT_LT(solver.max_volume_change(), 1e-10);
      EXPECT_LE(last, 10u); // modified Newton (the factorization reused) from the predictor
    }
}

TEST(Mechanics, FullNewtonConvergesQuadratically)
{
  // Without reuse of the factorization, from the predictor: the residual
  // falls at least quadratically once small (|R_k+1| <= C |R_k|^2).
  const TransverselyIsotropicMuscle m;
  auto                              p = small_box();
  p.reuse_factorization             = false;
  QuasiStaticSolver solver(m, p);
  solver.solve_stretch(1.1);
  std::ostringstream log;
  const unsigned     iterations = solver.solve_stretch(1.2, &log);
  EXPECT_LE(iterations, 5u) << log.str();
  // Full Newton: a new tangent at every iteration, as the log's count says.
  EXPECT_NE(log.str().find("(" + std::to_string(iterations) + " Newton iterations, " + std::to_string(iterations) +
                           " new tangents)"),
            std::string::npos)
    << log.str();
  std::istringstream in(log.str().substr(log.str().find("=", log.str().find("|R|")) + 1));
  std::vector<double> r;
  double              x;
  while (in >> x)
    r.push_back(x);
  ASSERT_GE(r.size(), 3u) << log.str();
  for (std::size_t k = 1; k + 1 < r.size(); ++k)
    {
      if (r[k] < 1e-2 && r[k + 1] > 1e-13)
        {
          EXPECT_LT(r[k + 1], 10 * r[k] * r[k]) << log.str();
        }
    }
}

TEST(Mechanics, ToleranceOnTheForceLevelStopsWhereTheResidualIsSmallAgainstTheReaction)
{
  // lambda = 1.1 -> 1.2: relative to the initial residual (or 1) the
  // tolerance 1e-6 is an absolute 1e-6 here; relative to the end reaction
  // (more than 1 kPa cm^2) it is looser, so Newton stops no later, and the
  // stress agrees with a tight solve.
  const TransverselyIsotropicMuscle m;
  auto                              tight = small_box(), residual = small_box(), force = small_box();
  tight.newton_tolerance = 1e-12;
  residual.newton_tolerance = force.newton_tolerance = 1e-6;
  force.tolerance_on_force_level                   = true;
  std::vector<unsigned> iterations;
  std::vector<double>   stress, reaction;
  for (const auto &p : {tight, residual, force})
    {
      QuasiStaticSolver solver(m, p);
      solver.solve_stretch(1.1);
      iterations.push_back(solver.solve_stretch(1.2));
      stress.push_back(solver.nominal_stress());
      reaction.push_back(solver.reaction_force());
    }
  EXPECT_GT(std::fabs(reaction[0]), 1.0);
  EXPECT_LE(iterations[2], iterations[1]);
  EXPECT_LT(iterations[1], iterations[0]);
  EXPECT_NEAR(stress[2], stress[0], 1e-4 * std::fabs(stress[0]));
}

TEST(Mechanics, ActiveStressAddsPmaxGamma)
{
  // In the homogeneous state the active term adds Pmax gamma to the nominal
  // stress along the fibers (S_act = lambda^-1 Pmax gamma a0 x a0).
  const TransverselyIsotropicMuscle m;
  QuasiStaticSolver                 solver(m, small_box());
  solver.set_active_stress(0.5);
  for (int k = 1; k <= 4; ++k)
    solver.solve_stretch(1 + 0.2 * k / 4.0);
  EXPECT_NEAR(solver.nominal_stress(), m.uniaxial_nominal_stress(1.2) + 0.5 * m.p_max, 1e-8);
}

TEST(Mechanics, EndForceGivesTheHomogeneousStretch)
{
  // A dead load P11(1.2) A0 on the released end face (isotonic): the
  // specimen takes the stretch 1.2 of the closed form.
  const TransverselyIsotropicMuscle m;
  QuasiStaticSolver                 solver(m, small_box());
  const double                      force = m.uniaxial_nominal_stress(1.2) * solver.cross_section();
  for (int k = 1; k <= 4; ++k)
    solver.solve_end_force(force * k / 4.0);
  EXPECT_NEAR(solver.end_displacement(), 0.2 * solver.specimen_length(), 1e-8);
  EXPECT_NEAR(solver.nominal_stress(), m.uniaxial_nominal_stress(1.2), 1e-8);
  EXPECT_NEAR(solver.reaction_force_at_start(), -force, 1e-8);
  // Back to displacement control from there: nothing moves.
  EXPECT_LE(solver.solve_stretch(1.2), 1u);
}

TEST(Mechanics, IterativeSolverAgreesWithTheDirectOne)
{
  const TransverselyIsotropicMuscle m;
  double                            stress[2];
  for (const int iterative : {0, 1})
    {
      auto p          = small_box();
      p.clamped_ends  = true; // non-homogeneous, so that the solve matters
      p.linear_solver = iterative ? QuasiStaticSolver::LinearSolver::iterative : QuasiStaticSolver::LinearSolver::direct;
      p.linear_tolerance = 1e-10;
      QuasiStaticSolver solver(m, p);
      solver.set_active_stress([](const dealii::Point<3> &x) { return 0.1 * x[0]; });
      for (int k = 1; k <= 4; ++k)
        solver.solve_stretch(1 + 0.2 * k / 4.0);
      stress[iterative] = solver.nominal_stress();
      EXPECT_NEAR(solver.reaction_force() + solver.reaction_force_at_start(), 0.0, 1e-8);
    }
  EXPECT_NEAR(stress[1], stress[0], 1e-8 * std::fabs(stress[0]));
}

TEST(Mechanics, ExactDisplacementBlockLeavesTheSchurComplementApproximation)
{
  // The diagnostic of doc/scaling.md: with K^-1 exact, the block
  // preconditioner's only approximation is -M_p / mu for the Schur
  // complement. In the homogeneous prestretch of the paper's cuboid
  // (symmetry faces; 24 x 4 x 4 cells, so that ML has several levels) that
  // is all but exact for the preconditioner of its first state, which serves
  // all its Newton iterations (from an equilibrium it is not: doc/scaling.md),
  // and the GMRES iterations per solve fall from those of the V-cycle to
  // about two; the result is that of the V-cycle.
  const TransverselyIsotropicMuscle m;
  double                            stress[2], iterations_per_solve[2];
  for (const bool exact : {false, true})
    {
      QuasiStaticSolver::Parameters p;
      p.length                   = 12; // cm
      p.cells_x                  = 24;
      p.cells_y = p.cells_z      = 4;
      p.linear_solver            = QuasiStaticSolver::LinearSolver::iterative;
      p.exact_displacement_block = exact;
      p.schur_approximation      = QuasiStaticSolver::SchurApproximation::pressure_mass;
      QuasiStaticSolver solver(m, p);
      solver.solve_stretch(1.2);
      stress[exact]               = solver.nominal_stress();
      iterations_per_solve[exact] = double(solver.n_linear_iterations()) / solver.n_linear_solves();
    }
  EXPECT_NEAR(stress[1], stress[0], 1e-7 * std::fabs(stress[0]));
  EXPECT_LE(iterations_per_solve[1], 4.0);
  EXPECT_GT(iterations_per_solve[0], 4 * iterations_per_solve[1]);
}

namespace
{
  /// The 12 x 2 x 2 cm cuboid, 12 x 2 x 2 cells, both ends clamped, on the
  /// iterative solver: a non-homogeneous state for the preconditioner tests.
  QuasiStaticSolver::Parameters clamped_iterative_cuboid()
  {
    QuasiStaticSolver::Parameters p;
    p.length              = 12; // cm
    p.cells_x             = 12;
    p.cells_y = p.cells_z = 2;
    p.clamped_ends        = true;
    p.linear_solver       = QuasiStaticSolver::LinearSolver::iterative;
    return p;
  }
} // namespace

TEST(Mechanics, LeastSquaresCommutatorFollowsANonHomogeneousTangent)
{
  // A non-homogeneous state: both ends clamped, stretched to 1.1, then a
  // γ that peaks at the centre (the active stress against the passive ends,
  // doc/scaling.md). With K^-1 exact, the GMRES iterations that remain are
  // the Schur complement approximation's: M_p / μ does not follow the
  // pressure and the fiber term, the least-squares commutator, built from
  // the tangent, does. Every solver reaches the direct solver's state.
  const TransverselyIsotropicMuscle m;
  using Schur = QuasiStaticSolver::SchurApproximation;
  std::map<std::string, double> stress, iterations_per_solve;
  const auto                    run = [&](const std::string &name, const bool iterative, const Schur schur) {
    QuasiStaticSolver::Parameters p = clamped_iterative_cuboid();
    if (!iterative)
      p.linear_solver = QuasiStaticSolver::LinearSolver::direct;
    p.schur_approximation      = schur;
    p.exact_displacement_block = iterative;
    p.adaptive_linear_tolerance = false; // every solve to 1e-8: the approximation's quality alone
    QuasiStaticSolver solver(m, p);
    stretch_and_activate_centre(solver);
    stress[name]               = solver.nominal_stress();
    iterations_per_solve[name] = iterative ? double(solver.n_linear_iterations()) / solver.n_linear_solves() : 0;
  };
  run("direct", false, Schur::pressure_mass);
  run("mass", true, Schur::pressure_mass);
  run("commutator", true, Schur::least_squares_commutator);
  for (const auto &name : {"mass", "commutator"})
    EXPECT_NEAR(stress[name], stress["direct"], 1e-7 * std::fabs(stress["direct"])) << name;
  std::cout << "GMRES iterations per solve with K exact: pressure mass " << iterations_per_solve["mass"]
            << ", least-squares commutator " << iterations_per_solve["commutator"] << std::endl;
  EXPECT_LT(2 * iterations_per_solve["commutator"], iterations_per_solve["mass"]);
}

TEST(Mechanics, CommutatorCyclesApproachAnExactPoissonSolve)
{
  // The least-squares commutator applies C^-1, C = B D^-1 B^T, as V-cycles
  // in a stationary iteration. With enough of them it is C^-1 itself: the
  // GMRES iterations (K exact, every solve to 1e-8) are those of an exact
  // solve of C, and a wrong update (a sign, a lost increment) would move
  // them and the state. Every variant reaches the direct solver's state. (At
  // this size one V-cycle is as good as the exact solve; the difference shows
  // from some 10^5 dofs on, doc/scaling.md.)
  const TransverselyIsotropicMuscle m;
  std::map<std::string, double>     stress, iterations_per_solve;
  const auto run = [&](const std::string &name, const bool iterative, const unsigned cycles, const bool exact_C) {
    QuasiStaticSolver::Parameters p = clamped_iterative_cuboid();
    if (!iterative)
      p.linear_solver = QuasiStaticSolver::LinearSolver::direct;
    p.exact_displacement_block  = true;
    p.adaptive_linear_tolerance = false;
    p.commutator_cycles         = cycles;
    p.exact_commutator_poisson  = exact_C;
    QuasiStaticSolver solver(m, p);
    stretch_and_activate_centre(solver);
    stress[name]               = solver.nominal_stress();
    iterations_per_solve[name] = iterative ? double(solver.n_linear_iterations()) / solver.n_linear_solves() : 0;
  };
  run("direct", false, 1, false);
  run("1 cycle", true, 1, false);
  run("12 cycles", true, 12, false);
  run("C exact", true, 1, true);
  for (const auto &name : {"1 cycle", "12 cycles", "C exact"})
    EXPECT_NEAR(stress[name], stress["direct"], 1e-7 * std::fabs(stress["direct"])) << name;
  std::cout << "GMRES iterations per solve with K exact: one V-cycle on C " << iterations_per_solve["1 cycle"]
            << ", 12 V-cycles " << iterations_per_solve["12 cycles"] << ", C exact "
            << iterations_per_solve["C exact"] << std::endl;
  EXPECT_NEAR(iterations_per_solve["12 cycles"], iterations_per_solve["C exact"], 0.5);
  EXPECT_GE(iterations_per_solve["1 cycle"], iterations_per_solve["C exact"] - 0.5);
}

TEST(Mechanics, AdaptiveLinearToleranceSavesIterationsNotAccuracy)
{
  // Inexact Newton: GMRES only as far as each Newton iteration needs. The
  // converged state is the one of solves to 1e-8 (the Newton test judges
  // both), for fewer GMRES iterations in all. Both ends clamped, γ peaking
  // at the centre, the V-cycle on K.
  const TransverselyIsotropicMuscle m;
  double                            stress[2];
  unsigned                          gmres_iterations[2];
  for (const bool adaptive : {false, true})
    {
      QuasiStaticSolver::Parameters p = clamped_iterative_cuboid();
      p.adaptive_linear_tolerance     = adaptive;
      QuasiStaticSolver solver(m, p);
      solver.solve_stretch(1.1);
      solver.set_active_stress(central_gamma(1.0));
      solver.solve_stretch(1.1);
      stress[adaptive]           = solver.nominal_stress();
      gmres_iterations[adaptive] = solver.n_linear_iterations();
    }
  EXPECT_NEAR(stress[1], stress[0], 1e-8 * std::fabs(stress[0]));
  std::cout << "GMRES iterations in all: every solve to 1e-8 " << gmres_iterations[0] << ", adaptive "
            << gmres_iterations[1] << std::endl;
  EXPECT_LT(2 * gmres_iterations[1], gmres_iterations[0]);
}

TEST(Mechanics, FailedInexactNewtonIsTakenAgainWithExactSolves)
{
  // A load step whose inexact Newton fails is taken again from its start
  // with every solve to the linear tolerance. Here full Newton (a new
  // tangent each iteration) with exact solves converges in n iterations;
  // with GMRES stopped as early as 0.9 |R| it needs more, and n are all it
  // is allowed: the inexact try fails, the exact one reaches the state of
  // the exact run in as many iterations.
  const TransverselyIsotropicMuscle m;
  QuasiStaticSolver::Parameters     p = clamped_iterative_cuboid();
  p.reuse_factorization               = false;
  p.adaptive_linear_tolerance         = false;
  QuasiStaticSolver exact(m, p);
  const unsigned    exact_iterations = exact.solve_stretch(1.1);
  EXPECT_EQ(exact.n_inexact_failures(), 0u);

  p.adaptive_linear_tolerance = true;
  p.largest_linear_tolerance  = 0.9;
  p.max_newton_iterations     = exact_iterations;
  QuasiStaticSolver  inexact(m, p);
  std::ostringstream log;
  const unsigned     iterations = inexact.solve_stretch(1.1, &log);
  std::cout << "Newton iterations with exact solves: " << exact_iterations << "\n" << log.str() << std::endl;
  EXPECT_EQ(inexact.n_inexact_failures(), 1u);
  EXPECT_NE(log.str().find("inexact Newton failed"), std::string::npos);
  EXPECT_EQ(iterations, exact_iterations);
  EXPECT_NEAR(inexact.nominal_stress(), exact.nominal_stress(), 1e-9 * std::fabs(exact.nominal_stress()));
}

TEST(Mechanics, GmshMeshGivesTheClosedForm)
{
  // meshes/specimen_4x2x2.msh: physical surfaces 1 (x = 0), 2 (x = L),
  // 3 (y = 0), 5 (z = 0).
  const TransverselyIsotropicMuscle m;
  QuasiStaticSolver::Parameters     p;
  p.mesh_file       = MYOCEM_SOURCE_DIR "/meshes/specimen_4x2x2.msh";
  p.start_face      = 1;
  p.end_face        = 2;
  p.symmetry_face_y = 3;
  p.symmetry_face_z = 5;
  QuasiStaticSolver solver(m, p);
  EXPECT_NEAR(solver.cross_section(), 4.0, 1e-12);
  EXPECT_NEAR(solver.specimen_length(), 4.0, 1e-12);
  for (int k = 1; k <= 4; ++k)
    solver.solve_stretch(1 + 0.2 * k / 4.0);
  EXPECT_NEAR(solver.nominal_stress(), m.uniaxial_nominal_stress(1.2), 1e-9 * m.uniaxial_nominal_stress(1.2));
}

TEST(Mechanics, MissingBoundaryIdIsAnInputError)
{
  const TransverselyIsotropicMuscle m;
  auto                              p = small_box();
  p.end_face                          = 7;
  EXPECT_THROW(QuasiStaticSolver(m, p), myocem::InputError);
}

TEST(Mechanics, MaterialPointsSeeTheHomogeneousStretch)
{
  const TransverselyIsotropicMuscle m;
  QuasiStaticSolver                 solver(m, small_box());
  for (int k = 1; k <= 4; ++k)
    solver.solve_stretch(1 + 0.2 * k / 4.0);
  // Inside, on an interior face, on the end faces and on an edge.
  const std::vector<dealii::Point<3>> points{{0.3, 0.7, 1.1}, {2.0, 1.0, 1.0}, {0.0, 0.5, 0.5},
                                             {4.0, 1.5, 0.2}, {4.0, 2.0, 2.0}};
  const MaterialPoints                probe(solver, points);
  const auto                          k      = probe.evaluate();
  const double                        across = 1 / std::sqrt(1.2);
  ASSERT_EQ(k.size(), points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    {
      EXPECT_NEAR(k[i].u[0], 0.2 * points[i][0], 1e-9);
      EXPECT_NEAR(k[i].u[1], (across - 1) * points[i][1], 1e-9);
      EXPECT_NEAR(k[i].F[0][0], 1.2, 1e-9);
      EXPECT_NEAR(k[i].F[1][1], across, 1e-9);
      EXPECT_NEAR(k[i].F[0][1], 0.0, 1e-9);
      EXPECT_NEAR(fiber_stretch(k[i].F, dealii::Tensor<1, 3>({1.0, 0.0, 0.0})), 1.2, 1e-9);
    }
  EXPECT_THROW(MaterialPoints(solver, {dealii::Point<3>(4.5, 1, 1)}), myocem::RunError);
}

TEST(Mechanics, DiscontinuousPressureGivesTheSameHomogeneousStretch)
{
  // Q2-P1: the homogeneous stretch is in both spaces, so the closed form holds.
  const TransverselyIsotropicMuscle m;
  for (const bool iterative : {false, true})
    {
      auto p                   = small_box();
      p.discontinuous_pressure = true;
      p.linear_solver = iterative ? QuasiStaticSolver::LinearSolver::iterative : QuasiStaticSolver::LinearSolver::direct;
      p.linear_tolerance = 1e-10;
      QuasiStaticSolver solver(m, p);
      for (int k = 1; k <= 4; ++k)
        solver.solve_stretch(1 + 0.2 * k / 4.0);
      EXPECT_NEAR(solver.nominal_stress(), m.uniaxial_nominal_stress(1.2), 1e-8 * m.uniaxial_nominal_stress(1.2));
      EXPECT_LT(solver.max_volume_change(), 1e-9);
    }
}

TEST(Mechanics, DiscontinuousPressureConvergesToTheSameClampedStress)
{
  // Clamped ends (non-homogeneous): Q2-Q1 and Q2-P1 differ by the
  // discretization error only, which shrinks with the mesh.
  const TransverselyIsotropicMuscle m;
  double                            difference[3];
  for (const unsigned level : {1u, 2u})
    {
      double stress[2];
      for (const bool dg : {false, true})
        {
          auto p                   = small_box();
          p.cells_x                = 2 << level;
          p.cells_y = p.cells_z    = 1 << level;
          p.clamped_ends           = true;
          p.discontinuous_pressure = dg;
          QuasiStaticSolver solver(m, p);
          for (int k = 1; k <= 4; ++k)
            solver.solve_stretch(1 + 0.2 * k / 4.0);
          stress[dg] = solver.nominal_stress();
        }
      difference[level] = std::fabs(stress[1] - stress[0]) / stress[0];
    }
  EXPECT_LT(difference[2], 0.5 * difference[1]);
  EXPECT_LT(difference[2], 0.01);
}

TEST(Mechanics, GenericUniaxialStressMatchesTheClosedForm)
{
  // Material's default (from stress() at the homogeneous uniaxial C) against
  // the muscle's own closed form: what a plugin material gets for free.
  const TransverselyIsotropicMuscle m;
  for (const double lambda : {0.75, 1.0, 1.2, 1.4})
    EXPECT_NEAR(m.Material::uniaxial_nominal_stress(lambda), m.uniaxial_nominal_stress(lambda),
                1e-12 * (1 + std::fabs(m.uniaxial_nominal_stress(lambda))));
  EXPECT_NE(std::find(material_names().begin(), material_names().end(), "transversely isotropic muscle"),
            material_names().end());
}

// A load step that Newton cannot take within its iteration limit is taken
// as halves: the same state as small steps from the start.
TEST(Mechanics, AFailedLoadStepIsRetriedAsHalfIncrements)
{
  const TransverselyIsotropicMuscle m;
  auto                              p = small_box();
  p.max_newton_iterations             = 3;
  const double lambda                 = 0.6;
  {
    QuasiStaticSolver direct(m, p);
    ASSERT_THROW(direct.solve_stretch(lambda), myocem::NumericalFailure);
  }
  {
    // No halvings allowed: the failure is passed on, the solver back at rest.
    QuasiStaticSolver direct(m, p);
    EXPECT_THROW(direct.solve_stretch_with_retry(lambda, 0), myocem::NumericalFailure);
    EXPECT_NEAR(direct.end_displacement(), 0.0, 1e-12);
  }
  QuasiStaticSolver  retried(m, p);
  unsigned           halvings = 0;
  std::ostringstream log;
  retried.solve_stretch_with_retry(lambda, 6, &log, &halvings);
  EXPECT_GT(halvings, 0u);
  EXPECT_NE(log.str().find("two steps of half the increment"), std::string::npos);
  EXPECT_NEAR(retried.nominal_stress(), m.uniaxial_nominal_stress(lambda),
              1e-8 * std::fabs(m.uniaxial_nominal_stress(lambda)));
}
