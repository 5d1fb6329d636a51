#include <myocem/base/checkpoint.h>
#include <myocem/base/input_error.h>
#include <myocem/base/memory_bytes.h>
#include <myocem/base/timer_section.h>
#include <myocem/coupling/coupled_muscle.h>
#include <myocem/coupling/fiber_ownership.h>
#include <myocem/coupling/gauss_point_mean.h>
#include <myocem/base/node_exchange.h>

#include <deal.II/base/mpi.h>
#include <deal.II/base/timer.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

namespace myocem::coupling
{
  namespace
  {
    dealii::Point<3> point(const fibers::Point &p) { return dealii::Point<3>(p[0], p[1], p[2]); }
  } // namespace

  CoupledMuscle::CoupledMuscle(mechanics::QuasiStaticSolver &s, const std::vector<fibers::Fiber> &all,
                               const cell::CellModel &type_2_model, const cell::CellModel &type_1_model,
                               const fibers::FiberParameters &fiber_parameters, const cell::Stimulus &stimulus,
                               const Parameters &p, const MPI_Comm c)
    : CoupledMuscle(s, std::make_shared<const fibers::ListFiberCatalog>(all), type_2_model, type_1_model,
                    fiber_parameters, stimulus, p, c)
  {}

  CoupledMuscle::CoupledMuscle(mechanics::QuasiStaticSolver &s, std::shared_ptr<const fibers::FiberCatalog> catalog,
                               const cell::CellModel &type_2_model, const cell::CellModel &type_1_model,
                               const fibers::FiberParameters &fiber_parameters, const cell::Stimulus &stimulus,
                               const Parameters &p, const MPI_Comm c)
    : solver(s)
    , l_s0(fiber_parameters.resting_sarcomere_length_um)
    , parameters(p)
    , comm(c)
    , splitting_step(fiber_parameters.monodomain.dt_splitting)
  {
    for (const auto *m : {&type_2_model, &type_1_model})
      for (const char *needed : {"gamma"})
        m->output_index(needed); // InputError naming the model if it has no active stress
    // Who owns which fiber: known to the owners and to a directory spread
    // over the ranks, not to every rank. A catalog that does not keep every
    // fiber on every rank first brings each rank those near its cells.
    const auto &mesh = solver.get_triangulation();
    catalog->localize(fibers::owned_region(mesh, 0), {}, comm);
    const FiberOwnership ownership(*catalog, parameters.fiber_distribution, mesh, comm);
    // The rows from the fibers near this rank's quadrature points alone:
    // those within the cubes of the nearest-fiber search and their margins
    // (or the cells' boxes), and the fibers it owns. Where a search went
    // beyond them (sparse fibers), again with twice the margin.
    for (double margin = 6 * catalog->spacing();; margin *= 2)
      {
        catalog->localize(fibers::owned_region(mesh, margin), ownership.owned(), comm);
        homogenization = parameters.gauss_point_mean ?
                           gauss_point_mean(*catalog, solver) :
                           FiberToTissue::from_nearby_pieces(*catalog, solver.quadrature_points(),
                                                             parameters.n_nearest_fibers);
        if (!dealii::Utilities::MPI::logical_or(catalog->beyond_regions(), comm))
          break;
      }
    groups = fibers::make_fiber_groups(*catalog, ownership.owned(), type_2_model, type_1_model, fiber_parameters,
                                       stimulus);
    total_nodes = catalog->n_nodes();

    // This rank's fiber nodes are its material points, fiber after fiber.
    std::vector<dealii::Point<3>> reference;
    for (auto &g : groups)
      for (std::size_t f = 0; f < g.solver->n_fibers(); ++f)
        {
          const auto &fiber = g.solver->fiber(f);
          LocalFiber  lf{&g, f, reference.size(), catalog->first_node(g.global[f]), {}, {}, {}, {}, 0, 0};
          const std::size_t n = fiber.nodes.size();
          for (std::size_t i = 0; i < n; ++i)
            {
              // Tangent by central differences (one-sided at the ends).
              const auto d = point(fiber.nodes[std::min(i + 1, n - 1)]) - point(fiber.nodes[i > 0 ? i - 1 : 0]);
              lf.a0.push_back(d / d.norm());
              reference.push_back(point(fiber.nodes[i]));
            }
          lf.lambda.assign(n, 1.0);
          lf.increment.assign(n, 0.0);
          lf.x.assign(n, dealii::Point<3>());
          std::tie(lf.probe_a, lf.probe_b) = fiber_parameters.probe_nodes(fiber);
          // A junction between the probes (a fiber traced through a curved
          // body may have it there) sends the action potential to both at
          // once: such a fiber measures no conduction velocity.
          {
            const auto   s  = fiber.arc_lengths();
            const double lo = std::min(s[lf.probe_a], s[lf.probe_b]), hi = std::max(s[lf.probe_a], s[lf.probe_b]);
            lf.probes_beyond_junction = fiber.nmj < lo || fiber.nmj > hi;
          }
          local.push_back(lf);
        }
    points = std::make_unique<mechanics::MaterialPoints>(solver, reference);
    // The nodes these points need come from their owners.
    std::map<std::size_t, std::size_t> local_first; // global first node of a local fiber -> its first material point
    for (const auto &lf : local)
      local_first[lf.global_first] = lf.first;
    std::vector<std::size_t> needed_fibers;
    for (const auto node : homogenization->needed_nodes())
      if (needed_fibers.empty() || needed_fibers.back() != catalog->fiber_of_node(node))
        needed_fibers.push_back(catalog->fiber_of_node(node)); // ascending: the nodes are
    const auto owners = ownership.owners_of(needed_fibers);
    setup_fiber_bytes = catalog->memory_consumption() + ownership.memory_consumption() +
                        homogenization->setup_geometry_bytes() + parameters.setup_direction_bytes;
    exchange          = std::make_unique<NodeExchange>(
      homogenization->needed_nodes(), [&](const std::size_t node) { return owners.at(catalog->fiber_of_node(node)); },
      [&](const std::size_t node) {
        const std::size_t first = catalog->first_node(catalog->fiber_of_node(node));
        return local_first.at(first) + (node - first);
      },
      comm);
    for (auto *v : {&node_gamma, &node_slope, &node_increment})
      v->assign(reference.size(), 0.0);
    for (auto *v : {&needed_gamma, &needed_slope, &needed_increment})
      v->assign(exchange->n_needed(), 0.0);
    for (auto *v : {&q_gamma, &q_slope, &q_increment})
      v->assign(homogenization->n_points(), 0.0);
  }

