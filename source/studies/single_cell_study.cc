#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/base/peak_tracker.h>
#include <myocem/base/progress_reporter.h>
#include <myocem/cell/reference_integrator.h>
#include <myocem/cell/state_file.h>
#include <myocem/cell/time_integrator.h>
#include <myocem/io/plot.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/studies/single_cell_study.h>

#include <deal.II/base/parameter_handler.h>

#include <cmath>
#include <sstream>
#include <ostream>

namespace myocem::studies
{
  namespace
  {
    // Short unit names for column and key names.
    std::string unit_suffix(const std::string &cellml_units)
    {
      if (cellml_units == "millivolt")
        return "_mV";
      if (cellml_units == "micromolar")
        return "_uM";
      if (cellml_units == "milliM")
        return "_mM";
      if (cellml_units == "dimensionless")
        return "";
      return "_" + cellml_units;
    }

    struct RoleState
    {
      std::string              label;  // e.g. A2_uM
      std::string              suffix; // e.g. _uM
      std::string              role;   // e.g. A2
      unsigned                 index;
      PeakTracker              peak;
      PeakTracker              pulse_peak;
      std::vector<double>      pulse_peaks;
    };
  } // namespace

  SingleCellStudy::SingleCellStudy()
    : model("shorten_2007_fast")
  {}

  void SingleCellStudy::declare_parameters(dealii::ParameterHandler &prm)
  {
    cell::CellModel::declare_parameters(prm);
    cell::Stimulus::declare_parameters(prm);
    prm.enter_subsection("Time stepping");
    prm.declare_entry("End time", "60", dealii::Patterns::Double(0), "Simulated time, in ms.");
    prm.declare_entry("Time step", "1e-4", dealii::Patterns::Double(0),
                      "Step of the fixed-step schemes, in ms; also the sampling step of the "
                      "peaks for the reference integrator.");
    prm.declare_entry("Scheme", "heun",
                      dealii::Patterns::Selection(cell::TimeIntegrator::scheme_names() + "|cvode"),
                      "Time integration: a fixed-step scheme, or cvode (SUNDIALS BDF, adaptive, "
                      "the verification reference).");
    prm.declare_entry("Maximum step halvings", "3", dealii::Patterns::Integer(0, 10),
                      "A state that becomes NaN or infinite sends the cell back to the last output, from "
                      "where the run goes on at half the time step, up to this many halvings in all; then "
                      "the run stops with a message naming the time and the state, after writing "
                      "timeseries.csv and last_good_state.txt. 0: stop at the first failure. Not used by "
                      "cvode.");
    prm.declare_entry("Relative tolerance", "1e-10", dealii::Patterns::Double(0),
                      "Relative tolerance of the cvode scheme.");
    prm.declare_entry("Absolute tolerance", "1e-10", dealii::Patterns::Double(0),
                      "Absolute tolerance of the cvode scheme (in the states' units).");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    prm.declare_entry("Output interval", "0.1", dealii::Patterns::Double(0),
                      "Simulated time between rows of timeseries.csv, in ms.");
    prm.leave_subsection();
  }

