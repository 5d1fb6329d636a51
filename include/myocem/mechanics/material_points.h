#ifndef MYOCEM_MECHANICS_MATERIAL_POINTS_H
#define MYOCEM_MECHANICS_MATERIAL_POINTS_H

#include <myocem/mechanics/quasi_static_solver.h>

#include <deal.II/base/mpi_remote_point_evaluation.h>
#include <deal.II/base/point.h>
#include <deal.II/base/tensor.h>
#include <deal.II/fe/mapping_q1.h>

#include <vector>

namespace myocem::mechanics
{
  /**
   * Kinematics at arbitrary material points of the body (fiber nodes): the
   * displacement u and the deformation gradient F = I + Grad u. The points
   * have fixed reference coordinates, so they are located once, on the
   * undeformed mesh, with Utilities::MPI::RemotePointEvaluation (unique
   * mapping: a point on a face belongs to one cell); every rank asks for its
   * own points and gets the values from whichever rank owns the cell.
   */
  class MaterialPoints
  {
  public:
    struct Kinematics
    {
      dealii::Tensor<1, 3> u; ///< cm
      dealii::Tensor<2, 3> F;
    };

    /// Collective. Throws RunError naming a point outside the body.
    MaterialPoints(const QuasiStaticSolver &solver, const std::vector<dealii::Point<3>> &reference_points);

    /// u and F of the solver's current solution at each point (collective).
    std::vector<Kinematics> evaluate() const;

    std::size_t size() const { return n_points; }
    /// Points of other ranks whose kinematics this rank evaluates, and this
    /// rank's points evaluated elsewhere (each evaluate() sends 12 numbers
    /// per point: u and Grad u).
    std::size_t n_evaluated_for_others() const { return n_for_others; }
    std::size_t n_evaluated_elsewhere() const { return n_elsewhere; }

  private:
    const QuasiStaticSolver                    &solver;
    dealii::MappingQ1<3>                        mapping;
    dealii::Utilities::MPI::RemotePointEvaluation<3> cache;
    std::size_t                                 n_points;
    std::size_t                                 n_for_others = 0, n_elsewhere = 0;
  };

  /// The fiber stretch lambda_f = |F a0| for the referential direction a0 (unit).
  inline double fiber_stretch(const dealii::Tensor<2, 3> &F, const dealii::Tensor<1, 3> &a0)
  {
    return (F * a0).norm();
  }
} // namespace myocem::mechanics

#endif