  void CoupledMuscle::initialize()
  {
    transfer_kinematics(0);
    for (auto &lf : local)
      std::fill(lf.increment.begin(), lf.increment.end(), 0.0);
    q_lambda                 = solver.fiber_stretch_at_points();
    last_residual            = 0;
    current_end_displacement = solver.end_displacement();
    dt_last                  = 0;
    previous_body.clear();
  }

  void CoupledMuscle::transfer_kinematics(const double dt)
  {
    const auto timing     = timer_section(timer, "transfer kinematics");
    const auto kinematics = points->evaluate();
    double     residual   = 0;
    for (auto &lf : local)
      {
        auto             &solver_1d = *lf.group->solver;
        cell::CellBatch  &cells     = solver_1d.cells(lf.index);
        const auto       &model     = *lf.group->model;
        const unsigned    length = model.input_index("sarcomere length"), velocity = model.input_index("sarcomere velocity");
        const unsigned    x1 = model.state_index("x1"), x2 = model.state_index("x2");
        const auto       &fiber     = solver_1d.fiber(lf.index);
        for (std::size_t i = 0; i < lf.lambda.size(); ++i)
          {
            const auto  &k         = kinematics[lf.first + i];
            const double lambda    = mechanics::fiber_stretch(k.F, lf.a0[i]);
            const double increment = lambda - lf.lambda[i];
            if (dt > 0)
              {
                // The cells moved their distortions by the predicted
                // increment; the actual one differs by this much.
                const double correction =
                  0.5 * parameters.cell_velocity_factor * (increment - lf.increment[i]) * l_s0; // um
                cells.state(x1, i) += correction;
                cells.state(x2, i) += correction;
                residual        = std::max(residual, std::fabs(increment - lf.increment[i]));
                lf.increment[i] = increment; // the prediction of the next step
              }
            cells.input(length, i)   = lambda * l_s0;                              // um
            cells.input(velocity, i) =
              dt > 0 ? parameters.cell_velocity_factor * lf.increment[i] / dt * l_s0 : 0.0; // um/ms
            lf.lambda[i]             = lambda;
            lf.x[i]                  = point(fiber.nodes[i]) + k.u;
          }
        // The action potential travels on the deformed fiber (unless the
        // paper-compatibility switch keeps the reference lengths it started with).
        std::vector<double> h(lf.x.size() - 1);
        for (std::size_t e = 0; e < h.size(); ++e)
          h[e] = lf.x[e + 1].distance(lf.x[e]);
        if (!parameters.diffusion_on_reference)
          solver_1d.set_element_lengths(lf.index, h);
        // The deformed distance between the probes once both have fired.
        const auto &ta = solver_1d.activation_times(lf.index);
        if (lf.probe_distance < 0 && !std::isnan(ta[lf.probe_a]) && !std::isnan(ta[lf.probe_b]))
          {
            double d = 0;
            for (std::size_t e = std::min(lf.probe_a, lf.probe_b); e < std::max(lf.probe_a, lf.probe_b); ++e)
              d += h[e];
            lf.probe_distance = d;
          }
      }
    last_residual = dealii::Utilities::MPI::max(residual, comm);
  }

