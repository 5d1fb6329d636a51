#include <myocem/base/input_error.h>
#include <myocem/base/output_directory.h>
#include <myocem/base/parameter_file.h>
#include <myocem/base/peak_tracker.h>
#include <myocem/base/progress_reporter.h>
#include <myocem/cell/active_stress_calibration.h>
#include <myocem/coupling/coupled_muscle.h>
#include <myocem/io/plot.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/io/vtu_writer.h>
#include <myocem/studies/muscle_study.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/timer.h>
#include <deal.II/base/utilities.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>

namespace myocem::studies
{
  MuscleStudy::MuscleStudy()
    : model("shorten_2007_fast_heidlauf2014")
    , model_type_1("shorten_2007_slow_heidlauf2014")
  {}

  void MuscleStudy::declare_parameters(dealii::ParameterHandler &prm)
  {
    cell::CellModel::declare_parameters(prm, "shorten_2007_fast_heidlauf2014");
    cell::Stimulus::declare_parameters(prm);
    prm.enter_subsection("Cell model");
    prm.declare_entry("Model of type I fibers", "shorten_2007_slow_heidlauf2014",
                      dealii::Patterns::Selection(cell::model_names_pattern()),
                      "The cell model of fibers of type I; `Model` is that of type II fibers (with its "
                      "parameters from this subsection; type I takes its model's defaults and the "
                      "cooperativity and distortion parameters nu and theta below).");
    prm.declare_entry("Type I nu", "3.0", dealii::Patterns::Double(0), "heidlauf_xb/nu of type I fibers.");
    prm.declare_entry("Type I theta", "1700", dealii::Patterns::Double(0), "heidlauf_xb/theta of type I fibers, um^-2.");
    prm.leave_subsection();
    fibers::FiberParameters::declare_parameters(prm, /*with_box_extent=*/false);
    mechanics::TransverselyIsotropicMuscle::declare_parameters(prm);
    mechanics::QuasiStaticSolver::declare_parameters(prm);
    prm.enter_subsection("Muscle");
    prm.declare_entry("Stretches", "1.2", dealii::Patterns::List(dealii::Patterns::Double(0)),
                      "Prestretch of the specimen along the fibers before the stimulus; several: one "
                      "simulation each (a force-length relation), the output files of the last one.");
    prm.declare_entry("Maximum increment", "0.05", dealii::Patterns::Double(0),
                      "Largest stretch increment of a prestretch load step.");
    prm.declare_entry("Mechanics time step", "1", dealii::Patterns::Double(0),
                      "dt_3D in ms: a whole multiple of the splitting time step.");
    prm.declare_entry("End time", "200", dealii::Patterns::Double(0), "Simulated time after the prestretch, ms.");
    prm.declare_entry("End face velocity", "0", dealii::Patterns::Double(),
                      "Velocity of the end face along the fibers from `Velocity start`, in reference "
                      "specimen lengths per second: 0 fixed ends, < 0 shortening, > 0 lengthening.");
    prm.declare_entry("Velocity start", "0", dealii::Patterns::Double(0), "ms.");
    prm.declare_entry("Stop at zero overlap", "false", dealii::Patterns::Bool(),
                      "Stop when a sarcomere reaches Phi = 0 of the force-length relation.");
    prm.declare_entry("Nearest fibers", "4", dealii::Patterns::Integer(1),
                      "Fibers whose gamma is interpolated (inverse squared distance) to each 3D point.");
    prm.declare_entry("Calibration frequency", "100", dealii::Patterns::Double(0),
                      "Tetanus of the single-cell calibration of B(fs_max, 0), Hz.");
    prm.declare_entry("Calibration time", "400", dealii::Patterns::Double(0), "Its length, ms.");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    prm.declare_entry("Output interval", "0", dealii::Patterns::Double(0),
                      "Simulated time between VTU outputs (body.pvd, fibers.pvd), ms; 0: none.");
    prm.leave_subsection();
  }

