#include <myocem/cell/batch_runner.h>
#include <myocem/cell/generated_model.h>

#include <cstdint>
#include <cstring>
#include <ostream>
#include <sstream>

namespace myocem::cell
{
  BatchRunner::BatchRunner(const CellModel &model, const TimeIntegrator::Scheme scheme, const double dt_ms,
                           const std::size_t n_cells)
    : model(model)
    , cells(n_cells, model.n_states(), model.n_inputs())
    , integrator(model, scheme, n_cells)
    , scheme(scheme)
    , dt(dt_ms)
    , output_values(model.n_outputs() * cells.ld())
  {
    cells.set_all(model.initial_state());
  }

  void BatchRunner::set_step_retry(const unsigned max_halvings_, const unsigned halvings_done,
                                   const double window_ms, std::ostream *retry_log)
  {
    log           = retry_log;
    max_halvings  = max_halvings_;
    halvings      = std::min(halvings_done, max_halvings_);
    window_length = window_ms;
  }

  std::vector<double> BatchRunner::state(const std::size_t c) const
  {
    std::vector<double> y(model.n_states());
    for (unsigned k = 0; k < model.n_states(); ++k)
      y[k] = cells.state(k, c);
    return y;
  }

  namespace
  {
    /// Whether the first @p n of each of @p rows rows of @p y (stride
    /// @p ld) are finite: a double is NaN or infinite exactly when its
    /// exponent bits are all set. An OR over integers, which the compiler
    /// vectorizes without reassociating floating-point sums.
    bool all_finite(const double *y, const unsigned rows, const std::size_t ld, const std::size_t n)
    {
      constexpr std::uint64_t exponent = 0x7ff0000000000000ull;
      std::uint64_t           bad      = 0;
      for (unsigned k = 0; k < rows; ++k)
        for (std::size_t c = 0; c < n; ++c)
          {
            std::uint64_t bits;
            std::memcpy(&bits, y + k * ld + c, sizeof bits);
            bad |= static_cast<std::uint64_t>((bits & exponent) == exponent);
          }
      return bad == 0;
    }
  } // namespace

  bool BatchRunner::step(const double ts, const Stimulus &stimulus, const bool check)
  {
    const std::size_t parts = std::size_t(1) << halvings;
    const double      h     = dt / parts;
    const std::size_t n     = cells.n_cells();
    for (std::size_t p = 0; p < parts; ++p)
      {
        const double tp = ts + p * h;
        const double I  = stimulus.current(tp + 0.5 * h);
        for (std::size_t c = 0; c < n; ++c)
          cells.input(0, c) = I;
        integrator.step(cells, tp, h);
        if (check && !record_failure(tp + h))
          return false;
      }
    return true;
  }

  bool BatchRunner::record_failure(const double time)
  {
    const std::size_t n = cells.n_cells();
    if (all_finite(cells.y(), model.n_states(), cells.ld(), n))
      return true;
    for (unsigned k = 0; k < model.n_states(); ++k)
      for (std::size_t c = 0; c < n; ++c)
        if (!std::isfinite(cells.state(k, c)))
          {
            failure = {k, c, time, t_start};
            return false;
          }
    return true;
  }

  void BatchRunner::save_window_start()
  {
    const std::size_t size = model.n_states() * cells.ld(), n_in = model.n_inputs() * cells.ld();
    y_start.assign(cells.y(), cells.y() + size);
    inputs_start.assign(cells.inputs(), cells.inputs() + n_in);
    t_start = t;
  }

  void BatchRunner::restore_window_start()
  {
    std::copy(y_start.begin(), y_start.end(), cells.y());
    std::copy(inputs_start.begin(), inputs_start.end(), cells.inputs());
    t = t_start;
  }

  void BatchRunner::halve_or_throw()
  {
    std::ostringstream what;
    what << "state '" << model.kernels().state_names[failure.state] << "' of cell " << failure.cell
         << " is not finite at t = " << failure.time << " ms (scheme " << TimeIntegrator::scheme_name(scheme)
         << ", time step " << dt / (std::size_t(1) << halvings) << " ms)";
    if (halvings >= max_halvings)
      {
        what << " after " << halvings << " halvings of the time step; last good state at t = "
             << failure.good_time << " ms";
        throw BatchFailure(what.str(), state(failure.cell), failure.good_time);
      }
    ++halvings;
    if (log)
      *log << "  " << what.str() << ": on from t = " << failure.good_time << " ms at "
           << dt / (std::size_t(1) << halvings) << " ms" << std::endl;
  }
} // namespace myocem::cell
