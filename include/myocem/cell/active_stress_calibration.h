#ifndef MYOCEM_CELL_ACTIVE_STRESS_CALIBRATION_H
#define MYOCEM_CELL_ACTIVE_STRESS_CALIBRATION_H

#include <myocem/cell/cell_model.h>
#include <myocem/cell/time_integrator.h>

#include <cstddef>
#include <iosfwd>

namespace myocem::cell
{
  /**
   * The normalization of the active stress gamma (Heidlauf & Roehrle 2014,
   * eq. 6), computed by the program for the model and its parameters:
   *  - B(0, 0) = B of the model's initial state ([A2]_0 x0, since x1 = 0
   *    and x2 = x0 there), the fast model having no practical rest state;
   *  - B(fs_max, 0) = the maximum of B over an isometric run at
   *    @p frequency_hz of @p duration_ms (the fast model fatigues under
   *    100 Hz: B peaks near 230 ms, then falls).
   * Results are cached per model, parameter values and run settings, so a
   * study that needs the same calibration twice computes it once.
   */
  struct ActiveStressCalibration
  {
    double B_rest;          ///< uM um
    double B_max;           ///< uM um
    double   time_of_B_max; ///< ms
    unsigned step_halvings; ///< of the time step, by the retry of BatchRunner
  };

  /// The model needs an output "B" and inputs "sarcomere length" and
  /// "sarcomere velocity" (the Heidlauf 2014 extension); InputError if not.
  /// A state that becomes NaN or infinite is retried with up to
  /// @p max_step_halvings halvings of the step (see BatchRunner); then
  /// BatchFailure; each halving is reported on @p log, if given.
  ActiveStressCalibration calibrate_active_stress(const CellModel &model, TimeIntegrator::Scheme scheme,
                                                  double dt_ms, double frequency_hz, double duration_ms,
                                                  double amplitude, double pulse_duration_ms,
                                                  unsigned max_step_halvings = 3, std::ostream *log = nullptr);

  /// Number of calibrations computed so far (each cached result counts once).
  std::size_t n_computed_calibrations();

  /// Sets the model's parameters B_rest and B_max (heidlauf_xb/B_rest, B_max).
  void apply_calibration(CellModel &model, const ActiveStressCalibration &calibration);
} // namespace myocem::cell

#endif
