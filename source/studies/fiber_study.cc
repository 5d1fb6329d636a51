#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/base/progress_reporter.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/io/vtu_writer.h>
#include <myocem/studies/fiber_study.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <fstream>
#include <sstream>

#include <algorithm>
#include <cmath>
#include <limits>
#include <ostream>

namespace myocem::studies
{
  FiberStudy::FiberStudy()
    : model("shorten_2007_fast")
    , model_type_1("shorten_2007_slow")
  {}

  void FiberStudy::declare_parameters(dealii::ParameterHandler &prm)
  {
    cell::CellModel::declare_parameters(prm);
    cell::Stimulus::declare_parameters(prm);
    prm.enter_subsection("Cell model");
    prm.declare_entry("Model of type I fibers", "shorten_2007_slow",
                      dealii::Patterns::Selection(cell::model_names_pattern()),
                      "The cell model of fibers of type I; `Model` is that of type II fibers. Its "
                      "parameters are the defaults of the model.");
    prm.leave_subsection();
    prm.enter_subsection("Fibers");
    prm.declare_entry("Geometry", "box", dealii::Patterns::Selection("box|file"),
                      "box: fibers generated for the box below; file: read from `Fiber file`.");
    prm.declare_entry("Fiber file", "", dealii::Patterns::FileName(),
                      "Fibers in myocem's text format (doc/fibers.md), relative to the .prm file.");
    prm.declare_entry("Fiber type", "2", dealii::Patterns::Integer(1, 2),
                      "Type of the generated fibers: 1 (slow twitch) or 2 (fast twitch).");
    prm.declare_entry("Motor unit discharge times file", "", dealii::Patterns::FileName(),
                      "Text file of `motor_unit time_ms` lines: the fibers of a motor unit are "
                      "stimulated at its discharge times (pulses of subsection Stimulus); empty: every "
                      "fiber follows the protocol of subsection Stimulus.");
    prm.declare_entry("Resting sarcomere length", "2.0", dealii::Patterns::Double(0),
                      "l_S0 in um: the output's sarcomere length is lambda l_S0.");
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
    prm.declare_entry("Activation threshold", "-20", dealii::Patterns::Double(),
                      "Vm that marks activation, mV (below the peak of the type I action potential, about 0 mV in a fiber).");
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
    prm.enter_subsection("Cell model");
    model_type_1 = cell::CellModel(prm.get("Model of type I fibers"));
    prm.leave_subsection();
    prm.enter_subsection("Fibers");
    box.type           = prm.get_integer("Fiber type");
    resting_sarcomere_length_um = prm.get_double("Resting sarcomere length");
    file_fibers.clear();
    if (prm.get("Geometry") == "file")
      {
        const std::string entry = "Fibers/Fiber file";
        const std::string path  = file.resolve_path(prm.get("Fiber file"));
        if (prm.get("Fiber file").empty())
          throw InputError(file.where(entry) + "entry '" + entry + "': Geometry = file needs a fiber file");
        file.require_readable(entry, path);
        file_fibers = fibers::read_fiber_file(path);
      }
    discharge_times.clear();
    if (!prm.get("Motor unit discharge times file").empty())
      {
        const std::string entry = "Fibers/Motor unit discharge times file";
        const std::string path  = file.resolve_path(prm.get("Motor unit discharge times file"));
        file.require_readable(entry, path);
        std::ifstream in(path);
        std::string   line;
        unsigned      number = 0;
        while (std::getline(in, line))
          {
            ++number;
            line = line.substr(0, line.find('#'));
            std::istringstream words(line);
            long               unit;
            double             time;
            std::string        rest;
            if (line.find_first_not_of(" \t\r") == std::string::npos)
              continue;
            if (!(words >> unit >> time) || (words >> rest) || unit < 0 || !(time >= 0))
              throw InputError(path + ":" + std::to_string(number) +
                               ": expected 'motor_unit time_ms' (a unit number >= 0, a time >= 0)");
            discharge_times[unit].push_back(time);
          }
      }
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
      file.check(ok, entry, what);
    };
    const double piece = box.length / box.n_compartments;
    check(!file_fibers.empty() || (box.ds > 0 && box.ds <= 0.5 * piece), "Fibers/Node spacing",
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

    // Whole fibers per rank, in contiguous blocks of the global numbering;
    // on each rank one solver per fiber type (each with its cell model).
    const auto        all   = file_fibers.empty() ? fibers::make_box_fibers(box) : file_fibers;
    const std::size_t begin = all.size() * rank / ranks, end = all.size() * (rank + 1) / ranks;
    struct Group
    {
      const cell::CellModel                    *model;
      std::vector<std::size_t>                  global; // global fiber numbers
      std::unique_ptr<fibers::MonodomainSolver> solver;
    };
    std::vector<Group> groups;
    for (unsigned type : {1u, 2u})
      {
        Group g{type == 1 ? &model_type_1 : &model, {}, nullptr};
        std::vector<fibers::Fiber> mine;
        for (std::size_t f = begin; f < end; ++f)
          if (all[f].type == type)
            {
              g.global.push_back(f);
              mine.push_back(all[f]);
            }
        if (mine.empty())
          continue;
        g.solver = std::make_unique<fibers::MonodomainSolver>(*g.model, mine, monodomain);
        g.solver->set_stimulus(stimulus);
        if (!stimulated_compartments.empty())
          g.solver->set_firing([this](const fibers::Fiber &f) {
            return std::find(stimulated_compartments.begin(), stimulated_compartments.end(), f.compartment) !=
                   stimulated_compartments.end();
          });
        if (!discharge_times.empty())
          for (std::size_t f = 0; f < mine.size(); ++f)
            {
              const auto it = discharge_times.find(mine[f].motor_unit);
              g.solver->set_fiber_stimulus(f, cell::Stimulus::from_times(stimulus.amplitude(), stimulus.duration(),
                                                                         it == discharge_times.end()
                                                                           ? std::vector<double>()
                                                                           : it->second));
            }
        g.solver->set_stretch(diffusion_on_deformed ? stretch : 1.0);
        groups.push_back(std::move(g));
      }

    // Probes: the nodes nearest to the probe positions (fractions of length).
    const auto node_at = [](const fibers::Fiber &f, double fraction) {
      const auto  s    = f.arc_lengths();
      const double at  = fraction * s.back();
      std::size_t  best = 0;
      for (std::size_t i = 0; i < s.size(); ++i)
        if (std::fabs(s[i] - at) < std::fabs(s[best] - at))
          best = i;
      return best;
    };
    io::TimeseriesWriter csv;
    if (context.is_root())
      csv.open(context.output->file("timeseries.csv"), {"time_ms", "Vm_probe_1_mV", "Vm_probe_2_mV"});
    io::PolylineSeries  vtu(context.output->path(), "fibers", comm);
    std::vector<double> output_values;
    const auto          write_vtu = [&](const double t) {
      io::PolylineData    data;
      std::vector<double> vm_values, gamma_values, length_values, fiber_ids;
      for (const Group &g : groups)
        {
          const bool has_gamma = [&] {
            for (unsigned k = 0; k < g.model->n_outputs(); ++k)
              if (std::string(g.model->kernels().output_names[k]) == "gamma")
                return true;
            return false;
          }();
          for (std::size_t f = 0; f < g.solver->n_fibers(); ++f)
            {
              const auto &fiber = g.solver->fiber(f);
              data.line_sizes.push_back(fiber.nodes.size());
              if (has_gamma)
                g.solver->outputs(f, t, output_values);
              for (std::size_t i = 0; i < fiber.nodes.size(); ++i)
                {
                  // Drawn stretched along x (the fiber direction of the box).
                  data.points.push_back({{fiber.nodes[i][0] * stretch, fiber.nodes[i][1], fiber.nodes[i][2]}});
                  vm_values.push_back(g.solver->membrane_potential(f, i));
                  gamma_values.push_back(
                    has_gamma ? output_values[g.model->output_index("gamma") * g.solver->cells(f).ld() + i] : 0.0);
                  length_values.push_back(stretch * resting_sarcomere_length_um);
                  fiber_ids.push_back(g.global[f]);
                }
            }
        }
      data.fields.emplace_back("Vm_mV", vm_values);
      data.fields.emplace_back("gamma", gamma_values);
      data.fields.emplace_back("sarcomere_length_um", length_values);
      data.fields.emplace_back("fiber", fiber_ids);
      vtu.write(t, data);
    };

    const double     dt      = monodomain.dt_splitting;
    const long       n_steps = std::lround(end_time_ms / dt);
    const long       every   = output_interval_ms > 0 ? std::lround(output_interval_ms / dt) : 0;
    ProgressReporter progress(context.log, end_time_ms);
    // timeseries.csv follows global fiber 0, which lives on rank 0.
    const fibers::MonodomainSolver *first = nullptr;
    std::size_t                     p1 = 0, p2 = 0;
    for (const Group &g : groups)
      if (!g.global.empty() && g.global.front() == 0)
        {
          first = g.solver.get();
          p1    = node_at(first->fiber(0), probes[0]);
          p2    = node_at(first->fiber(0), probes[1]);
        }
    const auto sample = [&](const double t) {
      if (context.is_root() && first)
        csv.add_row({t, first->membrane_potential(0, p1), first->membrane_potential(0, p2)});
      if (output_interval_ms > 0)
        write_vtu(t);
    };
    sample(0);
    for (long k = 0; k < n_steps; ++k)
      {
        const double t = (k + 1) * dt;
        for (Group &g : groups)
          {
            g.solver->step(k * dt);
            for (std::size_t f = 0; f < g.solver->n_fibers(); ++f)
              if (!std::isfinite(g.solver->membrane_potential(f, 0)))
                throw RunError("Vm is not finite at t = " + std::to_string(t) + " ms on fiber " +
                               std::to_string(g.global[f]) + "; try smaller time steps");
          }
        if (every > 0 && (k + 1) % every == 0)
          sample(t);
        progress.update(t);
      }
    progress.finish(end_time_ms);
    if (context.is_root())
      csv.close();

    // Figures per fiber, gathered on rank 0 in global order: the conduction
    // velocity between the probes, the activation time of the fiber's ends
    // and the fraction of its nodes that were activated.
    std::vector<double> local; // triples (global number, velocity, end time, fraction)
    for (const Group &g : groups)
      for (std::size_t f = 0; f < g.solver->n_fibers(); ++f)
        {
          const auto &fiber = g.solver->fiber(f);
          const auto  s     = fiber.arc_lengths();
          const auto &ta    = g.solver->activation_times(f);
          const std::size_t a = node_at(fiber, probes[0]), b = node_at(fiber, probes[1]);
          const double      fraction =
            std::count_if(ta.begin(), ta.end(), [](double x) { return !std::isnan(x); }) / double(ta.size());
          local.insert(local.end(), {double(g.global[f]), std::fabs(s[b] - s[a]) / std::fabs(ta[b] - ta[a]) * 10.0,
                                     std::max(ta.front(), ta.back()), fraction}); // cm/ms -> m/s
        }
    std::vector<double> gathered;
    for (const auto &part : dealii::Utilities::MPI::gather(comm, local, 0))
      gathered.insert(gathered.end(), part.begin(), part.end());
    if (!context.is_root())
      return;
    const std::size_t   n = all.size();
    std::vector<double> v_ref(n), t_end(n), active(n);
    for (std::size_t k = 0; k + 4 <= gathered.size(); k += 4)
      {
        const std::size_t f = static_cast<std::size_t>(gathered[k]);
        v_ref[f]            = gathered[k + 1];
        t_end[f]            = gathered[k + 2];
        active[f]           = gathered[k + 3];
      }
    // Only fibers that fired count for the velocities (SER·6a).
    double      sum = 0, latest = -1;
    std::size_t fired = 0;
    for (std::size_t f = 0; f < n; ++f)
      if (active[f] > 0.5)
        {
          sum += v_ref[f];
          latest = std::max(latest, t_end[f]);
          ++fired;
        }
    const double v = fired ? sum / fired : std::nan("");
    context.summary->add("conduction_velocity_m_per_s", v * stretch);
    context.summary->add("conduction_velocity_reference_m_per_s", v);
    context.summary->add("activation_time_at_end_ms", fired ? latest : std::nan(""));
    context.summary->add("activated_fraction_per_fiber", active);
    std::vector<double> v_spatial(n);
    for (std::size_t f = 0; f < n; ++f)
      v_spatial[f] = active[f] > 0.5 ? v_ref[f] * stretch : 0.0; // 0: the fiber did not fire
    context.summary->add("conduction_velocity_per_fiber_m_per_s", v_spatial);
    context.summary->add("stretch", stretch);
    context.summary->add("n_fibers", static_cast<double>(n));
    context.summary->add("nodes_per_fiber", static_cast<double>(all.front().nodes.size()));
  }

  MYOCEM_REGISTER_STUDY(FiberStudy, "fibers",
                        "Action potentials along the fibers of a box-shaped muscle at a fixed stretch: "
                        "monodomain with the cell model at every node, operator splitting, compartments.")
} // namespace myocem::studies
