#ifndef MYOCEM_STUDIES_FIBER_STUDY_H
#define MYOCEM_STUDIES_FIBER_STUDY_H

#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/emg/emg_recorder.h>
#include <myocem/fibers/fiber_parameters.h>
#include <myocem/fibers/fiber_set.h>
#include <myocem/fibers/monodomain.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/io/vtu_writer.h>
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
   *    has it) for ParaView;
   *  - with `EMG/Output interval` > 0, the surface EMG of the fibers in the
   *    box (emg::EmgRecorder): emg.csv, emg.png, emg_skin.pvd.
   */
  class FiberStudy : public Study
  {
  public:
    FiberStudy();
    static void declare_parameters(dealii::ParameterHandler &prm);
    void        parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file) override;
    void        run(const RunContext &context) override;

  private:
    /// Splitting steps of a window: an EMG interval, an output interval, or
    /// 1 ms without output; a failed window is retried, and checkpoints lie between them.
    long window_steps() const;

    /// What a run writes into as it goes, with the fibers of this rank.
    struct Outputs
    {
      std::vector<fibers::FiberGroup> groups;
      io::TimeseriesWriter            csv; ///< open on rank 0
      std::vector<std::string>        csv_columns;
      io::PolylineSeries              vtu;
    };
    /// The fibers of this rank at t as polylines (Vm, gamma, l_S, fiber number).
    io::PolylineData fiber_output(const std::vector<fibers::FiberGroup> &groups, double t) const;
    /// The splitting steps k0 to k1 of every fiber, the window retried at
    /// halved steps while a state is not finite (NumericalFailure when the
    /// halvings are spent, after the outputs of the last good state).
    void advance_with_retry(Outputs &out, long k0, long k1, unsigned &halvings,
                            std::vector<fibers::MonodomainSolver::State> &backup, const RunContext &context) const;
    void write_fiber_checkpoint(Outputs &out, long steps_done, unsigned halvings,
                                const RunContext &context) const;
    /// Restores the checkpoint of the run in the output directory; returns its step.
    long restore_fiber_checkpoint(Outputs &out, unsigned &halvings, const RunContext &context) const;
    /// Conduction velocities, activation times and activated fractions per fiber.
    void write_summary(const std::vector<fibers::FiberGroup> &groups, const fibers::FiberCatalog &catalog,
                       unsigned halvings, const RunContext &context) const;

    cell::CellModel                        model;        ///< of type II fibers
    cell::CellModel                        model_type_1; ///< of type I fibers
    cell::Stimulus                         stimulus;
    fibers::FiberParameters                fiber_parameters;
    double                                 stretch = 1, end_time_ms = 0, output_interval_ms = 0;
    io::SeriesFormat                       output_format = io::SeriesFormat::vtu;
    double                                 checkpoint_interval_ms = 0;
    unsigned                               max_step_halvings = 3;
    bool                                   diffusion_on_deformed = true;
    emg::EmgRecorder                       emg;
  };
} // namespace myocem::studies

#endif
