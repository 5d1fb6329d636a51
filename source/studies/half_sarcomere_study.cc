#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/base/peak_tracker.h>
#include <myocem/cell/active_stress_calibration.h>
#include <myocem/cell/batch_runner.h>
#include <myocem/cell/state_file.h>
#include <myocem/io/plot.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/studies/half_sarcomere_study.h>
#include <myocem/studies/hill_fit.h>
#include <myocem/studies/paper_compatibility.h>

#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <algorithm>
#include <cmath>
#include <ostream>
#include <sstream>
#include <utility>

namespace myocem::studies
{
  namespace
  {
    std::string number_text(const double x)
    {
      std::ostringstream s;
      s << x;
      return s.str();
    }

    /// "nu = 3.4, theta = 1000": the parameter set of @p m, for messages.
    std::string parameter_set_text(const cell::CellModel &m)
    {
      return "nu = " + number_text(m.parameter("heidlauf_xb/nu")) +
             ", theta = " + number_text(m.parameter("heidlauf_xb/theta"));
    }
  } // namespace

  HalfSarcomereStudy::HalfSarcomereStudy()
    : model("shorten_2007_fast_heidlauf2014")
  {}

  void HalfSarcomereStudy::declare_parameters(dealii::ParameterHandler &prm)
  {
    cell::CellModel::declare_parameters(prm, "shorten_2007_fast_heidlauf2014");
    cell::Stimulus::declare_parameters(prm);
    prm.enter_subsection("Time stepping");
    prm.declare_entry("End time", "100", dealii::Patterns::Double(0),
                      "Simulated time of the twitch experiment, in ms.");
    prm.declare_entry("Time step", "1e-3", dealii::Patterns::Double(0), "Time step, in ms.");
    prm.declare_entry("Scheme", "semi implicit",
                      dealii::Patterns::Selection(cell::TimeIntegrator::scheme_names()),
                      "Time integration scheme (doc/verification.md compares them).");
    prm.declare_entry("Maximum step halvings", "3", dealii::Patterns::Integer(0, 10),
                      "A state of any cell that becomes NaN or infinite sends the cells back to the start "
                      "of the 0.1 ms window, from where they go on at half the time step (kept for the rest "
                      "of the study), up to this many halvings in all; then the study stops with a message "
                      "naming the time, the state and the cell, after writing the outputs up to the last "
                      "good state and last_good_state.txt. 0: stop at the first failure.");
    prm.leave_subsection();
    prm.enter_subsection("Half sarcomere");
    prm.declare_entry("Experiment", "twitch", dealii::Patterns::Selection("twitch|force velocity|shortening"),
                      "twitch: one stimulus (subsection Stimulus) at a fixed length; force velocity: "
                      "Fig. 4 of Heidlauf & Roehrle 2014; shortening: Fig. 5.");
    prm.declare_entry("Sarcomere length", "2.4", dealii::Patterns::Double(0),
                      "Full sarcomere length during the isometric phases, in um.");
    prm.declare_entry("Stimulation frequency", "100", dealii::Patterns::Double(0),
                      "Frequency of the tetanus (calibration, force velocity, shortening), in Hz; the "
                      "pulses have the amplitude and duration of subsection Stimulus.");
    prm.declare_entry("Calibration time", "400", dealii::Patterns::Double(0),
                      "Length of the isometric tetanus whose maximum of B is B(fs_max, 0) in the "
                      "normalization of gamma, in ms (at least 400).");
    prm.declare_entry("Isometric time", "500", dealii::Patterns::Double(0),
                      "Isometric tetanus before the velocity or shortening phase, in ms.");
    prm.declare_entry("Velocity time", "100", dealii::Patterns::Double(0),
                      "Duration of the constant-velocity phase (force velocity), in ms.");
    prm.declare_entry("Shortening time", "150", dealii::Patterns::Double(0),
                      "Duration of the shortening phase (shortening), in ms.");
    prm.declare_entry("Parameter sets", "3.4:1000",
                      dealii::Patterns::List(dealii::Patterns::Anything()),
                      "Comma-separated nu:theta pairs (cooperativity, dimensionless; distortion "
                      "dependence, in um^-2), e.g. 1:0, 3.4:0, 3.4:1000, 3.4:2000 for Fig. 4. The "
                      "shortening experiment uses the first.");
    prm.declare_entry("Velocity points", "21", dealii::Patterns::Integer(3),
                      "Number of velocities from -vmax (lengthening) to vmax (shortening) of the force "
                      "velocity experiment.");
    prm.declare_entry("Shortening fractions", "0.05, 0.1, 0.15",
                      dealii::Patterns::List(dealii::Patterns::Double(0, 1)),
                      "Shortening velocities of the shortening experiment, as fractions of vmax.");
    prm.leave_subsection();
    prm.enter_subsection("Paper compatibility");
    paper_compatibility::declare_cooperativity_bracket(prm);
    prm.leave_subsection();
  }