  unsigned CoupledMuscle::single_step(const double t, const double dt, const double end_displacement)
  {
    if (fault_injection)
      fault_injection(t, dt);
    // The predicted increments of lambda_f are the last step's: scaled to
    // this step's size when it changes (a halved step).
    if (dt_last > 0 && dt != dt_last)
      for (auto &lf : local)
        for (auto &d : lf.increment)
          d *= dt / dt_last;
    {
      const auto timing = timer_section(timer, "fibers (0D + 1D)");
      // Every rank takes the same splitting steps (also one without fibers),
      // so that an observer's collective calls match.
      const double ds      = splitting_step;
      const long   n_steps = std::lround(dt / ds);
      for (long k = 0; k < n_steps; ++k)
        {
          for (auto &g : groups)
            g.solver->step(t + k * ds);
          const double t_k = t + (k + 1) * ds, samples = t_k / std::max(sample_interval, 1e-300);
          if (sample && std::fabs(samples - std::round(samples)) < 1e-6)
            {
              for (auto &g : groups)
                g.solver->synchronize(t_k);
              sample(t_k);
            }
        }
      for (auto &g : groups)
        g.solver->synchronize(t + n_steps * ds); // adaptive 0D steps: every cell at t + dt
    }
    {
      const auto timing = timer_section(timer, "homogenize gamma");
      std::fill(node_gamma.begin(), node_gamma.end(), 0.0);
      std::fill(node_slope.begin(), node_slope.end(), 0.0);
      std::fill(node_increment.begin(), node_increment.end(), 0.0);
      const double t_end = t + dt;
      for (const auto &lf : local)
        {
          auto          &s1d   = *lf.group->solver;
          auto          &cells = s1d.cells(lf.index);
          const auto    &model = *lf.group->model;
          const unsigned gamma = model.output_index("gamma"), length = model.input_index("sarcomere length");
          const unsigned x1 = model.state_index("x1"), x2 = model.state_index("x2");
          const std::size_t ld = cells.ld(), n = lf.lambda.size();
          s1d.outputs(lf.index, t_end, scratch);
          for (std::size_t i = 0; i < n; ++i)
            {
              node_gamma[lf.first + i]     = scratch[gamma * ld + i];
              node_increment[lf.first + i] = lf.increment[i];
            }
          // d gamma / d lambda within the step: x1, x2 and l_S moved by a
          // small stretch, gamma evaluated, the states put back.
          const double dl = perturbation * l_s0;
          for (std::size_t i = 0; i < n; ++i)
            {
              cells.state(x1, i) += 0.5 * dl;
              cells.state(x2, i) += 0.5 * dl;
              cells.input(length, i) += dl;
            }
          s1d.outputs(lf.index, t_end, scratch);
          for (std::size_t i = 0; i < n; ++i)
            {
              cells.state(x1, i) -= 0.5 * dl;
              cells.state(x2, i) -= 0.5 * dl;
              cells.input(length, i) -= dl;
              node_slope[lf.first + i] = (scratch[gamma * ld + i] - node_gamma[lf.first + i]) / perturbation;
              if (parameters.clip_negative_gamma && node_gamma[lf.first + i] < 0)
                node_gamma[lf.first + i] = node_slope[lf.first + i] = 0;
            }
        }
      check_finite(t_end);
      // The nodes near this rank's quadrature points, from their owners.
      exchange->exchange({&node_gamma, &node_slope, &node_increment}, {&needed_gamma, &needed_slope, &needed_increment});
      homogenization->apply(needed_gamma, q_gamma);
      homogenization->apply(needed_slope, q_slope);
      homogenization->apply(needed_increment, q_increment);
      for (std::size_t q = 0; q < q_increment.size(); ++q)
        q_increment[q] += q_lambda[q]; // the predicted lambda_f at the end of the step
      solver.set_active_stress_at_points(q_gamma, q_slope, q_increment, parameters.clip_negative_gamma);
    }
    // With extrapolation: the body at t, the previous solution of the next
    // step's predictor.
    std::optional<dealii::TrilinosWrappers::MPI::Vector> body_at_t;
    if (parameters.extrapolate_body)
      body_at_t.emplace(solver.owned_solution());
    const bool extrapolated = body_at_t && previous_body.size() > 0 && dt_last > 0;
    if (extrapolated)
      solver.extrapolate(previous_body, dt / dt_last);
    const unsigned iterations = solver.solve_end_displacement(end_displacement, nullptr, !extrapolated);
    if (body_at_t)
      previous_body.swap(*body_at_t);
    transfer_kinematics(dt);
    q_lambda                 = solver.fiber_stretch_at_points();
    dt_last                  = dt;
    current_end_displacement = end_displacement;
    return iterations;
  }

