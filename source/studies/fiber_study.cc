#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/base/progress_reporter.h>
#include <myocem/io/plot.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/io/vtu_writer.h>
#include <myocem/studies/fiber_study.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <fstream>
#include <sstream>
#include <tuple>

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
    fibers::FiberParameters::declare_parameters(prm, /*with_box_extent=*/true);
    prm.enter_subsection("Fibers");
    prm.declare_entry("Stretch", "1", dealii::Patterns::Double(0),
                      "Uniform fiber stretch lambda imposed on the fibers (no mechanics in this study).");
    prm.declare_entry("Diffusion geometry", "deformed", dealii::Patterns::Selection("deformed|reference"),
                      "deformed: diffusion along the stretched fiber (element lengths lambda times the "
                      "reference ones); reference: in reference coordinates.");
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
    fiber_parameters.parse_parameters(prm, file, /*with_box_extent=*/true);
    prm.enter_subsection("Fibers");
    stretch               = prm.get_double("Stretch");
    diffusion_on_deformed = prm.get("Diffusion geometry") == "deformed";
    prm.leave_subsection();
    prm.enter_subsection("Time stepping");
    end_time_ms = prm.get_double("End time");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    output_interval_ms = prm.get_double("Output interval");
    prm.leave_subsection();

    const auto check = [&](bool ok, const std::string &entry, const std::string &what) {
      file.check(ok, entry, what);
    };
    fiber_parameters.check_box(file);
    check(stretch > 0, "Fibers/Stretch", "must be > 0");
    const double ratio = output_interval_ms / fiber_parameters.monodomain.dt_splitting;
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
    const auto all    = fiber_parameters.make_fibers();
    auto       groups = fibers::make_fiber_groups(all, model, model_type_1, fiber_parameters, stimulus, rank, ranks);
    for (auto &g : groups)
      g.solver->set_stretch(diffusion_on_deformed ? stretch : 1.0);
    const double resting_sarcomere_length_um = fiber_parameters.resting_sarcomere_length_um;

    io::TimeseriesWriter csv;
    if (context.is_root())
      csv.open(context.output->file("timeseries.csv"), {"time_ms", "Vm_probe_1_mV", "Vm_probe_2_mV"});
    io::PolylineSeries  vtu(context.output->path(), "fibers", comm);
    std::vector<double> output_values;
    const auto          write_vtu = [&](const double t) {
      io::PolylineData    data;
      std::vector<double> vm_values, gamma_values, length_values, fiber_ids;
      for (const auto &g : groups)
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

    const double     dt      = fiber_parameters.monodomain.dt_splitting;
    const long       n_steps = std::lround(end_time_ms / dt);
    const long       every   = output_interval_ms > 0 ? std::lround(output_interval_ms / dt) : 0;
    ProgressReporter progress(context.log, end_time_ms);
    // timeseries.csv follows global fiber 0, which lives on rank 0.
    const fibers::MonodomainSolver *first = nullptr;
    std::size_t                     p1 = 0, p2 = 0;
    for (const auto &g : groups)
      if (!g.global.empty() && g.global.front() == 0)
        {
          first = g.solver.get();
          std::tie(p1, p2) = fiber_parameters.probe_nodes(first->fiber(0));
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
        for (auto &g : groups)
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
      {
        csv.close();
        io::write_plot(context.output->file("timeseries.csv"), "timeseries",
                       "action potential at the two probes of fiber 0", "time (ms)",
                       {{"Vm (mV)", {"Vm_probe_1_mV", "Vm_probe_2_mV"}}}, context.log);
      }

    // Figures per fiber, gathered on rank 0 in global order: the conduction
    // velocity between the probes, the activation time of the fiber's ends
    // and the fraction of its nodes that were activated.
    std::vector<double> local; // triples (global number, velocity, end time, fraction)
    for (const auto &g : groups)
      for (std::size_t f = 0; f < g.solver->n_fibers(); ++f)
        {
          const auto &fiber = g.solver->fiber(f);
          const auto  s     = fiber.arc_lengths();
          const auto &ta    = g.solver->activation_times(f);
          const auto [a, b] = fiber_parameters.probe_nodes(fiber);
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
