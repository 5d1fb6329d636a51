#ifndef MYOCEM_CELL_BATCH_RUNNER_H
#define MYOCEM_CELL_BATCH_RUNNER_H

#include <myocem/cell/cell_batch.h>
#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/cell/time_integrator.h>

#include <cmath>
#include <vector>

namespace myocem::cell
{
  /**
   * A batch of cells of one model advanced in fixed steps under a stimulus
   * protocol that is the same for every cell; the other inputs (sarcomere
   * length, velocity, ...) are set per cell by the caller. The stimulus is
   * held over each step at its value in the middle of the step.
   */
  class BatchRunner
  {
  public:
    BatchRunner(const CellModel &model, TimeIntegrator::Scheme scheme, double dt_ms, std::size_t n_cells)
      : model(model)
      , cells(n_cells, model.n_states(), model.n_inputs())
      , integrator(model, scheme, n_cells)
      , dt(dt_ms)
      , output_values(model.n_outputs() * cells.ld())
    {
      cells.set_all(model.initial_state());
    }

    CellBatch       &batch() { return cells; }
    const CellModel &cell_model() const { return model; }
    double           time() const { return t; }
    double           time_step() const { return dt; }

    /// Every cell to state @p y at time @p time.
    void reset(const std::vector<double> &y, double time)
    {
      cells.set_all(y);
      t = time;
    }

    /// Advances to @p t_end; calls on_step(t) after every step.
    template <typename OnStep>
    void advance(const double t_end, const Stimulus &stimulus, OnStep on_step)
    {
      const long n_steps = std::lround((t_end - t) / dt);
      const double t0    = t;
      for (long i = 0; i < n_steps; ++i)
        {
          const double ts = t0 + i * dt;
          const double I  = stimulus.current(ts + 0.5 * dt);
          for (std::size_t c = 0; c < cells.n_cells(); ++c)
            cells.input(0, c) = I;
          integrator.step(cells, ts, dt);
          t = t0 + (i + 1) * dt;
          on_step(t);
        }
    }

    void advance(const double t_end, const Stimulus &stimulus)
    {
      advance(t_end, stimulus, [](double) {});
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
    std::vector<double> state(std::size_t c) const
    {
      std::vector<double> y(model.n_states());
      for (unsigned k = 0; k < model.n_states(); ++k)
        y[k] = cells.state(k, c);
      return y;
    }

  private:
    const CellModel    &model;
    CellBatch           cells;
    TimeIntegrator      integrator;
    double              dt;
    double              t = 0;
    std::vector<double> output_values;
  };
} // namespace myocem::cell

#endif
