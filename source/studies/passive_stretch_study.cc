#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/io/plot.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/studies/passive_stretch_study.h>

#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <ostream>

namespace myocem::studies
{
  void PassiveStretchStudy::declare_parameters(dealii::ParameterHandler &prm)
  {
    mechanics::TransverselyIsotropicMuscle::declare_parameters(prm);
    prm.enter_subsection("Geometry");
    prm.declare_entry("Length", "4", dealii::Patterns::Double(0), "Along the fibers (x), cm.");
    prm.declare_entry("Width", "2", dealii::Patterns::Double(0), "y, cm.");
    prm.declare_entry("Height", "2", dealii::Patterns::Double(0), "z, cm.");
    prm.declare_entry("Cells", "4, 2, 2", dealii::Patterns::List(dealii::Patterns::Integer(1), 3, 3),
                      "Hexahedra along x, y, z (Taylor-Hood Q2-Q1 elements).");
    prm.leave_subsection();
    prm.enter_subsection("Passive stretch");
    prm.declare_entry("Stretches", "0.75, 0.76, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.35, 1.375, 1.4",
                      dealii::Patterns::List(dealii::Patterns::Double(0)),
                      "Fiber stretches lambda of the end face, in any order.");
    prm.declare_entry("Maximum increment", "0.05", dealii::Patterns::Double(0),
                      "Largest stretch increment of a load step on the way to a stretch.");
    prm.declare_entry("Newton tolerance", "1e-10", dealii::Patterns::Double(0),
                      "Residual reduction at which Newton stops.");
    prm.leave_subsection();
  }

  void PassiveStretchStudy::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file)
  {
    material.parse_parameters(prm);
    prm.enter_subsection("Geometry");
    geometry.length = prm.get_double("Length");
    geometry.width  = prm.get_double("Width");
    geometry.height = prm.get_double("Height");
    const auto cells = dealii::Utilities::split_string_list(prm.get("Cells"));
    geometry.cells_x = std::stoi(cells[0]);
    geometry.cells_y = std::stoi(cells[1]);
    geometry.cells_z = std::stoi(cells[2]);
    prm.leave_subsection();
    prm.enter_subsection("Passive stretch");
    stretches.clear();
    for (const auto &s : dealii::Utilities::split_string_list(prm.get("Stretches")))
      stretches.push_back(std::stod(s));
    max_increment             = prm.get_double("Maximum increment");
    geometry.newton_tolerance = prm.get_double("Newton tolerance");
    prm.leave_subsection();
    file.check(!stretches.empty() && *std::min_element(stretches.begin(), stretches.end()) > 0,
               "Passive stretch/Stretches", "needs stretches > 0");
    file.check(max_increment > 0, "Passive stretch/Maximum increment", "must be > 0");
  }

  void PassiveStretchStudy::run(const RunContext &context)
  {
    if (!context.is_root())
      return; // the serial mechanics solver runs on rank 0
    // Up from lambda = 1 through the stretches above 1, and down from the
    // reference state through those below, in load steps of at most the
    // maximum increment.
    std::map<double, std::pair<double, double>> stress; // lambda -> (nominal stress kPa, max |J - 1|)
    std::map<double, unsigned>                  iterations;
    for (const int direction : {+1, -1})
      {
        mechanics::QuasiStaticSolver solver(material, geometry);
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
            const int    steps = std::max(1, static_cast<int>(std::ceil(std::fabs(target - current) / max_increment - 1e-9)));
            const double from  = current;
            unsigned     n     = 0;
            for (int k = 1; k <= steps; ++k)
              n = solver.solve_stretch(from + (target - from) * k / steps, context.log);
            current            = target;
            stress[target]     = {solver.nominal_stress(), solver.max_volume_change()};
            iterations[target] = n;
          }
        if (context.log)
          *context.log << "  " << solver.n_dofs() << " degrees of freedom" << std::endl;
      }

    io::TimeseriesWriter csv(context.output->file("stretch.csv"),
                             {"stretch", "nominal_stress_N_per_cm2", "closed_form_N_per_cm2"});
    std::vector<double> lambda, computed, exact, error;
    double              worst_error = 0, worst_j = 0;
    for (double s : stretches)
      {
        const double P = 0.1 * stress[s].first, Pex = 0.1 * material.uniaxial_nominal_stress(s); // kPa -> N/cm^2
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
  }

  MYOCEM_REGISTER_STUDY(PassiveStretchStudy, "passive stretch",
                        "The passive specimen stretched along its fibers by the 3D mixed u-p solver, against "
                        "the closed-form homogeneous uniaxial stretch.")
} // namespace myocem::studies
