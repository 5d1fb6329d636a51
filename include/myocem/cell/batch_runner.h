#ifndef MYOCEM_CELL_BATCH_RUNNER_H
#define MYOCEM_CELL_BATCH_RUNNER_H

#include <myocem/base/input_error.h>
#include <myocem/cell/cell_batch.h>
#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/cell/time_integrator.h>

#include <algorithm>
#include <cmath>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

namespace myocem::cell
{
  /**
   * The NumericalFailure of a BatchRunner whose halvings are spent: the
   * message names the state, the cell and the time; it carries the last good
   * state of the failed cell, for the study to write.
   */
  class BatchFailure : public NumericalFailure
  {
  public:
    BatchFailure(const std::string &message, std::vector<double> last_good_state, double last_good_time)
      : NumericalFailure(message)
      , last_good_state(std::move(last_good_state))
      , last_good_time(last_good_time)
    {}

    /// The same failure, its message prefixed by where it happened and
    /// followed by @p then (what was written, say).
    BatchFailure in(const std::string &where, const std::string &then = "") const
    {
      return BatchFailure(where + ": " + what() + then, last_good_state, last_good_time);
    }

    std::vector<double> last_good_state;
    double              last_good_time; ///< ms
  };

  /**
   * A batch of cells of one model advanced in fixed steps under a stimulus
   * protocol that is the same for every cell; the other inputs (sarcomere
   * length, velocity, ...) are set per cell by the caller. The stimulus is
   * held over each step at its value in the middle of the step.
   *
   * Retry with smaller steps: the steps go in windows (0.1 ms by default).
   * When a state of any cell is NaN or infinite at a window's end, the
   * window is done again with every substep checked to find where it arose,
   * and the batch goes back to the window's start, together with its inputs and the observer (see
   * advance()), and goes on with each step of dt taken as two substeps,
   * up to max_step_halvings times in all. The smaller step is kept for the
   * rest of the run: an explicit scheme beyond its stability limit grows an
   * oscillation that returns at the larger step. The observer still sees
   * the steps of dt, so its samples do not change with the halvings. When
   * the halvings are spent, the batch is left at the window's start (the
   * last good state) and BatchFailure names the time, state and cell.
   */
  class BatchRunner
  {
  public:
    /// An observer of advance() that observes nothing.
    struct NoObserver
    {
      void step(double) {}
      void window_done() {}
    };

    BatchRunner(const CellModel &model, TimeIntegrator::Scheme scheme, double dt_ms, std::size_t n_cells);

    /// Up to @p max_halvings halvings of the step in all, the first
    /// @p halvings_done of them already made (by an earlier run with the
    /// same step, so that it is not found again); windows of @p window_ms.
    /// Each halving is reported on @p log, if given.
    void set_step_retry(unsigned max_halvings, unsigned halvings_done = 0, double window_ms = 0.1,
                        std::ostream *log = nullptr);

    CellBatch       &batch() { return cells; }
    const CellModel &cell_model() const { return model; }
    double           time() const { return t; }
    double           time_step() const { return dt; }
    /// Halvings of the step made so far: the batch steps by dt / 2^halvings.
    unsigned step_halvings() const { return halvings; }

    /// Every cell to state @p y at time @p time.
    void reset(const std::vector<double> &y, double time)
    {
      cells.set_all(y);
      t = time;
    }

    /**
     * Advances to @p t_end; calls observer.step(t) after every step of dt
     * (it may read states and outputs and set the inputs of the next step)
     * and observer.window_done() after every window that succeeded (where
     * it may write what it buffered). The observer must be copyable: a
     * retried window starts again from a copy of the observer made at the
     * window's start.
     */
    template <typename Observer>
    void advance(double t_end, const Stimulus &stimulus, Observer &observer);

    /// Advances to @p t_end without observing the steps.
    void advance(double t_end, const Stimulus &stimulus)
    {
      NoObserver none;
      advance(t_end, stimulus, none);
    }

    /// Evaluates the model's outputs at the current states; output k of
    /// cell c is then output(k, c).
    void evaluate_outputs()
    {
      model.kernels().outputs(cells.n_cells(), t, cells.y(), cells.ld(), model.parameters().data(),
                              cells.inputs(), output_values.data());
    }
    double output(unsigned k, std::size_t c) const { return output_values[k * cells.ld() + c]; }

    /// The state of cell @p c.
    std::vector<double> state(std::size_t c) const;

    /// Where the last failed step happened (valid after one).
    struct Failure
    {
      unsigned    state;     ///< index of the first state found not finite
      std::size_t cell;      ///< the cell it belongs to
      double      time;      ///< end of the substep that produced it, ms
      double      good_time; ///< the window's start, where the batch was left, ms
    };
    const Failure &last_failure() const { return failure; }

  private:
    /// One step of dt from @p ts in 2^halvings substeps; with @p check,
    /// false (and the failure recorded) as soon as a state stops being
    /// finite.
    bool step(double ts, const Stimulus &stimulus, bool check);
    /// Whether all states are finite; if not, records the first one that
    /// is not as the failure at @p time.
    bool record_failure(double time);
    void save_window_start();
    void restore_window_start();
    /// Halves the step or, with the halvings spent, throws BatchFailure.
    void halve_or_throw();

    const CellModel       &model;
    CellBatch              cells;
    TimeIntegrator         integrator;
    TimeIntegrator::Scheme scheme;
    double                 dt;
    double              t = 0;
    std::vector<double> output_values;

    unsigned            max_halvings  = 0;
    unsigned            halvings      = 0;
    double              window_length = 0.1;
    std::vector<double> y_start, inputs_start;
    double              t_start = 0;
    Failure             failure{};
    std::ostream       *log = nullptr;
  };


  template <typename Observer>
  void BatchRunner::advance(const double t_end, const Stimulus &stimulus, Observer &observer)
  {
    const long n_steps = std::lround((t_end - t) / dt);
    const long window  = std::max(1L, std::lround(window_length / dt));
    const double t0    = t;
    for (long w0 = 0; w0 < n_steps; w0 += window)
      {
        const long w1 = std::min(n_steps, w0 + window);
        save_window_start();
        const Observer observer_start = observer;
        for (;;)
          {
            // The states are checked at the window's end only: a state that
            // is NaN or infinite stays so in every scheme (each updates y
            // by adding to it), so none is missed, and the check costs one
            // pass per window instead of one per step.
            for (long i = w0; i < w1; ++i)
              {
                step(t0 + i * dt, stimulus, false);
                t = t0 + (i + 1) * dt;
                observer.step(t);
              }
            if (record_failure(t))
              break;
            // Found: the window again, the same way (a copy of the observer
            // sets the same inputs), checked at every substep to locate the
            // failure, which is then retried or reported.
            restore_window_start();
            Observer probe = observer_start;
            for (long i = w0; i < w1 && step(t0 + i * dt, stimulus, true); ++i)
              probe.step(t0 + (i + 1) * dt);
            restore_window_start();
            observer = observer_start;
            halve_or_throw();
          }
        observer.window_done();
      }
  }
} // namespace myocem::cell

#endif
