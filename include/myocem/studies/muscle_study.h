#ifndef MYOCEM_STUDIES_MUSCLE_STUDY_H
#define MYOCEM_STUDIES_MUSCLE_STUDY_H

#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/coupling/coupled_muscle.h>
#include <myocem/emg/emg_recorder.h>
#include <myocem/fibers/fiber_parameters.h>
#include <myocem/io/vtu_writer.h>
#include <myocem/mechanics/material.h>
#include <myocem/mechanics/quasi_static_solver.h>
#include <myocem/studies/study.h>

#include <memory>
#include <vector>

namespace dealii
{
  class TimerOutput;
}

namespace myocem::studies
{
  /**
   * The chemo-electro-mechanical muscle (`set Study type = muscle`): fibers
   * with the half-sarcomere model embedded in the 3D body, coupled by the
   * staggered scheme of coupling::CoupledMuscle. The paper's protocol
   * (Section 3.2): the passive prestretch along the fibers by moving the
   * end face (no simulated time elapses), then the stimulus with the end
   * face fixed or moving at a constant velocity. Several stretches give a
   * force-length relation (one simulation each).
   *
   * Writes summary.json (peak, passive and active nominal stress, twitch
   * rise time, stress-time integral, sarcomere length range, conduction
   * velocity, coupling residual), timeseries.csv (time_ms,
   * nominal_stress_N_per_cm2, ...) with its PNG plot, and body.pvd /
   * fibers.pvd for ParaView (the deformed body; Vm, gamma, l_S on the
   * deformed fibers); with `EMG/Output interval` > 0 the surface EMG
   * (emg::EmgRecorder) on the deformed or the reference body.
   */
  class MuscleStudy : public Study
  {
  public:
    MuscleStudy();
    static void declare_parameters(dealii::ParameterHandler &prm);
    void        parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file) override;
    void        run(const RunContext &context) override;

  private:
    struct Prepared;
    /// What a run costs each rank (doc/scaling.md): the largest rank's
    /// bytes of fiber and transfer data and bytes sent per mechanics step,
    /// and the mean Krylov iterations per linear solve (0: direct solver).
    struct ParallelCosts
    {
      double max_rank_fiber_bytes = 0, max_rank_exchange_bytes_per_step = 0, linear_iterations_per_solve = 0;
      double max_rank_setup_fiber_bytes = 0;
      std::size_t n_dofs = 0, max_rank_fibers = 0;
      /// Quadrature points of all ranks that no fiber node reaches.
      std::size_t points_without_fiber_nodes = 0;
    };
    /// Collective.
    static ParallelCosts parallel_costs(const Prepared &prepared);
    static void          add_parallel_summary(io::SummaryWriter &out, const ParallelCosts &costs);

    struct Result
    {
      double passive = 0, peak = 0, peak_time = 0, integral = 0, min_ls = 0, max_ls = 0, velocity = 0;
      double max_residual = 0, max_volume_change = 0, end_time = 0, end_area = 0; // end_area: cm^2
      unsigned steps = 0, newton_iterations = 0, step_halvings = 0;
      ParallelCosts parallel;
    };
    /// The time course of one stretch into @p result, which holds what was
    /// measured also when the run stops with an exception: the passive
    /// stress once the prestretch is done, end_time the last good state.
    void run_one(double stretch, bool write_output, const RunContext &context, Result &result) const;

    /// The prestretched body and the coupled muscle on it, ready to start.
    struct Prepared
    {
      std::unique_ptr<mechanics::QuasiStaticSolver> solver;
      std::unique_ptr<cell::CellModel>              type_2, type_1; // calibrated
      std::unique_ptr<coupling::CoupledMuscle>      muscle;
      double                                        passive = 0, L0 = 0; // N/cm^2, cm
    };
    Prepared prepare(double stretch, const RunContext &context, dealii::TimerOutput *timer) const;
    /// The whole-muscle force-velocity experiment (Fig. 7).
    void run_force_velocity(const RunContext &context) const;

    cell::CellModel                          model, model_type_1;
    cell::Stimulus                           stimulus;
    fibers::FiberParameters                  fiber_parameters;
    std::unique_ptr<mechanics::Material>   material;
    mechanics::QuasiStaticSolver::Parameters geometry;
    /// Fibers/Geometry = laplace: the potential that gave the fibers and gives a0.
    std::shared_ptr<const fibers::LaplaceFibers> laplace_fibers;
    fibers::LaplaceFibers::Coverage              laplace_coverage;
    /// Traces the fibers of Fibers/Geometry = laplace through the body (parse time).
    void trace_laplace_fibers(const ParameterFile &file);
    /// The reference fibers (laplace_fibers.txt, laplace_fibers.pvd), collectively.
    void write_laplace_fibers(const RunContext &context) const;
    /// With tendons: tendon_force.csv and .png from the time course, and the peak force.
    bool has_tendons() const { return geometry.fusiform || !geometry.volume_materials.empty(); }
    std::vector<double>                      stretches;
    double   max_increment = 0.05, dt_3d = 1, end_time = 200, velocity = 0, velocity_start = 0;
    double   output_interval = 0, calibration_frequency = 100, calibration_time = 400;
    bool     clip_negative_gamma = false, extrapolate_body = false;
    coupling::FiberDistribution fiber_distribution = coupling::FiberDistribution::subdomain;
    double                      node_partition_work = 0.03; ///< per fiber node, against a 3D cell
    unsigned                    fiber_output_stride = 1;
    std::vector<std::size_t>    fiber_output_list; ///< Muscle/Fiber output list, sorted
    io::SeriesFormat            output_format       = io::SeriesFormat::vtu;
    bool                        diffusion_on_reference = false; ///< Paper compatibility/Diffusion geometry
    double                      cell_velocity_factor   = 1;     ///< Paper compatibility/Cell velocity factor
    bool                        gauss_point_mean       = false; ///< Paper compatibility/Homogenization
    bool     stop_at_zero_overlap = false, force_velocity = false, direction_from_fibers = true;
    double   activation_time = 300, velocity_window = 10, vmax_guess = 2;
    std::vector<double> velocity_fractions;
    unsigned n_nearest            = 4;
    unsigned max_step_halvings    = 3;
    double   checkpoint_interval  = 0; ///< ms, 0: none
    /// The surface EMG of the time course (`EMG/Output interval` > 0);
    /// mutable: run_one() records into it.
    mutable emg::EmgRecorder emg;

    /// With several stretches (force-length) checkpoints hold the stretches
    /// done, not the time course of one.
    bool sequence_checkpoints() const { return checkpoint_interval > 0 && stretches.size() > 1; }
  };
} // namespace myocem::studies

#endif