  unsigned CoupledMuscle::step(const double t, const double end_displacement, std::ostream *log)
  {
    // The last good state, also without halvings: a failed step leaves it
    // for the outputs written before the run stops (about 9 MB at the
    // fig10 size, copied in a few ms of a step of about 1 s).
    const State before = snapshot();
    try
      {
        return step_with_retry(t, parameters.dt_3d_ms, end_displacement, parameters.max_step_halvings, &before, log);
      }
    catch (const NumericalFailure &)
      {
        // The last good state stays, for the outputs written after the failure.
        restore_state(before);
        throw;
      }
  }

  unsigned CoupledMuscle::step_with_retry(const double t, const double dt, const double end_displacement,
                                          const unsigned depth_left, const State *backup, std::ostream *log)
  {
    const double u_start = current_end_displacement;
    try
      {
        return single_step(t, dt, end_displacement);
      }
    catch (const NumericalFailure &e)
      {
        const double half     = 0.5 * dt;
        bool         divisible = depth_left > 0;
        for (const auto &g : groups)
          {
            const double ds = g.solver->splitting_time_step();
            const long   n  = std::lround(half / ds);
            divisible       = divisible && n >= 1 && std::fabs(n * ds - half) <= 1e-9 * half;
          }
        if (!divisible)
          {
            std::ostringstream message;
            message << e.what();
            if (parameters.max_step_halvings > 0)
              message << " (in a step of " << dt << " ms after " << parameters.max_step_halvings - depth_left
                      << " halvings of the mechanics time step)";
            throw NumericalFailure(message.str());
          }
        restore_state(*backup);
        ++halvings;
        if (log)
          *log << "  the step from t = " << t << " ms failed (" << e.what() << "): two steps of " << half << " ms"
               << std::endl;
        // The end face moves linearly within the step.
        const double u_mid = 0.5 * (u_start + end_displacement);
        unsigned     iterations;
        {
          const State first_backup = depth_left > 1 ? snapshot() : State();
          iterations = step_with_retry(t, half, u_mid, depth_left - 1, &first_backup, log);
        }
        const State second_backup = depth_left > 1 ? snapshot() : State();
        return iterations + step_with_retry(t + half, half, end_displacement, depth_left - 1, &second_backup, log);
      }
  }

