#include <myocem/base/input_error.h>
#include <myocem/base/memory_bytes.h>
#include <myocem/fibers/multirate_cells.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

namespace myocem::fibers
{
  namespace
  {
    /// Step factor from a weighted error: the local error of the embedded
    /// first-order solution grows as dt^2.
    double step_factor(const double error)
    {
      return 0.9 / std::sqrt(std::max(error, 1e-12));
    }
  } // namespace

  std::vector<double> MultirateCells::state_scales(const cell::CellModel &model)
  {
    // A single cell twitch: a 1 ms pulse of 300 uA/cm^2 (well above the
    // threshold of the models here), 100 ms at 5 us steps.
    const unsigned       ns = model.n_states();
    cell::CellBatch      cell(1, ns, model.n_inputs());
    cell::TimeIntegrator integrator(model, cell::TimeIntegrator::Scheme::semi_implicit, 1,
                                    cell::TimeIntegrator::Block::adaptive);
    cell.set_all(model.initial_state());
    std::vector<double> scale(ns, 0.0);
    const double        dt = 5e-3;
    for (long k = 0; k <= 20000; ++k)
      {
        for (unsigned s = 0; s < ns; ++s)
          scale[s] = std::max(scale[s], std::fabs(cell.state(s, 0)));
        cell.input(0, 0) = k * dt < 1.0 ? 300.0 : 0.0;
        integrator.step(cell, k * dt, dt);
      }
    // States the twitch leaves (near) zero take a share of the scale of
    // the states of the same unit.
    const auto                   &m = model.kernels();
    std::map<std::string, double> unit_scale;
    for (unsigned s = 0; s < ns; ++s)
      unit_scale[m.state_units[s]] = std::max(unit_scale[m.state_units[s]], scale[s]);
    for (unsigned s = 0; s < ns; ++s)
      if (scale[s] < 1e-8 * unit_scale[m.state_units[s]] || scale[s] < 1e-12)
        scale[s] = std::max(unit_scale[m.state_units[s]], 1e-12);
    return scale;
  }

  std::size_t MultirateCells::memory_consumption() const
  {
    std::size_t bytes = sizeof(*this) + integrator.memory_consumption() + fine_integrator.memory_consumption() +
                        work.memory_consumption();
    for (const auto *v : {&coarse_step, &owed, &vm_stepped, &proposal, &moved})
      bytes += bytes_of(*v);
    bytes += bytes_of(stimulated) + bytes_of(fine_parts) + bytes_of(weights.absolute);
    for (const auto *a : {&step_sizes, &errors, &worst_errors, &remaining, &trial, &last_accepted, &retried})
      bytes += sizeof(double) * a->size();
    for (const auto *v : {&selected, &released, &due, &order, &gathered_nodes})
      bytes += bytes_of(*v);
    return bytes + bytes_of(runs);
  }

  MultirateCells::MultirateCells(const cell::CellModel &m, const Parameters &p, const std::size_t largest)
    : model(m)
    , integrator(m, cell::TimeIntegrator::Scheme::semi_implicit, largest, cell::TimeIntegrator::Block::adaptive)
    , fine_integrator(m, cell::TimeIntegrator::Scheme::semi_implicit, largest)
    , parameters(p)
    , vm(m.state_index("Vm"))
    , work(largest, m.n_states(), m.n_inputs())
    , step_sizes(work.ld())
    , errors(work.ld())
    , worst_errors(work.ld())
    , remaining(work.ld())
    , trial(work.ld())
    , last_accepted(work.ld())
    , retried(work.ld())
  {
    if (!(p.tolerance > 0) || !(p.max_step > 0) || !(p.guard > 0))
      throw InputError("the adaptive 0D integration needs a tolerance, a largest step and a guard > 0");
    weights.relative = p.tolerance;
    for (const double s : state_scales(m))
      weights.absolute.push_back(p.tolerance * s);
    selected.reserve(largest);
    released.reserve(largest);
    order.reserve(largest);
    gathered_nodes.reserve(largest);
    runs.reserve(largest);
  }

  void MultirateCells::add_fiber(const std::size_t n, const std::vector<unsigned> &stimulated_nodes)
  {
    coarse_step.emplace_back(n, 0.0);
    owed.emplace_back(n, 0.0);
    vm_stepped.emplace_back(n, model.initial_state()[vm]);
    proposal.emplace_back(n, 0.0);
    moved.emplace_back(n, 0.0);
    stimulated.emplace_back(n, 0);
    fine_parts.push_back(0);
    for (const unsigned i : stimulated_nodes)
      stimulated.back()[i] = 1;
  }

