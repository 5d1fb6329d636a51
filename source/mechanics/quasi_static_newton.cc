// mechanics::QuasiStaticSolver: the linear solvers (MUMPS/KLU, or GMRES
// with the block preconditioner) and Newton's method for the load steps.
#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/base/timer_section.h>
#include <myocem/mechanics/gmsh_element_data.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include "block_preconditioner.h"
#include "block_tangent.h"
#include "sparse_direct_solver.h"
#include "quasi_static_common.h"

#include <deal.II/base/function_parser.h>
#include <deal.II/base/function.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/dofs/dof_renumbering.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_dgp.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q1.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/grid_in.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/solver_gmres.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_solver.h>
#include <deal.II/lac/trilinos_sparsity_pattern.h>
#include <deal.II/numerics/vector_tools.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <ostream>
#include <sstream>
#include <string>
namespace myocem::mechanics
{
  using namespace dealii;
  using namespace internal;

  void QuasiStaticSolver::factorize()
  {
    const auto timing = timer_section(timer, "factorize");
    if (parameters.linear_solver == LinearSolver::direct)
      {
        if (!direct)
          direct = std::make_unique<SparseDirectSolver>(parameters.direct_solver);
        direct->factorize(tangent);
      }
    else
      {
        const bool commutator = parameters.schur_approximation == SchurApproximation::least_squares_commutator;
        // GMRES's operator, with its copy of this K (whose floats the
        // V-cycle's finest level takes).
        block_tangent =
          std::make_unique<BlockTangent>(tangent_uu, tangent_up, owned_u, owned_p, comm, pressure_row_weight());
        if (multigrid)
          multigrid->initialize(tangent_uu, constraints, zero_update_faces(), block_tangent->displacement_blocks());
        preconditioner = std::make_unique<BlockPreconditioner>(
          tangent_uu, tangent_up, commutator, rigid_body_modes, owned_u, owned_p,
          lumped_pressure_mass, comm, parameters.exact_displacement_block, multigrid.get(),
          parameters.commutator_cycles, parameters.exact_commutator_poisson);
      }
    factorized = true;
    ++factorizations;
  }

  void QuasiStaticSolver::solve_linear(TrilinosWrappers::MPI::Vector &x, const TrilinosWrappers::MPI::Vector &b,
                                       const double relative_tolerance)
  {
    const auto timing = timer_section(timer, "solve");
    ++linear_solves;
    if (parameters.linear_solver == LinearSolver::direct)
      {
        direct->solve(x, b);
        return;
      }
    // With a pressure residual weight, GMRES solves the system whose
    // pressure rows are weighted (BlockTangent): the same solution, but its
    // residual, and so the point where an inexact solve stops, counts the
    // incompressibility that many times.
    const TrilinosWrappers::MPI::Vector &rhs = block_tangent->weighted(b);
    SolverControl control(2000, relative_tolerance * rhs.l2_norm());
    SolverGMRES<TrilinosWrappers::MPI::Vector> gmres(
      control, SolverGMRES<TrilinosWrappers::MPI::Vector>::AdditionalData(200, true));
    x = 0;
    try
      {
        gmres.solve(*block_tangent, x, rhs, *preconditioner);
      }
    catch (const SolverControl::NoConvergence &e)
      {
        // An inexact step: the line search and the Newton test judge it.
      }
    linear_iterations += control.last_step();
  }

  unsigned QuasiStaticSolver::solve_stretch(const double lambda, std::ostream *log)
  {
    return solve_end_displacement((lambda - 1.0) * specimen_length(), log);
  }

  unsigned QuasiStaticSolver::solve_stretch_with_retry(const double lambda, const unsigned max_halvings,
                                                       std::ostream *log, unsigned *halvings)
  {
    const double from  = 1.0 + (end_free ? end_displacement() : end_u) / specimen_length();
    const State  start = save_state();
    try
      {
        return solve_stretch(lambda, log);
      }
    catch (const NumericalFailure &e)
      {
        restore_state(start);
        if (max_halvings == 0)
          throw;
        if (halvings)
          ++*halvings;
        if (log)
          *log << "  the load step from lambda = " << from << " to " << lambda << " failed (" << e.what()
               << "): two steps of half the increment" << std::endl;
        const double middle = 0.5 * (from + lambda);
        const unsigned first = solve_stretch_with_retry(middle, max_halvings - 1, log, halvings);
        return first + solve_stretch_with_retry(lambda, max_halvings - 1, log, halvings);
      }
  }

  void QuasiStaticSolver::extrapolate(const TrilinosWrappers::MPI::Vector &previous, const double factor)
  {
    solution.sadd(1.0 + factor, -factor, previous);
  }

  unsigned QuasiStaticSolver::solve_end_displacement(const double u_end, std::ostream *log,
                                                      const bool spread_end_change)
  {
    // Predictor: the change of the end displacement spread linearly along
    // x, as in a homogeneous stretch; Newton corrects the rest.
    if (spread_end_change)
      {
        const double change = u_end - (end_free ? end_displacement() : end_u);
        for (const auto &[i, x] : axial_dofs)
          solution(i) += change * (x - x_min) / specimen_length();
        solution.compress(VectorOperation::insert);
      }
    make_constraints(u_end, false);
    std::ostringstream what;
    what << "u_end = " << u_end << " cm";
    return newton(what.str(), log);
  }