  std::pair<double, double> CoupledMuscle::fiber_seconds() const
  {
    double s0 = 0, s1 = 0;
    for (const auto &g : groups)
      {
        s0 += g.solver->seconds_0d();
        s1 += g.solver->seconds_1d();
      }
    return {dealii::Utilities::MPI::max(s0, comm), dealii::Utilities::MPI::max(s1, comm)};
  }

  double CoupledMuscle::max_rank_fiber_bytes() const
  {
    std::size_t bytes = sizeof(*this) + homogenization->memory_consumption() + exchange->memory_consumption();
    for (const auto &g : groups)
      bytes += bytes_of(g.global) + g.solver->memory_consumption();
    for (const auto &lf : local)
      bytes += sizeof(lf) + bytes_of(lf.a0) + bytes_of(lf.lambda) + bytes_of(lf.increment) + bytes_of(lf.x);
    for (const auto *v : {&node_gamma, &node_slope, &node_increment, &needed_gamma, &needed_slope, &needed_increment,
                          &q_gamma, &q_slope, &q_increment, &q_lambda, &scratch})
      bytes += bytes_of(*v);
    return dealii::Utilities::MPI::max(double(bytes), comm);
  }

  double CoupledMuscle::max_rank_exchange_bytes_per_step() const
  {
    const double bytes = sizeof(double) * (3.0 * exchange->n_sent() + 12.0 * points->n_evaluated_for_others());
    return dealii::Utilities::MPI::max(bytes, comm);
  }

  std::size_t CoupledMuscle::points_without_fiber_nodes() const
  {
    return dealii::Utilities::MPI::sum(homogenization->n_points_without_nodes(), comm);
  }

  std::size_t CoupledMuscle::fiber_nodes_outside_cells() const
  {
    if (!parameters.gauss_point_mean)
      return 0;
    return homogenization->n_nodes() - dealii::Utilities::MPI::sum(homogenization->n_entries(), comm);
  }

  double CoupledMuscle::max_rank_setup_fiber_bytes() const
  {
    return dealii::Utilities::MPI::max(double(setup_fiber_bytes), comm);
  }

  std::size_t CoupledMuscle::max_rank_fibers() const
  {
    return dealii::Utilities::MPI::max(local.size(), comm);
  }

  double CoupledMuscle::cell_steps() const
  {
    double steps = 0;
    for (const auto &g : groups)
      steps += double(g.solver->cell_steps());
    return dealii::Utilities::MPI::sum(steps, comm);
  }

