#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/base/peak_tracker.h>
#include <myocem/cell/active_stress_calibration.h>
#include <myocem/cell/batch_runner.h>
#include <myocem/io/plot.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/studies/half_sarcomere_study.h>

#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <algorithm>
#include <cmath>
#include <ostream>
#include <sstream>

namespace myocem::studies
{
  namespace
  {
    /// Least-squares fit of Hill's relation v/vmax = (1 - F)(1 + F/kappa)^-1
    /// (Heidlauf & Roehrle 2014, eq. 10) to shortening points (x = v/vmax
    /// in [0, 1], F = force relative to isometric): golden-section search
    /// over log kappa in [1e-3, 1e3].
    double fit_hill_kappa(const std::vector<double> &x, const std::vector<double> &F)
    {
      const auto misfit = [&](const double log_kappa) {
        const double kappa = std::exp(log_kappa);
        double       sum   = 0;
        for (std::size_t i = 0; i < x.size(); ++i)
          {
            const double r = x[i] - (1 - F[i]) / (1 + F[i] / kappa);
            sum += r * r;
          }
        return sum;
      };
      double       a = std::log(1e-3), b = std::log(1e3);
      const double g = 0.5 * (std::sqrt(5.0) - 1);
      for (int i = 0; i < 200 && b - a > 1e-12; ++i)
        {
          const double c = b - g * (b - a), d = a + g * (b - a);
          if (misfit(c) < misfit(d))
            b = d;
          else
            a = c;
        }
      return std::exp(0.5 * (a + b));
    }

    std::string number_text(const double x)
    {
      std::ostringstream s;
      s << x;
      return s.str();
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
  }