  double MultirateCells::rounded_step(const double h) const
  {
    const double tau = current_tau;
    if (!(h >= 2 * tau) || parameters.max_step < 2 * tau)
      return 0;
    const double largest = tau * std::exp2(std::floor(std::log2(parameters.max_step / tau) + 1e-9));
    return std::min(largest, tau * std::exp2(std::floor(std::log2(h / tau) + 1e-9)));
  }

  void MultirateCells::advance(const std::size_t f, cell::CellBatch &batch, const double t, const double tau,
                               const double dt_0d, const cell::Stimulus &protocol)
  {
    current_tau           = tau;
    const std::size_t   n = batch.n_cells();
    const double       *V = batch.y() + vm * batch.ld();
    double             *H = coarse_step[f].data(), *D = owed[f].data();
    const double       *P = proposal[f].data(); // the steps change it through proposal[f]
    const unsigned char *S = stimulated[f].data();
    const double        two_tau  = 2 * tau;
    const auto          is_quiet = [&](const std::size_t i) { return H[i] > 0 || P[i] >= two_tau; };

    // 1. Coarse nodes that the diffusion moved, or whose neighbour is busy,
    //    catch up and become fine.
    released.clear();
    const bool pulse_now = protocol.active_within(t, t + tau);
    for (std::size_t i = 0; i < n; ++i)
      if (H[i] > 0)
        {
          const double change = std::fabs(V[i] - vm_stepped[f][i]);
          if (change > parameters.guard || (i > 0 && !is_quiet(i - 1)) || (i + 1 < n && !is_quiet(i + 1)) ||
              (S[i] && pulse_now))
            {
              released.push_back(i);
              moved[f][i] = std::max(moved[f][i], change);
            }
        }
    if (!released.empty())
      {
        selected.clear();
        for (const unsigned i : released)
          if (D[i] > 0)
            selected.push_back(i);
        owed_steps(f, batch, t, dt_0d, false);
        for (const unsigned i : released)
          H[i] = 0;
      }

    // 2. One pass sorts the nodes: fine ones (selected) and coarse ones
    //    whose owed time reaches their step (due). The fine steps leave
    //    the coarse nodes alone, so the order of the two kinds of steps
    //    does not matter.
    selected.clear();
    due.clear();
    for (std::size_t i = 0; i < n; ++i)
      if (H[i] == 0)
        selected.push_back(i);
      else
        {
          D[i] += tau;
          if (D[i] >= H[i] * (1 - 1e-9))
            due.push_back(i);
        }
    fine_steps(f, batch, t, tau, dt_0d, &protocol);
    std::swap(selected, due); // selected: the due coarse nodes; due: the fine ones
    owed_steps(f, batch, t + tau, dt_0d, true);

    // 3. Quiet fine nodes between quiet neighbours become coarse, in
    //    increasing order (a node just made coarse is a quiet neighbour).
    //    Stimulated nodes only while no pulse comes within the next part.
    //    A coarse node that its owed steps made fine has a proposal below
    //    2 tau and stays fine: only the fine nodes of step 2 are candidates.
    const bool pulse_next = protocol.active_within(t + tau, t + 2 * tau);
    for (const unsigned i : due)
      if (H[i] == 0 && !(S[i] && (pulse_now || pulse_next)) && P[i] >= two_tau &&
          moved[f][i] < 0.25 * parameters.guard && (i == 0 || is_quiet(i - 1)) && (i + 1 == n || is_quiet(i + 1)))
        {
          H[i] = rounded_step(P[i]);
          D[i] = 0;
        }
  }

  void MultirateCells::synchronize(const std::size_t f, cell::CellBatch &batch, const double t, const double dt_0d)
  {
    selected.clear();
    for (std::size_t i = 0; i < owed[f].size(); ++i)
      if (owed[f][i] > 0)
        selected.push_back(i);
    owed_steps(f, batch, t, dt_0d, true);
  }

  bool MultirateCells::synchronized(const std::size_t f) const
  {
    for (const double x : owed[f])
      if (x > 0)
        return false;
    return true;
  }