  void MuscleStudy::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file)
  {
    model.parse_parameters(prm, file);
    stimulus.parse_parameters(prm, file);
    prm.enter_subsection("Cell model");
    model_type_1 = cell::CellModel(prm.get("Model of type I fibers"));
    const double nu_1 = prm.get_double("Type I nu"), theta_1 = prm.get_double("Type I theta");
    prm.leave_subsection();
    for (cell::CellModel *m : {&model, &model_type_1})
      for (const char *name : {"gamma", "Phi"})
        try
          {
            m->output_index(name);
          }
        catch (const InputError &e)
          {
            throw InputError(file.where("Cell model/Model") + "entry 'Cell model/Model': the muscle needs a "
                             "half-sarcomere model with the active stress (e.g. shorten_2007_fast_heidlauf2014): " +
                             e.what());
          }
    model_type_1.set_parameter("heidlauf_xb/nu", nu_1);
    model_type_1.set_parameter("heidlauf_xb/theta", theta_1);
    fiber_parameters.parse_parameters(prm, file, /*with_box_extent=*/false);
    material.parse_parameters(prm);
    geometry                    = mechanics::QuasiStaticSolver::parse_parameters(prm, file);
    fiber_parameters.box.length = geometry.length;
    fiber_parameters.box.width  = geometry.width;
    fiber_parameters.box.height = geometry.height;
    fiber_parameters.check_box(file);
    prm.enter_subsection("Muscle");
    stretches.clear();
    for (const auto &s : dealii::Utilities::split_string_list(prm.get("Stretches")))
      stretches.push_back(std::stod(s));
    max_increment         = prm.get_double("Maximum increment");
    dt_3d                 = prm.get_double("Mechanics time step");
    end_time              = prm.get_double("End time");
    velocity              = prm.get_double("End face velocity");
    velocity_start        = prm.get_double("Velocity start");
    stop_at_zero_overlap  = prm.get_bool("Stop at zero overlap");
    n_nearest             = prm.get_integer("Nearest fibers");
    calibration_frequency = prm.get_double("Calibration frequency");
    calibration_time      = prm.get_double("Calibration time");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    output_interval = prm.get_double("Output interval");
    prm.leave_subsection();

    const auto whole = [](double a, double b) {
      const double r = a / b;
      return r >= 1 - 1e-9 && std::fabs(r - std::round(r)) < 1e-9 * r;
    };
    file.check(!stretches.empty() && *std::min_element(stretches.begin(), stretches.end()) > 0, "Muscle/Stretches",
               "needs stretches > 0");
    file.check(max_increment > 0, "Muscle/Maximum increment", "must be > 0");
    file.check(dt_3d > 0 && whole(dt_3d, fiber_parameters.monodomain.dt_splitting), "Muscle/Mechanics time step",
               "must be a whole multiple of Monodomain/Splitting time step");
    file.check(end_time > 0 && whole(end_time, dt_3d), "Muscle/End time",
               "must be a whole multiple of the mechanics time step");
    file.check(output_interval == 0 || whole(output_interval, dt_3d), "Output/Output interval",
               "must be 0 or a whole multiple of the mechanics time step");
    file.check(calibration_time >= 100, "Muscle/Calibration time", "must be at least 100 ms");
  }

  MuscleStudy::Result MuscleStudy::run_one(const double stretch, const bool write_output,
                                           const RunContext &context) const
  {
    const MPI_Comm comm = context.comm;
    Result         result;
    // The passive prestretch: no simulated time, the cells stay at rest.
    mechanics::QuasiStaticSolver solver(material, geometry, comm);
    const double                 L0    = solver.specimen_length();
    const int                    steps = std::max(1, int(std::ceil(std::fabs(stretch - 1) / max_increment - 1e-9)));
    for (int k = 1; k <= steps; ++k)
      solver.solve_stretch(1 + (stretch - 1) * k / steps);
    result.passive = 0.1 * solver.nominal_stress(); // kPa -> N/cm^2

    // Both fiber types with the program's own normalization of gamma.
    cell::CellModel type_2 = model, type_1 = model_type_1;
    for (cell::CellModel *m : {&type_2, &type_1})
      cell::apply_calibration(*m, cell::calibrate_active_stress(*m, fiber_parameters.monodomain.scheme,
                                                                fiber_parameters.monodomain.dt_0d,
                                                                calibration_frequency, calibration_time,
                                                                stimulus.amplitude(), stimulus.duration()));
    dealii::TimerOutput timer(comm, context.log ? *context.log : std::cout,
                              context.log && write_output ? dealii::TimerOutput::summary : dealii::TimerOutput::never,
                              dealii::TimerOutput::wall_times);
    solver.set_timer(&timer);
    const auto                        all = fiber_parameters.make_fibers();
    coupling::CoupledMuscle::Parameters cp;
    cp.dt_3d_ms         = dt_3d;
    cp.n_nearest_fibers = n_nearest;
    coupling::CoupledMuscle muscle(solver, all, type_2, type_1, fiber_parameters, stimulus, cp, comm);
    muscle.set_timer(&timer);
    muscle.initialize();

    io::TimeseriesWriter csv;
    if (context.is_root() && write_output)
      csv.open(context.output->file("timeseries.csv"),
               {"time_ms", "nominal_stress_N_per_cm2", "end_displacement_cm", "min_sarcomere_length_um",
                "max_sarcomere_length_um", "coupling_residual", "newton_iterations"});
    io::PolylineSeries fibers_vtu(context.output->path(), "fibers", comm), body_vtu(context.output->path(), "body", comm);
    const auto         output = [&](const double t) {
      if (!write_output || output_interval <= 0)
        return;
      fibers_vtu.write(t, muscle.fiber_output(t));
      body_vtu.write(t, solver.body_output());
    };

    const long   n_steps = std::lround(end_time / dt_3d);
    const long   every   = output_interval > 0 ? std::lround(output_interval / dt_3d) : 0;
    const double u_pre   = (stretch - 1) * L0;
    PeakTracker  peak;
    double       previous_stress = result.passive;
    result.min_ls                = muscle.min_sarcomere_length();
    result.max_ls                = muscle.max_sarcomere_length();
    peak.add(0, result.passive);
    if (csv.is_open())
      csv.add_row({0, result.passive, u_pre, result.min_ls, result.max_ls, 0, 0});
    output(0);
    ProgressReporter progress(context.log, end_time);
    long             k = 0;
    for (; k < n_steps; ++k)
      {
        const double t = k * dt_3d, t_next = (k + 1) * dt_3d;
        const double u_end  = u_pre + velocity * L0 * std::max(0.0, t_next - velocity_start) / 1000.0; // lengths/s
        const unsigned it   = muscle.step(t, u_end, nullptr);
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
        if (stop_at_zero_overlap && muscle.min_overlap(t_next) <= 0)
          {
            if (context.log)
              *context.log << "  a sarcomere reached Phi = 0 at t = " << t_next << " ms: stopping" << std::endl;
            ++k;
            break;
          }
      }
    progress.finish(k * dt_3d);
    if (csv.is_open())
      csv.close();
    result.steps             = k;
    result.end_time          = k * dt_3d;
    result.peak              = peak.peak_value();
    result.peak_time         = peak.peak_time();
    result.velocity          = muscle.conduction_velocity();
    result.max_volume_change = solver.max_volume_change();
    return result;
  }

  void MuscleStudy::run(const RunContext &context)
  {
    std::vector<Result> results;
    for (std::size_t s = 0; s < stretches.size(); ++s)
      {
        if (context.log && stretches.size() > 1)
          *context.log << "  stretch " << stretches[s] << std::endl;
        results.push_back(run_one(stretches[s], s + 1 == stretches.size(), context));
      }
    if (!context.is_root())
      return;
    io::write_plot(context.output->file("timeseries.csv"), "nominal_stress",
                   "nominal stress of the muscle (last stretch)", "time (ms)",
                   {{"nominal stress (N/cm^2)", {"nominal_stress_N_per_cm2"}},
                    {"sarcomere length (um)", {"min_sarcomere_length_um", "max_sarcomere_length_um"}}},
                   context.log);
    const auto   onsets = stimulus.onsets(end_time);
    const double onset  = onsets.empty() ? std::nan("") : onsets.front();
    auto        &out    = *context.summary;
    if (stretches.size() == 1)
      {
        const Result &r = results.front();
        out.add("stretch", stretches.front());
        out.add("twitch_rise_time_ms", r.peak_time - onset);
        out.add("peak_nominal_stress_N_per_cm2", r.peak);
        out.add("passive_nominal_stress_N_per_cm2", r.passive);
        out.add("active_peak_nominal_stress_N_per_cm2", r.peak - r.passive);
        out.add("stress_time_integral_N_ms_per_cm2", r.integral);
        out.add("min_sarcomere_length_um", r.min_ls);
        out.add("max_sarcomere_length_um", r.max_ls);
        out.add("conduction_velocity_m_per_s", r.velocity);
        out.add("max_coupling_residual", r.max_residual);
        out.add("max_volume_change", r.max_volume_change);
        out.add("end_time_ms", r.end_time);
        out.add("newton_iterations_per_step", double(r.newton_iterations) / std::max(1u, r.steps));
        return;
      }
    std::vector<double> passive, total, active;
    io::TimeseriesWriter csv(context.output->file("force_length.csv"),
                             {"stretch", "passive_nominal_stress_N_per_cm2", "total_nominal_stress_N_per_cm2",
                              "active_nominal_stress_N_per_cm2"});
    for (std::size_t s = 0; s < results.size(); ++s)
      {
        passive.push_back(results[s].passive);
        total.push_back(results[s].peak);
        active.push_back(results[s].peak - results[s].passive);
      }
    std::vector<std::size_t> order(stretches.size());
    for (std::size_t i = 0; i < order.size(); ++i)
      order[i] = i;
    std::sort(order.begin(), order.end(), [&](auto a, auto b) { return stretches[a] < stretches[b]; });
    for (const auto i : order)
      csv.add_row({stretches[i], passive[i], total[i], active[i]});
    csv.close();
    io::write_plot(context.output->file("force_length.csv"), "force_length", "force-length relation of the muscle",
                   "stretch",
                   {{"nominal stress (N/cm^2)",
                     {"passive_nominal_stress_N_per_cm2", "total_nominal_stress_N_per_cm2",
                      "active_nominal_stress_N_per_cm2"}}},
                   context.log);
    out.add("stretch", stretches);
    out.add("passive_nominal_stress_N_per_cm2", passive);
    out.add("total_nominal_stress_N_per_cm2", total);
    out.add("active_nominal_stress_N_per_cm2", active);
  }

  MYOCEM_REGISTER_STUDY(MuscleStudy, "muscle",
                        "The chemo-electro-mechanical muscle: half-sarcomere models on fibers embedded in "
                        "the 3D body, staggered coupling; prestretch, then a stimulus with fixed or moving "
                        "ends (twitches, tetani, force-length, shortening).")
} // namespace myocem::studies