  unsigned QuasiStaticSolver::solve_end_force(const double force, std::ostream *log)
  {
    traction = force / end_area;
    make_constraints(0, true);
    std::ostringstream what;
    what << "end force = " << force << " kPa cm^2";
    return newton(what.str(), log);
  }

  unsigned QuasiStaticSolver::newton(const std::string &what, std::ostream *log)
  {
    // Modified Newton first; if it fails, full Newton from the same start.
    // With inexact GMRES solves a failure comes first from the loose solves
    // (stiff tendons beside soft muscle: a small residual is no small error,
    // doc/scaling.md, session 31), so the load step is taken again with
    // every solve to the linear tolerance before Newton's own fallback.
    const TrilinosWrappers::MPI::Vector start(solution);
    if (parameters.linear_solver == LinearSolver::iterative && parameters.adaptive_linear_tolerance)
      try
        {
          return newton_iterations(what, log, parameters.reuse_factorization, true);
        }
      catch (const NumericalFailure &)
        {
          if (log)
            *log << "\n    inexact Newton failed; every GMRES solve to the linear tolerance, from the start of "
                    "the load step"
                 << std::endl;
          solution   = start;
          factorized = false;
          ++inexact_failures;
        }
    try
      {
        return newton_iterations(what, log, parameters.reuse_factorization, false);
      }
    catch (const NumericalFailure &)
      {
        if (!parameters.reuse_factorization)
          throw;
        if (log)
          *log << "\n    modified Newton failed; full Newton from the start of the load step" << std::endl;
        solution = start;
        return newton_iterations(what, log, false, false);
      }
  }

  unsigned QuasiStaticSolver::newton_iterations(const std::string &what, std::ostream *log, const bool reuse,
                                                const bool inexact)
  {
    update_ghosts();
    assemble(false);
    const double r0 = residual_norm();
    double       r  = r0;
    const double reference =
      parameters.tolerance_on_force_level
        ? std::max({1.0, std::fabs(face_reaction(parameters.end_face)), std::fabs(face_reaction(parameters.start_face))})
        : std::max(r0, 1.0);
    const double tolerance = parameters.newton_tolerance * reference;
    if (log)
      *log << "    " << what << ": |R| = " << r;
    // A kept factorization or preconditioner (modified Newton) costs a
    // solve per iteration; it is renewed when it no longer reduces the
    // residual tenfold. For the iterative solver too, this beats a new
    // tangent and preconditioner at every iteration (doc/scaling.md).
    double                        reduction = 0;
    // The GMRES tolerance (forcing term) of inexact Newton: Eisenstat &
    // Walker (1996), choice 2 with gamma = 0.9, alpha = 2, at most the
    // largest adaptive linear tolerance (0.1; their safeguard only acts
    // above it); no tighter than the Newton tolerance asks for. With a kept
    // tangent |R| falls by up to the refactorization threshold (0.3) per
    // iteration: a tighter solve than that does not make Newton faster.
    const double forcing_max = parameters.largest_linear_tolerance;
    double           forcing     = forcing_max;
    TrilinosWrappers::MPI::Vector update(owned, comm), rhs(owned, comm), start(owned, comm);
    // Reported at the end of the log line (the residuals stay a list of
    // numbers that a script can read).
    unsigned new_tangents = 0;
    const auto counts = [&new_tangents](const unsigned iterations) {
      return "  (" + std::to_string(iterations) + " Newton iterations, " + std::to_string(new_tangents) +
             (new_tangents == 1 ? " new tangent)" : " new tangents)");
    };
    for (unsigned it = 0; it < parameters.max_newton_iterations; ++it)
      {
        if (r <= tolerance)
          {
            if (log)
              *log << counts(it) << std::endl;
            return it;
          }
        if (!factorized || !reuse || reduction > parameters.refactorization_threshold)
          {
            assemble(true);
            factorize();
            ++new_tangents;
          }
        rhs = residual;
        rhs *= -1.0;
        double linear_tolerance = parameters.linear_tolerance;
        if (parameters.adaptive_linear_tolerance && inexact)
          {
            if (it > 0)
              forcing = std::min(forcing_max, 0.9 * reduction * reduction);
            linear_tolerance =
              std::max({parameters.linear_tolerance, forcing, std::min(forcing_max, 0.5 * tolerance / r)});
          }
        solve_linear(update, rhs, linear_tolerance);
        constraints.set_zero(update);
        if (log && parameters.linear_solver == LinearSolver::iterative)
          *log << " [" << linear_iterations << "]";
        // Backtracking on |R|: full Newton steps near the solution.
        start        = solution;
        double step  = 1.0, trial = 0;
        for (unsigned k = 0; k < 10; ++k, step *= 0.5)
          {
            solution = start;
            solution.add(step, update);
            update_ghosts();
            assemble(false);
            trial = residual_norm();
            if (std::isfinite(trial) && trial < (1 - 1e-4 * step) * r)
              break;
          }
        reduction = trial / r;
        r         = trial;
        if (log)
          *log << " " << r;
        if (!std::isfinite(r))
          break;
      }
    // Converged in the last iteration allowed.
    if (r <= tolerance)
      {
        if (log)
          *log << counts(parameters.max_newton_iterations) << std::endl;
        return parameters.max_newton_iterations;
      }
    std::ostringstream message;
    message << "Newton did not converge at " << what << " (|R| = " << r << " after "
            << parameters.max_newton_iterations << " iterations)";
    factorized = false;
    throw NumericalFailure(message.str());
  }
} // namespace myocem::mechanics