  void HalfSarcomereStudy::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file)
  {
    model.parse_parameters(prm, file);
    stimulus.parse_parameters(prm, file);
    prm.enter_subsection("Time stepping");
    end_time_ms = prm.get_double("End time");
    dt_ms       = prm.get_double("Time step");
    scheme      = cell::TimeIntegrator::parse_scheme(prm.get("Scheme"));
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
    const std::string exponent_entry = "Cell model/" + model.name() + "/heidlauf_xb/cooperativity_exponent";
    try
      {
        const double n = model.parameter("heidlauf_xb/cooperativity_exponent");
        check(n == 1 || n == 2, exponent_entry, "must be 1 or 2 (eq. 7 of Heidlauf & Roehrle 2014)");
      }
    catch (const InputError &e)
      {
        if (std::string(e.what()).find("cooperativity_exponent':") != std::string::npos)
          throw;
      }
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

  cell::CellModel HalfSarcomereStudy::prepared_model(const double nu, const double theta,
                                                     const RunContext &context) const
  {
    cell::CellModel m = model;
    m.set_parameter("heidlauf_xb/nu", nu);
    m.set_parameter("heidlauf_xb/theta", theta);
    const auto c = cell::calibrate_active_stress(m, scheme, dt_ms, frequency_hz, calibration_ms,
                                                 stimulus.amplitude(), stimulus.duration());
    cell::apply_calibration(m, c);
    if (context.log)
      *context.log << "  nu = " << nu << ", theta = " << theta << ": B(0,0) = " << c.B_rest
                   << " uM um, B(fs_max,0) = " << c.B_max << " uM um at " << c.time_of_B_max << " ms"
                   << std::endl;
    return m;
  }

  std::vector<double> HalfSarcomereStudy::isometric_state(const cell::CellModel &m) const
  {
    cell::BatchRunner run(m, scheme, dt_ms, 1);
    run.batch().input(m.input_index("sarcomere length"), 0) = sarcomere_length_um;
    run.advance(isometric_ms, tetanus(0, isometric_ms));
    return run.state(0);
  }

  std::vector<double> HalfSarcomereStudy::gamma_at_velocities(const cell::CellModel &m,
                                                              const std::vector<double> &y0,
                                                              const std::vector<double> &velocities) const
  {
    cell::BatchRunner run(m, scheme, dt_ms, velocities.size());
    run.reset(y0, isometric_ms);
    for (std::size_t c = 0; c < velocities.size(); ++c)
      {
        // Phi stays at the isometric length: the velocity enters eq. 4 only.
        run.batch().input(m.input_index("sarcomere length"), c)   = sarcomere_length_um;
        run.batch().input(m.input_index("sarcomere velocity"), c) = velocities[c];
      }
    const double        end = isometric_ms + velocity_ms, window = 1000.0 / frequency_hz;
    const unsigned      gamma = m.output_index("gamma");
    std::vector<double> sum(velocities.size(), 0.0);
    unsigned            samples = 0;
    run.advance(end, tetanus(isometric_ms, end), [&](const double t) {
      if (t <= end - window + 1e-9)
        return;
      run.evaluate_outputs();
      for (std::size_t c = 0; c < velocities.size(); ++c)
        sum[c] += run.output(gamma, c);
      ++samples;
    });
    for (auto &s : sum)
      s /= samples;
    return sum;
  }

  double HalfSarcomereStudy::find_vmax(const cell::CellModel &m, const std::vector<double> &y0) const
  {
    // Bracket the zero of gamma(shortening rate), then narrow it with 16
    // rates per round (one vectorized batch each).
    double lo = 0, hi = 1e-3;
    while (gamma_at_velocities(m, y0, {-hi})[0] > 0)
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
        const auto g = gamma_at_velocities(m, y0, v);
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
  }

  void HalfSarcomereStudy::run_twitch(const RunContext &context)
  {
    const auto [nu, theta] = parameter_sets.front();
    const cell::CellModel m = prepared_model(nu, theta, context);
    cell::BatchRunner     run(m, scheme, dt_ms, 1);
    run.batch().input(m.input_index("sarcomere length"), 0) = sarcomere_length_um;
    const unsigned gamma = m.output_index("gamma"), B = m.output_index("B");
    const unsigned A2 = m.state_index("A2"), Vm = m.state_index("Vm");
    io::TimeseriesWriter csv(context.output->file("timeseries.csv"),
                             {"time_ms", "gamma", "B_uM_um", "A2_uM", "Vm_mV"});
    PeakTracker          peak;
    const double         every = std::max(1.0, std::round(0.1 / dt_ms));
    long                 step  = 0;
    auto                 sample = [&](const double t) {
      run.evaluate_outputs();
      peak.add(t, run.output(gamma, 0));
      if (step++ % static_cast<long>(every) == 0)
        csv.add_row({t, run.output(gamma, 0), run.output(B, 0), run.batch().state(A2, 0),
                     run.batch().state(Vm, 0)});
    };
    sample(0);
    run.advance(end_time_ms, stimulus, sample);
    csv.close();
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
    std::vector<double> vmax, ratio_max, nus, thetas, kappas;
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
        const auto            y0 = isometric_state(m);
        const double          v  = find_vmax(m, y0);
        std::vector<double>   velocities{0.0}; // the isometric continuation first
        for (double xi : x)
          velocities.push_back(-xi * v); // shortening: the length decreases
        const auto g = gamma_at_velocities(m, y0, velocities);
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
        kappas.push_back(fit_hill_kappa(x_short, F_short));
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
  }

  void HalfSarcomereStudy::run_shortening(const RunContext &context)
  {
    const auto [nu, theta] = parameter_sets.front();
    const cell::CellModel m    = prepared_model(nu, theta, context);
    const auto            y0   = isometric_state(m);
    const double          vmax = find_vmax(m, y0);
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
    for (std::size_t c = 0; c < n; ++c)
      run.batch().input(length, c) = sarcomere_length_um;
    const double end   = isometric_ms + shortening_ms;
    const auto   stim  = tetanus(0, end);
    const long   every = std::max(1L, std::lround(0.5 / dt_ms));
    long         step  = 0;
    std::vector<double> final_gamma(n);
    run.advance(end, stim, [&](const double t) {
      // From the end of the isometric phase on, the inputs of the next step:
      // the prescribed rate and l_S integrated to the step's middle, where
      // Phi(l_S) applies.
      if (t >= isometric_ms - 1e-9)
        for (std::size_t c = 1; c < n; ++c)
          {
            const double v                = -shortening_fractions[c - 1] * vmax;
            run.batch().input(velocity, c) = v;
            run.batch().input(length, c)   = sarcomere_length_um + v * (t + 0.5 * dt_ms - isometric_ms);
          }
      if (++step % every != 0)
        return;
      run.evaluate_outputs();
      std::vector<double> row{t};
      for (std::size_t c = 0; c < n; ++c)
        row.push_back(final_gamma[c] = run.output(gamma, c));
      for (std::size_t c = 1; c < n; ++c)
        row.push_back(run.batch().input(length, c));
      csv.add_row(row);
    });
    csv.close();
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
