#include <myocem/base/input_error.h>
#include <myocem/base/output_directory.h>
#include <myocem/base/parameter_file.h>
#include <myocem/io/plot.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/io/vtu_writer.h>
#include <myocem/mechanics/fusiform_muscle.h>
#include <myocem/studies/passive_stretch_study.h>

#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <algorithm>
#include <sstream>
#include <cstdio>
#include <cmath>
#include <map>
#include <ostream>

namespace myocem::studies
{
  void PassiveStretchStudy::declare_parameters(dealii::ParameterHandler &prm)
  {
    mechanics::declare_material_parameters(prm);
    mechanics::QuasiStaticSolver::declare_parameters(prm);
    prm.enter_subsection("Geometry");
    prm.declare_entry("Refinements", "0", dealii::Patterns::List(dealii::Patterns::Integer(0, 4)),
                      "Mesh levels to run: level k has 2^k times the cells in each direction. Several "
                      "give a mesh-convergence table; the summary's main figures are the finest level's.");
    prm.leave_subsection();
    prm.enter_subsection("Passive stretch");
    prm.declare_entry("Stretches", "0.75, 0.76, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.35, 1.375, 1.4",
                      dealii::Patterns::List(dealii::Patterns::Double(0)),
                      "Fiber stretches lambda of the end face, in any order.");
    prm.declare_entry("Maximum increment", "0.05", dealii::Patterns::Double(0),
                      "Largest stretch increment of a load step on the way to a stretch.");
    prm.declare_entry("Maximum step halvings", "3", dealii::Patterns::Integer(0, 10),
                      "A load step whose Newton iteration does not converge is done again as two of half "
                      "the increment, nested up to this many times; then the run stops with a message "
                      "naming the stretch, after writing the body at the last converged one.");
    prm.leave_subsection();
  }

