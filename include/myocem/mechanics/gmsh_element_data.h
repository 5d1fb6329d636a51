#ifndef MYOCEM_MECHANICS_GMSH_ELEMENT_DATA_H
#define MYOCEM_MECHANICS_GMSH_ELEMENT_DATA_H

#include <deal.II/base/point.h>
#include <deal.II/base/tensor.h>

#include <string>
#include <vector>

namespace myocem::mechanics
{
  /**
   * A vector field given per hexahedron of a Gmsh mesh: an `$ElementData`
   * view of the .msh file (MSH 2.2 ASCII), e.g. the fiber direction a0
   * written by a fiber-architecture tool. Each value comes with the
   * centroid (vertex average) of its element, so that it can be matched to
   * the coarse cells of the triangulation that GridIn made from the same
   * file, whatever order GridIn gives them.
   */
  struct ElementVectors
  {
    std::vector<dealii::Point<3>>     centroids;
    std::vector<dealii::Tensor<1, 3>> values;

    /// The value of the element whose centroid is @p centroid (within
    /// @p tolerance, cm); throws InputError naming @p file if none is.
    const dealii::Tensor<1, 3> &at(const dealii::Point<3> &centroid, double tolerance,
                                   const std::string &file) const;

    std::vector<std::size_t> order_by_x; ///< of the centroids, for at()
  };

  /// Reads the 3-component `$ElementData` view called @p view of the
  /// hexahedra of @p msh_file. Throws InputError naming the file, the line
  /// and the problem (no such view, a component count other than 3, an
  /// element that is not a hexahedron or does not exist, a hexahedron
  /// without a value).
  ElementVectors read_gmsh_element_vectors(const std::string &msh_file, const std::string &view);
} // namespace myocem::mechanics

#endif
