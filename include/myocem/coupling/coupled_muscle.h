#ifndef MYOCEM_COUPLING_COUPLED_MUSCLE_H
#define MYOCEM_COUPLING_COUPLED_MUSCLE_H

#include <myocem/coupling/fiber_ownership.h>
#include <myocem/coupling/fiber_to_tissue.h>
#include <myocem/base/node_exchange.h>
#include <myocem/fibers/fiber_parameters.h>
#include <myocem/io/vtu_writer.h>
#include <myocem/mechanics/material_points.h>
#include <myocem/mechanics/quasi_static_solver.h>

#include <mpi.h>

#include <iosfwd>
#include <functional>
#include <memory>
#include <vector>

namespace dealii
{
  class TimerOutput;
}

namespace myocem::coupling
{
  /**
   * The chemo-electro-mechanical muscle: fibers (monodomain with a
   * half-sarcomere model at every node) embedded in the 3D body, coupled
   * by a staggered scheme (Heidlauf & Roehrle 2014, Sections 2.1, 2.5). One
   * step from t to t + dt_3D:
   *  1. every fiber advances by dt_3D / dt_splitting splitting steps, with
   *     the sarcomere length l_S = lambda_f l_S0 and the element lengths of
   *     the deformed fiber from the end of the previous step, and the
   *     predicted rate: the previous step's increment of lambda_f;
   *  2. gamma of all nodes, and its sensitivity to the stretch increment
   *     through the cross-bridge distortions (x1, x2 move by dl_S / 2: the
   *     attached cross-bridges are stiff springs), are homogenized onto the
   *     3D quadrature points (FiberToTissue, mesh-independent);
   *  3. the quasi-static 3D problem is solved at t + dt_3D with gamma
   *     linearized in the fiber stretch about the predicted one;
   *  4. lambda_f = |F a0| and u at every fiber node (located once on the
   *     undeformed mesh) give the new sarcomere lengths, rates and element
   *     lengths; x1 and x2 are corrected by half the difference of the
   *     actual and the predicted sarcomere length increments.
   * Without step 2's sensitivity (lagged kinematics only) the scheme is
   * unstable for any practical dt_3D: quasi-static tissue with a
   * velocity-dependent active force under explicit coupling amplifies
   * errors by about c / (K dt), c the cross-bridges' effective damping and
   * K the tissue stiffness (doc/coupling.md).
   * Lagged by one step: l_S in the force-length relation and the
   * attachment rates during step 1. The coupling residual of a step is max
   * |actual - predicted increment of lambda_f| over the nodes.
   *
   * Fibers are distributed as whole fibers over the ranks, by default each
   * to the rank whose 3D subdomain holds its middle node; the 3D mesh by
   * p4est. A rank's quadrature points get gamma from the few fiber nodes
   * near them (FiberToTissue), sent point-to-point by the ranks that own
   * those nodes (NodeExchange); the kinematics go the other way through
   * RemotePointEvaluation. No rank holds a field over all fiber nodes, and
   * the arithmetic of every node and point does not depend on the rank
   * count.
   */
  class CoupledMuscle
  {
  public:
    struct Parameters
    {
      double   dt_3d_ms          = 1.0;
      unsigned n_nearest_fibers  = 4;
      /// A step that fails numerically is retried as two steps of half the
      /// size, at most this many times nested (dt_3D / 2^n), provided the
      /// halves are whole multiples of the splitting steps.
      unsigned max_step_halvings = 3;
      /// Eq. 6 lets gamma fall below 0 where B drops below B(0,0) (fast
      /// shortening, or near the end of filament overlap, where Phi' (B -
      /// B_rest) then gives the fibers a negative active stiffness). true:
      /// the tissue gets max(gamma, 0), with no stretch sensitivity where
      /// gamma < 0; the fibers' own gamma stays as computed.
      bool clip_negative_gamma = false;
      /// The start of each 3D solve: false, the last solution with the end
      /// face's change spread linearly along the fibers; true, the last two
      /// solutions extrapolated linearly in time (u and p), which is closer
      /// when gamma changes smoothly: fewer Newton iterations.
      bool extrapolate_body = false;
      FiberDistribution fiber_distribution = FiberDistribution::subdomain;
      /// fiber_output() writes the fibers whose global number is a multiple
      /// of this (1: all of them): the output of a large muscle.
      unsigned fiber_output_stride = 1;
      /// If not empty: fiber_output() writes these fibers (by their
      /// numbers) and no others, whatever the stride. Sorted.
      std::vector<std::size_t> fiber_output_list;
      /// true: the action potential travels in reference coordinates (the
      /// fiber's undeformed element lengths), as a cable solved on the
      /// undeformed fiber mesh would; false, the default: on the deformed
      /// fiber, as the model section describes. The conduction velocity is
      /// reported in deformed length either way.
      bool diffusion_on_reference = false;
      /// How gamma, its stretch sensitivity and the increment reach the
      /// quadrature points: false, the default, interpolated from the
      /// nearest fibers (FiberToTissue, independent of the mesh); true, the
      /// mean over the fiber nodes nearest to each Gauss point of their
      /// cell, 0 where there are none (gauss_point_mean(), the geometric
      /// homogenization of the paper's code).
      bool gauss_point_mean = false;
      /// The half-sarcomeres see this times the rate of their length (and
      /// move their distortions by this times its increments): 1, the
      /// default, the physical rate; below 1, the weaker coupling of the
      /// paper code's relative velocity (doc/paper_comparison.md); 0,
      /// cells that stay isometric however the fibers move.
      double cell_velocity_factor = 1;
      /// Bytes of fiber geometry the caller held for the set-up before
      /// (the pieces of nearest_fiber_direction()), for max_rank_setup_fiber_bytes().
      std::size_t setup_direction_bytes = 0;
    };

