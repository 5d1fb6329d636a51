#ifndef MYOCEM_FIBERS_MONODOMAIN_H
#define MYOCEM_FIBERS_MONODOMAIN_H

#include <myocem/cell/cell_batch.h>
#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/cell/time_integrator.h>
#include <myocem/fibers/fiber_set.h>
#include <myocem/fibers/multirate_cells.h>

#include <functional>
#include <memory>
#include <optional>
#include <vector>

namespace myocem
{
  class BinaryReader;
  class BinaryWriter;
} // namespace myocem

namespace myocem::fibers
{
  /**
   * The monodomain (cable) equation along every fiber (Heidlauf & Roehrle
   * 2014, eq. 9),
   *
   *   d/ds (sigma dVm/ds) = Am (Cm dVm/dt + I_ion),
   *
   * with the cell model at every node, split into
   *  - 0D: all states of every node by the cell model (its own ionic and
   *    stimulus currents), with fixed steps dt_0D;
   *  - 1D: dVm/dt = sigma / (Am Cm) d^2 Vm/ds^2, linear finite elements with a
   *    lumped mass, Crank–Nicolson, one tridiagonal solve per fiber and step
   *    dt_1D, no flux through the fiber ends;
   * by Strang splitting (0D dt/2, 1D dt, 0D dt/2; order 2) or Godunov (0D dt,
   * 1D dt; order 1), dt = dt_splitting. Each fiber goes through a whole
   * splitting step before the next one, so its states stay in cache.
   *
   * Units: sigma mS/cm, Am 1/cm, Cm uF/cm^2 (mS/uF = 1/ms), s cm, t ms.
   * Element lengths are those of the current (deformed) fiber; until the
   * mechanics provides them, set_stretch() imposes a uniform one.
   */
  class MonodomainSolver
  {
  public:
    enum class Splitting
    {
      strang,
      godunov
    };

    /// How the 0D steps are chosen: dt_0D everywhere, or per node
    /// (MultirateCells: fine steps where the cells are active, coarse ones
    /// with local error control where they are not).
    enum class StepControl
    {
      fixed,
      adaptive
    };

    struct Parameters
    {
      double                       conductivity       = 3.828; ///< sigma, mS/cm
      double                       surface_to_volume  = 500;   ///< Am, 1/cm
      double                       dt_0d              = 1e-3;  ///< ms
      double                       dt_1d              = 1e-3;  ///< ms
      double                       dt_splitting       = 2e-3;  ///< ms
      Splitting                    splitting          = Splitting::strang;
      cell::TimeIntegrator::Scheme scheme             = cell::TimeIntegrator::Scheme::semi_implicit;
      double                       stimulus_width     = 0.1;   ///< cm, centred on the junction
      double                       activation_threshold = -20.0; ///< mV
      StepControl                  step_control       = StepControl::fixed;
      MultirateCells::Parameters   multirate;          ///< for StepControl::adaptive
    };

    /// Number of 0D and 1D substeps, checked for whole-number ratios;
    /// throws RunError with what is wrong otherwise.
    static void check_time_steps(const Parameters &p);

    MonodomainSolver(const cell::CellModel &model, std::vector<Fiber> fibers, const Parameters &p);

    /// The same stimulus protocol for every fiber.
    void set_stimulus(const cell::Stimulus &stimulus);
    /// Fibers for which @p fires is false get no stimulus (compartment patterns).
    void set_firing(const std::function<bool(const Fiber &)> &fires);
    /// Fiber @p f's own protocol (motor units with their discharge times).
    void set_fiber_stimulus(std::size_t f, const cell::Stimulus &stimulus) { stimuli[f] = stimulus; }

    /// Uniform fiber stretch lambda: element lengths lambda times the
    /// reference ones (diffusion on the deformed fiber).
    void set_stretch(double lambda);
    /// Element lengths of fiber @p f (cm), e.g. from the deformed 3D body.
    void set_element_lengths(std::size_t f, const std::vector<double> &lengths);

    /// Everything that evolves: states, inputs, element lengths and
    /// activation times of all fibers (in memory, to branch a run).
    struct State
    {
      std::vector<std::vector<double>> y, inputs, element_lengths, activation;
      std::vector<std::vector<double>> step_control; ///< MultirateCells::control_state(); empty if fixed
    };
    State save_state() const;
    void  restore_state(const State &state);
    /// A State into a checkpoint's binary data, and back.
    static void  write_state(BinaryWriter &out, const State &state);
    static State read_state(BinaryReader &in);
    /// Whether @p state has this solver's fibers, nodes and states (a State
    /// read from a checkpoint, before restore_state() copies it in).
    bool fits(const State &state) const;

    /// Advances every fiber by one splitting step from time @p t; with
    /// @p refinement r > 0 as 2^r splitting steps with all three time steps
    /// divided by 2^r (the retry of a step that failed numerically).
    void step(double t, unsigned refinement = 0);