  void PassiveStretchStudy::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file)
  {
    material = mechanics::create_material(prm);
    geometry = mechanics::QuasiStaticSolver::parse_parameters(prm, file);
    prm.enter_subsection("Geometry");
    refinements.clear();
    for (const auto &r : dealii::Utilities::split_string_list(prm.get("Refinements")))
      refinements.push_back(std::stoi(r));
    prm.leave_subsection();
    prm.enter_subsection("Passive stretch");
    stretches.clear();
    for (const auto &s : dealii::Utilities::split_string_list(prm.get("Stretches")))
      stretches.push_back(std::stod(s));
    max_increment     = prm.get_double("Maximum increment");
    max_step_halvings = prm.get_integer("Maximum step halvings");
    prm.leave_subsection();
    file.check(!stretches.empty() && *std::min_element(stretches.begin(), stretches.end()) > 0,
               "Passive stretch/Stretches", "needs stretches > 0");
    file.check(max_increment > 0, "Passive stretch/Maximum increment", "must be > 0");
  }

  void PassiveStretchStudy::run(const RunContext &context)
  {
    // Per mesh level: up from lambda = 1 through the stretches above 1, and
    // down from the reference state through those below, in load steps of at
    // most the maximum increment.
    std::map<double, std::pair<double, double>> stress; // lambda -> (nominal stress kPa, max |J - 1|)
    std::vector<double>                         per_level_stress, per_level_dofs, per_level_balance, per_level_j;
    // body.pvd: the deformed body at each stretch (ParaView's "time" is the stretch).
    io::PolylineSeries body(context.output->path(), "body", context.comm);
    for (const unsigned level : refinements)
      {
        mechanics::QuasiStaticSolver::Parameters g = geometry;
        // The box, the mesh file or the fusiform shape refined as a whole
        // (for the box the same mesh as 2^level times the cells), with the
        // levels that geometric multigrid needs.
        g.box_refinements += level;
        g.global_refinements += level;
        if (g.fusiform)
          {
            auto shape = std::make_shared<mechanics::FusiformMuscle>(*g.fusiform);
            shape->refinements += level;
            g.fusiform = shape;
          }
        stress.clear();
        double dofs = 0, balance = 0, linear_iterations = 0, linear_solves = 0;
        for (const int direction : {+1, -1})
          {
            mechanics::QuasiStaticSolver solver(*material, g, context.comm);
            std::vector<double>          targets;
            for (double s : stretches)
              if ((direction > 0 && s >= 1) || (direction < 0 && s < 1))
                targets.push_back(s);
            std::sort(targets.begin(), targets.end());
            if (direction < 0)
              std::reverse(targets.begin(), targets.end());
            double current = 1;
            for (double target : targets)
              {
                const int steps = std::max(1, int(std::ceil(std::fabs(target - current) / max_increment - 1e-9)));
                for (int k = 1; k <= steps; ++k)
                  {
                    const double lambda = current + (target - current) * k / steps;
                    try
                      {
                        solver.solve_stretch_with_retry(lambda, max_step_halvings, context.log);
                      }
                    catch (const NumericalFailure &e)
                      {
                        // The body at the last converged stretch, then stop.
                        const double good = current + (target - current) * (k - 1) / steps;
                        body.write(good, solver.body_output());
                        std::ostringstream message;
                        message << "the load step to lambda = " << lambda << " failed after " << max_step_halvings
                                << " halvings of its increment: " << e.what()
                                << "; body.pvd holds the last converged state, lambda = " << good;
                        throw NumericalFailure(message.str());
                      }
                  }
                current        = target;
                stress[target] = {solver.nominal_stress(), solver.max_volume_change()};
                if (level == refinements.back())
                  body.write(target, solver.body_output());
                // Equal and opposite end reactions (kPa cm^2, against 1e-3 at rest).
                balance = std::max(balance, std::fabs(solver.reaction_force() + solver.reaction_force_at_start()) /
                                              std::max(std::fabs(solver.reaction_force()), 1e-3));
              }
            dofs = solver.n_dofs();
            linear_iterations += solver.n_linear_iterations();
            linear_solves += solver.n_linear_solves();
          }
        if (context.log)
          {
            *context.log << "  level " << level << ": " << dofs << " degrees of freedom";
            if (linear_iterations > 0)
              *context.log << ", " << linear_iterations / linear_solves << " GMRES iterations per Newton iteration";
            *context.log << std::endl;
          }
        per_level_stress.push_back(0.1 * stress[stretches.back()].first);
        per_level_dofs.push_back(dofs);
        per_level_balance.push_back(balance);
        double j = 0;
        for (const auto &entry : stress)
          j = std::max(j, entry.second.second);
        per_level_j.push_back(j);
      }

    if (!context.is_root())
      return;
    io::TimeseriesWriter csv(context.output->file("stretch.csv"),
                             {"stretch", "nominal_stress_N_per_cm2", "closed_form_N_per_cm2"});
    std::vector<double> lambda, computed, exact, error;
    double              worst_error = 0, worst_j = 0;
    for (double s : stretches)
      {
        const double P = 0.1 * stress[s].first, Pex = 0.1 * material->uniaxial_nominal_stress(s); // kPa -> N/cm^2
        lambda.push_back(s);
        computed.push_back(P);
        exact.push_back(Pex);
        const double e = std::fabs(P - Pex) / std::max(std::fabs(Pex), 1e-3);
        error.push_back(e);
        worst_error = std::max(worst_error, e);
        worst_j     = std::max(worst_j, stress[s].second);
      }
    std::vector<std::size_t> order(lambda.size());
    for (std::size_t i = 0; i < order.size(); ++i)
      order[i] = i;
    std::sort(order.begin(), order.end(), [&](auto a, auto b) { return lambda[a] < lambda[b]; });
    for (auto i : order)
      csv.add_row({lambda[i], computed[i], exact[i]});
    csv.close();
    io::write_plot(context.output->file("stretch.csv"), "stretch", "passive stress-stretch of the specimen",
                   "stretch", {{"nominal stress (N/cm^2)", {"nominal_stress_N_per_cm2", "closed_form_N_per_cm2"}}},
                   context.log);
    context.summary->add("stretch", lambda);
    context.summary->add("nominal_stress_N_per_cm2", computed);
    context.summary->add("closed_form_nominal_stress_N_per_cm2", exact);
    context.summary->add("max_relative_difference", worst_error);
    context.summary->add("max_volume_change", worst_j);
    context.summary->add_text("boundary_conditions", geometry.clamped_ends ? "clamped ends" : "sliding ends");
    context.summary->add("dofs_per_refinement", per_level_dofs);
    context.summary->add("last_stretch_nominal_stress_per_refinement_N_per_cm2", per_level_stress);
    context.summary->add("end_reaction_imbalance_per_refinement", per_level_balance);
    context.summary->add("max_volume_change_per_refinement", per_level_j);
  }

  MYOCEM_REGISTER_STUDY(PassiveStretchStudy, "passive stretch",
                        "The passive specimen stretched along its fibers by the 3D mixed u-p solver, against "
                        "the closed-form homogeneous uniaxial stretch.")
} // namespace myocem::studies
