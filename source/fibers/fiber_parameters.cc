#include <myocem/base/input_error.h>
#include <myocem/base/parameter_file.h>
#include <myocem/fibers/fiber_parameters.h>
#include <myocem/fibers/motor_unit_catalog.h>
#include <myocem/io/summary_writer.h>

#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <sstream>

namespace myocem::fibers
{
  void FiberParameters::declare_parameters(dealii::ParameterHandler &prm, const bool with_box_extent)
  {
    prm.enter_subsection("Fibers");
    prm.declare_entry("Geometry", "box", dealii::Patterns::Selection("box|file|laplace"),
                      "box: fibers generated for the box; file: read from `Fiber file`; laplace (the muscle "
                      "study): traced through a Laplace potential from the origin to the insertion of the "
                      "body of subsection Geometry (subsection Laplace, doc/real_muscle.md), the tissue's "
                      "fiber direction from the same potential.");
    prm.declare_entry("Fiber file", "", dealii::Patterns::FileName(),
                      "Fibers in myocem's text format (doc/fibers.md), relative to the .prm file.");
    prm.declare_entry("Fiber type", "2", dealii::Patterns::Integer(1, 2),
                      "Type of the generated fibers: 1 (slow twitch) or 2 (fast twitch).");
    prm.declare_entry("Motor unit discharge times file", "", dealii::Patterns::FileName(),
                      "Text file of `motor_unit time_ms` lines: the fibers of a motor unit are "
                      "stimulated at its discharge times (pulses of subsection Stimulus); empty: every "
                      "fiber follows the protocol of subsection Stimulus.");
    prm.declare_entry("Resting sarcomere length", "2.0", dealii::Patterns::Double(0),
                      "l_S0 in um: the sarcomere length is lambda l_S0.");
    if (with_box_extent)
      {
        prm.declare_entry("Length", "12", dealii::Patterns::Double(0), "Length of the box along the fibers, cm.");
        prm.declare_entry("Width", "2", dealii::Patterns::Double(0), "Extent across the fibers (y), cm.");
        prm.declare_entry("Height", "2", dealii::Patterns::Double(0), "Extent across the fibers (z), cm.");
      }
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
    prm.declare_entry("Probe positions", "0.6667, 0.8333", dealii::Patterns::List(dealii::Patterns::Double(0, 1)),
                      "Two positions along the fibers (fractions of their length) whose activation "
                      "times give the conduction velocity; away from the junction and the ends.");
    MotorNeuronPool::declare_parameters(prm);
    prm.enter_subsection("Laplace");
    prm.declare_entry("Number of fibers", "100", dealii::Patterns::Integer(1, 100000),
                      "Fibers seeded evenly over the mid cross-section (phi = 1/2) of the muscle volumes.");
    prm.declare_entry("Origin surface tag", "0", dealii::Patterns::Integer(0, 254),
                      "Physical surface (boundary id) where phi = 0: the origin.");
    prm.declare_entry("Insertion surface tag", "1", dealii::Patterns::Integer(0, 254),
                      "Physical surface (boundary id) where phi = 1: the insertion.");
    prm.declare_entry("Muscle volume tags", "", dealii::Patterns::List(dealii::Patterns::Integer(0, 254)),
                      "Physical volumes (material ids) that hold fibers; fibers end where they leave them "
                      "(at a tendon or the surface). Empty: every volume.");
    prm.declare_entry("Element degree", "2", dealii::Patterns::Integer(1, 4), "Of the continuous elements for phi.");
    prm.declare_entry("Refinements", "0", dealii::Patterns::Integer(0, 3),
                      "Global refinements of the body's mesh for phi (a mesh of its own, spread over the ranks like the 3D mesh).");
    prm.declare_entry("Junction band", "0.1", dealii::Patterns::Double(0, 1),
                      "Width in phi of the band around phi = 1/2 in which the junctions lie (uniformly, from the seed).");
    prm.declare_entry("Seed", "1", dealii::Patterns::Integer(0), "Of the junction positions.");
    prm.declare_entry("Section point", "auto", dealii::Patterns::Anything(),
                      "auto, or x, y, z (cm): a point of the muscle volumes on the cross-section that the seeds "
                      "cover (with `Section normal`); auto: the middle of the band 0.45 < phi < 0.55.");
    prm.declare_entry("Section normal", "auto", dealii::Patterns::Anything(),
                      "auto, or the normal of the seeds' cross-section (three numbers); auto: the mean gradient "
                      "of phi in the band 0.45 < phi < 0.55.");
    prm.declare_entry("Lloyd iterations", "50", dealii::Patterns::Integer(0, 1000),
                      "Of the seeds on the cross-section (0: the initial spread along a space-filling curve).");
    prm.leave_subsection();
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
    prm.declare_entry("0D step control", "adaptive", dealii::Patterns::Selection("fixed|adaptive"),
                      "adaptive: nodes whose cells are active step by the 0D time step, the others by their "
                      "own, longer steps under local error control (the embedded estimate of the semi "
                      "implicit scheme, which it needs: other schemes need fixed); see doc/performance.md. "
                      "fixed: every node steps by the 0D time step, the scheme of versions before the "
                      "adaptive one, for comparison.");
    prm.declare_entry("0D tolerance", "1e-4", dealii::Patterns::Double(0),
                      "adaptive: the relative local error allowed per cell step, against the state's size "
                      "plus its scale in a twitch of the model. 1e-4 keeps the fig10 twitches within 0.5 % of "
                      "the converged reference at splitting 5e-3 ms (doc/performance.md).");
    prm.declare_entry("0D largest step", "1", dealii::Patterns::Double(0),
                      "adaptive: the longest step of a quiet node, ms (rounded down to a power-of-two "
                      "multiple of the 0D part of the splitting step).");
    prm.declare_entry("0D guard", "0.5", dealii::Patterns::Double(0),
                      "adaptive: a change of Vm by diffusion (mV) that makes a quiet node step finely at "
                      "once: an arriving wavefront.");
    prm.declare_entry("Activation threshold", "-20", dealii::Patterns::Double(),
                      "Vm that marks activation, mV (below the peak of the type I action potential, about 0 mV in a fiber).");
    prm.leave_subsection();
  }

