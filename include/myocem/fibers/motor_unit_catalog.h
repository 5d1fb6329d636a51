#ifndef MYOCEM_FIBERS_MOTOR_UNIT_CATALOG_H
#define MYOCEM_FIBERS_MOTOR_UNIT_CATALOG_H

#include <myocem/fibers/fiber_catalog.h>
#include <myocem/fibers/motor_neuron_pool.h>
#include <myocem/fibers/territory_split.h>

#include <memory>
#include <vector>

namespace myocem::fibers
{
  /**
   * The fibers of another catalog with the motor units and types of a
   * motor-neuron pool's territories (MotorNeuronPool::territories()):
   * fiber() is the base catalog's fiber with its motor_unit and type set,
   * everything else is the base's. The territories are a recursive split
   * of the fibers' junction points; the ranks build it together, each from
   * the junction points of a block of the fibers (TerritorySplit), and
   * keep only its cuts, one per unit: fiber() finds the unit of a fiber
   * from its own junction point. No rank holds a junction point or a unit
   * per fiber of the muscle. The same fibers as MotorNeuronPool::
   * assign_territories() gives the base's fibers.
   */
  class MotorUnitFiberCatalog : public FiberCatalog
  {
  public:
    /// Collective over @p comm.
    MotorUnitFiberCatalog(std::shared_ptr<const FiberCatalog> base, const MotorNeuronPool &pool, MPI_Comm comm);
    std::size_t             n_fibers() const override;
    std::size_t             n_nodes() const override;
    std::size_t             n_nodes(std::size_t fiber) const override;
    std::size_t             first_node(std::size_t fiber) const override;
    std::size_t             fiber_of_node(std::size_t node) const override;
    Fiber                   fiber(std::size_t fiber) const override;
    std::vector<FiberPiece> pieces(const dealii::BoundingBox<3> &box) const override;
    dealii::BoundingBox<3>  bounding_box() const override;
    double                  spacing() const override;
    std::size_t             memory_consumption() const override;
    void                    localize(const std::vector<dealii::BoundingBox<3>> &regions,
                                     const std::vector<std::size_t> &fibers, MPI_Comm comm) const override;
    bool                    beyond_regions() const override;

  private:
    std::shared_ptr<const FiberCatalog> base;
    TerritorySplit                      split;
    std::vector<unsigned char>          unit_type; ///< per unit: 1 or 2
  };
} // namespace myocem::fibers

#endif
