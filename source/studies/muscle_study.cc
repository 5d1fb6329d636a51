// The muscle study: its parameters, the prestretched and calibrated muscle
// that every experiment starts from (prepare), and the sequence of
// stretches of a force-length relation with its summary. The time course of
// one stretch is in muscle_time_course.cc, the force-velocity experiment in
// muscle_force_velocity.cc.
#include <myocem/base/checkpoint.h>
#include <myocem/base/collective.h>
#include <myocem/base/input_error.h>
#include <myocem/base/output_directory.h>
#include <myocem/base/parameter_file.h>
#include <myocem/base/timer_section.h>
#include <myocem/cell/active_stress_calibration.h>
#include <myocem/coupling/coupled_muscle.h>
#include <myocem/io/plot.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/io/vtu_writer.h>
#include <myocem/studies/muscle_study.h>
#include <myocem/studies/paper_compatibility.h>

#include <deal.II/grid/tria.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/timer.h>
#include <deal.II/base/utilities.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <ostream>
#include <set>
#include <sstream>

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
                      "The cell model of fibers of type I; `Model` is that of type II fibers. Each takes its "
                      "constants from its own subsection `Cell model/<model>` (one subsection for both "
                      "if they are the same model); `Type I nu` and `Type I theta` below set nu and theta "
                      "of the type I model over its subsection.");
    prm.declare_entry("Type I nu", "3.0", dealii::Patterns::Double(0), "heidlauf_xb/nu of type I fibers.");
    prm.declare_entry("Type I theta", "1700", dealii::Patterns::Double(0), "heidlauf_xb/theta of type I fibers, um^-2.");
    cell::CellModel::declare_initial_state_entry(prm, "Initial state file of type I fibers",
                                                 "`Model of type I fibers`");
    prm.leave_subsection();
    fibers::FiberParameters::declare_parameters(prm, /*with_box_extent=*/false);
    emg::EmgRecorder::declare_parameters(prm, /*with_geometry=*/true);
    mechanics::declare_material_parameters(prm);
    // Every mechanics step of a twitch is a load step: Newton stops on the
    // force level (doc/performance.md, "Fewer Newton iterations").
    mechanics::QuasiStaticSolver::declare_parameters(prm, {"1e-6", "force level"});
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
    prm.declare_entry("Checkpoint interval", "0", dealii::Patterns::Double(0),
                      "Simulated time between checkpoints (ms, a whole multiple of the mechanics time step; "
                      "0: none) of a time course with one stretch, in OUTPUT/checkpoint/. `myocem FILE.prm "
                      "--restart` goes on from the latest one and reproduces the uninterrupted run; SIGTERM "
                      "or SIGINT stop the run at the end of the running step (exit 4), to go on from the "
                      "latest checkpoint. With several stretches (force-length) any value > 0 checkpoints "
                      "the results after each stretch, and a restart goes on with the next one; the "
                      "force-velocity study checkpoints the activated state and each velocity window done.");
    prm.declare_entry("Stop at zero overlap", "false", dealii::Patterns::Bool(),
                      "Stop when a sarcomere reaches Phi = 0 of the force-length relation.");
    prm.declare_entry("Fiber direction from fibers", "true", dealii::Patterns::Bool(),
                      "true: the 3D material's fiber direction a0(X) is the tangent of the nearest fiber; "
                      "false: `Geometry/Fiber direction`.");
    prm.declare_entry("Nearest fibers", "4", dealii::Patterns::Integer(1),
                      "Fibers whose gamma is interpolated (inverse squared distance) to each 3D point.");
    prm.declare_entry("Fiber distribution", "subdomain", dealii::Patterns::Selection("subdomain|blocks"),
                      "How the fibers are dealt out over the MPI ranks: subdomain, each fiber to the rank "
                      "whose 3D subdomain holds its middle node (its kinematics and gamma then mostly stay "
                      "on that rank), balanced to equal node counts per rank; blocks, contiguous blocks of "
                      "the fiber numbering wherever they lie. "
                      "The results do not depend on it, nor on the rank count (doc/scaling.md).");
    prm.declare_entry("Fiber output stride", "1", dealii::Patterns::Integer(1),
                      "fibers.pvd holds every n-th fiber of the muscle (by its number), n this value: the "
                      "output of a large muscle. 1: all fibers.");
    prm.declare_entry("Fiber output list", "", dealii::Patterns::List(dealii::Patterns::Integer(0)),
                      "The fibers (by their numbers, from 0) that fibers.pvd holds, e.g. those of one motor "
                      "unit; empty: every `Fiber output stride`-th fiber.");
    prm.declare_entry("Partition work of a fiber node", "0.03", dealii::Patterns::Double(0),
                      "The work of a fiber node (its cell model and cable over a mechanics step) against "
                      "that of a 3D cell, for the p4est partition of the mesh: each cell weighs 1 plus this "
                      "times the fiber nodes inside it, so that the 3D and the fiber work balance together "
                      "(0.03: the measured costs of doc/scaling.md). 0: every cell weighs the same.");
    prm.declare_entry("Negative active stress", "keep", dealii::Patterns::Selection("keep|zero"),
                      "keep: the tissue gets gamma of eq. 6 as computed, negative where B falls below "
                      "B(0,0) (fast shortening; near the end of filament overlap, where Phi'(l_S) (B - "
                      "B_rest) < 0 is a negative active stiffness along the fibers: at lambda = 0.75 it "
                      "grows beyond the shear stiffness of the tissue within 240 ms and the "
                      "quasi-static equilibrium loses its stability, doc/paper_comparison.md); zero: the "
                      "tissue gets max(gamma, 0), with no stretch sensitivity where gamma < 0.");
    prm.declare_entry("Mechanics predictor", "extrapolation",
                      dealii::Patterns::Selection("end displacement|extrapolation"),
                      "Where Newton starts each mechanics step: end displacement, the last solution with "
                      "the change of the end face spread linearly along the fibers; extrapolation, the "
                      "last two solutions (u and p) extrapolated linearly in time, closer while gamma "
                      "changes smoothly (fewer Newton iterations, doc/performance.md).");
    prm.declare_entry("Maximum step halvings", "3", dealii::Patterns::Integer(0, 10),
                      "A mechanics step that fails (Newton does not converge, gamma or Vm not finite) is "
                      "retried as two steps of half the size, nested up to this many times (down to "
                      "dt_3D / 2^n, while the halves are whole multiples of the splitting time step); then the "
                      "run stops, after writing timeseries.csv and the body and fibers of the last good state.");
    prm.declare_entry("Experiment", "time course", dealii::Patterns::Selection("time course|force velocity"),
                      "time course: one run per stretch (twitches, tetani, shortening at a constant "
                      "velocity); force velocity: Fig. 7, the isometric tetanus for `Activation time`, then "
                      "windows of constant end-face velocity from that state, the whole-muscle vmax found "
                      "by bracketing from `vmax guess` in steps of 25 % and regula falsi.");
    prm.declare_entry("Activation time", "300", dealii::Patterns::Double(0),
                      "Force velocity: isometric activation before the velocity windows, ms.");
    prm.declare_entry("Velocity window", "10", dealii::Patterns::Double(0),
                      "Force velocity: duration of each constant-velocity window, ms; the force at its end "
                      "over that of the isometric control.");
    prm.declare_entry("Velocity fractions", "-1, -0.6, -0.3, -0.1, 0.1, 0.3, 0.5, 0.7, 0.9",
                      dealii::Patterns::List(dealii::Patterns::Double()),
                      "Force velocity: velocities of the curve as fractions of vmax (> 0 shortening).");
    prm.declare_entry("vmax guess", "2", dealii::Patterns::Double(0),
                      "Force velocity: first bracket of the vmax search, specimen lengths per second.");
    prm.declare_entry("Calibration frequency", "100", dealii::Patterns::Double(0),
                      "Tetanus of the single-cell calibration of B(fs_max, 0), Hz.");
    prm.declare_entry("Calibration time", "400", dealii::Patterns::Double(0), "Its length, ms.");
    prm.leave_subsection();
    prm.enter_subsection("Paper compatibility");
    prm.declare_entry("Diffusion geometry", "deformed", dealii::Patterns::Selection("deformed|reference"),
                      "Choices of the paper's own implementation (doc/paper_comparison.md), off by default. "
                      "deformed: the action potential travels along the deformed fibers, as the model "
                      "section states; reference: in reference coordinates, as on the undeformed fiber "
                      "mesh. At lambda = 1.2 the spatial conduction velocity is then 1.2 times the resting "
                      "one (the paper's 2.186 m/s is 1.2 x 1.82); with deformed diffusion it stays at the "
                      "resting value. The velocity is reported in deformed length either way.");
    paper_compatibility::declare_cooperativity_bracket(prm);
    prm.declare_entry(
      "Cell velocity factor", "1", dealii::Patterns::Double(0, 1),
      "The half-sarcomeres see this times the rate of change of their length, and move their "
      "cross-bridge distortions x1, x2 by this times its increments. 1: the physical rate, as the "
      "model section describes. The paper's code passes a relative velocity, the rate of the deformed "
      "fiber node distance over 0.2 cm/ms (which its comment calls 10 times too large) divided by the "
      "node intervals of the fiber row, that the CellML file multiplies by its own velo_max: the cells "
      "then saw 2.5 L velo_max of the physical rate (L the row's length in cm, velo_max in um/ms), "
      "0.3 for a 12 cm row with the group's 2016 velo_max of 0.01 um/ms (doc/paper_comparison.md). "
      "0: isometric cells however the fibers move.");
    prm.declare_entry(
      "Homogenization", "nearest fibers", dealii::Patterns::Selection("nearest fibers|Gauss point mean"),
      "How gamma reaches the 3D quadrature points. nearest fibers: interpolated from the fibers nearest "
      "to each point (Muscle/Nearest fibers), independent of the mesh. Gauss point mean: the geometric "
      "homogenization of the paper's code, each fiber node assigned once to the Gauss point of its 3D cell "
      "nearest to it in the cell's unit coordinates, a Gauss point taking the mean over its nodes and 0 if "
      "it has none; the result then depends on how the fibers lie in the cells (with one fiber per cell "
      "column only the middle Gauss points are active; the paper's code had 3 x 3 fibers per cell column). "
      "The run reports how many quadrature points no fiber node reaches.");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    prm.declare_entry("Output interval", "0", dealii::Patterns::Double(0),
                      "Simulated time between VTU outputs (body.pvd, fibers.pvd), ms; 0: none.");
    io::declare_series_format(prm, "body.pvd, fibers.pvd");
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
    model_type_1.read_parameters(prm);
    model_type_1.read_initial_state(prm, file, "Initial state file of type I fibers");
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
    paper_compatibility::check_cooperativity_exponent(file, {&model, &model_type_1});
    fiber_parameters.parse_parameters(prm, file, /*with_box_extent=*/false);
    material = mechanics::create_material(prm);
    geometry                    = mechanics::QuasiStaticSolver::parse_parameters(prm, file);
    if (fiber_parameters.from_laplace)
      trace_laplace_fibers(file);
    fiber_parameters.box.length = geometry.length;
    fiber_parameters.box.width  = geometry.width;
    fiber_parameters.box.height = geometry.height;
    fiber_parameters.check_box(file);
    emg.parse_parameters(prm, file, {{geometry.length, geometry.width, geometry.height}}, /*with_geometry=*/true);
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
    max_step_halvings     = prm.get_integer("Maximum step halvings");
    clip_negative_gamma   = prm.get("Negative active stress") == "zero";
    extrapolate_body      = prm.get("Mechanics predictor") == "extrapolation";
    node_partition_work   = prm.get_double("Partition work of a fiber node");
    fiber_output_stride   = prm.get_integer("Fiber output stride");
    fiber_output_list.clear();
    for (const auto &n : dealii::Utilities::split_string_list(prm.get("Fiber output list")))
      fiber_output_list.push_back(std::stoul(n));
    std::sort(fiber_output_list.begin(), fiber_output_list.end());
    fiber_distribution    = prm.get("Fiber distribution") == "blocks" ? coupling::FiberDistribution::blocks :
                                                                         coupling::FiberDistribution::subdomain;
    checkpoint_interval   = prm.get_double("Checkpoint interval");
    // Laplace fibers: a0 comes from their potential (set in trace_laplace_fibers).
    direction_from_fibers = prm.get_bool("Fiber direction from fibers") && !laplace_fibers;
    calibration_frequency = prm.get_double("Calibration frequency");
    force_velocity        = prm.get("Experiment") == "force velocity";
    activation_time       = prm.get_double("Activation time");
    velocity_window       = prm.get_double("Velocity window");
    vmax_guess            = prm.get_double("vmax guess");
    velocity_fractions.clear();
    for (const auto &v : dealii::Utilities::split_string_list(prm.get("Velocity fractions")))
      velocity_fractions.push_back(std::stod(v));
    calibration_time      = prm.get_double("Calibration time");
    prm.leave_subsection();
    fiber_parameters.prepare_motor_units(end_time, file);
    prm.enter_subsection("Paper compatibility");
    diffusion_on_reference = prm.get("Diffusion geometry") == "reference";
    cell_velocity_factor   = prm.get_double("Cell velocity factor");
    gauss_point_mean       = prm.get("Homogenization") == "Gauss point mean";
    paper_compatibility::apply_cooperativity_bracket(prm, file, {&model, &model_type_1});
    prm.leave_subsection();
    prm.enter_subsection("Output");
    output_interval = prm.get_double("Output interval");
    output_format   = io::parse_series_format(prm);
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
    file.check(checkpoint_interval == 0 || whole(checkpoint_interval, dt_3d), "Muscle/Checkpoint interval",
               "must be 0 or a whole multiple of the mechanics time step");
    if (emg.enabled())
      {
        file.check(whole(emg.output_interval(), fiber_parameters.monodomain.dt_splitting), "EMG/Output interval",
                   "must be a whole multiple of Monodomain/Splitting time step");
        file.check(geometry.mesh_file.empty() && !geometry.fusiform, "EMG/Output interval",
                   "needs the box of subsection Geometry (no mesh file): the volume conductor is the box with its fat layer");
        file.check(stretches.size() == 1 && !force_velocity, "EMG/Output interval",
                   "needs a single time course: one stretch, Muscle/Experiment = time course");
        file.check(checkpoint_interval == 0, "Muscle/Checkpoint interval",
                   "must be 0 when the EMG is on: emg.csv is not part of the checkpoints yet");
      }
    if (force_velocity)
      {
        file.check(stretches.size() == 1, "Muscle/Stretches", "force velocity takes one stretch");
        file.check(whole(activation_time, dt_3d), "Muscle/Activation time",
                   "must be a whole multiple of the mechanics time step");
        file.check(whole(velocity_window, dt_3d), "Muscle/Velocity window",
                   "must be a whole multiple of the mechanics time step");
        file.check(vmax_guess > 0, "Muscle/vmax guess", "must be > 0");
      }
  }

  namespace
  {
    /// tendon_force.csv (time_ms, tendon_force_N) from the nominal stress of
    /// the time course and the end face's area (N/cm^2 x cm^2 = N), and its plot.
    void write_tendon_force(const std::string &timeseries, const double area, const std::string &csv_file,
                            std::ostream *log)
    {
      std::ifstream      in(timeseries);
      std::string        line;
      std::ostringstream out;
      out.precision(10);
      out << "time_ms,tendon_force_N\n";
      std::getline(in, line);
      while (std::getline(in, line))
        {
          std::istringstream row(line);
          std::string        t, stress;
          if (std::getline(row, t, ',') && std::getline(row, stress, ','))
            out << t << ',' << std::stod(stress) * area << '\n';
        }
      write_file_atomically(csv_file, out.str());
      io::write_plot(csv_file, "tendon_force", "force at the insertion (tendon)", "time (ms)",
                     {{"force (N)", {"tendon_force_N"}}}, log);
    }
  } // namespace

  void MuscleStudy::write_laplace_fibers(const RunContext &context) const
  {
    const bool root = context.is_root();
    if (root && context.log)
      *context.log << "  Laplace fibers: " << fiber_parameters.n_fibers() << " over a section of "
                   << laplace_coverage.area << " cm^2; Voronoi areas vary by "
                   << 100 * laplace_coverage.area_variation << " %, no point farther than "
                   << laplace_coverage.covering_radius / laplace_coverage.mean_spacing
                   << " mean spacings from a fiber; traced in " << laplace_coverage.tracing_rounds
                   << " rounds of messages, " << laplace_coverage.tracing_moves << " moves of a streamline between ranks"
                   << std::endl;
    // Each rank writes its block of the fibers into its piece of the
    // series, and rank 0 the fiber file one fiber at a time: no rank holds
    // the fibers of the whole muscle (the pool's units come with them).
    const auto        catalog = fiber_parameters.make_catalog(context.comm);
    const std::size_t n       = catalog->n_fibers();
    const unsigned    rank    = dealii::Utilities::MPI::this_mpi_process(context.comm);
    const unsigned    ranks   = dealii::Utilities::MPI::n_mpi_processes(context.comm);
    io::PolylineData    data;
    std::vector<double> phi, unit, fiber; // named in every piece, empty ones too
    std::vector<dealii::Point<3>> nodes;
    for (std::size_t f = n * rank / ranks; f < n * (rank + 1) / ranks; ++f)
      {
        const auto traced = catalog->fiber(f);
        data.line_sizes.push_back(traced.nodes.size());
        for (const auto &x : traced.nodes)
          {
            data.points.push_back(x);
            nodes.emplace_back(x[0], x[1], x[2]);
            unit.push_back(traced.motor_unit);
            fiber.push_back(double(f));
          }
      }
    for (const auto &v : laplace_fibers->values(nodes)) // collective: φ is spread over the ranks
      phi.push_back(v.phi);
    // Rank 0 writes the blocks in turn, each received when it comes to it:
    // it holds one block at a time, as every rank holds its own.
    const auto pack_block = [&](const unsigned r) {
      std::vector<double> packed;
      for (std::size_t f = n * r / ranks; f < n * (r + 1) / ranks; ++f)
        {
          const auto x = catalog->fiber(f);
          packed.insert(packed.end(), {double(x.nodes.size()), x.nmj, double(x.type), double(x.compartment),
                                       double(x.motor_unit)});
          for (const auto &p : x.nodes)
            packed.insert(packed.end(), p.begin(), p.end());
        }
      return packed;
    };
    if (root)
      {
        unsigned            block = 0; // the block in `fibers_of_block`
        std::vector<fibers::Fiber> fibers_of_block;
        const auto          unpack = [&](const std::vector<double> &packed) {
          fibers_of_block.clear();
          for (std::size_t k = 0; k < packed.size();)
            {
              fibers::Fiber x;
              const auto    nodes = std::size_t(packed[k]);
              x.nmj               = packed[k + 1];
              x.type              = unsigned(packed[k + 2]);
              x.compartment       = unsigned(packed[k + 3]);
              x.motor_unit        = unsigned(packed[k + 4]);
              k += 5;
              for (std::size_t i = 0; i < nodes; ++i, k += 3)
                x.nodes.push_back({{packed[k], packed[k + 1], packed[k + 2]}});
              fibers_of_block.push_back(std::move(x));
            }
        };
        unpack(pack_block(0));
        fibers::write_fiber_file(
          context.output->file("laplace_fibers.txt"), n,
          [&](const std::size_t f) {
            while (f >= n * (block + 1) / ranks)
              {
                ++block;
                MPI_Status status;
                MPI_Probe(int(block), 0, context.comm, &status);
                int count = 0;
                MPI_Get_count(&status, MPI_DOUBLE, &count);
                std::vector<double> packed(static_cast<std::size_t>(count));
                MPI_Recv(packed.data(), count, MPI_DOUBLE, int(block), 0, context.comm, MPI_STATUS_IGNORE);
                unpack(packed);
              }
            return fibers_of_block[f - n * block / ranks];
          },
          "fibers traced through a Laplace potential by myocem (Fibers/Geometry = laplace)");
        // Blocks after the last fiber (more ranks than fibers) are empty.
        for (++block; block < ranks; ++block)
          MPI_Recv(nullptr, 0, MPI_DOUBLE, int(block), 0, context.comm, MPI_STATUS_IGNORE);
      }
    else
      {
        auto packed = pack_block(rank);
        MPI_Send(packed.data(), int(packed.size()), MPI_DOUBLE, 0, 0, context.comm);
      }
    data.fields = {{"phi", phi}, {"motor_unit", unit}, {"fiber", fiber}};
    io::PolylineSeries(context.output->path(), "laplace_fibers", context.comm).write(0, data);
  }

  void MuscleStudy::trace_laplace_fibers(const ParameterFile &file)
  {
    // φ on a p4est mesh of the body over the ranks, as the 3D mesh is.
    std::shared_ptr<fibers::LaplaceFibers> laplace;
    try
      {
        laplace = std::make_shared<fibers::LaplaceFibers>(
          [this](dealii::Triangulation<3> &mesh) { mechanics::QuasiStaticSolver::make_reference_mesh(geometry, mesh); },
          fiber_parameters.laplace, MPI_COMM_WORLD);
      }
    catch (const InputError &e)
      {
        throw InputError(file.where("Fibers/Geometry") + "entry 'Fibers/Geometry' (laplace): " + e.what());
      }
    try
      {
        laplace->place_seeds();
      }
    catch (const InputError &e)
      {
        throw InputError(file.where("Fibers/Laplace/Section point") + "entry 'Fibers/Laplace/Section point': " +
                         e.what());
      }
    // Traced by the ranks in blocks of the seeds and kept by blocks of
    // their numbers: no rank keeps the fibers of the whole muscle.
    const auto traced = std::make_shared<const fibers::LaplaceFiberCatalog>(laplace, fiber_parameters.box.type,
                                                                            MPI_COMM_WORLD);
    file.check(traced->n_fibers() > 0, "Fibers/Laplace/Number of fibers", "gave no fiber of positive length");
    fiber_parameters.remade_catalog = traced;
    laplace_coverage             = laplace->coverage();
    laplace_fibers               = laplace;
    geometry.fiber_directions    = [laplace](const std::vector<dealii::Point<3>> &X) { return laplace->directions(X); };
  }

  MuscleStudy::Prepared MuscleStudy::prepare(const double stretch, const RunContext &context,
                                             dealii::TimerOutput *timer) const
  {
    Prepared p;
    // The passive prestretch: no simulated time, the cells stay at rest.
    auto       g      = geometry;
    // Box fibers are made where they are needed, by their numbers; no
    // rank holds them all.
    const auto catalog = fiber_parameters.make_catalog(context.comm);
    if (!fiber_output_list.empty() && fiber_output_list.back() >= catalog->n_fibers())
      throw InputError(context.parameter_file->where("Muscle/Fiber output list") + "entry 'Muscle/Fiber output list': fiber " +
                       std::to_string(fiber_output_list.back()) + " does not exist (the muscle has " +
                       std::to_string(catalog->n_fibers()) + " fibers, numbered from 0)");
    const auto direction_bytes = std::make_shared<std::size_t>(0);
    if (direction_from_fibers)
      g.fiber_direction = coupling::nearest_fiber_direction(catalog, direction_bytes);
    if (node_partition_work > 0 && dealii::Utilities::MPI::n_mpi_processes(context.comm) > 1)
      g.extra_cell_work = coupling::fiber_node_work(catalog, node_partition_work);
    // A rank knows the fibers near its cells alone: within 6 spacings of
    // them (a0's tiles are 4 wide, the first margin of their search 1), a
    // wider margin where a search went beyond it.
    g.localize_fibers = [catalog, comm = context.comm](const dealii::Triangulation<3> &mesh, const unsigned attempt) {
      catalog->localize(fibers::owned_region(mesh, std::ldexp(6 * catalog->spacing(), int(attempt))), {}, comm);
    };
    g.fibers_beyond = [catalog]() { return catalog->beyond_regions(); };
    {
      // The mesh, its partition and a0(X) at every quadrature point.
      const auto timing = timer_section(timer, "set up the 3D solver");
      p.solver          = std::make_unique<mechanics::QuasiStaticSolver>(*material, g, context.comm);
    }
    p.L0     = p.solver->specimen_length();
    const int steps = std::max(1, int(std::ceil(std::fabs(stretch - 1) / max_increment - 1e-9)));
    for (int k = 1; k <= steps; ++k)
      p.solver->solve_stretch_with_retry(1 + (stretch - 1) * k / steps, max_step_halvings);
    p.passive = 0.1 * p.solver->nominal_stress(); // kPa -> N/cm^2
    // Both fiber types with the program's own normalization of gamma.
    p.type_2 = std::make_unique<cell::CellModel>(model);
    p.type_1 = std::make_unique<cell::CellModel>(model_type_1);
    for (cell::CellModel *m : {p.type_2.get(), p.type_1.get()})
      cell::apply_calibration(*m, cell::calibrate_active_stress(*m, fiber_parameters.monodomain.scheme,
                                                                fiber_parameters.monodomain.dt_0d,
                                                                calibration_frequency, calibration_time,
                                                                stimulus.amplitude(), stimulus.duration(),
                                                                max_step_halvings, context.log));
    p.solver->set_timer(timer);
    coupling::CoupledMuscle::Parameters cp;
    cp.dt_3d_ms         = dt_3d;
    cp.n_nearest_fibers = n_nearest;
    cp.max_step_halvings = max_step_halvings;
    cp.clip_negative_gamma = clip_negative_gamma;
    cp.extrapolate_body    = extrapolate_body;
    cp.fiber_distribution  = fiber_distribution;
    cp.fiber_output_stride = fiber_output_stride;
    cp.fiber_output_list   = fiber_output_list;
    cp.diffusion_on_reference = diffusion_on_reference;
    cp.cell_velocity_factor   = cell_velocity_factor;
    cp.gauss_point_mean       = gauss_point_mean;
    cp.setup_direction_bytes  = *direction_bytes;
    {
      // The fiber solvers, the homogenization rows and the exchange plan.
      const auto timing = timer_section(timer, "set up fibers and coupling");
      p.muscle = std::make_unique<coupling::CoupledMuscle>(*p.solver, catalog, *p.type_2, *p.type_1, fiber_parameters,
                                                           stimulus, cp, context.comm);
    }
    p.muscle->set_timer(timer);
    if (gauss_point_mean)
      {
        // Points that no fiber node reaches get no active stress.
        const std::size_t empty = p.muscle->points_without_fiber_nodes();
        const std::size_t all   = dealii::Utilities::MPI::sum(p.solver->quadrature_points().size(), context.comm);
        const std::size_t lost  = p.muscle->fiber_nodes_outside_cells();
        if (context.log)
          {
            *context.log << "Gauss point mean: " << empty << " of " << all
                         << " quadrature points have no fiber node (gamma = 0 there)\n";
            if (lost > 0)
              *context.log << "Warning: " << lost
                           << " fiber nodes lie in no 3D cell; their gamma reaches no quadrature point\n";
          }
      }
    p.muscle->initialize();
    return p;
  }

  void MuscleStudy::run(const RunContext &context)
  {
    if (force_velocity)
      {
        run_force_velocity(context);
        return;
      }
    std::vector<Result> results;
    // A force-length sequence with checkpoints: the results of the
    // stretches done so far go into a checkpoint after each one; a restart
    // takes them from there and goes on with the next stretch.
    if (sequence_checkpoints())
      {
        install_termination_handler();
        if (context.restart && has_checkpoint(context.output->path()))
          {
            const auto manifest = read_checkpoint(context.output->path(), context.comm).manifest;
            for (const auto &[passive, peak] : parse_exact_pairs(manifest.at("stretch_results")))
              {
                Result r;
                r.passive = passive;
                r.peak    = peak;
                results.push_back(r);
              }
            if (manifest.count("stretch_end_times"))
              {
                const auto ends = parse_exact_numbers(manifest.at("stretch_end_times"));
                for (std::size_t i = 0; i < results.size() && i < ends.size(); ++i)
                  results[i].end_time = ends[i];
              }
            if (context.log)
              *context.log << "  restarted with " << results.size() << " of " << stretches.size()
                           << " stretches done" << std::endl;
          }
      }
    for (std::size_t s = results.size(); s < stretches.size(); ++s)
      {
        if (context.log && stretches.size() > 1)
          *context.log << "  stretch " << stretches[s] << std::endl;
        Result r;
        if (stretches.size() == 1)
          {
            run_one(stretches[s], true, context, r);
            results.push_back(r);
            continue;
          }
        // A force-length relation keeps what each stretch measured: one
        // whose time course fails keeps its passive stress (the prestretch
        // was done) and reports the peak as null, with the time it reached.
        try
          {
            run_one(stretches[s], s + 1 == stretches.size(), context, r);
          }
        catch (const Interrupted &)
          {
            throw;
          }
        catch (const RunError &e)
          {
            if (context.log)
              *context.log << "  stretch " << stretches[s] << " failed: " << e.what() << std::endl;
            r.peak = std::nan("");
          }
        results.push_back(r);
        if (sequence_checkpoints())
          {
            Checkpoint                             c;
            std::vector<std::pair<double, double>> done;
            std::vector<double>                    ends;
            for (const auto &r : results)
              {
                done.emplace_back(r.passive, r.peak);
                ends.push_back(r.end_time);
              }
            c.step                          = results.size();
            c.manifest["stretch_results"]   = exact_pairs(done);
            c.manifest["stretch_end_times"] = exact_numbers(ends);
            write_checkpoint(context.output->path(), c, context.comm);
            if (termination_requested(context.comm))
              throw Interrupted("stopped by a signal after " + std::to_string(results.size()) + " of " +
                                std::to_string(stretches.size()) +
                                " stretches; go on with --restart from the checkpoint of the stretches done");
          }
      }
    if (laplace_fibers)
      write_laplace_fibers(context);
    if (!context.is_root())
      return;
    fiber_parameters.write_motor_units(context.output->path(), context.log);
    if (has_tendons() && stretches.size() == 1)
      write_tendon_force(context.output->file("timeseries.csv"), results.front().end_area,
                         context.output->file("tendon_force.csv"), context.log);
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
        // Discharges of a motor-neuron pool are no twitch: no rise time.
        if (fiber_parameters.pool.n_units == 0)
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
        out.add("step_halvings", double(r.step_halvings));
        add_parallel_summary(out, r.parallel);
        if (gauss_point_mean) // the points whose gamma stays 0
          out.add("quadrature_points_without_fiber_nodes", double(r.parallel.points_without_fiber_nodes));
        fiber_parameters.add_motor_unit_summary(out);
        if (laplace_fibers)
          {
            if (fiber_parameters.pool.n_units == 0)
              out.add("fiber_count", double(fiber_parameters.n_fibers()));
            out.add("laplace_section_area_cm2", laplace_coverage.area);
            out.add("laplace_covering_radius_over_spacing", laplace_coverage.covering_radius / laplace_coverage.mean_spacing);
            out.add("laplace_section_area_variation", laplace_coverage.area_variation);
          }
        if (has_tendons())
          out.add("peak_tendon_force_N", r.peak * r.end_area);
        return;
      }
    std::vector<double> passive, total, active, reached;
    io::TimeseriesWriter csv(context.output->file("force_length.csv"),
                             {"stretch", "passive_nominal_stress_N_per_cm2", "total_nominal_stress_N_per_cm2",
                              "active_nominal_stress_N_per_cm2"});
    for (std::size_t s = 0; s < results.size(); ++s)
      {
        passive.push_back(results[s].passive);
        total.push_back(results[s].peak);
        active.push_back(results[s].peak - results[s].passive);
        reached.push_back(results[s].end_time);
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
    // The simulated time each stretch reached (End time, or that of the
    // last good state of a time course that failed; null: the prestretch
    // failed, and the passive stress is null too).
    out.add("end_time_ms", reached);
    // The costs of the last stretch run.
    add_parallel_summary(out, results.back().parallel);
  }

  MuscleStudy::ParallelCosts MuscleStudy::parallel_costs(const Prepared &p)
  {
    ParallelCosts c;
    c.max_rank_fiber_bytes             = p.muscle->max_rank_fiber_bytes();
    c.max_rank_exchange_bytes_per_step = p.muscle->max_rank_exchange_bytes_per_step();
    c.max_rank_fibers                  = p.muscle->max_rank_fibers();
    c.max_rank_setup_fiber_bytes       = p.muscle->max_rank_setup_fiber_bytes();
    c.n_dofs                           = p.solver->n_dofs();
    c.points_without_fiber_nodes       = p.muscle->points_without_fiber_nodes();
    const unsigned solves              = p.solver->n_linear_solves();
    c.linear_iterations_per_solve      = solves > 0 ? double(p.solver->n_linear_iterations()) / solves : 0.0;
    return c;
  }

  void MuscleStudy::add_parallel_summary(io::SummaryWriter &out, const ParallelCosts &c)
  {
    out.add("dofs_3d", double(c.n_dofs));
    out.add("linear_iterations_per_solve", c.linear_iterations_per_solve);
    // These depend on the rank count by definition: the regression tests
    // compare them only where a reference of their own rank count has them.
    out.add("max_rank_fibers", double(c.max_rank_fibers));
    out.add("max_rank_fiber_bytes", c.max_rank_fiber_bytes);
    out.add("max_rank_exchange_bytes_per_step", c.max_rank_exchange_bytes_per_step);
    out.add("max_rank_setup_fiber_bytes", c.max_rank_setup_fiber_bytes);
  }

  MYOCEM_REGISTER_STUDY(MuscleStudy, "muscle",
                        "The chemo-electro-mechanical muscle: half-sarcomere models on fibers embedded in "
                        "the 3D body, staggered coupling; prestretch, then a stimulus with fixed or moving "
                        "ends (twitches, tetani, force-length, shortening).")
} // namespace myocem::studies