  void HalfSarcomereStudy::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file)
  {
    model.parse_parameters(prm, file);
    stimulus.parse_parameters(prm, file);
    prm.enter_subsection("Paper compatibility");
    paper_compatibility::apply_cooperativity_bracket(prm, file, {&model});
    prm.leave_subsection();
    prm.enter_subsection("Time stepping");
    end_time_ms = prm.get_double("End time");
    dt_ms       = prm.get_double("Time step");
    scheme      = cell::TimeIntegrator::parse_scheme(prm.get("Scheme"));
    max_step_halvings = prm.get_integer("Maximum step halvings");
    prm.leave_subsection();
    prm.enter_subsection("Half sarcomere");
    experiment          = prm.get("Experiment");
    sarcomere_length_um = prm.get_double("Sarcomere length");
    frequency_hz        = prm.get_double("Stimulation frequency");
    calibration_ms      = prm.get_double("Calibration time");
    isometric_ms        = prm.get_double("Isometric time");
    velocity_ms         = prm.get_double("Velocity time");
    shortening_ms       = prm.get_double("Shortening time");
    velocity_points     = prm.get_integer("Velocity points");
    shortening_fractions.clear();
    for (const auto &f : dealii::Utilities::split_string_list(prm.get("Shortening fractions")))
      shortening_fractions.push_back(std::stod(f));
    parameter_sets.clear();
    const std::string sets_entry = "Half sarcomere/Parameter sets";
    for (const auto &pair : dealii::Utilities::split_string_list(prm.get("Parameter sets")))
      {
        const auto parts = dealii::Utilities::split_string_list(pair, ':');
        double     nu = 0, theta = 0;
        try
          {
            if (parts.size() != 2)
              throw std::invalid_argument(pair);
            nu    = std::stod(parts[0]);
            theta = std::stod(parts[1]);
          }
        catch (const std::exception &)
          {
            throw InputError(file.where(sets_entry) + "entry '" + sets_entry + "': '" + pair +
                             "' is not a pair nu:theta of numbers");
          }
        if (nu <= 0 || theta < 0)
          throw InputError(file.where(sets_entry) + "entry '" + sets_entry + "': '" + pair +
                           "' needs nu > 0 and theta >= 0");
        parameter_sets.emplace_back(nu, theta);
      }
    prm.leave_subsection();

    const auto check = [&](bool ok, const std::string &entry, const std::string &what) {
      file.check(ok, entry, what);
    };
    check(dt_ms > 0, "Time stepping/Time step", "must be > 0");
    check(frequency_hz > 0 && 1000.0 / frequency_hz > stimulus.duration(),
          "Half sarcomere/Stimulation frequency", "must be > 0 Hz with a period longer than a pulse");
    check(calibration_ms >= 400, "Half sarcomere/Calibration time",
          "must be at least 400 ms (the fast model's B peaks near 230 ms at 100 Hz)");
    check(!parameter_sets.empty(), "Half sarcomere/Parameter sets", "needs at least one nu:theta pair");
    check(velocity_ms > 1000.0 / frequency_hz, "Half sarcomere/Velocity time",
          "must be longer than one stimulation period");
    paper_compatibility::check_cooperativity_exponent(file, {&model});
    try
      {
        model.output_index("gamma");
        model.output_index("B");
        model.input_index("sarcomere length");
        model.input_index("sarcomere velocity");
        model.parameter_index("heidlauf_xb/nu");
      }
    catch (const InputError &e)
      {
        throw InputError(file.where("Cell model/Model") + "entry 'Cell model/Model': the half sarcomere "
                         "study needs a model with the Heidlauf & Roehrle 2014 extension (" + e.what() + ")");
      }
  }

  cell::Stimulus HalfSarcomereStudy::tetanus(const double from, const double to) const
  {
    std::vector<double> onsets;
    for (double t = from; t < to - 1e-9; t += 1000.0 / frequency_hz)
      onsets.push_back(t);
    return cell::Stimulus::from_times(stimulus.amplitude(), stimulus.duration(), onsets);
  }

  void HalfSarcomereStudy::set_retry(cell::BatchRunner &run, const RunContext &context) const
  {
    run.set_step_retry(max_step_halvings, step_halvings, 0.1, context.log);
  }

  template <typename Observer>
  void HalfSarcomereStudy::advance(cell::BatchRunner &run, const double t_end, const cell::Stimulus &stim,
                                   Observer &observer)
  {
    run.advance(t_end, stim, observer);
    step_halvings = run.step_halvings();
  }

  void HalfSarcomereStudy::stop(const cell::BatchFailure &failure, const cell::CellModel &m,
                                const std::string &where, const RunContext &context,
                                const std::string &also_written) const
  {
    cell::write_state_file(context.output->file("last_good_state.txt"), m, failure.last_good_state,
                           failure.last_good_time);
    throw failure.in(where, " is written to last_good_state.txt" + also_written);
  }

  cell::CellModel HalfSarcomereStudy::prepared_model(const double nu, const double theta,
                                                     const RunContext &context)
  {
    cell::CellModel m = model;
    m.set_parameter("heidlauf_xb/nu", nu);
    m.set_parameter("heidlauf_xb/theta", theta);
    cell::ActiveStressCalibration c{};
    try
      {
        c = cell::calibrate_active_stress(m, scheme, dt_ms, frequency_hz, calibration_ms, stimulus.amplitude(),
                                          stimulus.duration(), max_step_halvings, context.log);
      }
    catch (const cell::BatchFailure &e)
      {
        stop(e, m, parameter_set_text(m), context);
      }
    step_halvings = std::max(step_halvings, c.step_halvings);
    cell::apply_calibration(m, c);
    if (context.log)
      *context.log << "  nu = " << nu << ", theta = " << theta << ": B(0,0) = " << c.B_rest
                   << " uM um, B(fs_max,0) = " << c.B_max << " uM um at " << c.time_of_B_max << " ms"
                   << (c.step_halvings > 0 ? " (" + std::to_string(c.step_halvings) + " step halvings)" : "")
                   << std::endl;
    return m;
  }

  std::vector<double> HalfSarcomereStudy::isometric_state(const cell::CellModel &m, const RunContext &context)
  {
    cell::BatchRunner run(m, scheme, dt_ms, 1);
    set_retry(run, context);
    run.batch().input(m.input_index("sarcomere length"), 0) = sarcomere_length_um;
    cell::BatchRunner::NoObserver none;
    try
      {
        advance(run, isometric_ms, tetanus(0, isometric_ms), none);
      }
    catch (const cell::BatchFailure &e)
      {
        stop(e, m, "the isometric tetanus of " + parameter_set_text(m), context);
      }
    return run.state(0);
  }

  namespace
  {
    /// Sums gamma of every cell over the steps after @p from.
    struct GammaAverage
    {
      cell::BatchRunner  *run;
      unsigned            gamma;
      double              from;
      std::vector<double> sum;
      unsigned            samples = 0;

      void step(const double t)
      {
        if (t <= from + 1e-9)
          return;
        run->evaluate_outputs();
        for (std::size_t c = 0; c < sum.size(); ++c)
          sum[c] += run->output(gamma, c);
        ++samples;
      }
      void window_done() {}
    };
  } // namespace

  std::vector<double> HalfSarcomereStudy::gamma_at_velocities(const cell::CellModel &m,
                                                              const std::vector<double> &y0,
                                                              const std::vector<double> &velocities,
                                                              const RunContext &context)
  {
    cell::BatchRunner run(m, scheme, dt_ms, velocities.size());
    set_retry(run, context);
    run.reset(y0, isometric_ms);
    for (std::size_t c = 0; c < velocities.size(); ++c)
      {
        // Phi stays at the isometric length: the velocity enters eq. 4 only.
        run.batch().input(m.input_index("sarcomere length"), c)   = sarcomere_length_um;
        run.batch().input(m.input_index("sarcomere velocity"), c) = velocities[c];
      }
    const double end = isometric_ms + velocity_ms, window = 1000.0 / frequency_hz;
    GammaAverage average{&run, m.output_index("gamma"), end - window, std::vector<double>(velocities.size(), 0.0)};
    try
      {
        advance(run, end, tetanus(isometric_ms, end), average);
      }
    catch (const cell::BatchFailure &e)
      {
        stop(e, m,
             "the velocity phase of " + parameter_set_text(m) + " at dl_S/dt = " +
               number_text(velocities[run.last_failure().cell]) + " um/ms",
             context);
      }
    for (auto &s : average.sum)
      s /= average.samples;
    return average.sum;
  }

  double HalfSarcomereStudy::find_vmax(const cell::CellModel &m, const std::vector<double> &y0,
                                       const RunContext &context)
  {
    // Bracket the zero of gamma(shortening rate), then narrow it with 16
    // rates per round (one vectorized batch each).
    double lo = 0, hi = 1e-3;
    while (gamma_at_velocities(m, y0, {-hi}, context)[0] > 0)
      {
        lo = hi;
        hi *= 2;
        if (hi > 1e3)
          throw RunError("gamma does not vanish for shortening rates up to 1000 um/ms");
      }
    for (int round = 0; round < 5 && hi - lo > 1e-7 * hi; ++round)
      {
        std::vector<double> v;
        for (int k = 1; k <= 16; ++k)
          v.push_back(-(lo + (hi - lo) * k / 17.0));
        const auto g = gamma_at_velocities(m, y0, v, context);
        double     new_lo = lo, new_hi = hi;
        for (int k = 0; k < 16; ++k)
          if (g[k] > 0)
            new_lo = -v[k];
          else
            {
              new_hi = -v[k];
              break;
            }
        lo = new_lo;
        hi = new_hi;
      }
    return 0.5 * (lo + hi);
  }

  void HalfSarcomereStudy::run(const RunContext &context)
  {
    if (!context.is_root())
      return; // single cells: not worth distributing
    if (experiment == "twitch")
      run_twitch(context);
    else if (experiment == "force velocity")
      run_force_velocity(context);
    else
      run_shortening(context);
    context.summary->add_text("cell_model", model.name());
    context.summary->add("step_halvings", static_cast<double>(step_halvings));
  }

  namespace
  {
    /// Rows of a table held back until their window has succeeded: an
    /// observer's copy taken at a window's start holds none, so a retried
    /// window drops those of its failed try.
    struct PendingRows
    {
      io::TimeseriesWriter            *csv;
      std::vector<std::vector<double>> rows;

      void add(std::vector<double> row) { rows.push_back(std::move(row)); }
      void write()
      {
        for (const auto &row : rows)
          csv->add_row(row);
        rows.clear();
      }
    };

    /// The twitch's peak of gamma (every step) and its rows of
    /// timeseries.csv (every @p every steps, written per window).
    struct TwitchObserver
    {
      cell::BatchRunner *run;
      PendingRows        table;
      unsigned           gamma, B, A2, Vm;
      long               every;
      long               steps = 0;
      PeakTracker        peak  = {};

      void step(const double t)
      {
        run->evaluate_outputs();
        peak.add(t, run->output(gamma, 0));
        if (steps++ % every == 0)
          table.add({t, run->output(gamma, 0), run->output(B, 0), run->batch().state(A2, 0),
                     run->batch().state(Vm, 0)});
      }
      void window_done() { table.write(); }
    };
  } // namespace

  void HalfSarcomereStudy::run_twitch(const RunContext &context)
  {
    const auto [nu, theta] = parameter_sets.front();
    const cell::CellModel m = prepared_model(nu, theta, context);
    cell::BatchRunner     run(m, scheme, dt_ms, 1);
    set_retry(run, context);
    run.batch().input(m.input_index("sarcomere length"), 0) = sarcomere_length_um;
    io::TimeseriesWriter csv(context.output->file("timeseries.csv"),
                             {"time_ms", "gamma", "B_uM_um", "A2_uM", "Vm_mV"});
    TwitchObserver       observer{&run,
                            {&csv, {}},
                            m.output_index("gamma"),
                            m.output_index("B"),
                            m.state_index("A2"),
                            m.state_index("Vm"),
                            std::max(1L, std::lround(0.1 / dt_ms))};
    observer.step(0);
    observer.window_done();
    try
      {
        advance(run, end_time_ms, stimulus, observer);
      }
    catch (const cell::BatchFailure &e)
      {
        csv.close();
        stop(e, m, "the twitch", context, ", timeseries.csv up to it");
      }
    csv.close();
    const PeakTracker &peak = observer.peak;
    const auto onsets = stimulus.onsets(end_time_ms);
    io::write_plot(context.output->file("timeseries.csv"), "timeseries",
                   m.name() + ", single twitch at l_S = " + number_text(sarcomere_length_um) + " um",
                   "time (ms)", {{"gamma", {"gamma"}}, {"A2 (uM)", {"A2_uM"}}}, context.log);
    context.summary->add("twitch_rise_time_ms",
                         onsets.empty() ? std::nan("") : peak.peak_time() - onsets.front());
    context.summary->add("peak_gamma", peak.peak_value());
    context.summary->add("B_rest_uM_um", m.parameter("heidlauf_xb/B_rest"));
    context.summary->add("B_max_uM_um", m.parameter("heidlauf_xb/B_max"));
  }

  void HalfSarcomereStudy::run_force_velocity(const RunContext &context)
  {
    std::vector<double> vmax, ratio_max, nus, thetas, kappas, kappas_force;
    // Shortening rate over vmax from -1 (lengthening) to 1, the same for all
    // sets, so that one table holds the figure.
    std::vector<double> x(velocity_points);
    for (unsigned k = 0; k < velocity_points; ++k)
      x[k] = -1.0 + 2.0 * k / (velocity_points - 1);
    std::vector<std::vector<double>> ratios;
    std::vector<std::string>         columns{"shortening_velocity_over_vmax"};
    for (const auto &[nu, theta] : parameter_sets)
      {
        const cell::CellModel m  = prepared_model(nu, theta, context);
        const auto            y0 = isometric_state(m, context);
        const double          v  = find_vmax(m, y0, context);
        std::vector<double>   velocities{0.0}; // the isometric continuation first
        for (double xi : x)
          velocities.push_back(-xi * v); // shortening: the length decreases
        const auto g = gamma_at_velocities(m, y0, velocities, context);
        const std::string tag = "nu" + number_text(nu) + "_theta" + number_text(theta);
        io::TimeseriesWriter csv(context.output->file("force_velocity_" + tag + ".csv"),
                                 {"dl_S_dt_um_per_ms", "dl_S_dt_over_vmax", "gamma", "gamma_over_gamma_iso"});
        std::vector<double> ratio, x_short, F_short;
        double              lengthening_max = 0;
        for (unsigned k = 0; k < velocity_points; ++k)
          {
            ratio.push_back(g[k + 1] / g[0]);
            csv.add_row({velocities[k + 1], velocities[k + 1] / v, g[k + 1], ratio.back()});
            if (x[k] < 0)
              lengthening_max = std::max(lengthening_max, ratio.back());
            else
              {
                x_short.push_back(x[k]);
                F_short.push_back(ratio.back());
              }
          }
        csv.close();
        kappas.push_back(fit_hill_kappa(x_short, F_short, HillResidual::velocity));
        kappas_force.push_back(fit_hill_kappa(x_short, F_short, HillResidual::force));
        ratios.push_back(ratio);
        columns.push_back("gamma_over_gamma_iso_" + tag);
        vmax.push_back(v);
        ratio_max.push_back(lengthening_max);
        nus.push_back(nu);
        thetas.push_back(theta);
        if (context.log)
          *context.log << "  vmax = " << v << " um/ms, maximum lengthening ratio " << lengthening_max
                       << std::endl;
      }
    io::TimeseriesWriter table(context.output->file("force_velocity.csv"), columns);
    for (unsigned k = 0; k < velocity_points; ++k)
      {
        std::vector<double> row{x[k]};
        for (const auto &r : ratios)
          row.push_back(r[k]);
        table.add_row(row);
      }
    table.close();
    io::write_plot(context.output->file("force_velocity.csv"), "force_velocity",
                   "force-velocity relation of the half-sarcomere (Fig. 4)",
                   "shortening velocity / vmax", {{"gamma / gamma_iso", {columns.begin() + 1, columns.end()}}},
                   context.log);
    context.summary->add("nu", nus);
    context.summary->add("theta_per_um2", thetas);
    context.summary->add("vmax_um_per_ms", vmax);
    context.summary->add("max_lengthening_ratio", ratio_max);
    context.summary->add("hill_kappa", kappas);
    context.summary->add("hill_kappa_force_residuals", kappas_force);
  }

  namespace
  {
    /// Sets the inputs of the shortening cells (from the end of the
    /// isometric phase) and samples gamma and l_S every @p every steps.
    struct ShorteningObserver
    {
      cell::BatchRunner  *run;
      PendingRows         table;
      unsigned            length, velocity, gamma;
      double              isometric_ms, l0_um, dt_ms;
      long                every;
      std::vector<double> velocities; ///< per cell, um/ms
      std::vector<double> final_gamma;
      long                steps = 0;

      void step(const double t)
      {
        // From the end of the isometric phase on, the inputs of the next
        // step: the prescribed rate and l_S integrated to the step's middle,
        // where Phi(l_S) applies (held over the substeps of a halved step).
        if (t >= isometric_ms - 1e-9)
          for (std::size_t c = 1; c < velocities.size(); ++c)
            {
              run->batch().input(velocity, c) = velocities[c];
              run->batch().input(length, c)   = l0_um + velocities[c] * (t + 0.5 * dt_ms - isometric_ms);
            }
        if (++steps % every != 0)
          return;
        run->evaluate_outputs();
        std::vector<double> row{t};
        for (std::size_t c = 0; c < velocities.size(); ++c)
          row.push_back(final_gamma[c] = run->output(gamma, c));
        for (std::size_t c = 1; c < velocities.size(); ++c)
          row.push_back(run->batch().input(length, c));
        table.add(std::move(row));
      }
      void window_done() { table.write(); }
    };
  } // namespace

  void HalfSarcomereStudy::run_shortening(const RunContext &context)
  {
    const auto [nu, theta] = parameter_sets.front();
    const cell::CellModel m    = prepared_model(nu, theta, context);
    const auto            y0   = isometric_state(m, context);
    const double          vmax = find_vmax(m, y0, context);
    const std::size_t     n    = shortening_fractions.size() + 1; // cell 0: isometric
    const unsigned        length = m.input_index("sarcomere length"), velocity = m.input_index("sarcomere velocity");
    const unsigned        gamma  = m.output_index("gamma");

    // The isometric phase is sampled from a run of its own (all cells alike).
    std::vector<std::string> columns{"time_ms", "gamma_isometric"};
    for (double f : shortening_fractions)
      columns.push_back("gamma_" + number_text(100 * f) + "pct_vmax");
    for (double f : shortening_fractions)
      columns.push_back("l_S_" + number_text(100 * f) + "pct_vmax_um");
    io::TimeseriesWriter csv(context.output->file("timeseries.csv"), columns);
    cell::BatchRunner    run(m, scheme, dt_ms, n);
    set_retry(run, context);
    for (std::size_t c = 0; c < n; ++c)
      run.batch().input(length, c) = sarcomere_length_um;
    const double     end = isometric_ms + shortening_ms;
    std::vector<double> velocities{0.0};
    for (double f : shortening_fractions)
      velocities.push_back(-f * vmax);
    ShorteningObserver observer{&run,         {&csv, {}}, length, velocity, gamma, isometric_ms, sarcomere_length_um,
                                dt_ms,        std::max(1L, std::lround(0.5 / dt_ms)), velocities,
                                std::vector<double>(n)};
    try
      {
        advance(run, end, tetanus(0, end), observer);
      }
    catch (const cell::BatchFailure &e)
      {
        csv.close();
        stop(e, m, "the shortening at dl_S/dt = " + number_text(velocities[run.last_failure().cell]) + " um/ms",
             context, ", timeseries.csv up to it");
      }
    csv.close();
    const std::vector<double> &final_gamma = observer.final_gamma;
    io::write_plot(context.output->file("timeseries.csv"), "timeseries",
                   "shortening at fractions of vmax after 500 ms isometric (Fig. 5)", "time (ms)",
                   {{"gamma", {columns.begin() + 1, columns.begin() + 1 + n}},
                    {"sarcomere length (um)", {columns.begin() + 1 + n, columns.end()}}},
                   context.log);
    context.summary->add("vmax_um_per_ms", vmax);
    context.summary->add("shortening_fractions", shortening_fractions);
    context.summary->add("gamma_at_end", final_gamma);
  }

  MYOCEM_REGISTER_STUDY(HalfSarcomereStudy, "half sarcomere",
                        "The half-sarcomere experiments of Heidlauf & Roehrle 2014 (twitch, Fig. 4 "
                        "force-velocity, Fig. 5 shortening) on a model with the non-isometric extension.")
} // namespace myocem::studies
