// The muscle study's time course (MuscleStudy::run_one): one prestretch,
// then the stimulus with the end face fixed or moving, step by step, with
// its outputs, checkpoints and the figures of one twitch or tetanus.
#include <myocem/base/checkpoint.h>
#include <myocem/base/collective.h>
#include <myocem/base/input_error.h>
#include <myocem/base/output_directory.h>
#include <myocem/base/peak_tracker.h>
#include <myocem/base/progress_reporter.h>
#include <myocem/emg/emg_recorder.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/mechanics/material_points.h>
#include <myocem/io/vtu_writer.h>
#include <myocem/studies/muscle_study.h>

#include <deal.II/base/timer.h>

#include <map>
#include <tuple>
#include <memory>

#include <algorithm>
#include <cmath>
#include <ostream>
#include <sstream>

namespace myocem::studies
{
  void MuscleStudy::run_one(const double stretch, const bool write_output, const RunContext &context,
                            Result &result) const
  {
    const MPI_Comm comm = context.comm;
    result               = Result();
    result.passive       = std::nan(""); // until the prestretch is done
    result.end_time      = std::nan("");
    dealii::TimerOutput timer(comm, context.log ? *context.log : std::cout,
                              context.log && write_output ? dealii::TimerOutput::summary : dealii::TimerOutput::never,
                              dealii::TimerOutput::wall_times);
    auto        prepared = prepare(stretch, context, &timer);
    auto       &solver   = *prepared.solver;
    auto       &muscle   = *prepared.muscle;
    const double L0      = prepared.L0;
    result.passive       = prepared.passive;
    result.end_time      = 0;
    result.end_area      = solver.cross_section();
    result.parallel      = parallel_costs(prepared); // again at the end, with the solver's iterations

    const std::vector<std::string> columns{"time_ms", "nominal_stress_N_per_cm2", "end_displacement_cm",
                                           "min_sarcomere_length_um", "max_sarcomere_length_um",
                                           "coupling_residual", "newton_iterations"};
    io::TimeseriesWriter csv;
    io::PolylineSeries fibers_vtu(context.output->path(), "fibers", comm, output_format),
      body_vtu(context.output->path(), "body", comm, output_format);
    // The fibers and the body at t; the regular outputs only with an output
    // interval, the last good state of a failed run always.
    const auto write_vtu = [&](const double t) {
      if (write_output)
        {
          fibers_vtu.write(t, muscle.fiber_output(t));
          body_vtu.write(t, solver.body_output());
        }
    };
    const auto output = [&](const double t) {
      if (output_interval > 0)
        write_vtu(t);
    };

    const long   n_steps = std::lround(end_time / dt_3d);
    const long   every   = output_interval > 0 ? std::lround(output_interval / dt_3d) : 0;
    // Checkpoints of the time course for a single stretch; a sequence keeps
    // its own (run()) and only stops here on a signal.
    const bool   time_course_checkpoints = checkpoint_interval > 0 && !sequence_checkpoints();
    const long   checkpoint_every = time_course_checkpoints ? std::lround(checkpoint_interval / dt_3d) : 0;
    const double u_pre   = (stretch - 1) * L0;
    PeakTracker  peak;
    double       previous_stress = result.passive;
    long         k               = 0;
    double       last_checkpoint = -1; // ms
    if (checkpoint_every > 0)
      install_termination_handler();
    // The loop's own state in a checkpoint's manifest, doubles exactly (hex).
    const auto checkpoint = [&](const long steps_done) {
      Checkpoint c;
      c.step      = steps_done;
      c.rank_data = muscle.checkpoint_data();
      // With the 3D solver's GMRES counts, so that a restarted run reports
      // the uninterrupted run's linear_iterations_per_solve.
      const std::vector<double> scalars{previous_stress,     result.integral,
                                        result.min_ls,       result.max_ls,
                                        result.max_residual, double(result.newton_iterations),
                                        double(solver.n_linear_iterations()), double(solver.n_linear_solves())};
      c.manifest["loop"]      = exact_numbers(scalars);
      c.manifest["peak"]      = exact_numbers(peak.save());
      c.manifest["csv_bytes"] = std::to_string(csv.is_open() ? csv.flush() : 0);
      c.manifest["fibers_vtu"] = series_entries(fibers_vtu.entries());
      c.manifest["body_vtu"]   = series_entries(body_vtu.entries());
      write_checkpoint(context.output->path(), c, comm);
    };
    if (context.restart && time_course_checkpoints)
      {
        const Checkpoint c = read_checkpoint(context.output->path(), comm);
        muscle.restore_checkpoint_data(c.rank_data);
        k                  = c.step;
        last_checkpoint    = k * dt_3d;
        const auto scalars = parse_exact_numbers(c.manifest.at("loop"));
        previous_stress    = scalars.at(0);
        result.integral    = scalars.at(1);
        result.min_ls      = scalars.at(2);
        result.max_ls      = scalars.at(3);
        result.max_residual = scalars.at(4);
        result.newton_iterations = unsigned(scalars.at(5));
        solver.set_linear_counts(unsigned(scalars.at(6)), unsigned(scalars.at(7)));
        peak.restore(parse_exact_numbers(c.manifest.at("peak")));
        fibers_vtu.restore_entries(parse_series_entries(c.manifest.at("fibers_vtu")));
        body_vtu.restore_entries(parse_series_entries(c.manifest.at("body_vtu")));
        on_root_collectively(comm, [&]() {
          csv.reopen(context.output->file("timeseries.csv"), columns, std::stoul(c.manifest.at("csv_bytes")));
        });
        if (context.log)
          *context.log << "  restarted from the checkpoint at t = " << k * dt_3d << " ms" << std::endl;
      }
    else
      {
        if (context.is_root() && write_output)
          csv.open(context.output->file("timeseries.csv"), columns);
        result.min_ls = muscle.min_sarcomere_length();
        result.max_ls = muscle.max_sarcomere_length();
        peak.add(0, result.passive);
        if (csv.is_open())
          csv.add_row({0, result.passive, u_pre, result.min_ls, result.max_ls, 0, 0});
        output(0);
      }
    // The surface EMG: samples taken inside each 3D step are kept until the
    // step has succeeded (a retried step takes them again), then recorded on
    // the conductor of the step's start; a deformed conductor then moves to
    // the new body.
    const bool                                                   with_emg = emg.enabled() && write_output;
    // Each sample: Vm at this rank's fiber nodes, and their positions.
    std::map<long, std::tuple<double, std::vector<double>, std::vector<dealii::Point<3>>>> pending;
    std::unique_ptr<mechanics::MaterialPoints>                   conductor_points;
    const long skin_every = with_emg ? std::lround(emg.skin_output_interval() / emg.output_interval()) : 0;
    const auto take_sample = [&](const double t) {
      pending[std::lround(t / emg.output_interval())] = {
        t, muscle.membrane_potentials(),
        emg.deformed() ? muscle.deformed_positions() : std::vector<dealii::Point<3>>()};
    };
    // The deformed conductor moved to the body's current displacement.
    const auto follow_body = [&]() {
      const auto                        kinematics = conductor_points->evaluate();
      std::vector<dealii::Tensor<1, 3>> u(kinematics.size());
      for (std::size_t i = 0; i < u.size(); ++i)
        u[i] = kinematics[i].u;
      emg.deform(u);
    };
    const long update_every = with_emg ? std::max(1L, std::lround(emg.geometry_update_interval() / dt_3d)) : 1;
    const auto record_pending = [&](const long steps_done) {
      const auto timing = dealii::TimerOutput::Scope(timer, "EMG");
      for (const auto &[index, sample] : pending)
        emg.record(std::get<0>(sample), std::get<1>(sample), skin_every > 0 && index % skin_every == 0,
                   emg.deformed() ? &std::get<2>(sample) : nullptr);
      pending.clear();
      if (emg.deformed() && steps_done % update_every == 0)
        follow_body();
    };
    if (with_emg)
      {
        const auto timing = dealii::TimerOutput::Scope(timer, "EMG");
        std::vector<emg::SourceFiber> sources;
        for (auto &[number, nodes] : muscle.local_fibers())
          sources.push_back({number, std::move(nodes)});
        emg.start(sources, fiber_parameters.monodomain.conductivity, context.output->path(), comm, context.log);
        if (emg.deformed())
          {
            conductor_points = std::make_unique<mechanics::MaterialPoints>(solver, emg.deformation_points());
            follow_body(); // the prestretched body
          }
        muscle.set_sample_callback(emg.output_interval(), take_sample);
        take_sample(k * dt_3d);
      }
    ProgressReporter progress(context.log, end_time);
    for (; k < n_steps; ++k)
      {
        const double t = k * dt_3d, t_next = (k + 1) * dt_3d;
        const double u_end  = u_pre + velocity * L0 * std::max(0.0, t_next - velocity_start) / 1000.0; // lengths/s
        unsigned     it     = 0;
        try
          {
            it = muscle.step(t, u_end, context.log);
          }
        catch (const NumericalFailure &e)
          {
            // The muscle is back at t, the last good state: its outputs, then stop.
            if (csv.is_open())
              csv.close();
            if (every == 0 || k % every != 0)
              write_vtu(t);
            std::ostringstream message;
            message << "the mechanics step from t = " << t << " ms failed: " << e.what()
                    << "; timeseries.csv and the body and fibers at t = " << t << " ms are written";
            throw NumericalFailure(message.str());
          }
        if (with_emg)
          record_pending(k + 1);
        const double stress = 0.1 * solver.nominal_stress();
        result.newton_iterations += it;
        result.integral += 0.5 * (stress + previous_stress) * dt_3d; // trapezoidal, N ms / cm^2
        previous_stress = stress;
        peak.add(t_next, stress);
        const double lo = muscle.min_sarcomere_length(), hi = muscle.max_sarcomere_length();
        result.min_ls       = std::min(result.min_ls, lo);
        result.max_ls       = std::max(result.max_ls, hi);
        result.max_residual = std::max(result.max_residual, muscle.coupling_residual());
        const double end_u = solver.end_displacement(); // collective
        if (csv.is_open())
          csv.add_row({t_next, stress, end_u, lo, hi, muscle.coupling_residual(), double(it)});
        if (every > 0 && (k + 1) % every == 0)
          output(t_next);
        progress.update(t_next);
        result.end_time = t_next; // the last good state, if a later step fails
        if (stop_at_zero_overlap && muscle.min_overlap(t_next) <= 0)
          {
            if (context.log)
              *context.log << "  a sarcomere reached Phi = 0 at t = " << t_next << " ms: stopping" << std::endl;
            ++k;
            break;
          }
        if (sequence_checkpoints() && termination_requested(comm))
          throw Interrupted("stopped by a signal at t = " + std::to_string(t_next) + " ms of the stretch " +
                            std::to_string(stretch) +
                            "; go on with --restart from the checkpoint of the stretches done before it");
        if (checkpoint_every > 0)
          {
            if ((k + 1) % checkpoint_every == 0)
              {
                checkpoint(k + 1);
                last_checkpoint = t_next;
              }
            // A signal stops the run between steps, at the latest checkpoint:
            // one written off its schedule would renew the 3D factorization
            // where the uninterrupted run does not, and the restart would
            // agree with it only to the Newton tolerance.
            if (termination_requested(comm))
              {
                std::ostringstream message;
                message << "stopped by a signal at t = " << t_next << " ms; ";
                if (last_checkpoint >= 0)
                  message << "go on with --restart from the checkpoint at t = " << last_checkpoint << " ms";
                else
                  message << "no checkpoint was written yet";
                throw Interrupted(message.str());
              }
          }
      }
    progress.finish(k * dt_3d);
    if (csv.is_open())
      csv.close();
    if (with_emg)
      {
        muscle.set_sample_callback(0, nullptr);
        emg.finish(context.is_root() ? context.summary : nullptr, context.log);
      }
    result.steps             = k;
    result.end_time          = k * dt_3d;
    result.peak              = peak.peak_value();
    result.peak_time         = peak.peak_time();
    if (!(result.peak >= previous_stress))
      {
        // Still rising at the end: the peak is not reached within the run.
        result.peak      = previous_stress;
        result.peak_time = std::nan("");
      }
    result.velocity          = muscle.conduction_velocity();
    result.max_volume_change = solver.max_volume_change();
    result.step_halvings     = muscle.step_halvings();
    result.parallel          = parallel_costs(prepared);
    const auto [cells_s, diffusion_s] = muscle.fiber_seconds();
    const double cell_steps           = muscle.cell_steps();
    if (context.log && write_output)
      *context.log << "  fibers (0D + 1D): " << cells_s << " s in the cell models, " << diffusion_s
                   << " s in the 1D diffusion solves (wall, slowest rank); "
                   << cell_steps / std::max<double>(1, muscle.n_fiber_nodes()) / std::max(1e-300, result.end_time)
                   << " cell steps per node and ms" << std::endl;
  }
} // namespace myocem::studies
