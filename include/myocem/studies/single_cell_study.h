#ifndef MYOCEM_STUDIES_SINGLE_CELL_STUDY_H
#define MYOCEM_STUDIES_SINGLE_CELL_STUDY_H

#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/studies/study.h>

#include <string>
#include <vector>

namespace myocem::studies
{
  /**
   * One cell of a CellML model under a stimulus protocol
   * (`set Study type = single cell`). Integrates with a fixed-step scheme
   * or with the CVODE reference, samples every time step for the peaks
   * (with parabolic interpolation) and writes
   *  - timeseries.csv: time_ms and every state with a role, with units,
   *  - summary.json: peak_<role>_<unit> and time_of_peak_<role>_ms of every
   *    role state, and peak_<role>_per_pulse_<unit> for several pulses,
   *  - final_state.txt: a state file to start another run from.
   */
  class SingleCellStudy : public Study
  {
  public:
    SingleCellStudy();
    static void declare_parameters(dealii::ParameterHandler &prm);
    void        parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file) override;
    void        run(const RunContext &context) override;

  private:
    cell::CellModel     model;
    cell::Stimulus      stimulus;
    std::string         scheme;
    double              end_time_ms = 0, dt_ms = 0, output_interval_ms = 0;
    double              rtol = 0, atol = 0;
    unsigned            max_step_halvings = 3;
  };
} // namespace myocem::studies

#endif
