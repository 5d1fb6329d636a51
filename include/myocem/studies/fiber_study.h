#ifndef MYOCEM_STUDIES_FIBER_STUDY_H
#define MYOCEM_STUDIES_FIBER_STUDY_H

#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/fibers/fiber_parameters.h>
#include <myocem/fibers/fiber_set.h>
#include <myocem/fibers/monodomain.h>
#include <myocem/studies/study.h>

#include <map>
#include <vector>

namespace myocem::studies
{
  /**
   * Action potentials along the fibers of a box-shaped muscle at a fixed
   * stretch (`set Study type = fibers`): the 1D monodomain with the cell
   * model at every node, fibers distributed over the MPI ranks. Writes
   *  - summary.json: conduction velocity (from the activation times at two
   *    probes, in spatial and in reference length per time), activation time
   *    at the fiber ends, the number of activated nodes per compartment;
   *  - timeseries.csv: Vm at the probes of fiber 0;
   *  - fibers.pvd: the fibers as polylines with Vm (and gamma, if the model
   *    has it) for ParaView.
   */
  class FiberStudy : public Study
  {
  public:
    FiberStudy();
    static void declare_parameters(dealii::ParameterHandler &prm);
    void        parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file) override;
    void        run(const RunContext &context) override;

  private:
    /// Splitting steps of a window: an output interval, or 1 ms without
    /// output; a failed window is retried, and checkpoints lie between them.
    long window_steps() const;

    cell::CellModel                        model;        ///< of type II fibers
    cell::CellModel                        model_type_1; ///< of type I fibers
    cell::Stimulus                         stimulus;
    fibers::FiberParameters                fiber_parameters;
    double                                 stretch = 1, end_time_ms = 0, output_interval_ms = 0;
    double                                 checkpoint_interval_ms = 0;
    unsigned                               max_step_halvings = 3;
    bool                                   diffusion_on_deformed = true;
  };
} // namespace myocem::studies

#endif
