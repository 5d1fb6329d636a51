#ifndef MYOCEM_FIBERS_FIBER_PARAMETERS_H
#define MYOCEM_FIBERS_FIBER_PARAMETERS_H

#include <myocem/cell/cell_model.h>
#include <myocem/cell/stimulus.h>
#include <myocem/fibers/fiber_catalog.h>
#include <myocem/fibers/fiber_set.h>
#include <myocem/fibers/laplace_fibers.h>
#include <myocem/fibers/motor_neuron_pool.h>
#include <myocem/fibers/monodomain.h>

#include <map>
#include <memory>
#include <vector>

namespace dealii
{
  class ParameterHandler;
}

namespace myocem
{
  class ParameterFile;
  namespace io
  {
    class SummaryWriter;
  }
} // namespace myocem

namespace myocem::fibers
{
  /**
   * What the studies with fibers share: subsection "Fibers" (generated box
   * fibers or a fiber file, compartments, motor units, junctions, probes)
   * and subsection "Monodomain" (conductivity, splitting, time steps), and
   * how a monodomain solver is set up from them.
   */
  struct FiberParameters
  {
    /// @p with_box_extent: declare Length, Width and Height of the box in
    /// "Fibers" (the coupled study takes them from its "Geometry").
    static void declare_parameters(dealii::ParameterHandler &prm, bool with_box_extent);
    void        parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file, bool with_box_extent);

    /// Checks the box fibers once the box's extent is known (InputError).
    void check_box(const ParameterFile &file) const;

    /// How many fibers the muscle has, without making them.
    std::size_t n_fibers() const;
    /// The fibers by number and region, in the global numbering: box fibers
    /// computed one by one, those of a fiber file read from it where they
    /// are needed, fibers of a Laplace potential kept by the blocks of their
    /// numbers and sent where they are needed (nothing over all nodes); with a motor neuron pool, their motor units and types
    /// from its territories (MotorUnitFiberCatalog, a unit per fiber).
    /// Collective over @p comm.
    std::shared_ptr<const FiberCatalog> make_catalog(MPI_Comm comm) const;

    /// With a motor neuron pool: checks it against the fibers and makes
    /// the discharge times of [0, @p end_time) ms (InputError naming the
    /// entry of @p file). Without one it does nothing. Call after parsing,
    /// once the study's end time is known.
    void prepare_motor_units(double end_time, const ParameterFile &file);

    /// With a motor neuron pool: writes its tables and raster plot into
    /// @p directory (one rank).
    void write_motor_units(const std::string &directory, std::ostream *log) const;
    /// With a motor neuron pool: the summary keys fiber_count,
    /// motor_unit_count and recruited_motor_units.
    void add_motor_unit_summary(io::SummaryWriter &summary) const;

    /// Stimulus protocol of the solver's fibers: @p stimulus for the
    /// stimulated compartments, or the discharge times of each fiber's motor
    /// unit if a discharge file is given.
    void configure_stimulus(MonodomainSolver &solver, const cell::Stimulus &stimulus) const;

    /// The nodes of @p fiber nearest to the two probe positions.
    std::pair<std::size_t, std::size_t> probe_nodes(const Fiber &fiber) const;

    BoxFibers                               box;
    /// Geometry = file or laplace: the fibers' index (FileFiberCatalog,
    /// LaplaceFiberCatalog, made again where needed); null: box fibers.
    std::shared_ptr<const RemadeFiberCatalog> remade_catalog;
    std::map<unsigned, std::vector<double>> discharge_times; ///< per motor unit, if a file or the pool gives them
    MotorNeuronPool::Parameters             pool;            ///< n_units 0: no pool
    bool                                    from_laplace = false; ///< Geometry = laplace: the study traces them
    LaplaceFibers::Parameters               laplace;
    double                                  pool_end_time = 0; ///< ms, of the discharges made
    std::vector<unsigned>                   stimulated_compartments; ///< empty: all
    std::vector<double>                     probes;                  ///< fractions of the fiber length
    double                                  resting_sarcomere_length_um = 2.0;
    MonodomainSolver::Parameters            monodomain;
  };

  /**
   * The fibers of this rank (whole fibers: a contiguous block of the global
   * numbering, or those its 3D subdomain claims), one monodomain solver per
   * fiber type with that type's cell model.
   */
  struct FiberGroup
  {
    const cell::CellModel            *model;
    std::vector<std::size_t>          global; ///< global fiber numbers
    std::unique_ptr<MonodomainSolver> solver;
  };

  /// The owning rank of each of @p n_fibers fibers dealt out in blocks.
  std::vector<unsigned> fiber_owners_in_blocks(std::size_t n_fibers, unsigned n_ranks);
  /// The solvers of the fibers @p owned (ascending) of @p catalog, one
  /// per fiber type.
  std::vector<FiberGroup> make_fiber_groups(const FiberCatalog &catalog, const std::vector<std::size_t> &owned,
                                            const cell::CellModel &type_2_model, const cell::CellModel &type_1_model,
                                            const FiberParameters &parameters, const cell::Stimulus &stimulus);
} // namespace myocem::fibers

#endif
