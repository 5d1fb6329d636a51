#ifndef MYOCEM_COUPLING_GAUSS_POINT_MEAN_H
#define MYOCEM_COUPLING_GAUSS_POINT_MEAN_H

#include <myocem/coupling/fiber_to_tissue.h>

#include <memory>

namespace myocem::fibers
{
  class FiberCatalog;
}
namespace myocem::mechanics
{
  class QuasiStaticSolver;
}

namespace myocem::coupling
{
  /**
   * The geometric homogenization of the paper's code (OpenCMISS-Iron's
   * bioelectric–finite-elasticity coupling, as read for the paper-numbers
   * issue; doc/paper_comparison.md): every fiber node is assigned once, to
   * the 3D cell that holds it in the reference configuration and, within
   * it, to the quadrature point nearest to it in the cell's unit
   * coordinates xi; a quadrature point takes the mean over its nodes, and
   * 0 if it has none.
   *
   * Unlike the nearest-fiber interpolation of FiberToTissue's constructors
   * the result depends on the mesh: with one fiber per cell column, at the
   * middle of the cell, only the quadrature points of the middle column get
   * an active stress (doc/paper_comparison.md measures what that does).
   *
   * A node on a face between two cells belongs to the cell for which it
   * lies on the face xi_d = 0 (on the muscle's boundary, to the only cell
   * there); among equally near quadrature points, the one numbered first.
   * Both rules depend on the reference geometry alone, so that every rank
   * count gives the same rows. The rows are those of @p solver's
   * quadrature_points(), from the pieces of @p catalog in each locally
   * owned cell.
   */
  std::unique_ptr<FiberToTissue> gauss_point_mean(const fibers::FiberCatalog       &catalog,
                                                  const mechanics::QuasiStaticSolver &solver);
} // namespace myocem::coupling

#endif