  bool MultirateCells::synchronized() const
  {
    for (std::size_t f = 0; f < owed.size(); ++f)
      if (!synchronized(f))
        return false;
    return true;
  }

  std::vector<std::vector<double>> MultirateCells::control_state() const
  {
    std::vector<std::vector<double>> state(coarse_step.size());
    for (std::size_t f = 0; f < state.size(); ++f)
      {
        for (const auto *part : {&coarse_step[f], &proposal[f], &moved[f], &vm_stepped[f]})
          state[f].insert(state[f].end(), part->begin(), part->end());
        state[f].push_back(double(fine_parts[f]));
      }
    return state;
  }

  void MultirateCells::set_control_state(const std::vector<std::vector<double>> &state)
  {
    if (state.size() != coarse_step.size())
      throw RunError("adaptive 0D step control for " + std::to_string(state.size()) + " fibers, expected " +
                     std::to_string(coarse_step.size()));
    for (std::size_t f = 0; f < state.size(); ++f)
      {
        const std::size_t n = coarse_step[f].size();
        if (state[f].size() != 4 * n + 1)
          throw RunError("adaptive 0D step control of fiber " + std::to_string(f) + " does not fit its nodes");
        auto from = state[f].begin();
        for (auto *part : {&coarse_step[f], &proposal[f], &moved[f], &vm_stepped[f]})
          {
            std::copy(from, from + n, part->begin());
            from += n;
          }
        fine_parts[f] = static_cast<unsigned long>(*from);
        std::fill(owed[f].begin(), owed[f].end(), 0.0);
      }
  }

  void MultirateCells::fine_steps(const std::size_t f, cell::CellBatch &batch, const double t, const double duration,
                                  const double dt_0d, const cell::Stimulus *protocol)
  {
    const std::size_t count = selected.size();
    if (count == 0)
      return;
    // Runs of at least min_run neighbouring fine nodes (a wavefront and the
    // nodes behind it; the whole fiber at the start of a twitch) are stepped
    // in place; the nodes between are gathered into one batch. Position p
    // of the per-node scratch arrays is node order[p]: the runs' nodes
    // first, then the gathered ones.
    runs.clear();
    order.clear();
    gathered_nodes.clear();
    for (std::size_t j = 0; j < count;)
      {
        std::size_t k = j + 1;
        while (k < count && selected[k] == selected[k - 1] + 1)
          ++k;
        if (k - j >= min_run)
          {
            runs.push_back({selected[j], static_cast<unsigned>(k - j)});
            order.insert(order.end(), selected.begin() + j, selected.begin() + k);
          }
        else
          gathered_nodes.insert(gathered_nodes.end(), selected.begin() + j, selected.begin() + k);
        j = k;
      }
    const std::size_t in_runs = order.size(), gathered = gathered_nodes.size();
    order.insert(order.end(), gathered_nodes.begin(), gathered_nodes.end());
    if (gathered > 0)
      work.gather(batch, gathered_nodes.data(), gathered);
    const double *V     = batch.y() + vm * batch.ld();
    double       *worst = worst_errors.data(); // the largest error of each node over the substeps
    // The ordinary block is cheaper, but its estimate is limited by the
    // stiff couplings it leaves explicit: every probe_interval-th part the
    // fine nodes step with the adaptive block, whose estimate may raise a
    // node's proposal (the ordinary steps only lower it).
    const bool probe = protocol == nullptr || ++fine_parts[f] % probe_interval == 0;
    cell::TimeIntegrator &stepper = probe ? integrator : fine_integrator;
    // Whole substeps of at most about dt_0d (a redone owed time after a
    // refined splitting step may be shorter than dt_0d).
    const long   m = std::max(1L, std::lround(duration / dt_0d));
    const double h = m == std::lround(duration / dt_0d) && m * dt_0d == duration ? dt_0d : duration / m;
    for (std::size_t p = 0; p < count; ++p)
      {
        const unsigned i = order[p];
        moved[f][i]      = std::max(std::fabs(V[i] - vm_stepped[f][i]), 0.5 * moved[f][i]);
        step_sizes[p]    = h;
        worst[p]         = 0;
      }
    for (long k = 0; k < m; ++k)
      {
        const double ts = t + k * h;
        if (protocol)
          {
            const double I = protocol->current(ts + 0.5 * h);
            for (std::size_t p = 0; p < count; ++p)
              if (stimulated[f][order[p]])
                {
                  batch.input(0, order[p]) = I;
                  if (p >= in_runs)
                    work.input(0, p - in_runs) = I;
                }
          }
        std::size_t p0 = 0;
        for (const auto &[first, length] : runs)
          {
            stepper.step_with_error(batch, first, length, ts, step_sizes.data(), weights, errors.data() + p0);
            p0 += length;
          }
        if (gathered > 0)
          stepper.step_with_error(work, ts, step_sizes.data(), weights, errors.data() + in_runs);
        for (std::size_t p = 0; p < count; ++p)
          worst[p] = std::max(worst[p], errors[p]);
      }
    n_cell_steps += count * m;
    if (gathered > 0)
      work.scatter_states(batch, gathered_nodes.data());
    for (std::size_t p = 0; p < count; ++p)
      {
        const unsigned i = order[p];
        vm_stepped[f][i] = V[i];
        proposal[f][i]   = probe ? h * step_factor(worst[p]) : std::min(proposal[f][i], h * step_factor(worst[p]));
      }
  }

