#include <myocem/fibers/motor_unit_catalog.h>

#include <myocem/base/memory_bytes.h>

#include <deal.II/base/mpi.h>

namespace myocem::fibers
{
  namespace
  {
    /// The split of the territories, from the junction points of a block of fibers per rank.
    TerritorySplit split_of(const FiberCatalog &base, const MotorNeuronPool &pool, const MPI_Comm comm)
    {
      const std::size_t  n     = base.n_fibers();
      const unsigned     rank  = dealii::Utilities::MPI::this_mpi_process(comm);
      const unsigned     ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
      const std::size_t  first = n * rank / ranks;
      std::vector<Point> mine;
      for (std::size_t f = first; f < n * (rank + 1) / ranks; ++f)
        mine.push_back(junction_point(base.fiber(f)));
      return pool.territory_split(n, first, mine, comm);
    }
  } // namespace

  MotorUnitFiberCatalog::MotorUnitFiberCatalog(std::shared_ptr<const FiberCatalog> base_catalog,
                                               const MotorNeuronPool &pool, const MPI_Comm comm)
    : base(std::move(base_catalog))
    , split(split_of(*base, pool, comm))
  {
    for (unsigned u = 0; u < pool.n_units(); ++u)
      unit_type.push_back(static_cast<unsigned char>(pool.type(u)));
  }

  std::size_t MotorUnitFiberCatalog::n_fibers() const { return base->n_fibers(); }
  std::size_t MotorUnitFiberCatalog::n_nodes() const { return base->n_nodes(); }
  std::size_t MotorUnitFiberCatalog::n_nodes(const std::size_t f) const { return base->n_nodes(f); }
  std::size_t MotorUnitFiberCatalog::first_node(const std::size_t f) const { return base->first_node(f); }
  std::size_t MotorUnitFiberCatalog::fiber_of_node(const std::size_t node) const { return base->fiber_of_node(node); }

  Fiber MotorUnitFiberCatalog::fiber(const std::size_t f) const
  {
    Fiber x      = base->fiber(f);
    x.motor_unit = split.unit(junction_point(x), f);
    x.type       = unit_type[x.motor_unit];
    return x;
  }

  std::vector<FiberPiece> MotorUnitFiberCatalog::pieces(const dealii::BoundingBox<3> &box) const
  {
    return base->pieces(box);
  }

  dealii::BoundingBox<3> MotorUnitFiberCatalog::bounding_box() const { return base->bounding_box(); }
  double                 MotorUnitFiberCatalog::spacing() const { return base->spacing(); }

  void MotorUnitFiberCatalog::localize(const std::vector<dealii::BoundingBox<3>> &regions,
                                       const std::vector<std::size_t> &fibers, const MPI_Comm comm) const
  {
    base->localize(regions, fibers, comm);
  }

  bool MotorUnitFiberCatalog::beyond_regions() const { return base->beyond_regions(); }

  std::size_t MotorUnitFiberCatalog::memory_consumption() const
  {
    return sizeof(*this) + base->memory_consumption() + split.memory_consumption() - sizeof(split) +
           bytes_of(unit_type);
  }
} // namespace myocem::fibers
