#ifndef MYOCEM_COUPLING_FIBER_OWNERSHIP_H
#define MYOCEM_COUPLING_FIBER_OWNERSHIP_H

#include <myocem/fibers/fiber_catalog.h>
#include <myocem/fibers/fiber_parameters.h>

#include <deal.II/distributed/tria.h>

#include <mpi.h>

#include <functional>
#include <map>
#include <memory>
#include <vector>

namespace myocem::coupling
{
  /// How the fibers are dealt out over the ranks.
  enum class FiberDistribution
  {
    /// Contiguous blocks of the global fiber numbering, wherever they lie.
    blocks,
    /// Each fiber to the rank that owns the 3D cell holding its middle node
    /// (the lowest such rank for a node on a subdomain face), balanced: in
    /// the order of these claims the fibers are dealt out in blocks of
    /// equal node counts, so a rank whose subdomain holds more than its
    /// share passes its last fibers on to the next rank. Its kinematics and
    /// its gamma then mostly stay on that rank.
    subdomain
  };

  /// The owning rank of each fiber by FiberDistribution::subdomain; a fiber
  /// whose middle node no rank holds keeps its block owner (the material
  /// points then report it outside the body). Collective.
  std::vector<unsigned> fiber_owners_by_subdomain(const std::vector<fibers::Fiber>                      &all,
                                                  const dealii::parallel::distributed::Triangulation<3> &mesh,
                                                  MPI_Comm                                               comm);
  /// The extra work of a 3D cell for the partition (QuasiStaticSolver::
  /// Parameters::extra_cell_work): @p work_per_node times the number of
  /// fiber nodes inside it, a node's cell model and cable step against the
  /// cell's 3D work per mechanics step. Holds the nodes of all fibers until
  /// the solver has partitioned its mesh.
  std::function<double(const dealii::Triangulation<3>::cell_iterator &)>
  fiber_node_work(const std::vector<fibers::Fiber> &all, double work_per_node);
  /// The same from a catalog, for one rank's share of the work: a
  /// rank adds the nodes of the fibers near its cells alone.
  std::function<double(const dealii::Triangulation<3>::cell_iterator &)>
  fiber_node_work(std::shared_ptr<const fibers::FiberCatalog> catalog, double work_per_node);

  /**
   * Which rank owns which fiber, without a list over all fibers on any
   * rank: the same owners as fiber_owners_by_subdomain() (or
   * fibers::fiber_owners_in_blocks()), found by the ranks whose subdomains
   * hold the fibers' middle nodes and kept in a directory spread over the
   * ranks (fiber f's entry on the rank that the block distribution would
   * give it). A rank knows the fibers it owns, and asks the directory for
   * the owners of others (owners_of()). Collective.
   */
  class FiberOwnership
  {
  public:
    FiberOwnership(const fibers::FiberCatalog &catalog, FiberDistribution distribution,
                   const dealii::parallel::distributed::Triangulation<3> &mesh, MPI_Comm comm);

    /// This rank's fibers, ascending.
    const std::vector<std::size_t> &owned() const { return mine; }
    /// The owners of @p fibers (any order, repeats allowed). Collective:
    /// every rank calls it, with its own list.
    std::map<std::size_t, unsigned> owners_of(const std::vector<std::size_t> &fibers) const;
    /// Bytes this object holds.
    std::size_t memory_consumption() const;

  private:
    /// The rank that holds fiber f's directory entry (and owns it in blocks).
    unsigned block_of(std::size_t f) const;

    MPI_Comm                 comm;
    std::size_t              n_fibers;
    unsigned                 n_ranks;
    FiberDistribution        distribution;
    std::size_t              block_first = 0; ///< the first fiber of this rank's directory block
    std::vector<unsigned>    directory;       ///< owners of the fibers of this rank's block
    std::vector<std::size_t> mine;
  };
} // namespace myocem::coupling

#endif