  void CoupledMuscle::check_finite(const double t) const
  {
    // The first bad node over all ranks (global numbering), then its owner
    // tells the others where it is, so that every rank throws the same.
    unsigned long long bad = std::numeric_limits<unsigned long long>::max();
    double             where[6] = {0, 0, 0, 0, 0, 0}; // fiber, node, x, y, z (cm), field (0 gamma, 1 Vm)
    for (const auto &lf : local)
      for (std::size_t i = 0; i < lf.lambda.size() && bad == std::numeric_limits<unsigned long long>::max(); ++i)
        {
          const bool bad_gamma = !std::isfinite(node_gamma[lf.first + i]);
          if (bad_gamma || !std::isfinite(lf.group->solver->membrane_potential(lf.index, i)))
            {
              bad      = lf.global_first + i;
              where[0] = lf.group->global[lf.index];
              where[1] = i;
              for (unsigned d = 0; d < 3; ++d)
                where[2 + d] = lf.x[i][d];
              where[5] = bad_gamma ? 0 : 1;
            }
        }
    const unsigned long long first = dealii::Utilities::MPI::min(bad, comm);
    if (first == std::numeric_limits<unsigned long long>::max())
      return;
    if (bad != first)
      std::fill(where, where + 6, 0.0);
    MPI_Allreduce(MPI_IN_PLACE, where, 6, MPI_DOUBLE, MPI_SUM, comm);
    std::ostringstream message;
    message << (where[5] == 0 ? "gamma" : "Vm") << " is not finite at t = " << t << " ms at node " << where[1]
            << " of fiber " << where[0] << " (deformed position " << where[2] << ", " << where[3] << ", " << where[4]
            << " cm)";
    throw NumericalFailure(message.str());
  }

  CoupledMuscle::State CoupledMuscle::snapshot() const
  {
    State state;
    for (const auto &g : groups)
      state.fibers.push_back(g.solver->save_state());
    for (const auto &lf : local)
      {
        state.lambda.push_back(lf.lambda);
        state.increment.push_back(lf.increment);
        state.probe_distance.push_back(lf.probe_distance);
      }
    state.q_lambda         = q_lambda;
    state.body             = solver.save_state();
    state.end_displacement = current_end_displacement;
    state.dt_last          = dt_last;
    if (previous_body.size() > 0)
      {
        state.previous_body.reinit(previous_body);
        state.previous_body = previous_body;
      }
    return state;
  }


  CoupledMuscle::State CoupledMuscle::save_state()
  {
    solver.renew_factorization();
    return snapshot();
  }

  std::string CoupledMuscle::checkpoint_data()
  {
    const State  state = save_state();
    BinaryWriter out;
    out.put<unsigned long>(state.fibers.size());
    for (const auto &f : state.fibers)
      fibers::MonodomainSolver::write_state(out, f);
    out.put<unsigned long>(state.lambda.size());
    for (std::size_t i = 0; i < state.lambda.size(); ++i)
      {
        out.put_vector(state.lambda[i]);
        out.put_vector(state.increment[i]);
      }
    out.put_vector(state.probe_distance);
    out.put_vector(state.q_lambda);
    const auto &u = state.body.solution;
    out.put<unsigned long>(u.locally_owned_size());
    for (const auto i : u.locally_owned_elements())
      out.put<double>(u[i]);
    out.put(state.body.end_u);
    out.put(state.body.traction);
    out.put<int>(state.body.end_free);
    out.put(state.end_displacement);
    out.put(state.dt_last);
    out.put(halvings);
    // The previous solution of the extrapolation, if there is one.
    out.put<int>(state.previous_body.size() > 0);
    if (state.previous_body.size() > 0)
      for (const auto i : state.previous_body.locally_owned_elements())
        out.put<double>(state.previous_body[i]);
    return out.data;
  }

