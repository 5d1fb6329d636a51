#include <myocem/base/checkpoint.h>
#include <myocem/base/input_error.h>
#include <myocem/base/memory_bytes.h>
#include <myocem/fibers/monodomain.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

namespace myocem::fibers
{
  namespace
  {
    bool whole_ratio(const double a, const double b)
    {
      const double r = a / b;
      return r >= 1 - 1e-9 && std::fabs(r - std::round(r)) < 1e-9 * r;
    }
  } // namespace

  void MonodomainSolver::check_time_steps(const Parameters &p)
  {
    const double split_0d = p.splitting == Splitting::strang ? 0.5 * p.dt_splitting : p.dt_splitting;
    if (!(p.dt_0d > 0 && p.dt_1d > 0 && p.dt_splitting > 0))
      throw InputError("the time steps must be > 0");
    if (!whole_ratio(split_0d, p.dt_0d))
      throw InputError(std::string("the 0D step must divide ") +
                       (p.splitting == Splitting::strang ? "half the splitting step (Strang)" : "the splitting step") +
                       " a whole number of times: " + std::to_string(split_0d) + " ms / " +
                       std::to_string(p.dt_0d) + " ms");
    if (!whole_ratio(p.dt_splitting, p.dt_1d))
      throw InputError("the 1D step must divide the splitting step a whole number of times: " +
                       std::to_string(p.dt_splitting) + " ms / " + std::to_string(p.dt_1d) + " ms");
  }

  MonodomainSolver::MonodomainSolver(const cell::CellModel &m, std::vector<Fiber> f, const Parameters &p)
    : model(m)
    , fibers(std::move(f))
    , parameters(p)
    , stimuli(fibers.size())
    , vm(m.state_index("Vm"))
    , diffusivity(p.conductivity / (p.surface_to_volume * m.membrane_capacitance()))
  {
    check_time_steps(p);
    std::size_t largest = 0;
    for (const Fiber &fiber : fibers)
      {
        const std::size_t n = fiber.nodes.size();
        if (n < 2)
          throw InputError("a fiber needs at least two nodes");
        largest = std::max(largest, n);
        batches.push_back(std::make_unique<cell::CellBatch>(n, m.n_states(), m.n_inputs()));
        batches.back()->set_all(m.initial_state());
        const auto          s = fiber.arc_lengths();
        std::vector<double> h(n - 1);
        for (std::size_t e = 0; e + 1 < n; ++e)
          h[e] = s[e + 1] - s[e];
        reference_lengths.push_back(h);
        element_lengths.push_back(h);
        // The stimulus acts on the nodes within half the width of the
        // junction, at least the one nearest to it (a physical length, so
        // that it does not depend on the resolution).
        std::vector<unsigned> stimulated;
        std::size_t           nearest = 0;
        for (std::size_t i = 0; i < n; ++i)
          {
            if (std::fabs(s[i] - fiber.nmj) <= 0.5 * p.stimulus_width + 1e-12)
              stimulated.push_back(i);
            if (std::fabs(s[i] - fiber.nmj) < std::fabs(s[nearest] - fiber.nmj))
              nearest = i;
          }
        if (stimulated.empty())
          stimulated.push_back(nearest);
        stimulated_nodes.push_back(stimulated);
        activation.emplace_back(n, std::numeric_limits<double>::quiet_NaN());
      }
    integrator = std::make_unique<cell::TimeIntegrator>(m, p.scheme, largest);
    if (p.step_control == StepControl::adaptive)
      {
        if (p.scheme != cell::TimeIntegrator::Scheme::semi_implicit)
          throw InputError("adaptive 0D steps need the semi implicit scheme (its embedded error estimate), not " +
                           cell::TimeIntegrator::scheme_name(p.scheme));
        multirate = std::make_unique<MultirateCells>(m, p.multirate, largest);
        for (std::size_t f = 0; f < fibers.size(); ++f)
          multirate->add_fiber(fibers[f].nodes.size(), stimulated_nodes[f]);
      }
    diffusion_systems.resize(fibers.size());
    rhs.resize(largest);
    previous_vm.resize(largest);
  }

  void MonodomainSolver::set_stimulus(const cell::Stimulus &stimulus)
  {
    stimuli.assign(fibers.size(), stimulus);
  }