  namespace
  {
    std::map<unsigned, std::vector<double>> read_discharge_times(const std::string &path)
    {
      std::map<unsigned, std::vector<double>> times;
      std::ifstream                           in(path);
      std::string                             line;
      unsigned                                number = 0;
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
          times[unit].push_back(time);
        }
      return times;
    }
  } // namespace

  void FiberParameters::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file,
                                         const bool with_box_extent)
  {
    prm.enter_subsection("Fibers");
    box.type                    = prm.get_integer("Fiber type");
    resting_sarcomere_length_um = prm.get_double("Resting sarcomere length");
    remade_catalog.reset();
    from_laplace = prm.get("Geometry") == "laplace";
    prm.enter_subsection("Laplace");
    laplace.n_fibers      = prm.get_integer("Number of fibers");
    laplace.origin        = prm.get_integer("Origin surface tag");
    laplace.insertion     = prm.get_integer("Insertion surface tag");
    laplace.muscle_volumes.clear();
    for (const auto &t : dealii::Utilities::split_string_list(prm.get("Muscle volume tags")))
      laplace.muscle_volumes.insert(std::stoi(t));
    laplace.degree           = prm.get_integer("Element degree");
    laplace.refinements      = prm.get_integer("Refinements");
    laplace.junction_band    = prm.get_double("Junction band");
    laplace.seed             = prm.get_integer("Seed");
    laplace.lloyd_iterations = prm.get_integer("Lloyd iterations");
    {
      const auto three = [&](const std::string &entry, const std::string &value) {
        const auto parts = dealii::Utilities::split_string_list(value);
        std::array<double, 3> x{};
        bool ok = parts.size() == 3;
        for (unsigned d = 0; ok && d < 3; ++d)
          try
            {
              std::size_t used = 0;
              x[d]             = std::stod(parts[d], &used);
              ok               = used == parts[d].size() && std::isfinite(x[d]);
            }
          catch (const std::exception &)
            {
              ok = false;
            }
        file.check(ok, entry, "must be auto or three numbers x, y, z");
        return x;
      };
      const std::string point = prm.get("Section point"), normal = prm.get("Section normal");
      file.check((point == "auto") == (normal == "auto"), "Fibers/Laplace/Section normal",
                 "must be given together with `Section point` (or both auto)");
      if (point != "auto")
        {
          const auto X = three("Fibers/Laplace/Section point", point);
          const auto n = three("Fibers/Laplace/Section normal", normal);
          file.check(n[0] != 0 || n[1] != 0 || n[2] != 0, "Fibers/Laplace/Section normal", "must not be zero");
          laplace.section_point  = dealii::Point<3>(X[0], X[1], X[2]);
          laplace.section_normal = dealii::Tensor<1, 3>({n[0], n[1], n[2]});
        }
    }
    prm.leave_subsection();
    file.check(laplace.origin != laplace.insertion, "Fibers/Laplace/Insertion surface tag",
               "must differ from the origin surface tag");
    if (prm.get("Geometry") == "file")
      {
        const std::string entry = "Fibers/Fiber file";
        const std::string path  = file.resolve_path(prm.get("Fiber file"));
        if (prm.get("Fiber file").empty())
          throw InputError(file.where(entry) + "entry '" + entry + "': Geometry = file needs a fiber file");
        file.require_readable(entry, path);
        remade_catalog = std::make_shared<const FileFiberCatalog>(path, MPI_COMM_WORLD); // read in shares by the ranks
      }
    discharge_times.clear();
    if (!prm.get("Motor unit discharge times file").empty())
      {
        const std::string entry = "Fibers/Motor unit discharge times file";
        const std::string path  = file.resolve_path(prm.get("Motor unit discharge times file"));
        file.require_readable(entry, path);
        discharge_times = read_discharge_times(path);
      }
    if (with_box_extent)
      {
        box.length = prm.get_double("Length");
        box.width  = prm.get_double("Width");
        box.height = prm.get_double("Height");
      }
    box.n_y                   = prm.get_integer("Fibers in y");
    box.n_z                   = prm.get_integer("Fibers in z");
    box.ds                    = prm.get_double("Node spacing");
    laplace.ds                = box.ds;
    box.n_compartments        = prm.get_integer("Compartments");
    box.nmj_fraction          = prm.get_double("Junction position");
    monodomain.stimulus_width = prm.get_double("Stimulus width");
    pool                      = MotorNeuronPool::parse_parameters(prm, file, "Fibers/Motor neuron pool/");
    file.check(pool.n_units == 0 || discharge_times.empty(), "Fibers/Motor neuron pool/Number of motor units",
               "must be 0 when a `Motor unit discharge times file` is given: the pool makes the discharges");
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
    monodomain.splitting            = prm.get("Splitting") == "strang" ? MonodomainSolver::Splitting::strang
                                                                      : MonodomainSolver::Splitting::godunov;
    monodomain.dt_splitting         = prm.get_double("Splitting time step");
    monodomain.dt_0d                = prm.get_double("0D time step");
    monodomain.dt_1d                = prm.get_double("1D time step");
    monodomain.scheme               = cell::TimeIntegrator::parse_scheme(prm.get("Scheme"));
    monodomain.activation_threshold = prm.get_double("Activation threshold");
    monodomain.step_control         = prm.get("0D step control") == "adaptive" ? MonodomainSolver::StepControl::adaptive
                                                                               : MonodomainSolver::StepControl::fixed;
    monodomain.multirate.tolerance  = prm.get_double("0D tolerance");
    monodomain.multirate.max_step   = prm.get_double("0D largest step");
    monodomain.multirate.guard      = prm.get_double("0D guard");
    prm.leave_subsection();
    if (monodomain.step_control == MonodomainSolver::StepControl::adaptive)
      {
        file.check(monodomain.scheme == cell::TimeIntegrator::Scheme::semi_implicit, "Monodomain/Scheme",
                   "needs Monodomain/0D step control = fixed: adaptive (the default) needs Scheme = semi "
                   "implicit (its embedded error estimate)");
        file.check(monodomain.multirate.tolerance > 0, "Monodomain/0D tolerance", "must be > 0");
        file.check(monodomain.multirate.max_step > 0, "Monodomain/0D largest step", "must be > 0");
        file.check(monodomain.multirate.guard > 0, "Monodomain/0D guard", "must be > 0");
      }
    try
      {
        MonodomainSolver::check_time_steps(monodomain);
      }
    catch (const InputError &e)
      {
        throw InputError(file.where("Monodomain/0D time step") + "subsection 'Monodomain': " + e.what());
      }
    file.check(probes.size() == 2 && probes[0] != probes[1], "Fibers/Probe positions", "needs two different positions");
  }

  void FiberParameters::check_box(const ParameterFile &file) const
  {
    const double piece = box.length / box.n_compartments;
    file.check(remade_catalog || (box.ds > 0 && box.ds <= 0.5 * piece), "Fibers/Node spacing",
               "must be > 0 and give at least two elements per compartment fiber");
  }

  void FiberParameters::configure_stimulus(MonodomainSolver &solver, const cell::Stimulus &stimulus) const
  {
    solver.set_stimulus(stimulus);
    if (!stimulated_compartments.empty())
      solver.set_firing([this](const Fiber &f) {
        return std::find(stimulated_compartments.begin(), stimulated_compartments.end(), f.compartment) !=
               stimulated_compartments.end();
      });
    if (!discharge_times.empty() || pool.n_units > 0)
      for (std::size_t f = 0; f < solver.n_fibers(); ++f)
        {
          const auto it = discharge_times.find(solver.fiber(f).motor_unit);
          solver.set_fiber_stimulus(f, cell::Stimulus::from_times(stimulus.amplitude(), stimulus.duration(),
                                                                 it == discharge_times.end() ? std::vector<double>()
                                                                                             : it->second));
        }
  }

  std::shared_ptr<const FiberCatalog> FiberParameters::make_catalog(const MPI_Comm comm) const
  {
    std::shared_ptr<const FiberCatalog> geometry;
    if (remade_catalog)
      geometry = remade_catalog;
    else
      geometry = std::make_shared<const BoxFiberCatalog>(box);
    if (pool.n_units == 0)
      return geometry;
    return std::make_shared<const MotorUnitFiberCatalog>(geometry, MotorNeuronPool(pool), comm);
  }

  std::size_t FiberParameters::n_fibers() const
  {
    if (remade_catalog)
      return remade_catalog->n_fibers();
    return std::size_t(box.n_y) * box.n_z * box.n_compartments;
  }

  void FiberParameters::prepare_motor_units(const double end_time, const ParameterFile &file)
  {
    if (pool.n_units == 0)
      return;
    file.check(pool.n_units <= n_fibers(), "Fibers/Motor neuron pool/Number of motor units",
               "is larger than the fiber count (" + std::to_string(n_fibers()) + "): every unit needs a fiber");
    pool_end_time   = end_time;
    discharge_times = MotorNeuronPool(pool).discharge_times(end_time);
  }

  void FiberParameters::add_motor_unit_summary(io::SummaryWriter &summary) const
  {
    if (pool.n_units == 0)
      return;
    summary.add("fiber_count", static_cast<double>(n_fibers()));
    summary.add("motor_unit_count", static_cast<double>(pool.n_units));
    summary.add("recruited_motor_units", static_cast<double>(discharge_times.size()));
  }

  void FiberParameters::write_motor_units(const std::string &directory, std::ostream *log) const
  {
    if (pool.n_units > 0)
      MotorNeuronPool::write_outputs(MotorNeuronPool(pool), n_fibers(), discharge_times, pool_end_time, directory,
                                     log);
  }

  std::pair<std::size_t, std::size_t> FiberParameters::probe_nodes(const Fiber &fiber) const
  {
    const auto s       = fiber.arc_lengths();
    const auto node_at = [&](const double fraction) {
      const double at   = fraction * s.back();
      std::size_t  best = 0;
      for (std::size_t i = 0; i < s.size(); ++i)
        if (std::fabs(s[i] - at) < std::fabs(s[best] - at))
          best = i;
      return best;
    };
    return {node_at(probes[0]), node_at(probes[1])};
  }

  std::vector<unsigned> fiber_owners_in_blocks(const std::size_t n_fibers, const unsigned n_ranks)
  {
    std::vector<unsigned> owner(n_fibers);
    for (unsigned r = 0; r < n_ranks; ++r)
      for (std::size_t f = n_fibers * r / n_ranks; f < n_fibers * (r + 1) / n_ranks; ++f)
        owner[f] = r;
    return owner;
  }

  std::vector<FiberGroup> make_fiber_groups(const FiberCatalog &catalog, const std::vector<std::size_t> &owned,
                                            const cell::CellModel &type_2_model, const cell::CellModel &type_1_model,
                                            const FiberParameters &parameters, const cell::Stimulus &stimulus)
  {
    std::vector<Fiber> mine;
    for (const auto f : owned)
      mine.push_back(catalog.fiber(f));
    std::vector<FiberGroup> groups;
    for (unsigned type : {1u, 2u})
      {
        FiberGroup         g{type == 1 ? &type_1_model : &type_2_model, {}, nullptr};
        std::vector<Fiber> of_type;
        for (std::size_t i = 0; i < owned.size(); ++i)
          if (mine[i].type == type)
            {
              g.global.push_back(owned[i]);
              of_type.push_back(std::move(mine[i]));
            }
        if (of_type.empty())
          continue;
        g.solver = std::make_unique<MonodomainSolver>(*g.model, of_type, parameters.monodomain);
        parameters.configure_stimulus(*g.solver, stimulus);
        groups.push_back(std::move(g));
      }
    return groups;
  }
} // namespace myocem::fibers