  void CoupledMuscle::restore_checkpoint_data(const std::string &data)
  {
    BinaryReader in(data);
    State        state = snapshot(); // the layout: sizes and the body's parallel vector
    if (in.get<unsigned long>() != state.fibers.size())
      throw InputError("the checkpoint holds another set of fibers");
    for (std::size_t g = 0; g < state.fibers.size(); ++g)
      {
        state.fibers[g] = fibers::MonodomainSolver::read_state(in);
        if (!groups[g].solver->fits(state.fibers[g]))
          throw InputError("the checkpoint holds another set of fibers");
      }
    state.lambda.resize(in.get<unsigned long>());
    state.increment.resize(state.lambda.size());
    for (std::size_t i = 0; i < state.lambda.size(); ++i)
      {
        state.lambda[i]    = in.get_vector<std::vector<double>>();
        state.increment[i] = in.get_vector<std::vector<double>>();
      }
    state.probe_distance = in.get_vector<std::vector<double>>();
    state.q_lambda       = in.get_vector<std::vector<double>>();
    auto &u              = state.body.solution;
    if (in.get<unsigned long>() != u.locally_owned_size())
      throw InputError("the checkpoint holds another 3D mesh or partition");
    for (const auto i : u.locally_owned_elements())
      u[i] = in.get<double>();
    u.compress(dealii::VectorOperation::insert);
    state.body.end_u       = in.get<double>();
    state.body.traction    = in.get<double>();
    state.body.end_free    = in.get<int>() != 0;
    state.end_displacement = in.get<double>();
    state.dt_last          = in.get<double>();
    halvings               = in.get<unsigned>();
    state.previous_body.clear();
    if (in.get<int>() != 0)
      {
        state.previous_body.reinit(u);
        for (const auto i : u.locally_owned_elements())
          state.previous_body[i] = in.get<double>();
        state.previous_body.compress(dealii::VectorOperation::insert);
      }
    if (!in.at_end())
      throw InputError("the checkpoint holds more data than this run's state");
    restore_state(state);
  }

  void CoupledMuscle::restore_state(const State &state)
  {
    for (std::size_t g = 0; g < groups.size(); ++g)
      groups[g].solver->restore_state(state.fibers[g]);
    for (std::size_t f = 0; f < local.size(); ++f)
      {
        local[f].lambda         = state.lambda[f];
        local[f].increment      = state.increment[f];
        local[f].probe_distance = state.probe_distance[f];
      }
    q_lambda                 = state.q_lambda;
    current_end_displacement = state.end_displacement;
    dt_last                  = state.dt_last;
    previous_body.clear();
    if (state.previous_body.size() > 0)
      {
        previous_body.reinit(state.previous_body);
        previous_body = state.previous_body;
      }
    solver.restore_state(state.body);
    // The deformed positions follow from the restored body.
    const auto kinematics = points->evaluate();
    for (auto &lf : local)
      {
        const auto &fiber = lf.group->solver->fiber(lf.index);
        for (std::size_t i = 0; i < lf.x.size(); ++i)
          lf.x[i] = point(fiber.nodes[i]) + kinematics[lf.first + i].u;
      }
  }

  double CoupledMuscle::min_sarcomere_length() const
  {
    double v = std::numeric_limits<double>::max();
    for (const auto &lf : local)
      for (const double l : lf.lambda)
        v = std::min(v, l * l_s0);
    return dealii::Utilities::MPI::min(v, comm);
  }

  double CoupledMuscle::max_sarcomere_length() const
  {
    double v = -std::numeric_limits<double>::max();
    for (const auto &lf : local)
      for (const double l : lf.lambda)
        v = std::max(v, l * l_s0);
    return dealii::Utilities::MPI::max(v, comm);
  }

  double CoupledMuscle::min_overlap(const double t) const
  {
    double              v = 1;
    std::vector<double> values;
    for (const auto &lf : local)
      {
        const auto &model = *lf.group->model;
        unsigned    phi   = 0;
        try
          {
            phi = model.output_index("Phi");
          }
        catch (const InputError &)
          {
            continue;
          }
        lf.group->solver->outputs(lf.index, t, values);
        const std::size_t ld = lf.group->solver->cells(lf.index).ld();
        for (std::size_t i = 0; i < lf.lambda.size(); ++i)
          v = std::min(v, values[phi * ld + i]);
      }
    return dealii::Utilities::MPI::min(v, comm);
  }