  void MultirateCells::owed_steps(const std::size_t f, cell::CellBatch &batch, const double t, const double dt_0d,
                                  const bool keep_coarse)
  {
    std::size_t count = selected.size();
    if (count == 0)
      return;
    auto &H = coarse_step[f];
    auto &D = owed[f];
    // Each gathered cell integrates its owed time with its own steps
    // under error control: it starts with its coarse step (the whole owed
    // time when released); a rejected step is redone from the state before
    // it, shorter by the error's factor (at least halved, at most to a
    // tenth); dt_0d is the shortest step and is always accepted.
    work.gather(batch, selected.data(), count);
    for (std::size_t j = 0; j < count; ++j)
      {
        const unsigned i = selected[j];
        remaining[j]     = D[i];
        retried[j]       = 0;
        trial[j]         = H[i] > 0 ? std::min(H[i], D[i]) : D[i];
        last_accepted[j] = 0;
      }
    std::vector<unsigned> &node = selected; // column j of work holds node[j]
    while (count > 0)
      {
        for (std::size_t j = 0; j < count; ++j)
          step_sizes[j] = std::min(trial[j], remaining[j]);
        // Rejected cells keep their states.
        integrator.step_with_error(work, t, step_sizes.data(), weights, errors.data(), dt_0d * (1 + 1e-9));
        n_cell_steps += count;
        std::size_t kept = 0;
        for (std::size_t j = 0; j < count; ++j)
          {
            const double h        = step_sizes[j];
            const bool   accepted = errors[j] <= 1 || h <= dt_0d * (1 + 1e-9);
            const double factor   = step_factor(errors[j]);
            if (accepted)
              {
                remaining[j] -= h;
                last_accepted[j] = h * (retried[j] ? std::min(1.0, factor) : factor);
                // Never below dt_0d: an infinite error (a failing cell,
                // accepted at dt_0d) would give a zero step and no progress.
                trial[j]         = std::max(dt_0d, h * std::min(retried[j] ? 1.0 : 2.0, factor));
              }
            else
              {
                ++n_rejected;
                trial[j]   = std::max(dt_0d, h * std::clamp(factor, 0.1, 0.5));
                retried[j] = 1;
              }
            if (remaining[j] > 1e-12 * D[node[j]])
              {
                // Still owes time: keep it in the batch (moved to column kept).
                if (kept != j)
                  {
                    work.move_cell(j, kept);
                    node[kept]          = node[j];
                    remaining[kept]     = remaining[j];
                    trial[kept]         = trial[j];
                    last_accepted[kept] = last_accepted[j];
                    retried[kept]       = retried[j];
                  }
                ++kept;
              }
            else
              {
                // Done: back into the fiber, with its next coarse step.
                const unsigned i = node[j];
                for (unsigned k = 0; k < model.n_states(); ++k)
                  batch.state(k, i) = work.state(k, j);
                vm_stepped[f][i] = work.state(vm, j);
                proposal[f][i]   = last_accepted[j];
                H[i]             = keep_coarse ? rounded_step(H[i] > 0 ? std::clamp(last_accepted[j], 0.2 * H[i], 2 * H[i])
                                                                      : last_accepted[j])
                                               : 0;
                D[i]             = 0;
              }
          }
        count = kept;
        work.set_cell_count(count);
      }
  }
} // namespace myocem::fibers
