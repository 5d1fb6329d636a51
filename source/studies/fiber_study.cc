#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/base/progress_reporter.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/io/vtu_writer.h>
#include <myocem/studies/fiber_study.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <ostream>

namespace myocem::studies
{
  FiberStudy::FiberStudy()
    : model("shorten_2007_fast")
  {}

  void FiberStudy::declare_parameters(dealii::ParameterHandler &prm)
  {
    cell::CellModel::declare_parameters(prm);
    cell::Stimulus::declare_parameters(prm);
    prm.enter_subsection("Fibers");
    prm.declare_entry("Length", "12", dealii::Patterns::Double(0), "Length of the box along the fibers, cm.");
    prm.declare_entry("Width", "2", dealii::Patterns::Double(0), "Extent across the fibers (y), cm.");
    prm.declare_entry("Height", "2", dealii::Patterns::Double(0), "Extent across the fibers (z), cm.");
    prm.declare_entry("Fibers in y", "1", dealii::Patterns::Integer(1), "Number of fibers across y.");
    prm.declare_entry("Fibers in z", "1", dealii::Patterns::Integer(1), "Number of fibers across z.");
    prm.declare_entry("Node spacing", "0.01", dealii::Patterns::Double(0),
                      "Largest distance of fiber nodes in the reference configuration, cm (0.01 cm = 100 um).");
    prm.declare_entry("Compartments", "1", dealii::Patterns::Integer(1),
                      "Compartments in series along the length (1: SPA, n: SER·n); fibers of adjacent "
                      "compartments meet end to end without electrical coupling.");
    prm.declare_entry("Stimulated compartments", "all", dealii::Patterns::Anything(),
                      "all, or a comma-separated list of compartment numbers from 0 (SER·6a: 0).");
    prm.declare_entry("Junction position", "0.5", dealii::Patterns::Double(0, 1),
                      "Position of the neuromuscular junction along each fiber, as a fraction of its length.");
    prm.declare_entry("Stimulus width", "0.1", dealii::Patterns::Double(0),
                      "Length of fiber around the junction that the stimulus current acts on, cm.");
    prm.declare_entry("Stretch", "1", dealii::Patterns::Double(0),
                      "Uniform fiber stretch lambda imposed on the fibers (no mechanics in this study).");
    prm.declare_entry("Diffusion geometry", "deformed", dealii::Patterns::Selection("deformed|reference"),
                      "deformed: diffusion along the stretched fiber (element lengths lambda times the "
                      "reference ones); reference: in reference coordinates.");
    prm.declare_entry("Probe positions", "0.6667, 0.8333", dealii::Patterns::List(dealii::Patterns::Double(0, 1)),
                      "Two positions along the fibers (fractions of their length) whose activation "
                      "times give the conduction velocity; away from the junction and the ends.");
    prm.leave_subsection();
    prm.enter_subsection("Monodomain");
    prm.declare_entry("Conductivity", "3.828", dealii::Patterns::Double(0), "sigma, mS/cm.");
    prm.declare_entry("Surface to volume ratio", "500", dealii::Patterns::Double(0), "Am, 1/cm.");
    prm.declare_entry("Splitting", "strang", dealii::Patterns::Selection("strang|godunov"),
                      "Operator splitting of the cell model (0D) and the diffusion (1D).");
    prm.declare_entry("Splitting time step", "2e-3", dealii::Patterns::Double(0), "ms.");
    prm.declare_entry("0D time step", "1e-3", dealii::Patterns::Double(0),
                      "ms; under Strang it must divide half the splitting step a whole number of times.");
    prm.declare_entry("1D time step", "2e-3", dealii::Patterns::Double(0),
                      "ms; it must divide the splitting step a whole number of times.");
    prm.declare_entry("Scheme", "semi implicit", dealii::Patterns::Selection(cell::TimeIntegrator::scheme_names()),
                      "Time integration of the cell model.");
    prm.declare_entry("Activation threshold", "0", dealii::Patterns::Double(), "Vm that marks activation, mV.");
    prm.leave_subsection();
    prm.enter_subsection("Time stepping");
    prm.declare_entry("End time", "40", dealii::Patterns::Double(0), "Simulated time, ms.");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    prm.declare_entry("Output interval", "1", dealii::Patterns::Double(0),
                      "Simulated time between outputs of fibers.pvd and rows of timeseries.csv, ms; 0: no VTU.");
    prm.leave_subsection();
  }

