#include <myocem/base/checkpoint.h>
#include <myocem/base/collective.h>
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
#include <optional>
#include <string>
#include <tuple>

#include <algorithm>
#include <cmath>
#include <limits>
#include <ostream>

namespace myocem::studies
{
  namespace
  {
    struct FiberFailure
    {
      double      t;
      std::size_t fiber; ///< global number
      std::size_t node;
      std::string field;
      double      position[3]; ///< reference, cm
    };

    /// n_steps splitting steps of every fiber from t0, each as 2^refinement
    /// finer ones; the first failure over all ranks (earliest time, then
    /// lowest fiber number), the same on every rank. Collective.
    std::optional<FiberFailure> advance_window(std::vector<fibers::FiberGroup> &groups, const double t0,
                                               const long n_steps, const double dt, const unsigned refinement,
                                               const MPI_Comm comm)
    {
      // Local candidate: time, global fiber, node, group, state (time inf: none).
      std::vector<double> local{std::numeric_limits<double>::infinity(), 0, 0, 0, 0};
      for (std::size_t gi = 0; gi < groups.size(); ++gi)
        {
          auto &solver = *groups[gi].solver;
          solver.clear_failure();
          long k = 0;
          for (; k < n_steps && !solver.failure(); ++k)
            solver.step(t0 + k * dt, refinement);
          solver.synchronize(t0 + k * dt); // adaptive 0D steps: every cell at the window's end
          solver.check_all_states(t0 + n_steps * dt);
          if (const auto &f = solver.failure())
            {
              const double global = groups[gi].global[f->fiber];
              if (f->t < local[0] || (f->t == local[0] && global < local[1]))
                local = {f->t, global, double(f->node), double(gi), double(f->state)};
            }
        }
      const auto all  = dealii::Utilities::MPI::all_gather(comm, local);
      unsigned   from = 0;
      for (unsigned r = 1; r < all.size(); ++r)
        if (all[r][0] < all[from][0] || (all[r][0] == all[from][0] && all[r][1] < all[from][1]))
          from = r;
      if (!std::isfinite(all[from][0]))
        return std::nullopt;
      // The owner describes the node; the others receive it.
      std::vector<double> where(3, 0.0);
      std::string         field;
      if (dealii::Utilities::MPI::this_mpi_process(comm) == from)
        {
          const auto &g     = groups[std::size_t(local[3])];
          const auto &fiber = g.solver->fiber(g.solver->failure()->fiber);
          for (unsigned d = 0; d < 3; ++d)
            where[d] = fiber.nodes[std::size_t(local[2])][d];
          field = g.model->kernels().state_names[unsigned(local[4])];
        }
      where = dealii::Utilities::MPI::broadcast(comm, where, from);
      field = dealii::Utilities::MPI::broadcast(comm, field, from);
      return FiberFailure{all[from][0], std::size_t(all[from][1]), std::size_t(all[from][2]), field,
                          {where[0], where[1], where[2]}};
    }
  } // namespace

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
                      "The cell model of fibers of type I; `Model` is that of type II fibers. Each takes its "
                      "constants from its own subsection `Cell model/<model>` (one subsection for both "
                      "if they are the same model).");
    cell::CellModel::declare_initial_state_entry(prm, "Initial state file of type I fibers",
                                                 "`Model of type I fibers`");
    prm.leave_subsection();
    fibers::FiberParameters::declare_parameters(prm, /*with_box_extent=*/true);
    emg::EmgRecorder::declare_parameters(prm);
    prm.enter_subsection("Fibers");
    prm.declare_entry("Stretch", "1", dealii::Patterns::Double(0),
                      "Uniform fiber stretch lambda imposed on the fibers (no mechanics in this study).");
    prm.declare_entry("Diffusion geometry", "deformed", dealii::Patterns::Selection("deformed|reference"),
                      "deformed: diffusion along the stretched fiber (element lengths lambda times the "
                      "reference ones); reference: in reference coordinates.");
    prm.leave_subsection();
    prm.enter_subsection("Time stepping");
    prm.declare_entry("End time", "40", dealii::Patterns::Double(0), "Simulated time, ms.");
    prm.declare_entry("Maximum step halvings", "3", dealii::Patterns::Integer(0, 10),
                      "A state of some fiber node that becomes NaN or infinite sends all fibers back to "
                      "the last output (or the last whole ms), from where the run goes on with the "
                      "splitting, 0D and 1D time steps halved, up to this many halvings in all; then the "
                      "run stops with a message naming the time, the state, the fiber and the node, after "
                      "writing the outputs up to the last good state. 0: stop at the first failure.");
    prm.declare_entry("Checkpoint interval", "0", dealii::Patterns::Double(0),
                      "Simulated time between checkpoints (ms, a whole multiple of the output interval, or "
                      "of 1 ms without output; 0: none), in OUTPUT/checkpoint/. `myocem FILE.prm -o OUTPUT "
                      "--restart` goes on from the latest one on the same number of ranks and gives the "
                      "results of the uninterrupted run. With checkpoints, SIGTERM or SIGINT stop the run "
                      "at the end of the running output interval, after a checkpoint there (exit status 4).");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    prm.declare_entry("Output interval", "1", dealii::Patterns::Double(0),
                      "Simulated time between outputs of fibers.pvd and rows of timeseries.csv, ms; 0: no VTU.");
    io::declare_series_format(prm, "fibers.pvd");
    prm.leave_subsection();
  }

  void FiberStudy::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file)
  {
    model.parse_parameters(prm, file);
    stimulus.parse_parameters(prm, file);
    prm.enter_subsection("Cell model");
    model_type_1 = cell::CellModel(prm.get("Model of type I fibers"));
    prm.leave_subsection();
    model_type_1.read_parameters(prm);
    model_type_1.read_initial_state(prm, file, "Initial state file of type I fibers");
    fiber_parameters.parse_parameters(prm, file, /*with_box_extent=*/true);
    prm.enter_subsection("Fibers");
    stretch               = prm.get_double("Stretch");
    diffusion_on_deformed = prm.get("Diffusion geometry") == "deformed";
    prm.leave_subsection();
    prm.enter_subsection("Time stepping");
    end_time_ms       = prm.get_double("End time");
    max_step_halvings = prm.get_integer("Maximum step halvings");
    checkpoint_interval_ms = prm.get_double("Checkpoint interval");
    prm.leave_subsection();
    fiber_parameters.prepare_motor_units(end_time_ms, file);
    prm.enter_subsection("Output");
    output_interval_ms = prm.get_double("Output interval");
    output_format      = io::parse_series_format(prm);
    prm.leave_subsection();

    const auto check = [&](bool ok, const std::string &entry, const std::string &what) {
      file.check(ok, entry, what);
    };
    check(!fiber_parameters.from_laplace, "Fibers/Geometry",
          "laplace needs the muscle study (a body to trace the fibers through); read the laplace_fibers.txt "
          "that it writes with Geometry = file");
    fiber_parameters.check_box(file);
    check(stretch > 0, "Fibers/Stretch", "must be > 0");
    const auto &box = fiber_parameters.box;
    emg.parse_parameters(prm, file, {{box.length * stretch, box.width, box.height}});
    if (emg.enabled())
      {
        const double steps = emg.output_interval() / fiber_parameters.monodomain.dt_splitting;
        check(std::fabs(steps - std::round(steps)) < 1e-9 * steps && steps >= 1 - 1e-9, "EMG/Output interval",
              "must be a whole multiple of the splitting time step");
        const double outputs = output_interval_ms / emg.output_interval();
        check(output_interval_ms == 0 || std::fabs(outputs - std::round(outputs)) < 1e-9 * outputs,
              "Output/Output interval", "must be 0 or a whole multiple of `EMG/Output interval` when the EMG is on");
        check(checkpoint_interval_ms == 0, "Time stepping/Checkpoint interval",
              "must be 0 when the EMG is on: emg.csv is not part of the checkpoints yet");
      }
    const double ratio = output_interval_ms / fiber_parameters.monodomain.dt_splitting;
    check(output_interval_ms == 0 || std::fabs(ratio - std::round(ratio)) < 1e-9 * ratio, "Output/Output interval",
          "must be 0 or a whole multiple of the splitting time step");
    const double       window_ms = window_steps() * fiber_parameters.monodomain.dt_splitting;
    const double       windows   = checkpoint_interval_ms / window_ms;
    std::ostringstream window_text;
    window_text << window_ms;
    check(checkpoint_interval_ms == 0 ||
            (windows >= 1 - 1e-9 && std::fabs(windows - std::round(windows)) < 1e-9 * windows),
          "Time stepping/Checkpoint interval",
          "must be 0 or a whole multiple of the output interval (without output: 1 ms) of " + window_text.str() +
            " ms, the windows between which a run is checkpointed");
  }

  long FiberStudy::window_steps() const
  {
    const double dt = fiber_parameters.monodomain.dt_splitting;
    if (emg.enabled())
      return std::lround(emg.output_interval() / dt);
    return output_interval_ms > 0 ? std::lround(output_interval_ms / dt) : std::max(1L, std::lround(1.0 / dt));
  }

  io::PolylineData FiberStudy::fiber_output(const std::vector<fibers::FiberGroup> &groups, const double t) const
  {
    io::PolylineData    data;
    std::vector<double> vm_values, gamma_values, length_values, fiber_ids, output_values;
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
                length_values.push_back(stretch * fiber_parameters.resting_sarcomere_length_um);
                fiber_ids.push_back(g.global[f]);
              }
          }
      }
    data.fields.emplace_back("Vm_mV", vm_values);
    data.fields.emplace_back("gamma", gamma_values);
    data.fields.emplace_back("sarcomere_length_um", length_values);
    data.fields.emplace_back("fiber", fiber_ids);
    return data;
  }

  void FiberStudy::write_fiber_checkpoint(Outputs &out, const long steps_done, const unsigned halvings,
                                          const RunContext &context) const
  {
    Checkpoint c;
    c.step = steps_done;
    BinaryWriter data;
    data.put<unsigned long>(out.groups.size());
    for (const auto &g : out.groups)
      fibers::MonodomainSolver::write_state(data, g.solver->save_state());
    c.rank_data              = data.data;
    c.manifest["halvings"]   = std::to_string(halvings);
    c.manifest["csv_bytes"]  = std::to_string(out.csv.is_open() ? out.csv.flush() : 0);
    c.manifest["fibers_vtu"] = series_entries(out.vtu.entries());
    write_checkpoint(context.output->path(), c, context.comm);
  }

  long FiberStudy::restore_fiber_checkpoint(Outputs &out, unsigned &halvings, const RunContext &context) const
  {
    const Checkpoint c = read_checkpoint(context.output->path(), context.comm);
    BinaryReader     in(c.rank_data);
    bool             same = in.get<unsigned long>() == out.groups.size();
    std::vector<fibers::MonodomainSolver::State> states;
    for (std::size_t i = 0; i < out.groups.size() && same; ++i)
      {
        states.push_back(fibers::MonodomainSolver::read_state(in));
        same = out.groups[i].solver->fits(states.back());
      }
    // Decided together, so that no rank waits for one that threw.
    if (dealii::Utilities::MPI::min(int(same), context.comm) == 0)
      throw InputError("the checkpoint in " + context.output->path() + " holds other fibers");
    for (std::size_t i = 0; i < out.groups.size(); ++i)
      out.groups[i].solver->restore_state(states[i]);
    halvings = std::stoul(c.manifest.at("halvings"));
    out.vtu.restore_entries(parse_series_entries(c.manifest.at("fibers_vtu")));
    on_root_collectively(context.comm, [&]() {
      out.csv.reopen(context.output->file("timeseries.csv"), out.csv_columns, std::stoul(c.manifest.at("csv_bytes")));
    });
    if (context.log)
      *context.log << "  restarted from the checkpoint at t = " << c.step * fiber_parameters.monodomain.dt_splitting
                   << " ms" << std::endl;
    return c.step;
  }

  void FiberStudy::advance_with_retry(Outputs &out, const long k0, const long k1, unsigned &halvings,
                                      std::vector<fibers::MonodomainSolver::State> &backup,
                                      const RunContext &context) const
  {
    // A window in which a state stops being finite on any rank is done
    // again from its start with all time steps halved, and the run goes on
    // with them (an instability grows over many steps before it overflows:
    // back at the larger steps it would grow again), up to
    // max_step_halvings times in all. Every rank does the same, so that the
    // result does not depend on the rank count.
    auto        &groups = out.groups;
    const double dt     = fiber_parameters.monodomain.dt_splitting;
    if (max_step_halvings > 0)
      for (std::size_t i = 0; i < groups.size(); ++i)
        backup[i] = groups[i].solver->save_state();
    for (;; ++halvings) // the halvings so far give the steps: dt / 2^halvings
      {
        const unsigned refinement = halvings;
        const auto     failure    = advance_window(groups, k0 * dt, k1 - k0, dt, refinement, context.comm);
        if (!failure)
          return;
        std::ostringstream what;
        what << failure->field << " is not finite at t = " << failure->t << " ms at node " << failure->node
             << " of fiber " << failure->fiber << " (reference position " << failure->position[0] << ", "
             << failure->position[1] << ", " << failure->position[2] << " cm; splitting step "
             << dt / std::ldexp(1.0, int(refinement)) << " ms)";
        if (refinement >= max_step_halvings)
          {
            // The last good state is the window's start: its outputs, then stop.
            for (std::size_t i = 0; i < groups.size() && max_step_halvings > 0; ++i)
              groups[i].solver->restore_state(backup[i]);
            if (context.is_root())
              out.csv.close();
            if (output_interval_ms == 0 && max_step_halvings > 0)
              out.vtu.write(k0 * dt, fiber_output(groups, k0 * dt));
            std::ostringstream message;
            message << what.str() << " after " << refinement << " halvings of the time steps; timeseries.csv";
            if (max_step_halvings > 0)
              message << " and fibers.pvd up to the last good state at t = " << k0 * dt << " ms are written";
            else
              message << " up to t = " << k0 * dt << " ms is written";
            throw NumericalFailure(message.str() + "; try smaller time steps");
          }
        for (std::size_t i = 0; i < groups.size(); ++i)
          groups[i].solver->restore_state(backup[i]);
        if (context.log)
          *context.log << "  " << what.str() << ": on from t = " << k0 * dt << " ms with the splitting step "
                       << dt / std::ldexp(1.0, int(refinement + 1)) << " ms" << std::endl;
      }
  }

  void FiberStudy::run(const RunContext &context)
  {
    const MPI_Comm comm  = context.comm;
    const unsigned rank  = dealii::Utilities::MPI::this_mpi_process(comm);
    const unsigned ranks = dealii::Utilities::MPI::n_mpi_processes(comm);

    // Whole fibers per rank, in contiguous blocks of the global numbering;
    // on each rank one solver per fiber type (each with its cell model).
    // Box fibers are made by their numbers, each on its own rank.
    const auto               catalog = fiber_parameters.make_catalog(comm);
    std::vector<std::size_t> block;
    for (std::size_t f = catalog->n_fibers() * rank / ranks; f < catalog->n_fibers() * (rank + 1) / ranks; ++f)
      block.push_back(f);
    Outputs out{fibers::make_fiber_groups(*catalog, block, model, model_type_1, fiber_parameters, stimulus),
                   {},
                   {"time_ms", "Vm_probe_1_mV", "Vm_probe_2_mV"},
                   io::PolylineSeries(context.output->path(), "fibers", comm, output_format)};
    for (auto &g : out.groups)
      g.solver->set_stretch(diffusion_on_deformed ? stretch : 1.0);
    if (context.is_root() && !context.restart)
      out.csv.open(context.output->file("timeseries.csv"), out.csv_columns);

    const double dt      = fiber_parameters.monodomain.dt_splitting;
    const long   n_steps = std::lround(end_time_ms / dt);
    const long   every   = output_interval_ms > 0 ? std::lround(output_interval_ms / dt) : 0;
    // timeseries.csv follows global fiber 0, which lives on rank 0.
    const fibers::MonodomainSolver *first = nullptr;
    std::size_t                     p1 = 0, p2 = 0;
    for (const auto &g : out.groups)
      if (!g.global.empty() && g.global.front() == 0)
        {
          first            = g.solver.get();
          std::tie(p1, p2) = fiber_parameters.probe_nodes(first->fiber(0));
        }
    // The EMG sees this rank's fibers, drawn stretched along x, and Vm at
    // their nodes, fiber after fiber in the order of the groups.
    const long emg_every  = emg.enabled() ? std::lround(emg.output_interval() / dt) : 0;
    const long skin_every = emg.enabled() ? std::lround(emg.skin_output_interval() / dt) : 0;
    const auto record_emg = [&](const long k) {
      std::vector<double> vm;
      for (const auto &g : out.groups)
        for (std::size_t f = 0; f < g.solver->n_fibers(); ++f)
          for (std::size_t i = 0; i < g.solver->fiber(f).nodes.size(); ++i)
            vm.push_back(g.solver->membrane_potential(f, i));
      emg.record(k * dt, vm, skin_every > 0 && k % skin_every == 0);
    };
    if (emg.enabled())
      {
        std::vector<emg::SourceFiber> sources;
        for (const auto &g : out.groups)
          for (std::size_t f = 0; f < g.solver->n_fibers(); ++f)
            {
              sources.push_back({g.global[f], {}});
              for (const auto &x : g.solver->fiber(f).nodes)
                sources.back().nodes.emplace_back(x[0] * stretch, x[1], x[2]);
            }
        emg.start(sources, fiber_parameters.monodomain.conductivity, context.output->path(), comm, context.log);
        record_emg(0);
      }
    const auto sample = [&](const double t) {
      if (context.is_root() && first)
        out.csv.add_row({t, first->membrane_potential(0, p1), first->membrane_potential(0, p2)});
      if (output_interval_ms > 0)
        out.vtu.write(t, fiber_output(out.groups, t));
    };
    // Checkpoints between windows: the fibers' states, the halvings so far,
    // how far timeseries.csv and fibers.pvd had got.
    const long checkpoint_every = std::lround(checkpoint_interval_ms / dt);
    unsigned   halvings         = 0;
    long       k_start          = 0;
    if (checkpoint_every > 0)
      install_termination_handler();
    if (context.restart)
      k_start = restore_fiber_checkpoint(out, halvings, context);
    else
      sample(0);
    // The steps go in windows (an output interval, or 1 ms without output),
    // each retried at smaller steps if it fails.
    ProgressReporter                             progress(context.log, end_time_ms);
    std::vector<fibers::MonodomainSolver::State> backup(out.groups.size());
    for (long k0 = k_start; k0 < n_steps; k0 += window_steps())
      {
        const long k1 = std::min(n_steps, k0 + window_steps());
        advance_with_retry(out, k0, k1, halvings, backup, context);
        const double t = k1 * dt;
        if (every > 0 && k1 % every == 0)
          sample(t);
        if (emg_every > 0 && k1 % emg_every == 0)
          record_emg(k1);
        progress.update(t);
        if (checkpoint_every > 0)
          {
            // On a signal a checkpoint here, off the schedule: unlike the
            // muscle's, the fibers' state is the whole state of the run.
            const bool stop = termination_requested(comm);
            if (stop || k1 % checkpoint_every == 0)
              write_fiber_checkpoint(out, k1, halvings, context);
            if (stop && k1 < n_steps)
              {
                std::ostringstream message;
                message << "stopped by a signal at t = " << t << " ms; go on with --restart from the checkpoint there";
                throw Interrupted(message.str());
              }
          }
      }
    progress.finish(end_time_ms);
    if (context.is_root())
      {
        out.csv.close();
        io::write_plot(context.output->file("timeseries.csv"), "timeseries",
                       "action potential at the two probes of fiber 0", "time (ms)",
                       {{"Vm (mV)", {"Vm_probe_1_mV", "Vm_probe_2_mV"}}}, context.log);
        fiber_parameters.write_motor_units(context.output->path(), context.log);
      }
    write_summary(out.groups, *catalog, halvings, context);
    if (emg.enabled())
      emg.finish(context.is_root() ? context.summary : nullptr, context.log);
  }

  void FiberStudy::write_summary(const std::vector<fibers::FiberGroup> &groups, const fibers::FiberCatalog &catalog,
                                 const unsigned halvings, const RunContext &context) const
  {
    // Figures per fiber, gathered on rank 0 in global order: the conduction
    // velocity between the probes, the activation time of the fiber's ends
    // and the fraction of its nodes that were activated.
    std::vector<double> local; // quadruples (global number, velocity, end time, fraction)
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
    for (const auto &part : dealii::Utilities::MPI::gather(context.comm, local, 0))
      gathered.insert(gathered.end(), part.begin(), part.end());
    if (!context.is_root())
      return;
    const std::size_t   n = catalog.n_fibers();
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
    context.summary->add("nodes_per_fiber", static_cast<double>(catalog.n_nodes(0)));
    context.summary->add("step_halvings", static_cast<double>(halvings));
    fiber_parameters.add_motor_unit_summary(*context.summary);
  }

  MYOCEM_REGISTER_STUDY(FiberStudy, "fibers",
                        "Action potentials along the fibers of a box-shaped muscle at a fixed stretch: "
                        "monodomain with the cell model at every node, operator splitting, compartments.")
} // namespace myocem::studies
