#ifndef MYOCEM_FIBERS_MULTIRATE_CELLS_H
#define MYOCEM_FIBERS_MULTIRATE_CELLS_H

#include <myocem/cell/cell_batch.h>
#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/cell/time_integrator.h>

#include <utility>
#include <vector>

namespace myocem::fibers
{
  /**
   * Activity-adaptive (multirate) integration of the cells along fibers,
   * the 0D part of `0D step control = adaptive`.
   *
   * Every node is either *fine*, stepped by dt_0D in every 0D part of the
   * splitting as with fixed steps, or *coarse*, with its own step H (a
   * power-of-two multiple of the 0D part's duration tau, at most the
   * largest step). A coarse node is left alone while the splitting goes on:
   * the diffusion still moves its Vm, and the time it owes accumulates. Once
   * that reaches H, the node integrates the owed time under error control:
   * semi-implicit (ROS2) steps, each cell with its own step in one batch
   * call, with the embedded error estimate of the scheme (the difference to
   * the linearly implicit Euler step). A step with weighted error > 1 is
   * rejected (the cell keeps its state) and redone shorter by the error's
   * factor, by at least half; dt_0D is the shortest step and always
   * accepted. After the owed time, H follows the last accepted step's
   * error, between 1/5 and 2 times, rounded down to a power of two.
   * Due coarse nodes of a fiber are gathered into one batch, and so are
   * the fine ones outside runs of neighbours (runs of at least min_run
   * fine nodes, such as a wavefront and the nodes behind it, are stepped
   * in place, without copying their states out and back): the SIMD lanes
   * stay full.
   *
   * Two blocks of the Jacobian (TimeIntegrator::Block): the coarse steps
   * treat the model's `adaptive implicit` states implicitly too (for the
   * Shorten models the cross-bridge cycle and the charge-movement chain,
   * stiff and coupled, which otherwise cap any step near 0.02 ms); the fine
   * steps use the cheaper ordinary block, and every probe_interval-th 0D
   * part the adaptive one, whose error estimate alone may raise a fine
   * node's proposed step.
   *
   * A fine node becomes coarse when its proposed step is at least 2 tau,
   * the diffusion moved its Vm by less than a quarter of the guard since
   * its last step (decaying by half per part, a hysteresis), both
   * neighbours are quiet too (coarse, or fine with such a proposal), and
   * for a stimulated node no pulse acts in this part or the next. A coarse
   * node catches up its owed time and becomes fine at once, before its
   * step is due, when
   *  - the diffusion moved its Vm by more than the guard (mV) since its
   *    last step: an arriving wavefront, whose foot raises Vm long before
   *    the upstroke, is never stepped over;
   *  - a neighbour is fine and not quiet (it fires, or is about to);
   *  - it is stimulated and a pulse acts within the part.
   * synchronize() brings every node to the fiber's time, before anyone
   * reads the states (the mechanics, output, checkpoints).
   *
   * Error weights: state k is measured against rtol (s_k + |y_k|), where
   * s_k is the largest |y_k| of a single cell's twitch with this model
   * (computed once, see state_scales()). A state that the twitch leaves at
   * zero takes the largest scale among the states of its unit (x1, which
   * an isometric twitch leaves at 0, takes that of x2). The norm over the
   * states is the largest weighted error.
   *
   * Every decision depends on the nodes of one fiber only, so results do
   * not depend on how fibers are distributed over ranks.
   */
  class MultirateCells
  {
  public:
    struct Parameters
    {
      double tolerance = 1e-4; ///< relative local error per 0D step
      double max_step  = 1.0;  ///< ms, the largest coarse step
      double guard     = 0.5;  ///< mV, the Vm change by diffusion that releases a coarse node
    };

    /// Steps with the semi-implicit scheme and the model's adaptive block
    /// (role map key `adaptive implicit`), for fibers of up to
    /// @p largest_fiber nodes.
    MultirateCells(const cell::CellModel &model, const Parameters &p, std::size_t largest_fiber);