  void FiberStudy::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file)
  {
    model.parse_parameters(prm, file);
    stimulus.parse_parameters(prm, file);
    prm.enter_subsection("Fibers");
    box.length         = prm.get_double("Length");
    box.width          = prm.get_double("Width");
    box.height         = prm.get_double("Height");
    box.n_y            = prm.get_integer("Fibers in y");
    box.n_z            = prm.get_integer("Fibers in z");
    box.ds             = prm.get_double("Node spacing");
    box.n_compartments = prm.get_integer("Compartments");
    box.nmj_fraction   = prm.get_double("Junction position");
    monodomain.stimulus_width = prm.get_double("Stimulus width");
    stretch                   = prm.get_double("Stretch");
    diffusion_on_deformed     = prm.get("Diffusion geometry") == "deformed";
    probes.clear();
    for (const auto &p : dealii::Utilities::split_string_list(prm.get("Probe positions")))
      probes.push_back(std::stod(p));
    const std::string which = prm.get("Stimulated compartments");
    stimulated_compartments.clear();
    if (which != "all")
      for (const auto &c : dealii::Utilities::split_string_list(which))
        {
          const std::string entry = "Fibers/Stimulated compartments";
          try
            {
              const int k = std::stoi(c);
              if (k < 0 || k >= static_cast<int>(box.n_compartments))
                throw std::out_of_range(c);
              stimulated_compartments.push_back(k);
            }
          catch (const std::exception &)
            {
              throw InputError(file.where(entry) + "entry '" + entry + "': '" + c + "' is not a compartment " +
                               "number from 0 to " + std::to_string(box.n_compartments - 1));
            }
        }
    prm.leave_subsection();
    prm.enter_subsection("Monodomain");
    monodomain.conductivity         = prm.get_double("Conductivity");
    monodomain.surface_to_volume    = prm.get_double("Surface to volume ratio");
    monodomain.splitting            = prm.get("Splitting") == "strang" ? fibers::MonodomainSolver::Splitting::strang
                                                                      : fibers::MonodomainSolver::Splitting::godunov;
    monodomain.dt_splitting         = prm.get_double("Splitting time step");
    monodomain.dt_0d                = prm.get_double("0D time step");
    monodomain.dt_1d                = prm.get_double("1D time step");
    monodomain.scheme               = cell::TimeIntegrator::parse_scheme(prm.get("Scheme"));
    monodomain.activation_threshold = prm.get_double("Activation threshold");
    prm.leave_subsection();
    prm.enter_subsection("Time stepping");
    end_time_ms = prm.get_double("End time");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    output_interval_ms = prm.get_double("Output interval");
    prm.leave_subsection();

    try
      {
        fibers::MonodomainSolver::check_time_steps(monodomain);
      }
    catch (const InputError &e)
      {
        throw InputError(file.where("Monodomain/0D time step") + "subsection 'Monodomain': " + e.what());
      }
    const auto check = [&](bool ok, const std::string &entry, const std::string &what) {
      if (!ok)
        throw InputError(file.where(entry) + "entry '" + entry + "': " + what);
    };
    const double piece = box.length / box.n_compartments;
    check(box.ds > 0 && box.ds <= 0.5 * piece, "Fibers/Node spacing",
          "must be > 0 and give at least two elements per compartment fiber");
    check(stretch > 0, "Fibers/Stretch", "must be > 0");
    check(probes.size() == 2 && probes[0] != probes[1], "Fibers/Probe positions", "needs two different positions");
    const double ratio = output_interval_ms / monodomain.dt_splitting;
    check(output_interval_ms == 0 || std::fabs(ratio - std::round(ratio)) < 1e-9 * ratio, "Output/Output interval",
          "must be 0 or a whole multiple of the splitting time step");
  }

  void FiberStudy::run(const RunContext &context)
  {
    const MPI_Comm comm  = context.comm;
    const unsigned rank  = dealii::Utilities::MPI::this_mpi_process(comm);
    const unsigned ranks = dealii::Utilities::MPI::n_mpi_processes(comm);

    // Whole fibers per rank, in contiguous blocks of the global numbering.
    const auto        all   = fibers::make_box_fibers(box);
    const std::size_t begin = all.size() * rank / ranks, end = all.size() * (rank + 1) / ranks;
    std::vector<fibers::Fiber> mine(all.begin() + begin, all.begin() + end);
    fibers::MonodomainSolver   solver(model, mine, monodomain);
    solver.set_stimulus(stimulus);
    if (!stimulated_compartments.empty())
      solver.set_firing([this](const fibers::Fiber &f) {
        return std::find(stimulated_compartments.begin(), stimulated_compartments.end(), f.compartment) !=
               stimulated_compartments.end();
      });
    solver.set_stretch(diffusion_on_deformed ? stretch : 1.0);

    // Probes: nodes of each fiber nearest to the probe positions.
    const double piece = box.length / box.n_compartments;
    const auto   node_at = [&](const fibers::Fiber &f, double fraction) {
      const auto  s = f.arc_lengths();
      std::size_t best = 0;
      for (std::size_t i = 0; i < s.size(); ++i)
        if (std::fabs(s[i] - fraction * piece) < std::fabs(s[best] - fraction * piece))
          best = i;
      return best;
    };
    io::TimeseriesWriter csv;
    if (context.is_root())
      csv.open(context.output->file("timeseries.csv"), {"time_ms", "Vm_probe_1_mV", "Vm_probe_2_mV"});
    io::PolylineSeries vtu(context.output->path(), "fibers", comm);
    const bool         has_gamma = [&] {
      for (unsigned k = 0; k < model.n_outputs(); ++k)
        if (std::string(model.kernels().output_names[k]) == "gamma")
          return true;
      return false;
    }();
    std::vector<double> output_values;
    const auto          write_vtu = [&](const double t) {
      io::PolylineData data;
      std::vector<double> vm_values, gamma_values;
      for (std::size_t f = 0; f < solver.n_fibers(); ++f)
        {
          const auto &fiber = solver.fiber(f);
          data.line_sizes.push_back(fiber.nodes.size());
          if (has_gamma)
            solver.outputs(f, t, output_values);
          for (std::size_t i = 0; i < fiber.nodes.size(); ++i)
            {
              // The fibers drawn stretched along x from the box's start.
              data.points.push_back({fiber.nodes[i][0] * stretch, fiber.nodes[i][1], fiber.nodes[i][2]});
              vm_values.push_back(solver.membrane_potential(f, i));
              if (has_gamma)
                gamma_values.push_back(output_values[model.output_index("gamma") * solver.cells(f).ld() + i]);
            }
        }
      data.fields.emplace_back("Vm_mV", vm_values);
      if (has_gamma)
        data.fields.emplace_back("gamma", gamma_values);
      vtu.write(t, data);
    };

    const double      dt        = monodomain.dt_splitting;
    const long        n_steps   = std::lround(end_time_ms / dt);
    const long        every     = output_interval_ms > 0 ? std::lround(output_interval_ms / dt) : 0;
    ProgressReporter  progress(context.log, end_time_ms);
    const std::size_t p1 = solver.n_fibers() ? node_at(solver.fiber(0), probes[0]) : 0;
    const std::size_t p2 = solver.n_fibers() ? node_at(solver.fiber(0), probes[1]) : 0;
    const auto        sample = [&](const double t) {
      if (context.is_root() && solver.n_fibers())
        csv.add_row({t, solver.membrane_potential(0, p1), solver.membrane_potential(0, p2)});
      if (output_interval_ms > 0)
        write_vtu(t);
    };
    sample(0);
    for (long k = 0; k < n_steps; ++k)
      {
        solver.step(k * dt);
        const double t = (k + 1) * dt;
        for (std::size_t f = 0; f < solver.n_fibers(); ++f)
          if (!std::isfinite(solver.membrane_potential(f, 0)))
            throw RunError("Vm is not finite at t = " + std::to_string(t) + " ms on fiber " +
                           std::to_string(begin + f) + "; try smaller time steps");
        if (every > 0 && (k + 1) % every == 0)
          sample(t);
        progress.update(t);
      }
    progress.finish(end_time_ms);
    if (context.is_root())
      csv.close();

    // Figures: per fiber the conduction velocity between the probes and the
    // activation time of its ends, gathered on rank 0 in global order.
    std::vector<double> velocity_reference, end_activation, activated_fraction;
    for (std::size_t f = 0; f < solver.n_fibers(); ++f)
      {
        const auto  &fiber = solver.fiber(f);
        const auto   s     = fiber.arc_lengths();
        const auto  &ta    = solver.activation_times(f);
        const std::size_t a = node_at(fiber, probes[0]), b = node_at(fiber, probes[1]);
        velocity_reference.push_back(std::fabs(s[b] - s[a]) / std::fabs(ta[b] - ta[a]) * 10.0); // cm/ms -> m/s
        end_activation.push_back(std::max(ta.front(), ta.back()));
        activated_fraction.push_back(std::count_if(ta.begin(), ta.end(), [](double x) { return !std::isnan(x); }) /
                                     static_cast<double>(ta.size()));
      }
    const auto gather = [&](const std::vector<double> &local) {
      std::vector<double> global;
      for (const auto &part : dealii::Utilities::MPI::gather(comm, local, 0))
        global.insert(global.end(), part.begin(), part.end());
      return global;
    };
    const auto v_ref = gather(velocity_reference), t_end = gather(end_activation), active = gather(activated_fraction);
    if (!context.is_root())
      return;
    const auto mean = [](const std::vector<double> &v) {
      double sum = 0;
      for (double x : v)
        sum += x;
      return v.empty() ? std::nan("") : sum / v.size();
    };
    // Only fibers that fired count for the velocities (SER·6a).
    std::vector<double> fired_v, fired_end;
    for (std::size_t f = 0; f < v_ref.size(); ++f)
      if (active[f] > 0.5)
        {
          fired_v.push_back(v_ref[f]);
          fired_end.push_back(t_end[f]);
        }
    const double v = mean(fired_v);
    context.summary->add("conduction_velocity_m_per_s", v * stretch);
    context.summary->add("conduction_velocity_reference_m_per_s", v);
    context.summary->add("activation_time_at_end_ms", fired_end.empty() ? std::nan("") :
                                                                           *std::max_element(fired_end.begin(), fired_end.end()));
    context.summary->add("activated_fraction_per_fiber", active);
    context.summary->add("stretch", stretch);
    context.summary->add("n_fibers", static_cast<double>(all.size()));
    context.summary->add("nodes_per_fiber", static_cast<double>(all.front().nodes.size()));
  }

  MYOCEM_REGISTER_STUDY(FiberStudy, "fibers",
                        "Action potentials along the fibers of a box-shaped muscle at a fixed stretch: "
                        "monodomain with the cell model at every node, operator splitting, compartments.")
} // namespace myocem::studies
