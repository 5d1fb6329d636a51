#ifndef MYOCEM_STUDIES_HALF_SARCOMERE_STUDY_H
#define MYOCEM_STUDIES_HALF_SARCOMERE_STUDY_H

#include <myocem/cell/batch_runner.h>
#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/cell/time_integrator.h>
#include <myocem/studies/study.h>

#include <string>
#include <utility>
#include <vector>

namespace myocem::studies
{
  /**
   * The single half-sarcomere experiments of Heidlauf & Roehrle (2014),
   * Section 3.1 (`set Study type = half sarcomere`), on a model with the
   * non-isometric cross-bridge extension:
   *  - twitch: one stimulus at a fixed sarcomere length; the rise time of
   *    gamma (stimulus onset to its maximum) and its peak;
   *  - force velocity (Fig. 4): for each (nu, theta) set, an isometric
   *    tetanus, then constant sarcomere velocities with Phi held at the
   *    optimal length; gamma averaged over the last stimulation period
   *    relative to the isometric continuation; vmax found by the program;
   *  - shortening (Fig. 5): an isometric tetanus, then shortening at fractions
   *    of vmax with the sarcomere length integrated and Phi applied.
   * The normalization of gamma is computed by the program (see
   * cell/active_stress_calibration.h).
   */
  class HalfSarcomereStudy : public Study
  {
  public:
    HalfSarcomereStudy();
    static void declare_parameters(dealii::ParameterHandler &prm);
    void        parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file) override;
    void        run(const RunContext &context) override;

  private:
    void run_twitch(const RunContext &context);
    void run_force_velocity(const RunContext &context);
    void run_shortening(const RunContext &context);

    /// The model with (nu, theta) set and gamma calibrated.
    cell::CellModel prepared_model(double nu, double theta, const RunContext &context);
    /// State after the isometric tetanus at the sarcomere length.
    std::vector<double> isometric_state(const cell::CellModel &model, const RunContext &context);
    /// gamma averaged over the last stimulation period of a velocity phase,
    /// for each velocity (um/ms, lengthening > 0), from the isometric state.
    std::vector<double> gamma_at_velocities(const cell::CellModel &model, const std::vector<double> &y0,
                                            const std::vector<double> &velocities, const RunContext &context);
    /// The shortening rate (um/ms, > 0) at which gamma vanishes.
    double find_vmax(const cell::CellModel &model, const std::vector<double> &y0, const RunContext &context);
    cell::Stimulus tetanus(double from, double to) const;

    /// Gives @p run the study's retry, starting from the halvings that
    /// earlier runs needed.
    void set_retry(cell::BatchRunner &run, const RunContext &context) const;
    /// run.advance(), keeping the halvings it needed for the later runs.
    template <typename Observer>
    void advance(cell::BatchRunner &run, double t_end, const cell::Stimulus &stimulus, Observer &observer);
    /// Writes last_good_state.txt of a failure, then throws it on, its
    /// message prefixed by @p where and naming the files written.
    [[noreturn]] void stop(const cell::BatchFailure &failure, const cell::CellModel &model,
                           const std::string &where, const RunContext &context,
                           const std::string &also_written = "") const;

    cell::CellModel                        model;
    cell::Stimulus                         stimulus;
    cell::TimeIntegrator::Scheme           scheme = cell::TimeIntegrator::Scheme::semi_implicit;
    std::string                            experiment;
    double                                 dt_ms = 0, end_time_ms = 0;
    double                                 sarcomere_length_um = 2.4, frequency_hz = 100;
    double                                 isometric_ms = 500, velocity_ms = 100, shortening_ms = 150;
    double                                 calibration_ms = 400;
    unsigned                               velocity_points = 21;
    std::vector<std::pair<double, double>> parameter_sets; // (nu, theta)
    std::vector<double>                    shortening_fractions;
    unsigned                               max_step_halvings = 3;
    /// Halvings of the time step needed so far (they are kept, see
    /// cell::BatchRunner).
    unsigned step_halvings = 0;
  };
} // namespace myocem::studies

#endif
