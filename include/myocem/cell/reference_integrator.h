#ifndef MYOCEM_CELL_REFERENCE_INTEGRATOR_H
#define MYOCEM_CELL_REFERENCE_INTEGRATOR_H

#include <myocem/cell/cell_model.h>

#include <memory>
#include <vector>

namespace myocem::cell
{
  /**
   * The verification reference for one cell: SUNDIALS CVODE (variable-order
   * BDF with Newton iterations and a dense difference-quotient Jacobian) at
   * tight tolerances. Inputs are held constant between calls of advance(),
   * which restarts the integrator, so a pulse edge should be a call boundary.
   */
  class ReferenceIntegrator
  {
  public:
    ReferenceIntegrator(const CellModel &model, double relative_tolerance, double absolute_tolerance);
    ~ReferenceIntegrator();

    /// Sets the state and time and restarts the integration.
    void reset(const std::vector<double> &y, double t);

    /// Advances to @p t_end with input values @p inputs (one per input);
    /// restarts if the inputs changed since the last call.
    void advance(double t_end, const std::vector<double> &inputs);

    const std::vector<double> &state() const { return y; }
    double                     time() const { return t; }
    long                       n_steps() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl;
    std::vector<double>   y;
    double                t = 0;
  };
} // namespace myocem::cell

#endif