  void MonodomainSolver::set_firing(const std::function<bool(const Fiber &)> &fires)
  {
    for (std::size_t f = 0; f < fibers.size(); ++f)
      if (!fires(fibers[f]))
        stimuli[f] = cell::Stimulus();
  }

  void MonodomainSolver::set_stretch(const double lambda)
  {
    for (std::size_t f = 0; f < fibers.size(); ++f)
      for (std::size_t e = 0; e < element_lengths[f].size(); ++e)
        element_lengths[f][e] = lambda * reference_lengths[f][e];
  }

  void MonodomainSolver::set_element_lengths(const std::size_t f, const std::vector<double> &lengths)
  {
    if (lengths.size() != element_lengths[f].size())
      throw RunError("fiber " + std::to_string(f) + ": " + std::to_string(lengths.size()) +
                     " element lengths for " + std::to_string(element_lengths[f].size()) + " elements");
    element_lengths[f] = lengths;
  }

  MonodomainSolver::State MonodomainSolver::save_state() const
  {
    State state;
    for (const auto &b : batches)
      {
        state.y.emplace_back(b->y(), b->y() + std::size_t(model.n_states()) * b->ld());
        state.inputs.emplace_back(b->inputs(), b->inputs() + std::size_t(model.n_inputs()) * b->ld());
      }
    state.element_lengths = element_lengths;
    state.activation      = activation;
    if (multirate)
      {
        if (!multirate->synchronized())
          throw RunError("the states of the fibers were saved before synchronize()");
        state.step_control = multirate->control_state();
      }
    return state;
  }

  void MonodomainSolver::restore_state(const State &state)
  {
    for (std::size_t f = 0; f < batches.size(); ++f)
      {
        std::copy(state.y[f].begin(), state.y[f].end(), batches[f]->y());
        std::copy(state.inputs[f].begin(), state.inputs[f].end(), batches[f]->inputs());
      }
    element_lengths = state.element_lengths;
    activation      = state.activation;
    if (multirate)
      multirate->set_control_state(state.step_control);
  }

  void MonodomainSolver::write_state(BinaryWriter &out, const State &state)
  {
    for (const auto *part : {&state.y, &state.inputs, &state.element_lengths, &state.activation, &state.step_control})
      {
        out.put<unsigned long>(part->size());
        for (const auto &v : *part)
          out.put_vector(v);
      }
  }

  MonodomainSolver::State MonodomainSolver::read_state(BinaryReader &in)
  {
    State state;
    for (auto *part : {&state.y, &state.inputs, &state.element_lengths, &state.activation, &state.step_control})
      {
        part->resize(in.get<unsigned long>());
        for (auto &v : *part)
          v = in.get_vector<std::vector<double>>();
      }
    return state;
  }

  bool MonodomainSolver::fits(const State &state) const
  {
    const auto same_sizes = [](const std::vector<std::vector<double>> &a,
                               const std::vector<std::vector<double>> &b) {
      if (a.size() != b.size())
        return false;
      for (std::size_t i = 0; i < a.size(); ++i)
        if (a[i].size() != b[i].size())
          return false;
      return true;
    };
    if (state.y.size() != batches.size() || state.inputs.size() != batches.size())
      return false;
    for (std::size_t f = 0; f < batches.size(); ++f)
      if (state.y[f].size() != std::size_t(model.n_states()) * batches[f]->ld() ||
          state.inputs[f].size() != std::size_t(model.n_inputs()) * batches[f]->ld())
        return false;
    if (multirate && !same_sizes(state.step_control, multirate->control_state()))
      return false;
    if (!multirate && !state.step_control.empty())
      return false;
    return same_sizes(state.element_lengths, element_lengths) && same_sizes(state.activation, activation);
  }

  double MonodomainSolver::membrane_potential(const std::size_t f, const std::size_t node) const
  {
    return batches[f]->state(vm, node);
  }