    /// Bytes of the per-node control data and the scratch.
    std::size_t memory_consumption() const;

    /// Adds the next fiber: its node count and the nodes under the stimulus.
    void add_fiber(std::size_t n_nodes, const std::vector<unsigned> &stimulated);

    /// The 0D part [t, t + tau) of fiber @p f, fine nodes by steps @p dt_0d
    /// with the stimulus @p protocol on the stimulated nodes.
    void advance(std::size_t f, cell::CellBatch &batch, double t, double tau, double dt_0d,
                 const cell::Stimulus &protocol);

    /// Integrates the time every node of fiber @p f owes (at the time @p t
    /// the fiber has reached).
    void synchronize(std::size_t f, cell::CellBatch &batch, double t, double dt_0d);

    /// Whether no node of any fiber (of fiber @p f) owes time.
    bool synchronized() const;
    bool synchronized(std::size_t f) const;

    /// What the step control of each fiber remembers once synchronized,
    /// for a checkpoint: per node its coarse step (ms, 0: fine), proposed
    /// step, Vm change by diffusion and Vm after its last step, then the
    /// count of fine parts; set_control_state() takes it back.
    std::vector<std::vector<double>> control_state() const;
    void                             set_control_state(const std::vector<std::vector<double>> &state);

    /// Cell steps taken so far (fine, coarse and redone ones), and the
    /// coarse steps rejected.
    unsigned long long cell_steps() const { return n_cell_steps; }
    unsigned long long rejected_steps() const { return n_rejected; }

    /// The scale s_k of each state (see the class documentation).
    static std::vector<double> state_scales(const cell::CellModel &model);

  private:
    const cell::CellModel            &model;
    cell::TimeIntegrator              integrator;      ///< coarse steps: the adaptive block
    cell::TimeIntegrator              fine_integrator; ///< fine steps: the ordinary block
    Parameters                        parameters;
    cell::TimeIntegrator::ErrorWeights weights;
    unsigned                          vm;

    // Per fiber and node.
    std::vector<std::vector<double>>        coarse_step; ///< ms, 0: fine
    std::vector<std::vector<double>>        owed;        ///< ms not yet integrated
    std::vector<std::vector<double>>        vm_stepped;  ///< Vm after the node's last step
    std::vector<std::vector<double>>        proposal;    ///< ms, the step its last error allows
    std::vector<std::vector<double>>        moved;       ///< mV, diffusion's change before its last fine step
    std::vector<std::vector<unsigned char>> stimulated;
    std::vector<unsigned long>              fine_parts; ///< per fiber: 0D parts with fine steps so far
    static constexpr unsigned long          probe_interval = 8;

    // Scratch, sized once.
    cell::CellBatch     work;
    cell::AlignedArray  step_sizes, errors, worst_errors, remaining, trial, last_accepted, retried;
    std::vector<unsigned> selected, released, due, order, gathered_nodes;
    /// Runs of neighbouring fine nodes stepped in place: first node, count.
    std::vector<std::pair<unsigned, unsigned>> runs;
    /// The shortest run stepped in place (shorter ones are gathered).
    static constexpr std::size_t min_run = 16;

    unsigned long long n_cell_steps = 0, n_rejected = 0;
    double             current_tau  = 0;

    double rounded_step(double h) const;
    /// Fine steps over [t, t + duration) for the nodes in selected.
    void fine_steps(std::size_t f, cell::CellBatch &batch, double t, double duration, double dt_0d,
                    const cell::Stimulus *protocol);
    /// One step of the owed length for the nodes in selected; @p keep_coarse:
    /// accepted nodes stay coarse with an adapted step (else they become fine).
    void owed_steps(std::size_t f, cell::CellBatch &batch, double t, double dt_0d, bool keep_coarse);
  };
} // namespace myocem::fibers

#endif