  double CoupledMuscle::conduction_velocity() const
  {
    double sum = 0, count = 0;
    for (const auto &lf : local)
      {
        const auto &ta = lf.group->solver->activation_times(lf.index);
        if (lf.probes_beyond_junction && lf.probe_distance > 0 && ta[lf.probe_a] != ta[lf.probe_b])
          {
            sum += lf.probe_distance / std::fabs(ta[lf.probe_b] - ta[lf.probe_a]) * 10.0; // cm/ms -> m/s
            count += 1;
          }
      }
    sum   = dealii::Utilities::MPI::sum(sum, comm);
    count = dealii::Utilities::MPI::sum(count, comm);
    return count > 0 ? sum / count : std::nan("");
  }

  void CoupledMuscle::set_sample_callback(const double interval_ms, std::function<void(double)> f)
  {
    sample_interval = interval_ms;
    sample          = interval_ms > 0 ? std::move(f) : nullptr;
  }

  std::vector<std::pair<std::size_t, std::vector<dealii::Point<3>>>> CoupledMuscle::local_fibers() const
  {
    std::vector<std::pair<std::size_t, std::vector<dealii::Point<3>>>> fibers;
    for (const auto &lf : local)
      {
        fibers.emplace_back(lf.group->global[lf.index], std::vector<dealii::Point<3>>());
        for (const auto &x : lf.group->solver->fiber(lf.index).nodes)
          fibers.back().second.push_back(point(x));
      }
    return fibers;
  }

  std::vector<double> CoupledMuscle::membrane_potentials() const
  {
    std::vector<double> vm;
    vm.reserve(points->size());
    for (const auto &lf : local)
      for (std::size_t i = 0; i < lf.x.size(); ++i)
        vm.push_back(lf.group->solver->membrane_potential(lf.index, i));
    return vm;
  }

  std::vector<dealii::Point<3>> CoupledMuscle::deformed_positions() const
  {
    std::vector<dealii::Point<3>> x;
    x.reserve(points->size());
    for (const auto &lf : local)
      x.insert(x.end(), lf.x.begin(), lf.x.end());
    return x;
  }

  io::PolylineData CoupledMuscle::fiber_output(const double t) const
  {
    io::PolylineData    data;
    std::vector<double> vm, gamma, length, fiber_number, motor_unit, values;
    for (const auto &lf : local)
      {
        const std::size_t number = lf.group->global[lf.index];
        const auto       &list   = parameters.fiber_output_list;
        if (list.empty() ? number % std::max(1u, parameters.fiber_output_stride) != 0 :
                           !std::binary_search(list.begin(), list.end(), number))
          continue;
        const auto &s1d = *lf.group->solver;
        s1d.outputs(lf.index, t, values);
        const std::size_t ld = s1d.cells(lf.index).ld();
        const unsigned    g  = lf.group->model->output_index("gamma");
        data.line_sizes.push_back(lf.x.size());
        for (std::size_t i = 0; i < lf.x.size(); ++i)
          {
            data.points.push_back({{lf.x[i][0], lf.x[i][1], lf.x[i][2]}});
            vm.push_back(s1d.membrane_potential(lf.index, i));
            gamma.push_back(values[g * ld + i]);
            length.push_back(lf.lambda[i] * l_s0);
            fiber_number.push_back(lf.group->global[lf.index]);
            motor_unit.push_back(s1d.fiber(lf.index).motor_unit);
          }
      }
    data.fields.emplace_back("Vm_mV", vm);
    data.fields.emplace_back("gamma", gamma);
    data.fields.emplace_back("sarcomere_length_um", length);
    data.fields.emplace_back("fiber", fiber_number);
    data.fields.emplace_back("motor_unit", motor_unit);
    return data;
  }
} // namespace myocem::coupling