  void SingleCellStudy::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file)
  {
    model.parse_parameters(prm, file);
    stimulus.parse_parameters(prm, file);
    prm.enter_subsection("Time stepping");
    end_time_ms = prm.get_double("End time");
    dt_ms       = prm.get_double("Time step");
    scheme      = prm.get("Scheme");
    rtol        = prm.get_double("Relative tolerance");
    atol        = prm.get_double("Absolute tolerance");
    max_step_halvings = prm.get_integer("Maximum step halvings");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    output_interval_ms = prm.get_double("Output interval");
    prm.leave_subsection();

    file.check(dt_ms > 0 && dt_ms <= end_time_ms, "Time stepping/Time step",
               "must be > 0 and at most the end time");
    const double ratio = output_interval_ms / dt_ms;
    file.check(output_interval_ms > 0 && std::fabs(ratio - std::round(ratio)) <= 1e-9 * ratio,
               "Output/Output interval", "must be a positive whole multiple of the time step");
  }

  void SingleCellStudy::run(const RunContext &context)
  {
    const auto &gm = model.kernels();
    std::vector<RoleState> roles;
    for (unsigned r = 0; r < gm.n_state_roles; ++r)
      {
        const unsigned    k      = gm.state_roles[r].index;
        const std::string suffix = unit_suffix(gm.state_units[k]);
        roles.push_back({gm.state_roles[r].role + suffix, suffix, gm.state_roles[r].role, k, {}, {}, {}});
      }

    std::vector<std::string> columns{"time_ms"};
    for (const auto &r : roles)
      columns.push_back(r.label);
    columns.push_back("I_stim_uA_per_cm2");

    // Only rank 0 integrates: a single cell is not worth distributing.
    if (!context.is_root())
      return;
    io::TimeseriesWriter csv(context.output->file("timeseries.csv"), columns);

    const std::size_t n_steps       = static_cast<std::size_t>(std::llround(end_time_ms / dt_ms));
    const std::size_t output_every  = static_cast<std::size_t>(std::llround(output_interval_ms / dt_ms));
    const auto        pulse_onsets  = stimulus.onsets(end_time_ms);
    std::size_t       next_pulse    = 0;
    ProgressReporter  progress(context.log, end_time_ms);

    cell::CellBatch                            batch(1, model.n_states(), model.n_inputs());
    std::unique_ptr<cell::TimeIntegrator>      integrator;
    std::unique_ptr<cell::ReferenceIntegrator> reference;
    if (scheme == "cvode")
      {
        reference = std::make_unique<cell::ReferenceIntegrator>(model, rtol, atol);
        reference->reset(model.initial_state(), 0.0); // the CellML values or `Initial state file`
      }
    else
      {
        integrator = std::make_unique<cell::TimeIntegrator>(model, cell::TimeIntegrator::parse_scheme(scheme), 1);
        batch.set_all(model.initial_state());
      }
    std::vector<double> inputs(model.n_inputs(), 0.0);
    auto state = [&](unsigned k) { return reference ? reference->state()[k] : batch.state(k, 0); };

    auto sample = [&](const double t, const std::size_t step) {
      // A new pulse window starts at every onset (per-pulse peaks).
      while (next_pulse < pulse_onsets.size() && pulse_onsets[next_pulse] <= t + 0.5 * dt_ms)
        {
          if (next_pulse > 0)
            for (auto &r : roles)
              r.pulse_peaks.push_back(r.pulse_peak.peak_value());
          for (auto &r : roles)
            r.pulse_peak.reset();
          ++next_pulse;
        }
      for (auto &r : roles)
        {
          r.peak.add(t, state(r.index));
          r.pulse_peak.add(t, state(r.index));
        }
      if (step % output_every == 0)
        {
          std::vector<double> row{t};
          for (const auto &r : roles)
            row.push_back(state(r.index));
          row.push_back(stimulus.current(t + 0.5 * dt_ms));
          csv.add_row(row);
        }
    };

    sample(0.0, 0);
    if (reference)
      for (std::size_t step = 0; step < n_steps; ++step)
        {
          const double t = step * dt_ms;
          // The stimulus is held over a step at its value in the middle of
          // the step, so that pulse edges on step boundaries are taken exactly.
          inputs[0] = stimulus.current(t + 0.5 * dt_ms);
          reference->advance(t + dt_ms, inputs);
          for (unsigned k = 0; k < model.n_states(); ++k)
            if (!std::isfinite(state(k)))
              throw NumericalFailure("state '" + std::string(gm.state_names[k]) + "' is not finite at t = " +
                                     std::to_string(t + dt_ms) + " ms (cvode)");
          sample(t + dt_ms, step + 1);
          progress.update(t + dt_ms);
        }
    // The fixed-step schemes go in windows of one output interval. A state
    // that becomes NaN or infinite sends the cell back to the window's
    // start (the last row of timeseries.csv), from where the run goes on
    // with the time step halved, up to max_step_halvings times in all. An
    // explicit scheme beyond its stability limit grows an oscillation over
    // many steps before a state overflows: retrying only the step that
    // overflowed would start from an already wrong state, and going back
    // to the larger step after the window lets the oscillation grow again
    // (finite but wrong values, measured on the PMR twitch with Heun at
    // twice its stable step), so the smaller step is kept.
    std::vector<double> y_start(model.n_states());
    unsigned            halvings = 0;
    for (std::size_t w0 = 0; w0 < n_steps && !reference; w0 += output_every)
      {
        const std::size_t w1 = std::min(n_steps, w0 + output_every);
        for (unsigned k = 0; k < model.n_states(); ++k)
          y_start[k] = batch.state(k, 0);
        const auto        roles_start = roles;
        const std::size_t pulse_start = next_pulse;
        for (;; ++halvings) // the halvings so far give the step: dt / 2^halvings
          {
            const std::size_t parts = std::size_t(1) << halvings;
            const double      h     = dt_ms / parts;
            unsigned          bad   = model.n_states();
            double            t_bad = 0;
            for (std::size_t step = w0; step < w1 && bad == model.n_states(); ++step)
              {
                for (std::size_t p = 0; p < parts && bad == model.n_states(); ++p)
                  {
                    const double t = step * dt_ms + p * h;
                    // The stimulus is held over a step at its value in the
                    // middle of the step, so that pulse edges on step
                    // boundaries are taken exactly.
                    batch.input(0, 0) = stimulus.current(t + 0.5 * h);
                    integrator->step(batch, t, h);
                    for (unsigned k = 0; k < model.n_states() && bad == model.n_states(); ++k)
                      if (!std::isfinite(batch.state(k, 0)))
                        bad = k, t_bad = t + h;
                  }
                if (bad == model.n_states())
                  {
                    sample((step + 1) * dt_ms, step + 1);
                    progress.update((step + 1) * dt_ms);
                  }
              }
            if (bad == model.n_states())
              break;
            // Back to the window's start.
            for (unsigned k = 0; k < model.n_states(); ++k)
              batch.state(k, 0) = y_start[k];
            roles      = roles_start;
            next_pulse = pulse_start;
            std::ostringstream what;
            what << "state '" << gm.state_names[bad] << "' is not finite at t = " << t_bad << " ms (scheme "
                 << scheme << ", time step " << h << " ms)";
            const double t_good = w0 * dt_ms;
            if (halvings >= max_step_halvings)
              {
                // The last good state and the timeseries up to it, then stop.
                csv.close();
                cell::write_state_file(context.output->file("last_good_state.txt"), model, y_start, t_good);
                throw NumericalFailure(what.str() + " after " + std::to_string(halvings) +
                                       " halvings of the time step; timeseries.csv and last_good_state.txt at "
                                       "t = " + std::to_string(t_good) + " ms are written; try a smaller time step");
              }
            if (context.log)
              *context.log << "  " << what.str() << ": on from t = " << t_good << " ms at " << 0.5 * h << " ms"
                           << std::endl;
          }
      }
    progress.finish(end_time_ms);
    csv.close();

    std::vector<double> final_state(model.n_states());
    for (unsigned k = 0; k < model.n_states(); ++k)
      final_state[k] = state(k);
    cell::write_state_file(context.output->file("final_state.txt"), model, final_state, end_time_ms);

    // Without a pulse there is no twitch, and a resting state has no peaks
    // to report (a state that only relaxes has none inside the run).
    if (!pulse_onsets.empty())
      for (const auto &r : roles)
        {
          context.summary->add("peak_" + r.role + r.suffix, r.peak.peak_value());
          context.summary->add("time_of_peak_" + r.role + "_ms", r.peak.peak_time());
        }
    if (pulse_onsets.size() > 1)
      for (auto &r : roles)
        {
          auto peaks = r.pulse_peaks;
          peaks.push_back(r.pulse_peak.peak_value());
          context.summary->add("peak_" + r.role + "_per_pulse" + r.suffix, peaks);
        }
    // The figure: membrane potential, myoplasmic calcium (if the model has
    // it) and the other role states (cross-bridges, gates), each on its scale.
    std::vector<io::PlotPanel> panels{{"membrane potential (mV)", {roles.front().label}}};
    io::PlotPanel              rest{"other states", {}};
    for (std::size_t r = 1; r < roles.size(); ++r)
      if (roles[r].role == "Ca1")
        panels.push_back({"Ca1 (" + roles[r].suffix.substr(1) + ")", {roles[r].label}});
      else
        rest.columns.push_back(roles[r].label);
    if (!rest.columns.empty())
      panels.push_back(rest);
    std::ostringstream title;
    title << model.name() << ", " << scheme << ", dt = " << dt_ms << " ms";
    io::write_plot(context.output->file("timeseries.csv"), "timeseries", title.str(), "time (ms)", panels,
                   context.log);

    if (!reference)
      context.summary->add("step_halvings", double(halvings));
    context.summary->add_text("cell_model", model.name());
    context.summary->add_text("scheme", scheme);
    if (reference && context.log)
      *context.log << "myocem: cvode took " << reference->n_steps() << " steps" << std::endl;
  }

  MYOCEM_REGISTER_STUDY(SingleCellStudy, "single cell",
                        "One cell of a CellML model under a stimulus protocol: timeseries of the "
                        "role states, their peaks and times of peak.")
} // namespace myocem::studies