  void MonodomainSolver::advance_cells(const std::size_t f, const double t, const double duration, const double dt)
  {
    const auto       start    = std::chrono::steady_clock::now();
    cell::CellBatch &batch    = *batches[f];
    const auto      &protocol = stimuli[f];
    if (multirate)
      {
        multirate->advance(f, batch, t, duration, dt, protocol);
        time_0d += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        return;
      }
    const long n_steps = std::lround(duration / dt);
    fixed_cell_steps += n_steps * batch.n_cells();
    for (long k = 0; k < n_steps; ++k)
      {
        const double ts = t + k * dt;
        const double I  = protocol.current(ts + 0.5 * dt);
        for (unsigned i : stimulated_nodes[f])
          batch.input(0, i) = I;
        integrator->step(batch, ts, dt);
      }
    time_0d += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  const MonodomainSolver::DiffusionSystem &MonodomainSolver::diffusion_system(const std::size_t f, const double dt)
  {
    // (M + dt/2 D K) V+ = (M - dt/2 D K) V with the lumped mass M_i =
    // (h_{i-1} + h_i)/2 and the stiffness of linear elements, 1/h.
    DiffusionSystem           &system = diffusion_systems[f];
    const std::vector<double> &h      = element_lengths[f];
    if (system.dt == dt && system.lengths == h)
      return system;
    const std::size_t n = h.size() + 1;
    const double      c = 0.5 * dt * diffusivity;
    system.dt           = dt;
    system.lengths      = h;
    for (auto *v : {&system.centre, &system.left, &system.right, &system.multiplier, &system.upper, &system.diagonal})
      v->resize(n);
    std::vector<double> lower(n);
    for (std::size_t i = 0; i < n; ++i)
      {
        const double left  = i > 0 ? 1.0 / h[i - 1] : 0.0;
        const double right = i + 1 < n ? 1.0 / h[i] : 0.0;
        const double mass  = 0.5 * ((i > 0 ? h[i - 1] : 0.0) + (i + 1 < n ? h[i] : 0.0));
        lower[i]           = -c * left;
        system.upper[i]    = -c * right;
        system.diagonal[i] = mass + c * (left + right);
        system.centre[i]   = mass - c * (left + right);
        system.left[i]     = c * left;
        system.right[i]    = c * right;
      }
    // Thomas algorithm (the matrix is symmetric positive definite and
    // diagonally dominant: no pivoting).
    // diagonal holds the reciprocals of the eliminated pivots and upper the
    // superdiagonal divided by them: the back substitution is then one
    // multiply-add per node along its dependency chain.
    system.multiplier[0] = 0;
    for (std::size_t i = 1; i < n; ++i)
      {
        system.multiplier[i] = lower[i] / system.diagonal[i - 1];
        system.diagonal[i] -= system.multiplier[i] * system.upper[i - 1];
      }
    for (std::size_t i = 0; i < n; ++i)
      {
        system.diagonal[i] = 1.0 / system.diagonal[i];
        system.upper[i] *= system.diagonal[i];
      }
    return system;
  }

  void MonodomainSolver::diffuse(const std::size_t f, const double duration, const double dt)
  {
    const auto             start  = std::chrono::steady_clock::now();
    cell::CellBatch       &batch  = *batches[f];
    const std::size_t      n      = batch.n_cells();
    const DiffusionSystem &system = diffusion_system(f, dt);
    const double *MYOCEM_RESTRICT centre = system.centre.data(), *left = system.left.data(),
                                  *right = system.right.data(), *w = system.multiplier.data(),
                                  *upper = system.upper.data(), *diagonal = system.diagonal.data();
    double *MYOCEM_RESTRICT V     = batch.y() + vm * batch.ld();
    double *MYOCEM_RESTRICT b     = rhs.data();
    const long              steps = std::lround(duration / dt);
    for (long k = 0; k < steps; ++k)
      {
        for (std::size_t i = 0; i < n; ++i)
          b[i] = centre[i] * V[i] + (i > 0 ? left[i] * V[i - 1] : 0.0) + (i + 1 < n ? right[i] * V[i + 1] : 0.0);
        for (std::size_t i = 1; i < n; ++i)
          b[i] -= w[i] * b[i - 1];
        for (std::size_t i = 0; i < n; ++i)
          b[i] *= diagonal[i];
        V[n - 1] = b[n - 1];
        for (std::size_t i = n - 1; i-- > 0;)
          V[i] = b[i] - upper[i] * V[i + 1];
      }
    time_1d += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  void MonodomainSolver::step(const double t, const unsigned refinement)
  {
    const double parts = std::ldexp(1.0, int(refinement));
    const double dt    = parameters.dt_splitting / parts;
    for (std::size_t f = 0; f < fibers.size(); ++f)
      for (long p = 0; p < std::lround(parts); ++p)
        split_step(f, t + p * dt, dt, parameters.dt_0d / parts, parameters.dt_1d / parts);
  }

  void MonodomainSolver::synchronize(const double t)
  {
    if (!multirate)
      return;
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t f = 0; f < batches.size(); ++f)
      multirate->synchronize(f, *batches[f], t, parameters.dt_0d);
    time_0d += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  std::size_t MonodomainSolver::memory_consumption() const
  {
    std::size_t bytes = sizeof(*this) + bytes_of(fibers);
    for (const auto &f : fibers)
      bytes += bytes_of(f.nodes);
    for (const auto &b : batches)
      bytes += b->memory_consumption();
    if (integrator)
      bytes += integrator->memory_consumption();
    if (multirate)
      bytes += multirate->memory_consumption();
    bytes += bytes_of(reference_lengths) + bytes_of(element_lengths) + bytes_of(stimulated_nodes) +
             bytes_of(activation) + bytes_of(diffusion_systems) + bytes_of(rhs) + bytes_of(previous_vm);
    for (const auto &d : diffusion_systems)
      for (const auto *v : {&d.lengths, &d.centre, &d.left, &d.right, &d.multiplier, &d.upper, &d.diagonal})
        bytes += bytes_of(*v);
    return bytes;
  }

  unsigned long long MonodomainSolver::cell_steps() const
  {
    return multirate ? multirate->cell_steps() : fixed_cell_steps;
  }

  void MonodomainSolver::split_step(const std::size_t f, const double t, const double dt, const double dt_0d,
                                    const double dt_1d)
  {
    const cell::CellBatch &batch = *batches[f];
    const std::size_t      n     = batch.n_cells();
    for (std::size_t i = 0; i < n; ++i)
      previous_vm[i] = batch.state(vm, i);
    if (parameters.splitting == Splitting::strang)
      {
        advance_cells(f, t, 0.5 * dt, dt_0d);
        check_membrane_potential(f, t + 0.5 * dt);
        diffuse(f, dt, dt_1d);
        advance_cells(f, t + 0.5 * dt, 0.5 * dt, dt_0d);
        check_membrane_potential(f, t + dt);
      }
    else
      {
        advance_cells(f, t, dt, dt_0d);
        check_membrane_potential(f, t + dt);
        diffuse(f, dt, dt_1d);
      }
    // Activation: the first upward crossing of the threshold, linear in time.
    const double theta = parameters.activation_threshold;
    for (std::size_t i = 0; i < n; ++i)
      {
        const double v = batch.state(vm, i);
        if (std::isnan(activation[f][i]) && previous_vm[i] < theta && v >= theta)
          activation[f][i] = t + dt * (theta - previous_vm[i]) / (v - previous_vm[i]);
      }
  }

  void MonodomainSolver::check_membrane_potential(const std::size_t f, const double t)
  {
    if (first_failure)
      return;
    const cell::CellBatch &batch = *batches[f];
    const double          *V     = batch.y() + vm * batch.ld();
    bool                   ok    = true;
    for (std::size_t i = 0; i < batch.n_cells(); ++i)
      ok &= std::isfinite(V[i]); // no early exit: one vectorized pass
    for (std::size_t i = 0; !ok && i < batch.n_cells() && !first_failure; ++i)
      if (!std::isfinite(V[i]))
        record_failure(f, i, t); // the first state of that node that is not finite: Vm at the latest
  }

  void MonodomainSolver::check_all_states(const double t)
  {
    for (std::size_t f = 0; f < batches.size() && !first_failure; ++f)
      for (std::size_t i = 0; i < batches[f]->n_cells() && !first_failure; ++i)
        record_failure(f, i, t);
  }

  void MonodomainSolver::record_failure(const std::size_t f, const std::size_t node, const double t)
  {
    const cell::CellBatch &batch = *batches[f];
    for (unsigned k = 0; k < model.n_states(); ++k)
      if (!std::isfinite(batch.state(k, node)))
        {
          first_failure = Failure{t, f, node, k};
          return;
        }
  }

  void MonodomainSolver::outputs(const std::size_t f, const double t, std::vector<double> &values) const
  {
    const cell::CellBatch &batch = *batches[f];
    if (multirate && !multirate->synchronized(f))
      throw RunError("the outputs of the fibers were read before synchronize()");
    values.resize(model.n_outputs() * batch.ld());
    model.kernels().outputs(batch.n_cells(), t, batch.y(), batch.ld(), model.parameters().data(),
                            batch.inputs(), values.data());
  }
} // namespace myocem::fibers
