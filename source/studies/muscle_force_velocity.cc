// The muscle study's force-velocity experiment (Fig. 7,
// MuscleStudy::run_force_velocity): the isometric tetanus, then windows of
// constant end-face velocity from the activated state, the whole-muscle
// vmax by bracketing and regula falsi, Hill's kappa fitted to the curve.
#include <myocem/base/checkpoint.h>
#include <myocem/base/input_error.h>
#include <myocem/base/output_directory.h>
#include <myocem/base/progress_reporter.h>
#include <myocem/io/plot.h>
#include <myocem/io/summary_writer.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/studies/hill_fit.h>
#include <myocem/studies/muscle_study.h>

#include <deal.II/base/timer.h>

#include <algorithm>
#include <cmath>
#include <ostream>

namespace myocem::studies
{
  void MuscleStudy::run_force_velocity(const RunContext &context) const
  {
    dealii::TimerOutput timer(context.comm, context.log ? *context.log : std::cout,
                              context.log ? dealii::TimerOutput::summary : dealii::TimerOutput::never,
                              dealii::TimerOutput::wall_times);
    const double stretch  = stretches.front();
    auto         prepared = prepare(stretch, context, &timer);
    auto        &solver   = *prepared.solver;
    auto        &muscle   = *prepared.muscle;
    const double L0 = prepared.L0, u_pre = (stretch - 1) * L0;
    // With checkpoints: the activated state once reached, and the result
    // of each velocity window done. A restart restores the activated state
    // and takes the windows done from the checkpoint: the search for vmax
    // then asks for the same velocities, in the same order.
    const bool                             checkpoints = checkpoint_interval > 0;
    std::vector<std::pair<double, double>> windows_done; // velocity, active stress at the window's end
    std::string                            activated_data;
    bool                                   restored = false;
    if (checkpoints)
      {
        install_termination_handler();
        if (context.restart && has_checkpoint(context.output->path()))
          {
            const Checkpoint c = read_checkpoint(context.output->path(), context.comm);
            muscle.restore_checkpoint_data(c.rank_data);
            activated_data    = c.rank_data;
            windows_done      = parse_exact_pairs(c.manifest.at("windows"));
            restored = true;
            if (context.log)
              *context.log << "  restarted from the activated state with " << windows_done.size()
                           << " velocity windows done" << std::endl;
          }
      }
    const auto stop_on_signal = [&](const std::string &where) {
      if (checkpoints && termination_requested(context.comm))
        throw Interrupted("stopped by a signal " + where + "; go on with --restart");
    };
    // The isometric tetanus up to the activated state.
    const long n_activation = std::lround(activation_time / dt_3d), n_window = std::lround(velocity_window / dt_3d);
    if (!restored)
      {
        ProgressReporter progress(context.log, activation_time);
        for (long k = 0; k < n_activation; ++k)
          {
            muscle.step(k * dt_3d, u_pre, context.log);
            progress.update((k + 1) * dt_3d);
            stop_on_signal("before the muscle was activated (no checkpoint yet)");
          }
        progress.finish(activation_time);
        if (checkpoints)
          activated_data = muscle.checkpoint_data();
      }
    const auto activated = muscle.save_state();
    const auto save_progress = [&]() {
      if (!checkpoints)
        return;
      Checkpoint c;
      c.step                = windows_done.size();
      c.rank_data           = activated_data;
      c.manifest["windows"] = exact_pairs(windows_done);
      write_checkpoint(context.output->path(), c, context.comm);
    };
    if (!restored)
      save_progress();
    // One window at end-face velocity v (specimen lengths per second, > 0
    // shortening): the active nominal stress at its end, the passive stress
    // of the homogeneous stretch at the end length deducted (N/cm^2).
    const auto window = [&](const double v) {
      for (const auto &[v_done, f] : windows_done)
        if (v_done == v)
          return f;
      muscle.restore_state(activated);
      double lambda = stretch;
      for (long k = 0; k < n_window; ++k)
        {
          const double t = activation_time + k * dt_3d;
          const double u = u_pre - v * L0 * (k + 1) * dt_3d / 1000.0;
          lambda         = 1 + u / L0;
          muscle.step(t, u, context.log);
          stop_on_signal("in the velocity window at " + std::to_string(v) + " lengths/s");
        }
      const double f = 0.1 * (solver.nominal_stress() - material->uniaxial_nominal_stress(lambda));
      windows_done.emplace_back(v, f);
      save_progress();
      stop_on_signal("after the velocity window at " + std::to_string(v) + " lengths/s");
      return f;
    };
    const double isometric = window(0);
    if (!(isometric > 0))
      throw RunError("the isometric control has no active force (" + std::to_string(isometric) +
                     " N/cm^2); is the muscle stimulated?");
    const auto ratio = [&](double v) { return window(v) / isometric; };
    // vmax: the shortening velocity at which the active force vanishes,
    // bracketed by steps of 25 %, then by regula falsi. Small steps keep the
    // upper bracket close to vmax: far beyond it gamma turns strongly
    // negative (it is not clamped), the fibers are compressed and the 3D
    // problem loses its stability (Newton fails even at dt_3D / 8).
    double v_lo = 0, f_lo = 1, v_hi = vmax_guess, f_hi = ratio(v_hi);
    for (int k = 0; k < 12 && f_hi > 0; ++k)
      {
        v_lo = v_hi, f_lo = f_hi;
        v_hi *= 1.25;
        f_hi = ratio(v_hi);
        if (context.log)
          *context.log << "  vmax bracket: v = " << v_hi << " lengths/s, F/F_iso = " << f_hi << std::endl;
      }
    if (f_hi > 0)
      throw RunError("no shortening velocity up to " + std::to_string(v_hi) +
                     " lengths/s stops the active force; raise `Muscle/vmax guess`");
    double vmax = v_hi;
    for (int k = 0; k < 8; ++k)
      {
        vmax           = v_lo + (v_hi - v_lo) * f_lo / (f_lo - f_hi);
        const double f = ratio(vmax);
        if (context.log)
          *context.log << "  vmax search: v = " << vmax << " lengths/s, F/F_iso = " << f << std::endl;
        if (std::fabs(f) < 2e-3)
          break;
        (f > 0 ? v_lo : v_hi) = vmax;
        (f > 0 ? f_lo : f_hi) = f;
      }
    // The curve, Hill's kappa fitted to the shortening points (eq. 10:
    // v / vmax = (1 - f) / (1 + f / kappa)) with the velocity and with the
    // force as the response (studies/hill_fit.h), the largest lengthening
    // force.
    std::vector<double> fractions = velocity_fractions, forces;
    for (const double x : fractions)
      forces.push_back(ratio(x * vmax));
    std::vector<double> x_short, F_short;
    for (std::size_t i = 0; i < fractions.size(); ++i)
      if (fractions[i] > 0)
        {
          x_short.push_back(fractions[i]);
          F_short.push_back(forces[i]);
        }
    // (null in the summary without a shortening point, as the lengthening
    // ratio is without a lengthening one)
    const bool   fit         = !x_short.empty();
    const double kappa       = fit ? fit_hill_kappa(x_short, F_short, HillResidual::velocity) : std::nan("");
    const double kappa_force = fit ? fit_hill_kappa(x_short, F_short, HillResidual::force) : std::nan("");
    double       lengthening = std::nan("");
    for (std::size_t i = 0; i < fractions.size(); ++i)
      if (fractions[i] < 0)
        lengthening = std::isnan(lengthening) ? forces[i] : std::max(lengthening, forces[i]);
    const ParallelCosts costs = parallel_costs(prepared);
    if (!context.is_root())
      return;
    io::TimeseriesWriter csv(context.output->file("force_velocity.csv"),
                             {"velocity_over_vmax", "velocity_lengths_per_s", "force_over_isometric", "hill_fit"});
    std::vector<std::size_t> order(fractions.size());
    for (std::size_t i = 0; i < order.size(); ++i)
      order[i] = i;
    std::sort(order.begin(), order.end(), [&](auto x, auto y) { return fractions[x] < fractions[y]; });
    for (const auto i : order)
      {
        // Hill's curve solved for f at v / vmax: f = (1 - x) / (1 + x / kappa).
        const double x = fractions[i];
        csv.add_row({x, x * vmax, forces[i], x > 0 ? (1 - x) / (1 + x / kappa) : std::nan("")});
      }
    csv.close();
    io::write_plot(context.output->file("force_velocity.csv"), "force_velocity",
                   "whole-muscle force-velocity relation", "v / vmax (> 0 shortening)",
                   {{"F / F_iso", {"force_over_isometric", "hill_fit"}}}, context.log);
    auto &out = *context.summary;
    out.add("stretch", stretch);
    out.add("isometric_active_nominal_stress_N_per_cm2", isometric);
    out.add("vmax_lengths_per_s", vmax);
    out.add("hill_kappa", kappa);
    out.add("hill_kappa_force_residuals", kappa_force);
    out.add("max_lengthening_force_ratio", lengthening);
    out.add("velocity_fractions", fractions);
    out.add("force_ratios", forces);
    add_parallel_summary(out, costs);
  }
} // namespace myocem::studies
