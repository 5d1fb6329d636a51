#ifndef MYOCEM_COUPLING_FIBER_OWNERSHIP_H
#define MYOCEM_COUPLING_FIBER_OWNERSHIP_H

#include <myocem/fibers/fiber_parameters.h>

#include <deal.II/distributed/tria.h>

#include <mpi.h>

#include <functional>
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
} // namespace myocem::coupling

#endif
