#ifndef MYOCEM_MECHANICS_FUSIFORM_MUSCLE_H
#define MYOCEM_MECHANICS_FUSIFORM_MUSCLE_H

#include <deal.II/base/point.h>

namespace dealii
{
  template <int dim, int spacedim>
  class Triangulation;
}

namespace myocem::mechanics
{
  /**
   * A built-in spindle-shaped muscle with a tendon at each end, so that the
   * examples need no external mesh. Along x from 0 to L + 2 T (belly length
   * L, tendon length T): the radius is the tendon's, r_t, in the tendons and
   *
   *   r(s) = r_t + (r_b − r_t) cos²(π s / L),   |s| ≤ L/2 (s from the middle)
   *
   * in the belly: smooth (C¹) and r_b at the middle. Hexahedra: deal.II's
   * cylinder (five cells per section, `cells_along` along it) mapped onto
   * the spindle as the coarse mesh, then refined `refinements` times as a
   * whole with the cylinder's manifolds seen through the map (a cylindrical
   * one on the hull, transfinite interpolation inside): the vertices are
   * those of the cylinder refined on its curved boundary and then mapped
   * (test FusiformMuscle.LevelsAreTheMappedRefinedCylinder), and the mesh
   * has the levels that geometric multigrid needs. The tendon–belly
   * interfaces are cell faces. Tags as in a Gmsh file of a muscle:
   *   volumes (material ids): 1 muscle (belly), 2 tendon;
   *   surfaces (boundary ids): 0 origin (x = 0), 1 insertion (x = L + 2T),
   *   2 the free surface.
   * With `bend_radius` > 0 the centerline is bent on a circle of that
   * radius in the x–y plane (the curved variant); the end faces turn with it.
   * The result has no manifolds left (straight edges, as the vertices of a
   * mesh file), so that a later refinement (of the Laplace fibers' copy)
   * or a higher-order mapping sees the cells as they are; it can be a
   * parallel::distributed::Triangulation, whose coarse cells are then those
   * of the unrefined spindle.
   */
  struct FusiformMuscle
  {
    double   belly_length  = 6;   ///< cm
    double   tendon_length = 1;   ///< cm, each end
    double   belly_radius  = 1;   ///< cm
    double   tendon_radius = 0.3; ///< cm
    unsigned cells_along   = 8;   ///< before refinement
    unsigned refinements   = 1;
    double   bend_radius   = 0;   ///< cm; 0: straight

    static constexpr unsigned muscle_volume = 1, tendon_volume = 2;
    static constexpr unsigned origin = 0, insertion = 1, free_surface = 2;

    /// The radius at x (cm) along the straight spindle.
    double radius(double x) const;

    /// The point of the spindle (cm) of a point of deal.II's cylinder along
    /// x in [-1, 1] with radius 1 (of `cells_along` cells), and back.
    dealii::Point<3> from_cylinder(const dealii::Point<3> &p) const;
    dealii::Point<3> to_cylinder(const dealii::Point<3> &X) const;

    /// The coarse cells along the length that each tendon takes.
    unsigned tendon_cells() const;
    /// The left tendon–belly interface in the cylinder's x (in [-1, 0]; the
    /// right one is its negative): where tendon_cells() of the cylinder's
    /// cells end.
    double tendon_interface() const;
  };

  /// Makes @p mesh (empty) the fusiform muscle.
  void make_fusiform_muscle(const FusiformMuscle &shape, dealii::Triangulation<3, 3> &mesh);
} // namespace myocem::mechanics

#endif