    CoupledMuscle(mechanics::QuasiStaticSolver &solver, const std::vector<fibers::Fiber> &all_fibers,
                  const cell::CellModel &type_2_model, const cell::CellModel &type_1_model,
                  const fibers::FiberParameters &fiber_parameters, const cell::Stimulus &stimulus,
                  const Parameters &p, MPI_Comm comm);
    /// The same from a catalog of the fibers: each rank takes its own
    /// fibers and the pieces of those near its quadrature points, and
    /// nothing over all fibers.
    CoupledMuscle(mechanics::QuasiStaticSolver &solver, std::shared_ptr<const fibers::FiberCatalog> catalog,
                  const cell::CellModel &type_2_model, const cell::CellModel &type_1_model,
                  const fibers::FiberParameters &fiber_parameters, const cell::Stimulus &stimulus,
                  const Parameters &p, MPI_Comm comm);

    /// Takes the fiber kinematics from the current 3D state (after the
    /// prestretch), with zero rates. Collective.
    void initialize();

    /// One staggered step from @p t (ms) to t + dt_3D; the end face at @p
    /// end_displacement (cm) at t + dt_3D, moving linearly within the step.
    /// A step that fails (NumericalFailure) is retried as two half steps,
    /// recursively up to Parameters::max_step_halvings; if the smallest
    /// still fails, the state of t is restored and NumericalFailure thrown,
    /// naming the time, the field and the location. @p log gets a line per
    /// halving. Returns the Newton iterations. Collective.
    unsigned step(double t, double end_displacement, std::ostream *log);

    /// Halvings of the step done so far (each counts once per level).
    unsigned step_halvings() const { return halvings; }

    /// Called before each attempt at a step of @p dt from @p t; a test
    /// makes it throw NumericalFailure to exercise the retry.
    std::function<void(double t, double dt)> fault_injection;

    /// The whole coupled state in memory (cells, fibers, 3D body), to run
    /// several branches from one activated state.
    struct State
    {
      std::vector<fibers::MonodomainSolver::State> fibers;
      std::vector<std::vector<double>>             lambda, increment;
      std::vector<double>                          probe_distance, q_lambda;
      mechanics::QuasiStaticSolver::State          body;
      dealii::TrilinosWrappers::MPI::Vector        previous_body; ///< the body's solution a step earlier (empty: none)
      double                                       end_displacement = 0, dt_last = 0;
    };
    /// Saving renews the 3D factorization at the next step, so that the run
    /// and every branch restored from the state are identical.
    State save_state();
    void  restore_state(const State &state);

    /// save_state() as bytes, and back (same rank count): checkpoint files.
    std::string checkpoint_data();
    void        restore_checkpoint_data(const std::string &data);

    double coupling_residual() const { return last_residual; }
    /// Over all nodes of all ranks, at the current time (um).
    double min_sarcomere_length() const;
    double max_sarcomere_length() const;
    /// Smallest overlap Phi of the force-length relation over all nodes (1 if the model has none).
    double min_overlap(double t) const;

    /// Conduction velocity (m/s) over the fibers that fired: deformed
    /// distance between the probes over the difference of their activation
    /// times; NaN if none fired. Collective.
    double conduction_velocity() const;

    /// The fibers of this rank on the deformed body with Vm, gamma, l_S
    /// (every Parameters::fiber_output_stride-th fiber of the muscle, or
    /// those of Parameters::fiber_output_list).
    io::PolylineData fiber_output(double t) const;

    /// An observer of the fibers inside the 3D steps (the EMG): step() calls
    /// @p f after every splitting step that ends at a whole multiple of @p
    /// interval_ms, with every cell at that time. A step that is retried
    /// calls it again for the same times. Collective.
    void set_sample_callback(double interval_ms, std::function<void(double t)> f);
    /// This rank's fibers: their numbers in the muscle and their reference
    /// nodes (cm), in the order of membrane_potentials() and deformed_positions().
    std::vector<std::pair<std::size_t, std::vector<dealii::Point<3>>>> local_fibers() const;
    /// Vm (mV) at the nodes of this rank's fibers, fiber after fiber.
    std::vector<double> membrane_potentials() const;
    /// Deformed positions (cm) of the nodes of this rank's fibers, fiber
    /// after fiber (those of the end of the last 3D step).
    std::vector<dealii::Point<3>> deformed_positions() const;