    /// With adaptive 0D steps, integrates the time that coarse nodes still
    /// owe, so that every state is at time @p t (the end of the last
    /// step): call before the states are read or saved. Nothing with fixed steps.
    void synchronize(double t);

    /// Cell steps taken so far, summed over the nodes (a node's fine,
    /// coarse and redone steps each count one): the 0D work.
    unsigned long long cell_steps() const;
    /// Bytes of this solver's fibers, cells, 1D systems and scratch.
    std::size_t memory_consumption() const;

    /// Where a fiber's states stopped being finite.
    struct Failure
    {
      double      t;     ///< ms, the end of the step that produced it
      std::size_t fiber; ///< in this solver
      std::size_t node;
      unsigned    state; ///< index in the cell model
    };
    /// The first failure since clear_failure(): Vm is checked after every
    /// 0D part of a splitting step, before the diffusion solve would spread
    /// a NaN over the whole fiber, so that the node is where it arose;
    /// the other states by check_all_states(). Empty if none.
    const std::optional<Failure> &failure() const { return first_failure; }
    void                          clear_failure() { first_failure.reset(); }
    /// Scans every state of every node (at the end of a window of steps):
    /// records a failure at time @p t if one is not finite.
    void check_all_states(double t);

    /// Wall-clock seconds spent so far in the cell models (0D steps) and in
    /// the 1D diffusion solves, summed over all fibers of this solver. Kept
    /// with a steady clock around each fiber's 0D and 1D parts: a
    /// TimerOutput section there would cost more than the diffusion solve.
    double seconds_0d() const { return time_0d; }
    double seconds_1d() const { return time_1d; }

    std::size_t         n_fibers() const { return fibers.size(); }
    double              splitting_time_step() const { return parameters.dt_splitting; }
    const Fiber        &fiber(std::size_t f) const { return fibers[f]; }
    std::size_t         n_nodes(std::size_t f) const { return fibers[f].nodes.size(); }
    double              membrane_potential(std::size_t f, std::size_t node) const;
    const cell::CellBatch &cells(std::size_t f) const { return *batches[f]; }
    /// The states and inputs of fiber @p f's cells (e.g. to set the
    /// sarcomere length and velocity inputs from the mechanics).
    cell::CellBatch &cells(std::size_t f) { return *batches[f]; }
    /// First time (ms) Vm of a node crossed the threshold upwards, NaN if never.
    const std::vector<double> &activation_times(std::size_t f) const { return activation[f]; }
    /// Evaluates the model's outputs of fiber @p f (one array per output, stride ld).
    void outputs(std::size_t f, double t, std::vector<double> &values) const;

  private:
    void advance_cells(std::size_t f, double t, double duration, double dt);
    void diffuse(std::size_t f, double duration, double dt);
    /// Records a failure if Vm of fiber @p f is not finite at some node.
    void check_membrane_potential(std::size_t f, double t);
    /// Records a failure at time @p t if a state of the node is not finite.
    void record_failure(std::size_t f, std::size_t node, double t);
    /// One splitting step of fiber @p f with the given steps.
    void split_step(std::size_t f, double t, double dt_split, double dt_0d, double dt_1d);

    const cell::CellModel                         &model;
    std::vector<Fiber>                             fibers;
    Parameters                                     parameters;
    std::vector<cell::Stimulus>                    stimuli; ///< per fiber
    std::vector<std::unique_ptr<cell::CellBatch>>  batches;
    std::unique_ptr<cell::TimeIntegrator>          integrator;
    std::unique_ptr<MultirateCells>                multirate; ///< adaptive 0D steps; null if fixed
    unsigned long long                             fixed_cell_steps = 0;
    std::vector<std::vector<double>>               reference_lengths, element_lengths;
    std::vector<std::vector<unsigned>>             stimulated_nodes;
    std::vector<std::vector<double>>               activation;
    /// The Crank-Nicolson system of a fiber, eliminated once for its
    /// element lengths and step (they change only at mechanics steps).
    struct DiffusionSystem
    {
      double              dt = -1;
      std::vector<double> lengths;
      std::vector<double> centre, left, right; ///< right-hand side: (M - dt/2 D K) V
      std::vector<double> multiplier, upper, diagonal; ///< Thomas elimination of (M + dt/2 D K): L, D^-1 U, D^-1
    };
    const DiffusionSystem                         &diffusion_system(std::size_t f, double dt);
    std::vector<DiffusionSystem>                   diffusion_systems; ///< per fiber
    std::vector<double>                            rhs, previous_vm; // scratch
    unsigned                                       vm;
    double                                         diffusivity; ///< sigma / (Am Cm), cm^2/ms
    double                                         time_0d = 0, time_1d = 0; ///< wall s
    std::optional<Failure>                         first_failure;
  };
} // namespace myocem::fibers

#endif