    void set_timer(dealii::TimerOutput *t) { timer = t; }
    /// The TimerOutput section "fibers (0D + 1D)" split by the fiber
    /// solvers' own clocks: wall seconds so far in the cell models and in
    /// the 1D diffusion, the largest over the ranks. Collective.
    std::pair<double, double> fiber_seconds() const;
    /// Cell steps taken so far over all fiber nodes of all ranks (the 0D
    /// work), and the number of fiber nodes. Collective.
    double      cell_steps() const;
    std::size_t n_fiber_nodes() const { return total_nodes; }

    /// The largest rank's bytes of fiber data (cells, 1D systems, fiber
    /// kinematics) and fiber-tissue transfer data (the homogenization, the
    /// node and point fields, the exchange pattern and buffers), counted
    /// from the arrays it holds. Collective.
    double max_rank_fiber_bytes() const;
    /// The largest rank's bytes sent to other ranks per mechanics step in
    /// the transfers: gamma, its sensitivity and the increment (3 numbers
    /// per node) and the kinematics (12 numbers per fiber node evaluated
    /// for another rank), payload only. Collective.
    double max_rank_exchange_bytes_per_step() const;
    /// The largest number of fibers on one rank. Collective.
    std::size_t max_rank_fibers() const;
    /// The largest rank's bytes of fiber geometry during the set-up: the
    /// catalog, the ownership directory and the pieces of the fibers near
    /// its points (those of its own fibers are in max_rank_fiber_bytes()).
    double max_rank_setup_fiber_bytes() const;
    /// The quadrature points of all ranks that no fiber node reaches (their
    /// gamma is 0): none with the nearest-fiber interpolation, those of
    /// cells or Gauss points without fiber nodes with the Gauss point mean.
    /// Collective.
    std::size_t points_without_fiber_nodes() const;
    /// The fiber nodes of the muscle that no quadrature point takes its
    /// value from: with the Gauss point mean, those in no 3D cell (a fiber
    /// that leaves the mesh); 0 with the nearest-fiber interpolation, which
    /// does not assign nodes. Collective.
    std::size_t fiber_nodes_outside_cells() const;

  private:
    struct LocalFiber
    {
      fibers::FiberGroup              *group;
      std::size_t                      index;   ///< in the group's solver
      std::size_t                      first;   ///< of its nodes among this rank's material points
      std::size_t                      global_first; ///< of its nodes in the global node numbering
      std::vector<dealii::Tensor<1, 3>> a0;     ///< reference tangent per node
      std::vector<double>              lambda;  ///< current fiber stretch per node
      std::vector<double>              increment; ///< predicted increment of lambda of the running step
      std::vector<dealii::Point<3>>    x;       ///< deformed positions
      std::size_t                      probe_a, probe_b;
      double                           probe_distance = -1; ///< deformed, at the later activation
      bool                             probes_beyond_junction = true; ///< both probes on one side of the junction
    };

    void transfer_kinematics(double dt);
    /// One attempt at a step of @p dt without retry.
    unsigned single_step(double t, double dt, double end_displacement);
    /// A step of @p dt, halved on failure down to @p depth_left more levels.
    unsigned step_with_retry(double t, double dt, double end_displacement, unsigned depth_left, const State *backup,
                             std::ostream *log);
    /// The state without renewing the factorization (the retry's backup).
    State snapshot() const;
    /// Throws NumericalFailure on all ranks if any rank's fiber node has a
    /// non-finite gamma (in @p node_gamma) or Vm.
    void check_finite(double t) const;

    mechanics::QuasiStaticSolver                  &solver;
    double                                         l_s0;
    Parameters                                     parameters;
    MPI_Comm                                       comm;
    std::vector<fibers::FiberGroup>                groups;
    std::vector<LocalFiber>                        local;
    std::unique_ptr<mechanics::MaterialPoints>     points;
    std::unique_ptr<FiberToTissue>                 homogenization;
    std::unique_ptr<NodeExchange>                  exchange;
    std::size_t                                    total_nodes = 0;
    std::size_t                                    setup_fiber_bytes = 0;
    /// This rank's nodes (in the order of its material points), and the
    /// nodes its quadrature points need (FiberToTissue::needed_nodes()).
    std::vector<double> node_gamma, node_slope, node_increment, needed_gamma, needed_slope, needed_increment;
    std::vector<double> q_gamma, q_slope, q_increment, q_lambda, scratch;
    /// Stretch perturbation of the sensitivity of gamma.
    static constexpr double perturbation = 1e-6;
    double                                         last_residual = 0;
    double                                         current_end_displacement = 0; ///< cm, at the current time
    double                                         dt_last = 0; ///< of the last step, ms: scales the predicted increments
    dealii::TrilinosWrappers::MPI::Vector          previous_body; ///< the body's solution before the last step (extrapolation)
    unsigned                                       halvings = 0;
    dealii::TimerOutput                           *timer         = nullptr;
    double                                         splitting_step = 0; ///< ms
    double                                         sample_interval = 0; ///< ms, 0: no observer
    std::function<void(double)>                    sample;
  };
} // namespace myocem::coupling

#endif
